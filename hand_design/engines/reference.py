"""The reference engine: Pinocchio called configuration by configuration.

Slow but literal: for every grid configuration it writes the chain's joint
values into the model configuration (couplings and held values applied), runs
``pin.framesForwardKinematics`` and ``pin.computeFrameJacobian`` of the tip frame
(``LOCAL_WORLD_ALIGNED``), moves the result to the tip point and the base frame,
and sums the columns of the joints each sampled joint drives. It is the
cross-check of the compiled and numpy engines. Formulas shared with them
(voxel rule, manipulability) come from the same functions. It measures ``W`` on
the full grid (it does not use the first joint's invariance).
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator

import numpy as np

from ..chain import Chain, set_joint_value
from ..grid import JointGrid
from ..kinematics import manipulability
from ..limits import check_bytes
from ..typed import PinModel
from ..voxels import VoxelSet, pack, voxel_indices
from . import EngineGrids, EngineResult

#: Configurations per block handed to numpy.
BLOCK = 2**15


def iter_kinematics(
    model: PinModel, chain: Chain, grid: JointGrid, *, limit: int | None = None
) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """Yield ``(positions (B, 3), jacobians (B, 3, m))`` blocks over the grid in C order.

    Positions are in the chain's base frame, Jacobians in its orientation, with
    respect to the chain's sampled joints.

    Args:
        model: The Pinocchio model.
        chain: The chain.
        grid: Its joint grid.
        limit: Stop after this many configurations (for timing a subsample).

    """
    import pinocchio as pin

    data = model.createData()
    q = pin.neutral(model)
    jms = [model.joints[p.joint_id] for p in chain.path]
    m = chain.dof
    # Jacobian columns of the path -> columns of the sampled joints. A native mimic's motion is
    # already in its driver's column (same idx_v), so only the drivers' own columns are read then.
    native = any(p.native for p in chain.path)
    if native:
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
    frame = pin.LOCAL_WORLD_ALIGNED
    total = grid.size if limit is None else min(limit, grid.size)
    configs = itertools.islice(itertools.product(*grid.values), total)
    for p, jm in zip(chain.path, jms):  # held joints once
        if p.held:
            set_joint_value(jm, q, float(p.model_values(np.array([p.value]))[0]))
    done = 0
    while done < total:
        b = min(BLOCK, total - done)
        pos = np.empty((b, 3))
        jac = np.empty((b, 3, m))
        for r, values in enumerate(itertools.islice(configs, b)):
            for p, jm in zip(chain.path, jms):
                if not p.held:
                    set_joint_value(jm, q, float(p.model_values(np.array([values[p.axis]]))[0]))
            pin.framesForwardKinematics(model, data, q)
            j6 = pin.computeFrameJacobian(model, data, q, fid, frame)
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
        done += b
        yield pos, jac


def evaluate(
    model: PinModel,
    chain: Chain,
    grids: EngineGrids,
    voxel_size: float,
    eps: float,
    rank: int | None,
    *,
    memory_budget: int | None = None,
) -> EngineResult:
    """The reference engine (see :func:`hand_design.engines.evaluate`).

    ``rank`` None: the largest numerical rank (singular values above 1e-9 of the
    largest) on about 2048 of the grid's Jacobians. The grid is streamed once:
    each block's voxel keys and its sum of the measure of every possible rank are
    kept, so memory does not grow with the grid but for the keys (at most 8 bytes
    a configuration, checked against ``memory_budget`` first).
    """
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
    samples = []
    parts = []
    w_sums = dict.fromkeys(ranks, 0.0)
    for pos, jac in iter_kinematics(model, chain, grid):
        samples.append(jac[::stride])
        parts.append(np.unique(pack(voxel_indices(pos, voxel_size, eps))))
        cols = np.transpose(jac, (0, 2, 1))
        for r in ranks:
            w_sums[r] += float(manipulability(cols, r).sum())
    if rank is None:
        sv = np.linalg.svd(np.concatenate(samples), compute_uv=False)
        top = float(sv.max()) if sv.size else 0.0
        rank = int((sv > 1e-9 * top).sum(axis=1).max()) if top > 0 else 0
    voxels = VoxelSet(np.unique(np.concatenate(parts)), voxel_size)
    s_sum = 0.0
    for _, jac in iter_kinematics(model, chain, grids.sensitivity):
        s_sum += float(np.sqrt((jac[:, :, chain.distal] ** 2).sum(axis=1)).sum())
    return EngineResult(w_sums[rank] / grid.size, s_sum / grids.sensitivity.size, voxels, rank)
