"""Time LIGGGHTS packings of the Lee et al. mixtures with and without each speed lever.

For every (mixture, N, configuration, seed) the deck is rendered and run on one
core; the table reports wall time, steps, porosity, coordination number and the
final mean stress, so one can see that a lever changes the cost but not the
static state (compare with the spread over seeds).  The markdown table replaces
the block between ``<!-- begin generated: bench_packing_liggghts -->`` and
``<!-- end generated: bench_packing_liggghts -->`` of docs/benchmarks.md (appended at
the end, under its own heading, if missing); the hand-written subsections of
'## Packing: LIGGGHTS' are never touched.

Usage (from the repository root)::

    .venv/bin/python benchmarks/bench_packing_liggghts.py                # default set
    .venv/bin/python benchmarks/bench_packing_liggghts.py --sizes 1000 3000 \\
        --mixtures R1-F40 R4-F40 R025-F40 --configs ref default --seeds 1 2 3 --jobs 2

Levers (configurations).  Servo gains, damping and chunk lengths are fixed per
protocol step (0.17 x the unscaled Rayleigh time), so a time-step lever changes only
how finely the same physical compression is integrated:

ref
    the deck with Lee et al.'s time step, 0.17 x Rayleigh (the default before
    2026-12-12 11:00);
default
    the deck and scene defaults: time step min(0.7 x Rayleigh, shortest Hertz contact
    period at the target pressure / 32), i.e. 0.6 t_R with glass (0.425 x Rayleigh
    until 2026-12-18 11:00: a ``default`` row recorded before then is ``tf0.425``);
tf0.425
    the default of before 2026-12-18 11:00 (0.425 t_R);
p0.5, tf0.7p0.5
    the study's rubber (Poisson 0.5 instead of the benchmarks' 0.49) at 0.425 / 0.7;
spc24
    time step min(1.0 x Rayleigh, contact period / 24) (glass 0.8 x Rayleigh);
tf0.17 ... tf1.0
    timestep_factor as named, steps_per_contact at its default;
cap0.5, cap1, cap3, cap4, cap8
    servo jam cap of 0.5 / 1 / 3 / 4 / 8 Hertz contact strains per update (default 2);
plain, damp0.3, damp3
    no viscous damping, 3e-5 / dt0, 3e-4 / dt0 (default 1e-4 / dt0);
tf0.5+damp0.3
    damp0.3 with timestep_factor 0.5;
ds10, ds100
    glass density x10 / x100 (scene engine_options.density_scale);
rubber0.1, rubber0.01, rubber10, rubber100
    rubber density x0.1 / x0.01 / x10 / x100 (the glass still sets the time step);
srv1, srv2
    the servo every integration step at the old 0.425 t_R step / every other step at
    the default step, with the jam cap doubled to keep the default's largest rate;
ds0.3, ds0.1
    glass density x0.3 / x0.1: lighter glass, a shorter step (the protocol clock stays);
glassG0.1
    glass shear modulus x0.1 (not a mass lever: it changes the material; measured to
    see which contacts set the creep time of R_D 4);
glassG0.5, glassG0.25
    glass shear modulus x0.5 / x0.25 (1.45e10 / 7.25e9 Pa): milder softening of the
    material that sets the step, judged with its contact radii corrected (below);
ub3e-3, ub1e-2
    equilibrium criterion: unbalanced force ratio below 3e-3 / 1e-2 (default 1e-3).

Every run also reports the network k_eff of the packing (periodic cell; ``bob`` in
vacuum and ``yun-evans`` in air), so a lever can be judged by what pyetc computes.
A config that softens a material (overrides its ``shear_modulus``) also reports both
k_eff with every contact radius corrected to the real material (``k_solid_corr``,
``k_air_corr``): a Hertz contact under a given force has a ~ (F / E*)^(1/3), so
a_real = a_sim (E*_sim / E*_real)^(1/3) per pair, 1/E* = (1 - nu_i^2)/E_i +
(1 - nu_j^2)/E_j (docs/physics spec, section 6).  Only the contact radii are
corrected: yun-evans' gaps and near contacts are the softened packing's.  For every
other config the corrected values equal the uncorrected ones (factor 1).
``benchmarks/summarize_packing.py`` turns the ``--json`` rows into tables with the
shift of every lever against a reference in units of the seed spread.

Mixtures are named R<rubber>-F<percent glass by volume>, rubber R1 (0.25-0.3 mm),
R4 (0.85-1.13 mm), R025 (0.112 mm), R013 (0.13 mm); F100 is glass only (the rubber name is
still required, e.g. R1-F100, but no rubber enters the scene), F0 rubber only.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import dataclasses
import datetime
import json
import os
import platform
import re
import resource
import shutil
import statistics
import sys
import tempfile
import time
import traceback
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from benchmarks._common import (command_line, failure_line, one_line, refuse_partial,  # noqa: E402
                                replace_block)
from pyetc import laws  # noqa: E402
from pyetc.analytic.parallel_column import effective_modulus  # noqa: E402
from pyetc.engines import liggghts as drv  # noqa: E402
from pyetc.etc import solve_periodic  # noqa: E402
from pyetc.network import build_network, edge_conductances  # noqa: E402
from pyetc.errors import ConfigError, EngineError  # noqa: E402
from pyetc.materials import young_modulus  # noqa: E402
from pyetc.scene import scene_from_dict  # noqa: E402

RUBBER = {"R1": [2.5e-4, 3.0e-4], "R4": [8.5e-4, 1.13e-3], "R025": [1.12e-4, 1.12e-4],
          "R013": [1.3e-4, 1.3e-4]}
#: name: (deck options, scene engine_options, scene compression overrides[, rubber
#: material overrides[, glass material overrides]])
CONFIGS = {
    "ref": ({}, {"timestep_factor": 0.17}, {}),
    "default": ({}, {}, {}),
    "cap0.5": ({"cap_share": 0.5}, {}, {}),
    "cap1": ({"cap_share": 1.0}, {}, {}),
    "cap8": ({"cap_share": 8.0}, {}, {}),
    # the jam cap raised at the 0.6 t_R step (servo every step): 1.5 x / 2 x the default
    "cap3": ({"cap_share": 3.0}, {}, {}),
    "cap4": ({"cap_share": 4.0}, {}, {}),
    "plain": ({"damping_per_step": 0.0}, {}, {}),
    "damp0.3": ({"damping_per_step": 3e-5}, {}, {}),
    "damp3": ({"damping_per_step": 3e-4}, {}, {}),
    # damp0.3 at timestep_factor 0.5 (removed in f841aac; docs/benchmarks.md's 2026-12-12
    # commands use it)
    "tf0.5+damp0.3": ({"damping_per_step": 3e-5}, {"timestep_factor": 0.5}, {}),
    "ds10": ({}, {"density_scale": 10.0}, {}),
    "ds100": ({}, {"density_scale": 100.0}, {}),
    "tf0.17": ({}, {"timestep_factor": 0.17}, {}),
    "tf0.35": ({}, {"timestep_factor": 0.35}, {}),
    "tf0.5": ({}, {"timestep_factor": 0.5}, {}),
    "tf0.7": ({}, {"timestep_factor": 0.7}, {}),
    # the default step until 2026-12-18 11:00
    "tf0.425": ({}, {"timestep_factor": 0.425}, {}),
    "tf1.0": ({}, {"timestep_factor": 1.0}, {}),
    # tf0.7 with the jam cap held at the default's strain rate: tf0.7's step (0.6 t_R,
    # 3.54 protocol steps) makes the servo act every step, so a cap of 2 Hertz strains
    # per update would allow 5 / 3.54 = 1.41 x the default's rate
    "tf0.7c": ({"cap_share": 2.0 * 3.535 / 5.0}, {"timestep_factor": 0.7}, {}),
    # the old default step, 0.425 t_R, with the servo every integration step (2.5 instead
    # of 5 protocol steps; deform_every 2 protocol steps rounds to 1 step): tf0.7's
    # denser servo sampling and 2 x the jam cap's strain rate without its longer step
    "srv1": ({"deform_every": 2}, {"timestep_factor": 0.425}, {}),
    "srv1p0.5": ({"deform_every": 2}, {"timestep_factor": 0.425}, {}, {"poisson": 0.5}),
    # at the default 0.6 t_R step: the servo every 2 integration steps (8 protocol steps
    # round to 2.26 -> 2) instead of every step, with the jam cap doubled so that the
    # largest strain rate stays the default's; halves the servo's variable evaluations
    "srv2": ({"deform_every": 8, "cap_share": 4.0}, {}, {}),
    "spc24": ({}, {"timestep_factor": 1.0, "steps_per_contact": 24}, {}),
    # hand over from the servo to relaxation at this multiple of the unbalanced threshold
    "suf5": ({"servo_unbalanced_factor": 5.0}, {}, {}),
    "suf20": ({"servo_unbalanced_factor": 20.0}, {}, {}),
    # neighbour skin as a share of the smallest diameter (default 0.3)
    "skin0.1": ({"skin_share": 0.1}, {}, {}),
    "skin0.2": ({"skin_share": 0.2}, {}, {}),
    # rubber 10 x / 100 x lighter (1050 kg/m^3 in the preset): the glass still sets the step
    "rubber0.1": ({}, {}, {}, {"density": 105.0}),
    "rubber0.01": ({}, {}, {}, {"density": 10.5}),
    # rubber 10 x / 100 x heavier
    "rubber10": ({}, {}, {}, {"density": 10500.0}),
    "rubber100": ({}, {}, {}, {"density": 105000.0}),
    "ds0.3": ({}, {"density_scale": 0.3}, {}),
    "ds0.1": ({}, {"density_scale": 0.1}, {}),
    "glassG0.1": ({}, {}, {}, {}, {"shear_modulus": 2.9e9}),
    # milder softening of the glass (preset 2.9e10 Pa), k_eff also with corrected radii
    "glassG0.5": ({}, {}, {}, {}, {"shear_modulus": 1.45e10}),
    "glassG0.25": ({}, {}, {}, {}, {"shear_modulus": 7.25e9}),
    # the study's rubber (the preset's Poisson ratio 0.5 instead of the benchmarks' 0.49),
    # at the old default step (it ran as the default on 2026-12-18) and at the new one
    "p0.5": ({}, {"timestep_factor": 0.425}, {}, {"poisson": 0.5}),
    "tf0.7p0.5": ({}, {"timestep_factor": 0.7}, {}, {"poisson": 0.5}),
    "ub3e-3": ({}, {}, {"unbalanced": 3e-3}),
    "ub1e-2": ({}, {}, {"unbalanced": 1e-2}),
    # denser random cloud before the servo compression (default 0.15)
    "phi0.25": ({}, {}, {"initial_solid_fraction": 0.25}),
    "phi0.3": ({}, {}, {"initial_solid_fraction": 0.3}),
}
#: material fields whose override makes a config soften a material: k_eff is then also
#: computed with the contact radii of the material without that override
SOFTENING_FIELDS = ("shear_modulus",)
#: the generated block of docs/benchmarks.md (between its markers) and the heading it
#: gets when the script appends it
BLOCK = "bench_packing_liggghts"
TITLE = "Packing: LIGGGHTS, latest run of bench_packing_liggghts.py"


def mixture_scene(mix, n, seed, engine_options=None, tolerance=0.01, boundary="periodic",
                  compression=None, rubber=None, glass=None):
    """Lee et al. mixture 'R<rd>-F<percent glass>' with N particles."""
    m = re.fullmatch(r"(R1|R4|R025|R013)-F(\d+)", mix)
    if not m:
        raise SystemExit(f"unknown mixture {mix!r}; use e.g. R1-F40, R4-F0, R025-F100")
    rd, f = m.group(1), int(m.group(2)) / 100.0
    comps = []
    if f > 0:
        comps.append({"material": "glass", "volume_fraction": f,
                      "diameter": {"uniform": [2.12e-4, 3.0e-4]}})
    if f < 1:
        lo, hi = RUBBER[rd]
        comps.append({"material": "rubber", "volume_fraction": round(1 - f, 10),
                      "diameter": {"value": lo} if lo == hi else {"uniform": [lo, hi]}})
    return scene_from_dict({
        "name": f"bench-{mix}-N{n}-s{seed}", "engine": "liggghts", "seed": seed, "particles": n,
        "boundary": boundary,
        "materials": {"glass": {"preset": "glass-bead", **(glass or {})},
                      "rubber": {"preset": "rubber", "poisson": 0.49, **(rubber or {})}},
        "components": comps,
        "compression": {"pressure": 1.0e4, "tolerance": tolerance, **(compression or {})},
        "engine_options": dict(engine_options or {}),
    })


def run_one(mix, n, config, seed, timeout, tolerance=0.01, boundary="periodic"):
    opts, eng, comp, *mats = CONFIGS[config]
    scene = mixture_scene(mix, n, seed, eng, tolerance, boundary, comp, *mats)
    work = Path(tempfile.mkdtemp(prefix="bench-liggghts-"))
    keep = False
    try:
        drv.render(scene, work, options=opts)
        t0 = time.monotonic()
        # CPU time of the engine process: less inflated than wall time when colleagues'
        # jobs share the cores
        ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        try:
            info = drv.run(scene, work, timeout=timeout, log_path=work / "log.txt")
        except EngineError as exc:
            # the work directory (deck, log) is kept: the failure message points to it
            keep = True
            return {"error": type(exc).__name__, "message": one_line(exc),
                    "log": str(exc.log or work / "log.txt"), "wall": time.monotonic() - t0}
        ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (ru1.ru_utime + ru1.ru_stime) - (ru0.ru_utime + ru0.ru_stime)
        p = drv.read_output(work, scene=scene)
        k_solid, k_air = conductivities(p)
        real = mixture_scene(mix, n, seed, eng, tolerance, boundary, comp,
                             *real_overrides(mats))
        k_solid_corr, k_air_corr = conductivities(p, real_materials=real.materials)
        return {"wall": info["wall"], "cpu": cpu, "steps": info["steps"], "porosity": p.porosity(),
                "us": 1e6 * cpu / info["steps"] / p.n_particles,
                "Z": p.coordination(), "P": info["pressure"], "unb": info["unbalanced"],
                "k_solid": k_solid, "k_air": k_air,
                "k_solid_corr": k_solid_corr, "k_air_corr": k_air_corr}
    finally:
        if not keep:
            shutil.rmtree(work, ignore_errors=True)


def failure_report(results):
    """Lines naming each failed run, its error and the log it left (kept on disk)."""
    return [failure_line(f"{mix} N {n} {cfg} seed {seed}", r.get("message", r["error"]),
                         r.get("log"))
            for (mix, n, cfg, seed), r in results.items() if "error" in r]


def real_overrides(mats):
    """A config's (rubber, glass) material overrides without the softening fields."""
    return [{k: v for k, v in (m or {}).items() if k not in SOFTENING_FIELDS} for m in mats]


def radius_factor(sim_materials, real_materials):
    """(M, M) array of a_real / a_sim = (E*_sim / E*_real)^(1/3) per material pair.

    ``sim_materials`` is the packing's list of (name, record) (the engine's, possibly
    softened, materials); ``real_materials`` maps the same names to the real records.
    E* of each pair from :func:`pyetc.analytic.parallel_column.effective_modulus`, E
    from G and nu (:func:`pyetc.materials.young_modulus`);
    exactly 1 for a pair whose materials are unchanged.
    """
    def pair_moduli(records):
        # E from G, which is what a config overrides (a record's 'young' could be stale)
        E = np.array([young_modulus(float(r["shear_modulus"]), float(r["poisson"]))
                      for r in records])
        nu = np.array([float(r["poisson"]) for r in records])
        return effective_modulus(E[:, None], nu[:, None], E[None, :], nu[None, :])

    sim = pair_moduli([rec for _, rec in sim_materials])
    real = pair_moduli([real_materials[name] for name, _ in sim_materials])
    return np.cbrt(sim / real)


def rescaled_network(packing, net, scale):
    """``net`` with its contact radii times ``scale`` (per edge) and H recomputed.

    The same law, conductivities, chi and fluid as :func:`build_network` used
    (read from ``net.params``, through :func:`pyetc.network.edge_conductances`);
    overlaps, gaps and near contacts are unchanged.
    """
    prm = net.params
    a = net.a * scale
    k = np.array([prm["conductivity"][name] for name in packing.material_names])
    mi, mj = packing.material[net.i], packing.material[net.j]
    chi = laws.chi_matrix(packing.materials, prm["chi"] or None)
    H = edge_conductances(prm["law"], a, packing.radii[net.i], packing.radii[net.j], k[mi],
                          k[mj], -net.overlap, chi=chi[mi, mj], kf=prm["fluid_conductivity"])
    return dataclasses.replace(net, a=a, H=H)


def conductivities(packing, real_materials=None):
    """Network k_eff (W/(m K)), periodic cell: 'bob' in vacuum and 'yun-evans' in air.

    The first is the pipeline's fitted quantity (variant ``solid``), the second its
    default ETC; both show whether a lever changes what pyetc is used for.  With
    ``real_materials`` ({name: record}), every contact radius is first corrected from
    the packing's materials to these (:func:`radius_factor`).
    """
    k = []
    for law in ("bob", "yun-evans"):
        try:
            net = build_network(packing, law)
            if real_materials is not None:
                f = radius_factor(packing.materials, real_materials)
                scale = f[packing.material[net.i], packing.material[net.j]]
                if np.any(scale != 1.0):
                    net = rescaled_network(packing, net, scale)
            k.append(solve_periodic(packing, net).k_eff)
        except ConfigError as exc:
            # a cell that holds its contacts but not the law's effective zone (a small
            # N of fine rubber): no k_eff for this law, shown as '-'
            if exc.field != "epsilon":
                raise
            k.append(None)
    return k


def _run_star(args):
    return run_one(*args)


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
    out = ["| mixture | N | config | seeds ok/run | wall (s) | CPU (s) | steps | µs CPU/(particle step) "
           "| porosity | Z | P (Pa) | k solid (W/m/K) | k air (W/m/K) | failed |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for (mix, n, cfg), res in rows.items():
        ok = [r for r in res if "error" not in r]
        bad = [r["error"] for r in res if "error" in r]
        out.append("| " + " | ".join([
            mix, str(n), cfg, f"{len(ok)}/{len(res)}",
            fmt([r["wall"] for r in ok], 1), fmt([r["cpu"] for r in ok], 1),
            fmt([r["steps"] for r in ok], 0),
            fmt([r["us"] for r in ok], 2),
            fmt([r["porosity"] for r in ok], 4), fmt([r["Z"] for r in ok], 2),
            fmt([r["P"] for r in ok], 0), fmt([r.get("k_solid") for r in ok], 4),
            fmt([r.get("k_air") for r in ok], 4), ", ".join(bad) or "-"]) + " |")
    return "\n".join(out)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 3000])
    ap.add_argument("--mixtures", nargs="+", default=["R1-F40"])
    ap.add_argument("--tolerance", type=float, default=0.01, help="pressure tolerance (share)")
    ap.add_argument("--boundary", default="periodic", choices=["periodic", "walls"])
    ap.add_argument("--configs", nargs="+", default=list(CONFIGS), choices=list(CONFIGS))
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--timeout", type=float, default=600.0, help="per run, s")
    ap.add_argument("--jobs", type=int, default=1,
                    help="runs at once, one engine process each (at most the idle cores)")
    ap.add_argument("--out", default=str(ROOT / "docs" / "benchmarks.md"))
    ap.add_argument("--note", default="", help="free text added under the table")
    ap.add_argument("--json", default=None,
                    help="append one JSON line per run to this file (raw results)")
    ap.add_argument("--no-write", action="store_true",
                    help="print the table only; leave docs/benchmarks.md alone")
    args = ap.parse_args(argv)
    for mix in args.mixtures:
        # an unknown name stops here, not in a worker after the other runs have been made
        mixture_scene(mix, args.sizes[0], args.seeds[0])
    keys = [(mix, n, cfg, seed) for mix in args.mixtures for n in args.sizes
            for cfg in args.configs for seed in args.seeds]
    jobs = [(mix, n, cfg, seed, args.timeout, args.tolerance, args.boundary)
            for mix, n, cfg, seed in keys]
    results = {}
    with concurrent.futures.ProcessPoolExecutor(max(1, args.jobs)) as pool:
        futures = {pool.submit(_run_star, job): key for key, job in zip(keys, jobs)}
        for fut in concurrent.futures.as_completed(futures):
            (mix, n, cfg, seed) = futures[fut]
            try:
                r = fut.result()
            except Exception as exc:  # noqa: BLE001
                # an unexpected error (a bug) in one run: record it as failed and keep the
                # other runs, instead of a traceback once every run has been made
                traceback.print_exception(exc)
                r = {"error": type(exc).__name__, "message": one_line(exc),
                     "wall": float("nan")}
            results[(mix, n, cfg, seed)] = r
            print(mix, n, cfg, seed, r, flush=True)
            if args.json:
                with open(args.json, "a") as fh:
                    fh.write(json.dumps({"mixture": mix, "N": n, "config": cfg, "seed": seed,
                                         "tolerance": args.tolerance, "boundary": args.boundary,
                                         "jobs": args.jobs,
                                         "date": datetime.datetime.now().isoformat(
                                             timespec="seconds"), **r}) + "\n")
    rows = {}
    for key in keys:
        rows.setdefault(key[:3], []).append(results[key])
    # shell-quoted, so that a --note with spaces can be pasted back
    cmd = command_line([sys.argv[0]] + (list(argv) if argv is not None else sys.argv[1:]))
    text = "\n".join([
        f"- date: {datetime.date.today().isoformat()}",
        f"- machine: {machine()}",
        f"- LIGGGHTS {drv.version()}, one MPI rank per run; {args.jobs} run(s) at once",
        f"- command: `{cmd.strip()}`",
        f"- boundary {args.boundary}, timeout {args.timeout:g} s per run; " + settings(args),
        "  mean ± standard deviation over the seeds that succeeded (seeds ok/run); porosity "
        "and Z from the dumped geometry.",
        "", table(rows), "", args.note,
    ])
    print(text)
    # the means of the table are over the runs that succeeded only: not a result
    if refuse_partial(failure_report(results), len(results)):
        return 1
    if not args.no_write:
        replace_block(args.out, BLOCK, text, title=TITLE)
    return 0


def settings(args):
    """The compression settings the run's configurations used, read from their scenes."""
    seen = {}
    for cfg in args.configs:
        _, eng, comp, *mats = CONFIGS[cfg]
        c = mixture_scene(args.mixtures[0], args.sizes[0], args.seeds[0], eng, args.tolerance,
                          args.boundary, comp, *mats).compression
        key = (float(c["pressure"]), float(c["tolerance"]), float(c["unbalanced"]))
        seen.setdefault(key, []).append(cfg)
    parts = [f"target {p / 1e3:g} kPa, pressure tolerance {t * 100:g} %, unbalanced force "
             f"ratio < {u:g} after relaxation" + (f" ({', '.join(c)})" if len(seen) > 1 else "")
             for (p, t, u), c in seen.items()]
    return "; ".join(parts) + ";"


if __name__ == "__main__":
    sys.exit(main())
