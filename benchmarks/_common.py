"""Shared helpers of the benchmark scripts: machine description, docs section update."""

from __future__ import annotations

import os
import platform
import re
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


def replace_section(path, title, body):
    """Replace (or append) the ``## title`` section of a markdown file with ``body``."""
    path = Path(path)
    text = path.read_text() if path.exists() else "# Benchmarks\n\nMeasured speed and accuracy; each section says how to reproduce it.\n"
    block = f"## {title}\n\n{body.rstrip()}\n"
    pat = re.compile(rf"^## {re.escape(title)}\n.*?(?=^## |\Z)", re.S | re.M)
    if pat.search(text):
        text = pat.sub(lambda m: block + "\n", text)
    else:
        text = text.rstrip() + "\n\n" + block
    tmp = path.with_suffix(".md.tmp")
    tmp.write_text(text.rstrip() + "\n")
    os.replace(tmp, path)
