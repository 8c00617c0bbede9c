"""The posterior of the parameters given the targets: a uniform prior over the search box
times, for each response, the likelihood that the bench target is the simulated mean
there, N(target; mean(theta), sd_surrogate(theta)^2 + se_target^2) (Student's t at the
Welch-Satterthwaite degrees of freedom when the target's error comes from few repeats).

Sampled by importance: a scrambled Sobol set of 2^16 points over the box, each weighted by
the likelihood. In three dimensions that set is dense, the likelihood is cheap, and the
weighted set is the posterior up to its quadrature error, with no chain to converge; the
effective sample size (Kish) says how well the set resolves it. ``draws`` points resampled
in proportion to the weights are what ``samples`` holds (the file, the plots); the
summaries are weighted statistics of the whole set. The surrogate's errors at different
points are treated as independent (each point's own predictive spread), the usual
approximation of calibration on an emulator.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats
from scipy.stats import qmc

SOBOL_POWER = 16
DRAWS = 4000


@dataclass(frozen=True)
class Posterior:
    """The weighted set (coded points and normalised weights), the resampled draws
    (coded), and the weighted mean, standard deviation and central 95 % interval of each
    factor, in coded units (``decode`` for actual ones)."""

    points: np.ndarray
    weights: np.ndarray
    samples: np.ndarray
    effective_samples: float

    @property
    def mean(self) -> np.ndarray:
        return self.weights @ self.points

    @property
    def std(self) -> np.ndarray:
        return np.sqrt(self.weights @ (self.points - self.mean) ** 2)

    def quantile(self, q: float) -> np.ndarray:
        """The weighted ``q`` quantile of each factor."""
        out = []
        for j in range(self.points.shape[1]):
            order = np.argsort(self.points[:, j])
            cdf = np.cumsum(self.weights[order])
            out.append(self.points[order[min(np.searchsorted(cdf, q), len(cdf) - 1)], j])
        return np.array(out)

    @property
    def ci95(self) -> np.ndarray:
        """(k, 2): the 2.5 % and 97.5 % quantiles."""
        return np.column_stack([self.quantile(0.025), self.quantile(0.975)])


def log_likelihood(mean: np.ndarray, sd: np.ndarray, target: float, target_se: float,
                   target_df: float) -> np.ndarray:
    """log p(target | theta) for one response, from the surrogate's mean and sd there."""
    var = sd ** 2 + target_se ** 2
    var = np.maximum(var, 1e-300)
    z = (target - mean) / np.sqrt(var)
    if target_se == 0 or not math.isfinite(target_df):
        return stats.norm.logpdf(z) - 0.5 * np.log(var)
    # Welch-Satterthwaite: the surrogate's part has infinite degrees of freedom
    df = var ** 2 / (target_se ** 4 / target_df)
    return stats.t.logpdf(z, df) - 0.5 * np.log(var)


def sample_posterior(predict: Sequence[Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]],
                     targets: Sequence, bounds, seed: int = 0, power: int = SOBOL_POWER,
                     draws: int = DRAWS,
                     allowed: Callable[[np.ndarray], np.ndarray] | None = None) -> Posterior:
    """The posterior over the coded box ``bounds`` ((k, 2)) given each response's
    ``predict(x) -> (mean, sd)`` and its ``Target`` (value, standard_error, df); zero where
    ``allowed`` (points -> bool) says no."""
    box = np.asarray(bounds, dtype=float)
    k = len(box)
    unit = qmc.Sobol(k, scramble=True, seed=np.random.default_rng([seed, 0xB0])).random_base2(
        power)
    points = box[:, 0] + unit * (box[:, 1] - box[:, 0])
    logw = np.zeros(len(points)) if allowed is None else np.where(allowed(points), 0.0,
                                                                   -np.inf)
    for fn, target in zip(predict, targets, strict=True):
        mean, sd = fn(points)
        logw += log_likelihood(mean, sd, target.value, target.standard_error, target.df)
    w = np.exp(logw - logw.max())
    w /= w.sum()
    ess = float(1.0 / np.sum(w ** 2))
    rng = np.random.default_rng([seed, 0xB1])
    samples = points[rng.choice(len(points), size=draws, p=w)]
    return Posterior(points, w, samples, ess)
