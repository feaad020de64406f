"""The parallel-column (affine) expression for the solid-phase ETC, in 3D.

Derivation, assumptions and equation numbers: ``docs/parallel-column.md``.
Every function here is a small numpy function (arrays in, arrays out, SI units);
docstrings cite the equation they implement as "(eq. N)".

Public API
----------
Contact laws and kinematics
    :func:`contact_factor`, :func:`harmonic_conductivity`, :func:`contact_radius`,
    :func:`lens_radius`, :func:`effective_modulus`
Orientation integrals
    :func:`j_isotropic`, :func:`j_uniaxial`, :func:`j_tensor`, :func:`inverse_j_diagonal`
Size distributions
    :class:`SizeDistribution` (:func:`discrete`, :func:`uniform`, :func:`lognormal`),
    :func:`moment_discrete`, :func:`moment_uniform`, :func:`moment_lognormal`,
    :func:`pair_average_surface`, :func:`surface_pair_probabilities`,
    :func:`number_fractions_from_volume`
Closed forms
    :func:`etc_tensor`, :func:`etc_monodisperse`, :func:`etc_uniform_contacts`,
    :func:`etc_stress_hertz`, :func:`series_parallel_closed_form`, :func:`mean_contact_force`
Contact-list (packing) forms
    :func:`affine_tensor`, :func:`series_parallel_lower`, :func:`contact_list_etc`
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ModelError

#: Contact-radius factor c in a = sqrt(c r_i r_j n.eps.n) (eq. 3).
CONTACT_FACTORS = {"hertz": 1.0, "lens": 2.0}

#: Relative tolerance of x_a Z_ab = x_b Z_ba (eq. 21): each a-b contact is an end on
#: an a and on a b particle, so a coordination matrix measured from a packing meets
#: it to round-off (3e-16 for tables the pipeline writes from tests/data packings);
#: 1e-3 also passes one whose x and Z were printed to 5 significant digits (worst
#: case 2e-4), and refuses a transposed entry off by more than 0.1 %.
PAIR_SYMMETRY_RTOL = 1e-3

# Eigenvalues smaller than this fraction of the largest are treated as zero
# when deciding whether an orientation integral diverges (eq. 19).
_ZERO_TOL = 1e-12


# --------------------------------------------------------------------------
# contact laws
# --------------------------------------------------------------------------
def contact_factor(model):
    """Factor c of the affine contact radius a = sqrt(c r_i r_j n.eps.n) (eq. 3).

    Parameters
    ----------
    model : {"hertz", "lens"} or float
        ``hertz``: a = sqrt(R* delta), c = 1; ``lens``: geometric lens radius
        a_g ~ sqrt(2 R* delta), c = 2.  A positive number is used as c directly.

    Returns
    -------
    float
    """
    if isinstance(model, str):
        try:
            return CONTACT_FACTORS[model]
        except KeyError:
            raise ModelError(f"unknown contact model {model!r}; choose one of "
                             f"{sorted(CONTACT_FACTORS)} or give a positive factor") from None
    c = float(model)
    if not (np.isfinite(c) and c > 0):
        raise ModelError(f"contact factor c must be finite and > 0 (got {model!r})")
    return c


def harmonic_conductivity(k_i, k_j):
    """Pair conductivity k_h = 2 k_i k_j/(k_i + k_j) (eq. 1); 0 when either is 0.

    Both zero gives 0, not NaN: an adiabatic material carries no heat.
    """
    k_i = np.asarray(k_i, dtype=float)
    k_j = np.asarray(k_j, dtype=float)
    # NaN would pass a sign test and come out as 0, an adiabatic contact
    if not (np.all(np.isfinite(k_i)) and np.all(np.isfinite(k_j))) or np.any(k_i < 0) or np.any(k_j < 0):
        raise ModelError(f"conductivities must be finite and >= 0 (got {k_i.tolist()}, {k_j.tolist()})")
    s = k_i + k_j
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(s > 0, 2.0 * k_i * k_j / np.where(s > 0, s, 1.0), 0.0)
    return out


def lens_radius(r_i, r_j, d):
    """Exact radius of the intersection circle of two spheres (eq. 3b).

    a_g^2 = [(r_i + r_j)^2 - d^2][d^2 - (r_i - r_j)^2]/(4 d^2); 0 for
    separated spheres (d >= r_i + r_j).
    """
    r_i, r_j, d = (np.asarray(x, dtype=float) for x in (r_i, r_j, d))
    with np.errstate(invalid="ignore", divide="ignore"):
        a2 = ((r_i + r_j) ** 2 - d ** 2) * (d ** 2 - (r_i - r_j) ** 2) / (4.0 * d ** 2)
    return np.sqrt(np.clip(np.nan_to_num(a2, nan=0.0), 0.0, None))


def contact_radius(r_i, r_j, overlap, model="hertz", *, d=None, area=None):
    """Contact radius of each contact from its overlap (eq. 20).

    Parameters
    ----------
    r_i, r_j, overlap : array_like
        Radii and overlap delta = r_i + r_j - d in m.
    model : {"hertz", "lens", "area"}
        ``hertz``: a = sqrt(R* delta); ``lens``: exact lens radius (eq. 3b);
        ``area``: a = sqrt(A/pi) from the engine-reported area ``area``.
    d : array_like, optional
        Centre distance; defaults to r_i + r_j - overlap.
    area : array_like, optional
        Contact areas in m^2 (for ``area``).

    Returns
    -------
    ndarray
        a in m, 0 where overlap <= 0.
    """
    r_i, r_j, ov = (np.asarray(x, dtype=float) for x in (r_i, r_j, overlap))
    touching = ov > 0
    if model == "hertz":
        rstar = r_i * r_j / (r_i + r_j)
        a = np.sqrt(rstar * np.clip(ov, 0.0, None))
    elif model == "lens":
        dd = (r_i + r_j - ov) if d is None else np.asarray(d, dtype=float)
        a = lens_radius(r_i, r_j, dd)
    elif model in ("area", "engine"):
        if area is None:
            raise ModelError("contact radius model 'area' needs the engine contact areas")
        area = np.asarray(area, dtype=float)
        if np.any(touching & ~np.isfinite(area)):
            raise ModelError("contact radius model 'area': the packing has no engine-reported "
                             "contact area (NaN) for some contacts; use 'hertz' or 'lens'")
        a = np.sqrt(np.clip(np.nan_to_num(area, nan=0.0), 0.0, None) / np.pi)
    else:
        raise ModelError(f"unknown contact radius model {model!r}; choose hertz, lens or "
                         f"area (alias engine)")
    return np.where(touching, a, 0.0)


def effective_modulus(E_i, nu_i, E_j, nu_j):
    """Contact modulus E* = [(1 - nu_i^2)/E_i + (1 - nu_j^2)/E_j]^-1 in Pa (eq. 17)."""
    E_i, nu_i, E_j, nu_j = (np.asarray(x, dtype=float) for x in (E_i, nu_i, E_j, nu_j))
    for E in (E_i, E_j):
        if not np.all(np.isfinite(E)) or np.any(E <= 0):
            raise ModelError(f"Young's moduli must be finite and > 0 (got {E.tolist()})")
    for nu in (nu_i, nu_j):
        # beyond 0.5 an isotropic solid is unstable, and 1 - nu^2 < 0 gave E* < 0
        if not np.all(np.isfinite(nu)) or np.any(nu <= -1) or np.any(nu > 0.5):
            raise ModelError(f"Poisson ratios must lie in (-1, 0.5] (got {nu.tolist()})")
    return 1.0 / ((1 - nu_i ** 2) / E_i + (1 - nu_j ** 2) / E_j)


# --------------------------------------------------------------------------
# orientation integrals J(eps) (eqs. 8-11) and K(eps) (eq. 19)
# --------------------------------------------------------------------------
def _strain_tensor(strain):
    """Symmetric 3x3 strain tensor (compression positive) from a scalar, (3,) or (3,3)."""
    e = np.asarray(strain, dtype=float)
    if e.ndim == 0:
        if not np.isfinite(e) or e < 0:
            raise ModelError(f"compressive strain must be finite and >= 0 (got {float(e)!r})")
        return float(e) * np.eye(3)
    if e.shape == (3,):
        e = np.diag(e)
    if e.shape != (3, 3):
        raise ModelError(f"strain must be a scalar, 3 principal values or a 3x3 tensor "
                         f"(got shape {e.shape})")
    if not np.all(np.isfinite(e)):
        raise ModelError("strain tensor has non-finite entries")
    scale = max(np.abs(e).max(), 1e-300)
    if np.abs(e - e.T).max() > 1e-9 * scale:
        raise ModelError("strain tensor must be symmetric")
    e = 0.5 * (e + e.T)
    if np.linalg.eigvalsh(e).max() <= 0:
        raise ModelError("strain tensor compresses no direction (largest eigenvalue <= 0): "
                         "every contact opens")
    return e


def j_isotropic(eps):
    """J for isotropic compression eps: J = sqrt(eps)/3 I (eq. 9)."""
    eps = float(eps)
    if not np.isfinite(eps) or eps < 0:
        raise ModelError(f"compressive strain must be finite and >= 0 (got {eps!r})")
    return np.sqrt(eps) / 3.0 * np.eye(3)


def j_uniaxial(eps, axis=2):
    """J for oedometric (uniaxial) compression eps along ``axis`` (eq. 10).

    J = sqrt(eps) [ (1/4) m m + (1/8)(I - m m) ], m the unit compression axis.

    Parameters
    ----------
    eps : float
        Axial compressive strain, >= 0.
    axis : int or array_like (3,)
        Axis index (0, 1, 2) or a direction vector.
    """
    eps = float(eps)
    if not np.isfinite(eps) or eps < 0:
        raise ModelError(f"compressive strain must be finite and >= 0 (got {eps!r})")
    m = np.eye(3)[axis] if np.ndim(axis) == 0 else np.asarray(axis, dtype=float)
    m = m / np.linalg.norm(m)
    mm = np.outer(m, m)
    return np.sqrt(eps) * (0.25 * mm + 0.125 * (np.eye(3) - mm))


def _octant_diagonal(ev, power, n_nodes):
    """Octant quadrature of <q^power n_k^2> in the strain eigenframe (eq. 11).

    ``ev`` are the eigenvalues (e1 >= e2 >= e3) of the strain; q = e1 x^2 +
    e2 y^2 + e3 z^2 with the polar axis along the smallest eigenvalue.  The
    integrand is even in x, y, z, so one octant times 8 suffices; the phi range
    is cut where q <= 0 everywhere on the meridian and the theta range starts
    where q turns positive, with a quadratic substitution that removes the
    square-root onset (so Gauss-Legendre keeps its spectral accuracy).
    Returns the three diagonal entries (in the order of ``ev``).
    """
    e1, e2, e3 = ev
    out = np.zeros(3)
    if e1 <= 0:
        return out
    xg, wg = np.polynomial.legendre.leggauss(n_nodes)
    t = 0.5 * (xg + 1.0)
    wt = 0.5 * wg
    phimax = np.arctan(np.sqrt(e1 / -e2)) if e2 < 0 else 0.5 * np.pi
    phi = phimax * t
    wphi = phimax * wt
    A = e1 * np.cos(phi) ** 2 + e2 * np.sin(phi) ** 2            # (P,) > 0
    if e3 < 0:
        th0 = np.arctan(np.sqrt(-e3 / A))                          # onset of q > 0
        span = 0.5 * np.pi - th0
        theta = th0[:, None] + span[:, None] * t[None, :] ** 2
        wth = span[:, None] * 2.0 * t[None, :] * wt[None, :]
    else:
        theta = np.broadcast_to(0.5 * np.pi * t, (n_nodes, n_nodes))
        wth = np.broadcast_to(0.5 * np.pi * wt, (n_nodes, n_nodes))
    st, ct = np.sin(theta), np.cos(theta)
    cp, sp = np.cos(phi)[:, None], np.sin(phi)[:, None]
    x2, y2, z2 = (st * cp) ** 2, (st * sp) ** 2, ct ** 2
    q = np.clip(e1 * x2 + e2 * y2 + e3 * z2, 0.0, None)
    with np.errstate(divide="ignore"):
        f = q ** power * st
    w = wphi[:, None] * wth * (8.0 / (4.0 * np.pi))
    for k, c2 in enumerate((x2, y2, z2)):
        out[k] = np.sum(w * f * c2)
    return out


def j_tensor(strain, n_nodes=48):
    """Orientation tensor J_ab(eps) = (1/4pi) int sqrt(max(n.eps.n, 0)) n_a n_b dOmega (eq. 8).

    Closed forms are used for isotropic (eq. 9) and uniaxial (eq. 10) strain;
    any other symmetric tensor (biaxial, triaxial, with extension) goes through
    the eigenframe octant quadrature (eq. 11), accurate to ~1e-12 relative with
    the default 48 x 48 Gauss nodes for definite strains whose eigenvalues are
    within a factor 1e3 of each other, ~1e-10 at (1, 1e-4, 1e-4) and ~1e-7 at
    (1, 1e-6, 1e-6) (checked against adaptive quadrature), and ~1e-8 for
    indefinite strains.

    Parameters
    ----------
    strain : float, (3,) or (3, 3)
        Compressive strain (compression positive): a scalar is isotropic, three
        numbers are principal strains along x, y, z.
    n_nodes : int
        Gauss-Legendre nodes per angle.

    Returns
    -------
    ndarray, shape (3, 3)
    """
    e = _strain_tensor(strain)
    w, Q = np.linalg.eigh(e)                      # ascending
    scale = w[-1]
    if np.allclose(w, w[-1], rtol=1e-13, atol=0):
        return j_isotropic(w[-1])
    if abs(w[0]) <= _ZERO_TOL * scale and abs(w[1]) <= _ZERO_TOL * scale:
        return j_uniaxial(w[-1], Q[:, 2])
    d = _octant_diagonal((w[2], w[1], w[0]), 0.5, n_nodes)   # order e1, e2, e3
    Jp = np.diag([d[2], d[1], d[0]])                # back to ascending order of Q
    return Q @ Jp @ Q.T


def inverse_j_diagonal(strain, n_nodes=64):
    """K_aa(eps) = <n_a^2/sqrt(n.eps.n)> along the lab axes (eq. 19), inf where it diverges.

    This orientation integral enters the series-parallel estimate: contacts
    with a small affine contact radius weigh in series.  It is infinite when
    any contacts open (an eigenvalue < 0) and, for uniaxial strain, across the
    compression axis (log divergence at the equator).  Definite strains use the
    closed form in Carlson's elliptic integrals, semidefinite ones the octant
    quadrature (eq. 11).

    Returns
    -------
    ndarray, shape (3,)
    """
    e = _strain_tensor(strain)
    w, Q = np.linalg.eigh(e)
    scale = w[-1]
    zero = np.abs(w) <= _ZERO_TOL * scale
    if np.any(w < 0) and not np.all(zero[w < 0]):
        return np.full(3, np.inf)
    w = np.where(zero, 0.0, w)
    if zero[0] and zero[1]:
        Kp = np.array([np.inf, np.inf, 0.5 / np.sqrt(w[2])])   # <|u|>/sqrt(e) = 1/(2 sqrt e)
    elif np.all(w > 0):
        # definite strain: K_aa = 2 dR_G/de_a = R_F(e)/2 - e_a R_D(e_b, e_c, e_a)/6 with
        # Carlson's symmetric integrals (R_G(e) = <sqrt(n.e.n)>; DLMF sections 19.16 and
        # 19.18), to 1e-15 however close to uniaxial the strain is; the quadrature's
        # peak at the equator of a (1, e, e) strain cost 8 % at e = 1e-8
        from scipy.special import elliprd, elliprf

        Kp = np.array([0.5 * elliprf(*w) - w[a] * elliprd(w[(a + 1) % 3], w[(a + 2) % 3], w[a]) / 6.0
                       for a in range(3)])
    else:
        d = _octant_diagonal((w[2], w[1], w[0]), -0.5, n_nodes)
        Kp = np.array([d[2], d[1], d[0]])
    Q2 = Q ** 2
    out = np.zeros(3)
    for a in range(3):
        m = Q2[a] > 1e-14
        out[a] = np.sum(Q2[a][m] * Kp[m])
    return out


# --------------------------------------------------------------------------
# size distributions (eqs. 12-13)
# --------------------------------------------------------------------------
def moment_discrete(n, radii, fractions):
    """Number-weighted moment M_n = sum_a x_a r_a^n (eq. 13c)."""
    r = np.asarray(radii, dtype=float).reshape(-1)
    x = np.asarray(fractions, dtype=float).reshape(-1)
    return float(np.sum(x * r ** n))


def moment_uniform(n, r_min, r_max):
    """M_n of a radius uniform on [r_min, r_max] (number density) (eq. 13b)."""
    r_min, r_max = float(r_min), float(r_max)
    u = (r_max - r_min) / r_max          # relative width, 1 for r_min = 0
    if u == 0:
        return r_max ** n
    if r_min == 0 and n <= -1:
        raise ModelError(f"the moment M_{n:g} of a radius uniform on [0, {r_max:g}] diverges")
    # M_n = r_max^n [1 - (1 - u)^(n+1)]/((n + 1) u): the difference of powers in
    # expm1/log1p form keeps its digits for a narrow range (r_max^(n+1) - r_min^(n+1)
    # cancelled: 1e-8 error in M_4.5 at a relative width of 1e-9)
    with np.errstate(divide="ignore"):      # r_min = 0: log1p(-1) = -inf, as it should
        lg = np.log1p(-u)
    if abs(n + 1) < 1e-14:
        return r_max ** n * float(-lg / u)
    return r_max ** n * float(-np.expm1((n + 1) * lg) / ((n + 1) * u))


def moment_lognormal(n, mu, sigma):
    """M_n = exp(n mu + n^2 sigma^2/2) for ln r ~ N(mu, sigma^2) (eq. 13a)."""
    log_m = n * mu + 0.5 * n * n * sigma * sigma
    if log_m > 709.0:          # exp overflows a float
        raise ModelError(f"the lognormal moment M_{n:g} (mu {mu:g}, sigma {sigma:g}) overflows "
                         "a float: the distribution is too wide")
    return float(np.exp(log_m))


@dataclass(frozen=True)
class SizeDistribution:
    """Number-weighted radius distribution of one material.

    Build with :func:`discrete`, :func:`uniform` or :func:`lognormal`.

    Attributes
    ----------
    kind : {"discrete", "uniform", "lognormal"}
    params : tuple
        ``(radii, fractions)``, ``(r_min, r_max)`` or ``(mu, sigma)`` (SI, ln of m).
    """

    kind: str
    params: tuple

    def moment(self, n):
        """Number-weighted moment M_n = <r^n> in m^n (eq. 13)."""
        if self.kind == "discrete":
            return moment_discrete(n, *self.params)
        if self.kind == "uniform":
            return moment_uniform(n, *self.params)
        if self.kind == "lognormal":
            return moment_lognormal(n, *self.params)
        raise ModelError(f"unknown size distribution kind {self.kind!r}")

    def nodes(self, m=16):
        """Quadrature nodes (radii, number weights summing to 1) representing the distribution.

        Exact for discrete, Gauss-Legendre for uniform, Gauss-Hermite in ln r for
        lognormal; used for pair averages that are not products of moments (eq. 17).
        """
        if self.kind == "discrete":
            r, x = self.params
            return np.asarray(r, float), np.asarray(x, float)
        if self.kind == "uniform":
            lo, hi = self.params
            if hi - lo <= 1e-12 * hi:
                return np.array([hi]), np.array([1.0])
            xg, wg = np.polynomial.legendre.leggauss(m)
            return lo + (hi - lo) * 0.5 * (xg + 1), 0.5 * wg
        mu, s = self.params
        if s == 0:
            return np.array([np.exp(mu)]), np.array([1.0])
        xh, wh = np.polynomial.hermite_e.hermegauss(m)
        return np.exp(mu + s * xh), wh / np.sqrt(2 * np.pi)

    @property
    def mean(self):
        return self.moment(1)


def discrete(radii, fractions=None):
    """Discrete radius distribution: radii r_a with number fractions x_a (eq. 13c).

    Raises
    ------
    ModelError
        Empty, non-positive radii, fractions outside [0, 1] or not summing to 1.
    """
    r = np.atleast_1d(np.asarray(radii, dtype=float)).reshape(-1)
    if r.size == 0:
        raise ModelError("size distribution is empty (no radii)")
    if not np.all(np.isfinite(r) & (r > 0)):
        raise ModelError(f"radii must be finite and > 0 (got {r.tolist()})")
    x = np.full(r.size, 1.0 / r.size) if fractions is None else \
        np.atleast_1d(np.asarray(fractions, dtype=float)).reshape(-1)
    if x.size != r.size:
        raise ModelError(f"{r.size} radii but {x.size} fractions")
    _check_fractions(x, "number fractions")
    return SizeDistribution("discrete", (tuple(r.tolist()), tuple(x.tolist())))


def uniform(r_min, r_max):
    """Radius uniformly distributed (by number) on [r_min, r_max] (eq. 13b)."""
    r_min, r_max = float(r_min), float(r_max)
    if not (np.isfinite(r_min) and np.isfinite(r_max) and 0 <= r_min <= r_max and r_max > 0):
        raise ModelError(f"uniform distribution needs 0 <= r_min <= r_max, r_max > 0 "
                         f"(got r_min={r_min!r}, r_max={r_max!r})")
    return SizeDistribution("uniform", (r_min, r_max))


def lognormal(mu=None, sigma=0.0, *, median=None):
    """Lognormal radius distribution, ln r ~ N(mu, sigma^2) (eq. 13a).

    Give ``mu`` (mean of ln r, r in m) or ``median`` = exp(mu) in m.
    """
    if median is not None:
        if not (np.isfinite(median) and median > 0):
            raise ModelError(f"lognormal median must be > 0 (got {median!r})")
        mu = np.log(median)
    if mu is None or not np.isfinite(mu):
        raise ModelError("lognormal distribution needs a finite mu (or median)")
    if not (np.isfinite(sigma) and sigma >= 0):
        raise ModelError(f"lognormal sigma must be >= 0 (got {sigma!r})")
    return SizeDistribution("lognormal", (float(mu), float(sigma)))


def _check_fractions(x, what):
    x = np.asarray(x, dtype=float)
    if x.size == 0:
        raise ModelError(f"{what}: empty")
    if not np.all(np.isfinite(x)) or np.any(x < 0) or np.any(x > 1):
        raise ModelError(f"{what} must lie in [0, 1] (got {x.tolist()})")
    if abs(x.sum() - 1.0) > 1e-6:
        raise ModelError(f"{what} must sum to 1 (got sum {x.sum():.6g})")
    return x


def _as_distributions(radius, m):
    """List of m SizeDistribution from a float, list of floats or distributions."""
    if isinstance(radius, SizeDistribution):
        radius = [radius]
    if np.ndim(radius) == 0 and not isinstance(radius, (list, tuple)):
        radius = [radius]
    radius = list(radius)
    if len(radius) == 0:
        raise ModelError("no radius / size distribution given")
    if len(radius) == 1 and m > 1:
        radius = radius * m
    if len(radius) != m:
        raise ModelError(f"{m} materials but {len(radius)} size distributions")
    return [r if isinstance(r, SizeDistribution) else discrete([r]) for r in radius]


def pair_average_surface(moment):
    """<sqrt(r_i r_j)(r_i + r_j)^2>_c under surface-weighted random pairing (eq. 12).

    = (2 M_4.5 M_2.5 + 2 M_3.5^2)/M_2^2.

    Parameters
    ----------
    moment : callable or SizeDistribution
        n -> M_n (number-weighted moment).
    """
    M = moment.moment if isinstance(moment, SizeDistribution) else moment
    # numpy floats: an overflow becomes inf, refused below (Python's float ** raised
    # OverflowError for a very wide lognormal)
    m45, m35, m25, m2 = (np.float64(M(n)) for n in (4.5, 3.5, 2.5, 2))
    with np.errstate(over="ignore", invalid="ignore"):
        out = (2 * m45 * m25 + 2 * m35 ** 2) / m2 ** 2
    if not np.isfinite(out):
        raise ModelError("the size distribution is too wide for eq. 12: its radius moments "
                         "overflow a float")
    return float(out)


def surface_pair_probabilities(fractions, distributions):
    """Ordered pair probabilities p_ab = w_a w_b, w_a = x_a M_a,2 / sum_b x_b M_b,2 (eq. 14b)."""
    x = np.asarray(fractions, dtype=float)
    w = x * np.array([d.moment(2) for d in distributions])
    w = w / w.sum()
    return np.outer(w, w)


def number_fractions_from_volume(volume_fractions, distributions):
    """Number fractions x_a proportional to v_a / M_a,3 (solid volume fractions v_a)."""
    v = _check_fractions(np.atleast_1d(volume_fractions), "volume fractions")
    dists = _as_distributions(distributions, v.size)
    x = v / np.array([d.moment(3) for d in dists])
    return x / x.sum()


# terms (coef, m_i, m_j) of pair functions expanded in powers: each pair mean is
# sum coef E_a[r^m_i] E_b[r^m_j] with surface-weighted E_a[r^m] = M_a,m+2 / M_a,2.
_S_TERMS = ((1.0, 2.5, 0.5), (2.0, 1.5, 1.5), (1.0, 0.5, 2.5))      # sqrt(ri rj)(ri+rj)^2
_L_TERMS = ((1.0, 2.0, 0.0), (2.0, 1.0, 1.0), (1.0, 0.0, 2.0))      # (ri+rj)^2
_T_TERMS = ((1.0, 1.5, -0.5), (2.0, 0.5, 0.5), (1.0, -0.5, 1.5))    # (ri+rj)^2/sqrt(ri rj)


def _pair_means(dists, terms):
    m = len(dists)
    out = np.zeros((m, m))
    for a in range(m):
        for b in range(m):
            Ea = lambda p, d=dists[a]: d.moment(p + 2) / d.moment(2)  # noqa: E731
            Eb = lambda p, d=dists[b]: d.moment(p + 2) / d.moment(2)  # noqa: E731
            out[a, b] = sum(c * Ea(i) * Eb(j) for c, i, j in terms)
    return out


def _mixture_setup(phi, coordination, conductivity, radius, fractions, pair_probabilities):
    """Validate inputs and return (prefactor N_c/V, Z, p_ab, k_ab, dists, M3)."""
    phi = float(phi)
    if not (np.isfinite(phi) and 0 < phi <= 1):
        raise ModelError(f"solid fraction phi must lie in (0, 1] (got {phi!r})")
    k = np.atleast_1d(np.asarray(conductivity, dtype=float)).reshape(-1)
    if k.size == 0:
        raise ModelError("no conductivity given")
    if not np.all(np.isfinite(k)) or np.any(k < 0):
        raise ModelError(f"conductivities must be finite and >= 0 (got {k.tolist()})")
    m = k.size
    x = np.ones(1) if fractions is None and m == 1 else fractions
    if x is None:
        raise ModelError(f"{m} materials need their number fractions")
    x = _check_fractions(np.atleast_1d(np.asarray(x, dtype=float)), "number fractions")
    if x.size != m:
        raise ModelError(f"{m} conductivities but {x.size} number fractions")
    dists = _as_distributions(radius, m)
    Zm = np.asarray(coordination, dtype=float)
    if Zm.ndim == 0:
        Z = float(Zm)
        if not (np.isfinite(Z) and Z >= 0):
            raise ModelError(f"coordination number must be >= 0 (got {Z!r})")
        p = surface_pair_probabilities(x, dists) if pair_probabilities is None else \
            np.asarray(pair_probabilities, dtype=float)
    else:
        if Zm.shape != (m, m) or np.any(Zm < 0) or not np.all(np.isfinite(Zm)):
            raise ModelError(f"coordination matrix must be ({m}, {m}) with entries >= 0")
        # x_a Z_ab counts a-b contact ends per particle; it is symmetric in a, b
        # for a consistent contact list (eqs. 14c, 21): a matrix that is not describes
        # no packing, and p_ab would then weigh a-b and b-a contacts differently
        W = x[:, None] * Zm
        off = np.abs(W - W.T) > PAIR_SYMMETRY_RTOL * np.maximum(W, W.T)
        if np.any(off):
            a, b = np.argwhere(off)[0]
            raise ModelError(f"coordination matrix violates x_a Z_ab = x_b Z_ba (eq. 21): "
                             f"materials {a}, {b}: x_a Z_ab = {W[a, b]:.6g}, x_b Z_ba = "
                             f"{W[b, a]:.6g} (relative tolerance {PAIR_SYMMETRY_RTOL:g})")
        Z = float(np.sum(W))
        p = x[:, None] * Zm / Z if Z > 0 else np.zeros((m, m))
        if pair_probabilities is not None:
            raise ModelError("give either a coordination matrix or pair probabilities, not both")
    if p.shape != (m, m) or np.any(p < 0) or (p.sum() > 0 and abs(p.sum() - 1) > 1e-6):
        raise ModelError(f"pair probabilities must be a ({m}, {m}) array >= 0 summing to 1")
    kab = harmonic_conductivity(k[:, None], k[None, :])
    M3 = float(sum(xa * d.moment(3) for xa, d in zip(x, dists)))
    ncv = 3.0 * phi * Z / (8.0 * np.pi * M3)        # contacts per volume (eq. 6)
    return ncv, Z, p, kab, dists, M3, x


# --------------------------------------------------------------------------
# closed forms (eqs. 7, 14-19)
# --------------------------------------------------------------------------
def etc_tensor(strain, phi, coordination, *, conductivity, radius, fractions=None,
               contact="hertz", pair_probabilities=None, n_nodes=48):
    """Closed-form affine ETC tensor of an isotropic-fabric packing (eqs. 7, 14).

    lambda_ab = (3 sqrt(c) phi Z/(4 pi M_3)) sum_{a'b'} p_a'b' k_a'b' S_a'b' J_ab(eps)

    Parameters
    ----------
    strain : float, (3,) or (3, 3)
        Compressive strain (compression positive).
    phi : float
        Solid fraction in (0, 1].
    coordination : float or (m, m)
        Mean coordination Z, or the matrix Z_ab = mean number of b-neighbours of
        an a particle (then p_ab = x_a Z_ab/Z, eq. 14c).
    conductivity : float or (m,)
        Particle conductivities k_a in W/(m K); 0 allowed (adiabatic).
    radius : float, SizeDistribution, or list of those (one per material)
        Radii in m.
    fractions : (m,), optional
        Number fractions x_a (default [1] for one material).
    contact : {"hertz", "lens"} or float
        Contact-radius factor c (eq. 3).
    pair_probabilities : (m, m), optional
        Ordered pair probabilities; default surface-weighted pairing (eq. 14b).

    Returns
    -------
    ndarray, shape (3, 3)
        ETC tensor in W/(m K).
    """
    c = contact_factor(contact)
    ncv, Z, p, kab, dists, M3, _ = _mixture_setup(phi, coordination, conductivity, radius,
                                                  fractions, pair_probabilities)
    S = _pair_means(dists, _S_TERMS)
    J = j_tensor(strain, n_nodes=n_nodes)
    # per contact: H l l = 2 k sqrt(c ri rj) (ri+rj)^2 sqrt(n.eps.n) n n   (eqs. 1-3, 5)
    return ncv * 2.0 * np.sqrt(c) * float(np.sum(p * kab * S)) * J


def etc_monodisperse(strain, phi, coordination, conductivity, contact="hertz"):
    """Monodisperse closed form, isotropic strain: sqrt(c) phi Z k sqrt(eps)/pi (eq. 15).

    For a tensor strain, returns the tensor 3 sqrt(c) phi Z k J(eps)/pi.
    """
    c = contact_factor(contact)
    phi = float(phi)
    if not (0 < phi <= 1):
        raise ModelError(f"solid fraction phi must lie in (0, 1] (got {phi!r})")
    if np.ndim(strain) == 0:
        eps = float(strain)
        if not np.isfinite(eps) or eps < 0:
            raise ModelError(f"compressive strain must be finite and >= 0 (got {eps!r})")
    # arrays (lists too) of Z or k broadcast against each other
    z_and_k = []
    for what, val in (("coordination number", coordination), ("conductivity", conductivity)):
        arr = np.asarray(val, dtype=float)
        if not (np.all(np.isfinite(arr)) and np.all(arr >= 0)):
            raise ModelError(f"{what} must be finite and >= 0 (got {arr.tolist()})")
        z_and_k.append(arr)
    Z, k = z_and_k
    scale = np.sqrt(c) * phi * Z * k / np.pi
    if np.ndim(strain) == 0:
        out = scale * np.sqrt(eps)
        return float(out) if out.ndim == 0 else out
    J = 3.0 * j_tensor(strain)
    return float(scale) * J if scale.ndim == 0 else scale[..., None, None] * J


def etc_uniform_contacts(phi, coordination, conductance, radius):
    """Monodisperse isotropic fabric, all contacts of conductance H: phi Z H/(2 pi R) (eq. 16)."""
    if not (0 < phi <= 1):
        raise ModelError(f"solid fraction phi must lie in (0, 1] (got {phi!r})")
    if radius <= 0:
        raise ModelError(f"radius must be > 0 (got {radius!r})")
    return phi * coordination * conductance / (2.0 * np.pi * radius)


def series_parallel_closed_form(strain, phi, coordination, *, conductivity, radius,
                                fractions=None, contact="hertz", pair_probabilities=None,
                                n_nodes=64):
    """Series-parallel (lower) estimate along x, y, z for an isotropic fabric (eq. 19).

    lambda_sp,a = (N_c/V) (<(ri+rj)^2>/3)^2 2 sqrt(c) / (<(ri+rj)^2/(k sqrt(ri rj))> K_aa(eps))

    Zero (not NaN) when any contact class has k = 0 or opens.

    Returns
    -------
    ndarray, shape (3,)
    """
    c = contact_factor(contact)
    ncv, Z, p, kab, dists, M3, _ = _mixture_setup(phi, coordination, conductivity, radius,
                                                  fractions, pair_probabilities)
    L = float(np.sum(p * _pair_means(dists, _L_TERMS)))
    T = _pair_means(dists, _T_TERMS)
    if np.any((p > 0) & (kab <= 0)):
        Tk = np.inf                      # an adiabatic contact class sits in every column
    else:
        Tk = float(np.sum(np.where(p > 0, p * T / np.where(kab > 0, kab, 1.0), 0.0)))
    K = inverse_j_diagonal(strain, n_nodes=n_nodes)
    den = Tk * K
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.where(np.isfinite(den) & (den > 0),
                       ncv * (L / 3.0) ** 2 * 2.0 * np.sqrt(c) / np.where(den > 0, den, 1.0), 0.0)
    return np.where(np.isfinite(den), out, 0.0)


def mean_contact_force(pressure, phi, coordination, m2):
    """Uniform contact force carrying an isotropic pressure: f = 4 pi M_2 p/(phi Z) (eq. 17a).

    For monodisperse spheres M_2 = R^2 and this is 4 pi R^2 p/(phi Z).
    """
    if pressure < 0 or not np.isfinite(pressure):
        raise ModelError(f"pressure must be finite and >= 0 (got {pressure!r})")
    if phi <= 0 or coordination <= 0:
        raise ModelError("stress-controlled form needs phi > 0 and Z > 0")
    return 4.0 * np.pi * m2 * pressure / (phi * coordination)


def etc_stress_hertz(pressure, phi, coordination, *, conductivity, radius, young, poisson,
                     fractions=None, pair_probabilities=None, n_nodes=16):
    """Stress-controlled Hertz form: isotropic ETC when every contact carries force f (eq. 17).

    f = 4 pi M_2 p/(phi Z), a = (3 f R*/(4 E*))^(1/3),
    lambda = (N_c/V) (2/3) sum_ab p_ab k_ab <a (ri + rj)^2>_ab.

    Parameters
    ----------
    pressure : float
        Mean (isotropic) stress in Pa, compression positive.
    young, poisson : float or (m,)
        Young's modulus (Pa) and Poisson ratio per material.
    Other parameters as :func:`etc_tensor`.

    Returns
    -------
    ndarray, shape (3, 3)
    """
    ncv, Z, p, kab, dists, M3, x = _mixture_setup(phi, coordination, conductivity, radius,
                                                  fractions, pair_probabilities)
    m = kab.shape[0]
    E = np.broadcast_to(np.asarray(young, dtype=float), (m,))
    nu = np.broadcast_to(np.asarray(poisson, dtype=float), (m,))
    Es = effective_modulus(E[:, None], nu[:, None], E[None, :], nu[None, :])
    M2 = float(sum(xa * d.moment(2) for xa, d in zip(x, dists)))
    f = mean_contact_force(pressure, phi, Z, M2)
    total = 0.0
    for a in range(m):
        ra, wa = dists[a].nodes(n_nodes)
        wa = wa * ra ** 2 / np.sum(wa * ra ** 2)          # surface weights within a
        for b in range(m):
            if p[a, b] == 0 or kab[a, b] == 0:
                continue
            rb, wb = dists[b].nodes(n_nodes)
            wb = wb * rb ** 2 / np.sum(wb * rb ** 2)
            ri, rj = ra[:, None], rb[None, :]
            rstar = ri * rj / (ri + rj)
            a_c = (3.0 * f * rstar / (4.0 * Es[a, b])) ** (1.0 / 3.0)
            mean = np.sum(wa[:, None] * wb[None, :] * a_c * (ri + rj) ** 2)
            total += p[a, b] * kab[a, b] * mean
    return ncv * 2.0 / 3.0 * total * np.eye(3)


# --------------------------------------------------------------------------
# contact-list forms on a packing (eqs. 5, 18, 20)
# --------------------------------------------------------------------------
def affine_tensor(branch, conductance, volume):
    """Affine estimate lambda_ab = (1/V) sum_c H_c l_a l_b (eq. 5).

    Parameters
    ----------
    branch : (C, 3)
        Branch vectors l_c in m (minimum image).
    conductance : (C,)
        H_c in W/K.
    volume : float
        Cell volume V in m^3.
    """
    l = np.asarray(branch, dtype=float).reshape(-1, 3)
    H = np.asarray(conductance, dtype=float).reshape(-1)
    if volume <= 0:
        raise ModelError(f"volume must be > 0 (got {volume!r})")
    return np.einsum("c,ca,cb->ab", H, l, l) / volume


def series_parallel_lower(branch, conductance, volume):
    """Series-parallel estimate per lab axis (eq. 18).

    lambda_sp,a = (sum_c s_ca^2)^2 / (V sum_c s_ca^2/H_c), s_ca = l_c . e_a:
    the Wiener series mean of the column elements whose parallel (arithmetic)
    mean is the affine estimate.  0 if any element with s_ca != 0 has H_c = 0.

    Returns
    -------
    ndarray, shape (3,)
    """
    l = np.asarray(branch, dtype=float).reshape(-1, 3)
    H = np.asarray(conductance, dtype=float).reshape(-1)
    s2 = l ** 2
    num = s2.sum(axis=0) ** 2
    out = np.zeros(3)
    for a in range(3):
        m = s2[:, a] > 0
        if not np.any(m):
            continue
        if np.any(H[m] <= 0):
            continue                                   # an adiabatic element in every column
        out[a] = num[a] / (volume * np.sum(s2[m, a] / H[m]))
    return out


def contact_list_etc(packing, *, conductivities=None, radius="hertz", volume=None):
    """Affine ETC tensor and series-parallel estimate evaluated on a packing's contacts.

    H_c = 2 k_h a_c with a_c from the overlaps (eqs. 1, 20), then eqs. 5 and 18.

    Parameters
    ----------
    packing : pyetc.packing.Packing
    conductivities : dict or (m,) array, optional
        Per-material conductivity (W/m K) overriding the packing's
        ``conductivity`` property; a dict maps material names to values.
    radius : {"hertz", "lens", "area"}
        Contact radius from the overlap (see :func:`contact_radius`).
    volume : float, optional
        Cell volume in m^3 (default: the box volume).

    Returns
    -------
    dict
        ``tensor`` (3, 3), ``lower`` (3,), ``contact_radius`` (C,),
        ``conductance`` (C,), ``n_contacts`` (touching contacts used), ``volume``.
    """
    k = material_conductivities(packing, conductivities)
    c = packing.contacts
    touching = c.overlap > 0
    c = c.subset(touching)
    r = packing.radii
    ri, rj = r[c.i], r[c.j]
    d = np.linalg.norm(c.branch, axis=1)
    a = contact_radius(ri, rj, c.overlap, radius, d=d, area=c.area)
    kh = harmonic_conductivity(k[packing.material[c.i]], k[packing.material[c.j]])
    H = 2.0 * kh * a
    V = packing.volume if volume is None else float(volume)
    return {"tensor": affine_tensor(c.branch, H, V), "lower": series_parallel_lower(c.branch, H, V),
            "contact_radius": a, "conductance": H, "n_contacts": int(len(c)), "volume": V}


def material_conductivities(packing, conductivities=None):
    """Per-material conductivity array from the packing, overridden by ``conductivities``."""
    names = packing.material_names
    k = packing.material_property("conductivity")
    if conductivities is not None:
        if isinstance(conductivities, dict):
            for name, val in conductivities.items():
                if name not in names:
                    raise ModelError(f"conductivity given for unknown material {name!r}; "
                                     f"the packing has {names}")
                k[names.index(name)] = float(val)
        else:
            kk = np.asarray(conductivities, dtype=float).reshape(-1)
            if kk.size != len(names):
                raise ModelError(f"{kk.size} conductivities for {len(names)} materials")
            k = kk.copy()
    bad = [n for n, v in zip(names, k) if not (np.isfinite(v) and v >= 0)]
    if bad:
        given = {n: float(v) for n, v in zip(names, k) if n in bad and np.isfinite(v)}
        raise ModelError(f"material(s) {bad} have no valid conductivity (need >= 0 W/(m K)"
                         + (f"; got {given}" if given else "; the packing records none")
                         + "); give --conductivity NAME=VALUE")
    return k
