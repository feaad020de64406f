"""Neighbour search: contacts and near-contacts from particle geometry.

A KD-tree per radius class keeps the search radius tight for each pair of
classes, so a bidisperse packing with size ratio 4 does not search every small
particle out to the large-particle cutoff.  Periodic axes use the tree's
periodic topology; branch vectors follow the minimum-image convention.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from .errors import PackingError
from .packing import wrap_into_cell

#: Radii within this ratio share a class (one KD-tree each).
CLASS_RATIO = 1.6


def _radius_classes(radii, ratio=CLASS_RATIO):
    """Label each particle with a class of radii spanning at most ``ratio``."""
    lr = np.log(radii / radii.min())
    return np.floor(lr / np.log(ratio)).astype(np.int64)


def minimum_image(d, lengths, periodic):
    """Minimum-image separation vectors (new array)."""
    d = np.array(d, dtype=float, copy=True)
    for ax in range(3):
        if periodic[ax]:
            d[:, ax] -= lengths[ax] * np.round(d[:, ax] / lengths[ax])
    return d


def _spread_bits(v):
    """Insert two zero bits between the low 21 bits of ``v`` (for 3D Morton codes)."""
    v = v.astype(np.uint64) & np.uint64(0x1FFFFF)
    v = (v | (v << np.uint64(32))) & np.uint64(0x1F00000000FFFF)
    v = (v | (v << np.uint64(16))) & np.uint64(0x1F0000FF0000FF)
    v = (v | (v << np.uint64(8))) & np.uint64(0x100F00F00F00F00F)
    v = (v | (v << np.uint64(4))) & np.uint64(0x10C30C30C30C30C3)
    v = (v | (v << np.uint64(2))) & np.uint64(0x1249249249249249)
    return v


def spatial_order(positions, cell):
    """Permutation sorting points along a Morton (Z-order) curve of cells of size ``cell``.

    Engines number particles in insertion order, which is random in space.
    Sorted, nearby points get nearby indices: sparse matrix-vector products on
    a sorted conductance system run about twice as fast (docs/benchmarks.md).
    The YADE driver can store its bodies in this order (servo option
    ``spatial_order``; measured no faster, so off).

    Parameters
    ----------
    positions : (N, 3) array, m
    cell : float
        Edge of the cells (m) whose indices are interleaved; points in one cell
        keep their input order.

    Returns
    -------
    (N,) int array
        Indices into ``positions``.
    """
    x = np.asarray(positions, float)
    c = np.floor((x - x.min(axis=0)) / cell).astype(np.int64)
    code = _spread_bits(c[:, 0]) | (_spread_bits(c[:, 1]) << np.uint64(1)) | \
        (_spread_bits(c[:, 2]) << np.uint64(2))
    return np.argsort(code, kind="stable")


def check_periodic_cell(radii, lengths, periodic, *, rel_gap=0.0, abs_gap=0.0):
    """Refuse a periodic cell too small for the minimum-image convention at a cutoff.

    Parameters
    ----------
    radii : (N,) array, m
        At least one radius.
    lengths : (3,) array
        Cell edge lengths, m.
    periodic : (3,) bool
    rel_gap, abs_gap : float
        The pair cutoff, as in :func:`find_pairs`.

    Returns
    -------
    float
        The largest pair cutoff (centre distance), m.

    Raises
    ------
    PackingError
        A periodic edge is not more than twice the largest pair cutoff, or not more
        than the largest sphere's reach to its own image.
    """
    r = np.asarray(radii, float)
    L = np.asarray(lengths, float)
    per = np.asarray(periodic, bool)
    # the minimum-image convention holds when every pair cutoff is below half the cell:
    # the largest is that of the two largest spheres (r_big, r_next), not twice the
    # largest (one big sphere among small ones fits a cell under four of its radii)
    r_big, r_next = (np.sort(r)[::-1][:2] if r.size > 1 else (r[0], r[0]))
    cut_max = r_big + r_next + max(rel_gap * 2 * r_big * r_next / (r_big + r_next), abs_gap)
    bad = per & (L <= 2 * cut_max) if r.size > 1 else np.zeros(3, bool)
    if np.any(bad):
        ax = int(np.flatnonzero(bad)[0])
        raise PackingError(
            f"periodic box length {L[ax]:.4g} m along axis {'xyz'[ax]} is not more than twice the "
            f"largest pair cutoff {cut_max:.4g} m; the minimum-image convention fails")
    # a sphere within its cutoff of its own image would contact itself, which a contact
    # list cannot hold
    self_cut = 2 * r_big + max(rel_gap * r_big, abs_gap)
    bad = per & (L <= self_cut)
    if np.any(bad):
        ax = int(np.flatnonzero(bad)[0])
        raise PackingError(
            f"periodic box length {L[ax]:.4g} m along axis {'xyz'[ax]} is not more than the "
            f"largest sphere's diameter and cutoff {self_cut:.4g} m: it reaches its own "
            f"image and the minimum-image convention fails")
    return cut_max


def find_pairs(positions, radii, box_lo, box_hi, periodic, *, rel_gap=0.0, abs_gap=0.0):
    """All particle pairs whose surfaces are closer than a cutoff.

    Pair (i, j) is kept when its surface gap h = d - r_i - r_j satisfies
    h < max(rel_gap * R_ij, abs_gap) with R_ij = 2 r_i r_j / (r_i + r_j);
    overlapping pairs (h < 0) are always kept.

    Parameters
    ----------
    positions : (N, 3) array, m
    radii : (N,) array, m
    box_lo, box_hi : (3,) arrays, m
    periodic : (3,) bool
    rel_gap : float
        Cutoff relative to the harmonic-mean radius R_ij (epsilon).
    abs_gap : float
        Absolute cutoff in m.

    Returns
    -------
    i, j : (P,) int64, i < j
    branch : (P, 3) vector from centre i to centre j (minimum image), m
    overlap : (P,) r_i + r_j - d, m (negative for a gap)
    """
    x = np.asarray(positions, float)
    r = np.asarray(radii, float)
    lo = np.asarray(box_lo, float)
    hi = np.asarray(box_hi, float)
    per = np.asarray(periodic, bool)
    L = hi - lo
    n = r.size
    if n == 0:
        z = np.zeros(0, np.int64)
        return z, z, np.zeros((0, 3)), np.zeros(0)
    cut_max = check_periodic_cell(r, L, per, rel_gap=rel_gap, abs_gap=abs_gap)
    if n < 2:
        z = np.zeros(0, np.int64)
        return z, z, np.zeros((0, 3)), np.zeros(0)
    # shift into [0, L) on periodic axes; pad non-periodic axes so they never wrap
    y = x - lo
    span = np.ptp(x, axis=0) + 1.0
    boxsize = np.where(per, L, 3.0 * (np.abs(y).max(axis=0) + span) + 4 * cut_max)
    y = np.where(per, wrap_into_cell(y, L), y - y.min(axis=0) * (~per))
    cls = _radius_classes(r)
    labels = np.unique(cls)
    members = [np.flatnonzero(cls == c) for c in labels]
    trees = [cKDTree(y[m], boxsize=boxsize) for m in members]
    rcls = [r[m].max() for m in members]
    out_i, out_j = [], []
    for a in range(len(labels)):
        for b in range(a, len(labels)):
            ra, rb = rcls[a], rcls[b]
            rstar2 = 2 * ra * rb / (ra + rb)
            maxd = ra + rb + max(rel_gap * rstar2, abs_gap)
            if a == b:
                pr = trees[a].query_pairs(maxd, output_type="ndarray")
                ii, jj = members[a][pr[:, 0]], members[a][pr[:, 1]]
            else:
                sdm = trees[a].sparse_distance_matrix(trees[b], maxd, output_type="ndarray")
                ii, jj = members[a][sdm["i"]], members[b][sdm["j"]]
            out_i.append(ii)
            out_j.append(jj)
    i = np.concatenate(out_i).astype(np.int64)
    j = np.concatenate(out_j).astype(np.int64)
    swap = i > j
    i[swap], j[swap] = j[swap], i[swap]
    branch = minimum_image(x[j] - x[i], L, per)
    d = np.linalg.norm(branch, axis=1)
    overlap = r[i] + r[j] - d
    rij = 2 * r[i] * r[j] / (r[i] + r[j])
    keep = (-overlap) < np.maximum(rel_gap * rij, abs_gap)
    keep |= overlap > 0
    i, j, branch, overlap = i[keep], j[keep], branch[keep], overlap[keep]
    # canonical order (by i, then j), so contact lists from any source compare row by row
    order = np.argsort(i * np.int64(n) + j, kind="stable")
    return i[order], j[order], branch[order], overlap[order]


#: Overlaps up to this many units of round-off of the centre distance are touching,
#: not contact: the centres of a lattice at spacing r_i + r_j carry round-off that
#: made contacts of a random share of its pairs.
TOUCH_ULPS = 16


def round_off_overlap(positions, radii, i, j):
    """Round-off of r_i + r_j - d for pairs (i, j): TOUCH_ULPS machine epsilons of the
    largest of |x_i|, |x_j| (infinity norm) and r_i + r_j, in m.

    An overlap at or below it is indistinguishable from zero: the spheres touch.
    DEM overlaps (1e-5 of the radius and more) are far above it.
    """
    x = np.abs(np.asarray(positions, float))
    r = np.asarray(radii, float)
    scale = np.maximum(np.maximum(x[i].max(axis=1), x[j].max(axis=1)), r[i] + r[j])
    return TOUCH_ULPS * np.finfo(float).eps * scale


def contacts_from_geometry(positions, radii, box_lo, box_hi, periodic):
    """Overlapping pairs as a :class:`~pyetc.packing.Contacts` list.

    A pair is a contact when its overlap exceeds its round-off
    (:func:`round_off_overlap`).  (Coincident centres, or one sphere inside
    another, are listed too; :meth:`pyetc.packing.Packing.validate` refuses them.)
    """
    from .packing import Contacts

    r = np.asarray(radii, float)
    i, j, b, ov = find_pairs(positions, r, box_lo, box_hi, periodic)
    m = ov > round_off_overlap(positions, r, i, j)
    return Contacts(i[m], j[m], ov[m], b[m])
