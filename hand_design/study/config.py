"""Study configuration: the paper's defaults, loadable from and writable to TOML.

Angles are degrees in TOML (keys end in ``_deg``) and radians in the dataclasses.
The TOML document is described by one declarative schema, :data:`SCHEMA`: one
:class:`~hand_design.study.schema.Table` per TOML table, each key with its type,
its check, and the attribute it sets; a key's default is that attribute of the
default configuration. Reading (:meth:`StudyConfig.from_dict`) and writing
(:meth:`StudyConfig.to_dict`) both follow the schema, and every error names the
key (``sampling.voxel_size``) by its own class (see :mod:`hand_design.study.schema`).
"""

from __future__ import annotations

import math
import numbers
import operator
import re
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from .._io import read_bounded
from ..design_sets import DesignSpace
from ..engines import check_engine
from ..exceptions import ConfigError, InvalidParameterError, UnknownNameError
from ..grid import check_grid_size, sample_count
from ..hand_parameters import HandParameters
from ..metrics import MetricSettings
from ..orientation import MAX_BINS
from ..params import FINGER_JOINT_LABELS, FINGER_NAMES, THUMB_JOINT_LABELS, DesignRule, JointRange
from . import schema
from .schema import Key, Numbers, Pair, Table, Triple, about, distinct, dump_toml, every, non_negative, positive
from .tables import check_overlap_term

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


#: Largest configuration file read (bytes); the paper's study is 2 KiB.
MAX_CONFIG_BYTES = 2**20

#: Most weight cases of one study (``[cases]`` and ``--weights`` together).
MAX_CASES = 1000

#: Longest case name (it names ``urdf/case_<name>.urdf`` and the ``f_case_<name>`` column).
MAX_CASE_NAME = 64

_CASE_NAME = re.compile(r"[A-Za-z0-9_.-]+")


def check_case_name(name: object) -> str:
    """Return ``name`` if it can name a weight case, else raise :class:`InvalidParameterError`.

    A case name becomes part of file names (``urdf/case_<name>.urdf``) and of
    column names (``f_case_<name>``), so it is 1 to :data:`MAX_CASE_NAME` ASCII
    letters, digits, ``_``, ``.`` and ``-``, without ``..``; a name of digits is
    written as a number in ``summary.json``, so it has no leading zero.
    """
    if not isinstance(name, str):
        raise InvalidParameterError(f"case name {name!r} must be a string", name="case", value=name)
    ok = (
        len(name) <= MAX_CASE_NAME
        and _CASE_NAME.fullmatch(name) is not None
        and ".." not in name
        and name != "."
        and not (name.isdigit() and len(name) > 1 and name.startswith("0"))
    )
    if not ok:
        shown = repr(name) if len(repr(name)) <= 80 else repr(name)[:77] + "..."
        raise InvalidParameterError(
            f"case name {shown} is invalid; use 1 to {MAX_CASE_NAME} of the characters A-Z a-z 0-9 _ . - "
            "(not '.', no '..', no leading zero in a number)",
            name="case",
            value=name,
        )
    return name


def invalid_weights(case: str, weights: Sequence[object]) -> InvalidParameterError:
    """The error of weights that are not three or four finite numbers >= 0, not all zero."""
    shown = "(" + ", ".join(repr(w) for w in weights) + ")"
    return InvalidParameterError(
        f"weights {shown} of case {case!r} are invalid; need three (c1, c2, c3) or four (and c4) "
        "finite numbers >= 0, not all zero",
        name=case,
        value=tuple(weights),
    )


@dataclass(frozen=True)
class WeightCase:
    """One weighting of the objective ``f = c1 z1/z_m + c2 z2/z_w - c3 z3/z_s + c4 z2p/z_p``.

    Attributes:
        name: Case name ("1".."7" for the paper's cases).
        c1: Weight of manipulability.
        c2: Weight of workspace (volume and overlap).
        c3: Weight of (penalised) sensitivity.
        c4: Weight of the opposable overlap z2p, added to the paper's objective (0: the paper).

    """

    name: str
    c1: float
    c2: float
    c3: float
    c4: float = 0.0

    def __post_init__(self) -> None:
        check_case_name(self.name)
        ws = (self.c1, self.c2, self.c3, self.c4)
        ok = all(isinstance(w, numbers.Real) and not isinstance(w, bool) and math.isfinite(w) and w >= 0 for w in ws)
        if not ok or not any(w > 0 for w in ws):
            raise invalid_weights(self.name, ws if self.c4 != 0 else ws[:3])

    @property
    def weights(self) -> tuple[float, float, float]:
        """``(c1, c2, c3)`` (see :attr:`all_weights` for c4)."""
        return (float(self.c1), float(self.c2), float(self.c3))

    @property
    def all_weights(self) -> tuple[float, float, float, float]:
        """``(c1, c2, c3, c4)``: the weights of the objective."""
        return (float(self.c1), float(self.c2), float(self.c3), float(self.c4))

    @property
    def listed(self) -> list[float]:
        """The weights as written: ``[c1, c2, c3]``, and ``c4`` when it is not 0."""
        return list(self.all_weights if self.c4 != 0 else self.weights)


#: The seven weight cases of the paper (docs/method.md, "Weight cases"); case 1 sums to 0.99, as given.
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
    """The resolution and voxel study (docs/method.md, "Resolution study").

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
        overlap_term: The overlap term of z2: ``"z2o"`` (the paper: ``z2 = 0.5 z2w + 0.5 z2o``)
            or ``"z2p"`` (z2p replaces z2o: ``z2 = 0.5 z2w + 0.5 z2p``, ``z_w = max z2w + max z2p``).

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
    overlap_term: str = "z2o"

    def __post_init__(self) -> None:
        with about("search.overlap_term"):
            check_overlap_term(self.overlap_term)
        if self.metrics.orientation_bins == 0:
            if self.overlap_term == "z2p":
                raise ConfigError(
                    "search.overlap_term",
                    "'z2p' needs orientation bins (sampling.orientation_bins > 0): without them there is no "
                    "opposable overlap",
                )
            for c in self.cases:
                if c.c4 != 0:
                    raise ConfigError(
                        f"cases.{c.name}",
                        f"c4 = {c.c4!r} weights the opposable overlap z2p, which needs orientation bins "
                        "(sampling.orientation_bins > 0)",
                    )
        names = [c.name for c in self.cases]
        if not names:
            raise ConfigError("cases", "at least one weight case is needed")
        if len(names) > MAX_CASES:
            raise ConfigError("cases", f"{len(names)} weight cases; at most {MAX_CASES} are allowed")
        if len(set(names)) != len(names):
            twice = sorted({n for n in names if names.count(n) > 1}) if len(names) <= 100 else "some"
            raise ConfigError("cases", f"case names are not unique: {twice} appear more than once")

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
        """Return case ``name`` or raise :class:`UnknownNameError`."""
        for c in self.cases:
            if c.name == str(name):
                return c
        raise UnknownNameError("weight case", name, [c.name for c in self.cases])

    def with_weights(self, *weights: Sequence[float]) -> StudyConfig:
        """Add user weight cases ``(c1, c2, c3)`` or ``(c1, c2, c3, c4)``, named by the next free integers."""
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
        """The TOML document as nested dicts (degrees for angles), in :data:`SCHEMA` order."""
        doc: dict[str, Any] = {}
        for name, table in SCHEMA.items():
            node = doc
            for part in name.split("."):
                node = node.setdefault(part, {})
            if table.entries is not None:  # [cases]
                node.update({c.name: c.listed for c in self.cases})
                continue
            owner = operator.attrgetter(table.owner)(self) if table.owner else self
            for key, spec in table.keys.items():
                node[key] = spec.dump(getattr(owner, spec.attr))
        return doc

    def to_toml(self) -> str:
        """The configuration as TOML text."""
        header = (
            "# hand_design study configuration (defaults: the paper's study).\n"
            "# Lengths are fractions of the hand length; angles are degrees.\n"
        )
        return header + dump_toml(self.to_dict())

    @classmethod
    def from_toml(cls, text: str, *, source: str = "<string>") -> StudyConfig:
        """Parse TOML text; unknown keys, wrong types and impossible values name the key."""
        return cls.from_dict(parse_toml(text, source))

    @classmethod
    def from_file(cls, path: str | Path) -> StudyConfig:
        """Load a TOML file (UTF-8, at most :data:`MAX_CONFIG_BYTES` bytes).

        Raises:
            ConfigError: The file cannot be read, is too large, is not UTF-8 text or
                not TOML (naming the file), or a key is invalid (naming the key).

        """
        return cls.from_toml(read_config_text(path), source=str(path))

    @classmethod
    def from_dict(cls, doc: Mapping[str, Any]) -> StudyConfig:
        """Build from nested dicts as :meth:`to_dict` gives them; missing keys take the defaults.

        Raises:
            ConfigError: A key or table is not in :data:`SCHEMA`.
            ConfigError: A value has the wrong type.
            ConfigError: A value fails its check, or the values do not fit
                together (named by their table: ``hand``, ``designs``, ...).

        """
        base = cls()
        sets = schema.read(SCHEMA, doc)
        cases = base.cases
        if "cases" in doc:
            if len(sets["cases"]) > MAX_CASES:
                raise ConfigError("cases", f"{len(sets['cases'])} weight cases; at most {MAX_CASES} are allowed")
            cases = tuple(_weight_case(name, w) for name, w in sets["cases"].items())
        with about("hand.layout"):
            layout = replace(base.hand.layout, **sets["hand.layout"])
        with about("hand"):
            hand = replace(base.hand, layout=layout, **sets["hand"])
        with about("sampling"):
            metrics = replace(base.metrics, **sets["metrics"])
        with about("resolution"):
            resolution = replace(base.resolution, **sets["resolution"])
        with about("designs"):
            config = replace(base, hand=hand, metrics=metrics, resolution=resolution, cases=cases, **sets[""])
        config._check_steps()
        config._check_resolution()
        config._check_design_sets()
        return config

    def _check_steps(self) -> None:
        """Each chain's joint step divides each of its joint ranges."""
        h, m = self.hand, self.metrics
        for chain, key, step, ranges in (
            ("thumb", "thumb_step_deg", m.thumb_step, h.thumb_ranges),
            ("finger", "finger_step_deg", m.finger_step, h.finger_ranges),
        ):
            with about(f"sampling.{key}"):
                _check_grid(chain, ranges, step, m.max_configurations)

    def _check_resolution(self) -> None:
        """The resolution study's reference lengths fit the hand, and its steps divide both chains' ranges."""
        h, res = self.hand, self.resolution
        with about("resolution.thumb"):
            h.with_lengths(thumb=res.thumb)
        with about("resolution.finger"):
            h.with_lengths(finger=res.finger)
        with about("resolution.joint_steps_deg"):
            for step in res.joint_steps:
                _check_grid("thumb", h.thumb_ranges, step, self.metrics.max_configurations)
                _check_grid("finger", h.finger_ranges, step, self.metrics.max_configurations)

    def _check_design_sets(self) -> None:
        """Both design sets can be enumerated and are not empty."""
        for label in ("design", "normalisation"):
            with about("designs"):
                space = self.design_space() if label == "design" else self.normalisation_space()
            if not space.thumb or not space.finger:
                raise ConfigError(
                    "designs.minimum",
                    f"the {label} set is empty ({len(space.thumb)} thumb, {len(space.finger)} finger designs) "
                    f"with minimum {self.minimum!r}",
                )


def _check_grid(chain: str, ranges: Sequence[JointRange], step: float, max_configurations: int) -> None:
    """``step`` divides each of the chain's joint ranges, and its joint grid is within ``max_configurations``."""
    counts = [sample_count(r.lower, r.upper, step, joint=f"{chain} joint {i + 1}") for i, r in enumerate(ranges)]
    check_grid_size(counts, max_configurations)


# ---------------------------------------------------------------------- the schema


def _ranges_of(chain: str, labels: tuple[str, ...]) -> Callable[[Any], None]:
    """Check: each ``[lower, upper]`` pair (degrees) of the joints ``labels`` has lower <= upper."""

    def check(value: Any) -> None:
        for label, (lo, hi) in zip(labels, value):
            JointRange(lo, hi).check(f"{chain} {label} (degrees)")

    return check


def _joint_ranges(pairs: tuple[Pair, ...]) -> tuple[JointRange, ...]:
    return tuple(JointRange(lo, hi) for lo, hi in pairs)


def _range_pairs(ranges: tuple[JointRange, ...]) -> tuple[Pair, ...]:
    return tuple((r.lower, r.upper) for r in ranges)


def _three_or_four(weights: tuple[float, ...]) -> None:
    """Check: 3 weights (c1, c2, c3) or 4 (and c4)."""
    if len(weights) not in (3, 4):
        raise InvalidParameterError(
            f"{list(weights)!r} must be 3 numbers (c1, c2, c3) or 4 (c1, c2, c3, c4)", name="weights", value=weights
        )


def _orientation_bins(count: float) -> None:
    """Check: 0 (no orientation bins) or a whole number in [2, MAX_BINS]."""
    if count != 0 and not (count.is_integer() and 2 <= count <= MAX_BINS):
        raise InvalidParameterError(
            f"{count!r} must be 0 (no orientation bins) or a whole number in [2, {MAX_BINS}]",
            name="orientation_bins",
            value=count,
        )


def _opposition_deg(angle: float) -> None:
    """Check: an opposition tolerance in [0, 180] degrees."""
    if not 0 <= angle <= 180:
        raise InvalidParameterError(f"{angle!r} must be in [0, 180] degrees", name="opposition", value=angle)


ThumbRanges = tuple[Pair, Pair, Pair, Pair, Pair]
FingerRanges = tuple[Pair, Pair, Pair, Pair]

#: The TOML document, table by table, in the order :meth:`StudyConfig.to_toml` writes them.
#: Owners: ``hand`` (HandParameters), ``hand.layout`` (FingerLayout), ``metrics``
#: (MetricSettings), ``resolution`` (ResolutionConfig), ``""`` (StudyConfig), ``cases``.
SCHEMA: dict[str, Table] = {
    "hand": Table(
        "hand",
        {
            "thumb_length": Key("thumb_length", float, positive),
            "finger_length": Key("finger_length", float, positive),
            "thumb_a0": Key("thumb_a0", float, positive),
            "thumb_a1": Key("thumb_a1", float, positive),
            "finger_d": Key("finger_d", float, positive),
            "reference_thumb": Key("thumb", Triple),
            "reference_finger": Key("finger", Triple),
        },
    ),
    "hand.layout": Table("hand.layout", {f: Key(f, float) for f in FINGER_NAMES}),
    "hand.joint_ranges_deg": Table(
        "hand",
        {
            "thumb": Key(
                "thumb_ranges", ThumbRanges, _ranges_of("thumb", THUMB_JOINT_LABELS), True, _joint_ranges, _range_pairs
            ),
            "finger": Key(
                "finger_ranges",
                FingerRanges,
                _ranges_of("finger", FINGER_JOINT_LABELS),
                True,
                _joint_ranges,
                _range_pairs,
            ),
        },
    ),
    "hand.flexion": Table(
        "hand",
        {
            "thumb": Key("thumb_flexion", tuple[bool, bool, bool, bool, bool]),
            "finger": Key("finger_flexion", tuple[bool, bool, bool, bool]),
        },
    ),
    "designs": Table(
        "",
        {
            "length_step": Key("length_step", float, positive),
            "minimum": Key("minimum", float, positive),
            "design_ordered": Key("design_ordered", bool),
            "normalisation_ordered": Key("normalisation_ordered", bool),
        },
    ),
    "sampling": Table(
        "metrics",
        {
            "thumb_step_deg": Key("thumb_step", float, positive, degrees=True),
            "finger_step_deg": Key("finger_step", float, positive, degrees=True),
            "voxel_size": Key("voxel_size", float, positive),
            "voxel_eps": Key("eps", float, non_negative),
            "sensitivity_hold_deg": Key("sensitivity_hold", float, degrees=True),
            "first_joint_invariance": Key("first_joint_invariance", bool),
            "engine": Key("engine", str, check_engine),
            "orientation_bins": Key("orientation_bins", float, _orientation_bins, make=int),
            "opposition_deg": Key("opposition", float, _opposition_deg, degrees=True),
        },
    ),
    "search": Table(
        "",
        {
            "tie_tolerance": Key("tie_tolerance", float, non_negative),
            "overlap_term": Key("overlap_term", str, check_overlap_term),
        },
    ),
    "cases": Table("cases", entries=Key("weights", Numbers, _three_or_four)),
    "resolution": Table(
        "resolution",
        {
            "voxel_sizes": Key("voxel_sizes", Numbers, every(positive, distinct)),
            "joint_steps_deg": Key("joint_steps", Numbers, every(positive, distinct), degrees=True),
            "tolerance": Key("tolerance", float, non_negative),
            "thumb": Key("thumb", Triple),
            "finger": Key("finger", Triple),
        },
    ),
}


def _weight_case(name: str, weights: tuple[float, ...]) -> WeightCase:
    with about(f"cases.{name}"):
        return WeightCase(str(name), *weights)


def parse_toml(text: str, source: str = "<string>") -> dict[str, Any]:
    """The TOML document of ``text``, or a :class:`ConfigError` naming ``source``."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(None, f"{source}: not valid TOML: {exc}") from exc
    except RecursionError:
        raise ConfigError(None, f"{source}: arrays or inline tables are nested too deeply") from None


def read_config_text(path: str | Path) -> str:
    """The text of a configuration file (UTF-8, at most :data:`MAX_CONFIG_BYTES`), or a ConfigError naming it."""
    name = repr(str(path))
    try:
        data = read_bounded(path, MAX_CONFIG_BYTES)
    except OSError as exc:
        raise ConfigError(None, f"cannot read config {name}: {exc.strerror or exc}") from exc
    except ValueError:
        raise ConfigError(
            None, f"config {name} is larger than {MAX_CONFIG_BYTES // 1024} KiB; a study configuration is a few KiB"
        ) from None
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ConfigError(
            None, f"config {name} is not UTF-8 text (byte 0x{data[exc.start]:02x} at offset {exc.start})"
        ) from None
