"""``pyetc import``: existing LIGGGHTS/YADE dumps or a plain particle table to a packing file."""

from __future__ import annotations

from ..engines import driver
from ..readers.table import read_table
from ..yamlio import load_yaml

NAME = "import"
HELP = "import LIGGGHTS or YADE dumps, or a particle table (x y z r [material])"


def add_arguments(p):
    p.add_argument("kind", choices=("liggghts", "yade", "table"))
    p.add_argument("source", help="run directory of an engine, or the table file")
    p.add_argument("-o", "--output", required=True, help="packing HDF5 file to write")
    p.add_argument("--material", help="table: material of every particle (preset name or --materials key)")
    p.add_argument("--materials", help="table: YAML file of material records, as in a scene")
    p.add_argument("--box", nargs=6, type=float, metavar=("XLO", "XHI", "YLO", "YHI", "ZLO", "ZHI"),
                   help="table: box in m (default: bounding box of the particles)")
    p.add_argument("--periodic", action="store_true", help="table: the box is periodic")
    p.add_argument("--scene", help="liggghts/yade: the scene the run was made from; checks the "
                   "target pressure, overlaps and particle count, and records provenance")


def run(args):
    if args.kind == "table":
        mats = None
        if args.materials:
            with open(args.materials) as fh:
                mats = load_yaml(fh)
            mats = mats.get("materials", mats)
        p = read_table(args.source, material=args.material, materials=mats, box=args.box,
                       periodic=args.periodic)
    elif args.scene:
        from ..engines import finalize
        from ..scene import load_scene

        scene = load_scene(args.scene, engine=args.kind)
        p = finalize(scene, args.source, args.output)
    else:
        p = driver(args.kind).read_output(args.source)
    if not args.scene:
        p.write(args.output)
    print(f"{args.output}: {p.n_particles} particles, {len(p.contacts)} contacts, "
          f"porosity {p.porosity():.4f}, coordination {p.coordination():.3f}")
    return 0
