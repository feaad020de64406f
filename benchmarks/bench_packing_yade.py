"""Benchmark: YADE packings of Lee et al. glass/rubber scenes, with and without speed levers.

Each case renders, runs, imports and checks one packing as
:func:`pyetc.engines.pack` does (one OpenMP thread) and records wall and CPU time, steps, porosity, coordination number,
stress and largest overlap.  Levers (see docs/engines-yade.md):

``density``   glass density scaled (engine_options.density_scale); no gravity,
              so the static state does not depend on mass;
``damping``   Cundall local damping of NewtonIntegrator;
``dense``     initial random placement at a higher solid fraction;
``gain``      servo proportional gain.

The results go to ``docs/benchmarks.md`` under ``## Packing: YADE`` (only
that section is replaced; the file is re-read right before writing) and to
a JSON file next to it.

Examples
--------
Full matrix (hours on one core)::

    .venv/bin/python benchmarks/bench_packing_yade.py --n 1000 3000 --rd 1 4 0.25 --seeds 1 2 3

Quick check of the default settings::

    .venv/bin/python benchmarks/bench_packing_yade.py --n 1000 --rd 1 --cases fast
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import re
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from pyetc.engines import check_packing, overlap_fraction
from pyetc.engines import yade as Y
from pyetc.errors import EngineError
from pyetc.scene import scene_from_dict

ROOT = Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "benchmarks.md"
SECTION = "## Packing: YADE"

#: Lever settings.  "plain" is the unscaled, lightly damped reference; "fast"
#: the driver's defaults with the glass density x100.
CASES = {
    "plain": {"density_scale": 1.0, "servo": {"damping": 0.2}, "phi0": 0.15},
    "damping": {"density_scale": 1.0, "servo": {}, "phi0": 0.15},
    "density": {"density_scale": 100.0, "servo": {"damping": 0.2}, "phi0": 0.15},
    "dense": {"density_scale": 1.0, "servo": {"damping": 0.2}, "phi0": 0.3},
    "fast": {"density_scale": 100.0, "servo": {}, "phi0": 0.15},
    "fast-dense": {"density_scale": 100.0, "servo": {}, "phi0": 0.3},
}


def lee_scene(n, rd, f_glass, seed, *, density_scale, phi0, pressure=1.0e4):
    """Lee et al. (2015) mixture: glass 0.212-0.3 mm, rubber scaled by R_D, F = glass volume share."""
    g = [2.12e-4, 3.0e-4]
    comps = []
    if f_glass > 0:
        comps.append({"material": "glass", "volume_fraction": f_glass, "diameter": {"uniform": g}})
    if f_glass < 1:
        comps.append({"material": "rubber", "volume_fraction": 1 - f_glass,
                      "diameter": {"uniform": [g[0] * rd, g[1] * rd]}})
    return scene_from_dict({
        "name": f"lee-N{n}-RD{rd:g}-F{f_glass:g}-s{seed}",
        "engine": "yade", "seed": seed, "particles": n,
        "materials": {"glass": {"preset": "glass-bead"},
                      "rubber": {"preset": "rubber", "poisson": 0.49}},
        "components": comps,
        "compression": {"pressure": pressure, "initial_solid_fraction": phi0},
        "engine_options": {"density_scale": density_scale, "timeout": 3000},
    })


def run_case(n, rd, f_glass, seed, case, timeout):
    cfg = CASES[case]
    scene = lee_scene(n, rd, f_glass, seed, density_scale=cfg["density_scale"], phi0=cfg["phi0"])
    row = {"N": n, "R_D": rd, "F": f_glass, "seed": seed, "case": case}
    servo = dict(cfg["servo"])
    # render/run/read/check as pack() does, with the lever's servo settings
    with tempfile.TemporaryDirectory(prefix="bench-yade-") as tmp:
        t0 = time.monotonic()
        try:
            Y.render(scene, tmp, servo=servo)
            info = Y.run(scene, tmp, timeout=timeout, log_path=Path(tmp) / "yade.log")
            p = Y.read_output(tmp, scene=scene)
            check_packing(p, scene)
        except EngineError as exc:
            row.update(status="failed: " + str(exc).splitlines()[0][:80],
                       wall=time.monotonic() - t0, cpu=float("nan"))
            return row
        row.update(status="ok", wall=time.monotonic() - t0, cpu=info["cpu"],
                   steps=int(info["steps"]), timestep=scene.timestep(),
                   porosity=p.porosity(), Z=p.coordination(),
                   stress=np.diag(p.stress).tolist(), overlap=overlap_fraction(p),
                   unbalanced=float(p.attrs["yade_unbalanced"]))
    return row


def table(rows):
    head = ("| N | R_D | F | seed | case | status | wall s | CPU s | steps | porosity | Z | "
            "s_xx s_yy s_zz kPa | max overlap / r |\n|" + "---|" * 13 + "\n")
    lines = []
    for r in rows:
        if r["status"] != "ok":
            lines.append(f"| {r['N']} | {r['R_D']:g} | {r['F']:g} | {r['seed']} | {r['case']} | "
                         f"{r['status']} | {r['wall']:.0f} | {r['cpu']:.0f} | | | | | |")
            continue
        s = " ".join(f"{v / 1e3:.3f}" for v in r["stress"])
        lines.append(f"| {r['N']} | {r['R_D']:g} | {r['F']:g} | {r['seed']} | {r['case']} | ok | "
                     f"{r['wall']:.0f} | {r['cpu']:.0f} | {r['steps']} | {r['porosity']:.4f} | "
                     f"{r['Z']:.2f} | {s} | {r['overlap']:.2e} |")
    return head + "\n".join(lines) + "\n"


def write_section(rows, command):
    machine = f"{platform.node()}, {platform.processor() or platform.machine()}, {os.cpu_count()} cores"
    body = (f"{SECTION}\n\n"
            f"Date: {datetime.date.today().isoformat()}. Machine: {machine}. YADE {Y.version()}, "
            f"one thread (-j1). Command: `{command}`.\n"
            f"CPU = user+sys time of the YADE process; wall time is larger when the other core "
            f"is busy (it was, with LIGGGHTS runs).  Target 10 kPa, tolerance 1 %, "
            f"unbalanced force < 1e-3 after a servo-free relaxation.\n\n"
            + table(rows))
    DOC.parent.mkdir(parents=True, exist_ok=True)
    text = DOC.read_text() if DOC.exists() else "# Benchmarks\n"
    pat = re.compile(r"^## Packing: YADE\n.*?(?=^## |\Z)", re.S | re.M)
    if pat.search(text):
        text = pat.sub(lambda m: body + "\n", text)
    else:
        text = text.rstrip("\n") + "\n\n" + body
    DOC.write_text(text)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, nargs="+", default=[1000, 3000])
    ap.add_argument("--rd", type=float, nargs="+", default=[1.0])
    ap.add_argument("--f", type=float, nargs="+", default=[0.4])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1])
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    ap.add_argument("--timeout", type=float, default=1800.0)
    ap.add_argument("--json", type=Path, default=ROOT / "benchmarks" / "results-packing-yade.json")
    ap.add_argument("--no-doc", action="store_true", help="do not touch docs/benchmarks.md")
    args = ap.parse_args(argv)
    rows = []
    if args.json.exists():
        rows = json.loads(args.json.read_text())
    key = lambda r: (r["N"], r["R_D"], r["F"], r["seed"], r["case"])  # noqa: E731
    for n in args.n:
        for rd in args.rd:
            for f in args.f:
                for seed in args.seeds:
                    for case in args.cases:
                        r = run_case(n, rd, f, seed, case, args.timeout)
                        print(json.dumps(r), flush=True)
                        rows = [x for x in rows if key(x) != key(r)] + [r]
                        args.json.write_text(json.dumps(rows, indent=1))
    rows.sort(key=key)
    if not args.no_doc:
        write_section(rows, "python benchmarks/bench_packing_yade.py " + " ".join(sys.argv[1:]))
    return rows


if __name__ == "__main__":
    main()
