"""Study configuration: the paper's defaults, loadable from and writable to TOML.

Angles are degrees in TOML (keys end in ``_deg``) and radians in the dataclasses.
"""

from __future__ import annotations

import math
import numbers
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from ..design_sets import DesignSpace
from ..exceptions import (
    ConfigFileError,
    ConfigTypeError,
    ConfigValueError,
    HandDesignError,
    InvalidWeightsError,
    UnknownCaseError,
    UnknownConfigKeyError,
)
from ..metrics import MetricSettings
from ..params import FINGER_NAMES, DesignRule, FingerLayout, HandParameters, JointRange, to_degrees

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


@dataclass(frozen=True)
class WeightCase:
    """One weighting of the objective ``f = c1 z1/z_m + c2 z2/z_w - c3 z3/z_s``.

    Attributes:
        name: Case name ("1".."7" for the paper's cases).
        c1: Weight of manipulability.
        c2: Weight of workspace (volume and overlap).
        c3: Weight of (penalised) sensitivity.

    """

    name: str
    c1: float
    c2: float
    c3: float

    def __post_init__(self) -> None:
        ws = (self.c1, self.c2, self.c3)
        ok = all(isinstance(w, numbers.Real) and not isinstance(w, bool) and math.isfinite(w) and w >= 0 for w in ws)
        if not ok or not any(w > 0 for w in ws):
            raise InvalidWeightsError(self.name, ws)

    @property
    def weights(self) -> tuple[float, float, float]:
        """``(c1, c2, c3)``."""
        return (float(self.c1), float(self.c2), float(self.c3))


#: The seven weight cases of the paper (SPEC section 6); case 1 sums to 0.99, as given.
PAPER_CASES: tuple[WeightCase, ...] = (
    WeightCase("1", 0.33, 0.33, 0.33),
    WeightCase("2", 0.8, 0.1, 0.1),
    WeightCase("3", 0.1, 0.8, 0.1),
    WeightCase("4", 0.1, 0.1, 0.8),
    WeightCase("5", 0.4, 0.4, 0.2),
    WeightCase("6", 0.4, 0.2, 0.4),
    WeightCase("7", 0.2, 0.4, 0.4),
)


@dataclass(frozen=True)
class ResolutionConfig:
    """The resolution and voxel study (SPEC section 7).

    Attributes:
        voxel_sizes: Voxel edges to tabulate.
        joint_steps: Joint steps [rad], coarse to fine.
        tolerance: A step is adequate when its volume is within this fraction of the next finer step's.
        thumb: Reference thumb lengths.
        finger: Reference finger lengths.

    """

    voxel_sizes: tuple[float, ...] = (0.05, 0.025, 0.01, 0.005)
    joint_steps: tuple[float, ...] = tuple(math.radians(s) for s in (30, 15, 10, 6, 5, 3, 2))
    tolerance: float = 0.02
    thumb: tuple[float, ...] = (0.17, 0.17, 0.17)
    finger: tuple[float, ...] = (0.15, 0.15, 0.15)


@dataclass(frozen=True)
class StudyConfig:
    """Everything the study depends on, with the paper's defaults.

    Attributes:
        hand: Fixed hand parameters; its lengths are the reference design.
        length_step: Design length grid step.
        minimum: Smallest phalanx length of both sets.
        design_ordered: Whether the design set demands proximal >= middle >= distal.
        normalisation_ordered: Whether the normalisation set does.
        metrics: Joint steps, voxel size and engine.
        cases: Weight cases.
        tie_tolerance: Objectives within ``tie_tolerance * max(1, |f_best|)`` of the best tie.
        resolution: The resolution study.

    """

    hand: HandParameters = field(default_factory=HandParameters)
    length_step: float = 0.01
    minimum: float = 0.10
    design_ordered: bool = True
    normalisation_ordered: bool = False
    metrics: MetricSettings = field(default_factory=MetricSettings)
    cases: tuple[WeightCase, ...] = PAPER_CASES
    tie_tolerance: float = 1e-12
    resolution: ResolutionConfig = field(default_factory=ResolutionConfig)

    def __post_init__(self) -> None:
        names = [c.name for c in self.cases]
        if not names:
            raise ConfigValueError("cases", "at least one weight case is needed")
        if len(set(names)) != len(names):
            raise ConfigValueError("cases", f"case names {names} are not unique")

    def rules(self, *, ordered: bool) -> tuple[DesignRule, DesignRule]:
        """Thumb and finger rules with the given ordering."""
        h = self.hand
        return (
            DesignRule(total=h.thumb_length, minimum=self.minimum, ordered=ordered, step=self.length_step),
            DesignRule(total=h.finger_length, minimum=self.minimum, ordered=ordered, step=self.length_step),
        )

    def design_space(self) -> DesignSpace:
        """The design set (where the optimisation runs)."""
        return DesignSpace.from_rules(*self.rules(ordered=self.design_ordered))

    def normalisation_space(self) -> DesignSpace:
        """The normalisation set."""
        return DesignSpace.from_rules(*self.rules(ordered=self.normalisation_ordered))

    def case(self, name: object) -> WeightCase:
        """Return case ``name`` or raise :class:`UnknownCaseError`."""
        for c in self.cases:
            if c.name == str(name):
                return c
        raise UnknownCaseError(name, [c.name for c in self.cases])

    def with_weights(self, *weights: tuple[float, float, float]) -> StudyConfig:
        """Add user weight cases, named by the next free integers."""
        cases = list(self.cases)
        taken = {c.name for c in cases}
        n = 1
        for w in weights:
            while str(n) in taken:
                n += 1
            cases.append(WeightCase(str(n), *w))
            taken.add(str(n))
        return replace(self, cases=tuple(cases))

    # ------------------------------------------------------------------ TOML
    def to_dict(self) -> dict[str, Any]:
        """The TOML document as nested dicts (degrees for angles)."""
        h, m, r = self.hand, self.metrics, self.resolution
        return {
            "hand": {
                "thumb_length": h.thumb_length,
                "finger_length": h.finger_length,
                "thumb_a0": h.thumb_a0,
                "thumb_a1": h.thumb_a1,
                "finger_d": h.finger_d,
                "reference_thumb": list(h.thumb),
                "reference_finger": list(h.finger),
                "layout": h.layout.offsets(),
                "joint_ranges_deg": {
                    "thumb": [[to_degrees(x.lower), to_degrees(x.upper)] for x in h.thumb_ranges],
                    "finger": [[to_degrees(x.lower), to_degrees(x.upper)] for x in h.finger_ranges],
                },
                "flexion": {"thumb": list(h.thumb_flexion), "finger": list(h.finger_flexion)},
            },
            "designs": {
                "length_step": self.length_step,
                "minimum": self.minimum,
                "design_ordered": self.design_ordered,
                "normalisation_ordered": self.normalisation_ordered,
            },
            "sampling": {
                "thumb_step_deg": to_degrees(m.thumb_step),
                "finger_step_deg": to_degrees(m.finger_step),
                "voxel_size": m.voxel_size,
                "voxel_eps": m.eps,
                "sensitivity_hold_deg": to_degrees(m.sensitivity_hold),
                "first_joint_invariance": m.first_joint_invariance,
                "engine": m.engine,
            },
            "search": {"tie_tolerance": self.tie_tolerance},
            "cases": {c.name: list(c.weights) for c in self.cases},
            "resolution": {
                "voxel_sizes": list(r.voxel_sizes),
                "joint_steps_deg": [to_degrees(s) for s in r.joint_steps],
                "tolerance": r.tolerance,
                "thumb": list(r.thumb),
                "finger": list(r.finger),
            },
        }

    def to_toml(self) -> str:
        """The configuration as TOML text."""
        header = (
            "# hand_design study configuration (defaults: the paper's study).\n"
            "# Lengths are fractions of the hand length; angles are degrees.\n"
        )
        return header + _dump_toml(self.to_dict())

    @classmethod
    def from_toml(cls, text: str, *, source: str = "<string>") -> StudyConfig:
        """Parse TOML text; unknown keys, wrong types and impossible values name the key."""
        try:
            doc = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ConfigFileError(f"{source}: not valid TOML: {exc}") from exc
        return cls.from_dict(doc)

    @classmethod
    def from_file(cls, path: str | Path) -> StudyConfig:
        """Load a TOML file."""
        try:
            text = Path(path).read_text(encoding="utf-8")
        except OSError as exc:
            raise ConfigFileError(f"cannot read config {str(path)!r}: {exc.strerror or exc}") from exc
        return cls.from_toml(text, source=str(path))

    @classmethod
    def from_dict(cls, doc: Mapping[str, Any]) -> StudyConfig:
        """Build from nested dicts (missing keys take the defaults)."""
        base = cls()
        default = base.to_dict()
        _check_keys("", doc, default)
        hand_doc = _table(doc, "hand")
        _check_keys("hand", hand_doc, default["hand"])
        for sub in ("layout", "joint_ranges_deg", "flexion"):
            _check_keys(f"hand.{sub}", _table(hand_doc, sub, "hand."), default["hand"][sub])
        for sec in ("designs", "sampling", "search", "resolution"):
            _check_keys(sec, _table(doc, sec), default[sec])

        def get(sec: str, key: str, kind: str) -> Any:
            table = doc.get(sec, {}) if "." not in sec else _dig(doc, sec)
            value = table.get(key, _dig(default, sec)[key])
            return _convert(f"{sec}.{key}", value, kind)

        try:
            ranges = _dig(doc, "hand.joint_ranges_deg")
            layout_doc = _dig(doc, "hand.layout")
            flex_doc = _dig(doc, "hand.flexion")
            layout = FingerLayout(
                **{
                    f: get("hand.layout", f, "float") if f in layout_doc else getattr(FingerLayout(), f)
                    for f in FINGER_NAMES
                }
            )
            hand = HandParameters(
                thumb=get("hand", "reference_thumb", "floats3"),
                finger=get("hand", "reference_finger", "floats3"),
                thumb_length=get("hand", "thumb_length", "pos"),
                finger_length=get("hand", "finger_length", "pos"),
                thumb_a0=get("hand", "thumb_a0", "pos"),
                thumb_a1=get("hand", "thumb_a1", "pos"),
                finger_d=get("hand", "finger_d", "pos"),
                layout=layout,
                thumb_ranges=_ranges("hand.joint_ranges_deg.thumb", ranges.get("thumb"), base.hand.thumb_ranges, 5),
                finger_ranges=_ranges("hand.joint_ranges_deg.finger", ranges.get("finger"), base.hand.finger_ranges, 4),
                thumb_flexion=_bools("hand.flexion.thumb", flex_doc.get("thumb"), base.hand.thumb_flexion),
                finger_flexion=_bools("hand.flexion.finger", flex_doc.get("finger"), base.hand.finger_flexion),
            )
        except (ConfigValueError, ConfigTypeError, UnknownConfigKeyError):
            raise
        except HandDesignError as exc:
            raise ConfigValueError("hand", str(exc)) from exc
        from ..grid import sample_count
        from ..metrics import check_engine

        _build("sampling.engine", lambda: check_engine(get("sampling", "engine", "str")))
        for key, step_key, chain_ranges in (
            ("thumb", "thumb_step_deg", hand.thumb_ranges),
            ("finger", "finger_step_deg", hand.finger_ranges),
        ):
            step = math.radians(get("sampling", step_key, "pos"))
            for i, rng in enumerate(chain_ranges):
                _build(
                    f"sampling.{step_key}",
                    lambda r=rng, i=i, st=step, k=key: sample_count(r.lower, r.upper, st, joint=f"{k} joint {i + 1}"),
                )
        metrics = _build(
            "sampling",
            lambda: MetricSettings(
                thumb_step=math.radians(get("sampling", "thumb_step_deg", "pos")),
                finger_step=math.radians(get("sampling", "finger_step_deg", "pos")),
                voxel_size=get("sampling", "voxel_size", "pos"),
                eps=get("sampling", "voxel_eps", "nonneg"),
                sensitivity_hold=math.radians(get("sampling", "sensitivity_hold_deg", "float")),
                first_joint_invariance=get("sampling", "first_joint_invariance", "bool"),
                engine=get("sampling", "engine", "str"),
            ),
        )
        cases_doc = doc.get("cases", default["cases"])
        if not isinstance(cases_doc, Mapping):
            raise ConfigTypeError("cases", cases_doc, "a table of name = [c1, c2, c3]")
        cases = []
        for name, w in cases_doc.items():
            ws = _convert(f"cases.{name}", w, "floats3")
            cases.append(_build(f"cases.{name}", lambda n=name, ws=ws: WeightCase(str(n), *ws)))
        res = _build(
            "resolution",
            lambda: ResolutionConfig(
                voxel_sizes=tuple(get("resolution", "voxel_sizes", "poslist")),
                joint_steps=tuple(math.radians(s) for s in get("resolution", "joint_steps_deg", "poslist")),
                tolerance=get("resolution", "tolerance", "nonneg"),
                thumb=get("resolution", "thumb", "floats3"),
                finger=get("resolution", "finger", "floats3"),
            ),
        )
        length_step = get("designs", "length_step", "pos")
        minimum = get("designs", "minimum", "pos")
        config = _build(
            "designs",
            lambda: cls(
                hand=hand,
                length_step=length_step,
                minimum=minimum,
                design_ordered=get("designs", "design_ordered", "bool"),
                normalisation_ordered=get("designs", "normalisation_ordered", "bool"),
                metrics=metrics,
                cases=tuple(cases),
                tie_tolerance=get("search", "tie_tolerance", "nonneg"),
                resolution=res,
            ),
        )
        design = _build("designs", config.design_space)
        norm = _build("designs", config.normalisation_space)
        for label, space in (("design", design), ("normalisation", norm)):
            if not space.thumb or not space.finger:
                raise ConfigValueError(
                    "designs.minimum",
                    f"the {label} set is empty ({len(space.thumb)} thumb, {len(space.finger)} finger designs) "
                    f"with minimum {config.minimum!r}",
                )
        return config


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        import json

        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {v!r} as TOML")  # pragma: no cover


def _dump_toml(doc: Mapping[str, Any], prefix: str = "") -> str:
    """Write nested dicts of scalars and lists as TOML (tables after their scalars)."""
    lines = []
    scalars = {k: v for k, v in doc.items() if not isinstance(v, Mapping)}
    tables = {k: v for k, v in doc.items() if isinstance(v, Mapping)}
    if prefix and scalars:
        lines.append(f"\n[{prefix}]")
    for k, v in scalars.items():
        lines.append(f"{k} = {_toml_value(v)}")
    text = "\n".join(lines) + ("\n" if lines else "")
    for k, v in tables.items():
        text += _dump_toml(v, f"{prefix}.{k}" if prefix else k)
    return text


def _dig(doc: Mapping[str, Any], dotted: str) -> Mapping[str, Any]:
    node: Any = doc
    for part in dotted.split("."):
        node = node.get(part, {}) if isinstance(node, Mapping) else {}
    return node if isinstance(node, Mapping) else {}


def _table(doc: Mapping[str, Any], key: str, prefix: str = "") -> Mapping[str, Any]:
    value = doc.get(key, {})
    if not isinstance(value, Mapping):
        raise ConfigTypeError(prefix + key, value, "a table")
    return value


def _check_keys(prefix: str, doc: Mapping[str, Any], default: Mapping[str, Any]) -> None:
    if prefix == "cases":
        return
    for key in doc:
        if key not in default:
            name = f"{prefix}.{key}" if prefix else key
            raise UnknownConfigKeyError(name, list(default))


def _convert(key: str, value: Any, kind: str) -> Any:
    def num(v: Any) -> bool:
        return isinstance(v, (int, float)) and not isinstance(v, bool)

    if kind == "bool":
        if not isinstance(value, bool):
            raise ConfigTypeError(key, value, "true or false")
        return value
    if kind == "str":
        if not isinstance(value, str):
            raise ConfigTypeError(key, value, "a string")
        return value
    if kind in ("float", "pos", "nonneg"):
        if not num(value):
            raise ConfigTypeError(key, value, "a number")
        v = float(value)
        if not math.isfinite(v):
            raise ConfigValueError(key, f"{value!r} must be finite")
        if kind == "pos" and v <= 0:
            raise ConfigValueError(key, f"{value!r} must be > 0")
        if kind == "nonneg" and v < 0:
            raise ConfigValueError(key, f"{value!r} must be >= 0")
        return v
    if kind == "floats3":
        if not isinstance(value, list) or len(value) != 3 or not all(num(v) for v in value):
            raise ConfigTypeError(key, value, "a list of three numbers")
        return tuple(float(v) for v in value)
    if kind == "poslist":
        if not isinstance(value, list) or not value or not all(num(v) for v in value):
            raise ConfigTypeError(key, value, "a non-empty list of numbers")
        out = [float(v) for v in value]
        if not all(math.isfinite(v) and v > 0 for v in out):
            raise ConfigValueError(key, f"{value!r}: every entry must be a finite number > 0")
        return out
    raise AssertionError(kind)  # pragma: no cover


def _ranges(key: str, value: Any, default: tuple[JointRange, ...], n: int) -> tuple[JointRange, ...]:
    if value is None:
        return default
    if (
        not isinstance(value, list)
        or len(value) != n
        or not all(isinstance(r, list) and len(r) == 2 and all(isinstance(x, (int, float)) for x in r) for r in value)
    ):
        raise ConfigTypeError(key, value, f"a list of {n} [lower, upper] pairs in degrees")
    out = []
    for i, (lo, hi) in enumerate(value):
        try:
            out.append(JointRange.from_degrees(float(lo), float(hi), joint=f"{key}[{i}]"))
        except HandDesignError as exc:
            raise ConfigValueError(f"{key}[{i}]", str(exc)) from exc
    return tuple(out)


def _bools(key: str, value: Any, default: tuple[bool, ...]) -> tuple[bool, ...]:
    if value is None:
        return default
    if not isinstance(value, list) or len(value) != len(default) or not all(isinstance(b, bool) for b in value):
        raise ConfigTypeError(key, value, f"a list of {len(default)} booleans")
    return tuple(value)


def _build(key: str, make):  # type: ignore[no-untyped-def]
    try:
        return make()
    except (ConfigTypeError, ConfigValueError, UnknownConfigKeyError):
        raise
    except HandDesignError as exc:
        raise ConfigValueError(key, str(exc)) from exc
