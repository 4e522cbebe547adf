"""What every engine shares: the grids one chain is evaluated on, and what an engine returns."""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

from ..grid import JointGrid
from ..orientation import OrientationBins
from ..voxels import VOXEL_EPS, VoxelSet

if TYPE_CHECKING:
    from ..collisions import ChainCollisions


class EngineGrids(NamedTuple):
    """The grids one chain is evaluated on."""

    positions: JointGrid
    manipulability: JointGrid
    sensitivity: JointGrid
    sensitivity_on_manipulability: bool = False


class EngineOptions(NamedTuple):
    """How one chain is measured: voxel edge and eps, the measure's rank (None: generic), budget, orientation bins,
    and the collisions its configurations are tested for (None: none).
    """  # noqa: D205

    voxel_size: float
    eps: float = VOXEL_EPS
    rank: int | None = None
    memory_budget: int | None = None
    bins: OrientationBins | None = None
    collisions: ChainCollisions | None = None


class EngineResult(NamedTuple):
    """What an engine computes for one chain: ``W``, ``s``, the voxel set, the rank used, configurations counted
    (None: the whole grid), and the collision-free fraction of the configurations inside the bands (None: untested).
    """  # noqa: D205

    manipulability: float
    sensitivity: float
    voxels: VoxelSet
    rank: int
    configurations: int | None = None
    collision_free_fraction: float | None = None
