"""The reference engine: Pinocchio called configuration by configuration.

Slow but literal: for every grid configuration it runs
``pin.framesForwardKinematics`` and ``pin.computeFrameJacobian`` (translational
rows, ``LOCAL_WORLD_ALIGNED``). It is the cross-check of the batched engine and
the baseline of the benchmarks. Formulas shared with the batched engine (voxel
rule, manipulability) come from the same functions.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator

import numpy as np

from .grid import JointGrid
from .model import Chain

#: Configurations per block handed to numpy.
BLOCK = 2**15


def iter_kinematics(model, chain: Chain, grid: JointGrid, *, limit: int | None = None) -> Iterator[tuple]:
    """Yield ``(positions (B, 3), jacobians (B, 3, m))`` blocks over the grid in C order.

    Args:
        model: The Pinocchio model.
        chain: The chain.
        grid: Its joint grid.
        limit: Stop after this many configurations (for timing a subsample).

    """
    import pinocchio as pin

    data = model.createData()
    q = pin.neutral(model)
    idx_q = list(chain.idx_q)
    idx_v = list(chain.idx_v)
    fid = chain.tip_frame_id
    frame = pin.LOCAL_WORLD_ALIGNED
    total = grid.size if limit is None else min(limit, grid.size)
    configs = itertools.islice(itertools.product(*grid.values), total)
    m = chain.dof
    done = 0
    while done < total:
        b = min(BLOCK, total - done)
        pos = np.empty((b, 3))
        jac = np.empty((b, 3, m))
        for r, values in enumerate(itertools.islice(configs, b)):
            q[idx_q] = values
            pin.framesForwardKinematics(model, data, q)
            j6 = pin.computeFrameJacobian(model, data, q, fid, frame)
            pos[r] = data.oMf[fid].translation
            jac[r] = j6[:3, idx_v]
        done += b
        yield pos, jac
