"""The command line: help, version, properties (table, JSON, files) and its error contract."""

import json
import shutil
import subprocess
import sys

import pytest
from typer.testing import CliRunner

from demcal import __version__
from demcal.cli import app
from demcal.materials import load_material

runner = CliRunner()


def test_help_and_version():
    result = runner.invoke(app, ["--help"])
    assert result.exit_code == 0 and "properties" in result.output
    result = runner.invoke(app, ["--version"])
    assert result.exit_code == 0 and result.output.strip() == f"demcal {__version__}"


def test_properties_default_is_sn29_beside_its_record():
    result = runner.invoke(app, ["properties"])
    assert result.exit_code == 0, result.output
    assert "Soybean SN29" in result.output
    assert "7.122" in result.output and "95.09" in result.output and "32.4" in result.output


def test_properties_json_is_machine_readable_with_units_in_names():
    result = runner.invoke(app, ["properties", "--json"])
    assert result.exit_code == 0
    data = json.loads(result.output)
    q = data["quantities"]
    assert data["material"] == "soybean_sn29"
    assert q["equivalent_diameter_mm"]["mean"] == pytest.approx(7.122, abs=5e-4)
    assert q["equivalent_diameter_mm"]["record"] == pytest.approx(7.1)
    assert q["shear_modulus_mpa"]["mean"] == pytest.approx(32.40, abs=5e-3)
    assert q["static_friction"]["mean"] == pytest.approx(0.4963, abs=1e-4)
    assert q["static_friction"]["record"] == 0.496


def test_properties_from_a_measurement_file_writes_a_record(examples_dir, tmp_path):
    out = tmp_path / "lot.toml"
    result = runner.invoke(app, ["properties", "-m", str(examples_dir / "my_soybean.csv"),
                                 "--write-material", str(out)])
    assert result.exit_code == 0, result.output
    assert "My soybean lot" in result.output
    assert load_material(out).name == "my_soybean"


@pytest.mark.parametrize(("args", "needle"), [
    (["properties", "-m", "missing.toml"], "missing.toml: file not found"),
    (["properties", "-m", "{bad}"], "density.density_kg_m3.0 = -3"),
])
def test_bad_input_is_one_line_on_stderr_and_exit_2(args, needle, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[density]\ndensity_kg_m3 = -3\n")
    args = [str(bad) if a == "{bad}" else a for a in args]
    result = runner.invoke(app, args)
    assert result.exit_code == 2
    assert needle in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    assert "Traceback" not in result.output + result.stderr


def test_console_script_exits_2_without_traceback(tmp_path):
    exe = shutil.which("demcal")
    cmd = [exe] if exe else [sys.executable, "-m", "demcal.cli"]
    proc = subprocess.run([*cmd, "properties", "-m", str(tmp_path / "nope.csv")],
                          capture_output=True, text=True, check=False)
    assert proc.returncode == 2
    assert proc.stderr.strip().startswith("error: ") and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    proc = subprocess.run([*cmd, "properties", "--no-such-flag"], capture_output=True,
                          text=True, check=False)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr


def test_experiment_drop_json_has_the_measured_values_per_replicate():
    result = runner.invoke(app, ["experiment", "drop", "--e", "0.5", "--replicates", "2",
                                 "--json"])
    assert result.exit_code == 0, result.output
    runs = json.loads(result.output)
    assert len(runs) == 2 and runs[0]["seed"] != runs[1]["seed"]
    for run in runs:
        assert run["rebound_height_mm"] == pytest.approx(62.5, rel=0.04)
        assert run["params"]["wall_restitution"] == 0.5
        assert {"n_particles", "steps", "wall_time_s", "seed", "digest"} <= set(run)


def test_experiment_table_and_config_options():
    result = runner.invoke(app, ["experiment", "roll", "--A3", "0.05", "--start-angle-deg",
                                 "2"])
    assert result.exit_code == 0, result.output
    assert "roll_angle_deg" in result.output and "2.9" in result.output


@pytest.mark.parametrize(("args", "message"), [
    (["experiment", "fly"], "experiment 'fly': unknown (allowed: drop, slide, roll, repose)"),
    (["experiment", "drop", "--e", "1.5"], "wall_restitution = 1.5"),
    (["experiment", "drop", "--e", "high"], "--e 'high': must be a number"),
    (["experiment", "drop", "--colour", "red"], "option --colour: unknown for drop"),
    (["experiment", "drop", "--release-height-mm", "-3"], "release_height_mm = '-3'"),
    (["experiment", "drop", "--replicates", "0"], "--replicates 0: must be >= 1"),
])
def test_experiment_bad_input_is_one_line_and_exit_2(args, message):
    result = runner.invoke(app, args)
    assert result.exit_code == 2
    assert message in result.output and "Traceback" not in result.output
