"""Atomic output: write to a temporary name beside the target, rename when complete.

A failure (an exception, a killed process) never leaves a partial file under
the final name, which is what lets Snakemake and users trust that an existing
output is a finished one.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile

from .errors import ConfigError, PyetcFileError


def _cannot_write(path, exc, where=None):
    """The error for an output that cannot be written, naming the output (not a temporary)."""
    detail = f"{exc.strerror or exc}: {where}" if where else f"{exc.strerror or exc}"
    return PyetcFileError(f"{path}: cannot write the output here ({detail})")


def same_file(a, b):
    """Whether two paths name one file, through symbolic or hard links.

    The real paths are compared, so an output that does not exist yet is compared
    by name; when both exist, their device and inode decide (a hard link).
    """
    a, b = os.fspath(a), os.fspath(b)
    if os.path.realpath(a) == os.path.realpath(b):
        return True
    try:
        return os.path.samefile(a, b)
    except OSError:                 # one of them does not exist (yet)
        return False


def refuse_replacing(output, inputs, field="output"):
    """Raise ConfigError if ``output`` names one of ``inputs`` (a mapping path -> what).

    Called before any work, so that an output name that would replace what the
    command reads (say ``pyetc convergence P.h5 -o P.h5``) costs nothing and
    destroys nothing.
    """
    for path, what in inputs.items():
        if path and same_file(output, path):
            raise ConfigError(f"the output would replace {what} {path}; choose another name",
                              field=field, value=os.fspath(output))


def temporary_path(path, suffix=None):
    """A new empty temporary file beside ``path`` (same directory, so rename is atomic)."""
    path = os.fspath(path)
    d = os.path.dirname(os.path.abspath(path))
    try:
        os.makedirs(d, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{os.path.basename(path)}.", suffix=suffix or ".tmp", dir=d)
    except OSError as exc:
        # a path through a regular file, a read-only or virtual directory: name the output
        raise _cannot_write(path, exc, exc.filename or d) from None
    os.close(fd)
    return tmp


@contextlib.contextmanager
def atomic_write(path, suffix=None):
    """Yield a temporary path; rename it to ``path`` on success, delete it on failure.

    Examples
    --------
    >>> with atomic_write("result.json") as tmp:            # doctest: +SKIP
    ...     open(tmp, "w").write("{}")
    """
    tmp = temporary_path(path, suffix)
    try:
        yield tmp
        # mkstemp makes the file private (0600); give it the usual permissions
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        try:
            os.replace(tmp, path)
        except OSError as exc:
            # the output name is taken by a directory, say: name it, not the temporary
            raise _cannot_write(path, exc) from None
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


@contextlib.contextmanager
def atomic_writes(paths, suffixes=None):
    """Yield temporary paths for several outputs; all take their names only once all are written.

    The outputs of one command (a result JSON, its arrays file, a VTK file) are either
    all replaced or none is: on failure, while writing any of them or because a target
    name is taken by a directory, every temporary is deleted and every existing output
    is left as it was.  The renames themselves follow one another (no file system
    renames several files at once), after every target has been checked; should one
    of them fail, the targets already renamed are restored from backups (hard links,
    or copies where the file system has none) or removed if they did not exist.  Give
    the file that names the others (a result JSON naming its arrays) last: it is
    renamed last.

    Parameters
    ----------
    paths : sequence of path-like
    suffixes : sequence of str, optional
        Suffix of each temporary (h5py and VTK writers do not need one; default ".tmp").

    Examples
    --------
    >>> with atomic_writes(["r.json", "r.h5"]) as (tj, th):     # doctest: +SKIP
    ...     open(tj, "w").write("{}"); open(th, "wb").write(b"")
    """
    paths = [os.fspath(p) for p in paths]
    suffixes = list(suffixes) if suffixes is not None else [None] * len(paths)
    tmps = []
    try:
        for path, suffix in zip(paths, suffixes):
            tmps.append(temporary_path(path, suffix))
        yield tmps
        umask = os.umask(0)
        os.umask(umask)
        for path, tmp in zip(paths, tmps):
            os.chmod(tmp, 0o666 & ~umask)
            if os.path.isdir(path) and not os.path.islink(path):
                # before any rename: a later failure would leave the earlier files replaced
                raise _cannot_write(path, IsADirectoryError(21, "Is a directory"))
        _replace_all(paths, tmps)
    except BaseException:
        for tmp in tmps:
            if os.path.exists(tmp):
                os.unlink(tmp)
        raise


def _replace_all(paths, tmps):
    """Rename each temporary to its path; on a failure put back what was there."""
    backups = []
    try:
        for path in paths:
            backup = None
            if os.path.lexists(path):
                backup = temporary_path(path, ".bak")
                os.unlink(backup)    # a unique free name for the link
                try:
                    os.link(path, backup)
                except OSError:
                    shutil.copy2(path, backup)
            backups.append(backup)
        done = 0
        try:
            for path, tmp in zip(paths, tmps):
                try:
                    os.replace(tmp, path)
                except OSError as exc:
                    raise _cannot_write(path, exc) from None
                done += 1
        except BaseException:
            # a set half old and half new is what the caller was promised not to get
            for path, backup in zip(paths[:done], backups[:done]):
                if backup is not None:
                    os.replace(backup, path)
                elif os.path.lexists(path):
                    os.unlink(path)
            raise
    finally:
        for backup in backups:
            if backup is not None and os.path.lexists(backup):
                os.unlink(backup)


@contextlib.contextmanager
def atomic_directory(path):
    """Yield a new temporary directory beside ``path``; it becomes ``path`` on success.

    A directory already at ``path`` is replaced only once the new one is complete; on
    failure the temporary directory is removed and ``path`` is left as it was.
    """

    given = os.fspath(path)
    path = os.path.abspath(given)
    parent = os.path.dirname(path)
    if os.path.lexists(path) and not os.path.isdir(path):
        # a file is never replaced by a directory: say so before any work
        raise PyetcFileError(f"{given}: exists and is not a directory; choose another output "
                             f"directory")
    try:
        os.makedirs(parent, exist_ok=True)
        tmp = tempfile.mkdtemp(prefix=f".{os.path.basename(path)}.", dir=parent)
    except OSError as exc:
        raise _cannot_write(path, exc, exc.filename or parent) from None
    try:
        yield tmp
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o777 & ~umask)
        if os.path.isdir(path) and not os.path.islink(path):
            old = tempfile.mkdtemp(prefix=f".{os.path.basename(path)}.old.", dir=parent)
            os.replace(path, os.path.join(old, "d"))
            os.replace(tmp, path)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, path)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def strict_json(obj):
    """A copy of ``obj`` that standard JSON can carry.

    numpy arrays and scalars become lists and Python numbers, tuples lists, and
    non-finite floats ``null``: RFC 8259 has no NaN or Infinity, and strict parsers
    (``jq``, JavaScript, most other languages) refuse the tokens Python's ``json``
    writes for them.  Readers take ``null`` in a numeric field as "not measured"
    (NaN).  Objects JSON has no type for are written as their ``str``.
    """
    import math

    import numpy as np

    if isinstance(obj, dict):
        return {k if isinstance(k, str) else str(k): strict_json(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [strict_json(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return strict_json(obj.tolist())
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, bool) or obj is None or isinstance(obj, (int, str)):
        return obj
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    return str(obj)


def json_number(v):
    """A number read back from JSON written by :func:`strict_json`: ``null`` is NaN."""
    return float("nan") if v is None else float(v)


def json_text(obj, **kwargs):
    """``obj`` as standard JSON text (see :func:`strict_json`); ``kwargs`` go to ``json.dumps``."""
    import json

    return json.dumps(strict_json(obj), allow_nan=False, **kwargs)


def write_json(path, obj, *, sort_keys=False):
    """Write ``obj`` as indented standard JSON, atomically (see :func:`strict_json`)."""
    text = json_text(obj, indent=2, sort_keys=sort_keys)
    with atomic_write(path) as tmp, open(tmp, "w") as fh:
        fh.write(text + "\n")
