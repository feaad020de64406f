"""LIGGGHTS and YADE make the same small scene: both reach the target, and agree.

The scene: a few hundred particles, glass beads and rubber, size ratio 4
(Lee et al. Case 2 shape), 10 kPa, periodic cell, made with three seeds by each
engine.  The two engines share each seed's particle list (same diameters) but
not the packing history: each engine has its own servo (LIGGGHTS on the box, YADE
on the cell's velocity gradient); since 2026-12-18 both damp the bodies with the same
viscous drag (before, YADE used local damping).  A frictional packing
remembers its history, so the engines are expected to differ by about their
replicate spread, and this scene's spread is large: 94 % of its 300 particles
are small glass beads in the pores of about 18 rubber spheres.  Measured on
2026-12-12 (seeds 1-5, current decks): porosity 0.324 +- 0.012 (LIGGGHTS) and
0.338 +- 0.023 (YADE), load-bearing Z 4.54 +- 0.14 and 4.48 +- 0.23.  One seed
each can differ by 0.038 in porosity; the means of three seeds differ by
sqrt((0.012^2 + 0.023^2) / 3) = 0.015 (one standard deviation) in porosity and
about 3.5 % in Z.  Tolerances, on the three-seed means: porosity within 0.03 and
load-bearing Z within 10 % (both about two standard deviations).  They fail a
broken deck (a packing off target by 10 % in density, or with a third of its
contacts missing).  Seeds 1-3 gave porosity 0.328 and 0.328, Z 4.58 and 4.49 with
both engines at 0.425 t_R; with both at 0.6 t_R (the defaults since 2026-12-18)
0.330 (LIGGGHTS) and 0.353 (YADE), Z 4.51 and 4.79.  Those three YADE seeds happen to
be loose ones: over seeds 1-8 YADE gives porosity 0.348 +- 0.024 and Z 4.62 +- 0.26
at 0.6 t_R, 0.337 +- 0.019 and 4.46 +- 0.18 at 0.425 t_R (0.5 and 0.7 pooled
deviations apart).  With YADE's drag (the default since 2026-12-18 19:15) seeds 1-8
give 0.340 +- 0.020 and 4.60 +- 0.11, seeds 1-3 0.340 and 4.61.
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


SEEDS = (1, 2, 3)


@pytest.fixture(scope="module")
def packings(tmp_path_factory):
    out = {}
    d = tmp_path_factory.mktemp("compare")
    for engine in ("liggghts", "yade"):
        for seed in SEEDS:
            scene = scene_from_dict({**SCENE, "seed": seed}, engine=engine)
            out[engine, seed] = (scene, pack(scene, d / f"{engine}-{seed}.h5"))
    return out


@pytest.mark.parametrize("engine", ["liggghts", "yade"])
def test_each_engine_reaches_the_target(packings, engine):
    for seed in SEEDS:
        scene, p = packings[engine, seed]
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
    stats = {}
    for engine in ("liggghts", "yade"):
        ps = [packings[engine, seed][1] for seed in SEEDS]
        stats[engine] = (np.mean([p.porosity() for p in ps]),
                         np.mean([mechanical_coordination(p)[0] for p in ps]))
        print(f"{engine}: porosity {[round(float(p.porosity()), 4) for p in ps]}, Z (load-bearing) "
              f"{[round(mechanical_coordination(p)[0], 3) for p in ps]}, plain 2C/N "
              f"{[round(p.coordination(), 3) for p in ps]}")
    (na, za), (nb, zb) = stats["liggghts"], stats["yade"]
    assert abs(na - nb) < 0.03
    assert abs(za - zb) / max(za, zb) < 0.10
    for seed in SEEDS:
        # the same particles went in
        a, b = packings["liggghts", seed][1], packings["yade", seed][1]
        np.testing.assert_allclose(np.sort(a.radii), np.sort(b.radii), rtol=1e-12)
