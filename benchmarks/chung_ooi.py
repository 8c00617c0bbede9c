"""Chung & Ooi (2011) tests 1-8 on demcal and LIGGGHTS, each against its reference.

C. Chung and J. Y. Ooi, "Benchmark tests for verifying discrete element modelling codes
at particle impact level", Granular Matter 13:643-656. The references: Hertz's impact in
closed form (tests 1-2: the largest overlap, force and the contact time, which the
paper's figures plot), the input restitution (test 3), and for the oblique tests 4-8 the
Hertz-Mindlin no-slip contact solved as an ODE with its stick-slip events
(``tests/mindlin_reference.py``), at e = 1, where that contact has no dashpot. The paper
plots its oblique results as curves of several codes; the ODE is the contact those codes
implement, solved to 1e-11. Each oblique row gives the largest difference over its sweep,
in units of the gross-sliding impulse.

Inputs: test 1 glass and limestone (R 10 mm, 10 m/s each way); test 2 aluminium and
magnesium alloy (R 0.1 m at 0.2 m/s on a plane 1,000 times stiffer); test 3 alumina and
cast iron (R 2.5 mm, 3.9 m/s, e 0.2-1); tests 4-6 alumina (R 2.55 mm, mu 0.092; test 4 at
3.9 m/s at 1-85 deg, test 5 at a normal 1 m/s with tangential 0.05-10 m/s, test 6 at a
normal 1 m/s with an incident spin slipping at 0.05-10 m/s); test 7 two aluminium alloy
spheres (R 0.1 m, 0.2 m/s each way, both spinning, mu 0.4); test 8 aluminium alloy (0.1 m)
on magnesium alloy (0.2 m), mu 0.4 (``tests/physics/test_oblique.py``).

Usage: ``python benchmarks/chung_ooi.py`` (about a minute; prints one markdown table).
"""

from __future__ import annotations

import math
import os
import sys
from dataclasses import replace

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from tests.engine_cases import hertz_e_star, hertz_impact_time, mindlin_g_star
from tests.mindlin_reference import oblique_contact
from tests.physics.test_oblique import (
    PAIR8_ANGLES,
    pair8_model,
    pair8_rebounds,
    pair8_reference,
    pair8_state,
    pair8_steps,
)

from demcal.contact.hertz_mindlin import HertzMindlin
from demcal.engine.simulation import Simulation
from demcal.engine.state import ParticleState
from demcal.geometry.walls import Plane
from demcal.liggghts.deck import Deck
from demcal.materials import Interaction, Material, ParticleShape

STEPS_PER_CONTACT = 400


def particle(name, e, nu, rho, radius):
    return Material(name=name, kind="particle", density=rho, poisson_ratio=nu,
                    youngs_modulus=e, particle=ParticleShape(diameter=2 * radius))


def stiff_wall(m, factor=1000.0):
    return Material(name=m.name + "_wall", kind="wall", density=m.density,
                    poisson_ratio=m.poisson_ratio, youngs_modulus=factor * m.youngs_modulus)


def contact_model(mat, other, e, mu):
    names = {(mat.name, other.name), (mat.name, mat.name)}
    if other.kind == "particle":
        names.add((other.name, other.name))
    pairs = [Interaction(materials=n, restitution=e, static_friction=mu, rolling_friction=0.0)
             for n in sorted(names)]
    mats = (mat, other) if other.name != mat.name else (mat,)
    return HertzMindlin(mats, tuple(pairs), rolling="cdt_relative")  # no rolling friction


def hertz(m_eff, r_eff, e_star, v):
    """Largest overlap, force, and the contact time of an elastic impact at speed v
    (Johnson 1985, Eq. 11.24)."""
    delta = (15 * m_eff * v**2 / (16 * e_star * math.sqrt(r_eff))) ** 0.4
    return (delta, 4 / 3 * e_star * math.sqrt(r_eff) * delta**1.5,
            hertz_impact_time(m_eff, r_eff, e_star, v))


def liggghts(model, state, walls, steps, bounds, dt, marks=()):
    """LIGGGHTS' final state after ``steps`` (and at each of ``marks`` steps before)."""
    deck = Deck(model, state, walls, (0.0, 0.0, 0.0), dt=dt, bounds=bounds)
    done = 0
    for k, m in enumerate(marks):
        deck.run(m - done)
        deck.write_final(f"mark{k}")
        done = m
    deck.run(steps - done)
    deck.write_final()
    run = deck.execute()
    return [run.final(f"mark{k}") for k in range(len(marks))] + [run.final()]


def columns(frame, key):
    return np.column_stack([frame[f"{key}{c}"] for c in "xyz"])


def normal_impact(mat, other, radius, speed, pair):
    """Tests 1-2: (reference, demcal, LIGGGHTS) of (largest overlap, largest force,
    contact time); LIGGGHTS' from its positions (the overlap at half the contact time;
    the time the rebound lags a rigid one), demcal's force from its contact force."""
    model = contact_model(mat, other, 1.0, 0.0)
    e_star = hertz_e_star(mat, other)
    gap = 1e-6 * radius
    state_args = dict(velocity=[[speed, 0, 0], [-speed, 0, 0]] if pair else [[speed, 0, 0]])
    pos = [[-radius - gap, 0, 0], [radius + gap, 0, 0]] if pair else [[-radius - gap, 0, 0]]
    walls = [] if pair else [Plane((0, 0, 0), (-1, 0, 0), other.name)]
    state = ParticleState.spheres(pos, radius, mat.density, **state_args)
    m = state.mass[0]
    m_eff, r_eff, v = (m / 2, radius / 2, 2 * speed) if pair else (m, radius, speed)
    ref = hertz(m_eff, r_eff, e_star, v)
    dt = ref[2] / STEPS_PER_CONTACT
    t0 = gap / speed  # when they touch
    half, steps = round((t0 + ref[2] / 2) / dt), round((t0 + 1.5 * ref[2]) / dt)

    def from_positions(x_half, x_end):
        delta = (2 * radius - (x_half[1] - x_half[0])) if pair else x_half[0] + radius
        # after an elastic impact i is back at -R, moving at -speed, t_c after touching
        return delta, steps * dt - t0 + (radius + x_end[0]) / speed

    sim = Simulation(model, state, walls, gravity=(0, 0, 0), dt=dt)
    peak = [0.0]

    def force(s):
        c = s.particle_contacts() if pair else s.wall_contacts()
        if len(c.force):
            peak[0] = max(peak[0], float(np.abs(c.force).max()))
    sim.add_observer(1, force)
    sim.run(half)
    x_half = sim.state.position[:, 0].copy()
    sim.run(steps - half)
    delta, t_c = from_positions(x_half, sim.state.position[:, 0])
    own = (delta, peak[0], t_c)
    fresh = ParticleState.spheres(pos, radius, mat.density, **state_args)
    lo, hi = (-4 * radius, -radius, -radius), (4 * radius, radius, radius)
    a, b = liggghts(model, fresh, walls, steps, (lo, hi), dt, marks=(half,))
    delta, t_c = from_positions(a["x"], b["x"])
    return ref, own, (delta, math.nan, t_c)


def restitution(mat, radius, speed, e):
    """Test 3: the rebound speed over the impact speed on a stiff plane, each engine."""
    wall = stiff_wall(mat)
    model = contact_model(mat, wall, e, 0.0)
    ref = hertz(mat.density * 4 / 3 * math.pi * radius**3, radius,
                hertz_e_star(mat, wall), speed)
    dt = ref[2] / STEPS_PER_CONTACT
    pos = [[-radius - 1e-6 * radius, 0, 0]]
    walls = [Plane((0, 0, 0), (-1, 0, 0), wall.name)]
    steps = round(1.5 * ref[2] / dt) + 10
    sim = Simulation(model, ParticleState.spheres(pos, radius, mat.density,
                                                  velocity=[[speed, 0, 0]]),
                     walls, gravity=(0, 0, 0), dt=dt)
    sim.run(steps)
    (lg,) = liggghts(model, ParticleState.spheres(pos, radius, mat.density,
                                                  velocity=[[speed, 0, 0]]),
                     walls, steps, ((-4 * radius,) * 3, (radius,) * 3), dt)
    return -sim.state.velocity[0, 0] / speed, -lg["vx"][0] / speed


def plane_sweep(mat, radius, mu, vn, slips, spin):
    """Tests 4-6 on a plane (z = 0), one sphere per slip, 4 R apart: the slip by a
    tangential velocity (``spin`` False) or an incident spin; returns (demcal - ODE,
    LIGGGHTS - ODE) of the tangential impulse and the spin change over mu 2 vn."""
    wall = stiff_wall(mat, 1e6)
    model = contact_model(mat, wall, 1.0, mu)
    pos = [[4 * radius * k, 0.0, radius + 1e-6 * radius] for k in range(len(slips))]
    vel = [[0.0 if spin else u, 0.0, -vn] for u in slips]
    omg = [[0.0, -u / radius if spin else 0.0, 0.0] for u in slips]  # -y spin slips +x

    def state():
        return ParticleState.spheres(pos, radius, mat.density, velocity=vel,
                                     angular_velocity=omg)
    m = state().mass[0]
    e_star, g_star = hertz_e_star(mat, wall), mindlin_g_star(mat, wall)
    dt = hertz(m, radius, e_star, vn)[2] / STEPS_PER_CONTACT
    steps = round(1.5 * hertz(m, radius, e_star, vn)[2] / dt) + 10
    walls = [Plane((0, 0, 0), (0, 0, 1), wall.name)]
    sim = Simulation(model, state(), walls, gravity=(0, 0, 0), dt=dt)
    sim.run(steps)
    (lg,) = liggghts(model, state(), walls, steps,
                     ((-4 * radius, -4 * radius, -4 * radius),
                      (4 * radius * len(slips), 4 * radius, 4 * radius)), dt)
    sliding = mu * 2.0 * vn
    out = []
    for v, w in ((sim.state.velocity, sim.state.angular_velocity),
                 (columns(lg, "v"), columns(lg, "omega"))):
        err = []
        for k, u in enumerate(slips):
            w0 = u / radius if spin else 0.0
            ref = oblique_contact(e_star, g_star, (radius, m), (None, None), mu, vn,
                                  0.0 if spin else u, spin_i=w0)
            got = ((v[k, 0] - (0.0 if spin else u)) / sliding,
                   (-w[k, 1] - w0) * radius / sliding)
            want = (ref["dv_t"] / sliding, (ref["spin_i"] - w0) * radius / sliding)
            err.append(np.abs(np.subtract(got, want)).max())
        out.append(max(err))
    return out


def pair_sweep():
    """Test 7: two identical aluminium alloy spheres (0.1 m), 0.2 m/s each way along x,
    both spinning about z so that their slips add (tan of the incident angle 0.02-6)."""
    al = particle("al_alloy", 70e9, 0.33, 2700.0, 0.1)
    model = contact_model(al, al, 1.0, 0.4)
    r, vn, mu = 0.1, 0.2, 0.4
    tans = (0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 6.0)
    pos, vel, omg = [], [], []
    for k, t in enumerate(tans):
        pos += [[-r - 1e-6, 2.0 * k, 0.0], [r + 1e-6, 2.0 * k, 0.0]]
        vel += [[vn, 0.0, 0.0], [-vn, 0.0, 0.0]]
        w = 2 * vn * t / (2 * r)  # each surface slips by half of the relative speed
        omg += [[0.0, 0.0, w], [0.0, 0.0, w]]

    def state():
        return ParticleState.spheres(pos, r, al.density, velocity=vel, angular_velocity=omg)
    m = state().mass[0]
    e_star, g_star = hertz_e_star(al, al), mindlin_g_star(al, al)
    t_c = hertz(m / 2, r / 2, e_star, 2 * vn)[2]
    dt = t_c / STEPS_PER_CONTACT
    steps = round((1e-6 / vn + 1.5 * t_c) / dt)
    sim = Simulation(model, state(), [], gravity=(0, 0, 0), dt=dt)
    sim.run(steps)
    (lg,) = liggghts(model, state(), [], steps, ((-1, -1, -1), (1, 2 * len(tans), 1)), dt)
    sliding = mu * 2.0 * 2 * vn
    out = []
    for v, w in ((sim.state.velocity, sim.state.angular_velocity),
                 (columns(lg, "v"), columns(lg, "omega"))):
        err = []
        for k in range(len(tans)):
            i = 2 * k
            w0 = omg[i][2]
            ref = oblique_contact(e_star, g_star, (r, m), (r, m), mu, 2 * vn, 0.0,
                                  spin_i=w0, spin_j=w0)
            got = ((v[i, 1] - v[i + 1, 1]) / sliding, (w[i, 2] - w0) * r / sliding)
            want = (ref["dv_t"] / sliding, (ref["spin_i"] - w0) * r / sliding)
            err.append(np.abs(np.subtract(got, want)).max())
        out.append(max(err))
    return out


def test8():
    """Test 8 as tests/physics/test_oblique.py runs it, on both engines."""
    model = replace(pair8_model(), rolling="cdt_relative")
    dt, steps = pair8_steps(pair8_state(), model)
    sim = Simulation(model, pair8_state(), [], gravity=(0, 0, 0), dt=dt)
    sim.run(steps)
    (lg,) = liggghts(model, pair8_state(), [], steps,
                     ((-1, -1, -1), (1, 2 * len(PAIR8_ANGLES) + 1, 1)), dt)
    refs, _ = pair8_reference(pair8_state())
    return [float(np.abs(pair8_rebounds(v, w) - refs).max()) for v, w in (
        (sim.state.velocity, sim.state.angular_velocity),
        (columns(lg, "v"), columns(lg, "omega")))]


def main() -> None:
    print("| test | set-up | quantity | reference | demcal | LIGGGHTS |")
    print("| --- | --- | --- | --- | --- | --- |")
    cases = [("1", "glass, R 10 mm, ±10 m/s", particle("glass", 4.8e10, 0.20, 2800, 0.01),
              None, 0.01, 10.0, True),
             ("1", "limestone, R 10 mm, ±10 m/s",
              particle("limestone", 2.0e10, 0.25, 2500, 0.01), None, 0.01, 10.0, True),
             ("2", "aluminium alloy, R 0.1 m, 0.2 m/s on a plane",
              particle("al_alloy", 7.0e10, 0.30, 2699, 0.1), "wall", 0.1, 0.2, False),
             ("2", "magnesium alloy, R 0.1 m, 0.2 m/s on a plane",
              particle("mg_alloy", 4.0e10, 0.35, 1800, 0.1), "wall", 0.1, 0.2, False)]
    for test, setup, mat, other, radius, speed, pair in cases:
        other = mat if other is None else stiff_wall(mat)
        ref, own, lg = normal_impact(mat, other, radius, speed, pair)
        for k, (name, unit, scale) in enumerate((("largest overlap", "µm", 1e6),
                                                 ("largest force", "kN", 1e-3),
                                                 ("contact time", "µs", 1e6))):
            lg_text = "—" if math.isnan(lg[k]) else (
                f"{lg[k] * scale:.2f} ({100 * (lg[k] / ref[k] - 1):+.2f} %)")
            print(f"| {test} | {setup} | {name} ({unit}) | {ref[k] * scale:.2f} (Hertz) | "
                  f"{own[k] * scale:.2f} ({100 * (own[k] / ref[k] - 1):+.2f} %) | "
                  f"{lg_text} |", flush=True)
    for name, mat in (("alumina", particle("alumina", 3.8e11, 0.23, 4000, 0.0025)),
                      ("cast iron", particle("cast_iron", 1.0e11, 0.25, 7000, 0.0025))):
        got = [restitution(mat, 0.0025, 3.9, e) for e in (0.2, 0.4, 0.6, 0.8, 1.0)]
        own = max(abs(g[0] - e) for g, e in zip(got, (0.2, 0.4, 0.6, 0.8, 1.0), strict=True))
        lg = max(abs(g[1] - e) for g, e in zip(got, (0.2, 0.4, 0.6, 0.8, 1.0), strict=True))
        print(f"| 3 | {name}, R 2.5 mm, 3.9 m/s, e 0.2-1.0 | restitution, largest "
              f"difference | the input e | {own:.4f} | {lg:.4f} |", flush=True)
    alumina = particle("alumina", 3.8e11, 0.23, 4000, 0.00255)
    al_alloy = particle("al_alloy", 7.0e10, 0.33, 2700, 0.00255)
    for name, mat in (("alumina", alumina), ("aluminium alloy", al_alloy)):
        angles = (1, 3, 5, 7, 10, 15, 20, 25, 30, 45, 60, 85)
        slips = [3.9 * math.sin(math.radians(a)) for a in angles]
        vn = [3.9 * math.cos(math.radians(a)) for a in angles]
        errs = [plane_sweep(mat, 0.00255, 0.092, n, [u], False)
                for n, u in zip(vn, slips, strict=True)]
        print(f"| 4 | {name}, 3.9 m/s at 1-85°, μ 0.092 | tangential impulse and spin, "
              f"largest difference / μ 2 v_n | ODE | {max(e[0] for e in errs):.1e} | "
              f"{max(e[1] for e in errs):.1e} |", flush=True)
    slips = [0.05, 0.1, 0.2, 0.3, 0.5, 1.0, 2.0, 5.0, 10.0]
    own, lg = plane_sweep(alumina, 0.00255, 0.092, 1.0, slips, False)
    print(f"| 5 | alumina, normal 1 m/s, tangential 0.05-10 m/s | the same | ODE | "
          f"{own:.1e} | {lg:.1e} |", flush=True)
    own, lg = plane_sweep(alumina, 0.00255, 0.092, 1.0, slips, True)
    print(f"| 6 | alumina, normal 1 m/s, spin slipping at 0.05-10 m/s | the same | ODE | "
          f"{own:.1e} | {lg:.1e} |", flush=True)
    own, lg = pair_sweep()
    print(f"| 7 | two aluminium alloy spheres, R 0.1 m, ±0.2 m/s, spins, μ 0.4 | the same | "
          f"ODE | {own:.1e} | {lg:.1e} |", flush=True)
    own, lg = test8()
    print(f"| 8 | aluminium alloy 0.1 m on magnesium alloy 0.2 m, 0.2 m/s, spin, μ 0.4 | "
          f"the same, and the second sphere's spin | ODE | {own:.1e} | {lg:.1e} |",
          flush=True)


if __name__ == "__main__":
    main()
