"""What the viewer shows of a hand, as data: :func:`build_scene` for every hand, the paper's included.

Drawing is :mod:`hand_design.viz.draw`, its key :mod:`hand_design.viz.legend`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..chain import Chain
from ..collisions import chain_collisions, collision_free
from ..engines import default_engine
from ..engines.compiled import collision_keep
from ..exceptions import InvalidParameterError
from ..hand_metrics import ChainEvaluation, evaluate_chains
from ..hand_parameters import HandParameters
from ..kinematics import ChainKinematics
from ..model import HandModel
from ..orientation import opposable, opposing_masks
from ..sampling import Sampling
from ..sources.meshes import resolve_mesh_paths
from ..spec import HandSpec
from ..voxels import VoxelSet
from .pose import LIMIT_POSES, joint_pose, parse_joint_values

#: Named poses of the paper hand, degrees per chain (thumb q1..q5, fingers q2..q5).
POSES_DEG: dict[str, dict[str, tuple[float, ...]]] = {
    "zero": {"thumb": (0, 0, 0, 0, 0), "finger": (0, 0, 0, 0)},
    "open": {"thumb": (30, -30, 0, -10, -10), "finger": (0, -90, 0, 0)},
    "grasp": {"thumb": (60, -60, 20, -40, -30), "finger": (0, -40, -50, -40)},
}


def pose(name: str, hand: HandModel) -> dict[str, np.ndarray]:
    """Joint values [rad] of a named pose (:data:`POSES_DEG`, or :data:`LIMIT_POSES`) for every chain of ``hand``."""
    if name not in POSES_DEG and name not in LIMIT_POSES:
        raise InvalidParameterError(f"pose {name!r} is not one of {list(dict.fromkeys([*POSES_DEG, *LIMIT_POSES]))}")
    if name not in POSES_DEG:
        full = joint_pose(hand.model, name)
        return {chain: full[list(hand.chain(chain).idx_q)] for chain in hand.chains}
    degrees = POSES_DEG[name]
    return {c: np.radians(np.array(degrees["thumb" if c == "thumb" else "finger"], dtype=float)) for c in hand.chains}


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
    """A subsample (``points``, (N, 3) in the hand frame) of the ``total`` fingertip positions of one chain.

    ``colliding``: a subsample of the positions of its colliding configurations (drawn apart), ``n_colliding`` of
    them in all (0: collisions not tested, or none found).
    """

    chain: str
    points: np.ndarray
    total: int
    voxels: VoxelSet
    colliding: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    n_colliding: int = 0


@dataclass(frozen=True)
class DesignScene:
    """Everything drawn for one hand (see :func:`build_scene`; ``visual_urdf`` None: ``hand.urdf``'s text)."""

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
    thumb: str | None = None
    base: np.ndarray = field(default_factory=lambda: np.eye(4))  # world -> the chains' base frame at ``q``
    base_joint: int = 0  # the joint that moves the base frame: the camera frames what it moves
    _cache: dict = field(default_factory=dict, repr=False, compare=False)


def opposable_voxels(thumb: VoxelSet, finger: VoxelSet, theta: float) -> VoxelSet | None:
    """The voxels of ``thumb ∩ finger`` where a thumb bin opposes a finger bin within ``theta`` (None: no bins)."""
    if thumb.orientations is None or finger.orientations is None or thumb.bins != finger.bins:
        return None
    keys, i, j = np.intersect1d(thumb.keys, finger.keys, assume_unique=True, return_indices=True)
    if not len(keys):
        return VoxelSet(keys, thumb.voxel_size)
    keep = opposable(thumb.orientations[i], finger.orientations[j], opposing_masks(thumb.bins, float(theta)))
    return VoxelSet(keys[keep], thumb.voxel_size)


def _subsample(
    kin: ChainKinematics, count: int, rng: np.random.Generator, free: np.ndarray | None = None
) -> np.ndarray:
    """About ``count`` tip positions drawn uniformly from the grid of ``kin`` (at least one; inside its bands, and
    where ``free`` is nonzero: flat in C order, or (outer placements, inner points) as the compiled engine's).
    """  # noqa: D205
    keep = kin.chain.keep(kin.grid.values)
    if free is not None and free.ndim == 1:
        keep = free if keep is None else keep & free
    if keep is not None:
        kept = np.flatnonzero(keep)
        return kin.forward(kin.grid.unravel(rng.choice(kept, size=min(count, len(kept)), replace=False)))[0]
    total = kin.grid.size if free is None else max(1, int(np.count_nonzero(free)))
    fraction = min(1.0, count / total)
    parts = []
    first = None
    chunks = kin.iter_positions()
    if free is not None:
        chunks = (c[m] for c, m in zip(chunks, kin.chunk_masks(free)))
    for chunk in chunks:
        first = chunk[:1] if first is None else first
        share = fraction * len(chunk)
        k = min(len(chunk), int(share) + int(rng.random() < share - int(share)))
        if k:
            parts.append(chunk[rng.choice(len(chunk), size=k, replace=False)])
    if not parts:  # a tiny count on a large grid: one point still shows the workspace's place
        return np.asarray(first).reshape(-1, 3)[:1]
    return np.concatenate(parts)


def build_scene(
    hand: HandModel,
    chains: Mapping[str, Chain],
    evaluation: ChainEvaluation,
    *,
    thumb: str | None,
    fingers: Sequence[str],
    q: np.ndarray,
    opposition: float,
    points: int = 20_000,
    seed: int = 0,
    label: str = "",
    offset: Sequence[float] = (0.0, 0.0, 0.0),
    visual_urdf: str | None = None,
    package_dirs: Sequence[str] = (),
    missing_meshes: Sequence[str] = (),
    collisions: str = "none",
    engine: str | None = None,
    colliding: bool = True,
) -> DesignScene:
    """The scene of any evaluated hand: a cloud per chain, each finger's overlap and opposable voxels.

    ``collisions``: the clouds show only the configurations free of them, as ``engine`` tests them (the compiled
    engine's stand-ins, or coal); ``colliding``: a second cloud per chain subsamples the colliding ones.

    ``chains`` are every chain shown, the thumb's included, in order, and ``evaluation`` their voxels and grids (each
    cloud subsamples ``points`` of its grid); ``fingers`` are the chains whose overlaps with the ``thumb`` (None: no
    overlaps) are shown, ``opposition`` the tolerance theta [rad] of their opposable voxels. ``visual_urdf``
    (``hand.urdf`` when None), ``package_dirs`` and ``missing_meshes`` are the drawn geometry's. Raises
    InvalidParameterError (``points`` < 1, or a thumb or finger that is no chain).
    """
    if points < 1:
        raise InvalidParameterError(f"points {points!r} must be >= 1")
    for name in [*([thumb] if thumb is not None else []), *fingers]:
        if name not in chains:
            raise InvalidParameterError(f"chain {name!r} is not one of the scene's chains {list(chains)}")
    voxels = {name: evaluation.metrics[name].voxels for name in chains}
    grids = evaluation.grids
    clouds = {}
    for name, c in chains.items():  # each chain's subsample from the same seed: it does not depend on the others
        kin = ChainKinematics(hand.model, c, grids[name])
        free = _free(hand, kin, collisions, engine)
        cloud = _subsample(kin, points, np.random.default_rng(seed), free)
        hit, n_hit = np.zeros((0, 3)), 0
        if free is not None and (n_hit := free.size - int(np.count_nonzero(free))) and colliding:
            hit = _subsample(kin, points, np.random.default_rng(seed), (free == 0).astype(free.dtype))
        clouds[name] = ChainCloud(name, cloud, grids[name].size, voxels[name], hit, n_hit)
    overlaps: dict[str, VoxelSet] = {}
    opp: dict[str, VoxelSet] = {}
    if thumb is not None:
        tv = voxels[thumb]
        overlaps = {f: tv.intersection(voxels[f]) for f in fingers if f != thumb}
        found = {f: opposable_voxels(tv, voxels[f], opposition) for f in overlaps}
        if all(v is not None for v in found.values()):  # every finger carries orientation bins
            opp = {f: v for f, v in found.items() if v is not None}
    return DesignScene(
        hand,
        np.asarray(q, dtype=float),
        clouds,
        overlaps,
        label,
        np.asarray(offset, dtype=float),
        visual_urdf=visual_urdf,
        package_dirs=tuple(package_dirs),
        missing_meshes=tuple(missing_meshes),
        opposable=opp,
        opposition=opposition if opp else None,
        thumb=thumb,
        base=_base_inverse(hand, next(iter(chains.values())), q),
        base_joint=int(hand.model.frames[next(iter(chains.values())).base_frame_id].parentJoint),
    )


def _free(hand: HandModel, kin: ChainKinematics, collisions: str, engine: str | None) -> np.ndarray | None:
    """The collision-free configurations of ``kin``'s grid as ``engine`` finds them (None: none tested).

    A chain with tendon bands is tested on its flat grid (coal's test, as the numpy engine's): the compiled engine's
    (outer placements, inner points) mask has no flat order to meet the bands' in.
    """
    tested = None if collisions == "none" else chain_collisions(hand.geometry(), hand.model, kin.chain, collisions)
    if tested is None:
        return None
    band = kin.chain.keep(kin.grid.values)
    if (engine or default_engine()) == "compiled" and band is None:
        return collision_keep(hand.model, kin, tested)  # (outer placements, inner points)
    free = collision_free(hand.model, kin.chain, kin.grid, tested)  # flat, C order (Pinocchio and coal)
    return free if band is None else free | ~band  # outside the bands: never drawn, so never colliding


def _base_inverse(hand: HandModel, chain: Chain, q: np.ndarray) -> np.ndarray:
    """The 4 x 4 transform from the world to ``chain``'s base frame at ``q``: the clouds are in the base frame."""
    import pinocchio as pin

    data = hand.model.createData()
    pin.framesForwardKinematics(hand.model, data, np.asarray(q, dtype=float))
    return np.asarray(data.oMf[chain.base_frame_id].inverse().homogeneous)


def evaluated_scene(
    hand: HandModel, spec: HandSpec, sampling: Sampling, *, q: np.ndarray, **options: object
) -> tuple[DesignScene, ChainEvaluation]:
    """Evaluate ``spec``'s chains on ``hand`` (:func:`~hand_design.hand_metrics.evaluate_chains`); their scene.

    ``options`` are :func:`build_scene`'s keyword arguments from ``points`` on.
    """
    chains = spec.build(hand)
    ev = evaluate_chains(hand, chains, sampling)
    scene = build_scene(
        hand, chains, ev, thumb=spec.thumb, fingers=spec.fingers, q=q, opposition=sampling.opposition,
        collisions=sampling.collisions, engine=sampling.engine, **options,  # type: ignore[arg-type]
    )  # fmt: skip
    return scene, ev


def paper_scene(
    params: HandParameters,
    settings: Sampling | None = None,
    *,
    q: Mapping[str, np.ndarray] | None = None,
    pose_name: str = "open",
    points: int = 20_000,
    label: str = "",
    offset: Sequence[float] = (0.0, 0.0, 0.0),
    colliding: bool = True,
) -> DesignScene:
    """The scene of one paper design: the paper hand's spec and sampling through :func:`evaluated_scene`.

    ``settings`` default to the paper's; ``q`` gives joint values [rad] per chain, the others take ``pose_name``;
    ``colliding``: :func:`build_scene`'s.
    """
    hand = HandModel.from_parameters(params)
    full = hand.neutral()  # each chain at its value in ``q``, else in the pose
    for chain, v in {**pose(pose_name, hand), **(q or {})}.items():
        full[list(hand.chain(chain).idx_q)] = v
    scene, _ = evaluated_scene(
        hand, HandSpec.paper(params), settings or Sampling.paper(), q=full, points=points, label=label, offset=offset,
        colliding=colliding,
    )  # fmt: skip
    return scene


def model_scene(
    hand: HandModel,
    spec: HandSpec,
    sampling: Sampling,
    *,
    points: int = 20_000,
    seed: int = 0,
    pose_name: str = "mid",
    joint_values: Mapping[str, float] | None = None,
    joint_items: Sequence[str] = (),
    package_dirs: Sequence[str] = (),
    label: str = "",
    colliding: bool = True,
) -> tuple[DesignScene, ChainEvaluation]:
    """The scene of any hand model (URDF, Xacro, MJCF) and its evaluation, drawn within its joint limits.

    The pose ``pose_name`` (:func:`~hand_design.viz.pose.joint_pose`) is overridden by ``joint_values``
    ({joint: rad or model units}) and ``joint_items`` (``--joint JOINT=VALUE``: degrees or model units).
    Mesh references are resolved against the model's file and ``package_dirs``; missing ones are not drawn.
    ``colliding``: :func:`build_scene`'s.
    """
    values = {**parse_joint_values(joint_items, hand.model), **(joint_values or {})}
    couplings = {j: (c.driver, c.scale, c.offset) for j, c in hand.couplings.items()}
    q = joint_pose(hand.model, pose_name, values, couplings)
    meshes = resolve_mesh_paths(hand.urdf, hand.path, package_dirs) if hand.urdf is not None else None
    return evaluated_scene(
        hand, spec, sampling, q=q, points=points, seed=seed,
        label=label or (hand.path.name if hand.path is not None else "model"),
        visual_urdf=None if meshes is None else meshes.urdf, package_dirs=() if meshes is None else meshes.package_dirs,
        missing_meshes=() if meshes is None else meshes.missing, colliding=colliding,
    )  # fmt: skip
