"""The bayes method for B1, B2, B3 (``demcal.bayes``): a Sobol start over the particle
ranges, batches of one fresh seed a pile where the surrogate best resolves the parameters
that reproduce the targets, the chosen point verified, and the posterior."""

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
from demcal.calibration.particle.identify import identifiability
from demcal.calibration.runner import CampaignError
from demcal.doe.designs import Factor
from demcal.errors import ConfigError
from demcal.experiments import ContactParameters
from demcal.rsm.refine import Target, gradient

log = logging.getLogger("demcal.calibration")


class BayesMethod(ParticleMethod):
    """A Gaussian-process surrogate of each response, designed sequentially; the posterior
    of the parameters given the targets."""

    names = ("bayes",)

    def calibrate(self, targets: dict[str, Target], params: ContactParameters
                  ) -> ParticleOutcome:
        from demcal.bayes import Response, calibrate

        p = self.config.particle
        names = list(PARTICLE)
        factors = [Factor(n, *getattr(p, n)) for n in names]
        responses = [Response(r.name, targets[r.name], p.tolerance(r)) for r in self.responses]
        batch = p.batch or self.runner.executor.slots
        budget = p.simulation_budget - p.verification_piles
        runs: list[dict[str, Any]] = []
        stage = "particle_bayes"

        def simulate(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            rows = actual(factors, points)
            first = len(runs)
            at = [params.model_copy(update=dict(zip(names, map(float, row), strict=True)))
                  for row in rows]
            tasks = [self.runner.task(stage, "repose", a, ("run", first + i))
                     for i, a in enumerate(at)]
            extra = [self.companions(stage, a, ("run", first + i)) for i, a in enumerate(at)]
            m = len(self.other_tests)  # each point's runs: its pile and one of each test
            results, theirs = self.simulate_points(stage, tasks, extra,
                                                   shown=(first * (1 + m), budget * (1 + m)))
            out, standing = [], []
            for i, (task, result, row, more) in enumerate(zip(tasks, results, rows, theirs,
                                                              strict=True)):
                values = self.values(result, more, stage)
                flat = collapsed(result)
                # a flat pile has no flank to measure, nor a height; its fill still has a
                # bulk density, and the other tests do not depend on it
                out.append([np.nan if flat and r.name in FLANK else values[r.name]
                            for r in responses])
                standing.append(not flat)
                pile = Pile(stage, dict(zip(names, map(float, row), strict=True)), first + i,
                            task.seed, task.digest, result[self.angle_key], flat)
                runs.append(dict(pile.record(leave_out=True), responses=values))
            return np.array(out), np.array(standing)

        def step_done(step) -> None:
            log.info("%s: %d usable runs; chosen %s; %s", stage, step.runs,
                     ", ".join(f"{n} {f.decode(v):.4g}" for n, f, v in
                               zip(names, factors, step.chosen, strict=True)),
                     ", ".join(f"{r.name} {m:.3f} +- {h:.3f}" for r, m, h in
                               zip(responses, step.predicted, step.half_width, strict=True)))
            self.progress({"method": "bayes", "runs": list(runs)}, params)

        try:
            res = calibrate(responses, len(names), simulate, initial=p.initial, batch=batch,
                            budget=budget, seed=self.config.seed, on_step=step_done)
        except ConfigError as err:  # e.g. too few standing piles for the surrogate
            raise CampaignError(f"particle: {err}") from None
        found = dict(zip(names, map(float, actual(factors, res.chosen[None, :])[0]),
                         strict=True))
        params = params.model_copy(update=found)
        a = [r.name for r in responses].index(self.angle_key)
        verification = self.verify(params, targets, float(res.predicted[a]))
        posterior = self._posterior(res.posterior, factors)
        draws = np.column_stack([f.decode(res.posterior.samples[:, j])
                                 for j, f in enumerate(factors)])
        identified = identifiability(factors, draws, found, "the posterior's draws",
                                     "the point nearest the centre of the ranges where the "
                                     "surrogate meets every target")
        j = names.index("rolling_friction")
        ci = res.posterior.ci95[j]
        t = responses[a].target
        uncertainty = {
            "predicted_deg": float(res.predicted[a]),
            "standard_error_deg": float(res.predicted_std[a]),
            "ci95_deg": [float(res.predicted[a] - res.half_width[a]),
                         float(res.predicted[a] + res.half_width[a])],
            "target": target_record(t),
            "rolling_friction_interval": [float(factors[j].decode(v)) for v in ci],
            "rolling_friction_interval_open": [bool(ci[0] <= -0.98), bool(ci[1] >= 0.98)],
            "rule": "the posterior's central 95 % interval of rolling friction, restitution "
                    "and static friction varying with it; an open end lies within 1 % of "
                    "the range's bound"}
        uncertainty.update(interval_claims(
            float(res.predicted[a]), float(res.predicted_std[a]), math.inf, t,
            float(np.sqrt(res.surrogates[a].noise_var)), int(np.isfinite(res.y[:, a]).sum())))
        lift = self.lift_speed_check(params, verification, gradient(
            res.surrogates[a].mean, res.chosen), factors, uncertainty)
        if not res.met:
            log.warning("particle: the simulation budget (%d) is spent before the 95 %% "
                        "interval of the predicted mean reached the tolerance: %s",
                        p.simulation_budget, ", ".join(
                            f"{r.name} +-{h:.3g} (asked +-{r.tolerance:g})"
                            for r, h in zip(responses, res.half_width, strict=True)))
        report = {
            "method": "bayes", "runs": runs,
            "excluded": [r for r in runs if "reason" in r],
            "optimum": found,
            "solution_rule": "the point nearest the centre of the ranges (coded units) "
                             "where the surrogate's mean of every response meets its target, "
                             "as the paper chose on its quadratic",
            "uncertainty": uncertainty, "lift_speed": lift,
            "identifiability": identified,
            "simulations": len(self.design_runs) + len(verification["digests"]),
            "tests": ["repose", *self.other_tests],
            "bayes": {
                "initial": p.initial, "batch": batch, "budget": p.simulation_budget,
                "stopped": res.stopped, "met": res.met, "reached": res.reached,
                "factors": {f.name: [f.low, f.high] for f in factors},
                "chosen_coded": res.chosen.tolist(),
                "criterion": "targeted integrated variance (Picheny et al. 2010): the "
                             "surrogate's variance of the mean over the ranges, weighted by "
                             "the density of matching the targets, and at the chosen point",
                "responses": [
                    {"name": r.name, "target": r.target.value,
                     "target_standard_error": r.target.standard_error,
                     "tolerance": r.tolerance, "predicted": float(m), "standard_error": float(sd),
                     "ci95": [float(m - h), float(m + h)], "surrogate": s.describe()}
                    for r, m, sd, h, s in zip(responses, res.predicted, res.predicted_std,
                                              res.half_width, res.surrogates, strict=True)],
                "steps": [{"runs": st.runs, "chosen_coded": st.chosen.tolist(),
                           "predicted": st.predicted.tolist(),
                           "half_width": st.half_width.tolist(), "reached": st.reached}
                          for st in res.steps]}}
        log.info("particle: bayes chose %s (%s); verified %.3f deg (95 %% CI %.2f-%.2f)",
                 found, res.stopped, verification["mean_deg"], *verification["ci95_deg"])
        return ParticleOutcome(params, report, verification, {"posterior": posterior})

    def _posterior(self, posterior, factors: list[Factor]) -> dict[str, Any]:
        """The posterior's summary for results.json; its draws in tables/."""
        half = np.array([f.half_range for f in factors])
        samples = np.column_stack([f.decode(posterior.samples[:, j])
                                   for j, f in enumerate(factors)])
        self.runner.table("posterior_samples.csv", [f.name for f in factors], samples.tolist())
        ci = posterior.ci95
        return {
            "samples_file": "tables/posterior_samples.csv",
            "mean": {f.name: float(f.decode(m)) for f, m in zip(factors, posterior.mean,
                                                                 strict=True)},
            "std": {f.name: float(s * h) for f, s, h in zip(factors, posterior.std, half,
                                                            strict=True)},
            "ci95": {f.name: [float(f.decode(c[0])), float(f.decode(c[1]))]
                     for f, c in zip(factors, ci, strict=True)},
            "effective_samples": posterior.effective_samples,
            "draws": len(samples),
            "method": "importance resample of a scrambled Sobol set over the ranges (uniform "
                      "prior), weighted by each response's likelihood of its target under the "
                      "surrogate's mean and spread and the target's standard error"}
