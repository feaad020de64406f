"""The parallel-column expression against the network on real DEM packings.

For a monodisperse glass packing and glass/rubber mixtures at size ratios
0.25, 1 and 4 (F = 0.5), made with LIGGGHTS and YADE, compare the solid-phase
network ETC (law ``bob``, Hertz radius, vacuum, periodic cell: the setting the
expression models) with

* the parallel-column closed form (measured phi, Z_ab, strain from the mean overlap),
* the contact-list (affine) form on the packing's own contacts,
* the stress-controlled Hertz variant,
* the series-parallel estimate,

and time each (the expression in microseconds, the network in milliseconds to
seconds).  Writes the table to docs/benchmarks.md, section
"Parallel-column expression against the network", between the markers
``<!-- begin generated: analytic_vs_network -->`` and its end marker.

Usage::

    .venv/bin/python benchmarks/analytic_vs_network.py [--engines liggghts,yade] [--workdir DIR]
"""

from __future__ import annotations

import argparse
import copy
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from benchmarks._common import provenance, replace_block  # noqa: E402

SECTION = "Parallel-column expression against the network"
#: name of the generated block (between markers) in docs/benchmarks.md
BLOCK = "analytic_vs_network"

GLASS = {"uniform": [2.12e-4, 3.0e-4]}
CASES = {
    # name: (rubber diameter or None for glass only, F, particles)
    "mono": (None, 1.0, 800),
    "R0.25": ({"value": 1.12e-4}, 0.5, 1500),
    "R1": ({"uniform": [2.5e-4, 3.0e-4]}, 0.5, 800),
    "R4": ({"uniform": [8.5e-4, 1.13e-3]}, 0.5, 1000),
}


def scene_dict(name, engine, seed=1):
    rub, F, n = CASES[name]
    comps = [{"material": "glass", "volume_fraction": F, "diameter": copy.deepcopy(GLASS)}]
    if rub is not None:
        comps.append({"material": "rubber", "volume_fraction": 1 - F, "diameter": copy.deepcopy(rub)})
    return {"name": f"pc-{name}-{engine}", "engine": engine, "seed": seed, "particles": n,
            "boundary": "periodic",
            "materials": {"glass": {"preset": "glass-bead"}, "rubber": {"preset": "rubber"}},
            "components": comps, "compression": {"pressure": 1.0e4, "tolerance": 0.02}}


def timed(fn, repeat=1):
    t0 = time.perf_counter()
    for _ in range(repeat):
        out = fn()
    return out, (time.perf_counter() - t0) / repeat


def compare(packing):
    """Network and analytic values (zz and mean of the diagonal) for one packing."""
    from pyetc.analytic import inputs as inp
    from pyetc.analytic import parallel_column as pc
    from pyetc.etc import solve_periodic
    from pyetc.network import build_network

    def network():
        net = build_network(packing, "bob", radius="hertz")
        return solve_periodic(packing, net)

    res, t_net = timed(network)
    meas = inp.measure(packing)
    k = packing.material_property("conductivity")
    x = np.asarray(meas["number_fractions"])
    dists = inp.size_distributions(packing)
    Zab = np.asarray(meas["coordination_matrix"])
    phi = meas["solid_fraction"]

    def closed():
        return pc.etc_tensor(meas["strain"], phi, Zab, conductivity=k, radius=dists,
                             fractions=x, contact="hertz")

    T_closed, t_closed = timed(closed, repeat=20)
    # the same with analytic (uniform) size distributions spanning each material's radii:
    # the expression as a user evaluates it from a grading curve, without a packing
    names = packing.material_names
    udist = [pc.uniform(float(packing.radii[packing.material == a].min()),
                        float(packing.radii[packing.material == a].max()) * (1 + 1e-9))
             if np.any(packing.material == a) else dists[a] for a in range(len(names))]
    T_uni, t_uni = timed(lambda: pc.etc_tensor(meas["strain"], phi, Zab, conductivity=k,
                                               radius=udist, fractions=x, contact="hertz"),
                         repeat=200)
    cl, t_cl = timed(lambda: pc.contact_list_etc(packing, conductivities=k, radius="hertz"))
    E = packing.material_property("young")
    nu = packing.material_property("poisson")
    p_mean = float(np.trace(packing.stress) / 3)
    present = x > 0
    T_sh, t_sh = timed(lambda: pc.etc_stress_hertz(p_mean, phi, Zab, conductivity=k, radius=dists,
                                                   fractions=x, young=np.where(present, E, 1.0),
                                                   poisson=np.where(present, nu, 0.0)), repeat=20)
    knet = float(np.trace(res.tensor) / 3)
    out = {"network": knet, "t_network": t_net, "phi": phi, "Z": meas["coordination"],
           "strain": meas["strain"], "n": packing.n_particles,
           "closed": float(np.trace(T_closed) / 3), "t_closed": t_closed,
           "closed_uniform": float(np.trace(T_uni) / 3), "t_closed_uniform": t_uni,
           "contact_list": float(np.trace(cl["tensor"]) / 3), "t_contact_list": t_cl,
           "series_parallel": float(np.mean(cl["lower"])),
           "stress_hertz": float(np.trace(T_sh) / 3), "t_stress_hertz": t_sh}
    return out


def _span(values, fmt, unit=""):
    """'a to b unit' (or 'a unit' when equal) of the values, formatted with ``fmt``."""
    values = [v for v in values if v == v]  # a packing made before has no DEM time: NaN
    if not values:
        return "n/a"
    lo, hi = min(values), max(values)
    a, b = format(lo, fmt), format(hi, fmt)
    return (a if a == b else f"{a} to {b}") + unit


def summary(rows):
    """What the table shows, every number computed from its rows."""
    def e(r, key):
        return 100 * (r[key] - r["network"]) / r["network"]

    mono = [r for r in rows if r["case"] == "mono"]
    mix = [r for r in rows if r["case"] != "mono"]
    out = ["What it shows (computed from the rows above):", ""]
    by_case = {}
    for r in rows:
        by_case.setdefault(r["case"], []).append(r["network"])
    spread = [100 * (max(v) - min(v)) / min(v) for v in by_case.values() if len(v) > 1]
    if spread:
        out.append(f"- The network k_eff of the engines differs by {_span(spread, '.1f', ' %')} "
                   "per case.")
    for key, name in (("contact_list", "contact-list (affine) form"),
                      ("closed", "closed form (measured phi, Z_ab, strain from the mean overlap)"),
                      ("stress_hertz", "stress-controlled Hertz variant"),
                      ("series_parallel", "series-parallel estimate")):
        parts = []
        if mono:
            parts.append(f"{_span([e(r, key) for r in mono], '+.1f', ' %')} for monodisperse glass")
        for case in sorted({r["case"] for r in mix}):
            sel = [r for r in mix if r["case"] == case]
            parts.append(f"{_span([e(r, key) for r in sel], '+.1f', ' %')} at {case}")
        above = sum(r[key] > r["network"] for r in rows)
        out.append(f"- The {name}: " + ", ".join(parts)
                   + f" against the network; above it on {above} of {len(rows)} rows.")
    if mono:
        out.append("- The monodisperse network is "
                   f"{_span([r['network'] / r['contact_list'] for r in mono], '.3f')} of the "
                   "contact-list form (mean of the diagonal).")
    out.append(
        f"- Cost per evaluation: the closed form {_span([1e3 * r['t_closed_uniform'] for r in rows], '.2f', ' ms')} "
        f"with analytic size distributions and {_span([1e3 * r['t_closed'] for r in rows], '.2f', ' ms')} "
        f"with the packing's measured radii, the contact-list form "
        f"{_span([1e3 * r['t_contact_list'] for r in rows], '.1f', ' ms')}, the network "
        f"{_span([1e3 * r['t_network'] for r in rows], '.1f', ' ms')} for "
        f"{_span([r['n'] for r in rows], 'd')} particles, and the DEM packing "
        f"{_span([r['t_dem'] for r in rows], '.0f', ' s')}.")
    return "\n".join(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--engines", default="liggghts,yade")
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--workdir", default=str(ROOT / "benchmarks" / "data" / "pc"))
    ap.add_argument("--no-write", action="store_true")
    args = ap.parse_args()
    from pyetc.engines import pack
    from pyetc.errors import EngineError
    from pyetc.packing import read_packing
    from pyetc.scene import scene_from_dict

    prov = provenance()  # before the run: the commit it started from
    wd = Path(args.workdir)
    wd.mkdir(parents=True, exist_ok=True)
    rows = []
    for engine in args.engines.split(","):
        for name in args.cases.split(","):
            path = wd / f"{name}-{engine}.h5"
            t_dem = float("nan")
            if not path.exists():
                scene = scene_from_dict(scene_dict(name, engine))
                print(f"packing {name} with {engine} ...", flush=True)
                t0 = time.perf_counter()
                try:
                    pack(scene, path)
                except EngineError as exc:
                    print(f"  failed: {exc}".splitlines()[0], flush=True)
                    rows.append({"case": name, "engine": engine, "failed": str(exc).splitlines()[0]})
                    continue
                t_dem = time.perf_counter() - t0
            p = read_packing(path)
            r = compare(p)
            r.update({"case": name, "engine": engine, "t_dem": float(p.attrs.get("wall_time", t_dem))})
            rows.append(r)
            print(f"  {name} {engine}: network {r['network']:.4g}, closed {r['closed']:.4g}, "
                  f"contact list {r['contact_list']:.4g}", flush=True)

    def err(a, b):
        return f"{(a - b) / b:+.1%}"

    lines = [*prov,
             "Solid-phase conduction only: network law `bob` with the Hertz radius, vacuum, "
             "periodic cell, k_eff = tr(k)/3; glass 1.124 and rubber 0.25 W/m K; 10 kPa; "
             "F = 0.5 for the mixtures.  Errors are (model - network)/network; times are per "
             "evaluation (the expression and the contact-list form over the packing; the "
             "network includes assembly and solve).", "",
             "| case | engine | N | phi | Z | strain | network (W/m K) | closed form | contact list (affine) | stress-Hertz | series-parallel | closed form, uniform sizes | t network (ms) | t closed form (us) | t closed form, uniform (us) | t contact list (ms) | t DEM (s) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if "failed" in r:
            # 17 columns: case, engine, the message, 14 empty cells
            lines.append(f"| {r['case']} | {r['engine']} | packing failed: {r['failed'][:80]} |" + " |" * 14)
            continue
        lines.append(
            f"| {r['case']} | {r['engine']} | {r['n']} | {r['phi']:.3f} | {r['Z']:.2f} | "
            f"{r['strain']:.2e} | {r['network']:.4g} | {err(r['closed'], r['network'])} | "
            f"{err(r['contact_list'], r['network'])} | {err(r['stress_hertz'], r['network'])} | "
            f"{err(r['series_parallel'], r['network'])} | {err(r['closed_uniform'], r['network'])} | "
            f"{1e3 * r['t_network']:.1f} | {1e6 * r['t_closed']:.0f} | {1e6 * r['t_closed_uniform']:.0f} | "
            f"{1e3 * r['t_contact_list']:.1f} | {r['t_dem']:.0f} |")
    good = [r for r in rows if "failed" not in r]
    if good:
        lines += ["", summary(good)]
    text = "\n".join(lines)
    print(text)
    failed = [r for r in rows if "failed" in r]
    if failed:
        print(f"{len(failed)} of {len(rows)} packings failed; docs/benchmarks.md not written",
              file=sys.stderr)
        raise SystemExit(1)
    if not args.no_write:
        replace_block(ROOT / "docs" / "benchmarks.md", BLOCK, text, title=SECTION)


if __name__ == "__main__":
    main()
