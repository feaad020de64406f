"""The sweep's parameter rows (:mod:`pyetc.sweep`), read without Snakemake; the pipeline
itself is tested in test_workflow.py (marked ``workflow``)."""

from pathlib import Path

import pytest
import yaml

from pyetc.errors import ConfigError, PyetcFileError
from pyetc.sweep import samples

ROOT = Path(__file__).resolve().parent.parent


def test_a_rows_file_of_latin_1_or_binary_bytes_gets_a_clear_error(tmp_path):
    # bytes that are not UTF-8 were a UnicodeDecodeError traceback naming no file, and
    # a directory an IsADirectoryError: the rows file is read as the other text inputs
    cfg = yaml.safe_load((ROOT / "tests/workflow_tiny.yaml").read_text())
    cfg.pop("convergence")
    cfg["engines"] = ["liggghts"]       # rows without an engine take the one listed
    rows = tmp_path / "rows.csv"
    # Latin-1, as a spreadsheet may export it, is text: the misspelt column is named
    rows.write_bytes("case,fraction,s\xe9ed\nR1,0.5,2\n".encode("latin-1"))
    with pytest.raises(ConfigError, match="rows.csv: unknown column 's\xe9ed'"):
        samples(dict(cfg, rows_file=str(rows)))
    rows.write_bytes("case,fraction,\nR1,0.5,20 \xb0C\n".encode("latin-1"))
    assert [s.id for s in samples(dict(cfg, rows_file=str(rows)))] == ["liggghts_R1_F0.50_N300_s1"]
    # an HDF5 packing given as the rows file
    packing = ROOT / "tests/data/packings/mono-glass-liggghts.h5"
    with pytest.raises(ConfigError, match=r"field 'rows_file': the rows file is not a text "
                                          r"file \(binary content\).*mono-glass-liggghts.h5"):
        samples(dict(cfg, rows_file=str(packing)))
    with pytest.raises(PyetcFileError, match="the rows file is a directory"):
        samples(dict(cfg, rows_file=str(tmp_path)))


def test_rows_name_their_own_line_and_take_one_seed_and_engine(tmp_path):
    cfg = yaml.safe_load((ROOT / "tests/workflow_tiny.yaml").read_text())
    cfg.pop("convergence")
    rows = tmp_path / "rows.csv"
    # errors named rows.<k>, counted over rows: and the file together, not the file's line
    rows.write_text("case,fraction,engine,seed\nR1,0.5,yade,1\n\nR1,half,yade,2\n")
    with pytest.raises(ConfigError, match=r"field 'rows_file \S*rows.csv line 4': bad value"):
        samples(dict(cfg, rows_file=str(rows)))
    # an unknown case named no row at all ('rows.case')
    rows.write_text("case,fraction,engine,seed\nR1,0.5,yade,1\nR7,0.5,yade,1\n")
    with pytest.raises(ConfigError, match=r"field 'rows_file \S*rows.csv line 3.case'.*'R7'"):
        samples(dict(cfg, rows_file=str(rows)))
    # an empty cell is the config's default, not int('')
    rows.write_text("case,fraction,engine,seed\nR1,0.5,yade,\n")
    got = samples(dict(cfg, rows_file=str(rows), seeds=[4]))
    assert [s.seed for s in got] == [4]
    # a row without a seed took seeds[0] and dropped the other seeds without a word
    for seeds, engines in (([1, 2, 3], ["yade"]), ([1], ["liggghts", "yade"])):
        rows.write_text("case,fraction\nR1,0.5\n")
        with pytest.raises(ConfigError, match=r"line 2'.*the row gives no (seed|engine)"):
            samples(dict(cfg, rows_file=str(rows), seeds=seeds, engines=engines))
    with pytest.raises(ConfigError, match=r"field 'rows.0'.*gives no seed and seeds lists 2"):
        samples(dict(cfg, rows=[{"case": "R1", "fraction": 0.5, "engine": "yade"}], seeds=[1, 2]))
    assert len(samples(dict(cfg, rows=[{"case": "R1", "fraction": 0.5, "engine": "yade",
                                         "seed": 2}], seeds=[1, 2]))) == 1
