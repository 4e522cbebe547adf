"""Voxel sets of workspaces (docs/method.md, "Metrics of one chain")."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import DTypeLike

from .budget import check_bytes
from .exceptions import GridError, GridTooLargeError, InvalidParameterError
from .grid import check_positive

#: Default face tolerance (an interpretation: docs/method.md, "Metrics of one chain").
VOXEL_EPS = 1e-9
#: Bits per axis in a voxel key.
KEY_BITS = 21
#: Offset added to each voxel coordinate in a key (coordinates lie in ``[-KEY_OFFSET, KEY_OFFSET)``).
KEY_OFFSET = 1 << (KEY_BITS - 1)
_MASK = (1 << KEY_BITS) - 1
#: Largest voxel edge accepted: beyond it a voxel's volume (edge cubed) overflows long before it means anything.
MAX_VOXEL_SIZE = 1e6


def check_voxel_size(value: object) -> float:
    """Return ``value`` as a float or raise :class:`GridError` unless finite, > 0 and at most :data:`MAX_VOXEL_SIZE`."""
    v = check_positive(value, "voxel size")
    if v > MAX_VOXEL_SIZE:
        raise GridError(
            f"voxel size {value!r} is larger than {MAX_VOXEL_SIZE:g}: its volume would not be a number; "
            "give a voxel size in the model's units (or a fraction of the hand length)",
            name="voxel size",
            value=value,
        )
    return v


def voxel_indices(points: np.ndarray, voxel_size: float, eps: float = VOXEL_EPS) -> np.ndarray:
    """Integer voxel coordinates ``floor(p / voxel_size + eps)`` of points (N, 3) -> (N, 3) int64."""
    return np.floor(np.asarray(points) / voxel_size + eps).astype(np.int64)


def pack(indices: np.ndarray) -> np.ndarray:
    """Keys (N,) of integer voxel coordinates (N, 3); coordinates must lie in [-2^20, 2^20)."""
    ijk = np.asarray(indices, dtype=np.int64) + KEY_OFFSET
    if ijk.size and (ijk.min() < 0 or ijk.max() > _MASK):
        worst = max(-int(ijk.min()) + KEY_OFFSET, int(ijk.max()) - KEY_OFFSET)
        raise GridTooLargeError(
            f"voxel coordinates up to {worst:.3g} exceed the +/-2^{KEY_BITS - 1} = {KEY_OFFSET} of a voxel key; "
            "use a larger voxel size",
            name="voxel size",
            fix=("voxel_size",),
        )
    return (ijk[:, 0] << (2 * KEY_BITS)) | (ijk[:, 1] << KEY_BITS) | ijk[:, 2]


def unpack(keys: np.ndarray) -> np.ndarray:
    """Integer voxel coordinates (N, 3) of keys (N,)."""
    keys = np.asarray(keys, dtype=np.int64)
    return np.stack([(keys >> (2 * KEY_BITS)) & _MASK, (keys >> KEY_BITS) & _MASK, keys & _MASK], axis=1) - KEY_OFFSET


def _read_only(a: np.ndarray) -> np.ndarray:
    """``a`` itself if read-only, else a read-only copy."""
    if a.flags.writeable:
        a = a.copy()
        a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class VoxelSet:
    """A set of voxels of one size."""

    keys: np.ndarray
    voxel_size: float
    orientations: np.ndarray | None = None
    bins: int = 0

    def __post_init__(self) -> None:
        keys = _read_only(np.asarray(self.keys, dtype=np.int64))
        object.__setattr__(self, "keys", keys)
        if self.orientations is not None:
            masks = np.asarray(self.orientations, dtype=np.uint64)
            if masks.ndim != 2 or len(masks) != len(keys) or masks.shape[1] != (self.bins + 63) // 64:
                raise InvalidParameterError(
                    f"orientation masks {masks.shape} do not fit {len(keys)} keys of {self.bins} bins",
                    name="orientations",
                    value=masks.shape,
                )
            object.__setattr__(self, "orientations", _read_only(masks))

    @classmethod
    def from_points(cls, points: np.ndarray, voxel_size: float, eps: float = VOXEL_EPS) -> VoxelSet:
        """Voxel set of a point cloud (N, 3)."""
        voxel_size = check_voxel_size(voxel_size)
        return cls(np.unique(pack(voxel_indices(points, voxel_size, eps))), voxel_size)

    @classmethod
    def from_indices(cls, indices: np.ndarray, voxel_size: float) -> VoxelSet:
        """Voxel set of integer voxel coordinates (N, 3)."""
        return cls(np.unique(pack(np.asarray(indices).reshape(-1, 3))), check_voxel_size(voxel_size))

    def __len__(self) -> int:
        return int(self.keys.size)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, VoxelSet):
            return NotImplemented
        # the same voxels: orientation masks are not compared (see same_orientations)
        return self.voxel_size == other.voxel_size and np.array_equal(self.keys, other.keys)

    def same_orientations(self, other: VoxelSet) -> bool:
        """The same voxels, each with the same orientation bins (or both without masks)."""
        if self != other or self.bins != other.bins or (self.orientations is None) != (other.orientations is None):
            return False
        if self.orientations is None or other.orientations is None:
            return True
        return bool(np.array_equal(self.orientations, other.orientations))

    @property
    def count(self) -> int:
        """Number of voxels."""
        return len(self)

    @property
    def volume(self) -> float:
        """``count * voxel_size^3``."""
        return self.count * self.voxel_size**3

    @property
    def indices(self) -> np.ndarray:
        """Integer voxel coordinates (N, 3)."""
        return unpack(self.keys)

    def centers(self) -> np.ndarray:
        """Voxel centres (N, 3) in the root frame."""
        return (self.indices + 0.5) * self.voxel_size

    def intersection(self, other: VoxelSet) -> VoxelSet:
        """Voxels in both sets (without orientation masks)."""
        if self.voxel_size != other.voxel_size:
            raise GridError(f"cannot combine voxel sets of sizes {self.voxel_size!r} and {other.voxel_size!r}")
        return VoxelSet(np.intersect1d(self.keys, other.keys, assume_unique=True), self.voxel_size)

    def intersection_count(self, other: VoxelSet) -> int:
        """``|self ∩ other|``."""
        return len(self.intersection(other))


def masks_by_key(keys: np.ndarray, masks: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unique sorted keys and the OR of the masks (N, words) of each key's rows."""
    order = np.argsort(keys, kind="stable")
    k = keys[order]
    starts = np.flatnonzero(np.concatenate([[True], k[1:] != k[:-1]])) if len(k) else np.zeros(0, np.int64)
    return k[starts], np.bitwise_or.reduceat(masks[order], starts, axis=0) if len(k) else masks[:0]


def overlap_counts(
    first: Sequence[VoxelSet],
    second: Sequence[VoxelSet],
    *,
    block_bytes: int = 2**28,
    memory_budget: int | None = None,
) -> np.ndarray:
    """``|A_i ∩ B_j|`` for every pair, as an int64 matrix of 0/1-row products (GridTooLargeError over the budget)."""
    if not first or not second:
        return np.zeros((len(first), len(second)), dtype=np.int64)
    size = first[0].voxel_size
    for s in (*first, *second):
        if s.voxel_size != size:
            raise GridError(f"cannot compare voxel sets of sizes {size!r} and {s.voxel_size!r}")

    def check(what: str, nbytes: int) -> None:
        hint = "use a larger voxel size or fewer designs"
        check_bytes(f"{what} at voxel size {size:g}", nbytes, budget=memory_budget, hint=hint, fix=("voxel_size",))

    keys = sum(len(s) for s in (*first, *second))
    check(f"the unions of {len(first)} and {len(second)} voxel sets ({keys:.3g} keys)", 32 * keys)
    universe = np.intersect1d(_union(first), _union(second), assume_unique=True)
    out = np.zeros((len(first), len(second)), dtype=np.int64)
    if universe.size == 0:
        return out
    dtype = np.float32 if universe.size < 2**24 else np.float64
    item = np.dtype(dtype).itemsize
    rows_bytes = (len(second) * universe.size + max(universe.size, block_bytes // item)) * item + out.nbytes
    common = f"{len(first)} x {len(second)} voxel sets over {universe.size:.3g} common voxels"
    check(f"the membership rows of {common}", rows_bytes)
    b = _membership(second, universe, dtype)  # (n2, U)
    rows = max(1, block_bytes // (universe.size * np.dtype(dtype).itemsize))
    for start in range(0, len(first), rows):
        a = _membership(first[start : start + rows], universe, dtype)
        out[start : start + len(a)] = np.rint(a @ b.T).astype(np.int64)
    return out


def _union(sets: Iterable[VoxelSet]) -> np.ndarray:
    return np.unique(np.concatenate([s.keys for s in sets]))


def _membership(sets: Sequence[VoxelSet], universe: np.ndarray, dtype: DTypeLike) -> np.ndarray:
    """0/1 rows (len(sets), |universe|) marking each set's voxels in ``universe``."""
    m = np.zeros((len(sets), universe.size), dtype=dtype)
    for r, s in enumerate(sets):
        keys = s.keys[np.isin(s.keys, universe, assume_unique=True)]
        m[r, np.searchsorted(universe, keys)] = 1
    return m
