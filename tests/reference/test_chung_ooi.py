"""Chung & Ooi (2011) test 4 against the paper's own curve: the tangential coefficient of
restitution of a sphere on a rigid plane against the incident angle
(``data/chung_ooi_2011_test4.csv``, digitised from their figure).

Their inputs: alumina (E 380 GPa, nu 0.23, 4000 kg/m^3) and an aluminium alloy (70 GPa,
0.33, 2700 kg/m^3), R 2.5 mm, 3.9 m/s, e = 0.98, mu = 0.092; here on a plane 1e6 times
stiffer than the sphere, 400 steps a contact. The tolerance of each point is what the
digitising allows: 0.006 in v_t'/v_t (about one line width of the figure's 0-1 axis)
plus 0.2 deg of incident angle times the curve's local slope (where v_t'/v_t falls from
0.95 to 0.69 between 5 and 10 deg, 0.2 deg is 0.01). demcal is within 0.013 at 5 deg and
0.005 elsewhere; a tangential stiffness 10 % low moves 5-15 deg by 0.01-0.07 and fails
it.
"""

import csv
import math
from pathlib import Path

import numpy as np
import pytest

from demcal.contact.hertz_mindlin import HertzMindlin
from demcal.engine.simulation import Simulation
from demcal.engine.state import ParticleState
from demcal.geometry.walls import Plane
from demcal.materials import Interaction, Material, ParticleShape
from tests.engine_cases import hertz_e_star, hertz_impact_time

DATA = Path(__file__).parent / "data" / "chung_ooi_2011_test4.csv"
R, SPEED, MU, E = 0.0025, 3.9, 0.092, 0.98
MATERIALS = {"alumina": (3.8e11, 0.23, 4000.0), "al_alloy": (7.0e10, 0.33, 2700.0)}


def _curve(material):
    with DATA.open() as f:
        rows = [r for r in csv.DictReader(line for line in f if not line.startswith("#"))
                if r["material"] == material]
    return (np.array([float(r["angle_deg"]) for r in rows]),
            np.array([float(r["tangential_restitution"]) for r in rows]))


@pytest.mark.parametrize("material", list(MATERIALS))
def test_tangential_restitution_follows_the_papers_curve(material):
    e_mod, nu, rho = MATERIALS[material]
    sphere = Material(name=material, kind="particle", density=rho, poisson_ratio=nu,
                      youngs_modulus=e_mod, particle=ParticleShape(diameter=2 * R))
    plane = Material(name="rigid", kind="wall", density=rho, poisson_ratio=nu,
                     youngs_modulus=1e6 * e_mod)
    pairs = tuple(Interaction(materials=m, restitution=E, static_friction=MU,
                              rolling_friction=0.0)
                  for m in ((material, "rigid"), (material, material)))
    model = HertzMindlin((sphere, plane), pairs)
    angles, paper = _curve(material)
    pos = [[6 * R * k, 0.0, R + 1e-9] for k in range(angles.size)]
    vel = [[SPEED * math.sin(math.radians(a)), 0.0, -SPEED * math.cos(math.radians(a))]
           for a in angles]
    state = ParticleState.spheres(pos, R, rho, velocity=vel)
    m = state.mass[0]
    e_star = hertz_e_star(sphere, plane)
    dt = hertz_impact_time(m, R, e_star, SPEED) / 400
    slowest = hertz_impact_time(m, R, e_star, SPEED * math.cos(math.radians(angles.max())))
    sim = Simulation(model, state, [Plane((0, 0, 0), (0, 0, 1), "rigid")],
                     gravity=(0, 0, 0), dt=dt)
    sim.run(int(2 * slowest / dt) + 100)
    assert sim.wall_contacts().i.size == 0
    own = sim.state.velocity[:, 0] / np.array(vel)[:, 0]
    slope = np.abs(np.gradient(paper, angles))
    tolerance = 0.006 + 0.2 * slope
    assert np.all(np.abs(own - paper) < tolerance), np.round(own - paper, 4)
