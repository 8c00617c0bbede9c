"""Compiled kernels: Hertz-Mindlin contact, walls, clumps, velocity-Verlet steps.

Flat arrays only, bundled in tuples so signatures stay short:

- spheres ``S = (pos, vel, omg, rad, mass, mtype, body)``: ``mass`` is the mass of the body a
  sphere belongs to (its own, or its clump's: the m* of its contacts), ``body`` the clump
  index or -1 for a free sphere. Kernels read the velocity estimate of the step in ``vel``.
- pair tables ``T = (e_star, g_star, beta, mu_s, mu_r, rolling, eta_r)``: (n_types, n_types)
  arrays so one compilation serves every parameter set, the rolling law's id and the epsd
  dashpot ratio.
- the pair book ``P = (start, nbr, hist, touch, owner, where)``: the Verlet list of
  partners j > i of all spheres in one packed run of slots (sphere i's are
  ``start[i]:start[i + 1]``), and per slot the pair's ``HIST`` history numbers
  (``hist[:, q]``), whether it touches now, its sphere i and its place in the last step's
  contact list. A rebuild writes a second book, carrying the touching pairs' history over,
  and grows it when it is full. ``HIST`` = the tangential displacement (0:3), the
  rolling-spring torque of ``epsd`` (3:6) and the last contact force on the sphere (6:9,
  for observers). The contact scratch ``X`` (``contact_scratch``) holds a step's list of
  pairs in reach, their results and their histories: step to step a history stays in the
  lists (two, taking turns), each pair's found through ``where``; the book's ``hist`` is
  written from them at a rebuild and when ``run_steps`` returns (``keep_pair_history``),
  so that no step scatters histories into the book. The wall book ``V``
  (``build_wall_book``) is the same for sphere-wall element pairs: the spheres near walls,
  their candidate elements in runs of slots, each slot's history, whether it touches and
  its place in the last wall list; the wall list (``wall_list``) is its contact scratch,
  whose histories stay in it step to step as the pairs' do (``keep_wall_history``).
- walls ``W = (kind, geom, wvel, wtype, group)``: one row per wall element (plane, plate,
  cylinder, triangle), see ``closest_point``.

Symbols as in ``demcal.contact.hertz_mindlin``. No allocation inside the step loop but at a
rebuild: a pair book, wall book, contact scratch or wall list that grows, and the wall
elements' bounding boxes. The hot passes are written so that LLVM vectorises them (see
``pair_contacts``), and index with unsigned integers: numba tests a signed index for < 0 at
every access (to count it from the end), which costs the scalar loops up to half their time
and hides the stride-1 runs from LLVM.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from demcal.engine.jit import NO_REFCOUNT, NOALIAS, njit
from demcal.engine.team import SYNC_SIZE, barrier, join

SQRT_5_6 = math.sqrt(5.0 / 6.0)
HIST = 9  # numbers kept per contact
# Rows of a contact's results in the contact scratch besides its new history: the torque
# terms r_ci n x f_t (3) and the rolling torque (3) on i, the whole torque on j (3), and
# whether the overlap is too deep (1).
ARM_I, ROLL_I, TORQUE_J, TOO_DEEP = 0, 3, 6, 9
RESULTS = 10
# Rows of a wall contact in the wall list: its overlap, unit normal, tangential history and
# rolling spring (read, then replaced by the new ones), last normal force, and its results:
# the force and the torque on the sphere.
W_DELTA, W_NORMAL, W_SHEAR, W_ROLL, W_FN, W_FORCE, W_TORQUE = 0, 1, 4, 7, 10, 11, 14
W_ROWS = 17
# Fixed chunks of the parallel pair loop: the results are the same bits on any thread count.
FORCE_CHUNKS = 4
# Chunk c's contact list (and wall list) starts LIST_GAP * c places past its first slot: in
# every row of the lists, chunks (and so threads) then write 512 bytes (bool rows) to 4 KB
# (float rows) apart. Two cores far apart (this VM's, at times) pass to and fro not only a
# line both write but, it seems, lines one core's pass draws in ahead of itself: with 64
# places (one line) apart they cost the 1,000 box's step 5 % on far cores. The lists have
# LIST_ROOM places more than slots.
LIST_GAP = 512
LIST_ROOM = LIST_GAP * (FORCE_CHUNKS + 1)

ROLL_STANDARD = 0
ROLL_CDT = 1
ROLL_EPSD = 2

# Wall element kinds and their ``geom`` rows.
PLANE = 0  # point (0:3), unit normal to the particles' side (3:6); a half-space
PLATE = 1  # centre (0:3), unit normal (3:6), unit in-plane axis u (6:9), half sizes (9, 10)
CYLINDER = 2  # base centre (0:3), unit axis (3:6), radius (6), height (7); a thin open shell
TRIANGLE = 3  # vertices a (0:3), b (3:6), c (6:9), unit normal n (9:12) and the edges'
# in-plane normals towards the inside: n x (b - a) (12:15), n x (c - b) (15:18), n x (a - c)
# (18:21), all 0 for a degenerate face; two-sided
GEOM = 21

# ``body`` of spheres that are not clump members.
FREE = -1
REMOVED = -2  # left the simulation's bounds: no longer moved or touched

# Error flags (flags[0] = code, flags[1] = particle, flags[2] = step).
OK = 0
NOT_FINITE = 2
TOO_FAST = 3
DEEP_OVERLAP = 4
WALL_OVERFLOW = 5


@njit(inline="always")
def _sqrt(x):
    """The square root, as LLVM's intrinsic: ``math.sqrt`` is a call into libm (which may
    set errno) where LLVM cannot prove x >= 0, and a call keeps a loop from being
    vectorised. The same bits: both are correctly rounded."""
    return x ** 0.5


@njit(inline="always")
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit(inline="always")
def _xyz(flat, i):
    """Row i (unsigned) of an (n, 3) array read flat (``reshape(-1)``). numba multiplies a
    2-d index by the row length it reads from the array at run time: a multiply per array
    and index, which LLVM cannot share between arrays (their shapes may differ). Flat, 3 i
    is one multiply, shared: 982 -> 705 instructions per four contacts in the contact pass,
    the same bits."""
    k = np.uint64(3) * i
    return flat[k], flat[k + np.uint64(1)], flat[k + np.uint64(2)]


@njit(inline="always")
def _flat_tables(T):
    """The pair tables' parameters read flat (see ``_xyz``): entry (a, b) at
    a * types + b. Returns (e_star, g_star, beta, mu_s, mu_r, types)."""
    return (T[0].reshape(-1), T[1].reshape(-1), T[2].reshape(-1), T[3].reshape(-1),
            T[4].reshape(-1), np.uint64(T[0].shape[1]))


@njit(forceinline=True)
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
    counting, measured at 20x the arithmetic.
    """
    vn = vx * nx + vy * ny + vz * nz  # > 0: approaching
    d = max(delta, 0.0)
    sqrt_rd = _sqrt(r_eff * d)
    s_t = 8.0 * g_star * sqrt_rd
    # The normal force is the mean over the step around now of the overlap moving at vn
    # (w: half its travel), so its impulse F dt holds where a contact starts or ends inside
    # the step: f_el = 4/3 E* sqrt(R*) <delta^3/2>, g_n = 2 sqrt(5/6) beta sqrt(2 E* sqrt(R*)
    # m*) <delta^1/4>. Deep in a contact (w < 1 % of delta) the series of those means.
    w = 0.5 * abs(vn) * dt
    if w <= 0.01 * d:
        u2 = (w / d) ** 2 if d > 0.0 else 0.0
        f_el = 4.0 / 3.0 * e_star * sqrt_rd * d * (1.0 + u2 * (0.125 + 0.0046875 * u2))
        g_n = (2.0 * SQRT_5_6 * beta * _sqrt(2.0 * e_star * sqrt_rd * m_eff)
               * (1.0 - u2 * (0.03125 + 0.0075195312 * u2)))
    else:
        # (a pair in reach has delta + w > 0; max: a rounding apart, it may come out <= 0)
        hi, lo = max(delta + w, 0.0), max(delta - w, 0.0)
        sh, sl = _sqrt(hi), _sqrt(lo)
        root_r = _sqrt(r_eff)
        f_el = 4.0 / 3.0 * e_star * root_r * (hi * hi * sh - lo * lo * sl) / (5.0 * w)
        g_n = (2.0 * SQRT_5_6 * beta * _sqrt(2.0 * e_star * root_r * m_eff)
               * 2.0 * (hi * _sqrt(sh) - lo * _sqrt(sl)) / (5.0 * w))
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
            keep = _sqrt(old2 / new2)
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
        ratio = f_max / _sqrt(f_el_t2)
        x0, x1, x2 = s0 * ratio + tx * h, s1 * ratio + ty * h, s2 * ratio + tz * h
        fx, fy, fz = fx * ratio, fy * ratio, fz * ratio
    else:
        g_t = 2.0 * SQRT_5_6 * beta * _sqrt(s_t * m_eff)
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
        w = _sqrt(wix * wix + wiy * wiy + wiz * wiz)
        if w > 0.0:
            s = -mu_r * abs(f_n) * r_ci / w
            ti0, ti1, ti2 = s * wix, s * wiy, s * wiz
        w = _sqrt(wjx * wjx + wjy * wjy + wjz * wjz)
        if w > 0.0 and r_cj > 0.0:
            s = -mu_r * abs(f_n) * r_cj / w
            tj0, tj1, tj2 = s * wjx, s * wjy, s * wjz
        return ti0, ti1, ti2, tj0, tj1, tj2, m0, m1, m2
    rx, ry, rz = wix - wjx, wiy - wjy, wiz - wjz
    w = _sqrt(rx * rx + ry * ry + rz * rz)  # cdt's norm: the full relative spin
    d = rx * nx + ry * ny + rz * nz
    rx, ry, rz = rx - d * nx, ry - d * ny, rz - d * nz
    if model == ROLL_CDT:
        if w == 0.0:
            return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, m0, m1, m2
        s = -mu_r * f_el * r_eff / w
        return s * rx, s * ry, s * rz, -s * rx, -s * ry, -s * rz, m0, m1, m2
    k_r = 2.25 * (f_el / delta) * mu_r * mu_r * r_eff * r_eff
    m0, m1, m2 = m0 + k_r * rx * dt, m1 + k_r * ry * dt, m2 + k_r * rz * dt
    m = _sqrt(m0 * m0 + m1 * m1 + m2 * m2)
    m_max = mu_r * r_eff * abs(f_n)
    c = 0.0
    if m > m_max:  # fully mobilised: plastic rolling, no dashpot
        m0, m1, m2 = m0 * m_max / m, m1 * m_max / m, m2 * m_max / m
    else:
        c = eta_r * 2.0 * _sqrt(i_roll * k_r)
    t0, t1, t2 = m0 + c * rx, m1 + c * ry, m2 + c * rz
    return -t0, -t1, -t2, t0, t1, t2, m0, m1, m2


# ---------------------------------------------------------------- particle-particle contacts

@njit
def build_cells(pos, body, cell_size, cell_start, cell_next, frame):
    """Linked cell list over the particles' current bounding box: cells of ``cell_size``
    (enlarged when the box would need more cells than ``cell_start`` holds: correct, only
    slower); cell_start[c] is the first particle of cell c, cell_next the next. ``frame``
    receives (origin x, y, z, cells nx, ny, nz, cell size) for ``build_neighbours``."""
    n = pos.shape[0]
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    for i in range(n):
        if body[i] == REMOVED:
            continue
        for k in range(3):
            lo[k] = min(lo[k], pos[i, k])
            hi[k] = max(hi[k], pos[i, k])
    if lo[0] > hi[0]:  # nothing left
        lo[:] = 0.0
        hi[:] = 0.0
    size = cell_size
    while True:
        d0 = int((hi[0] - lo[0]) / size) + 1
        d1 = int((hi[1] - lo[1]) / size) + 1
        d2 = int((hi[2] - lo[2]) / size) + 1
        if d0 * d1 * d2 <= cell_start.shape[0]:
            break
        size *= 1.26
    frame[0], frame[1], frame[2] = lo[0], lo[1], lo[2]
    frame[3], frame[4], frame[5], frame[6] = d0, d1, d2, size
    cell_start[: d0 * d1 * d2] = -1
    for i in range(n):
        if body[i] == REMOVED:
            continue
        ix, iy, iz = _cell_coords(pos[i, 0], pos[i, 1], pos[i, 2], frame)
        c = (ix * d1 + iy) * d2 + iz
        cell_next[i] = cell_start[c]
        cell_start[c] = i


@njit(inline="always")
def _cell_coords(x, y, z, frame):
    """Cell of a point inside the frame's box (clamped: rounding never leaves it)."""
    size = frame[6]
    ix = min(max(int((x - frame[0]) / size), 0), int(frame[3]) - 1)
    iy = min(max(int((y - frame[1]) / size), 0), int(frame[4]) - 1)
    iz = min(max(int((z - frame[2]) / size), 0), int(frame[5]) - 1)
    return ix, iy, iz


@njit
def build_neighbours(pos, rad, body, skin, grid, P, Q):
    """Verlet list: per sphere i, the spheres j > i of other bodies whose surfaces are
    within ``skin``, found through the cell list ``grid = (cell_size, cell_start,
    cell_next, frame)`` and written into the pair book ``Q`` (see the module), pairs in
    contact in ``P`` keeping their history; returns ``Q``, or a larger book when it was
    full. Valid while no sphere moves more than skin / 2; a grid of one cell larger than
    the system makes it the all-pairs oracle of the tests."""
    build_cells(pos, body, grid[0] + skin, grid[1], grid[2], grid[3])
    k = _fill_neighbours(pos, rad, body, skin, grid, P, Q)
    if k > Q[1].shape[0]:  # full: a larger book, filled again
        size = k + k // 4 + pos.shape[0]
        Q = (Q[0], np.empty(size, np.int32), np.empty((HIST, size)), np.empty(size, np.bool_),
             np.empty(size, np.int32), np.zeros(size, np.int32))
        _fill_neighbours(pos, rad, body, skin, grid, P, Q)
    return Q


@njit
def _fill_neighbours(pos, rad, body, skin, grid, P, Q):
    """Write the pairs of ``build_neighbours`` into ``Q`` as far as it has room; returns how
    many there are. (Growing the arrays inside the loop would make numba count references
    at every array access in it: 6x slower.)"""
    cell_start, cell_next, frame = grid[1], grid[2], grid[3]
    d0, d1, d2 = int(frame[3]), int(frame[4]), int(frame[5])
    start, nbr, hist, touch, owner = Q[:5]
    old_start, old_nbr, old_hist, old_touch = P[:4]
    n = pos.shape[0]
    room = nbr.shape[0]
    k = 0
    for i in range(n):
        start[i] = k
        if body[i] == REMOVED:
            continue
        ci = _cell_coords(pos[i, 0], pos[i, 1], pos[i, 2], frame)
        for cx in range(max(ci[0] - 1, 0), min(ci[0] + 2, d0)):
            for cy in range(max(ci[1] - 1, 0), min(ci[1] + 2, d1)):
                for cz in range(max(ci[2] - 1, 0), min(ci[2] + 2, d2)):
                    j = cell_start[(cx * d1 + cy) * d2 + cz]
                    while j > i:  # a cell lists its spheres from the highest index down
                        dx = pos[j, 0] - pos[i, 0]
                        dy = pos[j, 1] - pos[i, 1]
                        dz = pos[j, 2] - pos[i, 2]
                        reach = rad[i] + rad[j] + skin
                        if (dx * dx + dy * dy + dz * dz < reach * reach
                                and (body[i] < 0 or body[i] != body[j])):
                            if k < room:
                                nbr[k] = j
                                owner[k] = i
                                touch[k] = _carried(old_start, old_nbr, old_hist, old_touch,
                                                    i, j, hist, k)
                            k += 1
                        j = cell_next[j]
    start[n] = k
    return k


@njit(inline="always")
def _carried(start, nbr, old, touch, i, j, hist, k):
    """Whether the pair (i, j) touched in the old book (``start``, ``nbr``, history ``old``,
    ``touch``); if so its history moves to slot k of the new one."""
    for p in range(start[i], start[i + 1]):
        if nbr[p] == j:
            if touch[p]:
                for m in range(HIST):
                    hist[m, k] = old[m, p]
                return True
            return False
    return False


@njit(inline="always")
def _separation(pos, vel, i, j):
    """Pair (i, j): the vector from i's centre to j's and i's velocity relative to j;
    ``pos`` and ``vel`` flat (``_xyz``)."""
    (xi, yi, zi), (xj, yj, zj) = _xyz(pos, i), _xyz(pos, j)
    (ui, vi, wi), (uj, vj, wj) = _xyz(vel, i), _xyz(vel, j)
    return xj - xi, yj - yi, zj - zi, ui - uj, vi - vj, wi - wj


@njit(inline="always")
def _pair_geometry(pos, vel, rad, i, j):
    """Pair (i, j) now: the unit normal from i to j, the overlap, sphere i's velocity
    relative to j and the radii; ``pos`` and ``vel`` flat (``_xyz``)."""
    ri, rj = rad[i], rad[j]
    dx, dy, dz, ux, uy, uz = _separation(pos, vel, i, j)
    rsum = ri + rj
    dist = _sqrt(dx * dx + dy * dy + dz * dz)
    inv = 1.0 / dist
    nx, ny, nz = dx * inv, dy * inv, dz * inv
    return nx, ny, nz, rsum - dist, ux, uy, uz, ri, rj, rsum


@njit(inline="always")
def _in_reach(pos, vel, rad, i, j, dt):
    """Whether pair (i, j) is in reach this step: its overlap delta = r_i + r_j - |d|, moving
    at the normal speed |u.d| / |d|, is > 0 within dt/2. Squared, so that neither a square
    root nor a division is needed: |d|^2 - dt/2 |u.d| < (r_i + r_j) |d|. ``pos`` and
    ``vel`` flat (``_xyz``)."""
    dx, dy, dz, ux, uy, uz = _separation(pos, vel, i, j)
    rsum = rad[i] + rad[j]
    dist2 = dx * dx + dy * dy + dz * dz
    gap = dist2 - 0.5 * dt * abs(ux * dx + uy * dy + uz * dz)
    return (gap < 0.0) | (gap * gap < rsum * rsum * dist2)


@njit(**NOALIAS)
def pair_reach(pos, vel, rad, nbr, owner, reach, dt, lo, hi):
    """``reach[q]``: whether the pair in slot q (lo <= q < hi) of the pair book is in reach
    this step. Vectorised (q unsigned: numba then adds no test for negative indices, which
    would hide from LLVM that the slots are visited in a stride-1 run)."""
    p, v = pos.reshape(-1), vel.reshape(-1)  # flat (``_xyz``)
    first = np.uint64(lo)
    for k in range(hi - lo):
        q = first + np.uint64(k)
        reach[q] = _in_reach(p, v, rad, np.uint64(owner[q]), np.uint64(nbr[q]), dt)


@njit(inline="always")
def _list_head(first_slot, c):
    """The first place of chunk c's contact (or wall) list: ``LIST_GAP`` per chunk past its
    first slot (see ``LIST_GAP``). The one place the rule is written: the passes that fill
    a list and those that read it must agree."""
    return first_slot + LIST_GAP * c


@njit(inline="always")
def _pair_hits(P, X, lo, hi, head):
    """List the slots lo:hi in reach from ``ends[:, head]`` on (hits are fewer than slots), each
    with its spheres, slot and place in the last step's list (``ends``) and whether it
    touched at the last step (``was``); ``touch`` becomes ``reach`` and ``where`` the place
    in this list. Returns the end of the list. Branch-free: every slot is written at the
    list's end, which moves on past those in reach."""
    touch, owner, where = P[3], P[4], P[5]
    nbr = P[1]
    reach, was, ends = X[0], X[1], X[2]
    first = np.uint64(lo)  # unsigned indices (module docstring)
    m = np.uint64(head)
    for k in range(hi - lo):
        q = first + np.uint64(k)
        ends[0, m], ends[1, m], ends[2, m], ends[3, m] = owner[q], nbr[q], q, where[q]
        where[q] = m
        was[m] = touch[q]
        h = reach[q]
        touch[q] = h
        m += np.uint64(h)
    return np.int64(m)


@njit(inline="always")
def _pair_history(P, X, lo, hi, law, fresh):
    """Copy the history of the listed pairs lo:hi into this step's history list (the rolling
    spring, rows 3:6, for epsd only, the one law that has it), from the last step's list, or
    from the book when it is ``fresh`` (just built, or the first step of a run): the
    contact pass then reads it in a stride-1 run."""
    ends, now = X[2], X[3]
    source, at = (P[2], ends[2]) if fresh else (X[4], ends[3])
    first = np.uint64(lo)
    for k in range(hi - lo):
        a = first + np.uint64(k)
        q = np.uint64(at[a])
        for k in range(3):
            now[k, a] = source[k, q]
            now[6 + k, a] = source[6 + k, q]
        if law == ROLL_EPSD:
            for k in range(3, 6):
                now[k, a] = source[k, q]


@njit
def keep_pair_history(P, X):
    """Write the histories of the pairs listed at the last step (``X``'s last list) into the
    pair book's slots: before a rebuild carries them, and for observers."""
    start, _nbr, hist, touch, _owner, where = P
    last = X[4]
    for q in range(start[start.shape[0] - 1]):
        if touch[q]:
            for k in range(HIST):
                hist[k, q] = last[k, where[q]]


@njit(forceinline=True)
def _pair_contacts(S, T, ei, ej, was, out, dt, max_overlap, lo, hi, law):
    """The contact of each pair in reach listed at k (lo <= k < hi) by ``_pair_hits``
    (spheres ``ei[k]``, ``ej[k]``, its last history in ``out`` rows 0:9): its new history
    and force on i (``out`` rows 0:9) and its torque terms (rows ``HIST + ARM_I`` ..
    ``HIST + TOO_DEEP``), written at k for ``add_contacts``; ``out`` is a tuple of the
    rows of the history list and the results, the rolling ``law`` a constant (see
    ``pair_contacts``).

    No branch LLVM cannot turn into a select, and no two iterations write the same place:
    vectorised, four contacts at a time. The arithmetic is that of ``contact`` on each
    contact alone: the results are the same bits as one contact at a time."""
    pos, vel, omg = S[0].reshape(-1), S[1].reshape(-1), S[2].reshape(-1)  # flat (``_xyz``)
    rad, mass, mtype = S[3], S[4], S[5]
    e_star, g_star, beta, mu_s, mu_r, types = _flat_tables(T)
    eta_r = T[6]
    first = np.uint64(lo)
    for k in range(hi - lo):
        a = first + np.uint64(k)
        i, j = np.uint64(ei[a]), np.uint64(ej[a])
        nx, ny, nz, delta, ux, uy, uz, ri, rj, rsum = _pair_geometry(pos, vel, rad, i, j)
        r_ci = ri - 0.5 * delta
        r_cj = rj - 0.5 * delta
        # velocity of i relative to j at the contact point
        oxi, oyi, ozi = _xyz(omg, i)
        oxj, oyj, ozj = _xyz(omg, j)
        a0, a1, a2 = _cross(oxi, oyi, ozi, nx, ny, nz)
        b0, b1, b2 = _cross(oxj, oyj, ozj, nx, ny, nz)
        vx = ux + r_ci * a0 + r_cj * b0
        vy = uy + r_ci * a1 + r_cj * b1
        vz = uz + r_ci * a2 + r_cj * b2
        # its history, if it touched at the last step (selected, not multiplied: the rows
        # of a slot out of touch hold anything)
        w = was[a]
        x0 = out[0][a] if w else 0.0
        x1 = out[1][a] if w else 0.0
        x2 = out[2][a] if w else 0.0
        m0 = m1 = m2 = 0.0
        if law == ROLL_EPSD and w:
            m0, m1, m2 = out[3][a], out[4][a], out[5][a]
        fn_prev = -(out[6][a] * nx + out[7][a] * ny + out[8][a] * nz) if w else 0.0
        t = np.uint64(mtype[i]) * types + np.uint64(mtype[j])
        mi, mj = mass[i], mass[j]
        # rolling inertia of the pair, (I + m r^2) = 1.4 m r^2 per sphere
        ai, aj = mi * ri ** 2, mj * rj ** 2
        f = contact(
            delta, nx, ny, nz, vx, vy, vz, oxi, oyi, ozi, oxj, oyj, ozj,
            r_ci, r_cj, ri * rj / rsum, mi * mj / (mi + mj),
            1.4 * ai * aj / (ai + aj), e_star[t], g_star[t],
            beta[t], mu_s[t], mu_r[t], law, eta_r, dt,
            x0, x1, x2, m0, m1, m2, fn_prev)
        # written out, not as loops over the rows: a tuple indexed by a loop variable is a
        # loop LLVM does not unroll, and only innermost loops are vectorised
        out[0][a], out[1][a], out[2][a] = f[9], f[10], f[11]
        if law == ROLL_EPSD:
            out[3][a], out[4][a], out[5][a] = f[12], f[13], f[14]
        out[6][a], out[7][a], out[8][a] = f[0], f[1], f[2]
        c0, c1, c2 = _cross(nx, ny, nz, f[15], f[16], f[17])
        out[HIST + ARM_I][a] = r_ci * c0
        out[HIST + ARM_I + 1][a] = r_ci * c1
        out[HIST + ARM_I + 2][a] = r_ci * c2
        out[HIST + ROLL_I][a], out[HIST + ROLL_I + 1][a], out[HIST + ROLL_I + 2][a] = (
            f[3], f[4], f[5])
        out[HIST + TORQUE_J][a] = r_cj * c0 + f[6]
        out[HIST + TORQUE_J + 1][a] = r_cj * c1 + f[7]
        out[HIST + TORQUE_J + 2][a] = r_cj * c2 + f[8]
        out[HIST + TOO_DEEP][a] = 1.0 if delta > max_overlap * min(ri, rj) else 0.0


# One compiled contact pass per rolling law, the law a constant in it: with all three laws
# in one loop (selected per contact), LLVM's cost model finds vectorising not worth it.
# Their arguments never share memory (``noalias``: the rows are disjoint views).
@njit(**NOALIAS)
def _pair_contacts_standard(S, T, ei, ej, was, out, dt, max_overlap, lo, hi):
    _pair_contacts(S, T, ei, ej, was, out, dt, max_overlap, lo, hi, ROLL_STANDARD)


@njit(**NOALIAS)
def _pair_contacts_cdt(S, T, ei, ej, was, out, dt, max_overlap, lo, hi):
    _pair_contacts(S, T, ei, ej, was, out, dt, max_overlap, lo, hi, ROLL_CDT)


@njit(**NOALIAS)
def _pair_contacts_epsd(S, T, ei, ej, was, out, dt, max_overlap, lo, hi):
    _pair_contacts(S, T, ei, ej, was, out, dt, max_overlap, lo, hi, ROLL_EPSD)


@njit(inline="always")
def pair_contacts(c, chunks, S, T, P, X, dt, max_overlap, fresh):
    """The contacts of chunk c of the spheres: the slots in reach (``pair_reach``), listed
    (``_pair_hits``) with their history (``_pair_history``; ``fresh``: from the book), and
    their contacts (``_pair_contacts`` with the pair table's law) in the contact scratch
    ``X = (reach, was, ends, now, last, res)``; returns the end of the list. ``ends`` and
    the lists go as their rows: LLVM must otherwise check at run time that the rows of one
    array do not overlap, and gives up (too many checks)."""
    pos, vel, _omg, rad = S[0], S[1], S[2], S[3]
    start, nbr, owner = P[0], P[1], P[4]
    reach, was, ends, now, _last, res = X
    n = start.shape[0] - 1
    a, b = c * n // chunks, (c + 1) * n // chunks
    pair_reach(pos, vel, rad, nbr, owner, reach, dt, start[a], start[b])
    head = _list_head(start[a], c)
    end = _pair_hits(P, X, start[a], start[b], head)
    _pair_history(P, X, head, end, T[5], fresh)
    o = (now[0], now[1], now[2], now[3], now[4], now[5], now[6], now[7], now[8], res[0],
         res[1], res[2], res[3], res[4], res[5], res[6], res[7], res[8], res[9])
    ei, ej = ends[0], ends[1]
    rolling = T[5]
    if rolling == ROLL_STANDARD:
        _pair_contacts_standard(S, T, ei, ej, was, o, dt, max_overlap, head, end)
    elif rolling == ROLL_CDT:
        _pair_contacts_cdt(S, T, ei, ej, was, o, dt, max_overlap, head, end)
    else:
        _pair_contacts_epsd(S, T, ei, ej, was, o, dt, max_overlap, head, end)
    return end


@njit(inline="always")
def add_contacts(c, chunks, P, X, end, flags, fo, to, top):
    """Add the forces of chunk c's contacts (listed up to ``end``) into ``fo`` and their
    torques into ``to``: each sphere i's own, and its partners j > i the opposite;
    ``top[c]`` receives the highest sphere index written. Sphere by sphere in index order,
    each one's in slot order, as one contact at a time would: the chunk's contacts are
    listed from its first slot (plus ``LIST_GAP`` per chunk) on, in slot order."""
    start = P[0]
    ends, now, res = X[2], X[3], X[5]
    n = start.shape[0] - 1
    high = c * n // chunks
    a = np.uint64(_list_head(start[c * n // chunks], c))  # the next contact in the list
    stop = np.uint64(end)
    one = np.uint64(1)
    while a < stop and flags[0] == OK:
        s = ends[0, a]
        i = np.uint64(s)
        f0 = f1 = f2 = t0 = t1 = t2 = 0.0
        while True:  # sphere i's contacts
            if res[TOO_DEEP, a] != 0.0:
                flags[0], flags[1] = DEEP_OVERLAP, s
                break
            p = ends[1, a]
            high = max(high, p)
            j = np.uint64(p)
            f0, f1, f2 = f0 + now[6, a], f1 + now[7, a], f2 + now[8, a]
            t0 = t0 + res[ARM_I, a] + res[ROLL_I, a]
            t1 = t1 + res[ARM_I + 1, a] + res[ROLL_I + 1, a]
            t2 = t2 + res[ARM_I + 2, a] + res[ROLL_I + 2, a]
            fo[j, 0] -= now[6, a]
            fo[j, 1] -= now[7, a]
            fo[j, 2] -= now[8, a]
            to[j, 0] += res[TORQUE_J, a]
            to[j, 1] += res[TORQUE_J + 1, a]
            to[j, 2] += res[TORQUE_J + 2, a]
            a += one
            if a == stop or ends[0, a] != s:
                break
        fo[i, 0] += f0
        fo[i, 1] += f1
        fo[i, 2] += f2
        to[i, 0] += t0
        to[i, 1] += t1
        to[i, 2] += t2
    top[c] = high  # once: the chunks' entries share a cache line


@njit(**NO_REFCOUNT)
def pair_chunk(c, S, T, P, X, dt, force, torque, max_overlap, flags, B, fresh):
    """Chunk c of ``particle_forces``: its contacts found and added up. Compiled once for
    the serial and the parallel kernel, and without numba's reference counting (see
    ``demcal.engine.jit``): inlined, its tuples of arrays cost an atomic increment and
    decrement per array per chunk and step, which two threads fight over."""
    bf, bt, top = B
    fo = force if c == 0 else bf[c - 1]
    to = torque if c == 0 else bt[c - 1]
    end = pair_contacts(c, FORCE_CHUNKS, S, T, P, X, dt, max_overlap, fresh)
    add_contacts(c, FORCE_CHUNKS, P, X, end, flags, fo, to, top)


@njit(**NO_REFCOUNT)
def particle_forces(S, T, P, X, dt, force, torque, max_overlap, flags, B, fresh):
    """Add particle-particle contact forces and torques, updating the pair book ``P`` and
    the contact scratch ``X`` (the histories in its list ``now``; ``fresh``: the last ones
    are in the book, not in the list ``last``).

    The spheres are cut into ``FORCE_CHUNKS`` fixed chunks (run in parallel by
    ``pair_chunks_parallel``), each finding its contacts (``pair_contacts``) and adding
    them up (``add_contacts``): chunk 0 into ``force`` and ``torque``, chunk c > 0 into its
    own buffers of ``B = (bf, bt, top)`` (c - 1; zero on entry, left zero), added in
    chunk order over the spheres it wrote (``top[c]``: the highest) at the end; ``X`` is
    the contact scratch (``contact_scratch``). The bits depend on the chunk count only:
    serial and parallel, any threads, give the same result.
    """
    for c in range(FORCE_CHUNKS):
        pair_chunk(c, S, T, P, X, dt, force, torque, max_overlap, flags, B, fresh)
    _sum_chunks(force, torque, B, 0, force.shape[0])


@njit(parallel=True)
def pair_chunks_parallel(S, T, P, X, dt, force, torque, max_overlap, flags, B, fresh):
    """The chunks of ``particle_forces`` on parallel threads; ``finish_forces_parallel``
    adds up their buffers."""
    for c in numba.prange(FORCE_CHUNKS):
        pair_chunk(c, S, T, P, X, dt, force, torque, max_overlap, flags, B, fresh)


@njit
def contact_scratch(n, slots):
    """The contact scratch ``X`` of ``particle_forces`` for n spheres and a pair book of
    ``slots`` slots: per slot whether in reach; for the list of those, whether each
    touched, its spheres, slot and place in the last list, its history in this step's list
    and the last step's (``HIST`` rows each; they swap at every step) and its contact's
    other results (``RESULTS`` rows); the lists with ``LIST_ROOM`` places more."""
    m = slots + LIST_ROOM
    return (np.zeros(slots, np.bool_), np.zeros(m, np.bool_), np.zeros((4, m), np.int32),
            np.zeros((HIST, m)), np.zeros((HIST, m)), np.zeros((RESULTS, m)))


@njit(inline="always")
def _sum_chunks(force, torque, B, lo, hi):
    """Add the shares of chunks 1.. of spheres lo:hi, each sphere's in chunk order, leaving
    them zero."""
    bf, bt, top = B
    n = force.shape[0]
    for c in range(1, FORCE_CHUNKS):
        first = np.uint64(max(lo, c * n // FORCE_CHUNKS))
        for k in range(max(min(hi, top[c] + 1) - np.int64(first), 0)):
            i = first + np.uint64(k)
            for d in range(3):
                force[i, d] += bf[c - 1, i, d]
                torque[i, d] += bt[c - 1, i, d]
                bf[c - 1, i, d] = 0.0
                bt[c - 1, i, d] = 0.0


# ---------------------------------------------------------------- walls

@njit(inline="always")
def _closest_on_segment(px, py, pz, ax, ay, az, bx, by, bz):
    ex, ey, ez = bx - ax, by - ay, bz - az
    t = ((px - ax) * ex + (py - ay) * ey + (pz - az) * ez) / (ex * ex + ey * ey + ez * ez)
    t = min(max(t, 0.0), 1.0)
    return ax + t * ex, ay + t * ey, az + t * ez


@njit(inline="always")
def closest_point(kind, g, w, px, py, pz):
    """Closest point of wall element ``g[w]`` (of ``kind``) to p, and whether it lies on a
    face (not an edge or vertex).

    For a PLANE the "closest point" is the foot of the perpendicular; the caller measures
    the signed height so that a half-space pushes particles out from behind as well.
    """
    if kind == PLANE:
        h = _height(g, w, 3, px, py, pz)
        return px - h * g[w, 3], py - h * g[w, 4], pz - h * g[w, 5], True
    if kind == PLATE:
        rx, ry, rz = px - g[w, 0], py - g[w, 1], pz - g[w, 2]
        vx, vy, vz = _cross(g[w, 3], g[w, 4], g[w, 5], g[w, 6], g[w, 7], g[w, 8])
        u = rx * g[w, 6] + ry * g[w, 7] + rz * g[w, 8]
        v = rx * vx + ry * vy + rz * vz
        uc, vc = min(max(u, -g[w, 9]), g[w, 9]), min(max(v, -g[w, 10]), g[w, 10])
        face = uc == u and vc == v
        return (g[w, 0] + uc * g[w, 6] + vc * vx, g[w, 1] + uc * g[w, 7] + vc * vy,
                g[w, 2] + uc * g[w, 8] + vc * vz, face)
    if kind == CYLINDER:
        rx, ry, rz = px - g[w, 0], py - g[w, 1], pz - g[w, 2]
        t = rx * g[w, 3] + ry * g[w, 4] + rz * g[w, 5]
        qx, qy, qz = rx - t * g[w, 3], ry - t * g[w, 4], rz - t * g[w, 5]
        q = _sqrt(qx * qx + qy * qy + qz * qz)
        if q == 0.0:  # on the axis: every direction is as close; take one normal to it
            ax = 1.0 if abs(g[w, 3]) < 0.9 else 0.0
            qx, qy, qz = _cross(g[w, 3], g[w, 4], g[w, 5], ax, 1.0 - ax, 0.0)
            q = _sqrt(qx * qx + qy * qy + qz * qz)
        tc = min(max(t, 0.0), g[w, 7])
        s = g[w, 6] / q
        return (g[w, 0] + tc * g[w, 3] + s * qx, g[w, 1] + tc * g[w, 4] + s * qy,
                g[w, 2] + tc * g[w, 5] + s * qz, tc == t)
    return _closest_on_triangle(g, w, px, py, pz)


@njit(inline="always")
def _closest_on_triangle(g, w, px, py, pz):
    """Ericson, Real-Time Collision Detection (2005) 5.1.5, by Voronoi regions."""
    ax, ay, az = g[w, 0], g[w, 1], g[w, 2]
    bx, by, bz = g[w, 3], g[w, 4], g[w, 5]
    cx, cy, cz = g[w, 6], g[w, 7], g[w, 8]
    abx, aby, abz = bx - ax, by - ay, bz - az
    acx, acy, acz = cx - ax, cy - ay, cz - az
    apx, apy, apz = px - ax, py - ay, pz - az
    d1 = abx * apx + aby * apy + abz * apz
    d2 = acx * apx + acy * apy + acz * apz
    if d1 <= 0.0 and d2 <= 0.0:
        return ax, ay, az, False
    bpx, bpy, bpz = px - bx, py - by, pz - bz
    d3 = abx * bpx + aby * bpy + abz * bpz
    d4 = acx * bpx + acy * bpy + acz * bpz
    if d3 >= 0.0 and d4 <= d3:
        return bx, by, bz, False
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        x, y, z = _closest_on_segment(px, py, pz, ax, ay, az, bx, by, bz)
        return x, y, z, False
    cpx, cpy, cpz = px - cx, py - cy, pz - cz
    d5 = abx * cpx + aby * cpy + abz * cpz
    d6 = acx * cpx + acy * cpy + acz * cpz
    if d6 >= 0.0 and d5 <= d6:
        return cx, cy, cz, False
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        x, y, z = _closest_on_segment(px, py, pz, ax, ay, az, cx, cy, cz)
        return x, y, z, False
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        x, y, z = _closest_on_segment(px, py, pz, bx, by, bz, cx, cy, cz)
        return x, y, z, False
    denom = 1.0 / (va + vb + vc)  # barycentric weights of b and c
    wb, wc = vb * denom, vc * denom
    return (ax + abx * wb + acx * wc, ay + aby * wb + acy * wc, az + abz * wb + acz * wc, True)


@njit(inline="always")
def _wall_gap(kind, g, w, px, py, pz):
    """(distance or signed height from p to the element, closest point, on a face)."""
    cx, cy, cz, face = closest_point(kind, g, w, px, py, pz)
    if kind == PLANE:
        h = _height(g, w, 3, px, py, pz)
    else:
        h = _sqrt((px - cx) ** 2 + (py - cy) ** 2 + (pz - cz) ** 2)
    return h, cx, cy, cz, face


@njit
def wall_book(n, slots):
    """An empty wall book for n spheres with room for ``slots`` sphere-element pairs (see
    ``build_wall_book``)."""
    return (np.full(n, -1, np.int64), np.full(n, -1, np.int64), np.zeros(n + 1, np.int64),
            np.zeros(slots, np.int64), np.zeros((HIST, slots)), np.zeros(slots, np.bool_),
            np.zeros(slots, np.int64))


@njit
def build_wall_book(pos, rad, body, W, skin, max_candidates, old, new, ref_pos, wall_shift,
                    flags):
    """The wall book: per sphere, the wall elements within its radius plus ``skin``, in
    element order, a Verlet list valid while particles and walls together move less than
    ``skin / 2``. ``new = (near, where, start, elem, hist, touch, place)``: the spheres
    that have any (``near``, -1 ends it; ``where[i]``: sphere i's place in it, or -1), near
    sphere s's pairs in the slots ``start[s]:start[s + 1]`` with their element, their
    ``HIST`` history numbers and whether they touch (kept from the ``old`` book, its
    histories written by ``keep_wall_history``, for the pairs that touched) and, from the
    first step on, their place in the wall list. Returns the book (larger than ``new``
    when it was full; ``new`` itself, half written, after an error in ``flags``). Records
    the positions of this build in ``ref_pos`` (for the neighbour list too).

    Each element's bounding box is found first, so the spheres outside it (most, for a
    mesh) skip the closest-point search."""
    kind, geom = W[0], W[1]  # unpacked once: each use of W[k] in a loop costs reference counts
    box = np.empty((kind.shape[0], 6))
    for w in range(kind.shape[0]):
        box[w, 0], box[w, 1], box[w, 2], box[w, 3], box[w, 4], box[w, 5] = _bounding_box(
            kind[w], geom, w)
    k = _fill_wall_book(pos, rad, body, kind, geom, box, skin, max_candidates, new, ref_pos,
                        flags)
    if flags[0] != OK:
        return new
    if k > new[3].shape[0]:  # full: a larger book, filled again
        size = k + k // 4 + 64
        new = (new[0], new[1], new[2], np.empty(size, np.int64), np.empty((HIST, size)),
               np.empty(size, np.bool_), np.zeros(size, np.int64))
        _fill_wall_book(pos, rad, body, kind, geom, box, skin, max_candidates, new, ref_pos,
                        flags)
    near, where, start, elem, hist, touch, place = new
    m = _near_count(near)
    _o_near, o_where, o_start, o_elem, o_hist, o_touch = old[:6]
    for s in range(m):
        was = o_where[near[s]]
        for q in range(start[s], start[s + 1]):
            touch[q] = False
            if was < 0:
                continue
            for p in range(o_start[was], o_start[was + 1]):
                if o_elem[p] == elem[q]:
                    if o_touch[p]:
                        touch[q] = True
                        for d in range(HIST):
                            hist[d, q] = o_hist[d, p]
                    break
    wall_shift[:] = 0.0
    return near, where, start, elem, hist, touch, place


@njit
def keep_wall_history(V, WX):
    """Write the histories of the wall contacts listed at the last step (the wall list's
    last rows) into the wall book's slots: before a rebuild carries them, and for
    observers."""
    near, _where, start, _elem, hist, touch, place = V
    last = WX[2]
    for q in range(start[_near_count(near)]):
        if touch[q]:
            p = place[q]
            for d in range(6):
                hist[d, q] = last[W_SHEAR + d, p]
            for d in range(3):
                hist[6 + d, q] = last[W_FORCE + d, p]


@njit
def _fill_wall_book(pos, rad, body, kind, geom, box, skin, max_candidates, book, ref_pos,
                    flags):
    """Write the spheres near walls and their candidate elements of ``build_wall_book`` into
    ``book`` as far as it has room (``box``: the elements' bounding boxes); returns how many
    pairs there are.
    (Growing the arrays inside the loop would make numba count references at every array
    access in it.)"""
    near, where, start, elem = book[0], book[1], book[2], book[3]
    n = pos.shape[0]
    room = elem.shape[0]
    m = k = 0
    for i in range(n):
        where[i] = -1
        if body[i] == REMOVED:
            continue
        for d in range(3):
            ref_pos[i, d] = pos[i, d]
        first = k
        px, py, pz = pos[i, 0], pos[i, 1], pos[i, 2]
        far = rad[i] + skin
        for w in range(kind.shape[0]):
            # the squared distance from the sphere's centre to the element's box, a lower
            # bound of the distance to the element (0 inside the box, and for a plane)
            ex = max(box[w, 0] - px, px - box[w, 3], 0.0)
            ey = max(box[w, 1] - py, py - box[w, 4], 0.0)
            ez = max(box[w, 2] - pz, pz - box[w, 5], 0.0)
            if ex * ex + ey * ey + ez * ez > (far + 1e-9 * far) ** 2:  # a margin: the exact
                continue  # test decides the cases near it
            if _wall_gap(kind[w], geom, w, px, py, pz)[0] < far:
                if k < room:
                    elem[k] = w
                k += 1
        if k - first > max_candidates:
            flags[0], flags[1] = WALL_OVERFLOW, i
            return k
        if k > first:
            near[m], start[m], where[i] = i, first, m
            m += 1
    near[m:] = -1
    start[m] = k
    return k


@njit(inline="always")
def _bounding_box(kind, g, w):
    """Lower and upper corners of a box holding wall element w (everything for a plane)."""
    if kind == PLANE:
        return -np.inf, -np.inf, -np.inf, np.inf, np.inf, np.inf
    if kind == PLATE:
        vx, vy, vz = _cross(g[w, 3], g[w, 4], g[w, 5], g[w, 6], g[w, 7], g[w, 8])
        ax = abs(g[w, 6]) * g[w, 9] + abs(vx) * g[w, 10]
        ay = abs(g[w, 7]) * g[w, 9] + abs(vy) * g[w, 10]
        az = abs(g[w, 8]) * g[w, 9] + abs(vz) * g[w, 10]
        return g[w, 0] - ax, g[w, 1] - ay, g[w, 2] - az, g[w, 0] + ax, g[w, 1] + ay, g[w, 2] + az
    if kind == CYLINDER:  # the boxes of its two end circles' spheres
        r, t = g[w, 6], g[w, 7]
        x1, y1, z1 = g[w, 0] + t * g[w, 3], g[w, 1] + t * g[w, 4], g[w, 2] + t * g[w, 5]
        return (min(g[w, 0], x1) - r, min(g[w, 1], y1) - r, min(g[w, 2], z1) - r,
                max(g[w, 0], x1) + r, max(g[w, 1], y1) + r, max(g[w, 2], z1) + r)
    return (min(g[w, 0], g[w, 3], g[w, 6]), min(g[w, 1], g[w, 4], g[w, 7]),
            min(g[w, 2], g[w, 5], g[w, 8]), max(g[w, 0], g[w, 3], g[w, 6]),
            max(g[w, 1], g[w, 4], g[w, 7]), max(g[w, 2], g[w, 5], g[w, 8]))


@njit
def wall_list(slots):
    """The wall contacts' list of ``wall_forces`` for a wall book of ``slots`` slots: per
    contact its sphere, slot and element (3 rows) and its ``W_ROWS`` numbers, this step's
    and the last step's (they swap at every step); ``LIST_ROOM`` places more than slots."""
    m = slots + LIST_ROOM
    return (np.zeros((3, m), np.int64), np.zeros((W_ROWS, m)), np.zeros((W_ROWS, m)))


@njit(**NO_REFCOUNT)
def wall_chunk(c, S, T, W, V, dt, WB, WX, force, torque, max_overlap, fresh):
    """The spheres near walls of chunk c of the spheres: their wall contacts listed
    (``_wall_hits``), computed (``_wall_contacts`` with the pair table's law) and added up
    (``_wall_sums``), in the wall list ``WX`` from the chunk's first slot (plus ``LIST_GAP``
    per chunk) on. Compiled once, without reference counting, as ``pair_chunk``."""
    scratch, parts, errors = WB[0], WB[1], WB[2]
    ends, rows, last = WX
    near, start = V[0], V[2]
    m = _near_count(near)
    n = S[0].shape[0]
    a = _near_from(near, m, c * n // FORCE_CHUNKS)
    b = _near_from(near, m, (c + 1) * n // FORCE_CHUNKS)
    lo = _list_head(start[a], c)
    hi = _wall_hits(S, W, V, dt, a, b, lo, scratch[c], ends, rows, last, fresh, max_overlap,
                    errors[c])
    r = (rows[0], rows[1], rows[2], rows[3], rows[4], rows[5], rows[6], rows[7], rows[8],
         rows[9], rows[10], rows[11], rows[12], rows[13], rows[14], rows[15], rows[16])
    rolling = T[5]
    if rolling == ROLL_STANDARD:
        _wall_contacts_standard(S, T, W, ends[0], ends[2], r, dt, lo, hi)
    elif rolling == ROLL_CDT:
        _wall_contacts_cdt(S, T, W, ends[0], ends[2], r, dt, lo, hi)
    else:
        _wall_contacts_epsd(S, T, W, ends[0], ends[2], r, dt, lo, hi)
    _wall_sums(W, ends, rows, lo, hi, force, torque, parts[c])


@njit(**NOALIAS)  # compiled on its own: inlined in two wall kernels it cost 36 s of JIT
def _wall_hits(S, W, V, dt, a, b, head, scratch, ends, rows, last, fresh, max_overlap, error):
    """List the wall contacts of the near spheres a:b (the wall book ``V``) from place
    ``head`` on: per sphere, the elements in reach this step (as the pair passes decide it),
    each once (see ``_shadowed``), with the geometry and history ``_wall_contacts`` needs
    (from the last step's rows ``last``, or from the book when it is ``fresh``); ``touch``
    becomes whether listed and ``place`` the place in the list. Returns the end of the
    list; ``error`` receives the first error (code, sphere), which ends the list.

    A mesh is one ``group``: a sphere touching a face of it ignores its edge and vertex
    contacts there (they are the same contact seen from the neighbouring triangle), and
    coincident edge contacts count once. A sphere's contacts are listed as found; only a
    sphere with an edge or vertex contact has them sifted again (``_sift_wall_hits``).
    """
    pos, vel, rad = S[0], S[1], S[3]
    kind, geom, wvel, _wtype, _group = W
    near, _where, start, elem, hist, touch, place = V
    error[0] = OK
    one = np.uint64(1)  # unsigned indices (module docstring); uint64 + int64 is a float
    k = np.uint64(head)
    for t in range(b - a):
        s = np.uint64(a) + np.uint64(t)
        i = np.uint64(near[s])
        m = 0
        first = k
        edges = False
        q0 = np.uint64(start[s])
        for u in range(start[s + one] - start[s]):
            q = q0 + np.uint64(u)
            was = touch[q]
            touch[q] = False
            w = np.uint64(elem[q])
            far = rad[i] + 0.5 * _speed_bound(vel, wvel, i, w) * dt
            if kind[w] == PLANE:  # the common case, on its own: 40 % less time for a box
                h = _height(geom, w, 3, pos[i, 0], pos[i, 1], pos[i, 2])
                if h >= far:
                    continue
                nx, ny, nz = -geom[w, 3], -geom[w, 4], -geom[w, 5]
                cx, cy, cz = pos[i, 0] + h * nx, pos[i, 1] + h * ny, pos[i, 2] + h * nz
                face = True
            elif kind[w] == TRIANGLE and _on_face(geom, w, pos, i):
                # over the face: its plane is the closest point's (no search, no division)
                d = _height(geom, w, 9, pos[i, 0], pos[i, 1], pos[i, 2])
                h = abs(d)
                if h >= far:
                    continue
                up = 1.0 if d > 0.0 else -1.0  # the sphere's side
                nx, ny, nz = -up * geom[w, 9], -up * geom[w, 10], -up * geom[w, 11]
                cx, cy, cz = pos[i, 0] + h * nx, pos[i, 1] + h * ny, pos[i, 2] + h * nz
                face = True
            else:
                if kind[w] == TRIANGLE and _beyond_plane(geom, w, pos, i, far):
                    continue
                h, cx, cy, cz, face = _wall_gap(kind[w], geom, w, pos[i, 0], pos[i, 1], pos[i, 2])
                if h >= far:
                    continue
                nx, ny, nz = _wall_normal(kind, geom, w, pos, i, cx, cy, cz, h)
            vn = ((vel[i, 0] - wvel[w, 0]) * nx + (vel[i, 1] - wvel[w, 1]) * ny
                  + (vel[i, 2] - wvel[w, 2]) * nz)
            if not h < rad[i] + 0.5 * abs(vn) * dt:  # in reach this step (see the pair passes)
                continue
            delta = rad[i] - h
            if face and delta > max_overlap * rad[i]:
                error[0], error[1] = DEEP_OVERLAP, i
                return np.int64(k)
            scratch[m, 0], scratch[m, 1], scratch[m, 2], scratch[m, 3] = w, cx, cy, cz
            scratch[m, 4], scratch[m, 5] = h, 1.0 if face else 0.0
            m += 1
            edges = edges or not face
            ends[0, k], ends[1, k], ends[2, k] = i, q, w
            rows[W_DELTA, k] = delta
            rows[W_NORMAL, k], rows[W_NORMAL + 1, k], rows[W_NORMAL + 2, k] = nx, ny, nz
            # its history from the last step, if it touched then
            if not was:
                for d in range(6):
                    rows[W_SHEAR + d, k] = 0.0
                rows[W_FN, k] = 0.0
            elif fresh:
                for d in range(6):
                    rows[W_SHEAR + d, k] = hist[d, q]
                rows[W_FN, k] = -(hist[6, q] * nx + hist[7, q] * ny + hist[8, q] * nz)
            else:
                p = np.uint64(place[q])
                for d in range(6):
                    rows[W_SHEAR + d, k] = last[W_SHEAR + d, p]
                rows[W_FN, k] = -(last[W_FORCE, p] * nx + last[W_FORCE + 1, p] * ny
                                  + last[W_FORCE + 2, p] * nz)
            touch[q], place[q] = True, k
            k += one
        if edges:
            k = _sift_wall_hits(W, V, scratch, m, first, ends, rows, rad[i] * max_overlap,
                                error)
            if error[0] != OK:
                return np.int64(k)
    return np.int64(k)


@njit(inline="always")
def _sift_wall_hits(W, V, scratch, m, first, ends, rows, deepest, error):
    """Drop from one sphere's m wall contacts, listed from ``first`` on (``scratch`` holding
    their element, closest point, distance and whether on a face), the edge and vertex
    contacts ``_shadowed`` names, closing the gaps; returns the new end of the list. An
    overlap kept above ``deepest`` is an error (its place is returned)."""
    group, touch, place = W[4], V[5], V[6]
    k = first
    for e in range(m):
        a = first + np.uint64(e)
        if scratch[e, 5] == 0.0:
            if _shadowed(scratch, e, m, group):
                touch[ends[1, a]] = False
                continue
            if rows[W_DELTA, a] > deepest:
                error[0], error[1] = DEEP_OVERLAP, ends[0, a]
                return k
        if k < a:
            for d in range(3):
                ends[d, k] = ends[d, a]
            for d in range(W_FN + 1):
                rows[d, k] = rows[d, a]
            place[ends[1, k]] = k
        k += np.uint64(1)
    return k


@njit(forceinline=True)
def _wall_contacts(S, T, W, ei, ew, r, dt, lo, hi, law):
    """The contact of each wall contact listed at k (lo <= k < hi) by ``_wall_hits``
    (sphere ``ei[k]``, element ``ew[k]``): its new history, force and torque on the sphere,
    in its rows ``r`` (a tuple of the wall list's rows). Vectorised, as
    ``_pair_contacts``; the same bits as one contact at a time."""
    vel, omg, wvel = S[1].reshape(-1), S[2].reshape(-1), W[2].reshape(-1)  # flat (``_xyz``)
    rad, mass, mtype, wtype = S[3], S[4], S[5], W[3]
    e_star, g_star, beta, mu_s, mu_r, types = _flat_tables(T)
    eta_r = T[6]
    first = np.uint64(lo)
    for k in range(hi - lo):
        a = first + np.uint64(k)
        i, w = np.uint64(ei[a]), np.uint64(ew[a])
        delta, nx, ny, nz = r[W_DELTA][a], r[W_NORMAL][a], r[W_NORMAL + 1][a], r[W_NORMAL + 2][a]
        r_ci = rad[i] - delta
        oxi, oyi, ozi = _xyz(omg, i)
        a0, a1, a2 = _cross(oxi, oyi, ozi, nx, ny, nz)
        vx, vy, vz = _xyz(vel, i)
        wx, wy, wz = _xyz(wvel, w)
        t = np.uint64(mtype[i]) * types + np.uint64(wtype[w])
        mi, ri = mass[i], rad[i]
        f = contact(delta, nx, ny, nz, vx + r_ci * a0 - wx, vy + r_ci * a1 - wy,
                    vz + r_ci * a2 - wz, oxi, oyi, ozi, 0.0, 0.0, 0.0, r_ci, 0.0, ri, mi,
                    1.4 * mi * ri ** 2, e_star[t], g_star[t], beta[t], mu_s[t], mu_r[t], law,
                    eta_r, dt, r[W_SHEAR][a], r[W_SHEAR + 1][a], r[W_SHEAR + 2][a],
                    r[W_ROLL][a], r[W_ROLL + 1][a], r[W_ROLL + 2][a], r[W_FN][a])
        r[W_SHEAR][a], r[W_SHEAR + 1][a], r[W_SHEAR + 2][a] = f[9], f[10], f[11]
        if law == ROLL_EPSD:
            r[W_ROLL][a], r[W_ROLL + 1][a], r[W_ROLL + 2][a] = f[12], f[13], f[14]
        r[W_FORCE][a], r[W_FORCE + 1][a], r[W_FORCE + 2][a] = f[0], f[1], f[2]
        c0, c1, c2 = _cross(nx, ny, nz, f[15], f[16], f[17])
        r[W_TORQUE][a] = r_ci * c0 + f[3]
        r[W_TORQUE + 1][a] = r_ci * c1 + f[4]
        r[W_TORQUE + 2][a] = r_ci * c2 + f[5]


@njit(**NOALIAS)
def _wall_contacts_standard(S, T, W, ei, ew, r, dt, lo, hi):
    _wall_contacts(S, T, W, ei, ew, r, dt, lo, hi, ROLL_STANDARD)


@njit(**NOALIAS)
def _wall_contacts_cdt(S, T, W, ei, ew, r, dt, lo, hi):
    _wall_contacts(S, T, W, ei, ew, r, dt, lo, hi, ROLL_CDT)


@njit(**NOALIAS)
def _wall_contacts_epsd(S, T, W, ei, ew, r, dt, lo, hi):
    _wall_contacts(S, T, W, ei, ew, r, dt, lo, hi, ROLL_EPSD)


@njit(inline="always")
def _wall_sums(W, ends, rows, lo, hi, force, torque, wall_load):
    """Add the forces and torques of the listed wall contacts lo:hi to their spheres, in list
    order, and their forces on the walls into ``wall_load[group]`` (zeroed first)."""
    group = W[4]
    wall_load[:, :] = 0.0
    first = np.uint64(lo)
    for k in range(hi - lo):
        a = first + np.uint64(k)
        i, w = np.uint64(ends[0, a]), np.uint64(ends[2, a])
        gr = np.uint64(group[w])
        for d in range(3):
            torque[i, d] += rows[W_TORQUE + d, a]
        for d in range(3):
            force[i, d] += rows[W_FORCE + d, a]
            wall_load[gr, d] -= rows[W_FORCE + d, a]


@njit(**NO_REFCOUNT)
def wall_forces(S, T, W, V, dt, WB, WX, force, torque, max_overlap, flags, fresh):
    """Add the forces of the wall elements on the spheres near them (``wall_chunk``; the
    wall book ``V``, see ``build_wall_book``), in ``FORCE_CHUNKS`` fixed chunks, those of
    the spheres (run in parallel by ``finish_forces_parallel``), each with its part
    ``WB = (scratch, parts, errors, load)``: their loads are summed into ``load`` (the
    force on each wall) in chunk order, and the first chunk's error is raised. ``WX``: the
    wall list (``wall_list``; ``fresh``: the last histories are in the book, not in its
    last rows). The same bits on any thread count."""
    for c in range(FORCE_CHUNKS):
        wall_chunk(c, S, T, W, V, dt, WB, WX, force, torque, max_overlap, fresh)
    _merge_wall_chunks(WB, flags)


@njit(parallel=True)
def finish_forces_parallel(S, T, W, V, dt, WB, WX, force, torque, max_overlap, flags, fresh,
                           B, walls, D, then):
    """In one parallel region, per chunk of spheres: the pair chunks' buffers ``B`` added
    (the end of ``particle_forces``), then, if ``walls``, the chunk's wall forces
    (``wall_forces``); a sphere's forces are written by its chunk only, in the serial
    kernels' order. ``then``: the chunk's spheres, their forces complete, go on to the next
    step's ``drift`` (``D``, see ``_drift``; not a chunk whose walls raised an error): one
    parallel region less per step. Returns ``drift``'s count of failed spheres."""
    bad = 0
    for c in numba.prange(FORCE_CHUNKS):
        bad += finish_chunk(c, S, T, W, V, dt, WB, WX, force, torque, max_overlap, fresh, B,
                            walls, D, then)
    if walls:
        _merge_wall_chunks(WB, flags)
    return bad


@njit(**NO_REFCOUNT)
def finish_chunk(c, S, T, W, V, dt, WB, WX, force, torque, max_overlap, fresh, B, walls, D,
                 then):
    """Chunk c of ``finish_forces_parallel`` (without reference counting, as
    ``pair_chunk``); returns ``drift``'s count."""
    n = force.shape[0]
    a, b = c * n // FORCE_CHUNKS, (c + 1) * n // FORCE_CHUNKS
    _sum_chunks(force, torque, B, a, b)
    if walls:
        wall_chunk(c, S, T, W, V, dt, WB, WX, force, torque, max_overlap, fresh)
    if then and (not walls or WB[2][c, 0] == OK):
        return _drift(D, dt, True, a, b)
    return 0


@njit(inline="always")
def _near_from(near, m, i):
    """The first place in the near list (of m spheres, in index order) of a sphere >= i."""
    lo, hi = 0, m
    while lo < hi:
        mid = (lo + hi) // 2
        if near[mid] < i:
            lo = mid + 1
        else:
            hi = mid
    return lo


@njit(inline="always")
def _near_count(near):
    """How many spheres the list ``near`` holds (its entries are >= 0 up to the first -1)."""
    lo, hi = 0, near.shape[0]
    while lo < hi:
        mid = (lo + hi) // 2
        if near[mid] >= 0:
            lo = mid + 1
        else:
            hi = mid
    return lo


@njit(inline="always")
def _merge_wall_chunks(WB, flags):
    _scratch, parts, errors, load = WB
    load[:, :] = 0.0
    for c in range(FORCE_CHUNKS):
        for g in range(load.shape[0]):
            for k in range(3):
                load[g, k] += parts[c, g, k]
    for c in range(FORCE_CHUNKS):
        if errors[c, 0] != OK:
            flags[0], flags[1] = errors[c, 0], errors[c, 1]
            return


@njit(inline="always")
def _wall_normal(kind, geom, w, pos, i, cx, cy, cz, h):
    """Unit normal from sphere i towards its closest point (cx, cy, cz) on element w."""
    if kind[w] == PLANE:
        return -geom[w, 3], -geom[w, 4], -geom[w, 5]
    return (cx - pos[i, 0]) / h, (cy - pos[i, 1]) / h, (cz - pos[i, 2]) / h


@njit(inline="always")
def _height(g, w, col, px, py, pz):
    """Signed height of p above the plane of element w: through its point ``g[w, 0:3]``,
    with the unit normal in columns ``col:col + 3`` (3 for a plane, 9 for a triangle)."""
    return ((px - g[w, 0]) * g[w, col] + (py - g[w, 1]) * g[w, col + 1]
            + (pz - g[w, 2]) * g[w, col + 2])


@njit(inline="always")
def _beyond_plane(geom, w, pos, i, far):
    """Whether sphere i's centre is ``far`` or farther from triangle w's plane, and so from
    the triangle: most far candidates then skip the closest-point search. With a margin
    above rounding, so that it decides as the exact distance would."""
    return abs(_height(geom, w, 9, pos[i, 0], pos[i, 1], pos[i, 2])) >= far * (1.0 + 1e-9)


@njit(inline="always")
def _on_face(geom, w, pos, i):
    """Whether sphere i's centre projects strictly inside triangle w (on the inner side of
    its three edges), where the closest point is the projection; never for a degenerate
    face (its edge normals are 0). Branch-free: the common case of a sphere on a mesh."""
    px, py, pz = pos[i, 0], pos[i, 1], pos[i, 2]
    inside = True
    for e in range(3):  # edge e from vertex e, with its normal in columns 12 + 3 e
        v, m = 3 * e, 12 + 3 * e
        inside &= ((px - geom[w, v]) * geom[w, m] + (py - geom[w, v + 1]) * geom[w, m + 1]
                   + (pz - geom[w, v + 2]) * geom[w, m + 2]) > 0.0
    return inside


@njit(inline="always")
def _speed_bound(vel, wvel, i, w):
    """An upper bound of the sphere's speed relative to wall element w (the sum of the
    components' magnitudes): skips the normal of far elements."""
    return (abs(vel[i, 0] - wvel[w, 0]) + abs(vel[i, 1] - wvel[w, 1])
            + abs(vel[i, 2] - wvel[w, 2]))


@njit(inline="always")
def _shadowed(scratch, a, m, group):
    """Whether the edge/vertex contact a repeats a face contact of the same group, or an
    earlier edge contact at the same point."""
    ga = group[int(scratch[a, 0])]
    for b in range(m):
        if b == a or group[int(scratch[b, 0])] != ga:
            continue
        if scratch[b, 5] == 1.0:
            return True
        if b < a:
            d2 = ((scratch[a, 1] - scratch[b, 1]) ** 2 + (scratch[a, 2] - scratch[b, 2]) ** 2
                  + (scratch[a, 3] - scratch[b, 3]) ** 2)
            if d2 <= 1e-18 + 1e-12 * scratch[a, 4] ** 2:
                return True
    return False


@njit(inline="always")
def _move_walls(W, dt, wall_shift):
    kind, geom, wvel = W[0], W[1], W[2]
    for w in range(kind.shape[0]):
        points = 3 if kind[w] == TRIANGLE else 1
        for p in range(points):
            for k in range(3):
                geom[w, 3 * p + k] += dt * wvel[w, k]
        wall_shift[w] += dt * _sqrt(wvel[w, 0] ** 2 + wvel[w, 1] ** 2 + wvel[w, 2] ** 2)


# ---------------------------------------------------------------- clumps

@njit(inline="always")
def _rotate(q, x, y, z):
    """Rotate (x, y, z) by the unit quaternion q = (w, i, j, k)."""
    w, a, b, c = q[0], q[1], q[2], q[3]
    tx, ty, tz = 2.0 * (b * z - c * y), 2.0 * (c * x - a * z), 2.0 * (a * y - b * x)
    return (x + w * tx + b * tz - c * ty, y + w * ty + c * tx - a * tz,
            z + w * tz + a * ty - b * tx)


@njit(inline="always")
def _spin(q, inertia, lx, ly, lz):
    """World angular velocity R I^-1 R^T L of a body with principal ``inertia``."""
    qc = (q[0], -q[1], -q[2], -q[3])
    bx, by, bz = _rotate(qc, lx, ly, lz)
    return _rotate(q, bx / inertia[0], by / inertia[1], bz / inertia[2])


@njit(inline="always")
def _turn(q, wx, wy, wz, t, out):
    """out = exp(w t / 2) q, normalised: q turned by the rotation vector w t."""
    ang = _sqrt(wx * wx + wy * wy + wz * wz) * t
    if ang == 0.0:
        out[:] = q
        return
    s = math.sin(0.5 * ang) / (ang / t)
    c = math.cos(0.5 * ang)
    rw, rx, ry, rz = c, s * wx, s * wy, s * wz
    out[0] = rw * q[0] - rx * q[1] - ry * q[2] - rz * q[3]
    out[1] = rw * q[1] + rx * q[0] + ry * q[3] - rz * q[2]
    out[2] = rw * q[2] - rx * q[3] + ry * q[0] + rz * q[1]
    out[3] = rw * q[3] + rx * q[2] - ry * q[1] + rz * q[0]
    norm = _sqrt(out[0] ** 2 + out[1] ** 2 + out[2] ** 2 + out[3] ** 2)
    for k in range(4):
        out[k] /= norm


@njit(inline="always")
def _drift_clumps(C, dt, half, qtmp):
    """Half kick with the last forces, move, and turn by the midpoint spin (L is constant
    between kicks, so the turn is second order in dt)."""
    cpos, cvel, cmom, cquat, cmass, cinertia, cforce, ctorque, _offset = C
    for c in range(cpos.shape[0]):
        for k in range(3):
            cvel[c, k] += half * cforce[c, k] / cmass[c]
            cmom[c, k] += half * ctorque[c, k]
            cpos[c, k] += dt * cvel[c, k]
        q = cquat[c]
        wx, wy, wz = _spin(q, cinertia[c], cmom[c, 0], cmom[c, 1], cmom[c, 2])
        _turn(q, wx, wy, wz, half, qtmp)
        wx, wy, wz = _spin(qtmp, cinertia[c], cmom[c, 0], cmom[c, 1], cmom[c, 2])
        _turn(q, wx, wy, wz, dt, qtmp)
        q[:] = qtmp


@njit(inline="always")
def _place_members(C, body, pos, vel, omg, half, estimate):
    """Member spheres follow their clumps: positions, and velocities at the clump's
    current (``estimate``: plus half a step of the last forces) momentum."""
    cpos, cvel, cmom, cquat, cmass, cinertia, cforce, ctorque, offset = C
    for i in range(pos.shape[0]):
        c = body[i]
        if c < 0:
            continue
        q = cquat[c]
        rx, ry, rz = _rotate(q, offset[i, 0], offset[i, 1], offset[i, 2])
        pos[i, 0], pos[i, 1], pos[i, 2] = cpos[c, 0] + rx, cpos[c, 1] + ry, cpos[c, 2] + rz
        s = half if estimate else 0.0
        lx = cmom[c, 0] + s * ctorque[c, 0]
        ly = cmom[c, 1] + s * ctorque[c, 1]
        lz = cmom[c, 2] + s * ctorque[c, 2]
        wx, wy, wz = _spin(q, cinertia[c], lx, ly, lz)
        ux, uy, uz = _cross(wx, wy, wz, rx, ry, rz)
        inv_m = s / cmass[c]
        vel[i, 0] = cvel[c, 0] + inv_m * cforce[c, 0] + ux
        vel[i, 1] = cvel[c, 1] + inv_m * cforce[c, 1] + uy
        vel[i, 2] = cvel[c, 2] + inv_m * cforce[c, 2] + uz
        omg[i, 0], omg[i, 1], omg[i, 2] = wx, wy, wz


@njit(inline="always")
def _gather_clumps(C, body, pos, force, torque, gravity):
    """Clump force and torque about its centre: gravity plus its members' contacts."""
    cpos, _cvel, _cmom, _cquat, cmass, _cinertia, cforce, ctorque, _offset = C
    for c in range(cpos.shape[0]):
        for k in range(3):
            cforce[c, k] = cmass[c] * gravity[k]
            ctorque[c, k] = 0.0
    for i in range(pos.shape[0]):
        c = body[i]
        if c < 0:
            continue
        rx, ry, rz = pos[i, 0] - cpos[c, 0], pos[i, 1] - cpos[c, 1], pos[i, 2] - cpos[c, 2]
        t0, t1, t2 = _cross(rx, ry, rz, force[i, 0], force[i, 1], force[i, 2])
        for k in range(3):
            cforce[c, k] += force[i, k]
        ctorque[c, 0] += t0 + torque[i, 0]
        ctorque[c, 1] += t1 + torque[i, 1]
        ctorque[c, 2] += t2 + torque[i, 2]


# ---------------------------------------------------------------- the step loop

@njit(**NOALIAS)
def drift(pos, vel, omg, vel_est, omg_est, force, torque, mass, inv_inertia, body, ref_pos,
          moved, gravity, bounds, max_speed, dt, kicked, lo, hi):
    """The first half of a step for spheres lo:hi; the (n, 3) arrays come flat (3 n). A free
    sphere gets half a kick with the last forces, drifts, gets its velocity estimate
    (``vel_est``, ``omg_est``) and its force restarts from gravity, and leaving ``bounds``
    removes it; the others' forces restart from zero (clump members get theirs from the
    clump). ``moved[i]``: a free sphere's squared distance from ``ref_pos``, else 0.
    ``kicked``: the last step's second half kick (``kick``) first, in the same pass; a
    sphere that then fails kick's test stays as kicked, and their count is returned (the
    step loop then stops: the last step failed). Branch-free, with no early exit, so that
    threads can take chunks of it (LLVM's cost model declines to vectorise the stride-3
    accesses)."""
    half = 0.5 * dt
    bad = 0
    first = np.uint64(lo)
    for k in range(hi - lo):
        i = first + np.uint64(k)
        a = np.uint64(3) * i
        free = body[i] == FREE
        inv_m = 1.0 / mass[i]
        inv_i = inv_inertia[i]
        if kicked:
            fail = _kicked(vel, omg, force, torque, pos, a, free, body[i] == REMOVED, inv_m,
                           inv_i, half, max_speed)
            bad += 1 if fail else 0
            free = free & (not fail)
        out = False
        d2 = 0.0
        for c in range(3):
            ac = a + np.uint64(c)  # unsigned + signed would be a float in numba
            v = vel[ac] + half * force[ac] * inv_m
            w = omg[ac] + half * torque[ac] * inv_i
            x = pos[ac] + dt * v
            vel[ac] = v if free else vel[ac]
            omg[ac] = w if free else omg[ac]
            pos[ac] = x if free else pos[ac]
            vel_est[ac] = v + half * force[ac] * inv_m if free else vel_est[ac]
            omg_est[ac] = w + half * torque[ac] * inv_i if free else omg_est[ac]
            force[ac] = mass[i] * gravity[c] if free else 0.0
            torque[ac] = 0.0
            out = out | (x < bounds[0, c]) | (x > bounds[1, c])
            d2 += (pos[ac] - ref_pos[ac]) ** 2
        gone = free & out
        body[i] = REMOVED if gone else body[i]
        for c in range(3):
            ac = a + np.uint64(c)
            vel[ac] = 0.0 if gone else vel[ac]
            omg[ac] = 0.0 if gone else omg[ac]
            force[ac] = 0.0 if gone else force[ac]
        moved[i] = d2 if free else 0.0
    return bad


@njit(**NOALIAS)
def kick(vel, omg, force, torque, pos, mass, inv_inertia, body, max_speed, dt, lo, hi):
    """The second half kick of free spheres lo:hi (the (n, 3) arrays flat); returns how many
    spheres not removed have a non-finite position or velocity or a speed above
    ``max_speed`` (``bad_sphere`` names one). Branch-free, as ``drift``."""
    half = 0.5 * dt
    bad = 0
    first = np.uint64(lo)
    for k in range(hi - lo):
        i = first + np.uint64(k)
        fail = _kicked(vel, omg, force, torque, pos, np.uint64(3) * i, body[i] == FREE,
                       body[i] == REMOVED, 1.0 / mass[i], inv_inertia[i], half, max_speed)
        bad += 1 if fail else 0
    return bad


@njit(inline="always")
def _kicked(vel, omg, force, torque, pos, a, free, removed, inv_m, inv_i, half, max_speed):
    """The second half kick of the sphere at flat offset a, if ``free``; whether it then
    fails: not ``removed``, with a non-finite position or velocity or a speed above
    ``max_speed``."""
    v2 = 0.0
    for c in range(3):
        ac = a + np.uint64(c)
        v = vel[ac] + half * force[ac] * inv_m if free else vel[ac]
        vel[ac] = v
        omg[ac] = omg[ac] + half * torque[ac] * inv_i if free else omg[ac]
        v2 += v * v
    x = pos[a] + pos[a + np.uint64(1)] + pos[a + np.uint64(2)]
    # x - x == 0 exactly when x is finite (inf - inf and nan - nan are nan)
    ok = (v2 - v2 == 0.0) & (x - x == 0.0) & (v2 <= max_speed * max_speed)
    return (not removed) & (not ok)


@njit
def bad_sphere(vel, pos, body, max_speed, flags):
    """Flag the last sphere that is not finite or too fast, as the step loop reports it."""
    for i in range(pos.shape[0]):
        if body[i] == REMOVED:
            continue
        v2 = vel[i, 0] * vel[i, 0] + vel[i, 1] * vel[i, 1] + vel[i, 2] * vel[i, 2]
        if not math.isfinite(v2) or not math.isfinite(pos[i, 0] + pos[i, 1] + pos[i, 2]):
            flags[0], flags[1] = NOT_FINITE, i
        elif v2 > max_speed * max_speed:
            flags[0], flags[1] = TOO_FAST, i


@njit(inline="always")
def _drift(D, dt, kicked, lo, hi):
    """``drift`` of spheres lo:hi with its arrays and bounds ``D = (pos, vel, omg, vel_est,
    omg_est, force, torque, mass, inv_inertia, body, ref_pos, moved, gravity, bounds,
    max_speed)``, the (n, 3) arrays flat."""
    return drift(D[0], D[1], D[2], D[3], D[4], D[5], D[6], D[7], D[8], D[9], D[10], D[11],
                 D[12], D[13], D[14], dt, kicked, lo, hi)


@njit(parallel=True)
def drift_parallel(D, dt, kicked):
    """``drift`` of all spheres in ``FORCE_CHUNKS`` chunks on parallel threads."""
    n = D[7].shape[0]
    bad = 0
    for c in numba.prange(FORCE_CHUNKS):
        bad += _drift(D, dt, kicked, c * n // FORCE_CHUNKS, (c + 1) * n // FORCE_CHUNKS)
    return bad


@njit(inline="always")
def _next_lists(X):
    """The contact scratch after a step: its histories become the last step's."""
    return (X[0], X[1], X[2], X[4], X[3], X[5])


@njit(inline="always")
def _next_wall_lists(WX):
    """The wall list after a step: its contacts become the last step's."""
    return (WX[0], WX[2], WX[1])


@njit(**NO_REFCOUNT)
def team_member(t, size, sync, R, part, k, n_steps, S, T, W, V, P, X, WB, WX, B, D, dt,
                force, torque, max_overlap, flags, fresh, walls_fresh, has_walls, shift, skin,
                impulse):
    """Member t of a team of ``size`` threads (``team_steps``): steps k, k + 1, ... in one
    parallel region, a run of neighbouring chunks of ``pair_chunk`` and ``finish_chunk``
    (with the next step's drift) its share, a barrier after each of the two: neighbouring,
    so that the members' spheres meet at one border, not at every chunk's (on this VM, whose
    two cores are at times far apart, a line moving between them costs ~0.2 us). Each member
    decides alone, from what the barrier made common, the same: to go on, or to stop after
    an error, at the end, after a drift that failed or that moved a sphere far enough that
    the lists must be rebuilt. Member 0 then writes ``R`` = (the next step, whether its
    drift is done, the steps whose pair and wall lists swapped) and, at each step, the wall
    loads; ``part``: each member's largest squared displacement and failed spheres, a cache
    line apart. The same bits as ``run_steps``'s two regions per step."""
    if not join(sync, size):
        return
    first = k
    swaps = 0
    wall_swaps = 0
    drifted = False
    n = force.shape[0]
    moved = D[11]
    mine_lo, mine_hi = t * FORCE_CHUNKS // size, (t + 1) * FORCE_CHUNKS // size  # its chunks
    while True:
        new = k == first
        for c in range(mine_lo, mine_hi):
            pair_chunk(c, S, T, P, X, dt, force, torque, max_overlap, flags, B, new and fresh)
        barrier(sync, size)
        failed = flags[0] != OK
        walls = has_walls and not failed
        then = k + 1 < n_steps and not failed
        moved2 = 0.0
        bad = 0
        for c in range(mine_lo, mine_hi):
            bad += finish_chunk(c, S, T, W, V, dt, WB, WX, force, torque, max_overlap,
                                new and walls_fresh, B, walls, D, then)
            for i in range(c * n // FORCE_CHUNKS, (c + 1) * n // FORCE_CHUNKS):
                moved2 = max(moved2, moved[i])
        part[8 * t] = moved2
        part[8 * t + 1] = bad
        barrier(sync, size)
        X = _next_lists(X)
        WX = _next_wall_lists(WX) if walls else WX
        swaps += 1
        if walls:
            wall_swaps += 1
            for c in range(FORCE_CHUNKS):
                failed = failed or WB[2][c, 0] != OK
            if t == 0:
                _merge_wall_chunks(WB, flags)
                load = WB[3]
                for g in range(load.shape[0]):
                    for d in range(3):
                        impulse[g, d] += dt * load[g, d]
        if failed:
            break
        k += 1
        if not then:
            break
        drifted = True
        moved2 = 0.0
        bad = 0
        for u in range(size):
            moved2 = max(moved2, part[8 * u])
            bad += part[8 * u + 1]
        if bad > 0 or _lists_stale(moved2, shift, skin):
            break
    if t == 0:
        R[0], R[1], R[2], R[3] = k, drifted, swaps, wall_swaps


@njit(parallel=True)
def team_steps(size, sync, R, part, k, n_steps, S, T, W, V, P, X, WB, WX, B, D, dt, force,
               torque, max_overlap, flags, fresh, walls_fresh, has_walls, shift, skin,
               impulse):
    """Steps from k on in one parallel region of ``size`` threads (``team_member``); ``sync``
    and ``R[0]`` zero and -1 on entry: ``R[0]`` is still -1 if the members did not all join
    (nothing was done)."""
    for t in numba.prange(size):
        team_member(t, size, sync, R, part, k, n_steps, S, T, W, V, P, X, WB, WX, B, D, dt,
                    force, torque, max_overlap, flags, fresh, walls_fresh, has_walls, shift,
                    skin, impulse)


@njit
def run_steps(n_steps, step0, dt, gravity, S, inv_inertia, C, T, W, WL, walls, grid, pairs,
              force, torque, est, bounds, max_speed, max_overlap, flags, threads):
    """Advance ``n_steps`` velocity-Verlet steps; returns how many steps were made, the
    pair books, chunk buffers and contact scratch ``(P, Q, B, X)`` and the wall books and
    list ``(V, V2, WX)``, the current book first in each (a rebuild writes the spare and
    may grow it; the scratch and list grow at a rebuild that needs more room).

    Per step: half kick and drift (free spheres; clumps by quaternion), walls move ->
    velocity estimates -> forces (particles, walls, gravity; clumps gather their members')
    -> half kick (for free spheres in the next step's ``drift`` pass, but after the last
    step). Contact forces see the velocities at the new positions' time, estimated
    as v(t+dt/2) + a(t) dt/2 (``est`` = (vel_est, omg_est)): damping and tangential springs
    then act on the velocity of the same instant as the overlap, not half a step earlier,
    which is what keeps the restitution right at coarse steps. ``pairs = (P, Q, B, X)``:
    the pair book (neighbour list with each pair's history), the spare book the next
    rebuild writes, and the chunk buffers and contact scratch of ``particle_forces``.
    ``walls = (V, V2, WX)``: the wall book (sphere-element pairs with their history, see
    ``build_wall_book``), its spare and the wall list of ``wall_forces``. ``WL = (parts,
    ref, shift, skin, load, impulse)``: the wall chunks' scratch, loads and errors (see
    ``wall_forces``); the positions, wall travel and skin that decide when the neighbour
    and wall lists are rebuilt; the force on each wall group at the last step (``load``)
    and its sum times dt (``impulse``).
    A free sphere whose centre leaves ``bounds`` (2, 3) is removed (``body`` = REMOVED).
    ``threads``: 1, the serial kernels; more (numba's count, set by the caller), the
    parallel ones: spheres alone with still walls run as a team of that many threads in one
    parallel region from one list rebuild to the next (``team_steps``), otherwise in two
    parallel regions per step; the same bits either way.
    Stops early with ``flags`` set on a non-finite value, a speed above ``max_speed`` or an
    overlap above ``max_overlap`` times the particle radius (on parallel threads the
    spheres of other chunks may then have begun the next step, as a failed kick leaves the
    others drifted).
    """
    pos, vel, omg, rad, mass, mtype, body = S
    wall_parts, ref_pos, shift, skin, load, impulse = WL
    WB = (*wall_parts, load)
    max_candidates = wall_parts[0].shape[1]
    P, Q, B, X = pairs
    V, V2, WX = walls
    vel_est, omg_est = est
    S_est = (pos, vel_est, omg_est, rad, mass, mtype, body)
    n = pos.shape[0]
    n_walls = W[0].shape[0]
    has_clumps = C[0].shape[0] > 0
    qtmp = np.zeros(4)
    half = 0.5 * dt
    # flat views of the (n, 3) arrays, for drift and kick
    pos_f, vel_f, omg_f = pos.reshape(-1), vel.reshape(-1), omg.reshape(-1)
    vel_est_f, omg_est_f = vel_est.reshape(-1), omg_est.reshape(-1)
    force_f, torque_f, ref_f = force.reshape(-1), torque.reshape(-1), ref_pos.reshape(-1)
    moved = np.zeros(n)
    D = (pos_f, vel_f, omg_f, vel_est_f, omg_est_f, force_f, torque_f, mass, inv_inertia, body,
         ref_f, moved, gravity, bounds, max_speed)
    drifted = False  # this step's drift already done in the last step's finishing region
    fresh = True  # the pairs' histories are in the book (see ``keep_pair_history``)
    walls_fresh = True  # and the wall contacts' (``keep_wall_history``)
    # a team of threads in one region over the steps between rebuilds (``team_steps``):
    # spheres only, walls still; called off for good if its members did not all join
    team = min(threads, FORCE_CHUNKS)
    still = True
    for w in range(n_walls):
        for k in range(3):
            still = still and W[2][w, k] == 0.0
    parallel = threads > 1
    use_team = parallel and not has_clumps and still
    sync = np.zeros(SYNC_SIZE, np.int64)
    R = np.zeros(4, np.int64)
    part = np.zeros(8 * FORCE_CHUNKS)
    done = n_steps
    s = 0
    while s < n_steps:
        kicked = s > 0  # the last step's second half kick comes in this pass
        if not drifted:  # else ``bad`` is that drift's count
            bad = drift_parallel(D, dt, kicked) if parallel else _drift(D, dt, kicked, 0, n)
        drifted = False
        if bad > 0:  # the last step failed
            bad_sphere(vel, pos, body, max_speed, flags)
            flags[2] = step0 + s - 1
            done = s - 1
            break
        moved2 = 0.0
        for i in range(n):
            moved2 = max(moved2, moved[i])
        if has_clumps:
            _drift_clumps(C, dt, half, qtmp)
            _place_members(C, body, pos, vel_est, omg_est, half, True)
            for i in range(n):
                if body[i] >= 0:
                    moved2 = max(moved2, (pos[i, 0] - ref_pos[i, 0]) ** 2
                                 + (pos[i, 1] - ref_pos[i, 1]) ** 2
                                 + (pos[i, 2] - ref_pos[i, 2]) ** 2)
        if n_walls > 0:
            _move_walls(W, dt, shift)
        if _lists_stale(moved2, shift, skin):
            if not fresh:
                keep_pair_history(P, X)
            fresh = True
            P, Q = build_neighbours(pos, rad, body, skin, grid, P, Q), P
            slots = P[0][n]
            if X[0].shape[0] < slots:  # more slots in use: the scratch grows, with room
                X = contact_scratch(n, slots + slots // 4 + 64)
            if not walls_fresh:
                keep_wall_history(V, WX)
            walls_fresh = True
            book = build_wall_book(pos, rad, body, W, skin, max_candidates, V, V2, ref_pos,
                                   shift, flags)
            if flags[0] == OK:
                V, V2 = book, V
            used = V[2][_near_count(V[0])]
            if WX[0].shape[1] - LIST_ROOM < used:
                WX = wall_list(used + used // 4 + 64)
        if use_team and flags[0] == OK:
            sync[:] = 0
            R[0] = -1
            team_steps(team, sync, R, part, s, n_steps, S_est, T, W, V, P, X, WB, WX, B, D,
                       dt, force, torque, max_overlap, flags, fresh, walls_fresh, n_walls > 0,
                       shift, skin, impulse)
            if R[0] >= 0:
                X = _next_lists(X) if R[2] % 2 == 1 else X
                WX = _next_wall_lists(WX) if R[3] % 2 == 1 else WX
                fresh = False
                walls_fresh = walls_fresh and R[3] == 0
                if flags[0] != OK:
                    flags[2] = step0 + R[0]
                    done = R[0]
                    break
                s = R[0]
                drifted = R[1] == 1  # then ``bad`` is its count, as below
                bad = 0
                for u in range(team):
                    bad += np.int64(part[8 * u + 1])
                continue
            use_team = False  # the members ran one after another: not again
        walls = False
        if flags[0] == OK:
            if parallel:  # the pair chunks, then their sums with the wall forces
                pair_chunks_parallel(S_est, T, P, X, dt, force, torque, max_overlap, flags, B,
                                     fresh)
                walls = n_walls > 0 and flags[0] == OK
                # without clumps (whose members' forces are gathered first), the spheres go on
                # to the next step's drift in the same region
                then = not has_clumps and s + 1 < n_steps and flags[0] == OK
                bad = finish_forces_parallel(S_est, T, W, V, dt, WB, WX, force, torque,
                                             max_overlap, flags, walls_fresh, B, walls, D, then)
                drifted = then
            else:
                particle_forces(S_est, T, P, X, dt, force, torque, max_overlap, flags, B,
                                fresh)
                walls = n_walls > 0 and flags[0] == OK
                if walls:
                    wall_forces(S_est, T, W, V, dt, WB, WX, force, torque, max_overlap, flags,
                                walls_fresh)
            X = _next_lists(X)
            fresh = False
        if walls:
            WX = _next_wall_lists(WX)
            walls_fresh = False
            for g in range(load.shape[0]):
                for k in range(3):
                    impulse[g, k] += dt * load[g, k]
        if has_clumps:
            _gather_clumps(C, body, pos, force, torque, gravity)
            cpos, cvel, cmom, _cquat, cmass, _cinertia, cforce, ctorque, _offset = C
            for c in range(cpos.shape[0]):
                for k in range(3):
                    cvel[c, k] += half * cforce[c, k] / cmass[c]
                    cmom[c, k] += half * ctorque[c, k]
            _place_members(C, body, pos, vel, omg, half, False)
        if flags[0] != OK:
            flags[2] = step0 + s
            done = s
            break
        s += 1
    if n_steps > 0 and flags[0] == OK:  # the last step's second half kick
        if kick(vel_f, omg_f, force_f, torque_f, pos_f, mass, inv_inertia, body, max_speed,
                dt, 0, n) > 0:
            bad_sphere(vel, pos, body, max_speed, flags)
            flags[2] = step0 + n_steps - 1
            done = n_steps - 1
    if not fresh:
        keep_pair_history(P, X)
    if not walls_fresh:
        keep_wall_history(V, WX)
    return done, (P, Q, B, X), (V, V2, WX)


@njit(inline="always")
def _lists_stale(moved2, wall_shift, skin):
    """Whether the neighbour and wall lists may be stale: some sphere (the largest squared
    displacement ``moved2`` since the last build) and some wall (or two spheres: the wall
    travel is then 0) together moved half the skin."""
    moved = 0.0
    for w in range(wall_shift.shape[0]):
        moved = max(moved, wall_shift[w])
    return _sqrt(moved2) + moved > 0.5 * skin
