"""A test's particles as bodies: spheres, or rigid clumps of the material's grain shape.

``Bodies`` holds one row per grain: its mass centre, orientation quaternion (w, x, y, z) and
equal-volume diameter. It becomes an engine's ``ParticleState`` (free spheres for a round
grain, so a sphere test runs the sphere loop; clumps of the grain scaled by each diameter
otherwise), and is read back from the member spheres an engine leaves (``Outcome``): a
clump's pose is the rigid fit of its members (Kabsch), so either engine's output serves.
Insertion places each grain, turned by a uniformly random rotation, where none of its
members overlaps a sphere placed before (seeded).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from demcal.engine.clumps import ClumpTemplate, quaternion_from_matrix, rotation_matrices
from demcal.engine.insertion import (
    CylinderRegion,
    SizeDistribution,
    insert_clumps,
    insert_spheres,
)
from demcal.engine.state import ParticleState
from demcal.errors import DemcalError
from demcal.materials.shapes import Grain


@dataclass(frozen=True)
class Bodies:
    """Grains of ``grain``: ``center`` (n, 3) [m], ``orientation`` (n, 4), ``diameter`` (n,)
    [m] (equal-volume)."""

    grain: Grain
    center: np.ndarray
    orientation: np.ndarray
    diameter: np.ndarray

    @classmethod
    def empty(cls, grain: Grain) -> Bodies:
        return cls(grain, np.zeros((0, 3)), np.zeros((0, 4)), np.zeros(0))

    @property
    def n(self) -> int:
        return self.diameter.shape[0]

    @property
    def round(self) -> bool:
        return self.grain.size == 1

    def template(self) -> ClumpTemplate:
        return ClumpTemplate.of(self.grain, 1.0)

    def state(self, density: float, velocity=None) -> ParticleState:
        """The engine's particles: free spheres, or clumps (members in the grain's order)."""
        if self.round:
            return ParticleState.spheres(self.center, 0.5 * self.diameter, density,
                                         velocity=velocity)
        return ParticleState.clumped(self.template(), self.center, density,
                                     orientation=self.orientation, velocity=velocity,
                                     scale=self.diameter)

    def spheres(self) -> tuple[np.ndarray, np.ndarray]:
        """Member sphere centres (n k, 3) and radii (n k,) [m]."""
        if self.round:
            return self.center.copy(), 0.5 * self.diameter
        if self.n == 0:
            return np.zeros((0, 3)), np.zeros(0)
        offsets = self.grain.centers[None] * self.diameter[:, None, None]
        turned = np.einsum("nij,nkj->nki", rotation_matrices(self.orientation), offsets)
        return ((self.center[:, None] + turned).reshape(-1, 3),
                (self.grain.radii[None] * self.diameter[:, None]).reshape(-1))

    def mass(self, density: float) -> np.ndarray:
        return density * self.grain.volume * self.diameter**3

    def tops(self) -> np.ndarray:
        """Each grain's highest point [m]."""
        pos, rad = self.spheres()
        return (pos[:, 2] + rad).reshape(self.n, -1).max(axis=1)

    def select(self, keep: np.ndarray) -> Bodies:
        return Bodies(self.grain, self.center[keep].copy(), self.orientation[keep].copy(),
                      self.diameter[keep].copy())

    def join(self, other: Bodies) -> Bodies:
        return Bodies(self.grain, np.vstack([self.center, other.center]),
                      np.vstack([self.orientation, other.orientation]),
                      np.concatenate([self.diameter, other.diameter]))

    def placed(self, position: np.ndarray, radius: np.ndarray) -> Bodies:
        """The grains at the member spheres an engine left (``position``, ``radius``, in
        the members' order; a grain leaves the run whole). Grains keep their diameters."""
        pos = np.asarray(position, dtype=float).reshape(-1, 3)
        if self.round:
            return Bodies(self.grain, pos.copy(), np.tile([1.0, 0, 0, 0], (len(pos), 1)),
                          2.0 * np.asarray(radius, dtype=float))
        k = self.grain.size
        if len(pos) % k:
            raise DemcalError(f"{len(pos)} member spheres left: not whole grains of {k} (a "
                              "grain left the run in part; the engine must remove grains whole)")
        groups = pos.reshape(-1, k, 3)
        rad = np.asarray(radius, dtype=float).reshape(-1, k)
        diameter = rad[:, 0] / self.grain.radii[0]
        offsets = self.grain.centers[None] * diameter[:, None, None]
        rot, center = _rigid_fit(offsets, groups)
        quats = (np.array([quaternion_from_matrix(r) for r in rot]) if len(rot)
                 else np.zeros((0, 4)))
        return Bodies(self.grain, center, quats, diameter)


def insert(grain: Grain, region, sizes: SizeDistribution, seed: int,
           avoid: tuple[np.ndarray, np.ndarray] | None = None) -> Bodies:
    """Fill ``region`` with grains of equal-volume diameters from ``sizes``, clear of the
    spheres ``avoid``: spheres by random sequential addition, clumps by the same with each
    grain turned at random and every member checked (``engine.insertion``)."""
    if grain.size == 1:
        pos, rad = insert_spheres(region, sizes, None, seed=seed, avoid=avoid)
        return Bodies(grain, pos, np.tile([1.0, 0, 0, 0], (len(pos), 1)), 2.0 * rad)
    centre, turn, diameter = insert_clumps(region, grain.centers, grain.radii, sizes, seed,
                                           avoid)
    return Bodies(grain, centre, turn, diameter)


def pour(grain: Grain, sizes: SizeDistribution, radius: float, level: float, column: float,
         rounds: int, seed: int, settle: Callable[[Bodies, float, int], Bodies],
         floor: float = 0.0, test: str = "fill") -> tuple[Bodies, int]:
    """Fill a vertical container of ``radius`` [m] about the z axis to ``level`` [m] as a
    bench user does: pour a column of grains ``column`` [m] high on the bed (or from
    ``floor``), let it settle (``settle(bed, column_top, round)`` runs the container's
    walls and returns the grains left), strike off the grains whose centres lie above
    ``level``, and pour again while the bed's top is more than a grain below it, up to
    ``rounds``. Returns the bed and the rounds it took; ``test`` names the bench test in
    the error of a bed that stays short."""
    reach = grain.bounding_radius * sizes.largest  # a grain's largest half-extent
    margin = 1.01 * float(grain.radii.max()) * sizes.largest  # from the wall
    rng = np.random.SeedSequence(seed)
    bed = Bodies.empty(grain)
    top = 0.0
    for k in range(1, rounds + 1):
        base = max(top, floor)
        poured = insert(grain, CylinderRegion((0.0, 0.0, base), radius - margin, column),
                        sizes, seed=int(rng.spawn(1)[0].generate_state(1)[0]),
                        avoid=bed.spheres() if bed.n else None)
        bed = settle(bed.join(poured), base + column, k)
        bed = bed.select(bed.center[:, 2] <= level)  # strike off
        top = float(bed.tops().max()) if bed.n else 0.0
        if top >= level - 2 * reach:
            return bed, k
    raise DemcalError(f"{test}: the bed reached {top * 1e3:.1f} mm of the "
                      f"{level * 1e3:.1f} mm to fill after {rounds} pouring rounds; raise "
                      "max_fill_rounds or fill_column")


def _rigid_fit(body: np.ndarray, world: np.ndarray):
    """Rotations R (n, 3, 3) and centres c (n, 3) with world = c + R body, least squares
    per grain (Kabsch); the body points are about their grain's mass centre."""
    pb = body - body.mean(axis=1, keepdims=True)
    pw = world - world.mean(axis=1, keepdims=True)
    h = np.einsum("nki,nkj->nij", pb, pw)
    u, _, vt = np.linalg.svd(h)
    d = np.sign(np.linalg.det(np.einsum("nij,njk->nik", u, vt)))
    fix = np.ones((len(d), 3))
    fix[:, 2] = d
    rot = np.einsum("nji,nj,nkj->nik", vt, fix, u)  # V diag(1, 1, d) U^T
    center = world.mean(axis=1) - np.einsum("nij,nj->ni", rot, body.mean(axis=1))
    return rot, center
