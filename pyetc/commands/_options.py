"""Shared helpers for sub-commands: parsing options, checking the paths they name (not a
command itself)."""

from __future__ import annotations

import argparse
import math
import os

from ..errors import ConfigError


def number(low=None, *, strict=True, high=None, integer=False):
    """An argparse ``type`` for a finite number within bounds.

    Parameters
    ----------
    low, high : float, optional
        Bounds; ``low`` is exclusive when ``strict`` (the default), ``high`` inclusive.
    integer : bool
        Parse as an integer.

    Returns
    -------
    callable
        Raises :class:`argparse.ArgumentTypeError` (argparse then names the option,
        quotes the value and exits with status 2).
    """
    def parse(text):
        try:
            v = int(text) if integer else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{text!r} is not {'an integer' if integer else 'a number'}") from None
        if not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"{text!r} is not finite")
        if low is not None and (v <= low if strict else v < low):
            raise argparse.ArgumentTypeError(
                f"{text!r} must be {'>' if strict else '>='} {low:g}")
        if high is not None and v > high:
            raise argparse.ArgumentTypeError(f"{text!r} must be <= {high:g}")
        return v

    parse.__name__ = "integer" if integer else "number"
    return parse


POSITIVE = number(0.0)
NON_NEGATIVE = number(0.0, strict=False)
COUNT = number(1, strict=False, integer=True)


def parse_assignments(items, field):
    """Parse ``["a=1", "b=2"]`` into {"a": 1.0, "b": 2.0}, naming the bad item."""
    out = {}
    for item in items or []:
        for part in item.split(","):
            if not part:
                continue
            if "=" not in part:
                raise ConfigError("expected NAME=VALUE", field=field, value=part)
            k, v = part.split("=", 1)
            try:
                out[k.strip()] = float(v)
            except ValueError:
                raise ConfigError("value is not a number", field=f"{field}.{k.strip()}", value=v) from None
            if not math.isfinite(out[k.strip()]):
                raise ConfigError("value is not finite", field=f"{field}.{k.strip()}", value=v)
    return out


def add_conductive_argument(p):
    """``--conductive MATERIAL``: the conducting material of the packing metrics."""
    p.add_argument("--conductive", metavar="MATERIAL",
                   help="material the metrics count as conductive (F, V, spanning cluster); "
                        "default the packing's conductive_material (from its scene), else "
                        "the best conductor it holds")


def is_inside(path, directory):
    """Whether ``path`` is ``directory`` or lies below it, links resolved.

    Parameters
    ----------
    path, directory : path-like

    Returns
    -------
    bool
    """
    directory = os.path.realpath(directory)
    return os.path.commonpath([os.path.realpath(path), directory]) == directory
