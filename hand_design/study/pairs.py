"""The paper study's table of design pairs: their terms, the normalisation and the objective.

See docs/method.md, sections "Terms" to "Search". The terms are :func:`hand_design.terms.combine`'s, on arrays;
the search over the table is :mod:`hand_design.study.optima`. A pair is feasible when all four overlaps are non-zero.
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
from ..terms import OVERLAP_TERMS, ChainValues, check_finger_terms, check_overlap_term, combine  # noqa: F401 (kept names)
from .opposable import overlap_matrices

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
        thumb: Thumb designs (rows; ``finger``: the columns).
        opposable: ``{finger: opposable overlap volume}`` arrays (NaN without orientation masks or when not given;
            so is ``z2p``).
        overlap_term: The overlap term of ``z2``: ``"z2o"`` (the paper) or ``"z2p"``.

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

    Args:
        thumb: Thumb metrics, one per thumb design.
        fingers: ``{finger: metrics}`` per finger design (the same fingers in each, summed in
            :func:`~hand_design.pair_terms.finger_order`).
        on_finger: Called after each finger's overlap matrices (for progress).
        opposition: Opposition tolerance theta [rad] of the opposable overlaps (NaN, as ``z2p``, without masks).
        overlap_term: The overlap term of ``z2``: ``"z2o"`` (the paper) or ``"z2p"``.
        finger_terms: The finger whose W, volume and s stand for all (the paper: ``"index"``), or ``"mean"``.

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
    """Normalisation values over the feasible pairs of ``table`` (``z_w`` by its ``overlap_term``).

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
    z_p = float(table.z2p[ok].max())
    return Normalisation(
        z_m=float(table.z1[ok].max()),
        z_w=max_z2w + (max_z2o if table.overlap_term == "z2o" else z_p),
        z_s=float(table.z3[ok].max()),
        max_z2w=max_z2w,
        max_z2o=max_z2o,
        feasible_pairs=int(ok.sum()),
        z_p=z_p,
        overlap_term=table.overlap_term,
    )


def weighted_terms(
    norm: Normalisation, weights: Sequence[float], overlap_term: str
) -> list[tuple[int, float, str, float, float]]:
    """The weighted terms of the objective ``sum sign * weight * term / scale``: ``(index, weight, term, sign, scale)``.

    A zero weight drops its term (even where its normaliser is 0 or NaN). Shared by :func:`objective`,
    :func:`hand_design.study.pareto.weight_map` and the optimiser's objective.

    Raises:
        InvalidParameterError: ``overlap_term`` is not the normalisation's.
        NoFeasiblePairError: A weighted term's normaliser is 0, or z_p (c4) or z_w of z2p is NaN (no orientation masks).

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

    ``norm`` is of the same ``overlap_term`` as ``table``; ``weights`` are ``(c1, c2, c3)`` or ``(c1, c2, c3, c4)``.

    Raises:
        InvalidParameterError: Not 3 or 4 weights, or the table and the normalisation use different overlap terms.
        NoFeasiblePairError: A weighted term's normaliser is 0 or NaN.

    """
    f = np.zeros(table.z1.shape)
    for _, c, term, sign, scale in weighted_terms(norm, weights, table.overlap_term):
        f += sign * c * table.term(term) / scale
    return np.where(table.feasible, f, np.nan)
