"""On-disk cache of per-design chain metrics, one per user (:func:`cache_root`), shared by concurrent runs.

An entry holds the :class:`~hand_design.metrics.ChainMetrics` of one chain design, under the sha256 of everything
they depend on. It is written to a temporary file and renamed over the entry, so a reader sees a whole entry or
none; it ends with the sha256 of its bytes, so a corrupt entry is reported and recomputed. Layout: ``MAGIC``,
8-byte little-endian header length, JSON header, each chain's int64 voxel keys, each binned chain's uint64
orientation masks (``n_keys x words``), and the sha256 of all that precedes.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import os
import struct
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .._io import atomic_write_bytes, output_dir, read_bounded, remove_temporary
from ..exceptions import InvalidParameterError, OutputError
from ..metrics import ChainMetrics
from ..voxels import VoxelSet

log = logging.getLogger("hand_design.cache")

MAGIC = b"HDCACHE1\n"
FORMAT = 2
_FIELDS = ("chain", "joint_step", "n_configurations", "manipulability", "sensitivity", "rank", "measure")
#: Fields an older entry may lack (read as None): entries before collisions were tested.
_LATER = ("collision_free_fraction",)


def content_key(payload: object) -> str:
    """The content key of a JSON-ready value: the hex sha256 of its JSON text with sorted keys (the one hash)."""
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()


def encode(key: str, chains: Sequence[ChainMetrics]) -> bytes:
    """Serialise chain metrics to entry bytes."""
    header = {
        "format": FORMAT,
        "key": key,
        "chains": [
            {
                **{k: getattr(m, k) for k in (*_FIELDS, *_LATER)},
                "lengths": list(m.lengths),
                "voxel_size": m.voxel_size,
                "n_keys": m.voxels.count,
                "bins": m.voxels.bins if m.voxels.orientations is not None else 0,
            }
            for m in chains
        ],
    }
    head = json.dumps(header, sort_keys=True).encode()
    body = b"".join(np.ascontiguousarray(m.voxels.keys, dtype="<i8").tobytes() for m in chains)
    body += b"".join(
        np.ascontiguousarray(m.voxels.orientations, dtype="<u8").tobytes()
        for m in chains
        if m.voxels.orientations is not None
    )
    data = MAGIC + struct.pack("<Q", len(head)) + head + body
    return data + hashlib.sha256(data).digest()


def decode(data: bytes, key: str) -> tuple[ChainMetrics, ...]:
    """Parse entry bytes; raise InvalidParameterError (a ValueError) when anything is off."""
    if len(data) < len(MAGIC) + 8 + 32 or not data.startswith(MAGIC):
        raise InvalidParameterError("not a cache entry (bad magic or too short)", name="cache entry")
    payload, digest = data[:-32], data[-32:]
    if hashlib.sha256(payload).digest() != digest:
        raise InvalidParameterError("checksum mismatch (truncated or corrupted)", name="cache entry")
    (n,) = struct.unpack_from("<Q", payload, len(MAGIC))
    start = len(MAGIC) + 8
    header = json.loads(payload[start : start + n])
    if header.get("format") != FORMAT or header.get("key") != key:
        raise InvalidParameterError("entry is for another key or format", name="cache entry")
    body = payload[start + n :]
    sizes = [(int(c["n_keys"]), (int(c["bins"]) + 63) // 64) for c in header["chains"]]
    n_keys, n_words = sum(k for k, _ in sizes), sum(k * w for k, w in sizes)
    if len(body) != 8 * (n_keys + n_words):
        raise InvalidParameterError("voxel key and mask counts do not match the header", name="cache entry")
    keys = np.frombuffer(body[: 8 * n_keys], dtype="<i8").astype(np.int64)
    words = np.frombuffer(body[8 * n_keys :], dtype="<u8").astype(np.uint64)
    out = []
    offset = moffset = 0
    for c, (n, w) in zip(header["chains"], sizes):
        masks = words[moffset : moffset + n * w].reshape(n, w) if w else None
        voxels = VoxelSet(keys[offset : offset + n], c["voxel_size"], masks, int(c["bins"]))
        offset, moffset = offset + n, moffset + n * w
        later = {k: c.get(k) for k in _LATER}
        out.append(ChainMetrics(lengths=tuple(c["lengths"]), voxels=voxels, **{k: c[k] for k in _FIELDS}, **later))
    return tuple(out)


class DesignCache:
    """Directory of cache entries (``designs/``, ``urdf/``, ``tables/``, ``small/``); ``None`` disables caching.

    ``corrupt`` counts the corrupt entries found (and discarded) so far.
    """

    def __init__(self, directory: str | os.PathLike[str] | None) -> None:
        self.directory = None if directory is None else Path(directory)
        self.corrupt = 0

    @property
    def urdf_dir(self) -> Path | None:
        """Where generated URDFs are cached."""
        return None if self.directory is None else self.directory / "urdf"

    @property
    def tables_dir(self) -> Path | None:
        """Where written tables are cached (see :func:`hand_design.study.outputs.write_outputs`)."""
        return None if self.directory is None else self.directory / "tables"

    def _path(self, key: str, kind: str = "designs") -> Path:
        assert self.directory is not None
        if kind == "small":
            return self.directory / "small" / f"{key}.json"
        return self.directory / "designs" / key[:2] / f"{key}.hdc"

    def _read(self, key: str, kind: str, parse: Callable[[bytes], Any]) -> Any:
        """``parse`` of the entry's bytes, or None when missing or corrupt (then reported and removed)."""
        if self.directory is None:
            return None
        path = self._path(key, kind)
        try:
            return parse(read_bounded(path, ENTRY_LIMIT))
        except FileNotFoundError:
            return None
        except (OSError, ValueError, KeyError, TypeError, struct.error) as exc:
            log.warning("cache entry %s is corrupt or unreadable (%s); recomputing", path, exc)
            self.corrupt += 1
            with contextlib.suppress(OSError):
                path.unlink()
            return None

    def _write(self, key: str, kind: str, data: bytes) -> None:
        if self.directory is not None:
            path = self._path(key, kind)
            output_dir(path.parent)  # a real folder, not a link
            atomic_write_bytes(path, data, durable=False)  # checksummed: no fsync needed

    def load(self, key: str) -> tuple[ChainMetrics, ...] | None:
        """The entry for ``key``, or None when missing or corrupt (then reported and removed)."""
        return self._read(key, "designs", lambda data: decode(data, key))

    def store(self, key: str, chains: Sequence[ChainMetrics]) -> None:
        """Write the entry for ``key`` atomically."""
        self._write(key, "designs", encode(key, chains))

    def load_json(self, key: str) -> Any:
        """A small JSON entry, or None when missing or corrupt (then reported and removed)."""

        def parse(data: bytes) -> Any:
            doc = json.loads(data)
            if doc["key"] != key or doc["sha256"] != content_key(doc["value"]):
                raise InvalidParameterError("checksum mismatch", name="cache entry")
            return doc["value"]

        return self._read(key, "small", parse)

    def store_json(self, key: str, value: object) -> None:
        """Write a small JSON entry atomically."""
        doc = {"key": key, "sha256": content_key(value), "value": value}
        self._write(key, "small", json.dumps(doc, sort_keys=True).encode())


#: Largest cache entry read (bytes); a longer one is corrupt.
ENTRY_LIMIT = 2**31

#: Environment variable naming the design cache folder (an absolute path).
CACHE_ENV = "HAND_DESIGN_CACHE"
#: The cache's folder under ``$XDG_CACHE_HOME`` (or ``~/.cache``).
CACHE_NAME = "hand_design"


def cache_location(
    cache_dir: str | os.PathLike[str] | None = None, environ: Mapping[str, str] | None = None
) -> tuple[Path, str]:
    """The design cache folder, and what chose it.

    The first of these wins: ``cache_dir`` (``--cache-dir``, taken as given), ``$HAND_DESIGN_CACHE``,
    ``$XDG_CACHE_HOME/hand_design``, ``~/.cache/hand_design``. An empty variable counts as unset. A relative
    ``XDG_CACHE_HOME`` is ignored (as the XDG specification asks); a relative ``HAND_DESIGN_CACHE`` is an error, and
    so are an empty ``cache_dir`` and no known home folder (OutputError). The source is ``"--cache-dir"``,
    ``"HAND_DESIGN_CACHE"``, ``"XDG_CACHE_HOME"`` or ``"HOME"``.
    """
    env = os.environ if environ is None else environ
    if cache_dir is not None:
        if not os.fspath(cache_dir):
            raise OutputError("--cache-dir '' is empty: give a folder, or --no-cache")
        return Path(cache_dir), "--cache-dir"
    value = env.get(CACHE_ENV, "")
    if value:
        if not os.path.isabs(value):
            raise OutputError(
                f"{CACHE_ENV}={value!r} is not an absolute path: set it to an absolute folder, "
                "or pass --cache-dir DIR or --no-cache"
            )
        return Path(value), CACHE_ENV
    xdg = env.get("XDG_CACHE_HOME", "")
    if os.path.isabs(xdg):
        return Path(xdg) / CACHE_NAME, "XDG_CACHE_HOME"
    home = env.get("HOME", "")
    if not os.path.isabs(home):  # the user account's home folder (the password database)
        try:
            import pwd

            home = pwd.getpwuid(os.getuid()).pw_dir
        except (ImportError, KeyError, OSError):
            home = ""
    if not os.path.isabs(home):
        raise OutputError(
            f"no design cache folder: HOME is not an absolute path and neither {CACHE_ENV} nor XDG_CACHE_HOME "
            "is set; pass --cache-dir DIR or --no-cache"
        )
    return Path(home) / ".cache" / CACHE_NAME, "HOME"


def cache_root(
    cache_dir: str | os.PathLike[str] | None = None, *, enabled: bool = True, environ: Mapping[str, str] | None = None
) -> DesignCache:
    """The user's design cache (:func:`cache_location`), its folder created; a disabled cache unless ``enabled``.

    ``cache_dir`` is ``--cache-dir``; ``enabled=False`` (``--no-cache``) looks nothing up and creates nothing. Raises
    OutputError when the folder cannot be used (it is a file, or cannot be created or written); the message names it,
    what chose it, and the flags that avoid it.
    """
    if not enabled:
        return DesignCache(None)
    path, source = cache_location(cache_dir, environ)
    where = f"the design cache folder {str(path)!r} (from {source})"
    fix = "pass --cache-dir DIR or --no-cache"
    if source == CACHE_ENV:
        fix = f"set {CACHE_ENV} to another folder, or {fix}"
    if path.exists() and not path.is_dir():
        raise OutputError(f"{where} exists and is not a directory; {fix}")
    try:  # the folder may be a link to a folder; its subfolders may not
        subfolders = ("designs", "small", "urdf", "tables")
        top = output_dir(path.resolve() if path.is_dir() else path, *subfolders, create=False)
        output_dir(top, *subfolders)
        for sub in ("urdf", "tables"):  # what killed writers left (an hour old: not another run's, mid-write)
            remove_temporary(top / sub, min_age=3600)
    except OutputError as exc:
        raise OutputError(f"{where}: {exc}; {fix}") from exc
    return DesignCache(path)
