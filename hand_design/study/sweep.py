"""Evaluate many chain designs: cache look-up, executors, progress.

A *job* is one chain design: a thumb design (one chain) or a finger design (its
four fingers share the lengths). Workers receive only the job (lengths, hand
parameters and settings) and return the chain metrics, whose voxel sets are
compact int64 key arrays. The parent stores each result in the cache as soon
as it arrives, so an interrupted sweep resumes where it stopped.
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing as mp
import os
import select
import signal
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import asdict, dataclass, field
from multiprocessing.connection import Connection, wait
from typing import TYPE_CHECKING

from tqdm import tqdm

from .. import __version__
from ..exceptions import ExecutorError, InvalidParameterError, UnknownNameError
from ..hand_parameters import HandParameters
from ..metrics import ChainMetrics, MetricSettings, evaluate_chain
from ..model import HandModel
from ..params import FINGER_NAMES
from ..urdf import cached_urdf, store_cached_urdf
from .cache import DesignCache, content_key

if TYPE_CHECKING:
    from multiprocessing.context import ForkServerContext, SpawnContext
    from multiprocessing.process import BaseProcess

log = logging.getLogger("hand_design.study")

#: Executors of the design sweep.
EXECUTORS: tuple[str, ...] = ("serial", "processes", "dask")
#: Seconds to wait for a dask scheduler before giving up.
SCHEDULER_TIMEOUT = 10.0
#: A sweep starts at most this many worker processes per core (more only add memory and start-up time).
WORKERS_PER_CORE = 4
#: Seconds an interrupted pool's workers get to exit after SIGTERM before they are killed.
STOP_TIMEOUT = 0.5


def default_executor() -> str:
    """``processes`` when more than one core is available, else ``serial``."""
    return "processes" if (os.cpu_count() or 1) > 1 else "serial"


def worker_count(requested: int | None, designs: int) -> int:
    """How many workers a sweep of ``designs`` designs starts.

    Args:
        requested: The workers asked for (None: one per core).
        designs: The designs to compute.

    Returns:
        ``requested`` bounded by ``designs`` and by :data:`WORKERS_PER_CORE` times
        the cores (a warning is logged when that bound applies); at least 1.

    """
    cores = os.cpu_count() or 1
    n = cores if requested is None else requested
    limit = WORKERS_PER_CORE * cores
    if n > limit:
        log.warning("%d workers requested; starting at most %d (%d per core)", n, limit, WORKERS_PER_CORE)
        n = limit
    return max(1, min(n, designs))


#: Kinds of a :class:`DesignJob`: the thumb, the four fingers together, or one finger.
JOB_KINDS: tuple[str, ...] = ("thumb", "finger", *FINGER_NAMES)


@dataclass(frozen=True)
class DesignJob:
    """One chain design to evaluate.

    Attributes:
        kind: ``"thumb"``, ``"finger"`` (the four fingers, sharing ``lengths``), or a
            finger name (``"index"``, ...: that finger alone, whose parameters ``hand``
            holds already; see :meth:`for_finger`).
        lengths: The design's three lengths (for one finger, ``hand.lengths_of(kind)``).
        hand: The hand's other parameters (its lengths of the other kind are kept).
        settings: Metric settings.

    Raises:
        UnknownNameError: ``kind`` is none of those.
        InvalidParameterError: A one-finger job's ``lengths`` are not its hand's lengths of that finger.

    """

    kind: str
    lengths: tuple[float, ...]
    hand: HandParameters
    settings: MetricSettings

    def __post_init__(self) -> None:
        if self.kind not in JOB_KINDS:
            raise UnknownNameError("design kind", self.kind, JOB_KINDS)
        if self.kind in FINGER_NAMES and tuple(self.lengths) != self.hand.lengths_of(self.kind):
            raise InvalidParameterError(
                f"a {self.kind} design's lengths {tuple(self.lengths)} must be its hand's "
                f"{self.hand.lengths_of(self.kind)} (DesignJob.for_finger builds them)",
                name=self.kind,
                value=tuple(self.lengths),
            )

    @classmethod
    def for_finger(cls, finger: str, hand: HandParameters, settings: MetricSettings) -> DesignJob:
        """The job of finger ``finger`` alone, with the parameters ``hand`` gives it."""
        return cls(finger, hand.lengths_of(finger), hand, settings)

    @property
    def chains(self) -> tuple[str, ...]:
        """The chains evaluated for this design."""
        if self.kind == "finger":
            return FINGER_NAMES
        return (self.kind,)

    def params(self) -> HandParameters:
        """Hand parameters with this design's lengths (a one-finger job's hand as it is)."""
        if self.kind == "thumb":
            return self.hand.with_lengths(thumb=self.lengths)
        if self.kind == "finger":
            return self.hand.with_lengths(finger=self.lengths)
        return self.hand

    def urdf_chains(self) -> tuple[bool, bool | tuple[str, ...]]:
        """The ``thumb`` and ``fingers`` arguments of this job's URDF (:func:`~hand_design.urdf.generate_urdf`)."""
        if self.kind == "thumb":
            return True, False
        if self.kind == "finger":
            return False, True
        return False, (self.kind,)

    def urdf(self, urdf_dir: str | None, *, generate: bool = True) -> str | None:
        """The URDF of this job's chains only (thumb, four fingers or one), kinematics only, cached in ``urdf_dir``."""
        thumb, fingers = self.urdf_chains()
        return cached_urdf(self.params(), urdf_dir, generate=generate, thumb=thumb, fingers=fingers, visuals=False)

    def cache_key(self, urdf: str) -> str:
        """Content hash of everything the result depends on."""
        s = self.settings
        return content_key(
            {
                "package": __version__,
                "urdf": content_key({"text": urdf}),
                "chains": list(self.chains),
                "flexion": [list(self.hand.thumb_flexion), list(self.hand.finger_flexion)],
                # the opposition angle changes no chain metric (only the pair terms): it is not part of the key
                "metric_settings": {
                    k: repr(v) for k, v in asdict(s).items() if k not in ("max_configurations", "opposition")
                },
            }
        )


def evaluate_job(job: DesignJob, urdf_dir: str | None = None) -> tuple[str, tuple[ChainMetrics, ...], str | None]:
    """Evaluate a job.

    Args:
        job: The design.
        urdf_dir: The URDF cache shared with the caller; None on a remote worker.

    Returns:
        The cache key, the chains' metrics, and the URDF text when ``urdf_dir`` is
        None (so the caller can cache it), else None.

    """
    if not isinstance(job, DesignJob):  # a whole design of a template space (study.optimise_template.TemplateJob)
        return job.evaluate(urdf_dir)
    params = job.params()
    urdf = job.urdf(urdf_dir)
    assert urdf is not None
    hand = HandModel.from_parameters(params, urdf=urdf, chains=job.chains)
    sampling = job.settings.sampling
    metrics = tuple(evaluate_chain(hand, c, sampling, lengths=job.lengths) for c in job.chains)
    return job.cache_key(urdf), metrics, (urdf if urdf_dir is None else None)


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
    """Evaluate every job, using the cache.

    Args:
        jobs: The designs.
        cache: The cache (``DesignCache(None)`` for none).
        executor: ``serial``, ``processes`` or ``dask`` (default: :func:`default_executor`).
        workers: Worker processes (default: the number of cores; for dask, of the local cluster); at
            most one per design to compute and :data:`WORKERS_PER_CORE` per core (see :func:`worker_count`).
        scheduler: ``dask`` only: address of a running ``dask.distributed`` scheduler
            (``tcp://HOST:PORT``); None starts a ``LocalCluster`` on 127.0.0.1.
        dask_processes: ``dask`` only: local cluster workers are processes (else threads).
        scheduler_timeout: ``dask`` only: seconds to wait for the scheduler.
        quiet: No progress bar or log lines.
        desc: Progress label.
        on_result: Called with (job index, metrics) as each design completes.
        calibrate: Log the estimated remaining time once the first results are in.
        pool: ``processes`` only: run on these workers (from :func:`worker_pool`, which a caller
            of many small sweeps keeps open) instead of starting a pool for this sweep.

    Returns:
        The metrics of each job, in job order, and the sweep's statistics.

    """
    executor = default_executor() if executor is None else executor
    if executor not in EXECUTORS:
        raise UnknownNameError("executor", executor, EXECUTORS)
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

    local = executor == "processes" or (executor == "dask" and scheduler is None)
    if local and len(todo) > 1:
        workers = worker_count(workers, len(todo))
    estimate = _Estimate(len(todo), executor, workers) if calibrate and not quiet and len(todo) > 4 else None

    def done(i: int, key: str, metrics: tuple[ChainMetrics, ...], urdf: str | None = None) -> None:
        if urdf is not None and urdf_dir is not None:
            _store_urdf(jobs[i], urdf, urdf_dir)
        cache.store(key, metrics)
        results[i] = metrics
        stats.computed += 1
        stats.per_kind[jobs[i].kind] = stats.per_kind.get(jobs[i].kind, 0) + 1
        progress.update()
        if estimate is not None:
            estimate.update()
        if on_result is not None:
            on_result(i, metrics)

    if not quiet:
        thumbs = sum(1 for j in jobs if j.kind == "thumb")
        log.info(
            "%s: %d thumb and %d finger designs, %d in the cache, %d to compute",
            desc,
            thumbs,
            len(jobs) - thumbs,  # four-finger and one-finger designs
            len(jobs) - len(todo),
            len(todo),
        )
    try:
        if executor == "processes" and pool is not None and todo:
            try:
                pool.run(jobs, todo, urdf_dir, done)
            except BaseException:
                pool.stop(done)
                raise
        elif executor == "serial" or len(todo) <= 1:
            for i in todo:
                done(i, *evaluate_job(jobs[i], urdf_dir))
        elif executor == "processes":
            _run_pool(jobs, todo, urdf_dir, workers, done)
        else:
            _run_dask(jobs, todo, workers, scheduler, dask_processes, scheduler_timeout, done)
    finally:
        stats.corrupt = cache.corrupt - corrupt0
        stats.seconds = time.perf_counter() - t0
        progress.close(f"{stats.computed} computed, {stats.cached} from cache, {stats.corrupt} corrupt replaced")
    return [r for r in results if r is not None], stats


_THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS")


def _store_urdf(job: DesignJob, urdf: str, urdf_dir: str) -> None:
    thumb, fingers = job.urdf_chains()
    store_cached_urdf(job.params(), urdf_dir, urdf, thumb=thumb, fingers=fingers, visuals=False)  # checksummed


class _Estimate:
    """Logs, once, the sweep's remaining time from the pace of its first results.

    The estimate comes after ``2 x workers`` results (at least 4, and after the
    first one of each kind being computed, so that worker start-up is not counted
    as work): remaining designs times the mean interval between results since the
    first one arrived.
    """

    def __init__(self, total: int, executor: str, workers: int | None) -> None:
        self.total = total
        self.parallel = 1 if executor == "serial" else (workers or os.cpu_count() or 1)
        self.executor = executor
        self.after = max(4, 2 * self.parallel)
        self.count = 0
        self.first: float | None = None
        self.logged = False

    def update(self) -> None:
        self.count += 1
        now = time.perf_counter()
        if self.first is None:
            self.first = now
            return
        if self.logged or self.count < self.after:
            return
        self.logged = True
        rest = self.total - self.count
        per = (now - self.first) / (self.count - 1)
        log.info(
            "%d of %d designs in; estimated %.0f s for the other %d (%s, %d worker%s)",
            self.count,
            self.total,
            per * rest,
            rest,
            self.executor,
            self.parallel,
            "" if self.parallel == 1 else "s",
        )


def _run_dask(
    jobs: Sequence[DesignJob],
    todo: Sequence[int],
    workers: int | None,
    scheduler: str | None,
    processes: bool,
    timeout: float,
    done: Callable[..., None],
) -> None:
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError as exc:  # pragma: no cover - dask is a dependency
        raise ExecutorError("the dask executor needs dask.distributed: pip install 'dask[distributed]'") from exc
    for name in ("distributed", "distributed.nanny", "distributed.scheduler", "distributed.worker"):
        logging.getLogger(name).setLevel(logging.ERROR)
    cluster = None
    try:
        if scheduler is None:
            cluster = LocalCluster(
                n_workers=workers or os.cpu_count() or 1,
                threads_per_worker=1,
                processes=processes,
                # in-process workers talk over inproc:// (no socket); process workers over loopback TCP
                **({"host": "127.0.0.1"} if processes else {}),
                dashboard_address=None,
                **({"env": {k: "1" for k in _THREAD_VARS}} if processes else {}),
            )
            client = Client(cluster, timeout=timeout)
        else:
            client = Client(scheduler, timeout=timeout)
    except (OSError, TimeoutError) as exc:
        if cluster is not None:
            cluster.close()
        where = "a local cluster" if scheduler is None else f"the dask scheduler at {scheduler!r}"
        raise ExecutorError(f"cannot reach {where} within {timeout:g} s: {exc}") from exc
    try:
        batch = [jobs[i] for i in todo]
        # Remote workers may not share this filesystem: they return the URDF for the caller's cache.
        futures = client.map(evaluate_job, batch, urdf_dir=None, pure=False)
        index = {f.key: i for f, i in zip(futures, todo)}
        for fut in as_completed(futures):
            done(index[fut.key], *fut.result())
    except BaseException:
        client.cancel(futures) if "futures" in locals() else None
        raise
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _pool_worker(conn: Connection, parent: int) -> None:  # pragma: no cover - runs in the worker processes
    """A worker process: evaluate the jobs ``conn`` brings until it brings None or closes.

    The worker leaves Ctrl-C to the parent and exits as soon as the parent
    process ends, however it ends (a SIGKILL included; see :func:`_exit_with`).
    Workers start no processes: with ``spawn`` as their default start method,
    numba's threading layer takes no process-shared lock, which a terminated
    worker would leak (and the resource tracker warn about on stderr).
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    mp.set_start_method("spawn", force=True)
    threading.Thread(target=_exit_with, args=(parent,), name="hand-design-parent-watch", daemon=True).start()
    conn.send(None)  # started
    while True:
        try:
            item = conn.recv()
        except (EOFError, OSError):
            return
        if item is None:
            return
        i, job, urdf_dir = item
        try:
            reply: tuple[int, object, BaseException | None] = (i, evaluate_job(job, urdf_dir), None)
        except Exception as exc:
            reply = (i, None, exc)
        try:
            conn.send(reply)
        except (BrokenPipeError, ConnectionResetError):
            return
        except Exception as exc:  # an exception that does not pickle
            conn.send((i, None, ExecutorError(f"design {i}: {type(exc).__name__}: {exc}")))


def _exit_with(pid: int) -> None:  # pragma: no cover - runs in the worker processes
    """Exit this process as soon as process ``pid`` has ended (a pidfd on Linux, else polling every 0.25 s).

    The workers are children of the forkserver, which outlives a killed parent as
    long as any worker lives; so each worker watches the parent itself.
    """
    if sys.platform == "linux":
        try:
            fd = os.pidfd_open(pid)
        except ProcessLookupError:
            os._exit(1)
        except OSError:  # kernel < 5.3: poll below
            pass
        else:
            select.select([fd], [], [])  # readable once the process has terminated (zombies included)
            os._exit(1)
    while True:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            os._exit(1)
        except PermissionError:  # the pid now belongs to another user's process
            os._exit(1)
        time.sleep(0.25)


class _Pool:
    """Worker processes, each with a pipe of its own, driven from the caller's thread only.

    Unlike ``concurrent.futures.ProcessPoolExecutor``, the parent runs no thread
    and the workers share no queue, so they can be terminated at any moment: a
    worker killed while it sends a result truncates only its own pipe, and the
    parent reads an end of file there instead of waiting forever.
    """

    def __init__(self, n: int) -> None:
        if sys.platform.startswith("linux"):
            ctx: ForkServerContext | SpawnContext = mp.get_context("forkserver")
        else:
            ctx = mp.get_context("spawn")
        self.procs: list[BaseProcess] = []
        self.conns: list[Connection] = []
        self.started = [False] * n  # a worker sends None once it runs (a pool may serve several sweeps)
        parent = os.getpid()
        try:
            for _ in range(n):
                mine, theirs = ctx.Pipe()
                self.conns.append(mine)
                proc = ctx.Process(target=_pool_worker, args=(theirs, parent), daemon=True)
                proc.start()
                theirs.close()
                self.procs.append(proc)
        except BaseException:
            self.stop()
            raise

    def run(
        self, jobs: Sequence[DesignJob], todo: Iterable[int], urdf_dir: str | None, done: Callable[..., None]
    ) -> None:
        """Evaluate the jobs ``todo`` indexes, calling ``done`` with each result as it arrives.

        Raises:
            ExecutorError: A worker failed to start or died.
            HandDesignError: The error a job raised in its worker.

        """
        queue = deque(todo)
        busy = [0] * len(self.conns)
        started = self.started
        of_conn = {c: w for w, c in enumerate(self.conns)}
        of_sentinel = {p.sentinel: w for w, p in enumerate(self.procs)}

        def feed(w: int) -> None:
            # Two jobs in flight per worker: the next one is there when a result goes back.
            while queue and busy[w] < 2:
                i = queue.popleft()
                try:
                    self.conns[w].send((i, jobs[i], urdf_dir))
                except OSError as exc:
                    raise self._died(w, started[w]) from exc
                busy[w] += 1

        def receive(w: int) -> None:
            try:
                message = self.conns[w].recv()
            except (EOFError, OSError) as exc:
                raise self._died(w, started[w]) from exc
            if message is None:
                started[w] = True
                return
            i, result, error = message
            busy[w] -= 1
            if error is not None:
                raise error
            done(i, *result)
            feed(w)

        for w in range(len(self.conns)):
            feed(w)
        while any(busy):
            waiting = [w for w in range(len(self.conns)) if busy[w]]
            for r in wait([self.conns[w] for w in waiting] + [self.procs[w].sentinel for w in waiting]):
                if isinstance(r, Connection):
                    if busy[of_conn[r]]:  # (else its sentinel came first in this batch)
                        receive(of_conn[r])
                elif isinstance(r, int):  # a worker ended: take what it sent; it cannot have been busy
                    w = of_sentinel[r]
                    while busy[w] and self.conns[w].poll():
                        receive(w)
                    if busy[w]:
                        raise self._died(w, started[w])

    def _died(self, w: int, started: bool) -> ExecutorError:
        proc = self.procs[w]
        proc.join(1.0)
        if not started:
            return ExecutorError(
                f"worker processes failed to start (exit status {proc.exitcode}); a script that runs a sweep with "
                "the 'processes' executor must do so under `if __name__ == \"__main__\":` (or use executor='serial')"
            )
        return ExecutorError(f"a worker process died (exit status {proc.exitcode})")

    def close(self) -> None:
        """Let the workers finish (they get None) and reap them."""
        for conn in self.conns:
            with contextlib.suppress(OSError):
                conn.send(None)
        deadline = time.monotonic() + 5.0
        for proc in self.procs:
            proc.join(max(0.0, deadline - time.monotonic()))
        self.stop()

    def stop(self, done: Callable[..., None] | None = None) -> None:
        """End the workers at once and reap them; with ``done``, first keep the results they had sent."""
        for proc in self.procs:
            if proc.exitcode is None:
                proc.terminate()
        deadline = time.monotonic() + STOP_TIMEOUT
        for proc in self.procs:
            proc.join(max(0.0, deadline - time.monotonic()))
            if proc.exitcode is None:
                proc.kill()
                proc.join(1.0)
        if done is not None:
            # Results in the pipes are finished designs: cache them (a truncated one is an end of file).
            with contextlib.suppress(Exception):
                for conn in self.conns:
                    while conn.poll():
                        message = conn.recv()
                        if message is not None and message[2] is None:
                            done(message[0], *message[1])
        for conn in self.conns:
            conn.close()


#: Worker processes of :func:`sweep` (``pool=``), from :func:`worker_pool`.
WorkerPool = _Pool


def _start_pool(n: int) -> _Pool:
    # One BLAS thread per worker: the workers already use every core.
    saved = {k: os.environ.get(k) for k in _THREAD_VARS}
    os.environ.update({k: "1" for k in _THREAD_VARS})
    try:
        return _Pool(n)
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


@contextlib.contextmanager
def worker_pool(workers: int | None = None) -> Iterator[WorkerPool]:
    """Worker processes that several sweeps share (``sweep(..., pool=pool)``), closed on exit.

    Args:
        workers: How many (default: one per core; at most :data:`WORKERS_PER_CORE` per core).

    """
    pool = _start_pool(worker_count(workers, WORKERS_PER_CORE * (os.cpu_count() or 1)))
    try:
        yield pool
    except BaseException:
        pool.stop()
        raise
    pool.close()


def _run_pool(
    jobs: Sequence[DesignJob],
    todo: Sequence[int],
    urdf_dir: str | None,
    workers: int | None,
    done: Callable[..., None],
) -> None:
    pool = _start_pool(min(workers or os.cpu_count() or 1, len(todo)))
    try:
        pool.run(jobs, todo, urdf_dir, done)
        pool.close()
    except BaseException:
        pool.stop(done)
        raise
