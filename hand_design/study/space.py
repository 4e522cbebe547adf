"""A design space over the paper's hand or a template's arguments (docs/method.md, "Design spaces beyond the paper")."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ..exceptions import ConfigError, InvalidParameterError
from ..hand_parameters import DESIGN_PARAMETERS, HandParameters
from ..params import FINGER_NAMES
from .space_designs import MAX_DESIGNS, enumerate_designs, sample_designs
from .variables import (
    CHAIN_LENGTHS,
    NUMBER,
    Constraint,
    Group,
    Variable,
    parameter_kind,
    round12,
    show_value,
    unit_suffix,
)


@dataclass(frozen=True)
class ParameterSpace:
    """Variables, constraints and groups over a base hand (the paper's) or a template's ``parameters`` (defaults).

    Give exactly one of ``base`` and ``parameters``. ``paper_rules`` adds the paper's sum, order and minimum for every
    chain with a length variable (never for a template); ``kinds`` defaults to ``"number"``. Raises ConfigError (no
    variable, a variable declared twice or tied, bad groups, unsatisfiable constraints), UnknownNameError (a variable,
    constraint or group names no parameter of the source).
    """

    base: HandParameters | None = None
    variables: tuple[Variable, ...] = ()
    constraints: tuple[Constraint, ...] = ()
    groups: tuple[Group, ...] = ()
    paper_rules: bool = True
    minimum: float = 0.10
    tolerance: float = 1e-9
    parameters: Mapping[str, float] | None = None
    kinds: Mapping[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if (self.base is None) == (self.parameters is None):
            raise ConfigError("hand", "a design space is over the paper's hand (base) or a template's arguments")
        if self.parameters is not None:
            object.__setattr__(self, "kinds", {p: self.kinds.get(p, NUMBER) for p in self.parameters})
            object.__setattr__(self, "paper_rules", False)
        for v in self.variables:
            if parameter_kind(v.name, f"variable {v.name!r}", self.parameter_kinds) != v.kind:
                raise ConfigError(f"variable {v.name!r}", f"is a {self.parameter_kinds[v.name]}, not a {v.kind}")
        for c in self.constraints:
            for p in c.parameters:
                parameter_kind(p, f"constraint {c.kind} {list(c.parameters)}", self.parameter_kinds)
        if not self.variables:
            raise ConfigError("variable", "the design space has no [[variable]]; give at least one")
        names = [v.name for v in self.variables]
        twice = sorted({n for n in names if names.count(n) > 1})
        if twice:
            raise ConfigError(f"variable {twice[0]!r}", "is declared twice")
        self.leader  # noqa: B018 - computed (and checked) now, in this order
        self._check_satisfiable()

    @property
    def parameter_kinds(self) -> Mapping[str, str]:
        """``{parameter: kind}`` of every parameter of the source (the paper's, or the template's)."""
        return DESIGN_PARAMETERS if self.parameters is None else self.kinds

    @property
    def is_template(self) -> bool:
        """The space is over a template's arguments (not the paper's hand)."""
        return self.parameters is not None

    def default(self, p: str) -> float:
        """The source's value of parameter ``p`` (the base hand's, or the template's default)."""
        if self.parameters is not None:
            return float(self.parameters[p])
        assert self.base is not None
        return self.base.value(p)

    @cached_property
    def leader(self) -> dict[str, str]:
        """``{follower: leader}`` of every tied parameter."""
        leader: dict[str, str] = {}
        for g in self.groups:
            for tie in g.ties():
                for p in tie:
                    parameter_kind(p, "group", self.parameter_kinds)
                if len(set(tie)) != len(tie) or len(tie) < 2:
                    raise ConfigError("group", f"parameters {list(tie)}: a group ties two or more distinct parameters")
                if len({self.parameter_kinds[p] for p in tie}) > 1:
                    raise ConfigError("group", f"parameters {list(tie)} mix lengths and angles")
                head = leader.get(tie[0], tie[0])
                for p in tie[1:]:
                    if p in leader or p == head:
                        raise ConfigError(f"group {list(tie)}", f"parameter {p!r} is already tied")
                    leader[p] = head
        for p in list(leader):  # a leader of one group may follow in a later one
            seen = {p}
            while leader[p] in leader:
                leader[p] = leader[leader[p]]
                if leader[p] in seen:
                    raise ConfigError("group", f"parameter {p!r} is tied in a cycle")
                seen.add(leader[p])
        for v in self.variables:
            if v.name in leader:
                head = leader[v.name]
                raise ConfigError(f"variable {v.name!r}", f"is tied to {head!r} by a group; make {head!r} the variable")
        return leader

    @cached_property
    def all_constraints(self) -> tuple[Constraint, ...]:
        """The user's constraints, then the paper rules that apply."""
        rules = self._paper_rules() if self.paper_rules else []
        user = {(c.kind, frozenset(c.parameters)) for c in self.constraints}
        return (*self.constraints, *(c for c in rules if (c.kind, frozenset(c.parameters)) not in user))

    @property
    def free(self) -> tuple[Variable, ...]:
        """The variables that are searched (not determined by a sum)."""
        return tuple(v for v in self.variables if v.name not in self.dependents)

    @property
    def is_finite(self) -> bool:
        """Every variable is on a grid."""
        return all(v.step is not None for v in self.variables)

    def resolve(self, p: str) -> str:
        """The parameter ``p`` takes its value from: its group's leader, or itself."""
        return self.leader.get(p, p)

    def _paper_rules(self) -> list[Constraint]:
        assert self.base is not None
        var = {v.name for v in self.variables}
        out, ruled = [], set()
        for chain, params in CHAIN_LENGTHS.items():
            resolved = tuple(self.resolve(p) for p in params)  # a chain a [[group]] ties to a variable obeys them too
            if any(p in var for p in resolved) and resolved not in ruled:  # (a whole tied chain: its leader's rules)
                ruled.add(resolved)
                total = round12(math.fsum(self.base.lengths_of(chain)))
                out += [Constraint("sum", params, total, default=True), Constraint("order", params, default=True)]
                out.append(Constraint("minimum", params, self.minimum, default=True))
        return out

    @cached_property
    def dependents(self) -> dict[str, int]:
        """``{variable: index of the sum constraint that determines it}``."""
        var = {v.name for v in self.variables}
        dependents: dict[str, int] = {}
        for i, c in enumerate(self.all_constraints):
            if c.kind != "sum":
                continue
            resolved = [self.resolve(p) for p in c.parameters]
            if len(set(resolved)) != len(resolved):
                continue  # a tied parameter counted twice: keep the sum as a check
            for p in reversed(resolved):
                if p in var and p not in dependents:
                    dependents[p] = i
                    break
        return dependents

    def _check_satisfiable(self) -> None:
        """Constraints no variable touches must hold for the base hand; continuous sums need a dependent."""
        var = {v.name for v in self.variables}
        for i, c in enumerate(self.all_constraints):
            touched = {self.resolve(p) for p in c.parameters} & var
            if not touched:
                values = {p: self.default(p) for p in c.parameters}
                if c.violation(values) > self.tolerance:
                    raise ConfigError(
                        f"constraint {c.describe()}",
                        "involves no variable and does not hold for the base hand: no design is feasible",
                    )
            elif c.kind == "sum" and i not in self.dependents.values():
                if any(v.step is None for v in self.variables if v.name in touched):
                    raise ConfigError(
                        f"constraint {c.describe()}",
                        "every variable of this sum is determined by another sum; an equality over continuous "
                        "variables needs one variable of its own",
                    )

    def complete(self, free_values: Sequence[float]) -> dict[str, float]:
        """Every variable's value from the free variables' values (dependent ones computed, in variable order)."""
        free = self.free
        if len(free_values) != len(free):
            raise InvalidParameterError(
                f"{len(free_values)} values for {len(free)} free variables {[v.name for v in free]}", name="free_values"
            )
        values = {v.name: float(x) for v, x in zip(free, free_values)}
        constraints = self.all_constraints
        pending = dict(self.dependents)
        while pending:
            progressed = False
            for name, i in list(pending.items()):
                c = constraints[i]
                others = [self.resolve(p) for p in c.parameters if self.resolve(p) != name]
                if any(o in pending for o in others):
                    continue
                assert c.value is not None
                values[name] = round12(c.value - math.fsum(self.value_of(o, values) for o in others))
                del pending[name]
                progressed = True
            if not progressed:  # pragma: no cover - dependents of sums over each other's dependents
                raise ConfigError("constraint", f"the sums determining {sorted(pending)} depend on each other")
        return {v.name: values[v.name] for v in self.variables}

    def value_of(self, p: str, values: Mapping[str, float]) -> float:
        """Parameter ``p``'s value in the design ``values`` (its leader's; its default when no variable sets it)."""
        p = self.resolve(p)
        return values[p] if p in values else self.default(p)

    def parameter_values(self, values: Mapping[str, float]) -> dict[str, float]:
        """Every variable and every parameter tied to one, from the variables' values."""
        out = dict(values)
        for follower, head in self.leader.items():
            out[follower] = self.value_of(head, values)
        return out

    def violation(self, values: Mapping[str, float]) -> float:
        """Total violation of the constraints and of the dependent variables' bounds and grids (0: feasible)."""
        total = 0.0
        for c in self.all_constraints:
            v = c.violation({p: self.value_of(p, values) for p in c.parameters})
            if v > self.tolerance:
                total += v
        for var in self.variables:
            if var.name in self.dependents and not var.admits(values[var.name], self.tolerance):
                total += max(var.lower - values[var.name], values[var.name] - var.upper, 0.0) or self.tolerance * 10
        return total

    def params(self, values: Mapping[str, float]) -> HandParameters:
        """The paper hand of a design (ConfigError for a template's space: use :meth:`parameter_values`)."""
        if self.base is None:
            raise ConfigError("hand", "a template's design space has no paper hand parameters")
        return self.base.with_values(self.parameter_values(values))

    def snap(self, free_values: Sequence[float]) -> dict[str, float]:
        """The design nearest the free values (each snapped to its variable), completed."""
        return self.complete([v.snap(x) for v, x in zip(self.free, free_values)])

    def from_unit(self, u: Sequence[float]) -> dict[str, float]:
        """The design at unit coordinates ``u`` (one in [0, 1] per free variable)."""
        return self.complete([v.from_unit(x) for v, x in zip(self.free, u)])

    def to_unit(self, values: Mapping[str, float]) -> np.ndarray:
        """Unit coordinates of a design's free variables."""
        return np.array([v.to_unit(values[v.name]) for v in self.free])

    def key(self, values: Mapping[str, float]) -> tuple[float, ...]:
        """Hashable identity of a design: its variables' values, rounded to 12 significant digits."""
        return tuple(round12(values[v.name]) for v in self.variables)

    def enumerate(self, *, limit: int = MAX_DESIGNS) -> list[dict[str, float]]:
        """Every feasible design of a finite space (see :func:`~hand_design.study.space_designs.enumerate_designs`)."""
        return enumerate_designs(self, limit=limit)

    def sample(self, n: int, seed: int, *, max_tries: int = 10_000) -> list[dict[str, float]]:
        """``n`` distinct feasible designs, uniform (see :func:`~hand_design.study.space_designs.sample_designs`)."""
        return sample_designs(self, n, seed, max_tries=max_tries)

    def describe(self) -> list[str]:
        """Lines describing the space: variables, groups, constraints."""
        lines = []
        for v in self.variables:
            k = v.kind or NUMBER
            step = "continuous" if v.step is None else f"step {show_value(k, v.step)}{unit_suffix(k)}"
            role = " (dependent)" if v.name in self.dependents else ""
            bounds = f"[{show_value(k, v.lower)}, {show_value(k, v.upper)}]{unit_suffix(k)}"
            lines.append(f"- `{v.name}` in {bounds}, {step}{role}")
        for g in self.groups:
            tied, note = (g.chains, " (all but the base offset)") if g.chains else (g.parameters, "")
            lines.append(f"- group: {', '.join(tied[1:])} follow {tied[0]}{note}")
        for c in self.all_constraints:
            lines.append(f"- constraint: {c.describe()}" + (" (paper rule)" if c.default else ""))
        return lines

    def as_dict(self) -> dict[str, object]:
        """The space's TOML tables: ``space``, ``variable``, ``constraint`` and ``group``."""
        doc: dict[str, object] = {
            "space": {"paper_rules": self.paper_rules, "minimum": self.minimum, "tolerance": self.tolerance},
            "variable": [v.as_dict() for v in self.variables],
        }
        for name, items in (("constraint", self.constraints), ("group", self.groups)):
            if items:
                doc[name] = [x.as_dict() for x in items]
        return doc


def paper_space(
    base: HandParameters | None = None, *, length_step: float = 0.01, minimum: float = 0.10
) -> ParameterSpace:
    """The paper's design space: thumb and index lengths on a grid, middle to little tied to the index.

    With the paper rules it holds the 48 thumb x 27 finger designs of :func:`hand_design.design_sets.paper_design_set`.
    """
    base = HandParameters() if base is None else base
    variables = []
    for chain in ("thumb", "index"):
        upper = round12(math.fsum(base.lengths_of(chain)) - 2 * minimum)
        variables += [Variable(p, minimum, upper, length_step) for p in CHAIN_LENGTHS[chain]]
    return ParameterSpace(
        base=base, variables=tuple(variables), groups=(Group.of_chains(FINGER_NAMES),), minimum=minimum
    )
