"""The refinement toward a target on a noisy analytic response with a known answer, and its
statistics against independent computations (statsmodels, scipy, direct inverses)."""

import math

import numpy as np
import pytest
import statsmodels.api as sm
from scipy import stats

from demcal.calibration.particle.base import interval_claims, verification_summary
from demcal.doe.designs import Factor, central_composite
from demcal.rsm.model import model_matrix
from demcal.rsm.refine import (
    STOP_BUDGET,
    STOP_TOLERANCE,
    Target,
    combined_half_width,
    contour_points,
    factor_interval,
    fit_runs,
    pick_batch,
    refine,
    refine_jointly,
    solve_targets,
)

FACTORS = (Factor("a", 0.25, 0.45), Factor("b", 0.25, 0.35), Factor("c", 0.05, 0.11))
ALPHA = 1.682
BOUNDS = [(-ALPHA, ALPHA)] * 3
SIGMA = 2.5  # about one simulated pile's scatter between seeds


def truth(x):
    """A quadratic like the paper's repose surface (coded units), mean 22 at the centre."""
    x = np.atleast_2d(x)
    return (22.0 - 0.5 * x[:, 0] + 0.7 * x[:, 1] + 3.0 * x[:, 2] + 0.4 * x[:, 1] ** 2
            - 0.3 * x[:, 2] ** 2 - 0.4 * x[:, 1] * x[:, 2])


def _start(rng, replicates=2):
    x = np.repeat(central_composite(FACTORS, "rotatable", 6).coded, replicates, axis=0)
    return x, truth(x) + rng.normal(0, SIGMA, len(x))


def test_the_interval_of_the_mean_is_statsmodels_ols_interval():
    rng = np.random.default_rng(3)
    x, y = _start(rng)
    surface = fit_runs(FACTORS, x, y)
    points = rng.uniform(-ALPHA, ALPHA, (7, 3))
    got = surface.mean_interval(points)
    terms = [(), *surface.terms]
    ols = sm.OLS(y, model_matrix(x, terms)).fit()
    ref = ols.get_prediction(model_matrix(points, terms))
    lo, hi = ref.conf_int(alpha=0.05).T
    np.testing.assert_allclose(got.mean, ref.predicted_mean, rtol=1e-10)
    np.testing.assert_allclose(got.standard_error, ref.se_mean, rtol=1e-9)
    np.testing.assert_allclose(got.low, lo, rtol=1e-9)
    np.testing.assert_allclose(got.high, hi, rtol=1e-9)
    assert got.df == ols.df_resid


@pytest.mark.slow
def test_refinement_stops_within_tolerance_and_its_interval_covers_the_truth():
    """20 independent refinements of a quadratic with Gaussian noise of 2.5: each stops on
    the tolerance (not the budget); the 95 % interval at its solution covers the true mean
    there in at least 16 of 20 (for a true 95 % interval, P(fewer) = 0.3 %), and the mean
    squared error of the solution's true mean is at most twice the mean squared standard
    error (chi-square on 20 df: P(> 2) < 0.5 %; an interval half as wide as it should be
    gives about 4)."""
    covered, added, err2, se2 = 0, [], [], []
    for seed in range(20):
        rng = np.random.default_rng(seed)
        x, y = _start(rng)
        r = refine(FACTORS, x, y, 22.5, lambda p, rng=rng: truth(p) + rng.normal(0, SIGMA,
                                                                              len(p)),
                   bounds=BOUNDS, budget=300, tolerance=0.5, batch=10)
        assert r.stopped == STOP_TOLERANCE and r.met and r.half_width <= 0.5
        assert r.solution.responses[0] == pytest.approx(22.5, abs=1e-3)
        error = truth(r.solution.coded)[0] - 22.5
        covered += abs(error) <= r.half_width
        err2.append(error ** 2)
        se2.append((r.half_width / stats.t.ppf(0.975, r.steps[-1].df)) ** 2)
        added.append(len(r.added))
        assert r.steps[-1].half_width == pytest.approx(r.half_width)
    assert covered >= 16
    assert np.mean(err2) / np.mean(se2) < 2.0
    assert max(added) < 300


def test_the_interval_of_the_mean_covers_at_its_level():
    """1,000 noisy CCDs: the 95 % interval at a fixed point covers the true mean in 93-97 %
    of them (binomial: 3 standard deviations)."""
    rng = np.random.default_rng(7)
    point = np.array([[0.3, -0.5, 0.8]])
    hits = 0
    for _ in range(1000):
        surface = fit_runs(FACTORS, *_start(rng, replicates=1))
        iv = surface.mean_interval(point)
        hits += iv.low[0] <= truth(point)[0] <= iv.high[0]
    assert 930 <= hits <= 970


def test_a_spent_budget_stops_the_refinement_and_says_so():
    rng = np.random.default_rng(1)
    x, y = _start(rng)
    calls = []

    def simulate(p):
        calls.append(len(p))
        return truth(p) + rng.normal(0, SIGMA, len(p))

    r = refine(FACTORS, x, y, 22.5, simulate, bounds=BOUNDS, budget=25, tolerance=0.05,
               batch=10)
    assert r.stopped == STOP_BUDGET and not r.met
    assert calls == [10, 10, 5] and len(r.added) == 25 and r.half_width > 0.05


def test_runs_the_simulator_rejects_are_left_out_but_counted():
    rng = np.random.default_rng(2)
    x, y = _start(rng)
    y[:4] = np.nan  # e.g. collapsed piles
    r = refine(FACTORS, x, y, 22.5, lambda p: np.full(len(p), np.nan), bounds=BOUNDS,
               budget=10, tolerance=0.01, batch=10)
    assert len(r.surface.response) == len(y) - 4
    assert np.isnan(r.added_response).all() and len(r.added) == 10


def test_each_pick_is_the_best_candidate_and_the_variance_update_is_exact():
    rng = np.random.default_rng(4)
    x, y = _start(rng, replicates=1)
    surface = fit_runs(FACTORS, x, y)
    terms = [(), *surface.terms]
    goal = np.array([[0.1, -0.2, 0.3]])
    candidates = rng.uniform(-1, 1, (15, 3))

    def variance(rows):  # unscaled variance of the fitted mean at goal, by a direct inverse
        m = model_matrix(rows, terms)
        f = model_matrix(goal, terms)[0]
        return f @ np.linalg.inv(m.T @ m) @ f

    picked = pick_batch(surface, goal, candidates, 3)
    rows = x
    for p in picked:
        brute = [variance(np.vstack([rows, c])) for c in candidates]
        assert variance(np.vstack([rows, p])) == pytest.approx(min(brute), rel=1e-9)
        rows = np.vstack([rows, p])


def test_contour_points_lie_on_the_target_contour_near_the_solution():
    rng = np.random.default_rng(5)
    surface = fit_runs(FACTORS, *_start(rng))
    x0 = np.array([0.0, 0.0, 0.2])
    x0[2] += (22.5 - surface.predict(x0[None, :])[0]) / 3.0  # near the contour
    pts = contour_points(surface, x0, 22.5, BOUNDS, 0.25)
    assert len(pts) == 5
    np.testing.assert_allclose(surface.predict(pts[1:]), 22.5, atol=1e-8)
    assert np.all(np.linalg.norm(pts[1:] - x0, axis=1) < 0.5)


def test_the_factor_interval_is_where_the_target_is_not_rejected():
    rng = np.random.default_rng(6)
    surface = fit_runs(FACTORS, *_start(rng, replicates=3))
    sol = np.array([0.0, 0.0, 0.0])
    sol[2] = (22.5 - surface.predict(sol[None, :])[0]) / 3.0
    exact = factor_interval(surface, sol, 2, Target(22.5), BOUNDS)
    bench = Target.of([21.0, 22.5, 24.0])  # se 0.866 on 2 df
    wider = factor_interval(surface, sol, 2, bench, BOUNDS)
    assert exact[0] < sol[2] < exact[1] and wider[0] < exact[0] and wider[1] > exact[1]
    assert not any(exact[2:])  # both ends inside the design
    # at each end |y_hat - t| meets t_q * se (a 4001-point grid over 2 alpha: one step)
    step = 2 * ALPHA / 4000
    for end, outward in ((exact[0], -step), (exact[1], step)):
        for z, inside in ((end, True), (end + outward, False)):
            p = sol.copy()
            p[2] = z
            iv = surface.mean_interval(p[None, :])
            met = abs(iv.mean[0] - 22.5) <= stats.t.ppf(0.975, iv.df) * iv.standard_error[0]
            assert met == inside


def test_a_target_of_repeats_has_their_standard_error():
    t = Target.of([21.0, 22.5, 24.0])
    assert t.value == 22.5 and t.standard_error == pytest.approx(1.5 / math.sqrt(3))
    lo, hi = t.interval()
    assert (lo, hi) == pytest.approx(stats.t.interval(0.95, 2, 22.5, 1.5 / math.sqrt(3)))
    assert Target.of(22.5).interval() == (22.5, 22.5)


def test_verification_is_a_measurement_of_the_mean():
    angles = [20.1, 23.4, 22.0, 25.2, 19.8]
    v = verification_summary(angles, 22.5)
    a = np.array(angles)
    ref = stats.t.interval(0.95, a.size - 1, a.mean(), stats.sem(a))
    assert v["ci95_deg"] == pytest.approx(list(ref))
    assert v["std_deg"] == pytest.approx(a.std(ddof=1))
    assert v["standard_error_deg"] == pytest.approx(stats.sem(a))
    assert v["target_in_ci"] is True
    assert v["relative_error_of_mean_percent"] == pytest.approx(100 * abs(a.mean() - 22.5)
                                                                / 22.5)
    assert verification_summary([30.0, 31.0, 30.5], 22.5)["target_in_ci"] is False


def test_the_total_interval_adds_the_targets_error_at_welch_satterthwaite_df():
    """se_fit 0.3 on 20 df, a target of 3 repeats with sd 1.2 (se 0.6928 on 2 df): the
    Welch-Satterthwaite df (0.09 + 0.48)^2 / (0.09^2 / 20 + 0.48^2 / 2) = 2.79, written out
    here, and scipy's t quantile there."""
    target = Target.of([21.3, 22.5, 23.7])
    se_t = 1.2 / math.sqrt(3)
    df = (0.3 ** 2 + se_t ** 2) ** 2 / (0.3 ** 4 / 20 + se_t ** 4 / 2)
    expected = stats.t.ppf(0.975, df) * math.hypot(0.3, se_t)
    assert combined_half_width(0.3, 20, target) == pytest.approx(expected, rel=1e-12)
    # an exact target: the fit's own t interval; infinite df: the normal's
    assert combined_half_width(0.3, 20, Target(22.5)) == pytest.approx(
        stats.t.ppf(0.975, 20) * 0.3, rel=1e-12)
    assert combined_half_width(0.3, math.inf, Target(22.5)) == pytest.approx(1.959964 * 0.3,
                                                                              rel=1e-6)


def test_what_a_set_may_claim_beside_its_interval():
    """The claims of a set: the total interval with the target's error, the information
    bound 1.96 sigma / sqrt(n), and for a target without repeats what 3 and 10 repeats of
    the simulated scatter would give (each written out from its definition)."""
    exact = interval_claims(22.4, 0.3, 20, Target(22.5), 2.5, 100)
    assert exact["total_half_width_deg"] == pytest.approx(stats.t.ppf(0.975, 20) * 0.3)
    assert exact["information_bound_deg"] == pytest.approx(1.96 * 2.5 / 10)
    for n in (3, 10):
        se_t = 2.5 / math.sqrt(n)
        df = (0.09 + se_t ** 2) ** 2 / (0.3 ** 4 / 20 + se_t ** 4 / (n - 1))
        assert exact["bench_repeats"][str(n)] == pytest.approx(
            stats.t.ppf(0.975, df) * math.hypot(0.3, se_t), rel=1e-9)
    assert "without the scatter of its repeats" in exact["target_note"]
    repeats = interval_claims(22.4, 0.3, 20, Target.of([21.3, 22.5, 23.7]), 2.5, 100)
    assert repeats["bench_repeats"] is None
    assert repeats["total_ci95_deg"] == pytest.approx(
        [22.4 - repeats["total_half_width_deg"], 22.4 + repeats["total_half_width_deg"]])
    assert repeats["total_half_width_deg"] > 3 * exact["total_half_width_deg"]


X_TRUE = np.array([0.2, -0.3, 0.4])  # the set where three responses meet their targets
SIGMAS = (SIGMA, 0.003, 0.01)


def three(x):
    """The quadratic angle, a rate along b and a restitution along a (coded units)."""
    x = np.atleast_2d(x)
    return np.column_stack([truth(x), 0.16 - 0.02 * x[:, 1] + 0.004 * x[:, 0],
                            0.45 + 0.08 * x[:, 0]])


def test_the_joint_solution_meets_every_target_nearest_the_centre():
    """Exact responses: the joint solution of three targets for three factors is the one
    point that meets them (X_TRUE), found from the quadratic fits of a CCD."""
    x = central_composite(FACTORS, "rotatable", 6).coded
    y = three(x)
    surfaces = [fit_runs(FACTORS, x, y[:, j]) for j in range(3)]
    sol = solve_targets(surfaces, three(X_TRUE)[0], BOUNDS)
    np.testing.assert_allclose(sol.coded, X_TRUE, atol=1e-5)
    assert sol.desirability == pytest.approx(1.0, abs=1e-6)


def test_joint_refinement_stops_within_every_tolerance_and_covers_the_truth():
    """6 joint refinements on noisy runs: each stops on the tolerances; the 95 % interval
    of each response at the solution covers that response's true mean there in at least 4
    of 6 (for a true 95 % interval P(fewer) = 0.2 %); the solution is the true set to
    within what the intervals allow (the restitution's +-0.015 is +-0.19 in a)."""
    tol = np.array([0.8, 0.003, 0.015])
    targets = three(X_TRUE)[0]
    covered = np.zeros(3, dtype=int)
    for seed in range(6):
        rng = np.random.default_rng(seed)
        x = np.repeat(central_composite(FACTORS, "rotatable", 6).coded, 2, axis=0)
        y = three(x) + rng.normal(0, SIGMAS, (len(x), 3))
        r = refine_jointly(FACTORS, x, y, targets,
                           lambda p, rng=rng: three(p) + rng.normal(0, SIGMAS, (len(p), 3)),
                           bounds=BOUNDS, budget=300, tolerances=tol, batch=10)
        assert r.met and np.all(r.half_width <= tol) and len(r.added) < 300
        true_there = three(r.solution.coded)[0]
        covered += np.abs(true_there - np.array(r.solution.responses)) <= r.half_width
        assert abs(r.solution.coded[0] - X_TRUE[0]) < 2 * 0.015 / 0.08
    assert np.all(covered >= 4), covered
