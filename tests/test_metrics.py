"""Chain metrics: the compiled and numpy engines against the reference engine, independent checks, bad input."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from hand_design import HandModel, HandParameters
from hand_design.exceptions import GridError, GridTooLargeError, UnknownNameError
from hand_design.grid import JointGrid, sample_count
from hand_design.metrics import evaluate_chain
from hand_design.pair_terms import evaluate_pair, pair_terms
from hand_design.params import CHAIN_NAMES, FINGER_NAMES
from hand_design.sampling import Sampling
from hand_design.voxels import VoxelSet

DESIGNS = [
    ((0.17, 0.17, 0.17), (0.15, 0.15, 0.15)),
    ((0.31, 0.10, 0.10), (0.25, 0.10, 0.10)),
    ((0.12, 0.26, 0.13), (0.11, 0.13, 0.21)),
]


def _rel(a, b):
    return abs(a - b) / max(abs(a), abs(b), 1e-300)


@pytest.mark.parametrize("step_deg", [15, 10])
@pytest.mark.parametrize("design", DESIGNS, ids=lambda d: f"{d[0]}-{d[1]}")
def test_engines_equal_reference_on_full_coarse_grids(design, step_deg):
    """compiled, numpy and reference: identical voxel sets and W, s within 1e-12 relative, for every chain."""
    params = HandParameters(thumb=design[0], finger=design[1])
    hand = HandModel.from_parameters(params)
    step = math.radians(step_deg)
    settings = {
        e: Sampling.paper(thumb_step=step, finger_step=step, voxel_size=0.05, engine=e)
        for e in ("compiled", "numpy", "reference")
    }
    for chain in CHAIN_NAMES:
        r = evaluate_chain(hand, chain, settings["reference"])
        for engine in ("compiled", "numpy"):
            b = evaluate_chain(hand, chain, settings[engine])
            assert b.voxels == r.voxels, (engine, chain)
            assert b.n_configurations == r.n_configurations
            assert _rel(b.manipulability, r.manipulability) < 1e-12, (engine, chain)
            assert _rel(b.sensitivity, r.sensitivity) < 1e-12, (engine, chain)


def test_first_joint_shortcut_equals_full_grid():
    """W with the first joint held equals W over the full grid (default engine both ways)."""
    params = HandParameters(thumb=(0.12, 0.26, 0.13))
    hand = HandModel.from_parameters(params)
    for chain in ("thumb", "index"):
        a = evaluate_chain(hand, chain, Sampling.paper(thumb_step=math.radians(10), finger_step=math.radians(10)))
        b = evaluate_chain(
            hand,
            chain,
            Sampling.paper(thumb_step=math.radians(10), finger_step=math.radians(10), first_joint_invariance=False),
        )
        assert _rel(a.manipulability, b.manipulability) < 1e-12


@pytest.mark.parametrize("design", DESIGNS, ids=lambda d: f"{d[0]}-{d[1]}")
def test_sensitivity_equals_distal_length(design):
    """The distal column's norm is the tip's distance from the distal axis: the distal length."""
    settings = Sampling.paper(thumb_step=math.radians(15), finger_step=math.radians(15))
    ev = evaluate_pair(design[0], design[1], settings)
    assert ev.thumb.sensitivity == pytest.approx(design[0][2], rel=1e-12)
    for m in ev.fingers.values():
        assert m.sensitivity == pytest.approx(design[1][2], rel=1e-12)


def test_voxels_equal_direct_voxelisation_of_grid_points():
    """The workspace voxel set is exactly the voxelisation of every grid fingertip position."""
    hand = HandModel.from_parameters()
    c = hand.chain("thumb")
    settings = Sampling.paper(thumb_step=math.radians(15), voxel_size=0.025)
    m = evaluate_chain(hand, "thumb", settings)
    from hand_design.kinematics import ChainKinematics

    grid = JointGrid.for_chain(c, math.radians(15))
    pos, _ = ChainKinematics(hand.model, c, grid).forward(grid.unravel(np.arange(grid.size)))
    assert m.voxels == VoxelSet.from_points(pos, 0.025)
    assert m.volume == pytest.approx(m.voxels.count * 0.025**3, rel=1e-15)


def test_pair_terms_follow_spec_formulas():
    """z1, z2w, z2o, z2, z3 and feasibility from the chain metrics, recomputed here."""
    settings = Sampling.paper(thumb_step=math.radians(15), finger_step=math.radians(10))
    ev = evaluate_pair((0.21, 0.17, 0.13), (0.19, 0.14, 0.12), settings)
    t, f = ev.thumb, ev.fingers
    d3 = settings.voxel_size**3
    ovr = {n: len(np.intersect1d(t.voxels.keys, f[n].voxels.keys)) * d3 for n in FINGER_NAMES}
    assert ev.terms.overlaps == pytest.approx(ovr)
    assert ev.terms.z1 == pytest.approx((t.manipulability + f["index"].manipulability) / 2)
    assert ev.terms.z2w == pytest.approx((t.volume + f["index"].volume) / 2)
    assert ev.terms.z2o == pytest.approx(sum(ovr.values()) / 4)
    assert ev.terms.z2 == pytest.approx((ev.terms.z2w + ev.terms.z2o) / 2)
    assert ev.terms.z3 == pytest.approx((t.sensitivity + f["index"].sensitivity) / 2)
    assert ev.terms.feasible == all(v > 0 for v in ovr.values())


def test_zero_overlap_is_infeasible():
    """A finger whose workspace misses the thumb's makes the pair infeasible."""
    settings = Sampling.paper(thumb_step=math.radians(30), finger_step=math.radians(30))
    ev = evaluate_pair((0.17, 0.17, 0.17), (0.15, 0.15, 0.15), settings)
    far = {**ev.fingers}
    little = far["little"]
    far["little"] = dataclasses.replace(little, voxels=VoxelSet(np.array([], dtype=np.int64), little.voxel_size))
    terms = pair_terms(ev.thumb, far)
    assert terms.overlaps["little"] == 0
    assert not terms.feasible


def test_finger_metrics_are_translation_invariant():
    """W and s of the four fingers agree (they differ by a base translation only)."""
    settings = Sampling.paper(thumb_step=math.radians(30), finger_step=math.radians(10))
    ms = evaluate_pair((0.17, 0.17, 0.17), (0.2, 0.15, 0.1), settings).fingers
    ws = [ms[f].manipulability for f in FINGER_NAMES]
    assert max(ws) - min(ws) < 1e-12 * max(ws)


@pytest.mark.parametrize("bad", [0, -5, float("nan"), float("inf")])
def test_bad_steps(bad):
    """Zero, negative, NaN and infinite steps are errors."""
    with pytest.raises(GridError):
        Sampling.paper(thumb_step=bad)
    with pytest.raises(GridError):
        sample_count(0.0, 1.0, bad)


def test_step_that_does_not_divide_range():
    """7 degrees does not divide the thumb q1 range of 120 degrees; the message says so."""
    hand = HandModel.from_parameters()
    with pytest.raises(GridError, match=r"7 deg does not divide the range of thumb_q1 \[-30, 90\]"):
        evaluate_chain(hand, "thumb", Sampling.paper(thumb_step=math.radians(7)))


def test_samples_include_both_ends():
    """Thumb q1, -30..90 at 5 degrees: 25 samples, both ends, lower + k * step."""
    v = JointGrid.for_chain(HandModel.from_parameters().chain("thumb"), math.radians(5)).values[0]
    assert len(v) == 25
    assert v[0] == math.radians(-30)
    assert v[-1] == pytest.approx(math.radians(90), abs=1e-15)
    assert v[7] == math.radians(-30) + 7 * math.radians(5)


def test_grid_too_large_states_size():
    """A grid beyond the limit is refused before any allocation, with its size."""
    hand = HandModel.from_parameters()
    with pytest.raises(GridTooLargeError, match=r"configurations exceeds the limit"):
        JointGrid.for_chain(hand.chain("thumb"), math.radians(1e-6))
    with pytest.raises(GridTooLargeError, match=r"5.64e\+06"):
        JointGrid.for_chain(hand.chain("thumb"), math.radians(5), max_configurations=10**6)


def test_bad_voxel_size_and_engine():
    """Settings validate the voxel size and the engine name."""
    with pytest.raises(GridError):
        Sampling.paper(voxel_size=0.0)
    with pytest.raises(UnknownNameError, match=r"engine 'fast' is not one of \['compiled', 'numpy', 'reference'\]"):
        Sampling.paper(engine="fast")


def test_continuous_joint_has_no_limits_and_no_default_grid():
    """A continuous joint's limits are +-inf (not its cos/sin bounds); its chain needs a range."""
    from pathlib import Path

    from hand_design.exceptions import InvalidParameterError

    text = (Path(__file__).parent / "fixtures" / "three_finger.urdf").read_text()
    hand = HandModel.from_urdf(text)
    assert hand.joint_limits("f2_j1") == (-math.inf, math.inf)
    with pytest.raises(InvalidParameterError, match="f2_j1"):
        hand.make_chain("f2", "f2_tip")
    c = hand.make_chain("f2", "f2_tip", ranges={"f2_j1": (-1.0, 1.0)})
    k = c.joint_names.index("f2_j1")
    assert (c.lower[k], c.upper[k]) == (-1.0, 1.0)
