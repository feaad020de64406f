"""``pyetc convergence``: speed against error of the solvers on one packing.

Each solver is run at each tolerance on the same network; the error is the
relative deviation of k_eff from a reference solve (direct factorisation with
refinement, or AMG at rtol 1e-13 above the direct limit).  This is the
"speed against error" table of the report and of docs/benchmarks.md.
"""

from __future__ import annotations

import os
import time

from .. import __version__
from ..errors import ConfigError, PackingError, SolverError, with_source
from ..laws import split_law_params
from ..etc import BAND, measure
from ..network import build_network
from ..atomic import refuse_replacing, write_json
from ..packing import read_packing
from ..solvers import DIRECT_LIMIT, METHODS, check_rtol
from ._options import parse_assignments
from .etc import add_network_arguments, check_band, packing_provenance

NAME = "convergence"
HELP = "time each solver at several tolerances on one packing against a reference k_eff"


def add_arguments(p):
    add_network_arguments(p)
    p.add_argument("-o", "--output", help="write the study as JSON (atomically)")
    p.add_argument("--solvers", default="direct,amg,jacobi,gauss-seidel",
                   help="comma-separated solver names")
    p.add_argument("--rtols", default="1e-4,1e-6,1e-8,1e-10", help="comma-separated residual tolerances")
    p.add_argument("--ktols", default="1e-4,1e-6,1e-8",
                   help="comma-separated flux-balance tolerances tried with each CG solver (walls; "
                        "'' for none), each with a residual tolerance of 1e-12 so that the flux "
                        "test stops the solve")


def study(packing, net, *, solvers, rtols, ktols=(), boundary="walls", axis="z", band=BAND):
    """Rows of (solver, rtol, ktol, time, k_eff, relative error) for one network."""
    ref_method = "direct" if net.n <= 4 * DIRECT_LIMIT else "amg"
    walls = {"band": band} if boundary == "walls" else {}
    ref = measure(packing, net, boundary=boundary, axis=axis, method=ref_method, rtol=1e-13,
                  **walls)
    rows = []
    settings = []
    for solver in solvers:
        if solver == "direct":
            settings.append((solver, 0.0, 0.0))
            continue
        settings += [(solver, rtol, 0.0) for rtol in rtols]
        if boundary == "walls" and solver != "gauss-seidel":
            settings += [(solver, 1e-12, ktol) for ktol in ktols]
    for solver, rtol, ktol in settings:
        t0 = time.perf_counter()
        try:
            # the error against the reference is what the study measures: no balance check
            r = measure(packing, net, boundary=boundary, axis=axis, method=solver,
                        rtol=1e-10 if solver == "direct" else rtol, ktol=ktol or None,
                        check_balance=False, **walls)
            err = abs(r.k_eff - ref.k_eff) / abs(ref.k_eff) if ref.k_eff else abs(r.k_eff)
            row = {"solver": solver, "rtol": rtol, "ktol": ktol, "time": time.perf_counter() - t0,
                   "k_eff": r.k_eff, "rel_error": err, "iterations": r.iterations,
                   "residual": r.residual, "flux_balance": r.flux_balance, "failed": ""}
        except SolverError as exc:
            row = {"solver": solver, "rtol": rtol, "ktol": ktol,
                   "time": time.perf_counter() - t0, "k_eff": float("nan"),
                   "rel_error": float("nan"), "iterations": -1, "residual": float("nan"),
                   "flux_balance": float("nan"), "failed": str(exc)}
        rows.append(row)
    return {"reference": {"solver": ref_method, "rtol": 1e-13, "k_eff": ref.k_eff},
            "n_particles": packing.n_particles, "n_edges": net.n_edges, "rows": rows}


def _list(text, field, convert=str, choices=None, allow_empty=False):
    """A comma-separated option as a list; a bad item is a ConfigError naming the option."""
    items = [t.strip() for t in text.split(",") if t.strip()]
    out = []
    for t in items:
        try:
            v = convert(t)
        except ValueError:
            raise ConfigError("not a number", field=field, value=t) from None
        if choices is not None and v not in choices:
            raise ConfigError(f"choose from {list(choices)}", field=field, value=t)
        out.append(v)
    if not out and not allow_empty:
        raise ConfigError("give at least one comma-separated value", field=field, value=text)
    return out


def run(args):
    solvers = _list(args.solvers, "solvers", choices=METHODS)
    rtols = _list(args.rtols, "rtols", float)
    ktols = _list(args.ktols, "ktols", float, allow_empty=True)
    # before any solve: 0 ran as 1e-10 under the label "rtol 0", and a tolerance below
    # RTOL_MIN was refused only after the reference solve
    for v in rtols:
        check_rtol(v, field="rtols")
    for v in ktols:
        if not 0 < v < 1:
            raise ConfigError("each tolerance must lie in (0, 1)", field="ktols", value=v)
    band = check_band(args)
    if args.output:
        # before any work: the study's JSON replaced the packing it was made from
        refuse_replacing(args.output, {args.packing: "the input packing"})
    epsilon, chi = split_law_params(parse_assignments(args.param, "param"))
    conductivity = parse_assignments(args.conductivity, "conductivity")
    packing = read_packing(args.packing)
    try:
        t0 = time.perf_counter()
        net = build_network(packing, args.law, radius=args.radius, epsilon=epsilon,
                            chi=chi or None, fluid_conductivity=args.fluid_conductivity,
                            conductivity=conductivity)
        t_net = time.perf_counter() - t0
        out = study(packing, net, solvers=solvers, rtols=rtols, ktols=ktols,
                    boundary=args.boundary, axis=args.axis, band=band)
    except (ConfigError, PackingError, SolverError) as exc:
        # name the packing, as pyetc etc does (the network and the study do not know it)
        raise with_source(exc, args.packing) from None
    out["network_time"] = t_net
    out["boundary"], out["axis"] = args.boundary, args.axis
    out["band"] = band if args.boundary == "walls" else None
    out["packing_file"] = os.path.abspath(args.packing)
    out["network"] = net.params
    out["provenance"] = packing_provenance(packing)
    out["provenance"]["convergence_pyetc_version"] = __version__
    for row in out["rows"]:
        print(f"{row['solver']:>13} rtol {row['rtol']:<8g} ktol {row['ktol']:<8g} {row['time']:8.4f} s  "
              f"k_eff {row['k_eff']:.10g}  error {row['rel_error']:.2e} {row['failed']}")
    if args.output:
        write_json(args.output, out)
    return 0
