"""How :meth:`hand_design.model.HandModel.make_chain` builds a chain, and the tip's pad normal."""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import replace
from typing import Any, Protocol

import numpy as np

from .chain import MIMIC, Chain, ChainBand, PathJoint, joint_kind
from .exceptions import InvalidParameterError, ModelError
from .params import invalid_range
from .sources.couplings import Band
from .sources.mimic import check_follower
from .sources.urdf import Coupling
from .typed import PinModel

logger = logging.getLogger(__name__)
#: The pad-normal rules derived from the distal joint, and the sense each takes.
FLEXION_RULES = {"flexion": 1.0, "-flexion": -1.0}
#: The poses of the whole hand in which the flexion sense is judged (``HandModel.pose`` kinds).
FLEXION_POSES = ("zero", "mid")
#: Below this |mean cos| (distance-weighted) of the tip's motion towards the target, the sense is ambiguous.
FLEXION_AMBIGUOUS = 0.1


class _Hand(Protocol):
    """What :func:`build_chain` needs of a :class:`~hand_design.model.HandModel`."""

    model: PinModel
    couplings: dict[str, Coupling]
    broken: dict[str, str]
    bands: tuple[Band, ...]

    def frame_id(self, name: str) -> int: ...
    def check_value(self, joint: str, value: float, what: str = ...) -> float: ...
    def check_sampled(self, joint: str, what: str = ...) -> None: ...
    def configuration(self, values: Mapping[str, float] | None = ...) -> np.ndarray: ...
    def pose(self, kind: str = ..., values: Mapping[str, float] | None = ...) -> dict[str, float]: ...


def outside_limits(joint: str, value: float, lower: float, upper: float, what: str) -> InvalidParameterError:
    """The error of ``value`` (``what``, radians) outside the limits of revolute joint ``joint``."""
    return InvalidParameterError(
        f"{what} {math.degrees(value):g} deg of joint {joint!r} is outside its limits "
        f"[{math.degrees(lower):g}, {math.degrees(upper):g}] deg",
        name=joint,
        value=value,
    )


def joint_limits(model: PinModel, joint: int) -> tuple[float, float]:
    """A one-DoF joint's limits; a continuous joint (stored as cos, sin) has none: +-inf."""
    jm = model.joints[joint]
    if jm.nq == 2:
        return -math.inf, math.inf
    return float(model.lowerPositionLimit[jm.idx_q]), float(model.upperPositionLimit[jm.idx_q])


def build_chain(
    hand: _Hand,
    name: str,
    tip: str,
    *,
    base: str | None = None,
    hold: Mapping[str, float] | None = None,
    ranges: Mapping[str, tuple[float, float]] | None = None,
    tip_offset: Sequence[float] | None = None,
    flexion: Sequence[bool] | None = None,
    pad_normal: Sequence[float] | str | None = None,
    flexion_target: Mapping[str, np.ndarray] | None = None,
) -> Chain:
    """The chain from frame ``base`` (the model root when None) to a point of frame ``tip`` (``HandModel.make_chain``).

    Every path joint below ``base`` is sampled over its range (or ``ranges[joint]``), except those in ``hold``;
    a mimic follows its driver. ``pad_normal``: (x, y, z) in the tip frame, ``"flexion"`` or ``"-flexion"``
    (:func:`flexion_normal`, towards ``flexion_target``), or None.

    Raises:
        UnknownNameError: ``tip`` or ``base`` is not a frame; a hold or range names no sampled joint.
        ModelError: ``base`` is not an ancestor of ``tip``; a path joint has more than one DoF; no joint is
            sampled; an unheld path joint has a broken mimic tag.
        InvalidParameterError: A hold, range, held value or pad normal is invalid (the message says which).

    """
    m = hand.model
    fid = hand.frame_id(tip)
    bid = 0 if base is None else hand.frame_id(base)
    base_name = m.frames[bid].name
    support, path_ids = _support_and_path(m, name, tip, fid, bid)
    holds = {j: hand.check_value(j, float(v), "held value") for j, v in (hold or {}).items()}
    above = {m.names[j] for j in support[: len(support) - len(path_ids)]}
    drivers, path = _drivers_and_path(hand, name, path_ids, holds, above)
    if not drivers:
        where = "the root" if base is None else f"base frame {base_name!r}"
        raise ModelError(f"chain {name!r}: frame {tip!r} has no actuated joint between it and {where}", source=tip)
    driver_names = [m.names[d] for d in drivers]
    lower, upper = _driver_ranges(hand, drivers, driver_names, dict(ranges or {}))
    for p in (p for p in path if p.axis >= 0 and not p.native and p.name != driver_names[p.axis]):
        check_follower(p.name, driver_names[p.axis], p.scale, p.offset, (lower[p.axis], upper[p.axis]),
                       joint_limits(m, p.joint_id))  # fmt: skip

    mask = tuple(bool(b) for b in flexion) if flexion is not None else (True,) * len(drivers)
    if len(mask) != len(drivers):
        raise ModelError(
            f"chain {name!r} has {len(drivers)} sampled joints but its flexion mask has {len(mask)} entries"
        )
    frame = m.frames[fid]
    point, offset_vec = _tip_point(frame, tip, tip_offset)
    base_rot, base_trans = _base_inverse(m, bid)
    chain = Chain(
        name=name,
        tip_frame=tip,
        tip_frame_id=fid,
        joint_ids=tuple(drivers),
        joint_names=tuple(driver_names),
        idx_q=tuple(int(m.joints[d].idx_q) for d in drivers),
        idx_v=tuple(int(m.joints[d].idx_v) for d in drivers),
        lower=tuple(lower),
        upper=tuple(upper),
        flexion=mask,
        distal=[p for p in path if not p.held][-1].axis,
        path=tuple(path),
        kinds=tuple(joint_kind(m.joints[d]) for d in drivers),
        tip_point=_xyz(point),
        tip_offset=_xyz(offset_vec),
        base_frame=base_name,
        base_frame_id=bid,
        base_rotation=base_rot,
        base_translation=base_trans,
        held=tuple(holds.items()),
        bands=_chain_bands(hand.bands, path, len(drivers)),
    )
    return chain if pad_normal is None else with_pad_normal(hand, chain, pad_normal, flexion_target)


def _chain_bands(bands: Sequence[Band], path: Sequence[PathJoint], dof: int) -> tuple[ChainBand, ...]:
    """The model's tendon bands over the chain's grid axes: those whose joints all lie on its path."""
    on_path = {p.name: p for p in path}
    out = []
    for band in bands:
        if not all(j in on_path for j, _ in band.coefficients):
            continue
        coefs, const = [0.0] * dof, 0.0
        for joint, a in band.coefficients:  # q = scale * x + offset, x the grid axis or the held driver's value
            p = on_path[joint]
            const += a * (p.offset + (p.scale * p.value if p.held else 0.0))
            if not p.held:
                coefs[p.axis] += a * p.scale
        out.append(ChainBand(band.source, tuple(coefs), const, band.lower, band.upper))
    return tuple(out)


def _support_and_path(m: PinModel, name: str, tip: str, fid: int, bid: int) -> tuple[list[int], list[int]]:
    """The joints from the root to ``tip`` (its support), and those of them below the base frame."""
    jb = int(m.frames[bid].parentJoint)
    support: list[int] = []
    joint = int(m.frames[fid].parentJoint)
    while joint != 0:
        support.append(joint)
        joint = int(m.parents[joint])
    support.reverse()
    if jb != 0 and jb not in support:
        raise ModelError(
            f"chain {name!r}: base frame {m.frames[bid].name!r} is not an ancestor of tip frame {tip!r} "
            f"(it hangs from joint {m.names[jb]!r}, which does not move {tip!r})"
        )
    return support, (support[support.index(jb) + 1 :] if jb != 0 else support)


def _drivers_and_path(
    hand: _Hand, name: str, path_ids: Sequence[int], holds: Mapping[str, float], above: set[str]
) -> tuple[list[int], list[PathJoint]]:
    """The sampled drivers (joint ids, in path order) and the path's joints, each following its driver."""
    m = hand.model
    drivers: list[int] = []
    path: list[PathJoint] = []
    for j in path_ids:
        jm, jname = m.joints[j], m.names[j]
        native_mimic = jm.shortname() == MIMIC
        if jm.nv != 1 and not native_mimic:
            raise ModelError(
                f"chain {name!r}: joint {jname!r} ({jm.shortname()}) has {jm.nv} DoF; only one-DoF joints are supported"
            )
        if jname in hand.broken and jname not in holds:
            raise ModelError.mimic(
                jname,
                f"{hand.broken[jname]}; fix the tag (mimic={{{jname!r}: (master, multiplier, offset)}}) "
                f"or hold the joint (hold={{{jname!r}: value}})",
                fix=("mimic", "hold"),
            )
        c = hand.couplings.get(jname)
        driver_name, scale, offset, native = (
            (c.driver, c.scale, c.offset, c.native) if c is not None else (jname, 1.0, 0.0, False)
        )
        if driver_name in holds or driver_name in above:
            value = holds.get(driver_name, 0.0)
            path.append(PathJoint(j, jname, -1, scale, offset, native, value))
            continue
        d = int(m.getJointId(driver_name))
        if m.joints[d].nv != 1:
            raise ModelError(f"chain {name!r}: joint {jname!r} mimics {driver_name!r}, which is not a one-DoF joint")
        if d not in drivers:
            drivers.append(d)
        path.append(PathJoint(j, jname, drivers.index(d), scale, offset, native))
    return drivers, path


def _driver_ranges(
    hand: _Hand, drivers: Sequence[int], driver_names: Sequence[str], ranges: Mapping[str, tuple[float, float]]
) -> tuple[list[float], list[float]]:
    """The sampled range (lower, upper) of each driver: its given range, or its limits."""
    lower, upper, missing = [], [], []
    for joint_name in ranges:
        hand.check_sampled(joint_name, "range")
    for d, dname in zip(drivers, driver_names):
        lo, hi = joint_limits(hand.model, d)
        if dname in ranges:
            lo, hi = _check_range(dname, ranges[dname])
            hand.check_value(dname, lo, "range lower end")
            hand.check_value(dname, hi, "range upper end")
        elif not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
            missing.append(dname)
        lower.append(lo)
        upper.append(hi)
    if missing:
        names = ", ".join(repr(j) for j in missing)
        subject = f"joint {names} has" if len(missing) == 1 else f"joints {names} have"
        raise InvalidParameterError(
            f"{subject} no finite limits (continuous); give each a range, ranges={{JOINT: (lo, hi)}} (radians)",
            name=missing[0],
            value=tuple(missing),
            fix=("ranges",),
        )
    return lower, upper


def _tip_point(frame: Any, tip: str, tip_offset: Sequence[float] | None) -> tuple[np.ndarray, np.ndarray]:
    """The tip point in the tip frame's joint frame, and the checked offset in the tip frame."""
    offset_vec = np.zeros(3) if tip_offset is None else np.asarray(tip_offset, dtype=np.float64).reshape(3)
    if not np.all(np.isfinite(offset_vec)):
        raise InvalidParameterError(f"tip offset {list(offset_vec)} of frame {tip!r} must be finite")
    point = frame.placement.act(offset_vec) if tip_offset is not None else frame.placement.translation
    return point, offset_vec


def _base_inverse(m: PinModel, bid: int) -> tuple[Any, Any]:
    """The rotation and translation of the base frame's inverse placement (None for the root or the identity)."""
    if bid != 0:
        inv = m.frames[bid].placement.inverse()
        if not inv.isIdentity():
            base_rot = tuple(tuple(float(x) for x in row) for row in np.asarray(inv.rotation))
            base_trans = tuple(float(x) for x in np.asarray(inv.translation))
            return base_rot, base_trans
    return None, None


def with_pad_normal(
    hand: _Hand, chain: Chain, pad_normal: Sequence[float] | str, target: Mapping[str, np.ndarray] | None = None
) -> Chain:
    """``chain`` with its pad normal: three numbers, or ``"flexion"``/``"-flexion"`` (:func:`flexion_normal`)."""
    tip = chain.tip_frame
    if isinstance(pad_normal, str):
        if pad_normal not in FLEXION_RULES:
            raise InvalidParameterError(
                f"pad normal {pad_normal!r} of tip {tip!r}: give three numbers, 'flexion' or '-flexion'",
                name="pad_normal",
            )
        normal = FLEXION_RULES[pad_normal] * flexion_normal(hand, chain, target) + 0.0  # no negative zeros
    else:
        normal = check_normal(pad_normal, tip)
    in_joint = np.asarray(hand.model.frames[chain.tip_frame_id].placement.rotation) @ np.asarray(normal)
    return replace(chain, pad_normal=_xyz(in_joint), pad_normal_tip=_xyz(normal))


def _xyz(vector: np.ndarray) -> tuple[float, float, float]:
    """The three coordinates of a 3-vector as floats."""
    x, y, z = np.asarray(vector)
    return float(x), float(y), float(z)


def _check_range(joint: str, value: tuple[float, float]) -> tuple[float, float]:
    try:
        lo_raw, hi_raw = value
        lo, hi = float(lo_raw), float(hi_raw)
    except (TypeError, ValueError):
        raise InvalidParameterError(
            f"range of joint {joint!r} must be a pair (lower, upper) of numbers, not {value!r}"
        ) from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
        raise invalid_range(joint, lo, hi)
    return lo, hi


def check_normal(value: Sequence[float], tip: str) -> np.ndarray:
    """A pad normal as a unit (3,) vector, or an :class:`InvalidParameterError` naming ``tip``."""
    try:
        v = np.asarray(value, dtype=np.float64).reshape(3)
    except (TypeError, ValueError):
        raise InvalidParameterError(
            f"pad normal {value!r} of tip {tip!r} must be three numbers (x y z in the tip frame)", name="pad_normal"
        ) from None
    top = float(np.max(np.abs(v)))  # scaled by its largest component first: its norm cannot overflow
    if not (np.all(np.isfinite(v)) and top > 1e-12):
        raise InvalidParameterError(
            f"pad normal {v.tolist()} of tip {tip!r} must be finite and non-zero", name="pad_normal", value=v.tolist()
        )
    return (v / top) / np.linalg.norm(v / top)


def reference_tip(hand: _Hand, chain: Chain, kind: str) -> tuple[np.ndarray, np.ndarray]:
    """The tip point (world) and the tip frame's rotation in the hand's pose ``kind``.

    ``"zero"``: every joint at 0 clipped into its range; ``"mid"``: mid-range (the chain's joints within its sampled
    ranges, held joints held).
    """
    import pinocchio as pin

    at = {"mid": lambda lo, hi: 0.5 * (lo + hi), "zero": lambda lo, hi: min(max(0.0, lo), hi)}[kind]
    own = {j: at(lo, hi) for j, lo, hi in zip(chain.joint_names, chain.lower, chain.upper)}
    m = hand.model
    data = m.createData()
    pin.framesForwardKinematics(m, data, hand.configuration({**hand.pose(kind), **own, **dict(chain.held)}))
    frame = data.oMf[chain.tip_frame_id]
    return np.asarray(frame.act(np.asarray(chain.tip_offset))), np.asarray(frame.rotation)


def flexion_normal(hand: _Hand, chain: Chain, target: Mapping[str, np.ndarray] | None = None) -> np.ndarray:
    """The direction (tip frame, unit) in which the tip moves when the chain's distal joint flexes (ModelError: none).

    The distal joint's column of the tip's ``LOCAL`` Jacobian at the neutral pose, held joints held, in the sense
    that moves the tip towards ``target`` (``{pose kind: world point}``; docs/method.md, "Opposition-aware
    dexterity"); without a target, or below :data:`FLEXION_AMBIGUOUS` (logged), towards the end of the distal range
    farther from 0.
    """
    import pinocchio as pin

    m = hand.model
    data = m.createData()
    q = hand.configuration(dict(chain.held))
    pin.computeJointJacobians(m, data, q)
    pin.updateFramePlacements(m, data)
    jac = pin.getFrameJacobian(m, data, chain.tip_frame_id, pin.ReferenceFrame.LOCAL)
    distal = chain.distal
    lo, hi = chain.lower[distal], chain.upper[distal]
    last = [p for p in chain.path if not p.held][-1]  # the distal joint itself (a mimic follows its driver)
    col = int(m.joints[last.joint_id].idx_v) if not last.native else chain.idx_v[distal]
    offset = np.asarray(chain.tip_offset)
    v = jac[:3, col] + np.cross(jac[3:, col], offset)
    n = float(np.linalg.norm(v))
    if n < 1e-12:
        raise ModelError(
            f"chain {chain.name!r}: the tip does not move when joint {chain.joint_names[distal]!r} flexes, so no "
            "pad normal can be derived from it; give one (pad_normal)"
        )
    sign = (-1.0 if abs(lo) > abs(hi) else 1.0) * (1.0 if last.native else float(np.sign(last.scale) or 1.0))
    if target is not None:
        sign = _geometric_sense(hand, chain, v / n, target, sign)
    v = sign * v / n
    v[np.abs(v) < 1e-12] = 0.0  # rounding noise of the Jacobian (and no negative zeros)
    return v / np.linalg.norm(v)


def _geometric_sense(
    hand: _Hand, chain: Chain, motion: np.ndarray, target: Mapping[str, np.ndarray], fallback: float
) -> float:
    """+1 or -1: the sense of ``motion`` (tip frame) towards ``target`` in its poses; ``fallback`` when ambiguous."""
    towards_target, distances = 0.0, 0.0
    for kind, point in target.items():
        tip, rot = reference_tip(hand, chain, kind)
        towards = np.asarray(point, dtype=np.float64) - tip
        towards_target += float(rot @ motion @ towards)
        distances += float(np.linalg.norm(towards))
    mean = towards_target / distances if distances > 1e-12 else 0.0  # cosines weighted by the distances
    if abs(mean) >= FLEXION_AMBIGUOUS:
        return 1.0 if mean > 0 else -1.0
    logger.warning(
        "chain %r: flexion sense ambiguous from the geometry (mean cos %.2f towards the opposing tips); "
        "using the range rule (towards the end of the range of joint %r farther from 0)",
        chain.name,
        mean,
        chain.joint_names[chain.distal],
    )
    return fallback
