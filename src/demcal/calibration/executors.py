"""Where a campaign's simulations run: ``serial`` (this process), ``processes`` (a pool, one
worker per core by default) or ``dask`` (a ``dask.distributed`` scheduler, or a local
cluster). Workers only simulate and return the result; the coordinating process alone
writes the run store."""

from __future__ import annotations

import multiprocessing
import os
import time
import traceback
from abc import ABC, abstractmethod
from collections.abc import Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from typing import Any

import numpy as np

from demcal.errors import ConfigError, DemcalError


@dataclass(frozen=True)
class Task:
    """One simulation: an experiment (by name) with its config, parameters and seed."""

    stage: str
    experiment: str
    config: dict[str, Any]
    params: dict[str, float]
    seed: int
    digest: str


# (result, wall s, error text, the result's arrays: e.g. the final pile of a repose test)
Outcome = tuple[dict[str, Any] | None, float, str | None, dict[str, np.ndarray]]


def run_task(task: Task) -> Outcome:
    """Simulate one task; any failure comes back as text, never as an exception."""
    from demcal.experiments import EXPERIMENTS, ContactParameters

    t0 = time.perf_counter()
    try:
        experiment = EXPERIMENTS[task.experiment](task.config)
        result = experiment.run(ContactParameters(**task.params), task.seed)
        return result.to_json(), time.perf_counter() - t0, None, result.arrays
    except DemcalError as err:
        return None, time.perf_counter() - t0, f"{type(err).__name__}: {err}", {}
    except Exception as err:  # a worker reports, the campaign decides
        last = traceback.format_exception(err)[-2].strip().splitlines()[0]
        return None, time.perf_counter() - t0, f"{type(err).__name__}: {err} ({last})", {}


class Executor(ABC):
    """Runs tasks and yields (task, outcome) as each finishes."""

    name: str

    @abstractmethod
    def map(self, tasks: Iterable[Task]) -> Iterator[tuple[Task, Outcome]]:
        ...

    @abstractmethod
    def close(self) -> None:
        """Release the workers."""


class SerialExecutor(Executor):
    name = "serial"

    def map(self, tasks):
        for task in tasks:
            yield task, run_task(task)

    def close(self) -> None:
        """Nothing to release."""


def _single_thread() -> None:
    # one simulation per core: the engine's own threads would only compete
    import numba

    numba.set_num_threads(1)


class ProcessExecutor(Executor):
    """A pool of worker processes (spawned: no state shared with the coordinator)."""

    name = "processes"

    def __init__(self, workers: int | None = None):
        self.workers = workers or os.cpu_count() or 1
        self._pool = ProcessPoolExecutor(self.workers,
                                         mp_context=multiprocessing.get_context("spawn"),
                                         initializer=_single_thread)

    def map(self, tasks):
        futures = {self._pool.submit(run_task, t): t for t in tasks}
        for f in as_completed(futures):
            yield futures[f], f.result()

    def close(self) -> None:
        self._pool.shutdown(cancel_futures=True)


class DaskExecutor(Executor):
    """A ``dask.distributed`` client: of the scheduler at ``address`` or of a local cluster
    of ``workers`` single-threaded worker processes."""

    name = "dask"

    def __init__(self, address: str | None = None, workers: int | None = None):
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError:
            raise ConfigError("executor = dask: install dask.distributed "
                              "(pip install 'dask[distributed]')") from None
        if address:
            self._cluster = None
            self._client = Client(address)
        else:
            self._cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1,
                                         threads_per_worker=1, processes=True,
                                         dashboard_address=None)
            self._client = Client(self._cluster)
        self._client.run(_single_thread)

    def map(self, tasks):
        from dask.distributed import as_completed as dask_completed

        tasks = list(tasks)
        futures = self._client.map(run_task, tasks, pure=False)
        by_key = {f.key: t for f, t in zip(futures, tasks, strict=True)}
        for f in dask_completed(futures):
            yield by_key[f.key], f.result()

    def close(self) -> None:
        self._client.close()
        if self._cluster is not None:
            self._cluster.close()


def make_executor(kind: str, workers: int | None = None, address: str | None = None
                  ) -> Executor:
    if kind == "serial":
        return SerialExecutor()
    if kind == "processes":
        return ProcessExecutor(workers)
    if kind == "dask":
        return DaskExecutor(address, workers)
    raise ConfigError(f"executor {kind!r}: allowed serial, processes, dask")
