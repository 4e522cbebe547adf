"""One design cache for the user (issue 20, item 6): where it lives, bad locations, sharing, concurrent writers."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import threading
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import numpy as np
import pytest
from study_utils import REDUCED_TOML, output_bytes

from hand_design.cli import main
from hand_design.exceptions import OutputError
from hand_design.metrics import ChainMetrics
from hand_design.study.cache import CACHE_ENV, DesignCache, cache_location, cache_root, decode, encode
from hand_design.voxels import VoxelSet

# ---------------------------------------------------------------------------- precedence


def test_cache_dir_beats_every_variable(tmp_path):
    env = {CACHE_ENV: "/env/cache", "XDG_CACHE_HOME": "/xdg", "HOME": "/home/u"}
    assert cache_location("rel/dir", env) == (Path("rel/dir"), "--cache-dir")  # taken as given
    assert cache_location(tmp_path, env) == (tmp_path, "--cache-dir")


def test_hand_design_cache_beats_xdg_and_home():
    env = {CACHE_ENV: "/env/cache", "XDG_CACHE_HOME": "/xdg", "HOME": "/home/u"}
    assert cache_location(None, env) == (Path("/env/cache"), CACHE_ENV)


def test_xdg_cache_home_beats_home():
    env = {"XDG_CACHE_HOME": "/xdg", "HOME": "/home/u"}
    assert cache_location(None, env) == (Path("/xdg") / "hand_design", "XDG_CACHE_HOME")


def test_home_is_the_last_resort():
    assert cache_location(None, {"HOME": "/home/u"}) == (Path("/home/u/.cache/hand_design"), "HOME")


def test_empty_variables_count_as_unset():
    env = {CACHE_ENV: "", "XDG_CACHE_HOME": "", "HOME": "/home/u"}
    assert cache_location(None, env) == (Path("/home/u/.cache/hand_design"), "HOME")
    env = {CACHE_ENV: "", "XDG_CACHE_HOME": "/xdg", "HOME": "/home/u"}
    assert cache_location(None, env) == (Path("/xdg/hand_design"), "XDG_CACHE_HOME")


def test_a_relative_xdg_cache_home_is_ignored():
    """The XDG base directory specification: a relative path is invalid and ignored."""
    assert cache_location(None, {"XDG_CACHE_HOME": "rel", "HOME": "/home/u"}) == (
        Path("/home/u/.cache/hand_design"),
        "HOME",
    )


def test_a_relative_hand_design_cache_is_an_error():
    with pytest.raises(OutputError, match=r"HAND_DESIGN_CACHE='rel/cache' is not an absolute path.*--cache-dir"):
        cache_location(None, {CACHE_ENV: "rel/cache", "HOME": "/home/u"})


def test_an_empty_cache_dir_is_an_error():
    with pytest.raises(OutputError, match="--cache-dir '' is empty"):
        cache_location("", {"HOME": "/home/u"})


def test_os_environ_is_the_default(monkeypatch, tmp_path):
    monkeypatch.delenv(CACHE_ENV)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache_location() == (tmp_path / "xdg" / "hand_design", "XDG_CACHE_HOME")
    cache = cache_root()
    assert cache.directory == tmp_path / "xdg" / "hand_design" and cache.directory.is_dir()


def test_no_cache_looks_nothing_up():
    """``enabled=False`` needs no usable location at all."""
    assert cache_root(enabled=False, environ={CACHE_ENV: "relative"}).directory is None


# ---------------------------------------------------------------------------- unusable locations on the CLI


def _bad_env(tmp_path: Path, **values: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in (CACHE_ENV, "XDG_CACHE_HOME")}
    env.update(values)
    return env


def _cases(tmp_path: Path) -> dict[str, tuple[list[str], dict[str, str], str]]:
    """``{name: (extra arguments, environment, a needle of the message)}`` of unusable cache folders."""
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    return {
        "env is a file": (
            [],
            _bad_env(tmp_path, **{CACHE_ENV: str(blocker)}),
            f"'{blocker}' (from {CACHE_ENV}) exists",
        ),
        "env under a file": ([], _bad_env(tmp_path, **{CACHE_ENV: str(blocker / "c")}), "Not a directory"),
        "env relative": ([], _bad_env(tmp_path, **{CACHE_ENV: "rel"}), "HAND_DESIGN_CACHE='rel' is not an absolute"),
        "home unusable": ([], _bad_env(tmp_path, HOME=str(blocker / "home")), f"'{blocker}/home/.cache/hand_design'"),
        "xdg unusable": ([], _bad_env(tmp_path, XDG_CACHE_HOME=str(blocker)), f"'{blocker}/hand_design'"),
        "cache-dir a file": (["--cache-dir", str(blocker)], dict(os.environ), "(from --cache-dir) exists"),
    }


@pytest.mark.parametrize("case", ["env is a file", "env under a file", "env relative", "home unusable",
                                  "xdg unusable", "cache-dir a file"])  # fmt: skip
def test_an_unusable_cache_folder_is_one_line_exit_2_and_nothing_written(tmp_path, case):
    extra, env, needle = _cases(tmp_path)[case]
    (tmp_path / "study.toml").write_text(REDUCED_TOML)
    before = sorted(p.name for p in tmp_path.iterdir())
    res = subprocess.run(
        [sys.executable, "-m", "hand_design", "reproduce", "--config", "study.toml", "-o", "out", *extra],
        capture_output=True, text=True, env=env, cwd=tmp_path, timeout=120,
    )  # fmt: skip
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("hand-design: error: "), res.stderr
    assert needle in lines[0] and "--cache-dir DIR or --no-cache" in lines[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # no output folder, no cache folder
    assert (tmp_path / "a_file").read_text() == "not a folder"


def test_an_unusable_cache_folder_stops_optimise_and_resolution_too(tmp_path, monkeypatch, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    monkeypatch.setenv(CACHE_ENV, str(blocker))
    assert main(["optimise", "-o", str(tmp_path / "opt"), "--quiet"]) == 2
    assert main(["resolution", "-o", str(tmp_path / "res"), "--quiet"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 2 and all(f"{str(blocker)!r} (from {CACHE_ENV}) exists and is not a directory" in e for e in err)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]
    assert main(["optimise", "--print-config"]) == 0  # printing needs no cache


# ---------------------------------------------------------------------------- one cache, many output folders


def _reproduce(cwd: Path, out: str, *extra: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "hand_design", "reproduce", "--config", "study.toml", "-o", out,
         "--executor", "serial", *extra],
        capture_output=True, text=True, cwd=cwd, timeout=300,
    )  # fmt: skip


def _counts(stderr: str) -> tuple[int, int]:
    m = re.search(r"\((\d+) designs computed, (\d+) from cache\)", stderr)
    assert m is not None, stderr
    return int(m.group(1)), int(m.group(2))


def test_two_output_folders_share_the_users_cache(tmp_path, user_cache):
    """The second folder computes nothing; a user's old OUTPUT/cache is neither used nor removed."""
    (tmp_path / "study.toml").write_text(REDUCED_TOML)
    old = tmp_path / "b" / "cache" / "designs" / "ab" / "old.hdc"
    old.parent.mkdir(parents=True)
    old.write_bytes(b"an old entry")
    first = _reproduce(tmp_path, "a")
    assert first.returncode == 0, first.stderr
    entries = sorted((user_cache / "designs").rglob("*.hdc"))
    computed, cached = _counts(first.stderr)
    assert computed == len(entries) > 0 and cached == 0
    assert f"design cache: {user_cache}" in first.stderr
    second = _reproduce(tmp_path, "b")
    assert second.returncode == 0, second.stderr
    assert _counts(second.stderr) == (0, len(entries))
    assert sorted((user_cache / "designs").rglob("*.hdc")) == entries
    assert not (tmp_path / "a" / "cache").exists()
    assert old.read_bytes() == b"an old entry" and len(list((tmp_path / "b" / "cache").rglob("*"))) == 3
    assert output_bytes(tmp_path / "a") == output_bytes(tmp_path / "b")


def test_no_cache_writes_no_cache(tmp_path, user_cache):
    (tmp_path / "study.toml").write_text(REDUCED_TOML)
    res = _reproduce(tmp_path, "o", "--no-cache")
    assert res.returncode == 0, res.stderr
    computed, cached = _counts(res.stderr)
    assert computed > 0 and cached == 0 and "design cache:" not in res.stderr
    assert not user_cache.exists() and not (tmp_path / "o" / "cache").exists()
    assert (tmp_path / "o" / "summary.json").is_file()


# ---------------------------------------------------------------------------- concurrent writers


def _chains(seed: int) -> tuple[ChainMetrics, ...]:
    rng = np.random.default_rng(seed)
    keys = np.unique(rng.integers(-(2**40), 2**40, 20_000))
    masks = rng.integers(0, 2**63, (keys.size, 1)).astype(np.uint64)
    voxels = VoxelSet(keys, 0.05, masks, 64)
    return (ChainMetrics("thumb", (0.17, 0.17, 0.17), 0.1, 1000, 0.5, 0.25, voxels, 3, "volume"),)


KEY = "ab" + "0" * 62


def _store_many(directory: str, times: int) -> int:
    cache = DesignCache(directory)
    for _ in range(times):
        cache.store(KEY, _chains(1))
    return times


def _check_entry(directory: Path) -> None:
    path = directory / "designs" / "ab" / f"{KEY}.hdc"
    data = path.read_bytes()
    assert data == encode(KEY, _chains(1))  # a whole entry, checksum included
    (back,) = decode(data, KEY)
    expected = _chains(1)[0]
    assert np.array_equal(back.voxels.keys, expected.voxels.keys)
    assert np.array_equal(back.voxels.orientations, expected.voxels.orientations)
    assert os.listdir(path.parent) == [path.name]  # no temporary file left


def test_threads_storing_one_entry_leave_a_valid_entry_and_readers_see_no_part(tmp_path):
    errors: list[BaseException] = []
    loads: list[object] = []
    reader_cache = DesignCache(tmp_path)
    stop = threading.Event()

    def write() -> None:
        try:
            _store_many(str(tmp_path), 15)
        except BaseException as exc:  # reported below
            errors.append(exc)

    def read() -> None:
        while not stop.is_set():
            loads.append(reader_cache.load(KEY))

    reader = threading.Thread(target=read)
    reader.start()
    writers = [threading.Thread(target=write) for _ in range(4)]
    for t in writers:
        t.start()
    for t in writers:
        t.join()
    stop.set()
    reader.join()
    assert errors == []
    assert reader_cache.corrupt == 0 and loads
    assert all(x is None or len(x) == 1 for x in loads)
    _check_entry(tmp_path)
    assert DesignCache(tmp_path).load(KEY) is not None


def test_two_processes_storing_one_entry_both_succeed(tmp_path):
    with ProcessPoolExecutor(2, mp_context=get_context("forkserver")) as pool:
        done = list(pool.map(_store_many, [str(tmp_path)] * 2, [20, 20]))
    assert done == [20, 20]
    _check_entry(tmp_path)
    cache = DesignCache(tmp_path)
    assert cache.load(KEY) is not None and cache.corrupt == 0
