"""Tests of the YADE driver: real engine runs (marked ``engine``) and reader tests.

The reader tests use ``tests/data/yade/``: the output of one real run of
:func:`small_scene` (YADE 2023.02a, ``-j1``, recorded on 2026-12-12 with the deck of
that day: deck time unit, contact damping from restitution; 39 184 steps).  The real runs share
module-scoped packings: the whole file makes five packings and two runs that fail on
purpose.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from pyetc.engines import MAX_OVERLAP_FRACTION, overlap_fraction, pack
from pyetc.engines import yade as Y
from pyetc.errors import (ConfigError, DumpFormatError, EngineTimeoutError, LostParticlesError,
                          NoEquilibriumError, SceneError)
from pyetc.neighbors import contacts_from_geometry, spatial_order
from pyetc.scene import AUTO_DENSITY_SCALE_MAX, scene_from_dict

DATA = Path(__file__).parent / "data" / "yade"
HAVE_YADE = shutil.which("yade") is not None
needs_yade = pytest.mark.skipif(not HAVE_YADE, reason="yade is not installed")


def _glass_rubber_scene(name, n, seed, rubber_poisson, components, compression,
                        engine_options=None):
    """A YADE scene of the glass-bead and rubber presets with these components."""
    raw = {"name": name, "engine": "yade", "seed": seed, "particles": n,
           "materials": {"glass": {"preset": "glass-bead"},
                         "rubber": {"preset": "rubber", "poisson": rubber_poisson}},
           "components": components, "compression": compression}
    if engine_options:
        raw["engine_options"] = engine_options
    return scene_from_dict(raw)


def small_scene(n=300, seed=7, pressure=1.0e4, tolerance=0.01, unbalanced=1e-3,
                **engine_options):
    """Glass + rubber, size ratio 1, F = 0.4; glass density x100 keeps it fast."""
    return _glass_rubber_scene(
        f"yade-small-{n}", n, seed, 0.49,
        [{"material": "glass", "volume_fraction": 0.4, "diameter": {"uniform": [2.12e-4, 3.0e-4]}},
         {"material": "rubber", "volume_fraction": 0.6, "diameter": {"uniform": [2.12e-4, 3.0e-4]}}],
        {"pressure": pressure, "tolerance": tolerance, "unbalanced": unbalanced},
        {"density_scale": 100.0, **engine_options})


def single_scene(material, n=100, seed=3, tolerance=0.02):
    """Glass only (rubber declared, volume share 0) or rubber only (glass declared, unused)."""
    comps = [{"material": "glass", "volume_fraction": 1.0 if material == "glass" else 0.0,
              "diameter": {"uniform": [2.12e-4, 3.0e-4]}},
             {"material": "rubber", "volume_fraction": 1.0 if material == "rubber" else 0.0,
              "diameter": {"uniform": [2.5e-4, 3.0e-4]}}]
    if material == "rubber":
        comps = comps[1:]
    return _glass_rubber_scene(f"yade-{material}-{n}", n, seed, 0.5, comps,
                               {"pressure": 1.0e4, "tolerance": tolerance})


# ------------------------------------------------------------ pure-python parts
def _rayleigh(scene, material, r):
    m = scene.materials[material]
    return np.pi * r * np.sqrt(m["density"] / m["shear_modulus"]) / (0.1631 * m["poisson"] + 0.8766)


def test_auto_density_scale_equalises_rayleigh_times():
    s = small_scene(density_scale="auto")
    scales, mode = Y.density_scales(s)
    assert mode == "auto" and scales["rubber"] == 1.0
    tg, tr = _rayleigh(s, "glass", 1.06e-4), _rayleigh(s, "rubber", 1.06e-4)
    assert scales["glass"] == pytest.approx((tr / tg) ** 2, rel=1e-12)
    assert 100 < scales["glass"] < AUTO_DENSITY_SCALE_MAX
    # both species now have the same Rayleigh time, 23 x the unscaled glass one; the
    # soft rubber contacts then set the step (about 5.7 t_R per period, 32 steps)
    assert Y.protocol_timestep(s) == pytest.approx(0.17 * tr, rel=1e-12)
    t_rr = s.contact_periods(scales)[("rubber", "rubber")]
    assert min(s.contact_periods(scales).values()) == t_rr
    assert Y.timestep(s) == pytest.approx(t_rr / 32, rel=1e-12)
    assert Y.timestep(s) < 0.425 * tr


def test_density_scale_from_scene_and_single_material():
    s = small_scene()                            # density_scale 100 given by the scene
    assert Y.density_scales(s) == ({"glass": 100.0, "rubber": 1.0}, "scene")
    assert Y.timestep(s) == pytest.approx(s.timestep(), rel=1e-12)
    # the default, 1.0: no scaling (the driver scaled by itself before; docs/benchmarks.md)
    u = small_scene(density_scale=1.0)
    assert Y.density_scales(u) == ({"glass": 1.0, "rubber": 1.0}, "scene")
    assert Y.timestep(u) == pytest.approx(u.timestep(), rel=1e-12)
    assert Y.protocol_timestep(u) == pytest.approx(0.17 * _rayleigh(u, "glass", 1.06e-4), rel=1e-12)
    for mat in ("glass", "rubber"):
        # one material in use: a uniform mass scale saves no steps, so none is applied
        g = single_scene(mat)
        assert Y.density_scales(g)[0] == {"glass": 1.0, "rubber": 1.0}
        assert scene_from_dict({**g.as_dict(), "engine_options": {"density_scale": "auto"}}
                               ).density_scales() == {"glass": 1.0, "rubber": 1.0}
        assert Y.timestep(g) == pytest.approx(g.timestep(), rel=1e-12)


def test_auto_density_scale_is_capped():
    raw = small_scene(n=3000, density_scale="auto").as_dict()
    raw["components"][1]["diameter"] = {"uniform": [8.5e-4, 1.13e-3]}     # R_D 4
    s = scene_from_dict(raw)
    assert Y.density_scales(s)[0]["glass"] == AUTO_DENSITY_SCALE_MAX


def test_random_loose_positions_no_overlap_and_seeded():
    rng = np.random.default_rng(3)
    d = np.concatenate([np.full(20, 1e-3), rng.uniform(2e-4, 3e-4, 400)])
    box = np.full(3, 6e-3)
    x1 = Y.random_loose_positions(d, box, np.random.default_rng(5))
    x2 = Y.random_loose_positions(d, box, np.random.default_rng(5))
    np.testing.assert_array_equal(x1, x2)
    assert np.all((x1 >= 0) & (x1 < box))
    c = contacts_from_geometry(x1, d / 2, np.zeros(3), box, np.ones(3, bool))
    assert len(c) == 0


def test_random_loose_positions_too_dense_raises():
    d = np.full(200, 1e-3)
    box = np.full(3, (200 * np.pi / 6 * 1e-9 / 0.55) ** (1 / 3))
    with pytest.raises(ConfigError, match="initial_solid_fraction"):
        Y.random_loose_positions(d, box, np.random.default_rng(0), max_tries=200)


def test_placement_failure_names_the_scene_field_and_value():
    # it named the field only, without the scene file and value the LIGGGHTS driver gives
    raw = small_scene(n=200).as_dict()
    raw["compression"]["initial_solid_fraction"] = 0.5
    s = scene_from_dict(raw, source="dense.yaml")
    with pytest.raises(SceneError) as err:
        Y.initial_state(s, max_tries=200)
    assert str(err.value).startswith("dense.yaml: field 'compression.initial_solid_fraction': "
                                     "could not place particle")
    assert str(err.value).endswith("(got 0.5)")


def test_render_writes_deck_particles_and_meta(tmp_path):
    s = small_scene()
    deck = Y.render(s, tmp_path)
    text = deck.read_text()
    compile(text, str(deck), "exec")          # valid Python for YADE's interpreter
    assert "{{" not in text and "Law2_ScGeom_MindlinPhys_Mindlin" in text
    table = np.load(tmp_path / Y.PARTICLES_IN)
    d, m = s.sample_particles()
    np.testing.assert_array_equal(table[:, 3], d / 2)
    np.testing.assert_array_equal(table[:, 4], m)
    phi = np.sum(4 / 3 * np.pi * table[:, 3] ** 3) / np.prod(Y.initial_state(s)[2])
    assert phi == pytest.approx(s.compression["initial_solid_fraction"], rel=1e-9)
    meta = json.loads((tmp_path / Y.META).read_text())
    assert [n for n, _ in meta["materials"]] == s.material_names
    # glass density scaled in the deck, rubber untouched
    assert "251000.0" in text and "1050.0" in text


def test_render_can_store_bodies_in_spatial_order(tmp_path):
    s = small_scene()
    Y.render(s, tmp_path, servo={"spatial_order": True})
    table = np.load(tmp_path / Y.PARTICLES_IN)
    d, m, box, x = Y.initial_state(s)
    perm = spatial_order(x, np.mean(d))
    assert not np.array_equal(perm, np.arange(d.size))
    np.testing.assert_array_equal(table, np.column_stack([x, d / 2, m])[perm])


def test_viscous_drag_matches_the_liggghts_damping_rate(tmp_path):
    s = small_scene()
    assert "DRAG = []" in Y.render(s, tmp_path / "off", servo={"viscous_per_step": 0.0}).read_text()
    text = Y.render(s, tmp_path / "on").read_text()          # the default: 1e-4
    drag = json.loads(next(ln for ln in text.splitlines() if ln.startswith("DRAG = "))
                      .split("=", 1)[1].split("#")[0])
    meta = json.loads((tmp_path / "on" / Y.META).read_text())
    table = np.load(tmp_path / "on" / Y.PARTICLES_IN)
    rate = 1e-4 * meta["timestep"] / meta["protocol_timestep"]     # per deck time unit (step)
    assert [k for k, _ in drag] == [0, 1]
    for k, nu in drag:
        name = s.material_names[k]
        r = table[table[:, 4] == k, 3]
        rho = s.materials[name]["density"] * meta["density_scale"][name]
        mass = np.mean(4 / 3 * np.pi * r ** 3 * rho)
        assert 6 * np.pi * nu * np.mean(r) == pytest.approx(mass * rate, rel=1e-12)


#: A free sphere in a periodic cell compressed at velGrad_xx = -1/s (SI; YADE's
#: default homoDeform 2): its state.vel carries the affine flow velGrad x.  Given a
#: velocity "extra" on top of that flow, one step with LinearDragEngine prints the drag
#: force and -6 pi nu r extra, the drag on the velocity relative to the flow.
DRAG_FRAME_SCRIPT = """
import math
O.periodic = True
O.cell.setBox(1, 1, 1)
mat = O.materials.append(FrictMat(young=1e6, density=1000))
i = O.bodies.append(sphere((0.8, 0.5, 0.5), 0.05, material=mat))
nu, r = 1.0, 0.05
O.engines = [ForceResetter(), LinearDragEngine(ids=[i], nu=nu),
             NewtonIntegrator(damping=0, gravity=(0, 0, 0))]
O.dt = 1e-3
O.cell.velGrad = Matrix3(-1, 0, 0, 0, 0, 0, 0, 0, 0)
O.step()
b = O.bodies[i]
for extra in (0.0, 0.3):
    b.state.pos = Vector3(0.8, 0.5, 0.5)
    b.state.vel = O.cell.velGrad * b.state.pos + Vector3(extra, 0, 0)
    O.step()
    print("PYETC_DRAG", extra, O.forces.f(i)[0], -6 * math.pi * nu * r * extra,
          -6 * math.pi * nu * r * (O.cell.velGrad * b.state.pos)[0])
"""


@pytest.mark.engine
@needs_yade
def test_drag_damps_the_velocity_relative_to_the_cell_flow(tmp_path):
    """The deck's drag (viscous_per_step) is LIGGGHTS' fix viscous with remap x only if
    YADE's LinearDragEngine leaves the cell's affine flow alone; checked on the
    installed YADE."""
    script = tmp_path / "drag_frame.py"
    script.write_text(DRAG_FRAME_SCRIPT)
    proc = subprocess.run([Y.EXECUTABLE, "-x", "-n", "-j1", str(script)], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)
    rows = [[float(v) for v in ln.split()[1:]] for ln in proc.stdout.splitlines()
            if ln.startswith("PYETC_DRAG")]
    assert len(rows) == 2, proc.stdout + proc.stderr
    for extra, force, on_fluct, on_flow in rows:
        # a drag on the total velocity would add on_flow (about 0.75 N) to the force
        assert abs(on_flow) > 0.5
        assert force == pytest.approx(on_fluct, abs=1e-3 * abs(on_flow)), extra


EXPORT_SCRIPT = """
from yade import export
O.materials.append(FrictMat(young=7e10, poisson=0.31, label="glass"))
O.materials.append(FrictMat(young=7e7, poisson=0.49, label="rubber"))
# two beads pressed 2e-8 m into each other, one rubber sphere touching nothing
O.bodies.append(sphere((0.000512345678, 0.0005, 0.0005), 1.25e-4, material="glass"))
O.bodies.append(sphere((0.000762325678, 0.0005, 0.0005), 1.25e-4, material="glass"))
O.bodies.append(sphere((0.000512345678, 0.0009, 0.0009), 1.0e-4, material="rubber"))
export.textExt("spheres.txt", format="x_y_z_r_matId")
"""


@pytest.mark.engine
@needs_yade
def test_a_yade_export_text_imports_as_a_table_and_its_six_digits_are_reported(tmp_path,
                                                                               caplog):
    """Users of their own YADE scripts export spheres with export.textExt (a '#format'
    comment, then x y z r matId, %g): pyetc import table reads it, material ids named
    by --materials keys, and warns that 6 digits decide a glass overlap."""
    import logging

    from pyetc.readers.table import read_table

    script = tmp_path / "export.py"
    script.write_text(EXPORT_SCRIPT)
    proc = subprocess.run([Y.EXECUTABLE, "-x", "-n", "-j1", str(script)], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)
    table = tmp_path / "spheres.txt"
    assert table.exists(), proc.stdout + proc.stderr
    assert table.read_text().startswith("#format x_y_z_r_matId")
    materials = {"0": {"preset": "glass-bead"}, "1": {"preset": "rubber"}}
    with caplog.at_level(logging.WARNING, logger="pyetc.readers"):
        p = read_table(table, materials=materials)
    assert p.material_names == ["0", "1"] and p.material.tolist() == [0, 0, 1]
    assert p.attrs["written_digits"] == 6 and len(p.contacts) == 1
    assert p.contacts.overlap[0] == pytest.approx(2.0e-8, rel=1e-6)
    assert any("written with 6 significant digits" in r.getMessage() for r in caplog.records)


def _deck_constant(text, name):
    line = next(ln for ln in text.splitlines() if ln.startswith(name + " = "))
    return float(line.split("=", 1)[1].split("#")[0])


@pytest.mark.parametrize("factor", [0.17, 0.5, 0.7])
def test_time_step_factor_keeps_the_physical_protocol(tmp_path, factor):
    """timestep_factor changes the integration step only: the servo interval, the
    gas-phase strain rate and the relaxation cover the same physical time."""
    # steps_per_contact 10: the Rayleigh factor alone sets the step here
    ref = small_scene(timestep_factor=0.17, steps_per_contact=10)
    s = small_scene(timestep_factor=factor, steps_per_contact=10)
    tref = Y.render(ref, tmp_path / "ref").read_text()
    t = Y.render(s, tmp_path / "s").read_text()
    dt_ref, dt = _deck_constant(tref, "DT"), _deck_constant(t, "DT")
    assert dt == pytest.approx(dt_ref * factor / 0.17, rel=1e-12)
    o = Y.DEFAULT_SERVO
    assert _deck_constant(tref, "CHECK") == o["check_interval"]
    assert _deck_constant(tref, "RELAX_STEPS") == o["relax_steps"]
    for name in ("CHECK", "RELAX_STEPS"):
        # same physical interval to within half a step
        assert abs(_deck_constant(t, name) * dt - _deck_constant(tref, name) * dt_ref) \
            <= 0.5 * dt * (1 + 1e-12), name
    # strain rate per second is the same
    assert _deck_constant(t, "RATE_GAS") / dt == pytest.approx(o["rate_gas"] / dt_ref, rel=1e-12)
    for name in ("GAIN", "KI", "DAMPING", "STRAIN_HERTZ"):
        assert _deck_constant(t, name) == _deck_constant(tref, name), name


def walls_scene(material="rubber"):
    raw = single_scene(material).as_dict()
    raw["boundary"] = "walls"
    return scene_from_dict(raw)


def test_render_walls(tmp_path):
    s = walls_scene()
    text = Y.render(s, tmp_path).read_text()
    compile(text, "packing.py", "exec")
    assert 'BOUNDARY = "walls"' in text and "Ig2_Wall_Sphere_ScGeom" in text
    # walls take the elastic constants of the stiffest material in use: rubber, not the
    # declared but unused glass (which made them 1000 x stiffer than any particle, and
    # a wall contact 2.8 x stiffer than a sphere-sphere one, not 1.4 x)
    line = next(ln for ln in text.splitlines() if ln.startswith("WALL_MATERIAL = "))
    young, poisson, _ = json.loads(line.split("=", 1)[1].split("#")[0])
    assert (young, poisson) == (s.materials["rubber"]["young"], s.materials["rubber"]["poisson"])
    assert [0, 1, 0.5] in _deck_json(text, "RESTITUTION")      # rubber id 0, walls id 1


def _deck_json(text, name):
    line = next(ln for ln in text.splitlines() if ln.startswith(name + " = "))
    return json.loads(line.split("=", 1)[1].split("#")[0])


def test_contact_damping_from_restitution(tmp_path):
    """Every pair of deck material ids gets the mean restitution of its two materials
    (the walls' material last, with the stiffest material's); off only on request."""
    raw = small_scene().as_dict()
    raw["materials"]["rubber"]["restitution"] = 0.3
    s = scene_from_dict(raw)
    pairs = _deck_json(Y.render(s, tmp_path / "p").read_text(), "RESTITUTION")
    assert pairs == [[0, 0, 0.5], [0, 1, 0.4], [1, 1, 0.3]]
    raw["boundary"] = "walls"
    pairs = _deck_json(Y.render(scene_from_dict(raw), tmp_path / "w").read_text(), "RESTITUTION")
    assert [0, 2, 0.5] in pairs and [1, 2, 0.4] in pairs and [2, 2, 0.5] in pairs
    off = Y.render(s, tmp_path / "off", servo={"contact_damping": False}).read_text()
    assert _deck_json(off, "RESTITUTION") == []
    compile(off, "packing.py", "exec")


def test_hertz_strain_mixes():
    """The servo's strain estimate: a Hertz overlap strain per material, combined by
    volume fraction harmonically (default), geometrically or arithmetically."""
    s = small_scene()
    comps = s.as_dict()["components"]
    one = {}
    for c in comps:
        only = [dict(c, volume_fraction=1.0)]
        one[c["material"]] = Y.hertz_strain(_glass_rubber_scene("one", 300, 1, 0.49, only,
                                                                {"pressure": 1.0e4}))
    eg, er = one["glass"], one["rubber"]
    assert 1e-5 < eg < 1e-4 and 1e-3 < er < 1e-2        # glass ~4.5e-5, rubber ~3.7e-3
    assert Y.hertz_strain(s) == pytest.approx(1 / (0.4 / eg + 0.6 / er), rel=1e-12)
    assert Y.hertz_strain(s, "geometric") == pytest.approx(eg ** 0.4 * er ** 0.6, rel=1e-12)
    assert Y.hertz_strain(s, "arithmetic") == pytest.approx(0.4 * eg + 0.6 * er, rel=1e-12)
    with pytest.raises(ConfigError, match="strain mix"):
        Y.hertz_strain(s, "median")


def test_deck_units_count_time_in_steps(tmp_path):
    """Inside YADE one step is the unit of time: O.dt = 1, moduli and the target scaled
    by dt^2, and the collider's cell-travel bound a share of the smallest sweep."""
    s = small_scene()
    text = Y.render(s, tmp_path).read_text()
    assert "TAU = DT\n" in text and "O.dt = DT / TAU" in text
    assert "young=young / STRESS_UNIT" in text and "* FORCE_UNIT" in text
    o = Y.DEFAULT_SERVO
    assert _deck_constant(text, "MIN_SWEEP") == o["min_sweep_factor"]
    assert _deck_constant(text, "CELL_SHIFT") == o["cell_shift_share"]
    assert "O.run(" not in text.replace("O.run(n, True) runs", "")


# ----------------------------------------------------------- recorded output
def _copy_data(dst):
    for p in DATA.iterdir():
        shutil.copy(p, dst / p.name)
    return dst


def test_read_recorded_output(tmp_path):
    d = _copy_data(tmp_path)
    p = Y.read_output(d)                      # no scene: materials from the sidecar
    servo = json.loads(p.attrs["yade_servo"])
    assert servo["contact_damping"] is True and servo["strain_mix"] == "harmonic"
    s = small_scene()
    assert p.n_particles == int(s.counts().sum())
    assert p.material_names == ["glass", "rubber"]
    # the attribute names of docs/packing-format.md (only yade_steps and yade_timestep)
    res = json.loads((d / "yade-result.json").read_text())
    assert p.attrs["steps"] == res["steps"] and p.attrs["timestep"] == res["timestep"] > 0
    assert np.all(p.periodic)
    np.testing.assert_allclose(np.diag(p.stress), 1e4, rtol=0.01)
    assert np.all(np.isnan(p.contacts.area))
    assert np.all(p.contacts.normal_force > 0)
    assert 0 < overlap_fraction(p) < MAX_OVERLAP_FRACTION
    # branch vectors are minimum-image and consistent with the overlaps
    dist = np.linalg.norm(p.contacts.branch, axis=1)
    np.testing.assert_allclose(p.radii[p.contacts.i] + p.radii[p.contacts.j] - dist,
                               p.contacts.overlap, rtol=1e-6, atol=1e-12)
    assert np.all(np.abs(p.contacts.branch) <= p.box_lengths / 2)


def test_recorded_contacts_match_geometry(tmp_path):
    p = Y.read_output(_copy_data(tmp_path))
    g = contacts_from_geometry(p.positions, p.radii, p.box_lo, p.box_hi, p.periodic)
    a = set(zip(p.contacts.i.tolist(), p.contacts.j.tolist()))
    b = set(zip(g.i.tolist(), g.j.tolist()))
    assert a == b
    order_p = np.lexsort((p.contacts.j, p.contacts.i))
    np.testing.assert_allclose(p.contacts.overlap[order_p], g.overlap, rtol=1e-6, atol=1e-13)
    np.testing.assert_allclose(p.contacts.branch[order_p], g.branch, rtol=0, atol=1e-15)


def test_pair_missing_from_contact_list_is_refused(tmp_path):
    """check_packing: a pair that overlaps in the geometry but is not in the engine's
    contact list (a contact the collider missed) fails the packing."""
    from pyetc.engines import check_packing, missing_contacts

    p = Y.read_output(_copy_data(tmp_path))
    raw = small_scene().as_dict()
    raw["compression"]["pressure"] = float(np.mean(np.diag(p.stress)))
    raw["compression"]["tolerance"] = 0.05
    scene = scene_from_dict(raw)
    assert missing_contacts(p) == (0, 0.0)
    check_packing(p, scene)
    c = p.contacts
    k = int(np.argmax(c.overlap))
    worst = c.overlap[k] / min(p.radii[c.i[k]], p.radii[c.j[k]])
    keep = np.ones(len(c), bool)
    keep[k] = False
    p.contacts = c.subset(keep)
    n, ov = missing_contacts(p)
    assert n == 1 and ov == pytest.approx(worst, rel=1e-6)
    with pytest.raises(NoEquilibriumError, match="missing from the engine's contact list"):
        check_packing(p, scene)


def test_recorded_forces_are_hertz(tmp_path):
    """Normal forces follow F = 4/3 E* sqrt(R*) delta^1.5 with the mixed E* (physics.md 1)."""
    p = Y.read_output(_copy_data(tmp_path))
    c = p.contacts
    nu, e = p.material_property("poisson"), p.material_property("young")
    mi, mj = p.material[c.i], p.material[c.j]
    estar = 1 / ((1 - nu[mi] ** 2) / e[mi] + (1 - nu[mj] ** 2) / e[mj])
    rs = p.radii[c.i] * p.radii[c.j] / (p.radii[c.i] + p.radii[c.j])
    f = 4 / 3 * estar * np.sqrt(rs) * c.overlap ** 1.5
    np.testing.assert_allclose(c.normal_force, f, rtol=1e-6)


@pytest.mark.parametrize("name", [Y.PARTICLES_OUT, Y.CONTACTS_OUT])
def test_truncated_table_raises(tmp_path, name):
    d = _copy_data(tmp_path)
    raw = (d / name).read_bytes()
    (d / name).write_bytes(raw[: len(raw) // 2])
    with pytest.raises(DumpFormatError, match=name):
        Y.read_output(d)


@pytest.mark.parametrize("name", [Y.PARTICLES_OUT, Y.CONTACTS_OUT])
def test_missing_column_raises(tmp_path, name):
    d = _copy_data(tmp_path)
    arr = np.load(d / name)
    np.save(d / name, arr[:, :-1])
    with pytest.raises(DumpFormatError, match="columns"):
        Y.read_output(d)


@pytest.mark.parametrize("name", [Y.PARTICLES_OUT, Y.CONTACTS_OUT])
def test_a_table_of_text_is_refused(tmp_path, name):
    # a TypeError traceback from isfinite
    d = _copy_data(tmp_path)
    np.save(d / name, np.load(d / name).astype("S20"))
    with pytest.raises(DumpFormatError, match=r"a table of \|S20 values, expected numbers") as info:
        Y.read_output(d)
    assert str(info.value).startswith(str(d / name))


def test_missing_rows_raise(tmp_path):
    d = _copy_data(tmp_path)
    arr = np.load(d / Y.CONTACTS_OUT)
    np.save(d / Y.CONTACTS_OUT, arr[:-3])
    with pytest.raises(DumpFormatError, match=Y.CONTACTS_OUT):
        Y.read_output(d)


def test_self_contact_names_the_contacts_file(tmp_path):
    d = _copy_data(tmp_path)
    arr = np.load(d / Y.CONTACTS_OUT)
    arr[0, 1] = arr[0, 0]
    np.save(d / Y.CONTACTS_OUT, arr)
    with pytest.raises(DumpFormatError, match="to itself") as info:
        Y.read_output(d)
    assert str(info.value).startswith(str(d / Y.CONTACTS_OUT))


def test_lost_particles_raise(tmp_path):
    d = _copy_data(tmp_path)
    arr = np.load(d / Y.PARTICLES_OUT)
    np.save(d / Y.PARTICLES_OUT, arr[:-1])
    res = json.loads((d / Y.RESULT_OUT).read_text())
    res["n_particles"] -= 1
    (d / Y.RESULT_OUT).write_text(json.dumps(res))
    with pytest.raises(LostParticlesError):
        Y.read_output(d)


@pytest.mark.parametrize("name, column, label", [
    (Y.PARTICLES_OUT, 0, "id"), (Y.PARTICLES_OUT, 1, "material"),    # material 0.9 was read as 0
    (Y.CONTACTS_OUT, 0, "id1"), (Y.CONTACTS_OUT, 1, "id2"),
])
def test_non_integer_ids_and_materials_are_refused(tmp_path, name, column, label):
    d = _copy_data(tmp_path)
    arr = np.load(d / name)
    arr[1, column] += 0.9 if column else 0.5
    np.save(d / name, arr)
    with pytest.raises(DumpFormatError, match=rf"column '{label}' must hold integers; row 2 has") as info:
        Y.read_output(d)
    assert str(info.value).startswith(str(d / name))


@pytest.mark.parametrize("change", ["truncate", "nokey", "badstress"])
def test_malformed_result_raises(tmp_path, change):
    d = _copy_data(tmp_path)
    path = d / Y.RESULT_OUT
    text = path.read_text()
    if change == "truncate":
        path.write_text(text[: len(text) // 2])
    else:
        res = json.loads(text)
        if change == "nokey":
            del res["cell_size"]
        else:
            res["stress"] = [1.0, 2.0]
        path.write_text(json.dumps(res))
    with pytest.raises(DumpFormatError, match=Y.RESULT_OUT):
        Y.read_output(d)


@pytest.mark.parametrize("key, value", [("unbalanced", "bad"), ("timestep", None),
                                        ("timestep", -1.0), ("wall", [1]),
                                        ("boundary", "box")])
def test_malformed_result_scalar_names_the_file_and_key(tmp_path, key, value):
    # "unbalanced": "bad" and "timestep": null were ValueError and TypeError tracebacks
    d = _copy_data(tmp_path)
    path = d / Y.RESULT_OUT
    res = json.loads(path.read_text())
    res[key] = value
    path.write_text(json.dumps(res))
    with pytest.raises(DumpFormatError, match=f"'{key}' must be") as info:
        Y.read_output(d)
    assert str(info.value).startswith(str(path))


@pytest.mark.parametrize("key, value", [("density", None), ("conductivity", -5)])
def test_sidecar_material_records_are_checked(tmp_path, key, value):
    # they were imported, and the packing written was refused by read_packing
    d = _copy_data(tmp_path)
    meta = json.loads((d / Y.META).read_text())
    meta["materials"][1][1][key] = value
    (d / Y.META).write_text(json.dumps(meta))
    with pytest.raises(DumpFormatError, match=f"materials.rubber.{key}'") as info:
        Y.read_output(d)
    assert str(info.value).startswith(str(d / Y.META))


def test_missing_meta_without_scene_raises(tmp_path):
    d = _copy_data(tmp_path)
    (d / Y.META).unlink()
    with pytest.raises(DumpFormatError, match=Y.META):
        Y.read_output(d)
    assert Y.read_output(d, scene=small_scene()).n_particles > 0


# ----------------------------------------------------------------- real runs
# Every real run costs 5-40 s: the packings are made once per module and shared.
@pytest.fixture(scope="module")
def packed(tmp_path_factory):
    if not HAVE_YADE:
        pytest.skip("yade is not installed")
    out = tmp_path_factory.mktemp("yade") / "small.h5"
    # the pipeline's tolerance; density_scale 1.0, the default: unscaled masses
    s = small_scene(density_scale=1.0, tolerance=0.02)
    return s, out, pack(s, out)


@pytest.fixture(scope="module", params=["glass", "rubber"])
def packed_single(request, tmp_path_factory):
    if not HAVE_YADE:
        pytest.skip("yade is not installed")
    s = single_scene(request.param)
    out = tmp_path_factory.mktemp("yade") / f"{request.param}.h5"
    return s, out, pack(s, out)


def _check_target(s, p):
    np.testing.assert_allclose(np.diag(p.stress), s.compression["pressure"],
                               rtol=s.compression["tolerance"])
    assert overlap_fraction(p) < MAX_OVERLAP_FRACTION
    assert p.attrs["yade_unbalanced"] <= s.compression["unbalanced"]


@pytest.mark.engine
@needs_yade
def test_pack_reaches_target(packed):
    s, out, p = packed
    assert out.exists() and out.with_suffix(".log").exists()
    _check_target(s, p)
    assert 0.35 < p.porosity() < 0.48
    assert p.coordination() > 4.0
    assert p.attrs["engine_version"] == Y.version()
    # the deck ran with unscaled masses, and says so
    assert p.attrs["yade_density_scale_mode"] == "scene"
    assert json.loads(p.attrs["yade_density_scale"]) == {"glass": 1.0, "rubber": 1.0}
    assert p.attrs["yade_timestep"] == pytest.approx(Y.timestep(s), rel=1e-12)


def _assert_contacts_match_geometry(p):
    """The engine's contact list equals the one recomputed from positions and radii."""
    g = contacts_from_geometry(p.positions, p.radii, p.box_lo, p.box_hi, p.periodic)
    assert len(g) == len(p.contacts)
    o = np.lexsort((p.contacts.j, p.contacts.i))
    np.testing.assert_array_equal(p.contacts.i[o], g.i)
    np.testing.assert_array_equal(p.contacts.j[o], g.j)
    np.testing.assert_allclose(p.contacts.overlap[o], g.overlap, rtol=1e-6, atol=1e-13)


@pytest.mark.engine
@needs_yade
def test_pack_contacts_match_geometry(packed):
    _, _, p = packed
    assert len(p.contacts) > 0
    _assert_contacts_match_geometry(p)


@pytest.mark.engine
@needs_yade
def test_single_material_reaches_target(packed_single):
    s, _, p = packed_single
    _check_target(s, p)
    used = {c.material for c in s.components if c.volume_fraction > 0}
    assert {p.material_names[k] for k in np.unique(p.material)} == used
    assert p.n_particles == int(s.counts().sum())
    assert 0.33 < p.porosity() < 0.5
    # rattlers and the small N keep Z below the isostatic 6 of frictionless spheres
    assert 3.5 < p.coordination() < 7.0


@pytest.mark.engine
@needs_yade
def test_same_seed_same_packing(tmp_path):
    # serial runs (-j1) are bitwise reproducible: same seed, same packing; rubber only
    # is the cheapest scene to run twice
    s = single_scene("rubber")
    p = pack(s, tmp_path / "a.h5")
    q = pack(s, tmp_path / "b.h5")
    np.testing.assert_array_equal(p.positions, q.positions)
    np.testing.assert_array_equal(p.stress, q.stress)


@pytest.mark.engine
@needs_yade
def test_local_damping_deck_runs_to_the_target(tmp_path):
    """The deck without drag, on NewtonIntegrator's local damping (the default until
    2026-12-18), still runs to the target: the other packings here use the drag."""
    s = single_scene("glass")
    Y.render(s, tmp_path, servo={"damping": 0.2, "viscous_per_step": 0.0})
    Y.run(s, tmp_path, np=1, timeout=300, log_path=tmp_path / "yade.log")
    p = Y.read_output(tmp_path, scene=s)
    _check_target(s, p)
    servo = json.loads(p.attrs["yade_servo"])
    assert servo["viscous_per_step"] == 0.0 and servo["damping"] == 0.2
    assert "DRAG = []" in (tmp_path / Y.DECK).read_text()


@pytest.mark.engine
@needs_yade
@pytest.mark.parametrize("material", ["rubber", "glass"])
def test_walls_reach_target(tmp_path, material):
    s = walls_scene(material)
    p = pack(s, tmp_path / "walls.h5")
    # walls: check_packing tests the mean of the wall stresses; each axis is servoed too
    np.testing.assert_allclose(p.attrs["wall_stress"], 1e4, rtol=s.compression["tolerance"])
    # the stress is S2 of every contact: the wall stresses on its diagonal up to the
    # moment of the residual net forces, (1/V) sum x_i (x) F_i, which the unbalanced
    # threshold bounds (measured 9e-6 rubber, 1.5e-4 glass), with the packing's shear;
    # the frictionless walls push along their normals only
    assert "eq. S2" in p.attrs["stress_source"]
    # one contact per sphere reaching past a wall's plane (85 rubber, 79 glass)
    r = p.radii[:, None]
    assert p.attrs["wall_contacts"] == (np.sum(p.positions - r < p.box_lo)
                                        + np.sum(p.positions + r > p.box_hi)) > 10
    np.testing.assert_allclose(np.diag(p.stress), p.attrs["wall_stress"],
                               rtol=s.compression["unbalanced"])
    assert np.abs(p.stress[np.triu_indices(3, 1)]).max() > 1e-3 * 1e4
    assert p.attrs["yade_wall_force_off_normal"] == 0.0
    assert not np.any(p.periodic)
    assert p.attrs["yade_unbalanced"] <= s.compression["unbalanced"]
    # every sphere inside the walls, up to its Hertz overlap with the wall: 5 % of its
    # radius, as in the LIGGGHTS walls test.  Rubber walls (the stiffest material in
    # use) let a rubber sphere in by 3.1 % of its radius, more than the largest
    # sphere-sphere overlap (2.6 %), which the test took as its bound while the walls
    # had the declared, unused glass's stiffness (1.5 %)
    slack = 0.05 * p.radii[:, None]
    assert np.all(p.positions - p.radii[:, None] >= p.box_lo - slack)
    assert np.all(p.positions + p.radii[:, None] <= p.box_hi + slack)
    _assert_contacts_match_geometry(p)


@pytest.mark.engine
@needs_yade
def test_impossible_target_fails_cleanly(tmp_path):
    # 1 GPa cannot be reached within 1000 steps
    s = small_scene(n=100, pressure=1e9, max_steps=1000)
    out = tmp_path / "bad.h5"
    with pytest.raises(NoEquilibriumError) as exc:
        pack(s, out)
    assert str(out.with_suffix(".log")) in str(exc.value)
    assert "max_steps" in str(exc.value)
    assert not out.exists()
    assert [p.name for p in tmp_path.iterdir()] == ["bad.log"]


@pytest.mark.engine
@needs_yade
def test_timeout_fails_cleanly(tmp_path):
    s = small_scene(n=100)
    out = tmp_path / "slow.h5"
    with pytest.raises(EngineTimeoutError) as exc:
        pack(s, out, timeout=2.0)
    assert str(out.with_suffix(".log")) in str(exc.value)
    assert not out.exists()
    assert [p.name for p in tmp_path.iterdir()] == ["slow.log"]
