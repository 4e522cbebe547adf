"""Terms of a thumb and its fingers from their chains' metrics, by :func:`hand_design.terms.combine`.

See docs/method.md, "Terms of a design pair"; :func:`evaluate_pair` evaluates a paper design pair end to end.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

from .hand_metrics import chain_terms, evaluate_hand, thumb_overlaps
from .hand_parameters import HandParameters
from .metrics import ChainMetrics, as_sampling
from .model import HandModel
from .orientation import DEFAULT_OPPOSITION
from .params import FINGER_NAMES
from .sampling import Sampling
from .spec import HandSpec
from .terms import Terms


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
) -> Terms:
    """Terms of a thumb and its fingers (any names, one or more; summed in :func:`finger_order`).

    ``finger_terms`` is a finger whose W, volume and s stand for all (the paper: ``"index"``), or ``"mean"``;
    ``opposition`` [rad] the tolerance of the opposable overlaps (when the voxels carry orientation bins).

    Raises:
        InvalidParameterError: No finger.
        UnknownNameError: ``finger_terms`` is neither ``"mean"`` nor a finger.

    """
    ordered = {f: fingers[f] for f in finger_order(fingers)}
    return chain_terms(thumb, ordered, *thumb_overlaps(thumb, ordered, opposition), finger_terms)


@dataclass(frozen=True)
class PairEvaluation:
    """A (thumb, finger) design pair: both chains' metrics and the pair's terms."""

    thumb: ChainMetrics
    fingers: Mapping[str, ChainMetrics]
    terms: Terms


def evaluate_pair(
    thumb: Sequence[float],
    finger: Sequence[float],
    settings: Sampling | None = None,
    params: HandParameters | None = None,
) -> PairEvaluation:
    """Evaluate the design pair (thumb lengths, finger lengths) by :func:`~hand_design.hand_metrics.evaluate_hand`."""
    p = (HandParameters() if params is None else params).with_lengths(thumb=thumb, finger=finger)
    hm = evaluate_hand(HandModel.from_parameters(p), HandSpec.paper(p), as_sampling(settings))
    assert hm.terms is not None  # the paper's spec has a thumb
    return PairEvaluation(hm.chains["thumb"], {f: hm.chains[f] for f in hm.fingers}, hm.terms)
