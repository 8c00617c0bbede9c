"""Where a campaign's simulations run: ``serial`` (this process), ``processes`` (a pool, one
worker per core by default) or ``dask`` (a ``dask.distributed`` scheduler, or a local
cluster). Workers only simulate and return the result; the coordinating process alone
writes the run store."""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import signal
import sys
import threading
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
        return result.to_json(), result.wall_time_s, None, result.arrays  # compile excluded
    except DemcalError as err:
        return None, time.perf_counter() - t0, f"{type(err).__name__}: {err}", {}
    except Exception as err:  # a worker reports, the campaign decides
        last = traceback.format_exception(err)[-2].strip().splitlines()[0]
        return None, time.perf_counter() - t0, f"{type(err).__name__}: {err} ({last})", {}


def warm_loop(entry: tuple[str, str, int]):
    """``demcal.engine.warm.warm`` of one entry (kind, law, threads), in a worker."""
    from demcal.engine.warm import warm

    return warm(*entry)


class Executor(ABC):
    """Runs tasks and yields (task, outcome) as each finishes."""

    name: str

    @abstractmethod
    def map(self, tasks: Iterable[Task]) -> Iterator[tuple[Task, Outcome]]:
        ...

    @abstractmethod
    def close(self) -> None:
        """Release the workers."""

    def terminate(self) -> None:
        """Stop now: the runs in flight are dropped (an interrupted campaign)."""
        self.close()

    @property
    def slots(self) -> int:
        """How many runs go at once (the bayes method's batch)."""
        return 1

    def warm(self, entries: list[tuple[str, str, int]]) -> Iterator[Any]:
        """Compile the engine's step loops ``entries`` (``demcal.engine.warm.plan``) where
        the runs will run, yielding each as it is ready: here, in this process."""
        for entry in entries:
            yield warm_loop(entry)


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


PR_SET_PDEATHSIG = 1  # linux/prctl.h


def _worker_start(parent: int) -> None:
    """A pool worker's set-up: one engine thread, and an end with its coordinator. Ctrl-C
    reaches the whole process group: the coordinator alone answers it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _single_thread()
    die_with_parent(parent)


def die_with_parent(parent: int) -> None:
    """End this process when process ``parent`` ends, even by ``kill -9``: Linux's
    parent-death signal, and a thread that checks the parent every second (other systems,
    and a parent that died before the signal was armed)."""
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent:
        os._exit(1)

    def watch() -> None:
        while True:
            time.sleep(1.0)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="demcal-parent-watch", daemon=True).start()


class ProcessExecutor(Executor):
    """A pool of worker processes (spawned: no state shared with the coordinator)."""

    name = "processes"

    def __init__(self, workers: int | None = None):
        self.workers = workers or os.cpu_count() or 1
        self._pool = ProcessPoolExecutor(self.workers,
                                         mp_context=multiprocessing.get_context("spawn"),
                                         initializer=_worker_start, initargs=(os.getpid(),))

    @property
    def slots(self) -> int:
        return self.workers

    def map(self, tasks):
        futures = {self._pool.submit(run_task, t): t for t in tasks}
        for f in as_completed(futures):
            yield futures[f], f.result()

    def warm(self, entries):
        """Spread over the workers (numba's cache on disk is theirs to share)."""
        for f in as_completed([self._pool.submit(warm_loop, entry) for entry in entries]):
            yield f.result()

    def close(self) -> None:
        self._pool.shutdown(cancel_futures=True)

    def terminate(self) -> None:
        for process in list(getattr(self._pool, "_processes", {}).values()):
            process.kill()
        self._pool.shutdown(wait=False, cancel_futures=True)


class DaskExecutor(Executor):
    """A ``dask.distributed`` client: of the scheduler at ``address`` or of a local cluster
    of ``workers`` single-threaded worker processes."""

    name = "dask"

    def __init__(self, address: str | None = None, workers: int | None = None,
                 timeout_s: float = 30.0):
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError:
            raise ConfigError("executor = dask: install dask.distributed "
                              "(pip install 'dask[distributed]')") from None
        if address:
            self._cluster = None
            refused = _refused(address)
            if refused:
                raise ConfigError(f"executor.address {address!r}: {refused}; no Dask "
                                  "scheduler listens there (check the host and port)")
            self._client = _connect(Client, address, timeout_s)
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

    @property
    def slots(self) -> int:
        return max(len(self._client.scheduler_info().get("workers", {})), 1)

    def warm(self, entries):
        """Spread over the workers: on a cluster, warm one node of each kind (or share
        numba's cache among the nodes, ``NUMBA_CACHE_DIR``)."""
        from dask.distributed import as_completed as dask_completed

        for f in dask_completed(self._client.map(warm_loop, entries, pure=False)):
            yield f.result()

    def close(self) -> None:
        self._client.close()
        if self._cluster is not None:
            self._cluster.close()


EXECUTORS = ("serial", "processes", "dask")


def _connect(client, address: str, timeout_s: float):
    """A Dask client of the scheduler at ``address`` within ``timeout_s``: its own timeout
    does not cover a peer that takes the connection and never answers, so the client is
    made on a thread that is given up after the timeout (and a grace of 5 s)."""
    made: dict[str, Any] = {}

    def connect() -> None:
        try:
            made["client"] = client(address, timeout=timeout_s)
        except (OSError, TimeoutError, ValueError) as err:
            made["error"] = err

    thread = threading.Thread(target=connect, name="dask-connect", daemon=True)
    thread.start()
    thread.join(timeout_s + 5.0)
    if "client" in made:
        return made["client"]
    why = type(made["error"]).__name__ if "error" in made else "no answer"
    raise ConfigError(f"executor.address {address!r}: no Dask scheduler answered within "
                      f"{timeout_s:g} s ({why}); check the address, or wait longer with "
                      "executor.timeout_s (--dask-timeout-s)")


def _refused(address: str) -> str | None:
    """Why a TCP scheduler address refuses connections at once (nothing listens on the
    port, the host is unknown), or None: Dask's client would retry those until its
    timeout. Anything slower (no answer at all) is left to that timeout."""
    import socket

    from distributed.comm import parse_address, parse_host_port

    try:
        scheme, location = parse_address(address)
        if scheme not in ("tcp", "tls"):
            return None
        host, port = parse_host_port(location)
    except (ValueError, TypeError):
        return None  # Dask says what is wrong with it
    try:
        with socket.create_connection((host, port), timeout=1.0):
            return None
    except ConnectionRefusedError:
        return f"{host}:{port} refused the connection"
    except socket.gaierror as err:
        return f"host {host!r} is unknown ({err.strerror})"
    except OSError:  # a timeout, no route: the client's own timeout decides
        return None


def make_executor(kind: str, workers: int | None = None, address: str | None = None,
                  timeout_s: float = 30.0) -> Executor:
    if kind not in EXECUTORS:
        raise ConfigError(f"executor {kind!r}: allowed {', '.join(EXECUTORS)}")
    if kind == "serial":
        return SerialExecutor()
    if kind == "processes":
        return ProcessExecutor(workers)
    return DaskExecutor(address, workers, timeout_s)
