"""Parallel-column expression: closed forms, quadrature, moments, contact-list form."""

import numpy as np
import pytest
from scipy import integrate

from pyetc.analytic import inputs as inp
from pyetc.analytic import parallel_column as pc
from pyetc.errors import ModelError
from pyetc.packing import Contacts, Packing, read_packing, write_packing

R = 1.0e-3
K_GLASS = 1.124


def sc_lattice(n=4, r=R, delta=1e-5, layered=False, k=(K_GLASS, 0.25)):
    """Periodic simple-cubic lattice, spacing 2r - delta; optional layers of two materials in z."""
    d = 2 * r - delta
    g = np.arange(n)
    X, Y, Zg = np.meshgrid(g, g, g, indexing="ij")
    idx = np.arange(n ** 3).reshape(n, n, n)
    pos = np.column_stack([X.ravel(), Y.ravel(), Zg.ravel()]) * d
    mat = (Zg.ravel() % 2) if layered else np.zeros(n ** 3, int)
    I, J, B = [], [], []
    for ax in range(3):
        nb = np.roll(idx, -1, axis=ax)
        I.append(idx.ravel())
        J.append(nb.ravel())
        b = np.zeros((n ** 3, 3))
        b[:, ax] = d
        B.append(b)
    I, J, B = np.concatenate(I), np.concatenate(J), np.concatenate(B)
    c = Contacts(I, J, np.full(I.size, delta), B)
    mats = [("glass", {"conductivity": k[0], "young": 7.6e10, "poisson": 0.31}),
            ("rubber", {"conductivity": k[1], "young": 8.7e7, "poisson": 0.49})]
    return Packing(pos, np.full(n ** 3, r), mat, mats, np.zeros(3) - d / 2,
                   np.full(3, n * d) - d / 2, True, contacts=c)


def random_normals(rng, n):
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1)[:, None]


# ------------------------------------------------------------ contact list
@pytest.mark.parametrize("radius", ["hertz", "lens"])
def test_simple_cubic_contact_list_exact(radius):
    delta = 1e-5
    p = sc_lattice(delta=delta)
    d = 2 * R - delta
    a = np.sqrt(R * delta / 2) if radius == "hertz" else \
        float(pc.lens_radius(R, R, d))
    out = pc.contact_list_etc(p, radius=radius)
    # one contact per particle per axis, l = d: lambda = 2 k a d^2 / d^3 (eq. 5)
    expect = 2 * K_GLASS * a / d
    assert np.allclose(out["tensor"], expect * np.eye(3), rtol=1e-12, atol=1e-15)
    # ... which is k a/r at the touching spacing d = 2r (physics.md check)
    assert out["tensor"][0, 0] * d / (2 * R) == pytest.approx(K_GLASS * a / R, rel=1e-12)
    # uniform conductances: series-parallel estimate equals the affine one
    assert np.allclose(out["lower"], expect, rtol=1e-12)
    # eq. 16 assumes l = 2r; with the actual branch length d it scales by (d/2r)^2
    H = 2 * K_GLASS * a
    phi_nominal = (4 / 3 * np.pi * R ** 3) / d ** 3
    assert pc.etc_uniform_contacts(phi_nominal, 6, H, R) * (d / (2 * R)) ** 2 == \
        pytest.approx(expect, rel=1e-12)


def test_lens_radius_small_overlap_is_sqrt_2_hertz():
    delta = 1e-8
    a_h = pc.contact_radius(R, R, delta, "hertz")
    a_g = pc.contact_radius(R, R, delta, "lens")
    assert a_g / a_h == pytest.approx(np.sqrt(2), rel=1e-5)
    assert pc.contact_radius(R, R, -1e-6, "lens") == 0.0


def test_layered_lattice_with_adiabatic_material_gives_no_nan():
    p = sc_lattice(layered=True, k=(K_GLASS, 0.0))
    out = pc.contact_list_etc(p)
    T, lo = out["tensor"], out["lower"]
    assert np.all(np.isfinite(T)) and np.all(np.isfinite(lo))
    full = pc.contact_list_etc(sc_lattice())["tensor"][0, 0]
    # half the layers conduct in-plane, no contact conducts across the layers
    assert T[0, 0] == pytest.approx(full / 2, rel=1e-12)
    assert T[2, 2] == 0.0
    assert np.all(lo == 0.0)


def test_contact_list_conductivity_override_and_roundtrip(tmp_path):
    p = sc_lattice()
    f = tmp_path / "sc.h5"
    write_packing(p, f)
    q = read_packing(f)
    a = pc.contact_list_etc(p, conductivities={"glass": 2.0})["tensor"]
    b = pc.contact_list_etc(q, conductivities={"glass": 2.0})["tensor"]
    assert np.allclose(a, b)
    assert a[0, 0] == pytest.approx(pc.contact_list_etc(p)["tensor"][0, 0] * 2 / K_GLASS)
    with pytest.raises(ModelError, match="sand"):
        pc.contact_list_etc(p, conductivities={"sand": 1.0})


# ------------------------------------------------------------ J quadrature
def _dblquad_J(ev):
    """Adaptive nested quad of eq. 8 (lab frame = eigenframe), break points at q = 0."""
    ev = np.asarray(ev, float)

    def q(th, ph):
        n = np.array([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)])
        return float(np.dot(ev, n ** 2)), n

    def inner(ph, k):
        A = ev[0] * np.cos(ph) ** 2 + ev[1] * np.sin(ph) ** 2
        pts = []
        if A * ev[2] < 0:                         # q changes sign along the meridian
            t0 = np.arctan(np.sqrt(-ev[2] / A))
            pts = [t0, np.pi - t0]

        def f(th):
            qq, n = q(th, ph)
            return np.sqrt(max(qq, 0.0)) * n[k] ** 2 * np.sin(th)
        return integrate.quad(f, 0, np.pi, points=pts or None, epsabs=1e-14, epsrel=1e-11,
                              limit=200)[0]

    pts = []
    if ev[0] * ev[1] < 0:
        p0 = np.arctan(np.sqrt(-ev[0] / ev[1]))
        pts = [p0, np.pi - p0, np.pi + p0, 2 * np.pi - p0]
    return np.array([integrate.quad(inner, 0, 2 * np.pi, args=(k,), points=pts or None,
                                    epsabs=1e-14, epsrel=1e-10, limit=200)[0] / (4 * np.pi)
                     for k in range(3)])


def test_j_isotropic_and_oedometric_closed_forms_vs_quadrature():
    eps = 2.5e-3
    # quadrature path (octant Gauss) against the closed forms of eqs. 9 and 10
    d = pc._octant_diagonal((eps, eps, eps), 0.5, 48)
    assert np.allclose(d, np.sqrt(eps) / 3, rtol=1e-12)
    d = pc._octant_diagonal((eps, 0.0, 0.0), 0.5, 48)          # compression along the first axis
    assert np.allclose(d, np.sqrt(eps) * np.array([1 / 4, 1 / 8, 1 / 8]), rtol=1e-12)
    assert np.allclose(np.diag(pc.j_tensor([0, 0, eps])), np.sqrt(eps) * np.array([1 / 8, 1 / 8, 1 / 4]))
    assert np.allclose(pc.j_tensor(eps), np.sqrt(eps) / 3 * np.eye(3))
    # and both against an independent adaptive integration
    assert np.allclose(_dblquad_J(np.array([0, 0, eps])), np.sqrt(eps) * np.array([1 / 8, 1 / 8, 1 / 4]),
                       rtol=1e-8)


@pytest.mark.parametrize("ev", [(2e-3, 1e-3, 0.0), (3e-3, 1e-3, 5e-4), (2e-3, 1e-3, -5e-4),
                                (2e-3, -1e-3, -5e-4)])
def test_j_general_strain_vs_adaptive_quadrature(ev):
    ref = _dblquad_J(np.array(ev))
    J = pc.j_tensor(np.array(ev))
    assert np.allclose(np.diag(J), ref, rtol=1e-7, atol=1e-14)
    assert np.allclose(J - np.diag(np.diag(J)), 0, atol=1e-15)


def test_j_biaxial_as_in_paper_and_rotation():
    # biaxial loading eps_xx, eps_yy (eps_zz = 0), as in the parallel-column paper
    exx, eyy = 1.5e-3, 0.5e-3
    J = pc.j_tensor([exx, eyy, 0.0])
    assert J[0, 0] > J[1, 1] > J[2, 2] > 0
    # a rotated strain tensor gives the rotated J
    rng = np.random.default_rng(1)
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    E = Q @ np.diag([exx, eyy, 0.0]) @ Q.T
    assert np.allclose(pc.j_tensor(E), Q @ J @ Q.T, rtol=1e-10, atol=1e-16)


def test_j_monte_carlo_normalisation():
    rng = np.random.default_rng(2)
    n = random_normals(rng, 400_000)
    ev = np.array([2e-3, 1e-3, -5e-4])
    q = np.clip(n ** 2 @ ev, 0, None)
    mc = np.mean(np.sqrt(q)[:, None] * n ** 2, axis=0)
    se = np.std(np.sqrt(q)[:, None] * n ** 2, axis=0) / np.sqrt(n.shape[0])
    assert np.all(np.abs(np.diag(pc.j_tensor(ev)) - mc) < 4 * se)


def test_inverse_j():
    eps = 1e-3
    assert np.allclose(pc.inverse_j_diagonal(eps), 1 / (3 * np.sqrt(eps)))
    K = pc.inverse_j_diagonal([0, 0, eps])
    assert np.isinf(K[0]) and np.isinf(K[1]) and K[2] == pytest.approx(0.5 / np.sqrt(eps))
    assert np.all(np.isinf(pc.inverse_j_diagonal([eps, eps, -eps])))


@pytest.mark.parametrize("e", [1e-2, 1e-6, 1e-8, 1e-10, 1e-11])
def test_inverse_j_close_to_uniaxial(e):
    # strain (1, e, e): with u = n_x uniform on [0, 1] over the sphere, n.eps.n =
    # e + b u^2 (b = 1 - e), and both integrals have closed forms; the octant
    # quadrature was 8 % off at e = 1e-8 and K_yy != K_zz (below _ZERO_TOL = 1e-12 of the
    # largest an eigenvalue counts as zero: uniaxial, K_yy = K_zz = inf)
    b = 1.0 - e
    g = np.arcsinh(np.sqrt(b / e))
    i0 = g / np.sqrt(b)                                    # int du/sqrt(e + b u^2)
    i2 = np.sqrt(e + b) / (2 * b) - e * g / (2 * b ** 1.5)  # int u^2 du/sqrt(...)
    K = pc.inverse_j_diagonal([1.0, e, e])
    assert K[0] == pytest.approx(i2, rel=1e-12)
    assert K[1] == pytest.approx(0.5 * (i0 - i2), rel=1e-12)
    assert K[2] == K[1]


# ------------------------------------------------------------ moments
def test_radius_moments_vs_monte_carlo():
    rng = np.random.default_rng(3)
    mu, s = np.log(1e-3), 0.3
    r = np.exp(rng.normal(mu, s, 2_000_000))
    ln = pc.lognormal(mu, s)
    un = pc.uniform(0.5e-3, 1.5e-3)
    ru = rng.uniform(0.5e-3, 1.5e-3, 2_000_000)
    di = pc.discrete([1e-3, 2e-3], [0.7, 0.3])
    rd = rng.choice([1e-3, 2e-3], size=2_000_000, p=[0.7, 0.3])
    for nmom in (1, 2, 2.5, 3, 3.5, 4.5, -0.5):
        for dist, sample in ((ln, r), (un, ru), (di, rd)):
            mc = np.mean(sample ** nmom)
            se = np.std(sample ** nmom) / np.sqrt(sample.size)
            assert abs(dist.moment(nmom) - mc) < 5 * se + 1e-15 * mc
    # quadrature nodes reproduce the analytic moments
    for dist in (ln, un, di):
        rr, ww = dist.nodes(24)
        assert np.sum(ww * rr ** 3.5) == pytest.approx(dist.moment(3.5), rel=1e-9)


def test_pair_average_surface_vs_monte_carlo():
    rng = np.random.default_rng(4)
    mu, s = np.log(1e-3), 0.35
    r = np.exp(rng.normal(mu, s, 400_000))
    w = r ** 2 / np.sum(r ** 2)
    i = rng.choice(r.size, 800_000, p=w)
    j = rng.choice(r.size, 800_000, p=w)
    f = np.sqrt(r[i] * r[j]) * (r[i] + r[j]) ** 2
    mc, se = f.mean(), f.std() / np.sqrt(f.size)
    ana = pc.pair_average_surface(pc.lognormal(mu, s))
    assert abs(ana - mc) < 5 * se + 3e-3 * mc       # the finite pool adds ~1/sqrt(4e5)
    # monodisperse: 4 r^3
    assert pc.pair_average_surface(pc.discrete([2e-3])) == pytest.approx(4 * 8e-9)


# ------------------------------------------------------------ closed forms
def test_monodisperse_special_case_follows_from_general_form():
    phi, Z, k, eps = 0.62, 6.3, 1.124, 4e-4
    for contact, c in (("hertz", 1.0), ("lens", 2.0)):
        T = pc.etc_tensor(eps, phi, Z, conductivity=k, radius=R, contact=contact)
        expect = np.sqrt(c) * phi * Z * k * np.sqrt(eps) / np.pi
        assert np.allclose(T, expect * np.eye(3), rtol=1e-12)
        assert pc.etc_monodisperse(eps, phi, Z, k, contact) == pytest.approx(expect, rel=1e-12)
    # oedometric: zz twice xx
    T = pc.etc_tensor([0, 0, eps], phi, Z, conductivity=k, radius=R)
    assert T[2, 2] / T[0, 0] == pytest.approx(2.0)
    # uniform contacts (eq. 16) from the monodisperse form with H = 2 k a, a = sqrt(r^2 eps)
    H = 2 * k * np.sqrt(R * R * eps)
    assert pc.etc_uniform_contacts(phi, Z, H, R) == pytest.approx(
        pc.etc_monodisperse(eps, phi, Z, k), rel=1e-12)


def synthetic_packing(rng, n_particles, Z, strain, phi, dists, x, ks):
    """Random isotropic contact set with surface-weighted pairing (no geometry)."""
    m = len(dists)
    mat = rng.choice(m, n_particles, p=x)
    r = np.empty(n_particles)
    for a, d in enumerate(dists):
        sel = mat == a
        if d.kind == "lognormal":
            mu, s = d.params
            r[sel] = np.exp(rng.normal(mu, s, sel.sum()))
        else:
            rr, xx = d.params
            r[sel] = rng.choice(rr, sel.sum(), p=xx)
    C = int(n_particles * Z / 2)
    w = r ** 2 / np.sum(r ** 2)
    i = rng.choice(n_particles, C, p=w)
    j = rng.choice(n_particles, C, p=w)
    keep = i != j
    i, j = i[keep], j[keep]
    n = random_normals(rng, i.size)
    E = pc._strain_tensor(strain)
    delta = (r[i] + r[j]) * np.einsum("ca,ab,cb->c", n, E, n)
    branch = (r[i] + r[j] - delta)[:, None] * n
    V = 4 / 3 * np.pi * np.sum(r ** 3) / phi
    L = V ** (1 / 3)
    mats = [(f"m{a}", {"conductivity": ks[a]}) for a in range(m)]
    p = Packing(rng.uniform(0, L, (n_particles, 3)), r, mat, mats, np.zeros(3), np.full(3, L),
                True, contacts=Contacts(i, j, delta, branch))
    return p, 2 * i.size / n_particles


def test_closed_form_equals_contact_list_on_isotropic_random_set():
    rng = np.random.default_rng(5)
    dists = [pc.lognormal(np.log(1e-3), 0.2), pc.discrete([2e-3, 3e-3], [0.5, 0.5])]
    x, ks, phi, eps = [0.7, 0.3], [1.124, 0.25], 0.6, 1e-4
    p, Z = synthetic_packing(rng, 30_000, 6.0, eps, phi, dists, x, ks)
    cl = pc.contact_list_etc(p, volume=p.volume)["tensor"]
    cf = pc.etc_tensor(eps, phi, Z, conductivity=ks, radius=dists, fractions=x)
    assert np.allclose(np.diag(cl), np.diag(cf), rtol=0.02)
    assert np.abs(cl - np.diag(np.diag(cl))).max() < 0.02 * cf[0, 0]
    # the packing-measured inputs reproduce the same closed form
    cf2 = pc.etc_tensor(inp.strain_estimate(p), phi, inp.coordination_matrix(p), conductivity=ks,
                        radius=inp.size_distributions(p), fractions=inp.number_fractions(p))
    assert np.allclose(np.diag(cl), np.diag(cf2), rtol=0.01)


def test_closed_form_equals_contact_list_oedometric():
    rng = np.random.default_rng(6)
    dists = [pc.lognormal(np.log(1e-3), 0.25)]
    p, Z = synthetic_packing(rng, 30_000, 6.0, [0, 0, 2e-4], 0.6, dists, [1.0], [2.0])
    cl = pc.contact_list_etc(p)["tensor"]
    cf = pc.etc_tensor([0, 0, 2e-4], 0.6, Z, conductivity=2.0, radius=dists)
    assert np.allclose(np.diag(cl), np.diag(cf), rtol=0.02)


def test_series_parallel_closed_form():
    phi, Z, eps = 0.6, 6.0, 1e-4
    up = pc.etc_tensor(eps, phi, Z, conductivity=1.0, radius=R)
    lo = pc.series_parallel_closed_form(eps, phi, Z, conductivity=1.0, radius=R)
    assert np.allclose(lo, np.diag(up), rtol=1e-10)           # one conductance: bounds meet
    d = pc.lognormal(np.log(R), 0.4)
    up = pc.etc_tensor(eps, phi, Z, conductivity=1.0, radius=d)
    lo = pc.series_parallel_closed_form(eps, phi, Z, conductivity=1.0, radius=d)
    assert np.all(lo < np.diag(up)) and np.all(lo > 0.5 * np.diag(up))
    lo0 = pc.series_parallel_closed_form(eps, phi, Z, conductivity=[1.0, 0.0], radius=R,
                                         fractions=[0.5, 0.5])
    assert np.all(lo0 == 0)
    # oedometric: finite along the load, 0 across it (equatorial contacts close to nothing)
    lo = pc.series_parallel_closed_form([0, 0, eps], phi, Z, conductivity=1.0, radius=R)
    assert lo[0] == 0 and lo[1] == 0 and lo[2] > 0


def test_series_parallel_contact_list_below_affine():
    rng = np.random.default_rng(7)
    dists = [pc.lognormal(np.log(1e-3), 0.3), pc.discrete([1e-3])]
    p, _ = synthetic_packing(rng, 5000, 6.0, 1e-4, 0.6, dists, [0.5, 0.5], [1.124, 0.25])
    out = pc.contact_list_etc(p)
    assert np.all(out["lower"] < np.diag(out["tensor"]))
    assert np.all(out["lower"] > 0)


def test_adiabatic_material_closed_form_finite():
    T = pc.etc_tensor(1e-4, 0.6, 6, conductivity=[1.0, 0.0], radius=[R, 2 * R],
                      fractions=[0.5, 0.5])
    assert np.all(np.isfinite(T)) and T[0, 0] > 0
    T0 = pc.etc_tensor(1e-4, 0.6, 6, conductivity=[0.0, 0.0], radius=[R, 2 * R],
                       fractions=[0.5, 0.5])
    assert np.all(T0 == 0)


def test_two_material_pair_sum_by_hand():
    # two discrete sizes, surface pairing: p_ab = w_a w_b, w = x r^2/sum
    x, r, k = np.array([0.8, 0.2]), np.array([1e-3, 2e-3]), np.array([1.0, 0.5])
    w = x * r ** 2 / np.sum(x * r ** 2)
    tot = 0
    for a in range(2):
        for b in range(2):
            kab = 2 * k[a] * k[b] / (k[a] + k[b])
            tot += w[a] * w[b] * kab * np.sqrt(r[a] * r[b]) * (r[a] + r[b]) ** 2
    M3 = np.sum(x * r ** 3)
    phi, Z, eps = 0.6, 5.5, 3e-4
    expect = 3 * phi * Z / (4 * np.pi * M3) * tot * np.sqrt(eps) / 3
    T = pc.etc_tensor(eps, phi, Z, conductivity=k, radius=list(r), fractions=x)
    assert T[1, 1] == pytest.approx(expect, rel=1e-12)
    # the same through a coordination matrix consistent with surface pairing
    Zab = Z * np.outer(w, w) / x[:, None]
    T2 = pc.etc_tensor(eps, phi, Zab, conductivity=k, radius=list(r), fractions=x)
    assert np.allclose(T, T2, rtol=1e-12)


def test_stress_controlled_hertz_monodisperse():
    phi, Z, p, k = 0.6, 6.0, 1e5, 1.124
    E, nu = 7.6e10, 0.31
    Es = 1 / (2 * (1 - nu ** 2) / E)
    f = 4 * np.pi * R ** 2 * p / (phi * Z)
    a = (3 * f * (R / 2) / (4 * Es)) ** (1 / 3)
    T = pc.etc_stress_hertz(p, phi, Z, conductivity=k, radius=R, young=E, poisson=nu)
    assert T[0, 0] == pytest.approx(phi * Z * k * a / (np.pi * R), rel=1e-12)
    # the uniform force reproduces the pressure: p = (N_c/V) f <l n.n>/3 with l = 2R
    assert (3 * phi * Z / (8 * np.pi * R ** 3)) * f * 2 * R / 3 == pytest.approx(p)


# ------------------------------------------------------------ bad inputs
def test_bad_inputs_raise_model_error():
    with pytest.raises(ModelError, match="strain"):
        pc.etc_tensor(-1e-4, 0.6, 6, conductivity=1.0, radius=R)
    with pytest.raises(ModelError, match="compresses no direction"):
        pc.j_tensor([-1e-4, -1e-4, 0])
    with pytest.raises(ModelError, match=r"\[0, 1\]"):
        pc.etc_tensor(1e-4, 0.6, 6, conductivity=[1, 1], radius=R, fractions=[1.2, -0.2])
    with pytest.raises(ModelError, match="phi"):
        pc.etc_tensor(1e-4, 1.5, 6, conductivity=1.0, radius=R)
    with pytest.raises(ModelError, match="empty"):
        pc.discrete([])
    with pytest.raises(ModelError):
        pc.uniform(2e-3, 1e-3)
    with pytest.raises(ModelError):
        pc.lognormal(np.log(R), -0.1)
    with pytest.raises(ModelError, match="conductivit"):
        pc.etc_tensor(1e-4, 0.6, 6, conductivity=-1.0, radius=R)
    with pytest.raises(ModelError, match="contact model"):
        pc.contact_factor("jkr")


# ------------------------------------------------------------ inputs
def test_inputs_on_layered_lattice():
    delta = 1e-5
    p = sc_lattice(layered=True, delta=delta)
    Z = inp.coordination_matrix(p)
    assert np.allclose(Z, [[4, 2], [2, 4]])
    assert np.sum(inp.number_fractions(p)[:, None] * Z) == pytest.approx(p.coordination())
    assert np.allclose(inp.pair_fractions(p).sum(), 1)
    assert inp.strain_estimate(p) == pytest.approx(delta / (2 * R))
    assert inp.strain_estimate(p, "sqrt-mean") == pytest.approx(delta / (2 * R))
    assert np.allclose(inp.strain_tensor_estimate(p), delta / (2 * R) * np.eye(3), atol=1e-14)
    assert np.allclose(inp.fabric_tensor(p), np.eye(3) / 3)
    assert inp.solid_fraction(p) == pytest.approx(1 - p.porosity())
    mom = inp.radius_moments(p, orders=(3,))
    assert mom[3.0] == pytest.approx(R ** 3)


def test_strain_tensor_estimate_recovers_affine_strain():
    rng = np.random.default_rng(8)
    E = np.array([[3e-4, 5e-5, 0], [5e-5, 1e-4, 0], [0, 0, 2e-4]])
    p, _ = synthetic_packing(rng, 2000, 6.0, E, 0.6, [pc.discrete([R])], [1.0], [1.0])
    assert np.allclose(inp.strain_tensor_estimate(p), E, atol=1e-12)


def test_contact_angle_histogram_isotropic_and_rose(tmp_path):
    rng = np.random.default_rng(9)
    n = random_normals(rng, 20_000)
    h = inp.contact_angle_histogram(n, bins=12)
    assert h["counts"].sum() == 20_000
    assert h["polar_expected"].sum() == pytest.approx(20_000)
    # Pearson chi2 with 11 dof: mean 11, 99.9 % quantile ~31
    assert h["chi2"] < 31
    chi2_pol = np.sum((h["polar_counts"] - h["polar_expected"]) ** 2 / h["polar_expected"])
    assert chi2_pol < 31
    fa = inp.fabric_anisotropy(n)
    assert 0.3 < fa["ratio"] < 2.5
    # an anisotropic fabric is detected
    m = n.copy()
    m[:, 2] *= 3
    m /= np.linalg.norm(m, axis=1)[:, None]
    assert inp.fabric_anisotropy(m)["ratio"] > 20
    assert inp.contact_angle_histogram(m, bins=12)["chi2"] > 100
    f = tmp_path / "rose.png"
    inp.rose_figure(h, f)
    assert f.stat().st_size > 1000


def test_uniform_moments_keep_their_digits_for_a_narrow_range():
    # r_max^(n+1) - r_min^(n+1) cancelled: 1.3e-8 error in M_4.5 at a relative width
    # of 1e-9, 9e-7 at 1e-11; the reference sums the binomial series of the difference
    r = 1e-4
    for width in (1e-6, 1e-9, 1e-11, 1e-13):
        for n in (4.5, 2.5, 2.0, -1.0):
            # M_n = r_max^n <(1 - u s)^n> over s uniform on [0, 1], u = width:
            # sum_k binom(n, k) (-u)^k/(k + 1), converging fast for small u
            ref = 0.0
            term_binom = 1.0
            for k in range(8):
                ref += term_binom * (-width) ** k / (k + 1)
                term_binom *= (n - k) / (k + 1)
            ref *= r ** n
            got = pc.moment_uniform(n, r * (1 - width), r)
            assert got == pytest.approx(ref, rel=1e-14), (width, n)


def test_parameters_outside_their_range_are_refused_not_computed():
    bad = [lambda: pc.etc_monodisperse(1e-3, 0.6, 6, -1.0),        # was -0.036
           lambda: pc.etc_monodisperse(1e-3, 0.6, -6, 1.0),
           lambda: pc.harmonic_conductivity(np.nan, 1.0),           # was 0: adiabatic
           lambda: pc.effective_modulus(1e9, 1.5, 1e9, 1.5),        # was -4e8
           lambda: pc.effective_modulus(np.nan, 0.3, 1e9, 0.3),
           lambda: pc.uniform(0.0, 1e-4).moment(-1),                # ZeroDivisionError
           lambda: pc.pair_average_surface(pc.lognormal(np.log(1e-4), 10.0)),  # OverflowError
           # (and where the moments enter without a product: inf and NaN before)
           lambda: pc.etc_tensor(1e-3, 0.6, 6.0, conductivity=[1.0],
                                 radius=[pc.lognormal(np.log(1e-4), 10.0)])]
    for f in bad:
        with pytest.raises(ModelError):
            f()
    from pyetc.analytic import mixture_models as mm

    with pytest.raises(ModelError, match="Poisson"):
        mm.chan_tien_contact_radius(1e-3, 1e5, 1e9, 1.5)            # was complex
    # the limits that are valid stay valid, and arrays of Z broadcast as before
    assert pc.etc_monodisperse(1e-3, 0.6, np.array([6.0, 4.0]), 1.0)[1] == pytest.approx(
        pc.etc_monodisperse(1e-3, 0.6, 4.0, 1.0))
    # a list of Z is an array (TypeError before), and with a tensor strain each Z has
    # its own tensor (a broadcast error before)
    assert pc.etc_monodisperse(1e-3, 0.6, [6.0, 4.0], 1.0).tolist() == pytest.approx(
        [pc.etc_monodisperse(1e-3, 0.6, z, 1.0) for z in (6.0, 4.0)], rel=1e-15)
    tens = pc.etc_monodisperse([1e-3, 2e-3, 1e-3], 0.6, [6.0, 4.0], [1.0, 2.0])
    assert tens.shape == (2, 3, 3)
    np.testing.assert_allclose(tens[1], pc.etc_monodisperse([1e-3, 2e-3, 1e-3], 0.6, 4.0, 2.0),
                               rtol=1e-15)
    assert pc.effective_modulus(1e9, 0.5, 1e9, 0.5) == pytest.approx(1e9 / 1.5)
    assert pc.uniform(0.0, 1e-4).moment(-0.5) == pytest.approx(2 / np.sqrt(1e-4))


def test_coordination_matrix_must_satisfy_pair_symmetry():
    """x_a Z_ab = x_b Z_ba (eq. 21): a matrix measured from a packing meets it to
    round-off; one that does not describes no packing and was used as given."""
    x = np.array([0.25, 0.75])
    Zab = np.array([[3.0, 2.4], [0.8, 4.0]])                  # x_a Z_ab = 0.6 both ways
    T = pc.etc_tensor(1e-4, 0.6, Zab, conductivity=[1.0, 0.25], radius=[R, R], fractions=x)
    assert T[0, 0] > 0
    near = Zab.copy()
    near[1, 0] *= 1 + 1e-6                                   # printed digits: accepted
    pc.etc_tensor(1e-4, 0.6, near, conductivity=[1.0, 0.25], radius=[R, R], fractions=x)
    bad = Zab.copy()
    bad[1, 0] *= 1.01
    for f in (pc.etc_tensor, pc.series_parallel_closed_form):
        with pytest.raises(ModelError, match=r"x_a Z_ab = x_b Z_ba \(eq. 21\)"):
            f(1e-4, 0.6, bad, conductivity=[1.0, 0.25], radius=[R, R], fractions=x)
    # measured from a two-material packing: passes
    p = sc_lattice(layered=True)
    pc.etc_tensor(1e-4, 0.6, inp.coordination_matrix(p), conductivity=[1.0, 0.25],
                  radius=[R, R], fractions=inp.number_fractions(p))
