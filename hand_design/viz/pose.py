"""Joint configurations to draw a hand in, always inside the Pinocchio model's own limits."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np

from ..chain import joint_kind
from ..exceptions import InvalidParameterError

if TYPE_CHECKING:
    from ..typed import JointModel, PinModel

#: Poses computed from the joint limits.
LIMIT_POSES = ("mid", "zero", "lower", "upper")
#: Tolerance on joint limits for explicit values [rad or model length units].
LIMIT_TOL = 1e-9


def _kind(jmodel: JointModel) -> str:
    """:func:`~hand_design.chain.joint_kind` of a one-DoF joint, else ``"euclidean"`` (nq == nv) or ``"other"``."""
    if jmodel.nv == 1 and jmodel.nq in (1, 2):
        return joint_kind(jmodel)
    return "euclidean" if jmodel.nq == jmodel.nv and jmodel.nq > 0 else "other"


def _limit_value(pose: str, lo: float, hi: float) -> float:
    """The value of one coordinate in ``pose``, inside ``[lo, hi]`` (infinite bounds allowed)."""
    zero = min(max(0.0, lo), hi)
    value = {"mid": 0.5 * lo + 0.5 * hi, "lower": lo, "upper": hi}.get(pose, zero)
    return value if math.isfinite(value) else zero


def joint_pose(
    model: PinModel,
    pose: str = "mid",
    values: Mapping[str, float] | None = None,
    couplings: Mapping[str, tuple[str, float, float]] | None = None,
) -> np.ndarray:
    """A configuration of the Pinocchio ``model`` inside its joint limits.

    ``pose`` is ``mid``, ``zero`` (clipped into each range), ``lower`` or ``upper``; an infinite bound gives the
    clipped zero, continuous and non-Euclidean joints their neutral value. ``values``: ``{joint name: value}`` of
    1-DoF joints [rad, or model units for prismatic joints]; ``couplings``: ``{mimic joint: (driving joint, scale,
    offset)}``, clipped into the mimic's limits. Raises InvalidParameterError for an unknown pose or joint, a value
    for a multi-coordinate or mimic joint, or one outside the joint's limits.
    """
    import pinocchio as pin

    if pose not in LIMIT_POSES:
        raise InvalidParameterError(f"pose {pose!r} is not one of {list(LIMIT_POSES)}")
    values = dict(values or {})
    couplings = dict(couplings or {})
    q = np.array(pin.neutral(model), dtype=float)
    lower = np.asarray(model.lowerPositionLimit, dtype=float)
    upper = np.asarray(model.upperPositionLimit, dtype=float)
    joints = {model.names[j]: j for j in range(1, model.njoints)}
    for j in range(1, model.njoints):
        jm = model.joints[j]
        if _kind(jm) in ("revolute", "prismatic", "euclidean"):
            for i in range(jm.idx_q, jm.idx_q + jm.nq):
                q[i] = _limit_value(pose, lower[i], upper[i])
    for name, value in values.items():
        if name not in joints:
            raise InvalidParameterError(f"joint {name!r} is not a joint of the model; joints are {list(joints)}")
        if name in couplings:
            raise InvalidParameterError(
                f"joint {name!r} is a mimic joint following {couplings[name][0]!r}; give a value for that joint"
            )
        jm = model.joints[joints[name]]
        kind = _kind(jm)
        if not math.isfinite(value):
            raise InvalidParameterError(f"joint {name!r}: value {value!r} is not finite")
        if kind == "continuous":
            q[jm.idx_q : jm.idx_q + 2] = math.cos(value), math.sin(value)
            continue
        if kind not in ("revolute", "prismatic"):
            raise InvalidParameterError(f"joint {name!r} has {jm.nq} coordinates; only 1-DoF joints take a value")
        lo, hi = lower[jm.idx_q], upper[jm.idx_q]
        if not lo - LIMIT_TOL <= value <= hi + LIMIT_TOL:
            unit = (lambda v: f"{math.degrees(v):g} deg") if kind == "revolute" else (lambda v: f"{v:g}")
            raise InvalidParameterError(
                f"joint {name!r} = {unit(value)} is outside its limits [{unit(lo)}, {unit(hi)}]"
            )
        q[jm.idx_q] = min(max(value, lo), hi)
    for name, (driver, scale, offset) in couplings.items():
        if name not in joints or driver not in joints:
            continue
        jm, dm = model.joints[joints[name]], model.joints[joints[driver]]
        if _kind(jm) not in ("revolute", "prismatic"):
            continue
        dkind = _kind(dm)
        if dkind == "continuous":
            driven = math.atan2(q[dm.idx_q + 1], q[dm.idx_q])
        elif dkind in ("revolute", "prismatic"):
            driven = q[dm.idx_q]
        else:
            continue
        q[jm.idx_q] = min(max(scale * driven + offset, lower[jm.idx_q]), upper[jm.idx_q])
    return q


def parse_joint_values(items: Sequence[str], model: PinModel) -> dict[str, float]:
    """``JOINT=VALUE`` items [deg, or model units for prismatic joints] in radians (limits: :func:`joint_pose`).

    Raises InvalidParameterError when an item is not ``JOINT=NUMBER`` or names no joint of the model.
    """
    joints = {model.names[j]: j for j in range(1, model.njoints)}
    out: dict[str, float] = {}
    for item in items:
        name, sep, raw = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise InvalidParameterError(f"joint value {item!r} must be JOINT=VALUE (degrees, or length units)")
        if name not in joints:
            raise InvalidParameterError(f"joint value {item!r}: {name!r} is not a joint; joints are {list(joints)}")
        try:
            value = float(raw)
        except ValueError:
            raise InvalidParameterError(f"joint value {item!r}: {raw!r} is not a number") from None
        kind = _kind(model.joints[joints[name]])
        out[name] = value if kind == "prismatic" else math.radians(value)
    return out
