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

from .. import laws
from ..errors import ConfigError, ModelError
from ..network import material_conductivities
from . import compare
from ._checks import require_positive
from .axisym import chain_study, pair_study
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


def _column_link(r, k, delta, c):
    """The parallel column of a chain as the link conductance of the real chain (W/K).

    One column of links of length 2 r with a = r sqrt(c eps), eps = delta / (2 r)
    (docs/validation.md, "Parallel column"), converted to the chain's link length
    d = 2 r - delta at the same k_eff: H_pc 2 r / d.
    """
    a_pc = r * math.sqrt(c * delta / (2.0 * r))
    return float(laws.bob(a_pc, k, k)) * (2.0 * r) / (2.0 * r - delta)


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
    for c in (2.0, 1.0):
        preds[f"parallel-column c={c:g}"] = _column_link(r, k, delta, c)
    return {
        "case": "chain", "a_over_r": a_over_r, "radius": r, "conductivity": k,
        # over the centre distance d, as the lattice records give it
        "overlap_over_d": delta / d, "reference": H_ref, "quantity": "H (W/K)",
        "reference_over_bob": H_ref / (2 * k * a),
        "study": study.as_dict(), "wall_time_reference": t_fem, "wall_time_laws": t_law,
        "rows": compare.compare_rows(H_ref, preds),
        "chi_fit": compare.fit_chi(H_ref, r, k, a),
    }


#: Glass bead and rubber of Lee et al. (2015), Table 3: conductivities in W/(m K).
GLASS_RUBBER = (1.1, 0.25)


def pair_case(a_over_r, *, radii=(1.0, 4.0), conductivities=GLASS_RUBBER, level="fine",
              chis=compare.CHI_VALUES):
    """Two different spheres with one contact disc: axisymmetric FEM link conductance vs the laws.

    The geometry is the unit of an alternating chain A B A B (docs/validation.md,
    "Dissimilar pairs"); ``a_over_r`` is the disc radius over the smaller radius.
    Besides the laws, the record holds ``halves in series``: the two spheres'
    half-sphere resistances from the identical-sphere chain at a/r_A and a/r_B,
    1/H = 1/(2 H_A) + 1/(2 H_B), which is exact if the disc is an isotherm (true
    for identical spheres by symmetry, and for two half-spaces of any
    conductivities); its error measures how far the disc is from one.
    """
    ra, rb = (float(x) for x in radii)
    ka, kb = (float(x) for x in conductivities)
    a = float(a_over_r) * min(ra, rb)
    factors = _levels(CHAIN_LEVELS, level)
    study, t_fem = _timed(pair_study, a, (ra, rb), (ka, kb), factors=factors)
    H_ref = study.extrapolated
    d = math.sqrt(ra * ra - a * a) + math.sqrt(rb * rb - a * a)
    delta = ra + rb - d
    preds, t_law = _timed(compare.pair_laws, ra, rb, ka, kb, a, delta, chis)
    # the chain's H is k r f(a/r) (tested): one unit study per distinct a/r, scaled
    unit = {x: chain_study(x, factors=factors).extrapolated for x in {a / ra, a / rb}}
    halves = [k * r * unit[a / r] for r, k in ((ra, ka), (rb, kb))]
    preds["halves in series"] = 1.0 / (0.5 / halves[0] + 0.5 / halves[1])
    kh = float(laws.harmonic_mean(ka, kb))
    return {
        "case": "pair", "a_over_r": float(a_over_r), "a": a, "radii": [ra, rb],
        "conductivities": [ka, kb], "size_ratio": rb / ra, "overlap": delta,
        "reference": H_ref, "quantity": "H (W/K)", "reference_over_bob": H_ref / (2 * kh * a),
        "chain_H": halves,
        "study": study.as_dict(), "wall_time_reference": t_fem, "wall_time_laws": t_law,
        "rows": compare.compare_rows(H_ref, preds),
        "chi_fit": compare.fit_chi_pair(H_ref, ra, rb, ka, kb, a),
    }


def lattice_case(kind, a_over_r, *, level="fine", radius=1.0, conductivity=1.0,
                 chis=compare.CHI_VALUES):
    """Cubic lattice (reduced cell, voxel FV) ETC vs the network with each law."""
    r, k = float(radius), float(conductivity)
    require_positive(conductivity=conductivity)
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
    for c in (2.0, 1.0):
        # the isotropic expression assumes randomly oriented contacts; every
        # contact of a chain lies along z, so it is one aligned column there
        preds[f"parallel-column c={c:g}"] = (
            case.network_keff(_column_link(r, k, case.overlap, c)) if kind == "chain"
            else compare.parallel_column(phi, Z, k, eps, c))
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
        "cells_cut": [res.n_cut for res in study.results],
        "rows": compare.compare_rows(k_ref, preds),
        "chi_fit": compare.fit_chi(H_eq, r, k, a),
    }


def offgrid_chain_case(a_over_r, *, level="fine", radius=1.0):
    """The voxel chain with its contact plane through the middle of a cell.

    The equator-to-equator cell (:func:`lattice_geometry` with ``chain_period``)
    at 2 n + 1 cells along z for each aligned level n of :data:`LATTICE_LEVELS`:
    about the same cell size as the aligned calibration, but no face on the
    contact plane.  Returns the link conductance H (W/K for k = 1) per level and
    the Richardson study over them (order clamped as for the lattices).
    """
    case = lattice_geometry("chain", a_over_r, radius=radius, chain_period=True)
    levels = [2 * n + 1 for n in _levels(LATTICE_LEVELS, level)]
    study, t_ref = _timed(voxel_study, case.geometry, levels, conductivity=1.0)
    unit = case.network_keff(1.0)
    return {"case": "chain off-grid", "a_over_r": a_over_r, "levels": levels,
            "H": [v / unit for v in study.values], "H_extrapolated": study.extrapolated / unit,
            "study": study.as_dict(), "wall_time_reference": t_ref}


#: Smallest observed order for which the unclamped extrapolation is reported:
#: below it 1/(2^p - 1) > 2.4 amplifies the last difference into noise (coarse
#: levels of the DEM packing give p = 0.28 and an extrapolation at a third of the limit).
FREE_ORDER_MIN = 0.5


def free_order_fields(packing, h, values, preds, *, fit_chi=True):
    """Second estimate of the reference: Richardson with the observed order, not clamped.

    The voxel study clamps the order to [1, 2] (:data:`pyetc.fem.voxel.ORDER_BOUNDS`)
    because the face scheme is first order.  On a DEM packing with small
    contacts the observed order stays below 1 at affordable grids (0.45, 0.72,
    0.67 measured on ``tests/data/fem/rubber40.h5``): the necks are still being
    resolved, so the clamped value may be high.  The unclamped value is the
    other end of the plausible range: if the order rises towards 1 on finer
    grids, the remaining change is smaller than it predicts.

    Returns
    -------
    dict
        ``reference_free_order`` (None without an observed order),
        ``rows_free_order`` (relative errors against it) and, with ``fit_chi``,
        ``chi_fit_free_order``.  Not given for an observed order below
        :data:`FREE_ORDER_MIN`.
    """
    from .richardson import richardson

    free = richardson(h, values)
    out = {"reference_free_order": None, "observed_order": free.order,
           "rows_free_order": [], "chi_fit_free_order": None}
    if free.order is None or free.order < FREE_ORDER_MIN:
        return out
    out["reference_free_order"] = free.extrapolated
    out["rows_free_order"] = compare.compare_rows(free.extrapolated, preds)
    if fit_chi:
        out["chi_fit_free_order"] = compare.fit_chi_network(packing, free.extrapolated)
    return out


def two_material_copy(packing, name="glass", conductivity=1.1, every=2):
    """The same geometry with every ``every``-th particle (by index) of another material.

    Conduction only: radii, positions and contacts stay those of the DEM run, so a
    one-material DEM packing becomes a mixed-conductivity reference geometry
    (docs/validation.md, 5.3).  The new material has ``conductivity`` W/(m K).
    """
    from dataclasses import replace

    if int(every) != every or every < 1:
        raise ModelError(f"every must be a whole number >= 1, got {every!r}")
    if name in packing.material_names:
        raise ModelError(f"the packing already has a material {name!r}; name the new one "
                         f"otherwise")
    require_positive(conductivity=conductivity)
    material = np.asarray(packing.material).copy()
    material[::int(every)] = len(packing.materials)
    materials = list(packing.materials) + [(name, {"conductivity": float(conductivity)})]
    return replace(packing, material=material, materials=materials)


def conducts_along_z(packing, k_sphere):
    """True when a cluster of overlapping spheres with k > 0 winds around the periodic
    cell along z (:func:`pyetc.etc.wrapping_components`).

    A bottom-to-top band test is not it in a periodic cell: it misses a path through
    the z boundary and passes a chain with a gap across it.
    """
    from ..etc import wrapping_components

    c = packing.contacts
    m = (c.overlap > 0) & (k_sphere[c.i] > 0) & (k_sphere[c.j] > 0)
    _, _, _, axes = wrapping_components(packing.n_particles, c.i[m], c.j[m], c.branch[m],
                                        packing.box_lengths)
    return bool(axes[:, 2].any())


def random_case(packing=None, *, level="fine", levels=None, chis=compare.CHI_VALUES, n=30,
                phi_nominal=0.72, polydispersity=0.2, seed=1, fit_chi=True, cut_bridges=True):
    """Small periodic random packing: voxel FV k_zz vs the periodic network with each law.

    Parameters
    ----------
    packing : pyetc.packing.Packing, optional
        Periodic packing; each material's ``conductivity`` is used (default
        1 W/(m K)), e.g. the DEM packing ``tests/data/fem/rubber40.h5`` or its
        :func:`two_material_copy`.
        Without one, the soft-sphere packing of :mod:`pyetc.fem.random_packing`
        is generated from ``n``, ``phi_nominal``, ``polydispersity``, ``seed``.
    level : {'coarse', 'fine'}
        Refinement levels of :data:`RANDOM_LEVELS`; ``levels`` overrides them.
    levels : sequence of int, optional
        Cells along z per level, at least three (any ratios: the observed order
        solves the uneven-ratio equation, :func:`pyetc.fem.richardson.richardson`).
    chis : sequence of float
        Yun-Evans chi values tabulated.
    fit_chi : bool
        Also fit the chi whose network reproduces the reference (about 30
        network solves).
    cut_bridges : bool
        Cut out the voxel cells that would join two spheres across a pore
        (:func:`pyetc.fem.voxel.bridge_cells`; docs/validation.md, "Known biases"),
        the default; False reproduces the uncut scheme.

    Returns
    -------
    dict
        JSON-ready record; ``rows`` are the relative errors of every law,
        ``law_times`` the wall time of each network build + solve.
    """
    from .random_packing import relaxed_packing

    if packing is None:
        packing = relaxed_packing(n, phi_nominal=phi_nominal, radius=1.0,
                                  polydispersity=polydispersity, seed=seed)
    if not np.all(packing.periodic):
        raise ModelError("the random-packing reference needs a packing periodic on all axes")
    # checked before the voxel study (a missing or NaN conductivity was found only by
    # the network laws after it, or read as "no conducting path")
    k_mat = material_conductivities(packing)
    k_sphere = k_mat[packing.material]
    # one material: k scales the solve; several: each sphere carries its own k
    # (cells owned by the sphere nearest in power distance, harmonic mean across faces)
    # before the voxel study: without a conducting path along z the reference and every
    # law are 0 (it ended in a ZeroDivisionError, an IndexError or "-100 %" errors)
    if not conducts_along_z(packing, k_sphere):
        raise ModelError("the packing has no conducting path along z (no cluster of "
                         "overlapping spheres with k > 0 winds around the cell along z): "
                         "the reference and every law are 0")
    # a path of other spheres is not enough: the voxel scheme takes positive sphere
    # conductivities only (SphereGeometry refused them after the laws, naming none)
    if np.any(k_sphere == 0):
        name = packing.material_names[int(packing.material[np.argmax(k_sphere == 0)])]
        raise ConfigError("the voxel reference needs every sphere's conductivity > 0",
                          field=f"materials.{name}", value=0.0)
    uniform = bool(np.all(k_sphere == k_sphere[0]))
    k = float(k_sphere[0]) if uniform else 1.0
    geom = SphereGeometry(packing.positions, packing.radii, packing.box_lo, packing.box_hi,
                          periodic=True, conductivities=None if uniform else k_sphere)
    lv = tuple(int(x) for x in levels) if levels is not None else _levels(RANDOM_LEVELS, level)
    study, t_ref = _timed(voxel_study, geom, lv, conductivity=k, cut_bridges=cut_bridges)
    k_ref = study.extrapolated
    preds, times, edges = compare.packing_predictions(packing, chis)
    c = packing.contacts
    c = c.subset(c.overlap > 0)
    ri, rj = packing.radii[c.i], packing.radii[c.j]
    rmin = np.minimum(ri, rj)
    a_g = laws.lens_radius(ri, rj, np.linalg.norm(c.branch, axis=1))
    a_H = laws.hertz_radius(ri, rj, c.overlap)
    V, N = packing.volume, packing.n_particles
    phi = float(np.sum(4.0 / 3.0 * math.pi * packing.radii ** 3) / V)
    extra = free_order_fields(packing, study.h, study.values, preds, fit_chi=fit_chi)
    chi = compare.fit_chi_network(packing, k_ref) if fit_chi else None
    return {
        "chi_fit": chi, **extra,
        "case": "random", "n_particles": N, "box": packing.box_lengths.tolist(),
        "materials": {name: {"conductivity": float(kk), "count": int(np.sum(packing.material == m))}
                      for m, ((name, _), kk) in enumerate(zip(packing.materials, k_mat))
                      if np.any(packing.material == m)},
        "cut_bridges": bool(cut_bridges), "cells_cut": [r.n_cut for r in study.results],
        "nominal_solid_fraction": phi, "coordination": 2.0 * len(c) / N, "n_contacts": len(c),
        "n_edges": edges,
        "a_over_r_quartiles": np.percentile(a_g / rmin, [0, 25, 50, 75, 100]).tolist(),
        "hertz_a_over_r_quartiles": np.percentile(a_H / rmin, [0, 25, 50, 75, 100]).tolist(),
        "max_overlap_over_r": float(np.max(c.overlap / rmin)) if len(c) else 0.0,
        "packing_attrs": {kk: (v if isinstance(v, (int, float, str)) else str(v))
                          for kk, v in packing.attrs.items()
                          if kk not in ("deck", "scene", "run_info")},
        "conductivity": k, "reference": k_ref, "quantity": "k_zz (W/(m K))",
        "study": study.as_dict(), "wall_time_reference": t_ref,
        "wall_time_laws": float(sum(times.values())), "law_times": times,
        "rows": compare.compare_rows(k_ref, preds),
    }
