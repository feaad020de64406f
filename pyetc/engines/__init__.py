"""DEM engine drivers and the ``pack`` orchestration.

A driver module (``liggghts.py``, ``yade.py``) provides:

``ENGINE``
    its name;
``DECK``
    the file name of the rendered deck inside the run directory;
``version() -> str``
    the engine's version string;
``render(scene, outdir) -> pathlib.Path``
    write the deck (and any data files it reads) into ``outdir``; return the deck path;
``run(scene, workdir, *, np=1, timeout, log_path) -> dict``
    run the rendered deck in ``workdir``; raise :class:`~pyetc.errors.EngineError`
    (or a subclass) on failure; return run facts (``wall``, ``steps``, ...);
``read_output(workdir, *, scene=None) -> Packing``
    import the dumps of a finished run (also used by ``pyetc import``).

:func:`pack` ties them together: render, run, import, check, write.
"""

from __future__ import annotations

import importlib
import json
import logging
import os
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from .. import __version__
from ..atomic import same_file
from ..errors import ConfigError, DumpFormatError, NoEquilibriumError, PyetcFileError
from ..packing import integral
from ..render import read_sidecar
from ..textfiles import read_json_object, read_text

log = logging.getLogger("pyetc.engines")

ENGINES = ("liggghts", "yade")

#: Largest overlap accepted in a finished packing, as a fraction of the smaller radius.
#: At 10 kPa Hertz overlaps of glass are ~1e-4 r and of rubber ~1e-2 r, but a small
#: glass bead pressed into large soft rubber spheres indents them by more: 5.6 % of the
#: bead radius at the most loaded contact of R_D 4, F 0.2, N 3000 (mean force ~3 %,
#: docs/engines-liggghts.md).  10 % means the packing is badly over-compressed or
#: exploded.
MAX_OVERLAP_FRACTION = 0.10


#: Geometric overlap (x the smaller radius) above which a pair must be in the contact
#: list.  Round-off in the dumped positions is ~1e-15 of a radius; a glass contact at
#: 10 kPa overlaps ~1e-4 of one.
MISSING_CONTACT_OVERLAP = 1e-9


def driver(name):
    """The driver module of engine ``name``."""
    if name not in ENGINES:
        raise ConfigError(f"unknown engine; choose one of {list(ENGINES)}", field="engine", value=name)
    return importlib.import_module(f"{__name__}.{name}")


def overlap_fraction(packing):
    """Largest overlap divided by the smaller radius of its pair (0 when no contacts)."""
    c = packing.contacts
    if not len(c):
        return 0.0
    rmin = np.minimum(packing.radii[c.i], packing.radii[c.j])
    return float(np.max(c.overlap / rmin))


def mean_masses(diameters, material, densities):
    """Mean particle mass (kg) of each material index.

    Parameters
    ----------
    diameters : (N,) array, m
    material : (N,) int array
        Material index of each particle.
    densities : sequence of float
        Density (kg/m^3) of each material index, as the deck uses it.

    Returns
    -------
    (M,) array
        A material without particles gets the mass of a sphere of the mean
        diameter of all particles (the decks still need a value for its type).
    """
    d = np.asarray(diameters, float)
    return np.array([np.mean(rho * np.pi / 6 * d[material == t] ** 3) if np.any(material == t)
                     else rho * np.pi / 6 * float(np.mean(d)) ** 3
                     for t, rho in enumerate(densities)])


def integer_column(values, name, path):
    """Column ``name`` of an engine's dump or table at ``path`` as int64; DumpFormatError
    naming it unless every value is a finite integer (a cast would read type 1.7 as 1,
    id 5.5 as 5, YADE's material 0.9 as 0 and NaN as junk).

    Above 2^53 a float no longer holds every integer, so such ids are refused too.
    """
    v = np.asarray(values, float)
    ok = integral(v)
    if not np.all(ok):
        k = int(np.flatnonzero(~ok)[0])
        raise DumpFormatError(f"column '{name}' must hold integers; row {k + 1} has "
                              f"{float(v[k])!r}", path=path)
    return v.astype(np.int64)


def missing_contacts(packing, *, rel_overlap=MISSING_CONTACT_OVERLAP):
    """Pairs that overlap in the final geometry but are not in the engine's contact list.

    An engine's collider that misses an approaching pair lets it overlap
    without a force; the geometry of the finished packing shows it.

    Parameters
    ----------
    packing : pyetc.packing.Packing
    rel_overlap : float
        Overlap, as a fraction of the pair's smaller radius, from which a pair counts.

    Returns
    -------
    count : int
        Overlapping pairs absent from the contact list.
    worst : float
        Largest such overlap over the smaller radius (0 when none).
    """
    from ..neighbors import find_pairs

    i, j, _, ov = find_pairs(packing.positions, packing.radii, packing.box_lo, packing.box_hi,
                             packing.periodic)
    rel = ov / np.minimum(packing.radii[i], packing.radii[j])
    keep = rel > rel_overlap
    c = packing.contacts
    n = np.int64(packing.n_particles)
    # one integer per unordered pair: min(i, j) * N + max(i, j)
    found = np.minimum(i[keep], j[keep]) * n + np.maximum(i[keep], j[keep])
    listed = (np.minimum(c.i, c.j).astype(np.int64) * n + np.maximum(c.i, c.j))
    absent = rel[keep][~np.isin(found, listed)]
    return int(absent.size), float(absent.max(initial=0.0))


def check_packing(packing, scene, *, log_path=None):
    """Raise NoEquilibriumError when the packing misses the scene's target state."""
    p_target = float(scene.compression["pressure"])
    tol = float(scene.compression["tolerance"])
    stress = packing.stress
    if not np.all(np.isfinite(stress)):
        raise NoEquilibriumError("the run reported no final stress", log=log_path, engine=scene.engine)
    diag = np.diag(stress)
    # every axis, with walls too (their stresses): the decks' servos hold each one
    bad = np.abs(diag - p_target) > tol * p_target
    if np.any(bad):
        raise NoEquilibriumError(
            f"final stress diagonal {np.array2string(diag, precision=4)} Pa misses the target "
            f"{p_target:g} Pa within {tol:.1%}", log=log_path, engine=scene.engine)
    ov = overlap_fraction(packing)
    if ov > MAX_OVERLAP_FRACTION:
        raise NoEquilibriumError(
            f"largest overlap is {ov:.3g} of the smaller radius (limit {MAX_OVERLAP_FRACTION})",
            log=log_path, engine=scene.engine)
    n_missing, worst = missing_contacts(packing)
    if n_missing:
        raise NoEquilibriumError(
            f"{n_missing} overlapping pair(s) missing from the engine's contact list (largest "
            f"overlap {worst:.3g} of the smaller radius): the engine's contact detection "
            f"missed them", log=log_path, engine=scene.engine)


RUN_INFO = "pyetc-run.json"


def read_run_record(workdir):
    """The run record ``pyetc-run.json`` of ``workdir`` as a dict ({} when absent).

    Raises
    ------
    DumpFormatError
        Naming the file, the field and its value when a field the import uses has
        the wrong type: ``wall`` and ``timestep`` (s) must be numbers, the time step
        a positive one; ``steps``, ``mpi_ranks`` and ``omp_threads`` whole numbers
        (0 or more steps, 1 or more ranks and threads); ``engine_version`` text.
        ``{"wall": "abc"}`` was a ValueError traceback with ``--scene`` and stored as a
        wall time in s without it.
    """
    path = Path(workdir) / RUN_INFO
    info = read_json_object(path)

    def bad(key, what):
        return DumpFormatError(f"field '{key}' must be {what}, got {info[key]!r}", path=path)

    for key in ("wall", "timestep"):
        v = info.get(key)
        # bool is an int to Python, not a number in a record
        if key in info and (isinstance(v, bool) or not isinstance(v, (int, float))):
            raise bad(key, "a number (s)")
    if "timestep" in info and not (np.isfinite(info["timestep"]) and info["timestep"] > 0):
        raise bad("timestep", "a positive time (s)")
    for key, least in (("steps", 0), ("mpi_ranks", 1), ("omp_threads", 1)):
        v = info.get(key)
        if key in info and (isinstance(v, bool) or not isinstance(v, int) or v < least):
            raise bad(key, f"a whole number >= {least}")
    if "engine_version" in info and not isinstance(info["engine_version"], str):
        raise bad("engine_version", "text")
    return info


def check_run_directory(engine, workdir, *, scene=None):
    """The render sidecar of run directory ``workdir``, refusing a directory that is
    missing or was rendered for another engine or (given ``scene``) another scene.

    Raises
    ------
    PyetcFileError
        ``workdir`` does not exist or is not a directory.
    ConfigError
        Its sidecar names another engine, or another scene digest or seed.
    """
    workdir = Path(workdir)
    if not workdir.exists():
        raise PyetcFileError(f"{workdir}: no such run directory")
    if not workdir.is_dir():
        raise PyetcFileError(f"{workdir}: not a directory (expected a {engine} run directory)")
    drv = driver(engine)
    meta = read_sidecar(workdir / drv.META)
    rendered = meta.get("engine")
    if rendered not in (None, "") and rendered != engine:
        raise ConfigError(f"{workdir} holds a {rendered} deck ({drv.META}); use the engine "
                          f"{rendered}", field="engine", value=engine)
    if scene is not None:
        for key, mine in (("scene_digest", scene.digest()), ("seed", scene.seed)):
            if meta.get(key) not in (None, "") and meta[key] != mine:
                raise ConfigError(f"the run in {workdir} was rendered from another scene "
                                  f"({key} {meta[key]!r} in {drv.META}, {mine!r} in the scene)",
                                  source=scene.source, field=key, value=mine)
    return meta


def _check_writable(path, what):
    """Refuse an unwritable ``path`` before a run touches anything."""
    path = Path(path)
    if path.is_dir():
        raise PyetcFileError(f"{path}: is a directory (the {what} is written here)")
    try:
        with open(path, "a"):
            pass
    except OSError as exc:
        raise PyetcFileError(f"{path}: cannot write the {what} ({exc.strerror})") from None


def run_deck(scene, workdir, *, np_=1, timeout=None, log_path):
    """Run an already rendered deck in ``workdir``; record the run facts in ``pyetc-run.json``.

    The directory, its deck and sidecar (engine, scene digest, seed) and the log path
    are checked before anything in the directory is touched.
    """
    drv = driver(scene.engine)
    timeout = float(timeout or scene.engine_options["timeout"])
    check_run_directory(scene.engine, workdir, scene=scene)
    if not (Path(workdir) / drv.DECK).is_file():
        raise PyetcFileError(f"{Path(workdir) / drv.DECK}: no {scene.engine} deck here; "
                             f"render one with 'pyetc render SCENE -o {workdir}'")
    _check_writable(log_path, "engine log")
    # a reused directory: the last run's record must not outlive a failed new run
    (Path(workdir) / RUN_INFO).unlink(missing_ok=True)
    info = drv.run(scene, Path(workdir), np=np_, timeout=timeout, log_path=log_path)
    info = {k: v for k, v in info.items() if k != "markers"}
    # the limit this run had: pyetc run --timeout may override the scene's (the pipeline
    # passes the config's, which may be newer than the scene file)
    info["timeout"] = timeout
    # --np is MPI ranks for LIGGGHTS and OpenMP threads for YADE (one process)
    if scene.engine == "yade":
        info["mpi_ranks"], info["omp_threads"] = 1, int(np_)
    else:
        info["mpi_ranks"] = int(np_)
    (Path(workdir) / RUN_INFO).write_text(json.dumps(info, default=str))
    return info


def import_run(engine, workdir):
    """Read a run directory without its scene: the dumps, plus what the run recorded.

    The render sidecar gives scene name and digest, template hash and seed (the
    engine readers add them); ``pyetc-run.json``, written by ``pyetc run``, gives the
    engine version that ran, the steps and the wall time.
    """
    workdir = Path(workdir)
    check_run_directory(engine, workdir)
    drv = driver(engine)
    packing = drv.read_output(workdir)
    info = read_run_record(workdir)
    for key, attr in (("engine_version", "engine_version"), ("steps", "steps"),
                      ("wall", "engine_wall_time"), ("mpi_ranks", "mpi_ranks"),
                      ("timestep", "timestep"), ("omp_threads", "omp_threads")):
        if info.get(key) not in (None, "") and attr not in packing.attrs:
            packing.attrs[attr] = info[key]
    if info:
        packing.attrs.setdefault("run_info", json.dumps(info, default=str))
    deck = workdir / drv.DECK
    if deck.is_file():
        packing.attrs.setdefault("deck", _read_deck(deck))
    return packing


def _read_deck(path):
    """The rendered deck's text for the provenance (UTF-8 or Latin-1: an edited deck
    with a Latin-1 comment was a UnicodeDecodeError traceback)."""
    return read_text(path, what="deck", error=lambda msg: DumpFormatError(msg, path=path))


def finalize(scene, workdir, output, *, log_path=None, t_start=None):
    """Import a finished run, check it against the scene, add provenance, write ``output``.

    Raises
    ------
    LostParticlesError, NoEquilibriumError
        When the run lost particles or missed the target state; no output is written.
    """
    from ..errors import LostParticlesError

    drv = driver(scene.engine)
    workdir = Path(workdir)
    meta = check_run_directory(scene.engine, workdir, scene=scene)
    info = read_run_record(workdir)
    packing = drv.read_output(workdir, scene=scene)
    if packing.n_particles != int(scene.counts().sum()):
        raise LostParticlesError(
            f"{packing.n_particles} particles in the output, {int(scene.counts().sum())} requested",
            log=log_path, engine=scene.engine)
    check_packing(packing, scene, log_path=log_path)
    deck = workdir / drv.DECK
    packing.attrs.update(scene.summary())
    packing.attrs.update({
        "engine": scene.engine,
        "deck": _read_deck(deck) if deck.exists() else "",
        "scene": scene.to_yaml(),
        "scene_digest": scene.digest(),
        "pyetc_version": __version__,
        "mpi_ranks": int(info.get("mpi_ranks", 1)),
        **({"omp_threads": int(info["omp_threads"])} if "omp_threads" in info else {}),
        # the step the engine really used (a driver may scale masses further)
        "timestep": float(info.get("timestep", scene.timestep())),
        "engine_wall_time": float(info.get("wall", np.nan)),
        "engine_timeout": float(info.get("timeout", scene.engine_options["timeout"])),
        "steps": int(info.get("steps") or packing.attrs.get("steps")
                     or packing.attrs.get("yade_steps") or -1),
        "max_overlap_fraction": overlap_fraction(packing),
        "run_info": json.dumps(info, default=str),
    })
    # what ran and what rendered it: the run's own record and the deck's sidecar,
    # never the engine and templates installed now (left out when those are silent)
    version = info.get("engine_version") or packing.attrs.get("engine_version")
    if version:
        packing.attrs["engine_version"] = str(version)
    if meta.get("template_hash"):
        packing.attrs["template_hash"] = str(meta["template_hash"])
    if t_start is not None:
        packing.attrs["wall_time"] = time.monotonic() - t_start
    else:
        packing.attrs["wall_time"] = float(info.get("wall", np.nan))
    packing.write(output)
    log.info("%s: %d particles, porosity %.4f, Z %.3f", output, packing.n_particles,
             packing.porosity(), packing.coordination())
    return packing


def pack(scene, output, *, np_=1, workdir=None, keep_workdir=False, timeout=None):
    """Make a packing of ``scene`` with its engine and write it to ``output`` (HDF5).

    Renders the deck, runs the engine and imports the result
    (:func:`run_deck`, :func:`finalize`).  The engine log is kept as
    ``<output stem>.log`` next to the output.  On any failure no output file is
    written and the error names the log; a packing an earlier run left at
    ``output`` is removed too, so that the log beside it is never another run's.

    Parameters
    ----------
    scene : pyetc.scene.Scene
    output : path
    np_ : int
        MPI ranks (LIGGGHTS) or OpenMP threads (YADE).
    workdir : path, optional
        Where to render and run; a temporary directory by default.
    keep_workdir : bool
        Keep the temporary run directory (dumps, deck) after success.
    timeout : float, optional
        Wall-clock limit in s (default: scene ``engine_options.timeout``).

    Returns
    -------
    Packing
    """
    drv = driver(scene.engine)
    output = Path(output)
    output.parent.mkdir(parents=True, exist_ok=True)
    if output.is_dir():
        raise PyetcFileError(f"{output}: is a directory (the packing file is written here)")
    log_path = output.with_suffix(".log")
    if same_file(output, log_path):
        # the log would be replaced by the packing, or deleted with a failed one
        raise ConfigError("the engine log is written to OUTPUT with the suffix .log; give "
                          "the packing another suffix (.h5)", field="output", value=str(output))
    if scene.source:
        for path, what in ((output, "packing"), (log_path, "engine log")):
            if same_file(path, scene.source):
                # a failed run removes the output: the scene itself would be lost
                raise ConfigError(f"the {what} would replace the scene file; choose another "
                                  f"output name", field="output", value=str(output))
    _check_writable(log_path, "engine log")
    tmpdir = None
    if workdir is None:
        tmpdir = tempfile.mkdtemp(prefix=f".pyetc-{scene.name}-", dir=output.parent)
        workdir = Path(tmpdir)
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    try:
        # from here on the log beside the output is this run's, even if it fails before
        # the engine starts (a failed render left an earlier run's log, as if this one's)
        log_path.write_text(f"# pyetc {__version__}: packing scene {scene.name!r} into "
                            f"{output}; rendering the deck\n")
        drv.render(scene, workdir)
        run_deck(scene, workdir, np_=np_, timeout=timeout, log_path=log_path)
        packing = finalize(scene, workdir, output, log_path=log_path, t_start=t0)
    except BaseException:
        # a packing left from an earlier run would sit beside this run's failure log
        # as if it were this scene's result
        output.unlink(missing_ok=True)
        if tmpdir is None or keep_workdir:
            log.warning("the failed run's directory is kept: %s", workdir)
        raise
    finally:
        if tmpdir is not None and not keep_workdir:
            shutil.rmtree(tmpdir, ignore_errors=True)
    if tmpdir is not None and keep_workdir:
        log.warning("the run directory is kept: %s", workdir)
    return packing


def cleanup_failed(workdir):
    """Remove a failed run directory (the log stays next to the output)."""
    if workdir and os.path.isdir(workdir):
        shutil.rmtree(workdir, ignore_errors=True)
