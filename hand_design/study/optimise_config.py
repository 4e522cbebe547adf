"""The configuration of ``hand-design optimise``: a study configuration plus a design space and a search.

The TOML document holds the study's own tables (``[hand]``, ``[sampling]``,
``[cases]`` ..., see :mod:`hand_design.study.config`), the design space
(``[space]``, ``[[variable]]``, ``[[constraint]]``, ``[[group]]``, see
:mod:`hand_design.study.space`) and three tables of its own:

- ``[optimiser]``: ``method`` (``exhaustive``, ``cmaes`` or ``nsga2``), ``seed``,
  ``budget`` (most distinct designs the search evaluates), ``restarts`` and
  ``sigma0`` (CMA-ES), ``population`` (0: the method's default) and ``generations`` (NSGA-II);
- ``[objective]``: ``weights`` (c1, c2, c3) or ``case`` (a case of ``[cases]``), and
  ``finger_terms`` (``index``: the paper's z1 and z3 use the index finger; ``mean``:
  the mean over the four fingers, which differ when their parameters do), and
  ``objectives`` (NSGA-II: ``z1``, ``z2``, ``z3``, ``z2w``, ``z2o``);
- ``[normalisation]``: ``method`` (``auto``, ``paper`` or ``sample``), ``samples`` and ``seed``.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from .._io import read_bounded
from ..exceptions import ConfigError, UnknownNameError
from .config import MAX_CONFIG_BYTES, StudyConfig
from .schema import _toml_value, dump_toml
from .space import ParameterSpace, paper_space, read_space

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: Search methods.
METHODS: tuple[str, ...] = ("exhaustive", "cmaes", "nsga2")
#: Normalisation methods.
NORMALISATIONS: tuple[str, ...] = ("auto", "paper", "sample")
#: How z1 and z3 use the fingers.
FINGER_TERMS: tuple[str, ...] = ("mean", "index")
#: Terms NSGA-II can take as objectives (z3 is minimised, the others maximised).
OBJECTIVE_TERMS: tuple[str, ...] = ("z1", "z2", "z3", "z2w", "z2o")
#: Tables of the document that are not the study's.
OWN_TABLES: tuple[str, ...] = ("space", "variable", "constraint", "group", "optimiser", "objective", "normalisation")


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
        for name, lo in (("seed", 0), ("budget", 1), ("restarts", 0), ("population", 0), ("generations", 1)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < lo:
                raise ConfigError(f"optimiser.{name}", f"{v!r} must be a whole number >= {lo}")
        if not (isinstance(self.sigma0, (int, float)) and 0 < self.sigma0 <= 1):
            raise ConfigError("optimiser.sigma0", f"{self.sigma0!r} must be in (0, 1] (a fraction of each range)")


@dataclass(frozen=True)
class ObjectiveSettings:
    """The weighted objective and the NSGA-II objectives."""

    weights: tuple[float, float, float] = (1 / 3, 1 / 3, 1 / 3)
    finger_terms: str = "mean"
    objectives: tuple[str, ...] = ("z1", "z2", "z3")
    case: str | None = None

    def __post_init__(self) -> None:
        w = self.weights
        if len(w) != 3 or not all(isinstance(x, (int, float)) and math.isfinite(x) and x >= 0 for x in w):
            raise ConfigError("objective.weights", f"{list(w)!r} must be three finite numbers >= 0")
        if not any(w):
            raise ConfigError("objective.weights", "are all zero; at least one term needs a weight")
        if self.finger_terms not in FINGER_TERMS:
            raise UnknownNameError("finger_terms", self.finger_terms, FINGER_TERMS)
        if not self.objectives or len(set(self.objectives)) != len(self.objectives):
            raise ConfigError("objective.objectives", f"{list(self.objectives)!r} must be distinct terms")
        for t in self.objectives:
            if t not in OBJECTIVE_TERMS:
                raise UnknownNameError("objective term", t, OBJECTIVE_TERMS)


@dataclass(frozen=True)
class NormalisationSettings:
    """How the objective's terms are scaled: the paper's relaxed set, or a sample of the space."""

    method: str = "auto"
    samples: int = 64
    seed: int = 0

    def __post_init__(self) -> None:
        if self.method not in NORMALISATIONS:
            raise UnknownNameError("normalisation method", self.method, NORMALISATIONS)
        for name, lo in (("samples", 2), ("seed", 0)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < lo:
                raise ConfigError(f"normalisation.{name}", f"{v!r} must be a whole number >= {lo}")


@dataclass(frozen=True)
class OptimiseConfig:
    """Everything ``hand-design optimise`` depends on."""

    study: StudyConfig
    space: ParameterSpace
    optimiser: OptimiserSettings = field(default_factory=OptimiserSettings)
    objective: ObjectiveSettings = field(default_factory=ObjectiveSettings)
    normalisation: NormalisationSettings = field(default_factory=NormalisationSettings)

    @classmethod
    def paper(cls, case: str = "1", method: str = "cmaes") -> OptimiseConfig:
        """The paper's design space as a ``method`` study with the weights of paper case ``case``."""
        study = StudyConfig()
        c = study.case(case)
        return cls(
            study=study,
            space=paper_space(study.hand, length_step=study.length_step, minimum=study.minimum),
            optimiser=OptimiserSettings(method=method),
            objective=ObjectiveSettings(weights=c.weights, finger_terms="index", case=c.name),
        )

    # ------------------------------------------------------------------ TOML
    def to_toml(self) -> str:
        """The configuration as TOML text (the study's tables, then the space and the search)."""
        header = (
            "# hand_design optimise configuration.\n"
            "# Lengths are fractions of the hand length; angles are degrees (keys ending _deg).\n"
        )
        own: dict[str, Any] = {
            "optimiser": {
                k: getattr(self.optimiser, k)
                for k in ("method", "seed", "budget", "restarts", "sigma0", "population", "generations")
            },
            "objective": {
                **({"case": self.objective.case} if self.objective.case is not None else {}),
                "weights": list(self.objective.weights),
                "finger_terms": self.objective.finger_terms,
                "objectives": list(self.objective.objectives),
            },
            "normalisation": {k: getattr(self.normalisation, k) for k in ("method", "samples", "seed")},
        }
        space = self.space.as_dict()
        text = header + self.study.to_toml().split("\n", 2)[2]
        text += dump_toml({**own, "space": space["space"]})
        for name in ("variable", "constraint", "group"):
            for table in space.get(name, []):  # type: ignore[attr-defined]
                text += f"\n[[{name}]]\n" + "".join(f"{k} = {_toml_value(v)}\n" for k, v in table.items())
        return text

    @classmethod
    def from_toml(cls, text: str, *, source: str = "<string>") -> OptimiseConfig:
        """Parse TOML text; unknown keys, wrong types and impossible values name the key."""
        try:
            doc = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError(None, f"{source}: not valid TOML: {exc}") from exc
        except RecursionError:
            raise ConfigError(None, f"{source}: arrays or inline tables are nested too deeply") from None
        return cls.from_dict(doc)

    @classmethod
    def from_file(cls, path: str | Path) -> OptimiseConfig:
        """Load a TOML file (UTF-8, at most :data:`~hand_design.study.config.MAX_CONFIG_BYTES`)."""
        name = repr(str(path))
        try:
            data = read_bounded(path, MAX_CONFIG_BYTES)
        except OSError as exc:
            raise ConfigError(None, f"cannot read config {name}: {exc.strerror or exc}") from exc
        except ValueError:
            raise ConfigError(None, f"config {name} is larger than {MAX_CONFIG_BYTES // 1024} KiB") from None
        try:
            text = data.decode("utf-8-sig")
        except UnicodeDecodeError as exc:
            raise ConfigError(None, f"config {name} is not UTF-8 text (byte offset {exc.start})") from None
        return cls.from_toml(text, source=str(path))

    @classmethod
    def from_dict(cls, doc: Mapping[str, Any]) -> OptimiseConfig:
        """Build from the parsed TOML document."""
        study = StudyConfig.from_dict({k: v for k, v in doc.items() if k not in OWN_TABLES})
        space = read_space(doc, study.hand, minimum=study.minimum)
        optimiser = OptimiserSettings(**_table(doc, "optimiser", OptimiserSettings))
        obj = _table(doc, "objective", ObjectiveSettings)
        if "weights" in obj:
            obj["weights"] = _triple("objective.weights", obj["weights"])
        if "objectives" in obj:
            obj["objectives"] = tuple(obj["objectives"])
        if "case" in obj:
            weights = study.case(obj["case"]).weights
            if "weights" in obj and tuple(obj["weights"]) != weights:
                raise ConfigError(
                    "objective.weights", f"{list(obj['weights'])} are not case {obj['case']!r}'s {list(weights)}"
                )
            obj["weights"] = weights
        objective = ObjectiveSettings(**obj)
        normalisation = NormalisationSettings(**_table(doc, "normalisation", NormalisationSettings))
        return cls(study, space, optimiser, objective, normalisation)

    def with_method(self, method: str) -> OptimiseConfig:
        """A copy with another search method."""
        return replace(self, optimiser=replace(self.optimiser, method=method))


_TYPES: dict[str, tuple[type, ...]] = {
    "method": (str,), "seed": (int,), "budget": (int,), "restarts": (int,), "sigma0": (int, float),
    "population": (int,), "generations": (int,), "weights": (list,), "finger_terms": (str,),
    "objectives": (list,), "case": (str,), "samples": (int,),
}  # fmt: skip


def _table(doc: Mapping[str, Any], name: str, owner: type) -> dict[str, Any]:
    table = doc.get(name, {})
    if not isinstance(table, dict):
        raise ConfigError(name, "must be a table")
    valid = [f for f in owner.__dataclass_fields__]  # type: ignore[attr-defined]
    out = {}
    for k, v in table.items():
        if k not in valid:
            raise ConfigError.unknown_key(f"{name}.{k}", valid)
        if isinstance(v, bool) or not isinstance(v, _TYPES[k]):
            raise ConfigError.wrong_type(f"{name}.{k}", v, " or ".join(t.__name__ for t in _TYPES[k]))
        out[k] = v
    return out


def _triple(key: str, value: Any) -> tuple[float, float, float]:
    if len(value) != 3 or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in value):
        raise ConfigError(key, f"{value!r} must be three numbers (c1, c2, c3)")
    return (float(value[0]), float(value[1]), float(value[2]))
