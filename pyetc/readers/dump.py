"""LAMMPS-style text dumps: LIGGGHTS ``dump custom`` (atoms) and ``dump local`` (contacts).

:func:`read_snapshot` parses the last snapshot of a dump file, for pyetc's own
run directories (:func:`pyetc.engines.liggghts.read_output`) and for dumps of any
LIGGGHTS run; :func:`read_particle_dump` turns a particle dump of any LIGGGHTS run
(``pyetc import liggghts FILE``) into a packing, with the contacts derived from
the geometry as for a particle table, or read from the run's contacts dump
(:mod:`pyetc.readers.pair_local`; docs/packing-format.md, "The dumps of any LIGGGHTS
run" and "Contacts from a LIGGGHTS contacts dump").
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

import numpy as np

from ..errors import ConfigError, DumpFormatError, SceneError
from ..textfiles import is_number, read_text
from .precision import (PRECISE_DIGITS, SAMPLE_ROWS, last_digit_unit, report_rounding,
                        significant_digits, written_digits)

log = logging.getLogger("pyetc.readers")

#: Position columns a particle dump may hold, in the order they are preferred:
#: wrapped, unwrapped, scaled (fractions of the box), scaled unwrapped.
POSITION_COLUMNS = (("x", "y", "z"), ("xu", "yu", "zu"), ("xs", "ys", "zs"),
                    ("xsu", "ysu", "zsu"))


def read_snapshot(path, kind, required):
    """Parse the last snapshot of a LAMMPS-style dump file.

    Parameters
    ----------
    path : path
    kind : {"atoms", "local"}
        A per-atom dump (``ITEM: ATOMS``) or a local one (``ITEM: ENTRIES``).
    required : sequence of str
        Column names the data must have.

    Returns
    -------
    header : dict
        ``bounds`` (3, 2) in the file's units; ``boundary``, the three boundary
        tokens of the ``BOX BOUNDS`` line (``pp``, ``ff``, ...; None when the line
        has none); ``tilt`` (3,) for a triclinic box, else None; ``timestep`` (int or
        None); ``digits``, the fewest significant digits of the bounds as written;
        ``column_digits``, the digits each column was written with
        (:func:`pyetc.readers.precision.written_digits` over the first rows).
    columns : list of str
    data : ndarray (n, len(columns))

    Raises
    ------
    DumpFormatError
        The file is missing, truncated, lacks a required column or holds a
        non-number; the message names the file.
    """
    path = Path(path)
    if not path.exists():
        raise DumpFormatError("dump file is missing", path=path)
    lines = read_text(path, what=f"{kind} dump",
                      error=lambda msg: DumpFormatError(msg, path=path)).splitlines()
    # a dump that LIGGGHTS appended to every N steps holds one snapshot per dump step;
    # the packing is the last one
    starts = [i for i, ln in enumerate(lines) if ln.strip() == "ITEM: TIMESTEP"]
    start = starts[-1] if starts else 0
    lines = lines[start:]
    count_item = "ITEM: NUMBER OF ATOMS" if kind == "atoms" else "ITEM: NUMBER OF ENTRIES"
    data_item = "ITEM: ATOMS" if kind == "atoms" else "ITEM: ENTRIES"
    try:
        timestep = int(lines[1]) if starts else None
        k = [ln.strip() for ln in lines].index(count_item)
        nrows = int(lines[k + 1])
        kb = next(i for i, ln in enumerate(lines) if ln.startswith("ITEM: BOX BOUNDS"))
        flags = lines[kb].split()[3:]
        triclinic = flags[:3] == ["xy", "xz", "yz"]
        if triclinic:
            flags = flags[3:]
        tokens = [lines[kb + 1 + a].split()[:3 if triclinic else 2] for a in range(3)]
        bounds = np.array([[float(t) for t in row[:2]] for row in tokens])
        tilt = np.array([float(row[2]) for row in tokens]) if triclinic else None
        kd = next(i for i, ln in enumerate(lines) if ln.startswith(data_item))
    except (ValueError, IndexError, StopIteration):
        where = f" (the snapshot of step {lines[1].strip()})" if len(starts) > 1 else ""
        raise DumpFormatError(f"truncated or not a {kind} dump (header incomplete){where}",
                              path=path) from None
    header = {"bounds": bounds, "boundary": tuple(flags) if len(flags) == 3 else None,
              "tilt": tilt, "timestep": timestep,
              "digits": min(significant_digits(t) for row in tokens for t in row[:2])}
    cols = lines[kd][len(data_item):].split()
    missing = [c for c in required if c not in cols]
    if missing:
        raise DumpFormatError(f"dump lacks column(s) {', '.join(missing)} (has {' '.join(cols)})",
                              path=path)
    body = [ln for ln in lines[kd + 1:] if ln.strip()]
    if len(body) != nrows:
        raise DumpFormatError(f"truncated: header announces {nrows} rows, found {len(body)}", path=path)
    if nrows == 0:
        header["column_digits"] = {c: 17 for c in cols}
        return header, cols, np.zeros((0, len(cols)))
    rows = [ln.split() for ln in body]
    header["column_digits"] = {c: written_digits(r[k] for r in rows[:SAMPLE_ROWS] if len(r) > k)
                               for k, c in enumerate(cols)}
    bad = next((i for i, r in enumerate(rows) if len(r) != len(cols)), None)
    if bad is not None:
        what = "truncated" if len(rows[bad]) < len(cols) else "malformed"
        raise DumpFormatError(f"{what}: row {bad + 1} has {len(rows[bad])} of {len(cols)} "
                              f"columns", path=path)
    try:
        data = np.array(rows, dtype=float)
    except ValueError:
        bad = next(i for i, r in enumerate(rows) if not all(map(is_number, r)))
        raise DumpFormatError(f"row {bad + 1} holds a non-number ({' '.join(rows[bad])[:80]})",
                              path=path) from None
    return header, cols, data


def atoms_by_id(data, col, path):
    """The rows of a particle dump sorted by id, with their ids and atom types.

    Ids and types must be integers, and no id may appear twice (checked here, not in
    :meth:`pyetc.packing.Packing.validate`, which does not know the file).
    """
    from ..engines import integer_column

    ids = integer_column(data[:, col["id"]], "id", path)
    types = integer_column(data[:, col["type"]], "type", path)
    order = np.argsort(ids, kind="stable")
    data, ids, types = data[order], ids[order], types[order]
    dup = ids[1:][np.diff(ids) == 0]
    if dup.size:
        raise DumpFormatError(f"duplicate particle id {int(dup[0])}", path=path)
    return data, ids, types


def _positions(header, cols, data, path):
    """Centres from the first position columns the dump has, and those columns' names."""
    col = {c: i for i, c in enumerate(cols)}
    for names in POSITION_COLUMNS:
        if all(n in col for n in names):
            return data[:, [col[n] for n in names]], names
    raise DumpFormatError("dump has no position columns (x y z, xu yu zu, xs ys zs or "
                          f"xsu ysu zsu; has {' '.join(cols)})", path=path)


def read_particle_dump(path, *, types=None, material=None, materials=None, box=None,
                       materials_source=None, contacts=None, contact_keywords=None,
                       wall_contacts=None, wall_contact_keywords=None,
                       frictionless_walls=False):
    """A packing from the particle dump of any LIGGGHTS (or LAMMPS granular) run.

    Parameters
    ----------
    path : path
        ``dump custom`` text file with columns ``id``, ``type``, positions (``x y z``,
        ``xu yu zu`` or the scaled ``xs ys zs``) and ``radius`` or ``diameter``, in SI
        units (``units si``); of several snapshots the last is read.
    types : sequence of str, optional
        Material name of atom type 1, 2, ...: a preset, an alias (``glass``) or a
        key of ``materials``.
    material : str, optional
        Material of every particle, for a one-material dump (instead of ``types``).
    materials : dict, optional
        Material records {name: {preset: ...} or explicit fields}.
    box : sequence of 6 floats, optional
        xlo xhi ylo yhi zlo zhi in m, instead of the header's (periodic axes) and the
        spheres' extent (the others).
    materials_source : path, optional
        File ``materials`` came from, named in errors about them.
    contacts : path, optional
        A ``dump local`` of ``compute pair/gran/local`` at the same step: the engine's
        contacts (overlaps, forces, areas) instead of the geometry's, and the stress of
        their forces (:mod:`pyetc.readers.pair_local`).
    contact_keywords : sequence of str, optional
        The keywords of that compute (needed with ``contacts``).
    wall_contacts : path, optional
        With ``contacts``: a ``dump local`` of ``compute wall/gran/local`` at the same
        step, the particles' contacts with mesh walls, whose forces add the walls' share
        to the stress (docs/packing-format.md, eq. S2).
    wall_contact_keywords : sequence of str, optional
        The keywords of that compute (needed with ``wall_contacts``).
    frictionless_walls : bool
        The walls have friction 0: their forces are taken along the lever arms, without
        the tangential damping the compute reports but the engine did not apply
        (:func:`pyetc.readers.pair_local.wall_contacts`).

    Returns
    -------
    pyetc.packing.Packing
        Contacts derived from the geometry and no stress (a particle dump has no
        forces), or the contacts dump's contacts and their stress.
    """
    from .table import given_box, spheres_packing

    path = os.fspath(path)
    if wall_contacts is not None and contacts is None:
        raise ConfigError("wall contacts add the walls' share to the stress of the particle "
                          "contacts: give the run's contacts dump too (--contacts)",
                          field="wall_contacts", value=os.fspath(wall_contacts))
    if wall_contacts is not None and wall_contact_keywords is None:
        raise ConfigError("name the keywords of the compute wall/gran/local that wrote the "
                          "wall contacts dump (--wall-contact-keywords, e.g. pos id force)",
                          field="wall_contact_keywords")
    if frictionless_walls and wall_contacts is None:
        raise ConfigError("frictionless walls name how to read the wall contacts dump, and "
                          "none was given (--wall-contacts)", field="frictionless_walls",
                          value=True)
    header, cols, data = read_snapshot(path, "atoms", ("id", "type"))
    if header["tilt"] is not None and np.any(header["tilt"] != 0):
        raise DumpFormatError(f"triclinic box (tilt xy xz yz = {header['tilt'].tolist()}); "
                              "pyetc packings are orthogonal boxes", path=path)
    if header["boundary"] is None:
        raise DumpFormatError("the BOX BOUNDS line does not say which axes are periodic "
                              "(no pp/ff flags)", path=path)
    periodic = np.array([flag == "pp" for flag in header["boundary"]])
    if not len(data):
        raise DumpFormatError("the dump holds no particles", path=path)
    col = {c: i for i, c in enumerate(cols)}
    data, ids, typ = atoms_by_id(data, col, path)
    if "radius" in col or "diameter" in col:
        size = "radius" if "radius" in col else "diameter"
        half = 1.0 if size == "radius" else 0.5
        radii = half * data[:, col[size]]
    else:
        raise DumpFormatError(f"dump has no radius or diameter column (has {' '.join(cols)})",
                              path=path)
    written, pos_cols = _positions(header, cols, data, path)
    # one format writes every float column (%g by default): a column of round values,
    # a single radius 0.000125, shows fewer digits than the format has
    digits = max(header["column_digits"][c] for c in (*pos_cols, size))
    position_unit = last_digit_unit(written, digits)
    radius_unit = half * last_digit_unit(radii / half, digits)
    pos = written
    if pos_cols[0].startswith("xs"):
        lo, hi = header["bounds"][:, 0], header["bounds"][:, 1]
        pos = lo + written * (hi - lo)
        position_unit = position_unit * (hi - lo)

    if (types is None) == (material is None):
        raise SceneError(f"name the material of each atom type (types {sorted(set(typ.tolist()))} "
                         "in the dump): --types NAME [NAME ...] for types 1, 2, ..., or "
                         "--material NAME for all", source=path, field="types")
    if material is not None:
        names = [material] * len(typ)
    else:
        types = list(types)
        beyond = typ[(typ < 1) | (typ > len(types))]
        if beyond.size:
            raise SceneError(f"the dump has atom type {int(beyond[0])}, but --types names "
                             f"{len(types)} type(s)", source=path, field="types", value=types)
        names = [types[t - 1] for t in typ]

    if box is None:
        lo, hi = header["bounds"][:, 0].copy(), header["bounds"][:, 1].copy()
        # a wall-bounded run's box holds a margin around its walls: the spheres' extent
        # is the packing's, as for a table
        free = ~periodic
        lo[free] = (pos[:, free] - radii[:, None]).min(axis=0)
        hi[free] = (pos[:, free] + radii[:, None]).max(axis=0)
    else:
        lo, hi = given_box(box, path)
        _check_periodic_lengths(hi - lo, header, periodic, path)
    # LIGGGHTS writes positions as of the last re-neighbouring: a centre may sit a
    # little outside a periodic box, and an unwrapped one anywhere
    span = hi - lo
    pos = np.where(periodic, lo + np.mod(pos - lo, span), pos)
    outside = np.flatnonzero(np.any((pos < lo) | (pos > hi), axis=1))
    if outside.size:
        k = int(outside[0])
        raise SceneError(f"{outside.size} particle centres lie outside the box, the first "
                         f"(id {int(ids[k])}) at {pos[k].tolist()}", source=path, field="box",
                         value=np.concatenate([lo[:, None], hi[:, None]], axis=1).ravel().tolist())
    attrs = {"engine": "liggghts-dump", "source_file": os.path.abspath(path)}
    if header["timestep"] is not None:
        attrs["dump_timestep"] = header["timestep"]
    attrs["box_source"] = "--box" if box is not None else (
        f"dump header ({header['digits']} significant digits), non-periodic axes from "
        "the spheres' extent")
    engine = None
    if contacts is not None:
        box_unit = (_last_digit(header, periodic) if box is None and periodic.any() else 0.0)
        engine = _EngineContacts(path, contacts, contact_keywords, header["timestep"],
                                 position_unit, radius_unit, box_unit)
        attrs.update(engine.attrs)
    p = spheres_packing(pos, radii, names, lo, hi, periodic, path=path, materials=materials,
                        materials_source=materials_source, attrs=attrs, ids=ids,
                        contacts=engine)
    p.attrs["written_digits"] = digits
    if engine is not None and engine.force is not None:
        from ..metrics import contact_stress

        branch, force = p.contacts.branch, engine.force
        source, eq = f"contact forces of {os.path.basename(os.fspath(contacts))}", "S1"
        if wall_contacts is not None:
            w = read_wall_contacts(p, path, header["timestep"], wall_contacts,
                                   wall_contact_keywords, frictionless_walls)
            branch, force = np.vstack([branch, w.lever]), np.vstack([force, w.force])
            source += (f" and wall contact forces of {os.path.basename(os.fspath(wall_contacts))}"
                       + (" (normal parts: frictionless walls)" if frictionless_walls else ""))
            eq = "S2"
            p.attrs.update({"wall_contacts_file": os.path.abspath(wall_contacts),
                            "wall_contact_keywords": " ".join(wall_contact_keywords),
                            "wall_contacts": len(w),
                            "frictionless_walls": bool(frictionless_walls)})
        p.stress = contact_stress(branch, force, p.volume)
        p.attrs["stress_source"] = f"{source} over the box (docs/packing-format.md, eq. {eq})"
    elif wall_contacts is not None:
        raise ConfigError("the wall contacts' share of the stress adds to the particle "
                          "contacts' forces, and the contacts dump has none: its compute "
                          "needs the force keyword, or force_normal and force_tangential",
                          field="contact_keywords", value=" ".join(engine.keywords))
    # the engine's overlaps are its own: the rounding of the centres leaves them be
    geometric = engine is None or not engine.has_delta
    if digits < PRECISE_DIGITS and geometric:
        report_rounding(p, position_unit, radius_unit, digits, path)
    if box is None and periodic.any() and header["digits"] < PRECISE_DIGITS and geometric:
        _report_box_precision(p, header, path)
    return p


def _check_step(step, timestep, particle_path, path, what):
    """DumpFormatError unless a dump of ``what`` is of the particle dump's step."""
    if step is not None and timestep is not None and step != timestep:
        raise DumpFormatError(f"the {what} are of step {step}, the particles of "
                              f"{particle_path} of step {timestep}", path=path)


def read_wall_contacts(p, particle_path, timestep, path, keywords, frictionless=False):
    """The wall contacts dump at ``path`` (:func:`pyetc.readers.pair_local.wall_contacts`),
    checked to be of the particle dump's step ``timestep`` (DumpFormatError otherwise);
    also the LIGGGHTS run-directory reader's."""
    from .pair_local import read_pair_dump, wall_contacts

    path = os.fspath(path)
    step, values, written = read_pair_dump(path, list(keywords), wall=True)
    _check_step(step, timestep, particle_path, path, "wall contacts")
    return wall_contacts(p, values, path, particle_file=particle_path, written=written,
                         frictionless=frictionless)


class _EngineContacts:
    """The contacts of a packing from a contacts dump (the ``contacts`` callable of
    :func:`pyetc.readers.table.spheres_packing`), keeping the forces for the stress.

    The dump's overlaps are the engine's, computed from centres it held to 16 digits;
    beside centres written with fewer, r_i + r_j - |branch| differs from them by up to
    sqrt(3) (position unit + periodic box unit) + radius unit + half the overlap's own
    last digit, which the packing records as ``contact_geometry_slack`` for
    :meth:`pyetc.packing.Packing.validate`.
    """

    def __init__(self, particle_path, path, keywords, timestep, position_unit, radius_unit,
                 box_unit):
        from .pair_local import read_pair_dump

        if keywords is None:
            raise ConfigError("name the keywords of the compute pair/gran/local that wrote "
                              "the contacts dump (--contact-keywords, e.g. id force "
                              "contactArea delta)",
                              field="contact_keywords")
        self.particle_path, self.path = particle_path, os.fspath(path)
        self.keywords = list(keywords)
        step, self.values, self.written = read_pair_dump(self.path, self.keywords)
        _check_step(step, timestep, particle_path, self.path, "contacts")
        self.has_delta = "delta" in self.values
        slack = np.sqrt(3.0) * float(np.max(position_unit)) + float(np.max(radius_unit))
        if self.has_delta and len(self.values["delta"]):
            slack += 0.5 * float(last_digit_unit(np.abs(self.values["delta"]).max(),
                                                 self.written["delta"][1]))
        # a contact across a periodic boundary also takes the header box's rounding
        self.centre_slack, self.box_slack = slack, np.sqrt(3.0) * box_unit
        slack += self.box_slack
        self.attrs = {"contacts_file": os.path.abspath(self.path),
                      "contact_keywords": " ".join(self.keywords)}
        if slack > 0:
            self.attrs["contact_geometry_slack"] = slack
        self.force = None

    def __call__(self, packing):
        from .pair_local import engine_contacts

        contacts, self.force = engine_contacts(packing, self.values, self.path,
                                               particle_file=self.particle_path,
                                               written=self.written)
        if self.has_delta:
            self._check_delta(packing, contacts)
        else:
            flat = np.flatnonzero(contacts.overlap <= 0)
            if flat.size:
                k = int(flat[0])
                raise DumpFormatError(
                    f"{flat.size} of the {len(contacts)} engine contacts do not overlap at the "
                    f"centres of {self.particle_path}, the first {int(packing.ids[contacts.i[k]])}-"
                    f"{int(packing.ids[contacts.j[k]])} (r_i + r_j - |branch| = "
                    f"{float(contacts.overlap[k]):.3g} m): dump the compute's delta keyword, or "
                    "the centres with more digits (dump_modify format)", path=self.path)
        return contacts

    def _check_delta(self, packing, c):
        """DumpFormatError unless each engine overlap is r_i + r_j - |branch| to the
        rounding of its own numbers (the box's only for contacts across it)."""
        from ..packing import CONTACT_GEOMETRY_RTOL

        rsum = packing.radii[c.i] + packing.radii[c.j]
        geometric = rsum - np.linalg.norm(c.branch, axis=1)
        crossing = _crossing(packing, c)
        allowed = (self.centre_slack + np.where(crossing, self.box_slack, 0.0)
                   + CONTACT_GEOMETRY_RTOL * rsum)
        off = np.flatnonzero(np.abs(c.overlap - geometric) > allowed)
        if off.size:
            k = int(off[0])
            raise DumpFormatError(
                f"{off.size} engine overlaps (delta) do not match the centres of "
                f"{self.particle_path}, the first of contact {int(packing.ids[c.i[k]])}-"
                f"{int(packing.ids[c.j[k]])}: delta {float(c.overlap[k]):.6g} m, r_i + r_j - "
                f"|branch| {float(geometric[k]):.6g} m: are the two dumps of the same run and "
                "step, and the keywords those of its compute?", path=self.path)


def _crossing(packing, contacts):
    """Which contacts cross a periodic boundary (their branch is not the centres' direct
    difference)."""
    direct = packing.positions[contacts.j] - packing.positions[contacts.i]
    return np.any(np.abs(direct - contacts.branch) > 0.5 * packing.box_lengths, axis=1)


def _last_digit(header, periodic):
    """One unit in the last written digit of the header's largest periodic bound."""
    return float(last_digit_unit(np.abs(header["bounds"][periodic]).max(), header["digits"]))


def _check_periodic_lengths(lengths, header, periodic, path):
    """Refuse a --box whose periodic lengths are not the header's, to its precision:
    wrapping the centres into a wrong cell would make another packing, not an error."""
    if not periodic.any():
        return
    span = header["bounds"][:, 1] - header["bounds"][:, 0]
    slack = 2.0 * _last_digit(header, periodic) + 1e-9 * span
    off = periodic & (np.abs(lengths - span) > slack)
    if off.any():
        k = int(np.flatnonzero(off)[0])
        raise SceneError(f"the box along periodic {'xyz'[k]} is {float(lengths[k])!r} m long, "
                         f"the dump header's {float(span[k])!r} m", source=path, field="box",
                         value=float(lengths[k]))


def _report_box_precision(packing, header, path):
    """Warn when the header's periodic box is too coarse for the overlaps across it.

    Each bound is off by up to half a unit in its last written digit, so a periodic
    length, and the overlap of a contact that crosses that boundary, by up to one.
    """
    unit = _last_digit(header, packing.periodic)
    c = packing.contacts
    crossing = _crossing(packing, c)
    loose = int(np.count_nonzero(crossing & (c.overlap < 100.0 * unit)))
    if loose:
        log.warning("%s: the dump header gives the periodic box to %d significant digits, so "
                    "the overlap of a contact across the boundary is uncertain by up to %.1e m, "
                    "more than 1 %% of it for %d of the %d contacts that cross; give the exact "
                    "box with --box", path, header["digits"], unit, loose,
                    int(np.count_nonzero(crossing)))
