"""Measure the effective conductivity of a network (docs/network.md, eqs. M0-M4).

Two boundary kinds:

``walls``
    fixed temperatures on the particles whose centre lies within one own radius
    of the bottom and top boundary along a chosen axis (Lee et al. 2015); k_eff by
    boundary flux (eq. M1) and by the harmonic mean over cross-sectional planes
    (eq. M2), whose per-plane values are the conductivity profile;
``periodic``
    an imposed mean gradient on a periodic cell, T_i = -g . x_i + t_i with
    periodic t (eq. M3), giving the full 3x3 tensor (eq. M4).

Before solving only what carries heat is kept: the components touching both
boundary sets (walls) or wrapping around the cell (periodic).  Rattlers and
floating clusters are dropped and counted; no spanning cluster gives
k_eff = 0 with a note, never NaN or an exception.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import breadth_first_order, connected_components

from .errors import ConfigError, PackingError, SolverError
from .neighbors import spatial_order
from .solvers import Balance, solve

AXES = {"x": 0, "y": 1, "z": 2}
#: Number of cross-sectional planes (Lee et al. 2015).
N_PLANES = 50


@dataclass
class EtcResult:
    """Result of one network solve (all SI)."""

    boundary: str
    axis: str
    k_eff: float
    k_planes: float = float("nan")
    n_planes: int = 0
    tensor: np.ndarray = None
    temperatures: np.ndarray = None
    plane_positions: np.ndarray = None
    plane_conductivity: np.ndarray = None
    q_in: float = 0.0
    q_out: float = 0.0
    flux_balance: float = 0.0
    residual: float = 0.0
    solver: str = ""
    iterations: int = 0
    n_nodes: int = 0
    n_edges: int = 0
    n_spanning: int = 0
    n_rattlers: int = 0
    n_floating: int = 0
    n_components_dropped: int = 0
    length: float = float("nan")
    area: float = float("nan")
    #: walls: the temperatures the two boundary sets were held at (degC or K, as given)
    t_hot: float = float("nan")
    t_cold: float = float("nan")
    #: walls: the boundary band, in own radii (:func:`boundary_sets`); NaN for periodic
    band: float = float("nan")
    note: str = ""
    times: dict = field(default_factory=dict)

    def add_note(self, text):
        """Append ``text`` to the note ("; " between notes); nothing for an empty text."""
        if text:
            self.note = f"{self.note}; {text}" if self.note else text

    def summary(self):
        """Scalars of the result (JSON-friendly)."""
        out = {k: v for k, v in self.__dict__.items()
               if k not in ("temperatures", "plane_positions", "plane_conductivity", "tensor")}
        out["tensor"] = None if self.tensor is None else np.asarray(self.tensor).tolist()
        return out


def reduced_system(n, i, j, H, free, fixed_values):
    """Dirichlet-reduced Laplacian and right-hand side, assembled from the edge list.

    Parameters
    ----------
    n : int
        Number of nodes.
    i, j, H : edge arrays
    free : (n,) bool
        Unknown nodes.
    fixed_values : (n,) or (n, k) array
        Values of the fixed nodes (ignored at free nodes).

    Returns
    -------
    A : CSR (nf, nf), b : (nf,) or (nf, k), index : (n,) int
        ``index[node]`` is the row of a free node, -1 otherwise.
    """
    index = np.full(n, -1, np.int64)
    nf = int(free.sum())
    index[free] = np.arange(nf)
    fi, fj = free[i], free[j]
    deg = np.bincount(i, weights=H, minlength=n) + np.bincount(j, weights=H, minlength=n)
    both = fi & fj
    ri, rj, w = index[i[both]], index[j[both]], H[both]
    rows = np.concatenate([ri, rj, np.arange(nf)])
    cols = np.concatenate([rj, ri, np.arange(nf)])
    vals = np.concatenate([-w, -w, deg[free]])
    A = sp.csr_matrix((vals, (rows, cols)), shape=(nf, nf))
    fv = np.asarray(fixed_values, float)
    cols2 = fv.reshape(n, -1)
    b = np.zeros((nf, cols2.shape[1]))
    a_side = fi & ~fj  # free i, fixed j
    b_side = fj & ~fi
    ia, jb = index[i[a_side]], index[j[b_side]]
    for c in range(cols2.shape[1]):
        b[:, c] = (np.bincount(ia, weights=H[a_side] * cols2[j[a_side], c], minlength=nf)
                   + np.bincount(jb, weights=H[b_side] * cols2[i[b_side], c], minlength=nf))
    return A, b.reshape((nf,) + fv.shape[1:]), index


def fixed_conductance(n, i, j, H, free):
    """Each free node's conductance to the fixed nodes, summed over those edges alone.

    These are the exact row sums of the reduced matrix of :func:`reduced_system`, whose
    diagonal holds a weak link next to strong ones only to round-off of the strong
    (``leak`` of :func:`pyetc.solvers.solve`).

    Returns
    -------
    (nf,) array, in the order of the free nodes
    """
    index = np.full(n, -1, np.int64)
    nf = int(free.sum())
    index[free] = np.arange(nf)
    a_side = free[i] & ~free[j]
    b_side = free[j] & ~free[i]
    return (np.bincount(index[i[a_side]], weights=H[a_side], minlength=nf)
            + np.bincount(index[j[b_side]], weights=H[b_side], minlength=nf))


def _nothing_conducts(res, temps, note):
    """The result of a network with no conducting path: k_eff = 0 with a note, never NaN."""
    res.note = note
    res.k_eff = 0.0
    if res.boundary == "walls":
        # planes are measured between walls only; a periodic k_planes stays NaN (null)
        res.k_planes = 0.0
    res.temperatures = temps
    return res


def _band_distance(z, bottom, top):
    """Distance between the mean centre positions of the top and bottom particle sets."""
    if not (top.any() and bottom.any()):
        return float("nan")
    return float(z[top].mean() - z[bottom].mean())


def _components(n, i, j):
    adj = sp.coo_matrix((np.ones(i.size), (i, j)), shape=(n, n)).tocsr()
    return connected_components(adj, directed=False)


def _counts(n, i, j, keep_node):
    deg = np.bincount(i, minlength=n) + np.bincount(j, minlength=n)
    rattlers = int(np.sum(deg == 0))
    floating = int(np.sum(~keep_node & (deg > 0)))
    return rattlers, floating


#: Default boundary band of the walls, in own radii (docs/network.md, M0): the
#: particles a boundary plane cuts or touches.  A band of 2 (surface within one radius
#: of the plane) held spheres deep inside a bed of large ones and read R_D 4 mixtures
#: 35-64 % above their periodic conductivity, one-size beds 5 %.
BAND = 1.0


def boundary_sets(positions, radii, lo, hi, ax, band=BAND):
    """Bottom and top boundary particles along axis ``ax`` (eq. M0).

    A particle belongs to a boundary set when its centre lies within ``band``
    own radii of the boundary plane: for the default band of 1, the particles
    that the plane cuts or touches.
    """
    z = positions[:, ax]
    # a relative slack of 1e-9 keeps particles that touch the boundary exactly
    tol = band * radii * (1 + 1e-9)
    bottom = (z - lo[ax]) <= tol
    top = (hi[ax] - z) <= tol
    return bottom, top


def solve_walls(packing, net, *, axis="z", t_hot=5.0, t_cold=1.0, band=BAND,
                n_planes=N_PLANES, method="auto", rtol=1e-10, ktol=None):
    """Fixed-temperature walls along ``axis``: k_eff by flux and by planes.

    Parameters
    ----------
    packing : Packing
    net : Network
    axis : {'x', 'y', 'z'}
    t_hot, t_cold : float
        Temperatures of the top (high coordinate) and bottom sets, degC or K.
    band : float
        Boundary band in particle radii (see :func:`boundary_sets`).
    n_planes : int
        Cross-sectional planes for the profile (Lee et al.: 50).
    method, rtol
        Passed to :func:`pyetc.solvers.solve`.
    ktol : float, optional
        Also stop an iterative solver when the inlet and outlet heat flows agree
        to ``ktol`` (relative) in two successive iterations; k_eff is then within
        a few ``ktol``, the temperatures and planes less accurate (docs/network.md,
        "Flux-balance stopping"; docs/benchmarks.md measures it).

    Returns
    -------
    EtcResult
    """
    if axis not in AXES:
        raise ConfigError("axis must be x, y or z", field="axis", value=axis)
    if not t_hot > t_cold:
        raise ConfigError("the hot temperature must exceed the cold one", field="t_hot", value=t_hot)
    # a NaN or negative band selected no boundary particle and read as "k_eff = 0"
    if not (np.isfinite(band) and band > 0):
        raise ConfigError("the boundary band must be a positive number of radii", field="band",
                          value=band)
    if not (isinstance(n_planes, (int, np.integer)) and n_planes >= 1):
        raise ConfigError("need at least one plane", field="n_planes", value=n_planes)
    t0 = time.perf_counter()
    ax = AXES[axis]
    n = packing.n_particles
    lo, hi = packing.box_lo, packing.box_hi
    L = hi - lo
    # the boundary bands and the wrap test below read coordinates (an engine may dump
    # unwrapped positions)
    x = packing.wrapped_positions()
    i, j, H, l = net.i, net.j, net.H, net.branch
    # an edge that wraps across the heat axis would short-circuit the walls
    wraps = np.abs((x[j, ax] - x[i, ax]) - l[:, ax]) > 0.5 * L[ax]
    i, j, H, l = i[~wraps], j[~wraps], H[~wraps], l[~wraps]
    bottom, top = boundary_sets(x, packing.radii, lo, hi, ax, band)
    if np.any(bottom & top):
        raise PackingError(f"the box is too thin along {axis}: a particle touches both boundaries")
    res = EtcResult(boundary="walls", axis=axis, k_eff=0.0, n_nodes=n, t_hot=float(t_hot),
                    t_cold=float(t_cold), band=float(band))
    area = float(np.prod(np.delete(L, ax)))
    res.area = area
    res.length = _band_distance(x[:, ax], bottom, top)
    ncomp, lab = _components(n, i, j)
    has_b = np.bincount(lab[bottom], minlength=ncomp) > 0
    has_t = np.bincount(lab[top], minlength=ncomp) > 0
    deg = np.bincount(i, minlength=n) + np.bincount(j, minlength=n)
    span_comp = has_b & has_t & (np.bincount(lab, weights=(deg > 0).astype(float), minlength=ncomp) > 0)
    keep = span_comp[lab] & (deg > 0)
    res.n_rattlers, res.n_floating = _counts(n, i, j, keep)
    res.n_components_dropped = int(np.sum(~span_comp & (np.bincount(lab, weights=(deg > 0).astype(float), minlength=ncomp) > 0)))
    res.n_spanning = int(keep.sum())
    temps = np.full(n, np.nan)
    res.times["prune"] = time.perf_counter() - t0
    if not (bottom.any() and top.any()):
        side = " and ".join(s for s, b in (("bottom", bottom), ("top", top)) if not b.any())
        why = ("a lattice layer on the periodic face? Its centres wrap to the bottom set: "
               "use a larger --band, or --boundary periodic" if packing.periodic[ax] else
               "a box larger than the bed?")
        return _nothing_conducts(res, temps, f"no particle's centre lies within {band:g} radii "
                                 f"of the {side} face of the box along {axis} ({why}); k_eff = 0")
    if not keep.any():
        return _nothing_conducts(res, temps, "no spanning cluster: no conducting path joins "
                                 "the two boundaries; k_eff = 0")
    # the distance between the isotherms: over the boundary particles held at T_hot and
    # T_cold, not over the rattlers and dropped clusters of the bands (docs/network.md M1)
    length = res.length = _band_distance(x[:, ax], keep & bottom, keep & top)
    ek = keep[i] & keep[j]
    i, j, H, l = i[ek], j[ek], H[ek], l[ek]
    res.n_edges = int(i.size)
    fixed = keep & (bottom | top)
    free = keep & ~fixed
    temps[keep & bottom] = t_cold
    temps[keep & top] = t_hot
    nf = int(free.sum())
    t1 = time.perf_counter()
    if nf:
        # number the unknowns along a space-filling curve for cache-friendly products
        order = spatial_order(x, 2 * float(np.mean(packing.radii)))
        rank = np.empty(n, np.int64)
        rank[order] = np.arange(n)
        # unknowns are temperatures above the cold wall, and an iterative solve starts at
        # zero, the whole bed at T_cold: the inlet and outlet heat flows cannot agree before
        # heat has crossed it (from the mean temperature, as with walls at +1 / -1, a
        # near-symmetric network balanced at iteration 2), and neither that test nor the
        # residual's (relative to the right-hand side, which an offset of 300 K on both
        # walls inflated 300 times) depends on where the temperature scale starts
        fixed_T = np.where(fixed, temps - t_cold, 0.0)
        A, rhs, index = reduced_system(n, rank[i], rank[j], H, free[order], fixed_T[order])
        monitor = None
        if ktol:
            monitor = _flux_monitor(n, rank[i], rank[j], H, free[order], top[order],
                                    bottom[order], t_hot - t_cold, 0.0, ktol)
        info = solve(A, rhs, method=method, rtol=rtol, monitor=monitor,
                     leak=fixed_conductance(n, rank[i], rank[j], H, free[order]))
        temps[order[free[order]]] = info.x + t_cold
        res.residual, res.solver, res.iterations = info.residual, info.method, info.iterations
        res.times["setup"] = info.setup_time
        res.times["solve"] = info.solve_time
    else:
        res.solver = "none (no free node)"
    res.times["assemble_solve"] = time.perf_counter() - t1
    q = H * (temps[i] - temps[j])  # heat from i to j
    # heat entering through the top set and leaving through the bottom set
    q_in = np.sum(q[top[i] & ~top[j]]) - np.sum(q[top[j] & ~top[i]])
    q_out = np.sum(q[~bottom[i] & bottom[j]]) - np.sum(q[bottom[i] & ~bottom[j]])
    res.q_in, res.q_out = float(q_in), float(q_out)
    # relative to the heat flows whatever their scale (a floor of 1e-300 read 5e-20 at
    # k ~ 1e-300 whatever the balance); 0 / 0, no heat either way, is a balance of 0
    larger = max(abs(q_in), abs(q_out))
    res.flux_balance = float(abs(q_in - q_out) / larger) if larger > 0 else 0.0
    dT = t_hot - t_cold
    Q = 0.5 * (q_in + q_out)
    res.k_eff = float(Q * length / (area * dT))
    res.temperatures = temps
    # cross-sectional planes (Lee et al.): flux through the plane over the local gradient
    # between the innermost held particles: a plane with held particles on its far side
    # misses the heat they take up from its near side (the planes between the centroid
    # planes did: Q_m/Q 0.42 at the first, k_planes 3 % low on a glass packing)
    zb, zt = x[keep & bottom, ax].max(), x[keep & top, ax].min()
    zs = zb + (np.arange(n_planes) + 0.5) / n_planes * (zt - zb)
    zi = x[i, ax]
    zj = zi + l[:, ax]
    lo_z, hi_z = np.minimum(zi, zj), np.maximum(zi, zj)
    # heat flowing downwards (towards the cold bottom) along each edge
    q_down = np.where(zj > zi, -q, q)
    # flux through plane z: edges with lo_z < z <= hi_z, from sorted cumulative sums
    # (sum over lo_z < z minus sum over hi_z < z), no pass over the edges per plane
    o_lo, o_hi = np.argsort(lo_z), np.argsort(hi_z)
    c_lo = np.concatenate([[0.0], np.cumsum(q_down[o_lo])])
    c_hi = np.concatenate([[0.0], np.cumsum(q_down[o_hi])])
    q_planes = (c_lo[np.searchsorted(lo_z[o_lo], zs, side="left")]
                - c_hi[np.searchsorted(hi_z[o_hi], zs, side="left")])
    prof = np.full(n_planes, np.nan)
    halfw = max(float(np.mean(2 * packing.radii[keep])), (zt - zb) / n_planes)
    # the gradient from the solved temperatures where a window holds enough of them:
    # held particles, all at one temperature, flatten the fit of a window reaching into
    # a boundary set; a bed two or three layers thick has too few, and there the fit
    # takes the held particles as well
    windows = []
    for mask in (free, keep):
        zk, tk = x[mask, ax], temps[mask]
        sort_k = np.argsort(zk)
        windows.append((zk[sort_k], tk[sort_k]))
    for m, zm in enumerate(zs):  # 50 planes: a loop over planes, not over edges
        for zk, tk in windows:
            a_, b_ = np.searchsorted(zk, [zm - halfw, zm + halfw])
            # a gradient needs centres spread along the axis: a window holding one layer
            # of a lattice has none (the fit is singular)
            if b_ - a_ >= 3 and zk[b_ - 1] - zk[a_] >= 0.5 * halfw:
                break
        else:
            continue
        slope = np.polyfit(zk[a_:b_], tk[a_:b_], 1)[0]
        if slope > 0:
            prof[m] = q_planes[m] / (area * slope)
    good = np.isfinite(prof) & (prof > 0)
    res.plane_positions = zs
    res.plane_conductivity = prof
    res.n_planes = int(good.sum())
    # no plane with enough particles to fit a gradient: unmeasured (NaN), not zero,
    # which would read as "no spanning cluster"
    res.k_planes = float(good.sum() / np.sum(1.0 / prof[good])) if good.any() else float("nan")
    res.times["total"] = time.perf_counter() - t0
    return res


def _flux_monitor(n, i, j, H, free, top, bottom, t_hot, t_cold, ktol):
    """Stopping test: heat entering at the top and leaving at the bottom agree to ``ktol``.

    Both heat flows are affine in the free temperatures, Q = c . x + q0, with c
    non-zero only next to the walls (:class:`pyetc.solvers.Balance`).
    """
    index = np.full(n, -1, np.int64)
    nf = int(free.sum())
    index[free] = np.arange(nf)
    c_top, c_bot = np.zeros(nf), np.zeros(nf)
    q_top = q_bot = 0.0
    for a, b in ((i, j), (j, i)):
        m = top[a] & free[b]
        c_top -= np.bincount(index[b[m]], weights=H[m], minlength=nf)
        q_top += t_hot * H[m].sum()
        m = bottom[a] & free[b]
        c_bot += np.bincount(index[b[m]], weights=H[m], minlength=nf)
        q_bot -= t_cold * H[m].sum()
    # heat through edges joining the two boundary sets directly is the same in both
    direct = (top[i] & bottom[j]) | (top[j] & bottom[i])
    q_direct = float(np.sum(H[direct])) * (t_hot - t_cold)
    C = sp.csr_matrix(np.vstack([c_top, c_bot])) if nf < 2000 else sp.vstack(
        [sp.csr_matrix(c_top), sp.csr_matrix(c_bot)]).tocsr()
    return Balance(C, np.array([q_top + q_direct, q_bot + q_direct]), ktol)


def unwrap_offsets(n, i, j, l, labels):
    """Positions of nodes relative to their component's root along a BFS tree.

    Pointer jumping over the tree's parent array: O(N log depth), vectorised.

    Returns
    -------
    u : (n, 3) array
        Unwrapped position of each node relative to its component root, m.
    """
    ncomp = labels.max() + 1 if labels.size else 0
    # a super-root joined to one representative per component gives one BFS for all
    rep = np.full(ncomp, -1)
    rep[labels[::-1]] = np.arange(n)[::-1]
    sr = n
    rows = np.concatenate([i, j, np.full(ncomp, sr), rep])
    cols = np.concatenate([j, i, rep, np.full(ncomp, sr)])
    g = sp.csr_matrix((np.ones(rows.size), (rows, cols)), shape=(n + 1, n + 1))
    _, pred = breadth_first_order(g, sr, directed=False, return_predecessors=True)
    pred = pred[:n]
    anc = np.where((pred < 0) | (pred == sr), np.arange(n), pred)
    # displacement from parent to node along the connecting edge
    key = np.minimum(i, j) * (n + 1) + np.maximum(i, j)
    order = np.argsort(key)
    skey = key[order]
    child = np.arange(n)
    has_parent = anc != child
    pk = np.minimum(anc, child) * (n + 1) + np.maximum(anc, child)
    pos = np.clip(np.searchsorted(skey, pk[has_parent]), 0, max(skey.size - 1, 0))
    e = order[pos]
    sign = np.where(i[e] == anc[has_parent], 1.0, -1.0)
    off = np.zeros((n, 3))
    off[has_parent] = sign[:, None] * l[e]
    while True:
        nxt = anc[anc]
        if np.array_equal(nxt, anc):
            break
        off = off + off[anc]
        anc = nxt
    return off


def wrapping_components(n, i, j, l, lengths):
    """Labels and per-component winding: which components wrap around the periodic cell.

    Returns
    -------
    ncomp : int
    lab : (n,) int array
        Component of each node.
    wraps : (ncomp,) bool array
        The component winds around the cell along some lattice vector.
    axes : (ncomp, 3) bool array
        The component winds along a lattice vector with a nonzero x, y, z part: along
        an axis no kept component winds in, a mean gradient drives no heat.
    """
    ncomp, lab = _components(n, i, j)
    u = unwrap_offsets(n, i, j, l, lab)
    w = u[i] + l - u[j]
    wound_axis = np.abs(w) > 0.25 * np.asarray(lengths)[None, :]
    axes = np.zeros((ncomp, 3), bool)
    for a in range(3):
        axes[:, a] = np.bincount(lab[i], weights=wound_axis[:, a].astype(float),
                                 minlength=ncomp) > 0
    return ncomp, lab, axes.any(axis=1), axes


def solve_periodic(packing, net, *, method="auto", rtol=1e-10):
    """Periodic cell with imposed mean gradients along x, y, z: the full k tensor (eqs. M3-M4)."""
    if not np.all(packing.periodic):
        raise ConfigError("periodic boundary needs a packing periodic along x, y and z; "
                          "use --boundary walls", field="boundary", value="periodic")
    t0 = time.perf_counter()
    n = packing.n_particles
    i, j, H, l = net.i, net.j, net.H, net.branch
    V = packing.volume
    res = EtcResult(boundary="periodic", axis="xyz", k_eff=0.0, n_nodes=n,
                    tensor=np.zeros((3, 3)))
    ncomp, lab, wraps, wound = wrapping_components(n, i, j, l, packing.box_lengths)
    deg = np.bincount(i, minlength=n) + np.bincount(j, minlength=n)
    keep = wraps[lab] & (deg > 0)
    res.n_rattlers, res.n_floating = _counts(n, i, j, keep)
    res.n_spanning = int(keep.sum())
    comp_nonempty = np.bincount(lab, weights=(deg > 0).astype(float), minlength=ncomp) > 0
    res.n_components_dropped = int(np.sum(comp_nonempty & ~wraps))
    res.times["prune"] = time.perf_counter() - t0
    temps = np.full((n, 3), np.nan)
    if not keep.any():
        return _nothing_conducts(res, temps, "no cluster wraps around the periodic cell; k_eff = 0")
    ek = keep[i] & keep[j]
    i, j, H, l = i[ek], j[ek], H[ek], l[ek]
    res.n_edges = int(i.size)
    # rhs for unit gradients g = e_x, e_y, e_z: b_i = -sum_j H_ij g.l_ij
    B = np.zeros((n, 3))
    for a in range(3):
        B[:, a] = (np.bincount(j, weights=H * l[:, a], minlength=n)
                   - np.bincount(i, weights=H * l[:, a], minlength=n))
    # one pinned node per kept component removes the constant null space
    kept_comps = np.unique(lab[keep])
    first = np.full(lab.max() + 1, -1)
    kidx = np.flatnonzero(keep)
    first[lab[kidx[::-1]]] = kidx[::-1]
    pinned = np.zeros(n, bool)
    pinned[first[kept_comps]] = True
    free = keep & ~pinned
    t1 = time.perf_counter()
    order = spatial_order(np.mod(packing.positions - packing.box_lo, packing.box_lengths),
                          2 * float(np.mean(packing.radii)))
    rank = np.empty(n, np.int64)
    rank[order] = np.arange(n)
    A, _, index = reduced_system(n, rank[i], rank[j], H, free[order], np.zeros(n))
    info = solve(A, B[order][free[order]], method=method, rtol=rtol,
                 leak=fixed_conductance(n, rank[i], rank[j], H, free[order]))
    t = np.zeros((n, 3))
    t[order[free[order]]] = info.x
    res.residual, res.solver, res.iterations = info.residual, info.method, info.iterations
    res.times["setup"], res.times["solve"] = info.setup_time, info.solve_time
    res.times["assemble_solve"] = time.perf_counter() - t1
    K = np.zeros((3, 3))
    for b in range(3):
        q = H * (l[:, b] - (t[j, b] - t[i, b]))  # Q_c from i to j for g = e_b, |g| = 1 K/m
        K[:, b] = (q[:, None] * l).sum(axis=0) / V
    # exactly 0 along an axis no kept cluster winds in (the solve leaves round-off there,
    # which can be negative)
    along = wound[np.unique(lab[keep])].any(axis=0)
    K[~along, :] = 0.0
    K[:, ~along] = 0.0
    if not along.all():
        res.note = (f"the conducting clusters wrap around the cell along "
                    f"{', '.join('xyz'[a] for a in np.flatnonzero(along))} only: k = 0 along "
                    f"{', '.join('xyz'[a] for a in np.flatnonzero(~along))}")
    res.tensor = K
    res.k_eff = float(np.trace(K) / 3.0)
    res.temperatures = np.where(keep[:, None], t - packing.positions * 1.0, np.nan)
    # the heat balance of every node: net inflow must vanish (a free check of the solve),
    # for each gradient along which a cluster winds (the z column alone passed bad x and
    # y solves, and refused a cell that conducts along x and y only, whose z column is
    # round-off)
    balances = []
    for b in np.flatnonzero(along):
        q = H * (l[:, b] - (t[j, b] - t[i, b]))
        inflow = np.bincount(j, weights=q, minlength=n) - np.bincount(i, weights=q, minlength=n)
        balances.append(float(np.sum(np.abs(inflow[free])) / (np.sum(np.abs(q)) + 1e-300)))
    res.flux_balance = max(balances)
    res.q_in = res.q_out = float(K[2, 2] * V / packing.box_lengths[2])
    res.length, res.area = float(packing.box_lengths[2]), float(np.prod(packing.box_lengths[:2]))
    res.times["total"] = time.perf_counter() - t0
    return res


#: Largest heat imbalance of a solution :func:`measure` accepts: walls, |q_in - q_out|
#: over the larger; periodic, the free nodes' net inflow over the total edge heat
#: (docs/network.md, "Solvers").  A small residual does not bound it: at conductivity
#: contrasts of 1e10 and more, conductor clusters joined only through weak links make
#: the scaled system nearly singular, and iterative solvers stop far from the solution.
FLUX_BALANCE_LIMIT = 1e-2


def _solve(packing, net, boundary, axis, method, rtol, ktol, kw):
    if boundary == "walls":
        res = solve_walls(packing, net, axis=axis, method=method, rtol=rtol, ktol=ktol, **kw)
    elif boundary == "periodic":
        # the flux-balance monitor needs walls; periodic solves stop on the residual
        res = solve_periodic(packing, net, method=method, rtol=rtol)
    else:
        raise ConfigError("boundary must be 'walls' or 'periodic'", field="boundary",
                          value=boundary)
    # what the network itself has to say (yun-evans outside its range)
    res.add_note(net.params.get("note", ""))
    return res


def measure(packing, net, *, boundary="walls", axis="z", method="auto", rtol=1e-10, ktol=None,
            check_balance=True, **kw):
    """Dispatch to :func:`solve_walls` or :func:`solve_periodic`, and check the heat balance.

    With ``check_balance`` a solution whose heat balance misses
    :data:`FLUX_BALANCE_LIMIT` (or ten times ``ktol`` when the flux monitor is on) is
    solved again directly under ``method="auto"``, and raises :class:`SolverError`
    otherwise, rather than returning a wrong k_eff.
    """
    if ktol is not None and not (np.isfinite(ktol) and 0 <= ktol < 1):
        raise ConfigError("the flux-balance tolerance must be a number in [0, 1) (0: off)",
                          field="ktol", value=ktol)
    res = _solve(packing, net, boundary, axis, method, rtol, ktol, kw)
    if not check_balance or res.k_eff == 0.0:
        return res

    def limit(r):
        # the flux monitor promised ktol; a direct solve or a residual stop did not
        monitored = ktol and boundary == "walls" and r.solver in ("jacobi", "amg", "amg-sa")
        return min(FLUX_BALANCE_LIMIT, 10.0 * ktol) if monitored else FLUX_BALANCE_LIMIT

    if res.flux_balance <= limit(res):
        return res
    first = res.solver
    if method == "auto" and first != "direct":
        res = _solve(packing, net, boundary, axis, "direct", rtol, None, kw)
        if res.flux_balance <= limit(res):
            res.add_note(f"{first} missed the heat balance; solved directly "
                         f"(balance {res.flux_balance:.2g})")
            return res
    raise SolverError(f"{res.solver}: heat in and out differ by {res.flux_balance:.2g} of the "
                      f"flux (limit {limit(res):g}); the solution is not converged: the "
                      f"conductivity contrast is too high for this solver"
                      + ("" if res.solver == "direct" else " (try --solver direct)"))
