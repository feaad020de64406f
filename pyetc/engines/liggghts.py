"""LIGGGHTS 3.8.0 driver: render the packing deck, run it, import its dumps.

The deck (``templates/liggghts/in.packing.j2``, described in
``docs/engines-liggghts.md``) starts from a loose, non-overlapping cloud that
pyetc writes itself (:func:`initial_cloud`, seeded with ``scene.seed``), so the
same seed gives the same packing and any engine can start from the same
cloud.  It then drives a per-axis strain-rate servo on the periodic box to the
target pressure, relaxes with the box frozen, re-checks pressure and the
unbalanced force ratio, and dumps particles, contacts and the final state at
full precision.

Files in a run directory::

    in.packing        the rendered deck
    particles.data    initial cloud (LAMMPS data file, atom_style granular)
    pyetc-meta.json   materials and run settings, so read_output works without a scene
    particles.dump    id type x y z radius          (written at the end)
    contacts.dump     compute pair/gran/local rows  (written at the end)
    state.txt         box, stress tensor, steps, unbalanced ratio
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
                      NoEquilibriumError, PyetcFileError, SceneError)
from ..packing import Contacts, Packing
from ..render import render_template
from .runner import run_engine, which

ENGINE = "liggghts"
EXECUTABLE = "liggghts"
DECK = "in.packing"
DATA = "particles.data"
META = "pyetc-meta.json"
PARTICLE_DUMP = "particles.dump"
CONTACT_DUMP = "contacts.dump"
STATE = "state.txt"

#: Columns of ``compute pair/gran/local id force force_normal force_tangential
#: contactArea delta`` in the order LIGGGHTS writes them (set by its code, not by
#: the keyword order).
CONTACT_COLUMNS = ("id1", "id2", "periodic", "fx", "fy", "fz", "fnx", "fny", "fnz",
                   "ftx", "fty", "ftz", "contact_area", "delta")
PARTICLE_COLUMNS = ("id", "type", "x", "y", "z", "radius")

#: Deck settings that are not part of the scene schema.  Gains and damping rates
#: are given per *reference* time step dt0 = the scene's time step without density
#: scaling, so a run with density scaling follows the same physical protocol (same
#: servo rates, same damping) with a longer step; see docs/engines-liggghts.md.
DEFAULT_OPTIONS = {
    # fix deform (and the pressure it reads) acts every this many steps; LIGGGHTS
    # re-parses the servo formulas at each evaluation, which cost 3x the pair forces
    # when done every step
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
    # steps between servo checks and length of one relaxation round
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
}

ERROR_PATTERNS = (r"^ERROR", r"ERROR on proc", r"Segmentation fault", r"Lost atoms")


# --------------------------------------------------------------------------- helpers
def _is_root():
    return hasattr(os, "geteuid") and os.geteuid() == 0


@functools.lru_cache(maxsize=1)
def version():
    """LIGGGHTS version string, e.g. ``'LIGGGHTS-PUBLIC 3.8.0'``."""
    exe = which(EXECUTABLE)
    try:
        out = subprocess.run([exe, "-h"], capture_output=True, text=True, timeout=30,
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
    """The scene's time step without density scaling (s): the unit of servo and damping rates."""
    import copy

    ref = copy.copy(scene)
    ref.engine_options = {**scene.engine_options, "density_scale": 1.0}
    return ref.timestep()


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


# --------------------------------------------------------------------------- render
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
    if scene.boundary != "periodic":
        raise SceneError("the LIGGGHTS deck supports only boundary: periodic so far",
                         source=scene.source, field="boundary", value=scene.boundary)
    opts = _options(options)
    every = int(opts["deform_every"])
    if every < 1 or int(opts["chunk"]) % every or int(opts["relax_steps"]) % every:
        raise SceneError("chunk and relax_steps must be multiples of deform_every",
                         field="options.deform_every", value=every)
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    names = scene.material_names
    mats = [scene.materials[m] for m in names]
    pos, d, mat, edge = initial_cloud(scene)
    n = d.size
    dt = scene.timestep()
    dt0 = reference_timestep(scene)
    rho = np.array([m["density"] * scene.density_scale(nm) for nm, m in zip(names, mats)])

    lines = ["LIGGGHTS data file written by pyetc (initial cloud)", "",
             f"{n} atoms", f"{len(names)} atom types", "",
             f"0 {edge:.17g} xlo xhi", f"0 {edge:.17g} ylo yhi", f"0 {edge:.17g} zlo zhi", "",
             "Atoms", ""]
    # atom_style granular: atom-ID atom-type diameter density x y z
    for k in range(n):
        lines.append(f"{k + 1} {mat[k] + 1} {d[k]:.17g} {rho[mat[k]]:.17g} "
                     f"{pos[k, 0]:.17g} {pos[k, 1]:.17g} {pos[k, 2]:.17g}")
    (outdir / DATA).write_text("\n".join(lines) + "\n")

    # mass-proportional damping: gamma_type = c * <m>_type / dt; fix viscous takes one
    # gamma and per-type scale factors
    mean_mass = np.array([np.mean(rho[t] * np.pi / 6 * d[mat == t] ** 3) if np.any(mat == t)
                          else rho[t] * np.pi / 6 * float(np.mean(d)) ** 3
                          for t in range(len(names))])
    gamma = float(opts["damping_per_step"]) * mean_mass / dt0
    stiff = max(scene.materials, key=lambda k: scene.materials[k]["shear_modulus"])
    context = {
        "scene_name": scene.name,
        "scene_digest": scene.digest(),
        "seed": scene.seed,
        "n_particles": n,
        "material_names": names,
        "ntypes": len(names),
        "young": [f"{m['young']:.17g}" for m in mats],
        "poisson": [f"{m['poisson']:.17g}" for m in mats],
        # mixing rules: mean restitution, smaller friction (as YADE's FrictMat does)
        "restitution": _pair_matrix([m["restitution"] for m in mats], "mean"),
        "friction": _pair_matrix([m["friction"] for m in mats], "min"),
        "timestep": f"{dt:.17g}",
        "timestep_factor": scene.engine_options["timestep_factor"],
        "density_scale": scene.engine_options.get("density_scale", 1.0),
        "stiff_material": stiff,
        "skin": f"{opts['skin_share'] * float(d.min()):.6g}",
        "pressure": f"{float(scene.compression['pressure']):.17g}",
        "tolerance": f"{float(scene.compression['tolerance']):.17g}",
        "servo_tolerance": f"{opts['servo_tolerance_share'] * float(scene.compression['tolerance']):.17g}",
        "unbalanced": f"{float(scene.compression['unbalanced']):.17g}",
        "gain": f"{opts['gain_per_step'] / dt0:.17g}",
        "gain_max": f"{opts['gain_max_per_step'] / dt0:.17g}",
        "gain_min": f"{opts['gain_min_per_step'] / dt0:.17g}",
        "relax_rounds": int(opts["relax_rounds"]),
        "servo_unbalanced_factor": f"{opts['servo_unbalanced_factor']:.6g}",
        "gain_up": f"{opts['gain_up']:.6g}",
        "slow_factor": f"{opts['slow_factor']:.6g}",
        "deform_every": int(opts["deform_every"]),
        "chunk": int(opts["chunk"]),
        "relax_steps": int(opts["relax_steps"]),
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
        "seed": scene.seed,
        "n_particles": n,
        "materials": [[nm, m] for nm, m in zip(names, mats)],
        "type_of_material": {nm: k + 1 for k, nm in enumerate(names)},
        "density_used": dict(zip(names, rho.tolist())),
        "timestep": dt,
        "reference_timestep": dt0,
        "initial_solid_fraction": float(scene.compression["initial_solid_fraction"]),
        "initial_edge": edge,
        "options": opts,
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
    for line in path.read_text().splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        key, *rest = line.split()
        try:
            vals[key] = [float(x) for x in rest]
        except ValueError:
            raise DumpFormatError(f"bad number in line {line!r}", path=path) from None
    need = {"box": 6, "stress": 6, "steps": 1, "unbalanced": 1}
    for key, k in need.items():
        if len(vals.get(key, ())) != k:
            raise DumpFormatError(f"line '{key}' with {k} values is missing or truncated", path=path)
    s = vals["stress"]
    stress = np.array([[s[0], s[3], s[4]], [s[3], s[1], s[5]], [s[4], s[5], s[2]]])
    return {"box": np.array(vals["box"]), "stress": stress, "steps": int(vals["steps"][0]),
            "unbalanced": vals["unbalanced"][0],
            "relax_rounds": int(vals.get("relax_rounds", [0])[0]),
            "atoms": int(vals.get("atoms", [-1])[0])}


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
    try:
        info = run_engine(command(np), cwd=workdir, log_path=log_path, timeout=timeout,
                          engine=ENGINE, error_patterns=ERROR_PATTERNS,
                          desc=f"liggghts {scene.name}")
    except EngineTimeoutError:
        raise
    except EngineError as exc:
        text = Path(log_path).read_text(errors="replace") if Path(log_path).exists() else ""
        if "PYETC_FAIL lost_particles" in text or "Lost atoms" in text:
            raise LostParticlesError(str(exc).split(" (see log")[0].removeprefix(f"{ENGINE}: "),
                                     log=log_path, engine=ENGINE) from None
        if "PYETC_FAIL no_equilibrium" in text:
            raise NoEquilibriumError(str(exc).split(" (see log")[0].removeprefix(f"{ENGINE}: "),
                                     log=log_path, engine=ENGINE) from None
        raise
    if not (workdir / STATE).exists() or not (workdir / PARTICLE_DUMP).exists():
        raise EngineError("the deck ended without writing its final state and dumps",
                          log=log_path, engine=ENGINE)
    st = read_state(workdir / STATE)
    info.update({
        "steps": st["steps"],
        "pressure": _trace(st["stress"]) / 3.0,
        "stress": st["stress"].tolist(),
        "unbalanced": st["unbalanced"],
        "relax_rounds": st["relax_rounds"],
        "np": int(np),
    })
    return info


def _trace(a):
    return float(np.trace(np.asarray(a)))


# --------------------------------------------------------------------------- read
def _read_dump(path, kind, required):
    """Parse one LAMMPS-style dump snapshot; return (header dict, column names, data)."""
    path = Path(path)
    if not path.exists():
        raise DumpFormatError("dump file is missing", path=path)
    lines = path.read_text(errors="replace").splitlines()
    count_item = "ITEM: NUMBER OF ATOMS" if kind == "atoms" else "ITEM: NUMBER OF ENTRIES"
    data_item = "ITEM: ATOMS" if kind == "atoms" else "ITEM: ENTRIES"
    try:
        k = lines.index(count_item)
        nrows = int(lines[k + 1])
        kb = next(i for i, ln in enumerate(lines) if ln.startswith("ITEM: BOX BOUNDS"))
        bounds = np.array([[float(x) for x in lines[kb + 1 + a].split()[:2]] for a in range(3)])
        kd = next(i for i, ln in enumerate(lines) if ln.startswith(data_item))
    except (ValueError, IndexError, StopIteration):
        raise DumpFormatError(f"truncated or not a {kind} dump (header incomplete)", path=path) from None
    cols = lines[kd][len(data_item):].split()
    missing = [c for c in required if c not in cols]
    if missing:
        raise DumpFormatError(f"dump lacks column(s) {', '.join(missing)} (has {' '.join(cols)})",
                              path=path)
    body = [ln for ln in lines[kd + 1:] if ln.strip()]
    if len(body) != nrows:
        raise DumpFormatError(f"truncated: header announces {nrows} rows, found {len(body)}", path=path)
    if nrows == 0:
        return {"bounds": bounds}, cols, np.zeros((0, len(cols)))
    rows = [ln.split() for ln in body]
    bad = next((i for i, r in enumerate(rows) if len(r) != len(cols)), None)
    if bad is not None:
        raise DumpFormatError(f"truncated: row {bad + 1} has {len(rows[bad])} of {len(cols)} "
                              f"columns", path=path)
    try:
        data = np.array(rows, dtype=float)
    except ValueError:
        raise DumpFormatError("a row holds a non-number", path=path) from None
    return {"bounds": bounds}, cols, data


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
        A dump is missing, truncated or lacks columns (the message names the file).
    """
    workdir = Path(workdir)
    meta_path = workdir / META
    meta = {}
    if meta_path.exists():
        try:
            meta = json.loads(meta_path.read_text())
        except json.JSONDecodeError as exc:
            raise DumpFormatError(f"not valid JSON ({exc})", path=meta_path) from None
    if scene is not None:
        materials = [(nm, dict(scene.materials[nm])) for nm in scene.material_names]
    elif meta.get("materials"):
        materials = [(nm, dict(rec)) for nm, rec in meta["materials"]]
    else:
        raise PyetcFileError(f"{meta_path}: no scene given and no material sidecar; cannot name "
                             f"the materials of this run")

    hdr, cols, pdata = _read_dump(workdir / PARTICLE_DUMP, "atoms", PARTICLE_COLUMNS)
    col = {c: i for i, c in enumerate(cols)}
    order = np.argsort(pdata[:, col["id"]], kind="stable")
    pdata = pdata[order]
    ids = pdata[:, col["id"]].astype(np.int64)
    types = pdata[:, col["type"]].astype(np.int64)
    pos = pdata[:, [col["x"], col["y"], col["z"]]]
    radii = pdata[:, col["radius"]]
    if np.any((types < 1) | (types > len(materials))):
        raise DumpFormatError(f"atom type outside 1..{len(materials)}", path=workdir / PARTICLE_DUMP)

    state_path = workdir / STATE
    if state_path.exists():
        st = read_state(state_path)
        box = st["box"].reshape(3, 2)
        stress = st["stress"]
        extra = {"steps": st["steps"], "unbalanced_engine": st["unbalanced"]}
    else:
        box = hdr["bounds"]
        stress = None
        extra = {}
    lo, hi = box[:, 0], box[:, 1]

    contact_cols = [f"c_fc[{k}]" for k in range(1, len(CONTACT_COLUMNS) + 1)]
    _, ccols, cdata = _read_dump(workdir / CONTACT_DUMP, "local", contact_cols)
    cc = {c: i for i, c in enumerate(ccols)}
    cd = {name: cdata[:, cc[c]] for name, c in zip(CONTACT_COLUMNS, contact_cols)}
    pk = Packing(positions=pos, radii=radii, material=types - 1, materials=materials,
                 box_lo=lo, box_hi=hi, periodic=np.array([True, True, True]), ids=ids,
                 stress=stress)
    if len(cdata):
        id1 = cd["id1"].astype(np.int64)
        id2 = cd["id2"].astype(np.int64)
        i = np.searchsorted(ids, id1)
        j = np.searchsorted(ids, id2)
        bad = (i >= ids.size) | (j >= ids.size)
        bad |= ids[np.minimum(i, ids.size - 1)] != id1
        bad |= ids[np.minimum(j, ids.size - 1)] != id2
        if np.any(bad):
            raise DumpFormatError(f"contact names particle id {int(id1[bad][0])} or "
                                  f"{int(id2[bad][0])} absent from {PARTICLE_DUMP}",
                                  path=workdir / CONTACT_DUMP)
        a, b = np.minimum(i, j), np.maximum(i, j)
        # each pair once (newton off writes a pair once; guard MPI/periodic duplicates)
        _, first = np.unique(a * ids.size + b, return_index=True)
        first = np.sort(first)
        a, b = a[first], b[first]
        fn = np.stack([cd["fnx"], cd["fny"], cd["fnz"]], axis=1)[first]
        branch = pk.minimum_image(pos[b] - pos[a])
        pk.contacts = Contacts(a, b, cd["delta"][first], branch,
                               normal_force=np.linalg.norm(fn, axis=1),
                               area=cd["contact_area"][first])
    pk.attrs.update(extra)
    pk.attrs["engine"] = ENGINE
    if meta:
        pk.attrs["density_used"] = json.dumps(meta.get("density_used", {}))
        pk.attrs["liggghts_options"] = json.dumps(meta.get("options", {}))
    return pk.validate(source=str(workdir))
