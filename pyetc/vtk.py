"""Legacy-VTK point files of particle fields, for ParaView (``Point Gaussian`` or glyphs)."""

from __future__ import annotations

import numpy as np

from .atomic import atomic_write


def write_points(path, positions, fields):
    """Write particles as VTK POLYDATA vertices with point data.

    The first field is the active point scalar; the others follow in a FIELD block,
    which every legacy reader loads (VTK's reader loads only the first SCALARS
    section unless told to read them all).  Checked with VTK 9.7.1's
    ``vtkGenericDataObjectReader`` at its defaults: every field is read, NaN as NaN.

    Parameters
    ----------
    path : path
    positions : (N, 3) array, m
    fields : dict of name -> (N,) array
        Names without whitespace.  NaN values are written as ``nan``.
    """
    pos = np.asarray(positions, float)
    n = pos.shape[0]
    items = [(name, np.asarray(val, float).reshape(n)) for name, val in fields.items()]
    for name, _ in items:
        if not name or any(c.isspace() for c in name):
            raise ValueError(f"VTK field name {name!r} must be one word")
    with atomic_write(path) as tmp, open(tmp, "w") as fh:
        fh.write("# vtk DataFile Version 3.0\npyetc particles\nASCII\nDATASET POLYDATA\n")
        fh.write(f"POINTS {n} double\n")
        np.savetxt(fh, pos, fmt="%.10e")
        fh.write(f"VERTICES {n} {2 * n}\n")
        np.savetxt(fh, np.column_stack([np.ones(n, int), np.arange(n)]), fmt="%d")
        if not items:
            return
        fh.write(f"POINT_DATA {n}\n")
        name, v = items[0]
        fh.write(f"SCALARS {name} double 1\nLOOKUP_TABLE default\n")
        np.savetxt(fh, v, fmt="%.10e")
        if len(items) > 1:
            fh.write(f"FIELD FieldData {len(items) - 1}\n")
            for name, v in items[1:]:
                fh.write(f"{name} 1 {n} double\n")
                np.savetxt(fh, v, fmt="%.10e")


def read_points(path):
    """Positions and point fields of a file :func:`write_points` wrote.

    Returns
    -------
    positions : (N, 3) array, m
    fields : dict of name -> (N,) array
    """
    tok = open(path).read().split("\n")
    i = next(k for k, line in enumerate(tok) if line.startswith("POINTS "))
    n = int(tok[i].split()[1])
    pos = np.array(" ".join(tok[i + 1:i + 1 + n]).split(), float).reshape(n, 3)
    fields = {}
    k = i + 1 + n
    while k < len(tok):
        words = tok[k].split()
        if words[:1] == ["SCALARS"]:
            fields[words[1]] = np.array(tok[k + 2:k + 2 + n], float)
            k += 2 + n
        elif words[:1] == ["FIELD"]:
            for _ in range(int(words[2])):
                k += 1
                name = tok[k].split()[0]
                fields[name] = np.array(tok[k + 1:k + 1 + n], float)
                k += n
            k += 1
        else:
            k += 1
    return pos, fields
