"""Split-composition kinematics against Pinocchio configuration by configuration, and textbook closed forms."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pinocchio as pin
import pytest

from hand_design import HandModel, HandParameters
from hand_design.grid import JointGrid
from hand_design.kinematics import ChainKinematics, manipulability
from hand_design.params import CHAIN_NAMES

DESIGNS = [
    HandParameters(),
    HandParameters(thumb=(0.31, 0.10, 0.10), finger=(0.12, 0.21, 0.12)),
]


@pytest.fixture(scope="module", params=range(len(DESIGNS)), ids=["reference", "unequal"])
def hand(request):
    return HandModel.from_parameters(DESIGNS[request.param])


@pytest.mark.parametrize("chain", CHAIN_NAMES)
def test_forward_matches_pinocchio_at_random_grid_configurations(hand, chain):
    """Positions and LOCAL_WORLD_ALIGNED Jacobians equal Pinocchio's to 1e-12 at 1200 grid points."""
    c = hand.chain(chain)
    grid = JointGrid.for_chain(c, math.radians(5 if chain == "thumb" else 3))
    kin = ChainKinematics(hand.model, c, grid)
    rng = np.random.default_rng(42)
    idx = np.stack([rng.integers(0, n, 1200) for n in grid.shape], axis=1)
    pos, jac = kin.forward(idx)
    data = hand.model.createData()
    qs = np.stack([v[idx[:, j]] for j, v in enumerate(grid.values)], axis=1)
    q = pin.neutral(hand.model)
    for b in range(len(idx)):
        q[list(c.idx_q)] = qs[b]
        pin.framesForwardKinematics(hand.model, data, q)
        j6 = pin.computeFrameJacobian(hand.model, data, q, c.tip_frame_id, pin.LOCAL_WORLD_ALIGNED)
        assert np.abs(data.oMf[c.tip_frame_id].translation - pos[b]).max() < 1e-12
        assert np.abs(j6[:3, list(c.idx_v)] - jac[b]).max() < 1e-12


@pytest.mark.parametrize("inner_limit", [1, 40, 2**16])
@pytest.mark.parametrize("chain", ["thumb", "ring"])
def test_streamed_positions_and_jacobians_match_forward(hand, chain, inner_limit):
    """Whatever the inner/outer split and chunking, the streamed grid equals forward() on the full grid."""
    c = hand.chain(chain)
    grid = JointGrid.for_chain(c, math.radians(15))
    kin = ChainKinematics(hand.model, c, grid, inner_limit=inner_limit, chunk_points=333)
    pos, jac = kin.forward(grid.unravel(np.arange(grid.size)))
    streamed = np.concatenate(list(kin.iter_positions()))
    assert streamed.shape == pos.shape
    key = lambda p: np.lexsort(np.round(p, 9).T)  # noqa: E731
    np.testing.assert_allclose(streamed[key(streamed)], pos[key(pos)], atol=1e-12)
    cols = np.concatenate(list(kin.iter_jacobian_columns()))
    w_stream = np.sort(manipulability(cols))
    w_full = np.sort(manipulability(np.transpose(jac, (0, 2, 1))))
    np.testing.assert_allclose(w_stream, w_full, rtol=0, atol=1e-14)
    lo, hi = kin.position_bounds()
    assert np.all(pos >= lo - 1e-12) and np.all(pos <= hi + 1e-12)


def test_scale_and_shift_of_streamed_positions(hand):
    """iter_positions(scale, shift) yields scale * p + shift."""
    c = hand.chain("index")
    grid = JointGrid.for_chain(c, math.radians(30))
    kin = ChainKinematics(hand.model, c, grid)
    plain = np.concatenate(list(kin.iter_positions()))
    shift = np.array([1.0, -2.0, 3.0])
    scaled = np.concatenate(list(kin.iter_positions(scale=20.0, shift=shift)))
    np.testing.assert_allclose(scaled, 20.0 * plain + shift, atol=1e-12)


ELBOW_URDF = """<?xml version="1.0"?>
<robot name="elbow">
  <link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.3" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.1" upper="3.1" effort="1" velocity="1"/></joint>
  <link name="l1"/>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.1" upper="3.1" effort="1" velocity="1"/></joint>
  <link name="l2"/>
  <joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/>
    <origin xyz="{a2} 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.1" upper="3.1" effort="1" velocity="1"/></joint>
  <link name="l3"/>
  <joint name="tip_joint" type="fixed"><parent link="l3"/><child link="tip"/>
    <origin xyz="{a3} 0 0" rpy="0 0 0"/></joint>
  <link name="tip"/>
</robot>
"""


def test_anthropomorphic_arm_manipulability_closed_form():
    """The 3R elbow arm has sqrt(det(J J^T)) = a2 a3 |sin q3 (a2 cos q2 + a3 cos(q2 + q3))|."""
    a2, a3 = 0.4, 0.25
    hand = HandModel.from_urdf(ELBOW_URDF.format(a2=a2, a3=a3), {"arm": "tip"})
    c = hand.chain("arm")
    grid = JointGrid.for_chain(c, 0.31)
    kin = ChainKinematics(hand.model, c, grid, inner_limit=50, chunk_points=100)
    q = np.array(list(itertools.product(*grid.values)))
    expected = a2 * a3 * np.abs(np.sin(q[:, 2]) * (a2 * np.cos(q[:, 1]) + a3 * np.cos(q[:, 1] + q[:, 2])))
    _, jac = kin.forward(grid.unravel(np.arange(grid.size)))
    np.testing.assert_allclose(manipulability(np.transpose(jac, (0, 2, 1))), expected, atol=1e-15)
    cols = np.concatenate(list(kin.iter_jacobian_columns()))
    assert manipulability(cols).mean() == pytest.approx(expected.mean(), rel=1e-12)


def test_manipulability_is_stable_at_singularities():
    """At an exact singularity w is ~1e-17, not the ~1e-9 of sqrt(det(Gram)) rounding."""
    rng = np.random.default_rng(0)
    j = rng.normal(size=(1000, 3, 5))
    j[:, :, 4] = j[:, :, 3] * 2.0  # rank 3 still
    j[:, 2, :] = j[:, 1, :] * 0.5  # rank 2: singular
    w = manipulability(np.transpose(j, (0, 2, 1)))
    assert np.abs(w).max() < 1e-13
    # agrees with the SVD definition on random full-rank Jacobians
    j = rng.normal(size=(200, 3, 4))
    sv = np.linalg.svd(j, compute_uv=False)
    np.testing.assert_allclose(manipulability(np.transpose(j, (0, 2, 1))), sv.prod(axis=1), rtol=1e-12)


def test_manipulability_of_short_chain_is_zero():
    """Fewer than three joints cannot span 3D: w = 0."""
    assert manipulability(np.ones((4, 2, 3))).tolist() == [0.0] * 4


def test_first_joint_rotation_leaves_w_unchanged(hand):
    """w(q) does not depend on the first joint, the invariance the split engines exploit."""
    c = hand.chain("thumb")
    grid = JointGrid.for_chain(c, math.radians(30))
    kin = ChainKinematics(hand.model, c, grid)
    _, jac = kin.forward(grid.unravel(np.arange(grid.size)))
    w = manipulability(np.transpose(jac, (0, 2, 1))).reshape(grid.shape)
    np.testing.assert_allclose(w, np.broadcast_to(w[:1], w.shape), rtol=1e-12, atol=1e-15)


def test_cartesian_product_order_is_c_order():
    """unravel enumerates the grid's multi-indices like itertools.product."""
    hand = HandModel.from_parameters()
    grid = JointGrid.for_chain(hand.chain("index"), math.radians(30))
    got = grid.unravel(np.arange(grid.size))
    np.testing.assert_array_equal(got, np.array(list(itertools.product(*(range(n) for n in grid.shape)))))
