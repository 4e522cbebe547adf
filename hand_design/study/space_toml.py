"""The design space of a TOML document (``[space]``, ``[[variable]]``, ``[[constraint]]``, ``[[group]]``)."""

from __future__ import annotations

from collections.abc import Mapping

from ..exceptions import ConfigError, GridTooLargeError, InvalidParameterError
from ..hand_parameters import HandParameters
from . import schema
from .optimise_template import TemplateSource
from .schema import Key, Table, positive
from .space import ParameterSpace
from .variables import CONSTRAINT_KINDS, NUMBER, Constraint, Group, Variable, parameter_kind

#: Most feasible designs ``normalisation.method = "space"`` evaluates.
MAX_SPACE_DESIGNS = 5000


def _tolerance(value: float) -> None:
    if not 0 < value < 1e-3:
        raise InvalidParameterError(f"{value!r} must be in (0, 1e-3)", value=value)


_SPACE = Table(
    "space",
    {
        "paper_rules": Key("paper_rules", bool),
        "minimum": Key("minimum", float, positive),
        "tolerance": Key("tolerance", float, _tolerance),
    },
)


def _tables(doc: Mapping[str, object], name: str) -> list[Mapping[str, object]]:
    value = doc.get(name, [])
    if not isinstance(value, list) or not all(isinstance(t, dict) for t in value):
        raise ConfigError(name, f"must be an array of tables ([[{name}]])")
    return value  # type: ignore[return-value]


def _read(key: str, table: object, keys: dict[str, Key]) -> dict[str, object]:
    """The values of one array table's keys (each key known and of its type; angles in radians)."""
    return schema.read({key: Table("t", keys)}, {key: table})["t"]


def _read_variable(i: int, t: Mapping[str, object], source: TemplateSource | None = None) -> Variable:
    key = f"variable[{i}]"
    if "name" not in t:
        raise ConfigError(f"{key}.name", "is missing; name the design parameter this variable sets")
    name = t["name"]
    if not isinstance(name, str):
        raise ConfigError(f"{key}.name", f"{name!r} must be a string")
    if source is not None:
        source.check_variable(name, f"{key}.name")
        kind = NUMBER
    else:
        kind = parameter_kind(name, f"{key}.name")
    angle, sfx = kind == "angle", "_deg" if kind == "angle" else ""
    wrong = [k for k in ("lower", "upper", "step") if k in t] if angle else [k for k in t if k.endswith("_deg")]
    if wrong:
        want = f"{wrong[0]}_deg (degrees)" if angle else wrong[0].removesuffix("_deg")
        raise ConfigError(f"{key}.{wrong[0]}", f"{name} is {'an angle' if angle else 'a length'}; use {want}")
    keys = {"name": Key("name", str), **{f"{n}{sfx}": Key(n, float, degrees=angle) for n in ("lower", "upper", "step")}}
    got = _read(key, t, {**keys, "continuous": Key("continuous", bool)})
    for k in ("lower", "upper"):
        if k not in got:
            raise ConfigError(f"{key}.{k}{sfx}", f"is missing; variable {name!r} needs bounds")
    if got.get("continuous", False) == ("step" in got):
        raise ConfigError(
            f"{key}.step{sfx}", f"variable {name!r} needs either a grid step (step{sfx}) or continuous = true, not both"
        )
    return Variable(name, got["lower"], got["upper"], got.get("step"), kind)  # type: ignore[arg-type]


def _read_constraint(i: int, t: Mapping[str, object], kinds: Mapping[str, str] | None = None) -> Constraint:
    key = f"constraint[{i}]"
    deg = {} if kinds is not None else {"value_deg": Key("value", float, degrees=True)}
    keys = {"kind": Key("kind", str), "parameters": Key("parameters", tuple[str, ...]), "value": Key("value", float)}
    got = _read(key, t, {**keys, **deg})
    kind = got.get("kind")
    if kind not in CONSTRAINT_KINDS:
        raise ConfigError(f"{key}.kind", f"{kind!r} is not a constraint kind; valid kinds are {list(CONSTRAINT_KINDS)}")
    if "parameters" not in got:
        raise ConfigError(f"{key}.parameters", "is missing; list the parameters the constraint is on")
    params: tuple[str, ...] = got["parameters"]  # type: ignore[assignment]
    angle = "angle" in {parameter_kind(p, f"{key}.parameters", kinds) for p in params}
    vkey, other = ("value_deg", "value") if angle else ("value", "value_deg")
    if other in t:
        raise ConfigError(f"{key}.{other}", f"the parameters are {'angles' if angle else 'lengths'}; use {vkey}")
    try:
        return Constraint(str(kind), params, got.get("value"), unit=None if kinds is None else NUMBER)  # type: ignore[arg-type]
    except ConfigError as exc:
        raise ConfigError(key, str(exc).split(": ", 1)[-1]) from None


def _read_group(i: int, t: Mapping[str, object]) -> Group:
    key = f"group[{i}]"
    got = _read(key, t, {k: Key(k, tuple[str, ...]) for k in ("chains", "parameters")})
    if ("chains" in got) == ("parameters" in got):
        raise ConfigError(key, "give either chains (tie whole fingers) or parameters (tie these), not both")
    if "chains" in got:
        return Group.of_chains(got["chains"])  # type: ignore[arg-type]
    return Group(got["parameters"])  # type: ignore[arg-type]


def read_space(
    doc: Mapping[str, object], base: HandParameters, *, minimum: float = 0.10, source: TemplateSource | None = None
) -> ParameterSpace:
    """The space of a TOML document's tables; with a template ``source``, over its arguments (``base`` unused).

    ConfigError: a key or parameter is unknown or has a bad value, or no design can satisfy the constraints.
    """
    given = schema.read({"space": _SPACE}, {"space": doc.get("space", {})})["space"]
    paper_rules = given.get("paper_rules", True)
    minimum, tolerance = given.get("minimum", minimum), given.get("tolerance", 1e-9)
    kinds = None if source is None else dict.fromkeys(source.parameters(), NUMBER)
    if source is not None and "paper_rules" in given and paper_rules:
        raise ConfigError("space.paper_rules", "the paper's rules apply only to the paper's template")
    paper_rules = paper_rules and source is None
    groups = tuple(_read_group(i, t) for i, t in enumerate(_tables(doc, "group")))
    if source is not None and any(g.chains for g in groups):
        raise ConfigError(
            "group", "chains = [...] ties the paper hand's fingers; tie template arguments with parameters"
        )
    return ParameterSpace(
        base=base if source is None else None,
        parameters=None if source is None else source.parameters(),
        variables=tuple(_read_variable(i, t, source) for i, t in enumerate(_tables(doc, "variable"))),
        constraints=tuple(_read_constraint(i, t, kinds) for i, t in enumerate(_tables(doc, "constraint"))),
        groups=groups,
        paper_rules=paper_rules,
        minimum=minimum,
        tolerance=tolerance,
    )


def check_space_normalisation(space: ParameterSpace) -> list[dict[str, float]]:
    """Every feasible design of ``space`` for ``normalisation.method = "space"`` (ConfigError: too many)."""
    cont = [v.name for v in space.variables if v.step is None]
    if cont:
        raise ConfigError(
            "normalisation.method",
            f"'space' needs a finite space, but variable {cont[0]!r} is continuous; give it a step, "
            "or use method 'sample' or 'fixed'",
        )
    try:
        return space.enumerate(limit=MAX_SPACE_DESIGNS)
    except GridTooLargeError as exc:
        raise ConfigError(
            "normalisation.method",
            f"'space' evaluates every design, at most {MAX_SPACE_DESIGNS:,}, but {str(exc).split(';')[0]}; "
            "use method 'sample' (or 'fixed'), or coarser steps",
        ) from None
