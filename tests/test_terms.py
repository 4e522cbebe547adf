"""The objective's terms for any hand, against the formulas written out in the test."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hand_design.exceptions import InvalidParameterError, UnknownNameError
from hand_design.spec import ChainSpec, HandSpec
from hand_design.terms import ChainValues, combine

T = ChainValues(2.0, 10.0, 0.5)
F = {"f1": ChainValues(1.0, 4.0, 0.25), "f2": ChainValues(3.0, 8.0, 0.75)}


def test_mean_over_fingers() -> None:
    """Three-digit hand: every term is the written-out formula, agg the mean."""
    t = combine(T, F, {"f1": 1.0, "f2": 0.5}, {"f1": 0.25, "f2": 0.0})
    assert t.z1 == 0.5 * 2.0 + 0.5 * (1.0 + 3.0) / 2
    assert t.z2w == 0.5 * 10.0 + 0.5 * (4.0 + 8.0) / 2
    assert t.z2o == (1.0 + 0.5) / 2
    assert t.z2 == 0.5 * t.z2w + 0.5 * t.z2o
    assert t.z3 == 0.5 * 0.5 + 0.5 * (0.25 + 0.75) / 2
    assert t.z2p == 0.125
    assert t.feasible is True


def test_named_finger_and_z2p_overlap_term() -> None:
    """agg a named finger takes its values; overlap_term z2p puts z2p in z2."""
    t = combine(T, F, {"f1": 1.0, "f2": 0.0}, {"f1": 0.5, "f2": 0.0}, finger_terms="f2", overlap_term="z2p")
    assert t.z1 == 0.5 * 2.0 + 0.5 * 3.0 and t.z3 == 0.5 * 0.5 + 0.5 * 0.75
    assert t.z2 == 0.5 * (0.5 * 10.0 + 0.5 * 8.0) + 0.5 * 0.25
    assert t.feasible is False


def test_paper_sum_bit_for_bit_on_arrays() -> None:
    """Arrays broadcast, and the mean of four overlaps is the paper's 0.25 (a + b + c + d) to the bit."""
    rng = np.random.default_rng(0)
    ov = {f: rng.random((5, 7)) for f in ("index", "middle", "ring", "little")}
    fingers = {f: ChainValues(rng.random((1, 7)), rng.random((1, 7)), rng.random((1, 7))) for f in ov}
    thumb = ChainValues(rng.random((5, 1)), rng.random((5, 1)), rng.random((5, 1)))
    t = combine(thumb, fingers, ov, None, finger_terms="index")
    paper = 0.25 * (ov["index"] + ov["middle"] + ov["ring"] + ov["little"])
    assert np.array_equal(t.z2o, paper)
    assert np.array_equal(t.z1, 0.5 * thumb.manipulability + 0.5 * fingers["index"].manipulability)
    assert t.feasible.shape == (5, 7) and math.isnan(t.z2p)


def test_bad_terms() -> None:
    """Unknown finger_terms and overlap terms name the valid ones; no finger is refused."""
    with pytest.raises(UnknownNameError, match=r"ring.*mean"):
        combine(T, F, {"f1": 1.0, "f2": 1.0}, finger_terms="ring")
    with pytest.raises(UnknownNameError, match="z9"):
        combine(T, F, {"f1": 1.0, "f2": 1.0}, overlap_term="z9")
    with pytest.raises(InvalidParameterError, match="at least one finger"):
        combine(T, {}, {})


def test_hand_spec_checks() -> None:
    """A spec with no finger, the thumb as a finger, or finger_terms naming no finger is refused."""
    chains = (ChainSpec("th"), ChainSpec("f1"), ChainSpec("f2"))
    spec = HandSpec(chains, fingers=("f1", "f2"), thumb="th", finger_terms="f1")
    assert spec.names == ("th", "f1", "f2")
    with pytest.raises(InvalidParameterError, match="at least one finger"):
        HandSpec(chains, fingers=(), thumb="th")
    with pytest.raises(InvalidParameterError, match="also listed as a finger"):
        HandSpec(chains, fingers=("f1", "th"), thumb="th")
    with pytest.raises(UnknownNameError, match="f3"):
        HandSpec(chains, fingers=("f1",), thumb="th", finger_terms="f3")
    with pytest.raises(UnknownNameError, match="nope"):
        HandSpec(chains, fingers=("nope",), thumb="th")
    s = HandSpec.from_tips(["f1", "f2"], thumb="th", pad_normals={"th": "flexion"})
    assert s.fingers == ("f1", "f2") and s.thumb == "th" and s.chain("th").pad_normal == "flexion"
    with pytest.raises(InvalidParameterError, match="not a tip"):
        HandSpec.from_tips(["f1"], thumb="th", tip_offsets={"zz": (0, 0, 0)})
