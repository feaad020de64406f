"""Cubic lattices of overlapping spheres reduced to one eighth of the unit cell.

For simple-cubic (SC), body-centred (BCC) and face-centred (FCC) lattices of
identical spheres with heat driven along z, the planes x = 0, x = s/2,
y = 0, y = s/2 are mirror planes of the lattice (so of the temperature field:
insulated), and the planes z = 0 and z = s/2 are mirror planes that contain
sphere centres or contact planes, which the applied gradient makes
isotherms (reflection maps T to -T about the plane's mean temperature).  So the
periodic-lattice ETC is the ETC of the box ``[0, s/2]^3`` with T fixed on its
two z faces and insulated sides:  ``k_eff = Q (s/2) / ((s/2)^2 dT)``.

The lattices are parametrised by the contact radius ``a`` of nearest
neighbours (the geometric lens radius, the exact radius of the circle where
the two spheres meet).  The nearest-neighbour distance is
``d = 2 sqrt(r^2 - a^2)`` and the cubic cell edge ``s = d`` (SC),
``2 d / sqrt(3)`` (BCC), ``sqrt(2) d`` (FCC).  BCC second neighbours (at ``s``)
start to overlap at a/r = 0.5; :func:`lattice_geometry` refuses that range
so every case has nearest-neighbour contacts only.

``chain`` is a tetragonal lattice whose lateral spacing ``2 W`` exceeds the
diameter (no lateral contacts): a periodic chain, the 3D twin of
:mod:`pyetc.fem.axisym`, used to calibrate the voxel solver.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from ..errors import ModelError
from ._checks import require_positive
from .voxel import SphereGeometry

#: Sites of the conventional cubic cell (units of the edge s).
BASES = {
    "sc": [(0, 0, 0)],
    "bcc": [(0, 0, 0), (0.5, 0.5, 0.5)],
    "fcc": [(0, 0, 0), (0.5, 0.5, 0), (0.5, 0, 0.5), (0, 0.5, 0.5)],
}
#: Coordination number (nearest neighbours).
COORDINATION = {"sc": 6, "bcc": 8, "fcc": 12, "chain": 2}
#: Largest a/r (exclusive) a lattice case takes: where the nominal solid fraction
#: (N V_sphere / V, lenses counted twice) reaches 1 (SC 0.5919, BCC 0.4760, FCC
#: 0.4260), before the contact discs meet (SC 0.707, FCC 0.5) or BCC's second
#: neighbours touch (0.5); the parallel-column rows need that fraction below 1.
LATTICE_MAX_A_OVER_R = {"sc": 0.59, "bcc": 0.47, "fcc": 0.42, "chain": 1.0}
#: Network ETC of the lattice is ``LATTICE_FACTOR * H / s`` (derivation in
#: docs/validation.md: the affine field is exact on a Bravais lattice, and
#: sum over contacts per cell of l_z^2 = s^2 (SC), 2 s^2 (BCC), 4 s^2 (FCC)).
LATTICE_FACTOR = {"sc": 1.0, "bcc": 2.0, "fcc": 4.0}


@dataclass
class LatticeCase:
    """A lattice and its reduced cell.

    Attributes
    ----------
    kind : str
        'sc', 'bcc', 'fcc' or 'chain'.
    a_over_r : float
        Nearest-neighbour contact (lens) radius over r.
    radius : float
        Sphere radius r, m.
    d : float
        Nearest-neighbour centre distance, m.
    s : float
        Cubic cell edge, m (for 'chain' the axial period d).
    geometry : SphereGeometry
        The reduced cell with every sphere that intersects it.
    lateral : float
        Lateral width of the reduced cell (s/2, or W for the chain), m.
    """

    kind: str
    a_over_r: float
    radius: float
    d: float
    s: float
    geometry: SphereGeometry
    lateral: float

    @property
    def overlap(self):
        """delta = 2 r - d, m."""
        return 2.0 * self.radius - self.d

    @property
    def coordination(self):
        return COORDINATION[self.kind]

    @property
    def nominal_solid_fraction(self):
        """N V_sphere / V, counting the lens volumes twice (as a DEM code reports phi)."""
        if self.kind == "chain":
            return 4.0 / 3.0 * math.pi * self.radius ** 3 / (self.d * (2 * self.lateral) ** 2)
        return len(BASES[self.kind]) * 4.0 / 3.0 * math.pi * self.radius ** 3 / self.s ** 3

    def network_keff(self, H):
        """Network ETC along z for a uniform link conductance H (W/K), W/(m K)."""
        if self.kind == "chain":
            return H * self.d / (2 * self.lateral) ** 2
        return LATTICE_FACTOR[self.kind] * H / self.s

    def keff_from_Q(self, Q):
        """ETC from the heat rate Q of the reduced cell for dT = 1 K."""
        L = self.geometry.lengths
        return Q * L[2] / (L[0] * L[1])


def lattice_geometry(kind, a_over_r, *, radius=1.0, chain_width=1.2, chain_period=False):
    """Reduced cell of a cubic lattice (or chain) with contact radius a.

    Parameters
    ----------
    kind : {'sc', 'bcc', 'fcc', 'chain'}
    a_over_r : float
        Nearest-neighbour lens radius over r, in (0, LATTICE_MAX_A_OVER_R[kind]): SC 0.59, BCC 0.47, FCC 0.42, chain 1.
    radius : float
        r in m.
    chain_width : float
        For 'chain': lateral half-width W of the cell in units of r (> 1).
    chain_period : bool
        For 'chain': a cell from equator to equator (height d, contact plane at
        mid-height) instead of equator to contact plane (d/2).  With an odd
        number of cells along z the contact plane then cuts through the middle
        of a cell instead of lying on a face: the off-grid neck of
        docs/validation.md, "Known biases of the voxel reference".

    Returns
    -------
    LatticeCase
    """
    kind = kind.lower()
    if kind not in COORDINATION:
        raise ModelError(f"unknown lattice {kind!r}; choose sc, bcc, fcc or chain")
    if not 0.0 < a_over_r < 1.0:
        raise ModelError(f"a/r must lie in (0, 1), got {a_over_r!r}")
    require_positive(radius=radius)
    # the parallel-column rows need a nominal solid fraction (lenses counted twice)
    # below 1; it reaches 1 before contact discs meet or BCC's second neighbours touch
    if a_over_r >= LATTICE_MAX_A_OVER_R.get(kind, 1.0):
        raise ModelError(f"the nominal solid fraction of {kind.upper()} reaches 1 near "
                         f"a/r = {LATTICE_MAX_A_OVER_R[kind]:.3g}; use a/r < "
                         f"{LATTICE_MAX_A_OVER_R[kind]:.3g}")
    r = float(radius)
    d = 2.0 * r * math.sqrt(1.0 - a_over_r ** 2)
    if kind == "chain":
        if chain_width <= 1.0:
            raise ModelError("chain_width must exceed 1 (no lateral contacts)")
        W = chain_width * r
        geom = SphereGeometry([[0, 0, 0], [0, 0, d]], r, [0, 0, 0],
                              [W, W, d if chain_period else d / 2])
        return LatticeCase(kind, float(a_over_r), r, d, d, geom, W)
    s = {"sc": d, "bcc": 2.0 * d / math.sqrt(3.0), "fcc": math.sqrt(2.0) * d}[kind]
    half = s / 2.0
    centres = []
    for cell in itertools.product(range(-1, 2), repeat=3):
        for b in BASES[kind]:
            c = (np.array(cell, float) + np.array(b, float)) * s
            # keep spheres that reach into the box [0, s/2]^3
            nearest = np.clip(c, 0.0, half)
            if np.linalg.norm(c - nearest) < r:
                centres.append(c)
    geom = SphereGeometry(np.array(centres), r, [0, 0, 0], [half, half, half])
    return LatticeCase(kind, float(a_over_r), r, d, s, geom, half)
