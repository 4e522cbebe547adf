"""Capsules and boxes that stand in for a chain's collision geometry in the compiled engine.

Each link object becomes an enclosing capsule (segment ``a``-``b`` in its joint's frame, radius ``r``): exact for
capsules and spheres, enclosing for cylinders, boxes and meshes (the segment along the principal axis of the
vertices); each palm object an oriented box in the base frame (exact for boxes, the principal-axes bounding box
otherwise). The stand-ins can only add collisions. See docs/method.md, "Collisions".
"""

from __future__ import annotations

import itertools
import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from .budget import INNER_LIMIT, split_level
from .chain import Chain, PathJoint
from .collisions import ChainCollisions, held_configuration, segments
from .exceptions import ModelError
from .kinematics import ChainKinematics
from .split_parts import JointSamples, _axis_index, _rotate_all
from .typed import PinModel

logger = logging.getLogger(__name__)
Shape = tuple[int, ...]


def _vertices(shape: Any) -> np.ndarray:
    for name in ("points", "vertices"):
        get = getattr(shape, name, None)
        if callable(get):
            return np.asarray(get(), dtype=float).reshape(-1, 3)
    raise ModelError(f"cannot approximate a {type(shape).__name__} collision shape")


def _principal(points: np.ndarray, what: str) -> tuple[np.ndarray, np.ndarray]:
    """Centre and principal axes (rows, largest spread first) of ``points``; ModelError when degenerate."""
    if len(points) < 2 or not np.all(np.isfinite(points)):
        raise ModelError(f"the collision mesh of {what} has {len(points)} usable vertices; cannot fit a capsule to it")
    centre = points.mean(axis=0)
    _, spread, axes = np.linalg.svd(points - centre, full_matrices=False)
    if spread[0] <= 1e-12 * max(1.0, float(np.abs(points).max())):
        raise ModelError(f"the collision mesh of {what} is degenerate (all its vertices coincide)")
    if axes.shape[0] < 3:
        axes = np.vstack([axes, np.cross(axes[0], axes[1]) if axes.shape[0] == 2 else np.zeros((2, 3))])
    axes[2] = np.cross(axes[0], axes[1])
    return centre, axes


#: Segment half-lengths tried by :func:`enclosing_capsule` (evenly from 0 to the axial half-extent).
FIT_STEPS = 64


def enclosing_capsule(axial: np.ndarray, radial: np.ndarray) -> tuple[float, float, float]:
    """The smallest-volume capsule along an axis enclosing points at ``axial`` coordinates and ``radial``
    distances from it, over :data:`FIT_STEPS` half-lengths: (centre, half-length, radius).
    """  # noqa: D205
    lo, hi = float(axial.min()), float(axial.max())
    mid, reach = (lo + hi) / 2, (hi - lo) / 2
    best = (np.inf, 0.0, 0.0)
    for s in np.linspace(0.0, reach, FIT_STEPS):
        r = float(np.sqrt(radial**2 + np.maximum(np.abs(axial - mid) - s, 0.0) ** 2).max())
        volume = np.pi * r * r * (2 * s + 4 * r / 3)
        best = min(best, (volume, float(s), r))
    return mid, best[1], best[2]


def capsule_of(shape: Any, what: str) -> tuple[np.ndarray, np.ndarray, float]:
    """An enclosing capsule ``(a, b, r)`` of a coal shape, in the shape's frame: exact for capsules and spheres, the
    tangent capsule of a cylinder, the smallest-volume enclosing one (:func:`enclosing_capsule`) along the longest
    axis of a box, or along the principal axis of a mesh's vertices.
    """  # noqa: D205
    kind = type(shape).__name__
    z = np.array([0.0, 0.0, 1.0])
    if kind in ("Capsule", "Cylinder"):  # a cylinder: the tangent capsule (with its end spheres, exact)
        return -shape.halfLength * z, shape.halfLength * z, float(shape.radius)
    if kind == "Sphere":
        return np.zeros(3), np.zeros(3), float(shape.radius)
    if kind in ("Box", "Ellipsoid"):
        half = np.asarray(shape.halfSide if kind == "Box" else shape.radii, dtype=float)
        points = np.array(np.meshgrid(*[[-h, h] for h in half])).reshape(3, -1).T  # the corners (enclose both)
        centre, axes = np.zeros(3), np.eye(3)[np.argsort(-half)]
    else:
        points = _vertices(shape)
        centre, axes = _principal(points, what)
    axial = (points - centre) @ axes[0]
    radial = np.sqrt((((points - centre) - np.outer(axial, axes[0])) ** 2).sum(axis=1))
    mid, s, r = enclosing_capsule(axial, radial)
    return centre + (mid - s) * axes[0], centre + (mid + s) * axes[0], r


def box_of(shape: Any, what: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """An enclosing oriented box ``(centre, rotation (columns: its axes), half extents)`` in the shape's frame."""
    if type(shape).__name__ == "Box":
        return np.zeros(3), np.eye(3), np.asarray(shape.halfSide, dtype=float)
    if type(shape).__name__ in ("Capsule", "Cylinder", "Sphere", "Ellipsoid"):
        a, b, r = capsule_of(shape, what)
        half = np.abs(b - a) / 2 + r
        return (a + b) / 2, np.eye(3), half
    points = _vertices(shape)
    centre, axes = _principal(points, what)
    local = (points - centre) @ axes.T
    lo, hi = local.min(axis=0), local.max(axis=0)
    return centre + ((lo + hi) / 2) @ axes, axes.T.copy(), (hi - lo) / 2


#: Shapes the palm keeps as capsules (exactly: see :func:`capsule_of`); the others become boxes.
ROUND = ("Capsule", "Cylinder", "Sphere")
#: The path index of a palm capsule (fixed in the base frame).
PALM = -1


@dataclass(frozen=True)
class ChainCapsules:
    """A chain's stand-ins: link capsules (per path joint index), palm boxes (base frame), and the pairs to test.

    ``links``: (path index, a, b, r) with ``a``, ``b`` in that joint's frame (:data:`PALM`: a palm capsule, in
    the base frame); ``boxes``: (centre, rotation, half)
    in the base frame; ``link_pairs`` / ``palm_pairs``: index pairs into ``links`` / (link, box).
    """

    links: tuple[tuple[int, np.ndarray, np.ndarray, float], ...]
    boxes: tuple[tuple[np.ndarray, np.ndarray, np.ndarray], ...]
    link_pairs: tuple[tuple[int, int], ...]
    palm_pairs: tuple[tuple[int, int], ...]


def chain_capsules(model: PinModel, chain: Chain, tested: ChainCollisions) -> ChainCapsules:
    """The stand-ins of ``tested``'s objects on ``chain``, with the pairs ``tested`` names.

    As for the exact objects (:func:`~hand_design.collisions.chain_collisions`), links whose stand-ins already
    touch at the neutral pose are not tested against each other. Made once per chain (``tested.cache``).
    """
    key = ("capsules", id(model), chain)
    if key not in tested.cache:
        tested.cache[key] = _chain_capsules(model, chain, tested)
    return tested.cache[key]


def _chain_capsules(model: PinModel, chain: Chain, tested: ChainCollisions) -> ChainCapsules:
    import pinocchio as pin

    geom = tested.geometry
    objects = geom.geometryObjects
    where = {p.joint_id: k for k, p in enumerate(chain.path)}
    seg = segments(model, chain, {int(g.parentJoint) for g in objects})
    q = held_configuration(model, chain)
    data, gdata = model.createData(), pin.GeometryData(geom)
    pin.framesForwardKinematics(model, data, q)
    pin.updateGeometryPlacements(model, data, geom, gdata, q)
    base = data.oMf[chain.base_frame_id]
    link_of: dict[int, int] = {}
    links: list[tuple[int, np.ndarray, np.ndarray, float]] = []
    boxes: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    box_of_obj: dict[int, int] = {}
    for i, g in enumerate(objects):
        what = f"link {model.frames[g.parentFrame].name!r}"
        if seg[int(g.parentJoint)] == 0 and type(g.geometry).__name__ in ROUND:  # a palm capsule, base frame
            a, b, r = capsule_of(g.geometry, what)
            placed = base.actInv(gdata.oMg[i])
            link_of[i] = len(links)
            links.append((PALM, placed.act(a), placed.act(b), r))
        elif seg[int(g.parentJoint)] == 0:
            c, rot, half = box_of(g.geometry, what)
            placed = base.actInv(gdata.oMg[i])
            box_of_obj[i] = len(boxes)
            boxes.append((placed.act(c), placed.rotation @ rot, half))
        else:
            a, b, r = capsule_of(g.geometry, what)
            link_of[i] = len(links)
            links.append((where[int(g.parentJoint)], g.placement.act(a), g.placement.act(b), r))

    approximate = sorted({model.frames[objects[i].parentFrame].name for i in link_of
                          if type(objects[i].geometry).__name__ not in ROUND})  # fmt: skip
    if approximate:
        logger.warning(
            "chain %r: the compiled engine tests enclosing capsules for the links %s (they only add collisions); "
            "engine 'reference' tests their exact geometry", chain.name, ", ".join(approximate),
        )  # fmt: skip
    for i in list(link_of):  # a stand-in within another of its link adds nothing (a bone's end spheres)
        if any(j != i and objects[j].parentFrame == objects[i].parentFrame and _within(links[link_of[i]],
               links[link_of[j]]) for j in link_of):  # fmt: skip
            del link_of[i]

    def shape(i: int) -> tuple[Any, Any]:
        if i in box_of_obj:
            return box_shape(*boxes[box_of_obj[i]])
        k, a, b, r = links[link_of[i]]
        joint = base if k == PALM else base.actInv(data.oMi[chain.path[k].joint_id])
        return capsule_shape(joint.act(a), joint.act(b), r)

    kept = set(link_of) | set(box_of_obj)
    pairs = [(cp.first, cp.second) if cp.first in link_of else (cp.second, cp.first) for cp in geom.collisionPairs
             if cp.first in kept and cp.second in kept]  # fmt: skip
    touching = {frozenset((objects[i].parentFrame, objects[j].parentFrame))
                for i, j in pairs if coal_distance(shape(i), shape(j)) <= 0.0}  # fmt: skip
    link_pairs, palm_pairs = [], []
    for i, j in pairs:
        if frozenset((objects[i].parentFrame, objects[j].parentFrame)) in touching:
            continue  # the stand-ins of these links touch at rest: not tested (as for the exact objects)
        if j in link_of:
            link_pairs.append((link_of[i], link_of[j]))
        else:
            palm_pairs.append((link_of[i], box_of_obj[j]))
    return ChainCapsules(tuple(links), tuple(boxes), tuple(link_pairs), tuple(palm_pairs))


def _within(inner: tuple[int, np.ndarray, np.ndarray, float], outer: tuple[int, np.ndarray, np.ndarray, float]) -> bool:
    """Whether capsule ``inner`` lies within capsule ``outer`` (both (joint, a, b, r), same frame)."""
    _, a, b, r = outer
    d = b - a
    for p in inner[1:3]:
        t = 0.0 if not d @ d else float(np.clip((p - a) @ d / (d @ d), 0.0, 1.0))
        if np.linalg.norm(p - (a + t * d)) + inner[3] > r + 1e-12:
            return False
    return bool(inner[0] == outer[0])


def capsule_shape(a: np.ndarray, b: np.ndarray, r: float) -> tuple[Any, Any]:
    """The coal capsule of segment ``a b`` and radius ``r``, and its placement."""
    import coal
    import pinocchio as pin

    axis = b - a
    length = float(np.linalg.norm(axis))
    rot = np.eye(3) if length == 0 else np.asarray(pin.Quaternion.FromTwoVectors(np.eye(3)[2], axis).matrix())
    return coal.Capsule(r, length), coal.Transform3s(rot, (a + b) / 2)


def box_shape(centre: np.ndarray, rot: np.ndarray, half: np.ndarray) -> tuple[Any, Any]:
    """The coal box of an oriented box, and its placement."""
    import coal

    return coal.Box(*(2 * half)), coal.Transform3s(np.asarray(rot, dtype=float), np.asarray(centre, dtype=float))


def coal_distance(first: tuple[Any, Any], second: tuple[Any, Any]) -> float:
    """The distance coal computes between two placed shapes (at most 0: they touch)."""
    import coal

    return float(coal.distance(first[0], first[1], second[0], second[1], coal.DistanceRequest(), coal.DistanceResult()))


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
            *block_tree([shape[a] for a in inner_axes]),
        ))  # fmt: skip
    return out


def block_tree(sizes: Sequence[int]) -> tuple[np.ndarray, np.ndarray]:
    """Blocks of the C-ordered product of axes of ``sizes``: all points, then each leading axis fixed in turn, then
    runs of at most :data:`BLOCK` along the last axis (the leaves). ``(bounds (T, 2): each block's first point and
    end, kids (T, 2): the range of its child blocks (empty: a leaf))``, the root first.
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
    :func:`~hand_design.split_parts.shared_inner_part` builds its points.
    """  # noqa: D205
    pts, order = np.array(points, dtype=np.float64)[None], []  # type: ignore[var-annotated]
    for p, js in zip(reversed(path), reversed(joints)):
        if not p.held and p.axis in order:  # a mimic of an axis already there: point by point
            k = _axis_index(order, shape, p.axis)
            pts = np.einsum("nij,npj->npi", js.rotations[k], pts) + js.translations[k][:, None, :]
            continue
        flat = _rotate_all(js.rotations, pts.reshape(-1, 3)) + js.translations[:, None, :]
        pts = flat.reshape(-1, *pts.shape[1:])
        if not p.held:
            order.insert(0, p.axis)
    return pts, tuple(order)


def _c(values: object) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(values, dtype=np.float64))
