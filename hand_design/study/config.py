"""Study configuration: the paper's defaults, read from and written to TOML by one schema (``config_schema``)."""

from __future__ import annotations

import math
import operator
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from ..design_sets import DesignSpace
from ..engines import default_engine
from ..exceptions import ConfigError, UnknownNameError
from ..grid import check_grid_size, sample_count
from ..hand_parameters import HandParameters
from ..params import FINGER_NAMES, DesignRule, JointRange
from ..sampling import Sampling
from . import schema
from .config_schema import SCHEMA
from .pairs import check_overlap_term
from .schema import about, dump_toml, parse_toml, read_config_text
from .weight_cases import MAX_CASES, PAPER_CASES, WeightCase, check_weights


@dataclass(frozen=True)
class ResolutionConfig:
    """The resolution and voxel study (docs/method.md, "Resolution study")."""

    voxel_sizes: tuple[float, ...] = (0.05, 0.025, 0.01, 0.005)
    joint_steps: tuple[float, ...] = tuple(math.radians(s) for s in (30, 15, 10, 6, 5, 3, 2))
    tolerance: float = 0.02
    thumb: tuple[float, ...] = (0.17, 0.17, 0.17)
    finger: tuple[float, ...] = (0.15, 0.15, 0.15)


@dataclass(frozen=True)
class StudyConfig:
    """Everything the study depends on, with the paper's defaults (``hand``'s lengths are the reference design).

    Objectives within ``tie_tolerance * max(1, |f_best|)`` of the best tie; ``overlap_term`` is ``"z2o"`` or ``"z2p"``.
    """

    hand: HandParameters = field(default_factory=HandParameters)
    length_step: float = 0.01
    minimum: float = 0.10
    design_ordered: bool = True
    normalisation_ordered: bool = False
    metrics: Sampling = field(default_factory=Sampling.paper)
    cases: tuple[WeightCase, ...] = PAPER_CASES
    tie_tolerance: float = 1e-12
    resolution: ResolutionConfig = field(default_factory=ResolutionConfig)
    overlap_term: str = "z2o"

    def __post_init__(self) -> None:
        if self.metrics.engine is None:  # resolved once: the cache keys and the TOML name it
            object.__setattr__(self, "metrics", replace(self.metrics, engine=default_engine()))
        with about("search.overlap_term"):
            check_overlap_term(self.overlap_term)
        check_bins(self.metrics.bins, "search.overlap_term", self.overlap_term == "z2p", "'z2p'")
        for c in self.cases:
            check_bins(self.metrics.bins, f"cases.{c.name}", c.c4 != 0, f"c4 = {c.c4!r} weights z2p, which")
        names = [c.name for c in self.cases]
        if not names:
            raise ConfigError("cases", "at least one weight case is needed")
        if len(names) > MAX_CASES:
            raise ConfigError("cases", f"{len(names)} weight cases; at most {MAX_CASES} are allowed")
        if len(set(names)) != len(names):
            twice = sorted({n for n in names if names.count(n) > 1}) if len(names) <= 100 else "some"
            raise ConfigError("cases", f"case names are not unique: {twice} appear more than once")

    def _space(self, ordered: bool) -> DesignSpace:
        totals = (self.hand.thumb_length, self.hand.finger_length)
        return DesignSpace.from_rules(*(DesignRule(t, self.minimum, ordered, self.length_step) for t in totals))

    def design_space(self) -> DesignSpace:
        """The design set (where the optimisation runs)."""
        return self._space(self.design_ordered)

    def normalisation_space(self) -> DesignSpace:
        """The normalisation set."""
        return self._space(self.normalisation_ordered)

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

    def to_dict(self) -> dict[str, Any]:
        """The TOML document as nested dicts (degrees for angles), in the order of its schema."""
        doc: dict[str, Any] = {}
        for name, table in SCHEMA.items():
            node = doc
            for part in name.split("."):
                node = node.setdefault(part, {})
            if table.entries is not None:  # [cases]
                node.update({c.name: c.listed for c in self.cases})
                continue
            owner = operator.attrgetter(table.owner)(self) if table.owner else self
            steps: dict[str, float] = {}
            if isinstance(owner, Sampling):  # [sampling] names the thumb's and the fingers' steps
                steps = {"thumb_step": owner.step_for("thumb"), "finger_step": owner.step_for("index")}
            for key, spec in table.keys.items():
                value = steps[spec.attr] if spec.attr in steps else getattr(owner, spec.attr)
                if value != spec.omit:
                    node[key] = spec.dump(value)
        return doc

    def to_toml(self) -> str:
        """The configuration as TOML text."""
        header = "# hand_design study configuration (defaults: the paper's study).\n"
        return header + "# Lengths are fractions of the hand length; angles are degrees.\n" + dump_toml(self.to_dict())

    @classmethod
    def from_toml(cls, text: str, *, source: str = "<string>") -> StudyConfig:
        """Parse TOML text; unknown keys, wrong types and impossible values name the key."""
        return cls.from_dict(parse_toml(text, source))

    @classmethod
    def from_file(cls, path: str | Path) -> StudyConfig:
        """Load a TOML file (UTF-8, at most :data:`~hand_design.study.schema.MAX_CONFIG_BYTES` bytes; ConfigError)."""
        return cls.from_toml(read_config_text(path), source=str(path))

    @classmethod
    def from_dict(cls, doc: Mapping[str, Any], *, paper_hand: bool = True) -> StudyConfig:
        """Build from nested dicts as :meth:`to_dict` gives them; missing keys take the defaults (ConfigError).

        ``paper_hand``: the study's hand is the paper's (False: an optimise configuration's template, whose
        collision geometry is its own), so ``sampling.collisions`` needs ``hand.collision_radius > 0``.
        """
        base = cls()
        sets = schema.read(SCHEMA, doc)
        cases = base.cases
        if "cases" in doc:
            if len(sets["cases"]) > MAX_CASES:  # before any is built
                raise ConfigError("cases", f"{len(sets['cases'])} weight cases; at most {MAX_CASES} are allowed")
            cases = ()
            for name, w in sets["cases"].items():
                with about(f"cases.{name}"):
                    cases += (WeightCase(str(name), *check_weights(w, str(name))),)
        given = sets["hand.layout"]
        if given and len(given) != len(FINGER_NAMES):
            missing = [f for f in FINGER_NAMES if f not in given]
            raise ConfigError(
                "hand.layout",
                f"gives {', '.join(given)} but not {', '.join(missing)}: the paper hand has four fingers; give all "
                'four offsets, or design a hand with other fingers as a template ([hand] model = "....urdf.xacro" '
                "in an optimise configuration)",
            )
        with about("hand.layout"):
            layout = replace(base.hand.layout, **given)
        with about("hand"):
            hand = replace(base.hand, layout=layout, **sets["hand"])
        with about("sampling"):
            metrics = Sampling.paper(**sets["metrics"])
        with about("resolution"):
            resolution = replace(base.resolution, **sets["resolution"])
        with about("designs"):
            config = replace(base, hand=hand, metrics=metrics, resolution=resolution, cases=cases, **sets[""])
        if paper_hand and config.metrics.collisions != "none" and config.hand.collision_radius == 0:
            raise ConfigError(
                "sampling.collisions",
                f"{config.metrics.collisions!r} needs collision geometry: the paper hand has none unless "
                "hand.collision_radius > 0 (a capsule radius per phalanx, fraction of hand length)",
            )
        config._check_steps()
        config._check_resolution()
        config._check_design_sets()
        return config

    def _check_steps(self) -> None:
        """Each chain's joint step divides each of its joint ranges."""
        h, m = self.hand, self.metrics
        for chain, key, step, ranges in (
            ("thumb", "thumb_step_deg", m.step_for("thumb"), h.thumb_ranges),
            ("finger", "finger_step_deg", m.step_for("index"), h.finger_ranges),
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
        for label, ordered in (("design", self.design_ordered), ("normalisation", self.normalisation_ordered)):
            with about("designs"):
                space = self._space(ordered)
            if not space.thumb or not space.finger:
                raise ConfigError(
                    "designs.minimum",
                    f"the {label} set is empty ({len(space.thumb)} thumb, {len(space.finger)} finger designs) "
                    f"with minimum {self.minimum!r}",
                )


def check_bins(bins: int, key: str, needed: bool, what: str) -> None:
    """Raise a ConfigError on ``key`` when ``needed`` (``what`` needs the opposable overlap) but ``bins`` is 0."""
    if needed and bins == 0:
        raise ConfigError(
            key, f"{what} needs orientation bins (sampling.orientation_bins > 0) for the opposable overlap"
        )


def _check_grid(chain: str, ranges: Sequence[JointRange], step: float, max_configurations: int | None) -> None:
    """``step`` divides each of the chain's joint ranges, and its joint grid is within ``max_configurations``."""
    counts = [sample_count(r.lower, r.upper, step, joint=f"{chain} joint {i + 1}") for i, r in enumerate(ranges)]
    check_grid_size(counts, max_configurations)
