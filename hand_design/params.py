"""Hand parameters: phalanx lengths, fixed geometry, finger layout, joint ranges.

All lengths are fractions of the hand length (HL = 1) and all angles are radians.
Degrees exist only in configuration files and on the command line; use
:meth:`JointRange.from_degrees` to cross that boundary.
"""

from __future__ import annotations

import itertools
import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

from .exceptions import InvalidLengthError, InvalidParameterError

#: Names of the fingers, index nearest the thumb.
FINGER_NAMES: tuple[str, ...] = ("index", "middle", "ring", "little")
#: Names of every chain of the hand, thumb first.
CHAIN_NAMES: tuple[str, ...] = ("thumb", *FINGER_NAMES)
#: Joint labels of each chain (docs/method.md, "The hand"): thumb q1..q5, fingers q2..q5.
THUMB_JOINT_LABELS: tuple[str, ...] = ("q1", "q2", "q3", "q4", "q5")
FINGER_JOINT_LABELS: tuple[str, ...] = ("q2", "q3", "q4", "q5")
#: Names of the three design lengths of each chain kind, proximal to distal.
THUMB_LENGTH_NAMES: tuple[str, ...] = ("metacarpal", "proximal", "distal")
FINGER_LENGTH_NAMES: tuple[str, ...] = ("proximal", "middle", "distal")

#: Default length tolerance on chain sums.
LENGTH_TOLERANCE = 1e-9


@dataclass(frozen=True)
class JointRange:
    """Closed range of a revolute joint.

    Attributes:
        lower: Lower limit [rad].
        upper: Upper limit [rad].

    """

    lower: float
    upper: float

    @classmethod
    def from_degrees(cls, lower_deg: float, upper_deg: float, *, joint: str = "?") -> JointRange:
        """Build a range from limits in degrees, checking them (the error quotes degrees)."""
        cls(lower_deg, upper_deg).check(f"{joint} (degrees)")
        return cls(math.radians(lower_deg), math.radians(upper_deg))

    def check(self, joint: str) -> None:
        """Raise :class:`InvalidParameterError` unless finite and lower <= upper."""
        lo, hi = self.lower, self.upper
        if not (
            isinstance(lo, numbers.Real)
            and isinstance(hi, numbers.Real)
            and math.isfinite(lo)
            and math.isfinite(hi)
            and lo <= hi
        ):
            raise invalid_range(joint, lo, hi)


def _fmt(values: Sequence[object]) -> str:
    return "(" + ", ".join(repr(v) for v in values) + ")"


def _count_error(name: str, values: Sequence[object], count: int) -> InvalidLengthError:
    return InvalidLengthError(
        name, values, "count", f"{name} lengths {_fmt(values)} have {len(values)} values; expected exactly {count}"
    )


def invalid_range(joint: str, lower: float, upper: float) -> InvalidParameterError:
    """The error of a joint range that is empty, reversed or not finite."""
    return InvalidParameterError(
        f"joint {joint} range [{lower!r}, {upper!r}] is invalid; need finite lower <= upper",
        name=joint,
        value=(lower, upper),
    )


def to_degrees(rad: float) -> float:
    """An angle [rad] in degrees for output, rounded to 12 significant digits (5.0, not 5.000000000000001)."""
    return float(f"{math.degrees(rad):.12g}")


def _deg(lo: float, hi: float) -> JointRange:
    return JointRange(math.radians(lo), math.radians(hi))


#: Thumb joint ranges q1..q5 (docs/method.md, "Joint ranges").
THUMB_RANGES: tuple[JointRange, ...] = (
    _deg(-30, 90),  # q1 opposition/reposition
    _deg(-90, 30),  # q2 flexion/extension (CMC)
    _deg(-60, 60),  # q3 adduction/abduction
    _deg(-90, 0),  # q4 flexion/extension (MCP)
    _deg(-90, 0),  # q5 flexion/extension (IP)
)
#: Finger joint ranges q2..q5 (docs/method.md, "Joint ranges").
FINGER_RANGES: tuple[JointRange, ...] = (
    _deg(-30, 30),  # q2 adduction/abduction
    _deg(-90, 30),  # q3 flexion/extension (MCP)
    _deg(-90, 0),  # q4 flexion/extension (PIP)
    _deg(-90, 0),  # q5 flexion/extension (DIP)
)
#: Which joints are flexion/extension joints (used by the sensitivity grid).
THUMB_FLEXION: tuple[bool, ...] = (False, True, False, True, True)
FINGER_FLEXION: tuple[bool, ...] = (False, True, True, True)


def parse_lengths(name: str, values: Sequence[object], count: int = 3) -> tuple[float, ...]:
    """Check and convert a sequence of lengths.

    Strings are parsed as floats (so CLI text goes through the same checks).

    Args:
        name: Chain name used in error messages.
        values: The lengths.
        count: The number of lengths expected.

    Returns:
        The lengths as a tuple of floats.

    Raises:
        InvalidLengthError: ``values`` is not a sequence of ``count`` items (rule ``count``), or an
            item is not a number (``number``), is infinite or NaN (``finite``), or is <= 0 (``positive``).

    """
    if isinstance(values, (str, bytes)) or not isinstance(values, Sequence):
        raise _count_error(name, [values], count)
    if len(values) != count:
        raise _count_error(name, values, count)
    out = []
    for v in values:
        if isinstance(v, bool):
            raise InvalidLengthError(name, values, "number", f"{name} length {v!r} is not a number")
        if isinstance(v, str):
            try:
                f = float(v)
            except ValueError:
                raise InvalidLengthError(name, values, "number", f"{name} length {v!r} is not a number") from None
        elif isinstance(v, numbers.Real):
            f = float(v)
        else:
            raise InvalidLengthError(name, values, "number", f"{name} length {v!r} is not a number")
        if not math.isfinite(f):
            raise InvalidLengthError(
                name, values, "finite", f"{name} length {f!r} is not finite; lengths must be finite numbers"
            )
        if f <= 0.0:
            raise InvalidLengthError(name, values, "positive", f"{name} length {f!r} must be > 0")
        out.append(f)
    return tuple(out)


def check_sum(name: str, lengths: Sequence[float], total: float, tol: float = LENGTH_TOLERANCE) -> None:
    """Raise :class:`InvalidLengthError` (rule ``sum``) unless ``sum(lengths)`` equals ``total`` within ``tol``."""
    try:
        s = math.fsum(lengths)
    except OverflowError:  # finite lengths whose sum is not (1e308 x 3)
        s = math.inf
    if not abs(s - total) <= tol:
        raise InvalidLengthError(
            name,
            lengths,
            "sum",
            f"{name} lengths {_fmt(lengths)} sum to {s!r}; they must sum to {total!r} (within {tol:g})",
        )


@dataclass(frozen=True)
class DesignRule:
    """Membership rule of a design set for one chain kind (docs/method.md, "Design sets").

    Attributes:
        total: Required sum of the three lengths.
        minimum: Smallest admissible length.
        ordered: Whether lengths must be non-increasing (proximal >= ... >= distal).
        step: Length grid step; designs are enumerated in integer multiples of it.

    """

    total: float
    minimum: float = 0.10
    ordered: bool = True
    step: float = 0.01

    def check(self, name: str, values: Sequence[object], tol: float = LENGTH_TOLERANCE) -> tuple[float, ...]:
        """Validate ``values`` against the rule and return them as floats.

        Raises:
            HandDesignError: Any error of :func:`parse_lengths`.
            InvalidLengthError: The lengths do not add up to ``total`` (rule ``sum``), a length
                is below ``minimum`` (``minimum``), or ``ordered`` and they increase (``order``).

        """
        lengths = parse_lengths(name, values)
        check_sum(name, lengths, self.total, tol)
        for v in lengths:
            if v < self.minimum - tol:
                raise InvalidLengthError(
                    name, lengths, "minimum", f"{name} length {v!r} is below the minimum {self.minimum!r}"
                )
        if self.ordered and any(a < b - tol for a, b in itertools.pairwise(lengths)):
            raise InvalidLengthError(
                name,
                lengths,
                "order",
                f"{name} lengths {_fmt(lengths)} are not ordered; the design set demands "
                "proximal >= middle >= distal (first >= second >= third)",
            )
        return lengths


@dataclass(frozen=True)
class FingerLayout:
    """Base offsets ``a1`` of the four fingers (an interpretation: docs/method.md, "Finger layout").

    The offset moves a finger's base along the hand frame's z axis. The default
    puts the fingers one spacing (0.18) apart, index nearest the thumb, so the
    index-to-little width is the paper's HW = 3 x 0.18 = 0.54. The layout is the
    only description of the hand's width: nothing else depends on it.
    """

    index: float = 0.00
    middle: float = 0.18
    ring: float = 0.36
    little: float = 0.54

    def __post_init__(self) -> None:
        for name in FINGER_NAMES:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(v):
                raise InvalidParameterError(f"finger layout offset {name}={v!r} must be a finite number")

    def offsets(self) -> dict[str, float]:
        """Return ``{finger: a1}`` in finger order."""
        return {name: float(getattr(self, name)) for name in FINGER_NAMES}


def _check_real(name: str, value: object, *, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        raise InvalidParameterError(f"{name}={value!r} must be a finite number")
    if positive and value <= 0:
        raise InvalidParameterError(f"{name}={value!r} must be > 0")
    return float(value)


@dataclass(frozen=True)
class HandParameters:
    """Every parameter of the five-chain hand.

    Attributes:
        thumb: Thumb (metacarpal a2', proximal a4', distal a5') lengths.
        finger: Finger (proximal a3, middle a4, distal a5) lengths, shared by
            index, middle, ring and little.
        thumb_length: Required sum of the thumb lengths, l_t.
        finger_length: Required sum of the finger lengths, l_f.
        thumb_a0: Thumb base offset a0'.
        thumb_a1: Thumb second offset a1'.
        finger_d: Palm length d (HL = d + l_f).
        layout: Finger base offsets a1.
        thumb_ranges: Thumb joint ranges q1..q5 [rad].
        finger_ranges: Finger joint ranges q2..q5 [rad].
        thumb_flexion: Which thumb joints are flexion/extension joints.
        finger_flexion: Which finger joints are flexion/extension joints.
        length_tolerance: Tolerance on the chain sums.

    """

    thumb: tuple[float, ...] = (0.17, 0.17, 0.17)
    finger: tuple[float, ...] = (0.15, 0.15, 0.15)
    thumb_length: float = 0.51
    finger_length: float = 0.45
    thumb_a0: float = 0.10
    thumb_a1: float = 0.10
    finger_d: float = 0.55
    layout: FingerLayout = field(default_factory=FingerLayout)
    thumb_ranges: tuple[JointRange, ...] = THUMB_RANGES
    finger_ranges: tuple[JointRange, ...] = FINGER_RANGES
    thumb_flexion: tuple[bool, ...] = THUMB_FLEXION
    finger_flexion: tuple[bool, ...] = FINGER_FLEXION
    length_tolerance: float = LENGTH_TOLERANCE

    def __post_init__(self) -> None:
        tol = _check_real("length_tolerance", self.length_tolerance, positive=True)
        for name in ("thumb_length", "finger_length", "thumb_a0", "thumb_a1", "finger_d"):
            _check_real(name, getattr(self, name), positive=True)
        thumb = parse_lengths("thumb", self.thumb)
        finger = parse_lengths("finger", self.finger)
        check_sum("thumb", thumb, self.thumb_length, tol)
        check_sum("finger", finger, self.finger_length, tol)
        object.__setattr__(self, "thumb", thumb)
        object.__setattr__(self, "finger", finger)
        for label, ranges, n in (
            ("thumb", self.thumb_ranges, len(THUMB_JOINT_LABELS)),
            ("finger", self.finger_ranges, len(FINGER_JOINT_LABELS)),
        ):
            if len(ranges) != n:
                raise InvalidParameterError(f"{label}_ranges has {len(ranges)} ranges; expected {n}")
        for lab, rng in zip(THUMB_JOINT_LABELS, self.thumb_ranges):
            rng.check(f"thumb {lab}")
        for lab, rng in zip(FINGER_JOINT_LABELS, self.finger_ranges):
            rng.check(f"finger {lab}")
        if len(self.thumb_flexion) != len(THUMB_JOINT_LABELS) or len(self.finger_flexion) != len(FINGER_JOINT_LABELS):
            raise InvalidParameterError("flexion masks must have one entry per chain joint (5 thumb, 4 finger)")

    @property
    def hand_length(self) -> float:
        """Hand length HL = d + l_f."""
        return self.finger_d + self.finger_length

    def with_lengths(
        self, *, thumb: Sequence[float] | None = None, finger: Sequence[float] | None = None
    ) -> HandParameters:
        """Return a copy with other thumb and/or finger lengths."""
        return replace(
            self,
            thumb=self.thumb if thumb is None else tuple(thumb),
            finger=self.finger if finger is None else tuple(finger),
        )

    def xacro_arguments(self, *, thumb: bool = True, fingers: bool = True, visuals: bool = True) -> dict[str, str]:
        """Return the xacro mappings of ``urdf_templates/hand.urdf.xacro`` (strings).

        Args:
            thumb: Emit the thumb chain.
            fingers: Emit the four finger chains.
            visuals: Emit the links' visual geometry (a design sweep needs only the kinematics).

        """
        r = repr
        args: dict[str, str] = {
            "with_thumb": "true" if thumb else "false",
            "with_fingers": "true" if fingers else "false",
            **({} if visuals else {"visuals": "false"}),
            "thumb_a0": r(float(self.thumb_a0)),
            "thumb_a1": r(float(self.thumb_a1)),
            "thumb_metacarpal": r(self.thumb[0]),
            "thumb_proximal": r(self.thumb[1]),
            "thumb_distal": r(self.thumb[2]),
            "finger_d": r(float(self.finger_d)),
        }
        for lab, rng in zip(THUMB_JOINT_LABELS, self.thumb_ranges):
            args[f"thumb_{lab}_lower"] = r(float(rng.lower))
            args[f"thumb_{lab}_upper"] = r(float(rng.upper))
        for lab, rng in zip(FINGER_JOINT_LABELS, self.finger_ranges):
            args[f"finger_{lab}_lower"] = r(float(rng.lower))
            args[f"finger_{lab}_upper"] = r(float(rng.upper))
        for name, offset in self.layout.offsets().items():
            args[f"{name}_offset"] = r(offset)
            for part, value in zip(FINGER_LENGTH_NAMES, self.finger):
                args[f"{name}_{part}"] = r(value)
        return args
