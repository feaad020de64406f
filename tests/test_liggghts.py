"""Tests of the LIGGGHTS driver: deck, run, failure modes and the dump reader.

Engine tests (``-m engine``) run the real LIGGGHTS 3.8.0 binary: a small glass/rubber
scene (400 particles, R_D = 1, F = 0.4), the hard corners of the study at small N
(glass only, rubber only, R_D 4 F 0.6 at N = 1000, R_D 0.25 F 0.4), six frictionless
walls, two MPI ranks and lost atoms. The whole file takes about 2-3 min on one loaded
core, most of it the R_D 4 corner (about 170 000 steps).  Reader tests use files
recorded from a real run in ``tests/data/liggghts/`` (see its README for the command
that made them).
"""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from pyetc.engines import MAX_OVERLAP_FRACTION, overlap_fraction, pack
from pyetc.engines import liggghts as drv
from pyetc.errors import (DumpFormatError, EngineError, EngineTimeoutError, LostParticlesError,
                          NoEquilibriumError, SceneError)
from pyetc.neighbors import contacts_from_geometry
from pyetc.packing import Packing
from pyetc.scene import scene_from_dict

DATA = Path(__file__).parent / "data" / "liggghts"

#: Overlaps read from the dump against overlaps recomputed from the dumped positions
#: (17 digits) and box (15 digits): the box digits limit the periodic images to about
#: 1e-15 L = 3e-18 m; glass overlaps at 10 kPa are about 1e-8 m.
OVERLAP_ATOL = 1e-13  # m
OVERLAP_RTOL = 1e-6


def have_liggghts():
    return shutil.which("liggghts") is not None


engine = pytest.mark.skipif(not have_liggghts(), reason="LIGGGHTS not installed")


def small_scene(seed=3, particles=400, **engine_options):
    """Glass + rubber, R_D = 1 (rubber 0.25-0.3 mm), F = 0.4: a scaled-down Lee et al. case."""
    return scene_from_dict({
        "name": "test-R1-F40",
        "engine": "liggghts",
        "seed": seed,
        "particles": particles,
        "materials": {"glass": {"preset": "glass-bead"},
                      "rubber": {"preset": "rubber", "poisson": 0.49}},
        "components": [
            {"material": "glass", "volume_fraction": 0.4, "diameter": {"uniform": [2.12e-4, 3.0e-4]}},
            {"material": "rubber", "volume_fraction": 0.6, "diameter": {"uniform": [2.5e-4, 3.0e-4]}},
        ],
        "compression": {"pressure": 1.0e4, "tolerance": 0.01},
        "engine_options": {"timeout": 300, **engine_options},
    })


#: Rubber diameters of the study (Lee et al.): R_D = 1, 4, 0.25 and the 0.13 mm variant.
RUBBER = {"R1": {"uniform": [2.5e-4, 3.0e-4]}, "R4": {"uniform": [8.5e-4, 1.13e-3]},
          "R025": {"value": 1.12e-4}, "R013": {"value": 1.3e-4}}


def study_scene(rubber, f, particles, seed=1, tolerance=0.02, **engine_options):
    """A scene of the study: glass 0.212-0.3 mm at volume share ``f``, rubber ``rubber``.

    Both materials are declared in every scene, as the pipeline does (F = 1 leaves
    rubber unused, F = 0 leaves glass unused).
    """
    comps = []
    if f > 0:
        comps.append({"material": "glass", "volume_fraction": f,
                      "diameter": {"uniform": [2.12e-4, 3.0e-4]}})
    if f < 1:
        comps.append({"material": "rubber", "volume_fraction": round(1 - f, 10),
                      "diameter": RUBBER[rubber]})
    return scene_from_dict({
        "name": f"t-{rubber}-F{round(100 * f)}", "engine": "liggghts", "seed": seed,
        "particles": particles, "boundary": "periodic",
        "materials": {"glass": {"preset": "glass-bead"},
                      "rubber": {"preset": "rubber", "poisson": 0.49}},
        "components": comps,
        "compression": {"pressure": 1.0e4, "tolerance": tolerance},
        "engine_options": {"timeout": 300, **engine_options},
    })


def assert_contacts_match_geometry(p):
    """Engine contact list == touching pairs recomputed from positions and radii."""
    geo = contacts_from_geometry(p.positions, p.radii, p.box_lo, p.box_hi, p.periodic)
    eng = p.contacts
    # pairs touching by less than the position round-off may fall either side
    eng_keep = np.abs(eng.overlap) > OVERLAP_ATOL
    geo_keep = np.abs(geo.overlap) > OVERLAP_ATOL
    ek = {(int(a), int(b)): ov for a, b, ov in
          zip(eng.i[eng_keep], eng.j[eng_keep], eng.overlap[eng_keep])}
    gk = {(int(a), int(b)): ov for a, b, ov in
          zip(geo.i[geo_keep], geo.j[geo_keep], geo.overlap[geo_keep])}
    assert set(ek) == set(gk), (len(ek), len(gk))
    keys = sorted(ek)
    a = np.array([ek[k] for k in keys])
    b = np.array([gk[k] for k in keys])
    np.testing.assert_allclose(a, b, rtol=OVERLAP_RTOL, atol=OVERLAP_ATOL)
    # branch vectors: minimum image, length = r_i + r_j - overlap
    d = np.linalg.norm(eng.branch, axis=1)
    np.testing.assert_allclose(d, p.radii[eng.i] + p.radii[eng.j] - eng.overlap, rtol=1e-12)
    # the engine's area is the geometric lens area pi a_g^2 (physics.md section 1)
    ri, rj = p.radii[eng.i], p.radii[eng.j]
    ag2 = ((ri + rj) ** 2 - d ** 2) * (d ** 2 - (ri - rj) ** 2) / (4 * d ** 2)
    np.testing.assert_allclose(eng.area, np.pi * ag2, rtol=1e-6)
    assert np.all(eng.normal_force > 0)


# ----------------------------------------------------------------- engine runs
@pytest.fixture(scope="module")
def packed(tmp_path_factory):
    """One real packing shared by the engine tests (runs LIGGGHTS once)."""
    if not have_liggghts():
        pytest.skip("LIGGGHTS not installed")
    out = tmp_path_factory.mktemp("pack") / "p.h5"
    scene = small_scene()
    p = pack(scene, out)
    return scene, out, p


@pytest.mark.engine
@engine
def test_pack_reaches_target_pressure(packed):
    scene, out, p = packed
    assert out.exists() and out.with_suffix(".log").exists()
    diag = np.diag(p.stress)
    target = scene.compression["pressure"]
    assert np.all(np.abs(diag - target) <= scene.compression["tolerance"] * target), diag
    # isotropic: shear stresses far below the pressure
    off = p.stress[np.triu_indices(3, 1)]
    assert np.all(np.abs(off) < 0.1 * target)
    assert p.n_particles == scene.counts().sum()
    run = json.loads(Packing.read(out).attrs["run_info"])
    assert run["unbalanced"] < scene.compression["unbalanced"]
    assert run["steps"] > 0
    # a packing, not a gas nor an explosion
    assert 0.3 < p.porosity() < 0.5
    assert p.coordination() > 3.5


@pytest.mark.engine
@engine
def test_pack_records_what_made_it(packed):
    # the versions that rendered and ran it, not the ones installed at import
    from pyetc.render import template_hash

    scene, out, p = packed
    a = Packing.read(out).attrs
    assert a["engine"] == "liggghts" and "3." in a["engine_version"]
    assert a["engine_version"] == json.loads(a["run_info"])["engine_version"]
    assert a["template_hash"] == template_hash("liggghts")
    assert a["seed"] == scene.seed and a["scene_name"] == scene.name
    assert a["steps"] == json.loads(a["run_info"])["steps"] > 0
    # the limit the run had (the scene's here; pyetc run --timeout may override it)
    assert a["engine_timeout"] == scene.engine_options["timeout"] == 300
    assert json.loads(a["attribute_units"])["engine_timeout"] == "s"


def test_import_with_another_scene_is_refused(tmp_path):
    from pyetc.engines import finalize
    from pyetc.errors import ConfigError

    scene = small_scene(seed=3, particles=100)
    drv.render(scene, tmp_path)
    meta = json.loads((tmp_path / drv.META).read_text())
    assert meta["scene_digest"] == scene.digest() and len(meta["template_hash"]) == 16
    with pytest.raises(ConfigError, match="another scene"):
        finalize(small_scene(seed=4, particles=100), tmp_path, tmp_path / "p.h5")
    assert not (tmp_path / "p.h5").exists()


@pytest.mark.engine
@engine
def test_pack_overlaps_below_limit(packed):
    _, _, p = packed
    assert len(p.contacts) > p.n_particles
    assert 0 < overlap_fraction(p) < MAX_OVERLAP_FRACTION
    assert np.all(p.contacts.overlap > 0)


@pytest.mark.engine
@engine
def test_pack_contacts_match_geometry(packed):
    assert_contacts_match_geometry(packed[2])


@pytest.mark.engine
@engine
def test_pack_stress_matches_contact_forces(packed):
    """Virial stress from the dumped contacts equals the engine's pressure compute.

    The dumped forces are recomputed at output time; normal forces of Hertz contacts
    are a function of the (exact) overlaps, so the normal-force virial must agree
    closely; the tangential part is included through the normal-force-only
    pressure only to 2 %.
    """
    _, _, p = packed
    c = p.contacts
    f = c.normal_force[:, None] * c.branch / np.linalg.norm(c.branch, axis=1)[:, None]
    sigma = np.einsum("ci,cj->ij", f, c.branch) / p.volume
    np.testing.assert_allclose(np.trace(sigma) / 3, np.trace(p.stress) / 3, rtol=0.02)


@pytest.mark.engine
@engine
def test_same_seed_same_packing(packed, tmp_path):
    scene, _, p1 = packed
    p2 = pack(small_scene(), tmp_path / "again.h5")
    assert p2.n_particles == p1.n_particles
    np.testing.assert_allclose(p2.box_lengths, p1.box_lengths, rtol=1e-12)
    np.testing.assert_allclose(p2.positions, p1.positions, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(p2.radii, p1.radii)
    assert len(p2.contacts) == len(p1.contacts)


def test_initial_cloud_is_seeded_and_loose():
    s = small_scene(seed=5)
    a = drv.initial_cloud(s)
    b = drv.initial_cloud(small_scene(seed=5))
    c = drv.initial_cloud(small_scene(seed=6))
    np.testing.assert_array_equal(a[0], b[0])
    assert not np.allclose(a[0], c[0])
    pos, d, mat, edge = a
    assert np.all((pos >= 0) & (pos < edge))
    phi = np.sum(np.pi / 6 * d ** 3) / edge ** 3
    assert phi == pytest.approx(s.compression["initial_solid_fraction"], rel=1e-9)
    geo = contacts_from_geometry(pos, d / 2, np.zeros(3), np.full(3, edge), [True] * 3)
    assert len(geo) == 0  # no initial contacts
    dd, mm = s.sample_particles()
    np.testing.assert_array_equal(d, dd)
    np.testing.assert_array_equal(mat, mm)


def test_render_writes_deck_data_and_meta(tmp_path):
    s = small_scene()
    deck = drv.render(s, tmp_path)
    text = deck.read_text()
    assert "hard_particles  yes" in text
    assert "pair_style      gran model hertz tangential history" in text
    assert f"timestep        {s.timestep():.17g}" in text
    meta = json.loads((tmp_path / drv.META).read_text())
    assert [m[0] for m in meta["materials"]] == s.material_names
    assert meta["materials"][0][1]["young"] == s.materials["glass"]["young"]
    data = (tmp_path / drv.DATA).read_text().splitlines()
    assert data[2] == f"{s.counts().sum()} atoms"
    with pytest.raises(SceneError, match="unknown LIGGGHTS deck option"):
        drv.render(s, tmp_path / "x", options={"no_such_option": 1})


def test_render_auto_density_scale(tmp_path):
    """density_scale 'auto' scales the glass density in the data file and the step."""
    s = small_scene(density_scale="auto")
    scale = s.density_scales()["glass"]
    # glass Rayleigh time equal to rubber's at the smallest radii of both
    rg, rr = 1.06e-4, 1.25e-4
    g, r = s.materials["glass"], s.materials["rubber"]

    def rayleigh(mat, radius):
        return (np.pi * radius * np.sqrt(mat["density"] / mat["shear_modulus"])
                / (0.1631 * mat["poisson"] + 0.8766))

    assert scale == pytest.approx((rayleigh(r, rr) / rayleigh(g, rg)) ** 2, rel=1e-12)
    assert s.density_scales()["rubber"] == 1.0
    drv.render(s, tmp_path)
    rows = [ln.split() for ln in (tmp_path / drv.DATA).read_text().splitlines()[12:] if ln.strip()]
    dens = {int(t): float(rho) for _, t, _, rho, *_ in rows}
    assert dens[1] == pytest.approx(g["density"] * scale, rel=1e-12)
    assert dens[2] == pytest.approx(r["density"], rel=1e-12)
    assert s.timestep() > small_scene().timestep()


@pytest.mark.engine
@engine
def test_timeout_names_log_and_leaves_no_output(tmp_path):
    out = tmp_path / "t.h5"
    with pytest.raises(EngineTimeoutError) as info:
        pack(small_scene(), out, timeout=1.0)
    assert str(out.with_suffix(".log")) in str(info.value)
    assert not out.exists()
    assert not list(tmp_path.glob("*.h5*"))


@pytest.mark.engine
@engine
def test_deck_that_stops_early_in_a_reused_directory_is_an_error(tmp_path):
    """LIGGGHTS exits 0 when a deck ends early (or after catching SIGTERM); the dumps of
    an earlier run in the same directory must not pass for this one's."""
    from pyetc.engines import run_deck

    scene = small_scene(particles=100)
    drv.render(scene, tmp_path)
    for name in (drv.STATE, drv.PARTICLE_DUMP, drv.CONTACT_DUMP):
        shutil.copy(DATA / name, tmp_path / name)          # a finished earlier run
    deck = (tmp_path / drv.DECK).read_text().splitlines()
    first_run = next(k for k, ln in enumerate(deck) if ln.startswith("run "))
    (tmp_path / drv.DECK).write_text("\n".join(deck[:first_run]) + "\n")
    with pytest.raises(EngineError, match="PYETC_DONE|final state"):
        run_deck(scene, tmp_path, log_path=tmp_path / "engine.log")
    assert not (tmp_path / drv.STATE).exists() and not (tmp_path / "pyetc-run.json").exists()


def test_exit_codes_are_described():
    from pyetc.engines.runner import describe_exit

    assert describe_exit(1) == "exit code 1"
    assert describe_exit(-9) == "killed by signal SIGKILL"
    assert "SIGKILL" in describe_exit(137)


def test_a_failed_render_leaves_no_earlier_log_beside_the_output(tmp_path):
    # an earlier run's packing was removed but its log stayed, as if this run's
    import copy

    from pyetc.errors import SceneError

    out = tmp_path / "m.h5"
    out.write_bytes(b"an earlier packing")
    out.with_suffix(".log").write_text("LIGGGHTS (3.8.0) ... an earlier, successful run\n")
    raw = copy.deepcopy(small_scene(particles=150).raw)
    raw["compression"]["initial_solid_fraction"] = 0.5        # the cloud cannot be placed
    scene = scene_from_dict(raw)                   # valid: the failure is the render's
    with pytest.raises(SceneError, match="initial_solid_fraction"):
        pack(scene, out)
    assert not out.exists()
    log = out.with_suffix(".log").read_text()
    assert "earlier" not in log and "rendering the deck" in log


def test_a_limit_beyond_the_timers_range_is_no_limit(tmp_path):
    # threading.Timer dies of an OverflowError beyond TIMEOUT_MAX (292 years): a
    # traceback from its thread, and the run went on unlimited (the runner, not an engine)
    import threading

    from pyetc.engines.runner import run_engine

    died = []
    old, threading.excepthook = threading.excepthook, died.append
    try:
        out = run_engine(["sh", "-c", "echo done"], cwd=tmp_path, log_path=tmp_path / "x.log",
                         timeout=1e300, engine="sh")
    finally:
        threading.excepthook = old
    assert died == [] and out["returncode"] == 0
    assert "done" in (tmp_path / "x.log").read_text()


@pytest.mark.engine
@engine
def test_pressure_not_reached_is_no_equilibrium(tmp_path):
    """max_steps too small: the deck reports PYETC_FAIL, the driver NoEquilibriumError."""
    out = tmp_path / "m.h5"
    # a packing left from an earlier run must not survive beside this run's failure log
    out.write_bytes(b"an earlier packing")
    with pytest.raises(NoEquilibriumError) as info:
        pack(small_scene(max_steps=1000), out)
    assert str(out.with_suffix(".log")) in str(info.value)
    # one line naming the cause and the setting; the log holds the rest
    assert "no equilibrium within engine_options.max_steps=1000" in str(info.value)
    assert "\n" not in str(info.value)
    assert not out.exists()
    # the PYETC_FAIL line is in the kept log
    assert "PYETC_FAIL no_equilibrium" in out.with_suffix(".log").read_text()


@pytest.mark.engine
@engine
def test_engine_error_names_log(tmp_path):
    """LIGGGHTS itself failing (here: no deck in the run directory) is an EngineError."""
    log = tmp_path / "e.log"
    with pytest.raises(EngineError) as info:
        drv.run(small_scene(), tmp_path, timeout=60, log_path=log)
    assert str(log) in str(info.value)
    assert "exit code 1" in str(info.value)
    assert not (tmp_path / drv.PARTICLE_DUMP).exists()


@pytest.mark.engine
@engine
def test_liggghts_error_line_is_engine_error(tmp_path):
    """An ERROR line from LIGGGHTS (here a deck asking for a fix style that does not
    exist, inserted before the run) fails the run even before any dump is written."""
    s = small_scene()
    deck = drv.render(s, tmp_path)
    text = deck.read_text().replace("fix integr all nve/sphere",
                                    "fix integr all nve/sphere\nfix bad all no_such_style")
    deck.write_text(text)
    log = tmp_path / "bad.log"
    with pytest.raises(EngineError, match="ERROR") as info:
        drv.run(s, tmp_path, timeout=60, log_path=log)
    assert str(log) in str(info.value)
    assert not (tmp_path / drv.PARTICLE_DUMP).exists()


# ------------------------------------------------------------ hard corners
#: The corners of the study that failed or were slowest with the first deck: glass only
#: (the servo fell into a 10 Pa <-> 2e5 Pa limit cycle and never converged), rubber only
#: with glass declared first (LIGGGHTS refused the deck: no atom of type 1), R_D 4 at
#: F 0.6 (few large rubber spheres among many glass beads) and R_D 0.25 at F 0.4.
CORNERS = [("R1", 1.0, 300), ("R1", 0.0, 300), ("R4", 0.6, 1000), ("R025", 0.4, 300)]


@pytest.mark.engine
@engine
@pytest.mark.parametrize("rubber,f,n", CORNERS,
                         ids=[f"{r}-F{round(100 * f)}-N{n}" for r, f, n in CORNERS])
def test_hard_corners_converge(tmp_path, rubber, f, n):
    s = study_scene(rubber, f, n)
    p = pack(s, tmp_path / "c.h5")
    diag = np.diag(p.stress)
    target = s.compression["pressure"]
    assert np.all(np.abs(diag - target) <= s.compression["tolerance"] * target), diag
    run = json.loads(p.attrs["run_info"])
    assert run["unbalanced"] < s.compression["unbalanced"]
    assert p.n_particles == s.counts().sum()
    # the materials in use, whatever the deck's type numbering
    used = {c.material for c in s.components}
    assert {p.material_names[k] for k in np.unique(p.material)} == used
    np.testing.assert_array_equal(np.sort(p.radii), np.sort(0.5 * s.sample_particles()[0]))
    assert 0.3 < p.porosity() < 0.5
    assert p.coordination() > 3.5
    assert 0 < overlap_fraction(p) < MAX_OVERLAP_FRACTION


def test_rubber_only_deck_numbers_used_material_first(tmp_path):
    """Deck type 1 must be a material in use; the reader maps types back by name."""
    s = study_scene("R1", 0.0, 300)
    drv.render(s, tmp_path)
    meta = json.loads((tmp_path / drv.META).read_text())
    assert meta["type_of_material"] == {"rubber": 1, "glass": 2}
    assert [m[0] for m in meta["materials"]] == ["glass", "rubber"]  # scene order kept
    rows = (tmp_path / drv.DATA).read_text().split("Atoms\n\n", 1)[1].splitlines()
    assert {int(r.split()[1]) for r in rows if r.strip()} == {1}


def test_servo_gain_is_capped_by_the_hertz_strain(tmp_path):
    """Once loaded, one servo update may not strain the box by more than cap_share x the
    Hertz contact strain of the stiffest material in use (the glass limit cycle came
    from updates of 1e-3 strain against glass contact strains of 4e-5)."""
    s = study_scene("R1", 1.0, 300)
    eps = drv.hertz_strain(s)
    assert 2e-5 < eps < 8e-5  # glass at 10 kPa
    assert 1e-3 < drv.hertz_strain(study_scene("R1", 0.0, 300)) < 1e-2  # rubber
    deck = drv.render(s, tmp_path).read_text()
    kjam = float(next(ln.split()[3] for ln in deck.splitlines()
                      if ln.startswith("variable kjam ")))
    o = drv.DEFAULT_OPTIONS
    every = json.loads((tmp_path / drv.META).read_text())["deform_every_steps"]
    assert kjam * s.timestep() * every == pytest.approx(o["cap_share"] * eps, rel=1e-9)


def test_default_step_and_servo_period(tmp_path):
    """With glass in the scene the default step is the contact bound, a glass Hertz
    period / 32 = 0.6 t_R = 3.54 protocol steps (below 0.7 t_R): the servo acts every
    integration step (3.54 instead of the reference 5 protocol steps, still shorter),
    a chunk of 1000 protocol steps is 283 steps and a relaxation round 2 chunks. The
    old default 0.425 t_R was exactly 2.5 protocol steps (servo every 2 steps, chunks
    of 400)."""
    s = study_scene("R4", 0.6, 1000)
    drv.render(s, tmp_path / "default")
    meta = json.loads((tmp_path / "default" / drv.META).read_text())
    assert meta["timestep"] == pytest.approx(s.contact_timestep(), rel=1e-12)
    assert 0.55 < meta["timestep"] / s.rayleigh_timestep() < 0.65
    assert meta["timestep"] / meta["reference_timestep"] == pytest.approx(3.54, abs=0.01)
    assert (meta["deform_every_steps"], meta["chunk_steps"], meta["relax_steps"]) == (1, 283, 566)
    old = study_scene("R4", 0.6, 1000, timestep_factor=0.425)
    drv.render(old, tmp_path / "old")
    meta = json.loads((tmp_path / "old" / drv.META).read_text())
    assert meta["timestep"] == pytest.approx(2.5 * meta["reference_timestep"], rel=1e-12)
    assert (meta["deform_every_steps"], meta["chunk_steps"], meta["relax_steps"]) == (2, 400, 800)


def _deck_variables(deck):
    out = {}
    for ln in deck.splitlines():
        parts = ln.split()
        if len(parts) == 4 and parts[0] == "variable" and parts[2] == "equal":
            try:
                out[parts[1]] = float(parts[3])
            except ValueError:
                pass
    return out


@pytest.mark.parametrize("factor", [0.17, 0.35, 0.5, 0.7])
def test_time_step_factor_keeps_the_physical_protocol(tmp_path, factor):
    """timestep_factor changes the integration step only: servo gains and the damping
    coefficients are the same rates in 1/s; the servo period, chunks and relaxation
    rounds cover the same physical time to within one integration step (servo) or one
    servo period (chunks), and one servo update strains the box by at most cap_share
    Hertz strains."""
    # steps_per_contact 10: the Rayleigh factor alone sets the step here
    ref = study_scene("R4", 0.6, 1000, timestep_factor=0.17, steps_per_contact=10)
    s = study_scene("R4", 0.6, 1000, timestep_factor=factor, steps_per_contact=10)
    dref = drv.render(ref, tmp_path / "ref").read_text()
    d = drv.render(s, tmp_path / "s").read_text()
    assert drv.reference_timestep(s) == pytest.approx(drv.reference_timestep(ref), rel=1e-12)
    assert s.timestep() == pytest.approx(ref.timestep() * factor / 0.17, rel=1e-12)
    vref, v = _deck_variables(dref), _deck_variables(d)
    for name in ("k", "kmax", "kmin"):
        assert v[name] == pytest.approx(vref[name], rel=1e-12), name
    damp = [ln for ln in d.splitlines() if ln.startswith("fix damp all viscous")]
    assert damp == [ln for ln in dref.splitlines() if ln.startswith("fix damp all viscous")]
    meta = json.loads((tmp_path / "s" / drv.META).read_text())
    every = meta["deform_every_steps"]
    dt0 = drv.reference_timestep(s)
    assert abs(every * s.timestep() - drv.DEFAULT_OPTIONS["deform_every"] * dt0) \
        <= 0.5 * s.timestep() * (1 + 1e-12)
    eps = drv.hertz_strain(s)
    assert v["kjam"] * every * s.timestep() == pytest.approx(
        drv.DEFAULT_OPTIONS["cap_share"] * eps, rel=1e-12)
    chunk_time = meta["chunk_steps"] * s.timestep()
    ref_time = drv.DEFAULT_OPTIONS["chunk"] * ref.timestep()
    assert abs(chunk_time - ref_time) <= 0.5 * every * s.timestep() * (1 + 1e-12)
    assert meta["chunk_steps"] % every == 0
    assert meta["relax_steps"] == meta["chunk_steps"] * (
        drv.DEFAULT_OPTIONS["relax_steps"] // drv.DEFAULT_OPTIONS["chunk"])
    assert f"run {meta['chunk_steps']} post no" in d


# ------------------------------------------------------------------ walls
def test_render_walls_writes_six_meshes_inside_the_box(tmp_path):
    s = study_scene("R1", 0.4, 300, tolerance=0.01)
    s = scene_from_dict({**s.raw, "boundary": "walls"})
    text = drv.render(s, tmp_path).read_text()
    assert "boundary        f f f" in text
    assert text.count("mesh/surface/stress file") == 6
    data = (tmp_path / drv.DATA).read_text().splitlines()
    assert data[3] == "3 atom types"  # glass, rubber, wall
    lo, hi = (float(x) for x in data[5].split()[:2])
    # friction matrix: the wall type (3) has friction 0 against every type
    fric = next(ln for ln in text.splitlines() if "coefficientFriction" in ln).split()[7:]
    m = np.array(fric, float).reshape(3, 3)
    assert np.all(m[2] == 0) and np.all(m[:, 2] == 0) and m[0, 0] > 0
    pos, d, _, edge = drv.initial_cloud(s)
    for k, wid in enumerate(drv.WALL_IDS):
        rows = [ln.split() for ln in (tmp_path / f"{wid}.stl").read_text().splitlines()
                if ln.strip().startswith("vertex")]
        v = np.array([r[1:] for r in rows], float)
        assert v.shape == (6, 3)
        assert np.all((v > lo) & (v < hi))  # LIGGGHTS refuses mesh nodes outside the box
        ax = k // 2
        w = v[0, ax]
        assert np.all(v[:, ax] == w)
        # walls start just clear of every particle
        if k % 2 == 0:
            assert np.all(pos[:, ax] - d / 2 > w)
        else:
            assert np.all(pos[:, ax] + d / 2 < w)



def test_render_walls_take_the_stiffest_material_in_use(tmp_path):
    # rubber only, glass declared and unused: the wall type was glass (stiffest declared)
    raw = study_scene("R1", 0.4, 300, tolerance=0.01).as_dict()
    raw["boundary"] = "walls"
    raw["components"] = [c for c in raw["components"] if c["material"] == "rubber"]
    raw["components"][0]["volume_fraction"] = 1.0
    s = scene_from_dict(raw)
    text = drv.render(s, tmp_path).read_text()
    young = next(ln for ln in text.splitlines() if "youngsModulus" in ln).split()[6:]
    # types: rubber (in use) 1, glass 2, wall 3
    assert float(young[2]) == s.materials["rubber"]["young"]
    assert "on rubber" in text


@pytest.fixture(scope="module")
def packed_walls(tmp_path_factory):
    if not have_liggghts():
        pytest.skip("LIGGGHTS not installed")
    s = study_scene("R1", 0.4, 300, tolerance=0.01)
    s = scene_from_dict({**s.raw, "boundary": "walls"})
    work = tmp_path_factory.mktemp("walls")
    p = pack(s, work / "w.h5", workdir=work / "run", keep_workdir=True)
    return s, work, p


@pytest.mark.engine
@engine
def test_walls_pack_reaches_target_wall_stress(packed_walls):
    s, work, p = packed_walls
    assert not np.any(p.periodic)
    walls = p.attrs["wall_stress"]
    assert np.all(np.abs(walls - 1e4) <= 0.01 * 1e4), walls
    # the stress is S2 of walls.dump: the walls' normal stresses on its diagonal, to the
    # packing's residual imbalance (6e-5 on the recorded run)
    assert "eq. S2" in p.attrs["stress_source"] and p.attrs["wall_contacts"] > 50
    np.testing.assert_allclose(np.diag(p.stress), walls, rtol=1e-3)
    # frictionless walls add no shear traction: the shear is the particle contacts' (S1
    # of contacts.dump; the deck's contact virial, of the step before, is 4e-5 P off)
    from pyetc.readers.dump import read_particle_dump

    run = work / "run"
    tom = json.loads((run / drv.META).read_text())["type_of_material"]
    s1 = read_particle_dump(run / drv.PARTICLE_DUMP, types=sorted(tom, key=tom.get),
                            box=np.column_stack([p.box_lo, p.box_hi]).ravel().tolist(),
                            contacts=run / drv.CONTACT_DUMP,
                            contact_keywords=list(drv.CONTACT_KEYWORDS)).stress
    off = np.triu_indices(3, 1)
    np.testing.assert_allclose(p.stress[off], s1[off], rtol=1e-9)
    virial = drv.read_state(run / drv.STATE)["virial"]
    np.testing.assert_allclose(p.stress[off], virial[off], atol=1e-4 * walls.mean())
    # every particle between the walls (up to its overlap with the wall)
    lo = p.positions - p.radii[:, None] - p.box_lo
    hi = p.box_hi - (p.positions + p.radii[:, None])
    assert min(lo.min(), hi.min()) > -0.05 * p.radii.min()
    assert 0.3 < p.porosity() < 0.55
    assert p.coordination() > 3.5
    assert_contacts_match_geometry(p)


@pytest.mark.engine
@engine
def test_walls_hold_the_particles_pressed_against_them(packed_walls):
    """A packing between real walls: the walls' boundary sets (band of one radius) are
    the particles that touch each wall, whose centres lie r - overlap from it."""
    from pyetc.etc import boundary_sets, solve_walls
    from pyetc.network import build_network

    s, work, p = packed_walls
    net = build_network(p, "bob", radius="hertz")
    for ax, name in enumerate("xyz"):
        bottom, top = boundary_sets(p.positions, p.radii, p.box_lo, p.box_hi, ax)
        gap_lo = p.positions[:, ax] - p.radii - p.box_lo[ax]
        gap_hi = p.box_hi[ax] - p.positions[:, ax] - p.radii
        # held: exactly the particles the wall presses (overlap > 0), a few per wall
        np.testing.assert_array_equal(bottom, gap_lo < 0)
        np.testing.assert_array_equal(top, gap_hi < 0)
        assert bottom.sum() > 5 and top.sum() > 5
        res = solve_walls(p, net, axis=name)
        assert res.k_eff > 0 and res.flux_balance < 1e-8 and res.band == 1.0


@pytest.mark.engine
@engine
def test_walls_stress_agrees_with_contact_virial(packed_walls):
    """Static balance of every particle (sum_i x_i (x) F_i = 0) ties the particle-particle
    virial to the wall forces: per axis, virial stress = wall stress x (L - 2 r_w) / L,
    r_w the radius of the wall-touching particles (mean radius here, polydispersity
    makes the 3 % tolerance)."""
    s, work, p = packed_walls
    st = drv.read_state(work / "run" / drv.STATE)
    assert st["boundary"] == "walls"
    L = p.box_lengths
    pred = np.diag(p.stress) * (1 - 2 * p.radii.mean() / L)
    np.testing.assert_allclose(np.diag(st["virial"]), pred, rtol=0.03)
    # the virial from the dumped contacts (normal forces) matches the deck's virial
    c = p.contacts
    f = c.normal_force[:, None] * c.branch / np.linalg.norm(c.branch, axis=1)[:, None]
    sigma = np.einsum("ci,cj->ij", f, c.branch) / p.volume
    np.testing.assert_allclose(np.trace(sigma) / 3, np.trace(st["virial"]) / 3, rtol=0.02)


@pytest.mark.engine
@engine
def test_a_walls_run_dump_imports_between_its_walls(packed_walls):
    """The particle dump alone (pyetc import liggghts FILE, as for another deck's run):
    the header box holds the walls' margin, so the packing spans the spheres' extent,
    which is the walls' box up to the spheres' overlaps with the walls."""
    from pyetc.readers.dump import read_particle_dump

    s, work, p = packed_walls
    run = work / "run"
    tom = json.loads((run / drv.META).read_text())["type_of_material"]
    d = read_particle_dump(run / drv.PARTICLE_DUMP, types=sorted(tom, key=tom.get))
    assert not d.periodic.any() and d.attrs["engine"] == "liggghts-dump"
    np.testing.assert_array_equal(d.ids, p.ids)
    assert d.material_names == p.material_names
    np.testing.assert_array_equal(d.material, p.material)
    # the header's box is wider than the walls by the deck's margin
    bounds = drv.read_snapshot(run / drv.PARTICLE_DUMP, "atoms", ())[0]["bounds"]
    assert np.all(bounds[:, 0] < p.box_lo - p.radii.max()) and \
        np.all(bounds[:, 1] > p.box_hi + p.radii.max())
    assert np.all(np.abs(d.box_lo - p.box_lo) < 0.05 * p.radii.min())
    assert np.all(np.abs(d.box_hi - p.box_hi) < 0.05 * p.radii.min())
    assert abs(d.porosity() - p.porosity()) < 0.01 * p.porosity()
    # the geometry gives the engine's contact list
    key = lambda q: {(min(a, b), max(a, b)) for a, b in zip(q.ids[q.contacts.i].tolist(),
                                                               q.ids[q.contacts.j].tolist())}
    assert key(d) == key(p)


@pytest.mark.engine
@engine
def test_a_walls_run_contacts_dump_gives_the_engine_contacts_and_virial(packed_walls):
    """Both dumps of the run (pyetc import liggghts FILE --contacts ..., as for another
    deck's): the engine's own contact list, and S1 over the walls' box is the deck's
    contact virial."""
    from pyetc.readers.dump import read_particle_dump

    s, work, p = packed_walls
    run = work / "run"
    tom = json.loads((run / drv.META).read_text())["type_of_material"]
    box = np.column_stack([p.box_lo, p.box_hi]).ravel().tolist()
    d = read_particle_dump(run / drv.PARTICLE_DUMP, types=sorted(tom, key=tom.get), box=box,
                           contacts=run / drv.CONTACT_DUMP,
                           contact_keywords=list(drv.CONTACT_KEYWORDS))
    key = lambda q: dict(zip(zip(q.ids[q.contacts.i].tolist(), q.ids[q.contacts.j].tolist()),
                             range(len(q.contacts))))
    kd, kp = key(d), key(p)
    assert kd.keys() == kp.keys() and len(kd) > 300
    order = [kd[k] for k in kp]
    for field in ("overlap", "normal_force", "area"):
        np.testing.assert_array_equal(getattr(d.contacts, field)[order],
                                      getattr(p.contacts, field)[list(kp.values())])
    # (measured 9e-8 apart)
    assert np.trace(d.stress) / 3 == pytest.approx(p.attrs["contact_virial_pressure"], rel=1e-6)
    # with the deck's wall contacts (walls.dump), eq. S2 is the stress on the walls, which
    # the particle contacts alone miss by 2 r / L (measured within 6e-5 of it)
    w = read_particle_dump(run / drv.PARTICLE_DUMP, types=sorted(tom, key=tom.get), box=box,
                           contacts=run / drv.CONTACT_DUMP,
                           contact_keywords=list(drv.CONTACT_KEYWORDS),
                           wall_contacts=run / drv.WALL_DUMP,
                           wall_contact_keywords=list(drv.WALL_KEYWORDS))
    assert w.attrs["wall_contacts"] == p.attrs["wall_contacts"]
    np.testing.assert_allclose(np.diag(w.stress), p.attrs["wall_stress"], rtol=1e-3)
    np.testing.assert_allclose(np.diag(w.stress), np.diag(p.stress), rtol=1e-12)
    assert np.all(np.diag(d.stress) < (1 - 0.05) * p.attrs["wall_stress"])


@pytest.mark.engine
@engine
def test_frictionless_walls_carry_no_tangential_force_but_the_compute_reports_some(tmp_path):
    """Why a walls run's S2 takes the normal parts of walls.dump: in the dynamics the
    meshes (friction 0) carry no tangential force at all, the mesh/surface/stress totals
    before the final ``run 0`` have zero tangential components; the compute
    wall/gran/local re-evaluates the contacts with the history LIGGGHTS zeroed and
    reports tangential damping, which ``run 0`` then adds to the meshes' totals once more
    (their normal totals double). The recorded run's scene (150 particles, seed 7)."""
    s = study_scene("R1", 0.4, 150, seed=7, tolerance=0.01)
    s = scene_from_dict({**s.raw, "boundary": "walls"})
    drv.render(s, tmp_path)
    deck = (tmp_path / drv.DECK).read_text()
    walls = ["wxlo", "wxhi", "wylo", "wyhi", "wzlo", "wzhi"]
    lines = [f"variable t{w}{k} equal f_{w}[{k}]" for w in walls for k in (1, 2, 3)]
    show = " ".join(f"${{t{w}{k}}}" for w in walls for k in (1, 2, 3))
    assert deck.count("\nrun 0\n") == 1
    deck = deck.replace("\nrun 0\n", "\n" + "\n".join(lines) + f'\nprint "MESH_BEFORE {show}"'
                        f'\nrun 0\nprint "MESH_AFTER {show}"\n')
    (tmp_path / drv.DECK).write_text(deck)
    drv.run(s, tmp_path, timeout=300, log_path=tmp_path / "log.txt")
    log = (tmp_path / "log.txt").read_text()

    def totals(tag):
        line = [ln for ln in log.splitlines() if ln.startswith(tag)][-1]
        return np.array(line.split()[1:], float).reshape(6, 3)

    before, after = totals("MESH_BEFORE"), totals("MESH_AFTER")
    normal = np.eye(3, dtype=bool)[[0, 0, 1, 1, 2, 2]]
    assert np.all(before[~normal] == 0.0) and np.all(np.abs(before[normal]) > 0)
    _, values, _ = drv.read_pair_dump(tmp_path / drv.WALL_DUMP, drv.WALL_KEYWORDS, wall=True)
    force = np.column_stack([values[f"f{a}"] for a in "xyz"])
    mesh = values["mesh"].astype(int)
    dumped = -np.array([force[mesh == k].sum(axis=0) for k in range(6)])
    # the dump's normal totals are the dynamics' (its normal damping, of the step's end
    # velocities, moves them by 7e-8), its tangential ones are not zero
    np.testing.assert_allclose(dumped[normal], before[normal], rtol=1e-6)
    # (measured: up to 1.4 % of the normal totals)
    assert np.abs(dumped[~normal]).max() > 1e-3 * np.abs(before[normal]).mean()
    np.testing.assert_allclose(after, before + dumped, rtol=1e-9,
                               atol=1e-9 * np.abs(before).max())


@pytest.mark.engine
@engine
@pytest.mark.parametrize("keywords, compute", [
    # keywords in another order than the compute writes them
    (["delta", "force", "id", "pos"], "compute pl all pair/gran/local delta force id pos"),
    # none: pos vel id force torque history (3 for hertz with tangential history)
    # contactArea
    (["pos", "vel", "id", "force", "torque", "history:3", "contactArea"],
     "compute pl all pair/gran/local"),
])
def test_a_contacts_dump_of_another_deck_gives_hertz_forces(tmp_path, keywords, compute):
    """Two glass beads pressed 2e-8 m into each other, a third apart, in a deck that is
    not pyetc's, dumped with LIGGGHTS' default 6 digits: the contact, its force
    F = 4/3 Y* sqrt(R*) delta^1.5 and the stress F d / V along the pair."""
    import subprocess

    from pyetc.cli import main
    from pyetc.packing import read_packing
    from pyetc.readers.pair_local import pair_columns

    width = len(pair_columns(keywords))
    deck = tmp_path / "in.t"
    deck.write_text("\n".join([
        "atom_style granular", "atom_modify map array sort 0 0", "boundary p p p",
        "newton off", "communicate single vel yes", "units si", "hard_particles yes",
        "region reg block 0 0.001 0 0.001 0 0.001 units box", "create_box 1 reg",
        "neighbor 0.0001 bin",
        "fix m1 all property/global youngsModulus peratomtype 6.3e10",
        "fix m2 all property/global poissonsRatio peratomtype 0.25",
        "fix m3 all property/global coefficientRestitution peratomtypepair 1 0.5",
        "fix m4 all property/global coefficientFriction peratomtypepair 1 0.5",
        "pair_style gran model hertz tangential history", "pair_coeff * *",
        "create_atoms 1 single 0.000512345678 0.000523456789 0.000534567891 units box",
        "create_atoms 1 single 0.000762325678 0.000523456789 0.000534567891 units box",
        "create_atoms 1 single 0.000012345678 0.000523456789 0.000534567891 units box",
        "set atom * diameter 0.00025 density 2500", "fix integr all nve/sphere",
        "timestep 1e-9", compute,
        "dump d all custom 1 t.dump id type x y z radius",
        "dump c all local 1 c.dump " + " ".join(f"c_pl[{k}]" for k in range(1, width + 1)),
        "run 0", ""]))
    run = subprocess.run([drv.EXECUTABLE, "-in", deck.name], cwd=tmp_path, capture_output=True,
                         text=True, timeout=120)
    assert run.returncode == 0, run.stdout[-2000:]
    out = tmp_path / "p.h5"
    assert main(["import", "liggghts", str(tmp_path / "t.dump"), "--material", "glass",
                 "--contacts", str(tmp_path / "c.dump"), "--contact-keywords", *keywords,
                 "-o", str(out)]) == 0
    p = read_packing(out)
    assert len(p.contacts) == 1 and sorted(p.ids[[p.contacts.i[0], p.contacts.j[0]]]) == [1, 2]
    r, young, nu = 1.25e-4, 6.3e10, 0.25
    y_star = young / (2 * (1 - nu ** 2))
    d = 0.000762326 - 0.000512346            # the written centres' distance
    delta = 2 * r - d
    assert p.contacts.overlap[0] == pytest.approx(delta, rel=1e-5)
    force = 4 / 3 * y_star * np.sqrt(r / 2) * delta ** 1.5
    assert p.contacts.normal_force[0] == pytest.approx(force, rel=1e-4)
    expected = np.zeros((3, 3))
    expected[0, 0] = force * d / 1e-9
    np.testing.assert_allclose(p.stress, expected, rtol=1e-4, atol=1e-6 * expected[0, 0])
    if "contactArea" in keywords:
        assert p.contacts.area[0] == pytest.approx(np.pi * (r * delta - delta ** 2 / 4), rel=1e-4)


@pytest.mark.engine
@engine
def test_a_default_dump_custom_is_read_and_its_six_digits_reported(tmp_path, caplog):
    """LIGGGHTS' dump custom without dump_modify format writes %g: two glass beads
    pressed 2e-8 m into each other in a 1 mm cell come back rounded to 1e-9 m."""
    import logging
    import subprocess

    from pyetc.readers.dump import read_particle_dump

    deck = tmp_path / "in.t"
    deck.write_text("\n".join([
        "atom_style granular", "atom_modify map array sort 0 0", "boundary p p f",
        "newton off", "communicate single vel yes", "units si",
        "region reg block 0 0.001 0 0.001 0 0.001 units box", "create_box 1 reg",
        "create_atoms 1 single 0.000512345678 0.000523456789 0.000534567891 units box",
        "create_atoms 1 single 0.000762325678 0.000523456789 0.000534567891 units box",
        "set atom * diameter 0.00025 density 2500",
        "dump d all custom 1 t.dump id type x y z radius", "run 0", ""]))
    run = subprocess.run([drv.EXECUTABLE, "-in", deck.name], cwd=tmp_path, capture_output=True,
                         text=True, timeout=120)
    assert run.returncode == 0, run.stdout[-2000:]
    with caplog.at_level(logging.WARNING, logger="pyetc.readers"):
        p = read_particle_dump(tmp_path / "t.dump", material="glass")
    assert p.periodic.tolist() == [True, True, False]
    assert p.attrs["written_digits"] == 6 and len(p.contacts) == 1
    # 0.25 mm - (0.000762326 - 0.000512346) m: the written 6 digits give 2e-8 m
    assert p.contacts.overlap[0] == pytest.approx(2.0e-8, rel=1e-6)
    assert any("written with 6 significant digits" in r.getMessage() for r in caplog.records)


# --------------------------------------------------------- MPI and lost atoms
@pytest.mark.engine
@engine
@pytest.mark.skipif(shutil.which("mpirun") is None, reason="mpirun not installed")
def test_pack_with_two_mpi_ranks(tmp_path):
    """The cloud comes from a data file, so two ranks see every particle and converge."""
    s = study_scene("R1", 0.4, 300, tolerance=0.01)
    p = pack(s, tmp_path / "mpi.h5", np_=2)
    assert p.attrs["mpi_ranks"] == 2
    assert p.n_particles == s.counts().sum()
    diag = np.diag(p.stress)
    assert np.all(np.abs(diag - 1e4) <= 100), diag
    assert p.coordination() > 3.5
    assert "-np 2" in Path(tmp_path / "mpi.log").read_text().splitlines()[0]
    assert_contacts_match_geometry(p)


@pytest.mark.engine
@engine
def test_lost_atoms_is_lost_particles_error(tmp_path):
    """Atoms leaving a non-periodic box make LIGGGHTS stop with 'Lost atoms': here the x
    boundaries of the rendered deck are made fixed (f) and every atom is given 10 m/s
    along x, so they leave within the first thermo interval."""
    s = small_scene()
    deck = drv.render(s, tmp_path)
    text = deck.read_text().replace("boundary        p p p", "boundary        f p p")
    text = text.replace("fix integr all nve/sphere",
                        "fix integr all nve/sphere\nvelocity all set 10.0 0 0")
    deck.write_text(text)
    log = tmp_path / "lost.log"
    with pytest.raises(LostParticlesError) as info:
        drv.run(s, tmp_path, timeout=60, log_path=log)
    assert str(log) in str(info.value)
    assert "Lost atoms" in log.read_text()
    assert not (tmp_path / drv.PARTICLE_DUMP).exists()


# ----------------------------------------------------------- recorded dumps
@pytest.fixture
def recorded(tmp_path):
    d = tmp_path / "rec"
    shutil.copytree(DATA, d)
    return d


def test_read_recorded_output_without_scene(recorded):
    p = drv.read_output(recorded)
    meta = json.loads((recorded / drv.META).read_text())
    assert p.n_particles == meta["n_particles"]
    # the step the deck ran with, as pack records it (a plain import had none)
    assert p.attrs["timestep"] == meta["timestep"] > 0 and p.attrs["steps"] > 0
    assert p.material_names == [m[0] for m in meta["materials"]]
    assert p.material_property("young")[0] == meta["materials"][0][1]["young"]
    assert np.all(p.periodic)
    assert np.all(np.isfinite(p.stress))
    assert np.trace(p.stress) / 3 == pytest.approx(1e4, rel=0.01)
    assert_contacts_match_geometry(p)
    # ids sorted, contacts are row indices
    assert np.all(np.diff(p.ids) > 0)
    assert p.contacts.i.max() < p.n_particles


def test_import_with_scene_records_no_provenance_the_directory_lacks(recorded, tmp_path):
    # this run's sidecar predates the template hash: the packing must not claim the
    # installed templates' hash for it (nor the installed engine's version)
    from pyetc.engines import finalize

    meta = json.loads((recorded / drv.META).read_text())
    assert "template_hash" not in meta
    p = finalize(small_scene(seed=7, particles=150), recorded, tmp_path / "p.h5")
    assert "template_hash" not in p.attrs and "engine_version" not in p.attrs
    assert p.attrs["deck"] == (recorded / drv.DECK).read_text()


def test_import_refuses_an_output_that_is_its_scene(recorded, tmp_path, capsys):
    # the packing replaced the scene file it was checked against (exit 0)
    from pyetc.cli import main

    scene = tmp_path / "scene.yaml"
    text = small_scene(seed=7, particles=150).to_yaml()
    scene.write_text(text)
    assert main(["import", "liggghts", str(recorded), "--scene", str(scene), "-o", str(scene)]) == 2
    err = capsys.readouterr().err
    assert f"would replace the --scene file {scene}" in err and scene.read_text() == text


def test_latin1_bytes_in_the_state_file_and_the_deck_are_read(recorded, tmp_path):
    # a degree sign written by a Latin-1 editor was a UnicodeDecodeError traceback
    from pyetc.engines import finalize, import_run

    state = recorded / drv.STATE
    state.write_bytes(b"# T = 20 \xb0C\n" + state.read_bytes())
    deck = recorded / drv.DECK
    deck.write_bytes(deck.read_bytes() + b"# T = 20 \xb0C\n")
    p = import_run("liggghts", recorded)
    assert p.attrs["deck"].endswith("# T = 20 \u00b0C\n")
    q = finalize(small_scene(seed=7, particles=150), recorded, tmp_path / "p.h5")
    assert q.attrs["deck"] == p.attrs["deck"]


@pytest.mark.parametrize("key, value", [("wall", "abc"), ("mpi_ranks", "two"), ("steps", 1.5),
                                        ("timestep", 0.0), ("omp_threads", True),
                                        ("engine_version", 3.8)])
def test_a_damaged_run_record_names_the_file_and_field(recorded, tmp_path, key, value):
    # with --scene a ValueError traceback from float()/int(); without it "abc" was
    # stored as the engine wall time in s
    from pyetc.engines import RUN_INFO, finalize, import_run

    (recorded / RUN_INFO).write_text(json.dumps({"wall": 12.5, "steps": 67000, "mpi_ranks": 1,
                                                 key: value}))
    for read in (lambda: import_run("liggghts", recorded),
                 lambda: finalize(small_scene(seed=7, particles=150), recorded, tmp_path / "p.h5")):
        with pytest.raises(DumpFormatError, match=rf"field '{key}' must be .*got {re.escape(repr(value))}") as info:
            read()
        assert str(info.value).startswith(str(recorded / RUN_INFO))
    assert not (tmp_path / "p.h5").exists()
    (recorded / RUN_INFO).write_text(json.dumps({"wall": 12.5, "steps": 67000, "mpi_ranks": 1}))
    assert import_run("liggghts", recorded).attrs["engine_wall_time"] == 12.5


def test_a_duplicate_id_or_a_self_contact_names_its_dump_and_the_id(recorded):
    # "duplicate particle id 1" named the run directory; the self-contact named no id
    path = recorded / drv.PARTICLE_DUMP
    text = path.read_text()
    lines = text.splitlines()
    k = next(n for n, line in enumerate(lines) if line.startswith("ITEM: ATOMS")) + 1
    row = lines[k + 1].split()
    lines[k + 1] = " ".join([lines[k].split()[0]] + row[1:])
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(DumpFormatError, match=f"duplicate particle id {lines[k].split()[0]}") as info:
        drv.read_output(recorded)
    assert str(info.value).startswith(str(path))
    path.write_text(text)
    path = recorded / drv.CONTACT_DUMP
    lines = path.read_text().splitlines()
    k = next(n for n, line in enumerate(lines) if line.startswith("ITEM: ENTRIES")) + 1
    row = lines[k].split()
    lines[k] = " ".join([row[0], row[0]] + row[2:])
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(DumpFormatError, match=f"a contact joins particle id {row[0]} to itself") as info:
        drv.read_output(recorded)
    assert str(info.value).startswith(str(path))


def test_truncated_particle_dump(recorded):
    f = recorded / drv.PARTICLE_DUMP
    lines = f.read_text().splitlines()
    f.write_text("\n".join(lines[:-5]) + "\n")
    with pytest.raises(DumpFormatError, match="truncated") as info:
        drv.read_output(recorded)
    assert str(f) in str(info.value)


def test_particle_dump_cut_mid_row(recorded):
    f = recorded / drv.PARTICLE_DUMP
    text = f.read_text()
    f.write_text(text[: len(text) - 30])
    with pytest.raises(DumpFormatError, match="truncated") as info:
        drv.read_output(recorded)
    assert str(f) in str(info.value)


def test_truncated_contact_dump(recorded):
    f = recorded / drv.CONTACT_DUMP
    lines = f.read_text().splitlines()
    f.write_text("\n".join(lines[:12]) + "\n")
    with pytest.raises(DumpFormatError, match="truncated") as info:
        drv.read_output(recorded)
    assert str(f) in str(info.value)


def test_header_only_dump(recorded):
    f = recorded / drv.PARTICLE_DUMP
    f.write_text("\n".join(f.read_text().splitlines()[:3]) + "\n")
    with pytest.raises(DumpFormatError, match="header") as info:
        drv.read_output(recorded)
    assert str(f) in str(info.value)


def test_particle_dump_missing_radius_column(recorded):
    f = recorded / drv.PARTICLE_DUMP
    out = []
    for ln in f.read_text().splitlines():
        if ln.startswith("ITEM: ATOMS"):
            ln = ln.replace(" radius", "")
        elif not ln.startswith("ITEM") and len(ln.split()) == 6:
            ln = " ".join(ln.split()[:5])
        out.append(ln)
    f.write_text("\n".join(out) + "\n")
    with pytest.raises(DumpFormatError, match="radius") as info:
        drv.read_output(recorded)
    assert str(f) in str(info.value)


def test_contact_dump_missing_delta_column(recorded):
    f = recorded / drv.CONTACT_DUMP
    out = []
    for ln in f.read_text().splitlines():
        if ln.startswith("ITEM: ENTRIES"):
            ln = ln.replace(" c_fc[14]", "")
        elif not ln.startswith("ITEM") and len(ln.split()) == 14:
            ln = " ".join(ln.split()[:13])
        out.append(ln)
    f.write_text("\n".join(out) + "\n")
    with pytest.raises(DumpFormatError, match=r"c_fc\[14\]") as info:
        drv.read_output(recorded)
    assert str(f) in str(info.value)


@pytest.mark.parametrize("dump, column, value", [
    (drv.PARTICLE_DUMP, 1, "1.7"),      # read as type 1
    (drv.PARTICLE_DUMP, 0, "5.5"),      # read as id 5
    (drv.PARTICLE_DUMP, 0, "nan"),      # a RuntimeWarning and a misleading error
    (drv.CONTACT_DUMP, 0, "2.5"),
    (drv.CONTACT_DUMP, 1, "inf"),
])
def test_non_integer_ids_and_types_are_refused(recorded, dump, column, value):
    f = recorded / dump
    lines = f.read_text().splitlines()
    k = next(i for i, ln in enumerate(lines) if ln.startswith("ITEM: ATOMS")
             or ln.startswith("ITEM: ENTRIES")) + 2
    row = lines[k].split()
    name = lines[k - 2].split()[2 + column]
    row[column] = value
    lines[k] = " ".join(row)
    f.write_text("\n".join(lines) + "\n")
    with pytest.raises(DumpFormatError, match=rf"column '{re.escape(name)}' must hold integers; "
                                              rf"row 2 has") as info:
        drv.read_output(recorded)
    assert str(info.value).startswith(str(f))


def test_missing_state_file_is_dump_format_error(recorded):
    (recorded / drv.STATE).write_text("box 0 1 0 1\n")
    with pytest.raises(DumpFormatError, match="box") as info:
        drv.read_output(recorded)
    assert drv.STATE in str(info.value)
    # absent, the import had used the dump header's box (with walls the simulation box
    # around them: porosity 0.97 instead of 0.48) and no stress
    (recorded / drv.STATE).unlink()
    with pytest.raises(DumpFormatError, match="did not finish") as info:
        drv.read_output(recorded)
    assert str(info.value).startswith(str(recorded / drv.STATE))


@pytest.mark.parametrize("text, needle", [
    ("[1, 2]", "not a JSON object"),
    ('{"materials": "glass"}', "pairs"),
    ('{"materials": [["glass", 3]]}', "pairs"),
    ("{not json", "not valid JSON"),
    # damaged records were imported and the packing refused later by read_packing
    ('{"materials": [["glass", {"density": null}]]}', "materials.glass': the record lacks"),
])
def test_damaged_sidecar_is_dump_format_error(recorded, text, needle):
    (recorded / drv.META).write_text(text)
    with pytest.raises(DumpFormatError, match=needle) as info:
        drv.read_output(recorded)
    assert drv.META in str(info.value)


@pytest.mark.parametrize("column, label", [
    (13, "overlaps"),
    # copies that agreed in overlap were read as the first, whatever their force or area
    (6, "normal forces"), (12, "contact areas"),
])
def test_a_contact_listed_twice_must_be_the_same_contact(recorded, column, label):
    """MPI ranks may each list a pair: the copies agree and are read once.  Two listings
    with different overlaps were read as the first one, silently."""
    path = recorded / drv.CONTACT_DUMP
    lines = path.read_text().splitlines()
    k = next(n for n, line in enumerate(lines) if line.startswith("ITEM: ENTRIES")) + 1
    n = int(lines[3])
    first = lines[k].split()
    swapped = " ".join([first[1], first[0]] + first[2:])
    path.write_text("\n".join(lines[:3] + [str(n + 1)] + lines[4:] + [swapped]) + "\n")
    assert len(drv.read_output(recorded).contacts) == n
    other = list(first)
    other[column] = repr(1.5 * abs(float(first[column])) + 1e-9)
    path.write_text("\n".join(lines[:3] + [str(n + 1)] + lines[4:] + [" ".join(other)]) + "\n")
    with pytest.raises(DumpFormatError, match=f"listed twice with different {label}"):
        drv.read_output(recorded)


def test_missing_sidecar_is_a_dump_format_error_as_for_yade(recorded):
    # it was a PyetcFileError (exit 4) where YADE's reader gives exit 3
    (recorded / drv.META).unlink()
    with pytest.raises(DumpFormatError, match="no material sidecar.*particle dump file "
                                              "with --types") as info:
        drv.read_output(recorded)
    assert str(info.value).startswith(str(recorded / drv.META)) and info.value.exit_code == 3


@pytest.mark.parametrize("key, value, needle", [
    ("density", None, "materials.glass.density': must be a finite number > 0"),
    ("conductivity", -5, "materials.glass.conductivity': must be a finite number >= 0 (got -5)"),
])
def test_sidecar_material_records_are_checked(recorded, key, value, needle):
    meta = json.loads((recorded / drv.META).read_text())
    meta["materials"][0][1][key] = value
    (recorded / drv.META).write_text(json.dumps(meta))
    with pytest.raises(DumpFormatError) as info:
        drv.read_output(recorded)
    assert str(info.value).startswith(str(recorded / drv.META)) and needle in str(info.value)


def test_overlap_limit_accepts_soft_indentation_and_refuses_crushing(recorded):
    """check_packing: 5.6 % of the bead radius (a glass bead in R_D 4 rubber, measured)
    passes, an overlap above MAX_OVERLAP_FRACTION is a failed packing."""
    from pyetc.engines import check_packing

    p = drv.read_output(recorded)
    scene = small_scene()
    raw = scene.as_dict()
    raw["compression"]["pressure"] = float(np.mean(np.diag(p.stress)))
    raw["compression"]["tolerance"] = 0.05
    scene = scene_from_dict(raw)
    check_packing(p, scene)
    c = p.contacts
    k = int(np.argmax(c.overlap))
    rmin = min(p.radii[c.i[k]], p.radii[c.j[k]])
    c.overlap[k] = 0.056 * rmin
    check_packing(p, scene)
    c.overlap[k] = 1.2 * MAX_OVERLAP_FRACTION * rmin
    with pytest.raises(NoEquilibriumError, match="largest overlap"):
        check_packing(p, scene)


def test_target_check_holds_every_axis_with_walls_too(recorded):
    """check_packing: each diagonal stress within the tolerance, periodic or walls (a
    mean on target with one axis 8 % off is no isotropic packing)."""
    from pyetc.engines import check_packing

    p = drv.read_output(recorded)
    raw = small_scene().as_dict()
    raw["compression"].update(pressure=1e4, tolerance=0.01)
    p.stress = np.diag([1.08e4, 0.92e4, 1.0e4])
    for boundary in ("periodic", "walls"):
        raw["boundary"] = boundary
        with pytest.raises(NoEquilibriumError, match="misses the target"):
            check_packing(p, scene_from_dict(raw))
    p.stress = np.diag([1.005e4, 0.995e4, 1.0e4])
    check_packing(p, scene_from_dict(raw))


def test_run_without_a_deck_says_so(tmp_path):
    from pyetc.engines import run_deck
    from pyetc.errors import PyetcFileError

    with pytest.raises(PyetcFileError, match="no liggghts deck"):
        run_deck(small_scene(particles=100), tmp_path, log_path=tmp_path / "engine.log")
