"""Executors of a design sweep: serial, a pool of worker processes, or dask; worker counts and thread limits.

The process pool runs from the caller's thread only, one pipe per worker, so an
interrupted sweep ends its workers at once and keeps the results they had sent.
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
from multiprocessing.connection import Connection, wait
from typing import TYPE_CHECKING

from ..exceptions import ExecutorError, InvalidParameterError, UnknownNameError
from .jobs import DesignJob, evaluate_job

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
    """The workers a sweep of ``designs`` designs starts: ``requested`` (None: one per core), at least 1, at most
    ``designs`` and :data:`WORKERS_PER_CORE` per core (a warning is logged when that bound applies).
    """  # noqa: D205
    cores = os.cpu_count() or 1
    n = cores if requested is None else requested
    limit = WORKERS_PER_CORE * cores
    if n > limit:
        log.warning("%d workers requested; starting at most %d (%d per core)", n, limit, WORKERS_PER_CORE)
        n = limit
    return max(1, min(n, designs))


def check_executor(executor: str | None, workers: int | None) -> str:
    """``executor`` (None: :func:`default_executor`), checked with ``workers`` (None, or a whole number >= 1)."""
    executor = default_executor() if executor is None else executor
    if executor not in EXECUTORS:
        raise UnknownNameError("executor", executor, EXECUTORS)
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise InvalidParameterError(f"workers {workers!r} must be a whole number >= 1")
    return executor


_THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS")


def run_jobs(
    executor: str,
    jobs: Sequence[DesignJob],
    todo: Sequence[int],
    urdf_dir: str | None,
    done: Callable[..., None],
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    dask_processes: bool = True,
    scheduler_timeout: float = SCHEDULER_TIMEOUT,
    pool: WorkerPool | None = None,
) -> None:
    """Evaluate the jobs ``todo`` indexes, calling ``done(i, key, metrics, urdf=None)`` as each result arrives.

    One job, or ``serial``, runs in this process; ``processes`` on ``pool`` (else on ``workers`` processes started
    for these jobs); ``dask`` on the ``scheduler`` (None: a local cluster). The rest is as in ``sweep``.
    """
    if executor == "processes" and todo and (pool is not None or len(todo) > 1):
        own = pool is None
        pool = _start_pool(min(workers or os.cpu_count() or 1, len(todo))) if pool is None else pool
        try:
            pool.run(jobs, todo, urdf_dir, done)
            if own:
                pool.close()
        except BaseException:
            pool.stop(done)
            raise
    elif executor == "serial" or len(todo) <= 1:
        for i in todo:
            done(i, *evaluate_job(jobs[i], urdf_dir))
    else:
        _run_dask(jobs, todo, workers, scheduler, dask_processes, scheduler_timeout, done)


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
            # in-process workers talk over inproc:// (no socket); process workers over loopback TCP, one thread each
            local = {"host": "127.0.0.1", "env": {k: "1" for k in _THREAD_VARS}} if processes else {}
            n = workers or os.cpu_count() or 1
            cluster = LocalCluster(
                n_workers=n, threads_per_worker=1, processes=processes, dashboard_address=None, **local
            )
        client = Client(scheduler if cluster is None else cluster, timeout=timeout)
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

    It leaves Ctrl-C to the parent and exits as soon as the parent ends, however it ends. With ``spawn`` as its
    start method, numba's threading layer takes no process-shared lock (a terminated worker would leak it).
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    mp.set_start_method("spawn", force=True)
    records: list[logging.LogRecord] = []  # the package's log lines of a job go back with its result
    collect = logging.Handler(logging.WARNING)
    collect.emit = records.append  # type: ignore[method-assign,assignment]
    logging.getLogger("hand_design").addHandler(collect)
    logging.getLogger("hand_design").propagate = False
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
        records.clear()
        try:
            reply: tuple[int, object, BaseException | None, list[logging.LogRecord]] = (
                i,
                evaluate_job(job, urdf_dir),
                None,
                records,
            )
        except Exception as exc:
            reply = (i, None, exc, records)
        for r in records:  # plain text, so that any argument pickles; its kind and subject kept as ``subject``
            first = r.args[0] if isinstance(r.args, tuple) and r.args else None
            r.subject, r.msg, r.args = (str(r.msg), str(first)), r.getMessage(), None
        try:
            conn.send(reply)
        except (BrokenPipeError, ConnectionResetError):
            return
        except Exception as exc:  # an exception that does not pickle
            conn.send((i, None, ExecutorError(f"design {i}: {type(exc).__name__}: {exc}"), []))


def _exit_with(pid: int) -> None:  # pragma: no cover - runs in the worker processes
    """Exit as soon as process ``pid`` (the parent, which the forkserver may outlive) ends: a pidfd, else polling."""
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
        except (ProcessLookupError, PermissionError):  # gone, or the pid now is another user's process
            os._exit(1)
        time.sleep(0.25)


class WorkerPool:
    """Worker processes of :func:`~hand_design.study.sweep.sweep` (``pool=``; see :func:`worker_pool`).

    Each worker has a pipe of its own, driven from the caller's thread: unlike ``ProcessPoolExecutor``, there is
    no thread and no shared queue, so a worker killed while it sends truncates only its own pipe.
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
        """Evaluate the jobs ``todo`` indexes, calling ``done`` with each result as it arrives (errors re-raised)."""
        queue = deque(todo)
        busy = [0] * len(self.conns)
        of_conn = {c: w for w, c in enumerate(self.conns)}
        of_sentinel = {p.sentinel: w for w, p in enumerate(self.procs)}

        def feed(w: int) -> None:
            # Two jobs in flight per worker: the next one is there when a result goes back.
            while queue and busy[w] < 2:
                i = queue.popleft()
                try:
                    self.conns[w].send((i, jobs[i], urdf_dir))
                except OSError as exc:
                    raise self._died(w) from exc
                busy[w] += 1

        def receive(w: int) -> None:
            try:
                message = self.conns[w].recv()
            except (EOFError, OSError) as exc:
                raise self._died(w) from exc
            if message is None:
                self.started[w] = True
                return
            i, result, error, records = message
            busy[w] -= 1
            for record in records:  # logged here, by the caller's levels and handlers (a warning stated once)
                if (logger := logging.getLogger(record.name)).isEnabledFor(record.levelno):
                    logger.handle(record)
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
                        raise self._died(w)

    def _died(self, w: int) -> ExecutorError:
        proc = self.procs[w]
        proc.join(1.0)
        if not self.started[w]:
            return ExecutorError(
                f"worker processes failed to start (exit status {proc.exitcode}); a script that runs a sweep with "
                "the 'processes' executor must do so under `if __name__ == \"__main__\":` (or use executor='serial')"
            )
        return ExecutorError(f"a worker process died (exit status {proc.exitcode})")

    def close(self) -> None:
        """Let the workers finish and reap them."""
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


def _start_pool(n: int) -> WorkerPool:
    # One BLAS thread per worker: the workers already use every core.
    saved = {k: os.environ.get(k) for k in _THREAD_VARS}
    os.environ.update({k: "1" for k in _THREAD_VARS})
    try:
        return WorkerPool(n)
    finally:
        os.environ.update({k: v for k, v in saved.items() if v is not None})
        for k in (k for k, v in saved.items() if v is None):
            os.environ.pop(k, None)


@contextlib.contextmanager
def worker_pool(workers: int | None = None) -> Iterator[WorkerPool]:
    """``workers`` processes (default: one a core, at most :data:`WORKERS_PER_CORE`) for many sweeps; closed on exit."""
    pool = _start_pool(worker_count(workers, WORKERS_PER_CORE * (os.cpu_count() or 1)))
    try:
        yield pool
    except BaseException:
        pool.stop()
        raise
    pool.close()
