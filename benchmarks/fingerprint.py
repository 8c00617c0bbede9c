"""Bit fingerprints of the engine: SHA-256 of the state after fixed runs.

Usage: python benchmarks/fingerprint.py [--threads T ...] [--no-repose]

A change that should not change the numbers (a refactor, a new cache key, a faster kernel
with the same arithmetic) must print the same hashes before and after it. Cases:

- box 3,000 per rolling law (``standard``, ``cdt_relative``, ``epsd``): the 3,000 beans of
  ``benchmarks/engine.py``'s box dropped into five planes, 6,000 steps; the hash covers the
  positions, velocities, spins and every contact's force;
- repose: ``CylinderLiftReposeTest`` at the paper's final parameters, seed 0; the hash
  covers the final pile's positions and radii (and the angle is printed).

With ``--threads 1 2`` the box runs on both counts: the engine promises the same bits.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))

import engine

from demcal.contact.hertz_mindlin import HertzMindlin
from demcal.engine.simulation import Simulation
from demcal.engine.state import ParticleState
from demcal.geometry.walls import Plane

LAWS = ("standard", "cdt_relative", "epsd")


def digest(*arrays: np.ndarray) -> str:
    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()[:16]


def box(law: str, threads: int, steps: int = 6000) -> str:
    case = engine.box_case(3000, 0, steps)
    model = HertzMindlin((engine.SOY, engine.ACRYLIC), (case.wall_pair, case.particle_pair),
                         rolling=law)
    state = ParticleState.spheres(case.positions, case.radii, case.density)
    walls = [Plane(engine._point(w), w.normal, "acrylic") for w in case.walls]
    sim = Simulation(model, state, walls, dt=case.dt, bounds=case.domain, threads=threads)
    sim.run(steps)
    pc, wc = sim.particle_contacts(), sim.wall_contacts()
    return digest(state.position, state.velocity, state.angular_velocity, pc.i, pc.j,
                  pc.force, wc.i, wc.j, wc.force)


def repose() -> tuple[str, float]:
    from demcal.experiments import ContactParameters, CylinderLiftReposeTest

    result = CylinderLiftReposeTest().run(ContactParameters(), seed=0)
    return (digest(result.arrays["position"], result.arrays["radius"]),
            result.values["repose_angle_deg"])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--no-repose", action="store_true")
    args = parser.parse_args()
    print(f"{'case':<22} {'threads':>7} {'sha256 (16 hex)':>18}")
    for law in LAWS:
        for t in args.threads:
            print(f"{'box 3,000 ' + law:<22} {t:>7} {box(law, t):>18}", flush=True)
    if not args.no_repose:
        h, angle = repose()
        print(f"{'repose seed 0':<22} {'-':>7} {h:>18}   angle {angle:.6f} deg")


if __name__ == "__main__":
    main()
