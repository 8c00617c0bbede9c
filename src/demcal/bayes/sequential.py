"""Bayesian calibration of a noisy simulator: a space-filling start, a Gaussian-process
surrogate per response, batches placed where they best resolve the parameters that
reproduce the targets, a stop on the interval of the mean at the chosen point, and the
posterior.

The criterion is the targeted integrated variance of Picheny et al. (2010, J. Mech. Des.
132, 071008): the surrogate's variance of the mean, integrated over the box with weight
p(theta matches the targets) = prod_r N(target_r; mean_r, sd_r^2 + se_r^2 + tol_r^2), plus
the variance at the chosen point (the nearest the centre that meets the targets, the stop
rule's point) with ``CHOSEN_WEIGHT`` of the whole. A batch is picked greedily, each run where it
lowers that sum most; the lowering is exact for a Gaussian process with its kernel held
and does not depend on the run's outcome, so it is the expected reduction of the
posterior's spread on the target contour. Runs far from the contour inform it only
through the kernel, and runs at the chosen point shrink the interval the stop rule reads.
The other criterion the literature offers, the probability of matching the target within
tolerance, scores points by what is already known there, so it re-samples the best
point and leaves the contour's extent (the posterior) unresolved.

Every point is coded in [-1, 1] per factor; each run is one seed, independent of the
others (a white noise term is then exactly the model's).
"""

from __future__ import annotations

import functools
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy import optimize, stats
from scipy.stats import qmc

from demcal.bayes.posterior import Posterior, sample_posterior
from demcal.bayes.surrogate import Surrogate
from demcal.errors import ConfigError

STOP_TOLERANCE, STOP_BUDGET = "tolerance", "budget"
BAND_POINTS = 1024  # Sobol points the criterion integrates over
LOCAL_POINTS = 64  # candidates about the chosen point, within LOCAL_RADIUS (coded)
LOCAL_RADIUS = 0.15
# the chosen point's share of the criterion, the band having the rest: on a noisy stand-in
# (benchmarks/bayes_standin.py) 0.95 rather than 0.5 narrows the stated interval at the
# chosen set from +-0.85 to +-0.73 deg, and it covers the truth more often (docs/physics.md)
CHOSEN_WEIGHT = 0.95


@dataclass(frozen=True)
class Response:
    """A simulated quantity to calibrate: its name, the bench ``target`` (an
    ``rsm.refine.Target``) and the stop rule's ``tolerance`` on its mean (same unit)."""

    name: str
    target: object
    tolerance: float


@dataclass(frozen=True)
class Step:
    """One refit: the usable runs, the chosen point (coded), each response's predicted
    mean there and the half-width of its 95 % interval, and whether the targets are met."""

    runs: int
    chosen: np.ndarray
    predicted: np.ndarray
    half_width: np.ndarray
    reached: bool


@dataclass(frozen=True)
class BayesCalibration:
    """The result: the last surrogates, the chosen point (coded) and each response's
    predicted mean and its standard deviation there, why it stopped, every refit, every run
    (coded, responses with NaN where left out, feasible) and the posterior."""

    surrogates: list[Surrogate]
    chosen: np.ndarray
    predicted: np.ndarray
    predicted_std: np.ndarray
    reached: bool
    stopped: str
    steps: list[Step]
    x: np.ndarray
    y: np.ndarray
    feasible: np.ndarray
    posterior: Posterior
    initial: int
    batch_sizes: list[int] = field(default_factory=list)

    @property
    def half_width(self) -> np.ndarray:
        return stats.norm.ppf(0.975) * self.predicted_std

    @property
    def met(self) -> bool:
        return self.stopped == STOP_TOLERANCE


def space_filling(n: int, k: int, seed: int) -> np.ndarray:
    """``n`` scrambled Sobol points in [-1, 1]^k (balanced when n is a power of 2)."""
    with warnings.catch_warnings():  # n not a power of 2: still a low-discrepancy set
        warnings.simplefilter("ignore", UserWarning)
        unit = qmc.Sobol(k, scramble=True, seed=np.random.default_rng([seed, 0xD0])).random(n)
    return 2.0 * unit - 1.0


def start_runs(n: int) -> int:
    """The runs of a start of ``n`` Sobol points (``initial_design``)."""
    return n + n // 4


def initial_design(n: int, k: int, seed: int) -> np.ndarray:
    """The start: ``n`` Sobol points, and every fourth of them (``n // 4``) run a second
    time. Twin runs at one point differ by the scatter alone, so the surrogate's
    likelihood cannot take noise for signal: on a dozen noisy runs without them, a process
    that threads every run (scatter near 0) fits best and states intervals far below what
    the runs can know (the information bound 1.96 sigma / sqrt(n))."""
    x = space_filling(n, k, seed)
    return np.vstack([x, x[::4]])


def choose(surrogates: Sequence[Surrogate], responses: Sequence[Response], k: int,
           feasible: Callable[[np.ndarray], np.ndarray] | None = None, seed: int = 0,
           starts: int = 8) -> tuple[np.ndarray, bool]:
    """The point nearest the centre whose predicted means meet every target, inside the
    box (coded) and where ``feasible``; when no point meets them, the point of least
    squared mismatch in tolerances. Returns (point, met)."""
    feasible = feasible or (lambda p: np.ones(len(np.atleast_2d(p)), dtype=bool))
    bounds = [(-1.0, 1.0)] * k
    scale = np.array([r.tolerance for r in responses])
    goal = np.array([r.target.value for r in responses])

    def gap(x):
        return np.array([s.mean(x)[0] for s in surrogates]) - goal

    def mismatch(x):
        return float(np.sum((gap(x) / scale) ** 2))

    grid = space_filling(2048, k, seed + 1)
    allowed = feasible(grid)
    grid = grid[allowed] if allowed.any() else grid
    mean = np.column_stack([s.mean(grid) for s in surrogates])
    ranked = np.argsort(np.sum(((mean - goal) / scale) ** 2, axis=1)
                        + 1e-3 * np.sum(grid ** 2, axis=1))
    best, met = None, False
    for x0 in grid[ranked[:starts]]:
        fit = optimize.minimize(lambda x: float(x @ x), x0, method="SLSQP", bounds=bounds,
                                constraints=[{"type": "eq", "fun": gap}],
                                options={"maxiter": 200, "ftol": 1e-10})
        x = np.clip(fit.x, -1.0, 1.0)
        ok = bool(np.all(np.abs(gap(x)) <= 1e-3 * scale)) and bool(feasible(x)[0])
        if ok and (not met or x @ x < best @ best):
            best, met = x, True
    if met:
        return best, True
    fits = [np.clip(optimize.minimize(mismatch, x0, method="L-BFGS-B", bounds=bounds).x,
                    -1.0, 1.0) for x0 in grid[ranked[:starts]]]
    fits = [x for x in fits if feasible(x)[0]] or [grid[ranked[0]]]
    return min(fits, key=mismatch), False


def band_weights(surrogates, responses, points, feasible) -> np.ndarray:
    """Picheny's weight at ``points``: the density of matching every target, the
    surrogate's spread, the target's error and the tolerance combined (normalised; zero
    where not ``feasible``, unless nowhere is)."""
    allowed = feasible(points)
    logw = np.where(allowed | ~allowed.any(), 0.0, -np.inf)
    for s, r in zip(surrogates, responses, strict=True):
        mean, sd = s.mean_std(points)
        var = sd ** 2 + r.target.standard_error ** 2 + r.tolerance ** 2
        logw += -0.5 * (mean - r.target.value) ** 2 / var - 0.5 * np.log(var)
    w = np.exp(logw - logw.max())
    return w / w.sum()


def pick_batch(surrogates, responses, chosen, m: int, feasible, seed: int) -> np.ndarray:
    """``m`` coded points (repeats allowed), picked one by one, each where it lowers the
    weighted variance of the mean over the band and at ``chosen`` the most (each
    response's variance in units of its tolerance squared)."""
    k = len(chosen)
    band = space_filling(BAND_POINTS, k, seed + 2)
    rng = np.random.default_rng([seed, 0xD3])
    step = rng.normal(size=(LOCAL_POINTS, k))
    step *= LOCAL_RADIUS * rng.random(LOCAL_POINTS)[:, None] ** (1 / k) / np.linalg.norm(
        step, axis=1)[:, None]
    local = np.clip(chosen + step, -1.0, 1.0)
    z = np.vstack([band, chosen[None, :], local])
    w = np.concatenate([(1 - CHOSEN_WEIGHT) * band_weights(surrogates, responses, band,
                                                           feasible),
                        [CHOSEN_WEIGHT], np.zeros(LOCAL_POINTS)])
    covs = [s.latent_cov(z) for s in surrogates]
    noise = [s.noise_var for s in surrogates]
    scale = [r.tolerance ** 2 for r in responses]
    picked = []
    for _ in range(m):
        gain = sum((w @ c ** 2) / (np.diag(c) + n) / t
                   for c, n, t in zip(covs, noise, scale, strict=True))
        best = int(np.argmax(gain))
        picked.append(best)
        for c, n in zip(covs, noise, strict=True):
            condition(c, best, n)
    return z[picked]


def condition(cov: np.ndarray, j: int, noise_var: float) -> np.ndarray:
    """The covariance of the mean over a set of points once a run at point ``j`` of it is
    added (a run's scatter ``noise_var``), in place: Cov - Cov[:, j] Cov[j, :] / (Var_j +
    noise_var), what any outcome of that run leaves."""
    col = cov[:, j].copy()
    cov -= np.outer(col, col) / (col[j] + noise_var)
    return cov


def calibrate(responses: Sequence[Response], k: int,
              simulate: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]], *,
              initial: int, batch: int, budget: int, seed: int = 0,
              on_step: Callable[[Step], None] | None = None) -> BayesCalibration:
    """Calibrate ``k`` coded factors to ``responses``.

    ``simulate(points)`` takes coded points (m, k) and returns (values (m, n_responses),
    feasible (m,)): NaN for a value to leave out of its response's fit, and False for a run
    whose outcome rules its parameters out (a pile that ran flat). Where such runs are more
    likely than not (``Feasible``), no point is chosen and the posterior is zero. Every run counts
    against ``budget``, the most runs in all, ``start_runs(initial)`` of them the start
    (``initial`` Sobol points, a quarter of them twice: ``initial_design``).
    After each refit, stops when the 95 % interval of every response's predicted mean at the
    chosen point is within its tolerance (``stopped = "tolerance"``) or when the budget is
    spent (``"budget"``).
    """
    if not 3 <= initial or start_runs(initial) > budget or batch < 1 or not responses:
        raise ConfigError(f"bayes: initial {initial} (3 or more, its {start_runs(initial)} "
                          f"start runs within the budget {budget}), batch {batch} "
                          f"(>= 1), responses {len(responses)} (>= 1)")
    from threadpoolctl import threadpool_limits

    # one BLAS thread: a multi-threaded sum rounds otherwise, and a last bit of a fit can
    # move a pick, so the same seed would give other runs on another machine
    with threadpool_limits(limits=1):
        return _calibrate(responses, k, simulate, initial, batch, budget, seed, on_step)


def _calibrate(responses, k, simulate, initial, batch, budget, seed, on_step
               ) -> BayesCalibration:
    tol = np.array([r.tolerance for r in responses])
    x = initial_design(initial, k, seed)
    y, ok = _checked(simulate(x), len(x), len(responses))
    steps: list[Step] = []
    sizes = [len(x)]
    while True:
        feasible = Feasible(x, ok, seed)
        surrogates = []
        for j, r in enumerate(responses):
            use = np.isfinite(y[:, j])
            if use.sum() < k + 1:
                raise ConfigError(f"bayes: {int(use.sum())} usable runs of {len(y)} for "
                                  f"{r.name}; the surrogate needs at least {k + 1}: narrow "
                                  "the ranges away from where runs fail")
            surrogates.append(Surrogate.fit(x[use], y[use, j], seed))
        chosen, reached = choose(surrogates, responses, k, feasible, seed)
        # the interval the stop rule reads and the campaign states: over the posterior of
        # the hyperparameters, not at their fitted values (``Surrogate.marginal``)
        mean, sd = zip(*(s.marginal(chosen[None, :], seed) for s in surrogates), strict=True)
        mean, sd = np.concatenate(mean), np.concatenate(sd)
        # no estimate of a mean from n runs of scatter sigma has a smaller standard error
        # than sigma / sqrt(n) (all n at that point); a surrogate below it has taken its
        # smoothness for data
        sd = np.maximum(sd, [np.sqrt(s.noise_var / len(s.y)) for s in surrogates])
        half = stats.norm.ppf(0.975) * sd
        steps.append(Step(int(np.all(np.isfinite(y), axis=1).sum()), chosen, mean, half,
                          reached))
        if on_step is not None:
            on_step(steps[-1])
        if reached and np.all(half <= tol):
            stopped = STOP_TOLERANCE
            break
        m = min(batch, budget - len(y))
        if m <= 0:
            stopped = STOP_BUDGET
            break
        points = pick_batch(surrogates, responses, chosen, m, feasible, seed + len(y))
        new_y, new_ok = _checked(simulate(points), m, len(responses))
        x, y, ok = np.vstack([x, points]), np.vstack([y, new_y]), np.concatenate([ok, new_ok])
        sizes.append(m)
    # each response's mean and spread over the hyperparameters' posterior too (its first
    # two moments: a Gaussian in place of the mixture)
    posterior = sample_posterior([functools.partial(s.marginal, seed=seed) for s in surrogates],
                                 [r.target for r in responses], [(-1.0, 1.0)] * k, seed,
                                 allowed=feasible)
    return BayesCalibration(surrogates, chosen, mean, sd, reached, stopped, steps, x, y, ok,
                            posterior, initial, sizes)


class Feasible:
    """Where the parameters are not ruled out: a Gaussian-process classifier on the runs
    (feasible or not; Matérn 5/2, a length scale per factor) gives the probability that a
    run there would be feasible, and a point is kept where it is at least one half. Every
    point is kept while no run has failed."""

    def __init__(self, x, ok, seed: int = 0):
        self.x, self.ok = np.asarray(x, dtype=float), np.asarray(ok, dtype=bool)
        self._classifier = None
        if not self.ok.all():
            from sklearn.gaussian_process import GaussianProcessClassifier
            from sklearn.gaussian_process.kernels import ConstantKernel, Matern

            k = self.x.shape[1]
            kernel = ConstantKernel(1.0, (1e-2, 1e3)) * Matern(np.full(k, 0.5), (0.1, 50.0),
                                                               nu=2.5)
            self._classifier = GaussianProcessClassifier(kernel, random_state=seed)
            with warnings.catch_warnings():  # a length scale at its bound
                warnings.simplefilter("ignore")
                self._classifier.fit(self.x, self.ok)

    def probability(self, points) -> np.ndarray:
        points = np.atleast_2d(points)
        if self._classifier is None:
            return np.ones(len(points))
        return self._classifier.predict_proba(points)[:, list(self._classifier.classes_
                                                              ).index(True)]

    def __call__(self, points) -> np.ndarray:
        return self.probability(points) >= 0.5


def _checked(out, m: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    values, feasible = out
    v = np.array(values, dtype=float)
    ok = np.asarray(feasible, dtype=bool).ravel()
    if v.size != m * n or ok.shape != (m,):
        raise ConfigError(f"bayes: simulate returned {v.size} values and {ok.size} flags for "
                          f"{m} points and {n} responses")
    v = v.reshape(m, n)
    v[~np.isfinite(v)] = np.nan
    return v, ok
