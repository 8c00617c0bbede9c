"""A Gaussian-process surrogate of a noisy simulator's mean response, in coded units.

scikit-learn's ``GaussianProcessRegressor`` with a Matérn 5/2 kernel with one length scale
per factor (ARD), times a constant, plus a ``WhiteKernel``: the white term is the
seed-to-seed scatter of single runs, fitted with the rest by maximum likelihood, so the
surrogate's ``mean_std`` is the uncertainty of the mean response, not of one more run.
The covariance of that mean over a set of points, and how a run added at any of them
would lower it, follow from the fitted kernel and do not depend on the run's outcome
(``latent_cov``): a batch of runs can be chosen before any of them runs.

The fitted hyperparameters (amplitudes, length scales, scatter) are maximum-likelihood
values; an interval that holds them fixed leaves their own uncertainty out and is too
narrow on a few dozen noisy runs. ``marginal`` averages the prediction over their
posterior instead (a uniform prior on the log of each within its bounds, sampled by a
random-walk Metropolis chain), the interval a campaign states.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from demcal.errors import ConfigError

LENGTH_BOUNDS = (1.0, 50.0)  # coded units: from half a range to flat (docs/physics.md)
NOISE_BOUNDS = (1e-6, 10.0)  # of the standardised response's variance
RESTARTS = 4  # extra starts of the likelihood's optimiser (from seeded random points)
CHAIN = 1500  # Metropolis steps over the hyperparameters: a third to adapt, then 50 draws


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

    def marginal(self, x, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """The mean response at coded points ``x`` and its standard deviation with the
        hyperparameters' uncertainty in: the mixture over their posterior draws
        (``hyperparameter_draws``) of each draw's prediction, mean of the means and
        variance = mean of the variances + variance of the means."""
        x = np.atleast_2d(np.asarray(x, dtype=float))
        means, variances = [], []
        for theta in self.hyperparameter_draws(seed):
            m, v = _latent(self.gp.kernel_.clone_with_theta(theta), self.gp.X_train_,
                           self.gp.y_train_, x)
            means.append(m)
            variances.append(v)
        means, variances = np.array(means), np.array(variances)
        scale, offset = self.gp._y_train_std, self.gp._y_train_mean
        return (means.mean(axis=0) * scale + offset,
                np.sqrt(variances.mean(axis=0) + means.var(axis=0)) * scale)

    def hyperparameter_draws(self, seed: int = 0) -> np.ndarray:
        """Draws (log hyperparameters, as ``kernel_.theta``) from their posterior: a
        uniform prior on each log within its bounds times the marginal likelihood,
        sampled by a random-walk Metropolis chain of ``CHAIN`` steps from the
        maximum-likelihood point, its step adapted toward a 30 % acceptance over the first
        third, then every 20th state."""
        cache = self.__dict__.setdefault("_draws", {})  # per seed: a chain per fit
        if seed in cache:
            return cache[seed]
        likelihood = _Likelihood(self.gp)
        bounds = self.gp.kernel_.bounds
        rng = np.random.default_rng([seed, 0xC4A1])
        here = self.gp.kernel_.theta.copy()
        at = likelihood(here)
        step = np.full(here.size, 0.3)
        accepted, draws = 0, []
        for i in range(CHAIN):
            proposal = here + step * rng.normal(size=here.size)
            inside = np.all((proposal >= bounds[:, 0]) & (proposal <= bounds[:, 1]))
            value = likelihood(proposal) if inside else -np.inf
            if np.log(rng.random()) < value - at:
                here, at = proposal, value
                accepted += 1
            if i < CHAIN // 3 and i % 50 == 49:
                step *= np.exp(accepted / 50 - 0.3)
                accepted = 0
            elif i >= CHAIN // 3 and i % 20 == 0:
                draws.append(here.copy())
        cache[seed] = np.array(draws)
        return cache[seed]

    def describe(self) -> dict:
        return {"kernel": str(self.gp.kernel_), "length_scales_coded": self.length_scales
                .tolist(), "noise_std": float(np.sqrt(self.noise_var)), "runs": len(self.y),
                "log_marginal_likelihood": float(self.gp.log_marginal_likelihood_value_)}


class _Likelihood:
    """The log marginal likelihood of a fitted process's data at any log hyperparameters
    ``theta``: scikit-learn's kernel, without its per-call overhead (setting ``theta`` on a
    kernel costs more than the Cholesky factor of a few dozen runs); the pairwise distances
    are computed once."""

    def __init__(self, gp):
        self.x, self.y = gp.X_train_, gp.y_train_  # the kernel: (c * Matern) + White
        self.diff2 = (self.x[:, None, :] - self.x[None, :, :]) ** 2

    def __call__(self, theta) -> float:
        from scipy.linalg import cho_factor, cho_solve

        k = self.x.shape[1]
        amp, length, noise = np.exp(theta[0]), np.exp(theta[1:1 + k]), np.exp(theta[1 + k])
        r = np.sqrt(5.0 * (self.diff2 @ (1.0 / length ** 2)))
        cov = amp * (1.0 + r + r * r / 3.0) * np.exp(-r)
        cov[np.diag_indices_from(cov)] += noise
        try:
            c = cho_factor(cov, lower=True, check_finite=False)
        except np.linalg.LinAlgError:
            return -np.inf
        alpha = cho_solve(c, self.y, check_finite=False)
        return float(-0.5 * self.y @ alpha - np.log(np.diag(c[0])).sum()
                     - 0.5 * self.y.size * np.log(2 * np.pi))


def _latent(kernel, x_train, y_train, x) -> tuple[np.ndarray, np.ndarray]:
    """The mean and variance of the latent (noise-free) response at ``x`` under ``kernel``
    (standardised units): the white term enters the runs' covariance only."""
    from scipy.linalg import cho_factor, cho_solve

    c = cho_factor(kernel(x_train), lower=True)
    cross = kernel.k1(x, x_train)
    mean = cross @ cho_solve(c, y_train)
    var = kernel.k1.diag(x) - np.einsum("ij,ji->i", cross, cho_solve(c, cross.T))
    return mean, np.maximum(var, 0.0)
