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
