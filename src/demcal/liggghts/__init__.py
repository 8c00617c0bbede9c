"""LIGGGHTS as a second engine behind demcal's experiments.

``Deck`` writes one LIGGGHTS run (data file, STL meshes, input script) from the objects the
built-in engine takes (contact model, particle state, walls, gravity); an experiment appends
its protocol and ``execute`` runs it (``binary``: the executable, its version, errors) and
reads its dumps back (``dump``).
"""

from demcal.liggghts.binary import LiggghtsError, LiggghtsNotFoundError, version
from demcal.liggghts.deck import Deck, DeckRun, check_model

__all__ = ["Deck", "DeckRun", "LiggghtsError", "LiggghtsNotFoundError", "check_model",
           "version"]
