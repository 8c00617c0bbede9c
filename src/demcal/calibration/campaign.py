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

import json
import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

import demcal
from demcal.calibration.config import CampaignConfig
from demcal.calibration.executors import Executor, Task
from demcal.calibration.store import RunStore
from demcal.doe.designs import Design, central_composite, steepest_ascent, sweep
from demcal.errors import DemcalError
from demcal.experiments import EXPERIMENTS, ContactParameters
from demcal.experiments.base import engine_version
from demcal.files import write_atomic
from demcal.liggghts import check_model
from demcal.materials import (
    builtin_measurements,
    derive_properties,
    load_material,
    load_measurements,
    save_material,
)
from demcal.rsm import Goal, climb_levels, fit_curve, fit_response_surface, optimise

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


@dataclass
class Campaign:
    """Run ``config``'s chain into ``out`` (runs.sqlite, results.json, tables/*.csv)."""

    config: CampaignConfig
    out: Path
    executor: Executor
    progress: Callable[[str, int, int], None] = field(default=lambda stage, done, total: None)

    def __post_init__(self) -> None:
        self.out = Path(self.out)
        (self.out / "tables").mkdir(parents=True, exist_ok=True)
        self.store = RunStore(self.out / "runs.sqlite")
        self.simulations = 0
        self.reused = 0
        self._experiments: dict[str, Any] = {}

    # ------------------------------------------------------------------ the chain

    def run(self) -> dict[str, Any]:
        self._t0 = time.perf_counter()
        c = self.config
        # LIGGGHTS: its binary and version asked before anything runs (a missing one fails
        # here, with how to install it); every stored run names it
        self.engine_version = engine_version(c.engine)
        measurements = load_measurements(c.measurements) if c.measurements else \
            builtin_measurements(c.material)
        props = derive_properties(measurements)
        targets = self._targets(props)
        self._material = self._material_record(props)
        name = load_material(self._material).name
        log.info("campaign: material %s on %s, targets %s", name, c.wall_material, targets)
        try:
            params = ContactParameters.from_records(name, c.wall_material)
        except DemcalError:  # a new material: start from the paper's values
            params = ContactParameters()
            log.info("no built-in interaction records for %s: starting values %s", name,
                     params.model_dump())
        if c.engine == "liggghts":  # what LIGGGHTS refuses (moduli, rolling laws), said now
            for experiment in EXPERIMENTS:
                check_model(self._experiment(experiment).model(params))
        self._results = {
            "complete": False, "material": c.material, "wall_material": c.wall_material,
            "targets": targets, "stages": {}, "executor": self.executor.name,
            "engine": c.engine, "engine_version": self.engine_version,
            "config": c.model_dump(mode="json"),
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
                targets["repose_angle_deg"], params)
            self._results["verification"] = verification
        self._results["complete"] = True
        self._stage_done("particle", particle_out, params)
        self._write_records(params)
        log.info("campaign done: %d simulations (%d reused), %.0f s", self.simulations,
                 self.reused, self._results["wall_time_s"])
        return self._results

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
        r.update(simulations=self.simulations, reused_runs=self.reused,
                 wall_time_s=time.perf_counter() - self._t0)
        write_atomic(self.out / "results.json", json.dumps(r, indent=2))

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
        mean = {k: (None if v is None else v.mean) for k, v in props.quantities().items()}
        out = {
            "rebound_height_mm": t.rebound_height_mm or _scaled(mean.get("rebound_height"), 1e3),
            "slide_angle_deg": t.slide_angle_deg or _scaled(mean.get("slide_angle"),
                                                            180 / math.pi),
            "roll_angle_deg": t.roll_angle_deg or _scaled(mean.get("roll_angle"), 180 / math.pi),
            "repose_angle_deg": t.repose_angle_deg or self._photo_angle() or _scaled(
                mean.get("repose_angle"), 180 / math.pi),
        }
        needed = {"rebound_height_mm": "wall_restitution", "slide_angle_deg":
                  "wall_static_friction", "roll_angle_deg": "wall_rolling_friction",
                  "repose_angle_deg": "particle"}
        missing = [k for k, stage in needed.items() if out[k] is None and stage not in c.skip]
        if missing:
            raise DemcalError(f"campaign: no target for {', '.join(missing)}: give it under "
                              "[targets] or add the bench test to the measurements")
        return out

    def _photo_angle(self) -> float | None:
        """The bench repose angle as the mean over the config's photos (each measured like
        the paper's front and side views); a photo that cannot be measured stops the
        campaign with its error."""
        t = self.config.targets
        if not t.repose_photos:
            return None
        from demcal.imaging import PhotoError, measure_repose_photo

        angles = []
        for path in t.repose_photos:
            try:
                angles.append(measure_repose_photo(path, pile=t.repose_photo_pile).angle_deg)
            except PhotoError as err:
                raise CampaignError(f"targets.repose_photos: {err}") from None
        log.info("bench repose angle from %d photos: %s -> %.3f deg", len(angles),
                 ", ".join(f"{a:.2f}" for a in angles), np.mean(angles))
        return float(np.mean(angles))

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

    def _particle_stage(self, target: float, params: ContactParameters):
        p = self.config.particle
        names = list(PARTICLE)
        path = steepest_ascent([(n, *getattr(p, n)) for n in names], p.levels)
        climb = self._repose(path, params, "particle_ascent", p.ascent_replicates)
        best, factors = climb_levels(path, climb, target)
        self._table("particle_ascent.csv", [*names, "repose_angle_deg",
                                            "relative_error_percent"],
                    [[*row, a, 100 * abs(a - target) / target]
                     for row, a in zip(path.actual, climb, strict=True)])
        log.info("particle_ascent: best level %d of %d; CCD levels %s", best + 1, p.levels,
                 [(f.name, f.low, f.high) for f in factors])
        ascent = {"levels": path.actual.tolist(), "angles_deg": climb, "best_level": best + 1}
        self._stage_done("particle", {"ascent": ascent}, params)  # the CCD still to come
        ccd = central_composite(factors, p.ccd, p.center_points)
        angles = self._repose(ccd, params, "particle_ccd", p.design_replicates)
        actual = ccd.actual
        self._table("particle_ccd.csv", ["std", *names, "repose_angle_deg"],
                    [[i + 1, *row, a] for i, (row, a) in enumerate(zip(actual, angles,
                                                                        strict=True))])
        surface = fit_response_surface(ccd, angles)
        rows = surface.anova.to_records()
        self._table("particle_anova.csv", ["source", "sum_sq", "df", "mean_sq", "F", "p"],
                    [[r[k] for k in ("source", "sum_sq", "df", "mean_sq", "F", "p")]
                     for r in rows])
        alpha = np.abs(ccd.coded).max()
        span = (float(np.min(angles)), float(np.max(angles)))
        if not span[0] < target < span[1]:
            raise CampaignError(f"particle: the CCD's angles {span[0]:.2f}-{span[1]:.2f} deg "
                                f"do not bracket the target {target} deg; widen the ranges")
        solutions = optimise([surface], [Goal("target", span[0], span[1], target=target)],
                             [(-alpha, alpha)] * len(names), seed=self.config.seed)
        best_point = solutions[0]
        ranked = [{"actual": sol.actual, "coded": sol.coded.tolist(),
                   "predicted_deg": sol.responses[0], "desirability": sol.desirability,
                   "distance_to_centre": sol.distance_to_centre} for sol in solutions[:10]]
        found = {n: float(best_point.actual[n]) for n in names}
        params = params.model_copy(update=found)
        check = [self._task("particle_verification", "repose", params, ("verify", r))
                 for r in range(p.verification_replicates)]
        verified = [r[self._angle_key] for r in self._simulate("particle_verification",
                                                                check)]
        rel = [100 * abs(a - target) / target for a in verified]
        verification = {"target_deg": target, "replicates_deg": verified,
                        "mean_deg": float(np.mean(verified)),
                        "mean_relative_error_percent": float(np.mean(rel)),
                        "predicted_deg": best_point.responses[0],
                        "digests": [t.digest for t in check]}
        self._table("particle_verification.csv", ["replicate", "repose_angle_deg",
                                                  "relative_error_percent"],
                    [[i + 1, a, e] for i, (a, e) in enumerate(zip(verified, rel, strict=True))])
        log.info("particle: optimum %s (model %.3f deg); verified %.3f deg, mean relative "
                 "error %.2f %%", found, best_point.responses[0], verification["mean_deg"],
                 verification["mean_relative_error_percent"])
        report = {"ascent": ascent,
                  "ccd": {"factors": {f.name: [f.low, f.high] for f in factors},
                          "kind": ccd.kind, "coded": ccd.coded.tolist(),
                          "actual": actual.tolist(), "angles_deg": angles},
                  "anova": rows, "fit": surface.anova.fit,
                  "coefficients_coded": surface.coefficients_coded(),
                  "coefficients_actual": surface.coefficients_actual(),
                  "equation_actual": surface.equation(), "optimum": found,
                  "solutions": ranked}
        return params, report, verification

    def _repose(self, design: Design, params, stage, replicates) -> list[float]:
        names = [f.name for f in design.factors]
        tasks = [self._task(stage, "repose", params.model_copy(update=dict(zip(
            names, map(float, row), strict=True))), (i, r))
                 for i, row in enumerate(design.actual) for r in range(replicates)]
        angles = np.array([r[self._angle_key] for r in self._simulate(stage, tasks)])
        return angles.reshape(design.runs, replicates).mean(axis=1).tolist()

    @property
    def _angle_key(self) -> str:
        """The simulated repose angle the particle stage calibrates to."""
        return ("repose_angle_image_deg" if self.config.particle.angle_method == "photo"
                else "repose_angle_deg")

    # ------------------------------------------------------------------ runs

    def _task(self, stage: str, experiment: str, params: ContactParameters, key) -> Task:
        """A task with a seed fixed by the campaign seed, the stage and ``key``, so a
        resumed campaign asks for the very same runs."""
        entropy = [self.config.seed, *(ord(ch) for ch in stage), *(hash_key(k) for k in key)]
        seed = int(np.random.SeedSequence(entropy).generate_state(1)[0])
        exp = self._experiment(experiment)
        used = exp.parameters(params)  # the digest is of what the run will use
        return Task(stage, experiment, exp.config.model_dump(), used.model_dump(), seed,
                    exp.digest(used, seed))

    def _experiment(self, name: str):
        """The campaign's configured experiment ``name``, built once."""
        if name not in self._experiments:
            config = {**self.config.experiment_config(name), "material": self._material}
            self._experiments[name] = EXPERIMENTS[name](config)
        return self._experiments[name]

    def _simulate(self, stage: str, tasks: list[Task]) -> list[dict[str, Any]]:
        """Results of ``tasks`` in order: stored ones reused, the rest simulated."""
        self.store.set_stage(stage, len(tasks))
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
        self.progress(stage, done, len(tasks))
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
                    self.progress(stage, done, len(tasks))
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


def hash_key(k) -> int:
    """A stable small integer for a seed key part (strings by their characters)."""
    if isinstance(k, int | np.integer):
        return int(k)
    return sum((i + 1) * ord(ch) for i, ch in enumerate(str(k)))


def _scaled(v, factor):
    return None if v is None else float(v * factor)
