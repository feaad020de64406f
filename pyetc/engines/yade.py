"""YADE driver: render the packing script, run it, import its output.

The deck ``templates/yade/packing.py.j2`` runs inside YADE's own interpreter
(Debian's python3 with numpy 1.24, no pyetc), so pyetc does everything that
needs the scene beforehand: it samples the particle sizes and materials
(:meth:`~pyetc.scene.Scene.sample_particles`), places them at random without
overlap at the scene's initial solid fraction (:func:`random_loose_positions`)
and writes them to ``particles-in.npy``.  The same seed therefore gives the
same initial state and, run serially, the same packing.

The script compresses the periodic cell with a per-axis servo on
``O.cell.velGrad`` (``boundary: walls``: on the positions of six frictionless
walls) to the target pressure, relaxes it without the servo until pressure and
equilibrium hold and writes

``yade-particles.npy``
    (N, 6): id, material index, x, y, z (wrapped into the cell), radius;
``yade-contacts.npy``
    (C, 11): id1, id2, overlap (penetrationDepth), normal force magnitude,
    Hertz contact radius sqrt(R* overlap), branch vector (3), cell shift (3);
``yade-result.json``
    stress tensor (Pa, compression positive), cell size and lower corner, YADE
    version, steps, time step, unbalanced force, wall time.

``pyetc-meta.json`` (written by :func:`render`) holds the material names and
records so :func:`read_output` can rebuild the packing without the scene.
"""

from __future__ import annotations

import json
import math
import re
import resource
import subprocess
from pathlib import Path

import numpy as np

from ..errors import (ConfigError, DumpFormatError, EngineError, LostParticlesError,
                      NoEquilibriumError, SceneError)
from ..neighbors import spatial_order
from ..packing import Contacts, Packing
from ..render import SIDECAR, meta_provenance, read_sidecar, render_template, template_hash
from ..textfiles import read_json_object
from ..scene import PROTOCOL_TIMESTEP_FACTOR, hertz_overlap, mean_contact_force
from . import integer_column, mean_masses, runner

ENGINE = "yade"
EXECUTABLE = "yade"
DECK = "packing.py"
PARTICLES_IN = "particles-in.npy"
META = SIDECAR
OUT_PREFIX = "yade-"
PARTICLES_OUT = OUT_PREFIX + "particles.npy"
CONTACTS_OUT = OUT_PREFIX + "contacts.npy"
RESULT_OUT = OUT_PREFIX + "result.json"
PARTICLE_COLUMNS = 6
CONTACT_COLUMNS = 11

#: Servo and integration settings of the deck (see docs/engines-yade.md).
#: ``damping`` is Cundall's local (non-viscous) damping of NewtonIntegrator; it
#: changes the path to a static state, not the equilibrium conditions.
#: ``gain`` scales the Hertz-Newton strain
#: step of each servo update, ``check_interval`` is the number of protocol steps
#: between updates, ``rate_gas`` caps the cell strain per protocol step,
#: ``relax_steps`` is the servo-free relaxation (protocol steps) before the first
#: equilibrium check (``relax_rounds`` x that the longest relaxation while the
#: pressure stays within 3 tolerances) (:func:`protocol_steps` converts the three to integration
#: steps), ``release_unbalanced``
#: the unbalanced force (in units of the scene threshold) below which the servo
#: lets go, ``verlet_dist`` the collider's sweep distance (< 0: x smallest radius),
#: ``min_sweep_factor`` the smallest sweep distance YADE gives a slow body (x
#: ``verlet_dist``; YADE's ``minSweepDistFactor``), ``cell_shift_share`` how far the
#: periodic cell's edges may travel between two collider runs (x that smallest
#: sweep; docs/engines-yade.md, "Collider and cell motion"), ``contact_damping``
#: whether contacts carry the viscous damping of the materials' restitution
#: coefficients (as in the LIGGGHTS deck; off only for benchmarks), ``strain_mix``
#: how :func:`hertz_strain` combines the materials.
DEFAULT_SERVO = {
    # none: the bodies are damped by the drag below, as in the LIGGGHTS deck (0.2, the
    # default until 2026-12-18, took 1.8 x the steps for glass; docs/benchmarks.md)
    "damping": 0.0,
    "gain": 1.0,
    "integral_gain": 0.05,
    "check_interval": 100,
    "rate_gas": 5e-5,
    "relax_steps": 2000,
    "release_unbalanced": 5.0,
    "relax_rounds": 10,
    "verlet_dist": -0.2,
    "min_sweep_factor": 0.1,
    "cell_shift_share": 0.5,
    "contact_damping": True,
    "strain_mix": "harmonic",
    # True: bodies stored along a Morton curve of their loose positions; measured no
    # faster per step (docs/benchmarks.md), so off
    "spatial_order": False,
    # viscous drag on each body's velocity, gamma/m = this / dt0 with the mean mass and
    # radius of each material: the rate of the LIGGGHTS deck's fix viscous; 0: none.  In
    # a periodic cell YADE's LinearDragEngine damps the velocity relative to the cell's
    # affine flow, as fix viscous with remap x does (docs/engines-yade.md)
    "viscous_per_step": 1e-4,
}

#: phi Z of the servo's strain estimate (0.62 x 6; :data:`pyetc.scene.PHI_Z` rounds it
#: to 3.7).  Kept as measured: the servo settings in docs/benchmarks.md were tuned with it.
SERVO_PHI_Z = 0.62 * 6.0

_VERSION = None


def version():
    """YADE's version string (e.g. '2023.02a')."""
    global _VERSION
    if _VERSION is None:
        exe = runner.which(EXECUTABLE)
        out = subprocess.run([exe, "--version"], capture_output=True, text=True, timeout=60,
                             stdin=subprocess.DEVNULL).stdout
        m = re.search(r"Yade version:\s*(\S+)", out)
        _VERSION = m.group(1) if m else out.strip().splitlines()[-1] if out.strip() else "unknown"
    return _VERSION


# ----------------------------------------------------------------- placement
def random_loose_positions(diameters, box, rng, *, max_tries=100000):
    """Place spheres at random without overlap in a periodic box (random sequential addition).

    Larger spheres go first, so the small ones fill the gaps left between them.
    Pure numpy (a cell grid), usable by any engine driver.

    Parameters
    ----------
    diameters : (N,) array, m
    box : (3,) array
        Box edges in m; the box spans [0, box).
    rng : numpy.random.Generator
    max_tries : int
        Attempts per sphere before giving up.

    Returns
    -------
    (N, 3) array of centres in m, in the order of ``diameters``.

    Raises
    ------
    ConfigError
        When a sphere cannot be placed (the solid fraction is too high for
        random sequential addition, about 0.3 for monodisperse spheres).
    """
    d = np.asarray(diameters, float)
    box = np.asarray(box, float)
    n = d.size
    r = 0.5 * d
    order = np.argsort(-d, kind="stable")
    # grid cells at least one largest diameter wide: overlap partners of a sphere
    # lie in the 27 surrounding cells
    ncell = np.maximum(1, np.floor(box / d.max()).astype(int))
    csize = box / ncell
    grid = {}
    pos = np.empty((n, 3))
    placed_r = np.empty(n)
    placed_x = np.empty((n, 3))
    count = 0
    offsets = [(a, b, c) for a in (-1, 0, 1) for b in (-1, 0, 1) for c in (-1, 0, 1)]
    for k in order:
        rk = r[k]
        for _ in range(max_tries):
            x = rng.random(3) * box
            c = np.floor(x / csize).astype(int) % ncell
            near = []
            for o in offsets:
                key = tuple((c + o) % ncell)
                lst = grid.get(key)
                if lst:
                    near.extend(lst)
            if near:
                near = np.unique(near)
                dx = placed_x[near] - x
                dx -= box * np.round(dx / box)
                if np.any(np.einsum("ij,ij->i", dx, dx) < (placed_r[near] + rk) ** 2):
                    continue
            break
        else:
            raise ConfigError(
                f"could not place particle {count + 1} of {n} in the initial cloud after "
                f"{max_tries} tries; lower compression.initial_solid_fraction")
        placed_x[count] = x
        placed_r[count] = rk
        grid.setdefault(tuple(c), []).append(count)
        pos[k] = x
        count += 1
    return pos


def initial_state(scene, *, max_tries=100000):
    """Diameters, materials, box and loose positions of a scene's particles.

    Positions come from ``numpy.random.default_rng([scene.seed, 1])``: seeded by
    the scene seed but independent of the stream that
    :meth:`~pyetc.scene.Scene.sample_particles` uses for the diameters.

    Returns
    -------
    diameters : (N,) array, m
    material : (N,) int array
    box : (3,) array, m (cube)
    positions : (N, 3) array, m

    Raises
    ------
    SceneError
        The cloud cannot be placed at the scene's initial solid fraction; names the
        scene file, ``compression.initial_solid_fraction`` and its value, as the
        LIGGGHTS driver does.
    """
    d, m = scene.sample_particles()
    phi0 = float(scene.compression["initial_solid_fraction"])
    vs = float(np.sum(np.pi / 6.0 * d ** 3))
    edge = (vs / phi0) ** (1.0 / 3.0)
    box = np.full(3, edge)
    rng = np.random.default_rng([int(scene.seed), 1])
    try:
        x = random_loose_positions(d, box, rng, max_tries=max_tries)
    except ConfigError as exc:
        raise SceneError(exc.message, source=scene.source,
                         field="compression.initial_solid_fraction", value=phi0) from None
    return d, m, box, x


def hertz_strain(scene, mix="harmonic"):
    """Estimated cell strain between first contact and the target pressure.

    For each material, the Hertz overlap of a same-material contact carrying
    the mean contact force f = 4 pi R^2 p / (phi Z) (docs/parallel-column.md eq. 17a,
    phi Z = :data:`SERVO_PHI_Z`), divided by the diameter.  Sets the step size of
    the deck's servo.

    Parameters
    ----------
    scene : pyetc.scene.Scene
    mix : {"harmonic", "geometric", "arithmetic"}
        How the materials' strains combine by volume fraction: harmonically
        (the default; the stiffest material dominates unless it is rare),
        geometrically, or arithmetically (the softest dominates).
    """
    if mix not in ("harmonic", "geometric", "arithmetic"):
        raise ConfigError(f"unknown strain mix {mix!r}; choose harmonic, geometric or arithmetic")
    p = float(scene.compression["pressure"])
    shares, strains = [], []
    for comp in scene.components:
        if comp.volume_fraction <= 0:
            continue
        mat = scene.materials[comp.material]
        rad = 0.5 * comp.diameter.d_mean
        estar = mat["young"] / (2.0 * (1.0 - mat["poisson"] ** 2))
        delta = float(hertz_overlap(mean_contact_force(rad, p, SERVO_PHI_Z), estar, 0.5 * rad))
        shares.append(comp.volume_fraction)
        strains.append(delta / (2.0 * rad))
    w = np.asarray(shares) / np.sum(shares)
    e = np.asarray(strains)
    if mix == "harmonic":
        return float(1.0 / np.sum(w / e))
    if mix == "geometric":
        return float(np.exp(np.sum(w * np.log(e))))
    return float(np.sum(w * e))


# ------------------------------------------------------- mass and time step
def density_scales(scene):
    """Density multiplier of each material in the YADE deck, and how it was chosen.

    :meth:`pyetc.scene.Scene.density_scales`: ``engine_options.density_scale`` on the
    stiffest material (default 1.0, none), or ``"auto"``.  Until 2026-12-12 16:40 the
    driver applied ``auto`` by itself; with the time step and protocol clock of
    today's deck it took 1.8 x the steps of unscaled masses for R_D 1 F 0.4
    (docs/benchmarks.md, "Mass scaling"), so it no longer does.

    Returns
    -------
    scales : dict
        material name -> factor (1.0 for all but at most one material).
    mode : str
        ``"auto"`` or ``"scene"``.
    """
    mode = "auto" if scene.engine_options.get("density_scale", 1.0) == "auto" else "scene"
    return scene.density_scales(), mode


def timestep(scene, scales=None):
    """Time step of the deck (s): :meth:`pyetc.scene.Scene.timestep` with the deck's
    density scales (default: the scene's; docs/scene.md, "Time step")."""
    return float(scene.timestep(scales))


def protocol_timestep(scene, scales=None):
    """The protocol clock dt0 (s): :meth:`pyetc.scene.Scene.protocol_timestep` with the
    deck's density scales (default: the scene's).

    Servo intervals, the gas-phase rate and the relaxation are set per dt0
    (:func:`protocol_steps`), whatever the integration step.  Unlike the LIGGGHTS
    deck, whose clock ignores mass scaling, this one follows the scaled masses: the
    servo settings in docs/benchmarks.md were measured so.
    """
    return float(scene.protocol_timestep(scene.density_scales() if scales is None else scales))


def protocol_steps(opts, dt, dt0):
    """Servo interval, gas-phase strain cap and relaxation length per integration step.

    :data:`DEFAULT_SERVO` gives them per protocol step dt0 (PROTOCOL_TIMESTEP_FACTOR
    x the scaled Rayleigh time); a longer step ``dt`` covers the same physical
    protocol in proportionally fewer steps.

    Returns
    -------
    check : int
        Steps between servo updates (at least 1).
    rate_gas : float
        Cell strain per integration step while the packing is loose.
    relax : int
        Servo-free steps before the first equilibrium check.
    """
    ratio = dt0 / dt
    check = max(1, int(round(int(opts["check_interval"]) * ratio)))
    relax = max(check, int(round(int(opts["relax_steps"]) * ratio)))
    return check, float(opts["rate_gas"]) / ratio, relax


def _restitution_pairs(scene):
    """[[id1, id2, e], ...] for YADE's MatchMaker: every pair of deck material ids.

    Ids follow the scene's material order; with walls the wall material is the
    last id and takes the restitution of the stiffest material in use.  A pair takes the mean
    of its two coefficients, as the LIGGGHTS deck does.
    """
    e = [float(scene.materials[n]["restitution"]) for n in scene.material_names]
    if scene.boundary == "walls":
        e.append(float(scene.materials[scene.stiffest_material()]["restitution"]))
    return [[a, b, 0.5 * (e[a] + e[b])] for a in range(len(e)) for b in range(a, len(e))]


def _drag(d, m, names, scene, scales, rate):
    """[[material id, nu], ...] of LinearDragEngine for a drag rate per deck time unit.

    YADE's drag is 6 pi nu r v; nu is chosen per material so that at the mean radius
    it equals the mean mass times ``rate``, as the LIGGGHTS deck's per-type
    ``fix viscous`` gamma.  Empty for ``rate`` 0.
    """
    if rate <= 0:
        return []
    rho = [float(scene.materials[n]["density"]) * scales[n] for n in names]
    mass = mean_masses(d, m, rho)
    return [[k, float(mass[k]) * rate / (3.0 * math.pi * float(np.mean(d[m == k])))]
            for k in range(len(names)) if np.any(m == k)]


def _wall_material(scene, scales):
    """[young, poisson, density] of the walls: the stiffest material in use's.

    The walls are fixed kinematic bodies (their mass never enters), frictionless,
    and as stiff as the stiffest particles: a Hertz sphere-wall contact is then
    about 1.4 x stiffer than a same-size sphere-sphere one, inside the margin of
    the time step factor.
    """
    stiff = scene.stiffest_material()
    rec = scene.materials[stiff]
    return [float(rec["young"]), float(rec["poisson"]), float(rec["density"]) * scales[stiff]]


# ------------------------------------------------------------------- render
def deck_defaults():
    """The settings a rendered deck takes from this driver rather than the scene: what a
    newer pyetc may change without touching the scene or the template (the pipeline's
    render rule tracks them, :func:`pyetc.sweep.deck_inputs`)."""
    return {"servo": dict(DEFAULT_SERVO), "servo_phi_z": SERVO_PHI_Z,
            "protocol_timestep_factor": PROTOCOL_TIMESTEP_FACTOR}


def render(scene, outdir, *, servo=None, density_scale=None):
    """Write the YADE deck, its particle file and the metadata sidecar into ``outdir``.

    Parameters
    ----------
    scene : pyetc.scene.Scene
    outdir : path
    servo : dict, optional
        Overrides of :data:`DEFAULT_SERVO` (used by the benchmarks).
    density_scale : float or "auto", optional
        Used instead of the scene's ``engine_options.density_scale``
        (:meth:`pyetc.scene.Scene.density_scales`); 1.0 means no scaling.  Used by
        the benchmarks.

    Returns
    -------
    pathlib.Path
        The deck.
    """
    opts = dict(DEFAULT_SERVO)
    unknown = set(servo or {}) - set(opts)
    if unknown:
        raise ConfigError(f"unknown servo option(s) {sorted(unknown)}; known: {sorted(opts)}")
    opts.update(servo or {})
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    d, m, box, x = initial_state(scene)
    if opts["spatial_order"]:
        # a lever tried for the growth of YADE's cost per particle-step with N
        perm = spatial_order(x, float(np.mean(d)))
        d, m, x = d[perm], m[perm], x[perm]
    table = np.column_stack([x, 0.5 * d, m.astype(float)])
    np.save(outdir / PARTICLES_IN, table)
    names = scene.material_names
    scales, scale_mode = density_scales(scene)
    if density_scale is not None:
        scales = scene.density_scales(density_scale)
        scale_mode = "render"
    dt = timestep(scene, scales)
    dt0 = protocol_timestep(scene, scales)
    check, rate_gas, relax_steps = protocol_steps(opts, dt, dt0)
    eps_h = hertz_strain(scene, opts["strain_mix"])
    mats = []
    for name in names:
        rec = scene.materials[name]
        mats.append([name, float(rec["young"]), float(rec["poisson"]),
                     float(rec["density"]) * scales[name],
                     math.atan(float(rec["friction"]))])
    ctx = {
        "scene_name": scene.name,
        "seed": scene.seed,
        "deck_name": DECK,
        "pressure": repr(float(scene.compression["pressure"])),
        "tolerance": repr(float(scene.compression["tolerance"])),
        "unbalanced": repr(float(scene.compression["unbalanced"])),
        "timestep": repr(dt),
        "max_steps": int(scene.engine_options["max_steps"]),
        "damping": repr(float(opts["damping"])),
        "check_interval": check,
        "rate_gas": repr(rate_gas),
        "strain_hertz": repr(eps_h),
        "gain": repr(float(opts["gain"])),
        "integral_gain": repr(float(opts["integral_gain"])),
        "relax_steps": relax_steps,
        "release_unbalanced": repr(float(opts["release_unbalanced"])),
        "relax_rounds": int(opts["relax_rounds"]),
        "verlet_dist": repr(float(opts["verlet_dist"])),
        "min_sweep_factor": repr(float(opts["min_sweep_factor"])),
        "cell_shift_share": repr(float(opts["cell_shift_share"])),
        "particles_file": PARTICLES_IN,
        "output_prefix": OUT_PREFIX,
        "materials_json": json.dumps(mats),
        "boundary": scene.boundary,
        "box": repr([float(v) for v in box]),
        "wall_material_json": json.dumps(_wall_material(scene, scales)),
        "restitution_json": json.dumps(_restitution_pairs(scene) if opts["contact_damping"] else []),
        "drag_json": json.dumps(_drag(d, m, names, scene, scales, float(opts["viscous_per_step"]) * dt / dt0)),
    }
    deck = outdir / DECK
    deck.write_text(render_template(ENGINE, "packing.py.j2", ctx))
    meta = {
        "engine": ENGINE,
        "scene_name": scene.name,
        "scene_digest": scene.digest(),
        "template_hash": template_hash(ENGINE),
        "seed": scene.seed,
        "n_particles": int(d.size),
        "materials": [[name, scene.materials[name]] for name in names],
        "density_scale": scales,
        "density_scale_mode": scale_mode,
        "timestep": dt,
        "protocol_timestep": dt0,
        "protocol_timestep_factor": PROTOCOL_TIMESTEP_FACTOR,
        "check_steps": check,
        "relax_steps": relax_steps,
        "rate_gas_per_step": rate_gas,
        "servo": opts,
        "strain_hertz": eps_h,
    }
    (outdir / META).write_text(json.dumps(meta, indent=1, default=float))
    return deck


# ---------------------------------------------------------------------- run
def _remove_outputs(workdir):
    for name in (PARTICLES_OUT, CONTACTS_OUT, RESULT_OUT):
        p = Path(workdir) / name
        if p.exists():
            p.unlink()


def run(scene, workdir, *, np=1, timeout, log_path):
    """Run the rendered deck in ``workdir`` with ``yade -x -n -jN``.

    Raises
    ------
    NoEquilibriumError
        The deck printed ``PYETC_FAIL noequilibrium`` (not converged within
        max_steps, or the relaxed state missed the target).
    LostParticlesError
        The deck printed ``PYETC_FAIL lost`` (non-finite positions).
    EngineTimeoutError, EngineError
        Timeout, crash, or a Python error in the deck.

    Returns
    -------
    dict
        ``wall`` and ``cpu`` (s), ``steps``, ``returncode``, ``markers``, ``threads``,
        ``engine_wall`` (s, as the deck measured it).
    """
    workdir = Path(workdir)
    exe = runner.which(EXECUTABLE)
    threads = max(1, int(np or 1))
    cmd = [exe, "-x", "-n", f"-j{threads}", DECK]
    _remove_outputs(workdir)
    # CPU time of the child: on a shared machine wall time overstates the cost
    ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    try:
        info = runner.run_engine(cmd, cwd=workdir, log_path=log_path, timeout=timeout,
                                 engine=ENGINE, desc=f"yade {scene.name}",
                                 error_patterns=(r"^Traceback \(most recent call last\)",
                                                 r"^\w*Error: "),
                                 env={"OMP_NUM_THREADS": str(threads)})
    except EngineError as exc:
        _remove_outputs(workdir)
        text = str(exc)
        m = runner.FAIL_RE.search(text)
        if m and m.group(1) == "noequilibrium":
            raise NoEquilibriumError(m.group(2), log=log_path, engine=ENGINE) from None
        if m and m.group(1) == "lost":
            raise LostParticlesError(m.group(2), log=log_path, engine=ENGINE) from None
        raise
    result = workdir / RESULT_OUT
    if not result.exists():
        raise EngineError(f"the run ended without writing {RESULT_OUT}\n--- last lines of the log "
                          f"---\n{runner.tail(log_path)}", log=log_path, engine=ENGINE)
    res = _read_result(result)
    ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    info["cpu"] = (ru1.ru_utime - ru0.ru_utime) + (ru1.ru_stime - ru0.ru_stime)
    info["steps"] = int(res["steps"])
    info["threads"] = threads
    info["engine_wall"] = float(res.get("wall", float("nan")))
    if "timestep" in res:
        # absent, not NaN, when the result lacks it (the packing then records the scene's)
        info["timestep"] = float(res["timestep"])
    return info


# -------------------------------------------------------------------- read
def _load_table(path, ncols):
    if not path.exists():
        raise DumpFormatError("file missing (the run did not finish)", path=path)
    try:
        arr = np.load(path, allow_pickle=False)
    except (ValueError, OSError, EOFError) as exc:
        raise DumpFormatError(f"not a readable .npy table ({exc})", path=path) from None
    if arr.dtype.kind not in "iuf":
        # before isfinite, which raises a TypeError on text (S20) or records
        raise DumpFormatError(f"a table of {arr.dtype} values, expected numbers", path=path)
    if arr.ndim != 2 or arr.shape[1] != ncols:
        raise DumpFormatError(f"expected a table of {ncols} columns, got shape {arr.shape}",
                              path=path)
    if not np.all(np.isfinite(arr)):
        raise DumpFormatError("table holds non-finite values", path=path)
    return arr


def _read_result(path):
    path = Path(path)
    res = read_json_object(path, missing="file missing (the run did not finish)")
    if res.get("format") != "pyetc-yade-output":
        raise DumpFormatError("not a pyetc YADE result file (key 'format' missing)", path=path)
    need = ("stress", "cell_size", "steps", "yade_version", "n_particles", "n_contacts")
    missing = [k for k in need if k not in res]
    if missing:
        raise DumpFormatError(f"lacks key(s) {missing}", path=path)
    try:
        stress = np.asarray(res["stress"], float)
        size = np.asarray(res["cell_size"], float)
    except (TypeError, ValueError):
        raise DumpFormatError("'stress' or 'cell_size' is not numeric", path=path) from None
    if stress.shape != (3, 3) or size.shape != (3,) or not np.all(size > 0):
        raise DumpFormatError(f"'stress' must be 3x3 and 'cell_size' 3 positive lengths, got "
                              f"{stress.shape} and {size.tolist()}", path=path)
    for key in ("steps", "n_particles", "n_contacts"):
        if isinstance(res[key], bool) or not isinstance(res[key], int) or res[key] < 0:
            raise DumpFormatError(f"'{key}' must be a count, got {res[key]!r}", path=path)
    try:
        lo = np.asarray(res.get("box_lo", [0.0, 0.0, 0.0]), float)
    except (TypeError, ValueError):
        lo = None
    if lo is None or lo.shape != (3,):
        raise DumpFormatError(f"'box_lo' must be 3 numbers, got {res.get('box_lo')!r}", path=path)
    _check_result_scalars(res, path)
    return res


def _is_number(value):
    """True for a JSON number (bool is an int to Python, not a number here)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _check_result_scalars(res, path):
    """DumpFormatError naming the field when an optional scalar of the result is malformed.

    The reader and :func:`run` turn them into floats, which had failed with a
    TypeError or ValueError traceback on ``"unbalanced": "bad"`` or ``"timestep": null``.
    The unbalanced force may be NaN (no contacts).
    """
    for key in ("unbalanced", "wall", "timestep"):
        if key in res and not _is_number(res[key]):
            raise DumpFormatError(f"'{key}' must be a number, got {res[key]!r}", path=path)
    if "timestep" in res and not (math.isfinite(res["timestep"]) and res["timestep"] > 0):
        raise DumpFormatError(f"'timestep' must be a positive time (s), got {res['timestep']!r}",
                              path=path)
    if res.get("boundary", "periodic") not in ("periodic", "walls"):
        raise DumpFormatError(f"'boundary' must be 'periodic' or 'walls', got "
                              f"{res['boundary']!r}", path=path)
    if "wall_stress" in res:
        try:
            ws = np.asarray(res["wall_stress"], float)
        except (TypeError, ValueError):
            ws = None
        if ws is None or ws.shape != (3,) or not np.all(np.isfinite(ws)):
            raise DumpFormatError(f"'wall_stress' must be 3 finite stresses (Pa), got "
                                  f"{res['wall_stress']!r}", path=path)
        for key in ("wall_contacts", "wall_force_off_normal"):
            value = res.get(key)
            if not _is_number(value) or (key == "wall_contacts" and not isinstance(value, int)):
                raise DumpFormatError(f"'{key}' must be a " + (
                    "count" if key == "wall_contacts" else "number") + f", got {value!r}",
                    path=path)


def read_output(workdir, *, scene=None):
    """Import a finished YADE run from ``workdir`` as a :class:`~pyetc.packing.Packing`.

    Particles keep YADE's order (ids 0..N-1 as YADE numbered them); contacts
    hold row indices, overlaps, normal forces and the branch vector under the
    minimum-image convention.  The area is NaN: YADE reports no contact area
    (the Hertz radius sqrt(R* overlap) is in the raw contact table).

    Raises
    ------
    DumpFormatError
        A file is missing, truncated or malformed; the message names it.
    LostParticlesError
        Fewer particles in the output than the deck was given.
    """
    workdir = Path(workdir)
    res = _read_result(workdir / RESULT_OUT)
    meta_path = workdir / META
    meta = read_sidecar(meta_path, required=scene is None)
    if scene is not None:
        names = scene.material_names
        materials = [(n, scene.materials[n]) for n in names]
    elif meta.get("materials"):
        materials = [(n, rec) for n, rec in meta["materials"]]
    else:
        raise DumpFormatError("the sidecar names no materials (needed without a scene)",
                              path=meta_path)
    ppath = workdir / PARTICLES_OUT
    P = _load_table(ppath, PARTICLE_COLUMNS)
    if P.shape[0] != int(res["n_particles"]):
        raise DumpFormatError(f"{P.shape[0]} rows, the result file says {res['n_particles']}",
                              path=ppath)
    cpath = workdir / CONTACTS_OUT
    C = _load_table(cpath, CONTACT_COLUMNS)
    if C.shape[0] != int(res["n_contacts"]):
        raise DumpFormatError(f"{C.shape[0]} rows, the result file says {res['n_contacts']}",
                              path=cpath)
    inp = workdir / PARTICLES_IN
    if inp.exists():
        try:
            n_in = np.load(inp, mmap_mode="r", allow_pickle=False).shape[0]
        except (ValueError, OSError, EOFError, IndexError) as exc:
            raise DumpFormatError(f"not a readable .npy table ({exc})", path=inp) from None
        if P.shape[0] != n_in:
            raise LostParticlesError(f"{P.shape[0]} particles in {ppath}, {n_in} were placed",
                                     engine=ENGINE)
    ids = integer_column(P[:, 0], "id", ppath)
    mat = integer_column(P[:, 1], "material", ppath)
    if np.any((mat < 0) | (mat >= len(materials))):
        raise DumpFormatError(f"material index outside 0..{len(materials) - 1}", path=ppath)
    size = np.asarray(res["cell_size"], float)
    walls = res.get("boundary", "periodic") == "walls"
    box_lo = np.asarray(res.get("box_lo", [0.0, 0.0, 0.0]), float)
    box_hi = box_lo + size
    pos = P[:, 2:5]
    rad = P[:, 5]
    row = {int(b): k for k, b in enumerate(ids)}
    try:
        ci = np.array([row[int(v)] for v in integer_column(C[:, 0], "id1", cpath)], dtype=np.int64)
        cj = np.array([row[int(v)] for v in integer_column(C[:, 1], "id2", cpath)], dtype=np.int64)
    except KeyError as exc:
        raise DumpFormatError(f"a contact names particle id {exc} that is not in {ppath.name}",
                              path=cpath) from None
    # caught here rather than by Packing.validate, which would name the particles file
    same = np.flatnonzero(ci == cj)
    if same.size:
        raise DumpFormatError(f"a contact joins particle id {int(ids[ci[same[0]]])} to itself",
                              path=cpath)
    branch = C[:, 5:8]
    # YADE's branch (pos2 + hSize cellDist - pos1) is already the shortest image for
    # touching spheres in a cell wider than two diameters; enforce it anyway
    if not walls:
        branch = branch - size * np.round(branch / size)
    # keep only touching pairs: YADE keeps interactions alive until the bounds separate
    keep = C[:, 2] > 0
    swap = ci > cj
    ci2 = np.where(swap, cj, ci)
    cj2 = np.where(swap, ci, cj)
    branch = np.where(swap[:, None], -branch, branch)
    contacts = Contacts(ci2[keep], cj2[keep], C[keep, 2], branch[keep], C[keep, 3],
                        np.full(int(keep.sum()), np.nan))
    packing = Packing(positions=pos, radii=rad, material=mat, materials=materials,
                      box_lo=box_lo, box_hi=box_hi, periodic=np.full(3, not walls),
                      contacts=contacts, ids=ids, stress=np.asarray(res["stress"], float),
                      attrs={"engine": ENGINE, "engine_version": str(res["yade_version"]),
                             **meta_provenance(meta),
                             # the names every packing has (docs/packing-format.md),
                             # and the deck's own as before
                             "steps": int(res["steps"]),
                             # left out, not NaN, when the result does not hold it
                             **({"timestep": float(res["timestep"]),
                                 "yade_timestep": float(res["timestep"])} if "timestep" in res
                                else {}),
                             "yade_version": str(res["yade_version"]),
                             "yade_steps": int(res["steps"]),
                             "yade_unbalanced": float(res.get("unbalanced", float("nan"))),
                             # the deck's own masses (a benchmark may
                             # override the scene's density_scale, render(density_scale=))
                             "yade_density_scale": json.dumps(meta.get("density_scale", {})),
                             "yade_density_scale_mode": str(meta.get("density_scale_mode",
                                                                     "unknown")),
                             # servo, damping, collider and restitution settings of the deck
                             "yade_servo": json.dumps(meta.get("servo", {}), sort_keys=True),
                             "contact_radius_definition": "sqrt(R* overlap) (Hertz), not stored"})
    if walls:
        packing.attrs.update(_walls_attrs(res))
    return packing.validate(source=str(ppath))


def _walls_attrs(res):
    """The stress attributes of a walls run: S2 of every contact with the deck's wall
    stresses beside it (``wall_stress``), or, from a deck before S2, the wall stresses
    as the stress (shear zero) and a ``stress_source`` that says so."""
    if "wall_stress" not in res:
        return {"stress_source": f"the deck's wall stresses ({RESULT_OUT}, a deck before "
                                 "eq. S2), shear zero by construction"}
    return {"wall_stress": np.asarray(res["wall_stress"], float),
            "wall_contacts": int(res["wall_contacts"]),
            "yade_wall_force_off_normal": float(res["wall_force_off_normal"]),
            "stress_source": "sphere-sphere and sphere-wall contact forces over the space "
                             "between the walls (docs/packing-format.md, eq. S2)"}
