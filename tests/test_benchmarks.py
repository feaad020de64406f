"""Tests of the packing benchmark scripts' failure path, with the engines patched out.

A failed run must leave its log on disk and the scripts' final message must name the
run and that log (the work directories used to be deleted, so the "see log" path of a
timeout pointed to nothing).
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import pytest

from benchmarks import bench_packing_liggghts as BL
from benchmarks import bench_packing_yade as BY
from pyetc.errors import ConfigError, EngineTimeoutError


def _timeout(engine):
    def run(scene, workdir, *, np=1, timeout, log_path):
        Path(log_path).write_text("step 1\n")
        raise EngineTimeoutError(f"timed out after {timeout:g} s", log=log_path, engine=engine)
    return run


def test_liggghts_failed_run_keeps_its_log(monkeypatch, tmp_path):
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    monkeypatch.setattr(BL.drv, "run", _timeout("liggghts"))
    r = BL.run_one("R1-F40", 50, "default", 1, 3.0)
    assert r["error"] == "EngineTimeoutError"
    assert Path(r["log"]).read_text() == "step 1\n"
    lines = BL.failure_report({("R1-F40", 50, "default", 1): r})
    assert len(lines) == 1
    assert "R1-F40 N 50 default seed 1" in lines[0] and r["log"] in lines[0]
    assert lines[0].count(r["log"]) == 1


def test_liggghts_unknown_mixture_stops_before_any_run(monkeypatch):
    monkeypatch.setattr(BL, "run_one", lambda *a, **k: pytest.fail("a run was started"))
    with pytest.raises(SystemExit, match="unknown mixture 'F100'"):
        BL.main(["--mixtures", "R1-F40", "F100", "--no-write"])


def test_yade_failed_run_keeps_its_log(monkeypatch, tmp_path):
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    monkeypatch.setattr(BY.Y, "run", _timeout("yade"))
    r = BY.run_case(50, 1.0, 0.4, 1, "default", 3.0)
    assert r["status"].startswith("failed: yade: timed out after 3 s")
    assert Path(r["log"]).read_text() == "step 1\n"
    json.dumps(r)  # the row goes to the JSON file
    (line,) = BY.failure_report([r])
    assert "N 50 R_D 1 F 0.4 seed 1 default" in line and line.count(r["log"]) == 1


def _too_small(packing, law):
    if law == "yun-evans":
        raise ConfigError("the periodic cell is too small for the effective zone of this "
                          "epsilon (...); lower it", field="epsilon", value=0.5)
    raise ConfigError("unknown law", field="law", value=law)


def test_k_eff_of_a_cell_too_small_for_the_law_is_none(monkeypatch):
    # N 1000 at R_D 0.25 (YADE): a 0.72 mm cell holds its contacts but not yun-evans'
    # zone; the ConfigError crashed the script after every run had been made
    monkeypatch.setattr(BY, "build_network", _too_small)
    monkeypatch.setattr(BL, "build_network", _too_small)
    assert BY._k_eff(None, "yun-evans") is None
    with pytest.raises(ConfigError, match="unknown law"):
        BY._k_eff(None, "bob")
    with pytest.raises(ConfigError, match="unknown law"):
        BL.conductivities(None)
    monkeypatch.setattr(BL, "solve_periodic", lambda p, net: type("R", (), {"k_eff": 1.0}))
    monkeypatch.setattr(BL, "build_network", lambda p, law: _too_small(p, law)
                        if law == "yun-evans" else None)
    assert BL.conductivities(None) == [1.0, None]


def test_an_unexpected_error_in_one_run_keeps_the_other_rows(monkeypatch, tmp_path, capsys):
    # the pool's workers are forked: the patched functions are theirs too
    def run_case(n, rd, f, seed, case, timeout, tolerance=0.01):
        if rd == 0.25:
            raise ValueError("a bug")
        return {"N": n, "R_D": rd, "F": f, "seed": seed, "case": case,
                "tolerance": tolerance, "status": "failed: yade: timed out", "wall": 1.0,
                "cpu": float("nan")}
    monkeypatch.setattr(BY, "run_case", run_case)
    monkeypatch.setattr(BY.Y, "version", lambda: "test")
    out = tmp_path / "rows.json"
    with pytest.raises(SystemExit) as info:
        BY.main(["--n", "1000", "--rd", "1", "0.25", "--cases", "default", "--json", str(out),
                 "--no-doc"])
    assert info.value.code == 1
    rows = json.loads(out.read_text())
    assert sorted(r["R_D"] for r in rows) == [0.25, 1.0]
    err = capsys.readouterr().err
    assert "failed: N 1000 R_D 0.25 F 0.4 seed 1 default: ValueError: a bug" in err

    def run_one(mix, n, config, seed, timeout, tolerance=0.01, boundary="periodic"):
        raise ValueError("a bug")
    monkeypatch.setattr(BL, "run_one", run_one)
    monkeypatch.setattr(BL.drv, "version", lambda: "test")
    assert BL.main(["--sizes", "1000", "--configs", "default", "--seeds", "1", "2",
                    "--no-write"]) == 1
    err = capsys.readouterr().err
    assert "failed: R1-F40 N 1000 default seed 2: a bug" in err


def test_yade_table_shows_a_missing_k_eff_as_a_dash():
    row = {"N": 1000, "R_D": 0.25, "F": 0.4, "seed": 1, "case": "default", "status": "ok",
           "density_scale": 1.0, "timestep": 6.35e-8, "wall": 33.5, "cpu": 32.4,
           "steps": 17087, "porosity": 0.38, "Z": 4.2, "stress": [1e4, 1e4, 1e4],
           "overlap": 1e-3, "k_solid": 0.0123, "k_air": None}
    line = BY.table([row]).splitlines()[-1]
    assert line.endswith("| 0.0123 | - |")
    assert line.count("|") == 18


def _pair_factors(config, mix="R4-F40"):
    """radius_factor of a config as run_one builds it: {"glass-glass": f, ...}."""
    _, eng, comp, *mats = BL.CONFIGS[config]
    sim = BL.mixture_scene(mix, 1000, 1, eng, 0.01, "periodic", comp, *mats)
    real = BL.mixture_scene(mix, 1000, 1, eng, 0.01, "periodic", comp, *BL.real_overrides(mats))
    names = list(sim.materials)
    f = BL.radius_factor([(n, sim.materials[n]) for n in names], real.materials)
    return {f"{a}-{b}": f[x, y] for x, a in enumerate(names) for y, b in enumerate(names)}


def test_radius_factor_is_exactly_one_without_softening():
    for config in ("default", "ref", "ds0.1", "rubber0.1", "p0.5"):
        assert set(_pair_factors(config).values()) == {1.0}, config


def test_radius_factor_of_softened_glass_by_hand():
    f = _pair_factors("glassG0.25")
    # glass-glass: E*_sim / E*_real = 1/4 (same Poisson), a_real = a_sim 4^(-1/3)
    assert f["glass-glass"] == pytest.approx(0.6299605249474366, rel=1e-12)
    # glass-rubber: 1/E* = (1 - 0.31^2)/(2 G_g 1.31) + (1 - 0.49^2)/(2 2.9e7 1.49), with
    # G_g = 7.25e9 (sim) and 2.9e10 (real): (8.80500e-9 / 8.84069e-9)^(1/3)
    assert f["glass-rubber"] == pytest.approx(0.9986525263425349, rel=1e-12)
    assert f["rubber-glass"] == f["glass-rubber"]
    assert f["rubber-rubber"] == 1.0
    assert _pair_factors("glassG0.5")["glass-glass"] == pytest.approx(0.5 ** (1 / 3), rel=1e-12)


def test_corrected_k_eff_of_a_softened_glass_packing():
    # one material: every contact radius scales by 4^(-1/3), so bob's k_eff (linear in
    # the radii) does too; the recomputed yun-evans network at factor 1 is the law's own
    import numpy as np

    from pyetc import synthetic
    from pyetc.network import build_network

    p = synthetic.jittered_packing(5, seed=3)
    name, rec = p.materials[0]
    real = {name: dict(rec)}
    p.materials = [(name, {**rec, "shear_modulus": rec["shear_modulus"] / 4})]
    k_sim = BL.conductivities(p)
    k_corr = BL.conductivities(p, real_materials=real)
    assert k_corr[0] == pytest.approx(k_sim[0] * 0.25 ** (1 / 3), rel=1e-9)
    assert k_corr[1] < k_sim[1]
    assert BL.conductivities(p, real_materials={name: p.materials[0][1]}) == k_sim
    for law in ("bob", "yun-evans"):
        net = build_network(p, law)
        same = BL.rescaled_network(p, net, np.ones(net.n_edges))
        np.testing.assert_allclose(same.H, net.H, rtol=1e-13)
        half = BL.rescaled_network(p, net, np.full(net.n_edges, 0.5))
        np.testing.assert_array_equal(half.overlap, net.overlap)
        np.testing.assert_array_equal(half.a, 0.5 * net.a)
        assert np.all(half.H <= net.H) and np.any(half.H < net.H)


def test_summaries_say_when_a_lever_ran_other_seeds_and_filter_them(tmp_path, capsys):
    from benchmarks import summarize_packing as SP

    rows = [{"mixture": "R4-F40", "N": 3000, "config": cfg, "seed": s, "steps": 1000 * s,
             "cpu": 1.0, "porosity": 0.3, "Z": 3.5, "P": 1e4}
            for cfg, seeds in (("default", (1, 2, 3, 4)), ("lever", (1, 2, 3)))
            for s in seeds]
    path = tmp_path / "rows.jsonl"
    path.write_text("".join(json.dumps(r) + "\n" for r in rows))
    SP.main([str(path), "--ref", "default"])
    captured = capsys.readouterr()
    assert "R4-F40 N 3000 lever ran seeds [1, 2, 3], default [1, 2, 3, 4]" in captured.err
    SP.main([str(path), "--ref", "default", "--seeds", "1", "2", "3"])
    captured = capsys.readouterr()
    assert captured.err == ""
    assert "| R4-F40 | 3000 | default | 1,2,3 | 2000 ± 1000 |" in captured.out


def test_summaries_read_deck_edit_rows_with_the_edit_options_as_configuration(tmp_path, capsys):
    from benchmarks import summarize_packing as SP

    rows = [{"mixture": "R4-F40", "n": 3000, "seed": s, "edit": edit, "steps": steps * s,
             "wall": 2.0 * s, "porosity": 0.3, "Z": 3.5, "P": 1e4, "k_solid": 0.016, **opts}
            for edit, steps, opts in (("shipped", 1000, {}), ("creepstep", 500, {"factor": 1.5}))
            for s in (1, 2, 3)]
    rows.append({"mixture": "R4-F40", "n": 3000, "seed": 4, "edit": "creepstep", "factor": 2.0,
                 "error": "timeout"})
    path = tmp_path / "edits.jsonl"
    path.write_text("".join(json.dumps(r) + "\n" for r in rows))
    loaded = SP.load(path)
    assert {r["config"] for r in loaded} == {"shipped", "creepstep factor=1.5",
                                             "creepstep factor=2"}
    assert next(r for r in loaded if r["seed"] == 2 and r["config"] == "shipped")["cpu"] == 4.0
    SP.main([str(path), "--ref", "shipped"])
    out = capsys.readouterr().out
    assert "| R4-F40 | 3000 | creepstep factor=1.5 | 2.00 | 1.00 |" in out
    # freeze rows differ by where and how long the box was fixed, and by the spins
    frozen = [{"mixture": "R4-F40", "n": 3000, "seed": 1, "edit": "freeze", "steps": 192723,
               "wall": 160.0, "porosity": 0.3, "Z": 3.5, "P": 9.9e3, "k_solid": 0.016,
               "factor": 2.0, "at": 170000, "rounds": 40, "zero_spin": spin}
              for spin in (False, True)]
    path.write_text("".join(json.dumps(r) + "\n" for r in frozen))
    frozen.append({**frozen[0], "no_rotation": True})
    path.write_text("".join(json.dumps(r) + "\n" for r in frozen))
    assert [r["config"] for r in SP.load(path)] == [
        "freeze factor=2 at=170000 rounds=40 zero_spin=0",
        "freeze factor=2 at=170000 rounds=40 zero_spin=1",
        "freeze factor=2 at=170000 rounds=40 zero_spin=0 no_rotation=1"]


def test_creepstep_edit_inserts_one_guarded_longer_step_and_the_kjam_rescale(tmp_path):
    import re

    from benchmarks import deck_edits_liggghts as DE
    from pyetc.engines import liggghts as drv

    # N 300 is below the smallest R4-F40 cell the driver accepts
    drv.render(BL.mixture_scene("R4-F40", 1000, 1), tmp_path)
    shipped = (tmp_path / drv.DECK).read_text()
    edited = DE.creepstep_deck(shipped, factor=1.5, pressure=1e4)
    (dt,) = re.findall(r"^timestep\s+(\S+)$", shipped, re.M)
    (kjam,) = re.findall(r"^variable kjam\s+equal (\S+)$", shipped, re.M)
    (gas,) = re.findall(r'^if "\$\{zm\} >= (\S+) && \$\{k\} > \$\{kjam\}"', shipped, re.M)
    added = [ln for ln in edited.splitlines() if ln not in shipped.splitlines()]
    # only lines are added: the shipped deck is the edited one without them
    assert [ln for ln in edited.splitlines() if ln not in added] == shipped.splitlines()
    steps = [ln for ln in added if "timestep" in ln]
    assert len(steps) == 1 and len(re.findall(r"\btimestep ", edited)) == 2
    fire = steps[0]
    # fires once: at the first chunk end in the band with the kjam cap on, and disarms
    assert fire.startswith(f'if "${{creep}} == 0 && ${{okP}} == 1 && ${{zm}} >= {gas}" then ')
    assert '"variable creep equal 1"' in fire and "variable creep equal 0" in added
    (new_dt,) = re.findall(r'"timestep (\S+)"', fire)
    (new_kjam,) = re.findall(r'"variable kjam equal (\S+)"', fire)
    assert float(new_dt) == pytest.approx(1.5 * float(dt), rel=1e-15)
    assert float(new_kjam) == pytest.approx(float(kjam) / 1.5, rel=1e-15)
    # k capped at the new kjam in the chunk it fired, and the firing step reported
    assert 'if "${creepat} == ${stp} && ${k} > ${kjam}" then "variable k equal ${kjam}"' in added
    assert 'print "PYETC_EDIT creep_at ${creepat}"' in added
    # within the servo loop, just before its hand-over to relaxation
    servo, relax = edited.index("label servo"), edited.index("label relax")
    assert servo < edited.index(fire) < edited.index(DE.HANDOVER) < relax
    assert edited.index(DE.HANDOVER) - edited.index(fire) < 2 * len(fire) + 100


def test_freeze_edit_holds_the_servo_to_a_step_then_fixes_the_box(tmp_path):
    import re

    from benchmarks import deck_edits_liggghts as DE
    from pyetc.engines import liggghts as drv

    drv.render(BL.mixture_scene("R4-F40", 1000, 1), tmp_path)
    shipped = (tmp_path / drv.DECK).read_text()
    edited = DE.freeze_deck(shipped, at=170000, rounds=40, pressure=1e4)
    # the hand-over now waits for the step, and jumps to the frozen loop instead
    assert DE.HANDOVER not in edited
    assert edited.count('if "${stp} >= 170000" then "jump SELF frozen"') == 1
    (relax,) = re.findall(r'^run (\d+) post no\nprint "PYETC_PROGRESS \$\{stp\} \$\{maxsteps\} relax',
                          shipped, re.M)
    block = edited.split("label frozen\n", 1)[1].split("label fail\n", 1)[0]
    assert "variable nf loop 40" in block and f"run {relax} post no" in block
    assert block.rstrip().endswith("jump SELF done")
    assert edited.index("label frozen\n") < edited.index("label fail\n")
    # no fix deform in the frozen loop: the box stays where the servo left it
    assert "fix servo" not in block
    # with a factor, the creep step comes first, as the creepstep edit writes it
    both = DE.freeze_deck(shipped, at=170000, rounds=40, factor=2.0)
    assert DE.creepstep_deck(shipped, factor=2.0).split("label fail")[1] in both
    assert 'print "PYETC_EDIT creep_at ${creepat}"' in both
    assert "timestep" in [ln for ln in both.splitlines() if ln not in shipped.splitlines()
                          and ln.startswith("if ")][0]
    # zero_spin: every frozen run starts with the spins zeroed, and only those runs
    spun = DE.freeze_deck(shipped, at=170000, rounds=40, zero_spin=True)
    zero = "set group all omegax 0.0 omegay 0.0 omegaz 0.0"
    assert spun.count(zero) == 1 and zero not in shipped
    assert spun.split("label frozen_round\n", 1)[1].startswith(zero + f"\nrun {relax} post no")
    # no_rotation: the spins zeroed once, then the translations only (fix nve), for the
    # frozen runs alone
    still = DE.freeze_deck(shipped, at=170000, rounds=40, no_rotation=True)
    head = still.split("label frozen\n", 1)
    assert "fix integr all nve\n" not in head[0]
    assert head[1].startswith(zero + "\nunfix integr\nfix integr all nve\nvariable nf loop 40\n")
    assert still.count("unfix integr") == 1
    log = ("PYETC_PROGRESS 149000 3000000 servo P=9999.1 unb=0.004 k=710 Z=3.6 sd=0.1\n"
           "PYETC_PROGRESS 169800 3000000 servo P=9998.9 unb=0.005 k=710 Z=3.5 sd=0.1\n"
           "PYETC_FROZEN 170649 P=9998.0 unb=0.0053 Z=3.5\n"
           "PYETC_FROZEN 171215 P=9997.0 unb=0.0049 Z=3.51\n")
    s = DE.freeze_summary(log, 170000)
    assert s["servo_before"] == [[169800.0, 9998.9, 0.005, 3.5]]
    assert s["frozen"] == [[170649.0, 9998.0, 0.0053, 3.5], [171215.0, 9997.0, 0.0049, 3.51]]


def test_inertia_edit_scales_every_sphere_once_after_they_are_made(tmp_path):
    from pyetc.engines import yade as Y

    scene = BY.lee_scene(300, 1, 0.4, 1, phi0=0.15, timestep_factor=0.9, steps_per_contact=21)
    deck = Y.render(scene, tmp_path)
    shipped = deck.read_text()
    BY.edit_inertia(deck, 2.5)
    edited = deck.read_text()
    added = [ln for ln in edited.splitlines() if ln not in shipped.splitlines()]
    # only two lines added, the loop over the spheres' ids with the factor
    assert [ln for ln in edited.splitlines() if ln not in added] == shipped.splitlines()
    assert added == ["for _i in ids:  # benchmark edit: heavier spins",
                     "    O.bodies[_i].state.inertia = O.bodies[_i].state.inertia * 2.5"]
    # after the spheres exist, before walls (whose inertia is not the spheres') are added
    at = edited.index(added[0])
    assert edited.index(BY.INERTIA_ANCHOR) < at < edited.index("if WALLS:")
    # the case's longer step: min(0.9 t_R, the contact period / 21)
    assert scene.engine_options["steps_per_contact"] == 21
    assert scene.timestep() == pytest.approx(min(0.9 * scene.rayleigh_timestep(),
                                                 scene.contact_timestep()), rel=1e-15)
    # a deck without the anchor (another template) is refused, not edited elsewhere
    deck.write_text(shipped.replace(BY.INERTIA_ANCHOR, "N = len(ids)  # moved\n"))
    with pytest.raises(RuntimeError, match="not there once"):
        BY.edit_inertia(deck, 2.5)
