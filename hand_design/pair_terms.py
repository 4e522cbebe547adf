"""Terms of a (thumb, finger) design pair from its chains' metrics, by :func:`hand_design.terms.combine`.

See docs/method.md, "Terms of a design pair"; :func:`evaluate_pair` evaluates a paper design pair end to end.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field

from .hand_parameters import HandParameters
from .metrics import ChainMetrics, as_sampling, evaluate_fingers, evaluate_thumb
from .orientation import DEFAULT_OPPOSITION, opposable_count, opposing_masks
from .params import FINGER_NAMES
from .sampling import Sampling
from .terms import ChainValues, check_finger_terms, combine


@dataclass(frozen=True)
class PairTerms:
    """Objective terms of a (thumb, finger) design pair: :class:`hand_design.terms.Terms` with the overlaps.

    Attributes:
        overlaps: ``{finger: |V_thumb ∩ V_finger| voxel_size^3}``.
        opposable: ``{finger: opposable overlap volume}`` (empty without orientation bins).
        z2p: The mean opposable overlap (NaN without bins).

    """

    z1: float
    z2w: float
    z2o: float
    z2: float
    z3: float
    overlaps: Mapping[str, float]
    feasible: bool
    opposable: Mapping[str, float] = field(default_factory=dict)
    z2p: float = math.nan

    def as_dict(self) -> dict[str, float]:
        """``{"z1": .., "z2w": .., "z2o": .., "z2": .., "z3": .., "z2p": ..}``."""
        return {"z1": self.z1, "z2w": self.z2w, "z2o": self.z2o, "z2": self.z2, "z3": self.z3, "z2p": self.z2p}


def finger_order(fingers: Iterable[str]) -> list[str]:
    """The finger names in the order the terms' sums run: the paper's (index to little) first, then the others."""
    names = list(fingers)
    return [f for f in FINGER_NAMES if f in names] + [f for f in names if f not in FINGER_NAMES]


def pair_terms(
    thumb: ChainMetrics,
    fingers: Mapping[str, ChainMetrics],
    *,
    finger_terms: str = "index",
    opposition: float = DEFAULT_OPPOSITION,
) -> PairTerms:
    """Terms of a thumb and its fingers (any names, one or more) by :func:`hand_design.terms.combine`.

    Args:
        thumb: The thumb's metrics.
        fingers: Each finger's metrics (the paper: index, middle, ring and little).
        finger_terms: A finger whose W, volume and s stand for all (the paper: ``"index"``), or
            ``"mean"`` (their mean over the fingers, for hands whose fingers differ).
        opposition: Opposition tolerance theta [rad] of the opposable overlaps (when the voxels carry orientation bins).

    Raises:
        InvalidParameterError: No finger.
        UnknownNameError: ``finger_terms`` is neither ``"mean"`` nor a finger.

    """
    names = finger_order(fingers)
    check_finger_terms(finger_terms, names)
    d3 = thumb.voxel_size**3
    tv = thumb.voxels
    overlaps = {f: tv.intersection_count(fingers[f].voxels) * d3 for f in names}
    opposable: dict[str, float] = {}
    if tv.orientations is not None and all(fingers[f].voxels.orientations is not None for f in names):
        opp = opposing_masks(tv.bins, float(opposition))
        opposable = {f: opposable_count(tv, fingers[f].voxels, opp) * d3 for f in names}

    def values(m: ChainMetrics) -> ChainValues:
        return ChainValues(m.manipulability, m.volume, m.sensitivity)

    t = combine(
        values(thumb), {f: values(fingers[f]) for f in names}, overlaps, opposable or None, finger_terms=finger_terms
    )
    terms = {k: getattr(t, k) for k in ("z1", "z2w", "z2o", "z2", "z3", "z2p")}
    return PairTerms(**terms, overlaps=overlaps, feasible=bool(t.feasible), opposable=opposable)


@dataclass(frozen=True)
class PairEvaluation:
    """A (thumb, finger) design pair: both chains' metrics and the pair's terms."""

    thumb: ChainMetrics
    fingers: Mapping[str, ChainMetrics]
    terms: PairTerms


def evaluate_pair(
    thumb: Sequence[float],
    finger: Sequence[float],
    settings: Sampling | None = None,
    params: HandParameters | None = None,
) -> PairEvaluation:
    """Evaluate the design pair (thumb lengths, finger lengths)."""
    t = evaluate_thumb(thumb, settings, params)
    f = evaluate_fingers(finger, settings, params)
    return PairEvaluation(t, f, pair_terms(t, f, opposition=as_sampling(settings).opposition))
