"""``pyetc render``: write the DEM deck of a scene without running it."""

from __future__ import annotations

import os

from ..atomic import atomic_directory
from ..engines import ENGINES, driver
from ..scene import load_scene

NAME = "render"
HELP = "render the LIGGGHTS or YADE deck of a scene into a directory"


def add_arguments(p):
    p.add_argument("scene", help="scene YAML file")
    p.add_argument("-o", "--output", required=True, help="output directory")
    p.add_argument("--engine", choices=ENGINES, help="override the scene's engine")


def run(args):
    scene = load_scene(args.scene, engine=args.engine)
    # rendered beside the target and renamed when complete: a scene the deck cannot be
    # made from (no room for the initial cloud, say) leaves no directory behind
    with atomic_directory(args.output) as tmp:
        deck = driver(scene.engine).render(scene, tmp)
    print(os.path.join(args.output, os.path.relpath(deck, tmp)))
    return 0
