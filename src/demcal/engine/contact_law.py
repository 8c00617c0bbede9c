"""The Hertz-Mindlin no-slip contact and the rolling-resistance laws: scalars in, scalars out.

Symbols as in ``demcal.contact.hertz_mindlin``; the equations and their references are in
docs/physics.md.
"""

from __future__ import annotations

import math

from demcal.engine.jit import INNER, njit
from demcal.engine.layout import ROLL_CDT, ROLL_STANDARD
from demcal.engine.vec import sqrt

SQRT_5_6 = math.sqrt(5.0 / 6.0)


@njit(forceinline=True, **INNER)
def contact(delta, nx, ny, nz, vx, vy, vz, wix, wiy, wiz, wjx, wjy, wjz, r_ci, r_cj,
            r_eff, m_eff, i_roll, e_star, g_star, beta, mu_s, mu_r, rolling, eta_r, dt,
            x0, x1, x2, m0, m1, m2, fn_prev):
    """One Hertz-Mindlin contact: force on body i and rolling torques, scalars in and out.

    ``n`` points from i to j; ``v`` is the velocity of i relative to j at the contact point,
    ``w`` the spins; ``x`` the tangential displacement history, ``m`` the epsd rolling
    spring, ``i_roll`` its rolling inertia and ``eta_r`` its dashpot ratio, ``fn_prev`` the
    contact's normal force at the last step (0 for a new one). ``delta`` may be <= 0 for a
    pair that touches within the step (docs/physics.md, "Coarse steps"). Returns
    (force on i (3), rolling torque on i (3) and on j (3), new x (3),
    new m (3), f_t (3)); the torque of f_t about i's centre is r_ci n x f_t (the caller adds
    it). Scalars only: an array passed in or out on this per-contact path costs reference
    counting, about 20 times the arithmetic.
    """
    vn = vx * nx + vy * ny + vz * nz  # > 0: approaching
    d = max(delta, 0.0)
    sqrt_rd = sqrt(r_eff * d)
    s_t = 8.0 * g_star * sqrt_rd
    # The normal force is the mean over the step around now of the overlap moving at vn
    # (w: half its travel), so its impulse F dt holds where a contact starts or ends inside
    # the step: f_el = 4/3 E* sqrt(R*) <delta^3/2>, g_n = 2 sqrt(5/6) beta sqrt(2 E* sqrt(R*)
    # m*) <delta^1/4>. Deep in a contact (w < 1 % of delta) the series of those means.
    w = 0.5 * abs(vn) * dt
    if w <= 0.01 * d:
        u2 = (w / d) ** 2 if d > 0.0 else 0.0
        f_el = 4.0 / 3.0 * e_star * sqrt_rd * d * (1.0 + u2 * (0.125 + 0.0046875 * u2))
        g_n = (2.0 * SQRT_5_6 * beta * sqrt(2.0 * e_star * sqrt_rd * m_eff)
               * (1.0 - u2 * (0.03125 + 0.0075195312 * u2)))
    else:
        # (a pair in reach has delta + w > 0; max: a rounding apart, it may come out <= 0)
        hi, lo = max(delta + w, 0.0), max(delta - w, 0.0)
        sh, sl = sqrt(hi), sqrt(lo)
        root_r = sqrt(r_eff)
        f_el = 4.0 / 3.0 * e_star * root_r * (hi * hi * sh - lo * lo * sl) / (5.0 * w)
        g_n = (2.0 * SQRT_5_6 * beta * sqrt(2.0 * e_star * root_r * m_eff)
               * 2.0 * (hi * sqrt(sh) - lo * sqrt(sl)) / (5.0 * w))
    # vn is estimated from the last step's forces; this contact's own change of force since
    # then changes vn by -(dt/2)(f_n - fn_prev)/m*: solved for f_n (implicit in its damping)
    k = 0.5 * g_n * dt / m_eff
    f_n = (f_el + g_n * vn + k * fn_prev) / (1.0 + k)
    if delta <= 0.0:  # not yet (or no longer) overlapping now: normal impulse only
        return (-f_n * nx, -f_n * ny, -f_n * nz, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    # tangential relative velocity
    tx, ty, tz = vx - vn * nx, vy - vn * ny, vz - vn * nz
    # keep the history in the current tangent plane, at constant length
    old2 = x0 * x0 + x1 * x1 + x2 * x2
    if old2 > 0.0:
        d = x0 * nx + x1 * ny + x2 * nz
        x0, x1, x2 = x0 - d * nx, x1 - d * ny, x2 - d * nz
        new2 = x0 * x0 + x1 * x1 + x2 * x2
        if new2 > 0.0:
            keep = sqrt(old2 / new2)
            x0, x1, x2 = x0 * keep, x1 * keep, x2 * keep
    # The spring xi must stretch by the contact points' displacement in each step, dt times
    # their mid-step velocity; the history x accumulates dt times the end-of-step estimate t
    # instead (first order alone), and xi = x - t dt/2 is then the trapezoid rule over the
    # steps' estimates (second order), with no more history: see docs/physics.md. A new
    # contact's xi is half a step's displacement, its mean time in contact since it began.
    h = 0.5 * dt
    x0, x1, x2 = x0 + tx * dt, x1 + ty * dt, x2 + tz * dt
    s0, s1, s2 = x0 - tx * h, x1 - ty * h, x2 - tz * h
    fx, fy, fz = -s_t * s0, -s_t * s1, -s_t * s2
    f_el_t2 = fx * fx + fy * fy + fz * fz
    f_max = mu_s * abs(f_n)
    if f_el_t2 > f_max * f_max:
        # sliding: the spring stretches no further than the Coulomb limit
        ratio = f_max / sqrt(f_el_t2)
        x0, x1, x2 = s0 * ratio + tx * h, s1 * ratio + ty * h, s2 * ratio + tz * h
        fx, fy, fz = fx * ratio, fy * ratio, fz * ratio
    else:
        g_t = 2.0 * SQRT_5_6 * beta * sqrt(s_t * m_eff)
        fx, fy, fz = fx - g_t * tx, fy - g_t * ty, fz - g_t * tz
    ti0, ti1, ti2, tj0, tj1, tj2, m0, m1, m2 = rolling_torque(
        rolling, mu_r, f_n, f_el, delta, r_eff, r_ci, r_cj, nx, ny, nz, wix, wiy, wiz,
        wjx, wjy, wjz, m0, m1, m2, i_roll, eta_r, dt)
    return (-f_n * nx + fx, -f_n * ny + fy, -f_n * nz + fz, ti0, ti1, ti2, tj0, tj1, tj2,
            x0, x1, x2, m0, m1, m2, fx, fy, fz)


@njit(inline="always")
def rolling_torque(model, mu_r, f_n, f_el, delta, r_eff, r_ci, r_cj, nx, ny, nz,
                   wix, wiy, wiz, wjx, wjy, wjz, m0, m1, m2, i_roll, eta_r, dt):
    """Rolling-resistance torques on i and j, and the epsd spring (m0, m1, m2) after.

    standard (EDEM): tau_i = -mu_r |F_n| R_ci w_i/|w_i|, tau_j likewise with w_j.
    cdt (LIGGGHTS' ``rolling_model_cdt.h``): tau_i = -mu_r F_el R* w_r/|w_r|, w_r = w_i - w_j,
    with its normal (torsion) part removed afterwards: a contact that also spins about its
    normal gets |w_t|/|w_r| of the full torque.
    epsd (Ai et al. 2011, as LIGGGHTS' epsd): spring M += k_r w_r dt with
    k_r = 2.25 k_n mu_r^2 R*^2, k_n = F_el / delta, |M| <= mu_r R* |F_n|; below that limit a
    dashpot -eta_r 2 sqrt(I_r k_r) w_r is added; tau_i = -M - dashpot.
    """
    if mu_r == 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, m0, m1, m2
    if model == ROLL_STANDARD:
        ti0 = ti1 = ti2 = tj0 = tj1 = tj2 = 0.0
        w = sqrt(wix * wix + wiy * wiy + wiz * wiz)
        if w > 0.0:
            s = -mu_r * abs(f_n) * r_ci / w
            ti0, ti1, ti2 = s * wix, s * wiy, s * wiz
        w = sqrt(wjx * wjx + wjy * wjy + wjz * wjz)
        if w > 0.0 and r_cj > 0.0:
            s = -mu_r * abs(f_n) * r_cj / w
            tj0, tj1, tj2 = s * wjx, s * wjy, s * wjz
        return ti0, ti1, ti2, tj0, tj1, tj2, m0, m1, m2
    rx, ry, rz = wix - wjx, wiy - wjy, wiz - wjz
    w = sqrt(rx * rx + ry * ry + rz * rz)  # cdt's norm: the full relative spin
    d = rx * nx + ry * ny + rz * nz
    rx, ry, rz = rx - d * nx, ry - d * ny, rz - d * nz
    if model == ROLL_CDT:
        if w == 0.0:
            return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, m0, m1, m2
        s = -mu_r * f_el * r_eff / w
        return s * rx, s * ry, s * rz, -s * rx, -s * ry, -s * rz, m0, m1, m2
    k_r = 2.25 * (f_el / delta) * mu_r * mu_r * r_eff * r_eff
    m0, m1, m2 = m0 + k_r * rx * dt, m1 + k_r * ry * dt, m2 + k_r * rz * dt
    m = sqrt(m0 * m0 + m1 * m1 + m2 * m2)
    m_max = mu_r * r_eff * abs(f_n)
    c = 0.0
    if m > m_max:  # fully mobilised: plastic rolling, no dashpot
        m0, m1, m2 = m0 * m_max / m, m1 * m_max / m, m2 * m_max / m
    else:
        c = eta_r * 2.0 * sqrt(i_roll * k_r)
    t0, t1, t2 = m0 + c * rx, m1 + c * ry, m2 + c * rz
    return -t0, -t1, -t2, t0, t1, t2, m0, m1, m2

