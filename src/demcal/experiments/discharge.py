"""Orifice discharge: the mass flow rate of grains out of a flat-bottomed cylinder or a
conical hopper (bench: a stopwatch and a scale).

1. Fill: grains are poured into the container, its orifice shut by a gate just below it,
   and settle (``demcal.experiments.grains.pour``, as the repose test's fill); the grains
   whose centres lie above ``fill_height_mm`` are struck off.
2. Open: the gate slides away sideways at ``gate_speed_m_s`` (a bench's slide gate) and
   stops clear of the orifice; the grains that fall out leave the run 4 grain radii below.
3. Discharge: the mass still above the orifice plane is recorded every ``record_every_s``
   until the share ``fit_to`` (or the timed mass) of the bed has left, at most
   ``discharge_cap_s``; a flow that stops before is ``DischargeStalledError`` (a clog).
4. Measure: the steady mass flow rate [kg/s] is the least-squares slope of the discharged
   mass against time over the linear part of the curve, from ``fit_from`` to ``fit_to``
   of the bed's mass; its 95 % interval comes from the slopes of 5 consecutive batches of
   that part (batch means: the samples of one discharge are correlated, the batches
   nearly not). The time to discharge ``timed_mass_g`` (default half the bed), the bed's
   mass and bulk density are reported, and the curve is kept (``arrays``).

Beverloo's law, W = C rho_b sqrt(g) (D0 - k d)^(5/2), holds for a flat bottom when the
silo is wider than 2.5 orifices and the bed is deeper than about 1.2 silo diameters above
the part fitted (Nedderman 1992); ``benchmarks/beverloo.py`` fits C and k.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

import numpy as np
from pydantic import Field, model_validator

from demcal import units
from demcal.engine.insertion import SizeDistribution
from demcal.engine.triggers import MassAbove
from demcal.errors import ConfigError, DemcalError
from demcal.experiments.base import (
    ContactParameters,
    Experiment,
    Observer,
    RunSize,
)
from demcal.experiments.grains import pour
from demcal.experiments.repose import CHECK_EVERY_S, G, PouredConfig, sizes_of
from demcal.geometry.walls import Cylinder, Mesh, Plate

BATCHES = 5  # consecutive parts of the fitted window whose slopes give the rate's interval
GATE_GAP = 0.05  # the gate's gap below the orifice plane, in grain diameters


class DischargeStalledError(DemcalError):
    """The flow stopped (a clog) before the share of the bed the rate needs had left."""


class DischargeConfig(PouredConfig):
    """A bench silo for SN29's 7.1 mm beans: 100 mm wide, filled 120 mm deep, a 40 mm
    orifice (5.6 grains: well above the sizes that clog). The rate is fitted from 10 to 50
    % of the bed out: past about 60 % the bed of a flat silo this shallow runs down into
    its stagnant corners and the flow slows."""

    container: Literal["flat", "hopper"] = "flat"
    silo_diameter_mm: Annotated[float, Field(gt=0, le=2000)] = 100.0
    fill_height_mm: Annotated[float, Field(gt=0, le=5000)] = 120.0
    orifice_diameter_mm: Annotated[float, Field(gt=0, le=1000)] = 40.0
    hopper_half_angle_deg: Annotated[float, Field(gt=0, lt=80)] = 30.0
    fill_column: Annotated[float, Field(ge=1, le=10)] = 2.0
    gate_speed_m_s: Annotated[float, Field(gt=0, le=100)] = 1.0
    fit_from: Annotated[float, Field(ge=0, lt=1)] = 0.1
    fit_to: Annotated[float, Field(gt=0, le=0.95)] = 0.5
    timed_mass_g: Annotated[float, Field(gt=0)] | None = None
    record_every_s: Annotated[float, Field(gt=0, le=1)] = 0.005
    discharge_cap_s: Annotated[float, Field(gt=0, le=3600)] = 30.0

    @model_validator(mode="after")
    def _window(self) -> DischargeConfig:
        if self.fit_to - self.fit_from < 0.1:
            raise ValueError(f"fit_from = {self.fit_from}, fit_to = {self.fit_to}: the "
                             "fitted part must span at least 0.1 of the bed's mass")
        return self


class DischargeTest(Experiment):
    name = "discharge"
    Config = DischargeConfig
    engine_loop = "mesh"

    def _run(self, params: ContactParameters, seed: int, observers: list[Observer]):
        c = self.config
        density = self.particle.density
        sizes, reach = self._sizes(), self._reach()
        radius = 0.5 * c.silo_diameter_mm * units.MM
        level = c.fill_height_mm * units.MM

        def settle_fill(bed, top, rounds):
            run = self._start(params, bed.state(density), self._walls(top + 2 * reach),
                              (0.0, 0.0, -G), observers, bounds=self._bounds(top + 2 * reach))
            check = max(int(CHECK_EVERY_S / run.dt), 1)
            run.settle(c.settle_energy_j, check, int(c.settle_cap_s / run.dt) + check, "fill",
                       required=True)
            out = self._finish(run)
            if not out.reached("fill"):
                raise DemcalError(
                    f"discharge: the bed still moves while filling (round {rounds}): kinetic "
                    f"energy {out.energy['fill']:.3g} J per particle after settle_cap_s = "
                    f"{c.settle_cap_s} s; raise settle_cap_s or check the parameters")
            return bed.placed(out.position, out.radius)

        bed, rounds = pour(self.grain, sizes, radius, level, c.fill_column * level,
                           c.max_fill_rounds, seed, settle_fill, floor=self._cone_height(),
                           test=self.name)
        mass = float(bed.mass(density).sum())
        walls = self._walls(level + 2 * reach)
        run = self._start(params, bed.state(density), walls, (0.0, 0.0, -G), observers,
                          bounds=self._bounds(level + 2 * reach))
        gate = len(walls) - 1
        every = max(int(c.record_every_s / run.dt), 1)
        held = MassAbove(0.0)
        run.record("discharge", (held,), every)
        run.set_wall_velocity(gate, (c.gate_speed_m_s, 0.0, 0.0))
        run.run(max(int(self._gate_side() / c.gate_speed_m_s / run.dt), 1))  # clear
        run.set_wall_velocity(gate, (0.0, 0.0, 0.0))
        timed = self._timed_mass(mass)
        share = max(c.fit_to, timed / mass)
        run.run_until(held < (1.0 - share) * mass, every,
                      int(c.discharge_cap_s / run.dt) + every, "discharged")
        out = self._finish(run)
        rows = out.series["discharge"]
        t = (rows[:, 0] - rows[0, 0]) * out.dt
        out_mass = mass - rows[:, 1]
        if not out.reached("discharged"):
            raise DischargeStalledError(
                f"discharge: the flow stopped with {out_mass[-1] * 1e3:.4g} g of "
                f"{mass * 1e3:.4g} g out after {t[-1]:.3g} s (discharge_cap_s = "
                f"{c.discharge_cap_s}): the orifice of {c.orifice_diameter_mm} mm clogged; "
                "widen it or raise discharge_cap_s")
        values = self._measure(t, out_mass, mass, timed)
        volume = self._volume(level)
        values.update(n_filled=bed.n, fill_rounds=rounds, bed_mass_kg=mass,
                      bulk_density_kg_m3=mass / volume, orifice_diameter_mm=
                      c.orifice_diameter_mm, container=c.container)
        arrays = {"time_s": t, "discharged_kg": out_mass, "position": out.position.copy(),
                  "radius": out.radius.copy()}
        return values, bed.n * bed.grain.size, out, arrays

    # ------------------------------------------------------------------ measuring

    def _measure(self, t: np.ndarray, out_mass: np.ndarray, mass: float, timed: float):
        """The rate on the fitted part with its batch-means interval, and the timed mass's
        discharge time (linear between samples)."""
        from scipy import stats

        c = self.config
        part = (out_mass >= c.fit_from * mass) & (out_mass <= c.fit_to * mass)
        if part.sum() < 2 * BATCHES:
            raise DemcalError(
                f"discharge: {int(part.sum())} samples between fit_from = {c.fit_from} and "
                f"fit_to = {c.fit_to} of the bed; at least {2 * BATCHES} are needed: lower "
                f"record_every_s (now {c.record_every_s} s) or widen the window")
        tt, mm = t[part], out_mass[part]
        fit = stats.linregress(tt, mm)
        batches = np.array_split(np.arange(tt.size), BATCHES)
        slopes = np.array([stats.linregress(tt[b], mm[b]).slope for b in batches])
        half = float(stats.t.ppf(0.975, BATCHES - 1) * slopes.std(ddof=1) / math.sqrt(BATCHES))
        k = int(np.searchsorted(out_mass, timed))  # discharged mass never decreases
        k = min(max(k, 1), t.size - 1)
        m0, m1 = out_mass[k - 1], out_mass[k]
        when = float(t[k - 1] + (t[k] - t[k - 1]) * (timed - m0) / (m1 - m0)) if m1 > m0 \
            else float(t[k])
        return {"discharge_rate_kg_s": float(fit.slope),
                "discharge_rate_ci95_kg_s": [float(fit.slope) - half, float(fit.slope) + half],
                "discharge_rate_r2": float(fit.rvalue ** 2),
                "discharge_time_s": when, "timed_mass_g": timed * 1e3,
                "flow_start_s": float(-fit.intercept / fit.slope) if fit.slope > 0 else None}

    def _timed_mass(self, mass: float) -> float:
        c = self.config
        if c.timed_mass_g is None:
            return 0.5 * mass
        timed = c.timed_mass_g * 1e-3
        if timed > 0.95 * mass:
            raise ConfigError(f"discharge config: timed_mass_g = {c.timed_mass_g} is more "
                              f"than 95 % of the bed's {mass * 1e3:.4g} g")
        return timed

    # ------------------------------------------------------------------ the set-up

    def _check(self) -> None:
        c = self.config
        largest = 2.0 * self._reach() / units.MM
        if c.orifice_diameter_mm >= c.silo_diameter_mm:
            raise ConfigError(f"discharge config: orifice_diameter_mm = "
                              f"{c.orifice_diameter_mm} must be below silo_diameter_mm = "
                              f"{c.silo_diameter_mm}")
        if c.orifice_diameter_mm < 2.0 * largest:
            raise ConfigError(f"discharge config: orifice_diameter_mm = "
                              f"{c.orifice_diameter_mm} is below two grains ({largest:.3g} mm "
                              "each): the flow would arch and stop at once")
        cone = self._cone_height() / units.MM
        if c.fill_height_mm <= cone + largest:
            raise ConfigError(f"discharge config: fill_height_mm = {c.fill_height_mm} must "
                              f"rise above the hopper's cone ({cone:.4g} mm at "
                              f"hopper_half_angle_deg = {c.hopper_half_angle_deg}) by a grain")

    def _size(self) -> RunSize:
        """Every fill round's column and bed at random close packing (an upper bound),
        each fill round and the discharge to their caps."""
        c = self.config
        area = math.pi * (0.5 * c.silo_diameter_mm * units.MM) ** 2
        height = (1.0 + c.fill_column) * c.fill_height_mm * units.MM
        sizes = self._sizes()
        grains = 0.64 * area * height / (self.grain.volume * sizes.smallest ** 3)
        simulated = c.max_fill_rounds * c.settle_cap_s + c.discharge_cap_s
        member = 2.0 * float(self.grain.radii.min()) * sizes.smallest
        return RunSize(grains * self.grain.size, simulated, self._time_step(member))

    def _sizes(self) -> SizeDistribution:
        c = self.config
        return sizes_of(self.particle.particle, c.diameter_mm, c.diameter_std_mm, self.name)

    def _cone_height(self) -> float:
        """The hopper cone's height [m] (0 for a flat bottom)."""
        c = self.config
        if c.container == "flat":
            return 0.0
        rise = 0.5 * (c.silo_diameter_mm - c.orifice_diameter_mm) * units.MM
        return rise / math.tan(math.radians(c.hopper_half_angle_deg))

    def _volume(self, level: float) -> float:
        """The container's volume [m^3] up to ``level`` above the orifice plane."""
        c = self.config
        r1, r0 = 0.5 * c.silo_diameter_mm * units.MM, 0.5 * c.orifice_diameter_mm * units.MM
        h = self._cone_height()
        cone = math.pi * h / 3.0 * (r0 ** 2 + r0 * r1 + r1 ** 2)
        return cone + math.pi * r1 ** 2 * (level - h)

    def _walls(self, height: float):
        """The bottom (a ring round the orifice, or the hopper's cone), the silo's wall up
        to ``height`` [m], and the gate under the orifice (last)."""
        c = self.config
        r1, r0 = 0.5 * c.silo_diameter_mm * units.MM, 0.5 * c.orifice_diameter_mm * units.MM
        reach = self._reach()
        name = self.wall.name
        h = self._cone_height()
        bottom = (Mesh.annulus((0.0, 0.0, 0.0), r0, r1 + reach, name) if h == 0.0 else
                  Mesh.frustum((0.0, 0.0, 0.0), r0, r1, h, name))
        silo = Cylinder((0.0, 0.0, h), (0.0, 0.0, 1.0), r1, height - h, name)
        gap = GATE_GAP * 2.0 * reach
        side = self._gate_side()
        gate = Plate((0.0, 0.0, -gap), (0.0, 0.0, 1.0), (1.0, 0.0, 0.0), (side, side), name)
        return [bottom, silo, gate]

    def _reach(self) -> float:
        """A grain's largest half-extent [m], at the largest size."""
        return self.grain.bounding_radius * self._sizes().largest

    def _gate_side(self) -> float:
        """The square gate's side [m], the orifice and two grain reaches each way: also
        how far it slides to clear the orifice."""
        return self.config.orifice_diameter_mm * units.MM + 4.0 * self._reach()

    def _bounds(self, height: float):
        """The run's box: the silo and the opened gate; grains that fall 4 grain radii
        below the orifice plane leave."""
        c = self.config
        half = max(0.5 * c.silo_diameter_mm * units.MM, 1.5 * self._gate_side()) + 0.02
        floor = 4.0 * self._reach()
        return ((-half, -half, -floor), (half, half, height + 0.05))
