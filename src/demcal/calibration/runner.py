"""Every simulation a campaign's stages ask for, run once: a task's seed comes from the
campaign seed, its stage and a key, so a resumed campaign asks for the very same runs; a
run the store holds as succeeded is reused, the others go to the executor and land in
the store one by one as they finish; a failed run is retried once, then the stage stops
with a clear error (the runs done stay stored, so the next call resumes)."""

from __future__ import annotations

import csv
import logging
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from demcal.calibration.config import CampaignConfig
from demcal.calibration.executors import Executor, Task
from demcal.calibration.store import RunStore
from demcal.errors import DemcalError
from demcal.experiments import EXPERIMENTS, ContactParameters

log = logging.getLogger("demcal.calibration")


class CampaignError(DemcalError):
    """A stage could not finish (its failed runs are in the store, with their errors)."""


def build_experiment(config: CampaignConfig, material: str, name: str):
    """The campaign's experiment ``name`` on ``material`` (a name or a record file)."""
    return EXPERIMENTS[name]({**config.experiment_config(name), "material": material})


@dataclass
class Runner:
    """The runs of one campaign invocation: ``task`` names a run, ``simulate`` gets the
    results of many (stored or new), ``table`` writes a stage's CSV."""

    config: CampaignConfig
    out: Path
    store: RunStore
    executor: Executor
    engine_version: str
    material: str
    progress: Callable[[str, int, int], None]
    simulations: int = 0  # simulated by this invocation
    reused: int = 0  # taken from the run store by this invocation
    used: set[str] = field(default_factory=set)  # digests of every run the results rest on
    _planned: dict[str, set[str]] = field(default_factory=dict)
    _experiments: dict[str, Any] = field(default_factory=dict)

    def experiment(self, name: str):
        """The campaign's configured experiment ``name``, built once."""
        if name not in self._experiments:
            self._experiments[name] = build_experiment(self.config, self.material, name)
        return self._experiments[name]

    def task(self, stage: str, experiment: str, params: ContactParameters, key,
             seed_stage: str | None = None, config: dict[str, Any] | None = None) -> Task:
        """A task with a seed fixed by the campaign seed, the stage (or ``seed_stage``) and
        ``key``, so a resumed campaign asks for the very same runs; ``config``: settings
        of the experiment changed for this run."""
        entropy = [self.config.seed, *(ord(ch) for ch in (seed_stage or stage)),
                   *(hash_key(k) for k in key)]
        seed = int(np.random.SeedSequence(entropy).generate_state(1)[0])
        exp = self.experiment(experiment)
        if config:
            exp = EXPERIMENTS[experiment]({**exp.config.model_dump(), **config})
        used = exp.parameters(params)  # the digest is of what the run will use
        return Task(stage, experiment, exp.config.model_dump(), used.model_dump(), seed,
                    exp.digest(used, seed))

    def simulate(self, stage: str, tasks: list[Task], shown: tuple[int, int] | None = None
                 ) -> list[dict[str, Any]]:
        """Results of ``tasks`` in order: stored ones reused, the rest simulated. ``shown``:
        (runs before these, the stage's total) for a stage run in batches' progress."""
        planned = self._planned.setdefault(stage, set())  # a stage run in batches adds up
        planned.update(t.digest for t in tasks)
        self.used.update(t.digest for t in tasks)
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

    def table(self, name: str, header: list[str], rows) -> None:
        """OUT/tables/``name``: a stage's CSV, floats to 6 significant digits."""
        with open(self.out / "tables" / name, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(header)
            for row in rows:
                w.writerow([f"{v:.6g}" if isinstance(v, float | np.floating) else v
                            for v in row])


def hash_key(k) -> int:
    """A stable small integer for a seed key part (strings by their characters)."""
    if isinstance(k, int | np.integer):
        return int(k)
    return sum((i + 1) * ord(ch) for i, ch in enumerate(str(k)))
