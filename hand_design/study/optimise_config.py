"""The configuration of ``hand-design optimise``: a study configuration plus a design space and a search.

The study's tables, the space's and ``[optimiser]``, ``[objective]``, ``[normalisation]`` (docs/method.md, "Design
spaces beyond the paper"); ``[hand] model = "x.urdf.xacro"`` makes it a space over that template's arguments.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from ..collisions import check_collisions
from ..exceptions import ConfigError, HandDesignError, UnknownNameError
from ..terms import OVERLAP_TERMS, check_finger_terms
from . import schema
from .config import StudyConfig, check_bins, parse_toml, read_config_text
from .optimise_template import TemplateSource, read_template_hand
from .schema import Key, Numbers, Table, _toml_value, dump_toml
from .space import ParameterSpace, paper_space
from .space_toml import check_space_normalisation, read_space
from .weight_cases import check_weights

#: Search methods.
METHODS: tuple[str, ...] = ("exhaustive", "cmaes", "nsga2")
#: Normalisation methods.
NORMALISATIONS: tuple[str, ...] = ("auto", "paper", "sample", "space", "fixed")
#: How z1 and z3 use the fingers.
FINGER_TERMS: tuple[str, ...] = ("mean", "index")
#: Terms NSGA-II can take as objectives (z3 is minimised, the others maximised).
OBJECTIVE_TERMS: tuple[str, ...] = ("z1", "z2", "z3", "z2w", "z2o", "z2p")
#: Tables of the document that are not the study's.
OWN_TABLES: tuple[str, ...] = ("space", "variable", "constraint", "group", "optimiser", "objective", "normalisation")


#: Seeds are in [0, SEED_LIMIT) (NumPy's legacy generators, which ``cma`` and ``pymoo`` seed, take 32 bits).
SEED_LIMIT = 2**32
#: Largest population of a generation (NSGA-II's, or CMA-ES's last restart's ``popsize * 2**restarts``).
MAX_POPULATION = 100_000
#: Largest normalisation sample (each sampled design is evaluated; ``"space"`` evaluates at most 5,000).
MAX_SAMPLES = 100_000


def cmaes_popsize(population: int, free: int) -> int:
    """CMA-ES's first population: ``population``, or its default ``4 + int(3 ln n)`` of ``n = max(free, 2)``."""
    return population or (4 + int(3 * math.log(max(free, 2))))


def _check_restarts(opt: OptimiserSettings, free: int) -> None:
    """ConfigError when CMA-ES's last restart's population ``popsize * 2**restarts`` is over MAX_POPULATION."""
    popsize = cmaes_popsize(opt.population, free)
    if opt.method == "cmaes" and popsize * 2**opt.restarts > MAX_POPULATION:
        raise ConfigError(
            "optimiser.restarts",
            f"{opt.restarts} restarts double the population {popsize} to {popsize * 2**opt.restarts:,}, over "
            f"{MAX_POPULATION:,} a generation; give at most {int(math.log2(MAX_POPULATION / popsize))} restarts",
            value=opt.restarts,
        )


def _whole_numbers(settings: object, table: str, **ranges: tuple[int, int]) -> None:
    """Each field of ``ranges`` is a whole number in its ``[lo, hi]`` (ConfigError on ``table.field``)."""
    for name, (lo, hi) in ranges.items():
        v = getattr(settings, name)
        if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
            raise ConfigError(f"{table}.{name}", f"{v!r} must be a whole number in [{lo}, {hi:,}]", value=v)


@dataclass(frozen=True)
class OptimiserSettings:
    """How the design space is searched (see the module docstring)."""

    method: str = "cmaes"
    seed: int = 1
    budget: int = 400
    restarts: int = 8
    sigma0: float = 0.3
    population: int = 0
    generations: int = 40

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise UnknownNameError("optimiser method", self.method, METHODS)
        big = MAX_POPULATION * 10_000
        ranges = {"seed": (0, SEED_LIMIT - 1), "budget": (1, big), "restarts": (0, 64), "generations": (1, big)}
        _whole_numbers(self, "optimiser", **ranges, population=(0, MAX_POPULATION))
        if not (isinstance(self.sigma0, (int, float)) and 0 < self.sigma0 <= 1):
            raise ConfigError("optimiser.sigma0", f"{self.sigma0!r} must be in (0, 1] (a fraction of each range)")


@dataclass(frozen=True)
class ObjectiveSettings:
    """The weighted objective (weights c1, c2, c3 and optionally c4 of z2p) and the NSGA-II objectives."""

    case: str | None = None  # the fields in the order config.toml writes them
    weights: tuple[float, ...] = (1 / 3, 1 / 3, 1 / 3)
    finger_terms: str = "mean"
    overlap_term: str = "z2o"
    objectives: tuple[str, ...] = ("z1", "z2", "z3")

    def __post_init__(self) -> None:
        with schema.about("objective.weights"):
            check_weights(self.weights, self.case or "[objective]")
        if not isinstance(self.finger_terms, str) or not self.finger_terms:
            raise ConfigError("objective.finger_terms", f"{self.finger_terms!r} must be 'mean' or a finger's name")
        if self.overlap_term not in OVERLAP_TERMS:
            raise ConfigError("objective.overlap_term", f"{self.overlap_term!r} is not one of {list(OVERLAP_TERMS)}")
        if not self.objectives or len(set(self.objectives)) != len(self.objectives):
            raise ConfigError("objective.objectives", f"{list(self.objectives)!r} must be distinct terms")
        for t in self.objectives:
            if t not in OBJECTIVE_TERMS:
                raise UnknownNameError("objective term", t, OBJECTIVE_TERMS)


@dataclass(frozen=True)
class NormalisationSettings:
    """How the objective's terms are scaled (:func:`hand_design.study.optimise.normalise`)."""

    method: str = "auto"
    samples: int = 64
    seed: int = 0
    z_m: float | None = None
    z_w: float | None = None
    z_s: float | None = None
    z_p: float | None = None

    def __post_init__(self) -> None:
        if self.method not in NORMALISATIONS:
            raise UnknownNameError("normalisation method", self.method, NORMALISATIONS)
        _whole_numbers(self, "normalisation", samples=(2, MAX_SAMPLES), seed=(0, SEED_LIMIT - 1))
        fixed = ("z_m", "z_w", "z_s", "z_p")
        for name in fixed:
            v = getattr(self, name)
            if v is None:
                continue
            if self.method != "fixed":
                raise ConfigError(f"normalisation.{name}", f"is given with method {self.method!r}; it needs 'fixed'")
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
                raise ConfigError(f"normalisation.{name}", f"{v!r} must be a finite number > 0")
        missing = [n for n in fixed[:3] if getattr(self, n) is None]
        if self.method == "fixed" and missing:
            raise ConfigError(f"normalisation.{missing[0]}", "is missing; method 'fixed' needs z_m, z_w and z_s")


@dataclass(frozen=True)
class OptimiseConfig:
    """Everything ``hand-design optimise`` depends on (``source``: the template of a space over its arguments)."""

    study: StudyConfig
    space: ParameterSpace
    optimiser: OptimiserSettings = field(default_factory=OptimiserSettings)
    objective: ObjectiveSettings = field(default_factory=ObjectiveSettings)
    normalisation: NormalisationSettings = field(default_factory=NormalisationSettings)
    source: TemplateSource | None = None
    hand_table: Mapping[str, Any] | None = None

    def __post_init__(self) -> None:
        if self.source is not None:
            if not self.space.is_template:
                raise ConfigError("hand", "a template source needs a space over its arguments (read_space does)")
            check_finger_terms(self.objective.finger_terms, self.source.spec.fingers)
        elif self.space.is_template:
            raise ConfigError("hand", "a space over a template's arguments needs its template ([hand] model)")
        elif self.objective.finger_terms not in FINGER_TERMS:
            raise UnknownNameError("finger_terms", self.objective.finger_terms, FINGER_TERMS)
        elif self.space.base != self.study.hand:
            raise ConfigError(
                "hand",
                "the design space's base hand is not the study's hand; build the space on config.study.hand "
                "(OptimiseConfig.from_toml does)",
            )
        _check_restarts(self.optimiser, len(self.space.free))
        if self.objective.overlap_term != self.study.overlap_term:
            raise ConfigError(
                "objective.overlap_term",
                f"{self.objective.overlap_term!r} is not the study's search.overlap_term "
                f"{self.study.overlap_term!r}; the two must agree (give one of them)",
            )
        if self.normalisation.method == "space":
            check_space_normalisation(self.space)
        if self.normalisation.method == "fixed" and self.normalisation.z_p is None:
            if _padded(self.objective.weights)[3] != 0:
                raise ConfigError("normalisation.z_p", "is missing; the weight c4 of z2p needs it")
            if self.objective.overlap_term == "z2p":
                raise ConfigError("normalisation.z_p", "is missing; z2 of overlap term 'z2p' needs it")
        bins, c4 = self.study.metrics.bins, _padded(self.objective.weights)[3]
        check_bins(bins, "objective.weights", c4 != 0, "c4 weights z2p, which")
        check_bins(bins, "objective.objectives", "z2p" in self.objective.objectives, "'z2p'")

    @classmethod
    def paper(cls, case: str = "1", method: str = "cmaes") -> OptimiseConfig:
        """The paper's design space as a ``method`` study with the weights of paper case ``case``."""
        study = StudyConfig()
        c = study.case(case)
        return cls(
            study=study,
            space=paper_space(study.hand, length_step=study.length_step, minimum=study.minimum),
            optimiser=OptimiserSettings(method=method),
            objective=ObjectiveSettings(weights=tuple(c.listed), finger_terms="index", case=c.name),
        )

    def to_toml(self) -> str:
        """The configuration as TOML text (the study's tables, then the space and the search)."""
        header = (
            "# hand_design optimise configuration.\n"
            "# Lengths are fractions of the hand length; angles are degrees (keys ending _deg).\n"
        )
        own: dict[str, Any] = {
            name: {k: v for k, v in asdict(getattr(self, name)).items() if v is not None} for name in _OWN
        }
        space = self.space.as_dict()
        study = self.study.to_dict()
        if self.hand_table is not None:  # a template's [hand] replaces the paper hand's
            header = "# hand_design optimise configuration over a Xacro template's arguments (model units).\n"
            study = {k: v for k, v in study.items() if k not in ("hand", "designs", "resolution")}
            study = {"hand": dict(self.hand_table), **study}
        text = header + dump_toml(study)
        text += dump_toml({**own, "space": space["space"]})
        for name in ("variable", "constraint", "group"):
            for table in space.get(name, []):  # type: ignore[attr-defined]
                text += f"\n[[{name}]]\n" + "".join(f"{k} = {_toml_value(v)}\n" for k, v in table.items())
        return text

    @classmethod
    def from_toml(cls, text: str, *, source: str = "<string>", root: str | Path | None = None) -> OptimiseConfig:
        """Parse TOML text; unknown keys, wrong types and impossible values name the key.

        ``root`` is the folder a template's ``[hand] model`` is relative to (the working directory by default).
        """
        return cls.from_dict(parse_toml(text, source), root=root)

    @classmethod
    def from_file(cls, path: str | Path) -> OptimiseConfig:
        """Load a TOML file (UTF-8, at most :data:`~hand_design.study.schema.MAX_CONFIG_BYTES`)."""
        return cls.from_toml(read_config_text(path), source=str(path), root=Path(path).parent)

    @classmethod
    def from_dict(cls, doc: Mapping[str, Any], *, root: str | Path | None = None) -> OptimiseConfig:
        """Build from the parsed TOML document (``root``: see :meth:`from_toml`)."""
        hand = doc.get("hand")
        template = isinstance(hand, Mapping) and "model" in hand
        study = StudyConfig.from_dict(
            {k: v for k, v in doc.items() if k not in OWN_TABLES and not (template and k == "hand")},
            paper_hand=not template,
        )
        source, table = None, None
        if template:
            study = _template_collisions(study, hand, doc.get("sampling"))  # type: ignore[arg-type]
            obj_table = doc.get("objective", {})
            terms = obj_table.get("finger_terms", "mean") if isinstance(obj_table, Mapping) else "mean"
            source, table = read_template_hand(
                hand, Path(root or "."), finger_terms=terms if isinstance(terms, str) else "mean",  # type: ignore[arg-type]
                metrics=study.metrics,
            )  # fmt: skip
        space = read_space(doc, study.hand, minimum=study.minimum, source=source)
        own = schema.read(_OWN, {k: doc[k] for k in _OWN if k in doc})
        optimiser, obj = OptimiserSettings(**own["optimiser"]), own["objective"]
        if "case" in obj:
            weights = tuple(study.case(obj["case"]).listed)
            if "weights" in obj and _padded(obj["weights"]) != _padded(weights):
                raise ConfigError(
                    "objective.weights", f"{list(obj['weights'])} are not case {obj['case']!r}'s {list(weights)}"
                )
            obj["weights"] = weights
        term = obj.setdefault("overlap_term", study.overlap_term)
        search = doc.get("search", {})
        if term != study.overlap_term and "overlap_term" not in search:  # else __post_init__ says they disagree
            try:
                study = replace(study, overlap_term=term)
            except HandDesignError as exc:
                raise ConfigError("objective.overlap_term", str(exc).split(": ", 1)[-1]) from None
        objective = ObjectiveSettings(**obj)
        normalisation = NormalisationSettings(**own["normalisation"])
        return cls(study, space, optimiser, objective, normalisation, source, table)

    def with_method(self, method: str) -> OptimiseConfig:
        """A copy with another search method."""
        return replace(self, optimiser=replace(self.optimiser, method=method))


_TYPES: dict[str, Any] = {
    "method": str, "seed": int, "budget": int, "restarts": int, "sigma0": float, "population": int,
    "generations": int, "weights": Numbers, "finger_terms": str, "objectives": tuple[str, ...], "case": str,
    "samples": int, "overlap_term": str, "z_m": float, "z_w": float, "z_s": float, "z_p": float,
}  # fmt: skip
#: The tables of the search, each key typed as its settings' field.
_OWN = {
    name: Table(name, {f.name: Key(f.name, _TYPES[f.name]) for f in fields(owner)})
    for name, owner in (
        ("optimiser", OptimiserSettings), ("objective", ObjectiveSettings), ("normalisation", NormalisationSettings)
    )
}  # fmt: skip


def _template_collisions(study: StudyConfig, hand: Mapping[str, Any], sampling: object) -> StudyConfig:
    """The study with a template's ``[hand] collisions`` as ``[sampling]``'s (ConfigError when the two disagree)."""
    given = sampling.get("collisions") if isinstance(sampling, Mapping) else None
    if "collisions" not in hand:
        return study
    with schema.about("hand.collisions"):
        check_collisions(hand["collisions"])
    if given is not None and given != hand["collisions"]:
        raise ConfigError(
            "hand.collisions", f"{hand['collisions']!r} is not sampling.collisions {given!r}; give one of them"
        )
    return replace(study, metrics=replace(study.metrics, collisions=hand["collisions"]))


def _padded(weights: Sequence[float]) -> tuple[float, ...]:
    """Weights with c4 (0 when not given)."""
    return tuple(float(x) for x in weights) + (0.0,) * (4 - len(weights))
