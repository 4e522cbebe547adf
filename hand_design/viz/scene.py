"""The meshcat scene of one or two hand designs.

Scene tree (each node can be toggled in meshcat's controls)::

    hand                      the hand's visual geometry (meshes of a user's URDF resolved on disk)
    workspace/<chain>         each chain's workspace: by default one point per voxel coloured by the
                              voxel's orientation reachability index (viridis); with ``color_by="chain"``
                              (or without orientation bins) fingertip positions in the chain's colour
    overlap/<finger>          thumb-finger overlap voxels, translucent boxes in the finger's colour
    opposable/<finger>        the overlap voxels where a thumb pad normal opposes a finger pad normal
                              (within the opposition tolerance theta), smaller solid boxes
    compare/...               the same for a second design, offset sideways

meshcat has no colour bar: :func:`legend_html` is an HTML overlay (the colour
scale, the overlap boxes' key and counts) that :func:`with_legend` adds to the
exported static page; :func:`legend_lines` is the same as text.
"""

from __future__ import annotations

import contextlib
import io
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import InvalidParameterError
from ..grid import JointGrid
from ..hand_parameters import HandParameters
from ..kinematics import ChainKinematics
from ..metrics import MetricSettings, evaluate_chain
from ..model import HandModel
from ..orientation import DEFAULT_OPPOSITION, opposable, opposing_masks, reachability
from ..params import CHAIN_NAMES, FINGER_NAMES
from ..voxels import VoxelSet
from .camera import DEFAULT_DIRECTION, CameraPlacement, bounds, camera_placement, hand_points
from .pose import LIMIT_POSES, joint_pose, parse_joint_values

if TYPE_CHECKING:
    import trimesh

    from ..typed import GeometryModel, PinModel, Visualizer

#: RGB colour of each chain's cloud (saturated, easy to tell apart).
CHAIN_COLORS: dict[str, tuple[float, float, float]] = {
    "thumb": (0.90, 0.10, 0.10),
    "index": (0.10, 0.35, 0.95),
    "middle": (0.05, 0.75, 0.15),
    "ring": (1.00, 0.55, 0.00),
    "little": (0.65, 0.15, 0.85),
}
#: Named poses of the paper hand, degrees per chain (thumb q1..q5, fingers q2..q5).
POSES_DEG: dict[str, dict[str, tuple[float, ...]]] = {
    "zero": {"thumb": (0, 0, 0, 0, 0), "finger": (0, 0, 0, 0)},
    "open": {"thumb": (30, -30, 0, -10, -10), "finger": (0, -90, 0, 0)},
    "grasp": {"thumb": (60, -60, 20, -40, -30), "finger": (0, -40, -50, -40)},
}


def pose(name: str, hand: HandModel) -> dict[str, np.ndarray]:
    """Joint values [rad] of a named pose for every chain of ``hand``.

    ``open``, ``grasp`` and ``zero`` are the paper hand's :data:`POSES_DEG`;
    ``mid``, ``lower`` and ``upper`` come from the model's joint limits
    (:func:`~hand_design.viz.pose.joint_pose`).
    """
    if name not in POSES_DEG and name not in LIMIT_POSES:
        raise InvalidParameterError(f"pose {name!r} is not one of {list(dict.fromkeys([*POSES_DEG, *LIMIT_POSES]))}")
    if name not in POSES_DEG:
        full = joint_pose(hand.model, name)
        return {chain: full[list(hand.chain(chain).idx_q)] for chain in hand.chains}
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
            raise InvalidParameterError(
                f"chain values {item!r} must be CHAIN=DEG,DEG,... with CHAIN one of {list(hand.chains)}"
            )
        c = hand.chain(chain)
        try:
            deg = [float(v) for v in values.split(",")]
        except ValueError:
            raise InvalidParameterError(f"chain values {item!r}: joint values must be numbers (degrees)") from None
        if len(deg) != c.dof:
            raise InvalidParameterError(
                f"chain values {item!r} has {len(deg)} values; chain {chain} has {c.dof} joints"
            )
        q = np.radians(deg)
        for name, v, lo, hi in zip(c.joint_names, q, c.lower, c.upper):
            if not (math.isfinite(v) and lo - 1e-9 <= v <= hi + 1e-9):
                raise InvalidParameterError(
                    f"chain values {item!r}: {name} = {math.degrees(v):g} deg is outside "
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
        visual_urdf: URDF text to build the drawn geometry from (the mesh
            references resolved on disk, see :mod:`hand_design.sources.meshes`);
            ``hand.urdf`` when None.
        package_dirs: Pinocchio ``package_dirs`` for that text.
        missing_meshes: Mesh references that were not found (not drawn).
        opposable: ``{finger: voxels of thumb ∩ finger where a thumb bin opposes a finger bin}``
            (see :func:`opposable_voxels`); empty when the voxels carry no orientation bins.
        opposition: The opposition tolerance theta [rad] of ``opposable`` (None without it).

    """

    params: HandParameters | None
    hand: HandModel
    q: np.ndarray
    clouds: Mapping[str, ChainCloud]
    overlaps: Mapping[str, VoxelSet]
    label: str
    offset: np.ndarray = field(default_factory=lambda: np.zeros(3))
    visual_urdf: str | None = None
    package_dirs: tuple[str, ...] = ()
    missing_meshes: tuple[str, ...] = ()
    opposable: Mapping[str, VoxelSet] = field(default_factory=dict)
    opposition: float | None = None
    _cache: dict = field(default_factory=dict, repr=False, compare=False)


def opposable_voxels(thumb: VoxelSet, finger: VoxelSet, theta: float) -> VoxelSet | None:
    """The voxels of ``thumb ∩ finger`` where some thumb bin opposes some finger bin at tolerance ``theta`` [rad].

    None when either set has no orientation masks (or their bins differ).
    """
    if thumb.orientations is None or finger.orientations is None or thumb.bins != finger.bins:
        return None
    keys, i, j = np.intersect1d(thumb.keys, finger.keys, assume_unique=True, return_indices=True)
    if not len(keys):
        return VoxelSet(keys, thumb.voxel_size)
    keep = opposable(thumb.orientations[i], finger.orientations[j], opposing_masks(thumb.bins, float(theta)))
    return VoxelSet(keys[keep], thumb.voxel_size)


def _opposable_of(clouds: Mapping[str, ChainCloud], thumb: str, theta: float) -> dict[str, VoxelSet]:
    """``{chain: opposable voxels with the thumb}`` of every other chain; empty unless every chain has masks."""
    out = {}
    for name, cloud in clouds.items():
        if name != thumb:
            found = opposable_voxels(clouds[thumb].voxels, cloud.voxels, theta)
            if found is None:
                return {}
            out[name] = found
    return out


def _subsample(kin: ChainKinematics, count: int, rng: np.random.Generator) -> np.ndarray:
    """About ``count`` tip positions drawn uniformly from the grid of ``kin`` (at least one).

    Each chunk gives ``fraction x its size`` points, the fraction's remainder
    rounded at random, so that the expected total is ``count`` even when every
    chunk's share is below one point.
    """
    fraction = min(1.0, count / kin.grid.size)
    parts = []
    first = None
    for chunk in kin.iter_positions():
        first = chunk[:1] if first is None else first
        share = fraction * len(chunk)
        k = min(len(chunk), int(share) + int(rng.random() < share - int(share)))
        if k:
            parts.append(chunk[rng.choice(len(chunk), size=k, replace=False)])
    if not parts:  # a tiny count on a large grid: one point still shows the workspace's place
        return np.asarray(first).reshape(-1, 3)[:1]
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
        pose_name: Named pose of the chains not in ``q`` (see :func:`pose`).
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
    opp = _opposable_of(clouds, "thumb", settings.opposition)
    return DesignScene(
        params,
        hand,
        full,
        clouds,
        overlaps,
        label,
        np.asarray(offset, dtype=float),
        opposable=opp,
        opposition=settings.opposition if opp else None,
    )


def build_urdf_scene(
    urdf: str | os.PathLike[str] | HandModel,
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
    pose_name: str = "mid",
    joint_values: Mapping[str, float] | None = None,
    joint_items: Sequence[str] = (),
    urdf_path: str | os.PathLike[str] | None = None,
    package_dirs: Sequence[str] = (),
    opposition: float = DEFAULT_OPPOSITION,
) -> DesignScene:
    """The scene of a user's hand model: one cloud per tip, and the thumb's overlaps.

    The hand is drawn in ``pose_name`` (``mid``, ``zero``, ``lower`` or ``upper``,
    always inside the joint limits, mimic joints following their drivers), with
    ``joint_values`` ({joint: rad, or URDF units for prismatic joints}) and
    ``joint_items`` (``JOINT=VALUE`` strings as given to ``--joint``: degrees, or
    URDF units for prismatic joints) overriding it. The tips are given no pad normal,
    so their voxels carry no orientation bins (``opposition`` [rad] would apply to them).
    Its mesh references are resolved against ``urdf_path`` (the file itself when
    ``urdf`` is a path) and ``package_dirs``; meshes that are not found are logged
    and left out of the drawing.
    """
    from ..grid import JointGrid
    from ..metrics import evaluate_chain
    from ..sources.meshes import resolve_mesh_paths
    from ..sources.urdf import read_urdf

    if isinstance(urdf, HandModel):
        hand = urdf
    elif isinstance(urdf, str):
        hand = HandModel.from_urdf(urdf)
    else:
        urdf_path = urdf if urdf_path is None else urdf_path
        hand = HandModel.from_urdf(read_urdf(Path(urdf)))
    names = list(dict.fromkeys([*tips, *([thumb] if thumb else [])]))
    values = {**parse_joint_values(joint_items, hand.model), **(joint_values or {})}
    couplings = {j: (c.driver, c.scale, c.offset) for j, c in hand.couplings.items()}
    q = joint_pose(hand.model, pose_name, values, couplings)
    settings = MetricSettings(thumb_step=step, finger_step=step, voxel_size=voxel_size, opposition=opposition)
    rng = np.random.default_rng(seed)
    clouds = {}
    for tip in names:
        chain = hand.add_chain(tip, tip, ranges=ranges)
        grid = JointGrid.for_chain(chain, step, linear_step=linear_step, fit_step=fit_step)
        m = evaluate_chain(hand, chain, settings, grid=grid, step=step)
        clouds[tip] = ChainCloud(
            tip, _subsample(ChainKinematics(hand.model, chain, grid), points, rng), grid.size, m.voxels
        )
    overlaps: dict[str, VoxelSet] = {}
    opp: dict[str, VoxelSet] = {}
    if thumb is not None:
        overlaps = {t: clouds[thumb].voxels.intersection(c.voxels) for t, c in clouds.items() if t != thumb}
        opp = _opposable_of(clouds, thumb, settings.opposition)
    meshes = resolve_mesh_paths(hand.urdf or "", urdf_path, package_dirs)
    label = Path(urdf_path).name if urdf_path is not None else "URDF"
    return DesignScene(
        None,
        hand,
        q,
        clouds,
        overlaps,
        label,
        visual_urdf=meshes.urdf,
        package_dirs=meshes.package_dirs,
        missing_meshes=meshes.missing,
        opposable=opp,
        opposition=settings.opposition if opp else None,
    )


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


def voxel_mesh(voxels: VoxelSet, fraction: float = 0.96) -> trimesh.Trimesh:
    """A trimesh of one box per voxel, ``fraction`` of the voxel edge wide (empty mesh for an empty set)."""
    import trimesh

    if voxels.count == 0:
        return trimesh.Trimesh()
    return trimesh.voxel.ops.multibox(voxels.centers(), pitch=voxels.voxel_size * fraction)


def scene_geometry(scene: DesignScene) -> tuple[GeometryModel | None, str | None]:
    """The visual ``pin.GeometryModel`` of the scene's hand (built once), or the error that prevents it.

    Returns:
        ``(geometry, None)``, or ``(None, message)`` when Pinocchio cannot build it.

    """
    if "visual" not in scene._cache:
        import pinocchio as pin

        text = scene.hand.urdf if scene.visual_urdf is None else scene.visual_urdf
        try:
            geometry = pin.buildGeomFromUrdfString(
                scene.hand.model, text, pin.GeometryType.VISUAL, package_dirs=list(scene.package_dirs)
            )
            scene._cache["visual"] = (geometry, None)
        except Exception as exc:  # e.g. a mesh file that exists but cannot be read
            scene._cache["visual"] = (
                None,
                str(exc).strip().splitlines()[-1] if str(exc).strip() else type(exc).__name__,
            )
    return scene._cache["visual"]


def draw_model(vis: Visualizer, model: PinModel, visual: GeometryModel, q: np.ndarray, node: str = "hand") -> None:
    """Draw a Pinocchio model's visual geometry at ``q`` under ``node`` (any source: URDF, MJCF)."""
    from pinocchio.visualize import MeshcatVisualizer

    viz = MeshcatVisualizer(model, None, visual)
    with contextlib.redirect_stdout(io.StringIO()):  # pinocchio prints the viewer URL
        viz.initViewer(viewer=vis)
    viz.loadViewerModel(rootNodeName=node)
    viz.display(q)


#: Size of a cloud's points relative to the diagonal of everything drawn of its scene (0.008 for the paper hand).
POINT_SIZE_FRACTION = 1 / 250
#: How :func:`draw` colours a workspace: by the orientation reachability index of its voxels, or by chain.
COLOR_MODES = ("reachability", "chain")
#: The (perceptually uniform) colour map of the reachability index.
COLORMAP = "viridis"
#: Side of a workspace voxel's point (reachability colours) relative to the voxel edge.
VOXEL_POINT_FRACTION = 0.45
#: Edge of an overlap box, and of an opposable box, relative to the voxel edge.
OVERLAP_BOX_FRACTION = 0.96
OPPOSABLE_BOX_FRACTION = 0.6


def check_color_mode(mode: str) -> str:
    """``mode`` if one of :data:`COLOR_MODES`, else an :class:`InvalidParameterError`."""
    if mode not in COLOR_MODES:
        raise InvalidParameterError(f"colour mode {mode!r} is not one of {list(COLOR_MODES)}", name="color_by")
    return mode


@dataclass(frozen=True)
class ColorScale:
    """The colour scale of the reachability index: :data:`COLORMAP` from ``lo`` (bottom) to ``hi`` (top).

    Attributes:
        lo: Index at the bottom colour: one bin, ``1 / bins`` (every workspace voxel reaches at least one).
        hi: Index at the top colour: the largest index of the voxels shown (``lo`` when they all reach one bin).
        bins: Orientation bins K of the voxels.

    """

    lo: float
    hi: float
    bins: int

    def fraction(self, index: ArrayLike) -> np.ndarray:
        """Position (N,) in [0, 1] of each index on the scale (0 everywhere when ``hi == lo``)."""
        x = np.asarray(index, dtype=np.float64)
        if self.hi <= self.lo:
            return np.zeros_like(x)
        return np.clip((x - self.lo) / (self.hi - self.lo), 0.0, 1.0)

    def colors(self, index: ArrayLike) -> np.ndarray:
        """RGB colours (N, 3) float32 in [0, 1] of the indices."""
        import matplotlib

        return np.asarray(matplotlib.colormaps[COLORMAP](self.fraction(index))[..., :3], dtype=np.float32)


def color_scale(scenes: Sequence[DesignScene]) -> ColorScale | None:
    """The one colour scale of every workspace drawn of ``scenes`` (None when no voxel set has orientation bins)."""
    found = [
        (float(reachability(v.orientations, v.bins).max()), v.bins)
        for sc in scenes
        for v in (c.voxels for c in sc.clouds.values())
        if v.orientations is not None and v.count
    ]
    if not found:
        return None
    bins = max(k for _, k in found)
    lo = 1.0 / bins
    return ColorScale(lo, max(lo, *(hi for hi, _ in found)), bins)


def _hex(rgb: Sequence[float]) -> int:
    return int(rgb[0] * 255) << 16 | int(rgb[1] * 255) << 8 | int(rgb[2] * 255)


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

    ``point_size`` is the side of a cloud's points in the scene's units;
    :data:`POINT_SIZE_FRACTION` of the scene's diagonal when None. With
    ``color_by="reachability"`` a workspace with orientation bins is drawn as one
    point per voxel (at its centre, :data:`VOXEL_POINT_FRACTION` of a voxel wide)
    coloured on ``scale`` (:func:`color_scale` of this scene when None); a
    workspace without bins, or with ``color_by="chain"``, as its fingertip
    positions in the chain's colour.
    """
    import meshcat.geometry as g
    import meshcat.transformations as tf

    check_color_mode(color_by)
    root = prefix.rstrip("/")
    lines = []
    if point_size is None:
        lo, hi = scene_bounds([scene])
        point_size = float(np.linalg.norm(hi - lo)) * POINT_SIZE_FRACTION or 0.008
    if color_by == "reachability" and scale is None:
        scale = color_scale([scene])
    visual, error = scene_geometry(scene)
    if visual is None:
        lines.append(f"{prefix}hand: not drawn ({error})")
    else:
        draw_model(vis, scene.hand.model, visual, scene.q, f"{prefix}hand")
        meshes = sum(1 for o in visual.geometryObjects if o.meshPath and o.meshPath.upper() not in _PRIMITIVES)
        text = f"{prefix}hand: {scene.label or 'design'} ({visual.ngeoms} visual geometries, {meshes} from mesh files)"
        if scene.missing_meshes:
            text += f"; {len(scene.missing_meshes)} mesh files not found, not drawn"
        lines.append(text)
    for position, (chain, cloud) in enumerate(scene.clouds.items()):
        vox = cloud.voxels
        if color_by == "reachability" and scale is not None and vox.orientations is not None and vox.count:
            index = reachability(vox.orientations, vox.bins)
            vis[f"{prefix}workspace/{chain}"].set_object(
                g.PointCloud(
                    position=vox.centers().T.astype(np.float32),
                    color=scale.colors(index).T,
                    size=vox.voxel_size * VOXEL_POINT_FRACTION,
                )
            )
            lines.append(
                f"{prefix}workspace/{chain}: {vox.count:,} voxels coloured by orientation reachability "
                f"(mean {index.mean():.3f}, max {index.max():.3f} of {vox.bins} bins; volume {vox.volume:.4f})"
            )
            continue
        color = np.tile(np.array(chain_color(chain, position), dtype=np.float32), (len(cloud.points), 1))
        vis[f"{prefix}workspace/{chain}"].set_object(
            g.PointCloud(position=cloud.points.T.astype(np.float32), color=color.T, size=point_size)
        )
        lines.append(
            f"{prefix}workspace/{chain}: {len(cloud.points):,} of {cloud.total:,} fingertip positions "
            f"({vox.count:,} voxels, volume {vox.volume:.4f})"
            + ("; no orientation bins, coloured by chain" if color_by == "reachability" else "")
        )
    positions = {name: k for k, name in enumerate(scene.clouds)}
    for finger, vox in scene.overlaps.items():
        mesh = voxel_mesh(vox, OVERLAP_BOX_FRACTION)
        hexcolor = _hex(chain_color(finger, positions.get(finger, 0)))
        if len(mesh.faces):
            vis[f"{prefix}overlap/{finger}"].set_object(
                g.TriangularMeshGeometry(mesh.vertices, mesh.faces),
                g.MeshLambertMaterial(color=hexcolor, opacity=0.3, transparent=True),
            )
        lines.append(f"{prefix}overlap/{finger}: {vox.count:,} voxels shared with the thumb")
        opp = scene.opposable.get(finger)
        if opp is None:
            continue
        mesh = voxel_mesh(opp, OPPOSABLE_BOX_FRACTION)
        if len(mesh.faces):
            vis[f"{prefix}opposable/{finger}"].set_object(
                g.TriangularMeshGeometry(mesh.vertices, mesh.faces), g.MeshLambertMaterial(color=hexcolor)
            )
        theta = math.degrees(scene.opposition or 0.0)
        lines.append(
            f"{prefix}opposable/{finger}: {opp.count:,} of {vox.count:,} shared voxels where the thumb's and the "
            f"finger's pads can oppose (within {theta:g} deg)"
        )
    if root and np.any(scene.offset):
        vis[root].set_transform(tf.translation_matrix(scene.offset))
    return lines


def legend_lines(scenes: Sequence[DesignScene], color_by: str, scale: ColorScale | None) -> list[str]:
    """The key of the drawing as text (for the console: the served page has no overlay)."""
    if color_by == "reachability" and scale is not None:
        top = round(scale.hi * scale.bins)
        out = [
            f"colours: orientation reachability index of each workspace voxel (fraction of the {scale.bins} "
            f"pad-normal bins reached), {COLORMAP} from {scale.lo:.3f} (1 bin) to {scale.hi:.3f} ({top} bins)"
        ]
    else:
        out = ["colours: each chain's workspace in its colour"]
        if color_by == "reachability":
            out[0] += " (no voxel set has orientation bins)"
    if any(sc.overlaps for sc in scenes):
        out.append(
            "overlap/<finger>: translucent boxes of thumb ∩ finger"
            + (
                "; opposable/<finger>: the smaller solid boxes inside them, where pads can oppose"
                if any(sc.opposable for sc in scenes)
                else "; no opposable overlap (the voxels carry no orientation bins)"
            )
        )
    return out


def _css(rgb: Sequence[float], alpha: float = 1.0) -> str:
    r, g_, b = (round(255 * c) for c in rgb[:3])
    return f"rgba({r},{g_},{b},{alpha:g})"


def legend_html(scenes: Sequence[DesignScene], color_by: str, scale: ColorScale | None) -> str:
    """An HTML overlay with the key of the drawing: the colour bar of the index, or the chain colours; the boxes.

    A ``<div id="hand-design-legend">`` fixed at the page's upper left (meshcat's controls are at the right), above the
    viewer and transparent to the mouse.
    """
    from html import escape

    parts = [
        '<div id="hand-design-legend" style="position:fixed;left:12px;top:12px;z-index:1000;'
        "pointer-events:none;background:rgba(255,255,255,0.92);border:1px solid #bbb;border-radius:6px;"
        'padding:8px 10px;font:13px/1.35 sans-serif;color:#222;max-width:400px">'
    ]
    if color_by == "reachability" and scale is not None:
        stops = ", ".join(
            f"{_css(c)} {100 * k / 10:g}%" for k, c in enumerate(ColorScale(0.0, 1.0, 1).colors(np.linspace(0, 1, 11)))
        )
        top = round(scale.hi * scale.bins)
        mid = (scale.lo + scale.hi) / 2
        parts += [
            "<div style='font-weight:bold'>Orientation reachability index</div>",
            f"<div style='font-size:12px'>fraction of the {scale.bins} pad-normal bins reached in each workspace "
            f"voxel (workspace/&lt;chain&gt;, one square per voxel)</div>",
            f"<div id='hand-design-colorbar' style='height:16px;margin:6px 0 2px;border:1px solid #888;"
            f"background:linear-gradient(to right, {stops})'></div>",
            "<div style='display:flex;justify-content:space-between;font-size:12px'>"
            f"<span>{scale.lo:.3f} (1 bin)</span><span>{mid:.3f}</span>"
            f"<span>{scale.hi:.3f} ({top} bin{'s' if top != 1 else ''})</span></div>",
        ]
    else:
        items = []
        for sc in scenes[:1]:
            for k, chain in enumerate(sc.clouds):
                items.append(
                    f"<span style='white-space:nowrap;margin-right:10px'><span style='display:inline-block;"
                    f"width:11px;height:11px;background:{_css(chain_color(chain, k))};margin-right:4px'></span>"
                    f"{escape(chain)}</span>"
                )
        parts += [
            "<div style='font-weight:bold'>Workspaces (fingertip positions)</div>",
            f"<div>{''.join(items)}</div>",
        ]
        if color_by == "reachability":
            parts.append("<div style='font-size:12px'>no orientation bins: coloured by chain</div>")
    shown = [(n, sc) for n, sc in enumerate(scenes) if sc.overlaps]
    if shown:
        with_opp = [sc for _, sc in shown if sc.opposable]
        theta = "" if not with_opp else f" within {math.degrees(with_opp[0].opposition or 0.0):g}°"
        counts = " (shared / opposable voxels)" if with_opp else " (shared voxels)"
        parts.append(f"<div style='font-weight:bold;margin-top:8px'>Thumb–finger overlap{counts}</div>")
        parts.append(
            "<div style='font-size:12px'>translucent box: shared with the thumb (overlap/&lt;finger&gt;)"
            + (f"; solid box: pads can oppose{theta} (opposable/&lt;finger&gt;)" if with_opp else "")
            + "</div>"
        )
    for n, sc in shown:
        positions = {name: k for k, name in enumerate(sc.clouds)}
        if len(scenes) > 1:
            where = "compare/" if n else ""
            parts.append(f"<div style='font-size:12px;margin-top:4px'>{where}{escape(sc.label)}</div>")
        items = []
        for finger, vox in sc.overlaps.items():
            rgb = chain_color(finger, positions.get(finger, 0))
            opp = sc.opposable.get(finger)
            swatch = (
                f"<span style='display:inline-block;width:14px;height:14px;background:{_css(rgb, 0.3)};"
                f"border:1px solid {_css(rgb)};vertical-align:middle;margin-right:4px;position:relative'>"
                + (
                    f"<span style='position:absolute;left:3px;top:3px;width:8px;height:8px;background:{_css(rgb)}'>"
                    "</span>"
                    if opp is not None
                    else ""
                )
                + "</span>"
            )
            text = f"{escape(finger)}: {vox.count:,}" + (f" / {opp.count:,}" if opp is not None else "")
            items.append(f"<div class='hand-design-overlap' style='white-space:nowrap'>{swatch}{text}</div>")
        parts.append(
            "<div style='display:grid;grid-template-columns:repeat(2, max-content);column-gap:18px'>"
            + "".join(items)
            + "</div>"
        )
    groups = ["hand", "workspace"]
    groups += ["overlap"] if any(sc.overlaps for sc in scenes) else []
    groups += ["opposable"] if any(sc.opposable for sc in scenes) else []
    groups += ["compare"] if len(scenes) > 1 else []
    parts.append(
        "<div style='font-size:11px;color:#666;margin-top:6px'>Open Controls → Scene toggles "
        f"{', '.join(groups[:-1])} and {groups[-1]}</div></div>"
    )
    return "".join(parts)


def with_legend(page: str, legend: str) -> str:
    """``page`` (meshcat's static HTML) with ``legend`` added at the end of its body."""
    at = page.rfind("</body>")
    return page + legend if at < 0 else page[:at] + legend + page[at:]


#: ``meshPath`` of Pinocchio's primitive geometries.
_PRIMITIVES = {"BOX", "SPHERE", "CYLINDER", "CAPSULE", "CONE", "ELLIPSOID", "PLANE", "HALFSPACE", "CONVEX", ""}


def scene_points(scenes: Sequence[DesignScene], *, workspace_voxels: bool = False) -> np.ndarray:
    """(N, 3) points of everything drawn in the viewer, each scene moved by its offset.

    The hand's frame origins and geometry at its configuration
    (:func:`~hand_design.viz.camera.hand_points`), its clouds, and the corners of
    its overlap voxels; with ``workspace_voxels`` (the workspaces drawn as voxels),
    the corners of every workspace voxel too.
    """
    parts = []
    for sc in scenes:
        visual, _ = scene_geometry(sc)
        parts.append(hand_points(sc.hand.model, visual, sc.q) + sc.offset)
        parts += [c.points + sc.offset for c in sc.clouds.values()]
        boxes = [*sc.overlaps.values(), *((c.voxels for c in sc.clouds.values()) if workspace_voxels else ())]
        for vox in boxes:
            if vox.count:
                centers = vox.centers()
                parts += [centers - vox.voxel_size / 2 + sc.offset, centers + vox.voxel_size / 2 + sc.offset]
    return np.concatenate(parts)


def scene_bounds(scenes: Sequence[DesignScene], *, workspace_voxels: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """``(lo, hi)``: the box of :func:`scene_points`."""
    return bounds(scene_points(scenes, workspace_voxels=workspace_voxels))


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

    meshcat 0.3.2 has no command for the camera's target: its orbit controls
    always look at (and turn about) the world origin, whatever the transform of
    ``/Cameras/default``. So the drawn content (``/meshcat``) and the axes are
    moved by ``-target`` instead, and the camera sits at ``eye`` from the origin.
    ``near`` and ``far`` set the clipping distances (meshcat's defaults, 0.01 and
    100, clip a small hand seen from close by).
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
    if near is not None:
        cam.set_property("near", float(near))
    if far is not None:
        cam.set_property("far", float(far))
    vis["/Grid"].set_property("visible", False)
    vis["/Background"].set_property("top_color", [1.0, 1.0, 1.0])
    vis["/Background"].set_property("bottom_color", [0.93, 0.94, 0.96])
