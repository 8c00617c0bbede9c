"""Inclined-plane tests: a particle (or the glued four-bean plate) on the wall plate while
the plate tilts slowly; the angle at which it starts to slide or to roll.

The plate is the plane z = 0; tilting it by theta is done by tilting gravity,
g = 9.81 (sin theta, 0, -cos theta), so the slope runs down +x. After ``settle_s`` at the
start angle the tilt grows at ``tilt_rate_deg_s``. Criteria (state them with a result):

- slide: the first angle at which the plate's displacement down the slope exceeds
  ``threshold_mm``. A 2 x 2 clump of touching spheres does not roll; below the onset it
  only creeps by the elastic tangential springs (micrometres).
- roll: the first angle at which the sphere's speed down the slope exceeds
  ``threshold_mm_s``. Below the onset the constant-torque rolling laws let a sphere creep
  at ~1e-5 m/s (the torque flips with the spin every step); a speed threshold well above
  that creep and well below steady rolling separates the two.

Both criteria lag the true onset by the time the motion needs to reach them, which shrinks
with the tilt rate; the defaults keep that lag below 0.1 degree (tests/experiments).
"""

from __future__ import annotations

import math
from typing import Annotated

import numpy as np
from pydantic import Field

from demcal import units
from demcal.engine.clumps import ClumpTemplate
from demcal.engine.state import ParticleState
from demcal.errors import ConfigError, DemcalError
from demcal.experiments.base import ContactParameters, Experiment, ExperimentConfig, Observer
from demcal.geometry.walls import Plane

G = 9.81
SAMPLES_PER_DEGREE = 100  # how finely the criterion is checked along the ramp


class NoOnsetError(DemcalError):
    """The particle did not start to move before the tilt reached its maximum."""


class TiltConfig(ExperimentConfig):
    start_angle_deg: Annotated[float, Field(ge=0, lt=90)] = 0.0
    max_angle_deg: Annotated[float, Field(gt=0, lt=90)] = 60.0
    settle_s: Annotated[float, Field(ge=0)] = 0.1
    diameter_mm: Annotated[float, Field(gt=0)] | None = None


class SlideConfig(TiltConfig):
    """The paper's glued plate: 2 x 2 touching beans. Tilt 1 deg/s; onset at 0.05 mm."""

    tilt_rate_deg_s: Annotated[float, Field(gt=0, le=30)] = 1.0
    threshold_mm: Annotated[float, Field(gt=0)] = 0.05
    beans_x: Annotated[int, Field(ge=1, le=10)] = 2
    beans_y: Annotated[int, Field(ge=1, le=10)] = 2


class RollConfig(TiltConfig):
    """One sphere. Tilt 0.5 deg/s; onset at 1 mm/s down the slope."""

    tilt_rate_deg_s: Annotated[float, Field(gt=0, le=30)] = 0.5
    max_angle_deg: Annotated[float, Field(gt=0, lt=90)] = 20.0
    threshold_mm_s: Annotated[float, Field(gt=0)] = 1.0


class _TiltTest(Experiment):
    """The ramp shared by the slide and roll tests."""

    def _ramp(self, params: ContactParameters, state: ParticleState, observers: list[Observer],
              moved) -> tuple[float, object]:
        """Tilt until ``moved(sim)`` holds; returns (onset angle [deg], simulation)."""
        c = self.config
        if c.max_angle_deg <= c.start_angle_deg:
            raise self._bad("max_angle_deg", c.max_angle_deg, "must exceed start_angle_deg "
                            f"= {c.start_angle_deg}")

        def angle(t):  # degrees
            return c.start_angle_deg + c.tilt_rate_deg_s * max(t - c.settle_s, 0.0)

        def gravity(t):
            a = math.radians(angle(t))
            return G * math.sin(a), 0.0, -G * math.cos(a)

        plate = Plane((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), self.wall.name)
        sim = self._simulation(params, state, [plate], gravity, observers)
        sim.run(int(c.settle_s / sim.dt))
        moved(sim, reset=True)
        every = max(int(1.0 / (SAMPLES_PER_DEGREE * c.tilt_rate_deg_s) / sim.dt), 1)
        while angle(sim.time) < c.max_angle_deg:
            sim.run(every)
            if moved(sim):
                return angle(sim.time), sim
        raise NoOnsetError(f"{self.name}: no onset up to max_angle_deg = {c.max_angle_deg} "
                           f"(start {c.start_angle_deg} deg, {c.tilt_rate_deg_s} deg/s); check "
                           "the friction parameters or raise max_angle_deg")

    def _bad(self, name, value, what):
        return ConfigError(f"{self.name} config: {name} = {value}: {what}")

    def _diameter(self) -> float:
        d = self.config.diameter_mm
        return d * units.MM if d else self.particle.particle.diameter


class InclineSlideTest(_TiltTest):
    name = "slide"
    Config = SlideConfig
    # the paper zeroes rolling friction here; kept, EDEM's standard rolling torque on the
    # members of the sliding plate delays the slide (0.38 deg at A3 = 0.0361, validation.md)
    ignored = ("wall_rolling_friction", "static_friction", "rolling_friction")

    def _run(self, params: ContactParameters, seed: int, observers: list[Observer]):
        c, d = self.config, self._diameter()
        plate = ClumpTemplate.grid(c.beans_x, c.beans_y, d)
        # resting on the plate with a hair of overlap, so it starts in contact
        state = ParticleState.clumped(plate, [[0.0, 0.0, 0.5 * d * 0.999]], self.particle.density)
        start = {}

        def moved(sim, reset=False):
            x = sim.state.clumps.position[0, 0]
            if reset:
                start["x"] = x
            return x - start["x"] > c.threshold_mm * units.MM

        onset, sim = self._ramp(params, state, observers, moved)
        values = {"slide_angle_deg": float(onset), "slide_angle_rad": math.radians(onset),
                  "tilt_rate_deg_s": c.tilt_rate_deg_s, "criterion": f"{c.threshold_mm} mm"}
        return values, state.n, sim, {}


class InclineRollTest(_TiltTest):
    name = "roll"
    Config = RollConfig
    ignored = ("static_friction", "rolling_friction")

    def _run(self, params: ContactParameters, seed: int, observers: list[Observer]):
        c, d = self.config, self._diameter()
        state = ParticleState.spheres([[0.0, 0.0, 0.5 * d * 0.999]], 0.5 * d,
                                      self.particle.density)

        def moved(sim, reset=False):
            return bool(np.asarray(sim.state.velocity)[0, 0] > c.threshold_mm_s * units.MM)

        onset, sim = self._ramp(params, state, observers, moved)
        values = {"roll_angle_deg": float(onset), "roll_angle_rad": math.radians(onset),
                  "tilt_rate_deg_s": c.tilt_rate_deg_s, "criterion": f"{c.threshold_mm_s} mm/s"}
        return values, 1, sim, {}
