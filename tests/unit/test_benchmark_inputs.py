"""benchmarks/engine.py: its LIGGGHTS side writes an input LIGGGHTS can read; its core
round-trip probe joins both threads."""

import sys
from pathlib import Path

import numba
import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))

import engine
import liggghts_side


def test_liggghts_input_carries_the_same_particles_walls_and_steps(tmp_path):
    case = engine.repose_case()
    script = liggghts_side.deck(case).write(tmp_path).read_text()
    data = (tmp_path / "particles.data").read_text().splitlines()
    start = data.index("Atoms") + 2
    atoms = np.array([[float(x) for x in line.split()] for line in data[start:]])
    assert atoms.shape == (case.n, 7)  # id type diameter density x y z: plain numbers
    assert np.allclose(atoms[:, 2], 2 * case.radii) and np.allclose(atoms[:, 4:], case.positions)
    assert f"{case.n} atoms" in data
    assert "pair_style gran model hertz tangential history rolling_friction cdt" in script
    assert ("coefficientRollingFriction peratomtypepair 2 0.074 0.0361 0.0361 0.0361"
            in script)
    assert script.count("\nrun ") == len(case.phases)
    assert "fix move1 all move/mesh mesh mesh1 linear 0.0 0.0 0.1" in script
    for k in (0, 1):
        assert (tmp_path / f"mesh{k}.stl").read_text().startswith("solid")  # ASCII STL


def test_core_round_trip_is_a_finite_time_when_both_threads_join():
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("one thread: no round trip to measure")
    ns = engine.core_round_trip_ns(200)
    assert np.isfinite(ns) and 1.0 < ns < 1e6  # both threads joined and passed the line
