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
