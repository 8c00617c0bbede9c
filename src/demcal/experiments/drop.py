"""The drop test: one particle released from rest falls onto the wall plate and rebounds.

Measured (paper, Table 1): the highest gap between plate and particle bottom after the first
impact, and the restitution from the velocities. Both come from the free flight either side
of the contact, which velocity Verlet integrates exactly under constant gravity: the speed at
the touching height before (v_in) and after (v_out) the contact, e = v_out / v_in, and the
apex gap h = v_out^2 / (2 g). Since v_in^2 = 2 g H, h = e^2 H holds to round-off; e itself
differs from the input restitution by the engine's coarse-step error (docs/validation.md).
A vertical drop of a sphere involves only the particle-wall restitution; the frictions are
zeroed as the paper does (``zero_ignored``), and would have no effect anyway.
"""

from __future__ import annotations

import math
from typing import Annotated

from pydantic import Field

from demcal import units
from demcal.engine.state import ParticleState
from demcal.experiments.base import ContactParameters, Experiment, ExperimentConfig, Observer
from demcal.geometry.walls import Plane

G = 9.81


class DropConfig(ExperimentConfig):
    """``release_height_mm``: gap between plate and particle bottom at release (paper: 250);
    ``diameter_mm``: the particle's (default: the material record's)."""

    release_height_mm: Annotated[float, Field(gt=0, le=5000)] = 250.0
    diameter_mm: Annotated[float, Field(gt=0)] | None = None


class DropTest(Experiment):
    name = "drop"
    Config = DropConfig
    ignored = ("wall_static_friction", "wall_rolling_friction", "static_friction",
               "rolling_friction")

    def _run(self, params: ContactParameters, seed: int, observers: list[Observer]):
        c = self.config
        d = c.diameter_mm * units.MM if c.diameter_mm else self.particle.particle.diameter
        radius = 0.5 * d
        height = c.release_height_mm * units.MM
        state = ParticleState.spheres([[0.0, 0.0, radius + height]], radius,
                                      self.particle.density)
        plate = Plane((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), self.wall.name)
        sim = self._simulation(params, state, [plate], (0.0, 0.0, -G), observers)

        def gap_speed2():  # squared speed the free flight has at the touching height
            z, vz = state.position[0, 2], state.velocity[0, 2]
            return vz * vz + 2.0 * G * (z - radius)

        # free fall up to a few steps before the plate, in one compiled run
        fall = math.sqrt(2.0 * height / G)
        sim.run(max(int(fall / sim.dt) - 5, 0))
        v_in2 = gap_speed2()
        while sim.wall_contacts().i.size == 0:  # step to the first touch
            v_in2 = gap_speed2()
            sim.run(1)
        steps = 0
        while sim.wall_contacts().i.size or state.velocity[0, 2] < 0.0:
            sim.run(1)
            steps += 1
            if steps > 100_000:
                raise RuntimeError("drop: the contact did not end within 100,000 steps")
        v_out2 = gap_speed2()
        rebound = v_out2 / (2.0 * G)
        # run on to the apex so the simulated time and any observers cover the rebound
        sim.run(int(state.velocity[0, 2] / G / sim.dt))
        e = math.sqrt(v_out2 / v_in2)
        values = {"rebound_height_m": float(rebound),
                  "rebound_height_mm": float(rebound / units.MM), "restitution": float(e),
                  "impact_speed_m_s": float(math.sqrt(v_in2)), "contact_steps": steps}
        return values, 1, sim, {}
