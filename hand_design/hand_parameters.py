"""The parameters of the paper's five-chain hand (:class:`HandParameters`), and its design parameters by name."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property

from .exceptions import InvalidParameterError, UnknownNameError
from .params import (
    CHAIN_NAMES,
    FINGER_FLEXION,
    FINGER_JOINT_LABELS,
    FINGER_LENGTH_NAMES,
    FINGER_NAMES,
    FINGER_RANGES,
    LENGTH_TOLERANCE,
    MOUNT_FIELDS,
    THUMB_FLEXION,
    THUMB_JOINT_LABELS,
    THUMB_LENGTH_NAMES,
    THUMB_RANGES,
    FingerLayout,
    JointRange,
    Mount,
    as_range,
    chain_total,
    check_real,
    check_sum,
    finger_subset,
    invalid_range,
    named_pairs,
    parse_lengths,
)


def _parts(chain: str) -> tuple[str, ...]:
    return THUMB_LENGTH_NAMES if chain == "thumb" else FINGER_LENGTH_NAMES


def _labels(chain: str) -> tuple[str, ...]:
    return THUMB_JOINT_LABELS if chain == "thumb" else FINGER_JOINT_LABELS


_HAND_WIDE = ("finger_d", "thumb_a0", "thumb_a1")


def _design_parameters() -> dict[str, str]:
    out = dict.fromkeys(_HAND_WIDE, "length")
    for c in CHAIN_NAMES:
        lengths = (*_parts(c), *(("offset",) if c != "thumb" else ()), *MOUNT_FIELDS[:3])
        out.update({f"{c}_{part}": "length" for part in lengths})
        out.update({f"{c}_{k}": "angle" for k in MOUNT_FIELDS[3:]})
        out.update({f"{c}_{lab}_{bound}": "angle" for lab in _labels(c) for bound in ("lower", "upper")})
    return out


#: Every design parameter of the template, ``{name: "length" | "angle"}``; the names are the xacro
#: argument names of ``urdf_templates/hand.urdf.xacro`` (angles in radians, lengths in HL).
DESIGN_PARAMETERS: dict[str, str] = _design_parameters()
#: Design parameters that must be > 0 (the others need only be finite).
_POSITIVE_PARAMETERS = frozenset([*_HAND_WIDE, *(f"{c}_{part}" for c in CHAIN_NAMES for part in _parts(c))])


@dataclass(frozen=True)
class HandParameters:
    """Every parameter of the five-chain hand (docs/method.md, "The hand"; lengths in HL, angles in radians).

    ``finger_lengths``, ``finger_joint_ranges`` and ``mounts`` are per-chain overrides, ``((name, value), ...)``,
    kept canonical so that equal hands compare and hash equal: in chain order, without identity mounts or overrides
    equal to the shared value; four equal finger overrides move into ``finger`` (or ``finger_ranges``).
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
    collision_radius: float = 0.0  # the template's capsule radius per phalanx (0: no collision geometry)

    def __post_init__(self) -> None:
        tol = check_real("length_tolerance", self.length_tolerance, positive=True)
        if check_real("collision_radius", self.collision_radius) < 0:
            raise InvalidParameterError(f"collision_radius={self.collision_radius!r} must be >= 0 (0: no capsules)")
        for name in ("thumb_length", "finger_length", "thumb_a0", "thumb_a1", "finger_d"):
            check_real(name, getattr(self, name), positive=True)
        for kind in ("thumb", "finger"):
            lengths = parse_lengths(kind, getattr(self, kind))
            check_sum(kind, lengths, getattr(self, f"{kind}_length"), tol)
            object.__setattr__(self, kind, lengths)
            ranges, labels = getattr(self, f"{kind}_ranges"), _labels(kind)
            if len(ranges) != len(labels):
                raise InvalidParameterError(f"{kind}_ranges has {len(ranges)} ranges; expected {len(labels)}")
            for lab, rng in zip(labels, ranges):
                rng.check(f"{kind} {lab}")
        if len(self.thumb_flexion) != len(THUMB_JOINT_LABELS) or len(self.finger_flexion) != len(FINGER_JOINT_LABELS):
            raise InvalidParameterError("flexion masks must have one entry per chain joint (5 thumb, 4 finger)")
        self._canonicalise(tol)

    def _canonicalise(self, tol: float) -> None:
        """Check the per-finger overrides and mounts and bring them to their canonical form."""

        def ranges(name: str, value: object) -> tuple[JointRange, ...]:
            if isinstance(value, (str, bytes)) or not isinstance(value, Sequence) or len(value) != 4:
                raise InvalidParameterError(
                    f"finger_joint_ranges of {name} must hold 4 ranges (q2..q5), not {value!r}", name=name, value=value
                )
            return tuple(as_range(f"{name} {lab}", r) for lab, r in zip(FINGER_JOINT_LABELS, value))

        for label, shared, parse in (
            ("finger_lengths", "finger", parse_lengths),
            ("finger_joint_ranges", "finger_ranges", ranges),
        ):
            given = {
                n: parse(n, v)  # type: ignore[arg-type]
                for n, v in named_pairs(label, getattr(self, label), FINGER_NAMES, "finger").items()
            }
            if len(given) == len(FINGER_NAMES) and len(set(given.values())) == 1:
                object.__setattr__(self, shared, given[FINGER_NAMES[0]])
                given = {}
            ref = tuple(getattr(self, shared))
            object.__setattr__(self, label, tuple((n, given[n]) for n in FINGER_NAMES if given.get(n, ref) != ref))
        object.__setattr__(self, "finger_length", chain_total("finger", self.finger, self.finger_length, tol))
        mounts = named_pairs("mounts", self.mounts, CHAIN_NAMES, "chain")
        for name, mount in mounts.items():
            if not isinstance(mount, Mount):
                raise InvalidParameterError(f"mount of {name} must be a Mount, not {mount!r}", name=name, value=mount)
        kept = tuple((n, m) for n in CHAIN_NAMES if isinstance(m := mounts.get(n), Mount) and not m.is_identity)
        object.__setattr__(self, "mounts", kept)

    def with_lengths(
        self, *, thumb: Sequence[float] | None = None, finger: Sequence[float] | None = None
    ) -> HandParameters:
        """Return a copy with other thumb and/or finger lengths (``finger``: all four, dropping ``finger_lengths``)."""
        return replace(
            self,
            thumb=self.thumb if thumb is None else tuple(thumb),
            finger=self.finger if finger is None else tuple(finger),
            finger_lengths=self.finger_lengths if finger is None else (),
        )

    @staticmethod
    def _check_chain(chain: str) -> None:
        if chain not in CHAIN_NAMES:
            raise UnknownNameError("chain", chain, CHAIN_NAMES)

    def lengths_of(self, chain: str) -> tuple[float, ...]:
        """The three design lengths of ``chain`` (its own override, or the shared ``finger``)."""
        self._check_chain(chain)
        return self.thumb if chain == "thumb" else dict(self.finger_lengths).get(chain, self.finger)

    def ranges_of(self, chain: str) -> tuple[JointRange, ...]:
        """The joint ranges of ``chain`` [rad]: thumb q1..q5, or the finger's q2..q5."""
        self._check_chain(chain)
        own = tuple(self.thumb_ranges) if chain == "thumb" else tuple(self.finger_ranges)
        return dict(self.finger_joint_ranges).get(chain, own)

    def mount_of(self, chain: str) -> Mount:
        """The mount of ``chain`` (the identity :class:`Mount` when it has none)."""
        self._check_chain(chain)
        return dict(self.mounts).get(chain, Mount())

    @property
    def fingers_identical(self) -> bool:
        """Whether the four fingers differ only in their base offsets (no per-finger lengths, ranges or mounts)."""
        mounted = {name for name, _ in self.mounts}
        return not self.finger_lengths and not self.finger_joint_ranges and not (mounted & set(FINGER_NAMES))

    @cached_property
    def _value_table(self) -> dict[str, float]:
        """Every design parameter's value, computed once per (immutable) instance."""
        out = {k: float(getattr(self, k)) for k in _HAND_WIDE}
        offsets = self.layout.offsets()
        for c in CHAIN_NAMES:
            out.update(zip((f"{c}_{p}" for p in _parts(c)), self.lengths_of(c)))
            if c != "thumb":
                out[f"{c}_offset"] = offsets[c]
            out.update({f"{c}_{k}": float(getattr(self.mount_of(c), k)) for k in MOUNT_FIELDS})
            for lab, r in zip(_labels(c), self.ranges_of(c)):
                out[f"{c}_{lab}_lower"], out[f"{c}_{lab}_upper"] = float(r.lower), float(r.upper)
        return out

    def value(self, name: str) -> float:
        """The value of design parameter ``name`` (:data:`DESIGN_PARAMETERS`, radians; else UnknownNameError)."""
        if name not in DESIGN_PARAMETERS:
            raise UnknownNameError("design parameter", name, sorted(DESIGN_PARAMETERS))
        return self._value_table[name]

    def with_values(self, values: Mapping[str, float]) -> HandParameters:
        """A copy with the design parameters ``values`` (``{name: value}``, angles in radians), canonical.

        Thumb lengths set ``thumb_length`` to their sum (when it differs by more than the tolerance).

        Raises:
            UnknownNameError: A name is not a design parameter.
            InvalidParameterError: A value is not finite, a length or offset is not > 0, or a range becomes reversed.

        """
        if not isinstance(values, Mapping):
            raise InvalidParameterError(f"design parameter values must be a mapping {{name: value}}, not {values!r}")
        v = dict(self._value_table)
        for name, raw in values.items():
            if name not in DESIGN_PARAMETERS:
                raise UnknownNameError("design parameter", name, sorted(DESIGN_PARAMETERS))
            v[name] = check_real(name, raw, positive=name in _POSITIVE_PARAMETERS)
        lengths = {c: tuple(v[f"{c}_{p}"] for p in _parts(c)) for c in CHAIN_NAMES}
        ranges = {
            c: tuple(JointRange(v[f"{c}_{q}_lower"], v[f"{c}_{q}_upper"]) for q in _labels(c)) for c in CHAIN_NAMES
        }
        for c in CHAIN_NAMES:
            for q, r in zip(_labels(c), ranges[c]):
                if not r.lower <= r.upper:
                    raise invalid_range(f"{c}_{q}", r.lower, r.upper)
        return replace(
            self,
            finger_d=v["finger_d"],
            thumb_a0=v["thumb_a0"],
            thumb_a1=v["thumb_a1"],
            thumb=lengths["thumb"],
            thumb_length=chain_total("thumb", lengths["thumb"], self.thumb_length, self.length_tolerance),
            finger_lengths=tuple((f, lengths[f]) for f in FINGER_NAMES),
            thumb_ranges=ranges["thumb"],
            finger_joint_ranges=tuple((f, ranges[f]) for f in FINGER_NAMES),
            mounts=tuple((c, Mount(**{k: v[f"{c}_{k}"] for k in MOUNT_FIELDS})) for c in CHAIN_NAMES),
            layout=replace(self.layout, **{f: v[f"{f}_offset"] for f in FINGER_NAMES}),
        )

    def xacro_arguments(
        self, *, thumb: bool = True, fingers: bool | Sequence[str] = True, visuals: bool = True
    ) -> dict[str, str]:
        """Return the xacro mappings (strings) of ``urdf_templates/hand.urdf.xacro``.

        ``thumb``, ``fingers`` (all, none, or those named: a sequence or a space-separated string) and ``visuals``
        choose what is emitted (UnknownNameError: no such finger); arguments beyond the paper's are given only when
        they differ from the defaults.
        """
        emitted = finger_subset(fingers)
        v = self._value_table
        bounds = ("lower", "upper")
        args = {"with_thumb": "true" if thumb else "false", "with_fingers": "true" if emitted else "false"}
        if not visuals:
            args["visuals"] = "false"
        if self.collision_radius:
            args["collision_radius"] = repr(float(self.collision_radius))
        if emitted and emitted != FINGER_NAMES:
            args["fingers"] = " ".join(emitted)
        names = [*_HAND_WIDE, *(f"thumb_{p}" for p in THUMB_LENGTH_NAMES)]
        names += [f"thumb_{q}_{b}" for q in THUMB_JOINT_LABELS for b in bounds]
        names += [f"{f}_{p}" for f in FINGER_NAMES for p in ("offset", *FINGER_LENGTH_NAMES)]
        own = dict(self.finger_joint_ranges)
        names += [f"{f}_{q}_{b}" for f in emitted if f in own for q in FINGER_JOINT_LABELS for b in bounds]
        mounted = [c for c, _ in self.mounts if c in emitted or (c == "thumb" and thumb)]
        names += [f"{c}_{k}" for c in mounted for k in MOUNT_FIELDS if v[f"{c}_{k}"] != 0.0]
        args.update({n: repr(v[n]) for n in names})
        shared = zip(FINGER_JOINT_LABELS, self.finger_ranges)
        args.update({f"finger_{q}_{b}": repr(float(getattr(rng, b))) for q, rng in shared for b in bounds})
        return args
