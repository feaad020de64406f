"""The ``pyetc`` command line: one sub-command per module in :mod:`pyetc.commands`."""

from __future__ import annotations

import argparse
import importlib
import logging
import pkgutil
import signal
import sys
import threading

from . import __version__, commands
from .errors import PyetcError, PyetcFileError


def _command_modules():
    mods = []
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue  # shared helpers, not commands
        mods.append(importlib.import_module(f"{commands.__name__}.{info.name}"))
    return mods


class _DefaultsFormatter(argparse.HelpFormatter):
    """Help that states an option's default when it has a real one and says none yet."""

    def _get_help_string(self, action):
        text = action.help or ""
        d = action.default
        if (action.option_strings and d not in (None, [], False, argparse.SUPPRESS)
                and "default" not in text and action.nargs != 0):
            text += " (default: %(default)s)"
        return text


def build_parser():
    parser = argparse.ArgumentParser(
        prog="pyetc",
        description="Effective thermal conductivity of granular mixtures from DEM packings.")
    parser.add_argument("--version", action="version", version=f"pyetc {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress at INFO level")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for mod in _command_modules():
        p = sub.add_parser(mod.NAME, help=mod.HELP, description=getattr(mod, "DESCRIPTION", mod.HELP),
                           formatter_class=_DefaultsFormatter)
        mod.add_arguments(p)
        p.set_defaults(_run=mod.run)
    return parser


def reference_markdown(width=100):
    """The command reference (docs/cli.md): every sub-command's ``--help``, as Markdown.

    ``make docs`` writes it; a test checks that the file is current.
    """
    import os

    old = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = str(width)      # argparse wraps to the terminal's width
    try:
        parser = build_parser()
        parts = ["# Command reference",
                 "",
                 "Generated from the parsers by `make docs` (`pyetc.cli.reference_markdown`);",
                 "`tests/test_packing_io.py` fails when this file is out of date. Exit codes are",
                 "listed in the README, \"Using pyetc\".",
                 "",
                 "```text", parser.format_help().rstrip(), "```"]

        def subcommands(p, prefix, level):
            # nested sub-commands too (pyetc import liggghts, pyetc validate random)
            for a in p._actions:
                if isinstance(a, argparse._SubParsersAction):
                    for name, child in a.choices.items():
                        parts.extend(["", f"{'#' * level} {prefix} {name}", "", "```text",
                                      child.format_help().rstrip(), "```"])
                        subcommands(child, f"{prefix} {name}", level + 1)

        subcommands(parser, "pyetc", 2)
        return "\n".join(parts) + "\n"
    finally:
        if old is None:
            os.environ.pop("COLUMNS", None)
        else:
            os.environ["COLUMNS"] = old


def main(argv=None):
    """Entry point; returns the process exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM, _terminated)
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
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _terminated(signum, frame):
    # SIGTERM (a scheduler, kill): unwind as for Ctrl-C, so that the engine is stopped
    # and temporary run directories and partial outputs are removed on the way out
    raise KeyboardInterrupt


if __name__ == "__main__":
    sys.exit(main())
