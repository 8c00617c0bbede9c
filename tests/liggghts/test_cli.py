"""``--engine liggghts`` on the command line: a run, and one-line errors with exit code 2."""

import json

import pytest
from typer.testing import CliRunner

from demcal.cli import app

runner = CliRunner()


def test_experiment_on_liggghts_reports_its_engine(liggghts):
    result = runner.invoke(app, ["experiment", "drop", "--engine", "liggghts",
                                 "--release-height-mm", "50", "--json"])
    assert result.exit_code == 0, result.output
    run = json.loads(result.output)[0]
    assert run["engine_version"].startswith("LIGGGHTS-PUBLIC")
    assert run["config"]["engine"] == "liggghts" and run["config"]["rolling_model"] == "epsd"
    assert run["restitution"] == pytest.approx(0.474, rel=0.05)


@pytest.mark.parametrize(("args", "env", "message"), [
    (["experiment", "drop", "--engine", "liggghts", "--rolling-model", "standard"], {},
     "rolling_model = 'standard': engine = 'liggghts' runs epsd, cdt_relative, epsd2"),
    (["experiment", "drop", "--engine", "liggghts"], {"DEMCAL_LIGGGHTS": "/nope/liggghts"},
     "apt-get install liggghts"),
    (["experiment", "repose", "--engine", "liggghts", "--vtk", "v"], {},
     "--vtk: snapshots are of the built-in engine"),
    (["experiment", "drop", "--mpi-ranks", "2"], {}, "mpi_ranks = 2: MPI is for engine"),
    (["calibrate", "--engine", "edem", "--out", "x"], {}, "engine = 'edem'"),
    (["calibrate", "--engine", "liggghts", "--out", "x"], {"DEMCAL_LIGGGHTS": "/nope/l"},
     "apt-get install liggghts"),
])
def test_engine_errors_are_one_line(tmp_path, monkeypatch, args, env, message):
    monkeypatch.chdir(tmp_path)
    for k, v in env.items():
        monkeypatch.setenv(k, v)
    result = runner.invoke(app, args)
    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and "Traceback" not in result.output
