"""Orientation bins (issue 15): bin assignment, opposition, masks from every engine, the pad normal, the cache.

Oracles written here, independent of the code under test: the Fibonacci lattice
from its formula (z_i = 1 - (2i + 1)/K, r = sqrt(1 - z^2), phi_i = i pi (3 - sqrt 5)),
bins by brute force (the largest dot product with every centre, no cube map),
opposition by the angle between centres, bit masks read bit by bit in plain
Python, and positions and pad normals from Pinocchio configuration by
configuration (``framesForwardKinematics``, ``oMf[tip].rotation @ pad normal``).
"""

from __future__ import annotations

import hashlib
import itertools
import math
import struct
import tracemalloc

import numpy as np
import pinocchio as pin
import pytest
from test_chains import ARM_HAND

from hand_design import HandModel, HandParameters
from hand_design import voxel_accumulator as voxels_module
from hand_design.budget import voxel_bytes
from hand_design.engines import ENGINES, compiled
from hand_design.engines import _kernels as kernels
from hand_design.engines import numpy as numpy_engine
from hand_design.exceptions import InvalidParameterError
from hand_design.grid import JointGrid
from hand_design.kinematics import ChainKinematics
from hand_design.metrics import evaluate_chain
from hand_design.orientation import (
    CUBE_CELLS,
    DEFAULT_OPPOSITION,
    OrientationBins,
    bins_for,
    fibonacci_directions,
    opposable,
    opposable_count,
    opposing_masks,
    popcount,
    reach_masks,
    reachability,
)
from hand_design.pair_terms import pair_terms
from hand_design.params import FINGER_NAMES
from hand_design.sampling import Sampling
from hand_design.study.cache import MAGIC, decode, encode
from hand_design.voxel_accumulator import VoxelAccumulator
from hand_design.voxels import VOXEL_EPS, VoxelSet

BIN_COUNTS = (2, 3, 7, 64, 65, 200, 1024)
GOLDEN = math.pi * (3.0 - math.sqrt(5.0))
#: Dot products closer than this to the best are a tie the test does not decide (none occur on the inputs here).
TIE = 1e-12


# ---------------------------------------------------------------------------- oracles


def lattice(k: int) -> np.ndarray:
    """The Fibonacci lattice of ``k`` points, from its formula, one point at a time."""
    out = np.empty((k, 3))
    for i in range(k):
        z = 1.0 - (2 * i + 1) / k
        r = math.sqrt(max(0.0, 1.0 - z * z))
        phi = i * GOLDEN
        out[i] = (r * math.cos(phi), r * math.sin(phi), z)
    return out


def brute_bins(v: np.ndarray, centres: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nearest centre of each direction (N, 3) by every dot product: (bin, best dot, margin to the second best)."""
    d = v[:, 0:1] * centres[None, :, 0] + v[:, 1:2] * centres[None, :, 1] + v[:, 2:3] * centres[None, :, 2]
    best = d.argmax(axis=1)
    top = d[np.arange(len(v)), best]
    if centres.shape[0] > 1:
        second = np.partition(d, -2, axis=1)[:, -2]
    else:
        second = np.full(len(v), -np.inf)
    return best, top, top - second


def assert_nearest(got: np.ndarray, v: np.ndarray, centres: np.ndarray, *, max_ties: int = 0) -> None:
    """``got`` is the brute-force nearest centre of every direction of ``v`` (either one of a tie)."""
    best, top, margin = brute_bins(v, centres)
    clear = margin > TIE * np.maximum(1.0, np.linalg.norm(v, axis=1))
    assert (~clear).sum() <= max_ties, f"{(~clear).sum()} near-ties: the test's inputs are not well posed"
    bad = np.flatnonzero(clear & (got != best))
    assert bad.size == 0, f"{bad.size} wrong bins, e.g. direction {v[bad[0]]!r}: got {got[bad[0]]}, want {best[bad[0]]}"
    dots = np.einsum("ni,ni->n", v, centres[got])
    assert np.all(dots >= top - TIE * np.maximum(1.0, np.linalg.norm(v, axis=1)))


def bits(row: np.ndarray, k: int) -> set[int]:
    """The bins set in one mask row (words,) uint64, read bit by bit."""
    return {b for b in range(k) if (int(row[b // 64]) >> (b % 64)) & 1}


def mask_row(bins: set[int], k: int) -> np.ndarray:
    words = [0] * ((k + 63) // 64)
    for b in bins:
        words[b // 64] |= 1 << (b % 64)
    return np.array(words, dtype=np.uint64)


def random_masks(rng: np.random.Generator, n: int, k: int, density: float) -> np.ndarray:
    """(n, words) masks with each of the ``k`` bins set with probability ``density`` (no bit at or beyond k)."""
    return np.stack([mask_row({b for b in range(k) if rng.random() < density}, k) for _ in range(n)])


def opposing_oracle(k: int, theta_deg: float) -> np.ndarray:
    """(k, k) bool: the angle between centres i and j is at least 180 - theta degrees."""
    c = lattice(k)
    ang = np.degrees(np.arccos(np.clip(c @ c.T, -1.0, 1.0)))
    if theta_deg < 180:  # well posed: no pair within 1e-6 deg of the threshold
        assert np.abs(ang - (180.0 - theta_deg)).min() > 1e-6
    return ang >= 180.0 - theta_deg


def random_directions(rng: np.random.Generator, n: int) -> np.ndarray:
    v = rng.standard_normal((n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def cell_boundary_directions(cells: int, rng: np.random.Generator) -> np.ndarray:
    """Directions exactly on cube-map cell boundaries: cell corners, and points along cell edges, on every face."""
    edges = np.linspace(-1.0, 1.0, cells + 1)
    out = []
    for axis in range(3):
        u_axis, w_axis = (axis + 1) % 3, (axis + 2) % 3
        for sign in (1.0, -1.0):
            for eu, ew in itertools.product(edges, edges):  # corners (cube edges and vertices included)
                v = np.zeros(3)
                v[axis], v[u_axis], v[w_axis] = sign, eu, ew
                out.append(v)
            for e in edges:  # along the cell edges: one coordinate on an edge, the other anywhere
                for t in rng.uniform(-1.0, 1.0, 3):
                    for a, b in ((e, t), (t, e)):
                        v = np.zeros(3)
                        v[axis], v[u_axis], v[w_axis] = sign, a, b
                        out.append(v)
    return np.array(out)


def axis_directions() -> np.ndarray:
    out = []
    for signs in itertools.product((-1.0, 0.0, 1.0), repeat=3):
        if any(signs):
            out.append(signs)
    return np.array(out)  # the 6 axes, 12 face diagonals and 8 cube diagonals


def kernel_bins(v: np.ndarray, b: OrientationBins) -> np.ndarray:
    """The compiled kernel's bin of each direction (its ``_bin_of``, one call per direction)."""
    return np.array(
        [kernels._bin_of(x, y, z, b.directions, b.cells, b.offsets, b.candidates) for x, y, z in v], dtype=np.int64
    )


# ---------------------------------------------------------------------------- the lattice and bin assignment


@pytest.mark.parametrize("k", (*BIN_COUNTS, 1, 100))
def test_fibonacci_directions_equal_the_formula(k):
    got = fibonacci_directions(k)
    assert got.shape == (k, 3)
    np.testing.assert_allclose(got, lattice(k), rtol=0, atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(got, axis=1), 1.0, rtol=0, atol=1e-15)


@pytest.mark.parametrize("k", BIN_COUNTS)
def test_assign_is_the_brute_force_nearest_centre(k):
    """Random, axis-aligned, cell-boundary and bin-centre directions: cube-map lookup == every dot product."""
    rng = np.random.default_rng(k)
    b = bins_for(k)
    centres = lattice(k)
    cases = {
        "random": random_directions(rng, 20000),
        "random, not unit": random_directions(rng, 2000) * rng.uniform(1e-3, 1e3, (2000, 1)),
        "axes and diagonals": axis_directions(),
        "cell boundaries": cell_boundary_directions(b.cells, rng),
        "bin centres": centres,
        "bin centres, scaled": centres * 3.0,
        "bin centres, nudged": centres + 1e-9 * rng.standard_normal((k, 3)),
    }
    for name, v in cases.items():
        got = b.assign(v)
        assert got.dtype == np.int64 and got.shape == (len(v),), name
        assert_nearest(got, v, centres)
        if name.startswith("bin centres"):
            np.testing.assert_array_equal(got, np.arange(k), err_msg=name)
    # the compiled kernel's lookup (what fill_voxels runs) gives the same bins
    v = np.concatenate([cases["random"][:3000], cases["axes and diagonals"], cases["cell boundaries"], centres])
    np.testing.assert_array_equal(kernel_bins(v, b), b.assign(v))


@pytest.mark.parametrize(("k", "cells"), [(7, 1), (64, 3), (65, 8), (200, 5), (1024, 16)])
def test_assign_is_exact_on_coarse_and_odd_cube_maps(k, cells):
    """Other cube-map resolutions (odd ones: cell edges that are no binary fractions) on their own cell boundaries."""
    rng = np.random.default_rng(cells)
    b = OrientationBins(k, cells=cells)
    centres = lattice(k)
    v = np.concatenate([random_directions(rng, 5000), axis_directions(), cell_boundary_directions(cells, rng)])
    got = b.assign(v)
    assert_nearest(got, v, centres)
    np.testing.assert_array_equal(kernel_bins(v, b), got)


def test_cube_map_candidates_are_a_small_sorted_subset():
    for k in BIN_COUNTS:
        b = bins_for(k)
        assert b.cells == CUBE_CELLS and b.words == (k + 63) // 64
        assert len(b.offsets) == 6 * b.cells**2 + 1 and b.offsets[0] == 0 and b.offsets[-1] == len(b.candidates)
        counts = np.diff(b.offsets)
        assert counts.min() >= 1
        for c in range(0, len(counts), 97):
            cand = b.candidates[b.offsets[c] : b.offsets[c + 1]]
            assert np.all(np.diff(cand) > 0) and cand.min() >= 0 and cand.max() < k


def test_zero_direction_gets_the_same_bin_from_numpy_and_the_kernel():
    for k in (3, 7, 64, 1024):
        b = bins_for(k)
        got = b.assign(np.zeros((2, 3)))
        assert got[0] == got[1] and 0 <= got[0] < k
        assert kernel_bins(np.zeros((1, 3)), b).tolist() == [got[0]]


def test_zero_direction_goes_to_bin_zero_as_documented():
    for k in (7, 64, 1024):
        assert bins_for(k).assign(np.zeros((1, 3))).tolist() == [0]


# ---------------------------------------------------------------------------- opposition and bit masks


@pytest.mark.parametrize("k", BIN_COUNTS)
def test_opposing_equals_the_angle_between_centres(k):
    b = bins_for(k)
    previous = None
    for theta_deg in (0.0, 10.0, 30.0, 45.0, 60.0, 90.0, 135.0, 180.0):
        masks = opposing_masks(k, math.radians(theta_deg))
        assert masks.shape == (k, b.words) and masks.dtype == np.uint64
        want = opposing_oracle(k, theta_deg)
        got = np.array([[j in row for j in range(k)] for row in (bits(m, 64 * b.words) for m in masks)])
        np.testing.assert_array_equal(got, want, err_msg=f"theta {theta_deg} deg")
        np.testing.assert_array_equal(got, got.T)  # opposition is symmetric
        assert not got.diagonal().any() or theta_deg == 180.0  # a bin opposes itself only at 180 deg
        if previous is not None:  # a larger tolerance keeps every opposing pair
            assert not (previous & ~got).any()
        previous = got
    assert previous is not None and previous.all()  # theta = 180 deg: every pair, each bin with itself included


@pytest.mark.parametrize("k", (3, 64, 65, 200))
def test_popcount_reach_and_opposable_equal_bit_loops(k):
    rng = np.random.default_rng(k + 1)
    w = (k + 63) // 64
    n = 300
    density = 0.3 if k < 10 else 0.05
    thumb = random_masks(rng, n, k, density)
    finger = random_masks(rng, n, k, density)
    thumb[:5] = 0  # voxels without a bin
    finger[5:10] = 0
    full = np.zeros(w, dtype=np.uint64)
    full[:] = np.uint64(2**64 - 1)
    everything = np.stack([full] * 3)  # popcount counts every bit of every word
    assert popcount(everything).tolist() == [64 * w] * 3
    assert popcount(thumb).tolist() == [len(bits(r, k)) for r in thumb]
    np.testing.assert_array_equal(reachability(thumb, k), [len(bits(r, k)) / k for r in thumb])
    for opp in (opposing_masks(k, math.radians(90.0)), random_masks(rng, k, k, density)):
        rows = [bits(o, k) for o in opp]
        reach = reach_masks(thumb, opp)
        want_reach = [set().union(*(rows[t] for t in bits(r, k))) for r in thumb]
        assert [bits(r, k) for r in reach] == want_reach
        want = [any(f in rows[t] for t in bits(tr, k) for f in bits(fr, k)) for tr, fr in zip(thumb, finger)]
        assert opposable(thumb, finger, opp).tolist() == want
        assert any(want) and not all(want)


def test_popcount_of_no_voxels_is_empty():
    assert popcount(np.zeros((0, 1), np.uint64)).shape == (0,)


@pytest.mark.parametrize("k", (64, 65, 200))
def test_opposable_count_equals_a_loop_over_shared_voxels(k):
    rng = np.random.default_rng(k + 2)
    opp = opposing_masks(k, math.radians(45.0))
    rows = [bits(o, k) for o in opp]

    def voxel_set(n):
        keys = np.unique(rng.integers(0, 400, n))
        return VoxelSet(keys, 0.1, random_masks(rng, len(keys), k, 0.04), k)

    thumbs = [voxel_set(150) for _ in range(3)]
    fingers = [voxel_set(150) for _ in range(4)] + [
        VoxelSet(np.zeros(0, np.int64), 0.1, np.zeros((0, (k + 63) // 64), np.uint64), k)
    ]

    def loop(t, f):
        tm = {int(key): bits(m, k) for key, m in zip(t.keys, t.orientations)}
        fm = {int(key): bits(m, k) for key, m in zip(f.keys, f.orientations)}
        return sum(any(b in rows[a] for a in tm[key] for b in fm[key]) for key in tm.keys() & fm.keys())

    want = np.array([[loop(t, f) for f in fingers] for t in thumbs])
    assert want[:, :4].min() > 0
    got = np.array([[opposable_count(t, f, opp) for f in fingers] for t in thumbs])
    np.testing.assert_array_equal(got, want)


# ---------------------------------------------------------------------------- masks of the engines


@pytest.fixture(scope="module")
def paper_hand():
    return HandModel.from_parameters()


@pytest.fixture(scope="module")
def arm_hand():
    return HandModel.from_urdf(ARM_HAND)


def _padding_is_clear(v: VoxelSet) -> bool:
    k, w = v.bins, v.orientations.shape[1]
    if k == 64 * w:
        return True
    return not np.any(v.orientations[:, -1] >> np.uint64(k % 64))


def _check_masks(v: VoxelSet, k: int) -> None:
    assert v.bins == k and v.orientations is not None and v.orientations.shape == (len(v), (k + 63) // 64)
    assert popcount(v.orientations).min() >= 1  # every voxel holds a position, so a normal, so a bin
    assert _padding_is_clear(v)


def _engine_sets(hand, chain, k, **settings):
    return {e: evaluate_chain(hand, chain, Sampling.paper(engine=e, bins=k, **settings)).voxels for e in ENGINES}


@pytest.mark.parametrize("k", (64, 100))
@pytest.mark.parametrize(("chain", "step"), [("thumb", 15), ("index", 10)])
def test_engines_give_identical_masks_on_the_paper_hand(paper_hand, chain, step, k):
    key = "thumb_step" if chain == "thumb" else "finger_step"
    out = _engine_sets(paper_hand, chain, k, **{key: math.radians(step)})
    ref = out["reference"]
    _check_masks(ref, k)
    assert len(ref) > 100 and popcount(ref.orientations).max() > 1
    for e in ("compiled", "numpy"):
        assert out[e] == ref, e
        assert out[e].same_orientations(ref), e
    positions = evaluate_chain(paper_hand, chain, Sampling.paper(bins=0, **{key: math.radians(step)})).voxels
    assert positions.orientations is None and positions.bins == 0
    assert positions == ref  # the bins change no voxel
    assert not positions.same_orientations(ref)


def _coarse_grid(chain, n):
    return JointGrid(tuple(np.linspace(lo, hi, n) for lo, hi in zip(chain.lower, chain.upper)))


COUPLED = [
    ("a", dict(tip="a_tip", pad_normal=(0.3, -0.5, 0.8)), 4, 0.03),
    ("b", dict(tip="b_tip", base="palm", hold={"a_abd": 0.1}, pad_normal="flexion"), 5, 0.004),
]


@pytest.mark.parametrize("k", (64, 100))
@pytest.mark.parametrize(("name", "kw", "n", "size"), COUPLED)
def test_engines_give_identical_masks_on_a_coupled_chain(arm_hand, name, kw, n, size, k):
    """A native-mimic 6-joint chain from the root, and one on a base frame: same masks from all three engines."""
    chain = arm_hand.make_chain(name, **kw)
    assert any(p.native or (p.scale, p.offset) != (1.0, 0.0) for p in chain.path)  # coupled
    grid = _coarse_grid(chain, n)
    out = {
        e: evaluate_chain(
            arm_hand, chain, Sampling.paper(engine=e, voxel_size=size, bins=k), grid=grid, step=0.05
        ).voxels
        for e in ENGINES
    }
    _check_masks(out["reference"], k)
    assert popcount(out["reference"].orientations).max() > 1
    for e in ("compiled", "numpy"):
        assert out[e].same_orientations(out["reference"]), e


def test_engines_give_identical_masks_on_the_fixture_mimic_finger():
    """tests/fixtures/three_finger.urdf: f3 after a wrist, its last joint mimicking the middle one."""
    from pathlib import Path

    hand = HandModel.load(Path(__file__).parent / "fixtures" / "three_finger.urdf")
    chain = hand.make_chain("f3", "f3_tip", pad_normal=(0.0, 0.6, 0.8))
    grid = _coarse_grid(chain, 9)
    out = {
        e: evaluate_chain(hand, chain, Sampling.paper(engine=e, voxel_size=0.004, bins=65), grid=grid, step=0.05).voxels
        for e in ENGINES
    }
    _check_masks(out["reference"], 65)
    for e in ("compiled", "numpy"):
        assert out[e].same_orientations(out["reference"]), e


@pytest.mark.parametrize("inner_limit", [1, 3, 27, 2**16])
def test_split_and_thread_variants_give_identical_masks(arm_hand, inner_limit):
    """Every split of the composition, the compiled kernel's parallel and serial variants, and the numpy pass."""
    chain = arm_hand.make_chain("a", "a_tip", pad_normal=(0.3, -0.5, 0.8))
    grid = _coarse_grid(chain, 4)
    b = bins_for(200)
    kin = ChainKinematics(arm_hand.model, chain, grid, inner_limit=inner_limit, chunk_points=100)
    lo, hi = kin.position_bounds()

    def acc():
        return VoxelAccumulator.for_bounds(lo, hi, 0.03, configurations=grid.size, bins=b)

    parallel, serial, by_numpy = acc(), acc(), acc()
    compiled.fill_voxels(kin, parallel, VOXEL_EPS)
    assert compiled._PARALLEL.acquire(blocking=False)  # held: fill_voxels takes the serial kernel
    try:
        compiled.fill_voxels(kin, serial, VOXEL_EPS)
    finally:
        compiled._PARALLEL.release()
    numpy_engine.add_positions(kin, by_numpy, VOXEL_EPS)
    np.testing.assert_array_equal(parallel.bitmap, serial.bitmap)
    np.testing.assert_array_equal(parallel.masks, serial.masks)
    ref = parallel.result()
    _check_masks(ref, 200)
    assert serial.result().same_orientations(ref)
    assert by_numpy.result().same_orientations(ref)


def test_bins_kernels_serial_and_parallel_agree_on_random_input():
    """The two drivers of the binned occupancy kernel, called directly on random placements and normals."""
    rng = np.random.default_rng(5)
    b = bins_for(65)
    inner = rng.uniform(-3.0, 3.0, size=(400, 3))
    normals = np.round(random_directions(rng, 7), 12)
    inverse = rng.integers(0, 7, size=400)
    rot = np.stack([np.linalg.qr(rng.standard_normal((3, 3)))[0] for _ in range(9)])
    trans = rng.uniform(4.0, 6.0, size=(9, 3))
    dims = np.array([11, 12, 13], dtype=np.int64)
    runs = []
    for kernel in (kernels.occupancy_bins_parallel, kernels.occupancy_bins_serial):
        occ = np.zeros(int(dims.prod()) + 1, np.uint8)
        flags = np.zeros((len(occ), b.count), np.uint8)
        table = (b.directions, b.cells, b.offsets, b.candidates)
        kernel(inner, normals, inverse, rot, trans, dims, occ, flags, *table, np.ones((1, 1), np.uint8), False)
        runs.append((occ, flags))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    np.testing.assert_array_equal(runs[0][1], runs[1][1])
    # the oracle: each point's voxel and its normal's brute-force bin
    occ, flags = runs[0]
    pts = np.einsum("bij,nj->bni", rot, inner) + trans[:, None, :]
    nrm = np.einsum("bij,nj->bni", rot, normals[inverse])
    want = np.zeros_like(flags)
    ijk = np.floor(pts).astype(np.int64).reshape(-1, 3)
    inside = np.all((ijk >= 0) & (ijk < dims), axis=1)
    lin = np.where(inside, (ijk[:, 0] * dims[1] + ijk[:, 1]) * dims[2] + ijk[:, 2], len(occ) - 1)
    best, _, margin = brute_bins(nrm.reshape(-1, 3), lattice(65))
    assert margin.min() > TIE and 0 < inside.sum() < len(inside)
    want[lin, best] = 1
    np.testing.assert_array_equal(flags, want)
    np.testing.assert_array_equal(occ, np.bincount(lin, minlength=len(occ)).astype(bool).astype(np.uint8))


# ---------------------------------------------------------------------------- masks against Pinocchio


def pinocchio_masks(model, chain, grid, pad_tip, voxel_size, centres) -> dict[tuple[int, int, int], set[int]]:
    """{voxel: bins} from Pinocchio per configuration: tip point and pad normal in the base frame, brute-force bins."""
    data = model.createData()
    q = pin.neutral(model)
    idx_q = [int(model.joints[j].idx_q) for j in chain.joint_ids]
    for name, value in chain.held:
        q[model.joints[model.getJointId(name)].idx_q] = value
    fid, bid = chain.tip_frame_id, chain.base_frame_id
    offset = np.asarray(chain.tip_offset)
    pos, nrm = [], []
    for values in itertools.product(*grid.values):
        q[idx_q] = values
        pin.framesForwardKinematics(model, data, q)
        tip, base = data.oMf[fid], data.oMf[bid]
        pos.append(base.actInv(tip.act(offset)))
        nrm.append(base.rotation.T @ (tip.rotation @ pad_tip))
    pos, nrm = np.array(pos), np.array(nrm)
    best, _, margin = brute_bins(nrm, centres)
    assert margin.min() > 1e-9  # no normal near a bin boundary: rounding cannot decide a bin
    out: dict[tuple[int, int, int], set[int]] = {}
    for p, b in zip(pos, best):
        ijk = tuple(math.floor(x / voxel_size + VOXEL_EPS) for x in p)
        out.setdefault(ijk, set()).add(int(b))
    return out


def _as_dict(v: VoxelSet) -> dict[tuple[int, int, int], set[int]]:
    return {tuple(int(x) for x in ijk): bits(m, v.bins) for ijk, m in zip(v.indices, v.orientations)}


@pytest.mark.parametrize("k", (64, 200))
def test_paper_masks_equal_pinocchio_voxel_by_voxel(paper_hand, k):
    centres = lattice(k)
    for name, n, size in (("thumb", 4, 0.03), ("index", 6, 0.02)):
        chain = paper_hand.chain(name)
        grid = _coarse_grid(chain, n)
        want = pinocchio_masks(paper_hand.model, chain, grid, np.asarray(chain.pad_normal_tip), size, centres)
        assert max(len(s) for s in want.values()) > 1
        for e in ("compiled", "numpy"):
            got = evaluate_chain(paper_hand, chain, Sampling.paper(engine=e, voxel_size=size, bins=k), grid=grid).voxels
            assert _as_dict(got) == want, (name, e)


def test_coupled_masks_equal_pinocchio_voxel_by_voxel(arm_hand):
    centres = lattice(100)
    pad = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    for name, kw, n, size in COUPLED:
        chain = arm_hand.make_chain(name, **{**kw, "pad_normal": tuple(pad)})
        grid = _coarse_grid(chain, n - 1)
        want = pinocchio_masks(arm_hand.model, chain, grid, pad, size * 3, centres)
        assert max(len(s) for s in want.values()) > 1
        for e in ("compiled", "numpy"):
            got = evaluate_chain(
                arm_hand, chain, Sampling.paper(engine=e, voxel_size=size * 3, bins=100), grid=grid,
                step=0.05,
            ).voxels  # fmt: skip
            assert _as_dict(got) == want, (name, e)


def _erd_dir():
    from hand_design.exceptions import ConfigError
    from hand_design.study.hand_table import example_robot_data_dir

    try:
        return example_robot_data_dir()
    except ConfigError:
        return None


@pytest.mark.skipif(_erd_dir() is None, reason="example-robot-data is not installed")
def test_real_hands_masks_equal_pinocchio_and_agree_across_engines():
    """The Ability hand's coupled index (q2 = 1.0585 q1 + 0.7235) and Allegro's index, flexion-derived pad normals."""
    share = _erd_dir()
    ability = HandModel.load(
        share / "robots/alex_description/urdf/alex_psyonic_hands.urdf",
        mimic={"Right_index_q2": ("Right_index_q1", 1.05851325, 0.72349796)},
    )
    allegro = HandModel.load(share / "robots/allegro_hand_description/urdf/allegro_right_hand.urdf")
    cases = [
        (ability, ability.make_chain("i", "Right_index_anchor", base="RightPsyonicAbilityBaseLink",
                                     pad_normal="flexion"), 121, 0.005),
        (allegro, allegro.make_chain("index", "link_3.0_tip", pad_normal="flexion"), 5, 0.005),
    ]  # fmt: skip
    coupled = cases[0][1].path[1]
    assert len(cases[0][1].path) == 2 and (coupled.native or (coupled.scale, coupled.offset) != (1.0, 0.0))
    for k in (64, 100):
        centres = lattice(k)
        for hand, chain, n, size in cases:
            grid = _coarse_grid(chain, n)
            want = pinocchio_masks(hand.model, chain, grid, np.asarray(chain.pad_normal_tip), size, centres)
            assert max(len(s) for s in want.values()) > 1
            for e in ENGINES:
                got = evaluate_chain(
                    hand, chain, Sampling.paper(engine=e, voxel_size=size, bins=k), grid=grid, step=0.05
                ).voxels
                _check_masks(got, k)
                assert _as_dict(got) == want, (chain.name, e, k)


# ---------------------------------------------------------------------------- the paper hand's pad normal


DESIGNS = [HandParameters(), HandParameters(thumb=(0.25, 0.16, 0.10), finger=(0.19, 0.14, 0.12))]


def _tip_at(model, data, q, fid, index, value):
    """The tip frame's origin with ``q[index] = value``."""
    qq = q.copy()
    qq[index] = value
    pin.framesForwardKinematics(model, data, qq)
    return data.oMf[fid].translation.copy()


@pytest.mark.parametrize("design", DESIGNS)
def test_paper_pad_normal_is_the_tip_motion_when_the_distal_joint_flexes(design):
    """Central finite difference of the tip position as q5 decreases, in the tip frame, at random configurations."""
    hand = HandModel.from_parameters(design)
    model = hand.model
    data = model.createData()
    rng = np.random.default_rng(11)
    h = 1e-6
    for name in ("thumb", *FINGER_NAMES):
        chain = hand.chain(name)
        assert chain.joint_names[-1] == f"{name}_q5" and chain.distal == chain.dof - 1
        assert chain.lower[-1] < 0 and chain.upper[-1] == 0  # flexion: q5 decreases from 0
        assert chain.tip_offset == (0.0, 0.0, 0.0)  # the tip point is the tip frame's origin
        normal = np.asarray(chain.pad_normal_tip)
        assert math.isclose(np.linalg.norm(normal), 1.0, abs_tol=1e-15)
        i5 = int(model.joints[chain.joint_ids[-1]].idx_q)
        idx_q = [int(model.joints[j].idx_q) for j in chain.joint_ids]
        fid = chain.tip_frame_id
        for _ in range(4):
            q = pin.neutral(model)
            q[idx_q] = rng.uniform(chain.lower, chain.upper)
            pin.framesForwardKinematics(model, data, q)
            rot = data.oMf[fid].rotation.copy()
            forward = _tip_at(model, data, q, fid, i5, q[i5] - h) - _tip_at(model, data, q, fid, i5, q[i5] + h)
            motion = rot.T @ forward  # towards flexion (q5 decreasing), in the tip frame
            np.testing.assert_allclose(motion / np.linalg.norm(motion), normal, atol=1e-8, err_msg=name)


def test_given_pad_normal_is_normalised_and_kept_in_the_tip_frame(arm_hand):
    chain = arm_hand.make_chain("a", "a_tip", pad_normal=(0.0, 0.0, -2.0))
    assert chain.pad_normal_tip == (0.0, 0.0, -1.0)
    frame = arm_hand.model.frames[chain.tip_frame_id]
    np.testing.assert_allclose(chain.pad_normal, frame.placement.rotation @ np.array([0.0, 0.0, -1.0]), atol=1e-15)


# ---------------------------------------------------------------------------- cache


def test_cache_round_trip_keeps_masks_and_rejects_a_truncated_body(paper_hand):
    binned = evaluate_chain(paper_hand, "thumb", Sampling.paper(thumb_step=math.radians(15), bins=100))
    plain = evaluate_chain(paper_hand, "index", Sampling.paper(finger_step=math.radians(10), bins=0))
    small = evaluate_chain(paper_hand, "index", Sampling.paper(finger_step=math.radians(10), bins=3))
    chains = (binned, plain, small)
    data = encode("k", chains)
    back = decode(data, "k")
    assert len(back) == 3
    for a, b in zip(chains, back):
        assert b.voxels.same_orientations(a.voxels)
        assert (b.chain, b.rank, b.measure, b.n_configurations) == (a.chain, a.rank, a.measure, a.n_configurations)
        assert b.manipulability == a.manipulability and b.sensitivity == a.sensitivity
        assert b.reachability_index == a.reachability_index or math.isnan(a.reachability_index)
    assert back[0].voxels.bins == 100 and back[1].voxels.orientations is None and back[2].voxels.bins == 3
    assert not math.isnan(back[0].reachability_index) and math.isnan(back[1].reachability_index)
    with pytest.raises(InvalidParameterError, match="checksum"):
        decode(data[:-9], "k")  # truncated: the checksum no longer matches
    payload = data[:-32]
    for cut in (8, 8 * binned.voxels.count * 2):  # a mask word short, every mask of the first chain short
        short = payload[:-cut]
        with pytest.raises(InvalidParameterError, match="do not match the header"):
            decode(short + hashlib.sha256(short).digest(), "k")  # signed afresh: only the length check catches it
    assert payload.startswith(MAGIC)
    (n,) = struct.unpack_from("<Q", payload, len(MAGIC))
    keys = sum(c.voxels.count for c in chains)
    assert len(payload) == len(MAGIC) + 8 + n + 8 * keys + 8 * (2 * binned.voxels.count + small.voxels.count)


# ---------------------------------------------------------------------------- opposable overlap of paper designs

THUMBS = ((0.17, 0.17, 0.17), (0.21, 0.17, 0.13), (0.25, 0.16, 0.10))
FINGERS = ((0.15, 0.15, 0.15), (0.19, 0.14, 0.12))


@pytest.fixture(scope="module")
def paper_designs():
    settings = Sampling.paper()
    hand = HandParameters()
    thumbs = {t: HandModel.from_parameters(hand.with_lengths(thumb=t)) for t in THUMBS}
    thumbs = {t: evaluate_chain(model, "thumb", settings) for t, model in thumbs.items()}
    models = {f: HandModel.from_parameters(hand.with_lengths(finger=f)) for f in FINGERS}
    fingers = {f: {g: evaluate_chain(models[f], g, settings) for g in FINGER_NAMES} for f in FINGERS}
    return thumbs, fingers


def test_opposable_overlap_is_at_most_the_overlap(paper_designs):
    thumbs, fingers = paper_designs
    for t, f in itertools.product(THUMBS, FINGERS):
        by_theta = {
            deg: pair_terms(thumbs[t], fingers[f], opposition=math.radians(deg)) for deg in (0, 10, 30, 90, 180)
        }
        for terms in by_theta.values():
            assert terms.opposable.keys() == set(FINGER_NAMES)
            for g in FINGER_NAMES:
                assert terms.opposable[g] <= terms.overlaps[g], (t, f, g)
            assert terms.z2p <= terms.z2o
        # a larger tolerance can only add opposing bins
        for a, b in itertools.pairwise((0, 10, 30, 90, 180)):
            assert all(by_theta[a].opposable[g] <= by_theta[b].opposable[g] for g in FINGER_NAMES)
        # theta = 180 deg: every bin opposes every bin (itself included, angle >= 0), and every voxel of
        # either set holds at least one bin (it holds a position, hence a normal), so every shared voxel
        # is opposable: equality must hold, exactly
        full = by_theta[180]
        assert full.opposable == full.overlaps and full.z2p == full.z2o
    default = pair_terms(thumbs[THUMBS[0]], fingers[FINGERS[0]])  # the reference design at the default theta
    assert DEFAULT_OPPOSITION == math.radians(30.0)
    assert 0 < default.z2p < default.z2o  # opposition is a real restriction of the overlap
    assert any(0 < default.opposable[g] < default.overlaps[g] for g in FINGER_NAMES)


def test_reachability_index_is_the_mean_bin_fraction(paper_designs):
    thumbs, _ = paper_designs
    m = thumbs[THUMBS[0]]
    v = m.voxels
    want = sum(len(bits(r, v.bins)) for r in v.orientations) / (v.bins * len(v))
    assert math.isclose(m.reachability_index, want, rel_tol=1e-12)
    assert 0 < m.reachability_index <= 1


# ---------------------------------------------------------------------------- the accumulator's sparse path


def test_accumulator_sparse_path_equals_dense_path_and_a_dict(monkeypatch):
    """Random points and normals in several chunks: dense masks, sparse masks and a plain dict agree."""
    rng = np.random.default_rng(8)
    b = bins_for(100)
    chunks = [(rng.uniform(0.0, 9.999, (n, 3)), random_directions(rng, n)) for n in (500, 1, 300, 0, 700)]
    lo, dims = np.array([-3, 2, 5]), np.array([10, 10, 10])
    dense = VoxelAccumulator(lo, dims, 0.5, bins=b)
    monkeypatch.setattr(voxels_module, "DENSE_LIMIT", 10)
    sparse = VoxelAccumulator(lo, dims, 0.5, bins=b)
    assert dense.dense and not sparse.dense and sparse.masks is None
    want: dict[tuple[int, int, int], set[int]] = {}
    centres = lattice(100)
    for pts, nrm in chunks:
        dense.add(pts, nrm)
        sparse.add(pts, nrm)
        best, _, _ = brute_bins(nrm, centres)
        for p, bb in zip(pts, best):
            want.setdefault(tuple(int(x) for x in np.floor(p).astype(int) + lo), set()).add(int(bb))
    d, s = dense.result(), sparse.result()
    assert d.same_orientations(s)
    assert _as_dict(s) == want
    empty = VoxelAccumulator(lo, dims, 0.5, bins=b).result()
    assert len(empty) == 0 and empty.orientations.shape == (0, 2) and empty.bins == 100
    with pytest.raises(InvalidParameterError, match="needs the normals"):
        sparse.add(chunks[0][0])


@pytest.mark.parametrize("engine", ["compiled", "numpy"])
def test_sparse_bounds_give_the_dense_masks(paper_hand, monkeypatch, engine):
    settings = Sampling.paper(engine=engine, thumb_step=math.radians(15), bins=65)
    dense = evaluate_chain(paper_hand, "thumb", settings).voxels
    monkeypatch.setattr(voxels_module, "DENSE_LIMIT", 0)
    sparse = evaluate_chain(paper_hand, "thumb", settings).voxels
    assert sparse.same_orientations(dense)
    _check_masks(sparse, 65)


# ---------------------------------------------------------------------------- memory accounting


def test_binned_pass_stays_within_its_memory_estimate(paper_hand):
    chain = paper_hand.chain("thumb")
    grid = JointGrid.for_chain(chain, math.radians(15))
    kin = ChainKinematics(paper_hand.model, chain, grid)
    _ = kin.parts  # the kinematics are budgeted on their own
    lo, hi = kin.position_bounds()
    b = bins_for(1024)
    tracemalloc.start()
    try:
        acc = VoxelAccumulator.for_bounds(lo, hi, 0.05, configurations=grid.size, bins=b)
        compiled.fill_voxels(kin, acc, VOXEL_EPS)
        acc.result()
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    estimate = voxel_bytes(int(np.prod(acc.dims)), grid.size, dense=True, words=b.words)
    assert peak <= estimate


def test_large_bounds_or_their_bits_and_give_the_flag_path_masks(paper_hand, monkeypatch):
    """Bounds whose flag array would pass FLAG_LIMIT take the serial OR kernel: the same masks."""
    from hand_design.engines import EngineGrids, EngineOptions, evaluate

    chain = paper_hand.chain("thumb")
    grid = JointGrid.for_chain(chain, math.radians(15))
    grids, options = EngineGrids(grid, grid, grid, True), EngineOptions(0.05, VOXEL_EPS, bins=bins_for(64))
    flags = evaluate("compiled", paper_hand.model, chain, grids, options).voxels
    monkeypatch.setattr(compiled, "FLAG_LIMIT", 0)
    ored = evaluate("compiled", paper_hand.model, chain, grids, options).voxels
    assert ored.same_orientations(flags) and ored.orientations is not None and ored.orientations.any()
