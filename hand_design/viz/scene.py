"""The meshcat scene of one or two hand designs.

Scene tree (each node can be toggled in meshcat's controls)::

    hand                      the hand's visual geometry, from its generated URDF
    workspace/<chain>         fingertip positions of each chain, a point cloud in its colour
    overlap/<finger>          thumb-finger overlap voxels, translucent boxes
    compare/...               the same for a second design, offset sideways
"""

from __future__ import annotations

import contextlib
import io
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..exceptions import InvalidParameterError
from ..grid import JointGrid
from ..kinematics import ChainKinematics
from ..metrics import MetricSettings, evaluate_chain
from ..model import HandModel
from ..params import CHAIN_NAMES, FINGER_NAMES, HandParameters
from ..voxels import VoxelSet

#: RGB colour of each chain's cloud (saturated, easy to tell apart).
CHAIN_COLORS: dict[str, tuple[float, float, float]] = {
    "thumb": (0.90, 0.10, 0.10),
    "index": (0.10, 0.35, 0.95),
    "middle": (0.05, 0.75, 0.15),
    "ring": (1.00, 0.55, 0.00),
    "little": (0.65, 0.15, 0.85),
}
#: Named poses, degrees per chain (thumb q1..q5, fingers q2..q5).
POSES_DEG: dict[str, dict[str, tuple[float, ...]]] = {
    "zero": {"thumb": (0, 0, 0, 0, 0), "finger": (0, 0, 0, 0)},
    "open": {"thumb": (30, -30, 0, -10, -10), "finger": (0, -90, 0, 0)},
    "grasp": {"thumb": (60, -60, 20, -40, -30), "finger": (0, -40, -50, -40)},
}


class InvalidConfigurationError(InvalidParameterError):
    """A joint configuration is malformed or outside the joint limits."""


def pose(name: str, hand: HandModel) -> dict[str, np.ndarray]:
    """Joint values [rad] of a named pose for every chain of ``hand``."""
    if name not in POSES_DEG:
        raise InvalidConfigurationError(f"pose {name!r} is not one of {list(POSES_DEG)}")
    out = {}
    for chain in hand.chains:
        deg = POSES_DEG[name]["thumb" if chain == "thumb" else "finger"]
        out[chain] = np.radians(np.array(deg, dtype=float))
    return out


def parse_q(items: Sequence[str], hand: HandModel) -> dict[str, np.ndarray]:
    """Parse ``CHAIN=DEG,DEG,...`` items into joint values [rad], checking counts and limits."""
    out: dict[str, np.ndarray] = {}
    for item in items:
        chain, sep, values = item.partition("=")
        if not sep or chain not in hand.chains:
            raise InvalidConfigurationError(
                f"--q {item!r} must be CHAIN=DEG,DEG,... with CHAIN one of {list(hand.chains)}"
            )
        c = hand.chain(chain)
        try:
            deg = [float(v) for v in values.split(",")]
        except ValueError:
            raise InvalidConfigurationError(f"--q {item!r}: joint values must be numbers (degrees)") from None
        if len(deg) != c.dof:
            raise InvalidConfigurationError(f"--q {item!r} has {len(deg)} values; chain {chain} has {c.dof} joints")
        q = np.radians(deg)
        for name, v, lo, hi in zip(c.joint_names, q, c.lower, c.upper):
            if not (math.isfinite(v) and lo - 1e-9 <= v <= hi + 1e-9):
                raise InvalidConfigurationError(
                    f"--q {item!r}: {name} = {math.degrees(v):g} deg is outside "
                    f"[{math.degrees(lo):g}, {math.degrees(hi):g}] deg"
                )
        out[chain] = q
    return out


@dataclass(frozen=True)
class ChainCloud:
    """A subsample of one chain's fingertip positions.

    Attributes:
        chain: Chain name.
        points: (N, 3) positions in the hand frame.
        total: Number of grid configurations sampled from.
        voxels: The chain's workspace voxel set.

    """

    chain: str
    points: np.ndarray
    total: int
    voxels: VoxelSet


@dataclass(frozen=True)
class DesignScene:
    """Everything drawn for one design.

    Attributes:
        params: The hand parameters (None for a user's URDF).
        hand: Its model.
        q: Full configuration vector shown.
        clouds: ``{chain: ChainCloud}``.
        overlaps: ``{finger: thumb ∩ finger voxels}``.
        label: Text naming the design.
        offset: (3,) translation of this design in the viewer.

    """

    params: HandParameters | None
    hand: HandModel
    q: np.ndarray
    clouds: Mapping[str, ChainCloud]
    overlaps: Mapping[str, VoxelSet]
    label: str
    offset: np.ndarray = field(default_factory=lambda: np.zeros(3))


def _subsample(kin: ChainKinematics, count: int, rng: np.random.Generator) -> np.ndarray:
    """About ``count`` tip positions drawn uniformly from the grid of ``kin``."""
    fraction = min(1.0, count / kin.grid.size)
    parts = []
    for chunk in kin.iter_positions():
        k = round(fraction * len(chunk))
        if k:
            parts.append(chunk[rng.choice(len(chunk), size=k, replace=False)])
    return np.concatenate(parts)


def subsample_positions(hand: HandModel, chain: str, step: float, count: int, seed: int = 0) -> tuple[np.ndarray, int]:
    """About ``count`` fingertip positions drawn uniformly from the chain's grid, and the grid size."""
    c = hand.chain(chain)
    grid = JointGrid.for_chain(c, step)
    kin = ChainKinematics(hand.model, c, grid)
    return _subsample(kin, count, np.random.default_rng(seed)), grid.size


def build_scene(
    params: HandParameters,
    settings: MetricSettings | None = None,
    *,
    q: Mapping[str, np.ndarray] | None = None,
    pose_name: str = "open",
    points: int = 20_000,
    label: str = "",
    offset: Sequence[float] = (0.0, 0.0, 0.0),
) -> DesignScene:
    """Compute the clouds and overlaps of one design.

    Args:
        params: The hand.
        settings: Joint steps and voxel size (paper defaults when None).
        q: Joint values [rad] per chain; the others take ``pose_name``.
        pose_name: Named pose of the chains not in ``q``.
        points: Points per chain cloud (a uniform subsample of the grid).
        label: Text naming the design.
        offset: Translation of the design in the viewer.

    """
    settings = MetricSettings() if settings is None else settings
    if points < 1:
        raise InvalidParameterError(f"points {points!r} must be >= 1")
    hand = HandModel.from_parameters(params)
    values = {**pose(pose_name, hand), **(q or {})}
    full = hand.neutral()
    for chain, v in values.items():
        full[list(hand.chain(chain).idx_q)] = v
    clouds = {}
    for chain in CHAIN_NAMES:
        step = settings.step_for(chain)
        m = evaluate_chain(hand, chain, settings)
        pts, total = subsample_positions(hand, chain, step, points)
        clouds[chain] = ChainCloud(chain, pts, total, m.voxels)
    overlaps = {f: clouds["thumb"].voxels.intersection(clouds[f].voxels) for f in FINGER_NAMES}
    return DesignScene(params, hand, full, clouds, overlaps, label, np.asarray(offset, dtype=float))


def build_urdf_scene(
    urdf,  # type: ignore[no-untyped-def]
    tips: Sequence[str],
    *,
    thumb: str | None,
    step: float,
    voxel_size: float = 0.05,
    ranges: Mapping[str, tuple[float, float]] | None = None,
    linear_step: float | None = None,
    fit_step: bool = False,
    points: int = 20_000,
    seed: int = 0,
) -> DesignScene:
    """The scene of a user's hand model: one cloud per tip, and the thumb's overlaps."""
    from ..grid import JointGrid
    from ..metrics import evaluate_chain

    hand = urdf if isinstance(urdf, HandModel) else HandModel.from_urdf(urdf)
    names = list(dict.fromkeys([*tips, *([thumb] if thumb else [])]))
    settings = MetricSettings(thumb_step=step, finger_step=step, voxel_size=voxel_size)
    rng = np.random.default_rng(seed)
    clouds = {}
    for tip in names:
        chain = hand.add_chain(tip, tip, ranges=ranges)
        grid = JointGrid.for_chain(chain, step, linear_step=linear_step, fit_step=fit_step)
        m = evaluate_chain(hand, chain, settings, grid=grid, step=step)
        clouds[tip] = ChainCloud(
            tip, _subsample(ChainKinematics(hand.model, chain, grid), points, rng), grid.size, m.voxels
        )
    overlaps = {}
    if thumb is not None:
        overlaps = {t: clouds[thumb].voxels.intersection(c.voxels) for t, c in clouds.items() if t != thumb}
    q = hand.configuration(hand.pose("mid"))
    return DesignScene(None, hand, q, clouds, overlaps, "URDF")


#: Colours of chains that are not the paper hand's (cycled).
PALETTE: tuple[tuple[float, float, float], ...] = (
    *tuple(CHAIN_COLORS.values()),
    (0.0, 0.7, 0.7),
    (0.6, 0.4, 0.1),
    (0.9, 0.4, 0.7),
)


def chain_color(name: str, position: int) -> tuple[float, float, float]:
    """The colour of a chain: the paper hand's by name, else the palette by position."""
    return CHAIN_COLORS.get(name, PALETTE[position % len(PALETTE)])


def voxel_mesh(voxels: VoxelSet):  # type: ignore[no-untyped-def]
    """A trimesh of one box per voxel (empty mesh for an empty set)."""
    import trimesh

    if voxels.count == 0:
        return trimesh.Trimesh()
    return trimesh.voxel.ops.multibox(voxels.centers(), pitch=voxels.voxel_size * 0.96)


def draw(vis, scene: DesignScene, *, prefix: str = "", point_size: float = 0.008) -> list[str]:  # type: ignore[no-untyped-def]
    """Draw ``scene`` into a meshcat visualizer under ``prefix``; return one summary line per node."""
    import meshcat.geometry as g
    import meshcat.transformations as tf
    import pinocchio as pin
    from pinocchio.visualize import MeshcatVisualizer

    root = prefix.rstrip("/")
    lines = []
    try:
        visual = pin.buildGeomFromUrdfString(scene.hand.model, scene.hand.urdf, pin.GeometryType.VISUAL)
        collision = pin.buildGeomFromUrdfString(scene.hand.model, scene.hand.urdf, pin.GeometryType.COLLISION)
        viz = MeshcatVisualizer(scene.hand.model, collision, visual)
        with contextlib.redirect_stdout(io.StringIO()):  # pinocchio prints the viewer URL
            viz.initViewer(viewer=vis)
        viz.loadViewerModel(rootNodeName=f"{prefix}hand")
        viz.display(scene.q)
        lines.append(f"{prefix}hand: {scene.label or 'design'}")
    except Exception as exc:  # e.g. a user's URDF whose meshes cannot be found
        lines.append(f"{prefix}hand: not drawn ({str(exc).splitlines()[0] if str(exc) else type(exc).__name__})")
    for position, (chain, cloud) in enumerate(scene.clouds.items()):
        color = np.tile(np.array(chain_color(chain, position), dtype=np.float32), (len(cloud.points), 1))
        vis[f"{prefix}workspace/{chain}"].set_object(
            g.PointCloud(position=cloud.points.T.astype(np.float32), color=color.T, size=point_size)
        )
        lines.append(
            f"{prefix}workspace/{chain}: {len(cloud.points):,} of {cloud.total:,} fingertip positions "
            f"({cloud.voxels.count:,} voxels, volume {cloud.voxels.volume:.4f})"
        )
    positions = {name: k for k, name in enumerate(scene.clouds)}
    for finger, vox in scene.overlaps.items():
        mesh = voxel_mesh(vox)
        if len(mesh.faces):
            r, gr, b = chain_color(finger, positions.get(finger, 0))
            hexcolor = int(r * 255) << 16 | int(gr * 255) << 8 | int(b * 255)
            vis[f"{prefix}overlap/{finger}"].set_object(
                g.TriangularMeshGeometry(mesh.vertices, mesh.faces),
                g.MeshLambertMaterial(color=hexcolor, opacity=0.3, transparent=True),
            )
        lines.append(f"{prefix}overlap/{finger}: {vox.count:,} voxels shared with the thumb")
    if root and np.any(scene.offset):
        vis[root].set_transform(tf.translation_matrix(scene.offset))
    return lines


def open_viewer(zmq_url: str):  # type: ignore[no-untyped-def]
    """A meshcat Visualizer connected to a running server."""
    import meshcat

    with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints the URL on connecting
        vis = meshcat.Visualizer(zmq_url=zmq_url)
    vis.delete()
    return vis


def set_camera(vis, target: Sequence[float] = (0.55, 0.0, 0.3), eye: Sequence[float] = (0.9, 1.1, 0.8)) -> None:  # type: ignore[no-untyped-def]
    """Aim the default camera at ``target`` from ``eye`` (offset from the target, hand frame), on a white page."""
    import meshcat.transformations as tf

    vis["/Cameras/default"].set_transform(tf.translation_matrix(list(target)))
    # The camera object lives in a y-up frame: hand-frame (x, y, z) is (x, z, -y) there.
    vis["/Cameras/default/rotated/<object>"].set_property("position", [eye[0], eye[2], -eye[1]])
    vis["/Grid"].set_property("visible", False)
    vis["/Background"].set_property("top_color", [1.0, 1.0, 1.0])
    vis["/Background"].set_property("bottom_color", [0.93, 0.94, 0.96])
