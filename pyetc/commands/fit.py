"""``pyetc fit``: fit free parameters of an analytic model to a table of network ETCs.

The table (CSV, one row per packing) is described in docs/parallel-column.md,
section "Fitting"; ``pyetc fit --columns`` lists the columns.
"""

from __future__ import annotations

import os
import sys

from .. import __version__
from ..aggregate import network_suffix, parse_cell, table_units
from ..atomic import refuse_replacing
from ..errors import ConfigError, FitError, with_source
from ..fitting import COLUMNS, MODELS, fit_table, read_results_csv
from ._options import POSITIVE, parse_assignments
from .predict import write_json

NAME = "fit"
HELP = "fit model parameters (e.g. contact factor, pair factors) to network ETCs in a CSV"


def add_arguments(p):
    p.add_argument("results", nargs="?", help="results CSV (one row per packing)")
    p.add_argument("--model", choices=MODELS, default="parallel-column",
                   help="model whose parameters are fitted (docs/parallel-column.md, Fitting)")
    p.add_argument("--free", default="c",
                   help="comma-separated free parameters: c, z_scale, f_<a>_<b> "
                        "(parallel-column); sphericity; shape_factor (default c)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="hold a parameter fixed at a value")
    p.add_argument("--initial", action="append", default=[], metavar="NAME=VALUE",
                   help="starting value of a free parameter")
    p.add_argument("--contact", choices=("hertz", "lens"), default="hertz",
                   help="contact model setting the default c (1 hertz, 2 lens)")
    p.add_argument("--conductive", default=None,
                   help="material that conductive_fraction and size_ratio refer to "
                        "(default: first k_<m> column)")
    p.add_argument("--threshold", type=POSITIVE, default=3.0,
                   help="flag points with |residual|/sigma above this (default 3)")
    p.add_argument("--target", default="k_eff",
                   help="column holding the network ETC to fit (default k_eff; e.g. k_eff_solid "
                        "for a solid-only network variant)")
    p.add_argument("--where", action="append", default=[], metavar="COLUMN=VALUE",
                   help="fit only the rows whose COLUMN holds VALUE (repeat for several; "
                        "the pipeline fits study=main, not the convergence study's rows)")
    p.add_argument("--columns", action="store_true", help="list the CSV columns and exit")
    p.add_argument("-o", "--output", help="write the fit as JSON (atomically)")
    p.add_argument("--record-failure", action="store_true",
                   help="when the data cannot be fitted (too few usable rows, no convergence), "
                        "write OUTPUT with status 'failed' and the reason, and exit 0 (the "
                        "pipeline's report then shows why); bad options and tables still fail")


def select_rows(rows, where, source):
    """The rows whose columns hold the values of ``where`` (``COLUMN=VALUE`` texts).

    Values compare as the table reads them: numbers as numbers (``particles_requested=300``
    matches 300.0), text as text.
    """
    for item in where:
        col, sep, text = item.partition("=")
        col = col.strip()
        if not sep or not col:
            raise ConfigError("expected COLUMN=VALUE", field="where", value=item)
        if col not in rows[0]:
            raise ConfigError("no such column in the results table", source=source,
                              field="where", value=col)
        want = parse_cell(col, text.strip())
        rows = [r for r in rows if r[col] == want]
        if not rows:
            raise ConfigError("no row of the results table matches", source=source,
                              field="where", value=item)
    return rows


def error_column(target):
    """The column holding the standard errors of ``target``: ``k_eff_err<suffix>`` for
    ``k_eff<suffix>``, ``k_planes_err<suffix>`` for ``k_planes<suffix>``, none for other
    columns (``k_eff_err`` is the main network's flux result's error, not another's)."""
    for prefix in ("k_eff", "k_planes"):
        if target == prefix or target.startswith(prefix + "_"):
            return prefix + "_err" + network_suffix(target)
    return None


def run(args):
    if args.columns:
        for k, v in COLUMNS.items():
            print(f"{k:22s} {v}")
        return 0
    if not args.results:
        raise ConfigError("give the results CSV", field="results")
    if args.output:
        refuse_replacing(args.output, {args.results: "the results table"})
    table = read_results_csv(args.results)
    rows = select_rows(table, args.where, args.results)
    # the selected rows' numbers in the file, for messages (--where drops rows)
    number = {id(r): n for n, r in enumerate(table, 1)}
    row_numbers = [number[id(r)] for r in rows]
    # "" for the main network, "_<variant>" for a variant's column k_eff_<variant> or
    # k_planes_<variant>: the suffix names the network (its unit, law and fluid)
    suffix = network_suffix(args.target)
    if args.target != "k_eff":
        if args.target not in rows[0]:
            raise ConfigError("no such column in the results table", source=args.results,
                              field="target", value=args.target)
        # the models fit column k_eff: point it at the chosen network result, at its
        # standard errors if the table has them (else none: relative residuals, as for
        # a table without k_eff_err; the main network's errors would weight the fit
        # with another quantity's scale) and at that network's fluid (k_fluid_<variant>
        # of a pipeline table)
        fluid = "k_fluid" + suffix
        err = error_column(args.target)
        rows = [{**{k: v for k, v in r.items() if k != "k_eff_err"}, "k_eff": r[args.target],
                 **({"k_eff_err": r[err]} if err in r else {}),
                 **({"k_fluid": r[fluid]} if fluid in r else {})} for r in rows]
    free = [f for f in args.free.split(",") if f.strip()]
    units = table_units(rows, args.target)
    if len(units) > 1:
        raise ConfigError(f"the rows mix units {units}; fit one law at a time",
                          source=args.results, field="units" + suffix, value=units[0])
    units = units[0]
    settings = {"target": args.target, "where": list(args.where), "free": free,
                "contact": args.contact, "conductive": args.conductive,
                "threshold": args.threshold, "units": units}
    try:
        res = fit_table(rows, args.model, free, fixed=parse_assignments(args.set, "set"),
                        initial=parse_assignments(args.initial, "initial"), contact=args.contact,
                        conductive=args.conductive, threshold=args.threshold,
                        row_numbers=row_numbers)
    except ConfigError as exc:
        raise with_source(exc, args.results) from None
    except FitError as exc:
        if not (args.record_failure and args.output):
            # the fit of this table failed: say which table
            raise with_source(exc, args.results) from None
        # the data, not the request, defeat the fit (an electrical sweep mostly below its
        # threshold leaves one row with k_eff > 0): say so in the output
        print(f"# {args.results}: model {args.model}: the fit failed: {exc}",
              file=sys.stderr)
        write_json(args.output, {"status": "failed", "error": str(exc), "model": args.model,
                                 "results": os.path.abspath(args.results), "settings": settings,
                                 "pyetc_version": __version__})
        return 0
    print(f"# {args.results}: model {res.model}, {len(res.observed)} points, dof {res.dof}")
    for nm, v in res.params.items():
        if nm in res.at_bound:
            side, b = res.at_bound[nm]
            print(f"  {nm:16s} {v:.6g} on its {side} bound {b:g}: the data push it beyond "
                  f"its range; not an estimate (no standard error)")
        else:
            print(f"  {nm:16s} {v:.6g} +/- {res.stderr[nm]:.2g}")
    for nm, v in res.fixed.items():
        print(f"  {nm:16s} {v:.6g} (fixed)")
    print(f"  R^2 {res.r2:.5f}   rms residual {res.rms:.4g} {units}")
    for lab, why in res.skipped:
        print(f"  skipped {lab}: {why}")
    nflag = int(res.flagged.sum())
    print(f"  {nflag} point(s) beyond {res.threshold:g} sigma" + (":" if nflag else ""))
    for lab, o, p_, z, f in zip(res.labels, res.observed, res.predicted, res.standardized,
                                res.flagged):
        if f:
            print(f"    {lab}: observed {o:.4g}, model {p_:.4g} ({z:+.1f} sigma)")
    if args.output:
        out = {"status": "ok", **res.to_dict()}
        out["results"] = os.path.abspath(args.results)
        # what was fitted to what: the column, the contact model behind the default c
        # and the material the fractions refer to
        out["settings"] = settings
        # the network and packings behind the fitted column, as the table records
        # them (radius, epsilon and chi columns describe the main network only)
        cols = [("law", "law" + suffix), ("k_fluid", "k_fluid"), ("engine", "engine"),
                ("engine_version", "engine_version"), ("template_hash", "template_hash")]
        if not suffix:
            cols += [("radius", "radius"), ("epsilon", "epsilon"), ("chi", "chi")]
        out["network"] = {key: sorted({str(r[col]) for r in rows if r.get(col) not in (None, "")})
                          for key, col in cols}
        out["pyetc_version"] = __version__
        write_json(args.output, out)
    return 0
