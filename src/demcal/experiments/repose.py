"""The cylinder-lift angle of repose (paper: 40 mm x 120 mm acrylic cylinder, 200 x 200 mm
acrylic plate, 22.5 degrees on the bench).

1. Fill: spheres are inserted (seeded random sequential addition) into a column
   ``fill_column`` times the cylinder's height, standing on the plate inside a sleeve of
   that height, and settle (kinetic energy per particle below ``settle_energy_j``: of
   translation and of rotation about horizontal axes, ``ParticleState.moving_energy``); the
   spheres whose centres lie above the rim are struck off, as a bench user levels the
   cylinder. If the bed falls short of the rim by more than a diameter, another column is
   poured on top (up to ``max_fill_rounds``). The count and the bed's bulk density (its
   mass over the cylinder's volume) are reported.
2. Lift: a simulation with the cylinder of its real height (the bed keeps its positions and
   starts at rest) lifts it at ``lift_speed_m_s`` until its bottom edge clears the highest
   sphere top by ``clearance_mm``.
3. Settle: until that kinetic energy per particle falls below ``settle_energy_j``, checked
   every 0.01 s; after ``settle_cap_s`` without that, ``PileNotSettledError`` (carrying the
   positions) rather than a measurement of a moving pile.
4. Measure: ``demcal.experiments.angle.repose_angle`` from x, y, -x and -y, and over 36
   azimuths (``repose_angle_azimuthal_deg``: the same mean, less scatter); with
   ``image_method``, also the photo method on silhouettes seen along y and x
   (``demcal.imaging.render.image_repose_angle``), as ``repose_angle_image_deg``.

Spheres that leave the plate fall off it and are removed below it. Sizes: the material
record's diameter, normal with its ``diameter_std`` (truncated at 2 std) when it has one,
or ``diameter_std_mm`` here.
"""

from __future__ import annotations

import math
from typing import Annotated

import numpy as np
from pydantic import Field

from demcal import units
from demcal.engine.insertion import SizeDistribution
from demcal.engine.triggers import Elapsed, Outcome, PileTop
from demcal.errors import ConfigError, DemcalError
from demcal.experiments.angle import azimuthal_repose_angle, repose_angle
from demcal.experiments.base import (
    ContactParameters,
    Experiment,
    ExperimentConfig,
    Observer,
    RunSize,
)
from demcal.experiments.grains import Bodies, pour
from demcal.geometry.walls import Cylinder, Plate

G = 9.81
CHECK_EVERY_S = 0.01


class PileNotSettledError(DemcalError):
    """The pile still moved at the time cap; ``position`` and ``radius`` hold its state."""

    def __init__(self, message: str, position: np.ndarray, radius: np.ndarray):
        super().__init__(message)
        self.position, self.radius = position, radius


class PouredConfig(ExperimentConfig):
    """What a test filled by ``grains.pour`` shares: the grains' sizes (default the
    material record's), the column poured per round and the rounds, and when a poured bed
    counts as settled (its moving energy per particle, within a time cap)."""

    diameter_mm: Annotated[float, Field(gt=0, le=100)] | None = None
    diameter_std_mm: Annotated[float, Field(ge=0, le=50)] | None = None
    fill_column: Annotated[float, Field(ge=1, le=10)] = 3.0
    max_fill_rounds: Annotated[int, Field(ge=1, le=10)] = 4
    settle_energy_j: Annotated[float, Field(gt=0, le=1)] = 1e-9
    settle_cap_s: Annotated[float, Field(gt=0, le=600)] = 3.0


class ReposeConfig(PouredConfig):
    """The paper's set-up. The paper states no lift speed; 0.01 m/s by default: at the
    paper's final parameters it gives 20.9 degrees over 10 seeds (paper: 22.3 simulated,
    22.5 on the bench) in under 20 s; slower lifts raise the angle to a quasi-static limit
    of about 26 degrees from 0.005 m/s down, and cost proportionally more time
    (docs/benchmarks.md has the sweep)."""

    cylinder_diameter_mm: Annotated[float, Field(gt=0, le=1000)] = 40.0
    cylinder_height_mm: Annotated[float, Field(gt=0, le=2000)] = 120.0
    plate_size_mm: Annotated[float, Field(gt=0, le=5000)] = 200.0
    lift_speed_m_s: Annotated[float, Field(gt=0, le=10)] = 0.01
    clearance_mm: Annotated[float, Field(ge=0, le=1000)] = 5.0
    fill_column: Annotated[float, Field(ge=1, le=10)] = 3.0
    image_method: bool = False  # also measure silhouettes as photos (demcal.imaging)


class CylinderLiftReposeTest(Experiment):
    name = "repose"
    engine_loop = "pile"
    Config = ReposeConfig
    protocol = 3  # 2: settled by the energy that moves the pile (spin about z left out);
    # 3: the all-azimuth angle measured too

    def _run(self, params: ContactParameters, seed: int, observers: list[Observer]):
        c = self.config
        density = self.particle.density

        reach = self.grain.bounding_radius * self._sizes().largest

        def settle_fill(bed, top, rounds):
            sleeve = Cylinder((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), cylinder.radius,
                              top + 2 * reach, self.wall.name)
            run = self._start(params, bed.state(density), [self._plate(), sleeve],
                              (0.0, 0.0, -G), observers, bounds=self._bounds(top))
            self._settle(run, "fill")
            out = self._finish(run)
            self._check_settled(out, "fill", f"while filling (round {rounds})")
            return bed.placed(out.position, out.radius)

        cylinder = self._cylinder()
        bed, rounds = pour(self.grain, self._sizes(), cylinder.radius, cylinder.height,
                           c.fill_column * cylinder.height, c.max_fill_rounds, seed,
                           settle_fill, test=self.name)
        run = self._start(params, bed.state(density), [self._plate(), cylinder],
                          (0.0, 0.0, -G), observers, bounds=self._bounds(cylinder.height))
        check = max(int(CHECK_EVERY_S / run.dt), 1)
        run.set_wall_velocity(1, (0.0, 0.0, c.lift_speed_m_s))
        # lift until the cylinder's bottom edge clears the pile
        cleared = c.lift_speed_m_s * Elapsed() > PileTop() + c.clearance_mm * units.MM
        lift_cap = int(10 * cylinder.height / c.lift_speed_m_s / run.dt)
        run.run_until(cleared, check, lift_cap, "lift", required=True)
        run.set_wall_velocity(1, (0.0, 0.0, 0.0))
        self._settle(run, "settle")
        out = self._finish(run)
        if not out.reached("lift"):
            raise DemcalError(f"repose: the cylinder did not clear the pile within "
                              f"{lift_cap * out.dt:.3g} s of lift")
        self._check_settled(out, "settle", "after the lift")
        values, arrays = self._measure(out.position, out.radius, bed)
        lift, settled = out.events["lift"], out.events["settle"]
        # the filled cylinder's bulk density before the lift: the struck-off bed's mass
        # over the cylinder's volume, as a bench user weighs a levelled cylinder
        bulk = (float(bed.mass(density).sum())
                / (math.pi * cylinder.radius ** 2 * cylinder.height))
        values.update(n_filled=bed.n, fill_rounds=rounds, lift_time_s=lift * out.dt,
                      settle_time_s=(settled - lift) * out.dt, bulk_density_kg_m3=bulk)
        if not bed.round:
            values["spheres_per_grain"] = bed.grain.size
        return values, bed.n * bed.grain.size, out, arrays

    def _check(self) -> None:
        c, sizes = self.config, self._sizes()
        radius = 0.5 * c.cylinder_diameter_mm
        largest = 2.0 * self.grain.bounding_radius * sizes.largest
        if largest / units.MM >= radius:
            raise ConfigError(f"repose config: grains up to {largest / units.MM:.3g} mm "
                              f"(diameter_mm, diameter_std_mm) do not fit a cylinder of "
                              f"cylinder_diameter_mm = {c.cylinder_diameter_mm}: a pile needs "
                              f"grains below half its diameter, {radius:.3g} mm")
        if c.plate_size_mm <= c.cylinder_diameter_mm:
            raise ConfigError(f"repose config: plate_size_mm = {c.plate_size_mm} must exceed "
                              f"cylinder_diameter_mm = {c.cylinder_diameter_mm}")

    def _size(self) -> RunSize:
        """The most one fill round holds (the bed up to the rim and a new column, both at
        random close packing, an upper bound), and every stage run to its cap: the fill
        rounds, the lift to the rim plus the clearance, the final settling."""
        c, sizes = self.config, self._sizes()
        area = math.pi * (0.5 * c.cylinder_diameter_mm * units.MM) ** 2
        height = (1.0 + c.fill_column) * c.cylinder_height_mm * units.MM
        grains = 0.64 * area * height / (self.grain.volume * sizes.smallest ** 3)
        lift = (c.cylinder_height_mm + c.clearance_mm) * units.MM / c.lift_speed_m_s
        simulated = (c.max_fill_rounds + 1) * c.settle_cap_s + lift
        member = 2.0 * float(self.grain.radii.min()) * sizes.smallest
        return RunSize(grains * self.grain.size, simulated, self._time_step(member))

    # ------------------------------------------------------------------ stages

    def _sizes(self) -> SizeDistribution:
        c = self.config
        return sizes_of(self.particle.particle, c.diameter_mm, c.diameter_std_mm, self.name)

    def _cylinder(self) -> Cylinder:
        c = self.config
        return Cylinder((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), 0.5 * c.cylinder_diameter_mm * units.MM,
                        c.cylinder_height_mm * units.MM, self.wall.name)

    def _measure(self, position: np.ndarray, radius: np.ndarray, bed: Bodies):
        """The angle of the settled pile on its spheres' tops (a clump's members are its
        surface), its lengths in units of the mean grain (and, with ``image_method``, the
        photo method's angle)."""
        c = self.config
        d = 2.0 * float(radius.mean()) if bed.round else float(bed.diameter.mean())
        angle = repose_angle(position, radius, slab_half_width=1.5 * d, bin_width=d,
                             cap=0.5 * d, toe=1.25 * d)
        values = {
            "repose_angle_deg": angle.mean, "repose_angle_rad": float(np.radians(angle.mean)),
            "repose_angle_azimuthal_deg": azimuthal_repose_angle(position, radius, d=d),
            "repose_angle_by_direction_deg": angle.by_direction,
            "repose_angle_std_deg": angle.std,
            "pile_height_mm": angle.height / units.MM,
            "n_on_plate": len(radius), "lift_speed_m_s": c.lift_speed_m_s,
        }
        if c.image_method:  # the bench photos' method on silhouettes of the same pile
            from demcal.imaging import PhotoError
            from demcal.imaging.render import image_repose_angle

            try:
                image = image_repose_angle(position, radius)
                values["repose_angle_image_deg"] = image["angle_deg"]
                values["repose_angle_image_by_view_deg"] = image["by_view_deg"]
            except PhotoError as err:  # a monolayer has no flanks to photograph
                values["repose_angle_image_deg"] = 0.0
                values["repose_angle_image_error"] = str(err)
        return values, {"position": position.copy(), "radius": radius.copy()}

    def _settle(self, run, label: str) -> None:
        """Run until the moving energy per particle is below the threshold, checked every
        ``CHECK_EVERY_S``, for at most ``settle_cap_s``."""
        c = self.config
        check = max(int(CHECK_EVERY_S / run.dt), 1)
        run.settle(c.settle_energy_j, check, int(c.settle_cap_s / run.dt) + check, label,
                   required=True)

    def _check_settled(self, out: Outcome, label: str, when: str) -> None:
        if not out.reached(label):
            raise self._not_settled(when, out.energy[label], out.position, out.radius)

    def _not_settled(self, when, energy, position, radius) -> PileNotSettledError:
        c = self.config
        return PileNotSettledError(
            f"repose: the pile still moves {when}: kinetic energy {energy:.3g} J per "
            f"particle after settle_cap_s = {c.settle_cap_s} s (settle_energy_j = "
            f"{c.settle_energy_j:g}); raise settle_cap_s or check the parameters",
            position.copy(), radius.copy())

    def _plate(self) -> Plate:
        size = self.config.plate_size_mm * units.MM
        return Plate((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), (1.0, 0.0, 0.0), (size, size),
                     self.wall.name)

    def _bounds(self, height: float):
        half = 0.5 * self.config.plate_size_mm * units.MM + 0.02
        return ((-half, -half, -0.02), (half, half, height + 0.2))


def sizes_of(shape, diameter_mm: float | None, diameter_std_mm: float | None,
             test: str) -> SizeDistribution:
    """A test's equal-volume grain diameters: the config's (``diameter_mm``,
    ``diameter_std_mm``), else the record's measured ones, else its mean and std."""
    if diameter_mm is None and diameter_std_mm is None and shape.diameters:
        return SizeDistribution.measured(shape.diameters)
    d = diameter_mm * units.MM if diameter_mm else shape.diameter
    std = (diameter_std_mm * units.MM if diameter_std_mm is not None
           else shape.diameter_std or 0.0)
    if std > 0 and d - 2.0 * std <= 0:
        raise ConfigError(f"{test} config: diameter_std_mm = {std / units.MM:.4g}: the "
                          f"sizes, drawn within 2 standard deviations of the mean "
                          f"{d / units.MM:.4g} mm, must stay positive (std below "
                          f"{d / units.MM / 2:.4g} mm)")
    return SizeDistribution.normal(d, std, clip=2.0) if std > 0 else \
        SizeDistribution.constant(d)
