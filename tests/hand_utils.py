"""Shared helper of the hand tests: evaluate_hand on tip frames, from the old keyword arguments."""

from __future__ import annotations

from hand_design.hand_metrics import evaluate_hand
from hand_design.hand_result import HandMetrics
from hand_design.model import HandModel
from hand_design.sampling import Sampling
from hand_design.spec import HandSpec

SPEC_KEYS = ("thumb", "base", "hold", "ranges", "tip_offsets", "pad_normals", "finger_terms")


def evaluate_tips(hand: HandModel, tips, **kw) -> HandMetrics:
    """``evaluate_hand(hand, HandSpec.from_tips(tips, spec keys), Sampling(the other keys))``."""
    spec = {k: kw.pop(k) for k in SPEC_KEYS if k in kw}
    return evaluate_hand(hand, HandSpec.from_tips(tips, **spec), Sampling(**kw))
