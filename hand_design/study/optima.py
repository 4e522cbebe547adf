"""The optimum of a weight case over a pair table, its ties, and the groups of cases that share one.

Tie-breaking: among feasible design-set pairs whose objective is within ``tie_tolerance * max(1, |f_best|)`` of the
best, the winner is the first in enumeration order: thumb designs in their design-set order, then finger designs.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from ..exceptions import NoFeasiblePairError
from .pairs import TERMS, PairTable


@dataclass(frozen=True)
class Optimum:
    """The best pair of a case.

    Attributes:
        thumb_index: Row of the winning thumb design (``finger_index``: its column).
        terms: Its terms ``{z1, z2w, z2o, z2, z3}`` (``z2`` of the table's overlap term).
        ties: Number of pairs tied with it (1 when unique).
        opposable: Its opposable overlap volumes ``{finger: volume}`` (NaN without orientation masks).

    """

    thumb_index: int
    finger_index: int
    thumb: tuple[float, ...]
    finger: tuple[float, ...]
    objective: float
    terms: Mapping[str, float]
    ties: int
    opposable: Mapping[str, float] = field(default_factory=dict)
    z2p: float = math.nan

    @property
    def opposable_ratio(self) -> float:
        """``z2p / z2o``: the share of the overlap where the pads can oppose (NaN without masks)."""
        z2o = self.terms.get("z2o", math.nan)
        return self.z2p / z2o if z2o else math.nan


def search(table: PairTable, f: np.ndarray, tie_tolerance: float = 1e-12) -> Optimum:
    """The best feasible pair of ``table`` under objective values ``f`` (see tie-breaking above).

    Raises:
        NoFeasiblePairError: No pair is feasible.

    """
    if not table.feasible.any() or not np.isfinite(f).any():
        raise NoFeasiblePairError(f"none of the {table.feasible.size} design pairs is feasible")
    best = float(np.nanmax(f))
    tied = np.flatnonzero(np.nan_to_num(f, nan=-np.inf).ravel() >= best - tie_tolerance * max(1.0, abs(best)))
    first = int(tied[0])  # C order: thumb design first, then finger design
    i, j = divmod(first, f.shape[1])
    return Optimum(
        thumb_index=i,
        finger_index=j,
        thumb=table.thumb[i],
        finger=table.finger[j],
        objective=float(f[i, j]),
        terms={t: float(table.term(t)[i, j]) for t in TERMS},
        ties=len(tied),
        opposable={f: float(v[i, j]) for f, v in table.opposable.items()},
        z2p=float(table.z2p[i, j]),
    )


def groups(optima: Mapping[str, Optimum]) -> list[list[str]]:
    """Cases whose optima coincide, in order of their first case."""
    out: dict[tuple[int, int], list[str]] = {}
    for name, opt in optima.items():
        out.setdefault((opt.thumb_index, opt.finger_index), []).append(name)
    return list(out.values())


def percent_change(terms: Mapping[str, float], base: Mapping[str, float]) -> dict[str, float]:
    """``100 (terms - base) / base`` per term."""
    return {t: 100.0 * (terms[t] - base[t]) / base[t] if base[t] != 0 else float("nan") for t in TERMS}
