"""Pair terms over design sets, normalisation, objective and search (docs/method.md, "Terms" to "Search").

Symbols, defined once here:

- ``z1  = 0.5 W_thumb + 0.5 W_index`` (global manipulability);
- ``z2w = 0.5 Vol_thumb + 0.5 Vol_index`` (workspace volume);
- ``z2o = 0.25 (Ovr_index + Ovr_middle + Ovr_ring + Ovr_little)`` (thumb-finger overlap);
- ``z2  = 0.5 z2w + 0.5 z2o``;
- ``z3  = 0.5 s_thumb + 0.5 s_index`` (distal sensitivity, penalised);
- over the feasible pairs of the normalisation set: ``z_m = max z1``,
  ``z_w = max z2w + max z2o``, ``z_s = max z3``;
- objective ``f = c1 z1 / z_m + c2 z2 / z_w - c3 z3 / z_s``.

A pair is feasible when all four overlaps are non-zero.

Tie-breaking: among feasible design-set pairs whose objective is within
``tie_tolerance * max(1, |f_best|)`` of the best, the winner is the first in
enumeration order: thumb designs in their design-set order (lexicographically
descending lengths, longest metacarpal first), then finger designs likewise.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ..exceptions import NoFeasiblePairError
from ..metrics import ChainMetrics
from ..params import FINGER_NAMES
from ..voxels import overlap_counts

TERMS: tuple[str, ...] = ("z1", "z2w", "z2o", "z2", "z3")


@dataclass(frozen=True)
class ChainTable:
    """Per-design metrics of one chain over a list of designs (arrays are read-only)."""

    chain: str
    designs: tuple[tuple[float, ...], ...]
    manipulability: np.ndarray
    volume: np.ndarray
    voxels: np.ndarray
    sensitivity: np.ndarray
    configurations: np.ndarray

    @classmethod
    def from_metrics(
        cls, chain: str, designs: Sequence[tuple[float, ...]], metrics: Sequence[ChainMetrics]
    ) -> ChainTable:
        """Collect ``metrics`` (one per design)."""

        def arr(values: Sequence[float], dtype: npt.DTypeLike = np.float64) -> np.ndarray:
            a = np.array(values, dtype=dtype)
            a.setflags(write=False)
            return a

        return cls(
            chain=chain,
            designs=tuple(designs),
            manipulability=arr([m.manipulability for m in metrics]),
            volume=arr([m.volume for m in metrics]),
            voxels=arr([m.voxels.count for m in metrics], np.int64),
            sensitivity=arr([m.sensitivity for m in metrics]),
            configurations=arr([m.n_configurations for m in metrics], np.int64),
        )


@dataclass(frozen=True)
class PairTable:
    """Terms of every (thumb, finger) pair: arrays of shape (n_thumb, n_finger).

    Attributes:
        thumb: Thumb designs (rows).
        finger: Finger designs (columns).
        overlaps: ``{finger: overlap volume}`` arrays.
        z1, z2w, z2o, z2, z3: The terms (see module docstring).
        feasible: All four overlaps non-zero.

    """

    thumb: tuple[tuple[float, ...], ...]
    finger: tuple[tuple[float, ...], ...]
    overlaps: Mapping[str, np.ndarray]
    z1: np.ndarray
    z2w: np.ndarray
    z2o: np.ndarray
    z2: np.ndarray
    z3: np.ndarray
    feasible: np.ndarray

    def term(self, name: str) -> np.ndarray:
        """Term array by name (``z1`` .. ``z3``)."""
        return getattr(self, name)

    def subset(self, thumb_rows: Sequence[int], finger_cols: Sequence[int]) -> PairTable:
        """The pairs of the given thumb rows and finger columns."""
        ix = np.ix_(np.asarray(thumb_rows, dtype=np.intp), np.asarray(finger_cols, dtype=np.intp))
        return PairTable(
            thumb=tuple(self.thumb[i] for i in thumb_rows),
            finger=tuple(self.finger[j] for j in finger_cols),
            overlaps={f: v[ix] for f, v in self.overlaps.items()},
            **{t: self.term(t)[ix] for t in TERMS},
            feasible=self.feasible[ix],
        )


def pair_table(
    thumb: Sequence[ChainMetrics],
    fingers: Sequence[Mapping[str, ChainMetrics]],
    *,
    on_finger: Callable[[str], None] | None = None,
) -> PairTable:
    """Terms of every (thumb design, finger design) pair.

    Args:
        thumb: Thumb metrics, one per thumb design.
        fingers: ``{finger: metrics}``, one per finger design.
        on_finger: Called after each finger's overlap matrix (for progress).

    """
    size = thumb[0].voxel_size
    d3 = size**3
    overlaps = {}
    for f in FINGER_NAMES:
        counts = overlap_counts([t.voxels for t in thumb], [fd[f].voxels for fd in fingers])
        overlaps[f] = counts * d3
        if on_finger is not None:
            on_finger(f)
    w_t = np.array([t.manipulability for t in thumb])[:, None]
    w_i = np.array([fd["index"].manipulability for fd in fingers])[None, :]
    v_t = np.array([t.volume for t in thumb])[:, None]
    v_i = np.array([fd["index"].volume for fd in fingers])[None, :]
    s_t = np.array([t.sensitivity for t in thumb])[:, None]
    s_i = np.array([fd["index"].sensitivity for fd in fingers])[None, :]
    shape = (len(thumb), len(fingers))
    z1 = np.broadcast_to(0.5 * w_t + 0.5 * w_i, shape).copy()
    z2w = np.broadcast_to(0.5 * v_t + 0.5 * v_i, shape).copy()
    z2o = 0.25 * (overlaps["index"] + overlaps["middle"] + overlaps["ring"] + overlaps["little"])
    z2 = 0.5 * z2w + 0.5 * z2o
    z3 = np.broadcast_to(0.5 * s_t + 0.5 * s_i, shape).copy()
    feasible = np.logical_and.reduce([overlaps[f] > 0 for f in FINGER_NAMES])
    return PairTable(
        thumb=tuple(t.lengths for t in thumb),
        finger=tuple(fd["index"].lengths for fd in fingers),
        overlaps=overlaps,
        z1=z1,
        z2w=z2w,
        z2o=z2o,
        z2=z2,
        z3=z3,
        feasible=feasible,
    )


@dataclass(frozen=True)
class Normalisation:
    """``z_m``, ``z_w = max z2w + max z2o`` and ``z_s`` over the feasible normalisation pairs."""

    z_m: float
    z_w: float
    z_s: float
    max_z2w: float
    max_z2o: float
    feasible_pairs: int


def normalisation(table: PairTable) -> Normalisation:
    """Normalisation values over the feasible pairs of ``table``.

    Raises:
        NoFeasiblePairError: No pair is feasible.

    """
    ok = table.feasible
    if not ok.any():
        raise NoFeasiblePairError(
            f"none of the {ok.size} normalisation pairs is feasible (some finger never overlaps the thumb)"
        )
    max_z2w = float(table.z2w[ok].max())
    max_z2o = float(table.z2o[ok].max())
    return Normalisation(
        z_m=float(table.z1[ok].max()),
        z_w=max_z2w + max_z2o,
        z_s=float(table.z3[ok].max()),
        max_z2w=max_z2w,
        max_z2o=max_z2o,
        feasible_pairs=int(ok.sum()),
    )


def objective(table: PairTable, norm: Normalisation, weights: tuple[float, float, float]) -> np.ndarray:
    """``f = c1 z1/z_m + c2 z2/z_w - c3 z3/z_s`` for every pair (NaN where infeasible)."""
    f = np.zeros(table.z1.shape)
    for c, z, scale, sign, name in (
        (weights[0], table.z1, norm.z_m, 1.0, "z_m"),
        (weights[1], table.z2, norm.z_w, 1.0, "z_w"),
        (weights[2], table.z3, norm.z_s, -1.0, "z_s"),
    ):
        if c == 0:
            continue  # a zero weight drops its term (even where its normaliser is 0)
        if scale == 0:
            raise NoFeasiblePairError(f"normalisation value {name} is 0: its term cannot be weighted")
        f += sign * c * z / scale
    return np.where(table.feasible, f, np.nan)


@dataclass(frozen=True)
class Optimum:
    """The best pair of a case.

    Attributes:
        thumb_index: Row of the winning thumb design.
        finger_index: Column of the winning finger design.
        thumb: Its thumb lengths.
        finger: Its finger lengths.
        objective: Its objective value.
        terms: Its terms ``{z1, z2w, z2o, z2, z3}``.
        ties: Number of pairs tied with it (1 when unique).

    """

    thumb_index: int
    finger_index: int
    thumb: tuple[float, ...]
    finger: tuple[float, ...]
    objective: float
    terms: Mapping[str, float]
    ties: int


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
