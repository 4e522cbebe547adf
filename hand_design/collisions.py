"""Collision geometry of a hand, and which configurations of a chain are free of collisions.

``collisions = "palm"`` tests every link a chain moves against the chain's base body and the links fixed to it;
``"self"`` adds the chain's own links against each other. Links on one rigid segment, adjacent links (no link
with geometry between them on the path) and the pairs an MJCF model filters (``contype``/``conaffinity``,
``<exclude>``) are never tested. See docs/method.md, "Collisions".
"""

from __future__ import annotations

import logging
import os
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from .chain import Chain, set_joint_value
from .choices import COLLISIONS
from .exceptions import ModelError, UnknownNameError
from .grid import JointGrid
from .sources.meshes import resolve_reference
from .sources.mjcf import compile_mjcf

if TYPE_CHECKING:
    from .typed import GeometryModel, PinModel

logger = logging.getLogger(__name__)


def check_collisions(value: object) -> str:
    """``value`` if it is one of :data:`COLLISIONS` (UnknownNameError otherwise)."""
    if value not in COLLISIONS:
        raise UnknownNameError("collisions", str(value), COLLISIONS)
    return str(value)


class _Hand(Protocol):
    """What :meth:`HandGeometry.of` reads of a :class:`~hand_design.model.HandModel`."""

    model: PinModel
    urdf: str | None
    path: Path | None
    origin: str


@dataclass(frozen=True)
class HandGeometry:
    """A hand's collision geometry: Pinocchio geometry objects on its model, and pairs never tested.

    ``excluded``: pairs of geometry indices the model filters out; ``without``: links (bodies) left without
    geometry because theirs could not be read; ``cache``: what :func:`chain_collisions` made of it, per chain.
    """

    geometry: GeometryModel
    excluded: frozenset[tuple[int, int]] = frozenset()
    without: tuple[str, ...] = ()
    cache: dict[tuple[object, ...], ChainCollisions | None] = field(default_factory=dict, compare=False, repr=False)

    @classmethod
    def of(cls, hand: _Hand, package_dirs: Sequence[str] = (), *, skip_missing: bool = False) -> HandGeometry:
        """The collision geometry of ``hand``: URDF ``<collision>`` elements, or an MJCF's colliding geoms.

        ModelError: a collision mesh that cannot be read, naming its link (unless ``skip_missing``: then the link
        has no geometry, stated once).
        """
        if hand.urdf is not None:
            return _urdf_geometry(hand, package_dirs, skip_missing)
        if hand.path is not None and hand.path.suffix.lower() in (".xml", ".mjcf"):
            return _mjcf_geometry(hand.model, hand.path, skip_missing)
        raise ModelError(f"{hand.origin or 'the model'} has no file to read collision geometry from")


def _missing(links: Iterable[str], refs: Iterable[str], skip: bool) -> tuple[str, ...]:
    links = tuple(dict.fromkeys(links))
    if links and not skip:
        raise ModelError(
            f"collision mesh {next(iter(refs))!r} of link {links[0]!r} cannot be read; fix the path (--package-dir) "
            "or evaluate without that link's geometry (--skip-missing-geometry)"
        )
    if links:
        logger.warning("links without collision geometry (their meshes cannot be read): %s", ", ".join(links))
    return links


def _urdf_geometry(hand: _Hand, package_dirs: Sequence[str], skip: bool) -> HandGeometry:
    import pinocchio as pin

    assert hand.urdf is not None
    root = ET.fromstring(hand.urdf)
    links, refs, dirs = [], [], [str(Path(d).expanduser().absolute()) for d in package_dirs]
    for link in root.iter("link"):
        for element in list(link.findall("collision")):
            for mesh in element.iter("mesh"):
                path, package = resolve_reference(mesh.get("filename", ""), hand.path, dirs)
                if path is None or not os.access(path, os.R_OK):
                    links.append(link.get("name", "?"))
                    refs.append(mesh.get("filename", ""))
                    link.remove(element)
                    break
                mesh.set("filename", str(path))
                if package is not None:
                    dirs.append(str(package.parent))
    without = _missing(links, refs, skip)
    text = ET.tostring(root, encoding="unicode")
    geometry = pin.buildGeomFromUrdfString(hand.model, text, pin.GeometryType.COLLISION, package_dirs=dirs)
    return HandGeometry(geometry, frozenset(), without)


def _mjcf_shape(m: Any, g: int) -> Any:
    """The coal shape of MuJoCo geom ``g`` (None: a plane or height field, which no link is)."""
    import coal
    import mujoco

    t, size = int(m.geom_type[g]), [float(v) for v in m.geom_size[g]]
    kinds = mujoco.mjtGeom
    if t == kinds.mjGEOM_SPHERE:
        return coal.Sphere(size[0])
    if t == kinds.mjGEOM_CAPSULE:
        return coal.Capsule(size[0], 2 * size[1])
    if t == kinds.mjGEOM_CYLINDER:
        return coal.Cylinder(size[0], 2 * size[1])
    if t == kinds.mjGEOM_BOX:
        return coal.Box(2 * size[0], 2 * size[1], 2 * size[2])
    if t == kinds.mjGEOM_ELLIPSOID:
        return coal.Ellipsoid(*size)
    if t == kinds.mjGEOM_MESH:  # MuJoCo collides a mesh's convex hull
        k = int(m.geom_dataid[g])
        start, n = int(m.mesh_vertadr[k]), int(m.mesh_vertnum[k])
        points = coal.StdVec_Vec3s()
        for p in np.asarray(m.mesh_vert[start : start + n], dtype=float):
            points.append(p)
        return coal.Convex.convexHull(points, False, "")
    return None


def _mjcf_geometry(model: PinModel, path: Path, skip: bool) -> HandGeometry:
    import mujoco
    import pinocchio as pin

    bare: set[str] = set()
    m = compile_mjcf(path, bare, meshes=True)  # the meshes' own shapes (kinematics replaces them by dots)
    without = _missing(sorted(bare), ["(its mesh file)"] * len(bare), skip)
    geometry = pin.GeometryModel()
    index: dict[int, int] = {}
    for g in range(m.ngeom):
        if not (m.geom_contype[g] or m.geom_conaffinity[g]):
            continue
        body = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, int(m.geom_bodyid[g])) or ""
        fid = model.getFrameId(body, pin.FrameType.BODY) if body else model.nframes
        shape = _mjcf_shape(m, g)
        if fid >= model.nframes or shape is None:
            continue  # not part of the hand (an object, the floor)
        frame = model.frames[fid]
        w, x, y, z = (float(v) for v in m.geom_quat[g])
        local = pin.SE3(pin.Quaternion(w, x, y, z).normalized().matrix(), np.asarray(m.geom_pos[g], dtype=float))
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or f"{body}_geom{g}"
        obj = pin.GeometryObject(name, int(frame.parentJoint), fid, frame.placement * local, shape)
        index[g] = geometry.addGeometryObject(obj)
    banned = {frozenset((int(s) >> 16, int(s) & 0xFFFF)) for s in m.exclude_signature}  # <exclude> body pairs
    excluded = set()
    for a, i in index.items():
        for b, j in index.items():
            bodies = frozenset((int(m.geom_bodyid[a]), int(m.geom_bodyid[b])))
            compatible = (m.geom_contype[a] & m.geom_conaffinity[b]) or (m.geom_contype[b] & m.geom_conaffinity[a])
            if i < j and (not compatible or bodies in banned):
                excluded.add((i, j))
    return HandGeometry(geometry, frozenset(excluded), without)


@dataclass(frozen=True)
class ChainCollisions:
    """The geometry one chain tests at each configuration (only its objects and pairs), and the setting.

    ``cache``: what the compiled engine made of it (:func:`hand_design.capsules.chain_capsules`).
    """

    geometry: GeometryModel
    mode: str
    cache: dict[tuple[object, ...], Any] = field(default_factory=dict, compare=False, repr=False)

    @property
    def pairs(self) -> int:
        """Number of pairs tested."""
        return len(self.geometry.collisionPairs)


def segments(model: PinModel, chain: Chain, used: set[int]) -> dict[int, int]:
    """Rigid-segment index of the base joint and each path joint: segments change where a joint carries geometry."""
    base = int(model.frames[chain.base_frame_id].parentJoint)
    first = next(k for k, p in enumerate(chain.path) if not p.held)
    out, seg = {base: 0}, 0
    for k, p in enumerate(chain.path):
        if k >= first and p.joint_id in used:
            seg += 1
        out[p.joint_id] = seg if k >= first else 0
    return out


def held_configuration(model: PinModel, chain: Chain) -> np.ndarray:
    """The neutral configuration with the chain's held joints at their values."""
    import pinocchio as pin

    q = pin.neutral(model)
    for p in chain.path:
        if p.held:
            set_joint_value(model.joints[p.joint_id], q, float(p.model_values(np.array([p.value]))[0]))
    return q


#: coal's GJK tolerance here: its default (1e-6) misjudges near-tangent convex pairs (one in 1e5 configurations).
GJK_TOLERANCE = 1e-10


def geometry_data(geometry: GeometryModel) -> Any:
    """Pinocchio's geometry data of ``geometry``, its collision requests at :data:`GJK_TOLERANCE`."""
    import pinocchio as pin

    data = pin.GeometryData(geometry)
    for request in data.collisionRequests:
        request.gjk_tolerance = GJK_TOLERANCE
    return data


def drop_link_pairs(geometry: GeometryModel, touching: Sequence[tuple[int, int]], what: str) -> None:
    """Remove every pair of ``geometry`` between two links (bodies) that ``touching`` object pairs join."""
    import pinocchio as pin

    objects = geometry.geometryObjects
    links = {frozenset((objects[i].parentFrame, objects[j].parentFrame)) for i, j in touching}
    pairs = [(cp.first, cp.second) for cp in geometry.collisionPairs]  # copies: removing moves the elements
    gone = [(i, j) for i, j in pairs if frozenset((objects[i].parentFrame, objects[j].parentFrame)) in links]
    for i, j in gone:
        geometry.removeCollisionPair(pin.CollisionPair(i, j))
    if gone:
        names = sorted({" - ".join(sorted(objects[k].name.rsplit("_", 1)[0] for k in p)) for p in gone})
        logger.info("%s: not testing links in contact at the neutral pose: %s", what, ", ".join(names))


def chain_collisions(
    hand_geometry: HandGeometry, model: PinModel, chain: Chain, mode: str, *, skip_rest_contacts: bool = True
) -> ChainCollisions | None:
    """What ``chain`` tests under ``mode`` (see the module docstring); None for ``"none"`` or no pair to test.

    ``skip_rest_contacts``: links already in contact at the neutral pose (every sampled joint at 0) are not tested
    against each other, as their geometry overlaps by construction (MoveIt's "default" pairs). **(interpretation)**
    """
    if check_collisions(mode) == "none":
        return None
    key = (id(model), chain, mode, skip_rest_contacts)
    if key not in hand_geometry.cache:
        hand_geometry.cache[key] = _chain_collisions(hand_geometry, model, chain, mode, skip_rest_contacts)
    return hand_geometry.cache[key]


def _chain_collisions(
    hand_geometry: HandGeometry, model: PinModel, chain: Chain, mode: str, skip_rest_contacts: bool
) -> ChainCollisions | None:
    import pinocchio as pin

    geoms = hand_geometry.geometry.geometryObjects
    used = {int(g.parentJoint) for g in geoms}
    seg = segments(model, chain, used)
    place = {i: seg[int(g.parentJoint)] for i, g in enumerate(geoms) if int(g.parentJoint) in seg}
    sub = pin.GeometryModel()
    kept = {i: sub.addGeometryObject(geoms[i]) for i in sorted(place)}
    for i in kept:
        for j in kept:
            a, b = sorted((place[i], place[j]))
            if i < j and b - a > 1 and (a == 0 or mode == "self") and (i, j) not in hand_geometry.excluded:
                sub.addCollisionPair(pin.CollisionPair(kept[i], kept[j]))
    if skip_rest_contacts and sub.collisionPairs:
        data = geometry_data(sub)
        pin.computeCollisions(model, model.createData(), sub, data, held_configuration(model, chain), False)
        hit = [(cp.first, cp.second) for cp, r in zip(sub.collisionPairs, data.collisionResults) if r.isCollision()]
        drop_link_pairs(sub, hit, f"chain {chain.name!r}")
    if not sub.collisionPairs:
        logger.info("chain %r: no pair of its links to test for collisions (%s)", chain.name, mode)
        return None
    return ChainCollisions(sub, mode)


def collision_free(model: PinModel, chain: Chain, grid: JointGrid, tested: ChainCollisions) -> np.ndarray:
    """Whether each configuration of ``grid`` (flat, C order) is free of collisions, by Pinocchio and coal."""
    import itertools

    import pinocchio as pin

    data, gdata = model.createData(), geometry_data(tested.geometry)
    q = held_configuration(model, chain)
    jms = [model.joints[p.joint_id] for p in chain.path]
    free = np.empty(grid.size, dtype=bool)
    for k, values in enumerate(itertools.product(*grid.values)):
        for p, jm in zip(chain.path, jms):
            if not p.held:
                set_joint_value(jm, q, float(p.model_values(np.array([values[p.axis]]))[0]))
        free[k] = not pin.computeCollisions(model, data, tested.geometry, gdata, q, True)
    return free
