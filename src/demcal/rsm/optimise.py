"""Optimisation on fitted response surfaces: Derringer-Suich desirability, multi-start,
a ranked list of distinct solutions preferring the one nearest the design centre, and the
steepest-ascent rule that turns a climb into the CCD's levels.

Design-Expert maximises the overall desirability D = (prod d_i^r_i)^(1 / sum r_i) from many
random starts and lists the distinct optima; when a target can be met exactly (D = 1 on a
whole surface of solutions) the choice among them is a rule: here, the point nearest the
design centre in coded units (the paper picked B1 0.35, B2 0.30 at the centre, B3 0.074).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from demcal.doe.designs import Design, Factor
from demcal.errors import ConfigError, DemcalError
from demcal.rsm.model import ResponseSurface

GOALS = ("target", "minimize", "maximize")
TIE = 1e-4  # desirabilities this close are a tie, broken by the distance to the centre


@dataclass(frozen=True)
class Goal:
    """What one response should do: ``target`` (with ``low`` <= target <= ``high``),
    ``minimize`` or ``maximize`` between ``low`` and ``high``; ``weight`` shapes d (1 =
    linear), ``importance`` weighs it in D."""

    kind: str
    low: float
    high: float
    target: float | None = None
    weight: float = 1.0
    importance: float = 1.0

    def __post_init__(self) -> None:
        if self.kind not in GOALS:
            raise ConfigError(f"goal {self.kind!r}: allowed {', '.join(GOALS)}")
        if not self.high > self.low:
            raise ConfigError(f"goal: low {self.low}, high {self.high}: need high > low")
        if self.kind == "target" and not (self.target is not None
                                          and self.low <= self.target <= self.high):
            raise ConfigError(f"goal target {self.target}: must lie in [{self.low}, "
                              f"{self.high}]")
        if not (self.weight > 0 and self.importance > 0):
            raise ConfigError("goal: weight and importance must be > 0")

    def desirability(self, y):
        """Derringer-Suich d(y) in [0, 1]."""
        y = np.asarray(y, dtype=float)
        lo, hi, w = self.low, self.high, self.weight
        if self.kind == "maximize":
            return np.clip((y - lo) / (hi - lo), 0, 1) ** w
        if self.kind == "minimize":
            return np.clip((hi - y) / (hi - lo), 0, 1) ** w
        t = self.target
        up = np.clip((y - lo) / (t - lo), 0, 1) ** w if t > lo else (y >= lo) * 1.0
        down = np.clip((hi - y) / (hi - t), 0, 1) ** w if hi > t else (y <= hi) * 1.0
        return np.where(y <= t, up, down)


@dataclass(frozen=True)
class Solution:
    coded: np.ndarray
    actual: dict[str, float]
    responses: list[float]
    desirability: float
    distance_to_centre: float


def optimise(surfaces: list[ResponseSurface], goals: list[Goal],
             bounds: list[tuple[float, float]] | None = None, starts: int = 50, seed: int = 0,
             tolerance: float = 1e-3) -> list[Solution]:
    """Maximise D over the coded box ``bounds`` (default: each factor's -1..+1); returns the
    distinct solutions (coded distance > ``tolerance``), best D first and, within ``TIE`` of
    it, nearest the design centre first."""
    if len(surfaces) != len(goals) or not surfaces:
        raise ConfigError(f"optimise: {len(surfaces)} surfaces for {len(goals)} goals")
    factors = surfaces[0].factors
    k = len(factors)
    box = np.array(bounds if bounds is not None else [(-1.0, 1.0)] * k, dtype=float)
    if box.shape != (k, 2) or np.any(box[:, 1] < box[:, 0]):
        raise ConfigError(f"optimise: bounds {bounds}: need ({k}) (low, high) pairs")
    total = sum(g.importance for g in goals)

    def d_overall(x):
        ds = [g.desirability(s.predict(x[None, :])[0]) for s, g in zip(surfaces, goals,
                                                                        strict=True)]
        if min(ds) <= 0:
            return 0.0
        return float(np.exp(sum(g.importance * np.log(d) for g, d in zip(goals, ds,
                                                                          strict=True)) / total))

    def smooth(x):  # a smooth stand-in with the same maxima: distance of each response to
        # its goal, scaled by its range (the desirability itself is flat at 0 and at 1)
        cost = 0.0
        for s, g in zip(surfaces, goals, strict=True):
            y = s.predict(x[None, :])[0]
            span = g.high - g.low
            if g.kind == "target":
                cost += g.importance * ((y - g.target) / span) ** 2
            elif g.kind == "minimize":
                cost += g.importance * max(y - g.low, 0.0) / span
            else:
                cost += g.importance * max(g.high - y, 0.0) / span
        return cost

    targets_only = all(g.kind == "target" for g in goals)
    rng = np.random.default_rng(seed)
    found: list[np.ndarray] = []
    points = [np.zeros(k), *rng.uniform(box[:, 0], box[:, 1], (starts - 1, k))]
    for x0 in points:
        start = np.clip(x0, box[:, 0], box[:, 1])
        x = minimize(smooth, start, method="L-BFGS-B", bounds=box).x
        # a start that meets every target (to 1e-4 of each goal's range, well inside what
        # L-BFGS-B's stopping rule leaves) is moved along the target surface to the point
        # nearest the centre, so the tie rule below compares like with like
        if targets_only and smooth(x) < TIE ** 2 * len(goals):
            x = _nearest_centre(surfaces, goals, box, x)
        elif not targets_only:
            # minimize / maximize goals that compete: the stand-in's optimum is not D's
            # (it trades the responses linearly, D geometrically), so D itself is climbed
            # from there and from the start (Powell: D is flat where a d is 0 or 1)
            for y0 in (x, start):
                r = minimize(lambda z: -d_overall(z), y0, method="Powell", bounds=box,
                             options={"xtol": 1e-8, "ftol": 1e-12})
                if d_overall(r.x) > d_overall(x):
                    x = r.x
        found.append(x)
    out: list[Solution] = []
    for x in found:
        if any(np.linalg.norm(x - s.coded) <= tolerance for s in out):
            continue
        out.append(Solution(x, {f.name: float(f.decode(x[j])) for j, f in enumerate(factors)},
                            [float(s.predict(x[None, :])[0]) for s in surfaces],
                            d_overall(x), float(np.linalg.norm(x))))
    best = max(s.desirability for s in out)
    out.sort(key=lambda s: (-(s.desirability >= best - TIE), -s.desirability
                            if s.desirability < best - TIE else 0.0, s.distance_to_centre))
    return out


def _nearest_centre(surfaces, goals, box, x0) -> np.ndarray:
    """Among the points meeting every target, the one nearest the centre (SLSQP)."""
    cons = [{"type": "eq", "fun": (lambda x, s=s, g=g: s.predict(x[None, :])[0] - g.target)}
            for s, g in zip(surfaces, goals, strict=True)]
    r = minimize(lambda x: float(x @ x), x0, method="SLSQP", bounds=box, constraints=cons,
                 options={"ftol": 1e-12, "maxiter": 200})
    ok = r.success and all(abs(c["fun"](r.x)) < 1e-8 for c in cons)
    return r.x if ok else x0


def climb_levels(design: Design, responses, target: float) -> tuple[int, list[Factor]]:
    """The paper's steepest-ascent rule: the level of least relative error |y - target| /
    target and its two neighbours become the CCD's -1 / 0 / +1. A level without a response
    (NaN: no standing pile there) is not a candidate. Returns (best level index, the
    factors with low/high at the neighbours)."""
    y = np.asarray(responses, dtype=float)
    if y.shape != (design.runs,):
        raise ConfigError(f"climb: {y.size} responses for {design.runs} levels")
    if np.isnan(y).all():
        raise DemcalError("climb: no level has a response (no standing pile anywhere on the "
                          "path); check the ranges")
    error = np.abs(y - target) / abs(target)
    best = int(np.nanargmin(error))
    if best == 0 or best == design.runs - 1:
        raise DemcalError(f"climb: the least error is at the path's end (level {best + 1} of "
                          f"{design.runs}); extend the path beyond it")
    actual = design.actual
    factors = [Factor(f.name, float(actual[best - 1, j]), float(actual[best + 1, j]))
               for j, f in enumerate(design.factors)]
    return best, factors
