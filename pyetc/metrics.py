"""Microstructure metrics of a packing (docs/network.md, section "Metrics").

Coordination per material pair (direct contacts, and within the effective
zone), contact-normal fabric tensor and its deviator, contact-angle
distribution, porosity, conductive volume fraction V = (1 - n) F, and the
spanning cluster of the conducting phase.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse.csgraph import connected_components
import scipy.sparse as sp

from .errors import ConfigError, PackingError
from .etc import BAND, boundary_sets
from .neighbors import find_pairs


def pair_coordination(material, i, j, n_materials):
    """Mean number of partners of material b per particle of material a, (M, M).

    Z_ab = (number of a-b edge ends on a particles) / (number of a particles).
    The total coordination of material a is the row sum. The row of a material with
    no particles is NaN, undefined (it read 0: a glass Z of 0 at F = 0, where there is
    no glass), as the table's r_<m> of such a material is.
    """
    counts = np.bincount(material, minlength=n_materials).astype(float)
    z = np.zeros((n_materials, n_materials))
    np.add.at(z, (material[i], material[j]), 1.0)
    np.add.at(z, (material[j], material[i]), 1.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(counts[:, None] > 0, z / np.where(counts[:, None] > 0, counts[:, None], 1),
                        np.nan)


def fabric_tensor(branch):
    """Contact-normal fabric tensor F = <n n> (trace 1) and its deviator norm.

    The deviator norm sqrt(3/2 F':F') / tr F is 0 for an isotropic fabric.
    """
    b = np.asarray(branch, float)
    if b.shape[0] == 0:
        return np.full((3, 3), np.nan), float("nan")
    nrm = b / np.linalg.norm(b, axis=1)[:, None]
    F = nrm.T @ nrm / nrm.shape[0]
    dev = F - np.eye(3) * np.trace(F) / 3
    return F, float(np.sqrt(1.5 * np.sum(dev * dev)))


def contact_stress(branch, force, volume):
    """Stress of contact forces over a volume, Pa, compression positive (3, 3).

    sigma_ab = -(1/V) sum_c l_a f_b for a <= b, with l the branch vector from
    particle i to j and f the force on i (docs/packing-format.md, "Contacts from a
    LIGGGHTS contacts dump", eq. S1); the components below the diagonal mirror those
    above it, as LIGGGHTS' ``compute pressure`` reports its virial (xy = sum l_x f_y).
    A repulsive contact has f along -l, so its share of the trace is positive.

    Parameters
    ----------
    branch, force : (C, 3) arrays
        m and N.
    volume : float
        m^3.
    """
    s = -np.asarray(branch, float).T @ np.asarray(force, float) / float(volume)
    upper = np.triu(s)
    return upper + np.triu(s, 1).T


def contact_angle_histogram(branch, axis=2, bins=18):
    """Histogram of contact polar angles from ``axis`` against the isotropic expectation.

    For isotropic normals |cos theta| is uniform on [0, 1], so the expected
    count per bin of theta in [0, pi/2] is proportional to the difference of cos.

    Returns
    -------
    edges : (bins+1,) angles in rad, counts : (bins,), expected : (bins,)
    """
    b = np.asarray(branch, float)
    nrm = b / np.linalg.norm(b, axis=1)[:, None]
    theta = np.arccos(np.clip(np.abs(nrm[:, axis]), 0, 1))
    edges = np.linspace(0, np.pi / 2, bins + 1)
    counts, _ = np.histogram(theta, edges)
    expected = len(theta) * (np.cos(edges[:-1]) - np.cos(edges[1:]))
    return edges, counts, expected


def spanning_cluster(packing, conducting, axis=2, i=None, j=None, band=None):
    """Largest cluster of conducting particles in direct contact and whether it spans.

    Parameters
    ----------
    packing : Packing
    conducting : (N,) bool
        Mask of conducting particles.
    axis : int
        Axis along which spanning is tested, between the walls' boundary sets
        (:func:`pyetc.etc.boundary_sets`: centres within ``band`` own radii of a face),
        so that a cluster spans exactly when the walls find a conducting path.
    band : float, optional
        The walls' boundary band in own radii (default :data:`pyetc.etc.BAND`).

    Returns
    -------
    dict
        ``largest`` (particle count), ``spanning`` (bool), ``spanning_size``
        (particles in clusters joining both boundaries).
    """
    if i is None:
        c = packing.contacts
        i, j = c.i[c.overlap > 0], c.j[c.overlap > 0]
    n = packing.n_particles
    m = conducting[i] & conducting[j]
    # the wrap test and the boundary bands read coordinates in the cell (an engine or
    # a hand-made file may give unwrapped centres, which found no spanning cluster)
    pos = packing.wrapped_positions()
    x = pos[:, axis]
    L = packing.box_lengths[axis]
    bvec = packing.minimum_image(pos[j[m]] - pos[i[m]])
    # do not let contacts wrapping across the test axis join the boundaries
    wrap = np.abs((x[j[m]] - x[i[m]]) - bvec[:, axis]) > 0.5 * L
    ii, jj = i[m][~wrap], j[m][~wrap]
    adj = sp.coo_matrix((np.ones(ii.size), (ii, jj)), shape=(n, n)).tocsr()
    ncomp, lab = connected_components(adj, directed=False)
    lab = np.where(conducting, lab, -1)
    sizes = np.bincount(lab[lab >= 0], minlength=ncomp)
    bottom, top = boundary_sets(pos, packing.radii, packing.box_lo, packing.box_hi, axis,
                                BAND if band is None else band)
    bottom &= conducting
    top &= conducting
    hb = np.zeros(ncomp, bool)
    ht = np.zeros(ncomp, bool)
    hb[lab[bottom]] = True
    ht[lab[top]] = True
    span = hb & ht
    return {"largest": int(sizes.max()) if sizes.size else 0,
            "spanning": bool(span.any()),
            "spanning_size": int(sizes[span].sum()),
            "n_conducting": int(conducting.sum())}


def packing_metrics(packing, *, epsilon=0.5, conductive=None, axis="z", band=None):
    """All scalar metrics of a packing as a JSON-friendly dict.

    Parameters
    ----------
    packing : Packing
    epsilon : float
        Effective-zone cutoff (fraction of R_ij) for the near-contact coordination.
    conductive : str, optional
        Name of the conducting material (default: the packing's ``conductive_material``
        attribute, which a scene records, else the highest ``conductivity`` among the
        materials present).
    axis : {'x', 'y', 'z'}
        Axis along which the conducting cluster must span (``spanning_cluster``): the
        heat-flow axis of the walls (``pyetc etc --axis``).
    band : float, optional
        The walls' boundary band for the same test (``pyetc etc --band``; default
        :data:`pyetc.etc.BAND`).

    Notes
    -----
    In a periodic cell too small for the effective zone under the minimum-image
    convention, ``coordination_zone`` and the ``Zzone_*`` entries are None and
    ``coordination_zone_note`` says why.
    """
    names = packing.material_names
    nm = len(names)
    k = packing.material_property("conductivity")
    # among the materials the packing holds: a listed but unused better conductor
    # made V = 0 and "no spanning cluster" of a glass packing
    present = np.bincount(packing.material, minlength=nm) > 0
    if conductive and conductive not in names:
        raise ConfigError(f"not a material of the packing ({', '.join(names)})",
                          field="conductive", value=conductive)
    if not conductive and packing.attrs.get("conductive_material") in names:
        # the scene's own (a sweep's F = 0 packing holds none of it)
        conductive = packing.attrs["conductive_material"]
    # named: a sweep's conductive material, absent at F = 0 (the best conductor present
    # was then rubber, and F and V came out as those of rubber)
    cmat = names.index(conductive) if conductive else int(
        np.nanargmax(np.where(present & np.isfinite(k), k, -np.inf)))
    c = packing.contacts
    touch = c.overlap > 0
    ci, cj = c.i[touch], c.j[touch]
    z_direct = pair_coordination(packing.material, ci, cj, nm)
    try:
        i, j, b, ov = find_pairs(packing.positions, packing.radii, packing.box_lo,
                                 packing.box_hi, packing.periodic, rel_gap=epsilon)
        z_zone, zone_note = pair_coordination(packing.material, i, j, nm), None
        zone_mean = 2 * i.size / packing.n_particles
    except PackingError as exc:
        # a periodic cell only a few large spheres wide cannot hold the effective zone
        # under the minimum-image convention; the other metrics do not need it
        z_zone, zone_note, zone_mean = None, str(exc), None
    F, dev = fabric_tensor(c.branch[touch])
    vol = 4 / 3 * np.pi * packing.radii ** 3
    frac = float(vol[packing.material == cmat].sum() / vol.sum())
    n = packing.porosity()
    if axis not in ("x", "y", "z"):
        raise ConfigError("axis must be x, y or z", field="axis", value=axis)
    # along the heat axis: it was always z, so --axis x reported a bed conducting along
    # x as not spanning
    band = BAND if band is None else float(band)
    span = dict(spanning_cluster(packing, packing.material == cmat, axis="xyz".index(axis),
                                 i=ci, j=cj, band=band), axis=axis, band=band)
    counts = np.bincount(packing.material, minlength=nm)
    out = {
        "n_particles": packing.n_particles,
        "n_contacts": int(touch.sum()),
        "porosity": n,
        "solid_fraction": 1 - n,
        "coordination": packing.coordination(),
        "coordination_zone": zone_mean,
        # the effective zone's cutoff (docs/network.md), recorded with the count it gave:
        # a law without near contacts still passes its epsilon to the metrics
        "coordination_zone_epsilon": float(epsilon),
        "conductive_material": names[cmat],
        "conductive_fraction": frac,
        "conductive_volume_fraction": (1 - n) * frac,
        "fabric": F.tolist(),
        "fabric_deviator": dev,
        # what C isotropic normals give by sampling alone, in root mean square:
        # sqrt(3/2) sqrt(2/(3C)) = 1/sqrt(C) (the |F - I/3| of pyetc predict, eq. 24, is
        # this norm over sqrt(3/2); the mean is 0.95 of it)
        "fabric_deviator_isotropic": float(1 / np.sqrt(touch.sum())) if touch.any() else None,
        "rattlers": int(np.sum(np.bincount(np.concatenate([ci, cj]), minlength=packing.n_particles) == 0)),
        "spanning_cluster": span,
        "counts": {names[a]: int(counts[a]) for a in range(nm)},
    }
    for a in range(nm):
        for bb in range(nm):
            out[f"Z_{names[a]}_{names[bb]}"] = float(z_direct[a, bb])
            out[f"Zzone_{names[a]}_{names[bb]}"] = None if z_zone is None else float(z_zone[a, bb])
    if zone_note:
        out["coordination_zone_note"] = zone_note
    return out
