"""LIGGGHTS and YADE make the same small scene: both reach the target, and agree.

The scene: a few hundred particles, glass beads and rubber, size ratio 4
(Lee et al. Case 2 shape), 10 kPa, periodic cell.  The two engines share the
scene's particle list (same seed, same diameters) but not the packing history:
LIGGGHTS grows radii into the box and servos the box, YADE compresses the
cell, with different damping.  A frictional packing remembers its history, so
the engines are expected to differ by more than the replicate spread of one
engine.  Tolerances: porosity within 0.03 (absolute) and the mechanical
coordination number within 20 % (relative).  Replicate spreads measured on
this machine (docs/benchmarks.md) are 0.002-0.006 in porosity and 0.1-0.3 in Z
at N = 1000-3000, about twice that at N = 300.  On 2026-12-12 the engines gave
porosity 0.336 (LIGGGHTS) and 0.319 (YADE), and mechanical Z 4.44 and 4.63, with
the time step of 0.17 t_R; with the current step (0.425 t_R of glass for LIGGGHTS,
and for YADE whose R_D 4 glass scale is capped) 0.314 and 0.342, Z 4.37 and 4.63:
differences of 0.017-0.027 and 4-6 %.  The tolerances fail a broken deck (a
packing off target by 10 % in density or a third of its contacts); at 300
particles the engine-to-engine difference is close to the porosity tolerance.
"""

import numpy as np
import pytest

from pyetc.engines import MAX_OVERLAP_FRACTION, overlap_fraction, pack
from pyetc.scene import scene_from_dict

pytestmark = pytest.mark.engine

SCENE = {
    "name": "compare-R4",
    "seed": 2,
    "particles": 300,
    "boundary": "periodic",
    "materials": {"glass": {"preset": "glass-bead"}, "rubber": {"preset": "rubber", "poisson": 0.49}},
    "components": [
        {"material": "glass", "volume_fraction": 0.2, "diameter": {"value": 2.5e-4}},
        {"material": "rubber", "volume_fraction": 0.8, "diameter": {"value": 1.0e-3}},
    ],
    "compression": {"pressure": 1.0e4, "tolerance": 0.02},
}


@pytest.fixture(scope="module")
def packings(tmp_path_factory):
    out = {}
    d = tmp_path_factory.mktemp("compare")
    for engine in ("liggghts", "yade"):
        scene = scene_from_dict(SCENE, engine=engine)
        out[engine] = (scene, pack(scene, d / f"{engine}.h5"))
    return out


@pytest.mark.parametrize("engine", ["liggghts", "yade"])
def test_each_engine_reaches_the_target(packings, engine):
    scene, p = packings[engine]
    assert scene.size_ratio() == pytest.approx(4.0)
    assert p.n_particles == int(scene.counts().sum())
    diag = np.diag(p.stress)
    np.testing.assert_allclose(diag, 1.0e4, rtol=0.02)
    assert overlap_fraction(p) < MAX_OVERLAP_FRACTION
    assert p.attrs["engine"] == engine and p.attrs["template_hash"]


def mechanical_coordination(p):
    """Mean coordination of the particles that carry load (two or more contacts).

    Here 94 % of the particles are small glass beads, most of them rattling in the
    pores of the rubber skeleton; the plain mean 2C/N counts how many rattlers each
    engine left, so the comparison uses the load-bearing particles (the usual
    mechanical coordination number of granular physics).
    """
    c = p.contacts
    deg = np.bincount(np.concatenate([c.i, c.j]), minlength=p.n_particles)
    loaded = deg >= 2
    return float(deg[loaded].mean()), float(loaded.mean())


def test_engines_agree(packings):
    (_, a), (_, b) = packings["liggghts"], packings["yade"]
    na, nb = a.porosity(), b.porosity()
    (za, fa), (zb, fb) = mechanical_coordination(a), mechanical_coordination(b)
    print(f"porosity liggghts {na:.4f} yade {nb:.4f}; Z (load-bearing) liggghts {za:.3f} "
          f"yade {zb:.3f}; load-bearing share {fa:.2f} / {fb:.2f}; plain 2C/N "
          f"{a.coordination():.3f} / {b.coordination():.3f}")
    assert abs(na - nb) < 0.03
    assert abs(za - zb) / max(za, zb) < 0.20
    # the same particles went in
    np.testing.assert_allclose(np.sort(a.radii), np.sort(b.radii), rtol=1e-12)
