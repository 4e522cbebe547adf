"""What every engine shares: the grids one chain is evaluated on, and what an engine returns."""

from __future__ import annotations

from typing import NamedTuple

from ..grid import JointGrid
from ..orientation import OrientationBins
from ..voxels import VOXEL_EPS, VoxelSet


class EngineGrids(NamedTuple):
    """The grids one chain is evaluated on."""

    positions: JointGrid
    manipulability: JointGrid
    sensitivity: JointGrid
    sensitivity_on_manipulability: bool = False


class EngineOptions(NamedTuple):
    """How one chain is measured: voxel edge and eps, the measure's rank (None: generic), budget, orientation bins."""

    voxel_size: float
    eps: float = VOXEL_EPS
    rank: int | None = None
    memory_budget: int | None = None
    bins: OrientationBins | None = None


class EngineResult(NamedTuple):
    """What an engine computes for one chain: ``W``, ``s``, the voxel set, the rank used, configurations counted."""

    manipulability: float
    sensitivity: float
    voxels: VoxelSet
    rank: int
    configurations: int | None = None
