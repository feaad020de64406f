"""Shared parsing helpers for sub-commands (not a command itself)."""

from __future__ import annotations

from ..errors import ConfigError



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
    return out
