"""Benchmark: network assembly and solve from a packing file to k_eff.

A real periodic DEM packing (LIGGGHTS, glass/rubber) is tiled to about 3e3,
3e4, 3e5 and 1e6 particles.  For each size, in a fresh process (so the peak
memory is that size's own), the script times: reading the packing file,
building the Yun-Evans network (edges within epsilon R_ij), pruning and
solving with the default solver (``auto``: Jacobi-CG stopped when inlet and
outlet heat flows agree, above the direct-solver limit), at base contrast
(glass 1.124 / rubber 0.25 W/m K) and at contrast 1e6.  A contrast other than the
packing's own raises the glass conductivity to contrast x rubber's (2.5e5 W/m K at
1e6), rubber and air unchanged: every edge of the base network is kept (lowering
rubber below air made yun-evans set every rubber edge to 0), so the rows of a size
solve the same graph and differ only in the conductance spread (H max/min).
The accuracy of k_eff is measured against a tighter reference solve of the
same network.  At 3e4 particles the same network is also solved by a plain
direct sparse factorisation and by Gauss-Seidel relaxation (the classic
network-model method) iterated until the temperatures stop changing, and the
speed ratios are reported from this one run.

Usage::

    .venv/bin/python benchmarks/bench_network.py [--packing P.h5] [--sizes 3e3,3e4,3e5,1e6]

Writes the tables to docs/benchmarks.md, section "Network: assembly and solve",
between the markers ``<!-- begin generated: bench_network -->`` and
``<!-- end generated: bench_network -->`` (nothing outside them changes).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from benchmarks._common import provenance, replace_block  # noqa: E402

SCENE = ROOT / "benchmarks" / "scenes" / "bench-R4-F60.yaml"
SECTION = "Network: assembly and solve"
#: name of the generated block (between markers) in docs/benchmarks.md
BLOCK = "bench_network"
#: flux-balance tolerance of the timed solves; the k_eff error is measured, not assumed
KTOL = 1e-7


def base_packing(path):
    """The 3000-particle DEM packing that is tiled (made with LIGGGHTS if missing)."""
    if path and Path(path).exists():
        return Path(path)
    out = ROOT / "benchmarks" / "data" / "bench-R4-F60.h5"
    if not out.exists():
        from pyetc.engines import pack
        from pyetc.scene import load_scene

        print(f"making the base packing {out} with LIGGGHTS ...", flush=True)
        pack(load_scene(SCENE), out)
    return out


def reps_for(n_target, n_base):
    """Tiling repetitions (nx, ny, nz) giving close to ``n_target`` particles."""
    best = (1, 1, 1)
    for nx in range(1, 12):
        for ny in range(nx, nx + 2):
            for nz in range(ny, ny + 2):
                n = nx * ny * nz * n_base
                if abs(np.log(n / n_target)) < abs(np.log(best[0] * best[1] * best[2] * n_base / n_target)):
                    best = (nx, ny, nz)
    return best


def contrast_conductivities(packing, contrast):
    """Conductivity overrides giving glass/rubber = ``contrast`` (None: the packing's own).

    The glass is raised (rubber and air unchanged), so the yun-evans law keeps every
    edge of the base network: a rubber below air's conductivity gets no conductance.
    """
    names = list(packing.material_names)
    k = dict(zip(names, packing.material_property("conductivity")))
    if abs(k["glass"] / k["rubber"] / contrast - 1) < 0.01:
        return None
    return {"glass": float(contrast * k["rubber"])}


#: the solves of the comparison table: (method, rtol, ktol); Gauss-Seidel's rtol is its
#: stopping test on the largest temperature change per sweep (relative to the
#: temperature range, pyetc/solvers.py), not a residual
COMPARE = (("direct", 0.0, None), ("amg", 1e-8, None),
           ("amg", 1e-12, KTOL), ("amg-sa", 1e-12, KTOL),
           ("jacobi", 1e-8, None), ("jacobi", 1e-12, KTOL),
           ("gauss-seidel", 1e-6, None), ("gauss-seidel", 1e-8, None),
           ("gauss-seidel", 1e-10, None))


def warm_up(path):
    """Untimed solves of a small packing with every method the timed rows use, so the
    first timed row carries no first-call costs (imports, pyamg set-up code, caches)."""
    from pyetc.etc import solve_walls
    from pyetc.network import build_network
    from pyetc.packing import read_packing

    p = read_packing(path)
    net = build_network(p, "yun-evans")
    for method, rtol, ktol in (("auto", 1e-12, KTOL), *COMPARE):
        if method == "gauss-seidel" and rtol < 1e-6:
            continue
        for m in ([method, "jacobi"] if method == "auto" else [method]):
            solve_walls(p, net, method=m, rtol=rtol or 1e-10, ktol=ktol)


def one(path, contrast, compare, warmup=None):
    """Child process: time one packing file; print a JSON line."""
    from threadpoolctl import threadpool_limits

    from pyetc.etc import solve_walls
    from pyetc.network import build_network
    from pyetc.packing import read_packing

    if warmup:
        warm_up(warmup)
    out = {}
    t0 = time.perf_counter()
    p = read_packing(path)
    out["n"] = p.n_particles
    out["t_read"] = time.perf_counter() - t0
    cond = contrast_conductivities(p, contrast)
    t1 = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        net = build_network(p, "yun-evans", conductivity=cond)
    out["t_network"] = time.perf_counter() - t1
    out["edges"] = net.n_edges
    out["zero_edges"] = net.params["n_zero_edges"]
    out["conductivity"] = net.params["conductivity"]
    out["h_ratio"] = float(net.H.max() / net.H.min())
    out["note"] = net.params.get("note", "")
    out["warnings"] = [str(w.message) for w in caught]
    t2 = time.perf_counter()
    # the default route: Jacobi-CG stopped by the flux balance (falls back to AMG)
    r = solve_walls(p, net, method="auto", rtol=1e-12, ktol=KTOL)
    out["t_solve"] = time.perf_counter() - t2
    out["t_total"] = time.perf_counter() - t0
    out["k_eff"] = r.k_eff
    out["iterations"] = r.iterations
    out["solver"] = r.solver
    out["flux_balance"] = r.flux_balance
    out["times"] = r.times
    out["peak_rss_gb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6
    ref = solve_walls(p, net, method="amg", rtol=1e-13)
    out["k_ref"] = ref.k_eff
    out["rel_error"] = abs(r.k_eff - ref.k_eff) / ref.k_eff
    if compare:
        rows = []
        for method, rtol, ktol in COMPARE:
            ts = time.perf_counter()
            with threadpool_limits(1):
                rr = solve_walls(p, net, method=method, rtol=rtol or 1e-10, ktol=ktol)
            rows.append({"method": method, "solver": rr.solver, "rtol": rtol, "ktol": ktol or 0.0,
                         "time": time.perf_counter() - ts, "iterations": rr.iterations,
                         "rel_error": abs(rr.k_eff - ref.k_eff) / ref.k_eff})
        out["compare"] = rows
    print("RESULT " + json.dumps(out), flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--packing", help="base periodic packing (default: made from %s)" % SCENE.name)
    ap.add_argument("--sizes", default="3e3,3e4,3e5,1e6")
    ap.add_argument("--contrasts", default="4.5,1e6")
    ap.add_argument("--one", help=argparse.SUPPRESS)
    ap.add_argument("--contrast", type=float, default=4.5, help=argparse.SUPPRESS)
    ap.add_argument("--compare", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--warmup", help=argparse.SUPPRESS)
    ap.add_argument("--no-write", action="store_true", help="do not update docs/benchmarks.md")
    args = ap.parse_args()
    if args.one:
        one(args.one, args.contrast, args.compare, args.warmup)
        return
    from pyetc.packing import read_packing
    from pyetc.synthetic import tile

    prov = provenance()  # before the run: the commit and load it started from
    base_path = base_packing(args.packing)
    base = read_packing(base_path)
    results = []
    with tempfile.TemporaryDirectory(dir=ROOT / "benchmarks") as tmp:
        for s in args.sizes.split(","):
            target = float(s)
            reps = reps_for(target, base.n_particles)
            path = Path(tmp) / f"tiled_{int(target)}.h5"
            tile(base, reps).write(path)
            for contrast in (float(c) for c in args.contrasts.split(",")):
                compare = abs(np.log10(target / 3e4)) < 0.2
                cmd = [sys.executable, __file__, "--one", str(path), "--contrast", str(contrast),
                       "--warmup", str(base_path)]
                if compare:
                    cmd.append("--compare")
                print("running", " ".join(cmd[2:]), flush=True)
                proc = subprocess.run(cmd, capture_output=True, text=True, env={**os.environ, "CI": "1"})
                line = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")]
                if not line:
                    print(proc.stdout, proc.stderr)
                    raise SystemExit(f"benchmark child failed for {path}")
                res = json.loads(line[-1][7:])
                res["contrast"] = contrast
                res["reps"] = reps
                for msg in ([res["note"]] if res["note"] else []) + res["warnings"]:
                    print(f"  network note/warning: {msg}", flush=True)
                same = [r for r in results if r["n"] == res["n"]]
                if same and res["edges"] != same[0]["edges"]:
                    raise SystemExit(f"N={res['n']}: contrast {contrast:g} has {res['edges']} edges, "
                                     f"contrast {same[0]['contrast']:g} {same[0]['edges']}: the "
                                     "rows would not solve the same network")
                results.append(res)
                print(f"  N={res['n']} contrast {contrast:g}: total {res['t_total']:.2f} s "
                      f"(read {res['t_read']:.2f}, network {res['t_network']:.2f}, solve "
                      f"{res['t_solve']:.2f}), edges {res['edges']}, H max/min {res['h_ratio']:.3g}, error {res['rel_error']:.1e}, "
                      f"peak {res['peak_rss_gb']:.2f} GB", flush=True)
    try:
        shown = base_path.resolve().relative_to(ROOT)
    except ValueError:
        shown = base_path
    lines = [*prov,
             f"Base packing: `{shown}`, {base.attrs.get('n_particles', base.n_particles)} particles, "
             f"scene {base.attrs.get('scene_name', '?')} (scene_digest "
             f"{base.attrs.get('scene_digest', '?')}), {base.attrs.get('engine', '?')} "
             f"{base.attrs.get('engine_version', '')}, porosity {base.porosity():.4f}; "
             f"tiled periodically; Yun-Evans law (epsilon 0.5, air), "
             f"walls along z, default solver (`auto`: Jacobi-CG stopped when inlet and outlet heat flows agree to {KTOL:g}); "
             "k_eff error against classical-AMG CG at rtol 1e-13 on the same network; "
             "peak memory of the whole process (warm-up, read, network, solve; the warm-up "
             "sets it at N 3000).  A walls solve runs "
             "in temperatures above the cold wall and an iterative one starts from the cold "
             "wall's temperature (docs/network.md, \"Flux-balance stopping\").  Each size runs in a "
             "fresh process that first solves the 3000-particle base packing, untimed, with "
             "every method it then times (warm-up: imports and first-call costs stay out of "
             "the rows).",
             "Contrast = glass/rubber conductivity; " + "; ".join(
                 f"{c:g}: " + ", ".join(f"{m} {k:g}" for m, k in cd.items()) + " W/(m K)"
                 for c, cd in {r["contrast"]: r["conductivity"] for r in results}.items())
             + ", air 0.026.  The high contrast raises the glass, not lowers the rubber, so "
             "rubber stays above air and every edge of the base network is kept: the rows of "
             "one N solve the same graph (equal edge counts, checked by the script) and differ "
             "in the conductance spread H max/min.",
             *[f"Network note (contrast {r['contrast']:g}, N {r['n']}): {m}" for r in results
               for m in ([r["note"]] if r["note"] else []) + r["warnings"]],
             "",
             "| N | contrast | edges | H max/min | read (s) | network (s) | prune+solve (s) | total (s) | solver, iterations | k_eff error | flux balance | peak memory (GB) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        lines.append(f"| {r['n']} | {r['contrast']:g} | {r['edges']} | {r['h_ratio']:.3g} | {r['t_read']:.2f} | "
                     f"{r['t_network']:.2f} | {r['t_solve']:.2f} | {r['t_total']:.2f} | "
                     f"{r['solver']}, {r['iterations']} | {r['rel_error']:.1e} | {r['flux_balance']:.1e} | "
                     f"{r['peak_rss_gb']:.2f} |")
    for r in results:
        if "compare" in r:
            lines += ["", f"Same network, N = {r['n']}, contrast {r['contrast']:g}: solvers compared "
                      "in one run (speed-up relative to Gauss-Seidel at the first tolerance whose "
                      "k_eff error is at most 1e-6).", "",
                      "| solver | residual tolerance (GS: max change, see below) | flux-balance tolerance | prune+solve (s) | solver used, iterations/sweeps | k_eff error |",
                      "|---|---|---|---|---|---|"]
            gs = [c for c in r["compare"] if c["method"] == "gauss-seidel" and c["rel_error"] <= 1e-6]
            for c in r["compare"]:
                lines.append(f"| {c['method']} | {c['rtol']:g} | {c['ktol']:g} | {c['time']:.3f} | "
                             f"{c['solver']}, {c['iterations']} | {c['rel_error']:.1e} |")
            lines += ["", "For Gauss-Seidel the tolerance is not a residual: it sweeps until the "
                      "largest temperature change of a sweep is below it times the temperature "
                      "range (pyetc/solvers.py); the other methods stop on the relative residual "
                      "||b - A x|| / ||b|| (direct: none, refined to round-off)."]
            fast = min((c for c in r["compare"] if c["method"] != "gauss-seidel"
                        and c["rel_error"] <= 1e-6), key=lambda c: c["time"])
            if gs:
                lines.append("")
                lines.append(f"The fastest solver at a k_eff error <= 1e-6 ({fast['method']}, "
                             f"flux-balance tolerance {fast['ktol']:g}) is "
                             f"{gs[0]['time'] / fast['time']:.0f} times faster than Gauss-Seidel "
                             f"at equal accuracy, and {[c for c in r['compare'] if c['method'] == 'direct'][0]['time'] / fast['time']:.0f} "
                             "times faster than the direct solve.")
            else:
                lines.append("")
                lines.append("Gauss-Seidel did not reach a k_eff error of 1e-6 at any tolerance tried.")
    text = "\n".join(lines)
    print(text)
    if not args.no_write:
        replace_block(ROOT / "docs" / "benchmarks.md", BLOCK, text, title=SECTION)


if __name__ == "__main__":
    main()
