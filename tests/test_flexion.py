"""The ``"flexion"`` pad normal's sense from the geometry, against Pinocchio finite differences written here.

The oracle: for each tip, the distal joint (the tip frame's parent joint) is moved by +-h and the tip's motion
taken by central differences. Its sense is the one that moves the tip towards the opposing tips (a finger's
towards the thumb's, the thumb's towards the mean of the fingers'), by the sign of the cosines over two poses
of the whole hand (every joint at 0 clipped into its limits, every joint at mid-range) averaged with the
distances to the target as weights. The pad normal
is that motion in the tip frame. Real hands: the paper hand, Allegro right and left (example-robot-data) and
MyoHand (myosuite), each where installed.
"""

from __future__ import annotations

import importlib.util
import json
import logging
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from hand_design import cli
from hand_design.cli.common import pad_normals_from_args
from hand_design.model import HandModel
from hand_design.sources.models import example_robot_data_dir
from hand_design.spec import HandSpec
from hand_design.study.hand_table import load_hand_tables

FIXTURE = Path(__file__).parent / "fixtures" / "opposed_fingers.urdf"
ALLEGRO = ["link_3.0_tip", "link_7.0_tip", "link_11.0_tip"], "link_15.0_tip"
MYO = ["IFtip", "MFtip", "RFtip", "LFtip"], "THtip"
H = 1e-6


def _poses(model):
    lo, hi = np.asarray(model.lowerPositionLimit), np.asarray(model.upperPositionLimit)
    assert model.nq == model.nv  # one-DoF joints only: q holds the joint values
    finite = np.isfinite(lo) & np.isfinite(hi)
    return {"zero": np.where(finite, np.clip(0.0, lo, hi), 0.0), "mid": np.where(finite, 0.5 * (lo + hi), 0.0)}


def _tip(model, data, q, fid):
    pin.framesForwardKinematics(model, data, q)
    return data.oMf[fid].translation.copy(), data.oMf[fid].rotation.copy()


def _motion(model, data, q, fid):
    """d tip / d q_distal (world) by central differences, and the tip frame's rotation at ``q``."""
    i = int(model.joints[int(model.frames[fid].parentJoint)].idx_q)
    up, down = q.copy(), q.copy()
    up[i] += H
    down[i] -= H
    return (_tip(model, data, up, fid)[0] - _tip(model, data, down, fid)[0]) / (2 * H), _tip(model, data, q, fid)[1]


def oracle(model, fingers, thumb):
    """``{tip: (pad normal in the tip frame, weighted mean cosine)}`` of the rule, computed from the model alone."""
    data = model.createData()
    poses = _poses(model)
    fid = {t: int(model.getFrameId(t)) for t in [*fingers, thumb]}
    out = {}
    for t in fid:
        others = fingers if t == thumb else [thumb]
        dots, dists = [], []
        for q in poses.values():
            p = _tip(model, data, q, fid[t])[0]
            target = np.mean([_tip(model, data, q, fid[o])[0] for o in others], axis=0)
            v = _motion(model, data, q, fid[t])[0]
            dots.append(v @ (target - p) / np.linalg.norm(v))
            dists.append(np.linalg.norm(target - p))
        mean = sum(dots) / sum(dists)
        v, rot = _motion(model, data, poses["mid"], fid[t])
        local = rot.T @ v
        out[t] = (np.sign(mean) * local / np.linalg.norm(local), float(mean))
    return out


def _built(hand, fingers, thumb, rule="flexion"):
    spec = HandSpec.from_tips(fingers, thumb=thumb, pad_normals=dict.fromkeys([*fingers, thumb], rule))
    return spec.build(hand)


def _check(hand, fingers, thumb):
    chains = _built(hand, fingers, thumb)
    want = oracle(hand.model, fingers, thumb)
    for t, (normal, cos) in want.items():
        assert abs(cos) > 0.1, (t, cos)  # decided by the geometry, not the fallback
        np.testing.assert_allclose(chains[t].pad_normal_tip, normal, atol=1e-7, err_msg=t)
    return chains, want


def test_paper_hand_keeps_minus_y_and_it_moves_each_tip_towards_the_opposing_tips(caplog):
    hand = HandModel.from_parameters()
    with caplog.at_level(logging.WARNING, logger="hand_design"):
        chains = HandSpec.paper().build(hand)
    assert not caplog.records  # no fallback
    for name, chain in chains.items():
        assert chain.pad_normal_tip == (0.0, -1.0, 0.0), name  # exactly the paper's pad normal
        assert chain.pad_normal_tip == hand.chain(name).pad_normal_tip  # the chains from_parameters adds
    want = oracle(hand.model, ["index_tip", "middle_tip", "ring_tip", "little_tip"], "thumb_tip")
    for name, chain in chains.items():
        normal, cos = want[f"{name}_tip"]
        assert abs(cos) > 0.1
        np.testing.assert_allclose(chain.pad_normal_tip, normal, atol=1e-7, err_msg=name)


def _allegro(side):
    share = example_robot_data_dir()
    if share is None:
        pytest.skip("example-robot-data is not installed")
    return HandModel.load(share / f"robots/allegro_hand_description/urdf/allegro_{side}_hand.urdf")


@pytest.mark.parametrize("side", ["right", "left"])
def test_allegro_normals_equal_the_oracle_and_minus_flexion_flips_them(side):
    hand = _allegro(side)
    assert not hand.couplings
    chains, _ = _check(hand, *ALLEGRO)
    flipped = _built(hand, *ALLEGRO, rule="-flexion")
    for t, c in chains.items():
        assert flipped[t].pad_normal_tip == tuple(-x + 0.0 for x in c.pad_normal_tip)


def test_allegro_left_normals_mirror_the_right_ones():
    """At the mid-range pose the left hand is the right one mirrored in y: tips and world pad normals alike."""
    world = {}
    for side in ("right", "left"):
        hand = _allegro(side)
        chains = _built(hand, *ALLEGRO)
        data = hand.model.createData()
        q = _poses(hand.model)["mid"]
        world[side] = {
            t: (p, rot @ np.asarray(chains[t].pad_normal_tip))
            for t in chains
            for p, rot in [_tip(hand.model, data, q, chains[t].tip_frame_id)]
        }
    mirror = np.diag([1.0, -1.0, 1.0])
    for t, (p, n) in world["right"].items():
        np.testing.assert_allclose(world["left"][t][0], mirror @ p, atol=1e-9, err_msg=t)
        np.testing.assert_allclose(world["left"][t][1], mirror @ n, atol=1e-9, err_msg=t)


@pytest.fixture(scope="module")
def myohand(tmp_path_factory):
    if importlib.util.find_spec("myosuite") is None:
        pytest.skip("myosuite is not installed")
    scene = tmp_path_factory.mktemp("myo") / "myohand.xml"
    scene.write_text(
        '<mujoco model="myohand"><include file="myosuite:envs/myo/assets/hand/assets/myohand_assets.xml"/>'
        '<worldbody><include file="myosuite:envs/myo/assets/hand/assets/myohand_body.xml"/></worldbody></mujoco>'
    )
    return HandModel.load(scene)  # its meshes are not in the wheel: left out


def test_myohand_normals_equal_the_oracle_and_flex_as_myosuite_poses_do(myohand):
    """myosuite's own ASL hand poses flex the thumb with ip_flexion = -1.309 (and extend it near 0, in "3" and
    "5") and the fingers with md*_flexion > 0: the thumb's pad normal is its tip's motion as ip_flexion
    decreases, the fingers' as md*_flexion increases."""
    assert not myohand.couplings
    chains, _ = _check(myohand, *MYO)
    model = myohand.model
    data = model.createData()
    q = _poses(model)["mid"]
    for t, joint, sense in [
        ("THtip", "ip_flexion", -1.0),
        *[(f, f"md{i}_flexion", 1.0) for i, f in enumerate(MYO[0], 2)],
    ]:
        fid = chains[t].tip_frame_id
        assert model.names[int(model.frames[fid].parentJoint)] == joint
        v, rot = _motion(model, data, q, fid)
        local = sense * rot.T @ v
        np.testing.assert_allclose(chains[t].pad_normal_tip, local / np.linalg.norm(local), atol=1e-7, err_msg=t)


def test_no_thumb_or_an_ambiguous_sense_fall_back_to_the_range_rule_with_one_warning(caplog):
    """The fixture's distal joints range over [0, pi/2]: the range rule turns them positively, +y of each tip."""
    hand = HandModel.load(FIXTURE)
    with caplog.at_level(logging.WARNING, logger="hand_design"):
        alone = HandSpec.from_tips(["b_tip"], pad_normals={"b_tip": "flexion"}).build(hand)
    assert alone["b_tip"].pad_normal_tip == (0.0, 1.0, 0.0)
    assert len(caplog.records) == 1 and "no thumb" in caplog.records[0].getMessage()
    caplog.clear()
    # the first joints held at 0 and the distal ranges 1e-3 wide: in both poses the tips lie on the x axis and
    # move along y, normal to the direction to each other (cosine 0 up to 1e-3)
    spec = HandSpec.from_tips(
        ["b_tip"],
        thumb="a_tip",
        hold={"a_j1": 0.0, "b_j1": 0.0},
        ranges={"a_j2": (0.0, 1e-3), "b_j2": (0.0, 1e-3)},
        pad_normals={"a_tip": "flexion", "b_tip": "-flexion"},
    )
    with caplog.at_level(logging.WARNING, logger="hand_design"):
        chains = spec.build(hand)
    assert chains["a_tip"].pad_normal_tip == (0.0, 1.0, 0.0) and chains["b_tip"].pad_normal_tip == (0.0, -1.0, 0.0)
    messages = [r.getMessage() for r in caplog.records]
    assert len(messages) == 2 and all("ambiguous" in m and "range rule" in m for m in messages), messages


def test_minus_flexion_on_the_command_line_and_in_a_hands_file(tmp_path, capsys):
    assert pad_normals_from_args([["a_tip", "-flexion"], ["b_tip", "flexion"]]) == {
        "a_tip": "-flexion",
        "b_tip": "flexion",
    }
    argv = ["evaluate-model", str(FIXTURE), "--tip", "b_tip", "--thumb", "a_tip", "--step", "15", "--json"]
    normals = {}
    for rule in ("flexion", "-flexion"):
        assert cli.main([*argv, "--pad-normal", "b_tip", rule, "--pad-normal", "a_tip", "flexion"]) == 0
        normals[rule] = json.loads(capsys.readouterr().out)["tips"]["b_tip"]["pad_normal"]
    assert normals["-flexion"] == [-x + 0.0 for x in normals["flexion"]] and math.hypot(*normals["flexion"]) == 1.0
    hands = tmp_path / "hands.toml"
    hands.write_text(
        f'[[hand]]\nname = "f"\nmodel = "{FIXTURE}"\nthumb = "a_tip"\ntips = ["b_tip"]\n'
        'pad_normal = { a_tip = "flexion", b_tip = "-flexion" }\n'
    )
    (entry,) = load_hand_tables(hands)
    assert entry.pad_normals == {"a_tip": "flexion", "b_tip": "-flexion"}


def test_the_sense_follows_the_geometry_not_the_sign_of_the_range():
    """Allegro's thumb with its distal range cut to [-0.16, 0.1] rad: the range rule would turn it negatively."""
    hand = _allegro("right")
    fingers, thumb = ALLEGRO
    ranges = {"joint_15.0": (-0.16, 0.1)}
    spec = HandSpec.from_tips(fingers, thumb=thumb, ranges=ranges, pad_normals={thumb: "flexion"})
    cut = spec.build(hand)[thumb].pad_normal_tip
    np.testing.assert_allclose(cut, oracle(hand.model, fingers, thumb)[thumb][0], atol=1e-7)
    by_range = hand.make_chain("t", thumb, ranges=ranges, pad_normal="flexion").pad_normal_tip  # no target
    assert by_range == tuple(-x + 0.0 for x in cut)
