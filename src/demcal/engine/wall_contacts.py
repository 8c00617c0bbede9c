"""Particle-wall contacts: closest points on planes, plates, cylinders and triangles, the
wall book (the Verlet list of sphere-element pairs), and the wall pass in chunks.

The wall book (``layout.WallBook``) and the wall list (``layout.WallList``) work as the
pair book and the contact scratch do (``demcal.engine.pairs``): a contact's history stays
in the list step to step and is written into the book at a rebuild
(``keep_wall_history``). The element rows are documented in ``demcal.engine.layout``.
"""

from __future__ import annotations

import numpy as np
from numba.extending import overload

from demcal.engine.contact_law import contact
from demcal.engine.jit import INNER, NO_REFCOUNT, NOALIAS, njit
from demcal.engine.layout import (
    CYLINDER,
    DEEP_OVERLAP,
    FORCE_CHUNKS,
    HIST,
    LAW_OF_TABLES,
    LIST_ROOM,
    OK,
    PLANE,
    PLATE,
    REMOVED,
    ROLL_CDT,
    ROLL_EPSD,
    ROLL_STANDARD,
    TRIANGLE,
    W_DELTA,
    W_FN,
    W_FORCE,
    W_NORMAL,
    W_ROLL,
    W_ROWS,
    W_SHEAR,
    W_TORQUE,
    WALL_OVERFLOW,
    WallBook,
    WallList,
)
from demcal.engine.pairs import list_head
from demcal.engine.vec import cross, flat_tables, sqrt, xyz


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
    if kind == TRIANGLE:
        return _closest_on_triangle(g, w, px, py, pz)
    return _closest_on_solid(kind, g, w, px, py, pz)


@njit(inline="always")
def _closest_on_solid(kind, g, w, px, py, pz):
    """``closest_point`` of a plane, plate or cylinder."""
    if kind == PLANE:
        h = _height(g, w, 3, px, py, pz)
        return px - h * g[w, 3], py - h * g[w, 4], pz - h * g[w, 5], True
    if kind == PLATE:
        rx, ry, rz = px - g[w, 0], py - g[w, 1], pz - g[w, 2]
        vx, vy, vz = cross(g[w, 3], g[w, 4], g[w, 5], g[w, 6], g[w, 7], g[w, 8])
        u = rx * g[w, 6] + ry * g[w, 7] + rz * g[w, 8]
        v = rx * vx + ry * vy + rz * vz
        uc, vc = min(max(u, -g[w, 9]), g[w, 9]), min(max(v, -g[w, 10]), g[w, 10])
        face = uc == u and vc == v
        return (g[w, 0] + uc * g[w, 6] + vc * vx, g[w, 1] + uc * g[w, 7] + vc * vy,
                g[w, 2] + uc * g[w, 8] + vc * vz, face)
    rx, ry, rz = px - g[w, 0], py - g[w, 1], pz - g[w, 2]  # a cylinder
    t = rx * g[w, 3] + ry * g[w, 4] + rz * g[w, 5]
    qx, qy, qz = rx - t * g[w, 3], ry - t * g[w, 4], rz - t * g[w, 5]
    q = sqrt(qx * qx + qy * qy + qz * qz)
    if q == 0.0:  # on the axis: every direction is as close; take one normal to it
        ax = 1.0 if abs(g[w, 3]) < 0.9 else 0.0
        qx, qy, qz = cross(g[w, 3], g[w, 4], g[w, 5], ax, 1.0 - ax, 0.0)
        q = sqrt(qx * qx + qy * qy + qz * qz)
    tc = min(max(t, 0.0), g[w, 7])
    s = g[w, 6] / q
    return (g[w, 0] + tc * g[w, 3] + s * qx, g[w, 1] + tc * g[w, 4] + s * qy,
            g[w, 2] + tc * g[w, 5] + s * qz, tc == t)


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
    return _gap(kind, g, w, px, py, pz, cx, cy, cz, face)


@njit(inline="always")
def _solid_gap(kind, g, w, px, py, pz):
    """``_wall_gap`` of a plane, plate or cylinder (no triangle's code)."""
    cx, cy, cz, face = _closest_on_solid(kind, g, w, px, py, pz)
    return _gap(kind, g, w, px, py, pz, cx, cy, cz, face)


@njit(inline="always")
def _gap(kind, g, w, px, py, pz, cx, cy, cz, face):
    if kind == PLANE:
        h = _height(g, w, 3, px, py, pz)
    else:
        h = sqrt((px - cx) ** 2 + (py - cy) ** 2 + (pz - cz) ** 2)
    return h, cx, cy, cz, face


@njit
def wall_book(n, slots):
    """An empty wall book for n spheres with room for ``slots`` sphere-element pairs (see
    ``build_wall_book``)."""
    return WallBook(np.full(n, -1, np.int64), np.full(n, -1, np.int64),
                    np.zeros(n + 1, np.int64), np.zeros(slots, np.int64), np.zeros((HIST, slots)),
                    np.zeros(slots, np.bool_), np.zeros(slots, np.int64))


@njit(**INNER)
def build_wall_book(pos, rad, body, W, skin, max_candidates, old, new, ref_pos, wall_shift,
                    flags, shapes, meshes):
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
    mesh) skip the closest-point search. ``shapes``, ``meshes``: see ``wall_chunk``."""
    kind, geom = W.kind, W.geom  # read once: each use of W.kind in a loop costs reference counts
    box = np.empty((kind.shape[0], 6))
    for w in range(kind.shape[0]):
        if shapes is None:
            box[w, 0] = box[w, 1] = box[w, 2] = -np.inf
            box[w, 3] = box[w, 4] = box[w, 5] = np.inf
        else:
            box[w, 0], box[w, 1], box[w, 2], box[w, 3], box[w, 4], box[w, 5] = _bounding_box(
                kind[w], geom, w)
    k = _fill_wall_book(pos, rad, body, kind, geom, box, skin, max_candidates, new, ref_pos,
                        flags, shapes, meshes)
    if flags[0] != OK:
        return new
    if k > new.elem.shape[0]:  # full: a larger book, filled again
        size = k + k // 4 + 64
        new = WallBook(new.near, new.where, new.start, np.empty(size, np.int64),
                       np.empty((HIST, size)), np.empty(size, np.bool_), np.zeros(size, np.int64))
        _fill_wall_book(pos, rad, body, kind, geom, box, skin, max_candidates, new, ref_pos,
                        flags, shapes, meshes)
    near, start, elem, hist, touch = new.near, new.start, new.elem, new.hist, new.touch
    m = near_count(near)
    o_where, o_start, o_elem, o_hist, o_touch = (old.where, old.start, old.elem, old.hist,
                                                 old.touch)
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
    return new


@njit(**INNER)
def keep_wall_history(V, WX):
    """Write the histories of the wall contacts listed at the last step (the wall list's
    last rows) into the wall book's slots: before a rebuild carries them, and for
    observers."""
    near, _where, start, _elem, hist, touch, place = V
    last = WX.last
    for q in range(start[near_count(near)]):
        if touch[q]:
            p = place[q]
            for d in range(6):
                hist[d, q] = last[W_SHEAR + d, p]
            for d in range(3):
                hist[6 + d, q] = last[W_FORCE + d, p]


@njit(**INNER)
def _fill_wall_book(pos, rad, body, kind, geom, box, skin, max_candidates, book, ref_pos,
                    flags, shapes, meshes):
    """Write the spheres near walls and their candidate elements of ``build_wall_book`` into
    ``book`` as far as it has room (``box``: the elements' bounding boxes); returns how many
    pairs there are.
    (Growing the arrays inside the loop would make numba count references at every array
    access in it.)"""
    near, where, start, elem = book.near, book.where, book.start, book.elem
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
            if shapes is None:
                gap = _height(geom, w, 3, px, py, pz)
            elif meshes is None:
                gap = _solid_gap(kind[w], geom, w, px, py, pz)[0]
            else:
                gap = _wall_gap(kind[w], geom, w, px, py, pz)[0]
            if gap < far:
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
        vx, vy, vz = cross(g[w, 3], g[w, 4], g[w, 5], g[w, 6], g[w, 7], g[w, 8])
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
    return WallList(np.zeros((3, m), np.int64), np.zeros((W_ROWS, m)), np.zeros((W_ROWS, m)))


@njit(**NO_REFCOUNT, **INNER)
def wall_chunk(c, S, T, W, V, dt, WB, WX, force, torque, max_overlap, fresh, shapes, meshes):
    """The spheres near walls of chunk c of the spheres: their wall contacts listed
    (``_wall_hits``), computed (``_wall_contacts`` with the pair tables' law) and added up
    (``_wall_sums``), in the wall list ``WX`` from the chunk's first slot (plus ``LIST_GAP``
    per chunk) on. Compiled once, without reference counting, as ``pair_chunk``.
    ``shapes`` None: every wall element is a plane, and the search of plates, cylinders and
    triangles is not compiled (numba prunes a branch on an argument that is None before it
    types it); ``meshes`` None: no element is a triangle, and the search of triangles, their
    edges and vertices is not compiled. Else True."""
    scratch, parts, errors = WB.scratch, WB.parts, WB.errors
    ends, rows, last = WX
    near, start = V.near, V.start
    m = near_count(near)
    n = S.pos.shape[0]
    a = _near_from(near, m, c * n // FORCE_CHUNKS)
    b = _near_from(near, m, (c + 1) * n // FORCE_CHUNKS)
    lo = list_head(start[a], c)
    hi = _wall_hits(S, W, V, dt, a, b, lo, scratch[c], ends, rows, last, fresh, max_overlap,
                    errors[c], shapes, meshes)
    r = (rows[0], rows[1], rows[2], rows[3], rows[4], rows[5], rows[6], rows[7], rows[8],
         rows[9], rows[10], rows[11], rows[12], rows[13], rows[14], rows[15], rows[16])
    _law_wall_contacts(S, T, W, ends[0], ends[2], r, dt, lo, hi)
    _wall_sums(W, ends, rows, lo, hi, force, torque, parts[c])


# compiled on its own: inlined, it would be compiled again in two kernels
@njit(**NOALIAS, **INNER)
def _wall_hits(S, W, V, dt, a, b, head, scratch, ends, rows, last, fresh, max_overlap, error,
               shapes, meshes):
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
    ``shapes``, ``meshes``: see ``wall_chunk``.
    """
    pos, vel, rad = S.pos, S.vel, S.rad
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
            if shapes is None or kind[w] == PLANE:  # the common case, on its own: 40 % less
                # time for a box
                h = _height(geom, w, 3, pos[i, 0], pos[i, 1], pos[i, 2])
                if h >= far:
                    continue
                nx, ny, nz = -geom[w, 3], -geom[w, 4], -geom[w, 5]
                cx, cy, cz = pos[i, 0] + h * nx, pos[i, 1] + h * ny, pos[i, 2] + h * nz
                face = True
            elif meshes is not None and kind[w] == TRIANGLE and _on_face(geom, w, pos, i):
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
                if meshes is None:
                    h, cx, cy, cz, face = _solid_gap(kind[w], geom, w, pos[i, 0], pos[i, 1],
                                                     pos[i, 2])
                else:
                    if kind[w] == TRIANGLE and _beyond_plane(geom, w, pos, i, far):
                        continue
                    h, cx, cy, cz, face = _wall_gap(kind[w], geom, w, pos[i, 0], pos[i, 1],
                                                    pos[i, 2])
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
        if meshes is not None and edges:  # only a mesh is a wall of several elements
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
    group, touch, place = W.group, V.touch, V.place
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


@njit(forceinline=True, **INNER)
def _wall_contacts(S, T, W, ei, ew, r, dt, lo, hi, law):
    """The contact of each wall contact listed at k (lo <= k < hi) by ``_wall_hits``
    (sphere ``ei[k]``, element ``ew[k]``): its new history, force and torque on the sphere,
    in its rows ``r`` (a tuple of the wall list's rows). Vectorised, as
    ``_pair_contacts``; the same bits as one contact at a time."""
    vel, omg, wvel = S.vel.reshape(-1), S.omg.reshape(-1), W.wvel.reshape(-1)  # flat (``xyz``)
    rad, mass, mtype, wtype = S.rad, S.mass, S.mtype, W.wtype
    e_star, g_star, beta, mu_s, mu_r, types = flat_tables(T)
    eta_r = T.eta_r
    first = np.uint64(lo)
    for k in range(hi - lo):
        a = first + np.uint64(k)
        i, w = np.uint64(ei[a]), np.uint64(ew[a])
        delta, nx, ny, nz = r[W_DELTA][a], r[W_NORMAL][a], r[W_NORMAL + 1][a], r[W_NORMAL + 2][a]
        r_ci = rad[i] - delta
        oxi, oyi, ozi = xyz(omg, i)
        a0, a1, a2 = cross(oxi, oyi, ozi, nx, ny, nz)
        vx, vy, vz = xyz(vel, i)
        wx, wy, wz = xyz(wvel, w)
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
        c0, c1, c2 = cross(nx, ny, nz, f[15], f[16], f[17])
        r[W_TORQUE][a] = r_ci * c0 + f[3]
        r[W_TORQUE + 1][a] = r_ci * c1 + f[4]
        r[W_TORQUE + 2][a] = r_ci * c2 + f[5]


@njit(**NOALIAS, **INNER)
def _wall_contacts_standard(S, T, W, ei, ew, r, dt, lo, hi):
    _wall_contacts(S, T, W, ei, ew, r, dt, lo, hi, ROLL_STANDARD)


@njit(**NOALIAS, **INNER)
def _wall_contacts_cdt(S, T, W, ei, ew, r, dt, lo, hi):
    _wall_contacts(S, T, W, ei, ew, r, dt, lo, hi, ROLL_CDT)


@njit(**NOALIAS, **INNER)
def _wall_contacts_epsd(S, T, W, ei, ew, r, dt, lo, hi):
    _wall_contacts(S, T, W, ei, ew, r, dt, lo, hi, ROLL_EPSD)


def _law_wall_contacts(S, T, W, ei, ew, r, dt, lo, hi):
    """``_wall_contacts`` with the law of the tables' class, as ``_law_pair_contacts``."""
    raise NotImplementedError("compiled code only")


@overload(_law_wall_contacts, jit_options=NO_REFCOUNT)
def _law_wall_contacts_typed(S, T, W, ei, ew, r, dt, lo, hi):
    law_pass = {ROLL_STANDARD: _wall_contacts_standard, ROLL_CDT: _wall_contacts_cdt,
                ROLL_EPSD: _wall_contacts_epsd}[LAW_OF_TABLES[T.instance_class]]

    def impl(S, T, W, ei, ew, r, dt, lo, hi):
        law_pass(S, T, W, ei, ew, r, dt, lo, hi)
    return impl


@njit(inline="always")
def _wall_sums(W, ends, rows, lo, hi, force, torque, wall_load):
    """Add the forces and torques of the listed wall contacts lo:hi to their spheres, in list
    order, and their forces on the walls into ``wall_load[group]`` (zeroed first)."""
    group = W.group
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


@njit(**NO_REFCOUNT, **INNER)
def wall_forces(S, T, W, V, dt, WB, WX, force, torque, max_overlap, flags, fresh, shapes, meshes):
    """Add the forces of the wall elements on the spheres near them (``wall_chunk``; the
    wall book ``V``, see ``build_wall_book``), in ``FORCE_CHUNKS`` fixed chunks, those of
    the spheres (run in parallel by ``finish_forces_parallel``), each with its part
    ``WB = (scratch, parts, errors, load)``: their loads are summed into ``load`` (the
    force on each wall) in chunk order, and the first chunk's error is raised. ``WX``: the
    wall list (``wall_list``; ``fresh``: the last histories are in the book, not in its
    last rows; ``shapes``, ``meshes``: see ``wall_chunk``). The same bits on any thread count."""
    for c in range(FORCE_CHUNKS):
        wall_chunk(c, S, T, W, V, dt, WB, WX, force, torque, max_overlap, fresh, shapes, meshes)
    merge_wall_chunks(WB, flags)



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
def near_count(near):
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
def merge_wall_chunks(WB, flags):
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
def move_walls(W, dt, wall_shift):
    kind, geom, wvel = W.kind, W.geom, W.wvel
    for w in range(kind.shape[0]):
        points = 3 if kind[w] == TRIANGLE else 1
        for p in range(points):
            for k in range(3):
                geom[w, 3 * p + k] += dt * wvel[w, k]
        wall_shift[w] += dt * sqrt(wvel[w, 0] ** 2 + wvel[w, 1] ** 2 + wvel[w, 2] ** 2)

