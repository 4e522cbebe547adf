"""Voxel sets: exact counts of constructed point sets, faces, overlaps."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import hand_design.voxel_accumulator as vacc
import hand_design.voxels as vox
from hand_design.exceptions import GridError, HandDesignError
from hand_design.voxel_accumulator import VoxelAccumulator
from hand_design.voxels import VoxelSet, overlap_counts, pack, unpack


def test_lattice_on_faces_counts_exactly():
    """Points on every voxel face of an n^3 block of 0.05 voxels: (n+1)^3 voxels, each point its own."""
    n, size = 6, 0.05
    k = np.arange(n + 1)
    pts = np.array(list(itertools.product(k, k, k)), dtype=float) * size  # multiples of 0.05, on faces
    vs = VoxelSet.from_points(pts, size)
    assert vs.count == (n + 1) ** 3
    assert vs.volume == pytest.approx((n + 1) ** 3 * size**3, rel=1e-15)
    np.testing.assert_array_equal(np.sort(pack(vs.indices)), np.sort(pack(np.array(list(itertools.product(k, k, k))))))


def test_face_rounding_noise_is_absorbed_by_eps():
    """A point a rounding error below a face lands above it; a point well below does not."""
    size = 0.05
    face = 3 * size  # 0.15000000000000002
    pts = np.array([[face - 1e-15, 0.0, 0.0], [0.15, 0.0, 0.0], [face - 1e-6, 0.0, 0.0]])
    idx = VoxelSet.from_points(pts, size).indices
    assert sorted(idx[:, 0].tolist()) == [2, 3]
    assert vox.voxel_indices(pts[:2], size).tolist() == [[3, 0, 0], [3, 0, 0]]
    # without eps the first point falls in voxel 2
    assert vox.voxel_indices(pts[:1], size, eps=0.0)[0, 0] == 2


def test_negative_coordinates_floor_not_truncate():
    """-0.01 is in voxel -1, -0.05 (a face) in voxel -1, -0.0500001 in -2."""
    pts = np.array([[-0.01, 0, 0], [-0.05, 0, 0], [-0.0500001, 0, 0]])
    assert vox.voxel_indices(pts, 0.05)[:, 0].tolist() == [-1, -1, -2]


def test_key_round_trip_and_order():
    """pack/unpack round-trip, and key order is lexicographic voxel order."""
    rng = np.random.default_rng(1)
    ijk = rng.integers(-1000, 1000, size=(500, 3))
    np.testing.assert_array_equal(unpack(pack(ijk)), ijk)
    order = np.argsort(pack(ijk))
    lex = np.lexsort(ijk[:, ::-1].T)
    np.testing.assert_array_equal(pack(ijk)[order], pack(ijk)[lex])


def test_overlap_identical_and_disjoint():
    """A set overlaps itself fully and a shifted copy not at all."""
    a = VoxelSet.from_indices(np.array(list(itertools.product(range(4), range(3), range(2)))), 0.1)
    b = VoxelSet.from_indices(a.indices + np.array([10, 0, 0]), 0.1)
    c = VoxelSet.from_indices(a.indices + np.array([2, 0, 0]), 0.1)
    assert a.intersection_count(a) == a.count == 24
    assert a.intersection_count(b) == 0
    assert a.intersection_count(c) == 2 * 3 * 2
    assert a.intersection(c) == VoxelSet.from_indices(
        np.array(list(itertools.product([2, 3], range(3), range(2)))), 0.1
    )


def test_overlap_matrix_equals_pairwise():
    """overlap_counts equals every pairwise intersection, also in small blocks."""
    rng = np.random.default_rng(5)
    sets_a = [VoxelSet.from_indices(rng.integers(0, 8, size=(60, 3)), 0.05) for _ in range(7)]
    sets_b = [VoxelSet.from_indices(rng.integers(3, 11, size=(80, 3)), 0.05) for _ in range(5)]
    expected = np.array([[a.intersection_count(b) for b in sets_b] for a in sets_a])
    np.testing.assert_array_equal(overlap_counts(sets_a, sets_b), expected)
    np.testing.assert_array_equal(overlap_counts(sets_a, sets_b, block_bytes=1), expected)
    far = [VoxelSet.from_indices(np.array([[100, 100, 100]]), 0.05)]
    assert overlap_counts(sets_a, far).sum() == 0


def test_accumulator_dense_and_sparse_agree(monkeypatch):
    """The dense bitmap and the sorted-key fallback give the same set."""
    rng = np.random.default_rng(2)
    pts = rng.uniform(-0.3, 0.7, size=(5000, 3))
    size, eps = 0.05, 1e-9
    expected = VoxelSet.from_points(pts, size, eps)
    lo = np.floor(pts.min(axis=0) / size + eps).astype(np.int64) - 1
    hi = np.floor(pts.max(axis=0) / size + eps).astype(np.int64) + 1
    for limit in (vacc.DENSE_LIMIT, 1):
        monkeypatch.setattr(vacc, "DENSE_LIMIT", limit)
        acc = VoxelAccumulator(lo, hi - lo + 1, size)
        assert acc.dense == (limit > 1)
        for chunk in np.array_split(pts, 7):
            acc.add(chunk / size + eps - lo)
        assert acc.result() == expected


@pytest.mark.parametrize("bad", [0, -0.05, float("nan"), float("inf"), "0.05", None, True])
def test_bad_voxel_size(bad):
    """Zero, negative, NaN, infinite or non-numeric voxel sizes are rejected."""
    with pytest.raises(GridError) as info:
        VoxelSet.from_points(np.zeros((1, 3)), bad)
    assert isinstance(info.value, HandDesignError)


def test_mixing_voxel_sizes_is_an_error():
    """Sets of different voxel sizes cannot be intersected."""
    a = VoxelSet.from_points(np.zeros((1, 3)), 0.05)
    b = VoxelSet.from_points(np.zeros((1, 3)), 0.025)
    with pytest.raises(GridError):
        a.intersection_count(b)
    with pytest.raises(GridError):
        overlap_counts([a], [b])


def test_voxel_sets_compare_by_value_and_are_unhashable():
    a = VoxelSet.from_indices(np.array([[0, 0, 0], [1, 2, 3]]), 0.5)
    assert a == VoxelSet.from_indices(np.array([[1, 2, 3], [0, 0, 0]]), 0.5)
    assert VoxelSet.__hash__ is None
    with pytest.raises(TypeError):
        hash(a)
