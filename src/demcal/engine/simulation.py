"""Simulation: owns the contact model, the particles and the walls; runs compiled chunks."""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass

import numba
import numpy as np

from demcal.contact.hertz_mindlin import HertzMindlin, rayleigh_time_step
from demcal.engine import layout
from demcal.engine.layout import (
    CellGrid,
    ChunkBuffers,
    Clumps,
    PairBook,
    PairLists,
    Spheres,
    WallChunks,
    WallElements,
    WallLists,
    WallWork,
    law_tables,
)
from demcal.engine.pairs import contact_scratch
from demcal.engine.state import ParticleState
from demcal.engine.steps import run_steps
from demcal.engine.triggers import Condition, MovingEnergy, Outcome, Quantity
from demcal.engine.wall_contacts import wall_book, wall_list
from demcal.errors import ConfigError, DemcalError
from demcal.geometry.walls import Wall

log = logging.getLogger(__name__)

DEFAULT_RAYLEIGH_FRACTION = 0.2
# Steps between evaluations of time-dependent gravity and wall velocities (held constant
# at their mid-chunk value within the chunk: a midpoint rule).
DEFAULT_MOTION_EVERY = 100
# Below this many spheres a step runs serially: its parallel regions cost more than they
# save (measured on 2 cores, settled beds: 200 spheres 0.95x on 2 threads, the 456 of
# the repose case 0.7-1.05x, 500 1.25x, 1,000 1.4-1.56x). The same bits either way.
PARALLEL_MIN_SPHERES = 500


def pair_book(n: int, slots_per_sphere: int = 6) -> PairBook:
    """An empty pair book for n spheres (``demcal.engine.layout.PairBook``); the rebuilds
    grow it when a bed needs more slots."""
    size = slots_per_sphere * n + 64
    return PairBook(np.zeros(n + 1, dtype=np.int64), np.full(size, -1, dtype=np.int32),
                    np.zeros((layout.HIST, size)), np.zeros(size, dtype=np.bool_),
                    np.zeros(size, dtype=np.int32), np.zeros(size, dtype=np.int32))


def time_step(model: HertzMindlin, state: ParticleState, dt: float | None = None
              ) -> tuple[float, float]:
    """The one time-step rule of both engines: ``dt`` [s], by default
    ``DEFAULT_RAYLEIGH_FRACTION`` of the Rayleigh time of the critical (smallest, softest)
    particle; and that Rayleigh time. ``UnstableTimestepError`` above it."""
    mats = model.materials
    times = [rayleigh_time_step(r, mats[k].density, mats[k].shear_modulus,
                                mats[k].poisson_ratio)
             for r, k in zip(state.radius, state.material_type, strict=True)]
    rayleigh = min(times) if times else np.inf
    step = DEFAULT_RAYLEIGH_FRACTION * rayleigh if dt is None else float(dt)
    if not step > 0:
        raise ConfigError(f"dt = {dt}: must be > 0")
    if step > rayleigh:
        raise UnstableTimestepError(
            f"dt = {step:.3g} s exceeds the Rayleigh time {rayleigh:.3g} s of the smallest, "
            f"softest particle; use dt <= {DEFAULT_RAYLEIGH_FRACTION * rayleigh:.3g} s (20 %)")
    return float(step), float(rayleigh)


class UnstableSimulationError(DemcalError):
    """The integration blew up or a contact became implausible; the message says what to do."""


class UnstableTimestepError(ConfigError):
    """The time step is above the Rayleigh time of the softest, smallest particle."""


@dataclass
class Observer:
    """A callback ``fn(simulation)`` run every ``every`` steps."""

    every: int
    fn: Callable[[Simulation], None]


@dataclass(frozen=True)
class Contacts:
    """Contacts at the latest step: sphere ``i`` touches ``j`` (a sphere index, or for wall
    contacts a wall index in ``Simulation.walls``); ``force`` (M, 3) [N] acts on ``i``."""

    i: np.ndarray
    j: np.ndarray
    force: np.ndarray


class Simulation:
    """Spheres and clumps with Hertz-Mindlin contacts between themselves and walls.

    Run it with ``run(steps)``, or with the protocol verbs ``run_until`` (a
    ``triggers.Condition``), ``settle``, ``record``, ``set_wall_velocity`` and ``finish``,
    which ``demcal.liggghts.Deck`` offers too: a bench test written in them runs on either.

    Parameters
    ----------
    model : the contact model (materials, pair parameters, rolling law).
    state : the particles; their ``material_type`` indexes ``model.materials``.
    walls : planes, plates, cylinders, meshes as set up at time 0 (the simulation moves
        copies of their elements, not the objects).
    gravity : acceleration [m/s^2], a vector or a function of time returning one.
    dt : time step [s]; default 20 % of the Rayleigh time of the critical particle.
    max_wall_candidates : wall elements a particle may have within its radius plus the skin
        (a guard against a mesh far finer than the particles).
    skin : the Verlet skin as a fraction of the largest radius; the neighbour and wall lists
        are rebuilt when particles and walls together moved half of it.
    motion_every : steps between evaluations of time-dependent gravity and wall velocities.
    threads : threads of the parallel kernels (default: numba's current count,
        ``numba.get_num_threads()``, all cores unless set lower); results are the same bits
        for any count.
    bounds : (lower, upper) corners [m]; a free sphere whose centre leaves them is removed
        from the run, as LIGGGHTS drops atoms leaving its box (beans rolling off a plate
        would otherwise fall for ever). Default: no bounds.
    """

    def __init__(self, model: HertzMindlin, state: ParticleState, walls: list[Wall] = (),
                 gravity=(0.0, 0.0, -9.81), dt: float | None = None,
                 max_speed: float = 100.0, max_overlap: float = 0.1,
                 max_wall_candidates: int = 32, motion_every: int = DEFAULT_MOTION_EVERY,
                 bounds=None, skin: float = 0.3, threads: int | None = None):
        self.model = model
        self.tables = model.tables()
        t = self.tables
        self._tables = law_tables(t.e_star, t.g_star, t.beta, t.static_friction,
                                  t.rolling_friction, t.rolling_model, t.rolling_damping)
        self.state = state
        self.walls = list(walls)
        self._gravity_fn = gravity if callable(gravity) else None
        self.gravity = self._gravity_at(0.0) if callable(gravity) else np.asarray(gravity, float)
        if self.gravity.shape != (3,) or not np.all(np.isfinite(self.gravity)):
            raise ConfigError(f"gravity = {gravity!r}: must be a finite 3-vector [m/s^2]")
        self.step = 0
        self.max_speed = float(max_speed)
        self.max_overlap = float(max_overlap)
        if motion_every < 1:
            raise ConfigError(f"motion_every = {motion_every}: must be >= 1 step")
        self.motion_every = int(motion_every)
        most = numba.config.NUMBA_NUM_THREADS
        if threads is not None and not 1 <= threads <= most:
            raise ConfigError(f"threads = {threads}: must be in 1..{most} (this machine)")
        # numba's current count, not its maximum: a campaign's worker (one thread each) and
        # a caller of numba.set_num_threads keep the count they chose
        self.threads = numba.get_num_threads() if threads is None else int(threads)
        self._bounds = (np.array([[-np.inf] * 3, [np.inf] * 3]) if bounds is None
                        else np.array(bounds, dtype=float).reshape(2, 3))
        if not np.all(self._bounds[1] > self._bounds[0]):
            raise ConfigError(f"bounds = {bounds!r}: need upper > lower in x, y and z")
        self.observers: list[Observer] = []
        self.events: dict[str, int | None] = {}
        self.energy: dict[str, float] = {}
        self._series: dict[str, list] = {}
        self._records: dict[str, Observer] = {}
        self._halted: str | None = None
        self._check_types()
        self.dt, self.rayleigh_dt = time_step(model, state, dt)
        n = state.n
        self._force = state.mass[:, None] * self.gravity[None, :] * state.free[:, None]
        self._torque = np.zeros((n, 3))
        self._est = (np.zeros((n, 3)), np.zeros((n, 3)))
        self._flags = np.zeros(3, dtype=np.int64)
        c = state.clumps
        self._clump_force = c.mass[:, None] * self.gravity[None, :]
        self._clump_torque = np.zeros((c.n, 3))
        if not 0.0 < skin <= 2.0:
            raise ConfigError(f"skin = {skin}: must be in (0, 2] (a fraction of the radius)")
        self._skin = float(skin)
        self._setup_walls(max_wall_candidates)
        self._setup_grid()
        # the step loop's variant, once (a sphere removed later does not change it, so a run
        # compiles one loop): pairs if there are two bodies (each free sphere and each
        # clump), threads if the pairs are many
        bodies = int(np.count_nonzero(state.body == layout.FREE)) + c.n
        self._with_pairs = bodies > 1
        self._loop_threads = (self.threads if self._with_pairs and self.threads > 1
                              and n >= PARALLEL_MIN_SPHERES else None)

    # ------------------------------------------------------------------ set-up

    def _check_types(self) -> None:
        mats = self.model.materials
        t = self.state.material_type
        if np.any(t < 0) or np.any(t >= len(mats)):
            raise ConfigError(f"material_type {np.unique(t)}: must index the model's "
                              f"{len(mats)} materials")
        walls = [mats[k].name for k in np.unique(t) if mats[k].kind != "particle"]
        if walls:
            raise ConfigError(f"particles of wall material {walls}: use a particle material")

    def _setup_walls(self, max_candidates: int) -> None:
        if not (isinstance(max_candidates, int | np.integer) and max_candidates >= 1):
            raise ConfigError(f"max_wall_candidates = {max_candidates!r}: must be an integer "
                              ">= 1")
        kinds, rows, types, groups = [], [], [], []
        for g, wall in enumerate(self.walls):
            if not isinstance(wall, Wall):
                raise ConfigError(f"walls[{g}] = {wall!r}: not a wall (Plane, Plate, Cylinder, "
                                  "Mesh)")
            k, r = wall.elements()
            kinds.append(k)
            rows.append(r)
            types.append(np.full(k.size, self.tables.type_of(wall.material), dtype=np.int64))
            groups.append(np.full(k.size, g, dtype=np.int64))
        kind = self._cat(kinds, 0, np.int64)
        self._group = self._cat(groups, 0, np.int64)
        self._wall_velocity = [w.velocity for w in self.walls]
        self._walls = WallElements(kind, self._cat(rows, (0, layout.GEOM), float),
                                   np.zeros((kind.size, 3)), self._cat(types, 0, np.int64),
                                   self._group)
        self._set_wall_velocities(0.0)
        # None: planes only, no triangles; the step loop is compiled without the others' code
        self._shapes = None if np.all(kind == layout.PLANE) else True
        self._meshes = True if np.any(kind == layout.TRIANGLE) else None
        n, g = self.state.n, len(self.walls)
        r_max = float(self.state.radius.max()) if n else 1.0
        # the wall list is grown at the first build
        self._wall_books = WallLists(wall_book(n, 64), wall_book(n, 64), wall_list(64))
        chunks = layout.FORCE_CHUNKS
        self._wall_work = WallWork(
            WallChunks(np.zeros((chunks, max_candidates, 6)), np.zeros((chunks, g + 1, 8)),
                       np.zeros((chunks, 2), np.int64), np.zeros((g, 3))),
            np.full((n, 3), np.inf),  # positions at the last build (inf: stale at once)
            np.zeros(kind.size), self._skin * r_max, np.zeros((g, 3)))

    @staticmethod
    def _cat(parts, shape, dtype):
        return np.concatenate(parts) if parts else np.zeros(shape, dtype)

    def _set_wall_velocities(self, t: float) -> None:
        vel = self._walls.wvel
        for g, wall in enumerate(self.walls):
            vel[self._group == g] = wall.velocity_at(t, self._wall_velocity[g])

    def set_wall_velocity(self, wall: int, velocity) -> None:
        """From now on move ``walls[wall]`` at ``velocity``: a vector [m/s] or a function of
        time (the wall objects themselves are not changed)."""
        if not 0 <= wall < len(self.walls):
            raise ConfigError(f"wall = {wall}: must index the {len(self.walls)} walls")
        self._wall_velocity[wall] = velocity
        self._set_wall_velocities(self.time)

    def _gravity_at(self, t: float) -> np.ndarray:
        g = np.asarray(self._gravity_fn(t), dtype=float)
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            raise ConfigError(f"gravity at t = {t:g} s = {g.tolist()}: must be a finite "
                              "3-vector [m/s^2]")
        return g

    def _setup_grid(self) -> None:
        """Cells of the largest diameter plus the skin over the particles' bounding box, at
        most 8 per particle (a sparse spread gets larger cells), and the Verlet list."""
        n = self.state.n
        r_max = float(self.state.radius.max()) if n else 1.0
        self._grid = CellGrid(2.0 * r_max, np.full(max(8 * n, 64), -1, dtype=np.int64),
                              np.full(n, -1, dtype=np.int64), np.zeros(7))
        chunks = layout.FORCE_CHUNKS
        self._pairs = PairLists(
            pair_book(n), pair_book(n),
            ChunkBuffers(np.zeros((chunks - 1, n, 3)), np.zeros((chunks - 1, n, 3)),
                         np.zeros(chunks, dtype=np.int64)),
            contact_scratch(n, 64))  # grown to the slots in use at the first build

    # ------------------------------------------------------------------ running

    @property
    def time(self) -> float:
        return self.step * self.dt

    @property
    def time_dependent(self) -> bool:
        return self._gravity_fn is not None or any(callable(v) for v in self._wall_velocity)

    def add_observer(self, every: int, fn: Callable[[Simulation], None]) -> None:
        """Call ``fn(self)`` every ``every`` steps during ``run``."""
        if every < 1:
            raise ConfigError(f"observer every = {every}: must be >= 1 step")
        self.observers.append(Observer(every, fn))

    def run(self, steps: int) -> None:
        """Advance ``steps`` time steps; observers run between compiled chunks."""
        if steps < 0:
            raise ConfigError(f"steps = {steps}: must be >= 0")
        if self._halted:
            return
        end = self.step + steps
        while self.step < end:
            due = [o.every - self.step % o.every for o in self.observers]
            if self.time_dependent:
                due.append(self.motion_every - self.step % self.motion_every)
            chunk = min([end - self.step, *due])
            if self.time_dependent:
                mid = self.time + 0.5 * chunk * self.dt
                if self._gravity_fn is not None:
                    self.gravity = self._gravity_at(mid)
                self._set_wall_velocities(mid)
            self._advance(chunk)
            for o in self.observers:
                if self.step % o.every == 0:
                    o.fn(self)

    # ------------------------------------------------------------------ protocol verbs
    # The same verbs as ``demcal.liggghts.Deck``'s, so that an experiment writes its protocol
    # once: run, run_until, settle, set_wall_velocity, record, finish.

    def run_until(self, condition: Condition, every: int, cap_steps: int, label: str,
                  required: bool = False) -> bool:
        """Run chunks of ``every`` steps until ``condition`` holds at the end of one, or
        ``cap_steps`` have passed; ``events[label]`` is the step it held at (None: it did
        not). ``required``: if it did not, the protocol stops here (the later verbs do
        nothing and ``finish`` names the label). Returns whether it held."""
        if self._halted:
            return False
        every = max(int(every), 1)
        start = {"step": self.step}
        for q in condition.frozen():
            start[q] = q.q.value(self, start)
        end = self.step + int(cap_steps)
        while True:
            self.run(every)
            if condition.holds(self, start):
                self.events[label] = self.step
                return True
            if self.step >= end:
                self.events[label] = None
                if required:
                    self._halted = label
                return False

    def settle(self, energy_per_particle: float, every: int, cap_steps: int, label: str,
               required: bool = False) -> bool:
        """``run_until`` the moving energy per particle (``triggers.MovingEnergy``) is below
        ``energy_per_particle`` [J]; ``energy[label]``: its last value."""
        if self._halted:
            return False
        energy = MovingEnergy()
        held = self.run_until(energy < energy_per_particle, every, cap_steps, label, required)
        self.energy[label] = energy.value(self, {})
        return held

    def record(self, name: str, quantities: tuple[Quantity, ...], every: int = 1) -> None:
        """From now on, every ``every`` steps (and now), add a row (step, quantities...) to
        ``series[name]``."""
        rows = self._series.setdefault(name, [])

        def sample(sim):
            rows.append([sim.step, *(q.value(sim, {}) for q in quantities)])

        sample(self)
        self._records[name] = Observer(int(every), sample)
        self.observers.append(self._records[name])

    def stop_record(self, name: str) -> None:
        self.observers.remove(self._records.pop(name))

    def finish(self) -> Outcome:
        """The protocol's ``Outcome``: the particles left, events, series, steps."""
        s = self.state
        keep = ~s.removed
        return Outcome(s.position[keep].copy(), s.radius[keep].copy(), s.velocity[keep].copy(),
                       dict(self.events), dict(self.energy),
                       {k: np.array(v, dtype=float) for k, v in self._series.items()},
                       self.step, self.dt, self._halted)

    def _advance(self, steps: int) -> None:
        """``run_steps`` with None for what this run does not use (clumps, two bodies,
        threads, walls other than planes, meshes): its compiled loop has none of their
        code."""
        s, c = self.state, self.state.clumps
        spheres = Spheres(s.position, s.velocity, s.angular_velocity, s.radius, s.mass,
                          s.material_type, s.body)
        clumps = Clumps(c.position, c.velocity, c.angular_momentum, c.orientation, c.mass,
                        1.0 / c.inertia, self._clump_force, self._clump_torque,
                        s.offset) if c.n else None
        pairs = self._pairs if self._with_pairs else None
        threads = self._loop_threads
        if threads is not None:
            numba.set_num_threads(threads)
        done, pairs, self._wall_books = run_steps(
            steps, self.step, self.dt, self.gravity, spheres, 1.0 / s.inertia, clumps,
            self._tables,
            self._walls, self._wall_work, self._wall_books, self._grid, pairs,
            self._force, self._torque, self._est, self._bounds, self.max_speed,
            self.max_overlap, self._flags, threads, self._shapes, self._meshes)
        if pairs is not None:
            self._pairs = pairs
        self.step += done
        if self._flags[0] != layout.OK:
            self._raise_flag()

    def _raise_flag(self) -> None:
        code, i, step = (int(v) for v in self._flags)
        body = int(self.state.body[i]) if 0 <= i < self.state.n else -1
        who = f"particle {i}" + (f" (of clump {body})" if body >= 0 else "")
        what = {
            layout.NOT_FINITE: f"{who} reached a non-finite position or velocity; "
                                f"reduce dt (now {self.dt:.3g} s)",
            layout.TOO_FAST: f"{who} exceeded max_speed = {self.max_speed} m/s; reduce "
                              f"dt (now {self.dt:.3g} s) or check the set-up",
            layout.DEEP_OVERLAP: f"{who} overlaps by more than max_overlap = "
                                  f"{self.max_overlap} of its radius; reduce dt (now "
                                  f"{self.dt:.3g} s) or the impact speed, or check that no "
                                  "particle starts inside a wall",
            layout.WALL_OVERFLOW: f"{who} has more wall elements near it than "
                                  f"max_wall_candidates = "
                                  f"{self._wall_work.chunks.scratch.shape[1]}; "
                                   "raise it or use a coarser mesh",
        }[code]
        raise UnstableSimulationError(f"step {step}: {what}")

    # ------------------------------------------------------------------ measuring

    def contacts(self) -> int:
        """Number of particle-particle contacts at the latest step."""
        book = self._pairs.book
        return int(book.touch[:book.start[-1]].sum())

    def neighbour_pairs(self) -> int:
        """Pairs in the neighbour list (spheres of two bodies within the skin) at its latest
        build, each once: the pairs the contact pass checks at every step."""
        return int(self._pairs.book.start[-1])

    def particle_contacts(self) -> Contacts:
        """Particle-particle contacts at the latest step, each once (i < j)."""
        book = self._pairs.book
        slot = np.nonzero(book.touch[:book.start[-1]])[0]
        return Contacts(book.owner[slot].astype(np.int64), book.nbr[slot].astype(np.int64),
                        book.hist[6:9, slot].T.copy())

    def wall_contacts(self) -> Contacts:
        """Particle-wall contacts at the latest step; ``j`` is the wall's index."""
        book = self._wall_books.book
        m = int(np.count_nonzero(book.near >= 0))
        sphere = np.repeat(book.near[:m], np.diff(book.start[:m + 1]))
        slot = np.nonzero(book.touch[:book.start[m]])[0]
        return Contacts(sphere[slot], self._group[book.elem[slot]],
                        book.hist[6:9, slot].T.copy())

    def contact_torques(self) -> np.ndarray:
        """Torque [N m] about each sphere's centre from its contacts (friction arms and
        rolling resistance, particles and walls) at the latest step, (n, 3), a copy."""
        return self._torque.copy()

    def coordination_number(self) -> float:
        """Mean number of particle-particle contacts per sphere."""
        return 2.0 * self.contacts() / self.state.n if self.state.n else 0.0

    def wall_geometry(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The wall elements where they are now: (kinds, geometry rows, wall index), copies
        (``demcal.engine.layout`` documents the rows)."""
        w = self._walls
        return w.kind.copy(), w.geom.copy(), w.group.copy()

    def wall_force(self, wall: int) -> np.ndarray:
        """Force [N] the particles exert on ``walls[wall]`` at the latest step."""
        return self._wall_work.chunks.load[wall].copy()

    def memory_bytes(self) -> int:
        """Bytes held in the arrays of the state, histories, walls and neighbour grid."""
        arrays = [*vars(self.state).values(), *vars(self.state.clumps).values(),
                  *(a for part in self._wall_books for a in part),
                  *self._wall_work.chunks, *self._wall_work[1:], *self._walls, *self._grid,
                  *(a for part in self._pairs for a in part),
                  self._force, self._torque, *self._est]
        return int(sum(a.nbytes for a in arrays if isinstance(a, np.ndarray)))

    def wall_impulse(self, wall: int) -> np.ndarray:
        """Time integral [N s] of the force on ``walls[wall]`` since the start."""
        return self._wall_work.impulse[wall].copy()
