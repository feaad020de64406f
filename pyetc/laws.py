"""Pair conductance laws and contact radii (docs/network.md, eqs. N1-N9).

Every law is a pure function of numpy arrays and returns the conductance H in
W/K of each pair.  The registry :data:`LAWS` maps the public names (``bob``,
``yun-evans``, ``liggghts``, ``electrical``) to their functions and to the
facts the network builder needs (whether the law uses near-contacts, which
material property it conducts with).

Zero conductivities are legal (an adiabatic material): they give H = 0
without NaN, and the network builder drops zero edges.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import ConfigError

#: Interstitial air conductivity used by Lee et al. (2015), W/(m K).
AIR_CONDUCTIVITY = 0.026
#: Lee et al. (2015) effective-zone cutoff (fraction of R_ij).
LEE_EPSILON = 0.50
#: Lee et al. (2015) curvature parameters per preset pair.
LEE_CHI = {
    ("glass-bead", "glass-bead"): 0.85,
    ("rubber", "rubber"): 0.75,
    ("glass-bead", "rubber"): 0.50,
}
#: chi for pairs the table above does not name.
DEFAULT_CHI = 0.85


# ----------------------------------------------------------------- geometry
def reduced_radius(ri, rj):
    """R* = r_i r_j / (r_i + r_j)."""
    return ri * rj / (ri + rj)


def harmonic_mean(ki, kj):
    """k_h = 2 k_i k_j / (k_i + k_j), 0 where both are 0 (eq. N1)."""
    ki = np.asarray(ki, float)
    kj = np.asarray(kj, float)
    with np.errstate(over="ignore"):
        s = ki + kj
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        # ki (kj / s), not (ki kj) / s: the product under- or overflows for
        # conductivities beyond 1e+-154 that the mean itself can hold; the factor 2
        # last (exact, so ordinary values are unchanged): 2 ki overflowed for ki = 1e308
        kh = np.where(s > 0, 2.0 * (ki * (kj / np.where(s > 0, s, 1.0))), 0.0)
        # the sum itself overflows near the float limit (1e308 + 1e308), which made
        # k_h = 0 and read as "no spanning cluster": the same mean from the halves
        big = np.isinf(s) & np.isfinite(ki) & np.isfinite(kj)
        if np.any(big):
            kh = np.where(big, ki * (kj / (0.5 * ki + 0.5 * kj)), kh)
    return kh


def hertz_radius(ri, rj, overlap):
    """Hertz contact radius a_H = sqrt(R* delta), 0 for delta <= 0 (eq. N2)."""
    return np.sqrt(reduced_radius(ri, rj) * np.clip(overlap, 0.0, None))


def lens_radius(ri, rj, d):
    """Exact radius of the intersection circle of two spheres at centre distance d (eq. N3).

    a_g^2 = [(r_i + r_j)^2 - d^2][d^2 - (r_i - r_j)^2] / (4 d^2); 0 when they do not overlap.
    """
    d = np.asarray(d, float)
    num = ((ri + rj) ** 2 - d ** 2) * (d ** 2 - (ri - rj) ** 2)
    with np.errstate(invalid="ignore", divide="ignore"):
        a2 = np.where(d > 0, num / (4.0 * np.where(d > 0, d, 1.0) ** 2), 0.0)
    return np.sqrt(np.clip(a2, 0.0, None))


def engine_radius(area):
    """Contact radius from an engine-reported contact area, a = sqrt(A/pi)."""
    return np.sqrt(np.clip(np.asarray(area, float), 0.0, None) / np.pi)


RADIUS_CHOICES = ("hertz", "lens", "engine")


# --------------------------------------------------------------------- laws
def bob(a, ki, kj):
    """Batchelor & O'Brien solid contact conductance H = 2 k_h a (eq. N4)."""
    # the exact factor 2 last: 2 k_h overflowed for k_h near the float limit
    return 2.0 * (harmonic_mean(ki, kj) * np.asarray(a, float))


def liggghts(a_lens, ki, kj):
    """LIGGGHTS ``heat/gran/conduction``: H = 4 k_i k_j/(k_i + k_j) sqrt(pi a_g^2) (eq. N5)."""
    return 2.0 * (harmonic_mean(ki, kj) * np.sqrt(np.pi) * np.asarray(a_lens, float))


def electrical(a, si, sj):
    """Hard-core electrical conductance 2 sigma_h a of touching conductors (eq. N9)."""
    return bob(a, si, sj)


def _safe_series(*cs):
    """Series combination 1/(sum 1/C), 0 where any C is 0."""
    cs = [np.asarray(c, float) for c in cs]
    zero = np.zeros(np.broadcast(*cs).shape, bool)
    inv = np.zeros(zero.shape)
    for c in cs:
        z = ~(c > 0)
        zero |= z
        with np.errstate(divide="ignore"):
            inv += np.where(z, 0.0, 1.0 / np.where(z, 1.0, c))
    with np.errstate(divide="ignore"):
        return np.where(zero, 0.0, 1.0 / np.where(zero, 1.0, inv))


def yun_evans_core(rij, kh, a, gap, kf, chi):
    """Contact/gap core conductance C_c of the Yun-Evans law (eq. N7).

    Parameters
    ----------
    rij : array
        R_ij = 2 R*, m.
    kh : array
        Harmonic-mean particle conductivity, W/(m K).
    a : array
        Contact radius, m (used where the pair overlaps).
    gap : array
        Surface gap h, m (> 0 for separated pairs, <= 0 for overlapping ones).
    kf : float
        Interstitial fluid conductivity (0: vacuum).
    chi : array
        Curvature parameter of the pair.
    """
    rij = np.asarray(rij, float)
    kh = np.asarray(kh, float)
    a = np.asarray(a, float)
    gap = np.asarray(gap, float)
    touching = gap <= 0
    out = np.zeros(np.broadcast(rij, kh, a, gap).shape)
    if kf <= 0:
        # vacuum: only the solid spot conducts; B&O's large-b limit 2 k_h a
        return np.where(touching, 2.0 * kh * a, 0.0)
    alpha = kh / kf
    # (each branch is evaluated everywhere and used where it applies: the small-b form
    # may overflow where b is large)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        # ln(alpha^2) as 2 ln(alpha): alpha^2 overflowed beyond alpha ~ 1e154
        lna2 = np.where(alpha > 0, 2.0 * np.log(np.where(alpha > 0, alpha, 1.0)), -np.inf)
        b = alpha * a / rij

        def small(bb):
            return np.pi * kf * rij * (lna2 + 0.17 * bb ** 2)

        def large(bb):
            return np.pi * kf * rij * (2.0 * bb / np.pi + lna2 - 2.0 * np.log(bb))

        c_small = small(b)
        c_large = large(np.maximum(b, 100.0))
        w = (b - 1.0) / 99.0
        c_mid = (1 - w) * small(np.ones_like(b)) + w * large(np.full_like(b, 100.0))
        c_touch = np.where(b <= 1.0, c_small, np.where(b >= 100.0, c_large, c_mid))
        hsafe = np.where(gap > 0, gap, 1.0)
        chi2 = np.square(np.asarray(chi, float))  # (scalar floats raise OverflowError)
        c_gap = np.pi * kf * rij * np.minimum(lna2, np.log1p(chi2 * rij / hsafe))
    out = np.where(touching, c_touch, c_gap)
    # B&O asymptotics assume alpha >> 1; a particle less conductive than the
    # fluid would give a negative log term: such a pair conducts nothing here
    out = np.where(np.isfinite(out) & (out > 0) & (kh > 0), out, 0.0)
    return out


def yun_evans(ri, rj, ki, kj, a, gap, *, chi, kf=AIR_CONDUCTIVITY):
    """Yun & Evans (2010) three-resistor law H = (1/C_i + 1/C_c + 1/C_j)^-1 (eqs. N6-N8).

    In-particle cylinders C_n = pi k_n (chi R_ij)^2 / r_n in series with the
    contact/gap core :func:`yun_evans_core`.
    """
    rij = 2.0 * reduced_radius(ri, rj)
    # a huge chi overflows to an infinite cylinder conductance, which is its limit
    # (the series sum drops it); no warning for that
    with np.errstate(over="ignore"):
        area = np.square(np.asarray(chi, float) * rij)
        ci = np.pi * np.asarray(ki, float) * area / ri
        cj = np.pi * np.asarray(kj, float) * area / rj
    cc = yun_evans_core(rij, harmonic_mean(ki, kj), a, gap, kf, chi)
    return _safe_series(ci, cc, cj)


@dataclass(frozen=True)
class LawInfo:
    """What the network builder needs to know about a law."""

    name: str
    #: True when separated pairs within epsilon R_ij get an edge
    near_contacts: bool
    #: material property the law conducts with
    property: str
    #: contact radius used when the user names none
    default_radius: str
    doc: str
    #: unit of the conductances' conductivity (and of k_eff)
    unit: str = "W/(m K)"


LAWS = {
    "bob": LawInfo("bob", False, "conductivity", "hertz",
                   "Batchelor & O'Brien solid spot, H = 2 k_h a"),
    "yun-evans": LawInfo("yun-evans", True, "conductivity", "hertz",
                         "Yun & Evans 2010: particle cylinders + B&O contact/gap core"),
    "liggghts": LawInfo("liggghts", False, "conductivity", "lens",
                        "LIGGGHTS heat/gran: H = 2 k_h sqrt(pi a_g^2)"),
    "electrical": LawInfo("electrical", False, "electrical_conductivity", "hertz",
                          "hard-core percolation, direct contacts of conductors only", "S/m"),
}


def check_epsilon(epsilon):
    """Refuse an effective-zone cutoff that is not a finite number >= 0 (ConfigError)."""
    if not (np.isfinite(epsilon) and epsilon >= 0):
        raise ConfigError("epsilon must be a finite number >= 0", field="epsilon", value=epsilon)
    return float(epsilon)


def fluid_conductivity_of(law, value=None):
    """The interstitial fluid conductivity ``law`` runs with, W/(m K).

    ``None`` gives the law's default: air (:data:`AIR_CONDUCTIVITY`) for yun-evans,
    the one law with a fluid path, vacuum (0) for the others, which refuse a value
    above 0 rather than record it and leave it unused (ConfigError).
    """
    if value is None:
        return AIR_CONDUCTIVITY if law == "yun-evans" else 0.0
    if not (np.isfinite(value) and value >= 0):
        raise ConfigError("fluid conductivity must be >= 0", field="fluid_conductivity",
                          value=value)
    if law != "yun-evans" and value > 0:
        raise ConfigError(f"law {law!r} has no fluid path (only yun-evans has one); give 0 "
                          "or leave it out", field="fluid_conductivity", value=value)
    return float(value)


def law_info(name):
    if name not in LAWS:
        raise ConfigError(f"unknown conductance law; choose one of {sorted(LAWS)}",
                          field="law", value=name)
    return LAWS[name]


def chi_matrix(materials, overrides=None):
    """Per-material-pair chi as a symmetric (M, M) array.

    Defaults follow Lee et al. (2015) by preset (:data:`LEE_CHI`), else
    :data:`DEFAULT_CHI`.  ``overrides`` maps ``"a-b"`` material-name pairs (or
    ``"*"`` for all pairs) to chi; the all-pairs value applies first, so a pair's own
    value wins whatever the order the overrides were given in.
    """
    names = [n for n, _ in materials]
    presets = [p.get("preset", "") or n for n, p in materials]
    m = len(names)
    chi = np.full((m, m), DEFAULT_CHI)
    for x in range(m):
        for y in range(m):
            key = tuple(sorted((presets[x], presets[y])))
            for (pa, pb), v in LEE_CHI.items():
                if tuple(sorted((pa, pb))) == key:
                    chi[x, y] = v
    # "*" first: a pair value given before it on the command line would otherwise be lost
    items = sorted((overrides or {}).items(), key=lambda kv: kv[0] != "*")
    for key, v in items:
        v = float(v)
        if not v > 0:
            raise ConfigError("chi must be positive", field=f"chi.{key}", value=v)
        if key == "*":
            chi[:, :] = v
            continue
        parts = _split_pair(key, names)
        if parts is None:
            raise ConfigError(f"chi pair must be 'a-b' with materials from {names}",
                              field=f"chi.{key}", value=key)
        x, y = names.index(parts[0]), names.index(parts[1])
        chi[x, y] = chi[y, x] = v
    return chi


def _split_pair(key, names):
    for x in names:
        for y in names:
            if key in (f"{x}-{y}", f"{x}:{y}", f"{x},{y}"):
                return x, y
    return None


def split_law_params(params):
    """Named law parameters (``--param``) as (epsilon, chi overrides).

    Known names: ``epsilon``, ``chi`` (every pair) and ``chi.A-B`` (one pair); any
    other name is a :class:`ConfigError`.
    """
    params = dict(params or {})
    epsilon = params.pop("epsilon", LEE_EPSILON)
    chi = {}
    for k in list(params):
        if k == "chi":
            chi["*"] = params.pop(k)
        elif k.startswith("chi."):
            chi[k[4:]] = params.pop(k)
    if params:
        raise ConfigError("unknown law parameter; known: epsilon, chi, chi.A-B",
                          field="param", value=sorted(params)[0])
    return epsilon, chi
