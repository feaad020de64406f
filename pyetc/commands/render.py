"""``pyetc render``: write the DEM deck of a scene without running it."""

from __future__ import annotations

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
    deck = driver(scene.engine).render(scene, args.output)
    print(deck)
    return 0
