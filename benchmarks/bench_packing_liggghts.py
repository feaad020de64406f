"""Time LIGGGHTS packings of the Lee et al. mixtures with and without each speed lever.

For every (mixture, N, configuration, seed) the deck is rendered and run on one
core; the table reports wall time, steps, porosity, coordination number and the
final mean stress, so one can see that a lever changes the cost but not the
static state (compare with the spread over seeds).  The markdown table replaces
the section '## Packing: LIGGGHTS' of docs/benchmarks.md (created if missing).

Usage (from the repository root)::

    .venv/bin/python benchmarks/bench_packing_liggghts.py                # default set
    .venv/bin/python benchmarks/bench_packing_liggghts.py --sizes 1000 3000 10000 \\
        --mixtures R1-F40 R4-F40 R025-F40 --configs plain damped damped+ds100 --seeds 1 2 3

Levers (configurations):

plain
    no viscous damping, no density scaling;
damped
    mass-proportional viscous damping gamma/m = 1e-4 / dt0 (the deck default);
damped+ds100
    as damped, plus glass density x100 (scene engine_options.density_scale).
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import re
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from pyetc.engines import liggghts as drv  # noqa: E402
from pyetc.errors import EngineError  # noqa: E402
from pyetc.scene import scene_from_dict  # noqa: E402

RUBBER = {"R1": [2.5e-4, 3.0e-4], "R4": [8.5e-4, 1.13e-3], "R025": [1.12e-4, 1.12e-4]}
CONFIGS = {
    "plain": ({"damping_per_step": 0.0}, 1.0),
    "damped": ({}, 1.0),
    "damped+ds100": ({}, 100.0),
}
SECTION = "## Packing: LIGGGHTS"


def mixture_scene(mix, n, seed, density_scale):
    """Lee et al. mixture 'R<rd>-F<percent glass>' with N particles."""
    m = re.fullmatch(r"(R1|R4|R025)-F(\d+)", mix)
    if not m:
        raise SystemExit(f"unknown mixture {mix!r}; use e.g. R1-F40, R4-F0, R025-F100")
    rd, f = m.group(1), int(m.group(2)) / 100.0
    comps = []
    if f > 0:
        comps.append({"material": "glass", "volume_fraction": f,
                      "diameter": {"uniform": [2.12e-4, 3.0e-4]}})
    if f < 1:
        comps.append({"material": "rubber", "volume_fraction": round(1 - f, 10),
                      "diameter": {"uniform": RUBBER[rd]}})
    return scene_from_dict({
        "name": f"bench-{mix}-N{n}-s{seed}", "engine": "liggghts", "seed": seed, "particles": n,
        "materials": {"glass": {"preset": "glass-bead"},
                      "rubber": {"preset": "rubber", "poisson": 0.49}},
        "components": comps,
        "compression": {"pressure": 1.0e4, "tolerance": 0.01},
        "engine_options": {"density_scale": density_scale},
    })


def run_one(mix, n, config, seed, timeout):
    opts, ds = CONFIGS[config]
    scene = mixture_scene(mix, n, seed, ds)
    work = Path(tempfile.mkdtemp(prefix="bench-liggghts-"))
    try:
        drv.render(scene, work, options=opts)
        t0 = time.monotonic()
        try:
            info = drv.run(scene, work, timeout=timeout, log_path=work / "log.txt")
        except EngineError as exc:
            return {"error": type(exc).__name__, "wall": time.monotonic() - t0}
        p = drv.read_output(work, scene=scene)
        return {"wall": info["wall"], "steps": info["steps"], "porosity": p.porosity(),
                "Z": p.coordination(), "P": info["pressure"], "unb": info["unbalanced"]}
    finally:
        shutil.rmtree(work, ignore_errors=True)


def machine():
    cpu = "unknown"
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{os.cpu_count()} cores (nproc), {cpu}, {platform.system()} {platform.release()}"


def fmt(vals, digits):
    vals = [v for v in vals if v is not None]
    if not vals:
        return "-"
    if len(vals) == 1:
        return f"{vals[0]:.{digits}f}"
    return f"{statistics.mean(vals):.{digits}f} ± {statistics.stdev(vals):.{digits}f}"


def table(rows):
    out = ["| mixture | N | config | seeds | wall (s) | steps | porosity | Z | P (Pa) | failed |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    for (mix, n, cfg), res in rows.items():
        ok = [r for r in res if "error" not in r]
        bad = [r["error"] for r in res if "error" in r]
        out.append("| " + " | ".join([
            mix, str(n), cfg, str(len(res)),
            fmt([r["wall"] for r in ok], 1), fmt([r["steps"] for r in ok], 0),
            fmt([r["porosity"] for r in ok], 4), fmt([r["Z"] for r in ok], 2),
            fmt([r["P"] for r in ok], 0), ", ".join(bad) or "-"]) + " |")
    return "\n".join(out)


def write_section(path, text):
    path = Path(path)
    old = path.read_text() if path.exists() else "# Benchmarks\n"
    pat = re.compile(rf"^{re.escape(SECTION)}\n.*?(?=^## |\Z)", re.S | re.M)
    new = text.rstrip() + "\n\n"
    if pat.search(old):
        old = pat.sub(lambda m: new, old)
    else:
        old = old.rstrip() + "\n\n" + new
    path.write_text(old)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 3000])
    ap.add_argument("--mixtures", nargs="+", default=["R1-F40"])
    ap.add_argument("--configs", nargs="+", default=list(CONFIGS), choices=list(CONFIGS))
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--timeout", type=float, default=600.0, help="per run, s")
    ap.add_argument("--out", default=str(ROOT / "docs" / "benchmarks.md"))
    ap.add_argument("--note", default="", help="free text added under the table")
    args = ap.parse_args(argv)
    rows = {}
    for mix in args.mixtures:
        for n in args.sizes:
            for cfg in args.configs:
                res = []
                for seed in args.seeds:
                    r = run_one(mix, n, cfg, seed, args.timeout)
                    print(mix, n, cfg, seed, r, flush=True)
                    res.append(r)
                rows[(mix, n, cfg)] = res
    cmd = "python benchmarks/bench_packing_liggghts.py " + " ".join(argv if argv is not None
                                                                     else sys.argv[1:])
    text = "\n".join([
        SECTION, "",
        f"- date: {datetime.date.today().isoformat()}",
        f"- machine: {machine()}",
        f"- LIGGGHTS {drv.version()}, one MPI rank per run; runs one after another",
        f"- command: `{cmd.strip()}`",
        "- 10 kPa target, tolerance 1 %, unbalanced force ratio < 1e-3 after relaxation;",
        "  mean ± standard deviation over seeds; porosity and Z from the dumped geometry.",
        "", table(rows), "", args.note,
    ])
    write_section(args.out, text)
    print(text)


if __name__ == "__main__":
    main()
