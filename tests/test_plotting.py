"""Report figures plot the right columns with the table's units."""

import json

import numpy as np
import pytest

from pyetc import plotting


@pytest.fixture
def figures(monkeypatch):
    """The figures the plotting functions make, kept open for inspection."""
    made = []

    def keep(fig, path):
        made.append(fig)
        fig.savefig(path, format="png")

    monkeypatch.setattr(plotting, "_save", keep)
    yield made
    for fig in made:
        plotting.plt.close(fig)


def _rows(units="W/(m K)", glass="glass", seeds=(1, 2)):
    rows = []
    for f in (0.2, 0.6, 1.0):
        for s in seeds:
            k = 0.1 + f + 0.01 * s
            rows.append({"sample": f"R1_F{f}_s{s}", "case": "R1", "engine": "liggghts",
                         "F_nominal": f, "size_ratio": 1.0, "k_eff": k, "units": units,
                         "k_eff_adiabatic": 0.5 * k, "units_adiabatic": units,
                         f"k_{glass}": 1.1, "k_rubber": 0.25,
                         f"zzone_{glass}_{glass}": 4 * f, f"z_{glass}_{glass}": 3 * f,
                         "zzone_rubber_rubber": 4 * (1 - f), f"zzone_{glass}_rubber": 1.0,
                         "zzone_rubber_" + glass: 1.0, "pc_contact_list": 0.9 * k})
    return rows


def test_replicate_spread_is_the_sample_standard_deviation():
    x, m, s = plotting._mean_spread(_rows(), "F_nominal", "k_eff")
    np.testing.assert_allclose(x, [0.2, 0.6, 1.0])
    np.testing.assert_allclose(s, np.std([0.01, 0.02], ddof=1))      # np.std gave 0.005


def test_electrical_tables_are_labelled_in_their_unit(figures, tmp_path):
    # S/m values were drawn under "W/m K", beside thermal model predictions on one axis
    rows = _rows(units="S/m")
    assert plotting.unit_of(rows, "k_eff") == "S/m" and plotting.unit_of(rows, "k_eff_adiabatic") == "S/m"
    plotting.k_vs_fraction(rows, tmp_path / "k.png")
    assert figures[-1].axes[0].get_ylabel() == "k_eff (S/m)"
    plotting.models_panel(rows, tmp_path / "m.png")
    ax = figures[-1].axes[0]
    assert "S/m" in ax.get_ylabel() and [ln.get_label() for ln in ax.get_lines()
                                         if not ln.get_label().startswith("_")] == []
    plotting.models_panel(_rows(), tmp_path / "t.png")       # thermal: the models are drawn
    assert len(figures[-1].axes[0].get_lines()) > 1
    plotting.coordination_panel(rows, tmp_path / "c.png")
    assert figures[-1].axes[0].get_ylabel() == "k_eff, adiabatic (S/m)"
    fit = tmp_path / "fit.json"
    fit.write_text(json.dumps({"model": "parallel-column", "params": {"c": 1.0},
                               "stderr": {"c": 0.1}, "r2": 0.9,
                               "settings": {"target": "k_eff", "units": "S/m"},
                               "points": [{"label": "a", "observed": 1.0, "predicted": 1.1,
                                           "standardized": 0.5, "flagged": False}]}))
    plotting.fit_panel(fit, tmp_path / "f.png")
    assert figures[-1].axes[0].get_ylabel() == "network k_eff (S/m)"


def test_coordination_of_a_material_named_with_an_underscore(figures, tmp_path):
    # zzone_glass_bead_glass_bead split at its first "_": no curve and "Z None-None"
    for conductive in (None, "glass_bead"):
        plotting.coordination_panel(_rows(glass="glass_bead"), tmp_path / "c.png",
                                    conductive=conductive)
        ax = figures[-1].axes[1]
        assert ax.get_ylabel() == "Z glass_bead-glass_bead" and len(ax.get_lines()) >= 2


def test_panels_without_an_adiabatic_network_say_so(figures, tmp_path):
    # the first variant (the solid-only network) was drawn as "insulator made adiabatic"
    # and as "the conducting phase alone"; without such a network the panels say so
    rows = _rows()
    plotting.coordination_panel(rows, tmp_path / "c.png", variant=None)
    ax = figures[-1].axes[0]
    assert not ax.lines and "conductivity 0" in ax.texts[0].get_text()
    assert plotting.percolation_panel(rows, tmp_path / "p.png", kkey=None) == []
    assert all(not a.lines and a.texts for a in figures[-1].axes)
    thresholds = plotting.percolation_panel(rows, tmp_path / "p.png", kkey="k_eff_adiabatic")
    assert [t["threshold_F"] for t in thresholds] == [0.2]
    assert figures[-1].axes[0].get_ylabel().startswith("k_eff_adiabatic")


def test_replicates_of_one_fraction_are_averaged_at_their_mean_volume_fraction():
    # V is measured per packing: grouped on V, every seed was its own point, spread 0
    rows = _rows(seeds=(1, 2, 3))
    for r in rows:
        r["V"] = 0.6 * r["F_nominal"] + 0.001 * r["k_eff"]          # differs between seeds
    x, xs, m, s, n = plotting._replicates(rows, "V", "k_eff", by="F_nominal")
    assert list(n) == [3, 3, 3]
    np.testing.assert_allclose(s, np.std([0.01, 0.02, 0.03], ddof=1))
    np.testing.assert_allclose(x, [np.mean([r["V"] for r in rows if r["F_nominal"] == f])
                                   for f in (0.2, 0.6, 1.0)])
    assert np.all(xs > 0)
    # one seed: no spread (NaN, no error bar), not a spread of 0
    x, m, s = plotting._mean_spread(_rows(seeds=(1,)), "F_nominal", "k_eff")
    assert np.all(np.isnan(s))


def test_two_particle_counts_of_a_case_are_not_replicates():
    # a rows: sweep with R1 at N 600 and 1200 averaged the two as if they were seeds
    rows = _rows(seeds=(1,))
    for r in rows:
        r["particles_requested"] = 600
    more = [dict(r, particles_requested=1200, k_eff=r["k_eff"] + 0.05) for r in rows]
    groups = plotting._groups(rows + more)
    assert sorted(groups) == [("R1 N1200", "liggghts"), ("R1 N600", "liggghts")]
    assert sorted(plotting._groups(rows)) == [("R1", "liggghts")]


def test_the_particle_count_deviation_averages_the_seeds_first():
    # measured against the last seed at N_max, the other seed's scatter was an N effect
    rows = [{"particles_requested": n, "n_particles": n, "seed": s, "k_eff": k,
             "t_dem_engine": 10.0 * n / 600, "t_network_solve": 0.1, "t_network_build": 0.2}
            for n, s, k in ((600, 1, 1.00), (600, 2, 1.04), (1200, 1, 0.98), (1200, 2, 1.02))]
    points, n_max, n_ref = plotting.particle_count_deviation(rows)
    assert (n_max, n_ref) == (1200, 2) and len(points) == 1
    assert points[0]["particles"] == 600 and points[0]["seeds"] == 2
    assert points[0]["deviation"] == pytest.approx(0.02 / 1.0)
    assert points[0]["t_network"] == pytest.approx(0.3)
    assert plotting.particle_count_deviation(rows[:2]) == ([], None, 0)


def test_a_periodic_temperature_figure_says_what_its_field_is(figures, tmp_path):
    # it read "T (degC)" over a unit-gradient field, with an empty planes panel
    from pyetc import synthetic
    from pyetc.cli import main
    from pyetc.packing import read_packing

    packing = tmp_path / "p.h5"
    synthetic.simple_cubic(4, periodic=True).write(packing)
    for boundary in ("periodic", "walls"):
        out = tmp_path / f"{boundary}.json"
        assert main(["etc", str(packing), "--law", "bob", "--boundary", boundary,
                     "-o", str(out)]) == 0
        plotting.temperature_profile(read_packing(packing), out.with_suffix(".h5"),
                                     tmp_path / f"{boundary}.png")
        fig = figures[-1]
        labels = [ax.get_ylabel() for ax in fig.axes]
        texts = [t.get_text() for ax in fig.axes for t in ax.texts]
        if boundary == "periodic":
            assert "T (K) per unit mean gradient" in labels
            assert any("no planes" in t for t in texts)
        else:
            assert "T (degC)" in labels and not texts


def test_labels_counts_and_deviations_survive_table_values():
    # read_table gives particles_requested as a float ("R1 N1200.0"); an empty V made
    # _replicates raise; a k_eff of 0 at N_max divided by zero
    rows = _rows(seeds=(1,))
    for r in rows:
        r["particles_requested"] = 600.0
    more = [dict(r, particles_requested=1200.0) for r in rows]
    assert sorted(plotting._groups(rows + more)) == [("R1 N1200", "liggghts"),
                                                      ("R1 N600", "liggghts")]
    for r in rows:
        r["V"] = 0.5 * r["F_nominal"]
    rows[0]["V"] = ""
    x, xs, m, s, n = plotting._replicates(rows, "V", "k_eff")
    assert list(n) == [1, 1]
    zero = [{"particles_requested": n, "k_eff": 0.0, "t_dem_engine": 1.0} for n in (600, 1200)]
    points, _, _ = plotting.particle_count_deviation(zero)
    assert np.isnan(points[0]["deviation"])


def _convergence_json(path, n, errors=(1e-4, 1e-6)):
    """A pyetc convergence result of ``n`` particles: AMG at two tolerances."""
    path.write_text(json.dumps({"n_particles": n, "rows": [
        {"solver": "amg", "rtol": e, "ktol": 0.0, "time": 0.1 / e ** 0.1, "rel_error": e}
        for e in errors]}))
    return path


def test_a_speed_figure_without_a_convergence_study_says_so(figures, tmp_path):
    # the percolation config has no convergence: the left panel was blank, the right
    # one said "one particle count only"
    plotting.speed_error_panel([], [], tmp_path / "s.png")
    for ax in figures[-1].axes:
        assert not ax.lines
        assert ["no convergence study" in t.get_text() for t in ax.texts] == [True]
    # a study of one count: the solvers are drawn, the right panel has one count only
    plotting.speed_error_panel([_convergence_json(tmp_path / "c.json", 600)],
                               [{"particles_requested": 600, "k_eff": 1.0}], tmp_path / "s.png")
    left, right = figures[-1].axes
    assert left.lines and not left.texts
    assert "one particle count only" in right.texts[0].get_text()


def test_the_seeds_of_one_particle_count_share_a_marker(figures, tmp_path):
    # the marker was per convergence file, so two seeds of N=600 had two markers
    # (the caption: one marker per particle count), and two legend entries
    files = [_convergence_json(tmp_path / f"c{n}_{s}.json", n, (1e-4 * s, 1e-6 * s))
             for n, s in ((600, 1), (600, 2), (1200, 1))]
    plotting.speed_error_panel(files, [], tmp_path / "s.png")
    lines = figures[-1].axes[0].get_lines()
    assert [ln.get_marker() for ln in lines] == ["o", "o", "^"]
    assert [ln.get_label() for ln in lines if not ln.get_label().startswith("_")] == \
        ["amg (N=600)", "amg (N=1200)"]


def test_an_empty_speed_panel_draws_no_legend_and_no_warning(figures, tmp_path):
    # legend() on a panel with nothing labelled printed matplotlib's "No artists with
    # labels found" UserWarning on the console of every sweep without a study
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)
        plotting.speed_error_panel([], [], tmp_path / "s.png")
        plotting.speed_error_panel([_convergence_json(tmp_path / "c.json", 600)], [],
                                   tmp_path / "s.png")
    left, right = figures[-1].axes
    assert left.get_legend() is not None and right.get_legend() is None


def test_an_electrical_temperature_figure_and_its_caption_are_in_volts(figures, tmp_path):
    # the caption said the walls are held at 5 / 1 degC under a colour bar in volts
    from pathlib import Path

    from pyetc import synthetic
    from pyetc.cli import main
    from pyetc.packing import read_packing

    packing = tmp_path / "p.h5"
    synthetic.simple_cubic(4, periodic=True).write(packing)
    out = tmp_path / "e.json"
    assert main(["etc", str(packing), "--law", "electrical", "--boundary", "walls",
                 "-o", str(out)]) == 0
    plotting.temperature_profile(read_packing(packing), out.with_suffix(".h5"), tmp_path / "t.png")
    labels = [ax.get_ylabel() for ax in figures[-1].axes]
    assert "V" in labels and "T (degC)" not in labels
    assert figures[-1].axes[1].get_xlabel() == "plane conductivity (S/m)"
    caption = " ".join((Path(plotting.__file__).parents[1] / "workflows" / "report" /
                        "temperature.rst").read_text().split())
    assert "5 degC at the high end and 1 degC at the low end" in caption
    assert "5 V and 1 V for the electrical law" in caption


def _legend(ax):
    return list(ax.get_legend_handles_labels()[1])


def test_the_legends_name_a_case_by_its_config_label(figures, tmp_path):
    # cases.<name>.label was accepted by the schema and set in every shipped config,
    # but no figure read it: the legends said "R1"
    from pathlib import Path

    from pyetc.yamlio import load_yaml

    config = load_yaml((Path(plotting.__file__).parents[1] / "workflows/config/demo.yaml").read_text())
    assert plotting.case_labels(config)["R1"] == "Case 1, R_D ~ 1"
    labels = {"R1": "Case 1"}
    rows = _rows()
    table = plotting.k_vs_fraction(rows, tmp_path / "k.png", labels=labels)
    assert _legend(figures[-1].axes[0]) == ["Case 1 (liggghts, R_D 1)"]
    assert [t["case"] for t in table] == ["R1"]                 # the CSV keeps the key
    plotting.coordination_panel(rows, tmp_path / "c.png", labels=labels)
    assert _legend(figures[-1].axes[0]) == ["Case 1 (liggghts)"]
    assert _legend(figures[-1].axes[1]) == ["Case 1 (liggghts) direct", "Case 1 (liggghts) zone"]
    thresholds = plotting.percolation_panel(rows, tmp_path / "p.png", kkey="k_eff_adiabatic",
                                            labels=labels)
    assert _legend(figures[-1].axes[0]) == ["Case 1 (liggghts)"]
    assert [t["case"] for t in thresholds] == ["R1"]
    plotting.models_panel(rows, tmp_path / "m.png", labels=labels)
    assert figures[-1].axes[0].get_title() == "Case 1 (liggghts)"
    # no label: the case key; a case at two particle counts keeps its count
    plotting.k_vs_fraction(rows, tmp_path / "k.png")
    assert _legend(figures[-1].axes[0]) == ["R1 (liggghts, R_D 1)"]
    more = [dict(r, particles_requested=n) for n in (600, 1200) for r in _rows(seeds=(1,))]
    plotting.k_vs_fraction(more, tmp_path / "k.png", labels=labels)
    assert _legend(figures[-1].axes[0]) == ["Case 1 N1200 (liggghts, R_D 1)",
                                            "Case 1 N600 (liggghts, R_D 1)"]


def test_the_report_script_passes_the_case_labels_to_the_figures(figures, tmp_path):
    # workflows/scripts/figures.py, run as Snakemake runs it, on a small table
    import runpy
    from pathlib import Path
    from types import SimpleNamespace

    from pyetc.aggregate import write_table

    write_table([dict(r, V=0.6 * r["F_nominal"]) for r in _rows()], tmp_path / "table.csv")
    fit = tmp_path / "fit.json"
    fit.write_text(json.dumps({"model": "parallel-column", "params": {"c": 1.0},
                               "stderr": {"c": 0.1}, "r2": 0.9, "settings": {},
                               "points": [{"label": "a", "observed": 1.0, "predicted": 1.1,
                                           "standardized": 0.5, "flagged": False}]}))
    names = ("k_F", "k_V", "chf", "coord", "perc", "fit", "models", "speed", "table")
    sm = SimpleNamespace(
        input=SimpleNamespace(table=str(tmp_path / "table.csv"), fit=str(fit), convergence=[]),
        output=SimpleNamespace(**{n: str(tmp_path / f"{n}.out") for n in names}),
        params=SimpleNamespace(convergence_ids=[], adiabatic="adiabatic"),
        log=[str(tmp_path / "figures.log")],
        config={"cases": {"R1": {"diameter": {}, "label": "Case 1, R_D ~ 1"}},
                "conductive": {"material": "glass"}, "network": {"law": "yun-evans"},
                "fit": {}})
    script = Path(plotting.__file__).parents[1] / "workflows" / "scripts" / "figures.py"
    runpy.run_path(str(script), init_globals={"snakemake": sm})
    assert (tmp_path / "figures.log").read_text() == "done\n"
    k_F, k_V, coord, perc = figures[:4]
    for fig in (k_F, k_V, coord, perc):
        assert _legend(fig.axes[0])[0].startswith("Case 1, R_D ~ 1 (liggghts")
    assert "case,engine" in (tmp_path / "chf.out").read_text()
    assert "\nR1,liggghts," in (tmp_path / "chf.out").read_text()


def test_no_panel_draws_an_empty_legend():
    # k_vs_fraction and the models panel called legend() on panels with nothing labelled
    # (matplotlib's 'No artists with labels found' warning on the console)
    import warnings

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from pyetc.plotting import _legend

    fig, (a, b) = plt.subplots(1, 2)
    a.plot([0, 1], [0, 1], label="one")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _legend(a, fontsize=7)
        _legend(b, fontsize=7)
    assert a.get_legend() is not None and b.get_legend() is None
    plt.close(fig)
