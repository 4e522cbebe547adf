"""Capsules and boxes that stand in for a chain's collision geometry in the compiled engine.

Each link object becomes an enclosing capsule (segment ``a``-``b`` in its joint's frame, radius ``r``): exact for
capsules and spheres, enclosing for cylinders, boxes and meshes (the segment along the principal axis of the
vertices); each palm object an oriented box in the base frame (exact for boxes, the principal-axes bounding box
otherwise). The stand-ins can only add collisions. See docs/method.md, "Collisions".
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any

import numpy as np

from .chain import Chain
from .collisions import ChainCollisions, held_configuration, segments
from .exceptions import ModelError
from .typed import PinModel

logger = logging.getLogger(__name__)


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


def approximated_links(model: PinModel, chain: Chain, tested: ChainCollisions) -> list[str]:
    """The links whose compiled stand-ins enclose more than their geometry (sorted names).

    On a moving link, an object that is not round (its enclosing capsule); on the palm, one that is neither round
    nor a box (its bounding box).
    """
    objects = tested.geometry.geometryObjects
    seg = segments(model, chain, {int(g.parentJoint) for g in objects})
    exact = {True: ROUND, False: (*ROUND, "Box")}
    return sorted({model.frames[g.parentFrame].name for g in objects
                   if type(g.geometry).__name__ not in exact[seg[int(g.parentJoint)] != 0]})  # fmt: skip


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

    approximate = approximated_links(model, chain, tested)
    if approximate:
        logger.warning(
            "chain %r: the compiled engine tests enclosing stand-ins for the links %s (they only add collisions); "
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
