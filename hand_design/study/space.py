"""A design space beyond the paper's: template parameters with bounds, constraints and groups.

A design *variable* is an argument of the hand's source. For the paper's
template it is one of :data:`hand_design.hand_parameters.DESIGN_PARAMETERS` (a phalanx
length of any chain, a chain's base position or orientation, a joint limit), of
kind ``"length"`` or ``"angle"``. For any other Xacro template it is one of the
template's declared numeric ``xacro:arg`` s (kind ``"number"``: in the model's
units, as the template takes it), and the space is built on the template's
defaults (``ParameterSpace(parameters={name: default})``) instead of a
:class:`~hand_design.hand_parameters.HandParameters`. Each variable has
bounds and either a grid step or none (continuous). *Constraints* restrict the
combinations: a sum of parameters equals a value, parameters are ordered
(non-increasing), or each is at least (or at most) a value. *Groups* tie
parameters together: every parameter of a group takes the value of its first
one (``chains = ["index", "middle", "ring", "little"]`` ties every finger
parameter but the base offset to the index finger's, which is the paper's
assumption).

On the paper's template, by default, the paper's rules hold for every chain with a length variable: its
three lengths sum to the chain's length in the base hand, are non-increasing
proximal to distal, and are at least the minimum (0.10). A constraint of the
same kind over the same parameters replaces the default one (a sum of 0.40 for
a shorter little finger); ``paper_rules = false`` drops them all. They never apply to
another template.

A sum constraint over variables determines one of them: the last variable of
the sum that no other sum determines is *dependent* (``value - sum(others)``),
and only the other, *free*, variables are searched. A dependent variable must
still lie within its bounds and on its grid.

Values are in the package's units: lengths are fractions of the hand length,
angles are radians (the TOML gives angles in degrees, in keys ending ``_deg``;
:func:`hand_design.study.optimise_config.read_space` reads the TOML tables).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..exceptions import ConfigError, GridTooLargeError, InvalidParameterError, UnknownNameError
from ..hand_parameters import DESIGN_PARAMETERS, HandParameters
from ..params import FINGER_NAMES

#: Kind of a template argument that is not one of the paper's parameters (model units, shown as given).
NUMBER = "number"

#: Constraint kinds.
CONSTRAINT_KINDS: tuple[str, ...] = ("sum", "order", "minimum", "maximum")
#: Length parameters of each chain, proximal to distal.
CHAIN_LENGTHS: dict[str, tuple[str, ...]] = {
    "thumb": ("thumb_metacarpal", "thumb_proximal", "thumb_distal"),
    **{f: (f"{f}_proximal", f"{f}_middle", f"{f}_distal") for f in FINGER_NAMES},
}
#: Parameters a chain group ties (every parameter of the chain except its base offset ``{chain}_offset``).
GROUP_SUFFIXES: tuple[str, ...] = (
    "proximal", "middle", "distal", "dx", "dy", "dz", "roll", "pitch", "yaw",
    *(f"q{k}_{b}" for k in range(2, 6) for b in ("lower", "upper")),
)  # fmt: skip
#: Most candidate grid points of one block of an exhaustive enumeration.
MAX_BLOCK_CANDIDATES = 20_000_000
#: Most designs of an exhaustive enumeration.
MAX_DESIGNS = 2_000_000


def parameter_kind(name: str, key: str = "variable", kinds: Mapping[str, str] | None = None) -> str:
    """``"length"``, ``"angle"`` or ``"number"`` of parameter ``name`` (of ``kinds``; the paper's by default).

    Raises:
        UnknownNameError: ``name`` is not a parameter (the message lists the valid ones).

    """
    kinds = DESIGN_PARAMETERS if kinds is None else kinds
    if not isinstance(name, str) or name not in kinds:
        what = "design parameter" if kinds is DESIGN_PARAMETERS else "template argument"
        raise UnknownNameError(what, name, sorted(kinds), note=f"(in {key})")
    return kinds[name]


def _unit(kind: str) -> str:
    return " deg" if kind == "angle" else ""


def _show(kind: str, value: float) -> str:
    return f"{math.degrees(value):.12g}" if kind == "angle" else f"{value:.12g}"


@dataclass(frozen=True)
class Variable:
    """One design variable.

    Attributes:
        name: The design parameter (xacro argument) it sets.
        lower: Lower bound [length, or rad].
        upper: Upper bound.
        step: Grid step (values ``lower + k step``), or None when continuous.
        kind: ``"length"``, ``"angle"`` or ``"number"``; None: the paper parameter's kind
            (an error when ``name`` is none of the paper's).

    """

    name: str
    lower: float
    upper: float
    step: float | None = None
    kind: str | None = None

    def __post_init__(self) -> None:
        kind = parameter_kind(self.name) if self.kind is None else self.kind
        object.__setattr__(self, "kind", kind)
        key = f"variable {self.name!r}"
        u = _unit(kind)
        for attr in ("lower", "upper") + (("step",) if self.step is not None else ()):
            v = getattr(self, attr)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ConfigError(key, f"{attr} {v!r} must be a finite number")
        if not self.lower <= self.upper:
            raise ConfigError(
                key,
                f"bounds [{_show(kind, self.lower)}, {_show(kind, self.upper)}]{u} are impossible; need lower <= upper",
            )
        if self.step is not None:
            if not self.step > 0:
                raise ConfigError(key, f"step {_show(kind, self.step)}{u} must be > 0")
            n = (self.upper - self.lower) / self.step
            if abs(n - round(n)) > 1e-6 * max(1.0, n):
                raise ConfigError(
                    key,
                    f"step {_show(kind, self.step)}{u} does not divide the bounds "
                    f"[{_show(kind, self.lower)}, {_show(kind, self.upper)}]{u}",
                )
            if round(n) + 1 > MAX_BLOCK_CANDIDATES:
                raise ConfigError(key, f"{round(n) + 1} grid values; at most {MAX_BLOCK_CANDIDATES} are allowed")

    @property
    def count(self) -> int | None:
        """Number of grid values, or None when continuous."""
        return None if self.step is None else round((self.upper - self.lower) / self.step) + 1

    def at(self, k: int) -> float:
        """The ``k``-th grid value (rounded to 12 significant digits, so 0.1 + 7 x 0.01 is 0.17)."""
        assert self.step is not None
        return _clean(self.lower + k * self.step)

    def grid(self) -> list[float]:
        """Every grid value."""
        assert self.count is not None
        return [self.at(k) for k in range(self.count)]

    def snap(self, value: float) -> float:
        """The nearest admissible value: clipped to the bounds, on the grid if there is one."""
        v = min(max(float(value), self.lower), self.upper)
        if self.step is None:
            return v
        assert self.count is not None
        return self.at(min(self.count - 1, max(0, round((v - self.lower) / self.step))))

    def from_unit(self, u: float) -> float:
        """The value at fraction ``u`` of the bounds (snapped)."""
        return self.snap(self.lower + float(u) * (self.upper - self.lower))

    def to_unit(self, value: float) -> float:
        """Fraction of the bounds of ``value`` (0.5 for a fixed variable)."""
        span = self.upper - self.lower
        return 0.5 if span == 0 else (value - self.lower) / span

    def admits(self, value: float, tol: float) -> bool:
        """Whether ``value`` lies within the bounds and on the grid (within ``tol``)."""
        if not (self.lower - tol <= value <= self.upper + tol):
            return False
        if self.step is None:
            return True
        k = (value - self.lower) / self.step
        return abs(k - round(k)) * self.step <= tol

    def as_dict(self) -> dict[str, object]:
        """The TOML table of the variable (degrees for angles)."""
        deg = self.kind == "angle"
        f = math.degrees if deg else float
        sfx = "_deg" if deg else ""
        out: dict[str, object] = {
            "name": self.name,
            f"lower{sfx}": _clean(f(self.lower)),
            f"upper{sfx}": _clean(f(self.upper)),
        }
        if self.step is None:
            out["continuous"] = True
        else:
            out[f"step{sfx}"] = _clean(f(self.step))
        return out


def _clean(x: float) -> float:
    return float(f"{x:.12g}")


@dataclass(frozen=True)
class Constraint:
    """One constraint on design parameters.

    Attributes:
        kind: ``sum`` (the parameters sum to ``value``), ``order`` (non-increasing),
            ``minimum`` / ``maximum`` (each parameter at least / at most ``value``).
        parameters: The parameters, in order.
        value: The sum, minimum or maximum [length, or rad]; None for ``order``.
        default: One of the paper's rules (added unless replaced).
        unit: The parameters' kind (``"length"``, ``"angle"``, ``"number"``); None: the paper's.

    """

    kind: str
    parameters: tuple[str, ...]
    value: float | None = None
    default: bool = False
    unit: str | None = None

    def __post_init__(self) -> None:
        key = f"constraint {self.kind} {list(self.parameters)}"
        if self.kind not in CONSTRAINT_KINDS:
            raise UnknownNameError("constraint kind", self.kind, CONSTRAINT_KINDS)
        if not self.parameters:
            raise ConfigError(key, "names no parameters")
        if self.unit is None:
            kinds = {parameter_kind(p, key) for p in self.parameters}
            object.__setattr__(self, "unit", next(iter(kinds)))
        else:
            kinds = {self.unit}
        if len(kinds) > 1:
            raise ConfigError(key, "mixes lengths and angles; a constraint compares one kind of parameter")
        if len(set(self.parameters)) != len(self.parameters):
            raise ConfigError(key, "names a parameter twice")
        if self.kind == "order":
            if self.value is not None:
                raise ConfigError(key, "an order constraint takes no value")
            if len(self.parameters) < 2:
                raise ConfigError(key, "an order constraint needs at least two parameters")
        elif self.value is None or not math.isfinite(self.value):
            raise ConfigError(key, f"a {self.kind} constraint needs a finite value")

    @property
    def parameter_kind(self) -> str:
        """``"length"``, ``"angle"`` or ``"number"``."""
        assert self.unit is not None
        return self.unit

    def violation(self, values: Mapping[str, float]) -> float:
        """How far ``values`` are from satisfying the constraint (0 when satisfied)."""
        x = [values[p] for p in self.parameters]
        if self.kind == "sum":
            assert self.value is not None
            return abs(math.fsum(x) - self.value)
        if self.kind == "order":
            return sum(max(0.0, b - a) for a, b in itertools.pairwise(x))
        assert self.value is not None
        if self.kind == "minimum":
            return sum(max(0.0, self.value - v) for v in x)
        return sum(max(0.0, v - self.value) for v in x)

    def describe(self) -> str:
        """One line: ``thumb_metacarpal + thumb_proximal + thumb_distal = 0.51``."""
        k = self.parameter_kind
        if self.kind == "sum":
            assert self.value is not None
            return " + ".join(self.parameters) + f" = {_show(k, self.value)}{_unit(k)}"
        if self.kind == "order":
            return " >= ".join(self.parameters)
        assert self.value is not None
        op = ">=" if self.kind == "minimum" else "<="
        return ", ".join(self.parameters) + f" {op} {_show(k, self.value)}{_unit(k)}"

    def as_dict(self) -> dict[str, object]:
        """The TOML table of the constraint."""
        out: dict[str, object] = {"kind": self.kind, "parameters": list(self.parameters)}
        if self.value is not None:
            if self.parameter_kind == "angle":
                out["value_deg"] = _clean(math.degrees(self.value))
            else:
                out["value"] = _clean(self.value)
        return out


@dataclass(frozen=True)
class Group:
    """Parameters tied together: each takes the value of the first."""

    parameters: tuple[str, ...]
    chains: tuple[str, ...] = ()

    @classmethod
    def of_chains(cls, chains: Sequence[str]) -> Group:
        """Tie every parameter of ``chains[1:]`` (but the base offset) to ``chains[0]``'s."""
        chains = tuple(chains)
        for c in chains:
            if c not in FINGER_NAMES:
                raise UnknownNameError("finger of a group", c, FINGER_NAMES)
        if len(chains) < 2:
            raise ConfigError("group", f"chains {list(chains)} tie nothing; a group needs at least two")
        return cls(parameters=(), chains=chains)

    def ties(self) -> list[tuple[str, ...]]:
        """Each tuple of tied parameters, leader first."""
        if self.chains:
            return [tuple(f"{c}_{s}" for c in self.chains) for s in GROUP_SUFFIXES]
        return [self.parameters]

    def as_dict(self) -> dict[str, object]:
        """The TOML table of the group."""
        return {"chains": list(self.chains)} if self.chains else {"parameters": list(self.parameters)}


@dataclass(frozen=True)
class ParameterSpace:
    """Variables, constraints and groups over a base hand (the paper's template) or a template's arguments.

    Give exactly one of ``base`` and ``parameters``.

    Attributes:
        base: The paper hand whose parameters the variables change.
        variables: The design variables.
        constraints: Constraints given by the user.
        groups: Tied parameters.
        paper_rules: Add the paper's rules (sum, order, minimum) for every chain with a length variable.
        minimum: The paper rules' minimum length.
        tolerance: Tolerance of equality constraints and grid membership.
        parameters: ``{argument: default}`` of a template's numeric arguments (a template space);
            its variables, constraints and groups name these. The paper's rules never apply.
        kinds: ``{argument: kind}`` of ``parameters`` (``"number"`` for each when empty).

    Raises:
        ConfigError: No variable, a variable declared twice or tied, bad groups, unsatisfiable constraints.
        UnknownNameError: A variable, constraint or group names no parameter of the source.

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
    _derived: dict = field(default_factory=dict, init=False, repr=False, compare=False)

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
        # a leader of one group may be a follower of a later one: resolve chains
        for p in list(leader):
            seen = {p}
            while leader[p] in leader:
                leader[p] = leader[leader[p]]
                if leader[p] in seen:
                    raise ConfigError("group", f"parameter {p!r} is tied in a cycle")
                seen.add(leader[p])
        for n in names:
            if n in leader:
                raise ConfigError(
                    f"variable {n!r}", f"is tied to {leader[n]!r} by a group; make {leader[n]!r} the variable"
                )
        self._derived["leader"] = leader
        constraints = list(self.constraints)
        if self.paper_rules:
            constraints += [c for c in self._paper_rules() if not any(_replaces(u, c) for u in self.constraints)]
        self._derived["constraints"] = tuple(constraints)
        self._derived["dependents"] = self._choose_dependents()
        self._check_satisfiable()

    # ------------------------------------------------------------------ structure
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

    @property
    def leader(self) -> dict[str, str]:
        """``{follower: leader}`` of every tied parameter."""
        return self._derived["leader"]

    @property
    def all_constraints(self) -> tuple[Constraint, ...]:
        """The user's constraints, then the paper rules that apply."""
        return self._derived["constraints"]

    @property
    def dependents(self) -> dict[str, int]:
        """``{variable: index of the sum constraint that determines it}``."""
        return self._derived["dependents"]

    @property
    def free(self) -> tuple[Variable, ...]:
        """The variables that are searched (not determined by a sum)."""
        return tuple(v for v in self.variables if v.name not in self.dependents)

    @property
    def is_finite(self) -> bool:
        """Every variable is on a grid."""
        return all(v.step is not None for v in self.variables)

    def _resolve(self, p: str) -> str:
        return self.leader.get(p, p)

    def _paper_rules(self) -> list[Constraint]:
        assert self.base is not None
        var = {v.name for v in self.variables}
        out = []
        for chain, params in CHAIN_LENGTHS.items():
            if not any(p in var for p in params):
                continue
            total = _clean(math.fsum(self.base.lengths_of(chain)))
            out += [
                Constraint("sum", params, total, default=True),
                Constraint("order", params, default=True),
                Constraint("minimum", params, self.minimum, default=True),
            ]
        return out

    def _choose_dependents(self) -> dict[str, int]:
        var = {v.name for v in self.variables}
        dependents: dict[str, int] = {}
        for i, c in enumerate(self.all_constraints):
            if c.kind != "sum":
                continue
            resolved = [self._resolve(p) for p in c.parameters]
            if len(set(resolved)) != len(resolved):
                continue  # a tied parameter counted twice: keep the sum as a check
            for p in reversed(resolved):
                if p in var and p not in dependents:
                    dependents[p] = i
                    break
        return dependents

    def _check_satisfiable(self) -> None:
        """Constraints that no variable touches must hold for the base hand; continuous sums need a dependent."""
        var = {v.name for v in self.variables}
        for i, c in enumerate(self.all_constraints):
            touched = {self._resolve(p) for p in c.parameters} & var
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

    # ------------------------------------------------------------------ designs
    def complete(self, free_values: Sequence[float]) -> dict[str, float]:
        """Every variable's value from the free variables' values (dependent ones computed, in variable order)."""
        free = self.free
        if len(free_values) != len(free):
            raise InvalidParameterError(
                f"{len(free_values)} values for {len(free)} free variables {[v.name for v in free]}",
                name="free_values",
            )
        values = {v.name: float(x) for v, x in zip(free, free_values)}
        constraints = self.all_constraints
        pending = dict(self.dependents)
        while pending:
            progressed = False
            for name, i in list(pending.items()):
                c = constraints[i]
                others = [self._resolve(p) for p in c.parameters if self._resolve(p) != name]
                if any(o in pending for o in others):
                    continue
                assert c.value is not None
                values[name] = _clean(c.value - math.fsum(self._value(o, values) for o in others))
                del pending[name]
                progressed = True
            if not progressed:  # pragma: no cover - dependents of sums over each other's dependents
                raise ConfigError("constraint", f"the sums determining {sorted(pending)} depend on each other")
        return {v.name: values[v.name] for v in self.variables}

    def _value(self, p: str, values: Mapping[str, float]) -> float:
        p = self._resolve(p)
        return values[p] if p in values else self.default(p)

    def parameter_values(self, values: Mapping[str, float]) -> dict[str, float]:
        """Every variable and every parameter tied to one, from the variables' values."""
        out = dict(values)
        for follower, head in self.leader.items():
            out[follower] = self._value(head, values)
        return out

    def violation(self, values: Mapping[str, float]) -> float:
        """Total violation of the constraints and of the dependent variables' bounds and grids (0: feasible)."""
        total = 0.0
        for c in self.all_constraints:
            v = c.violation({p: self._value(p, values) for p in c.parameters})
            if v > self.tolerance:
                total += v
        for var in self.variables:
            if var.name in self.dependents and not var.admits(values[var.name], self.tolerance):
                total += max(var.lower - values[var.name], values[var.name] - var.upper, 0.0) or self.tolerance * 10
        return total

    def params(self, values: Mapping[str, float]) -> HandParameters:
        """The paper hand of a design (the base hand with the variables and their tied parameters set).

        Raises:
            ConfigError: The space is over a template's arguments (use :meth:`parameter_values`).

        """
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
        return tuple(_clean(values[v.name]) for v in self.variables)

    def blocks(self) -> list[list[Variable]]:
        """Free variables split into groups that no constraint links (each enumerated on its own)."""
        free = self.free
        index = {v.name: i for i, v in enumerate(free)}
        parent = list(range(len(free)))

        def find(i: int) -> int:
            while parent[i] != i:
                parent[i] = parent[parent[i]]
                i = parent[i]
            return i

        dependents = self.dependents
        for c in self.all_constraints:
            members: set[int] = set()
            for p in c.parameters:
                r = self._resolve(p)
                if r in index:
                    members.add(index[r])
                elif r in dependents:  # a dependent links the free variables of its sum
                    for q in self.all_constraints[dependents[r]].parameters:
                        if self._resolve(q) in index:
                            members.add(index[self._resolve(q)])
            ms = sorted(members)
            for a in ms[1:]:
                parent[find(a)] = find(ms[0])
        groups: dict[int, list[Variable]] = {}
        for i, v in enumerate(free):
            groups.setdefault(find(i), []).append(v)
        return list(groups.values())

    def enumerate(self, *, limit: int = MAX_DESIGNS) -> list[dict[str, float]]:
        """Every feasible design of a finite space, in lexicographic order of the free variables.

        Raises:
            ConfigError: A variable is continuous.
            GridTooLargeError: A block has more than :data:`MAX_BLOCK_CANDIDATES` grid points, or
                the space more than ``limit`` feasible designs.

        """
        cont = [v.name for v in self.variables if v.step is None]
        if cont:
            raise ConfigError(
                f"variable {cont[0]!r}", "is continuous; an exhaustive search needs a step for every variable"
            )
        free = self.free
        order = {v.name: i for i, v in enumerate(free)}
        per_block: list[tuple[list[Variable], list[dict[str, float]]]] = []
        for block in self.blocks():
            size = math.prod(v.count or 1 for v in block)
            if size > MAX_BLOCK_CANDIDATES:
                raise GridTooLargeError(
                    f"variables {[v.name for v in block]} span {size:,} grid points "
                    f"(at most {MAX_BLOCK_CANDIDATES:,} per linked block); use method cmaes or nsga2, or coarser steps"
                )
            feasible = [part for part in self._block_designs(block) if part is not None]
            per_block.append((block, feasible))
        total = math.prod(len(f) for _, f in per_block)
        if total == 0:
            raise ConfigError("variable", "no design satisfies the constraints")
        if total > limit:
            raise GridTooLargeError(
                f"the design space has {total:,} feasible designs (at most {limit:,} for an exhaustive "
                "search); use method cmaes or nsga2, or coarser steps"
            )
        out = []
        for combo in itertools.product(*(f for _, f in per_block)):
            free_values: dict[str, float] = {}
            for part in combo:
                free_values.update(part)
            vals = self.complete([free_values[v.name] for v in free])
            out.append(vals)
        out.sort(key=lambda d: tuple(d[v.name] for v in sorted(free, key=lambda v: order[v.name])))
        return out

    def _block_designs(self, block: list[Variable]) -> Iterator[dict[str, float] | None]:
        """Each grid point of ``block`` whose block-local constraints hold (others ``None``)."""
        ok = self._block_check(block)
        names = [v.name for v in block]
        for point in itertools.product(*(v.grid() for v in block)):
            part = dict(zip(names, point))
            yield part if ok(part) else None

    def _block_check(self, block: list[Variable]) -> Callable[[Mapping[str, float]], bool]:
        """A test of the constraints (and dependent variables) that involve ``block``, for its values alone."""
        mine = {v.name for v in block}
        deps = {
            d
            for d, i in self.dependents.items()
            if any(self._resolve(p) in mine for p in self.all_constraints[i].parameters)
        }
        relevant = [c for c in self.all_constraints if {self._resolve(p) for p in c.parameters} & (mine | deps)]
        placeholders = {v.name: v.snap(v.lower) for v in self.free if v.name not in mine}  # other blocks' values
        dep_vars = [v for v in self.variables if v.name in deps]

        def ok(part: Mapping[str, float]) -> bool:
            vals = {**placeholders, **part}
            full = self.complete([vals[v.name] for v in self.free])
            for c in relevant:
                if c.violation({p: self._value(p, full) for p in c.parameters}) > self.tolerance:
                    return False
            return all(var.admits(full[var.name], self.tolerance) for var in dep_vars)

        return ok

    def sample(self, n: int, seed: int, *, max_tries: int = 10_000) -> list[dict[str, float]]:
        """``n`` distinct feasible designs, uniform over the feasible grid points (or the continuous box).

        Each block of linked variables (see :meth:`blocks`) is drawn on its own, by
        rejection of its constraint violations: feasibility factorises over the blocks,
        so the product of uniform draws per block is uniform over the feasible designs,
        and a space of several ordered chains needs no more draws than its worst chain.
        A finite space with at most ``4 n`` grid points takes every feasible design
        (or a seeded choice of ``n`` among them).

        Raises:
            ConfigError: A block found no feasible value in ``max_tries`` draws, or fewer than
                ``n`` distinct designs were found.

        """
        rng = np.random.default_rng(seed)
        if self.is_finite and math.prod(v.count or 1 for v in self.free) <= 4 * n:
            designs = self.enumerate()
            if len(designs) <= n:
                return designs
            pick = rng.choice(len(designs), size=n, replace=False)
            return [designs[i] for i in sorted(pick)]
        blocks = [(block, self._block_check(block)) for block in self.blocks()]
        out: dict[tuple[float, ...], dict[str, float]] = {}
        draws = 0
        while len(out) < n and draws < max_tries * n:
            values: dict[str, float] = {}
            for block, ok in blocks:
                for _ in range(max_tries):
                    draws += 1
                    part = {v.name: v.from_unit(u) for v, u in zip(block, rng.random(len(block)))}
                    if ok(part):
                        values.update(part)
                        break
                else:
                    raise ConfigError(
                        "normalisation.samples",
                        f"no feasible value of {[v.name for v in block]} in {max_tries} draws; "
                        "the constraints leave almost none of their box: narrow the bounds",
                    )
            d = self.complete([values[v.name] for v in self.free])
            if self.violation(d) == 0.0:
                out.setdefault(self.key(d), d)
        if len(out) < n:
            raise ConfigError(
                "normalisation.samples",
                f"found only {len(out)} distinct feasible designs; lower the sample size or widen the space",
            )
        return list(out.values())

    # ------------------------------------------------------------------ text
    def describe(self) -> list[str]:
        """Lines describing the space: variables, groups, constraints."""
        lines = []
        for v in self.variables:
            k = v.kind or NUMBER
            step = "continuous" if v.step is None else f"step {_show(k, v.step)}{_unit(k)}"
            role = " (dependent)" if v.name in self.dependents else ""
            lines.append(f"- `{v.name}` in [{_show(k, v.lower)}, {_show(k, v.upper)}]{_unit(k)}, {step}{role}")
        for g in self.groups:
            if g.chains:
                lines.append(f"- group: {', '.join(g.chains[1:])} follow {g.chains[0]} (all but the base offset)")
            else:
                lines.append(f"- group: {', '.join(g.parameters[1:])} follow {g.parameters[0]}")
        for c in self.all_constraints:
            lines.append(f"- constraint: {c.describe()}" + (" (paper rule)" if c.default else ""))
        return lines

    def as_dict(self) -> dict[str, object]:
        """The space's TOML tables: ``space``, ``variable``, ``constraint`` and ``group``."""
        doc: dict[str, object] = {
            "space": {"paper_rules": self.paper_rules, "minimum": self.minimum, "tolerance": self.tolerance}
        }
        doc["variable"] = [v.as_dict() for v in self.variables]
        if self.constraints:
            doc["constraint"] = [c.as_dict() for c in self.constraints]
        if self.groups:
            doc["group"] = [g.as_dict() for g in self.groups]
        return doc


def _replaces(user: Constraint, rule: Constraint) -> bool:
    return user.kind == rule.kind and set(user.parameters) == set(rule.parameters)


def paper_space(
    base: HandParameters | None = None, *, length_step: float = 0.01, minimum: float = 0.10
) -> ParameterSpace:
    """The paper's design space: thumb and index lengths on a grid, middle to little tied to the index.

    With the paper rules (sums 0.51 and 0.45, ordered, at least 0.10) it holds the
    48 thumb x 27 finger designs of :func:`hand_design.design_sets.paper_design_set`.
    """
    base = HandParameters() if base is None else base
    variables = []
    for chain in ("thumb", "index"):
        total = math.fsum(base.lengths_of(chain))
        upper = _clean(total - 2 * minimum)
        for p in CHAIN_LENGTHS[chain]:
            variables.append(Variable(p, minimum, upper, length_step))
    return ParameterSpace(
        base=base,
        variables=tuple(variables),
        groups=(Group.of_chains(FINGER_NAMES),),
        minimum=minimum,
    )


__all__ = [
    "CHAIN_LENGTHS",
    "CONSTRAINT_KINDS",
    "Constraint",
    "Group",
    "ParameterSpace",
    "Variable",
    "paper_space",
]
