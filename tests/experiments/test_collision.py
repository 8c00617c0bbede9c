"""The pendulum collision against two references that do not come from demcal: for two
frictionless spheres, one striking the other at rest off its line by an offset b, the
damped Hertz contact along the turning line of centres solved as an ODE (scipy), and its
rigid limit, impulse theory: the read restitution e cos^2(a) - sin^2(a), sin a =
b / (R1 + R2), the normal relative velocity reversed by e and the tangential one kept.
The engine's e carries the default step's coarse-step error, +0.1 ... +1.9 % of e
(docs/validation.md): the tolerance is 2 % of e. Impulse theory leaves out the line of
centres turning while the spheres slide past each other in the contact: it holds to 2 %
of e only for offsets with sin^2 a below about 0.05."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from demcal.experiments import CollisionTest, ContactParameters

FRICTIONLESS = {"static_friction": 0.0, "rolling_friction": 0.0}


def _hertz_pair(test: CollisionTest, e: float, b: float, v0: float) -> float:
    """The read restitution of two equal frictionless spheres of the test's material, the
    striker at v0 along x, its centre b off the target's: the relative motion under the
    Hertz-Mindlin normal force along the line of centres, F = 4/3 E* sqrt(R*) d^3/2 +
    2 sqrt(5/6) beta sqrt(2 E* sqrt(R* d) m*) d', from touch to parting."""
    p = test.particle
    radius = 0.5 * p.particle.diameter
    mass = p.density * 4.0 / 3.0 * math.pi * radius**3
    e_star = p.youngs_modulus / (2.0 * (1.0 - p.poisson_ratio**2))
    r_eff, m_eff = 0.5 * radius, 0.5 * mass
    beta = -math.log(e) / math.sqrt(math.log(e) ** 2 + math.pi**2)
    reach = 2.0 * radius

    def rhs(_, y):
        r, v = y[:2], y[2:]
        dist = math.hypot(*r)
        d = max(reach - dist, 0.0)
        rate = -(r @ v) / dist  # d', > 0 approaching
        force = (4.0 / 3.0 * e_star * math.sqrt(r_eff) * d**1.5 + 2.0 * math.sqrt(5.0 / 6.0)
                 * beta * math.sqrt(2.0 * e_star * math.sqrt(r_eff * d) * m_eff) * rate)
        return [*v, *(force / m_eff * r / dist)]  # pushes the centres apart

    def parted(_, y):
        return math.hypot(*y[:2]) - reach - 1e-12

    parted.terminal, parted.direction = True, 1
    x0 = -math.sqrt(reach**2 - b**2)  # touching, striker behind (r = striker - target)
    sol = solve_ivp(rhs, (0.0, 1e-2), [x0, b, v0, 0.0], events=parted, rtol=1e-11,
                    atol=1e-14, max_step=1e-6)
    return float(sol.y_events[0][0][2] / v0)  # the relative velocity's x after, over v0


@pytest.mark.parametrize("e", [0.2, 0.35, 0.6])
def test_an_offset_impact_of_frictionless_spheres_follows_the_ode_and_impulse_theory(e):
    test = CollisionTest(offset_std_mm=1.5, collisions=6)
    got = test.run(ContactParameters(restitution=e, **FRICTIONLESS), seed=3).values
    radius = 0.5 * test.particle.particle.diameter
    b = np.array(got["offset_by_collision_mm"]) * 1e-3
    assert np.ptp(b) > 1e-3  # offsets that matter: sin^2 a from 0.01 to 0.4
    read = np.array(got["restitution_by_collision"])
    ode = np.array([-_hertz_pair(test, e, bi, test.config.impact_speed_m_s) for bi in b])
    assert np.allclose(read, ode, rtol=0, atol=0.02 * e)
    assert got["restitution"] == pytest.approx(read.mean())
    near = CollisionTest(offset_std_mm=0.5, collisions=6).run(
        ContactParameters(restitution=e, **FRICTIONLESS), seed=3).values
    sin2 = (np.array(near["offset_by_collision_mm"]) * 1e-3 / (2 * radius)) ** 2
    assert sin2.max() < 0.05
    assert np.allclose(near["restitution_by_collision"], e * (1 - sin2) - sin2, rtol=0,
                       atol=0.02 * e)


def test_a_central_impact_reads_the_contacts_restitution():
    got = CollisionTest(offset_std_mm=0.0, collisions=1).run(
        ContactParameters(restitution=0.35, static_friction=0.3, rolling_friction=0.07)).values
    assert got["restitution"] == pytest.approx(0.35, rel=0.02)


def test_a_grain_of_several_spheres_scatters_with_its_turn_and_the_same_seed_repeats():
    test = CollisionTest(grain_spheres=4, collisions=6)
    a = test.run(ContactParameters(), seed=1).values
    b = test.run(ContactParameters(), seed=1).values
    assert a["restitution_by_collision"] == b["restitution_by_collision"]
    assert a["restitution_std"] > 0.0
    assert all(-1.0 <= v <= 1.0 for v in a["restitution_by_collision"])
    assert math.isfinite(a["restitution"])
