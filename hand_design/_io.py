"""File input and output: atomic writes, leftover temporary files, output-folder locks, bounded reads."""

from __future__ import annotations

import contextlib
import errno
import fnmatch
import logging
import os
import re
import shutil
import signal
import stat
import sys
import tempfile
import threading
import time
from collections.abc import Collection, Iterable, Iterator
from pathlib import Path
from typing import IO

from .exceptions import InvalidParameterError, OutputError

#: Name of the lock file of an output folder (empty; removed when the run ends, left only by a killed run).
LOCK_NAME = ".lock"

# mkstemp's names: the prefix, 8 characters of [a-z0-9_], the suffix.
_TEMPORARY = re.compile(r"\.(?P<name>.+)\.[a-z0-9_]{8}\.tmp")

_held: dict[Path, int] = {}  # output folders this process has locked: how many times
_staged: dict[str, Staging] = {}  # absolute folders whose atomic writes are staged (:func:`staging`)

_KINDS = ((stat.S_ISLNK, "a symbolic link"), (stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO"),
          (stat.S_ISCHR, "a device node"), (stat.S_ISBLK, "a device node"), (stat.S_ISSOCK, "a socket"))  # fmt: skip


def _kind(mode: int) -> str:
    return next((name for test, name in _KINDS if test(mode)), "a file" if stat.S_ISREG(mode) else "a special file")


def check_target(path: str | os.PathLike[str]) -> None:
    """Raise :class:`OutputError` unless ``path`` is missing or a regular file (a link or node is never replaced)."""
    try:
        mode = os.lstat(path).st_mode
    except FileNotFoundError:
        return
    except OSError as exc:
        raise OutputError(f"cannot write {os.fspath(path)!r}: {exc.strerror or exc}") from exc
    if not stat.S_ISREG(mode):
        raise OutputError(f"{os.fspath(path)!r} is {_kind(mode)}: it is not replaced; remove it or write elsewhere")


def _culprit(path: Path) -> str:
    """Why the folder ``path`` cannot be created: the first of its ancestors that is not a folder, or ''."""
    for p in reversed((path, *path.parents)):
        with contextlib.suppress(OSError):
            mode = os.lstat(p).st_mode
            if not stat.S_ISDIR(mode) and not (p != path and stat.S_ISLNK(mode) and p.is_dir()):
                return f"{str(p)!r} is {_kind(mode)}"
    return ""


def output_dir(path: str | os.PathLike[str], *subfolders: str, create: bool = True) -> Path:
    """Create the output folder ``path`` (and its parents) and its ``subfolders`` (unless not ``create``); return it.

    Each must be (or become) a real folder: a symbolic link, file or special file there is an :class:`OutputError`
    naming it, never followed. So is a folder that cannot be created or written.
    """
    top = Path(path)
    for d in (top, *(top / s for s in subfolders)):
        try:
            mode = os.lstat(d).st_mode
        except (FileNotFoundError, NotADirectoryError):
            if d != top and not create:
                continue
            try:
                d.mkdir(parents=d == top)
            except FileExistsError:  # made meanwhile (another thread or run): checked below as any other
                mode = os.lstat(d).st_mode
            except OSError as exc:
                why = f"{exc.strerror or exc}" + (f" ({_culprit(d)})" if _culprit(d) else "")
                raise OutputError(f"cannot create the folder {str(d)!r}: {why}") from exc
            else:
                continue
        if not stat.S_ISDIR(mode):
            raise OutputError(f"{str(d)!r} is {_kind(mode)}, not a folder: remove it or write elsewhere")
    if not os.access(top, os.W_OK | os.X_OK):
        raise OutputError(f"folder {str(top)!r} is not writable")
    return top


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike[str], mode: str = "w", *, durable: bool = True) -> Iterator[IO]:
    """Open a temporary file beside ``path`` that replaces it only when the block succeeds (nothing left otherwise).

    ``durable``: ``fsync`` before the rename. Raises OutputError when the directory does not exist or is not writable.
    """
    target = Path(path)
    directory = target.parent if str(target.parent) else Path(".")
    check_target(target)
    staged = _staged.get(os.path.abspath(directory))
    if staged is not None:  # written beside its target, renamed into place by Staging.commit
        target = directory / f".{target.name}.{staged.token}.tmp"
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=directory)
    except OSError as exc:
        raise OutputError(f"cannot write {str(target)!r}: {exc.strerror or exc}") from exc
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        encoding, newline = (None, None) if "b" in mode else ("utf-8", "\n")
        with os.fdopen(fd, mode, encoding=encoding, newline=newline) as fh:
            yield fh
            fh.flush()
            if durable:
                os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException as exc:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        if isinstance(exc, OSError) and not isinstance(exc, OutputError):
            raise OutputError(f"cannot write {str(target)!r}: {exc.strerror or exc}") from exc
        raise


def atomic_write_text(path: str | os.PathLike[str], text: str, *, durable: bool = True) -> None:
    """Write ``text`` to ``path`` atomically (UTF-8); see :func:`atomic_open` for ``durable``."""
    with atomic_open(path, "w", durable=durable) as fh:
        fh.write(text)


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes, *, durable: bool = True) -> None:
    """Write ``data`` to ``path`` atomically; see :func:`atomic_open` for ``durable``."""
    with atomic_open(path, "wb", durable=durable) as fh:
        fh.write(data)


def temporary_target(name: str) -> str | None:
    """The file name whose :func:`atomic_open` temporary file is called ``name``, or None."""
    m = _TEMPORARY.fullmatch(name)
    if m is None:
        return None
    return temporary_target(m.group("name")) or m.group("name")  # a staged file's own temporary file


def remove_temporary(
    directory: str | os.PathLike[str], targets: Collection[str] | None = None, *, min_age: float = 0.0
) -> list[Path]:
    """Remove and return the temporary files :func:`atomic_open` left in ``directory`` (a writer killed mid-write).

    Only those of names matching one of the ``fnmatch`` patterns ``targets`` (all when None), and at least
    ``min_age`` seconds old (in a folder other runs may be writing). Raises OutputError when one cannot be removed.
    """
    d = Path(directory)
    removed = []
    staged = _staged.get(os.path.abspath(d))
    with contextlib.suppress(FileNotFoundError, NotADirectoryError):
        for entry in sorted(os.scandir(d), key=lambda e: e.name):
            target = temporary_target(entry.name)
            keep = target is not None and (targets is None or any(fnmatch.fnmatchcase(target, t) for t in targets))
            if staged is not None and entry.name.endswith(f".{staged.token}.tmp"):  # this run's, staged
                continue
            if keep and entry.is_file(follow_symlinks=False) and entry.stat().st_mtime <= time.time() - min_age:
                remove_file(d / entry.name)
                removed.append(d / entry.name)
    return removed


def remove_file(path: str | os.PathLike[str]) -> None:
    """Remove ``path`` if it exists, or raise :class:`OutputError`."""
    try:
        Path(path).unlink(missing_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot remove {str(path)!r}: {exc.strerror or exc}") from exc


@contextlib.contextmanager
def output_lock(directory: str | os.PathLike[str]) -> Iterator[Path]:
    """Hold the advisory lock (``flock`` on ``directory/.lock``) of an output folder for the block; re-entrant.

    Yields the lock file. Without ``flock`` (some network file systems) a warning is logged and the block runs
    unlocked. Raises OutputError when another process holds the lock, or the lock file cannot be created.
    """
    d = Path(directory)
    path = d / LOCK_NAME
    key = d.resolve()
    if key in _held:
        _held[key] += 1
        try:
            yield path
        finally:
            _held[key] -= 1
        return
    check_target(path)
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_NONBLOCK, 0o666)
    except OSError as exc:
        raise OutputError(f"cannot create the lock file {str(path)!r}: {exc.strerror or exc}") from exc
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise OutputError(f"the lock file {str(path)!r} is not a regular file: remove it")
        if _flock(fd, path, d) and not os.path.samestat(os.fstat(fd), os.lstat(path)):  # unlinked by its holder
            raise OutputError(
                f"output directory {str(d)!r} is in use by another hand-design run (it just replaced the lock "
                f"{str(path)!r}); wait for that run to end, or write to another output directory"
            )
        _held[key] = 1
        try:
            yield path
        finally:
            del _held[key]
            with contextlib.suppress(OSError):  # still held: a run that opened it meanwhile sees it unlinked
                if os.path.samestat(os.fstat(fd), os.lstat(path)):
                    os.unlink(path)
    finally:
        os.close(fd)  # releases the lock


def _flock(fd: int, path: Path, directory: Path) -> bool:
    """Lock ``fd`` (OutputError: another run holds it); whether it is locked (False: no ``flock`` here)."""
    if sys.platform == "win32":  # pragma: no cover
        return False
    import fcntl

    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        return True
    except BlockingIOError:
        raise OutputError(
            f"output directory {str(directory)!r} is in use by another hand-design run (it holds the lock "
            f"{str(path)!r}); wait for that run to end, or write to another output directory"
        ) from None
    except OSError as exc:
        logging.getLogger("hand_design").warning(
            "cannot lock %s (%s); running without the lock", path, exc.strerror or exc
        )
        return False


def read_bounded(path: str | os.PathLike[str], limit: int) -> bytes:
    """The bytes of regular file ``path`` (at most ``limit + 1`` read); InvalidParameterError if longer.

    OSError if unreadable or no regular file: a FIFO, device or folder is refused before and after opening (never
    blocking).
    """
    _regular(os.stat(path).st_mode, path)
    with open(os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0)), "rb") as fh:
        _regular(os.fstat(fh.fileno()).st_mode, path)
        data = fh.read(limit + 1)
    if len(data) > limit:
        raise InvalidParameterError(f"{os.fspath(path)!r} holds more than {limit} bytes", name="path", value=path)
    return data


class Staging:
    """One run's outputs in ``folders``, staged: see :func:`staging`."""

    def __init__(self, folders: Iterable[str | os.PathLike[str]]) -> None:
        self.folders = [Path(f) for f in folders]
        self.token = os.urandom(6).hex()[:8]

    def staged(self) -> list[tuple[Path, Path]]:
        """The staged files and their targets, sorted."""
        pattern = re.compile(rf"\.(?P<name>.+)\.{self.token}\.tmp")
        found = []
        for d in self.folders:
            with contextlib.suppress(FileNotFoundError, NotADirectoryError):
                found += [(d / n, d / m["name"]) for n in sorted(os.listdir(d)) if (m := pattern.fullmatch(n))]
        return found

    def commit(self, remove: Iterable[Path] = (), last: str = "summary.json") -> list[Path]:
        """Remove the old ``last`` and the stale outputs ``remove``, move every staged file into place, ``last`` last.

        SIGINT and SIGTERM wait until it is done. Returns the targets; OutputError when one cannot be written.
        """
        pairs = sorted(self.staged(), key=lambda p: p[1].name == last)
        for _, target in pairs:
            check_target(target)
        with _signals_held():
            for p in [*(t for _, t in pairs if t.name == last), *remove]:
                remove_file(p)
            for tmp, target in pairs:
                try:
                    os.replace(tmp, target)
                except OSError as exc:
                    raise OutputError(f"cannot write {str(target)!r}: {exc.strerror or exc}") from exc
        return [t for _, t in pairs]

    def discard(self) -> None:
        """Remove every staged file."""
        for tmp, _ in self.staged():
            with contextlib.suppress(OSError):
                os.unlink(tmp)


@contextlib.contextmanager
def staging(folders: Iterable[str | os.PathLike[str]]) -> Iterator[Staging]:
    """Stage the block's atomic writes into ``folders`` (not their subfolders): all appear at :meth:`Staging.commit`.

    Each file is written as a temporary file beside its target (``.NAME.<token>.tmp``, swept by
    :func:`remove_temporary` after a kill); the ones not committed are removed when the block ends. Re-entrant: inside
    another staging of the first folder, that one is yielded.
    """
    keys = [os.path.abspath(f) for f in folders]
    if keys[0] in _staged:
        yield _staged[keys[0]]
        return
    st = Staging(folders)
    _staged.update(dict.fromkeys(keys, st))
    try:
        yield st
    finally:
        for k in keys:
            _staged.pop(k, None)
        st.discard()


@contextlib.contextmanager
def _signals_held() -> Iterator[None]:
    """Hold SIGINT and SIGTERM (in the main thread) for the block: they arrive when it ends."""
    held = threading.current_thread() is threading.main_thread() and hasattr(signal, "pthread_sigmask")
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM}) if held else None
    try:
        yield
    finally:
        if old is not None:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)


@contextlib.contextmanager
def new_output(path: str | os.PathLike[str]) -> Iterator[None]:
    """Undo the folder ``path`` if the block fails and ``path`` did not exist before it.

    On an error the folder is removed; on an interrupt (SIGINT, SIGTERM) only when nothing but its empty subfolders
    and lock file are in it (the design cache, if under it, is kept for a resumed run).
    """
    fresh = not os.path.lexists(path)
    try:
        yield
    except Exception:
        if fresh:
            shutil.rmtree(path, ignore_errors=True)
        raise
    except BaseException:
        if fresh:
            for d, _, files in os.walk(path, topdown=False):
                with contextlib.suppress(OSError):
                    if files == [LOCK_NAME]:
                        os.unlink(os.path.join(d, LOCK_NAME))
                    os.rmdir(d)
        raise


def _regular(mode: int, path: str | os.PathLike[str]) -> None:
    if not stat.S_ISREG(mode):
        raise OSError(errno.EINVAL, f"it is {_kind(mode)}, not a regular file", os.fspath(path))
