"""Executors of the design sweep: serial, processes and dask give identical outputs; failures are bounded."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import pytest
from study_utils import REDUCED_TOML, output_bytes

from hand_design.exceptions import ExecutorError, UnknownNameError
from hand_design.study.cache import DesignCache
from hand_design.study.config import StudyConfig
from hand_design.study.jobs import DesignJob
from hand_design.study.outputs import write_outputs
from hand_design.study.run import run_study
from hand_design.study.sweep import sweep


@pytest.fixture(scope="module")
def config():
    return StudyConfig.from_toml(REDUCED_TOML)


@pytest.fixture(scope="module")
def serial_outputs(tmp_path_factory, config):
    out = tmp_path_factory.mktemp("serial")
    write_outputs(run_study(config, cache=DesignCache(out / "cache"), executor="serial", quiet=True), out)
    return output_bytes(out)


@pytest.mark.parametrize(
    ("executor", "kw"),
    [("processes", {}), ("dask", {"dask_processes": False}), ("dask", {"dask_processes": True})],
    ids=["processes", "dask-inprocess", "dask-localcluster"],
)
def test_executors_write_identical_outputs(tmp_path, config, serial_outputs, executor, kw):
    """Every executor writes the serial run's bytes, and caches every design it computed."""
    cache = DesignCache(tmp_path / "cache")
    result = run_study(config, cache=cache, executor=executor, workers=2, quiet=True, **kw)
    total = len(result.thumb_designs) + len(result.finger_designs)
    assert result.stats.computed == total
    assert sum(1 for _ in (tmp_path / "cache" / "designs").rglob("*.hdc")) == total
    write_outputs(result, tmp_path / "out")
    assert output_bytes(tmp_path / "out") == serial_outputs


def test_dask_results_are_cached_as_they_complete(tmp_path, config):
    """on_result fires once per design and the cache holds each one when it does."""
    jobs = [DesignJob("thumb", t, config.hand, config.metrics) for t in config.normalisation_space().thumb[:6]]
    cache = DesignCache(tmp_path / "cache")
    seen = []

    def on_result(i, metrics):
        seen.append((i, sum(1 for _ in (tmp_path / "cache" / "designs").rglob("*.hdc"))))

    results, _stats = sweep(
        jobs, cache=cache, executor="dask", dask_processes=False, quiet=True, on_result=on_result, calibrate=False
    )
    assert sorted(i for i, _ in seen) == list(range(6))
    assert [n for _, n in seen] == list(range(1, 7))
    assert [r[0].lengths for r in results] == [j.lengths for j in jobs]
    _again, stats2 = sweep(jobs, cache=cache, executor="dask", dask_processes=False, quiet=True)
    assert stats2.computed == 0 and stats2.cached == 6


def test_unreachable_scheduler_is_a_bounded_error(config):
    """A scheduler that cannot be reached fails within its timeout, with the address in the message."""
    jobs = [DesignJob("finger", f, config.hand, config.metrics) for f in config.normalisation_space().finger[:3]]
    t0 = time.monotonic()
    with pytest.raises(ExecutorError, match=r"tcp://127\.0\.0\.1:9.*within 2 s"):
        sweep(
            jobs,
            cache=DesignCache(None),
            executor="dask",
            scheduler="tcp://127.0.0.1:9",
            scheduler_timeout=2,
            quiet=True,
            calibrate=False,
        )
    assert time.monotonic() - t0 < 30


def test_unknown_executor(config):
    """An unknown executor names the valid ones."""
    with pytest.raises(UnknownNameError, match="serial"):
        sweep([], cache=DesignCache(None), executor="mpi")


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGINT], ids=["SIGKILL", "SIGINT"])
def test_killed_processes_run_resumes(tmp_path, serial_outputs, sig, user_cache):
    """SIGKILL or Ctrl-C a processes-executor reproduce mid-sweep; the rerun computes only what is missing."""
    cfg = tmp_path / "study.toml"
    cfg.write_text(REDUCED_TOML)
    out = tmp_path / "run"
    args = [
        sys.executable,
        "-m",
        "hand_design",
        "reproduce",
        "--config",
        str(cfg),
        "-o",
        str(out),
        "--executor",
        "processes",
        "--workers",
        "2",
    ]
    proc = subprocess.Popen([*args, "--quiet"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    entries = user_cache / "designs"  # the user's cache (HAND_DESIGN_CACHE), not OUTPUT/cache
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if entries.exists() and sum(1 for _ in entries.rglob("*.hdc")) >= 20:
            break
        time.sleep(0.01)
    assert proc.poll() is None, "the run finished before it could be killed"
    proc.send_signal(sig)
    proc.wait(timeout=30)
    assert proc.returncode == (130 if sig == signal.SIGINT else -signal.SIGKILL)
    done = sum(1 for _ in entries.rglob("*.hdc"))
    res = subprocess.run(args, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert f"{done} from cache" in res.stderr
    assert not (out / "cache").exists()
    assert output_bytes(out, tables_only=True) == {k: v for k, v in serial_outputs.items() if k != "report.md"}


def test_fine_length_step_design_counts():
    """A 0.005 length step: 946 x 496 designs in the normalisation set."""
    cfg = StudyConfig.from_toml("[designs]\nlength_step = 0.005\n")
    assert cfg.normalisation_space().counts == {"thumb": 946, "finger": 496, "pairs": 946 * 496}
    assert cfg.design_space().counts["thumb"] > 48


def test_reproduce_cli_scheduler_flag_implies_dask(tmp_path):
    """--scheduler with another executor is an error; an unreachable one exits 2 with one line."""
    cfg = tmp_path / "study.toml"
    cfg.write_text(REDUCED_TOML)
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "hand_design",
            "reproduce",
            "--config",
            str(cfg),
            "-o",
            str(tmp_path / "o"),
            "--executor",
            "serial",
            "--scheduler",
            "tcp://127.0.0.1:9",
            "--quiet",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 2
    assert "--scheduler needs --executor dask" in res.stderr
