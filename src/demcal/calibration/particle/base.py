"""What every particle method shares: the interface a campaign calls, the verification on
fresh piles, the lift-speed check, the pile records, and the interval a user may claim."""

from __future__ import annotations

import logging
import math
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from demcal.calibration.config import ANGLES, Response
from demcal.calibration.executors import Task
from demcal.calibration.runner import CampaignError, Runner
from demcal.doe.designs import Factor
from demcal.experiments import ContactParameters
from demcal.rsm.refine import Target, combined_half_width

log = logging.getLogger("demcal.calibration")

PARTICLE = ("restitution", "static_friction", "rolling_friction")
FLANK = (*ANGLES, "pile_height_mm")  # none when flat


@dataclass(frozen=True)
class ParticleOutcome:
    """A particle method's answer: the calibrated set, the stage's report for
    results.json, the verification on fresh piles, and any further sections of
    results.json (the bayes method's posterior)."""

    params: ContactParameters
    report: dict[str, Any]
    verification: dict[str, Any]
    sections: dict[str, Any]


class ParticleMethod(ABC):
    """A way to find the particle-particle parameters (B1, B2, B3) that meet the bench
    targets. ``calibrate`` runs every simulation through ``runner`` and calls
    ``progress(report, params)`` with the report so far after each step it completes."""

    names: ClassVar[tuple[str, ...]]  # the config's particle.method values it serves

    def __init__(self, runner: Runner,
                 progress: Callable[[dict[str, Any], ContactParameters], None]):
        self.runner = runner
        self.config = runner.config
        self.progress = progress
        self.seeds_used: set[int] = set()
        self.design_runs: set[str] = set()  # digests of the design's piles

    @property
    def responses(self) -> list[Response]:
        """What the stage calibrates to (the repose angle alone by default)."""
        return self.config.particle.calibrated_responses()

    @property
    def angle_key(self) -> str:
        """The simulated repose angle the method calibrates to: the first angle among the
        responses."""
        return next(r.name for r in self.responses if r.name in ANGLES)

    @property
    def other_tests(self) -> list[str]:
        """The bench tests besides the repose test that the responses need."""
        return sorted({r.experiment for r in self.responses} - {"repose"})

    @abstractmethod
    def calibrate(self, targets: dict[str, Target], params: ContactParameters
                  ) -> ParticleOutcome:
        """The calibrated set for the bench ``targets`` (of every response, by name), from
        ``params`` (the wall stages')."""

    # ------------------------------------------------------------------ shared steps

    def companions(self, stage: str, at: ContactParameters, key: tuple,
                   seed_stage: str | None = None) -> list[Task]:
        """The runs of the other tests a point of the design needs, one each, beside its
        repose pile of ``key``: each on a seed of its own (its key leads with the test)."""
        return [self.runner.task(stage, test, at, (test, *key), seed_stage=seed_stage)
                for test in self.other_tests]

    def values(self, pile: dict[str, Any], companions: list[dict[str, Any]], stage: str
               ) -> dict[str, float]:
        """Every response's value at one point: from its repose pile and the other tests'
        runs (``companions``, in ``other_tests`` order)."""
        by_test = {"repose": pile, **dict(zip(self.other_tests, companions, strict=True))}
        return {r.name: response(by_test[r.experiment], r.key, stage) for r in self.responses}

    def simulate_points(self, stage: str, piles: list[Task], companions: list[list[Task]],
                        shown: tuple[int, int] | None = None, design: bool = True):
        """The results of each point's repose pile and of its ``companions`` (one list a
        pile), all in one batch of the runner; ``design``: the runs are the design's (their
        seeds and digests kept, so the verification can prove its own seeds fresh).
        Returns (the piles' results, each pile's companions' results)."""
        results = self.runner.simulate(stage, piles + [t for c in companions for t in c],
                                       shown=shown)
        theirs, at = [], len(piles)
        for c in companions:
            theirs.append(results[at:at + len(c)])
            at += len(c)
        if design:
            for task in [*piles, *(t for c in companions for t in c)]:
                self.seeds_used.add(task.seed)
                self.design_runs.add(task.digest)
        return results[:len(piles)], theirs

    def verify(self, params: ContactParameters, targets: dict[str, Target],
               predicted: float) -> dict[str, Any]:
        """Fresh runs at the calibrated set, on seeds no design point used, as a
        measurement: the repose piles' mean angle with its standard error and 95 %
        interval, and the same of every other response (each other test run as often as
        the piles)."""
        run = self.runner
        stage = "particle_verification"
        n = self.config.particle.verification_piles
        check = [run.task(stage, "repose", params, ("verify", r)) for r in range(n)]
        extra = [self.companions(stage, params, ("verify", r)) for r in range(n)]
        everyone = [*check, *(t for e in extra for t in e)]
        reused = [t.seed for t in everyone if t.seed in self.seeds_used]
        if reused:  # 64-bit seeds from distinct entropy: never expected
            raise CampaignError(f"{stage}: seed {reused[0]} was a design seed")
        results, companions = self.simulate_points(stage, check, extra, design=False)
        target = targets[self.angle_key]
        verified = [r[self.angle_key] for r in results]
        rel = [100 * abs(a - target.value) / target.value for a in verified]
        run.table("particle_verification.csv", ["replicate", "repose_angle_deg",
                                                "relative_error_percent"],
                  [[i + 1, a, e] for i, (a, e) in enumerate(zip(verified, rel, strict=True))])
        out = {"target_deg": target.value, **verification_summary(verified, target.value),
               "angle": self.angle_key,
               "mean_relative_error_percent": float(np.mean(rel)),
               "predicted_deg": predicted, "seeds": [t.seed for t in check],
               "digests": [t.digest for t in everyone]}
        others = {name: t for name, t in targets.items() if name != self.angle_key}
        if self.angle_key != "repose_angle_deg":  # the four directions, as the paper's tool
            others.setdefault("repose_angle_deg", target)
        if others:
            got = [self.values(r, c, stage) | {k: response(r, k, stage) for k in others
                                               if k in ANGLES}
                   for r, c in zip(results, companions, strict=True)]
            out["responses"] = {name: {"target": t.value, **verification_summary(
                [g[name] for g in got], t.value)} for name, t in others.items()}
        return out

    def lift_speed_check(self, params: ContactParameters, verification: dict[str, Any],
                         slope_coded, factors: list[Factor], uncertainty: dict[str, Any]
                         ) -> dict[str, Any] | None:
        """How far the calibrated rolling friction moves when the lift runs at half and at
        double its speed: piles there on the verification's seeds (so each speed's shift is
        a paired difference), the shift of the mean angle with its 95 % t interval, and the
        rolling friction that would bring the angle back to the target, to first order
        along the fitted slope d(angle)/d(B3) at the set (the slope's own error left out)."""
        n = self.config.particle.lift_speed_check_piles
        base = self.runner.experiment("repose").config
        if n == 0:
            return None
        from scipy import stats

        j = PARTICLE.index("rolling_friction")
        slope = float(slope_coded[j]) / factors[j].half_range  # degrees per unit B3
        seeds = verification["seeds"][:n]
        at_v = np.asarray(verification["replicates_deg"][:n], dtype=float)
        b3 = params.rolling_friction
        lo, hi = uncertainty["rolling_friction_interval"]
        out = {"lift_speed_m_s": base.lift_speed_m_s, "piles": len(seeds),
               "slope_deg_per_unit": slope, "speeds": [],
               "rule": "piles at the calibrated set on the verification's seeds at each lift "
                       "speed; the shift is the paired mean difference from the "
                       "verification piles, the rolling friction B3 - shift / slope with the "
                       "slope of the fitted mean at the set"}
        for factor in (0.5, 2.0):
            speed = base.lift_speed_m_s * factor
            stage = f"particle_lift_speed_{factor:g}x"
            tasks = [self.runner.task(stage, "repose", params, ("verify", r),
                                      seed_stage="particle_verification",
                                      config={"lift_speed_m_s": speed})
                     for r in range(len(seeds))]
            if [t.seed for t in tasks] != seeds:  # the verification's own seeds, by key
                raise CampaignError(f"{stage}: its seeds are not the verification's")
            try:
                angles = np.array([r[self.angle_key]
                                   for r in self.runner.simulate(stage, tasks)])
            except CampaignError as err:  # a check of the assumption, not the calibration
                log.warning("particle: the lift-speed check is left out: %s", err)
                return None
            diff = angles - at_v
            shift = float(diff.mean())
            h = (float(stats.t.ppf(0.975, diff.size - 1) * diff.std(ddof=1)
                       / math.sqrt(diff.size)) if diff.size > 1 else math.inf)
            moved = [b3 - (shift + s) / slope for s in (h, -h)] if slope else [math.nan] * 2
            value = b3 - shift / slope if slope else math.nan
            out["speeds"].append({
                "factor": factor, "lift_speed_m_s": speed, "mean_deg": float(angles.mean()),
                "shift_deg": shift, "shift_ci95_deg": [shift - h, shift + h],
                "rolling_friction": value,
                "rolling_friction_ci95": sorted(float(v) for v in moved),
                "beyond_interval": bool(not lo <= value <= hi)})
            log.info("particle: lift at %.4g m/s: angle %+.2f deg (95 %% %+.2f to %+.2f), B3 "
                     "%.4g instead of %.4g", speed, shift, shift - h, shift + h, value, b3)
        return out


@dataclass(frozen=True)
class Pile:
    """One simulated pile of the particle stage."""

    stage: str
    values: dict[str, float]
    replicate: int
    seed: int
    digest: str
    angle: float
    collapsed: bool
    responses: dict[str, float] | None = None  # every response's value, when several

    def record(self, leave_out: bool) -> dict[str, Any]:
        """The pile as results.json lists it; a collapsed pile that ``leave_out`` keeps
        out of the fit says why."""
        return {"stage": self.stage, **self.values, "replicate": self.replicate,
                "seed": self.seed, "digest": self.digest, "angle_deg": self.angle,
                "collapsed": self.collapsed,
                **({} if self.responses is None else {"responses": self.responses}),
                **({"reason": "the pile ran out into a layer too low to have a flank in "
                              "some direction (angle 0 there): left out of the fit"}
                   if self.collapsed and leave_out else {})}


def actual(factors: list[Factor], coded) -> np.ndarray:
    """Coded points (m, k) in actual units, to 9 significant digits: the values a run's
    digest and results.json carry, the same whichever way a point was computed."""
    values = np.column_stack([f.decode(np.asarray(coded)[:, j]) for j, f in enumerate(factors)])
    return np.vectorize(lambda v: float(f"{v:.9g}"))(values)


def target_record(target: Target) -> dict[str, Any]:
    """A bench target as results.json's ``uncertainty.target`` holds it."""
    return {"value_deg": target.value, "standard_error_deg": target.standard_error,
            "df": target.df if math.isfinite(target.df) else None,
            "ci95_deg": list(target.interval())}


def response(result: dict[str, Any], name: str, stage: str) -> float:
    """A response of a stored repose run (a run stored by a demcal before that response
    was measured has none)."""
    if name not in result:
        raise CampaignError(f"{stage}: a stored repose run has no {name!r}: an earlier demcal "
                            "stored it; start a new --out folder")
    return float(result[name])


def collapsed(result: dict[str, Any]) -> bool:
    """A pile with no flank in some direction (a monolayer measures 0 there)."""
    by_direction = result.get("repose_angle_by_direction_deg") or {}
    return (any(v <= 0.0 for v in by_direction.values())
            or "repose_angle_image_error" in result)


def verification_summary(angles, target: float, level: float = 0.95) -> dict[str, Any]:
    """Verification piles as a measurement of the calibrated set's mean angle."""
    from scipy import stats

    a = np.asarray(angles, dtype=float)
    mean = float(a.mean())
    out: dict[str, Any] = {"replicates_deg": a.tolist(), "mean_deg": mean,
                           "relative_error_of_mean_percent": 100 * abs(mean - target) / target}
    if a.size > 1:
        std = float(a.std(ddof=1))
        se = std / math.sqrt(a.size)
        h = float(stats.t.ppf(0.5 + level / 2, a.size - 1)) * se
        out.update(std_deg=std, standard_error_deg=se, ci95_deg=[mean - h, mean + h],
                   target_in_ci=bool(mean - h <= target <= mean + h))
    else:
        out.update(std_deg=None, standard_error_deg=None, ci95_deg=[mean, mean],
                   target_in_ci=None)
    return out


def interval_claims(predicted: float, se_fit: float, df_fit: float, target: Target,
                    scatter: float | None, piles: int) -> dict[str, Any]:
    """What a user may claim of the calibrated set, beside the simulated mean's interval
    (``se_fit`` on ``df_fit``): the total interval with the bench target's own standard
    error; the information bound 1.96 sigma / sqrt(n) that no estimate of a mean from n
    piles of scatter sigma beats; and, for a target given without the scatter of its
    repeats, what 3 and 10 bench repeats of the simulated piles' scatter would give.
    ``scatter``: one pile's standard deviation as the design measured it (the quadratic's
    root mean square error, or the surrogate's noise term)."""
    total = float(combined_half_width(se_fit, df_fit, target))
    out: dict[str, Any] = {
        "half_width_deg": float(combined_half_width(se_fit, df_fit, Target(predicted))),
        "total_half_width_deg": total, "total_ci95_deg": [predicted - total, predicted + total],
        "scatter_deg": scatter, "piles": piles,
        "information_bound_deg": (None if scatter is None or piles < 1 else
                                  1.96 * scatter / math.sqrt(piles)),
        "bench_repeats": None}
    if target.standard_error > 0:
        out["target_note"] = (
            f"The bench target {target.value:.2f}° has a standard error of "
            f"{target.standard_error:.2f}° (its repeats); the total interval holds it.")
    elif scatter is None:
        out["target_note"] = (f"The bench target {target.value:.2f}° is taken as exact: "
                              "no repeats were given.")
    else:
        repeats = {str(n): float(combined_half_width(
            se_fit, df_fit, Target(target.value, scatter / math.sqrt(n), n - 1.0)))
            for n in (3, 10)}
        out["bench_repeats"] = repeats
        out["target_note"] = (
            f"The bench target {target.value:.2f}° was given without the scatter of its "
            "repeats, so its own uncertainty is not in the interval: if a bench pile "
            f"scatters as the simulated ones do ({scatter:.2f}°), 3 bench repeats would "
            f"give ±{repeats['3']:.2f}° in all and 10 repeats ±{repeats['10']:.2f}°.")
    return out
