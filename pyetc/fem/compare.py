"""Network and parallel-column values for the continuum-reference geometries.

The pair laws are re-implemented here as small local functions (solid-only,
insulated pores) so that the validation does not depend on the network code
while it is being written; they follow docs/physics.md section 2 and should be
unified with :mod:`pyetc.laws` (same formulas, different names).

Laws compared (``a`` is a contact radius, k_h = 2 k_i k_j/(k_i + k_j)):

``bob``
    H = 2 k_h a (Batchelor & O'Brien small-contact limit), with a the exact
    lens radius a_g (``bob(a_g)``) or the Hertz radius a_H = sqrt(R* delta)
    at the same overlap (``bob(a_H)``).
``yun-evans``, solid-only (vacuum) limit
    H = (1/C_i + 1/C_c + 1/C_j)^-1 with C_n = pi k_n (chi R_ij)^2 / r_n and the
    overlapping-contact core C_c in its k_f -> 0 limit, C_c = 2 k_h a_g (the
    b >= 100 branch of the Batchelor-O'Brien core tends to this).
``liggghts``
    H = 4 k_i k_j/(k_i + k_j) sqrt(pi a_g^2) = sqrt(pi) * bob(a_g).
parallel column (docs/physics.md section 4, item 6, monodisperse, isotropic)
    lambda = sqrt(c) phi Z k sqrt(eps)/pi, eps = delta/(2 r), with the nominal
    solid fraction phi = N (4/3) pi r^3 / V, c = 2 (lens radius) or 1 (Hertz).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.sparse.linalg import spsolve

from ..errors import ModelError

#: chi values of the Yun-Evans law shown in the tables (Lee et al. 2015
#: calibrated 0.85, 0.75 and 0.50 for their material pairs).
CHI_VALUES = (0.5, 0.75, 0.85, 1.0)


# ------------------------------------------------------------------ geometry
def hertz_radius(ri, rj, overlap):
    """a_H = sqrt(R* delta), m."""
    return np.sqrt(ri * rj / (ri + rj) * np.maximum(overlap, 0.0))


def lens_radius(ri, rj, d):
    """Exact radius of the intersection circle of two spheres at centre distance d, m."""
    num = ((ri + rj) ** 2 - d ** 2) * (d ** 2 - (ri - rj) ** 2)
    return np.sqrt(np.maximum(num, 0.0) / (4.0 * d ** 2))


# ----------------------------------------------------------------------- laws
def bob_conductance(a, ki, kj):
    """Batchelor & O'Brien limit H = 4 k_i k_j a/(k_i + k_j), W/K."""
    return 4.0 * ki * kj * a / (ki + kj)


def liggghts_conductance(a_lens, ki, kj):
    """LIGGGHTS fix heat/gran/conduction: H = 4 k_i k_j/(k_i + k_j) sqrt(pi a_lens^2), W/K."""
    return 4.0 * ki * kj / (ki + kj) * np.sqrt(math.pi * a_lens ** 2)


def yun_evans_solid_conductance(ri, rj, ki, kj, a, chi):
    """Yun & Evans series law in the solid-only (k_f -> 0) limit, W/K.

    H = (1/C_i + 1/C_c + 1/C_j)^-1, C_n = pi k_n (chi R_ij)^2 / r_n,
    C_c = 2 k_h a, R_ij = 2 r_i r_j/(r_i + r_j).
    """
    rij = 2.0 * ri * rj / (ri + rj)
    ci = math.pi * ki * (chi * rij) ** 2 / ri
    cj = math.pi * kj * (chi * rij) ** 2 / rj
    cc = bob_conductance(a, ki, kj)
    return 1.0 / (1.0 / ci + 1.0 / cc + 1.0 / cj)


def fit_chi(H_ref, r, k, a):
    """chi that makes the solid-only Yun-Evans law reproduce H_ref (identical spheres).

    1/H_ref = 1/(2 k a) + 2/(pi k chi^2 r), so
    chi = sqrt(2 / (pi k r (1/H_ref - 1/(2 k a)))).

    Returns
    -------
    float or None
        None when H_ref >= 2 k a: no in-particle resistance can raise the
        series conductance above the core, so no chi exists.
    """
    extra = 1.0 / H_ref - 1.0 / (2.0 * k * a)
    if extra <= 0:
        return None
    return math.sqrt(2.0 / (math.pi * k * r * extra))


def fit_bulk_resistance(a_over_r, H_over_bob):
    """Fit the in-sphere (bulk) resistance of the chain reference.

    With identical spheres, the FEM link resistance minus the contact core,
    scaled by k r, is fitted as
    ``k r (1/H - 1/(2 k a)) = A ln(r/a) + B + C (a/r) + D (a/r)^2``
    (least squares, A free so that the Holm/point-source value 1/(2 pi) is a
    check, not an input).

    Returns
    -------
    coeffs : (4,) array
        A, B, C, D.
    max_rel_error : float
        Largest relative error of H reproduced from the fit.
    """
    x = np.asarray(a_over_r, float)
    h = np.asarray(H_over_bob, float)
    y = (1.0 / h - 1.0) / (2.0 * x)       # k r (1/H - 1/(2ka)) with H = h 2 k a
    M = np.column_stack([np.log(1.0 / x), np.ones_like(x), x, x ** 2])
    coeffs, *_ = np.linalg.lstsq(M, y, rcond=None)
    h_fit = 1.0 / (1.0 + 2.0 * x * (M @ coeffs))
    return coeffs, float(np.max(np.abs(h_fit / h - 1.0)))


def chi_from_bulk_fit(a_over_r, coeffs):
    """Yun-Evans chi equivalent to the fitted bulk resistance: sqrt(2 / (pi R~))."""
    x = np.asarray(a_over_r, float)
    R = coeffs[0] * np.log(1.0 / x) + coeffs[1] + coeffs[2] * x + coeffs[3] * x ** 2
    return np.sqrt(2.0 / (math.pi * R))


def parallel_column(phi, Z, k, eps, c=2.0):
    """Monodisperse isotropic parallel-column ETC sqrt(c) phi Z k sqrt(eps)/pi, W/(m K)."""
    if eps < 0:
        raise ModelError(f"compressive strain must be >= 0, got {eps!r}")
    return math.sqrt(c) * phi * Z * k * math.sqrt(eps) / math.pi


def link_laws(r, k, a_lens, overlap, chis=CHI_VALUES):
    """Link conductance of every compared law for two identical spheres, W/K.

    Returns
    -------
    dict
        law label -> H.
    """
    aH = float(hertz_radius(r, r, overlap))
    out = {"bob(a_g)": bob_conductance(a_lens, k, k),
           "bob(a_H)": bob_conductance(aH, k, k),
           "liggghts": float(liggghts_conductance(a_lens, k, k))}
    for chi in chis:
        out[f"yun-evans chi={chi:g}"] = yun_evans_solid_conductance(r, r, k, k, a_lens, chi)
    return out


def compare_rows(reference, predictions):
    """Rows (label, value, relative error vs reference) sorted as given."""
    return [{"model": lab, "value": float(v), "rel_error": float(v / reference - 1.0)}
            for lab, v in predictions.items()]


# ------------------------------------------------------------ periodic network
def periodic_network_keff(n, i, j, branch, H, volume, axis=2):
    """ETC of a periodic conductance network along one axis, W/(m K).

    T_n = -g x_n,axis + t_n with t periodic; node balance
    sum_j H_ij (t_i - t_j + g l_ij) = 0, and
    k = (1/(g V)) sum_c Q_c l_c  with Q_c = H_c (t_i - t_j + g l_c)
    (docs/physics.md section 3).  Floating clusters are pinned (their
    right-hand side sums to zero, so the pin is exact) and carry no heat.

    Parameters
    ----------
    n : int
        Number of nodes.
    i, j : (C,) int arrays
        Edge end nodes.
    branch : (C, 3) array
        Minimum-image vector from i to j, m.
    H : (C,) array
        Edge conductances, W/K.
    volume : float
        Cell volume, m^3.
    axis : int
        Axis of the applied gradient.
    """
    i = np.asarray(i)
    j = np.asarray(j)
    H = np.asarray(H, float)
    lz = np.asarray(branch, float)[:, axis]
    if i.size == 0:
        return 0.0
    g = 1.0
    L = sp.coo_matrix((np.concatenate([-H, -H, H, H]),
                       (np.concatenate([i, j, i, j]), np.concatenate([j, i, i, j]))),
                      shape=(n, n)).tocsr()
    b = -g * (np.bincount(i, H * lz, n) - np.bincount(j, H * lz, n))
    ncomp, lab = connected_components(L, directed=False)
    first = np.full(ncomp, -1)
    first[lab[::-1]] = np.arange(n)[::-1]
    L = L + sp.csr_matrix((np.ones(ncomp), (first, first)), shape=(n, n))
    t = spsolve(L.tocsc(), b)
    Q = H * (t[i] - t[j] + g * lz)
    return float(np.sum(Q * lz) / (g * volume))


def fit_chi_network(n, i, j, branch, ri, rj, k, a, volume, k_ref, axis=2, bracket=(0.05, 50.0)):
    """chi of the solid-only Yun-Evans law that makes a periodic network reproduce k_ref.

    The network ETC increases monotonically with chi (every edge does), so a
    bracketing root search is safe.  Returns None when k_ref lies outside the
    range the bracket reaches (e.g. above the chi -> infinity, i.e. ``bob``,
    value).
    """
    from scipy.optimize import brentq

    def resid(chi):
        H = yun_evans_solid_conductance(ri, rj, k, k, a, chi)
        return periodic_network_keff(n, i, j, branch, H, volume, axis) - k_ref

    lo, hi = resid(bracket[0]), resid(bracket[1])
    if lo > 0 or hi < 0:
        return None
    return float(brentq(resid, *bracket, xtol=1e-6))


def affine_keff(branch, H, volume, axis=2):
    """Affine (parallel-column, item 3) estimate (1/V) sum_c H_c l_c,axis^2, W/(m K)."""
    lz = np.asarray(branch, float)[:, axis]
    return float(np.sum(np.asarray(H, float) * lz ** 2) / volume)
