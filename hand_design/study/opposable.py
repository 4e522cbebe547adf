"""Overlaps of design sets: each (thumb, finger) pair's :func:`hand_design.orientation.opposable_count`, as a matrix."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..budget import check_bytes
from ..exceptions import InvalidParameterError
from ..metrics import ChainMetrics
from ..orientation import opposing_masks
from ..voxels import VoxelSet, overlap_counts


def fast_reach_masks(masks: np.ndarray, opposing: np.ndarray) -> np.ndarray:
    """:func:`hand_design.orientation.reach_masks` of ``masks`` (N, words) by a byte lookup of ``opposing``.

    The lookup ``table[b, v]``, ``(8 words, 256, words)``, is the OR of ``opposing[i]`` over the bins ``i = 8 b + bit``
    whose bit is set in byte value ``v``, so a voxel's reach mask is the OR of one entry per byte of its mask.
    """
    opp = np.asarray(opposing, dtype=np.uint64)
    k, w = opp.shape
    rows = np.zeros((8 * 8 * w, w), dtype=np.uint64)
    rows[:k] = opp
    bits = ((np.arange(256)[:, None] >> np.arange(8)[None, :]) & 1).astype(bool)  # (256, 8)
    table = np.zeros((8 * w, 256, w), dtype=np.uint64)
    for b in range(8 * w):
        for bit in range(8):
            table[b, bits[:, bit]] |= rows[8 * b + bit]
    m = np.ascontiguousarray(masks, dtype="<u8")
    by = m.view(np.uint8).reshape(len(m), -1)  # byte b of word i is column 8 i + b (little-endian)
    out = np.zeros(m.shape, dtype=np.uint64)
    for b in range(by.shape[1]):
        out |= table[b][by[:, b]]
    return out


@dataclass(frozen=True)
class ThumbReach:
    """The thumb side of :func:`opposable_matrix`, shared by every finger."""

    count: int
    universe: np.ndarray  # sorted union of the thumbs' voxel keys (those among ``within``, when given)
    position: np.ndarray  # each thumb voxel's index in ``universe`` (the sets concatenated in order)
    offsets: np.ndarray  # start of each thumb's voxels in ``position`` and ``reach`` (count + 1,)
    reach: np.ndarray  # each thumb voxel's reach mask (the OR of the opposing masks of its bins)

    @classmethod
    def of(cls, thumbs: Sequence[VoxelSet], opposing: np.ndarray, within: np.ndarray | None = None) -> ThumbReach:
        """The reach masks of the voxels of ``thumbs`` (each with orientation masks) under ``(K, words)`` ``opposing``.

        Only the thumb voxels among ``within`` (sorted keys: the fingers' voxels), when given, are kept.
        """
        w = opposing.shape[1]
        for s in thumbs:
            _check_masks(s, w)
        sizes = [len(s.keys) for s in thumbs]
        if not sum(sizes):
            empty = np.zeros(0, dtype=np.int64)
            offsets = np.zeros(len(thumbs) + 1, dtype=np.int64)
            return cls(len(thumbs), empty, empty, offsets, np.zeros((0, w), dtype=np.uint64))
        keys = np.concatenate([s.keys for s in thumbs])
        masks = np.concatenate([s.orientations for s in thumbs if s.orientations is not None])
        owner = np.repeat(np.arange(len(thumbs)), sizes)
        within = np.unique(keys) if within is None else np.asarray(within, dtype=np.int64)
        at = np.minimum(np.searchsorted(within, keys), max(within.size - 1, 0))
        keep = within[at] == keys if within.size else np.zeros(len(keys), dtype=bool)
        used = np.zeros(within.size, dtype=bool)
        used[at[keep]] = True
        universe = within[used]
        position = (np.cumsum(used) - 1)[at[keep]]
        owner = owner[keep]
        offsets = np.searchsorted(owner, np.arange(len(thumbs) + 1)).astype(np.int64)
        reach = fast_reach_masks(masks[keep], opposing)
        return cls(len(thumbs), universe, position.astype(np.int64), offsets, reach)


def _check_masks(s: VoxelSet, words: int) -> None:
    if s.orientations is None:
        raise InvalidParameterError("opposable overlaps need voxel sets with orientation masks")
    if s.orientations.shape[1] != words:
        raise InvalidParameterError(
            f"orientation masks of {s.orientations.shape[1]} words do not fit the {words}-word opposing masks"
        )


def opposable_matrix(
    thumbs: Sequence[VoxelSet] | ThumbReach,
    fingers: Sequence[VoxelSet],
    opposing: np.ndarray,
    *,
    block_bytes: int = 2**26,
    memory_budget: int | None = None,
) -> np.ndarray:
    """Opposable voxel counts of every (thumb, finger) pair: an int64 matrix (len(thumbs), len(fingers)).

    Over the voxels some thumb and some finger share, each distinct (voxel, finger mask) is a *token*; a thumb
    *hits* a token when its reach mask at the voxel meets the token's mask. A pair's count is the number of its
    finger's tokens its thumb hits: the 0/1 hit rows of the thumbs times the 0/1 token rows of the fingers (a
    small product: the fingers of a design set share most voxels and bins).

    ``thumbs`` may be their :class:`ThumbReach` (shared between fingers); ``block_bytes`` bounds the thumb rows handled
    at once, ``memory_budget`` the token rows (the default budget when None). Raises InvalidParameterError (a set has no
    orientation masks, or masks of another width), GridTooLargeError (the token rows would exceed the memory budget).
    """
    opposing = np.asarray(opposing, dtype=np.uint64)
    w = opposing.shape[1]
    reach = thumbs if isinstance(thumbs, ThumbReach) else ThumbReach.of(thumbs, opposing)
    if reach.reach.shape[1] != w:
        raise InvalidParameterError(f"thumb reach masks of {reach.reach.shape[1]} words do not fit {w}-word masks")
    for s in fingers:
        _check_masks(s, w)
    nt, nf = reach.count, len(fingers)
    out = np.zeros((nt, nf), dtype=np.int64)
    if not nt or not nf or not reach.universe.size or not sum(len(s.keys) for s in fingers):
        return out
    t = _finger_tokens(reach, fingers, w)
    if t is None:
        return out
    n_tokens = len(t.pos)
    dtype = np.float32 if t.universe.size < 2**24 else np.float64
    item = np.dtype(dtype).itemsize
    check_bytes(
        f"the token rows of {nf} finger voxel sets ({n_tokens:,} distinct voxel bins)",
        nf * n_tokens * item + item * n_tokens + 8 * w * (t.universe.size + n_tokens),
        budget=memory_budget,
        hint="use a larger voxel size, fewer orientation bins or fewer designs",
        fix=("voxel_size",),
    )
    tokens = np.zeros((nf, n_tokens), dtype=dtype)
    tokens[t.owner, t.token] = 1.0
    t_local = t.local[reach.position]
    per = max(1, block_bytes // max(1, 8 * w * (t.universe.size + n_tokens) + item * n_tokens))
    for start in range(0, nt, per):
        stop = min(nt, start + per)
        lo, hi = reach.offsets[start], reach.offsets[stop]
        p = t_local[lo:hi]
        sel = p >= 0
        rows = np.repeat(np.arange(stop - start), np.diff(reach.offsets[start : stop + 1]))[sel]
        dense = np.zeros((stop - start, t.universe.size, w), dtype=np.uint64)
        dense[rows, p[sel]] = reach.reach[lo:hi][sel]
        hits = np.any((dense[:, t.pos, :] & t.mask[None, :, :]) != 0, axis=2).astype(dtype)
        out[start:stop] = np.rint(hits @ tokens.T).astype(np.int64)
    return out


class _Tokens(NamedTuple):
    """The fingers' *tokens*: each distinct (voxel, finger mask) among the thumb voxels some finger occupies."""

    local: np.ndarray  # per voxel of the thumbs' universe, its index in ``universe`` (-1: no finger occupies it)
    universe: np.ndarray  # the thumb voxels some finger occupies (sorted keys)
    pos: np.ndarray  # each token's voxel, an index into ``universe``
    mask: np.ndarray  # each token's finger mask (tokens, words)
    owner: np.ndarray  # the finger of each finger voxel in ``universe``
    token: np.ndarray  # the token of each finger voxel in ``universe``


def _finger_tokens(reach: ThumbReach, fingers: Sequence[VoxelSet], w: int) -> _Tokens | None:
    """The tokens of ``fingers`` over the voxels of ``reach``; None when no finger voxel is a thumb voxel."""
    sizes = [len(s.keys) for s in fingers]
    fkeys = np.concatenate([s.keys for s in fingers])
    fmasks = np.concatenate([s.orientations for s in fingers if s.orientations is not None])
    owner = np.repeat(np.arange(len(fingers)), sizes)
    fu = np.unique(fkeys)  # the universe: thumb voxels some finger occupies, as indices into reach.universe
    at = np.minimum(np.searchsorted(reach.universe, fu), reach.universe.size - 1)
    cols = at[reach.universe[at] == fu]
    if not cols.size:
        return None
    local = np.full(reach.universe.size, -1, dtype=np.int64)
    local[cols] = np.arange(cols.size)
    universe = reach.universe[cols]
    at = np.minimum(np.searchsorted(universe, fkeys), universe.size - 1)
    inside = universe[at] == fkeys
    pos, masks, owner = at[inside], fmasks[inside], owner[inside]
    if not pos.size:
        return None
    order = np.lexsort((*(masks[:, k] for k in range(w - 1, -1, -1)), pos))
    pos_s, masks_s = pos[order], masks[order]
    new = np.ones(len(order), dtype=bool)
    new[1:] = (pos_s[1:] != pos_s[:-1]) | np.any(masks_s[1:] != masks_s[:-1], axis=1)
    token = np.empty(len(order), dtype=np.int64)
    token[order] = np.cumsum(new) - 1
    return _Tokens(local, universe, pos_s[new], masks_s[new], owner, token)


def _orientation_bins(metrics: Sequence[ChainMetrics]) -> int:
    """The orientation bins K every chain's voxels carry, or 0 when some chain has no masks."""
    if any(m.voxels.orientations is None for m in metrics):
        return 0
    bins = {m.voxels.bins for m in metrics}
    if len(bins) != 1:
        raise InvalidParameterError(f"the chains' orientation masks have different bin counts: {sorted(bins)}")
    return bins.pop()


def overlap_matrices(
    thumb: Sequence[ChainMetrics],
    fingers: Sequence[Mapping[str, ChainMetrics]],
    names: Sequence[str],
    opposition: float,
    *,
    on_finger: Callable[[str], None] | None = None,
) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """``{finger: (thumb designs, finger designs) overlap volumes}`` and the same of the opposable overlaps.

    The opposable matrices are NaN when some chain's voxels carry no orientation masks.
    ``on_finger`` is called after each finger's matrices (for progress).
    """
    d3 = thumb[0].voxel_size ** 3
    bins = _orientation_bins([*thumb, *(fd[f] for fd in fingers for f in names)])
    opp = opposing_masks(bins, opposition) if bins else None
    reach = None
    if opp is not None:  # the thumb voxels some finger reaches, their reach masks computed once
        within = np.unique(np.concatenate([fd[f].voxels.keys for fd in fingers for f in names]))
        reach = ThumbReach.of([t.voxels for t in thumb], opp, within)
    shape = (len(thumb), len(fingers))
    overlaps, opposable = {}, {}
    for f in names:
        sets = [fd[f].voxels for fd in fingers]
        overlaps[f] = overlap_counts([t.voxels for t in thumb], sets) * d3
        if reach is not None and opp is not None:
            opposable[f] = opposable_matrix(reach, sets, opp) * d3
        else:
            opposable[f] = np.full(shape, np.nan)
        if on_finger is not None:
            on_finger(f)
    return overlaps, opposable
