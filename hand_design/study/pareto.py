"""Pareto front of the pair terms and the map of winners over the whole weight simplex (z2 of the table's term)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..exceptions import GridTooLargeError, InvalidParameterError
from .pairs import Normalisation, PairTable, objective, search, weighted_terms

_MAX_WEIGHTS = 10_000_000


def pareto_front(table: PairTable, block: int = 512, *, rtol: float = 1e-9) -> np.ndarray:
    """Mask of the non-dominated feasible pairs on (z1 max, z2 max, z3 min), z2 of the table's overlap term.

    Equal pairs do not dominate each other; terms are rounded to ``rtol`` times their largest magnitude first (0:
    exact). ``block`` pairs are compared at once (memory ``block * n * 3`` booleans).
    """
    idx = np.flatnonzero(table.feasible.ravel())
    a = np.stack([-table.z1.ravel(), -table.z2.ravel(), table.z3.ravel()], axis=1)[idx]  # all minimised
    mask = np.zeros(table.z1.size, dtype=bool)
    mask[idx[nondominated(a, block, rtol=rtol)]] = True
    return mask.reshape(table.z1.shape)


def nondominated(points: np.ndarray, block: int = 512, *, rtol: float = 1e-9) -> np.ndarray:
    """Mask of the rows of ``points`` (n, k) no other row dominates, columns minimised (see :func:`pareto_front`)."""
    a = np.asarray(points, dtype=np.float64)
    if rtol > 0 and len(a):
        unit = rtol * np.abs(a).max(axis=0)
        a = np.round(a / np.where(unit > 0, unit, 1.0))
    # Lexicographic order: a dominating pair is lexicographically smaller, so it comes earlier.
    order = np.lexsort(a.T[::-1])
    a = a[order]
    dominated = np.zeros(len(a), dtype=bool)
    for start in range(0, len(a), block):
        stop = min(start + block, len(a))
        cand, rows = a[:stop][None, :, :], a[start:stop][:, None, :]
        weak = np.all(cand <= rows, axis=2) & np.any(cand < rows, axis=2)
        dominated[start:stop] = weak.any(axis=1)
    out = np.zeros(len(a), dtype=bool)
    out[order[~dominated]] = True
    return out


def hypervolume(points: np.ndarray, reference: np.ndarray) -> float:
    """Hypervolume dominated by ``points`` (n, k), every column minimised, up to ``reference`` (pymoo's HV)."""
    from pymoo.indicators.hv import HV

    pts = np.asarray(points, dtype=np.float64)
    pts = pts[np.all(pts < reference, axis=1)]
    if not len(pts):
        return 0.0
    return float(HV(ref_point=np.asarray(reference, dtype=np.float64))(pts))


def simplex_weights(step: float = 0.01) -> np.ndarray:
    """Every ``(c1, c2, c3) = (k1, k2, k3) / n`` with ``k1 + k2 + k3 = n = 1/step``, by ``k1`` then ``k2`` descending.

    Raises InvalidParameterError (``step`` is out of range or does not divide 1), GridTooLargeError (the grid would
    exceed ten million triples).
    """
    if isinstance(step, bool) or not isinstance(step, (int, float, np.floating)) or not 0 < step <= 1:
        raise InvalidParameterError(f"weight step {step!r} must be a number in (0, 1]")
    n = round(1 / step)
    if abs(1 / step - n) > 1e-9 * n:
        raise InvalidParameterError(f"weight step {step!r} does not divide 1 (1/step = {1 / step!r} is not whole)")
    rows = (n + 1) * (n + 2) // 2
    if rows > _MAX_WEIGHTS:
        raise GridTooLargeError(f"weight step {step!r} gives {rows} triples (more than {_MAX_WEIGHTS})")
    sizes = np.arange(1, n + 2)  # k1 = n, n-1, .., 0 has n - k1 + 1 values of k2
    k1 = np.repeat(np.arange(n, -1, -1), sizes)
    k2 = (n - k1) - (np.arange(rows) - np.repeat(np.cumsum(sizes) - sizes, sizes))
    k = np.stack([k1, k2, n - k1 - k2], axis=1)
    return k / n


def _triple(a: np.ndarray) -> tuple[float, float, float]:
    c1, c2, c3 = a.tolist()
    return (c1, c2, c3)


@dataclass(frozen=True)
class Region:
    """The weight triples won by one pair: their ``count``, ``share``, per-weight min, max and mean, and ``cases``."""

    thumb_index: int
    finger_index: int
    thumb: tuple[float, ...]
    finger: tuple[float, ...]
    count: int
    share: float
    weight_min: tuple[float, float, float]
    weight_max: tuple[float, float, float]
    centroid: tuple[float, float, float]
    cases: tuple[str, ...] = ()


@dataclass(frozen=True, eq=False)
class WeightMap:
    """The winning pair (``winner_thumb`` row, ``winner_finger`` column) of every weight triple; read-only arrays."""

    weights: np.ndarray
    winner_thumb: np.ndarray
    winner_finger: np.ndarray
    thumb: tuple[tuple[float, ...], ...]
    finger: tuple[tuple[float, ...], ...]

    def regions(self, cases: Mapping[str, tuple[int, int]] | None = None) -> list[Region]:
        """One region per distinct winner, by descending share, then by (thumb, finger) index.

        ``cases``: ``{case: (thumb_index, finger_index)}`` of each case's optimum; a region lists those of its pair.
        """
        code = self.winner_thumb.astype(np.int64) * len(self.finger) + self.winner_finger
        uniq, inverse, counts = np.unique(code, return_inverse=True, return_counts=True)
        by_group = np.split(self.weights[np.argsort(inverse, kind="stable")], np.cumsum(counts)[:-1])
        out = []
        for u, count, w in zip(uniq.tolist(), counts.tolist(), by_group):
            i, j = divmod(u, len(self.finger))
            names = tuple(c for c, pair in (cases or {}).items() if tuple(pair) == (i, j))
            stats = (_triple(w.min(axis=0)), _triple(w.max(axis=0)), _triple(w.mean(axis=0)))
            out.append(Region(i, j, self.thumb[i], self.finger[j], count, count / len(self.weights), *stats, names))
        return sorted(out, key=lambda r: (-r.count, r.thumb_index, r.finger_index))


def weight_map(
    table: PairTable,
    norm: Normalisation,
    weights: np.ndarray,
    tie_tolerance: float = 1e-12,
    *,
    block_bytes: int = 2**22,
) -> WeightMap:
    """The winner of every ``(W, 3)`` weight triple over the feasible pairs: exactly that case's optimum (ties alike).

    ``norm`` is of the table's overlap term; ``block_bytes`` bounds the objective values of one block of triples. Raises
    InvalidParameterError (``weights`` is not a finite ``(W, 3)`` array), NoFeasiblePairError (no pair is feasible, or a
    weighted term has a zero normaliser).
    """
    w = np.array(weights, dtype=np.float64)
    if w.ndim != 2 or w.shape[1] != 3 or not np.isfinite(w).all():
        raise InvalidParameterError(f"weights must be a finite (W, 3) array, not shape {w.shape}")
    thumb_i = np.empty(len(w), dtype=np.intp)
    finger_j = np.empty(len(w), dtype=np.intp)
    for k in range(3):  # objective() and search()'s errors, once: a weighted zero normaliser, no feasible pair
        if (w[:, k] != 0).any():
            objective(table, norm, (1.0 * (k == 0), 1.0 * (k == 1), 1.0 * (k == 2)))
    if len(w):
        search(table, objective(table, norm, (0.0, 0.0, 0.0)), tie_tolerance)
    # objective() and search() for a block of triples at once, operation for operation
    # over the feasible pairs only, in C order (so the first tied one is search()'s)
    where = np.flatnonzero(table.feasible.ravel())
    used = tuple(1.0 * bool(x) for x in (w != 0).any(axis=0))
    terms = [
        (k, table.term(term).ravel()[where], scale, sign)
        for k, _, term, sign, scale in weighted_terms(norm, used, table.overlap_term)
    ]
    rows = max(1, block_bytes // (8 * max(1, where.size)))
    for start in range(0, len(w), rows):
        c = w[start : start + rows]
        f = np.zeros((len(c), where.size))
        for k, z, scale, sign in terms:
            on = c[:, k] != 0  # a zero weight drops its term (even where its normaliser is 0)
            if on.all():
                f += (sign * c[:, k])[:, None] * z[None, :] / scale
            elif on.any():
                f[on] += (sign * c[on, k])[:, None] * z[None, :] / scale
        best = f.max(axis=1)
        first = np.argmax(f >= (best - tie_tolerance * np.maximum(1.0, np.abs(best)))[:, None], axis=1)
        thumb_i[start : start + len(c)], finger_j[start : start + len(c)] = np.divmod(where[first], table.z1.shape[1])
    for a in (w, thumb_i, finger_j):
        a.setflags(write=False)
    return WeightMap(w, thumb_i, finger_j, table.thumb, table.finger)


def heavy_weight_counterexamples(wm: WeightMap, table: PairTable) -> dict[str, int]:
    """Per term, triples weighting it ``>= 0.5`` whose winner misses that term's best feasible value.

    Raises InvalidParameterError (``table`` is not the table of ``wm``).
    """
    if (len(table.thumb), len(table.finger)) != (len(wm.thumb), len(wm.finger)):
        raise InvalidParameterError("the weight map was not computed on this pair table")
    out = {}
    for k, (name, best) in enumerate((("z1", np.max), ("z2", np.max), ("z3", np.min))):
        values = table.term(name)
        target = best(values[table.feasible])
        heavy = wm.weights[:, k] >= 0.5
        out[name] = int((heavy & (values[wm.winner_thumb, wm.winner_finger] != target)).sum())
    return out
