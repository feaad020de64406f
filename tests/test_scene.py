"""Scene validation: every invalid-scene class gives a clear error naming the field."""

import copy
from pathlib import Path

import numpy as np
import pytest
import yaml

from pyetc.errors import ConfigError, PyetcFileError, SceneError
from pyetc.scene import DEFAULT_TIMESTEP_FACTOR, load_scene, scene_from_dict

BASE = {
    "name": "t",
    "engine": "liggghts",
    "seed": 1,
    "particles": 3000,
    "boundary": "periodic",
    "materials": {"glass": {"preset": "glass-bead"}, "rubber": {"preset": "rubber", "poisson": 0.49}},
    "components": [
        {"material": "glass", "volume_fraction": 0.4, "diameter": {"uniform": [2.12e-4, 3.0e-4]}},
        {"material": "rubber", "volume_fraction": 0.6, "diameter": {"value": 1.0e-3}},
    ],
    "compression": {"pressure": 1.0e4, "tolerance": 0.01},
}


def scene(**changes):
    d = copy.deepcopy(BASE)
    for k, v in changes.items():
        d[k] = v
    return d


def test_example_scene_and_derived_quantities(tmp_path):
    s = scene_from_dict(scene())
    assert s.size_ratio() == pytest.approx(1.0e-3 / 2.56e-4)
    assert s.conductive_fraction() == pytest.approx(0.4)
    n = s.counts()
    assert n.sum() >= 3000
    d, m = s.sample_particles()
    assert d.size == n.sum()
    v = np.pi / 6 * d ** 3
    assert v[m == 0].sum() / v.sum() == pytest.approx(0.4, abs=0.03)
    assert s.compression["unbalanced"] > 0  # default filled
    assert s.engine_options["timestep_factor"] == DEFAULT_TIMESTEP_FACTOR[s.engine] == 0.7
    assert s.engine_options["steps_per_contact"] == 32
    # the time step is set by the small, stiff glass beads
    assert s.rayleigh_timestep() == pytest.approx(
        np.pi * 1.06e-4 * np.sqrt(2510 / 2.9e10) / (0.1631 * 0.31 + 0.8766), rel=1e-12)
    # YAML with 1.0e4 style floats
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(scene()).replace("10000.0", "1.0e4"))
    assert load_scene(path).compression["pressure"] == 1.0e4


def _hertz_period(young, poisson, rho, r, p):
    """Two equal spheres, mean contact force 4 pi r^2 p / 3.7 (written out by hand)."""
    estar = young / (2 * (1 - poisson ** 2))
    rstar = r / 2
    f = 4 * np.pi * r ** 2 * p / 3.7
    delta = (3 * f / (4 * estar * np.sqrt(rstar))) ** (2 / 3)
    k = 2 * estar * np.sqrt(rstar * delta)
    mstar = rho * 4 / 3 * np.pi * r ** 3 / 2
    return 2 * np.pi * np.sqrt(mstar / k)


def test_contact_period_and_time_step():
    """The step is min(timestep_factor t_R, shortest contact period / steps_per_contact)."""
    s = scene_from_dict(scene())
    g = s.materials["glass"]
    per = s.contact_periods()
    assert set(per) == {("glass", "glass"), ("glass", "rubber"), ("rubber", "rubber")}
    t_gg = _hertz_period(g["young"], g["poisson"], g["density"], 1.06e-4, 1.0e4)
    assert per[("glass", "glass")] == pytest.approx(t_gg, rel=1e-12)
    # glass at 10 kPa: about 19 Rayleigh times, so 32 steps per period (0.6 t_R) bind
    # before both engines' 0.7 t_R
    assert 15 < t_gg / s.rayleigh_timestep() < 25
    assert s.timestep() == pytest.approx(s.contact_timestep(), rel=1e-12)
    assert s.timestep() == pytest.approx(t_gg / 32, rel=1e-12)
    assert 0.55 < s.timestep() / s.rayleigh_timestep() < 0.65
    ys = scene_from_dict(scene(), engine="yade")
    assert ys.engine_options["timestep_factor"] == DEFAULT_TIMESTEP_FACTOR["yade"] == 0.7
    assert ys.timestep() == pytest.approx(t_gg / 32, rel=1e-12)
    # a factor given in the scene wins over the engine's default: the step of YADE's
    # packings before 2026-12-18, 45 steps per glass period
    old = scene_from_dict(scene(engine_options={"timestep_factor": 0.425}), engine="yade")
    assert old.timestep() == pytest.approx(0.425 * old.rayleigh_timestep(), rel=1e-12)
    assert 40 < t_gg / old.timestep() < 50
    # Hertz: k ~ f^(1/3) ~ p^(1/3), so T ~ p^(-1/6); and T ~ sqrt(mass)
    hi = scene_from_dict(scene(compression={"pressure": 6.4e5}))
    assert hi.contact_periods()[("glass", "glass")] == pytest.approx(t_gg / 2, rel=1e-12)
    heavy = s.contact_periods({"glass": 4.0})
    assert heavy[("glass", "glass")] == pytest.approx(2 * t_gg, rel=1e-12)
    # rubber alone: its contacts are strained 80x more than glass's, about 6 t_R, and
    # the contact bound sets the step
    raw = scene()
    raw["components"] = [{"material": "rubber", "volume_fraction": 1.0,
                          "diameter": {"value": 1.0e-3}}]
    rub = scene_from_dict(raw)
    t_rr = rub.contact_periods()[("rubber", "rubber")]
    assert 4 < t_rr / rub.rayleigh_timestep() < 8
    assert rub.timestep() == pytest.approx(t_rr / 32, rel=1e-12)
    assert rub.timestep() < 0.425 * rub.rayleigh_timestep()


def test_same_seed_same_particles():
    a = scene_from_dict(scene()).sample_particles()
    b = scene_from_dict(scene()).sample_particles()
    c = scene_from_dict(scene(seed=2)).sample_particles()
    np.testing.assert_array_equal(a[0], b[0])
    assert not np.array_equal(a[0], c[0])


@pytest.mark.parametrize("change, field", [
    ({"colour": "red"}, "(top level)"),
    ({"boundary": "box"}, "boundary"),
    ({"components": [{"material": "glass", "volume_fraction": 1.0, "diameter": {"value": -1e-3}}]},
     "components.0.diameter.value"),
    ({"components": [{"material": "glass", "volume_fraction": 1.0, "diameter": {"uniform": [3e-4, 2e-4]}}]},
     "components.0.diameter.uniform"),
    ({"components": [{"material": "glass", "volume_fraction": 0.5, "diameter": {"value": 3e-4}},
                     {"material": "rubber", "volume_fraction": 0.3, "diameter": {"value": 3e-4}}]},
     "volume_fraction"),
    ({"components": [{"material": "steel", "volume_fraction": 1.0, "diameter": {"value": 3e-4}}]},
     "components.0.material"),
    ({"particles": 40}, "particles"),
    ({"compression": {"pressure": -5}}, "compression.pressure"),
    ({"materials": {"glass": {"preset": "granite"}}}, "materials.glass.preset"),
    ({"materials": {"glass": {"density": 2500}}}, "materials.glass"),
    ({"engine_options": {"density_scale": "fast"}}, "engine_options.density_scale"),
    ({"engine_options": {"density_scale": 0}}, "engine_options.density_scale"),
    # schema-valid, but the masses and the step underflow to 0 (render divided by it)
    ({"engine_options": {"density_scale": 1e-300}}, "engine_options.density_scale"),
    ({"materials": {"glass": {"preset": "glass-bead", "density": 1e-300},
                    "rubber": {"preset": "rubber", "density": 1e-300}}}, "field 'materials'"),
    # the name is part of file names: "." and ".." are directories
    ({"name": ".."}, "name"),
    ({"name": ".hidden"}, "name"),
])
def test_invalid_scenes_name_the_field(change, field):
    with pytest.raises(SceneError) as err:
        scene_from_dict(scene(**change), source="bad.yaml")
    assert field in str(err.value)
    assert "bad.yaml" in str(err.value)
    assert isinstance(err.value, ValueError) and isinstance(err.value, ConfigError)


def test_poisson_limit():
    d = scene(materials={"glass": {"preset": "glass-bead"}, "rubber": {"preset": "rubber"}})
    assert scene_from_dict(d, engine="liggghts").materials["rubber"]["poisson"] == 0.5
    assert scene_from_dict(d, engine="yade").materials["rubber"]["poisson"] == 0.5
    with pytest.raises(SceneError, match="materials.rubber.poisson"):
        scene_from_dict(scene(materials={"glass": {"preset": "glass-bead"},
                                         "rubber": {"preset": "rubber", "poisson": 0.6}}))


def test_negative_poisson_is_refused_for_liggghts_only():
    # LIGGGHTS refused it at run time ("0 <= poissonsRatio <= 0.5 required"); YADE's
    # Mindlin law takes -1 < nu (docs/engines-yade.md)
    d = scene(materials={"glass": {"preset": "glass-bead"},
                         "rubber": {"preset": "rubber", "poisson": -0.2}})
    with pytest.raises(SceneError, match="below 0.0 is not accepted by liggghts") as err:
        scene_from_dict(d, source="bad.yaml", engine="liggghts")
    assert str(err.value).startswith("bad.yaml: field 'materials.rubber.poisson'")
    assert "-0.2" in str(err.value)
    assert scene_from_dict(d, engine="yade").materials["rubber"]["poisson"] == -0.2
    d["materials"]["rubber"]["poisson"] = 0.0
    assert scene_from_dict(d, engine="liggghts").materials["rubber"]["poisson"] == 0.0


def test_missing_file_and_bad_yaml(tmp_path):
    with pytest.raises(PyetcFileError, match="no such scene file"):   # an OSError, exit 4
        load_scene(tmp_path / "nope.yaml")
    p = tmp_path / "bad.yaml"
    p.write_text("name: [unclosed\n")
    with pytest.raises(SceneError, match="not valid YAML"):
        load_scene(p)


def test_hertz_overlap_inverts_the_hertz_law():
    from pyetc.scene import PHI_Z, hertz_overlap, mean_contact_force
    estar, rstar = np.array([3.7e10, 9.7e7]), np.array([6.0e-5, 2.5e-4])
    f = mean_contact_force(2 * rstar, 1.0e4)
    np.testing.assert_allclose(f, 4 * np.pi * (2 * rstar) ** 2 * 1.0e4 / PHI_Z)
    delta = hertz_overlap(f, estar, rstar)
    np.testing.assert_allclose(4.0 / 3.0 * estar * np.sqrt(rstar) * delta ** 1.5, f, rtol=1e-12)
    # equal spheres: the strain delta/d is the closed form of docs/engines-liggghts.md
    from pyetc.engines.liggghts import hertz_strain
    s = scene_from_dict(scene())                  # the stiffest material in use: glass
    m = s.materials["glass"]
    e = m["young"] / (2 * (1 - m["poisson"] ** 2))
    assert hertz_strain(s) == pytest.approx(
        0.5 * (3 * np.sqrt(2) * np.pi * 1.0e4 / (PHI_Z * e)) ** (2 / 3), rel=1e-12)


def test_a_key_given_twice_is_refused(tmp_path):
    # PyYAML keeps the last of two equal keys without a word
    p = tmp_path / "dup.yaml"
    p.write_text("name: a\nname: b\n")
    with pytest.raises(SceneError, match="appears twice"):
        load_scene(p)


MERGE_SCENE = """name: t
particles: 300
materials:
  glass: &g {preset: glass-bead, friction: 0.3}
  glass2: {<<: *g, friction: 0.4}
components: [{material: glass2, volume_fraction: 1, diameter: {value: 3.0e-4}}]
"""


def test_merge_keys_work_and_written_keys_override_them(tmp_path):
    # yaml.safe_load merges; the duplicate-key check had refused the merge tag
    p = tmp_path / "merge.yaml"
    p.write_text(MERGE_SCENE)
    s = load_scene(p)
    assert s.materials["glass2"]["friction"] == 0.4
    assert s.materials["glass2"]["density"] == s.materials["glass"]["density"]
    p.write_text(MERGE_SCENE.replace("friction: 0.4}", "friction: 0.4, friction: 0.5}"))
    with pytest.raises(SceneError, match="'friction' appears twice"):
        load_scene(p)
    p.write_text(MERGE_SCENE.replace("{<<: *g,", "{<<: *g, <<: *g,"))
    with pytest.raises(SceneError, match="'<<' appears twice"):
        load_scene(p)


def test_merge_keys_with_text_keys():
    from pyetc.yamlio import load_yaml

    got = load_yaml("a: &g {01: 1, 2: 2}\nb: {<<: *g, 2: 3}\n", text_keys=True)
    assert got == {"a": {"01": 1, "2": 2}, "b": {"01": 1, "2": 3}}


@pytest.mark.parametrize("key", ["[a, b]", "{a: 1}"])
def test_a_sequence_or_mapping_key_is_a_yaml_error(tmp_path, key):
    # it was a TypeError (unhashable) with a traceback
    p = tmp_path / "key.yaml"
    p.write_text(f"name: t\nmaterials: {{? {key} : {{preset: glass-bead}}}}\n")
    with pytest.raises(SceneError, match="cannot be a mapping key") as info:
        load_scene(p)
    assert str(p) in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize("name", ["a/b", ".", "..", "", "  ", "glass\nshell touch INJECTED",
                                  "rubber &", "a\tb", "a\rb", "a\u2028b"])
def test_material_names_a_packing_cannot_hold_are_refused(name):
    # they passed the scene and failed after the engine run, in Packing.validate,
    # naming a temporary directory; a newline in a name ran the command after it in the
    # LIGGGHTS deck (whose comments name the materials), a trailing '&' swallowed the
    # next command
    d = scene(materials={name: {"preset": "glass-bead"}},
              components=[{"material": name, "volume_fraction": 1.0,
                           "diameter": {"value": 3.0e-4}}])
    with pytest.raises(SceneError, match="material name cannot be used") as err:
        scene_from_dict(d, source="bad.yaml")
    shown = name.encode("unicode_escape").decode("ascii")      # one line: "\\n", not a newline
    assert str(err.value).startswith(f"bad.yaml: field 'materials.{shown}'")
    assert "\n" not in str(err.value)
    for ok in ("glass bead", "glass\xa0bead", "Glas-K\u00fcgelchen", "Gummi\xadgranulat"):
        d["materials"] = {ok: {"preset": "glass-bead"}}
        d["components"][0]["material"] = ok
        assert scene_from_dict(d).material_names == [ok]


EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "glass-rubber-R4-F40.yaml"


def test_a_material_name_yaml_read_as_a_number_says_so(tmp_path):
    # "it must be non-empty text" (got 1) did not tell that YAML had read 01 as a number
    path = tmp_path / "s.yaml"
    path.write_text(EXAMPLE.read_text().replace("glass:", "01:").replace("material: glass",
                                                                         "material: '01'"))
    with pytest.raises(SceneError, match="read as a number.*quote the name") as err:
        load_scene(path)
    assert str(err.value).startswith(f"{path}: field 'materials.1'")


def test_size_ratio_and_fraction_count_the_materials_and_components_in_use():
    glass = {"material": "glass", "volume_fraction": 0.4, "diameter": {"value": 2.5e-4}}
    rubber = {"material": "rubber", "volume_fraction": 0.6, "diameter": {"value": 1.0e-3}}
    mats = dict(BASE["materials"])
    # an unused material, however conductive, is not the conductive one (F was 0)
    s = scene_from_dict(scene(materials={**mats, "chrome": {"preset": "chrome-ball"}},
                              components=[glass, rubber]))
    assert s.conductive_fraction() == pytest.approx(0.4)
    assert s.size_ratio() == pytest.approx(4.0)
    # a component with share 0 places no particle and does not count (R_D was 4, not NaN)
    s = scene_from_dict(scene(components=[{**glass, "volume_fraction": 1.0},
                                          {**rubber, "volume_fraction": 0.0}]))
    assert list(s.counts())[1] == 0 and s.materials_in_use() == ["glass"]
    assert np.isnan(s.size_ratio()) and s.conductive_fraction() == 1.0
    # a scene that names its conductive material (a sweep's) keeps it where none of it
    # is placed: rubber alone is F = 0, not F = 1 of the best conductor in use
    rubber_only = [{**glass, "volume_fraction": 0.0}, {**rubber, "volume_fraction": 1.0}]
    s = scene_from_dict(scene(components=rubber_only))
    assert s.conductive_material() == "rubber" and s.conductive_fraction() == 1.0
    s = scene_from_dict(scene(components=rubber_only, conductive="glass"))
    assert s.conductive_fraction() == 0.0 and np.isnan(s.size_ratio())
    assert s.summary()["conductive_fraction"] == 0.0 and s.summary()["conductive_material"] == "glass"
    s = scene_from_dict(scene(components=[glass, rubber], conductive="glass"))
    assert (s.conductive_fraction(), s.size_ratio()) == (pytest.approx(0.4), pytest.approx(4.0))
    with pytest.raises(SceneError, match="conductive"):
        scene_from_dict(scene(components=[glass, rubber], conductive="glas"), source="s.yaml")
    big = {**glass, "volume_fraction": 0.0, "diameter": {"value": 3.0e-3}}
    s = scene_from_dict(scene(components=[glass, big, rubber]))
    assert s.size_ratio() == pytest.approx(4.0)
    # several components of one material: the mean diameter of its particles,
    # number-weighted (8 small glass beads for each large one), not the mean of means
    halves = [{**glass, "volume_fraction": 0.2, "diameter": {"value": 2.0e-4}},
              {**glass, "volume_fraction": 0.2, "diameter": {"value": 4.0e-4}}]
    s = scene_from_dict(scene(particles=20000, components=[*halves, rubber]))
    d_glass = (8 * 2.0e-4 + 1 * 4.0e-4) / 9
    assert s.mean_diameter("glass") == pytest.approx(d_glass)
    assert s.size_ratio() == pytest.approx(1.0e-3 / d_glass)
    d, m = s.sample_particles()
    assert np.mean(d[m == 0]) == pytest.approx(d_glass, rel=1e-3)


def test_a_numeric_density_scale_goes_to_the_stiffest_material_in_use():
    # it went to the stiffest declared material, here an unused chrome ball
    mats = {**BASE["materials"], "chrome": {"preset": "chrome-ball"}}
    s = scene_from_dict(scene(materials=mats, engine_options={"density_scale": 10.0}))
    assert s.density_scales() == {"glass": 10.0, "rubber": 1.0, "chrome": 1.0}
    assert s.stiffest_material() == "glass"
    assert s.stiffest_material(["chrome", "rubber"]) == "chrome"


@pytest.mark.parametrize("diameter, field", [
    ({"value": 1e-120}, "diameter.value"),          # <d^3> was 0: ZeroDivisionError
    ({"value": 1e+120}, "diameter.value"),          # OverflowError
    ({"uniform": [1e-7, 3e-4]}, "diameter.uniform"),
    ({"uniform": [3e-4, 2.0]}, "diameter.uniform"),
    ({"lognormal": {"median": 3e-4, "sigma": 400}}, "diameter.lognormal.sigma"),
    # kept 8e-8 of the distribution: sampling looped for minutes
    ({"lognormal": {"median": 3e-4, "sigma": 0.2, "truncate": 1e-7}}, "diameter.lognormal.truncate"),
    # extremes median exp(+-truncate sigma) outside the range, computed without overflow
    ({"lognormal": {"median": 3e-4, "sigma": 1.0, "truncate": 1e6}}, "diameter.lognormal"),
    ({"lognormal": {"median": 3e-4, "sigma": 2.0}}, "diameter.lognormal"),
])
def test_unphysical_diameters_are_refused(diameter, field):
    comps = [{"material": "glass", "volume_fraction": 1.0, "diameter": diameter}]
    with pytest.raises(SceneError) as err:
        scene_from_dict(scene(components=comps), source="bad.yaml")
    assert str(err.value).startswith(f"bad.yaml: field 'components.0.{field}'")


def test_a_narrow_lognormal_truncation_samples_quickly():
    from pyetc.scene import LOGNORMAL_KEPT_MIN, lognormal_kept_share

    comps = [{"material": "glass", "volume_fraction": 1.0,
              "diameter": {"lognormal": {"median": 3e-4, "sigma": 0.2, "truncate": 0.13}}}]
    s = scene_from_dict(scene(components=comps))
    assert lognormal_kept_share(0.13) > LOGNORMAL_KEPT_MIN
    d, _ = s.sample_particles()
    assert np.all(np.abs(np.log(d / 3e-4)) <= 0.13 * 0.2)


def test_a_lone_surrogate_in_a_material_name_is_refused():
    # no file can encode it: the scene loaded, then render and the HDF5 writer raised
    d = scene(materials={"gla\ud800ss": {"preset": "glass-bead"}},
              components=[{"material": "gla\ud800ss", "volume_fraction": 1.0,
                           "diameter": {"value": 3.0e-4}}])
    with pytest.raises(SceneError, match="material name cannot be used"):
        scene_from_dict(d, source="bad.yaml")
