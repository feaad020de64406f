"""Bad command-line input: one clear error, the right exit code, nothing touched.

No engine runs here: every refusal below happens before an engine would start.
"""

import json
import os
from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml

from pyetc import synthetic
from pyetc.cli import main
from pyetc.etc import solve_periodic
from pyetc.network import build_network
from pyetc.packing import read_packing
from pyetc.vtk import read_points

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "glass-rubber-R4-F40.yaml"
RECORDED_LIGGGHTS = Path(__file__).resolve().parent / "data" / "liggghts"


def _one_line_error(capsys, *needles):
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err and "Warning" not in err, err
    assert len(err.splitlines()) == 1, err
    for n in needles:
        assert n in err, err
    return err


def _usage_error(capsys, argv, *needles):
    """argparse refusals: exit 2, the option and the value named on the last line."""
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    last = capsys.readouterr().err.strip().splitlines()[-1]
    for n in needles:
        assert n in last, last


@pytest.mark.parametrize("argv, needles", [
    (["pack", "s.yaml", "-o", "p.h5", "--np", "0"], ("--np", "'0'")),
    (["pack", "s.yaml", "-o", "p.h5", "--timeout", "-1"], ("--timeout", "'-1'")),
    (["pack", "s.yaml", "-o", "p.h5", "--timeout", "nan"], ("--timeout", "not finite")),
    (["run", "s.yaml", "d", "--np", "-2"], ("--np", "'-2'")),
    (["info", "p.h5", "--epsilon", "nan"], ("--epsilon", "not finite")),
    (["info", "p.h5", "--epsilon", "-1"], ("--epsilon", "'-1'")),
    (["fit", "t.csv", "--threshold", "-1"], ("--threshold", "'-1'")),
    (["predict", "p.h5", "--sphericity", "nan"], ("--sphericity", "not finite")),
])
def test_numeric_options_are_checked_by_the_parser(capsys, argv, needles):
    _usage_error(capsys, argv, *needles)


def test_table_rows_are_checked_line_by_line(tmp_path, capsys):
    out = tmp_path / "t.h5"
    cases = {
        # a bad first row of a headerless table is data, not a header
        "badfirst.csv": ("1e-3,zz,1e-3,1e-4,glass\n2e-3,0,0,1e-4,glass\n",
                         ("line 1", "column 2 (y)", "'zz'")),
        "badcell.csv": ("x,y,z,r,material\n0,0,0,1e-4,glass\n1e-3,0,abc,1e-4,glass\n",
                        ("line 3", "column 3 (z)", "'abc'")),
        "nan.csv": ("0 0 0 1e-4 glass\n1e-3 nan 0 1e-4 glass\n", ("line 2", "finite")),
        "negr.csv": ("0 0 0 1e-4 glass\n1e-3 0 0 -1e-4 glass\n", ("line 2", "radius", "-1e-4")),
    }
    for name, (text, needles) in cases.items():
        table = tmp_path / name
        table.write_text(text)
        assert main(["import", "table", str(table), "-o", str(out)]) in (2, 3)
        _one_line_error(capsys, name, *needles)
        assert not out.exists()
    # --material is for tables without a material column; it used to overwrite one
    table = tmp_path / "two.csv"
    table.write_text("0 0 0 1e-4 glass\n1e-3 0 0 1e-4 rubber\n")
    assert main(["import", "table", str(table), "--material", "glass", "-o", str(out)]) == 2
    _one_line_error(capsys, "material column", "glass")
    assert main(["import", "table", str(table), "-o", str(out)]) == 0
    assert read_packing(out).material_names == ["glass", "rubber"]
    # an error in a materials file names that file, not the table
    mats = tmp_path / "m.yaml"
    mats.write_text("glass: {preset: glass-bead, density: -5}\n")
    assert main(["import", "table", str(table), "--materials", str(mats), "-o",
                 str(tmp_path / "u.h5")]) == 2
    err = _one_line_error(capsys, "materials.glass.density")
    assert err.split("error: ")[1].startswith(str(mats)), err
    # a boolean or a quoted number, which a scene's schema refuses, was read as 1.0 / 1000
    for bad in ("true", "'1e3'"):
        mats.write_text(f"glass: {{preset: glass-bead, density: {bad}}}\n")
        assert main(["import", "table", str(table), "--materials", str(mats), "-o",
                     str(tmp_path / "u.h5")]) == 2
        _one_line_error(capsys, "materials.glass.density")
    # a name with a newline: the error stays on one line
    mats.write_text('"gla\\nss": {preset: glass-bead}\n')
    plain = tmp_path / "plain.csv"
    plain.write_text("0 0 0 1e-4\n1e-3 0 0 1e-4\n")
    assert main(["import", "table", str(plain), "--materials", str(mats), "--material",
                 "gla\nss", "-o", str(tmp_path / "u.h5")]) == 2
    _one_line_error(capsys, "material name cannot be used")
    assert not (tmp_path / "u.h5").exists()


def test_engine_imports_refuse_table_options_and_wrong_directories(tmp_path, capsys):
    out = tmp_path / "x.h5"
    run = tmp_path / "run"
    run.mkdir()
    for f in RECORDED_LIGGGHTS.iterdir():
        (run / f.name).write_bytes(f.read_bytes())
    assert main(["import", "liggghts", str(run), "--material", "glass", "-o", str(out)]) == 2
    _one_line_error(capsys, "--material is for tables")
    assert main(["import", "yade", str(run), "-o", str(out)]) == 2
    _one_line_error(capsys, "holds a liggghts deck")
    assert main(["import", "liggghts", str(tmp_path / "nowhere"), "-o", str(out)]) == 4
    _one_line_error(capsys, "nowhere: no such run directory")
    assert not out.exists()
    # the plain import keeps what the directory holds: the deck beside the dumps
    assert main(["import", "liggghts", str(run), "-o", str(out)]) == 0
    with h5py.File(out) as f:
        assert f.attrs["deck"] == (run / "in.packing").read_text()


def test_run_checks_the_deck_directory_before_touching_it(tmp_path, capsys):
    deck = tmp_path / "deck"
    assert main(["render", str(EXAMPLE), "-o", str(deck)]) == 0
    capsys.readouterr()
    # what a previous run left must survive every refusal below
    left = {"particles.dump": "old", "pyetc-run.json": "{}"}
    for name, text in left.items():
        (deck / name).write_text(text)
    other = yaml.safe_load(EXAMPLE.read_text())
    other["seed"] = 4
    seed4 = tmp_path / "seed4.yaml"
    seed4.write_text(yaml.safe_dump(other))
    assert main(["run", str(seed4), str(deck)]) == 2
    _one_line_error(capsys, "rendered from another scene")
    assert main(["run", str(EXAMPLE), str(deck), "--engine", "yade"]) == 2
    _one_line_error(capsys, "holds a liggghts deck")
    assert main(["run", str(EXAMPLE), str(deck), "--log", str(tmp_path / "no" / "x.log")]) == 4
    _one_line_error(capsys, "cannot write the engine log")
    # nor may the log replace the scene or the deck (--log scene.yaml overwrote the scene)
    scene_copy = tmp_path / "scene.yaml"
    scene_copy.write_text(EXAMPLE.read_text())
    # a hard link to the scene: the log is written in place, truncating the scene
    hard = tmp_path / "scene-link.log"
    os.link(scene_copy, hard)
    for log, needle in ((scene_copy, "replace the scene"), (hard, "replace the scene"),
                        (deck / "in.packing", "must be a .log"),
                        (deck / "state.txt", "must be a .log"), (deck, "not a directory")):
        assert main(["run", str(scene_copy), str(deck), "--log", str(log)]) == 2
        _one_line_error(capsys, needle)
    assert scene_copy.read_text() == EXAMPLE.read_text()
    for name, text in left.items():
        assert (deck / name).read_text() == text
    # pack onto a directory: refused before the engine starts, no log left
    target = tmp_path / "pk"
    target.mkdir()
    assert main(["pack", str(EXAMPLE), "-o", str(target)]) == 4
    _one_line_error(capsys, "is a directory")
    assert not (tmp_path / "pk.log").exists()
    # render onto a file names that file, not a temporary
    assert main(["render", str(EXAMPLE), "-o", str(seed4)]) == 4
    _one_line_error(capsys, f"{seed4}: exists and is not a directory")


def test_law_options_the_law_has_no_term_for_are_refused(tmp_path, capsys):
    p = synthetic.simple_cubic(3, periodic=False)
    path = tmp_path / "p.h5"
    p.write(path)
    out = tmp_path / "r.json"
    assert main(["etc", str(path), "--law", "bob", "--fluid-conductivity", "5", "-o", str(out)]) == 2
    _one_line_error(capsys, "fluid_conductivity", "no fluid path")
    assert main(["etc", str(path), "--law", "bob", "--param", "chi=0.5", "-o", str(out)]) == 2
    _one_line_error(capsys, "chi")
    assert not out.exists()
    # 0 (vacuum) is what the law assumes anyway
    assert main(["etc", str(path), "--law", "bob", "--fluid-conductivity", "0", "-o", str(out)]) == 0
    assert json.loads(out.read_text())["network"]["fluid_conductivity"] == 0.0
    # yun-evans keeps air as its default
    assert main(["etc", str(path), "-o", str(out)]) == 0
    assert json.loads(out.read_text())["network"]["fluid_conductivity"] == pytest.approx(0.026)


def test_electrical_results_are_in_siemens_per_metre(tmp_path, capsys):
    p = synthetic.simple_cubic(3, periodic=False)
    p.materials[0][1]["electrical_conductivity"] = 5.0e6
    path = tmp_path / "p.h5"
    p.write(path)
    out = tmp_path / "e.json"
    assert main(["etc", str(path), "--law", "electrical", "-o", str(out)]) == 0
    assert "S/m" in capsys.readouterr().out
    assert json.loads(out.read_text())["units"] == "S/m"
    with h5py.File(tmp_path / "e.h5") as f:
        assert f.attrs["units"] == "S/m"
        assert f["plane_conductivity"].attrs["units"] == "S/m"
        assert f["temperature"].attrs["units"] == "V"
    assert main(["etc", str(path), "--law", "bob", "-o", str(out)]) == 0
    assert json.loads(out.read_text())["units"] == "W/(m K)"


def test_a_failed_result_write_leaves_no_vtk(tmp_path, capsys):
    p = synthetic.simple_cubic(3, periodic=False)
    path = tmp_path / "p.h5"
    p.write(path)
    (tmp_path / "r.h5").mkdir()          # the result's arrays cannot be written
    vtk = tmp_path / "T.vtk"
    assert main(["etc", str(path), "--vtk", str(vtk), "-o", str(tmp_path / "r.json")]) == 4
    assert not vtk.exists() and not (tmp_path / "r.json").exists()


def test_metrics_of_a_named_conductive_material_absent_from_the_packing(tmp_path, capsys):
    """At F = 0 a sweep's packing holds no glass: the metrics took the best conductor
    present (rubber) as conductive, so F was 1 and V the solid fraction.  Named, the
    conductive material gives F = V = 0 and no spanning cluster."""
    from pyetc.packing import replace

    p = synthetic.simple_cubic(4, periodic=False, layers=(1.0, 0.1))
    p = replace(p, material=np.ones(p.n_particles, int))      # only "b" (rubber) present
    path = tmp_path / "p.h5"
    p.write(path)
    out = tmp_path / "r.json"
    assert main(["etc", str(path), "--law", "bob", "--fluid-conductivity", "0", "-o", str(out)]) == 0
    m = json.loads(out.read_text())["metrics"]
    assert m["conductive_material"] == "b" and m["conductive_fraction"] == 1.0
    assert main(["etc", str(path), "--law", "bob", "--fluid-conductivity", "0", "--conductive", "a",
                 "-o", str(out)]) == 0
    m = json.loads(out.read_text())["metrics"]
    assert (m["conductive_material"], m["conductive_fraction"], m["conductive_volume_fraction"],
            m["spanning_cluster"]["spanning"]) == ("a", 0.0, 0.0, False)
    capsys.readouterr()
    assert main(["info", str(path), "--conductive", "a"]) == 0
    assert json.loads(capsys.readouterr().out)["metrics"]["conductive_fraction"] == 0.0
    # a packing made from a scene knows its conductive material: the default then
    p.attrs["conductive_material"] = "a"
    p.write(path)
    assert main(["info", str(path)]) == 0
    m = json.loads(capsys.readouterr().out)["metrics"]
    assert (m["conductive_material"], m["conductive_fraction"]) == ("a", 0.0)
    for argv in (["etc", str(path), "--conductive", "glas", "-o", str(tmp_path / "x.json")],
                 ["info", str(path), "--conductive", "glas"]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert "conductive" in err and "glas" in err and str(path) in err
    assert not (tmp_path / "x.json").exists()


def test_vtk_file_holds_every_field_where_a_default_reader_finds_it(tmp_path):
    """VTK's legacy reader loads only the first SCALARS section unless told to read all
    of them, so radius and material were lost to it; they are a FIELD block now.
    (Checked with VTK 9.7.1's readers at their defaults; NaN reads back as NaN.)"""
    from pyetc.vtk import write_points

    rng = np.random.default_rng(0)
    x = rng.random((5, 3))
    f = {"temperature": [1.0, np.nan, 2.0, 3.0, 4.0], "radius": rng.random(5),
         "material": [0, 1, 0, 1, 1]}
    path = tmp_path / "p.vtk"
    write_points(path, x, f)
    text = path.read_text()
    assert text.count("SCALARS") == 1 and "POINT_DATA 5\nSCALARS temperature double 1\n" in text
    assert "FIELD FieldData 2\nradius 1 5 double\n" in text and "\nmaterial 1 5 double\n" in text
    pos, got = read_points(path)
    np.testing.assert_allclose(pos, x, rtol=1e-10)
    assert list(got) == list(f)
    for k in f:
        np.testing.assert_allclose(got[k], f[k], rtol=1e-10)
    with pytest.raises(ValueError, match="one word"):
        write_points(tmp_path / "q.vtk", x, {"two words": np.zeros(5)})
    assert not (tmp_path / "q.vtk").exists()


def test_periodic_vtk_follows_the_axis(tmp_path, capsys):
    p = synthetic.simple_cubic(4, periodic=True)
    path = tmp_path / "p.h5"
    p.write(path)
    fields = {}
    for ax in "xz":
        vtk = tmp_path / f"T{ax}.vtk"
        assert main(["etc", str(path), "--law", "bob", "--boundary", "periodic", "--axis", ax,
                     "--vtk", str(vtk)]) == 0
        fields[ax] = read_points(vtk)[1]["temperature"]
    # on a simple-cubic cell the node field is minus the coordinate along the gradient
    np.testing.assert_allclose(fields["x"] - fields["x"].mean(),
                               -(p.positions[:, 0] - p.positions[:, 0].mean()), atol=1e-12)
    np.testing.assert_allclose(fields["z"] - fields["z"].mean(),
                               -(p.positions[:, 2] - p.positions[:, 2].mean()), atol=1e-12)


def test_an_axis_no_cluster_wraps_along_conducts_exactly_nothing():
    # conducting planes normal to z (insulating ones between): wrapped along x and y only
    p = synthetic.simple_cubic(4, periodic=True, layers=(1.0, 0.0))
    res = solve_periodic(p, build_network(p, "bob"))
    assert np.all(res.tensor[2, :] == 0.0) and np.all(res.tensor[:, 2] == 0.0)
    assert res.tensor[0, 0] > 0 and res.tensor[1, 1] > 0
    assert "along x, y only" in res.note and "k = 0 along z" in res.note
    full = solve_periodic(p, build_network(p, "bob", conductivity={"b": 1.0}))
    assert full.note == "" and full.tensor[2, 2] > 0


def test_fit_refuses_unusable_fixed_values_and_records_what_it_fitted(tmp_path, capsys):
    table = tmp_path / "t.csv"
    rows = ["packing,k_glass,r_glass,v_glass,porosity,z,strain,k_eff"]
    for i, (z, k) in enumerate(((4.0, 0.02), (5.0, 0.03), (6.0, 0.041))):
        rows.append(f"p{i},1.1,1e-4,1.0,0.4,{z},1e-4,{k}")
    table.write_text("\n".join(rows) + "\n")
    for bad in ("c=nan", "c=-1"):
        assert main(["fit", str(table), "--free", "z_scale", "--set", bad]) == 2
        _one_line_error(capsys, "set.c")
    assert main(["fit", str(table), "--model", "hamilton-crosser", "--free", "sphericity"]) == 2
    _one_line_error(capsys, "k_fluid")
    neg = tmp_path / "neg.csv"
    neg.write_text(table.read_text().replace("p1,1.1,1e-4,1.0,0.4", "p1,1.1,1e-4,1.0,-0.5"))
    assert main(["fit", str(neg)]) == 2
    _one_line_error(capsys, "row 2 (p1): porosity", "-0.5")
    out = tmp_path / "fit.json"
    assert main(["fit", str(table), "-o", str(out)]) == 0
    settings = json.loads(out.read_text())["settings"]
    assert settings["target"] == "k_eff" and settings["contact"] == "hertz"
    assert settings["units"] == "W/(m K)"
    # an electrical table fits in its own unit; mixed units are refused
    el = tmp_path / "el.csv"
    lines = table.read_text().splitlines()
    el.write_text("\n".join([lines[0] + ",units"] + [r + ",S/m" for r in lines[1:]]) + "\n")
    assert main(["fit", str(el), "-o", str(out)]) == 0
    assert "S/m" in capsys.readouterr().out
    assert json.loads(out.read_text())["settings"]["units"] == "S/m"
    # k_planes is the same network's result: its unit too (it was taken for W/(m K))
    elp = tmp_path / "elp.csv"
    elp.write_text("\n".join([lines[0] + ",k_planes,units"]
                             + [r + f",{r.split(',')[-1]},S/m" for r in lines[1:]]) + "\n")
    assert main(["fit", str(elp), "--target", "k_planes", "-o", str(out)]) == 0
    assert "S/m" in capsys.readouterr().out
    assert json.loads(out.read_text())["settings"]["units"] == "S/m"
    # a variant's k_planes_<variant> takes the variant's fluid, as k_eff_<variant> does
    var = tmp_path / "var.csv"
    var.write_text("\n".join([lines[0] + ",k_fluid,k_planes_solid,k_fluid_solid"]
                              + [r + f",0.026,{r.split(',')[-1]},0.0" for r in lines[1:]]) + "\n")
    # (the solid variant has no fluid, which Zehner-Schlunder refuses; with the main
    # network's 0.026 it ran)
    assert main(["fit", str(var), "--target", "k_planes_solid", "--model", "zehner-schlunder",
                 "--free", "shape_factor"]) == 2
    _one_line_error(capsys, "k_fluid")
    mixed = tmp_path / "mixed.csv"
    mixed.write_text(el.read_text().replace("p0,1.1,1e-4,1.0,0.4,4.0,1e-4,0.02,S/m",
                                            "p0,1.1,1e-4,1.0,0.4,4.0,1e-4,0.02,W/(m K)"))
    assert main(["fit", str(mixed)]) == 2
    _one_line_error(capsys, "units", "S/m")


def test_convergence_needs_a_solver(tmp_path, capsys):
    p = synthetic.simple_cubic(3, periodic=False)
    path = tmp_path / "p.h5"
    p.write(path)
    assert main(["convergence", str(path), "--solvers", ""]) == 2
    _one_line_error(capsys, "solvers")


@pytest.mark.parametrize("value, ci", [("true", True), ("1", True), ("yes", True),
                                       ("false", False), ("0", False), ("No", False), ("", False)])
def test_ci_switch_reads_the_value(monkeypatch, value, ci):
    from pyetc.engines.runner import under_ci

    monkeypatch.setenv("CI", value)
    assert under_ci() is ci


def test_solver_and_convergence_errors_name_the_packing(tmp_path, capsys):
    # etc wrapped only ConfigError and PackingError with the file; convergence nothing
    p = synthetic.simple_cubic(6, periodic=True, layers=(1.0, 1e-12))
    path = tmp_path / "layer.h5"
    p.write(path)
    # AMG across weak layers of 1e-12 misses its residual (docs/network.md, "Solvers")
    assert main(["etc", str(path), "--law", "bob", "--solver", "amg", "--ktol", "0"]) == 6
    _one_line_error(capsys, f"{path}: ", "amg solve failed")
    assert main(["convergence", str(path), "--law", "bob", "--param", "epsilon=-1"]) == 2
    _one_line_error(capsys, f"{path}: ", "field 'epsilon'")


def test_a_failed_etc_leaves_the_previous_result_and_no_new_file(tmp_path, capsys):
    # the .h5 and the JSON were written one after the other, and the VTK wrapper renamed
    # nothing only for itself: a failure replaced or created the others
    p = synthetic.simple_cubic(3, periodic=False)
    path = tmp_path / "p.h5"
    p.write(path)
    out = tmp_path / "r.json"
    assert main(["etc", str(path), "--law", "bob", "-o", str(out)]) == 0
    before = out.read_text(), (tmp_path / "r.h5").read_bytes()
    (tmp_path / "T.vtk").mkdir()
    assert main(["etc", str(path), "-o", str(out), "--vtk", str(tmp_path / "T.vtk")]) == 4
    _one_line_error(capsys, "T.vtk")
    assert (out.read_text(), (tmp_path / "r.h5").read_bytes()) == before
    # a JSON name taken by a directory: no arrays file either
    (tmp_path / "s.json").mkdir()
    assert main(["etc", str(path), "-o", str(tmp_path / "s.json")]) == 4
    _one_line_error(capsys, "s.json")
    assert not (tmp_path / "s.h5").exists()
    assert sorted(f.name for f in tmp_path.iterdir()) == ["T.vtk", "p.h5", "r.h5", "r.json",
                                                         "s.json"]



def test_a_rename_that_fails_midway_puts_back_what_was_renamed(tmp_path, monkeypatch):
    # the VTK and the JSON were replaced and the JSON named an arrays file of the run
    # before when the last rename failed; now the JSON goes last and the set is restored
    from pyetc import atomic
    from pyetc.atomic import atomic_writes
    from pyetc.errors import PyetcFileError

    old = {"a.h5": "old arrays", "a.json": "old json"}
    for name, text in old.items():
        (tmp_path / name).write_text(text)
    real = os.replace

    def failing(src, dst):
        if os.fspath(dst).endswith("a.json"):
            raise PermissionError(1, "Operation not permitted")
        return real(src, dst)

    monkeypatch.setattr(atomic.os, "replace", failing)
    targets = [tmp_path / "v.vtk", tmp_path / "a.h5", tmp_path / "a.json"]
    with pytest.raises(PyetcFileError, match="a.json"):
        with atomic_writes(targets) as tmps:
            for t in tmps:
                open(t, "w").write("new")
    assert {f.name: f.read_text() for f in tmp_path.iterdir()} == old   # no v.vtk, no temporaries


@pytest.mark.parametrize("link", ["same", "symlink", "hardlink"])
def test_no_output_may_replace_the_input_it_is_made_from(tmp_path, capsys, link):
    # pyetc convergence P.h5 -o P.h5 replaced the packing with its study (exit 0), as
    # predict, fit and validate did; etc compared absolute paths, so a link got past
    packing = tmp_path / "p.h5"
    synthetic.simple_cubic(3, periodic=True).write(packing)
    table = tmp_path / "t.csv"
    table.write_text("packing,k_glass,r_glass,v_glass,porosity,z,strain,k_eff\n"
                     "p0,1.1,1e-4,1.0,0.4,4.0,1e-4,0.02\np1,1.1,1e-4,1.0,0.4,5.0,1e-4,0.03\n")

    def alias(path, name):
        if link == "same":
            return path
        other = tmp_path / name
        (os.symlink if link == "symlink" else os.link)(path, other)
        return other

    before = {p: p.read_bytes() for p in (packing, table)}
    p_alias, t_alias = alias(packing, "alias.h5"), alias(table, "alias.csv")
    for argv in (["predict", str(packing), "-o", str(p_alias)],
                 ["convergence", str(packing), "--solvers", "direct", "-o", str(p_alias)],
                 ["validate", "random", "--packing", str(packing), "-o", str(p_alias)],
                 ["fit", str(table), "-o", str(t_alias)],
                 ["etc", str(p_alias), "--vtk", str(packing)]):
        assert main(argv) == 2, argv
        _one_line_error(capsys, "replace" if argv[0] != "etc" else "overwrite",
                        "input packing" if argv[0] != "fit" else "results table")
    # the result's companion arrays file res.h5 is the packing under another name
    res_h5 = packing if link == "same" else alias(packing, "res.h5")
    assert main(["etc", str(packing), "-o", str(res_h5.with_suffix(".json"))]) == 2
    _one_line_error(capsys, "companion arrays file", "input packing")
    for p, data in before.items():
        assert p.read_bytes() == data


def test_periodic_results_record_no_planes_and_no_flux_tolerance(tmp_path, capsys):
    # a periodic cell measures no planes: k_planes was 0.0 when no cluster wrapped and
    # null when one did; and --ktol, which it cannot use, was recorded as used
    gap, touching = tmp_path / "gap.h5", tmp_path / "touch.h5"
    synthetic.simple_cubic(4, overlap=-0.2e-3, periodic=True).write(gap)
    synthetic.simple_cubic(4, periodic=True).write(touching)
    for packing in (gap, touching):
        out = tmp_path / (packing.stem + "-result.json")
        assert main(["etc", str(packing), "--law", "bob", "--boundary", "periodic",
                     "-o", str(out)]) == 0
        d = json.loads(out.read_text())
        assert d["k_planes"] is None
        assert d["solver_settings"]["ktol"] is None
    assert json.loads((tmp_path / "gap-result.json").read_text())["k_eff"] == 0.0
    walls = tmp_path / "walls.json"
    assert main(["etc", str(gap), "--law", "bob", "-o", str(walls)]) == 0
    d = json.loads(walls.read_text())
    assert d["k_eff"] == 0.0 and d["k_planes"] == 0.0 and d["solver_settings"]["ktol"] == 1e-8
    capsys.readouterr()
    assert main(["etc", str(touching), "--boundary", "periodic", "--ktol", "0.5"]) == 2
    _one_line_error(capsys, "ktol", "0.5", "walls")


def test_band_is_for_walls_and_checked_before_the_packing_is_read(tmp_path, capsys):
    p = tmp_path / "sc.h5"
    synthetic.simple_cubic(4).write(p)
    out = tmp_path / "r.json"
    assert main(["etc", str(p), "--law", "bob", "--band", "2", "-o", str(out)]) == 0
    assert json.loads(out.read_text())["band"] == 2.0
    assert main(["etc", str(p), "--law", "bob", "-o", str(out)]) == 0
    assert json.loads(out.read_text())["band"] == 1.0
    capsys.readouterr()
    assert main(["etc", str(p), "--boundary", "periodic", "--band", "2"]) == 2
    _one_line_error(capsys, "band", "walls")
    # named the packing file as the culprit after reading it and building the network
    for bad in ("0", "-1", "nan"):
        assert main(["etc", str(tmp_path / "absent.h5"), "--band", bad]) == 2
        assert "absent.h5" not in _one_line_error(capsys, "band", "positive")
