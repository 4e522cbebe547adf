"""One chain model for every hand: coupled chains, base frames, held joints and tip points.

Oracles written here, independent of the package's kinematics: Pinocchio called
configuration by configuration on a model built with Pinocchio's own mimic
support (its Jacobian is already with respect to the independent joints), and
trimmed URDFs written by hand.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pinocchio as pin
import pytest
from hand_utils import evaluate_tips

from hand_design.exceptions import InvalidParameterError, ModelError, UnknownNameError
from hand_design.grid import JointGrid
from hand_design.kinematics import ChainKinematics, jacobian_rank, manipulability
from hand_design.metrics import evaluate_chain
from hand_design.model import HandModel
from hand_design.sampling import Sampling
from hand_design.voxels import pack, voxel_indices


def _joint(name, parent, child, xyz, rpy="0 0 0", axis="0 0 1", lo=-1.0, hi=1.0, mimic="", kind="revolute"):
    limit = "" if kind == "fixed" else f'<axis xyz="{axis}"/><limit lower="{lo}" upper="{hi}" effort="1" velocity="1"/>'
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz}" rpy="{rpy}"/>{limit}{mimic}</joint><link name="{child}"/>'
    )


def _finger(prefix, parent, mimic_master):
    """A spatial 4-joint finger whose last joint mimics ``mimic_master`` (0.8 x + 0.1)."""
    mim = f'<mimic joint="{mimic_master}" multiplier="0.8" offset="0.1"/>'
    return "".join(
        [
            _joint(f"{prefix}_abd", parent, f"{prefix}_l0", "0.03 0.01 0.02", "0.1 0 0", "0 0 1", -0.4, 0.4),
            _joint(f"{prefix}_mcp", f"{prefix}_l0", f"{prefix}_l1", "0.01 0 0", "0 0 0", "0 1 0", -0.3, 1.4),
            _joint(f"{prefix}_pip", f"{prefix}_l1", f"{prefix}_l2", "0.05 0 0", "0 0 0", "0 1 0", 0.0, 1.5),
            _joint(f"{prefix}_dip", f"{prefix}_l2", f"{prefix}_l3", "0.03 0 0.002", "0 0 0", "0 1 0", -1, 2, mim),
            _joint(f"{prefix}_tipj", f"{prefix}_l3", f"{prefix}_tip", "0.02 0 0", kind="fixed"),
        ]
    )


ARM = "".join(
    [
        _joint("shoulder", "world", "upper", "0 0 0.3", "0 0 0", "0 1 0", -1.0, 1.0),
        _joint("elbow", "upper", "fore", "0.3 0 0", "0 0 0", "0 0 1", -1.0, 1.0),
        _joint("wrist", "fore", "palm", "0.25 0 0", "0.2 -0.1 0.3", "1 0 0", -0.5, 0.5),
        _joint("palm_site_joint", "palm", "palm_site", "0.01 0.02 0.0", "0 0 0.2", kind="fixed"),
    ]
)
#: An arm (3 joints) with a hand of two coupled fingers; finger b's last joint mimics its pip.
ARM_HAND = (
    f'<robot name="armhand"><link name="world"/>{ARM}'
    f"{_finger('a', 'palm', 'a_pip')}{_finger('b', 'palm_site', 'b_pip')}</robot>"
)


def _pinocchio_loop(model, frame, joints, grid_values, *, base=None, offset=None, fixed=None):
    """Positions (N, 3) in ``base`` and Jacobians (N, 3, m) wrt ``joints``: Pinocchio per configuration."""
    data = model.createData()
    fid = model.getFrameId(frame)
    bid = model.getFrameId(base) if base else 0
    idx_q = [model.joints[model.getJointId(j)].idx_q for j in joints]
    idx_v = [model.joints[model.getJointId(j)].idx_v for j in joints]
    q = pin.neutral(model)
    for j, v in (fixed or {}).items():
        q[model.joints[model.getJointId(j)].idx_q] = v
    off = np.zeros(3) if offset is None else np.asarray(offset)
    pos, jac = [], []
    for values in itertools.product(*grid_values):
        q[idx_q] = values
        pin.framesForwardKinematics(model, data, q)
        j6 = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
        arm = data.oMf[fid].rotation @ off
        lin = j6[:3, idx_v] + np.cross(j6[3:, idx_v], arm, axis=0)
        b = data.oMf[bid]
        pos.append(b.actInv(data.oMf[fid].act(off)))
        jac.append(b.rotation.T @ lin)
    return np.array(pos), np.array(jac)


def _split(hand, chain, grid, **kw):
    kin = ChainKinematics(hand.model, chain, grid, **kw)
    pos, jac = kin.forward(grid.unravel(np.arange(grid.size)))
    return kin, pos, jac


def _coarse_grid(chain, n=4):
    return JointGrid(tuple(np.linspace(lo, hi, n) for lo, hi in zip(chain.lower, chain.upper)))


@pytest.fixture(scope="module")
def arm_hand():
    return HandModel.from_urdf(ARM_HAND)


def test_pinocchio_mimic_model_is_used(arm_hand):
    """Pinocchio accepts these mimics: the model has JointModelMimic joints and the couplings are native."""
    assert arm_hand.couplings["a_dip"].native
    assert (arm_hand.couplings["a_dip"].scale, arm_hand.couplings["a_dip"].offset) == (0.8, 0.1)
    assert "a_dip" not in arm_hand.sampled_joints()


def test_coupled_chain_equals_pinocchio_per_configuration(arm_hand):
    """Positions and Jacobians (wrt the independent joints) equal Pinocchio's own mimic model, point by point."""
    chain = arm_hand.make_chain("a", "a_tip")
    assert chain.joint_names == ("shoulder", "elbow", "wrist", "a_abd", "a_mcp", "a_pip")
    grid = _coarse_grid(chain, 3)
    _, pos, jac = _split(arm_hand, chain, grid)
    ref_pos, ref_jac = _pinocchio_loop(arm_hand.model, "a_tip", chain.joint_names, grid.values)
    np.testing.assert_allclose(pos, ref_pos, atol=1e-12)
    np.testing.assert_allclose(jac, ref_jac, atol=1e-12)


@pytest.mark.parametrize("inner_limit", [1, 3, 9, 27, 2**16])
def test_coupled_streams_equal_pinocchio_at_every_split(arm_hand, inner_limit):
    """Streamed voxels, W and s equal the per-configuration loop whichever split the engine picks."""
    chain = arm_hand.make_chain("b", "b_tip", base="palm", hold={"a_abd": 0.1})
    grid = _coarse_grid(chain, 5)
    kin = ChainKinematics(arm_hand.model, chain, grid, inner_limit=inner_limit, chunk_points=7)
    ref_pos, ref_jac = _pinocchio_loop(arm_hand.model, "b_tip", chain.joint_names, grid.values, base="palm")
    pts = np.concatenate(list(kin.iter_positions()))
    keys = np.unique(pack(voxel_indices(pts, 0.004)))
    np.testing.assert_array_equal(keys, np.unique(pack(voxel_indices(ref_pos, 0.004))))
    cols = np.concatenate(list(kin.iter_jacobian_columns()))
    w_ref = np.sqrt(np.linalg.det(ref_jac @ np.transpose(ref_jac, (0, 2, 1))).clip(0))
    assert math.isclose(manipulability(cols).sum(), w_ref.sum(), rel_tol=1e-10)
    s_ref = np.linalg.norm(ref_jac[:, :, chain.distal], axis=1).sum()
    assert math.isclose(np.linalg.norm(cols[:, chain.distal, :], axis=1).sum(), s_ref, rel_tol=1e-12)


def test_mimic_of_mimic_is_coupled_by_the_package():
    """Pinocchio refuses a mimic of a mimic: the package applies the coupling, and matches finite differences."""
    chain3 = _joint("c_dip2", "b_l3", "b_l4", "0.01 0 0", axis="0 1 0", lo=-3, hi=3,
                    mimic='<mimic joint="b_dip" multiplier="0.5" offset="-0.2"/>')  # fmt: skip
    text = ARM_HAND.replace(
        "</robot>", chain3 + _joint("c_tipj", "b_l4", "c_tip", "0.015 0 0", kind="fixed") + "</robot>"
    )
    hand = HandModel.from_urdf(text)
    assert not hand.couplings["c_dip2"].native
    assert hand.couplings["c_dip2"].driver == "b_pip"
    assert math.isclose(hand.couplings["c_dip2"].scale, 0.4) and math.isclose(
        hand.couplings["c_dip2"].offset, 0.05 - 0.2
    )
    chain = hand.make_chain("c", "c_tip", base="palm")
    grid = _coarse_grid(chain, 3)
    _, pos, jac = _split(hand, chain, grid)
    # finite differences of positions computed from the independent joint values, couplings applied by hand
    model, data = hand.model, hand.model.createData()
    fid, bid = model.getFrameId("c_tip"), model.getFrameId("palm")

    def point(values):
        q = pin.neutral(model)
        vals = dict(zip(chain.joint_names, values))
        vals["b_dip"] = 0.8 * vals["b_pip"] + 0.1
        vals["c_dip2"] = 0.5 * vals["b_dip"] - 0.2
        for name, v in vals.items():
            q[model.joints[model.getJointId(name)].idx_q] = v
        pin.framesForwardKinematics(model, data, q)
        return data.oMf[bid].actInv(data.oMf[fid].translation)

    h = 1e-6
    for n in [0, 5, 17, 26]:
        x = np.array([v[i] for v, i in zip(grid.values, grid.unravel(np.array([n]))[0])])
        np.testing.assert_allclose(pos[n], point(x), atol=1e-12)
        fd = np.stack([(point(x + h * e) - point(x - h * e)) / (2 * h) for e in np.eye(len(x))], axis=1)
        np.testing.assert_allclose(jac[n], fd, atol=1e-8)


def _trimmed_hand(wrist_value):
    """The same hand written with the palm as root and the wrist's placement folded in (nothing above)."""
    return f'<robot name="trimmed"><link name="palm"/>{_finger("a", "palm", "a_pip")}' + (
        _joint("palm_site_joint", "palm", "palm_site", "0.01 0.02 0.0", "0 0 0.2", kind="fixed")
        + _finger("b", "palm_site", "b_pip")
        + "</robot>"
    )


def test_base_and_hold_equal_the_trimmed_model(arm_hand):
    """--base palm (arm held at neutral) equals evaluating a URDF that has no arm: identical numbers."""
    trimmed = HandModel.from_urdf(_trimmed_hand(0.0))
    step = math.radians(15)
    full = evaluate_tips(arm_hand, ["b_tip"], thumb="a_tip", base="palm", step=step, voxel_size=0.004, fit_step=True)
    ref = evaluate_tips(trimmed, ["b_tip"], thumb="a_tip", step=step, voxel_size=0.004, fit_step=True)
    for tip in ("a_tip", "b_tip"):
        a, b = full.chains[tip], ref.chains[tip]
        assert full.definitions[tip].joint_names == ref.definitions[tip].joint_names
        np.testing.assert_array_equal(a.voxels.keys, b.voxels.keys)
        assert math.isclose(a.manipulability, b.manipulability, rel_tol=1e-12)
        assert math.isclose(a.sensitivity, b.sensitivity, rel_tol=1e-12)
    assert full.overlaps == ref.overlaps


def test_held_joint_equals_a_fixed_joint(arm_hand):
    """Holding a_mcp at 0.7 equals a URDF where a_mcp is a fixed joint turned by 0.7 about its axis (y)."""
    held = arm_hand.make_chain("a", "a_tip", base="palm", hold={"a_mcp": 0.7})
    assert held.joint_names == ("a_abd", "a_pip")
    text = _trimmed_hand(0.0).replace(
        '<joint name="a_mcp" type="revolute"><parent link="a_l0"/><child link="a_l1"/>'
        '<origin xyz="0.01 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>'
        '<limit lower="-0.3" upper="1.4" effort="1" velocity="1"/>',
        '<joint name="a_mcp" type="fixed"><parent link="a_l0"/><child link="a_l1"/>'
        '<origin xyz="0.01 0 0" rpy="0 0.7 0"/>',
    )
    fixed = HandModel.from_urdf(text)
    ref = fixed.make_chain("a", "a_tip")
    assert ref.joint_names == held.joint_names
    settings = Sampling.paper(voxel_size=0.003)
    step = math.radians(5)
    a = evaluate_chain(arm_hand, held, settings, grid=JointGrid.for_chain(held, step, fit_step=True), step=step)
    b = evaluate_chain(fixed, ref, settings, grid=JointGrid.for_chain(ref, step, fit_step=True), step=step)
    np.testing.assert_array_equal(a.voxels.keys, b.voxels.keys)
    assert math.isclose(a.manipulability, b.manipulability, rel_tol=1e-12)
    assert a.rank == b.rank == 2  # two flexing joints of a spatial finger: a surface


def test_tip_offset_equals_pinocchio_point_jacobian(arm_hand):
    """A tip point offset in its frame moves with the frame: v = v_frame + w x (R offset)."""
    offset = (0.004, -0.003, 0.006)
    chain = arm_hand.make_chain("a", "a_tip", base="palm_site", tip_offset=offset)
    grid = _coarse_grid(chain, 3)
    _, pos, jac = _split(arm_hand, chain, grid)
    ref_pos, ref_jac = _pinocchio_loop(
        arm_hand.model, "a_tip", chain.joint_names, grid.values, base="palm_site", offset=offset
    )
    np.testing.assert_allclose(pos, ref_pos, atol=1e-12)
    np.testing.assert_allclose(jac, ref_jac, atol=1e-12)


@pytest.mark.parametrize("engine", ["compiled", "numpy"])
def test_reference_engine_equals_split_engines_on_a_coupled_held_chain(arm_hand, engine):
    """The reference engine (Pinocchio per configuration) gives the compiled and numpy engines' numbers."""
    chain = arm_hand.make_chain("b", "b_tip", base="palm", hold={"b_abd": -0.2}, tip_offset=(0.0, 0.0, 0.003))
    grid = _coarse_grid(chain, 6)
    out = {}
    for e in (engine, "reference"):
        out[e] = evaluate_chain(arm_hand, chain, Sampling.paper(voxel_size=0.002, engine=e), grid=grid, step=0.1)
    a, b = out[engine], out["reference"]
    np.testing.assert_array_equal(a.voxels.keys, b.voxels.keys)
    assert math.isclose(a.manipulability, b.manipulability, rel_tol=1e-12)
    assert math.isclose(a.sensitivity, b.sensitivity, rel_tol=1e-12)
    assert a.rank == b.rank == 2


def test_one_joint_chain_manipulability_is_the_tip_speed():
    """m = 1: W is the mean of |J|, the tip's distance from the joint axis (here 0.05 at every sample)."""
    text = (
        '<robot name="one"><link name="base"/>'
        + _joint("j", "base", "l", "0 0 0", lo=-1, hi=1)
        + _joint("t", "l", "tip", "0.03 0.04 0.2", kind="fixed")
        + "</robot>"
    )
    hand = HandModel.from_urdf(text, ["tip"])
    m = evaluate_chain(hand, "tip", Sampling.paper(voxel_size=0.01), step=0.1)
    assert (m.rank, m.measure) == (1, "sqrt(det(J^T J))")
    assert math.isclose(m.manipulability, 0.05, rel_tol=1e-12)


def test_planar_3r_chain_has_rank_2_and_the_area_measure():
    """Three parallel axes: J has rank 2; W is the mean product of the two singular values (not 0)."""
    text = (
        '<robot name="p"><link name="base"/>'
        + "".join(
            [
                _joint("j1", "base", "l1", "0 0 0", lo=0, hi=1),
                _joint("j2", "l1", "l2", "0.05 0 0", lo=0, hi=1),
                _joint("j3", "l2", "l3", "0.04 0 0", lo=0, hi=1),
                _joint("t", "l3", "tip", "0.03 0 0", kind="fixed"),
            ]
        )
        + "</robot>"
    )
    hand = HandModel.from_urdf(text, ["tip"])
    chain = hand.chain("tip")
    grid = JointGrid.for_chain(chain, 0.25)
    kin = ChainKinematics(hand.model, chain, grid)
    assert jacobian_rank(kin) == 2
    m = evaluate_chain(hand, "tip", Sampling.paper(voxel_size=0.01), step=0.25)
    _, jac = kin.forward(grid.unravel(np.arange(grid.size)))
    sv = np.linalg.svd(jac, compute_uv=False)
    assert math.isclose(m.manipulability, float((sv[:, 0] * sv[:, 1]).mean()), rel_tol=1e-10)
    assert m.measure == "product of the 2 non-zero singular values"


@pytest.mark.parametrize(
    ("kwargs", "error", "needle"),
    [
        ({"base": "nowhere"}, UnknownNameError, "nowhere"),
        ({"base": "b_l1"}, ModelError, "not an ancestor"),
        ({"hold": {"a_dip": 0.1}}, InvalidParameterError, "'a_dip' is a mimic joint driven by 'a_pip'"),
        ({"hold": {"palm": 0.1}}, UnknownNameError, "'palm'"),
        ({"hold": {"a_pip": 2.0}}, InvalidParameterError, "outside its limits"),
        ({"ranges": {"a_pip": (0.0, 3.0)}}, InvalidParameterError, "outside its limits"),
    ],
)
def test_bad_chain_requests(arm_hand, kwargs, error, needle):
    """Unknown or non-ancestor bases, holds of mimic or unknown joints, and out-of-limit values are clear errors."""
    with pytest.raises(error, match=needle):
        arm_hand.make_chain("a", "a_tip", **kwargs)


def test_broken_mimic_tag_needs_a_hold_or_a_fix():
    """A mimic naming a missing joint loads; a chain through it must hold it, and the message says so."""
    text = ARM_HAND.replace('<mimic joint="b_pip"', '<mimic joint="b_q1"')
    hand = HandModel.from_urdf(text)
    assert "b_dip" in hand.broken
    with pytest.raises(ModelError, match=r"'b_dip'.*'b_q1'.*mimic=.*hold=") as info:
        hand.make_chain("b", "b_tip")
    assert info.value.fix == ("mimic", "hold") and info.value.source == "b_dip"
    chain = hand.make_chain("b", "b_tip", hold={"b_dip": 0.3})
    assert "b_dip" not in chain.joint_names
    hand.make_chain("a", "a_tip")  # other fingers are unaffected
