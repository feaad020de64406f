"""YAML loading with YAML 1.2 floats.

PyYAML follows YAML 1.1, where ``1.0e4`` and ``3e-4`` (no sign, or no dot) are
strings.  Scientists write them all the time, so pyetc's loader resolves every
decimal or exponent number as a float.
"""

import re

import yaml


#: Tag PyYAML gives the merge key ``<<``.
MERGE_TAG = "tag:yaml.org,2002:merge"


class SciLoader(yaml.SafeLoader):
    """SafeLoader that reads ``1e4``, ``1.0e4`` and ``3E-4`` as floats and refuses
    a key given twice in one mapping (PyYAML keeps the last one silently).

    Merge keys (``<<: *defaults``) work as in ``yaml.safe_load``: keys written in the
    mapping override merged ones, as YAML specifies, so only keys written twice, or
    two ``<<`` in one mapping, are duplicates.
    """

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            # the keys written here, before the merge prepends the merged pairs
            written = list(node.value)
            self.flatten_mapping(node)
            _refuse_duplicate_keys(self, written)
        return super().construct_mapping(node, deep=deep)


def _refuse_duplicate_keys(loader, pairs):
    """ConstructorError for a key written twice, or one that cannot be a key.

    A sequence or mapping key (``? [a, b]``) is unhashable: refused here with
    YAML's own error rather than a TypeError from the set below.
    """
    seen = set()
    for key_node, _ in pairs:
        key = "<<" if key_node.tag == MERGE_TAG else loader.construct_object(key_node, deep=True)
        try:
            hash(key)
        except TypeError:
            raise yaml.constructor.ConstructorError(
                None, None, f"a {type(key).__name__} cannot be a mapping key",
                key_node.start_mark) from None
        if key in seen:
            raise yaml.constructor.ConstructorError(
                None, None, f"key {key!r} appears twice in one mapping", key_node.start_mark)
        seen.add(key)


SciLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
                |[-+]?\.(?:inf|Inf|INF)
                |\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."),
)


class TextKeyLoader(SciLoader):
    """:class:`SciLoader` that keeps every scalar mapping key as the text it was
    written as: ``01:`` is the name "01", not the number 1 (which would then fail to
    match a particle table's material column "01")."""

    def flatten_mapping(self, node):
        # after the merge, so that merged keys are text too and ``<<`` still merges
        super().flatten_mapping(node)
        for key_node, _ in node.value:
            if isinstance(key_node, yaml.ScalarNode):
                key_node.tag = "tag:yaml.org,2002:str"


def load_yaml(stream, *, text_keys=False):
    """Parse YAML text or a file object with :class:`SciLoader`, or with
    :class:`TextKeyLoader` when ``text_keys`` (mapping keys that are names)."""
    return yaml.load(stream, Loader=TextKeyLoader if text_keys else SciLoader)


_FLOAT_RE = re.compile(r"^[-+]?(?:[0-9][0-9_]*\.?[0-9_]*|\.[0-9_]+)(?:[eE][-+]?[0-9]+)?$")


def _is_text_schema(schema):
    """True for a JSON schema whose values are text (type string, or an enum of strings)."""
    if not isinstance(schema, dict):
        return False
    if schema.get("type") == "string":
        return True
    enum = schema.get("enum")
    return bool(enum) and all(isinstance(v, str) for v in enum)


def coerce_numbers(obj, schema=None):
    """Turn number-like strings (``"1.0e4"`` from a YAML 1.1 loader) into floats, recursively.

    Snakemake reads config files with PyYAML's 1.1 rules, which leave ``1.0e4`` and
    ``1e-3`` as strings, and ``--config`` lists and mappings with its base loader, which
    leaves every number inside them a string; this restores the numbers a scientist
    meant.  With ``schema`` (the config's JSON schema), values the schema types as text
    (a title, a label, a material name) are left as written: ``title: "2024"`` stays
    text.  Dicts and lists are changed in place and returned.
    """
    sub = schema if isinstance(schema, dict) else {}
    if isinstance(obj, dict):
        props = sub.get("properties", {})
        extra = sub.get("additionalProperties")
        for k, v in obj.items():
            obj[k] = coerce_numbers(v, props.get(k, extra if isinstance(extra, dict) else None))
        return obj
    if isinstance(obj, list):
        for i, v in enumerate(obj):
            obj[i] = coerce_numbers(v, sub.get("items"))
        return obj
    if (isinstance(obj, str) and not _is_text_schema(sub) and _FLOAT_RE.match(obj.strip())
            and any(c.isdigit() for c in obj)):
        try:
            return float(obj)
        except ValueError:      # "1_e5": number-like to the pattern, not to float()
            return obj
    return obj
