"""The paper's calibration chain, stage by stage, on the run store and an executor.

1. properties: the material record and the bench targets (means of the measurements);
2. wall_restitution, wall_static_friction, wall_rolling_friction: a sweep of the drop,
   slide or roll test, the quadratic curve of its level means, its inverse at the bench
   target, verification runs there and their percent error; each stage uses the values the
   stages before it found;
3. particle: the steepest-ascent climb of the repose test, the CCD around its best level,
   the quadratic model and its ANOVA, the optimum nearest the design centre that meets the
   repose target inside the axial bounds, and verification runs there.

Every simulation goes through ``_simulate``: a run whose digest the store holds as
succeeded is reused; the others go to the executor and land in the store one by one as
they finish; a failed run is retried once, then the stage stops with a clear error (the
runs done stay stored, so the next call resumes).
"""

from __future__ import annotations

import logging
import math
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

import demcal
from demcal.calibration.config import ANGLE_OF, ANGLES, CampaignConfig
from demcal.calibration.executors import Executor, Task
from demcal.calibration.results import CampaignResult
from demcal.calibration.store import RunStore
from demcal.doe.designs import Design, Factor, central_composite, steepest_ascent, sweep
from demcal.errors import ConfigError, DemcalError
from demcal.experiments import EXPERIMENTS, ContactParameters
from demcal.experiments.engines import engine
from demcal.materials import (
    builtin_measurements,
    derive_properties,
    load_material,
    load_measurements,
    save_material,
)
from demcal.rsm import Goal, climb_levels, fit_curve, fit_response_surface, optimise
from demcal.rsm.refine import (
    Refinement,
    Target,
    combined_half_width,
    factor_interval,
    fit_runs,
    gradient,
    refine,
    solve_target,
)

log = logging.getLogger("demcal.calibration")


class CampaignError(DemcalError):
    """A stage could not finish (its failed runs are in the store, with their errors)."""


# per wall stage: experiment, parameter, the measured value key, its unit conversion
WALL_STAGES = {
    "wall_restitution": ("drop", "wall_restitution", "rebound_height_mm"),
    "wall_static_friction": ("slide", "wall_static_friction", "slide_angle_deg"),
    "wall_rolling_friction": ("roll", "wall_rolling_friction", "roll_angle_deg"),
}
PARTICLE = ("restitution", "static_friction", "rolling_friction")
FLANK = (*ANGLES, "pile_height_mm")  # none when flat


@dataclass
class Campaign:
    """Run ``config``'s chain into ``out`` (runs.sqlite, results.json, tables/*.csv)."""

    config: CampaignConfig
    out: Path
    executor: Executor | None
    progress: Callable[[str, int, int], None] = field(default=lambda stage, done, total: None)

    def __post_init__(self) -> None:
        self.out = Path(self.out)
        self.simulations = 0  # simulated by this invocation
        self.reused = 0  # taken from the run store by this invocation
        self._used: set[str] = set()  # digests of every run the results rest on
        self._experiments: dict[str, Any] = {}

    # ------------------------------------------------------------------ the chain

    def run(self) -> CampaignResult:
        self._t0 = time.perf_counter()
        c = self.config
        params, targets = self._prepare()
        (self.out / "tables").mkdir(parents=True, exist_ok=True)
        self.store = RunStore(self.out / "runs.sqlite")
        self._planned: dict[str, set[str]] = {}
        self._material = self._material_record(self._properties)
        self._experiments = {}
        self._warm_up()
        self._results = {
            "complete": False, "material": c.material, "wall_material": c.wall_material,
            "targets": targets, "stages": {}, "executor": self.executor.name,
            "engine": c.engine, "engine_version": self.engine_version,
            "config": c.model_dump(mode="json"), "protocol": self._protocol(),
        }
        for stage, (experiment, name, key) in WALL_STAGES.items():
            if stage in c.skip:
                self._stage_done(stage, {"skipped": True, "value": getattr(params, name)},
                                 params)
                continue
            value, report = self._wall_stage(stage, experiment, name, key, targets[key], params)
            params = params.model_copy(update={name: value})
            self._stage_done(stage, report, params)
        particle_out: dict[str, Any] = {"skipped": True}
        if "particle" not in c.skip:
            params, particle_out, verification = self._particle_stage(
                self._repose_target, params)
            self._results["verification"] = verification
        self._results["complete"] = True
        self._stage_done("particle", particle_out, params)
        self._write_records(params)
        result = self._write_results()
        log.info("campaign done: %d distinct simulations (%d simulated now, %d reused), "
                 "%.0f s", result.runs.distinct, self.simulations, self.reused,
                 result.runs.wall_time_s)
        return result

    def _protocol(self) -> dict[str, Any]:
        """The protocol settings the bench must match, and where each came from."""
        c = self.config
        speed = self._experiment("repose").config.lift_speed_m_s
        source = ("bench" if c.targets.repose_lift_speed_m_s is not None else
                  "experiments" if "lift_speed_m_s" in c.experiments.get("repose", {}) else
                  "default")
        note = {"bench": "the bench's lift speed (targets.repose_lift_speed_m_s)",
                "experiments": "set in experiments.repose; the bench record gives none",
                "default": "the repose test's default, since the bench record gives none "
                           "(the paper states none)"}[source]
        return {"lift_speed_m_s": speed, "lift_speed_source": source,
                "lift_speed_note": f"The cylinder was lifted at {speed:g} m/s: {note}."}

    def _prepare(self) -> tuple[ContactParameters, dict[str, float]]:
        """Everything the chain will need, checked before its first simulation: the engine,
        the bench data and targets, the materials, every experiment config it will build
        (with its size estimate) and the starting parameters. Nothing is written."""
        c = self.config
        # LIGGGHTS: its binary and version asked before anything runs (a missing one fails
        # here, with how to install it); every stored run names it
        self.engine_version = engine(c.engine).version()
        if c.material != "measurements":  # a name or file: checked before its bench data
            load_material(c.material, "material")
        load_material(c.wall_material, "wall_material")
        measurements = load_measurements(c.measurements) if c.measurements else \
            builtin_measurements(c.material)
        self._properties = props = derive_properties(measurements)
        targets = self._targets(props)
        with tempfile.TemporaryDirectory() as folder:
            self._material = (str(save_material(props.to_material(), Path(folder) / "m.toml"))
                              if c.material == "measurements" else c.material)
            name = load_material(self._material, "material").name
            for experiment in EXPERIMENTS:
                try:
                    self._experiment(experiment)
                except ConfigError as err:
                    raise ConfigError(f"experiments.{experiment}: {err}") from None
            log.info("campaign: material %s on %s, targets %s", name, c.wall_material, targets)
            try:
                params = ContactParameters.from_records(name, c.wall_material)
            except DemcalError:  # a new material: start from the paper's values
                params = ContactParameters()
                log.info("no built-in interaction records for %s: starting values %s", name,
                         params.model_dump())
            for experiment in EXPERIMENTS:  # what the engine refuses (LIGGGHTS: moduli,
                test = self._experiment(experiment)  # rolling laws), now
                test.engine.check(test.model(params))
        return params, targets

    def _warm_up(self) -> None:
        """Compile the built-in engine's step loops the campaign's tests run, once, before
        any run, spread over the workers (``Executor.warm``): each later run loads them from
        numba's cache, and no run's wall time holds a compile. Workers run one thread each;
        the serial executor, the machine's."""
        import numba

        from demcal.engine.warm import plan

        names = [WALL_STAGES[s][0] for s in WALL_STAGES if s not in self.config.skip]
        names += [] if "particle" in self.config.skip else ["repose"]
        tests = [t for t in map(self._experiment, names) if t.config.engine == "builtin"]
        if not tests:
            return
        serial = self.executor.name == "serial"
        threads = {1, numba.config.NUMBA_NUM_THREADS if serial else 1}
        entries = plan(sorted({t.config.rolling_model for t in tests}), threads,
                       sorted({t.engine_loop for t in tests}))
        t0, compiled = time.perf_counter(), 0.0
        self.progress("engine loops", 0, len(entries))
        for k, warmed in enumerate(self.executor.warm(entries)):
            compiled += warmed.compile_s
            self.progress("engine loops", k + 1, len(entries))
        log.info("engine: %d step loops ready in %.1f s, %.1f s of compiling over the "
                 "workers (0: numba's cache held them)", len(entries),
                 time.perf_counter() - t0, compiled)

    def check(self) -> None:
        """Validate the whole campaign (``_prepare``) and the run store it would resume,
        without running it or writing anything new."""
        self._prepare()
        self._experiments = {}
        if (self.out / "runs.sqlite").exists():
            RunStore(self.out / "runs.sqlite").close()

    def _stage_done(self, stage: str, report: dict[str, Any], params: ContactParameters
                    ) -> None:
        """Record a finished stage and rewrite results.json: a campaign still running (or
        killed) leaves the stages done so far, ``complete`` false, for the report."""
        r = self._results
        r["stages"][stage] = report
        r["particle_wall"] = {"restitution": params.wall_restitution,
                              "static_friction": params.wall_static_friction,
                              "rolling_friction": params.wall_rolling_friction}
        r["particle_particle"] = {"restitution": params.restitution,
                                  "static_friction": params.static_friction,
                                  "rolling_friction": params.rolling_friction}
        self._write_results()

    def _write_results(self) -> CampaignResult:
        """results.json, validated against its schema as it is written."""
        self._results["runs"] = {"distinct": len(self._used), "simulated": self.simulations,
                                 "reused": self.reused,
                                 "wall_time_s": time.perf_counter() - self._t0}
        result = CampaignResult.model_validate(self._results)
        result.write(self.out)
        return result

    def _material_record(self, props) -> str:
        """The material to simulate: the config's name or file, or (``material =
        "measurements"``) the record derived from the bench measurements, written to
        OUT/material.toml."""
        if self.config.material != "measurements":
            return self.config.material
        path = self.out / "material.toml"
        save_material(props.to_material(), path)
        return str(path)

    def _targets(self, props) -> dict[str, float]:
        c = self.config
        t = c.targets
        quantities = props.quantities()
        mean = {k: (None if v is None else v.mean) for k, v in quantities.items()}
        repose = t.repose_target()
        if repose is None:
            photos = self._photo_angles()
            bench = quantities.get("repose_angle")
            repose = (Target.of(photos) if photos else None if bench is None else
                      Target.from_summary(bench.mean * 180 / math.pi, None if bench.std is None
                                          else bench.std * 180 / math.pi, bench.n))
        self._repose_target = repose
        out = {
            "rebound_height_mm": t.rebound_height_mm or _scaled(mean.get("rebound_height"), 1e3),
            "slide_angle_deg": t.slide_angle_deg or _scaled(mean.get("slide_angle"),
                                                            180 / math.pi),
            "roll_angle_deg": t.roll_angle_deg or _scaled(mean.get("roll_angle"), 180 / math.pi),
            "repose_angle_deg": None if repose is None else repose.value,
        }
        needed = {"rebound_height_mm": "wall_restitution", "slide_angle_deg":
                  "wall_static_friction", "roll_angle_deg": "wall_rolling_friction",
                  "repose_angle_deg": "particle"}
        missing = [k for k, stage in needed.items() if out[k] is None and stage not in c.skip]
        if missing:
            raise DemcalError(f"campaign: no target for {', '.join(missing)}: give it under "
                              "[targets] or add the bench test to the measurements")
        return out

    def _photo_angles(self) -> list[float]:
        """The bench repose angle of each of the config's photos (each measured like the
        paper's front and side views); a photo that cannot be measured stops the campaign
        with its error."""
        t = self.config.targets
        if not t.repose_photos:
            return []
        from demcal.imaging import PhotoError, measure_repose_photo

        angles = []
        for path in t.repose_photos:
            try:
                angles.append(measure_repose_photo(path, pile=t.repose_photo_pile).angle_deg)
            except PhotoError as err:
                raise CampaignError(f"targets.repose_photos: {err}") from None
        log.info("bench repose angle from %d photos: %s -> %.3f deg", len(angles),
                 ", ".join(f"{a:.2f}" for a in angles), np.mean(angles))
        return angles

    def _wall_stage(self, stage, experiment, name, key, target, params):
        sw = getattr(self.config.wall, name.removeprefix("wall_"))
        design = sweep(name, sw.start, sw.stop, sw.step)
        levels = design.actual[:, 0]
        tasks = [self._task(stage, experiment, params.model_copy(update={name: float(v)}),
                            (i, r)) for i, v in enumerate(levels) for r in range(sw.replicates)]
        values = np.array([r[key] for r in self._simulate(stage, tasks)]).reshape(
            len(levels), sw.replicates)
        means = values.mean(axis=1)
        curve = fit_curve(levels, means)
        try:
            found = curve.inverse(target, key)
        except DemcalError as err:
            raise CampaignError(f"{stage}: {err}") from None
        check = [self._task(f"{stage}_verification", experiment,
                            params.model_copy(update={name: found}), ("verify", r))
                 for r in range(self.config.wall.verification_replicates)]
        verified = [r[key] for r in self._simulate(f"{stage}_verification", check)]
        error = 100 * abs(np.mean(verified) - target) / target
        self._table(f"{stage}_sweep.csv", [name, *(f"{key}_{r + 1}" for r in
                                                  range(sw.replicates)), f"{key}_mean"],
                    [[v, *row, m] for v, row, m in zip(levels, values, means, strict=True)])
        log.info("%s: %s = %.4f (curve %s, R2 adj %.5f), verified %s = %.4g (%.2f %%)",
                 stage, name, found, curve.equation(name), curve.r2_adj, key,
                 np.mean(verified), error)
        return found, {"value": found, "levels": levels.tolist(), "means": means.tolist(),
                       "replicates": values.tolist(), "response": key,
                       "curve": curve.coefficients.tolist(), "equation": curve.equation(name),
                       "r2": curve.r2,
                       "r2_adj": curve.r2_adj, "target": target, "verification": verified,
                       "verification_error_percent": error}

    def _particle_stage(self, target: Target, params: ContactParameters):
        """The climb, the CCD, (replicated) the refinement, and the verification; or
        (bayes) the sequential design, its posterior and the verification."""
        p = self.config.particle
        if p.method == "bayes":
            return self._bayes_stage(target, params)
        names = list(PARTICLE)
        paper = p.method == "paper"
        self._seeds_used: set[int] = set()
        self._design_runs: set[str] = set()  # digests of the climb, CCD, refinement
        path = steepest_ascent([(n, *getattr(p, n)) for n in names], p.levels)
        self._drawn: dict[str, int] = {}  # piles of their own seed drawn, per stage
        ascent_piles = self._piles("particle_ascent", path.actual, params, p.piles,
                                   common=True)
        # a level's angle is the mean of its standing piles: a collapsed pile has no flank
        # to measure (NaN where none stands, and the climb does not pick that level)
        climb = [float(np.mean(standing)) if (standing := [r.angle for r in level
                                                            if not r.collapsed]) else math.nan
                 for level in ascent_piles]
        best, factors = climb_levels(path, climb, target.value)
        region = None if paper else _standing_region(path, ascent_piles, best, factors)
        if region is not None:
            factors, region = region
            log.info("particle_ascent: %s", region)
        self._table("particle_ascent.csv", [*names, "repose_angle_deg",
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
        self._stage_done("particle", {"ascent": ascent}, params)  # the CCD still to come
        ccd = central_composite(factors, p.ccd, p.center_points)
        ccd_piles = self._piles("particle_ccd", ccd.actual, params, p.piles)
        angles = [float(np.mean([r.angle for r in point])) for point in ccd_piles]
        actual = ccd.actual
        self._table("particle_ccd.csv", ["std", *names, "repose_angle_deg"],
                    [[i + 1, *row, a] for i, (row, a) in enumerate(zip(actual, angles,
                                                                        strict=True))])
        alpha = float(np.abs(ccd.coded).max())
        bounds = [(-alpha, alpha)] * len(names)
        piles = [dict(r.record(leave_out=not paper), point=i)
                 for i, point in enumerate(ccd_piles) for r in point]
        refinement = None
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
        else:
            coded = np.array([ccd.coded[r["point"]] for r in piles])
            response = np.array([np.nan if r["collapsed"] else r["angle_deg"] for r in piles])
            used = len(self._design_runs) + p.verification_piles
            refinement = self._refine(factors, coded, response, target, params, bounds,
                                      budget=p.simulation_budget - used, piles=piles)
            surface = refinement.surface
            solutions = [refinement.solution]
        self._table("particle_anova.csv", ["source", "sum_sq", "df", "mean_sq", "F", "p"],
                    [[r[k] for k in ("source", "sum_sq", "df", "mean_sq", "F", "p")]
                     for r in surface.anova.to_records()])
        best_point = solutions[0]
        found = {n: float(best_point.actual[n]) for n in names}
        params = params.model_copy(update=found)
        verification = self._verify(params, target, best_point.responses[0])
        uncertainty = self._uncertainty(surface, best_point.coded, target, bounds, factors)
        uncertainty.update(interval_claims(
            uncertainty["predicted_deg"], uncertainty["standard_error_deg"],
            surface.mean_interval(best_point.coded).df, target,
            surface.anova.fit["std_dev"],  # one pile's scatter: the fit's root mean square
            sum(1 for r in piles if not r["collapsed"])))
        lift = self._lift_speed_check(params, verification, gradient(
            surface.predict, best_point.coded), factors, uncertainty)
        log.info("particle: optimum %s (model %.3f deg); verified %.3f deg (95 %% CI "
                 "%.2f-%.2f), mean relative error %.2f %%", found, best_point.responses[0],
                 verification["mean_deg"], *verification["ci95_deg"],
                 verification["mean_relative_error_percent"])
        report = {"method": p.method,
                  "ascent": ascent,
                  "ccd": {"factors": {f.name: [f.low, f.high] for f in factors},
                          "kind": ccd.kind, "coded": ccd.coded.tolist(),
                          "actual": actual.tolist(), "angles_deg": angles,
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
                  "simulations": len(self._design_runs) + len(verification["digests"]),
                  "solutions": [{"actual": sol.actual, "coded": sol.coded.tolist(),
                                 "predicted_deg": sol.responses[0],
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
        return params, report, verification

    def _piles(self, stage: str, points, params, replicates: int,
               count: dict[tuple, int] | None = None, common: bool = False):
        """``replicates`` piles at each actual point (rows of ``points``). ``common`` (the
        climb, where only a contrast between levels matters): every point on the same seeds
        (common random numbers: the j-th pile of any point has seed j; a point that comes
        again continues with the next seeds); otherwise every pile its own seed, drawn in
        order within the stage, so that no part of an angle that belongs to its seed
        shifts the fitted level (docs/physics.md). ``count``: the piles a point already has.
        Returns a list of _Pile per point."""
        names = list(PARTICLE)
        paper = self.config.particle.method == "paper"
        count = {} if count is None else count
        tasks, where = [], []
        for i, row in enumerate(points):
            values = dict(zip(names, map(float, row), strict=True))
            first = count.get(tuple(values.values()), 0)
            count[tuple(values.values())] = first + replicates
            for r in range(first, first + replicates):
                at = params.model_copy(update=values)
                if paper:  # the paper: a seed per run
                    task = self._task(stage, "repose", at, (i, r - first))
                elif common:
                    task = self._task(stage, "repose", at, ("pile", r), seed_stage="particle")
                else:
                    drawn = self._drawn.get(stage, 0)
                    self._drawn[stage] = drawn + 1
                    task = self._task(stage, "repose", at, ("own", drawn))
                tasks.append(task)
                where.append((i, r, values))
        results = self._simulate(stage, tasks)
        out: list[list[_Pile]] = [[] for _ in range(len(points))]
        for task, result, (i, r, values) in zip(tasks, results, where, strict=True):
            self._seeds_used.add(task.seed)
            self._design_runs.add(task.digest)
            out[i].append(_Pile(stage, values, r, task.seed, task.digest,
                                result[self._angle_key], _collapsed(result)))
        return out

    def _refine(self, factors, coded, response, target: Target, params, bounds, budget: int,
                piles: list[dict]) -> Refinement:
        """The refinement stage: batches of piles near the solution (rsm.refine); every
        pile's record is appended to ``piles``."""
        p = self.config.particle
        count: dict[tuple, int] = {}

        def simulate(points: np.ndarray) -> np.ndarray:
            actual = _actual(factors, points)
            batch = self._piles("particle_refinement", actual, params, 1, count)
            out = []
            for point in batch:
                pile = point[0]
                piles.append(dict(pile.record(leave_out=True), point=None))
                out.append(np.nan if pile.collapsed else pile.angle)
            return np.array(out)

        try:
            start = fit_runs(tuple(factors), coded, response)
            reach = solve_target(start, target.value, bounds, self.config.seed)
            if abs(reach.responses[0] - target.value) > 1e-3:
                raise CampaignError(
                    f"particle: the CCD's model reaches {reach.responses[0]:.2f} deg at best, "
                    f"not the target {target.value} deg, inside the design; widen the ranges")
            return refine(tuple(factors), coded, response, target.value, simulate,
                          bounds=bounds, budget=max(budget, 0), tolerance=p.tolerance_deg,
                          batch=p.refinement_batch, seed=self.config.seed)
        except ConfigError as err:  # e.g. too few standing piles left for the quadratic
            raise CampaignError(f"particle: {err}; {len([r for r in piles if r['collapsed']])}"
                                " collapsed pile(s) were left out: narrow the particle ranges"
                                " away from the low-friction end") from None

    def _verify(self, params: ContactParameters, target: Target, predicted: float,
                others: dict[str, Target] | None = None) -> dict[str, Any]:
        """Fresh piles at the calibrated set, on seeds no design point used, as a
        measurement: the mean with its standard error and 95 % interval (and of each of
        ``others``, the bayes method's further responses, by name)."""
        n = self.config.particle.verification_piles
        check = [self._task("particle_verification", "repose", params, ("verify", r))
                 for r in range(n)]
        reused = [t.seed for t in check if t.seed in self._seeds_used]
        if reused:  # 64-bit seeds from distinct entropy: never expected
            raise CampaignError(f"particle_verification: seed {reused[0]} was a design seed")
        results = self._simulate("particle_verification", check)
        verified = [r[self._angle_key] for r in results]
        rel = [100 * abs(a - target.value) / target.value for a in verified]
        self._table("particle_verification.csv", ["replicate", "repose_angle_deg",
                                                  "relative_error_percent"],
                    [[i + 1, a, e] for i, (a, e) in enumerate(zip(verified, rel, strict=True))])
        out = {"target_deg": target.value, **verification_summary(verified, target.value),
               "angle": self._angle_key,
               "mean_relative_error_percent": float(np.mean(rel)),
               "predicted_deg": predicted, "seeds": [t.seed for t in check],
               "digests": [t.digest for t in check]}
        others = dict(others or {})
        if self._angle_key != "repose_angle_deg":  # the four directions, as the paper's tool
            others.setdefault("repose_angle_deg", target)
        if others:
            out["responses"] = {name: {"target": t.value, **verification_summary(
                [_response(r, name, "particle_verification") for r in results], t.value)}
                for name, t in others.items()}
        return out

    def _lift_speed_check(self, params: ContactParameters, verification: dict[str, Any],
                          slope_coded, factors: list[Factor], uncertainty: dict[str, Any]
                          ) -> dict[str, Any] | None:
        """How far the calibrated rolling friction moves when the lift runs at half and at
        double its speed: piles there on the verification's seeds (so each speed's shift is
        a paired difference), the shift of the mean angle with its 95 % t interval, and the
        rolling friction that would bring the angle back to the target, to first order
        along the fitted slope d(angle)/d(B3) at the set (the slope's own error left out)."""
        n = self.config.particle.lift_speed_check_piles
        base = self._experiment("repose").config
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
            tasks = [self._task(stage, "repose", params, ("verify", r),
                                seed_stage="particle_verification",
                                config={"lift_speed_m_s": speed}) for r in range(len(seeds))]
            if [t.seed for t in tasks] != seeds:  # the verification's own seeds, by key
                raise CampaignError(f"{stage}: its seeds are not the verification's")
            try:
                angles = np.array([r[self._angle_key] for r in self._simulate(stage, tasks)])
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

    def _bayes_stage(self, target: Target, params: ContactParameters):
        """The bayes method (``demcal.bayes``): a Sobol start over the particle ranges,
        batches of one fresh seed a pile where the surrogate best resolves the parameters
        that reproduce the targets, the chosen point verified, and the posterior."""
        from demcal.bayes import Response, calibrate

        p = self.config.particle
        names = list(PARTICLE)
        factors = [Factor(n, *getattr(p, n)) for n in names]
        responses = [Response(r.name, r.bench_target() or target, p.tolerance(r))
                     for r in p.calibrated_responses()]
        self._seeds_used, self._design_runs = set(), set()
        batch = p.batch or self.executor.slots
        budget = p.simulation_budget - p.verification_piles
        runs: list[dict[str, Any]] = []
        stage = "particle_bayes"

        def simulate(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            actual = _actual(factors, points)
            first = len(runs)
            tasks = [self._task(stage, "repose", params.model_copy(
                update=dict(zip(names, map(float, row), strict=True))), ("run", first + i))
                for i, row in enumerate(actual)]
            results = self._simulate(stage, tasks, shown=(first, budget))
            out, standing = [], []
            for i, (task, result, row) in enumerate(zip(tasks, results, actual, strict=True)):
                self._seeds_used.add(task.seed)
                self._design_runs.add(task.digest)
                values = {r.name: _response(result, r.name, stage) for r in responses}
                collapsed = _collapsed(result)
                # a flat pile has no flank to measure, nor a height; its fill still has a
                # bulk density
                out.append([np.nan if collapsed and r.name in FLANK else values[r.name]
                            for r in responses])
                standing.append(not collapsed)
                pile = _Pile(stage, dict(zip(names, map(float, row), strict=True)), first + i,
                             task.seed, task.digest, result[self._angle_key], collapsed)
                runs.append(dict(pile.record(leave_out=True), responses=values))
            return np.array(out), np.array(standing)

        def step_done(step) -> None:
            log.info("%s: %d usable runs; chosen %s; %s", stage, step.runs,
                     ", ".join(f"{n} {f.decode(v):.4g}" for n, f, v in
                               zip(names, factors, step.chosen, strict=True)),
                     ", ".join(f"{r.name} {m:.3f} +- {h:.3f}" for r, m, h in
                               zip(responses, step.predicted, step.half_width, strict=True)))
            self._stage_done("particle", {"method": "bayes", "runs": list(runs)}, params)

        try:
            res = calibrate(responses, len(names), simulate, initial=p.initial, batch=batch,
                            budget=budget, seed=self.config.seed, on_step=step_done)
        except ConfigError as err:  # e.g. too few standing piles for the surrogate
            raise CampaignError(f"particle: {err}") from None
        found = dict(zip(names, map(float, _actual(factors, res.chosen[None, :])[0]),
                         strict=True))
        params = params.model_copy(update=found)
        a = [r.name for r in responses].index(self._angle_key)
        verification = self._verify(params, responses[a].target, float(res.predicted[a]),
                                    {r.name: r.target for r in responses if r.name !=
                                     self._angle_key})
        posterior = self._posterior(res.posterior, factors)
        self._results["posterior"] = posterior
        j = names.index("rolling_friction")
        ci = res.posterior.ci95[j]
        t = responses[a].target
        uncertainty = {
            "predicted_deg": float(res.predicted[a]),
            "standard_error_deg": float(res.predicted_std[a]),
            "ci95_deg": [float(res.predicted[a] - res.half_width[a]),
                         float(res.predicted[a] + res.half_width[a])],
            "target": _target_record(t),
            "rolling_friction_interval": [float(factors[j].decode(v)) for v in ci],
            "rolling_friction_interval_open": [bool(ci[0] <= -0.98), bool(ci[1] >= 0.98)],
            "rule": "the posterior's central 95 % interval of rolling friction, restitution "
                    "and static friction varying with it; an open end lies within 1 % of "
                    "the range's bound"}
        uncertainty.update(interval_claims(
            float(res.predicted[a]), float(res.predicted_std[a]), math.inf, t,
            float(np.sqrt(res.surrogates[a].noise_var)), int(np.isfinite(res.y[:, a]).sum())))
        lift = self._lift_speed_check(params, verification, gradient(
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
            "simulations": len(self._design_runs) + len(verification["digests"]),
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
        return params, report, verification

    def _posterior(self, posterior, factors: list[Factor]) -> dict[str, Any]:
        """The posterior's summary for results.json; its draws in tables/."""
        half = np.array([f.half_range for f in factors])
        samples = np.column_stack([f.decode(posterior.samples[:, j])
                                   for j, f in enumerate(factors)])
        self._table("posterior_samples.csv", [f.name for f in factors], samples.tolist())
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

    def _uncertainty(self, surface, point, target: Target, bounds, factors) -> dict[str, Any]:
        """The predicted mean's interval at the chosen point, and the range of
        rolling friction (the others held) consistent with the target."""
        iv = surface.mean_interval(point)
        j = PARTICLE.index("rolling_friction")
        lo, hi, open_lo, open_hi = factor_interval(surface, point, j, target, bounds)
        f = factors[j]
        return {"predicted_deg": float(iv.mean[0]),
                "standard_error_deg": float(iv.standard_error[0]),
                "ci95_deg": [float(iv.low[0]), float(iv.high[0])],
                "target": _target_record(target),
                "rolling_friction_interval": [float(f.decode(lo)), float(f.decode(hi))],
                "rolling_friction_interval_open": [open_lo, open_hi],
                "rule": "rolling friction values, restitution and static friction held at "
                        "the calibrated set, where |predicted mean - target| <= t * sqrt("
                        "se_fit^2 + se_target^2) at 95 %; an open end reaches the design "
                        "bound"}

    @property
    def _angle_key(self) -> str:
        """The simulated repose angle the particle stage calibrates to (bayes: the first
        angle among its responses)."""
        p = self.config.particle
        if p.method == "bayes":
            return next(r.name for r in p.calibrated_responses() if r.name in ANGLES)
        return ANGLE_OF[p.angle_method]

    # ------------------------------------------------------------------ runs

    def _task(self, stage: str, experiment: str, params: ContactParameters, key,
              seed_stage: str | None = None, config: dict[str, Any] | None = None) -> Task:
        """A task with a seed fixed by the campaign seed, the stage (or ``seed_stage``) and
        ``key``, so a resumed campaign asks for the very same runs; ``config``: settings
        of the experiment changed for this run."""
        entropy = [self.config.seed, *(ord(ch) for ch in (seed_stage or stage)),
                   *(hash_key(k) for k in key)]
        seed = int(np.random.SeedSequence(entropy).generate_state(1)[0])
        exp = self._experiment(experiment)
        if config:
            exp = EXPERIMENTS[experiment]({**exp.config.model_dump(), **config})
        used = exp.parameters(params)  # the digest is of what the run will use
        return Task(stage, experiment, exp.config.model_dump(), used.model_dump(), seed,
                    exp.digest(used, seed))

    def _experiment(self, name: str):
        """The campaign's configured experiment ``name``, built once."""
        if name not in self._experiments:
            config = {**self.config.experiment_config(name), "material": self._material}
            self._experiments[name] = EXPERIMENTS[name](config)
        return self._experiments[name]

    def _simulate(self, stage: str, tasks: list[Task], shown: tuple[int, int] | None = None
                  ) -> list[dict[str, Any]]:
        """Results of ``tasks`` in order: stored ones reused, the rest simulated. ``shown``:
        (runs before these, the stage's total) for a stage run in batches' progress."""
        planned = self._planned.setdefault(stage, set())  # a stage run in batches adds up
        planned.update(t.digest for t in tasks)
        self._used.update(t.digest for t in tasks)
        self.store.set_stage(stage, len(planned))
        results: dict[str, dict] = {}
        todo, queued = [], set()
        for t in tasks:
            run = self.store.get(t.digest)
            if run is not None and run.status == "succeeded":
                results[t.digest] = run.result
                self.reused += 1
            elif t.digest not in queued:
                todo.append(t)
                queued.add(t.digest)
        done = len(tasks) - len(todo)
        before, total = shown or (0, len(tasks))
        self.progress(stage, before + done, total)
        for attempt in (1, 2):
            failed = []
            for task, (result, wall, error, arrays) in self.executor.map(todo):
                if arrays:  # before the row: a stored run always has its arrays
                    (self.out / "arrays").mkdir(exist_ok=True)
                    np.savez_compressed(self.out / "arrays" / f"{task.digest}.npz", **arrays)
                self.store.record(task.digest, task.experiment, stage, task.params, task.seed,
                                  task.config, self.engine_version, result, wall, error)
                if error is None:
                    results[task.digest] = result
                    self.simulations += 1
                    done += 1
                    self.progress(stage, before + done, total)
                else:
                    log.warning("%s: run %s (seed %d) failed (attempt %d): %s", stage,
                                task.digest[:12], task.seed, attempt, error)
                    failed.append(task)
            todo = failed
            if not todo:
                break
        if todo:
            raise CampaignError(f"{stage}: {len(todo)} run(s) failed twice; first: "
                                f"{self.store.get(todo[0].digest).error} (see runs.sqlite: "
                                "demcal runs OUTDIR --csv)")
        return [results[t.digest] for t in tasks]

    # ------------------------------------------------------------------ outputs

    def _table(self, name: str, header: list[str], rows) -> None:
        import csv

        with open(self.out / "tables" / name, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(header)
            for row in rows:
                w.writerow([f"{v:.6g}" if isinstance(v, float | np.floating) else v
                            for v in row])

    def _write_records(self, params: ContactParameters) -> None:
        """The calibrated pairs as an interaction-record file demcal loads back."""
        c = self.config
        wall, pair = params.interactions(load_material(self._material).name, c.wall_material)
        entries = []
        for inter, how in ((wall, "drop, slide and roll sweeps"),
                           (pair, "steepest ascent, CCD and optimisation to the repose angle")):
            entries.append({"materials": list(inter.materials),
                            "restitution": round(inter.restitution, 6),
                            "static_friction": round(inter.static_friction, 6),
                            "rolling_friction": round(inter.rolling_friction, 6),
                            "source": {"citation": f"demcal {demcal.__version__} calibration "
                                                   f"campaign ({how})"}})
        (self.out / "interactions.toml").write_text(tomli_w.dumps({"interaction": entries}))


@dataclass(frozen=True)
class _Pile:
    """One simulated pile of the particle stage."""

    stage: str
    values: dict[str, float]
    replicate: int
    seed: int
    digest: str
    angle: float
    collapsed: bool

    def record(self, leave_out: bool) -> dict[str, Any]:
        """The pile as results.json lists it; a collapsed pile that ``leave_out`` keeps
        out of the fit says why."""
        return {"stage": self.stage, **self.values, "replicate": self.replicate,
                "seed": self.seed, "digest": self.digest, "angle_deg": self.angle,
                "collapsed": self.collapsed,
                **({"reason": "the pile ran out into a layer too low to have a flank in "
                              "some direction (angle 0 there): left out of the fit"}
                   if self.collapsed and leave_out else {})}


def _actual(factors: list[Factor], coded) -> np.ndarray:
    """Coded points (m, k) in actual units, to 9 significant digits: the values a run's
    digest and results.json carry, the same whichever way a point was computed."""
    actual = np.column_stack([f.decode(np.asarray(coded)[:, j]) for j, f in enumerate(factors)])
    return np.vectorize(lambda v: float(f"{v:.9g}"))(actual)


def _target_record(target: Target) -> dict[str, Any]:
    """A bench target as results.json's ``uncertainty.target`` holds it."""
    return {"value_deg": target.value, "standard_error_deg": target.standard_error,
            "df": target.df if math.isfinite(target.df) else None,
            "ci95_deg": list(target.interval())}


def _response(result: dict[str, Any], name: str, stage: str) -> float:
    """A response of a stored repose run (a run stored by a demcal before that response
    was measured has none)."""
    if name not in result:
        raise CampaignError(f"{stage}: a stored repose run has no {name!r}: an earlier demcal "
                            "stored it; start a new --out folder")
    return float(result[name])


def _collapsed(result: dict[str, Any]) -> bool:
    """A pile with no flank in some direction (a monolayer measures 0 there)."""
    by_direction = result.get("repose_angle_by_direction_deg") or {}
    return (any(v <= 0.0 for v in by_direction.values())
            or "repose_angle_image_error" in result)


def _standing_region(path: Design, piles, best: int, factors: list[Factor]):
    """The CCD's factors moved off the cliff: when a pile of the climb's level below the
    best one collapsed, the CCD's low side is moved halfway from that level to the best.
    Returns (factors, note) or None when nothing moved."""
    below = piles[best - 1]
    if not any(r.collapsed for r in below):
        return None
    actual = path.actual
    moved = [Factor(f.name, 0.5 * (f.low + float(actual[best, j])), f.high)
             for j, f in enumerate(factors)]
    note = (f"{sum(r.collapsed for r in below)} of {len(below)} piles of level {best} "
            "collapsed: the CCD's low side moved halfway to the best level ("
            + ", ".join(f"{f.name} {f.low:.4g}" for f in moved) + ")")
    return moved, note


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


def hash_key(k) -> int:
    """A stable small integer for a seed key part (strings by their characters)."""
    if isinstance(k, int | np.integer):
        return int(k)
    return sum((i + 1) * ord(ch) for i, ch in enumerate(str(k)))


def _scaled(v, factor):
    return None if v is None else float(v * factor)
