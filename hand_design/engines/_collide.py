"""Numba kernels of the compiled engine's collision test: capsules against capsules and oriented boxes.

Per group of pairs (:class:`~hand_design.engines.pair_groups.PairGroup`: one moving link against stand-ins fixed in one
frame, over the grid axes of the joints between them): ``keep[b, n]`` is 1 where configuration (outer placement
b, inner point n) is free. Distances are exact for the stand-ins (segment-segment: Ericson 5.1.9; segment-box: the
convex piecewise quadratic minimised on each interval between its breakpoints). Capsule pairs are tested over leaf
cells (small boxes of the inner grid, chosen so that their capsules lie close together) in loops over groups of
lanes that LLVM vectorises (:func:`_gaps`), box pairs depth first over a tree of runs of points.
"""

from __future__ import annotations

import os

import numba as nb
import numpy as np


@nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def seg_seg2(p1, q1, p2, q2, w):
    """Squared distance between segments p1 q1 and p2 q2 (3-vectors); ``w`` unused (the signature of seg_box2)."""
    return _seg_seg2(p1[0], p1[1], p1[2], q1[0] - p1[0], q1[1] - p1[1], q1[2] - p1[2],
                     p2[0], p2[1], p2[2], q2[0] - p2[0], q2[1] - p2[1], q2[2] - p2[2])  # fmt: skip


@nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _seg_seg2(p1x, p1y, p1z, d1x, d1y, d1z, p2x, p2y, p2z, d2x, d2y, d2z):
    """Squared distance between segments p1 p1 + d1 and p2 p2 + d2 (Ericson 5.1.9), on scalars (in registers); its
    branches written as selects (the same results, up to the sign of zeros that are squared), so that loops over it
    vectorise.
    """  # noqa: D205
    rx, ry, rz = p1x - p2x, p1y - p2y, p1z - p2z
    a = d1x * d1x + d1y * d1y + d1z * d1z
    e = d2x * d2x + d2y * d2y + d2z * d2z
    f = d2x * rx + d2y * ry + d2z * rz
    c = d1x * rx + d1y * ry + d1z * rz
    b = d1x * d2x + d1y * d2y + d1z * d2z
    den = a * e - b * b
    da, de = a <= 1e-30, e <= 1e-30
    s = (b * f - c * e) / den
    s = 0.0 if da or not den > 0.0 else min(max(s, 0.0), 1.0)
    t = (b * s + f) / e
    below, above = t < 0.0, t > 1.0
    s2 = min(max(((b if above and not de else 0.0) - c) / a, 0.0), 1.0)
    s = s if da or not (below or above or de) else s2
    t = 0.0 if de or below else (1.0 if above else t)
    x = rx + d1x * s - d2x * t
    y = ry + d1y * s - d2y * t
    z = rz + d1z * s - d2z * t
    return x * x + y * y + z * z


@nb.njit(cache=True, nogil=True, error_model="numpy")
def seg_box2(p, q, centre, rot, half, w):
    """Squared distance from segment p q to the box (centre, rotation with the box axes as columns, half)."""
    a, d = w[0], w[1]
    for k in range(3):
        a[k] = (p[0] - centre[0]) * rot[0, k] + (p[1] - centre[1]) * rot[1, k] + (p[2] - centre[2]) * rot[2, k]
        d[k] = (q[0] - p[0]) * rot[0, k] + (q[1] - p[1]) * rot[1, k] + (q[2] - p[2]) * rot[2, k]
    knots = np.empty(8)
    knots[0] = 0.0
    count = 1
    for k in range(3):
        if d[k] != 0.0:
            for bound in (-half[k], half[k]):
                t = (bound - a[k]) / d[k]
                if 0.0 < t < 1.0:
                    knots[count] = t
                    count += 1
    knots[count] = 1.0
    count += 1
    for i in range(1, count):  # insertion sort of at most 8 knots
        x = knots[i]
        j = i - 1
        while j >= 0 and knots[j] > x:
            knots[j + 1] = knots[j]
            j -= 1
        knots[j + 1] = x
    best = np.inf
    for i in range(count - 1):
        lo, hi = knots[i], knots[i + 1]
        mid = 0.5 * (lo + hi)
        num = 0.0
        den = 0.0
        for k in range(3):
            x = a[k] + d[k] * mid
            if x < -half[k]:
                num += (-half[k] - a[k]) * d[k]
                den += d[k] * d[k]
            elif x > half[k]:
                num += (half[k] - a[k]) * d[k]
                den += d[k] * d[k]
        t = min(max(num / den, lo), hi) if den > 0.0 else lo
        dist = 0.0
        for k in range(3):
            x = a[k] + d[k] * t
            if x < -half[k]:
                dist += (x + half[k]) ** 2
            elif x > half[k]:
                dist += (x - half[k]) ** 2
        best = min(best, dist)
    return best


@nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _unplace(r, t, v, out):
    """``out = r^T (v - t)``."""
    for k in range(3):
        out[k] = r[0, k] * (v[0] - t[0]) + r[1, k] * (v[1] - t[1]) + r[2, k] * (v[2] - t[2])


#: Slack (m) of the block bounds: a block is skipped only when clear of the fixed stand-ins by more than rounding
#: (closest points of nearly parallel segments are off by ~1e-9 m; 1e-7 m costs nothing measurable),
#: so skipping never changes a point's exact test.
SLACK = 1e-7


#: The mean of an empty point set: farther from every stand-in than any reach.
FAR = 1e150


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _bounds(ends, blocks, idx, count):
    """Per moving capsule and point set (``blocks`` (T, 2): first point, end; or with T = 0, ``idx[s, :count[s]]``):
    the mean segment (L, T or S, 2, 3; at :data:`FAR` for no point) and the largest distance of an end from its
    mean end plus :data:`SLACK` (L, T or S): each capsule of the set lies within that distance of the mean
    segment's capsule.
    """  # noqa: D205
    tree = blocks.shape[0] > 0
    sets = blocks.shape[0] if tree else idx.shape[0]
    mean, dev = np.empty((ends.shape[0], sets, 2, 3)), np.zeros((ends.shape[0], sets))
    for i in range(ends.shape[0]):
        for s in range(sets):
            size = blocks[s, 1] - blocks[s, 0] if tree else count[s]
            mean[i, s] = FAR if size == 0 else 0.0
            for m in range(size):
                n = blocks[s, 0] + m if tree else idx[s, m]
                for e in range(2):
                    for x in range(3):
                        mean[i, s, e, x] += ends[i, n, e, x]
            mean[i, s] /= max(size, 1)
            far = 0.0  # the largest squared distance: one square root a set
            for m in range(size):
                n = blocks[s, 0] + m if tree else idx[s, m]
                for e in range(2):
                    d = 0.0
                    for x in range(3):
                        d += (ends[i, n, e, x] - mean[i, s, e, x]) ** 2
                    far = max(far, d)
            dev[i, s] = np.sqrt(far) + SLACK
    return mean, dev


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _box_hits(seg, n, extra, k, pairs, radii, box_c, box_r, bh):
    """Whether moving capsule ``seg[pairs[k, 0], n]`` grown by ``extra`` reaches pair k's box (not inlined: the
    capsule loops run several times faster without its array views).
    """  # noqa: D205
    i, j = pairs[k, 0], pairs[k, 1]
    reach = radii[i] + extra
    return seg_box2(seg[i, n, 0], seg[i, n, 1], box_c[j], box_r[j], bh[j], np.empty((3, 3))) <= reach * reach


@nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _near(mean, dev, blk, pairs, radii, box_c, box_r, bh, near, d):
    """``near[d + 1, k]``: box pair k is ``near[d, k]`` and block ``blk``'s bounding capsule reaches it; any is."""
    found = False
    for k in range(pairs.shape[0]):
        near[d + 1, k] = near[d, k] and _box_hits(mean, blk, dev[pairs[k, 0], blk], k, pairs, radii, box_c, box_r, bh)
        found |= near[d + 1, k]
    return found


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _box_row(b, rot, trans, ends, radii, bc, br, bh, pairs, blocks, kids, mean, dev, keep):
    """``keep[b, :]`` &= no box pair (``pairs``) collides at outer placement ``b``, depth first over the block tree
    ``blocks``, ``kids`` (``mean``, ``dev``: :func:`_bounds`).
    """  # noqa: D205
    r, t = rot[b], trans[b]
    box_c = np.empty((bc.shape[0], 3))
    box_r = np.empty((bc.shape[0], 3, 3))
    for j in range(bc.shape[0]):
        _unplace(r, t, bc[j], box_c[j])
        for x in range(3):
            for y in range(3):
                box_r[j, x, y] = r[0, x] * br[j, 0, y] + r[1, x] * br[j, 1, y] + r[2, x] * br[j, 2, y]
    depth, x = 1, 0
    while kids[x, 0] < kids[x, 1]:
        depth, x = depth + 1, kids[x, 0]
    near = np.ones((depth + 1, pairs.shape[0]), np.bool_)  # per depth: the pairs its block reaches
    if not _near(mean, dev, 0, pairs, radii, box_c, box_r, bh, near, 0):
        return
    node = np.zeros(depth, np.int64)  # depth-first over the tree: the next child at each depth
    node[0] = kids[0, 0]
    d = 0
    while d >= 0:
        parent = 0 if d == 0 else node[d - 1] - 1
        if node[d] >= kids[parent, 1]:
            d -= 1
            continue
        blk = node[d]
        node[d] += 1
        if not _near(mean, dev, blk, pairs, radii, box_c, box_r, bh, near, d + 1):
            continue
        if kids[blk, 0] < kids[blk, 1]:
            d += 1
            node[d] = kids[blk, 0]
            continue
        for n in range(blocks[blk, 0], blocks[blk, 1]):
            for k in range(pairs.shape[0]):
                if keep[b, n] and near[d + 2, k] and _box_hits(ends, n, 0.0, k, pairs, radii, box_c, box_r, bh):
                    keep[b, n] = 0


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _gaps(w, groups, count, q, out):
    """``out[k, m]``: :func:`_seg_seg2` between segment ``w[groups[k], :, m]`` (``w`` (G, 6, lanes): start,
    end - start) and segment ``q`` (2, 3), for k < ``count``.
    """  # noqa: D205
    p2x, p2y, p2z = q[0, 0], q[0, 1], q[0, 2]
    d2x, d2y, d2z = q[1, 0] - p2x, q[1, 1] - p2y, q[1, 2] - p2z
    for k in range(count):
        v, o = w[groups[k]], out[k]
        for m in range(w.shape[2]):  # a count known only at run time: LLVM vectorises it, not a constant one
            o[m] = _seg_seg2(v[0, m], v[1, m], v[2, m], v[3, m], v[4, m], v[5, m], p2x, p2y, p2z, d2x, d2y, d2z)


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _lanes(segs, idx, count):
    """Segments (L, M, 2, 3) in groups of lanes (L, G, 6, lanes): start, end - start (the operands of
    :func:`_gaps`) of segments ``idx[g, :count[g]]`` (``idx`` (G, lanes)), the rest of a group repeating its first.
    """  # noqa: D205
    out = np.empty((segs.shape[0], idx.shape[0], 6, idx.shape[1]))
    for i in range(segs.shape[0]):
        for g in range(idx.shape[0]):
            for m in range(idx.shape[1]):
                n = idx[g, m] if m < count[g] else idx[g, 0]
                for x in range(3):
                    out[i, g, x, m] = segs[i, n, 0, x]
                    out[i, g, 3 + x, m] = segs[i, n, 1, x] - segs[i, n, 0, x]
    return out


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _within(w, groups, count, q, base, dev, out, scratch):
    """The lanes ``g * lanes + m`` of the groups ``groups[:count]`` of ``w`` (:func:`_gaps`) within ``base`` +
    ``dev[lane]`` of segment ``q``, into ``out``; their count.
    """  # noqa: D205
    _gaps(w, groups, count, q, scratch)
    n = 0
    for k in range(count):
        for m in range(w.shape[2]):
            lane = groups[k] * w.shape[2] + m
            if lane < dev.shape[0] and scratch[k, m] <= (base + dev[lane]) ** 2:
                out[n] = lane
                n += 1
    return n


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _capsule_row(b, rot, trans, radii, fixed, fr, pairs, pre, keep, near, up, scratch, gap):
    """``keep[b, :]`` &= no capsule pair (``pairs[:caps]``) collides: each pair's groups of leaf cells bounded
    :data:`LANES` at once, then the cells of the near groups, then the points of the near cells with a free point,
    a cell per group of lanes (``pre``: see :func:`_prepare`; ``near``, ``up``, ``scratch``, ``gap``: scratch).
    """  # noqa: D205
    caps, cells, lmean, ldev, lpts, every, gmean, gdev = pre[2:]
    q = np.empty((2, 3))
    for k in range(caps):
        i, j = pairs[k, 0], pairs[k, 1]
        for e in range(2):
            _unplace(rot[b], trans[b], fixed[j, e], q[e])
        base = radii[i] + fr[j]
        count = _within(gmean[i], every, every.shape[0], q, base, gdev[i], up, scratch)  # groups of cells
        found = _within(lmean[i], up, count, q, base, ldev[i], near, scratch)  # their cells
        count = 0
        for m in range(found):  # those with a free point (earlier groups' masks leave whole cells)
            free = 0
            for n in range(cells.shape[1]):  # all lanes (a short cell repeats its first point): no branch
                free |= keep[b, cells[near[m], n]]
            near[count] = near[m]
            count += free != 0
        _gaps(lpts[i], near, count, q, gap)
        reach = base + 0.0
        for m in range(count):
            for n in range(cells.shape[1]):
                keep[b, cells[near[m], n]] &= gap[m, n] > reach * reach


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _rows(lo, hi, rot, trans, ends, radii, fixed, fr, bc, br, bh, pairs, blocks, kids, pre, keep):
    """``keep[b, :]`` for the outer placements ``lo <= b < hi`` (``pre``: :func:`_prepare`'s arrays)."""
    mean, dev, caps, cells = pre[:4]
    near, up = np.empty(cells.shape[0] + LANES, np.int64), np.empty(cells.shape[0] + LANES, np.int64)
    scratch, gap = np.empty((cells.shape[0], LANES)), np.empty(cells.shape)
    for b in range(lo, hi):
        _capsule_row(b, rot, trans, radii, fixed, fr, pairs, pre, keep, near, up, scratch, gap)
        if caps < pairs.shape[0]:
            _box_row(b, rot, trans, ends, radii, bc, br, bh, pairs[caps:], blocks, kids, mean, dev, keep)


#: Lanes of the groups of groups of cells bounded at once.
LANES = 8
#: Outer placements x capsule pairs up to which every cell is tested, unbounded (1 x 9,025 points: 0.21 vs 0.26 ms).
FEW = 4


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _prepare(ends, pairs, blocks, kids, cells, sizes, outer):
    """The block tree's bounds (:func:`_bounds`, for the box pairs), the count of capsule pairs, the cells (as
    points, one a row), their mean segments (as :func:`_lanes`, a group of cells a group of lanes) and widenings,
    their points (as :func:`_lanes`, a cell a group), the indices of the groups of :data:`LANES` groups of cells,
    and the groups' mean segments (as :func:`_lanes`) and widenings; with at most :data:`FEW` ``outer``
    placements x capsule pairs, infinite widenings (every cell near: bounds would cost more than they save).
    """  # noqa: D205
    caps = 0
    while caps < pairs.shape[0] and pairs[caps, 2] == 0:
        caps += 1
    mean, dev = _bounds(ends, blocks if caps < pairs.shape[0] else blocks[:0], kids[:0], kids[:0, 0])
    g, m, p = cells.shape
    flat, counts = cells.reshape(g * m, p), sizes.reshape(g * m)
    few = outer * caps <= FEW
    lm, ldev = _bounds(ends, blocks[:0], flat, counts * (not few))
    lmean = _lanes(lm, np.arange(g * m).reshape(g, m), np.full(g, m))
    members = np.empty((g, m * p), np.int64)  # the points of each group of cells
    total = np.zeros(g, np.int64)
    for k in range(g * m):
        for n in range(counts[k]):
            members[k // m, total[k // m] + n] = flat[k, n]
        total[k // m] += counts[k]
    gm, gdev = _bounds(ends, blocks[:0], members, total * (not few))
    if few:
        ldev[:], gdev[:] = np.inf, np.inf
    runs = np.minimum(np.arange(-(-g // LANES) * LANES).reshape(-1, LANES), g - 1)
    every = np.arange(runs.shape[0])
    gmean = _lanes(gm, runs, np.minimum(g - runs[:, 0], LANES))
    return mean, dev, caps, flat, lmean, ldev, _lanes(ends, flat, counts), every, gmean, gdev


@nb.njit(cache=True, nogil=True, error_model="numpy")
def fold_keep(dst, src):
    """``dst`` (A, M, B) &= ``src`` (A, B), broadcast over M (a mask is mostly 1: only its zeros are written)."""
    for a in range(dst.shape[0]):
        for b in range(dst.shape[2]):
            if src[a, b] == 0:
                dst[a, :, b] = 0


#: Outer placements per chunk of the parallel loop; chunks go to whichever thread is free (a busy core holds back
#: only its own chunk).
CHUNK = 16


@nb.njit(parallel=True, cache=True, nogil=True, error_model="numpy")
def _pair_keep_parallel(rot, trans, ends, radii, fixed, fr, bc, br, bh, pairs, blocks, kids, cells, sizes, keep):
    pre = _prepare(ends, pairs, blocks, kids, cells, sizes, rot.shape[0])
    for c in nb.prange((rot.shape[0] + CHUNK - 1) // CHUNK):
        lo = c * CHUNK
        _rows(lo, min(lo + CHUNK, rot.shape[0]), rot, trans, ends, radii, fixed, fr, bc, br, bh, pairs, blocks, kids,
              pre, keep)  # fmt: skip


def _busy() -> bool:
    """Whether less than half a core is idle, by the 1-minute load average (False where there is none).

    Measured on the 5 deg thumb's largest group (625 placements x 9025 points, 2 cores): at load 0.7 the threads
    take 21 ms against 27 ms on one; at load 3.7 they take 39 ms against 28 ms (each thread waits for a core).
    """
    try:
        return os.getloadavg()[0] > (os.cpu_count() or 1) - 0.5
    except (AttributeError, OSError):
        return False


def pair_keep_parallel(*args: np.ndarray) -> None:
    """``keep[b, n]`` set to 0 where a pair of a :class:`~hand_design.engines.pair_groups.PairGroup` collides at (b, n).

    ``args``: moving capsules ``ends`` (L, N, 2, 3), ``radii`` in frame F' per inner point n; fixed capsules
    ``fixed`` (J, 2, 3), ``fr`` and boxes ``bc``, ``br``, ``bh`` in the fixed frame, where F' is at ``rot[b]``,
    ``trans[b]``; ``pairs`` (moving, fixed, 0: capsule / 1: box), capsule pairs first; the block tree ``blocks``,
    ``kids`` (of the box tests) and the leaf cells ``cells`` (G, M <= LANES, P), ``sizes`` (G, M) of the capsule
    tests (:func:`~hand_design.engines.pair_groups.leaf_cells`); ``keep``. Only the points where ``keep`` is 1 are
    tested; a block or cell whose bounding capsule reaches no fixed stand-in is skipped. The chunks of outer
    placements are handed out one at a time; with fewer than four chunks (two threads would wait on the slower one,
    and waking them costs up to 5 ms on a loaded machine), or on a machine with less than half a core idle
    (:func:`_busy`), on the calling thread: threads would only take turns, at a cost.
    """
    if args[0].shape[0] < 4 * CHUNK or _busy():
        return pair_keep_serial(*args)
    old = nb.set_parallel_chunksize(1)
    try:
        _pair_keep_parallel(*args)
    finally:
        nb.set_parallel_chunksize(old)


@nb.njit(cache=True, nogil=True, error_model="numpy")
def pair_keep_serial(rot, trans, ends, radii, fixed, fr, bc, br, bh, pairs, blocks, kids, cells, sizes, keep):
    """:func:`pair_keep_parallel` on the calling thread."""
    pre = _prepare(ends, pairs, blocks, kids, cells, sizes, rot.shape[0])
    _rows(0, rot.shape[0], rot, trans, ends, radii, fixed, fr, bc, br, bh, pairs, blocks, kids, pre, keep)
