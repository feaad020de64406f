"""Least-squares fits of analytic ETC models to a table of network ETCs.

The table has one row per packing (the pipeline writes it as CSV; columns are
documented in ``docs/parallel-column.md``, section "Fitting", and in
:data:`COLUMNS`).  A model maps a row and a parameter dict to a predicted
k_eff; :func:`fit_table` fits the chosen free parameters with
``scipy.optimize.least_squares`` and returns a :class:`FitResult` with the
parameters, their standard errors (from the Jacobian), the residual of every
point, R^2, and the points where the model departs from the data.

Python API: :func:`read_results_csv`, :func:`fit_table`, :func:`predict_table`,
:func:`least_squares_fit`, :data:`MODELS`.
"""

from __future__ import annotations

import csv
import os
import re
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from .aggregate import parse_cell
from .analytic import mixture_models as mm
from .analytic import parallel_column as pc
from .errors import ConfigError, FitError, ModelError
from .textfiles import read_text

#: CSV columns understood by the models (<m> is a material name, e.g. glass).
COLUMNS = {
    "k_eff": "network ETC, W/(m K) (the fitted quantity; required)",
    "k_eff_err": "standard error of k_eff, W/(m K) (optional; weights the fit, absolute)",
    "k_eff_err_<v>": "standard error of k_eff_<v>, weighting a --target k_eff_<v> fit "
                     "(without it that fit is relative)",
    "porosity": "porosity n (or give solid_fraction = 1 - n)",
    "solid_fraction": "solid fraction phi",
    "strain": "effective isotropic compressive strain (parallel-column)",
    "k_<m>": "conductivity of material <m>, W/(m K) (defines the materials, in column order)",
    "r_<m>": "mean radius of material <m>, m (or size_ratio)",
    "size_ratio": "r_other / r_conductive for two materials (Lee et al. R_D); only ratios matter",
    "x_<m>": "number fraction of material <m>",
    "v_<m>": "solid-volume fraction of material <m>",
    "conductive_fraction": "solid-volume fraction of the conductive material (two materials)",
    "z": "mean coordination number Z",
    "z_<a>_<b>": "mean number of b-neighbours of an a particle (coordination per pair)",
    "k_fluid": "pore-fluid conductivity, W/(m K) (classic models; default 0)",
    "packing": "identifier of the packing (optional, echoed in the output); rows naming "
               "one packing are one point (a sweep's samples may share a packing)",
}

#: Default value of every parameter a model knows (pair factors f_<a>_<b> default 1).
DEFAULTS = {
    "parallel-column": {"c": None, "z_scale": 1.0},
    "hamilton-crosser": {"sphericity": 1.0},
    "zehner-schlunder": {"shape_factor": 1.25},
}

MODELS = tuple(DEFAULTS)


@dataclass
class FitResult:
    """Outcome of a least-squares fit.

    Attributes
    ----------
    params, stderr : dict
        Fitted free parameters and their standard errors (NaN for a parameter
        on a bound).
    at_bound : dict
        name -> ("lower" | "upper", bound) for each free parameter the data push
        onto a bound of its range: its value is that bound, not an estimate.
    fixed : dict
        Parameters held fixed.
    covariance : ndarray (p, p)
    observed, predicted, residuals, standardized : ndarray (n,)
        residuals = observed - predicted; standardized = residuals / sigma_i.
    flagged : ndarray of bool (n,)
        |standardized| > ``threshold``: points where the model departs.
    r2 : float
        1 - SS_res/SS_tot (unweighted).
    sigma : ndarray (n,)
        The scale each residual was divided by (given errors, or the robust
        residual scale 1.4826 MAD when no errors are given).
    """

    model: str
    params: dict
    stderr: dict
    fixed: dict
    covariance: np.ndarray
    observed: np.ndarray
    predicted: np.ndarray
    residuals: np.ndarray
    standardized: np.ndarray
    flagged: np.ndarray
    sigma: np.ndarray
    r2: float
    rms: float
    dof: int
    threshold: float
    labels: list = field(default_factory=list)
    message: str = ""
    skipped: list = field(default_factory=list)
    at_bound: dict = field(default_factory=dict)

    def to_dict(self):
        """JSON-friendly dict."""
        return {
            "model": self.model, "params": self.params, "stderr": self.stderr,
            "fixed": self.fixed, "covariance": self.covariance.tolist(),
            "r2": self.r2, "rms": self.rms, "dof": self.dof, "threshold": self.threshold,
            "message": self.message,
            "at_bound": {nm: {"side": side, "bound": b} for nm, (side, b) in self.at_bound.items()},
            "skipped": [{"label": lab, "reason": why} for lab, why in self.skipped],
            "points": [{"label": lab, "observed": float(o), "predicted": float(p),
                        "residual": float(r), "standardized": float(z), "flagged": bool(f)}
                       for lab, o, p, r, z, f in zip(self.labels, self.observed, self.predicted,
                                                     self.residuals, self.standardized,
                                                     self.flagged)],
        }


# ------------------------------------------------------------------ generic
def least_squares_fit(func, x0, y, *, names, sigma=None, relative=False, bounds=None,
                      threshold=3.0, labels=None, model="custom", fixed=None):
    """Fit ``func(p) -> predictions`` to ``y`` by least squares.

    Parameters
    ----------
    func : callable
        Maps a parameter vector (p,) to predictions (n,).
    x0 : (p,)
        Starting values.
    y : (n,)
        Observations.
    names : list of str
        Parameter names.
    sigma : (n,), optional
        Absolute standard errors of y.  Without them the covariance is scaled
        by the residual variance RSS/(n - p) and points are flagged against the
        robust residual scale (1.4826 x median absolute deviation).
    relative : bool
        Without ``sigma``: weight each point by 1/|y_i| (minimise relative
        residuals), for data spanning decades.
    bounds : (lo, hi), optional
    threshold : float
        Flag points with |residual|/sigma_i > threshold.

    Returns
    -------
    FitResult

    Raises
    ------
    FitError
        Fewer points than parameters, non-finite model values, failed
        optimisation, or parameters the data cannot separate.
    """
    y = np.asarray(y, dtype=float)
    x0 = np.asarray(x0, dtype=float)
    n, p = y.size, x0.size
    if p == 0:
        raise FitError("no free parameters to fit")
    if n <= p:
        raise FitError(f"{n} data points cannot determine {p} parameters ({', '.join(names)})")
    w = None
    if sigma is not None:
        sigma = np.asarray(sigma, dtype=float)
        if np.any(~np.isfinite(sigma)) or np.any(sigma <= 0):
            raise FitError("k_eff_err must be finite and > 0 for every point")
        w = 1.0 / sigma
    elif relative:
        if np.any(y == 0):
            raise FitError("relative residuals need k_eff != 0 at every point; give k_eff_err")
        w = 1.0 / np.abs(y)

    def resid(q):
        try:
            f = np.asarray(func(q), dtype=float)
        except ModelError as exc:
            raise FitError(f"model failed at parameters {dict(zip(names, np.asarray(q).tolist()))}: "
                           f"{exc}") from exc
        r = f - y
        return r * w if w is not None else r

    r0 = resid(x0)
    if not np.all(np.isfinite(r0)):
        raise FitError(f"model gives non-finite values at the starting parameters "
                       f"{dict(zip(names, x0.tolist()))}")
    kw = {} if bounds is None else {"bounds": bounds}
    sol = least_squares(resid, x0, x_scale="jac", **kw)
    if not sol.success:
        raise FitError(f"least squares did not converge: {sol.message}")
    # a parameter the data push beyond its bound ends on it: its value is the bound,
    # not an estimate, and a Jacobian standard error would read as a measured one
    at_bound = {}
    if bounds is not None:
        blo, bhi = (np.broadcast_to(np.asarray(b, float), (p,)) for b in bounds)
        near = 1e-6 * np.maximum(np.abs(x0), 1.0)
        for a, nm in enumerate(names):
            if sol.active_mask[a] < 0 or sol.x[a] - blo[a] <= near[a]:
                at_bound[nm] = ("lower", float(blo[a]))
            elif sol.active_mask[a] > 0 or bhi[a] - sol.x[a] <= near[a]:
                at_bound[nm] = ("upper", float(bhi[a]))
    inner = np.array([nm not in at_bound for nm in names])
    # the covariance of the parameters inside their bounds; a bound one has none (NaN),
    # and when all are on bounds (sphericity 1: spheres) there is nothing to estimate
    cov = np.full((p, p), np.nan)
    if inner.any():
        J = sol.jac[:, inner]
        # identifiability: a (near) null direction of J means the data fix only a
        # combination of the parameters
        U, s, Vt = np.linalg.svd(J, full_matrices=False)
        # (the Jacobian is a finite-difference one, accurate to ~1e-8 relative)
        if s.size == 0 or s[0] == 0 or s[-1] <= 1e-6 * s[0]:
            v = Vt[-1]
            involved = [str(nm) for nm, c in zip(np.asarray(names)[inner], v) if abs(c) > 0.1]
            raise FitError(f"parameters {involved} are not separately identifiable from these "
                           f"data (Jacobian singular); fix some with --set or vary the inputs more")
        cov[np.ix_(inner, inner)] = (Vt.T / s ** 2) @ Vt
    pred = np.asarray(func(sol.x), dtype=float)
    res = y - pred
    # a parameter held on its bound is no estimate (its covariance is that with it held
    # there, docs): it spends no degree of freedom (n - p made the others' errors
    # sqrt((n - p + 1)/(n - p)) too large)
    dof = n - int(inner.sum())
    if sigma is None:
        wres = res * w if w is not None else res
        cov = cov * float(np.sum(wres ** 2)) / dof
        mad = 1.4826 * float(np.median(np.abs(wres - np.median(wres))))
        scale = mad if mad > 0 else float(np.sqrt(np.sum(wres ** 2) / dof))
        scale = scale if scale > 0 else 1.0
        sig = np.full(n, scale) / (w if w is not None else 1.0)
    else:
        sig = sigma
    z = res / sig
    sst = float(np.sum((y - y.mean()) ** 2))
    r2 = 1.0 - float(np.sum(res ** 2)) / sst if sst > 0 else float("nan")
    se = np.sqrt(np.clip(np.diag(cov), 0, None))
    message = str(sol.message)
    if at_bound:
        message += "; on a bound: " + ", ".join(f"{nm} ({side} bound {b:g})"
                                                for nm, (side, b) in at_bound.items())
    return FitResult(model=model, params=dict(zip(names, sol.x.tolist())),
                     stderr=dict(zip(names, se.tolist())), fixed=dict(fixed or {}),
                     covariance=cov, observed=y, predicted=pred, residuals=res, standardized=z,
                     flagged=np.abs(z) > threshold, sigma=sig, r2=r2,
                     rms=float(np.sqrt(np.mean(res ** 2))), dof=dof, threshold=threshold,
                     labels=list(labels) if labels is not None else [str(i) for i in range(n)],
                     message=message, at_bound=at_bound)


# ------------------------------------------------------------------ tables
def read_results_csv(path):
    """Rows of a results CSV as a list of dicts (numbers parsed; other cells kept as text)."""
    path = os.fspath(path)
    text = read_text(path, what="results file", error=lambda msg: ConfigError(msg, source=path))
    reader = csv.DictReader(text.splitlines())
    rows = list(reader)
    if not rows:
        raise ConfigError("results table has no rows", source=path)
    # as the row keys are read: stripped, and empty names (a trailing comma) left out
    names = [f.strip() for f in reader.fieldnames or [] if f and f.strip()]
    twice = sorted({f for f in names if names.count(f) > 1})
    if twice:
        # DictReader keeps the last of two same-named columns: the fit took it unseen
        raise ConfigError("the header names a column twice", source=path, field=twice[0])
    out = []
    for n, row in enumerate(rows, 1):
        d = {}
        for k, v in row.items():
            if k is None:
                raise ConfigError(f"row {n} (after the header) has more cells than the header",
                                  source=path)
            k = k.strip()
            d[k] = parse_cell(k, (v or "").strip())
        out.append(d)
    return out


def _rows(table):
    if hasattr(table, "to_dict"):                      # pandas DataFrame
        return table.to_dict(orient="records")
    return list(table)


def _row_ref(row, n):
    """``row N (label)``: the row's 1-based number after the header, as
    :func:`read_results_csv` numbers rows, and its packing (or sample) label if any.

    The number is the row's place in the file, carried through every filter (skipped
    rows, ``--where``), so that a message points at the cell to look at.
    """
    label = _text_label(row)
    return f"row {n} ({label})" if label else f"row {n}"


def _given(v):
    """A table cell that holds a value: not missing, empty or NaN."""
    return v not in (None, "") and not (isinstance(v, float) and np.isnan(v))


def _has_all(row, prefix, names):
    """Every material's ``<prefix>_<m>`` column given in ``row``."""
    return all(row.get(f"{prefix}_{n}", "") != "" for n in names)


def _text_label(row):
    for key in ("packing", "sample"):
        if _given(row.get(key)):
            return str(row[key])
    return ""


def _point_label(row, n):
    """A fitted or skipped point's label: its packing, else ``row N`` (its row number)."""
    return str(row["packing"]) if _given(row.get("packing")) else f"row {n}"


def _num(row, key, n, *, default=None):
    if key not in row or row[key] == "" or row[key] is None:
        if default is not None:
            return default
        raise ConfigError("column missing or empty", field=f"{_row_ref(row, n)}: {key}")
    v = row[key]
    if isinstance(v, str):
        raise ConfigError("not a number", field=f"{_row_ref(row, n)}: {key}", value=v)
    v = float(v)
    if not np.isfinite(v):
        raise ConfigError("not finite", field=f"{_row_ref(row, n)}: {key}", value=v)
    return v


_RESERVED_K = ("k_eff", "k_planes", "k_fluid")


def material_names(row):
    """Material names from the k_<m> columns, in column order.

    Columns starting with k_eff, k_planes or k_fluid are results, not
    materials.  When some k_<m> columns have a companion r_<m>, x_<m> or v_<m>
    column, only those count (a pipeline table has other k_ columns too).
    """
    cand = [k[2:] for k in row if k.startswith("k_") and not k.startswith(_RESERVED_K)]
    comp = [m for m in cand if any(f"{p}_{m}" in row for p in ("r", "x", "v"))]
    return comp or cand


def _finite_or_nan(row, key, n):
    """A number (NaN allowed) or ConfigError for text."""
    v = row.get(key, "")
    if v == "" or v is None:
        return float("nan")
    if isinstance(v, str):
        raise ConfigError("not a number", field=f"{_row_ref(row, n)}: {key}", value=v)
    return float(v)


def _row_inputs(row, num, conductive=None):
    """Parsed per-row inputs: names, k, radii, number x, volume v, phi."""
    names = material_names(row)
    if not names:
        raise ConfigError("no conductivity columns k_<material>", field=_row_ref(row, num))
    m = len(names)
    k = np.array([_num(row, f"k_{n}", num) for n in names])
    # the table's own values are checked here, as a table error naming the cell: the
    # model's ModelError, raised during the fit, read as a fit that failed
    _nonnegative(row, num, [f"k_{n}" for n in names], k, "a conductivity cannot be negative")
    cond = conductive or names[0]
    if cond not in names:
        raise ConfigError(f"conductive material not among {names}", field="conductive", value=cond)
    ci = names.index(cond)
    def present(n):
        # a material absent from this packing has fraction 0 and no mean radius; the
        # first fraction cell given decides (an empty x_<m> cell said "absent")
        for col in (f"x_{n}", f"v_{n}"):
            if _given(row.get(col)):
                return _finite_or_nan(row, col, num) > 0
        return True

    radii = None
    # the columns, not their cells: an absent material's radius may be empty (docs)
    if all(f"r_{n}" in row for n in names):
        radii = np.array([_finite_or_nan(row, f"r_{n}", num) for n in names])
        missing = ~np.isfinite(radii) & np.array([present(n) for n in names])
        if np.any(missing) and not (m == 2 and "size_ratio" in row):
            bad = names[int(np.flatnonzero(missing)[0])]
            raise ConfigError("radius is not finite", field=f"{_row_ref(row, num)}: r_{bad}")
        if np.any(missing):
            radii = None                  # a present material's radius empty: the size ratio
    if radii is not None:
        r = np.where(np.isfinite(radii), radii, 1.0)
    elif m == 2 and "size_ratio" in row:
        r = np.ones(2)
        r[1 - ci] = _num(row, "size_ratio", num)
    elif m == 1:
        r = np.ones(1)
    else:
        raise ConfigError("need r_<material> for every material, or size_ratio for two",
                          field=_row_ref(row, num))
    if np.any(r <= 0):
        # name the cell: a radius column, or the size ratio the radii came from
        bad = int(np.flatnonzero(r <= 0)[0])
        col = f"r_{names[bad]}" if all(f"r_{n}" in row for n in names) else "size_ratio"
        raise ConfigError("radii must be > 0", field=f"{_row_ref(row, num)}: {col}",
                          value=float(r[bad]))
    if _has_all(row, "x", names):
        x = np.array([_num(row, f"x_{n}", num) for n in names])
        for n, xa in zip(names, x):
            if not 0 <= xa <= 1:
                raise ConfigError("a number fraction must lie in [0, 1]",
                                  field=f"{_row_ref(row, num)}: x_{n}", value=xa)
        # the model's own tolerance (parallel_column._check_fractions)
        if abs(x.sum() - 1) > 1e-6:
            raise ConfigError("the materials' number fractions x_<m> must sum to 1",
                              field=f"{_row_ref(row, num)}: "
                                    + ", ".join(f"x_{n}" for n in names),
                              value=x.tolist())
        v = x * r ** 3 / np.sum(x * r ** 3)
    else:
        if _has_all(row, "v", names):
            v = np.array([_num(row, f"v_{n}", num) for n in names])
        elif m == 2 and "conductive_fraction" in row:
            v = np.zeros(2)
            v[ci] = _num(row, "conductive_fraction", num)
            v[1 - ci] = 1 - v[ci]
        elif m == 1:
            v = np.ones(1)
        else:
            raise ConfigError("need x_<m> or v_<m> for every material, or conductive_fraction",
                              field=_row_ref(row, num))
        if np.any(v < 0) or np.any(v > 1):
            bad = int(np.flatnonzero((v < 0) | (v > 1))[0])
            col = f"v_{names[bad]}" if _has_all(row, "v", names) else "conductive_fraction"
            raise ConfigError("volume fractions must lie in [0, 1]",
                              field=f"{_row_ref(row, num)}: {col}",
                              value=float(v[bad] if col != "conductive_fraction" else v[ci]))
        # shares of the solid volume: a row whose shares do not add up is damaged (it
        # was renormalised without a word; the mixture models refuse it)
        if abs(v.sum() - 1) > 1e-6:
            raise ConfigError("the materials' volume fractions v_<m> must sum to 1",
                              field=_row_ref(row, num), value=v.tolist())
        x = v / r ** 3
        x = x / x.sum()
    # a NaN solid fraction beside a valid porosity: use the porosity
    if "solid_fraction" in row and row["solid_fraction"] != "" and \
            np.isfinite(_finite_or_nan(row, "solid_fraction", num)):
        phi = _num(row, "solid_fraction", num)
        if not 0 < phi <= 1:
            raise ConfigError("must lie in (0, 1]", field=f"{_row_ref(row, num)}: solid_fraction",
                              value=phi)
    else:
        porosity = _num(row, "porosity", num)
        if not 0 <= porosity < 1:
            raise ConfigError("must lie in [0, 1)", field=f"{_row_ref(row, num)}: porosity",
                              value=porosity)
        phi = 1.0 - porosity
    return names, k, r, x, v, phi


def _nonnegative(row, num, keys, values, message):
    """ConfigError naming the first of ``keys`` whose value is negative."""
    for key, val in zip(keys, np.atleast_1d(values)):
        if val < 0:
            raise ConfigError(message, field=f"{_row_ref(row, num)}: {key}", value=float(val))


def _coordination(row, num, names, x, x_given=True):
    """The coordination matrix of a row (z_<a>_<b> columns), or its scalar z.

    Both entries of a pair given must satisfy x_a Z_ab = x_b Z_ba (eq. 21) when the
    number fractions are the table's own (``x_given``); estimated from v_<m> and the
    mean radii, x is off by <r^3>/<r>^3 for polydisperse materials, and the two
    entries are then made to agree by their mean contact count instead.
    """
    m = len(names)
    pair_cols = [f"z_{a}_{b}" for a in names for b in names]
    if any(c in row and row[c] != "" for c in pair_cols):
        Z = np.full((m, m), np.nan)
        for ia, a in enumerate(names):
            for ib, b in enumerate(names):
                c = f"z_{a}_{b}"
                if c in row and row[c] != "":
                    Z[ia, ib] = _finite_or_nan(row, c, num)
        # both entries of a pair given: they must agree (eq. 21); a table that breaks
        # it has a damaged column (the model took x_a Z_ab as it came)
        for ia in range(m):
            for ib in range(ia + 1, m):
                if np.isnan(Z[ia, ib]) or np.isnan(Z[ib, ia]):
                    continue
                w_ab, w_ba = x[ia] * Z[ia, ib], x[ib] * Z[ib, ia]
                if not x_given:
                    if x[ia] > 0 and x[ib] > 0:
                        # the model sums pair terms symmetric in a, b: their mean keeps
                        # the row's a-b contacts and satisfies eq. 21 for this x
                        w = 0.5 * (w_ab + w_ba)
                        Z[ia, ib], Z[ib, ia] = w / x[ia], w / x[ib]
                    continue
                if abs(w_ab - w_ba) > pc.PAIR_SYMMETRY_RTOL * max(abs(w_ab), abs(w_ba)):
                    a, b = names[ia], names[ib]
                    raise ConfigError(
                        f"x_a Z_ab = x_b Z_ba (eq. 21) fails: x_{a} z_{a}_{b} = {w_ab:.6g}, "
                        f"x_{b} z_{b}_{a} = {w_ba:.6g} (relative tolerance "
                        f"{pc.PAIR_SYMMETRY_RTOL:g})",
                        field=f"{_row_ref(row, num)}: z_{a}_{b}, z_{b}_{a}",
                        value=[float(Z[ia, ib]), float(Z[ib, ia])])
        for ia in range(m):               # fill the transposed entry: x_a Z_ab = x_b Z_ba
            for ib in range(m):
                if np.isnan(Z[ia, ib]) and not np.isnan(Z[ib, ia]) and x[ia] > 0:
                    Z[ia, ib] = x[ib] * Z[ib, ia] / x[ia]
        bad = np.isnan(Z) & (x[:, None] > 0) & (x[None, :] > 0)
        if np.any(bad):
            a, b = np.argwhere(bad)[0]
            raise ConfigError("coordination missing or not finite",
                              field=f"{_row_ref(row, num)}: z_{names[a]}_{names[b]}")
        if np.any(Z < 0):
            a, b = np.argwhere(Z < 0)[0]
            raise ConfigError("coordination must be >= 0",
                              field=f"{_row_ref(row, num)}: z_{names[a]}_{names[b]}",
                              value=float(Z[a, b]))
        return np.nan_to_num(Z, nan=0.0)
    z = _num(row, "z", num)
    _nonnegative(row, num, ["z"], z, "a coordination number cannot be negative")
    return z


def _pair_indices(key, names):
    """The (a, b) material index pairs a pair factor name ``f_<a>_<b>`` can mean."""
    return [(ia, ib) for ia, a in enumerate(names) for ib, b in enumerate(names)
            if key == f"f_{a}_{b}"]


def _pair_factor_matrix(params, names):
    m = len(names)
    F = np.ones((m, m))
    for key, val in params.items():
        if not re.fullmatch(r"f_(.+)", key):
            continue
        hits = _pair_indices(key, names)
        if not hits:
            raise ConfigError(f"pair factor names no material pair of {names}", field=key)
        for ia, ib in hits:
            F[ia, ib] = F[ib, ia] = val
    return F


def _model_inputs(model, row, num, conductive):
    """A row's inputs to ``model``, each checked (ConfigError naming row, column, value).

    Returns
    -------
    tuple
        (names, k, r, x, v, phi, extra): extra is (strain, coordination) for
        parallel-column and the pore-fluid conductivity for the classic models.
    """
    names, k, r, x, v, phi = _row_inputs(row, num, conductive)
    if model == "parallel-column":
        eps = _num(row, "strain", num)
        _nonnegative(row, num, ["strain"], eps, "a compressive strain cannot be negative")
        x_given = _has_all(row, "x", names)
        extra = (eps, _coordination(row, num, names, x, x_given))
    elif model in ("hamilton-crosser", "zehner-schlunder"):
        extra = _num(row, "k_fluid", num, default=0.0)
        _nonnegative(row, num, ["k_fluid"], extra, "a conductivity cannot be negative")
    else:
        raise ConfigError(f"unknown model; choose one of {list(MODELS)}", field="model",
                          value=model)
    return names, k, r, x, v, phi, extra


def _predict_row(model, row, num, params, contact, conductive):
    names, k, r, x, v, phi, extra = _model_inputs(model, row, num, conductive)
    if model == "parallel-column":
        eps, Z = extra
        F = _pair_factor_matrix(params, names)
        c = params.get("c")
        c = pc.contact_factor(contact) if c is None else c
        if c <= 0:
            raise ModelError(f"contact factor c must be > 0 (got {c})")
        zs = params.get("z_scale", 1.0)
        if np.ndim(Z) == 0:
            # scalar Z with surface-weighted pairing; pair factors scale k_ab
            p = pc.surface_pair_probabilities(x, pc._as_distributions(list(r), len(names)))
            with np.errstate(divide="ignore", invalid="ignore"):
                Zm = np.where(x[:, None] > 0, Z * p / np.where(x > 0, x, 1.0)[:, None], 0.0)
        else:
            Zm = Z
        lam = pc.etc_tensor(eps, phi, zs * Zm * F, conductivity=k, radius=list(r),
                            fractions=x, contact=c)
        return float(np.trace(lam) / 3.0)
    kf = extra
    ks = mm.bruggeman_multiphase(k, v)                 # lumped solid
    if model == "hamilton-crosser":
        return float(mm.hamilton_crosser(kf, ks, phi, params.get("sphericity", 1.0)))
    return float(mm.zehner_schlunder(ks, kf, 1 - phi, params.get("shape_factor", 1.25)))


def _row_numbers(rows, row_numbers):
    """The rows' 1-based numbers in their file: given, or their places in ``rows``."""
    if row_numbers is None:
        return list(range(1, len(rows) + 1))
    row_numbers = [int(n) for n in row_numbers]
    if len(row_numbers) != len(rows):
        raise ConfigError(f"{len(row_numbers)} row numbers for {len(rows)} rows",
                          field="row_numbers")
    return row_numbers


def predict_table(table, model="parallel-column", params=None, *, contact="hertz",
                  conductive=None, row_numbers=None):
    """Model k_eff for every row of a results table (W/(m K)).

    Parameters
    ----------
    table : list of dict or pandas.DataFrame
        One row per packing, columns as in :data:`COLUMNS`.
    model : {"parallel-column", "hamilton-crosser", "zehner-schlunder"}
    params : dict, optional
        Model parameters (defaults in :data:`DEFAULTS`, pair factors 1).
    contact : {"hertz", "lens"}
        Sets the default c (1 or 2).
    conductive : str, optional
        Material that ``conductive_fraction``/``size_ratio`` refer to.
    row_numbers : sequence of int, optional
        The rows' 1-based numbers in their file (after the header), for messages;
        default 1, 2, ... (the rows are the whole file).

    Returns
    -------
    ndarray (n,)
    """
    params = dict(params or {})
    rows = _rows(table)
    out = []
    for num, row in zip(_row_numbers(rows, row_numbers), rows):
        try:
            out.append(_predict_row(model, row, num, params, contact, conductive))
        except ModelError as exc:
            # which row the model could not take, as the table's own errors say
            raise ModelError(f"{_row_ref(row, num)}: {exc}") from None
    return np.array(out)


def check_parameter_name(model, name, *, field="free"):
    """Refuse a name ``model`` has no parameter of; pair factors ``f_<a>_<b>`` pass
    (their materials are checked against a table by :func:`fit_table`)."""
    if name in DEFAULTS[model] or (model == "parallel-column" and name.startswith("f_")):
        return
    raise ConfigError(f"model {model!r} has no parameter of that name; it knows "
                      f"{sorted(DEFAULTS[model])}" + (" and f_<a>_<b>" if model == "parallel-column"
                                                      else ""), field=field, value=name)


def check_free_together(model, free, *, field="free"):
    """Refuse free parameters the model can never separate: c and z_scale of the
    parallel-column expression enter only as sqrt(c) z_scale (docs/parallel-column.md)."""
    if model == "parallel-column" and {"c", "z_scale"} <= set(free):
        raise ConfigError("c and z_scale enter the expression only as sqrt(c) z_scale and "
                          "cannot both be fitted; free one, or hold one with --set",
                          field=field, value=sorted(free))


def check_pair_factor(name, names):
    """Refuse a pair factor ``f_<a>_<b>`` whose materials are not among ``names``."""
    _pair_factor_matrix({name: 1.0}, list(names))


def _check_param_name(model, name, rows, conductive, *, field="free"):
    check_parameter_name(model, name, field=field)
    if name not in DEFAULTS[model]:
        try:
            check_pair_factor(name, material_names(rows[0]))
        except ConfigError as exc:
            if field == "free":
                raise
            # name the option the pair factor came from (--initial), not only the name
            raise ConfigError(exc.message, field=field, value=name) from None


def fit_table(table, model="parallel-column", free=("c",), *, fixed=None, initial=None,
              contact="hertz", conductive=None, threshold=3.0, relative=True,
              row_numbers=None):
    """Fit the free parameters of ``model`` to the k_eff column of a results table.

    Parameters
    ----------
    table : list of dict or pandas.DataFrame
        One row per packing, columns as in :data:`COLUMNS`.
    model : {"parallel-column", "hamilton-crosser", "zehner-schlunder"}
    free : sequence of str
        Parameters to fit: parallel-column ``c`` (contact-radius factor, eq. 3),
        ``z_scale`` (effective coordination factor) and ``f_<a>_<b>`` (pair
        conductance factor for materials a, b); hamilton-crosser ``sphericity``;
        zehner-schlunder ``shape_factor``.
    fixed : dict, optional
        Values for parameters held fixed (defaults in :data:`DEFAULTS`, pair factors 1).
    initial : dict, optional
        Starting values of free parameters.
    contact : {"hertz", "lens"}
        Sets the default c (1 or 2).
    conductive : str, optional
        Material that ``conductive_fraction``/``size_ratio`` refer to (default:
        the first k_<m> column).
    threshold : float
        Flag points with |standardized residual| > threshold.
    relative : bool
        Without a k_eff_err column, minimise relative residuals (default), since
        network ETCs span decades; with it, the errors weight the fit (absolute).
    row_numbers : sequence of int, optional
        The rows' 1-based numbers in their file (after the header), as
        :func:`read_results_csv` numbers them, when ``table`` is a selection of
        the file's rows; messages and the labels of rows without a packing name
        use them.  Default 1, 2, ... (the table is the whole file).

    Returns
    -------
    FitResult
    """
    if model not in DEFAULTS:
        raise ConfigError(f"unknown model; choose one of {list(MODELS)}", field="model",
                          value=model)
    free = [f.strip() for f in free if f.strip()]
    if not free:
        # a bad request, not a failed fit (--record-failure would have recorded it)
        raise ConfigError("give at least one free parameter", field="free", value=list(free))
    rows = _rows(table)
    if not rows:
        raise FitError("the results table is empty")
    nums = _row_numbers(rows, row_numbers)
    if len(set(free)) != len(free):
        raise ConfigError("a parameter is listed twice", field="free", value=free)
    fixed = dict(fixed or {})
    for nm in list(free) + list(fixed):
        _check_param_name(model, nm, rows, conductive)
    overlap = set(free) & set(fixed)
    if overlap:
        raise ConfigError("parameter both free and fixed", field="free", value=sorted(overlap))
    # f_a_b and f_b_a are one factor (the pair's): named twice, one value overwrote the
    # other and was still printed as fixed, or both were free and not separable
    names = material_names(rows[0])
    pairs = {}
    for nm in list(free) + list(fixed):
        hit = [frozenset(ab) for ab in _pair_indices(nm, names)]
        if hit:
            if hit[0] in pairs:
                raise ConfigError(f"{pairs[hit[0]]} and {nm} are one pair factor; name it once",
                                  field="free" if nm in free else "set", value=nm)
            pairs[hit[0]] = nm
    # a starting value is for a free parameter: one for a misspelt or a fixed name
    # was ignored, and the fit ran from the default as if it had been used
    for nm in initial or {}:
        _check_param_name(model, nm, rows, conductive, field="initial")
        if nm not in free:
            raise ConfigError(f"a starting value for a parameter that is not free; the free "
                              f"ones are {free}", field="initial", value=nm)
    # a request the data cannot answer, whatever they are: refused, not a failed fit
    check_free_together(model, free)
    # every parameter is a positive scale factor; sphericity is also <= 1
    for field, given in (("set", fixed), ("initial", initial or {})):
        for nm, v in given.items():
            if not (np.isfinite(v) and v > 0) or (nm == "sphericity" and v > 1):
                raise ConfigError("must be finite and > 0" + (" and <= 1" if nm == "sphericity"
                                                              else ""),
                                  field=f"{field}.{nm}", value=v)
    if model in ("hamilton-crosser", "zehner-schlunder") and free and not any(
            _finite_or_nan(r, "k_fluid", num) > 0 for num, r in zip(nums, rows)):
        raise ConfigError(f"model {model!r} needs a pore-fluid conductivity: without a k_fluid "
                          f"column > 0 (W/(m K)) its parameters have no effect on k_eff",
                          field="k_fluid", value=None)
    # rows without a network result are skipped; with relative residuals so are
    # rows with k_eff = 0 (no spanning cluster: no scale to compare with)
    # each row keeps its number in the file through the filter: after a skipped row
    # the kept rows' places are not their numbers, and a message must name the cell
    if rows and not any("k_eff" in r for r in rows):
        # the required column (docs): without it every row was "skipped" and the table
        # recorded as a fit the data defeat
        raise ConfigError("the table has no k_eff column (the network result to fit)",
                          field="k_eff")
    skipped = []
    keep = []
    seen = {}
    for num, r in zip(nums, rows):
        v = _finite_or_nan(r, "k_eff", num)
        if np.isinf(v):
            # no network gives an infinite conductivity: a damaged cell, not a missing one
            raise ConfigError("k_eff must be finite", field=f"{_row_ref(r, num)}: k_eff",
                              value=v)
        has_err = _given(r.get("k_eff_err"))
        packing = r.get("packing")
        # NaN (an empty pandas cell) is no label: rows without one are not one packing
        if _given(packing) and packing in seen:
            first, v0 = seen[packing]
            if not (v == v0 or (np.isnan(v) and np.isnan(v0))):
                raise ConfigError(f"names the packing of row {first} with another k_eff "
                                  f"({v0!r}); one packing is one point",
                                  field=f"{_row_ref(r, num)}: k_eff", value=v)
            # a packing shared by several samples (glass alone in every size-ratio case)
            # is one measurement: counted once per row, it weighed two or three times
            skipped.append((str(packing), "the packing of an earlier row"))
            continue
        if _given(packing):
            seen[packing] = (num, v)
        if not np.isfinite(v):
            skipped.append((_point_label(r, num), "k_eff missing or not finite"))
        elif v < 0:
            # no network gives a negative conductivity: a damaged table, not a sample
            raise ConfigError("a conductivity cannot be negative",
                              field=f"{_row_ref(r, num)}: k_eff", value=v)
        elif v == 0 and relative and not has_err:
            skipped.append((_point_label(r, num), "k_eff = 0 (no spanning cluster)"))
        else:
            keep.append((num, r))
    nums = [num for num, _ in keep]
    rows = [r for _, r in keep]
    if not rows:
        raise FitError("no row of the results table has a usable k_eff "
                       f"({len(skipped)} skipped)")
    y = np.array([_num(r, "k_eff", num) for num, r in zip(nums, rows)])
    sig = None
    given = [_given(r.get("k_eff_err")) for r in rows]
    if any(given) and not all(given):
        # a partly filled column was dropped without a word, its bad values unchecked
        num, r = next((num, r) for num, r, g in zip(nums, rows, given) if not g)
        raise ConfigError("k_eff_err is given for some rows but not this one: give every "
                          "fitted row a standard error, or none", field=f"{_row_ref(r, num)}: "
                          "k_eff_err")
    if all(given):
        sig = np.array([_num(r, "k_eff_err", num) for num, r in zip(nums, rows)])
        for num, r, s in zip(nums, rows, sig):
            if not s > 0:
                raise ConfigError("a standard error must be > 0",
                                  field=f"{_row_ref(r, num)}: k_eff_err", value=s)
    # every row's inputs, checked before the fit: a damaged table is a table error
    # (exit 2, never recorded by --record-failure as a fit the data defeat); a
    # ModelError during the fit is then the model's, at the parameters it was tried at
    for num, r in zip(nums, rows):
        _model_inputs(model, r, num, conductive)
    start = {}
    for nm in free:
        d = DEFAULTS[model].get(nm, 1.0)
        if nm == "c" and d is None:
            d = pc.contact_factor(contact)
        start[nm] = float((initial or {}).get(nm, d))
    # all parameters here are positive scale factors; sphericity is also <= 1
    lo = np.full(len(free), 1e-9)
    hi = np.array([1.0 if nm == "sphericity" else np.inf for nm in free])
    x0 = np.clip(np.array([start[nm] for nm in free]), lo * 10, np.where(np.isfinite(hi), hi, 1e300))

    def func(q):
        params = dict(fixed)
        params.update(dict(zip(free, q)))
        return predict_table(rows, model, params, contact=contact, conductive=conductive,
                             row_numbers=nums)

    labels = [_point_label(r, num) for num, r in zip(nums, rows)]
    res = least_squares_fit(func, x0, y, names=free, sigma=sig, relative=relative,
                            bounds=(lo, hi), threshold=threshold, labels=labels, model=model,
                            fixed=fixed)
    res.skipped = skipped
    return res
