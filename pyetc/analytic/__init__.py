"""Analytic estimates of the effective thermal conductivity (ETC).

* :mod:`pyetc.analytic.parallel_column` -- the parallel-column (affine) expression
  in 3D, its contact-list form on a real packing and the series-parallel estimate
  (derivation and equation numbers in ``docs/parallel-column.md``);
* :mod:`pyetc.analytic.mixture_models` -- classic mixture models (Wiener,
  Hashin-Shtrikman, Maxwell-Eucken, Bruggeman, Hamilton-Crosser,
  Zehner-Schlunder, Chan & Tien; ``docs/mixture-models.md``);
* :mod:`pyetc.analytic.inputs` -- the inputs of those models measured on a packing
  (solid fraction, coordination per material pair, radius moments, strain,
  fabric, contact-angle histograms).

All quantities are SI: radii in m, conductivities in W/(m K), pressures in Pa.
"""

from . import inputs, mixture_models, parallel_column  # noqa: F401
