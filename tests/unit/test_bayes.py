"""The bayes method's parts against independent references: the posterior sampler against
an analytic posterior, the batch criterion's variance update against a Gaussian-process
refit with the kernel held, and the whole method on cheap noisy analytic responses with
known parameters (coverage, two responses narrowing two parameters, one response leaving
a ridge)."""

import numpy as np
import pytest
from scipy import stats

from demcal.bayes import Response, Surrogate, calibrate, sample_posterior
from demcal.bayes.sequential import Feasible, condition, pick_batch
from demcal.errors import ConfigError
from demcal.rsm.refine import Target


def test_the_posterior_of_a_linear_gaussian_case_is_the_analytic_one():
    """mean(theta) = 2 theta with sd 0.2, target 0.5 +- 0.1: the posterior of theta is
    N(0.25, sqrt(0.2^2 + 0.1^2) / 2); truncation by [-1, 1] is 7 sd away (negligible).
    Tolerances: the Sobol quadrature's error on 2^16 points is ~1e-4 of the scale."""
    post = sample_posterior([lambda x: (2 * x[:, 0], np.full(len(x), 0.2))],
                            [Target(0.5, 0.1)], [(-1.0, 1.0)], seed=3)
    sd = np.hypot(0.2, 0.1) / 2
    assert post.mean[0] == pytest.approx(0.25, abs=1e-3)
    assert post.std[0] == pytest.approx(sd, rel=5e-3)
    np.testing.assert_allclose(post.ci95[0], 0.25 + np.array([-1, 1]) * 1.959964 * sd,
                               atol=2e-3)
    draws = post.samples[:, 0]  # 4000 draws: their mean within 4 standard errors
    assert abs(draws.mean() - 0.25) < 4 * sd / np.sqrt(len(draws))


def test_a_target_from_few_repeats_has_students_tails():
    """Exact surrogate (sd 0): the posterior of theta (mean(theta) = theta) is the target's
    t distribution with 2 degrees of freedom, scale 0.1, truncated to [-1, 1] (10 scales:
    the t's heavy tails put 1 % beyond); its 97.5 % quantile from scipy's t, 0.392 (the
    normal's would be 0.196)."""
    post = sample_posterior([lambda x: (x[:, 0], np.zeros(len(x)))], [Target(0.0, 0.1, 2.0)],
                            [(-1.0, 1.0)], seed=0)
    t = stats.t(2, scale=0.1)
    expected = t.ppf(t.cdf(-1.0) + 0.975 * (t.cdf(1.0) - t.cdf(-1.0)))
    assert post.quantile(0.975)[0] == pytest.approx(expected, rel=0.01)


def test_the_batch_criterion_lowers_the_variance_as_a_refit_with_the_kernel_held_does():
    """After picking runs, the variance of the mean the criterion believes equals that of
    scikit-learn's process refitted on the runs plus the picked points, hyperparameters
    held (the variance does not depend on the values at the new points)."""
    from sklearn.gaussian_process import GaussianProcessRegressor

    rng = np.random.default_rng(0)
    x = rng.uniform(-1, 1, (20, 2))
    y = 3 * x[:, 0] - x[:, 1] ** 2 + rng.normal(0, 0.5, 20)
    s = Surrogate.fit(x, y, seed=0)
    resp = [Response("y", Target(0.0), 0.5)]
    chosen = np.array([0.1, -0.2])
    picked = pick_batch([s], resp, chosen, 3, Feasible(x, np.ones(20, bool)), seed=1)
    # the criterion's update (``condition``), replayed on the points it picked
    probe = np.vstack([chosen, rng.uniform(-1, 1, (5, 2))])
    z = np.vstack([probe, picked])
    cov = s.latent_cov(z)
    for i in range(len(probe), len(z)):
        condition(cov, i, s.noise_var)
    # the refit: the fitted kernel held, on standardised values as the fit used
    scale = s.gp._y_train_std
    held = GaussianProcessRegressor(s.gp.kernel_, optimizer=None, normalize_y=False)
    held.fit(np.vstack([x, picked]), np.zeros(len(x) + len(picked)))
    _, sd = held.predict(probe, return_std=True)
    latent = (sd ** 2 - s.gp.kernel_.k2.noise_level) * scale ** 2
    np.testing.assert_allclose(np.diag(cov)[:len(probe)], latent, rtol=1e-6, atol=1e-9)
    assert np.all(np.diag(cov)[:len(probe)] < np.diag(s.latent_cov(probe)))


TRUE = np.array([0.3, -0.4])  # the known parameters, coded


def _problem(kind: str, seed: int, noise: float = 1.0):
    """Noisy analytic responses over two coded parameters and their bench targets at TRUE
    (each measured with a standard error of 0.2)."""
    fns = {"separate": [lambda t: 20 + 5 * t[:, 0], lambda t: 10 + 4 * t[:, 1]],
           "ridge": [lambda t: 20 + 4 * t[:, 0] + 4 * t[:, 1]]}[kind]
    rng = np.random.default_rng([seed, 7])
    bench = rng.normal(0, 0.2, len(fns))
    responses = [Response(f"y{j}", Target(float(f(TRUE[None])[0] + bench[j]), 0.2), 0.3)
                 for j, f in enumerate(fns)]

    def simulate(points):
        values = np.column_stack([f(points) + rng.normal(0, noise, len(points)) for f in fns])
        return values, np.ones(len(points), bool)
    return responses, simulate


REPLICATIONS = 20


@pytest.mark.slow
def test_two_responses_on_two_parameters_narrow_both_and_cover_the_truth():
    """20 calibrations, each on its own noise and bench errors: 40 intervals of 95 %. An
    honest posterior misses about 2; 7 or more misses has probability 0.3 % for an honest
    one (binomial), and 69 % for one whose intervals cover only 80 %."""
    misses, widths, errors = 0, [], []
    for seed in range(REPLICATIONS):
        responses, simulate = _problem("separate", seed)
        r = calibrate(responses, 2, simulate, initial=8, batch=2, budget=20, seed=seed)
        lo, hi = r.posterior.ci95.T
        misses += int(np.sum((TRUE < lo) | (TRUE > hi)))
        widths.append(hi - lo)
        errors.append(r.chosen - TRUE)
    assert stats.binom.sf(misses - 1, 2 * REPLICATIONS, 0.05) > 0.003, f"{misses} misses"
    # each response pins its parameter: the prior's 95 % interval spans 1.9 coded, one
    # response's ridge over 1.2 (below); each interval here under half the range, 1.0
    assert np.median(widths, axis=0).max() < 1.0, np.median(widths, axis=0)
    # the chosen point is where both responses meet their targets: the truth, within that
    assert np.sqrt(np.mean(np.square(errors), axis=0)).max() < 0.15


@pytest.mark.parametrize("seed", [0, 1])
def test_one_response_leaves_a_ridge_wide_along_it_narrow_across(seed):
    """y = 20 + 4 (t1 + t2): only t1 + t2 is identified. The posterior must keep both
    marginals wide (the ridge t1 + t2 = -0.1 crosses most of the box) and cover the truth,
    while across the ridge it is narrow."""
    responses, simulate = _problem("ridge", seed)
    r = calibrate(responses, 2, simulate, initial=8, batch=2, budget=24, seed=seed)
    post = r.posterior
    for j in range(2):
        lo, hi = post.ci95[j]
        assert lo <= TRUE[j] <= hi
        assert hi - lo > 1.2, f"parameter {j}: {lo:.3f}-{hi:.3f} is narrower than the ridge"
    across = post.samples.sum(axis=1) / np.sqrt(2)  # the coordinate the data pin
    along = (post.samples[:, 0] - post.samples[:, 1]) / np.sqrt(2)
    assert abs(np.mean(across) - TRUE.sum() / np.sqrt(2)) < 0.15
    # along: the ridge crosses the box over 2.69 coded units, a uniform spread of sd 0.78;
    # a posterior that made a peak of it would be far narrower than half that
    assert np.std(along) > 0.4
    assert np.std(across) < 0.5 * np.std(along)


def test_the_stop_rule_and_the_budget():
    """Little noise and a loose tolerance: it stops on the tolerance, early; much noise and
    a tight one: it spends exactly the budget and says so."""
    responses, simulate = _problem("separate", 0, noise=0.05)
    loose = [Response(r.name, r.target, 1.0) for r in responses]
    r = calibrate(loose, 2, simulate, initial=8, batch=2, budget=40, seed=0)
    assert r.stopped == "tolerance" and len(r.x) < 40 and np.all(r.half_width <= 1.0)
    responses, simulate = _problem("separate", 0, noise=3.0)
    tight = [Response(x.name, x.target, 0.05) for x in responses]
    r = calibrate(tight, 2, simulate, initial=8, batch=3, budget=20, seed=0)
    assert r.stopped == "budget" and len(r.x) == 20 and not r.met


def test_same_seed_same_runs_and_answer():
    out = []
    for _ in range(2):
        responses, simulate = _problem("separate", 5)
        r = calibrate(responses, 2, simulate, initial=8, batch=2, budget=16, seed=5)
        out.append((r.x, r.chosen, r.posterior.mean))
    for a, b in zip(*out, strict=True):
        np.testing.assert_array_equal(a, b)


def test_where_runs_ran_flat_nothing_is_chosen_and_the_posterior_is_zero():
    """Runs with t1 < -0.3 'run flat' (ruled out); the response alone would put its target
    contour at t1 = -0.6, inside that region, and at t1 = 0.6 too (a valley): the method
    must choose and believe only the feasible branch."""
    rng = np.random.default_rng(0)

    def simulate(points):
        y = 20 + 10 * (np.abs(points[:, 0]) - 0.6) + rng.normal(0, 0.3, len(points))
        return y[:, None], points[:, 0] >= -0.3

    r = calibrate([Response("y", Target(20.0, 0.1), 0.3)], 2, simulate, initial=12,
                  batch=2, budget=28, seed=0)
    assert r.chosen[0] > -0.3 and abs(r.chosen[0] - 0.6) < 0.1
    ruled_out = r.posterior.points[:, 0] < -0.35
    assert r.posterior.weights[ruled_out].sum() < 0.01


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"initial": 2}, "initial 2 (3 or more"),
    ({"initial": 12, "budget": 10},
     "initial 12 (3 or more, its 15 start runs within the budget 10)"),
    ({"batch": 0}, "batch 0 (>= 1)"),
])
def test_bad_settings_are_clear_errors(kwargs, message):
    responses, simulate = _problem("separate", 0)
    settings = {"initial": 8, "batch": 2, "budget": 20, **kwargs}
    with pytest.raises(ConfigError, match=message.replace("(", r"\(").replace(")", r"\)")):
        calibrate(responses, 2, simulate, **settings)
