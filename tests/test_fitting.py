"""Least-squares fits recover known parameters; errors are clear."""

import csv

import numpy as np
import pytest

from pyetc import fitting
from pyetc.errors import ConfigError, FitError


def test_least_squares_linear_recovers_and_stderr():
    rng = np.random.default_rng(0)
    x = np.linspace(0, 1, 200)
    y = 2.0 + 3.0 * x + rng.normal(0, 0.05, x.size)
    res = fitting.least_squares_fit(lambda p: p[0] + p[1] * x, [1.0, 1.0], y, names=["a", "b"])
    X = np.column_stack([np.ones_like(x), x])
    beta, rss, *_ = np.linalg.lstsq(X, y, rcond=None)
    cov = np.linalg.inv(X.T @ X) * rss[0] / (x.size - 2)
    assert res.params["a"] == pytest.approx(beta[0], rel=1e-6)
    assert res.params["b"] == pytest.approx(beta[1], rel=1e-6)
    assert res.stderr["b"] == pytest.approx(np.sqrt(cov[1, 1]), rel=1e-4)
    assert abs(res.params["b"] - 3.0) < 4 * res.stderr["b"]
    assert 0.99 < res.r2 < 1
    assert res.flagged.sum() <= 2


def synthetic_rows(rng, truth, noise=0.01):
    rows = []
    for i in range(40):
        cf = rng.uniform(0.2, 1.0)
        sr = rng.choice([0.25, 1.0, 4.0])
        row = {"packing": f"p{i}", "k_glass": 1.124, "k_rubber": 0.25,
               "conductive_fraction": cf, "size_ratio": sr,
               "porosity": rng.uniform(0.36, 0.42), "strain": rng.uniform(1e-5, 1e-3),
               "z_glass_glass": rng.uniform(2, 5), "z_glass_rubber": rng.uniform(0.5, 2),
               "z_rubber_rubber": rng.uniform(1, 4)}
        rows.append(row)
    k = fitting.predict_table(rows, "parallel-column", truth)
    for row, kk in zip(rows, k):
        row["k_eff"] = kk * (1 + noise * rng.normal())
    return rows


def write_csv(path, rows, fieldnames=None):
    """Rows as a results CSV (the columns of the first row unless given)."""
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=fieldnames or list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    return path


def test_parallel_column_fit_recovers_pair_factors():
    rng = np.random.default_rng(1)
    truth = {"c": 1.7, "f_glass_rubber": 0.6}
    rows = synthetic_rows(rng, truth)
    res = fitting.fit_table(rows, "parallel-column", ["c", "f_glass_rubber"])
    for nm, v in truth.items():
        assert abs(res.params[nm] - v) < 4 * res.stderr[nm]
        assert res.params[nm] == pytest.approx(v, rel=0.1)
    assert res.r2 > 0.99
    assert not res.flagged.any() or res.flagged.sum() <= 1


def test_a_parameter_pushed_onto_its_bound_is_reported_as_such():
    # the data have no glass-rubber conduction at all and 0.8 x the rest: f_glass_rubber
    # ends on its lower bound; it was reported as 1.07e-9 +/- 0.016, like an estimate
    rng = np.random.default_rng(3)
    rows = []
    for i in range(30):
        rows.append({"packing": f"p{i}", "k_glass": 1.124, "k_rubber": 0.25,
                     "conductive_fraction": rng.uniform(0.2, 0.9), "size_ratio": 1.0,
                     "porosity": 0.4, "strain": rng.uniform(1e-5, 1e-3),
                     "z_glass_glass": rng.uniform(2, 5), "z_glass_rubber": rng.uniform(0.5, 2),
                     "z_rubber_rubber": rng.uniform(1, 4)})
    k = fitting.predict_table(rows, "parallel-column", {"f_glass_rubber": 1e-12})
    for row, kk in zip(rows, k):
        row["k_eff"] = kk * 0.8 * (1 + 0.01 * rng.normal())
    res = fitting.fit_table(rows, "parallel-column", ["c", "f_glass_rubber"])
    assert res.at_bound == {"f_glass_rubber": ("lower", 1e-9)}
    assert np.isnan(res.stderr["f_glass_rubber"]) and "on a bound" in res.message
    # c is still estimated, with the bound parameter held where it ended
    assert np.isfinite(res.stderr["c"]) and 0 < res.stderr["c"] < 0.05 * res.params["c"]
    assert res.to_dict()["at_bound"] == {"f_glass_rubber": {"side": "lower", "bound": 1e-9}}
    # ... exactly as when it is held there: it spends no degree of freedom (dof n - 2 made
    # c's error sqrt(29/28) too large)
    held = fitting.fit_table(rows, "parallel-column", ["c"], fixed={"f_glass_rubber": 1e-9})
    assert res.dof == held.dof == 29
    assert res.stderr["c"] == pytest.approx(held.stderr["c"], rel=1e-4)
    # a fit inside its range has no such entry
    assert fitting.fit_table(synthetic_rows(rng, {"c": 1.0}), "parallel-column", ["c"]).at_bound == {}
    # the only free parameter on its bound: spheres (sphericity 1) under a network below
    # Hamilton-Crosser's value for them; reported, not refused
    hc = [{"packing": f"q{i}", "k_glass": 1.1, "k_fluid": 0.026, "porosity": e,
           "conductive_fraction": 1.0}
          for i, e in enumerate(np.linspace(0.3, 0.5, 12))]
    k = fitting.predict_table(hc, "hamilton-crosser", {"sphericity": 1.0})
    for row, kk in zip(hc, k):
        row["k_eff"] = 0.97 * kk
    res = fitting.fit_table(hc, "hamilton-crosser", ["sphericity"])
    assert res.at_bound == {"sphericity": ("upper", 1.0)} and np.isnan(res.stderr["sphericity"])


def test_outlier_is_flagged():
    rng = np.random.default_rng(2)
    rows = synthetic_rows(rng, {"c": 1.0}, noise=0.005)
    rows[7]["k_eff"] *= 1.5
    res = fitting.fit_table(rows, "parallel-column", ["c"])
    assert res.flagged[7]
    assert res.flagged.sum() == 1
    d = res.to_dict()
    assert d["points"][7]["flagged"] and d["points"][7]["label"] == "p7"


def test_degenerate_parameters_raise():
    rng = np.random.default_rng(3)
    rows = synthetic_rows(rng, {"c": 1.0})
    # c and z_scale can never be told apart: a bad request (it was a failed fit, which
    # --record-failure would have recorded as a data problem)
    with pytest.raises(ConfigError, match="cannot both be fitted"):
        fitting.fit_table(rows, "parallel-column", ["c", "z_scale"])
    # c and every pair factor: these data cannot separate them (names as plain text,
    # not np.str_('c'))
    with pytest.raises(FitError, match=r"identifiable") as err:
        fitting.fit_table(rows, "parallel-column",
                          ["c", "f_glass_glass", "f_glass_rubber", "f_rubber_rubber"])
    assert "np.str_" not in str(err.value) and "'c'" in str(err.value)
    with pytest.raises(FitError, match="cannot determine"):
        fitting.fit_table(rows[:1], "parallel-column", ["c"])
    with pytest.raises(ConfigError, match="f_glass_sand"):
        fitting.fit_table(rows, "parallel-column", ["f_glass_sand"])
    # a negative k_eff is a damaged table (it was skipped as "no spanning cluster")
    bad = [dict(r) for r in rows]
    bad[3]["k_eff"] = -0.01
    with pytest.raises(ConfigError, match=r"row 4 \(p3\): k_eff"):
        fitting.fit_table(bad, "parallel-column", ["c"])
    with pytest.raises(ConfigError, match="no parameter"):
        fitting.fit_table(rows, "parallel-column", ["chi"])


def test_csv_roundtrip_and_missing_column(tmp_path):
    rng = np.random.default_rng(4)
    rows = synthetic_rows(rng, {"c": 2.0})
    f = tmp_path / "results.csv"
    write_csv(f, rows)
    back = fitting.read_results_csv(f)
    res = fitting.fit_table(back, "parallel-column", ["c"], contact="lens")
    assert res.params["c"] == pytest.approx(2.0, rel=0.05)
    for r in back:
        del r["strain"]
    with pytest.raises(ConfigError, match="strain"):
        fitting.fit_table(back, "parallel-column", ["c"])


def test_hamilton_crosser_fit_recovers_sphericity():
    rng = np.random.default_rng(5)
    rows = [{"k_glass": 1.124, "k_fluid": 0.026, "porosity": e, "k_eff": 0.0}
            for e in rng.uniform(0.3, 0.6, 30)]
    k = fitting.predict_table(rows, "hamilton-crosser", {"sphericity": 0.7})
    for r, kk in zip(rows, k):
        r["k_eff"] = kk * (1 + 0.002 * rng.normal())
    res = fitting.fit_table(rows, "hamilton-crosser", ["sphericity"], initial={"sphericity": 0.9})
    assert res.params["sphericity"] == pytest.approx(0.7, rel=0.03)


def test_pipeline_like_table():
    """Extra k_ result columns, an absent material with NaN radius, a k_eff = 0 row."""
    rng = np.random.default_rng(6)
    rows = synthetic_rows(rng, {"c": 1.5})
    for r in rows:
        r["x_glass"] = 0.5
        r["x_rubber"] = 0.5
        r["r_glass"] = 1e-4
        r["r_rubber"] = 1e-4 * r["size_ratio"]
    k = fitting.predict_table(rows, "parallel-column", {"c": 1.5})
    for r, kk in zip(rows, k):
        r["k_eff"] = kk
        r["k_planes"] = kk
        r["k_eff_bob"] = 2 * kk
    pure = dict(rows[0], x_glass=1.0, x_rubber=0.0, r_rubber=float("nan"),
                z_glass_rubber=float("nan"), z_rubber_rubber=float("nan"), packing="pure")
    pure["k_eff"] = fitting.predict_table([pure], "parallel-column", {"c": 1.5})[0]
    rows.append(pure)
    rows.append(dict(rows[1], k_eff=0.0, packing="dead"))
    rows.append(dict(rows[2], k_eff=float("nan"), packing="failed"))
    assert fitting.material_names(rows[0]) == ["glass", "rubber"]
    res = fitting.fit_table(rows, "parallel-column", ["c"])
    assert res.params["c"] == pytest.approx(1.5, rel=1e-6)
    assert [lab for lab, _ in res.skipped] == ["dead", "failed"]
    assert "pure" in res.labels


def test_tables_keep_identifiers_as_text_and_units_per_row(tmp_path):
    import h5py

    from pyetc.aggregate import read_table, write_table

    # identifiers that look like numbers: a 16-digit template hash became 1.23e15,
    # "12e4567890123456" inf, and engine version 2.10 became 2.1
    rows = [{"sample": "a", "template_hash": "1234567890123456", "engine_version": "2.10",
             "law": "electrical", "units": "S/m", "k_eff": 0.5, "case": "1"},
            {"sample": "b", "template_hash": "12e4567890123456", "engine_version": "2.10",
             "law": "bob", "units": "W/(m K)", "k_eff": 0.25, "case": "1"}]
    write_table(rows, tmp_path / "t.csv", tmp_path / "t.h5")
    for back in (read_table(tmp_path / "t.csv"), fitting.read_results_csv(tmp_path / "t.csv")):
        assert [r["template_hash"] for r in back] == ["1234567890123456", "12e4567890123456"]
        assert back[0]["engine_version"] == "2.10" and back[0]["case"] == "1"
        assert back[1]["k_eff"] == 0.25
    # one HDF5 attribute cannot hold two units: it says they differ per row
    with h5py.File(tmp_path / "t.h5") as f:
        assert f["table"]["k_eff"].attrs["units"] == "per row: S/m, W/(m K)"


def test_row_inputs_are_checked_row_by_row():
    rng = np.random.default_rng(4)
    rows = synthetic_rows(rng, {"c": 1.0})
    # shares of the solid volume that do not add up: refused (were renormalised)
    bad = [dict(r) for r in rows]
    bad[2].update({"v_glass": 0.3, "v_rubber": 0.3})
    with pytest.raises(ConfigError, match="row 3"):
        fitting.fit_table(bad, "parallel-column", ["c"])
    # a NaN solid fraction beside a valid porosity: the porosity is used
    nan_phi = [dict(r, solid_fraction=float("nan")) for r in rows]
    ref = fitting.predict_table(rows, "parallel-column", {"c": 1.0})
    assert fitting.predict_table(nan_phi, "parallel-column", {"c": 1.0}) == pytest.approx(ref)
    # a model error names the row it came from (a negative strain is now the table's
    # error, below; a porosity of 0 is outside Zehner-Schlunder's domain)
    from pyetc.errors import ModelError

    neg = [dict(r, k_fluid=0.026) for r in rows]
    neg[5]["porosity"] = 0.0
    with pytest.raises(ModelError, match=r"row 6 \(p5\)"):
        fitting.predict_table(neg, "zehner-schlunder")


def test_a_packing_is_one_point_and_rows_can_be_selected(tmp_path, capsys):
    """A sweep shares one packing between samples (glass alone in every case) and adds a
    convergence study's samples: the fit counted the shared packing once per sample
    and fitted the study's rows too, so its standard errors were too small."""
    from pyetc.cli import main

    rng = np.random.default_rng(7)
    rows = synthetic_rows(rng, {"c": 1.0}, noise=0.02)
    for r in rows:
        r["study"] = "main"
    once = fitting.fit_table(rows, "parallel-column", ["c"])
    # the first row again under two other samples, and three rows of another study
    extra = [dict(rows[0], sample=f"s{k}") for k in range(2)]
    study = [dict(r, packing=f"conv{k}", study="convergence", k_eff=3 * r["k_eff"])
             for k, r in enumerate(rows[:3])]
    both = fitting.fit_table(rows + extra, "parallel-column", ["c"])
    assert both.params == once.params and both.stderr == once.stderr and both.dof == once.dof
    assert [why for _, why in both.skipped] == ["the packing of an earlier row"] * 2
    # one packing with two different results is a damaged table
    with pytest.raises(ConfigError, match="row 1 with another k_eff"):
        fitting.fit_table(rows + [dict(rows[0], k_eff=2 * rows[0]["k_eff"])], "parallel-column", ["c"])
    path = tmp_path / "t.csv"
    write_csv(path, rows + extra + study, list(rows[0]) + ["sample"])
    out = tmp_path / "fit.json"
    assert main(["fit", str(path), "--where", "study=main", "-o", str(out)]) == 0
    import json
    got = json.loads(out.read_text())
    assert got["params"]["c"] == pytest.approx(once.params["c"], rel=1e-6)
    assert len(got["points"]) == len(rows) and got["settings"]["where"] == ["study=main"]
    assert main(["fit", str(path), "-o", str(out)]) == 0          # all studies: moved
    assert len(json.loads(out.read_text())["points"]) == len(rows) + 3
    capsys.readouterr()
    for where, needle in (("studies=main", "no such column"), ("study=other", "no row"),
                          ("study", "COLUMN=VALUE")):
        assert main(["fit", str(path), "--where", where]) == 2
        assert needle in capsys.readouterr().err


def test_data_that_cannot_be_fitted_are_recorded_when_asked(tmp_path, capsys):
    """One usable row (the others below the percolation threshold, k_eff = 0) cannot
    determine c: the pipeline's fit failed and took every figure with it.  With
    --record-failure the output says why and the command succeeds."""
    import json

    from pyetc.cli import main
    from pyetc.plotting import fit_panel

    rows = synthetic_rows(np.random.default_rng(8), {"c": 1.0})[:3]
    for r in rows[1:]:
        r["k_eff"] = 0.0
    path = tmp_path / "t.csv"
    write_csv(path, rows)
    out = tmp_path / "fit.json"
    assert main(["fit", str(path), "-o", str(out)]) == 6 and not out.exists()
    assert main(["fit", str(path), "--record-failure", "-o", str(out)]) == 0
    got = json.loads(out.read_text())
    assert got["status"] == "failed" and "1 data points cannot determine 1" in got["error"]
    assert got["settings"]["free"] == ["c"]
    assert "the fit failed" in capsys.readouterr().err
    fit_panel(out, tmp_path / "fit.png")
    assert (tmp_path / "fit.png").stat().st_size > 0
    # a bad request is still an error (--free , was recorded as a failed fit)
    assert main(["fit", str(path), "--record-failure", "--free", "zz", "-o", str(out)]) == 2
    assert main(["fit", str(path), "--record-failure", "--free", ",", "-o", str(out)]) == 2
    # and a fit that works says so
    rows[1]["k_eff"] = rows[2]["k_eff"] = rows[0]["k_eff"]
    write_csv(path, rows)
    assert main(["fit", str(path), "--record-failure", "-o", str(out)]) == 0
    assert json.loads(out.read_text())["status"] == "ok"


def test_messages_name_the_row_of_the_file_after_skipped_rows(tmp_path, capsys):
    """A row without k_eff is skipped; the rows after it were renumbered, so a bad
    strain in data row 3 (p3) was reported as 'row 2'."""
    from pyetc.cli import main

    rows = [{"packing": f"p{n}", "k_glass": 1.0, "porosity": 0.4, "strain": 1e-4 * n, "z": 5,
             "k_eff": 0.01 + 0.003 * n} for n in range(1, 6)]
    rows[0]["k_eff"] = ""
    rows[2]["strain"] = "abc"
    path = write_csv(tmp_path / "t.csv", rows)
    assert main(["fit", str(path), "--free", "c"]) == 2
    err = capsys.readouterr().err
    assert "field 'row 3 (p3): strain'" in err and "'abc'" in err and str(path) in err
    # a table without packing names: the number alone, and skipped and fitted points
    # are labelled by their row numbers (they were their places among the kept rows)
    bare = [{k: v for k, v in r.items() if k != "packing"} for r in rows]
    with pytest.raises(ConfigError, match=r"'row 3: strain'"):
        fitting.fit_table(bare, "parallel-column", ["c"])
    bare[2]["strain"] = 3e-4
    res = fitting.fit_table(bare, "parallel-column", ["c"])
    assert res.labels == ["row 2", "row 3", "row 4", "row 5"]
    assert [lab for lab, _ in res.skipped] == ["row 1"]
    # rows picked from a file (--where) keep their numbers in it
    rows[2]["strain"] = 3e-4
    rows[4]["strain"] = "xyz"
    for r, study in zip(rows, ["a", "b", "a", "b", "a"]):
        r["study"] = study
    write_csv(path, rows)
    assert main(["fit", str(path), "--free", "c", "--where", "study=a"]) == 2
    assert "row 5 (p5): strain" in capsys.readouterr().err
    with pytest.raises(ConfigError, match=r"row 5 \(p5\): strain"):
        fitting.predict_table([rows[0], rows[4]], "parallel-column", row_numbers=[1, 5])


@pytest.mark.parametrize("column, value, field", [
    ("strain", -1e-4, "row 6 (p5): strain"),
    ("k_rubber", -0.25, "row 6 (p5): k_rubber"),
    ("z", -5.0, "row 6 (p5): z"),
    ("x_glass", 0.6, "row 6 (p5): x_glass, x_rubber"),         # with x_rubber 0.5: sum 1.1
    ("x_glass", 1.5, "row 6 (p5): x_glass"),
    ("k_eff_err", 0.0, "row 6 (p5): k_eff_err"),
    ("k_fluid", -0.026, "row 6 (p5): k_fluid"),
])
def test_a_damaged_table_is_refused_not_recorded_as_a_failed_fit(tmp_path, capsys, column,
                                                                 value, field):
    """A negative strain, fractions summing to 1.1 or a zero standard error came from the
    model during the fit as a FitError, which --record-failure wrote as 'status: failed'
    with exit 0; the k_eff_err message named neither row nor value."""
    from pyetc.cli import main

    rows = synthetic_rows(np.random.default_rng(9), {"c": 1.0})[:12]
    for r in rows:
        r["k_eff_err"] = 1e-3
        if column == "z":
            for k in ("z_glass_glass", "z_glass_rubber", "z_rubber_rubber"):
                del r[k]
            r["z"] = 5.0
        if column.startswith("x_"):
            r["x_glass"] = r["x_rubber"] = 0.5
            r["r_glass"], r["r_rubber"] = 1.0, r["size_ratio"]
        if column == "k_fluid":
            r["k_fluid"] = 0.026
    rows[5][column] = value
    path = write_csv(tmp_path / "t.csv", rows)
    out = tmp_path / "fit.json"
    model = ["--model", "zehner-schlunder", "--free", "shape_factor"] if column == "k_fluid" \
        else []
    assert main(["fit", str(path), *model, "--record-failure", "-o", str(out)]) == 2
    assert not out.exists()
    err = capsys.readouterr().err
    assert str(path) in err and f"field '{field}'" in err and repr(value) in err
    # predict_table refuses it the same way
    if column == "strain":
        with pytest.raises(ConfigError, match="cannot be negative"):
            fitting.predict_table(rows, "parallel-column")


def test_a_failed_fit_names_its_table(tmp_path, capsys):
    from pyetc.cli import main

    rows = synthetic_rows(np.random.default_rng(8), {"c": 1.0})[:1]
    path = write_csv(tmp_path / "t.csv", rows)
    assert main(["fit", str(path)]) == 6
    assert f"{path}: 1 data points cannot determine 1" in capsys.readouterr().err


def test_a_variant_target_is_weighted_by_its_own_errors(tmp_path):
    """--target k_eff_solid was weighted by k_eff_err, the main network's errors: with
    those 1e-6 of k_eff_solid the standard error came out 6e4 x too small and every
    point was flagged."""
    import json

    from pyetc.cli import main

    rows = synthetic_rows(np.random.default_rng(10), {"c": 1.0}, noise=0.02)[:15]
    solid = fitting.predict_table(rows, "parallel-column", {"c": 3.0})
    rng = np.random.default_rng(11)
    for r, k in zip(rows, solid):
        r["k_eff_err"] = 1e-6 * r["k_eff"]
        r["k_eff_solid"] = k * (1 + 0.02 * rng.normal())
        r["k_planes"] = r["k_eff"]
    path, out = tmp_path / "t.csv", tmp_path / "fit.json"

    def fit(table, target):
        write_csv(path, table)
        assert main(["fit", str(path), "--target", target, "-o", str(out)]) == 0
        return json.loads(out.read_text())

    # without an error column of its own the variant is fitted with relative residuals,
    # as a table without any k_eff_err
    got = fit(rows, "k_eff_solid")
    ref = fit([{k: v for k, v in r.items() if k != "k_eff_err"} for r in rows], "k_eff_solid")
    assert got["params"] == ref["params"] and got["stderr"] == ref["stderr"]
    assert got["stderr"]["c"] > 0.005 * got["params"]["c"]
    assert not any(p["flagged"] for p in got["points"])
    # k_planes is not k_eff either
    planes = fit(rows, "k_planes")
    assert planes["stderr"] == fit([{k: v for k, v in r.items() if k != "k_eff_err"}
                                    for r in rows], "k_planes")["stderr"]
    # with k_eff_err_solid those errors weight the fit (absolute)
    for r in rows:
        r["k_eff_err_solid"] = 0.02 * r["k_eff_solid"]
    own = fit(rows, "k_eff_solid")
    for p, r in zip(own["points"], rows):
        assert p["standardized"] == pytest.approx(p["residual"] / r["k_eff_err_solid"])


def relabelled_packings():
    """The tests/data packings with their particles split at random into glass and
    rubber: two-material packings whose Z_ab come from pyetc.metrics."""
    import dataclasses
    from pathlib import Path

    from pyetc.packing import read_packing

    data = Path(__file__).parent / "data"
    for path in (data / "fem" / "rubber40.h5", data / "packings" / "mono-glass-liggghts.h5"):
        p = read_packing(path)
        for seed in range(3):
            rng = np.random.default_rng(seed)
            mat = (rng.random(p.n_particles) < rng.uniform(0.2, 0.8)).astype(np.int32)
            props = dict(p.materials[0][1])
            yield f"{path.stem}-{seed}", dataclasses.replace(
                p, material=mat, materials=[("glass", dict(props, conductivity=1.124)),
                                            ("rubber", dict(props, conductivity=0.25))])


def test_transposed_pair_coordinations_must_agree(tmp_path):
    """z_rubber_glass of 40 beside z_glass_rubber 2 at x 0.5/0.5 was taken as it came
    (x_a Z_ab = x_b Z_ba, eq. 21, was used only to fill a missing entry)."""
    from pyetc.aggregate import write_table
    from pyetc.metrics import packing_metrics

    rows = []
    for name, p in relabelled_packings():
        m = packing_metrics(p)
        cnt = np.bincount(p.material, minlength=2)
        row = {"packing": name, "k_glass": 1.124, "k_rubber": 0.25,
               "x_glass": cnt[0] / cnt.sum(), "x_rubber": cnt[1] / cnt.sum(),
               "r_glass": p.radii[p.material == 0].mean(),
               "r_rubber": p.radii[p.material == 1].mean(),
               "porosity": m["porosity"], "strain": 1e-4}
        row.update({f"z_{a}_{b}": m[f"Z_{a}_{b}"] for a in ("glass", "rubber")
                    for b in ("glass", "rubber")})
        rows.append(row)
    # the table as the pipeline writes it passes, and so does one printed to 5 digits
    write_table(rows, tmp_path / "t.csv")
    back = fitting.read_results_csv(tmp_path / "t.csv")
    assert np.all(fitting.predict_table(back, "parallel-column") > 0)
    short = [{k: float(f"{v:.5g}") if isinstance(v, float) else v for k, v in r.items()}
             for r in back]
    assert np.all(fitting.predict_table(short, "parallel-column") > 0)
    # a transposed entry 1 % off: refused, naming the row, both columns and values
    bad = [dict(r) for r in back]
    bad[3]["z_rubber_glass"] *= 1.01
    with pytest.raises(ConfigError, match=r"row 4 \(mono-glass-liggghts-0\): z_glass_rubber, "
                                          r"z_rubber_glass'.*eq. 21") as err:
        fitting.predict_table(bad, "parallel-column")
    assert repr(bad[3]["z_rubber_glass"]) in str(err.value)
    for r, k in zip(back, fitting.predict_table(back, "parallel-column")):
        r["k_eff"] = k
    bad = [dict(r) for r in back]
    bad[1].update(x_glass=0.5, x_rubber=0.5, z_glass_rubber=2.0, z_rubber_glass=40.0)
    with pytest.raises(ConfigError, match=r"row 2 .*\(got \[2.0, 40.0\]\)"):
        fitting.fit_table(bad, "parallel-column", ["c"])
    # one entry given: the other is filled from it, as before
    one = [dict(r, z_rubber_glass="") for r in back]
    assert fitting.predict_table(one, "parallel-column") == pytest.approx(
        fitting.predict_table(back, "parallel-column"), rel=1e-12)
    # volume fractions instead of x: x is estimated from v and the mean radii, off by
    # <r^3>/<r>^3 for these polydisperse materials, and measured Z pairs were refused;
    # they are made to agree by their mean, which the model's symmetric pair sums keep
    # (the prediction is that of the table with one entry and that x)
    vtab = [{k: v for k, v in dict(r, v_glass=r["x_glass"] * r["r_glass"] ** 3 / (
        r["x_glass"] * r["r_glass"] ** 3 + r["x_rubber"] * r["r_rubber"] ** 3)).items()
        if k not in ("x_glass", "x_rubber")} for r in back]
    for r in vtab:
        r["v_rubber"] = 1.0 - r["v_glass"]
    skewed = [dict(r, z_rubber_glass=r["z_rubber_glass"] * 1.02) for r in vtab]
    assert np.all(fitting.predict_table(skewed, "parallel-column") > 0)


def test_starting_values_only_for_free_parameters(tmp_path, capsys):
    """--initial bogus=3 and --initial f_glass_rubber=0.5 beside --free c were ignored:
    the fit ran from the defaults as if they had been used."""
    from pyetc.cli import main

    rows = synthetic_rows(np.random.default_rng(12), {"c": 1.0})
    path = write_csv(tmp_path / "t.csv", rows)
    for item, needle in (("bogus=3", "no parameter of that name"),
                         ("f_glass_rubber=0.5", "not free"),
                         ("f_glass_sand=0.5", "no material pair")):
        assert main(["fit", str(path), "--free", "c", "--initial", item]) == 2
        err = capsys.readouterr().err
        assert needle in err and "field 'initial'" in err and repr(item.split("=")[0]) in err
    with pytest.raises(ConfigError, match="not free"):
        fitting.fit_table(rows, "parallel-column", ["c"], fixed={"f_glass_rubber": 0.5},
                          initial={"f_glass_rubber": 0.6})
    # a free parameter's starting value is used
    assert main(["fit", str(path), "--free", "c,f_glass_rubber", "--initial",
                 "f_glass_rubber=0.5"]) == 0


def test_tables_the_fit_would_misread_are_refused(tmp_path):
    # each was accepted: the last of two k_eff columns fitted unseen; no k_eff column
    # recorded as a failed fit; an infinite k_eff skipped as missing; a partly filled
    # k_eff_err dropped with its negative value unchecked
    rng = np.random.default_rng(5)
    rows = synthetic_rows(rng, {"c": 1.2})[:6]
    path = tmp_path / "dup.csv"
    names = list(rows[0])
    with open(path, "w", newline="") as fh:
        fh.write(",".join(names + ["k_eff"]) + "\n")
        for r in rows:
            fh.write(",".join(str(r[n]) for n in names) + ",0.5\n")
    with pytest.raises(ConfigError, match="names a column twice") as err:
        fitting.read_results_csv(path)
    assert "k_eff" in str(err.value) and str(path) in str(err.value)
    with pytest.raises(ConfigError, match="no k_eff column"):
        fitting.fit_table([{k: v for k, v in r.items() if k != "k_eff"} for r in rows],
                          "parallel-column", ["c"])
    bad = [dict(r) for r in rows]
    bad[2]["k_eff"] = float("inf")
    with pytest.raises(ConfigError, match="row 3 .*k_eff"):
        fitting.fit_table(bad, "parallel-column", ["c"])
    part = [dict(r, k_eff_err=0.001) for r in rows]
    part[0]["k_eff_err"] = -0.001
    part[1]["k_eff_err"] = ""
    with pytest.raises(ConfigError, match="row 2 .*k_eff_err"):
        fitting.fit_table(part, "parallel-column", ["c"])


def test_rows_without_a_label_or_an_absent_radius_are_fitted(tmp_path):
    # an empty pandas label (NaN) made rows "one packing"; an empty r_<m> of a material
    # absent from its packing was refused although the docs allow it
    pd = pytest.importorskip("pandas")
    rng = np.random.default_rng(6)
    rows = synthetic_rows(rng, {"c": 1.2})[:6]
    df = pd.DataFrame(rows)
    df.loc[[1, 2], "packing"] = None
    res = fitting.fit_table(df, "parallel-column", ["c"])
    assert len(res.observed) == 6 and not res.skipped
    table = [{"packing": f"p{i}", "k_glass": 1.124, "k_rubber": 0.25, "r_glass": 1.3e-4,
              "r_rubber": 1.4e-4, "x_glass": x, "x_rubber": 1 - x, "porosity": 0.4,
              "strain": 3e-4, "z": 4.5, "k_eff": 0.02 + 0.05 * x}
             for i, x in enumerate((0.3, 0.6, 1.0))]
    table[2]["r_rubber"] = ""
    path = write_csv(tmp_path / "absent.csv", table)
    res = fitting.fit_table(fitting.read_results_csv(path), "parallel-column", ["c"])
    assert len(res.observed) == 3


def test_a_pair_factor_is_named_once():
    # f_glass_rubber and f_rubber_glass are one factor: both were accepted, one value
    # overwriting the other while the printout called it fixed
    rows = synthetic_rows(np.random.default_rng(7), {"c": 1.2})
    for free, fixed in ((["c", "f_glass_rubber"], {"f_rubber_glass": 0.5}),
                        (["c"], {"f_glass_rubber": 0.5, "f_rubber_glass": 2.0}),
                        (["f_glass_rubber", "f_rubber_glass"], {})):
        with pytest.raises(ConfigError, match="one pair factor"):
            fitting.fit_table(rows, "parallel-column", free, fixed=fixed)
    res = fitting.fit_table(rows, "parallel-column", ["c"], fixed={"f_rubber_glass": 1.0})
    assert res.params["c"] == pytest.approx(1.2, rel=0.05)


def test_row_errors_name_the_column():
    # "radii must be > 0", "volume fractions must lie in [0, 1]" and "coordination must be
    # >= 0" named the row only, with the whole vector or matrix as the value
    rows = synthetic_rows(np.random.default_rng(8), {"c": 1.0})
    for change, column, value in (({"size_ratio": -4.0}, "size_ratio", "-4.0"),
                                  ({"conductive_fraction": 1.5}, "conductive_fraction", "1.5"),
                                  ({"z_glass_rubber": -1.0}, "z_", "-")):
        bad = [dict(r) for r in rows]
        bad[3].update(change)
        with pytest.raises(ConfigError) as err:
            fitting.fit_table(bad, "parallel-column", ["c"])
        assert f"row 4 (p3): {column}" in str(err.value) and value in str(err.value), err.value
    bad = [dict(r, r_glass=1e-4, r_rubber=1e-4) for r in rows]
    bad[0]["r_rubber"] = -1e-4
    with pytest.raises(ConfigError, match=r"row 1 \(p0\): r_rubber.*-0.0001"):
        fitting.fit_table(bad, "parallel-column", ["c"])


def test_radius_cells_and_error_cells_are_read_as_given():
    # an empty x_<m> cell made a present material "absent", and its empty radius became
    # 1 m; names differing by spaces got past the duplicate check; a NaN k_eff_err counted
    # as given on a k_eff = 0 row
    rows = synthetic_rows(np.random.default_rng(9), {"c": 1.3})[:8]
    for r in rows:
        r.update({"r_glass": 1.3e-4, "r_rubber": 1.3e-4 * r["size_ratio"], "x_glass": "",
                  "x_rubber": "", "v_glass": r["conductive_fraction"],
                  "v_rubber": 1 - r["conductive_fraction"]})
    ref = fitting.fit_table(rows, "parallel-column", ["c"])
    rows[1]["r_rubber"] = ""                # falls back on the size ratio, as before
    res = fitting.fit_table(rows, "parallel-column", ["c"])
    assert res.params["c"] == pytest.approx(ref.params["c"], rel=1e-6)
    assert res.predicted[1] == pytest.approx(ref.predicted[1], rel=1e-9)
    nan_err = [dict(r, k_eff_err=float("nan")) for r in rows]
    nan_err[0]["k_eff"] = 0.0
    res = fitting.fit_table(nan_err, "parallel-column", ["c"])   # skipped, as with "" cells
    assert len(res.observed) == len(rows) - 1


def test_header_names_that_differ_by_spaces_are_one_name(tmp_path):
    path = tmp_path / "t.csv"
    path.write_text("packing,k_eff, k_eff,\np0,0.1,0.2,\n")
    with pytest.raises(ConfigError, match="names a column twice"):
        fitting.read_results_csv(path)
