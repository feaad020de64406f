"""Kinetic-energy quench on the LIGGGHTS deck: an edit of the rendered deck, not shipped.

After every servo chunk, if the global power sum_i F_i . v_i is negative (the
particles, on the whole, move against their net forces), every velocity is set to
zero.  This is the quench step of FIRE-type relaxation, the one lever family the
damping and servo measurements of docs/benchmarks.md had not covered.  Result and
verdict: docs/benchmarks.md, "A kinetic-energy quench (not adopted)".

LIGGGHTS 3.8's ``run N every M "..."`` cannot carry the quench: with a ``velocity``
command in it the second segment stops with "Lost atoms: original 0 current 0", so
the check runs between the deck's own chunks.

Usage (from the repository root)::

    .venv/bin/python benchmarks/quench_liggghts.py --mixture R4-F40 --n 1000 \\
        --seeds 1 2 3 --json benchmarks/data/quench.jsonl

Each seed runs twice, the shipped deck (``quench`` false) and the edited one.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_packing_liggghts import conductivities, mixture_scene  # noqa: E402

from pyetc.engines import liggghts as drv  # noqa: E402

# the global power, made current every step so the deck may read it between runs
POWER = """variable pw atom fx*vx+fy*vy+fz*vz
compute pwr all reduce sum v_pw
fix pwa all ave/time 1 1 1 c_pwr
variable pwr equal f_pwa
variable nq equal 0
"""
QUENCH = 'if "${pwr} < 0.0" then "velocity all set 0.0 0.0 0.0" "variable nq equal ${nq}+1"\n'


def quench_deck(deck: str) -> str:
    """Return the rendered periodic deck with the quench after every servo chunk."""
    deck = deck.replace("thermo_style    custom step", POWER + "thermo_style    custom step", 1)
    j = deck.index("unfix servo", deck.index("label servo"))
    deck = deck[:j] + QUENCH + deck[j:]
    return deck.replace('print "PYETC_DONE', 'print "PYETC_QUENCHES ${nq}"\nprint "PYETC_DONE', 1)


def run_one(mixture: str, n: int, seed: int, quench: bool, timeout: float) -> dict:
    scene = mixture_scene(mixture, n, seed)
    work = Path(tempfile.mkdtemp(prefix="quench-liggghts-"))
    try:
        drv.render(scene, work)
        if quench:
            deck = work / drv.DECK
            deck.write_text(quench_deck(deck.read_text()))
        info = drv.run(scene, work, timeout=timeout, log_path=work / "log.txt")
        p = drv.read_output(work, scene=scene)
        found = re.findall(r"^PYETC_QUENCHES (\S+)", (work / "log.txt").read_text(), re.M)
        k_solid, _ = conductivities(p)
        return {"mixture": mixture, "n": n, "seed": seed, "quench": quench,
                "quenches": int(float(found[-1])) if found else None,
                "steps": info["steps"], "wall": info["wall"], "porosity": p.porosity(),
                "Z": p.coordination(), "P": info["pressure"], "k_solid": k_solid}
    finally:
        shutil.rmtree(work, ignore_errors=True)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mixture", default="R4-F40")
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--timeout", type=float, default=900)
    ap.add_argument("--json", type=Path, required=True, help="JSON lines, appended")
    a = ap.parse_args(argv)
    a.json.parent.mkdir(parents=True, exist_ok=True)
    for seed in a.seeds:
        for quench in (False, True):
            row = run_one(a.mixture, a.n, seed, quench, a.timeout)
            print(json.dumps(row), flush=True)
            with a.json.open("a") as f:
                f.write(json.dumps(row) + "\n")


if __name__ == "__main__":
    main()
