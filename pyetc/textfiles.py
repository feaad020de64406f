"""Reading the text inputs (scenes, particle tables, results tables) with clear errors.

A missing file, a directory or a binary file (an HDF5 packing given as a scene)
becomes the caller's pyetc error naming the path, not a Python traceback.
"""

from __future__ import annotations

import os


def read_text(path, *, what, error):
    """The whole text of ``path``.

    Parameters
    ----------
    path : path-like
    what : str
        What the file should be, for the message ("scene file", "particle table").
    error : callable
        ``error(message)`` returns the exception to raise (it names the path).
    """
    path = os.fspath(path)
    try:
        with open(path, encoding="utf-8") as fh:
            return fh.read()
    except FileNotFoundError:
        raise error(f"no such {what}") from None
    except IsADirectoryError:
        raise error(f"the {what} is a directory") from None
    except UnicodeDecodeError:
        raise error(f"the {what} is not a text file (binary content)") from None
    except OSError as exc:
        raise error(f"cannot read the {what} ({exc.strerror or exc})") from None
