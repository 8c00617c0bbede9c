"""The particle stage's methods, one file each behind ``ParticleMethod``: the paper's
chain and its replicated form (``chain``), the Gaussian-process method (``bayes``)."""

from demcal.calibration.particle.base import ParticleMethod, ParticleOutcome
from demcal.calibration.particle.bayes import BayesMethod
from demcal.calibration.particle.chain import ChainMethod

METHODS: dict[str, type[ParticleMethod]] = {
    name: cls for cls in (ChainMethod, BayesMethod) for name in cls.names}

__all__ = ["METHODS", "BayesMethod", "ChainMethod", "ParticleMethod", "ParticleOutcome"]
