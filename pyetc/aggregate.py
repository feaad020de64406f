"""Collect per-packing results of a sweep into one tidy table (CSV and HDF5).

One row per packing: scene parameters, seed, porosity, conductive volume
fraction V, coordination numbers, k_eff by flux and planes (main network and
variants), the parallel-column prediction and the classic models, solver
residual, and the wall time of each stage.  The column names follow
:data:`pyetc.fitting.COLUMNS` where they overlap, so ``pyetc fit`` reads the
table directly.
"""

from __future__ import annotations

import csv
import json
import math
import os

import numpy as np

from .atomic import atomic_write, json_number as _num
from .packing import read_packing


def _load(path):
    with open(path) as fh:
        return json.load(fh)


def _benchmark_seconds(path):
    """Wall time from a Snakemake benchmark TSV (column ``s``), NaN when absent."""
    if not path or not os.path.exists(path):
        return float("nan")
    with open(path) as fh:
        rows = list(csv.DictReader(fh, delimiter="\t"))
    try:
        return float(rows[-1]["s"])
    except (IndexError, KeyError, ValueError):
        return float("nan")


def _pred_mean(pred, key):
    """Mean of the diagonal of a prediction (its scalar value for isotropic models)."""
    p = pred.get(key) or {}
    if "mean" in p:
        return _num(p["mean"])
    if "diagonal" in p:
        return float(np.mean([_num(v) for v in p["diagonal"]]))
    if "value" in p:
        return _num(p["value"])
    return float("nan")


def sample_row(sample, *, packing, etc, predict=None, variants=None, benchmarks=None,
               packing_id=None):
    """One table row for one sample (its packing may be shared with other samples).

    Parameters
    ----------
    sample : pyetc.sweep.Sample
    packing : path of the packing HDF5 file
    etc : path of the main network result JSON
    predict : path of the ``pyetc predict`` JSON, optional
    variants : dict name -> path of a variant network result JSON
    benchmarks : dict stage -> path of a Snakemake benchmark TSV
    packing_id : id of the sample that made the packing, optional
        Another sample's where the sweep shares one packing between samples of the
        same scene (``pyetc.sweep.shared_packings``); the sample's own by default.
    """
    p = read_packing(packing)
    e = _load(etc)
    m = e["metrics"]
    names = p.material_names
    row = {
        "sample": sample.id, "packing": packing_id or sample.id, "engine": sample.engine,
        "case": sample.case, "study": sample.study,
        "F_nominal": sample.fraction, "seed": sample.seed, "particles_requested": sample.particles,
        "n_particles": p.n_particles, "size_ratio": float(p.attrs.get("size_ratio", float("nan"))),
        "conductive_fraction": _num(m["conductive_fraction"]), "porosity": _num(m["porosity"]),
        "solid_fraction": _num(m["solid_fraction"]), "V": _num(m["conductive_volume_fraction"]),
        "z": _num(m["coordination"]), "z_zone": _num(m["coordination_zone"]), "rattlers": m["rattlers"],
        "fabric_deviator": _num(m["fabric_deviator"]),
        "fabric_deviator_isotropic": _num(m.get("fabric_deviator_isotropic")),
        "spanning_conductive": int(m["spanning_cluster"]["spanning"]),
        "spanning_conductive_size": m["spanning_cluster"]["spanning_size"],
        "mean_stress": float(np.trace(p.stress) / 3),
        "max_overlap_fraction": float(p.attrs.get("max_overlap_fraction", float("nan"))),
        "k_eff": _num(e["k_eff"]), "k_planes": _num(e["k_planes"]), "law": e["network"]["law"],
        "solver": e["solver"], "residual": _num(e["residual"]), "flux_balance": _num(e["flux_balance"]),
        "n_spanning": e["n_spanning"], "n_rattlers_network": e["n_rattlers"],
        "engine_version": str(p.attrs.get("engine_version", "")),
        "template_hash": str(p.attrs.get("template_hash", "")),
        "steps": int(p.attrs.get("steps", -1)),
        "t_dem_engine": float(p.attrs.get("engine_wall_time", float("nan"))),
        "t_network_build": _num(e["times"].get("network")),
        "t_network_solve": _num(e["times"].get("total")),
    }
    net = e["network"]
    # the network's model and parameters, and the fluid a classic-model fit needs
    row.update({"units": e.get("units", net.get("units", "W/(m K)")),
                "radius": net.get("radius", ""), "epsilon": _num(net.get("epsilon")),
                "chi": json.dumps(net.get("chi", {}), sort_keys=True),
                "k_fluid": _num(net.get("fluid_conductivity", 0.0))})
    counts = np.bincount(p.material, minlength=len(names))
    vol = np.bincount(p.material, weights=4 / 3 * math.pi * p.radii ** 3, minlength=len(names))
    for a, name in enumerate(names):
        row[f"k_{name}"] = _num(e["network"]["conductivity"].get(name))
        row[f"x_{name}"] = float(counts[a] / counts.sum())
        row[f"v_{name}"] = float(vol[a] / vol.sum())
        row[f"r_{name}"] = float(p.radii[p.material == a].mean()) if counts[a] else float("nan")
        for b, other in enumerate(names):
            row[f"z_{name}_{other}"] = _num(m.get(f"Z_{name}_{other}"))
            row[f"zzone_{name}_{other}"] = _num(m.get(f"Zzone_{name}_{other}"))
    for vname, path in (variants or {}).items():
        v = _load(path)
        row[f"k_eff_{vname}"] = _num(v["k_eff"])
        row[f"k_planes_{vname}"] = _num(v["k_planes"])
        row[f"n_spanning_{vname}"] = v["n_spanning"]
        row[f"law_{vname}"] = v["network"]["law"]
        row[f"k_fluid_{vname}"] = _num(v["network"].get("fluid_conductivity", 0.0))
        row[f"units_{vname}"] = v.get("units", v["network"].get("units", "W/(m K)"))
    if predict:
        pr = _load(predict)
        pred, inputs = pr["predictions"], pr["inputs"]
        row["strain"] = _num(inputs.get("strain"))
        row["pc_closed_form"] = _pred_mean(pred, "parallel_column")
        row["pc_contact_list"] = _pred_mean(pred, "contact_list")
        row["pc_series_parallel"] = _pred_mean(pred, "series_parallel_contact_list")
        row["pc_stress_hertz"] = _pred_mean(pred, "stress_hertz")
        for key, val in (pred.get("classic") or {}).items():
            if isinstance(val, (int, float)) or val is None:
                row[f"classic_{key}"] = _num(val)
    for stage, path in (benchmarks or {}).items():
        row[f"t_{stage}"] = _benchmark_seconds(path)
    return row


def write_table(rows, csv_path, h5_path=None):
    """Write rows (list of dicts) as CSV and, optionally, as an HDF5 table; both atomic."""
    cols = []
    for r in rows:
        for k in r:
            if k not in cols:
                cols.append(k)
    with atomic_write(csv_path) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols, restval="")
        w.writeheader()
        for r in rows:
            w.writerow(r)
    if h5_path:
        import h5py

        with atomic_write(h5_path) as tmp, h5py.File(tmp, "w") as f:
            g = f.create_group("table")
            g.attrs["columns"] = json.dumps(cols)
            for c in cols:
                vals = [r.get(c, None) for r in rows]
                if all(isinstance(v, (int, float, np.integer, np.floating)) or v is None for v in vals):
                    g.create_dataset(c, data=np.array([np.nan if v is None else v for v in vals], float))
                else:
                    g.create_dataset(c, data=np.array(["" if v is None else str(v) for v in vals], dtype="S"))
            for c in cols:
                units = {column_unit(c, r) for r in rows} - {None}
                if len(units) == 1:
                    g[c].attrs["units"] = units.pop()
                elif units:
                    # rows of different laws (W/(m K) and S/m): each row's own unit
                    # column says which; one attribute cannot
                    g[c].attrs["units"] = "per row: " + ", ".join(sorted(units))


#: Dimensionless columns (fractions, counts, ratios, flags, solver figures).
_DIMENSIONLESS_PREFIXES = ("x_", "v_", "z_", "zzone_", "n_", "spanning_", "F_")
_DIMENSIONLESS = {"porosity", "solid_fraction", "V", "z", "z_zone", "rattlers", "fabric_deviator",
                  "fabric_deviator_isotropic",
                  "size_ratio", "conductive_fraction", "max_overlap_fraction", "strain",
                  "residual", "flux_balance", "steps", "seed", "particles_requested", "epsilon"}


def column_unit(name, row):
    """SI unit of a table column (None for text columns such as ``law``).

    Conductivities of the main network and of a variant take that network's unit
    (``units``, ``units_<variant>``: W/(m K), or S/m for the electrical law); the
    analytic predictions (``pc_*``, ``classic_*``) and ``k_fluid*`` are thermal.
    """
    if name.startswith(("pc_", "classic_", "k_fluid")):
        return "W/(m K)"
    if name.startswith("k_"):
        # a material's k_<m> is in the main network's unit, like k_eff
        return str(row.get("units" + network_suffix(name), "W/(m K)"))
    if name.startswith("r_"):
        return "m"
    if name == "mean_stress":
        return "Pa"
    if name.startswith("t_"):
        return "s"
    if name in _DIMENSIONLESS or name.startswith(_DIMENSIONLESS_PREFIXES):
        return "1"
    return None


def network_suffix(column):
    """Which network a result column belongs to: "" for ``k_eff`` and ``k_planes`` (the
    main network), ``"_<variant>"`` for ``k_eff_<variant>`` and ``k_planes_<variant>``;
    its unit is then column ``units<suffix>``, its law ``law<suffix>``."""
    for prefix in ("k_eff", "k_planes"):
        if column == prefix or column.startswith(prefix + "_"):
            return column[len(prefix):]
    return ""


def table_units(rows, column):
    """The units that result column ``column`` has in ``rows``, as the table records them.

    Parameters
    ----------
    rows : list of dict
        Table rows.
    column : str
        A result column (``k_eff``, ``k_planes_<variant>``, ...); its unit is column
        ``units<suffix>`` (:func:`network_suffix`).

    Returns
    -------
    list of str
        The distinct units, sorted: one for a table of one law (S/m for the electrical
        law); a row without a unit (a table without unit columns) is thermal, W/(m K).
    """
    suffix = network_suffix(column)
    return sorted({str(r.get("units" + suffix) or "W/(m K)") for r in rows})


#: Text columns: identifiers and model names that can look like numbers (a template
#: hash of 16 decimal digits, an engine version "2.10") and must stay as written.
TEXT_COLUMNS = {"sample", "packing", "study", "engine", "case", "law", "solver", "engine_version",
                "template_hash", "units", "radius", "chi"}
_TEXT_PREFIXES = ("law_", "units_")


def parse_cell(name, text):
    """A table cell as a float where the column is numeric, else the text as written."""
    if name in TEXT_COLUMNS or name.startswith(_TEXT_PREFIXES):
        return text
    try:
        return float(text)
    except (TypeError, ValueError):
        return text


def read_table(csv_path):
    """Read an aggregated CSV back as a list of dicts with floats where possible."""
    out = []
    with open(csv_path, newline="") as fh:
        for r in csv.DictReader(fh):
            out.append({k: parse_cell(k, v) for k, v in r.items()})
    return out


def characteristic_fraction(F, k):
    """Lee et al.'s characteristic fraction: where k = k_min + (k_max - k_min)/e.

    Linear interpolation on the curve k(F) sorted by F, from the high-F end
    (the first crossing below the level when coming from F = 1).  NaN when the
    curve does not cross the level.
    """
    F = np.asarray(F, float)
    k = np.asarray(k, float)
    ok = np.isfinite(F) & np.isfinite(k)
    F, k = F[ok], k[ok]
    if F.size < 2:
        return float("nan")
    order = np.argsort(F)
    F, k = F[order], k[order]
    level = k.min() + (k.max() - k.min()) / math.e
    for a in range(F.size - 1, 0, -1):
        k1, k0 = k[a], k[a - 1]
        if (k1 - level) * (k0 - level) <= 0 and k1 != k0:
            return float(F[a - 1] + (level - k0) / (k1 - k0) * (F[a] - F[a - 1]))
    return float("nan")
