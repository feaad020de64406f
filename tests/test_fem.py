"""Tests of the continuum references (pyetc.fem) and their comparison helpers.

Recorded reference values come from ``benchmarks/validate_fem.py --level
fine`` (docs/validation.md): the chain link conductance at a/r = 0.1 from P2
meshes at f = 0.5, 0.25, 0.125 (observed order about 4, Richardson value
H/(2ka) = 0.934171, estimated error below 1e-5 relative).  The f = 0.5 mesh
differs from it by 3.5e-4 relative in that study, so the test allows 1e-3.
"""

import math

import numpy as np
import pytest

import importlib.util

from pyetc.fem import compare  # noqa: E402
from pyetc.fem.axisym import chain_conductance, chain_study  # noqa: E402
from pyetc.fem.lattice import BASES, lattice_geometry  # noqa: E402
from pyetc.fem.richardson import richardson  # noqa: E402
from pyetc.fem.voxel import SphereGeometry, solve_dirichlet, solve_periodic  # noqa: E402

#: the axisymmetric FEM needs the optional 'fem' extra (scikit-fem, gmsh, meshio);
#: the voxel and network tests do not
needs_fem = pytest.mark.skipif(
    not all(importlib.util.find_spec(m) for m in ("skfem", "gmsh", "meshio")),
    reason="scikit-fem, gmsh and meshio (pyetc[fem]) are not installed")

#: fine-study Richardson value of H/(2 k a) for the chain at a/r = 0.1 (see module docstring)
CHAIN_01_H_OVER_BOB = 0.934171


@needs_fem
def test_chain_coarse_mesh_matches_recorded_fine_value():
    res = chain_conductance(0.1, factor=0.5)
    assert res.H_over_bob == pytest.approx(CHAIN_01_H_OVER_BOB, rel=1e-3)
    # the heat entering at the contact disc leaves through the equator disc
    assert res.flux_mismatch < 1e-8


@needs_fem
def test_chain_scales_with_radius_and_conductivity():
    base = chain_conductance(0.2, factor=1.0)
    scaled = chain_conductance(0.2, factor=1.0, radius=2e-3, conductivity=3.0)
    # H = k r f(a/r): same mesh shape, so equal to round-off
    assert scaled.H == pytest.approx(base.H * 2e-3 * 3.0, rel=1e-9)


@needs_fem
def test_chain_refinement_has_high_observed_order():
    # the graded size field must restore the smooth-solution rate despite the
    # s^(1/2) singularity at the disc edge (a uniform mesh would give about 1)
    study = chain_study(0.3, factors=(1.0, 0.5, 0.25))
    assert study.order is not None and study.order > 3.0
    assert study.relative_error_estimate < 1e-4


@needs_fem
def test_chain_approaches_holm_limit_with_log_correction():
    # two spheres touching through a small disc: constriction resistance
    # 1/(2 k a) (Holm), plus a bulk term ln(r/a)/(2 pi k r) that makes
    # 1 - H/(2ka) ~ (1/pi) (a/r) ln(r/a); the coefficient is checked at two
    # small contacts so a wrong solution cannot match both by accident
    for x in (0.01, 0.02):
        h = chain_conductance(x, factor=0.5).H_over_bob
        assert 0.95 < h < 1.0
        coeff = (1.0 - h) / (x * math.log(1.0 / x))
        assert 0.28 < coeff < 0.34


def test_voxel_solid_box_gives_exact_conductivity():
    # a sphere much larger than the box fills it: k_eff = k for both solvers
    geom = SphereGeometry([[0.5, 0.5, 0.5]], 10.0, [0, 0, 0], [1.0, 1.0, 2.0])
    assert solve_dirichlet(geom, 10, conductivity=2.5).k_eff == pytest.approx(2.5, rel=1e-9)
    pgeom = SphereGeometry([[0.5, 0.5, 0.5]], 10.0, [0, 0, 0], [1.0, 1.0, 2.0], periodic=True)
    res = solve_periodic(pgeom, 10, conductivity=2.5)
    assert res.k_eff == pytest.approx(2.5, rel=1e-9)
    assert res.flux_mismatch < 1e-8


def test_voxel_reduced_fcc_cell_equals_full_periodic_cell():
    # the mirror-symmetry reduction to 1/8 of the cell (Dirichlet z faces,
    # insulated sides) must reproduce the fully periodic cell on the same grid
    case = lattice_geometry("fcc", 0.3)
    red = solve_dirichlet(case.geometry, 10)
    s = case.s
    full = SphereGeometry(np.array(BASES["fcc"]) * s, 1.0, [0, 0, 0], [s, s, s], periodic=True)
    per = solve_periodic(full, 20)
    assert case.keff_from_Q(red.Q) == pytest.approx(per.k_eff, rel=1e-7)


@needs_fem
def test_voxel_chain_agrees_with_axisymmetric_fem():
    # independent discretisations of the same chain (measured: -0.40 % at n = 32)
    case = lattice_geometry("chain", 0.5)
    vox = solve_dirichlet(case.geometry, 32)
    H_vox = case.keff_from_Q(vox.Q) / case.network_keff(1.0)
    H_fem = chain_conductance(0.5, factor=0.5).H
    assert H_vox == pytest.approx(H_fem, rel=0.01)
    assert abs(H_vox / H_fem - 1) > 1e-5   # and it is a different method, not a copy


def _lattice_contacts(kind, s, reps=3):
    # reps >= 3: with two cells a pair would touch through both +s and -s
    from scipy.spatial import cKDTree

    basis = np.array(BASES[kind], float)
    cells = np.array([(i, j, k) for i in range(reps) for j in range(reps) for k in range(reps)], float)
    x = (cells[:, None, :] + basis[None, :, :]).reshape(-1, 3) * s
    L = reps * s
    tree = cKDTree(x, boxsize=L)
    d_nn = {"sc": 1.0, "bcc": math.sqrt(3) / 2, "fcc": 1 / math.sqrt(2)}[kind] * s
    pairs = tree.query_pairs(d_nn * 1.01, output_type="ndarray")
    br = x[pairs[:, 1]] - x[pairs[:, 0]]
    br -= L * np.round(br / L)
    return len(x), pairs[:, 0], pairs[:, 1], br, L ** 3


@pytest.mark.parametrize("kind,factor", [("sc", 1.0), ("bcc", 2.0), ("fcc", 4.0)])
def test_lattice_network_factor_matches_network_solve(kind, factor):
    s, H = 2.0e-3, 0.37
    n, i, j, br, V = _lattice_contacts(kind, s)
    k = compare.periodic_network_keff(n, i, j, br, np.full(len(i), H), V)
    assert k == pytest.approx(factor * H / s, rel=1e-10)
    case = lattice_geometry(kind, 0.3, radius=1.0)
    assert case.network_keff(H) == pytest.approx(factor * H / case.s)


def test_sc_bob_network_is_k_a_over_r():
    # physics.md section 7: simple-cubic lattice with bob and a given a: k a / r
    r, a, kk = 1e-3, 2e-4, 1.3
    n, i, j, br, V = _lattice_contacts("sc", 2 * r)
    H = compare.bob_conductance(a, kk, kk)
    assert compare.periodic_network_keff(n, i, j, br, np.full(len(i), H), V) == pytest.approx(kk * a / r)


def test_fit_chi_inverts_yun_evans():
    r, k, a = 1e-3, 1.1, 2e-4
    H = 0.8 * 2 * k * a
    chi = compare.fit_chi(H, r, k, a)
    assert compare.yun_evans_solid_conductance(r, r, k, k, a, chi) == pytest.approx(H, rel=1e-12)
    assert compare.fit_chi(2.1 * k * a, r, k, a) is None


def test_richardson_recovers_order_and_limit():
    h = np.array([0.4, 0.2, 0.1])
    st = richardson(h, 2.0 + 0.3 * h ** 2 + 0.01 * h ** 3)
    assert st.order == pytest.approx(2.0, abs=0.1)
    assert st.extrapolated == pytest.approx(2.0, abs=1e-3)
    assert richardson(h, [1.0, 1.1, 1.0]).order is None   # oscillating: no order claimed


def test_random_packing_is_jammed_and_network_below_affine():
    from pyetc.fem.random_packing import relaxed_packing

    p = relaxed_packing(30, phi_nominal=0.72, radius=1e-3, polydispersity=0.2, seed=1)
    q = relaxed_packing(30, phi_nominal=0.72, radius=1e-3, polydispersity=0.2, seed=1)
    np.testing.assert_array_equal(p.positions, q.positions)
    c = p.contacts
    assert len(c) > 60 and np.all(c.overlap > 0) and p.coordination() > 6
    ri, rj = p.radii[c.i], p.radii[c.j]
    H = compare.bob_conductance(compare.lens_radius(ri, rj, np.linalg.norm(c.branch, axis=1)), 1.0, 1.0)
    k_net = compare.periodic_network_keff(p.n_particles, c.i, c.j, c.branch, H, p.volume)
    k_aff = compare.affine_keff(c.branch, H, p.volume)
    assert 0 < k_net <= k_aff


@needs_fem
def test_cli_validate_chain(tmp_path, capsys):
    import json

    from pyetc.cli import main

    out = tmp_path / "chain.json"
    assert main(["validate", "chain", "--ratios", "0.2", "--level", "coarse", "-o", str(out)]) == 0
    rec = json.loads(out.read_text())[0]
    assert rec["reference_over_bob"] == pytest.approx(0.91702, rel=1e-4)
    assert "bob(a_g)" in capsys.readouterr().out


def test_richardson_order_bounds_tame_near_zero_order():
    # measured SC a/r = 0.2 voxel values (32, 64, 128 cells): observed order 0.18
    h, v = [1 / 32, 1 / 64, 1 / 128], [0.183217, 0.184786, 0.186176]
    free = richardson(h, v)
    tamed = richardson(h, v, order_bounds=(1.0, 2.0))
    assert free.order == pytest.approx(0.175, abs=0.01)
    assert tamed.order_used == 1.0
    assert tamed.extrapolated == pytest.approx(0.186176 + 0.00139, abs=1e-6)
    assert free.extrapolated > tamed.extrapolated + 0.009   # the blow-up the bounds prevent
