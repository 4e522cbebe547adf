"""A chain: what a metric samples, and how it drives the model's joints.

A :class:`Chain` is the one description of what is sampled, for the paper hand
and any URDF or MJCF hand alike: the path of model joints from a base frame to a
tip point, the independent joints that drive them (each path joint with a scale
and an offset, the identity for the paper hand), the joints held at fixed values,
and the joint ranges. Later code takes joint ids, configuration indices and frame
ids from a chain, never by looking names up itself. Chains are built by
:meth:`hand_design.model.HandModel.make_chain`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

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
    """One model joint on a chain's path, and what drives it.

    The joint's value is ``scale * q[axis] + offset``, ``q`` the values of the
    chain's sampled joints (its grid axes); a held joint (``axis == -1``) has its
    driver at ``value``.

    Attributes:
        joint_id: Pinocchio joint id.
        name: Its name.
        axis: Grid axis of the sampled joint that drives it, or -1 when held.
        scale: ``d q_joint / d q_driver``.
        offset: Value of the joint when its driver is at 0.
        native: Pinocchio applies ``scale`` and ``offset`` itself (a mimic joint of
            a model built with Pinocchio's mimic support): the joint is given its
            driver's values, and its motion subspace already carries ``scale``.
        value: Its driver's value when held [rad, or length for a prismatic joint].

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

    @property
    def identity(self) -> bool:
        """Whether the joint is its own driver (no coupling)."""
        return not self.native and self.scale == 1.0 and self.offset == 0.0

    def model_values(self, driver_values: np.ndarray) -> np.ndarray:
        """The values to give Pinocchio's joint model for driver values ``driver_values``."""
        if self.identity or self.native:
            return np.asarray(driver_values, dtype=np.float64)
        return self.scale * np.asarray(driver_values, dtype=np.float64) + self.offset

    @property
    def column_scale(self) -> float:
        """Factor of the joint's motion in its driver's Jacobian column (1 where Pinocchio applies it)."""
        return 1.0 if self.native else self.scale


@dataclass(frozen=True)
class Chain:
    """What a metric samples: the path from a base frame to a tip point, and the joints that drive it.

    Attributes:
        name: Chain name, e.g. ``"thumb"`` or a tip frame's name.
        tip_frame: Name of the tip frame.
        tip_frame_id: Its Pinocchio frame id.
        joint_ids: Pinocchio ids of the sampled (independent) joints, in grid order:
            order of first appearance along the path (a mimic's driver may lie off it).
        joint_names: Their names.
        idx_q: Index of each sampled joint in the configuration vector.
        idx_v: Index of each sampled joint in the velocity vector (Jacobian column).
        lower: Lower end of each sampled joint's range [rad, or length for prismatic joints].
        upper: Upper end of each sampled joint's range.
        flexion: Whether each sampled joint is a flexion/extension joint.
        distal: Grid axis of the joint that drives the last moving joint of the path.
        path: The model joints from the base to the tip, each with its driver.
        kinds: ``"revolute"``, ``"continuous"`` or ``"prismatic"`` per sampled joint.
        tip_point: The tip point in the frame of the path's last joint.
        tip_offset: The tip point in the tip frame (zero: the frame's origin).
        base_frame: Name of the frame positions are expressed in.
        base_frame_id: Its Pinocchio frame id (0: the model's root).
        base_rotation: ``base_R_parent`` of the base frame relative to the joint it
            hangs from (the frame of the first path joint's parent), or None for the root.
        base_translation: ``base_t_parent``, or None for the root.
        held: ``((joint, value), ...)`` of held sampled joints.
        pad_normal: The tip's pad normal (unit) in the frame of the path's last joint,
            like ``tip_point``; None when the chain has none (no orientation bins).
        pad_normal_tip: The same normal in the tip frame, as given.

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

    @property
    def dof(self) -> int:
        """Number of sampled joints."""
        return len(self.joint_ids)

    @property
    def coupled(self) -> bool:
        """Whether some path joint is held, or not driven one-to-one by its own grid axis."""
        return tuple(p.axis for p in self.path) != tuple(range(self.dof)) or not all(p.identity for p in self.path)

    @property
    def first_joint_invariant(self) -> bool:
        """Whether sampled joint 0 drives only the first moving joint of the path.

        Then it moves everything after it rigidly: ``w(q)`` and column norms do
        not depend on it.
        """
        moving = [p.axis for p in self.path if not p.held]
        return bool(moving) and moving[0] == 0 and moving.count(0) == 1

    def mimic(self) -> dict[str, tuple[str, float, float]]:
        """``{coupled path joint: (driving joint, scale, offset)}``."""
        return {
            p.name: (self.joint_names[p.axis], p.scale, p.offset)
            for p in self.path
            if not p.held and (self.joint_ids[p.axis] != p.joint_id)
        }


def set_joint_value(jmodel: JointModel, q: np.ndarray, value: float) -> None:
    """Write one-DoF joint value ``value`` into the configuration ``q`` (a mimic joint: its driver's slot)."""
    i = jmodel.idx_q
    nq = jmodel.nq
    if nq in (0, 1):  # a native mimic joint reads its driver's coordinate
        q[i] = value
    elif nq == 2:  # continuous joint: (cos, sin)
        q[i] = math.cos(value)
        q[i + 1] = math.sin(value)
    else:  # pragma: no cover - rejected by make_chain
        raise ModelError(f"joint with nq={nq} is not a one-DoF joint")
