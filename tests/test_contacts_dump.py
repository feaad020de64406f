"""``pyetc import liggghts FILE --contacts PAIRS``: the engine's contacts of any deck.

The files here are the recorded LIGGGHTS run of tests/data/liggghts, its contacts
rewritten as a ``compute pair/gran/local`` with other keywords would write them (the
compute's own column order, probed on the installed engine in tests/test_liggghts.py).
"""

import logging
from pathlib import Path

import numpy as np
import pytest

from pyetc.cli import main
from pyetc.engines import liggghts
from pyetc.errors import ConfigError, DumpFormatError
from pyetc.metrics import contact_stress
from pyetc.packing import read_packing
from pyetc.readers.dump import read_particle_dump, read_snapshot
from pyetc.readers.pair_local import lens_area, pair_columns

RECORDED = Path(__file__).resolve().parent / "data" / "liggghts"
DUMP = RECORDED / "particles.dump"
PAIRS = RECORDED / "contacts.dump"
DECK = list(liggghts.CONTACT_KEYWORDS)
TYPES = ["--types", "glass", "rubber"]


@pytest.fixture(scope="module")
def run_packing():
    return liggghts.read_output(RECORDED)


@pytest.fixture(scope="module")
def recorded_pairs(run_packing):
    """{name: column} of the recorded contacts, with the centres of each pair."""
    _, cols, data = read_snapshot(PAIRS, "local", ())
    vals = dict(zip(liggghts.CONTACT_COLUMNS, data.T))
    q = run_packing
    index = {int(k): n for n, k in enumerate(q.ids)}
    a = np.array([index[int(k)] for k in vals["id1"]])
    b = np.array([index[int(k)] for k in vals["id2"]])
    for k, ax in enumerate("xyz"):
        vals[ax + "1"], vals[ax + "2"] = q.positions[a, k], q.positions[b, k]
    for name in ("vx1", "vy1", "vz1", "vx2", "vy2", "vz2", "tx", "ty", "tz", "heat_flux"):
        vals[name] = np.zeros(len(a))
    return vals


def exact_box(p):
    return np.column_stack([p.box_lo, p.box_hi]).ravel().tolist()


def write_pairs(path, vals, keywords, *, order=None, timestep=67000, fmt=repr, rows=None,
                compute="pp"):
    """A dump local of a compute pair/gran/local with ``keywords`` (its own column order);
    ``order`` lists the compute's column numbers to write, in the dump's order."""
    names = pair_columns(keywords)
    for n in names:
        if n.startswith("history"):
            vals = {**vals, n: np.zeros(len(vals["id1"]))}
    ks = list(range(1, len(names) + 1)) if order is None else order
    n_rows = len(vals["id1"]) if rows is None else len(rows)
    sel = np.arange(len(vals["id1"])) if rows is None else np.asarray(rows)
    lines = ["ITEM: TIMESTEP", str(timestep), "ITEM: NUMBER OF ENTRIES", str(n_rows),
             "ITEM: BOX BOUNDS pp pp pp", "0 1", "0 1", "0 1",
             "ITEM: ENTRIES " + " ".join(f"c_{compute}[{k}]" for k in ks)]
    for r in sel:
        lines.append(" ".join(str(int(vals[names[k - 1]][r])) if names[k - 1] in ("id1", "id2")
                              else fmt(float(vals[names[k - 1]][r])) for k in ks))
    Path(path).write_text("\n".join(lines) + "\n")
    return path


def by_pair(p):
    c = p.contacts
    a, b = p.ids[c.i], p.ids[c.j]
    return {(int(x), int(y)): k for k, (x, y) in enumerate(zip(a, b))}


def assert_same_contacts(p, q, *, rtol=0.0):
    """The contacts of p are q's, pair for pair: overlap, normal force, area."""
    kp, kq = by_pair(p), by_pair(q)
    assert kp.keys() == kq.keys()
    ip = np.array([kp[k] for k in kq])
    iq = np.array(list(kq.values()))
    for field in ("overlap", "normal_force", "area"):
        np.testing.assert_allclose(getattr(p.contacts, field)[ip], getattr(q.contacts, field)[iq],
                                   rtol=rtol, atol=0, err_msg=field)


def test_the_deck_s_own_contacts_dump_gives_the_run_directory_packing(tmp_path, run_packing):
    out = tmp_path / "p.h5"
    assert main(["import", "liggghts", str(DUMP), *TYPES, "--box", *map(str, exact_box(run_packing)),
                 "--contacts", str(PAIRS), "--contact-keywords", *DECK, "-o", str(out)]) == 0
    p, q = read_packing(out), run_packing
    assert_same_contacts(p, q)
    # S1 over the contact forces is the deck's compute pressure (its contact virial)
    np.testing.assert_allclose(p.stress, q.stress, rtol=0, atol=3e-8 * 1e4)
    assert p.attrs["contacts_file"] == str(PAIRS.resolve())
    assert p.attrs["contact_keywords"] == " ".join(DECK)
    assert "eq. S1" in p.attrs["stress_source"] and p.attrs["engine"] == "liggghts-dump"


def test_the_header_box_no_longer_moves_engine_overlaps(run_packing, caplog):
    """With the engine's delta the 6-digit header box costs no contact and no overlap
    (without --contacts it moves those across the boundary by up to 11 %)."""
    with caplog.at_level(logging.WARNING, logger="pyetc.readers"):
        p = read_particle_dump(DUMP, types=TYPES[1:], contacts=PAIRS, contact_keywords=DECK)
    assert not [r for r in caplog.records if "significant digits" in r.getMessage()]
    assert_same_contacts(p, run_packing)
    np.testing.assert_allclose(p.stress, run_packing.stress, rtol=0, atol=2e-6 * 1e4)
    # the box's rounding is in the recorded slack, and the file reads back
    assert 1e-8 < p.attrs["contact_geometry_slack"] < 3e-8


def test_other_keyword_sets_and_column_orders_give_the_same_contacts(tmp_path, run_packing,
                                                                     recorded_pairs):
    q, box = run_packing, exact_box(run_packing)
    # keywords in any order in the deck, the compute's own order in its columns; the
    # dump lists them shuffled; no force_normal: the normal force is force's component
    # along the branch, which is the deck's force_normal
    kw = ["delta", "force", "id", "pos"]
    path = write_pairs(tmp_path / "a.dump", recorded_pairs, kw, order=[10, 13, 7, 8, 1, 11, 12, 2])
    p = read_particle_dump(DUMP, types=TYPES[1:], box=box, contacts=path, contact_keywords=kw)
    kp, kq = by_pair(p), by_pair(q)
    assert kp.keys() == kq.keys()
    ip, iq = np.array([kp[k] for k in kq]), np.array(list(kq.values()))
    np.testing.assert_array_equal(p.contacts.overlap[ip], q.contacts.overlap[iq])
    np.testing.assert_allclose(p.contacts.normal_force[ip], q.contacts.normal_force[iq], rtol=1e-9)
    assert np.isnan(p.contacts.area).all()
    np.testing.assert_allclose(p.stress, q.stress, rtol=0, atol=3e-8 * 1e4)
    # what a compute without keywords writes: history before contactArea needs its count
    kw = ["pos", "vel", "id", "force", "torque", "history:3", "contactArea"]
    path = write_pairs(tmp_path / "b.dump", recorded_pairs, kw)
    p = read_particle_dump(DUMP, types=TYPES[1:], box=box, contacts=path, contact_keywords=kw)
    np.testing.assert_allclose(p.contacts.area[ip], q.contacts.area[iq], rtol=1e-15)
    # no delta: the overlaps are the (exact) centres'
    np.testing.assert_allclose(p.contacts.overlap[ip], q.contacts.overlap[iq], rtol=1e-8)
    # history last, its count unknown: its columns are skipped
    kw = ["id", "force", "history"]
    path = write_pairs(tmp_path / "h.dump", recorded_pairs, ["id", "force", "history:3"])
    p = read_particle_dump(DUMP, types=TYPES[1:], box=box, contacts=path, contact_keywords=kw)
    np.testing.assert_allclose(p.stress, q.stress, rtol=0, atol=3e-8 * 1e4)
    # normal and tangential parts without the total give the total
    kw = ["id", "force_normal", "force_tangential"]
    path = write_pairs(tmp_path / "c.dump", recorded_pairs, kw)
    p = read_particle_dump(DUMP, types=TYPES[1:], box=box, contacts=path, contact_keywords=kw)
    np.testing.assert_allclose(p.stress, q.stress, rtol=0, atol=3e-8 * 1e4)
    # ids only: the engine's contact set, no forces, no stress
    path = write_pairs(tmp_path / "d.dump", recorded_pairs, ["id"])
    p = read_particle_dump(DUMP, types=TYPES[1:], box=box, contacts=path, contact_keywords=["id"])
    assert by_pair(p).keys() == kq.keys() and np.isnan(p.stress).all()
    assert np.isnan(p.contacts.normal_force).all()


def test_six_digit_dumps_keep_the_engine_s_contact_list(tmp_path, run_packing, recorded_pairs):
    """LIGGGHTS' default %g: from the geometry the written centres lose and move contacts;
    with the engine's delta every contact stays, at its own overlap to 6 digits."""
    from test_dump_import import write_dump

    q = run_packing
    g = lambda v: "%g" % v
    parts = write_dump(tmp_path / "p6.dump", q, fmt=g)
    pairs6 = write_pairs(tmp_path / "c6.dump", recorded_pairs, DECK, fmt=g)
    out = tmp_path / "p6.h5"
    assert main(["import", "liggghts", str(parts), *TYPES, "--contacts", str(pairs6),
                 "--contact-keywords", *DECK, "-o", str(out)]) == 0
    p = read_packing(out)          # validated again with the recorded slack
    assert_same_contacts(p, q, rtol=1e-5)
    assert p.attrs["written_digits"] == 6
    np.testing.assert_allclose(p.stress, q.stress, rtol=0, atol=1e-5 * 1e4)
    # the geometry alone, from the same centres, loses a contact and moves the others
    geo = read_particle_dump(parts, types=TYPES[1:], box=exact_box(q))
    a, b = by_pair(geo), by_pair(q)
    moved = [abs(geo.contacts.overlap[a[k]] - q.contacts.overlap[b[k]]) / q.contacts.overlap[b[k]]
             for k in a.keys() & b.keys()]
    assert len(a) == 340 and len(b) == 341 and max(moved) > 0.05
    # the network takes the listed contacts: k_eff as from the run directory (measured
    # 2e-8 apart), where the geometry's rounding costs 0.3 %
    from pyetc.etc import measure
    from pyetc.network import build_network

    k = {}
    for name, packing in (("run", q), ("listed", p), ("geometry", geo)):
        net = build_network(packing, "bob")
        k[name] = measure(packing, net, boundary="periodic").k_eff
        assert net.params["n_contacts"] == len(packing.contacts)
    k = {name: np.trace(np.atleast_2d(v)) for name, v in k.items()}
    assert abs(k["listed"] / k["run"] - 1) < 1e-6
    assert abs(k["geometry"] / k["run"] - 1) > 1e-3


def test_contact_stress_is_s1_with_the_engine_s_off_diagonal_convention():
    """sigma_ab = -(1/V) sum l_a f_b for a <= b: one repulsive pair along x gives
    compression sigma_xx = F d / V, and a shear force only the upper component's value."""
    branch = np.array([[2e-4, 0.0, 0.0]])
    force = np.array([[-1e-3, 3e-4, 0.0]])       # on particle i, pushed away from j
    s = contact_stress(branch, force, 1e-9)
    assert s[0, 0] == pytest.approx(2e-4 * 1e-3 / 1e-9)
    assert s[0, 1] == s[1, 0] == pytest.approx(-2e-4 * 3e-4 / 1e-9)
    assert s[1, 1] == s[2, 2] == s[1, 2] == 0.0
    # the circle in which two spheres of radius R overlapping by delta intersect:
    # a^2 = R delta - delta^2 / 4, twice Hertz's R* delta
    assert lens_area(1e-4, 1e-4, 1e-8) == pytest.approx(np.pi * (1e-4 * 1e-8 - 1e-16 / 4),
                                                        rel=1e-9)


@pytest.mark.parametrize("keywords, needle", [
    (["id", "force", "banana"], "unknown compute pair/gran/local keyword"),
    (["force", "delta"], "needs the id keyword"),
    (["id", "id"], "given twice"),
    (["id", "history", "delta"], "write history:N"),
    (["id", "history:x"], "history:N needs a count"),
])
def test_keyword_lists_that_name_no_layout_are_refused(keywords, needle):
    with pytest.raises(ConfigError, match=needle):
        pair_columns(keywords)


def test_bad_contacts_dumps_and_options_are_refused_without_output(tmp_path, run_packing,
                                                                   recorded_pairs, capsys):
    from test_dump_import import _error

    out = tmp_path / "x.h5"

    def run(pairs, *kw, source=DUMP):
        opts = ["--contacts", str(pairs)] if pairs is not None else []
        if kw:
            opts += ["--contact-keywords", *kw]
        return main(["import", "liggghts", str(source), *TYPES, *opts, "-o", str(out)])

    # wrong keywords: a column beyond the layout, or columns that disagree
    assert run(PAIRS, "id", "force", "force_normal", "contactArea", "delta") == 3
    _error(capsys, "contacts.dump", "c_fc[12]", "writes 11 columns")
    assert run(PAIRS, "id", "force", "force_tangential", "torque", "contactArea", "delta") == 3
    _error(capsys, "force_tangential column is not normal to the branch")
    swapped = write_pairs(tmp_path / "sw.dump", {**recorded_pairs,
                                                  "contact_area": recorded_pairs["delta"],
                                                  "delta": recorded_pairs["contact_area"]}, DECK)
    assert run(swapped, *DECK) == 3
    _error(capsys, "sw.dump", "contactArea column is not the lens area of the delta column")
    # overlaps of another state of the run (its columns consistent among themselves)
    q = run_packing
    r = {int(k): n for n, k in enumerate(q.ids)}
    ri = q.radii[[r[int(k)] for k in recorded_pairs["id1"]]]
    rj = q.radii[[r[int(k)] for k in recorded_pairs["id2"]]]
    deeper = 1.5 * recorded_pairs["delta"]
    other = write_pairs(tmp_path / "other.dump", {**recorded_pairs, "delta": deeper,
                                                   "contact_area": lens_area(ri, rj, deeper)},
                        DECK)
    assert run(other, *DECK) == 3
    _error(capsys, "other.dump", "engine overlaps (delta) do not match the centres",
           "same run and step")
    assert run(PAIRS) == 2
    _error(capsys, "--contact-keywords")
    assert run(None, "id") == 2
    _error(capsys, "--contact-keywords describes a --contacts file")
    assert main(["import", "liggghts", str(RECORDED), "--contacts", str(PAIRS),
                 "--contact-keywords", "id", "-o", str(out)]) == 2
    _error(capsys, "go with a LIGGGHTS particle dump file")
    # another step, a pair of an absent particle, two computes, a foreign column
    assert run(write_pairs(tmp_path / "s.dump", recorded_pairs, DECK, timestep=66000), *DECK) == 3
    _error(capsys, "the contacts are of step 66000", "of step 67000")
    absent = {**recorded_pairs, "id2": recorded_pairs["id2"].copy()}
    absent["id2"][4] = 9999
    assert run(write_pairs(tmp_path / "ab.dump", absent, ["id"]), "id") == 3
    _error(capsys, "ab.dump", "names a particle id absent")
    two = tmp_path / "two.dump"
    two.write_text(PAIRS.read_text().replace("c_fc[14]", "c_other[14]"))
    assert run(two, *DECK) == 3
    _error(capsys, "several computes")
    alien = tmp_path / "alien.dump"
    alien.write_text(PAIRS.read_text().replace("c_fc[14]", "v_delta"))
    assert run(alien, *DECK) == 3
    _error(capsys, "'v_delta' is not a column c_ID[k]")
    # the output may not replace the contacts dump it is made from
    copy = tmp_path / "pairs.dump"
    copy.write_text(PAIRS.read_text())
    assert main(["import", "liggghts", str(DUMP), *TYPES, "--contacts", str(copy),
                 "--contact-keywords", *DECK, "-o", str(copy)]) == 2
    _error(capsys, "--contacts file")
    assert copy.read_text() == PAIRS.read_text()
    assert not out.exists()


def test_without_delta_a_contact_the_written_centres_do_not_overlap_is_refused(
        tmp_path, run_packing, recorded_pairs):
    from test_dump_import import write_dump

    q = run_packing
    parts = write_dump(tmp_path / "p6.dump", q, fmt=lambda v: "%.4g" % v)
    path = write_pairs(tmp_path / "c.dump", recorded_pairs, ["id", "force"])
    with pytest.raises(DumpFormatError, match="do not overlap at the centres.*delta keyword"):
        read_particle_dump(parts, types=TYPES[1:], box=exact_box(q), contacts=path,
                           contact_keywords=["id", "force"])


def test_the_network_of_listed_contacts_follows_the_list(run_packing):
    """A pair the geometry overlaps but the engine does not list touches at most: no
    contact edge (bob), a near contact of gap 0 (yun-evans); without the reader's
    contact_geometry_slack the network keeps the geometry's contacts."""
    from pyetc.network import build_network
    from pyetc.packing import replace

    q = run_packing
    dropped = replace(q, contacts=q.contacts.subset(np.arange(1, len(q.contacts))))
    assert build_network(dropped, "bob").params["n_contacts"] == len(q.contacts)
    listed = replace(dropped, attrs={**dropped.attrs, "contact_geometry_slack": 1e-12})
    bob = build_network(listed, "bob")
    assert bob.params["n_contacts"] == len(q.contacts) - 1
    pair = (int(q.contacts.i[0]), int(q.contacts.j[0]))
    assert pair not in set(zip(bob.i.tolist(), bob.j.tolist()))
    ye = build_network(listed, "yun-evans")
    k = [n for n, e in enumerate(zip(ye.i.tolist(), ye.j.tolist())) if e == tuple(sorted(pair))]
    assert len(k) == 1 and ye.overlap[k[0]] == 0.0


@pytest.mark.parametrize("value", ["1e-8", -1e-9, float("inf"), float("nan")])
def test_a_damaged_slack_attribute_is_refused_on_reading(tmp_path, run_packing, value):
    """The slack widens the check that the contacts belong to the centres: a file whose
    slack is no length would pass any contact list."""
    import h5py

    from pyetc.errors import PackingError

    p = read_particle_dump(DUMP, types=TYPES[1:], contacts=PAIRS, contact_keywords=DECK)
    out = tmp_path / "p.h5"
    p.write(out)
    with h5py.File(out, "r+") as f:
        f.attrs["contact_geometry_slack"] = value
    with pytest.raises(PackingError, match="contact_geometry_slack"):
        read_packing(out)


def test_contact_areas_at_round_off_overlaps_are_the_engine_s_round_off():
    """LIGGGHTS' contactArea of a pair touching to round-off (overlap 1e-18 m: an R_D 4
    packing held still, docs/benchmarks.md "Which degree of freedom") is pi eps r^2
    off the lens area by its own round-off, 1 % of such an area: accepted; an area
    1e-3 off at a real overlap, or 96 pi eps r^2 off at a round-off one, is refused."""
    from pyetc.packing import Contacts
    from pyetc.readers.pair_local import AREA_ROUNDOFF, _check_columns, lens_area

    r = np.array([1.2e-4, 5.0e-4])
    unit = np.pi * np.finfo(float).eps * r.max() ** 2

    def check(delta, area):
        c = Contacts(np.array([0]), np.array([1]), np.array([delta]),
                     np.array([[r.sum() - delta, 0.0, 0.0]]), np.array([1e-3]),
                     np.array([area]))
        _check_columns(c, r, None, None, None, "pairs.dump", engine_overlap=True)

    tiny = 1.03e-18
    check(tiny, float(lens_area(r[0], r[1], tiny)) + 1.8 * unit)     # as measured
    assert 1.8 * unit > 1e-2 * float(lens_area(r[0], r[1], tiny))
    with pytest.raises(DumpFormatError, match="contactArea column is not the lens area"):
        check(tiny, float(lens_area(r[0], r[1], tiny)) + 6 * AREA_ROUNDOFF * unit)
    real = 1.4e-8
    check(real, float(lens_area(r[0], r[1], real)) * (1 + 5e-4))
    with pytest.raises(DumpFormatError, match="contactArea column is not the lens area"):
        check(real, float(lens_area(r[0], r[1], real)) * (1 + 2e-3))
