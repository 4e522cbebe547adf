"""Design variables, constraints and groups: the terms of a design space (docs/method.md, "Design spaces").

A variable is a paper design parameter (kind ``"length"`` or ``"angle"``, radians) or a template's numeric
argument (kind ``"number"``, model units).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from ..exceptions import ConfigError, UnknownNameError
from ..hand_parameters import DESIGN_PARAMETERS
from ..params import FINGER_NAMES

#: Kind of a template argument (model units, shown as given).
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
#: Most candidate grid points of one block of an exhaustive enumeration (and grid values of one variable).
MAX_BLOCK_CANDIDATES = 20_000_000


def parameter_kind(name: str, key: str = "variable", kinds: Mapping[str, str] | None = None) -> str:
    """``"length"``, ``"angle"`` or ``"number"`` of parameter ``name`` (of ``kinds``, the paper's by default)."""
    kinds = DESIGN_PARAMETERS if kinds is None else kinds
    if not isinstance(name, str) or name not in kinds:
        what = "design parameter" if kinds is DESIGN_PARAMETERS else "template argument"
        raise UnknownNameError(what, name, sorted(kinds), note=f"(in {key})")
    return kinds[name]


def unit_suffix(kind: str) -> str:
    """``" deg"`` after an angle, nothing after another kind of value."""
    return " deg" if kind == "angle" else ""


def show_value(kind: str, value: float) -> str:
    """``value`` as shown to the user (an angle in degrees), 12 significant digits."""
    return f"{math.degrees(value):.12g}" if kind == "angle" else f"{value:.12g}"


def round12(x: float) -> float:
    """``x`` rounded to 12 significant digits (so 0.1 + 7 x 0.01 is 0.17)."""
    return float(f"{x:.12g}")


def _in_toml(kind: str | None, **values: float) -> dict[str, object]:
    """TOML entries of ``values`` of one kind: ``name_deg`` in degrees for an angle, else ``name``."""
    deg = kind == "angle"
    return {f"{k}_deg" if deg else k: round12(math.degrees(v) if deg else v) for k, v in values.items()}


@dataclass(frozen=True)
class Variable:
    """One design variable: bounds and a grid step (values ``lower + k step``; None: continuous); ``kind`` as above."""

    name: str
    lower: float
    upper: float
    step: float | None = None
    kind: str | None = None

    def __post_init__(self) -> None:
        kind = parameter_kind(self.name) if self.kind is None else self.kind
        object.__setattr__(self, "kind", kind)
        key = f"variable {self.name!r}"
        u = unit_suffix(kind)
        for attr in ("lower", "upper") + (("step",) if self.step is not None else ()):
            v = getattr(self, attr)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ConfigError(key, f"{attr} {v!r} must be a finite number")
        if not (self.lower <= self.upper and math.isfinite(self.upper - self.lower)):
            raise ConfigError(
                key,
                f"bounds [{show_value(kind, self.lower)}, {show_value(kind, self.upper)}]{u} are impossible; "
                "need lower <= upper, a finite span apart",
            )
        if self.step is not None:
            if not self.step > 0:
                raise ConfigError(key, f"step {show_value(kind, self.step)}{u} must be > 0")
            n = (self.upper - self.lower) / self.step
            if not n + 1 <= MAX_BLOCK_CANDIDATES:  # (inf too)
                raise ConfigError(key, f"{n + 1:.3g} grid values; at most {MAX_BLOCK_CANDIDATES} are allowed")
            if abs(n - round(n)) > 1e-6 * max(1.0, n):
                raise ConfigError(
                    key,
                    f"step {show_value(kind, self.step)}{u} does not divide the bounds "
                    f"[{show_value(kind, self.lower)}, {show_value(kind, self.upper)}]{u}",
                )

    @property
    def count(self) -> int | None:
        """Number of grid values, or None when continuous."""
        return None if self.step is None else round((self.upper - self.lower) / self.step) + 1

    def at(self, k: int) -> float:
        """The ``k``-th grid value (rounded to 12 significant digits)."""
        assert self.step is not None
        return round12(self.lower + k * self.step)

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
        step = {"continuous": True} if self.step is None else _in_toml(self.kind, step=self.step)
        return {"name": self.name, **_in_toml(self.kind, lower=self.lower, upper=self.upper), **step}


@dataclass(frozen=True)
class Constraint:
    """``sum`` (to ``value``), ``order`` (non-increasing), ``minimum`` or ``maximum``; ``default``: a paper rule."""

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

    def violation(self, values: Mapping[str, float]) -> float:
        """How far ``values`` are from satisfying the constraint (0 when satisfied)."""
        x = [values[p] for p in self.parameters]
        if self.kind == "order":
            return sum(max(0.0, b - a) for a, b in itertools.pairwise(x))
        assert self.value is not None
        if self.kind == "sum":
            return abs(math.fsum(x) - self.value)
        if self.kind == "minimum":
            return sum(max(0.0, self.value - v) for v in x)
        return sum(max(0.0, v - self.value) for v in x)

    def describe(self) -> str:
        """One line: ``thumb_metacarpal + thumb_proximal + thumb_distal = 0.51``."""
        if self.kind == "order":
            return " >= ".join(self.parameters)
        assert self.value is not None and self.unit is not None
        value = f"{show_value(self.unit, self.value)}{unit_suffix(self.unit)}"
        if self.kind == "sum":
            return " + ".join(self.parameters) + f" = {value}"
        return ", ".join(self.parameters) + f" {'>=' if self.kind == 'minimum' else '<='} {value}"

    def as_dict(self) -> dict[str, object]:
        """The TOML table of the constraint."""
        value = {} if self.value is None else _in_toml(self.unit, value=self.value)
        return {"kind": self.kind, "parameters": list(self.parameters), **value}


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
