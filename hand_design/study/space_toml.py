"""The design space of a TOML document (``[space]``, ``[[variable]]``, ``[[constraint]]``, ``[[group]]``).

Over the paper hand's parameters (angles in ``_deg`` keys) or a template's numeric arguments (model units).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from ..exceptions import ConfigError, GridTooLargeError
from ..hand_parameters import HandParameters
from .optimise_template import TemplateSource
from .space import ParameterSpace
from .variables import CONSTRAINT_KINDS, NUMBER, Constraint, Group, Variable, parameter_kind

#: Most feasible designs ``normalisation.method = "space"`` evaluates.
MAX_SPACE_DESIGNS = 5000

_SPACE_KEYS = ("paper_rules", "minimum", "tolerance")
_VARIABLE_KEYS = ("name", "lower", "upper", "step", "continuous")
_CONSTRAINT_KEYS = ("kind", "parameters", "value")
_GROUP_KEYS = ("chains", "parameters")


def _number(key: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(key, f"{value!r} must be a finite number", value=value)
    return float(value)


def _names(key: str, value: object) -> tuple[str, ...]:
    if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
        raise ConfigError(key, f"{value!r} must be a non-empty array of names", value=value)
    return tuple(value)


def _tables(doc: Mapping[str, object], name: str) -> list[Mapping[str, object]]:
    value = doc.get(name, [])
    if not isinstance(value, list) or not all(isinstance(t, dict) for t in value):
        raise ConfigError(name, f"must be an array of tables ([[{name}]])")
    return value  # type: ignore[return-value]


def _check_keys(key: str, table: Mapping[str, object], valid: Sequence[str], angle: bool = False) -> None:
    allowed = set(valid) | ({f"{k}_deg" for k in ("lower", "upper", "step", "value")} if angle else set())
    for k in table:
        if k not in allowed:
            shown = [k2 for k2 in valid if not (angle and k2 in ("lower", "upper", "step", "value"))]
            if angle:
                shown += [f"{k2}_deg" for k2 in ("lower", "upper", "step", "value") if k2 in valid]
            raise ConfigError.unknown_key(f"{key}.{k}", shown)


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
    angle = kind == "angle"
    _check_keys(key, t, _VARIABLE_KEYS, angle)
    sfx, conv = ("_deg", math.radians) if angle else ("", float)
    wrong = [k for k in ("lower", "upper", "step") if k in t] if angle else [k for k in t if k.endswith("_deg")]
    if wrong:
        want = f"{wrong[0]}_deg (degrees)" if angle else wrong[0].removesuffix("_deg")
        raise ConfigError(f"{key}.{wrong[0]}", f"{name} is {'an angle' if angle else 'a length'}; use {want}")
    vals = {}
    for k in ("lower", "upper"):
        if f"{k}{sfx}" not in t:
            raise ConfigError(f"{key}.{k}{sfx}", f"is missing; variable {name!r} needs bounds")
        vals[k] = conv(_number(f"{key}.{k}{sfx}", t[f"{k}{sfx}"]))
    continuous = t.get("continuous", False)
    if not isinstance(continuous, bool):
        raise ConfigError(f"{key}.continuous", f"{continuous!r} must be true or false")
    has_step = f"step{sfx}" in t
    if continuous == has_step:
        raise ConfigError(
            f"{key}.step{sfx}", f"variable {name!r} needs either a grid step (step{sfx}) or continuous = true, not both"
        )
    step = conv(_number(f"{key}.step{sfx}", t[f"step{sfx}"])) if has_step else None
    return Variable(name, vals["lower"], vals["upper"], step, kind)


def _read_constraint(i: int, t: Mapping[str, object], kinds: Mapping[str, str] | None = None) -> Constraint:
    key = f"constraint[{i}]"
    _check_keys(key, t, _CONSTRAINT_KEYS, angle=kinds is None)
    kind = t.get("kind")
    if kind not in CONSTRAINT_KINDS:
        raise ConfigError(f"{key}.kind", f"{kind!r} is not a constraint kind; valid kinds are {list(CONSTRAINT_KINDS)}")
    if "parameters" not in t:
        raise ConfigError(f"{key}.parameters", "is missing; list the parameters the constraint is on")
    params = _names(f"{key}.parameters", t["parameters"])
    units = {parameter_kind(p, f"{key}.parameters", kinds) for p in params}
    angle = "angle" in units
    vkey = "value_deg" if angle else "value"
    other = "value" if angle else "value_deg"
    if other in t:
        raise ConfigError(f"{key}.{other}", f"the parameters are {'angles' if angle else 'lengths'}; use {vkey}")
    value = None
    if vkey in t:
        value = _number(f"{key}.{vkey}", t[vkey])
        value = math.radians(value) if angle else value
    try:
        return Constraint(str(kind), params, value, unit=None if kinds is None else NUMBER)
    except ConfigError as exc:
        raise ConfigError(key, str(exc).split(": ", 1)[-1]) from None


def _read_group(i: int, t: Mapping[str, object]) -> Group:
    key = f"group[{i}]"
    _check_keys(key, t, _GROUP_KEYS)
    if ("chains" in t) == ("parameters" in t):
        raise ConfigError(key, "give either chains (tie whole fingers) or parameters (tie these), not both")
    if "chains" in t:
        return Group.of_chains(_names(f"{key}.chains", t["chains"]))
    return Group(_names(f"{key}.parameters", t["parameters"]))


def read_space(
    doc: Mapping[str, object], base: HandParameters, *, minimum: float = 0.10, source: TemplateSource | None = None
) -> ParameterSpace:
    """The space of the ``space``, ``variable``, ``constraint`` and ``group`` tables of a TOML document.

    With a template ``source``, the space is over its numeric arguments (``base`` unused; no paper rules).

    Raises:
        ConfigError: A key is unknown or has a bad value (the error names it), a parameter
            is unknown, bounds are impossible, or no design can satisfy the constraints.

    """
    table = doc.get("space", {})
    if not isinstance(table, dict):
        raise ConfigError("space", "must be a table")
    for k in table:
        if k not in _SPACE_KEYS:
            raise ConfigError.unknown_key(f"space.{k}", _SPACE_KEYS)
    paper_rules = table.get("paper_rules", True)
    if not isinstance(paper_rules, bool):
        raise ConfigError("space.paper_rules", f"{paper_rules!r} must be true or false")
    minimum = _number("space.minimum", table.get("minimum", minimum))
    tolerance = _number("space.tolerance", table.get("tolerance", 1e-9))
    if not minimum > 0:
        raise ConfigError("space.minimum", f"{minimum!r} must be > 0")
    if not 0 < tolerance < 1e-3:
        raise ConfigError("space.tolerance", f"{tolerance!r} must be in (0, 1e-3)")
    kinds = None
    if source is not None:
        kinds = dict.fromkeys(source.parameters(), NUMBER)
        if "paper_rules" in table and paper_rules:
            raise ConfigError("space.paper_rules", "the paper's rules apply only to the paper's template")
        paper_rules = False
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
    """Every feasible design of ``space``, which ``normalisation.method = "space"`` evaluates.

    Raises:
        ConfigError: A variable is continuous, or the space has more than :data:`MAX_SPACE_DESIGNS` designs.

    """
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
