"""Pair terms over design sets, normalisation, objective and search (docs/method.md, "Terms" to "Search").

Symbols, defined once here:

- ``z1  = 0.5 W_thumb + 0.5 W_index`` (global manipulability);
- ``z2w = 0.5 Vol_thumb + 0.5 Vol_index`` (workspace volume);
- ``z2o = 0.25 (Ovr_index + Ovr_middle + Ovr_ring + Ovr_little)`` (thumb-finger overlap);
- ``z2p = 0.25 (Opp_index + Opp_middle + Opp_ring + Opp_little)`` (opposable overlap: the
  voxels of each overlap where a thumb pad normal opposes a finger pad normal, see
  :mod:`hand_design.orientation`; NaN without orientation masks);
- ``z2  = 0.5 z2w + 0.5 z2o`` (the paper; ``overlap_term = "z2o"``), or
  ``z2 = 0.5 z2w + 0.5 z2p`` when z2p replaces z2o (``overlap_term = "z2p"``);
- ``z3  = 0.5 s_thumb + 0.5 s_index`` (distal sensitivity, penalised);
- over the feasible pairs of the normalisation set: ``z_m = max z1``,
  ``z_w = max z2w + max z2o`` (``max z2w + max z2p`` when z2p replaces z2o),
  ``z_s = max z3``, ``z_p = max z2p``;
- objective ``f = c1 z1 / z_m + c2 z2 / z_w - c3 z3 / z_s + c4 z2p / z_p`` (``c4 = 0``: the paper).

A pair is feasible when all four overlaps are non-zero.

Tie-breaking: among feasible design-set pairs whose objective is within
``tie_tolerance * max(1, |f_best|)`` of the best, the winner is the first in
enumeration order: thumb designs in their design-set order (lexicographically
descending lengths, longest metacarpal first), then finger designs likewise.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
import numpy.typing as npt

from ..budget import check_bytes
from ..exceptions import InvalidParameterError, NoFeasiblePairError, UnknownNameError
from ..metrics import ChainMetrics, finger_order
from ..orientation import DEFAULT_OPPOSITION, check_bins, check_opposition, fibonacci_directions, words
from ..params import FINGER_NAMES
from ..terms import OVERLAP_TERMS, ChainValues, check_finger_terms, check_overlap_term, combine  # noqa: F401 (kept names)
from ..voxels import VoxelSet, overlap_counts

TERMS: tuple[str, ...] = ("z1", "z2w", "z2o", "z2", "z3")


@dataclass(frozen=True)
class ChainTable:
    """Per-design metrics of one chain over a list of designs (arrays are read-only)."""

    chain: str
    designs: tuple[tuple[float, ...], ...]
    manipulability: np.ndarray
    volume: np.ndarray
    voxels: np.ndarray
    sensitivity: np.ndarray
    configurations: np.ndarray

    @classmethod
    def from_metrics(
        cls, chain: str, designs: Sequence[tuple[float, ...]], metrics: Sequence[ChainMetrics]
    ) -> ChainTable:
        """Collect ``metrics`` (one per design)."""

        def arr(values: Sequence[float], dtype: npt.DTypeLike = np.float64) -> np.ndarray:
            a = np.array(values, dtype=dtype)
            a.setflags(write=False)
            return a

        return cls(
            chain=chain,
            designs=tuple(designs),
            manipulability=arr([m.manipulability for m in metrics]),
            volume=arr([m.volume for m in metrics]),
            voxels=arr([m.voxels.count for m in metrics], np.int64),
            sensitivity=arr([m.sensitivity for m in metrics]),
            configurations=arr([m.n_configurations for m in metrics], np.int64),
        )


def _no_array() -> np.ndarray:
    return np.full((0, 0), np.nan)


@dataclass(frozen=True)
class PairTable:
    """Terms of every (thumb, finger) pair: arrays of shape (n_thumb, n_finger).

    Attributes:
        thumb: Thumb designs (rows).
        finger: Finger designs (columns).
        overlaps: ``{finger: overlap volume}`` arrays.
        z1, z2w, z2o, z2, z3: The terms (see module docstring); ``z2`` uses ``overlap_term``.
        feasible: All four overlaps non-zero.
        opposable: ``{finger: opposable overlap volume}`` arrays (NaN without orientation masks;
            NaN everywhere when not given).
        z2p: The opposable overlap term (NaN without orientation masks; NaN when not given).
        overlap_term: The overlap term of ``z2``: ``"z2o"`` (the paper) or ``"z2p"``.

    """

    thumb: tuple[tuple[float, ...], ...]
    finger: tuple[tuple[float, ...], ...]
    overlaps: Mapping[str, np.ndarray]
    z1: np.ndarray
    z2w: np.ndarray
    z2o: np.ndarray
    z2: np.ndarray
    z3: np.ndarray
    feasible: np.ndarray
    opposable: Mapping[str, np.ndarray] = field(default_factory=dict)
    z2p: np.ndarray = field(default_factory=_no_array)
    overlap_term: str = "z2o"

    def __post_init__(self) -> None:
        check_overlap_term(self.overlap_term)
        shape = np.shape(self.z1)
        if np.shape(self.z2p) != shape:
            if np.size(self.z2p):
                raise InvalidParameterError(f"z2p of shape {np.shape(self.z2p)} does not fit the table's {shape}")
            object.__setattr__(self, "z2p", np.full(shape, np.nan))
        if not self.opposable:
            object.__setattr__(self, "opposable", {f: np.full(shape, np.nan) for f in FINGER_NAMES})

    @property
    def has_opposition(self) -> bool:
        """Whether the table's opposable overlaps were computed (the voxels carry orientation masks)."""
        return bool(self.z2p.size) and not bool(np.isnan(self.z2p).all())

    def term(self, name: str) -> np.ndarray:
        """Term array by name (``z1`` .. ``z3``, ``z2p``)."""
        if name not in (*TERMS, "z2p"):
            raise UnknownNameError("term", name, (*TERMS, "z2p"))
        return getattr(self, name)

    def subset(self, thumb_rows: Sequence[int], finger_cols: Sequence[int]) -> PairTable:
        """The pairs of the given thumb rows and finger columns."""
        ix = np.ix_(np.asarray(thumb_rows, dtype=np.intp), np.asarray(finger_cols, dtype=np.intp))
        return PairTable(
            thumb=tuple(self.thumb[i] for i in thumb_rows),
            finger=tuple(self.finger[j] for j in finger_cols),
            overlaps={f: v[ix] for f, v in self.overlaps.items()},
            **{t: self.term(t)[ix] for t in TERMS},
            feasible=self.feasible[ix],
            opposable={f: v[ix] for f, v in self.opposable.items()},
            z2p=self.z2p[ix],
            overlap_term=self.overlap_term,
        )

    def with_overlap_term(self, term: str) -> PairTable:
        """The same table with ``z2 = 0.5 z2w + 0.5 <term>`` (``"z2o"``: the paper; ``"z2p"``: opposable)."""
        term = check_overlap_term(term)
        if term == self.overlap_term:
            return self
        return replace(self, z2=0.5 * self.z2w + 0.5 * self.term(term), overlap_term=term)


# ---------------------------------------------------------------------- opposable overlaps
@functools.lru_cache(maxsize=64)
def opposing(count: int, theta: float) -> np.ndarray:
    """``(K, words)`` opposing masks: the same array as :func:`hand_design.orientation.opposing_masks`.

    Built from the bin centres alone, without the cube map that
    :func:`~hand_design.orientation.bins_for` also builds (a third of a second, which
    a study whose chain metrics all come from the cache would pay only for this).
    Read-only, built once per process.
    """
    k, theta = check_bins(count), check_opposition(theta)
    dirs = fibonacci_directions(k)
    opp = dirs @ dirs.T <= -math.cos(theta) + 1e-12  # angle >= pi - theta, as OrientationBins.opposing
    out = np.zeros((k, words(k)), dtype=np.uint64)
    i, j = np.nonzero(opp)
    np.bitwise_or.at(out, (i, j >> 6), np.left_shift(np.uint64(1), (j & 63).astype(np.uint64)))
    out.setflags(write=False)
    return out


def reach_table(opposing: np.ndarray) -> np.ndarray:
    """Byte lookup of the opposing masks: ``(8 words, 256, words)`` uint64.

    Entry ``[b, v]`` is the OR of ``opposing[i]`` over the bins ``i = 8 b + bit`` whose
    bit is set in byte value ``v``, so a voxel's reach mask (the OR of the opposing masks
    of its bins, :func:`hand_design.orientation.reach_masks`) is the OR of one entry per
    byte of its mask.
    """
    opp = np.asarray(opposing, dtype=np.uint64)
    k, w = opp.shape
    rows = np.zeros((8 * 8 * w, w), dtype=np.uint64)
    rows[:k] = opp
    bits = ((np.arange(256)[:, None] >> np.arange(8)[None, :]) & 1).astype(bool)  # (256, 8)
    out = np.zeros((8 * w, 256, w), dtype=np.uint64)
    for b in range(8 * w):
        for bit in range(8):
            out[b, bits[:, bit]] |= rows[8 * b + bit]
    return out


def fast_reach_masks(masks: np.ndarray, table: np.ndarray) -> np.ndarray:
    """:func:`hand_design.orientation.reach_masks` of ``masks`` (N, words) by the byte lookup :func:`reach_table`."""
    m = np.ascontiguousarray(masks, dtype="<u8")
    by = m.view(np.uint8).reshape(len(m), -1)  # byte b of word i is column 8 i + b (little-endian)
    out = np.zeros(m.shape, dtype=np.uint64)
    for b in range(by.shape[1]):
        out |= table[b][by[:, b]]
    return out


@dataclass(frozen=True)
class ThumbReach:
    """The thumb side of :func:`opposable_matrix`, shared by every finger.

    Attributes:
        count: Number of thumb sets.
        universe: Sorted union of the thumbs' voxel keys (those among ``within``, when given).
        position: Each thumb voxel's index in ``universe`` (the sets concatenated in order).
        offsets: Start of each thumb's voxels in ``position`` and ``reach`` (count + 1,).
        reach: Each thumb voxel's reach mask (the OR of the opposing masks of its bins).

    """

    count: int
    universe: np.ndarray
    position: np.ndarray
    offsets: np.ndarray
    reach: np.ndarray

    @classmethod
    def of(cls, thumbs: Sequence[VoxelSet], opposing: np.ndarray, within: np.ndarray | None = None) -> ThumbReach:
        """The reach masks of the voxels of ``thumbs`` (each needs orientation masks).

        Args:
            thumbs: The thumbs' voxel sets.
            opposing: ``(K, words)`` opposing masks.
            within: Sorted voxel keys: only the thumb voxels among them are kept (the
                fingers' voxels: no other voxel can count).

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
        reach = fast_reach_masks(masks[keep], reach_table(opposing))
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

    The numbers of :func:`hand_design.orientation.opposable_counts` (and of one
    :func:`~hand_design.orientation.opposable_count` per pair), computed as a matrix
    product. Over the voxels some thumb and some finger share, each distinct
    (voxel, finger mask) is a *token*; a thumb *hits* a token when its reach mask at
    the voxel meets the token's mask, and a pair's count is the number of its finger's
    tokens its thumb hits: the 0/1 hit rows of the thumbs times the 0/1 token rows of
    the fingers. Tokens are few (the fingers of a design set share their voxels and,
    mostly, their bins), so this is a small product.

    Args:
        thumbs: The thumbs' voxel sets, or their :class:`ThumbReach` (to share it between fingers).
        fingers: The fingers' voxel sets.
        opposing: ``(K, words)`` opposing masks (:func:`hand_design.orientation.opposing_masks`).
        block_bytes: Memory of the thumb rows handled at once.
        memory_budget: Bytes the token rows may take (:func:`hand_design.budget.memory_budget` when None).

    Raises:
        InvalidParameterError: A set has no orientation masks, or masks of another width.
        GridTooLargeError: The token rows would exceed the memory budget.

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
    sizes = [len(s.keys) for s in fingers]
    if not nt or not nf or not reach.universe.size or not sum(sizes):
        return out
    fkeys = np.concatenate([s.keys for s in fingers])
    fmasks = np.concatenate([s.orientations for s in fingers if s.orientations is not None])
    owner = np.repeat(np.arange(nf), sizes)
    # the universe: thumb voxels some finger occupies, as indices into reach.universe
    fu = np.unique(fkeys)
    at = np.minimum(np.searchsorted(reach.universe, fu), reach.universe.size - 1)
    cols = at[reach.universe[at] == fu]
    if not cols.size:
        return out
    local = np.full(reach.universe.size, -1, dtype=np.int64)
    local[cols] = np.arange(cols.size)
    universe = reach.universe[cols]
    # finger tokens: distinct (voxel, mask) in the universe
    at = np.minimum(np.searchsorted(universe, fkeys), universe.size - 1)
    inside = universe[at] == fkeys
    pos, masks, owner = at[inside], fmasks[inside], owner[inside]
    if not pos.size:
        return out
    order = np.lexsort((*(masks[:, k] for k in range(w - 1, -1, -1)), pos))
    pos_s, masks_s = pos[order], masks[order]
    new = np.ones(len(order), dtype=bool)
    new[1:] = (pos_s[1:] != pos_s[:-1]) | np.any(masks_s[1:] != masks_s[:-1], axis=1)
    token = np.empty(len(order), dtype=np.int64)
    token[order] = np.cumsum(new) - 1
    t_pos, t_mask = pos_s[new], masks_s[new]
    n_tokens = len(t_pos)
    dtype = np.float32 if universe.size < 2**24 else np.float64
    item = np.dtype(dtype).itemsize
    check_bytes(
        f"the token rows of {nf} finger voxel sets ({n_tokens:,} distinct voxel bins)",
        nf * n_tokens * item + item * n_tokens + 8 * w * (universe.size + n_tokens),
        budget=memory_budget,
        hint="use a larger voxel size, fewer orientation bins or fewer designs",
        fix=("voxel_size",),
    )
    tokens = np.zeros((nf, n_tokens), dtype=dtype)
    tokens[owner, token] = 1.0
    t_local = local[reach.position]
    per = max(1, block_bytes // max(1, 8 * w * (universe.size + n_tokens) + item * n_tokens))
    for start in range(0, nt, per):
        stop = min(nt, start + per)
        lo, hi = reach.offsets[start], reach.offsets[stop]
        p = t_local[lo:hi]
        sel = p >= 0
        rows = np.repeat(np.arange(stop - start), np.diff(reach.offsets[start : stop + 1]))[sel]
        dense = np.zeros((stop - start, universe.size, w), dtype=np.uint64)
        dense[rows, p[sel]] = reach.reach[lo:hi][sel]
        hits = np.any((dense[:, t_pos, :] & t_mask[None, :, :]) != 0, axis=2).astype(dtype)
        out[start:stop] = np.rint(hits @ tokens.T).astype(np.int64)
    return out


def _orientation_bins(metrics: Sequence[ChainMetrics]) -> int:
    """The orientation bins K every chain's voxels carry, or 0 when some chain has no masks."""
    if any(m.voxels.orientations is None for m in metrics):
        return 0
    bins = {m.voxels.bins for m in metrics}
    if len(bins) != 1:
        raise InvalidParameterError(f"the chains' orientation masks have different bin counts: {sorted(bins)}")
    return bins.pop()


def pair_table(
    thumb: Sequence[ChainMetrics],
    fingers: Sequence[Mapping[str, ChainMetrics]],
    *,
    on_finger: Callable[[str], None] | None = None,
    opposition: float = DEFAULT_OPPOSITION,
    overlap_term: str = "z2o",
    finger_terms: str = "index",
) -> PairTable:
    """Terms of every (thumb design, finger design) pair, by :func:`hand_design.terms.combine` on arrays.

    Args:
        thumb: Thumb metrics, one per thumb design.
        fingers: ``{finger: metrics}``, one per finger design (the same fingers in each; the
            paper's index to little; the sums run in :func:`~hand_design.metrics.finger_order`).
        on_finger: Called after each finger's overlap matrices (for progress).
        opposition: Opposition tolerance theta [rad] of the opposable overlaps
            (``MetricSettings.opposition``).
        overlap_term: The overlap term of ``z2``: ``"z2o"`` (the paper) or ``"z2p"``.
        finger_terms: The finger whose W, volume and s stand for all (the paper: ``"index"``), or ``"mean"``.

    When some chain's voxels carry no orientation masks (``orientation_bins = 0``),
    the opposable overlaps and ``z2p`` are NaN.

    """
    overlap_term = check_overlap_term(overlap_term)
    opposition = check_opposition(opposition)
    size = thumb[0].voxel_size
    d3 = size**3
    names = finger_order(fingers[0])
    check_finger_terms(finger_terms, names)
    bins = _orientation_bins([*thumb, *(fd[f] for fd in fingers for f in names)])
    opp = opposing(bins, opposition) if bins else None
    reach = None
    if opp is not None:  # the thumb voxels some finger reaches, their reach masks computed once
        within = np.unique(np.concatenate([fd[f].voxels.keys for fd in fingers for f in names]))
        reach = ThumbReach.of([t.voxels for t in thumb], opp, within)
    shape = (len(thumb), len(fingers))
    overlaps, opposable = {}, {}
    for f in names:
        sets = [fd[f].voxels for fd in fingers]
        counts = overlap_counts([t.voxels for t in thumb], sets)
        overlaps[f] = counts * d3
        if reach is not None and opp is not None:
            opposable[f] = opposable_matrix(reach, sets, opp) * d3
        else:
            opposable[f] = np.full(shape, np.nan)
        if on_finger is not None:
            on_finger(f)
    t_values = ChainValues(
        np.array([t.manipulability for t in thumb])[:, None],
        np.array([t.volume for t in thumb])[:, None],
        np.array([t.sensitivity for t in thumb])[:, None],
    )
    f_values = {
        f: ChainValues(
            np.array([fd[f].manipulability for fd in fingers])[None, :],
            np.array([fd[f].volume for fd in fingers])[None, :],
            np.array([fd[f].sensitivity for fd in fingers])[None, :],
        )
        for f in names
    }
    terms = combine(t_values, f_values, overlaps, opposable, finger_terms=finger_terms, overlap_term=overlap_term)

    def full(x: np.ndarray) -> np.ndarray:
        return np.broadcast_to(x, shape).copy()

    return PairTable(
        thumb=tuple(t.lengths for t in thumb),
        finger=tuple(fd[names[0]].lengths for fd in fingers),
        overlaps=overlaps,
        z1=full(terms.z1),
        z2w=full(terms.z2w),
        z2o=terms.z2o,
        z2=terms.z2,
        z3=full(terms.z3),
        feasible=terms.feasible,
        opposable=opposable,
        z2p=terms.z2p,
        overlap_term=overlap_term,
    )


@dataclass(frozen=True)
class Normalisation:
    """``z_m``, ``z_w``, ``z_s`` and ``z_p`` over the feasible normalisation pairs.

    Attributes:
        z_m: ``max z1``.
        z_w: ``max z2w + max z2o`` (``max z2w + max z2p`` when ``overlap_term`` is ``"z2p"``).
        z_s: ``max z3``.
        max_z2w: ``max z2w``.
        max_z2o: ``max z2o``.
        feasible_pairs: Feasible pairs the maxima are over.
        z_p: ``max z2p`` (NaN without orientation masks).
        overlap_term: The overlap term of ``z2`` and ``z_w``.

    """

    z_m: float
    z_w: float
    z_s: float
    max_z2w: float
    max_z2o: float
    feasible_pairs: int
    z_p: float = math.nan
    overlap_term: str = "z2o"

    def __post_init__(self) -> None:
        check_overlap_term(self.overlap_term)

    @property
    def max_z2p(self) -> float:
        """``max z2p`` (``z_p``)."""
        return self.z_p


def normalisation(table: PairTable) -> Normalisation:
    """Normalisation values over the feasible pairs of ``table`` (``z_w`` by its ``overlap_term``).

    Raises:
        NoFeasiblePairError: No pair is feasible.

    """
    ok = table.feasible
    if not ok.any():
        raise NoFeasiblePairError(
            f"none of the {ok.size} normalisation pairs is feasible (some finger never overlaps the thumb)"
        )
    max_z2w = float(table.z2w[ok].max())
    max_z2o = float(table.z2o[ok].max())
    z_p = float(table.z2p[ok].max())
    return Normalisation(
        z_m=float(table.z1[ok].max()),
        z_w=max_z2w + (max_z2o if table.overlap_term == "z2o" else z_p),
        z_s=float(table.z3[ok].max()),
        max_z2w=max_z2w,
        max_z2o=max_z2o,
        feasible_pairs=int(ok.sum()),
        z_p=z_p,
        overlap_term=table.overlap_term,
    )


def check_weights(weights: Sequence[float]) -> tuple[float, float, float, float]:
    """``(c1, c2, c3, c4)`` of 3 or 4 weights (``c4 = 0`` when 3), or an :class:`InvalidParameterError`."""
    if len(weights) not in (3, 4):
        raise InvalidParameterError(f"weights {tuple(weights)!r} must be 3 numbers (c1, c2, c3) or 4 (and c4)")
    c = tuple(float(x) for x in weights) + (0.0,) * (4 - len(weights))
    return (c[0], c[1], c[2], c[3])


def weighted_terms(
    norm: Normalisation, weights: Sequence[float], overlap_term: str
) -> list[tuple[int, float, str, float, float]]:
    """The weighted terms of the objective, in order: ``(weight index, weight, term, sign, scale)``.

    The objective is ``sum sign * weight * term / scale`` over them.

    A zero weight drops its term (even where its normaliser is 0 or NaN). Shared by
    :func:`objective`, :func:`hand_design.study.pareto.weight_map` and the optimiser's
    objective, so that all three compute the same sum.

    Raises:
        InvalidParameterError: ``overlap_term`` is not the normalisation's.
        NoFeasiblePairError: A weighted term's normaliser is 0, or z_p (c4) or z_w of
            z2p is NaN (no orientation masks).

    """
    c = check_weights(weights)
    if overlap_term != norm.overlap_term:
        raise InvalidParameterError(
            f"the pair terms use overlap term {overlap_term!r} but the normalisation {norm.overlap_term!r}"
        )
    out = []
    for k, (term, scale, sign, name) in enumerate(
        (("z1", norm.z_m, 1.0, "z_m"), ("z2", norm.z_w, 1.0, "z_w"), ("z3", norm.z_s, -1.0, "z_s"),
         ("z2p", norm.z_p, 1.0, "z_p"))
    ):  # fmt: skip
        if c[k] == 0:
            continue
        if math.isnan(scale) and (k == 3 or (k == 1 and overlap_term == "z2p")):
            why = "z2p replaces z2o" if k == 1 else "c4 weights z2p"
            raise NoFeasiblePairError(
                f"normalisation value {name} is NaN: {why}, which needs orientation masks on every chain "
                "(sampling.orientation_bins > 0)"
            )
        if scale == 0:
            extra = " (no feasible normalisation pair has an opposable overlap)" if k == 3 else ""
            raise NoFeasiblePairError(f"normalisation value {name} is 0{extra}: its term cannot be weighted")
        out.append((k, c[k], term, sign, scale))
    return out


def objective(table: PairTable, norm: Normalisation, weights: Sequence[float]) -> np.ndarray:
    """``f = c1 z1/z_m + c2 z2/z_w - c3 z3/z_s + c4 z2p/z_p`` for every pair (NaN where infeasible).

    Args:
        table: The pair terms.
        norm: The normalisation (of the same ``overlap_term`` as ``table``).
        weights: ``(c1, c2, c3)`` or ``(c1, c2, c3, c4)``.

    Raises:
        InvalidParameterError: Not 3 or 4 weights, or the table and the normalisation use different overlap terms.
        NoFeasiblePairError: A weighted term's normaliser is 0 or NaN.

    """
    f = np.zeros(table.z1.shape)
    for _, c, term, sign, scale in weighted_terms(norm, weights, table.overlap_term):
        f += sign * c * table.term(term) / scale
    return np.where(table.feasible, f, np.nan)


@dataclass(frozen=True)
class Optimum:
    """The best pair of a case.

    Attributes:
        thumb_index: Row of the winning thumb design.
        finger_index: Column of the winning finger design.
        thumb: Its thumb lengths.
        finger: Its finger lengths.
        objective: Its objective value.
        terms: Its terms ``{z1, z2w, z2o, z2, z3}`` (``z2`` of the table's overlap term).
        ties: Number of pairs tied with it (1 when unique).
        opposable: Its opposable overlap volumes ``{finger: volume}`` (NaN without orientation masks).
        z2p: Its opposable overlap term (NaN without orientation masks).

    """

    thumb_index: int
    finger_index: int
    thumb: tuple[float, ...]
    finger: tuple[float, ...]
    objective: float
    terms: Mapping[str, float]
    ties: int
    opposable: Mapping[str, float] = field(default_factory=dict)
    z2p: float = math.nan

    @property
    def opposable_ratio(self) -> float:
        """``z2p / z2o``: the share of the overlap where the pads can oppose (NaN without masks)."""
        z2o = self.terms.get("z2o", math.nan)
        return self.z2p / z2o if z2o else math.nan


def search(table: PairTable, f: np.ndarray, tie_tolerance: float = 1e-12) -> Optimum:
    """The best feasible pair of ``table`` under objective values ``f`` (see tie-breaking above).

    Raises:
        NoFeasiblePairError: No pair is feasible.

    """
    if not table.feasible.any() or not np.isfinite(f).any():
        raise NoFeasiblePairError(f"none of the {table.feasible.size} design pairs is feasible")
    best = float(np.nanmax(f))
    tied = np.flatnonzero(np.nan_to_num(f, nan=-np.inf).ravel() >= best - tie_tolerance * max(1.0, abs(best)))
    first = int(tied[0])  # C order: thumb design first, then finger design
    i, j = divmod(first, f.shape[1])
    return Optimum(
        thumb_index=i,
        finger_index=j,
        thumb=table.thumb[i],
        finger=table.finger[j],
        objective=float(f[i, j]),
        terms={t: float(table.term(t)[i, j]) for t in TERMS},
        ties=len(tied),
        opposable={f: float(v[i, j]) for f, v in table.opposable.items()},
        z2p=float(table.z2p[i, j]),
    )


def groups(optima: Mapping[str, Optimum]) -> list[list[str]]:
    """Cases whose optima coincide, in order of their first case."""
    out: dict[tuple[int, int], list[str]] = {}
    for name, opt in optima.items():
        out.setdefault((opt.thumb_index, opt.finger_index), []).append(name)
    return list(out.values())


def percent_change(terms: Mapping[str, float], base: Mapping[str, float]) -> dict[str, float]:
    """``100 (terms - base) / base`` per term."""
    return {t: 100.0 * (terms[t] - base[t]) / base[t] if base[t] != 0 else float("nan") for t in TERMS}
