"""Weight cases of the study's objective: their names, their weights and the paper's seven."""

from __future__ import annotations

import numbers
import re
from collections.abc import Sequence
from dataclasses import dataclass

from ..exceptions import InvalidParameterError

#: Most weight cases of one study (``[cases]`` and ``--weights`` together).
MAX_CASES = 1000

#: Longest case name (it names ``urdf/case_<name>.urdf`` and the ``f_case_<name>`` column).
MAX_CASE_NAME = 64

#: Largest weight: the weights are relative, and the objective (a weighted sum of normalised terms) must stay finite.
MAX_WEIGHT = 1e9

_CASE_NAME = re.compile(r"[A-Za-z0-9_.-]+")


def check_case_name(name: object) -> str:
    """Return ``name`` if it can name a weight case (part of file and column names), else raise.

    Raises InvalidParameterError (not 1 to :data:`MAX_CASE_NAME` of ``A-Za-z0-9_.-``, ``.``, ``..`` in it, or a number
    with a leading zero).
    """
    if not isinstance(name, str):
        raise InvalidParameterError(f"case name {name!r} must be a string", name="case", value=name)
    ok = (
        len(name) <= MAX_CASE_NAME
        and _CASE_NAME.fullmatch(name) is not None
        and ".." not in name
        and name != "."
        and not (name.isdigit() and len(name) > 1 and name.startswith("0"))
    )
    if not ok:
        shown = repr(name) if len(repr(name)) <= 80 else repr(name)[:77] + "..."
        raise InvalidParameterError(
            f"case name {shown} is invalid; use 1 to {MAX_CASE_NAME} of the characters A-Z a-z 0-9 _ . - "
            "(not '.', no '..', no leading zero in a number)",
            name="case",
            value=name,
        )
    return name


def invalid_weights(case: str, weights: Sequence[object]) -> InvalidParameterError:
    """The error of weights that are not three or four numbers in [0, MAX_WEIGHT], not all zero."""
    shown = "(" + ", ".join(repr(w) for w in weights) + ")"
    return InvalidParameterError(
        f"weights {shown} of case {case!r} are invalid; need three (c1, c2, c3) or four (and c4) "
        f"numbers in [0, {MAX_WEIGHT:g}], not all zero",
        name=case,
        value=tuple(weights),
    )


def check_weights(weights: Sequence[object], case: str) -> tuple[float, ...]:
    """``weights`` of case ``case`` as floats, or :func:`invalid_weights` (the one check of every weight source)."""
    ok = len(weights) in (3, 4) and all(
        isinstance(w, numbers.Real) and not isinstance(w, bool) and 0 <= w <= MAX_WEIGHT  # type: ignore[operator]
        for w in weights
    )
    if not ok or not any(w > 0 for w in weights):  # type: ignore[operator]
        raise invalid_weights(case, weights)
    return tuple(float(w) for w in weights)  # type: ignore[arg-type]


@dataclass(frozen=True)
class WeightCase:
    """One weighting of the objective ``f = c1 z1/z_m + c2 z2/z_w - c3 z3/z_s + c4 z2p/z_p`` (c4 = 0: the paper)."""

    name: str
    c1: float
    c2: float
    c3: float
    c4: float = 0.0

    def __post_init__(self) -> None:
        check_case_name(self.name)
        ws = (self.c1, self.c2, self.c3, self.c4)
        check_weights(ws if self.c4 != 0 else ws[:3], self.name)

    @property
    def weights(self) -> tuple[float, float, float]:
        """``(c1, c2, c3)`` (see :attr:`all_weights` for c4)."""
        return (float(self.c1), float(self.c2), float(self.c3))

    @property
    def all_weights(self) -> tuple[float, float, float, float]:
        """``(c1, c2, c3, c4)``: the weights of the objective."""
        return (float(self.c1), float(self.c2), float(self.c3), float(self.c4))

    @property
    def listed(self) -> list[float]:
        """The weights as written: ``[c1, c2, c3]``, and ``c4`` when it is not 0."""
        return list(self.all_weights if self.c4 != 0 else self.weights)


#: The seven weight cases of the paper (docs/method.md, "Weight cases"); case 1 sums to 0.99, as given.
PAPER_CASES: tuple[WeightCase, ...] = (
    WeightCase("1", 0.33, 0.33, 0.33),
    WeightCase("2", 0.8, 0.1, 0.1),
    WeightCase("3", 0.1, 0.8, 0.1),
    WeightCase("4", 0.1, 0.1, 0.8),
    WeightCase("5", 0.4, 0.4, 0.2),
    WeightCase("6", 0.4, 0.2, 0.4),
    WeightCase("7", 0.2, 0.4, 0.4),
)
