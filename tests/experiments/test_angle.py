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
