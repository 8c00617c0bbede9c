"""Restitution at the default time step: how far a coarse step moves e off its target.

A SN29 bean (R = 3.55 mm) hits the acrylic floor head-on at 2.2 m/s (the paper's 250 mm
drop) without gravity, at dt = 20 % of the Rayleigh time (12-19 steps per contact). Where
the contact starts inside a step (its phase) decides part of the error, so each target e is
run from ``--phases`` starting heights spread over one step's travel, and the table gives the
error's range and mean. Usage: ``python benchmarks/restitution_step.py [--phases 8]``.
"""

from __future__ import annotations

import argparse

import numpy as np

from demcal.contact.hertz_mindlin import HertzMindlin
from demcal.engine.simulation import Simulation
from demcal.engine.state import ParticleState
from demcal.geometry.walls import Plane
from demcal.materials import Interaction, load_material

SPEED = 2.2
TARGETS = (0.1, 0.3, 0.5, 0.7, 0.9)


def rebound(e: float, phase: float) -> tuple[float, int]:
    """Rebound speed / impact speed and steps in contact, contact starting at ``phase``."""
    soy, acrylic = load_material("soybean_sn29"), load_material("acrylic")
    radius = soy.particle.diameter / 2
    pairs = tuple(Interaction(materials=(soy.name, other), restitution=e, static_friction=0.0,
                              rolling_friction=0.0) for other in (acrylic.name, soy.name))
    model = HertzMindlin((soy, acrylic), pairs)
    probe = Simulation(model, ParticleState.spheres([[0, 0, 1.0]], radius, soy.density),
                       [Plane((0, 0, 0), (0, 0, 1), acrylic.name)], gravity=(0, 0, 0))
    z0 = radius + 1e-5 + phase * SPEED * probe.dt
    state = ParticleState.spheres([[0, 0, z0]], radius, soy.density,
                                  velocity=[[0, 0, -SPEED]])
    sim = Simulation(model, state, [Plane((0, 0, 0), (0, 0, 1), acrylic.name)],
                     gravity=(0, 0, 0))
    steps = 0
    while state.velocity[0, 2] < 0 or state.position[0, 2] < radius:
        sim.run(1)
        steps += state.position[0, 2] < radius
    return state.velocity[0, 2] / SPEED, steps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--phases", type=int, default=8)
    args = parser.parse_args()
    print("| target e | steps in contact | error min | error max | error mean |")
    print("| --- | --- | --- | --- | --- |")
    for e in TARGETS:
        runs = [rebound(e, p) for p in np.arange(args.phases) / args.phases]
        err = np.array([100 * (r / e - 1) for r, _ in runs])
        steps = sorted({s for _, s in runs})
        print(f"| {e} | {steps[0]}-{steps[-1]} | {err.min():+.2f} % | {err.max():+.2f} % | "
              f"{err.mean():+.2f} % |")


if __name__ == "__main__":
    main()
