"""The compiled engine's collision pairs grouped by what they depend on, as arrays for its kernels.

A pair between a moving link's capsule and a stand-in fixed in one frame (the palm's base frame, or an earlier
link's joint frame) depends only on the joints between the two: each :class:`PairGroup` holds one moving link's
pairs against one fixed frame over those joints' grid axes alone. See docs/method.md, "Collisions".
"""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from ..budget import INNER_LIMIT, split_level
from ..capsules import PALM, ChainCapsules
from ..chain import PathJoint
from ..kinematics import ChainKinematics
from ..split_parts import JointSamples, _axis_index, _rotate_all

Shape = tuple[int, ...]


class PairGroup(NamedTuple):
    """The tested pairs between one moving link's capsules and stand-ins fixed in one frame (the palm's base frame,
    or an earlier link's joint frame), over the grid axes of the joints between them only.

    ``order``: the grid axes of the group's mask (B', N') in C order, its ``outer`` = B' placements ``rot``,
    ``trans`` of frame F' in the fixed frame, then its N' inner points; ``ends`` (L, N', 2, 3), ``radii``: the
    moving capsules in F'; ``fixed`` (J, 2, 3), ``fixed_radii``, ``bc``, ``br``, ``bh``: the fixed capsules and
    boxes; ``pairs`` (K, 3): (moving, fixed capsule or box, 0: capsule / 1: box), capsule pairs first; ``blocks``,
    ``kids``: the inner points' :func:`block_tree` (the box tests); ``cells``, ``cell_sizes``: their
    :func:`leaf_cells` (the capsule tests).
    """  # noqa: D205

    order: tuple[int, ...]
    outer: int
    rot: np.ndarray
    trans: np.ndarray
    ends: np.ndarray
    radii: np.ndarray
    fixed: np.ndarray
    fixed_radii: np.ndarray
    bc: np.ndarray
    br: np.ndarray
    bh: np.ndarray
    pairs: np.ndarray
    blocks: np.ndarray
    kids: np.ndarray
    cells: np.ndarray
    cell_sizes: np.ndarray


#: The placement of a frame in itself (rotation, translation).
_IDENTITY = (np.eye(3), np.zeros(3))
#: Largest run of an inner block along the last inner axis (a block's stand-ins share one bounding capsule).
BLOCK = 8


def keep_order(kin: ChainKinematics) -> tuple[int, ...]:
    """The grid axes of ``keep`` (outer placements, inner points) of ``kin``'s split, in C order."""
    path, level = kin.chain.path, kin.parts.level
    inner: list[int] = []
    for p in reversed(path[level:]):  # leading first, as shared_inner_part orders its points
        if not p.held and p.axis not in inner:
            inner.insert(0, p.axis)
    return (*_axes(path[:level]), *inner)


def _axes(path: Sequence[PathJoint]) -> tuple[int, ...]:
    return tuple(dict.fromkeys(p.axis for p in path if not p.held))


def _grouped(caps: ChainCapsules) -> dict[tuple[int, int], tuple[list[tuple[int, int]], list[tuple[int, int]]]]:
    """Pairs by (first path index of the joints between, moving link's path index): capsule pairs, box pairs."""
    groups: dict[tuple[int, int], tuple[list[tuple[int, int]], list[tuple[int, int]]]] = {}
    for i, j in caps.link_pairs:
        if caps.links[i][0] < caps.links[j][0]:
            i, j = j, i
        k = caps.links[j][0]
        groups.setdefault((0 if k == PALM else k + 1, caps.links[i][0]), ([], []))[0].append((i, j))
    for i, j in caps.palm_pairs:
        groups.setdefault((0, caps.links[i][0]), ([], []))[1].append((i, j))
    return groups


def group_sizes(kin: ChainKinematics, caps: ChainCapsules) -> list[tuple[int, int, int]]:
    """(outer placements, inner points, moving capsules) of each :func:`pair_groups` group, from the counts alone."""
    path, shape, out = kin.chain.path, kin.grid.shape, []
    for (start, stop), (cc, cb) in _grouped(caps).items():
        part = path[start : stop + 1]
        level = split_level(part, shape, INNER_LIMIT)
        b, n = (math.prod(shape[a] for a in _axes(x)) for x in (part[:level], part[level:]))
        out.append((b, n, len({i for i, _ in cc + cb})))
    return out


def pair_groups(kin: ChainKinematics, caps: ChainCapsules) -> list[PairGroup]:
    """The kernel arrays of ``caps`` over ``kin``'s grid, a :class:`PairGroup` per moving link and fixed frame."""
    path, joints, shape = kin.chain.path, kin.joints, kin.grid.shape
    out = []
    for (start, stop), (cc, cb) in _grouped(caps).items():
        part, samples = path[start : stop + 1], joints[start : stop + 1]
        level = split_level(part, shape, INNER_LIMIT)
        base = (kin.base_rotation, kin.base_translation) if start == 0 else _IDENTITY
        outer = _placements(part[:level], samples[:level], shape, *base)
        moving = list(dict.fromkeys(i for i, _ in cc + cb))
        fixed = list(dict.fromkeys(j for _, j in cc))
        boxes = list(dict.fromkeys(j for _, j in cb))
        tips = [np.asarray(caps.links[i][e]) for i in moving for e in (1, 2)]
        points, inner_axes = _points(part[level:], samples[level:], shape, tips)
        ends = _c(np.transpose(points.reshape(len(points), len(moving), 2, 3), (1, 0, 2, 3)))
        box = [caps.boxes[j] for j in boxes] or [(np.zeros(3), np.eye(3), np.zeros(3))]
        out.append(PairGroup(  # type: ignore[call-arg]
            (*_axes(part[:level]), *inner_axes), len(outer[0]), _c(outer[0]), _c(outer[1]), ends,
            _c([caps.links[i][3] for i in moving]),
            _c(np.array([caps.links[j][1:3] for j in fixed], dtype=np.float64).reshape(-1, 2, 3)),
            _c([caps.links[j][3] for j in fixed]),
            *(_c(np.array([b[x] for b in box], dtype=np.float64)) for x in range(3)),
            np.array([(moving.index(i), fixed.index(j), 0) for i, j in cc]
                     + [(moving.index(i), boxes.index(j), 1) for i, j in cb], dtype=np.int64).reshape(-1, 3),
            *block_tree(tuple(shape[a] for a in inner_axes)),
            *(leaf_cells(tuple(shape[a] for a in inner_axes), ends) if cc else _NO_CELLS),
        ))  # fmt: skip
    return out


@functools.lru_cache(maxsize=64)
def block_tree(sizes: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Blocks of the C-ordered product of axes of ``sizes``: all points, then each leading axis fixed in turn, then
    runs of at most :data:`BLOCK` along the last axis (the leaves). ``(bounds (T, 2): each block's first point and
    end, kids (T, 2): the range of its child blocks (empty: a leaf))``, the root first; cached, so not to be
    written to.
    """  # noqa: D205
    n = math.prod(sizes)
    levels, size = [np.array([0, n])], n
    for s in sizes[:-1]:
        size //= s
        if BLOCK < size < levels[-1][1] - levels[-1][0]:
            levels.append(np.arange(0, n + 1, size))
    last = sizes[-1] if sizes else 1
    levels.append(np.append((np.arange(0, n, last)[:, None] + np.arange(0, last, BLOCK)[None, :]).reshape(-1), n))
    offsets = np.cumsum([0] + [len(v) - 1 for v in levels])
    bounds = np.concatenate([np.stack([v[:-1], v[1:]], axis=1) for v in levels])
    kids = np.full((offsets[-1], 2), offsets[-1], dtype=np.int64)
    for k, (v, w) in enumerate(itertools.pairwise(levels)):
        kids[offsets[k] : offsets[k + 1]] = offsets[k + 1] + np.stack(
            [np.searchsorted(w, v[:-1]), np.searchsorted(w, v[1:])], axis=1
        )
    return bounds.astype(np.int64), kids


def _placements(
    path: Sequence[PathJoint], joints: Sequence[JointSamples], shape: Shape, rot: np.ndarray, trans: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Placements (M, 3, 3), (M, 3) of ``path``'s last joint frame, from (``rot``, ``trans``), over the C-ordered
    product of its axes (first appearance first); a joint whose axis already appeared follows it point by point.
    """  # noqa: D205
    rot, trans, order = rot[None], trans[None], []  # type: ignore[var-annotated]
    for p, js in zip(path, joints):
        if not p.held and p.axis in order:
            k = _axis_index(order, shape, p.axis)
            trans = trans + np.einsum("aij,aj->ai", rot, js.translations[k])
            rot = rot @ js.rotations[k]
            continue
        trans = (trans[:, None, :] + _rotate_all(rot, js.translations)).reshape(-1, 3)
        rot = (rot[:, None] @ js.rotations[None]).reshape(-1, 3, 3)
        if not p.held:
            order.append(p.axis)
    return rot, trans


def _points(
    path: Sequence[PathJoint], joints: Sequence[JointSamples], shape: Shape, points: Sequence[np.ndarray]
) -> tuple[np.ndarray, tuple[int, ...]]:
    """``points`` given in ``path``'s last joint frame, in the frame its first joint hangs from, over the C-ordered
    product of its axes (N, P, 3), and these axes (leading first); built from the tip backwards, as
    :func:`~hand_design.split_parts.shared_inner_part` builds its points. Cached by value (not to be written to).
    """  # noqa: D205
    motions = tuple((p.held, p.axis, js.rotations.tobytes(), js.translations.tobytes()) for p, js in zip(path, joints))
    return _expanded(np.array(points, dtype=np.float64).tobytes(), motions, shape)


@functools.lru_cache(maxsize=16)
def _expanded(
    points: bytes, motions: tuple[tuple[bool, int, bytes, bytes], ...], shape: Shape
) -> tuple[np.ndarray, tuple[int, ...]]:
    pts, order = np.frombuffer(points).reshape(1, -1, 3).copy(), []  # type: ignore[var-annotated]
    for held, axis, rot, trans in reversed(motions):
        rotations, translations = np.frombuffer(rot).reshape(-1, 3, 3), np.frombuffer(trans).reshape(-1, 3)
        if not held and axis in order:  # a mimic of an axis already there: point by point
            k = _axis_index(order, shape, axis)
            pts = np.einsum("nij,npj->npi", rotations[k], pts) + translations[k][:, None, :]
            continue
        pts = (_rotate_all(rotations, pts.reshape(-1, 3)) + translations[:, None, :]).reshape(-1, *pts.shape[1:])
        if not held:
            order.insert(0, axis)
    return pts, tuple(order)


def _c(values: object) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(values, dtype=np.float64))


#: Points per leaf cell of the capsule tests, and cells per group of cells: the lanes of the kernels' loops.
CELL = 8
#: Points of the grid sampled (evenly in C order) for how far a step along each axis moves the capsule ends.
_RATE_SAMPLES = 64


def _read_only(*arrays: np.ndarray) -> tuple[np.ndarray, ...]:
    """``arrays``, made read-only (cached, and all of one numba type: one compiled kernel)."""
    for a in arrays:
        a.flags.writeable = False
    return arrays


#: The cells of a group without capsule pairs: none.
_NO_CELLS = _read_only(np.zeros((0, CELL, 1), dtype=np.int64), np.zeros((0, CELL), dtype=np.int64))


def leaf_cells(sizes: Shape, ends: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The leaf cells of the capsule tests over the C-ordered inner grid of ``sizes``, for the moving capsules
    ``ends`` (L, N, 2, 3): ``(cells (G, CELL, P): each cell's points (a short cell repeats its first), in groups,
    sizes (G, CELL): its count of points (0: padding))``.

    A cell is a box of grid steps (at most :data:`CELL` points), a group a box of cells (at most :data:`CELL`). The
    kernels bound each by one capsule around its mean segment, so the boxes' shapes are chosen for small spreads:
    the most points, then the least ``sum over axes ((steps - 1) * rate) ** 2``, where ``rate`` is how far a
    capsule end moves in one step along the axis (the mean over 64 sampled points of the largest of the ends). The
    choice affects only the work; every point is tested exactly.
    """  # noqa: D205
    sizes = sizes or (1,)
    sample, step, ok = _rate_sample(sizes)
    moved = ends[:, sample + step] - ends[:, sample]  # (L, axes, samples, 2, 3)
    largest = np.sqrt((moved * moved).sum(-1)).max(axis=(0, 3))
    rates = (largest * ok).sum(axis=1) / np.maximum(ok.sum(axis=1), 1)
    cell = _box(sizes, (1,) * len(sizes), rates)
    group = _box(tuple(-(-s // n) for s, n in zip(sizes, cell, strict=True)), cell, rates)
    return cell_table(sizes, cell, group)


@functools.lru_cache(maxsize=64)
def _rate_sample(sizes: Shape) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:data:`_RATE_SAMPLES` points of the grid of ``sizes`` (evenly in C order), per axis (axes, samples): the
    points, the steps to their next along the axis, and whether they have one.
    """  # noqa: D205
    sample = np.linspace(0, math.prod(sizes) - 1, _RATE_SAMPLES).astype(np.int64)
    strides = np.cumprod((1, *sizes[:0:-1]))[::-1][:, None]
    ok = sample // strides % np.array(sizes)[:, None] < np.array(sizes)[:, None] - 1
    return np.broadcast_to(sample, ok.shape), np.where(ok, strides, 0), ok


def _box(limits: Shape, unit: Shape, rates: np.ndarray) -> Shape:
    """Of :func:`_boxes` of ``limits``, the one of the least spread (see :func:`leaf_cells`), ``unit`` steps a unit."""
    shapes = _boxes(limits)
    return tuple(int(k) for k in shapes[np.argmin((((shapes * unit - 1) * rates) ** 2).sum(axis=1))])


@functools.lru_cache(maxsize=64)
def _boxes(limits: Shape) -> np.ndarray:
    """The box shapes (steps per axis, at most ``limits``) of the most units, at most :data:`CELL`, one a row."""
    shapes = [n for n in itertools.product(*(range(1, min(x, CELL) + 1) for x in limits)) if math.prod(n) <= CELL]
    most = max(math.prod(n) for n in shapes)
    return np.array([n for n in shapes if math.prod(n) == most])


@functools.lru_cache(maxsize=64)
def cell_table(sizes: Shape, cell: Shape, group: Shape) -> tuple[np.ndarray, np.ndarray]:
    """:func:`leaf_cells`' arrays for boxes of ``cell`` steps in groups of ``group`` cells (cached: not to be written
    to). Cells and groups in C order of their boxes; boxes cut at the grid's end; empty groups left out.
    """  # noqa: D205
    span = [c * g for c, g in zip(cell, group, strict=True)]
    padded = [-(-s // w) * w for s, w in zip(sizes, span, strict=True)]
    grid = np.full(padded, -1, dtype=np.int64)
    grid[tuple(slice(0, s) for s in sizes)] = np.arange(math.prod(sizes)).reshape(sizes)
    split = [x for p, g, c in zip(padded, group, cell, strict=True) for x in (p // (g * c), g, c)]
    k = len(sizes)
    points = grid.reshape(split).transpose([*range(0, 3 * k, 3), *range(1, 3 * k, 3), *range(2, 3 * k, 3)])
    points = points.reshape(-1, math.prod(group), math.prod(cell))
    points = points[(points >= 0).any(axis=(1, 2))]
    points = np.concatenate([points, np.full((len(points), CELL - points.shape[1], points.shape[2]), -1)], axis=1)
    points = np.take_along_axis(points, np.argsort(points < 0, axis=2, kind="stable"), axis=2)  # a cell's first
    counts = (points >= 0).sum(axis=2)
    points = np.where(points >= 0, points, np.maximum(points[:, :, :1], 0))
    out = _read_only(np.ascontiguousarray(points), np.ascontiguousarray(counts))
    return out[0], out[1]
