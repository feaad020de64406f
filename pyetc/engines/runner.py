"""Run a DEM engine as a subprocess: log, progress, timeout, clear failures.

Both engine drivers (:mod:`pyetc.engines.liggghts`, :mod:`pyetc.engines.yade`)
start their executable through :func:`run_engine`, which

* writes the engine's combined stdout/stderr to a log file as it runs;
* shows progress: lines the deck prints as ``PYETC_PROGRESS <done> <total> <text>``
  drive a tqdm bar on a terminal; when stderr is not one (a log file, a pipe) they
  are printed as lines; under ``CI`` they go to the Python logger at INFO level
  only (quiet by default);
* on timeout, or when pyetc itself is interrupted or terminated, stops the whole
  process group (SIGTERM, which mpirun forwards to its ranks, then SIGKILL) and
  raises :class:`~pyetc.errors.EngineTimeoutError` for a timeout;
* raises :class:`~pyetc.errors.EngineError` with the last lines of the log when
  the engine exits non-zero or prints a line matching ``error_patterns``.
"""

from __future__ import annotations

import logging
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time

from ..errors import EngineError, EngineNotFoundError, EngineTimeoutError

log = logging.getLogger("pyetc.engines")

PROGRESS_RE = re.compile(r"PYETC_PROGRESS\s+(\S+)\s+(\S+)\s*(.*)")
#: Lines the decks print when they detect a failure themselves.
FAIL_RE = re.compile(r"PYETC_FAIL\s+(\S+)\s*(.*)")


def under_ci():
    """True when ``CI`` is set to anything but empty, 0, false or no (any case)."""
    return os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no")


def progress_enabled():
    """tqdm bars only for interactive, non-CI runs."""
    return not under_ci() and sys.stderr.isatty()


#: Seconds between SIGTERM and SIGKILL when an engine is stopped: enough for mpirun
#: to pass the signal on to its ranks (each in a process group of its own).
STOP_GRACE = 5.0


def stop_group(proc, grace=STOP_GRACE):
    """Stop ``proc``'s process group: SIGTERM, then SIGKILL if it is still there."""
    for sig in (signal.SIGTERM, signal.SIGKILL):
        if proc.poll() is not None:
            return
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        try:
            proc.wait(timeout=grace)
        except subprocess.TimeoutExpired:
            continue


def describe_exit(code):
    """An exit code as words: a signal's name for a process killed by one."""
    if code is not None and code < 0:
        try:
            return f"killed by signal {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    if code is not None and code > 128:
        try:
            return f"exit code {code} (a rank killed by {signal.Signals(code - 128).name}?)"
        except ValueError:
            pass
    return f"exit code {code}"


def which(executable):
    """Full path of an executable, or raise EngineNotFoundError with an install hint."""
    path = shutil.which(executable)
    if path is None:
        raise EngineNotFoundError(
            f"'{executable}' is not on PATH; install it with "
            f"'apt-get install liggghts yade openmpi-bin' (or run 'make setup')",
            engine=executable)
    return path


def tail(path, n=15):
    """Last ``n`` lines of a text file (for error messages)."""
    try:
        with open(path, errors="replace") as fh:
            return "".join(fh.readlines()[-n:])
    except OSError:
        return ""


def run_engine(cmd, *, cwd, log_path, timeout, engine, error_patterns=(), env=None,
               desc=None):
    """Run ``cmd`` in ``cwd``; return the list of ``PYETC_FAIL``-free output lines.

    Parameters
    ----------
    cmd : list of str
    cwd : path
    log_path : path
        Where the engine's output is written (kept after the run).
    timeout : float
        Wall-clock limit in s.
    engine : str
        Name used in error messages.
    error_patterns : iterable of str
        Regular expressions that mark an engine error in its output even when
        the exit code is 0 (LIGGGHTS prints ``ERROR:`` and sometimes exits 0
        under MPI).
    env : dict, optional
        Extra environment variables.

    Returns
    -------
    dict
        ``wall`` (s), ``returncode``, ``markers`` (PYETC_* lines seen).
    """
    full_env = dict(os.environ)
    full_env.update(env or {})
    errs = [re.compile(p) for p in error_patterns]
    markers = []
    found_error = []
    bar = None
    if progress_enabled():
        from tqdm import tqdm

        bar = tqdm(total=100, desc=desc or engine, unit="%", leave=False,
                   bar_format="{desc}: {percentage:3.0f}%|{bar}| {postfix}")
    t0 = time.monotonic()
    with open(log_path, "w") as logf:
        logf.write(f"# pyetc: running {' '.join(map(str, cmd))}\n# cwd: {cwd}\n")
        logf.flush()
        try:
            proc = subprocess.Popen(cmd, cwd=cwd, stdout=subprocess.PIPE,
                                    stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                    env=full_env, text=True, errors="replace",
                                    start_new_session=True, bufsize=1)
        except FileNotFoundError as exc:
            raise EngineNotFoundError(str(exc), engine=engine, log=log_path) from None

        timed_out = threading.Event()

        def killer():
            timed_out.set()
            stop_group(proc)

        # beyond TIMEOUT_MAX (292 years) the timer's thread died of an OverflowError and
        # the run went on without a limit, printing a traceback; such a limit is none
        timer = threading.Timer(min(timeout, threading.TIMEOUT_MAX), killer)
        timer.start()
        try:
            for line in proc.stdout:
                logf.write(line)
                logf.flush()  # so a running engine's log can be watched
                m = PROGRESS_RE.search(line)
                if m:
                    markers.append(line.strip())
                    try:
                        frac = float(m.group(1)) / max(float(m.group(2)), 1e-300)
                    except ValueError:
                        frac = None
                    if bar is not None and frac is not None:
                        bar.n = min(100.0, 100.0 * frac)
                        bar.set_postfix_str(m.group(3)[:60], refresh=True)
                    elif under_ci():
                        log.info("%s: %s", engine, m.group(3) or line.strip())
                    else:
                        print(f"{desc or engine}: {m.group(3) or line.strip()}", file=sys.stderr,
                              flush=True)
                    continue
                if FAIL_RE.search(line):
                    markers.append(line.strip())
                    found_error.append(line.strip())
                    continue
                if any(p.search(line) for p in errs):
                    found_error.append(line.strip())
            proc.wait()
        finally:
            timer.cancel()
            # interrupted (Ctrl-C, SIGTERM) or failed while reading: the engine runs in a
            # session of its own and would outlive pyetc
            stop_group(proc)
            if bar is not None:
                bar.close()
        wall = time.monotonic() - t0
        how = f"timed out after {timeout:g} s, stopped" if timed_out.is_set() else \
            describe_exit(proc.returncode)
        logf.write(f"# pyetc: {how}, wall {wall:.2f} s\n")
    if timed_out.is_set():
        raise EngineTimeoutError(f"timed out after {timeout:g} s", engine=engine, log=log_path)
    if proc.returncode != 0 or found_error:
        first = found_error[0] if found_error else describe_exit(proc.returncode)
        raise EngineError(f"engine run failed: {first}\n--- last lines of the log ---\n"
                          f"{tail(log_path)}", engine=engine, log=log_path)
    return {"wall": wall, "returncode": proc.returncode, "markers": markers}
