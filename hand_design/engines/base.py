"""What every engine shares: the grids one chain is evaluated on, and what an engine returns."""

from __future__ import annotations

from typing import NamedTuple

from ..grid import JointGrid
from ..voxels import VoxelSet


class EngineGrids(NamedTuple):
    """The grids one chain is evaluated on.

    Attributes:
        positions: The joint grid of the workspace voxels.
        manipulability: The grid of the ``W`` mean (``positions``, or it with the
            first joint held when ``w`` does not depend on it).
        sensitivity: The grid of the ``s`` mean.
        sensitivity_on_manipulability: The split engines may average ``s`` over
            the ``manipulability`` grid in the ``W`` pass: the two grids differ at
            most in the first joint, on which column norms do not depend (the
            reference engine always uses ``sensitivity``).

    """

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
