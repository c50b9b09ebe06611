"""Executors: where a population's evaluation runs — local worker processes or a Dask cluster.

Every worker is a warm template (``tuning.template.warm_template`` ran in it once), so the SITL
pairs it forks start in milliseconds. A population is cut into tasks the same way on every
executor — one candidate per task for ``sitl``, ``workers`` equal chunks for ``batch`` — and
the results are put back in candidate order, so for a given seed the local executor and a Dask
cluster with the same number of workers give the same tuning result.

* ``LocalExecutor(workers)``: a ``ProcessPoolExecutor`` of spawned workers (default: one per
  core). With one worker everything runs in this process.
* ``DaskExecutor(scheduler=...)`` connects to a running cluster; ``DaskExecutor(local_workers=N)``
  starts a ``LocalCluster`` of N single-threaded worker processes. ``WarmTemplatePlugin`` warms
  each worker as it joins. Workers must have quadsitl installed and see the airframe file.
"""

from __future__ import annotations

import contextlib
import copy
import math
import multiprocessing
import os
import signal
import threading
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from link.process import exit_unless_stopped_within
from tuning.search.evaluators import Evaluation, evaluate
from tuning.search.problem import TuningProblem

# the longest a stop signal may take to end a process evaluating on a worker pool
STOP_GRACE_S = 20.0


@contextlib.contextmanager
def _signals_deferred():
    """Hold SIGINT and SIGTERM until the block ends (main thread only), then deliver them.

    ``ProcessPoolExecutor.submit`` holds the pool's shutdown lock; a KeyboardInterrupt raised
    inside it leaves the lock taken and the ``shutdown`` of the clean stop then waits for it
    for ever (seen: ``quadsitl tune`` hanging after Ctrl-C under load). The signals are
    recorded meanwhile and raised again when the submits are done, outside the lock. (Not a
    signal mask: worker processes started by a submit would inherit it.) Should a submit
    itself never return, the process ends ``STOP_GRACE_S`` after the signal."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pending = []
    held = (signal.SIGINT, signal.SIGTERM)

    def hold(number: int, _frame) -> None:
        pending.append(number)
        exit_unless_stopped_within(STOP_GRACE_S, f"quadsitl: not stopped within {STOP_GRACE_S:g} s "
                                   f"of the stop signal; exiting (the last checkpoint is kept)")

    previous = {signum: signal.signal(signum, hold) for signum in held}
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, signal.SIG_DFL if handler is None else handler)
        for signum in pending:
            signal.raise_signal(signum)


def _warm_worker() -> None:
    from link.process import die_with_parent
    from tuning.flights.template import warm_template
    die_with_parent()
    warm_template()


def split_population(candidates: np.ndarray, evaluator: str, workers: int) -> list[np.ndarray]:
    """Tasks of a population: single candidates for ``sitl``, ``workers`` chunks for ``batch``."""
    if evaluator == "sitl":
        return [candidates[i:i + 1] for i in range(candidates.shape[0])]
    size = math.ceil(candidates.shape[0] / max(1, workers))
    return [candidates[i:i + size] for i in range(0, candidates.shape[0], size)]


class LocalExecutor:
    """Evaluate on ``workers`` local processes (default: ``os.cpu_count()``)."""

    def __init__(self, workers: int | None = None) -> None:
        self.workers = int(os.cpu_count() or 1) if workers is None else int(workers)
        if self.workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        self.description = f"local, {self.workers} worker{'s' if self.workers > 1 else ''}"
        self._warm = False
        self._pool = None
        if self.workers > 1:
            self._pool = ProcessPoolExecutor(self.workers, multiprocessing.get_context("spawn"),
                                             initializer=_warm_worker)

    def evaluate(self, problem: TuningProblem, candidates: np.ndarray, evaluator: str,
                 timeout_s: float | None = None) -> Evaluation:
        t0 = time.perf_counter()
        tasks = split_population(np.asarray(candidates, dtype=float), evaluator, self.workers)
        if self._pool is None:
            if evaluator == "sitl":
                self._warm_here()
            parts = [evaluate(problem, task, evaluator, timeout_s) for task in tasks]
        else:
            with _signals_deferred():
                futures = [self._pool.submit(evaluate, problem, task, evaluator, timeout_s)
                           for task in tasks]
            parts = [f.result() for f in futures]
        return Evaluation.concatenate(parts, time.perf_counter() - t0)

    def call(self, fn, *args):
        """``fn(*args)`` on a (warm) worker; its result."""
        if self._pool is None:
            self._warm_here()
            return fn(*args)
        with _signals_deferred():
            future = self._pool.submit(fn, *args)
        return future.result()

    def _warm_here(self) -> None:
        if not self._warm:
            from tuning.flights.template import warm_template
            warm_template()
            self._warm = True

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def __enter__(self) -> "LocalExecutor":
        return self

    def __exit__(self, *_exc) -> None:
        self.close()


class DaskExecutor:
    """Evaluate on a Dask cluster: ``scheduler`` address, or a ``LocalCluster`` of ``local_workers``."""

    def __init__(self, scheduler: str | None = None, local_workers: int | None = None) -> None:
        from distributed import Client, LocalCluster

        from tuning.search.dask_plugin import WarmTemplatePlugin
        if (scheduler is None) == (local_workers is None):
            raise ValueError("give exactly one of scheduler (tcp://HOST:PORT) or local_workers")
        self.cluster = None
        if local_workers is not None:
            if local_workers < 1:
                raise ValueError(f"--dask-local must be >= 1, got {local_workers}")
            self.cluster = LocalCluster(n_workers=local_workers, threads_per_worker=1,
                                        processes=True, dashboard_address=None)
            self.client = Client(self.cluster)
        else:
            self.client = Client(scheduler, timeout="10s")
        self.client.register_plugin(WarmTemplatePlugin())
        self.workers = max(1, sum(self.client.nthreads().values()))
        self.only: list[str] | None = None  # the worker addresses tasks go to (None: any)
        where = "LocalCluster" if self.cluster is not None else scheduler
        self.description = f"dask ({where}), {self.workers} worker thread{'s' if self.workers > 1 else ''}"

    def restricted(self, n: int) -> "DaskExecutor":
        """This executor with its tasks sent to the cluster's first ``n`` workers only (for
        throughput against the number of workers on one cluster); it shares the client, so
        closing it closes nothing."""
        view = copy.copy(self)
        view.only = sorted(self.client.nthreads())[:n]
        view.workers = sum(self.client.nthreads()[w] for w in view.only)
        view.description = f"{self.description.split(',')[0]}, {n} of its workers"
        view.close = lambda: None
        return view

    def evaluate(self, problem: TuningProblem, candidates: np.ndarray, evaluator: str,
                 timeout_s: float | None = None) -> Evaluation:
        t0 = time.perf_counter()
        tasks = split_population(np.asarray(candidates, dtype=float), evaluator, self.workers)
        where = {} if self.only is None else {"workers": self.only, "allow_other_workers": False}
        futures = [self.client.submit(evaluate, problem, task, evaluator, timeout_s, pure=False,
                                      **where)
                   for task in tasks]
        parts = self.client.gather(futures)
        return Evaluation.concatenate(parts, time.perf_counter() - t0)

    def call(self, fn, *args):
        """``fn(*args)`` on a (warm) worker; its result."""
        return self.client.submit(fn, *args, pure=False).result()

    def close(self) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()

    def __enter__(self) -> "DaskExecutor":
        return self

    def __exit__(self, *_exc) -> None:
        self.close()
