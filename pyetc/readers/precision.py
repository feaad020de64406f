"""How far the digits a text file was written with move the contacts derived from it.

A table or dump written with 6 significant digits (YADE's ``export.text``, LIGGGHTS'
``dump custom`` without ``dump_modify format``) places a centre of a 1 mm cell to
about 1e-9 m, while glass overlaps at 10 kPa are about 1e-8 m: the geometry then
loses or invents contacts (3-4 % of Z on the packings of tests/data/packings) and
moves the rest (docs/packing-format.md, "Precision").  These functions measure that
from the file's own digits, so a reader can say so.
"""

from __future__ import annotations

import logging

import numpy as np

log = logging.getLogger("pyetc.readers")

#: Positions, radii or a periodic box written with fewer significant digits than this
#: are checked for what the rounding does to the contacts: LIGGGHTS 3.8 writes the box
#: bounds with 6, which leaves the overlap of a contact across the boundary uncertain
#: by about 1e-6 of the box (11 % of a glass overlap at 10 kPa in tests/data/liggghts),
#: and ``dump custom`` writes positions with 6 unless ``dump_modify format`` says more.
PRECISE_DIGITS = 12

#: Rows sampled to find the digits a file was written with (its format is uniform).
SAMPLE_ROWS = 2000

#: The reader warns when rounding moves a typical overlap (rms over the contacts) by
#: more than this share of the median overlap.
OVERLAP_SHARE = 0.01


def significant_digits(token):
    """Significant digits of a number as written ("0.000366271" -> 6, "1.5e-3" -> 2)."""
    mantissa = token.lower().split("e")[0].lstrip("+-").replace(".", "").lstrip("0")
    return max(len(mantissa), 1)


def written_digits(tokens):
    """The digits a column was written with: the most any of its (sampled) numbers
    has; ``%g`` drops trailing zeros, so a single number may show fewer."""
    return max((significant_digits(t) for t in tokens), default=17)


def last_digit_unit(values, digits):
    """One unit in the last of ``digits`` significant digits of each value (0 for 0)."""
    v = np.abs(np.asarray(values, float))
    with np.errstate(divide="ignore"):
        exponent = np.floor(np.log10(np.where(v > 0, v, 1.0)))
    return np.where(v > 0, 10.0 ** (exponent - digits + 1), 0.0)


def overlap_rounding(position_unit, radius_unit, i, j):
    """Root-mean-square change of the overlap of pairs (i, j) by the rounding.

    Each written number is off by a uniform error within half a unit of its last
    digit (variance unit^2/12); the overlap r_i + r_j - d takes both radii's errors
    and the two centres' errors along the pair's normal, each of variance about
    |unit|^2/36 per coordinate summed over the three (the normal's components squared
    average 1/3).

    Parameters
    ----------
    position_unit : (N, 3) array
        Last-digit unit of each centre coordinate, m.
    radius_unit : (N,) array
        Last-digit unit of each radius, m.
    i, j : (P,) int arrays

    Returns
    -------
    (P,) array, m
    """
    centre = np.sum(np.square(position_unit), axis=1) / 36.0
    radius = np.square(radius_unit) / 12.0
    return np.sqrt(centre[i] + centre[j] + radius[i] + radius[j])


def report_rounding(packing, position_unit, radius_unit, digits, path):
    """Warn when rounding to the written digits moves the contacts' overlaps.

    Parameters
    ----------
    packing : pyetc.packing.Packing
        With its contacts derived from the written geometry.
    position_unit, radius_unit : arrays
        As for :func:`overlap_rounding`.
    digits : int
        The significant digits the file was written with (named in the warning).
    path : str

    Returns
    -------
    dict
        ``rms``: the rms overlap change over the contacts, m; ``median_overlap``, m;
        ``undecided``: pairs (contacts or not) whose surfaces lie within twice their
        rms of touching, so that the rounding may have made or broken the contact.
    """
    from ..neighbors import find_pairs

    c = packing.contacts
    if not len(c):
        return {"rms": 0.0, "median_overlap": float("nan"), "undecided": 0}
    rms = float(np.sqrt(np.mean(np.square(overlap_rounding(position_unit, radius_unit,
                                                           c.i, c.j)))))
    median = float(np.median(c.overlap))
    out = {"rms": rms, "median_overlap": median, "undecided": 0}
    if rms <= OVERLAP_SHARE * median:
        return out
    every = np.arange(packing.n_particles)
    reach = 2.0 * float(overlap_rounding(position_unit, radius_unit, every, every).max())
    i, j, _, ov = find_pairs(packing.positions, packing.radii, packing.box_lo,
                             packing.box_hi, packing.periodic, abs_gap=reach)
    out["undecided"] = int(np.count_nonzero(
        np.abs(ov) < 2.0 * overlap_rounding(position_unit, radius_unit, i, j)))
    log.warning("%s: written with %d significant digits, whose rounding moves an overlap by "
                "%.1e m (rms), %.0f %% of the median overlap (%.1e m); %d pairs lie within "
                "twice that of touching, so the geometry may have gained or lost contacts "
                "(Z, k_eff); write the file with more digits (%%.10g or more)", path, digits,
                rms, 100 * rms / median, median, out["undecided"])
    return out
