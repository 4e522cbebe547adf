"""URDF generation: reconstruction of the modified-DH hand of docs/method.md, validation, structure."""

from __future__ import annotations

import io
import math

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy
from dh_reference import chain_tip, finger_rows, thumb_rows

from hand_design import FingerLayout, HandModel, HandParameters, generate_urdf, validate_urdf
from hand_design.params import FINGER_NAMES

LENGTH_SETS = [
    ((0.17, 0.17, 0.17), (0.15, 0.15, 0.15)),
    ((0.31, 0.10, 0.10), (0.25, 0.10, 0.10)),
    ((0.12, 0.23, 0.16), (0.11, 0.21, 0.13)),
]
N_CONFIGS = 250


def _random_configs(rng, lower, upper, n):
    lower, upper = np.asarray(lower), np.asarray(upper)
    return lower + (upper - lower) * rng.random((n, len(lower)))


@pytest.fixture(scope="module", params=LENGTH_SETS, ids=lambda p: f"thumb{p[0]}-finger{p[1]}")
def hand(request):
    thumb, finger = request.param
    params = HandParameters(thumb=thumb, finger=finger)
    return params, HandModel.from_parameters(params)


def _spec_ranges_deg():
    return {
        "thumb": [(-30, 90), (-90, 30), (-60, 60), (-90, 0), (-90, 0)],
        "finger": [(-30, 30), (-90, 30), (-90, 0), (-90, 0)],
    }


@pytest.mark.parametrize("chain", ["thumb", *FINGER_NAMES])
def test_tip_pose_matches_independent_dh_product(hand, chain):
    """Pinocchio's fingertip pose equals the DH product of the method's tables to 1e-12."""
    params, hm = hand
    model, data = hm.model, hm.model.createData()
    c = hm.chain(chain)
    rng = np.random.default_rng(hash(chain) % 2**32)
    qs = _random_configs(rng, c.lower, c.upper, N_CONFIGS)
    offsets = FingerLayout().offsets()
    worst_p = worst_r = 0.0
    for qc in qs:
        q = pin.neutral(model)
        q[list(c.idx_q)] = qc
        pin.framesForwardKinematics(model, data, q)
        got = data.oMf[c.tip_frame_id]
        if chain == "thumb":
            ref = chain_tip(thumb_rows(qc, *params.thumb))
        else:
            ref = chain_tip(finger_rows(qc, *params.finger, offset=offsets[chain]))
        worst_p = max(worst_p, np.abs(got.translation - ref[:3, 3]).max())
        worst_r = max(worst_r, np.abs(got.rotation - ref[:3, :3]).max())
    assert worst_p < 1e-12
    assert worst_r < 1e-12


def test_other_layout_is_honoured():
    """A non-default finger layout moves each finger base by its own offset."""
    layout = FingerLayout(index=0.05, middle=0.2, ring=0.33, little=0.5)
    params = HandParameters(layout=layout)
    hm = HandModel.from_parameters(params)
    data = hm.model.createData()
    rng = np.random.default_rng(7)
    for name, offset in layout.offsets().items():
        c = hm.chain(name)
        for qc in _random_configs(rng, c.lower, c.upper, 20):
            q = pin.neutral(hm.model)
            q[list(c.idx_q)] = qc
            pin.framesForwardKinematics(hm.model, data, q)
            ref = chain_tip(finger_rows(qc, *params.finger, offset=offset))
            np.testing.assert_allclose(data.oMf[c.tip_frame_id].homogeneous, ref, atol=1e-12)


def test_urdf_validates_in_yourdfpy_and_matches_pinocchio():
    """yourdfpy validates the URDF and its link transforms equal Pinocchio's."""
    params = HandParameters(thumb=(0.2, 0.2, 0.11), finger=(0.2, 0.13, 0.12))
    text = generate_urdf(params)
    validate_urdf(text)
    robot = yourdfpy.URDF.load(io.StringIO(text), load_meshes=False)
    assert robot.validate()
    hm = HandModel.from_parameters(params, urdf=text)
    rng = np.random.default_rng(3)
    q = pin.neutral(hm.model)
    cfg = {}
    for c in hm.chains.values():
        qc = _random_configs(rng, c.lower, c.upper, 1)[0]
        q[list(c.idx_q)] = qc
        cfg.update(dict(zip(c.joint_names, qc)))
    robot.update_cfg(cfg)
    data = hm.model.createData()
    pin.framesForwardKinematics(hm.model, data, q)
    for c in hm.chains.values():
        np.testing.assert_allclose(robot.get_transform(c.tip_frame), data.oMf[c.tip_frame_id].homogeneous, atol=1e-12)


def test_joint_limits_and_structure():
    """5 thumb + 4 x 4 finger revolute joints, named tips, the method's joint ranges."""
    hm = HandModel.from_parameters()
    model = hm.model
    revolute = [j for j in model.joints[1:] if j.shortname().startswith("JointModelR")]
    assert len(revolute) == 5 + 4 * 4 == model.nq == model.nv
    ranges = _spec_ranges_deg()
    for name, c in hm.chains.items():
        kind = "thumb" if name == "thumb" else "finger"
        assert c.tip_frame == f"{name}_tip"
        assert model.frames[c.tip_frame_id].name == f"{name}_tip"
        assert c.dof == len(ranges[kind])
        labels = ["q1", "q2", "q3", "q4", "q5"] if kind == "thumb" else ["q2", "q3", "q4", "q5"]
        assert c.joint_names == tuple(f"{name}_{lab}" for lab in labels)
        for lo, hi, (dlo, dhi) in zip(c.lower, c.upper, ranges[kind]):
            assert lo == pytest.approx(math.radians(dlo), abs=1e-15)
            assert hi == pytest.approx(math.radians(dhi), abs=1e-15)
        # each chain is serial: every joint's parent is the previous joint (or the root)
        parents = [int(model.parents[j]) for j in c.joint_ids]
        assert parents == [0, *c.joint_ids[:-1]]


def test_visual_geometry_present():
    """Every moving link and the palm carry visual geometry."""
    text = generate_urdf()
    robot = yourdfpy.URDF.load(io.StringIO(text), load_meshes=False)
    assert robot.link_map["hand_base"].visuals[0].geometry.box is not None
    for name in ["thumb", *FINGER_NAMES]:
        cylinders = [
            v
            for link in robot.robot.links
            if link.name.startswith(name)
            for v in link.visuals
            if v.geometry.cylinder is not None
        ]
        # proximal, middle/metacarpal and distal bones at least
        assert len(cylinders) >= 3
        lengths = sorted(v.geometry.cylinder.length for v in cylinders)
        assert any(abs(v - 0.15) < 1e-12 or abs(v - 0.17) < 1e-12 for v in lengths)


def test_fixed_row_rotation_is_rotx_then_rotz():
    """The fixed finger row 1 is RotX(90) RotZ(90), not URDF rpy (90, 0, 90)."""
    hm = HandModel.from_parameters()
    data = hm.model.createData()
    q = pin.neutral(hm.model)
    pin.framesForwardKinematics(hm.model, data, q)
    fid = hm.frame_id("index_base")
    expected = chain_tip([(np.pi / 2, 0.0, 0.0, np.pi / 2)])
    np.testing.assert_allclose(data.oMf[fid].homogeneous, expected, atol=1e-15)
