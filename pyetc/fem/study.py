"""The validation cases: continuum reference vs network laws and parallel column.

Each ``*_case`` function runs one refinement study, takes the Richardson value
as the reference (its estimated error is reported beside it) and evaluates
every law on the same geometry.  The records are plain dicts (JSON-ready);
:mod:`benchmarks.validate_fem` turns them into the tables of
``docs/validation.md``.
"""

from __future__ import annotations

import math
import time

import numpy as np

from ..errors import ModelError
from . import compare
from .axisym import chain_study
from .lattice import lattice_geometry
from .voxel import SphereGeometry, voxel_study

#: Refinement factors of the axisymmetric chain per level.
CHAIN_LEVELS = {"coarse": (1.0, 0.5, 0.25), "fine": (0.5, 0.25, 0.125)}
#: Cells along z of the reduced lattice cell per level.
LATTICE_LEVELS = {"coarse": (16, 32, 64), "fine": (32, 64, 128)}
#: Cells along z of the periodic random-packing box per level.
RANDOM_LEVELS = {"coarse": (20, 40, 80), "fine": (40, 80, 160)}


def _levels(table, level):
    if level not in table:
        raise ModelError(f"unknown level {level!r}; choose {sorted(table)}")
    return table[level]


def _timed(fn, *args, **kw):
    t0 = time.perf_counter()
    out = fn(*args, **kw)
    return out, time.perf_counter() - t0


def chain_case(a_over_r, *, level="fine", radius=1.0, conductivity=1.0, chis=compare.CHI_VALUES):
    """Periodic two-sphere chain: axisymmetric FEM link conductance vs the laws.

    The reference quantity is the link conductance H (W/K); for any cell
    cross-section A_cell the chain ETC is H d / A_cell for network and
    continuum alike, so relative errors of H are those of k_eff.  The
    parallel-column value is converted to a link conductance with its own
    link length 2 r (H_pc = lambda_pc A_cell / (2 r) compared at the same
    k_eff, i.e. H_pc,eq = H_pc 2 r / d).
    """
    r, k = float(radius), float(conductivity)
    study, t_fem = _timed(chain_study, a_over_r, factors=_levels(CHAIN_LEVELS, level),
                          radius=r, conductivity=k)
    H_ref = study.extrapolated
    a = a_over_r * r
    d = 2.0 * math.sqrt(r * r - a * a)
    delta = 2.0 * r - d
    preds, t_law = _timed(compare.link_laws, r, k, a, delta, chis)
    # parallel column: one column of links of length 2 r, a = sqrt(c r^2 eps), eps = delta/(2r)
    eps = delta / (2.0 * r)
    for c, lab in ((2.0, "parallel-column c=2"), (1.0, "parallel-column c=1")):
        a_pc = r * math.sqrt(c * eps)
        preds[lab] = compare.bob_conductance(a_pc, k, k) * (2.0 * r) / d
    return {
        "case": "chain", "a_over_r": a_over_r, "radius": r, "conductivity": k,
        "overlap_over_d": delta / (2 * r), "reference": H_ref, "quantity": "H (W/K)",
        "reference_over_bob": H_ref / (2 * k * a),
        "study": study.as_dict(), "wall_time_reference": t_fem, "wall_time_laws": t_law,
        "rows": compare.compare_rows(H_ref, preds),
        "chi_fit": compare.fit_chi(H_ref, r, k, a),
    }


def lattice_case(kind, a_over_r, *, level="fine", radius=1.0, conductivity=1.0,
                 chis=compare.CHI_VALUES):
    """Cubic lattice (reduced cell, voxel FV) ETC vs the network with each law."""
    r, k = float(radius), float(conductivity)
    case = lattice_geometry(kind, a_over_r, radius=r)
    study, t_ref = _timed(voxel_study, case.geometry, _levels(LATTICE_LEVELS, level),
                          conductivity=k)
    # the voxel k_eff of the reduced cell is the lattice ETC (module lattice)
    k_ref = study.extrapolated
    a = a_over_r * r
    t0 = time.perf_counter()
    preds = {lab: case.network_keff(H)
             for lab, H in compare.link_laws(r, k, a, case.overlap, chis).items()}
    eps = case.overlap / (2.0 * r)
    phi, Z = case.nominal_solid_fraction, case.coordination
    preds["parallel-column c=2"] = compare.parallel_column(phi, Z, k, eps, 2.0)
    preds["parallel-column c=1"] = compare.parallel_column(phi, Z, k, eps, 1.0)
    t_law = time.perf_counter() - t0
    # the continuum value, not the network, defines the Yun-Evans chi here:
    # H_eq = k_ref s / factor is the uniform link conductance that reproduces k_ref
    H_eq = k_ref / case.network_keff(1.0)
    return {
        "case": kind, "a_over_r": a_over_r, "radius": r, "conductivity": k,
        "overlap_over_d": case.overlap / case.d, "cell_edge": case.s,
        "nominal_solid_fraction": phi, "coordination": Z,
        "reference": k_ref, "quantity": "k_eff (W/(m K))",
        "reference_link_H": H_eq, "reference_over_bob": H_eq / (2 * k * a),
        "study": study.as_dict(), "wall_time_reference": t_ref, "wall_time_laws": t_law,
        "rows": compare.compare_rows(k_ref, preds),
        "chi_fit": compare.fit_chi(H_eq, r, k, a),
    }


def random_case(packing=None, *, level="fine", chis=compare.CHI_VALUES, n=30, phi_nominal=0.72,
                polydispersity=0.2, seed=1):
    """Small periodic random packing: voxel FV k_zz vs the periodic network with each law.

    ``packing`` is a periodic :class:`pyetc.packing.Packing` with a single
    material (its ``conductivity`` is used, default 1); without one, the
    soft-sphere packing of :mod:`pyetc.fem.random_packing` is generated.
    """
    from .random_packing import relaxed_packing

    if packing is None:
        packing = relaxed_packing(n, phi_nominal=phi_nominal, radius=1.0,
                                  polydispersity=polydispersity, seed=seed)
    if not np.all(packing.periodic):
        raise ModelError("the random-packing reference needs a packing periodic on all axes")
    used = np.unique(packing.material)
    if used.size != 1:
        raise ModelError("the solid-phase reference handles one material; the packing uses "
                         f"{[packing.material_names[m] for m in used]}")
    k = float(packing.materials[int(used[0])][1].get("conductivity", 1.0))
    geom = SphereGeometry(packing.positions, packing.radii, packing.box_lo, packing.box_hi,
                          periodic=True)
    study, t_ref = _timed(voxel_study, geom, _levels(RANDOM_LEVELS, level), conductivity=k)
    k_ref = study.extrapolated
    c = packing.contacts
    c = c.subset(c.overlap > 0)
    ri, rj = packing.radii[c.i], packing.radii[c.j]
    dist = np.linalg.norm(c.branch, axis=1)
    a_g = compare.lens_radius(ri, rj, dist)
    a_H = compare.hertz_radius(ri, rj, c.overlap)
    V = packing.volume
    N = packing.n_particles
    laws = {"bob(a_g)": compare.bob_conductance(a_g, k, k),
            "bob(a_H)": compare.bob_conductance(a_H, k, k),
            "liggghts": compare.liggghts_conductance(a_g, k, k)}
    for chi in chis:
        laws[f"yun-evans chi={chi:g}"] = np.array(
            [compare.yun_evans_solid_conductance(x, y, k, k, z, chi) for x, y, z in zip(ri, rj, a_g)])
    preds, times = {}, {}
    for lab, H in laws.items():
        val, t = _timed(compare.periodic_network_keff, N, c.i, c.j, c.branch, H, V)
        preds[lab], times[lab] = val, t
    preds["affine bob(a_g)"] = compare.affine_keff(c.branch, laws["bob(a_g)"], V)
    # parallel column, items 4-5 of physics.md section 4 with the contact-list average
    M3 = float(np.mean(packing.radii ** 3))
    phi = float(np.sum(4.0 / 3.0 * math.pi * packing.radii ** 3) / V)
    Z = 2.0 * len(c) / N
    eps_c = c.overlap / (ri + rj)
    mean = float(np.mean(k * np.sqrt(ri * rj) * (ri + rj) ** 2 * np.sqrt(eps_c)))
    for cc in (2.0, 1.0):
        preds[f"parallel-column c={cc:g}"] = 3 * math.sqrt(cc) * phi * Z / (4 * math.pi * M3) * mean / 3
    a_rel = a_g / np.minimum(ri, rj)
    chi = compare.fit_chi_network(N, c.i, c.j, c.branch, ri, rj, k, a_g, V, k_ref)
    return {
        "chi_fit": chi,
        "case": "random", "n_particles": N, "box": packing.box_lengths.tolist(),
        "nominal_solid_fraction": phi, "coordination": Z, "n_contacts": len(c),
        "a_over_r_quartiles": np.percentile(a_rel, [0, 25, 50, 75, 100]).tolist(),
        "packing_attrs": {kk: (v if isinstance(v, (int, float, str)) else str(v))
                          for kk, v in packing.attrs.items()},
        "conductivity": k, "reference": k_ref, "quantity": "k_zz (W/(m K))",
        "study": study.as_dict(), "wall_time_reference": t_ref,
        "wall_time_laws": float(sum(times.values())),
        "rows": compare.compare_rows(k_ref, preds),
    }
