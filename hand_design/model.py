"""The Pinocchio model of a hand, and its chains: what is sampled, and how it drives the model.

A :class:`HandModel` owns a Pinocchio model, from any source (the paper's Xacro
template, a URDF, an MJCF file), with its mimic couplings. A :class:`Chain` is
the one description of what a metric samples: the path of model joints from a
base frame to a tip point, the independent joints that drive them (each with a
scale and an offset, the identity for the paper hand), the joints held at fixed
values, and the joint ranges. Later code takes joint ids, configuration indices
and frame ids from a chain, never by looking names up itself.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .exceptions import (
    FrameNotFoundError,
    HandDesignError,
    InvalidJointRangeError,
    InvalidParameterError,
    MimicJointRangeError,
    MissingJointRangeError,
    UnknownChainError,
    UnknownJointError,
    URDFMimicError,
    URDFValidationError,
)
from .params import CHAIN_NAMES, FINGER_NAMES, HandParameters
from .sources.urdf import Coupling, load_urdf
from .typed import JointModel, PinModel

#: Pinocchio joint models that are prismatic.
PRISMATIC = ("JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned")
#: Pinocchio's name of a mimic joint model.
MIMIC = "JointModelMimic"


class ChainStructureError(HandDesignError):
    """A chain from a base frame to a tip frame cannot be evaluated."""


class NoActuatedJointError(ChainStructureError):
    """A tip frame hangs from its base through fixed or held joints only: its chain has no joint to sample."""

    def __init__(self, chain: str, frame: str, base: str = "the root") -> None:
        self.chain, self.frame = chain, frame
        super().__init__(f"chain {chain!r}: frame {frame!r} has no actuated joint between it and {base}")


class JointLimitError(InvalidParameterError):
    """A joint value (a held value, a range end, a pose) lies outside the joint's limits."""

    def __init__(self, joint: str, value: float, lower: float, upper: float, what: str = "value") -> None:
        self.joint, self.value, self.lower, self.upper = joint, value, lower, upper
        super().__init__(
            f"{what} {math.degrees(value):g} deg of joint {joint!r} is outside its limits "
            f"[{math.degrees(lower):g}, {math.degrees(upper):g}] deg"
        )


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


def _limits(model: PinModel, joint: int) -> tuple[float, float]:
    """A one-DoF joint's limits; a continuous joint (stored as cos, sin) has none: +-inf."""
    jm = model.joints[joint]
    if jm.nq == 2:
        return -math.inf, math.inf
    lo = float(model.lowerPositionLimit[jm.idx_q])
    hi = float(model.upperPositionLimit[jm.idx_q])
    return lo, hi


def _angle(value: float, kind: str) -> str:
    return f"{value:g}" if kind == "prismatic" else f"{math.degrees(value):g} deg"


class HandModel:
    """A Pinocchio model of a hand, its mimic couplings, and its named chains.

    Args:
        model: The Pinocchio model.
        urdf: Its URDF text, if it came from one.
        couplings: ``{mimic joint: Coupling}``.
        broken: ``{joint: problem}`` of mimic tags that could not be honoured (the
            joint must be held).
        path: The model file, if any.

    """

    def __init__(
        self,
        model: PinModel,
        *,
        urdf: str | None = None,
        couplings: Mapping[str, Coupling] | None = None,
        broken: Mapping[str, str] | None = None,
        path: Path | None = None,
    ) -> None:
        self.model: PinModel = model
        self.urdf = urdf
        self.couplings: dict[str, Coupling] = dict(couplings or {})
        self.broken: dict[str, str] = dict(broken or {})
        self.path = path
        self.chains: dict[str, Chain] = {}

    # ------------------------------------------------------------------ sources
    @classmethod
    def from_urdf(
        cls,
        source: str | os.PathLike[str],
        tips: Mapping[str, str] | Sequence[str] = (),
        *,
        mimic: Mapping[str, tuple[str, float, float]] | None = None,
    ) -> HandModel:
        """Load a URDF (text, or a path object), with its mimic joints, and add a chain per tip.

        Args:
            source: URDF text (a ``str``) or the path of a URDF file.
            tips: ``{chain name: tip frame}``, or tip frames (each chain named after its
                tip); every chain from the model root, nothing held.
            mimic: ``{joint: (master, multiplier, offset)}`` replacing ``<mimic>`` tags.

        Raises:
            URDFFileError, URDFParseError, URDFMimicError, URDFValidationError: see
                :func:`hand_design.sources.urdf.load_urdf`.

        """
        src = load_urdf(source, mimic=mimic)
        hand = cls(src.model, urdf=src.text, couplings=src.couplings, broken=src.broken, path=src.path)
        named = dict(tips) if isinstance(tips, Mapping) else {t: t for t in tips}
        for name, frame in named.items():
            hand.add_chain(name, frame)
        return hand

    @classmethod
    def load(
        cls, path: str | os.PathLike[str], *, mimic: Mapping[str, tuple[str, float, float]] | None = None
    ) -> HandModel:
        """Load a model file: URDF (``.urdf``), or MJCF (``.xml``, ``.mjcf``).

        Raises:
            URDFFileError: The file cannot be read.
            URDFValidationError: The file is not a model Pinocchio accepts.

        """
        p = Path(path)
        if p.suffix.lower() in (".xml", ".mjcf"):
            from .sources.mjcf import load_mjcf

            return cls(load_mjcf(p), path=p)
        return cls.from_urdf(p, mimic=mimic)

    @classmethod
    def from_parameters(
        cls,
        params: HandParameters | None = None,
        *,
        urdf: str | None = None,
        chains: tuple[str, ...] = CHAIN_NAMES,
    ) -> HandModel:
        """Build the paper's hand of ``params`` (generated through Xacro unless ``urdf`` is given).

        Args:
            params: The hand parameters (reference design when None).
            urdf: URDF text to use instead of generating it.
            chains: The chains to build; with only the thumb or only the fingers,
                the generated URDF holds just those.

        """
        import pinocchio as pin

        from .urdf import generate_urdf

        params = HandParameters() if params is None else params
        for name in chains:
            if name not in CHAIN_NAMES:
                raise UnknownChainError(name, CHAIN_NAMES)
        if urdf is None:
            urdf = generate_urdf(params, thumb="thumb" in chains, fingers=any(f in chains for f in FINGER_NAMES))
        try:
            model = pin.buildModelFromXML(urdf)
        except Exception as exc:
            raise URDFValidationError(f"Pinocchio cannot build the URDF: {exc}") from exc
        hand = cls(model, urdf=urdf)
        for name in chains:
            mask = params.thumb_flexion if name == "thumb" else params.finger_flexion
            hand.add_chain(name, f"{name}_tip", flexion=mask)
        return hand

    # ------------------------------------------------------------------ look-ups
    def frame_id(self, name: str) -> int:
        """Return the id of frame ``name``, or raise :class:`FrameNotFoundError`."""
        m = self.model
        if not m.existFrame(name):  # type: ignore[attr-defined]
            raise FrameNotFoundError(name, [f.name for f in m.frames])  # type: ignore[attr-defined]
        return int(m.getFrameId(name))  # type: ignore[attr-defined]

    def chain(self, name: str) -> Chain:
        """Return chain ``name``, or raise :class:`UnknownChainError`."""
        try:
            return self.chains[name]
        except KeyError:
            raise UnknownChainError(name, self.chains) from None

    def neutral(self) -> np.ndarray:
        """Neutral configuration of the whole model."""
        import pinocchio as pin

        return pin.neutral(self.model)

    def is_mimic(self, joint: str) -> bool:
        """Whether ``joint`` is a mimic joint (its value follows another joint)."""
        return joint in self.couplings

    def sampled_joints(self) -> tuple[str, ...]:
        """Names of the joints that can be sampled, held or given a range: one-DoF joints that are no mimic."""
        m = self.model
        return tuple(
            m.names[j] for j in range(1, m.njoints) if m.joints[j].nv == 1 and m.names[j] not in self.couplings
        )

    def joint_kind(self, joint: str) -> str:
        """``"revolute"``, ``"continuous"`` or ``"prismatic"`` of a sampled joint."""
        m = self.model
        return joint_kind(m.joints[m.getJointId(joint)])

    def joint_limits(self, joint: str) -> tuple[float, float]:
        """Limits of a sampled joint [rad or length]; +-inf for a continuous joint."""
        return _limits(self.model, int(self.model.getJointId(joint)))

    def leaf_frames(self) -> list[str]:
        """Candidate tip frames: the body frames of links no other link hangs from, in model order."""
        import pinocchio as pin

        m = self.model
        frames = list(m.frames)
        parents = {int(f.parentFrame) for f in frames}
        body = pin.FrameType.BODY
        return [f.name for i, f in enumerate(frames) if f.type == body and i not in parents and f.parentJoint != 0]

    # ------------------------------------------------------------------ poses
    def configuration(self, values: Mapping[str, float] | None = None) -> np.ndarray:
        """The model configuration with sampled joints at ``values`` (others neutral), couplings applied.

        Args:
            values: ``{sampled joint: value [rad or length]}``.

        """
        m = self.model
        q = self.neutral()
        values = dict(values or {})
        for j in range(1, m.njoints):
            name = m.names[j]
            c = self.couplings.get(name)
            if c is not None:
                if c.native:
                    continue
                v = c.scale * float(values.get(c.driver, 0.0)) + c.offset
            elif name in values:
                v = float(values[name])
            else:
                continue
            set_joint_value(m.joints[j], q, v)
        return q

    def pose(self, kind: str = "mid", values: Mapping[str, float] | None = None) -> dict[str, float]:
        """A pose inside every joint's limits, ``{sampled joint: value}``.

        Args:
            kind: ``"mid"`` (mid-range), ``"zero"`` (0 clipped into the limits),
                ``"lower"`` or ``"upper"``; continuous joints are at 0.
            values: Explicit values that override the pose.

        Raises:
            UnknownChoiceError: ``kind`` is not one of those.
            JointLimitError: An explicit value lies outside its joint's limits.

        """
        from .exceptions import UnknownChoiceError

        kinds = ("mid", "zero", "lower", "upper")
        if kind not in kinds:
            raise UnknownChoiceError("pose", kind, kinds)
        out: dict[str, float] = {}
        for name in self.sampled_joints():
            lo, hi = self.joint_limits(name)
            if not (math.isfinite(lo) and math.isfinite(hi)):
                out[name] = 0.0
            elif kind == "mid":
                out[name] = 0.5 * (lo + hi)
            elif kind == "zero":
                out[name] = min(max(0.0, lo), hi)
            else:
                out[name] = lo if kind == "lower" else hi
        for name, v in (values or {}).items():
            self.check_value(name, float(v), "pose value")
            out[name] = float(v)
        return out

    def check_value(self, joint: str, value: float, what: str = "value") -> float:
        """Return ``value`` if ``joint`` is a sampled joint and ``value`` lies within its limits.

        Raises:
            MimicJointRangeError: ``joint`` is a mimic joint.
            UnknownJointError: ``joint`` is not a sampled joint.
            JointLimitError: ``value`` is outside the joint's limits.

        """
        self.check_sampled(joint, what)
        lo, hi = self.joint_limits(joint)
        tol = 1e-12 * max(1.0, abs(lo), abs(hi)) if math.isfinite(lo) and math.isfinite(hi) else 0.0
        if not math.isfinite(value) or value < lo - tol or value > hi + tol:
            if self.joint_kind(joint) == "prismatic":
                raise InvalidParameterError(
                    f"{what} {value:g} of prismatic joint {joint!r} is outside its limits [{lo:g}, {hi:g}]"
                )
            raise JointLimitError(joint, value, lo, hi, what)
        return value

    def check_sampled(self, joint: str, what: str = "value") -> None:
        """Raise unless ``joint`` is a sampled joint (one-DoF, no mimic); ``what`` names the use in the message."""
        if joint in self.couplings:
            raise MimicJointRangeError(joint, self.couplings[joint].driver, what)
        if joint not in self.sampled_joints():
            raise UnknownJointError(joint, self.sampled_joints())

    # ------------------------------------------------------------------ chains
    def add_chain(
        self,
        name: str,
        tip: str,
        *,
        base: str | None = None,
        hold: Mapping[str, float] | None = None,
        ranges: Mapping[str, tuple[float, float]] | None = None,
        tip_offset: Sequence[float] | None = None,
        flexion: Sequence[bool] | None = None,
    ) -> Chain:
        """Build a chain with :meth:`make_chain` (same arguments) and register it under ``name``."""
        chain = self.make_chain(name, tip, base=base, hold=hold, ranges=ranges, tip_offset=tip_offset, flexion=flexion)
        self.chains[name] = chain
        return chain

    def make_chain(
        self,
        name: str,
        tip: str,
        *,
        base: str | None = None,
        hold: Mapping[str, float] | None = None,
        ranges: Mapping[str, tuple[float, float]] | None = None,
        tip_offset: Sequence[float] | None = None,
        flexion: Sequence[bool] | None = None,
    ) -> Chain:
        """The chain from frame ``base`` (the model root when None) to a point of frame ``tip``.

        Every joint on the path is sampled over its range, except held joints;
        a mimic joint follows its driver, which is sampled (even off the path).

        Args:
            name: Chain name.
            tip: Tip frame name.
            base: Frame positions are expressed in; only joints below it are on the path.
            hold: ``{sampled joint: value}`` held fixed [rad, or length for prismatic
                joints]: removed from the grid and from the Jacobian.
            ranges: ``{sampled joint: (lower, upper)}`` sampled instead of its limits
                (within them; needed for continuous joints).
            tip_offset: The tip point in the tip frame (its origin when None).
            flexion: Flexion/extension mask of the sampled joints (all True when None).

        Raises:
            FrameNotFoundError: ``tip`` or ``base`` is not a frame of the model.
            ChainStructureError: ``base`` is not an ancestor of ``tip``, or a joint of
                the path has more than one degree of freedom.
            NoActuatedJointError: No joint between ``base`` and ``tip`` is sampled.
            UnknownJointError: A hold or range names a joint that is not a sampled joint.
            MimicJointRangeError: A hold or range names a mimic joint.
            URDFMimicError: The path has a joint with a broken mimic tag that is not held.
            InvalidJointRangeError: A range is reversed or not finite.
            JointLimitError: A held value or a range end is outside the joint's limits.
            MissingJointRangeError: A sampled continuous joint has no range.

        """
        m = self.model
        fid = self.frame_id(tip)
        bid = 0 if base is None else self.frame_id(base)
        base_name = m.frames[bid].name
        jb = int(m.frames[bid].parentJoint)
        support: list[int] = []
        joint = int(m.frames[fid].parentJoint)
        while joint != 0:
            support.append(joint)
            joint = int(m.parents[joint])
        support.reverse()
        if jb != 0 and jb not in support:
            raise ChainStructureError(
                f"chain {name!r}: base frame {base_name!r} is not an ancestor of tip frame {tip!r} "
                f"(it hangs from joint {m.names[jb]!r}, which does not move {tip!r})"  # type: ignore[attr-defined]
            )
        path_ids = support[support.index(jb) + 1 :] if jb != 0 else support
        where = "the root" if base is None else f"base frame {base_name!r}"
        if not path_ids:
            raise NoActuatedJointError(name, tip, where)

        holds = {}
        for joint_name, value in (hold or {}).items():
            holds[joint_name] = self.check_value(joint_name, float(value), "held value")
        above = {m.names[j] for j in support[: len(support) - len(path_ids)]}

        drivers: list[int] = []
        path: list[PathJoint] = []
        for j in path_ids:
            jm = m.joints[j]
            jname = m.names[j]
            native_mimic = jm.shortname() == MIMIC
            if jm.nv != 1 and not native_mimic:
                raise ChainStructureError(
                    f"chain {name!r}: joint {jname!r} ({jm.shortname()}) has {jm.nv} DoF; "
                    "only one-DoF joints are supported"
                )
            if jname in self.broken and jname not in holds:
                raise URDFMimicError(
                    jname,
                    f"{self.broken[jname]}; fix the tag (--mimic {jname}=MASTER:MULTIPLIER:OFFSET, "
                    f"mimic={{{jname!r}: (master, multiplier, offset)}}) or hold the joint (--hold {jname}=DEG, "
                    f"hold={{{jname!r}: value}})",
                )
            c = self.couplings.get(jname)
            driver_name, scale, offset, native = (
                (c.driver, c.scale, c.offset, c.native) if c is not None else (jname, 1.0, 0.0, False)
            )
            if driver_name in holds or driver_name in above:
                value = holds.get(driver_name, 0.0)
                path.append(PathJoint(j, jname, -1, scale, offset, native, value))
                continue
            d = int(m.getJointId(driver_name))
            if m.joints[d].nv != 1:  # type: ignore[attr-defined]
                raise ChainStructureError(
                    f"chain {name!r}: joint {jname!r} mimics {driver_name!r}, which is not a one-DoF joint"
                )
            if d not in drivers:
                drivers.append(d)
            path.append(PathJoint(j, jname, drivers.index(d), scale, offset, native))
        if not drivers:
            raise NoActuatedJointError(name, tip, where)
        driver_names = [m.names[d] for d in drivers]  # type: ignore[attr-defined]

        ranges = dict(ranges or {})
        lower, upper, missing = [], [], []
        for joint_name in ranges:
            self.check_sampled(joint_name, "range")
        for d, dname in zip(drivers, driver_names):
            lo, hi = _limits(m, d)
            if dname in ranges:
                lo, hi = _check_range(dname, ranges[dname])
                self.check_value(dname, lo, "range lower end")
                self.check_value(dname, hi, "range upper end")
            elif not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
                missing.append(dname)
            lower.append(lo)
            upper.append(hi)
        if missing:
            raise MissingJointRangeError(missing)

        mask = tuple(bool(b) for b in flexion) if flexion is not None else (True,) * len(drivers)
        if len(mask) != len(drivers):
            raise ChainStructureError(
                f"chain {name!r} has {len(drivers)} sampled joints but its flexion mask has {len(mask)} entries"
            )
        moving = [p for p in path if not p.held]
        frame = m.frames[fid]
        offset_vec = np.zeros(3) if tip_offset is None else np.asarray(tip_offset, dtype=np.float64).reshape(3)
        if not np.all(np.isfinite(offset_vec)):
            raise InvalidParameterError(f"tip offset {list(offset_vec)} of frame {tip!r} must be finite")
        point = frame.placement.act(offset_vec) if tip_offset is not None else frame.placement.translation
        base_rot = base_trans = None
        if bid != 0:
            inv = m.frames[bid].placement.inverse()
            if not inv.isIdentity():
                base_rot = tuple(tuple(float(x) for x in row) for row in np.asarray(inv.rotation))
                base_trans = tuple(float(x) for x in np.asarray(inv.translation))
        return Chain(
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
            distal=moving[-1].axis,
            path=tuple(path),
            kinds=tuple(joint_kind(m.joints[d]) for d in drivers),
            tip_point=_xyz(point),
            tip_offset=_xyz(offset_vec),
            base_frame=base_name,
            base_frame_id=bid,
            base_rotation=base_rot,
            base_translation=base_trans,
            held=tuple(holds.items()),
        )

    def tip_position(self, chain: Chain, values: Mapping[str, float] | None = None) -> np.ndarray:
        """Position (3,) of ``chain``'s tip point in its base frame, at the configuration of ``values``.

        Held joints take their held values; joints not in ``values`` are neutral.
        """
        import pinocchio as pin

        m = self.model
        vals = dict(values or {})
        vals.update(dict(chain.held))
        q = self.configuration(vals)
        data = m.createData()
        pin.framesForwardKinematics(m, data, q)
        world = data.oMf[chain.tip_frame_id].act(np.asarray(chain.tip_offset))
        base = data.oMf[chain.base_frame_id]
        return np.asarray(base.actInv(world))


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
        raise ValueError(f"joint with nq={nq} is not a one-DoF joint")


def _xyz(vector: np.ndarray) -> tuple[float, float, float]:
    """The three coordinates of a 3-vector as floats."""
    x, y, z = np.asarray(vector)
    return float(x), float(y), float(z)


def _check_range(joint: str, value: tuple[float, float]) -> tuple[float, float]:
    # ``value`` comes from a caller's mapping, unchecked at run time: anything but a pair of numbers is rejected.
    try:
        lo_raw, hi_raw = value
        lo, hi = float(lo_raw), float(hi_raw)  # type: ignore[has-type]
    except (TypeError, ValueError):
        raise InvalidParameterError(
            f"range of joint {joint!r} must be a pair (lower, upper) of numbers, not {value!r}"
        ) from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
        raise InvalidJointRangeError(joint, lo, hi)
    return lo, hi
