"""Tables of packing benchmarks: each lever against a reference, in units of the seed spread.

Reads the raw rows that ``bench_packing_liggghts.py --json`` (JSON lines),
``deck_edits_liggghts.py --json`` (JSON lines; its wall time in the CPU column, the
shipped deck as configuration ``shipped``) and ``bench_packing_yade.py --json`` (a JSON
list) write, groups them by scene class,
N and configuration, and prints markdown: mean ± standard deviation over seeds of
steps, CPU time, porosity, coordination number Z, mean stress P and the network
k_eff (``bob`` in vacuum and ``yun-evans`` in air, periodic cell; for a LIGGGHTS
config that softens a material also both with the contact radii corrected to the
real material, "corr", which equal the uncorrected ones for the others), then for every
configuration other than the reference the shift of the mean of porosity, Z, P and
k_eff divided by the pooled seed standard deviation of the two, sqrt((s_ref^2 +
s^2) / 2), the relative shift of the two k_eff, and the smallest p-value of a
two-sample t test over porosity, Z and P (Student's, equal variances: the pooled
deviation above) with the quantity it belongs to.  A shift of d pooled deviations is
t = d / sqrt(1/n_ref + 1/n), so the 5 % level is d = 2.27 with 3 seeds each but
d = 1.29 with 6: judge by p, not by d alone.  And with k classes x 3 quantities
compared, about 0.05 x 3k of them fall below p = 0.05 by chance alone.  The same
seed gives both configurations the same initial cloud, so the last column repeats the
test paired by seed (Student's paired t test over the seeds both ran, at least 3).
A configuration that ran other seeds than its reference is named on stderr; ``--seeds``
keeps the given seeds only, so that the two-sample columns compare the same ones.

Usage (from the repository root)::

    .venv/bin/python benchmarks/summarize_packing.py benchmarks/data/lig_A.jsonl --ref ref
    .venv/bin/python benchmarks/summarize_packing.py benchmarks/results-packing-yade.json \\
        --ref tf0.17
"""

from __future__ import annotations

import argparse
import json
import sys
import statistics
from pathlib import Path

from scipy import stats

#: quantities whose shift is judged against the seed spread
STATE = ("porosity", "Z", "P", "k_solid", "k_air", "k_solid_corr", "k_air_corr")
#: k_eff columns, with their relative shift in %
K_KEYS = ("k_solid", "k_air", "k_solid_corr", "k_air_corr")
#: the issue's criterion: these must stay within their replicate spread
CRITERION = ("porosity", "Z", "P")


#: options of a deck edit (benchmarks/deck_edits_liggghts.py) that name its configuration
EDIT_OPTIONS = ("factor", "amplitude", "hold", "trigger", "cycles", "after", "restitution",
                "hold_steps", "at", "rounds", "zero_spin", "no_rotation")


def load(path):
    """Rows as dicts with keys class, N, config, seed and the measured values."""
    text = Path(path).read_text().strip()
    raw = json.loads(text) if text.startswith("[") else [json.loads(ln) for ln in
                                                          text.splitlines() if ln.strip()]
    rows = []
    for r in raw:
        if "edit" in r:  # deck_edits_liggghts.py: wall time only, the edit's options name it
            opts = " ".join(f"{k}={r[k]:g}" for k in EDIT_OPTIONS if k in r)
            row = {"class": r["mixture"], "N": r["n"], "seed": r["seed"],
                   "config": r["edit"] + (f" {opts}" if opts else "")}
            if "error" in r:
                row["error"] = r["error"]
            else:
                row.update(steps=r["steps"], cpu=r["wall"], porosity=r["porosity"], Z=r["Z"],
                           P=r["P"], k_solid=r.get("k_solid"), k_air=r.get("k_air"),
                           k_solid_corr=None, k_air_corr=None)
        elif "mixture" in r:  # LIGGGHTS script
            row = {"class": r["mixture"], "N": r["N"], "config": r["config"], "seed": r["seed"]}
            if "error" in r:
                row["error"] = r["error"]
            else:
                row.update(steps=r["steps"], cpu=r["cpu"], porosity=r["porosity"], Z=r["Z"],
                           P=r["P"], k_solid=r.get("k_solid"), k_air=r.get("k_air"),
                           k_solid_corr=r.get("k_solid_corr"), k_air_corr=r.get("k_air_corr"))
        else:  # YADE script
            row = {"class": f"R{r['R_D']:g}-F{round(100 * r['F'])}", "N": r["N"],
                   "config": r["case"], "seed": r["seed"]}
            if r.get("status") != "ok":
                row["error"] = r.get("status", "failed")
            else:
                row.update(steps=r["steps"], cpu=r["cpu"], porosity=r["porosity"], Z=r["Z"],
                           P=sum(r["stress"]) / 3.0, k_solid=r.get("k_solid"),
                           k_air=r.get("k_air"))
        rows.append(row)
    return rows


def _vals(group, key):
    return [r[key] for r in group if "error" not in r and r.get(key) is not None]


def _ms(vals, digits):
    if not vals:
        return "-"
    if len(vals) == 1:
        return f"{vals[0]:.{digits}f}"
    return f"{statistics.mean(vals):.{digits}f} ± {statistics.stdev(vals):.{digits}f}"


def summarize(rows, ref):
    """Markdown: one table of values, one of shifts against ``ref``."""
    groups = {}
    for r in rows:
        groups.setdefault((r["class"], r["N"], r["config"]), []).append(r)
    digits = {"steps": 0, "cpu": 1, "porosity": 4, "Z": 2, "P": 0, "k_solid": 5, "k_air": 4,
              "k_solid_corr": 5, "k_air_corr": 4}
    out = ["| class | N | config | seeds | steps | CPU (s) | porosity | Z | P (Pa) "
           "| k solid (W/m/K) | k air (W/m/K) | k solid corr | k air corr | failed |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for (cls, n, cfg), g in sorted(groups.items()):
        bad = [r["error"] for r in g if "error" in r]
        out.append("| " + " | ".join(
            [cls, str(n), cfg, ",".join(str(r["seed"]) for r in g)]
            + [_ms(_vals(g, k), digits[k]) for k in digits] + [", ".join(bad) or "-"]) + " |")
    out += ["", f"Shift of the mean against `{ref}` in pooled seed standard deviations, and "
            "of k_eff in %; speed-up = reference steps (CPU) / steps (CPU):", "",
            "| class | N | config | speed-up (steps) | speed-up (CPU) | "
            + " | ".join(STATE) + " | " + " | ".join(f"{k} %" for k in K_KEYS)
            + " | lowest p | lowest p, paired |",
            "|---|---|---|---|---|" + "---|" * (len(STATE) + len(K_KEYS) + 2)]
    for (cls, n, cfg), g in sorted(groups.items()):
        base = groups.get((cls, n, ref))
        if cfg == ref or not base:
            continue
        cells = []
        for key in ("steps", "cpu"):
            a, b = _vals(base, key), _vals(g, key)
            cells.append(f"{statistics.mean(a) / statistics.mean(b):.2f}" if a and b else "-")
        for key in STATE:
            shift = pooled_shift(_vals(base, key), _vals(g, key))
            cells.append("-" if shift is None else f"{shift:+.1f}")
        for key in K_KEYS:
            a, b = _vals(base, key), _vals(g, key)
            cells.append(f"{100 * (statistics.mean(b) / statistics.mean(a) - 1):+.1f}"
                         if a and b else "-")
        cells.append(lowest_p({key: two_sample_p(_vals(base, key), _vals(g, key))
                               for key in CRITERION}))
        cells.append(lowest_p({key: paired_p(base, g, key) for key in CRITERION}))
        out.append(f"| {cls} | {n} | {cfg} | " + " | ".join(cells) + " |")
    return "\n".join(out)


def pooled_shift(ref, other):
    """Shift of the mean of ``other`` from that of ``ref`` in pooled seed deviations.

    The pooled deviation is sqrt((s_ref^2 + s_other^2) / 2); a single ``other``
    value borrows the variance of ``ref``.  None when ``ref`` has fewer than two
    values or both spreads are zero.
    """
    ref, other = list(ref), list(other)
    if len(ref) < 2 or not other:
        return None
    var_o = statistics.variance(other) if len(other) > 1 else statistics.variance(ref)
    pooled = ((statistics.variance(ref) + var_o) / 2.0) ** 0.5
    if pooled <= 0:
        return None
    return (statistics.mean(other) - statistics.mean(ref)) / pooled


def two_sample_p(ref, other):
    """Two-sided p-value of Student's two-sample t test (equal variances) of the means.

    None when either sample has fewer than two values or neither spreads.
    """
    ref, other = list(ref), list(other)
    if len(ref) < 2 or len(other) < 2:
        return None
    if statistics.variance(ref) + statistics.variance(other) <= 0:
        return None
    return float(stats.ttest_ind(ref, other, equal_var=True).pvalue)


def paired_p(ref_rows, rows, key):
    """Two-sided p-value of Student's paired t test of ``key`` over the seeds both ran.

    None when fewer than 3 seeds are shared or the differences do not spread.
    """
    a = {r["seed"]: r[key] for r in ref_rows if "error" not in r and r.get(key) is not None}
    b = {r["seed"]: r[key] for r in rows if "error" not in r and r.get(key) is not None}
    seeds = sorted(set(a) & set(b))
    if len(seeds) < 3:
        return None
    diff = [b[k] - a[k] for k in seeds]
    if statistics.variance(diff) <= 0:
        return None
    return float(stats.ttest_rel([b[k] for k in seeds], [a[k] for k in seeds]).pvalue)


def lowest_p(p_by_quantity):
    """Table cell: the smallest p-value and its quantity ('0.044 (porosity)'), '-' if none.

    ``p_by_quantity`` maps quantity names to p-values or None (test not possible).
    """
    tests = [(p, q) for q, p in p_by_quantity.items() if p is not None]
    if not tests:
        return "-"
    p, q = min(tests)
    return f"{p:.3f} ({q})"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="+", type=Path)
    ap.add_argument("--ref", default="ref", help="reference configuration (case) name")
    ap.add_argument("--cases", nargs="+", help="keep only these configurations (cases)")
    ap.add_argument("--classes", nargs="+", help="keep only these classes (e.g. R1-F40)")
    ap.add_argument("--seeds", nargs="+", type=int,
                    help="keep only these seeds (compare configurations over the same seeds)")
    args = ap.parse_args(argv)
    rows = [r for f in args.files for r in load(f)]
    if args.cases:
        rows = [r for r in rows if r["config"] in args.cases]
    if args.classes:
        rows = [r for r in rows if r["class"] in args.classes]
    if args.seeds:
        rows = [r for r in rows if r["seed"] in args.seeds]
    for line in uneven_seeds(rows, args.ref):
        print(line, file=sys.stderr)
    print(summarize(rows, args.ref))


def uneven_seeds(rows, ref):
    """Lines naming each configuration whose seeds differ from its reference's.

    The two-sample shift of a mean over other seeds mixes the lever with the seeds'
    own spread (R_D 4's slowest of six seeds took 2 x the steps of the others); the
    paired test uses the shared seeds only.
    """
    seeds = {}
    for r in rows:
        seeds.setdefault((r["class"], r["N"], r["config"]), set()).add(r["seed"])
    out = []
    for (cls, n, cfg), have in sorted(seeds.items(), key=str):
        base = seeds.get((cls, n, ref))
        if cfg != ref and base is not None and have != base:
            out.append(f"note: {cls} N {n} {cfg} ran seeds {sorted(have)}, {ref} "
                       f"{sorted(base)}; --seeds compares the same ones")
    return out


if __name__ == "__main__":
    main()
