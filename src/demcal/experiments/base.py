"""What every virtual bench test shares: the contact parameters it varies, its config, its
result, replicates with independent seeds, and the digest a campaign caches runs by."""

from __future__ import annotations

import hashlib
import json
import logging
import time
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Annotated, Any, ClassVar

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

import demcal
from demcal.contact.hertz_mindlin import HertzMindlin
from demcal.contact.rolling import ROLLING_LAWS, laws_for
from demcal.engine.jit import COMPILE
from demcal.engine.simulation import UnstableSimulationError, time_step
from demcal.engine.state import ParticleState
from demcal.engine.triggers import Outcome
from demcal.errors import ConfigError, config_error_from_validation
from demcal.experiments.engines import ENGINES, Engine, EngineName, Observer, engine
from demcal.materials import Interaction, Material, load_interaction, load_material
from demcal.materials.shapes import MAX_SPHERES, Grain, fitted, sphere

Restitution = Annotated[float, Field(gt=0, le=1, allow_inf_nan=False)]
Friction = Annotated[float, Field(ge=0, allow_inf_nan=False)]

# The paper's symbols for the six contact parameters a calibration varies.
PAPER_SYMBOLS = {
    "e": "wall_restitution", "A2": "wall_static_friction", "A3": "wall_rolling_friction",
    "B1": "restitution", "B2": "static_friction", "B3": "rolling_friction",
}

# A run that blows up at the default time step is run again from the start at half of it,
# this many times at most. Velocity Verlet's stability limit shrinks with the damping: at a
# low restitution (B1 near 0.2, damping ratio near 0.8 for a sphere's rolling mode, and
# higher where several contacts act on one rotation) a sphere wedged between the wall and
# its neighbours can sit near the limit at 20 % of the Rayleigh time and grow a
# step-to-step oscillation of its spin. A stable run never takes this path, so its result
# and its stored digest do not change.
STEP_HALVINGS = 2

log = logging.getLogger("demcal.experiments")

# Config fields that say how to run, not what: left out of a run's digest.
RUN_ONLY = {"engine", "mpi_ranks"}
# Config fields added after runs were stored: left out of the digest at None, their default,
# so the runs stored before keep their keys.
LATER_FIELDS = {"grain_spheres", "orientations"}


class ContactParameters(BaseModel):
    """The contact parameters of a run: particle-wall (the paper's e, A2, A3) and
    particle-particle (B1, B2, B3). Defaults: the paper's calibrated SN29-acrylic values."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    wall_restitution: Restitution = 0.474
    wall_static_friction: Friction = 0.496
    wall_rolling_friction: Friction = 0.0361
    restitution: Restitution = 0.35
    static_friction: Friction = 0.30
    rolling_friction: Friction = 0.074

    @classmethod
    def of(cls, values: dict[str, float] | None = None, **more: float) -> ContactParameters:
        """From field names or the paper's symbols (e, A2, A3, B1, B2, B3)."""
        raw = {PAPER_SYMBOLS.get(k, k): v for k, v in {**(values or {}), **more}.items()}
        try:
            return cls(**raw)
        except ValidationError as err:
            raise config_error_from_validation(err, "contact parameters") from None

    @classmethod
    def from_records(cls, particle: str = "soybean_sn29",
                     wall: str = "acrylic") -> ContactParameters:
        """The built-in interaction records of a particle material and its wall."""
        w, p = load_interaction(particle, wall), load_interaction(particle, particle)
        return cls(wall_restitution=w.restitution, wall_static_friction=w.static_friction,
                   wall_rolling_friction=w.rolling_friction, restitution=p.restitution,
                   static_friction=p.static_friction, rolling_friction=p.rolling_friction)

    def interactions(self, particle: str, wall: str) -> tuple[Interaction, Interaction]:
        wall_pair = Interaction(materials=(particle, wall), restitution=self.wall_restitution,
                                static_friction=self.wall_static_friction,
                                rolling_friction=self.wall_rolling_friction)
        pair = Interaction(materials=(particle, particle), restitution=self.restitution,
                           static_friction=self.static_friction,
                           rolling_friction=self.rolling_friction)
        return wall_pair, pair


class ExperimentConfig(BaseModel):
    """Settings common to every experiment. ``time_step_s``: None = 20 % Rayleigh.
    ``zero_ignored``: set to 0 the parameters the paper zeroes in this test (its
    ``ignored`` list), as the paper does "to avoid interference". ``engine``: demcal's own
    (``builtin``) or ``liggghts`` (on ``mpi_ranks`` MPI ranks). ``rolling_model``: by
    default ``standard`` (EDEM's, the paper's) on the built-in engine and ``epsd`` on
    LIGGGHTS, which has no standard law (``demcal.contact.rolling``)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    material: str = "soybean_sn29"
    wall_material: str = "acrylic"
    engine: EngineName = "builtin"
    mpi_ranks: Annotated[int, Field(ge=1, le=4096)] = 1
    rolling_model: str | None = None  # None: the engine's default (always set after)
    time_step_s: Annotated[float, Field(gt=0, le=1e-3)] | None = None
    zero_ignored: bool = True
    grain_spheres: Annotated[int, Field(ge=1, le=MAX_SPHERES)] | None = None

    @model_validator(mode="before")
    @classmethod
    def _engine_rolling(cls, raw: Any) -> Any:
        if not isinstance(raw, dict):
            return raw
        engine = raw.get("engine", "builtin")
        if engine not in ENGINES:
            return raw  # the Literal names the allowed engines
        allowed = laws_for(engine)
        if raw.get("rolling_model") is None:
            raw = {**raw, "rolling_model": allowed[0]}
        if raw["rolling_model"] not in allowed:
            raise ValueError(f"rolling_model = {raw['rolling_model']!r}: engine = {engine!r} "
                             f"runs {', '.join(allowed)}")
        if not ENGINES[engine].mpi and raw.get("mpi_ranks", 1) != 1:
            raise ValueError(f"mpi_ranks = {raw['mpi_ranks']}: MPI is for engine = "
                             "'liggghts'; the built-in engine runs on threads")
        return raw


# What one run may take: a run beyond these would not finish in days or would not fit in
# memory. MEMORY_FRACTION of the machine's RAM is the most one run's particles may use, at
# BYTES_PER_PARTICLE (state, contact history and cell lists, measured on the repose test
# with room to spare).
MAX_STEPS = 10**9
MAX_PARTICLES = 2_000_000
BYTES_PER_PARTICLE = 4096
MEMORY_FRACTION = 0.5


@dataclass(frozen=True)
class RunSize:
    """An upper estimate of one run, made from its config before it starts."""

    particles: float
    simulated_s: float
    time_step_s: float

    @property
    def steps(self) -> float:
        return self.simulated_s / self.time_step_s

    @property
    def memory_bytes(self) -> float:
        return self.particles * BYTES_PER_PARTICLE


def machine_memory() -> int:
    """Physical memory [bytes] (Linux, macOS); 16 GiB where it cannot be asked."""
    import os

    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return 16 * 2**30


@dataclass(frozen=True)
class Result:
    """One run: the measured ``values`` (SI, plus the usual units in the key's suffix, e.g.
    ``rebound_height_mm``), its size and cost, and what produced it. ``wall_time_s`` is the
    run's without compiling the engine's kernels, ``compile_time_s`` (a first run on a cold
    cache)."""

    experiment: str
    values: dict[str, Any]
    n_particles: int
    simulated_time_s: float
    steps: int
    wall_time_s: float
    seed: int
    params: ContactParameters
    config: dict[str, Any]
    digest: str
    engine_version: str = demcal.__version__
    compile_time_s: float = 0.0
    arrays: dict[str, np.ndarray] = field(default_factory=dict, repr=False)

    def to_json(self) -> dict[str, Any]:
        """One JSON object: the values first, then the bookkeeping (arrays left out)."""
        return {**self.values, "experiment": self.experiment, "n_particles": self.n_particles,
                "simulated_time_s": self.simulated_time_s, "steps": self.steps,
                "wall_time_s": self.wall_time_s, "seed": self.seed,
                "params": self.params.model_dump(), "config": self.config,
                "digest": self.digest, "engine_version": self.engine_version,
                "compile_time_s": self.compile_time_s}


class Experiment(ABC):
    """A virtual bench test: ``run(params, seed)`` -> ``Result``.

    Subclasses set ``name`` and ``Config`` and implement ``_run``, which returns the
    measured values, the particle count, the simulation it used and any arrays to keep.
    """

    name: ClassVar[str]
    Config: ClassVar[type[ExperimentConfig]]
    ignored: ClassVar[tuple[str, ...]] = ()  # friction parameters the paper zeroes here
    protocol: ClassVar[int] = 1  # raised when a test's procedure changes (a new digest)
    engine_loop: ClassVar[str]  # its kind of run, as ``demcal.engine.warm.KINDS`` names it

    def __init__(self, config: ExperimentConfig | dict[str, Any] | None = None, **overrides):
        if isinstance(config, ExperimentConfig):
            raw = {**config.model_dump(), **overrides}
        else:
            raw = {**(config or {}), **overrides}
        try:
            self.config = self.Config(**raw)
        except ValidationError as err:
            raise config_error_from_validation(err, f"{self.name} config") from None
        self.particle: Material = load_material(self.config.material, "material")
        self.wall: Material = load_material(self.config.wall_material, "wall_material")
        if self.particle.kind != "particle":
            raise ConfigError(f"{self.name} config: material = {self.config.material!r} is a "
                              f"{self.particle.kind} material; a particle material is needed")
        if self.wall.kind != "wall":
            raise ConfigError(f"{self.name} config: wall_material = "
                              f"{self.config.wall_material!r} is a {self.wall.kind} material; "
                              "a wall material is needed")
        self.grain: Grain = self._grain()
        self._step_fraction = 1.0  # of the default time step (``_run_stable``)
        self._check()
        self.size = self._size()
        self._check_size(self.size)

    def _grain(self) -> Grain:
        """The grain this test's particles have (``grain_spheres``, else the record's)."""
        n, shape = self.config.grain_spheres, self.particle.particle
        if n is None:
            return shape.grain()
        if n == 1:
            return sphere()
        axes = (shape.length, shape.width, shape.thickness)
        if any(a is None for a in axes):
            raise ConfigError(f"{self.name} config: grain_spheres = {n} fits the grain to its "
                              f"axes; material {self.particle.name!r} has no length, width "
                              "and thickness")
        return fitted(*axes, n)

    def _check(self) -> None:  # noqa: B027 (a hook: most tests need no more checks)
        """Checks of the config that need the materials (a test adds its own)."""

    @abstractmethod
    def _size(self) -> RunSize:
        """An upper estimate of the run's particles and simulated time."""

    def _time_step(self, diameter: float) -> float:
        """The time step a run of particles of ``diameter`` [m] takes (the engines' rule)."""
        if self.config.time_step_s is not None:
            return self.config.time_step_s
        one = ParticleState.spheres(np.zeros((1, 3)), 0.5 * diameter, self.particle.density)
        return time_step(HertzMindlin((self.particle, self.wall), ()), one)[0]

    def _check_size(self, size: RunSize) -> None:
        """Refuse a run that cannot finish or fit: its estimate and the limit named."""
        budget = MEMORY_FRACTION * machine_memory()
        if size.particles > MAX_PARTICLES or size.memory_bytes > budget:
            raise ConfigError(
                f"{self.name} config: about {size.particles:.3g} particles "
                f"({size.memory_bytes / 2**30:.3g} GiB) from this geometry and particle "
                f"size; the limit is {MAX_PARTICLES:,} particles and "
                f"{budget / 2**30:.3g} GiB (half this machine's memory)")
        if size.steps > MAX_STEPS:
            raise ConfigError(
                f"{self.name} config: about {size.steps:.3g} steps ({size.simulated_s:.3g} s "
                f"simulated at a time step of {size.time_step_s:.3g} s); the limit is "
                f"{MAX_STEPS:.0e} steps")

    def model(self, params: ContactParameters) -> HertzMindlin:
        pairs = params.interactions(self.particle.name, self.wall.name)
        return HertzMindlin((self.particle, self.wall), pairs, rolling=self.config.rolling_model)

    def parameters(self, params: ContactParameters) -> ContactParameters:
        """The parameters a run uses: those the paper zeroes in this test set to 0 (unless
        ``zero_ignored`` is off)."""
        if self.config.zero_ignored and self.ignored:
            return params.model_copy(update=dict.fromkeys(self.ignored, 0.0))
        return params

    @property
    def engine(self) -> Engine:
        """The engine this test runs on (``demcal.experiments.engines``)."""
        return engine(self.config.engine)

    def engine_version(self) -> str:
        return self.engine.version()

    def digest(self, params: ContactParameters, seed: int) -> str:
        """SHA-256 of experiment, config, parameters, seed and engine version: a cache key
        (how a run is spread, ``RUN_ONLY``, is not part of it)."""
        config = {k: v for k, v in self.config.model_dump(exclude=RUN_ONLY).items()
                  if not (k in LATER_FIELDS and v is None)}
        key = {"experiment": self.name, "config": config,
               "params": params.model_dump(), "seed": seed, "engine": self.engine_version()}
        if self.protocol > 1:  # protocol 1 keeps the digests of before it was counted
            key["protocol"] = self.protocol
        law = ROLLING_LAWS[self.config.rolling_model].revision
        if self.engine.law_revisions and law > 1:  # likewise per rolling law
            key["law_revision"] = law
        text = json.dumps(key, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()

    def run(self, params: ContactParameters | None = None, seed: int = 0,
            observers: Sequence[Observer] = ()) -> Result:
        """Run once; ``observers`` (every, fn) watch the simulation (snapshots, logs)."""
        params = self.parameters(
            params or ContactParameters.from_records(self.particle.name, self.wall.name))
        if not isinstance(seed, int | np.integer) or seed < 0:
            raise ConfigError(f"seed = {seed!r}: must be an integer >= 0")
        if observers and not self.engine.observers:
            raise ConfigError(f"{self.name}: observers (snapshots, VTK) watch the built-in "
                              f"engine; with engine = {self.config.engine!r} use its dumps")
        t0, c0 = time.perf_counter(), COMPILE.seconds
        values, n, out, arrays = self._run_stable(params, int(seed), list(observers))
        compiled = COMPILE.seconds - c0
        return Result(self.name, values, n, out.time, out.step,
                      time.perf_counter() - t0 - compiled, int(seed), params,
                      self.config.model_dump(), self.digest(params, seed),
                      engine_version=self.engine_version(), compile_time_s=compiled,
                      arrays=arrays)

    def replicates(self, params: ContactParameters | None = None, count: int = 3,
                   seed: int = 0) -> list[Result]:
        """``count`` runs on ``run_seeds(seed, count)``."""
        if count < 1:
            raise ConfigError(f"replicates = {count}: must be >= 1")
        return [self.run(params, s) for s in run_seeds(seed, count)]

    def _run_stable(self, params: ContactParameters, seed: int, observers: list[Observer]):
        """``_run``; after an ``UnstableSimulationError`` at the default time step, again at
        half of it (``STEP_HALVINGS`` times at most). The values carry the step taken
        (``time_step_s``) and the halvings it needed. A time step set in the config is the
        user's: it is never changed."""
        try:
            for halvings in range(STEP_HALVINGS + 1):
                self._step_fraction = 0.5 ** halvings
                try:
                    values, n, out, arrays = self._run(params, seed, observers)
                except UnstableSimulationError as err:
                    if self.config.time_step_s is not None or halvings == STEP_HALVINGS:
                        raise
                    log.warning("%s (seed %d): %s; running again at half the time step",
                                self.name, seed, err)
                    continue
                values.update(time_step_s=out.dt, time_step_halvings=halvings)
                return values, n, out, arrays
        finally:
            self._step_fraction = 1.0

    @abstractmethod
    def _run(self, params: ContactParameters, seed: int, observers: list[Observer]
             ) -> tuple[dict[str, Any], int, Outcome, dict[str, np.ndarray]]:
        """The set-up and protocol, on ``self.engine`` (``_start``, the verbs, ``_finish``):
        the measured values, the particle count, the last run's ``Outcome`` and any arrays
        to keep."""

    def _start(self, params: ContactParameters, state: ParticleState, walls, gravity,
               observers: Sequence[Observer] = (), bounds=None):
        """A run of this set-up on the test's engine, ready for the protocol's verbs."""
        model, dt = self.model(params), self.config.time_step_s
        if dt is None and self._step_fraction < 1.0:
            dt = self._step_fraction * time_step(model, state)[0]
        return self.engine.start(model, state, walls, gravity, dt, observers, bounds)

    def _finish(self, run) -> Outcome:
        return self.engine.finish(run, self.config.mpi_ranks)


def replicate_seeds(seed: int, count: int) -> list[int]:
    """Independent seeds for ``count`` replicates (numpy's SeedSequence spawning)."""
    return [int(s.generate_state(1)[0]) for s in np.random.SeedSequence(seed).spawn(count)]


def run_seeds(seed: int, count: int) -> list[int]:
    """The seeds of ``count`` runs asked for with ``seed``: ``seed`` itself for one run (a
    single run is repeated by its own seed), else ``count`` independent seeds spawned from
    it (``replicate_seeds``)."""
    return [int(seed)] if count == 1 else replicate_seeds(seed, count)
