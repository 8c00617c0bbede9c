"""Particle-particle contacts: the cell list, the Verlet pair book, and the contact pass in
fixed chunks of spheres.

The pair book (``layout.PairBook``) lists the partners j > i of every sphere with each
pair's history; a rebuild writes the spare book, carrying the touching pairs' history over,
and grows it when it is full. A step lists the pairs in reach in the contact scratch
(``layout.ContactScratch``) with their histories: step to step a history stays in the lists
(two, taking turns), each pair's found through ``where``; the book's ``hist`` is written
from them at a rebuild and when the step loop returns (``keep_pair_history``), so that no
step scatters histories into the book. The contact pass is written so that LLVM vectorises
it (``_pair_contacts``). No allocation but at a rebuild that grows a book or the scratch.
"""

from __future__ import annotations

import numba
import numpy as np
from numba.extending import overload

from demcal.engine.contact_law import contact
from demcal.engine.jit import INNER, NO_REFCOUNT, NOALIAS, njit
from demcal.engine.layout import (
    ARM_I,
    DEEP_OVERLAP,
    FORCE_CHUNKS,
    HIST,
    LAW_OF_TABLES,
    LIST_GAP,
    LIST_ROOM,
    OK,
    REMOVED,
    RESULTS,
    ROLL_CDT,
    ROLL_EPSD,
    ROLL_I,
    ROLL_STANDARD,
    TOO_DEEP,
    TORQUE_J,
    ContactScratch,
    PairBook,
)
from demcal.engine.vec import cross, flat_tables, sqrt, xyz


@njit(**INNER)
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
    build_cells(pos, body, grid.cell_size + skin, grid.cell_start, grid.cell_next, grid.frame)
    k = _fill_neighbours(pos, rad, body, skin, grid, P, Q)
    if k > Q.nbr.shape[0]:  # full: a larger book, filled again
        size = k + k // 4 + pos.shape[0]
        Q = PairBook(Q.start, np.empty(size, np.int32), np.empty((HIST, size)),
                     np.empty(size, np.bool_), np.empty(size, np.int32), np.zeros(size, np.int32))
        _fill_neighbours(pos, rad, body, skin, grid, P, Q)
    return Q


@njit(**INNER)
def _fill_neighbours(pos, rad, body, skin, grid, P, Q):
    """Write the pairs of ``build_neighbours`` into ``Q`` as far as it has room; returns how
    many there are. (Growing the arrays inside the loop would make numba count references
    at every array access in it: 6x slower.)"""
    cell_start, cell_next, frame = grid.cell_start, grid.cell_next, grid.frame
    d0, d1, d2 = int(frame[3]), int(frame[4]), int(frame[5])
    start, nbr, hist, touch, owner = Q.start, Q.nbr, Q.hist, Q.touch, Q.owner
    old_start, old_nbr, old_hist, old_touch = P.start, P.nbr, P.hist, P.touch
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
    ``pos`` and ``vel`` flat (``xyz``)."""
    (xi, yi, zi), (xj, yj, zj) = xyz(pos, i), xyz(pos, j)
    (ui, vi, wi), (uj, vj, wj) = xyz(vel, i), xyz(vel, j)
    return xj - xi, yj - yi, zj - zi, ui - uj, vi - vj, wi - wj


@njit(inline="always")
def _pair_geometry(pos, vel, rad, i, j):
    """Pair (i, j) now: the unit normal from i to j, the overlap, sphere i's velocity
    relative to j and the radii; ``pos`` and ``vel`` flat (``xyz``)."""
    ri, rj = rad[i], rad[j]
    dx, dy, dz, ux, uy, uz = _separation(pos, vel, i, j)
    rsum = ri + rj
    dist = sqrt(dx * dx + dy * dy + dz * dz)
    inv = 1.0 / dist
    nx, ny, nz = dx * inv, dy * inv, dz * inv
    return nx, ny, nz, rsum - dist, ux, uy, uz, ri, rj, rsum


@njit(inline="always")
def _in_reach(pos, vel, rad, i, j, dt):
    """Whether pair (i, j) is in reach this step: its overlap delta = r_i + r_j - |d|, moving
    at the normal speed |u.d| / |d|, is > 0 within dt/2. Squared, so that neither a square
    root nor a division is needed: |d|^2 - dt/2 |u.d| < (r_i + r_j) |d|. ``pos`` and
    ``vel`` flat (``xyz``)."""
    dx, dy, dz, ux, uy, uz = _separation(pos, vel, i, j)
    rsum = rad[i] + rad[j]
    dist2 = dx * dx + dy * dy + dz * dz
    gap = dist2 - 0.5 * dt * abs(ux * dx + uy * dy + uz * dz)
    return (gap < 0.0) | (gap * gap < rsum * rsum * dist2)


@njit(**NOALIAS, **INNER)
def pair_reach(pos, vel, rad, nbr, owner, reach, dt, lo, hi):
    """``reach[q]``: whether the pair in slot q (lo <= q < hi) of the pair book is in reach
    this step. Vectorised (q unsigned: numba then adds no test for negative indices, which
    would hide from LLVM that the slots are visited in a stride-1 run)."""
    p, v = pos.reshape(-1), vel.reshape(-1)  # flat (``xyz``)
    first = np.uint64(lo)
    for k in range(hi - lo):
        q = first + np.uint64(k)
        reach[q] = _in_reach(p, v, rad, np.uint64(owner[q]), np.uint64(nbr[q]), dt)


@njit(inline="always")
def list_head(first_slot, c):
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
    touch, owner, where, nbr = P.touch, P.owner, P.where, P.nbr
    reach, was, ends = X.reach, X.was, X.ends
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
    ends, now = X.ends, X.now
    source, at = (P.hist, ends[2]) if fresh else (X.last, ends[3])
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


@njit(**INNER)
def keep_pair_history(P, X):
    """Write the histories of the pairs listed at the last step (``X``'s last list) into the
    pair book's slots: before a rebuild carries them, and for observers."""
    start, _nbr, hist, touch, _owner, where = P
    last = X.last
    for q in range(start[start.shape[0] - 1]):
        if touch[q]:
            for k in range(HIST):
                hist[k, q] = last[k, where[q]]


@njit(forceinline=True, **INNER)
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
    pos, vel, omg = S.pos.reshape(-1), S.vel.reshape(-1), S.omg.reshape(-1)  # flat (``xyz``)
    rad, mass, mtype = S.rad, S.mass, S.mtype
    e_star, g_star, beta, mu_s, mu_r, types = flat_tables(T)
    eta_r = T.eta_r
    first = np.uint64(lo)
    for k in range(hi - lo):
        a = first + np.uint64(k)
        i, j = np.uint64(ei[a]), np.uint64(ej[a])
        nx, ny, nz, delta, ux, uy, uz, ri, rj, rsum = _pair_geometry(pos, vel, rad, i, j)
        r_ci = ri - 0.5 * delta
        r_cj = rj - 0.5 * delta
        # velocity of i relative to j at the contact point
        oxi, oyi, ozi = xyz(omg, i)
        oxj, oyj, ozj = xyz(omg, j)
        a0, a1, a2 = cross(oxi, oyi, ozi, nx, ny, nz)
        b0, b1, b2 = cross(oxj, oyj, ozj, nx, ny, nz)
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
        c0, c1, c2 = cross(nx, ny, nz, f[15], f[16], f[17])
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
@njit(**NOALIAS, **INNER)
def _pair_contacts_standard(S, T, ei, ej, was, out, dt, max_overlap, lo, hi):
    _pair_contacts(S, T, ei, ej, was, out, dt, max_overlap, lo, hi, ROLL_STANDARD)


@njit(**NOALIAS, **INNER)
def _pair_contacts_cdt(S, T, ei, ej, was, out, dt, max_overlap, lo, hi):
    _pair_contacts(S, T, ei, ej, was, out, dt, max_overlap, lo, hi, ROLL_CDT)


@njit(**NOALIAS, **INNER)
def _pair_contacts_epsd(S, T, ei, ej, was, out, dt, max_overlap, lo, hi):
    _pair_contacts(S, T, ei, ej, was, out, dt, max_overlap, lo, hi, ROLL_EPSD)


def _law_pair_contacts(S, T, ei, ej, was, out, dt, max_overlap, lo, hi):
    """``_pair_contacts`` with the law of the tables' class (``layout.law_tables``): typed,
    it calls that law's pass, and the other laws' are not compiled."""
    raise NotImplementedError("compiled code only")


# the call without reference counting, as the chunk kernels that make it (``pair_chunk``)
@overload(_law_pair_contacts, jit_options=NO_REFCOUNT)
def _law_pair_contacts_typed(S, T, ei, ej, was, out, dt, max_overlap, lo, hi):
    law_pass = {ROLL_STANDARD: _pair_contacts_standard, ROLL_CDT: _pair_contacts_cdt,
                ROLL_EPSD: _pair_contacts_epsd}[LAW_OF_TABLES[T.instance_class]]

    def impl(S, T, ei, ej, was, out, dt, max_overlap, lo, hi):
        law_pass(S, T, ei, ej, was, out, dt, max_overlap, lo, hi)
    return impl


@njit(inline="always")
def pair_contacts(c, chunks, S, T, P, X, dt, max_overlap, fresh):
    """The contacts of chunk c of the spheres: the slots in reach (``pair_reach``), listed
    (``_pair_hits``) with their history (``_pair_history``; ``fresh``: from the book), and
    their contacts (``_pair_contacts`` with the pair tables' law) in the contact scratch
    ``X = (reach, was, ends, now, last, res)``; returns the end of the list. ``ends`` and
    the lists go as their rows: LLVM must otherwise check at run time that the rows of one
    array do not overlap, and gives up (too many checks)."""
    pos, vel, rad = S.pos, S.vel, S.rad
    start, nbr, owner = P.start, P.nbr, P.owner
    reach, was, ends, now, _last, res = X
    n = start.shape[0] - 1
    a, b = c * n // chunks, (c + 1) * n // chunks
    pair_reach(pos, vel, rad, nbr, owner, reach, dt, start[a], start[b])
    head = list_head(start[a], c)
    end = _pair_hits(P, X, start[a], start[b], head)
    _pair_history(P, X, head, end, T.rolling, fresh)
    o = (now[0], now[1], now[2], now[3], now[4], now[5], now[6], now[7], now[8], res[0],
         res[1], res[2], res[3], res[4], res[5], res[6], res[7], res[8], res[9])
    _law_pair_contacts(S, T, ends[0], ends[1], was, o, dt, max_overlap, head, end)
    return end


@njit(inline="always")
def add_contacts(c, chunks, P, X, end, flags, fo, to, top):
    """Add the forces of chunk c's contacts (listed up to ``end``) into ``fo`` and their
    torques into ``to``: each sphere i's own, and its partners j > i the opposite;
    ``top[c]`` receives the highest sphere index written. Sphere by sphere in index order,
    each one's in slot order, as one contact at a time would: the chunk's contacts are
    listed from its first slot (plus ``LIST_GAP`` per chunk) on, in slot order."""
    start = P.start
    ends, now, res = X.ends, X.now, X.res
    n = start.shape[0] - 1
    high = c * n // chunks
    a = np.uint64(list_head(start[c * n // chunks], c))  # the next contact in the list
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


@njit(**NO_REFCOUNT, **INNER)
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
    sum_chunks(force, torque, B, 0, force.shape[0])


@njit(parallel=True, **INNER)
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
    return ContactScratch(np.zeros(slots, np.bool_), np.zeros(m, np.bool_),
                          np.zeros((4, m), np.int32), np.zeros((HIST, m)), np.zeros((HIST, m)),
                          np.zeros((RESULTS, m)))


@njit(inline="always")
def sum_chunks(force, torque, B, lo, hi):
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

