"""pyetc: effective thermal conductivity of granular mixtures from DEM packings."""

__version__ = "0.1.0"

from .errors import PyetcError  # noqa: F401
