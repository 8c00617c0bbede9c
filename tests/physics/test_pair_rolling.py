"""Rolling resistance between two spheres, each law against its formula written out here.

Two SN29 spheres (equal, and 3.55 / 2.13 mm) pressed 1 % of the smaller radius into each
other along x, without gravity, spinning so that their contact points do not slip: the
contact point of sphere i sits r_ci = R_i - delta/2 from its centre, and spins with
r_ci w_i = -r_cj w_j across the normal leave no tangential velocity, hence no tangential
force and no torque but the rolling one. Each sphere also spins about the normal (x), by
different amounts, so that the torsion part of the relative spin w_r = w_i - w_j is not
zero. With e = 1 there is no normal dashpot: the normal force is Hertz's
F = 4/3 E* sqrt(R*) delta^3/2, E* and R* = R_i R_j / (R_i + R_j) from the materials.

The laws (docs/physics.md; LIGGGHTS' ``rolling_model_cdt.h`` and ``rolling_model_epsd.h``;
EDEM's manual for ``standard``):

- standard: tau_i = -mu_r F R_ci w_i / |w_i| and tau_j = -mu_r F R_cj w_j / |w_j|, each
  sphere's own spin, torsion included;
- cdt: tau_i = -tau_j = -mu_r F R* w_t / |w_r|, w_t the part of w_r across the normal;
- epsd: a spring M grows by k_r w_t dt a step, k_r = 2.25 (F / delta) mu_r^2 R*^2, capped
  at |M| = mu_r R* F; below the cap a dashpot eta_r 2 sqrt(I_r k_r) w_t is added, I_r =
  1.4 a_i a_j / (a_i + a_j), a = m R^2; tau_i = -tau_j = -(M + dashpot).

The torque is read after one step (the spins of the force evaluation are the initial
ones), and for epsd after several steps at a spin fast enough to mobilise the spring in
tens of steps (a given rolling angle), short enough that the spins and the overlap barely
change.
"""

import math
from dataclasses import replace

import numpy as np
import pytest

from demcal.engine.simulation import Simulation
from demcal.engine.state import ParticleState
from tests.engine_cases import RADIUS, SOY, hertz_e_star, model, run_counting_rebuilds

MU_R = 0.1
ETA_R = 0.3  # the contact model's default rolling_damping
LAWS = ("standard", "cdt_relative", "epsd")
RADII = {"equal": (RADIUS, RADIUS), "unequal": (RADIUS, 0.6 * RADIUS)}


def _pair(ri, rj, spin, dt, skin=0.3, law="standard", damping=ETA_R, mu_s=0.5):
    """Spheres i (at -x) and j pressed delta = 1 % of the smaller radius together; i spins
    at ``spin`` (torsion, y, z), j across the normal so that nothing slips; ``damping``:
    epsd's eta_r."""
    delta = 0.01 * min(ri, rj)
    gap = ri + rj - delta
    pos = [[-0.5 * gap, 0.0, 0.0], [0.5 * gap, 0.0, 0.0]]
    r_ci, r_cj = ri - 0.5 * delta, rj - 0.5 * delta
    wi = np.array(spin, dtype=float)
    wj = np.array([-0.5 * wi[0], -wi[1] * r_ci / r_cj, -wi[2] * r_ci / r_cj])
    state = ParticleState.spheres(pos, np.array([ri, rj]), SOY.density,
                                  angular_velocity=[wi, wj])
    contact = replace(model(e=1.0, mu_s=mu_s, mu_r=MU_R, rolling=law),
                      rolling_damping=damping)
    sim = Simulation(contact, state, [], gravity=(0, 0, 0), dt=dt, skin=skin)
    return sim, wi, wj, delta


def _overlap(sim, ri, rj):
    """The overlap now, from the centres."""
    return ri + rj - float(np.linalg.norm(np.diff(sim.state.position, axis=0)))


def _expected(law, ri, rj, wi, wj, delta, dt, steps=1, damping=ETA_R):
    """The law's torque on i and on j after ``steps`` steps at constant spins and the
    overlap ``delta`` now, from the formulas in the module docstring."""
    r_eff = ri * rj / (ri + rj)
    force = 4.0 / 3.0 * hertz_e_star(SOY, SOY) * math.sqrt(r_eff) * delta ** 1.5
    n = np.array([1.0, 0.0, 0.0])
    w_r = wi - wj
    w_t = w_r - (w_r @ n) * n
    if law == "standard":
        r_ci, r_cj = ri - 0.5 * delta, rj - 0.5 * delta
        return (-MU_R * force * r_ci * wi / np.linalg.norm(wi),
                -MU_R * force * r_cj * wj / np.linalg.norm(wj))
    if law == "cdt_relative":
        tau = -MU_R * force * r_eff * w_t / np.linalg.norm(w_r)
        return tau, -tau
    k_r = 2.25 * (force / delta) * MU_R ** 2 * r_eff ** 2
    spring = k_r * w_t * dt * steps
    cap = MU_R * r_eff * force
    if np.linalg.norm(spring) > cap:
        tau = -spring * cap / np.linalg.norm(spring)
    else:
        mass = SOY.density * 4.0 / 3.0 * math.pi * np.array([ri, rj]) ** 3
        a = mass * np.array([ri, rj]) ** 2
        i_roll = 1.4 * a[0] * a[1] / (a[0] + a[1])
        tau = -(spring + damping * 2.0 * math.sqrt(i_roll * k_r) * w_t)
    return tau, -tau


@pytest.mark.parametrize("radii", RADII, ids=list(RADII))
@pytest.mark.parametrize("law", LAWS)
def test_pair_rolling_torque_follows_the_law(law, radii):
    """One step, spins (30, 40, 100) rad/s on i: the torques on both spheres are the law's
    to 1e-9 (round-off: the contact's normal and overlap come from positions ~1e3 delta),
    and the contact force is Hertz's along the normal, with no tangential part."""
    ri, rj = RADII[radii]
    dt = 1e-7
    sim, wi, wj, delta = _pair(ri, rj, (30.0, 40.0, 100.0), dt, law=law)
    sim.run(1)
    assert _overlap(sim, ri, rj) == pytest.approx(delta, rel=1e-9)  # not moved yet
    tau_i, tau_j = _expected(law, ri, rj, wi, wj, delta, dt)
    torque = sim.contact_torques()
    scale = np.linalg.norm(tau_i)
    assert np.abs(torque[0] - tau_i).max() < 1e-9 * scale, (torque[0], tau_i)
    assert np.abs(torque[1] - tau_j).max() < 1e-9 * scale, (torque[1], tau_j)
    r_eff = ri * rj / (ri + rj)
    hertz = 4.0 / 3.0 * hertz_e_star(SOY, SOY) * math.sqrt(r_eff) * delta ** 1.5
    force = sim.particle_contacts().force[0]
    assert force[0] == pytest.approx(-hertz, rel=1e-9)
    assert np.abs(force[1:]).max() < 1e-9 * hertz


@pytest.mark.parametrize("radii", RADII, ids=list(RADII))
@pytest.mark.parametrize("steps", [8, 60], ids=["spring", "mobilised"])
def test_epsd_spring_grows_with_the_rolling_angle_up_to_its_cap_across_rebuilds(steps, radii):
    """epsd at a relative spin of 2.0e4 (equal) and 2.7e4 rad/s (unequal), dt = 1e-7 s:
    the spring stretches by k_r |w_t| dt a step and reaches the cap mu_r R* F after 44 and
    27 steps. After 8 steps (spring and dashpot) and after 60 (fully mobilised, no dashpot)
    the torque is the formula's at the rolling angle |w_t| n dt and the overlap now. The
    skin of 1e-7 R forces a neighbour-list rebuild every few steps (the spheres part at
    2e3 m/s^2), so the spring is carried across them. The tolerance, 2e-4: over 8 steps
    the overlap, hence k_r, changes by 4e-5 of itself, and over 60 steps the spins by
    5e-5; a spring lost at a rebuild is off by 1/8 or more, one step of stretch too many
    or too few by 1/8 (8 steps)."""
    ri, rj = RADII[radii]
    dt = 1e-7
    sim, wi, wj, _ = _pair(ri, rj, (0.0, 6e3, 8e3), dt, skin=1e-7, law="epsd", damping=0.0,
                           mu_s=0.0)
    rebuilt = run_counting_rebuilds(sim, steps)
    assert rebuilt >= 2, rebuilt
    tau_i, tau_j = _expected("epsd", ri, rj, wi, wj, _overlap(sim, ri, rj), dt, steps,
                             damping=0.0)
    torque = sim.contact_torques()
    scale = np.linalg.norm(tau_i)
    assert np.abs(torque[0] - tau_i).max() < 2e-4 * scale, (torque[0], tau_i)
    assert np.abs(torque[1] - tau_j).max() < 2e-4 * scale, (torque[1], tau_j)


def spinning_impact(ri, rj, law, speed=1.0, spin_r=1.0, dt=2e-7):
    """Spheres i and j meeting head-on along x at ``speed`` each, i spinning about z with
    its surface at ``spin_r`` m/s, j the other way as if rolling on it (Omega_i R_i =
    -Omega_j R_j); e = 1 and no sliding friction (unequal spheres spin down at different
    rates, and the slip would load a tangential spring), so that only rolling resistance
    turns them. Returns the simulation before its run and the steps to run past the
    contact."""
    gap = 1e-6
    pos = [[-ri - gap, 0.0, 0.0], [rj + gap, 0.0, 0.0]]
    spin = [[0.0, 0.0, spin_r / ri], [0.0, 0.0, -spin_r / rj]]
    state = ParticleState.spheres(pos, np.array([ri, rj]), SOY.density,
                                  velocity=[[speed, 0, 0], [-speed, 0, 0]],
                                  angular_velocity=spin)
    sim = Simulation(model(e=1.0, mu_s=0.0, mu_r=MU_R, rolling=law), state, [],
                     gravity=(0, 0, 0), dt=dt)
    return sim, int(0.1 * min(ri, rj) / speed / dt)


@pytest.mark.parametrize("radii", RADII, ids=list(RADII))
def test_cdt_spins_down_a_colliding_pair_by_mu_r_r_eff_times_the_normal_impulse(radii):
    """cdt through a whole impact: its torque mu_r F R* about the constant rolling axis
    integrates to mu_r R* J, J = 2 m* (2 v) the elastic normal impulse (e = 1), so each
    sphere's spin drops by mu_r R* J / I (I = 2/5 m R^2), both towards zero. Within
    1e-6: the engine's elastic impulse is exact to round-off (its normal force is the
    mean over each step; 4e-8 measured with the unequal pair); radii less half the
    overlap in R* (the overlap reaches 4 % of R) move it by 1e-2, a torque on one sphere
    only or a lost factor of the normalisation by far more."""
    ri, rj = RADII[radii]
    sim, steps = spinning_impact(ri, rj, "cdt_relative")
    w0 = sim.state.angular_velocity[:, 2].copy()
    sim.run(steps)
    assert sim.contacts() == 0
    m = sim.state.mass
    m_eff, r_eff = m[0] * m[1] / (m[0] + m[1]), ri * rj / (ri + rj)
    impulse = 2.0 * m_eff * 2.0 * 1.0
    inertia = 0.4 * m * np.array([ri, rj]) ** 2
    drop = MU_R * r_eff * impulse / inertia
    dw = sim.state.angular_velocity[:, 2] - w0
    assert dw[0] == pytest.approx(-drop[0], rel=1e-6)
    assert dw[1] == pytest.approx(+drop[1], rel=1e-6)
