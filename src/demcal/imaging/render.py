"""A simulated pile as a camera sees it from the side: an orthographic silhouette of the
spheres, dark on a light background, so that ``measure_repose_photo`` measures it exactly as
it measures a bench photo."""

from __future__ import annotations

import math

import numpy as np

PX_PER_MM = 8.0


def render_silhouette(position, radius, view: str | tuple[float, float] = "y",
                      px_per_mm: float = PX_PER_MM, margin_mm: float = 5.0) -> np.ndarray:
    """Gray image (rows down) of the spheres seen along the horizontal direction ``view``
    ("x", "y" or a vector (vx, vy)): spheres 0.1, background 0.9. The plate z = 0 is the
    image's bottom edge plus ``margin_mm``; image x runs along the horizontal axis normal to
    the view (right-handed with z up)."""
    from skimage.draw import disk

    pos = np.asarray(position, dtype=float).reshape(-1, 3) * 1e3
    rad = np.broadcast_to(np.asarray(radius, dtype=float) * 1e3, (pos.shape[0],))
    if isinstance(view, str):
        views = {"x": (1.0, 0.0), "y": (0.0, 1.0), "-x": (-1.0, 0.0), "-y": (0.0, -1.0)}
        if view not in views:
            raise ValueError(f"view = {view!r}: allowed x, y, -x, -y or a vector (vx, vy)")
        view = views[view]
    vx, vy = view
    norm = math.hypot(vx, vy)
    if norm == 0:
        raise ValueError("view: a non-zero horizontal vector is needed")
    vx, vy = vx / norm, vy / norm
    u = pos[:, 0] * vy - pos[:, 1] * vx  # image x: the view turned by -90 degrees
    lo, hi = float((u - rad).min()) - margin_mm, float((u + rad).max()) + margin_mm
    top = float((pos[:, 2] + rad).max()) + margin_mm
    width = math.ceil((hi - lo) * px_per_mm)
    height = math.ceil((top + margin_mm) * px_per_mm)
    image = np.full((height, width), 0.9)
    for ui, zi, ri in zip(u, pos[:, 2], rad, strict=True):
        rr, cc = disk(((top - zi) * px_per_mm, (ui - lo) * px_per_mm), ri * px_per_mm,
                      shape=image.shape)
        image[rr, cc] = 0.1
    return image


def image_repose_angle(position, radius, views=("y", "x"), px_per_mm: float = PX_PER_MM
                       ) -> dict:
    """The repose angle of a simulated pile by the photo method: a silhouette from each view
    (the paper's front and side photos), measured by ``measure_repose_photo`` with the band's
    foot raised to 1.5 diameters above the plate (above the single layer that runs out on
    it, as the slab method's toe). Returns {"by_view_deg": {view: (left, right)},
    "angle_deg": mean of all flanks}."""
    from demcal.imaging.photo import BAND, measure_repose_photo

    pos = np.asarray(position, dtype=float).reshape(-1, 3)
    rad = np.broadcast_to(np.asarray(radius, dtype=float), (pos.shape[0],))
    height = float((pos[:, 2] + rad).max())
    low = max(BAND[0], 1.5 * 2.0 * float(rad.mean()) / height)
    band = (min(low, 0.7), max(BAND[1], min(low, 0.7) + 0.1))
    by_view = {}
    for view in views:
        r = measure_repose_photo(render_silhouette(pos, rad, view, px_per_mm), band=band,
                                 pile="darker")
        by_view[view] = (r.left_deg, r.right_deg)
    flanks = [a for pair in by_view.values() for a in pair]
    return {"by_view_deg": by_view, "angle_deg": float(np.mean(flanks)), "band": band}
