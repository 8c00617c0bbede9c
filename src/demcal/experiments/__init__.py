"""Virtual bench tests on the engine: drop, incline slide and roll, cylinder-lift repose,
orifice discharge, particle-particle collision.

Each is an ``Experiment``: a validated config (the paper's set-up by default), and
``run(params, seed) -> Result`` with the measured values, cost and a digest to cache by. Each
writes its protocol once; ``engines.ENGINES`` runs it on demcal's engine or LIGGGHTS.
``EXPERIMENTS`` maps the CLI names to the classes.
"""

from demcal.experiments.angle import ReposeAngle, repose_angle
from demcal.experiments.base import (
    PAPER_SYMBOLS,
    ContactParameters,
    Experiment,
    ExperimentConfig,
    Result,
    replicate_seeds,
    run_seeds,
)
from demcal.experiments.collision import CollisionTest
from demcal.experiments.discharge import DischargeStalledError, DischargeTest
from demcal.experiments.drop import DropTest
from demcal.experiments.incline import InclineRollTest, InclineSlideTest, NoOnsetError
from demcal.experiments.repose import CylinderLiftReposeTest, PileNotSettledError

EXPERIMENTS: dict[str, type[Experiment]] = {
    cls.name: cls for cls in (DropTest, InclineSlideTest, InclineRollTest,
                              CylinderLiftReposeTest, DischargeTest, CollisionTest)
}

__all__ = [
    "EXPERIMENTS",
    "PAPER_SYMBOLS",
    "CollisionTest",
    "ContactParameters",
    "CylinderLiftReposeTest",
    "DischargeStalledError",
    "DischargeTest",
    "DropTest",
    "Experiment",
    "ExperimentConfig",
    "InclineRollTest",
    "InclineSlideTest",
    "NoOnsetError",
    "PileNotSettledError",
    "ReposeAngle",
    "Result",
    "replicate_seeds",
    "repose_angle",
    "run_seeds",
]
