"""Argument checks shared by the continuum references (not a public module)."""

from __future__ import annotations

import math

from ..errors import ModelError


def require_positive(**values):
    """Refuse any value that is not a finite number > 0, naming it (ModelError).

    Called before a mesh or grid is built: gmsh aborts the whole process on an
    infinite size and raises bare exceptions on 0.
    """
    for name, v in values.items():
        try:
            ok = math.isfinite(float(v)) and float(v) > 0
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise ModelError(f"{name} must be a finite number > 0, got {v!r}")
