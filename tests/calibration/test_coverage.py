"""The whole particle stage of each method, inside a real ``Campaign``, against a stand-in
pile whose mean is known and whose scatter has a part that belongs to the seed: the
stated 95 % interval at the calibrated set holds the stand-in's true mean there in most
of a dozen campaigns, and an interval that leaves the seed effect out (every pile on the
same few seeds) does not."""

import functools

import pytest

from demcal.calibration import Campaign, CampaignConfig, make_executor
from demcal.calibration import executors as ex
from tests.calibration.stand_in import angle, seeded_pile

CAMPAIGNS = 12
RHO, SD = 0.5, 2.0  # a strong seed effect: shared over 2 seeds it shifts the level by
# SD sqrt(RHO / 2) = 1.0 degree, more than the stated half-width
PARTICLE = {
    "replicated": {"ccd": "face", "center_points": 2, "budget": 70,
                   "verification_replicates": 2, "lift_speed_piles": 0},
    "bayes": {"initial": 8, "budget": 34, "batch": 2, "verification_replicates": 2,
              "lift_speed_piles": 0},
}


def _covered(tmp_path, method: str) -> list[bool]:
    out = []
    for seed in range(CAMPAIGNS):
        config = CampaignConfig.model_validate({
            "seed": seed, "skip": ["wall_restitution", "wall_static_friction",
                                   "wall_rolling_friction"],
            "targets": {"repose_angle_deg": 22.5},
            "particle": {"method": method, **PARTICLE[method]}})
        r = Campaign(config, tmp_path / f"{method}{seed}", make_executor("serial")).run()
        lo, hi = r.stages.particle.uncertainty.ci95_deg
        p = r.particle_particle
        out.append(lo <= angle(p.restitution, p.static_friction, p.rolling_friction) <= hi)
    return out


@pytest.fixture
def seed_effect(monkeypatch):
    monkeypatch.setattr(ex, "run_task", functools.partial(seeded_pile, rho=RHO, sd=SD))
    monkeypatch.setattr(Campaign, "_warm_up", lambda self: None)  # no engine runs


def _shared_seeds(monkeypatch) -> None:
    """The broken interval: every pile of the design on one of two seeds (the chain's
    CCD and refinement on common seeds; the bayes runs alternating between two)."""
    piles, task = Campaign._piles, Campaign._task
    monkeypatch.setattr(Campaign, "_piles", lambda self, *a, **k: piles(
        self, *a, **{**k, "common": True}))

    def shared(self, stage, experiment, params, key, seed_stage=None, config=None):
        if stage == "particle_bayes":
            key, seed_stage = ("run", key[1] % 2), "particle"
        return task(self, stage, experiment, params, key, seed_stage, config)

    monkeypatch.setattr(Campaign, "_task", shared)


@pytest.mark.slow
@pytest.mark.parametrize("method", ["replicated", "bayes"])
def test_the_stated_interval_holds_the_true_mean_with_a_seed_effect(
        seed_effect, tmp_path, method):
    covered = _covered(tmp_path, method)
    # at a true 95 %, 10 or more of 12 happen with probability 0.98
    assert sum(covered) >= 10, covered


@pytest.mark.slow
@pytest.mark.parametrize("method", ["replicated", "bayes"])
def test_an_interval_that_leaves_the_seed_effect_out_fails(
        seed_effect, tmp_path, monkeypatch, method):
    _shared_seeds(monkeypatch)
    covered = _covered(tmp_path, method)
    # the same bar as above, missed: a shared shift of 1.26 degrees against a half-width
    # of about 0.6 covers about half the time
    assert sum(covered) < 10, covered
