"""What the campaign does when runs fail or the design misses its target, and how the run
store counts failures; the simulations are replaced by stand-ins that fail on purpose."""

import pytest

from demcal.calibration import Campaign, RunStore, load_campaign, make_executor
from demcal.calibration import executors as ex
from demcal.calibration.campaign import CampaignError

WALL_STAGES_BUT_DROP = 'skip = ["wall_static_friction", "wall_rolling_friction", "particle"]\n'
DROP_SWEEP = ("[wall]\nrestitution = {start = 0.40, stop = 0.60, step = 0.0666666666667, "
              "replicates = 1}\nverification_replicates = 1\n")
DROP_RUNS = 4 + 1  # the sweep's levels and the verification


def _campaign(tmp_path, text):
    tmp_path.mkdir(parents=True, exist_ok=True)
    path = tmp_path / "c.toml"
    path.write_text(text)
    return Campaign(load_campaign(path), tmp_path / "out", make_executor("serial"))


def test_the_store_counts_attempts_and_keeps_a_success(tmp_path):
    store = RunStore(tmp_path / "runs.sqlite")
    store.set_stage("s", 2)
    args = ("drop", "s", {"e": 0.5}, 7, {}, "v")
    store.record("a", *args, None, 0.1, error="boom")
    store.record("a", *args, None, 0.1, error="boom again")
    assert (store.get("a").status, store.get("a").attempts) == ("failed", 2)
    assert store.get("a").error == "boom again"
    store.record("a", *args, {"h": 1.0}, 0.2)
    store.record("a", *args, None, 0.1, error="late failure of another campaign")
    run = store.get("a")
    assert (run.status, run.attempts, run.result, run.error) == ("succeeded", 3, {"h": 1.0},
                                                                 None)
    store.record("b", *args, None, 0.1, error="x")
    assert store.stages() == [("s", 2, 1, 1)]
    store.close()


def test_a_run_that_fails_once_is_retried_and_one_that_fails_twice_stops_the_stage(
        tmp_path, monkeypatch):
    real, calls = ex.run_task, {}

    def flaky(task):  # the first attempt of every run fails, the second simulates
        calls[task.digest] = calls.get(task.digest, 0) + 1
        return real(task) if calls[task.digest] > 1 else (None, 0.0, "flaky: first try", {})

    monkeypatch.setattr(ex, "run_task", flaky)
    campaign = _campaign(tmp_path, WALL_STAGES_BUT_DROP + DROP_SWEEP)
    results = campaign.run()
    assert results.runs.simulated == DROP_RUNS and set(calls.values()) == {2}
    assert all(r.status == "succeeded" and r.attempts == 2 for r in campaign.store.runs())

    monkeypatch.setattr(ex, "run_task", lambda task: (None, 0.0, "broken: always", {}))
    campaign = _campaign(tmp_path / "again", WALL_STAGES_BUT_DROP + DROP_SWEEP)
    with pytest.raises(CampaignError, match=r"wall_restitution: 4 run\(s\) failed twice; "
                                            "first: broken: always"):
        campaign.run()
    runs = campaign.store.runs()
    assert len(runs) == 4 and all(r.status == "failed" and r.attempts == 2 for r in runs)


def _stand_in_pile(task):
    """A repose 'run' in no time: a valley along B3, 28 deg at its floor (B3 0.11, the
    middle of the default range) and steeper either side, the same in every direction."""
    angle = 28.0 + 1000.0 * (task.params["rolling_friction"] - 0.11) ** 2
    by = {d: angle for d in ("x", "y", "-x", "-y")}
    return ({"repose_angle_deg": angle, "repose_angle_azimuthal_deg": angle,
             "repose_angle_by_direction_deg": by, "n_filled": 400}, 0.0, None, {})


def test_a_ccd_that_does_not_bracket_the_target_is_a_clear_error(tmp_path, monkeypatch):
    """A target of 27 deg below the valley's floor: the climb's best level is the middle
    one, and no CCD run around it comes down to the target."""
    monkeypatch.setattr(ex, "run_task", _stand_in_pile)
    text = ('skip = ["wall_restitution", "wall_static_friction", "wall_rolling_friction"]\n'
            "[targets]\nrepose_angle_deg = 27\n"
            '[particle]\nmethod = "paper"\nlevels = 5\nccd = "face"\ncenter_points = 2\n')
    campaign = _campaign(tmp_path, text)
    with pytest.raises(CampaignError, match=r"particle: the CCD's angles 28\.00-\d+\.\d\d deg "
                                            r"do not bracket the target 27\.0 deg; widen"):
        campaign.run()
    # the climb's 5 levels and the face-centred CCD's 8 + 6 + 2 runs, each simulated once
    assert campaign.store.stages() == [("particle_ascent", 5, 5, 0), ("particle_ccd", 16, 16, 0)]
