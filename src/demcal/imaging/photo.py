"""The repose angle from a side photograph of a pile, as the paper measures its bench piles
(binarise, edge, least-squares flank lines, the slopes' angles, views averaged).

Steps of ``measure_repose_photo`` (each a scikit-image / scipy call where one exists):

1. Grayscale (``skimage.color``), values in [0, 1].
2. Separation: Otsu's threshold (``skimage.filters.threshold_otsu``) or the user's; uneven
   lighting is taken out first by dividing by a quadratic surface fitted to the background
   pixels of a first Otsu pass (twice), so a gradient across the photo does not move the
   edge. ``pile = "auto"`` takes as pile the class that is not the majority of the top row
   (the background above the heap); or say ``"darker"`` / ``"lighter"``.
3. The largest connected component (``skimage.measure.label``), holes filled, speckle opened
   away (``skimage.morphology``).
4. Camera roll: with ``horizontal = ((x0, y0), (x1, y1))``, two pixel points on the plate's
   edge, the outline is turned by the edge's angle so the plate is level.
5. Outer contour (``skimage.measure.find_contours``); base = the component's lowest row,
   height H = base - apex. Flank points: contour points whose height above the base lies in
   ``band`` (default 0.2-0.8 of H: the rounded top and the toe left out), left or right of
   the apex column; per flank the least-squares line height = a + b x, angle = atan |b|.
   A flank needs ``min_points`` contour points (default 10).

Angles are in degrees; with ``mm_per_px`` the pile's height and base width come in mm too.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import ndimage

from demcal.errors import ConfigError, DemcalError
from demcal.files import PHOTO_LIMIT, check_input_file

BAND = (0.2, 0.8)
MIN_POINTS = 10
MIN_PILE_FRACTION = 0.002  # of the image's pixels
# the most camera roll a horizon may correct: a side photo framed by eye is off level by a
# few degrees; a steeper line is something else in the photo (a post, the cylinder)
MAX_ROLL_DEG = 20.0


class PhotoError(DemcalError):
    """A photo that cannot be measured: not an image, no pile, flanks too short."""


@dataclass(frozen=True)
class PhotoAngle:
    """A measured photo: angles [deg], outline and fitted lines in level pixel coordinates
    (x right, y up, origin at the base under the apex), and the image-to-level transform."""

    left_deg: float
    right_deg: float
    angle_deg: float
    height_px: float
    base_width_px: float
    contour: np.ndarray  # (n, 2) level (x, y) of the outer contour
    left: tuple[np.ndarray, float, float]  # (points (m, 2), intercept, slope)
    right: tuple[np.ndarray, float, float]
    roll_deg: float
    frame: tuple[float, float, float]  # (apex column, base row, roll [rad]) in the image
    mm_per_px: float | None = None

    @property
    def height_mm(self) -> float | None:
        return None if self.mm_per_px is None else self.height_px * self.mm_per_px

    @property
    def base_width_mm(self) -> float | None:
        return None if self.mm_per_px is None else self.base_width_px * self.mm_per_px

    def to_image(self, points: np.ndarray) -> np.ndarray:
        """Level (x, y) points back to image (column, row)."""
        cx, base, roll = self.frame
        x, y = points[:, 0], points[:, 1]
        c, s = math.cos(roll), math.sin(roll)
        return np.column_stack([cx + c * x + s * y, base + s * x - c * y])


MAX_MEGAPIXELS = 100  # a 100 MP camera's photo; beyond it, a decompression bomb


def _check_pixels(path: Path) -> None:
    """Read the image's header only: refuse what is not an image, or too many pixels to
    decode (a small file can hold a huge image), before decoding it."""
    from PIL import Image

    try:
        with warnings.catch_warnings():  # PIL's own bomb warning: the cap below decides
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            with Image.open(path) as im:
                width, height = im.size
    except Image.DecompressionBombError:
        raise PhotoError(f"{path}: more than {2 * Image.MAX_IMAGE_PIXELS / 1e6:.0f} "
                         f"megapixels; at most {MAX_MEGAPIXELS} megapixels are read") from None
    except Exception as err:  # PIL raises many types for a non-image
        raise PhotoError(f"{path}: not an image ({type(err).__name__})") from None
    if width * height > MAX_MEGAPIXELS * 1e6:
        raise PhotoError(f"{path}: {width} x {height} pixels, {width * height / 1e6:.0f} "
                         f"megapixels; at most {MAX_MEGAPIXELS} megapixels are read")


def load_image(source) -> np.ndarray:
    """A grayscale float image in [0, 1] from a path or an array (gray, RGB or RGBA)."""
    import imageio.v3 as iio  # scikit-image's own reader, without its plugin search
    from skimage import color, util

    if isinstance(source, str | Path):
        path = Path(source)
        try:
            check_input_file(path, "a photo", PHOTO_LIMIT)
        except ConfigError as err:
            raise PhotoError(str(err)) from None
        _check_pixels(path)
        try:
            with warnings.catch_warnings():  # the size is checked above
                warnings.simplefilter("ignore")
                image = iio.imread(path, plugin="pillow")  # JPEG, PNG, TIFF, BMP
        except Exception as err:  # imageio / PIL raise many types for a non-image
            raise PhotoError(f"{path}: not an image ({type(err).__name__})") from None
    else:
        image = np.asarray(source)
    if image.ndim == 3 and image.shape[2] == 4:
        image = color.rgba2rgb(image)
    if image.ndim == 3 and image.shape[2] == 3:
        image = color.rgb2gray(image)
    if image.ndim != 2 or min(image.shape) < 16:
        raise PhotoError(f"image of shape {image.shape}: need a 2-D (gray) or RGB(A) photo "
                         "of at least 16 x 16 pixels")
    image = util.img_as_float(image)
    if not np.all(np.isfinite(image)):
        raise PhotoError("image: has non-finite pixels")
    return image


def pile_mask(image: np.ndarray, threshold: float | None = None, pile: str = "auto"
              ) -> np.ndarray:
    """The pile's pixels: the largest connected component of the pile class."""
    from skimage import filters, measure, morphology

    if pile not in ("auto", "darker", "lighter"):
        raise PhotoError(f"pile = {pile!r}: allowed auto, darker, lighter")
    if float(np.ptp(image)) == 0.0:
        raise PhotoError("image: uniform, no pile to separate from the background")
    work = image
    if threshold is None:
        for _ in range(2):  # flatten the lighting on the background, then threshold again
            t = filters.threshold_otsu(work)
            work = image / _background(image, _background_class(work > t))
        t = filters.threshold_otsu(work)
    else:
        if not 0.0 < threshold < 1.0:
            raise PhotoError(f"threshold = {threshold}: must be in (0, 1) (gray levels)")
        t = threshold
    light = work > t
    mask = {"auto": ~_background_class(light), "darker": ~light, "lighter": light}[pile]
    radius = max(1, min(image.shape) // 200)
    mask = ndimage.binary_opening(mask, morphology.disk(radius))
    labels = measure.label(mask, connectivity=2)
    if labels.max() == 0:
        raise PhotoError("no pile found (nothing separates from the background)")
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    biggest = labels == int(np.argmax(sizes))
    if biggest.sum() < MIN_PILE_FRACTION * image.size:
        raise PhotoError(f"no pile found (largest region {int(biggest.sum())} pixels, under "
                         f"{MIN_PILE_FRACTION:.1%} of the image)")
    return ndimage.binary_fill_holes(biggest)


def _background_class(light: np.ndarray) -> np.ndarray:
    """The background pixels of a two-class split: the majority class of the top row."""
    return light if light[0].mean() >= 0.5 else ~light


def _background(image: np.ndarray, where: np.ndarray) -> np.ndarray:
    """A quadratic surface fitted to the image over the pixels ``where`` (least squares on a
    subsample), normalised to mean 1, never below 0.05."""
    rows, cols = np.nonzero(where)
    if rows.size < 10:
        return np.ones_like(image)
    step = max(1, rows.size // 20000)
    r, c = rows[::step] / image.shape[0], cols[::step] / image.shape[1]
    a = np.column_stack([np.ones_like(r), r, c, r * r, r * c, c * c])
    coef, *_ = np.linalg.lstsq(a, image[rows[::step], cols[::step]], rcond=None)
    rr, cc = np.mgrid[0:image.shape[0], 0:image.shape[1]]
    rr, cc = rr / image.shape[0], cc / image.shape[1]
    surface = (coef[0] + coef[1] * rr + coef[2] * cc + coef[3] * rr * rr + coef[4] * rr * cc
               + coef[5] * cc * cc)
    return np.maximum(surface / max(float(surface.mean()), 1e-9), 0.05)


def horizon_roll(horizontal) -> float:
    """The camera roll [rad] of two pixel points on the plate's edge, ((x0, y0), (x1, y1)),
    in either order; a line steeper than ``MAX_ROLL_DEG`` is not a horizon."""
    (x0, y0), (x1, y1) = np.asarray(horizontal, dtype=float)
    given = f"(({x0:g}, {y0:g}), ({x1:g}, {y1:g}))"
    if x0 == x1 and y0 == y1:
        raise PhotoError(f"horizontal = {given}: two distinct points are needed")
    roll = math.atan2(y1 - y0, x1 - x0)  # image rows grow downwards
    if roll > math.pi / 2:  # given right to left: the same line
        roll -= math.pi
    elif roll <= -math.pi / 2:
        roll += math.pi
    if abs(math.degrees(roll)) > MAX_ROLL_DEG:
        raise PhotoError(f"horizontal = {given}: a line {abs(math.degrees(roll)):.1f} "
                         f"degrees off level; the plate's edge in a side photo is within "
                         f"{MAX_ROLL_DEG:g} degrees of it (give two points on that edge)")
    return roll


def measure_repose_photo(source, *, threshold: float | None = None, pile: str = "auto",
                         band: tuple[float, float] = BAND, horizontal=None,
                         mm_per_px: float | None = None,
                         min_points: int = MIN_POINTS) -> PhotoAngle:
    """Measure the repose angle of the pile in a side photo (a path or an array)."""
    from skimage import measure

    lo, hi = band
    if not 0.0 <= lo < hi <= 1.0:
        raise PhotoError(f"band = {band}: need 0 <= low < high <= 1 (fractions of the height)")
    if mm_per_px is not None and not mm_per_px > 0:
        raise PhotoError(f"mm_per_px = {mm_per_px}: must be > 0")
    image = load_image(source)
    mask = pile_mask(image, threshold, pile)
    roll = 0.0 if horizontal is None else horizon_roll(horizontal)
    contours = measure.find_contours(np.pad(mask, 1).astype(float), 0.5)
    outline = max(contours, key=len) - 1.0  # (row, col), unpadded
    rows, cols = outline[:, 0], outline[:, 1]
    # level frame: undo the roll about the image origin, y up
    c, s = math.cos(roll), math.sin(roll)
    x = c * cols + s * rows
    y = -(-s * cols + c * rows)
    base = float(y.min())
    apex = int(np.argmax(y))
    height = float(y[apex] - base)
    if height <= 0:
        raise PhotoError("no pile found (the region has no height)")
    cx = float(x[apex])
    level = np.column_stack([x - cx, y - base])
    # image (column, row) of the level origin, for drawing
    origin_col = c * cx - s * (-base)
    origin_row = s * cx + c * (-base)
    frame = (origin_col, origin_row, roll)
    h = level[:, 1] / height
    in_band = (h >= lo) & (h <= hi)
    flanks = []
    for side, pick in (("left", in_band & (level[:, 0] < 0)),
                       ("right", in_band & (level[:, 0] > 0))):
        pts = level[pick]
        if len(pts) < min_points:
            raise PhotoError(f"{side} flank too short to fit: {len(pts)} contour points in "
                             f"the band {lo:g}-{hi:g} of the height (need {min_points})")
        slope, intercept = np.polyfit(pts[:, 0], pts[:, 1], 1)
        flanks.append((pts, float(intercept), float(slope)))
    left_deg = math.degrees(math.atan(abs(flanks[0][2])))
    right_deg = math.degrees(math.atan(abs(flanks[1][2])))
    width = float(np.ptp(level[level[:, 1] <= 0.02 * height + 1.0, 0])) if len(level) else 0.0
    return PhotoAngle(left_deg, right_deg, 0.5 * (left_deg + right_deg), height, width,
                      level, flanks[0], flanks[1], math.degrees(roll), frame, mm_per_px)


def diagnostic_figure(source, result: PhotoAngle, title: str = "", ax=None):
    """The photo with the outline, the fitted flank lines and their angles drawn on it (into
    ``ax`` if given); the figure."""
    from matplotlib.figure import Figure

    image = load_image(source)
    if ax is None:
        fig = Figure(figsize=(7.0, 7.0 * image.shape[0] / image.shape[1] + 0.6),
                     layout="constrained")
        ax = fig.subplots()
    ax.imshow(image, cmap="gray", vmin=0, vmax=1)
    outline = result.to_image(result.contour)
    ax.plot(outline[:, 0], outline[:, 1], color="#f1c40f", lw=1.0)
    for name, (pts, a, b), deg in (("left", result.left, result.left_deg),
                                   ("right", result.right, result.right_deg)):
        xs = np.array([pts[:, 0].min(), pts[:, 0].max()])
        xs = np.array([xs[0] - 0.15 * np.ptp(xs), xs[1] + 0.15 * np.ptp(xs)])
        line = result.to_image(np.column_stack([xs, a + b * xs]))
        ax.plot(line[:, 0], line[:, 1], color="#e74c3c", lw=2.0)
        ax.annotate(f"{name} {deg:.1f}°", line.mean(axis=0),
                    xytext=(-40 if name == "left" else 40, -20), textcoords="offset points",
                    color="#e74c3c", fontsize=11, ha="center",
                    bbox={"facecolor": "white", "alpha": 0.7, "edgecolor": "none"})
    ax.set_title(f"{title}  angle {result.angle_deg:.2f}° (roll {result.roll_deg:.2f}°)")
    ax.set_axis_off()
    return ax.figure
