"""Axisymmetric finite-element reference for a periodic chain of overlapping spheres.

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
class ChainResult:
    """One axisymmetric solve.

    Attributes
    ----------
    a_over_r : float
        Contact radius over sphere radius.
    radius, conductivity : float
        Sphere radius r (m) and conductivity k (W/(m K)).
    H : float
        Centre-to-centre link conductance of one sphere, W/K.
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

    a_over_r: float
    radius: float
    conductivity: float
    H: float
    factor: float
    n_dofs: int
    n_elements: int
    wall_time: float
    flux_mismatch: float

    @property
    def H_over_bob(self):
        """H / (2 k a): 1 is the Holm small-contact limit."""
        return self.H / (2.0 * self.conductivity * self.a_over_r * self.radius)

    def as_dict(self):
        d = dict(self.__dict__)
        d["H_over_bob"] = self.H_over_bob
        return d


def _mesh_quarter(a, r, factor):
    """Quadratic triangle mesh of the sphere quarter via gmsh; returns (points (2, N), t (6, E))."""
    try:
        import gmsh
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise SolverError("the axisymmetric FEM reference needs gmsh "
                          "(pip install 'pyetc[fem]')") from exc
    h = math.sqrt(r * r - a * a)
    own = not gmsh.isInitialized()
    if own:
        gmsh.initialize(interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("sphere-quarter")
        geo = gmsh.model.geo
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
        fd = gmsh.model.mesh.field
        dist = fd.add("Distance")
        fd.setNumbers(dist, "PointsList", [p2])
        me = fd.add("MathEval")
        hmin = C_MIN * a * factor ** MIN_SIZE_POWER
        fd.setString(me, "F", f"Min({factor * C_MAX * r}, {hmin} + {factor * GRADING}*F{dist})")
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
        gmsh.model.remove()
    finally:
        if own:
            gmsh.finalize()
    index = np.zeros(int(tags.max()) + 1, dtype=np.int64)
    index[tags.astype(np.int64)] = np.arange(tags.size)
    pts = np.asarray(coords).reshape(-1, 3)[:, :2]
    return pts, index[conn]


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
    import meshio
    from skfem import Basis, BilinearForm, ElementTriP2, condense, solve
    from skfem.helpers import dot, grad
    from skfem.io.meshio import from_meshio

    if not 0.0 < a_over_r < 1.0:
        raise ModelError(f"a/r must lie in (0, 1), got {a_over_r!r}")
    t0 = time.perf_counter()
    r = float(radius)
    a = a_over_r * r
    h = math.sqrt(r * r - a * a)
    pts, conn = _mesh_quarter(a, r, factor)
    mesh = from_meshio(meshio.Mesh(np.column_stack([pts, np.zeros(len(pts))]),
                                   [("triangle6", conn)]))
    basis = Basis(mesh, ElementTriP2(), intorder=6)
    k = float(conductivity)

    @BilinearForm
    def conduction(u, v, w):
        # axisymmetric weak form: the rho Jacobian of the cylindrical volume element
        return k * dot(grad(u), grad(v)) * w.x[0]

    A = conduction.assemble(basis)
    tol = 1e-9 * r
    bottom = basis.get_dofs(lambda x: np.abs(x[1]) < tol).all()
    top = basis.get_dofs(lambda x: (np.abs(x[1] - h) < tol) & (x[0] <= a + tol)).all()
    T = np.zeros(basis.N)
    T[top] = 1.0
    fixed = np.concatenate([bottom, top])
    T = solve(*condense(A, np.zeros(basis.N), x=T, D=fixed))
    R = A @ T                                   # reaction fluxes / (2 pi)
    q_top, q_bot = R[top].sum(), -R[bottom].sum()
    q = 2.0 * math.pi * float(T @ R)            # energy identity, Delta T = 1
    if not np.isfinite(q) or q <= 0:
        raise SolverError(f"axisymmetric solve failed for a/r={a_over_r} (Q={q})")
    return ChainResult(
        a_over_r=float(a_over_r), radius=r, conductivity=k, H=q / 2.0, factor=float(factor),
        n_dofs=int(basis.N), n_elements=int(mesh.nelements),
        wall_time=time.perf_counter() - t0,
        flux_mismatch=float(abs(q_top - q_bot) / abs(q_top)))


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
