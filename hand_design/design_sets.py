"""The design set and the normalisation set (docs/method.md, "Design sets"), enumerated in whole length steps."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from fractions import Fraction

from .budget import ENUMERATED_DESIGN_BYTES, check_bytes, design_set_bytes, format_count
from .budget import memory_budget as memory_budget_of
from .exceptions import InvalidParameterError
from .params import DesignRule

#: Paper rules (docs/method.md, "Design sets").
THUMB_DESIGN_RULE = DesignRule(total=0.51, minimum=0.10, ordered=True)
FINGER_DESIGN_RULE = DesignRule(total=0.45, minimum=0.10, ordered=True)
THUMB_NORMALISATION_RULE = DesignRule(total=0.51, minimum=0.10, ordered=False)
FINGER_NORMALISATION_RULE = DesignRule(total=0.45, minimum=0.10, ordered=False)


def units_per_length(step: float) -> int:
    """Return ``1 / step`` as an integer, or raise if ``step`` is not ``1/n``."""
    if not (isinstance(step, (int, float)) and math.isfinite(step) and 1e-9 <= step <= 1):
        raise InvalidParameterError(f"length step {step!r} must be a finite number in [1e-09, 1]")
    per = round(1.0 / step)
    if per < 1 or abs(per * step - 1.0) > 1e-9:
        raise InvalidParameterError(f"length step {step!r} must be 1/n for a whole n (e.g. 0.01, 0.005)")
    return per


def _rule_units(rule: DesignRule) -> tuple[int, int, int]:
    """``(units per length, total, minimum)`` of ``rule`` in units of its step, checked."""
    per = units_per_length(rule.step)
    for what, x in (("total", rule.total), ("minimum", rule.minimum)):
        if not (math.isfinite(x) and x > 0):
            raise InvalidParameterError(f"design {what} {x!r} must be a positive number")
    for what, x in (("total", rule.total), ("minimum", rule.minimum)):
        if abs(round(x * per) - x * per) > 1e-6:
            raise InvalidParameterError(f"{what}={x!r} is not a multiple of the length step 1/{per}")
    return per, round(rule.total * per), round(rule.minimum * per)


def _partitions(n: int, parts: int) -> int:
    """Partitions of ``n`` into at most ``parts`` parts (closed forms up to 3 parts)."""
    if n < 0:
        return 0
    if parts <= 1:
        return 1 if parts == 1 or n == 0 else 0
    if parts == 2:
        return n // 2 + 1
    if parts == 3:
        return ((n + 3) ** 2 + 6) // 12  # the integer nearest (n + 3)^2 / 12
    return sum(_partitions(n - j * parts, parts - 1) for j in range(n // parts + 1))


def design_count(rule: DesignRule, count: int = 3) -> int:
    """Number of designs :func:`enumerate_designs` gives: compositions (unordered) or partitions of the slack."""
    _, total, minimum = _rule_units(rule)
    r = total - count * minimum
    if r < 0:
        return 0
    if not rule.ordered:
        return math.comb(r + count - 1, count - 1)
    return _partitions(r, count)


def _fitting_step(rules: tuple[DesignRule, ...], budget: int) -> str:
    """The finest length step ``1/n`` of ``rules`` (one step) whose designs fit ``budget``, for messages."""
    if len({r.step for r in rules}) != 1:
        return "use coarser length steps"
    per = units_per_length(rules[0].step)
    grain = 1
    for r in rules:
        for x in (r.total, r.minimum):
            grain = math.lcm(grain, Fraction(x).limit_denominator(per).denominator)

    def fits(n: int) -> bool:
        return _table_bytes(tuple(design_count(replace(r, step=1 / n)) for r in rules)) <= budget

    if not fits(grain):
        return "no length step fits; raise the budget or the minimum"
    lo, hi = 1, max(1, per // grain)  # fits(grain * lo); the requested step does not fit
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if fits(grain * mid) else (lo, mid)
    n = grain * lo
    powers = (2**a * 5**b for a in range(n.bit_length() + 1) for b in range(len(str(n)) + 1))
    decimal = max((m for m in powers if m <= n and m % grain == 0), default=n)
    hint = f"a length step of at least 1/{n} = {1 / n!r} fits"
    return hint + (f" (the finest decimal one is {1 / decimal!r})" if decimal != n else "")


def _table_bytes(counts: tuple[int, ...]) -> int:
    """Bytes of a study's design and pair tables (two counts: thumb, finger), or of one enumeration."""
    return design_set_bytes(*counts) if len(counts) == 2 else ENUMERATED_DESIGN_BYTES * sum(counts)


def _check_designs(rules: tuple[DesignRule, ...], counts: tuple[int, ...], memory_budget: int | None) -> None:
    """Refuse design sets whose tables (two rules: a study's; one: an enumeration) would exceed the memory budget."""
    steps = ", ".join(dict.fromkeys(f"{r.step:g}" for r in rules))
    if len(counts) == 2:
        what = (
            f"length step {steps} gives {format_count(counts[0])} thumb and {format_count(counts[1])} finger "
            f"designs, {format_count(counts[0] * counts[1])} pairs: their design and pair tables"
        )
    else:
        what = f"length step {steps} gives {format_count(sum(counts))} designs: enumerating them"
    budget = memory_budget_of(memory_budget)
    if _table_bytes(counts) > budget:
        check_bytes(
            what,
            _table_bytes(counts),
            budget=memory_budget,
            hint=_fitting_step(rules, budget),
            fix=("length_step",),
            name="length_step",
            value=rules[0].step,
        )


def enumerate_designs(
    rule: DesignRule, count: int = 3, *, memory_budget: int | None = None
) -> tuple[tuple[float, ...], ...]:
    """All length tuples of ``count`` parts satisfying ``rule``, lexicographic descending (longest first).

    Raises:
        InvalidParameterError: The total or minimum is not on the step grid, or negative.
        GridTooLargeError: The designs would exceed ``memory_budget``.

    """
    per, total, minimum = _rule_units(rule)
    _check_designs((rule,), (design_count(rule, count),), memory_budget)
    out: list[tuple[int, ...]] = []

    def rec(prefix: tuple[int, ...], remaining: int, parts: int) -> None:
        if parts == 1:
            last = remaining
            if last >= minimum and (not rule.ordered or not prefix or last <= prefix[-1]):
                out.append((*prefix, last))
            return
        upper = remaining - minimum * (parts - 1)
        if rule.ordered and prefix:
            upper = min(upper, prefix[-1])
        for k in range(upper, minimum - 1, -1):
            rec((*prefix, k), remaining - k, parts - 1)

    rec((), total, count)
    return tuple(tuple(k / per for k in units) for units in out)


@dataclass(frozen=True)
class DesignSpace:
    """Thumb and finger designs of one set."""

    thumb: tuple[tuple[float, ...], ...]
    finger: tuple[tuple[float, ...], ...]

    @classmethod
    def from_rules(cls, thumb: DesignRule, finger: DesignRule, *, memory_budget: int | None = None) -> DesignSpace:
        """Enumerate both chain kinds, once their designs and pairs are counted and fit the memory budget.

        Raises:
            InvalidParameterError: A rule's total or minimum is not on its step grid, or negative.
            GridTooLargeError: The tables would exceed ``memory_budget`` (naming the finest length step that fits).

        """
        _check_designs((thumb, finger), (design_count(thumb), design_count(finger)), memory_budget)
        return cls(
            enumerate_designs(thumb, memory_budget=memory_budget),
            enumerate_designs(finger, memory_budget=memory_budget),
        )

    @property
    def counts(self) -> dict[str, int]:
        """``{"thumb": n, "finger": m, "pairs": n * m}``."""
        return {"thumb": len(self.thumb), "finger": len(self.finger), "pairs": len(self.thumb) * len(self.finger)}


def paper_design_set() -> DesignSpace:
    """Return the paper's ordered design set: 48 thumb and 27 finger designs."""
    return DesignSpace.from_rules(THUMB_DESIGN_RULE, FINGER_DESIGN_RULE)


def paper_normalisation_set() -> DesignSpace:
    """Return the paper's normalisation set, without ordering: 253 thumb and 136 finger designs."""
    return DesignSpace.from_rules(THUMB_NORMALISATION_RULE, FINGER_NORMALISATION_RULE)
