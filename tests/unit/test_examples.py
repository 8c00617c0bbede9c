"""The examples run as written: the paper's campaign file is the built-in default, and the
user's-material campaign passes the whole campaign's check from the repository root."""

import os
from pathlib import Path

from typer.testing import CliRunner

from demcal.calibration import CampaignConfig, load_campaign
from demcal.cli import app

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"


def test_the_papers_campaign_file_is_the_built_in_default():
    assert load_campaign(EXAMPLES / "chen2024_soybean_sn29" / "campaign.toml") == \
        CampaignConfig()


def test_the_users_material_campaign_checks_out_and_writes_nothing(tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)  # its paths are relative to the repository root, as documented
    config = load_campaign(EXAMPLES / "my_material" / "campaign.toml")
    assert config.material == "measurements"
    assert os.path.isfile(config.measurements)
    out = tmp_path / "mine"
    result = CliRunner().invoke(app, ["calibrate", "examples/my_material/campaign.toml",
                                      "--out", str(out), "--check"])
    assert result.exit_code == 0, result.output
    assert "campaign checked" in result.stdout
    assert not out.exists()


def test_the_bayes_example_checks_out(tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)
    config = load_campaign(EXAMPLES / "bayes" / "campaign.toml")
    assert config.particle.method == "bayes"
    assert [r.name for r in config.particle.calibrated_responses()] == [
        "repose_angle_deg", "bulk_density_kg_m3"]
    result = CliRunner().invoke(app, ["calibrate", "examples/bayes/campaign.toml", "--out",
                                      str(tmp_path / "b"), "--check"])
    assert result.exit_code == 0, result.output


def test_the_multi_test_example_checks_out_on_its_bench_sheet(tmp_path, monkeypatch):
    """Three responses, their targets the twin's bench repeats (not the config's), the
    discharge on the bench's silo."""
    monkeypatch.chdir(ROOT)
    config = load_campaign(EXAMPLES / "multi_test" / "campaign.toml")
    assert [r.name for r in config.particle.calibrated_responses()] == [
        "repose_angle_azimuthal_deg", "discharge_rate_kg_s", "particle_restitution"]
    assert all(r.target is None for r in config.particle.calibrated_responses())
    result = CliRunner().invoke(app, ["calibrate", "examples/multi_test/campaign.toml",
                                      "--out", str(tmp_path / "m"), "--check"])
    assert result.exit_code == 0, result.output
