"""An oblique Hertz-Mindlin no-slip impact solved as an ODE (scipy), independent of the engine.

The contact of Tsuji et al. (1992) and Di Renzo & Di Maio (2004), as EDEM and LIGGGHTS
write it, without damping (e = 1):

- normal: m* d''delta = -F_n, F_n = 4/3 E* sqrt(R*) delta^3/2;
- tangential: a spring of stiffness k_t = 8 G* sqrt(R* delta) on the total tangential
  displacement xi, F_t = -k_t xi, capped at mu F_n (where the cap binds, xi is held at
  mu F_n / k_t = mu E* delta / (6 G*): the contact slides).

The contact point's tangential velocity u is the centres' relative velocity plus each
sphere's spin times its arm; each body's translation and its spin (I = 2/5 m R^2) take up
the friction force F_t.

The stick and slip phases are integrated separately with the switch between them found as
an event (Maw, Barber & Fawcett 1976 describe the same phases for the continuum problem):
stick ends when |xi| reaches the cap; slip ends when the spring would stretch slower than
the cap grows, s u < d(cap)/dt. This is a different algorithm from the engine's fixed-step
history update, so the two agree only as far as the physics does.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp


def oblique_impact(e_star: float, g_star: float, radius: float, mass: float, mu: float,
                   vn: float, u0: float, pair: bool = False) -> dict[str, float]:
    """A sphere of ``radius`` and ``mass`` hitting a plane (or, ``pair``, an identical
    sphere moving the other way) at normal speed ``vn`` > 0 and tangential speed ``u0`` >= 0
    (relative, at the contact point, no spin before).

    Returns the change of the relative tangential velocity of the centres ``dv_t`` (along
    u0; for a plane, the sphere's own), each sphere's spin after times its radius
    (``spin_r``, positive where it adds to u0's direction at the contact point), the normal
    speed after (``vn``, = vn for e = 1) and the fraction of the contact spent sliding.
    Friction acts at the contact point, R - delta from the centre on a plane and
    R - delta/2 in a pair, as both engines place it.
    """
    other = (radius, mass) if pair else (None, None)
    out = oblique_contact(e_star, g_star, (radius, mass), other, mu, vn, u0)
    return {"dv_t": out["dv_t"], "spin_r": out["spin_i"] * radius, "vn": out["vn"],
            "slip_fraction": out["slip_fraction"]}


def oblique_contact(e_star: float, g_star: float, first: tuple[float, float],
                    second: tuple[float | None, float | None], mu: float, vn: float,
                    v_t: float, spin_i: float = 0.0, spin_j: float = 0.0) -> dict[str, float]:
    """Sphere i (``first`` = (radius, mass)) hitting sphere j (``second``; (None, None):
    a plane) at normal speed ``vn`` > 0, the centres' relative tangential velocity ``v_t``
    (i's minus j's) and spins ``spin_i``, ``spin_j`` [rad/s], each positive where it adds
    to the contact points' slip v_t + a_i w_i + a_j w_j (a = R - delta/2 in a pair,
    R - delta on a plane, where a_j = 0). Friction F_t on i (and -F_t on j) changes v_t
    by F_t (1/m_i + 1/m_j) and each spin by a F_t / I (I = 2/5 m R^2).

    Returns the change of the centres' relative tangential velocity ``dv_t``, the spins
    after (``spin_i``, ``spin_j``), the normal speed after (``vn``) and the fraction of
    the contact spent sliding.
    """
    r_i, m_i = first
    r_j, m_j = second
    plane = r_j is None
    m_eff = m_i if plane else m_i * m_j / (m_i + m_j)
    r_eff = r_i if plane else r_i * r_j / (r_i + r_j)
    inv_m = 1.0 / m_i + (0.0 if plane else 1.0 / m_j)
    inertia_i = 0.4 * m_i * r_i**2
    inertia_j = None if plane else 0.4 * m_j * r_j**2
    kn = 4.0 / 3.0 * e_star * math.sqrt(r_eff)
    cap_per_delta = mu * e_star / (6.0 * g_star)  # the slip cap of xi, per unit overlap

    def fn(d):
        return kn * max(d, 0.0) ** 1.5

    def kt(d):
        return 8.0 * g_star * math.sqrt(r_eff * max(d, 0.0))

    def arms(d):
        return (r_i - d, 0.0) if plane else (r_i - 0.5 * d, r_j - 0.5 * d)

    def slip(y):  # the contact points' tangential velocity, relative
        a_i, a_j = arms(y[0])
        return y[3] + a_i * y[4] + a_j * y[5]

    # state: delta, d delta/dt, xi, the centres' relative tangential velocity, spins i, j
    def moving(ft, y):
        d, v = y[0], y[1]
        a_i, a_j = arms(d)
        return [v, -fn(d) / m_eff, 0.0, ft * inv_m, a_i * ft / inertia_i,
                0.0 if plane else a_j * ft / inertia_j]

    def stick(t, y):
        rate = moving(-kt(y[0]) * y[2], y)
        rate[2] = slip(y)
        return rate

    def slide(s):
        def rhs(t, y):
            rate = moving(-s * mu * fn(y[0]), y)
            rate[2] = s * cap_per_delta * y[1]  # xi held at the cap
            return rate
        return rhs

    def separated(t, y):
        return y[0] if t > 0 else 1.0
    separated.terminal, separated.direction = True, -1

    def reaches_cap(t, y):
        return abs(y[2]) - cap_per_delta * y[0]
    reaches_cap.terminal, reaches_cap.direction = True, 1

    def grips(s):
        def event(t, y):
            return s * slip(y) - cap_per_delta * y[1]
        event.terminal, event.direction = True, -1
        return event

    duration = 3.5 * (m_eff**2 / (r_eff * e_star**2 * vn)) ** 0.2  # > Hertz's 2.87(...)
    scale = (m_eff * vn**2 / kn) ** 0.4  # the largest overlap, to set the tolerances
    u_scale = max(vn, abs(v_t), abs(spin_i) * r_i, abs(spin_j) * (r_j or 0.0))
    atol = [1e-12 * scale, 1e-12 * vn, 1e-12 * scale, 1e-12 * u_scale,
            1e-12 * u_scale / r_i, 1e-12 * u_scale / (r_j or r_i)]
    t, y = 0.0, np.array([0.0, vn, 0.0, v_t, spin_i, spin_j])
    u0 = slip(y)
    # at delta = 0 the spring would stretch at u0 and the cap grows at cap_per_delta vn
    sliding = abs(u0) > cap_per_delta * vn
    slid = 0.0
    for _ in range(1000):
        if sliding:
            # the spring slides the way it is stretched (at the start, the way u0 slips);
            # while unloading the cap shrinks, so it may slide with u the other way
            s = float(np.sign(y[2])) if y[2] != 0.0 else (1.0 if u0 >= 0 else -1.0)
            y[2] = s * cap_per_delta * y[0]
            sol = solve_ivp(slide(s), (t, t + duration), y, events=[separated, grips(s)],
                            rtol=1e-11, atol=atol, method="DOP853")
            slid += sol.t[-1] - t
        else:
            sol = solve_ivp(stick, (t, t + duration), y, events=[separated, reaches_cap],
                            rtol=1e-11, atol=atol, method="DOP853")
        t, y = sol.t[-1], sol.y[:, -1].copy()
        if sol.t_events[0].size:  # separated
            return {"dv_t": float(y[3] - v_t), "spin_i": float(y[4]),
                    "spin_j": float(y[5]), "vn": float(-y[1]), "slip_fraction": slid / t}
        sliding = not sliding
    raise RuntimeError("the stick-slip switch did not settle")
