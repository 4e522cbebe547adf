"""Voxel sets of workspaces (docs/method.md, "Metrics of one chain").

A point ``p`` falls in voxel ``floor(p / voxel_size + eps)`` (per axis, grid
anchored at the root frame's origin). ``eps`` (default 1e-9, an interpretation)
puts points that lie on a voxel face, as many grid points do, in the voxel above
it whatever the rounding noise.

Voxel sets are stored as sorted unique int64 *keys*, three 21-bit fields
``(i + 2^20, j + 2^20, k + 2^20)``, so that sorting keys sorts voxels
lexicographically and intersections are merges of sorted arrays.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import DTypeLike

from .exceptions import GridError, GridTooLargeError
from .grid import check_positive

#: Default face tolerance (an interpretation: docs/method.md, "Metrics of one chain").
VOXEL_EPS = 1e-9
#: Bits per axis in a voxel key.
KEY_BITS = 21
_OFFSET = 1 << (KEY_BITS - 1)
_MASK = (1 << KEY_BITS) - 1
#: Largest dense occupancy bitmap (bytes) before falling back to sorted keys.
DENSE_LIMIT = 2**28


def check_voxel_size(value: object) -> float:
    """Return ``value`` as a float or raise :class:`GridError` unless finite and > 0."""
    return check_positive(value, "voxel size")


def voxel_indices(points: np.ndarray, voxel_size: float, eps: float = VOXEL_EPS) -> np.ndarray:
    """Integer voxel coordinates ``floor(p / voxel_size + eps)`` of points (N, 3) -> (N, 3) int64."""
    return np.floor(np.asarray(points) / voxel_size + eps).astype(np.int64)


def pack(indices: np.ndarray) -> np.ndarray:
    """Keys (N,) of integer voxel coordinates (N, 3); coordinates must lie in [-2^20, 2^20)."""
    ijk = np.asarray(indices, dtype=np.int64) + _OFFSET
    if ijk.size and (ijk.min() < 0 or ijk.max() > _MASK):
        raise GridTooLargeError(f"voxel coordinates exceed +/-2^{KEY_BITS - 1}; use a larger voxel size")
    return (ijk[:, 0] << (2 * KEY_BITS)) | (ijk[:, 1] << KEY_BITS) | ijk[:, 2]


def unpack(keys: np.ndarray) -> np.ndarray:
    """Integer voxel coordinates (N, 3) of keys (N,)."""
    keys = np.asarray(keys, dtype=np.int64)
    return np.stack([(keys >> (2 * KEY_BITS)) & _MASK, (keys >> KEY_BITS) & _MASK, keys & _MASK], axis=1) - _OFFSET


@dataclass(frozen=True, eq=False)
class VoxelSet:
    """A set of voxels of one size.

    Attributes:
        keys: Sorted unique int64 keys (read-only).
        voxel_size: Voxel edge length.

    """

    keys: np.ndarray
    voxel_size: float

    def __post_init__(self) -> None:
        keys = np.asarray(self.keys, dtype=np.int64)
        if keys.flags.writeable:
            keys = keys.copy()
            keys.setflags(write=False)
        object.__setattr__(self, "keys", keys)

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
        return self.voxel_size == other.voxel_size and np.array_equal(self.keys, other.keys)

    # Defining __eq__ leaves __hash__ None: voxel sets are unhashable.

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

    def _check_same_size(self, other: VoxelSet) -> None:
        if self.voxel_size != other.voxel_size:
            raise GridError(f"cannot combine voxel sets of sizes {self.voxel_size!r} and {other.voxel_size!r}")

    def intersection(self, other: VoxelSet) -> VoxelSet:
        """Voxels in both sets."""
        self._check_same_size(other)
        return VoxelSet(np.intersect1d(self.keys, other.keys, assume_unique=True), self.voxel_size)

    def intersection_count(self, other: VoxelSet) -> int:
        """``|self ∩ other|``."""
        self._check_same_size(other)
        return int(np.intersect1d(self.keys, other.keys, assume_unique=True).size)

    def union(self, other: VoxelSet) -> VoxelSet:
        """Voxels in either set."""
        self._check_same_size(other)
        return VoxelSet(np.union1d(self.keys, other.keys), self.voxel_size)


class VoxelAccumulator:
    """Collects the voxels of streamed point chunks within known bounds.

    Points arrive already scaled to voxel units and shifted so that
    ``floor`` is truncation: ``u = p / voxel_size + eps - lo`` with ``u >= 0``.
    A dense occupancy bitmap over the bounds is used when it fits
    :data:`DENSE_LIMIT`, sorted unique keys per chunk otherwise.

    Args:
        lo: (3,) integer lower voxel corner of the bounds.
        dims: (3,) number of voxels of the bounds per axis.
        voxel_size: Voxel edge length.

    """

    def __init__(self, lo: np.ndarray, dims: np.ndarray, voxel_size: float) -> None:
        self.lo = np.asarray(lo, dtype=np.int64)
        self.dims = np.asarray(dims, dtype=np.int64)
        self.voxel_size = voxel_size
        size = int(np.prod(self.dims))
        self.dense = size <= DENSE_LIMIT
        # one byte more: the "outside the bounds" flag of the compiled engine's kernel
        self._occ = np.zeros(size + 1, dtype=bool) if self.dense else None
        self._parts: list[np.ndarray] = []
        self._strides32 = np.array([self.dims[1] * self.dims[2], self.dims[2], 1], dtype=np.int32)

    @classmethod
    def for_bounds(cls, lo: np.ndarray, hi: np.ndarray, voxel_size: float, eps: float = VOXEL_EPS) -> VoxelAccumulator:
        """An accumulator whose bounds enclose every point of the box [lo, hi] (3,), with a voxel of margin."""
        first = np.floor(np.asarray(lo) / voxel_size + eps).astype(np.int64) - 1
        last = np.floor(np.asarray(hi) / voxel_size + eps).astype(np.int64) + 1
        return cls(first, last - first + 1, voxel_size)

    def shift(self, eps: float = VOXEL_EPS) -> np.ndarray:
        """The shift (3,) that maps ``p / voxel_size`` to this accumulator's units: ``eps - lo``."""
        return eps - self.lo.astype(np.float64)

    @property
    def bitmap(self) -> np.ndarray | None:
        """The dense occupancy bitmap as uint8, writable; None for sparse bounds.

        Flat, in C order of ``dims``, plus one last byte that marks a point outside the bounds.
        """
        return None if self._occ is None else self._occ.view(np.uint8)

    def add(self, shifted: np.ndarray) -> None:
        """Add a chunk of shifted voxel-unit points (N, 3) (see class docstring)."""
        if self._occ is not None:  # dense
            ijk = shifted.astype(np.int32)  # truncation == floor for u >= 0
            lin = ijk[:, 0] * self._strides32[0]
            lin += ijk[:, 1] * self._strides32[1]
            lin += ijk[:, 2]
            self._occ[lin] = True
        else:
            self._parts.append(np.unique(pack(shifted.astype(np.int64) + self.lo)))

    def result(self) -> VoxelSet:
        """The voxel set of every point added."""
        if self._occ is not None:
            lin = np.flatnonzero(self._occ[:-1])
            ijk = np.stack(np.unravel_index(lin, tuple(self.dims)), axis=1) + self.lo
            keys = pack(ijk)  # C order of (i, j, k) == key order
        else:
            keys = np.unique(np.concatenate(self._parts)) if self._parts else np.zeros(0, np.int64)
        return VoxelSet(keys, self.voxel_size)


def overlap_counts(first: Sequence[VoxelSet], second: Sequence[VoxelSet], *, block_bytes: int = 2**28) -> np.ndarray:
    """``|A_i ∩ B_j|`` for every pair, as an int64 matrix (len(first), len(second)).

    Only voxels occupied by some set of each family matter: the sets become
    0/1 rows over that common universe, and the counts one matrix product per
    block of rows (float32 sums are exact below 2^24 voxels, float64 above).
    """
    if not first or not second:
        return np.zeros((len(first), len(second)), dtype=np.int64)
    size = first[0].voxel_size
    for s in (*first, *second):
        if s.voxel_size != size:
            raise GridError(f"cannot compare voxel sets of sizes {size!r} and {s.voxel_size!r}")
    universe = np.intersect1d(_union(first), _union(second), assume_unique=True)
    out = np.zeros((len(first), len(second)), dtype=np.int64)
    if universe.size == 0:
        return out
    dtype = np.float32 if universe.size < 2**24 else np.float64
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
