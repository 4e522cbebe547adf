"""Metrics of any hand model: closed forms of a hand-written three-finger hand, the paper hand, bad input, CLI."""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from hand_utils import evaluate_tips

from hand_design import HandDesignError, HandModel, generate_urdf
from hand_design.cli import build_parser, main
from hand_design.engines.reference import iter_kinematics
from hand_design.exceptions import GridError, InvalidParameterError, ModelError, UnknownNameError
from hand_design.grid import JointGrid
from hand_design.kinematics import ChainKinematics
from hand_design.metrics import evaluate_chain
from hand_design.pair_terms import pair_terms
from hand_design.params import CHAIN_NAMES, FINGER_NAMES
from hand_design.sampling import Sampling

FIXTURES = Path(__file__).parent / "fixtures"
THREE = (FIXTURES / "three_finger.urdf").read_text(encoding="utf-8")
CYLINDRICAL = (FIXTURES / "cylindrical.urdf").read_text(encoding="utf-8")
TIPS = ("f1_tip", "f2_tip", "f3_tip")
F2_RANGE = {"f2_j1": (-math.pi / 6, math.pi / 6)}
HALF = math.pi / 2
SIXTH = math.pi / 6


def evaluate(source, tips, **kw):
    """evaluate_hand on the URDF ``source`` (text, or a path)."""
    return evaluate_tips(HandModel.from_urdf(source), tips, **kw)


def chain_of(source, tip, **kw):
    """The model of URDF ``source`` and the chain from its root to ``tip``."""
    hand = HandModel.from_urdf(source)
    return hand, hand.make_chain(tip, tip, **kw)


def forward_all(hand, chain, grid):
    """Split-composition positions (N, 3) and Jacobians (N, 3, m) at every grid configuration, in C order."""
    return ChainKinematics(hand.model, chain, grid).forward(grid.unravel(np.arange(grid.size)))


# ------------------------------------------------------------------ closed forms of the fixture (see its comment)


def _u(t):
    t = np.asarray(t, dtype=float)
    return np.stack([np.cos(t), np.sin(t), np.zeros_like(t)], axis=-1)


def _ry(w, p):
    """Rotate points p (N, 3) about y by angles w (N,)."""
    c, s = np.cos(w), np.sin(w)
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    return np.stack([c * x + s * z, y, -s * x + c * z], axis=-1)


def f1_tip(a, b):
    return np.array([0.06, -0.08, 0.0]) + 0.06 * _u(a) + 0.04 * _u(a + b)


def f2_tip(w, c, d, e):
    hand = np.array([0.03, 0.02, 0.0]) + 0.05 * _u(c) + 0.03 * _u(c + d) + 0.02 * _u(c + d + e)
    return _ry(w, hand)


def f3_tip(w, g, h):
    k = 0.8 * h + 0.1  # mimic: f3_j3 = 0.8 f3_j2 + 0.1
    hand = np.array([0.03, -0.02, 0.0]) + 0.045 * _u(g) + 0.035 * _u(g + h) + 0.025 * _u(g + h + k)
    return _ry(w, hand)


def samples(lo, hi, step):
    n = round((hi - lo) / step) + 1
    return lo + np.arange(n) * step


def full_grid(*axes):
    """Every configuration (N, m) of the Cartesian product of the axes, C order."""
    return np.array(list(itertools.product(*axes)))


def voxel_set(points, size, eps=1e-9):
    """Python set of integer voxel coordinates floor(p / size + eps)."""
    return {tuple(int(x) for x in v) for v in np.floor(np.asarray(points) / size + eps)}


def report_voxels(report, tip):
    return {tuple(int(x) for x in v) for v in report.chains[tip].voxels.indices}


def fd_jacobian(f, q, h=1e-6):
    """Central-difference Jacobian (3, m) of f: (m,) -> (3,)."""
    cols = []
    for i in range(len(q)):
        dq = np.zeros(len(q))
        dq[i] = h
        cols.append((f(q + dq) - f(q - dq)) / (2 * h))
    return np.stack(cols, axis=1)


def _rel(a, b):
    return abs(a - b) / max(abs(a), abs(b), 1e-300)


# ------------------------------------------------------------------ three-finger hand


def test_planar_2r_workspace_equals_closed_form_voxelisation():
    """f1's voxels are those of 0.06 u(a) + 0.04 u(a + b) (plus its base) over the same 5 deg grid."""
    step, size = math.radians(5), 0.005
    r = evaluate(THREE, ["f1_tip"], step=step, voxel_size=size)
    q = full_grid(samples(0, HALF, step), samples(0, HALF, step))
    expected = voxel_set(f1_tip(q[:, 0], q[:, 1]), size)
    assert report_voxels(r, "f1_tip") == expected
    assert r.chains["f1_tip"].volume == pytest.approx(len(expected) * size**3, rel=1e-15)
    assert r.chains["f1_tip"].n_configurations == 19 * 19


def test_distal_sensitivity_is_distal_link_length():
    """The last joint's column has norm equal to the distal link length: 0.04 (f1) and 0.02 (f2)."""
    r = evaluate(THREE, ["f1_tip", "f2_tip"], step=math.radians(15), ranges=F2_RANGE)
    assert r.chains["f1_tip"].sensitivity == pytest.approx(0.04, rel=1e-12)
    assert r.chains["f2_tip"].sensitivity == pytest.approx(0.02, rel=1e-12)


def test_planar_2r_manipulability_is_closed_form():
    """A 3 x 2 Jacobian has rank 2: W is the mean of sqrt(det(J^T J)) = a1 a2 |sin b| over the grid.

    (It used to be 0, det(J J^T) of a 3 x 2 Jacobian; the measure is now the product of the r = rank singular values.)
    """
    step = math.radians(15)
    r = evaluate(THREE, ["f1_tip"], step=step)
    m = r.chains["f1_tip"]
    q = full_grid(samples(0, HALF, step), samples(0, HALF, step))
    expected = float(np.mean(0.06 * 0.04 * np.abs(np.sin(q[:, 1]))))
    assert expected > 1e-4
    assert m.rank == 2 and m.measure == "sqrt(det(J^T J))"
    assert m.n_configurations == len(q) == 49
    assert m.manipulability == pytest.approx(expected, rel=1e-12)


def test_spatial_chain_manipulability_equals_svd_of_finite_difference_jacobian():
    """W of wrist + 3R f2 is the mean product of singular values of the FD Jacobian of the closed form."""
    step = math.radians(15)
    r = evaluate(THREE, ["f2_tip"], step=step, ranges=F2_RANGE)
    q = full_grid(samples(-SIXTH, SIXTH, step), samples(-SIXTH, SIXTH, step), *[samples(0, HALF, step)] * 2)
    w = [np.linalg.svd(fd_jacobian(lambda x: f2_tip(*x), qq), compute_uv=False).prod() for qq in q]
    assert np.mean(w) > 1e-5
    assert _rel(r.chains["f2_tip"].manipulability, float(np.mean(w))) < 1e-7
    assert r.chains["f2_tip"].n_configurations == len(q) == 5 * 5 * 7 * 7


def test_mimic_finger_positions_and_jacobians_match_coupled_closed_form():
    """f3 samples (wrist, f3_j1, f3_j2); positions follow f3_j3 = 0.8 f3_j2 + 0.1, Jacobian its derivative."""
    hand, chain = chain_of(THREE, "f3_tip")
    assert chain.joint_names == ("wrist", "f3_j1", "f3_j2")
    assert tuple(p.name for p in chain.path) == ("wrist", "f3_j1", "f3_j2", "f3_j3")
    assert chain.mimic() == {"f3_j3": ("f3_j2", 0.8, 0.1)}
    step = math.radians(10)
    grid = JointGrid.for_chain(chain, step)
    pos, jac = forward_all(hand, chain, grid)
    q = full_grid(samples(-SIXTH, SIXTH, step), samples(-SIXTH, SIXTH, step), samples(0, HALF, step))
    np.testing.assert_allclose(pos, f3_tip(q[:, 0], q[:, 1], q[:, 2]), rtol=0, atol=1e-15)
    fd = np.stack([fd_jacobian(lambda x: f3_tip(*x), qq) for qq in q])
    np.testing.assert_allclose(jac, fd, rtol=0, atol=1e-9)


def test_mimic_finger_voxels_equal_closed_form_voxelisation():
    """f3's workspace voxels are those of the coupled closed form over the (wrist, f3_j1, f3_j2) grid."""
    step, size = math.radians(10), 0.005
    r = evaluate(THREE, ["f3_tip"], step=step, voxel_size=size)
    q = full_grid(samples(-SIXTH, SIXTH, step), samples(-SIXTH, SIXTH, step), samples(0, HALF, step))
    assert report_voxels(r, "f3_tip") == voxel_set(f3_tip(q[:, 0], q[:, 1], q[:, 2]), size)


def test_mimic_finger_sensitivity_closed_form():
    """d p / d f3_j2 = 0.035 u'(g + h) + 1.8 * 0.025 u'(g + 1.8 h + 0.1): its norm depends on h only."""
    step = math.radians(10)
    r = evaluate(THREE, ["f3_tip"], step=step)
    h = samples(0, HALF, step)
    l2, l3 = 0.035, 1.8 * 0.025
    expected = np.mean(np.sqrt(l2**2 + l3**2 + 2 * l2 * l3 * np.cos(0.8 * h + 0.1)))
    assert r.chains["f3_tip"].sensitivity == pytest.approx(float(expected), rel=1e-12)


def test_mimic_finger_matches_pinocchio_mimic_model_per_configuration():
    """Voxels, W and s of f3 equal a loop over Pinocchio's own mimic model (buildModelFromXML(mimic=True))."""
    step, size = math.radians(10), 0.01
    r = evaluate(THREE, ["f3_tip"], step=step, voxel_size=size)
    model = pin.buildModelFromXML(THREE, mimic=True)
    assert model.joints[model.getJointId("f3_j3")].shortname() == "JointModelMimic"
    data = model.createData()
    fid = model.getFrameId("f3_tip")
    joints = [model.joints[model.getJointId(n)] for n in ("wrist", "f3_j1", "f3_j2")]
    q = pin.neutral(model)
    pts, ws, ss = [], [], []
    for values in itertools.product(samples(-SIXTH, SIXTH, step), samples(-SIXTH, SIXTH, step), samples(0, HALF, step)):
        for jm, v in zip(joints, values):
            q[jm.idx_q] = v
        pin.framesForwardKinematics(model, data, q)
        j = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)[:3, [jm.idx_v for jm in joints]]
        pts.append(data.oMf[fid].translation.copy())
        ws.append(np.linalg.svd(j, compute_uv=False).prod())
        ss.append(np.linalg.norm(j[:, 2]))
    m = r.chains["f3_tip"]
    assert report_voxels(r, "f3_tip") == voxel_set(pts, size)
    assert _rel(m.manipulability, float(np.mean(ws))) < 1e-12
    assert _rel(m.sensitivity, float(np.mean(ss))) < 1e-12


@pytest.mark.parametrize("tip", TIPS)
@pytest.mark.parametrize("engine", ["compiled", "numpy"])
def test_engines_equal_reference_engine(tip, engine):
    """compiled and numpy give the reference's voxel sets and W, s within 1e-12 on each fixture chain."""
    kw = dict(step=math.radians(15), voxel_size=0.01, ranges=F2_RANGE)
    b = evaluate(THREE, [tip], engine=engine, **kw).chains[tip]
    r = evaluate(THREE, [tip], engine="reference", **kw).chains[tip]
    assert b.voxels == r.voxels
    assert b.n_configurations == r.n_configurations
    assert b.rank == r.rank and b.measure == r.measure
    # f1's W is no longer 0 (rank-2 measure), so W is compared relatively on every chain
    assert b.manipulability > 0 and _rel(b.manipulability, r.manipulability) < 1e-12
    assert _rel(b.sensitivity, r.sensitivity) < 1e-12


def test_shared_wrist_belongs_to_each_chain_through_it():
    """f2 and f3 both sample the wrist, each on its own grid; f1 does not."""
    r = evaluate(THREE, TIPS, step=math.radians(15), ranges=F2_RANGE)
    assert {t: c.joint_names for t, c in r.definitions.items()} == {
        "f1_tip": ("f1_j1", "f1_j2"),
        "f2_tip": ("wrist", "f2_j1", "f2_j2", "f2_j3"),
        "f3_tip": ("wrist", "f3_j1", "f3_j2"),
    }
    assert r.samples == {"f1_tip": (7, 7), "f2_tip": (5, 5, 7, 7), "f3_tip": (5, 5, 7)}
    assert {t: m.n_configurations for t, m in r.chains.items()} == {"f1_tip": 49, "f2_tip": 1225, "f3_tip": 175}
    assert r.definitions["f3_tip"].mimic() == {"f3_j3": ("f3_j2", 0.8, 0.1)}
    assert {t: c.mimic() for t, c in r.definitions.items() if t != "f3_tip"} == {"f1_tip": {}, "f2_tip": {}}
    f2 = r.definitions["f2_tip"]
    assert (f2.lower[1], f2.upper[1]) == F2_RANGE["f2_j1"]


def test_overlaps_equal_python_set_intersections():
    """Overlap with the thumb f1 is |V_f1 ∩ V_tip| voxel^3, from sets of closed-form voxels; none for f1."""
    step, size = math.radians(10), 0.01
    r = evaluate(THREE, TIPS[1:], thumb="f1_tip", step=step, voxel_size=size, ranges=F2_RANGE)
    a, h = samples(0, HALF, step), samples(-SIXTH, SIXTH, step)
    q1, q2, q3 = full_grid(a, a), full_grid(h, h, a, a), full_grid(h, h, a)
    v1 = voxel_set(f1_tip(q1[:, 0], q1[:, 1]), size)
    v2 = voxel_set(f2_tip(*q2.T), size)
    v3 = voxel_set(f3_tip(*q3.T), size)
    assert len(v1 & v2) > 0 and len(v1 & v3) > 0
    assert r.overlaps == {"f2_tip": len(v1 & v2) * size**3, "f3_tip": len(v1 & v3) * size**3}
    d = r.as_dict()
    assert "overlap" not in d["tips"]["f1_tip"]
    assert d["tips"]["f3_tip"]["overlap"] == r.overlaps["f3_tip"]


def test_no_thumb_means_no_overlaps():
    """Without a thumb the report has no overlaps."""
    r = evaluate(THREE, ["f1_tip", "f3_tip"], step=math.radians(15))
    assert r.thumb is None and r.overlaps == {}
    assert all("overlap" not in e for e in r.as_dict()["tips"].values())


def test_thumb_not_among_tips_is_evaluated_too():
    """A thumb frame missing from tips is added as one more chain."""
    r = evaluate(THREE, ["f3_tip"], thumb="f1_tip", step=math.radians(15))
    assert list(r.chains) == ["f3_tip", "f1_tip"]
    assert list(r.overlaps) == ["f3_tip"]


def test_mimic_of_mimic_and_continuous_mimic_resolve_through_the_chain():
    """j3 mimics j2 (continuous), which mimics j1: q2 = 2 q1 + 0.2, q3 = 3 q2 + 0.5 = 6 q1 + 1.1.

    Pinocchio 4.1 refuses both mimic kinds; the URDF tags are resolved here.
    """
    urdf = """<robot name="chain">
      <link name="base"/>
      <joint name="j1" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/>
        <limit lower="0" upper="0.5" effort="1" velocity="1"/></joint>
      <link name="a"/>
      <joint name="j2" type="continuous"><parent link="a"/><child link="b"/><origin xyz="0.1 0 0"/>
        <axis xyz="0 0 1"/><mimic joint="j1" multiplier="2" offset="0.2"/></joint>
      <link name="b"/>
      <joint name="j3" type="revolute"><parent link="b"/><child link="c"/><origin xyz="0.05 0 0"/>
        <axis xyz="0 0 1"/><limit lower="-9" upper="9" effort="1" velocity="1"/>
        <mimic joint="j2" multiplier="3" offset="0.5"/></joint>
      <link name="c"/>
      <joint name="t" type="fixed"><parent link="c"/><child link="tip"/><origin xyz="0.02 0 0"/></joint>
      <link name="tip"/>
    </robot>"""
    with pytest.raises(ValueError):
        pin.buildModelFromXML(urdf, mimic=True)
    hand, chain = chain_of(urdf, "tip")
    assert not hand.couplings["j3"].native  # the couplings are applied by the package, not by Pinocchio
    assert chain.joint_names == ("j1",)
    assert chain.mimic() == {"j2": ("j1", 2.0, 0.2), "j3": ("j1", 6.0, 1.1)}
    grid = JointGrid.for_chain(chain, 0.05)
    pos, jac = forward_all(hand, chain, grid)
    t = grid.values[0]
    expected = 0.1 * _u(t) + 0.05 * _u(3 * t + 0.2) + 0.02 * _u(9 * t + 1.3)
    np.testing.assert_allclose(pos, expected, rtol=0, atol=1e-15)
    d_expected = 0.1 * _u(t + HALF) + 3 * 0.05 * _u(3 * t + 0.2 + HALF) + 9 * 0.02 * _u(9 * t + 1.3 + HALF)
    np.testing.assert_allclose(jac[:, :, 0], d_expected, rtol=0, atol=1e-15)
    r = evaluate(urdf, ["tip"], step=0.05)
    assert r.chains["tip"].sensitivity == pytest.approx(float(np.linalg.norm(d_expected, axis=1).mean()), rel=1e-12)


def test_prismatic_chain_closed_form():
    """PRP chain: W = mean(0.05 + d), the last (prismatic) column is its unit axis, voxels of the closed form."""
    step, lin, size = math.radians(30), 0.005, 0.01
    r = evaluate(CYLINDRICAL, ["tip"], step=step, linear_step=lin, voxel_size=size)
    m = r.chains["tip"]
    hs, a, d = samples(0, 0.04, lin), samples(-HALF, HALF, step), samples(0, 0.03, lin)
    q = full_grid(hs, a, d)
    pts = np.stack([(0.05 + q[:, 2]) * np.cos(q[:, 1]), (0.05 + q[:, 2]) * np.sin(q[:, 1]), q[:, 0]], axis=1)
    assert r.definitions["tip"].kinds == ("prismatic", "revolute", "prismatic")
    assert m.n_configurations == len(q) == 9 * 7 * 7
    assert m.manipulability == pytest.approx(float(np.mean(0.05 + q[:, 2])), rel=1e-12)
    assert m.sensitivity == pytest.approx(1.0, rel=1e-12)
    assert report_voxels(r, "tip") == voxel_set(pts, size)
    hand, chain = chain_of(CYLINDRICAL, "tip")
    grid = JointGrid.for_chain(chain, step, linear_step=lin)
    _, jac = forward_all(hand, chain, grid)
    axis = np.stack([np.cos(q[:, 1]), np.sin(q[:, 1]), np.zeros(len(q))], axis=1)
    np.testing.assert_allclose(jac[:, :, 2], axis, rtol=0, atol=1e-15)
    np.testing.assert_allclose(jac[:, :, 0], np.broadcast_to([0, 0, 1.0], (len(q), 3)), rtol=0, atol=0)


def test_fit_step_samples_evenly_below_the_step():
    """7 deg divides no fixture range; fit_step samples 60 deg in 9 steps (6.67 deg) and 90 deg in 13."""
    with pytest.raises(GridError, match=r"7 deg does not divide the range of wrist.*fit_step=True"):
        evaluate(THREE, ["f3_tip"], step=math.radians(7))
    r = evaluate(THREE, ["f3_tip"], step=math.radians(7), fit_step=True)
    assert r.samples["f3_tip"] == (10, 10, 14)
    grid = JointGrid.for_chain(chain_of(THREE, "f3_tip")[1], math.radians(7), fit_step=True)
    assert grid.values[0][0] == -SIXTH and grid.values[0][-1] == SIXTH
    np.testing.assert_allclose(np.diff(grid.values[2]), HALF / 13, rtol=1e-12)


# ------------------------------------------------------------------ paper hand


def test_paper_hand_matches_native_pipeline_exactly():
    """The generated hand through its URDF and evaluate_hand: native voxel sets and overlaps, W and s within 1e-12.

    The native pipeline holds the thumb's non-flexion joints for s; the distal
    column norm is the constant distal length, so both means equal it.
    """
    step = math.radians(15)
    tips = [f"{c}_tip" for c in FINGER_NAMES]
    # the default voxel is now relative to the reach; the native pipeline's 0.05 is given explicitly
    r = evaluate(generate_urdf(), tips, thumb="thumb_tip", step=step, voxel_size=0.05)
    hand = HandModel.from_parameters()
    settings = Sampling.paper(thumb_step=step, finger_step=step)
    native = {c: evaluate_chain(hand, c, settings) for c in CHAIN_NAMES}
    terms = pair_terms(native["thumb"], {f: native[f] for f in FINGER_NAMES})
    for c in CHAIN_NAMES:
        mine, ref = r.chains[f"{c}_tip"], native[c]
        assert r.definitions[f"{c}_tip"].joint_names == hand.chain(c).joint_names
        assert mine.rank == ref.rank == 3
        assert mine.voxels == ref.voxels, c
        assert mine.n_configurations == ref.n_configurations
        assert _rel(mine.manipulability, ref.manipulability) < 1e-12, c
        assert _rel(mine.sensitivity, ref.sensitivity) < 1e-12, c
        assert mine.sensitivity == pytest.approx(0.17 if c == "thumb" else 0.15, rel=1e-12)
    assert r.overlaps == {f"{f}_tip": terms.overlaps[f] for f in FINGER_NAMES}


# ------------------------------------------------------------------ bad input


def test_unknown_tip_and_thumb_frames():
    """Unknown tip or thumb frames raise UnknownNameError naming them."""
    with pytest.raises(UnknownNameError, match=r"frame 'f9_tip' is not one of"):
        evaluate(THREE, ["f1_tip", "f9_tip"], step=math.radians(15))
    with pytest.raises(UnknownNameError, match=r"frame 'thumb_tip' is not one of"):
        evaluate(THREE, ["f1_tip"], thumb="thumb_tip", step=math.radians(15))


def test_tip_without_actuated_joint():
    """A frame fixed to the root has no chain: ModelError (a ModelError)."""
    with pytest.raises(ModelError, match=r"'palm_marker' has no actuated joint") as info:
        evaluate(THREE, ["palm_marker"], step=math.radians(15))
    assert isinstance(info.value, ModelError)


@pytest.mark.parametrize(
    ("text", "error", "needle"),
    [
        ("<robot name='x'><link name='a'></robot>", ModelError, "not well-formed XML"),
        ("this is not a URDF", ModelError, "not well-formed XML"),
        ("<html><body/></html>", ModelError, "<html>, not <robot>"),
        (
            "<robot name='x'><link name='a'/><link name='b'/><joint name='j' type='hinge'>"
            "<parent link='a'/><child link='b'/></joint></robot>",
            ModelError,
            "the URDF is invalid: joint 'j' has type 'hinge'",
        ),
        (
            "<robot name='x'><link name='a'/><link name='b'/><joint name='j' type='revolute'>"
            "<parent link='a'/><child link='b'/><axis xyz='0 0 1'/></joint></robot>",
            ModelError,
            r"the URDF is invalid: .*<limit>",
        ),
        (
            "<robot name='x'><link name='a'/><joint name='j' type='fixed'>"
            "<parent link='a'/><child link='zz'/></joint></robot>",
            ModelError,
            r"Pinocchio cannot build the URDF: .*child link \[zz\] of joint \[j\] not found",
        ),
    ],
    ids=["unclosed", "not-xml", "not-robot", "bad-joint-type", "revolute-without-limits", "unknown-child-link"],
)
def test_malformed_urdf(text, error, needle, capfd):
    """Text that is not XML, not a robot, or refused by the URDF checks or Pinocchio: one-line ModelError.

    urdfdom's console errors are folded into the message, not left on stderr.
    """
    with pytest.raises(error, match=needle) as info:
        evaluate(text, ["b"], step=math.radians(15))
    assert isinstance(info.value, ModelError)
    assert "\n" not in str(info.value)
    assert capfd.readouterr().err == ""


def test_continuous_joint_needs_a_range():
    """f2_j1 is continuous: without a range, InvalidParameterError says how to give one."""
    with pytest.raises(InvalidParameterError, match=r"'f2_j1' has no finite limits.*ranges=") as info:
        evaluate(THREE, TIPS, step=math.radians(15))
    assert info.value.value == ("f2_j1",) and info.value.fix == ("ranges",)
    r = evaluate(THREE, ["f1_tip", "f3_tip"], step=math.radians(15))  # chains without it need none
    assert set(r.chains) == {"f1_tip", "f3_tip"}


def test_range_for_unknown_joint_lists_valid_joints():
    """A range for a joint not in the model (or a merged fixed joint) raises UnknownNameError with the choices."""
    for name in ("f9_j1", "f1_tip_joint"):
        with pytest.raises(UnknownNameError, match=rf"sampled joint '{name}' is not one of") as info:
            evaluate(THREE, ["f1_tip"], step=math.radians(15), ranges={name: (0.0, 1.0)})
        assert set(info.value.valid) == {"f1_j1", "f1_j2", "wrist", "f2_j1", "f2_j2", "f2_j3", "f3_j1", "f3_j2"}


def test_range_for_mimic_joint_names_its_master():
    """A mimic joint is not sampled: a range for it raises InvalidParameterError naming f3_j2."""
    with pytest.raises(InvalidParameterError, match=r"'f3_j3' is a mimic joint driven by 'f3_j2'"):
        evaluate(THREE, ["f3_tip"], step=math.radians(15), ranges={"f3_j3": (0.0, 1.0)})


@pytest.mark.parametrize("bad", [(0.5, -0.5), (float("nan"), 0.5), (0.0, float("inf"))])
def test_reversed_or_non_finite_range(bad):
    """lo > hi, NaN or infinite ends raise InvalidParameterError."""
    with pytest.raises(InvalidParameterError, match=r"joint f2_j1 range .* is invalid"):
        evaluate(THREE, ["f2_tip"], step=math.radians(15), ranges={"f2_j1": bad})


def test_range_that_is_not_a_pair():
    """A range must be two numbers."""
    with pytest.raises(InvalidParameterError, match=r"must be a pair"):
        evaluate(THREE, ["f2_tip"], step=math.radians(15), ranges={"f2_j1": (0.1,)})


@pytest.mark.parametrize(
    ("mimic", "needle", "at_load"),
    [
        ('<mimic joint="nope"/>', "mimics 'nope', which is not a joint", False),
        ('<mimic joint="fix"/>', "mimics 'fix', a fixed joint", False),
        ('<mimic joint="j1" multiplier="two"/>', "multiplier 'two' is not a number", True),
    ],
)
def test_bad_mimic_tags(mimic, needle, at_load):
    """Unknown or fixed masters and bad numbers raise ModelError.

    A bad number fails at load; a tag naming a missing or fixed master is now tolerated at
    load (``hand.broken``) and fails only for a chain through the joint that does not hold it.
    """
    urdf = f"""<robot name="m"><link name="a"/><link name="b"/><link name="c"/><link name="d"/>
      <joint name="j1" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
        <limit lower="0" upper="1" effort="1" velocity="1"/></joint>
      <joint name="j2" type="revolute"><parent link="b"/><child link="c"/><axis xyz="0 0 1"/>
        <limit lower="0" upper="1" effort="1" velocity="1"/>{mimic}</joint>
      <joint name="fix" type="fixed"><parent link="c"/><child link="d"/></joint></robot>"""
    with pytest.raises(ModelError, match=needle):
        evaluate(urdf, ["d"], step=0.25)
    if at_load:
        with pytest.raises(ModelError, match=needle):
            HandModel.from_urdf(urdf)
        return
    hand = HandModel.from_urdf(urdf)
    assert list(hand.broken) == ["j2"] and needle in hand.broken["j2"]
    assert hand.couplings == {} and hand.sampled_joints() == ("j1", "j2")
    with pytest.raises(ModelError, match=rf"mimic joint 'j2': it {needle}.*hold the joint \(hold=\{{'j2'"):
        hand.make_chain("d", "d")
    chain = hand.make_chain("d", "d", hold={"j2": 0.5})  # held, the joint needs no master
    assert chain.joint_names == ("j1",) and chain.held == (("j2", 0.5),)


BROKEN_LAST = """<robot name="m"><link name="a"/><link name="b"/><link name="c"/><link name="d"/>
  <joint name="j1" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
    <limit lower="0" upper="1" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="b"/><child link="c"/><origin xyz="0.1 0 0"/><axis xyz="0 0 1"/>
    <limit lower="0" upper="1" effort="1" velocity="1"/><mimic joint="nope"/></joint>
  <joint name="t" type="fixed"><parent link="c"/><child link="d"/><origin xyz="0.05 0 0"/></joint></robot>"""


@pytest.mark.parametrize("engine", ["compiled", "numpy", "reference"])
def test_held_broken_mimic_joint_is_evaluated(engine):
    """Holding a joint whose mimic tag is broken evaluates its chain: p = 0.1 u(a) + 0.05 u(a + 0.5).

    The chain samples j1 alone (rank 1): W = s = |dp/da| = |0.1 + 0.05 e^(0.5 i)| at every a; voxels of the closed form.
    """
    step, size, held = 0.25, 0.01, 0.5
    r = evaluate(BROKEN_LAST, ["d"], step=step, hold={"j2": held}, voxel_size=size, engine=engine)
    m = r.chains["d"]
    a = samples(0, 1, step)
    expected = math.sqrt(0.1**2 + 0.05**2 + 2 * 0.1 * 0.05 * math.cos(held))
    assert r.definitions["d"].joint_names == ("j1",) and r.samples == {"d": (5,)}
    assert m.rank == 1 and m.measure == "sqrt(det(J^T J))"
    assert m.manipulability == pytest.approx(expected, rel=1e-12)
    assert m.sensitivity == pytest.approx(expected, rel=1e-12)
    assert report_voxels(r, "d") == voxel_set(0.1 * _u(a) + 0.05 * _u(a + held), size)


def test_mimic_cycle():
    """Joints mimicking each other raise ModelError naming the cycle."""
    urdf = """<robot name="m"><link name="a"/><link name="b"/><link name="c"/>
      <joint name="j1" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
        <limit lower="0" upper="1" effort="1" velocity="1"/><mimic joint="j2"/></joint>
      <joint name="j2" type="revolute"><parent link="b"/><child link="c"/><axis xyz="0 0 1"/>
        <limit lower="0" upper="1" effort="1" velocity="1"/><mimic joint="j1"/></joint></robot>"""
    with pytest.raises(ModelError, match=r"cycle \(j1 -> j2 -> j1\)"):
        evaluate(urdf, ["c"], step=0.25)


def test_prismatic_joint_needs_a_linear_step():
    """A chain with prismatic joints needs linear_step."""
    with pytest.raises(InvalidParameterError, match=r"'lift' needs a linear step"):
        evaluate(CYLINDRICAL, ["tip"], step=math.radians(30))


def test_bad_step_voxel_engine_and_tips():
    """Steps, voxel sizes, engines and an empty tip list are checked; every error is a HandDesignError."""
    cases = [
        (dict(step=0.0), GridError),
        (dict(step=float("nan")), GridError),
        # voxel and engine are now checked after the grids: a step dividing f1's 90 deg ranges isolates them
        (dict(step=math.radians(15), voxel_size=-1.0), GridError),
        (dict(step=math.radians(15), engine="fast"), UnknownNameError),
        (dict(step=0.1, linear_step=0.0), GridError),
    ]
    for kw, error in cases:
        with pytest.raises(error) as info:
            evaluate(THREE, ["f1_tip"], **kw)
        assert isinstance(info.value, HandDesignError)
    with pytest.raises(InvalidParameterError, match="at least one finger"):
        evaluate(THREE, [], step=0.1)


def test_urdf_path_that_cannot_be_read(tmp_path):
    """A path argument is read as a file; a missing one raises ModelError."""
    with pytest.raises(ModelError, match=r"cannot read model file .*missing.urdf"):
        evaluate(tmp_path / "missing.urdf", ["f1_tip"], step=0.1)
    with pytest.raises(ModelError, match=r"cannot read model file .*missing.urdf"):
        HandModel.load(tmp_path / "missing.urdf")
    r = evaluate(FIXTURES / "three_finger.urdf", ["f1_tip"], step=math.radians(15))
    assert r.chains["f1_tip"].n_configurations == 49
    loaded = evaluate_tips(HandModel.load(FIXTURES / "three_finger.urdf"), ["f1_tip"], step=math.radians(15))
    assert loaded.chains["f1_tip"].voxels == r.chains["f1_tip"].voxels


# ------------------------------------------------------------------ command line


def _run(argv):
    """Run a command's handler directly, so that its HandDesignError propagates."""
    args = build_parser().parse_args(argv)
    return args.func(args)


def _fails(argv, capsys, needle):
    """main() exits 2 with one stderr line naming ``needle``, and prints nothing on stdout."""
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.startswith("hand-design: error: ") and captured.err.count("\n") == 1
    assert needle in captured.err


THREE_FILE = str(FIXTURES / "three_finger.urdf")


def test_cli_json_structure_and_degree_ranges(capsys):
    """--json prints the report; --range is in degrees; --step 15 and --voxel are applied."""
    argv = ["evaluate-urdf", THREE_FILE, "--tip", "f2_tip", "--tip", "f3_tip"]
    argv += ["--thumb", "f1_tip", "--step", "15", "--voxel", "0.01", "--range", "f2_j1", "-30", "30", "--json"]
    assert main(argv) == 0
    captured = capsys.readouterr()
    out = json.loads(captured.out)
    # the report now also gives the base, the voxel and length sources, L and the warnings
    assert set(out) == {
        "thumb", "base", "joint_step_deg", "linear_step", "voxel_size", "voxel_size_source",
        "characteristic_length", "characteristic_length_source", "engine", "warnings", "tips",
        "orientation_bins", "opposition_deg", "terms", "couplings", "collisions",
    }  # fmt: skip
    # the fixture's <mimic joint="f3_j2" multiplier="0.8" offset="0.1"/> on f3_j3
    assert out["couplings"] == {"f3_j3": {"joint": "f3_j2", "multiplier": 0.8, "offset": 0.1, "source": "<mimic>"}}
    # with a thumb, the hand's terms: z1 = W_T/2 + mean W_F/2, z2o = mean overlap (hand_design.terms)
    tips = out["tips"]
    w = {t: tips[t]["manipulability"] for t in tips}
    assert out["terms"]["z1"] == pytest.approx(0.5 * w["f1_tip"] + 0.25 * (w["f2_tip"] + w["f3_tip"]), rel=1e-12)
    assert out["terms"]["z2o"] == pytest.approx(0.5 * (tips["f2_tip"]["overlap"] + tips["f3_tip"]["overlap"]))
    assert out["terms"]["finger_terms"] == "mean"
    assert out["thumb"] == "f1_tip" and out["joint_step_deg"] == 15.0 and out["voxel_size"] == 0.01
    # no engine named: a grid this small (under NUMPY_BELOW configurations) runs on numpy
    assert out["voxel_size_source"] == "given" and out["base"] == "universe" and out["engine"] == "numpy"
    assert captured.err.splitlines() == [f"warning: {w}" for w in out["warnings"]]
    assert list(out["tips"]) == [*TIPS[1:], TIPS[0]]  # the fingers, then the thumb
    # per tip, now also held joints, rank, measure, reach and normalised metrics
    keys = {"joints", "joint_types", "ranges", "samples", "steps", "mimic", "configurations", "manipulability"}
    keys |= {"voxels", "volume", "sensitivity"}
    keys |= {"held", "rank", "workspace_dimension", "manipulability_measure", "reach", "normalised"}
    assert set(out["tips"]["f1_tip"]) == keys
    assert set(out["tips"]["f2_tip"]) == keys | {"overlap"}
    f2 = out["tips"]["f2_tip"]
    assert f2["joints"] == ["wrist", "f2_j1", "f2_j2", "f2_j3"]
    assert f2["joint_types"][1] == "continuous"
    assert f2["ranges"][1] == [-30.0, 30.0]
    assert f2["configurations"] == 5 * 5 * 7 * 7
    assert out["tips"]["f3_tip"]["mimic"] == {"f3_j3": {"joint": "f3_j2", "multiplier": 0.8, "offset": 0.1}}
    assert [out["tips"][t]["rank"] for t in TIPS] == [2, 3, 3]
    assert out["tips"]["f1_tip"]["workspace_dimension"] == "surface"
    hand_reach = math.hypot(0.03, 0.02)  # palm -> finger base along the wrist
    reach = {"f1_tip": 0.1 + 0.06 + 0.04, "f2_tip": hand_reach + 0.1, "f3_tip": hand_reach + 0.105}
    for tip in TIPS:
        assert out["tips"][tip]["reach"] == pytest.approx(reach[tip], rel=1e-12)
    api = evaluate(THREE, TIPS[1:], thumb="f1_tip", step=math.radians(15), voxel_size=0.01, ranges=F2_RANGE)
    for tip in TIPS:
        assert out["tips"][tip]["voxels"] == api.chains[tip].voxels.count
        assert out["tips"][tip]["manipulability"] == pytest.approx(api.chains[tip].manipulability, rel=1e-12)
        assert out["tips"][tip]["sensitivity"] == pytest.approx(api.chains[tip].sensitivity, rel=1e-12)
    assert f2["overlap"] == api.overlaps["f2_tip"]


def test_cli_table(capsys):
    """Without --json a table with one row per tip and each tip's joints is printed."""
    assert main(["evaluate-urdf", THREE_FILE, "--tip", "f3_tip", "--thumb", "f1_tip"]) == 0
    out = capsys.readouterr().out
    # the default voxel is now the largest reach (f1: 0.1 + 0.06 + 0.04) / 40, and L the mean
    # distance of the tips at mid-range (closed forms at f1 (45, 45) deg, f3 (0, 0, 45) deg)
    length = float(np.mean([np.linalg.norm(f1_tip(HALF / 2, HALF / 2)), np.linalg.norm(f3_tip(0.0, 0.0, HALF / 2))]))
    assert out.startswith(
        f"joint step 10 deg, voxel size 0.005 (largest reach 0.2 / 40), L = {length:.6g} "
        "(mean base-to-tip distance at mid-range), engine numpy, thumb f1_tip\n"  # a small grid: numpy
    )
    # each tip's line now also names its manipulability measure
    assert "f3_tip (sqrt(det(J J^T))): wrist [-30, 30] deg x7, f3_j1 [-30, 30] deg x7, f3_j2 [0, 90] deg x10" in out
    assert "f1_tip (sqrt(det(J^T J))): f1_j1 [0, 90] deg x10, f1_j2 [0, 90] deg x10\n" in out
    assert "f3_j3 = 0.8 * f3_j2 + 0.1" in out
    rows = [ln.split() for ln in out.splitlines()[2:4]]
    assert [r[0] for r in rows] == ["f3_tip", "f1_tip"]
    assert rows[0][1:4] == ["3", "3", "490"]  # joints, rank (new column), configurations
    assert rows[1][1:4] == ["2", "2", "100"]


def test_cli_prismatic_range_is_in_urdf_units(capsys):
    """--range of a prismatic joint is not converted from degrees."""
    argv = ["evaluate-urdf", str(FIXTURES / "cylindrical.urdf"), "--tip", "tip", "--step", "30"]
    argv += ["--linear-step", "0.01", "--range", "reach", "0", "0.02", "--range", "turn", "-90", "0", "--json"]
    assert main(argv) == 0
    tip = json.loads(capsys.readouterr().out)["tips"]["tip"]
    assert tip["ranges"] == [[0.0, 0.04], [-90.0, 0.0], [0.0, 0.02]]
    assert tip["samples"] == [5, 4, 3]


@pytest.mark.parametrize(
    ("extra", "error", "needle"),
    [
        ([], InvalidParameterError, "ranges="),
        (["--step", "ten"], InvalidParameterError, "--step 'ten' is not a number"),
        (["--step", "-5"], GridError, "must be a finite number > 0"),
        (["--range", "f2_j1", "30", "-30"], InvalidParameterError, "is invalid"),
        (["--range", "f2_j1", "-30", "x"], InvalidParameterError, "not a number"),
        (["--range", "nope", "0", "10"], UnknownNameError, "sampled joint 'nope' is not one of"),
        (["--range", "f2_j1", "0", "10", "--range", "f2_j1", "0", "20"], InvalidParameterError, "twice"),
    ],
)
def test_cli_bad_input_raises_hand_design_errors(extra, error, needle, capsys):
    """Bad CLI input raises a HandDesignError subclass, which main() prints as one line, exit 2."""
    argv = ["evaluate-urdf", THREE_FILE, "--tip", "f2_tip", *extra]
    with pytest.raises(error, match=needle) as info:
        _run(argv)
    assert isinstance(info.value, HandDesignError)
    _fails(argv, capsys, needle)


def test_cli_missing_file(tmp_path, capsys):
    """A URDF file that does not exist raises ModelError."""
    argv = ["evaluate-urdf", str(tmp_path / "none.urdf"), "--tip", "f1_tip"]
    with pytest.raises(ModelError, match="No such file"):
        _run(argv)
    _fails(argv, capsys, "No such file")


def test_reference_engine_equals_compiled_engine_on_a_continuous_joint():
    """With a range, the reference engine sets f2_j1 as (cos, sin) and agrees with the compiled engine.

    (It used to refuse continuous joints.) Per configuration both equal the closed form of f2.
    """
    step = math.radians(30)
    hand, chain = chain_of(THREE, "f2_tip", ranges=F2_RANGE)
    assert chain.kinds == ("revolute", "continuous", "revolute", "revolute")
    grid = JointGrid.for_chain(chain, step)
    blocks = list(iter_kinematics(hand.model, chain, grid))
    ref_pos = np.concatenate([b[0] for b in blocks])
    ref_jac = np.concatenate([b[1] for b in blocks])
    pos, jac = forward_all(hand, chain, grid)
    q = full_grid(samples(-SIXTH, SIXTH, step), samples(-SIXTH, SIXTH, step), *[samples(0, HALF, step)] * 2)
    assert len(q) == grid.size == 3 * 3 * 4 * 4
    np.testing.assert_allclose(ref_pos, f2_tip(*q.T), rtol=0, atol=1e-15)
    np.testing.assert_allclose(ref_pos, pos, rtol=0, atol=1e-15)
    np.testing.assert_allclose(ref_jac, jac, rtol=0, atol=1e-15)
    settings = Sampling.paper(voxel_size=0.01)
    reference = evaluate_chain(hand, chain, Sampling.paper(voxel_size=0.01, engine="reference"), grid=grid, step=step)
    compiled = evaluate_chain(hand, chain, settings, grid=grid, step=step)
    assert reference.voxels == compiled.voxels
    assert reference.rank == compiled.rank == 3
    assert _rel(reference.manipulability, compiled.manipulability) < 1e-12
    assert _rel(reference.sensitivity, compiled.sensitivity) < 1e-12
    assert compiled.sensitivity == pytest.approx(0.02, rel=1e-12)
