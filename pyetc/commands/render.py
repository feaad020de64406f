"""``pyetc render``: write the DEM deck of a scene without running it."""

from __future__ import annotations

import os

from ..atomic import atomic_directory
from ..engines import ENGINES, driver
from ..errors import ConfigError
from ..render import SIDECAR
from ..scene import load_scene
from ._options import is_inside

NAME = "render"
HELP = "render the LIGGGHTS or YADE deck of a scene into a directory"


def add_arguments(p):
    p.add_argument("scene", help="scene YAML file")
    p.add_argument("-o", "--output", required=True,
                   help="output directory; one that exists must be empty or an earlier deck, "
                        "which is replaced whole")
    p.add_argument("--engine", choices=ENGINES, help="override the scene's engine")


def _check_output_directory(out, scene_path):
    """Refuse an output directory whose replacement would lose files that are not a deck.

    The deck directory replaces the one at ``out`` whole: that is only safe for an empty
    directory or an earlier deck (it holds the sidecar ``pyetc-meta.json``), and never
    for one that holds the scene.
    """
    if not os.path.isdir(out):
        return
    if is_inside(scene_path, out):
        raise ConfigError("the output directory holds the scene file and would be replaced "
                          "by the deck; choose another directory", field="output", value=out)
    if os.listdir(out) and not os.path.isfile(os.path.join(out, SIDECAR)):
        raise ConfigError(f"the output directory exists and is not an earlier deck (it has "
                          f"no {SIDECAR}); the deck would replace everything in it: choose "
                          f"another directory or empty it", field="output", value=out)


def run(args):
    scene = load_scene(args.scene, engine=args.engine)
    _check_output_directory(args.output, args.scene)
    # rendered beside the target and renamed when complete: a scene the deck cannot be
    # made from (no room for the initial cloud, say) leaves no directory behind
    with atomic_directory(args.output) as tmp:
        deck = driver(scene.engine).render(scene, tmp)
    print(os.path.join(args.output, os.path.relpath(deck, tmp)))
    return 0
