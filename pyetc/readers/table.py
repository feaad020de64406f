"""Plain particle tables: ``x y z r [material]``, whitespace or CSV, from any source.

Lines starting with ``#`` are comments; a first line none of whose first four
fields is a number is a header (one with some numbers is a bad data row, and
refused), and so is the line ``0 1 2 3 [4]`` pandas writes for unnamed columns.
A header that names every column and among them ``x``, ``y``, ``z`` and the
radius ``r`` (or ``radius``) or the diameter ``d`` (``diameter``), and
optionally ``material`` (``type``, ``mat``), in any order and case, says which
column is which (columns of other names are ignored); any other header is
skipped and the columns are x y z r [material], further ones ignored.  A header
starting with an empty field over one more column marks pandas' index column,
which is dropped.  Quotes around a field are dropped.  Contacts are derived
from the geometry (:func:`pyetc.neighbors.contacts_from_geometry`); the digits the
table was written with are recorded, and reported when their rounding moves the
contacts' overlaps (:mod:`pyetc.readers.precision`).
"""

from __future__ import annotations

import os

import numpy as np

from ..errors import DumpFormatError, PackingError, SceneError
from ..materials import PRESETS, resolve_material
from ..neighbors import contacts_from_geometry
from ..packing import Packing
from ..textfiles import is_number, read_text
from .precision import (PRECISE_DIGITS, SAMPLE_ROWS, last_digit_unit, report_rounding,
                        written_digits)

#: Short names accepted for presets in a material column.
ALIASES = {"glass": "glass-bead", "chrome": "chrome-ball", "steel": "chrome-ball"}


def _material_record(name, materials, path, materials_source=None):
    if materials and name in materials:
        return resolve_material(name, materials[name], source=materials_source or path)
    preset = ALIASES.get(name, name)
    if preset in PRESETS:
        return resolve_material(name, {"preset": preset}, source=path)
    raise SceneError(f"unknown material; use a preset name {sorted(PRESETS)} or give its "
                     "properties with --materials", source=path, field="material", value=name)


#: Header names of each column role (lower case).
HEADER_NAMES = {"x": ("x",), "y": ("y",), "z": ("z",), "r": ("r", "radius"),
                "d": ("d", "diameter"), "material": ("material", "type", "mat")}


def _columns(header, ncol, path):
    """Column index of each role, and whether sizes are radii ("r") or diameters ("d")."""
    named = _named_columns(header, ncol, path) if header is not None else None
    if named is not None:
        return named
    # the plain layout: x y z r [material], further columns ignored
    if ncol < 4:
        raise DumpFormatError(f"{ncol} columns, need x y z r [material]", path=path)
    cols = {"x": 0, "y": 1, "z": 2, "r": 3}
    if ncol >= 5:
        cols["material"] = 4
    return cols, "r"


def _named_columns(header, ncol, path):
    """The columns a header names, when it names one per column and x, y, z and a size.

    A header that names fewer (``x y z rad``, or four names over a fifth, material
    column) is only skipped, as before names were read: the plain layout applies.
    """
    role_of = {n: role for role, ns in HEADER_NAMES.items() for n in ns}
    lineno, names = header
    if len(names) != ncol:
        return None
    cols = {}
    for c, name in enumerate(names):
        role = role_of.get(name.lower())
        if role is None:
            continue             # a named column pyetc has no use for (id, vx, ...)
        if role in cols:
            raise DumpFormatError(f"line {lineno}: the header names the {role} column twice "
                                  f"(got {name!r})", path=path)
        cols[role] = c
    if "r" in cols and "d" in cols:
        raise DumpFormatError(f"line {lineno}: the header names both a radius and a diameter",
                              path=path)
    if not all(r in cols for r in ("x", "y", "z")) or not ("r" in cols or "d" in cols):
        return None
    return cols, "r" if "r" in cols else "d"


def read_table(path, *, material=None, materials=None, box=None, periodic=False,
               materials_source=None):
    """Read a particle table into a :class:`Packing`.

    Parameters
    ----------
    path : path
        Whitespace- or comma-separated file with columns x y z r [material] (m).
    material : str, optional
        Material of every particle, for a table without a material column (refused
        for a table with one).
    materials : dict, optional
        Material records {name: {preset: ...} or explicit fields}.
    box : sequence of 6 floats, optional
        xlo xhi ylo yhi zlo zhi in m; default the particles' bounding box.
    periodic : bool
        Treat the box as periodic (needs ``box``).
    materials_source : path, optional
        File ``materials`` came from, named in errors about them.
    """
    path = os.fspath(path)
    text = read_text(path, what="particle table", error=lambda msg: DumpFormatError(msg, path=path))
    rows = []
    first_line = None
    for lineno, line in enumerate(text.splitlines(), 1):
        s = line.split("#", 1)[0].strip()
        if not s:
            continue
        if first_line is None:
            first_line = s
        parts = [p.strip("\"'") for p in s.replace(",", " ").replace(";", " ").split()]
        rows.append((lineno, parts))
    if not rows:
        raise DumpFormatError("the table has no particle rows", path=path)

    first = rows[0][1]
    header = None
    if first == [str(c) for c in range(len(first))] or not any(is_number(t) for t in first[:4]):
        header = (rows[0][0], first)   # names, or pandas' 0 1 2 3 for unnamed columns
        rows = rows[1:]
    if not rows:
        raise DumpFormatError("the table has a header but no particle rows", path=path)
    ncol = len(rows[0][1])
    for lineno, parts in rows:
        if len(parts) != ncol:
            raise DumpFormatError(f"line {lineno}: {len(parts)} columns, expected {ncol} "
                                  "(truncated or ragged table)", path=path)
    if header is not None and first_line[0] in ",;" and len(header[1]) == ncol - 1:
        # a header that starts with an empty field over one more column: pandas' index
        # column (to_csv without index=False), which is no coordinate
        rows = [(lineno, parts[1:]) for lineno, parts in rows]
        ncol -= 1
    cols, size = _columns(header, ncol, path)
    xyzr = np.empty((len(rows), 4))
    for k, (lineno, parts) in enumerate(rows):
        for c, role in enumerate(("x", "y", "z", size)):
            tok = parts[cols[role]]
            if not is_number(tok):
                raise DumpFormatError(f"line {lineno}: column {cols[role] + 1} ({role}) is not "
                                      f"a number (got {tok!r})", path=path)
            xyzr[k, c] = float(tok)
        if not np.all(np.isfinite(xyzr[k])):
            raise PackingError(f"{path}: line {lineno}: x y z {size} must be finite "
                               f"(got {' '.join(parts[cols[r]] for r in ('x', 'y', 'z', size))})")
        if xyzr[k, 3] <= 0:
            raise PackingError(f"{path}: line {lineno}: {'radius' if size == 'r' else 'diameter'} "
                               f"must be > 0 (got {parts[cols[size]]})")
    if size == "d":
        xyzr[:, 3] *= 0.5
    if "material" in cols:
        if material is not None:
            raise SceneError(f"the table has a material column (column {cols['material'] + 1}); "
                             "--material is for tables without one", source=path,
                             field="material", value=material)
        names = [p[cols["material"]] for _, p in rows]
    else:
        if material is None:
            raise SceneError("the table has no material column; give --material NAME",
                             source=path, field="material")
        names = [material] * len(rows)
    pos, r = xyzr[:, :3], xyzr[:, 3]
    if box is None:
        if periodic:
            raise SceneError("a periodic table needs --box", source=path, field="box")
        lo = (pos - r[:, None]).min(axis=0)
        hi = (pos + r[:, None]).max(axis=0)
    else:
        lo, hi = given_box(box, path)
        outside = np.flatnonzero(np.any((pos < lo) | (pos > hi), axis=1))
        if outside.size:
            k = int(outside[0])
            raise SceneError(f"{outside.size} particle centres lie outside the box, the first on "
                             f"line {rows[k][0]} at {pos[k].tolist()}", source=path, field="box",
                             value=list(map(float, box)))
    # no engine ran and nothing was seeded: no version, template hash or seed to record
    # (a seed of -1 and empty strings read as values)
    p = spheres_packing(pos, r, names, lo, hi, [periodic] * 3, path=path,
                        materials=materials, materials_source=materials_source,
                        attrs={"engine": "table", "source_file": os.path.abspath(path)})
    sample = [parts for _, parts in rows[:SAMPLE_ROWS]]
    # one format writes every column (a single radius 0.000125 shows fewer digits)
    digits = written_digits(parts[cols[role]] for parts in sample for role in ("x", "y", "z", size))
    p.attrs["written_digits"] = digits
    if digits < PRECISE_DIGITS:
        half = 1.0 if size == "r" else 0.5
        report_rounding(p, last_digit_unit(pos, digits), last_digit_unit(r / half, digits) * half,
                        digits, path)
    return p


def given_box(box, path):
    """(lo, hi) of a box given as xlo xhi ylo yhi zlo zhi, refused unless each lo < hi."""
    b = np.asarray(box, float).reshape(3, 2)
    if not np.all(b[:, 1] > b[:, 0]):
        raise SceneError("box needs xlo < xhi, ylo < yhi, zlo < zhi", source=path,
                         field="box", value=list(map(float, box)))
    return b[:, 0], b[:, 1]


def spheres_packing(positions, radii, names, box_lo, box_hi, periodic, *, path, materials=None,
                    materials_source=None, attrs=None, ids=None, contacts=None):
    """A checked packing of spheres whose contacts come from their geometry (or an engine).

    Parameters
    ----------
    positions, radii : ndarray
        Centres (N, 3) and radii (N,) in m.
    names : sequence of str
        Material name of each sphere: a preset, an alias or a key of ``materials``.
    box_lo, box_hi : array_like (3,)
    periodic : array_like of bool (3,)
    path : str
        File the spheres came from, named in errors.
    materials, materials_source
        Material records and the file they came from (see :func:`read_table`).
    attrs : dict, optional
        Provenance attributes of the packing.
    ids : ndarray of int, optional
        Particle ids (default 1..N).
    contacts : callable, optional
        Given the packing without contacts, returns its contacts (an engine's list,
        :func:`pyetc.readers.pair_local.engine_contacts`) instead of the geometry's.
    """
    uniq = list(dict.fromkeys(names))
    mats = [(u, _material_record(u, materials, path, materials_source)) for u in uniq]
    index = {u: k for k, u in enumerate(uniq)}
    mat_idx = np.array([index[n] for n in names])
    p = Packing(positions, radii, mat_idx, mats, box_lo, box_hi, periodic, ids=ids)
    # the volume check waits for the contacts (their lenses)
    p.validate(source=path, volumes=False)
    p.attrs.update(attrs or {})
    if contacts is not None:
        p.contacts = contacts(p)
    else:
        try:
            p.contacts = contacts_from_geometry(p.positions, p.radii, p.box_lo, p.box_hi,
                                                p.periodic)
        except PackingError as exc:
            raise PackingError(f"{path}: {exc}") from None
    p.validate(source=path)      # again, with the contacts (porosity, overlaps)
    return p
