"""Synthetic packings with known answers: lattices, chains, tiling.

These make the exact checks of docs/network.md possible without an engine,
and :func:`tile` replicates a periodic DEM packing into a large one for
benchmarks (a 3000-particle packing tiled 7 x 7 x 7 holds about 1e6 particles).
"""

from __future__ import annotations

import numpy as np

from .materials import PRESETS
from .neighbors import contacts_from_geometry
from .packing import Packing


def _material(name="glass", k=1.0, preset="glass-bead"):
    m = dict(PRESETS[preset])
    m["conductivity"] = float(k)
    m["young"] = 2 * m["shear_modulus"] * (1 + m["poisson"])
    m["preset"] = preset
    return (name, m)


def simple_cubic(n, r=1e-3, overlap=1e-6, k=1.0, periodic=True, layers=None):
    """Simple-cubic lattice of n^3 spheres of radius r with centre spacing 2r - overlap.

    Parameters
    ----------
    n : int or (3,) ints
        Cells per axis.
    layers : (k1, k2), optional
        Alternate two materials plane by plane along z (material 0 on even planes).
    """
    n = np.broadcast_to(np.asarray(n), (3,))
    s = 2 * r - overlap
    g = np.stack(np.meshgrid(*[np.arange(m) for m in n], indexing="ij"), -1).reshape(-1, 3)
    pos = (g + 0.5) * s
    if layers is None:
        mats = [_material("glass", k)]
        mat = np.zeros(len(pos), int)
    else:
        mats = [_material("a", layers[0]), _material("b", layers[1], "rubber")]
        mat = (g[:, 2] % 2).astype(int)
    p = Packing(pos, np.full(len(pos), r), mat, mats, [0, 0, 0], n * s, [periodic] * 3)
    p.contacts = contacts_from_geometry(p.positions, p.radii, p.box_lo, p.box_hi, p.periodic)
    return p


def chain(radii, overlap=1e-6, k=1.0, materials=None):
    """A straight chain of spheres along z, neighbours overlapping by ``overlap``.

    The box is non-periodic and just holds the chain, so the end spheres touch
    the bottom and top boundaries.
    """
    r = np.asarray(radii, float)
    z = np.concatenate([[r[0]], r[0] + np.cumsum(r[:-1] + r[1:] - overlap)])
    pos = np.column_stack([np.zeros_like(r), np.zeros_like(r), z])
    if materials is None:
        mats, mat = [_material("glass", k)], np.zeros(r.size, int)
    else:
        mats, mat = materials
    rmax = r.max()
    p = Packing(pos, r, mat, mats, [-rmax, -rmax, 0.0], [rmax, rmax, z[-1] + r[-1]], [False] * 3)
    p.contacts = contacts_from_geometry(p.positions, p.radii, p.box_lo, p.box_hi, p.periodic)
    return p


def tile(packing, reps):
    """Replicate a fully periodic packing ``reps`` = (nx, ny, nz) times.

    Contacts are recomputed from geometry; materials and attributes are kept,
    with ``tiled_from`` recording the original particle count and the repetitions.
    """
    reps = np.broadcast_to(np.asarray(reps, int), (3,))
    L = packing.box_lengths
    shifts = np.stack(np.meshgrid(*[np.arange(m) for m in reps], indexing="ij"), -1).reshape(-1, 3)
    pos = (packing.positions[None, :, :] + (shifts * L)[:, None, :]).reshape(-1, 3)
    n = shifts.shape[0]
    p = Packing(pos, np.tile(packing.radii, n), np.tile(packing.material, n), packing.materials,
                packing.box_lo, packing.box_lo + L * reps, packing.periodic,
                stress=packing.stress, attrs=dict(packing.attrs))
    p.attrs["tiled_from"] = f"{packing.n_particles} particles x {tuple(int(x) for x in reps)}"
    p.contacts = contacts_from_geometry(p.positions, p.radii, p.box_lo, p.box_hi, p.periodic)
    return p


def jittered_packing(n, r=1e-3, jitter=0.1, dispersity=0.1, seed=0, periodic=True, k=1.0,
                     overlap=0.02):
    """A disordered test packing: a simple-cubic lattice with random shifts and radii.

    Not a mechanically stable packing; a quick irregular network for invariance
    and conservation checks.  Radii are inflated so neighbours overlap by about
    ``overlap`` r on average.
    """
    rng = np.random.default_rng(seed)
    s = 2 * r
    g = np.stack(np.meshgrid(*[np.arange(n)] * 3, indexing="ij"), -1).reshape(-1, 3)
    pos = (g + 0.5) * s + rng.normal(0, jitter * r, (len(g), 3))
    rad = r * (1 + overlap) * (1 + dispersity * rng.uniform(-1, 1, len(g)))
    box = np.full(3, n * s)
    if periodic:
        pos = np.mod(pos, box)
    p = Packing(pos, rad, np.zeros(len(g), int), [_material("glass", k)], [0, 0, 0], box,
                [periodic] * 3)
    p.contacts = contacts_from_geometry(p.positions, p.radii, p.box_lo, p.box_hi, p.periodic)
    return p
