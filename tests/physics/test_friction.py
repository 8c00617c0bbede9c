"""Sliding and rolling of a sphere on a plane against rigid-body mechanics."""

import math

import numpy as np
import pytest

from demcal.engine.simulation import Simulation
from demcal.engine.state import ParticleState
from tests.engine_cases import ACRYLIC, RADIUS, SOY, floor, hertz_e_star, model

G = 9.81


def _resting_sphere(velocity, spin, **params):
    """A sphere at its static Hertz overlap on the floor, so it starts without bouncing."""
    mass = SOY.density * 4 / 3 * np.pi * RADIUS**3
    e_star = hertz_e_star(SOY, ACRYLIC)
    delta0 = (3 * mass * G / (4 * e_star * np.sqrt(RADIUS))) ** (2 / 3)
    state = ParticleState.spheres([[0, 0, RADIUS - delta0]], RADIUS, SOY.density,
                                  velocity=[velocity], angular_velocity=[spin])
    return Simulation(model(**params), state, [floor()], gravity=(0, 0, -G))


@pytest.mark.parametrize("mu_s", [0.2, 0.5])
def test_sliding_sphere_ends_rolling_at_five_sevenths_of_its_speed(mu_s):
    v0 = 1.0
    sim = _resting_sphere([v0, 0, 0], [0, 0, 0], e=0.5, mu_s=mu_s)
    t_roll = 2 * v0 / (7 * mu_s * G)
    sim.run(int(1.5 * t_roll / sim.dt))
    s = sim.state
    assert s.velocity[0, 0] == pytest.approx(5 / 7 * v0, rel=0.01)
    assert s.angular_velocity[0, 1] * RADIUS == pytest.approx(5 / 7 * v0, rel=0.01)


@pytest.mark.parametrize("rolling", ["standard", "cdt_relative"])
@pytest.mark.parametrize("mu_r", [0.02, 0.07])
def test_rolling_friction_decelerates_at_five_sevenths_mu_r_g(rolling, mu_r):
    v0 = 0.5
    sim = _resting_sphere([v0, 0, 0], [0, v0 / RADIUS, 0], e=0.5, mu_s=0.5, mu_r=mu_r,
                          rolling=rolling)
    times, speeds = [], []
    sim.add_observer(200, lambda s: (times.append(s.time),
                                     speeds.append(s.state.velocity[0, 0])))
    sim.run(int(0.6 * v0 / (5 / 7 * mu_r * G) / sim.dt))
    slope = np.polyfit(times, speeds, 1)[0]
    assert -slope == pytest.approx(5 / 7 * mu_r * G, rel=0.02)


def test_cdt_rolling_torque_weakens_with_a_spin_about_the_contact_normal():
    """LIGGGHTS' cdt scales its torque by w_r/|w_r| and removes the normal part afterwards
    (``rolling_model_cdt.h``): a sphere rolling at v and spinning at w_z = 2 v/R about the
    contact normal decelerates at (5/7) mu_r g |w_t|/|w_r|, ~1/sqrt(5) of a plain roll,
    and keeps its spin about the normal (torsion is not resisted)."""
    v0, mu_r = 0.5, 0.07
    w_z = 2 * v0 / RADIUS
    sim = _resting_sphere([v0, 0, 0], [0, v0 / RADIUS, w_z], e=0.5, mu_s=0.5, mu_r=mu_r,
                          rolling="cdt_relative")
    times, speeds = [], []
    sim.add_observer(100, lambda s: (times.append(s.time),
                                     speeds.append(s.state.velocity[0, 0])))
    sim.run(int(0.04 / sim.dt))
    slope = np.polyfit(times, speeds, 1)[0]
    w_y = np.mean(speeds) / RADIUS
    assert -slope == pytest.approx(5 / 7 * mu_r * G * w_y / math.hypot(w_y, w_z), rel=0.02)
    assert sim.state.angular_velocity[0, 2] == pytest.approx(w_z, rel=1e-9)


def test_cdt_torque_is_normalised_by_the_full_relative_spin():
    from demcal.engine.contact_law import rolling_torque
    from demcal.engine.layout import ROLL_CDT

    mu_r, f_el, r_eff = 0.1, 2.0, 1e-3
    wi, wj, n = (0.0, 3.0, 4.0), (0.0, 0.0, 0.0), (0.0, 0.0, 1.0)
    out = rolling_torque(ROLL_CDT, mu_r, f_el, f_el, 1e-6, r_eff, r_eff, r_eff, *n, *wi, *wj,
                         0.0, 0.0, 0.0, 0.0, 0.0, 1e-5)
    # tau_i = -mu_r F_el R* (w_r - (w_r.n) n)/|w_r| = -2e-4 (0, 3, 0)/5
    assert out[:3] == pytest.approx((0.0, -mu_r * f_el * r_eff * 3 / 5, 0.0), rel=1e-12)
    assert out[3:6] == pytest.approx((0.0, mu_r * f_el * r_eff * 3 / 5, 0.0), rel=1e-12)


def _roll_angle(mu_r, rolling, rate_deg_s=0.5, threshold=1e-3):
    """Angle at which a sphere resting on the floor starts to roll steadily while gravity
    tilts about y: the first angle at which it rolls down the slope faster than
    ``threshold`` [m/s]. (Below the onset the constant-torque laws, standard and cdt, let
    the sphere creep at ~1e-5 m/s, the step-to-step chatter of a torque that flips with
    the sign of w; a displacement threshold would catch that creep, not the onset.)"""
    start = math.degrees(math.atan(mu_r)) - 1.0
    settle = 0.1

    def angle(t):
        return math.radians(start + rate_deg_s * max(t - settle, 0.0))

    def gravity(t):
        return G * math.sin(angle(t)), 0.0, -G * math.cos(angle(t))

    sim = _resting_sphere([0, 0, 0], [0, 0, 0], e=0.5, mu_s=0.5, mu_r=mu_r, rolling=rolling)
    sim = Simulation(sim.model, sim.state, sim.walls, gravity=gravity)
    sim.run(int(settle / sim.dt))
    seen = []
    sim.add_observer(50, lambda s: seen.append((s.time, s.state.velocity[0, 0])))
    sim.run(int(2.0 / rate_deg_s / sim.dt))
    t, v = np.array(seen).T
    moved = np.nonzero(v > threshold)[0]
    assert moved.size, "the sphere never rolled"
    return math.degrees(angle(t[moved[0]]))


@pytest.mark.parametrize("rolling", ["cdt_relative", "standard", "epsd"])
@pytest.mark.parametrize("mu_r", [0.02, 0.07])
def test_sphere_on_a_tilting_plane_starts_to_roll_at_atan_mu_r(rolling, mu_r):
    onset = _roll_angle(mu_r, rolling)
    assert onset == pytest.approx(math.degrees(math.atan(mu_r)), abs=0.2)
