"""``pyetc predict`` and ``pyetc fit`` end to end on small hand-built inputs."""

import csv
import json

import numpy as np
import pytest

from pyetc import fitting
from pyetc.cli import main
from pyetc.packing import write_packing

from test_parallel_column import K_GLASS, R, sc_lattice


@pytest.fixture
def packing_file(tmp_path):
    p = sc_lattice(n=4, delta=2e-5, layered=True)
    p.stress = np.eye(3) * 1e5
    f = tmp_path / "sc.h5"
    write_packing(p, f)
    return f


def test_predict_writes_json(packing_file, tmp_path, capsys):
    out = tmp_path / "pred.json"
    rc = main(["predict", str(packing_file), "-o", str(out)])
    assert rc == 0
    text = out.read_text()
    assert "NaN" not in text
    d = json.loads(text)
    pr, inp = d["predictions"], d["inputs"]
    assert d["settings"]["radius"] == "hertz" and d["settings"]["sphericity"] == 1.0
    assert "pyetc_version" in d["provenance"]
    delta, dsp = 2e-5, 2 * R - 2e-5
    a = np.sqrt(R * delta / 2)
    kh = 2 * K_GLASS * 0.25 / (K_GLASS + 0.25)
    # layers in z: x,y contacts within a layer (glass or rubber), z contacts glass-rubber
    xx = (2 * K_GLASS * a + 2 * 0.25 * a) / 2 / dsp
    zz = 2 * kh * a / dsp
    assert pr["contact_list"]["diagonal"] == pytest.approx([xx, xx, zz], rel=1e-10)
    assert inp["strain"] == pytest.approx(delta / (2 * R))
    assert inp["coordination"] == pytest.approx(6)
    # the closed form has isotropic fabric: it averages the three directions of the lattice
    assert pr["parallel_column"]["mean"] == pytest.approx(np.mean([xx, xx, zz]), rel=0.03)
    assert "hs_upper" in pr["classic"] and "stress_hertz" in pr
    assert pr["stress_hertz"]["pressure"] == pytest.approx(1e5)
    assert "contact_list" in capsys.readouterr().out


def test_predict_adiabatic_override_and_single_model(packing_file, tmp_path):
    out = tmp_path / "pred.json"
    rc = main(["predict", str(packing_file), "--model", "contact-list", "--model", "classic",
               "--conductivity", "glass=0", "--conductivity", "rubber=0", "-o", str(out)])
    assert rc == 0
    d = json.loads(out.read_text())
    assert set(d["predictions"]) == {"contact_list", "classic"}
    assert d["predictions"]["contact_list"]["diagonal"] == [0.0, 0.0, 0.0]


def test_predict_errors(packing_file, capsys):
    rc = main(["predict", str(packing_file), "--conductivity", "sand=1"])
    assert rc == 2
    assert "sand" in capsys.readouterr().err
    rc = main(["predict", str(packing_file), "--strain", "-0.1"])
    assert rc == 2
    # the sphericity's (0, 1] was checked only inside Hamilton-Crosser, so without
    # the classic models 7 was accepted and recorded
    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:
        main(["predict", str(packing_file), "--model", "parallel-column", "--sphericity", "7"])
    assert exc.value.code == 2
    assert "--sphericity" in capsys.readouterr().err


def test_fit_cli(tmp_path, capsys):
    rng = np.random.default_rng(0)
    rows = []
    for i in range(20):
        rows.append({"packing": f"p{i}", "k_glass": 1.124, "k_rubber": 0.25,
                     "conductive_fraction": rng.uniform(0.2, 1), "size_ratio": 4.0,
                     "porosity": 0.4, "strain": rng.uniform(1e-5, 1e-3), "z": 5.5})
    k = fitting.predict_table(rows, "parallel-column", {"c": 1.3})
    for r, kk in zip(rows, k):
        r["k_eff"] = kk * (1 + 0.01 * rng.normal())
    f = tmp_path / "results.csv"
    with open(f, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    out = tmp_path / "fit.json"
    rc = main(["fit", str(f), "--free", "c", "-o", str(out)])
    assert rc == 0
    d = json.loads(out.read_text())
    assert d["params"]["c"] == pytest.approx(1.3, rel=0.05)
    assert len(d["points"]) == 20
    # a missing column is named
    rc = main(["fit", str(f), "--free", "c", "--set", "f_glass_rubber=x"])
    assert rc == 2
    rc = main(["fit", str(f), "--model", "zehner-schlunder", "--free", "nope"])
    assert rc == 2
    assert "nope" in capsys.readouterr().err


def test_a_tensile_packing_loses_only_the_stress_prediction(tmp_path, capsys):
    # stress-hertz needs compression; the other predictions do not (a tensile mean
    # stress stopped the whole command)
    p = sc_lattice(n=4, delta=2e-5, layered=True)
    p.stress = -np.eye(3) * 1e3
    f = tmp_path / "tensile.h5"
    write_packing(p, f)
    out = tmp_path / "pred.json"
    assert main(["predict", str(f), "-o", str(out)]) == 0
    pr = json.loads(out.read_text())["predictions"]
    assert "tensile" in pr["stress_hertz"]["error"]
    assert len(pr["contact_list"]["diagonal"]) == 3
    # materials outside the Hertz model's range (Poisson 0.6) cost that prediction only
    q = sc_lattice(n=4, delta=2e-5, layered=True)
    q.stress = np.eye(3) * 1e4
    q.materials = [(n, dict(m, poisson=0.6)) for n, m in q.materials]
    g = tmp_path / "nu.h5"
    write_packing(q, g)
    assert main(["predict", str(g), "-o", str(out)]) == 0
    pr = json.loads(out.read_text())["predictions"]
    assert "Poisson" in pr["stress_hertz"]["error"] and "contact_list" in pr
    # an explicit negative pressure is a bad option: refused before any work
    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:
        main(["predict", str(f), "--pressure", "-1"])
    assert exc.value.code == 2 and "--pressure" in capsys.readouterr().err


def test_predict_names_the_packing_in_model_errors(tmp_path, capsys):
    # the models do not know the file: "material(s) [...] have no valid conductivity"
    # named no packing
    p = sc_lattice(3)
    p.materials = [(name, {**props, "conductivity": float("nan")}) for name, props in p.materials]
    path = tmp_path / "nan.h5"
    write_packing(p, path)
    assert main(["predict", str(path)]) == 2
    err = capsys.readouterr().err
    assert str(path) in err and "no valid conductivity" in err, err
