"""Kinematics of chains with mimic joints, the per-configuration Pinocchio engine, and their chain evaluators.

:class:`CoupledChainKinematics` composes a coupled chain's joint placements
configuration by configuration, in vectorised chunks; :func:`iter_pinocchio`
calls Pinocchio once per configuration (``engine="reference"``). The evaluators
reduce either stream to the manipulability, distal sensitivity and workspace
voxels of :mod:`hand_design.metrics`.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator, Sequence

import numpy as np

from ..grid import JointGrid
from ..kinematics import _joint_configuration, joint_samples, manipulability
from ..metrics import MetricSettings
from ..voxels import VoxelSet, pack, voxel_indices
from .chains import URDFChain

#: Configurations per chunk of the coupled (mimic) kinematics.
COUPLED_CHUNK = 2**15
#: Configurations per block of the per-configuration Pinocchio engine.
REFERENCE_BLOCK = 2**12


class CoupledChainKinematics:
    """Fingertip positions and Jacobians of a chain whose joints may be coupled (mimic joints).

    Each path joint's placements are sampled by Pinocchio at ``scale * q + offset``
    for every sample ``q`` of its driving grid axis; a configuration's placement is
    the sequential product along the path, as in
    :meth:`hand_design.kinematics.ChainKinematics.forward`. Configurations are
    evaluated in chunks of the full Cartesian product: correct for any coupling,
    slower than the batched engine's split composition.

    Args:
        model: The Pinocchio model.
        chain: The chain.
        grid: One sample array per sampled joint of the chain.
        chunk_points: Configurations per chunk.

    """

    def __init__(self, model, chain: URDFChain, grid: JointGrid, *, chunk_points: int = COUPLED_CHUNK) -> None:
        if len(grid.values) != chain.dof:
            raise ValueError(f"grid has {len(grid.values)} joints, chain {chain.tip!r} samples {chain.dof}")
        self.chain = chain
        self.grid = grid
        self.chunk_points = int(chunk_points)
        self.joints = tuple(
            joint_samples(model, j, s * grid.values[a] + o)
            for j, a, s, o in zip(chain.path, chain.axis, chain.scale, chain.offset)
        )
        self.tip = np.array(model.frames[chain.tip_frame_id].placement.translation, dtype=np.float64)

    def forward(self, indices: np.ndarray, *, jacobian: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
        """Tip positions and translational Jacobians at grid multi-indices.

        Args:
            indices: (B, n) integer multi-indices into the grid (n sampled joints).
            jacobian: Also compute the Jacobians.

        Returns:
            positions (B, 3) in the root frame, and Jacobians (B, 3, n) with
            respect to the sampled joints, in the root frame's orientation
            (Pinocchio ``LOCAL_WORLD_ALIGNED``), or None without ``jacobian``.

        """
        indices = np.asarray(indices)
        b = len(indices)
        rot = np.broadcast_to(np.eye(3), (b, 3, 3))
        trans = np.zeros((b, 3))
        frames = []
        for js, a in zip(self.joints, self.chain.axis):
            k = indices[:, a]
            trans = trans + np.einsum("bij,bj->bi", rot, js.translations[k])
            rot = rot @ js.rotations[k]
            if jacobian:
                frames.append((rot @ js.angular, rot @ js.linear, trans))
        pos = trans + rot @ self.tip
        if not jacobian:
            return pos, None
        jac = np.zeros((b, 3, self.chain.dof))
        for (ax, lin, origin), a, s in zip(frames, self.chain.axis, self.chain.scale):
            jac[:, :, a] += s * (lin + np.cross(ax, pos - origin))
        return pos, jac

    def iter_forward(
        self, shape: Sequence[int] | None = None, *, jacobian: bool = True
    ) -> Iterator[tuple[np.ndarray, np.ndarray | None]]:
        """:meth:`forward` over every configuration of a leading sub-grid, in C order and in chunks.

        Args:
            shape: Sub-grid shape, at most the grid's per axis (the first
                ``shape[i]`` samples of axis ``i``); the whole grid when None.
            jacobian: Also compute the Jacobians.

        """
        shape = tuple(self.grid.shape if shape is None else shape)
        size = math.prod(shape)
        for start in range(0, size, self.chunk_points):
            flat = np.arange(start, min(size, start + self.chunk_points))
            yield self.forward(np.stack(np.unravel_index(flat, shape), axis=1), jacobian=jacobian)


def iter_pinocchio(model, chain: URDFChain, grid: JointGrid) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """``(positions (B, 3), Jacobians (B, 3, n))`` blocks from Pinocchio, one call per configuration, in C order.

    Mimic joints get ``scale * q + offset`` in the configuration, and their
    Jacobian column, times ``scale``, is added to their driver's.
    """
    import pinocchio as pin

    data = model.createData()
    q = pin.neutral(model)
    jms = [model.joints[j] for j in chain.path]
    idx_v = [int(jm.idx_v) for jm in jms]
    mix = np.zeros((len(chain.path), chain.dof))  # path columns -> sampled-joint columns
    for i, (a, s) in enumerate(zip(chain.axis, chain.scale)):
        mix[i, a] = s
    fid = chain.tip_frame_id
    configs = itertools.product(*grid.values)
    done = 0
    while done < grid.size:
        b = min(REFERENCE_BLOCK, grid.size - done)
        pos = np.empty((b, 3))
        jac = np.empty((b, 3, chain.dof))
        for r, values in enumerate(itertools.islice(configs, b)):
            for jm, a, s, o in zip(jms, chain.axis, chain.scale, chain.offset):
                _joint_configuration(jm, q, s * float(values[a]) + o)
            pin.framesForwardKinematics(model, data, q)
            j6 = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
            pos[r] = data.oMf[fid].translation
            jac[r] = j6[:3, idx_v] @ mix
        done += b
        yield pos, jac


def _voxel_keys(pos: np.ndarray, settings: MetricSettings) -> np.ndarray:
    return np.unique(pack(voxel_indices(pos, settings.voxel_size, settings.eps)))


def _distal_norms(jac: np.ndarray, distal: int) -> np.ndarray:
    return np.sqrt((jac[:, :, distal] ** 2).sum(axis=1))


def _evaluate_coupled(
    model, chain: URDFChain, grid: JointGrid, settings: MetricSettings
) -> tuple[float, float, VoxelSet]:
    kin = CoupledChainKinematics(model, chain, grid)
    reduced = settings.first_joint_invariance and chain.first_joint_invariant and grid.shape[0] > 1
    keys = []
    w_sum = s_sum = 0.0
    for pos, jac in kin.iter_forward(jacobian=not reduced):
        keys.append(_voxel_keys(pos, settings))
        if jac is not None:
            w_sum += float(manipulability(np.transpose(jac, (0, 2, 1))).sum())
            s_sum += float(_distal_norms(jac, chain.distal).sum())
    n = grid.size
    if reduced:
        shape = (1, *grid.shape[1:])
        n = math.prod(shape)
        for _, jac in kin.iter_forward(shape):
            assert jac is not None
            w_sum += float(manipulability(np.transpose(jac, (0, 2, 1))).sum())
            s_sum += float(_distal_norms(jac, chain.distal).sum())
    voxels = VoxelSet(np.unique(np.concatenate(keys)), settings.voxel_size)
    return w_sum / n, s_sum / n, voxels


def _evaluate_pinocchio(
    model, chain: URDFChain, grid: JointGrid, settings: MetricSettings
) -> tuple[float, float, VoxelSet]:
    keys = []
    w_sum = s_sum = 0.0
    for pos, jac in iter_pinocchio(model, chain, grid):
        keys.append(_voxel_keys(pos, settings))
        w_sum += float(manipulability(np.transpose(jac, (0, 2, 1))).sum())
        s_sum += float(_distal_norms(jac, chain.distal).sum())
    voxels = VoxelSet(np.unique(np.concatenate(keys)), settings.voxel_size)
    return w_sum / grid.size, s_sum / grid.size, voxels
