"""``pyetc etc``: build the conductance network of a packing, solve it, report k_eff."""

from __future__ import annotations

import os
import time

import numpy as np

from .. import __version__
from ..etc import BAND, measure
from ..errors import ConfigError, PackingError, SolverError, with_source
from ..laws import AIR_CONDUCTIVITY, LAWS, RADIUS_CHOICES, split_law_params
from ..metrics import packing_metrics
from ..network import build_network
from ..atomic import atomic_writes, json_text, refuse_replacing, same_file
from ..packing import read_packing
from ..solvers import METHODS
from ._options import add_conductive_argument, parse_assignments

NAME = "etc"
HELP = "effective thermal conductivity of a packing by a conductance network"

#: packing attributes copied into every result (provenance)
PROVENANCE_KEYS = ("engine", "engine_version", "template_hash", "seed", "scene_name",
                   "scene_digest", "size_ratio", "conductive_material", "conductive_fraction",
                   "pyetc_version")


def packing_provenance(packing):
    """What made ``packing`` (the :data:`PROVENANCE_KEYS` it records), for a result's
    ``provenance``."""
    return {k: packing.attrs[k] for k in PROVENANCE_KEYS if k in packing.attrs}


def add_network_arguments(p):
    """The packing and the network's options (law, radius, conductivities, boundary)."""
    p.add_argument("packing", help="packing HDF5 file")
    p.add_argument("--law", default="yun-evans", choices=sorted(LAWS),
                   help="pair conductance law (docs/network.md N4-N9)")
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                   help="law parameter: epsilon=0.5, chi=0.8 (all pairs), chi.glass-rubber=0.5; "
                        "epsilon is the effective zone of the near contacts (yun-evans) and of "
                        "the metrics' zone coordination, for every law (a law without near "
                        "contacts records the network's epsilon as 0)")
    p.add_argument("--radius", choices=RADIUS_CHOICES, default=None,
                   help="contact radius: hertz (sqrt(R* delta)), lens (geometric), engine (reported "
                        "area); default per law: lens for liggghts, hertz for the others")
    p.add_argument("--fluid-conductivity", type=float, default=None,
                   help="interstitial fluid conductivity, W/(m K); 0 for vacuum (yun-evans only; "
                        f"default air {AIR_CONDUCTIVITY:g})")
    p.add_argument("--conductivity", action="append", default=[], metavar="MATERIAL=K",
                   help="override a material conductivity, e.g. rubber=0 (adiabatic)")
    p.add_argument("--boundary", choices=("walls", "periodic"), default="walls",
                   help="hot and cold boundary sets along --axis, or the periodic cell's tensor")
    p.add_argument("--axis", choices=("x", "y", "z"), default="z", help="heat-flow axis (walls)")
    p.add_argument("--band", type=float, default=None, metavar="RADII",
                   help="walls only: hold the particles whose centre lies within RADII own radii "
                        f"of a boundary face (default {BAND:g}: those the face cuts or touches; "
                        "docs/network.md, M0)")


def check_band(args):
    """The walls' band of ``--band`` (:data:`pyetc.etc.BAND` when not given); refuse one a
    periodic cell cannot use or that selects nothing, before any work (afterwards the
    error named the packing as the culprit)."""
    if args.band is not None and args.boundary == "periodic":
        raise ConfigError("--band is for walls (it picks the particles held at the boundary "
                          "temperatures); a periodic cell has no boundary", field="band",
                          value=args.band)
    if args.band is not None and not (np.isfinite(args.band) and args.band > 0):
        raise ConfigError("the boundary band must be a positive number of radii", field="band",
                          value=args.band)
    return BAND if args.band is None else args.band


def add_arguments(p):
    add_network_arguments(p)
    p.add_argument("--solver", choices=METHODS, default="auto",
                   help="sparse solver (docs/network.md, Solvers)")
    p.add_argument("--rtol", type=float, default=1e-10, help="iterative solver residual tolerance")
    p.add_argument("--ktol", type=float, default=None,
                   help="walls only: stop a CG solver (amg, amg-sa, jacobi) once inlet and outlet "
                        "heat flows agree to this relative tolerance (k_eff then within a few ktol, "
                        "temperatures and k_planes less accurate: --solver direct for them; 0 to "
                        "disable; default 1e-8); direct solves exactly, gauss-seidel stops on --rtol")
    add_conductive_argument(p)
    p.add_argument("-o", "--output", help="result JSON (arrays go to the companion .h5)")
    p.add_argument("--vtk", help="write particle temperatures as a VTK point file (periodic: "
                   "the field of a unit mean gradient along --axis)")


def compute(packing, *, law="yun-evans", params=None, radius=None, fluid_conductivity=None,
            conductivity=None, boundary="walls", axis="z", solver="auto", rtol=1e-10, ktol=1e-8,
            conductive=None, band=BAND):
    """Network + solve + metrics for one packing; returns (result, network, summary dict)."""
    epsilon, chi = split_law_params(params)
    t0 = time.perf_counter()
    net = build_network(packing, law, radius=radius, epsilon=epsilon, chi=chi or None,
                        fluid_conductivity=fluid_conductivity, conductivity=conductivity)
    t_net = time.perf_counter() - t0
    res = measure(packing, net, boundary=boundary, axis=axis, method=solver, rtol=rtol,
                  ktol=ktol or None, **({"band": band} if boundary == "walls" else {}))
    res.times["network"] = t_net
    summary = res.summary()
    summary["network"] = net.params
    # of k_eff, k_planes and the tensor: S/m for the electrical law
    summary["units"] = net.params["units"]
    # a periodic cell has no inlet and outlet flows to compare: no ktol was used
    summary["solver_settings"] = {"solver": solver, "rtol": rtol,
                                  "ktol": (ktol or 0.0) if boundary == "walls" else None}
    summary["metrics"] = packing_metrics(packing, epsilon=epsilon, conductive=conductive,
                                         axis=axis, band=band)
    summary["provenance"] = packing_provenance(packing)
    summary["provenance"]["etc_pyetc_version"] = __version__
    return res, net, summary


def result_paths(path, packing_path=None):
    """RESULT.json and its companion RESULT.h5; refuse names that would overwrite an input.

    ``-o res.h5`` would write the arrays and then the JSON under one name, and
    ``-o PACKING.json`` would replace the packing being read with the arrays.
    """
    base, ext = os.path.splitext(path)
    if ext.lower() != ".json":
        raise ConfigError("the result is a JSON file (its arrays go to a companion .h5 beside it); "
                          "name it RESULT.json", field="output", value=path)
    h5path = base + ".h5"
    if packing_path and same_file(h5path, packing_path):
        raise ConfigError(f"the result's companion arrays file {h5path} would overwrite the input "
                          "packing; choose another output name", field="output", value=path)
    if packing_path:
        refuse_replacing(path, {packing_path: "the input packing"})
    return path, h5path


def write_result(path, summary, res):
    """Write RESULT.json and its companion RESULT.h5 (arrays): both or neither (atomically)."""
    path, h5path = result_paths(path)
    # the JSON, which names the arrays file, is renamed last
    with atomic_writes([h5path, path]) as (h5_tmp, json_tmp):
        _write_result_files(json_tmp, h5_tmp, os.path.basename(h5path), summary, res)


def _write_result_files(json_tmp, h5_tmp, h5name, summary, res):
    """The result JSON and arrays under temporary names (:func:`pyetc.atomic.atomic_writes`)."""
    import h5py

    summary = dict(summary)
    summary["arrays"] = h5name
    unit = summary.get("units", "W/(m K)")
    with h5py.File(h5_tmp, "w") as f:
        f.attrs["k_eff"] = res.k_eff
        f.attrs["k_planes"] = res.k_planes
        f.attrs["units"] = unit
        f.attrs["summary"] = json_text(summary)
        # a potential: V for the electrical law; for heat, walls held at t_hot / t_cold in
        # degC (the command's 5 / 1), a periodic field in K per unit gradient
        potential = "V" if unit == "S/m" else ("degC" if res.boundary == "walls" else "K")
        meaning = ("node values with the hot and cold boundary sets held fixed"
                   if res.boundary == "walls" else
                   "node values for a unit mean gradient (1 K/m or 1 V/m) along x, y, z (columns), "
                   "the mean field included")
        for name, arr, u, what in (("temperature", res.temperatures, potential, meaning),
                                   ("plane_position", res.plane_positions, "m", ""),
                                   ("plane_conductivity", res.plane_conductivity, unit, ""),
                                   ("tensor", res.tensor, unit, "")):
            if arr is not None:
                ds = f.create_dataset(name, data=np.asarray(arr, float))
                ds.attrs["units"] = u
                if what:
                    ds.attrs["description"] = what
    with open(json_tmp, "w") as fh:
        fh.write(json_text(summary, indent=2) + "\n")  # as write_json writes it


def run(args):
    cond = parse_assignments(args.conductivity, "conductivity")
    params = parse_assignments(args.param, "param")
    if args.output:
        result_paths(args.output, args.packing)      # before any work: refuse a bad name
    if args.vtk:
        # the VTK file may replace neither the packing nor the result's own two files
        taken = [(args.packing, "the input packing")]
        if args.output:
            json_path, h5path = result_paths(args.output)
            taken += [(json_path, "the result JSON"), (h5path, "the result's arrays file")]
        # through links too: a symbolic link to the packing as its name got past a
        # comparison of absolute paths
        for path, what in taken:
            if same_file(args.vtk, path):
                raise ConfigError(f"the VTK file would overwrite {what}; choose another name",
                                  field="vtk", value=args.vtk)
    if args.ktol is not None and args.boundary == "periodic":
        # recorded and silently unused otherwise: a periodic solve stops on its residual
        raise ConfigError("--ktol is for walls (it compares inlet and outlet heat flows, which "
                          "a periodic cell has not); a periodic solve stops on --rtol",
                          field="ktol", value=args.ktol)
    band = check_band(args)
    packing = read_packing(args.packing)
    try:
        res, net, summary = compute(packing, law=args.law, params=params, radius=args.radius,
                                    fluid_conductivity=args.fluid_conductivity, conductivity=cond,
                                    boundary=args.boundary, axis=args.axis, solver=args.solver,
                                    rtol=args.rtol, ktol=1e-8 if args.ktol is None else args.ktol,
                                    conductive=args.conductive, band=band)
    except (ConfigError, PackingError, SolverError) as exc:
        raise with_source(exc, args.packing) from None
    summary["packing_file"] = os.path.abspath(args.packing)
    if args.vtk:
        from ..vtk import write_points

        T = (res.temperatures if res.temperatures.ndim == 1
             else res.temperatures[:, "xyz".index(args.axis)])
        # which field the VTK file holds: a periodic result has one per gradient
        summary["vtk"] = {"file": os.path.abspath(args.vtk), "field": "temperature",
                          "gradient_axis": args.axis if res.temperatures.ndim == 2 else None}
        # the VTK file and the result files take their names together (a failure of any
        # leaves all as they were), the JSON, which names the arrays file, last
        json_path, h5path = result_paths(args.output) if args.output else (None, None)
        paths = [args.vtk] + ([h5path, json_path] if args.output else [])
        with atomic_writes(paths) as tmps:
            write_points(tmps[0], packing.positions, {"temperature": T, "radius": packing.radii,
                                                      "material": packing.material})
            if args.output:
                _write_result_files(tmps[2], tmps[1], os.path.basename(h5path), summary, res)
    elif args.output:
        write_result(args.output, summary, res)
    unit = summary["units"]
    line = f"k_eff = {res.k_eff:.6g} {unit}"
    if args.boundary == "walls":
        line += f"  (planes: {res.k_planes:.6g}; flux balance {res.flux_balance:.1e})"
    else:
        line += "  tensor diag " + " ".join(f"{v:.6g}" for v in np.diag(res.tensor))
    line += f"; {res.n_spanning} of {res.n_nodes} particles conduct"
    # with nothing conducting no system was solved ("solver , residual nan" before)
    if res.solver:
        line += f"; solver {res.solver}, residual {res.residual:.1e}"
    print(line)
    if res.note:
        print("note:", res.note)
    return 0
