"""The repose-angle measurement on synthetic cones of known angle, before it is trusted on
simulated piles."""

import math

import numpy as np
import pytest

from demcal.experiments import repose_angle
from demcal.experiments.angle import azimuthal_repose_angle

D = 7.1e-3


def cone(angle_deg, base=0.2, seed=0, noise=0.1, missing=0.1, spacing=0.9):
    """Spheres of diameter D filling a cone of ``angle_deg`` and base radius ``base`` on the
    plate z = 0: a lattice broken by uniform jitter, every sphere's top under the cone
    surface, then Gaussian noise (``noise`` D) and a fraction ``missing`` left out."""
    rng = np.random.default_rng(seed)
    t = math.tan(math.radians(angle_deg))
    height = base * t
    g = np.arange(-base, base + D, spacing * D)
    x, y, z = np.meshgrid(g, g, np.arange(D / 2, height, spacing * D), indexing="ij")
    p = np.stack([x.ravel(), y.ravel(), z.ravel()], 1)
    p += rng.uniform(-0.5, 0.5, p.shape) * spacing * D
    rho = np.hypot(p[:, 0], p[:, 1])
    p = p[(p[:, 2] + D / 2 <= height - rho * t) & (p[:, 2] >= D / 2)]
    p += rng.normal(0.0, noise * D, p.shape)
    p = p[rng.random(len(p)) > missing]
    return p, np.full(len(p), D / 2)


@pytest.mark.parametrize("angle", [15.0, 22.5, 30.0, 40.0])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_synthetic_cones_are_recovered_within_half_a_degree(angle, seed):
    measured = repose_angle(*cone(angle, seed=seed))
    assert measured.mean == pytest.approx(angle, abs=0.5)
    assert set(measured.by_direction) == {"x", "y", "-x", "-y"}
    assert all(abs(a - angle) < 2.0 for a in measured.by_direction.values())


def test_a_monolayer_has_no_flank():
    g = np.arange(-0.05, 0.05, D)
    x, y = np.meshgrid(g, g)
    p = np.stack([x.ravel(), y.ravel(), np.full(x.size, D / 2)], 1)
    assert repose_angle(p, D / 2).mean == 0.0


def test_the_pile_axis_may_be_off_centre():
    p, r = cone(30.0, seed=4)
    shifted = repose_angle(p + np.array([0.03, -0.02, 0.0]), r, axis=(0.03, -0.02))
    assert shifted.mean == pytest.approx(repose_angle(p, r).mean, abs=1e-9)


def test_no_particles_is_an_error():
    with pytest.raises(ValueError, match="no particles"):
        repose_angle(np.zeros((0, 3)), 0.001)


def test_each_flank_line_gives_its_angle():
    measured = repose_angle(*cone(30.0, seed=5))
    for name, (intercept, slope) in measured.lines.items():
        assert math.degrees(math.atan(-slope)) == pytest.approx(measured.by_direction[name])
        assert 0 < intercept <= measured.height + D


@pytest.mark.parametrize("angle", [15.0, 22.5, 30.0, 40.0])
def test_the_all_azimuth_angle_recovers_the_cone_and_scatters_less(angle):
    """A cone has one angle at every azimuth: the mean over 36 recovers it as the four
    directions do (half a degree), and its error from cone to cone (12 noisy cones)
    is smaller than theirs, the reason to calibrate on it."""
    four, every = [], []
    for seed in range(12):
        p, r = cone(angle, seed=seed)
        four.append(repose_angle(p, r).mean - angle)
        every.append(azimuthal_repose_angle(p, r) - angle)
    assert np.mean(every) == pytest.approx(0.0, abs=0.5)
    assert np.std(every) < np.std(four)


def test_the_all_azimuth_angle_of_four_azimuths_is_the_four_directions():
    p, r = cone(30.0, seed=6)
    assert azimuthal_repose_angle(p, r, azimuths=4) == pytest.approx(repose_angle(p, r).mean,
                                                                     abs=1e-9)
    with pytest.raises(ValueError, match="at least 4"):
        azimuthal_repose_angle(p, r, azimuths=3)


def terraced(angle_deg, layers, apex=0.5, turn=0.0):
    """A pile of ``layers`` whole layers of touching spheres (a square lattice turned by
    ``turn`` rad), layer k's tops at k D, its centres out to where the cone of
    ``angle_deg`` with its apex (layers + apex) D above the plate passes that height: the
    corners of the steps lie on the cone, as on a pile a few spheres high."""
    t = math.tan(math.radians(angle_deg))
    height = (layers + apex) * D
    g = np.arange(-height / t - D, height / t + D, D) + 0.5 * D
    x, y = np.meshgrid(g, g, indexing="ij")
    x, y = math.cos(turn) * x - math.sin(turn) * y, math.sin(turn) * x + math.cos(turn) * y
    rho = np.hypot(x, y)
    steps = []
    for k in range(1, layers + 1):
        inside = rho <= (height - k * D) / t
        steps.append(np.column_stack([x[inside], y[inside],
                                      np.full(np.count_nonzero(inside), (k - 0.5) * D)]))
    p = np.concatenate(steps)
    return p, np.full(len(p), D / 2)


@pytest.mark.parametrize("layers", [4, 5])
def test_a_terraced_pile_is_measured_from_its_top_step_to_the_plate_layer(layers):
    """Piles of 4 and 5 whole layers, 22.5 deg (SN29's piles top out at 3.3 diameters).
    Every direction's flank runs from the edge of its cap (the steps within half a
    diameter of its highest) down to the first bin of the layer on the plate (top D),
    the terrace rule of ``angle.py``. Over 24 alignments of the steps with the bins (8 turns
    of the lattice, 3 heights of the apex) the all-azimuth angle's mean is within 0.5 deg
    of the cone (measured 0.00 and +0.05): a bias of the estimator moves a calibrated
    angle one for one, and the default campaign states +-0.5 deg. One pile's angle is
    within 2 deg (measured up to 1.7): a staircase of steps d high sampled in bins d wide
    deviates from its corner line by a sawtooth of sd d / sqrt(12), which on a flank of
    5-6 bins scatters one direction's slope by about 3 deg, 36 azimuths by about 1."""
    errors = []
    for apex in (0.25, 0.5, 0.75):
        for turn in np.linspace(0.0, math.pi / 2, 8, endpoint=False):
            p, r = terraced(22.5, layers, apex, turn)
            measured = repose_angle(p, r)
            for _, tops, flank in measured.profiles.values():
                run = tops[flank]
                assert run[0] >= tops.max() - 0.5 * D  # from the cap's edge
                assert np.all(run[1:-1] > 1.25 * D) and run[-1] == pytest.approx(D)
            errors.append(azimuthal_repose_angle(p, r) - 22.5)
    assert abs(np.mean(errors)) < 0.5, np.mean(errors)
    assert np.abs(errors).max() < 2.0, np.abs(errors).max()


@pytest.mark.parametrize("height", [3.5, 4.0, 5.0])
def test_low_rough_cones_are_recovered_within_the_calibrations_half_width(height):
    """24 rough cones (noise 0.1 d, 10 % missing) of 22.5 deg whose apex stands 3.5, 4 and
    5 diameters above the plate (tops 3.1, 3.6 and 4.6 d; SN29's piles at the paper's set
    top out at 3.3 d). The claim: the all-azimuth angle's bias is no larger than the
    default campaign's half-width, 0.5 deg; it fails when the 24 cones' mean error exceeds
    that by 2.5 of its standard errors (measured -0.82, -0.55, -0.62 deg, standard errors
    0.32, 0.25, 0.15; over 48 cones -0.56, -0.35, -0.50: the estimator reads low by about
    half a degree on piles this low, docs/validation.md). Its scatter is below the 4-flank
    angle's. Lower cones leave too short a flank: at 3 d the 4-flank angle misses
    a 22.5 deg cone by -3.5 deg on average and a 30 deg one by -15 (docs/validation.md)."""
    base = height * D / math.tan(math.radians(22.5))
    four, every = [], []
    for seed in range(24):
        p, r = cone(22.5, base=base, seed=seed)
        four.append(repose_angle(p, r).mean - 22.5)
        every.append(azimuthal_repose_angle(p, r) - 22.5)
    se = np.std(every, ddof=1) / np.sqrt(len(every))
    assert abs(np.mean(every)) < 0.5 + 2.5 * se, (np.mean(every), se)
    assert np.std(every) < np.std(four)
