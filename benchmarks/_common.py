"""Shared helpers of the benchmark scripts: machine description, docs section update."""

from __future__ import annotations

import datetime
import os
import platform
import re
import shlex
import subprocess
import sys
from pathlib import Path


def machine():
    """One line describing this machine: CPU model, cores, memory, OS, Python."""
    cpu = platform.processor() or "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    mem = ""
    try:
        kb = int(Path("/proc/meminfo").read_text().split()[1])
        mem = f", {kb / 2**20:.0f} GiB"
    except (OSError, ValueError, IndexError):
        pass
    return f"{cpu}, {os.cpu_count()} cores{mem}, {platform.system()} {platform.release()}, Python {platform.python_version()}"


def git_commit(root=None):
    """Short commit of the checkout, with " + local changes" when the tree is not clean."""
    root = Path(root or Path(__file__).resolve().parent.parent)
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=root, check=True,
                              capture_output=True, text=True).stdout.strip()
        # tracked files only: a script's own untracked results file is no local change
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               cwd=root, check=True,
                               capture_output=True, text=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown (not a git checkout)"
    return head + (" + local changes" if dirty else "")


def command_line(argv=None):
    """The command as run: the script path relative to the repository and every option."""
    argv = list(sys.argv if argv is None else argv)
    root = Path(__file__).resolve().parent.parent
    script = Path(argv[0]).resolve() if argv else Path("?")
    try:
        script = script.relative_to(root)
    except ValueError:
        pass
    return " ".join(["python", shlex.quote(str(script)), *(shlex.quote(a) for a in argv[1:])])


def provenance(argv=None):
    """Lines recording when, where, from which commit and with which command a run was made."""
    try:
        load = ", load average %.2f at the start" % os.getloadavg()[0]
    except OSError:
        load = ""
    return [f"Date {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC, "
            f"commit {git_commit()}, machine: {machine()}{load}.",
            f"Command: `{command_line(argv)}`."]


def markers(name):
    """The begin and end markers of the block a script generates in a markdown file."""
    return f"<!-- begin generated: {name} -->", f"<!-- end generated: {name} -->"


def replace_block(path, name, body, title=None):
    """Replace the text between the ``name`` markers of a markdown file with ``body``.

    Only the marked block changes; the prose and the hand-written subsections around it
    are kept.  Without the markers a new block is appended at the end of the file, under
    ``## title`` when given (it never replaces a section).  A file with one marker but
    not the other, or with a marker twice, is refused unchanged.
    """
    path = Path(path)
    begin, end = markers(name)
    text = path.read_text() if path.exists() else "# Benchmarks\n\nMeasured speed and accuracy; each section says how to reproduce it.\n"
    block = f"{begin}\n{body.strip()}\n{end}"
    nb, ne = text.count(begin), text.count(end)
    if nb == ne == 1 and text.index(begin) < text.index(end):
        text = text[:text.index(begin)] + block + text[text.index(end) + len(end):]
    elif nb == ne == 0:
        text = text.rstrip() + "\n\n" + (f"## {title}\n\n" if title else "") + block + "\n"
    else:
        raise SystemExit(f"{path}: the markers of the generated block {name!r} are broken "
                         f"({nb} begin, {ne} end); fix them by hand, nothing written")
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(text.rstrip() + "\n")
    os.replace(tmp, path)


def one_line(exc):
    """An error's message on one line (engine messages may hold the log's tail)."""
    return " ".join(str(exc).split())


def failure_line(label, message, log=None):
    """``failed: LABEL: MESSAGE``, with the log it left unless the message names it."""
    return f"failed: {label}: {message}" + ("" if not log or log in message
                                             else f" (see log: {log})")


def refuse_partial(lines, total, what="runs"):
    """Print the failed runs' ``lines`` and why nothing is written; True if any failed.

    A table of the runs that succeeded only is no result: the scripts then exit 1 and
    leave docs/benchmarks.md as it was.
    """
    if not lines:
        return False
    print("\n".join(lines), file=sys.stderr)
    print(f"{len(lines)} of {total} {what} failed; docs/benchmarks.md not written",
          file=sys.stderr)
    return True
