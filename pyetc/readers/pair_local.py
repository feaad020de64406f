"""Contacts dumps of LIGGGHTS' ``compute pair/gran/local``: the engine's own contact list.

A deck writes them with ``dump local N FILE c_ID[1] c_ID[2] ...``.  The compute lays
its values out in its own order, whatever the order of its keywords (LIGGGHTS 3.8,
``compute_pair_gran_local.cpp``; probed on the installed engine): ``pos`` (6),
``vel`` (6), ``id`` (3: the two atom ids and a periodic flag), ``force`` (3, on the
first atom), ``force_normal`` (3), ``force_tangential`` (3), ``torque`` (3),
``history`` (as many values as the pair style keeps), ``contactArea`` (1), ``delta``
(1), ``heatFlux`` (1).  Without keywords it writes ``pos vel id force torque history
contactArea`` (name them so, with ``history:N``).  Column ``k`` of a dump is therefore
known only from the keywords of the compute that wrote it, which the caller names
(docs/packing-format.md, "Contacts from a LIGGGHTS contacts dump").

:func:`read_pair_dump` parses such a file into named per-pair columns;
:func:`engine_contacts` turns them into the contacts of a packing, for pyetc's own
run directories and for dumps of any LIGGGHTS run.  A ``compute wall/gran/local``
writes the particles' contacts with mesh walls with the same keywords
(:data:`WALL_LAYOUT`); :func:`wall_contacts` gives their lever arms and forces, the
walls' share of the stress (docs/packing-format.md, eq. S2).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError, DumpFormatError
from ..laws import lens_radius
from ..packing import Contacts
from .dump import read_snapshot

#: The compute's keywords in the order it writes their values, with the names pyetc
#: gives those values (``history`` has the pair style's own count: None here).
LAYOUT = (
    ("pos", ("x1", "y1", "z1", "x2", "y2", "z2")),
    ("vel", ("vx1", "vy1", "vz1", "vx2", "vy2", "vz2")),
    ("id", ("id1", "id2", "periodic")),
    ("force", ("fx", "fy", "fz")),
    ("force_normal", ("fnx", "fny", "fnz")),
    ("force_tangential", ("ftx", "fty", "ftz")),
    ("torque", ("tx", "ty", "tz")),
    ("history", None),
    ("contactArea", ("contact_area",)),
    ("delta", ("delta",)),
    ("heatFlux", ("heat_flux",)),
)

#: What the compute writes when it is given no keywords.
DEFAULT_KEYWORDS = ("pos", "vel", "id", "force", "torque", "history", "contactArea")

#: The same keywords in ``compute wall/gran/local`` (contacts of particles with mesh
#: walls) write other values in their first columns: ``pos`` the contact point on the
#: wall and the particle's centre, ``vel`` the wall's velocity and the particle's, ``id``
#: the mesh's index in its ``fix wall/gran``, the triangle and the particle id; the force
#: is on the particle, and ``delta`` its overlap with the wall, r - |contact point -
#: centre| (LIGGGHTS 3.8, ``add_wall_1`` and ``add_wall_2``; checked on the installed
#: engine).
WALL_LAYOUT = (
    ("pos", ("cpx", "cpy", "cpz", "x", "y", "z")),
    ("vel", ("vwx", "vwy", "vwz", "vx", "vy", "vz")),
    ("id", ("mesh", "triangle", "id")),
) + LAYOUT[3:]

_COLUMN = re.compile(r"^c_([^\[\]\s]+)\[(\d+)\]$")


def _history_width(word, after, field):
    """Width of a ``history`` or ``history:N`` keyword; None when it is unknown and no
    keyword after it is needed (its columns, the last ones, are then never read)."""
    if word == "history":
        if after:
            raise ConfigError("the compute's history values come before "
                              f"{', '.join(after)}, so their count decides which columns "
                              "those are: write history:N, N the values the pair style "
                              "keeps per contact (3 for hertz with tangential history)",
                              field=field, value=word)
        return None
    try:
        width = int(word.split(":", 1)[1])
    except ValueError:
        width = -1
    if width < 0:
        raise ConfigError("history:N needs a count N >= 0", field=field, value=word)
    return width


def pair_columns(keywords, *, wall=False):
    """Names of columns 1, 2, ... of a ``compute pair/gran/local`` with ``keywords``.

    Parameters
    ----------
    keywords : sequence of str
        The compute's keywords, in any order (``history:N`` gives the history width;
        a compute given none writes :data:`DEFAULT_KEYWORDS`).
    wall : bool
        The compute is a ``compute wall/gran/local`` (:data:`WALL_LAYOUT`).

    Returns
    -------
    list of str
        Column names in the compute's order (history columns ``history1`` ...).

    Raises
    ------
    ConfigError
        An unknown or repeated keyword, or ``history`` without its count where
        columns after it are read.
    """
    words = list(keywords)
    layout = WALL_LAYOUT if wall else LAYOUT
    field = "wall_contact_keywords" if wall else "contact_keywords"
    style = "wall/gran/local" if wall else "pair/gran/local"
    known = [k for k, _ in layout]
    base = [w.split(":", 1)[0] for w in words]
    for w, b in zip(words, base):
        if b not in known or (":" in w and b != "history"):
            raise ConfigError(f"unknown compute {style} keyword (known: "
                              f"{' '.join(known)}; a compute given none writes "
                              f"{' '.join(DEFAULT_KEYWORDS)})", field=field, value=w)
    if len(set(base)) != len(base):
        twice = next(b for b in base if base.count(b) > 1)
        raise ConfigError("a keyword is given twice", field=field, value=twice)
    if "id" not in base:
        raise ConfigError("the compute needs the id keyword: without the atom ids a contact "
                          "names no particles", field=field, value=words)
    names = []
    for key, cols in layout:
        if key not in base:
            continue
        if cols is None:
            after = [k for k, _ in layout[known.index("history") + 1:] if k in base]
            width = _history_width(words[base.index(key)], after, field)
            if width is None:
                break
            cols = tuple(f"history{m + 1}" for m in range(width))
        names.extend(cols)
    return names


def read_pair_dump(path, keywords, *, wall=False):
    """Per-pair columns of the last snapshot of a ``compute pair/gran/local`` dump.

    Parameters
    ----------
    path : path
        ``dump local`` text file whose columns are ``c_ID[k]`` of one compute (an
        ``index`` column is skipped).
    keywords : sequence of str
        The keywords of that compute (:func:`pair_columns`).
    wall : bool
        The dump is of a ``compute wall/gran/local`` (:data:`WALL_LAYOUT`).

    Returns
    -------
    timestep : int or None
    values : dict
        {name: (P,) array} for every column of the file (names of :data:`LAYOUT`, or
        of :data:`WALL_LAYOUT`).
    written : dict
        {name: (the file's name of the column, the significant digits it was written
        with)}.

    Raises
    ------
    DumpFormatError
        The file is missing, truncated or malformed, or a column is not one of the
        compute's.
    """
    names = pair_columns(keywords, wall=wall)
    style = "wall/gran/local" if wall else "pair/gran/local"
    # a bare history keyword is the last one read: columns beyond the names are its values
    open_end = "history" in keywords
    header, cols, data = read_snapshot(path, "local", ())
    computes, values, written = set(), {}, {}
    for c, col in enumerate(cols):
        if col == "index":
            continue
        m = _COLUMN.match(col)
        if m is None:
            raise DumpFormatError(f"column {col!r} is not a column c_ID[k] of a compute "
                                  f"{style}", path=path)
        computes.add(m.group(1))
        k = int(m.group(2))
        if open_end and k > len(names):
            continue
        if not 1 <= k <= len(names):
            raise DumpFormatError(f"column {col!r}: a compute {style} with keywords "
                                  f"{' '.join(keywords)} writes {len(names)} columns",
                                  path=path)
        values[names[k - 1]] = data[:, c]
        written[names[k - 1]] = (col, header["column_digits"][col])
    if len(computes) > 1:
        raise DumpFormatError(f"columns of several computes ({', '.join(sorted(computes))}); "
                              f"a contacts dump holds one compute {style}", path=path)
    missing = [n for n in (("id",) if wall else ("id1", "id2")) if n not in values]
    if missing:
        raise DumpFormatError(f"the dump lacks the atom ids ({' '.join(missing)}: columns "
                              f"{', '.join(f'[{names.index(n) + 1}]' for n in missing)} of the "
                              "compute)", path=path)
    return header["timestep"], values, written


def _vector(values, prefix):
    keys = [prefix + ax for ax in "xyz"]
    if all(k in values for k in keys):
        return np.column_stack([values[k] for k in keys])
    return None


def engine_contacts(packing, values, path, *, particle_file, written=None):
    """The contacts of a packing from the per-pair values of a contacts dump.

    Parameters
    ----------
    packing : pyetc.packing.Packing
        Its particles (ids sorted) and box; its own contacts are not read.
    values : dict
        Per-pair columns (:func:`read_pair_dump`): ``id1``, ``id2`` and any of
        ``delta``, ``contact_area``, ``fx`` ..., ``fnx`` ..., ``ftx`` ....
    path : path
        The contacts dump, named in errors.
    particle_file : path
        The particle dump, named when a contact names an id it lacks.
    written : dict, optional
        {name: (column name in the file, digits)} (:func:`read_pair_dump`), for errors.

    Returns
    -------
    contacts : Contacts
        Each pair once, i < j; the overlap is the engine's ``delta`` where dumped and
        r_i + r_j - |branch| otherwise; the normal force the magnitude of
        ``force_normal``, or of ``force`` along the branch, NaN without either.
    force : (P, 3) array or None
        The contact force on particle ``i`` of each contact (``force``, or
        ``force_normal + force_tangential``), None when the dump has neither.
    """
    from ..engines import integer_column

    label = {name: (written or {}).get(name, (name,))[0] for name in ("id1", "id2")}
    ids, positions, radii = packing.ids, packing.positions, packing.radii
    id1 = integer_column(values["id1"], label["id1"], path)
    id2 = integer_column(values["id2"], label["id2"], path)
    if not id1.size:
        return Contacts.empty(), (np.zeros((0, 3)) if _total_force(values) is not None else None)
    i, j = _indices(ids, id1), _indices(ids, id2)
    bad = (i < 0) | (j < 0)
    if np.any(bad):
        k = int(np.flatnonzero(bad)[0])
        raise DumpFormatError(f"contact {int(id1[k])}-{int(id2[k])} names a particle id absent "
                              f"from {particle_file}", path=path)
    same = np.flatnonzero(id1 == id2)
    if same.size:
        raise DumpFormatError(f"a contact joins particle id {int(id1[same[0]])} to itself",
                              path=path)
    force = _total_force(values)
    fn = _vector(values, "fn")
    a, b = np.minimum(i, j), np.maximum(i, j)
    # each pair once (newton off writes a pair once; guard MPI/periodic duplicates)
    key = a * ids.size + b
    _, first, inverse = np.unique(key, return_index=True, return_inverse=True)
    # a duplicate is a copy of the same contact; one with another overlap, force or
    # area is a damaged dump, not a choice to make by keeping the first
    checks = [("overlaps", values.get("delta")), ("contact areas", values.get("contact_area"))]
    if fn is not None:
        checks.append(("normal forces", np.linalg.norm(fn, axis=1)))
    for label, col in checks:
        if col is None:
            continue
        ref = col[first][inverse]
        off = np.abs(col - ref) > 1e-6 * np.abs(ref)
        if np.any(off):
            k = int(np.flatnonzero(off)[0])
            raise DumpFormatError(f"contact {int(id1[k])}-{int(id2[k])} is listed twice with "
                                  f"different {label} ({float(ref[k])!r} and "
                                  f"{float(col[k])!r})", path=path)
    first = np.sort(first)
    a, b = a[first], b[first]
    # the force is on id1; on i = min(id1, id2) it changes sign where id1 is the other
    flip = np.where(i[first] == a, 1.0, -1.0)[:, None]
    branch = packing.minimum_image(positions[b] - positions[a])
    if force is not None:
        force = force[first] * flip
    if "delta" in values:
        overlap = values["delta"][first]
    else:
        overlap = radii[a] + radii[b] - np.linalg.norm(branch, axis=1)
    if fn is not None:
        normal = np.linalg.norm(fn[first], axis=1)
    elif force is not None:
        unit = branch / np.linalg.norm(branch, axis=1)[:, None]
        normal = np.abs(np.einsum("ij,ij->i", force, unit))
    else:
        normal = None
    area = values["contact_area"][first] if "contact_area" in values else None
    contacts = Contacts(a, b, overlap, branch, normal_force=normal, area=area)
    ft = _vector(values, "ft")
    _check_columns(contacts, radii, None if fn is None else fn[first] * flip,
                   None if ft is None else ft[first] * flip, force, path,
                   engine_overlap="delta" in values)
    return contacts, force


def _indices(ids, tags):
    """Positions of ``tags`` in the sorted ``ids``, -1 where a tag is absent."""
    k = np.searchsorted(ids, tags)
    ok = k < ids.size
    ok[ok] = ids[k[ok]] == tags[ok]
    return np.where(ok, k, -1)


@dataclass
class WallContacts:
    """Contacts of particles with walls, from a ``compute wall/gran/local`` dump.

    Attributes
    ----------
    index : (W,) int array
        The particle of each contact (position in the packing).
    lever : (W, 3) array
        From the particle's centre to the contact point, m.
    force : (W, 3) array
        The wall's force on the particle, N.
    overlap : (W,) array
        r - |lever|, m.
    """

    index: np.ndarray
    lever: np.ndarray
    force: np.ndarray
    overlap: np.ndarray

    def __len__(self):
        return len(self.index)


def wall_contacts(packing, values, path, *, particle_file, written=None, frictionless=False):
    """The particle-wall contacts of a packing from the values of a wall contacts dump.

    Parameters
    ----------
    packing : pyetc.packing.Packing
        Its particles (ids sorted).
    values : dict
        Per-contact columns (:func:`read_pair_dump` with ``wall=True``): ``id``, the
        force (``force``, or ``force_normal`` and ``force_tangential``), and the contact
        point (``pos``) or ``force_normal`` with ``delta`` for the lever arm.
    path : path
        The wall contacts dump, named in errors.
    particle_file : path
        The particle dump, named when a contact names an id it lacks.
    written : dict, optional
        {name: (column name in the file, digits)} (:func:`read_pair_dump`), for errors.
    frictionless : bool
        The walls are frictionless: the force is its part along the lever arm. With
        ``tangential history`` and wall friction 0 the dumped tangential part is not
        what the engine applied: the compute re-evaluates the contacts with the
        history LIGGGHTS had just zeroed, which takes the tangential damping branch
        (docs/packing-format.md, "Frictionless walls").

    Returns
    -------
    WallContacts
        The lever arm is contact point - centre as the dump wrote both; without ``pos``
        it is -(r - delta) along the normal force (which pushes the particle off the
        wall), and zero for a contact without normal force.

    Raises
    ------
    ConfigError
        The keywords give no force or no lever arm.
    DumpFormatError
        An id absent from the particle dump, or columns that disagree (the keywords are
        not those of the compute that wrote the file).
    """
    from ..engines import integer_column

    label = (written or {}).get("id", ("id",))[0]
    tags = integer_column(values["id"], label, path)
    index = _indices(packing.ids, tags)
    if np.any(index < 0):
        k = int(np.flatnonzero(index < 0)[0])
        raise DumpFormatError(f"wall contact {k + 1} names particle id {int(tags[k])}, absent "
                              f"from {particle_file}", path=path)
    force = _total_force(values)
    if force is None:
        raise ConfigError("the wall contacts' forces are needed for their share of the stress: "
                          "the compute wall/gran/local needs the force keyword, or "
                          "force_normal and force_tangential", field="wall_contact_keywords")
    r = packing.radii[index]
    fn = _vector(values, "fn")
    point, centre = _vector(values, "cp"), _vector(values, "")
    delta = values.get("delta")
    if point is not None:
        lever = point - centre
    elif fn is not None and delta is not None:
        size = np.linalg.norm(fn, axis=1)
        unit = np.divide(fn, size[:, None], out=np.zeros_like(fn), where=size[:, None] > 0)
        lever = -(r - delta)[:, None] * unit
    else:
        raise ConfigError("the wall contacts' lever arms are needed for their share of the "
                          "stress: the compute wall/gran/local needs the pos keyword (the "
                          "contact point), or force_normal and delta",
                          field="wall_contact_keywords")
    reach = np.linalg.norm(lever, axis=1)
    overlap = r - reach
    problems = []
    if point is not None and delta is not None:
        problems.append(("delta", "is not r - |contact point - centre|",
                         np.abs(overlap - delta) > COLUMN_RTOL * r))
    if "contact_area" in values and delta is not None:
        # (not from written centres: r - |lever| cancels most of their digits)
        want = np.pi * (2.0 * r - delta) * delta
        problems.append(("contactArea", "is not the area of the particle's cut by the wall",
                         np.abs(values["contact_area"] - want) > _area_slack(want, r)))
    unit = np.divide(lever, reach[:, None], out=np.zeros_like(lever), where=reach[:, None] > 0)
    problems += _force_problems(unit, fn, _vector(values, "ft"), force, "lever arms")
    _raise_first(problems, "wall contacts", path)
    if frictionless:
        force = np.einsum("ij,ij->i", force, unit)[:, None] * unit
    return WallContacts(index, lever, force, overlap)


def _raise_first(problems, what, path):
    """DumpFormatError for the first entry that a (label, what is wrong, mask) flags."""
    for label, wrong, off in problems:
        if np.any(off):
            k = int(np.flatnonzero(off)[0])
            raise DumpFormatError(f"the {label} column {wrong} (entry {k + 1} of the {what} "
                                  "read): are the keywords those of the compute that wrote "
                                  "the file?", path=path)


#: Relative disagreement between columns that must agree (written with 6 digits or
#: more) above which the keywords named are not the compute's.
COLUMN_RTOL = 1e-3
#: Round-off of the engine's contact area, in units of pi eps r^2 (r the larger
#: radius). LIGGGHTS 3.8 (``compute_pair_gran_local.cpp``) takes a pair's area from
#: the factor r - r_i - r_j and its delta as r_i + r_j - r, rounded in another order,
#: and a wall contact's area from r^2 - |d|^2: each is off by about eps r^2 by itself,
#: however many digits are written. At an overlap of 1e-18 m (touching to round-off)
#: that is 1 % of the area (measured up to 1.8 pi eps r^2 on an R_D 4 packing).
AREA_ROUNDOFF = 16.0


def _area_slack(want, r):
    """The largest |contactArea - want| of columns that agree: COLUMN_RTOL of the area,
    plus the engine's round-off (:data:`AREA_ROUNDOFF`) for radius ``r``."""
    return COLUMN_RTOL * want + AREA_ROUNDOFF * np.pi * np.finfo(float).eps * r ** 2


def lens_area(r1, r2, overlap):
    """Area of the circle in which two spheres of radii r1, r2 overlapping by ``overlap``
    intersect, m^2 (what ``contactArea`` of compute pair/gran/local reports): pi a_g^2,
    a_g the lens radius of docs/network.md eq. N3."""
    return np.pi * lens_radius(r1, r2, r1 + r2 - overlap) ** 2


def _check_columns(contacts, radii, fn, ft, force, path, *, engine_overlap):
    """DumpFormatError when columns that must agree do not: the keywords named are then
    not those of the compute that wrote the file, and a column was read for another.

    The contact area is the lens area of the engine's overlap (checked when the overlap
    is the engine's ``delta``); the normal force lies along the branch, the tangential
    force across it, and the two add up to the force.  ``fn``, ``ft`` and ``force``
    are on particle i of each contact (None where not dumped).
    """
    c = contacts
    if not len(c):
        return
    problems = []
    if engine_overlap and np.isfinite(c.area).all():
        want = lens_area(radii[c.i], radii[c.j], c.overlap)
        problems.append(("contactArea", "is not the lens area of the delta column",
                         np.abs(c.area - want)
                         > _area_slack(want, np.maximum(radii[c.i], radii[c.j]))))
    unit = c.branch / np.linalg.norm(c.branch, axis=1)[:, None]
    problems += _force_problems(unit, fn, ft, force, "branch vectors")
    _raise_first(problems, "contacts", path)


def _force_problems(unit, fn, ft, force, arms):
    """(label, what is wrong, mask) where the normal force does not lie along the unit
    vectors, the tangential force not across them, or the two do not add up to the
    force (each checked where its columns were dumped, None otherwise)."""
    problems = []
    if fn is not None:
        along = np.einsum("ij,ij->i", fn, unit)
        problems.append(("force_normal", f"does not lie along the {arms}",
                         np.linalg.norm(fn - along[:, None] * unit, axis=1)
                         > COLUMN_RTOL * np.linalg.norm(fn, axis=1)))
    if ft is not None:
        problems.append(("force_tangential", f"is not normal to the {arms}",
                         np.abs(np.einsum("ij,ij->i", ft, unit))
                         > COLUMN_RTOL * np.linalg.norm(ft, axis=1)))
    if force is not None and fn is not None and ft is not None:
        problems.append(("force", "is not force_normal + force_tangential",
                         np.linalg.norm(force - fn - ft, axis=1)
                         > COLUMN_RTOL * np.linalg.norm(force, axis=1)))
    return problems


def _total_force(values):
    """The contact force on id1: ``force``, else ``force_normal + force_tangential``."""
    f = _vector(values, "f")
    if f is not None:
        return f
    fn, ft = _vector(values, "fn"), _vector(values, "ft")
    if fn is not None and ft is not None:
        return fn + ft
    return None
