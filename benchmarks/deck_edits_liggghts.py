"""Relaxation levers as edits of the rendered LIGGGHTS deck (measured, not shipped).

Each edit changes the rendered periodic deck of a Lee et al. mixture
(``bench_packing_liggghts.mixture_scene``); every seed runs with the shipped deck and
with the edit.  Results and verdicts: docs/benchmarks.md, "A kinetic-energy quench",
"An unload-reload cycle", "Its amplitude, an overload, repeated cycles, and the
tangential dashpot", "Does the creep end?", "Stronger contact dashpots" and "A longer
step for the creep".

quench
    after every servo chunk, if the global power sum_i F_i . v_i is negative (the
    particles, on the whole, move against their net forces), every velocity is set
    to zero: the quench step of FIRE-type relaxation.  LIGGGHTS 3.8's
    ``run N every M "..."`` cannot carry it: with a ``velocity`` command in it the
    second segment stops with "Lost atoms: original 0 current 0", so the check runs
    between the deck's own chunks;
unload
    the first time the pressure is within the servo's band and the unbalanced ratio
    below ``--trigger``, the servo's target drops to (1 - ``--amplitude``) x the
    target for ``--hold`` steps and then returns to it; the hand-over to relaxation
    waits for the cycle.  Unloading reverses the tangential displacements, which
    should take contacts off the Coulomb limit (docs/benchmarks.md, "What slides").
    ``--cycles K`` repeats it K times (each one fires at the next chunk that meets
    the same condition); a negative amplitude overloads instead of unloading;
    ``--after K`` fires it only K steps after the pressure first entered the band and
    while the unbalanced ratio is still above the equilibrium threshold (the creep
    trigger); a packing that equilibrates first hands over without a cycle;
tdamp
    the Hertz model's tangential dashpot off (``tangential_damping off``);
restitution
    every pair's coefficient of restitution set to ``--restitution`` (stronger or
    weaker contact dashpots);
hold
    no hand-over: the servo holds the pressure for ``--steps`` steps, then the packing
    is written; the row adds the compaction rate per window of steps and the porosity
    at the window ends (docs/benchmarks.md, "Does the creep end?");
creepstep
    a longer integration step for the creep: the first time, at the end of a servo
    chunk, that the pressure is within the servo's band (okP) and the mean coordination
    is at least the deck's gas coordination (its kjam cap is on), the deck runs
    ``timestep`` ``--factor`` x its step and divides kjam by the factor, so one servo
    update strains the cell no more than before (k is capped at the new kjam at once,
    which the deck's own cap line would do one chunk later).  Nothing else changes:
    the drag gamma and the servo's strain rates are physical, and the servo's box
    increments read ``dt``.  It fires once; the row records the step it fired at
    (``creep_at``, -1: never) and the integration step dt the run ended with
    (``dt_end``, s);
freeze
    held under the servo to step ``--at`` (no hand-over), then the box is fixed for
    ``--rounds`` relaxation-length runs, each reporting the pressure, the unbalanced
    ratio and Z; ``--factor`` != 1 lengthens the step as ``creepstep`` does, and
    ``--zero-spin`` zeroes the angular velocities before each of those runs, and
    ``--no-rotation`` zeroes them once and integrates the translations only.  Tells
    whether an unbalanced-ratio floor is the servo's or the integration's, and which
    degrees of freedom it is in.

Usage (from the repository root)::

    .venv/bin/python benchmarks/deck_edits_liggghts.py --edit quench --mixture R4-F40 \\
        --n 1000 --seeds 1 2 3 --json benchmarks/data/q16_quench.jsonl
    .venv/bin/python benchmarks/deck_edits_liggghts.py --edit unload --mixture R4-F40 \\
        --n 1000 --seeds 1 2 3 --json benchmarks/data/u16_unload.jsonl
    .venv/bin/python benchmarks/deck_edits_liggghts.py --edit unload --amplitude 0.3 \\
        --cycles 3 --mixture R4-F40 --n 1000 --seeds 1 2 3 --json benchmarks/data/u17_cyc3.jsonl
    .venv/bin/python benchmarks/deck_edits_liggghts.py --edit creepstep --factor 1.5 \\
        --mixture R4-F40 --n 3000 --seeds 1 2 3 --json creep15.jsonl
    .venv/bin/python benchmarks/deck_edits_liggghts.py --edit freeze --factor 2 --at 170000 \\
        --rounds 40 --mixture R4-F40 --n 3000 --seeds 1 --no-shipped --json floor.jsonl
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_packing_liggghts import conductivities, mixture_scene  # noqa: E402

from pyetc.engines import liggghts as drv  # noqa: E402
from pyetc.errors import PyetcError  # noqa: E402

HANDOVER = 'if "${okP} == 1 && ${okUs} == 1" then "jump SELF relax"'
DONE = 'print "PYETC_DONE'

# the global power, made current every step so the deck may read it between runs
POWER = """variable pw atom fx*vx+fy*vy+fz*vz
compute pwr all reduce sum v_pw
fix pwa all ave/time 1 1 1 c_pwr
variable pwr equal f_pwa
variable nq equal 0
"""
QUENCH = 'if "${pwr} < 0.0" then "velocity all set 0.0 0.0 0.0" "variable nq equal ${nq}+1"\n'


def quench_deck(deck: str, **_) -> str:
    """The rendered periodic deck with the quench after every servo chunk."""
    deck = deck.replace("thermo_style    custom step", POWER + "thermo_style    custom step", 1)
    j = deck.index("unfix servo", deck.index("label servo"))
    deck = deck[:j] + QUENCH + deck[j:]
    return deck.replace(DONE, 'print "PYETC_EDIT quenches ${nq}"\n' + DONE, 1)


PAIR = "pair_style      gran model hertz tangential history"


def tdamp_deck(deck: str, **_) -> str:
    """The rendered deck with the contacts' tangential dashpot off.

    LIGGGHTS' ``tangential_damping off`` keyword of the Hertz model: the tangential
    force is the history spring alone, capped at the Coulomb limit.  A dashpot acts
    on velocities only, so like the drag it leaves a static state unchanged.
    """
    assert PAIR + "\n" in deck, "the deck's pair style changed"
    return deck.replace(PAIR + "\n", PAIR + " tangential_damping off\n", 1)


def unload_deck(deck: str, *, pressure: float, amplitude: float, hold: int, trigger: float,
                cycles: int = 1, after: int | None = None) -> str:
    """The rendered periodic deck with ``cycles`` unload-reload cycles of the servo's target.

    A negative ``amplitude`` overloads instead: the target rises to (1 - amplitude) x
    the target for ``hold`` steps.  Each cycle fires the first time, after the previous
    one, that the pressure is within the servo's band and the unbalanced ratio below
    ``trigger``; the hand-over to relaxation waits for the last.

    ``after`` (the creep trigger; None: off, the deck above unchanged): a cycle fires
    only once at least ``after`` steps have passed since the pressure first entered the
    servo's band (the end of the first chunk with okP), and only while the unbalanced
    ratio is still at or above the equilibrium threshold (okUs 0).  The hand-over is
    then allowed while no cycle is running (cyc 0 or 2), so a packing that reaches
    equilibrium before that never unloads.  The steps counted are the deck's own
    (``step`` at the end of a servo chunk), so the firing step is deterministic.
    """
    setup = (f"variable cyc equal 0\nvariable ncyc equal 0\nvariable Pfull equal {pressure!r}\n"
             f"variable Plow equal {pressure * (1.0 - amplitude)!r}\nvariable nc0 equal 0\n")
    deck = deck.replace("variable nrelax   equal 0\n", "variable nrelax   equal 0\n" + setup, 1)
    # cyc: 0 armed, 1 at the changed target, 2 all cycles done
    cycle = (f'if "${{cyc}} == 1 && ${{stp}} >= ${{nc0}}" then "variable cyc equal '
             f'(${{ncyc}}>={cycles})*2" "variable Pt equal ${{Pfull}}"\n'
             f'if "${{cyc}} == 0 && ${{okP}} == 1 && ${{unb}} < {trigger!r}" then '
             f'"variable cyc equal 1" "variable ncyc equal ${{ncyc}}+1" '
             f'"variable Pt equal ${{Plow}}" "variable nc0 equal ${{stp}}+{hold}"\n')
    gate = '${cyc} == 2"'
    report = 'print "PYETC_EDIT unloaded_at ${nc0}"\nprint "PYETC_EDIT cycles ${ncyc}"\n'
    if after is not None:
        # pin: step at the end of the first chunk within the band; due: pin + after
        deck = deck.replace(setup, setup + "variable pin equal -1\nvariable due equal 2000000000\n", 1)
        first = ('if "${pin} < 0 && ${okP} == 1" then "variable pin equal ${stp}" '
                 f'"variable due equal ${{stp}}+{int(after)}"\n')
        cycle = first + cycle.replace(f'${{unb}} < {trigger!r}" then',
                                      f'${{unb}} < {trigger!r} && ${{okUs}} == 0 && ${{stp}} >= ${{due}}" then', 1)
        gate = '${cyc} != 1"'
        report += 'print "PYETC_EDIT inband_at ${pin}"\n'
    assert HANDOVER in deck, "the deck's hand-over line changed"
    deck = deck.replace(HANDOVER, cycle + HANDOVER.replace('${okUs} == 1"', '${okUs} == 1 && ' + gate), 1)
    return deck.replace(DONE, report + DONE, 1)


def restitution_deck(deck: str, *, restitution: float, **_) -> str:
    """The rendered deck with every pair's coefficient of restitution set to ``restitution``.

    The restitution sets the contacts' normal and tangential dashpots; like the drag it
    acts on velocities only and leaves a static state unchanged.
    """
    m = re.search(r"^(fix m3 all property/global coefficientRestitution peratomtypepair (\d+)) .*$",
                  deck, re.M)
    assert m, "the deck's restitution line changed"
    n = int(m.group(2))
    return deck.replace(m.group(0), m.group(1) + " " + " ".join([repr(restitution)] * n * n), 1)


SERVO_LIMIT = 'if "${stp} >= ${maxsteps}" then "jump SELF fail"'


def hold_deck(deck: str, *, hold_steps: int, **_) -> str:
    """The rendered deck held under the servo for ``hold_steps`` steps, then written out.

    No hand-over to relaxation: the servo holds the target pressure to the end, so the
    thermo trace shows whether and when the creep of a packing dies out.
    """
    assert HANDOVER in deck and SERVO_LIMIT in deck, "the deck's servo loop changed"
    deck = deck.replace(HANDOVER, "# hand-over removed: held under the servo to the end", 1)
    deck = re.sub(r"variable maxsteps equal \d+", f"variable maxsteps equal {int(hold_steps)}", deck, count=1)
    return deck.replace(SERVO_LIMIT, SERVO_LIMIT.replace("fail", "done"), 1)


TIMESTEP = re.compile(r"^timestep\s+(\S+)$", re.M)
KJAM = re.compile(r"^variable kjam\s+equal (\S+)$", re.M)
CAP = re.compile(r'^if "\$\{zm\} >= (\S+) && \$\{k\} > \$\{kjam\}" then "variable k equal \$\{kjam\}"$',
                 re.M)


def creepstep_deck(deck: str, *, factor: float, **_) -> str:
    """The rendered periodic deck with ``factor`` x its step once the creep begins.

    At the end of the first servo chunk with the pressure within the servo's band
    (okP) and the mean coordination at least the deck's gas coordination (the value of
    its kjam cap line), the deck runs ``timestep`` factor x dt and sets kjam to
    kjam / factor (capping k there at once): the strain per servo update is k dt x the
    servo period, so the cap keeps it where it was.  The step stays for the rest of
    the run (servo and relaxation); the drag, the servo's strain rates (k, per second)
    and the protocol's step counts (chunk, relaxation rounds, max_steps) are
    unchanged.  The deck prints the step it fired at (creep_at, -1: never) and its
    final step dt (dt_end).
    """
    m_dt, m_kjam, m_cap = TIMESTEP.search(deck), KJAM.search(deck), CAP.search(deck)
    assert m_dt and m_kjam and m_cap and HANDOVER in deck, "the deck's step or servo loop changed"
    assert len(TIMESTEP.findall(deck)) == 1, "the deck sets its step more than once"
    dt, kjam, gas = float(m_dt.group(1)), float(m_kjam.group(1)), m_cap.group(1)
    setup = "variable creep equal 0\nvariable creepat equal -1\nvariable dtnow equal dt\n"
    deck = deck.replace("variable nrelax   equal 0\n", "variable nrelax   equal 0\n" + setup, 1)
    fire = (f'if "${{creep}} == 0 && ${{okP}} == 1 && ${{zm}} >= {gas}" then '
            f'"variable creep equal 1" "variable creepat equal ${{stp}}" '
            f'"timestep {dt * factor!r}" "variable kjam equal {kjam / factor!r}"\n'
            f'if "${{creepat}} == ${{stp}} && ${{k}} > ${{kjam}}" then "variable k equal ${{kjam}}"\n')
    deck = deck.replace(HANDOVER, fire + HANDOVER, 1)
    report = 'print "PYETC_EDIT creep_at ${creepat}"\nprint "PYETC_EDIT dt_end ${dtnow}"\n'
    return deck.replace(DONE, report + DONE, 1)


RELAX_RUN = re.compile(r'^run (\d+) post no\nprint "PYETC_PROGRESS \$\{stp\} \$\{maxsteps\} relax',
                       re.M)
FROZEN = re.compile(r"^PYETC_FROZEN (\S+) P=(\S+) unb=(\S+) Z=(\S+)$", re.M)
SERVO = re.compile(r"^PYETC_PROGRESS (\d+) \d+ servo P=(\S+) unb=(\S+) k=\S+ Z=(\S+)", re.M)


def freeze_deck(deck: str, *, at: int, rounds: int, factor: float = 1.0, zero_spin: bool = False,
                no_rotation: bool = False, **_) -> str:
    """The rendered periodic deck held under the servo to step ``at``, then frozen.

    No hand-over to relaxation before ``at`` (as ``hold``); from the first chunk end at
    or after it the box stays fixed for ``rounds`` runs of the deck's relaxation length,
    each followed by a ``PYETC_FROZEN step P unb Z`` line, and the packing is written.
    Whether the unbalanced ratio falls once the servo stops tells a floor the servo
    drives from one the integration leaves.  ``factor`` != 1 applies ``creepstep``
    first; ``zero_spin`` sets every angular velocity to zero before each frozen run
    (which tells a floor the spins ring from one of the translations); ``no_rotation``
    zeroes them once and integrates the translations only from then on (``fix nve``
    instead of ``nve/sphere``: torques no longer turn the spheres), which tells a floor
    of the rotations' integration from one of the translations'.
    """
    if factor != 1:
        deck = creepstep_deck(deck, factor=factor)
    m = RELAX_RUN.search(deck)
    assert m and HANDOVER in deck and "\nlabel fail\n" in deck, "the deck's servo loop changed"
    deck = deck.replace(HANDOVER, f'if "${{stp}} >= {int(at)}" then "jump SELF frozen"', 1)
    assert "\nfix integr all nve/sphere\n" in deck, "the deck's integrator changed"
    zero = "set group all omegax 0.0 omegay 0.0 omegaz 0.0\n"
    spin = zero if zero_spin else ""
    still = (zero + "unfix integr\nfix integr all nve\n") if no_rotation else ""
    block = (f"label frozen\n{still}variable nf loop {int(rounds)}\nlabel frozen_round\n"
             f"{spin}run {m.group(1)} post no\n"
             'print "PYETC_FROZEN ${stp} P=${pm} unb=${unb} Z=${zm}"\n'
             "next nf\njump SELF frozen_round\njump SELF done\n\n")
    return deck.replace("\nlabel fail\n", "\n" + block + "label fail\n", 1)


def freeze_summary(log: str, at: int, window: int = 20_000) -> dict:
    """The servo's chunk-end (step, P, unbalanced ratio, Z) over the ``window`` steps
    before ``at`` and the frozen rounds' after it, from a ``freeze`` run's log."""
    servo = [[float(x) for x in r] for r in SERVO.findall(log)]
    return {"servo_before": [r for r in servo if at - window < r[0] <= at],
            "frozen": [[float(x) for x in r] for r in FROZEN.findall(log)]}


EDITS = {"quench": quench_deck, "unload": unload_deck, "tdamp": tdamp_deck, "hold": hold_deck,
         "restitution": restitution_deck, "creepstep": creepstep_deck, "freeze": freeze_deck}
WINDOWS = (25_000, 50_000, 100_000, 200_000, 400_000, 800_000)


def cell_trace(log: str):
    """Steps, cell volumes (m^3) and unbalanced ratios of the deck's thermo lines."""
    rows, cols = {}, None
    for line in log.splitlines():
        t = line.split()
        if t[:1] == ["Step"]:
            cols = {h: k for k, h in enumerate(t)} if "Lx" in t else cols
            continue
        if cols and len(t) == len(cols):
            try:
                v = [float(x) for x in t]
            except ValueError:
                continue
            # the first line of a step: the end of a run, as the deck's checks see it (the
            # next run's opening line recomputes the forces with full-step velocities)
            rows.setdefault(int(v[cols["Step"]]),
                            (v[cols["Lx"]] * v[cols["Ly"]] * v[cols["Lz"]], v[cols["unb"]]))
    steps = np.array(sorted(rows))
    vol, unb = (np.array([rows[k][j] for k in steps]) for j in (0, 1))
    return steps, vol, unb


def creep_summary(log: str, solid_volume: float) -> dict:
    """Compaction rate and unbalanced ratio per window of steps, and porosity at its ends.

    ``windows``: [first step, last step, rate, median unbalanced ratio] for each window
    of :data:`WINDOWS` the run covers, the rate being the slope of ln(cell volume) per
    1 000 steps fitted over the window; ``porosity_at``: {step: 1 - V_solid / V_cell}
    at the first thermo line at or after each window end, with the final packing's
    overlap-corrected solid volume.
    """
    steps, vol, unb = cell_trace(log)
    out = {"windows": [], "porosity_at": {}}
    for a, b in zip(WINDOWS[:-1], WINDOWS[1:]):
        m = (steps >= a) & (steps <= b)
        if m.sum() >= 5:
            rate = 1000.0 * np.polyfit(steps[m], np.log(vol[m]), 1)[0]
            out["windows"].append([a, b, float(rate), float(np.median(unb[m]))])
    for w in WINDOWS:
        if w <= steps[-1]:
            k = int(np.searchsorted(steps, w))
            out["porosity_at"][int(steps[k])] = 1.0 - solid_volume / float(vol[k])
    return out


def run_one(mixture, n, seed, edit, timeout, **params) -> dict:
    scene = mixture_scene(mixture, n, seed)
    work = Path(tempfile.mkdtemp(prefix="deck-edit-liggghts-"))
    try:
        drv.render(scene, work)
        if edit:
            deck = work / drv.DECK
            deck.write_text(EDITS[edit](deck.read_text(), pressure=scene.compression["pressure"], **params))
        info = drv.run(scene, work, timeout=timeout, log_path=work / "log.txt")
        log = (work / "log.txt").read_text()
        row = {"mixture": mixture, "n": n, "seed": seed, "edit": edit or "shipped",
               "steps": info["steps"], "wall": info["wall"], **(params if edit else {})}
        if edit == "freeze":
            row.update(freeze_summary(log, params["at"]))
        try:
            p = drv.read_output(work, scene=scene)
        except PyetcError as exc:
            # a packing the reader refuses (an edit that leaves it unstable) is a result
            # too: its row keeps the run's trace, instead of a traceback losing it
            row["error"] = f"{type(exc).__name__}: {exc}"
            return row
        found = re.findall(r"^PYETC_EDIT (\S+) (\S+)", log, re.M)
        k_solid, k_air = conductivities(p)
        row.update({"porosity": p.porosity(), "Z": p.coordination(), "P": info["pressure"],
                    "k_solid": k_solid})
        row.update({k: float(v) for k, v in found})
        if edit == "hold":
            row["k_air"] = k_air
            row.update(creep_summary(log, p.solid_volume()))
        return row
    finally:
        shutil.rmtree(work, ignore_errors=True)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--edit", choices=list(EDITS), required=True)
    ap.add_argument("--mixture", default="R4-F40")
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--no-shipped", action="store_true", help="skip the shipped deck's runs")
    ap.add_argument("--amplitude", type=float, default=0.1, help="unload: share of the target")
    ap.add_argument("--hold", type=int, default=3000, help="unload: steps at the lower target")
    ap.add_argument("--trigger", type=float, default=1e-2, help="unload: unbalanced ratio")
    ap.add_argument("--cycles", type=int, default=1, help="unload: number of cycles")
    ap.add_argument("--after", type=int, default=None,
                    help="unload: fire only K steps after the pressure first entered the band "
                         "and while unbalanced >= the equilibrium threshold (default: off)")
    ap.add_argument("--steps", type=int, default=400_000, help="hold: steps under the servo")
    ap.add_argument("--restitution", type=float, default=0.2, help="restitution: every pair's")
    ap.add_argument("--factor", type=float, default=1.5,
                    help="creepstep: the step during the creep, in units of the deck's step")
    ap.add_argument("--at", type=int, default=170_000,
                    help="freeze: the step from which the box stays fixed")
    ap.add_argument("--rounds", type=int, default=40,
                    help="freeze: relaxation-length runs with the box fixed")
    ap.add_argument("--zero-spin", action="store_true",
                    help="freeze: zero every angular velocity before each fixed-box run")
    ap.add_argument("--no-rotation", action="store_true",
                    help="freeze: zero the spins once and integrate the translations only "
                         "(fix nve) during the fixed-box runs")
    ap.add_argument("--timeout", type=float, default=900)
    ap.add_argument("--json", type=Path, required=True, help="JSON lines, appended")
    a = ap.parse_args(argv)
    params = {"unload": {"amplitude": a.amplitude, "hold": a.hold, "trigger": a.trigger,
                         "cycles": a.cycles, **({} if a.after is None else {"after": a.after})},
              "hold": {"hold_steps": a.steps},
              "restitution": {"restitution": a.restitution},
              "creepstep": {"factor": a.factor},
              "freeze": {"at": a.at, "rounds": a.rounds, "factor": a.factor,
                         "zero_spin": a.zero_spin,
                         # only when set: rows of runs before the option keep their name
                         **({"no_rotation": True} if a.no_rotation else {})}}.get(a.edit, {})
    a.json.parent.mkdir(parents=True, exist_ok=True)
    for seed in a.seeds:
        for edit in ([] if a.no_shipped else [None]) + [a.edit]:
            row = run_one(a.mixture, a.n, seed, edit, a.timeout, **(params if edit else {}))
            print(json.dumps(row), flush=True)
            with a.json.open("a") as f:
                f.write(json.dumps(row) + "\n")


if __name__ == "__main__":
    main()
