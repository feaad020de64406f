"""Share of LIGGGHTS contacts at the Coulomb limit while a packing creeps (a diagnostic).

Runs the shipped deck of a Lee et al. mixture (``bench_packing_liggghts.mixture_scene``)
with two extra dumps every ``--every`` steps (the deck's own contact compute
``pair/gran/local`` and the particle types), then reports, for each dump and for
the final contact list, the share of contacts with |f_t| >= 0.99 mu |f_n|, by pair
of materials, over all contacts and over the stronger half (|f_n| above the
median).  The dumps do not perturb the run: it takes the step count of the plain
deck.  Result: docs/benchmarks.md, "What slides", in the bullet "The servo every
other step, and the stopping criterion, on the shipped deck".

Usage (from the repository root)::

    .venv/bin/python benchmarks/mobilized_contacts.py --mixture R4-F40 --n 3000 --seed 4 \\
        --json benchmarks/data/mob16.jsonl
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_packing_liggghts import mixture_scene  # noqa: E402

from pyetc.engines import liggghts as drv  # noqa: E402

#: how close to mu |f_n| a tangential force counts as sliding
LIMIT = 0.99
#: deck types: 1 glass, 2 rubber (the scene's material order)
PAIRS = {"glass-glass": (1, 1), "glass-rubber": (1, 2), "rubber-rubber": (2, 2)}


def _entries(path: Path, kind: str) -> np.ndarray:
    """The data rows of one LIGGGHTS dump (``kind`` "atoms" or "local"), by pyetc's reader."""
    return drv._read_dump(path, kind, ())[2]


def mobilized(contacts: np.ndarray, types: dict[int, int], friction: np.ndarray) -> dict:
    """Share of contacts at the Coulomb limit per pair of deck types.

    ``contacts`` holds the deck's ``pair/gran/local`` columns (id1 id2 periodic,
    force, normal force, tangential force, area, overlap); ``friction[i, j]`` is the
    friction coefficient of deck types i+1 and j+1.
    """
    t1 = np.array([types[int(i)] for i in contacts[:, 0]])
    t2 = np.array([types[int(i)] for i in contacts[:, 1]])
    fn = np.linalg.norm(contacts[:, 6:9], axis=1)
    ft = np.linalg.norm(contacts[:, 9:12], axis=1)
    slide = ft >= LIMIT * friction[t1 - 1, t2 - 1] * fn
    strong = fn > np.median(fn)
    out = {}
    for name, (a, b) in PAIRS.items():
        sel = ((t1 == a) & (t2 == b)) | ((t1 == b) & (t2 == a))
        if sel.any():
            out[name] = {"contacts": int(sel.sum()), "sliding": float(slide[sel].mean()),
                         "sliding_strong": float(slide[sel & strong].mean())}
    return out


def run(mixture: str, n: int, seed: int, every: int, timeout: float) -> list[dict]:
    scene = mixture_scene(mixture, n, seed)
    work = Path(tempfile.mkdtemp(prefix="mobilized-"))
    try:
        drv.render(scene, work)
        deck = work / drv.DECK
        cols = " ".join(f"c_fc[{i}]" for i in range(1, 15))
        extra = (f"dump mobc all local {every} mob.c.*.dump {cols}\n"
                 f"dump mobp all custom {every} mob.p.*.dump id type\n")
        deck.write_text(deck.read_text().replace("variable maxsteps", extra + "variable maxsteps", 1))
        info = drv.run(scene, work, timeout=timeout, log_path=work / "log.txt")
        friction = _friction(deck.read_text())
        rows = []
        steps = sorted(int(p.name.split(".")[2]) for p in work.glob("mob.c.*.dump"))
        for step in steps:
            types = _types(_entries(work / f"mob.p.{step}.dump", "atoms"))
            c = _entries(work / f"mob.c.{step}.dump", "local")
            if len(c):
                rows.append({"step": step, **mobilized(c, types, friction)})
        types = _types(_entries(work / drv.PARTICLE_DUMP, "atoms"))
        rows.append({"step": info["steps"], "final": True,
                     **mobilized(_entries(work / drv.CONTACT_DUMP, "local"), types, friction)})
        base = {"mixture": mixture, "n": n, "seed": seed, "steps": info["steps"]}
        return [{**base, **r} for r in rows]
    finally:
        shutil.rmtree(work, ignore_errors=True)


def _types(atoms: np.ndarray) -> dict[int, int]:
    return dict(zip(atoms[:, 0].astype(int), atoms[:, 1].astype(int)))


def _friction(deck: str) -> np.ndarray:
    """Friction matrix the rendered deck gives LIGGGHTS (its coefficientFriction line)."""
    line = next(l for l in deck.splitlines() if "coefficientFriction peratomtypepair" in l)
    words = line.split()
    k = words.index("peratomtypepair")
    ntypes = int(words[k + 1])
    return np.array([float(w) for w in words[k + 2:k + 2 + ntypes * ntypes]]).reshape(ntypes, ntypes)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mixture", default="R4-F40")
    ap.add_argument("--n", type=int, default=3000)
    ap.add_argument("--seed", type=int, default=4)
    ap.add_argument("--every", type=int, default=10000)
    ap.add_argument("--timeout", type=float, default=1200)
    ap.add_argument("--json", type=Path, required=True, help="JSON lines, appended")
    a = ap.parse_args(argv)
    a.json.parent.mkdir(parents=True, exist_ok=True)
    for row in run(a.mixture, a.n, a.seed, a.every, a.timeout):
        print(json.dumps(row), flush=True)
        with a.json.open("a") as f:
            f.write(json.dumps(row) + "\n")


if __name__ == "__main__":
    main()
