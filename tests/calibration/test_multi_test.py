"""The particle stage on three bench tests at once, inside a real ``Campaign``, on stand-in
runs whose means are known (``stand_in``): the repose angle (B1, B2, B3 along a ridge),
a discharge rate that falls with B2 and a grain-on-grain restitution of about B1. Bench
targets at a true set, as a twin experiment: with all three, each method's intervals of
B1 and B2 hold the truth and are at most a third as wide as with the angle alone on the
same budget; every design point runs each test once; the bench file's repeats are the
targets when none are given."""

import pytest
from scipy import stats

from demcal.calibration import Campaign, CampaignConfig, make_executor
from demcal.calibration import executors as ex
from demcal.errors import ConfigError, DemcalError
from demcal.materials.records import data_dir
from demcal.report import build_report
from tests.calibration.stand_in import (
    angle,
    discharge_rate,
    particle_restitution,
    stand_in_pile,
)

# angle 22.5 there; inside the region of the chain's CCD (the climb's levels 1 to 3: B1
# 0.15-0.45, B2 0.20-0.35, B3 0.02-0.11), where its answer is sought
TRUE = (0.33, 0.28, (22.5 - 14.0 - 4.0 * 0.33 - 10.0 * 0.28) / 60.0)
BENCH = 10  # repeats of each bench test; their standard errors enter the targets
TARGETS = [
    {"name": "repose_angle_deg"},
    {"name": "discharge_rate_kg_s", "target": discharge_rate(*TRUE), "std": 0.002, "n": BENCH,
     "tolerance": 0.002},
    {"name": "particle_restitution", "target": particle_restitution(*TRUE), "std": 0.01,
     "n": BENCH, "tolerance": 0.01},
]
PARTICLE = {
    "replicated": {"levels": 5, "ccd": "face", "center_points": 2, "budget": 80,
                   "verification_replicates": 3, "lift_speed_piles": 0},
    "bayes": {"initial": 8, "budget": 34, "batch": 2, "verification_replicates": 3,
              "lift_speed_piles": 0},
}


@pytest.fixture
def stand_in(monkeypatch):
    monkeypatch.setattr(ex, "run_task", stand_in_pile)
    monkeypatch.setattr(Campaign, "_warm_up", lambda self: None)  # no engine runs


def _campaign(tmp_path, method: str, responses=None, name="out", **extra):
    config = CampaignConfig.model_validate({
        "seed": 1, "skip": ["wall_restitution", "wall_static_friction",
                            "wall_rolling_friction"],
        "targets": {"repose_angle_deg": 22.5, "repose_angle_std_deg": 1.0,
                    "repose_angle_n": BENCH},
        "particle": {"method": method, **PARTICLE[method],
                     **({"responses": responses} if responses else {})}, **extra})
    return Campaign(config, tmp_path / name, make_executor("serial")).run()


def _intervals(result):
    return {n: p.interval95 for n, p in
            result.stages.particle.identifiability.parameters.items()}


@pytest.mark.parametrize("method", ["replicated", "bayes"])
def test_three_tests_pin_b1_and_b2_that_the_angle_leaves_free(stand_in, tmp_path, method):
    """B1's band is where the restitution meets its target within t sqrt(se_fit^2 +
    se_target^2): from the bench's standard error alone, 2 t(9) (0.01 / sqrt 10) / 0.98 wide
    in B1, and B2's from the rate's, 2 t(9) (0.002 / sqrt 10) / 0.1. The central 95 % of
    the sets in the band is at least 0.95 x 0.87 of that (t falls to 1.96 at the Welch
    degrees of freedom) and, with a fit's error up to the target's own, at most twice it.
    Alone, the angle leaves B1 and B2 to the ranges searched: the bayes method's whole
    ranges (a third of them is the criterion), the chain's CCD region (already a third of
    them: half of it)."""
    alone = _intervals(_campaign(tmp_path, method, name="alone"))
    three = _campaign(tmp_path, method, TARGETS, name="three")
    joint = _intervals(three)
    t9 = stats.t.ppf(0.975, BENCH - 1)
    band = {"restitution": 2 * t9 * 0.01 / BENCH ** 0.5 / 0.98,
            "static_friction": 2 * t9 * 0.002 / BENCH ** 0.5 / 0.1}
    for j, name in enumerate(("restitution", "static_friction")):
        lo, hi = joint[name]
        assert lo <= TRUE[j] <= hi, (name, joint[name], TRUE[j])
        width, before = hi - lo, alone[name][1] - alone[name][0]
        assert 0.8 * band[name] <= width <= 2.0 * band[name], (name, width, band[name])
        assert width <= before / (3 if method == "bayes" else 2), (name, width, before)
    lo, hi = joint["rolling_friction"]
    assert lo <= TRUE[2] <= hi
    # every design point ran each test once: as many discharges and collisions as piles
    stage = three.stages.particle
    assert stage.tests == ["repose", "collision", "discharge"]
    assert stage.runs and all(set(r.responses) == {t["name"] for t in TARGETS}
                              for r in stage.runs)
    # the verification measured each response at the calibrated set, and the report
    # shows each test's target, prediction and verification
    assert set(three.verification.responses) >= {"discharge_rate_kg_s",
                                                 "particle_restitution"}
    text = build_report(tmp_path / "three").read_text()
    assert "Bench tests" in text and "discharge_rate_kg_s" in text
    assert "B1 is pinned by these tests" in text


def test_the_bench_files_repeats_are_the_targets(stand_in, tmp_path):
    """A bench file with discharge and pendulum repeats and no targets in the config: the
    particle stage's targets are those repeats' means, with their standard errors."""
    bench = tmp_path / "bench.toml"
    bench.write_text((data_dir() / "bench" / "soybean_sn29.toml").read_text() + """
[discharge]
rate_g_s = [150.0, 152.0, 153.0, 155.0]
silo_diameter_mm = 80.0
orifice_diameter_mm = 30.0
fill_height_mm = 90.0

[collision]
restitution = [0.42, 0.44, 0.43]
""")
    responses = [{"name": "repose_angle_deg"},
                 {"name": "discharge_rate_kg_s", "tolerance": 0.002},
                 {"name": "particle_restitution", "tolerance": 0.01}]
    r = _campaign(tmp_path, "bayes", responses, measurements=str(bench))
    assert r.targets["discharge_rate_kg_s"] == pytest.approx(0.1525)
    assert r.targets["particle_restitution"] == pytest.approx(0.43)
    b = {x.name: x for x in r.stages.particle.bayes.responses}
    # 4 repeats 0.150, 0.152, 0.153, 0.155 kg/s: sd 0.002082, se 0.001041
    assert b["discharge_rate_kg_s"].target_standard_error == pytest.approx(0.0010408, rel=1e-4)
    # the simulated discharge ran the bench's silo and orifice
    discharge = r.config["experiments"]["discharge"]
    assert (discharge["silo_diameter_mm"], discharge["orifice_diameter_mm"],
            discharge["fill_height_mm"]) == (80.0, 30.0, 90.0)


def test_a_set_up_that_differs_from_the_bench_is_refused(stand_in, tmp_path):
    bench = tmp_path / "bench.toml"
    bench.write_text((data_dir() / "bench" / "soybean_sn29.toml").read_text() + """
[discharge]
rate_g_s = [150.0]
silo_diameter_mm = 80.0
orifice_diameter_mm = 30.0
fill_height_mm = 90.0
""")
    with pytest.raises(ConfigError, match=r"experiments\.discharge\.orifice_diameter_mm = 40\.0"):
        _campaign(tmp_path, "bayes", [{"name": "repose_angle_deg"},
                                      {"name": "discharge_rate_kg_s", "tolerance": 0.002}],
                  measurements=str(bench),
                  experiments={"discharge": {"orifice_diameter_mm": 40.0}})


@pytest.mark.parametrize("responses, message", [
    ([{"name": "discharge_rate_kg_s", "target": 0.15, "tolerance": 0.002}],
     "include a repose angle"),
    ([{"name": "repose_angle_deg"}, {"name": "discharge_rate_kg_s", "target": 0.15}],
     "give its tolerance"),
])
def test_bad_response_lists_are_refused_before_any_run(responses, message):
    with pytest.raises(ValueError, match=message):
        CampaignConfig.model_validate({"particle": {"method": "bayes",
                                                    "responses": responses}})


def test_a_response_without_a_bench_target_is_refused_before_any_run(stand_in, tmp_path):
    with pytest.raises((ConfigError, DemcalError), match="no target for discharge_rate_kg_s"):
        _campaign(tmp_path, "bayes", [{"name": "repose_angle_deg"},
                                      {"name": "discharge_rate_kg_s", "tolerance": 0.002}])
    assert not (tmp_path / "out" / "runs.sqlite").exists()


def test_the_paper_method_takes_the_angle_alone():
    with pytest.raises(ValueError, match="the paper method fits the repose angle alone"):
        CampaignConfig.model_validate({"particle": {"method": "paper",
                                                    "responses": TARGETS}})


def test_the_stand_ins_truth_meets_the_targets():
    assert angle(*TRUE) == pytest.approx(22.5)


def test_the_angle_need_not_come_first_among_the_responses(stand_in, tmp_path):
    """The chain's statements about the angle (its interval at the set, the prediction the
    verification is read against) come from the angle's own quadratic wherever the angle
    stands in the list, not from the first response's."""
    r = _campaign(tmp_path, "replicated", [*TARGETS[1:], TARGETS[0]])
    u = r.stages.particle.uncertainty
    assert u.ci95_deg[0] <= u.predicted_deg <= u.ci95_deg[1]
    assert u.predicted_deg == pytest.approx(22.5, abs=1.0)
    assert r.verification.predicted_deg == pytest.approx(22.5, abs=1.0)
