"""The paper hand's names, joint ranges, finger layout, mounts and length rules, and the checks they share."""

from __future__ import annotations

import itertools
import json
import math
import numbers
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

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
    """Closed range [lower, upper] of a revolute joint [rad]."""

    lower: float
    upper: float

    def check(self, joint: str) -> None:
        """Raise :class:`InvalidParameterError` unless finite and lower <= upper."""
        lo, hi = self.lower, self.upper
        if not all(isinstance(x, numbers.Real) and math.isfinite(x) for x in (lo, hi)) or not lo <= hi:
            raise invalid_range(joint, lo, hi)


def _fmt(values: Sequence[object]) -> str:
    return "(" + ", ".join(repr(v) for v in values) + ")"


def invalid_range(joint: str, lower: float, upper: float) -> InvalidParameterError:
    """The error of a joint range that is empty, reversed or not finite."""
    return InvalidParameterError(
        f"joint {joint} range [{lower!r}, {upper!r}] is invalid; need finite lower <= upper",
        name=joint,
        value=(lower, upper),
    )


def json_text(doc: object, indent: int | None = 2) -> str:
    """JSON text of ``doc``: NaN (a value that is missing) as ``null``; an infinity is an error naming its key.

    Every JSON the package writes goes through here, so none holds the non-standard ``NaN`` or ``Infinity``.
    """

    def clean(x: object, key: str) -> object:
        if isinstance(x, float) and not math.isfinite(x):
            if math.isnan(x):
                return None
            raise InvalidParameterError(f"{key.lstrip('.')} is {x}, which JSON cannot hold; check the inputs behind it")
        if isinstance(x, Mapping):
            return {k: clean(v, f"{key}.{k}") for k, v in x.items()}
        return [clean(v, f"{key}[{i}]") for i, v in enumerate(x)] if isinstance(x, (list, tuple)) else x

    return json.dumps(clean(doc, ""), indent=indent, allow_nan=False)


def to_degrees(rad: float) -> float:
    """An angle [rad] in degrees for output, rounded to 12 significant digits (5.0, not 5.000000000000001)."""
    return float(f"{math.degrees(rad):.12g}")


def _deg(*pairs: tuple[float, float]) -> tuple[JointRange, ...]:
    return tuple(JointRange(math.radians(lo), math.radians(hi)) for lo, hi in pairs)


#: Joint ranges (docs/method.md, "Joint ranges"): thumb q1..q5, finger q2..q5.
THUMB_RANGES: tuple[JointRange, ...] = _deg((-30, 90), (-90, 30), (-60, 60), (-90, 0), (-90, 0))
FINGER_RANGES: tuple[JointRange, ...] = _deg((-30, 30), (-90, 30), (-90, 0), (-90, 0))
#: Which joints are flexion/extension joints (used by the sensitivity grid).
THUMB_FLEXION: tuple[bool, ...] = (False, True, False, True, True)
FINGER_FLEXION: tuple[bool, ...] = (False, True, True, True)


def parse_lengths(name: str, values: Sequence[object], count: int = 3) -> tuple[float, ...]:
    """``values``, ``count`` lengths of chain ``name``, as floats (strings are parsed, so CLI text is checked alike).

    InvalidLengthError names the rule broken: ``count``, ``number``, ``finite`` or ``positive``.
    """
    shown = values if isinstance(values, Sequence) and not isinstance(values, (str, bytes)) else [values]
    if shown is not values or len(values) != count:
        what = f"{name} lengths {_fmt(shown)} have {len(shown)} values; expected exactly {count}"
        raise InvalidLengthError(name, shown, "count", what)
    out = []
    for v in values:
        try:
            f = None if isinstance(v, bool) or not isinstance(v, (str, numbers.Real)) else float(v)
        except ValueError:
            f = None
        if f is None:
            raise InvalidLengthError(name, values, "number", f"{name} length {v!r} is not a number")
        if not math.isfinite(f):
            raise InvalidLengthError(
                name, values, "finite", f"{name} length {f!r} is not finite; lengths must be finite numbers"
            )
        if f <= 0.0:
            raise InvalidLengthError(name, values, "positive", f"{name} length {f!r} must be > 0")
        out.append(f)
    return tuple(out)


def _sum(lengths: Sequence[float]) -> float:
    """The exact sum of ``lengths``; infinity for finite lengths whose sum is not finite (1e308 x 3)."""
    try:
        return math.fsum(lengths)
    except OverflowError:
        return math.inf


def check_sum(name: str, lengths: Sequence[float], total: float, tol: float = LENGTH_TOLERANCE) -> None:
    """Raise :class:`InvalidLengthError` (rule ``sum``) unless ``sum(lengths)`` equals ``total`` within ``tol``."""
    s = _sum(lengths)
    if not abs(s - total) <= tol:
        raise InvalidLengthError(
            name,
            lengths,
            "sum",
            f"{name} lengths {_fmt(lengths)} sum to {s!r}; they must sum to {total!r} (within {tol:g})",
        )


@dataclass(frozen=True)
class DesignRule:
    """Membership rule of a design set for one chain kind (docs/method.md, "Design sets")."""

    total: float
    minimum: float = 0.10
    ordered: bool = True
    step: float = 0.01

    def check(self, name: str, values: Sequence[object], tol: float = LENGTH_TOLERANCE) -> tuple[float, ...]:
        """``values`` as floats, checked against the rule (:class:`InvalidLengthError` naming the rule broken)."""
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


def check_real(name: str, value: object, *, positive: bool = False) -> float:
    """``value`` as a float, or :class:`InvalidParameterError` unless a finite number (> 0 when ``positive``)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        raise InvalidParameterError(f"{name}={value!r} must be a finite number", name=name, value=value)
    if positive and value <= 0:
        raise InvalidParameterError(f"{name}={value!r} must be > 0", name=name, value=value)
    return float(value)


def chain_total(name: str, lengths: tuple[float, ...], total: float, tol: float) -> float:
    """``total``, or the sum of ``lengths`` when that is more than ``tol`` away from it (a new chain total)."""
    s = _sum(lengths)
    if not math.isfinite(s):
        raise InvalidLengthError(
            name, lengths, "sum", f"{name} lengths {_fmt(lengths)} sum to {s!r}; need a finite sum"
        )
    return total if abs(s - total) <= tol else s


def named_pairs(label: str, items: object, valid: Sequence[str], kind: str) -> dict[str, object]:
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


def as_range(joint: str, value: object) -> JointRange:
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


def finger_subset(fingers: bool | Sequence[str]) -> tuple[str, ...]:
    """The fingers ``fingers`` selects, in order: all (True), none (False), or those named (UnknownNameError if not)."""
    if isinstance(fingers, bool):
        return FINGER_NAMES if fingers else ()
    names = fingers.split() if isinstance(fingers, str) else list(fingers)
    for name in names:
        if name not in FINGER_NAMES:
            raise UnknownNameError("finger", name, FINGER_NAMES)
    return tuple(f for f in FINGER_NAMES if f in names)


@dataclass(frozen=True)
class FingerLayout:
    """Base offsets ``a1`` of the four fingers along the hand frame's z axis (docs/method.md, "Finger layout")."""

    index: float = 0.00
    middle: float = 0.18
    ring: float = 0.36
    little: float = 0.54

    def __post_init__(self) -> None:
        for name in FINGER_NAMES:
            check_real(f"finger layout offset {name}", getattr(self, name))

    def offsets(self) -> dict[str, float]:
        """Return ``{finger: a1}`` in finger order."""
        return {name: float(getattr(self, name)) for name in FINGER_NAMES}


#: The six fields of a :class:`Mount`: translation (lengths), then roll, pitch, yaw [rad].
MOUNT_FIELDS: tuple[str, ...] = ("dx", "dy", "dz", "roll", "pitch", "yaw")


@dataclass(frozen=True)
class Mount:
    """A change of a chain's base pose (docs/method.md, "Template arguments beyond the paper")."""

    dx: float = 0.0
    dy: float = 0.0
    dz: float = 0.0
    roll: float = 0.0
    pitch: float = 0.0
    yaw: float = 0.0

    def __post_init__(self) -> None:
        for name in MOUNT_FIELDS:
            object.__setattr__(self, name, check_real(name, getattr(self, name)))

    @property
    def is_identity(self) -> bool:
        """Whether all six fields are zero (the chain keeps the paper's base pose)."""
        return all(getattr(self, name) == 0.0 for name in MOUNT_FIELDS)
