"""The engines a bench test runs on, in one registry: demcal's own and LIGGGHTS.

Both take the same set-up (a contact model, particles, walls, gravity, a time step) and the
same protocol verbs (``run``, ``run_until``, ``settle``, ``set_wall_velocity``, ``record``)
and leave the same ``Outcome``; an experiment asks ``engine(name)`` for one and never tests
which it has. The built-in engine runs each verb at once; LIGGGHTS writes them into a deck
that ``finish`` runs.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal, get_args

import demcal
from demcal.contact.hertz_mindlin import HertzMindlin
from demcal.engine.simulation import Simulation
from demcal.engine.state import ParticleState
from demcal.engine.triggers import Outcome
from demcal.errors import ConfigError
from demcal.geometry.walls import Wall
from demcal.liggghts.deck import MIN_RESTITUTION

Observer = tuple[int, Callable[[Simulation], None]]  # (every n steps, fn(sim))


@dataclass(frozen=True)
class Engine:
    """An engine: ``start`` a run of a set-up, drive it with the protocol verbs, ``finish``.

    Attributes
    ----------
    name : as configs spell it.
    mpi : whether it runs on ``mpi_ranks`` MPI ranks (else on threads).
    observers : whether observers (VTK snapshots) can watch its runs.
    min_restitution : it refuses restitution at or below this.
    law_revisions : whether a rolling law's revision (``demcal.contact.rolling``) is of
        its own implementation, and so enters a run's digest.
    """

    name: str
    mpi: bool
    observers: bool
    min_restitution: float
    law_revisions: bool

    def version(self) -> str:
        raise NotImplementedError

    def check(self, model: HertzMindlin) -> None:
        """Refuse, before any run, what this engine cannot run (``ConfigError``)."""
        raise NotImplementedError

    def start(self, model: HertzMindlin, state: ParticleState, walls: Sequence[Wall],
              gravity, dt: float | None, observers: Sequence[Observer] = (),
              bounds=None) -> Any:
        raise NotImplementedError

    def finish(self, run: Any, mpi_ranks: int = 1) -> Outcome:
        raise NotImplementedError


class Builtin(Engine):
    def version(self) -> str:
        return demcal.__version__

    def check(self, model: HertzMindlin) -> None:
        model.tables()

    def start(self, model, state, walls, gravity, dt, observers=(), bounds=None) -> Simulation:
        sim = Simulation(model, state, walls, gravity=gravity, dt=dt, bounds=bounds)
        for every, fn in observers:
            sim.add_observer(every, fn)
        return sim

    def finish(self, run: Simulation, mpi_ranks: int = 1) -> Outcome:
        return run.finish()


class Liggghts(Engine):
    def version(self) -> str:
        from demcal.liggghts import version

        return f"{version()} (demcal {demcal.__version__} deck)"

    def check(self, model: HertzMindlin) -> None:
        from demcal.liggghts import check_model

        check_model(model)

    def start(self, model, state, walls, gravity, dt, observers=(), bounds=None):
        from demcal.liggghts import Deck

        if observers:
            raise ConfigError("observers (snapshots, VTK) watch the built-in engine; with "
                              "engine = 'liggghts' use its dumps")
        return Deck(model, state, list(walls), gravity, dt=dt, bounds=bounds)

    def finish(self, run, mpi_ranks: int = 1) -> Outcome:
        return run.finish(mpi_ranks)


ENGINES: dict[str, Engine] = {
    "builtin": Builtin("builtin", mpi=False, observers=True, min_restitution=0.0,
                       law_revisions=True),
    "liggghts": Liggghts("liggghts", mpi=True, observers=False,
                         min_restitution=MIN_RESTITUTION,
                         law_revisions=False),
}


EngineName = Literal["builtin", "liggghts"]  # what configs accept: the keys of ENGINES
assert set(get_args(EngineName)) == set(ENGINES)


def engine(name: str) -> Engine:
    if name not in ENGINES:
        raise ConfigError(f"engine = {name!r}: allowed {', '.join(ENGINES)}")
    return ENGINES[name]
