"""On-disk cache of per-design chain metrics.

An entry holds every :class:`~hand_design.metrics.ChainMetrics` of one chain
design (the thumb, or the four fingers of a finger design). Its key is the
sha256 of everything the result depends on: the URDF text, the chains, the grid
(joint step, sensitivity hold), voxel size and eps, the engine settings and the
package version. Entries are written atomically, and each ends with the sha256
of its own bytes, so a truncated or corrupted entry is detected, reported and
recomputed, never trusted.

File layout: ``MAGIC``, 8-byte little-endian header length, JSON header, the
int64 voxel keys of each chain in order, then the uint64 orientation masks of
each chain that has them (``bins`` > 0 in its header: ``n_keys x words``), and a
32-byte sha256 of all that precedes.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import struct
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .._io import atomic_write_bytes, atomic_write_text
from ..exceptions import InvalidParameterError
from ..metrics import ChainMetrics
from ..voxels import VoxelSet

log = logging.getLogger("hand_design.cache")

MAGIC = b"HDCACHE1\n"
FORMAT = 2


def content_key(payload: object) -> str:
    """The content key of a JSON-ready value: the hex sha256 of its JSON text with sorted keys.

    Floats are written as their repr, so equal keys mean equal inputs. This is the
    one hashing helper of the study: cache keys, checksums of small entries, the
    figures' manifest.
    """
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()


def encode(key: str, chains: Sequence[ChainMetrics]) -> bytes:
    """Serialise chain metrics to entry bytes."""
    header = {
        "format": FORMAT,
        "key": key,
        "chains": [
            {
                "chain": m.chain,
                "lengths": list(m.lengths),
                "joint_step": m.joint_step,
                "n_configurations": m.n_configurations,
                "manipulability": m.manipulability,
                "sensitivity": m.sensitivity,
                "voxel_size": m.voxel_size,
                "n_keys": m.voxels.count,
                "bins": m.voxels.bins if m.voxels.orientations is not None else 0,
                "rank": m.rank,
                "measure": m.measure,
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
    n_keys = sum(int(c["n_keys"]) for c in header["chains"])
    n_words = sum(int(c["n_keys"]) * ((int(c["bins"]) + 63) // 64) for c in header["chains"])
    if len(body) != 8 * (n_keys + n_words):
        raise InvalidParameterError("voxel key and mask counts do not match the header", name="cache entry")
    keys = np.frombuffer(body[: 8 * n_keys], dtype="<i8").astype(np.int64)
    words = np.frombuffer(body[8 * n_keys :], dtype="<u8").astype(np.uint64)
    out = []
    offset = moffset = 0
    for c in header["chains"]:
        k = keys[offset : offset + c["n_keys"]]
        offset += c["n_keys"]
        bins = int(c["bins"])
        masks = None
        if bins:
            w = (bins + 63) // 64
            masks = words[moffset : moffset + c["n_keys"] * w].reshape(c["n_keys"], w)
            moffset += c["n_keys"] * w
        out.append(
            ChainMetrics(
                chain=c["chain"],
                lengths=tuple(c["lengths"]),
                joint_step=c["joint_step"],
                n_configurations=c["n_configurations"],
                manipulability=c["manipulability"],
                sensitivity=c["sensitivity"],
                voxels=VoxelSet(k, c["voxel_size"], masks, bins),
                rank=int(c["rank"]),
                measure=str(c["measure"]),
            )
        )
    return tuple(out)


class DesignCache:
    """Directory of cache entries; ``None`` disables caching.

    Attributes:
        directory: The cache root (entries under ``designs/``, URDFs under ``urdf/``, tables under ``tables/``).
        corrupt: Number of corrupt entries found (and discarded) so far.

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

    def _path(self, key: str) -> Path:
        assert self.directory is not None
        return self.directory / "designs" / key[:2] / f"{key}.hdc"

    def load(self, key: str) -> tuple[ChainMetrics, ...] | None:
        """The entry for ``key``, or None when missing or corrupt (then reported and removed)."""
        if self.directory is None:
            return None
        path = self._path(key)
        try:
            data = path.read_bytes()
        except FileNotFoundError:
            return None
        except OSError as exc:
            log.warning("cache entry %s unreadable (%s); recomputing", path, exc)
            self.corrupt += 1
            return None
        try:
            return decode(data, key)
        except (ValueError, KeyError, TypeError, json.JSONDecodeError, struct.error) as exc:
            log.warning("cache entry %s is corrupt (%s); recomputing", path, exc)
            self.corrupt += 1
            try:
                path.unlink()
            except OSError:
                pass
            return None

    def store(self, key: str, chains: Sequence[ChainMetrics]) -> None:
        """Write the entry for ``key`` atomically."""
        if self.directory is None:
            return
        path = self._path(key)
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_bytes(path, encode(key, chains), durable=False)  # checksummed: no fsync needed

    # ------------------------------------------------------------------ small JSON entries
    def _json_path(self, key: str) -> Path:
        assert self.directory is not None
        return self.directory / "small" / f"{key}.json"

    def load_json(self, key: str) -> Any:
        """A small JSON entry, or None when missing or corrupt (then reported)."""
        if self.directory is None:
            return None
        path = self._json_path(key)
        try:
            doc = json.loads(path.read_text(encoding="utf-8"))
            if doc["key"] != key or doc["sha256"] != content_key(doc["value"]):
                raise InvalidParameterError("checksum mismatch", name="cache entry")
            return doc["value"]
        except FileNotFoundError:
            return None
        except (OSError, ValueError, KeyError, TypeError) as exc:
            log.warning("cache entry %s is corrupt (%s); recomputing", path, exc)
            self.corrupt += 1
            return None

    def store_json(self, key: str, value: object) -> None:
        """Write a small JSON entry atomically."""
        if self.directory is None:
            return
        path = self._json_path(key)
        path.parent.mkdir(parents=True, exist_ok=True)
        doc = {"key": key, "sha256": content_key(value), "value": value}
        atomic_write_text(path, json.dumps(doc, sort_keys=True), durable=False)  # checksummed
