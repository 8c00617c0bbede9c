"""Repose piles for the benchmarks, kept in a run store so that a long measurement resumes:
``piles(folder, test, params, seeds, workers)`` returns each seed's result and final pile
(positions, radii; none for a test that keeps none), simulating only what
``folder/runs.sqlite`` lacks, as a campaign does.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from demcal.calibration import make_executor
from demcal.calibration.executors import Task
from demcal.calibration.store import RunStore
from demcal.experiments.engines import engine


def piles(folder, test, params, seeds, workers: int = 2, stage: str = "bench"
          ) -> list[tuple[dict, dict[str, np.ndarray]]]:
    """(result, arrays) of ``test`` at ``params`` for each of ``seeds``, in seed order."""
    folder = Path(folder)
    (folder / "arrays").mkdir(parents=True, exist_ok=True)
    store = RunStore(folder / "runs.sqlite")
    used = test.parameters(params)
    tasks = [Task(stage, test.name, test.config.model_dump(), used.model_dump(), int(s),
                  test.digest(used, int(s))) for s in seeds]
    todo = [t for t in tasks if (run := store.get(t.digest)) is None or run.status != "succeeded"]
    if todo:
        version = engine(test.config.engine).version()
        pool = make_executor("processes", workers)
        try:
            for t, (result, wall, error, arrays) in pool.map(todo):
                if arrays:
                    np.savez_compressed(folder / "arrays" / f"{t.digest}.npz", **arrays)
                store.record(t.digest, t.experiment, stage, t.params, t.seed, t.config,
                             version, result, wall, error)
                if error is not None:
                    raise RuntimeError(f"seed {t.seed}: {error}")
        finally:
            pool.close()
    out = []
    for t in tasks:
        path = folder / "arrays" / f"{t.digest}.npz"
        if not path.exists():  # a test that keeps no arrays (a collision)
            out.append((store.get(t.digest).result, {}))
            continue
        with np.load(path) as z:
            out.append((store.get(t.digest).result, {k: z[k] for k in z.files}))
    store.close()
    return out
