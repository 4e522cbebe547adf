"""The compiled engine's factored collision test against a plain per-configuration loop, exactly.

The factored test (``hand_design.engines.compiled.capsule_keep``) tests each group of pairs on the grid axes it
depends on only, folds the masks together and skips blocks by bounding capsules. The loop here places every
stand-in with Pinocchio's forward kinematics at every configuration and tests every pair, nothing skipped.
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from hand_design import HandModel
from hand_design.exceptions import GridTooLargeError
from hand_design.grid import JointGrid
from hand_design.kinematics import ChainKinematics
from hand_design.sources.load import HandSource

pytest.importorskip("numba")

TEMPLATE = Path(__file__).parent.parent / "urdf_templates" / "hand.urdf.xacro"


@pytest.fixture(scope="module")
def hand():
    return HandModel.load(HandSource(TEMPLATE, {}))


def _random_capsules(chain, rng):
    """Capsules on every path joint and the palm (-1), two palm boxes, and every pair the kernel may be given."""
    from hand_design.capsules import PALM, ChainCapsules

    links = []
    for k in [PALM, PALM, *range(len(chain.path))]:
        centre = rng.normal(scale=0.12, size=3)
        half = rng.normal(scale=0.06, size=3) * (rng.random() > 0.2)  # some spheres
        links.append((k, centre - half, centre + half, float(rng.uniform(0.01, 0.04))))
    boxes = []
    for _ in range(2):
        rot = np.linalg.qr(rng.normal(size=(3, 3)))[0]
        boxes.append((rng.normal(scale=0.15, size=3), rot, rng.uniform(0.01, 0.06, size=3)))
    pairs = [(i, j) for i, j in itertools.combinations(range(len(links)), 2) if links[i][0] != links[j][0]]
    link_pairs = tuple((j, i) if rng.random() < 0.5 else (i, j) for i, j in pairs if rng.random() < 0.6)
    palm_pairs = tuple((i, b) for i in range(2, len(links)) for b in range(2) if rng.random() < 0.6)
    return ChainCapsules(tuple(links), tuple(boxes), link_pairs, palm_pairs)


def _loop_keep(hand, chain, grid, caps):
    """1 where no pair collides, per configuration of ``grid`` in C order: Pinocchio placements, every pair."""
    import pinocchio as pin

    from hand_design.chain import set_joint_value
    from hand_design.collisions import held_configuration
    from hand_design.engines._collide import seg_box2, seg_seg2

    model = hand.model
    data, q, w = model.createData(), held_configuration(model, chain), np.empty((3, 3))
    keep = np.ones(grid.size, dtype=np.uint8)
    for flat, values in enumerate(itertools.product(*grid.values)):
        for p in chain.path:
            if not p.held:
                set_joint_value(model.joints[p.joint_id], q, float(p.model_values(np.array([values[p.axis]]))[0]))
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        base = data.oMf[chain.base_frame_id]
        ends = []
        for k, a, b, _ in caps.links:
            place = pin.SE3.Identity() if k < 0 else base.actInv(data.oMi[chain.path[k].joint_id])
            ends.append((place.act(a), place.act(b)))
        hit = any(seg_seg2(*ends[i], *ends[j], w) <= (caps.links[i][3] + caps.links[j][3]) ** 2
                  for i, j in caps.link_pairs)  # fmt: skip
        hit = hit or any(seg_box2(*ends[i], *caps.boxes[b], w) <= caps.links[i][3] ** 2 for i, b in caps.palm_pairs)
        keep[flat] = not hit
    return keep


@pytest.mark.parametrize(("seed", "hold"), [(0, {}), (1, {}), (2, {"thumb_q3": 0.3})])
def test_factored_mask_equals_a_loop_over_every_configuration(hand, seed, hold):
    from hand_design.engines.compiled import capsule_keep
    from hand_design.engines.pair_groups import keep_order

    chain = hand.make_chain("thumb", "thumb_tip", hold=hold)
    rng = np.random.default_rng(seed)
    caps = _random_capsules(chain, rng)
    grid = JointGrid.for_chain(chain, math.radians(30))
    kin = ChainKinematics(hand.model, chain, grid, inner_limit=60)  # a split with outer and inner joints
    assert keep_order(kin) == tuple(range(chain.dof))  # keep in grid C order
    got = capsule_keep(kin, caps).reshape(-1)
    expected = _loop_keep(hand, chain, grid, caps)
    assert 0 < expected.sum() < grid.size
    np.testing.assert_array_equal(got, expected)


def test_block_tree_partitions_the_points():
    from hand_design.engines.pair_groups import BLOCK, block_tree

    sizes = (3, 5, 19)
    bounds, kids = block_tree(sizes)
    n = math.prod(sizes)
    assert bounds[0].tolist() == [0, n]
    leaves = [k for k in range(len(bounds)) if kids[k, 0] == kids[k, 1]]
    assert [int(bounds[k, 0]) for k in leaves] == sorted(int(bounds[k, 0]) for k in leaves)
    assert np.concatenate([np.arange(*bounds[k]) for k in leaves]).tolist() == list(range(n))
    assert all(0 < bounds[k, 1] - bounds[k, 0] <= BLOCK for k in leaves)
    assert all(bounds[k, 0] // 19 == (bounds[k, 1] - 1) // 19 for k in leaves)  # no leaf spans two runs
    for k in range(len(bounds)):
        if kids[k, 0] < kids[k, 1]:
            children = bounds[kids[k, 0] : kids[k, 1]]
            assert children[0, 0] == bounds[k, 0] and children[-1, 1] == bounds[k, 1]
            assert (children[1:, 0] == children[:-1, 1]).all()


@pytest.mark.parametrize(("sizes", "cell", "group"), [((3, 5, 19), (1, 2, 4), (2, 2, 2)), ((7,), (8,), (8,)),
                                                   ((2, 9), (2, 3), (1, 1))])  # fmt: skip
def test_cell_table_partitions_the_points_into_boxes(sizes, cell, group):
    from hand_design.engines.pair_groups import CELL, cell_table

    cells, counts = cell_table(sizes, cell, group)
    n = math.prod(sizes)
    assert cells.shape == (len(cells), CELL, min(math.prod(cell), CELL)) and counts.shape == cells.shape[:2]
    points = [cells[g, k, : counts[g, k]] for g in range(len(cells)) for k in range(CELL)]
    assert sorted(np.concatenate(points).tolist()) == list(range(n))  # every point in exactly one cell
    assert ((cells == cells[:, :, :1]) | (np.arange(cells.shape[2]) < counts[..., None])).all()  # padding: first
    assert (counts.sum(axis=1) > 0).all()  # no empty group
    coords = np.array(np.unravel_index(np.arange(n), sizes)).T
    for g in range(len(cells)):
        members = [p for k in range(CELL) for p in cells[g, k, : counts[g, k]]]
        span = np.ptp(coords[members], axis=0) + 1
        assert (span <= np.multiply(cell, group)).all()  # a group is within its box
        for k in range(CELL):
            if counts[g, k]:
                assert (np.ptp(coords[cells[g, k, : counts[g, k]]], axis=0) + 1 <= cell).all()


def test_leaf_cells_run_along_the_axes_that_move_the_capsules_least():
    """A grid whose last axis moves the capsules 50x more per step than axes 0 and 1: cells span those only (not
    runs along the last axis, the layout of the block tree).
    """
    from hand_design.engines.pair_groups import leaf_cells

    sizes = (6, 9, 10)
    u, v, w = np.meshgrid(*(np.arange(s, dtype=float) for s in sizes), indexing="ij")
    start = np.stack([0.01 * u, 0.01 * v, 0.5 * w], axis=-1).reshape(-1, 3)
    ends = np.stack([start, start + np.array([0.0, 0.0, 0.1])], axis=1)[None]
    cells, counts = leaf_cells(sizes, ends)
    coords = np.array(np.unravel_index(np.arange(math.prod(sizes)), sizes)).T
    for g, k in zip(*np.nonzero(counts), strict=True):
        members = coords[cells[g, k, : counts[g, k]]]
        assert np.ptp(members[:, 2]) == 0  # one value of the last axis
    assert counts.max() == 8


@pytest.mark.parametrize(("dst_order", "src_order"), [((0, 1, 2, 3), (0, 1, 2)), ((0, 1, 2, 3), (2, 0)),
                                                     ((1, 3, 0, 2), (3, 2)), ((0, 1, 2, 3), (1, 3)),
                                                     ((0, 1, 2, 3), (3, 1, 0, 2)), ((2, 0, 1, 3), (3,)),
                                                     ((0, 1, 2, 3), (3, 0))])  # fmt: skip
def test_fold_ands_a_mask_over_a_subset_of_the_axes(dst_order, src_order):
    """Both paths of _fold (one run of missing axes: the compiled loop; else numpy) against an index loop."""
    from hand_design.engines.compiled import _fold

    rng = np.random.default_rng(len(src_order))
    shape = (3, 4, 2, 5)
    dst = (rng.random([shape[a] for a in dst_order]) > 0.2).astype(np.uint8)
    src = (rng.random([shape[a] for a in src_order]) > 0.3).astype(np.uint8)
    expected = dst.copy()
    for at in np.ndindex(*expected.shape):
        grid = dict(zip(dst_order, at, strict=True))
        expected[at] &= src[tuple(grid[a] for a in src_order)]
    got = dst.reshape(shape[dst_order[0]], -1).copy()  # as capsule_keep's masks: (outer, inner)
    assert _fold(got, dst_order, src.reshape(-1), src_order, shape)
    np.testing.assert_array_equal(got.reshape(expected.shape), expected)


def test_collision_masks_are_checked_against_the_memory_budget(hand):
    from hand_design.engines.compiled import capsule_keep

    chain = hand.make_chain("thumb", "thumb_tip")
    caps = _random_capsules(chain, np.random.default_rng(0))
    kin = ChainKinematics(hand.model, chain, JointGrid.for_chain(chain, math.radians(30)))
    with pytest.raises(GridTooLargeError, match="collision masks of chain 'thumb'"):
        capsule_keep(kin, caps, memory_budget=1000)
