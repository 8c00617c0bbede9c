"""Chung & Ooi (2011) test 4 on both engines: a sphere on a plane and two identical spheres,
constant speed, incident angles 1-85 deg through the sticking branch, e = 1 and 0.9.

LIGGGHTS' ``model hertz tangential history`` is the same Hertz-Mindlin no-slip law written
independently (its tangential spring, Coulomb cap and damping); the two engines must give
the same rebound. Compared as the tangential impulse and spin over their gross-sliding
values, as in tests/physics/test_oblique.py.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from demcal.contact.hertz_mindlin import HertzMindlin
from demcal.engine.simulation import Simulation
from demcal.engine.state import ParticleState
from demcal.geometry.walls import Plane
from demcal.liggghts.deck import Deck
from demcal.materials import Interaction
from tests.physics.test_oblique import ALUMINA, ALUMINA_WALL, ANGLES, DT, MU, SPEED, R


def _model(e):
    pairs = [Interaction(materials=m, restitution=e, static_friction=MU, rolling_friction=0.0)
             for m in (("alumina", "alumina_wall"), ("alumina", "alumina"))]
    return HertzMindlin((ALUMINA, ALUMINA_WALL), tuple(pairs), rolling="cdt_relative")


def _state(pair):
    """Per angle a sphere above the plane, or two spheres meeting along y; 6 R apart."""
    pos, vel = [], []
    for k, a in enumerate(ANGLES):
        vt, vn = SPEED * math.sin(math.radians(a)), SPEED * math.cos(math.radians(a))
        if pair:
            pos += [[6 * R * k, -R - 1e-7, 0.0], [6 * R * k, R + 1e-7, 0.0]]
            vel += [[vt / 2, vn / 2, 0.0], [-vt / 2, -vn / 2, 0.0]]
        else:
            pos.append([6 * R * k, 0.0, R + 1e-7])
            vel.append([vt, 0.0, -vn])
    return ParticleState.spheres(pos, R, ALUMINA.density, velocity=vel)


def _rebounds(velocity, spin, pair, e):
    """(impulse, spin) per angle over their gross-sliding values; + along the slip."""
    out = []
    for k, a in enumerate(ANGLES):
        vt, vn = SPEED * math.sin(math.radians(a)), SPEED * math.cos(math.radians(a))
        sliding = MU * (1 + e) * vn  # the change of the relative tangential velocity
        if pair:  # each sphere takes half of it, and 5/4 of it as spin times R
            i = 2 * k
            out.append(((2 * velocity[i, 0] - vt) / sliding,
                        -spin[i, 2] * R / (1.25 * sliding)))
        else:
            out.append(((velocity[k, 0] - vt) / sliding, -spin[k, 1] * R / (2.5 * sliding)))
    return np.array(out)


# Where the contact slides throughout, both give rigid-body theory to 1e-4. Where it sticks
# they differ by up to 2.0e-3 at e = 1 (no dashpot; each is within 1.5e-3 and 2.7e-3 of the
# ODE solution, tests/physics/test_oblique.py) and 6.5e-3 at e = 0.9, where the tangential
# dashpot acts on demcal's end-of-step velocity and on LIGGGHTS' half-step one. A tangential
# stiffness 10 % off moves the sticking branch by 3.0-3.6e-2, a first-order spring by
# 1.4-2.2e-2.
TOLERANCE = {1.0: 3e-3, 0.9: 1e-2}


@pytest.mark.parametrize("e", [1.0, 0.9])
@pytest.mark.parametrize("pair", [False, True], ids=["sphere-plane", "sphere-sphere"])
def test_oblique_impacts_agree_on_both_engines(liggghts, pair, e):
    model, walls = _model(e), [] if pair else [Plane((0, 0, 0), (0, 0, 1), "alumina_wall")]
    steps = int(0.2 * R / (SPEED * math.cos(math.radians(max(ANGLES)))) / DT)
    sim = Simulation(model, _state(pair), walls, gravity=(0, 0, 0), dt=DT)
    sim.run(steps)
    assert sim.contacts() == 0 and sim.wall_contacts().i.size == 0
    deck = Deck(model, _state(pair), walls, (0.0, 0.0, 0.0), dt=DT,
                bounds=((-6 * R, -6 * R, -6 * R), (6 * R * len(ANGLES), 6 * R, 6 * R)))
    deck.run(steps)
    deck.write_final()
    final = deck.execute().final()
    lg = _rebounds(np.column_stack([final[f"v{c}"] for c in "xyz"]),
                   np.column_stack([final[f"omega{c}"] for c in "xyz"]), pair, e)
    own = _rebounds(sim.state.velocity, sim.state.angular_velocity, pair, e)
    assert np.abs(own - lg).max() < TOLERANCE[e], np.abs(own - lg).max(axis=1)
    # the sticking branch is in the comparison: at small angles far from sliding's 1
    assert np.all(np.abs(own[:4, 0]) < 0.1)


def test_two_spheres_of_different_radii_and_materials_agree_on_both_engines(liggghts):
    """Chung & Ooi test 8 (tests/physics/test_oblique.py: two sizes, two materials, the
    first sphere spinning, e = 1, 400 steps a contact) on both engines: the tangential
    velocity change and both spins over their gross-sliding value within 1e-3 (each
    engine's step error; demcal is within 2.2e-4 of the ODE solution)."""
    from tests.physics.test_oblique import pair8_model, pair8_rebounds, pair8_state, pair8_steps

    model = replace(pair8_model(), rolling="cdt_relative")  # no rolling friction anyway
    dt, steps = pair8_steps(pair8_state(), model)
    sim = Simulation(model, pair8_state(), [], gravity=(0, 0, 0), dt=dt)
    sim.run(steps)
    deck = Deck(model, pair8_state(), [], (0.0, 0.0, 0.0), dt=dt,
                bounds=((-1.0, -1.0, -1.0), (1.0, sim.state.n + 1.0, 1.0)))
    deck.run(steps)
    deck.write_final()
    final = deck.execute().final()
    lg = pair8_rebounds(np.column_stack([final[f"v{c}"] for c in "xyz"]),
                        np.column_stack([final[f"omega{c}"] for c in "xyz"]))
    own = pair8_rebounds(sim.state.velocity, sim.state.angular_velocity)
    assert np.abs(own - lg).max() < 1e-3, np.abs(own - lg).max(axis=0)
