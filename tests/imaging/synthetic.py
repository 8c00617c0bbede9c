"""Synthetic side photos of heaps of known angle: a cone with a rounded top and a spreading
toe on a plate, a textured background, uneven lighting, noise and a camera roll."""

import math

import numpy as np
from scipy import ndimage


def heap_photo(angle_deg, width=900, height=600, seed=0, roll_deg=0.0, dark=True,
               gradient=0.35, noise=0.03, texture=0.08, rgb=True, right_deg=None):
    """(image, plate edge points ((x0, y0), (x1, y1)) in the rolled image). The heap's flanks
    have slope tan(angle) (the right one tan(right_deg) if given) between the top's rounding
    and the toe."""
    rng = np.random.default_rng(seed)
    rows, cols = np.mgrid[0:height, 0:width].astype(float)
    plate_row = 0.78 * height
    cx = 0.5 * width + rng.uniform(-20, 20)
    t_left = math.tan(math.radians(angle_deg))
    t_right = math.tan(math.radians(angle_deg if right_deg is None else right_deg))
    t = np.where(cols < cx, t_left, t_right)
    apex = min(0.6 * height, 0.42 * width * min(t_left, t_right))  # heap height in pixels
    x = np.abs(cols - cx)
    surface = apex - t * x  # height of the cone above the plate
    cap = 0.08 * apex  # rounded top: a parabola over the last 8 % of the height
    x_cap = cap / t
    top = np.where(x < x_cap, apex - cap + cap * (1 - (x / x_cap) ** 2) * 0.5, surface)
    top = np.where(x < x_cap, np.maximum(top, apex - cap - t * (x - x_cap)), top)
    toe = 0.06 * apex  # the toe: the flank runs out on the plate
    top = np.where(surface < toe, toe * np.exp((surface - toe) / toe), top)
    z = plate_row - rows  # height above the plate
    heap = (z >= 0) & (z <= top)
    # background: light, textured, with a plate strip a little darker than it
    back = 0.8 + texture * ndimage.gaussian_filter(rng.normal(size=(height, width)), 3) * 6
    back = np.where((rows > plate_row) & (rows < plate_row + 0.05 * height), back - 0.12, back)
    image = np.where(heap, 0.22 + 0.05 * rng.normal(size=heap.shape), back)
    if not dark:
        image = np.where(heap, 0.95, back - 0.35)
    light = 1.0 - gradient * (cols / width) + 0.5 * gradient * (rows / height)
    image = np.clip(image * light / light.mean() + noise * rng.normal(size=image.shape), 0, 1)
    edge = np.array([[0.1 * width, plate_row], [0.9 * width, plate_row]])
    if roll_deg:
        from skimage.transform import rotate

        image = rotate(image, roll_deg, center=(cx, plate_row), mode="edge")
        # skimage turns the image counter-clockwise by roll_deg about (col, row) = center
        a = math.radians(roll_deg)
        d = edge - [cx, plate_row]
        edge = np.column_stack([cx + math.cos(a) * d[:, 0] + math.sin(a) * d[:, 1],
                                plate_row - math.sin(a) * d[:, 0] + math.cos(a) * d[:, 1]])
    if rgb:
        image = np.stack([image, 0.95 * image, 0.9 * image], axis=-1)
    return image, tuple(map(tuple, edge))
