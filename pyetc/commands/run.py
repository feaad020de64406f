"""``pyetc run``: run an already rendered deck (the pipeline's DEM stage)."""

from __future__ import annotations

import os
from pathlib import Path

from ..atomic import same_file
from ..engines import ENGINES, run_deck
from ..errors import ConfigError
from ..scene import load_scene
from ._options import COUNT, POSITIVE

NAME = "run"
HELP = "run a deck rendered by 'pyetc render' in its directory (writes pyetc-run.json)"


def add_arguments(p):
    p.add_argument("scene", help="scene YAML file the deck was rendered from")
    p.add_argument("workdir", help="directory holding the rendered deck")
    p.add_argument("--engine", choices=ENGINES,
                   help="override the scene's engine (as given to 'pyetc render')")
    p.add_argument("--np", type=COUNT, default=1, dest="np_",
                   help="MPI ranks for LIGGGHTS / OpenMP threads for YADE")
    p.add_argument("--timeout", type=POSITIVE, help="engine wall-clock limit in s")
    p.add_argument("--log", help="engine log file (default WORKDIR/engine.log)")


def _check_log(log, scene_path, workdir):
    """Refuse a log path that would replace the scene or a file of the deck."""
    real = os.path.realpath(log)
    # a hard link too: the log is written in place, which would truncate the scene
    if same_file(log, scene_path):
        raise ConfigError("the engine log would replace the scene file; choose another name",
                          field="log", value=log)
    if os.path.isdir(real):
        raise ConfigError("the engine log is a file, not a directory", field="log", value=log)
    inside = os.path.dirname(real) == os.path.realpath(workdir)
    if inside and not real.endswith(".log"):
        # the deck, its data file and sidecar, or what the run writes there (dumps,
        # state.txt, pyetc-run.json): only a .log name is the log's (an earlier log may
        # be replaced)
        raise ConfigError("in the run directory the engine log must be a .log file (the "
                          "other names are the deck's or the run's)", field="log", value=log)


def run(args):
    scene = load_scene(args.scene, engine=args.engine)
    log = args.log or str(Path(args.workdir) / "engine.log")
    _check_log(log, args.scene, args.workdir)
    info = run_deck(scene, args.workdir, np_=args.np_, timeout=args.timeout, log_path=log)
    print(f"{args.workdir}: {scene.engine} finished in {info.get('wall', float('nan')):.1f} s "
          f"({info.get('steps', '?')} steps)")
    return 0
