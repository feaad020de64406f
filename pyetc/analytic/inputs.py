"""Inputs of the analytic models measured on a packing.

Solid fraction, coordination per material pair, radius moments, the
compressive-strain estimate, the fabric tensor and contact-angle histograms
(for a rose diagram).  Definitions: ``docs/parallel-column.md`` section
"Inputs measured from a packing" (eqs. 21-24).  Only touching contacts
(overlap > 0) count.
"""

from __future__ import annotations

import numpy as np

from ..errors import ModelError
from . import parallel_column as pc


def _touching(packing):
    c = packing.contacts
    return c.subset(c.overlap > 0)


def solid_fraction(packing):
    """Solid fraction phi = 1 - porosity (lens overlaps subtracted; Packing.porosity)."""
    return 1.0 - packing.porosity()


def number_fractions(packing):
    """Number fraction x_a of each material (in packing.materials order)."""
    m = len(packing.materials)
    n = np.bincount(packing.material, minlength=m).astype(float)
    if n.sum() == 0:
        raise ModelError("the packing has no particles")
    return n / n.sum()


def volume_fractions(packing):
    """Solid-volume fraction of each material, sum_a v_a = 1 (no overlap correction)."""
    m = len(packing.materials)
    v = np.bincount(packing.material, weights=packing.radii ** 3, minlength=m)
    return v / v.sum()


def coordination_matrix(packing):
    """Z_ab = mean number of touching b-neighbours of an a particle (eq. 21).

    sum_b x_a Z_ab over a, b is the mean coordination Z = 2C/N; x_a Z_ab is
    symmetric.  Rows of materials without particles are 0.
    """
    m = len(packing.materials)
    c = _touching(packing)
    ma, mb = packing.material[c.i], packing.material[c.j]
    counts = np.zeros((m, m))
    np.add.at(counts, (ma, mb), 1.0)
    np.add.at(counts, (mb, ma), 1.0)
    # counts[a, b]: contact ends of a-particles touching b-particles
    # (a same-material contact gives two ends)
    n = np.bincount(packing.material, minlength=m).astype(float)
    with np.errstate(divide="ignore", invalid="ignore"):
        Z = np.where(n[:, None] > 0, counts / np.where(n > 0, n, 1.0)[:, None], 0.0)
    return Z


def pair_fractions(packing):
    """Ordered pair probabilities p_ab = (a-b contact ends)/(2C), summing to 1 (eq. 14c)."""
    Z = coordination_matrix(packing)
    x = number_fractions(packing)
    w = x[:, None] * Z
    s = w.sum()
    return w / s if s > 0 else w


def radius_moments(packing, orders=(1, 2, 3, 4.5, 2.5, 3.5), material=None):
    """Number-weighted moments M_n = <r^n> of the packing's radii (eq. 13c), m^n.

    Parameters
    ----------
    orders : sequence of float
    material : str or int, optional
        Restrict to one material.

    Returns
    -------
    dict order -> M_n
    """
    r = packing.radii
    if material is not None:
        idx = packing.material_index(material) if isinstance(material, str) else int(material)
        r = r[packing.material == idx]
    if r.size == 0:
        raise ModelError(f"no particles of material {material!r}")
    return {float(n): float(np.mean(r ** n)) for n in orders}


def size_distributions(packing):
    """One empirical :class:`~pyetc.analytic.parallel_column.SizeDistribution` per material.

    Each is discrete over the distinct radii of that material (rounded to 1e-12 m).
    """
    out = []
    for idx, (name, _) in enumerate(packing.materials):
        r = packing.radii[packing.material == idx]
        if r.size == 0:
            out.append(pc.discrete([1.0]))          # placeholder, never weighted (x_a = 0)
            continue
        u, cnt = np.unique(np.round(r, 12), return_counts=True)
        out.append(pc.discrete(u, cnt / cnt.sum()))
    return out


def strain_estimate(packing, method="mean"):
    """Effective isotropic compressive strain from the overlaps (eq. 22).

    Under affine kinematics delta_c/(r_i + r_j) = n.eps.n, so for isotropic
    strain every contact gives eps.

    Parameters
    ----------
    method : {"mean", "sqrt-mean"}
        ``mean``: eps = <delta/(r_i + r_j)>_c (the spec's estimate);
        ``sqrt-mean``: eps = <sqrt(delta/(r_i + r_j))>_c^2, the value for which
        the closed form reproduces the mean Hertz contact radius of the packing
        (a ~ sqrt(eps), so by Jensen ``mean`` overestimates the ETC when the
        overlaps scatter).

    Returns
    -------
    float
    """
    c = _touching(packing)
    if len(c) == 0:
        raise ModelError("the packing has no touching contacts; no strain estimate")
    y = c.overlap / (packing.radii[c.i] + packing.radii[c.j])
    if method == "mean":
        return float(np.mean(y))
    if method == "sqrt-mean":
        return float(np.mean(np.sqrt(y)) ** 2)
    raise ModelError(f"unknown strain estimate {method!r}; choose mean or sqrt-mean")


def strain_tensor_estimate(packing):
    """Least-squares strain tensor with n_c.eps.n_c = delta_c/(r_i + r_j) (eq. 23).

    Returns
    -------
    ndarray (3, 3)
    """
    c = _touching(packing)
    if len(c) < 6:
        raise ModelError(f"need at least 6 touching contacts for a strain tensor (got {len(c)})")
    n = c.branch / np.linalg.norm(c.branch, axis=1)[:, None]
    y = c.overlap / (packing.radii[c.i] + packing.radii[c.j])
    X = np.column_stack([n[:, 0] ** 2, n[:, 1] ** 2, n[:, 2] ** 2,
                         2 * n[:, 1] * n[:, 2], 2 * n[:, 0] * n[:, 2], 2 * n[:, 0] * n[:, 1]])
    e, *_ = np.linalg.lstsq(X, y, rcond=None)
    return np.array([[e[0], e[5], e[4]], [e[5], e[1], e[3]], [e[4], e[3], e[2]]])


def contact_normals(packing):
    """Unit contact normals (C, 3) of the touching contacts."""
    c = _touching(packing)
    if len(c) == 0:
        return np.zeros((0, 3))
    return c.branch / np.linalg.norm(c.branch, axis=1)[:, None]


def fabric_tensor(normals):
    """Fabric tensor F = <n n> (eq. 24); I/3 for an isotropic fabric.

    Parameters
    ----------
    normals : (C, 3) array or Packing
    """
    n = contact_normals(normals) if hasattr(normals, "contacts") else np.asarray(normals, float)
    if n.shape[0] == 0:
        raise ModelError("no contacts: fabric tensor undefined")
    return np.einsum("ca,cb->ab", n, n) / n.shape[0]


def fabric_anisotropy(normals):
    """Deviator norm |F - I/3| (Frobenius) and its isotropic sampling value sqrt(2/(3C)) (eq. 24).

    For C independent isotropic unit vectors E|F - I/3|^2 = (1 - 1/3)/C, so
    ``isotropic_expectation`` is the norm's root mean square. Its mean is 0.9515 of
    that (a chi with the deviator's 5 degrees of freedom, over sqrt(5)): an isotropic
    packing gives a ``ratio`` of about 0.95, and 1 in root mean square.

    Returns
    -------
    dict with ``deviator_norm``, ``isotropic_expectation``, ``ratio``, ``n``
    """
    n = contact_normals(normals) if hasattr(normals, "contacts") else np.asarray(normals, float)
    F = fabric_tensor(n)
    dev = float(np.linalg.norm(F - np.eye(3) / 3.0))
    expect = float(np.sqrt(2.0 / (3.0 * n.shape[0])))
    return {"deviator_norm": dev, "isotropic_expectation": expect, "ratio": dev / expect,
            "n": int(n.shape[0])}


def contact_angle_histogram(normals, bins=18, plane=(0, 2)):
    """Histogram of contact orientations in a plane vs the isotropic expectation (rose diagram).

    The angle is that of the normal projected on ``plane`` (axes (u, v)),
    alpha = atan2(n_v, n_u) folded to [0, pi) (n and -n are one contact).  For
    isotropic normals the projection is isotropic in the plane, so the expected
    count is uniform: C/bins.  Also returned: the polar angle to the plane's
    normal axis folded to [0, pi/2], with expectation C (cos t_lo - cos t_hi).

    Returns
    -------
    dict of arrays: ``edges``, ``counts``, ``expected``, ``polar_edges``,
    ``polar_counts``, ``polar_expected``, ``chi2`` (Pearson, in-plane), ``dof``
    """
    n = contact_normals(normals) if hasattr(normals, "contacts") else np.asarray(normals, float)
    u, v = plane
    w = 3 - u - v
    C = n.shape[0]
    alpha = np.mod(np.arctan2(n[:, v], n[:, u]), np.pi)
    edges = np.linspace(0, np.pi, bins + 1)
    counts, _ = np.histogram(alpha, edges)
    expected = np.full(bins, C / bins)
    tpol = np.arccos(np.clip(np.abs(n[:, w]), 0, 1))
    pedges = np.linspace(0, 0.5 * np.pi, bins + 1)
    pcounts, _ = np.histogram(tpol, pedges)
    pexp = C * (np.cos(pedges[:-1]) - np.cos(pedges[1:]))
    with np.errstate(divide="ignore", invalid="ignore"):
        chi2 = float(np.sum((counts - expected) ** 2 / expected)) if C else float("nan")
    return {"edges": edges, "counts": counts, "expected": expected, "polar_edges": pedges,
            "polar_counts": pcounts, "polar_expected": pexp, "chi2": chi2, "dof": bins - 1}


def rose_figure(hist, path=None, title="contact orientations"):
    """Matplotlib rose diagram of :func:`contact_angle_histogram` (Agg backend).

    Bars are mirrored to the full circle; the isotropic expectation is a dashed
    circle.  Saves to ``path`` when given; returns the figure.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    edges, counts, exp = hist["edges"], hist["counts"], hist["expected"]
    width = np.diff(edges)
    fig = plt.figure(figsize=(4, 4))
    ax = fig.add_subplot(projection="polar")
    for off in (0.0, np.pi):
        ax.bar(edges[:-1] + off, counts, width=width, align="edge", alpha=0.7,
               edgecolor="k", color="C0")
    th = np.linspace(0, 2 * np.pi, 200)
    ax.plot(th, np.full_like(th, exp.mean()), "k--", lw=1, label="isotropic")
    ax.set_title(title)
    ax.legend(loc="lower right", fontsize=7)
    if path is not None:
        fig.savefig(path, dpi=120, bbox_inches="tight")
    return fig


def measure(packing, *, strain_method="mean"):
    """All model inputs of a packing as a JSON-friendly dict (used by ``pyetc predict``)."""
    names = packing.material_names
    out = {"materials": names,
           "n_particles": packing.n_particles,
           "n_contacts": int(np.sum(packing.contacts.overlap > 0)),
           "solid_fraction": solid_fraction(packing),
           "coordination": packing.coordination(),
           "coordination_matrix": coordination_matrix(packing).tolist(),
           "pair_fractions": pair_fractions(packing).tolist(),
           "number_fractions": number_fractions(packing).tolist(),
           "volume_fractions": volume_fractions(packing).tolist(),
           "radius_moments": {str(k): v for k, v in radius_moments(packing).items()},
           "mean_radius": {n: float(np.mean(packing.radii[packing.material == i]))
                           if np.any(packing.material == i) else None
                           for i, n in enumerate(names)}}
    if out["n_contacts"]:
        out["strain"] = strain_estimate(packing, strain_method)
        out["strain_method"] = strain_method
        out["strain_tensor"] = strain_tensor_estimate(packing).tolist() \
            if out["n_contacts"] >= 6 else None
        out["fabric_tensor"] = fabric_tensor(packing).tolist()
        out["fabric_anisotropy"] = fabric_anisotropy(packing)
    return out
