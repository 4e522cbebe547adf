import itertools
import sys
import time
from pathlib import Path

import psutil
import pytest

sys.path.insert(0, str(Path(__file__).parent))

if sys.platform == "linux":
    import ctypes

    # Orphans of a killed child (a forkserver, pool workers) are reparented to this process rather than to
    # init, so that no_orphans still sees them. They are not reaped: dead ones stay zombies until pytest exits.
    PR_SET_CHILD_SUBREAPER = 36
    ctypes.CDLL(None, use_errno=True).prctl(PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0)

#: Numbers the design cache folders of the tests.
_CACHE_NUMBERS = itertools.count()


@pytest.fixture(scope="session", autouse=True)
def user_cache_root(tmp_path_factory):
    """Keep every test off the real user cache: HAND_DESIGN_CACHE and XDG_CACHE_HOME point into a temporary folder.

    Set in ``os.environ``, so the CLI's subprocesses inherit them. Session and module fixtures run with the
    session's cache folder; each test gets a folder of its own (:func:`user_cache`).
    """
    root = tmp_path_factory.mktemp("user-cache")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("XDG_CACHE_HOME", str(root / "xdg"))
        mp.setenv("HAND_DESIGN_CACHE", str(root / "session"))
        yield root


@pytest.fixture(autouse=True)
def user_cache(user_cache_root, monkeypatch) -> Path:
    """This test's design cache folder, HAND_DESIGN_CACHE (not created until a run uses it).

    A fresh one per test, as ``OUTPUT/cache`` was when each output folder had its cache: a test that
    kills a run mid-sweep starts from an empty cache whatever ran before it.
    """
    path = user_cache_root / f"test-{next(_CACHE_NUMBERS)}"
    monkeypatch.setenv("HAND_DESIGN_CACHE", str(path))
    return path


#: Seconds a test's child processes get to exit after it ends.
ORPHAN_GRACE = 3.0


def _singletons() -> set[int]:
    """The forkserver and resource tracker multiprocessing starts once for this process and keeps until it exits."""
    from multiprocessing import forkserver, resource_tracker

    return {forkserver._forkserver._forkserver_pid, resource_tracker._resource_tracker._pid} - {None}


def _descendants() -> dict[tuple[int, float], psutil.Process]:
    """This process's live descendants by (pid, start time), multiprocessing's own helpers left out."""
    found = {}
    skip = _singletons()
    for p in psutil.Process().children(recursive=True):
        try:
            if p.pid in skip or p.status() == psutil.STATUS_ZOMBIE:
                continue
            found[(p.pid, p.create_time())] = p
        except psutil.NoSuchProcess:
            continue
    return found


def _alive(p: psutil.Process) -> bool:
    try:
        return p.is_running() and p.status() != psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return False


@pytest.fixture(autouse=True)
def no_orphans():
    """Fail a test whose child processes (at any depth) outlive it by more than ORPHAN_GRACE seconds.

    The leftovers are killed, so that the next test is not blamed for them.
    """
    before = set(_descendants())
    yield
    deadline = time.monotonic() + ORPHAN_GRACE
    while True:
        new = [p for key, p in _descendants().items() if key not in before]
        if not new or time.monotonic() > deadline:
            break
        time.sleep(0.05)
    new = [p for p in new if _alive(p)]
    if new:
        names = []
        for p in new:
            try:
                names.append(f"{p.pid} {' '.join(p.cmdline())[:120]}")
                p.kill()
            except psutil.NoSuchProcess:
                pass
        psutil.wait_procs(new, timeout=5)
        pytest.fail(f"{len(new)} child process(es) still alive {ORPHAN_GRACE:g} s after the test: " + "; ".join(names))
