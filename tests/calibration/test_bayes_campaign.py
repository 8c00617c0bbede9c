"""The bayes method as a campaign runs it: on a stand-in pile (``stand_in``), its
results.json and posterior file, the report, a resume after kill -9 that reaches the same
answer, a second response, and its config's errors."""

import csv
import json
import os
import re
import signal
import sqlite3
import subprocess
import sys
import time

import numpy as np
import pytest

from demcal.calibration import Campaign, load_campaign, make_executor
from demcal.calibration import executors as ex
from demcal.errors import ConfigError
from tests.calibration.stand_in import FLAT_BELOW, angle, stand_in_pile

BAYES = """
skip = ["wall_restitution", "wall_static_friction", "wall_rolling_friction"]
seed = 3
[targets]
repose_angle_deg = 22.5
[particle]
method = "bayes"
initial = 8
budget = 30
batch = 2
verification_replicates = 4
tolerance_deg = 0.3
{extra}
"""


def _run(tmp_path, extra="", name="out"):
    path = tmp_path / f"{name}.toml"
    path.write_text(BAYES.format(extra=extra))
    return Campaign(load_campaign(path), tmp_path / name, make_executor("serial")).run(), path


@pytest.fixture
def stand_in(monkeypatch):
    monkeypatch.setattr(ex, "run_task", stand_in_pile)


def test_a_bayes_campaign_writes_its_posterior_and_resumes_to_the_same_answer(
        stand_in, tmp_path):
    results, _ = _run(tmp_path)
    particle = results.stages.particle
    b = particle.bayes
    assert particle.method == "bayes" and b.batch == 2 and b.initial == 8
    assert particle.simulations == len(particle.runs) + 4 <= 30
    # the chosen set meets the target on the stand-in's own mean, within the interval the
    # method states for it (plus the stand-in's rounding of parameters to 9 digits)
    p = results.particle_particle
    half = (b.responses[0].ci95[1] - b.responses[0].ci95[0]) / 2
    true = angle(p.restitution, p.static_friction, p.rolling_friction)
    assert abs(true - 22.5) <= max(half, 0.05) * 1.5, (true, half)
    assert p.rolling_friction >= FLAT_BELOW  # never where piles ran flat
    post = results.posterior
    with open(tmp_path / "out" / post.samples_file) as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["restitution", "static_friction", "rolling_friction"]
    samples = np.array(rows[1:], dtype=float)
    assert samples.shape == (post.draws, 3)
    for j, name in enumerate(rows[0]):
        lo, hi = getattr(results.campaign_config().particle, name)
        assert lo <= samples[:, j].min() and samples[:, j].max() <= hi
        assert post.ci95[name][0] <= post.mean[name] <= post.ci95[name][1]
    # the draws lie on the target's ridge: their true mean angle is the target, up to what
    # 26 piles of 1 degree scatter tell (the interval at the chosen set is about +-0.9;
    # away from the runs the surrogate knows less): few draws 2 degrees or more off
    a = angle(*samples.T)
    assert abs(np.mean(a) - 22.5) < 0.5 and np.mean(np.abs(a - 22.5) < 2.0) > 0.9
    # no draw where piles ran flat: the classifier's border is as sharp as the piles near
    # it show, so a draw below the stand-in's border (B3 0.04) lies in the gap the runs
    # leave between the highest flat pile and the lowest standing one above it
    flat = [r.rolling_friction for r in particle.runs if r.collapsed]
    assert flat, "the stand-in should have run flat somewhere"
    standing = min(r.rolling_friction for r in particle.runs
                   if not r.collapsed and r.rolling_friction > max(flat))
    below = samples[samples[:, 2] < FLAT_BELOW, 2]
    assert below.size == 0 or (below.min() > max(flat) and standing > FLAT_BELOW)
    assert results.verification.target_deg == 22.5
    # a second invocation reuses every run and reaches the very same answer
    again, _ = _run(tmp_path)
    assert again.runs.simulated == 0
    assert again.particle_particle == results.particle_particle
    assert again.posterior == results.posterior


def test_the_report_shows_the_design_and_the_posterior(stand_in, tmp_path):
    from demcal.report import build_report

    _run(tmp_path)
    text = build_report(tmp_path / "out").read_text()
    for part in ("Bayesian calibration: the sequential design", "The posterior of B1, B2, B3",
                 "a ridge through the ranges", "effective samples", "What the tests pin"):
        assert part in text, part
    for fig in ("bayes_runs", "bayes_convergence", "posterior_corner"):
        assert (tmp_path / "out" / "figures" / f"{fig}.png").is_file()


def test_a_second_response_on_another_parameter_narrows_the_posterior(stand_in, tmp_path):
    """The bulk density depends on B2 alone: with it, B2's interval narrows to what the
    density pins (700 - 200 B2 = 640 +- 2: B2 = 0.30 +- ~0.02)."""
    one, _ = _run(tmp_path, name="one")
    two, _ = _run(tmp_path, name="two", extra='responses = [{name = "repose_angle_deg"}, '
                  '{name = "bulk_density_kg_m3", target = 640.0, tolerance = 2.0}]')
    w1 = np.diff(one.posterior.ci95["static_friction"])[0]
    w2 = np.diff(two.posterior.ci95["static_friction"])[0]
    assert w2 < 0.5 * w1, (w1, w2)
    assert two.posterior.ci95["static_friction"][0] <= 0.30 <= \
        two.posterior.ci95["static_friction"][1]
    assert "bulk_density_kg_m3" in two.verification.responses
    # the identifiability report says the same: B2 pinned once the density is a target
    once, twice = (r.stages.particle.identifiability.parameters["static_friction"].verdict
                   for r in (one, two))
    assert twice == "pinned" and once != "pinned", (once, twice)


@pytest.mark.slow
def test_kill_9_mid_method_resumes_to_the_same_answer(stand_in, tmp_path):
    path = tmp_path / "c.toml"
    path.write_text(BAYES.format(extra=""))
    out = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "tests.calibration.stand_in", str(path),
                             str(out)], stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None:
        try:
            with sqlite3.connect(out / "runs.sqlite") as db:
                if db.execute("SELECT COUNT(*) FROM runs").fetchone()[0] >= 14:
                    break
        except sqlite3.OperationalError:  # not there yet
            pass
        time.sleep(0.02)
    assert proc.poll() is None, f"finished before the kill: {proc.stderr.read()}"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    resumed = Campaign(load_campaign(path), out, make_executor("serial")).run()
    assert 14 <= resumed.runs.reused < resumed.runs.distinct
    alone, _ = _run(tmp_path, name="alone")
    assert resumed.particle_particle == alone.particle_particle
    assert resumed.posterior.mean == alone.posterior.mean


@pytest.mark.parametrize(("extra", "message"), [
    ('responses = [{name = "pile_height_mm", tolerance = 1.0}]',
     "response pile_height_mm: give its target (in mm)"),
    ('responses = [{name = "bulk_density_kg_m3", target = 700.0, tolerance = 5.0}]',
     "include a repose angle (repose_angle_azimuthal_deg or repose_angle_deg or "
     "repose_angle_image_deg)"),
    ('responses = [{name = "repose_angle_deg"}, {name = "repose_angle_deg"}]',
     "each response once"),
    ('responses = [{name = "weight"}]', "particle.responses.0.name"),
    ('responses = [{name = "repose_angle_deg", std = 0.5}]', "std and n go together"),
    ("initial = 60", "budget = 75: the Sobol start (initial = 60: 75 runs with its twins) and "
                     "the verification (10) need 85"),
])
def test_bad_bayes_configs_are_clear_errors(tmp_path, extra, message):
    path = tmp_path / "bad.toml"
    path.write_text(f'[particle]\nmethod = "bayes"\n{extra}\n')
    with pytest.raises(ConfigError, match=re.escape(message)):
        load_campaign(path)


def test_bayes_settings_on_another_method_are_refused(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('[particle]\nmethod = "replicated"\ninitial = 8\n')
    with pytest.raises(ConfigError, match=re.escape('initial: for method = "bayes" only')):
        load_campaign(path)


def test_results_json_names_the_posterior(stand_in, tmp_path):
    _run(tmp_path)
    raw = json.loads((tmp_path / "out" / "results.json").read_text())
    assert set(raw["posterior"]) >= {"samples_file", "mean", "std", "ci95"}
    assert set(raw["posterior"]["mean"]) == {"restitution", "static_friction",
                                             "rolling_friction"}


def test_the_cli_method_option_and_the_quick_preset(tmp_path):
    from typer.testing import CliRunner

    from demcal.cli import app

    out = CliRunner().invoke(app, ["calibrate", "--method", "bayes", "--quick", "--check",
                                   "--out", str(tmp_path / "o")])
    assert out.exit_code == 0, out.output
    assert "campaign checked" in out.output
    quick = load_campaign(None).model_copy(update={"particle": load_campaign(None).particle
                                                   .model_copy(update={"method": "bayes"})}
                                           ).quick().particle
    assert (quick.initial, quick.simulation_budget, quick.verification_piles) == (12, 32, 5)
    assert load_campaign(None).particle.simulation_budget == 150
