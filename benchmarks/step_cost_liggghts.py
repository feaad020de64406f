"""Cost per step of LIGGGHTS deck settings, each against the shipped deck run beside it.

A setting that leaves the physics alone but changes the order of the floating-point
sums (atom sorting, neighbour binning) also changes the trajectory, so its packings
take a different number of steps and their wall times say nothing about the cost of
a step.  This script removes both: the shipped deck of a Lee et al. mixture
(``bench_packing_liggghts.mixture_scene``) and each variant run for the same fixed
number of steps (``--steps``; the deck then stops at its step limit), and the speed
of the machine, which drifted by 1.8 x within 20 minutes on 2026-12-20
(docs/benchmarks.md, "Atom sorting"), is cancelled by running each variant at the
same time as the shipped deck, one per core (``taskset``), in both core orders. The
ratio reported is the variant's CPU per step over the shipped deck's, per concurrent
pair (both normally stop at the same step; a variant that ends earlier in equilibrium
is still compared per step).

A variant is a list of deck lines added after the deck's ``atom_modify map array``
line (``--line NAME=TEXT``, repeatable; ``\\n`` separates lines), one of
:data:`VARIANTS`, or the shipped deck run by another LIGGGHTS executable
(``--binary NAME=PATH``, e.g. a build of one's own with other compiler flags; PATH
may be a wrapper script that sets ``LD_LIBRARY_PATH``).

Usage (from the repository root)::

    .venv/bin/python benchmarks/step_cost_liggghts.py --mixture R4-F40 --n 3000 \\
        --variants sort0 sort100 sortglass --rounds 3 --json benchmarks/data/sc20_sort.jsonl
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_packing_liggghts import mixture_scene  # noqa: E402

from pyetc.engines import liggghts as drv  # noqa: E402
from pyetc.engines.runner import PROGRESS_RE  # noqa: E402

ANCHOR = "atom_modify     map array\n"

# LIGGGHTS, as LAMMPS, sorts the atoms spatially every 1000 steps by default, in bins
# of half the neighbour cutoff (here set by the largest sphere); "sort0" switches it
# off, "sort100" sorts ten times as often, "sortglass" bins by the smallest glass
# diameter (filled in from the scene).
VARIANTS = {
    "sort0": "atom_modify     sort 0 0.0",
    "sort100": "atom_modify     sort 100 0.0",
    "sortglass": "atom_modify     sort 1000 {dmin!r}",
}


def deck_variant(deck: str, lines: str) -> str:
    """The rendered deck with ``lines`` added after its atom map line."""
    assert ANCHOR in deck, "the deck's atom_modify line changed"
    return deck.replace(ANCHOR, ANCHOR + lines.rstrip("\n") + "\n", 1)


SCREEN = "screen.txt"


def start(workdir: Path, core: int, exe: str | None = None) -> subprocess.Popen:
    base = drv.command(1)
    cmd = ["taskset", "-c", str(core), *([exe, *base[1:]] if exe else base)]
    env = dict(os.environ, OMP_NUM_THREADS="1")
    # to a file: the engine's screen output of a long run would fill a pipe read only
    # after the run has ended
    with (workdir / SCREEN).open("w") as out:
        return subprocess.Popen(cmd, cwd=workdir, env=env, stdout=out, stderr=subprocess.STDOUT)


def finish(proc: subprocess.Popen, workdir: Path) -> tuple[float, int]:
    """CPU seconds of the finished engine run and the last step it reported."""
    _, status, usage = os.wait4(proc.pid, 0)
    out = (workdir / SCREEN).read_text()
    steps = [int(m.group(1)) for m in map(PROGRESS_RE.match, out.splitlines()) if m]
    if not steps:
        raise RuntimeError(f"LIGGGHTS printed no progress (exit "
                           f"{os.waitstatus_to_exitcode(status)}):\n{out[-2000:]}")
    return usage.ru_utime + usage.ru_stime, steps[-1]


def pair(dirs: tuple[Path, Path], exes: dict) -> list[tuple[float, int]]:
    """Run two decks at once, the first on core 0, the second on core 1."""
    procs = [start(d, k, exes.get(d)) for k, d in enumerate(dirs)]
    return [finish(p, d) for p, d in zip(procs, dirs)]


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mixture", default="R4-F40")
    ap.add_argument("--n", type=int, default=3000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--steps", type=int, default=20_000, help="steps per run (the deck's limit)")
    ap.add_argument("--variants", nargs="*", default=[], choices=list(VARIANTS))
    ap.add_argument("--line", action="append", default=[], metavar="NAME=TEXT",
                    help="a variant of one's own: deck lines after the atom map line")
    ap.add_argument("--binary", action="append", default=[], metavar="NAME=PATH",
                    help="a variant of one's own: the shipped deck run by another executable")
    ap.add_argument("--rounds", type=int, default=3, help="pairs per core order")
    ap.add_argument("--json", type=Path, required=True, help="JSON lines, appended")
    a = ap.parse_args(argv)
    scene = mixture_scene(a.mixture, a.n, a.seed, {"max_steps": a.steps})
    dmin = 2.0 * min(scene.smallest_radii().values())
    variants = {v: VARIANTS[v].format(dmin=dmin) for v in a.variants}
    for spec in a.line:
        name, _, text = spec.partition("=")
        if not (name and text.strip()):
            ap.error(f"--line {spec!r}: give NAME=deck lines")
        variants[name] = text.replace("\\n", "\n")
    binaries = {}
    for spec in a.binary:
        name, _, path = spec.partition("=")
        if not (path and os.access(path, os.X_OK)):
            ap.error(f"--binary {spec!r}: {path!r} is not an executable file")
        variants[name], binaries[name] = "", str(Path(path).resolve())
    if not variants:
        ap.error("name at least one variant (--variants, --line or --binary)")
    work = Path(tempfile.mkdtemp(prefix="step-cost-liggghts-"))
    a.json.parent.mkdir(parents=True, exist_ok=True)
    try:
        ship = work / "shipped"
        drv.render(scene, ship)
        deck = (ship / drv.DECK).read_text()
        for name, lines in variants.items():
            var = work / name
            shutil.copytree(ship, var)
            if lines:
                (var / drv.DECK).write_text(deck_variant(deck, lines))
            exes = {var: binaries[name]} if name in binaries else {}
            ratios = []
            for r in range(a.rounds):
                for order in ((ship, var), (var, ship)):
                    res = dict(zip(order, pair(order, exes)))
                    (c_ref, s_ref), (c_var, s_var) = res[ship], res[var]
                    ratio = (c_var / s_var) / (c_ref / s_ref)
                    ratios.append(ratio)
                    row = {"mixture": a.mixture, "n": a.n, "seed": a.seed, "variant": name,
                           "lines": lines, "binary": binaries.get(name), "round": r,
                           "variant_core": order.index(var),
                           "cpu_shipped": c_ref, "cpu_variant": c_var,
                           "steps_shipped": s_ref, "steps_variant": s_var, "ratio": ratio}
                    print(json.dumps(row), flush=True)
                    with a.json.open("a") as f:
                        f.write(json.dumps(row) + "\n")
            print(f"{name}: CPU per step x {statistics.median(ratios):.3f} of the shipped deck's "
                  f"(median of {len(ratios)} pairs, {min(ratios):.3f}-{max(ratios):.3f})", flush=True)
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
