"""Render the Jinja DEM decks of ``templates/<engine>/`` from a scene.

The template directory is found next to the package (a source checkout) or
under ``$PYETC_TEMPLATES``.  :func:`template_hash` fingerprints every file of an
engine's template directory; it is stored with every packing.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import jinja2

from .errors import DumpFormatError, PyetcFileError, SceneError
from .materials import MATERIAL_FIELDS, resolve_material
from .textfiles import read_json_object


def templates_root():
    """Directory holding ``liggghts/`` and ``yade/`` templates."""
    env = os.environ.get("PYETC_TEMPLATES")
    root = Path(env) if env else Path(__file__).resolve().parent.parent / "templates"
    if not root.is_dir():
        raise PyetcFileError(f"{root}: template directory not found (set PYETC_TEMPLATES)")
    return root


def template_dir(engine):
    d = templates_root() / engine
    if not d.is_dir():
        raise PyetcFileError(f"{d}: no templates for engine {engine!r}")
    return d


def template_hash(engine):
    """SHA-256 (first 16 hex digits) over the names and bytes of an engine's templates."""
    h = hashlib.sha256()
    for p in sorted(template_dir(engine).rglob("*")):
        if p.is_file():
            h.update(p.name.encode())
            h.update(p.read_bytes())
    return h.hexdigest()[:16]


def render_template(engine, name, context):
    """Render one template file of ``templates/<engine>/`` with ``context``."""
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(str(template_dir(engine))),
                             undefined=jinja2.StrictUndefined, keep_trailing_newline=True,
                             trim_blocks=True, lstrip_blocks=True)
    return env.get_template(name).render(**context)


#: A deck's sidecar: materials, run settings and provenance, beside the deck.
SIDECAR = "pyetc-meta.json"

#: Provenance a deck's sidecar (``pyetc-meta.json``) records at render time.
META_PROVENANCE = ("scene_name", "scene_digest", "template_hash", "seed")


def meta_provenance(meta):
    """Packing attributes from a render sidecar: scene name and digest, template hash, seed.

    Fields an older sidecar lacks are left out, so the packing says nothing rather
    than something it does not know.
    """
    meta = meta if isinstance(meta, dict) else {}
    return {k: meta[k] for k in META_PROVENANCE if meta.get(k) not in (None, "")}


def read_sidecar(path, *, required=False):
    """A deck's ``pyetc-meta.json`` as a dict, its ``materials`` checked.

    Returns {} when the file is absent and not ``required``; a file that is not a
    JSON object, or whose ``materials`` are not [name, record] pairs of valid
    material records (:func:`sidecar_material`), is a :class:`DumpFormatError`
    naming it.
    """
    meta = read_json_object(path, missing="metadata sidecar missing (needed without a scene)"
                            if required else None)
    mats = meta.get("materials")
    if mats is not None and not (isinstance(mats, list) and all(
            isinstance(m, list) and len(m) == 2 and isinstance(m[0], str) and isinstance(m[1], dict)
            for m in mats)):
        raise DumpFormatError("'materials' must be a list of [name, record] pairs", path=path)
    if mats is not None:
        meta["materials"] = [[name, sidecar_material(name, rec, path)] for name, rec in mats]
    return meta


def sidecar_material(name, record, path):
    """A material record of a sidecar, checked as a scene's (:func:`resolve_material`).

    Every field of :data:`MATERIAL_FIELDS` is required (render writes them all);
    Young's modulus is derived again.  A damaged record (``"density": null``,
    ``"conductivity": -5``) is a :class:`DumpFormatError` naming the file and the
    field, here rather than from ``read_packing`` after the packing was written.
    """
    missing = [k for k in MATERIAL_FIELDS if k not in record]
    if missing:
        raise DumpFormatError(f"field 'materials.{name}': the record lacks "
                              f"{', '.join(missing)}", path=path)
    try:
        out = resolve_material(name, {k: record[k] for k in MATERIAL_FIELDS})
    except SceneError as exc:
        raise DumpFormatError(str(exc), path=path) from None
    out["preset"] = str(record.get("preset") or "")
    return out
