"""``pyetc validate``: continuum reference (FEM / voxel FV) vs the network laws.

Examples::

    pyetc validate chain --ratios 0.01 0.05 0.1 0.2 0.5 --level fine -o chain.json
    pyetc validate pair --ratios 0.02 0.05 0.2 --radii 1 4 --conductivities 1.1 0.25
    pyetc validate lattice fcc --ratios 0.2 0.3 --level coarse
    pyetc validate random --packing packing.h5 --level fine -o random.json
    pyetc validate random --packing tests/data/fem/rubber40.h5 --levels 40 80 160 -o dem.json

Each case prints one line per model with its relative error against the
continuum reference (Richardson-extrapolated; its estimated discretisation
error is printed with it).  See docs/validation.md.
"""

from __future__ import annotations

import argparse
import math
import os

from .. import __version__
from ..atomic import refuse_replacing, write_json
from ..errors import ConfigError, ModelError, with_source
from .etc import packing_provenance

NAME = "validate"
HELP = "compare the network laws with a continuum (FEM / voxel) reference"
DESCRIPTION = __doc__


def add_arguments(parser):
    sub = parser.add_subparsers(dest="case", required=True, metavar="CASE")
    common = []
    p = sub.add_parser("chain", help="periodic chain of two overlapping spheres (axisymmetric FEM)")
    p.add_argument("--ratios", type=float, nargs="+", default=[0.01, 0.05, 0.1, 0.2, 0.5],
                   metavar="A_OVER_R", help="contact radius over sphere radius (default: %(default)s)")
    common.append(p)
    p = sub.add_parser("pair", help="two different spheres sharing a contact disc "
                                    "(axisymmetric FEM, alternating chain)")
    p.add_argument("--ratios", type=float, nargs="+", default=[0.01, 0.05, 0.1, 0.2],
                   metavar="A_OVER_R", help="contact radius over the smaller sphere radius "
                                            "(default: %(default)s)")
    p.add_argument("--radii", type=float, nargs=2, default=[1.0, 4.0], metavar=("R_A", "R_B"),
                   help="sphere radii, m (default: %(default)s, the size ratio R_D 4)")
    p.add_argument("--conductivities", type=float, nargs=2, default=[1.1, 0.25],
                   metavar=("K_A", "K_B"),
                   help="sphere conductivities, W/(m K) (default: %(default)s, about the "
                        "glass bead (1.124) and the rubber of Lee et al. Table 3)")
    common.append(p)
    p = sub.add_parser("lattice", help="SC / BCC / FCC lattice (voxel FV on 1/8 of the cell)")
    p.add_argument("kind", choices=["sc", "bcc", "fcc", "chain"])
    p.add_argument("--ratios", type=float, nargs="+", default=[0.3], metavar="A_OVER_R",
                   help="nearest-neighbour lens radius over sphere radius (default: %(default)s)")
    common.append(p)
    p = sub.add_parser("random", help="periodic random packing (voxel FV)")
    p.add_argument("--packing", help="periodic pyetc packing HDF5 file (each material's conductivity is used); "
                                     "default: a generated 30-sphere soft-sphere packing")
    p.add_argument("--seed", type=int, default=1, help="seed of the generated packing (default: 1)")
    p.add_argument("--levels", type=int, nargs="+", metavar="N",
                   help="cells along z of each refinement level, at least three (overrides "
                        "--level; small DEM contacts need finer grids than the presets)")
    p.add_argument("--no-chi-fit", action="store_true",
                   help="skip the fit of the Yun-Evans chi to the reference")
    p.add_argument("--cut-bridges", action=argparse.BooleanOptionalAction, default=True,
                   help="cut out voxel cells that join two spheres across a pore "
                        "(docs/validation.md, Known biases of the voxel reference); "
                        "--no-cut-bridges gives the uncut scheme (default: cut)")
    common.append(p)
    for p in common:
        p.add_argument("--level", choices=["coarse", "fine"], default="coarse",
                       help="refinement levels of the study (default: %(default)s)")
        p.add_argument("-o", "--output", help="write the full records (JSON) to this file")


def _print(rec):
    s = rec["study"]
    order = "n/a" if s["order"] is None else f"{s['order']:.2f}"
    label = rec["case"] + (f" a/r={rec['a_over_r']:g}" if "a_over_r" in rec else "")
    if rec["case"] == "pair":
        label += (f" (r_B/r_A={rec['size_ratio']:g}, k_A={rec['conductivities'][0]:g}, "
                  f"k_B={rec['conductivities'][1]:g}; a over the smaller radius)")
    print(f"{label}: reference {rec['quantity']} = {rec['reference']:.6g} "
          f"(est. discretisation error {100 * s['relative_error_estimate']:.2g} %, "
          f"observed order {order}, {rec['wall_time_reference']:.1f} s)")
    times = rec.get("law_times", {})
    free = {row["model"]: row["rel_error"] for row in rec.get("rows_free_order", [])}
    if free:
        print(f"    (second column: against {rec['reference_free_order']:.6g}, the Richardson value "
              f"with the observed order {rec['observed_order']:.2f} unclamped)")
    for row in rec["rows"]:
        t = times.get(row["model"])
        ts = "" if t is None else f"  {1e3 * t:8.1f} ms"
        fs = f"  {100 * free[row['model']]:+7.2f} %" if row["model"] in free else ""
        print(f"    {row['model']:<26s} {row['value']:.6g}  {100 * row['rel_error']:+7.2f} %{fs}{ts}")
    if rec.get("chi_fit") is not None:
        print(f"    Yun-Evans chi matching the reference: {rec['chi_fit']:.3f}")
    if rec.get("chi_fit_free_order") is not None:
        print(f"    Yun-Evans chi matching the observed-order value: {rec['chi_fit_free_order']:.3f}")


def _check_ratios(args):
    """Refuse any --ratios value the case cannot take, naming it, before any solve.

    A study of several ratios stopped at the first bad one after solving the ones
    before it (minutes at --level fine), with a message naming neither.
    """
    from ..fem import axisym, lattice

    if args.case == "pair":
        for name, values in (("--radii", args.radii), ("--conductivities", args.conductivities)):
            if not all(math.isfinite(v) and v > 0 for v in values):
                raise ConfigError(f"{name} must be two positive numbers", field=name,
                                  value=values)
    for ar in args.ratios:
        try:
            if not (math.isfinite(ar) and 0.0 < ar < 1.0):
                raise ModelError("a/r must lie in (0, 1)")
            if args.case == "pair":
                axisym.check_pair(ar * min(args.radii), args.radii, args.conductivities)
            elif args.case == "lattice":
                lattice.lattice_geometry(args.kind, ar)
        except ModelError as exc:
            raise ConfigError(str(exc), field="--ratios", value=ar) from None


def run(args):
    from ..fem import study

    records = []
    if args.case in ("chain", "pair", "lattice"):
        _check_ratios(args)             # every one before the first solve
    if args.case == "chain":
        for ar in args.ratios:
            records.append(study.chain_case(ar, level=args.level))
            _print(records[-1])
    elif args.case == "pair":
        for ar in args.ratios:
            records.append(study.pair_case(ar, radii=tuple(args.radii),
                                           conductivities=tuple(args.conductivities),
                                           level=args.level))
            _print(records[-1])
    elif args.case == "lattice":
        for ar in args.ratios:
            records.append(study.lattice_case(args.kind, ar, level=args.level))
            _print(records[-1])
    else:
        packing = None
        if args.packing and args.output:
            refuse_replacing(args.output, {args.packing: "the input packing"})
        if args.packing:
            from ..packing import read_packing
            packing = read_packing(args.packing)
        if args.levels is not None and (len(args.levels) < 3 or args.levels[0] < 4 or any(
                b <= a for a, b in zip(args.levels, args.levels[1:]))):
            # three levels give the observed order the extrapolation needs
            raise ConfigError("--levels needs at least three increasing cell counts, the "
                              "first at least 4", field="--levels", value=args.levels)
        try:
            records.append(study.random_case(packing, level=args.level, levels=args.levels,
                                             seed=args.seed, fit_chi=not args.no_chi_fit,
                                             cut_bridges=args.cut_bridges))
        except (ModelError, ConfigError) as exc:
            if not args.packing:
                raise
            raise with_source(exc, args.packing) from None
        _print(records[-1])
    if args.output:
        # what made each record, as the other commands' outputs say it
        skip = {"case", "output", "command", "verbose"}
        if getattr(args, "packing", None):
            skip.add("seed")                 # for the generated packing only
        if getattr(args, "levels", None) is not None:
            skip.add("level")                # the levels replace it
        prov = {"pyetc_version": __version__, "command": "validate " + args.case,
                "options": {k: v for k, v in vars(args).items()
                            if k not in skip and not k.startswith("_")}}
        if getattr(args, "packing", None):
            prov["packing_file"] = os.path.abspath(args.packing)
            # what made the packing, as the other commands copy it
            prov["packing"] = packing_provenance(packing)
        write_json(args.output, [{**r, "provenance": prov} for r in records])
    return 0
