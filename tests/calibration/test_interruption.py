"""A campaign stopped from outside: its workers end with it, and what it stored resumes.

``kill -9`` of the coordinator gives it no chance to clean up: its workers must notice on
their own (the parent-death signal, a watchdog). SIGTERM and SIGINT are a request to stop:
the coordinator stops its workers, keeps the store and says how to resume.
"""

import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.campaign_cases import WALL_RUNS, run_campaign, tiny_config

pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(not Path("/proc/self/stat").exists(),
                                 reason="reads the process table from /proc (Linux)")]


def _table() -> dict[int, tuple[int, str]]:
    """pid -> (parent pid, state) of every process (Linux /proc)."""
    out = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:  # ended while we looked
                continue
            state, ppid = stat[stat.rindex(")") + 2:].split()[:2]
            out[int(entry.name)] = (int(ppid), state)
    return out


def _descendants(pid: int) -> set[int]:
    table, found, todo = _table(), set(), [pid]
    while todo:
        parent = todo.pop()
        children = {p for p, (pp, _) in table.items() if pp == parent}
        found |= children
        todo.extend(children)
    return found


def _alive(pids) -> set[int]:
    table = _table()
    return {p for p in pids if p in table and table[p][1] != "Z"}  # a zombie has ended


def _stored(out: Path) -> int:
    try:
        with sqlite3.connect(out / "runs.sqlite") as db:
            return db.execute("SELECT COUNT(*) FROM runs WHERE status = 'succeeded'"
                              ).fetchone()[0]
    except sqlite3.OperationalError:  # not there (or not set up) yet
        return 0


def _start(config: Path, out: Path, runs: int) -> tuple[subprocess.Popen, set[int]]:
    """``demcal calibrate`` on 2 worker processes, once ``runs`` runs are stored and both
    workers are up; the coordinator and its descendants (workers, resource tracker)."""
    proc = subprocess.Popen([sys.executable, "-m", "demcal.cli", "calibrate", str(config),
                             "--out", str(out), "--executor", "processes", "--workers", "2",
                             "--no-report"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 240
    while time.time() < deadline and proc.poll() is None:
        workers = _descendants(proc.pid)
        if _stored(out) >= runs and len(workers) >= 2:
            return proc, workers
        time.sleep(0.1)
    proc.kill()
    pytest.fail(f"the campaign did not store {runs} runs on 2 workers in time: "
                f"{proc.stderr.read() if proc.poll() is not None else 'still running'}")


def _gone_within(pids: set[int], seconds: float) -> set[int]:
    deadline = time.time() + seconds
    while _alive(pids) and time.time() < deadline:
        time.sleep(0.2)
    return _alive(pids)


def test_kill_9_of_the_coordinator_leaves_no_worker_alive(tmp_path):
    proc, workers = _start(tiny_config(tmp_path), tmp_path / "out", runs=2)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not _gone_within(workers, 10.0), "workers outlived their coordinator by 10 s"


def test_sigterm_stops_the_workers_keeps_the_store_and_it_resumes(tmp_path):
    config, out = tiny_config(tmp_path), tmp_path / "out"
    proc, workers = _start(config, out, runs=4)
    os.kill(proc.pid, signal.SIGTERM)
    code = proc.wait(timeout=30)
    message = proc.stderr.read().strip().splitlines()
    assert code == 128 + signal.SIGTERM
    assert message[-1].startswith("error: interrupted by SIGTERM")
    assert "run the same command again to resume" in message[-1]
    assert "Traceback" not in "\n".join(message)
    assert not _gone_within(workers, 5.0), "workers outlived a stopped campaign"
    kept = _stored(out)
    assert 4 <= kept < WALL_RUNS, "stopped too late to test a resume"
    results = run_campaign(config, out)
    assert _stored(out) == WALL_RUNS
    assert results.runs.simulated == WALL_RUNS - kept  # nothing stored is run again
    assert results.runs.reused >= kept and results.runs.distinct == WALL_RUNS
