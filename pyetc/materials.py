"""Material presets and material records.

The presets reproduce Lee, Yun & Choi (2015), Table 3 (specific gravity, shear
modulus, Poisson ratio, friction, thermal conductivity).  Values the paper does
not give are our choices and are documented in ``docs/scene.md``:

* restitution 0.5 for every preset (the static packing does not depend on it;
  it only sets how fast kinetic energy is dissipated);
* chrome-ball thermal conductivity 46 W/m K (AISI 52100 chrome steel) and its
  electrical conductivity 1/(219 nOhm m) from Table 3's resistivity;
* glass electrical conductivity 1e-12 S/m (Table 3: resistivity 1e19-1e23 nOhm m);
* sand: quartz grains (Jumunjin sand, section 5.1), density 2650 kg/m^3,
  shear modulus 29 GPa as for glass, Poisson 0.25, friction 0.5, k 3.0 W/m K
  (the low end of the 3-8 W/m K quoted for quartz).

All values are SI: density kg/m^3, moduli Pa, conductivity W/(m K),
electrical conductivity S/m.
"""

from __future__ import annotations

import copy
import math
import numbers
import unicodedata

from .errors import SceneError

#: Fields of a material record, with their SI units.
MATERIAL_FIELDS = {
    "density": "kg/m^3",
    "shear_modulus": "Pa",
    "poisson": "1",
    "friction": "1",
    "restitution": "1",
    "conductivity": "W/(m K)",
    "electrical_conductivity": "S/m",
}

PRESETS = {
    "glass-bead": {
        "density": 2510.0,
        "shear_modulus": 2.9e10,
        "poisson": 0.31,
        "friction": 0.31,
        "restitution": 0.5,
        "conductivity": 1.124,
        "electrical_conductivity": 1.0e-12,
    },
    "rubber": {
        "density": 1050.0,
        "shear_modulus": 2.9e7,
        "poisson": 0.5,
        "friction": 0.5,
        "restitution": 0.5,
        "conductivity": 0.25,
        "electrical_conductivity": 1.0e-14,
    },
    "chrome-ball": {
        "density": 7810.0,
        "shear_modulus": 8.0e10,
        "poisson": 0.31,
        "friction": 0.31,
        "restitution": 0.5,
        "conductivity": 46.0,
        "electrical_conductivity": 1.0 / 219e-9,
    },
    "sand": {
        "density": 2650.0,
        "shear_modulus": 2.9e10,
        "poisson": 0.25,
        "friction": 0.5,
        "restitution": 0.5,
        "conductivity": 3.0,
        "electrical_conductivity": 1.0e-12,
    },
}


#: Admissible values of each field (finite, and the physical range). Poisson 0.5
#: (incompressible rubber) is allowed: the decks' Hertz laws take it.
_FIELD_RANGES = {
    "density": (lambda v: v > 0, "> 0"),
    "shear_modulus": (lambda v: v > 0, "> 0"),
    "poisson": (lambda v: -1 < v <= 0.5, "in (-1, 0.5]"),
    "friction": (lambda v: v >= 0, ">= 0"),
    "restitution": (lambda v: 0 < v <= 1, "in (0, 1]"),
    "conductivity": (lambda v: v >= 0, ">= 0"),
    "electrical_conductivity": (lambda v: v >= 0, ">= 0"),
}


#: What a material name must be (:func:`is_valid_material_name`).
MATERIAL_NAME_RULE = ("non-empty text without '/', '&' or control characters such as a "
                      "newline (and not '.' or '..')")


def is_valid_material_name(name):
    """True when ``name`` can name a material (:data:`MATERIAL_NAME_RULE`).

    Names are HDF5 groups of the packing file (``/materials/<name>``): a '/' would
    nest them, and '.' and '..' are not group names.  They are also written into
    the LIGGGHTS deck's comments, where a newline starts a command of the name's
    choosing (``shell ...`` ran) and a trailing '&' joins the next command to the
    comment; control characters would break the results table's header too.  One
    rule for scenes, material files, sidecars and packings, so a scene is refused
    before its engine run rather than the packing after it.
    """
    return (isinstance(name, str) and bool(name.strip()) and "/" not in name
            and "&" not in name and name not in (".", "..")
            # control characters, and the line and paragraph separators Python splits on
            # and lone surrogates, which no file can encode (UTF-8 refuses them)
            and not any(unicodedata.category(c) in ("Cc", "Cs", "Zl", "Zp") for c in name))


def young_modulus(shear_modulus, poisson):
    """Young's modulus E = 2 G (1 + nu) of an isotropic elastic solid."""
    return 2.0 * shear_modulus * (1.0 + poisson)


def resolve_material(name, spec, *, source=None):
    """Return a complete material record from a scene entry.

    Parameters
    ----------
    name : str
        Material name used in the scene.
    spec : dict
        Either explicit fields, or ``preset`` plus overrides.
    source : str, optional
        File name, for error messages.

    Returns
    -------
    dict
        Every field of :data:`MATERIAL_FIELDS` plus ``young`` and ``preset``.
    """
    if isinstance(name, (int, float)) and not isinstance(name, bool):
        # YAML reads an unquoted 01 or 1.5 as a number: say so, and how to keep the text
        raise SceneError(f"material name {name!r} was read as a number (YAML reads an "
                         f"unquoted 01 or 1.5 as one); quote the name to keep it as written",
                         source=source, field=f"materials.{name}", value=name)
    if not is_valid_material_name(name):
        # escaped in the field, so that a name with a newline keeps the error on one line
        shown = (name.encode("unicode_escape").decode("ascii") if isinstance(name, str)
                 else name)
        raise SceneError(f"material name cannot be used: it must be {MATERIAL_NAME_RULE}",
                         source=source, field=f"materials.{shown}", value=name)
    spec = dict(spec or {})
    preset = spec.pop("preset", None)
    if preset is not None:
        if preset not in PRESETS:
            raise SceneError(
                f"unknown preset; choose one of {sorted(PRESETS)}",
                source=source, field=f"materials.{name}.preset", value=preset)
        record = copy.deepcopy(PRESETS[preset])
    else:
        record = {"restitution": 0.5, "electrical_conductivity": 0.0}
    unknown = sorted(set(spec) - set(MATERIAL_FIELDS))
    if unknown:
        raise SceneError(f"unknown material field; known: {sorted(MATERIAL_FIELDS)} and preset",
                         source=source, field=f"materials.{name}.{unknown[0]}")
    record.update(spec)
    missing = [f for f in MATERIAL_FIELDS if f not in record]
    if missing:
        raise SceneError(
            f"material needs {', '.join(missing)} (or a preset)",
            source=source, field=f"materials.{name}")
    for key, (ok, rule) in _FIELD_RANGES.items():
        v = record[key]
        try:
            # a number, as a scene's schema requires: float() also took True (1.0) and
            # the text '1e3' from a --materials file
            fine = (isinstance(v, numbers.Real) and not isinstance(v, bool)
                    and math.isfinite(float(v)) and ok(float(v)))
        except (TypeError, ValueError):
            fine = False
        if not fine:
            raise SceneError(f"must be a finite number {rule}", source=source,
                             field=f"materials.{name}.{key}", value=v)
        record[key] = float(v)
    record["young"] = young_modulus(record["shear_modulus"], record["poisson"])
    record["preset"] = preset or ""
    return record
