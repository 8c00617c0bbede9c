"""The campaign end to end on tiny settings: every executor, resume after a kill, two
campaigns on one store, and invalid configs."""

import csv
import io
import json
import os
import re
import shutil
import signal
import sqlite3
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest
from scipy import stats
from typer.testing import CliRunner

from demcal.calibration import CampaignConfig, load_campaign
from demcal.cli import app
from demcal.errors import ConfigError
from demcal.io.tables import read_toml
from demcal.materials import Interaction
from demcal.materials.records import data_dir
from tests.campaign_cases import (
    LIFT_RUNS,
    PARTICLE_BUDGET,
    TINY,
    TINY_TARGET,
    WALL_RUNS,
    run_campaign,
    tiny_config,
)
from tests.cli_output import cell

pytestmark = pytest.mark.slow


def _rows(out) -> list[tuple]:
    with sqlite3.connect(out / "runs.sqlite") as db:
        return db.execute("SELECT digest, status FROM runs").fetchall()


def test_whole_chain_end_to_end_and_resumed(tiny_chain, tmp_path):
    out = tmp_path / "out"
    shutil.copytree(tiny_chain, out)
    results = json.loads((out / "results.json").read_text())
    assert results["complete"] and results["executor"] == "serial"
    for key in ("restitution", "static_friction", "rolling_friction"):
        assert 0 < results["particle_wall"][key] and 0 < results["particle_particle"][key]
    v = results["verification"]
    assert set(v) >= {"target_deg", "replicates_deg", "mean_deg", "mean_relative_error_percent",
                      "std_deg", "standard_error_deg", "ci95_deg",
                      "relative_error_of_mean_percent", "target_in_ci"}
    assert v["target_deg"] == TINY_TARGET and len(v["replicates_deg"]) == 2
    # the verification is a measurement: its mean and t interval from its piles (scipy)
    reps = v["replicates_deg"]
    low, high = stats.t.interval(0.95, len(reps) - 1, loc=np.mean(reps), scale=stats.sem(reps))
    assert v["mean_deg"] == pytest.approx(np.mean(reps), rel=1e-12)
    assert v["std_deg"] == pytest.approx(np.std(reps, ddof=1), rel=1e-12)
    assert v["ci95_deg"] == pytest.approx([low, high], rel=1e-12)
    assert v["target_in_ci"] == (low <= TINY_TARGET <= high)
    particle = results["stages"]["particle"]
    # the particle stage keeps to its budget (30), verification included
    assert particle["simulations"] == PARTICLE_BUDGET
    runs = results["runs"]
    assert runs["simulated"] == runs["distinct"] == len(_rows(out)) == \
        WALL_RUNS + PARTICLE_BUDGET + LIFT_RUNS
    assert runs["wall_time_s"] > 0
    _seeds(out, particle, v)
    # collapsed piles are left out of the fit, each with its reason
    excluded = particle["excluded"]
    assert excluded and all(r["collapsed"] and "left out" in r["reason"] for r in excluded)
    standing = [r for r in particle["runs"] if not r["collapsed"]]
    assert particle["anova"][-1]["df"] == len(standing) - 1  # Cor Total: the standing piles
    ref = particle["refinement"]
    assert ref["stopped"] == "budget" and not ref["met"]  # +-0.5 deg is far on tiny piles
    assert ref["added"] == len([r for r in particle["runs"]
                                if r["stage"] == "particle_refinement"])
    # the bench targets are met by the calibrated wall parameters within the sweep's fit
    stages = results["stages"]
    # the drop rebounds to e^2 H in free flight (H = 250 mm) and e_v is within 0.05 % of e
    # at this height, so the quadratic curve through the sweep inverts to sqrt(h / H):
    # 0.2 % allows four times the drop's error
    h = stages["wall_restitution"]["target"]
    assert results["particle_wall"]["restitution"] == pytest.approx((h / 250.0) ** 0.5,
                                                                    rel=2e-3)
    assert stages["wall_restitution"]["verification_error_percent"] < 2.0
    # the model at the calibrated set meets the target (the optimiser's job, to its own
    # tolerance)
    assert particle["uncertainty"]["predicted_deg"] == pytest.approx(TINY_TARGET, abs=1e-3)
    assert stages["wall_rolling_friction"]["verification_error_percent"] < 5.0
    assert {p.name for p in (out / "tables").iterdir()} >= {
        "wall_restitution_sweep.csv", "particle_ascent.csv", "particle_ccd.csv",
        "particle_anova.csv", "particle_verification.csv"}
    records = read_toml(out / "interactions.toml")["interaction"]
    pairs = [Interaction.model_validate(r) for r in records]
    assert {p.materials for p in pairs} == {("acrylic", "soybean_sn29"),
                                            ("soybean_sn29", "soybean_sn29")}
    again = run_campaign(tiny_config(tmp_path, wall_only=False), out)
    # resumed on a finished store: nothing simulated, every run reused, and the results
    # still rest on all of them
    assert again.runs.simulated == 0
    assert again.runs.reused == runs["simulated"] + runs["reused"]
    assert again.runs.distinct == runs["distinct"] == len(_rows(out))
    assert again.particle_particle.model_dump() == results["particle_particle"]
    # every repose run kept its final pile, for the report
    repose = [d for d, in sqlite3.connect(out / "runs.sqlite").execute(
        "SELECT digest FROM runs WHERE experiment = 'repose'")]
    assert len(repose) == PARTICLE_BUDGET + LIFT_RUNS
    assert all((out / "arrays" / f"{d}.npz").is_file() for d in repose)


def _seeds(out, particle: dict, verification: dict) -> None:
    """The climb's piles on common seeds (one pile a level here: one seed for all five);
    every other design pile has a seed of its own; the verification's seeds are none of
    them, and the lift-speed check reruns the verification's."""
    climb = [s for s, in sqlite3.connect(out / "runs.sqlite").execute(
        "SELECT seed FROM runs WHERE stage = 'particle_ascent'")]
    assert len(climb) == 5 and len(set(climb)) == 1
    own = [r["seed"] for r in particle["runs"]]
    assert len(own) >= 10 and len(set(own)) == len(own)
    design = set(own) | set(climb)
    assert len(verification["seeds"]) == len(set(verification["seeds"])) == 2
    assert not design & set(verification["seeds"])
    lift = particle["lift_speed"]
    assert lift["piles"] == 2 and [s["factor"] for s in lift["speeds"]] == [0.5, 2.0]


def test_the_paper_method_is_the_single_run_chain(tmp_path):
    """method = "paper": one pile per point, every run its own seed, no refinement, the
    old result keys; the replicated method's extras are refused with it."""
    path = tmp_path / "paper.toml"
    # one tiny pile per level: the path starts where single tiny piles stand (below B2 0.5,
    # B3 0.2 some collapse), as the paper method has only its climb to step over them
    path.write_text(TINY.format(skip="", target=TINY_TARGET).replace(
        "replicates = 1\nbudget = 30\nbatch = 4\n", 'method = "paper"\n').replace(
        "static_friction = [0.30, 0.60]", "static_friction = [0.40, 0.70]").replace(
        "rolling_friction = [0.05, 0.35]", "rolling_friction = [0.10, 0.40]"))
    results = run_campaign(path, tmp_path / "out")
    particle = results.stages.particle
    assert particle.method == "paper" and particle.refinement is None
    assert results.runs.simulated == WALL_RUNS + 5 + 16 + 2 + LIFT_RUNS
    runs = particle.runs
    assert len(runs) == 16 and len({r.seed for r in runs}) == 16
    path.write_text('[particle]\nmethod = "paper"\nreplicates = 3\n')
    with pytest.raises(ConfigError, match="the paper method runs each point once"):
        load_campaign(path)


def test_the_whole_chain_on_worker_processes_matches_serial(tiny_chain, tmp_path):
    """Same seeds, same runs: the pool's campaign is the serial one, bit for bit."""
    serial = json.loads((tiny_chain / "results.json").read_text())
    pool = run_campaign(tiny_config(tmp_path, wall_only=False), tmp_path / "pool", "processes",
                        workers=2)
    for key in ("particle_wall", "particle_particle", "verification"):
        assert getattr(pool, key).model_dump() == serial[key]


def test_a_local_dask_cluster_of_two_workers_matches_serial(tmp_path):
    serial = run_campaign(tiny_config(tmp_path), tmp_path / "serial")
    dask = run_campaign(tiny_config(tmp_path), tmp_path / "dask", "dask", workers=2)
    assert dask.particle_wall == serial.particle_wall
    assert dask.runs.simulated == serial.runs.simulated == WALL_RUNS


def test_a_material_derived_from_bench_measurements(tmp_path):
    root = Path(__file__).resolve().parents[2]
    path = tmp_path / "mine.toml"
    bench = root / "examples" / "measurements" / "my_soybean.toml"
    path.write_text(f'material = "measurements"\nmeasurements = "{bench}"\n'
                    + TINY.format(skip='skip = ["particle"]', target=TINY_TARGET))
    results = run_campaign(path, tmp_path / "out")
    assert (tmp_path / "out" / "material.toml").exists()
    assert results.runs.simulated == WALL_RUNS
    assert 0.3 < results.particle_wall.restitution < 0.7


def _cli(config, out) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "demcal.cli", "calibrate", str(config),
                             "--out", str(out), "--executor", "serial"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def test_resume_after_sigkill_loses_and_repeats_nothing(tmp_path):
    out = tmp_path / "out"
    config = tiny_config(tmp_path)
    proc = _cli(config, out)
    deadline = time.time() + 120
    while time.time() < deadline:
        try:
            if (out / "runs.sqlite").exists() and len(_rows(out)) >= 6:
                break
        except sqlite3.OperationalError:  # the store is not there (or not set up) yet
            pass
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    before = {d for d, s in _rows(out) if s == "succeeded"}
    assert 6 <= len(before) < WALL_RUNS, "killed too late to test a resume"
    results = run_campaign(config, out)
    after = _rows(out)
    assert len(after) == len({d for d, _ in after}) == WALL_RUNS
    assert results.runs.simulated == WALL_RUNS - len(before)
    assert results.runs.reused >= len(before)
    assert results.runs.distinct == WALL_RUNS


def test_two_campaigns_on_one_store(tmp_path):
    out = tmp_path / "shared"
    config = tiny_config(tmp_path)
    procs = [_cli(config, out) for _ in range(2)]
    for p in procs:
        assert p.wait(timeout=300) == 0, p.stderr.read()
    rows = _rows(out)
    assert len(rows) == WALL_RUNS and all(s == "succeeded" for _, s in rows)
    results = json.loads((out / "results.json").read_text())
    alone = run_campaign(config, tmp_path / "alone")
    assert results["particle_wall"] == alone.particle_wall.model_dump()


@pytest.mark.parametrize(("text", "message"), [
    ("colour = 'red'", "colour"),
    ("skip = ['everything']", "skip ['everything']: allowed wall_restitution"),
    ("[wall]\nrestitution = {start = 0.6, stop = 0.4, step = 0.05}", "stop 0.4 must exceed"),
    ("[executor]\nkind = 'cloud'", "executor.kind"),
    ("[particle]\nlevels = 2", "particle.levels"),
    ("[experiments]\nfly = {speed = 1}", "experiments"),
    ("material = 'measurements'", "needs a measurements file"),
    ("[particle]\nbudget = 40", "budget = 40: the climb (7 levels), the CCD and the "
                                 "verification alone need 64"),
    ("[particle]\nmethod = 'best'", "particle.method"),
    ("[particle]\ntolerance_deg = 0", "particle.tolerance_deg"),
    ("[targets]\nrepose_angle_deg = 22.5\nrepose_angle_std_deg = 1.0",
     "repose_angle_std_deg and repose_angle_n go together"),
    ("[targets]\nrepose_angle_deg = [22.0, 23.0]\nrepose_angle_std_deg = 1.0\n"
     "repose_angle_n = 2", "need repose_angle_deg as one number"),
    ("[targets]\nrepose_angle_deg = [22.0, 95.0]", "repose_angle_deg"),
    ("[targets]\nrepose_angle_deg = []", "give at least one value"),
])
def test_invalid_configs_are_clear_errors(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=re.escape(message)):
        load_campaign(path)


def test_cli_init_writes_a_valid_template_and_bad_config_exits_2(tmp_path):
    from typer.testing import CliRunner

    from demcal.cli import app

    runner = CliRunner()
    template = tmp_path / "mine.toml"
    assert runner.invoke(app, ["calibrate", "--init", str(template)]).exit_code == 0
    assert load_campaign(template) == CampaignConfig(
        targets={"repose_angle_deg": 22.5, "repose_lift_speed_m_s": 0.01})
    bad = tmp_path / "bad.toml"
    bad.write_text("seed = -1\n")
    result = runner.invoke(app, ["calibrate", str(bad), "--out", str(tmp_path / "o")])
    assert result.exit_code == 2 and "seed" in result.output and "Traceback" not in result.output
    result = runner.invoke(app, ["status", str(tmp_path / "nowhere")])
    assert result.exit_code == 2 and "not a campaign folder" in result.output


def test_the_bench_repose_angle_from_photos(tmp_path):
    import imageio.v3 as iio
    from skimage.util import img_as_ubyte

    from tests.imaging.synthetic import heap_photo

    photos = []
    for k, angle in enumerate((21.0, 23.0)):
        photos.append(tmp_path / f"p{k}.png")
        iio.imwrite(photos[-1], img_as_ubyte(heap_photo(angle, seed=k)[0]))
    skip = ('skip = ["wall_restitution", "wall_static_friction", "wall_rolling_friction", '
            '"particle"]')
    path = tmp_path / "photos.toml"
    path.write_text(f"{skip}\n[targets]\nrepose_photos = {[str(p) for p in photos]!r}\n"
                    .replace("'", '"'))
    results = run_campaign(path, tmp_path / "out")
    assert results.targets["repose_angle_deg"] == pytest.approx(22.0, abs=0.3)
    bad = tmp_path / "bad.toml"
    bad.write_text('[targets]\nrepose_angle_deg = 22.5\nrepose_photos = ["a.jpg"]\n')
    with pytest.raises(ConfigError, match="repose_angle_deg or repose_photos, not both"):
        load_campaign(bad)


def test_status_runs_and_materials_on_a_real_campaign(tiny_chain, tmp_path):
    """The reading commands against the store and the library read independently: the
    counts by SQL, the CSV's rows by digest, the material records by tomllib."""
    runner = CliRunner()
    result = runner.invoke(app, ["status", str(tiny_chain)])
    assert result.exit_code == 0, result.output
    with sqlite3.connect(tiny_chain / "runs.sqlite") as db:
        counts = db.execute("SELECT stage, COUNT(*), SUM(status = 'succeeded') FROM runs "
                            "GROUP BY stage").fetchall()
        digests = {d for (d,) in db.execute("SELECT digest FROM runs")}
    for stage, total, ok in counts:
        assert [cell(result.stdout, stage, k) for k in (2, 3)] == [str(ok), "0"], stage
        # planned: a reused run is planned, not stored
        assert int(cell(result.stdout, stage, 1)) >= total
    assert "finished: results.json written" in result.stdout

    result = runner.invoke(app, ["runs", str(tiny_chain), "--csv"])
    assert result.exit_code == 0
    table = list(csv.DictReader(io.StringIO(result.stdout)))
    assert len(table) == len(digests)
    assert {r["digest"] for r in table} == {d[:16] for d in digests}
    assert all(r["status"] == "succeeded" and r["attempts"] == "1" for r in table)

    result = runner.invoke(app, ["materials", "--json"])
    assert result.exit_code == 0
    shown = {m["name"]: m for m in json.loads(result.stdout)["materials"]}
    for path in data_dir().glob("*.toml"):
        if path.stem == "interactions":
            continue
        record = tomllib.loads(path.read_text())
        assert shown[record["name"]]["density"] == pytest.approx(record["density_kg_m3"],
                                                                 rel=1e-12)

    template = tmp_path / "mine.toml"
    template.write_text("# mine\n")
    result = runner.invoke(app, ["calibrate", "--init", str(template)])
    assert result.exit_code == 2 and "exists; not overwritten" in result.stderr
    assert template.read_text() == "# mine\n"
