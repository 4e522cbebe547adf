"""The objective's terms for any hand: a thumb opposing fingers (docs/method.md, "Terms of a design pair").

Values may be floats or arrays (a table of design pairs); sums run over the fingers in their given order.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np

from .exceptions import InvalidParameterError, UnknownNameError

#: The overlap terms ``z2`` can use.
OVERLAP_TERMS = ("z2o", "z2p")
#: ``agg`` that averages over the fingers.
MEAN = "mean"


class ChainValues(NamedTuple):
    """What the terms take of one chain (or of one chain's designs, as arrays)."""

    manipulability: Any
    volume: Any
    sensitivity: Any


class Terms(NamedTuple):
    """The objective's terms of one hand (floats) or of a table of designs (arrays), with the overlaps they took.

    ``opposable`` is empty when z2p is NaN (no orientation masks).
    """

    z1: Any
    z2w: Any
    z2o: Any
    z2: Any
    z3: Any
    z2p: Any
    feasible: Any
    overlaps: Mapping[str, Any]
    opposable: Mapping[str, Any]

    def as_dict(self) -> dict[str, float]:
        """``{"z1": .., "z2w": .., "z2o": .., "z2": .., "z3": .., "z2p": ..}`` (floats)."""
        return {k: float(getattr(self, k)) for k in ("z1", "z2w", "z2o", "z2", "z3", "z2p")}


def check_overlap_term(term: object) -> str:
    """``term`` if it is one of :data:`OVERLAP_TERMS`, else an :class:`UnknownNameError`."""
    if term not in OVERLAP_TERMS:
        raise UnknownNameError("overlap term", str(term), OVERLAP_TERMS)
    return str(term)


def check_finger_terms(agg: object, fingers: Sequence[str]) -> str:
    """``agg`` if ``"mean"`` or one of ``fingers`` (else UnknownNameError; InvalidParameterError: no finger)."""
    if not fingers:
        raise InvalidParameterError("the terms need at least one finger opposing the thumb", name="fingers")
    if agg != MEAN and agg not in fingers:
        raise UnknownNameError("finger_terms", str(agg), (MEAN, *fingers))
    return str(agg)


def _mean(values: Sequence[Any]) -> Any:
    total = values[0]
    for v in values[1:]:
        total = total + v
    return total / len(values)


def combine(
    thumb: ChainValues,
    fingers: Mapping[str, ChainValues],
    overlaps: Mapping[str, Any],
    opposable: Mapping[str, Any] | None = None,
    *,
    finger_terms: str = MEAN,
    overlap_term: str = "z2o",
) -> Terms:
    """The terms of a thumb and its fingers (docs/method.md, "Terms of a design pair").

    ``fingers`` (``{finger: its W, volume and s}``) in the order the sums run; ``overlaps`` and ``opposable``
    (None or empty: z2p is NaN) for the same fingers; ``finger_terms``: ``"mean"`` or the finger standing for
    all; ``overlap_term``: ``"z2o"`` or ``"z2p"``, the overlap term of z2.

    Raises:
        InvalidParameterError: No finger, or the overlaps name other fingers.
        UnknownNameError: ``finger_terms`` or ``overlap_term`` is unknown.

    """
    names = list(fingers)
    agg = check_finger_terms(finger_terms, names)
    term = check_overlap_term(overlap_term)
    if list(overlaps) != names or (opposable and list(opposable) != names):
        raise InvalidParameterError(
            f"overlaps are given for {list(overlaps)}, not for the fingers {names}", name="overlaps"
        )

    def pick(field: int) -> Any:
        if agg == MEAN:
            return _mean([fingers[f][field] for f in names])
        return fingers[agg][field]

    z1 = 0.5 * thumb.manipulability + 0.5 * pick(0)
    z2w = 0.5 * thumb.volume + 0.5 * pick(1)
    z3 = 0.5 * thumb.sensitivity + 0.5 * pick(2)
    z2o = _mean([overlaps[f] for f in names])
    z2p = _mean([opposable[f] for f in names]) if opposable else math.nan
    z2 = 0.5 * z2w + 0.5 * (z2o if term == "z2o" else z2p)
    feasible = np.logical_and.reduce([np.asarray(overlaps[f]) > 0 for f in names])
    if np.ndim(feasible) == 0:
        feasible = bool(feasible)
    return Terms(z1, z2w, z2o, z2, z3, z2p, feasible, dict(overlaps), dict(opposable or {}))
