"""The particle stage's rules on their own: which piles count as collapsed, how the CCD is
moved off the cliff, and the optimum that is the target contour's point nearest the
centre (against the analytic nearest point of a plane)."""

import numpy as np
import pytest

from demcal.calibration.particle.base import Pile, collapsed
from demcal.calibration.particle.chain import standing_region
from demcal.doe.designs import Design, Factor, central_composite, steepest_ascent
from demcal.rsm import Goal, climb_levels, fit_response_surface, optimise


def test_a_pile_without_a_flank_in_some_direction_iscollapsed():
    standing = {"repose_angle_by_direction_deg": {"x": 21.0, "y": 23.5, "-x": 19.2, "-y": 22.0}}
    assert not collapsed(standing)
    assert collapsed({"repose_angle_by_direction_deg": {"x": 8.0, "y": 0.0, "-x": 5.0,
                                                         "-y": 3.0}})
    assert collapsed({**standing, "repose_angle_image_error": "no flank to photograph"})


def _piles(angles_by_level):
    return [[Pile("particle_ascent", {}, j, j, f"{i}-{j}", a, a == 0.0)
             for j, a in enumerate(level)] for i, level in enumerate(angles_by_level)]


def test_the_ccd_moves_off_the_cliff_only_when_its_low_levelcollapsed():
    path = steepest_ascent([("restitution", 0.15, 0.75), ("static_friction", 0.20, 0.50),
                            ("rolling_friction", 0.02, 0.20)], 5)
    angles = [[0.0, 0.0], [0.0, 19.5], [24.0, 25.0], [30.0, 31.0], [35.0, 36.0]]
    best, factors = climb_levels(path, [np.mean(a) for a in angles], 22.5)
    assert best == 2
    moved, note = standing_region(path, _piles(angles), best, factors)
    for f, m, level in zip(factors, moved, path.actual[best], strict=True):
        assert m.high == f.high and m.low == pytest.approx(0.5 * (f.low + level))
    assert "1 of 2 piles of level 2 collapsed" in note
    angles[1] = [18.0, 19.5]
    assert standing_region(path, _piles(angles), best, factors) is None


def _nearest_by_brute_force(surface, target):
    """The point of the fitted quadratic's target contour nearest the origin: on a fine
    (a, b) grid, c solved in closed form (the root nearest c = 0), the nearest kept."""
    k = surface.coefficients_coded()
    a, b = np.meshgrid(np.linspace(-1, 1, 801), np.linspace(-1, 1, 801))
    qa = k["c^2"]
    qb = k["c"] + k["a*c"] * a + k["b*c"] * b
    qc = (k["Intercept"] + k["a"] * a + k["b"] * b + k["a*b"] * a * b + k["a^2"] * a * a
          + k["b^2"] * b * b - target)
    disc = np.sqrt(qb * qb - 4 * qa * qc)
    roots = np.stack([(-qb + disc) / (2 * qa), (-qb - disc) / (2 * qa)])
    c = np.take_along_axis(roots, np.abs(roots).argmin(axis=0)[None], axis=0)[0]
    i = np.nanargmin(a * a + b * b + c * c)
    return np.array([a.flat[i], b.flat[i], c.flat[i]])


def test_the_optimum_is_the_target_contours_point_nearest_the_centre():
    """A noisy CCD's quadratic: every multi-start lands somewhere on its target contour
    (each only to the optimiser's tolerance); the rule must pick the contour's point
    nearest the centre, found here by brute force."""
    factors = tuple(Factor(n, 0.0, 1.0) for n in "abc")
    x = np.repeat(central_composite(factors, "rotatable", 6).coded, 2, axis=0)
    rng = np.random.default_rng(1)
    y = 22 - 0.5 * x[:, 0] + 0.7 * x[:, 1] + 3.0 * x[:, 2] + rng.normal(0, 2.5, len(x))
    surface = fit_response_surface(Design("ccd", factors, x), y)
    expected = _nearest_by_brute_force(surface, 22.5)
    bounds = [(-1.682, 1.682)] * 3
    for seed in range(3):
        best = optimise([surface], [Goal("target", float(y.min()), float(y.max()),
                                         target=22.5)], bounds, seed=seed)[0]
        np.testing.assert_allclose(best.coded, expected, atol=5e-3)  # the grid's step: 2.5e-3
