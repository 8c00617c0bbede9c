"""A settled 500-bean bed with epsd rolling resistance comes to rest instead of creeping."""

import numpy as np
import pytest

from demcal.contact.hertz_mindlin import HertzMindlin
from demcal.engine.insertion import CylinderRegion, SizeDistribution, insert_spheres
from demcal.engine.simulation import Simulation
from demcal.engine.state import ParticleState
from demcal.geometry.walls import Cylinder, Plane
from demcal.materials import load_interaction, load_material

pytestmark = pytest.mark.slow


def _settle(rolling: str) -> tuple[float, float]:
    """500 SN29 beans (the paper's pair parameters) poured into a 60 mm cylinder: the
    largest translational kinetic energy per bean [J] early in the watch
    (0.5-0.625 s) and over the last 0.2 s (0.8-1.0 s)."""
    soy, acrylic = load_material("soybean_sn29"), load_material("acrylic")
    model = HertzMindlin((soy, acrylic), (load_interaction("soybean_sn29", "acrylic"),
                                          load_interaction("soybean_sn29", "soybean_sn29")),
                         rolling=rolling)
    pos, rad = insert_spheres(CylinderRegion((0, 0, 0), 0.03, 0.2),
                              SizeDistribution.normal(7.12e-3, 0.2e-3), 500, seed=3)
    state = ParticleState.spheres(pos, rad, soy.density)
    walls = [Plane((0, 0, 0), (0, 0, 1), "acrylic"),
             Cylinder((0, 0, 0), (0, 0, 1), 0.03, 0.2, "acrylic")]
    sim = Simulation(model, state, walls)
    energy = []

    def watch(s):
        energy.append(0.5 * np.mean(s.state.mass * (s.state.velocity**2).sum(axis=1)))

    sim.run(int(0.5 / sim.dt))  # the pour and most of the settling
    sim.add_observer(int(0.025 / sim.dt), watch)
    sim.run(int(0.5 / sim.dt))
    e = np.array(energy)
    return float(e[: len(e) // 4].max()), float(e[-len(e) * 2 // 5:].max())


# 1e-14 J per bean is a speed of ~1e-5 m/s: a bed at rest, not one creeping at ~1e-3 m/s
AT_REST_J = 1e-14


def test_epsd_bed_kinetic_energy_decays_not_creeps():
    """With epsd rolling resistance the bed comes to rest: its energy falls a hundredfold
    from the last rearrangements and stays below 1e-14 J per bean. (Spin about a contact
    normal is not resisted by epsd or cdt, which remove torsion, so the test watches
    translation.)"""
    early, late = _settle("epsd")
    assert late < AT_REST_J
    assert late < 1e-2 * early


def test_the_standard_law_fails_the_same_test():
    """The control that shows the test can fail: EDEM's constant-torque law keeps the bed
    chattering at 1e-13 to 1e-9 J per bean (docs/validation.md)."""
    _, late = _settle("standard")
    assert late > AT_REST_J
