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
import os
import re
from dataclasses import dataclass

from .errors import ConfigError
from .scene import scene_from_dict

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
    variant: str = "main"

    @property
    def id(self):
        return f"{self.engine}_{self.case}_F{self.fraction:.2f}_N{self.particles}_s{self.seed}"


def _fractions_ok(fracs, where):
    for f in fracs:
        if not 0.0 <= float(f) <= 1.0:
            raise ConfigError("fraction must lie in [0, 1]", field=where, value=f)


def _read_rows_file(path):
    if not os.path.exists(path):
        raise ConfigError("no such rows file", field="rows_file", value=path)
    with open(path, newline="") as fh:
        text = fh.read()
    dialect = "excel-tab" if "\t" in text.splitlines()[0] else "excel"
    return list(csv.DictReader(text.splitlines(), dialect=dialect))


def samples(config):
    """All samples of a (validated) config, in a stable order, without duplicates."""
    out = []
    rows = list(config.get("rows") or [])
    if config.get("rows_file"):
        rows += _read_rows_file(config["rows_file"])
    if rows:
        for k, row in enumerate(rows):
            try:
                s = Sample(engine=str(row.get("engine", config["engines"][0])),
                           case=str(row["case"]), fraction=float(row["fraction"]),
                           particles=int(row.get("particles", config["particles"])),
                           seed=int(row.get("seed", config["seeds"][0])))
            except KeyError as exc:
                raise ConfigError(f"row lacks {exc}", field=f"rows.{k}") from None
            except ValueError as exc:
                raise ConfigError(f"bad value ({exc})", field=f"rows.{k}") from None
            out.append(s)
    else:
        _fractions_ok(config["fractions"], "fractions")
        for engine in config["engines"]:
            for case in config["cases"]:
                for f in config["fractions"]:
                    for seed in config["seeds"]:
                        out.append(Sample(engine, case, float(f), int(config["particles"]), int(seed)))
    conv = config.get("convergence")
    if conv:
        for n in conv.get("particles", []):
            for seed in conv.get("seeds", config["seeds"][:1]):
                out.append(Sample(conv.get("engine", config["engines"][0]), conv["case"],
                                  float(conv["fraction"]), int(n), int(seed)))
    for s in out:
        if s.case not in config["cases"]:
            raise ConfigError(f"unknown case; the config defines {sorted(config['cases'])}",
                              field="rows.case", value=s.case)
        _fractions_ok([s.fraction], "rows.fraction")
    seen, uniq = set(), []
    for s in out:
        if s.id not in seen:
            seen.add(s.id)
            uniq.append(s)
    return uniq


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


def check_scenes(config, source="config"):
    """Validate every sample's scene before any job runs; raise ConfigError naming the sample.

    Besides the scene rules, the box must hold the network's largest pair cutoff
    twice over (minimum image): (2 + epsilon) d_max for a law with near-contacts.
    """
    net = config.get("network", {})
    eps = 0.0
    laws = [net.get("law", "yun-evans")] + [v.get("law", net.get("law", "yun-evans"))
                                           for v in (net.get("variants") or {}).values()]
    if "yun-evans" in laws:
        eps = float((net.get("params") or {}).get("epsilon", 0.5))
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
