"""A chain: what a metric samples, and how it drives the model's joints."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from .exceptions import ModelError
from .typed import JointModel

#: Pinocchio joint models that are prismatic.
PRISMATIC = ("JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned")
#: Pinocchio's name of a mimic joint model.
MIMIC = "JointModelMimic"


def joint_kind(jmodel: JointModel) -> str:
    """``"revolute"``, ``"continuous"`` or ``"prismatic"`` of a one-DoF Pinocchio joint model."""
    name = jmodel.shortname()
    if name in PRISMATIC:
        return "prismatic"
    return "continuous" if jmodel.nq == 2 else "revolute"


@dataclass(frozen=True)
class PathJoint:
    """One model joint on a chain's path, and what drives it: its value is ``scale * q[axis] + offset``.

    A held joint (``axis == -1``) has its driver at ``value``. ``native``: Pinocchio applies ``scale`` and
    ``offset`` itself (a mimic built with its mimic support): the joint is given its driver's values.
    """

    joint_id: int
    name: str
    axis: int
    scale: float = 1.0
    offset: float = 0.0
    native: bool = False
    value: float = 0.0

    @property
    def held(self) -> bool:
        """Whether the joint is held (drives no grid axis)."""
        return self.axis < 0

    def model_values(self, driver_values: np.ndarray) -> np.ndarray:
        """The values to give Pinocchio's joint model for driver values ``driver_values``."""
        if self.native or (self.scale == 1.0 and self.offset == 0.0):
            return np.asarray(driver_values, dtype=np.float64)
        return self.scale * np.asarray(driver_values, dtype=np.float64) + self.offset

    @property
    def column_scale(self) -> float:
        """Factor of the joint's motion in its driver's Jacobian column (1 where Pinocchio applies it)."""
        return 1.0 if self.native else self.scale


#: Slack of a band's ends (in its units) so that samples on an end are kept despite rounding.
BAND_SLACK = 1e-9


class ChainBand(NamedTuple):
    """A band over a chain's grid axes: configurations with ``lower <= constant + coefficients . x <= upper``."""

    source: str
    coefficients: tuple[float, ...]
    constant: float
    lower: float
    upper: float


@dataclass(frozen=True)
class Chain:
    """What a metric samples: the path from a base frame to a tip point, and the joints that drive it.

    ``joint_ids`` are the sampled (independent) joints in grid order (first appearance along the path; a mimic's
    driver may lie off it), ``idx_v`` their Jacobian columns; ``distal`` the grid axis driving the path's last
    moving joint; ``tip_point`` and ``pad_normal`` (unit; None: no orientation bins) are in the frame of the
    path's last joint (``pad_normal_tip``: in the tip frame, as given); ``base_rotation`` and
    ``base_translation`` place the base frame relative to the joint it hangs from (None for the root);
    ``bands``: only the configurations inside them count (``--keep-tendon-bands``).
    """

    name: str
    tip_frame: str
    tip_frame_id: int
    joint_ids: tuple[int, ...]
    joint_names: tuple[str, ...]
    idx_q: tuple[int, ...]
    idx_v: tuple[int, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    flexion: tuple[bool, ...]
    distal: int
    path: tuple[PathJoint, ...]
    kinds: tuple[str, ...]
    tip_point: tuple[float, float, float]
    tip_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    base_frame: str = "universe"
    base_frame_id: int = 0
    base_rotation: tuple[tuple[float, ...], ...] | None = field(default=None, repr=False)
    base_translation: tuple[float, ...] | None = field(default=None, repr=False)
    held: tuple[tuple[str, float], ...] = ()
    pad_normal: tuple[float, float, float] | None = None
    pad_normal_tip: tuple[float, float, float] | None = None
    bands: tuple[ChainBand, ...] = ()

    @property
    def dof(self) -> int:
        """Number of sampled joints."""
        return len(self.joint_ids)

    @property
    def first_joint_invariant(self) -> bool:
        """Whether sampled joint 0 drives only the first moving joint of the path (``w`` does not depend on it)."""
        moving = [p.axis for p in self.path if not p.held]
        banded = any(b.coefficients[0] for b in self.bands)
        return bool(moving) and moving[0] == 0 and moving.count(0) == 1 and not banded

    def keep(self, values: tuple[np.ndarray, ...]) -> np.ndarray | None:
        """Whether each configuration of the grid with axis samples ``values`` is inside every band (flat, C order).

        None without bands (every configuration is kept).
        """
        if not self.bands:
            return None
        shape = tuple(len(v) for v in values)
        keep = np.ones(shape, dtype=bool)
        for band in self.bands:
            length = np.full(shape, band.constant)
            for a, c in enumerate(band.coefficients):
                if c:
                    length = length + c * np.reshape(values[a], [-1 if i == a else 1 for i in range(len(shape))])
            keep &= (length >= band.lower - BAND_SLACK) & (length <= band.upper + BAND_SLACK)
        return keep.reshape(-1)

    def mimic(self) -> dict[str, tuple[str, float, float]]:
        """``{coupled path joint: (driving joint, scale, offset)}``."""
        return {
            p.name: (self.joint_names[p.axis], p.scale, p.offset)
            for p in self.path
            if not p.held and (self.joint_ids[p.axis] != p.joint_id)
        }


def set_joint_value(jmodel: JointModel, q: np.ndarray, value: float) -> None:
    """Write one-DoF joint value ``value`` into the configuration ``q`` (a mimic joint: its driver's slot)."""
    i, nq = jmodel.idx_q, jmodel.nq
    if nq in (0, 1):  # a native mimic joint reads its driver's coordinate
        q[i] = value
    elif nq == 2:  # continuous joint: (cos, sin)
        q[i], q[i + 1] = math.cos(value), math.sin(value)
    else:  # pragma: no cover - rejected by make_chain
        raise ModelError(f"joint with nq={nq} is not a one-DoF joint")
