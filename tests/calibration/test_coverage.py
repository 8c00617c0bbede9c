"""The whole particle stage of each method, inside a real ``Campaign``, against a stand-in
pile whose mean is known and whose scatter has a part that belongs to the seed: the
stated 95 % interval at the calibrated set holds the stand-in's true mean there in most
of a dozen campaigns, and an interval that leaves the seed effect out (every pile on the
same few seeds) does not."""

import functools
import math

import pytest

from demcal.calibration import Campaign, CampaignConfig, make_executor
from demcal.calibration import executors as ex
from demcal.calibration.particle import ChainMethod
from demcal.calibration.runner import Runner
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
    piles, task = ChainMethod._piles, Runner.task
    monkeypatch.setattr(ChainMethod, "_piles", lambda self, *a, **k: piles(
        self, *a, **{**k, "common": True}))

    def shared(self, stage, experiment, params, key, seed_stage=None, config=None):
        if stage == "particle_bayes":
            key, seed_stage = ("run", key[1] % 2), "particle"
        return task(self, stage, experiment, params, key, seed_stage, config)

    monkeypatch.setattr(Runner, "task", shared)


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


def test_the_lift_speed_check_finds_how_far_b3_moves(monkeypatch, tmp_path):
    """A stand-in whose angle rises by 7 degrees at each halving of the lift speed (the same
    scatter at every speed of one seed, 0.2 degrees): at half the speed the angle moves by
    +7.0 and the calibrated B3 by -7 / 60 (the stand-in's slope, 60 degrees per unit B3),
    at double by -7.0 and +7 / 60, to within the fitted slope's error (5 %: some 50 piles
    of 0.2 degrees pin the quadratic's slope to about 2 %); the report's first screen
    names the assumed speed and says that B3 leaves its interval."""
    def pile(task):
        result = seeded_pile(task, rho=0.0, sd=0.2)
        shift = -7.0 * math.log2(task.config["lift_speed_m_s"] / 0.01)
        for key in ("repose_angle_deg", "repose_angle_azimuthal_deg"):
            result[0][key] += shift
        return result

    monkeypatch.setattr(ex, "run_task", pile)
    monkeypatch.setattr(Campaign, "_warm_up", lambda self: None)
    config = CampaignConfig.model_validate({
        "skip": ["wall_restitution", "wall_static_friction", "wall_rolling_friction"],
        "targets": {"repose_angle_deg": 22.5},
        "particle": {**PARTICLE["replicated"], "lift_speed_piles": 3,
                     "verification_replicates": 3}})
    r = Campaign(config, tmp_path / "out", make_executor("serial")).run()
    lift = r.stages.particle.lift_speed
    b3 = r.particle_particle.rolling_friction
    assert r.protocol["lift_speed_m_s"] == 0.01 and r.protocol["lift_speed_source"] == "default"
    for sh, sign in zip(lift.speeds, (1, -1), strict=True):
        assert sh.shift_deg == pytest.approx(7.0 * sign, abs=1e-9)
        assert sh.rolling_friction - b3 == pytest.approx(-sign * 7.0 / 60.0, rel=0.05)
        assert sh.beyond_interval
    from demcal.report import build_report

    text = build_report(tmp_path / "out").read_text()
    assert "lifted at 0.01 m/s" in text and "moves the calibrated B3 beyond its interval" in text
