"""The ``pyetc`` command line: one sub-command per module in :mod:`pyetc.commands`."""

from __future__ import annotations

import argparse
import importlib
import logging
import pkgutil
import sys

from . import __version__, commands
from .errors import PyetcError, PyetcFileError


def _command_modules():
    mods = []
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue  # shared helpers, not commands
        mods.append(importlib.import_module(f"{commands.__name__}.{info.name}"))
    return mods


def build_parser():
    parser = argparse.ArgumentParser(
        prog="pyetc",
        description="Effective thermal conductivity of granular mixtures from DEM packings.")
    parser.add_argument("--version", action="version", version=f"pyetc {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress at INFO level")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for mod in _command_modules():
        p = sub.add_parser(mod.NAME, help=mod.HELP, description=getattr(mod, "DESCRIPTION", mod.HELP))
        mod.add_arguments(p)
        p.set_defaults(_run=mod.run)
    return parser


def main(argv=None):
    """Entry point; returns the process exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    try:
        return int(args._run(args) or 0)
    except PyetcError as exc:
        print(f"pyetc {args.command}: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except OSError as exc:
        # an output that cannot be written (a directory, a read-only place, a path
        # through a file): one line naming the path, the exit code of a file error
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"pyetc {args.command}: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return PyetcFileError.exit_code
    except KeyboardInterrupt:
        print("pyetc: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
