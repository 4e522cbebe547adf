"""No orphans: a killed reproduce or show leaves no process behind, Ctrl-C stops at once, workers are bounded."""

from __future__ import annotations

import logging
import os
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest
from study_utils import REDUCED_TOML

from hand_design.study.cache import DesignCache
from hand_design.study.config import StudyConfig
from hand_design.study.executors import WORKERS_PER_CORE, worker_count
from hand_design.study.jobs import DesignJob
from hand_design.study.sweep import sweep

SHOW_COARSE = ["--thumb-step", "30", "--finger-step", "30", "--points", "3000"]
LIMIT = WORKERS_PER_CORE * (os.cpu_count() or 1)


def _alive(procs: list[psutil.Process]) -> list[psutil.Process]:
    out = []
    for p in procs:
        try:
            if p.is_running() and p.status() != psutil.STATUS_ZOMBIE:
                out.append(p)
        except psutil.NoSuchProcess:
            pass
    return out


def _wait_gone(procs: list[psutil.Process], seconds: float) -> list[psutil.Process]:
    """The processes still alive (zombies count as gone) after up to ``seconds``."""
    deadline = time.monotonic() + seconds
    while _alive(procs) and time.monotonic() < deadline:
        time.sleep(0.05)
    return _alive(procs)


def _entries(cache: Path) -> int:
    designs = cache / "designs"
    return sum(1 for _ in designs.rglob("*.hdc")) if designs.exists() else 0


def _reproduce_until(tmp_path: Path, entries: int, cache: Path) -> tuple[subprocess.Popen, Path]:
    """A processes-executor reproduce of the reduced study, once ``entries`` designs are in the cache ``cache``."""
    cfg = tmp_path / "study.toml"
    cfg.write_text(REDUCED_TOML)
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [sys.executable, "-m", "hand_design", "reproduce", "--config", str(cfg), "-o", str(out),
         "--executor", "processes", "--workers", "2", "--quiet"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None and _entries(cache) < entries:
        time.sleep(0.01)
    assert proc.poll() is None, "the run finished before it could be signalled"
    return proc, out


def test_killed_reproduce_leaves_no_process(tmp_path, user_cache):
    """SIGKILL of a reproduce parent: its forkserver, resource tracker and workers exit within 3 s."""
    proc, _out = _reproduce_until(tmp_path, 5, user_cache)
    tree = psutil.Process(proc.pid).children(recursive=True)
    assert len(tree) >= 4, [p.cmdline() for p in tree]  # forkserver, resource tracker, two workers
    proc.send_signal(signal.SIGKILL)
    proc.communicate(timeout=30)
    left = _wait_gone(tree, 3.0)
    assert not left, [" ".join(p.cmdline())[:100] for p in left]


def test_interrupted_reproduce_stops_within_a_second(tmp_path, user_cache):
    """SIGINT mid-sweep: exit 130 within 1.5 s with one line; every design cached before stays; no process left."""
    proc, out = _reproduce_until(tmp_path, 5, user_cache)
    tree = psutil.Process(proc.pid).children(recursive=True)
    before = _entries(user_cache)
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    elapsed = time.monotonic() - t0
    assert proc.returncode == 130
    assert err.splitlines() == ["hand-design: interrupted"], err
    assert elapsed < 1.5, f"{elapsed:.2f} s from SIGINT to exit"
    assert _entries(user_cache) >= before
    assert not (out / "pairs.csv").exists()
    assert not _wait_gone(tree, 2.0)


def _show(*args: str) -> tuple[subprocess.Popen, int, psutil.Process]:
    proc = subprocess.Popen(
        [sys.executable, "-m", "hand_design", "show", *SHOW_COARSE, "--quiet", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout is not None
    line = proc.stdout.readline()
    match = re.search(r"127\.0\.0\.1:(\d+)/", line)
    assert match, line + (proc.stderr.read() if proc.stderr else "")
    servers = [p for p in psutil.Process(proc.pid).children() if "hand_design.viz.server" in " ".join(p.cmdline())]
    assert len(servers) == 1
    return proc, int(match.group(1)), servers[0]


def _port_free(port: int) -> bool:
    with socket.socket() as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGHUP, signal.SIGTERM], ids=["SIGKILL", "SIGHUP", "SIGTERM"])
def test_killed_show_leaves_no_server(sig):
    """However show's parent ends, its meshcat server exits within 3 s and frees its port; SIGHUP stops it cleanly."""
    proc, port, server = _show()
    assert not _port_free(port)
    proc.send_signal(sig)
    proc.communicate(timeout=30)
    assert proc.returncode == (-signal.SIGKILL if sig == signal.SIGKILL else 0)
    assert not _wait_gone([server], 3.0), "the meshcat server outlived its parent"
    deadline = time.monotonic() + 3
    while not _port_free(port) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert _port_free(port)


def test_worker_count_is_bounded(caplog):
    """Workers: at most one per design to compute and WORKERS_PER_CORE per core; a warning beyond the cores' bound."""
    with caplog.at_level(logging.WARNING, logger="hand_design.study"):
        assert worker_count(3, 100) == 3
        assert worker_count(None, 1) == 1
        assert worker_count(5000, 10_000) == LIMIT
        assert worker_count(5000, 2) == 2
    warnings = [r.getMessage() for r in caplog.records]
    assert len(warnings) == 2 and all("5000 workers requested" in w for w in warnings)


@pytest.fixture(scope="module")
def config():
    return StudyConfig.from_toml(REDUCED_TOML)


def test_processes_workers_5000_starts_a_bounded_pool(config, caplog):
    """--workers 5000: a warning, and no more worker processes than the bound at any time."""
    jobs = [DesignJob("thumb", t, config.hand, config.metrics) for t in config.normalisation_space().thumb[:12]]
    me = psutil.Process()
    seen = []

    def on_result(_i, _metrics):
        seen.append(sum(1 for c in me.children() for _ in c.children()))  # the forkserver's children

    with caplog.at_level(logging.WARNING, logger="hand_design.study"):
        sweep(jobs, cache=DesignCache(None), executor="processes", workers=5000, quiet=True, on_result=on_result)
    assert len(seen) == len(jobs)
    assert 1 <= max(seen) <= min(LIMIT, len(jobs))
    assert any("5000 workers requested" in r.getMessage() for r in caplog.records)


def test_dask_local_cluster_workers_are_bounded(config, caplog, monkeypatch):
    """The dask executor's local cluster gets the same bound."""
    import distributed

    sizes = []
    real = distributed.LocalCluster

    def cluster(*args, **kw):
        sizes.append(kw["n_workers"])
        return real(*args, **kw)

    monkeypatch.setattr(distributed, "LocalCluster", cluster)
    jobs = [DesignJob("thumb", t, config.hand, config.metrics) for t in config.normalisation_space().thumb[:3]]
    with caplog.at_level(logging.WARNING, logger="hand_design.study"):
        sweep(jobs, cache=DesignCache(None), executor="dask", dask_processes=False, workers=5000, quiet=True)
    assert sizes == [3]
    assert any("5000 workers requested" in r.getMessage() for r in caplog.records)


def test_a_dead_worker_is_an_executor_error(config):
    """A worker killed mid-sweep: an ExecutorError at once (no hang), and the other workers are reaped."""
    from hand_design.exceptions import ExecutorError

    jobs = [DesignJob("thumb", t, config.hand, config.metrics) for t in config.normalisation_space().thumb[:8]]
    me = psutil.Process()
    workers: list[psutil.Process] = []

    def on_result(_i, _metrics):
        if not workers:
            workers.extend(w for c in me.children() for w in c.children())  # the forkserver's children
            workers[0].kill()

    t0 = time.monotonic()
    with pytest.raises(ExecutorError, match="a worker process died"):
        sweep(jobs, cache=DesignCache(None), executor="processes", workers=2, quiet=True, on_result=on_result)
    assert time.monotonic() - t0 < 30
    assert len(workers) == 2
    assert not _wait_gone(workers, 2.0)
