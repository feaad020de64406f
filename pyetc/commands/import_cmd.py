"""``pyetc import``: existing LIGGGHTS/YADE dumps or a plain particle table to a packing file."""

from __future__ import annotations

import os

from ..atomic import same_file
from ..engines import import_run
from ..errors import ConfigError
from ..readers.dump import read_particle_dump
from ..readers.table import read_table
from ..textfiles import read_yaml
from ._options import is_inside

NAME = "import"
HELP = ("import LIGGGHTS or YADE run directories, the particle dump of any LIGGGHTS run, or a "
        "particle table (x y z r [material])")


def add_arguments(p):
    p.add_argument("kind", choices=("liggghts", "yade", "table"))
    p.add_argument("source", help="run directory of an engine; for liggghts also a particle dump "
                                  "file (dump custom: id type x y z radius) of any run; or the "
                                  "table file")
    p.add_argument("-o", "--output", required=True, help="packing HDF5 file to write")
    p.add_argument("--material", help="table, dump: material of every particle (preset name, or "
                                      "glass, chrome, steel for glass-bead, chrome-ball, "
                                      "chrome-ball, or a --materials key)")
    p.add_argument("--types", nargs="+", metavar="NAME",
                   help="dump: material of atom type 1, 2, ... (names as for --material)")
    p.add_argument("--materials", help="table, dump: YAML file of material records, as in a scene")
    p.add_argument("--box", nargs=6, type=float, metavar=("XLO", "XHI", "YLO", "YHI", "ZLO", "ZHI"),
                   help="table, dump: box in m (table default: bounding box of the particles; "
                        "dump default: the header's box along periodic axes, the particles' "
                        "extent along the others); write a negative corner without an "
                        "exponent (-0.001, not -1e-3), which argparse would take for an option")
    p.add_argument("--periodic", action="store_true", help="table: the box is periodic")
    p.add_argument("--contacts", metavar="FILE",
                   help="dump file: the run's contacts, a dump local of compute "
                        "pair/gran/local at the same step; its overlaps, forces and areas "
                        "replace the geometry's contacts, and its forces give the stress")
    p.add_argument("--contact-keywords", nargs="+", metavar="KEYWORD",
                   help="with --contacts: the keywords of that compute as in its deck (pos vel "
                        "id force force_normal force_tangential torque history:N contactArea "
                        "delta heatFlux; a compute given none writes pos vel id force torque "
                        "history contactArea)")
    p.add_argument("--wall-contacts", metavar="FILE",
                   help="with --contacts: the run's contacts with mesh walls, a dump local of "
                        "compute wall/gran/local at the same step; their forces add the "
                        "walls' share to the stress (eq. S2 of docs/packing-format.md)")
    p.add_argument("--wall-contact-keywords", nargs="+", metavar="KEYWORD",
                   help="with --wall-contacts: the keywords of that compute as in its deck "
                        "(the same as for --contact-keywords; it needs id, the force, and pos "
                        "or force_normal with delta)")
    p.add_argument("--frictionless-walls", action="store_true",
                   help="with --wall-contacts: the walls have friction 0; take their forces "
                        "along the lever arms, without the tangential damping that compute "
                        "wall/gran/local reports for them but LIGGGHTS did not apply")
    p.add_argument("--scene", help="liggghts/yade: the scene the run was made from; checks the "
                   "target pressure, overlaps and particle count, and records provenance")


def _materials_file(path):
    """Material records {name: record} from a YAML file (a scene's ``materials:`` or bare)."""
    def error(msg):
        return ConfigError(msg, source=path, field="materials")

    # names as written: YAML would read the key 01 as the number 1, which does not
    # match a table's material column "01"
    data = read_yaml(path, what="materials file", error=error, text_keys=True)
    if isinstance(data, dict) and isinstance(data.get("materials"), dict):
        data = data["materials"]
    if not isinstance(data, dict) or not data:
        raise error("expected a mapping of material names to records")
    for name, rec in data.items():
        if not isinstance(rec, dict):
            raise ConfigError("a material record must be a mapping", source=path,
                              field=f"materials.{name}", value=rec)
    return data


def _is_hdf5(path):
    import h5py

    try:
        return bool(h5py.is_hdf5(path))
    except OSError:
        return False


def run(args):
    out, src = os.path.abspath(args.output), os.path.abspath(args.source)
    if os.path.exists(out) and os.path.exists(src) and (
            os.path.samefile(out, src) or (os.path.isdir(src) and is_inside(out, src)
                                           and not _is_hdf5(out))):
        # the packing would replace the table, or a dump of the run, it is made from
        raise ConfigError("the output would replace an input file; choose another name",
                          field="output", value=args.output)
    for opt, given in (("materials", args.materials), ("scene", args.scene),
                       ("contacts", args.contacts), ("wall-contacts", args.wall_contacts)):
        if given and os.path.exists(given) and same_file(out, given):
            # the HDF5 packing would overwrite a file it is made from
            raise ConfigError(f"the output would replace the --{opt} file {given}; choose "
                              "another name", field="output", value=args.output)
    if args.kind == "table" and args.scene:
        raise ConfigError("--scene is for engine runs (liggghts, yade); a table takes "
                          "--material/--materials", field="scene", value=args.scene)
    dump = args.kind == "liggghts" and os.path.isfile(src)
    if not dump and (args.contacts or args.contact_keywords):
        raise ConfigError("--contacts and --contact-keywords go with a LIGGGHTS particle dump "
                          "file (a run directory and a table bring their own contacts or none)",
                          field="contacts", value=args.contacts or args.contact_keywords)
    if args.contact_keywords and not args.contacts:
        raise ConfigError("--contact-keywords describes a --contacts file; none is given",
                          field="contact_keywords", value=args.contact_keywords)
    if args.wall_contact_keywords and not args.wall_contacts:
        raise ConfigError("--wall-contact-keywords describes a --wall-contacts file; none is "
                          "given", field="wall_contact_keywords", value=args.wall_contact_keywords)
    if args.frictionless_walls and not args.wall_contacts:
        raise ConfigError("--frictionless-walls says how to read a --wall-contacts file; none "
                          "is given", field="frictionless_walls", value=True)
    if args.wall_contacts and not args.contacts:
        raise ConfigError("--wall-contacts adds the walls' share to the stress of the particle "
                          "contacts: give the run's --contacts dump too", field="wall_contacts",
                          value=args.wall_contacts)
    if dump:
        for opt, given in (("scene", args.scene), ("periodic", args.periodic or None)):
            if given is not None:
                raise ConfigError(f"--{opt} is not for a dump file: " + (
                    "a scene checks a pyetc run directory (state, forces)" if opt == "scene" else
                    "its BOX BOUNDS line says which axes are periodic"), field=opt, value=given)
        if args.types and args.material:
            raise ConfigError("give --types or --material, not both", field="types",
                              value=args.types)
    elif args.types:
        raise ConfigError("--types names the atom types of a LIGGGHTS dump file; "
                          + ("a table names its materials in a column or with --material"
                             if args.kind == "table" else "a run directory has its materials"),
                          field="types", value=args.types)
    elif args.kind != "table":
        for opt, given in (("material", args.material), ("materials", args.materials),
                           ("box", args.box), ("periodic", args.periodic or None)):
            if given is not None:
                raise ConfigError(f"--{opt} is for tables and dump files; an engine run "
                                  f"directory takes its materials and box from the run (and "
                                  f"--scene)", field=opt, value=given)
    # refused above for a run directory
    mats = _materials_file(args.materials) if args.materials else None
    if dump:
        p = read_particle_dump(args.source, types=args.types, material=args.material,
                               materials=mats, box=args.box, materials_source=args.materials,
                               contacts=args.contacts, contact_keywords=args.contact_keywords,
                               wall_contacts=args.wall_contacts,
                               wall_contact_keywords=args.wall_contact_keywords,
                               frictionless_walls=args.frictionless_walls)
    elif args.kind == "table":
        p = read_table(args.source, material=args.material, materials=mats, box=args.box,
                       periodic=args.periodic, materials_source=args.materials)
    elif args.scene:
        from ..engines import finalize
        from ..scene import load_scene

        scene = load_scene(args.scene, engine=args.kind)
        p = finalize(scene, args.source, args.output)
    else:
        p = import_run(args.kind, args.source)
    if not args.scene:
        p.write(args.output)
    print(f"{args.output}: {p.n_particles} particles, {len(p.contacts)} contacts, "
          f"porosity {p.porosity():.4f}, coordination {p.coordination():.3f}")
    return 0
