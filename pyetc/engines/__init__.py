"""DEM engine drivers and the ``pack`` orchestration.

A driver module (``liggghts.py``, ``yade.py``) provides:

``ENGINE``
    its name;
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
from ..errors import ConfigError, NoEquilibriumError, PackingError
from ..render import template_hash

log = logging.getLogger("pyetc.engines")

ENGINES = ("liggghts", "yade")

#: Largest overlap accepted in a finished packing, as a fraction of the smaller radius.
#: At 10 kPa Hertz overlaps of glass are ~1e-4 r and of rubber ~1e-2 r; 5 % means the
#: packing is badly over-compressed or exploded.
MAX_OVERLAP_FRACTION = 0.05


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


def check_packing(packing, scene, *, log_path=None):
    """Raise NoEquilibriumError when the packing misses the scene's target state."""
    p_target = float(scene.compression["pressure"])
    tol = float(scene.compression["tolerance"])
    stress = packing.stress
    if not np.all(np.isfinite(stress)):
        raise NoEquilibriumError("the run reported no final stress", log=log_path, engine=scene.engine)
    diag = np.diag(stress)
    if scene.boundary == "periodic":
        bad = np.abs(diag - p_target) > tol * p_target
    else:
        bad = np.abs(diag.mean() - p_target) > tol * p_target
    if np.any(bad):
        raise NoEquilibriumError(
            f"final stress diagonal {np.array2string(diag, precision=4)} Pa misses the target "
            f"{p_target:g} Pa within {tol:.1%}", log=log_path, engine=scene.engine)
    ov = overlap_fraction(packing)
    if ov > MAX_OVERLAP_FRACTION:
        raise NoEquilibriumError(
            f"largest overlap is {ov:.3g} of the smaller radius (limit {MAX_OVERLAP_FRACTION})",
            log=log_path, engine=scene.engine)


def pack(scene, output, *, np_=1, workdir=None, keep_workdir=False, timeout=None):
    """Make a packing of ``scene`` with its engine and write it to ``output`` (HDF5).

    The engine log is kept as ``<output stem>.log`` next to the output.  On any
    failure no output file is written and the error names the log.

    Parameters
    ----------
    scene : pyetc.scene.Scene
    output : path
    np_ : int
        MPI ranks (LIGGGHTS) or OpenMP threads (YADE).
    workdir : path, optional
        Where to render and run; a temporary directory by default.
    keep_workdir : bool
        Keep the run directory (dumps, deck) after success.
    timeout : float, optional
        Wall-clock limit in s (default: scene ``engine_options.timeout``).

    Returns
    -------
    Packing
    """
    drv = driver(scene.engine)
    output = Path(output)
    output.parent.mkdir(parents=True, exist_ok=True)
    log_path = output.with_suffix(".log")
    tmpdir = None
    if workdir is None:
        tmpdir = tempfile.mkdtemp(prefix=f"pyetc-{scene.name}-", dir=output.parent)
        workdir = Path(tmpdir)
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    timeout = float(timeout or scene.engine_options["timeout"])
    try:
        t0 = time.monotonic()
        deck = drv.render(scene, workdir)
        info = drv.run(scene, workdir, np=np_, timeout=timeout, log_path=log_path)
        packing = drv.read_output(workdir, scene=scene)
        if packing.n_particles != int(scene.counts().sum()):
            from ..errors import LostParticlesError

            raise LostParticlesError(
                f"{packing.n_particles} particles in the output, {int(scene.counts().sum())} requested",
                log=log_path, engine=scene.engine)
        check_packing(packing, scene, log_path=log_path)
        packing.attrs.update(scene.summary())
        packing.attrs.update({
            "engine": scene.engine,
            "engine_version": drv.version(),
            "template_hash": template_hash(scene.engine),
            "deck": Path(deck).read_text(),
            "scene": scene.to_yaml(),
            "scene_digest": scene.digest(),
            "pyetc_version": __version__,
            "mpi_ranks": int(np_),
            "timestep": scene.timestep(),
            "wall_time": time.monotonic() - t0,
            "engine_wall_time": float(info.get("wall", np.nan)),
            "steps": int(info.get("steps", -1)),
            "max_overlap_fraction": overlap_fraction(packing),
            "run_info": json.dumps({k: v for k, v in info.items() if k != "markers"}, default=str),
        })
        packing.write(output)
        if tmpdir is not None and not keep_workdir:
            shutil.rmtree(tmpdir, ignore_errors=True)
    except BaseException:
        if tmpdir is not None and not keep_workdir:
            shutil.rmtree(tmpdir, ignore_errors=True)
        raise
    log.info("%s: %d particles, porosity %.4f, Z %.3f, %.1f s", output, packing.n_particles,
             packing.porosity(), packing.coordination(), time.monotonic() - t0)
    return packing


def cleanup_failed(workdir):
    """Remove a failed run directory (the log stays next to the output)."""
    if workdir and os.path.isdir(workdir):
        shutil.rmtree(workdir, ignore_errors=True)
