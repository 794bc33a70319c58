"""Evaluate a population's fitness here, across local processes, or on a Dask cluster.

Every evaluator maps ``(problem, X) -> FitnessBatch`` and splits ``X`` into contiguous
chunks, one batched rollout each. A rollout's result does not depend on which chunk it is
in, so the same seed gives the same tuning history whatever the number of workers or the
backend (tested).

A worker that dies in the middle of a generation costs only its chunk: the local pool is
rebuilt and the lost chunks are run again; Dask's scheduler reschedules the tasks of a lost
worker by itself.
"""

from __future__ import annotations

import math
import time
from concurrent.futures import Executor, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Protocol

import numpy as np

from .._optional import require
from ..exceptions import CoopidError, InvalidArgument
from .fitness import FitnessBatch, FitnessProblem

__all__ = ["Evaluator", "SerialEvaluator", "ProcessEvaluator", "ExecutorEvaluator", "connect_dask",
           "make_evaluator"]


class Evaluator(Protocol):
    """Evaluates a population's fitness: the interface of every evaluator here."""

    def __call__(self, problem: FitnessProblem, X: np.ndarray) -> FitnessBatch:
        """The fitness of each row of ``X`` (popsize, dim) under ``problem``."""
        ...

    def close(self) -> None:
        """Release workers and connections (an evaluator may not be used afterwards)."""
        ...


def _evaluate_chunk(problem: FitnessProblem, X: np.ndarray) -> FitnessBatch:
    return problem(X)


def _merge(parts: list[FitnessBatch]) -> FitnessBatch:
    return FitnessBatch(np.concatenate([p.values for p in parts]),
                        tuple(r for p in parts for r in p.reasons),
                        sum(p.rollout_time for p in parts))


def _chunks(n: int, k: int) -> list[np.ndarray]:
    return [c for c in np.array_split(np.arange(n), max(1, min(k, n))) if len(c)]


class SerialEvaluator:
    """Evaluate the whole population as one batch in this process."""

    workers = 1

    def __call__(self, problem: FitnessProblem, X: np.ndarray) -> FitnessBatch:
        """The fitness of each row of ``X``, computed here."""
        return problem(X)

    def close(self) -> None:
        """Nothing to release."""


class ProcessEvaluator:
    """Spread the population across ``workers`` local processes.

    A worker that dies (killed, out of memory) breaks the pool; the pool is rebuilt and
    the chunks that did not come back are run again, at most ``retries`` times.
    """

    def __init__(self, workers: int, retries: int = 3) -> None:
        if not (isinstance(workers, int) and workers >= 1):
            raise InvalidArgument("workers", workers, "an integer >= 1")
        self.workers, self.retries = workers, retries
        self.restarts = 0
        self._pool: ProcessPoolExecutor | None = None

    def _executor(self) -> ProcessPoolExecutor:
        if self._pool is None:
            self._pool = ProcessPoolExecutor(max_workers=self.workers)
        return self._pool

    def __call__(self, problem: FitnessProblem, X: np.ndarray) -> FitnessBatch:
        """The fitness of each row of ``X``, one chunk per worker; lost chunks are rerun.

        Raises:
            CoopidError: The workers kept dying after ``retries`` restarts.
        """
        chunks = _chunks(len(X), self.workers)
        results: dict[int, FitnessBatch] = {}
        for _attempt in range(self.retries + 1):
            pool = self._executor()
            futures = {i: pool.submit(_evaluate_chunk, problem, X[c]) for i, c in enumerate(chunks)
                       if i not in results}
            broken = False
            for i, fut in futures.items():
                try:
                    results[i] = fut.result()
                except BrokenProcessPool:
                    broken = True
            if not broken:
                return _merge([results[i] for i in range(len(chunks))])
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = None
            self.restarts += 1
        raise CoopidError(f"worker processes kept dying ({self.restarts} restarts); giving up")

    def close(self) -> None:
        """Shut the worker processes down."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


class ExecutorEvaluator:
    """Evaluate chunks on any ``concurrent.futures``-style executor with ``submit``.

    A ``dask.distributed.Client`` is one.

    Args:
        executor: Object with ``submit(fn, *args) -> future`` whose futures have ``result()``.
        workers: Number of chunks per population; the executor's worker count when known.
    """

    def __init__(self, executor: Executor | Any, workers: int | None = None, owns: bool = False) -> None:
        if not callable(getattr(executor, "submit", None)):
            raise InvalidArgument("executor", executor, "an object with a submit(fn, *args) method")
        self.executor, self.owns = executor, owns
        if workers is None:
            info = getattr(executor, "scheduler_info", None)
            # n_workers=-1: all of them (distributed 2025.4 to 2026.6 list five unless asked; older ones ignore it)
            workers = len(info(n_workers=-1).get("workers", {})) if callable(info) else 1
        self.workers = max(1, int(workers))

    def __call__(self, problem: FitnessProblem, X: np.ndarray) -> FitnessBatch:
        """The fitness of each row of ``X``, one chunk per worker of the executor."""
        chunks = _chunks(len(X), self.workers)
        futures = [self.executor.submit(_evaluate_chunk, problem, X[c]) for c in chunks]
        return _merge([f.result() for f in futures])

    def close(self) -> None:
        """Close the executor if this evaluator created it."""
        if self.owns:
            self.executor.close()


def connect_dask(address: str, timeout: float = 5.0):
    """Connect to a Dask ``distributed`` scheduler, failing clearly within ``timeout`` seconds.

    Raises:
        MissingDependency: Dask's ``distributed`` is not installed.
        CoopidError: The scheduler does not answer.
    """
    Client = require("distributed", "the Dask backend", "pip install 'coopid[dask]'").Client
    start = time.monotonic()
    try:
        return Client(address, timeout=f"{timeout}s", set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        raise CoopidError(f"cannot reach the Dask scheduler at {address!r} within "
                          f"{math.ceil(time.monotonic() - start)} s: {exc}") from None


def make_evaluator(workers: int = 1, scheduler: str | None = None, executor: Any = None) -> Evaluator:
    """The evaluator for ``workers`` local processes, a Dask scheduler address, or an executor."""
    if executor is not None:
        return ExecutorEvaluator(executor)
    if scheduler is not None:
        return ExecutorEvaluator(connect_dask(scheduler), owns=True)
    if not (isinstance(workers, int) and workers >= 1):
        raise InvalidArgument("workers", workers, "an integer >= 1")
    return SerialEvaluator() if workers == 1 else ProcessEvaluator(workers)
