"""Compiling the engine ahead of its runs.

``Simulation`` compiles the variant of the step loop its run needs (``steps.run_steps``:
with or without clumps, pairs, threads, walls other than planes, meshes, for one rolling
law) the first time a process steps one, unless numba's cache holds it. ``warm_up`` builds
the smallest simulation of each ``KINDS`` entry, per rolling law and thread count, and has
each compile (or load) its loop without making a step: a campaign, a container build or a
cluster node then pays the compile once, before its runs.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numba
import numpy as np

from demcal.contact.hertz_mindlin import HertzMindlin
from demcal.contact.rolling import DEFAULT_ROLLING, rolling_law
from demcal.engine.clumps import ClumpTemplate
from demcal.engine.insertion import CylinderRegion, SizeDistribution, insert_spheres
from demcal.engine.jit import COMPILE
from demcal.engine.simulation import PARALLEL_MIN_SPHERES, Simulation
from demcal.engine.state import ParticleState
from demcal.errors import ConfigError
from demcal.geometry.walls import Cylinder, Mesh, Plane, Plate
from demcal.materials import Interaction, load_material

RADIUS = 0.003  # [m]; the loops do not depend on sizes or materials
GRAIN, WALL = load_material("soybean_sn29"), load_material("acrylic")

# the kinds of run, as the bench tests build them; True: it has pairs of spheres, so a
# thread count above 1 gives it the parallel loop too
KINDS: dict[str, tuple[str, bool]] = {
    "sphere": ("one sphere on a plane (the drop and rolling tests)", False),
    "clump": ("one clump on a plane (the sliding test)", False),
    "pile": ("spheres in a cylinder on a plate (the repose test)", True),
    "bed": ("spheres in a box of planes", True),
    "mesh": ("spheres on a triangle mesh", True),
    "pair": ("two spheres and no walls (the collision test)", False),
}
BENCH_KINDS = ("sphere", "clump", "pile")


@dataclass(frozen=True)
class Warmed:
    """One loop warmed: its kind, rolling law, threads, and the seconds of compiling it
    took (0: numba's cache held it)."""

    kind: str
    law: str
    threads: int
    compile_s: float


def _spheres(n: int) -> np.ndarray:
    """n sphere centres on a cubic lattice above z = 0, within a 30 mm square."""
    side = int(np.ceil(n ** (1 / 3)))
    k = np.arange(n)
    return 2.2 * RADIUS * np.stack([k % side - side / 2, k // side % side - side / 2,
                                    k // side**2 + 1.0], axis=1)


def _set_up(kind: str, n: int) -> tuple[ParticleState, list]:
    floor = Plane((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), WALL.name)
    if kind == "sphere":
        return ParticleState.spheres([[0.0, 0.0, RADIUS]], RADIUS, GRAIN.density), [floor]
    if kind == "clump":
        template = ClumpTemplate.grid(2, 2, 2 * RADIUS)
        return ParticleState.clumped(template, [[0.0, 0.0, RADIUS]], GRAIN.density), [floor]
    if kind == "pile":  # as the repose test fills its cylinder
        region, sizes = CylinderRegion((0.0, 0.0, 0.0), 0.02, 0.01), SizeDistribution.constant(
            2 * RADIUS)
        pos, rad = insert_spheres(region, sizes, 4, seed=0)
        more = insert_spheres(region, sizes, 4, seed=1, avoid=(pos, rad))
        pos, rad = np.vstack([pos, more[0]]), np.concatenate([rad, more[1]])
        walls = [Plate((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), (1.0, 0.0, 0.0), (0.1, 0.1),
                       WALL.name),
                 Cylinder((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), 0.02, 0.05, WALL.name)]
        if n > len(pos):
            pos, rad = _spheres(n), np.full(n, RADIUS)
        return ParticleState.spheres(pos, rad, GRAIN.density), walls
    if kind == "pair":
        return ParticleState.spheres([[0.0, 0.0, 0.0], [3 * RADIUS, 0.0, 0.0]], RADIUS,
                                     GRAIN.density), []
    state = ParticleState.spheres(_spheres(n), RADIUS, GRAIN.density)
    if kind == "bed":
        return state, [floor, *(Plane((s * 0.05, 0.0, 0.0), (-s, 0.0, 0.0), WALL.name)
                                for s in (-1.0, 1.0))]
    square = np.array([[-0.05, -0.05, 0.0], [0.05, -0.05, 0.0], [0.05, 0.05, 0.0],
                       [-0.05, 0.05, 0.0]])
    return state, [Mesh(square, np.array([[0, 1, 2], [0, 2, 3]]), WALL.name)]


def plan(laws: Iterable[str] = (DEFAULT_ROLLING["builtin"],), threads: Iterable[int] = (1,),
         kinds: Iterable[str] = BENCH_KINDS) -> list[tuple[str, str, int]]:
    """The loops ``warm_up`` warms: (kind, law, threads) for each of ``kinds`` (``KINDS``),
    rolling law of ``laws`` and thread count of ``threads`` (a kind without pairs of spheres
    runs on one thread only)."""
    laws, kinds = list(laws), list(kinds)
    for law in laws:
        rolling_law(law)  # a ConfigError names the laws the engine runs
    for kind in kinds:
        if kind not in KINDS:
            raise ConfigError(f"kind {kind!r}: allowed {', '.join(KINDS)}")
    counts = sorted(set(threads))
    for count in counts:
        if not 1 <= count <= numba.config.NUMBA_NUM_THREADS:
            raise ConfigError(f"threads = {count}: must be in 1.."
                              f"{numba.config.NUMBA_NUM_THREADS} (this machine)")
    return [(kind, law, count) for law in laws for kind in kinds
            for count in (counts if KINDS[kind][1] else [1])]


def warm(kind: str, law: str, threads: int) -> Warmed:
    """Compile (or load from numba's cache) the step loop of one ``plan`` entry: its
    smallest simulation, set up and advanced by no step."""
    pairs = (Interaction(materials=(GRAIN.name, GRAIN.name), restitution=0.5,
                         static_friction=0.5, rolling_friction=0.05),
             Interaction(materials=(GRAIN.name, WALL.name), restitution=0.5,
                         static_friction=0.5, rolling_friction=0.05))
    model = HertzMindlin((GRAIN, WALL), pairs, rolling=law)
    t0 = COMPILE.seconds
    state, walls = _set_up(kind, PARALLEL_MIN_SPHERES if threads > 1 else 8)
    Simulation(model, state, walls, threads=threads)._advance(0)
    return Warmed(kind, law, threads, COMPILE.seconds - t0)


def warm_up(laws: Iterable[str] = (DEFAULT_ROLLING["builtin"],), threads: Iterable[int] = (1,),
            kinds: Iterable[str] = BENCH_KINDS) -> list[Warmed]:
    """``warm`` each loop of ``plan(laws, threads, kinds)``."""
    return [warm(*entry) for entry in plan(laws, threads, kinds)]
