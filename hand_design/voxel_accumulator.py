"""Streaming voxelisation: the accumulator that collects the voxels of point chunks within known bounds."""

from __future__ import annotations

import math

import numpy as np

from .budget import check_bytes, voxel_bytes
from .budget import memory_budget as memory_budget_of
from .exceptions import GridError, GridTooLargeError, InvalidParameterError
from .orientation import OrientationBins
from .voxels import KEY_BITS, KEY_OFFSET, VOXEL_EPS, VoxelSet, check_voxel_size, masks_by_key, pack

#: Largest dense occupancy bitmap (bytes) before falling back to sorted keys.
DENSE_LIMIT = 2**28
#: Occupied voxels turned into keys at a time by :meth:`VoxelAccumulator.result`.
_RESULT_BLOCK = 2**20


def _round_up(x: float, digits: int = 3) -> float:
    """``x`` rounded up to ``digits`` significant digits (a size shown in a message that must still fit)."""
    if x <= 0 or not math.isfinite(x):
        return x
    scale = 10.0 ** (math.floor(math.log10(x)) - digits + 1)
    return math.ceil(x / scale * (1 - 1e-12)) * scale


def _dims(lo: np.ndarray, hi: np.ndarray, voxel_size: float, eps: float) -> tuple[np.ndarray, np.ndarray]:
    """First and last voxel coordinates (floats) of the bounds [lo, hi], with a voxel of margin."""
    first = np.floor(np.asarray(lo, dtype=np.float64) / voxel_size + eps) - 1
    last = np.floor(np.asarray(hi, dtype=np.float64) / voxel_size + eps) + 1
    return first, last


def fitting_voxel_size(
    lo: np.ndarray,
    hi: np.ndarray,
    eps: float = VOXEL_EPS,
    *,
    configurations: int | None = None,
    memory_budget: int | None = None,
) -> float:
    """The smallest voxel size (3 digits, rounded up) whose dense bitmap over [lo, hi] fits the limits, or infinity."""
    budget = memory_budget_of(memory_budget)

    def fits(v: float) -> bool:
        count = math.prod(int(b - a) + 1 for a, b in zip(*_dims(lo, hi, v, eps)))
        return count <= DENSE_LIMIT and voxel_bytes(count, configurations, dense=True) <= budget

    extent = float(np.max(np.asarray(hi, dtype=np.float64) - np.asarray(lo, dtype=np.float64)))
    extent = max(extent, float(np.max(np.abs(np.concatenate([np.asarray(lo), np.asarray(hi)])))) * 1e-6, 1e-300)
    small, large = extent * 1e-9, extent * 10.0  # far too fine, and 3 or 4 voxels a side
    if not math.isfinite(extent) or not fits(large):
        return math.inf
    while large / small > 1.001:
        mid = math.sqrt(small * large)
        small, large = (small, mid) if fits(mid) else (mid, large)
    fit = _round_up(large)
    for _ in range(20):  # the voxel count of bounds away from the origin is monotone only to a voxel
        if fits(fit):
            break
        fit = _round_up(fit * 1.01)
    return fit


class VoxelAccumulator:
    """Collects the voxels of streamed point chunks within known bounds: a dense bitmap, else sorted keys.

    Bounds: integer lower voxel corner ``lo`` (3,) and ``dims`` (3,) voxels per axis. Points arrive scaled and
    shifted so that ``floor`` is truncation: ``u = p / voxel_size + eps - lo >= 0``.
    """

    def __init__(
        self,
        lo: np.ndarray,
        dims: np.ndarray,
        voxel_size: float,
        *,
        configurations: int | None = None,
        memory_budget: int | None = None,
        box: tuple[np.ndarray, np.ndarray] | None = None,
        bins: OrientationBins | None = None,
    ) -> None:
        self.bins = bins
        self.lo = np.asarray(lo, dtype=np.int64)
        self.dims = np.asarray(dims, dtype=np.int64)
        self.voxel_size = voxel_size
        dims_ = [int(d) for d in self.dims]
        if any(d < 1 for d in dims_) or len(dims_) != 3:
            raise GridError(f"voxel bounds {dims_} must be three whole numbers >= 1", name="dims", value=dims_)
        top = [int(a) + d - 1 for a, d in zip(self.lo, dims_)]
        if min(int(a) for a in self.lo) < -KEY_OFFSET or max(top) >= KEY_OFFSET:
            raise GridTooLargeError(
                f"voxel bounds from {[int(a) for a in self.lo]} to {top} at voxel size {voxel_size:g} exceed "
                f"the +/-2^{KEY_BITS - 1} = {KEY_OFFSET} voxel coordinates of a voxel key; use a larger voxel size",
                name="voxel size",
                value=voxel_size,
                fix=("voxel_size",),
            )
        size = math.prod(dims_)  # a Python int: 2^21 cubed overflows int64
        self.dense = size <= DENSE_LIMIT
        nbytes = voxel_bytes(size, configurations, dense=self.dense, words=0 if bins is None else bins.words)
        mode = "bitmap" if self.dense else f"sorted keys (more voxels than the dense bitmap's {DENSE_LIMIT:.3g})"
        shown = " x ".join(map(str, dims_))
        points = "" if configurations is None else f" of {configurations:.3g} positions"
        if nbytes > memory_budget_of(memory_budget):
            if box is None:  # the box the bounds enclose, to a voxel
                box = ((self.lo + 1) * voxel_size, (self.lo + self.dims - 2) * voxel_size)
            fit = fitting_voxel_size(*box, configurations=configurations, memory_budget=memory_budget)
            hint = "use a coarser joint step"
            if math.isfinite(fit):
                hint = f"use a voxel size of at least {fit:.3g} (a dense bitmap), or a coarser joint step"
            check_bytes(
                f"the voxel {mode}{points} at voxel size {voxel_size:g} (bounds {shown} = {size:.3g} voxels)",
                nbytes,
                budget=memory_budget,
                hint=hint,
                fix=("voxel_size", "step"),
                name="voxel size",
                value=voxel_size,
            )
        # one byte more: the "outside the bounds" flag of the compiled engine's kernel
        self._occ = np.zeros(size + 1, dtype=bool) if self.dense else None
        w = 0 if bins is None else bins.words
        self._parts, self._mask_parts = [np.zeros(0, np.int64)], [np.zeros((0, w), np.uint64)]  # sparse chunks
        #: The dense orientation masks (size + 1, words) uint64, writable; None when sparse or without bins.
        self.masks = np.zeros((size + 1, w), dtype=np.uint64) if (self.dense and w) else None
        # dense bounds hold at most DENSE_LIMIT < 2^31 voxels: int32 linear indices
        self._strides32 = np.array([dims_[1] * dims_[2], dims_[2], 1] if self.dense else [0, 0, 1], dtype=np.int32)

    @classmethod
    def for_bounds(
        cls,
        lo: np.ndarray,
        hi: np.ndarray,
        voxel_size: float,
        eps: float = VOXEL_EPS,
        *,
        configurations: int | None = None,
        memory_budget: int | None = None,
        bins: OrientationBins | None = None,
    ) -> VoxelAccumulator:
        """An accumulator whose bounds enclose the box [lo, hi] (3,) (a voxel of margin), for ``configurations`` points.

        With ``bins``, it also collects each voxel's orientation bins (:meth:`add` then takes normals).

        Raises:
            GridTooLargeError: The voxel coordinates do not fit a key's 21-bit fields, or the bitmap or keys exceed
                ``memory_budget``; the message names the voxel size that would fit.

        """
        voxel_size = check_voxel_size(voxel_size)
        lo_, hi_ = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
        with np.errstate(over="ignore", invalid="ignore"):
            first, last = _dims(lo_, hi_, voxel_size, eps)
        reach, corners = float(np.max(np.abs(np.concatenate([lo_, hi_])))), np.concatenate([first, last])
        if not math.isfinite(reach):
            raise GridTooLargeError(
                f"the positions to voxelise are not finite (within [{lo_.min():.4g}, {hi_.max():.4g}]): the model's "
                "geometry is too large or not a number; check its origins, axes and limits",
                name="positions",
            )
        if not np.all(np.isfinite(corners)) or first.min() < -KEY_OFFSET or last.max() >= KEY_OFFSET:
            worst = float(np.max(np.abs(corners)))
            fit = _round_up(reach / (KEY_OFFSET - 3))
            raise GridTooLargeError(
                f"voxel size {voxel_size:g} is too fine for positions within [{lo_.min():.4g}, {hi_.max():.4g}]: "
                f"their voxel coordinates reach {worst:.3g}, beyond the +/-2^{KEY_BITS - 1} = {KEY_OFFSET} "
                f"a voxel key holds; use a voxel size of at least {fit:.3g}",
                name="voxel size",
                value=voxel_size,
                fix=("voxel_size",),
            )
        return cls(
            first.astype(np.int64),
            (last - first + 1).astype(np.int64),
            voxel_size,
            configurations=configurations,
            memory_budget=memory_budget,
            box=(lo_, hi_),
            bins=bins,
        )

    def shift(self, eps: float = VOXEL_EPS) -> np.ndarray:
        """The shift (3,) that maps ``p / voxel_size`` to this accumulator's units: ``eps - lo``."""
        return eps - self.lo.astype(np.float64)

    @property
    def bitmap(self) -> np.ndarray | None:
        """The flat dense bitmap (C order of ``dims``, plus an "outside" byte) as writable uint8; None if sparse."""
        return None if self._occ is None else self._occ.view(np.uint8)

    def add(self, shifted: np.ndarray, normals: np.ndarray | None = None) -> None:
        """Add a chunk of shifted voxel-unit points (N, 3) (see class docstring), with normals (N, 3) if binned."""
        bins = None
        if self.bins is not None:
            if normals is None:
                raise InvalidParameterError(
                    "this accumulator collects orientation bins: add() needs the normals", name="normals"
                )
            bins = self.bins.assign(normals)
        if self._occ is not None:  # dense
            ijk = shifted.astype(np.int32)  # truncation == floor for u >= 0
            lin = ijk[:, 0] * self._strides32[0]
            lin += ijk[:, 1] * self._strides32[1]
            lin += ijk[:, 2]
            self._occ[lin] = True
            if bins is not None and self.masks is not None:
                bit = np.left_shift(np.uint64(1), (bins & 63).astype(np.uint64))
                np.bitwise_or.at(self.masks, (lin, bins >> 6), bit)
        else:
            keys = pack(shifted.astype(np.int64) + self.lo)
            if bins is None:
                self._parts.append(np.unique(keys))
                return
            assert self.bins is not None
            uniq, masks = masks_by_key(keys, self.bins.masks(bins))
            self._parts.append(uniq)
            self._mask_parts.append(masks)

    def result(self) -> VoxelSet:
        """The voxel set of every point added."""
        if self._occ is not None:
            lin = np.flatnonzero(self._occ[:-1])
            keys = np.empty(lin.size, dtype=np.int64)
            dims = tuple(int(d) for d in self.dims)
            for start in range(0, lin.size, _RESULT_BLOCK):  # 16 bytes per voxel, not 64
                part = lin[start : start + _RESULT_BLOCK]
                ijk = np.stack(np.unravel_index(part, dims), axis=1) + self.lo
                keys[start : start + part.size] = pack(ijk)  # C order of (i, j, k) == key order
            if self.masks is not None:
                assert self.bins is not None
                return VoxelSet(keys, self.voxel_size, self.masks[lin], self.bins.count)
        elif self.bins is not None:
            keys, masks = masks_by_key(np.concatenate(self._parts), np.concatenate(self._mask_parts))
            return VoxelSet(keys, self.voxel_size, masks, self.bins.count)
        else:
            keys = np.unique(np.concatenate(self._parts))
        return VoxelSet(keys, self.voxel_size)
