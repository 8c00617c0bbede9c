"""A settled 500-bean bed with epsd rolling resistance comes to rest instead of creeping."""

import numpy as np

from demcal.contact.hertz_mindlin import HertzMindlin
from demcal.engine.insertion import CylinderRegion, SizeDistribution, insert_spheres
from demcal.engine.simulation import Simulation
from demcal.engine.state import ParticleState
from demcal.geometry.walls import Cylinder, Plane
from demcal.materials import load_interaction, load_material


def test_epsd_bed_kinetic_energy_decays_not_creeps():
    """500 SN29 beans (the paper's pair parameters) poured into a 60 mm cylinder settle;
    once the last rearrangements end their translational kinetic energy stays below
    1e-14 J per bean. (The constant-torque laws plateau at 1e-13 to 1e-9 J per bean here,
    depending on the run, chattering at ~1e-3 m/s: see docs/validation.md. Spin about a
    contact normal is not resisted by epsd or cdt, which remove torsion, so the test
    watches translation.)"""
    soy, acrylic = load_material("soybean_sn29"), load_material("acrylic")
    model = HertzMindlin((soy, acrylic), (load_interaction("soybean_sn29", "acrylic"),
                                          load_interaction("soybean_sn29", "soybean_sn29")),
                         rolling="epsd")
    pos, rad = insert_spheres(CylinderRegion((0, 0, 0), 0.03, 0.2),
                              SizeDistribution.normal(7.12e-3, 0.2e-3), 500, seed=3)
    state = ParticleState.spheres(pos, rad, soy.density)
    walls = [Plane((0, 0, 0), (0, 0, 1), "acrylic"),
             Cylinder((0, 0, 0), (0, 0, 1), 0.03, 0.2, "acrylic")]
    sim = Simulation(model, state, walls)
    energy = []

    def watch(s):
        energy.append(0.5 * np.mean(s.state.mass * (s.state.velocity**2).sum(axis=1)))

    sim.run(int(0.8 / sim.dt))  # pour and settle (the last rearrangements end near 0.65 s)
    sim.add_observer(int(0.025 / sim.dt), watch)
    sim.run(int(0.2 / sim.dt))
    # J per bean: 1e-14 J is a speed of ~1e-5 m/s; the standard law stays above 1e-13
    assert max(energy) < 1e-14
