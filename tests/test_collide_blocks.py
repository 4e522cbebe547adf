"""The collision kernels' block culling and vectorised distances against plain loops written here.

``pair_keep_serial`` / ``pair_keep_parallel`` (hand_design.engines._collide) bound leaf cells of nearby
configurations (and groups of them) by capsules, skip those clear of every fixed stand-in and test the points of
the others in vectorised loops; box pairs go depth first over blocks of consecutive configurations. The
references here test every pair at every configuration: with segment distances computed independently in numpy
(the closest points among the interior critical point and the four end-to-segment projections), and with the
scalar segment distance ``seg_seg2``; the distances, bit for bit against Ericson's branches written here in Python
floats.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("numba")

SIZES = (9, 19)  # inner grid: a pivot turning on axis 0, the segment turning about it on axis 1 (as a phalanx)


def _rotation(axis, angle):
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def _chain(rng, moving=2):
    """Moving capsule ends (L, N, 2, 3) over the C-ordered inner grid ``SIZES`` and their radii; one a sphere."""
    a1, a2, lever = rng.normal(size=3), rng.normal(size=3), rng.normal(scale=0.05, size=3)
    local = rng.normal(scale=0.04, size=(moving, 2, 3))
    local[-1, 1] = local[-1, 0]  # a sphere
    ends = np.empty((moving, SIZES[0] * SIZES[1], 2, 3))
    for u, t1 in enumerate(np.linspace(-0.8, 0.8, SIZES[0])):
        r1 = _rotation(a1, t1)
        for v, t2 in enumerate(np.linspace(-1.2, 1.2, SIZES[1])):
            ends[:, u * SIZES[1] + v] = (r1 @ (lever[:, None] + _rotation(a2, t2) @ local.reshape(-1, 3).T)).T.reshape(
                moving, 2, 3
            )
    return ends, rng.uniform(0.005, 0.02, size=moving)


def _placements(rng, count):
    rot = np.stack([_rotation(rng.normal(size=3), rng.uniform(-0.4, 0.4)) for _ in range(count)])
    return rot, rng.normal(scale=0.03, size=(count, 3))


def _unplace(rot, trans, points):
    """``rot^T (p - trans)`` per point, in the order of operations of the kernels (elementwise: no fused products)."""
    d = points - trans
    return np.stack([rot[0, k] * d[..., 0] + rot[1, k] * d[..., 1] + rot[2, k] * d[..., 2] for k in range(3)], axis=-1)


def _seg_dist2(p1, q1, p2, q2):
    """Squared distances between segments (..., 3), independently of Ericson's clamping: the smallest of the
    interior critical point (where both parameters fall inside) and the four end-to-segment projections.
    """

    def point_seg(x, p, q):
        d = q - p
        dd = (d * d).sum(-1)
        t = np.clip(np.where(dd > 0, ((x - p) * d).sum(-1) / np.where(dd > 0, dd, 1), 0), 0, 1)
        return ((p + t[..., None] * d - x) ** 2).sum(-1)

    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a, b, e = (d1 * d1).sum(-1), (d1 * d2).sum(-1), (d2 * d2).sum(-1)
    c, f = (d1 * r).sum(-1), (d2 * r).sum(-1)
    det = a * e - b * b
    ok = det > 1e-12 * np.maximum(a * e, 1e-300)
    safe = np.where(ok, det, 1.0)
    s, t = (b * f - c * e) / safe, (a * f - b * c) / safe
    inside = ok & (s >= 0) & (s <= 1) & (t >= 0) & (t <= 1)
    mid = ((p1 + s[..., None] * d1 - p2 - t[..., None] * d2) ** 2).sum(-1)
    best = np.minimum.reduce(
        [point_seg(p1, p2, q2), point_seg(q1, p2, q2), point_seg(p2, p1, q1), point_seg(q2, p1, q1)]
    )
    return np.where(inside, np.minimum(mid, best), best)


def _group(rng, fixed_count=3, boxes=0, placements=24):
    """A random group: (rot, trans, ends, radii, fixed, fr, bc, br, bh, pairs, blocks, kids, cells, sizes)."""
    from hand_design.engines.pair_groups import block_tree, leaf_cells

    ends, radii = _chain(rng)
    rot, trans = _placements(rng, placements)
    centre = rng.normal(scale=0.03, size=(fixed_count, 1, 3))
    fixed = centre + rng.normal(scale=0.04, size=(fixed_count, 2, 3))
    fixed[0, 1] = fixed[0, 0]  # a fixed sphere
    fr = rng.uniform(0.01, 0.03, size=fixed_count)
    pairs = [(i, j, 0) for i in range(len(radii)) for j in range(fixed_count)]
    bc = rng.normal(scale=0.05, size=(max(boxes, 1), 3))
    br = np.stack([np.linalg.qr(rng.normal(size=(3, 3)))[0] for _ in bc])
    bh = rng.uniform(0.005, 0.03, size=(len(bc), 3))
    pairs += [(i, k, 1) for i in range(len(radii)) for k in range(boxes)]
    blocks, kids = block_tree(SIZES)
    return [rot, trans, ends, radii, fixed, fr, bc, br, bh, np.array(pairs, dtype=np.int64), blocks, kids,
            *leaf_cells(SIZES, ends)]  # fmt: skip


def _cells(group):
    """The point indices of each leaf cell of ``group``, padding left out."""
    cells, sizes = group[12].reshape(-1, group[12].shape[2]), group[13].reshape(-1)
    return [cells[k, : sizes[k]] for k in range(len(sizes)) if sizes[k]]


def _reference(group, premask, scalar=False):
    """``premask`` and no pair colliding, testing every pair at every configuration."""
    from hand_design.engines._collide import seg_box2, seg_seg2

    rot, trans, ends, radii, fixed, fr, bc, br, bh, pairs = group[:10]
    keep = premask.copy()
    w = np.empty((3, 3))
    for b in range(len(rot)):
        seg_f = _unplace(rot[b], trans[b], fixed)
        box_c = _unplace(rot[b], trans[b], bc)
        box_r = np.stack([sum(rot[b][y, x] * br[:, y, :] for y in range(3)) for x in range(3)], axis=1)
        for i, j, kind in pairs:
            if kind == 0 and scalar:
                reach = radii[i] + fr[j] + 0.0
                hit = [seg_seg2(ends[i, n, 0], ends[i, n, 1], seg_f[j, 0], seg_f[j, 1], w) <= reach * reach
                       for n in range(ends.shape[1])]  # fmt: skip
            elif kind == 0:
                hit = _seg_dist2(ends[i, :, 0], ends[i, :, 1], seg_f[j, 0], seg_f[j, 1]) <= (radii[i] + fr[j]) ** 2
            else:
                hit = [seg_box2(ends[i, n, 0], ends[i, n, 1], box_c[j], box_r[j], bh[j], w) <= radii[i] ** 2
                       for n in range(ends.shape[1])]  # fmt: skip
            keep[b, np.asarray(hit, dtype=bool)] = 0
    return keep


def _kernels(group, premask):
    from hand_design.engines._collide import _pair_keep_parallel, pair_keep_parallel, pair_keep_serial

    out = []
    for run in (pair_keep_serial, pair_keep_parallel, _pair_keep_parallel):  # the last: threads, whatever the load
        keep = premask.copy()
        run(*[np.ascontiguousarray(a) for a in group], keep)
        out.append(keep)
    return out


@pytest.mark.parametrize("seed", range(4))
def test_masks_equal_every_pair_tested_at_every_configuration(seed):
    rng = np.random.default_rng(seed)
    group = _group(rng, boxes=1 if seed % 2 else 0)
    premask = (rng.random((len(group[0]), group[2].shape[1])) > 0.15).astype(np.uint8)  # earlier groups' masks
    expected = _reference(group, premask)
    assert 0.05 < 1 - expected.sum() / premask.sum() < 0.95  # collisions and free configurations both
    for got in _kernels(group, premask):
        np.testing.assert_array_equal(got, expected)
    if seed == 0:
        np.testing.assert_array_equal(_reference(group, premask, scalar=True), expected)


@pytest.mark.parametrize("boxes", [0, 1])
def test_few_placements_test_every_cell_unbounded(boxes):
    """At most FEW placements x capsule pairs (here 1 x 3, and 1 x 3 with a box): cells unbounded, same masks."""
    from hand_design.engines._collide import FEW

    rng = np.random.default_rng(3)
    group = _group(rng, boxes=boxes, placements=1)
    group[9] = group[9][group[9][:, 0] == 0]  # moving capsule 0 only: 3 capsule pairs
    assert len(group[0]) * int((group[9][:, 2] == 0).sum()) <= FEW
    premask = (rng.random((1, group[2].shape[1])) > 0.15).astype(np.uint8)
    expected = _reference(group, premask)
    assert 0 < expected.sum() < premask.sum()
    for got in _kernels(group, premask):
        np.testing.assert_array_equal(got, expected)


def _leaf_edge(group, rng, gap):
    """Place a fixed capsule (placement 0 is the identity) ``radii sum + gap`` beyond the end of the point of a leaf
    farthest from its leaf's mean end, across that direction, with the segment behind its end: the leaf's bounding
    capsule then clears it by less than its widening, and that one point collides (gap < 0) or not (gap > 0).
    Returns that point.
    """
    rot, trans, ends, radii, fixed, fr = group[:6]
    group[9] = group[9][group[9][:, 0] == 0]  # moving capsule 0 (a segment) only
    cells = _cells(group)
    while True:
        leaf = cells[rng.integers(len(cells))]
        pts = ends[0, leaf]
        dev = np.linalg.norm(pts - pts.mean(axis=0), axis=-1)
        n, e = np.unravel_index(np.argmax(dev), dev.shape)
        out = pts[n, e] - pts[:, e].mean(axis=0)
        out /= np.linalg.norm(out)
        if (pts[n, 1 - e] - pts[n, e]) @ out < 0:  # the segment lies behind its end: that end is the closest point
            break
    across = np.cross(out, pts[n, 1] - pts[n, 0])
    across /= np.linalg.norm(across)
    centre = pts[n, e] + out * (radii[0] + fr[1] + gap)
    rot[0], trans[0] = np.eye(3), 0.0
    fixed[1] = (centre - 0.01 * across, centre + 0.01 * across)
    fixed[[0, 2]] += 10.0  # far away
    return leaf[n]


@pytest.mark.parametrize("gap", [-1e-9, -1e-12, 1e-9])
def test_points_just_inside_a_leaf_bound_are_tested(gap):
    rng = np.random.default_rng(7)
    for trial in range(6):
        group = _group(rng, placements=2)
        point = _leaf_edge(group, rng, gap)
        premask = np.ones((2, group[2].shape[1]), dtype=np.uint8)
        expected = _reference(group, premask)
        assert expected[0, point] == (gap > 0), trial  # the construction: that end point collides iff gap < 0
        for got in _kernels(group, premask):
            np.testing.assert_array_equal(got, expected)
        np.testing.assert_array_equal(_reference(group, premask, scalar=True), expected)


def test_touching_capsules_collide_in_every_kernel():
    """Exactly touching capsules (dyadic coordinates: distances without rounding) count as colliding."""
    from hand_design.engines.pair_groups import block_tree, leaf_cells

    n = SIZES[0] * SIZES[1]
    ends = np.zeros((1, n, 2, 3))
    ends[0, :, 1, 0] = 0.5  # a segment along x from the origin
    ends[0, :, :, 1] = (np.arange(n) % 8 * 0.125)[:, None]  # shifted along y by 0, 1/8, ... 7/8
    fixed = np.array([[[0.25, 1.0, -1.0], [0.25, 1.0, 1.0]]])  # along z at y = 1
    blocks, kids = block_tree(SIZES)
    group = [np.eye(3)[None], np.zeros((1, 3)), ends, np.array([0.125]), fixed, np.array([0.125]),
             np.zeros((1, 3)), np.eye(3)[None], np.ones((1, 3)), np.array([[0, 0, 0]]), blocks, kids,
             *leaf_cells(SIZES, ends)]  # fmt: skip
    premask = np.ones((1, n), dtype=np.uint8)
    expected = (np.arange(n) % 8 * 0.125 < 0.75).astype(np.uint8)[None]  # free below y = 1 - 0.25
    np.testing.assert_array_equal(_reference(group, premask, scalar=True), expected)
    for got in _kernels(group, premask):
        np.testing.assert_array_equal(got, expected)


def _ericson2(p1, d1, p2, d2):
    """Squared distance between segments p1 p1 + d1 and p2 p2 + d2: Ericson's 5.1.9 with its branches, in Python
    floats (IEEE doubles, one rounding per operation, in the order written).
    """
    r = [p1[k] - p2[k] for k in range(3)]
    a = d1[0] * d1[0] + d1[1] * d1[1] + d1[2] * d1[2]
    e = d2[0] * d2[0] + d2[1] * d2[1] + d2[2] * d2[2]
    f = d2[0] * r[0] + d2[1] * r[1] + d2[2] * r[2]
    s = t = 0.0
    if a <= 1e-30 and e <= 1e-30:
        return r[0] * r[0] + r[1] * r[1] + r[2] * r[2]
    if a <= 1e-30:
        t = min(max(f / e, 0.0), 1.0)
    else:
        c = d1[0] * r[0] + d1[1] * r[1] + d1[2] * r[2]
        if e <= 1e-30:
            s = min(max(-c / a, 0.0), 1.0)
        else:
            b = d1[0] * d2[0] + d1[1] * d2[1] + d1[2] * d2[2]
            den = a * e - b * b
            s = min(max((b * f - c * e) / den, 0.0), 1.0) if den > 0.0 else 0.0
            t = (b * s + f) / e
            if t < 0.0:
                t, s = 0.0, min(max(-c / a, 0.0), 1.0)
            elif t > 1.0:
                t, s = 1.0, min(max((b - c) / a, 0.0), 1.0)
    x = [r[k] + d1[k] * s - d2[k] * t for k in range(3)]
    return x[0] * x[0] + x[1] * x[1] + x[2] * x[2]


def test_vectorised_distances_are_ericsons_bit_for_bit():
    from hand_design.engines._collide import _gaps, seg_seg2

    rng = np.random.default_rng(3)
    m = 4000
    p1, q1 = rng.normal(size=(2, m, 3))
    p1[:200] = q1[:200]  # points
    p1[200:400] = np.round(p1[200:400] * 4) / 4  # parallel and collinear, touching ends: dyadic
    q1[200:400] = p1[200:400] + np.array([0.5, 0.0, 0.0])
    q = np.array([[0.25, 0.0, 0.0], [1.25, 0.0, 0.0]])
    p1[400:500], q1[400:500] = q[0] + 1e-9 * rng.normal(size=(100, 3)), q[1] + 1e-9 * rng.normal(size=(100, 3))
    w = np.ascontiguousarray(np.concatenate([p1, q1 - p1], axis=1).T.reshape(6, -1, 8).transpose(1, 0, 2))
    for fixed in (q, np.array([q[0], q[0]]), np.array([[0.3, 0.2, -0.1], [0.3, 0.2 + 1e-16, -0.1]])):
        out = np.empty((m // 8, 8))
        _gaps(w, np.arange(m // 8)[::-1].copy(), m // 8, fixed, out)  # groups of 8 lanes, in reverse
        out = out[::-1].reshape(-1)
        expected = [_ericson2(p1[k], q1[k] - p1[k], fixed[0], fixed[1] - fixed[0]) for k in range(m)]
        np.testing.assert_array_equal(out, expected)
        np.testing.assert_array_equal([seg_seg2(p1[k], q1[k], fixed[0], fixed[1], None) for k in range(m)], expected)
        np.testing.assert_allclose(out, _seg_dist2(p1, q1, fixed[0], fixed[1]), rtol=1e-9, atol=1e-15)


def test_leaves_free_only_at_their_last_point_or_not_at_all():
    """Leaves with no free point are skipped; one free at its last point only is still tested."""
    rng = np.random.default_rng(7)
    group = _group(rng)
    premask = np.ones((len(group[0]), group[2].shape[1]), dtype=np.uint8)
    for k, cell in enumerate(_cells(group)):
        premask[:, cell if k % 2 else cell[:-1]] = 0  # odd cells: all taken; even cells: all but the last point
    expected = _reference(group, premask)
    assert 0 < expected.sum() < premask.sum()  # some last points collide, some stay free
    for got in _kernels(group, premask):
        np.testing.assert_array_equal(got, expected)


@pytest.mark.parametrize(("chunks", "serial"), [(3, True), (4, False)])
def test_fewer_than_four_chunks_of_placements_run_on_the_calling_thread(monkeypatch, chunks, serial):
    from hand_design.engines import _collide

    calls = []
    monkeypatch.setattr(_collide, "_busy", lambda: False)
    monkeypatch.setattr(_collide, "pair_keep_serial", lambda *args: calls.append(args[0].shape[0]))
    group = _group(np.random.default_rng(3), placements=chunks * _collide.CHUNK)
    keep = np.ones((len(group[0]), group[2].shape[1]), dtype=np.uint8)
    _collide.pair_keep_parallel(*group, keep)
    assert calls == ([chunks * _collide.CHUNK] if serial else [])
    if not serial:  # the threads ran: the mask is the reference's
        np.testing.assert_array_equal(keep, _reference(group, np.ones_like(keep)))
