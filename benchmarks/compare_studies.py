"""Compare two runs of the size-ratio study packing by packing.

Usage (from the repository root; each argument is a checkout that ran
``snakemake --configfile workflows/config/lee2015.yaml``)::

    .venv/bin/python benchmarks/compare_studies.py REFERENCE_CHECKOUT OTHER_CHECKOUT

For every class (case x fraction) of the 3000-particle study packings it prints the
mean steps of both runs, the speed-up in steps, the shift of porosity, Z and k_eff
in pooled seed standard deviations, the smallest two-sample t-test p-value of
porosity and Z (:func:`summarize_packing.two_sample_p`), and the mean packing wall
time (the table's ``t_dem``, from the rules' ``benchmark:`` files); then how many
rows agree in every result column, the fitted parallel-column constant of both runs
and how many of the packings each run made took at most 60 s. Used for docs/benchmarks.md, "A longer step at
N 3000" and "The longer step adopted".
"""

from __future__ import annotations

import argparse
import glob
import json
from pathlib import Path

import numpy as np
import pandas as pd

from summarize_packing import lowest_p, pooled_shift, two_sample_p

STUDY = Path("results") / "lee2015"
N_STUDY = 3000


def _shift(ref, other):
    """:func:`summarize_packing.pooled_shift`, 0 where the seeds do not spread."""
    shift = pooled_shift(ref, other)
    return 0.0 if shift is None else shift


def packing_walls(checkout):
    """Wall time (s) of every study packing, from the rules' benchmark files."""
    out = {}
    for f in glob.glob(str(Path(checkout) / STUDY / "benchmarks" / "dem" / f"*N{N_STUDY}*")):
        out[Path(f).stem] = float(Path(f).read_text().splitlines()[1].split()[0])
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("reference", help="checkout with the reference study results")
    ap.add_argument("other", help="checkout with the study results to compare")
    args = ap.parse_args(argv)
    ref = pd.read_csv(Path(args.reference) / STUDY / "table.csv")
    oth = pd.read_csv(Path(args.other) / STUDY / "table.csv")
    m = ref.merge(oth, on=["sample", "law"], suffixes=("_r", "_o"))
    m = m[m.particles_requested_r == N_STUDY]
    walls_r, walls_o = packing_walls(args.reference), packing_walls(args.other)
    print("| case | F | steps ref / other | speed-up | porosity | Z | k_eff | k_eff % "
          "| lowest p | packing wall ref / other (s) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for (case, frac), g in m.groupby(["case_r", "F_nominal_r"]):
        sr, so = g.steps_r.mean(), g.steps_o.mean()
        # the table's t_dem: a sample sharing another's packing carries that packing's time
        wr, wo = g.t_dem_r.mean(), g.t_dem_o.mean()
        dk = (g.k_eff_o.mean() / g.k_eff_r.mean() - 1.0) * 100.0
        low = lowest_p({q: two_sample_p(g[f"{q}_r"], g[f"{q}_o"]) for q in ("porosity", "z")})
        print(f"| {case} | {frac:.1f} | {sr:.0f} / {so:.0f} | {sr / so:.2f} "
              f"| {_shift(g.porosity_r, g.porosity_o):+.1f} "
              f"| {_shift(g.z_r, g.z_o):+.1f} "
              f"| {_shift(g.k_eff_r, g.k_eff_o):+.1f} | {dk:+.1f} | {low} "
              f"| {wr:.0f} / {wo:.0f} |")
    # every result of both runs, the stage times (and who made the packing) aside
    cols = [c for c in ref.columns if c in oth.columns and c != "packing"
            and not c.startswith("t_")]
    both = ref[cols].merge(oth[cols], on=["sample", "law"], suffixes=("_r", "_o"))
    same = np.ones(len(both), dtype=bool)
    for c in cols:
        if c not in ("sample", "law"):
            a, b = both[f"{c}_r"], both[f"{c}_o"]
            same &= (a == b) | (a.isna() & b.isna())
    print(f"rows identical in every column but the times and `packing`: {int(same.sum())} of "
          f"{len(both)} (reference {len(ref)} rows, other {len(oth)})")
    for name, checkout, walls in (("reference", args.reference, walls_r),
                                  ("other", args.other, walls_o)):
        fit = json.loads((Path(checkout) / STUDY / "fit.json").read_text())
        # standard errors as the fit reports them (null for a parameter on a bound)
        se = fit.get("stderr", {})
        print(f"{name}: fit {fit['params']} (standard error {se}); packings made <= 60 s: "
              f"{sum(w <= 60.0 for w in walls.values())} of {len(walls)}")


if __name__ == "__main__":
    main()
