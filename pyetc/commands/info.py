"""``pyetc info``: summary and microstructure metrics of a packing file."""

from __future__ import annotations

from ..atomic import json_text
from ..errors import ConfigError, with_source
from ..metrics import packing_metrics
from ..packing import read_packing
from ._options import NON_NEGATIVE, add_conductive_argument

NAME = "info"
HELP = "print a packing's provenance and microstructure metrics (JSON)"


def add_arguments(p):
    p.add_argument("packing", help="packing HDF5 file")
    p.add_argument("--epsilon", type=NON_NEGATIVE, default=0.5,
                   help="effective-zone cutoff for the near-contact coordination (fraction of R_ij)")
    add_conductive_argument(p)


def run(args):
    p = read_packing(args.packing)
    out = {k: v for k, v in p.attrs.items() if k not in ("deck", "scene", "run_info")}
    out["materials"] = {n: m for n, m in p.materials}
    out["stress"] = p.stress.tolist()
    try:
        out["metrics"] = packing_metrics(p, epsilon=args.epsilon, conductive=args.conductive)
    except ConfigError as exc:
        raise with_source(exc, args.packing) from None
    print(json_text(out, indent=2))
    return 0
