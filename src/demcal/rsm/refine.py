"""Sequential refinement of a quadratic response surface toward a target value, for a noisy
simulator: runs placed where they most shrink the confidence interval of the predicted
mean at the solution (and on the target contour next to it), refitted after every batch,
until that interval is within a tolerance or the budget is spent.

The surrogate is the ordinary least-squares quadratic of ``rsm.model`` on every single run
(replicates kept apart, so pure error comes from true replicates), not a Gaussian process:
the interval then is the exact t interval of the mean for a model that the ANOVA and the
lack-of-fit test check, it has no fitted length scales whose plug-in estimate would make
it overconfident on ~100 noisy runs, and where the next runs help most is closed-form.
Adding a run with model row c to a design with A = (X'X)^-1 lowers the variance of the
fitted mean at a point with row f by sigma^2 (f' A c)^2 / (1 + c' A c) (Sherman-Morrison),
whatever the response turns out to be; a batch is chosen greedily by that rule.

The answer of one response over three factors is a surface, not a point; the solution
reported is the point of the target contour nearest the design centre (as the paper
chose). ``factor_interval`` gives the range of one factor, the others held, over which
the predicted mean is consistent with the target at 95 %.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy import stats

from demcal.doe.designs import Design, Factor
from demcal.errors import ConfigError
from demcal.rsm.model import ResponseSurface, fit_response_surface, model_matrix
from demcal.rsm.optimise import Goal, Solution, optimise

STOP_TOLERANCE, STOP_BUDGET = "tolerance", "budget"
MIN_DF = 5  # residual degrees of freedom below which an interval is not trusted to stop on


@dataclass(frozen=True)
class Target:
    """A target value with its standard error and the degrees of freedom of that error
    (exact: 0 and infinite; n bench repeats: std / sqrt(n) and n - 1)."""

    value: float
    standard_error: float = 0.0
    df: float = math.inf

    @classmethod
    def of(cls, values) -> Target:
        """The mean of repeated bench values (one value: an exact target)."""
        v = np.atleast_1d(np.asarray(values, dtype=float))
        if v.size == 0 or not np.all(np.isfinite(v)):
            raise ConfigError(f"target {values!r}: need finite values")
        if v.size == 1:
            return cls(float(v[0]))
        return cls(float(v.mean()), float(v.std(ddof=1) / math.sqrt(v.size)), v.size - 1.0)

    @classmethod
    def from_summary(cls, mean: float, std: float | None, n: int) -> Target:
        if std is None or n < 2:
            return cls(float(mean))
        return cls(float(mean), float(std) / math.sqrt(n), n - 1.0)

    def interval(self, level: float = 0.95) -> tuple[float, float]:
        h = 0.0 if self.standard_error == 0 else \
            float(stats.t.ppf(0.5 + level / 2, self.df)) * self.standard_error
        return self.value - h, self.value + h


@dataclass(frozen=True)
class Step:
    """One refit: the runs it used, its solution (coded), that point's mean interval and
    the residual degrees of freedom behind it."""

    runs: int
    solution: np.ndarray
    predicted: float
    half_width: float
    df: int


@dataclass(frozen=True)
class Refinement:
    """The result: the final surface on every usable run, its solution and the interval
    of the mean there, why it stopped, every refit, and the runs added (coded, response;
    NaN marks a run the simulator declared unusable)."""

    surface: ResponseSurface
    solution: Solution
    half_width: float
    stopped: str
    tolerance: float
    steps: list[Step]
    added: np.ndarray
    added_response: np.ndarray

    @property
    def met(self) -> bool:
        return self.stopped == STOP_TOLERANCE


def fit_runs(factors, coded, response) -> ResponseSurface:
    """The quadratic on every run whose response is finite (NaN: excluded)."""
    x = np.asarray(coded, dtype=float)
    y = np.asarray(response, dtype=float)
    ok = np.isfinite(y)
    return fit_response_surface(Design("runs", tuple(factors), x[ok]), y[ok])


def solve_target(surface: ResponseSurface, target: float, bounds, seed: int = 0,
                 starts: int = 12) -> Solution:
    """The point of the target contour nearest the design centre, inside ``bounds``
    (coded); the best compromise if the target cannot be met there."""
    return solve_targets([surface], [target], bounds, seed, starts)


def contour_points(surface: ResponseSurface, x0, target: float, bounds, radius: float
                   ) -> np.ndarray:
    """``x0`` and points of the target contour about ``radius`` (coded) from it: steps
    along the contour's tangent plane at x0, each pulled back onto the contour along the
    gradient (Newton), kept inside ``bounds``."""
    x0 = np.asarray(x0, dtype=float)
    box = np.asarray(bounds, dtype=float)
    k = x0.size
    g = gradient(surface.predict, x0)
    if not np.any(g):
        return x0[None, :]
    # orthonormal tangent directions: the null space of the gradient
    tangents = np.linalg.svd(g[None, :])[2][1:]
    out = [x0]
    for t in tangents[:k - 1]:
        for sign in (1.0, -1.0):
            x = np.clip(x0 + sign * radius * t, box[:, 0], box[:, 1])
            for _ in range(20):
                gx = gradient(surface.predict, x)
                r = float(surface.predict(x[None, :])[0]) - target
                if abs(r) < 1e-10 or not np.any(gx):
                    break
                x = np.clip(x - r * gx / float(gx @ gx), box[:, 0], box[:, 1])
            out.append(x)
    return np.array(out)


def gradient(predict, x, h: float = 1e-6) -> np.ndarray:
    """The central-difference gradient of ``predict`` (points (m, k) -> (m,)) at ``x``."""
    x = np.asarray(x, dtype=float)
    e = np.eye(x.size) * h
    return np.array([(predict((x + e[j])[None, :])[0] - predict((x - e[j])[None, :])[0])
                     / (2 * h) for j in range(x.size)])


def pick_batch(surface: ResponseSurface, objective, candidates, m: int) -> np.ndarray:
    """``m`` runs among ``candidates`` (repeats allowed), picked one by one, each where it
    lowers the summed variance of the fitted mean at the ``objective`` points most."""
    terms = [(), *surface.terms]
    a = np.linalg.pinv(_information(surface))
    f = model_matrix(np.atleast_2d(objective), terms)
    c = model_matrix(np.atleast_2d(candidates), terms)
    picked = []
    for _ in range(m):
        ac = c @ a  # (n_cand, p)
        gain = ((f @ ac.T) ** 2).sum(axis=0) / (1.0 + np.einsum("ij,ij->i", ac, c))
        best = int(np.argmax(gain))
        picked.append(best)
        v = a @ c[best]
        a = a - np.outer(v, v) / (1.0 + c[best] @ v)
    return np.atleast_2d(candidates)[picked]


def _information(surface: ResponseSurface) -> np.ndarray:
    x = model_matrix(surface.coded, [(), *surface.terms])
    return x.T @ x


def refine(factors: tuple[Factor, ...], coded, response, target: float,
           simulate: Callable[[np.ndarray], np.ndarray], *, bounds, budget: int,
           tolerance: float = 0.5, batch: int = 10, radius: float = 0.25, seed: int = 0,
           level: float = 0.95) -> Refinement:
    """Refine the quadratic of ``response`` over ``coded`` runs toward ``target``.

    ``simulate(points)`` takes coded points (m, k) and returns their responses (m,), NaN
    for a run to leave out of the fit (it still counts against ``budget``, the most runs to
    add). Stops when the ``level`` interval of the predicted mean at the solution is within
    ±``tolerance`` on at least ``MIN_DF`` residual degrees of freedom (``stopped =
    "tolerance"``) or when the budget is spent (``"budget"``).
    """
    def one(points):
        new = np.asarray(simulate(points), dtype=float).ravel()
        if new.shape != (len(points),):
            raise ConfigError(f"refine: simulate returned {new.size} values for "
                              f"{len(points)} points")
        return new[:, None]

    r = refine_jointly(factors, coded, np.asarray(response, dtype=float)[:, None], [target],
                       one, bounds=bounds, budget=budget, tolerances=[tolerance],
                       batch=batch, radius=radius, seed=seed, level=level)
    steps = [Step(st.runs, st.solution, float(st.predicted[0]), float(st.half_width[0]),
                  st.df) for st in r.steps]
    return Refinement(r.surfaces[0], r.solution, float(r.half_width[0]), r.stopped,
                      tolerance, steps, r.added, r.added_response[:, 0])


@dataclass(frozen=True)
class JointStep:
    """One refit of several responses: the runs, the joint solution (coded), and each
    response's predicted mean and interval half-width there."""

    runs: int
    solution: np.ndarray
    predicted: np.ndarray
    half_width: np.ndarray
    df: int


@dataclass(frozen=True)
class JointRefinement:
    """``refine_jointly``'s result: a surface per response on every usable run, the joint
    solution and each response's interval there, why it stopped, every refit, and the
    runs added (coded; responses, NaN where unusable)."""

    surfaces: list[ResponseSurface]
    solution: Solution
    half_width: np.ndarray
    stopped: str
    tolerance: np.ndarray
    steps: list[JointStep]
    added: np.ndarray
    added_response: np.ndarray

    @property
    def met(self) -> bool:
        return self.stopped == STOP_TOLERANCE


def solve_targets(surfaces: list[ResponseSurface], targets, bounds, seed: int = 0,
                  starts: int = 12) -> Solution:
    """The joint solution of several targets: Derringer-Suich desirability, each response's
    d rising linearly from the least value its runs gave to its target and falling to the
    greatest (as Design-Expert's target goals); where every target can be met, the point
    meeting them nearest the design centre."""
    goals = [Goal("target", min(float(s.response.min()), t - 1e-9),
                  max(float(s.response.max()), t + 1e-9), target=float(t))
             for s, t in zip(surfaces, targets, strict=True)]
    return optimise(surfaces, goals, bounds, starts=starts, seed=seed)[0]


def around(x0, radius: float, bounds) -> np.ndarray:
    """``x0`` and the 2k points ``radius`` (coded) from it along each factor, kept inside
    ``bounds``."""
    x0 = np.asarray(x0, dtype=float)
    box = np.asarray(bounds, dtype=float)
    steps = np.vstack([np.eye(x0.size), -np.eye(x0.size)]) * radius
    return np.vstack([x0, np.clip(x0 + steps, box[:, 0], box[:, 1])])


def refine_jointly(factors: tuple[Factor, ...], coded, responses, targets,
                   simulate: Callable[[np.ndarray], np.ndarray], *, bounds, budget: int,
                   tolerances, batch: int = 10, radius: float = 0.25, seed: int = 0,
                   level: float = 0.95) -> JointRefinement:
    """Refine a quadratic per response (columns of ``responses``) toward its target jointly.

    ``simulate(points)`` takes coded points (m, k) and returns (m, responses) values, NaN
    for a value to leave out of its response's fit (the run still counts against
    ``budget``, the most runs to add). Each refit's solution is ``solve_targets``'; a batch
    goes where it most lowers the variance of the fitted mean at and about the solution
    (one response: on its target contour beside it) of the response whose interval is
    furthest beyond its tolerance; all of them share the runs. Stops when every response's
    ``level`` interval at the solution is within its tolerance on at least ``MIN_DF``
    residual degrees of freedom (``stopped = "tolerance"``) or when the budget is spent
    (``"budget"``)."""
    tol = np.asarray(tolerances, dtype=float)
    if budget < 0 or batch < 1 or not np.all(tol > 0):
        raise ConfigError(f"refine: budget {budget} (>= 0), batch {batch} (>= 1), "
                          f"tolerances {tol.tolist()} (> 0)")
    x = np.asarray(coded, dtype=float)
    y = np.asarray(responses, dtype=float)
    n0 = len(y)
    steps: list[JointStep] = []
    while True:
        surfaces = [fit_runs(factors, x, y[:, r]) for r in range(y.shape[1])]
        sol = solve_targets(surfaces, targets, bounds, seed)
        ivs = [s.mean_interval(sol.coded, level) for s in surfaces]
        half = np.array([float(iv.half_width[0]) for iv in ivs])
        df = min(iv.df for iv in ivs)
        steps.append(JointStep(int(np.all(np.isfinite(y), axis=1).sum()), sol.coded,
                               np.array(sol.responses), half, df))
        if np.all(half <= tol) and df >= MIN_DF:
            stopped = STOP_TOLERANCE
            break
        m = min(batch, budget - (len(y) - n0))
        if m <= 0:
            stopped = STOP_BUDGET
            break
        if len(surfaces) == 1:  # the solution and its target contour beside it
            near = contour_points(surfaces[0], sol.coded, targets[0], bounds, radius)
            wider = contour_points(surfaces[0], sol.coded, targets[0], bounds, 2 * radius)
        else:  # a point where the contours cross: about it along each factor
            near, wider = around(sol.coded, radius, bounds), around(sol.coded, 2 * radius,
                                                                    bounds)
        candidates = np.vstack([near, wider[1:]])
        points = pick_batch(surfaces[int(np.argmax(half / tol))], near, candidates, m)
        new = np.asarray(simulate(points), dtype=float)
        if new.shape != (len(points), y.shape[1]):
            raise ConfigError(f"refine: simulate returned shape {new.shape} for "
                              f"{len(points)} points of {y.shape[1]} responses")
        x, y = np.vstack([x, points]), np.vstack([y, new])
    return JointRefinement(surfaces, sol, half, stopped, tol, steps, x[n0:], y[n0:])


def combined_half_width(se_fit, df_fit: float, target: Target, level: float = 0.95):
    """The half-width of the ``level`` interval of a predicted mean (standard error
    ``se_fit`` on ``df_fit`` degrees of freedom) against a bench ``target`` with its own
    standard error: t_q sqrt(se_fit^2 + se_t^2), t_q at the Welch-Satterthwaite degrees of
    freedom of the two (infinite df: a normal quantile)."""
    se_fit = np.asarray(se_fit, dtype=float)
    se_t = target.standard_error
    se = np.sqrt(se_fit ** 2 + se_t ** 2)
    if se_t == 0:
        df = np.full_like(se, df_fit)
    else:
        parts = ((se_fit ** 4 / df_fit if math.isfinite(df_fit) else 0.0)
                 + (se_t ** 4 / target.df if math.isfinite(target.df) else 0.0))
        with np.errstate(divide="ignore"):
            df = np.where(parts > 0, se ** 4 / np.maximum(parts, 1e-300), np.inf)
    return stats.t.ppf(0.5 + level / 2, df) * se


def factor_interval(surface: ResponseSurface, point, j: int, target: Target, bounds,
                    level: float = 0.95, grid: int = 4001) -> tuple[float, float, bool, bool]:
    """The coded range of factor ``j`` (the others held at ``point``) containing
    ``point[j]`` over which the predicted mean does not differ from ``target``
    significantly: |y_hat - t| <= t_q sqrt(se_fit^2 + se_t^2), t_q at the
    Welch-Satterthwaite degrees of freedom. Returns (low, high, low is the bound, high is
    the bound): an end at the design's bound means the range goes on beyond it."""
    point = np.asarray(point, dtype=float)
    lo_b, hi_b = (float(v) for v in np.asarray(bounds, dtype=float)[j])
    values = np.linspace(lo_b, hi_b, grid)
    pts = np.repeat(point[None, :], grid, axis=0)
    pts[:, j] = values
    iv = surface.mean_interval(pts, level)
    ok = np.abs(iv.mean - target.value) <= combined_half_width(iv.standard_error, iv.df,
                                                               target, level)
    i = int(np.argmin(np.abs(values - point[j])))
    if not ok[i]:
        return float(point[j]), float(point[j]), False, False
    a = i
    while a > 0 and ok[a - 1]:
        a -= 1
    b = i
    while b < grid - 1 and ok[b + 1]:
        b += 1
    return float(values[a]), float(values[b]), a == 0, b == grid - 1
