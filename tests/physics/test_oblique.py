"""Oblique impacts against rigid-body impulse theory (gross sliding) and against an
independent solution of the Hertz-Mindlin no-slip contact (the sticking branch).

The set-ups are those of Chung & Ooi (2011), "Benchmark tests for verifying discrete
element modelling codes at particle impact level", Granular Matter 13:643-656: test 4
(sphere on a plane, varying incident angle), test 6 (sphere on a plane, normal velocity and
incident spin) and test 7 (two identical spheres, normal and tangential velocity), with the
stiff alumina sphere of their test 4 (E = 380 GPa, nu = 0.23, 4000 kg/m^3, R = 2.55 mm,
mu = 0.092, 3.9 m/s), whose overlap stays below 0.3 % of R so that rigid-body theory applies.
Where the contact slides throughout the impact (Maw, Barber & Fawcett 1976) the tangential
impulse is mu times the normal one, so the rebound follows exactly: sphere-plane
v_t' = v_t - mu (1 + e) v_n and w' R = w R - (5/2) mu (1 + e) v_n (I = 2/5 m R^2); sliding
throughout holds when tan(theta) > (7/2) mu (1 + e) for test 4.

Below that angle the contact sticks for part of the impact, and the rebound depends on the
tangential stiffness 8 G* sqrt(R* delta): the engine is checked there against the same
contact law solved as an ODE with its stick-slip switches as events
(``tests/mindlin_reference.py``), at 1-85 deg.

Two model effects are measured here, not hidden (docs/validation.md): the damped normal force
turns slightly tensile at the end of a contact, and the Coulomb cap mu |F_n| then adds
tangential impulse (at e = 0.5 the tangential impulse is 3-13 % high; e >= 0.9 below
0.5 %, tested); and the torque arm is R - delta, so soft beans (SN29, delta/R ~ 2 %) rebound
with 1-2 % less spin than rigid theory.
"""

import math

import numpy as np
import pytest

from demcal.contact.hertz_mindlin import HertzMindlin
from demcal.engine.simulation import Simulation
from demcal.engine.state import ParticleState
from demcal.geometry.walls import Plane
from demcal.materials import Interaction, Material, ParticleShape
from tests.engine_cases import hertz_e_star, mindlin_g_star
from tests.mindlin_reference import oblique_impact

R = 2.55e-3
MU = 0.092
SPEED = 3.9
DT = 1.5e-7  # about 55 steps per impact
ALUMINA = Material(name="alumina", kind="particle", density=4000.0, poisson_ratio=0.23,
                   youngs_modulus=380e9, particle=ParticleShape(diameter=2 * R))
ALUMINA_WALL = Material(name="alumina_wall", kind="wall", density=4000.0, poisson_ratio=0.23,
                        youngs_modulus=380e9)


def _model(e):
    pairs = [Interaction(materials=m, restitution=e, static_friction=MU, rolling_friction=0.0)
             for m in (("alumina", "alumina_wall"), ("alumina", "alumina"))]
    return HertzMindlin((ALUMINA, ALUMINA_WALL), tuple(pairs))


def _bounce(e, velocity, spin=(0.0, 0.0, 0.0)):
    state = ParticleState.spheres([[0, 0, R + 1e-7]], R, ALUMINA.density,
                                  velocity=[velocity], angular_velocity=[spin])
    floor = Plane((0, 0, 0), (0, 0, 1), "alumina_wall")
    sim = Simulation(_model(e), state, [floor], gravity=(0, 0, 0), dt=DT)
    sim.run(int(0.2 * R / abs(velocity[2]) / DT))
    assert sim.contacts() == 0 and sim.wall_contacts().i.size == 0, "still in contact"
    return sim.state


@pytest.mark.parametrize("e", [1.0, 0.9])
@pytest.mark.parametrize("angle_deg", [45.0, 60.0, 75.0])
def test_sliding_oblique_impact_on_a_plane_follows_impulse_theory(angle_deg, e):
    """Chung & Ooi test 4, sliding branch: constant speed, varying incident angle."""
    theta = math.radians(angle_deg)
    assert math.tan(theta) > 3.5 * MU * (1 + e)
    vt, vn = SPEED * math.sin(theta), SPEED * math.cos(theta)
    s = _bounce(e, [vt, 0.0, -vn])
    assert s.velocity[0, 2] == pytest.approx(e * vn, rel=0.01)
    assert s.velocity[0, 0] == pytest.approx(vt - MU * (1 + e) * vn, rel=0.01)
    # a sphere sliding in +x gets friction in -x at its bottom: spin about +y
    assert s.angular_velocity[0, 1] * R == pytest.approx(2.5 * MU * (1 + e) * vn, rel=0.01)
    assert abs(s.angular_velocity[0, 0]) + abs(s.angular_velocity[0, 2]) < 1e-9


@pytest.mark.parametrize("e", [1.0, 0.9])
def test_spinning_sphere_dropped_on_a_plane_is_kicked_sideways(e):
    """Chung & Ooi test 6, sliding branch: normal velocity with incident spin."""
    vn = 1.0
    w0 = 3.0 / R  # the contact point slips at 3 m/s, well above 7/2 mu (1 + e) vn
    s = _bounce(e, [0.0, 0.0, -vn], spin=[0.0, w0, 0.0])
    # spin +y moves the bottom point to -x; friction pushes the sphere to +x
    assert s.velocity[0, 0] == pytest.approx(MU * (1 + e) * vn, rel=0.01)
    assert s.angular_velocity[0, 1] * R == pytest.approx(w0 * R - 2.5 * MU * (1 + e) * vn,
                                                         rel=0.01)


@pytest.mark.parametrize("e", [1.0, 0.9])
def test_oblique_pair_impact_conserves_momentum_and_follows_impulse_theory(e):
    """Chung & Ooi test 7, sliding branch: two identical spheres, normal and tangential
    relative velocity; each receives the tangential impulse mu P_n."""
    vn, vt = 2.0, 3.0
    gap = 1e-7
    state = ParticleState.spheres([[-R - gap, 0, 0], [R + gap, 0, 0]], R, ALUMINA.density,
                                  velocity=[[vn / 2, vt / 2, 0], [-vn / 2, -vt / 2, 0]])
    sim = Simulation(_model(e), state, [], gravity=(0, 0, 0), dt=DT)
    p0 = state.momentum().copy()
    sim.run(int(0.2 * R / vn / DT))
    assert sim.contacts() == 0
    s = sim.state
    assert np.abs(s.momentum() - p0).max() < 1e-15
    assert s.velocity[1, 0] - s.velocity[0, 0] == pytest.approx(e * vn, rel=0.01)
    # P_n = m* (1 + e) vn with m* = m / 2; each sphere's tangential velocity changes by mu P_n/m
    dv = MU * (1 + e) * vn / 2
    assert s.velocity[0, 1] == pytest.approx(vt / 2 - dv, rel=0.01)
    assert s.velocity[1, 1] == pytest.approx(-vt / 2 + dv, rel=0.01)
    spin = 2.5 * dv / R
    assert s.angular_velocity[0, 2] == pytest.approx(-spin, rel=0.01)
    assert s.angular_velocity[1, 2] == pytest.approx(-spin, rel=0.01)


# Chung & Ooi's test 4 angles, with 1-4 deg where the contact sticks from the start
ANGLES = (1.0, 3.0, 4.5, 5.0, 7.0, 10.0, 15.0, 20.0, 25.0, 30.0, 45.0, 60.0, 85.0)


def _bounces(angles, dt=DT):
    """One sphere per angle, side by side on one plane, at SPEED; e = 1."""
    pos = [[4 * R * k, 0.0, R + 1e-7] for k in range(len(angles))]
    vel = [[SPEED * math.sin(math.radians(a)), 0.0, -SPEED * math.cos(math.radians(a))]
           for a in angles]
    state = ParticleState.spheres(pos, R, ALUMINA.density, velocity=vel)
    floor = Plane((0, 0, 0), (0, 0, 1), "alumina_wall")
    sim = Simulation(_model(1.0), state, [floor], gravity=(0, 0, 0), dt=dt)
    sim.run(int(0.2 * R / (SPEED * math.cos(math.radians(max(angles)))) / dt))
    assert sim.wall_contacts().i.size == 0, "still in contact"
    return sim.state


def test_sticking_and_sliding_impacts_follow_the_mindlin_contact_solved_exactly():
    """Chung & Ooi test 4 across its sticking branch, e = 1, against the ODE solution of the
    same contact law. Compared as the tangential impulse and spin over their gross-sliding
    values (mu (1 + e) vn and 5/2 of it): 1 at the angles that slide throughout.

    The engine's error is second order in dt: at most 1.5e-3 at DT, 3.7e-4 at DT/2 (110
    steps per impact, used here); 1e-3 holds it, where the spring stretched by the
    end-of-step velocity alone (first order) is off by 7e-3 at 1 deg and a tangential
    stiffness 10 % off by 3e-2."""
    s = _bounces(ANGLES, dt=DT / 2)
    m = s.mass[0]
    e_star, gs = hertz_e_star(ALUMINA, ALUMINA_WALL), mindlin_g_star(ALUMINA, ALUMINA_WALL)
    for k, angle in enumerate(ANGLES):
        vt, vn = SPEED * math.sin(math.radians(angle)), SPEED * math.cos(math.radians(angle))
        ref = oblique_impact(e_star, gs, R, m, MU, vn, vt)
        sliding = MU * 2.0 * vn
        impulse = (s.velocity[k, 0] - vt) / sliding
        spin = -s.angular_velocity[k, 1] * R / (2.5 * sliding)  # + where it adds to vt
        assert impulse == pytest.approx(ref["dv_t"] / sliding, abs=1e-3), angle
        assert spin == pytest.approx(ref["spin_r"] / (2.5 * sliding), abs=1e-3), angle
        assert s.velocity[k, 2] == pytest.approx(vn, rel=1e-4)
    # the reference itself: sticking from the start below atan(mu E* / (6 G*)) = 4.0 deg,
    # sliding throughout from tan(theta) >= (7/2) mu (1 + e) (32.8 deg; here from 30 deg
    # since the spin's arm R - delta changes the contact point's response)
    slips = [oblique_impact(e_star, gs, R, m, MU, SPEED * math.cos(math.radians(a)),
                            SPEED * math.sin(math.radians(a)))["slip_fraction"] for a in ANGLES]
    assert slips[0] < 0.01 and 0.1 < slips[2] < 0.9 and slips[-4] == 1.0
