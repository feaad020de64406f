"""Reading the text inputs (scenes, particle tables, results tables) with clear errors.

A file that is missing, a directory or unreadable is a :class:`PyetcFileError`
(an ``OSError``, exit code 4) whatever it should have held; a file that is there
but binary (an HDF5 packing given as a scene) is the caller's format error. Both
name the path: one line, no Python traceback.
"""

from __future__ import annotations

import os

from .errors import DumpFormatError, PyetcFileError, one_line


def is_number(token):
    """True when ``token`` (text) parses as a float (nan and inf included)."""
    try:
        float(token)
    except ValueError:
        return False
    return True


def read_text(path, *, what, error):
    """The whole text of ``path`` (gzip-compressed or not).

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
        with open(path, "rb") as fh:
            data = fh.read()
    except FileNotFoundError:
        raise PyetcFileError(f"{path}: no such {what}") from None
    except IsADirectoryError:
        raise PyetcFileError(f"{path}: the {what} is a directory") from None
    except OSError as exc:
        raise PyetcFileError(f"{path}: cannot read the {what} ({exc.strerror or exc})") from None
    if data[:2] == b"\x1f\x8b":
        # gzip: LIGGGHTS' dump custom/gz, a table saved as .csv.gz
        import gzip
        import zlib

        try:
            data = gzip.decompress(data)
        except (OSError, EOFError, zlib.error) as exc:
            raise error(f"the {what} is a damaged gzip file ({one_line(exc)})") from None
    # a NUL byte is binary (an HDF5 packing given as a scene); text is UTF-8, with or
    # without the byte-order mark spreadsheet programs write, or else Latin-1 (a
    # degree sign in a comment is still text)
    if b"\x00" in data:
        raise error(f"the {what} is not a text file (binary content)")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError:
        return data.decode("latin-1")


def read_yaml(path, *, what, error, text_keys=False):
    """Parse ``path`` as YAML (:func:`pyetc.yamlio.load_yaml`, keys kept as written
    when ``text_keys``); a syntax error is ``error("not valid YAML (...)")`` on one
    line, file problems as :func:`read_text`."""
    import yaml

    from .yamlio import load_yaml

    text = read_text(path, what=what, error=error)
    try:
        return load_yaml(text, text_keys=text_keys)
    except yaml.YAMLError as exc:
        raise error(f"not valid YAML ({one_line(exc)})") from None


def read_json_object(path, *, missing=None):
    """A JSON record a deck or run writes (sidecar, run record, result) as a dict.

    An absent file gives {} unless ``missing`` is given, the message of the
    :class:`DumpFormatError` raised then; a file that is not a JSON object is one.
    """
    import json

    path = os.fspath(path)
    if not os.path.exists(path):
        if missing:
            raise DumpFormatError(missing, path=path)
        return {}
    try:
        with open(path, encoding="utf-8") as fh:
            obj = json.load(fh)
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise DumpFormatError(f"not valid JSON ({one_line(exc)})", path=path) from None
    if not isinstance(obj, dict):
        raise DumpFormatError("not a JSON object", path=path)
    return obj
