"""File input and output: atomic writes, leftover temporary files, output-folder locks, bounded reads."""

from __future__ import annotations

import contextlib
import errno
import fnmatch
import logging
import os
import re
import stat
import sys
import tempfile
from collections.abc import Collection, Iterator
from pathlib import Path
from typing import IO

from .exceptions import InvalidParameterError, OutputError

#: Name of the lock file of an output folder (empty; it may stay after a run).
LOCK_NAME = ".lock"

# mkstemp's names: the prefix, 8 characters of [a-z0-9_], the suffix.
_TEMPORARY = re.compile(r"\.(?P<name>.+)\.[a-z0-9_]{8}\.tmp")

_held: dict[Path, int] = {}  # output folders this process has locked: how many times


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike[str], mode: str = "w", *, durable: bool = True) -> Iterator[IO]:
    """Open a temporary file beside ``path`` that replaces it only when the block succeeds (nothing left otherwise).

    ``durable``: ``fsync`` before the rename. Raises OutputError when the directory does not exist or is not writable.
    """
    target = Path(path)
    directory = target.parent if str(target.parent) else Path(".")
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
    return None if m is None else m.group("name")


def remove_temporary(directory: str | os.PathLike[str], targets: Collection[str] | None = None) -> list[Path]:
    """Remove and return the temporary files :func:`atomic_open` left in ``directory`` (a writer killed mid-write).

    Only those of names matching one of the ``fnmatch`` patterns ``targets`` (all when None). Raises OutputError
    when a temporary file cannot be removed.
    """
    d = Path(directory)
    removed = []
    with contextlib.suppress(FileNotFoundError, NotADirectoryError):
        for entry in sorted(os.scandir(d), key=lambda e: e.name):
            target = temporary_target(entry.name)
            keep = target is not None and (targets is None or any(fnmatch.fnmatchcase(target, t) for t in targets))
            if keep and entry.is_file(follow_symlinks=False):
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
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
    except OSError as exc:
        raise OutputError(f"cannot create the lock file {str(path)!r}: {exc.strerror or exc}") from exc
    try:
        _flock(fd, path, d)
        _held[key] = 1
        try:
            yield path
        finally:
            del _held[key]
    finally:
        os.close(fd)  # releases the lock


def _flock(fd: int, path: Path, directory: Path) -> None:
    if sys.platform == "win32":  # pragma: no cover
        return
    import fcntl

    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        raise OutputError(
            f"output directory {str(directory)!r} is in use by another hand-design run (it holds the lock "
            f"{str(path)!r}); wait for that run to end, or write to another output directory"
        ) from None
    except OSError as exc:
        logging.getLogger("hand_design").warning(
            "cannot lock %s (%s); running without the lock", path, exc.strerror or exc
        )


def read_bounded(path: str | os.PathLike[str], limit: int) -> bytes:
    """The bytes of regular file ``path`` (at most ``limit + 1`` read); InvalidParameterError if longer.

    OSError if unreadable or no regular file: a FIFO or device is refused before and after opening (never blocking).
    """
    _regular(os.stat(path).st_mode, path)
    with open(os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0)), "rb") as fh:
        _regular(os.fstat(fh.fileno()).st_mode, path)
        data = fh.read(limit + 1)
    if len(data) > limit:
        raise InvalidParameterError(f"{os.fspath(path)!r} holds more than {limit} bytes", name="path", value=path)
    return data


def _regular(mode: int, path: str | os.PathLike[str]) -> None:
    if not stat.S_ISREG(mode):
        kinds = {stat.S_IFDIR: "a directory", stat.S_IFIFO: "a FIFO", stat.S_IFCHR: "a device"}
        kind = kinds.get(stat.S_IFMT(mode), "a special file")
        raise OSError(errno.EINVAL, f"it is {kind}, not a regular file", os.fspath(path))
