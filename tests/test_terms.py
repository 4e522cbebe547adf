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


# ------------------------------------------------------------------ a hand of three fingers, end to end


@pytest.fixture(scope="module")
def three_fingers():
    """The paper hand at 15 deg, its thumb and three fingers (no little finger)."""
    from hand_design.hand_metrics import evaluate_hand
    from hand_design.model import HandModel
    from hand_design.sampling import Sampling

    spec = HandSpec.paper()
    spec = HandSpec(
        chains=tuple(c for c in spec.chains if c.chain_name != "little"),
        fingers=("index", "middle", "ring"),
        thumb="thumb",
        finger_terms="index",
    )
    s = math.radians(15)
    return evaluate_hand(HandModel.from_parameters(), spec, Sampling(step=s, voxel_size=0.05))


def _cells(m) -> set[tuple[int, ...]]:
    return {tuple(int(x) for x in row) for row in np.asarray(m.voxels.indices)}


@pytest.mark.parametrize("agg", ["index", "mean"])
def test_pair_terms_of_three_fingers(three_fingers, agg: str) -> None:
    """pair_terms on thumb + index, middle, ring: the terms written out here (overlaps from voxel cells)."""
    from hand_design.pair_terms import pair_terms

    hm = three_fingers
    t, fs = hm.chains["thumb"], {f: hm.chains[f] for f in ("index", "middle", "ring")}
    got = pair_terms(t, fs, finger_terms=agg)
    ovr = {f: len(_cells(t) & _cells(m)) * 0.05**3 for f, m in fs.items()}
    assert got.overlaps == pytest.approx(ovr, rel=1e-12)
    if agg == "index":
        w, v, s = fs["index"].manipulability, fs["index"].volume, fs["index"].sensitivity
    else:
        w = sum(m.manipulability for m in fs.values()) / 3
        v = sum(m.volume for m in fs.values()) / 3
        s = sum(m.sensitivity for m in fs.values()) / 3
    assert got.z1 == pytest.approx(0.5 * t.manipulability + 0.5 * w, rel=1e-12)
    assert got.z2w == pytest.approx(0.5 * t.volume + 0.5 * v, rel=1e-12)
    assert got.z2o == pytest.approx(sum(ovr.values()) / 3, rel=1e-12)
    assert got.z2 == pytest.approx(0.5 * got.z2w + 0.5 * got.z2o, rel=1e-12)
    assert got.z3 == pytest.approx(0.5 * t.sensitivity + 0.5 * s, rel=1e-12)
    assert got.feasible == all(x > 0 for x in ovr.values())
    if agg == "index":  # the hand's own terms are the same numbers
        assert hm.terms is not None
        assert hm.terms.as_dict() == pytest.approx(got.as_dict(), rel=1e-12, nan_ok=True)


def test_pair_terms_without_the_named_finger(three_fingers) -> None:
    """finger_terms naming a finger the hand lacks: UnknownNameError naming the valid ones, not a KeyError."""
    from hand_design.pair_terms import pair_terms

    hm = three_fingers
    fs = {f: hm.chains[f] for f in ("middle", "ring")}
    with pytest.raises(UnknownNameError, match=r"'index'.*mean.*middle.*ring"):
        pair_terms(hm.chains["thumb"], fs)
