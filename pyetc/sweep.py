"""Parameter sweeps: expand a pipeline config into one scene per sample.

A sample is one packing: engine x size-ratio case x conductive fraction x
particle count x seed.  Its id, ``{engine}_{case}_F{fraction}_N{particles}_s{seed}``,
is the single wildcard of the Snakemake rules; :func:`samples` builds the
table behind it, from the cross product of the config's lists or from an
explicit table of parameter rows (``rows:`` in the config, or a CSV/TSV file
named by ``rows_file:``).
"""

from __future__ import annotations

import copy
import csv
import dataclasses
import hashlib
import json
import math
import os
import re
from dataclasses import dataclass

from .errors import ConfigError, with_source
from .scene import scene_from_dict
from .textfiles import read_text

#: Densest solid fraction expected of a packing (size ratio 4 mixtures reach 0.69).
DENSEST_SOLID_FRACTION = 0.70

SAMPLE_RE = re.compile(r"^(?P<engine>[a-z]+)_(?P<case>[A-Za-z0-9.+-]+)_F(?P<fraction>[0-9.]+)"
                       r"_N(?P<particles>[0-9]+)_s(?P<seed>[0-9]+)$")


@dataclass(frozen=True)
class Sample:
    """One packing of a sweep."""

    engine: str
    case: str
    fraction: float
    particles: int
    seed: int
    #: "main" for the sweep's samples, "convergence" for the convergence study's others
    study: str = "main"

    @property
    def id(self):
        return f"{self.engine}_{self.case}_F{fraction_label(self.fraction)}_N{self.particles}_s{self.seed}"


def fraction_label(fraction):
    """The fraction as it appears in a sample id: two decimals, more when they would round.

    0.4 -> ``0.40``, 0.125 -> ``0.125``: the id parses back to the fraction itself
    (to six decimals), so two fractions never share an id by rounding.
    """
    label = f"{fraction:.2f}"
    if abs(float(label) - fraction) > 1e-12:
        label = f"{fraction:.6f}".rstrip("0")
    return label


def _fractions_ok(fracs, where):
    for f in fracs:
        if not 0.0 <= float(f) <= 1.0:
            raise ConfigError("fraction must lie in [0, 1]", field=where, value=f)


#: The columns of a parameter row (``rows:`` entries and ``rows_file`` columns).
ROW_COLUMNS = ("case", "fraction", "seed", "particles", "engine")


def _read_rows_file(path):
    if not os.path.exists(path):
        raise ConfigError("no such rows file", field="rows_file", value=path)
    text = read_text(path, what="rows file",
                     error=lambda msg: ConfigError(msg, field="rows_file", value=path))
    # blank lines dropped (a leading one would be read as the header), each row's own
    # line number kept for its errors
    numbered = [(n, line) for n, line in enumerate(text.splitlines(), 1) if line.strip()]
    lines = [line for _, line in numbered]
    if not lines:
        raise ConfigError("the rows file is empty; it needs a header (case, fraction, ...) "
                          "and one line per sample", field="rows_file", value=path)
    dialect = "excel-tab" if "\t" in lines[0] else "excel"
    reader = csv.DictReader(lines, dialect=dialect)
    # a misspelt column ("seeds") was ignored, and its samples ran at the default
    # an empty name is the column a trailing separator (as spreadsheets write) makes
    unknown = [c for c in (reader.fieldnames or []) if c not in ROW_COLUMNS and c.strip()]
    if unknown:
        raise ConfigError(f"{path}: unknown column {unknown[0]!r}; a row names "
                          f"{', '.join(ROW_COLUMNS)}", field="rows_file", value=unknown[0])
    rows = []
    for row in reader:
        # an empty cell is a value not given (the config's default), as an absent column
        rows.append((f"rows_file {path} line {numbered[reader.line_num - 1][0]}",
                     {k: v for k, v in row.items() if k and v not in (None, "")}))
    if not rows:
        # no rows would have run the whole cross product instead
        raise ConfigError("the rows file has a header but no rows", field="rows_file", value=path)
    return rows


def samples(config):
    """All samples of a (validated) config, in a stable order, without duplicates."""
    out = []
    rows = [(f"rows.{k}", row) for k, row in enumerate(config.get("rows") or [])]
    if config.get("rows_file"):
        rows += _read_rows_file(config["rows_file"])
    if rows:
        first_row = {}
        for k, row in rows:
            # a row without a seed (engine) takes the first of seeds (engines): the rest
            # of a longer list would be dropped without a word
            for key, listed in (("seed", "seeds"), ("engine", "engines")):
                if key not in row and len(config[listed]) > 1:
                    raise ConfigError(f"the row gives no {key} and {listed} lists "
                                      f"{len(config[listed])}: a row takes one; give each row "
                                      f"its {key}, or list one", field=k, value=dict(row))
            try:
                s = Sample(engine=str(row.get("engine", config["engines"][0])),
                           case=str(row["case"]), fraction=float(row["fraction"]),
                           particles=int(row.get("particles", config["particles"])),
                           seed=int(row.get("seed", config["seeds"][0])))
            except KeyError as exc:
                raise ConfigError(f"row lacks {exc}", field=k) from None
            except ValueError as exc:
                raise ConfigError(f"bad value ({exc})", field=k, value=dict(row)) from None
            if s.case not in config["cases"]:
                raise ConfigError(f"unknown case; the config defines {sorted(config['cases'])}",
                                  field=f"{k}.case", value=s.case)
            _fractions_ok([s.fraction], f"{k}.fraction")
            # a repeated row was one sample: the replicate it was meant to be did not run
            if s.id in first_row:
                raise ConfigError(f"the same sample as {first_row[s.id]} (give replicates "
                                  "their own seed)", field=k, value=s.id)
            first_row[s.id] = k
            out.append(s)
    else:
        _fractions_ok(config["fractions"], "fractions")
        for engine in config["engines"]:
            for case in config["cases"]:
                for f in config["fractions"]:
                    for seed in config["seeds"]:
                        out.append(Sample(engine, case, float(f), int(config["particles"]), int(seed)))
    # the convergence study's extra particle counts are not the sweep's samples: the
    # figures and the fit leave them out (table.csv column ``study``)
    main_ids = {s.id for s in out}
    out += [dataclasses.replace(s, study="convergence") for s in convergence_samples(config)
            if s.id not in main_ids]
    seen, uniq = {}, []
    for s in out:
        if s.id not in seen:
            seen[s.id] = s
            uniq.append(s)
        elif seen[s.id] != s:
            raise ConfigError(f"two samples share the id {s.id} (fractions {seen[s.id].fraction!r} "
                              f"and {s.fraction!r}); make the fractions differ by more than 1e-6",
                              field="fractions", value=s.fraction)
    return uniq


def convergence_samples(config):
    """The samples of the config's convergence study (engine, case, fraction, N x seeds)."""
    conv = config.get("convergence")
    if not conv:
        return []
    if conv["case"] not in config["cases"]:
        raise ConfigError(f"unknown case; the config defines {sorted(config['cases'])}",
                          field="convergence.case", value=conv["case"])
    _fractions_ok([conv["fraction"]], "convergence.fraction")
    engine = conv.get("engine", config["engines"][0])
    return [Sample(engine, conv["case"], float(conv["fraction"]), int(n), int(seed))
            for n in conv.get("particles", [])
            for seed in conv.get("seeds", config["seeds"][:1])]


def parse_sample_id(sample_id):
    m = SAMPLE_RE.match(sample_id)
    if not m:
        raise ConfigError("not a sample id", field="sample", value=sample_id)
    d = m.groupdict()
    return Sample(d["engine"], d["case"], float(d["fraction"]), int(d["particles"]), int(d["seed"]))


def scene_dict(config, sample):
    """The scene mapping of one sample (validated later by :func:`pyetc.scene.scene_from_dict`)."""
    cond = config["conductive"]
    ins = config["insulating"]
    case = config["cases"][sample.case]
    comps = []
    F = sample.fraction
    if F > 0:
        comps.append({"material": cond["material"], "volume_fraction": F,
                      "diameter": copy.deepcopy(cond["diameter"])})
    if F < 1:
        comps.append({"material": ins["material"], "volume_fraction": round(1 - F, 12),
                      "diameter": copy.deepcopy(case["diameter"])})
    # both materials always, so every packing of a sweep has the same material table
    mats = {m: copy.deepcopy(config["materials"][m]) for m in (cond["material"], ins["material"])}
    scene = {
        "name": sample.id,
        "engine": sample.engine,
        "seed": sample.seed,
        "particles": sample.particles,
        "boundary": config["boundary"],
        # F and R_D of the sweep's conductive material, also at F = 0 where it is absent
        "conductive": cond["material"],
        "materials": mats,
        "components": comps,
        "compression": copy.deepcopy(config.get("compression", {})),
        "engine_options": copy.deepcopy(config.get("engine_options", {})),
    }
    for key, val in (case.get("engine_options") or {}).items():
        scene["engine_options"][key] = val
    for key, val in (case.get("compression") or {}).items():
        scene["compression"][key] = val
    return scene


def _canonical(value):
    """Numbers as floats, mappings as sorted JSON keys: 1.0e4 and 10000, or the same keys
    in another order, give one text."""
    if isinstance(value, dict):
        return {str(k): _canonical(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_canonical(v) for v in value]
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value)
    return value


def _packing_scene(config, sample):
    """The scene of :func:`scene_dict` without ``engine_options.timeout`` (a wall-clock
    limit, passed to the engine run by the dem rule, which makes no other packing),
    numbers as floats (:func:`_canonical`)."""
    scene = scene_dict(config, sample)
    scene["engine_options"].pop("timeout", None)
    return _canonical(scene)


def scene_fingerprint(config, sample):
    """What a sample's scene stands for, as one text: the scene rule's tracked param.

    :func:`_packing_scene` with its keys sorted, so that Snakemake re-makes a packing
    when its scene changes, and not when the config is reformatted, its keys re-ordered
    or the timeout raised after some runs timed out.
    """
    return json.dumps(_packing_scene(config, sample), sort_keys=True)


def deck_inputs(config, sample):
    """What a sample's rendered deck depends on beyond its scene file and the template,
    as a digest: the render rule's tracked param.

    The scene as pyetc resolves it (schema defaults filled in, each material's
    properties with its preset's values) and the engine driver's own deck settings
    (:func:`pyetc.engines.liggghts.deck_defaults`, :func:`pyetc.engines.yade.deck_defaults`).
    A newer pyetc that changes a default, a preset or a driver setting then renders the
    decks again and re-makes their packings, instead of mixing packings of two decks in
    one sweep; the engine timeout is left out, as in :func:`scene_fingerprint`.
    """
    from .engines import driver

    scene = scene_from_dict(scene_dict(config, sample))
    raw = copy.deepcopy(scene.raw)
    raw["engine_options"].pop("timeout", None)
    text = json.dumps(_canonical({
        "scene": raw,
        "materials": {nm: scene.materials[nm] for nm in scene.material_names},
        "deck_defaults": driver(scene.engine).deck_defaults(),
    }), sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def packing_key(config, sample):
    """What a sample's packing depends on: its fingerprint without the name.

    Two samples with the same key describe one physical system (the name enters the
    rendered deck only as a comment), so one packing serves both.
    """
    scene = _packing_scene(config, sample)
    scene.pop("name")
    return json.dumps(scene, sort_keys=True)


def engine_timeout(config, sample):
    """The engine's wall-clock limit of a sample's DEM run, s (a case may override it;
    the scene schema's default otherwise)."""
    return float(scene_from_dict(scene_dict(config, sample)).engine_options["timeout"])


def shared_packings(config, samples):
    """Map every sample id to the id of the sample whose packing it uses.

    The first sample (in the given order) of each :func:`packing_key` makes the
    packing; later samples with the same key use it (themselves for the first).
    In a size-ratio sweep the conductive material alone (F = 1) is the same scene in
    every case: one packing per seed and engine instead of one per case.

    Parameters
    ----------
    config : dict
        The validated sweep config.
    samples : iterable of Sample

    Returns
    -------
    dict
        sample id -> id of the sample that makes its packing.
    """
    first, out = {}, {}
    for s in samples:
        out[s.id] = first.setdefault(packing_key(config, s), s.id)
    return out


def schema_error(exc, source="config"):
    """A ConfigError naming file, field and value for a config the schema refused.

    ``exc`` is the jsonschema ``ValidationError`` (or Snakemake's ``WorkflowError``
    raised while handling one, as ``snakemake.utils.validate`` does): its dotted path is the
    field, its instance the value (left out when it is a whole mapping, as for an
    unknown key, whose name the message gives).
    """
    # Snakemake formats the ValidationError into its message; it raised from inside
    # the handler, so the error itself is the context
    chain = (*getattr(exc, "args", ()), exc.__cause__, exc.__context__)
    err = next((a for a in chain if hasattr(a, "absolute_path")), exc)
    if not hasattr(err, "absolute_path"):
        return ConfigError(str(exc).splitlines()[0] if str(exc) else repr(exc), source=source)
    field = ".".join(map(str, err.absolute_path)) or None
    value = err.instance if not isinstance(err.instance, dict) else None
    return ConfigError(err.message, source=source, field=field, value=value)


def adiabatic_variant(config):
    """The network variant that makes the insulating material adiabatic, or None.

    The one of ``network.variants`` whose ``conductivity`` sets the insulating
    material's conductivity to 0 and leaves the conductive material's (Lee et al.
    Fig. 7a: heat through the conductive particles alone).  The figures draw the
    adiabatic-insulator and percolation panels from it, by what it does rather than
    by its name or place in the config.
    """
    ins = config["insulating"]["material"]
    cond = config["conductive"]["material"]
    for name, v in (config.get("network", {}).get("variants") or {}).items():
        k = v.get("conductivity") or {}
        if ins in k and float(k[ins]) == 0.0 and float(k.get(cond, 1.0)) > 0.0:
            return name
    return None


#: Table columns k_<stem>... that hold results, not material conductivities.
RESULT_COLUMN_STEMS = ("eff", "planes", "fluid")


def _refuse_unused_chi(law, params, where, source):
    """A chi under a law without one: network_args passes chi to yun-evans only, so it
    would be dropped without a word."""
    keys = [k for k in (params or {}) if k.startswith("chi")]
    if keys and law != "yun-evans":
        raise ConfigError(f"law {law!r} has no chi (only yun-evans has one)", source=source,
                          field=f"{where}.{keys[0]}", value=params[keys[0]])


def check_config(config, source="config"):
    """Check what the schema cannot before any job runs; raise ConfigError naming the field.

    Material names (conductive, insulating, variant conductivities, chi pairs), law
    parameter names, the fit's model, free parameters and target column, the
    convergence study's solvers, and every sample's scene (:func:`check_scenes`).
    The stages that use them would otherwise fail only after the DEM runs.
    """
    from . import fitting, laws, solvers

    mats = list(config["materials"])
    matlist = [(m, {}) for m in mats]
    for m in mats:
        # the table's k_<m> column would be one of the results' (k_eff, k_planes,
        # k_fluid, and their variants'): a material "eff" replaced k_eff by its conductivity
        if m.startswith(RESULT_COLUMN_STEMS):
            raise ConfigError(f"a material name may not start with "
                              f"{' or '.join(RESULT_COLUMN_STEMS)} (its table column k_{m} "
                              f"would be read as a result)", source=source,
                              field=f"materials.{m}", value=m)
    for key in ("conductive", "insulating"):
        m = config[key]["material"]
        if m not in mats:
            raise ConfigError(f"no such material; the config defines {mats}", source=source,
                              field=f"{key}.material", value=m)
    net = config.get("network") or {}
    variants = net.get("variants") or {}
    for where, params in [("network.params", net.get("params"))] + [
            (f"network.variants.{v}.params", var.get("params")) for v, var in variants.items()]:
        try:
            epsilon, chi = laws.split_law_params(params)
            laws.chi_matrix(matlist, chi)
            laws.check_epsilon(epsilon)
        except ConfigError as exc:
            field = where if exc.field == "param" else f"{where}.{exc.field}"
            raise ConfigError(exc.message, source=source, field=field, value=exc.value) from None
    # a main-network setting its law has no term for would be dropped without a word
    # (variants are checked below)
    main_law = net.get("law", "yun-evans")
    try:
        laws.fluid_conductivity_of(main_law, net.get("fluid_conductivity"))
    except ConfigError as exc:
        raise ConfigError(exc.message, source=source, field="network.fluid_conductivity",
                          value=exc.value) from None
    _refuse_unused_chi(main_law, net.get("params"), "network.params", source)
    for v, var in variants.items():
        _refuse_unused_chi(var.get("law", main_law), var.get("params"),
                           f"network.variants.{v}.params", source)
        for m, k in (var.get("conductivity") or {}).items():
            if m not in mats:
                raise ConfigError(f"no such material; the config defines {mats}", source=source,
                                  field=f"network.variants.{v}.conductivity", value=m)
            if not (math.isfinite(k) and k >= 0):
                raise ConfigError("must be a finite number >= 0", source=source,
                                  field=f"network.variants.{v}.conductivity.{m}", value=k)
        try:
            # the network would refuse it only after the DEM runs
            laws.fluid_conductivity_of(var.get("law", main_law),
                                       var.get("fluid_conductivity"))
        except ConfigError as exc:
            raise ConfigError(exc.message, source=source,
                              field=f"network.variants.{v}.fluid_conductivity",
                              value=exc.value) from None
    if config.get("boundary", "periodic") == "walls":
        # a periodic solve needs a packing periodic along x, y and z: every network
        # stage would fail after the DEM runs
        for field, bnd in [("network.boundary", net.get("boundary", "walls"))] + [
                (f"network.variants.{v}.boundary", var.get("boundary"))
                for v, var in variants.items()]:
            if bnd == "periodic":
                raise ConfigError("a periodic network needs periodic packings; the sweep packs "
                                  "between walls (boundary: walls)", source=source, field=field,
                                  value=bnd)
    engines = {s.engine for s in samples(config)}
    if net.get("radius") == "engine" and "yade" in engines:
        # YADE reports no contact area; the network stage would refuse every YADE packing
        raise ConfigError("YADE packings carry no engine contact area; use hertz or lens",
                          source=source, field="network.radius", value="engine")
    fit = config.get("fit") or {}
    model = fit.get("model", "parallel-column")
    if model not in fitting.MODELS:
        raise ConfigError(f"unknown model; choose one of {list(fitting.MODELS)}", source=source,
                          field="fit.model", value=model)
    free = list(fit.get("free") or [])
    for name in free:
        try:
            fitting.check_parameter_name(model, name, field="fit.free")
            if name.startswith("f_") and model == "parallel-column":
                fitting.check_pair_factor(name, mats)
        except ConfigError as exc:
            raise ConfigError(exc.message, source=source, field="fit.free", value=name) from None
    try:
        fitting.check_free_together(model, free, field="fit.free")
    except ConfigError as exc:
        raise with_source(exc, source) from None
    target = fit.get("target", "k_eff")
    targets = ["k_eff"] + [f"k_eff_{v}" for v in variants]
    if target not in targets:
        raise ConfigError(f"not a column of the table; choose one of {targets}", source=source,
                          field="fit.target", value=target)
    if model in ("hamilton-crosser", "zehner-schlunder") and free:
        var = variants.get(target[len("k_eff_"):], {}) if target != "k_eff" else {}
        law = var.get("law", main_law)
        fluid = (var.get("fluid_conductivity", net.get("fluid_conductivity", laws.AIR_CONDUCTIVITY))
                 if law == "yun-evans" else 0.0)
        if not fluid > 0:
            raise ConfigError(f"model {model!r} fits a pore fluid's effect; the {target} network "
                              f"has none (law {law}, fluid conductivity {fluid:g})",
                              source=source, field="fit.model", value=model)
    for name in (config.get("convergence") or {}).get("solvers") or []:
        if name not in solvers.METHODS:
            raise ConfigError(f"unknown solver; choose one of {list(solvers.METHODS)}",
                              source=source, field="convergence.solvers", value=name)
    check_scenes(config, source=source)


def check_scenes(config, source="config"):
    """Validate every sample's scene before any job runs; raise ConfigError naming the sample.

    Besides the scene rules, the box must hold the network's largest pair cutoff
    twice over (minimum image): (2 + epsilon) d_max for a law with near-contacts.
    """
    net = config.get("network", {})
    # the widest cutoff of the networks with near-contacts (a variant's own epsilon too;
    # the network stage refused a variant's wider one only after the DEM runs)
    eps = 0.0
    main_params = net.get("params") or {}
    for var in [{}] + list((net.get("variants") or {}).values()):
        if var.get("law", net.get("law", "yun-evans")) == "yun-evans":
            params = {**main_params, **(var.get("params") or {})}
            eps = max(eps, float(params.get("epsilon", 0.5)))
    for s in samples(config):
        where = f"{source}: sample {s.id}"
        scene = scene_from_dict(scene_dict(config, s), source=where)
        need = (2.0 + eps) * scene.d_max() * 1.02
        # bidisperse packings compress to solid fractions near 0.69: estimate the box there
        box = scene.box_estimate(DENSEST_SOLID_FRACTION)
        if box < need:
            raise ConfigError(
                f"the packed box (about {box:.3g} m) is too small for the "
                f"network cutoff with epsilon {eps:g} (needs {need:.3g} m); raise the particle count",
                source=where, field="particles", value=s.particles)
