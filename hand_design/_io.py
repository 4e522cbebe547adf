"""File input and output: atomic writes (a temporary file beside the target, then ``os.replace``), bounded reads."""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO

from .exceptions import OutputError


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike[str], mode: str = "w", *, durable: bool = True) -> Iterator[IO]:
    """Open a temporary file that replaces ``path`` only when the block succeeds.

    Nothing is left at ``path`` (or beside it) when the block raises. With
    ``durable`` the data is flushed to disk (``fsync``) before the rename, so a
    power cut cannot leave an empty file at ``path``; cache entries, which carry
    their own checksum, skip it (a few ms per file).

    Raises:
        OutputError: The directory does not exist or is not writable.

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


def read_bounded(path: str | os.PathLike[str], limit: int) -> bytes:
    """The bytes of ``path``, reading at most ``limit + 1`` of them.

    Raises:
        OSError: The file cannot be read.
        ValueError: The file holds more than ``limit`` bytes.

    """
    with open(path, "rb") as fh:
        data = fh.read(limit + 1)
    if len(data) > limit:
        raise ValueError(f"{os.fspath(path)!r} holds more than {limit} bytes")
    return data
