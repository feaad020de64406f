"""The packing: particles, contacts, box and materials, and its HDF5 file.

One layout serves every engine (LIGGGHTS, YADE, a plain particle table).  The
file format is documented in ``docs/packing-format.md``; in short::

    /particles/id        (N,)   int64
    /particles/position  (N,3)  float64  m
    /particles/radius    (N,)   float64  m
    /particles/material  (N,)   int32    index into /materials
    /contacts/i, /contacts/j  (C,) int64 particle *indices* (rows of /particles)
    /contacts/overlap    (C,)   float64  m   (r_i + r_j - d, > 0 for contact)
    /contacts/normal_force (C,) float64  N   (NaN when unknown)
    /contacts/area       (C,)   float64  m^2 (engine-reported area, NaN when unknown)
    /contacts/branch     (C,3)  float64  m   centre i -> centre j, minimum image
    /materials/<name>    group, one attribute per property (SI)
    /state/stress        (3,3)  float64  Pa  compression positive

Root attributes hold the box (``box_lo``, ``box_hi``, ``periodic``), porosity,
coordination number and the provenance (engine, engine version, template hash,
rendered deck, scene, seed, pyetc version).  Every dataset carries a ``units``
attribute.  Files are written to a temporary name and renamed when complete.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import os
from dataclasses import dataclass, field

import numpy as np

from . import __version__
from .atomic import atomic_write, temporary_path
from .errors import PackingError, PyetcFileError, one_line
from .materials import MATERIAL_FIELDS, MATERIAL_NAME_RULE, is_valid_material_name

log = logging.getLogger(__name__)

#: Units of the material attributes: the record's fields and the derived Young's modulus.
MATERIAL_UNITS = {**MATERIAL_FIELDS, "young": "Pa"}

#: Tolerance, relative to r_i + r_j, of a contact's overlap against r_i + r_j - |branch|
#: and of its branch against the minimum image of the centres: engine dumps and
#: geometric contact lists agree to ~1e-14 (tests/data), a list of another packing or
#: a stored (3, N) table read as (N, 3) is off by the order of a radius.
CONTACT_GEOMETRY_RTOL = 1e-9

FORMAT_NAME = "pyetc-packing"
FORMAT_VERSION = 1


def wrap_into_cell(offsets, lengths):
    """Offsets from a periodic cell's lower corner, wrapped into the cell.

    Parameters
    ----------
    offsets : (..., 3) array
        Positions relative to the cell's lower corner, m.
    lengths : (3,) array
        Cell edge lengths, m.

    Returns
    -------
    (..., 3) array
        ``offsets`` modulo ``lengths``, every component in [0, L) (on all three axes;
        the caller keeps the offsets along axes that do not wrap).
    """
    u = np.mod(offsets, lengths)
    # mod rounds a tiny negative offset up to exactly L, outside the cell (a KD-tree
    # with that box size refuses it)
    return np.where(u >= lengths, 0.0, u)


@dataclass
class Contacts:
    """A contact (or near-contact) list.

    Attributes
    ----------
    i, j : ndarray of int64, shape (C,)
        Row indices of the two particles in the packing arrays.
    overlap : ndarray, shape (C,)
        r_i + r_j - |branch|, in m; positive for touching particles.
    branch : ndarray, shape (C, 3)
        Vector from the centre of i to the centre of j under the minimum-image
        convention, in m.
    normal_force : ndarray, shape (C,)
        Magnitude of the normal force in N, NaN where unknown.
    area : ndarray, shape (C,)
        Contact area reported by the engine in m^2, NaN where unknown.
    """

    i: np.ndarray
    j: np.ndarray
    overlap: np.ndarray
    branch: np.ndarray
    normal_force: np.ndarray = None
    area: np.ndarray = None

    def __post_init__(self):
        self.i = np.asarray(self.i, dtype=np.int64).reshape(-1)
        self.j = np.asarray(self.j, dtype=np.int64).reshape(-1)
        n = self.i.size
        self.overlap = np.asarray(self.overlap, dtype=float).reshape(-1)
        self.branch = np.asarray(self.branch, dtype=float).reshape(-1, 3)
        self.normal_force = (np.full(n, np.nan) if self.normal_force is None
                             else np.asarray(self.normal_force, dtype=float).reshape(-1))
        self.area = (np.full(n, np.nan) if self.area is None
                     else np.asarray(self.area, dtype=float).reshape(-1))

    def __len__(self):
        return int(self.i.size)

    @classmethod
    def empty(cls):
        return cls(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0), np.zeros((0, 3)))

    def subset(self, mask):
        """Contacts selected by a boolean mask or index array."""
        return Contacts(self.i[mask], self.j[mask], self.overlap[mask], self.branch[mask],
                        self.normal_force[mask], self.area[mask])


@dataclass
class Packing:
    """A granular packing.

    Attributes
    ----------
    positions : ndarray, shape (N, 3)
        Particle centres in m.
    radii : ndarray, shape (N,)
        Particle radii in m.
    material : ndarray of int, shape (N,)
        Index into :attr:`materials` for each particle.
    materials : list of (str, dict)
        Material names and their property records (SI units).
    box_lo, box_hi : ndarray, shape (3,)
        Corners of the simulation box in m.
    periodic : ndarray of bool, shape (3,)
        Periodicity per axis.
    contacts : Contacts
        Contact list (overlap > 0) as dumped by the engine or derived from geometry.
    ids : ndarray of int64, shape (N,)
        Particle ids as the engine numbered them.
    stress : ndarray, shape (3, 3)
        Final stress tensor in Pa, compression positive (NaN when unknown).
    attrs : dict
        Provenance and scene-derived scalars (engine, version, seed, ...).
    """

    positions: np.ndarray
    radii: np.ndarray
    material: np.ndarray
    materials: list
    box_lo: np.ndarray
    box_hi: np.ndarray
    periodic: np.ndarray
    contacts: Contacts = None
    ids: np.ndarray = None
    stress: np.ndarray = None
    attrs: dict = field(default_factory=dict)

    def __post_init__(self):
        self.positions = np.asarray(self.positions, dtype=float).reshape(-1, 3)
        self.radii = np.asarray(self.radii, dtype=float).reshape(-1)
        self.material = np.asarray(self.material, dtype=np.int32).reshape(-1)
        self.box_lo = np.asarray(self.box_lo, dtype=float).reshape(3)
        self.box_hi = np.asarray(self.box_hi, dtype=float).reshape(3)
        per = np.asarray(self.periodic).reshape(-1)
        self.periodic = np.broadcast_to(per.astype(bool), (3,)).copy()
        if self.ids is None:
            self.ids = np.arange(1, self.radii.size + 1, dtype=np.int64)
        self.ids = np.asarray(self.ids, dtype=np.int64).reshape(-1)
        if self.contacts is None:
            self.contacts = Contacts.empty()
        self.stress = (np.full((3, 3), np.nan) if self.stress is None
                       else np.asarray(self.stress, dtype=float).reshape(3, 3))
        self.materials = [(str(n), dict(p)) for n, p in self.materials]

    # ------------------------------------------------------------------ sizes
    @property
    def n_particles(self):
        return int(self.radii.size)

    @property
    def box_lengths(self):
        return self.box_hi - self.box_lo

    @property
    def volume(self):
        """Box volume in m^3."""
        return float(np.prod(self.box_lengths))

    @property
    def material_names(self):
        return [n for n, _ in self.materials]

    def material_index(self, name):
        """Index of a material by name (raises PackingError naming the choices)."""
        names = self.material_names
        if name not in names:
            raise PackingError(f"no material named {name!r}; the packing has {names}")
        return names.index(name)

    def material_property(self, key):
        """Per-material array of one property (NaN where a material lacks it)."""
        return np.array([float(p.get(key, np.nan)) for _, p in self.materials])

    def solid_volume(self):
        """Total particle volume in m^3, corrected for pairwise lens overlaps."""
        v = 4.0 / 3.0 * np.pi * np.sum(self.radii ** 3)
        c = self.contacts
        if len(c):
            ri, rj = self.radii[c.i], self.radii[c.j]
            d = np.linalg.norm(c.branch, axis=1)
            ov = np.clip(c.overlap, 0, None)
            # volume of the lens shared by two overlapping spheres
            lens = np.pi * ov ** 2 * (d ** 2 + 2 * d * (ri + rj) - 3 * (ri - rj) ** 2) / (12 * d)
            v -= float(np.sum(lens))
        return v

    def porosity(self):
        """Porosity n = 1 - V_solid / V_box."""
        return 1.0 - self.solid_volume() / self.volume

    def coordination(self):
        """Mean coordination number 2 C / N over all particles (overlap > 0)."""
        if self.n_particles == 0:
            return 0.0
        return 2.0 * int(np.sum(self.contacts.overlap > 0)) / self.n_particles

    def wrapped_positions(self):
        """Centres moved into [lo, hi) along periodic axes (unchanged along the others)."""
        lo = self.box_lo
        return np.where(self.periodic, lo + wrap_into_cell(self.positions - lo, self.box_lengths),
                        self.positions)

    def minimum_image(self, d):
        """Apply the minimum-image convention to separation vectors ``d`` (..., 3)."""
        d = np.array(d, dtype=float, copy=True)
        L = self.box_lengths
        # a non-finite position stays non-finite (validate() names it), without a warning
        with np.errstate(invalid="ignore"):
            for ax in range(3):
                if self.periodic[ax]:
                    d[..., ax] -= L[ax] * np.round(d[..., ax] / L[ax])
        return d

    # -------------------------------------------------------------- checking
    def validate(self, *, source=None, volumes=True):
        """Check the packing for consistency; raise PackingError naming the problem.

        ``volumes=False`` skips the check that a box which is not periodic holds the
        spheres' volume (for a packing whose contacts, and so lens volumes, are not
        known yet).
        """
        where = f"{source}: " if source else ""
        n = self.n_particles
        if n == 0:
            raise PackingError(f"{where}the packing is empty (no particles)")
        if self.positions.shape != (n, 3):
            raise PackingError(f"{where}positions have shape {self.positions.shape}, expected ({n}, 3)")
        if self.material.size != n or self.ids.size != n:
            raise PackingError(f"{where}particle arrays differ in length")
        if not np.all(np.isfinite(self.positions)):
            bad = int(np.flatnonzero(~np.isfinite(self.positions).all(axis=1))[0])
            raise PackingError(f"{where}particle id {self.ids[bad]} has a non-finite position")
        bad = np.flatnonzero(~(np.isfinite(self.radii) & (self.radii > 0)))
        if bad.size:
            raise PackingError(f"{where}particle id {self.ids[bad[0]]} has radius "
                               f"{float(self.radii[bad[0]])!r}; radii must be finite and > 0")
        uniq, counts = np.unique(self.ids, return_counts=True)
        if np.any(counts > 1):
            raise PackingError(f"{where}duplicate particle id {uniq[counts > 1][0]}")
        nm = len(self.materials)
        if np.any((self.material < 0) | (self.material >= nm)):
            raise PackingError(f"{where}material index outside 0..{nm - 1}")
        for name, _ in self.materials:
            if not is_valid_material_name(name):
                raise PackingError(f"{where}material name {name!r} cannot be used: it must be "
                                   f"{MATERIAL_NAME_RULE}")
        if not (np.shape(self.box_lo) == np.shape(self.box_hi) == np.shape(self.periodic) == (3,)):
            raise PackingError(f"{where}box_lo, box_hi and periodic need 3 values each")
        if not (np.all(np.isfinite(self.box_lo)) and np.all(np.isfinite(self.box_hi))):
            raise PackingError(f"{where}box is not finite: box_lo {self.box_lo}, box_hi {self.box_hi}")
        if not np.all(self.box_hi > self.box_lo):
            raise PackingError(f"{where}box has non-positive extent {self.box_lengths}")
        # all NaN: no stress known (a table); one NaN or inf among numbers is damage
        if not (np.all(np.isnan(self.stress)) or np.all(np.isfinite(self.stress))):
            raise PackingError(f"{where}the stress tensor {self.stress.tolist()} Pa is not finite; "
                               "it must be finite, or all NaN when unknown")
        slack = self.attrs.get("contact_geometry_slack", 0.0)
        if not (isinstance(slack, (int, float, np.integer, np.floating))
                and not isinstance(slack, bool) and np.isfinite(slack) and slack >= 0):
            raise PackingError(f"{where}the attribute contact_geometry_slack is {slack!r}; it must "
                               "be a finite length >= 0 (m)")
        c = self.contacts
        sizes = {c.i.size, c.j.size, c.overlap.size, len(c.branch), c.normal_force.size, c.area.size}
        if len(sizes) != 1 or c.branch.shape[1:] != (3,):
            raise PackingError(f"{where}contact arrays differ in length or shape")
        if len(c):
            if np.any((c.i < 0) | (c.i >= n) | (c.j < 0) | (c.j >= n)):
                raise PackingError(f"{where}a contact names a particle that does not exist")
            same = np.flatnonzero(c.i == c.j)
            if same.size:
                raise PackingError(f"{where}a contact joins particle id {self.ids[c.i[same[0]]]} "
                                   "to itself")
            if not np.all(np.isfinite(c.overlap)) or not np.all(np.isfinite(c.branch)):
                raise PackingError(f"{where}a contact has a non-finite overlap or branch vector")
            # the list holds contacts, not near pairs: every reader and writer keeps
            # overlap > 0 only, and the coordination number counts the list
            bad = np.flatnonzero(c.overlap <= 0)
            if bad.size:
                k = int(bad[0])
                raise PackingError(f"{where}particles {self.ids[c.i[k]]} and {self.ids[c.j[k]]} "
                                   f"are in the contact list with overlap {float(c.overlap[k])!r} "
                                   "m; a contact's overlap r_i + r_j - d must be > 0")
            # a magnitude; NaN marks a force the engine did not report
            bad = np.flatnonzero(~np.isnan(c.normal_force)
                                 & ~(np.isfinite(c.normal_force) & (c.normal_force >= 0)))
            if bad.size:
                k = int(bad[0])
                raise PackingError(f"{where}the contact of particles {self.ids[c.i[k]]} and "
                                   f"{self.ids[c.j[k]]} has the normal force "
                                   f"{float(c.normal_force[k])!r} N; a normal force is a "
                                   "magnitude, finite and >= 0 (NaN when unknown)")
            # NaN marks an area the engine did not report; anything else is an area
            bad = np.flatnonzero(~np.isnan(c.area) & ~(np.isfinite(c.area) & (c.area >= 0)))
            if bad.size:
                raise PackingError(f"{where}contact {int(bad[0])} has the engine contact area "
                                   f"{float(c.area[bad[0]])!r} m^2; areas must be finite and >= 0")
            # one pair listed twice (also as (j, i)) would count its contact twice
            lo_, hi_ = np.minimum(c.i, c.j), np.maximum(c.i, c.j)
            key = lo_.astype(np.int64) * np.int64(n) + hi_
            uniq, first, counts = np.unique(key, return_index=True, return_counts=True)
            if np.any(counts > 1):
                k = int(first[np.flatnonzero(counts > 1)[0]])
                raise PackingError(f"{where}particles {self.ids[lo_[k]]} and {self.ids[hi_[k]]} "
                                   "are in the contact list more than once")
            # an overlap of 2 min(r_i, r_j) or more puts one sphere inside the other
            # (coincident centres included): no contact geometry, and a lens volume
            # outside its formula's range
            rmin = np.minimum(self.radii[c.i], self.radii[c.j])
            inside = np.flatnonzero(c.overlap >= 2 * rmin)
            if inside.size:
                k = int(inside[0])
                d = float(np.linalg.norm(c.branch[k]))
                raise PackingError(f"{where}particles {self.ids[c.i[k]]} and {self.ids[c.j[k]]} "
                                   f"{'share a centre' if d == 0 else 'lie one inside the other'}: "
                                   f"overlap {float(c.overlap[k]):.4g} m, radii "
                                   f"{float(self.radii[c.i[k]]):.4g} and "
                                   f"{float(self.radii[c.j[k]]):.4g} m")
            self._check_contact_geometry(where)
        if volumes and not np.all(self.periodic):
            por = self.porosity()
            if por < 0:
                raise PackingError(f"{where}the particles' volume exceeds the box's (porosity "
                                   f"{por:.4g}): spheres reach beyond a box that is not "
                                   "periodic; give a box that holds them")
        return self

    def _check_contact_geometry(self, where):
        """PackingError unless each contact's branch is the minimum image of its centres'
        difference and its overlap r_i + r_j - |branch|, to CONTACT_GEOMETRY_RTOL of
        r_i + r_j plus the attribute ``contact_geometry_slack`` (m; the rounding of the
        written numbers, for an engine's contacts read beside them) (a contact list that
        does not belong to the positions)."""
        c = self.contacts
        rsum = self.radii[c.i] + self.radii[c.j]
        # an engine's contacts next to centres written with few digits differ from their
        # geometry by up to the rounding the reader recorded
        tol = CONTACT_GEOMETRY_RTOL * rsum + float(self.attrs.get("contact_geometry_slack", 0.0))
        image = self.minimum_image(self.positions[c.j] - self.positions[c.i])
        off = np.flatnonzero(np.linalg.norm(c.branch - image, axis=1) > tol)
        if off.size:
            k = int(off[0])
            raise PackingError(f"{where}particles {self.ids[c.i[k]]} and {self.ids[c.j[k]]}: "
                               f"branch vector {c.branch[k].tolist()} m, but the minimum image "
                               f"of their centres' difference is {image[k].tolist()} m")
        geometric = rsum - np.linalg.norm(c.branch, axis=1)
        off = np.flatnonzero(np.abs(c.overlap - geometric) > tol)
        if off.size:
            k = int(off[0])
            raise PackingError(f"{where}particles {self.ids[c.i[k]]} and {self.ids[c.j[k]]}: "
                               f"overlap {float(c.overlap[k])!r} m, but r_i + r_j - |branch| "
                               f"is {float(geometric[k])!r} m")

    # ------------------------------------------------------------- file I/O
    def write(self, path):
        """Write the packing to HDF5 at ``path`` atomically (temporary name, then rename)."""
        write_packing(self, path)

    @classmethod
    def read(cls, path):
        return read_packing(path)


def _ds(group, name, data, units, **kw):
    ds = group.create_dataset(name, data=data, **kw)
    ds.attrs["units"] = units
    return ds


def _attr_value(v):
    """Convert a provenance value to something HDF5 attributes accept."""
    if v is None:
        return ""
    if isinstance(v, (dict, list, tuple)) and not (
            isinstance(v, (list, tuple)) and v and all(isinstance(x, (int, float)) for x in v)):
        return json.dumps(v, sort_keys=True, default=str)
    if isinstance(v, (np.ndarray, int, float, str, bool, np.generic)):
        return v
    if isinstance(v, (list, tuple)):
        return np.asarray(v)
    return str(v)


def atomic_output(path, suffix=None):
    """A temporary path beside ``path`` (see :mod:`pyetc.atomic`)."""
    return temporary_path(path, suffix)


#: SI units of the root scalar attributes (recorded as the JSON attribute
#: ``attribute_units``; datasets carry their own ``units``).
ATTRIBUTE_UNITS = {
    "box_lo": "m", "box_hi": "m", "porosity": "1", "coordination": "1",
    "size_ratio": "1", "conductive_fraction": "1", "target_pressure": "Pa",
    "pressure_tolerance": "1", "timestep": "s", "steps": "1", "engine_wall_time": "s",
    "engine_timeout": "s",
    "wall_time": "s", "max_overlap_fraction": "1", "contact_virial_pressure": "Pa",
    "unbalanced_engine": "1", "n_particles": "1", "n_contacts": "1", "n_requested": "1",
    "mpi_ranks": "1", "omp_threads": "1", "yade_timestep": "s", "yade_steps": "1",
    "yade_unbalanced": "1", "contact_geometry_slack": "m", "wall_stress": "Pa",
    "wall_contacts": "1", "yade_wall_force_off_normal": "1",
}


def write_packing(p: Packing, path):
    """Write ``p`` to ``path`` (HDF5), atomically."""
    import h5py

    p.validate()
    with atomic_write(path) as tmp, h5py.File(tmp, "w") as f:
        # the provenance first: the computed attributes below replace what a packing
        # read from a file and then changed (tiled, contacts replaced) still carries
        for k, v in p.attrs.items():
            if k != "attribute_units":
                f.attrs[k] = _attr_value(v)
        f.attrs["format"] = FORMAT_NAME
        f.attrs["format_version"] = FORMAT_VERSION
        f.attrs["pyetc_version"] = __version__
        f.attrs["box_lo"] = p.box_lo
        f.attrs["box_hi"] = p.box_hi
        f.attrs["box_units"] = "m"
        f.attrs["periodic"] = p.periodic.astype(np.int8)
        f.attrs["n_particles"] = p.n_particles
        f.attrs["n_contacts"] = len(p.contacts)
        f.attrs["porosity"] = p.porosity()
        f.attrs["coordination"] = p.coordination()
        f.attrs["attribute_units"] = json.dumps(
            {k: u for k, u in ATTRIBUTE_UNITS.items() if k in f.attrs})
        g = f.create_group("particles")
        _ds(g, "id", p.ids, "1")
        _ds(g, "position", p.positions, "m")
        _ds(g, "radius", p.radii, "m")
        _ds(g, "material", p.material, "1")
        c = p.contacts
        g = f.create_group("contacts")
        _ds(g, "i", c.i, "1")
        _ds(g, "j", c.j, "1")
        _ds(g, "overlap", c.overlap, "m")
        _ds(g, "normal_force", c.normal_force, "N")
        _ds(g, "area", c.area, "m^2")
        _ds(g, "branch", c.branch, "m")
        g = f.create_group("materials")
        g.attrs["order"] = json.dumps(p.material_names)
        for idx, (name, props) in enumerate(p.materials):
            mg = g.create_group(name)
            mg.attrs["index"] = idx
            for k, v in props.items():
                mg.attrs[k] = _attr_value(v)
            mg.attrs["units"] = json.dumps({k: u for k, u in MATERIAL_UNITS.items() if k in props})
        g = f.create_group("state")
        _ds(g, "stress", p.stress, "Pa")
        g["stress"].attrs["sign"] = "compression positive"


def _decode(v):
    if isinstance(v, bytes):
        return v.decode()
    if isinstance(v, np.generic):
        return v.item()
    return v


#: Shape of each dataset of a packing file (docs/packing-format.md); N and C, the
#: particle and contact counts, are checked against each other by :meth:`Packing.validate`.
DATASET_SHAPES = {
    "particles/id": ("N",), "particles/position": ("N", 3), "particles/radius": ("N",),
    "particles/material": ("N",), "contacts/i": ("C",), "contacts/j": ("C",),
    "contacts/overlap": ("C",), "contacts/normal_force": ("C",), "contacts/area": ("C",),
    "contacts/branch": ("C", 3), "state/stress": (3, 3),
}

#: Datasets of row indices, ids and material indices: integers, whatever the dtype.
INTEGER_DATASETS = ("particles/id", "particles/material", "contacts/i", "contacts/j")


def integral(values):
    """Mask of the values that are finite integers a float holds exactly (|v| <= 2^53:
    above it a float no longer holds every integer)."""
    v = np.asarray(values, float)
    return np.isfinite(v) & (v == np.round(v)) & (np.abs(v) <= 2.0 ** 53)


def _dataset(f, name, path):
    """Dataset ``name`` of the open packing file ``f`` as an array, refused with a
    PyetcFileError naming ``path``, the dataset and what it holds unless it has the
    shape of :data:`DATASET_SHAPES` and, for :data:`INTEGER_DATASETS`, integer values.

    A float dtype holding integral values (a writer without integer types) is
    accepted; a fractional one (id 1.7) is refused rather than truncated.
    """
    import h5py

    if name not in f:
        # h5py's KeyError text ("Unable to synchronously open object ...") named no path
        raise PyetcFileError(f"{path}: packing file lacks the dataset /{name}")
    ds = f[name]
    where = f"{path}: damaged packing file: /{name}"
    if not isinstance(ds, h5py.Dataset):
        raise PyetcFileError(f"{where} is not a dataset")
    a = ds[()]
    want = DATASET_SHAPES[name]
    shape = np.shape(a)
    if len(shape) != len(want) or any(isinstance(w, int) and n != w for n, w in zip(shape, want)):
        text = f"({want[0]},)" if len(want) == 1 else f"({want[0]}, {want[1]})"
        raise PyetcFileError(f"{where} has shape {shape}, expected {text}")
    if name in INTEGER_DATASETS and a.dtype.kind not in "iu":
        if a.dtype.kind != "f":
            raise PyetcFileError(f"{where} has dtype {a.dtype}, expected integers")
        ok = integral(a)
        if not np.all(ok):
            k = int(np.flatnonzero(~ok)[0])
            raise PyetcFileError(f"{where} must hold integers; element {k} is {float(a[k])!r}")
    return a


def _format_version(value):
    """The decoded attribute ``format_version`` as an int (also when stored as the text
    "1" or the float 1.0, which compared unequal to 1), None when it is no integer."""
    if isinstance(value, str):
        try:
            return int(value.strip())
        except ValueError:
            return None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    return int(value) if float(value).is_integer() else None


def read_packing(path) -> Packing:
    """Read a packing HDF5 file written by :func:`write_packing`.

    Returns
    -------
    Packing
        All arrays as numpy arrays in SI units.
    """
    import h5py

    path = os.fspath(path)
    if not os.path.exists(path):
        raise PyetcFileError(f"{path}: no such packing file")
    if os.path.isdir(path):
        raise PyetcFileError(f"{path}: is a directory, not a packing file")
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise PyetcFileError(f"{path}: not an HDF5 file ({one_line(exc)})") from None
    with f:
        if _decode(f.attrs.get("format", "")) != FORMAT_NAME:
            raise PyetcFileError(f"{path}: not a pyetc packing file (attribute 'format' missing)")
        version = _format_version(_decode(f.attrs.get("format_version", FORMAT_VERSION)))
        if version is None:
            raise PyetcFileError(f"{path}: packing format_version "
                                 f"{_decode(f.attrs['format_version'])!r} is not an integer")
        if version != FORMAT_VERSION:
            raise PyetcFileError(f"{path}: packing format_version {version}; this pyetc reads "
                                 f"version {FORMAT_VERSION}")
        try:
            # before the Packing is built: its constructor reshapes, which would read a
            # (3, N) position table (column-major writers) as N scrambled centres and
            # truncate a float id 1.7 to 1
            arrays = {name: _dataset(f, name, path) for name in DATASET_SHAPES}
            order = json.loads(_decode(f["materials"].attrs["order"]))
            materials = []
            for name in order:
                group = f["materials"][name]
                if not isinstance(group, h5py.Group):
                    raise PyetcFileError(f"{path}: damaged packing file: /materials/{name} is a "
                                         "dataset, expected a group of material attributes")
                props = {k: _decode(v) for k, v in group.attrs.items()
                         if k not in ("index", "units")}
                for k in MATERIAL_FIELDS:
                    if k in props:
                        props[k] = float(props[k])     # ValueError: a damaged record
                materials.append((name, props))
            attrs = {k: _decode(v) for k, v in f.attrs.items()}
            a = arrays
            contacts = Contacts(a["contacts/i"], a["contacts/j"], a["contacts/overlap"],
                                a["contacts/branch"], a["contacts/normal_force"],
                                a["contacts/area"])
            pk = Packing(
                positions=a["particles/position"],
                radii=a["particles/radius"],
                material=a["particles/material"],
                materials=materials,
                box_lo=np.asarray(f.attrs["box_lo"]),
                box_hi=np.asarray(f.attrs["box_hi"]),
                periodic=np.asarray(f.attrs["periodic"]).astype(bool),
                contacts=contacts,
                ids=a["particles/id"],
                stress=a["state/stress"],
                attrs={k: v for k, v in attrs.items()
                       if k not in ("box_lo", "box_hi", "periodic")},
            )
        except KeyError as exc:
            raise PyetcFileError(f"{path}: packing file lacks {exc}") from exc
        except (ValueError, TypeError) as exc:
            # damaged content (a material order that is not JSON, arrays of the wrong
            # shape or type): name the file, not a traceback
            raise PyetcFileError(f"{path}: damaged packing file ({one_line(exc)})") from None
    pk.validate(source=path)
    _check_summary(pk, path)
    return pk


def _check_summary(pk, path):
    """Mend root attributes that summarise the arrays (n_particles, n_contacts, porosity,
    coordination) when they disagree with them, with a warning naming ``path``.

    pyetc up to 0a0dd55 wrote a packing that was read, tiled or given other contacts
    with the summary of the file it came from; its arrays are sound (validated), so
    the attributes are recomputed from them rather than the file refused.  The counts
    must match exactly; porosity and coordination agree to ~1e-16 when written from
    the same arrays (a different summation order), so 1e-9 (of the coordination
    number; absolute for porosity, a fraction that may be near 0) is round-off only.
    """
    computed = {"n_particles": (pk.n_particles, 0.0), "n_contacts": (len(pk.contacts), 0.0),
                "porosity": (pk.porosity(), 1e-9),
                "coordination": (pk.coordination(), 1e-9 * max(1.0, pk.coordination()))}
    for key, (value, tol) in computed.items():
        if key not in pk.attrs:
            continue        # a file from a writer that did not record it
        stored = pk.attrs[key]
        try:
            ok = abs(float(stored) - value) <= tol
        except (TypeError, ValueError):
            ok = False
        if not ok:
            log.warning("%s: the root attribute %s is %r, the arrays give %s; using the "
                        "arrays' value", path, key, stored, repr(float(value)) if isinstance(
                            value, float) else value)
            pk.attrs[key] = value


def replace(p: Packing, **changes) -> Packing:
    """A copy of ``p`` with some fields replaced (dataclasses.replace)."""
    return dataclasses.replace(p, **changes)
