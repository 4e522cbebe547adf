"""Issue 22, writing a path: no link or special file is replaced or followed, outputs appear together or not at all,
a refused run leaves nothing, and temporary folders go away on every exit."""

from __future__ import annotations

import errno
import os
import signal
import stat
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest
from study_utils import REDUCED_TOML, output_bytes

from hand_design import _io
from hand_design._io import LOCK_NAME, atomic_write_text, output_lock
from hand_design._runs import RUN_PREFIX, remove_dead_runs
from hand_design.cli import main
from hand_design.exceptions import ConfigError, ExecutorError, OutputError
from hand_design.study.cache import DesignCache
from hand_design.study.compare import compare_hands
from hand_design.study.config import StudyConfig
from hand_design.study.outputs import output_files, remove_stale, write_outputs
from hand_design.study.run import run_study

ROOT = Path(__file__).resolve().parents[1]
FIXTURE = ROOT / "tests" / "fixtures" / "three_finger.urdf"
HAND = f"""
[[hand]]
name = "{{name}}"
model = "{FIXTURE}"
thumb = "f1_tip"
tips = ["f3_tip"]
step_deg = 30
voxel = 0.02
"""


def one_error(capsys, *needles: str) -> str:
    """The one stderr line of a failed command; it holds every needle."""
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("hand-design: error: "), lines
    assert all(n in lines[0] for n in needles), lines[0]
    return lines[0]


def tree(path: Path) -> dict[str, str]:
    """Every entry under ``path`` (relative): a link's target, a file's text, or its kind."""
    out = {}
    for p in sorted(path.rglob("*")):
        rel = str(p.relative_to(path))
        if p.is_symlink():
            out[rel] = "-> " + os.readlink(p)
        elif stat.S_ISFIFO(p.lstat().st_mode):
            out[rel] = "fifo"
        elif p.is_dir():
            out[rel] = "dir"
        else:
            out[rel] = p.read_bytes().decode(errors="replace")
    return out


@pytest.fixture
def nodes(tmp_path):
    """Output paths that must never be replaced: a FIFO, links to /dev/null, to stdout and to a file outside."""
    (tmp_path / "outside.txt").write_text("the user's")
    os.mkfifo(tmp_path / "fifo")
    for name, target in (("devnull", "/dev/null"), ("stdout", "/proc/self/fd/1"), ("link", "outside.txt")):
        (tmp_path / name).symlink_to(target)
    return tmp_path


# ---------------------------------------------------------------------- writing a path


@pytest.mark.parametrize("name", ["fifo", "devnull", "stdout", "link"])
def test_urdf_and_html_refuse_a_node_or_link(nodes, name, capsys):
    before = tree(nodes)
    assert main(["urdf", "-o", str(nodes / name)]) == 2
    one_error(capsys, repr(str(nodes / name)), "not replaced")
    assert main(["show", "--html", str(nodes / name)]) == 2
    one_error(capsys, repr(str(nodes / name)))
    assert tree(nodes) == before and os.stat("/dev/null").st_rdev == os.makedev(1, 3)


def test_urdf_dash_is_stdout(capsys):
    assert main(["urdf", "-o", "-"]) == 0
    assert capsys.readouterr().out.rstrip().endswith("</robot>")


def test_atomic_writer_never_replaces_a_link_a_node_or_a_folder(nodes):
    (nodes / "folder").mkdir()
    before = tree(nodes)
    for name in ("fifo", "devnull", "link", "folder"):
        with pytest.raises(OutputError, match=r"is a (FIFO|symbolic link|directory)"):
            atomic_write_text(nodes / name, "x")
    assert tree(nodes) == before


@pytest.mark.parametrize("sub", ["figures", "urdf"])
def test_reproduce_with_a_linked_subfolder_writes_and_deletes_nothing_there(tmp_path, sub, capsys):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    for name in ("resolution.png", "case_99.urdf", "manifest.json"):
        (elsewhere / name).write_text("the user's")
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / sub).symlink_to(elsewhere)
    before = tree(tmp_path)
    assert main(["reproduce", "-o", str(tmp_path / "out"), "--no-cache", "--quiet"]) == 2
    one_error(capsys, repr(str(tmp_path / "out" / sub)), "symbolic link")
    assert tree(tmp_path) == before
    with pytest.raises(OutputError, match="symbolic link"):  # the sweep itself
        remove_stale(tmp_path / "out", [])
    assert tree(tmp_path) == before


def test_the_sweep_removes_only_regular_files(tmp_path):
    out = tmp_path / "out"
    (out / "figures").mkdir(parents=True)
    (tmp_path / "outside.csv").write_text("the user's")
    (out / "pareto.csv").symlink_to(tmp_path / "outside.csv")
    (out / "designs.csv").write_text("old")
    with pytest.raises(OutputError, match=r"pareto\.csv.*symbolic link"):
        output_files(out)
    assert (out / "designs.csv").exists() and (out / "pareto.csv").is_symlink()
    assert (tmp_path / "outside.csv").read_text() == "the user's"
    (out / "pareto.csv").unlink()
    assert remove_stale(out, []) == [out / "designs.csv"]


def test_optimise_refuses_linked_figures_and_a_dangling_lock_link(tmp_path, capsys):
    out, elsewhere = tmp_path / "out", tmp_path / "elsewhere"
    elsewhere.mkdir()
    out.mkdir()
    (out / "figures").symlink_to(elsewhere)
    assert main(["optimise", "-o", str(out), "--no-cache", "--quiet", "--no-paper"]) == 2
    one_error(capsys, "figures", "symbolic link")
    assert list(elsewhere.iterdir()) == []
    (out / "figures").unlink()
    (out / LOCK_NAME).symlink_to(tmp_path / "created_through_the_lock")
    assert main(["optimise", "-o", str(out), "--no-cache", "--quiet", "--no-paper"]) == 2
    one_error(capsys, LOCK_NAME, "symbolic link")
    assert not (tmp_path / "created_through_the_lock").exists() and (out / LOCK_NAME).is_symlink()
    assert sorted(os.listdir(out)) == [LOCK_NAME]


def test_a_fifo_lock_is_refused_at_once(tmp_path):
    os.mkfifo(tmp_path / LOCK_NAME)
    t0 = time.perf_counter()
    with pytest.raises(OutputError, match="FIFO"), output_lock(tmp_path):
        pass
    assert time.perf_counter() - t0 < 5 and stat.S_ISFIFO(os.lstat(tmp_path / LOCK_NAME).st_mode)


# ---------------------------------------------------------------------- all or nothing


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    cache = DesignCache(tmp_path_factory.mktemp("cache"))
    return run_study(StudyConfig.from_toml(REDUCED_TOML), cache=cache, executor="serial", quiet=True)


def no_temporary(path: Path) -> bool:
    return not [p for p in path.rglob("*.tmp")]


@pytest.mark.parametrize("fail_at", [1, 4, 10])
def test_a_full_disk_leaves_the_previous_set(tmp_path, result, monkeypatch, fail_at):
    """The fail_at-th fsync raises ENOSPC: the previous set stays byte for byte, no temporary file is left."""
    out = tmp_path / "out"
    write_outputs(result, out)
    before = output_bytes(out)
    calls = []
    real = os.fsync

    def full(fd):
        calls.append(fd)
        if len(calls) == fail_at:
            raise OSError(errno.ENOSPC, "No space left on device")
        real(fd)

    monkeypatch.setattr(_io.os, "fsync", full)
    with pytest.raises(OutputError, match="No space left"):
        write_outputs(result, out)
    assert output_bytes(out) == before and no_temporary(out)
    with pytest.raises(OutputError):  # and into a fresh folder: nothing
        calls.clear()
        write_outputs(result, tmp_path / "fresh")
    assert [p for p in (tmp_path / "fresh").rglob("*") if p.is_file() and p.name != LOCK_NAME] == []


def test_an_interrupt_or_a_kill_in_the_write_phase_leaves_the_previous_set(tmp_path, result, monkeypatch):
    from hand_design.study import outputs

    out = tmp_path / "out"
    real = outputs.atomic_write_text

    def interrupted(path, text, **kw):
        if Path(path).name == "report.md":  # designs, pairs, pareto, weight map and URDFs are written
            raise KeyboardInterrupt
        real(path, text, **kw)

    monkeypatch.setattr(outputs, "atomic_write_text", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_outputs(result, out)
    assert [p for p in out.rglob("*") if p.is_file() and p.name != LOCK_NAME] == []  # nothing
    monkeypatch.setattr(outputs, "atomic_write_text", real)
    write_outputs(result, out)
    before = output_bytes(out)
    monkeypatch.setattr(outputs, "atomic_write_text", interrupted)
    monkeypatch.setattr(_io.Staging, "discard", lambda self: None)  # a kill: no clean-up runs
    with pytest.raises(KeyboardInterrupt):
        write_outputs(result, out)
    assert {k: v for k, v in output_bytes(out).items() if not k.endswith(".tmp")} == before
    assert not no_temporary(out)
    monkeypatch.undo()
    write_outputs(result, out)  # the next run sweeps what the killed one staged
    assert output_bytes(out) == before and no_temporary(out)


def test_optimise_interrupted_in_the_write_phase_writes_nothing(tmp_path, monkeypatch):
    """SIGINT (KeyboardInterrupt) after best.urdf and evaluations.csv: neither appears without summary.json."""
    from hand_design.study.outputs import optimise as writer

    monkeypatch.setattr(writer, "best_urdf", lambda r: "<robot/>")
    monkeypatch.setattr(writer, "evaluations_csv", lambda r, rows=None: "index\n")

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(writer, "convergence_plot", interrupted)
    fake = type("R", (), {"front": [], "evaluations": [], "config": type("C", (), {"to_toml": lambda s: ""})()})()
    with pytest.raises(KeyboardInterrupt):
        writer.write_optimise_outputs(fake, tmp_path / "out")
    assert [p for p in (tmp_path / "out").rglob("*") if p.is_file() and p.name != LOCK_NAME] == []


def test_compare_locks_sweeps_stale_figures_and_writes_nothing_on_error(tmp_path, capsys):
    toml = tmp_path / "hands.toml"
    toml.write_text(HAND.format(name="a") + HAND.format(name="b"))
    out = tmp_path / "out"
    compare_hands(toml, out)
    assert sorted(os.listdir(out / "figures")) == ["clouds_a.png", "clouds_b.png", "normalised_metrics.png"]
    (out / "figures" / ".clouds_a.png.abcd1234.tmp").write_text("a killed writer's")
    (out / "figures" / "mine.png").write_text("the user's")
    toml.write_text(HAND.format(name="a"))
    compare_hands(toml, out)
    assert sorted(os.listdir(out / "figures")) == ["clouds_a.png", "mine.png", "normalised_metrics.png"]
    before = output_bytes(out)
    (out / "hands.csv").unlink()
    (out / "hands.csv").mkdir()
    with pytest.raises(OutputError, match=r"hands\.csv.*directory"):
        compare_hands(toml, out)
    (out / "hands.csv").rmdir()
    assert output_bytes(out) == {k: v for k, v in before.items() if k != "hands.csv"}  # not a figure written


def test_compare_refuses_a_second_run_on_the_folder(tmp_path):
    toml = tmp_path / "hands.toml"
    toml.write_text(HAND.format(name="a"))
    (tmp_path / "out").mkdir()
    code = "import sys, time\nfrom hand_design._io import output_lock\nwith output_lock(sys.argv[1]):\n"
    code += "    print('locked', flush=True)\n    time.sleep(60)\n"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    p = subprocess.Popen(
        [sys.executable, "-c", code, str(tmp_path / "out")], stdout=subprocess.PIPE, text=True, env=env
    )
    try:
        assert p.stdout is not None and p.stdout.readline().strip() == "locked"
        with pytest.raises(OutputError, match="in use by another hand-design run"):
            compare_hands(toml, tmp_path / "out")
    finally:
        p.kill()
        p.wait(timeout=30)
    assert os.listdir(tmp_path / "out") == [LOCK_NAME]


@pytest.mark.parametrize(
    ("setup", "output", "needle"),
    [
        (lambda t: (t / "afile").write_text("x"), "afile/out", "'{t}/afile' is a file"),
        (
            lambda t: (t / "out").mkdir() or (t / "out" / "figures").write_text("x"),
            "out",
            "'{t}/out/figures' is a file",
        ),
        (lambda t: None, "/sys/hand_design_out", "/sys/hand_design_out"),
    ],
    ids=["under a file", "figures a file", "read-only"],
)
def test_compare_output_errors_name_the_culprit(tmp_path, capsys, setup, output, needle):
    toml = tmp_path / "hands.toml"
    toml.write_text(HAND.format(name="a"))
    setup(tmp_path)
    before = tree(tmp_path)
    out = output if output.startswith("/") else str(tmp_path / output)
    assert main(["compare", str(toml), "-o", out, "--quiet"]) == 2
    one_error(capsys, needle.format(t=tmp_path))
    assert tree(tmp_path) == before


def test_a_300_character_hand_name_is_refused_before_anything_is_written(tmp_path):
    toml = tmp_path / "hands.toml"
    toml.write_text(HAND.format(name="h" * 300))
    with pytest.raises(ConfigError, match=r"hand\[0\]\.name"):
        compare_hands(toml, tmp_path / "out")
    assert not (tmp_path / "out").exists()


# ---------------------------------------------------------------------- validation before side effects


@pytest.mark.parametrize("kind", ["a file", "under /proc", "out/cache a file", "its urdf/ a file"])
def test_an_unusable_cache_dir_is_one_line_and_leaves_nothing(tmp_path, capsys, kind):
    (tmp_path / "afile").write_text("x")
    cache = {"a file": tmp_path / "afile", "under /proc": Path("/proc/self/hd_cache")}.get(kind)
    if kind == "out/cache a file":
        (tmp_path / "out").mkdir()
        (tmp_path / "out" / "cache").write_text("x")
        cache = tmp_path / "out" / "cache" / "sub"
    if kind == "its urdf/ a file":
        (tmp_path / "c").mkdir()
        (tmp_path / "c" / "urdf").write_text("x")
        cache = tmp_path / "c"
    before = tree(tmp_path)
    for command in ("reproduce", "optimise"):
        assert main([command, "--cache-dir", str(cache), "-o", str(tmp_path / "o2"), "--quiet"]) == 2
        one_error(capsys, "--cache-dir DIR or --no-cache")
        assert tree(tmp_path) == before


def test_a_run_refused_mid_way_leaves_no_folder(tmp_path, monkeypatch, capsys):
    """An unreachable scheduler, a voxel too fine for the keys, a config refused after the cache got entries."""
    (tmp_path / "fine.toml").write_text(REDUCED_TOML.replace("[sampling]", "[sampling]\nvoxel_size = 1e-12"))
    assert main(["reproduce", "--config", str(tmp_path / "fine.toml"), "-o", str(tmp_path / "a"), "--no-cache",
                 "--executor", "serial", "--quiet"]) == 2  # fmt: skip
    one_error(capsys, "too fine")
    from hand_design.study import optimise, run

    def unreachable(*a, cache=None, **k):
        cache.store_json("k" * 64, 1)  # a cache entry made before the refusal
        raise ExecutorError("cannot reach the dask scheduler at 'tcp://127.0.0.1:1'")

    monkeypatch.setattr(run, "run_study", unreachable)
    monkeypatch.setattr(optimise, "run_optimise", unreachable)
    for command in ("reproduce", "optimise"):
        out = tmp_path / command
        assert main([command, "-o", str(out), "--cache-dir", str(out / "cache"), "--quiet"]) == 2
        one_error(capsys, "dask scheduler")
        assert not out.exists()
    assert sorted(os.listdir(tmp_path)) == ["fine.toml"]


# ---------------------------------------------------------------------- temporary folders


def test_run_folders_of_dead_runs_are_removed_and_live_ones_kept(tmp_path, monkeypatch):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    gone = tmp_path / f"{RUN_PREFIX}{dead.pid}_x1"
    live = tmp_path / f"{RUN_PREFIX}{os.getpid()}_x2"
    other = tmp_path / "pymp-notours"
    for d in (gone, live, other):
        (d / "pymp-abc").mkdir(parents=True)
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    assert main(["urdf", "-o", str(tmp_path / "x.urdf")]) == 0
    assert not gone.exists() and live.exists() and other.exists()
    assert sorted(os.listdir(tmp_path)) == sorted([live.name, other.name, "x.urdf"])  # its own is gone too
    assert remove_dead_runs(tmp_path) == []


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL])
def test_a_signalled_run_leaves_no_temporary_folder(tmp_path, sig):
    """SIGTERM: the run's TMPDIR (multiprocessing's pymp-* inside) is removed; SIGKILL: by the next run."""
    tmp = Path(tempfile.mkdtemp(prefix="hdw", dir="/tmp"))  # short: multiprocessing's socket paths go inside
    (tmp_path / "study.toml").write_text(REDUCED_TOML)
    env = {**os.environ, "PYTHONPATH": str(ROOT), "TMPDIR": str(tmp)}
    cmd = [sys.executable, "-m", "hand_design", "reproduce", "--config", "study.toml", "-o", "out", "--no-cache",
           "--quiet", "--executor", "processes", "--workers", "2"]  # fmt: skip
    p = subprocess.Popen(cmd, cwd=tmp_path, env=env, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 60
    while not list(tmp.glob(f"{RUN_PREFIX}*/pymp-*")) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert list(tmp.glob(f"{RUN_PREFIX}*/pymp-*")), p.poll()
    p.send_signal(sig)
    assert p.wait(timeout=60) == (143 if sig == signal.SIGTERM else -9)
    time.sleep(0.5)
    if sig == signal.SIGKILL:
        assert len(os.listdir(tmp)) == 1
        subprocess.run([sys.executable, "-m", "hand_design", "urdf", "-o", "-"], env=env, check=True,
                       capture_output=True, timeout=120)  # fmt: skip
    left = os.listdir(tmp)
    tmp.rmdir()
    assert left == [] and not (tmp_path / "out" / "summary.json").exists()


@pytest.mark.slow  # two whole reproduce runs
def test_sigint_in_a_real_processs_write_phase_completes_the_set_then_exits_130(tmp_path):
    """A whole process: SIGINT (sent by the process itself at its first move into place) is held until every file
    and summary.json are in place; then it exits 130, with the set equal to an uninterrupted run's."""
    (tmp_path / "study.toml").write_text(REDUCED_TOML)
    code = (
        "import os, signal, sys; from hand_design.cli import main; real = os.replace\n"
        "def replace(a, b, **k):\n"
        "    if os.path.basename(str(b)) == 'designs.csv': os.kill(os.getpid(), signal.SIGINT)\n"
        "    return real(a, b, **k)\n"
        "os.replace = replace; sys.exit(main(sys.argv[1:]))\n"
    )
    args = ["reproduce", "--config", "study.toml", "--no-cache", "--quiet", "-o"]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    run = [subprocess.run([sys.executable, *how, *args, out], cwd=tmp_path, env=env, capture_output=True,
                          text=True, timeout=300) for how, out in ((["-c", code], "interrupted"),
                                                                   (["-m", "hand_design"], "whole"))]  # fmt: skip
    assert run[0].returncode == 130 and run[1].returncode == 0, (run[0].stderr, run[1].stderr)
    assert output_bytes(tmp_path / "interrupted") == output_bytes(tmp_path / "whole")
    assert not [p for p in (tmp_path / "interrupted").rglob("*") if p.name.endswith(".tmp") or p.name == LOCK_NAME]


def test_show_html_dash_is_stdout(capsys):
    assert main(["show", "--model", str(FIXTURE), "--tip", "f3_tip", "--html", "-", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "<title>MeshCat</title>" in out and "wrote" not in out


def test_compare_checks_every_hand_before_it_evaluates_or_writes(tmp_path, capsys, monkeypatch):
    """A bad second hand (a tip its model lacks) is refused before the first is evaluated, and nothing is made."""
    from hand_design.study import compare

    evaluated = []
    monkeypatch.setattr(compare, "evaluate_hand", lambda *a, **k: evaluated.append(a) or pytest.fail("evaluated"))
    toml = tmp_path / "hands.toml"
    toml.write_text(HAND.format(name="good") + HAND.format(name="bad").replace('"f3_tip"', '"no_such_tip"'))
    out = tmp_path / "out"
    assert main(["compare", str(toml), "-o", str(out)]) == 2
    one_error(capsys, "hand 'bad'", "no_such_tip")
    assert not evaluated and not out.exists()
