# Shared helpers: config validation (schema + every scene), the sample table, paths.
import dataclasses
import json
import math
import os
import re
import shlex
import sys

from snakemake.utils import validate

from pyetc.errors import ConfigError, with_source
from pyetc.laws import AIR_CONDUCTIVITY
from pyetc.render import template_hash
from pyetc.textfiles import read_yaml
from pyetc.sweep import (adiabatic_variant, check_config, convergence_samples as sweep_convergence_samples,
                         deck_inputs, engine_timeout, samples, scene_dict, scene_fingerprint,
                         schema_error, shared_packings)
from pyetc.yamlio import coerce_numbers, load_yaml

report: "../report/workflow.rst"

# Snakemake's YAML 1.1 loader reads 1.0e4 as a string (and --config lists all their
# numbers); the schema says which fields are text and stay so
CONFIG_SCHEMA = os.path.join(workflow.basedir, "workflows", "schemas", "config.schema.yaml")
with open(CONFIG_SCHEMA) as _fh:
    coerce_numbers(config, load_yaml(_fh))
# errors name the config file(s) the sweep was read from
CONFIG_SOURCE = ", ".join(map(str, getattr(workflow, "overwrite_configfiles", None)
                              or getattr(workflow, "configfiles", None) or [])) or "config"
# a value given with --config KEY=VALUE was blamed on the config file alone
_CLI_KEYS = sorted(getattr(getattr(workflow, "config_settings", None), "config", None) or {})
if _CLI_KEYS:
    CONFIG_SOURCE += f" (and --config {', '.join(map(str, _CLI_KEYS))})"
# Snakemake's loader keeps the last of a key written twice (a second cases: entry or
# seeds: line replaced the first without a word); pyetc's loader refuses it
for _path in (getattr(workflow, "overwrite_configfiles", None)
              or getattr(workflow, "configfiles", None) or []):
    try:
        read_yaml(_path, what="config file",
                  error=lambda msg, _p=str(_path): ConfigError(msg, source=_p))
    except ConfigError as exc:
        raise WorkflowError(f"invalid config: {exc}")
try:
    validate(config, schema="../schemas/config.schema.yaml", set_default=True)
except WorkflowError as exc:
    # one line naming the config file, field and value, not jsonschema's dump
    raise WorkflowError(f"invalid config: {schema_error(exc, CONFIG_SOURCE)}")
try:
    # refuse impossible scenes, unknown names and late-stage settings before any job
    # starts, naming sample and field
    check_config(config, source=CONFIG_SOURCE)
    SAMPLES = {s.id: s for s in samples(config)}
except ConfigError as exc:
    raise WorkflowError(f"invalid config: {with_source(exc, CONFIG_SOURCE)}")

OUT = config["out"]
VARIANTS = list(config["network"]["variants"])
# samples whose scenes differ only in name (glass alone, F = 1, in every size-ratio
# case) share one packing and the results computed from it: the first sample makes
# them under runs/<its id>/, the others' table rows read them from there
PACKING_OF = shared_packings(config, SAMPLES.values())
MADE = [s for s in SAMPLES if PACKING_OF[s] == s]

# what the sweep runs, for the report's summary: a rows: sweep is not the cross
# product of the config's lists
_rows = list(SAMPLES.values())   # every row of table.csv, the convergence study's too
REPORT_SUMMARY = {
    "packings": len({PACKING_OF[s.id] for s in _rows}),
    "samples": len(_rows),
    "engines": sorted({s.engine for s in _rows}),
    "cases": sorted({s.case for s in _rows}),
    "fractions": sorted({s.fraction for s in _rows}),
    "seeds": sorted({s.seed for s in _rows}),
    "particles": sorted({s.particles for s in _rows}),
}
config["_report_summary"] = REPORT_SUMMARY


wildcard_constraints:
    sample="|".join(map(re.escape, MADE)),

def _conda_deployment():
    try:
        from snakemake.settings.types import DeploymentMethod

        return DeploymentMethod.CONDA in workflow.deployment_settings.deployment_method
    except Exception:  # older Snakemake: no deployment settings, no conda route
        return False


# how rules call pyetc: the Python running Snakemake (the project venv), or, with
# --software-deployment-method conda, the env's own python; a config may say otherwise
PYETC = config.get("pyetc_command") or (
    "python -m pyetc.cli" if _conda_deployment() else f"{shlex.quote(sys.executable)} -m pyetc.cli")


def sample(wildcards):
    return SAMPLES[wildcards.sample]


# the hash of each engine's templates (pyetc.render.template_hash), a render param: an
# edited template renders the decks again (and the packings after them) rather than
# mix packings of two decks in one sweep
TEMPLATE_HASHES = {e: template_hash(e) for e in sorted({s.engine for s in SAMPLES.values()})}
# and what else each deck depends on (sweep.deck_inputs: the resolved scene and the
# driver's deck settings), so that a newer pyetc's defaults re-make the packings too
DECK_INPUTS = {s: deck_inputs(config, SAMPLES[s]) for s in MADE}


def run_dir(*parts):
    return os.path.join(OUT, "runs", "{sample}", *parts)


def network_args(variant=None, solve=True):
    """Command-line options of 'pyetc etc' for the main network or a variant.

    ``solve=False``: the network's options only ('pyetc convergence' times the solvers).
    """
    net = dict(config["network"])
    var = net["variants"].get(variant, {}) if variant else {}
    law = var.get("law", net["law"])
    params = {**net["params"], **var.get("params", {})}
    if law != "yun-evans":
        # epsilon stays: the metrics' zone coordination reads it for every law
        params = {k: v for k, v in params.items() if not k.startswith("chi")}
    boundary = var.get("boundary", net["boundary"])
    args = [f"--law {law}", f"--radius {net['radius']}", f"--boundary {boundary}",
            f"--axis {net['axis']}"]
    if boundary == "walls":
        # the boundary band changes k_eff: a params change, so Snakemake re-solves
        args.append(f"--band {float(net['band'])!r}")
    if law == "yun-evans":
        # the one law with a fluid path (the others refuse k_f > 0)
        fluid = var.get("fluid_conductivity", net.get("fluid_conductivity", AIR_CONDUCTIVITY))
        args.append(f"--fluid-conductivity {float(fluid)!r}")
    if solve:
        args += [f"--solver {net['solver']}", f"--rtol {float(net['rtol'])!r}"]
        # F, V and the spanning cluster of the sweep's conductive material, also where
        # a sample holds none of it (F = 0: the best conductor present was rubber)
        args.append(f"--conductive {shlex.quote(config['conductive']['material'])}")
    # numbers as floats and entries sorted: the same settings written otherwise (0 for
    # 0.0, another key order) are the same params and re-solve nothing
    args += [f"--param {shlex.quote(f'{k}={float(v)!r}')}" for k, v in sorted(params.items())]
    # material names may hold spaces ("glass bead"): quoted for the shell
    args += [f"--conductivity {shlex.quote(f'{m}={float(k)!r}')}"
             for m, k in sorted(var.get("conductivity", {}).items())]
    return " ".join(args)


def convergence_samples():
    return sweep_convergence_samples(config)


def dem_runtime(wildcards):
    """Minutes a DEM job may take: the engine timeout of its scene (a case may override it)."""
    return int(engine_timeout(config, sample(wildcards)) / 60) + 5


def dem_timeout(wildcards):
    """The engine timeout, whole s: a resource, not a param, so that raising it re-runs
    only the packings that are missing (params changes re-run the finished ones too)."""
    return int(math.ceil(engine_timeout(config, sample(wildcards))))


def dem_threads(wildcards):
    return config["mpi_ranks"] if sample(wildcards).engine == "liggghts" else 1


def sample_records():
    """Every sample's fields, in SAMPLES order (scripts rebuild Sample objects from them)."""
    return [dataclasses.asdict(s) for s in SAMPLES.values()]


def sample_files(name):
    """One file per sample, in SAMPLES order: that of the sample making its packing."""
    return [os.path.join(OUT, "runs", PACKING_OF[s], name) for s in SAMPLES]


def sample_benchmarks(stage):
    """Benchmark file of each sample's stage, in SAMPLES order (as sample_files)."""
    return [os.path.join(OUT, "benchmarks", stage, f"{PACKING_OF[s]}.tsv") for s in SAMPLES]


FIG = os.path.join(OUT, "figures")
ALL_LABELS = {"engine": "all", "case": "all", "fraction": "all", "seed": "all", "particles": "all"}


def sample_labels(wildcards):
    s = sample(wildcards)
    return {"figure": "", "engine": s.engine, "case": s.case, "fraction": f"{s.fraction:.2f}",
            "seed": str(s.seed), "particles": str(s.particles)}


def all_targets():
    targets = [os.path.join(OUT, "table.csv"), os.path.join(OUT, "fit.json"),
               os.path.join(OUT, "figures", "k_vs_F.png")]
    return targets
