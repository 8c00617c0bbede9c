"""The ``liggghts`` executable: where it is, which version, and one run of an input deck.

A run is a subprocess (``liggghts -in in.demcal``, or ``mpirun -np N liggghts …``) in the
deck's folder; LIGGGHTS' own ``ERROR`` lines become the message of ``LiggghtsError``.
"""

from __future__ import annotations

import functools
import os
import re
import shutil
import subprocess
from pathlib import Path

from demcal.errors import DemcalError

INSTALL_HINT = ("install it (Debian/Ubuntu: apt-get install liggghts), or point "
                "DEMCAL_LIGGGHTS at the binary")


class LiggghtsError(DemcalError):
    """A LIGGGHTS run failed; the message carries LIGGGHTS' own error lines."""


class LiggghtsNotFoundError(LiggghtsError):
    """No ``liggghts`` binary (or no ``mpirun`` for an MPI run)."""


def executable() -> str:
    """The binary: $DEMCAL_LIGGGHTS, else ``liggghts`` on PATH."""
    exe = os.environ.get("DEMCAL_LIGGGHTS") or shutil.which("liggghts")
    if not exe or not os.access(exe, os.X_OK):
        where = f"DEMCAL_LIGGGHTS = {exe!r}" if os.environ.get("DEMCAL_LIGGGHTS") else \
            "no liggghts on PATH"
        raise LiggghtsNotFoundError(f"engine = 'liggghts': {where}; {INSTALL_HINT}")
    return exe


@functools.cache
def _version_of(exe: str) -> str:
    try:
        # -log none: LIGGGHTS would otherwise leave a log.liggghts in the user's folder
        out = subprocess.run([exe, "-log", "none", "-h"], capture_output=True, text=True,
                             timeout=60, stdin=subprocess.DEVNULL).stdout
    except (OSError, subprocess.TimeoutExpired) as err:
        raise LiggghtsNotFoundError(f"{exe}: cannot run it ({err}); {INSTALL_HINT}") from None
    match = re.search(r"Version (\S+ [0-9][^\s,]*)", out)
    if not match:
        raise LiggghtsNotFoundError(f"{exe}: does not print a LIGGGHTS version (-h); is it "
                                    f"LIGGGHTS? {INSTALL_HINT}")
    return match.group(1)


def version() -> str:
    """e.g. ``'LIGGGHTS-PUBLIC 3.8.0'``, as the binary reports it (asked once per process)."""
    return _version_of(executable())


def command(script: str, ranks: int = 1) -> list[str]:
    """The command line of a run of ``script`` on ``ranks`` MPI ranks."""
    # unbuffered: an MPI abort loses buffered output, and with it the error message
    cmd = [executable(), "-in", script, "-echo", "none", "-log", "log.liggghts",
           "-nocite"]
    if shutil.which("stdbuf"):
        cmd = ["stdbuf", "-o0", "-e0", *cmd]
    if ranks > 1:
        mpirun = shutil.which("mpirun")
        if not mpirun:
            raise LiggghtsNotFoundError(f"mpi_ranks = {ranks}: no mpirun on PATH; install "
                                        "an MPI (Debian: apt-get install openmpi-bin) or "
                                        "set mpi_ranks = 1")
        extra = ["--allow-run-as-root"] if os.geteuid() == 0 else []
        cmd = [mpirun, *extra, "--oversubscribe", "-np", str(ranks), *cmd]
    return cmd


def run(folder: Path, script: str, ranks: int = 1, timeout_s: float | None = None) -> str:
    """Run ``script`` in ``folder``; LIGGGHTS' screen output. ``LiggghtsError`` on failure,
    with LIGGGHTS' ERROR lines (or the output's tail) and the folder to look into."""
    try:
        proc = subprocess.run(command(script, ranks), cwd=folder, capture_output=True,
                              text=True, errors="replace", timeout=timeout_s,
                              stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired:
        raise LiggghtsError(f"LIGGGHTS run in {folder} exceeded {timeout_s} s") from None
    out = proc.stdout + proc.stderr
    errors = [ln.strip() for ln in out.splitlines() if "ERROR" in ln]
    if proc.returncode != 0 or errors:
        lines = errors or out.strip().splitlines()[-12:]
        raise LiggghtsError(f"LIGGGHTS failed (exit {proc.returncode}, input and log in "
                            f"{folder}): " + " | ".join(lines))
    return out
