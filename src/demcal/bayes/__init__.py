"""Bayesian calibration: a Gaussian-process surrogate with a noise term (``surrogate``),
sequential batches on the target contour (``sequential``), the posterior of the parameters
(``posterior``)."""

from demcal.bayes.posterior import Posterior, sample_posterior
from demcal.bayes.sequential import BayesCalibration, Response, calibrate
from demcal.bayes.surrogate import Surrogate

__all__ = ["BayesCalibration", "Posterior", "Response", "Surrogate", "calibrate",
           "sample_posterior"]
