"""The stress of a YADE walls run: eq. S2 of docs/packing-format.md from every contact,
with the deck's wall stresses beside it.

The files are a recorded run of pyetc's YADE deck with ``boundary: walls``
(tests/data/yade-walls, README there).
"""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from pyetc.cli import main
from pyetc.engines import yade
from pyetc.errors import DumpFormatError
from pyetc.packing import read_packing

RECORDED = Path(__file__).resolve().parent / "data" / "yade-walls"


def copy_with(tmp_path, **changes):
    """A copy of the recorded run directory, its result file changed (None deletes)."""
    run = tmp_path / "run"
    shutil.copytree(RECORDED, run)
    path = run / yade.RESULT_OUT
    res = json.loads(path.read_text())
    for key, value in changes.items():
        if value is None:
            res.pop(key)
        else:
            res[key] = value
    path.write_text(json.dumps(res))
    return run


def test_a_walls_run_gives_the_stress_inside_the_walls():
    """S2's diagonal is the wall stresses the servo held, to the packing's residual
    imbalance (measured within 9e-6); it keeps the shear the wall stresses cannot carry
    (up to 10 % of the pressure with 100 particles); the walls pushed along their
    normals only (frictionless)."""
    p = yade.read_output(RECORDED)
    walls = p.attrs["wall_stress"]
    np.testing.assert_allclose(np.diag(p.stress), walls, rtol=1e-4)
    off = p.stress[np.triu_indices(3, 1)]
    assert np.abs(off).max() > 0.05 * walls.mean()
    np.testing.assert_array_equal(p.stress, p.stress.T)
    assert p.attrs["wall_contacts"] == 85 and p.attrs["yade_wall_force_off_normal"] == 0.0
    assert "eq. S2" in p.attrs["stress_source"]
    # the sphere-wall contacts are the spheres that reach past a wall's plane
    r = p.radii[:, None]
    reach = np.sum(p.positions - r < p.box_lo) + np.sum(p.positions + r > p.box_hi)
    assert reach == p.attrs["wall_contacts"]


def test_the_cli_writes_the_walls_attributes(tmp_path):
    out = tmp_path / "p.h5"
    assert main(["import", "yade", str(RECORDED), "-o", str(out)]) == 0
    q = read_packing(out)
    np.testing.assert_array_equal(q.stress, yade.read_output(RECORDED).stress)
    assert q.attrs["wall_contacts"] == 85
    assert json.loads(q.attrs["attribute_units"])["wall_stress"] == "Pa"


def test_a_result_of_a_deck_before_s2_keeps_the_wall_stresses(tmp_path):
    res = json.loads((RECORDED / yade.RESULT_OUT).read_text())
    diag = np.diag(res["wall_stress"]).tolist()
    run = copy_with(tmp_path, stress=diag, wall_stress=None, wall_contacts=None,
                    wall_force_off_normal=None, stress_source=None)
    p = yade.read_output(run)
    np.testing.assert_array_equal(p.stress, diag)
    assert "a deck before eq. S2" in p.attrs["stress_source"]
    assert "wall_stress" not in p.attrs


@pytest.mark.parametrize("changes, needle", [
    ({"wall_stress": [1.0, 2.0]}, "'wall_stress' must be 3 finite stresses"),
    ({"wall_stress": ["a", 1, 2]}, "'wall_stress' must be 3 finite stresses"),
    ({"wall_contacts": 8.5}, "'wall_contacts' must be a count"),
    ({"wall_force_off_normal": None}, "'wall_force_off_normal' must be a number"),
])
def test_malformed_walls_results_are_refused(tmp_path, changes, needle):
    run = copy_with(tmp_path, **changes)
    with pytest.raises(DumpFormatError, match=needle) as err:
        yade.read_output(run)
    assert str(run / yade.RESULT_OUT) in str(err.value)
