"""``pyetc import liggghts FILE --contacts PAIRS --wall-contacts WALLS``: the stress
inside mesh walls, eq. S2 of docs/packing-format.md.

The files are a recorded run of pyetc's walls deck (tests/data/liggghts-walls, README
there), its wall contacts rewritten as a ``compute wall/gran/local`` with other
keywords would write them (the compute's column order of
``pyetc.readers.pair_local.WALL_LAYOUT``, read off the installed engine).
"""

import json
from pathlib import Path

import numpy as np
import pytest

from pyetc.cli import main
from pyetc.engines import liggghts
from pyetc.errors import ConfigError, DumpFormatError
from pyetc.packing import read_packing
from pyetc.readers.dump import read_particle_dump, read_snapshot
from pyetc.readers.pair_local import pair_columns

RECORDED = Path(__file__).resolve().parent / "data" / "liggghts-walls"
DUMP = RECORDED / "particles.dump"
PAIRS = RECORDED / "contacts.dump"
WALLS = RECORDED / "walls.dump"
DECK = list(liggghts.CONTACT_KEYWORDS)
WALL_DECK = list(liggghts.WALL_KEYWORDS)


@pytest.fixture(scope="module")
def state():
    return liggghts.read_state(RECORDED / liggghts.STATE)


@pytest.fixture(scope="module")
def types():
    tom = json.loads((RECORDED / liggghts.META).read_text())["type_of_material"]
    return sorted(tom, key=tom.get)


@pytest.fixture(scope="module")
def walls_values():
    _, _, data = read_snapshot(WALLS, "local", ())
    return dict(zip(liggghts.WALL_COLUMNS, data.T))


def read(types, state, walls=WALLS, keywords=WALL_DECK, **kw):
    return read_particle_dump(DUMP, types=types, box=state["box"].ravel().tolist(),
                              contacts=PAIRS, contact_keywords=DECK, wall_contacts=walls,
                              wall_contact_keywords=keywords, **kw)


def write_walls(path, vals, keywords, *, timestep=46129, fmt=repr, ids=None):
    """A dump local of a compute wall/gran/local with ``keywords`` (its own column order)."""
    names = pair_columns(keywords, wall=True)
    n = len(vals["id"])
    lines = ["ITEM: TIMESTEP", str(timestep), "ITEM: NUMBER OF ENTRIES", str(n),
             "ITEM: BOX BOUNDS ff ff ff", "0 1", "0 1", "0 1",
             "ITEM: ENTRIES " + " ".join(f"c_fw[{k}]" for k in range(1, len(names) + 1))]
    ident = vals["id"] if ids is None else ids
    for r in range(n):
        lines.append(" ".join(
            str(int(ident[r])) if nm == "id" else
            str(int(vals[nm][r])) if nm in ("mesh", "triangle") else fmt(float(vals[nm][r]))
            for nm in names))
    Path(path).write_text("\n".join(lines) + "\n")
    return path


def test_the_wall_contacts_give_the_deck_s_wall_stress(types, state):
    """S2 (particle and wall contacts) is the deck's wall stress, the mean normal force
    per wall area, to the packing's residual imbalance (measured within 6.2e-5); the
    particle contacts alone (S1) miss the walls' share, 18 % of it with 150 particles."""
    p = read(types, state)
    assert p.attrs["wall_contacts"] == 103
    assert "eq. S2" in p.attrs["stress_source"]
    assert p.attrs["wall_contact_keywords"] == " ".join(WALL_DECK)
    walls = np.diag(state["stress"])
    np.testing.assert_allclose(np.diag(p.stress), walls, rtol=2e-4)
    s1 = read_particle_dump(DUMP, types=types, box=state["box"].ravel().tolist(),
                            contacts=PAIRS, contact_keywords=DECK)
    assert np.all(np.diag(s1.stress) < 0.85 * walls)
    # the particle contacts are those of the contacts dump either way
    assert len(p.contacts) == len(s1.contacts)
    # the stress is symmetric as S1 is (upper triangle mirrored)
    np.testing.assert_array_equal(p.stress, p.stress.T)


def test_the_lever_arm_from_the_normal_force_and_delta(tmp_path, types, state, walls_values):
    """Without the contact point (no pos keyword) the lever arm is r - delta against the
    normal force: the same stress."""
    keywords = ["id", "force", "force_normal", "delta"]
    path = write_walls(tmp_path / "w.dump", walls_values, keywords)
    p = read(types, state, walls=path, keywords=keywords)
    q = read(types, state)
    np.testing.assert_allclose(p.stress, q.stress, rtol=1e-9, atol=1e-9 * np.abs(q.stress).max())


def test_six_digit_wall_dumps_give_the_same_stress(tmp_path, types, state, walls_values):
    """LIGGGHTS' default format (%g, 6 digits): the lever arms from written contact points
    and centres still give S2 to 1e-5."""
    path = write_walls(tmp_path / "w.dump", walls_values, WALL_DECK, fmt=lambda v: f"{v:g}")
    p = read(types, state, walls=path)
    q = read(types, state)
    np.testing.assert_allclose(np.diag(p.stress), np.diag(q.stress), rtol=1e-5)


def test_the_cli_records_the_wall_contacts(tmp_path, types, state):
    out = tmp_path / "p.h5"
    box = [f"{v:.17g}" for v in state["box"].ravel()]
    assert main(["import", "liggghts", str(DUMP), "--types", *types, "--box", *box,
                 "--contacts", str(PAIRS), "--contact-keywords", *DECK,
                 "--wall-contacts", str(WALLS), "--wall-contact-keywords", *WALL_DECK,
                 "-o", str(out)]) == 0
    p = read_packing(out)
    assert p.attrs["wall_contacts"] == 103
    assert p.attrs["wall_contacts_file"] == str(WALLS)
    np.testing.assert_allclose(np.diag(p.stress), np.diag(state["stress"]), rtol=2e-4)


def s1_stress(types, state):
    return read_particle_dump(DUMP, types=types, box=state["box"].ravel().tolist(),
                              contacts=PAIRS, contact_keywords=DECK).stress


def test_frictionless_walls_add_no_shear(types, state, walls_values):
    """The recorded walls have friction 0, but walls.dump reports tangential forces (the
    compute's re-evaluation of the zeroed history takes LIGGGHTS' tangential damping
    branch, ``Frictionless walls`` in docs/packing-format.md): median 0.6 % of the normal
    force, 112 % at most. --frictionless-walls drops them, so the walls add only normal
    stresses and the shear is the particle contacts' (S1's); the diagonal is unchanged."""
    ft = np.column_stack([walls_values[f"ft{a}"] for a in "xyz"])
    fn = np.column_stack([walls_values[f"fn{a}"] for a in "xyz"])
    ratio = np.linalg.norm(ft, axis=1) / np.linalg.norm(fn, axis=1)
    assert 1e-3 < np.median(ratio) < 1e-2 and ratio.max() > 1
    s1 = s1_stress(types, state)
    dumped, normal = read(types, state), read(types, state, frictionless_walls=True)
    off = np.triu_indices(3, 1)
    np.testing.assert_allclose(normal.stress[off], s1[off], rtol=1e-12)
    # the dumped tangential parts move the shear by 2.6-9.7 Pa of 435-524
    assert np.all(np.abs(dumped.stress[off] - s1[off]) > 2.0)
    np.testing.assert_allclose(np.diag(normal.stress), np.diag(dumped.stress), rtol=1e-12)
    assert normal.attrs["frictionless_walls"] and not dumped.attrs["frictionless_walls"]
    assert "frictionless walls" in normal.attrs["stress_source"]


def test_a_walls_run_directory_gives_s2_of_its_walls_dump(tmp_path, types, state):
    """``pyetc import liggghts RUNDIR`` of a walls run: the stress is S2 of its dumps, the
    walls taken frictionless as the deck makes them, and the deck's wall stresses are kept
    as ``wall_stress``; a run directory without walls.dump (a deck before it) keeps them
    as its stress, shear zero, and says so."""
    import shutil

    p = liggghts.read_output(RECORDED)
    assert p.attrs["wall_contacts"] == 103 and p.attrs["frictionless_walls"]
    assert "eq. S2" in p.attrs["stress_source"]
    np.testing.assert_array_equal(p.attrs["wall_stress"], np.diag(state["stress"]))
    # measured within 6.2e-5
    np.testing.assert_allclose(np.diag(p.stress), np.diag(state["stress"]), rtol=1e-4)
    off = np.triu_indices(3, 1)
    s1 = s1_stress(types, state)
    np.testing.assert_allclose(p.stress[off], s1[off], rtol=1e-9)
    assert np.all(np.abs(p.stress[off]) > 0.04 * np.trace(p.stress) / 3)
    # the CLI writes what the reader read
    out = tmp_path / "p.h5"
    assert main(["import", "liggghts", str(RECORDED), "-o", str(out)]) == 0
    q = read_packing(out)
    np.testing.assert_array_equal(q.stress, p.stress)
    assert q.attrs["wall_contacts"] == 103
    # without walls.dump
    old = tmp_path / "old"
    shutil.copytree(RECORDED, old)
    (old / liggghts.WALL_DUMP).unlink()
    o = liggghts.read_output(old)
    np.testing.assert_array_equal(o.stress, state["stress"])
    assert "no walls.dump" in o.attrs["stress_source"] and "wall_contacts" not in o.attrs


def test_a_walls_run_directory_refuses_a_walls_dump_of_another_step(tmp_path, walls_values):
    import shutil

    run = tmp_path / "run"
    shutil.copytree(RECORDED, run)
    write_walls(run / liggghts.WALL_DUMP, walls_values, WALL_DECK, timestep=46000)
    with pytest.raises(DumpFormatError, match="wall contacts are of step 46000") as err:
        liggghts.read_output(run)
    assert str(run / liggghts.WALL_DUMP) in str(err.value)


@pytest.mark.parametrize("argv, needle", [
    (["--wall-contacts", str(WALLS), "--wall-contact-keywords", *WALL_DECK],
     "give the run's --contacts dump too"),
    (["--contacts", str(PAIRS), "--contact-keywords", *DECK, "--frictionless-walls"],
     "--frictionless-walls says how to read a --wall-contacts file"),
    (["--contacts", str(PAIRS), "--contact-keywords", *DECK,
      "--wall-contact-keywords", *WALL_DECK], "none is given"),
    (["--contacts", str(PAIRS), "--contact-keywords", *DECK, "--wall-contacts", str(WALLS)],
     "--wall-contact-keywords"),
    (["--contacts", str(PAIRS), "--contact-keywords", *DECK, "--wall-contacts", str(WALLS),
      "--wall-contact-keywords", "pos", "id", "bogus"], "unknown compute wall/gran/local"),
    (["--contacts", str(PAIRS), "--contact-keywords", *DECK, "--wall-contacts", str(WALLS),
      "--wall-contact-keywords", "pos", "force"], "needs the id keyword"),
])
def test_bad_wall_contact_options_are_refused_without_output(tmp_path, types, capsys, argv,
                                                             needle):
    out = tmp_path / "p.h5"
    assert main(["import", "liggghts", str(DUMP), "--types", *types, *argv,
                 "-o", str(out)]) == 2
    assert needle in capsys.readouterr().err
    assert not out.exists() and not list(tmp_path.iterdir())


def test_bad_wall_contacts_dumps_are_refused(tmp_path, types, state, walls_values):
    # another step than the particles'
    path = write_walls(tmp_path / "a.dump", walls_values, WALL_DECK, timestep=46000)
    with pytest.raises(DumpFormatError, match="wall contacts are of step 46000"):
        read(types, state, walls=path)
    # a particle id the particle dump lacks
    ids = walls_values["id"].copy()
    ids[3] = 9999
    path = write_walls(tmp_path / "b.dump", walls_values, WALL_DECK, ids=ids)
    with pytest.raises(DumpFormatError, match="wall contact 4 names particle id 9999"):
        read(types, state, walls=path)
    # keywords that name other columns than the compute wrote: the tangential force
    # read for the area and the overlap
    written = ["pos", "id", "force", "force_normal", "force_tangential"]
    path = write_walls(tmp_path / "c.dump", walls_values, written)
    with pytest.raises(DumpFormatError, match="the delta column is not r - "):
        read(types, state, walls=path, keywords=["pos", "id", "force", "force_normal",
                                                 "history:1", "contactArea", "delta"])
    # forces that do not add up: normal and tangential parts swapped
    swapped = {**walls_values, **{f"fn{a}": walls_values[f"ft{a}"] for a in "xyz"},
               **{f"ft{a}": walls_values[f"fn{a}"] for a in "xyz"}}
    path = write_walls(tmp_path / "d.dump", swapped, WALL_DECK)
    with pytest.raises(DumpFormatError, match="force_normal column does not lie along"):
        read(types, state, walls=path)
    # a file of the particle contacts passed for the walls
    with pytest.raises(DumpFormatError, match=r"column .c_fc\[9\]. must hold integers"):
        read(types, state, walls=PAIRS)


@pytest.mark.parametrize("keywords, needle", [
    (["pos", "id", "delta"], "forces are needed"),
    (["id", "force", "delta"], "lever arms are needed"),
])
def test_wall_keywords_without_force_or_lever_are_refused(tmp_path, types, state, walls_values,
                                                          keywords, needle):
    path = write_walls(tmp_path / "w.dump", walls_values, keywords)
    with pytest.raises(ConfigError, match=needle):
        read(types, state, walls=path, keywords=keywords)


def test_wall_contacts_need_particle_contacts_with_forces(tmp_path, types, state):
    with pytest.raises(ConfigError, match="give the run's contacts dump too"):
        read_particle_dump(DUMP, types=types, wall_contacts=WALLS,
                           wall_contact_keywords=WALL_DECK)
    # a contacts dump without forces: the stress of its contacts is unknown
    _, _, data = read_snapshot(PAIRS, "local", ())
    vals = dict(zip(liggghts.CONTACT_COLUMNS, data.T))
    names = pair_columns(["id", "delta"])
    lines = ["ITEM: TIMESTEP", "46129", "ITEM: NUMBER OF ENTRIES", str(len(data)),
             "ITEM: BOX BOUNDS ff ff ff", "0 1", "0 1", "0 1",
             "ITEM: ENTRIES " + " ".join(f"c_fc[{k}]" for k in range(1, len(names) + 1))]
    lines += [" ".join(str(int(vals[n][r])) if n != "delta" else repr(float(vals[n][r]))
                       for n in names) for r in range(len(data))]
    pairs = tmp_path / "pairs.dump"
    pairs.write_text("\n".join(lines) + "\n")
    with pytest.raises(ConfigError, match="the contacts dump has none"):
        read_particle_dump(DUMP, types=types, box=state["box"].ravel().tolist(),
                           contacts=pairs, contact_keywords=["id", "delta"],
                           wall_contacts=WALLS, wall_contact_keywords=WALL_DECK)
