"""The repose angle of a pile of spheres, measured like the paper's angle tool "from the x, y,
-x and -y directions".

Rules, per direction u (a unit vector in the plate's plane, from the pile axis):

1. Slab: the spheres whose centres lie within ``slab_half_width`` (default 1.5 mean
   diameters) of the vertical plane through the axis along u, on the u side (r = (p - axis)
   . u > 0).
2. Outer surface profile: r binned in bins of ``bin_width`` (default one mean diameter); in
   each bin the highest sphere top, z + radius, above the plate.
3. Flank: from the cap's edge to the foot, both included. The cap is the rounded top: the
   bins, outward from the highest one, whose top lies within ``cap`` (default half a
   diameter) of the pile height H; its outermost bin starts the flank. The foot is the
   first bin beyond it whose top is at or below ``toe`` (default 1.25 diameters: the single
   layer that runs out on the plate has its tops at one diameter); it ends the flank, so a
   flank that steps down in terraces of whole layers, as a pile 3-4 spheres high does, is
   measured from its top edge to where it meets the plate's layer.
4. Angle = atan(-slope) of the least-squares line z = a + slope r over the flank bins'
   (bin centre, top); at least 3 bins are needed, otherwise the direction has no flank
   (a pile lower than cap + toe, e.g. a monolayer) and its angle is 0.

The result gives each direction, the mean and the spread (sample standard deviation).
On synthetic cones 7-24 diameters high (noise 0.1 d, 10 % of the spheres missing) the mean
is within 0.4 degree of the cone (tests/experiments/test_angle.py); on cones 4-12 diameters
high within 0.5 degree on average but up to 1.8 degrees for one cone: on a pile a few
spheres high the discreteness of its surface alone scatters the angle by degrees.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

DIRECTIONS = {"x": (1.0, 0.0), "y": (0.0, 1.0), "-x": (-1.0, 0.0), "-y": (0.0, -1.0)}
MIN_FLANK_BINS = 3
AZIMUTHS = 36  # the all-azimuth angle: every 10 degrees


@dataclass(frozen=True)
class ReposeAngle:
    """Angles in degrees; ``profiles[d]`` = (bin centres, tops, flank mask) of direction d,
    ``lines[d]`` = (intercept [m], slope) of its flank line top = a + slope r, or None."""

    by_direction: dict[str, float]
    mean: float
    std: float
    height: float  # pile height H [m]: the highest sphere top
    profiles: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]
    lines: dict[str, tuple[float, float] | None]


def repose_angle(position, radius, axis=(0.0, 0.0), plate_z: float = 0.0,
                 slab_half_width: float | None = None, bin_width: float | None = None,
                 cap: float | None = None, toe: float | None = None) -> ReposeAngle:
    """Measure the repose angle of the spheres at ``position`` (N, 3) [m] with ``radius``
    (N,) [m] on a plate at ``plate_z`` around the vertical ``axis`` (x, y); lengths
    default to multiples of the mean diameter d: slab 1.5 d, bins 1 d, cap 0.5 d, toe 1.25 d."""
    pos = np.asarray(position, dtype=float).reshape(-1, 3)
    rad = np.broadcast_to(np.asarray(radius, dtype=float), (pos.shape[0],))
    if pos.shape[0] == 0:
        raise ValueError("repose_angle: no particles")
    d = 2.0 * float(rad.mean())
    slab = 1.5 * d if slab_half_width is None else slab_half_width
    width = d if bin_width is None else bin_width
    cap = 0.5 * d if cap is None else cap
    toe = 1.25 * d if toe is None else toe
    top = pos[:, 2] + rad - plate_z
    height = float(top.max())
    rel = pos[:, :2] - np.asarray(axis, dtype=float)
    angles, profiles, lines = {}, {}, {}
    for name, u in DIRECTIONS.items():
        angles[name], profiles[name], lines[name] = _direction(rel, top, u, height, slab,
                                                               width, cap, toe)
    values = np.array(list(angles.values()))
    return ReposeAngle(angles, float(values.mean()), float(values.std(ddof=1)), height,
                       profiles, lines)


def azimuthal_repose_angle(position, radius, azimuths: int = AZIMUTHS, axis=(0.0, 0.0),
                           plate_z: float = 0.0, d: float | None = None) -> float:
    """The mean of the flank angles of ``azimuths`` equally spaced directions (degrees),
    each measured as ``repose_angle`` measures x, y, -x and -y, lengths from ``d`` (default
    the mean sphere diameter; a clump pile: its grains'). A cone has one angle at every
    azimuth, so the mean estimates the same angle as the four directions, with less
    scatter from the pile's discreteness; slabs of neighbouring azimuths overlap, so the
    directions are not independent."""
    pos = np.asarray(position, dtype=float).reshape(-1, 3)
    rad = np.broadcast_to(np.asarray(radius, dtype=float), (pos.shape[0],))
    if pos.shape[0] == 0:
        raise ValueError("repose_angle: no particles")
    if azimuths < 4:
        raise ValueError(f"azimuthal_repose_angle: azimuths {azimuths}; at least 4")
    d = 2.0 * float(rad.mean()) if d is None else d
    top = pos[:, 2] + rad - plate_z
    height = float(top.max())
    rel = pos[:, :2] - np.asarray(axis, dtype=float)
    turns = 2.0 * math.pi * np.arange(azimuths) / azimuths
    return float(np.mean([_direction(rel, top, (math.cos(t), math.sin(t)), height, 1.5 * d,
                                     d, 0.5 * d, 1.25 * d)[0] for t in turns]))


def _direction(rel, top, u, height, slab, width, cap, toe):
    """One direction's angle (degrees, 0 without a flank), profile and flank line."""
    ux, uy = u
    r = rel[:, 0] * ux + rel[:, 1] * uy
    off = -rel[:, 0] * uy + rel[:, 1] * ux
    pick = (np.abs(off) <= slab) & (r > 0.0)
    centres, tops = _profile(r[pick], top[pick], width)
    flank = _flank(tops, height, cap, toe)
    if flank.sum() < MIN_FLANK_BINS:
        return 0.0, (centres, tops, flank), None
    slope, intercept = np.polyfit(centres[flank], tops[flank], 1)
    return (math.degrees(math.atan(max(-slope, 0.0))), (centres, tops, flank),
            (float(intercept), float(slope)))


def _profile(r: np.ndarray, top: np.ndarray, width: float) -> tuple[np.ndarray, np.ndarray]:
    """Per bin of r (from 0), its centre and the highest top; empty bins are left out."""
    if r.size == 0:
        return np.zeros(0), np.zeros(0)
    k = np.floor(r / width).astype(np.int64)
    tops = np.full(k.max() + 1, -np.inf)
    np.maximum.at(tops, k, top)
    keep = np.isfinite(tops)
    centres = (np.arange(tops.size) + 0.5) * width
    return centres[keep], tops[keep]


def _flank(tops: np.ndarray, height: float, cap: float, toe: float) -> np.ndarray:
    """The flank bins: from the outermost bin of the cap (top within ``cap`` of the pile
    height, searching outward from the highest bin) to the foot, the first bin beyond it
    whose top is at or below ``toe``, both included."""
    flank = np.zeros(tops.size, dtype=bool)
    if tops.size == 0:
        return flank
    start = int(np.argmax(tops))
    for b in range(start, tops.size):
        if tops[b] <= toe:
            break
        if tops[b] >= height - cap:
            start = b
    for b in range(start, tops.size):
        flank[b] = True
        if tops[b] <= toe:
            break
    return flank
