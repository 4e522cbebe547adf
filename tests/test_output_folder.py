"""The output folder: one run at a time (lock), one run's outputs (stale sweep), no leftover temporary files."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from study_utils import REDUCED_TOML, output_bytes

from hand_design._io import LOCK_NAME, atomic_open, output_lock, remove_temporary, temporary_target
from hand_design.exceptions import OutputError
from hand_design.study.cache import DesignCache
from hand_design.study.config import StudyConfig
from hand_design.study.outputs import (
    FIGURE_FILES,
    TOP_FILES,
    output_files,
    remove_leftovers,
    remove_stale,
    write_outputs,
)
from hand_design.study.run import run_study

ROOT = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "PYTHONPATH": str(ROOT)}


def run_cli(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "hand_design", *args], capture_output=True, text=True, cwd=cwd, timeout=600, env=ENV
    )


def files(path: Path, *, skip: str = "cache") -> set[str]:
    """Every file under ``path`` (relative), except under ``skip``."""
    return {str(p.relative_to(path)) for p in path.rglob("*") if p.is_file() and skip not in p.relative_to(path).parts}


def leave_temporary(directory: Path, name: str) -> Path:
    """A temporary file as :func:`atomic_open` names it, as a writer killed mid-write leaves it."""
    directory.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{name}.", suffix=".tmp", dir=directory)
    os.write(fd, b"partial")
    os.close(fd)
    return Path(tmp)


@pytest.fixture
def lock_holder() -> Iterator[Callable[[Path], None]]:
    """Start a separate process that holds an output folder's lock until the test ends."""
    procs: list[subprocess.Popen[str]] = []

    def hold(folder: Path) -> None:
        code = (
            "import sys, time\n"
            "from hand_design._io import output_lock\n"
            "with output_lock(sys.argv[1]):\n"
            "    print('locked', flush=True)\n"
            "    time.sleep(120)\n"
        )
        p = subprocess.Popen(
            [sys.executable, "-c", code, str(folder)], stdout=subprocess.PIPE, text=True, env=ENV
        )  # fmt: skip
        procs.append(p)
        assert p.stdout is not None and p.stdout.readline().strip() == "locked"

    yield hold
    for p in procs:
        p.kill()
        p.wait(timeout=30)


# ---------------------------------------------------------------------- the pieces


def test_temporary_names_match_atomic_open(tmp_path):
    """The sweep recognises exactly the names atomic_open gives its temporary files."""
    seen = []

    class Boom(Exception):
        pass

    with pytest.raises(Boom), atomic_open(tmp_path / "pairs.csv") as fh:
        fh.write("x")
        seen += os.listdir(tmp_path)
        raise Boom
    assert len(seen) == 1 and temporary_target(seen[0]) == "pairs.csv"
    assert temporary_target(".pairs.csv.tmp") is None
    assert temporary_target("pairs.csv") is None
    assert temporary_target(".notes.txt.ABCDEFGH.tmp") is None  # mkstemp uses lower case, digits and _


def test_killed_writer_leaves_a_temporary_file_that_the_sweep_removes(tmp_path):
    """A process killed inside atomic_open leaves .NAME.XXXXXXXX.tmp; remove_leftovers removes it."""
    code = (
        "import os, sys\n"
        "from hand_design._io import atomic_open\n"
        "with atomic_open(sys.argv[1]) as fh:\n"
        "    fh.write('half a table')\n"
        "    fh.flush()\n"
        "    os._exit(9)\n"
    )
    res = subprocess.run([sys.executable, "-c", code, str(tmp_path / "pairs.csv")], env=ENV, timeout=60)
    assert res.returncode == 9
    [left] = os.listdir(tmp_path)
    assert temporary_target(left) == "pairs.csv"
    assert remove_leftovers(tmp_path) == [tmp_path / left]
    assert os.listdir(tmp_path) == []


def test_sweep_removes_only_the_temporary_files_of_study_outputs(tmp_path):
    """Leftovers of outputs in OUTPUT, figures/ and urdf/ go; a user's hidden files and the cache's stay."""
    ours = [
        leave_temporary(tmp_path, "pairs.csv"),
        leave_temporary(tmp_path, "summary.json"),
        leave_temporary(tmp_path, "resolution.json"),
        leave_temporary(tmp_path / "figures", "designs.png"),
        leave_temporary(tmp_path / "figures", "manifest.json"),
        leave_temporary(tmp_path / "urdf", "case_3.urdf"),
        leave_temporary(tmp_path / "urdf", "case_high.urdf"),
    ]
    theirs = [
        leave_temporary(tmp_path, "notes.txt"),
        leave_temporary(tmp_path / "figures", "my_plot.png"),
        leave_temporary(tmp_path / "urdf", "robot.urdf"),
        leave_temporary(tmp_path / "cache" / "tables", "pairs-abc-def.csv"),
        leave_temporary(tmp_path / "deeper" / "figures", "designs.png"),
    ]
    assert sorted(remove_leftovers(tmp_path)) == sorted(ours)
    assert all(not p.exists() for p in ours)
    assert all(p.exists() for p in theirs)
    assert remove_temporary(tmp_path / "missing") == []


def test_remove_stale_removes_only_known_outputs(tmp_path):
    """Study outputs not kept are removed; other files, other names and the cache stay."""
    for name in TOP_FILES:
        (tmp_path / name).write_text("old")
    (tmp_path / "figures").mkdir()
    for name in FIGURE_FILES:
        (tmp_path / "figures" / name).write_text("old")
    (tmp_path / "urdf").mkdir()
    for case in ("1", "2", "8", "high"):
        (tmp_path / "urdf" / f"case_{case}.urdf").write_text("old")
    user = [
        "notes.md",
        "figures/my_plot.png",
        "urdf/robot.urdf",
        "cache/designs/x.npz",
        "resolution.json",
        "case_1.urdf",
    ]
    for name in user:
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text("mine")
    (tmp_path / LOCK_NAME).touch()
    assert len(output_files(tmp_path)) == len(TOP_FILES) + len(FIGURE_FILES) + 4
    keep = ["designs.csv", "pairs.csv", "summary.json", "urdf/case_1.urdf", "figures/designs.png"]
    removed = remove_stale(tmp_path, [tmp_path / k for k in keep])
    assert len(removed) == len(TOP_FILES) + len(FIGURE_FILES) + 4 - len(keep)
    assert files(tmp_path, skip=None) == {*keep, *user, LOCK_NAME}


def test_lock_is_exclusive_between_processes_and_reentrant_within_one(tmp_path, lock_holder):
    """A second process cannot take a held lock; the holder's own process can, again and again."""
    with output_lock(tmp_path), output_lock(tmp_path):
        pass
    with output_lock(tmp_path):  # released after the nested blocks
        pass
    lock_holder(tmp_path)
    with pytest.raises(OutputError, match="is in use by another hand-design run") as info:
        with output_lock(tmp_path):
            pass  # pragma: no cover
    assert str(tmp_path / LOCK_NAME) in str(info.value)
    assert os.listdir(tmp_path) == [LOCK_NAME]
    assert (tmp_path / LOCK_NAME).stat().st_size == 0


def test_the_lock_file_goes_with_its_run_and_a_replaced_one_is_not_taken(tmp_path, monkeypatch):
    """The holder unlinks ``.lock`` as it ends; a run that opened the unlinked file must not count it as held."""
    import hand_design._io as io

    with output_lock(tmp_path):
        assert os.listdir(tmp_path) == [LOCK_NAME]
    assert os.listdir(tmp_path) == []
    flock = io._flock

    def holder_ended_meanwhile(fd: int, path: Path, directory: Path) -> bool:
        os.unlink(path)  # the holder released and unlinked it after we opened it; a third run made a new one
        path.touch()
        return flock(fd, path, directory)

    monkeypatch.setattr(io, "_flock", holder_ended_meanwhile)
    with pytest.raises(OutputError, match="it just replaced the lock"):
        with output_lock(tmp_path):
            pass  # pragma: no cover
    assert os.listdir(tmp_path) == [LOCK_NAME]  # the third run's, untouched


# ---------------------------------------------------------------------- the commands


def test_second_reproduce_on_a_locked_folder_is_a_one_line_error(tmp_path, lock_holder):
    """While another run holds OUTPUT/.lock, reproduce and resolution fail at once and write nothing."""
    (tmp_path / "study.toml").write_text(REDUCED_TOML)
    out = tmp_path / "out"
    out.mkdir()
    (out / "summary.json").write_text("{}")  # the other run's
    lock_holder(out)
    for command in ("reproduce", "resolution"):
        res = run_cli(command, "--config", "study.toml", "-o", "out", "--quiet", cwd=tmp_path)
        assert res.returncode == 2, res.stderr
        lines = res.stderr.strip().splitlines()
        assert len(lines) == 1 and "is in use by another hand-design run" in lines[0], res.stderr
        assert "Traceback" not in res.stderr
        assert sorted(os.listdir(out)) == [LOCK_NAME, "summary.json"]
        assert (out / "summary.json").read_text() == "{}"


@pytest.fixture(scope="module")
def shared_cache(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("cache")


def test_rerun_with_other_settings_leaves_exactly_one_runs_outputs(tmp_path, shared_cache):
    """Run A (parquet, --resolution, an 8th case), then run B (csv, 7 cases) on the same folder.

    B's folder holds exactly what B writes into a fresh folder (byte-identical
    tables), the user's own files, and the cache; the figures are redrawn.
    """
    pytest.importorskip("pyarrow")
    (tmp_path / "study.toml").write_text(REDUCED_TOML)
    common = ("--config", "study.toml", "--quiet", "--executor", "serial", "--cache-dir", str(shared_cache))
    a = run_cli("reproduce", *common, "-o", "out", "--resolution", "--weights", "1", "1", "0",
                "--table-format", "parquet", cwd=tmp_path)  # fmt: skip
    assert a.returncode == 0, a.stderr
    out = tmp_path / "out"
    assert {"designs.parquet", "resolution.csv", "urdf/case_8.urdf", "figures/resolution.png"} <= files(out)
    digest_a = json.loads((out / "figures" / "manifest.json").read_text())["digest"]
    mine = ["notes.md", "figures/my_plot.png", "urdf/robot.urdf"]
    for name in mine:
        (out / name).write_text("mine")
    left = [leave_temporary(out, "pairs.csv"), leave_temporary(out / "urdf", "case_9.urdf")]

    b = run_cli("reproduce", *common, "-o", "out", cwd=tmp_path)
    assert b.returncode == 0, b.stderr
    fresh = run_cli("reproduce", *common, "-o", "fresh", cwd=tmp_path)
    assert fresh.returncode == 0, fresh.stderr

    expected = files(tmp_path / "fresh")
    assert "urdf/case_7.urdf" in expected and "pairs.csv" in expected and LOCK_NAME not in expected  # unlinked
    assert files(out) == expected | set(mine)
    for gone in ("designs.parquet", "pairs.parquet", "resolution.csv", "urdf/case_8.urdf", "figures/resolution.png"):
        assert not (out / gone).exists()
    assert all(not p.exists() for p in left)
    assert not (out / "cache").exists()  # the cache is --cache-dir here
    assert output_bytes(out, tables_only=True) == {
        **output_bytes(tmp_path / "fresh", tables_only=True),
        "notes.md": b"mine",
        "urdf/robot.urdf": b"mine",
    }
    manifest = json.loads((out / "figures" / "manifest.json").read_text())
    assert manifest["digest"] != digest_a
    assert manifest == json.loads((tmp_path / "fresh" / "figures" / "manifest.json").read_text())
    assert "resolution" not in (out / "report.md").read_text().lower()


def test_an_old_cache_in_the_output_folder_is_kept(tmp_path):
    """The stale sweep never touches OUTPUT/cache (the default cache before it moved to the user's cache)."""
    out = tmp_path / "out"
    (out / "cache" / "tables").mkdir(parents=True)
    kept = out / "cache" / "tables" / "summary.json"  # a known output name, but inside the cache
    kept.write_text("{}")
    leave_temporary(out / "cache", "pairs.csv")
    remove_stale(out, [])
    remove_leftovers(out)
    assert kept.read_text() == "{}"
    assert len(list((out / "cache").glob(".pairs.csv.*.tmp"))) == 1


@pytest.fixture(scope="module")
def reduced_result(shared_cache):
    config = StudyConfig.from_toml(REDUCED_TOML)
    return run_study(config, cache=DesignCache(shared_cache), executor="serial", quiet=True)


def test_write_outputs_writes_summary_last_and_removes_it_first(tmp_path, reduced_result, monkeypatch):
    """summary.json marks a complete set: the old set stays whole while the new one is staged, summary.json last."""
    from hand_design.study import outputs

    order: list[str] = []
    real = outputs.atomic_write_text

    def spy(path, text, **kw):
        order.append(Path(path).name)
        if Path(path).name == "pareto.csv":  # staged: nothing of the new set is visible yet
            assert json.loads((tmp_path / "summary.json").read_text()) == {"old": True}
            assert not (tmp_path / "designs.csv").exists()
        real(path, text, **kw)

    (tmp_path / "summary.json").write_text('{"old": true}')
    monkeypatch.setattr(outputs, "atomic_write_text", spy)
    written = write_outputs(reduced_result, tmp_path)
    assert order[-1] == "summary.json"
    assert written[-1] == tmp_path / "summary.json"
    assert "old" not in json.loads((tmp_path / "summary.json").read_text())


def test_write_outputs_refuses_a_folder_another_process_writes(tmp_path, reduced_result, lock_holder):
    """The library's write_outputs takes the lock too: it fails with OutputError and writes nothing."""
    lock_holder(tmp_path)
    with pytest.raises(OutputError, match="in use"):
        write_outputs(reduced_result, tmp_path)
    assert os.listdir(tmp_path) == [LOCK_NAME]
