"""Sparse solvers for symmetric positive definite network systems (docs/network.md, "Solvers").

``solve(A, b, method=...)`` solves A x = b for one or several right-hand sides
with a named, swappable method:

``direct``
    sparse LU (SuperLU, minimum-degree ordering on A + A^T); exact, for small systems;
``amg``
    conjugate gradients preconditioned by classical (Ruge-Stueben) algebraic
    multigrid from pyamg; robust to conductivity contrasts of 1e6 and more while
    the good conductor percolates (:func:`pyetc.etc.measure` checks the heat
    balance of every solution);
``amg-sa``
    conjugate gradients preconditioned by smoothed-aggregation AMG (pyamg) with one
    forward and one backward Gauss-Seidel sweep: lower operator complexity than
    ``amg``, fewer iterations on these networks (docs/benchmarks.md);
``jacobi``
    conjugate gradients with a diagonal preconditioner: the cheapest iteration,
    and with a flux-balance monitor (``monitor``) the fastest route to k_eff;
``gauss-seidel``
    the classic network-model relaxation: sweeps until the largest temperature
    change falls below ``rtol`` times the temperature range (kept for comparison);
``auto``
    ``direct`` up to :data:`DIRECT_LIMIT` unknowns; above, ``jacobi`` when a
    monitor is given (falling back to ``amg`` if it fails to converge), else ``amg``.

Every method returns the relative residual ||b - A x|| / ||b||; an iterative
method that misses its tolerance raises :class:`~pyetc.errors.SolverError`.
The system is symmetrically scaled by its diagonal first (D^-1/2 A D^-1/2),
which makes the conditioning independent of the overall conductivity scale.

Given ``leak`` (each unknown's conductance to the fixed nodes, summed from the
edges), residuals are computed edge by edge, r_i = b_i - leak_i x_i -
sum_j H_ij (x_i - x_j), instead of as b - A x: the diagonal of A, the sum of
a node's conductances, cannot hold a weak link next to strong ones (1 + 1e-12 is
1 to 1e-4 of the 1e-12), so b - A x has a floor of about eps / contrast relative
to b, and neither refinement nor CG gets below it.  With the edge form a direct
solve is refined until its correction stops shrinking and reaches the exact
solution's digits at contrasts of 1e14 (docs/network.md, "Solvers").
"""

from __future__ import annotations

import contextlib
import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .errors import ConfigError, SolverError

METHODS = ("auto", "direct", "amg", "amg-sa", "jacobi", "gauss-seidel")
#: ``auto`` uses the direct solver up to this many unknowns.
DIRECT_LIMIT = 3000
#: Forward-error estimate (the last refinement correction relative to the solution's
#: largest value) above which a direct solve is reported as failed.
DIRECT_RESIDUAL_LIMIT = 1e-8
#: Most iterative-refinement steps of a direct solve (each one triangular solve).
MAX_REFINEMENT = 30


@dataclass
class Balance:
    """Two affine functionals of the solution, Q = C x + q0, equal at the exact solution.

    For a network between two walls they are the heat entering at one wall and
    leaving at the other; their relative mismatch bounds the error of k_eff
    (docs/network.md, "Solvers").  ``C`` is a sparse (2, n) matrix whose rows are
    non-zero only next to the boundaries, so a test costs almost nothing.
    """

    C: object
    q0: np.ndarray
    tol: float

    def scaled(self, s):
        """The same test on the diagonally scaled unknowns y = x / s."""
        return Balance(sp.csr_matrix(self.C @ sp.diags(s)), self.q0, self.tol)

    def __call__(self, x):
        q = self.C @ x + self.q0
        return abs(q[0] - q[1]) <= self.tol * max(abs(q[0]), abs(q[1]), 1e-300)


@dataclass
class SolveInfo:
    """Solution and diagnostics of one solve."""

    x: np.ndarray
    method: str
    residual: float
    iterations: int
    setup_time: float
    solve_time: float


def _threadlimit():
    try:
        from threadpoolctl import threadpool_limits

        # BLAS threads fight over 2 cores inside iterative solvers (docs/network.md, "Solvers")
        return threadpool_limits(limits=1, user_api="blas")
    except Exception:  # pragma: no cover - threadpoolctl missing
        return contextlib.nullcontext()


@contextlib.contextmanager
def _seeded_global_rng():
    """numpy's global generator seeded for a block, and restored after it.

    pyamg's smoothed aggregation estimates spectral radii from random vectors of the
    global generator, so without a seed its preconditioner, and k_eff in the 11th
    digit, changed from run to run; seeded, ``amg-sa`` repeats bit for bit.
    """
    state = np.random.get_state()
    np.random.seed(0)
    try:
        yield
    finally:
        np.random.set_state(state)


def _relres(A, x, b, residual=None):
    r = b - A @ x if residual is None else residual(x)
    nb = np.linalg.norm(b, axis=0)
    nb = np.where(nb > 0, nb, 1.0)
    return float(np.max(np.linalg.norm(r, axis=0) / nb))


def _edge_residual(A, leak, s, B):
    """The scaled residual y -> S (B - A S y), with A applied edge by edge (module docstring).

    Parameters
    ----------
    A : CSR (n, n)
        The unscaled symmetric system; only its strict upper triangle (-H per edge) is read.
    leak : (n,) array
        Conductance from each unknown to the fixed nodes (A's exact row sums).
    s : (n,) array
        The diagonal scaling, x = s y.
    B : (n, k) array
        The unscaled right-hand sides.

    Returns
    -------
    callable
    """
    C = sp.triu(A, 1).tocoo()
    m = C.data.size
    # incidence matrix: (D x)_e = x_i - x_j with one rounding, so a strong edge between
    # nearly equal temperatures contributes its true small flux
    D = sp.csr_matrix((np.concatenate([np.ones(m), -np.ones(m)]),
                       (np.concatenate([np.arange(m)] * 2), np.concatenate([C.row, C.col]))),
                      shape=(m, A.shape[0]))
    w = -C.data[:, None]
    DT = D.T.tocsr()
    leak = np.asarray(leak, float)[:, None]

    def residual(Y):
        X = Y.reshape(B.shape) * s[:, None]
        AX = leak * X + DT @ (w * (D @ X))
        return ((B - AX) * s[:, None]).reshape(Y.shape)

    return residual


#: Smallest relative residual tolerance: a few units of round-off of double precision.
RTOL_MIN = 1e-15


def check_rtol(rtol, field="rtol"):
    """Refuse a relative residual tolerance outside [:data:`RTOL_MIN`, 1) (ConfigError)."""
    if not (np.isfinite(rtol) and 0 < rtol < 1):
        # a NaN tolerance would make every convergence test pass
        raise ConfigError("the residual tolerance must be a number in (0, 1)", field=field,
                          value=rtol)
    if rtol < RTOL_MIN:
        # double precision cannot resolve it: whether CG then "converged" on its updated
        # residual or broke down at round-off was down to chance
        raise ConfigError(f"the residual tolerance is below what double precision resolves "
                          f"(at least {RTOL_MIN:g})", field=field, value=rtol)


def pcg(A, b, *, M=None, rtol=1e-10, maxiter=2000, x0=None, monitor=None):
    """Preconditioned conjugate gradients with an optional convergence monitor.

    Stops when ||b - A x|| <= rtol ||b||, or when ``monitor(x)`` returns True
    for two iterations in a row (a problem-specific accuracy test, such as the
    inlet/outlet flux balance of a network, which bounds the error of k_eff
    long before the residual of every temperature is small).

    Returns
    -------
    x : array, iterations : int, converged : bool
    """
    x = np.zeros_like(b) if x0 is None else np.array(x0, float)
    r = b - A @ x
    nb = np.linalg.norm(b)
    if nb == 0:
        return np.zeros_like(b), 0, True
    target = rtol * nb
    z = r if M is None else M @ r
    p = z.copy()
    rz = float(r @ z)
    hits = 0
    for it in range(1, maxiter + 1):
        Ap = A @ p
        pAp = float(p @ Ap)
        if not pAp > 0 or rz == 0:
            # breakdown: the search direction is at round-off (p.Ap = 0 was a
            # ZeroDivisionError); x is as good as it gets, and converged only if it meets
            # the target
            return x, it, bool(np.linalg.norm(b - A @ x) <= target)
        alpha = rz / pAp
        x += alpha * p
        r -= alpha * Ap
        if np.linalg.norm(r) <= target:
            return x, it, True
        if monitor is not None:
            hits = hits + 1 if monitor(x) else 0
            if hits >= 2:
                return x, it, True
        z = r if M is None else M @ r
        rz_new = float(r @ z)
        p *= rz_new / rz
        p += z
        rz = rz_new
    return x, maxiter, False


def solve(A, b, *, method="auto", rtol=1e-10, maxiter=None, x0=None, monitor=None, leak=None):
    """Solve the SPD system A x = b.

    Parameters
    ----------
    A : sparse matrix (n, n)
        Symmetric positive definite (a Dirichlet-reduced Laplacian).
    b : array (n,) or (n, k)
    method : str
        One of :data:`METHODS`.
    rtol : float
        Relative residual target of iterative methods.
    maxiter : int, optional
        Iteration limit (default: 2000 for CG methods, 200000 sweeps for Gauss-Seidel).
    monitor : Balance, optional
        For the CG methods (single right-hand side): an extra stopping test on the
        iterate (see :func:`pcg` and :class:`Balance`).
    leak : array (n,), optional
        The conductance from each unknown to the fixed nodes, summed from the edges
        (A's row sums, which A's own diagonal holds only to round-off of the largest
        conductance).  Given, residuals are computed edge by edge (module docstring):
        the direct solve is then accurate, and accepted, at contrasts of 1e14.

    Returns
    -------
    SolveInfo
    """
    if method not in METHODS:
        raise ConfigError(f"unknown solver; choose one of {list(METHODS)}", field="solver", value=method)
    check_rtol(rtol)
    A = sp.csr_matrix(A)
    b = np.asarray(b, float)
    single = b.ndim == 1
    B = b.reshape(A.shape[0], -1)
    n = A.shape[0]
    if n == 0:
        return SolveInfo(np.zeros_like(b), method, 0.0, 0, 0.0, 0.0)
    if method == "auto":
        if n <= DIRECT_LIMIT:
            method = "direct"
        elif monitor is not None:
            try:
                return solve(A, b, method="jacobi", rtol=rtol, maxiter=maxiter or 5000, x0=x0,
                             monitor=monitor, leak=leak)
            except SolverError:
                method = "amg"
        else:
            method = "amg"
    d = A.diagonal()
    if np.any(~(d > 0)) or not np.all(np.isfinite(d)):
        raise SolverError("system has a zero or non-finite diagonal entry: a node without "
                          "conducting edges reached the solver (prune first)")
    s = 1.0 / np.sqrt(d)
    S = sp.diags(s)
    As = (S @ A @ S).tocsr()
    Bs = B * s[:, None]
    if leak is not None:
        residual = _edge_residual(A, leak, s, B)
    else:
        def residual(Y):
            return Bs - As @ Y
    t0 = time.perf_counter()
    iters = 0
    if method == "direct":
        try:
            lu = spla.splu(As.tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                           options={"SymmetricMode": True})
        except RuntimeError as exc:
            raise SolverError(f"direct factorisation failed: {exc}") from exc
        t1 = time.perf_counter()
        Y = lu.solve(Bs)
        # iterative refinement until the correction stops shrinking: with the edge-form
        # residual each step gains the digits the factorisation lost to the contrast
        # (a factor of about eps x contrast per step), up to the exact solution's; with
        # b - A x it stalls where that residual's own round-off is (a cluster hanging on a
        # 1e-14 link: 1e-3). The last correction estimates the error of the solution
        # (for the acceptance test below)
        previous = np.inf
        for _ in range(MAX_REFINEMENT):
            dY = lu.solve(residual(Y))
            Y += dY
            scale = np.abs(Y).max(axis=0)
            correction = float(np.max(np.abs(dY).max(axis=0) / np.where(scale > 0, scale, 1.0)))
            if not correction > 1e-15 or correction > 0.5 * previous:
                break  # at round-off, or no longer converging
            previous = correction
    elif method == "gauss-seidel":
        from pyamg.relaxation.relaxation import gauss_seidel

        t1 = time.perf_counter()
        Y = np.zeros_like(Bs) if x0 is None else (np.asarray(x0, float).reshape(Bs.shape) / s[:, None])
        maxit = maxiter or 200000
        for col in range(Bs.shape[1]):
            y = np.ascontiguousarray(Y[:, col])
            rhs = np.ascontiguousarray(Bs[:, col])
            scale = None
            for it in range(1, maxit + 1):
                prev = y.copy()
                gauss_seidel(As, y, rhs, iterations=1, sweep="symmetric")
                # relaxation's own stopping test, on the physical (unscaled) values
                change = np.max(np.abs((y - prev) * s))
                if scale is None:
                    scale = max(np.ptp(y * s), 1e-300)
                if change <= rtol * scale:
                    break
            else:
                raise SolverError(f"Gauss-Seidel did not converge in {maxit} sweeps "
                                  f"(last change {change:.3g})")
            iters = max(iters, it)
            Y[:, col] = y
    else:
        maxit = maxiter or 2000
        if method == "amg":
            import pyamg

            ml = pyamg.ruge_stuben_solver(As, max_coarse=500)
            M = ml.aspreconditioner(cycle="V")
        elif method == "amg-sa":
            import pyamg

            # forward then backward sweeps keep the V-cycle symmetric, as CG needs
            with _seeded_global_rng():
                ml = pyamg.smoothed_aggregation_solver(
                    As, max_coarse=500, presmoother=("gauss_seidel", {"sweep": "forward"}),
                    postsmoother=("gauss_seidel", {"sweep": "backward"}))
            M = ml.aspreconditioner(cycle="V")
        else:
            M = None  # the symmetric scaling already is the Jacobi preconditioner
        t1 = time.perf_counter()
        Y = np.zeros_like(Bs)
        with _threadlimit():
            for col in range(Bs.shape[1]):
                guess = None if x0 is None else np.asarray(x0, float).reshape(Bs.shape)[:, col] / s
                mon = None if monitor is None else monitor.scaled(s)
                y, it, ok = pcg(As, Bs[:, col], M=M, rtol=rtol, maxiter=maxit, x0=guess, monitor=mon)
                if not ok:
                    rr = _relres(As, y, Bs[:, col])
                    how = (f"in {maxit} iterations" if it >= maxit else
                           f"(it stalled at round-off after {it} iterations)")
                    raise SolverError(f"CG ({method}) did not converge {how} "
                                      f"(relative residual {rr:.3g}, target {rtol:g})")
                iters = max(iters, it)
                Y[:, col] = y
            if leak is not None and monitor is None:
                # CG met rtol on the stored matrix, whose solution is off by about
                # eps x contrast; refined with the edge-form residual, each correction
                # solve (to the accuracy still missing) gains those digits back
                nb = np.linalg.norm(Bs, axis=0)
                previous = np.inf
                for _ in range(MAX_REFINEMENT):
                    R = residual(Y)
                    nr = np.linalg.norm(R, axis=0)
                    todo = np.flatnonzero(nr > rtol * nb)
                    worst = float(np.max(nr / np.where(nb > 0, nb, 1.0)))
                    if todo.size == 0 or worst > 0.5 * previous:
                        break  # converged, or at the edge-form residual's own round-off
                    previous = worst
                    stalled = False
                    for col in todo:
                        dy, it, ok = pcg(As, R[:, col], M=M, maxiter=maxit,
                                         rtol=min(0.5, max(0.5 * rtol * nb[col] / nr[col], 1e-15)))
                        iters += it
                        stalled |= not ok
                        Y[:, col] += dy
                    if stalled:
                        break  # the acceptance test below has the last word
    t2 = time.perf_counter()
    X = Y * s[:, None]
    # residual of the diagonally scaled system: independent of the conductivity scale
    res = _relres(As, Y, Bs, residual)
    limit = max(DIRECT_RESIDUAL_LIMIT, 100 * rtol) if method == "direct" else max(1e3 * rtol, 1e-6)
    if monitor is not None and method in ("amg", "amg-sa", "jacobi"):
        limit = 1e-2  # the monitor, not the residual, decided convergence
    test = res
    if method == "direct":
        # the residual, or the refinement's last correction (an estimate of the solution's
        # error): the residual, even edge by edge, keeps the round-off of the temperatures
        # times the strongest conductances and can exceed the limit at an exact solution,
        # and the correction is relative to the solution, which can be 0 (the periodic
        # field of a lattice); a solve that stalls far from the solution (a cluster hanging
        # on a 1e-14 link without the edge-form residual) keeps both large and is refused
        test = min(res, correction)
    if not np.all(np.isfinite(X)) or test > limit:
        raise SolverError(f"{method} solve failed: relative residual {res:.3g}")
    return SolveInfo(X[:, 0] if single else X, method, res, iters, t1 - t0, t2 - t1)
