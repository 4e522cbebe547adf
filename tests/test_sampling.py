"""The one settings value: the paper's Sampling."""

from __future__ import annotations

import math

import pytest

from hand_design.exceptions import InvalidParameterError
from hand_design.hand_metrics import evaluate_chains
from hand_design.metrics import evaluate_chain
from hand_design.model import HandModel
from hand_design.sampling import Sampling


def test_paper_sampling_steps() -> None:
    """Thumb 5 deg, every finger (and any other chain) 3 deg, voxel 0.05, 64 bins."""
    s = Sampling.paper()
    assert s.step_for("thumb") == math.radians(5)
    assert [s.step_for(f) for f in ("index", "middle", "ring", "little", "other")] == [math.radians(3)] * 5
    assert s.voxel_size == 0.05 and s.bins == 64 and s.opposition == math.radians(30)


def test_chain_evaluation_is_one_for_both_paths() -> None:
    """evaluate_chain and evaluate_chains at one Sampling: the same numbers."""
    hand = HandModel.from_parameters()
    m = Sampling.paper(thumb_step=math.radians(15), finger_step=math.radians(15), voxel_size=0.05)
    a = evaluate_chain(hand, "thumb", m)
    c = evaluate_chains(hand, {"thumb": hand.chain("thumb")}, m).metrics["thumb"]
    chain = hand.chain("thumb")
    size = math.prod(round((hi - lo) / math.radians(15)) + 1 for lo, hi in zip(chain.lower, chain.upper))
    assert a.n_configurations == size
    for x in (c,):
        assert x.voxels == a.voxels
        assert (x.manipulability, x.sensitivity, x.n_configurations) == (a.manipulability, a.sensitivity, size)


def test_chain_evaluation_needs_a_voxel_edge() -> None:
    """A rule (no voxel edge) is the hand's to resolve: a chain alone refuses it."""
    hand = HandModel.from_parameters()
    with pytest.raises(InvalidParameterError, match="voxel"):
        evaluate_chain(hand, "thumb", Sampling(step=math.radians(15)))
