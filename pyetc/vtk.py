"""Legacy-VTK point files of particle fields, for ParaView (``Point Gaussian`` or glyphs)."""

from __future__ import annotations

import numpy as np

from .atomic import atomic_write


def write_points(path, positions, fields):
    """Write particles as VTK POLYDATA vertices with point scalars.

    Parameters
    ----------
    path : path
    positions : (N, 3) array, m
    fields : dict of name -> (N,) array
        NaN values are written as NaN (ParaView shows them as such).
    """
    pos = np.asarray(positions, float)
    n = pos.shape[0]
    with atomic_write(path) as tmp, open(tmp, "w") as fh:
        fh.write("# vtk DataFile Version 3.0\npyetc particles\nASCII\nDATASET POLYDATA\n")
        fh.write(f"POINTS {n} double\n")
        np.savetxt(fh, pos, fmt="%.10e")
        fh.write(f"VERTICES {n} {2 * n}\n")
        np.savetxt(fh, np.column_stack([np.ones(n, int), np.arange(n)]), fmt="%d")
        fh.write(f"POINT_DATA {n}\n")
        for name, val in fields.items():
            v = np.asarray(val, float).reshape(n)
            fh.write(f"SCALARS {name} double 1\nLOOKUP_TABLE default\n")
            np.savetxt(fh, v, fmt="%.10e")
