"""The cylinder-lift repose test: a plausible pile at the paper's parameters, an angle that
rises with friction, reproducible runs and a clear error for a pile that will not settle."""

import numpy as np
import pytest

from demcal.experiments import ContactParameters, CylinderLiftReposeTest, PileNotSettledError

pytestmark = pytest.mark.slow

PAPER = ContactParameters()  # the paper's final parameters (B1 0.35, B2 0.30, B3 0.074)


SEEDS = (0, 1, 2)  # per sweep level: one pile scatters by ~2.7 deg between seeds
LEVELS = {"rolling_friction": (0.02, 0.074, 0.2), "static_friction": (0.1, 0.3, 0.6)}


@pytest.fixture(scope="module")
def runs():
    """Defaults: the paper's parameters on seeds 0-3, and sweeps of B3 and of B2 around them
    on seeds 0-2 (the paper's level of each sweep is the paper's runs)."""
    test = CylinderLiftReposeTest()
    out = {("paper", s): test.run(PAPER, seed=s) for s in (0, 1, 2, 3)}
    for key, levels in LEVELS.items():
        for v in levels:
            for s in SEEDS:
                out[(key, v, s)] = (out[("paper", s)] if v == getattr(PAPER, key) else
                                    test.run(PAPER.model_copy(update={key: v}), seed=s))
    return out


def test_repose_at_the_papers_parameters_is_the_papers_simulated_pile(runs):
    """Paper: 22.5 deg on the bench, 22.26 simulated (EDEM, mean of 5 runs). Four seeds
    here: the paper's 22.26 must lie in the 95 % t interval of their mean (a pile
    scatters by ~2.7 deg between seeds, so the interval is about +-4 deg: a bias larger
    than that fails). Seed 0 is a pile, not a monolayer or a column."""
    from scipy import stats

    angles = [runs[("paper", s)].values["repose_angle_deg"] for s in (0, 1, 2, 3)]
    low, high = stats.t.interval(0.95, len(angles) - 1, loc=np.mean(angles),
                                 scale=stats.sem(angles))
    assert low <= 22.26 <= high, angles
    r = runs[("paper", 0)]
    v = r.values
    assert all(a > 5.0 for a in v["repose_angle_by_direction_deg"].values())
    assert 370 <= v["n_filled"] <= 420  # LIGGGHTS fills the same cylinder with 380-410
    # the fill's bulk density: n_filled spheres of 7.1 mm (the record has no size spread)
    # at 1252 kg/m3 over the 40 x 120 mm cylinder's volume, and a packing fraction of a
    # poured bed struck off at the rim, below random close packing (0.64)
    grain = 1252.0 * np.pi / 6 * 7.1e-3 ** 3
    assert v["bulk_density_kg_m3"] == pytest.approx(
        v["n_filled"] * grain / (np.pi * 0.02 ** 2 * 0.12), rel=1e-9)
    assert 0.45 < v["bulk_density_kg_m3"] / 1252.0 < 0.64
    assert v["pile_height_mm"] > 3 * 7.1
    assert r.arrays["position"].shape == (v["n_on_plate"], 3)
    assert r.simulated_time_s > v["lift_time_s"] > 1.0


def test_the_size_estimate_bounds_the_run(runs):
    """The estimate a run is refused by must not be below what a run takes: the particles
    it held and the steps and time of its last simulation (the lift and the settling)."""
    size = CylinderLiftReposeTest().size
    for r in runs.values():
        assert r.n_particles <= size.particles
        assert r.simulated_time_s <= size.simulated_s and r.steps <= size.steps


def _rises(runs, key):
    """The angle rises with ``key``: the slope of a line through all the sweep's piles
    (3 levels x 3 seeds) is above 0 at 95 % (one-sided t on its standard error), and the
    level means are in order."""
    from scipy import stats

    x = [v for v in LEVELS[key] for _ in SEEDS]
    y = [runs[(key, v, s)].values["repose_angle_deg"] for v in LEVELS[key] for s in SEEDS]
    fit = stats.linregress(x, y)
    assert fit.slope - stats.t.ppf(0.95, len(x) - 2) * fit.stderr > 0, (fit, y)
    means = [np.mean(y[k:k + len(SEEDS)]) for k in range(0, len(y), len(SEEDS))]
    assert means[0] < means[1] < means[2], means


def test_repose_rises_with_rolling_friction(runs):
    _rises(runs, "rolling_friction")


def test_repose_rises_with_static_friction(runs):
    _rises(runs, "static_friction")


def _small(**config):
    return CylinderLiftReposeTest(cylinder_height_mm=40.0, lift_speed_m_s=0.05, **config)


def test_same_seed_same_pile():
    a, b = (_small().run(PAPER, seed=3) for _ in range(2))
    assert a.values == b.values
    assert np.array_equal(a.arrays["position"], b.arrays["position"])
    c = _small().run(PAPER, seed=4)
    assert not np.array_equal(c.arrays["position"][:10], a.arrays["position"][:10])


def test_a_pile_that_does_not_settle_in_time_is_an_error():
    with pytest.raises(PileNotSettledError, match=r"settle_cap_s = 0\.02 s") as err:
        _small(settle_cap_s=0.02).run(PAPER, seed=0)
    assert err.value.position.shape[1] == 3 and len(err.value.radius) > 0
