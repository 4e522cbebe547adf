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
    ``kids``: the inner points' :func:`block_tree`.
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
        ends, inner_axes = _points(part[level:], samples[level:], shape, tips)
        box = [caps.boxes[j] for j in boxes] or [(np.zeros(3), np.eye(3), np.zeros(3))]
        out.append(PairGroup(  # type: ignore[call-arg]
            (*_axes(part[:level]), *inner_axes), len(outer[0]), _c(outer[0]), _c(outer[1]),
            _c(np.transpose(ends.reshape(len(ends), len(moving), 2, 3), (1, 0, 2, 3))),
            _c([caps.links[i][3] for i in moving]),
            _c(np.array([caps.links[j][1:3] for j in fixed], dtype=np.float64).reshape(-1, 2, 3)),
            _c([caps.links[j][3] for j in fixed]),
            *(_c(np.array([b[x] for b in box], dtype=np.float64)) for x in range(3)),
            np.array([(moving.index(i), fixed.index(j), 0) for i, j in cc]
                     + [(moving.index(i), boxes.index(j), 1) for i, j in cb], dtype=np.int64).reshape(-1, 3),
            *block_tree(tuple(shape[a] for a in inner_axes)),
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
