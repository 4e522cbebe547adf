"""The paper study's table of design pairs: their terms, the normalisation, the objective and each case's optimum.

See docs/method.md, sections "Terms" to "Search". A pair is feasible when all four overlaps are non-zero.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
import numpy.typing as npt

from ..exceptions import InvalidParameterError, NoFeasiblePairError, UnknownNameError
from ..metrics import ChainMetrics
from ..orientation import DEFAULT_OPPOSITION, check_opposition
from ..pair_terms import finger_order
from ..params import FINGER_NAMES
from ..terms import ChainValues, check_finger_terms, check_overlap_term, combine
from .opposable import overlap_matrices

TERMS: tuple[str, ...] = ("z1", "z2w", "z2o", "z2", "z3")


@dataclass(frozen=True)
class PairTable:
    """Terms of every (thumb, finger) pair: arrays of shape (n_thumb, n_finger), rows ``thumb``, columns ``finger``.

    ``opposable`` and ``z2p`` are NaN without orientation masks (or when not given); ``overlap_term`` is that of z2.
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
    opposable: Mapping[str, np.ndarray] = field(default_factory=dict)
    z2p: np.ndarray = field(default_factory=lambda: np.full((0, 0), np.nan))
    overlap_term: str = "z2o"

    def __post_init__(self) -> None:
        check_overlap_term(self.overlap_term)
        shape = np.shape(self.z1)
        if np.shape(self.z2p) != shape:
            if np.size(self.z2p):
                raise InvalidParameterError(f"z2p of shape {np.shape(self.z2p)} does not fit the table's {shape}")
            object.__setattr__(self, "z2p", np.full(shape, np.nan))
        if not self.opposable:
            object.__setattr__(self, "opposable", {f: np.full(shape, np.nan) for f in FINGER_NAMES})

    @property
    def has_opposition(self) -> bool:
        """Whether the table's opposable overlaps were computed (the voxels carry orientation masks)."""
        return bool(self.z2p.size) and not bool(np.isnan(self.z2p).all())

    def term(self, name: str) -> np.ndarray:
        """Term array by name (``z1`` .. ``z3``, ``z2p``)."""
        if name not in (*TERMS, "z2p"):
            raise UnknownNameError("term", name, (*TERMS, "z2p"))
        return getattr(self, name)

    def subset(self, thumb_rows: Sequence[int], finger_cols: Sequence[int]) -> PairTable:
        """The pairs of the given thumb rows and finger columns."""
        ix = np.ix_(np.asarray(thumb_rows, dtype=np.intp), np.asarray(finger_cols, dtype=np.intp))
        return replace(
            self,
            thumb=tuple(self.thumb[i] for i in thumb_rows),
            finger=tuple(self.finger[j] for j in finger_cols),
            overlaps={f: v[ix] for f, v in self.overlaps.items()},
            opposable={f: v[ix] for f, v in self.opposable.items()},
            **{t: getattr(self, t)[ix] for t in (*TERMS, "z2p", "feasible")},
        )

    def with_overlap_term(self, term: str) -> PairTable:
        """The same table with ``z2 = 0.5 z2w + 0.5 <term>`` (``"z2o"``: the paper; ``"z2p"``: opposable)."""
        term = check_overlap_term(term)
        if term == self.overlap_term:
            return self
        return replace(self, z2=0.5 * self.z2w + 0.5 * self.term(term), overlap_term=term)


def pair_table(
    thumb: Sequence[ChainMetrics],
    fingers: Sequence[Mapping[str, ChainMetrics]],
    *,
    on_finger: Callable[[str], None] | None = None,
    opposition: float = DEFAULT_OPPOSITION,
    overlap_term: str = "z2o",
    finger_terms: str = "index",
) -> PairTable:
    """Terms of every (thumb design, finger design) pair, by :func:`hand_design.terms.combine` on arrays.

    ``fingers`` holds ``{finger: metrics}`` per finger design (the same fingers in each, summed in
    :func:`~hand_design.pair_terms.finger_order`); ``opposition`` [rad] is the tolerance of the opposable overlaps
    (NaN, as ``z2p``, without masks); ``on_finger`` is called after each finger's matrices (for progress).
    """
    overlap_term = check_overlap_term(overlap_term)
    opposition = check_opposition(opposition)
    names = finger_order(fingers[0])
    check_finger_terms(finger_terms, names)
    overlaps, opposable = overlap_matrices(thumb, fingers, names, opposition, on_finger=on_finger)

    def values(ms: Sequence[ChainMetrics], axis: int) -> ChainValues:
        cols = [np.array([getattr(m, k) for m in ms]) for k in ("manipulability", "volume", "sensitivity")]
        return ChainValues(*(np.expand_dims(c, axis) for c in cols))

    t_values = values(thumb, 1)
    f_values = {f: values([fd[f] for fd in fingers], 0) for f in names}
    terms = combine(t_values, f_values, overlaps, opposable, finger_terms=finger_terms, overlap_term=overlap_term)

    def full(x: np.ndarray) -> np.ndarray:
        return np.broadcast_to(x, (len(thumb), len(fingers))).copy()

    return PairTable(
        thumb=tuple(t.lengths for t in thumb),
        finger=tuple(fd[names[0]].lengths for fd in fingers),
        overlaps=overlaps,
        z1=full(terms.z1),
        z2w=full(terms.z2w),
        z2o=terms.z2o,
        z2=terms.z2,
        z3=full(terms.z3),
        feasible=terms.feasible,
        opposable=opposable,
        z2p=terms.z2p,
        overlap_term=overlap_term,
    )


@dataclass(frozen=True)
class Normalisation:
    """``z_m``, ``z_w``, ``z_s`` and ``z_p`` over the feasible normalisation pairs.

    ``z_w`` is ``max z2w + max z2o`` (``max z2w + max z2p`` when ``overlap_term`` is ``"z2p"``); ``z_p`` is
    ``max z2p`` (NaN without orientation masks).
    """

    z_m: float
    z_w: float
    z_s: float
    max_z2w: float
    max_z2o: float
    feasible_pairs: int
    z_p: float = math.nan
    overlap_term: str = "z2o"

    def __post_init__(self) -> None:
        check_overlap_term(self.overlap_term)


def normalisation(table: PairTable) -> Normalisation:
    """Normalisation values over the feasible pairs of ``table`` (``z_w`` by its ``overlap_term``)."""
    ok = table.feasible
    if not ok.any():
        raise NoFeasiblePairError(
            f"none of the {ok.size} normalisation pairs is feasible (some finger never overlaps the thumb)"
        )
    return term_maxima({k: table.term(k)[ok] for k in ("z1", "z2w", "z2o", "z3", "z2p")}, table.overlap_term)


def term_maxima(terms: Mapping[str, npt.ArrayLike], overlap_term: str) -> Normalisation:
    """The normalisation values of the feasible pairs' (or designs') ``terms`` (``z_p`` NaN when some z2p is NaN)."""
    top = {k: float(np.max(v)) for k, v in terms.items()}
    return Normalisation(
        z_m=top["z1"],
        z_w=top["z2w"] + (top["z2o"] if overlap_term == "z2o" else top["z2p"]),
        z_s=top["z3"],
        max_z2w=top["z2w"],
        max_z2o=top["z2o"],
        feasible_pairs=int(np.size(terms["z1"])),
        z_p=top["z2p"],
        overlap_term=overlap_term,
    )


def weighted_terms(
    norm: Normalisation, weights: Sequence[float], overlap_term: str
) -> list[tuple[int, float, str, float, float]]:
    """The weighted terms of the objective ``sum sign * weight * term / scale``: ``(index, weight, term, sign, scale)``.

    A zero weight drops its term (even where its normaliser is 0 or NaN). Shared by :func:`objective`,
    :func:`hand_design.study.pareto.weight_map` and the optimiser's objective. Raises InvalidParameterError
    (``overlap_term`` is not the normalisation's), NoFeasiblePairError (a weighted term's normaliser is 0, or z_p (c4)
    or z_w of z2p is NaN (no orientation masks)).
    """
    if len(weights) not in (3, 4):
        raise InvalidParameterError(f"weights {tuple(weights)!r} must be 3 numbers (c1, c2, c3) or 4 (and c4)")
    c = [float(x) for x in weights] + [0.0] * (4 - len(weights))
    if overlap_term != norm.overlap_term:
        raise InvalidParameterError(
            f"the pair terms use overlap term {overlap_term!r} but the normalisation {norm.overlap_term!r}"
        )
    out = []
    for k, (term, scale, sign, name) in enumerate(
        (("z1", norm.z_m, 1.0, "z_m"), ("z2", norm.z_w, 1.0, "z_w"), ("z3", norm.z_s, -1.0, "z_s"),
         ("z2p", norm.z_p, 1.0, "z_p"))
    ):  # fmt: skip
        if c[k] == 0:
            continue
        if math.isnan(scale) and (k == 3 or (k == 1 and overlap_term == "z2p")):
            why = "z2p replaces z2o" if k == 1 else "c4 weights z2p"
            raise NoFeasiblePairError(
                f"normalisation value {name} is NaN: {why}, which needs orientation masks on every chain "
                "(sampling.orientation_bins > 0)"
            )
        if scale == 0:
            extra = " (no feasible normalisation pair has an opposable overlap)" if k == 3 else ""
            raise NoFeasiblePairError(f"normalisation value {name} is 0{extra}: its term cannot be weighted")
        out.append((k, c[k], term, sign, scale))
    return out


def objective(table: PairTable, norm: Normalisation, weights: Sequence[float]) -> np.ndarray:
    """``f = c1 z1/z_m + c2 z2/z_w - c3 z3/z_s + c4 z2p/z_p`` for every pair (NaN where infeasible).

    ``norm`` is of the same ``overlap_term`` as ``table``; ``weights`` are ``(c1, c2, c3)`` or ``(c1, c2, c3, c4)``;
    errors as in :func:`weighted_terms`.
    """
    f = np.zeros(table.z1.shape)
    for _, c, term, sign, scale in weighted_terms(norm, weights, table.overlap_term):
        f += sign * c * table.term(term) / scale
    return np.where(table.feasible, f, np.nan)


@dataclass(frozen=True)
class Optimum:
    """The best pair of a case (``ties``: the pairs tied with it, 1 when unique; ``opposable``: NaN without masks)."""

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
    """The best feasible pair of ``table`` under objective values ``f`` (ties: docs/method.md, "Interpretations")."""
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
