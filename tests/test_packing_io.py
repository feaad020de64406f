"""The packing file, the table reader and the command line's error behaviour."""

import json
import logging
import subprocess
import sys

import numpy as np
import pytest

from pyetc import synthetic
from pyetc.cli import main
from pyetc.errors import DumpFormatError, PackingError, PyetcFileError, SceneError
from pyetc.neighbors import find_pairs
from pyetc.packing import Packing, read_packing
from pyetc.readers.table import read_table


def test_round_trip(tmp_path):
    p = synthetic.jittered_packing(5, seed=4)
    p.stress = np.diag([1e4, 1.1e4, 0.9e4])
    p.attrs.update({"engine": "test", "seed": 4, "scene": {"a": 1}})
    path = tmp_path / "p.h5"
    p.write(path)
    q = read_packing(path)
    import h5py

    with h5py.File(path) as f:    # SI units recorded for the root scalars and materials
        units = json.loads(f.attrs["attribute_units"])
        assert units["box_lo"] == "m" and units["porosity"] == "1"
        assert json.loads(f["materials"][p.material_names[0]].attrs["units"])["conductivity"] == "W/(m K)"
    assert "units" not in q.materials[0][1]
    np.testing.assert_array_equal(q.positions, p.positions)
    np.testing.assert_array_equal(q.radii, p.radii)
    np.testing.assert_array_equal(q.contacts.i, p.contacts.i)
    np.testing.assert_array_equal(q.contacts.overlap, p.contacts.overlap)
    np.testing.assert_array_equal(q.stress, p.stress)
    assert q.materials == p.materials
    assert q.attrs["engine"] == "test" and q.attrs["seed"] == 4
    assert json.loads(q.attrs["scene"]) == {"a": 1}
    assert q.porosity() == pytest.approx(p.porosity())
    import h5py

    with h5py.File(path) as f:
        assert f["particles/radius"].attrs["units"] == "m"
        assert f["contacts/normal_force"].attrs["units"] == "N"
        assert f["state/stress"].attrs["units"] == "Pa"
    assert [x.name for x in tmp_path.iterdir()] == ["p.h5"]  # no temporary left behind


def test_a_changed_packing_is_written_with_its_own_counts(tmp_path):
    # the attributes of the file it was read from replaced the computed ones
    import h5py

    from pyetc import __version__
    from pyetc.packing import replace

    path = tmp_path / "p.h5"
    synthetic.simple_cubic(3, overlap=1e-5, periodic=True).write(path)
    p = read_packing(path)
    p.attrs.update(pyetc_version="0.0.1", format="old", format_version=0)
    for q in (synthetic.tile(p, (2, 1, 1)), replace(p, contacts=p.contacts.subset(slice(0, 3)))):
        q.write(tmp_path / "q.h5")
        with h5py.File(tmp_path / "q.h5") as f:
            assert (f.attrs["n_particles"], f.attrs["n_contacts"]) == (q.n_particles, len(q.contacts))
            assert (f.attrs["porosity"], f.attrs["coordination"]) == (q.porosity(), q.coordination())
            assert (f.attrs["pyetc_version"], f.attrs["format"], f.attrs["format_version"]) == (
                __version__, "pyetc-packing", 1)
    assert q.coordination() != p.coordination() and q.porosity() != p.porosity()


def test_invalid_packing_is_not_written(tmp_path):
    p = synthetic.simple_cubic(3)
    bad = Packing(p.positions, np.where(np.arange(p.n_particles) == 4, np.nan, p.radii), p.material,
                  p.materials, p.box_lo, p.box_hi, p.periodic)
    with pytest.raises(PackingError, match="radius"):
        bad.write(tmp_path / "bad.h5")
    assert list(tmp_path.iterdir()) == []


def test_non_finite_box_and_bad_engine_areas_are_refused(tmp_path):
    p = synthetic.simple_cubic(3)
    hi = p.box_hi.copy()
    hi[2] = np.inf
    bad = Packing(p.positions, p.radii, p.material, p.materials, p.box_lo, hi, p.periodic)
    with pytest.raises(PackingError, match="box is not finite"):
        bad.validate()
    for area in (-1.0, np.inf):
        q = synthetic.simple_cubic(3)
        q.contacts.area[:] = 1e-9
        q.contacts.area[0] = area
        with pytest.raises(PackingError, match="engine contact area"):
            q.write(tmp_path / "q.h5")
    q.contacts.area[0] = np.nan  # not reported: allowed
    q.validate()
    assert list(tmp_path.iterdir()) == []


def test_not_a_packing_file(tmp_path):
    f = tmp_path / "x.h5"
    f.write_text("hello")
    with pytest.raises(PyetcFileError, match="not an HDF5"):
        read_packing(f)
    with pytest.raises(PyetcFileError, match="no such"):
        read_packing(tmp_path / "none.h5")


def test_table_reader_formats(tmp_path):
    p = synthetic.jittered_packing(4, seed=9, periodic=False)
    ws = tmp_path / "t.txt"
    np.savetxt(ws, np.column_stack([p.positions, p.radii]), header="x y z r")
    csv = tmp_path / "t.csv"
    with open(csv, "w") as fh:
        fh.write("x,y,z,r,material\n")
        for (x, y, z), r in zip(p.positions, p.radii):
            fh.write(f"{x:.17g},{y:.17g},{z:.17g},{r:.17g},glass\n")
    a = read_table(ws, material="glass")
    b = read_table(csv)
    np.testing.assert_allclose(a.positions, b.positions, rtol=1e-15)
    assert b.material_names == ["glass"]
    assert b.materials[0][1]["conductivity"] == pytest.approx(1.124)
    i, j, _, ov = find_pairs(b.positions, b.radii, b.box_lo, b.box_hi, b.periodic)
    assert len(b.contacts) == int(np.sum(ov > 0))
    np.testing.assert_allclose(np.sort(b.contacts.overlap), np.sort(ov[ov > 0]))
    box = read_table(csv, box=[-1e-3, 9e-3, -1e-3, 9e-3, -1e-3, 9e-3])
    np.testing.assert_allclose(box.box_lo, -1e-3)


def test_a_table_packing_records_no_engine_provenance(tmp_path):
    # it wrote seed -1 and empty engine_version / template_hash, read as values
    rows = _lattice_rows(2, 1e-3, 2e-3)
    p = read_table(_write(tmp_path / "t.txt", rows), material="glass")
    assert p.attrs["engine"] == "table" and p.attrs["source_file"] == str(tmp_path / "t.txt")
    assert not {"seed", "engine_version", "template_hash"} & set(p.attrs)


def test_table_reader_errors(tmp_path):
    ragged = tmp_path / "ragged.txt"
    ragged.write_text("0 0 0 1e-3\n1e-3 0 0\n")
    with pytest.raises(DumpFormatError, match="line 2"):
        read_table(ragged, material="glass")
    nomat = tmp_path / "nomat.txt"
    nomat.write_text("0 0 0 1e-3\n")
    with pytest.raises(SceneError, match="--material"):
        read_table(nomat)
    unknown = tmp_path / "unknown.txt"
    unknown.write_text("0 0 0 1e-3 unobtainium\n")
    with pytest.raises(SceneError, match="unobtainium"):
        read_table(unknown)
    neg = tmp_path / "neg.txt"
    neg.write_text("0 0 0 -1e-3\n")
    with pytest.raises(PackingError, match="radius"):
        read_table(neg, material="glass")


def test_cli_errors_exit_nonzero_without_output(tmp_path, capsys):
    p = synthetic.simple_cubic(3, periodic=False)
    path = tmp_path / "p.h5"
    p.write(path)
    out = tmp_path / "r.json"
    assert main(["etc", str(path), "--law", "bob", "-o", str(out)]) == 0
    assert json.loads(out.read_text())["k_eff"] > 0
    assert (tmp_path / "r.h5").exists()
    bad = tmp_path / "bad.json"
    code = main(["etc", str(path), "--conductivity", "glass=-3", "-o", str(bad)])
    assert code == 2 and not bad.exists()
    err = capsys.readouterr().err
    assert "conductivity.glass" in err and "-3" in err
    code = main(["etc", str(path), "--param", "kappa=3", "-o", str(bad)])
    assert code == 2 and "kappa" in capsys.readouterr().err and not bad.exists()
    table = tmp_path / "t.txt"
    table.write_text("0 0 0 1e-3\n")
    h5 = tmp_path / "t.h5"
    assert main(["import", "table", str(table), "-o", str(h5)]) == 2
    assert not h5.exists()
    # the console script is installed and returns the same codes
    proc = subprocess.run([sys.executable, "-m", "pyetc.cli", "etc", str(tmp_path / "missing.h5")],
                          capture_output=True, text=True)
    assert proc.returncode == 4 and "no such packing file" in proc.stderr


def test_fabric_deviator_comes_with_its_isotropic_expectation():
    # pyetc predict's |F - I/3| had an expectation; the table's sqrt(3/2) norm had none
    from pyetc.analytic.inputs import fabric_anisotropy
    from pyetc.metrics import packing_metrics

    p = synthetic.jittered_packing(8, seed=3, periodic=True)
    m = packing_metrics(p)
    fa = fabric_anisotropy(p)
    assert m["fabric_deviator_isotropic"] == pytest.approx(1 / np.sqrt(m["n_contacts"]))
    assert m["fabric_deviator"] / m["fabric_deviator_isotropic"] == pytest.approx(fa["ratio"],
                                                                               rel=1e-9)


def test_metrics_of_a_cell_too_small_for_the_effective_zone(tmp_path, capsys):
    """A periodic cell three spheres wide cannot hold an effective zone of one radius
    (epsilon 1) under the minimum-image convention: the zone coordination is None with
    the reason, the other metrics stand, and ``pyetc info`` still works."""
    from pyetc.metrics import packing_metrics
    from pyetc.synthetic import simple_cubic

    small = packing_metrics(simple_cubic(3), epsilon=1.0)
    assert small["coordination_zone"] is None and small["Zzone_glass_glass"] is None
    assert "minimum-image" in small["coordination_zone_note"]
    assert small["coordination"] == pytest.approx(6.0)
    # half a radius fits, and a simple-cubic lattice has no second neighbour within it
    ok = packing_metrics(simple_cubic(3), epsilon=0.5)
    assert ok["coordination_zone"] == pytest.approx(6.0) and "coordination_zone_note" not in ok
    # the cutoff is recorded with the count (a bob network records epsilon 0 for itself)
    assert ok["coordination_zone_epsilon"] == 0.5
    path = tmp_path / "small.h5"
    simple_cubic(3).write(path)
    assert main(["info", str(path), "--epsilon", "1.0"]) == 0
    assert '"coordination_zone": null' in capsys.readouterr().out


def test_spatial_order_interleaves_the_axes():
    from pyetc.neighbors import spatial_order
    # unit cells at the corners of a 2x2x2 block: the code of a cell is x + 2 y + 4 z
    corners = np.array([[x, y, z] for z in (1.5, 0.5) for y in (0.5, 1.5) for x in (1.5, 0.5)])
    code = [(c[0] > 1) + 2 * (c[1] > 1) + 4 * (c[2] > 1) for c in corners]
    np.testing.assert_array_equal(spatial_order(corners, 1.0), np.argsort(code))
    rng = np.random.default_rng(4)
    x = rng.random((2000, 3)) * np.array([2.0, 1.0, 3.0])
    perm = spatial_order(x, 0.05)
    np.testing.assert_array_equal(np.sort(perm), np.arange(2000))
    hop = np.linalg.norm(np.diff(x[perm], axis=0), axis=1).mean()
    assert hop < 0.2 * np.linalg.norm(np.diff(x, axis=0), axis=1).mean()


def test_one_large_sphere_fits_a_cell_under_four_of_its_radii():
    """The minimum-image convention needs every pair cutoff below half the cell: that
    of the two largest spheres.  A cell 2.5 radii of its one large sphere wide, with
    small spheres around it, was refused as if two large spheres could meet."""
    from pyetc.neighbors import minimum_image
    rng = np.random.default_rng(3)
    L = 2.5
    per = np.array([True, True, True])
    for r_small in (0.05, 0.1):
        x = rng.uniform(0, L, (80, 3))
        r = rng.uniform(0.5, 1.0, 80) * r_small
        r[0] = 1.0
        i, j, _, _ = find_pairs(x, r, [0] * 3, [L] * 3, per, rel_gap=0.3)
        a, c = np.triu_indices(80, 1)
        d = np.linalg.norm(minimum_image(x[c] - x[a], np.full(3, L), per), axis=1)
        near = d - r[a] - r[c] < 0.3 * 2 * r[a] * r[c] / (r[a] + r[c])
        assert (i.size == near.sum() and i.size > 0
                and set(zip(i.tolist(), j.tolist())) == set(zip(a[near].tolist(), c[near].tolist())))
    # two large spheres in that cell, or one reaching its own image, are refused
    r[1] = 1.0
    with pytest.raises(PackingError, match="twice the largest pair cutoff"):
        find_pairs(x, r, [0] * 3, [L] * 3, per)
    with pytest.raises(PackingError, match="its own image"):
        find_pairs(x[:1], [1.3], [0] * 3, [L] * 3, per)
    # also beside a small sphere (the check took the second-largest radius)
    with pytest.raises(PackingError, match="its own image"):
        find_pairs([[1, 1, 1], [0.3, 0.3, 0.3]], [1.0, 0.01], [0] * 3, [2.05] * 3, per,
                   rel_gap=0.1)


EXAMPLE = __import__("pathlib").Path(__file__).resolve().parent.parent / "examples" / "glass-rubber-R4-F40.yaml"


def _one_line_error(capsys, *needles):
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err and len(err.splitlines()) == 1, err
    for n in needles:
        assert n in err, err
    return err


def test_etc_output_names_that_would_overwrite_inputs_are_refused(tmp_path, capsys):
    # -o PACKING.json would write the arrays over PACKING.h5, -o X.h5 the JSON over them
    p = synthetic.simple_cubic(3, periodic=False)
    path = tmp_path / "p.h5"
    p.write(path)
    before = path.read_bytes()
    assert main(["etc", str(path), "-o", str(tmp_path / "p.json")]) == 2
    _one_line_error(capsys, "overwrite the input packing")
    assert main(["etc", str(path), "-o", str(tmp_path / "res.h5")]) == 2
    _one_line_error(capsys, "RESULT.json")
    # nor may --vtk replace the packing or the result's own files (it did)
    for vtk, out in (("p.h5", None), ("s.h5", "s.json"), ("t.json", "t.json")):
        argv = ["etc", str(path), "--vtk", str(tmp_path / vtk)]
        assert main(argv + (["-o", str(tmp_path / out)] if out else [])) == 2
        _one_line_error(capsys, "VTK file would overwrite")
    assert path.read_bytes() == before and sorted(x.name for x in tmp_path.iterdir()) == ["p.h5"]
    read_packing(path)


def test_unusable_outputs_and_inputs_give_one_line(tmp_path, capsys):
    p = synthetic.simple_cubic(3, periodic=False)
    path = tmp_path / "p.h5"
    p.write(path)
    afile = tmp_path / "afile"
    afile.write_text("x")
    adir = tmp_path / "adir"
    adir.mkdir()
    # an output path through a regular file
    assert main(["etc", str(path), "-o", str(afile / "r.json")]) == 4
    _one_line_error(capsys, "cannot write the output")
    assert main(["render", str(EXAMPLE), "-o", str(afile / "deck")]) == 4
    _one_line_error(capsys, "cannot write the output")
    # a directory or a binary file where a text input belongs
    assert main(["render", str(adir), "-o", str(tmp_path / "d1")]) == 4
    _one_line_error(capsys, "scene file is a directory")
    assert main(["render", str(path), "-o", str(tmp_path / "d2")]) == 2
    _one_line_error(capsys, "not a text file")
    assert main(["import", "table", str(adir), "--material", "glass-bead", "-o", str(tmp_path / "t.h5")]) == 4
    _one_line_error(capsys, "particle table is a directory")
    assert main(["fit", str(path)]) == 2
    _one_line_error(capsys, "results file is not a text file")
    # a NaN tolerance would pass every convergence test
    assert main(["etc", str(path), "--rtol", "nan", "-o", str(tmp_path / "r.json")]) == 2
    _one_line_error(capsys, "rtol")
    assert main(["etc", str(path), "--ktol", "-1", "-o", str(tmp_path / "r.json")]) == 2
    _one_line_error(capsys, "ktol")
    assert sorted(x.name for x in tmp_path.iterdir()) == ["adir", "afile", "p.h5"]


def test_failed_render_and_non_finite_scene_values_leave_nothing(tmp_path, capsys):
    import yaml

    scene = yaml.safe_load(EXAMPLE.read_text())
    bad = dict(scene, compression={**scene.get("compression", {}), "pressure": float("nan")})
    f = tmp_path / "nan.yaml"
    f.write_text(yaml.safe_dump(bad))
    assert main(["render", str(f), "-o", str(tmp_path / "deck")]) == 2
    _one_line_error(capsys, "compression.pressure", "finite")
    # 30 similar spheres cannot be placed at random without overlap at solid fraction 0.5
    bad = dict(scene, particles=30, compression={**scene.get("compression", {}),
                                                  "initial_solid_fraction": 0.5})
    bad["components"] = [dict(c, diameter={"uniform": [2.5e-4, 3.0e-4]}) for c in scene["components"]]
    f.write_text(yaml.safe_dump(bad))
    # the initial cloud cannot be placed (after the deck directory would have been made):
    # nothing is left (the same path serves both engines; YADE's placement gives up later)
    assert main(["render", str(f), "-o", str(tmp_path / "deck")]) == 2
    _one_line_error(capsys, "initial_solid_fraction")
    assert sorted(x.name for x in tmp_path.iterdir()) == ["nan.yaml"]
    # a good render replaces an earlier deck directory whole
    deck = tmp_path / "deck"
    assert main(["render", str(EXAMPLE), "-o", str(deck)]) == 0
    (deck / "stale.txt").write_text("old")
    assert main(["render", str(EXAMPLE), "-o", str(deck)]) == 0
    assert not (deck / "stale.txt").exists() and (deck / "in.packing").exists()
    capsys.readouterr()
    # but not a directory that is no deck, nor one holding the scene: it deleted them,
    # the scene and the user's other files with it (-o . or -o ..)
    other = tmp_path / "work"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    scene_copy = other / "scene.yaml"
    scene_copy.write_text(EXAMPLE.read_text())
    for out, needle in ((other, "holds the scene"), (tmp_path, "holds the scene")):
        assert main(["render", str(scene_copy), "-o", str(out)]) == 2
        _one_line_error(capsys, needle)
    assert main(["render", str(EXAMPLE), "-o", str(other)]) == 2
    _one_line_error(capsys, "not an earlier deck")
    assert sorted(x.name for x in other.iterdir()) == ["notes.txt", "scene.yaml"]
    # an empty directory is fine
    (tmp_path / "empty").mkdir()
    assert main(["render", str(EXAMPLE), "-o", str(tmp_path / "empty")]) == 0
    # pack: the packing or its log may not be the scene, nor the log the packing
    # (-o scene.yaml overwrote the scene, or deleted it when the run failed)
    capsys.readouterr()
    for out, needle in ((scene_copy, "replace the scene"), (other / "scene.log", "suffix .log"),
                        (other / "scene.h5", None)):
        if needle is None:
            log_scene = other / "scene.log"
            log_scene.write_text(EXAMPLE.read_text())
            assert main(["pack", str(log_scene), "-o", str(out)]) == 2
            _one_line_error(capsys, "engine log would replace the scene")
        else:
            assert main(["pack", str(scene_copy), "-o", str(out)]) == 2
            _one_line_error(capsys, needle)
    assert scene_copy.read_text() == EXAMPLE.read_text()


def test_table_import_materials_file_and_scene_option(tmp_path, capsys):
    table = tmp_path / "t.txt"
    table.write_text("".join(f"{x * 2e-3} 0 0 1e-3 glass\n" for x in range(3)))
    out = tmp_path / "t.h5"
    mats = tmp_path / "m.yaml"
    for text, needle in (("glass: [1, 2", "not valid YAML"), ("- glass\n", "mapping"),
                         ("glass: notadict\n", "materials.glass"),
                         ("glass: {preset: glass-bead, poisson: 0.9}\n", "materials.glass.poisson"),
                         ("glass: {preset: glass-bead, density: -5}\n", "materials.glass.density"),
                         ("glass: {preset: glass-bead, colour: red}\n", "materials.glass.colour")):
        mats.write_text(text)
        assert main(["import", "table", str(table), "--materials", str(mats), "-o", str(out)]) == 2
        _one_line_error(capsys, needle)
    assert main(["import", "table", str(table), "--materials", str(tmp_path / "none.yaml"),
                 "-o", str(out)]) == 4
    _one_line_error(capsys, "no such materials file")
    # --scene belongs to engine runs; before, it made a table import print success and write nothing
    assert main(["import", "table", str(table), "--scene", str(EXAMPLE), "-o", str(out)]) == 2
    _one_line_error(capsys, "--scene")
    assert not out.exists()
    mats.write_text("glass: {preset: glass-bead}\n")
    assert main(["import", "table", str(table), "--materials", str(mats), "-o", str(out)]) == 0
    assert read_packing(out).n_particles == 3
    # material names are kept as written: YAML reads the key 01 as the number 1, which
    # did not match the table's text "01" ("no material '01'")
    table.write_text("".join(f"{x * 2e-3} 0 0 1e-3 {m}\n" for x, m in ((0, "01"), (1, "1.50"), (2, "01"))))
    mats.write_text("01: {preset: glass-bead}\n1.50: {preset: rubber}\n")
    assert main(["import", "table", str(table), "--materials", str(mats), "-o", str(out)]) == 0
    got = read_packing(out)
    assert sorted(got.material_names) == ["01", "1.50"]
    assert [got.material_names[m] for m in got.material] == ["01", "1.50", "01"]


def test_table_particles_outside_the_given_box_are_refused(tmp_path, capsys):
    table = tmp_path / "t.txt"
    table.write_text("1e-3 1e-3 1e-3 1e-3\n# comment\n5e-3 1e-3 1e-3 1e-3\n")
    out = tmp_path / "t.h5"
    args = ["import", "table", str(table), "--material", "glass-bead", "-o", str(out), "--box"]
    assert main(args + ["0", "4e-3", "0", "4e-3", "0", "4e-3"]) == 2
    _one_line_error(capsys, "outside the box", "line 3")
    assert not out.exists()
    assert main(args + ["0", "6e-3", "0", "4e-3", "0", "4e-3"]) == 0


def test_convergence_refuses_bad_lists_and_records_provenance(tmp_path, capsys):
    p = synthetic.simple_cubic(4, periodic=False)
    p.attrs.update({"engine": "test", "seed": 3})
    path = tmp_path / "p.h5"
    p.write(path)
    out = tmp_path / "c.json"
    for opts, needle in ((["--rtols", "abc"], "rtols"), (["--solvers", "cholesky"], "solvers"),
                         (["--param", "foo=1"], "foo"), (["--param", "chiglass-rubber=0.1"], "chiglass"),
                         # 0 ran at 1e-10 under the label "rtol 0"
                         (["--rtols", "0"], "rtols"), (["--ktols", "1e-8,1"], "ktols"),
                         (["--rtols", "1e-20"], "rtols")):
        assert main(["convergence", str(path), *opts, "-o", str(out)]) == 2
        _one_line_error(capsys, needle)
    assert not out.exists()
    assert main(["convergence", str(path), "--solvers", "direct,amg", "--rtols", "1e-8",
                 "--ktols", "1e-8", "-o", str(out)]) == 0
    d = json.loads(out.read_text())
    assert d["provenance"]["engine"] == "test" and d["provenance"]["seed"] == 3
    assert d["boundary"] == "walls" and max(r["rel_error"] for r in d["rows"]) < 1e-6


def test_damaged_packing_files_are_named_not_tracebacks(tmp_path, capsys):
    import h5py

    p = synthetic.simple_cubic(3, periodic=False)
    good = tmp_path / "good.h5"
    p.write(good)

    def damaged(name, edit):
        path = tmp_path / f"{name}.h5"
        path.write_bytes(good.read_bytes())
        with h5py.File(path, "r+") as f:
            edit(f)
        return path

    def short_contacts(f):
        i = f["contacts/i"][()]
        del f["contacts/i"]
        f["contacts/i"] = i[:-1]

    def stress4(f):
        del f["state/stress"]
        f["state/stress"] = np.zeros(4)

    cases = {
        "order": (lambda f: f["materials"].attrs.__setitem__("order", "not json"), "damaged"),
        "stress": (stress4, "damaged"),
        "contacts": (short_contacts, "contact arrays differ"),
        "material": (lambda f: f["materials/glass"].attrs.__setitem__("conductivity", "high"), "damaged"),
        "version": (lambda f: f.attrs.__setitem__("format_version", 99), "format_version 99"),
        "version-text": (lambda f: f.attrs.__setitem__("format_version", "one"),
                         "format_version 'one' is not an integer"),
        "version-half": (lambda f: f.attrs.__setitem__("format_version", 1.5),
                         "format_version 1.5 is not an integer"),
        "box": (lambda f: f.attrs.__setitem__("box_lo", [0.0, 0.0]), "damaged"),
    }
    for name, (edit, needle) in cases.items():
        path = damaged(name, edit)
        assert main(["info", str(path)]) in (3, 4), name
        _one_line_error(capsys, str(path), needle)
    # version 1 written as text or a float by another writer ("format_version 1; this
    # pyetc reads version 1")
    for version in ("1", 1.0):
        assert read_packing(damaged("version-1", lambda f: f.attrs.__setitem__(
            "format_version", version))).n_particles == p.n_particles


def test_mis_shaped_and_fractional_datasets_are_refused_not_reshaped(tmp_path, capsys):
    # a (3, N) position table (MATLAB, Julia, Fortran) was read as N scrambled centres,
    # a stress of 9 values as a 3x3 one, and ids 1.7 or rows i + 0.5 were truncated
    import h5py

    p = synthetic.simple_cubic(3, periodic=False)
    good = tmp_path / "good.h5"
    p.write(good)

    def damaged(name, dataset, value):
        path = tmp_path / f"{name}.h5"
        path.write_bytes(good.read_bytes())
        with h5py.File(path, "r+") as f:
            data = value(f[dataset][()])
            del f[dataset]
            f[dataset] = data
        return path

    cases = {
        "position": ("particles/position", np.transpose, "shape (3, 27), expected (N, 3)"),
        "branch": ("contacts/branch", np.transpose, "expected (C, 3)"),
        "stress": ("state/stress", np.ravel, "shape (9,), expected (3, 3)"),
        "radius": ("particles/radius", lambda a: a[:, None], "expected (N,)"),
        "id": ("particles/id", lambda a: a + 0.7, "must hold integers; element 0 is 1.7"),
        "material": ("particles/material", lambda a: a + 0.7, "must hold integers"),
        "i": ("contacts/i", lambda a: a + 0.5, "must hold integers"),
        "j": ("contacts/j", lambda a: a.astype("S8"), "expected integers"),
    }
    for name, (dataset, value, needle) in cases.items():
        path = damaged(name, dataset, value)
        assert main(["info", str(path)]) == 4, name
        _one_line_error(capsys, str(path), f"/{dataset}", needle)
    # integral values in a float dtype (a writer without integer types) are integers
    path = damaged("float-ids", "particles/id", lambda a: a.astype(float))
    np.testing.assert_array_equal(read_packing(path).ids, p.ids)
    path = tmp_path / "material-dataset.h5"
    path.write_bytes(good.read_bytes())
    with h5py.File(path, "r+") as f:
        del f["materials/glass"]
        f["materials/glass"] = np.zeros(3)
    assert main(["info", str(path)]) == 4
    _one_line_error(capsys, str(path), "/materials/glass", "expected a group")


def test_errors_after_reading_name_the_file_they_came_from(tmp_path, capsys):
    p = synthetic.simple_cubic(3, periodic=False)
    path = tmp_path / "p.h5"
    p.write(path)
    # the network stage: a non-periodic packing asked for the periodic solve
    assert main(["etc", str(path), "--boundary", "periodic"]) == 2
    _one_line_error(capsys, str(path), "boundary")
    assert main(["etc", str(tmp_path)]) == 4
    _one_line_error(capsys, "is a directory")
    # the fit: the file and the row as a spreadsheet counts data rows (from 1)
    csv_ = tmp_path / "t.csv"
    csv_.write_text("k_eff,porosity\n0.1,0.4\nabc,0.4\n")
    assert main(["fit", str(csv_)]) == 2
    _one_line_error(capsys, str(csv_), "row 2: k_eff")


def test_command_reference_is_current():
    # docs/cli.md is generated from the parsers (`make docs`); an option added or
    # changed without regenerating it fails here
    from pathlib import Path

    from pyetc.cli import reference_markdown

    doc = Path(__file__).resolve().parent.parent / "docs" / "cli.md"
    assert doc.read_text() == reference_markdown(), "run `make docs`"


def test_outputs_are_standard_json_and_null_reads_back_as_nan(tmp_path, capsys):
    """RFC 8259 has no NaN or Infinity: a quantity not measured is written as null
    (the tokens Python writes for them are refused by jq, JavaScript and most other
    parsers), numpy values as plain numbers, and the sweep's table reads null as NaN."""
    from pyetc.aggregate import _num
    from pyetc.atomic import write_json

    def strict(text):
        def refuse(token):
            raise ValueError(f"non-standard token {token}")

        return json.loads(text, parse_constant=refuse)

    path = tmp_path / "r.json"
    write_json(path, {"k_planes": float("nan"), "inf": [np.inf, -np.inf, np.float32(1.5)],
                      "arr": np.array([1.0, np.nan]), "flag": np.bool_(True), "n": np.int64(3),
                      "nested": ({"x": np.float64("nan")},), "text": "NaN"})
    got = strict(path.read_text())
    assert got == {"k_planes": None, "inf": [None, None, 1.5], "arr": [1.0, None], "flag": True,
                   "n": 3, "nested": [{"x": None}], "text": "NaN"}
    assert np.isnan(_num(got["k_planes"])) and _num(got["n"]) == 3.0
    # a packing without a size ratio (one material): `pyetc info` prints null for it
    p = tmp_path / "mono.h5"
    synthetic.simple_cubic(3).write(p)
    assert main(["info", str(p)]) == 0
    assert strict(capsys.readouterr().out)["metrics"]["coordination"] == pytest.approx(6.0)
    # and `pyetc etc`'s result and the summary in its arrays file: a periodic cell has
    # no planes, so k_planes is not measured
    assert main(["etc", str(p), "--law", "bob", "--boundary", "periodic",
                 "-o", str(tmp_path / "e.json")]) == 0
    res = strict((tmp_path / "e.json").read_text())
    assert res["k_planes"] is None and res["k_eff"] > 0
    import h5py

    with h5py.File(tmp_path / "e.h5") as f:
        assert strict(f.attrs["summary"])["k_eff"] == res["k_eff"]


def _lattice_rows(n, r, spacing):
    g = np.arange(n) * spacing
    return np.array([(x, y, z, r) for x in g for y in g for z in g])


def test_table_headers_name_their_columns(tmp_path):
    rows = _lattice_rows(3, 1e-3, 1.9e-3)
    want = read_table(_write(tmp_path / "plain.txt", rows), material="glass")
    # pandas' header for unnamed columns is not a particle (it was one, of radius 3 m)
    pd_csv = tmp_path / "pandas.csv"
    pd_csv.write_text("0,1,2,3\n" + "\n".join(",".join(f"{v:.17g}" for v in row)
                                              for row in rows) + "\n")
    assert read_table(pd_csv, material="glass").n_particles == 27
    # a header of names says which column is which: diameters, another order, extra
    # columns, quotes and a byte-order mark
    named = tmp_path / "named.csv"
    named.write_text("\ufeffid,\"D\",x,y,z\n" + "\n".join(
        f"{k},\"{2 * r:.17g}\",{x:.17g},{y:.17g},{z:.17g}" for k, (x, y, z, r) in
        enumerate(rows)) + "\n", encoding="utf-8")
    got = read_table(named, material="glass")
    np.testing.assert_allclose(got.positions, want.positions, rtol=1e-15)
    np.testing.assert_allclose(got.radii, want.radii, rtol=1e-15)
    assert len(got.contacts) == len(want.contacts) == 54
    # a Latin-1 degree sign in a comment is still text
    latin = tmp_path / "latin.txt"
    latin.write_bytes("# 20 \xb0C\n".encode("latin-1") + (tmp_path / "plain.txt").read_bytes())
    assert read_table(latin, material="glass").n_particles == 27
    # headers that do not name every column, as before names were read: the plain
    # layout (x y z rad, four names over a material column, six columns)
    for header, extra in (("x y z rad", ""), ("x y z r", " glass"), (None, " glass 7")):
        t = tmp_path / "plain_layout.txt"
        t.write_text(((header + "\n") if header else "") + "".join(
            " ".join(f"{v:.17g}" for v in row) + extra + "\n" for row in rows))
        got = read_table(t, material=None if extra else "glass")
        np.testing.assert_allclose(got.radii, want.radii, rtol=1e-15)
    # pandas' index column (to_csv without index=False) is dropped, named or not
    for head in (",0,1,2,3", ",x,y,z,r"):
        t = tmp_path / "pd_index.csv"
        t.write_text(head + "\n" + "".join(f"{k}," + ",".join(f"{v:.17g}" for v in row) + "\n"
                                           for k, row in enumerate(rows)))
        got = read_table(t, material="glass")
        np.testing.assert_allclose(got.positions, want.positions, rtol=1e-15)


def _write(path, rows, header=None):
    path.write_text(((header + "\n") if header else "")
                    + "\n".join(" ".join(f"{v:.17g}" for v in row) for row in rows) + "\n")
    return path


def test_table_geometry_that_has_no_packing_is_refused(tmp_path):
    # spheres exactly touching (spacing 2r): not contacts, whatever round-off the centres
    # carry (a random share of them were, coordination 0 to 3 depending on r)
    for r in (0.05, 0.5, 0.0015):
        p = read_table(_write(tmp_path / "touch.txt", _lattice_rows(10, r, 2 * r)),
                       material="glass")
        assert len(p.contacts) == 0, r
    # two particles at one centre, and a sphere inside another: no packing (porosity
    # NaN or wrong before)
    for rows, what in (([(0, 0, 0, 0.5), (0, 0, 0, 0.5), (1, 0, 0, 0.5)], "share a centre"),
                       ([(0, 0, 0, 1.0), (0.5, 0, 0, 0.1)], "inside")):
        with pytest.raises(PackingError, match=what):
            read_table(_write(tmp_path / "bad.txt", np.array(rows, float)), material="glass")
    # large overlaps are no reason to refuse: the volume check counts their lenses
    big = synthetic.simple_cubic(6, overlap=0.4e-3, periodic=False)
    ok = read_table(_write(tmp_path / "big.txt", np.column_stack([big.positions, big.radii])),
                    material="glass", box=np.column_stack([big.box_lo, big.box_hi]).ravel())
    assert ok.porosity() == pytest.approx(big.porosity(), rel=1e-12) and ok.porosity() > 0
    # a box cutting through the spheres: porosity below zero (-0.24 before)
    rows = _lattice_rows(4, 1e-3, 2e-3)
    with pytest.raises(PackingError, match="porosity"):
        read_table(_write(tmp_path / "cut.txt", rows), material="glass",
                   box=[0, 6e-3, 0, 6e-3, 0, 6e-3])
    # one particle in a periodic cell too small for it (porosity -3.19 before)
    with pytest.raises(PackingError, match="minimum-image"):
        read_table(_write(tmp_path / "one.txt", np.array([[0.5, 0.5, 0.5, 1.0]])),
                   material="glass", box=[0, 1, 0, 1, 0, 1], periodic=True)


def test_packing_files_that_would_miscount_are_refused(tmp_path, capsys):
    from pyetc.metrics import spanning_cluster
    from pyetc.packing import Contacts, replace, write_packing

    p = synthetic.simple_cubic(6, overlap=1e-5, periodic=True)
    # unwrapped centres (whole box lengths away): the same spanning cluster
    shift = np.zeros_like(p.positions)
    shift[::3, 2] = 2 * p.box_lengths[2]
    shift[1::3, 0] = -p.box_lengths[0]
    moved = replace(p, positions=p.positions + shift)
    want = spanning_cluster(p, np.ones(p.n_particles, bool))
    assert spanning_cluster(moved, np.ones(p.n_particles, bool)) == want and want["spanning"]
    # a pair listed twice counts its contact twice
    c = p.contacts
    dup = replace(p, contacts=Contacts(np.append(c.i, c.j[0]), np.append(c.j, c.i[0]),
                                       np.append(c.overlap, c.overlap[0]),
                                       np.vstack([c.branch, -c.branch[0]])))
    with pytest.raises(PackingError, match="more than once"):
        dup.validate()
    # a material name that would be an HDF5 path
    bad = replace(p, materials=[("a/b", p.materials[0][1])])
    with pytest.raises(PackingError, match="material name"):
        write_packing(bad, tmp_path / "x.h5")
    assert not (tmp_path / "x.h5").exists()
    # `pyetc import liggghts RUN -o RUN/particles.dump` would replace a dump of the run
    import shutil
    from pathlib import Path

    run = tmp_path / "run"
    shutil.copytree(Path(__file__).parent / "data" / "liggghts", run)
    dump = (run / "particles.dump").read_bytes()
    assert main(["import", "liggghts", str(run), "-o", str(run / "particles.dump")]) == 2
    assert "output" in capsys.readouterr().err and (run / "particles.dump").read_bytes() == dump
    assert main(["import", "liggghts", str(run), "-o", str(run / "packing.h5")]) == 0
    assert main(["import", "liggghts", str(run), "-o", str(run / "packing.h5")]) == 0
    # `pyetc import table T -o T` would replace the table with the packing
    t = _write(tmp_path / "t.txt", _lattice_rows(3, 1e-3, 1.9e-3))
    before = t.read_text()
    assert main(["import", "table", str(t), "--material", "glass", "-o", str(t)]) == 2
    assert "output" in capsys.readouterr().err and t.read_text() == before
    # nor the materials file it is made with (the YAML became HDF5, exit 0)
    mats = tmp_path / "mats.yaml"
    mats.write_text("glass: {preset: glass-bead}\n")
    assert main(["import", "table", str(t), "--material", "glass", "--materials", str(mats),
                 "-o", str(mats)]) == 2
    _one_line_error(capsys, "output", f"--materials file {mats}")
    assert mats.read_text() == "glass: {preset: glass-bead}\n"
    # a materials file whose keys YAML reads as numbers names the table's text column
    mats = tmp_path / "m.yaml"
    mats.write_text("1: {preset: glass-bead}\n")
    t5 = tmp_path / "t5.txt"
    t5.write_text("".join(f"{x:.17g} {y:.17g} {z:.17g} {r:.17g} 1\n"
                          for x, y, z, r in _lattice_rows(3, 1e-3, 1.9e-3)))
    assert main(["import", "table", str(t5), "--materials", str(mats),
                 "-o", str(tmp_path / "t5.h5")]) == 0


def test_a_contact_list_that_does_not_belong_to_the_positions_is_refused(tmp_path):
    from pathlib import Path

    from pyetc.engines import import_run

    # recorded engine output agrees to ~1e-14 of r_i + r_j: far inside the tolerance 1e-9
    data = Path(__file__).parent / "data"
    for q in (read_packing(data / "packings" / "mono-glass-liggghts.h5"),
              import_run("liggghts", data / "liggghts"), import_run("yade", data / "yade")):
        c = q.contacts
        rsum = q.radii[c.i] + q.radii[c.j]
        image = q.minimum_image(q.positions[c.j] - q.positions[c.i])
        assert np.max(np.linalg.norm(c.branch - image, axis=1) / rsum) < 1e-13
        geometric = rsum - np.linalg.norm(c.branch, axis=1)
        assert np.max(np.abs(c.overlap - geometric) / rsum) < 1e-13
    p = synthetic.simple_cubic(3, overlap=1e-5, periodic=True)
    ids = (p.ids[p.contacts.i[0]], p.ids[p.contacts.j[0]])
    p.contacts.overlap[0] *= 1.01
    with pytest.raises(PackingError, match=rf"particles {ids[0]} and {ids[1]}: overlap "
                                           r".* but r_i \+ r_j - \|branch\| is"):
        p.write(tmp_path / "p.h5")
    # a branch j -> i, and one a whole box length away from the minimum image
    for wrong in (lambda b, L: -b, lambda b, L: b + L):
        p = synthetic.simple_cubic(3, overlap=1e-5, periodic=True)
        p.contacts.branch[0] = wrong(p.contacts.branch[0], p.box_lengths)
        with pytest.raises(PackingError, match="branch vector .* but the minimum image"):
            p.write(tmp_path / "p.h5")
    assert not (tmp_path / "p.h5").exists()


def test_values_the_format_excludes_are_refused(tmp_path, capsys, caplog):
    import h5py

    from pyetc.packing import replace

    p = synthetic.simple_cubic(3, overlap=1e-5, periodic=True)
    nan = np.full((3, 3), np.nan)
    for stress in (nan, np.diag([1e4, 1.1e4, 0.9e4])):     # unknown, or a tensor
        replace(p, stress=stress).validate()
    for stress in (np.diag([1e4, np.inf, 1e4]), np.where(np.eye(3) > 0, 1e4, np.nan)):
        with pytest.raises(PackingError, match="stress tensor .* is not finite"):
            replace(p, stress=stress).write(tmp_path / "q.h5")
    ids = (p.ids[p.contacts.i[0]], p.ids[p.contacts.j[0]])
    for overlap in (0.0, -1e-6):
        q = synthetic.simple_cubic(3, overlap=1e-5, periodic=True)
        q.contacts.overlap[0] = overlap
        with pytest.raises(PackingError, match=rf"particles {ids[0]} and {ids[1]} are in the contact "
                                               rf"list with overlap {overlap!r} m; .* must be > 0"):
            q.write(tmp_path / "q.h5")
    q = synthetic.simple_cubic(3, overlap=1e-5, periodic=True)
    q.contacts.normal_force[:] = 1e-3
    for force in (-1e-3, np.inf):
        q.contacts.normal_force[0] = force
        with pytest.raises(PackingError, match=rf"particles {ids[0]} and {ids[1]} has the normal "
                                               rf"force {force!r} N; .* magnitude"):
            q.write(tmp_path / "q.h5")
    q.contacts.normal_force[0] = np.nan     # not reported: allowed
    q.validate()
    assert not (tmp_path / "q.h5").exists()
    # root attributes that summarise other arrays than the file's (pyetc up to 0a0dd55
    # wrote a tiled packing with its source's counts): the arrays' values, with a warning
    good = tmp_path / "good.h5"
    p.write(good)
    truth = read_packing(good).attrs
    for key, change, ok in (("n_particles", 1, False), ("n_contacts", -1, False),
                            ("porosity", 1e-6, False), ("coordination", 0.1, False),
                            ("porosity", 1e-13, True), ("coordination", 1e-13, True)):
        path = tmp_path / f"{key}.h5"
        path.write_bytes(good.read_bytes())
        with h5py.File(path, "r+") as f:
            stored = (f.attrs[key] + change).item()
            f.attrs[key] = stored
        caplog.clear()
        with caplog.at_level(logging.WARNING, logger="pyetc.packing"):
            back = read_packing(path).attrs[key]
        if ok:
            assert not caplog.records and back == stored
            continue
        assert back == pytest.approx(truth[key], rel=1e-12, abs=1e-15)
        assert f"{path}: the root attribute {key} is {stored!r}" in caplog.text
        assert "np.float64" not in caplog.text         # the arrays' value as a plain number
    # a missing dataset is named by its path (it was h5py's "Unable to synchronously
    # open object (object 'area' doesn't exist)")
    path = tmp_path / "noarea.h5"
    path.write_bytes(good.read_bytes())
    with h5py.File(path, "r+") as f:
        del f["contacts/area"]
    with pytest.raises(PyetcFileError, match="lacks the dataset /contacts/area"):
        read_packing(path)


def test_the_conducting_material_is_one_the_packing_holds():
    from pyetc.metrics import packing_metrics
    from pyetc.packing import replace

    p = synthetic.simple_cubic(4, overlap=1e-5, periodic=True)
    # an unused material that conducts better (chrome) is listed after glass
    chrome = dict(p.materials[0][1], conductivity=40.0)
    q = replace(p, materials=p.materials + [("chrome", chrome)])
    m = packing_metrics(q)
    assert m["conductive_material"] == "glass" and m["conductive_fraction"] == 1.0
    assert m["spanning_cluster"]["spanning"]


def test_etc_records_its_wall_temperatures_and_what_the_vtk_file_holds(tmp_path):
    import h5py

    p = synthetic.simple_cubic(4, periodic=True)
    path = tmp_path / "p.h5"
    p.write(path)
    assert main(["etc", str(path), "--law", "bob", "-o", str(tmp_path / "w.json")]) == 0
    w = json.loads((tmp_path / "w.json").read_text())
    assert (w["t_hot"], w["t_cold"]) == (5.0, 1.0)
    with h5py.File(tmp_path / "w.h5") as f:
        # held at 5 and 1 degC: temperatures, not kelvins (they were labelled K)
        assert f["temperature"].attrs["units"] == "degC"
        assert np.nanmax(f["temperature"][()]) == 5.0
    assert main(["etc", str(path), "--law", "bob", "--boundary", "periodic", "--axis", "x",
                 "--vtk", str(tmp_path / "t.vtk"), "-o", str(tmp_path / "q.json")]) == 0
    q = json.loads((tmp_path / "q.json").read_text())
    assert q["vtk"]["gradient_axis"] == "x" and q["axis"] == "xyz"


def test_isotropic_fabric_reads_its_sampling_value_in_root_mean_square():
    # eq. 24: sqrt(2/(3C)) is the RMS of |F - I/3| for C isotropic normals, and the
    # mean is 0.9515 of it (chi with 5 degrees of freedom over sqrt(5))
    from pyetc.analytic.inputs import fabric_anisotropy

    rng = np.random.default_rng(24)
    for c in (50, 400):
        ratios = []
        for _ in range(1500):
            n = rng.normal(size=(c, 3))
            ratios.append(fabric_anisotropy(n / np.linalg.norm(n, axis=1)[:, None])["ratio"])
        ratios = np.asarray(ratios)
        assert np.sqrt(np.mean(ratios ** 2)) == pytest.approx(1.0, abs=0.03)
        assert np.mean(ratios) == pytest.approx(0.9515, abs=0.03)


def test_the_coordination_of_an_absent_material_is_undefined():
    # it was 0: Fig. 7b would draw a glass Z of 0 at F = 0, where there is no glass
    from pyetc.metrics import pair_coordination

    z = pair_coordination(np.array([0, 0, 0]), np.array([0, 1]), np.array([1, 2]), 2)
    np.testing.assert_allclose(z[0], [4 / 3, 0.0])
    assert np.all(np.isnan(z[1]))


def test_contact_angle_histogram_against_its_isotropic_expectation():
    """The rose diagram's histogram of polar angles from the axis: isotropic normals
    fill the bins as the difference of cos (uniform |cos theta|), normals along the
    axis fall in the first bin, normals across it in the last."""
    from pyetc.metrics import contact_angle_histogram

    rng = np.random.default_rng(3)
    v = rng.normal(size=(40000, 3))
    edges, counts, expected = contact_angle_histogram(v, axis=2, bins=9)
    assert edges[0] == 0 and edges[-1] == pytest.approx(np.pi / 2) and len(counts) == 9
    assert counts.sum() == 40000 and expected.sum() == pytest.approx(40000)
    chi2 = float(((counts - expected) ** 2 / expected).sum())
    assert chi2 < 30                    # 8 degrees of freedom: p ~ 2e-4 at 30
    # the sign of a normal does not matter (|cos|), nor the axis named
    along = np.tile([0.0, 0.0, -1.0], (10, 1))
    assert contact_angle_histogram(along, axis=2, bins=9)[1][0] == 10
    assert contact_angle_histogram(along, axis=0, bins=9)[1][-1] == 10
    # a fabric stretched along z: too many small angles
    stretched = v * [1.0, 1.0, 3.0]
    _, c2, e2 = contact_angle_histogram(stretched, axis=2, bins=9)
    assert c2[0] > 2 * e2[0] and c2[-1] < 0.5 * e2[-1]
