"""``pyetc import liggghts FILE``: the particle dump of any LIGGGHTS run.

The dumps here are the recorded LIGGGHTS run of tests/data/liggghts, rewritten in the
layouts other decks use (several snapshots, scaled or unwrapped positions, diameters,
other column orders, fixed boundaries).
"""

import logging
from pathlib import Path

import numpy as np
import pytest

from pyetc.cli import main
from pyetc.engines import liggghts
from pyetc.errors import DumpFormatError, SceneError
from pyetc.packing import read_packing
from pyetc.readers.dump import read_particle_dump

RECORDED = Path(__file__).resolve().parent / "data" / "liggghts"
DUMP = RECORDED / "particles.dump"


@pytest.fixture(scope="module")
def run_packing():
    """The recorded run imported from its directory (engine contacts, exact box)."""
    return liggghts.read_output(RECORDED)


def exact_box(p):
    return np.column_stack([p.box_lo, p.box_hi]).ravel().tolist()


def pairs(p):
    """{(id_i, id_j): overlap} of a packing's contacts."""
    c = p.contacts
    a, b = p.ids[c.i], p.ids[c.j]
    return {(min(x, y), max(x, y)): o for x, y, o in zip(a.tolist(), b.tolist(), c.overlap)}


def write_dump(path, p, *, columns=("id", "type", "x", "y", "z", "radius"), bounds=None,
               flags="pp pp pp", timestep=67000, positions=None, order=None, tilt=None,
               fmt=repr):
    """A dump custom snapshot of packing ``p`` in another layout (appended to ``path``)."""
    lo, hi = (p.box_lo, p.box_hi) if bounds is None else bounds
    pos = p.positions if positions is None else positions
    vals = {"id": p.ids, "type": p.material + 1, "x": pos[:, 0], "y": pos[:, 1], "z": pos[:, 2],
            "radius": p.radii, "diameter": 2 * p.radii, "vx": np.zeros(p.n_particles)}
    for k, ax in enumerate("xyz"):
        vals[ax + "s"] = (pos[:, k] - lo[k]) / (hi[k] - lo[k])
        vals[ax + "u"] = pos[:, k]
    rows = np.arange(p.n_particles) if order is None else order
    box_line = "ITEM: BOX BOUNDS " + ("xy xz yz " if tilt is not None else "") + flags
    lines = ["ITEM: TIMESTEP", str(timestep), "ITEM: NUMBER OF ATOMS", str(len(rows)), box_line]
    for k in range(3):
        lines.append(f"{float(lo[k])!r} {float(hi[k])!r}"
                     + (f" {float(tilt[k])!r}" if tilt is not None else ""))
    lines.append("ITEM: ATOMS " + " ".join(columns))
    for r in rows:
        lines.append(" ".join(fmt(float(vals[c][r])) if c not in ("id", "type")
                              else str(int(vals[c][r])) for c in columns))
    with open(path, "a") as fh:
        fh.write("\n".join(lines) + "\n")
    return path


def test_a_dump_file_with_the_exact_box_imports_as_its_run_directory(tmp_path, run_packing):
    out = tmp_path / "d.h5"
    assert main(["import", "liggghts", str(DUMP), "--types", "glass", "rubber", "--box",
                 *map(str, exact_box(run_packing)), "-o", str(out)]) == 0
    p = read_packing(out)
    q = run_packing
    assert p.periodic.all() and p.n_particles == q.n_particles
    np.testing.assert_array_equal(p.ids, q.ids)
    np.testing.assert_allclose(p.positions, q.positions, rtol=0, atol=1e-18)
    np.testing.assert_array_equal(p.radii, q.radii)
    assert [m for m, _ in p.materials] == ["glass", "rubber"]
    np.testing.assert_array_equal(np.array([m for m, _ in p.materials])[p.material],
                                  np.array([m for m, _ in q.materials])[q.material])
    # the geometry gives the engine's own contact list, overlap for overlap
    a, b = pairs(p), pairs(q)
    assert a.keys() == b.keys() and len(a) == 341
    assert max(abs(a[k] - b[k]) / b[k] for k in a) < 1e-9
    assert p.attrs["engine"] == "liggghts-dump" and p.attrs["dump_timestep"] == 67000
    assert p.attrs["box_source"] == "--box"
    assert np.isnan(p.stress).all()        # a particle dump holds no forces


def test_the_header_box_is_coarse_and_says_so(tmp_path, run_packing, caplog):
    """LIGGGHTS 3.8 writes the box bounds to 6 digits: 1e-8 m on a 1.4 mm cell, against
    glass overlaps of a few 1e-8 m; the reader warns and records the box it used."""
    with caplog.at_level(logging.WARNING, logger="pyetc.readers"):
        p = read_particle_dump(DUMP, types=["glass", "rubber"])
    warned = [r.getMessage() for r in caplog.records if "significant digits" in r.getMessage()]
    assert len(warned) == 1 and "--box" in warned[0] and "6 significant digits" in warned[0]
    assert "1.0e-08 m" in warned[0]
    assert p.attrs["box_source"].startswith("dump header (6 significant digits)")
    np.testing.assert_allclose(p.box_hi - p.box_lo, run_packing.box_hi - run_packing.box_lo,
                               rtol=1e-5)
    a, b = pairs(p), pairs(run_packing)
    assert a.keys() == b.keys()
    rel = np.array([abs(a[k] - b[k]) / b[k] for k in a])
    # the overlaps across the boundary move (by up to 11 %), the others do not
    assert 0.01 < rel.max() < 0.2 and np.count_nonzero(rel > 1e-9) < len(rel) / 2
    # with the exact box, nothing to warn about
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="pyetc.readers"):
        read_particle_dump(DUMP, types=["glass", "rubber"], box=exact_box(run_packing))
    assert not [r for r in caplog.records if "significant digits" in r.getMessage()]


def test_dumps_in_other_layouts_give_the_same_packing(tmp_path, run_packing):
    q = run_packing
    ref = pairs(q)
    box = exact_box(q)
    rng = np.random.default_rng(3)
    # several snapshots (a dump every N steps): the last is the packing; scaled
    # positions, diameters, shuffled rows and columns, a column pyetc does not use
    multi = tmp_path / "multi.dump"
    write_dump(multi, q, positions=q.positions[::-1].copy(), timestep=1000)
    write_dump(multi, q, columns=("vx", "diameter", "zs", "type", "ys", "xs", "id"),
               order=rng.permutation(q.n_particles), timestep=67000)
    # unwrapped positions: a sphere that crossed the boundary twice sits two cells away
    shift = rng.integers(-2, 3, size=(q.n_particles, 3)) * (q.box_hi - q.box_lo)
    unwrapped = write_dump(tmp_path / "unwrapped.dump", q, positions=q.positions + shift,
                           columns=("id", "type", "xu", "yu", "zu", "radius"))
    for path in (multi, unwrapped):
        p = read_particle_dump(path, types=["glass", "rubber"], box=box)
        np.testing.assert_array_equal(p.ids, q.ids)
        np.testing.assert_allclose(p.positions, q.positions, rtol=0, atol=1e-15)
        a = pairs(p)
        assert a.keys() == ref.keys(), path
        # scaling to fractions of the box and back rounds the positions (1e-16 m), far
        # below the glass overlaps; unwrapped ones are exact
        assert max(abs(a[k] - ref[k]) / ref[k] for k in a) < 1e-6, path
        assert p.attrs["dump_timestep"] == 67000
    # one material for every type
    p = read_particle_dump(unwrapped, material="glass", box=box)
    assert [m for m, _ in p.materials] == ["glass"] and (p.material == 0).all()


def test_fixed_axes_take_the_spheres_extent_not_the_simulation_box(tmp_path, run_packing):
    """A walls run's box holds a margin around its walls (pyetc's deck: porosity 0.97
    instead of 0.48 from the dump header); along a non-periodic axis the packing is the
    spheres' extent, as for a table."""
    q = run_packing
    lo, hi = q.box_lo.copy(), q.box_hi.copy()
    lo[2] -= 1e-3
    hi[2] += 1e-3
    path = write_dump(tmp_path / "walls.dump", q, bounds=(lo, hi), flags="pp pp ff")
    p = read_particle_dump(path, types=["glass", "rubber"])
    assert p.periodic.tolist() == [True, True, False]
    assert p.box_lo[2] == pytest.approx((q.positions[:, 2] - q.radii).min(), rel=1e-12)
    assert p.box_hi[2] == pytest.approx((q.positions[:, 2] + q.radii).max(), rel=1e-12)
    np.testing.assert_allclose(p.box_lo[:2], q.box_lo[:2])
    # (the periodic cell cut open along z: its spheres reach beyond it; the header box
    # would give 0.77)
    assert 0.4 < p.porosity() < 0.55
    # no pair is joined across the fixed axis
    c = p.contacts
    assert np.allclose(c.branch[:, 2], p.positions[c.j, 2] - p.positions[c.i, 2])


def _error(capsys, *needles):
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err and len(err.splitlines()) == 1, err
    for n in needles:
        assert n in err, err


def test_bad_dump_files_and_options_are_refused_without_output(tmp_path, run_packing, capsys):
    q = run_packing
    out = tmp_path / "x.h5"
    args = ["-o", str(out)]

    def run(path, *opts):
        return main(["import", "liggghts", str(path), *opts, *args])

    assert run(DUMP) == 2
    _error(capsys, "particles.dump", "field 'types'", "types [1, 2]", "--types NAME")
    assert run(DUMP, "--types", "glass") == 2
    _error(capsys, "atom type 2", "names 1 type")
    assert run(DUMP, "--types", "glass", "rubber", "--material", "glass") == 2
    _error(capsys, "not both")
    assert run(DUMP, "--types", "glass", "rubber", "--periodic") == 2
    _error(capsys, "--periodic is not for a dump file", "BOX BOUNDS")
    assert run(DUMP, "--types", "glass", "rubber", "--scene", str(tmp_path / "s.yaml")) == 2
    _error(capsys, "--scene is not for a dump file")
    assert run(DUMP, "--types", "glass", "unobtainium") == 2
    _error(capsys, "unknown material", "unobtainium")
    # --types belongs to dump files only
    assert run(RECORDED, "--types", "glass", "rubber") == 2
    _error(capsys, "--types names the atom types of a LIGGGHTS dump file")
    table = tmp_path / "t.txt"
    table.write_text("0 0 0 1e-4 glass\n")
    assert main(["import", "table", str(table), "--types", "glass", *args]) == 2
    _error(capsys, "a table names its materials")

    tilted = write_dump(tmp_path / "tilted.dump", q, tilt=[1e-5, 0.0, 0.0])
    assert run(tilted, "--types", "glass", "rubber") == 3
    _error(capsys, "tilted.dump", "triclinic")
    no_size = write_dump(tmp_path / "nosize.dump", q, columns=("id", "type", "x", "y", "z"))
    assert run(no_size, "--types", "glass", "rubber") == 3
    _error(capsys, "nosize.dump", "no radius or diameter column")
    no_pos = write_dump(tmp_path / "nopos.dump", q, columns=("id", "type", "radius"))
    assert run(no_pos, "--types", "glass", "rubber") == 3
    _error(capsys, "no position columns")
    no_flags = tmp_path / "noflags.dump"
    no_flags.write_text(DUMP.read_text().replace("BOX BOUNDS pp pp pp", "BOX BOUNDS"))
    assert run(no_flags, "--types", "glass", "rubber") == 3
    _error(capsys, "does not say which axes are periodic")
    # a dump whose last snapshot was cut off while written is refused, not read from
    # the snapshot before it
    cut = tmp_path / "cut.dump"
    write_dump(cut, q, timestep=1000)
    text = cut.read_text() + "\n".join(DUMP.read_text().splitlines()[:40]) + "\n"
    cut.write_text(text)
    assert run(cut, "--types", "glass", "rubber") == 3
    _error(capsys, "cut.dump", "truncated")
    # a --box must have the header's periodic lengths (wrapping into another cell would
    # make another packing), and along a fixed axis hold every centre
    assert run(DUMP, "--types", "glass", "rubber", "--box", *map(str, exact_box(q)[:4]),
               "0.0009", "0.001") == 2
    _error(capsys, "the box along periodic z", "header's")
    lo, hi = q.box_lo.copy(), q.box_hi.copy()
    walls = write_dump(tmp_path / "walls.dump", q, bounds=(lo, hi), flags="pp pp ff")
    assert main(["import", "liggghts", str(walls), "--types", "glass", "rubber", "--box",
                 *map(str, exact_box(q)[:4]), "0.0009", "0.001", *args]) == 2
    _error(capsys, "particle centres lie outside the box")
    assert not out.exists()


def test_read_particle_dump_errors_are_the_documented_classes(tmp_path):
    with pytest.raises(SceneError):
        read_particle_dump(DUMP)
    with pytest.raises(DumpFormatError):
        read_particle_dump(tmp_path / "missing.dump", material="glass")


def test_gzip_compressed_dumps_and_tables_read_as_their_text(tmp_path, run_packing, capsys):
    """LIGGGHTS' dump custom/gz writes gzip files; a table may come as .csv.gz."""
    import gzip

    gz = tmp_path / "particles.dump.gz"
    gz.write_bytes(gzip.compress(DUMP.read_bytes()))
    box = exact_box(run_packing)
    p = read_particle_dump(gz, types=["glass", "rubber"], box=box)
    assert pairs(p) == pairs(read_particle_dump(DUMP, types=["glass", "rubber"], box=box))
    table = tmp_path / "t.csv.gz"
    table.write_bytes(gzip.compress(b"x,y,z,r\n0,0,0,1e-4\n2e-4,0,0,1e-4\n"))
    out = tmp_path / "t.h5"
    assert main(["import", "table", str(table), "--material", "glass", "-o", str(out)]) == 0
    assert read_packing(out).n_particles == 2
    # a cut-off download: refused, naming the file
    damaged = tmp_path / "cut.dump.gz"
    damaged.write_bytes(gz.read_bytes()[:200])
    assert main(["import", "liggghts", str(damaged), "--types", "glass", "rubber",
                 "-o", str(tmp_path / "x.h5")]) == 3
    _error(capsys, "cut.dump.gz", "damaged gzip file")
    assert not (tmp_path / "x.h5").exists()


def test_numbers_written_with_few_digits_are_reported(tmp_path, caplog):
    """YADE's export.text and LIGGGHTS' dump custom write 6 significant digits: on a
    1 mm cell a centre is then rounded to 1e-8 m, against glass overlaps of 1.4e-8 m.
    Measured on the glass packing of tests/data/packings: 45 of its 1535 contacts
    lost (Z 3.837 -> 3.725) and the bob k_eff 4 % low; with 8 digits 2 contacts."""
    from pyetc.readers.table import read_table

    p = read_packing(Path(__file__).resolve().parent / "data" / "packings" /
                     "mono-glass-liggghts.h5")
    box = exact_box(p)
    found = {}
    for name, fmt in (("g6", "%g"), ("g8", "%.8g"), ("g17", "%.17g")):
        table = tmp_path / f"{name}.txt"
        table.write_text("".join(" ".join(fmt % v for v in (*x, r)) + "\n"
                                 for x, r in zip(p.positions, p.radii)))
        caplog.clear()
        with caplog.at_level(logging.WARNING, logger="pyetc.readers"):
            q = read_table(table, material="glass", box=box, periodic=True)
        found[name] = (q, [r.getMessage() for r in caplog.records])
    q, warned = found["g6"]
    assert q.attrs["written_digits"] == 6 and len(warned) == 1
    assert "written with 6 significant digits" in warned[0] and "%.10g" in warned[0]
    assert len(q.contacts) == 1490 and len(p.contacts) == 1535
    for name, n in (("g8", 8), ("g17", 17)):
        q, warned = found[name]
        assert q.attrs["written_digits"] == n and not warned, warned
    assert len(found["g17"][0].contacts) == 1535
    # a dump written with LIGGGHTS' default %g is reported the same way
    caplog.clear()
    dump = write_dump(tmp_path / "g.dump", p, fmt=lambda v: "%g" % v)
    with caplog.at_level(logging.WARNING, logger="pyetc.readers"):
        d = read_particle_dump(dump, material="glass", box=box)
    assert d.attrs["written_digits"] == 6
    assert any("written with 6 significant digits" in r.getMessage() for r in caplog.records)
