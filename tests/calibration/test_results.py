"""results.json's schema (``CampaignResult``): a file of the earlier format loads, a new one
reads back as written, and a field it does not know is refused by name."""

import json
import shutil
from pathlib import Path

import pytest

from demcal.calibration.results import CampaignResult
from demcal.errors import ConfigError

# written by demcal 0.2.0 (commit 5147dc6, before the schema) on the tiny chain of
# tests/campaign_cases.py, replicated method
LEGACY = Path(__file__).parent / "data" / "results_0.2.0.json"


def _folder(tmp_path, raw=None) -> Path:
    folder = tmp_path / "campaign"
    folder.mkdir()
    if raw is None:
        shutil.copy(LEGACY, folder / "results.json")
    else:
        (folder / "results.json").write_text(json.dumps(raw))
    return folder


def test_a_results_file_of_the_earlier_format_loads(tmp_path):
    raw = json.loads(LEGACY.read_text())
    r = CampaignResult.read(_folder(tmp_path))
    assert r.runs.distinct is None  # not recorded then
    assert (r.runs.simulated, r.runs.reused, r.runs.wall_time_s) == (
        raw["simulations"], raw["reused_runs"], raw["wall_time_s"])
    assert r.particle_particle.model_dump() == raw["particle_particle"]
    particle = raw["stages"]["particle"]
    assert [p.angle_deg for p in r.stages.particle.runs] == [p["angle_deg"]
                                                             for p in particle["runs"]]
    assert [p.restitution for p in r.stages.particle.runs] == [p["restitution"]
                                                               for p in particle["runs"]]
    assert (r.stages.particle.refinement.steps[-1].half_width_deg
            == particle["refinement"]["steps"][-1]["half_width_deg"])
    assert r.stages.wall_rolling_friction.replicates == raw["stages"][
        "wall_rolling_friction"]["replicates"]
    assert r.verification.digests == raw["verification"]["digests"]
    assert r.campaign_config().seed == raw["config"]["seed"]


def test_written_it_reads_back_as_the_same_record(tmp_path):
    r = CampaignResult.read(_folder(tmp_path))
    r.write(tmp_path)
    written = json.loads((tmp_path / "results.json").read_text())
    assert "simulations" not in written and written["runs"]["simulated"] == r.runs.simulated
    assert CampaignResult.read(tmp_path) == r


@pytest.mark.parametrize(("edit", "message"), [
    (lambda raw: raw["stages"]["wall_restitution"].update(slope=1.0),
     r"stages\.wall_restitution\.slope"),
    (lambda raw: raw["particle_wall"].update(restitution="high"),
     r"particle_wall\.restitution"),
    (lambda raw: raw["stages"]["particle"]["refinement"].pop("met"),
     r"stages\.particle\.refinement\.met"),
])
def test_a_field_it_does_not_know_or_lacks_is_named(tmp_path, edit, message):
    raw = json.loads(LEGACY.read_text())
    edit(raw)
    with pytest.raises(ConfigError, match=message):
        CampaignResult.read(_folder(tmp_path, raw))
