"""A new user's first commands: a fresh venv, a cold compile cache, each command a new
process.

Usage: python benchmarks/first_run.py [--no-calibrate] [--keep DIR]

Installs this checkout into a new virtual environment (pip's own download cache may help
the install; numba's cache starts empty: it lives in the installed package), then times, as
separate processes in the README's order:

- ``demcal experiment drop`` (the first run: it compiles the drop's step loop);
- the same again (a warm start: the loop loaded from the cache);
- ``demcal experiment repose`` (its compile included);
- ``demcal calibrate --quick`` (its compile is the warm-up before its runs, spread over its
  workers: the wall time of it, which the campaign logs).

Prints one table: step | process wall s | of it compiling, s | the issue's bound.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def timed(cmd: list[str], env: dict, cwd: Path) -> tuple[float, str]:
    t0 = time.perf_counter()
    out = subprocess.run(cmd, env=env, cwd=cwd, capture_output=True, text=True)
    seconds = time.perf_counter() - t0
    if out.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed ({out.returncode}):\n{out.stderr[-2000:]}")
    return seconds, out.stdout


def compiled_of(stdout: str) -> float:
    """The compile seconds of ``demcal experiment ... --json``'s replicates."""
    return sum(r["compile_time_s"] for r in json.loads(stdout))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-calibrate", action="store_true", help="skip calibrate --quick")
    parser.add_argument("--keep", type=Path, help="work in this folder and keep it")
    args = parser.parse_args()
    work = args.keep or Path(tempfile.mkdtemp(prefix="demcal-first-run-"))
    work.mkdir(parents=True, exist_ok=True)
    venv = work / "venv"
    env = {k: v for k, v in os.environ.items()
           if k not in ("NUMBA_CACHE_DIR", "VIRTUAL_ENV", "PYTHONPATH")}
    env["PATH"] = f"{venv / 'bin'}{os.pathsep}{env['PATH']}"
    rows = []
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    timed([str(venv / "bin" / "pip"), "install", "-q", str(ROOT)], env, work)
    rows.append(("pip install (fresh venv)", time.perf_counter() - t0, None, None))
    demcal = str(venv / "bin" / "demcal")
    for label, cmd, bound in (
            ("first demcal experiment drop", [demcal, "experiment", "drop", "--json"], 20.0),
            ("demcal experiment drop again (warm)", [demcal, "experiment", "drop", "--json"],
             3.0),
            ("first demcal experiment repose", [demcal, "experiment", "repose", "--json"],
             60.0)):
        seconds, out = timed(cmd, env, work)
        rows.append((label, seconds, compiled_of(out), bound))
    if not args.no_calibrate:
        seconds, _ = timed([demcal, "calibrate", "--quick", "--out", str(work / "quick"),
                            "--no-report"], env, work)
        log = (work / "quick" / "campaign.log").read_text()
        found = re.search(r"step loops ready in ([\d.]+) s", log)
        rows.append(("first demcal calibrate --quick", seconds,
                     float(found.group(1)) if found else float("nan"), 30.0))
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}; work folder {work}")
    print("| step | process wall s | compiling s | bound |")
    print("| --- | --- | --- | --- |")
    for label, seconds, compiled, bound in rows:
        what = "" if compiled is None else f"{compiled:.1f}"
        limit = "" if bound is None else (f"compile ≤ {bound:g} s" if "calibrate" in label
                                          else f"≤ {bound:g} s")
        print(f"| {label} | {seconds:.1f} | {what} | {limit} |")


if __name__ == "__main__":
    main()
