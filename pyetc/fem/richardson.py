"""Observed order of convergence and Richardson extrapolation of a refinement study."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import ModelError


@dataclass
class RefinementStudy:
    """Values of one quantity on successively refined discretisations.

    Attributes
    ----------
    h : list of float
        Discretisation size of each level (any unit, decreasing).
    values : list of float
        The quantity at each level.
    order : float or None
        Observed order p from the last three levels, None when the last three
        differences do not decrease monotonically (no asymptotic range).
    extrapolated : float
        Richardson value v_n + (v_n - v_{n-1}) / (q^p_used - 1) with q the last
        refinement ratio; equals the finest value when no order was used (``order``
        None without ``order_bounds``, or values that are not monotone).
    error_estimate : float
        |extrapolated - finest| (or |v_n - v_{n-1}| when no order was used): the
        estimated discretisation error of the finest value.
    assumed_order : float or None
        Order used when only two levels were given.
    order_used : float or None
        Order the extrapolation used: the observed order, clamped to
        ``order_bounds`` when those were given.
    results : list
        Per-level solver records (solver-specific).
    """

    h: list
    values: list
    order: float | None
    extrapolated: float
    error_estimate: float
    assumed_order: float | None = None
    order_used: float | None = None
    results: list = field(default_factory=list)

    @property
    def finest(self):
        return self.values[-1]

    @property
    def relative_error_estimate(self):
        return self.error_estimate / abs(self.extrapolated)

    def as_dict(self):
        return {"h": list(map(float, self.h)), "values": list(map(float, self.values)),
                "order": self.order, "extrapolated": float(self.extrapolated),
                "error_estimate": float(self.error_estimate),
                "relative_error_estimate": float(self.relative_error_estimate),
                "assumed_order": self.assumed_order, "order_used": self.order_used,
                "results": [r.as_dict() if hasattr(r, "as_dict") else r for r in self.results]}


def _observed_order(h, ratio):
    """Order p > 0 with (h1^p - h2^p) / (h2^p - h3^p) = ``ratio`` for h1 > h2 > h3.

    With a constant refinement ratio q this is log(ratio) / log(q); otherwise the
    equation is solved numerically (its left side rises with p), so uneven levels
    give the same order as even ones.  None when no p in (1e-3, 20) fits (the
    values do not converge monotonically).
    """
    from scipy.optimize import brentq

    h1, h2, h3 = h
    if ratio <= 0:
        return None
    if math.isclose(h1 / h2, h2 / h3, rel_tol=1e-12):
        p = math.log(ratio) / math.log(h2 / h3)
        return p if p > 0 else None

    def f(p):
        return math.log((h1 ** p - h2 ** p) / (h2 ** p - h3 ** p)) - math.log(ratio)

    lo, hi = 1e-3, 20.0
    if f(lo) * f(hi) > 0:
        return None
    return brentq(f, lo, hi, xtol=1e-12)


def richardson(h, values, *, assumed_order=None, order_bounds=None):
    """Observed order and Richardson extrapolation.

    Parameters
    ----------
    h : sequence of float
        Discretisation sizes, strictly decreasing.
    values : sequence of float
        The quantity on each level.
    assumed_order : float, optional
        Order to use with only two levels (required then).
    order_bounds : (float, float), optional
        Clamp the observed order to this range before extrapolating.  Used for
        first-order schemes whose three-level observed order can come out
        near 0 from irregular (staircase) convergence, where 1/(q^p - 1)
        would blow the extrapolation up.  Monotone values with no positive
        observed order (differences not shrinking) take the lower bound, so the
        result is continuous in the values; ``order`` stays None for them.

    Returns
    -------
    RefinementStudy
    """
    h = [float(x) for x in h]
    v = [float(x) for x in values]
    if len(h) != len(v) or len(h) < 2:
        raise ModelError("a refinement study needs at least two levels of equal-length h and values")
    if any(b >= a for a, b in zip(h, h[1:])):
        raise ModelError(f"refinement sizes must decrease strictly, got {h}")
    q = h[-2] / h[-1]
    if len(h) == 2:
        if assumed_order is None:
            raise ModelError("two levels need an assumed order")
        p = None
        ext = v[-1] + (v[-1] - v[-2]) / (q ** assumed_order - 1.0)
        return RefinementStudy(h, v, None, ext, abs(ext - v[-1]), assumed_order=assumed_order,
                               order_used=assumed_order)
    d1, d2 = v[-2] - v[-3], v[-1] - v[-2]
    q1 = h[-3] / h[-2]
    p = None
    monotone = d1 != 0 and d2 != 0 and np.sign(d1) == np.sign(d2)
    if monotone:
        p = _observed_order(h[-3:], d1 / d2)
    if p is None and not (monotone and order_bounds is not None):
        return RefinementStudy(h, v, None, v[-1], abs(d2))
    if p is None:
        # monotone, but no order in (1e-3, 20): an order below 1e-3 (differences that
        # do not shrink included) takes the lower bound, as a small positive order does;
        # faster than order 20 takes the upper one. The ratio d1/d2 rises with the
        # order, so its value at the bracket's lower end decides (the value at order 0,
        # ln(h1/h2)/ln(h2/h3), sent orders in (0, 1e-3) of uneven levels to the upper
        # bound: a jump in the extrapolation, and an error estimate 3 x too small)
        h1, h2, h3 = h[-3:]
        at_lower_end = (h1 ** 1e-3 - h2 ** 1e-3) / (h2 ** 1e-3 - h3 ** 1e-3)
        pu = order_bounds[0] if d1 / d2 <= at_lower_end else order_bounds[1]
    else:
        pu = p if order_bounds is None else min(max(p, order_bounds[0]), order_bounds[1])
    ext = v[-1] + d2 / (q ** pu - 1.0)
    return RefinementStudy(h, v, p, ext, abs(ext - v[-1]), order_used=pu)
