"""Tests of the continuum references (pyetc.fem) and their comparison helpers.

Recorded reference values come from ``benchmarks/validate_fem.py --level
fine`` (docs/validation.md): the chain link conductance at a/r = 0.1 from P2
meshes at f = 0.5, 0.25, 0.125 (observed order about 4, Richardson value
H/(2ka) = 0.934171, estimated error below 1e-5 relative).  The f = 0.5 mesh
differs from it by 3.5e-4 relative in that study, so the test allows 1e-3.

The DEM-packing tests use ``tests/data/fem/rubber40.h5`` (LIGGGHTS, 40 rubber
spheres at 40 kPa; see the README there) and the voxel refinement study
recorded below (DEM_VOXEL, DEM_REFERENCE).
"""

import math
import os

import numpy as np
import yaml
import pytest

import importlib.util

from pyetc import laws
from pyetc.errors import ModelError
from pyetc.analytic.parallel_column import contact_list_etc
from pyetc.fem import compare  # noqa: E402
from pyetc.network import build_network
from pyetc.packing import Packing
from pyetc.fem.axisym import chain_conductance, chain_study, pair_conductance  # noqa: E402
from pyetc.fem.lattice import BASES, lattice_geometry  # noqa: E402
from pyetc.fem.richardson import richardson  # noqa: E402
from pyetc.fem.voxel import SphereGeometry, solve_dirichlet, solve_periodic, voxel_study  # noqa: E402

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


@pytest.mark.parametrize("kind,factor", [("sc", 1.0), ("bcc", 2.0), ("fcc", 4.0)])
def test_lattice_network_factor_matches_network_solve(kind, factor):
    # the closed-form lattice factors of pyetc.fem.lattice against pyetc's own
    # periodic network solver on a 3x3x3-cell lattice (spheres just touching)
    s, H = 2.0e-3, 0.37
    d_nn = {"sc": 1.0, "bcc": math.sqrt(3) / 2, "fcc": 1 / math.sqrt(2)}[kind] * s
    p = compare.lattice_packing(kind, s, 0.5 * d_nn * 1.001)
    net = compare.uniform_network(p, H)
    assert net.n_edges == p.n_particles * {"sc": 6, "bcc": 8, "fcc": 12}[kind] // 2
    k, res = compare.network_keff(p, net)
    assert k == pytest.approx(factor * H / s, rel=1e-10)
    # the cubic lattice is isotropic: the whole tensor is k I
    np.testing.assert_allclose(res.tensor, k * np.eye(3), atol=1e-10 * k)
    case = lattice_geometry(kind, 0.3, radius=1.0)
    assert case.network_keff(H) == pytest.approx(factor * H / case.s)


def test_sc_bob_network_is_k_a_over_r():
    # physics.md section 7: simple-cubic lattice with bob and a given a: k a / r,
    # through pyetc.laws.bob and pyetc.etc.solve_periodic
    r, a, kk = 1e-3, 2e-4, 1.3
    p = compare.lattice_packing("sc", 2 * r, r * 1.0005)
    net = compare.uniform_network(p, float(laws.bob(a, kk, kk)))
    assert compare.network_keff(p, net)[0] == pytest.approx(kk * a / r, rel=1e-10)


def _assert_chain_edges_are(p, links):
    """Every compared law's network on the 4-sphere periodic chain ``p`` has 4 edges of H links[law]."""
    for lab, kw in compare.network_variants().items():
        if lab not in links:
            continue
        net = build_network(p, **kw)
        # four contacts (one wraps); yun-evans near-contacts carry nothing at k_f = 0
        assert net.n_edges == 4
        np.testing.assert_allclose(net.H, links[lab], rtol=1e-9, err_msg=lab)


# ------------------------------------------------------------ dissimilar pairs
@needs_fem
def test_pair_of_equal_radii_is_two_chain_halves():
    # identical spheres: the pair unit is two chain quarters, the same H
    same = pair_conductance(0.2, (1.0, 1.0), (1.0, 1.0), factor=1.0)
    assert same.H == pytest.approx(chain_conductance(0.2, factor=1.0).H, rel=1e-9)
    # equal radii, different conductivities: the geometry is still symmetric about the
    # disc, so the disc is an isotherm and the halves add in series exactly
    mixed = pair_conductance(0.2, (1.0, 1.0), (1.1, 0.25), factor=1.0)
    ha, hb = (chain_conductance(0.2, factor=1.0, conductivity=k).H for k in (1.1, 0.25))
    assert mixed.H == pytest.approx(1.0 / (0.5 / ha + 0.5 / hb), rel=1e-9)
    assert mixed.flux_mismatch < 1e-8


@needs_fem
def test_pair_is_reciprocal_and_scales():
    ab = pair_conductance(0.05, (1.0, 4.0), (1.1, 0.25), factor=1.0)
    ba = pair_conductance(0.05, (4.0, 1.0), (0.25, 1.1), factor=1.0)
    assert ba.H == pytest.approx(ab.H, rel=1e-6)
    # H = k r f(a/r, r_B/r_A, k_B/k_A); gmsh's mesh of the millimetre pair is not the
    # exact image of the unit one, so this holds to the coarse mesh's error (0.7 %)
    big = pair_conductance(0.05 * 2e-3, (2e-3, 8e-3), (3.3, 0.75), factor=1.0)
    assert big.H == pytest.approx(ab.H * 2e-3 * 3.0, rel=2e-3)
    assert ab.flux_mismatch < 1e-8


@needs_fem
def test_pair_approaches_the_half_space_limit():
    # a small disc between a glass bead and a rubber sphere 4 times larger:
    # H -> 4 a k_A k_B/(k_A + k_B) = 2 k_h a (two half-spaces), approached from below
    # by the in-sphere resistance, which is smaller than the chain's at the same a/r_A
    h = pair_conductance(0.01, (1.0, 4.0), (1.1, 0.25), factor=0.5).H_over_bob
    assert 0.99 < h < 1.0
    assert h > chain_conductance(0.01, factor=0.5).H_over_bob
    with pytest.raises(ModelError):
        pair_conductance(1.5, (1.0, 4.0), (1.1, 0.25))


@needs_fem
def test_pair_findings_glass_rubber():
    # docs/validation.md, "Dissimilar pairs": the contact disc of a glass-rubber pair
    # is an isotherm to better than 0.1 % (halves in series), bob(a_g) over-predicts
    # by the in-sphere resistance, and Yun-Evans' in-particle cylinders of radius
    # chi R_ij give the large sphere too much resistance: chi = 1 is lower for
    # R_D 4 than for identical spheres at the same a/r
    from pyetc.fem.study import pair_case

    r4 = pair_case(0.2, radii=(1.0, 4.0), level="coarse")
    r1 = pair_case(0.2, radii=(1.0, 1.0), level="coarse")
    e4 = {row["model"]: row["rel_error"] for row in r4["rows"]}
    e1 = {row["model"]: row["rel_error"] for row in r1["rows"]}
    assert abs(e4["halves in series"]) < 1e-3 and abs(e1["halves in series"]) < 1e-8
    assert 0.04 < e4["bob(a_g)"] < 0.07
    assert e4["yun-evans chi=1"] < e1["yun-evans chi=1"] - 0.05
    assert r4["chi_fit"] > r1["chi_fit"] + 0.5
    assert r4["study"]["relative_error_estimate"] < 1e-4


def test_pair_laws_are_pyetc_laws():
    # the pair table uses the user-facing laws: compare.pair_laws reproduces
    # build_network's edges on a periodic alternating chain of glass and rubber
    ra, rb, ka, kb, ar = 1e-4, 4e-4, 1.1, 0.25, 0.2
    a = ar * ra
    d = math.sqrt(ra ** 2 - a ** 2) + math.sqrt(rb ** 2 - a ** 2)
    p = Packing(positions=[[0, 0, m * d] for m in range(4)], radii=[ra, rb, ra, rb],
                material=[0, 1, 0, 1],
                materials=[("glass", {"conductivity": ka}), ("rubber", {"conductivity": kb})],
                box_lo=[-3 * rb, -3 * rb, -0.5 * d], box_hi=[3 * rb, 3 * rb, 3.5 * d],
                periodic=True)
    links = compare.pair_laws(ra, rb, ka, kb, a, ra + rb - d)
    _assert_chain_edges_are(p, links)
    # and the chi fit inverts the dissimilar Yun-Evans law
    H = 0.8 * links["bob(a_g)"]
    chi = compare.fit_chi_pair(H, ra, rb, ka, kb, a)
    assert laws.yun_evans(ra, rb, ka, kb, a, -1e-9, chi=chi, kf=0.0) == pytest.approx(H, rel=1e-12)


@needs_fem
def test_cli_validate_pair(tmp_path, capsys):
    import json

    from pyetc.cli import main

    out = tmp_path / "pair.json"
    assert main(["validate", "pair", "--ratios", "0.05", "--radii", "1", "4", "--level", "coarse",
                 "-o", str(out)]) == 0
    rec = json.loads(out.read_text())[0]
    assert rec["case"] == "pair" and rec["size_ratio"] == 4.0
    assert rec["conductivities"] == [1.1, 0.25]         # glass and rubber by default
    assert rec["reference_over_bob"] == pytest.approx(0.97764, rel=1e-4)
    # what made it (the record had no version and no options)
    assert rec["provenance"]["command"] == "validate pair"
    assert rec["provenance"]["options"]["radii"] == [1.0, 4.0] and rec["provenance"]["pyetc_version"]
    assert "halves in series" in capsys.readouterr().out
    bad = tmp_path / "bad.json"
    assert main(["validate", "pair", "--conductivities", "1.1", "0", "-o", str(bad)]) == 2
    assert main(["validate", "pair", "--ratios", "1.2", "-o", str(bad)]) == 2
    assert not bad.exists()


def test_link_laws_are_pyetc_laws():
    # the chain/lattice tables must use the user-facing laws, not copies:
    # compare.link_laws reproduces build_network's edge conductance on a
    # periodic chain (4 spheres: the box must exceed twice the pair cutoff)
    r, kk, ar = 1e-3, 0.7, 0.3
    d = 2 * r * math.sqrt(1 - ar ** 2)
    p = Packing(positions=[[0, 0, m * d] for m in range(4)], radii=[r] * 4, material=[0] * 4,
                materials=[("m", {"conductivity": kk})], box_lo=[-3 * r, -3 * r, -0.5 * d],
                box_hi=[3 * r, 3 * r, 3.5 * d], periodic=True)
    links = compare.link_laws(r, kk, ar * r, 2 * r - d)
    _assert_chain_edges_are(p, links)
    assert links["bob(a_g)"] == pytest.approx(2 * kk * ar * r, rel=1e-12)


def test_fit_chi_inverts_yun_evans():
    r, k, a = 1e-3, 1.1, 2e-4
    H = 0.8 * 2 * k * a
    chi = compare.fit_chi(H, r, k, a)
    # the solid-only Yun-Evans law is pyetc.laws.yun_evans with k_f = 0
    H_law = laws.yun_evans(r, r, k, k, a, -1e-6, chi=chi, kf=0.0)
    assert H_law == pytest.approx(H, rel=1e-12)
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
    k_net, _ = compare.network_keff(p, build_network(p, "bob", radius="lens"))
    k_aff = contact_list_etc(p, radius="lens")["tensor"][2, 2]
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


def test_richardson_with_uneven_levels():
    # exact v = 1 + C h^p at uneven refinement (20, 40, 160 and 20, 80, 160 cells):
    # the observed order and the limit must be those of the data, as with even levels
    for n in ((20, 40, 160), (20, 80, 160), (10, 40, 80)):
        h = [1.0 / k for k in n]
        for p in (0.5, 1.0, 2.0):
            res = richardson(h, [1.0 + 0.3 * x ** p for x in h])
            assert res.order == pytest.approx(p, rel=1e-8), (n, p)
            assert res.extrapolated == pytest.approx(1.0, abs=1e-10), (n, p)


def test_richardson_order_bounds_tame_near_zero_order():
    # measured SC a/r = 0.2 voxel values (32, 64, 128 cells): observed order 0.18
    h, v = [1 / 32, 1 / 64, 1 / 128], [0.183217, 0.184786, 0.186176]
    free = richardson(h, v)
    tamed = richardson(h, v, order_bounds=(1.0, 2.0))
    assert free.order == pytest.approx(0.175, abs=0.01)
    assert tamed.order_used == 1.0
    assert tamed.extrapolated == pytest.approx(0.186176 + 0.00139, abs=1e-6)
    assert free.extrapolated > tamed.extrapolated + 0.009   # the blow-up the bounds prevent
    # continuous at order 0: (1, 0.9, 0.8001) gave 0.7002 and (1, 0.9, 0.7999) 0.7999
    h3 = [1.0, 0.5, 0.25]
    a = richardson(h3, [1.0, 0.9, 0.8001], order_bounds=(1.0, 2.0))
    b = richardson(h3, [1.0, 0.9, 0.7999], order_bounds=(1.0, 2.0))
    assert b.order is None and b.order_used == 1.0
    assert b.extrapolated == pytest.approx(a.extrapolated, abs=1e-3)
    # uneven levels converging faster than order 20 take the upper bound, not the lower
    fast = richardson([1, 0.5, 0.2], [1.0, 0.0, -1e-7], order_bounds=(1.0, 2.0))
    assert fast.order is None and fast.order_used == 2.0
    slow = richardson([1, 0.5, 0.2], [1.0, 0.9, 0.7], order_bounds=(1.0, 2.0))
    assert slow.order is None and slow.order_used == 1.0
    # without bounds a non-shrinking sequence is still left unextrapolated
    assert richardson(h3, [1.0, 0.9, 0.7999]).extrapolated == 0.7999
    # uneven levels with an order in (0, 1e-3) take the lower bound too, continuously:
    # they took the upper one (an extrapolation jump, and an error estimate 3 x small)
    h = [3.0, 2.0, 1.0]
    used, ext = [], []
    for p in (0.0, 2e-4, 5e-4, 9e-4, 1.1e-3, 2e-3):
        # v = 1 - 0.01 (h^p - 1)/p, whose limit at p = 0 is 1 - 0.01 ln h
        res = richardson(h, [1.0 - 0.01 * ((x ** p - 1) / p if p else math.log(x)) for x in h],
                         order_bounds=(1.0, 2.0))
        used.append(res.order_used)
        ext.append(res.extrapolated)
    assert used == [1.0] * 6
    assert np.ptp(ext) < 1e-4


# --------------------------------------------------------------- DEM packing
#: LIGGGHTS packing of 40 rubber spheres at 40 kPa (tests/data/fem/README.md)
DEM_PACKING = os.path.join(os.path.dirname(__file__), "data", "fem", "rubber40.h5")
#: voxel k_zz/k of DEM_PACKING by n_z (cells along z), measured by
#: solve_periodic(..., subsample=4) with the pore bridges cut (the default) on
#: 2026-12-20 (docs/validation.md, section 5.3), and without the cut on 2026-12-12
DEM_VOXEL = {20: 0.3256346, 40: 0.2795674, 80: 0.2317637, 160: 0.1966278}
DEM_VOXEL_UNCUT = {20: 0.4230528, 40: 0.3217973, 80: 0.2476992, 160: 0.2028158}
#: Richardson value of n_z = 60, 120, 240 with the pore bridges cut (k_zz/k =
#: 0.249700, 0.209170, 0.181118; 833, 769, 624 cells cut; observed order 0.53,
#: clamped to 1) and its estimated error |ext - finest|, from
#: ``benchmarks/validate_fem.py --level fine`` (2026-12-20; docs/validation.md).
#: The unclamped order gives 0.118052 (uncut, 2026-12-12: 0.151094 and 0.128015):
#: the reference is uncertain by about 20 %, so the tests below only assert
#: differences larger than that, or regress the network side exactly.
DEM_REFERENCE = 0.1530659
DEM_REFERENCE_ERROR = 0.0280520


@pytest.fixture(scope="module")
def dem_packing():
    from pyetc.packing import read_packing

    return read_packing(DEM_PACKING)


def test_dem_packing_is_the_committed_scene(dem_packing):
    from pyetc.scene import load_scene

    p = dem_packing
    scene = load_scene(DEM_PACKING.replace(".h5", ".yaml"))
    # provenance: the engine ran this scene, and reached its target state
    assert p.attrs["engine"] == "liggghts" and p.attrs["seed"] == 7
    # the scene stored in the packing is the committed one; keys the schema gained
    # since (engine_options.steps_per_contact) are pinned in the YAML to the values
    # that give the run's time step
    stored = yaml.safe_load(p.attrs["scene"])
    now = scene.as_dict()
    for key, value in stored.items():
        if key == "engine_options":
            # ... and `threads`, which no code ever read, has left the schema since
            value = {k: v for k, v in value.items() if k != "threads"}
            assert {k: now[key][k] for k in value} == value
        else:
            assert now[key] == value, key
    assert scene.timestep() == pytest.approx(float(p.attrs["timestep"]), rel=1e-12)
    np.testing.assert_allclose(np.diag(p.stress), 4.0e4, rtol=0.02)
    assert np.all(p.periodic) and p.n_particles == 40 and np.unique(p.material).size == 1
    # contacts large enough for a voxel grid, small enough for the engine check
    c = p.contacts
    rmin = np.minimum(p.radii[c.i], p.radii[c.j])
    a_g = laws.lens_radius(p.radii[c.i], p.radii[c.j], np.linalg.norm(c.branch, axis=1))
    assert 0.1 < np.median(a_g / rmin) < 0.2
    assert np.max(c.overlap / rmin) < 0.05


def test_dem_network_side_is_pyetc_network(dem_packing):
    # every network of the comparison comes from pyetc.network.build_network,
    # whose own pair search finds exactly the engine's contacts here
    p = dem_packing
    values, _, edges = compare.packing_predictions(p, chis=(0.85,))
    n_engine = int(np.sum(p.contacts.overlap > 0))
    for lab, kw in compare.network_variants(chis=(0.85,)).items():
        net = build_network(p, **kw)
        assert edges[lab] == net.n_edges == n_engine, lab
        assert values[lab] == pytest.approx(compare.network_keff(p, net)[0], rel=1e-12)
    # and the k_zz it reports is the zz entry of solve_periodic's tensor
    from pyetc.etc import solve_periodic as network_periodic

    net = build_network(p, "bob", radius="lens")
    assert values["bob(a_g)"] == pytest.approx(network_periodic(p, net).tensor[2, 2], rel=1e-9)


def test_dem_coarse_voxel_reproduces_study_and_lies_above_reference(dem_packing):
    p = dem_packing
    geom = SphereGeometry(p.positions, p.radii, p.box_lo, p.box_hi, periodic=True)
    coarse = {n: solve_periodic(geom, n, conductivity=1.0) for n in (20, 40)}
    # same geometry and solver as the recorded study: a deterministic pipeline
    for n, res in coarse.items():
        assert res.k_eff == pytest.approx(DEM_VOXEL[n], rel=1e-6)
        assert res.flux_mismatch < 1e-8 and res.n_cut > 0
    # the uncut scheme of the tables before 2026-12-20 is still reproducible, and its
    # bridges across pores conduct: it lies above the cut values at every level
    uncut = solve_periodic(geom, 20, conductivity=1.0, cut_bridges=False)
    assert uncut.n_cut == 0 and uncut.k_eff == pytest.approx(DEM_VOXEL_UNCUT[20], rel=1e-6)
    assert all(a > b for a, b in zip(DEM_VOXEL_UNCUT.values(), DEM_VOXEL.values()))
    # the study converges from above at every level (under-resolved necks
    # conduct too much), so a coarse grid over-predicts the reference by more
    # than the reference's own uncertainty
    assert coarse[20].k_eff > coarse[40].k_eff > DEM_REFERENCE + DEM_REFERENCE_ERROR


def test_dem_laws_against_recorded_reference(dem_packing):
    # the validation finding, guarded against changes of the laws: measured
    # relative errors of the network k_zz against the recorded continuum value
    p = dem_packing
    k = p.materials[0][1]["conductivity"]
    values, _, _ = compare.packing_predictions(p, chis=(1.0,))
    tol = DEM_REFERENCE_ERROR / DEM_REFERENCE   # the reference's own uncertainty
    expect = {"bob(a_g)": -0.0118, "bob(a_H)": -0.2994, "liggghts": +0.7516,
              "yun-evans chi=1": -0.1585, "pc affine a_g": +0.0159,
              "pc series-parallel a_g": -0.1201}
    for lab, err in expect.items():
        assert values[lab] / (k * DEM_REFERENCE) - 1 == pytest.approx(err, abs=1e-3), lab
    # bob(a_H) under-predicts beyond the reference's uncertainty, liggghts over-predicts
    assert values["bob(a_H)"] < k * DEM_REFERENCE * (1 - tol)
    assert values["liggghts"] > k * DEM_REFERENCE * (1 + tol)


#: the DEM packing with every other sphere given glass's 1.1 W/(m K)
#: (study.two_material_copy): voxel k_zz (W/(m K)) at 20 and 40 cells, and the
#: Richardson value of 60, 120, 240 cells (order 0.49, clamped to 1) with its
#: estimated error (benchmarks/validate_fem.py, 2026-12-20; docs/validation.md 5.3)
DEM_MIXED_VOXEL = {20: 0.1639908, 40: 0.1388169}
DEM_MIXED_REFERENCE = 0.0741611
DEM_MIXED_REFERENCE_ERROR = 0.0142193


def test_dem_two_conductivities(dem_packing):
    from pyetc.fem.study import two_material_copy

    p = two_material_copy(dem_packing)
    assert p.material_names == ["rubber", "glass"] and np.sum(p.material == 1) == 20
    k = np.array([props["conductivity"] for _, props in p.materials])[p.material]
    geom = SphereGeometry(p.positions, p.radii, p.box_lo, p.box_hi, periodic=True,
                          conductivities=k)
    for n, v in DEM_MIXED_VOXEL.items():
        res = solve_periodic(geom, n)
        assert res.k_eff == pytest.approx(v, rel=1e-6) and res.flux_mismatch < 1e-8
    # the network's mixed contacts add no error of their own: each law is off the
    # continuum by what it is off for one material (test_dem_laws_against_recorded_reference)
    values, _, _ = compare.packing_predictions(p, chis=(1.0,))
    expect = {"bob(a_g)": -0.022, "bob(a_H)": -0.307, "liggghts": +0.733, "yun-evans chi=1": -0.166}
    for lab, err in expect.items():
        assert values[lab] / DEM_MIXED_REFERENCE - 1 == pytest.approx(err, abs=1e-3), lab
    # and glass in half the spheres raises k_zz beyond both references' uncertainty
    k_one = dem_packing.materials[0][1]["conductivity"] * DEM_REFERENCE
    assert DEM_MIXED_REFERENCE - DEM_MIXED_REFERENCE_ERROR > k_one + 0.25 * DEM_REFERENCE_ERROR


def test_cli_validate_random_dem(tmp_path, capsys):
    import json

    from pyetc.cli import main

    out = tmp_path / "dem.json"
    assert main(["validate", "random", "--packing", DEM_PACKING, "--levels", "10", "20", "40",
                 "-o", str(out)]) == 0
    rec = json.loads(out.read_text())[0]
    # the CLI runs the same voxel levels (k = 0.25 W/(m K) of the rubber preset)
    assert rec["study"]["values"][1:] == pytest.approx([0.25 * DEM_VOXEL[20], 0.25 * DEM_VOXEL[40]],
                                                       rel=1e-6)
    assert rec["n_edges"]["bob(a_g)"] == rec["n_contacts"] == 123
    assert rec["packing_attrs"]["engine"] == "liggghts"
    text = capsys.readouterr().out
    assert "yun-evans chi=0.85" in text and "pc affine a_g" in text


@pytest.mark.parametrize("kind, a_over_r", [("sc", 0.6), ("bcc", 0.48), ("fcc", 0.43)])
def test_lattice_range_is_checked_before_any_solve(kind, a_over_r):
    # past these a/r the nominal solid fraction exceeds 1 and contact discs approach
    # each other: refused at once, not after a voxel study
    from pyetc.errors import ModelError

    with pytest.raises(ModelError, match="nominal solid fraction .* reaches 1"):
        lattice_geometry(kind, a_over_r)
    assert lattice_geometry(kind, a_over_r - 0.02).nominal_solid_fraction < 1


def test_bridge_cells_stop_conduction_across_a_pore():
    # two spheres 0.002 r apart: exact conductance 0. With an odd cell count no face
    # falls in the gap and the one-node cells bridge it (docs/validation.md, "Known
    # biases"); cutting the cells that reach both spheres removes the bridge
    from pyetc.fem.voxel import SphereGeometry, solve_dirichlet

    L = 2.002
    geom = SphereGeometry([[0, 0, 0], [0, 0, L]], 1.0, [0, 0, 0], [1.2, 1.2, L])
    bridged = solve_dirichlet(geom, 41, cut_bridges=False)
    cut = solve_dirichlet(geom, 41)          # cut by default
    assert 4 * bridged.Q > 0.3            # H/(k r) of the bridge, against 0.187 for a/r 0.1
    assert cut.n_cut > 0 and abs(cut.Q) < 1e-12
    # a touching pair has no pore to bridge: nothing is cut, nothing changes
    chain = lattice_geometry("chain", 0.3).geometry
    a, b = solve_dirichlet(chain, 21, cut_bridges=False), solve_dirichlet(chain, 21)
    assert b.n_cut == 0 and b.k_eff == pytest.approx(a.k_eff, rel=1e-9)


def test_offgrid_chain_cell():
    # the equator-to-equator chain cell with an even cell count puts a face on the
    # contact plane and is the half cell mirrored: the same H to round-off
    half = lattice_geometry("chain", 0.2)
    full = lattice_geometry("chain", 0.2, chain_period=True)
    h_half = solve_dirichlet(half.geometry, 16).k_eff / half.network_keff(1.0)
    h_full = solve_dirichlet(full.geometry, 32).k_eff / full.network_keff(1.0)
    assert h_full == pytest.approx(h_half, rel=1e-7)     # CG to a 1e-10 residual
    # with an odd count the plane cuts through a cell, which conducts too much:
    # above the aligned value at about the same cell size, and above the FEM's
    # 0.366807 (docs/validation.md, "Known biases")
    h_off = solve_dirichlet(full.geometry, 33).k_eff / full.network_keff(1.0)
    assert h_off > 1.05 * h_half and h_off > 1.05 * 0.366807


def test_voxel_two_conductivities():
    from pyetc.fem.voxel import cell_conductivity

    cell = lattice_geometry("chain", 0.2, chain_period=True)
    g = cell.geometry

    def with_k(k):
        return SphereGeometry(g.centres, g.radii, g.lo, g.hi, conductivities=k)

    # one relative conductivity of 1 is the one-material solver; a common factor scales
    base = solve_dirichlet(g, 16)
    assert with_k([1.0, 1.0]).conductivities is None
    assert solve_dirichlet(with_k([2.0, 2.0]), 16).k_eff == pytest.approx(2 * base.k_eff, rel=1e-7)
    # cells take the k of the sphere owning their centre: the lens splits at the
    # contact plane (mid-height here), pore cells far from both get 0
    kc = cell_conductivity(with_k([1.1, 0.25]), 16)
    assert np.all(kc[:, :, :8][kc[:, :, :8] > 0] == 1.1) and np.all(kc[:, :, 8:][kc[:, :, 8:] > 0] == 0.25)
    # glass against rubber, equal radii: the alternating chain of the axisymmetric
    # pair (H = 0.149440 for a/r 0.2, docs/validation.md 5.1b); the interface lies on
    # a face (even counts), where the harmonic mean of the two cells is exact
    unit = cell.network_keff(1.0)
    st = voxel_study(with_k([1.1, 0.25]), (16, 32, 64))
    assert st.extrapolated / unit == pytest.approx(0.149440, rel=0.03)
    assert st.values[-1] / unit < 0.149440          # converging from below, as aligned
    with pytest.raises(ModelError):
        with_k([1.1, 0.0])


@pytest.mark.parametrize("kind", ["sc", "bcc", "fcc", "chain"])
def test_lattices_have_no_pore_to_cut(kind):
    # the default bridge cut leaves the chain, calibration and lattice tables as
    # they were: their reduced cells hold no separated pair with a gap below two
    # cells at any tabulated level (16-128 along z; the coarsest grids are the
    # strictest). The narrowest pore, BCC's second neighbours at a/r 0.4 (0.12 r),
    # straddles a mirror plane of the reduced cell, which carries no flux anyway.
    from pyetc.fem.voxel import bridge_cells

    for a_over_r in (0.2, 0.3, 0.4):
        geom = lattice_geometry(kind, a_over_r).geometry
        for n_z in (16, 32):
            assert not bridge_cells(geom, n_z).any(), (a_over_r, n_z)


def test_lattice_chain_rows_are_the_chain_case_rows():
    # the lattice chain and the chain case compare the same link predictions with
    # two references (voxel, FEM): every model's (1 + error) ratio is then the ratio
    # of the references. The parallel column too: it is one aligned column here,
    # not the isotropic expression (which gave a third of it)
    from pyetc.fem.study import chain_case, lattice_case

    lat_rec, fem_rec = lattice_case("chain", 0.3, level="coarse"), chain_case(0.3, level="coarse")
    lat = {r["model"]: r["rel_error"] for r in lat_rec["rows"]}
    fem = {r["model"]: r["rel_error"] for r in fem_rec["rows"]}
    # one geometry, one overlap over the centre distance (the chain's was over 2 r)
    assert fem_rec["overlap_over_d"] == pytest.approx(lat_rec["overlap_over_d"], rel=1e-12)
    assert set(lat) == set(fem) and "parallel-column c=2" in lat
    ratios = np.array([(1 + lat[m]) / (1 + fem[m]) for m in fem])
    np.testing.assert_allclose(ratios, ratios[0], rtol=1e-12)
    assert abs(ratios[0] - 1) < 0.005      # voxel and FEM references agree to 0.5 %


def test_bridge_cut_sees_every_periodic_image():
    # BCC at a/r 0.4: second neighbours 0.117 r apart. In a one-cell periodic box they
    # are a sphere and its own image; in a 2 x 2 x 2 box two spheres at half the box,
    # each pair twice (through +L/2 and -L/2). A minimum-image search missed the first
    # kind entirely and one of each pair of the second; the two boxes must agree
    from pyetc.fem.lattice import BASES
    from pyetc.fem.voxel import SphereGeometry, solve_periodic

    s = lattice_geometry("bcc", 0.4).s
    b = np.array(BASES["bcc"], float)
    one = SphereGeometry(b * s, 1.0, [0, 0, 0], [s] * 3, periodic=True)
    cells = np.array([(i, j, k) for i in range(2) for j in range(2) for k in range(2)], float)
    eight = SphereGeometry((cells[:, None] + b[None]).reshape(-1, 3) * s, 1.0, [0, 0, 0],
                           [2 * s] * 3, periodic=True)
    r1, r8 = solve_periodic(one, 15), solve_periodic(eight, 30)
    assert r1.n_cut > 0 and r8.n_cut == 8 * r1.n_cut
    assert r1.k_eff == pytest.approx(r8.k_eff, rel=1e-9)
    assert r1.k_eff < solve_periodic(one, 15, cut_bridges=False).k_eff


def test_periodic_voxel_reference_does_not_depend_on_stored_images():
    """A centre stored a box length away (or a rounding error below the box) is the same
    sphere: the reference changed by 5-10 % (only images +-1 were looked at), and a
    centre at lo - 1e-19 wrapped to exactly L, a KD-tree ValueError."""
    from pyetc.fem.random_packing import relaxed_packing

    p = relaxed_packing(12, phi_nominal=0.62, radius=1.0, seed=2)
    L = p.box_lengths
    ref = solve_periodic(SphereGeometry(p.positions, p.radii, p.box_lo, p.box_hi,
                                        periodic=True), 10).k_eff
    shifted = p.positions.copy()
    shifted[:, 0] += L[0]
    shifted[3] += 2 * L
    got = solve_periodic(SphereGeometry(shifted, p.radii, p.box_lo, p.box_hi, periodic=True), 10)
    assert got.k_eff == pytest.approx(ref, rel=1e-12)
    below = p.positions.copy()
    below[0, 0] = p.box_lo[0] - 1e-19
    solve_periodic(SphereGeometry(below, p.radii, p.box_lo, p.box_hi, periodic=True), 10)


def test_touching_spheres_conduct_nothing_at_any_grid_offset():
    # a point contact conducts nothing in the continuum; with the contact inside a cell
    # the cell bridged the pair (k_zz 0.45 -> 0.09 with refinement) unless cut
    sc = np.array([[i, j, k] for i in range(2) for j in range(2) for k in range(2)], float)
    geom = SphereGeometry(2.0 * sc + 1.26, 1.0, [0, 0, 0], [4.0, 4.0, 4.0], periodic=True)
    for n in (24, 36):
        got = solve_periodic(geom, n)
        assert got.n_cut > 0 and abs(got.k_eff) < 1e-9
    # touching to round-off of the centres is touching (a spacing of 2 (1 - 1e-15) was
    # an overlap of 2e-15 and conducted 0.28)
    s = 2.0 * (1 - 1e-15)
    geom = SphereGeometry(s * sc + 1.26, 1.0, [0, 0, 0], [2 * s, 2 * s, 2 * s], periodic=True)
    assert abs(solve_periodic(geom, 24).k_eff) < 1e-9


def test_a_packing_without_a_conducting_path_is_refused_before_the_voxel_study():
    # it ended in a ZeroDivisionError (k = 0), an IndexError (no contacts) or "-100 %"
    from pyetc import synthetic
    from pyetc.fem.study import random_case

    for p in (synthetic.simple_cubic(3, overlap=-1e-4), synthetic.simple_cubic(3, k=0.0)):
        with pytest.raises(ModelError, match="no conducting path"):
            random_case(p, levels=(8, 12, 16), fit_chi=False)


def test_a_conducting_path_winds_around_the_periodic_cell():
    """A bottom-to-top band test refused a path through the z boundary (a large sphere
    stored at z < 0 touching a small one near the bottom) and passed a chain with a gap
    across the boundary (which then crashed the study)."""
    from pyetc.fem.study import conducts_along_z
    from pyetc.neighbors import contacts_from_geometry

    def packing(pos, r, L):
        p = Packing(np.array(pos, float), np.array(r, float), np.zeros(len(r), int),
                    [("glass", {"conductivity": 1.0})], [0, 0, 0], L, [True] * 3)
        p.contacts = contacts_from_geometry(p.positions, p.radii, p.box_lo, p.box_hi, p.periodic)
        return p

    zs = [2.9]
    while 18.5 - zs[-1] > 4.4:
        zs.append(zs[-1] + 1.6)
    through = packing([[10, 10, -1.5]] + [[10, 10, z] for z in zs], [4.0] + [1.0] * len(zs),
                      [20, 20, 20])
    assert conducts_along_z(through, np.ones(through.n_particles))
    gap = packing([[3, 3, z] for z in np.linspace(1.5, 10.5, 6)], [1.0] * 6, [6, 6, 12])
    assert not conducts_along_z(gap, np.ones(6))
    from pyetc import synthetic

    lattice = synthetic.simple_cubic(3)
    assert conducts_along_z(lattice, np.ones(27))
    # an insulating plane across z (index i*9 + j*3 + k, k = 0) cuts every path along z
    assert not conducts_along_z(lattice, np.where(np.arange(27) % 3 == 0, 0.0, 1.0))
    # one across x does not
    assert conducts_along_z(lattice, np.where(np.arange(27) < 9, 0.0, 1.0))


def test_validate_checks_every_input_before_the_first_solve(tmp_path, dem_packing, capsys):
    # the ratios were checked one solve at a time (0.3 solved, then 0.7 refused with
    # no field named), and a packing's conductivities only after its voxel study
    from dataclasses import replace

    from pyetc.cli import main
    from pyetc.packing import write_packing

    for argv, needles in (
            (["validate", "lattice", "sc", "--ratios", "0.3", "0.7"], ("--ratios", "0.7")),
            (["validate", "chain", "--ratios", "0.2", "1.0"], ("--ratios", "1.0")),
            (["validate", "pair", "--ratios", "0.2", "0.99", "--radii", "1", "1.2"],
             ("--ratios", "0.99", "too large")),
            (["validate", "pair", "--ratios", "0.2", "--radii", "1", "-1"], ("--radii",))):
        assert main(argv + ["--level", "fine"]) == 2, argv
        out, err = capsys.readouterr()
        assert out == "" and all(n in err for n in needles), err
    (name, props), = dem_packing.materials
    for value, needle in ((float("nan"), "nan"), (-0.25, "-0.25"), (None, "nan")):
        p = dict(props)
        if value is None:
            p.pop("conductivity")
        else:
            p["conductivity"] = value
        path = tmp_path / f"k{value}.h5"
        write_packing(replace(dem_packing, materials=[(name, p)]), path)
        assert main(["validate", "random", "--packing", str(path), "--levels", "60", "120",
                     "240"]) == 2
        err = capsys.readouterr().err
        assert str(path) in err and f"materials.{name}" in err and needle in err, err
    insulating = replace(
        dem_packing, material=(np.arange(dem_packing.n_particles) % 5 == 0).astype(int),
        materials=[(name, props), ("insulator", {**props, "conductivity": 0.0})])
    path = tmp_path / "insulating.h5"
    write_packing(insulating, path)
    assert main(["validate", "random", "--packing", str(path), "--levels", "60", "120", "240"]) == 2
    err = capsys.readouterr().err
    assert str(path) in err and "materials.insulator" in err and "> 0" in err, err
