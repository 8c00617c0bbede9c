"""Run a benchmark case in LIGGGHTS (Debian package ``liggghts``) and read its timing.

The case is the same object demcal runs (see ``engine.py``): the particles' initial
positions and radii go to a LIGGGHTS data file, walls become primitive planes or STL meshes,
and the contact model is `hertz tangential history rolling_friction cdt` with the same
materials, pair parameters and time step. The script installs the package if it is missing.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np


def ensure_liggghts() -> str:
    exe = shutil.which("liggghts")
    if exe:
        return exe
    print("liggghts not found: installing the Debian package (apt-get install liggghts)")
    subprocess.run(["apt-get", "update", "-qq"], check=True)
    subprocess.run(["apt-get", "install", "-y", "-qq", "liggghts"], check=True,
                   env={"DEBIAN_FRONTEND": "noninteractive", "PATH": "/usr/sbin:/usr/bin:/bin"})
    return shutil.which("liggghts")


def _materials(case) -> list[str]:
    soy, wall = case.particle_material, case.wall_material
    pw, pp = case.wall_pair, case.particle_pair

    def pair(attr):
        a, b = getattr(pp, attr), getattr(pw, attr)
        return f"{a} {b} {b} {b}"  # types 1-1, 1-2, 2-1, 2-2 (walls never touch walls)

    return [
        f"fix m1 all property/global youngsModulus peratomtype {soy.youngs_modulus} "
        f"{wall.youngs_modulus}",
        f"fix m2 all property/global poissonsRatio peratomtype {soy.poisson_ratio} "
        f"{wall.poisson_ratio}",
        f"fix m3 all property/global coefficientRestitution peratomtypepair 2 "
        f"{pair('restitution')}",
        f"fix m4 all property/global coefficientFriction peratomtypepair 2 "
        f"{pair('static_friction')}",
        f"fix m5 all property/global coefficientRollingFriction peratomtypepair 2 "
        f"{pair('rolling_friction')}",
    ]


def _g(x) -> str:
    return f"{float(x):.17g}"


def write_input(case, folder: Path) -> Path:
    """Data file, STL meshes and input script of ``case`` in ``folder``."""
    lo, hi = case.domain
    pos, rad = case.positions, case.radii
    lines = ["LIGGGHTS data file written by demcal benchmarks/engine.py", "",
             f"{len(rad)} atoms", "2 atom types", "",
             f"{_g(lo[0])} {_g(hi[0])} xlo xhi", f"{_g(lo[1])} {_g(hi[1])} ylo yhi",
             f"{_g(lo[2])} {_g(hi[2])} zlo zhi",
             "", "Atoms", ""]
    lines += [f"{k + 1} 1 {_g(2 * r)} {_g(case.density)} {_g(x)} {_g(y)} {_g(z)}"
              for k, (r, (x, y, z)) in enumerate(zip(rad, pos, strict=True))]
    (folder / "particles.data").write_text("\n".join(lines) + "\n")
    model = "model hertz tangential history rolling_friction cdt"
    script = ["atom_style granular", "atom_modify map array", "boundary f f f",
              "newton off", "communicate single vel yes", "units si",
              "read_data particles.data",
              f"neighbor {_g(case.skin)} bin", "neigh_modify delay 0",
              f"pair_style gran {model}", "pair_coeff * *", *_materials(case),
              f"timestep {_g(case.dt)}", "fix integrate all nve/sphere",
              "fix gravity all gravity 9.81 vector 0.0 0.0 -1.0"]
    meshes = []
    for k, wall in enumerate(case.walls):
        if wall.kind == "plane":
            script.append(f"fix wall{k} all wall/gran {model} primitive type 2 "
                          f"{wall.axis}plane {_g(wall.offset)}")
        else:
            wall.mesh.to_stl(folder / f"mesh{k}.stl", ascii=True)
            script.append(f"fix mesh{k} all mesh/surface file mesh{k}.stl type 2")
            meshes.append(f"mesh{k}")
    if meshes:
        script.append(f"fix walls all wall/gran {model} mesh n_meshes {len(meshes)} meshes "
                      + " ".join(meshes))
    script += ["thermo 10000", "thermo_modify lost ignore norm no"]
    for phase in case.phases:
        for k, v in phase.mesh_velocities.items():
            script.append(f"fix move{k} all move/mesh mesh mesh{k} linear {v[0]} {v[1]} {v[2]}")
        script.append(f"run {phase.steps}")
    (folder / "in.bench").write_text("\n".join(script) + "\n")
    return folder / "in.bench"


def run(case, ranks: int = 1) -> dict:
    """Run ``case`` on ``ranks`` MPI ranks; returns loop seconds per phase and memory."""
    exe = ensure_liggghts()
    with tempfile.TemporaryDirectory(prefix="demcal-liggghts-") as tmp:
        folder = Path(tmp)
        write_input(case, folder)
        # unbuffered: LIGGGHTS aborts through MPI, which loses buffered error messages
        cmd = ["stdbuf", "-o0", "-e0", exe, "-in", "in.bench", "-echo", "none", "-log", "log"]
        if ranks > 1:
            cmd = ["mpirun", "--allow-run-as-root", "--oversubscribe", "-np", str(ranks), *cmd]
        proc = subprocess.run(cmd, cwd=folder, capture_output=True, text=True)
        log = (folder / "log").read_text() if (folder / "log").exists() else ""
        if proc.returncode != 0 or "ERROR" in log:
            errors = [ln for ln in (proc.stdout + log).splitlines() if "ERROR" in ln]
            tail = "\n".join(errors or (proc.stdout + proc.stderr).splitlines()[-15:])
            raise RuntimeError(f"LIGGGHTS failed (exit {proc.returncode}):\n{tail}")
    loops = [float(t) for t in re.findall(r"Loop time of ([0-9.eE+-]+) on", log)]
    memory = [float(m) for m in re.findall(r"Memory usage per processor = ([0-9.]+) Mbytes",
                                            log)]
    atoms = [int(a) for a in re.findall(r"for \d+ steps with (\d+) atoms", log)]
    return {"loops": loops, "memory_mb": max(memory) * ranks if memory else np.nan,
            "atoms": atoms}
