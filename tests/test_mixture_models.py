"""Classic mixture models: hand-checked values, identities, bounds, limits."""

import numpy as np
import pytest

from pyetc.analytic import mixture_models as mm
from pyetc.errors import ModelError


def test_wiener_and_hashin_shtrikman_hand_values():
    k, v = [1.0, 0.1], [0.6, 0.4]
    assert mm.wiener_parallel(k, v) == pytest.approx(0.64)
    assert mm.wiener_series(k, v) == pytest.approx(1 / (0.6 + 4.0))
    lo, hi = mm.hashin_shtrikman(k, v)
    # k1 + v2/(1/(k2-k1) + v1/(3 k1)) and k2 + v1/(1/(k1-k2) + v2/(3 k2)), by hand
    assert hi == pytest.approx(1 + 0.4 / (1 / -0.9 + 0.2), rel=1e-12)
    assert hi == pytest.approx(0.5609756, rel=1e-6)
    assert lo == pytest.approx(0.1 + 0.6 / (1 / 0.9 + 0.4 / 0.3), rel=1e-12)
    assert lo == pytest.approx(0.3454545, rel=1e-6)


def test_maxwell_eucken_is_hs_both_phase_choices():
    k1, k2, v2 = 3.0, 0.2, 0.35
    lo, hi = mm.hashin_shtrikman([k1, k2], [1 - v2, v2])
    assert mm.maxwell_eucken(k1, k2, v2) == pytest.approx(hi, rel=1e-12)
    assert mm.maxwell_eucken(k2, k1, 1 - v2) == pytest.approx(lo, rel=1e-12)


def test_hamilton_crosser():
    assert mm.hamilton_crosser(1.0, 10.0, 0.3) == pytest.approx(mm.maxwell_eucken(1.0, 10.0, 0.3))
    # n = 6: [10 + 5 - 5*0.3*(1-10)]/[10 + 5 + 0.3*(1-10)] = 28.5/12.3, by hand
    assert mm.hamilton_crosser(1.0, 10.0, 0.3, sphericity=0.5) == pytest.approx(28.5 / 12.3)
    with pytest.raises(ModelError):
        mm.hamilton_crosser(1.0, 10.0, 0.3, sphericity=0.0)


def test_bruggeman_closed_form_and_percolation():
    k1, k2 = 2.0, 0.3
    for v2 in (0.0, 0.2, 0.5, 0.8, 1.0):
        k = mm.bruggeman(k1, k2, v2)
        g = (1 - v2) * (k1 - k) / (k1 + 2 * k) + v2 * (k2 - k) / (k2 + 2 * k)
        assert abs(g) < 1e-12
        assert mm.bruggeman_multiphase([k1, k2], [1 - v2, v2]) == pytest.approx(k, rel=1e-12)
    # insulating second phase: threshold at conducting fraction 1/3, slope 3/2 above it
    v1 = np.array([0.1, 0.3, 1 / 3, 0.34, 0.5, 1.0])
    k = mm.bruggeman(1.0, 0.0, 1 - v1)
    assert np.all(k[:3] == 0)
    assert np.allclose(k[3:], 1.5 * v1[3:] - 0.5)
    assert mm.bruggeman_multiphase([1.0, 0.0, 0.0], [0.3, 0.3, 0.4]) == 0.0
    assert mm.bruggeman_multiphase([1.0, 0.0, 0.0], [0.5, 0.3, 0.2]) == pytest.approx(0.25)
    # three phases: root of the defining equation
    k3, v3 = np.array([1.0, 0.5, 0.1]), np.array([0.3, 0.3, 0.4])
    kk = mm.bruggeman_multiphase(k3, v3)
    assert abs(np.sum(v3 * (k3 - kk) / (k3 + 2 * kk))) < 1e-12


def test_bounds_bracket_every_model():
    rng = np.random.default_rng(0)
    for _ in range(200):
        k1, k2 = rng.uniform(0.01, 10, 2)
        v2 = rng.uniform(0.05, 0.95)
        k, v = [k1, k2], [1 - v2, v2]
        ws, wp = mm.wiener_series(k, v), mm.wiener_parallel(k, v)
        lo, hi = mm.hashin_shtrikman(k, v)
        assert ws - 1e-12 <= lo <= hi <= wp + 1e-12          # HS inside Wiener
        others = [mm.maxwell_eucken(k1, k2, v2), mm.maxwell_eucken(k2, k1, 1 - v2),
                  mm.bruggeman(k1, k2, v2), mm.hamilton_crosser(k1, k2, v2),
                  mm.hamilton_crosser(k2, k1, 1 - v2)]
        ks, kf = max(k1, k2), min(k1, k2)
        vf = v2 if ks == k1 else 1 - v2
        zs = mm.zehner_schlunder(ks, kf, vf)
        lo2, hi2 = mm.hashin_shtrikman([ks, kf], [1 - vf, vf])
        # Zehner-Schlunder is a unit-cell correlation, not a rigorous isotropic
        # composite: at low contrast its slope dk/dk_s at k_s = k_f is 0.596 instead
        # of 1 - porosity = 0.6 (porosity 0.4), so it dips up to ~1-4 % below the HS
        # lower bound (docs/mixture-models.md); it never exceeds the upper bound
        assert 0.95 * lo2 <= zs <= hi2 * (1 + 1e-9)
        if ks / kf > 10 and 0.3 <= vf <= 0.6:
            assert lo2 <= zs
        for o in others:
            assert lo * (1 - 1e-12) <= o <= hi * (1 + 1e-12)


def test_zehner_schlunder_low_contrast_slope():
    # documented deviation: slope at k_s -> k_f is below the exact 1 - porosity
    h = 1e-4
    slope = (mm.zehner_schlunder(1 + h, 1.0, 0.4) - 1.0) / h
    assert 0.59 < slope < 0.6


def test_zehner_schlunder_limits():
    assert mm.zehner_schlunder(0.7, 0.7, 0.4) == pytest.approx(0.7, rel=1e-6)
    assert mm.zehner_schlunder(1.124, 0.0, 0.4) == 0.0       # point contacts, no fluid: no path
    # increases with the solid conductivity and decreases with porosity
    ks = np.array([1, 10, 100, 1000.0])
    z = mm.zehner_schlunder(ks, 1.0, 0.4)
    assert np.all(np.diff(z) > 0)
    assert mm.zehner_schlunder(10, 1, 0.3) > mm.zehner_schlunder(10, 1, 0.5)


def _zs_reference(ks, kf, e, C="1.25"):
    """Eq. C7 evaluated directly in 60-digit decimal arithmetic."""
    from decimal import Decimal as D, localcontext
    with localcontext() as ctx:
        ctx.prec = 60
        ks, kf, e, C = D(repr(ks)), D(repr(kf)), D(repr(e)), D(C)
        lam = kf / ks
        B = C * ((1 - e) / e) ** (D(10) / D(9))
        lB = lam * B
        br = 2 / (1 - lB) * ((1 - lam) * B / (1 - lB) ** 2 * (1 / lB).ln()
                             - (B + 1) / 2 - (B - 1) / (1 - lB))
        return float(kf * (1 - (1 - e).sqrt() + (1 - e).sqrt() * br))


@pytest.mark.parametrize("e", [0.3, 0.4, 0.6])
def test_zehner_schlunder_stable_through_its_removable_singularity(e):
    # at k_s = B k_f (lam B = 1) the direct form of C7 cancels terms in 1/u^3; on both
    # sides of the series/direct switch at |u| = 0.05 the result keeps 1e-12
    B = 1.25 * ((1 - e) / e) ** (10 / 9)
    for u in (0.3, 0.06, 0.051, 0.049, 1e-2, 1e-4, 3e-6, 1.5e-6, 1e-9,
              -1e-9, -1e-6, -1e-3, -0.049, -0.051, -0.3):
        ks = B / (1 - u)                      # lam = (1 - u)/B
        got = mm.zehner_schlunder(ks, 1.0, e)
        assert got == pytest.approx(_zs_reference(ks, 1.0, e), rel=1e-12), u
    # exactly at the singularity: the series' limit (2B + 1)/3 for the bracket
    s = np.sqrt(1 - e)
    assert mm.zehner_schlunder(B, 1.0, e) == pytest.approx(1 - s + s * (2 * B + 1) / 3, rel=1e-14)


def test_chan_tien_lattices():
    k, a, r = 1.0, 1e-5, 1e-3
    assert mm.chan_tien(k, a, r, "sc") == pytest.approx(a / (0.531 * 2 * r), rel=1e-12)
    for name, L in mm.LATTICES.items():
        # Chan & Tien times 2 * 0.531 is the exact lattice network value phi Z (2 k a)/(2 pi r)
        net = L["phi"] * L["Z"] * 2 * k * a / (2 * np.pi * r)
        assert mm.chan_tien(k, a, r, name) * 2 * 0.531 == pytest.approx(net, rel=1e-12)
        # force per contact S_F p/N_A equals 4 pi r^2 p/(phi Z) (isotropic pressure)
        p = 1e5
        F = L["SF"] * p * r ** 2 / L["NA_r2"]
        assert F == pytest.approx(4 * np.pi * r ** 2 * p / (L["phi"] * L["Z"]), rel=1e-12)
    a_sc = mm.chan_tien_contact_radius(1e-3, 1e5, 7.6e10, 0.31, "sc")
    assert a_sc == pytest.approx((3 * 4e-6 * 1e5 * (1 - 0.31 ** 2) * 1e-3 / (4 * 7.6e10)) ** (1 / 3))
    with pytest.raises(ModelError, match="lattice"):
        mm.chan_tien(1, a, r, "hcp")


def test_zero_conductivity_phase_never_nan():
    k, v = [1.0, 0.0], [0.6, 0.4]
    assert mm.wiener_series(k, v) == 0.0
    lo, hi = mm.hashin_shtrikman(k, v)
    assert lo == 0.0 and hi > 0
    assert mm.maxwell_eucken(0.0, 1.0, 0.6) == 0.0
    assert np.isfinite(mm.maxwell_eucken(1.0, 0.0, 0.4))
    out = mm.classic_models([1.124, 0.0, 0.0], [0.3, 0.3, 0.4], fluid_index=2)
    assert all(np.isfinite(v) for v in out.values())


def test_bad_fractions_raise():
    with pytest.raises(ModelError, match=r"\[0, 1\]"):
        mm.wiener_parallel([1, 2], [1.2, -0.2])
    with pytest.raises(ModelError, match="sum to 1"):
        mm.hashin_shtrikman([1, 2], [0.5, 0.6])
    with pytest.raises(ModelError, match=r"\[0, 1\]"):
        mm.bruggeman(1, 2, 1.5)
    with pytest.raises(ModelError):
        mm.maxwell_eucken(-1, 2, 0.5)


def _bruggeman_root(k, v):
    """Independent Bruggeman root, 200 bisections in log k (no closed form, no
    library root finder): sum v_i (k_i - x)/(k_i + 2x) = 0."""
    import math

    def g(x):
        return sum(vi * (ki - x) / (ki + 2 * x) for ki, vi in zip(k, v))

    lo, hi = math.log(min(k)), math.log(max(k))
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if g(math.exp(mid)) > 0 else (lo, mid)
    return math.exp(0.5 * (lo + hi))


@pytest.mark.parametrize("contrast", [1e4, 1e8, 1e12, 1e16])
def test_bruggeman_keeps_its_digits_at_high_contrast(contrast):
    # 10 % of a phase `contrast` times better: the closed form's b + sqrt(b^2 + 8 k1 k2)
    # cancelled for b < 0 (1.25 instead of 1.4286 at 1e16)
    ref = _bruggeman_root([contrast, 1.0], [0.1, 0.9])
    assert mm.bruggeman(contrast, 1.0, 0.9) == pytest.approx(ref, rel=1e-13)
    assert mm.bruggeman(1.0, 1e-12, 1.0) == pytest.approx(1e-12, rel=1e-14)
    # several phases: a root decades below max k is found to a relative 1e-13 (an
    # absolute tolerance of 1e-15 max k gave 612 instead of 2.08 at 1e18)
    k, v = [contrast * 100, 1.0, 2.0], [0.1, 0.45, 0.45]
    assert mm.bruggeman_multiphase(k, v) == pytest.approx(_bruggeman_root(k, v), rel=1e-13)
    # the root scales with the conductivities, down to any scale (1e-25 underflowed)
    tiny = [1e-25, 2e-25, 3e-25]
    assert mm.bruggeman_multiphase(tiny, [0.2, 0.3, 0.5]) == pytest.approx(
        1e-25 * mm.bruggeman_multiphase([1, 2, 3], [0.2, 0.3, 0.5]), rel=1e-13)


def test_limits_of_a_single_phase_and_bad_shape_parameters():
    # all dispersed phase: k_d, also when the (absent) continuous phase is an insulator
    assert mm.maxwell_eucken(0.0, 1.0, 1.0) == pytest.approx(1.0)
    # scalars in, a float out (as the other models); arrays broadcast
    assert type(mm.maxwell_eucken(1.0, 2.0, 0.3)) is float
    assert type(mm.hamilton_crosser(1.0, 2.0, 0.3)) is float
    assert mm.maxwell_eucken([1.0, 1.0], [2.0, 2.0], [0.3, 1.0])[1] == 2.0
    assert mm.hamilton_crosser(0.0, 1.0, 1.0, 0.5) == pytest.approx(1.0)
    # no solid at all: the fluid
    assert mm.zehner_schlunder(1.0, 0.1, 1.0) == pytest.approx(0.1)
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ModelError, match="shape factor"):
            mm.zehner_schlunder(1.0, 0.1, 0.4, shape_factor=bad)
    with pytest.raises(ModelError, match="sphericity"):
        mm.hamilton_crosser(1.0, 2.0, 0.3, float("nan"))
    with pytest.raises(ModelError, match="too small"):
        mm.zehner_schlunder(1.0, 0.1, 1e-300)


def test_bruggeman_scales_with_the_conductivities_at_any_magnitude():
    # b*b and 8 k1 k2 under- and overflowed beyond about 1e+-154: equal phases of
    # 1e-170 gave 0.25 of their conductivity, 1e160 gave inf
    ref = mm.bruggeman(2.0, 0.5, 0.3)
    for s in (1e-300, 1e-170, 1e-20, 1.0, 1e20, 1e160, 1e300):
        assert mm.bruggeman(s, s, 0.5) == pytest.approx(s, rel=1e-14)
        assert mm.bruggeman(2 * s, 0.5 * s, 0.3) == pytest.approx(s * ref, rel=1e-14)
        # two phases (closed form) agree with the same mixture split into three
        two = mm.bruggeman_multiphase([2 * s, 0.5 * s], [0.7, 0.3])
        three = mm.bruggeman_multiphase([2 * s, 0.5 * s, 0.5 * s], [0.7, 0.1, 0.2])
        assert two == pytest.approx(three, rel=1e-12)
    assert mm.bruggeman(0.0, 0.0, 0.5) == 0.0
    assert mm.bruggeman(1e300, 0.0, 0.2) == pytest.approx(1e300 * (3 * 0.8 - 1) / 2, rel=1e-14)


def test_chan_tien_refuses_non_finite_sizes():
    # NaN <= 0 is False: a NaN radius gave NaN, an infinite one inf or 0
    nan, inf = float("nan"), float("inf")
    for a, r in ((1e-5, nan), (nan, 1e-3), (inf, 1e-3), (1e-5, inf), (1e-5, [1e-3, nan])):
        with pytest.raises(ModelError, match="finite radius"):
            mm.chan_tien(1.0, a, r)
    # arrays of radii work, element by element, and bad ones are a ModelError
    r = np.array([1e-3, 2e-3])
    a = mm.chan_tien_contact_radius(r, 1e5, 7.6e10, 0.31)
    assert a == pytest.approx([mm.chan_tien_contact_radius(x, 1e5, 7.6e10, 0.31) for x in r])
    assert np.all(mm.chan_tien(1.0, a, r) > 0)
    with pytest.raises(ModelError, match="radius > 0"):
        mm.chan_tien_contact_radius(np.array([1e-3, -1e-3]), 1e5, 7.6e10, 0.31)


def test_zehner_schlunder_against_hs_for_a_solid_poorer_than_its_fluid():
    # docs/mixture-models.md: for k_s < k_f ZS exceeds the HS upper bound, by up to
    # 0.11 % at e 0.9 and about 0.2 % at e 0.975; for k_s >= k_f never from e 0.03 on,
    # and by at most 3e-5 below
    worst = {}
    for e in (0.005, 0.01, 0.03, 0.1, 0.2, 0.4, 0.6, 0.9, 0.95, 0.975):
        for ratio in np.geomspace(1e-4, 1e4, 321):
            zs = mm.zehner_schlunder(ratio, 1.0, e)
            hi = mm.hashin_shtrikman([ratio, 1.0], [1 - e, e])[1]
            excess = zs / hi - 1
            if ratio >= 1:
                assert excess <= (1e-9 if e >= 0.03 else 3.5e-5), (e, ratio)
            worst[e] = max(worst.get(e, 0.0), excess)
    assert 5e-4 < worst[0.9] < 1.2e-3 and 1.5e-3 < max(worst.values()) < 2.2e-3
