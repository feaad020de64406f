"""Exact checks of the network model (physics spec section 7, docs/network.md)."""

import numpy as np
import pytest

from pyetc import laws, synthetic
from pyetc.errors import ConfigError, PackingError, SolverError
from pyetc.etc import measure, solve_periodic, solve_walls
from pyetc.network import build_network
from pyetc.packing import Contacts, Packing
from pyetc.solvers import solve
import scipy.sparse as sp

R = 1e-3
DELTA = 1e-6
SOLVERS = ["direct", "amg", "jacobi"]


def sc_expected(k=1.0, r=R, delta=DELTA):
    """bob on a simple-cubic lattice: k_eff = H / s with H = 2 k a_H, s = 2 r - delta."""
    a = np.sqrt(0.5 * r * delta)
    return 2 * k * a / (2 * r - delta)


@pytest.mark.parametrize("solver", SOLVERS)
def test_simple_cubic_walls_exact(solver):
    p = synthetic.simple_cubic(6, periodic=False, k=2.0)
    res = solve_walls(p, build_network(p, "bob"), method=solver, rtol=1e-12)
    exp = sc_expected(2.0)
    assert res.k_eff == pytest.approx(exp, rel=1e-10)
    assert res.k_planes == pytest.approx(exp, rel=1e-10)
    assert res.flux_balance < 1e-10
    # k a / r in the limit of vanishing overlap
    a = np.sqrt(0.5 * R * DELTA)
    assert res.k_eff == pytest.approx(2.0 * a / R, rel=DELTA / R)


def test_simple_cubic_periodic_tensor_exact():
    p = synthetic.simple_cubic(5, periodic=True, k=3.0)
    res = solve_periodic(p, build_network(p, "bob"))
    np.testing.assert_allclose(res.tensor, np.eye(3) * sc_expected(3.0), rtol=1e-10,
                               atol=1e-12 * sc_expected(3.0))
    assert res.n_spanning == p.n_particles


@pytest.mark.parametrize("n", [2, 3, 10, 40])
def test_series_chain(n):
    p = synthetic.chain(np.full(n, R), overlap=DELTA, k=1.5)
    net = build_network(p, "bob")
    res = solve_walls(p, net, t_hot=3.0, t_cold=1.0)
    H = laws.bob(np.sqrt(0.5 * R * DELTA), 1.5, 1.5)
    G = (res.q_in / 2.0)
    assert G == pytest.approx(H / (n - 1), rel=1e-12)


def test_bidisperse_chain_size_ratios():
    # size ratios 0.25 and 4: a chain alternating r and 4 r is still a series sum
    radii = np.array([R, 4 * R, R, 4 * R, R, 0.25 * R, R])
    p = synthetic.chain(radii, overlap=DELTA)
    # band 1: only the end spheres, which touch the boundaries, are fixed
    res = solve_walls(p, build_network(p, "bob"), band=1.0)
    ri, rj = radii[:-1], radii[1:]
    H = laws.bob(laws.hertz_radius(ri, rj, DELTA), 1.0, 1.0)
    G = 1.0 / np.sum(1.0 / H)
    assert res.q_in / 4.0 == pytest.approx(G, rel=1e-12)


@pytest.mark.parametrize("contrast", [1e-8, 1e-3, 1.0, 1e3, 1e8])
@pytest.mark.parametrize("solver", ["direct", "amg"])
def test_layered_lattice_series_parallel(contrast, solver):
    k1, k2 = 1.0, contrast
    p = synthetic.simple_cubic((4, 4, 6), periodic=True, layers=(k1, k2))
    res = solve_periodic(p, build_network(p, "bob"), method=solver, rtol=1e-12)
    base = sc_expected(1.0)
    parallel = base * 0.5 * (k1 + k2)
    series = base * 2 * k1 * k2 / (k1 + k2)
    assert res.tensor[0, 0] == pytest.approx(parallel, rel=1e-8)
    assert res.tensor[1, 1] == pytest.approx(parallel, rel=1e-8)
    assert res.tensor[2, 2] == pytest.approx(series, rel=1e-8)
    # walls across the layers give the series mean too
    pw = synthetic.simple_cubic((4, 4, 6), periodic=False, layers=(k1, k2))
    rw = solve_walls(pw, build_network(pw, "bob"), method=solver, rtol=1e-12)
    assert np.isfinite(rw.k_eff) and rw.flux_balance < 1e-6


def test_scaling_all_conductivities():
    p = synthetic.jittered_packing(6, seed=3)
    base = solve_periodic(p, build_network(p, "bob")).tensor
    for s in (1e-6, 7.0, 1e6):
        net = build_network(p, "bob", conductivity={"glass": s})
        np.testing.assert_allclose(solve_periodic(p, net).tensor, s * base, rtol=1e-9,
                                   atol=1e-12 * s * np.abs(base).max())


def test_translation_and_rotation_invariance():
    p = synthetic.jittered_packing(6, seed=5, jitter=0.15)
    K = solve_periodic(p, build_network(p, "bob")).tensor
    assert np.allclose(K, K.T, rtol=1e-8, atol=1e-10 * np.abs(K).max())
    # translate and wrap
    shift = np.array([0.37, -1.91, 2.2]) * R
    L = p.box_lengths
    pt = Packing(np.mod(p.positions + shift, L), p.radii, p.material, p.materials, p.box_lo,
                 p.box_hi, p.periodic)
    Kt = solve_periodic(pt, build_network(pt, "bob")).tensor
    np.testing.assert_allclose(Kt, K, rtol=1e-9, atol=1e-12 * np.abs(K).max())
    # rotate by 90 degrees about z: (x, y, z) -> (-y, x, z), a symmetry of the cubic cell
    Rz = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1]], float)
    pr = Packing(np.mod(p.positions @ Rz.T, L), p.radii, p.material, p.materials, p.box_lo,
                 p.box_hi, p.periodic)
    Kr = solve_periodic(pr, build_network(pr, "bob")).tensor
    np.testing.assert_allclose(Kr, Rz @ K @ Rz.T, rtol=1e-9, atol=1e-12 * np.abs(K).max())


@pytest.mark.parametrize("law", ["bob", "yun-evans", "liggghts"])
def test_flux_balance_and_solvers_agree(law):
    p = synthetic.jittered_packing(7, seed=11, periodic=False)
    net = build_network(p, law)
    ks = []
    for solver in ("direct", "amg", "jacobi", "gauss-seidel"):
        r = solve_walls(p, net, method=solver, rtol=1e-12)
        assert r.flux_balance < 1e-6
        ks.append(r.k_eff)
    np.testing.assert_allclose(ks, ks[0], rtol=1e-6)


def test_network_below_affine_estimate():
    p = synthetic.jittered_packing(7, seed=2, jitter=0.12)
    net = build_network(p, "bob")
    K = solve_periodic(p, net).tensor
    affine = (net.H[:, None, None] * net.branch[:, :, None] * net.branch[:, None, :]).sum(0) / p.volume
    assert np.all(np.diag(K) <= np.diag(affine) * (1 + 1e-12))
    assert np.all(np.diag(K) > 0.5 * np.diag(affine))


def test_no_spanning_cluster_gives_zero():
    # two halves of a lattice separated by a gap along z
    p = synthetic.simple_cubic((3, 3, 6), periodic=False)
    pos = p.positions.copy()
    pos[pos[:, 2] > 3 * 2 * R - 1e-9, 2] += 0.5 * R
    q = Packing(pos, p.radii, p.material, p.materials, p.box_lo, p.box_hi + [0, 0, 0.5 * R],
                p.periodic)
    res = solve_walls(q, build_network(q, "bob"))
    assert res.k_eff == 0.0 and res.k_planes == 0.0
    assert "no spanning" in res.note
    assert res.n_spanning == 0
    # periodic: isolated particles only
    iso = synthetic.simple_cubic(3, overlap=-0.1 * R, periodic=True)
    rp = solve_periodic(iso, build_network(iso, "bob"))
    assert rp.k_eff == 0.0 and np.all(rp.tensor == 0) and rp.note


def test_percolation_just_above_and_below():
    # a chain with one link just touching / just open
    for ov, conducts in ((1e-12 * R, True), (-1e-12 * R, False)):
        radii = np.full(5, R)
        p = synthetic.chain(radii, overlap=DELTA)
        pos = p.positions.copy()
        pos[3:, 2] += DELTA - ov  # the 3rd link now overlaps by ov
        q = Packing(pos, radii, p.material, p.materials, p.box_lo, p.box_hi + [0, 0, DELTA - ov],
                    p.periodic)
        res = solve_walls(q, build_network(q, "bob"))
        assert np.isfinite(res.k_eff)
        assert (res.k_eff > 0) == conducts


def test_tiny_overlaps_are_finite():
    p = synthetic.simple_cubic(4, overlap=1e-12 * R, periodic=True)
    res = solve_periodic(p, build_network(p, "bob"))
    # positions of ~1e-2 m resolve overlaps to ~1e-18 m, i.e. 1e-3 of this overlap;
    # a ~ sqrt(delta) halves that relative error
    assert np.isfinite(res.k_eff) and res.residual < 1e-8
    assert res.k_eff == pytest.approx(sc_expected(1.0, delta=1e-12 * R), rel=2e-3)


def test_zero_conductivity_material_and_rattlers():
    p = synthetic.simple_cubic((4, 4, 6), periodic=True, layers=(1.0, 0.0))
    net = build_network(p, "bob")
    res = solve_periodic(p, net)
    base = sc_expected(1.0)
    # the k = 0 layers cut every z path; the in-plane layers still conduct
    assert res.tensor[2, 2] == 0.0
    assert res.tensor[0, 0] == pytest.approx(0.5 * base, rel=1e-9)
    assert res.n_rattlers == p.n_particles // 2
    # Yun-Evans with air: an adiabatic particle still kills its edges
    rw = solve_walls(p, build_network(p, "yun-evans"), axis="z")
    assert rw.k_eff == 0.0 and rw.note


def test_many_rattlers_are_dropped_and_counted():
    p = synthetic.simple_cubic((3, 3, 5), periodic=False)
    rng = np.random.default_rng(0)
    extra = rng.uniform(0.1, 0.9, (200, 3)) * p.box_lengths + p.box_lo
    # tiny particles in the pores touch nothing
    extra = extra[np.min(np.linalg.norm(extra[:, None] - p.positions[None], axis=2), axis=1) > 1.3 * R]
    pos = np.vstack([p.positions, extra])
    rad = np.concatenate([p.radii, np.full(len(extra), 0.05 * R)])
    q = Packing(pos, rad, np.zeros(len(rad), int), p.materials, p.box_lo, p.box_hi, p.periodic)
    ref = solve_walls(p, build_network(p, "bob"))
    res = solve_walls(q, build_network(q, "bob"), method="jacobi")
    assert res.n_rattlers >= len(extra) - 5
    assert res.k_eff == pytest.approx(ref.k_eff, rel=1e-9)


def test_bad_inputs():
    mats = synthetic.simple_cubic(3).materials
    good = dict(positions=np.zeros((2, 3)) + [[0, 0, 0], [1e-3, 0, 0]], radii=[5e-4, 5e-4],
                material=[0, 0], materials=mats, box_lo=[-1e-3] * 3, box_hi=[2e-3] * 3,
                periodic=False)
    with pytest.raises(PackingError, match="radius"):
        Packing(**{**good, "radii": [np.nan, 5e-4]}).validate()
    with pytest.raises(PackingError, match="radius"):
        Packing(**{**good, "radii": [-1e-4, 5e-4]}).validate()
    with pytest.raises(PackingError, match="duplicate"):
        Packing(**good, ids=[7, 7]).validate()
    with pytest.raises(PackingError, match="empty"):
        Packing(**{**good, "positions": np.zeros((0, 3)), "radii": [], "material": []}).validate()
    bad_c = Contacts([0], [5], [1e-6], [[1e-3, 0, 0]])
    with pytest.raises(PackingError, match="does not exist"):
        Packing(**good, contacts=bad_c).validate()
    with pytest.raises(PackingError, match="a contact joins particle id 8 to itself"):
        Packing(**good, ids=[7, 8], contacts=Contacts([1], [1], [1e-6], [[0, 0, 0]])).validate()
    p = synthetic.simple_cubic(3)
    with pytest.raises(ConfigError, match="law"):
        build_network(p, "nonsense")
    with pytest.raises(ConfigError, match="conductivity"):
        build_network(p, "bob", conductivity={"glass": -1})
    with pytest.raises(ConfigError, match="no material"):
        build_network(p, "bob", conductivity={"steel": 1})
    with pytest.raises(ConfigError, match="boundary"):
        measure(p, build_network(p, "bob"), boundary="sideways")


def test_solver_nonconvergence_is_an_error():
    # 12^3 unknowns: more than AMG's coarsest level, so it must iterate
    p = synthetic.simple_cubic(12, periodic=True)
    A = build_network(p, "bob").laplacian()[1:, 1:]
    b = np.random.default_rng(0).normal(size=A.shape[0])
    for method in ("amg", "jacobi", "gauss-seidel"):
        with pytest.raises(SolverError, match="did not converge"):
            solve(A, b, method=method, rtol=1e-14, maxiter=2)
    # a tolerance far below round-off stalls CG: a SolverError, not the ZeroDivisionError
    # of p.Ap underflowing to 0
    # a tolerance far below round-off is refused: CG either "converged" on its updated
    # residual or broke down (p.Ap = 0, a ZeroDivisionError) by chance
    chain = synthetic.chain([1e-3] * 40)
    for rtol in (1e-300, 1e-20):
        with pytest.raises(ConfigError, match="double precision"):
            solve_walls(chain, build_network(chain, "bob"), method="jacobi", rtol=rtol)
    # an unpruned isolated node is refused, not turned into NaN
    with pytest.raises(SolverError, match="diagonal"):
        solve(sp.csr_matrix((3, 3)), np.ones(3), method="direct")


@pytest.mark.parametrize("method", ["jacobi", "amg", "amg-sa", "auto"])
@pytest.mark.parametrize("contrast", [4.5, 1e6])
def test_flux_monitor_bounds_the_k_error(method, contrast):
    # two materials at random, above the direct limit so 'auto' iterates
    p = synthetic.jittered_packing(17, seed=8, periodic=False)
    rng = np.random.default_rng(1)
    mats = p.materials + [("rubber", dict(p.materials[0][1], conductivity=1.0 / contrast))]
    q = Packing(p.positions, p.radii, (rng.random(p.n_particles) < 0.3).astype(int), mats,
                p.box_lo, p.box_hi, p.periodic)
    net = build_network(q, "yun-evans")
    ref = solve_walls(q, net, method="direct")
    full = solve_walls(q, net, method=method, rtol=1e-12)
    fast = solve_walls(q, net, method=method, rtol=1e-12, ktol=1e-7)
    assert abs(fast.k_eff - ref.k_eff) <= 1e-6 * ref.k_eff
    assert abs(full.k_eff - ref.k_eff) <= 1e-9 * ref.k_eff
    if method != "auto":
        assert fast.iterations <= full.iterations
    elif contrast < 10:
        # above the direct limit with a monitor: Jacobi-CG; without: classical AMG
        assert fast.solver == "jacobi" and full.solver == "amg"


def test_direct_refuses_a_cluster_hanging_on_a_vanishing_link():
    # three strongly coupled nodes tied to the hot wall by one link of 1e-14: the exact
    # answer is every node at T_hot, and no factorisation gets within 1e-2 of it; the
    # solve must say so, whatever its backward error (a small one accepted it)
    from pyetc.etc import reduced_system

    i, j = np.array([0, 1, 0]), np.array([1, 2, 3])
    free = np.array([True, True, True, False])
    for w in (1e-10, 1e-14):
        A, b, _ = reduced_system(4, i, j, np.array([1.0, 1.0, w]), free, np.array([0, 0, 0, 1.0]))
        with pytest.raises(SolverError, match="relative residual"):
            solve(A, b, method="direct")
    # while an exact solve whose right-hand side a 1e-8 contrast makes small is accepted
    pw = synthetic.simple_cubic((4, 4, 6), periodic=False, layers=(1.0, 1e-8))
    rw = solve_walls(pw, build_network(pw, "bob"), method="direct")
    assert rw.residual > 1e-8 and rw.flux_balance < 1e-6


@pytest.mark.parametrize("contrast", [1e-9, 1e-12, 1e-14, 1e12, 1e14])
def test_direct_walls_exact_across_layers_at_high_contrast(contrast):
    # heat across a layered lattice between walls: the series mean. b - A x has a floor
    # of about eps / contrast relative to b (A's diagonal rounds the weak links away),
    # which refused contrasts from 1e9 on and left k_eff 3e-3 off at 1e14; refined with
    # the edge-form residual the direct solve is exact to round-off
    p = synthetic.simple_cubic(6, periodic=True, layers=(1.0, contrast))
    res = measure(p, build_network(p, "bob"), method="direct")
    series = sc_expected(1.0) * 2 * contrast / (1 + contrast)
    assert res.k_eff == pytest.approx(series, rel=1e-10)
    assert res.flux_balance < 1e-10
    # the same cluster hanging on a 1e-14 link that the bare matrix cannot resolve is
    # exact when the solver is told the links to the fixed nodes
    from pyetc.etc import fixed_conductance, reduced_system

    i, j = np.array([0, 1, 0]), np.array([1, 2, 3])
    free = np.array([True, True, True, False])
    H = np.array([1.0, 1.0, 1e-14])
    A, b, _ = reduced_system(4, i, j, H, free, np.array([0, 0, 0, 1.0]))
    x = solve(A, b, method="direct", leak=fixed_conductance(4, i, j, H, free)).x
    np.testing.assert_allclose(x, 1.0, rtol=1e-12)


def test_conductivity_near_the_float_limit_is_not_zero():
    # k_i + k_j overflowed to inf at 1e308, k_h became 0 and k_eff 0 with the note
    # "no spanning cluster"; bob is linear in k, so k_eff scales with it
    assert laws.harmonic_mean(1e308, 1e308) == 1e308
    assert laws.harmonic_mean(1e308, 1e300) == pytest.approx(2e300, rel=1e-7)
    p = synthetic.simple_cubic(4, periodic=False)
    big = solve_walls(p, build_network(p, "bob", conductivity={"glass": 1e308}))
    assert big.k_eff == pytest.approx(1e308 * sc_expected(1.0), rel=1e-10)
    assert "no spanning" not in big.note
    # yun-evans' k_h / k_f overflows there: refused naming the conductivity (it gave
    # k_eff 0.11 W/(m K) with overflow warnings), and 1e200 still computes
    with pytest.raises(ConfigError, match=r"field 'conductivity.glass'.*overflow"):
        build_network(p, "yun-evans", conductivity={"glass": 1e308})
    assert build_network(p, "yun-evans", conductivity={"glass": 1e200}).H.max() > 1e190


def test_flux_balance_is_relative_at_tiny_conductivities():
    # divided by a floor of 1e-300 rather than by the heat flows, it read 5e-20 at
    # k ~ 1e-300 whatever the balance; the same network scaled keeps the same balance
    p = synthetic.jittered_packing(6, seed=3, periodic=False)
    ref = solve_walls(p, build_network(p, "bob"), method="jacobi", rtol=1e-4)
    tiny = solve_walls(p, build_network(p, "bob", conductivity={"glass": 1e-300}),
                       method="jacobi", rtol=1e-4)
    assert ref.flux_balance > 1e-12
    assert tiny.flux_balance == pytest.approx(ref.flux_balance, rel=1e-3)


def test_amg_sa_repeats_bit_for_bit_and_leaves_the_global_rng_alone():
    # pyamg draws its spectral-radius estimates from numpy's global generator; k_eff
    # changed in the 11th digit with the generator's state before the setup was seeded
    p = synthetic.jittered_packing(10, seed=2, periodic=False)
    net = build_network(p, "bob")
    got = []
    for seed in (1, 2):
        np.random.seed(seed)
        got.append(solve_walls(p, net, method="amg-sa", rtol=1e-8).temperatures)
        # the caller's random stream is where it would have been without the solve
        after = np.random.random()
        np.random.seed(seed)
        assert after == np.random.random()
    np.testing.assert_array_equal(got[0], got[1])


@pytest.mark.parametrize("method", ["jacobi", "amg-sa"])
def test_flux_monitor_holds_for_walls_symmetric_about_zero(method):
    # a near-uniform lattice between walls at +1 and -1 degC: solved from the mean
    # temperature, its two wall heat flows agreed by symmetry at iteration 2 and Jacobi
    # stopped there (residual 0.49, a SolverError); the unknowns are now temperatures
    # above the cold wall, starting at 0
    from pyetc.network import Network

    p = synthetic.simple_cubic((8, 8, 30), periodic=False)
    net0 = build_network(p, "bob")
    H = net0.H * (1 + 1e-6 * np.random.default_rng(0).standard_normal(net0.H.size))
    net = Network(net0.n, net0.i, net0.j, H, net0.branch, net0.overlap, net0.a, net0.params)
    ref = solve_walls(p, net, method="direct", t_hot=1.0, t_cold=-1.0)
    fast = solve_walls(p, net, method=method, t_hot=1.0, t_cold=-1.0, ktol=1e-6)
    assert abs(fast.k_eff / ref.k_eff - 1) <= 1e-6
    assert fast.flux_balance <= 1e-6
    # k_eff does not depend on an offset added to both wall temperatures
    shifted = solve_walls(p, net, method=method, t_hot=5.0, t_cold=3.0, ktol=1e-6)
    assert shifted.iterations == fast.iterations
    assert shifted.k_eff == pytest.approx(fast.k_eff, rel=1e-12)
    assert np.nanmax(np.abs(shifted.temperatures - 4.0 - fast.temperatures)) < 1e-9
    # so does a residual-stopped solve: walls at 301 / 300 K made the right-hand side
    # 300 times larger and the same rtol 300 times looser (error 4.8e-6 against 5e-9)
    kelvin = solve_walls(p, net, method=method, t_hot=301.0, t_cold=300.0, rtol=1e-8)
    unit = solve_walls(p, net, method=method, t_hot=1.0, t_cold=0.0, rtol=1e-8)
    assert kelvin.iterations == unit.iterations
    assert kelvin.k_eff == pytest.approx(unit.k_eff, rel=1e-12)
    assert abs(kelvin.k_eff / ref.k_eff - 1) < 1e-7


@pytest.mark.parametrize("engine", ["liggghts", "yade"])
def test_real_dem_packing_network_below_affine(engine):
    from pathlib import Path

    from pyetc.analytic.parallel_column import contact_list_etc
    from pyetc.engines import driver

    p = driver(engine).read_output(Path(__file__).parent / "data" / engine)
    net = build_network(p, "bob", radius="hertz")
    K = solve_periodic(p, net).tensor
    affine = contact_list_etc(p, radius="hertz")["tensor"]
    # the affine (parallel-column contact-list) estimate bounds the network from above
    assert np.all(np.diag(K) <= np.diag(affine) * (1 + 1e-9))
    assert np.all(np.diag(K) > 0.5 * np.diag(affine))
    # walls and periodic agree to within the wall effect of a small packing
    w = solve_walls(p, net, axis="z")
    assert w.flux_balance < 1e-8
    assert w.k_eff == pytest.approx(K[2, 2], rel=0.35)


def test_dense_monodisperse_dem_packing_close_to_affine():
    from pathlib import Path

    from pyetc.analytic.parallel_column import contact_list_etc
    from pyetc.packing import read_packing

    p = read_packing(Path(__file__).parent / "data" / "packings" / "mono-glass-liggghts.h5")
    K = solve_periodic(p, build_network(p, "bob", radius="hertz")).tensor
    ratio = np.diag(K) / np.diag(contact_list_etc(p, radius="hertz")["tensor"])
    # physics spec: network <= affine, about 0.97-0.99 of it for a dense packing; this
    # frictional packing (Z = 3.8 with rattlers, 10 kPa) is less affine: 0.947 on all axes
    assert np.all(ratio <= 1.0)
    assert np.all(ratio > 0.92)
    assert np.ptp(ratio) < 0.01  # isotropic


def test_liggghts_law_records_the_lens_radius_it_uses():
    # eq. N5 is built on a_g whatever --radius asks for; the record must say so
    p = synthetic.simple_cubic(3, overlap=1e-5, periodic=True)
    lens = build_network(p, "liggghts", radius="lens")
    asked_hertz = build_network(p, "liggghts", radius="hertz")
    np.testing.assert_array_equal(asked_hertz.H, lens.H)
    np.testing.assert_array_equal(asked_hertz.a, lens.a)
    assert asked_hertz.params["radius"] == "lens"
    assert asked_hertz.params["radius_requested"] == "hertz"
    assert lens.params["radius_requested"] == "lens"
    bob = build_network(p, "bob", radius="hertz")
    assert bob.params["radius"] == "hertz"
    assert not np.allclose(bob.a, lens.a)           # a_H and a_g do differ here


@pytest.mark.parametrize("name", ["mono-glass-liggghts.h5", "R4-glass-rubber-liggghts.h5"])
def test_walls_on_a_periodic_packing_read_its_periodic_conductivity(name):
    """The walls' boundary band (eq. M0) decides how far held particles reach into the
    bed.  A band of two radii held rubber spheres of R_D 4 a third of the height deep:
    walls read 47-59 % above the periodic diagonal (one-size glass 5-7 %), so the
    walls k_eff of the size-ratio study grew with R_D through the measurement alone.
    With the particles the face cuts (band 1) both are within 15 % on every axis (R_D 4
    y +13 %: its cell is 2.5-2.7 rubber diameters wide) and 6 % on average."""
    from pathlib import Path

    from pyetc.packing import read_packing

    p = read_packing(Path(__file__).parent / "data" / "packings" / name)
    net = build_network(p, "bob", radius="hertz")
    K = np.diag(solve_periodic(p, net).tensor)
    walls = np.array([solve_walls(p, net, axis=a).k_eff for a in "xyz"])
    assert np.all(np.abs(walls / K - 1) < 0.15)
    assert abs(np.mean(walls / K) - 1) < 0.07


def test_the_spanning_flag_follows_the_heat_axis_and_the_walls_band():
    from pyetc.commands.etc import compute
    from pyetc.metrics import spanning_cluster
    from pyetc.packing import replace

    # conducting layers along x: heat flows along x, not along z (the flag tested z)
    p = synthetic.simple_cubic(4, periodic=False, layers=(1.0, 0.0))
    res, _, summary = compute(p, law="bob", axis="x", conductive="a")
    span = summary["metrics"]["spanning_cluster"]
    assert res.k_eff > 0 and span["spanning"] and span["axis"] == "x"
    assert not compute(p, law="bob", axis="z", conductive="a")[2]["metrics"][
        "spanning_cluster"]["spanning"]
    # a chain whose bottom sphere lies 1.5 radii above the bottom face: no particle
    # in the walls' band, k_eff = 0, and no spanning cluster (the flag's band was 2 r)
    c = synthetic.chain([1e-3] * 6, overlap=1e-6)
    lifted = replace(c, box_lo=c.box_lo - [0, 0, 0.5e-3])
    res = solve_walls(lifted, build_network(lifted, "bob"))
    assert res.k_eff == 0.0
    assert not spanning_cluster(lifted, np.ones(6, bool))["spanning"]
    assert spanning_cluster(c, np.ones(6, bool))["spanning"]
    # --band 2 holds the lifted end sphere: the walls conduct, and the flag follows
    res, _, summary = compute(lifted, law="bob", band=2.0)
    span = summary["metrics"]["spanning_cluster"]
    assert res.k_eff > 0 and res.band == 2.0 and span["spanning"] and span["band"] == 2.0


def test_a_lattice_layer_on_a_periodic_face_is_named_when_a_face_holds_nothing():
    from pyetc.fem import compare

    # sites at z = 0: the layer on the face wraps to the bottom set, the top band of one
    # radius holds nothing; the note blamed "a box larger than the bed"
    p = compare.lattice_packing("sc", 2e-3, 1.0005e-3)
    res = solve_walls(p, build_network(p, "bob"))
    assert res.k_eff == 0.0 and "lattice layer on the periodic face" in res.note
    assert "top face" in res.note and "bottom" not in res.note.split("face")[0]
    assert solve_walls(p, build_network(p, "bob"), band=2.0).k_eff > 0


def test_walls_length_ignores_band_particles_outside_the_spanning_cluster():
    # a column of 12 spheres joins the walls; a floating 3x3x3 cube sits with its
    # bottom layer inside the bottom band. Exact: 11 contacts in series over 11 spacings,
    # k = H s / A whatever else lies in the bands
    r = 1e-3
    s = 2 * r - 1e-5
    L = 12 * s
    g = np.stack(np.meshgrid(*[np.arange(3)] * 3, indexing="ij"), -1).reshape(-1, 3)
    cube = (g + [1.0, 1.0, 0.45]) * s      # bottom layer at 0.45 s: in the band (centre < r)
    col = np.column_stack([np.full(12, 6.5 * s), np.full(12, 6.5 * s), (np.arange(12) + 0.5) * s])
    pos = np.vstack([cube, col])
    mat = [synthetic._material("glass", 1.0)]
    p = Packing(pos, np.full(len(pos), r), np.zeros(len(pos), int), mat, [0, 0, 0], [L] * 3,
                [True, True, False])
    net = build_network(p, "bob")
    res = measure(p, net, boundary="walls", axis="z")
    assert res.n_spanning == 12 and res.n_components_dropped == 1
    assert res.length == pytest.approx(11 * s, rel=1e-12)
    assert res.k_eff == pytest.approx(net.H[0] * s / L ** 2, rel=1e-9)


def test_planes_unmeasurable_in_a_short_chain_are_nan_not_zero():
    p = synthetic.chain([1e-3] * 10, overlap=1e-6)
    res = measure(p, build_network(p, "bob"))
    assert res.k_eff > 0
    assert res.n_planes == 0 and np.isnan(res.k_planes)


def test_chi_pair_value_wins_over_the_all_pairs_value_in_either_order():
    from pyetc.laws import chi_matrix

    mats = [("glass", {"preset": "glass-bead"}), ("rubber", {"preset": "rubber"})]
    for order in (("chi.glass-rubber", "*"), ("*", "chi.glass-rubber")):
        over = {k.removeprefix("chi."): {"*": 0.8, "chi.glass-rubber": 0.4}[k] for k in order}
        chi = chi_matrix(mats, over)
        assert chi[0, 1] == chi[1, 0] == 0.4 and chi[0, 0] == chi[1, 1] == 0.8


def _near_percolation(n=17, k_rubber=1e-12):
    """A walls cube of jittered spheres, 70 % rubber by number: glass clusters joined
    only through rubber links (the solvers' hard case)."""
    from pyetc.neighbors import contacts_from_geometry
    from pyetc.packing import Packing

    p = synthetic.jittered_packing(n, seed=8, periodic=False)
    mat = (np.random.default_rng(1).random(p.n_particles) < 0.7).astype(int)
    mats = [synthetic._material("glass", 1.0), synthetic._material("rubber", k_rubber, "rubber")]
    q = Packing(p.positions, p.radii, mat, mats, p.box_lo, p.box_hi, p.periodic)
    q.contacts = contacts_from_geometry(q.positions, q.radii, q.box_lo, q.box_hi, q.periodic)
    return q


def test_a_solution_that_misses_the_heat_balance_is_refused_or_solved_directly():
    from pyetc.errors import SolverError
    from pyetc.etc import measure

    p = _near_percolation()
    net = build_network(p, "bob")
    direct = measure(p, net, method="direct")
    # below percolation k_eff is proportional to the rubber's conductivity
    ref = measure(p, build_network(_near_percolation(k_rubber=1e-8), "bob"), method="direct")
    assert direct.k_eff == pytest.approx(ref.k_eff * 1e-4, rel=1e-3)
    raw = measure(p, net, method="jacobi", ktol=1e-8, check_balance=False)
    assert raw.flux_balance > 1e-2 and abs(raw.k_eff / direct.k_eff - 1) > 0.1
    with pytest.raises(SolverError, match="heat in and out"):
        measure(p, net, method="jacobi", ktol=1e-8)
    auto = measure(p, net, method="auto", ktol=1e-8)
    assert auto.solver == "direct" and "solved directly" in auto.note
    assert auto.k_eff == pytest.approx(direct.k_eff, rel=1e-12)


def test_walls_on_a_periodic_packing_with_unwrapped_centres():
    p = synthetic.jittered_packing(8, seed=5, jitter=0.15)
    ref = measure(p, build_network(p, "bob"))
    shift = np.random.default_rng(3).integers(-2, 3, size=p.positions.shape) * p.box_lengths
    q = Packing(p.positions + shift, p.radii, p.material, p.materials, p.box_lo, p.box_hi,
                p.periodic, contacts=p.contacts)
    got = measure(q, build_network(q, "bob"))
    assert ref.k_eff > 0 and got.k_eff == pytest.approx(ref.k_eff, rel=1e-10)
    assert got.n_spanning == ref.n_spanning


def test_an_empty_boundary_band_is_named_and_extreme_conductivities_survive():
    from pyetc.laws import harmonic_mean

    p = synthetic.simple_cubic((3, 3, 5), periodic=False)
    q = Packing(p.positions, p.radii, p.material, p.materials, p.box_lo,
                p.box_hi + np.array([0, 0, 10 * p.radii.max()]), p.periodic, contacts=p.contacts)
    res = measure(q, build_network(q, "bob"))
    assert res.k_eff == 0 and "top face" in res.note
    assert harmonic_mean(1e-170, 1e-170) == pytest.approx(1e-170)
    assert harmonic_mean(1e160, 1e160) == pytest.approx(1e160)
    assert harmonic_mean(0.0, 0.0) == 0.0 and harmonic_mean(0.0, 1.0) == 0.0


def test_planes_skip_windows_with_one_lattice_layer():
    import warnings

    p = synthetic.simple_cubic((3, 3, 8), overlap=-0.1 * 1e-3, periodic=False)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a singular fit warns (RankWarning)
        r = measure(p, build_network(p, "yun-evans"))
    assert r.k_planes == pytest.approx(r.k_eff, rel=1e-9)


def test_yun_evans_notes_particles_no_better_than_the_fluid(tmp_path, capsys):
    from pyetc.cli import main

    p = synthetic.jittered_packing(5, seed=2, periodic=False)
    assert build_network(p, "yun-evans").params["note"] == ""
    low = build_network(p, "yun-evans", conductivity={"glass": 0.05})
    assert "glass" in low.params["note"] and "not reliable" in low.params["note"]
    # vacuum, another law or an adiabatic (k = 0) material: nothing to note
    assert build_network(p, "yun-evans", conductivity={"glass": 0.05},
                         fluid_conductivity=0.0).params["note"] == ""
    assert build_network(p, "yun-evans", conductivity={"glass": 0.0}).params["note"] == ""
    path = tmp_path / "p.h5"
    p.write(path)
    out = tmp_path / "etc.json"
    assert main(["etc", str(path), "--conductivity", "glass=0.05", "-o", str(out)]) == 0
    assert "not reliable" in capsys.readouterr().out
    import json
    assert "not reliable" in json.loads(out.read_text())["note"]
    # nothing conducts: no system was solved, and the line names no solver
    # (it read "solver , residual nan")
    assert main(["etc", str(path), "--law", "bob", "--fluid-conductivity", "0",
                 "--conductivity", "glass=0"]) == 0
    line = capsys.readouterr().out.splitlines()[0]
    assert line.endswith("0 of 125 particles conduct") and "solver" not in line


def test_spheres_touching_within_round_off_are_not_contacts_in_the_network_either():
    # the packing's contact list drops overlaps within round-off of zero; the
    # network made 224 edges of them (k_eff 7e-8 against none)
    p = synthetic.simple_cubic((4, 4, 6), overlap=1e-17, periodic=False)
    assert len(p.contacts) == 0
    for radius in ("hertz", "lens"):
        net = build_network(p, "bob", radius=radius)
        assert net.i.size == 0, radius
        # and a law without near contacts counts none (it counted the touching pairs)
        assert net.params["n_near_contacts"] == 0 and net.params["n_contacts"] == 0
    assert solve_walls(p, build_network(p, "bob")).k_eff == 0.0
    # the fluid still conducts across the touching gaps
    assert build_network(p, "yun-evans").i.size > 0


def test_liggghts_law_on_a_round_off_overlap_and_an_unused_conductor():
    from pyetc.materials import PRESETS
    from pyetc.packing import replace

    # a chain whose second gap overlaps by round-off only: no contact for any radius
    # choice (the liggghts law's hertz-to-lens switch conducted through it)
    z = np.array([R, 3 * R - 1e-6, 5 * R - 1e-6 - 5e-18])
    c = synthetic.chain([R, R, R])
    p = Packing(np.column_stack([np.zeros(3), np.zeros(3), z]), np.full(3, R), np.zeros(3, int),
                c.materials, [-R, -R, 0], [R, R, z[-1] + R], [False] * 3)
    for radius in ("hertz", "lens"):
        assert solve_walls(p, build_network(p, "liggghts", radius=radius)).k_eff == 0.0
    # electrical: a listed but unused better conductor does not make insulators of the
    # materials present (both were cut, the tensor all 0)
    q = synthetic.simple_cubic(4, overlap=1e-6, periodic=True, layers=(1.0, 0.25))
    ref = solve_periodic(q, build_network(q, "electrical")).tensor
    more = replace(q, materials=list(q.materials) + [("chrome", dict(PRESETS["chrome-ball"]))])
    more.contacts = q.contacts
    net = build_network(more, "electrical")
    np.testing.assert_allclose(solve_periodic(more, net).tensor, ref, rtol=1e-12)
    assert net.params["conductivity"]["a"] > 0


def test_periodic_heat_balance_is_checked_on_every_conducting_column():
    # glass prisms along z in rubber 1e-13 times poorer: the x and y solves are nearly
    # singular; Gauss-Seidel returned K_xx 64 x the direct value, accepted because only
    # the z column's balance was checked
    p0 = synthetic.tile(read_packing_data("mono-glass-liggghts.h5"), (2, 2, 1))
    L = p0.box_lengths
    x = np.mod(p0.positions - p0.box_lo, L)
    prism = (np.mod(x[:, 0], L[0] / 2) < 0.3 * L[0]) & (np.mod(x[:, 1], L[1] / 2) < 0.3 * L[1])
    from pyetc.packing import replace

    p = replace(p0, material=np.where(prism, 0, 1))
    net = build_network(p, "bob", conductivity={"glass": 1.0, "rubber": 1e-13})
    with pytest.raises(SolverError, match="heat in and out"):
        measure(p, net, boundary="periodic", method="gauss-seidel")
    # a cell that conducts along x and y only (a glass slab, adiabatic rubber): its z
    # column is round-off and must not be checked (it was, and refused a right tensor)
    slab = replace(p0, material=np.where(x[:, 2] < 0.35 * L[2], 0, 1))
    res = measure(slab, build_network(slab, "bob", conductivity={"rubber": 0.0}),
                  boundary="periodic")
    assert res.tensor[0, 0] > 0 and res.tensor[2, 2] == 0.0 and res.flux_balance < 1e-8


def read_packing_data(name):
    from pathlib import Path

    from pyetc.packing import read_packing

    return read_packing(Path(__file__).parent / "data" / "packings" / name)


def test_an_effective_zone_too_wide_for_the_cell_is_an_option_error(tmp_path, capsys):
    # the cell holds its contacts; epsilon 2 does not fit it: exit 2 naming epsilon, not
    # exit 3 "inconsistent packing"
    from pyetc.cli import main

    path = tmp_path / "p.h5"
    synthetic.simple_cubic(3).write(path)
    assert main(["etc", str(path), "--param", "epsilon=2", "--boundary", "periodic"]) == 2
    err = capsys.readouterr().err
    assert "field 'epsilon'" in err and "lower it" in err and "(got 2.0)" in err
    assert main(["etc", str(path), "--param", "epsilon=0.4", "--boundary", "periodic"]) == 0


def test_yun_evans_at_extreme_conductivity_ratios():
    # ln(alpha^2) overflowed beyond alpha ~ 1e154 and dropped every edge
    p = synthetic.simple_cubic(3, periodic=True)
    k = [solve_periodic(p, build_network(p, "yun-evans", fluid_conductivity=kf)).k_eff
         for kf in (1e-60, 1e-160)]
    assert k[1] > 0 and k[1] == pytest.approx(k[0], rel=1e-3)
    # a huge chi: infinitely conductive cylinders, the core alone, without an overflow
    # warning (one was printed for chi 1e300)
    import warnings

    from pyetc.laws import yun_evans, yun_evans_core
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        H = yun_evans(1e-3, 1e-3, 1.0, 1.0, 1e-5, -1e-9, chi=1e300)
    assert H == pytest.approx(yun_evans_core(1e-3, 1.0, 1e-5, -1e-9, 0.026, 1e300), rel=1e-15)


def test_every_plane_carries_the_whole_heat_flow():
    # M2: a plane with held boundary particles on its far side missed the heat they take
    # up (Q_m/Q 0.42 at the first plane of this packing, k_planes 3 % low)
    p = read_packing_data("mono-glass-liggghts.h5")
    net = build_network(p, "bob")
    r = solve_walls(p, net)
    x = p.wrapped_positions()
    T = r.temperatures
    ok = np.isfinite(T[net.i]) & np.isfinite(T[net.j])
    i, j, H, l = net.i[ok], net.j[ok], net.H[ok], net.branch[ok]
    q = H * (T[i] - T[j])
    zi = x[i, 2]
    zj = zi + l[:, 2]
    wrap = np.abs((x[j, 2] - x[i, 2]) - l[:, 2]) > 0.5 * p.box_lengths[2]
    down = np.where(zj > zi, -q, q)
    Q = 0.5 * (r.q_in + r.q_out)
    for z in r.plane_positions:
        cross = ~wrap & (np.minimum(zi, zj) < z) & (np.maximum(zi, zj) >= z)
        assert np.sum(down[cross]) == pytest.approx(Q, rel=1e-9)
    assert r.n_planes == 50 and abs(r.k_planes / r.k_eff - 1) < 0.06


def test_walls_refuse_a_band_or_plane_count_that_selects_nothing():
    p = synthetic.simple_cubic(3, periodic=False)
    net = build_network(p, "bob")
    for kw in ({"band": float("nan")}, {"band": -1.0}, {"n_planes": 0}):
        with pytest.raises(ConfigError):
            solve_walls(p, net, **kw)


@pytest.mark.parametrize("n", [2, 3, 4])
@pytest.mark.parametrize("axis", ["x", "z"])
def test_planes_of_a_bed_a_few_layers_thick(n, axis):
    # two to four lattice layers: too few free particles for a window's gradient, so
    # the fit takes the held ones too (k_planes came out NaN when it did not)
    p = synthetic.simple_cubic(n, periodic=False)
    r = solve_walls(p, build_network(p, "bob"), axis=axis)
    assert r.n_planes == 50 and r.k_planes == pytest.approx(r.k_eff, rel=1e-12)


def test_engine_radius_takes_the_engine_s_contact_areas():
    """--radius engine: a = sqrt(A / pi) of the dumped contactArea (eq. N3's lens area in
    LIGGGHTS), so on a LIGGGHTS run it is the lens radius of the engine's overlaps, and a
    packing whose contacts carry no engine area is refused."""
    from pathlib import Path

    from pyetc.engines import liggghts

    p = liggghts.read_output(Path(__file__).parent / "data" / "liggghts")
    assert np.isfinite(p.contacts.area).all() and len(p.contacts) > 100
    eng = build_network(p, "bob", radius="engine")
    lens = build_network(p, "bob", radius="lens")
    touching = eng.a > 0
    assert touching.sum() == len(p.contacts)
    np.testing.assert_allclose(eng.a, lens.a, rtol=1e-9)
    np.testing.assert_allclose(eng.H, lens.H, rtol=1e-9)
    assert eng.params["radius"] == "engine"
    # an area the engine reported differently moves the conductance with it
    p.contacts.area = p.contacts.area * 4.0
    doubled = build_network(p, "bob", radius="engine")
    np.testing.assert_allclose(doubled.a[touching], 2.0 * eng.a[touching], rtol=1e-12)
    # a packing from geometry alone has no engine areas
    g = synthetic.simple_cubic(3, overlap=1e-5, periodic=True)
    with pytest.raises(ConfigError, match="no engine contact area") as exc:
        build_network(g, "bob", radius="engine")
    assert exc.value.field == "radius"


def test_an_unknown_contact_radius_is_refused():
    p = synthetic.simple_cubic(3, overlap=1e-5, periodic=True)
    with pytest.raises(ConfigError, match="unknown contact radius") as exc:
        build_network(p, "bob", radius="hertzian")
    assert exc.value.field == "radius" and exc.value.value == "hertzian"
