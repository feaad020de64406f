"""Benchmark: YADE packings of Lee et al. glass/rubber scenes, with and without speed levers.

Each case renders, runs, imports and checks one packing as
:func:`pyetc.engines.pack` does and records wall and CPU time, steps, time
step, porosity, coordination number, stress and largest overlap.  The cases
(:data:`CASES`) switch one lever at a time against the driver's defaults
(docs/engines-yade.md):

density     glass density factor (none, the default; x100, x1000, or "auto", the
            driver's own choice until 2026-12-12 16:40); no gravity, so the static
            state does not depend on mass;
damping     Cundall local damping of NewtonIntegrator (0.2, the default until
            2026-12-18 19:15: "local0.2"); "viscous" the LIGGGHTS deck's drag
            instead (the default since), which damps the velocity relative to the
            cell's flow;
morton      bodies stored along a Morton curve;
gain, ki    servo gains;
release     unbalanced force (x the scene threshold) at which the servo lets go;
dense       initial random placement at a higher solid fraction;
verlet      collider sweep distance;
check       steps between servo updates (Python callbacks);
j2          two OpenMP threads;
nodamp      contacts without the viscous damping of the materials' restitution;
tf          integration step: timestep_factor (Rayleigh bound) with the protocol
            clock fixed (servo interval, gas-phase rate and relaxation per
            0.17 x Rayleigh); "tf0.17" is the step before 2026-12-12 11:00,
            "default" min(0.7 x Rayleigh, contact period / 32) since 2026-12-18
            14:00 (0.425 x Rayleigh before: a "default" row recorded earlier is
            "tf0.425u"); "tf0.17u" the 0.17 step with unscaled masses (the shipped
            driver without the lever);
ub          equilibrium criterion (compression.unbalanced of the scene).

Every row also carries the network k_eff of the packing (periodic cell, ``bob``
in vacuum and ``yun-evans`` in air); ``benchmarks/summarize_packing.py`` turns the
JSON into tables with the shift of each case against a reference in units of the
seed spread.  ``--jobs 2`` runs two packings at once (one per core).

The results go to ``docs/benchmarks.md`` between the markers
``<!-- begin generated: bench_packing_yade -->`` and
``<!-- end generated: bench_packing_yade -->`` (appended at the end, under its own
heading, if missing; the hand-written subsections of ``## Packing: YADE`` are never
touched; the file is re-read right before writing) and to a JSON file.

Examples
--------
Full matrix (hours on one core)::

    .venv/bin/python benchmarks/bench_packing_yade.py --n 1000 3000 --rd 1 4 0.25 --seeds 1 2 3

Quick check of the default settings::

    .venv/bin/python benchmarks/bench_packing_yade.py --n 1000 --rd 1 --cases default
"""

from __future__ import annotations

import argparse
import concurrent.futures
import datetime
import json
import os
import shutil
import sys
import tempfile
import time
import traceback
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
# the checkout this script lives in, not whichever one the venv's editable install
# points to (a benchmark run from a snapshot copy must measure the snapshot's code)
sys.path.insert(0, str(ROOT))

from benchmarks._common import (command_line, failure_line, git_commit, machine,  # noqa: E402
                                one_line, refuse_partial, replace_block)
from pyetc.engines import check_packing, overlap_fraction  # noqa: E402
from pyetc.engines import yade as Y  # noqa: E402
from pyetc.errors import ConfigError, EngineError, PackingError  # noqa: E402
from pyetc.etc import solve_periodic  # noqa: E402
from pyetc.network import build_network  # noqa: E402
from pyetc.scene import scene_from_dict  # noqa: E402

DOC = ROOT / "docs" / "benchmarks.md"
#: the generated block of docs/benchmarks.md (between its markers) and the heading it
#: gets when the script appends it
BLOCK = "bench_packing_yade"
TITLE = "Packing: YADE, latest run of bench_packing_yade.py"

#: Lever settings: ``density`` is the glass density factor (None: the scene's,
#: no scaling; "auto": :meth:`pyetc.scene.Scene.density_scales`), ``servo`` are
#: overrides of :data:`pyetc.engines.yade.DEFAULT_SERVO`, ``phi0`` the initial
#: solid fraction, ``threads`` the OpenMP threads.  "default" is the driver as
#: shipped; "old" the settings of the first version (glass x100, servo let go at
#: unbalanced < 0.5 x threshold, fixed 2000-step relaxation before the check).
#: The LIGGGHTS deck's damping: drag 1e-4 per protocol step, no local damping (the
#: driver's default since 2026-12-18 19:15).
DRAG = {"damping": 0.0, "viscous_per_step": 1e-4}

CASES = {
    "default": {"density": None, "servo": {}, "phi0": 0.15},
    # the driver's automatic glass mass scaling, its default until 2026-12-12 16:40; the
    # levers below were measured on top of it (their commands in docs/benchmarks.md
    # reproduce those runs), so they keep it
    "auto": {"density": "auto", "servo": {}, "phi0": 0.15},
    "old": {"density": 100.0, "servo": {"release_unbalanced": 0.5, "damping": 0.7},
            "phi0": 0.15},
    # levers against the damping-0.7 settings used before damping 0.2 became the default
    "damping0.7": {"density": "auto", "servo": {"damping": 0.7}, "phi0": 0.15},
    "d0.7-release50": {"density": "auto", "servo": {"damping": 0.7, "release_unbalanced": 50.0},
                       "phi0": 0.15},
    "d0.7-noscale": {"density": 1.0, "servo": {"damping": 0.7}, "phi0": 0.15},
    "d0.7-x100": {"density": 100.0, "servo": {"damping": 0.7}, "phi0": 0.15},
    "d0.7-x1000": {"density": 1000.0, "servo": {"damping": 0.7}, "phi0": 0.15},
    "damping0.9": {"density": "auto", "servo": {"damping": 0.9}, "phi0": 0.15},
    "damping0.4": {"density": "auto", "servo": {"damping": 0.4}, "phi0": 0.15},
    "damping0.2": {"density": "auto", "servo": {"damping": 0.2}, "phi0": 0.15},
    "damping0.1": {"density": "auto", "servo": {"damping": 0.1}, "phi0": 0.15},
    "noscale": {"density": 1.0, "servo": {}, "phi0": 0.15},
    "x100": {"density": 100.0, "servo": {}, "phi0": 0.15},
    "dense0.3": {"density": "auto", "servo": {}, "phi0": 0.3},
    "verlet0.5": {"density": "auto", "servo": {"verlet_dist": -0.5}, "phi0": 0.15},
    "check300": {"density": "auto", "servo": {"check_interval": 300}, "phi0": 0.15},
    "j2": {"density": "auto", "servo": {}, "phi0": 0.15, "threads": 2},
    # integration step (scene engine_options.timestep_factor) with the protocol clock
    # fixed: servo interval, gas-phase rate and relaxation follow physical time
    "tf0.17": {"density": "auto", "servo": {}, "phi0": 0.15, "tf": 0.17},
    "tf0.35": {"density": "auto", "servo": {}, "phi0": 0.15, "tf": 0.35},
    "tf0.5": {"density": "auto", "servo": {}, "phi0": 0.15, "tf": 0.5},
    "tf0.7": {"density": "auto", "servo": {}, "phi0": 0.15, "tf": 0.7},
    "tf0.5-dense0.3": {"density": "auto", "servo": {}, "phi0": 0.3, "tf": 0.5},
    # contacts without the viscous damping of the restitution coefficient (the
    # driver before 2026-12-12 14:30 ignored the materials' restitution)
    "nodamp": {"density": "auto", "servo": {"contact_damping": False}, "phi0": 0.15},
    # gas-phase strain cap per protocol step (default 5e-5)
    "gas2": {"density": "auto", "servo": {"rate_gas": 1e-4}, "phi0": 0.15},
    "gas4": {"density": "auto", "servo": {"rate_gas": 2e-4}, "phi0": 0.15},
    # the servo's strain estimate: materials combined geometrically / arithmetically
    "mixgeo": {"density": "auto", "servo": {"strain_mix": "geometric"}, "phi0": 0.15},
    "mixarith": {"density": "auto", "servo": {"strain_mix": "arithmetic"}, "phi0": 0.15},
    # the servo lets go at this multiple of the unbalanced threshold (default 5)
    "release20": {"density": "auto", "servo": {"release_unbalanced": 20.0}, "phi0": 0.15},
    "release100": {"density": "auto", "servo": {"release_unbalanced": 100.0}, "phi0": 0.15},
    # servo gains: Newton-step share and integral gain (defaults 1.0 and 0.05)
    # bodies stored along a Morton curve of their positions (default: placement order)
    "morton": {"density": "auto", "servo": {"spatial_order": True}, "phi0": 0.15},
    "gain0.5": {"density": "auto", "servo": {"gain": 0.5}, "phi0": 0.15},
    "ki0.02": {"density": "auto", "servo": {"integral_gain": 0.02}, "phi0": 0.15},
    "ki0": {"density": "auto", "servo": {"integral_gain": 0.0}, "phi0": 0.15},
    "gain0.5-ki0.02": {"density": "auto", "servo": {"gain": 0.5, "integral_gain": 0.02},
                       "phi0": 0.15},
    "gain2": {"density": "auto", "servo": {"gain": 2.0}, "phi0": 0.15},
    "ki0.1": {"density": "auto", "servo": {"integral_gain": 0.1}, "phi0": 0.15},
    "ki0.2": {"density": "auto", "servo": {"integral_gain": 0.2}, "phi0": 0.15},
    # servo update every 50 protocol steps (default 100)
    "check50": {"density": "auto", "servo": {"check_interval": 50}, "phi0": 0.15},
    # local (Cundall) damping 0 / 0.05 with contact damping on, unscaled masses
    "damping0": {"density": None, "servo": {"damping": 0.0}, "phi0": 0.15},
    "damping0.05": {"density": None, "servo": {"damping": 0.05}, "phi0": 0.15},
    # the LIGGGHTS deck's damping: viscous drag 1e-4 per protocol step, no local damping
    "viscous": {"density": None, "servo": dict(DRAG), "phi0": 0.15},
    "viscous+local": {"density": None, "servo": {"viscous_per_step": 1e-4}, "phi0": 0.15},
    # Lee et al.'s 0.17 x Rayleigh step with unscaled masses: the time-step lever of the
    # shipped driver switched off (tf0.17 above keeps the old automatic glass scaling)
    "tf0.17u": {"density": None, "servo": {}, "phi0": 0.15, "tf": 0.17},
    # the LIGGGHTS lead of 2026-12-18 on the shipped driver: asks for 0.7 t_R, gets
    # min(0.7 t_R, contact period / 32) = 0.6 t_R for every class with glass
    "tf0.7u": {"density": None, "servo": {}, "phi0": 0.15, "tf": 0.7},
    # the shipped driver's step until 2026-12-18 14:00
    "tf0.425u": {"density": None, "servo": {}, "phi0": 0.15, "tf": 0.425},
    # the servo holds the cell until the unbalanced force is at the scene's threshold
    # (release_unbalanced 1 instead of 5), as the LIGGGHTS deck hands over
    "release1": {"density": None, "servo": {"release_unbalanced": 1.0}, "phi0": 0.15},
    # equilibrium criterion: unbalanced force ratio below 3e-3 / 1e-2 (scene default 1e-3)
    "ub3e-3": {"density": None, "servo": {}, "phi0": 0.15, "unbalanced": 3e-3},
    "ub1e-2": {"density": None, "servo": {}, "phi0": 0.15, "unbalanced": 1e-2},
    # the shipped driver's damping until 2026-12-18 19:15: local damping 0.2, no drag
    "local0.2": {"density": None, "servo": {}, "phi0": 0.15},
    # on the shipped drag: the servo held until the unbalanced force is at the scene's
    # threshold (release 1 instead of 5) / a servo update every 50 protocol steps
    "drag-release1": {"density": None, "servo": {**DRAG, "release_unbalanced": 1.0}, "phi0": 0.15},
    "drag-check50": {"density": None, "servo": {**DRAG, "check_interval": 50}, "phi0": 0.15},
}

#: NewtonIntegrator damping 0.2 without drag, the driver's default until 2026-12-18
#: 19:15 (then the LIGGGHTS deck's drag, "viscous").  Every case but "default" was
#: measured on it and keeps it unless it sets damping or drag itself, so that the
#: commands in docs/benchmarks.md reproduce their rows.
PREVIOUS_DAMPING = {"damping": 0.2, "viscous_per_step": 0.0}
for _name, _cfg in CASES.items():
    if _name != "default":
        _cfg["servo"] = {**PREVIOUS_DAMPING, **_cfg["servo"]}

# measured on the shipped damping (the drag), so added after the loop above
CASES.update({
    # heavier spins (each sphere's moment of inertia x 2.5 / x 5 / x 10, set in the
    # rendered deck by edit_inertia) with a longer step: 0.9 or 1.0 t_R (timestep_factor
    # is at most 1), the contact bound at 21 or 16 steps per Hertz period instead of 32;
    # I1-*: the longer step alone
    "I5-tf1.0": {"density": None, "servo": {}, "phi0": 0.15, "inertia": 5.0,
                 "tf": 1.0, "spc": 16},
    "I10-tf1.0": {"density": None, "servo": {}, "phi0": 0.15, "inertia": 10.0,
                  "tf": 1.0, "spc": 16},
    "I2.5-tf0.9": {"density": None, "servo": {}, "phi0": 0.15, "inertia": 2.5,
                   "tf": 0.9, "spc": 21},
    "I1-tf0.9": {"density": None, "servo": {}, "phi0": 0.15, "tf": 0.9, "spc": 21},
    "I1-tf1.0": {"density": None, "servo": {}, "phi0": 0.15, "tf": 1.0, "spc": 16},
})


def lee_scene(n, rd, f_glass, seed, *, phi0, density_scale=1.0, pressure=1.0e4,
              tolerance=0.01, timestep_factor=None, unbalanced=None, steps_per_contact=None):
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
        "compression": {"pressure": pressure, "initial_solid_fraction": phi0,
                        "tolerance": tolerance,
                        **({} if unbalanced is None else {"unbalanced": unbalanced})},
        "engine_options": {"density_scale": density_scale, "timeout": 3000,
                           **({} if timestep_factor is None
                              else {"timestep_factor": timestep_factor}),
                           **({} if steps_per_contact is None
                              else {"steps_per_contact": steps_per_contact})},
    })


#: the deck's line after which edit_inertia scales the spheres' moments of inertia
INERTIA_ANCHOR = "N = len(ids)\n"


def edit_inertia(deck, factor):
    """Multiply every sphere's moment of inertia in a rendered YADE deck by ``factor``.

    Without gravity the static state does not depend on inertia, as on mass; heavier
    spins only slow the rotations, which set the longest stable step of the creep
    (docs/benchmarks.md, "Heavier spins in YADE").  An edit of the rendered deck, not
    a driver option: the shipped template, and so every pipeline's deck hash, stay
    as they are for a lever that is only measured.
    """
    text = Path(deck).read_text()
    if text.count(INERTIA_ANCHOR) != 1:
        raise RuntimeError(f"{deck}: the line {INERTIA_ANCHOR!r} is not there once; "
                           "the deck changed, update edit_inertia")
    loop = ("for _i in ids:  # benchmark edit: heavier spins\n"
            f"    O.bodies[_i].state.inertia = O.bodies[_i].state.inertia * {float(factor)!r}\n")
    Path(deck).write_text(text.replace(INERTIA_ANCHOR, INERTIA_ANCHOR + loop))


def run_case(n, rd, f_glass, seed, case, timeout, tolerance=0.01):
    """Make one packing with the settings of ``case``; return a result row."""
    cfg = CASES[case]
    scene = lee_scene(n, rd, f_glass, seed, phi0=cfg["phi0"], tolerance=tolerance,
                      timestep_factor=cfg.get("tf"), unbalanced=cfg.get("unbalanced"),
                      steps_per_contact=cfg.get("spc"))
    row = {"N": n, "R_D": rd, "F": f_glass, "seed": seed, "case": case, "tolerance": tolerance}
    # render/run/read/check as pack() does, with the lever's settings
    # a failed run's directory (script, log) is kept: the failure message points to it
    tmp = tempfile.mkdtemp(prefix="bench-yade-")
    try:
        t0 = time.monotonic()
        try:
            deck = Y.render(scene, tmp, servo=dict(cfg["servo"]), density_scale=cfg["density"])
            if cfg.get("inertia", 1.0) != 1.0:
                edit_inertia(deck, cfg["inertia"])
            meta = json.loads((Path(tmp) / Y.META).read_text())
            info = Y.run(scene, tmp, np=cfg.get("threads", 1), timeout=timeout,
                         log_path=Path(tmp) / "yade.log")
            p = Y.read_output(tmp, scene=scene)
            check_packing(p, scene, log_path=Path(tmp) / "yade.log")
        except EngineError as exc:
            tmp = None
            row.update(status="failed: " + str(exc).splitlines()[0][:80],
                       message=one_line(exc),
                       log=str(exc.log) if exc.log else None,
                       wall=time.monotonic() - t0, cpu=float("nan"))
            return row
        row.update(status="ok", wall=time.monotonic() - t0, cpu=info["cpu"],
                   steps=int(info["steps"]), timestep=info["timestep"],
                   density_scale=max(meta["density_scale"].values()),
                   porosity=p.porosity(), Z=p.coordination(),
                   stress=np.diag(p.stress).tolist(), overlap=overlap_fraction(p),
                   unbalanced=float(p.attrs["yade_unbalanced"]),
                   k_solid=_k_eff(p, "bob"), k_air=_k_eff(p, "yun-evans"))
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
    return row


def _k_eff(packing, law):
    """Network k_eff of a periodic packing, or None when the cell is too small for the
    law's cutoff (a small cell of large rubber spheres and the gas-gap law)."""
    try:
        return solve_periodic(packing, build_network(packing, law)).k_eff
    except PackingError:
        return None
    except ConfigError as exc:
        # since f757295 a cell that holds its contacts but not the law's effective zone is
        # an option error naming epsilon (N 1000, R_D 0.25: a 0.72 mm cell, yun-evans)
        if exc.field == "epsilon":
            return None
        raise


def _run_star(args):
    return run_case(*args)


def _k(row, key):
    # None: no k_eff, the cell too small for the law (_k_eff)
    return f"{row[key]:.4f}" if row.get(key) is not None else "-"


def table(rows):
    """Markdown table of result rows."""
    head = ("| N | R_D | F | seed | case | glass density x | dt s | status | wall s | CPU s | "
            "steps | porosity | Z | s_xx s_yy s_zz kPa | max overlap / r | k solid | k air |\n|"
            + "---|" * 17 + "\n")
    lines = []
    for r in rows:
        lead = f"| {r['N']} | {r['R_D']:g} | {r['F']:g} | {r['seed']} | {r['case']} | "
        if r["status"] != "ok":
            lines.append(lead + f" | | {r['status']} | {r['wall']:.0f} | {r['cpu']:.0f} | | | | | | | |")
            continue
        s = " ".join(f"{v / 1e3:.3f}" for v in r["stress"])
        lines.append(lead + f"{r.get('density_scale', float('nan')):.3g} | "
                     f"{r.get('timestep', float('nan')):.3g} | ok | "
                     f"{r['wall']:.0f} | {r['cpu']:.0f} | {r['steps']} | {r['porosity']:.4f} | "
                     f"{r['Z']:.2f} | {s} | {r['overlap']:.2e} | {_k(r, 'k_solid')} | "
                     f"{_k(r, 'k_air')} |")
    return head + "\n".join(lines) + "\n"


def settings(rows, args):
    """The run's settings as the rows' scenes and cases had them (not assumed)."""
    seen = {}
    for r in rows:
        cfg = CASES[r["case"]]
        c = lee_scene(r["N"], r["R_D"], r["F"], r["seed"], phi0=cfg["phi0"],
                      tolerance=r["tolerance"], timestep_factor=cfg.get("tf"),
                      unbalanced=cfg.get("unbalanced")).compression
        key = (cfg.get("threads", 1), float(c["pressure"]), float(c["tolerance"]),
               float(c["unbalanced"]))
        seen.setdefault(key, set()).add(r["case"])
    return "; ".join(
        f"{th} thread{'s' if th > 1 else ''} (-j{th}), target {p / 1e3:g} kPa, tolerance "
        f"{t * 100:g} %, unbalanced force < {u:g} after a servo-free relaxation"
        + (f" ({', '.join(sorted(cs))})" if len(seen) > 1 else "")
        for (th, p, t, u), cs in sorted(seen.items())) + "."


def section_text(rows, args, command):
    try:
        load = f" Load average {os.getloadavg()[0]:.2f} at the end of the run."
    except OSError:
        load = ""
    ok = sum(r["status"] == "ok" for r in rows)
    return (f"Date: {datetime.date.today().isoformat()}, commit {git_commit()}. Machine: "
            f"{machine()}. YADE {Y.version()}; {args.jobs} run(s) at once. Command: "
            f"`{command}`.\n"
            f"Settings: {settings(rows, args)}  Timeout {args.timeout:g} s per run.  "
            f"CPU = user+sys time of the YADE process; wall time is larger when other jobs "
            f"share the cores.{load}  Rows: this run's only ({ok}/{len(rows)} ok); "
            f"earlier runs are kept in the JSON file, not tabulated.\n\n"
            + table(rows))


def failure_report(rows):
    """Lines naming each failed run, its error and the log it left (kept on disk)."""
    return [failure_line(f"N {r['N']} R_D {r['R_D']:g} F {r['F']:g} seed {r['seed']} {r['case']}",
                         r.get("message") or r["status"], r.get("log")) for r in rows]


def write_section(text):
    DOC.parent.mkdir(parents=True, exist_ok=True)
    replace_block(DOC, BLOCK, text, title=TITLE)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, nargs="+", default=[1000, 3000])
    ap.add_argument("--rd", type=float, nargs="+", default=[1.0])
    ap.add_argument("--f", type=float, nargs="+", default=[0.4])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1])
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    ap.add_argument("--timeout", type=float, default=1800.0)
    ap.add_argument("--tolerance", type=float, default=0.01)
    ap.add_argument("--json", type=Path, default=ROOT / "benchmarks" / "results-packing-yade.json")
    ap.add_argument("--no-doc", action="store_true", help="do not touch docs/benchmarks.md")
    ap.add_argument("--jobs", type=int, default=1,
                    help="runs at once, one YADE process each (at most the idle cores)")
    args = ap.parse_args(argv)
    run_id = f"{datetime.datetime.now().isoformat(timespec='seconds')} pid {os.getpid()}"
    rows = []
    if args.json.exists():
        rows = json.loads(args.json.read_text())
    key = lambda r: (r["N"], r["R_D"], r["F"], r["seed"], r["case"],  # noqa: E731
                     r.get("tolerance", 0.01))
    jobs = [(n, rd, f, seed, case, args.timeout, args.tolerance) for n in args.n
            for rd in args.rd for f in args.f for seed in args.seeds for case in args.cases]
    with concurrent.futures.ProcessPoolExecutor(max(1, args.jobs)) as pool:
        futures = {pool.submit(_run_star, job): job for job in jobs}
        for fut in concurrent.futures.as_completed(futures):
            try:
                r = fut.result()
            except Exception as exc:  # noqa: BLE001
                # an unexpected error (a bug) in one run: record it as failed and keep the
                # other runs' rows, instead of a traceback once every run has been made
                traceback.print_exception(exc)
                n, rd, f, seed, case, _, tol = futures[fut]
                msg = f"{type(exc).__name__}: " + one_line(exc)
                r = {"N": n, "R_D": rd, "F": f, "seed": seed, "case": case, "tolerance": tol,
                     "status": "failed: " + msg[:80], "message": msg,
                     "wall": float("nan"), "cpu": float("nan")}
            r["jobs"] = args.jobs
            r["run_id"] = run_id
            r["date"] = datetime.datetime.now().isoformat(timespec="seconds")
            print(json.dumps(r), flush=True)
            rows = [x for x in rows if key(x) != key(r)] + [r]
            args.json.write_text(json.dumps(rows, indent=1))
    # tabulate this run's rows only: the JSON file also holds earlier runs, made on
    # other dates, commits and machines than the header would say
    mine = sorted((r for r in rows if r.get("run_id") == run_id), key=key)
    text = section_text(mine, args, command_line(
        [sys.argv[0]] + (list(argv) if argv is not None else sys.argv[1:])))
    print(text)
    if refuse_partial(failure_report([r for r in mine if r["status"] != "ok"]), len(mine)):
        raise SystemExit(1)
    if not args.no_doc:
        write_section(text)
    return mine


if __name__ == "__main__":
    main()  # exits 1 (SystemExit) when a run failed
