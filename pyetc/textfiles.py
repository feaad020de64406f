"""Reading the text inputs (scenes, particle tables, results tables) with clear errors.

A file that is missing, a directory or unreadable is a :class:`PyetcFileError`
(an ``OSError``, exit code 4) whatever it should have held; a file that is there
but binary (an HDF5 packing given as a scene) is the caller's format error. Both
name the path: one line, no Python traceback.
"""

from __future__ import annotations

import os

from .errors import PyetcFileError


def read_text(path, *, what, error):
    """The whole text of ``path``.

    Parameters
    ----------
    path : path-like
    what : str
        What the file should be, for the message ("scene file", "particle table").
    error : callable
        ``error(message)`` returns the exception for a file of the wrong kind (it
        names the path).
    """
    path = os.fspath(path)
    try:
        with open(path, encoding="utf-8") as fh:
            return fh.read()
    except FileNotFoundError:
        raise PyetcFileError(f"{path}: no such {what}") from None
    except IsADirectoryError:
        raise PyetcFileError(f"{path}: the {what} is a directory") from None
    except UnicodeDecodeError:
        raise error(f"the {what} is not a text file (binary content)") from None
    except OSError as exc:
        raise PyetcFileError(f"{path}: cannot read the {what} ({exc.strerror or exc})") from None
