#!/usr/bin/env python
"""Full continuum-reference validation study; writes the tables of docs/validation.md.

Usage::

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/validate_fem.py [--level fine|coarse]
        [--json OUT.json] [--doc docs/validation.md] [--skip-random] [--skip-pair]

The tables replace everything between the ``<!-- BEGIN RESULTS -->`` and
``<!-- END RESULTS -->`` markers of the document (the prose around them is
kept); the header of the generated block records the date, the machine and
the command.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from pyetc.fem.compare import CHI_VALUES, chi_from_bulk_fit, fit_bulk_resistance  # noqa: E402
from pyetc.fem.study import (chain_case, lattice_case, offgrid_chain_case, pair_case,  # noqa: E402
                             random_case, two_material_copy)

CHAIN_RATIOS = (0.01, 0.02, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5)
LATTICE_RATIOS = {"sc": (0.2, 0.3, 0.4), "bcc": (0.2, 0.3, 0.4), "fcc": (0.2, 0.3, 0.4)}
CALIBRATION_RATIOS = (0.2, 0.3, 0.5)
#: Dissimilar pairs: glass bead (r 1, k 1.1) against rubber (k 0.25) of radius
#: R_D = 4, 1, 0.25 (Lee et al.'s size ratios); a over the smaller radius.
PAIR_SIZE_RATIOS = (4.0, 1.0, 0.25)
PAIR_RATIOS = (0.01, 0.05, 0.1, 0.2)
#: The DEM packing of the random case and its refinement levels (cells along
#: z): its contacts (median a_g/r = 0.13) need cells of about r/40.
DEM_PACKING = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "data",
                           "fem", "rubber40.h5")
RANDOM_DEM_LEVELS = (60, 120, 240)
BEGIN, END = "<!-- BEGIN RESULTS -->", "<!-- END RESULTS -->"
MODELS = ["bob(a_g)", "bob(a_H)", "liggghts"] + [f"yun-evans chi={c:g}" for c in CHI_VALUES] + [
    "parallel-column c=2", "parallel-column c=1"]


def _pct(x):
    return f"{100 * x:+.1f}"


def _order(x):
    return "none" if x is None else format(x, ".2f")


def _err_table(records, key_cols, extra_models=(), models=None):
    models = list(MODELS if models is None else models) + list(extra_models)
    head = key_cols[0] + ["reference", "est. disc. error"] + models + ["chi fit", "t_ref (s)"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for rec in records:
        errs = {row["model"]: row["rel_error"] for row in rec["rows"]}
        chi = rec.get("chi_fit")
        cells = key_cols[1](rec) + [f"{rec['reference']:.6g}",
                                    f"{100 * rec['study']['relative_error_estimate']:.2g} %"]
        cells += [_pct(errs[m]) if m in errs else "" for m in models]
        cells += ["-" if chi is None else f"{chi:.3f}", f"{rec['wall_time_reference']:.1f}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _study_table(records, label):
    lines = [f"| {label} | h per level | values | observed order | Richardson | est. error | n unknowns (finest) |",
             "|---|---|---|---|---|---|---|"]
    for rec in records:
        s = rec["study"]
        fin = s["results"][-1]
        n = fin.get("n_dofs", fin.get("n_unknowns"))
        order = "none (no asymptotic range)" if s["order"] is None else f"{s['order']:.2f}"
        if s.get("order_used") is not None and s["order_used"] != s["order"]:
            order += f" (used {s['order_used']:g})"
        rd = f" R_D {rec['size_ratio']:g}" if "size_ratio" in rec else ""
        lines.append(f"| {rec['case']}{rd} {rec.get('a_over_r', '')} | "
                     + ", ".join(f"{h:.3g}" for h in s["h"]) + " | "
                     + ", ".join(f"{v:.6g}" for v in s["values"]) + f" | {order} | "
                     f"{s['extrapolated']:.6g} | {100 * s['relative_error_estimate']:.2g} % | {n} |")
    return "\n".join(lines)


def _random_section(rec):
    """Per-law table (value, relative error, wall time) of the random / DEM packing."""
    q, qh = rec["a_over_r_quartiles"], rec.get("hertz_a_over_r_quartiles")
    at = rec["packing_attrs"]
    s = rec["study"]
    title = ("DEM packing" if at.get("engine") in ("liggghts", "yade")
             else "Generated soft-sphere packing")
    mats = rec.get("materials", {})
    if len(mats) > 1:
        title += ", two conductivities"
        kdesc = "k = " + ", ".join(f"{v['conductivity']:g} W/(m K) ({name}, {v['count']} spheres)"
                                   for name, v in mats.items())
    else:
        kdesc = f"k = {rec['conductivity']:g} W/(m K)"
    src = at.get("engine", "")
    if at.get("engine_version"):
        src += f" {at['engine_version']}"
    if at.get("scene_digest"):
        src += f", scene `{at.get('scene_name', '')}` digest {str(at['scene_digest'])[:12]}"
    lines = [f"### {title} (periodic, voxel FV reference, k_zz)", "",
             f"{rec['n_particles']} spheres, {kdesc}, nominal solid "
             f"fraction {rec['nominal_solid_fraction']:.3f}, Z = {rec['coordination']:.2f}, "
             f"{rec['n_contacts']} contacts, a_g/r_min quartiles "
             + ", ".join(f"{x:.3f}" for x in q)
             + ("" if qh is None else "; a_H/r_min " + ", ".join(f"{x:.3f}" for x in qh))
             + f"; largest overlap {rec.get('max_overlap_over_r', float('nan')):.3f} r_min; "
             f"source: {src}, seed {at.get('seed', '')}.", "",
             f"Reference k_zz = {rec['reference']:.6g} W/(m K): Richardson value of "
             f"{', '.join(str(r['n_z']) for r in s['results'])} cells along z with the order "
             f"clamped to 1 (as for the lattices; estimated discretisation error "
             f"{100 * s['relative_error_estimate']:.2g} %); "
             + (f"pore bridges cut ({', '.join(str(c) for c in rec['cells_cut'])} cells); "
                if rec.get("cut_bridges") else "pore bridges not cut; ")
             + f"voxel wall time {rec['wall_time_reference']:.0f} s." + (
                 "" if rec.get("reference_free_order") is None else
                 f"  With the observed order {rec['observed_order']:.2f} instead: "
                 f"{rec['reference_free_order']:.6g} W/(m K)."), ""]
    free = {row["model"]: row["rel_error"] for row in rec.get("rows_free_order", [])}
    lines += ["| model | k_zz (W/(m K)) | rel. error (order 1) | rel. error (observed order) "
              "| wall time (ms) | edges |", "|---|---|---|---|---|---|"]
    times, edges = rec.get("law_times", {}), rec.get("n_edges", {})
    for row in rec["rows"]:
        t = times.get(row["model"])
        fe = free.get(row["model"])
        lines.append(f"| {row['model']} | {row['value']:.5g} | {_pct(row['rel_error'])} % | "
                     f"{'' if fe is None else _pct(fe) + ' %'} | "
                     f"{'' if t is None else format(1e3 * t, '.1f')} | {edges.get(row['model'], '')} |")
    chi, chi_free = rec.get("chi_fit"), rec.get("chi_fit_free_order")
    lines += ["", "Yun-Evans chi (lens radius, k_f = 0) whose network reproduces the reference: "
              + ("none below 50" if chi is None else f"{chi:.3f}")
              + ("" if rec.get("reference_free_order") is None else
                 "; the observed-order value: " + ("none" if chi_free is None else f"{chi_free:.3f}"))
              + "."]
    lines += ["", _study_table([rec], "case"), ""]
    return lines


def render(out, command):
    now = datetime.datetime.now().astimezone().isoformat(timespec="seconds")
    mach = f"{platform.node()} ({platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()})"
    parts = [BEGIN, "",
             f"Generated {now} on {mach} by `{command}` "
             f"(level `{out['level']}`, total {out['wall_time']:.0f} s).  Relative errors "
             "in % of the continuum reference (Richardson value); positive = the model "
             "over-predicts.", ""]
    if out.get("chain"):
        parts += ["### Chain of two overlapping spheres (axisymmetric P2 FEM, link conductance H)", "",
                  "Reference H/(2 k a) is the FEM link conductance over the `bob` value.", "",
                  _err_table(out["chain"], [["a/r", "H/(2ka)"],
                                            lambda r: [f"{r['a_over_r']:g}", f"{r['reference_over_bob']:.5f}"]]),
                  "", "Refinement studies (h = mesh factor f):", "", _study_table(out["chain"], "case"), ""]
        xs = [r["a_over_r"] for r in out["chain"]]
        coeffs, err = fit_bulk_resistance(xs, [r["reference_over_bob"] for r in out["chain"]])
        chis = chi_from_bulk_fit(xs, coeffs)
        parts += ["Fit of the in-sphere resistance (chain): k r (1/H - 1/(2ka)) = "
                  f"{coeffs[0]:.5f} ln(r/a) {coeffs[1]:+.5f} {coeffs[2]:+.5f} (a/r) {coeffs[3]:+.5f} (a/r)^2 "
                  f"(1/(2 pi) = {1 / (2 * np.pi):.5f}); it reproduces H within {100 * err:.3f} % over "
                  f"a/r = {min(xs):g}..{max(xs):g}.  Equivalent Yun-Evans chi(a/r): "
                  + ", ".join(f"{x:g}: {c:.3f}" for x, c in zip(xs, chis)) + ".", ""]
    if out.get("pair"):
        pair_models = [m for m in MODELS if not m.startswith("parallel-column")]
        parts += ["### Dissimilar pairs: glass bead and rubber (axisymmetric P2 FEM, link conductance H)", "",
                  "Sphere A glass (r_A = 1, k 1.1 W/(m K)), B rubber (k 0.25 W/(m K)) of radius "
                  "r_B = R_D r_A; a/r over the smaller radius; H/(2 k_h a) is the FEM link "
                  "conductance over the `bob` value (k_h the harmonic mean).  `halves in series`: "
                  "1/H = 1/(2 H_A) + 1/(2 H_B) from the identical-sphere chain at a/r_A and a/r_B.", "",
                  _err_table(out["pair"], [["R_D", "a/r", "a/r_A", "a/r_B", "H/(2k_h a)"],
                                           lambda r: [f"{r['size_ratio']:g}", f"{r['a_over_r']:g}",
                                                      f"{r['a'] / r['radii'][0]:.4g}",
                                                      f"{r['a'] / r['radii'][1]:.4g}",
                                                      f"{r['reference_over_bob']:.5f}"]],
                             extra_models=["halves in series"], models=pair_models),
                  "", "Refinement studies (h = mesh factor f):", "",
                  _study_table(out["pair"], "case"), ""]
    if out.get("calibration"):
        parts += ["### Voxel solver against the axisymmetric FEM (same chain, 3D reduced cell)", "",
                  "Aligned: the contact plane on a cell face (cell from equator to contact plane, "
                  "32-128 cells at `fine`); off-grid: the contact plane through the middle of a "
                  "cell (cell from equator to equator, 65-257 cells, about the same cell size), as "
                  "in packings, where contacts are oblique to the grid.", "",
                  "| a/r | axisym H | voxel H (Richardson) | voxel finest | rel. diff. Richardson | rel. diff. finest | voxel order "
                  "| off-grid rel. diff. Richardson | off-grid rel. diff. finest | off-grid order |",
                  "|---|---|---|---|---|---|---|---|---|---|"]
        for c in out["calibration"]:
            row = (f"| {c['a_over_r']:g} | {c['axisym']:.6g} | {c['voxel']:.6g} | {c['voxel_finest']:.6g} | "
                   f"{_pct(c['voxel'] / c['axisym'] - 1)} % | {_pct(c['voxel_finest'] / c['axisym'] - 1)} % | "
                   f"{_order(c['order'])} |")
            if "offgrid" in c:
                row += (f" {_pct(c['offgrid'] / c['axisym'] - 1)} % | "
                        f"{_pct(c['offgrid_finest'] / c['axisym'] - 1)} % | {_order(c['offgrid_order'])} |")
            else:
                row += " | | |"
            parts.append(row)
        parts.append("")
    if out.get("lattice"):
        parts += ["### Cubic lattices (voxel FV on 1/8 cell, k_eff/k)", "",
                  "Network values from k = c H / s with c = 1, 2, 4 (SC, BCC, FCC); "
                  "`H/(2ka)` is the uniform link conductance that reproduces the continuum k_eff; "
                  "`delta/d` is the overlap over the centre distance.", "",
                  _err_table(out["lattice"], [["lattice", "a/r", "delta/d", "H/(2ka)"],
                                              lambda r: [r["case"], f"{r['a_over_r']:g}",
                                                         f"{r['overlap_over_d']:.4f}",
                                                         f"{r['reference_over_bob']:.4f}"]]),
                  "", "Refinement studies (h = cell size, units of r):", "",
                  _study_table(out["lattice"], "case"), ""]
    if out.get("random"):
        parts += _random_section(out["random"])
    if out.get("random_mixed"):
        parts += _random_section(out["random_mixed"])
    parts.append(END)
    return "\n".join(parts)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--level", default="fine", choices=["coarse", "fine"])
    ap.add_argument("--json", help="also write all records to this JSON file")
    ap.add_argument("--doc", default=os.path.join(os.path.dirname(__file__), "..", "docs", "validation.md"))
    ap.add_argument("--skip-random", action="store_true")
    ap.add_argument("--skip-chain", action="store_true")
    ap.add_argument("--packing", default=None,
                    help="periodic packing for the random case (default: the DEM "
                         "packing tests/data/fem/rubber40.h5)")
    ap.add_argument("--random-levels", type=int, nargs="+", default=None,
                    help="cells along z of the random-case levels (default: RANDOM_DEM_LEVELS)")
    ap.add_argument("--skip-lattice", action="store_true")
    ap.add_argument("--skip-pair", action="store_true")
    ap.add_argument("--render-only", metavar="JSON",
                    help="re-render the tables from a JSON file of an earlier run")
    args = ap.parse_args(argv)
    command = "python benchmarks/validate_fem.py " + " ".join(argv if argv is not None else sys.argv[1:])
    t0 = time.perf_counter()
    if args.render_only:
        with open(args.render_only) as f:
            out = json.load(f)
        command = out.get("command", command)
        return _write_doc(out, command, args.doc)
    out = {"command": command, "level": args.level, "chain": [], "pair": [], "lattice": [],
           "calibration": [], "random": None}
    for ar in (() if args.skip_chain else CHAIN_RATIOS):
        out["chain"].append(chain_case(ar, level=args.level))
        print(f"chain a/r={ar}: H/2ka={out['chain'][-1]['reference_over_bob']:.5f}", flush=True)
    for rd in (() if args.skip_pair else PAIR_SIZE_RATIOS):
        for ar in PAIR_RATIOS:
            out["pair"].append(pair_case(ar, radii=(1.0, rd), level=args.level))
            print(f"pair R_D={rd:g} a/r={ar}: H/2k_ha={out['pair'][-1]['reference_over_bob']:.5f}",
                  flush=True)
    if not args.skip_lattice:
        for ar in CALIBRATION_RATIOS:
            v = lattice_case("chain", ar, level=args.level)
            ax = next((c for c in out["chain"] if c["a_over_r"] == ar), None) or chain_case(ar, level=args.level)
            off = offgrid_chain_case(ar, level=args.level)
            out["calibration"].append({"a_over_r": ar, "axisym": ax["reference"],
                                       "voxel": v["reference_link_H"],
                                       "voxel_finest": v["reference_link_H"] * v["study"]["values"][-1] / v["study"]["extrapolated"],
                                       "order": v["study"]["order"], "record": v,
                                       "offgrid": off["H_extrapolated"], "offgrid_finest": off["H"][-1],
                                       "offgrid_order": off["study"]["order"], "offgrid_record": off})
            print(f"calibration a/r={ar}: voxel/axisym={v['reference_link_H'] / ax['reference']:.5f}, "
                  f"off-grid {off['H_extrapolated'] / ax['reference']:.5f}", flush=True)
        for kind, ratios in LATTICE_RATIOS.items():
            for ar in ratios:
                out["lattice"].append(lattice_case(kind, ar, level=args.level))
                print(f"{kind} a/r={ar}: k={out['lattice'][-1]['reference']:.5f}", flush=True)
    if not args.skip_random:
        from pyetc.packing import read_packing

        packing = read_packing(args.packing or DEM_PACKING)
        out["random"] = random_case(packing, levels=args.random_levels or RANDOM_DEM_LEVELS)
        print(f"random: k={out['random']['reference']:.5f}", flush=True)
        # the same geometry with every other sphere of glass's conductivity: the
        # network's mixed contacts against a continuum with two conductivities
        out["random_mixed"] = random_case(two_material_copy(packing),
                                          levels=args.random_levels or RANDOM_DEM_LEVELS)
        print(f"random, two conductivities: k={out['random_mixed']['reference']:.5f}", flush=True)
    out["wall_time"] = time.perf_counter() - t0
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1, default=float)
    return _write_doc(out, command, args.doc)


def _write_doc(out, command, doc):
    block = render(out, command)
    doc = os.path.abspath(doc)
    text = open(doc).read() if os.path.exists(doc) else f"# Validation\n\n{BEGIN}\n{END}\n"
    if BEGIN in text and END in text:
        text = text[:text.index(BEGIN)] + block + text[text.index(END) + len(END):]
    else:
        text = text.rstrip() + "\n\n" + block + "\n"
    tmp = doc + ".tmp"
    with open(tmp, "w") as f:
        f.write(text)
    os.replace(tmp, doc)
    print(f"wrote {doc}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
