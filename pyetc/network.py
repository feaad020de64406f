"""Assemble the thermal conductance network of a packing (docs/network.md).

Nodes are particles; edges are contacts (overlap > 0) and, for laws that use
them, near-contacts with surface gap below epsilon R_ij.  Everything is
vectorised over edges: no Python loop over particles or contacts.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from . import laws
from .errors import ConfigError, PackingError
from .neighbors import check_periodic_cell, find_pairs, round_off_overlap


#: Smallest particle-to-fluid conductivity ratio for which the yun-evans law is used
#: without a note (its core assumes k_h/k_f >> 1; at 2 it gave k_eff below the Wiener
#: lower bound of the mixture).
YUN_EVANS_MIN_ALPHA = 3.0


@dataclass
class Network:
    """A conductance network.

    Attributes
    ----------
    n : int
        Number of nodes (particles).
    i, j : (E,) int64
        Edge end nodes, i < j.
    H : (E,) float
        Edge conductances, W/K (all > 0).
    branch : (E, 3) float
        Vector from node i to node j (minimum image), m.
    overlap : (E,) float
        r_i + r_j - d, m (negative for near-contacts).
    a : (E,) float
        Contact radius, m (0 for near-contacts).
    params : dict
        Law, radius choice, chi, epsilon, fluid conductivity, conductivities used.
    """

    n: int
    i: np.ndarray
    j: np.ndarray
    H: np.ndarray
    branch: np.ndarray
    overlap: np.ndarray
    a: np.ndarray
    params: dict = field(default_factory=dict)

    @property
    def n_edges(self):
        return int(self.i.size)

    def laplacian(self):
        """Weighted graph Laplacian L = D - W as CSR (n x n)."""
        return laplacian(self.n, self.i, self.j, self.H)

    def subset(self, mask):
        """Edges selected by ``mask`` (nodes unchanged)."""
        return Network(self.n, self.i[mask], self.j[mask], self.H[mask], self.branch[mask],
                       self.overlap[mask], self.a[mask], dict(self.params))


def laplacian(n, i, j, w):
    """Graph Laplacian of an undirected weighted edge list (CSR)."""
    deg = np.bincount(i, weights=w, minlength=n) + np.bincount(j, weights=w, minlength=n)
    rows = np.concatenate([i, j, np.arange(n)])
    cols = np.concatenate([j, i, np.arange(n)])
    vals = np.concatenate([-w, -w, deg])
    return sp.csr_matrix((vals, (rows, cols)), shape=(n, n))


def material_conductivities(packing, prop="conductivity", overrides=None):
    """Per-material conductivity array, with ``overrides`` {name: k} applied."""
    k = packing.material_property(prop)
    names = packing.material_names
    for name, v in (overrides or {}).items():
        if name not in names:
            raise ConfigError(f"no material named {name!r}; the packing has {names}",
                              field="conductivity", value=name)
        v = float(v)
        if not (np.isfinite(v) and v >= 0):
            raise ConfigError("conductivity must be finite and >= 0",
                              field=f"conductivity.{name}", value=v)
        k[names.index(name)] = v
    bad = ~(np.isfinite(k) & (k >= 0))
    if bad.any():
        raise ConfigError(f"material has no usable {prop}", field=f"materials.{names[int(np.argmax(bad))]}",
                          value=float(k[bad][0]))
    return k


def listed_contacts(packing, i, j, branch, overlap):
    """The pairs of a geometric search with the packing's contact list as its contacts.

    For a packing whose contacts an engine reported beside centres written with few
    digits (its reader recorded ``contact_geometry_slack``; docs/packing-format.md,
    "Contacts from a LIGGGHTS contacts dump"), the geometry's overlaps are as rounded
    as the centres: the contacts are the listed pairs with the engine's overlaps and
    branch vectors, and a pair the geometry overlaps but the engine does not list
    touches at most (overlap 0, a near contact of gap 0 for yun-evans) (docs/network.md,
    "Edges").

    Parameters
    ----------
    packing : Packing
    i, j, branch, overlap : arrays
        Pairs found from the geometry (:func:`pyetc.neighbors.find_pairs`), i < j.

    Returns
    -------
    i, j, branch, overlap
        The geometric pairs the list does not hold, then the listed contacts (i < j).
    """
    c = packing.contacts
    n = np.int64(packing.n_particles)
    ci, cj = np.minimum(c.i, c.j), np.maximum(c.i, c.j)
    listed = np.isin(i.astype(np.int64) * n + j, ci.astype(np.int64) * n + cj)
    rest = ~listed
    cb = np.where((c.i < c.j)[:, None], c.branch, -c.branch)
    return (np.concatenate([i[rest], ci]), np.concatenate([j[rest], cj]),
            np.concatenate([branch[rest], cb]),
            np.concatenate([np.minimum(overlap[rest], 0.0), c.overlap]))


def _engine_area(packing, i, j):
    """Engine-reported contact area for pairs (i, j), NaN where the engine gave none."""
    c = packing.contacts
    n = packing.n_particles
    out = np.full(i.size, np.nan)
    if not len(c):
        return out
    ci, cj = np.minimum(c.i, c.j), np.maximum(c.i, c.j)
    key_c = ci * n + cj
    key = i * n + j
    order = np.argsort(key_c)
    pos = np.searchsorted(key_c[order], key)
    pos = np.clip(pos, 0, key_c.size - 1)
    hit = key_c[order][pos] == key
    out[hit] = c.area[order][pos[hit]]
    return out


def edge_conductances(law, a, ri, rj, ki, kj, gap, *, chi, kf):
    """Conductance H of each edge by the named law (docs/network.md, N1-N9).

    Parameters
    ----------
    law : {'bob', 'yun-evans', 'liggghts', 'electrical'}
    a : ndarray
        Contact radius of each edge, m (0 for a near contact).
    ri, rj, ki, kj : ndarray
        Radii (m) and conductivities of its two particles.
    gap : ndarray
        Surface gap, m (negative: overlap); yun-evans only.
    chi, kf : ndarray, float
        Yun-Evans' chi of each edge and the fluid conductivity; unused by the others.
    """
    if law == "bob":
        return laws.bob(a, ki, kj)
    if law == "liggghts":
        return laws.liggghts(a, ki, kj)
    if law == "electrical":
        return laws.electrical(a, ki, kj)
    return laws.yun_evans(ri, rj, ki, kj, a, gap, chi=chi, kf=kf)


def build_network(packing, law="yun-evans", *, radius=None, epsilon=laws.LEE_EPSILON,
                  chi=None, fluid_conductivity=None, conductivity=None,
                  insulator_ratio=1e-9):
    """Build the conductance network of ``packing`` with a named law.

    Parameters
    ----------
    packing : Packing
    law : {'bob', 'yun-evans', 'liggghts', 'electrical'}
    radius : {'hertz', 'lens', 'engine'}, optional
        Contact radius choice; the law's default when None.
    epsilon : float
        Effective-zone cutoff of near-contacts, as a fraction of R_ij (yun-evans).
    chi : dict, optional
        chi overrides by material pair (``{"glass-rubber": 0.5}``, ``{"*": 0.8}``).
    fluid_conductivity : float, optional
        Interstitial fluid conductivity k_f, W/(m K); 0 for vacuum.  Only yun-evans
        has a fluid path: its default is air (:data:`pyetc.laws.AIR_CONDUCTIVITY`),
        and the other laws refuse k_f > 0 (and ``chi``) rather than ignore them.
    conductivity : dict, optional
        Per-material conductivity overrides {name: k}; k = 0 makes a material adiabatic.
    insulator_ratio : float
        ``electrical`` only: materials below this fraction of the best conductor the
        packing holds are insulators and carry nothing.

    Returns
    -------
    Network
    """
    info = laws.law_info(law)
    radius = radius or info.default_radius
    requested = radius
    if radius not in laws.RADIUS_CHOICES:
        raise ConfigError(f"unknown contact radius; choose one of {list(laws.RADIUS_CHOICES)}",
                          field="radius", value=radius)
    laws.check_epsilon(epsilon)
    fluid_conductivity = laws.fluid_conductivity_of(law, fluid_conductivity)
    if law != "yun-evans" and chi:
        # a setting the law has no term for would be recorded and silently unused
        raise ConfigError(f"law {law!r} has no chi (only yun-evans has one)",
                          field="chi", value=sorted(chi)[0])
    kmat = material_conductivities(packing, info.property, conductivity)
    if law == "electrical":
        # the threshold follows the best conductor the packing holds: a listed but
        # unused one made insulators of every material present
        present = np.bincount(packing.material, minlength=kmat.size) > 0
        kmax = kmat[present].max() if present.any() else 0.0
        kmat = np.where(kmat >= insulator_ratio * kmax, kmat, 0.0)
    rel_gap = epsilon if info.near_contacts else 0.0
    try:
        i, j, branch, overlap = find_pairs(packing.positions, packing.radii, packing.box_lo,
                                           packing.box_hi, packing.periodic, rel_gap=rel_gap)
    except PackingError as exc:
        if rel_gap == 0:
            raise
        # the cell holds its contacts, only not this cutoff: the option is at fault
        # (it was an "inconsistent packing", exit 3); checking the cell at no gap needs
        # no second search
        check_periodic_cell(packing.radii, packing.box_hi - packing.box_lo, packing.periodic)
        raise ConfigError(f"the periodic cell is too small for the effective zone of this "
                          f"epsilon ({exc}); lower it", field="epsilon", value=epsilon) from None
    # an overlap within round-off of zero is touching, not a contact, as in the packing's
    # own contact list (pyetc.neighbors.round_off_overlap)
    touching = overlap <= round_off_overlap(packing.positions, packing.radii, i, j)
    overlap = np.where(touching, np.minimum(overlap, 0.0), overlap)
    listed = bool(packing.attrs.get("contact_geometry_slack")) and len(packing.contacts) > 0
    if listed:
        i, j, branch, overlap = listed_contacts(packing, i, j, branch, overlap)
    ri, rj = packing.radii[i], packing.radii[j]
    mi, mj = packing.material[i], packing.material[j]
    ki, kj = kmat[mi], kmat[mj]
    d = np.linalg.norm(branch, axis=1)
    if listed:
        # the engine's centre distance, not that of the rounded centres
        d = np.where(overlap > 0, ri + rj - overlap, d)
    if law == "liggghts" and radius == "hertz":
        # eq. N5 is defined on the lens radius, as LIGGGHTS computes it; record and
        # store the radius the conductances were built from, not the one asked for
        radius = "lens"
    if radius == "hertz":
        a = laws.hertz_radius(ri, rj, overlap)
    elif radius == "lens":
        a = np.where(overlap > 0, laws.lens_radius(ri, rj, d), 0.0)
    else:
        area = _engine_area(packing, i, j)
        missing = (overlap > 0) & ~np.isfinite(area)
        if missing.any():
            raise ConfigError("the packing has no engine contact area for "
                              f"{int(missing.sum())} contacts; use --radius hertz or lens",
                              field="radius", value="engine")
        a = np.where(overlap > 0, laws.engine_radius(np.nan_to_num(area)), 0.0)
    chim = laws.chi_matrix(packing.materials, chi)
    try:
        # a conductivity near the float limit (1e308) overflowed the law's terms (yun-evans'
        # k_h/k_f): an edge was dropped or clipped, and k_eff came out 0 or wrong with a
        # RuntimeWarning at most
        with np.errstate(over="raise"):
            H = edge_conductances(law, a, ri, rj, ki, kj, -overlap, chi=chim[mi, mj],
                                  kf=fluid_conductivity)
        if not np.all(np.isfinite(H)):
            raise FloatingPointError("non-finite conductance")
    except FloatingPointError:
        m = int(np.argmax(kmat))
        raise ConfigError(f"the {law} conductances overflow double precision with these "
                          "conductivities", field=f"conductivity.{packing.material_names[m]}",
                          value=float(kmat[m])) from None
    keep = H > 0
    note = ""
    if law == "yun-evans" and fluid_conductivity > 0:
        # its core is Batchelor & O'Brien's asymptote for alpha = k_h/k_f >> 1
        present = np.unique(packing.material)
        low = [packing.material_names[m] for m in present
               if 0 < kmat[m] < YUN_EVANS_MIN_ALPHA * fluid_conductivity]
        if low:
            note = (f"{', '.join(low)}: conductivity below {YUN_EVANS_MIN_ALPHA:g} x the fluid's "
                    f"{fluid_conductivity:g} W/(m K); the yun-evans law assumes particles much "
                    f"better than the fluid and is not reliable there (docs/network.md)")
    params = {
        "law": law,
        "radius": radius,
        "radius_requested": requested,
        "epsilon": float(epsilon) if info.near_contacts else 0.0,
        "fluid_conductivity": float(fluid_conductivity) if law == "yun-evans" else 0.0,
        "chi": {f"{a_}-{b_}": float(chim[x, y]) for x, a_ in enumerate(packing.material_names)
                for y, b_ in enumerate(packing.material_names) if x <= y} if law == "yun-evans" else {},
        "conductivity": {n: float(v) for n, v in zip(packing.material_names, kmat)},
        "conducting_property": info.property,
        "units": info.unit,
        "n_pairs_found": int(i.size),
        "n_contacts": int(np.sum(overlap > 0)),
        # a law without near contacts has none, even where round-off made a touching
        # pair look like an overlap to the search
        "n_near_contacts": int(np.sum(overlap <= 0)) if info.near_contacts else 0,
        "n_zero_edges": int(np.sum(~keep)),
        "note": note,
    }
    return Network(packing.n_particles, i[keep], j[keep], H[keep], branch[keep], overlap[keep],
                   a[keep], params)
