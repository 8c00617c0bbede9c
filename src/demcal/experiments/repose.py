"""The cylinder-lift angle of repose (paper: 40 mm x 120 mm acrylic cylinder, 200 x 200 mm
acrylic plate, 22.5 degrees on the bench).

1. Fill: spheres are inserted (seeded random sequential addition) into a column
   ``fill_column`` times the cylinder's height, standing on the plate inside a sleeve of
   that height, and settle (kinetic energy per particle below ``settle_energy_j``); the
   spheres whose centres lie above the rim are struck off, as a bench user levels the
   cylinder. If the bed falls short of the rim by more than a diameter, another column is
   poured on top (up to ``max_fill_rounds``). The count is reported.
2. Lift: a simulation with the cylinder of its real height (the bed keeps its positions and
   starts at rest) lifts it at ``lift_speed_m_s`` until its bottom edge clears the highest
   sphere top by ``clearance_mm``.
3. Settle: until the kinetic energy per particle falls below ``settle_energy_j``, checked
   every 0.01 s; after ``settle_cap_s`` without that, ``PileNotSettledError`` (carrying the
   positions) rather than a measurement of a moving pile.
4. Measure: ``demcal.experiments.angle.repose_angle`` from x, y, -x and -y; with
   ``image_method``, also the photo method on silhouettes seen along y and x
   (``demcal.imaging.render.image_repose_angle``), as ``repose_angle_image_deg``.

Spheres that leave the plate fall off it and are removed below it. Sizes: the material
record's diameter, normal with its ``diameter_std`` (truncated at 2 std) when it has one,
or ``diameter_std_mm`` here.
"""

from __future__ import annotations

from typing import Annotated

import numpy as np
from pydantic import Field

from demcal import units
from demcal.engine.insertion import CylinderRegion, SizeDistribution, insert_spheres
from demcal.engine.simulation import Simulation
from demcal.engine.state import ParticleState
from demcal.errors import DemcalError
from demcal.experiments.angle import repose_angle
from demcal.experiments.base import ContactParameters, Experiment, ExperimentConfig, Observer
from demcal.geometry.walls import Cylinder, Plate

G = 9.81
CHECK_EVERY_S = 0.01


class PileNotSettledError(DemcalError):
    """The pile still moved at the time cap; ``position`` and ``radius`` hold its state."""

    def __init__(self, message: str, position: np.ndarray, radius: np.ndarray):
        super().__init__(message)
        self.position, self.radius = position, radius


class ReposeConfig(ExperimentConfig):
    """The paper's set-up. The paper states no lift speed; 0.01 m/s by default: at the
    paper's final parameters it gives 21.8 +- 3.4 degrees over 5 seeds (paper: 22.3
    simulated, 22.5 on the bench) in under 20 s; slower lifts raise the angle (29 degrees
    at 0.005 m/s) and cost proportionally more time (docs/validation.md has the sweep)."""

    cylinder_diameter_mm: Annotated[float, Field(gt=0)] = 40.0
    cylinder_height_mm: Annotated[float, Field(gt=0)] = 120.0
    plate_size_mm: Annotated[float, Field(gt=0)] = 200.0
    lift_speed_m_s: Annotated[float, Field(gt=0, le=10)] = 0.01
    clearance_mm: Annotated[float, Field(ge=0)] = 5.0
    diameter_mm: Annotated[float, Field(gt=0)] | None = None
    diameter_std_mm: Annotated[float, Field(ge=0)] | None = None
    fill_column: Annotated[float, Field(ge=1, le=10)] = 3.0
    max_fill_rounds: Annotated[int, Field(ge=1, le=10)] = 4
    settle_energy_j: Annotated[float, Field(gt=0)] = 1e-9
    settle_cap_s: Annotated[float, Field(gt=0)] = 3.0
    image_method: bool = False  # also measure silhouettes as photos (demcal.imaging)


class CylinderLiftReposeTest(Experiment):
    name = "repose"
    Config = ReposeConfig

    def _run(self, params: ContactParameters, seed: int, observers: list[Observer]):
        c = self.config
        r_cyl, h_cyl = 0.5 * c.cylinder_diameter_mm * units.MM, c.cylinder_height_mm * units.MM
        pos, rad, rounds = self._fill(params, seed, observers, r_cyl, h_cyl)
        n_filled = len(rad)
        state = ParticleState.spheres(pos, rad, self.particle.density)
        cylinder = Cylinder((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), r_cyl, h_cyl, self.wall.name)
        sim = self._simulation(params, state, [self._plate(), cylinder], (0.0, 0.0, -G),
                               observers, bounds=self._bounds(h_cyl))
        sim.set_wall_velocity(1, (0.0, 0.0, c.lift_speed_m_s))
        check = max(int(CHECK_EVERY_S / sim.dt), 1)
        lift_time = 0.0
        while True:  # lift until the bottom edge clears the pile
            sim.run(check)
            lift_time += check * sim.dt
            tops = state.position[~state.removed, 2] + state.radius[~state.removed]
            if c.lift_speed_m_s * lift_time > tops.max() + c.clearance_mm * units.MM:
                break
        sim.set_wall_velocity(1, (0.0, 0.0, 0.0))
        settle_time = self._settle(sim, c.settle_cap_s, "after the lift")
        keep = ~state.removed
        angle = repose_angle(state.position[keep], state.radius[keep])
        values = {
            "repose_angle_deg": angle.mean, "repose_angle_rad": float(np.radians(angle.mean)),
            "repose_angle_by_direction_deg": angle.by_direction,
            "repose_angle_std_deg": angle.std,
            "pile_height_mm": angle.height / units.MM,
            "n_filled": n_filled, "n_on_plate": int(keep.sum()), "fill_rounds": rounds,
            "lift_speed_m_s": c.lift_speed_m_s, "lift_time_s": lift_time,
            "settle_time_s": settle_time,
        }
        if c.image_method:  # the bench photos' method on silhouettes of the same pile
            from demcal.imaging import PhotoError
            from demcal.imaging.render import image_repose_angle

            try:
                image = image_repose_angle(state.position[keep], state.radius[keep])
                values["repose_angle_image_deg"] = image["angle_deg"]
                values["repose_angle_image_by_view_deg"] = image["by_view_deg"]
            except PhotoError as err:  # a monolayer has no flanks to photograph
                values["repose_angle_image_deg"] = 0.0
                values["repose_angle_image_error"] = str(err)
        arrays = {"position": state.position[keep].copy(), "radius": state.radius[keep].copy()}
        return values, n_filled, sim, arrays

    # ------------------------------------------------------------------ stages

    def _sizes(self) -> SizeDistribution:
        c, shape = self.config, self.particle.particle
        d = c.diameter_mm * units.MM if c.diameter_mm else shape.diameter
        std = (c.diameter_std_mm * units.MM if c.diameter_std_mm is not None
               else shape.diameter_std or 0.0)
        return SizeDistribution.normal(d, std, clip=2.0) if std > 0 else \
            SizeDistribution.constant(d)

    def _fill(self, params, seed, observers, r_cyl, h_cyl):
        """Pour and settle columns into a sleeve until the bed reaches the rim; strike off."""
        c = self.config
        sizes = self._sizes()
        rng = np.random.SeedSequence(seed)
        pos, rad = np.zeros((0, 3)), np.zeros(0)
        top = 0.0
        for rounds in range(1, c.max_fill_rounds + 1):
            r_max = sizes.largest / 2
            column = CylinderRegion((0.0, 0.0, top), r_cyl - 1.01 * r_max,
                                    c.fill_column * h_cyl)
            new_pos, new_rad = insert_spheres(column, sizes, None,
                                              seed=int(rng.spawn(1)[0].generate_state(1)[0]),
                                              avoid=(pos, rad) if len(rad) else None)
            pos, rad = np.vstack([pos, new_pos]), np.concatenate([rad, new_rad])
            state = ParticleState.spheres(pos, rad, self.particle.density)
            sleeve = Cylinder((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), r_cyl,
                              top + c.fill_column * h_cyl + 2 * r_max, self.wall.name)
            sim = self._simulation(params, state, [self._plate(), sleeve], (0.0, 0.0, -G),
                                   observers, bounds=self._bounds(top + c.fill_column * h_cyl))
            self._settle(sim, c.settle_cap_s, f"while filling (round {rounds})")
            keep = ~state.removed & (state.position[:, 2] <= h_cyl)
            pos, rad = state.position[keep].copy(), state.radius[keep].copy()
            top = float((pos[:, 2] + rad).max()) if len(rad) else 0.0
            if top >= h_cyl - 2 * r_max:
                return pos, rad, rounds
        raise DemcalError(f"repose: the bed reached {top / units.MM:.1f} mm of the "
                          f"{c.cylinder_height_mm} mm cylinder after max_fill_rounds = "
                          f"{c.max_fill_rounds}; raise it or fill_column")

    def _settle(self, sim: Simulation, cap: float, when: str) -> float:
        """Run until the kinetic energy per particle is below the threshold; its time [s]."""
        state, c = sim.state, self.config
        check = max(int(CHECK_EVERY_S / sim.dt), 1)
        start = sim.time
        while True:
            sim.run(check)
            left = int((~state.removed).sum())
            energy = state.kinetic_energy() / max(left, 1)
            if energy < c.settle_energy_j:
                return sim.time - start
            if sim.time - start > cap:
                keep = ~state.removed
                raise PileNotSettledError(
                    f"repose: the pile still moves {when}: kinetic energy {energy:.3g} J per "
                    f"particle after settle_cap_s = {cap} s (settle_energy_j = "
                    f"{c.settle_energy_j:g}); raise settle_cap_s or check the parameters",
                    state.position[keep].copy(), state.radius[keep].copy())

    def _plate(self) -> Plate:
        size = self.config.plate_size_mm * units.MM
        return Plate((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), (1.0, 0.0, 0.0), (size, size),
                     self.wall.name)

    def _bounds(self, height: float):
        half = 0.5 * self.config.plate_size_mm * units.MM + 0.02
        return ((-half, -half, -0.02), (half, half, height + 0.2))
