"""A small dense random packing of overlapping spheres made without a DEM engine.

The default of ``pyetc validate random`` when no packing file is given (the
DEM packing of the validation is ``tests/data/fem/rubber40.h5``).  Its contacts
are larger than the DEM packings' (median a_g/r = 0.25 and overlaps up to 0.2 r,
where the most loaded contact of an R_D 4 packing at 10 kPa indents about 6 % of
the bead radius), so its voxel reference is cheaper.  N spheres are
placed at random in a periodic cube whose size gives a chosen *nominal* solid
fraction phi_n = N (4/3) pi r^3 / V above random close packing (about 0.64),
and the harmonic overlap energy E = sum_c delta_c^2 / 2 is minimised
(L-BFGS, analytic gradient).  At phi_n > 0.64 the minimum is a jammed state
with E > 0, i.e. an overlapping, force-balanced packing like a DEM packing
under an isotropic pressure with linear springs.  Radii may be polydisperse
(uniform in [r (1 - w), r (1 + w)]).  The result is a :class:`pyetc.packing.Packing`
with contacts from the geometry.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import minimize
from scipy.spatial import cKDTree

from ..packing import Contacts, Packing


def _pairs(x, radii, L):
    tree = cKDTree(np.mod(x, L), boxsize=L)
    pairs = tree.query_pairs(2.0 * radii.max(), output_type="ndarray")
    if pairs.size == 0:
        return pairs.reshape(0, 2), np.zeros((0, 3)), np.zeros(0)
    d = x[pairs[:, 1]] - x[pairs[:, 0]]
    d -= L * np.round(d / L)
    dist = np.linalg.norm(d, axis=1)
    overlap = radii[pairs[:, 0]] + radii[pairs[:, 1]] - dist
    return pairs, d, overlap


def relaxed_packing(n=20, *, phi_nominal=0.70, radius=1e-3, polydispersity=0.0, seed=1,
                    conductivity=1.0):
    """Soft-sphere relaxed periodic packing.

    Parameters
    ----------
    n : int
        Number of spheres.
    phi_nominal : float
        N (4/3) pi <r^3> / V; above about 0.64 the packing jams with overlaps.
    radius : float
        Mean radius r, m.
    polydispersity : float
        Half-width w of the uniform radius distribution relative to r.
    seed : int
        Random seed (the packing is reproducible).
    conductivity : float
        Conductivity stored in the single material record, W/(m K).

    Returns
    -------
    Packing
        Periodic box, contacts (overlap > 0) with minimum-image branch vectors;
        ``attrs`` records the generator and its parameters.
    """
    rng = np.random.default_rng(seed)
    radii = radius * (1.0 + polydispersity * rng.uniform(-1.0, 1.0, n))
    L = (np.sum(4.0 / 3.0 * math.pi * radii ** 3) / phi_nominal) ** (1.0 / 3.0)
    x0 = rng.uniform(0.0, L, (n, 3))

    def energy(flat):
        x = flat.reshape(n, 3)
        pairs, d, ov = _pairs(x, radii, L)
        m = ov > 0
        pairs, d, ov = pairs[m], d[m], ov[m]
        e = 0.5 * np.sum(ov ** 2)
        dist = radii[pairs[:, 0]] + radii[pairs[:, 1]] - ov
        f = (ov / dist)[:, None] * d          # dE/dx_j = -ov * unit(d)
        grad = np.zeros((n, 3))
        np.add.at(grad, pairs[:, 0], f)
        np.add.at(grad, pairs[:, 1], -f)
        return e / radius ** 2, grad.ravel() / radius ** 2

    res = minimize(energy, x0.ravel(), jac=True, method="L-BFGS-B",
                   options={"maxiter": 20000, "gtol": 1e-12, "ftol": 1e-15})
    x = np.mod(res.x.reshape(n, 3), L)
    pairs, d, ov = _pairs(x, radii, L)
    m = ov > 0
    contacts = Contacts(pairs[m, 0], pairs[m, 1], ov[m], d[m])
    return Packing(
        positions=x, radii=radii, material=np.zeros(n, np.int32),
        materials=[("solid", {"conductivity": conductivity})],
        box_lo=np.zeros(3), box_hi=np.full(3, L), periodic=True, contacts=contacts,
        attrs={"engine": "pyetc.fem.random_packing (harmonic soft-sphere energy minimisation)",
               "seed": seed, "phi_nominal": phi_nominal, "polydispersity": polydispersity,
               "residual_energy": float(res.fun), "optimizer_message": str(res.message)})
