"""A run's temporary folder (``TMPDIR``), removed on every exit, SIGTERM included, or by the next run after SIGKILL."""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import signal
import tempfile
import threading
from collections.abc import Iterator
from pathlib import Path

#: Prefix of a run's temporary folder (:func:`run_temporary`), followed by its process id and ``_``.
RUN_PREFIX = "hd_run_"


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # another user's
        pass
    return True


def remove_dead_runs(base: str | os.PathLike[str]) -> list[Path]:
    """Remove (and return) the run folders (:func:`run_temporary`) of ours in ``base`` whose process is gone."""
    removed = []
    with contextlib.suppress(OSError):
        for e in os.scandir(base):
            m = re.fullmatch(rf"{RUN_PREFIX}(\d+)_\w+", e.name)
            if m and e.is_dir(follow_symlinks=False) and e.stat(follow_symlinks=False).st_uid == os.getuid():
                if not _alive(int(m[1])):
                    shutil.rmtree(e.path, ignore_errors=True)
                    removed.append(Path(e.path))
    return removed


def _sigterm(signum: int, frame: object) -> None:
    raise SystemExit(128 + signum)


def _forget_multiprocessing_tempdir(d: str) -> None:
    """Run multiprocessing's own clean-up of its ``pymp-*`` folder now, if that is in ``d`` (about to go).

    Its socket (and its forkserver's) are in there: the next use in this process makes a new folder and server.
    The standard library offers no public call for this, so it goes through ``multiprocessing.util`` internals.
    """
    import multiprocessing.util as mp_util
    from multiprocessing import forkserver

    mp_dir = mp_util.process.current_process()._config.get("tempdir")  # type: ignore[attr-defined]
    if mp_dir is None or not os.path.abspath(mp_dir).startswith(d + os.sep):
        return
    if str(getattr(forkserver._forkserver, "_forkserver_address", None) or "").startswith(d + os.sep):
        forkserver._forkserver._stop()  # type: ignore[attr-defined]
    for f in list(mp_util._finalizer_registry.values()):  # type: ignore[attr-defined]
        if getattr(f, "_args", ())[1:] == (mp_dir,):
            f()


@contextlib.contextmanager
def run_temporary() -> Iterator[Path]:
    """A temporary folder for the block (``TMPDIR``: ours and multiprocessing's go inside), removed when it ends.

    SIGTERM raises SystemExit in the block, so it ends then too; the folders that dead runs (SIGKILL) left are
    removed first (:func:`remove_dead_runs`).
    """
    base = tempfile.gettempdir()
    remove_dead_runs(base)
    main = threading.current_thread() is threading.main_thread()
    handler = signal.signal(signal.SIGTERM, _sigterm) if main else None
    # multiprocessing's sockets go inside: within AF_UNIX's 108 bytes
    d = tempfile.mkdtemp(prefix=f"{RUN_PREFIX}{os.getpid()}_", dir=base) if len(os.path.abspath(base)) < 60 else base
    old = tempfile.tempdir, os.environ.get("TMPDIR")
    tempfile.tempdir, os.environ["TMPDIR"] = d, d
    try:
        yield Path(d)
    finally:
        if handler is not None:
            signal.signal(signal.SIGTERM, handler)
        tempfile.tempdir = old[0]
        os.environ.pop("TMPDIR") if old[1] is None else os.environ.__setitem__("TMPDIR", old[1])
        with contextlib.suppress(AttributeError, IndexError):  # CPython 3.8-3.13 internals; else rmtree alone
            _forget_multiprocessing_tempdir(d)
        if d != base:
            shutil.rmtree(d, ignore_errors=True)
