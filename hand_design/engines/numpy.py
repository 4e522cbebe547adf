"""The numpy engine: the split composition streamed in chunks of about a million configurations."""

from __future__ import annotations

import numpy as np

from ..kinematics import ChainKinematics, manipulability
from ..voxel_accumulator import VoxelAccumulator


def add_positions(kin: ChainKinematics, acc: VoxelAccumulator, eps: float, keep: np.ndarray | None = None) -> None:
    """Add every grid position of ``kin`` to ``acc`` (with its pad normal when ``acc`` collects orientation bins).

    ``keep`` (outer placements, inner points): only where it is nonzero.
    """
    chunks = kin.iter_positions(scale=1.0 / acc.voxel_size, shift=acc.shift(eps))
    if keep is not None:
        chunks = (c[m] for c, m in zip(chunks, kin.chunk_masks(keep)))
    if acc.bins is None:
        for chunk in chunks:
            acc.add(chunk)
        return
    normals = kin.iter_normals()
    if keep is not None:
        normals = (c[m] for c, m in zip(normals, kin.chunk_masks(keep)))
    for chunk, normal in zip(chunks, normals):
        acc.add(chunk, normal)


def jacobian_sums(
    kin: ChainKinematics, rank: int, distal: int, want_w: bool, want_s: bool, keep: np.ndarray | None = None
) -> tuple[float, float]:
    """Sums over ``kin``'s grid (where ``keep`` (outer placements, inner points) is nonzero) of the measure of rank
    ``rank`` and of column ``distal``'s norm.
    """  # noqa: D205
    w_sum = s_sum = 0.0
    columns = kin.iter_jacobian_columns()
    if keep is not None:  # these chunks are (placement, point) in C order
        per = max(1, kin.chunk_points // len(kin.parts.inner.points))
        columns = (c[keep[k * per : (k + 1) * per].reshape(-1) != 0] for k, c in enumerate(columns))
    for cols in columns:
        if want_w:
            w_sum += float(manipulability(cols, rank).sum())
        if want_s:
            s_sum += float(np.sqrt((cols[:, distal, :] ** 2).sum(axis=1)).sum())
    return w_sum, s_sum
