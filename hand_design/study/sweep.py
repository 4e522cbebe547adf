"""Evaluate many chain designs: cache look-up, then an executor; each result is cached as it arrives (resumable)."""

from __future__ import annotations

import logging
import os
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from tqdm import tqdm

from ..metrics import ChainMetrics
from .cache import DesignCache
from .executors import SCHEDULER_TIMEOUT, WorkerPool, check_executor, run_jobs, worker_count
from .jobs import DesignJob

log = logging.getLogger("hand_design.study")


@dataclass
class SweepStats:
    """What a sweep did: designs computed, taken from the cache, and corrupt entries replaced."""

    computed: int = 0
    cached: int = 0
    corrupt: int = 0
    seconds: float = 0.0


class Progress:
    """A tqdm bar on a TTY (unless quiet), one log line per stage otherwise."""

    def __init__(self, total: int, desc: str, *, quiet: bool = False, unit: str = "design") -> None:
        self.desc, self.quiet = desc, quiet
        self._bar = None
        if not quiet and sys.stderr.isatty():
            self._bar = tqdm(total=total, desc=desc, unit=unit, leave=False, file=sys.stderr)
        self._t0 = time.perf_counter()

    def update(self, n: int = 1) -> None:
        """Advance the bar."""
        if self._bar is not None:
            self._bar.update(n)

    def close(self, message: str) -> None:
        """Close the bar and log the stage's summary line (none when ``message`` is empty)."""
        if self._bar is not None:
            self._bar.close()
        if not self.quiet and message:
            log.info("%s: %s in %.1f s", self.desc, message, time.perf_counter() - self._t0)


def sweep(
    jobs: Sequence[DesignJob],
    *,
    cache: DesignCache,
    executor: str | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    dask_processes: bool = True,
    scheduler_timeout: float = SCHEDULER_TIMEOUT,
    quiet: bool = False,
    desc: str = "designs",
    on_result: Callable[[int, tuple[ChainMetrics, ...]], None] | None = None,
    calibrate: bool = True,
    pool: WorkerPool | None = None,
) -> tuple[list[tuple[ChainMetrics, ...]], SweepStats]:
    """Evaluate every job, from the cache where it can: each job's metrics (in job order) and the sweep's stats.

    ``cache`` may be ``DesignCache(None)``; ``executor`` is ``serial``, ``processes`` or ``dask`` (default:
    :func:`.executors.default_executor`); ``workers`` (default: one per core) also sizes dask's local cluster, which
    ``scheduler`` (``tcp://HOST:PORT``, waited for ``scheduler_timeout`` s) replaces and whose workers are processes
    unless ``dask_processes`` is False; ``pool`` (:func:`.executors.worker_pool`) serves ``processes`` instead of a
    new pool. ``desc`` labels the progress; ``on_result(job index, metrics)`` is called as each design completes;
    ``calibrate`` logs the estimated remaining time once the first results are in.
    """
    executor = check_executor(executor, workers)
    t0 = time.perf_counter()
    stats = SweepStats()
    corrupt0 = cache.corrupt
    urdf_dir = None if cache.urdf_dir is None else str(cache.urdf_dir)
    progress = Progress(len(jobs), desc, quiet=quiet)
    results, todo = _from_cache(jobs, cache, urdf_dir, stats, progress)
    local = executor == "processes" or (executor == "dask" and scheduler is None)
    if local and len(todo) > 1:
        workers = worker_count(workers, len(todo))
    estimate = _Estimate(len(todo), executor, workers) if calibrate and not quiet and len(todo) > 4 else None
    if not quiet:
        thumbs = sum(1 for j in jobs if j.kind == "thumb")
        n = (thumbs, len(jobs) - thumbs, len(jobs) - len(todo), len(todo))
        log.info("%s: %d thumb and %d finger designs, %d in the cache, %d to compute", desc, *n)

    def done(i: int, key: str, metrics: tuple[ChainMetrics, ...], urdf: str | None = None) -> None:
        if urdf is not None and urdf_dir is not None:
            jobs[i].store_urdf(urdf, urdf_dir)
        cache.store(key, metrics)
        results[i] = metrics
        stats.computed += 1
        progress.update()
        if estimate is not None:
            estimate.update()
        if on_result is not None:
            on_result(i, metrics)

    try:
        run_jobs(
            executor,
            jobs,
            todo,
            urdf_dir,
            done,
            workers=workers,
            scheduler=scheduler,
            dask_processes=dask_processes,
            scheduler_timeout=scheduler_timeout,
            pool=pool,
        )
    finally:
        stats.corrupt = cache.corrupt - corrupt0
        stats.seconds = time.perf_counter() - t0
        progress.close(f"{stats.computed} computed, {stats.cached} from cache, {stats.corrupt} corrupt replaced")
    return [r for r in results if r is not None], stats


def _from_cache(
    jobs: Sequence[DesignJob], cache: DesignCache, urdf_dir: str | None, stats: SweepStats, progress: Progress
) -> tuple[list[tuple[ChainMetrics, ...] | None], list[int]]:
    """The cached metrics of each job (None where there are none) and the indices of the jobs to compute."""
    results: list[tuple[ChainMetrics, ...] | None] = [None] * len(jobs)
    todo: list[int] = []
    for i, job in enumerate(jobs):
        hit = None
        if cache.directory is not None:  # a design whose URDF was never generated has no entry yet
            urdf = job.urdf(urdf_dir, generate=False)
            hit = None if urdf is None else cache.load(job.cache_key(urdf))
        if hit is not None:
            results[i] = hit
            stats.cached += 1
            progress.update()
        else:
            todo.append(i)
    return results, todo


class _Estimate:
    """Logs the remaining time once, after ``2 x workers`` results (at least 4), from the intervals since the first."""

    def __init__(self, total: int, executor: str, workers: int | None) -> None:
        self.total, self.executor = total, executor
        self.parallel = 1 if executor == "serial" else (workers or os.cpu_count() or 1)
        self.after = max(4, 2 * self.parallel)
        self.times: list[float] = []

    def update(self) -> None:
        self.times.append(time.perf_counter())
        n = len(self.times)
        if n == self.after:
            rest, per = self.total - n, (self.times[-1] - self.times[0]) / (n - 1)
            plural = "" if self.parallel == 1 else "s"
            what = f"{self.executor}, {self.parallel} worker{plural}"
            log.info(
                "%d of %d designs in; estimated %.0f s for the other %d (%s)", n, self.total, per * rest, rest, what
            )
