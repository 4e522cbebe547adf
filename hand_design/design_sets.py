"""Enumeration of the design set and the normalisation set (docs/method.md, "Design sets").

Designs are enumerated in integer multiples of the length step (hundredths by
default), never by adding floats, so every length is the float nearest to
``k / units_per_length``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .exceptions import InvalidParameterError
from .params import DesignRule

#: Paper rules (docs/method.md, "Design sets").
THUMB_DESIGN_RULE = DesignRule(total=0.51, minimum=0.10, ordered=True)
FINGER_DESIGN_RULE = DesignRule(total=0.45, minimum=0.10, ordered=True)
THUMB_NORMALISATION_RULE = DesignRule(total=0.51, minimum=0.10, ordered=False)
FINGER_NORMALISATION_RULE = DesignRule(total=0.45, minimum=0.10, ordered=False)


def _units(value: float, per_unit: int, what: str) -> int:
    units = round(value * per_unit)
    if abs(units - value * per_unit) > 1e-6:
        raise InvalidParameterError(f"{what}={value!r} is not a multiple of the length step 1/{per_unit}")
    return units


def units_per_length(step: float) -> int:
    """Return ``1 / step`` as an integer, or raise if ``step`` is not ``1/n``."""
    if not (isinstance(step, (int, float)) and math.isfinite(step) and 0 < step <= 1):
        raise InvalidParameterError(f"length step {step!r} must be a finite number in (0, 1]")
    per = round(1.0 / step)
    if per < 1 or abs(per * step - 1.0) > 1e-9:
        raise InvalidParameterError(f"length step {step!r} must be 1/n for a whole n (e.g. 0.01, 0.005)")
    return per


def enumerate_designs(rule: DesignRule, count: int = 3) -> tuple[tuple[float, ...], ...]:
    """All length tuples of ``count`` parts satisfying ``rule``.

    Lengths are multiples of ``rule.step``; the order is lexicographic in the
    lengths, descending (longest first phalanx first).

    Raises:
        InvalidParameterError: The total or minimum is not on the step grid, or negative.

    """
    per = units_per_length(rule.step)
    if not (math.isfinite(rule.total) and rule.total > 0):
        raise InvalidParameterError(f"design total {rule.total!r} must be a positive number")
    if not (math.isfinite(rule.minimum) and rule.minimum > 0):
        raise InvalidParameterError(f"design minimum {rule.minimum!r} must be a positive number")
    total = _units(rule.total, per, "total")
    minimum = _units(rule.minimum, per, "minimum")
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
    def from_rules(cls, thumb: DesignRule, finger: DesignRule) -> DesignSpace:
        """Enumerate both chain kinds."""
        return cls(enumerate_designs(thumb), enumerate_designs(finger))

    @property
    def counts(self) -> dict[str, int]:
        """``{"thumb": n, "finger": m, "pairs": n * m}``."""
        return {
            "thumb": len(self.thumb),
            "finger": len(self.finger),
            "pairs": len(self.thumb) * len(self.finger),
        }


def paper_design_set() -> DesignSpace:
    """Return the paper's ordered design set: 48 thumb and 27 finger designs."""
    return DesignSpace.from_rules(THUMB_DESIGN_RULE, FINGER_DESIGN_RULE)


def paper_normalisation_set() -> DesignSpace:
    """Return the paper's normalisation set, without ordering: 253 thumb and 136 finger designs."""
    return DesignSpace.from_rules(THUMB_NORMALISATION_RULE, FINGER_NORMALISATION_RULE)
