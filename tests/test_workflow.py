"""The Snakemake pipeline: lint, dry runs, config refusal, a tiny end-to-end sweep on both engines."""

import csv
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import h5py
import pytest
import yaml

ROOT = Path(__file__).resolve().parent.parent
SNAKEMAKE = str(Path(sys.executable).parent / "snakemake")
CONFIGS = sorted((ROOT / "workflows" / "config").glob("*.yaml"))

pytestmark = pytest.mark.workflow


def snakemake(*args, cwd=ROOT, timeout=1500, env=None):
    env = {**os.environ, "CI": "true", **(env or {})}
    return subprocess.run([SNAKEMAKE, *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, env=env)


def job_counts(text):
    """Jobs per rule from Snakemake's 'Job stats' table."""
    counts, inside = {}, False
    for line in text.splitlines():
        if line.startswith("Job stats"):
            inside, counts = True, {}
            continue
        if inside:
            parts = line.split()
            if len(parts) == 2 and parts[1].isdigit():
                counts[parts[0]] = int(parts[1])
            elif counts and not parts:
                inside = False
    return counts


def test_lint_is_clean():
    r = snakemake("--lint", "--configfile", str(ROOT / "workflows/config/demo.yaml"))
    assert r.returncode == 0, r.stdout + r.stderr
    assert "Congratulations" in r.stdout + r.stderr


@pytest.mark.parametrize("config", CONFIGS, ids=[c.stem for c in CONFIGS])
def test_dry_run_of_every_shipped_config(config, tmp_path):
    r = snakemake("-n", "-p", "--configfile", str(config), "--config", f"out={tmp_path}")
    assert r.returncode == 0, r.stdout + r.stderr
    assert job_counts(r.stdout + r.stderr).get("dem", 0) > 0
    # every network names the sweep's conductive material for its metrics: at F = 0 the
    # best conductor present is the insulator (F and V were those of rubber)
    material = yaml.safe_load(config.read_text())["conductive"]["material"]
    etc = [line for line in (r.stdout + r.stderr).splitlines() if " -m pyetc.cli etc " in line]
    assert etc and all(f"--conductive {material}" in line for line in etc)


def test_demo_is_the_default_config_from_any_directory(tmp_path):
    # no --configfile: the demo beside the Snakefile, also with --directory elsewhere
    # and with a --config override on top
    r = snakemake("-n", "-s", str(ROOT / "Snakefile"), "--directory", str(tmp_path),
                  "--config", "mpi_ranks=2")
    assert r.returncode == 0, r.stdout + r.stderr
    assert job_counts(r.stdout + r.stderr).get("dem", 0) > 0


SOLID = {"solid": {"law": "bob", "fluid_conductivity": 0.0, "boundary": "periodic"}}


@pytest.mark.parametrize("change, key", [
    ({"fractions": [0.5, 1.5]}, "fractions"),
    ({"colour": "blue"}, "colour"),
    ({"network": {"law": "magic"}}, "law"),
    ({"particles": 20}, "particles"),
    # settings only the late stages read, refused before the DEM runs too
    ({"network": {"params": {"epsilom": 0.5}}}, "epsilom"),
    ({"network": {"variants": {"adiabatic": {"conductivity": {"rubbr": 0.0}}}}}, "rubbr"),
    ({"fit": {"model": "parallel-column", "free": ["contact_factor"]}}, "fit.free"),
    ({"fit": {"target": "k_eff_hot"}}, "fit.target"),
    ({"cases": {"R_1": {"diameter": {"value": 1.0e-3}}}}, "R_1"),
    ({"conductive": {"material": "glas", "diameter": {"value": 1.0e-3}}}, "conductive.material"),
    ({"network": {"params": {"epsilon": -0.5}}}, "network.params.epsilon"),
    ({"network": {"variants": {"solid": {"law": "bob", "fluid_conductivity": 0.5}}}},
     "network.variants.solid.fluid_conductivity"),
    ({"network": {"variants": {"adiabatic": {"conductivity": {"rubber": float("nan")}}}}},
     "network.variants.adiabatic.conductivity.rubber"),
    ({"fit": {"free": []}}, "free"),
    ({"fit": {"free": ["c", "c"]}}, "free"),
    ({"convergence": {"case": "R1", "fraction": 0.5, "particles": [300], "rtols": [-1.0]}},
     "rtols"),
    # accepted before, then failing after the DEM runs (or silently changing results)
    ({"convergence": {"case": "R1", "fraction": 0.5, "particles": [300], "solvers": []}},
     "solvers"),
    ({"rows": []}, "rows"),
    # a repeated seed, fraction or row was one sample: the replicate asked for vanished
    ({"seeds": [1, 1]}, "field 'seeds'"),
    ({"fractions": [0.5, 0.5, 1.0]}, "field 'fractions'"),
    ({"rows": [{"case": "R1", "fraction": 0.5, "engine": "yade"},
               {"case": "R1", "fraction": 0.5, "engine": "yade"}]}, "field 'rows.1'"),
    # a convergence study of no samples ran nothing, without a word
    ({"convergence": {"case": "R1", "fraction": 0.5, "particles": [300], "seeds": []}},
     "field 'convergence.seeds'"),
    ({"convergence": {"case": "R1", "fraction": 0.5}}, "'particles' is a required property"),
    ({"network": {"variants": {**SOLID, "err": {"law": "bob", "fluid_conductivity": 0.0}}}},
     "err"),
    ({"materials": {"glass": {"preset": "glass-bead"}, "rubber": {"preset": "rubber"},
                    "eff": {"preset": "rubber"}}}, "materials.eff"),
    ({"network": {"radius": "engine", "variants": SOLID}}, "network.radius"),
    ({"network": {"variants": {**SOLID, "wide": {"params": {"epsilon": 3.0}}}}}, "epsilon 3"),
    ({"fit": {"free": ["f_glass_rubbr"]}}, "fit.free"),
    ({"network": {"rtol": 1.0e-20, "variants": SOLID}}, "rtol"),
    ({"fit": {"free": ["c", "z_scale"], "target": "k_eff_solid"}}, "cannot both be fitted"),
    ({"network": {"law": "bob", "fluid_conductivity": 0.5, "variants": SOLID}},
     "network.fluid_conductivity"),
    ({"network": {"law": "bob", "params": {"chi": 0.8}, "variants": SOLID}}, "network.params.chi"),
    ({"network": {"variants": {"solid": {**SOLID["solid"], "params": {"chi": 0.5}}}}},
     "network.variants.solid.params.chi"),
    ({"fit": {"model": "hamilton-crosser", "free": ["sphericity"], "target": "k_eff_solid"}},
     "fit.model"),
    ({"convergence": {"case": "R1", "fraction": 0.5, "particles": [300],
                      "solvers": ["amg", "amg"]}}, "convergence.solvers"),
    ({"convergence": {"case": "R1", "fraction": 0.5, "particles": [300],
                      "rtols": [1.0e-6, 1.0e-6]}}, "convergence.rtols"),
    # packings between walls and a periodic network: every network job failed after the DEM
    ({"boundary": "walls"}, "field 'network.variants.solid.boundary'"),
    ({"boundary": "walls", "network": {"boundary": "periodic"}, "fit": {"free": ["c"]}},
     "field 'network.boundary'"),
])
def test_invalid_configs_are_refused_before_any_job(change, key, tmp_path):
    cfg = yaml.safe_load((ROOT / "tests/workflow_tiny.yaml").read_text())
    cfg.update(change)
    cfg["out"] = str(tmp_path / "out")
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(cfg))
    r = snakemake("--cores", "1", "--configfile", str(path))
    assert r.returncode != 0
    assert key in r.stdout + r.stderr
    # the schema's refusals too name the config file (they printed jsonschema's dump)
    assert f"invalid config: {path}" in r.stdout + r.stderr
    assert "Failed validating" not in r.stdout + r.stderr
    assert not (tmp_path / "out").exists()  # nothing ran


def test_a_config_key_written_twice_is_refused(tmp_path):
    # Snakemake's YAML loader kept the second seeds: line (and a second entry of a case)
    # and dropped the first without a word
    path = tmp_path / "twice.yaml"
    path.write_text((ROOT / "tests/workflow_tiny.yaml").read_text()
                    + f"seeds: [1, 2]\nout: {tmp_path / 'out'}\n")
    r = snakemake("--cores", "1", "--configfile", str(path))
    assert r.returncode != 0
    assert f"invalid config: {path}" in r.stdout + r.stderr
    assert "'seeds' appears twice" in r.stdout + r.stderr
    assert not (tmp_path / "out").exists()


def test_a_bad_config_override_is_named_as_one(tmp_path):
    # the error blamed the config file, which was valid
    r = snakemake("-n", "--configfile", str(ROOT / "tests/workflow_tiny.yaml"),
                  "--config", f"out={tmp_path / 'out'}", "seeds=[1,1]")
    assert r.returncode != 0
    assert "(and --config out, seeds): field 'seeds'" in r.stdout + r.stderr


def test_quoted_numbers_in_text_fields_stay_text(tmp_path):
    # coerce_numbers made the title "2024" and a label "4" floats, which the schema
    # then refused; what YAML 1.1 leaves as text (1.0e4, 1e-3) still becomes a number
    from pyetc.yamlio import coerce_numbers

    cfg = (ROOT / "tests/workflow_tiny.yaml").read_text()
    cfg = cfg.replace("title: tiny test sweep", 'title: "2024"')
    cfg = cfg.replace("R0.5: {diameter: {value: 1.3e-4}}",
                      "R0.5: {diameter: {value: 1.3e-4}, label: '4'}")
    # replaced, not appended: a key written twice is refused
    cfg = cfg.replace("out: results/tiny", f"out: {tmp_path / 'out'}")
    assert str(tmp_path) in cfg
    path = tmp_path / "quoted.yaml"
    path.write_text(cfg)
    r = snakemake("-n", "--configfile", str(path))
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    # --config lists and mappings arrive with every number as text (Snakemake's base
    # loader): still numbers where the schema wants them
    r = snakemake("-n", "--configfile", str(path), "--config", "seeds=[1,2]",
                  "compression={pressure: 20000, tolerance: 0.02}")
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    schema = {"properties": {"t": {"type": "string"}, "k": {"enum": ["a", "1"]},
                             "c": {"additionalProperties": {"properties": {
                                 "label": {"type": "string"}}}}}}
    assert coerce_numbers({"t": "2024", "k": "1", "c": {"R4": {"label": "4", "x": "4"}},
                           "p": "1.0e4", "e": "1e-3", "u": "1_", "v": "1_e5"}, schema) == {
        "t": "2024", "k": "1", "c": {"R4": {"label": "4", "x": 4.0}}, "p": 1.0e4, "e": 1e-3,
        "u": "1_", "v": "1_e5"}


def test_the_adiabatic_variant_is_found_by_what_it_does():
    # the figures took the first variant when none was named "adiabatic", and titled
    # the solid-only network "insulator made adiabatic"
    from pyetc.sweep import adiabatic_variant

    cfg = yaml.safe_load((ROOT / "tests/workflow_tiny.yaml").read_text())
    variants = cfg["network"]["variants"]
    assert adiabatic_variant(cfg) == "adiabatic"
    cfg["network"]["variants"] = {"solid": variants["solid"],
                                  "norubber": {"conductivity": {"rubber": 0.0}}}
    assert adiabatic_variant(cfg) == "norubber"
    cfg["network"]["variants"] = {"solid": variants["solid"],
                                  "both": {"conductivity": {"rubber": 0.0, "glass": 0.0}}}
    assert adiabatic_variant(cfg) is None
    cfg["network"]["variants"] = {}
    assert adiabatic_variant(cfg) is None


def _tiny(tmp_path, trap):
    cfg = yaml.safe_load((ROOT / "tests/workflow_tiny.yaml").read_text())
    # a space in the path: the shell rules quote their files (an unquoted path broke
    # render and wrote a stray log outside the output directory)
    cfg["out"] = str(tmp_path / "out dir")
    # one extra case that fails when trapped: far too few steps to reach 10 kPa (its own
    # diameter: a scene equal to R1's but in name would share R1's packing)
    cfg["cases"]["Rtrap"] = {"diameter": {"value": 2.8e-4}}
    if trap:
        cfg["cases"]["Rtrap"]["engine_options"] = {"max_steps": 1000}
    rows = [{"case": c, "fraction": f, "engine": e} for e in cfg["engines"]
            for c in ("R1", "R0.5") for f in cfg["fractions"]]
    rows.append({"case": "Rtrap", "fraction": 0.5, "engine": "liggghts"})
    cfg["rows"] = rows
    path = tmp_path / ("trap.yaml" if trap else "fixed.yaml")
    path.write_text(yaml.safe_dump(cfg, sort_keys=False))
    return path, cfg


@pytest.mark.engine
def test_tiny_sweep_end_to_end(tmp_path):
    out = tmp_path / "out dir"
    # 1. a failing DEM job fails its rule with the engine's message; the others finish
    trap, cfg = _tiny(tmp_path, trap=True)
    r = snakemake("--cores", "2", "--keep-going", "--configfile", str(trap))
    assert r.returncode != 0
    bad = "liggghts_Rtrap_F0.50_N300_s1"
    log = (out / "logs" / "dem" / f"{bad}.log").read_text()
    assert "no_equilibrium" in log or "equilibrium" in log.lower()
    good = [f"{e}_{c}_F{f:.2f}_N300_s1" for e in cfg["engines"] for c in ("R1", "R0.5")
            for f in cfg["fractions"]]
    # glass alone is R1's scene in R0.5 too (shared_packings): packed once
    made = [s for s in good if "_R0.5_F1.00_" not in s]
    for s in made:
        assert (out / "runs" / s / "packing.h5").exists(), s
        assert (out / "runs" / s / "etc.json").exists(), s
    assert not (out / "runs" / bad / "packing.h5").exists()
    assert not (out / "table.csv").exists()
    # 2. the corrected config completes, re-running only what the fix touched
    fixed, _ = _tiny(tmp_path, trap=False)
    r = snakemake("--cores", "2", "--configfile", str(fixed))
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    # finished packings were not made again: only the fixed sample's DEM job ran
    assert job_counts(r.stdout + r.stderr).get("dem") == 1
    # 3. the aggregated table: one row per sample, the documented columns, sane values
    with open(out / "table.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == len(good) + 1
    # glass alone (F = 1) is one scene in both cases: R0.5's row reads R1's packing
    # and results, and nothing runs for it
    byid = {row["sample"]: row for row in rows}
    for e in cfg["engines"]:
        made, shared = (f"{e}_{c}_F1.00_N300_s1" for c in ("R1", "R0.5"))
        assert (out / "runs" / made / "packing.h5").exists()
        assert not (out / "runs" / shared).exists()
        assert byid[shared]["packing"] == made and byid[made]["packing"] == made
        for col in ("k_eff", "k_eff_solid", "porosity", "t_dem", "pc_contact_list"):
            assert byid[shared][col] == byid[made][col], col
        assert byid[shared]["case"] == "R0.5" and byid[made]["case"] == "R1"
    need = ["sample", "engine", "case", "F_nominal", "seed", "porosity", "V", "z", "k_eff",
            "k_planes", "k_eff_adiabatic", "pc_contact_list", "pc_closed_form", "residual",
            "flux_balance", "t_dem", "t_network", "z_glass_glass", "size_ratio"]
    for col in need:
        assert col in rows[0], col
    for row in rows:
        assert 0.25 < float(row["porosity"]) < 0.6
        assert 0.0 < float(row["k_eff"]) < 1.124
        assert float(row["residual"]) < 1e-6
        assert float(row["k_eff_adiabatic"]) <= float(row["k_eff"])
        if float(row["F_nominal"]) == 1.0:
            assert float(row["k_eff_adiabatic"]) == pytest.approx(float(row["k_eff"]), rel=1e-6)
    assert {row["engine"] for row in rows} == {"liggghts", "yade"}
    # what made each column: the main network's fluid and parameters, each variant's law
    assert {(row["law"], row["k_fluid"], row["epsilon"], row["law_solid"], row["k_fluid_solid"])
            for row in rows} == {("yun-evans", "0.026", "0.5", "bob", "0.0")}
    with h5py.File(out / "table.h5") as f:
        units = {c: f["table"][c].attrs.get("units") for c in ("k_eff_solid", "r_glass", "z",
                                                                 "t_dem", "mean_stress")}
    assert units == {"k_eff_solid": "W/(m K)", "r_glass": "m", "z": "1", "t_dem": "s",
                     "mean_stress": "Pa"}
    # the engine timeout the dem rule passed (a resource, so raising it re-makes nothing)
    with h5py.File(out / "runs" / made / "packing.h5") as f:
        assert f.attrs["engine_timeout"] == 600.0
    # every JSON the pipeline wrote is standard JSON: a quantity not measured (k_planes
    # of a solid network with too few planes, the size ratio of glass alone) is null,
    # not the NaN token strict parsers refuse
    def no_constants(token):
        raise ValueError(token)

    written = sorted(out.rglob("*.json"))
    assert any(p.name == "etc_solid.json" for p in written)
    for path in written:
        try:
            json.loads(path.read_text(), parse_constant=no_constants)
        except ValueError as exc:
            raise AssertionError(f"{path}: {exc}") from None
    fit = json.loads((out / "fit.json").read_text())
    assert fit["status"] == "ok"
    assert fit["settings"]["target"] == "k_eff_solid" and fit["network"]["law"] == ["bob"]
    # each packing is one point: glass alone, shared by both cases, was fitted twice
    labels = [pt["label"] for pt in fit["points"]]
    assert len(labels) == len(set(labels)) == len({r["packing"] for r in rows})
    assert fit["settings"]["where"] == ["study=main"] and {r["study"] for r in rows} == {"main"}
    # 4. the report names every figure
    r = snakemake("--cores", "1", "--configfile", str(fixed), "--report", str(out / "report.html"))
    assert r.returncode == 0, r.stderr[-3000:]
    html = (out / "report.html").read_text(errors="replace")
    for fig in ("k_vs_F.png", "k_vs_V.png", "adiabatic_coordination.png", "percolation.png",
                "fit.png", "models.png", "speed_error.png", "characteristic_fraction.csv",
                f"temperature_{good[0]}.png", f"rose_{good[0]}.png"):
        assert fig in html, fig
        assert (out / "figures" / fig).exists(), fig
    # 5. a re-run does nothing
    r = snakemake("-n", "--configfile", str(fixed))
    assert r.returncode == 0
    assert "Nothing to be done" in r.stdout + r.stderr
    # 6. an edited deck template renders that engine's decks again, and re-runs the
    # packings made from them (the sweep went on with its old decks: two template
    # hashes in one table and one fit)
    templates = tmp_path / "templates"
    shutil.copytree(ROOT / "templates", templates)
    with open(templates / "liggghts" / "in.packing.j2", "a") as fh:
        fh.write("# an edit\n")
    r = snakemake("-n", "--configfile", str(fixed), env={"PYETC_TEMPLATES": str(templates)})
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    counts = job_counts(r.stdout + r.stderr)
    made_liggghts = {row["packing"] for row in rows if row["engine"] == "liggghts"}
    assert counts.get("render") == counts.get("dem") == len(made_liggghts)
    # ... and so does a newer pyetc whose LIGGGHTS driver has another deck default (the
    # scene and the template unchanged: the sweep went on with the old decks' packings),
    # here a servo gain changed before Snakemake imports pyetc
    newer = tmp_path / "newer"
    newer.mkdir()
    (newer / "sitecustomize.py").write_text(
        "from pyetc.engines import liggghts\n"
        "liggghts.DEFAULT_OPTIONS['gain_per_step'] *= 1.5\n")
    r = snakemake("-n", "--configfile", str(fixed), env={"PYTHONPATH": str(newer)})
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    counts = job_counts(r.stdout + r.stderr)
    assert counts.get("render") == counts.get("dem") == len(made_liggghts)
    # 7. the same sweep written otherwise (keys re-ordered, 10000 for 1.0e4) with a
    # longer engine timeout makes nothing again: the scene param was the dict as
    # written, so each of these re-ran every packing; the timeout reaches the engine
    same = yaml.safe_load(fixed.read_text())
    same["compression"] = {"tolerance": 0.02, "pressure": 10000}
    same["engine_options"] = {"timeout": 1200}
    same = dict(reversed(list(same.items())))
    (tmp_path / "same.yaml").write_text(yaml.safe_dump(same, sort_keys=False))
    r = snakemake("-n", "-p", "--configfile", str(tmp_path / "same.yaml"))
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert "Nothing to be done" in r.stdout + r.stderr
    # ... while a change of the scene re-makes every packing, under the new timeout
    same["compression"]["tolerance"] = 0.03
    (tmp_path / "same.yaml").write_text(yaml.safe_dump(same, sort_keys=False))
    r = snakemake("-n", "-p", "--configfile", str(tmp_path / "same.yaml"))
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert job_counts(r.stdout + r.stderr).get("dem") == len({row["packing"] for row in rows})
    assert "--timeout 1200 " in r.stdout + r.stderr


@pytest.mark.parametrize("profile", ["local", "slurm"])
def test_profiles_parse_and_plan(profile, tmp_path):
    # the SLURM executor plugin is installed by `make setup`; a dry run plans the jobs
    # with the profile's resources without a cluster
    r = snakemake("-n", "--profile", str(ROOT / "workflows/profiles" / profile),
                  "--configfile", str(ROOT / "workflows/config/demo.yaml"),
                  "--config", f"out={tmp_path}")
    assert r.returncode == 0, r.stdout + r.stderr
    assert job_counts(r.stdout + r.stderr).get("dem", 0) > 0


def test_identical_scenes_share_one_packing(tmp_path):
    from pyetc.sweep import samples, shared_packings

    cfg = yaml.safe_load((ROOT / "workflows/config/lee2015.yaml").read_text())
    got = shared_packings(cfg, samples(cfg))
    # glass alone is one scene per seed in all three cases; everything else is its own
    for seed in (1, 2, 3):
        made = f"liggghts_R1_F1.00_N3000_s{seed}"
        for case in ("R1", "R4", "R0.25"):
            assert got[f"liggghts_{case}_F1.00_N3000_s{seed}"] == made
    shared = {k for k, v in got.items() if k != v}
    assert len(shared) == 6 and all("_F1.00_" in k for k in shared)
    # a case setting differs -> its own packing; another engine -> its own packing
    cfg["cases"]["R4"]["engine_options"] = {"max_steps": 123456}
    cfg["engines"] = ["liggghts", "yade"]
    got = shared_packings(cfg, samples(cfg))
    assert got["liggghts_R4_F1.00_N3000_s1"] == "liggghts_R4_F1.00_N3000_s1"
    assert got["liggghts_R0.25_F1.00_N3000_s1"] == "liggghts_R1_F1.00_N3000_s1"
    assert got["yade_R0.25_F1.00_N3000_s1"] == "yade_R1_F1.00_N3000_s1"
    # the plan: 56 samples, 50 packings and the networks of each
    r = snakemake("-n", "--configfile", str(ROOT / "workflows/config/lee2015.yaml"),
                  "--config", f"out={tmp_path}")
    assert r.returncode == 0, r.stdout + r.stderr
    counts = job_counts(r.stdout + r.stderr)
    assert (counts["dem"], counts["network"], counts["figure_sample"]) == (50, 50, 50)
    # a convergence study on a shared scene uses the maker's packing
    cfg = yaml.safe_load((ROOT / "workflows/config/lee2015.yaml").read_text())
    cfg["convergence"].update(case="R4", fraction=1.0, particles=[3000])
    path = tmp_path / "conv.yaml"
    path.write_text(yaml.safe_dump(cfg, sort_keys=False))
    r = snakemake("-n", "--configfile", str(path), "--config", f"out={tmp_path}")
    assert r.returncode == 0, r.stdout + r.stderr
    assert job_counts(r.stdout + r.stderr)["convergence"] == 1
    assert "runs/liggghts_R1_F1.00_N3000_s1/convergence.json" in r.stdout + r.stderr


def _tiny_config():
    """tests/workflow_tiny.yaml as the pipeline reads it (numbers coerced by the schema)."""
    from pyetc.yamlio import coerce_numbers, load_yaml

    cfg = yaml.safe_load((ROOT / "tests/workflow_tiny.yaml").read_text())
    with open(ROOT / "workflows/schemas/config.schema.yaml") as fh:
        coerce_numbers(cfg, load_yaml(fh))
    return cfg


def test_deck_inputs_track_what_a_newer_pyetc_may_change(monkeypatch):
    """The render rule's deck_inputs param: a driver's deck setting, a preset's value or
    a scene default changed by a newer pyetc changes it (so its decks are rendered and
    packed again); the engine timeout, the config's spelling and the other engine's
    settings do not."""
    import copy

    from pyetc import materials, scene as scene_module, sweep
    from pyetc.engines import liggghts, yade

    cfg = _tiny_config()
    first = {}
    for s in sweep.samples(cfg):
        first.setdefault(s.engine, s)
    lig, yad = first["liggghts"], first["yade"]

    def digests(c=cfg):
        return sweep.deck_inputs(c, lig), sweep.deck_inputs(c, yad)

    base = digests()
    other = copy.deepcopy(cfg)
    other["engine_options"] = {**cfg.get("engine_options", {}), "timeout": 5000}
    other["compression"] = {k: float(v) for k, v in cfg["compression"].items()}
    assert digests(other) == base
    with monkeypatch.context() as m:
        m.setitem(liggghts.DEFAULT_OPTIONS, "gain_per_step", 3.0e-5)
        got = digests()
        assert got[0] != base[0] and got[1] == base[1]
    with monkeypatch.context() as m:
        m.setitem(yade.DEFAULT_SERVO, "gain", 2.0)
        got = digests()
        assert got[0] == base[0] and got[1] != base[1]
    with monkeypatch.context() as m:
        m.setitem(materials.PRESETS["glass-bead"], "conductivity", 1.0)
        assert all(a != b for a, b in zip(digests(), base))
    with monkeypatch.context() as m:
        m.setitem(scene_module.DEFAULT_TIMESTEP_FACTOR, "liggghts", 0.6)
        got = digests()
        assert got[0] != base[0] and got[1] == base[1]
    assert digests() == base


def test_sample_ids_keep_the_fraction_and_never_collide():
    from pyetc.errors import ConfigError
    from pyetc.sweep import fraction_label, parse_sample_id, samples

    assert fraction_label(0.4) == "0.40" and fraction_label(0.0) == "0.00"
    assert fraction_label(0.125) == "0.125" and fraction_label(0.204) == "0.204"
    cfg = yaml.safe_load((ROOT / "tests/workflow_tiny.yaml").read_text())
    cfg.pop("convergence")
    cfg["fractions"] = [0.201, 0.204, 0.125]
    ids = [s.id for s in samples(cfg)]
    assert len(ids) == len(set(ids)) == 2 * 2 * 3
    assert {parse_sample_id(i).fraction for i in ids} == {0.201, 0.204, 0.125}
    cfg["fractions"] = [0.2000001, 0.2000002]
    with pytest.raises(ConfigError, match="share the id"):
        samples(cfg)


def test_convergence_samples_follow_the_configs_engine_and_seeds():
    from pyetc.sweep import convergence_samples

    cfg = yaml.safe_load((ROOT / "tests/workflow_tiny.yaml").read_text())
    cfg["seeds"] = [1, 2, 3]
    cfg["convergence"].update(particles=[300, 600])
    got = convergence_samples(cfg)
    assert {(s.engine, s.particles, s.seed) for s in got} == {("liggghts", 300, 1), ("liggghts", 600, 1)}
    cfg["convergence"]["seeds"] = [2, 3]
    assert len(convergence_samples(cfg)) == 4
    # the study's samples at another particle count are not the sweep's (the figures and
    # the fit take study "main" only); the one at the sweep's count is a sweep sample
    from pyetc.sweep import samples
    got = {s.id: s.study for s in samples(cfg)}
    assert got["liggghts_R1_F0.50_N600_s2"] == "convergence"
    assert got["liggghts_R1_F0.50_N300_s1"] == "main" and got["yade_R1_F0.50_N300_s2"] == "main"


def test_material_names_with_spaces_reach_pyetc_as_one_word(tmp_path):
    # --conductive soda glass: "unrecognized arguments: glass" in every network job
    import shlex

    cfg = yaml.safe_load((ROOT / "tests/workflow_tiny.yaml").read_text())
    cfg["materials"] = {"soda glass": cfg["materials"]["glass"], "rubber": cfg["materials"]["rubber"]}
    cfg["conductive"]["material"] = "soda glass"
    cfg["network"]["variants"]["adiabatic"] = {"conductivity": {"soda glass": 0.5}}
    cfg["network"]["params"] = {"epsilon": 0.5, "chi.soda glass-rubber": 0.6}
    cfg["fit"]["free"] = ["c", "f_soda glass_rubber"]
    cfg["out"] = str(tmp_path / "out")
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(cfg))
    r = snakemake("-n", "-p", "--configfile", str(path))
    assert r.returncode == 0, r.stdout + r.stderr
    text = r.stdout + r.stderr
    lines = [shlex.split(line) for line in text.splitlines()
             if " -m pyetc.cli etc " in line or " -m pyetc.cli fit " in line]
    assert lines
    for words in lines:
        assert words[words.index("--conductive") + 1] == "soda glass"
    etc = [w for w in lines if "etc" in w]
    assert any("soda glass=0.5" in w for w in etc)
    assert all("chi.soda glass-rubber=0.6" in w for w in etc if "yun-evans" in w)
    fit = [w for w in lines if "fit" in w]
    assert fit and fit[0][fit[0].index("--free") + 1] == "c,f_soda glass_rubber"


def test_epsilon_reaches_every_law_for_the_zone_coordination(tmp_path):
    # dropped for laws other than yun-evans, while pyetc etc's metrics zone reads it for
    # every law: the electrical sweep's z_zone columns used 0.5 whatever the config said
    import shlex

    cfg = yaml.safe_load((ROOT / "workflows/config/percolation.yaml").read_text())
    cfg["network"]["params"] = {"epsilon": 0.3}
    cfg["out"] = str(tmp_path / "out")
    path = tmp_path / "e.yaml"
    path.write_text(yaml.safe_dump(cfg))
    r = snakemake("-n", "-p", "--configfile", str(path))
    assert r.returncode == 0, r.stdout + r.stderr
    etc = [shlex.split(line) for line in (r.stdout + r.stderr).splitlines()
           if " -m pyetc.cli etc " in line]
    assert etc and all("--law" in w and w[w.index("--law") + 1] == "electrical" for w in etc)
    assert all("epsilon=0.3" in w for w in etc)


def test_network_commands_do_not_depend_on_how_the_config_spells_them(tmp_path):
    # band 1 and 1.0, fluid 0 and 0.0, params in another order: other params, so every
    # network was re-solved after a reformatting of the config
    cfg = yaml.safe_load((ROOT / "workflows/config/lee2015.yaml").read_text())
    cfg["out"] = str(tmp_path / "out")

    def commands(c, name):
        path = tmp_path / name
        path.write_text(yaml.safe_dump(c, sort_keys=False))
        r = snakemake("-n", "-p", "--configfile", str(path))
        assert r.returncode == 0, r.stdout + r.stderr
        return sorted(line for line in (r.stdout + r.stderr).splitlines()
                      if " -m pyetc.cli etc " in line or " -m pyetc.cli convergence " in line)

    before = commands(cfg, "a.yaml")
    net = cfg["network"]
    net["band"] = 1
    net["params"] = dict(reversed(list(net["params"].items())))
    net["variants"]["solid"]["fluid_conductivity"] = 0
    net["variants"]["adiabatic"]["conductivity"] = {"rubber": 0}
    assert commands(cfg, "b.yaml") == before and before


def test_a_sweep_sample_at_f_0_has_f_0():
    # the scene of rubber alone declared glass unused: its F was that of the best
    # conductor in use, rubber, 1.0 (in the packing's attributes and figure titles)
    from pyetc.scene import scene_from_dict
    from pyetc.sweep import Sample, scene_dict
    from pyetc.yamlio import load_yaml

    cfg = load_yaml((ROOT / "tests/workflow_tiny.yaml").read_text())
    for f in (0.0, 0.5, 1.0):
        s = scene_from_dict(scene_dict(cfg, Sample("liggghts", "R1", f, 300, 1)))
        assert s.conductive_fraction() == pytest.approx(f) and s.conductive == "glass"


def test_rows_files_that_name_no_sample_are_refused(tmp_path):
    # an empty file raised IndexError; a header alone ran the whole cross product
    from pyetc.errors import ConfigError
    from pyetc.sweep import samples

    cfg = yaml.safe_load((ROOT / "tests/workflow_tiny.yaml").read_text())
    cfg.pop("convergence")
    cfg["engines"] = ["liggghts"]       # rows without an engine take the one listed
    rows = tmp_path / "rows.csv"
    for text, needle in (("", "empty"), ("\n\n", "empty"), ("case,fraction\n", "no rows")):
        rows.write_text(text)
        with pytest.raises(ConfigError, match=needle):
            samples(dict(cfg, rows_file=str(rows)))
    # a byte-order mark before the header is not part of the first column's name
    rows.write_text("\ufeffcase,fraction\nR1,0.5\n", encoding="utf-8")
    assert [s.id for s in samples(dict(cfg, rows_file=str(rows)))] == ["liggghts_R1_F0.50_N300_s1"]
    # a misspelt column was ignored: "seeds" 2 and 3 became one sample at seed 1
    rows.write_text("case,fraction,seeds\nR1,0.5,2\nR1,0.5,3\n")
    with pytest.raises(ConfigError, match=r"field 'rows_file'.*rows.csv: unknown column 'seeds'"):
        samples(dict(cfg, rows_file=str(rows)))
    rows.write_text("case,fraction,seed,\nR1,0.5,2,\nR1,0.5,3,\n")    # a trailing comma
    assert [s.seed for s in samples(dict(cfg, rows_file=str(rows)))] == [2, 3]
    rows.write_text("case,fraction,seed\nR1,0.5,2\nR1,0.5,2\n")
    with pytest.raises(ConfigError, match=r"field 'rows_file \S*rows.csv line 3'.*same sample "
                                          r"as rows_file \S*rows.csv line 2"):
        samples(dict(cfg, rows_file=str(rows)))
