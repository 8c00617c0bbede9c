"""The paper's chain for B1, B2, B3: the steepest-ascent climb of the repose test, the CCD
around its best level, the quadratic model and its ANOVA, and the point of the target
contour nearest the design centre; ``replicated`` adds piles per point, a refinement
towards the target (``demcal.rsm.refine``) and the interval of the predicted mean."""

from __future__ import annotations

import logging
import math
from typing import Any

import numpy as np

from demcal.calibration.particle.base import (
    FLANK,
    PARTICLE,
    ParticleMethod,
    ParticleOutcome,
    Pile,
    actual,
    collapsed,
    interval_claims,
    target_record,
)
from demcal.calibration.particle.identify import consistent_sets, identifiability
from demcal.calibration.runner import CampaignError
from demcal.doe.designs import Design, Factor, central_composite, steepest_ascent
from demcal.errors import ConfigError
from demcal.experiments import ContactParameters
from demcal.rsm import Goal, climb_levels, fit_response_surface, optimise
from demcal.rsm.refine import (
    Refinement,
    Target,
    factor_interval,
    fit_runs,
    gradient,
    refine,
    refine_jointly,
    solve_target,
)

log = logging.getLogger("demcal.calibration")


class ChainMethod(ParticleMethod):
    """``paper``: one pile per run, as the paper; ``replicated``: piles per point, each on
    its own seed, refined until the interval of the predicted mean meets the tolerance."""

    names = ("paper", "replicated")

    def calibrate(self, targets: dict[str, Target], params: ContactParameters
                  ) -> ParticleOutcome:
        """The climb, the CCD, (replicated) the refinement, and the verification."""
        p = self.config.particle
        target = targets[self.angle_key]
        joint = len(self.responses) > 1
        # the angle's place among the responses, their surfaces and a solution's predictions
        at_angle = [r.name for r in self.responses].index(self.angle_key) if joint else 0
        names = list(PARTICLE)
        paper = p.method == "paper"
        path = steepest_ascent([(n, *getattr(p, n)) for n in names], p.levels)
        self._drawn: dict[str, int] = {}  # piles of their own seed drawn, per stage
        self._piles_run = 0  # repose piles of the design (what the budget counts)
        ascent_piles = self._piles("particle_ascent", path.actual, params, p.piles,
                                   common=True)
        # a level's angle is the mean of its standing piles: a collapsed pile has no flank
        # to measure (NaN where none stands, and the climb does not pick that level)
        climb = [float(np.mean(standing)) if (standing := [r.angle for r in level
                                                            if not r.collapsed]) else math.nan
                 for level in ascent_piles]
        best, factors = climb_levels(path, climb, target.value)
        region = None if paper else standing_region(path, ascent_piles, best, factors)
        if region is not None:
            factors, region = region
            log.info("particle_ascent: %s", region)
        self.runner.table("particle_ascent.csv", [*names, "repose_angle_deg",
                                                  "relative_error_percent"],
                          [[*row, a, 100 * abs(a - target.value) / target.value]
                           for row, a in zip(path.actual, climb, strict=True)])
        log.info("particle_ascent: best level %d of %d; CCD levels %s", best + 1, p.levels,
                 [(f.name, f.low, f.high) for f in factors])
        ascent = {"levels": path.actual.tolist(),
                  "angles_deg": [None if math.isnan(a) else a for a in climb],
                  "best_level": best + 1,
                  "piles_deg": [[r.angle for r in level] for level in ascent_piles],
                  "region_note": region}
        self.progress({"ascent": ascent}, params)  # the CCD still to come
        ccd = central_composite(factors, p.ccd, p.center_points)
        ccd_piles = self._piles("particle_ccd", ccd.actual, params, p.piles, joint=joint)
        angles = [float(np.mean([r.angle for r in point])) for point in ccd_piles]
        self.runner.table("particle_ccd.csv", ["std", *names, "repose_angle_deg"],
                          [[i + 1, *row, a] for i, (row, a) in enumerate(zip(
                              ccd.actual, angles, strict=True))])
        alpha = float(np.abs(ccd.coded).max())
        bounds = [(-alpha, alpha)] * len(names)
        piles = [dict(r.record(leave_out=not paper), point=i)
                 for i, point in enumerate(ccd_piles) for r in point]
        refinement = joint_fit = None
        if paper:  # the paper's chain: one pile per run, the fit on them, the optimum
            surface = fit_response_surface(ccd, angles)
            span = (float(np.min(angles)), float(np.max(angles)))
            if not span[0] < target.value < span[1]:
                raise CampaignError(f"particle: the CCD's angles {span[0]:.2f}-{span[1]:.2f} "
                                    f"deg do not bracket the target {target.value} deg; "
                                    "widen the ranges")
            solutions = optimise([surface], [Goal("target", span[0], span[1],
                                                  target=target.value)], bounds,
                                 seed=self.config.seed)
        elif joint:  # a quadratic per response, met jointly
            coded = np.array([ccd.coded[r["point"]] for r in piles])
            used = self._piles_run + p.verification_piles
            joint_fit = self._refine_jointly(factors, coded, targets, params, bounds,
                                             budget=p.simulation_budget - used, piles=piles)
            surface = joint_fit.surfaces[at_angle]
            solutions = [joint_fit.solution]
        else:
            coded = np.array([ccd.coded[r["point"]] for r in piles])
            angle = np.array([np.nan if r["collapsed"] else r["angle_deg"] for r in piles])
            used = len(self.design_runs) + p.verification_piles
            refinement = self._refine(factors, coded, angle, target, params, bounds,
                                      budget=p.simulation_budget - used, piles=piles)
            surface = refinement.surface
            solutions = [refinement.solution]
        self.runner.table("particle_anova.csv", ["source", "sum_sq", "df", "mean_sq", "F", "p"],
                          [[r[k] for k in ("source", "sum_sq", "df", "mean_sq", "F", "p")]
                           for r in surface.anova.to_records()])
        best_point = solutions[0]
        found = {n: float(best_point.actual[n]) for n in names}
        params = params.model_copy(update=found)
        verification = self.verify(params, targets, best_point.responses[at_angle])
        uncertainty = self._uncertainty(surface, best_point.coded, target, bounds, factors)
        uncertainty.update(interval_claims(
            uncertainty["predicted_deg"], uncertainty["standard_error_deg"],
            surface.mean_interval(best_point.coded).df, target,
            surface.anova.fit["std_dev"],  # one pile's scatter: the fit's root mean square
            sum(1 for r in piles if not r["collapsed"])))
        lift = self.lift_speed_check(params, verification, gradient(
            surface.predict, best_point.coded), factors, uncertainty)
        region = [Factor(f.name, float(f.decode(-alpha)), float(f.decode(alpha)))
                  for f in factors]
        surfaces = joint_fit.surfaces if joint_fit else [surface]
        identified = identifiability(
            region, consistent_sets(surfaces, factors, [targets[r.name] for r in
                                                        self.responses], bounds,
                                    self.config.seed),
            found, "the points of the design region where the fitted quadratic of every "
            "response meets its target within the 95 % interval of fit and target",
            "the chain's choice, the point nearest the design centre")
        log.info("particle: optimum %s (model %.3f deg); verified %.3f deg (95 %% CI "
                 "%.2f-%.2f), mean relative error %.2f %%", found, best_point.responses[at_angle],
                 verification["mean_deg"], *verification["ci95_deg"],
                 verification["mean_relative_error_percent"])
        report = {"method": p.method,
                  "ascent": ascent,
                  "ccd": {"factors": {f.name: [f.low, f.high] for f in factors},
                          "kind": ccd.kind, "coded": ccd.coded.tolist(),
                          "actual": ccd.actual.tolist(), "angles_deg": angles,
                          "piles_per_point": p.piles},
                  "runs": piles,
                  "excluded": [r for r in piles if "reason" in r],
                  "anova": surface.anova.to_records(), "fit": surface.anova.fit,
                  "anova_notes": list(surface.anova.notes),
                  "coefficients_coded": surface.coefficients_coded(),
                  "coefficients_actual": surface.coefficients_actual(),
                  "equation_actual": surface.equation(), "optimum": found,
                  "solution_rule": "the point of the target contour nearest the design "
                                   "centre (coded units), as the paper chose",
                  "uncertainty": uncertainty, "lift_speed": lift,
                  "identifiability": identified,
                  "simulations": len(self.design_runs) + len(verification["digests"]),
                  "tests": ["repose", *self.other_tests],
                  "solutions": [{"actual": sol.actual, "coded": sol.coded.tolist(),
                                 "predicted_deg": sol.responses[at_angle],
                                 "desirability": sol.desirability,
                                 "distance_to_centre": sol.distance_to_centre}
                                for sol in solutions[:10]]}
        if refinement is not None:
            report["refinement"] = {
                "stopped": refinement.stopped, "met": refinement.met,
                "tolerance_deg": refinement.tolerance, "half_width_deg": refinement.half_width,
                "budget": p.simulation_budget, "added": len(refinement.added),
                "steps": [{"runs": st.runs, "solution_coded": st.solution.tolist(),
                           "predicted_deg": st.predicted, "half_width_deg": st.half_width,
                           "df": st.df}
                          for st in refinement.steps]}
            if not refinement.met:
                log.warning("particle: the simulation budget (%d) is spent before the 95 %% "
                            "interval of the predicted mean reached +-%.2f deg: it is +-%.2f "
                            "deg", p.simulation_budget, refinement.tolerance,
                            refinement.half_width)
        if joint_fit is not None:
            report["responses"] = self._joint_report(joint_fit, targets, best_point)
            report["responses"]["refinement"] = {
                "stopped": joint_fit.stopped, "met": joint_fit.met,
                "tolerance": joint_fit.tolerance.tolist(),
                "half_width": joint_fit.half_width.tolist(), "budget": p.simulation_budget,
                "added": len(joint_fit.added),
                "steps": [{"runs": st.runs, "solution_coded": st.solution.tolist(),
                           "predicted": st.predicted.tolist(),
                           "half_width": st.half_width.tolist(), "df": st.df}
                          for st in joint_fit.steps]}
            if not joint_fit.met:
                log.warning("particle: the simulation budget (%d) is spent before the 95 %% "
                            "interval of every predicted mean reached its tolerance: %s",
                            p.simulation_budget, ", ".join(
                                f"{r.name} +-{h:.3g} (asked +-{t:g})" for r, h, t in zip(
                                    self.responses, joint_fit.half_width,
                                    joint_fit.tolerance, strict=True)))
        return ParticleOutcome(params, report, verification, {})

    def _joint_report(self, fit, targets: dict[str, Target], best) -> dict[str, Any]:
        """Each response's quadratic, its ANOVA and its predicted mean at the joint
        solution, against its target; and the solution's overall desirability."""
        out = {}
        for r, surface in zip(self.responses, fit.surfaces, strict=True):
            iv = surface.mean_interval(best.coded)
            t = targets[r.name]
            out[r.name] = {
                "target": t.value, "target_standard_error": t.standard_error,
                "tolerance": self.config.particle.tolerance(r), "test": r.experiment,
                "predicted": float(iv.mean[0]), "standard_error": float(iv.standard_error[0]),
                "ci95": [float(iv.low[0]), float(iv.high[0])],
                "anova": surface.anova.to_records(), "fit": surface.anova.fit,
                "equation_actual": surface.equation()}
        if best.desirability < 0.99:
            log.warning("particle: the responses' quadratics meet their targets only in "
                        "part (desirability %.3f): %s", best.desirability, ", ".join(
                            f"{n} {v['predicted']:.4g} for {v['target']:.4g}"
                            for n, v in out.items()))
        return {"desirability": best.desirability, "by_response": out}

    def _piles(self, stage: str, points, params, replicates: int,
               count: dict[tuple, int] | None = None, common: bool = False,
               joint: bool = False) -> list[list[Pile]]:
        """``replicates`` piles at each actual point (rows of ``points``). ``common`` (the
        climb, where only a contrast between levels matters): every point on the same seeds
        (common random numbers: the j-th pile of any point has seed j; a point that comes
        again continues with the next seeds); otherwise every pile its own seed, drawn in
        order within the stage, so that no part of an angle that belongs to its seed
        shifts the fitted level (docs/physics.md). ``count``: the piles a point already has.
        ``joint``: each pile with a run of every other test the responses need, and its
        responses' values. Returns the piles of each point."""
        names = list(PARTICLE)
        paper = self.config.particle.method == "paper"
        count = {} if count is None else count
        tasks, extra, where = [], [], []
        for i, row in enumerate(points):
            values = dict(zip(names, map(float, row), strict=True))
            first = count.get(tuple(values.values()), 0)
            count[tuple(values.values())] = first + replicates
            for r in range(first, first + replicates):
                at = params.model_copy(update=values)
                if paper:  # the paper: a seed per run
                    key, seed_stage = (i, r - first), None
                elif common:
                    key, seed_stage = ("pile", r), "particle"
                else:
                    drawn = self._drawn.get(stage, 0)
                    self._drawn[stage] = drawn + 1
                    key, seed_stage = ("own", drawn), None
                tasks.append(self.runner.task(stage, "repose", at, key, seed_stage=seed_stage))
                extra.append(self.companions(stage, at, key, seed_stage) if joint else [])
                where.append((i, r, values))
        results, theirs = self.simulate_points(stage, tasks, extra)
        self._piles_run += len(tasks)
        out: list[list[Pile]] = [[] for _ in range(len(points))]
        for task, result, more, (i, r, values) in zip(tasks, results, theirs, where,
                                                      strict=True):
            out[i].append(Pile(stage, values, r, task.seed, task.digest,
                               result[self.angle_key], collapsed(result),
                               self.values(result, more, stage) if joint else None))
        return out

    def _refine_jointly(self, factors, coded, targets: dict[str, Target], params, bounds,
                        budget: int, piles: list[dict]):
        """The refinement of every response's quadratic together (rsm.refine_jointly);
        every pile's record is appended to ``piles``."""
        p = self.config.particle
        count: dict[tuple, int] = {}
        responses = self.responses

        def row(pile) -> list[float]:
            return [np.nan if pile["collapsed"] and r.name in FLANK else
                    pile["responses"][r.name] for r in responses]

        def simulate(points: np.ndarray) -> np.ndarray:
            batch = self._piles("particle_refinement", actual(factors, points), params, 1,
                                count, joint=True)
            out = []
            for point in batch:
                record = dict(point[0].record(leave_out=True), point=None)
                piles.append(record)
                out.append(row(record))
            return np.array(out)

        y = np.array([row(r) for r in piles])
        try:
            return refine_jointly(tuple(factors), coded, y,
                                  [targets[r.name].value for r in responses], simulate,
                                  bounds=bounds, budget=max(budget, 0),
                                  tolerances=[p.tolerance(r) for r in responses],
                                  batch=p.refinement_batch, seed=self.config.seed)
        except ConfigError as err:  # e.g. too few standing piles left for the quadratic
            raise unfit(err, piles) from None

    def _refine(self, factors, coded, angle, target: Target, params, bounds, budget: int,
                piles: list[dict]) -> Refinement:
        """The refinement stage: batches of piles near the solution (rsm.refine); every
        pile's record is appended to ``piles``."""
        p = self.config.particle
        count: dict[tuple, int] = {}

        def simulate(points: np.ndarray) -> np.ndarray:
            batch = self._piles("particle_refinement", actual(factors, points), params, 1,
                                count)
            out = []
            for point in batch:
                pile = point[0]
                piles.append(dict(pile.record(leave_out=True), point=None))
                out.append(np.nan if pile.collapsed else pile.angle)
            return np.array(out)

        try:
            start = fit_runs(tuple(factors), coded, angle)
            reach = solve_target(start, target.value, bounds, self.config.seed)
            if abs(reach.responses[0] - target.value) > 1e-3:
                raise CampaignError(
                    f"particle: the CCD's model reaches {reach.responses[0]:.2f} deg at best, "
                    f"not the target {target.value} deg, inside the design; widen the ranges")
            return refine(tuple(factors), coded, angle, target.value, simulate,
                          bounds=bounds, budget=max(budget, 0), tolerance=p.tolerance_deg,
                          batch=p.refinement_batch, seed=self.config.seed)
        except ConfigError as err:  # e.g. too few standing piles left for the quadratic
            raise unfit(err, piles) from None

    @staticmethod
    def _uncertainty(surface, point, target: Target, bounds, factors) -> dict[str, Any]:
        """The predicted mean's interval at the chosen point, and the range of
        rolling friction (the others held) consistent with the target."""
        iv = surface.mean_interval(point)
        j = PARTICLE.index("rolling_friction")
        lo, hi, open_lo, open_hi = factor_interval(surface, point, j, target, bounds)
        f = factors[j]
        return {"predicted_deg": float(iv.mean[0]),
                "standard_error_deg": float(iv.standard_error[0]),
                "ci95_deg": [float(iv.low[0]), float(iv.high[0])],
                "target": target_record(target),
                "rolling_friction_interval": [float(f.decode(lo)), float(f.decode(hi))],
                "rolling_friction_interval_open": [open_lo, open_hi],
                "rule": "rolling friction values, restitution and static friction held at "
                        "the calibrated set, where |predicted mean - target| <= t * sqrt("
                        "se_fit^2 + se_target^2) at 95 %; an open end reaches the design "
                        "bound"}


def standing_region(path: Design, piles: list[list[Pile]], best: int, factors: list[Factor]):
    """The CCD's factors moved off the cliff: when a pile of the climb's level below the
    best one collapsed, the CCD's low side is moved halfway from that level to the best.
    Returns (factors, note) or None when nothing moved."""
    below = piles[best - 1]
    if not any(r.collapsed for r in below):
        return None
    levels = path.actual
    moved = [Factor(f.name, 0.5 * (f.low + float(levels[best, j])), f.high)
             for j, f in enumerate(factors)]
    note = (f"{sum(r.collapsed for r in below)} of {len(below)} piles of level {best} "
            "collapsed: the CCD's low side moved halfway to the best level ("
            + ", ".join(f"{f.name} {f.low:.4g}" for f in moved) + ")")
    return moved, note


def unfit(err: ConfigError, piles: list[dict]) -> CampaignError:
    """A quadratic the piles could not carry, with how many collapsed piles were left out."""
    return CampaignError(f"particle: {err}; {sum(1 for r in piles if r['collapsed'])} "
                         "collapsed pile(s) were left out: narrow the particle ranges away "
                         "from the low-friction end")
