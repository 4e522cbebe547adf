"""The reference engine: Pinocchio called configuration by configuration.

The literal cross-check of the compiled and numpy engines (``framesForwardKinematics`` and
``computeFrameJacobian`` per configuration); it measures ``W`` on the full grid. A chain with bands counts only
the configurations inside them; the other engines evaluate such a chain here, batched (``fast``).
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator

import numpy as np

from ..budget import check_bytes
from ..chain import Chain, set_joint_value
from ..collisions import ChainCollisions, collision_free
from ..exceptions import ModelError
from ..grid import JointGrid
from ..kinematics import ChainKinematics, manipulability, numerical_rank
from ..typed import PinModel
from ..voxels import VoxelSet, masks_by_key, pack, voxel_indices
from .base import EngineGrids, EngineOptions, EngineResult

#: Configurations per block handed to numpy.
BLOCK = 2**15


def iter_kinematics(
    model: PinModel, chain: Chain, grid: JointGrid, *, limit: int | None = None, normals: bool = False
) -> Iterator[tuple[np.ndarray, ...]]:
    """Yield ``(positions (B, 3), jacobians (B, 3, m)[, pad normals (B, 3)])`` blocks over the grid in C order.

    All in the chain's base frame, Jacobians with respect to the sampled joints. ``limit``: stop after this many
    configurations; ``normals``: also yield the pad normals (the chain must have one).
    """
    import pinocchio as pin

    data = model.createData()
    q = pin.neutral(model)
    jms = [model.joints[p.joint_id] for p in chain.path]
    m = chain.dof
    # Jacobian columns of the path -> columns of the sampled joints. A native mimic's motion is
    # already in its driver's column (same idx_v), so only the drivers' own columns are read then.
    if any(p.native for p in chain.path):
        cols = list(chain.idx_v)
        mix = np.eye(m)
    else:
        moving = [p for p in chain.path if not p.held]
        cols = [int(model.joints[p.joint_id].idx_v) for p in moving]
        mix = np.zeros((len(moving), m))
        for i, p in enumerate(moving):
            mix[i, p.axis] = p.scale
    fid = chain.tip_frame_id
    offset = np.asarray(chain.tip_offset)
    has_offset = bool(np.any(offset != 0.0))
    total = grid.size if limit is None else min(limit, grid.size)
    configs = itertools.islice(itertools.product(*grid.values), total)
    for p, jm in zip(chain.path, jms):  # held joints once
        if p.held:
            set_joint_value(jm, q, float(p.model_values(np.array([p.value]))[0]))
    pad = None
    if normals:
        if chain.pad_normal_tip is None:
            raise ModelError(f"chain {chain.name!r} has no pad normal: its orientation bins cannot be collected")
        pad = np.asarray(chain.pad_normal_tip, dtype=np.float64)
    done = 0
    while done < total:
        b = min(BLOCK, total - done)
        pos = np.empty((b, 3))
        jac = np.empty((b, 3, m))
        nrm = np.empty((b, 3))
        for r, values in enumerate(itertools.islice(configs, b)):
            for p, jm in zip(chain.path, jms):
                if not p.held:
                    set_joint_value(jm, q, float(p.model_values(np.array([values[p.axis]]))[0]))
            pin.framesForwardKinematics(model, data, q)
            j6 = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
            world = data.oMf[fid]
            lin = j6[:3, cols] @ mix
            if has_offset:  # velocity of a point r = R_f offset away from the frame origin: v + w x r
                arm = world.rotation @ offset
                lin = lin + np.cross(j6[3:, cols] @ mix, arm, axis=0)
                point = world.act(offset)
            else:
                point = world.translation
            base = data.oMf[chain.base_frame_id]
            pos[r] = base.actInv(point)
            jac[r] = base.rotation.T @ lin
            if pad is not None:
                nrm[r] = base.rotation.T @ (world.rotation @ pad)
        done += b
        yield (pos, jac, nrm) if pad is not None else (pos, jac)


def kept_configurations(
    model: PinModel, chain: Chain, grid: JointGrid, collisions: ChainCollisions | None = None
) -> tuple[np.ndarray | None, float | None]:
    """The configurations of ``grid`` that count (flat, C order; None: all): inside the chain's bands and free of
    ``collisions``; and the collision-free fraction of those inside the bands (None: untested).
    """  # noqa: D205
    keep = chain.keep(grid.values)
    if collisions is None:
        return keep, None
    free = collision_free(model, chain, grid, collisions)
    inside = grid.size if keep is None else int(keep.sum())
    keep = free if keep is None else keep & free
    return keep, int(keep.sum()) / inside if inside else 0.0


def kept_kinematics(
    model: PinModel,
    chain: Chain,
    grid: JointGrid,
    keep: np.ndarray | None,
    *,
    normals: bool = False,
    fast: bool = False,
    budget: int | None = None,
) -> Iterator[tuple[np.ndarray, ...]]:
    """:func:`iter_kinematics` blocks of the configurations ``keep`` keeps (None: all), in C order.

    ``fast``: batched :meth:`ChainKinematics.forward` instead of Pinocchio per configuration.
    """
    if not fast:
        start = 0
        for block in iter_kinematics(model, chain, grid, normals=normals):
            n = len(block[0])
            yield block if keep is None else tuple(a[keep[start : start + n]] for a in block)
            start += n
        return
    kin = ChainKinematics(model, chain, grid, memory_budget=budget)
    flat = np.arange(grid.size) if keep is None else np.flatnonzero(keep)
    for start in range(0, len(flat), BLOCK):
        yield kin.forward(grid.unravel(flat[start : start + BLOCK]), normals=normals)


def _counted(n: int, chain: Chain, grid: JointGrid, what: str, collisions: bool) -> int:
    if n == 0:
        why = [f"lies inside its band(s) {', '.join(b.source for b in chain.bands)}"] if chain.bands else []
        why += ["is free of collisions"] if collisions else []
        raise ModelError(
            f"no configuration of chain {chain.name!r}'s {what} grid ({grid.size} configurations) "
            f"{' and '.join(why)}; use a finer step or other ranges"
            + (", or collisions 'none'" if collisions else ", or couple the joints at the band's centre")
        )
    return n


def evaluate(
    model: PinModel, chain: Chain, grids: EngineGrids, options: EngineOptions, *, fast: bool = False
) -> EngineResult:
    """The reference engine (see :func:`hand_design.engines.evaluate`), streaming the grid once.

    ``options.rank`` None: the largest numerical rank (singular values above 1e-9 of the largest) on about 2048 of
    the grid's Jacobians; the measure is summed for every possible rank meanwhile. ``fast``: see
    :func:`kept_kinematics`.
    """
    voxel_size, eps, rank, memory_budget, bins, _ = options
    grid = grids.positions
    check_bytes(
        f"the reference engine's voxel keys of {grid.size:.3g} configurations of chain {chain.name!r}",
        32 * grid.size,
        budget=memory_budget,
        hint="use the compiled or numpy engine, or a coarser step",
        fix=("step",),
        name=chain.name,
        value=grid.size,
    )
    stride = max(1, grid.size // 2048)
    ranks = [rank] if rank is not None else list(range(min(3, chain.dof) + 1))
    samples, parts, masks = [], [], []
    binned = bins is not None and chain.pad_normal_tip is not None
    w_sums = dict.fromkeys(ranks, 0.0)
    n = 0
    keep, free = kept_configurations(model, chain, grid, options.collisions)
    for block in kept_kinematics(model, chain, grid, keep, normals=binned, fast=fast, budget=memory_budget):
        pos, jac = block[0], block[1]
        n += len(pos)
        samples.append(jac[::stride])
        keys = pack(voxel_indices(pos, voxel_size, eps))
        if binned:
            assert bins is not None
            k, mk = masks_by_key(keys, bins.masks(bins.assign(block[2])))
            parts.append(k)
            masks.append(mk)
        else:
            parts.append(np.unique(keys))
        cols = np.transpose(jac, (0, 2, 1))
        for r in ranks:
            w_sums[r] += float(manipulability(cols, r).sum())
    _counted(n, chain, grid, "position", options.collisions is not None)
    if rank is None:
        rank = numerical_rank(np.concatenate(samples))
    if binned:
        assert bins is not None
        keys, mk = masks_by_key(np.concatenate(parts), np.concatenate(masks))
        voxels = VoxelSet(keys, voxel_size, mk, bins.count)
    else:
        voxels = VoxelSet(np.unique(np.concatenate(parts)), voxel_size)
    s_sum, n_s = 0.0, 0
    s_grid = grids.sensitivity
    s_keep = keep if s_grid is grid else kept_configurations(model, chain, s_grid, options.collisions)[0]
    for _, jac in kept_kinematics(model, chain, s_grid, s_keep, fast=fast, budget=memory_budget):  # type: ignore[misc]
        s_sum += float(np.sqrt((jac[:, :, chain.distal] ** 2).sum(axis=1)).sum())
        n_s += len(jac)
    _counted(n_s, chain, grids.sensitivity, "sensitivity", options.collisions is not None)
    return EngineResult(w_sums[rank] / n, s_sum / n_s, voxels, rank, None if keep is None else n, free)
