"""The chain of one tip frame of a URDF hand (:class:`URDFChain`), and the per-joint helpers of its grid.

A :class:`URDFChain` records the actuated joints on the path from the root to a
tip, the sampled joints that drive them (through mimic couplings), and each
sampled joint's range. The helpers classify a Pinocchio joint as revolute,
continuous or prismatic, check a caller's joint range, and count a joint's grid
samples for a step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from ..exceptions import InvalidJointRangeError, InvalidParameterError, JointStepDivisionError, StepDivisionError
from ..grid import sample_count
from ..model import Chain

_PRISMATIC = ("JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned")


@dataclass(frozen=True)
class URDFChain:
    """The chain of one tip frame: joints on the path, sampled joints, couplings and ranges.

    Path joint ``i`` has value ``scale[i] * q[axis[i]] + offset[i]``, ``q`` the
    values of the sampled joints (the grid axes).

    Attributes:
        tip: Tip frame name.
        tip_frame_id: Its Pinocchio frame id.
        path: Pinocchio joint ids from the root to the tip.
        path_names: Their names.
        joint_ids: Pinocchio ids of the sampled joints, in grid order (order of
            first appearance along the path; a mimic's master may lie off the path).
        joints: Their names.
        kinds: ``"revolute"``, ``"continuous"`` or ``"prismatic"`` per sampled joint.
        axis: Per path joint, the index of its driving sampled joint.
        scale: Per path joint, ``d q_path / d q_driver``.
        offset: Per path joint, the offset of its value.
        lower: Lower end of each sampled joint's range [rad or length].
        upper: Upper end of each sampled joint's range [rad or length].
        chain: The path as a :class:`~hand_design.model.Chain` with these ranges
            (used as is when the chain has no mimic joint).

    """

    tip: str
    tip_frame_id: int
    path: tuple[int, ...]
    path_names: tuple[str, ...]
    joint_ids: tuple[int, ...]
    joints: tuple[str, ...]
    kinds: tuple[str, ...]
    axis: tuple[int, ...]
    scale: tuple[float, ...]
    offset: tuple[float, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    chain: Chain = field(repr=False)

    @property
    def dof(self) -> int:
        """Number of sampled joints."""
        return len(self.joints)

    @property
    def coupled(self) -> bool:
        """Whether some path joint is a mimic joint."""
        return self.axis != tuple(range(len(self.path))) or any(
            s != 1.0 or o != 0.0 for s, o in zip(self.scale, self.offset)
        )

    @property
    def distal(self) -> int:
        """Grid axis of the joint that drives the last joint of the path (the sensitivity column)."""
        return self.axis[-1]

    @property
    def first_joint_invariant(self) -> bool:
        """Whether the first sampled joint drives the first path joint only.

        Then it moves everything after it rigidly: ``w(q)`` and column norms do
        not depend on it.
        """
        return self.axis.count(0) == 1

    def mimic(self) -> dict[str, tuple[str, float, float]]:
        """``{mimic path joint: (driving joint, scale, offset)}``."""
        return {
            name: (self.joints[a], s, o)
            for name, j, a, s, o in zip(self.path_names, self.path, self.axis, self.scale, self.offset)
            if self.joint_ids[a] != j
        }


def _joint_kind(jmodel) -> str:
    name = jmodel.shortname()
    if name in _PRISMATIC:
        return "prismatic"
    return "continuous" if jmodel.nq == 2 else "revolute"


def _check_range(joint: str, value: Any) -> tuple[float, float]:
    try:
        lo_raw, hi_raw = value
        lo, hi = float(lo_raw), float(hi_raw)
    except (TypeError, ValueError):
        raise InvalidParameterError(
            f"range of joint {joint!r} must be a pair (lower, upper) of numbers, not {value!r}"
        ) from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
        raise InvalidJointRangeError(joint, lo, hi)
    return lo, hi


def _count(name: str, lo: float, hi: float, step: float, fit: bool, kind: str) -> int:
    try:
        return sample_count(lo, hi, step, joint=name)
    except StepDivisionError as exc:
        if not fit:
            if kind == "prismatic":
                raise InvalidParameterError(
                    f"linear step {step:g} does not divide the range of prismatic joint {name!r} "
                    f"[{lo:g}, {hi:g}] (span {hi - lo:g}); use a step that divides it, pass --range, "
                    "or --fit-step (fit_step=True)"
                ) from None
            raise JointStepDivisionError(exc.joint, exc.lower_deg, exc.upper_deg, exc.step_deg) from None
        return math.ceil((hi - lo) / step) + 1
