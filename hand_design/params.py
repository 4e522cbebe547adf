"""Hand parameters: phalanx lengths, fixed geometry, finger layout, joint ranges.

All lengths are fractions of the hand length (HL = 1) and all angles are radians.
Degrees exist only in configuration files and on the command line; use
:meth:`JointRange.from_degrees` to cross that boundary.
"""

from __future__ import annotations

import itertools
import math
import numbers
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from .exceptions import InvalidLengthError, InvalidParameterError, UnknownNameError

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
        raise InvalidParameterError(f"{name}={value!r} must be a finite number", name=name, value=value)
    if positive and value <= 0:
        raise InvalidParameterError(f"{name}={value!r} must be > 0", name=name, value=value)
    return float(value)


#: The six fields of a :class:`Mount`: translation (lengths), then roll, pitch, yaw [rad].
MOUNT_FIELDS: tuple[str, ...] = ("dx", "dy", "dz", "roll", "pitch", "yaw")


@dataclass(frozen=True)
class Mount:
    """A change of a chain's base pose (docs/method.md, "Template arguments beyond the paper").

    The whole chain turns by R = Rz(yaw) Ry(pitch) Rx(roll) (URDF's rpy
    convention, about the axes of the hand frame O) about its base point p (see
    :meth:`HandParameters.base_point`), then moves by (dx, dy, dz) in O:
    ``T = Trans(d) Trans(p) R Trans(-p)`` premultiplies the chain's DH product.

    Attributes:
        dx, dy, dz: Translation in the hand frame [fractions of HL].
        roll, pitch, yaw: Rotation angles [rad].

    """

    dx: float = 0.0
    dy: float = 0.0
    dz: float = 0.0
    roll: float = 0.0
    pitch: float = 0.0
    yaw: float = 0.0

    def __post_init__(self) -> None:
        for name in MOUNT_FIELDS:
            object.__setattr__(self, name, _check_real(name, getattr(self, name)))

    @property
    def is_identity(self) -> bool:
        """Whether all six fields are zero (the chain keeps the paper's base pose)."""
        return all(getattr(self, name) == 0.0 for name in MOUNT_FIELDS)

    def rotation(self) -> np.ndarray:
        """R = Rz(yaw) Ry(pitch) Rx(roll) (3 x 3)."""
        cr, sr = math.cos(self.roll), math.sin(self.roll)
        cp, sp = math.cos(self.pitch), math.sin(self.pitch)
        cy, sy = math.cos(self.yaw), math.sin(self.yaw)
        return np.array(
            [
                [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                [-sp, cp * sr, cp * cr],
            ]
        )

    def transform(self, base_point: Sequence[float]) -> np.ndarray:
        """The mount ``Trans(d) Trans(p) R Trans(-p)`` about ``base_point`` p (4 x 4 homogeneous)."""
        p = np.asarray(base_point, dtype=np.float64).reshape(3)
        rot = self.rotation()
        out = np.eye(4)
        out[:3, :3] = rot
        out[:3, 3] = np.array([self.dx, self.dy, self.dz]) + p - rot @ p
        return out


def _design_parameters() -> dict[str, str]:
    out = {"finger_d": "length", "thumb_a0": "length", "thumb_a1": "length"}
    for chain in CHAIN_NAMES:
        parts = THUMB_LENGTH_NAMES if chain == "thumb" else (*FINGER_LENGTH_NAMES, "offset")
        labels = THUMB_JOINT_LABELS if chain == "thumb" else FINGER_JOINT_LABELS
        out.update({f"{chain}_{part}": "length" for part in parts})
        out.update({f"{chain}_{k}": "length" for k in MOUNT_FIELDS[:3]})
        out.update({f"{chain}_{k}": "angle" for k in MOUNT_FIELDS[3:]})
        out.update({f"{chain}_{lab}_{bound}": "angle" for lab in labels for bound in ("lower", "upper")})
    return out


#: Every design parameter of the template, ``{name: "length" | "angle"}``; the names are the xacro
#: argument names of ``urdf_templates/hand.urdf.xacro`` (angles in radians, lengths in HL).
DESIGN_PARAMETERS: dict[str, str] = _design_parameters()
#: Design parameters that must be > 0 (the others need only be finite).
_POSITIVE_PARAMETERS = frozenset(
    ["finger_d", "thumb_a0", "thumb_a1"]
    + [f"thumb_{part}" for part in THUMB_LENGTH_NAMES]
    + [f"{f}_{part}" for f in FINGER_NAMES for part in FINGER_LENGTH_NAMES]
)


def _named_items(label: str, items: object, valid: Sequence[str], kind: str) -> dict[str, object]:
    """``{name: value}`` of a tuple of (name, value) pairs (or a mapping), names checked against ``valid``."""
    pairs = items.items() if isinstance(items, Mapping) else items
    if isinstance(pairs, (str, bytes)) or not isinstance(pairs, Iterable):
        raise InvalidParameterError(f"{label} must be a tuple of (name, value) pairs, not {items!r}", name=label)
    out: dict[str, object] = {}
    for pair in pairs:
        if isinstance(pair, (str, bytes)) or not isinstance(pair, Sequence) or len(pair) != 2:
            raise InvalidParameterError(f"{label} entry {pair!r} is not a (name, value) pair", name=label)
        name, value = pair
        if name not in valid:
            raise UnknownNameError(kind, name, valid)
        if name in out:
            raise InvalidParameterError(f"{label} names {name!r} twice", name=label, value=name)
        out[name] = value
    return out


def _as_range(joint: str, value: object) -> JointRange:
    """``value`` (a :class:`JointRange` or a pair of numbers) as a checked range of ``joint``."""
    if isinstance(value, JointRange):
        rng = value
    elif isinstance(value, Sequence) and not isinstance(value, (str, bytes)) and len(value) == 2:
        rng = JointRange(value[0], value[1])
    else:
        raise InvalidParameterError(
            f"range of joint {joint} must be a JointRange or a pair (lower, upper), not {value!r}", name=joint
        )
    rng.check(joint)
    return rng


def _total(name: str, lengths: tuple[float, ...], total: float, tol: float) -> float:
    """``total``, or the sum of ``lengths`` when that is more than ``tol`` away from it (a new chain total)."""
    try:
        s = math.fsum(lengths)
    except OverflowError:  # finite lengths whose sum is not (1e308 x 3)
        s = math.inf
    if not math.isfinite(s):
        raise InvalidLengthError(
            name, lengths, "sum", f"{name} lengths {_fmt(lengths)} sum to {s!r}; need a finite sum"
        )
    return total if abs(s - total) <= tol else s


@dataclass(frozen=True)
class HandParameters:
    """Every parameter of the five-chain hand.

    Attributes:
        thumb: Thumb (metacarpal a2', proximal a4', distal a5') lengths.
        finger: Finger (proximal a3, middle a4, distal a5) lengths, shared by
            index, middle, ring and little (unless ``finger_lengths`` overrides them).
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
        finger_lengths: Per-finger overrides of ``finger``, ``((finger, lengths), ...)``; each
            length > 0, with no sum rule (a finger may have its own total).
        finger_joint_ranges: Per-finger overrides of ``finger_ranges``, ``((finger, 4 ranges), ...)``.
        mounts: Changes of the chains' base poses, ``((chain, Mount), ...)``.

    The last three are kept in a canonical form (so that equal hands compare and
    hash equal, and share their caches): in chain order, without identity mounts
    or overrides equal to the shared value; when all four fingers carry the same
    override, it moves into ``finger`` (``finger_length`` becomes its sum when that
    differs by more than the tolerance) or ``finger_ranges``.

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
    finger_lengths: tuple[tuple[str, tuple[float, ...]], ...] = ()
    finger_joint_ranges: tuple[tuple[str, tuple[JointRange, ...]], ...] = ()
    mounts: tuple[tuple[str, Mount], ...] = ()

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
        self._canonicalise(finger, tol)

    def _canonicalise(self, finger: tuple[float, ...], tol: float) -> None:
        """Check the per-finger overrides and mounts and bring them to their canonical form."""
        lengths = {
            name: parse_lengths(name, value)  # type: ignore[arg-type]
            for name, value in _named_items("finger_lengths", self.finger_lengths, FINGER_NAMES, "finger").items()
        }
        if len(lengths) == len(FINGER_NAMES) and len(set(lengths.values())) == 1:
            finger = lengths[FINGER_NAMES[0]]
            object.__setattr__(self, "finger", finger)
            object.__setattr__(self, "finger_length", _total("finger", finger, self.finger_length, tol))
            lengths = {}
        object.__setattr__(
            self,
            "finger_lengths",
            tuple((n, lengths[n]) for n in FINGER_NAMES if n in lengths and lengths[n] != finger),
        )

        ranges: dict[str, tuple[JointRange, ...]] = {}
        given = _named_items("finger_joint_ranges", self.finger_joint_ranges, FINGER_NAMES, "finger")
        for name, value in given.items():
            if isinstance(value, (str, bytes)) or not isinstance(value, Sequence) or len(value) != 4:
                raise InvalidParameterError(
                    f"finger_joint_ranges of {name} must hold 4 ranges (q2..q5), not {value!r}",
                    name=name,
                    value=value,
                )
            ranges[name] = tuple(_as_range(f"{name} {lab}", r) for lab, r in zip(FINGER_JOINT_LABELS, value))
        if len(ranges) == len(FINGER_NAMES) and len(set(ranges.values())) == 1:
            object.__setattr__(self, "finger_ranges", ranges[FINGER_NAMES[0]])
            ranges = {}
        shared = tuple(self.finger_ranges)
        object.__setattr__(
            self,
            "finger_joint_ranges",
            tuple((n, ranges[n]) for n in FINGER_NAMES if n in ranges and ranges[n] != shared),
        )

        mounts = _named_items("mounts", self.mounts, CHAIN_NAMES, "chain")
        for name, mount in mounts.items():
            if not isinstance(mount, Mount):
                raise InvalidParameterError(f"mount of {name} must be a Mount, not {mount!r}", name=name, value=mount)
        object.__setattr__(
            self,
            "mounts",
            tuple((n, m) for n in CHAIN_NAMES if isinstance(m := mounts.get(n), Mount) and not m.is_identity),
        )

    @property
    def hand_length(self) -> float:
        """Hand length HL = d + l_f."""
        return self.finger_d + self.finger_length

    def with_lengths(
        self, *, thumb: Sequence[float] | None = None, finger: Sequence[float] | None = None
    ) -> HandParameters:
        """Return a copy with other thumb and/or finger lengths.

        ``finger`` is the lengths of all four fingers: it drops any per-finger
        length override (``finger_lengths``).
        """
        return replace(
            self,
            thumb=self.thumb if thumb is None else tuple(thumb),
            finger=self.finger if finger is None else tuple(finger),
            finger_lengths=self.finger_lengths if finger is None else (),
        )

    # ------------------------------------------------------------------ per chain
    @staticmethod
    def _check_chain(chain: str) -> None:
        if chain not in CHAIN_NAMES:
            raise UnknownNameError("chain", chain, CHAIN_NAMES)

    def lengths_of(self, chain: str) -> tuple[float, ...]:
        """The three design lengths of ``chain`` (its own override, or the shared ``finger``)."""
        self._check_chain(chain)
        if chain == "thumb":
            return self.thumb
        return dict(self.finger_lengths).get(chain, self.finger)

    def ranges_of(self, chain: str) -> tuple[JointRange, ...]:
        """The joint ranges of ``chain`` [rad]: thumb q1..q5, or the finger's q2..q5."""
        self._check_chain(chain)
        if chain == "thumb":
            return tuple(self.thumb_ranges)
        return dict(self.finger_joint_ranges).get(chain, tuple(self.finger_ranges))

    def mount_of(self, chain: str) -> Mount:
        """The mount of ``chain`` (the identity :class:`Mount` when it has none)."""
        self._check_chain(chain)
        return dict(self.mounts).get(chain, Mount())

    def base_point(self, chain: str) -> tuple[float, float, float]:
        """The point of the hand frame a chain's mount turns it about, before the mount.

        The thumb's is (a0', 0, 0), where q1 sits; finger F's is (d, 0, a1_F), where q2 sits.
        """
        self._check_chain(chain)
        if chain == "thumb":
            return (float(self.thumb_a0), 0.0, 0.0)
        return (float(self.finger_d), 0.0, self.layout.offsets()[chain])

    @property
    def fingers_identical(self) -> bool:
        """Whether the four fingers differ only in their base offsets (no per-finger lengths, ranges or mounts)."""
        mounted = {name for name, _ in self.mounts}
        return not self.finger_lengths and not self.finger_joint_ranges and not (mounted & set(FINGER_NAMES))

    # ------------------------------------------------------------------ design parameters
    def value(self, name: str) -> float:
        """The value of design parameter ``name`` (:data:`DESIGN_PARAMETERS`; angles in radians).

        Raises:
            UnknownNameError: ``name`` is not a design parameter.

        """
        if name not in DESIGN_PARAMETERS:
            raise UnknownNameError("design parameter", name, sorted(DESIGN_PARAMETERS))
        if name in ("finger_d", "thumb_a0", "thumb_a1"):
            return float(getattr(self, name))
        chain, rest = name.split("_", 1)
        if rest in MOUNT_FIELDS:
            return float(getattr(self.mount_of(chain), rest))
        if rest == "offset":
            return self.layout.offsets()[chain]
        parts = THUMB_LENGTH_NAMES if chain == "thumb" else FINGER_LENGTH_NAMES
        if rest in parts:
            return float(self.lengths_of(chain)[parts.index(rest)])
        label, bound = rest.split("_")
        labels = THUMB_JOINT_LABELS if chain == "thumb" else FINGER_JOINT_LABELS
        return float(getattr(self.ranges_of(chain)[labels.index(label)], bound))

    def with_values(self, values: Mapping[str, float]) -> HandParameters:
        """A copy with the design parameters ``values`` (``{name: value}``, angles in radians).

        Thumb lengths set ``thumb_length`` to their sum (when it differs by more than
        the tolerance); a finger's lengths or range bounds become its own override,
        ``F_offset`` moves it in the layout, and a mount field changes that chain's
        :class:`Mount`. The result is canonical (see :class:`HandParameters`).

        Raises:
            UnknownNameError: A name is not a design parameter.
            InvalidParameterError: A value is not a finite number, a length or
                ``finger_d``/``thumb_a0``/``thumb_a1`` is not > 0, or a range becomes
                reversed (the error names the joint, e.g. ``little_q3``).

        """
        if not isinstance(values, Mapping):
            raise InvalidParameterError(f"design parameter values must be a mapping {{name: value}}, not {values!r}")
        checked: dict[str, float] = {}
        for name, raw in values.items():
            if name not in DESIGN_PARAMETERS:
                raise UnknownNameError("design parameter", name, sorted(DESIGN_PARAMETERS))
            checked[name] = _check_real(name, raw, positive=name in _POSITIVE_PARAMETERS)
        thumb = list(self.thumb)
        lengths = {f: list(self.lengths_of(f)) for f in FINGER_NAMES}
        ranges = {c: [[r.lower, r.upper] for r in self.ranges_of(c)] for c in CHAIN_NAMES}
        mounts = {c: {k: getattr(self.mount_of(c), k) for k in MOUNT_FIELDS} for c in CHAIN_NAMES}
        offsets = self.layout.offsets()
        changes: dict[str, object] = {}
        touched: set[tuple[str, str]] = set()
        for name, v in checked.items():
            if name in ("finger_d", "thumb_a0", "thumb_a1"):
                changes[name] = v
                continue
            chain, rest = name.split("_", 1)
            parts = THUMB_LENGTH_NAMES if chain == "thumb" else FINGER_LENGTH_NAMES
            labels = THUMB_JOINT_LABELS if chain == "thumb" else FINGER_JOINT_LABELS
            if rest in MOUNT_FIELDS:
                mounts[chain][rest] = v
                touched.add(("mount", chain))
            elif rest == "offset":
                offsets[chain] = v
                touched.add(("offset", chain))
            elif rest in parts:
                (thumb if chain == "thumb" else lengths[chain])[parts.index(rest)] = v
                touched.add(("lengths", chain))
            else:
                label, bound = rest.split("_")
                ranges[chain][labels.index(label)][0 if bound == "lower" else 1] = v
                touched.add(("ranges", chain))
        for chain in CHAIN_NAMES:
            if ("ranges", chain) in touched:
                labels = THUMB_JOINT_LABELS if chain == "thumb" else FINGER_JOINT_LABELS
                for lab, (lo, hi) in zip(labels, ranges[chain]):
                    if not lo <= hi:
                        raise invalid_range(f"{chain}_{lab}", lo, hi)
        kinds = {what for what, _ in touched}
        if ("lengths", "thumb") in touched:
            changes["thumb"] = tuple(thumb)
            changes["thumb_length"] = _total("thumb", tuple(thumb), self.thumb_length, self.length_tolerance)
        if any(what == "lengths" and c != "thumb" for what, c in touched):
            changes["finger_lengths"] = tuple((f, tuple(lengths[f])) for f in FINGER_NAMES)
        if ("ranges", "thumb") in touched:
            changes["thumb_ranges"] = tuple(JointRange(lo, hi) for lo, hi in ranges["thumb"])
        if any(what == "ranges" and c != "thumb" for what, c in touched):
            changes["finger_joint_ranges"] = tuple(
                (f, tuple(JointRange(lo, hi) for lo, hi in ranges[f])) for f in FINGER_NAMES
            )
        if "mount" in kinds:
            changes["mounts"] = tuple((c, Mount(**mounts[c])) for c in CHAIN_NAMES)
        if "offset" in kinds:
            changes["layout"] = replace(self.layout, **offsets)
        return replace(self, **changes)  # type: ignore[arg-type]

    def xacro_arguments(
        self, *, thumb: bool = True, fingers: bool | Sequence[str] = True, visuals: bool = True
    ) -> dict[str, str]:
        """Return the xacro mappings of ``urdf_templates/hand.urdf.xacro`` (strings).

        The arguments beyond the paper's (mounts, per-finger ranges, the ``fingers``
        subset) are given only when they differ from the template's defaults, so a
        hand without them has the same arguments, and URDF, as before they existed.

        Args:
            thumb: Emit the thumb chain.
            fingers: Emit the four finger chains (True), none (False), or those named
                (a sequence of finger names, or one space-separated string).
            visuals: Emit the links' visual geometry (a design sweep needs only the kinematics).

        Raises:
            UnknownNameError: ``fingers`` names a finger that does not exist.

        """
        emitted = finger_subset(fingers)
        r = repr
        args: dict[str, str] = {
            "with_thumb": "true" if thumb else "false",
            "with_fingers": "true" if emitted else "false",
            **({} if visuals else {"visuals": "false"}),
            "thumb_a0": r(float(self.thumb_a0)),
            "thumb_a1": r(float(self.thumb_a1)),
            "thumb_metacarpal": r(self.thumb[0]),
            "thumb_proximal": r(self.thumb[1]),
            "thumb_distal": r(self.thumb[2]),
            "finger_d": r(float(self.finger_d)),
        }
        if emitted and emitted != FINGER_NAMES:
            args["fingers"] = " ".join(emitted)
        for lab, rng in zip(THUMB_JOINT_LABELS, self.thumb_ranges):
            args[f"thumb_{lab}_lower"] = r(float(rng.lower))
            args[f"thumb_{lab}_upper"] = r(float(rng.upper))
        for lab, rng in zip(FINGER_JOINT_LABELS, self.finger_ranges):
            args[f"finger_{lab}_lower"] = r(float(rng.lower))
            args[f"finger_{lab}_upper"] = r(float(rng.upper))
        for name, offset in self.layout.offsets().items():
            args[f"{name}_offset"] = r(offset)
            for part, value in zip(FINGER_LENGTH_NAMES, self.lengths_of(name)):
                args[f"{name}_{part}"] = r(value)
        # Beyond the paper: only for the chains emitted, and only what differs from the defaults.
        for name, own in self.finger_joint_ranges:
            if name in emitted:
                for lab, rng in zip(FINGER_JOINT_LABELS, own):
                    args[f"{name}_{lab}_lower"] = r(float(rng.lower))
                    args[f"{name}_{lab}_upper"] = r(float(rng.upper))
        for name, mount in self.mounts:
            if name in emitted or (name == "thumb" and thumb):
                for k in MOUNT_FIELDS:
                    v = getattr(mount, k)
                    if v != 0.0:
                        args[f"{name}_{k}"] = r(v)
        return args


def finger_subset(fingers: bool | Sequence[str]) -> tuple[str, ...]:
    """The fingers ``fingers`` selects, in finger order: all (True), none (False), or those named.

    A string is a space-separated list of names (as the template's ``fingers`` argument).

    Raises:
        UnknownNameError: A name is not a finger.

    """
    if isinstance(fingers, bool):
        return FINGER_NAMES if fingers else ()
    names = fingers.split() if isinstance(fingers, str) else list(fingers)
    for name in names:
        if name not in FINGER_NAMES:
            raise UnknownNameError("finger", name, FINGER_NAMES)
    return tuple(f for f in FINGER_NAMES if f in names)
