"""Axisymmetric finite-element reference for a periodic chain of overlapping spheres.

:func:`chain_conductance` solves the chain of identical spheres described below;
:func:`pair_conductance` two different spheres (radii and conductivities) sharing
one disc, the unit of an alternating chain A B A B, on the same graded meshes
(docs/validation.md, "Dissimilar pairs").

Geometry and symmetry
---------------------
A periodic chain of identical spheres (radius ``r``, conductivity ``k``) whose
neighbours overlap so that every pair shares a flat contact disc of radius
``a``.  The centre spacing is ``d = 2 h`` with ``h = sqrt(r^2 - a^2)``, the
distance from a centre to its contact plane.  With fixed temperatures far up
and down the chain, two symmetries make the problem one sphere quarter:

* every contact plane is an isotherm: reflecting the chain about a contact
  plane maps it onto itself and maps the temperature T to 2 T_c - T;
* the equatorial plane of every sphere is an isotherm for the same reason
  (reflection about the equator, T -> T_mean reflected).

So the reference solves, in the meridian half-plane (rho >= 0, z), the region
``0 <= z <= h, rho^2 + z^2 <= r^2`` with T = 0 on the equator disc (z = 0),
T = 1 on the contact disc (z = h, rho <= a), and insulated elsewhere (the
free sphere surface; the axis is a natural boundary of the axisymmetric
weak form).  The heat rate of that quarter is ``Q_half = 2 pi int k |grad T|^2
rho drho dz`` (energy identity with Delta T = 1), and the conductance of one
whole sphere between its two contact discs is ``G = Q_half / 2`` (two halves in
series).  In a chain that is exactly the centre-to-centre link conductance a
network assigns to one contact, so ``H_fem = G`` is compared with the pair
laws directly.  The chain's effective conductivity for a cell of
cross-section ``A_cell`` is ``k_eff = H d / A_cell`` for network and continuum
alike, so relative errors of H are relative errors of k_eff.

Discretisation and its error control
------------------------------------
The temperature is singular at the edge of the contact disc (Dirichlet meets
Neumann at an interior angle ``pi - asin(a/r)``, so T ~ s^(1/2) with s the
distance to the edge).  gmsh meshes the quarter with quadratic (6-node,
curved, on the exact sphere) triangles whose size grows linearly with the
distance ``s`` from the disc edge::

    h(s) = min(f c_max r, c_min a f^4 + f g s)

and scikit-fem solves with isoparametric P2 elements.  The size field makes
the element size proportional to the distance from the singular point (a
graded mesh), which restores the smooth-solution convergence rate.  The
refinement factor ``f`` is the only knob of a study: :func:`chain_study`
solves at ``f, f/2, f/4, ...`` and reports the observed order and a Richardson
extrapolation (see :mod:`pyetc.fem.richardson`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ..errors import ModelError, SolverError
from ._checks import require_positive
from .richardson import richardson

#: Level names of the CLI and tests mapped to the refinement factor f.
LEVELS = {"coarse": 1.0, "medium": 0.5, "fine": 0.25, "finest": 0.125}

#: Size-field constants (units of a and r); chosen so that the coarse level
#: already has a few elements across the contact disc and the far field.
C_MIN = 0.08
C_MAX = 0.12
GRADING = 0.25
#: The smallest element, at the disc edge, shrinks as f**MIN_SIZE_POWER.
MIN_SIZE_POWER = 4


@dataclass
class _Solve:
    """What every axisymmetric solve reports (fields shared by the result classes).

    Attributes
    ----------
    H : float
        Centre-to-centre link conductance, W/K.
    factor : float
        Mesh refinement factor f (smaller is finer).
    n_dofs, n_elements : int
        Size of the P2 discretisation.
    wall_time : float
        Seconds for meshing + assembly + solve.
    flux_mismatch : float
        |Q_top - Q_bottom| / Q from the reaction fluxes on the two Dirichlet
        discs (a check of the solve, not of the mesh).
    """

    H: float
    factor: float
    n_dofs: int
    n_elements: int
    wall_time: float
    flux_mismatch: float

    def as_dict(self):
        d = {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.__dict__.items()}
        d["H_over_bob"] = self.H_over_bob
        return d


@dataclass
class ChainResult(_Solve):
    """One axisymmetric solve of the identical-sphere chain (fields of ``_Solve`` too).

    Attributes
    ----------
    a_over_r : float
        Contact radius over sphere radius.
    radius, conductivity : float
        Sphere radius r (m) and conductivity k (W/(m K)).
    """

    a_over_r: float = 0.0
    radius: float = 1.0
    conductivity: float = 1.0

    @property
    def H_over_bob(self):
        """H / (2 k a): 1 is the Holm small-contact limit."""
        return self.H / (2.0 * self.conductivity * self.a_over_r * self.radius)


def _gmsh():
    try:
        import gmsh
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise SolverError("the axisymmetric FEM reference needs gmsh "
                          "(pip install 'pyetc[fem]')") from exc
    return gmsh


def _graded_p2_mesh(gmsh, edge_point, a, cap, factor):
    """Size field graded from the disc edge, 6-node triangles; returns (points (N, 2), t (E, 6))."""
    fd = gmsh.model.mesh.field
    dist = fd.add("Distance")
    fd.setNumbers(dist, "PointsList", [edge_point])
    me = fd.add("MathEval")
    hmin = C_MIN * a * factor ** MIN_SIZE_POWER
    fd.setString(me, "F", f"Min({factor * C_MAX * cap}, {hmin} + {factor * GRADING}*F{dist})")
    fd.setAsBackgroundMesh(me)
    for opt, val in (("Mesh.MeshSizeExtendFromBoundary", 0), ("Mesh.MeshSizeFromPoints", 0),
                     ("Mesh.MeshSizeFromCurvature", 0), ("Mesh.Algorithm", 6),
                     ("Mesh.ElementOrder", 2), ("Mesh.SecondOrderLinear", 0),
                     ("Mesh.HighOrderOptimize", 0)):
        gmsh.option.setNumber(opt, val)
    gmsh.model.mesh.generate(2)
    tags, coords, _ = gmsh.model.mesh.getNodes()
    etypes, _, enodes = gmsh.model.mesh.getElements(2)
    if 9 not in list(etypes):
        raise SolverError("gmsh did not produce 6-node triangles")
    conn = np.asarray(enodes[list(etypes).index(9)], dtype=np.int64).reshape(-1, 6)
    index = np.zeros(int(tags.max()) + 1, dtype=np.int64)
    index[tags.astype(np.int64)] = np.arange(tags.size)
    return np.asarray(coords).reshape(-1, 3)[:, :2], index[conn]


def _meshed(build, name):
    """Run ``build(gmsh, geo)`` in a gmsh model of its own; returns what it returns."""
    gmsh = _gmsh()
    own = not gmsh.isInitialized()
    if own:
        gmsh.initialize(interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add(name)
        out = build(gmsh, gmsh.model.geo)
        gmsh.model.remove()
    finally:
        if own:
            gmsh.finalize()
    return out


def _mesh_quarter(a, r, factor):
    """Quadratic triangle mesh of the sphere quarter via gmsh; returns (points (N, 2), t (E, 6))."""
    h = math.sqrt(r * r - a * a)

    def build(gmsh, geo):
        p0 = geo.addPoint(0, 0, 0)      # sphere centre, on the axis
        p1 = geo.addPoint(r, 0, 0)      # equator rim
        p2 = geo.addPoint(a, h, 0)      # contact-disc edge (the singular point)
        p3 = geo.addPoint(0, h, 0)      # contact-disc centre
        l_eq = geo.addLine(p0, p1)
        l_arc = geo.addCircleArc(p1, p0, p2)
        l_disc = geo.addLine(p2, p3)
        l_axis = geo.addLine(p3, p0)
        loop = geo.addCurveLoop([l_eq, l_arc, l_disc, l_axis])
        geo.addPlaneSurface([loop])
        geo.synchronize()
        return _graded_p2_mesh(gmsh, p2, a, r, factor)

    return _meshed(build, "sphere-quarter")


def _mesh_pair(a, ra, rb, factor):
    """Mesh of the half spheres A (equator z = 0 to the disc) and B (disc to its equator).

    The contact disc z = h_A, rho <= a is a curve shared by the two surfaces, so
    no element straddles the material interface.
    """
    ha, hb = math.sqrt(ra * ra - a * a), math.sqrt(rb * rb - a * a)

    def build(gmsh, geo):
        ca = geo.addPoint(0, 0, 0)              # centre of A, on its equator
        ea = geo.addPoint(ra, 0, 0)             # equator rim of A
        edge = geo.addPoint(a, ha, 0)           # contact-disc edge (the singular point)
        disc = geo.addPoint(0, ha, 0)           # contact-disc centre
        cb = geo.addPoint(0, ha + hb, 0)        # centre of B, on its equator
        eb = geo.addPoint(rb, ha + hb, 0)       # equator rim of B
        l_disc = geo.addLine(edge, disc)
        loop_a = geo.addCurveLoop([geo.addLine(ca, ea), geo.addCircleArc(ea, ca, edge), l_disc,
                                   geo.addLine(disc, ca)])
        loop_b = geo.addCurveLoop([-l_disc, geo.addCircleArc(edge, cb, eb), geo.addLine(eb, cb),
                                   geo.addLine(cb, disc)])
        geo.addPlaneSurface([loop_a])
        geo.addPlaneSurface([loop_b])
        geo.synchronize()
        return _graded_p2_mesh(gmsh, edge, a, max(ra, rb), factor)

    return _meshed(build, "sphere-pair")


def chain_conductance(a_over_r, *, factor=1.0, radius=1.0, conductivity=1.0):
    """Link conductance of a periodic chain of overlapping spheres (axisymmetric P2 FEM).

    Parameters
    ----------
    a_over_r : float
        Contact-disc radius over sphere radius, in (0, 1).
    factor : float
        Mesh refinement factor f of the size field (see module docstring);
        halving it halves the graded and the largest elements and makes the
        smallest, at the disc edge, 16 times smaller (the f^4 term).
    radius : float
        Sphere radius r in m.
    conductivity : float
        Solid conductivity k in W/(m K).

    Returns
    -------
    ChainResult
    """
    require_positive(factor=factor, radius=radius, conductivity=conductivity)
    if not 0.0 < a_over_r < 1.0:
        raise ModelError(f"a/r must lie in (0, 1), got {a_over_r!r}")
    t0 = time.perf_counter()
    r, k = float(radius), float(conductivity)
    a = a_over_r * r
    h = math.sqrt(r * r - a * a)
    pts, conn = _mesh_quarter(a, r, factor)
    q, mismatch, n_dofs, n_el = _solve(pts, conn, lambda z: k, 0.0, h, top_rho=a)
    if not np.isfinite(q) or q <= 0:
        raise SolverError(f"axisymmetric solve failed for a/r={a_over_r} (Q={q})")
    return ChainResult(
        a_over_r=float(a_over_r), radius=r, conductivity=k, H=q / 2.0, factor=float(factor),
        n_dofs=n_dofs, n_elements=n_el, wall_time=time.perf_counter() - t0,
        flux_mismatch=mismatch)


def chain_study(a_over_r, *, factors=(1.0, 0.5, 0.25), radius=1.0, conductivity=1.0):
    """Refinement study of :func:`chain_conductance` (factors in decreasing order).

    Returns
    -------
    RefinementStudy
        Values H at each factor, observed order, Richardson-extrapolated H and
        its error estimate; ``results`` holds the :class:`ChainResult` records.
    """
    res = [chain_conductance(a_over_r, factor=f, radius=radius, conductivity=conductivity)
           for f in factors]
    study = richardson([x.factor for x in res], [x.H for x in res])
    study.results = res
    return study


@dataclass
class PairResult(_Solve):
    """One axisymmetric solve of a dissimilar pair (:func:`pair_conductance`; fields of
    ``_Solve`` too, ``flux_mismatch`` on the two equators).

    Attributes
    ----------
    a : float
        Contact-disc radius, m.
    radii, conductivities : tuple of float
        (r_A, r_B) in m and (k_A, k_B) in W/(m K).
    """

    a: float = 0.0
    radii: tuple = (1.0, 1.0)
    conductivities: tuple = (1.0, 1.0)

    @property
    def H_over_bob(self):
        """H / (2 k_h a), k_h the harmonic mean: 1 is the small-contact limit of two half-spaces."""
        ka, kb = self.conductivities
        return self.H * (ka + kb) / (4.0 * ka * kb * self.a)


def _solve(pts, conn, conductivity, bottom_z, top_z, top_rho=None):
    """P2 solve on a meridian mesh: T = 0 on the line z = bottom_z, 1 on z = top_z (rho <=
    top_rho), insulated elsewhere. ``conductivity(z)`` gives k at the quadrature points.

    Returns (Q, flux mismatch, n_dofs, n_elements); Q = 2 pi T.A.T is the heat rate for 1 K.
    """
    import meshio
    from skfem import Basis, BilinearForm, ElementTriP2, condense, solve
    from skfem.helpers import dot, grad
    from skfem.io.meshio import from_meshio

    mesh = from_meshio(meshio.Mesh(np.column_stack([pts, np.zeros(len(pts))]),
                                   [("triangle6", conn)]))
    basis = Basis(mesh, ElementTriP2(), intorder=6)

    @BilinearForm
    def conduction(u, v, w):
        # axisymmetric weak form: the rho Jacobian of the cylindrical volume element
        return conductivity(w.x[1]) * dot(grad(u), grad(v)) * w.x[0]

    A = conduction.assemble(basis)
    tol = 1e-9 * float(np.max(np.abs(pts)))
    bottom = basis.get_dofs(lambda x: np.abs(x[1] - bottom_z) < tol).all()
    top = basis.get_dofs(lambda x: (np.abs(x[1] - top_z) < tol)
                         & (x[0] <= (np.inf if top_rho is None else top_rho + tol))).all()
    T = np.zeros(basis.N)
    T[top] = 1.0
    T = solve(*condense(A, np.zeros(basis.N), x=T, D=np.concatenate([bottom, top])))
    R = A @ T                                   # reaction fluxes / (2 pi)
    q_top, q_bot = R[top].sum(), -R[bottom].sum()
    q = 2.0 * math.pi * float(T @ R)            # energy identity, Delta T = 1
    return q, float(abs(q_top - q_bot) / abs(q_top)), int(basis.N), int(mesh.nelements)


def check_pair(a, radii, conductivities):
    """Refuse a pair geometry :func:`pair_conductance` cannot solve; return it as floats.

    Cheap (no mesh), so that a study of several discs checks every one before the
    first solve.

    Returns
    -------
    (r_A, r_B, k_A, k_B, a) : floats
    """
    if len(radii) != 2 or len(conductivities) != 2:
        raise ModelError(f"a pair needs two radii and two conductivities, got radii={radii!r}, "
                         f"conductivities={conductivities!r}")
    require_positive(a=a, r_A=radii[0], r_B=radii[1], k_A=conductivities[0], k_B=conductivities[1])
    ra, rb = (float(x) for x in radii)
    ka, kb = (float(x) for x in conductivities)
    a = float(a)
    if not (0.0 < a < min(ra, rb)) or not (ka > 0 and kb > 0):
        raise ModelError(f"a pair needs 0 < a < min(r_A, r_B) and k > 0, got a={a!r}, "
                         f"radii={radii!r}, conductivities={conductivities!r}")
    if math.sqrt(ra * ra - a * a) + math.sqrt(rb * rb - a * a) <= max(ra, rb):
        # the two neighbours of the smaller sphere in A B A B would overlap each other
        raise ModelError(f"a = {a!r} is too large for radii {ra!r}, {rb!r}: in the alternating "
                         f"chain the pair stands for, the larger spheres on either side of the "
                         f"smaller one would overlap (needs sqrt(r_A^2 - a^2) + sqrt(r_B^2 - a^2) "
                         f"> max(r_A, r_B))")
    return ra, rb, ka, kb, a


def pair_conductance(a, radii, conductivities, *, factor=1.0):
    """Link conductance of two different spheres sharing a contact disc (axisymmetric P2 FEM).

    The pair is a unit of the alternating periodic chain A B A B ...: each sphere
    lies between two of the other kind, so reflecting the chain about any sphere's
    equatorial plane maps it onto itself, and every equator is an isotherm, the
    sphere's temperature of a network (docs/validation.md, "Dissimilar pairs"). The
    region is half of A (its equator to the disc) and half of B (the disc to its
    equator), T = 0 and 1 on the two equators, insulated free surfaces; the disc is
    an interior interface (continuous T and flux), not an isotherm as in the chain
    of identical spheres. H = Q / (1 K) is the heat rate between the equators.

    Parameters
    ----------
    a : float
        Contact-disc radius, m; below both radii.
    radii : (float, float)
        r_A, r_B in m.
    conductivities : (float, float)
        k_A, k_B in W/(m K).
    factor : float
        Mesh refinement factor f (see the module docstring); the size field is
        graded from the disc edge and capped at f C_MAX max(r_A, r_B).

    Returns
    -------
    PairResult
    """
    require_positive(factor=factor)
    ra, rb, ka, kb, a = check_pair(a, radii, conductivities)
    t0 = time.perf_counter()
    ha, hb = math.sqrt(ra * ra - a * a), math.sqrt(rb * rb - a * a)
    pts, conn = _mesh_pair(a, ra, rb, factor)
    # quadrature points are interior to elements, and no element straddles the disc
    q, mismatch, n_dofs, n_el = _solve(pts, conn, lambda z: np.where(z < ha, ka, kb),
                                       0.0, ha + hb)
    if not np.isfinite(q) or q <= 0:
        raise SolverError(f"axisymmetric pair solve failed for a={a}, radii={radii} (Q={q})")
    return PairResult(a=a, radii=(ra, rb), conductivities=(ka, kb), H=q, factor=float(factor),
                      n_dofs=n_dofs, n_elements=n_el, wall_time=time.perf_counter() - t0,
                      flux_mismatch=mismatch)


def pair_study(a, radii, conductivities, *, factors=(1.0, 0.5, 0.25)):
    """Refinement study of :func:`pair_conductance` (factors in decreasing order).

    Returns
    -------
    RefinementStudy
        of H; ``results`` holds the :class:`PairResult` records.
    """
    res = [pair_conductance(a, radii, conductivities, factor=f) for f in factors]
    study = richardson([x.factor for x in res], [x.H for x in res])
    study.results = res
    return study

