"""Classic mixture models of the effective thermal conductivity.

Formulas, references and the choices made here are in ``docs/mixture-models.md``
(equation numbers "C1".. are cited below).  Conductivities in W/(m K), volume
fractions in [0, 1].  Multiphase functions take ``k`` and ``v`` as sequences over
phases (last axis); two-phase functions take scalars or broadcastable arrays.
A phase with k = 0 is allowed everywhere and never produces NaN.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

from ..errors import ModelError

#: Chan & Tien (1973) constant of the sphere conductance between two contact spots.
CHAN_TIEN_CONSTANT = 0.531

#: Regular packings: solid fraction, coordination, and the Chan & Tien (1973,
#: Table 2) geometry constants for heat flow along a cube axis, with r the sphere
#: radius: S, N_A r^2 (contacts per unit area of a plane normal to the flow),
#: N_L r (contact planes per unit length), and S_F (force per contact =
#: S_F p/N_A under isotropic pressure p).
LATTICES = {
    "sc": {"phi": np.pi / 6, "Z": 6, "S": 1.0, "NA_r2": 1.0 / 4.0, "NL_r": 1.0 / 2.0, "SF": 1.0},
    "bcc": {"phi": np.sqrt(3) * np.pi / 8, "Z": 8, "S": 1.0 / 4.0, "NA_r2": 3.0 / 16.0,
            "NL_r": np.sqrt(3) / 2.0, "SF": np.sqrt(3) / 4.0},
    "fcc": {"phi": np.pi / (3 * np.sqrt(2)), "Z": 12, "S": 1.0 / 3.0,
            "NA_r2": 1.0 / (2 * np.sqrt(3)), "NL_r": np.sqrt(3.0 / 8.0), "SF": 1.0 / np.sqrt(6)},
}


def _phases(k, v):
    k = np.asarray(k, dtype=float)
    v = np.asarray(v, dtype=float)
    if k.shape[-1:] != v.shape[-1:] or k.shape[-1] == 0:
        raise ModelError(f"need one volume fraction per phase (k has shape {k.shape}, "
                         f"v has shape {v.shape})")
    if not np.all(np.isfinite(k)) or np.any(k < 0):
        raise ModelError(f"conductivities must be finite and >= 0 (got {k.tolist()})")
    if not np.all(np.isfinite(v)) or np.any(v < 0) or np.any(v > 1):
        raise ModelError(f"volume fractions must lie in [0, 1] (got {v.tolist()})")
    if np.any(np.abs(v.sum(axis=-1) - 1) > 1e-6):
        raise ModelError(f"volume fractions must sum to 1 (got sum {v.sum(axis=-1)})")
    return k, v


def _frac(v, what="volume fraction"):
    v = np.asarray(v, dtype=float)
    if not np.all(np.isfinite(v)) or np.any(v < 0) or np.any(v > 1):
        raise ModelError(f"{what} must lie in [0, 1] (got {v.tolist()})")
    return v


def _cond(*ks):
    out = []
    for k in ks:
        k = np.asarray(k, dtype=float)
        if not np.all(np.isfinite(k)) or np.any(k < 0):
            raise ModelError(f"conductivities must be finite and >= 0 (got {k.tolist()})")
        out.append(k)
    return out


def _safe_div(a, b):
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(b != 0, a / np.where(b != 0, b, 1.0), 0.0)


# ------------------------------------------------------------------ bounds
def wiener_parallel(k, v):
    """Wiener upper bound, arithmetic mean sum v_i k_i (eq. C1)."""
    k, v = _phases(k, v)
    return np.sum(v * k, axis=-1)


def wiener_series(k, v):
    """Wiener lower bound, harmonic mean [sum v_i/k_i]^-1 (eq. C2); 0 if a k = 0 phase is present."""
    k, v = _phases(k, v)
    with np.errstate(divide="ignore", invalid="ignore"):
        terms = np.where(v > 0, v / np.where(k > 0, k, 0.0), 0.0)
    s = np.sum(np.nan_to_num(terms, nan=np.inf, posinf=np.inf), axis=-1)
    return np.where(np.isfinite(s) & (s > 0), 1.0 / np.where(s > 0, s, 1.0), 0.0)


def _hs(k, v, k0):
    # [sum v_i/(k_i + 2 k0)]^-1 - 2 k0   (eq. C3)
    with np.errstate(divide="ignore", invalid="ignore"):
        terms = np.where(v > 0, v / (k + 2 * k0[..., None]), 0.0)
    s = np.sum(np.nan_to_num(terms, nan=np.inf, posinf=np.inf), axis=-1)
    return np.where(np.isfinite(s), 1.0 / s - 2 * k0, 0.0)


def hashin_shtrikman(k, v):
    """Hashin-Shtrikman bounds (lower, upper) for an isotropic multiphase mixture (eq. C3).

    k_HS(k0) = [sum_i v_i/(k_i + 2 k0)]^-1 - 2 k0 with k0 = min k (lower) and
    max k (upper) over the phases present.

    Returns
    -------
    (lower, upper)
    """
    k, v = _phases(k, v)
    present = v > 0
    kmax = np.max(np.where(present, k, -np.inf), axis=-1)
    kmin = np.min(np.where(present, k, np.inf), axis=-1)
    return _hs(k, v, kmin), _hs(k, v, kmax)


def maxwell_eucken(k_continuous, k_dispersed, v_dispersed):
    """Maxwell-Eucken: spheres of k_d dispersed in a continuous k_c (eq. C4).

    k = k_c [2 k_c + k_d - 2 (k_c - k_d) v_d]/[2 k_c + k_d + (k_c - k_d) v_d].
    With the more conductive phase continuous this is the HS upper bound, with
    the less conductive phase continuous the HS lower bound ("both phase choices":
    call it with the phases swapped).  It is Hamilton-Crosser with n = 3.
    """
    return hamilton_crosser(k_continuous, k_dispersed, v_dispersed, 1.0)


def hamilton_crosser(k_continuous, k_dispersed, v_dispersed, sphericity=1.0):
    """Hamilton-Crosser (1962) with shape factor n = 3/sphericity (eq. C5).

    k = k_c [k_d + (n-1) k_c - (n-1) v_d (k_c - k_d)]/[k_d + (n-1) k_c + v_d (k_c - k_d)];
    n = 3 (spheres) is Maxwell-Eucken.
    """
    kc, kd = _cond(k_continuous, k_dispersed)
    vd = _frac(v_dispersed)
    psi = np.asarray(sphericity, dtype=float)
    if not np.all(np.isfinite(psi)) or np.any(psi <= 0) or np.any(psi > 1):
        raise ModelError(f"sphericity must lie in (0, 1] (got {psi.tolist()})")
    n = 3.0 / psi
    num = kd + (n - 1) * kc - (n - 1) * vd * (kc - kd)
    den = kd + (n - 1) * kc + vd * (kc - kd)
    # all dispersed phase: k_d (the formula's limit, 0/0 for an insulating k_c)
    out = np.where(vd == 1, kd, kc * _safe_div(num, den))
    return out if out.ndim else float(out)


def bruggeman(k1, k2, v2):
    """Bruggeman symmetric effective-medium theory, two phases, closed form (eq. C6).

    Root of v1 (k1 - k)/(k1 + 2k) + v2 (k2 - k)/(k2 + 2k) = 0:
    k = [b + sqrt(b^2 + 8 k1 k2)]/4, b = (3 v1 - 1) k1 + (3 v2 - 1) k2.
    With k2 = 0 this is k1 (3 v1 - 1)/2 above the threshold v1 = 1/3 and 0 below.
    """
    k1, k2 = _cond(k1, k2)
    v2 = _frac(v2)
    v1 = 1.0 - v2
    # k is homogeneous of degree 1 in (k1, k2): solve for k / max(k1, k2), as the
    # multiphase root does, since b*b and 8 k1 k2 under- or overflow beyond about
    # 1e+-154 (equal phases of 1e-170 gave a quarter of their conductivity)
    scale = np.maximum(k1, k2)
    s = np.where(scale > 0, scale, 1.0)
    k1, k2 = k1 / s, k2 / s
    b = (3 * v1 - 1) * k1 + (3 * v2 - 1) * k2
    root = np.sqrt(b * b + 8 * k1 * k2)
    # for b < 0 the sum b + root cancels (a 1e16 contrast lost every digit): there
    # the same root is 2 k1 k2/(root - b), which has no cancellation
    with np.errstate(divide="ignore", invalid="ignore"):
        out = s * np.where(b >= 0, 0.25 * (b + root),
                           _safe_div(2 * k1 * k2, root - b))
    return out if out.ndim else float(out)


def bruggeman_multiphase(k, v):
    """Bruggeman EMT for any number of phases: root of sum v_i (k_i - k)/(k_i + 2k) = 0 (eq. C6).

    Scalar phases only (k, v 1-D).  The root is bracketed in [0, max k] and found
    by Brent's method; 0 when the conducting phases are below percolation.
    """
    k, v = _phases(np.atleast_1d(k), np.atleast_1d(v))
    if k.ndim != 1:
        raise ModelError("bruggeman_multiphase takes 1-D phase arrays")
    m = v > 0
    k, v = k[m], v[m]
    if k.size == 1:
        return float(k[0])
    if k.size == 2:
        return float(bruggeman(k[0], k[1], v[1]))
    kmax = k.max()
    if kmax == 0:
        return 0.0
    # the root scales with the conductivities: solve for k / max k (a max k of 1e-25
    # made the lower end of the bracket underflow to 0)
    ks = k / kmax

    def g(x):
        return float(np.sum(v * (ks - x) / (ks + 2 * x)))

    lo = 1e-300
    if g(lo) <= 0:             # even a vanishing medium balances: below percolation
        return 0.0
    # the root may lie many decades below max k (a poor continuous phase with one
    # very good dispersed one), where a tolerance in units of max k would be no
    # tolerance at all: search in log k (an absolute 1e-14 there is relative in k)
    t = brentq(lambda s: g(math.exp(s)), math.log(lo), 0.0, xtol=1e-14, rtol=1e-15)
    return float(kmax * math.exp(t))


def _zs_bracket(lam, B):
    """The bracket of eq. C7 with its prefactor 2/(1 - lam B), stable near lam B = 1.

    With u = 1 - lam B the direct form cancels terms in 1/u^3 and loses all its digits
    as u -> 0 (the singularity is removable). There the series
    2 sum_{n>=1} u^(n-1) [(B-1)/(n+2) + 1/(n+1)] (docs/mixture-models.md, C7) is used;
    it equals (2B+1)/3 at u = 0.
    """
    lam, B = np.broadcast_arrays(np.asarray(lam, float), np.asarray(B, float))
    u = 1 - lam * B
    near = np.abs(u) < _ZS_SERIES_U
    us = np.where(near, u, 0.0)
    series = np.zeros(u.shape)
    for n in range(_ZS_SERIES_TERMS, 0, -1):     # Horner, smallest terms first
        series = series * us + ((B - 1) / (n + 2) + 1 / (n + 1))
    series *= 2
    ud = np.where(near, 1.0, u)
    lamd = np.where(near, 0.5 / B, lam)
    with np.errstate(divide="ignore", invalid="ignore"):
        direct = (2 / ud) * ((1 - lamd) * B / ud ** 2 * np.log(1 / (lamd * B))
                             - (B + 1) / 2 - (B - 1) / ud)
    return np.where(near, series, direct)


# |1 - lam B| below which eq. C7's bracket is summed as a series: the direct form is
# good to about 1e-12 there and the series' next term is below 0.05^40
_ZS_SERIES_U = 0.05
_ZS_SERIES_TERMS = 40


def zehner_schlunder(k_solid, k_fluid, porosity, shape_factor=1.25):
    """Zehner-Schlunder (1970) packed-bed model without radiation or flattening (eq. C7).

    k/k_f = 1 - sqrt(1-e) + 2 sqrt(1-e)/(1 - lam B) [ (1-lam) B/(1 - lam B)^2 ln(1/(lam B))
            - (B+1)/2 - (B-1)/(1 - lam B) ],
    lam = k_f/k_s, B = C ((1-e)/e)^(10/9), C = 1.25 for spheres.
    Point contacts only: with k_f = 0 the result is 0 (no solid-solid path).
    """
    ks, kf = _cond(k_solid, k_fluid)
    e = _frac(porosity, "porosity")
    if np.any(e <= 0):
        raise ModelError("Zehner-Schlunder needs porosity > 0")
    C = np.asarray(shape_factor, dtype=float)
    if not np.all(np.isfinite(C)) or np.any(C <= 0):
        raise ModelError(f"Zehner-Schlunder needs a shape factor > 0 (got {C.tolist()})")
    ks, kf, e, C = np.broadcast_arrays(ks, kf, e, C)
    with np.errstate(over="ignore"):
        B = C * ((1 - e) / e) ** (10.0 / 9.0)
    if not np.all(np.isfinite(B)):
        raise ModelError(f"Zehner-Schlunder: porosity {np.min(e):.3g} is too small for eq. C7 "
                         "(its deformation factor B overflows)")
    out = np.zeros(ks.shape)
    ok = (kf > 0) & (ks > 0)
    lam = np.where(ok, kf / np.where(ks > 0, ks, 1.0), 1.0)
    br = _zs_bracket(lam, np.where(e == 1, 1.0, B))   # e = 1 is set to k_f below
    val = kf * (1 - np.sqrt(1 - e) + np.sqrt(1 - e) * br)
    out = np.where(ok, val, 0.0)
    # solid as conductive as nothing: only the fluid conducts, through its own fraction
    out = np.where((ks == 0) & (kf > 0), kf * (1 - np.sqrt(1 - e)), out)
    # no solid at all (B = 0, where the bracket is 0 x log 0): the fluid
    out = np.where(e == 1, kf, out)
    return out if out.ndim else float(out)


# ---------------------------------------------------------- Chan & Tien 1973
def chan_tien(k_solid, contact_radius, radius, lattice="sc"):
    """Chan & Tien (1973) solid-phase ETC of a regular packing in vacuum (eq. C8).

    k_e = k_s a (N_A/N_L)/(0.531 S), heat flow along a cube axis.

    Parameters
    ----------
    k_solid : float
        Sphere conductivity in W/(m K).
    contact_radius : float
        Contact radius a in m (see :func:`chan_tien_contact_radius`).
    radius : float
        Sphere radius r in m.
    lattice : {"sc", "bcc", "fcc"}
    """
    L = _lattice(lattice)
    (ks,) = _cond(k_solid)
    r, a = np.asarray(radius, dtype=float), np.asarray(contact_radius, dtype=float)
    # written so that NaN fails too (NaN <= 0 is False)
    if not (np.all(np.isfinite(r)) and np.all(r > 0) and np.all(np.isfinite(a)) and np.all(a >= 0)):
        raise ModelError("Chan & Tien needs a finite radius > 0 and a finite contact radius >= 0 "
                         f"(got radius {r.tolist()}, contact radius {a.tolist()})")
    na_over_nl = (L["NA_r2"] / L["NL_r"]) / r
    out = ks * a * na_over_nl / (CHAN_TIEN_CONSTANT * L["S"])
    return out if out.ndim else float(out)


def chan_tien_contact_radius(radius, pressure, young, poisson, lattice="sc"):
    """Hertz contact radius in a regular packing under isotropic pressure (eq. C9).

    F = S_F p/N_A, a = (3 F (1 - nu^2) r/(4 E))^(1/3) for identical spheres.
    """
    L = _lattice(lattice)
    pressure, young, poisson, radius = (np.asarray(v, dtype=float)
                                        for v in (pressure, young, poisson, radius))
    if not all(np.all(np.isfinite(v)) for v in (pressure, young, poisson, radius)) or \
            np.any(pressure < 0) or np.any(young <= 0) or np.any(radius <= 0):
        raise ModelError("need finite pressure >= 0, Young's modulus > 0, radius > 0")
    if not np.all((poisson > -1) & (poisson <= 0.5)):
        raise ModelError(f"Poisson ratio must lie in (-1, 0.5] (got {poisson.tolist()!r})")
    F = L["SF"] * pressure * radius ** 2 / L["NA_r2"]
    out = (3.0 * F * (1 - poisson ** 2) * radius / (4.0 * young)) ** (1.0 / 3.0)
    return out if out.ndim else float(out)


def _lattice(name):
    try:
        return LATTICES[str(name).lower()]
    except KeyError:
        raise ModelError(f"unknown lattice {name!r}; choose sc, bcc or fcc") from None


# ------------------------------------------------------------ all at once
def classic_models(k, v, *, fluid_index=None, sphericity=1.0):
    """Every classic model for one mixture, as a dict name -> value in W/(m K).

    Parameters
    ----------
    k, v : sequences over phases
        Conductivities and volume fractions (of the whole sample, pores included).
    fluid_index : int, optional
        Which phase is the pore fluid.  The two-phase models (Maxwell-Eucken,
        Hamilton-Crosser, Zehner-Schlunder, two-phase Bruggeman) use a lumped
        solid: the solids' own Bruggeman EMT conductivity at their relative
        volume fractions (docs/mixture-models.md, "lumped solid").

    Returns
    -------
    dict
    """
    k, v = _phases(np.atleast_1d(k), np.atleast_1d(v))
    out = {"wiener_parallel": float(wiener_parallel(k, v)),
           "wiener_series": float(wiener_series(k, v))}
    lo, hi = hashin_shtrikman(k, v)
    out["hs_lower"], out["hs_upper"] = float(lo), float(hi)
    out["bruggeman"] = bruggeman_multiphase(k, v)
    if fluid_index is not None:
        fi = int(fluid_index)
        solid = np.ones(k.size, bool)
        solid[fi] = False
        vs = v[solid].sum()
        kf, ef = float(k[fi]), float(v[fi])
        if vs > 0:
            ks = bruggeman_multiphase(k[solid], v[solid] / vs)
            out["lumped_solid_k"] = ks
            out["maxwell_eucken_solid_continuous"] = float(maxwell_eucken(ks, kf, ef))
            out["maxwell_eucken_fluid_continuous"] = float(maxwell_eucken(kf, ks, vs))
            # particles (shape factor n = 3/sphericity) dispersed in the pore fluid
            out["hamilton_crosser"] = float(hamilton_crosser(kf, ks, vs, sphericity))
            out["zehner_schlunder"] = float(zehner_schlunder(ks, kf, ef)) if ef > 0 else ks
    return out
