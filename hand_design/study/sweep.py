"""Evaluate many chain designs: cache look-up, executors, progress.

A *job* is one chain design: a thumb design (one chain) or a finger design (its
four fingers share the lengths). Workers receive only the job (lengths, hand
parameters and settings) and return the chain metrics, whose voxel sets are
compact int64 key arrays. The parent stores each result in the cache as soon
as it arrives, so an interrupted sweep resumes where it stopped.
"""

from __future__ import annotations

import logging
import os
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

from .. import __version__
from ..exceptions import ExecutorError, InvalidParameterError, UnknownChoiceError
from ..metrics import ChainMetrics, MetricSettings, evaluate_chain
from ..model import HandModel
from ..params import FINGER_NAMES, HandParameters
from ..urdf import cached_urdf
from .cache import DesignCache, content_key

log = logging.getLogger("hand_design.study")

#: Executors of the design sweep.
EXECUTORS: tuple[str, ...] = ("serial", "processes")


def default_executor() -> str:
    """``processes`` when more than one core is available, else ``serial``."""
    return "processes" if (os.cpu_count() or 1) > 1 else "serial"


@dataclass(frozen=True)
class DesignJob:
    """One chain design to evaluate.

    Attributes:
        kind: ``"thumb"`` or ``"finger"``.
        lengths: The design's three lengths.
        hand: The hand's other parameters (its lengths of the other kind are kept).
        settings: Metric settings.

    """

    kind: str
    lengths: tuple[float, ...]
    hand: HandParameters
    settings: MetricSettings

    @property
    def chains(self) -> tuple[str, ...]:
        """The chains evaluated for this design."""
        return ("thumb",) if self.kind == "thumb" else FINGER_NAMES

    def params(self) -> HandParameters:
        """Hand parameters with this design's lengths."""
        if self.kind == "thumb":
            return self.hand.with_lengths(thumb=self.lengths)
        return self.hand.with_lengths(finger=self.lengths)

    def urdf(self, urdf_dir: str | None, *, generate: bool = True) -> str | None:
        """The URDF of this job's chains only (thumb, or the four fingers), cached in ``urdf_dir``."""
        thumb = self.kind == "thumb"
        return cached_urdf(self.params(), urdf_dir, generate=generate, thumb=thumb, fingers=not thumb)

    def cache_key(self, urdf: str) -> str:
        """Content hash of everything the result depends on."""
        s = self.settings
        return content_key(
            {
                "package": __version__,
                "urdf": content_key({"text": urdf}),
                "chains": list(self.chains),
                "flexion": [list(self.hand.thumb_flexion), list(self.hand.finger_flexion)],
                "metric_settings": {k: repr(v) for k, v in asdict(s).items() if k != "max_configurations"},
            }
        )


def evaluate_job(job: DesignJob, urdf_dir: str | None = None) -> tuple[str, tuple[ChainMetrics, ...]]:
    """Evaluate a job; return its cache key and its chains' metrics."""
    params = job.params()
    urdf = job.urdf(urdf_dir)
    assert urdf is not None
    hand = HandModel.from_parameters(params, urdf=urdf, chains=job.chains)
    metrics = tuple(evaluate_chain(hand, c, job.settings, lengths=job.lengths) for c in job.chains)
    return job.cache_key(urdf), metrics


@dataclass
class SweepStats:
    """What a sweep did: designs computed, taken from the cache, and corrupt entries replaced."""

    computed: int = 0
    cached: int = 0
    corrupt: int = 0
    seconds: float = 0.0
    per_kind: dict[str, int] = field(default_factory=dict)


class Progress:
    """A tqdm bar on a TTY (unless quiet), one log line per stage otherwise."""

    def __init__(self, total: int, desc: str, *, quiet: bool = False, unit: str = "design") -> None:
        self.desc, self.total, self.quiet = desc, total, quiet
        self._bar = None
        if not quiet and sys.stderr.isatty():
            from tqdm import tqdm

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
    quiet: bool = False,
    desc: str = "designs",
    on_result: Callable[[int, tuple[ChainMetrics, ...]], None] | None = None,
) -> tuple[list[tuple[ChainMetrics, ...]], SweepStats]:
    """Evaluate every job, using the cache.

    Args:
        jobs: The designs.
        cache: The cache (``DesignCache(None)`` for none).
        executor: ``serial`` or ``processes`` (default: :func:`default_executor`).
        workers: Worker processes (default: the number of cores).
        quiet: No progress bar or log lines.
        desc: Progress label.
        on_result: Called with (job index, metrics) as each design completes.

    Returns:
        The metrics of each job, in job order, and the sweep's statistics.

    """
    executor = default_executor() if executor is None else executor
    if executor not in EXECUTORS:
        raise UnknownChoiceError("executor", executor, EXECUTORS)
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise InvalidParameterError(f"workers {workers!r} must be a whole number >= 1")
    t0 = time.perf_counter()
    stats = SweepStats()
    corrupt0 = cache.corrupt
    urdf_dir = None if cache.urdf_dir is None else str(cache.urdf_dir)
    results: list[tuple[ChainMetrics, ...] | None] = [None] * len(jobs)
    todo: list[int] = []
    progress = Progress(len(jobs), desc, quiet=quiet)
    for i, job in enumerate(jobs):
        hit = None
        if cache.directory is not None:
            # A design whose URDF was never generated cannot have an entry yet.
            urdf = job.urdf(urdf_dir, generate=False)
            hit = None if urdf is None else cache.load(job.cache_key(urdf))
        if hit is not None:
            results[i] = hit
            stats.cached += 1
            progress.update()
        else:
            todo.append(i)

    def done(i: int, key: str, metrics: tuple[ChainMetrics, ...]) -> None:
        cache.store(key, metrics)
        results[i] = metrics
        stats.computed += 1
        stats.per_kind[jobs[i].kind] = stats.per_kind.get(jobs[i].kind, 0) + 1
        progress.update()
        if on_result is not None:
            on_result(i, metrics)

    try:
        if executor == "serial" or len(todo) <= 1:
            for i in todo:
                done(i, *evaluate_job(jobs[i], urdf_dir))
        else:
            _run_pool(jobs, todo, urdf_dir, workers, done)
    finally:
        stats.corrupt = cache.corrupt - corrupt0
        stats.seconds = time.perf_counter() - t0
        progress.close(f"{stats.computed} computed, {stats.cached} from cache, {stats.corrupt} corrupt replaced")
    return [r for r in results if r is not None], stats


_THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def _run_pool(
    jobs: Sequence[DesignJob],
    todo: Iterable[int],
    urdf_dir: str | None,
    workers: int | None,
    done: Callable[[int, str, tuple[ChainMetrics, ...]], None],
) -> None:
    import concurrent.futures as cf
    import multiprocessing as mp

    ctx = mp.get_context("forkserver" if sys.platform.startswith("linux") else "spawn")
    n = workers or os.cpu_count() or 1
    # One BLAS thread per worker: the workers already use every core.
    saved = {k: os.environ.get(k) for k in _THREAD_VARS}
    os.environ.update({k: "1" for k in _THREAD_VARS})
    try:
        pool = cf.ProcessPoolExecutor(max_workers=n, mp_context=ctx)
        try:
            pool.submit(int, 0).result()  # start the workers while the variables are set
        except cf.process.BrokenProcessPool as exc:
            pool.shutdown(wait=False, cancel_futures=True)
            raise ExecutorError(
                "worker processes failed to start; a script that runs a sweep with the 'processes' executor "
                "must do so under `if __name__ == \"__main__\":` (or use executor='serial')"
            ) from exc
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    try:
        futures = {pool.submit(evaluate_job, jobs[i], urdf_dir): i for i in todo}
        for fut in cf.as_completed(futures):
            done(futures[fut], *fut.result())
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    else:
        pool.shutdown(wait=True)


def cache_root(output: str | os.PathLike[str], cache_dir: str | os.PathLike[str] | None, enabled: bool) -> DesignCache:
    """The study's cache: ``cache_dir`` or ``<output>/cache`` (None when disabled)."""
    if not enabled:
        return DesignCache(None)
    return DesignCache(Path(cache_dir) if cache_dir is not None else Path(output) / "cache")
