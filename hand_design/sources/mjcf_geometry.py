"""The visual geometry of an MJCF hand for the viewer, from MuJoCo's compiled geoms (meshes as MuJoCo loaded them)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .couplings import _name
from .mjcf import _se3, compile_mjcf

if TYPE_CHECKING:
    from ..typed import GeometryModel, PinModel

#: MuJoCo's geom types (``mjtGeom``) drawn here; planes and height fields are not.
SPHERE, CAPSULE, ELLIPSOID, CYLINDER, BOX, MESH = 2, 3, 4, 5, 6, 7
#: Geom groups MuJoCo's viewer shows by default.
VISIBLE_GROUPS = (0, 1, 2)
#: Radius of a stand-in link relative to its length, and its colour.
STICK_RADIUS, STICK_RGBA = 0.12, (0.75, 0.75, 0.8, 1.0)


def _mesh(vertices: np.ndarray, faces: np.ndarray) -> Any:
    import coal

    bvh = coal.BVHModelOBBRSS()
    bvh.beginModel(len(faces), len(vertices))
    bvh.addVertices(np.asarray(vertices, dtype=float))
    bvh.addTriangles(np.asarray(faces, dtype=int))
    bvh.endModel()
    return bvh


def _shape(m: Any, g: int) -> Any:
    """The coal shape of geom ``g`` (None for a plane or a height field)."""
    import coal

    kind, size = int(m.geom_type[g]), np.asarray(m.geom_size[g], dtype=float)
    if kind in (SPHERE, CAPSULE, CYLINDER, BOX):
        shape = {SPHERE: coal.Sphere, CAPSULE: coal.Capsule, CYLINDER: coal.Cylinder, BOX: coal.Box}[kind]
        return shape(*{SPHERE: size[:1], BOX: 2 * size}.get(kind, (size[0], 2 * size[1])))
    if kind == ELLIPSOID:  # no ellipsoid in Pinocchio's meshcat viewer: a scaled icosphere
        import trimesh

        sphere = trimesh.creation.icosphere(subdivisions=2)
        return _mesh(sphere.vertices * size, sphere.faces)
    if kind == MESH:
        k = int(m.geom_dataid[g])
        va, vn, fa, fn = (int(x) for x in (m.mesh_vertadr[k], m.mesh_vertnum[k], m.mesh_faceadr[k], m.mesh_facenum[k]))
        return _mesh(m.mesh_vert[va : va + vn], m.mesh_face[fa : fa + fn])
    return None


def mjcf_visual(path: str | os.PathLike[str], model: PinModel) -> GeometryModel:
    """The visible geoms of MJCF file ``path`` on the bodies that the hand's ``model`` has as frames.

    A body whose meshes are missing and that no geom draws gets capsules to its child bodies and sites instead.
    """
    import coal
    import mujoco
    import pinocchio as pin

    bare: set[str] = set()
    m = compile_mjcf(Path(path), bare, meshes=True)
    geometry, drawn = pin.GeometryModel(), set()
    for g in range(m.ngeom):
        body = _name(m, mujoco.mjtObj.mjOBJ_BODY, int(m.geom_bodyid[g]), "body")
        visible = int(m.geom_group[g]) in VISIBLE_GROUPS and model.existFrame(body, pin.FrameType.BODY)
        if not visible or (shape := _shape(m, g)) is None:
            continue
        fid = model.getFrameId(body, pin.FrameType.BODY)
        placement = model.frames[fid].placement * _se3(m.geom_pos[g], m.geom_quat[g])
        name = _name(m, mujoco.mjtObj.mjOBJ_GEOM, g, "geom")
        obj = pin.GeometryObject(name, int(model.frames[fid].parentJoint), fid, placement, shape)
        material = int(m.geom_matid[g])
        obj.meshColor = np.asarray(m.mat_rgba[material] if material >= 0 else m.geom_rgba[g], dtype=float)
        geometry.addGeometryObject(obj)
        drawn.add(int(m.geom_bodyid[g]))
    for b in range(1, m.nbody):  # stand-ins for bodies drawn by no geom: capsules to their child bodies and sites
        body = _name(m, mujoco.mjtObj.mjOBJ_BODY, b, "body")
        if b in drawn or body not in bare or not model.existFrame(body, pin.FrameType.BODY):
            continue
        ends = [m.body_pos[c] for c in range(b + 1, m.nbody) if int(m.body_parentid[c]) == b]
        ends += [m.site_pos[s] for s in range(m.nsite) if int(m.site_bodyid[s]) == b]
        frame = model.frames[model.getFrameId(body, pin.FrameType.BODY)]
        for k, end in enumerate(np.asarray(e, dtype=float) for e in ends):
            length = float(np.linalg.norm(end))
            if length < 1e-9:
                continue
            rotation = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), end / length).matrix()
            shape = coal.Capsule(STICK_RADIUS * length, length)
            placement = frame.placement * pin.SE3(rotation, end / 2)
            obj = pin.GeometryObject(f"{body}_link{k}", int(frame.parentJoint), frame.parentFrame, placement, shape)
            obj.meshColor = np.array(STICK_RGBA)
            geometry.addGeometryObject(obj)
    return geometry
