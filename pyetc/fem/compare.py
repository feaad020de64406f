"""Network and parallel-column values for the continuum-reference geometries.

The validation must measure the code users run, so every pair law, contact
radius, network solve and parallel-column expression here is a call into
:mod:`pyetc.laws`, :mod:`pyetc.network`, :mod:`pyetc.etc` and
:mod:`pyetc.analytic.parallel_column`.  What stays local has no counterpart
there: the chi fits of the Yun-Evans law to a continuum value, the fit of the
in-sphere resistance of the chain, and the table helpers.

Laws compared (docs/network.md N4-N9; a is a contact radius,
k_h = 2 k_i k_j/(k_i + k_j); the continuum has insulated pores, so every law
is used in its solid-only form):

``bob(a_g)``, ``bob(a_H)``
    :func:`pyetc.laws.bob`, H = 2 k_h a, with the exact lens radius a_g or the
    Hertz radius a_H = sqrt(R* delta) at the same overlap (``radius='lens'`` /
    ``'hertz'`` of :func:`pyetc.network.build_network`).
``yun-evans chi=X``
    :func:`pyetc.laws.yun_evans` with ``kf=0`` (vacuum) and the lens radius:
    H = (1/C_i + 1/C_c + 1/C_j)^-1 with C_n = pi k_n (chi R_ij)^2 / r_n and
    the k_f -> 0 core C_c = 2 k_h a_g; near-contacts conduct nothing then.
``liggghts``
    :func:`pyetc.laws.liggghts`, H = 2 k_h sqrt(pi a_g^2) = sqrt(pi) bob(a_g).
parallel column
    :func:`pyetc.analytic.parallel_column.etc_monodisperse` for the regular
    geometries, :func:`pyetc.analytic.parallel_column.contact_list_etc` (affine
    sum and series-parallel estimate over the contact list) for packings.
"""

from __future__ import annotations

import math
import time

import numpy as np

from .. import laws
from ..analytic import parallel_column as pc
from ..etc import solve_periodic, solve_walls
from ..network import Network, build_network
from ..packing import Packing

#: chi values of the Yun-Evans law shown in the tables (Lee et al. 2015
#: calibrated 0.85, 0.75 and 0.50 for their material pairs).
CHI_VALUES = (0.5, 0.75, 0.85, 1.0)

def network_variants(chis=CHI_VALUES):
    """Label -> :func:`pyetc.network.build_network` keywords of every compared law.

    Parameters
    ----------
    chis : sequence of float
        Yun-Evans curvature parameters (lens radius, k_f = 0).

    Returns
    -------
    dict
    """
    # fluid_conductivity = 0 is the vacuum limit matching insulated pores; only
    # yun-evans has a fluid term
    out = {"bob(a_g)": {"law": "bob", "radius": "lens"},
           "bob(a_H)": {"law": "bob", "radius": "hertz"},
           "liggghts": {"law": "liggghts"}}
    # near-contacts conduct nothing at k_f = 0, so epsilon = 0 changes no
    # edge; it keeps the pair cutoff at touching, which small periodic cells
    # (under 2.5 (2 + epsilon) radii wide) need for the minimum image
    for chi in chis:
        out[f"yun-evans chi={chi:g}"] = {"law": "yun-evans", "radius": "lens",
                                         "chi": {"*": float(chi)}, "fluid_conductivity": 0.0,
                                         "epsilon": 0.0}
    # what a user gets from ``--law yun-evans`` with k_f = 0 and the Lee et al.
    # rubber chi: the Hertz radius is that law's default
    out["yun-evans(a_H) chi=0.75"] = {"law": "yun-evans", "radius": "hertz",
                                      "chi": {"*": 0.75}, "fluid_conductivity": 0.0,
                                      "epsilon": 0.0}
    return out


# ----------------------------------------------------------- single links
def link_laws(r, k, a_lens, overlap, chis=CHI_VALUES):
    """Link conductance of every compared law for two identical spheres, W/K.

    Parameters
    ----------
    r : float
        Sphere radius, m.
    k : float
        Conductivity, W/(m K).
    a_lens : float
        Lens (contact-disc) radius a_g, m.
    overlap : float
        delta = 2 r - d, m (> 0).
    chis : sequence of float

    Returns
    -------
    dict
        law label -> H.
    """
    return pair_laws(r, r, k, k, a_lens, overlap, chis)


def pair_laws(ri, rj, ki, kj, a_lens, overlap, chis=CHI_VALUES):
    """Link conductance of every compared law for spheres i and j (radii, conductivities), W/K.

    ``a_lens`` is the lens radius a_g and ``overlap`` delta = r_i + r_j - d (> 0);
    :func:`link_laws` is the case of identical spheres.
    """
    aH = laws.hertz_radius(ri, rj, overlap)
    out = {"bob(a_g)": float(laws.bob(a_lens, ki, kj)),
           "bob(a_H)": float(laws.bob(aH, ki, kj)),
           "liggghts": float(laws.liggghts(a_lens, ki, kj))}
    for chi in chis:
        out[f"yun-evans chi={chi:g}"] = float(
            laws.yun_evans(ri, rj, ki, kj, a_lens, -overlap, chi=chi, kf=0.0))
    return out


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
    return fit_chi_pair(H_ref, r, r, k, k, a)


def fit_chi_pair(H_ref, ri, rj, ki, kj, a):
    """chi that makes the solid-only Yun-Evans law reproduce H_ref for spheres i and j.

    1/H_ref = 1/(2 k_h a) + (r_i/k_i + r_j/k_j) / (pi chi^2 R_ij^2), R_ij = 2 R*
    (docs/network.md, N8 with k_f = 0).

    Returns
    -------
    float or None
        None when H_ref >= 2 k_h a (no chi exists).
    """
    kh = float(laws.harmonic_mean(ki, kj))
    extra = 1.0 / H_ref - 1.0 / (2.0 * kh * a)
    if extra <= 0:
        return None
    rij = 2.0 * float(laws.reduced_radius(ri, rj))
    return math.sqrt((ri / ki + rj / kj) / (math.pi * rij * rij * extra))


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
    """Monodisperse isotropic parallel-column ETC sqrt(c) phi Z k sqrt(eps)/pi, W/(m K).

    :func:`pyetc.analytic.parallel_column.etc_monodisperse` with contact factor c.
    """
    return float(pc.etc_monodisperse(eps, phi, Z, k, contact=float(c)))


def compare_rows(reference, predictions):
    """Rows (label, value, relative error vs reference) in the order given."""
    return [{"model": lab, "value": float(v), "rel_error": float(v / reference - 1.0)}
            for lab, v in predictions.items()]


# --------------------------------------------------------------- packings
def lattice_packing(kind, s, radius, reps=3, conductivity=1.0):
    """Periodic packing of ``reps^3`` conventional cells of a cubic lattice.

    Parameters
    ----------
    kind : {'sc', 'bcc', 'fcc'}
    s : float
        Cell edge, m.
    radius : float
        Sphere radius, m.
    reps : int
        Cells per axis; at least 3, or a pair would touch through both +s and -s
        images and the minimum-image convention would count one contact.
    conductivity : float
        W/(m K) of the single material.

    Returns
    -------
    Packing
    """
    from .lattice import BASES

    basis = np.array(BASES[kind], float)
    cells = np.array([(i, j, k) for i in range(reps) for j in range(reps) for k in range(reps)], float)
    x = (cells[:, None, :] + basis[None, :, :]).reshape(-1, 3) * s
    return Packing(positions=x, radii=np.full(len(x), float(radius)),
                   material=np.zeros(len(x), np.int32),
                   materials=[("solid", {"conductivity": float(conductivity)})],
                   box_lo=np.zeros(3), box_hi=np.full(3, reps * s), periodic=True)


def network_keff(packing, net, axis=2):
    """ETC of ``net`` along ``axis`` with pyetc's own solver, W/(m K).

    A periodic packing uses :func:`pyetc.etc.solve_periodic` (the ``axis``
    diagonal of the tensor, the quantity the periodic voxel solve measures);
    a walled one :func:`pyetc.etc.solve_walls` (boundary-flux value).

    Returns
    -------
    k : float
    result : pyetc.etc.EtcResult
    """
    if np.all(packing.periodic):
        res = solve_periodic(packing, net, method="direct")
        return float(res.tensor[axis, axis]), res
    res = solve_walls(packing, net, axis="xyz"[axis], method="direct")
    return float(res.k_eff), res


def uniform_network(packing, H, *, rel_gap=0.0):
    """Network over the geometric contacts of ``packing`` with one conductance H, W/K.

    Uses the same pair search as :func:`pyetc.network.build_network`; for
    checks of the network solver against closed forms (lattices).
    """
    from ..neighbors import find_pairs

    i, j, br, ov = find_pairs(packing.positions, packing.radii, packing.box_lo, packing.box_hi,
                              packing.periodic, rel_gap=rel_gap)
    return Network(packing.n_particles, i, j, np.full(i.size, float(H)), br, ov,
                   np.zeros(i.size), {"law": "uniform"})


def packing_predictions(packing, chis=CHI_VALUES, axis=2):
    """ETC along ``axis`` of every compared law on ``packing``, with wall times.

    Each network is built by :func:`pyetc.network.build_network` and solved by
    :func:`pyetc.etc.solve_periodic` (or ``solve_walls``); the parallel-column
    rows use :func:`pyetc.analytic.parallel_column.contact_list_etc` on the
    engine contact list.

    Returns
    -------
    values : dict
        label -> k (W/(m K)).
    times : dict
        label -> wall time of build + solve, s.
    edges : dict
        label -> number of network edges.
    """
    values, times, edges = {}, {}, {}
    for lab, kw in network_variants(chis).items():
        t0 = time.perf_counter()
        net = build_network(packing, **kw)
        values[lab], _ = network_keff(packing, net, axis)
        times[lab] = time.perf_counter() - t0
        edges[lab] = net.n_edges
    for radius, tag in (("lens", "a_g"), ("hertz", "a_H")):
        t0 = time.perf_counter()
        res = pc.contact_list_etc(packing, radius=radius)
        values[f"pc affine {tag}"] = float(res["tensor"][axis, axis])
        values[f"pc series-parallel {tag}"] = float(res["lower"][axis])
        times[f"pc affine {tag}"] = times[f"pc series-parallel {tag}"] = time.perf_counter() - t0
        edges[f"pc affine {tag}"] = edges[f"pc series-parallel {tag}"] = res["n_contacts"]
    return values, times, edges


def yun_evans_keff(packing, chi, axis=2):
    """Solid-only (k_f = 0, lens radius) Yun-Evans network ETC along ``axis`` at one chi."""
    net = build_network(packing, "yun-evans", radius="lens", chi={"*": float(chi)},
                        fluid_conductivity=0.0, epsilon=0.0)
    return network_keff(packing, net, axis)[0]


def fit_chi_network(packing, k_ref, axis=2, bracket=(0.05, 50.0)):
    """chi of the solid-only Yun-Evans law whose network reproduces k_ref.

    The network ETC increases monotonically with chi (every edge does), so a
    bracketing root search is safe.

    Returns
    -------
    float or None
        None when k_ref lies outside the range the bracket reaches (e.g. above
        the chi -> infinity, i.e. ``bob(a_g)``, value).
    """
    from scipy.optimize import brentq

    def resid(chi):
        return yun_evans_keff(packing, chi, axis) - k_ref

    lo, hi = resid(bracket[0]), resid(bracket[1])
    if lo > 0 or hi < 0:
        return None
    return float(brentq(resid, *bracket, xtol=1e-6))
