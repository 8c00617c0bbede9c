"""A Gaussian-process surrogate of a noisy simulator's mean response, in coded units.

scikit-learn's ``GaussianProcessRegressor`` with a Matérn 5/2 kernel with one length scale
per factor (ARD), times a constant, plus a ``WhiteKernel``: the white term is the
seed-to-seed scatter of single runs, fitted with the rest by maximum likelihood, so the
surrogate's ``mean_std`` is the uncertainty of the mean response, not of one more run.
The covariance of that mean over a set of points, and how a run added at any of them
would lower it, follow from the fitted kernel and do not depend on the run's outcome
(``latent_cov``): a batch of runs can be chosen before any of them runs.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from demcal.errors import ConfigError

LENGTH_BOUNDS = (0.5, 50.0)  # coded units: from a quarter of a range to flat (see below)
NOISE_BOUNDS = (1e-6, 10.0)  # of the standardised response's variance
RESTARTS = 4  # extra starts of the likelihood's optimiser (from seeded random points)


@dataclass
class Surrogate:
    """The fitted process of one response (``fit``); ``x`` coded (n, k), ``y`` (n,)."""

    x: np.ndarray
    y: np.ndarray
    gp: object  # sklearn.gaussian_process.GaussianProcessRegressor, fitted

    @classmethod
    def fit(cls, x, y, seed: int = 0) -> Surrogate:
        from sklearn.exceptions import ConvergenceWarning
        from sklearn.gaussian_process import GaussianProcessRegressor
        from sklearn.gaussian_process.kernels import ConstantKernel, Matern, WhiteKernel

        x = np.atleast_2d(np.asarray(x, dtype=float))
        y = np.asarray(y, dtype=float).ravel()
        if len(y) != len(x) or len(y) < 3 or not np.all(np.isfinite(y)):
            raise ConfigError(f"surrogate: {len(y)} finite responses for {len(x)} points; "
                              "need at least 3, all finite")
        k = x.shape[1]
        kernel = (ConstantKernel(1.0, (1e-3, 1e3))
                  * Matern(np.full(k, 0.7), LENGTH_BOUNDS, nu=2.5)
                  + WhiteKernel(0.1, NOISE_BOUNDS))
        gp = GaussianProcessRegressor(kernel, normalize_y=True, n_restarts_optimizer=RESTARTS,
                                      random_state=seed)
        with warnings.catch_warnings():  # a length scale at its bound: a flat direction
            warnings.simplefilter("ignore", ConvergenceWarning)
            gp.fit(x, y)
        return cls(x, y, gp)

    @property
    def noise_var(self) -> float:
        """The variance of one run about the mean (the white term, in response units)."""
        return float(self.gp.kernel_.k2.noise_level * self.gp._y_train_std ** 2)

    @property
    def length_scales(self) -> np.ndarray:
        return np.atleast_1d(self.gp.kernel_.k1.k2.length_scale).astype(float)

    def mean(self, x) -> np.ndarray:
        """The predicted mean response at coded points ``x``: the process's posterior mean
        k(x, X) alpha, without scikit-learn's per-call input checks (an optimiser calls it
        thousands of times)."""
        gp = self.gp
        k = gp.kernel_.k1(np.atleast_2d(x), gp.X_train_)  # the white term is 0 off the runs
        return (k @ gp.alpha_) * gp._y_train_std + gp._y_train_mean

    def mean_std(self, x) -> tuple[np.ndarray, np.ndarray]:
        """The predicted mean response at coded points ``x`` and its standard deviation."""
        mean, std = self.gp.predict(np.atleast_2d(x), return_std=True)
        return mean, np.sqrt(np.maximum(std ** 2 - self.noise_var, 0.0))

    def latent_cov(self, x) -> np.ndarray:
        """The covariance of the mean response over coded points ``x`` (m, m)."""
        _, cov = self.gp.predict(np.atleast_2d(x), return_cov=True)
        cov = cov - self.noise_var * np.eye(len(cov))  # sklearn's includes one run's noise
        return 0.5 * (cov + cov.T)

    def describe(self) -> dict:
        return {"kernel": str(self.gp.kernel_), "length_scales_coded": self.length_scales
                .tolist(), "noise_std": float(np.sqrt(self.noise_var)), "runs": len(self.y),
                "log_marginal_likelihood": float(self.gp.log_marginal_likelihood_value_)}
