"""Drawing a :class:`~hand_design.viz.scene.DesignScene` into meshcat, and aiming meshcat's camera at it.

Scene tree: ``hand``, ``workspace/<chain>``, ``colliding/<chain>``, ``overlap/<finger>``, ``opposable/<finger>``,
``compare/...``.
"""

from __future__ import annotations

import contextlib
import io
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import ModelError
from ..orientation import reachability
from ..sources.load import model_kind
from ..sources.mjcf_geometry import mjcf_visual
from ..voxels import VoxelSet
from .camera import DEFAULT_DIRECTION, CameraPlacement, bounds, camera_placement, hand_points
from .legend import ColorScale, chain_colors, check_color_mode, colliding_color, color_scale
from .scene import ChainCloud, DesignScene

if TYPE_CHECKING:
    from ..typed import GeometryModel, PinModel, Visualizer

#: Size of a cloud's points relative to the diagonal of everything drawn of its scene (0.008 for the paper hand).
POINT_SIZE_FRACTION = 1 / 250
#: Side of a workspace voxel's point (reachability colours) relative to the voxel edge.
VOXEL_POINT_FRACTION = 0.45
#: Edge of an overlap box, and of an opposable box, relative to the voxel edge.
OVERLAP_BOX_FRACTION = 0.96
OPPOSABLE_BOX_FRACTION = 0.6
#: ``meshPath`` of Pinocchio's primitive geometries.
_PRIMITIVES = {"BOX", "SPHERE", "CYLINDER", "CAPSULE", "CONE", "ELLIPSOID", "PLANE", "HALFSPACE", "CONVEX", ""}


def _build_geometry(scene: DesignScene) -> GeometryModel:
    """The visual geometry of the scene's hand: its (resolved) URDF's, or an MJCF file's."""
    import pinocchio as pin

    hand = scene.hand
    text = hand.urdf if scene.visual_urdf is None else scene.visual_urdf
    if text is None and hand.path is not None and model_kind(hand.path) == "mjcf":
        return mjcf_visual(hand.path, hand.model)
    if text is None:
        raise ModelError("the model has no URDF text or MJCF file to draw")
    return pin.buildGeomFromUrdfString(hand.model, text, pin.GeometryType.VISUAL, package_dirs=list(scene.package_dirs))


def scene_geometry(scene: DesignScene) -> tuple[GeometryModel | None, str | None]:
    """``(geometry, None)``: the scene's visual ``pin.GeometryModel`` (built once), or ``(None, error message)``."""
    if "visual" not in scene._cache:
        try:
            scene._cache["visual"] = (_build_geometry(scene), None)
        except Exception as exc:  # e.g. a mesh file that exists but cannot be read
            text = str(exc).strip()
            scene._cache["visual"] = (None, text.splitlines()[-1] if text else type(exc).__name__)
    return scene._cache["visual"]


def draw_model(vis: Visualizer, model: PinModel, visual: GeometryModel, q: np.ndarray, node: str = "hand") -> None:
    """Draw a Pinocchio model's visual geometry at ``q`` under ``node`` (any source: URDF, MJCF)."""
    from pinocchio.visualize import MeshcatVisualizer

    viz = MeshcatVisualizer(model, None, visual)
    with contextlib.redirect_stdout(io.StringIO()):  # pinocchio prints the viewer URL
        viz.initViewer(viewer=vis)
    viz.loadViewerModel(rootNodeName=node)
    viz.display(q)


def _draw_hand(vis: Visualizer, scene: DesignScene, prefix: str) -> str:
    """Draw the hand's geometry; its summary line."""
    visual, error = scene_geometry(scene)
    if visual is None:
        return f"{prefix}hand: not drawn ({error})"
    draw_model(vis, scene.hand.model, visual, scene.q, f"{prefix}hand")
    vis[f"{prefix}hand"].set_transform(scene.base)  # the hand's base frame on the clouds' origin
    meshes = sum(1 for o in visual.geometryObjects if o.meshPath and o.meshPath.upper() not in _PRIMITIVES)
    text = f"{prefix}hand: {scene.label or 'design'} ({visual.ngeoms} visual geometries, {meshes} from mesh files)"
    if scene.missing_meshes:
        text += f"; {len(scene.missing_meshes)} mesh files not found, not drawn"
    return text


def _draw_workspace(
    vis: Visualizer, node: str, cloud: ChainCloud, color: tuple[float, float, float], point_size: float,
    scale: ColorScale | None, color_by: str,
) -> str:  # fmt: skip
    """Draw one chain's workspace: its voxels on ``scale``, or its fingertip positions in ``color``; its summary."""
    import meshcat.geometry as g

    vox = cloud.voxels
    if color_by == "reachability" and scale is not None and vox.orientations is not None and vox.count:
        index = reachability(vox.orientations, vox.bins)
        vis[node].set_object(
            g.PointCloud(
                position=vox.centers().T.astype(np.float32),
                color=scale.colors(index).T,
                size=vox.voxel_size * VOXEL_POINT_FRACTION,
            )
        )
        return (
            f"{node}: {vox.count:,} voxels coloured by orientation reachability "
            f"(mean {index.mean():.3f}, max {index.max():.3f} of {vox.bins} bins; volume {vox.volume:.4g})"
        )
    colors = np.tile(np.array(color, dtype=np.float32), (len(cloud.points), 1))
    vis[node].set_object(g.PointCloud(position=cloud.points.T.astype(np.float32), color=colors.T, size=point_size))
    return (
        f"{node}: {len(cloud.points):,} of {cloud.total:,} fingertip positions "
        f"({vox.count:,} voxels, volume {vox.volume:.4g})"
        + ("; no orientation bins, coloured by chain" if color_by == "reachability" else "")
    )


def _draw_colliding(vis: Visualizer, node: str, cloud: ChainCloud, rgb: tuple[float, ...], size: float) -> str:
    """Draw one chain's colliding configurations' fingertip positions, dimmed; its summary line."""
    import meshcat.geometry as g

    colors = np.tile(np.array(colliding_color(rgb), dtype=np.float32), (len(cloud.colliding), 1))
    vis[node].set_object(g.PointCloud(position=cloud.colliding.T.astype(np.float32), color=colors.T, size=size))
    return f"{node}: {len(cloud.colliding):,} of the {cloud.n_colliding:,} colliding configurations' fingertips"


def _draw_boxes(vis: Visualizer, scene: DesignScene, prefix: str) -> list[str]:
    """Draw each finger's overlap (translucent) and opposable (solid) boxes; their summary lines."""
    import meshcat.geometry as g
    import trimesh

    lines = []
    colors = chain_colors(scene)

    def boxes(node: str, voxels: VoxelSet, fraction: float, material: object) -> None:
        if voxels.count:  # one box per voxel, ``fraction`` of the voxel edge wide
            mesh = trimesh.voxel.ops.multibox(voxels.centers(), pitch=voxels.voxel_size * fraction)
            vis[node].set_object(g.TriangularMeshGeometry(mesh.vertices, mesh.faces), material)

    for finger, vox in scene.overlaps.items():
        hexcolor = int.from_bytes(bytes(int(c * 255) for c in colors[finger][:3]), "big")
        translucent = g.MeshLambertMaterial(color=hexcolor, opacity=0.3, transparent=True)
        boxes(f"{prefix}overlap/{finger}", vox, OVERLAP_BOX_FRACTION, translucent)
        lines.append(f"{prefix}overlap/{finger}: {vox.count:,} voxels shared with the thumb")
        opp = scene.opposable.get(finger)
        if opp is None:
            continue
        boxes(f"{prefix}opposable/{finger}", opp, OPPOSABLE_BOX_FRACTION, g.MeshLambertMaterial(color=hexcolor))
        theta = math.degrees(scene.opposition or 0.0)
        lines.append(
            f"{prefix}opposable/{finger}: {opp.count:,} of {vox.count:,} shared voxels where the thumb's and the "
            f"finger's pads can oppose (within {theta:g} deg)"
        )
    return lines


def draw(
    vis: Visualizer,
    scene: DesignScene,
    *,
    prefix: str = "",
    point_size: float | None = None,
    color_by: str = "reachability",
    scale: ColorScale | None = None,
) -> list[str]:
    """Draw ``scene`` into a meshcat visualizer under ``prefix``; return one summary line per node.

    ``point_size`` defaults to :data:`POINT_SIZE_FRACTION` of the scene's diagonal. With ``color_by="reachability"``
    a workspace with orientation bins is one point per voxel coloured on ``scale`` (this scene's when None); else
    its fingertip positions in the chain's colour.
    """
    import meshcat.transformations as tf

    check_color_mode(color_by)
    root = prefix.rstrip("/")
    if point_size is None:
        lo, hi = bounds(scene_points([scene]))
        point_size = float(np.linalg.norm(hi - lo)) * POINT_SIZE_FRACTION or 0.008
    if color_by == "reachability" and scale is None:
        scale = color_scale([scene])
    colors = chain_colors(scene)
    lines = [_draw_hand(vis, scene, prefix)] + [
        _draw_workspace(vis, f"{prefix}workspace/{chain}", cloud, colors[chain], point_size, scale, color_by)
        for chain, cloud in scene.clouds.items()
    ]
    lines += [
        _draw_colliding(vis, f"{prefix}colliding/{chain}", cloud, colors[chain], point_size)
        for chain, cloud in scene.clouds.items()
        if len(cloud.colliding)
    ]
    lines += _draw_boxes(vis, scene, prefix)
    if root and np.any(scene.offset):
        vis[root].set_transform(tf.translation_matrix(scene.offset))
    return lines


def scene_points(scenes: Sequence[DesignScene], *, workspace_voxels: bool = False) -> np.ndarray:
    """(N, 3) points of everything drawn (hands, clouds, overlap voxels; ``workspace_voxels``: those too), offset."""
    parts = []
    for sc in scenes:
        visual, _ = scene_geometry(sc)
        hand = hand_points(sc.hand.model, visual, sc.q, sc.base_joint)
        parts.append(hand @ sc.base[:3, :3].T + sc.base[:3, 3] + sc.offset)
        parts += [p + sc.offset for c in sc.clouds.values() for p in (c.points, c.colliding)]
        boxes = [*sc.overlaps.values(), *((c.voxels for c in sc.clouds.values()) if workspace_voxels else ())]
        for vox in boxes:
            if vox.count:
                centers = vox.centers()
                parts += [centers - vox.voxel_size / 2 + sc.offset, centers + vox.voxel_size / 2 + sc.offset]
    return np.concatenate(parts)


def frame_camera(
    vis: Visualizer,
    scenes: Sequence[DesignScene],
    *,
    direction: ArrayLike = DEFAULT_DIRECTION,
    fill: float = 0.85,
    aspect: float = 4 / 3,
    workspace_voxels: bool = False,
) -> CameraPlacement:
    """Aim the camera so that everything drawn of ``scenes`` fills the view (see :func:`camera_placement`)."""
    points = scene_points(scenes, workspace_voxels=workspace_voxels)
    placement = camera_placement(points, direction=direction, fill=fill, aspect=aspect)
    set_camera(vis, placement.target, placement.eye, near=placement.near, far=placement.far)
    return placement


def open_viewer(zmq_url: str) -> Visualizer:
    """A meshcat Visualizer connected to a running server."""
    import meshcat

    with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints the URL on connecting
        vis = meshcat.Visualizer(zmq_url=zmq_url)
    vis.delete()
    return vis


def set_camera(
    vis: Visualizer,
    target: ArrayLike = (0.55, 0.0, 0.3),
    eye: ArrayLike = (0.9, 1.1, 0.8),
    *,
    near: float | None = None,
    far: float | None = None,
) -> None:
    """Aim the default camera at ``target`` from ``eye`` (offset from the target, hand frame), on a white page.

    meshcat 0.3.2's orbit controls always look at the origin, so the content is moved by ``-target`` instead;
    ``near`` and ``far`` set the clipping distances.
    """
    import meshcat.transformations as tf

    target, eye = np.asarray(target, dtype=float), np.asarray(eye, dtype=float)
    shift = tf.translation_matrix(-target)
    vis["/meshcat"].set_transform(shift)
    vis["/Axes"].set_transform(shift)
    vis["/Cameras/default"].set_transform(np.eye(4))
    # The camera object lives in a y-up frame: hand-frame (x, y, z) is (x, z, -y) there.
    cam = vis["/Cameras/default/rotated/<object>"]
    cam.set_property("position", [float(eye[0]), float(eye[2]), -float(eye[1])])
    for key, value in (("near", near), ("far", far)):
        if value is not None:
            cam.set_property(key, float(value))
    vis["/Grid"].set_property("visible", False)
    vis["/Background"].set_property("top_color", [1.0, 1.0, 1.0])
    vis["/Background"].set_property("bottom_color", [0.93, 0.94, 0.96])
