"""What every engine shares: the grids one chain is evaluated on, and what an engine returns."""

from __future__ import annotations

from typing import NamedTuple

from ..grid import JointGrid
from ..voxels import VoxelSet


class EngineGrids(NamedTuple):
    """The grids one chain is evaluated on."""

    positions: JointGrid
    manipulability: JointGrid
    sensitivity: JointGrid
    sensitivity_on_manipulability: bool = False


class EngineResult(NamedTuple):
    """What an engine computes for one chain: ``W``, ``s``, the voxel set and the rank used."""

    manipulability: float
    sensitivity: float
    voxels: VoxelSet
    rank: int
