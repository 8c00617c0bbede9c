"""Particle-particle restitution: two grains collide as pendulums (bench: two grains hung on
threads, one released to strike the other at rest; high-speed video or the swing heights
give their speeds along the line of swing before and after).

Each of ``collisions`` impacts is one run: the striker moves along x at
``impact_speed_m_s`` onto the target at rest, its centre off the target's line by an
offset drawn from a normal of ``offset_std_mm`` in y and z (a bench never aligns two
threads exactly), both grains turned by uniformly random rotations (a grain of several
spheres). Gravity is left out: at the bottom of a swing the threads carry the weight, and
the contact lasts a tenth of a millisecond. After the contact, and any second touch of a
turning grain, each grain's mass-centre velocity is fitted to its members' velocities
(a rigid body's v = V + w x r). The bench reads the restitution along the line of swing,
e = (V2x' - V1x') / (V1x - V2x), and so does this test; their mean is the result.

Only the pair contact acts, so only B1, B2 and B3 enter. For spheres without friction the
read restitution is e cos^2(a) - sin^2(a), sin a = b / (R1 + R2) at an offset b (impulse
theory: the normal relative velocity reverses by e, the tangential one is kept); the
offsets' spread lowers the mean below the contact's e by about (1 + e) <b^2> / (R1 + R2)^2,
0.6 % at 0.5 mm for SN29.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Annotated

import numpy as np
from pydantic import Field

from demcal import units
from demcal.engine.insertion import random_quaternions
from demcal.errors import DemcalError
from demcal.experiments.base import (
    ContactParameters,
    Experiment,
    ExperimentConfig,
    Observer,
    RunSize,
)
from demcal.experiments.grains import Bodies

GAP = 0.02  # the grains' gap at the start, in grain diameters
CONTACTS = 200  # the run lasts the approach and this many Hertz contact times


class CollisionConfig(ExperimentConfig):
    """``impact_speed_m_s``: the striker's speed at impact (a 0.5 m pendulum released at
    27 degrees); ``offset_std_mm``: the bench's misalignment of the two centres, per
    transverse axis; ``collisions``: impacts averaged (a bench repeats 10)."""

    impact_speed_m_s: Annotated[float, Field(gt=0, le=20)] = 1.0
    offset_std_mm: Annotated[float, Field(ge=0, le=10)] = 0.5
    collisions: Annotated[int, Field(ge=1, le=1000)] = 10
    diameter_mm: Annotated[float, Field(gt=0, le=100)] | None = None


class CollisionTest(Experiment):
    name = "collision"
    engine_loop = "pair"
    Config = CollisionConfig

    def _run(self, params: ContactParameters, seed: int, observers: list[Observer]):
        c, d = self.config, self._diameter()
        rng = np.random.default_rng(seed)
        turns = random_quaternions(rng, 2 * c.collisions).reshape(c.collisions, 2, 4)
        offsets = rng.normal(0.0, c.offset_std_mm * units.MM, (c.collisions, 2))
        reach = self.grain.bounding_radius * d  # the farthest member surface from the centre
        read, steps, out = [], 0, None
        for turn, (by, bz) in zip(turns, offsets, strict=True):
            gap = GAP * d
            centre = np.array([[-(2.0 * reach + gap), by, bz], [0.0, 0.0, 0.0]])
            bodies = Bodies(self.grain, centre, turn, np.full(2, d))
            bodies = _clear(bodies, gap)
            state = bodies.state(self.particle.density,
                                 velocity=np.array([[c.impact_speed_m_s, 0.0, 0.0],
                                                    [0.0, 0.0, 0.0]]))
            run = self._start(params, state, [], (0.0, 0.0, 0.0), observers)
            approach = 4.0 * reach / c.impact_speed_m_s
            run.run(int((approach + CONTACTS * self._contact_time()) / run.dt) + 1)
            out = self._finish(run)
            v1, v2 = self._centre_velocities(bodies, out)
            read.append(float((v2[0] - v1[0]) / c.impact_speed_m_s))
            steps += out.step
        e = np.array(read)
        if np.any(e < -1.0) or np.any(e > 1.0 + 1e-9):
            raise DemcalError(f"collision: read restitutions {e.min():.3g}-{e.max():.3g} "
                              "outside -1..1: the grains did not part cleanly")
        values = {"restitution": float(e.mean()),
                  "restitution_std": float(e.std(ddof=1)) if e.size > 1 else 0.0,
                  "restitution_by_collision": e.tolist(),
                  "offset_by_collision_mm": (np.hypot(*offsets.T) / units.MM).tolist(),
                  "impact_speed_m_s": c.impact_speed_m_s, "collisions": int(e.size)}
        return values, 2 * self.grain.size, dataclasses.replace(out, step=steps), {}

    def _centre_velocities(self, bodies: Bodies, out) -> tuple[np.ndarray, np.ndarray]:
        """Each grain's mass-centre velocity from its members' final velocities."""
        placed = bodies.placed(out.position, out.radius)
        k = self.grain.size
        pos = out.position.reshape(2, k, 3)
        vel = out.velocity.reshape(2, k, 3)
        return tuple(_rigid_velocity(pos[g] - placed.center[g], vel[g]) for g in range(2))

    def _diameter(self) -> float:
        c = self.config
        return c.diameter_mm * units.MM if c.diameter_mm else self.particle.particle.diameter

    def _contact_time(self) -> float:
        """Hertz's contact time of two equal spheres of the grain's size at the impact speed
        (Johnson 1985, Eq. 11.24), an upper scale for a member's contact."""
        p, d = self.particle, self._diameter()
        r_star, m = 0.25 * d, p.density * math.pi / 6.0 * d**3
        e_star = p.youngs_modulus / (2.0 * (1.0 - p.poisson_ratio**2))
        return 2.868 * ((0.5 * m) ** 2 / (r_star * e_star**2 * self.config.impact_speed_m_s)
                        ) ** 0.2

    def _size(self) -> RunSize:
        c, d = self.config, self._diameter()
        member = 2.0 * float(self.grain.radii.min()) * d
        one = 4.0 * self.grain.bounding_radius * d / c.impact_speed_m_s \
            + CONTACTS * self._contact_time()
        return RunSize(2 * self.grain.size, one * c.collisions, self._time_step(member))


def _clear(bodies: Bodies, gap: float) -> Bodies:
    """The striker, set back by its reach and ``gap`` (clear whatever the turns), moved
    along x until its nearest member is ``gap`` [m] from the target's: the first touch
    comes at once."""
    pos, rad = bodies.spheres()
    k = len(rad) // 2
    a, ra, b, rb = pos[:k], rad[:k], pos[k:], rad[k:]

    def closest(shift: float) -> float:
        d = np.linalg.norm(a[:, None] + np.array([shift, 0.0, 0.0]) - b[None], axis=2)
        return float((d - ra[:, None] - rb[None]).min())

    lo, hi = 0.0, -float(bodies.center[0, 0])  # clear at lo; at hi the centres meet
    for _ in range(60):  # bisection: the gap closes as the striker comes on
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if closest(mid) > gap else (lo, mid)
    centre = bodies.center.copy()
    centre[0, 0] += lo
    return Bodies(bodies.grain, centre, bodies.orientation, bodies.diameter)


def _rigid_velocity(r: np.ndarray, v: np.ndarray) -> np.ndarray:
    """V of v_i = V + w x r_i, least squares over the members (exact for one sphere)."""
    if len(r) == 1:
        return v[0]
    rows = []
    for ri in r:
        cross = np.array([[0.0, ri[2], -ri[1]], [-ri[2], 0.0, ri[0]], [ri[1], -ri[0], 0.0]])
        rows.append(np.hstack([np.eye(3), cross]))  # w x r = -[r]x w
    sol = np.linalg.lstsq(np.vstack(rows), v.reshape(-1), rcond=None)[0]
    return sol[:3]

