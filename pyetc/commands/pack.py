"""``pyetc pack``: render a scene's deck, run the engine, import the packing."""

from __future__ import annotations

from ..engines import ENGINES, pack
from ..scene import load_scene
from ._options import COUNT, POSITIVE

NAME = "pack"
HELP = "make a compressed packing of a scene with LIGGGHTS or YADE"


def add_arguments(p):
    p.add_argument("scene", help="scene YAML file")
    p.add_argument("-o", "--output", required=True,
                   help="packing HDF5 file to write; the engine log goes beside it, OUTPUT "
                        "with the suffix .log (p.h5: p.log; on failure no OUTPUT is left, not even "
                        "an earlier one)")
    p.add_argument("--engine", choices=ENGINES, help="override the scene's engine")
    p.add_argument("--np", type=COUNT, default=1, dest="np_",
                   help="MPI ranks for LIGGGHTS / OpenMP threads for YADE (default 1)")
    p.add_argument("--workdir", help="run directory, kept (default: a temporary one beside "
                                      "OUTPUT, removed afterwards unless --keep)")
    p.add_argument("--keep", action="store_true",
                   help="keep the temporary run directory (its path is printed)")
    p.add_argument("--timeout", type=POSITIVE, help="engine wall-clock limit in s")


def run(args):
    scene = load_scene(args.scene, engine=args.engine)
    p = pack(scene, args.output, np_=args.np_, workdir=args.workdir, keep_workdir=args.keep,
             timeout=args.timeout)
    print(f"{args.output}: {p.n_particles} particles, {len(p.contacts)} contacts, "
          f"porosity {p.porosity():.4f}, coordination {p.coordination():.3f}, "
          f"mean stress {p.stress.trace() / 3:.4g} Pa ({p.attrs['engine']} "
          f"{p.attrs['engine_version']}, {p.attrs['wall_time']:.1f} s)")
    return 0
