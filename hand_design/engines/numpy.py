"""The numpy engine: the split composition streamed in chunks of about a million configurations."""

from __future__ import annotations

import numpy as np

from ..kinematics import ChainKinematics, manipulability
from ..voxel_accumulator import VoxelAccumulator


def add_positions(kin: ChainKinematics, acc: VoxelAccumulator, eps: float) -> None:
    """Add every grid position of ``kin`` to ``acc`` (with its pad normal when ``acc`` collects orientation bins)."""
    chunks = kin.iter_positions(scale=1.0 / acc.voxel_size, shift=acc.shift(eps))
    if acc.bins is None:
        for chunk in chunks:
            acc.add(chunk)
        return
    for chunk, normals in zip(chunks, kin.iter_normals()):
        acc.add(chunk, normals)


def jacobian_sums(kin: ChainKinematics, rank: int, distal: int, want_w: bool, want_s: bool) -> tuple[float, float]:
    """Sums over ``kin``'s grid of the measure of rank ``rank`` and of column ``distal``'s norm."""
    w_sum = s_sum = 0.0
    for cols in kin.iter_jacobian_columns():
        if want_w:
            w_sum += float(manipulability(cols, rank).sum())
        if want_s:
            s_sum += float(np.sqrt((cols[:, distal, :] ** 2).sum(axis=1)).sum())
    return w_sum, s_sum
