"""The command line: help, version, properties (table, JSON, files) and its error contract."""

import json
import math
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from demcal import __version__
from demcal.cli import app
from demcal.doe.designs import Design
from demcal.io.export import CalibratedSet
from demcal.materials import load_material
from tests.cli_output import cell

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
    # each figure in its own row and column: the paper's 7.1 mm, 95.1 %, 32.4 MPa
    assert cell(result.output, "Equivalent diameter", 1) == "7.122"
    assert cell(result.output, "Sphericity", 1) == "95.09"
    assert cell(result.output, "Shear modulus", 1) == "32.4"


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
    # atan 0.05 = 2.862 deg plus the 1 mm/s criterion's lag at 0.5 deg/s, 0.09 deg
    assert float(cell(result.output, "0", 1)) == pytest.approx(2.862 + 0.090, abs=0.02)


@pytest.mark.parametrize(("args", "message"), [
    (["experiment", "fly"],
     "experiment 'fly': unknown (allowed: drop, slide, roll, repose, discharge, collision)"),
    (["experiment", "drop", "--e", "1.5"], "wall_restitution = 1.5"),
    (["experiment", "drop", "--e", "high"], "--e 'high': must be a number"),
    (["experiment", "drop", "--colour", "red"], "option --colour: unknown for drop"),
    (["experiment", "drop", "--release-height-mm", "-3"], "release_height_mm = '-3'"),
    (["experiment", "drop", "--replicates", "0"],
     "--replicates 0: must be a number from 1 to 1000"),
    (["experiment", "drop", "--vtk-every", "0"],
     "--vtk-every 0: must be a number from 1 to 1e+09 steps"),
    (["report", "/nonexistent/campaign"], "/nonexistent/campaign: no results.json"),
    (["export", "/nonexistent/campaign"], "/nonexistent/campaign: no results.json"),
])
def test_experiment_bad_input_is_one_line_and_exit_2(args, message):
    result = runner.invoke(app, args)
    assert result.exit_code == 2
    assert message in result.output and "Traceback" not in result.output


def test_experiment_vtk_writes_the_series_and_the_pile(tmp_path):
    import meshio

    from demcal.io.tables import read_csv_columns
    from demcal.io.vtk import read_pvd

    result = runner.invoke(app, ["experiment", "repose", "--cylinder-height-mm", "30",
                                 "--lift-speed-m-s", "0.1", "--vtk", str(tmp_path / "vtk"),
                                 "--vtk-every", "5000", "--pile-csv", str(tmp_path / "p.csv"),
                                 "--json"])
    assert result.exit_code == 0, result.output
    frames = read_pvd(tmp_path / "vtk" / "particles.pvd")
    assert len(frames) >= 5 and len(read_pvd(tmp_path / "vtk" / "walls.pvd")) == len(frames)
    assert (tmp_path / "p.csv").read_text() == (tmp_path / "vtk" / "pile.csv").read_text()
    pile = read_csv_columns(tmp_path / "p.csv")
    assert pile["x_mm"].size == json.loads(result.stdout)[0]["n_on_plate"]
    assert np.all(pile["radius_mm"] > 3.0)
    last = meshio.read(frames[-1][1])
    assert last.points.shape[1] == 3 and "radius" in last.point_data


def test_export_prints_or_writes_each_format(tiny_chain, tmp_path):
    out = tmp_path / "out"
    shutil.copytree(tiny_chain, out)
    calibrated = CalibratedSet.from_campaign(out)  # the writers: tests/io/test_export.py
    for fmt, name in (("liggghts", "calibrated.liggghts"), ("yade", "calibrated.py"),
                      ("edem", "calibrated.csv"), ("json", "calibrated.json")):
        result = runner.invoke(app, ["export", str(out), "--to", fmt])
        assert result.exit_code == 0, result.output
        assert (out / name).read_text() == calibrated.write(fmt)
    result = runner.invoke(app, ["export", str(out), "--to", "json", "--file", "-"])
    assert json.loads(result.stdout)["format"] == "demcal-calibration"
    set_path = tmp_path / "set.json"
    set_path.write_text(result.stdout)
    result = runner.invoke(app, ["experiment", "drop", "--calibrated", str(set_path),
                                 "--json"])
    e = json.loads((out / "results.json").read_text())["particle_wall"]["restitution"]
    assert json.loads(result.stdout)[0]["params"]["wall_restitution"] == e
    result = runner.invoke(app, ["export", str(out), "--to", "abaqus"])
    assert result.exit_code == 2 and "allowed liggghts, yade, edem, json" in result.output


def test_measure_photos_one_line_each_a_bad_file_does_not_stop_the_others(tmp_path):
    import imageio.v3 as iio
    from skimage.util import img_as_ubyte

    from tests.imaging.synthetic import heap_photo

    paths = []
    for k, angle in enumerate((24.0, 26.0)):
        image, _ = heap_photo(angle, seed=k)
        paths.append(tmp_path / f"view{k}.png")
        iio.imwrite(paths[-1], img_as_ubyte(image))
    bad = tmp_path / "bad.png"
    bad.write_text("no")
    args = ["measure", str(paths[0]), str(bad), str(paths[1])]
    result = runner.invoke(app, [*args, "--json", "--plot", str(tmp_path / "d.png")])
    assert result.exit_code == 2  # one photo failed
    data = json.loads(result.stdout)
    assert [p["file"] for p in data["photos"]] == [str(p) for p in (paths[0], bad, paths[1])]
    assert "not an image" in data["photos"][1]["error"]
    assert data["n"] == 2 and data["mean_deg"] == pytest.approx(25.0, abs=0.4)
    assert data["std_deg"] == pytest.approx(np.std([24, 26], ddof=1), abs=0.4)
    # the two measured photos side by side: 2 panels of 6 x 4.5 inches at 100 dpi
    drawn = iio.imread(tmp_path / "d.png")
    assert drawn.shape[:2] == (450, 1200) and drawn.std() > 10  # not a blank canvas
    result = runner.invoke(app, ["measure", str(paths[0])])
    assert result.exit_code == 0 and "angle 24." in result.stdout
    assert "mean 24." in result.stdout
    for option, message in ((["--band", "0.3"], "--band '0.3': expected 2 finite numbers"),
                            (["--band", "0.8:0.2"], "--band 0.8:0.2: need 0 <= LOW < HIGH"),
                            (["--threshold", "3"], "--threshold 3.0: must be in (0, 1)"),
                            (["--plot", "/nonexistent/d.png"], "--plot /nonexistent/d.png")):
        result = runner.invoke(app, ["measure", str(paths[0]), *option])
        assert result.exit_code == 2 and message in result.output, result.output


ROOT_DIR = Path(__file__).resolve().parents[2]
TABLE6 = str(ROOT_DIR / "examples" / "doe" / "chen2024_table6.csv")
LEVELS = ["--factor", "B1=0.25:0.45", "--factor", "B2=0.25:0.35", "--factor", "B3=0.05:0.11"]


def test_doe_analyze_prints_the_papers_anova_and_json():
    result = runner.invoke(app, ["doe", "analyze", TABLE6, "--response", "angle", *LEVELS])
    assert result.exit_code == 0, result.output
    # the paper's Table 7: model F 56.32, lack of fit F 0.9321, R^2 0.9807
    assert cell(result.output, "Model", 4) == "56.32"
    assert cell(result.output, "Lack of Fit", 4) == "0.9321"
    assert cell(result.output, "B3", 5) == "< 0.0001"
    assert " R² 0.9807 " in " ".join(result.output.split())
    result = runner.invoke(app, ["doe", "analyze", TABLE6, "--response", "angle", *LEVELS,
                                 "--json"])
    out = json.loads(result.output)
    assert {r["source"] for r in out["anova"]} >= {"Model", "Lack of Fit", "Cor Total"}
    assert set(out["fit"]) == {"r2", "r2_adj", "r2_pred", "press", "adeq_precision", "std_dev",
                               "mean", "cv_percent"}
    assert round(out["coefficients_coded"]["B3"], 2) == 2.73
    assert "B2*B3" in out["coefficients_actual"]
    # without levels each factor is centred on its range: the ANOVA is the same
    plain = json.loads(runner.invoke(app, ["doe", "analyze", TABLE6, "--response", "angle",
                                           "--json"]).output)
    assert [r["sum_sq"] for r in plain["anova"]] == pytest.approx(
        [r["sum_sq"] for r in out["anova"]])


def test_doe_design_ccd_to_csv(tmp_path):
    result = runner.invoke(app, ["doe", "design", "ccd", *LEVELS, "--seed", "3", "--out",
                                 str(tmp_path / "ccd.csv")])
    assert result.exit_code == 0, result.output
    assert "20 runs" in result.output and "1.682" in result.output
    lines = (tmp_path / "ccd.csv").read_text().splitlines()
    assert lines[0] == "std,run,B1,B2,B3,B1_coded,B2_coded,B3_coded" and len(lines) == 21


def test_doe_design_three_level_and_an_augmented_fraction(tmp_path):
    result = runner.invoke(app, ["doe", "design", "three-level", *LEVELS, "--center", "2"])
    assert result.exit_code == 0 and "three_level_factorial: 29 runs" in result.output
    five = [f"--factor={n}=0:1" for n in "ABCDE"]
    result = runner.invoke(app, ["doe", "design", "fractional", *five, "--generator",
                                 "a b c d abcd", "--augment", "--center", "4", "--out",
                                 str(tmp_path / "ccd.csv")])
    assert result.exit_code == 0, result.output
    d = Design.from_csv(tmp_path / "ccd.csv")
    # 16 fraction runs in block 1; 10 axial points at the rotatable 16^(1/4) = 2 and 4
    # centre points in block 2
    assert d.runs == 30 and sorted(set(d.blocks)) == ["1", "2"]
    assert (d.blocks == "2").sum() == 14 and np.abs(d.coded).max() == pytest.approx(2.0)


@pytest.mark.parametrize(("args", "message"), [
    (["doe", "design", "star", "--factor", "A=0:1"], "design 'star': allowed"),
    (["doe", "design", "ccd", "--factor", "A=0:1", "--factor", "B=0:1", "--augment"],
     "--augment: applies to factorial and fractional designs, not 'ccd'"),
    (["doe", "design", "ccd", "--factor", "A=0-1"], "expected NAME=LOW:HIGH"),
    (["doe", "analyze", TABLE6, "--response", "height"], "no column 'height'"),
    (["doe", "analyze", TABLE6, "--response", "angle", "--model", "cubic"], "allowed linear"),
    (["doe", "analyze", "nowhere.csv", "--response", "angle"], "file not found"),
])
def test_doe_bad_input_is_one_line_and_exit_2(args, message):
    result = runner.invoke(app, args)
    assert result.exit_code == 2, result.output
    assert message in result.output and "Traceback" not in result.output


def test_doe_analyze_refuses_non_numeric_cells_and_too_few_runs(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("A,B,y\n0,1,2\n1,x,3\n")
    result = runner.invoke(app, ["doe", "analyze", str(bad), "--response", "y"])
    assert result.exit_code == 2
    assert "line 3, column 'B': 'x' is not a finite number" in result.output
    few = tmp_path / "few.csv"
    few.write_text("A,B,y\n0,0,1\n1,0,2\n0,1,3\n1,1,4\n")
    result = runner.invoke(app, ["doe", "analyze", str(few), "--response", "y"])
    assert result.exit_code == 2 and "need more than 4 runs" in result.output


def test_doe_analyze_blocks_and_lack_of_fit(tmp_path):
    rows = Path(TABLE6).read_text().splitlines()[1:]  # below the comment line
    blocked = tmp_path / "blocked.csv"
    head, data = rows[0], rows[1:]
    blocked.write_text("\n".join([head + ",block", *(r + (",1" if i < 10 else ",2")
                                                      for i, r in enumerate(data))]))
    out = json.loads(runner.invoke(app, ["doe", "analyze", str(blocked), "--response", "angle",
                                         "--block", "block", "--json"]).output)
    assert out["anova"][0]["source"] == "Block" and out["anova"][0]["df"] == 1
    few = tmp_path / "noreps.csv"
    few.write_text("A,B,y\n-1,-1,1\n1,-1,2\n-1,1,3\n1,1,5\n0,1,4\n")
    result = runner.invoke(app, ["doe", "analyze", str(few), "--response", "y", "--model",
                                 "linear", "--lack-of-fit"])
    assert result.exit_code == 2 and "no design point is replicated" in result.output


def test_engine_warm_up_lists_each_loop_and_the_cache():
    result = runner.invoke(app, ["engine", "warm-up", "--threads", "1", "--kind", "sphere",
                                 "--kind", "clump", "--law", "standard"])
    assert result.exit_code == 0, result.output
    out = " ".join(result.stdout.split())
    assert "│ sphere │" in out and "│ clump │" in out and "│ pile │" not in out
    assert re.search(r"2 loops ready in [\d.]+ s, [\d.]+ s of it compiling", out), out
    assert "demcal-engine-" in out


def test_properties_and_materials_show_the_grain():
    """A record written with --spheres 4 carries four members at the bean's size, each
    inside it; materials --json gives every particle material's grain."""
    result = runner.invoke(app, ["properties", "--json", "--spheres", "4"])
    assert result.exit_code == 0, result.output
    grain = json.loads(result.stdout)["grain"]
    assert grain["how"] == "axes" and grain["spheres"] == 4
    d = (7.49 * 7.33 * 6.58) ** (1 / 3)  # the bench axes' equal-volume diameter, mm
    assert all(0 < m[3] < d / 2 for m in grain["members_mm"])  # each member inside the bean
    assert grain["volume_mm3"] == pytest.approx(math.pi / 6 * d**3, rel=1e-9)
    result = runner.invoke(app, ["materials", "--json"])
    assert result.exit_code == 0, result.output
    soy = next(m for m in json.loads(result.stdout)["materials"] if m["name"] == "soybean_sn29")
    assert soy["grain"]["members_mm"] == [[0.0, 0.0, 0.0, 3.55]]
