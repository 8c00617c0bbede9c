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

import numpy as np
from pydantic import Field

from demcal import units
from demcal.engine.state import ParticleState
from demcal.engine.triggers import Particle
from demcal.errors import DemcalError
from demcal.experiments.base import (
    ContactParameters,
    Experiment,
    ExperimentConfig,
    Observer,
    RunSize,
)
from demcal.geometry.walls import Plane

G = 9.81
MAX_CONTACT_STEPS = 100_000  # from release to the end of the contact


class DropConfig(ExperimentConfig):
    """``release_height_mm``: gap between plate and particle bottom at release (paper: 250);
    ``diameter_mm``: the particle's (default: the material record's)."""

    release_height_mm: Annotated[float, Field(gt=0, le=5000)] = 250.0
    diameter_mm: Annotated[float, Field(gt=0, le=100)] | None = None


class DropTest(Experiment):
    name = "drop"
    engine_loop = "sphere"
    Config = DropConfig
    ignored = ("wall_static_friction", "wall_rolling_friction", "static_friction",
               "rolling_friction")
    # 2: the rebound read from free flight, a step after leaving the plate; 3: the flight
    # recorded by the protocol at full precision on either engine (LIGGGHTS: a 6-digit dump)
    protocol = 3

    def _size(self) -> RunSize:
        c = self.config
        d = c.diameter_mm * units.MM if c.diameter_mm else self.particle.particle.diameter
        fall = math.sqrt(2.0 * c.release_height_mm * units.MM / G)
        return RunSize(1, 2.0 * fall, self._time_step(d))  # the fall and the rebound

    def _setup(self):
        c = self.config
        d = c.diameter_mm * units.MM if c.diameter_mm else self.particle.particle.diameter
        radius, height = 0.5 * d, c.release_height_mm * units.MM
        state = ParticleState.spheres([[0.0, 0.0, radius + height]], radius,
                                      self.particle.density)
        plate = Plane((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), self.wall.name)
        # free fall up to a few steps before the plate, in one run
        return state, plate, radius, height, math.sqrt(2.0 * height / G)

    def _run(self, params: ContactParameters, seed: int, observers: list[Observer]):
        state, plate, radius, height, fall = self._setup()
        half = 5 * radius
        run = self._start(params, state, [plate], (0.0, 0.0, -G), observers,
                          bounds=((-half, -half, -radius), (half, half, height + 4 * radius)))
        run.run(max(int(fall / run.dt) - 5, 0))
        z, vz = Particle(0, "z"), Particle(0, "vz")
        run.record("flight", (z, vz))  # a sample every step
        # on past the contact: to the first sample clear of the plate and rising, and one
        # more (the step that leaves the plate still takes the contact's last, damping, force)
        run.run_until((z >= radius) & (vz >= 0.0), 1, MAX_CONTACT_STEPS, "rebound",
                      required=True)
        run.run(1)
        run.stop_record("flight")
        # on to the apex, so that the simulated time and any observers cover the rebound
        run.run_until(vz <= 0.0, 10, int(2.0 * fall / run.dt) + 10, "apex")
        out = self._finish(run)
        if not out.reached("rebound"):
            raise DemcalError(f"drop: the contact did not end within {MAX_CONTACT_STEPS:,} "
                              f"steps ({self.config.engine})")
        flight = out.series["flight"]
        return rebound(flight[:, 1], flight[:, 2], radius), 1, out, {}


def rebound(z: np.ndarray, vz: np.ndarray, radius: float) -> dict:
    """Rebound height and restitution from samples, every step, of the sphere's height
    ``z`` and vertical velocity ``vz``, from before the impact on the plate z = 0 to after
    it: the free flight's speed at the touching height before (the last sample before the
    first touch) and after (the first sample of free flight: clear of the plate and rising,
    after a step that began clear; the step that leaves the plate still takes the contact's
    last force, its damping at vanishing overlap)."""
    touching = z < radius
    if not touching.any() or touching[0]:
        raise DemcalError("drop: the samples do not start before the impact")
    first = int(np.argmax(touching))
    clear = ~touching & (vz >= 0.0)
    clear[:first] = False
    free = clear.copy()  # clear, and the step before it began clear: no contact force in it
    free[1:] &= clear[:-1]
    free[0] = False
    if not free.any():
        raise DemcalError("drop: the samples end before the contact does")
    last = int(np.argmax(free))

    def speed2(k):  # squared speed the free flight has at the touching height
        return vz[k] ** 2 + 2.0 * G * (z[k] - radius)

    v_in2, v_out2 = speed2(first - 1), speed2(last)
    height = v_out2 / (2.0 * G)
    return {"rebound_height_m": float(height), "rebound_height_mm": float(height / units.MM),
            "restitution": float(math.sqrt(v_out2 / v_in2)),
            "impact_speed_m_s": float(math.sqrt(v_in2)), "contact_steps": last - first}
