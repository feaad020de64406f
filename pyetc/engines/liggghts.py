"""LIGGGHTS 3.8.0 driver: render the packing deck, run it, import its dumps.

The deck (``templates/liggghts/in.packing.j2``, described in
``docs/engines-liggghts.md``) starts from a loose, non-overlapping cloud that
pyetc writes itself (:func:`initial_cloud`, seeded with ``scene.seed``), so the
same seed gives the same packing and any engine can start from the same
cloud.  It then drives a per-axis strain-rate servo on the periodic box (or on
six frictionless walls, ``boundary: walls``) to the target pressure, relaxes with
the box frozen, re-checks pressure and the unbalanced force ratio, and dumps
particles, contacts and the final state at full precision.

Files in a run directory::

    in.packing        the rendered deck
    particles.data    initial cloud (LAMMPS data file, atom_style granular)
    pyetc-meta.json   materials and run settings, so read_output works without a scene
    particles.dump    id type x y z radius          (written at the end)
    contacts.dump     compute pair/gran/local rows  (written at the end)
    state.txt         box, stress tensor, contact virial, steps, unbalanced ratio
    w??.stl           the six wall meshes (boundary: walls only)
"""

from __future__ import annotations

import functools
import json
import os
import re
import subprocess
from pathlib import Path

import numpy as np

from ..errors import (DumpFormatError, EngineError, EngineTimeoutError, LostParticlesError,
                      NoEquilibriumError, SceneError)
from ..packing import Packing
from ..readers.dump import atoms_by_id, read_snapshot, read_wall_contacts
from ..readers.pair_local import engine_contacts, pair_columns, read_pair_dump
from ..render import SIDECAR, meta_provenance, read_sidecar, render_template, template_hash
from ..scene import PROTOCOL_TIMESTEP_FACTOR, hertz_overlap, mean_contact_force
from ..textfiles import read_text
from . import mean_masses
from .runner import FAIL_RE, run_engine, which

ENGINE = "liggghts"
EXECUTABLE = "liggghts"
DECK = "in.packing"
DATA = "particles.data"
META = SIDECAR
PARTICLE_DUMP = "particles.dump"
CONTACT_DUMP = "contacts.dump"
WALL_DUMP = "walls.dump"
STATE = "state.txt"

#: The keywords of the deck's ``compute pair/gran/local``, and the columns they write,
#: in the order LIGGGHTS writes them (set by its code, not by the keyword order;
#: :func:`pyetc.readers.pair_local.pair_columns`).
CONTACT_KEYWORDS = ("id", "force", "force_normal", "force_tangential", "contactArea", "delta")
CONTACT_COLUMNS = tuple(pair_columns(CONTACT_KEYWORDS))
#: The same for the walls deck's ``compute wall/gran/local`` (walls.dump): the
#: particle-wall contacts, for the stress inside the walls (docs/packing-format.md, eq. S2).
WALL_KEYWORDS = ("pos", "id", "force", "force_normal", "force_tangential", "contactArea",
                 "delta")
WALL_COLUMNS = tuple(pair_columns(WALL_KEYWORDS, wall=True))
PARTICLE_COLUMNS = ("id", "type", "x", "y", "z", "radius")

#: Deck settings that are not part of the scene schema.  Gains and damping rates
#: are given per protocol step dt0 (:func:`reference_timestep`; the scene's
#: PROTOCOL_TIMESTEP_FACTOR x the unscaled Rayleigh time), so a longer integration
#: step (``timestep_factor``) or density scaling runs the same physical protocol in
#: fewer steps; ``chunk`` and ``relax_steps`` count protocol steps and are converted
#: to integration steps (docs/engines-liggghts.md, "Time step and materials").
DEFAULT_OPTIONS = {
    # fix deform (and the pressure it reads) acts every this many protocol steps
    # (at least every integration step); LIGGGHTS re-parses the servo formulas at each
    # evaluation, which cost 3x the pair forces when done every step
    "deform_every": 5,
    # servo gain k (strain per step per unit relative pressure error): start and
    # upper bound, lower bound, growth factor when the error shrinks too slowly
    "gain_per_step": 2.0e-5,
    "gain_max_per_step": 2.0e-4,
    "gain_min_per_step": 1.0e-9,
    "gain_up": 1.5,
    # "too slowly": the error kept more than this share of itself over one chunk
    "slow_factor": 0.7,
    # servo stops when every axis is within this share of the scene tolerance
    "servo_tolerance_share": 0.5,
    # protocol steps between servo checks and of one relaxation round (converted to
    # integration steps, multiples of deform_every)
    "chunk": 1000,
    "relax_steps": 2000,
    # relax rounds in a row (while |P/P_t - 1| < 3 tolerances) before the servo resumes
    "relax_rounds": 10,
    # the servo hands over to relaxation when the unbalanced ratio is below this
    # multiple of the scene's threshold
    "servo_unbalanced_factor": 1.0,
    # mass-proportional viscous damping: gamma_i = c m_i / dt0
    "damping_per_step": 1.0e-4,
    # neighbour skin as a share of the smallest diameter
    "skin_share": 0.3,
    # gain cut x osc_cut when the sampled mean pressure oscillates within a chunk with a
    # standard deviation above osc_share x target (servo limit cycle)
    "osc_share": 0.3,
    "osc_cut": 0.25,
    # once the packing carries load (mean contacts per particle >= gas_coordination) the
    # strain per servo update at full error is at most cap_share x the Hertz contact
    # strain of the stiffest material at the target pressure (hertz_strain)
    "gas_coordination": 1.0,
    "cap_share": 2.0,
}



def hertz_strain(scene):
    """Contact strain delta/d of the stiffest material in use at the target pressure.

    Effective-medium estimate for equal Hertz spheres: the Hertz overlap under the
    mean contact force 4 pi R^2 p / (phi Z) (:func:`pyetc.scene.mean_contact_force`,
    phi Z = 3.7), with E* = E / (2 (1 - nu^2)) and R* = R / 2; equivalently
    P = phi Z E* (delta/R)^(3/2) / (3 sqrt(2) pi).
    Glass (preset glass-bead) at 10 kPa: 4.5e-5; rubber (Poisson 0.49): 3.7e-3.

    Parameters
    ----------
    scene : Scene
        Its materials with a positive volume fraction and ``compression.pressure``.

    Returns
    -------
    float
        delta / d (dimensionless).
    """
    stiff = scene.stiffest_material()
    m = scene.materials[stiff]
    e_star = m["young"] / (2.0 * (1.0 - m["poisson"] ** 2))
    p = float(scene.compression["pressure"])
    # the strain does not depend on the size: spheres of unit diameter
    return float(hertz_overlap(mean_contact_force(0.5, p), e_star, 0.25))

ERROR_PATTERNS = (r"^ERROR", r"ERROR on proc", r"Segmentation fault", r"Lost atoms")


# --------------------------------------------------------------------------- helpers
def _is_root():
    return hasattr(os, "geteuid") and os.geteuid() == 0


@functools.lru_cache(maxsize=1)
def version():
    """LIGGGHTS version string, e.g. ``'LIGGGHTS-PUBLIC 3.8.0'``."""
    exe = which(EXECUTABLE)
    try:
        out = subprocess.run([exe, "-log", "none", "-h"], capture_output=True, text=True, timeout=30,
                             stdin=subprocess.DEVNULL).stdout
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise EngineError(f"cannot run '{exe} -h' ({exc})", engine=ENGINE) from None
    m = re.search(r"LIGGGHTS \(Version ([^,)]+)", out)
    return m.group(1).strip() if m else "unknown"


def initial_cloud(scene, solid_fraction=None, *, max_trials=20000):
    """Seeded loose cloud of non-overlapping spheres in a periodic cube.

    Diameters and materials come from :meth:`Scene.sample_particles`; positions
    from random sequential addition with ``numpy.random.default_rng(scene.seed)``,
    largest particles first, each sphere kept clear of the others by 1 % of its
    radius (no initial contacts, so the first steps are force free).

    Parameters
    ----------
    scene : Scene
    solid_fraction : float, optional
        Default ``scene.compression['initial_solid_fraction']``.

    Returns
    -------
    positions : (N, 3) array, m, inside [0, L)
    diameters : (N,) array, m
    material : (N,) int array
    edge : float
        Cube edge L in m.
    """
    phi = float(solid_fraction or scene.compression["initial_solid_fraction"])
    d, mat = scene.sample_particles()
    n = d.size
    edge = (float(np.sum(np.pi / 6 * d ** 3)) / phi) ** (1 / 3)
    rng = np.random.default_rng(scene.seed)
    r = 0.5 * d
    gap = 1.01
    ncell = max(1, int(edge // (d.max() * gap)))
    cell = edge / ncell
    grid = {}
    pos = np.zeros((n, 3))
    for k in np.argsort(-d, kind="stable"):
        for _ in range(max_trials):
            p = rng.uniform(0.0, edge, 3)
            c = np.floor(p / cell).astype(int) % ncell
            cand = []
            for dx in (-1, 0, 1):
                for dy in (-1, 0, 1):
                    for dz in (-1, 0, 1):
                        cand.extend(grid.get(((c[0] + dx) % ncell, (c[1] + dy) % ncell,
                                              (c[2] + dz) % ncell), ()))
            if cand:
                cand = np.unique(cand) if ncell < 3 else np.asarray(cand)
                sep = pos[cand] - p
                sep -= edge * np.round(sep / edge)
                if np.any(np.einsum("ij,ij->i", sep, sep) < (gap * (r[cand] + r[k])) ** 2):
                    continue
            pos[k] = p
            grid.setdefault(tuple(c), []).append(k)
            break
        else:
            raise SceneError(
                f"could not place particle {k + 1} of {n} in the initial cloud after {max_trials} "
                f"trials; lower compression.initial_solid_fraction", source=scene.source,
                field="compression.initial_solid_fraction", value=phi)
    return pos, d, mat, edge


def reference_timestep(scene):
    """The protocol clock dt0 (s): the unit of servo gains, damping rates and chunks.

    :meth:`pyetc.scene.Scene.protocol_timestep` of the unscaled materials, whatever
    the scene's time step settings and ``density_scale``: they change the
    integration step only, not the physical compression protocol.
    """
    return scene.protocol_timestep()


def integration_steps(protocol_steps, dt0, dt, multiple):
    """Integration steps of length ``dt`` closest to ``protocol_steps`` of length ``dt0``.

    Rounded to a positive multiple of ``multiple`` (the servo period).
    """
    return int(multiple) * max(1, int(round(protocol_steps * dt0 / (dt * multiple))))


def _options(options):
    opts = dict(DEFAULT_OPTIONS)
    for key, val in (options or {}).items():
        if key not in opts:
            raise SceneError(f"unknown LIGGGHTS deck option; known are {sorted(opts)}",
                             field=f"options.{key}", value=key)
        opts[key] = val
    return opts


def _pair_matrix(values, rule):
    """Row-major type-pair matrix of a per-material property."""
    v = np.asarray(values, float)
    if rule == "min":
        m = np.minimum.outer(v, v)
    else:
        m = 0.5 * np.add.outer(v, v)
    return [f"{x:.17g}" for x in m.ravel()]


#: Walls: free space between the initial walls and the fixed simulation box, as a share
#: of the initial wall distance (room for an outward overshoot of the wall servo).
WALL_BOX_MARGIN = 0.25
WALL_IDS = ("wxlo", "wxhi", "wylo", "wyhi", "wzlo", "wzhi")


def _write_wall_meshes(outdir, w_lo, w_hi, b_lo, b_hi):
    """Write one two-triangle ASCII STL per wall; return the deck's wall records.

    Each wall is a square spanning the simulation box cross-section (shrunk by 1e-6 of
    the box so LIGGGHTS keeps every node inside the domain) at the initial wall position.
    """
    eps = 1e-6 * (b_hi - b_lo)
    lo, hi = b_lo + eps, b_hi - eps
    out = []
    for k, wid in enumerate(WALL_IDS):
        ax = k // 2
        pos = w_lo if k % 2 == 0 else w_hi
        u, v = [a for a in range(3) if a != ax]
        corners = []
        for cu, cv in ((lo, lo), (hi, lo), (hi, hi), (lo, hi)):
            c = [0.0, 0.0, 0.0]
            c[ax], c[u], c[v] = pos, cu, cv
            corners.append(c)
        normal = [0.0, 0.0, 0.0]
        normal[ax] = 1.0
        rows = [f"solid {wid}"]
        for tri in ((0, 1, 2), (0, 2, 3)):
            rows += [f"  facet normal {normal[0]:g} {normal[1]:g} {normal[2]:g}", "    outer loop"]
            rows += [f"      vertex {corners[i][0]:.17g} {corners[i][1]:.17g} {corners[i][2]:.17g}"
                     for i in tri]
            rows += ["    endloop", "  endfacet"]
        rows.append(f"endsolid {wid}")
        name = f"{wid}.stl"
        (Path(outdir) / name).write_text("\n".join(rows) + "\n")
        out.append({"id": wid, "stl": name, "pos": f"{pos:.17g}"})
    return out


# --------------------------------------------------------------------------- render
def deck_defaults():
    """The settings a rendered deck takes from this driver rather than the scene: what a
    newer pyetc may change without touching the scene or the template (the pipeline's
    render rule tracks them, :func:`pyetc.sweep.deck_inputs`)."""
    return {"options": dict(DEFAULT_OPTIONS), "wall_box_margin": WALL_BOX_MARGIN,
            "protocol_timestep_factor": PROTOCOL_TIMESTEP_FACTOR,
            "contact_keywords": list(CONTACT_KEYWORDS), "wall_keywords": list(WALL_KEYWORDS)}


def render(scene, outdir, *, options=None):
    """Write the deck, the initial cloud and the metadata sidecar into ``outdir``.

    Parameters
    ----------
    scene : Scene
    outdir : path
    options : dict, optional
        Overrides of :data:`DEFAULT_OPTIONS` (servo gains, damping, ...).

    Returns
    -------
    pathlib.Path
        The deck ``outdir/in.packing``.
    """
    walls = scene.boundary == "walls"
    opts = _options(options)
    every = int(opts["deform_every"])
    if (every < 1 or int(opts["chunk"]) % every or int(opts["relax_steps"]) % every
            or int(opts["relax_steps"]) % int(opts["chunk"])):
        # the chunk statistics (fix ave/time with period chunk) need every run to start
        # on a multiple of the chunk
        raise SceneError("chunk must be a multiple of deform_every and relax_steps a "
                         "multiple of chunk",
                         field="options.deform_every", value=every)
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    scene_names = scene.material_names
    pos, d, mat, edge = initial_cloud(scene)
    n = d.size
    # LIGGGHTS refuses a granular run whose atoms do not use type 1 ("Atom types must
    # start from 1"), e.g. a rubber-only scene that declares glass first: deck types
    # list the materials in use first (scene order), then the unused ones. The map is
    # kept in pyetc-meta.json (type_of_material) for the reader.
    in_use = sorted(set(mat.tolist()))
    type_order = in_use + [k for k in range(len(scene_names)) if k not in in_use]
    names = [scene_names[k] for k in type_order]
    mats = [scene.materials[m] for m in names]
    type_of = np.empty(len(scene_names), dtype=int)
    type_of[type_order] = np.arange(len(scene_names))
    mat = type_of[mat]  # from here on: deck type - 1
    dt = scene.timestep()
    dt0 = reference_timestep(scene)
    # chunk and relaxation lengths in integration steps; the relaxation round stays a
    # whole number of chunks (the chunk statistics need every run to start on one).
    # The servo period follows the protocol clock too: a servo acting every 5
    # integration steps of 0.5 t_R waits 3x longer in physical time, and a stiff glass
    # network then falls into a limit cycle (R_D 0.25, F 0.6, N 3000: +-10 % after
    # 234 000 steps); the default step of a scene with glass (the contact bound, 0.6 t_R
    # = 3.54 protocol steps) makes it every step, the old default 0.425 t_R every 2
    every = max(1, int(round(every * dt0 / dt)))
    chunk = integration_steps(int(opts["chunk"]), dt0, dt, every)
    relax_steps = chunk * (int(opts["relax_steps"]) // int(opts["chunk"]))
    eps_h = hertz_strain(scene)
    rho = np.array([m["density"] * scene.density_scale(nm) for nm, m in zip(names, mats)])

    ntypes_all = len(names) + (1 if walls else 0)
    if walls:
        # walls just clear of the cloud (centres in [0, L)); the fixed simulation box
        # leaves room for walls moving outward after an overshoot
        w_lo, w_hi = -1.01 * 0.5 * float(d.max()), edge + 1.01 * 0.5 * float(d.max())
        margin = WALL_BOX_MARGIN * (w_hi - w_lo)
        b_lo, b_hi = w_lo - margin, w_hi + margin
    else:
        b_lo, b_hi = 0.0, edge
    lines = ["LIGGGHTS data file written by pyetc (initial cloud)", "",
             f"{n} atoms", f"{ntypes_all} atom types", "",
             f"{b_lo:.17g} {b_hi:.17g} xlo xhi", f"{b_lo:.17g} {b_hi:.17g} ylo yhi",
             f"{b_lo:.17g} {b_hi:.17g} zlo zhi", "",
             "Atoms", ""]
    # atom_style granular: atom-ID atom-type diameter density x y z
    for k in range(n):
        lines.append(f"{k + 1} {mat[k] + 1} {d[k]:.17g} {rho[mat[k]]:.17g} "
                     f"{pos[k, 0]:.17g} {pos[k, 1]:.17g} {pos[k, 2]:.17g}")
    (outdir / DATA).write_text("\n".join(lines) + "\n")

    # mass-proportional damping: gamma_type = c * <m>_type / dt; fix viscous takes one
    # gamma and per-type scale factors
    mean_mass = mean_masses(d, mat, rho)
    gamma = float(opts["damping_per_step"]) * mean_mass / dt0
    stiff = scene.stiffest_material()
    young = [m["young"] for m in mats]
    poisson = [m["poisson"] for m in mats]
    restitution = [m["restitution"] for m in mats]
    friction = [m["friction"] for m in mats]
    wall_list = []
    if walls:
        # wall type: elastic constants and restitution of the stiffest material in
        # use, friction 0 against every type (pair matrices below)
        sm = scene.materials[stiff]
        young.append(sm["young"])
        poisson.append(sm["poisson"])
        restitution.append(sm["restitution"])
        wall_list = _write_wall_meshes(outdir, w_lo, w_hi, b_lo, b_hi)
    fric = np.minimum.outer(np.asarray(friction + [0.0] * walls, float),
                            np.asarray(friction + [0.0] * walls, float))
    context = {
        "scene_name": scene.name,
        "scene_digest": scene.digest(),
        "seed": scene.seed,
        "n_particles": n,
        "material_names": names,
        "ntypes": len(names),
        "ntypes_all": ntypes_all,
        "walls": walls,
        "wall_type": len(names) + 1,
        "wall_list": wall_list,
        "contact_keywords": CONTACT_KEYWORDS,
        "n_contact_columns": len(CONTACT_COLUMNS),
        "wall_keywords": WALL_KEYWORDS,
        "n_wall_columns": len(WALL_COLUMNS),
        "young": [f"{x:.17g}" for x in young],
        "poisson": [f"{x:.17g}" for x in poisson],
        # mixing rules: mean restitution, smaller friction (as YADE's FrictMat does);
        # the wall type has friction 0, so every wall contact is frictionless
        "restitution": _pair_matrix(restitution, "mean"),
        "friction": [f"{x:.17g}" for x in fric.ravel()],
        "timestep": f"{dt:.17g}",
        "timestep_factor": scene.engine_options["timestep_factor"],
        "density_scale": scene.density_scale(stiff),
        "stiff_material": stiff,
        "skin": f"{opts['skin_share'] * float(d.min()):.6g}",
        "pressure": f"{float(scene.compression['pressure']):.17g}",
        "tolerance": f"{float(scene.compression['tolerance']):.17g}",
        "servo_tolerance": f"{opts['servo_tolerance_share'] * float(scene.compression['tolerance']):.17g}",
        "unbalanced": f"{float(scene.compression['unbalanced']):.17g}",
        "gain": f"{opts['gain_per_step'] / dt0:.17g}",
        "gain_max": f"{opts['gain_max_per_step'] / dt0:.17g}",
        "gain_min": f"{opts['gain_min_per_step'] / dt0:.17g}",
        # strain per servo update = k dt every; k <= cap_share * hertz_strain / (every dt)
        "gain_jam": f"{opts['cap_share'] * eps_h / (every * dt):.17g}",
        "hertz_strain": f"{eps_h:.3g}",
        "cap_share": f"{opts['cap_share']:.6g}",
        "gas_coordination": f"{opts['gas_coordination']:.6g}",
        "osc_share": f"{opts['osc_share']:.6g}",
        "osc_cut": f"{opts['osc_cut']:.6g}",
        "relax_rounds": int(opts["relax_rounds"]),
        "servo_unbalanced_factor": f"{opts['servo_unbalanced_factor']:.6g}",
        "gain_up": f"{opts['gain_up']:.6g}",
        "slow_factor": f"{opts['slow_factor']:.6g}",
        "deform_every": every,
        "chunk": chunk,
        "relax_steps": relax_steps,
        "max_steps": int(scene.engine_options["max_steps"]),
        "damping": float(opts["damping_per_step"]),
        "damping_rate": f"{opts['damping_per_step'] / dt0:.6g}",
        "viscous_gamma": [f"{gamma[0]:.17g}"] if gamma[0] > 0 else ["0"],
        "viscous_scale": [f"{g / gamma[0]:.17g}" if gamma[0] > 0 else "1" for g in gamma],
    }
    deck = outdir / DECK
    deck.write_text(render_template(ENGINE, "in.packing.j2", context))
    meta = {
        "engine": ENGINE,
        "scene_name": scene.name,
        "scene_digest": scene.digest(),
        "template_hash": template_hash(ENGINE),
        "seed": scene.seed,
        "n_particles": n,
        "materials": [[nm, scene.materials[nm]] for nm in scene_names],
        "type_of_material": {nm: k + 1 for k, nm in enumerate(names)},
        "density_used": dict(zip(names, rho.tolist())),
        "timestep": dt,
        "reference_timestep": dt0,
        "protocol_timestep_factor": PROTOCOL_TIMESTEP_FACTOR,
        "chunk_steps": chunk,
        "deform_every_steps": every,
        "relax_steps": relax_steps,
        "initial_solid_fraction": float(scene.compression["initial_solid_fraction"]),
        "initial_edge": edge,
        "boundary": scene.boundary,
        "options": opts,
        "hertz_strain": eps_h,
        "contact_columns": list(CONTACT_COLUMNS),
    }
    (outdir / META).write_text(json.dumps(meta, indent=1, default=float))
    return deck


# --------------------------------------------------------------------------- run
def command(np=1):
    """The command line that runs the deck with ``np`` MPI ranks."""
    exe = which(EXECUTABLE)
    base = [exe, "-in", DECK, "-log", "none", "-echo", "none"]
    if int(np) <= 1:
        return base
    mpirun = which("mpirun")
    extra = ["--allow-run-as-root"] if _is_root() else []
    return [mpirun, *extra, "-np", str(int(np)), *base]


def read_state(path):
    """Parse ``state.txt`` into a dict (box (6,), stress (3,3), steps, unbalanced...)."""
    path = Path(path)
    if not path.exists():
        raise DumpFormatError("final state file is missing (the run did not finish)", path=path)
    vals = {}
    # read_text: UTF-8 or Latin-1 (a degree sign in a comment was a UnicodeDecodeError)
    text = read_text(path, what="final state file",
                     error=lambda msg: DumpFormatError(msg, path=path))
    for line in text.splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        key, *rest = line.split()
        if key == "boundary":
            vals[key] = rest
            continue
        try:
            vals[key] = [float(x) for x in rest]
        except ValueError:
            raise DumpFormatError(f"bad number in line {line!r}", path=path) from None
    need = {"box": 6, "stress": 6, "steps": 1, "unbalanced": 1}
    for key, k in need.items():
        if len(vals.get(key, ())) != k:
            raise DumpFormatError(f"line '{key}' with {k} values is missing or truncated", path=path)
    stress = _sym(vals["stress"])
    return {"box": np.array(vals["box"]), "stress": stress, "steps": int(vals["steps"][0]),
            "unbalanced": vals["unbalanced"][0],
            "relax_rounds": int(vals.get("relax_rounds", [0])[0]),
            "boundary": (vals.get("boundary") or ["periodic"])[0],
            "virial": (_sym(vals["virial"]) if len(vals.get("virial", ())) == 6 else None),
            "atoms": int(vals.get("atoms", [-1])[0])}


def _sym(s):
    """3x3 tensor from the six components xx yy zz xy xz yz."""
    return np.array([[s[0], s[3], s[4]], [s[3], s[1], s[5]], [s[4], s[5], s[2]]])


def run(scene, workdir, *, np=1, timeout, log_path):
    """Run the rendered deck in ``workdir``.

    Raises
    ------
    EngineTimeoutError
        The run exceeded ``timeout`` s.
    LostParticlesError
        LIGGGHTS lost atoms (exploding packing).
    NoEquilibriumError
        Pressure or balance not reached within ``max_steps``.
    EngineError
        Any other LIGGGHTS error.

    Returns
    -------
    dict
        ``wall`` (s), ``steps``, ``pressure`` (mean normal stress, Pa), ``stress``
        (3x3 list), ``unbalanced``, ``relax_rounds``, ``np``, ``markers``.
    """
    # ``np`` (the contract's name for MPI ranks) shadows numpy in this function
    workdir = Path(workdir)
    # a reused directory: the previous run's dumps must not pass for this run's
    for name in (STATE, PARTICLE_DUMP, CONTACT_DUMP, WALL_DUMP):
        (workdir / name).unlink(missing_ok=True)
    try:
        info = run_engine(command(np), cwd=workdir, log_path=log_path, timeout=timeout,
                          engine=ENGINE, error_patterns=ERROR_PATTERNS,
                          desc=f"liggghts {scene.name}")
    except EngineTimeoutError:
        raise
    except EngineError as exc:
        text = Path(log_path).read_text(errors="replace") if Path(log_path).exists() else ""
        # the deck's own PYETC_FAIL line says what failed; the log holds the rest
        m = FAIL_RE.search(str(exc))
        if "PYETC_FAIL lost_particles" in text or "Lost atoms" in text:
            # the deck's count, or LIGGGHTS' own "ERROR: Lost atoms: ..." line
            what = (m.group(2) if m and m.group(1) == "lost_particles" else
                    str(exc).splitlines()[0].split("engine run failed: ", 1)[-1])
            raise LostParticlesError(what, log=log_path, engine=ENGINE) from None
        if "PYETC_FAIL no_equilibrium" in text:
            what = m.group(2) if m and m.group(1) == "no_equilibrium" else "no equilibrium"
            raise NoEquilibriumError(
                f"no equilibrium within engine_options.max_steps="
                f"{int(scene.engine_options['max_steps'])}: {what}",
                log=log_path, engine=ENGINE) from None
        raise
    if not (workdir / STATE).exists() or not (workdir / PARTICLE_DUMP).exists():
        raise EngineError("the deck ended without writing its final state and dumps",
                          log=log_path, engine=ENGINE)
    text = Path(log_path).read_text(errors="replace") if Path(log_path).exists() else ""
    if "PYETC_DONE" not in text:
        # LIGGGHTS caught a signal, wrote a restart file and exited 0 part-way
        raise EngineError("the deck stopped before its end (no PYETC_DONE line in the log; "
                          "interrupted or killed?)", log=log_path, engine=ENGINE)
    st = read_state(workdir / STATE)
    m = re.search(r"LIGGGHTS \(Version ([^,)]+)", text)
    info.update({
        # the version that ran, from its own banner (an import later may see another)
        "engine_version": m.group(1).strip() if m else version(),
        "steps": st["steps"],
        "pressure": _trace(st["stress"]) / 3.0,
        "stress": st["stress"].tolist(),
        "unbalanced": st["unbalanced"],
        "relax_rounds": st["relax_rounds"],
        "np": int(np),
    })
    return info


def _walls_stress(pk, force, workdir, deck_stress, particle_step):
    """The stress inside the walls of a walls run, set on ``pk``; its attributes.

    With the run's ``walls.dump`` the stress is S2 of the particle and wall contacts
    (docs/packing-format.md, eq. S2; the walls' normal forces, as they are frictionless),
    which keeps the packing's shear; the deck's wall
    stresses (mean normal force per wall area, shear zero by construction) are kept as
    ``wall_stress``. A run directory of a deck before ``walls.dump`` keeps the deck's
    stress, and says so.
    """
    attrs = {"wall_stress": np.diag(deck_stress).copy()}
    path = workdir / WALL_DUMP
    if not path.exists():
        attrs["stress_source"] = (f"the deck's wall stresses ({STATE}; no {WALL_DUMP} in "
                                  "the run directory), shear zero by construction")
        return attrs
    from ..metrics import contact_stress

    # the deck's walls have friction 0 (the tangential parts in walls.dump were never applied)
    w = read_wall_contacts(pk, PARTICLE_DUMP, particle_step, path, WALL_KEYWORDS,
                           frictionless=True)
    pk.stress = contact_stress(np.vstack([pk.contacts.branch, w.lever]),
                               np.vstack([force, w.force]), pk.volume)
    attrs.update({"wall_contacts": len(w), "wall_contacts_file": WALL_DUMP,
                  "frictionless_walls": True,
                  "stress_source": f"contact forces of {CONTACT_DUMP} and wall contact "
                                   f"forces of {WALL_DUMP} (normal parts: frictionless "
                                   "walls) over the space between the walls "
                                   "(docs/packing-format.md, eq. S2)"})
    return attrs


def _trace(a):
    return float(np.trace(np.asarray(a)))


# --------------------------------------------------------------------------- read
def read_output(workdir, *, scene=None):
    """Import a finished LIGGGHTS run directory as a :class:`Packing`.

    Parameters
    ----------
    workdir : path
        Directory with ``particles.dump``, ``contacts.dump``, ``state.txt`` and
        ``pyetc-meta.json``.
    scene : Scene, optional
        Gives the materials; without it they come from ``pyetc-meta.json``.

    Raises
    ------
    DumpFormatError
        A dump or ``state.txt`` is missing (the run did not finish), truncated or
        lacks columns (the message names the file).
    """
    workdir = Path(workdir)
    meta_path = workdir / META
    meta = read_sidecar(meta_path)
    if scene is not None:
        materials = [(nm, dict(scene.materials[nm])) for nm in scene.material_names]
    elif meta.get("materials"):
        materials = [(nm, dict(rec)) for nm, rec in meta["materials"]]
    else:
        # a part of the run directory that is missing: a dump format error (exit 3), as
        # the YADE reader says it
        raise DumpFormatError("no scene given and no material sidecar; cannot name the "
                              "materials of this run (a run of another deck: import its "
                              "particle dump file with --types)", path=meta_path)

    pheader, cols, pdata = read_snapshot(workdir / PARTICLE_DUMP, "atoms", PARTICLE_COLUMNS)
    col = {c: i for i, c in enumerate(cols)}
    pdata, ids, types = atoms_by_id(pdata, col, workdir / PARTICLE_DUMP)
    pos = pdata[:, [col["x"], col["y"], col["z"]]]
    radii = pdata[:, col["radius"]]
    if np.any((types < 1) | (types > len(materials))):
        raise DumpFormatError(f"atom type outside 1..{len(materials)}", path=workdir / PARTICLE_DUMP)
    # deck type -> material index (types list the materials in use first; older run
    # directories without the map used type k+1 = material k)
    tom = meta.get("type_of_material")
    mat_names = [nm for nm, _ in materials]
    if tom:
        if set(tom) != set(mat_names):
            raise DumpFormatError(f"type_of_material names {sorted(tom)}, the materials are "
                                  f"{sorted(mat_names)}", path=meta_path)
        lut = np.empty(len(mat_names), dtype=np.int64)
        for nm, ty in tom.items():
            lut[int(ty) - 1] = mat_names.index(nm)
        material_index = lut[types - 1]
    else:
        material_index = types - 1

    # the deck writes state.txt last: without it the run did not finish, and the dump
    # header's box is the simulation box, not the packing's (with walls it holds the
    # margin around them: porosity 0.97 instead of 0.48)
    st = read_state(workdir / STATE)
    box = st["box"].reshape(3, 2)
    stress = st["stress"]
    extra = {"steps": st["steps"], "unbalanced_engine": st["unbalanced"]}
    if isinstance(meta.get("timestep"), (int, float)):
        # the step the deck ran with, as a packing made by pack records it
        extra["timestep"] = float(meta["timestep"])
    boundary = st["boundary"]
    if st["virial"] is not None:
        extra["contact_virial_pressure"] = float(np.trace(st["virial"]) / 3.0)
    lo, hi = box[:, 0], box[:, 1]

    pk = Packing(positions=pos, radii=radii, material=material_index, materials=materials,
                 box_lo=lo, box_hi=hi, periodic=np.full(3, boundary != "walls"), ids=ids,
                 stress=stress)
    _, values, written = read_pair_dump(workdir / CONTACT_DUMP, CONTACT_KEYWORDS)
    missing = [f"c_fc[{k + 1}]" for k, name in enumerate(CONTACT_COLUMNS) if name not in values]
    if missing:
        raise DumpFormatError(f"dump lacks column(s) {', '.join(missing)}",
                              path=workdir / CONTACT_DUMP)
    pk.contacts, force = engine_contacts(pk, values, workdir / CONTACT_DUMP,
                                         particle_file=PARTICLE_DUMP, written=written)
    if boundary == "walls":
        extra.update(_walls_stress(pk, force, workdir, stress, pheader["timestep"]))
    pk.attrs.update(extra)
    pk.attrs["engine"] = ENGINE
    pk.attrs.update(meta_provenance(meta))
    if meta:
        pk.attrs["density_used"] = json.dumps(meta.get("density_used", {}))
        pk.attrs["liggghts_options"] = json.dumps(meta.get("options", {}))
    return pk.validate(source=str(workdir))
