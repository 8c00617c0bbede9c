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
from tests.engine_cases import (
    hertz_e_star,
    hertz_impact_time,
    mindlin_g_star,
    run_counting_rebuilds,
)
from tests.mindlin_reference import oblique_contact, oblique_impact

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


def _plane_impacts(angles, dt=DT, skin=0.3):
    """One sphere per angle, side by side on one plane, at SPEED; e = 1: the simulation
    and the steps that run every sphere past its contact."""
    pos = [[4 * R * k, 0.0, R + 1e-7] for k in range(len(angles))]
    vel = [[SPEED * math.sin(math.radians(a)), 0.0, -SPEED * math.cos(math.radians(a))]
           for a in angles]
    state = ParticleState.spheres(pos, R, ALUMINA.density, velocity=vel)
    floor = Plane((0, 0, 0), (0, 0, 1), "alumina_wall")
    sim = Simulation(_model(1.0), state, [floor], gravity=(0, 0, 0), dt=dt, skin=skin)
    return sim, int(0.2 * R / (SPEED * math.cos(math.radians(max(angles)))) / dt)


def _bounces(angles, dt=DT):
    """The state after ``_plane_impacts``."""
    sim, steps = _plane_impacts(angles, dt)
    sim.run(steps)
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


PAIR_ANGLES = (1.0, 3.0, 5.0, 7.0, 10.0)  # the sticking branch


def _pair_bounces(skin):
    """Per angle two alumina spheres meeting at SPEED (relative) along y, 6 R apart from
    the next pair; e = 1, dt = DT / 2."""
    pos, vel = [], []
    for k, a in enumerate(PAIR_ANGLES):
        vt, vn = SPEED * math.sin(math.radians(a)), SPEED * math.cos(math.radians(a))
        pos += [[6 * R * k, -R - 1e-7, 0.0], [6 * R * k, R + 1e-7, 0.0]]
        vel += [[vt / 2, vn / 2, 0.0], [-vt / 2, -vn / 2, 0.0]]
    state = ParticleState.spheres(pos, R, ALUMINA.density, velocity=vel)
    sim = Simulation(_model(1.0), state, [], gravity=(0, 0, 0), dt=DT / 2, skin=skin)
    steps = int(0.2 * R / (SPEED * math.cos(math.radians(45.0))) / sim.dt)
    rebuilds = run_counting_rebuilds(sim, steps)
    assert sim.contacts() == 0
    return sim.state, rebuilds


def test_a_pair_contact_keeps_its_history_across_many_list_rebuilds():
    """Chung & Ooi test 7 (two identical spheres, normal and tangential velocity) through
    the sticking branch, e = 1, with a skin of 1e-3 R: the lists are rebuilt every few
    steps, dozens of times within a contact, so the tangential spring is carried from book
    to book again and again. The rebound follows the Mindlin contact solved as an ODE
    (``tests/mindlin_reference.py``, pair) within 6e-3 of the sliding impulse, and is the
    same bits as with the default skin (a few rebuilds in all). The tolerance: the ODE
    keeps the normal fixed, while two spheres' centres' line turns as they pass each
    other, which moves the tangential impulse by up to 4e-3 at 10 deg (1.7e-3 at 1 deg;
    the engine converges to it as dt shrinks). A history dropped at a rebuild restarts
    the spring from zero: off by far more in the sticking branch."""
    own, rebuilds = _pair_bounces(skin=1e-3)
    default, few = _pair_bounces(skin=0.3)
    assert rebuilds > 20 * few
    assert np.array_equal(own.velocity, default.velocity)
    m = own.mass[0]
    e_star, gs = hertz_e_star(ALUMINA, ALUMINA), mindlin_g_star(ALUMINA, ALUMINA)
    for k, angle in enumerate(PAIR_ANGLES):
        vt, vn = SPEED * math.sin(math.radians(angle)), SPEED * math.cos(math.radians(angle))
        ref = oblique_impact(e_star, gs, R, m, MU, vn, vt, pair=True)
        sliding = MU * 2.0 * vn  # the change of the relative tangential velocity
        i = 2 * k
        impulse = (own.velocity[i, 0] - own.velocity[i + 1, 0] - vt) / sliding
        spin = -own.angular_velocity[i, 2] * R / (1.25 * sliding)
        assert impulse == pytest.approx(ref["dv_t"] / sliding, abs=6e-3), angle
        assert spin == pytest.approx(ref["spin_r"] / (1.25 * sliding), abs=6e-3), angle


def test_a_wall_contact_keeps_its_history_across_many_list_rebuilds():
    """Test 4 through its sticking branch as above, with a skin of 1e-3 R: the wall book
    is rebuilt dozens of times within each contact, and the rebounds are the same bits as
    with the default skin (20 times fewer rebuilds) and within 1e-3 of the ODE's (as there)."""
    runs = {}
    for skin in (1e-3, 0.3):
        sim, steps = _plane_impacts(ANGLES, dt=DT / 2, skin=skin)
        rebuilds = run_counting_rebuilds(sim, steps)
        assert sim.wall_contacts().i.size == 0, "still in contact"
        runs[skin] = sim.state, rebuilds
    (s, fine), (default, few) = runs[1e-3], runs[0.3]
    assert fine > 20 * few > 0
    assert np.array_equal(s.velocity, default.velocity)
    assert np.array_equal(s.angular_velocity, default.angular_velocity)
    m = s.mass[0]
    e_star, gs = hertz_e_star(ALUMINA, ALUMINA_WALL), mindlin_g_star(ALUMINA, ALUMINA_WALL)
    for k, angle in enumerate(ANGLES):
        vt, vn = SPEED * math.sin(math.radians(angle)), SPEED * math.cos(math.radians(angle))
        ref = oblique_impact(e_star, gs, R, m, MU, vn, vt)
        sliding = MU * 2.0 * vn
        assert (s.velocity[k, 0] - vt) / sliding == pytest.approx(ref["dv_t"] / sliding,
                                                                  abs=1e-3), angle


# Chung & Ooi's test 8: two spheres of different radii and materials meeting at a
# constant normal velocity of 0.2 m/s, the first spinning (their aluminium alloy, and a
# magnesium alloy as in their test 2), friction 0.4
AL_ALLOY = Material(name="al_alloy", kind="particle", density=2700.0, poisson_ratio=0.33,
                    youngs_modulus=70e9, particle=ParticleShape(diameter=0.2))
MG_ALLOY = Material(name="mg_alloy", kind="particle", density=1800.0, poisson_ratio=0.35,
                    youngs_modulus=40e9, particle=ParticleShape(diameter=0.4))
PAIR8_MU, PAIR8_VN = 0.4, 0.2
PAIR8_ANGLES = (1.0, 3.0, 5.0, 10.0, 20.0, 30.0, 45.0, 60.0, 80.0)  # atan(slip / vn)


def pair8_model(e=1.0):
    names = ("al_alloy", "mg_alloy")
    pairs = [Interaction(materials=(a, b), restitution=e, static_friction=PAIR8_MU,
                         rolling_friction=0.0)
             for k, a in enumerate(names) for b in names[k:]]
    return HertzMindlin((AL_ALLOY, MG_ALLOY), tuple(pairs))


def pair8_state():
    """Per incident angle a pair 2 m apart from the next: sphere i (0.1 m, aluminium
    alloy) at -x spinning about z so that its surface slips at 0.2 tan(angle) m/s past j
    (0.2 m, magnesium alloy), both moving towards each other along x."""
    ri, rj = 0.1, 0.2
    pos, vel, spin, kind = [], [], [], []
    for k, a in enumerate(PAIR8_ANGLES):
        pos += [[-ri - 1e-6, 2.0 * k, 0.0], [rj + 1e-6, 2.0 * k, 0.0]]
        vel += [[PAIR8_VN / 2, 0.0, 0.0], [-PAIR8_VN / 2, 0.0, 0.0]]
        spin += [[0.0, 0.0, PAIR8_VN * math.tan(math.radians(a)) / ri], [0.0, 0.0, 0.0]]
        kind += [0, 1]
    radius = np.tile([ri, rj], len(PAIR8_ANGLES))
    density = np.tile([AL_ALLOY.density, MG_ALLOY.density], len(PAIR8_ANGLES))
    return ParticleState.spheres(pos, radius, density, material_type=np.array(kind),
                                 velocity=vel, angular_velocity=spin)


def pair8_rebounds(velocity, spin):
    """Per angle (the centres' tangential relative velocity change, i's and j's spin
    changes times their radii), over the gross-sliding change of the slip's velocity
    mu (1 + e) vn (1/m_i + 1/m_j) m*, here with e = 1: mu 2 vn."""
    out = []
    for k, a in enumerate(PAIR8_ANGLES):
        i = 2 * k
        w0 = PAIR8_VN * math.tan(math.radians(a)) / 0.1
        sliding = PAIR8_MU * 2.0 * PAIR8_VN
        out.append(((velocity[i, 1] - velocity[i + 1, 1]) / sliding,
                    (spin[i, 2] - w0) * 0.1 / sliding, spin[i + 1, 2] * 0.2 / sliding))
    return np.array(out)


def pair8_steps(state, model):
    """The step (400 a contact) and the steps that run the pairs past their contacts."""
    mi, mj = state.mass[0], state.mass[1]
    m_eff, r_eff = mi * mj / (mi + mj), 0.1 * 0.2 / 0.3
    e_star = float(model.tables().e_star[0, 1])
    dt = hertz_impact_time(m_eff, r_eff, e_star, PAIR8_VN) / 400
    return dt, int(5e-4 / dt) + 800


def pair8_reference(state):
    """``pair8_rebounds`` as the ODE for two unequal bodies gives them, and the fraction
    of each contact spent sliding."""
    e_star = hertz_e_star(AL_ALLOY, MG_ALLOY)
    gs = mindlin_g_star(AL_ALLOY, MG_ALLOY)
    mi, mj = state.mass[0], state.mass[1]
    sliding = PAIR8_MU * 2.0 * PAIR8_VN
    expected, slips = [], []
    for a in PAIR8_ANGLES:
        w0 = PAIR8_VN * math.tan(math.radians(a)) / 0.1
        # i spins +z: its contact point (at +x) moves +y; the slip is along +y, i's
        # spin adds to it, j's spin about +z adds to it too (its contact point at -x)
        ref = oblique_contact(e_star, gs, (0.1, mi), (0.2, mj), PAIR8_MU, PAIR8_VN, 0.0,
                              spin_i=w0, spin_j=0.0)
        expected.append((ref["dv_t"] / sliding, (ref["spin_i"] - w0) * 0.1 / sliding,
                         ref["spin_j"] * 0.2 / sliding))
        slips.append(ref["slip_fraction"])
    return np.array(expected), slips


def test_two_spheres_of_different_radii_and_materials_follow_the_mindlin_contact():
    """Chung & Ooi test 8 (e = 1), through the sticking and the sliding branch, against the
    Hertz-Mindlin contact solved as an ODE for two unequal bodies
    (``tests/mindlin_reference.oblique_contact``): E* and G* of two materials, R* and m*
    of two sizes, each sphere's own arm R - delta/2 and moment of inertia. The centres'
    tangential velocity change and both spins within 1e-3 of the sliding impulse (the
    engine's error, 3.6e-3 at 50 steps a contact and 9.7e-4 at 200, falls with the step;
    2.2e-4 at 400, used here; the normal turns by 1e-4 rad).
    An arm or inertia of the wrong sphere, or R_i for R*, moves them by 1e-1 or more."""
    state, model = pair8_state(), pair8_model()
    dt, steps = pair8_steps(state, model)
    sim = Simulation(model, state, [], gravity=(0, 0, 0), dt=dt)
    sim.run(steps)
    assert sim.contacts() == 0
    own = pair8_rebounds(sim.state.velocity, sim.state.angular_velocity)
    expected, slips = pair8_reference(state)
    for k, a in enumerate(PAIR8_ANGLES):
        assert own[k] == pytest.approx(expected[k], abs=1e-3), (a, own[k], expected[k])
    assert slips[0] < 0.05 and slips[-1] == 1.0  # both branches are in the comparison
