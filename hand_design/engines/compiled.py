"""The compiled engine: the split composition fused into numba kernels (:mod:`hand_design.engines._kernels`).

Kernels run on every core (``prange`` over outer placements) when called from one thread at a time; a call
made while another runs (a second Python thread) runs serially, since numba's default threading layer does
not allow concurrent parallel regions. Kernels are compiled on first use and cached on disk.
"""

from __future__ import annotations

import math
import re
import threading
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from typing import Any

import numpy as np

from ..budget import FLAG_LIMIT, check_bytes
from ..capsules import ChainCapsules, chain_capsules
from ..collisions import ChainCollisions
from ..exceptions import ModelError
from ..kinematics import ChainKinematics
from ..typed import PinModel
from ..voxel_accumulator import VoxelAccumulator
from .numpy import add_positions
from .pair_groups import group_sizes, keep_order, pair_groups

_PARALLEL = threading.Lock()
Shape = tuple[int, ...]


def _compiled(name: str) -> Any:
    """The numba kernel ``name`` of :mod:`hand_design.engines._kernels` (imported, and numba with it, on first use)."""
    from . import _kernels

    return getattr(_kernels, name)


#: Grids (configurations) below this run on the calling thread: waking numba's threads costs more (1-20 ms).
SERIAL_BELOW = 1 << 15


@contextmanager
def _kernel(name: str, size: int, below: int = SERIAL_BELOW) -> Iterator[Any]:
    """The parallel kernel ``name`` when no other parallel call is running, else its serial twin (same results).

    ``size``: the configurations (or work items) of the call; below ``below`` the serial twin runs.
    """
    if size >= below and _PARALLEL.acquire(blocking=False):
        try:
            yield _compiled(f"{name}_parallel")
        finally:
            _PARALLEL.release()
    else:
        yield _compiled(f"{name}_serial")


def _c(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64)


#: No mask: every configuration counts.
_ALL = np.ones((1, 1), dtype=np.uint8)


def fill_voxels(kin: ChainKinematics, acc: VoxelAccumulator, eps: float, keep: np.ndarray | None = None) -> None:
    """Mark every grid position of ``kin`` in ``acc``'s bitmap (numpy positions when the bounds are sparse).

    ``keep`` (outer placements, inner points) uint8: only the configurations where it is 1.
    """
    bitmap = acc.bitmap
    if bitmap is None:
        add_positions(kin, acc, eps, keep)
        return
    parts = kin.parts
    scale = 1.0 / acc.voxel_size
    inner = _c(parts.inner.points * scale)
    trans = _c(parts.outer.translations * scale + acc.shift(eps))
    bins, masks = acc.bins, acc.masks
    kept = (_ALL, False) if keep is None else (keep, True)
    if keep is not None and not (np.isfinite(inner).all() and np.isfinite(trans).all()):
        raise ModelError(f"tip positions of chain {kin.chain.name!r} are not all finite numbers")
    if bins is None or masks is None:
        with _kernel("occupancy", len(inner) * len(trans)) as run:
            run(inner, _c(parts.outer.rotations), trans, acc.dims.astype(np.int64), bitmap, *kept)
    else:
        normals = parts.inner.normals
        if normals is None:
            raise ModelError(f"chain {kin.chain.name!r} has no pad normal: its orientation bins cannot be collected")
        unique, inverse = unique_rows(normals)
        args = (inner, _c(unique), inverse.reshape(-1).astype(np.int64), _c(parts.outer.rotations), trans,
                acc.dims.astype(np.int64), bitmap)  # fmt: skip
        table = (bins.directions, bins.cells, bins.offsets, bins.candidates)
        if len(masks) * bins.count <= FLAG_LIMIT:
            flags = np.zeros((len(masks), bins.count), dtype=np.uint8)  # a byte per (voxel, bin): plain stores
            with _kernel("occupancy_bins", len(inner) * len(trans)) as run:
                run(*args, flags, *table, *kept)
            masks |= pack_flags(flags, bins.words)
        else:  # large, sparsely filled bounds: OR bits on one thread instead of a flag array the size of the bounds
            _compiled("occupancy_bins_or_serial")(*args, masks, *table, *kept)
    if keep is None and bitmap[-1]:  # a position outside the bounds can only be a NaN or an infinity
        raise ModelError(f"tip positions of chain {kin.chain.name!r} are not all finite numbers")


def jacobian_sums(
    kin: ChainKinematics, rank: int, distal: int, want_w: bool, want_s: bool, keep: np.ndarray | None = None
) -> tuple[float, float]:
    """Sums over ``kin``'s grid (where ``keep`` is 1, see :func:`fill_voxels`) of the measure of rank ``rank`` and
    of column ``distal``'s norm.
    """  # noqa: D205
    parts = kin.parts
    ax, lin, org = kin.outer_motion_in_f()
    col_axes = np.asarray(parts.outer.column_axes, dtype=np.int64)
    out = np.zeros((len(ax), 2))
    arrays = (_c(a) for a in (parts.inner.points, parts.inner.columns, ax, lin, org))
    with _kernel("jacobian_sums", len(ax) * len(parts.inner.points)) as run:
        run(
            *arrays,
            col_axes,
            kin.chain.dof,
            rank,
            distal,
            want_w,
            want_s,
            out,
            *((_ALL, False) if keep is None else (keep, True)),
        )
    w_sum, s_sum = out.sum(axis=0)
    return float(w_sum), float(s_sum)


def pack_flags(flags: np.ndarray, words: int) -> np.ndarray:
    """Bin flags (N, K) uint8 of 0/1 -> masks (N, words) uint64: bit j of word j // 64 for bin j."""
    n, k = flags.shape
    if k != 64 * words:
        padded = np.zeros((n, 64 * words), dtype=np.uint8)
        padded[:, :k] = flags
        flags = padded
    packed = np.packbits(flags, axis=1, bitorder="little")  # (N, 8 words) bytes, bin j in byte j // 8
    return packed.view("<u8").astype(np.uint64, copy=False).reshape(n, words)


def unique_rows(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distinct rows of ``a`` (N, 3) and the index (N,) of each row's distinct row (``np.unique(axis=0)``, faster).

    A hash table (:func:`~hand_design.engines._kernels.distinct_rows`) finds the distinct rows; only those are sorted.
    """
    a = np.ascontiguousarray(a, dtype=np.float64)
    group = np.empty(len(a), dtype=np.int64)
    first = _compiled("distinct_rows")(a, (a + 0.0).view(np.uint64), group)
    rows = a[first]
    order = np.lexsort((rows[:, 2], rows[:, 1], rows[:, 0]))
    rank = np.empty(len(order), dtype=np.int64)
    rank[order] = np.arange(len(order))
    return rows[order], rank[group]


#: Configurations below which a group of collision pairs is tested on the calling thread (waking the threads costs
#: more).
SERIAL_WORK = 2**18


def collision_keep(
    model: PinModel, kin: ChainKinematics, tested: ChainCollisions, memory_budget: int | None = None
) -> np.ndarray:
    """``keep`` (outer placements, inner points) uint8 of :func:`fill_voxels`: 1 where the chain's capsule and box
    stand-ins (:mod:`hand_design.capsules`) collide in no tested pair.

    Each :class:`~hand_design.engines.pair_groups.PairGroup` is tested on the grid axes it depends on only,
    smallest first; a group's mask is folded into the next group over a superset of its axes (or into ``keep``)
    before that one is tested, which then tests only the configurations still free. GridTooLargeError: the masks
    and capsule arrays would exceed ``memory_budget``.
    """  # noqa: D205
    return capsule_keep(kin, chain_capsules(model, kin.chain, tested), memory_budget)


def capsule_keep(kin: ChainKinematics, caps: ChainCapsules, memory_budget: int | None = None) -> np.ndarray:
    """:func:`collision_keep` of the stand-ins ``caps`` on ``kin``'s chain."""
    shape, parts = kin.grid.shape, kin.parts
    sizes = group_sizes(kin, caps)
    keep_bytes = len(parts.outer.rotations) * len(parts.inner.points)
    check_bytes(
        f"the collision masks of chain {kin.chain.name!r} ({len(sizes)} groups of pairs)",
        keep_bytes + sum(b * n + (b + n) * 600 + 120 * n * m for b, n, m in sizes),
        budget=memory_budget, hint="use a coarser step or collisions 'palm'", fix=("step",), name=kin.chain.name,
        value=keep_bytes,
    )  # fmt: skip
    order = keep_order(kin)
    keep = np.ones((len(parts.outer.rotations), len(parts.inner.points)), dtype=np.uint8)
    done: list[tuple[tuple[int, ...], np.ndarray]] = []
    for group in sorted(pair_groups(kin, caps), key=lambda g: g.outer * g.ends.shape[1]):
        direct = group.order == order
        mask = keep.reshape(group.outer, -1) if direct else np.ones((group.outer, group.ends.shape[1]), dtype=np.uint8)
        done = [(o, m) for o, m in done if not (set(o) <= set(group.order) and _fold(mask, group.order, m, o, shape))]
        with _kernel("pair_keep", group.outer * group.ends.shape[1], SERIAL_WORK) as run:
            run(*group[2:], mask)
        if not direct and not mask.all():  # a group free everywhere has nothing to fold (5.6M configurations: 1 ms)
            done.append((group.order, mask))
    for o, m in done:
        _fold(keep, order, m, o, shape)
    return keep


def _fold(dst: np.ndarray, dst_order: Sequence[int], src: np.ndarray, src_order: Sequence[int], shape: Shape) -> bool:
    """``dst &= src`` broadcast, each over its grid axes (``src``'s a subset of ``dst``'s) in C order; True.

    Where ``dst``'s axes missing from ``src`` are one run, a compiled loop over ``src``'s zeros (numpy's broadcast
    loops run along the last axis: 2.6 ms for the 5 deg thumb's 5.6 M configurations against 0.6 ms).
    """
    s = src.reshape([shape[a] for a in src_order]).transpose([src_order.index(a) for a in dst_order if a in src_order])
    held = "".join("1" if a in src_order else "0" for a in dst_order)
    run = re.fullmatch("(1*)(0+)(1*)", held)
    if run is not None and dst.flags.c_contiguous:
        dims = [math.prod(shape[a] for a in dst_order[x:y]) for x, y in (run.span(1), run.span(2), run.span(3))]
        _compiled("fold_keep")(dst.reshape(dims), np.ascontiguousarray(s).reshape(dims[0], dims[2]))
        return True
    view = dst.reshape([shape[a] for a in dst_order])
    view &= s.reshape([shape[a] if a in src_order else 1 for a in dst_order])
    return True
