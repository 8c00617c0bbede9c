"""The paper's calibration chain, stage by stage, on the run store and an executor.

1. properties: the material record and the bench targets (means of the measurements);
2. wall_restitution, wall_static_friction, wall_rolling_friction (``wall``): a sweep of
   the drop, slide or roll test, its curve's inverse at the bench target, verification;
3. particle: B1, B2, B3 by the configured method (``particle``: the paper's chain, its
   replicated form, or bayes), verified on fresh piles.

Every simulation goes through the ``Runner`` (``runner``): stored runs are reused, the
others simulated and stored as they finish, so a stopped campaign resumes.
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
from demcal.calibration.config import ANGLES, BENCH_QUANTITY, CampaignConfig
from demcal.calibration.executors import Executor
from demcal.calibration.particle import METHODS
from demcal.calibration.results import CampaignResult
from demcal.calibration.runner import CampaignError, Runner, build_experiment
from demcal.calibration.store import RunStore
from demcal.calibration.wall import WALL_STAGES, wall_stage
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
from demcal.rsm.refine import Target

log = logging.getLogger("demcal.calibration")

__all__ = ["Campaign", "CampaignError"]


@dataclass
class Campaign:
    """Run ``config``'s chain into ``out`` (runs.sqlite, results.json, tables/*.csv)."""

    config: CampaignConfig
    out: Path
    executor: Executor | None
    progress: Callable[[str, int, int], None] = field(default=lambda stage, done, total: None)

    def __post_init__(self) -> None:
        self.out = Path(self.out)
        self.runner: Runner | None = None

    @property
    def store(self) -> RunStore:
        return self.runner.store

    # ------------------------------------------------------------------ the chain

    def run(self) -> CampaignResult:
        self._t0 = time.perf_counter()
        params, targets = self._prepare()
        c = self.config  # with the bench's set-up of its tests
        (self.out / "tables").mkdir(parents=True, exist_ok=True)
        self.runner = Runner(c, self.out, RunStore(self.out / "runs.sqlite"), self.executor,
                             self.engine_version, self._material_record(self._properties),
                             self.progress)
        self._warm_up()
        self._results = {
            "complete": False, "material": c.material, "wall_material": c.wall_material,
            "targets": targets, "stages": {}, "executor": self.executor.name,
            "engine": c.engine, "engine_version": self.engine_version,
            "config": c.model_dump(mode="json"), "protocol": self._protocol(),
        }
        for stage, (_, name, key) in WALL_STAGES.items():
            if stage in c.skip:
                self._stage_done(stage, {"skipped": True, "value": getattr(params, name)},
                                 params)
                continue
            value, report = wall_stage(self.runner, stage, targets[key], params)
            params = params.model_copy(update={name: value})
            self._stage_done(stage, report, params)
        particle_out: dict[str, Any] = {"skipped": True}
        if "particle" not in c.skip:
            method = METHODS[c.particle.method](
                self.runner, lambda report, at: self._stage_done("particle", report, at))
            outcome = method.calibrate(self._particle_targets, params)
            params, particle_out = outcome.params, outcome.report
            self._results.update(outcome.sections, verification=outcome.verification)
        self._results["complete"] = True
        self._stage_done("particle", particle_out, params)
        self._write_records(params)
        result = self._write_results()
        log.info("campaign done: %d distinct simulations (%d simulated now, %d reused), "
                 "%.0f s", result.runs.distinct, self.runner.simulations, self.runner.reused,
                 result.runs.wall_time_s)
        return result

    def _protocol(self) -> dict[str, Any]:
        """The protocol settings the bench must match, and where each came from."""
        c = self.config
        speed = self.runner.experiment("repose").config.lift_speed_m_s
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
        self.config = c = with_bench_setup(c, measurements.setup())
        self._properties = props = derive_properties(measurements)
        targets = self._targets(props)
        with tempfile.TemporaryDirectory() as folder:
            material = (str(save_material(props.to_material(), Path(folder) / "m.toml"))
                        if c.material == "measurements" else c.material)
            name = load_material(material, "material").name
            tests = {}
            for experiment in EXPERIMENTS:
                try:
                    tests[experiment] = build_experiment(c, material, experiment)
                except ConfigError as err:
                    raise ConfigError(f"experiments.{experiment}: {err}") from None
            log.info("campaign: material %s on %s, targets %s", name, c.wall_material, targets)
            try:
                params = ContactParameters.from_records(name, c.wall_material)
            except DemcalError:  # a new material: start from the paper's values
                params = ContactParameters()
                log.info("no built-in interaction records for %s: starting values %s", name,
                         params.model_dump())
            for test in tests.values():  # what the engine refuses (LIGGGHTS: moduli,
                test.engine.check(test.model(params))  # rolling laws), now
        return params, targets

    def _warm_up(self) -> None:
        """Compile the built-in engine's step loops the campaign's tests run, once, before
        any run, spread over the workers (``Executor.warm``): each later run loads them from
        numba's cache, and no run's wall time holds a compile. Workers run one thread each;
        the serial executor, the machine's."""
        import numba

        from demcal.engine.warm import plan

        names = [WALL_STAGES[s][0] for s in WALL_STAGES if s not in self.config.skip]
        if "particle" not in self.config.skip:
            names += ["repose", *sorted({r.experiment for r in
                                         self.config.particle.calibrated_responses()}
                                        - {"repose"})]
        tests = [t for t in map(self.runner.experiment, names) if t.config.engine == "builtin"]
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
        run = self.runner
        self._results["runs"] = {"distinct": len(run.used), "simulated": run.simulations,
                                 "reused": run.reused,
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
        self._particle_targets = self._response_targets(quantities, repose)
        out.update({name: t.value for name, t in self._particle_targets.items()
                    if name not in ANGLES})
        needed = {"rebound_height_mm": "wall_restitution", "slide_angle_deg":
                  "wall_static_friction", "roll_angle_deg": "wall_rolling_friction",
                  "repose_angle_deg": "particle"}
        missing = [k for k, stage in needed.items() if out[k] is None and stage not in c.skip]
        if missing:
            raise DemcalError(f"campaign: no target for {', '.join(missing)}: give it under "
                              "[targets] or add the bench test to the measurements")
        return out

    def _response_targets(self, quantities, repose: Target | None) -> dict[str, Target]:
        """The bench target of every response the particle stage calibrates to: as given,
        else a repose angle's is the repose target and a bulk density's, discharge rate's
        or grain-on-grain restitution's the bench measurements' repeats."""
        out = {}
        for r in self.config.particle.calibrated_responses():
            bench = quantities.get(BENCH_QUANTITY.get(r.name, ""))
            t = r.bench_target() or (repose if r.name in ANGLES else None if bench is None
                                     else Target.from_summary(bench.mean, bench.std, bench.n))
            if t is None and r.name not in ANGLES and "particle" not in self.config.skip:
                raise DemcalError(f"particle.responses: no target for {r.name}: give its "
                                  "target or add the bench test to the measurements")
            out[r.name] = t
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

    def _write_records(self, params: ContactParameters) -> None:
        """The calibrated pairs as an interaction-record file demcal loads back."""
        c = self.config
        wall, pair = params.interactions(load_material(self.runner.material).name,
                                         c.wall_material)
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


def _scaled(v, factor):
    return None if v is None else float(v * factor)


def with_bench_setup(config: CampaignConfig, setup: dict[str, dict[str, Any]]
                     ) -> CampaignConfig:
    """``config`` whose tests run the bench's set-up (``BenchMeasurements.setup``): a
    setting the bench gives and ``experiments`` gives otherwise is refused."""
    experiments = {k: dict(v) for k, v in config.experiments.items()}
    for test, values in setup.items():
        given = experiments.setdefault(test, {})
        for key, value in values.items():
            if key in given and given[key] != value:
                raise ConfigError(f"experiments.{test}.{key} = {given[key]!r} and the bench "
                                  f"measurements' {value!r}: the simulated test runs the "
                                  "bench's set-up; give one of them")
            given[key] = value
    if experiments == config.experiments:
        return config
    return config.model_copy(update={"experiments": experiments})
