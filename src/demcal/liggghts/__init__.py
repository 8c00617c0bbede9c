"""LIGGGHTS as a second engine behind demcal's experiments.

``Deck`` writes one LIGGGHTS run (data file, STL meshes, input script) from the objects the
built-in engine takes (contact model, particle state, walls, gravity), and the protocol
verbs ``Simulation`` offers (``run``, ``run_until``, ``settle``, ``set_wall_velocity``,
``record``) as its script; ``finish`` runs it (``binary``: the executable, its version,
errors) and reads back the same ``Outcome`` (``dump``: its frames).
"""

from demcal.liggghts.binary import LiggghtsError, LiggghtsNotFoundError, version
from demcal.liggghts.deck import Deck, DeckRun, check_model

__all__ = ["Deck", "DeckRun", "LiggghtsError", "LiggghtsNotFoundError", "check_model",
           "version"]
