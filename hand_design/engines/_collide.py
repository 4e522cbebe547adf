"""Numba kernels of the compiled engine's collision test: capsules against capsules and oriented boxes.

Over the split composition: ``keep[b, n]`` is 1 where configuration (outer placement b, inner point n) is free.
Inner capsules are given in frame F per inner point, outer capsules in the base frame per outer placement, boxes
in the base frame. Distances are exact for the stand-ins (segment-segment: Ericson 5.1.9; segment-box: the
convex piecewise quadratic minimised on each interval between its breakpoints).
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@nb.njit(cache=True, nogil=True, error_model="numpy")
def seg_seg2(p1, q1, p2, q2, w):
    """Squared distance between segments p1 q1 and p2 q2 (3-vectors); ``w`` (3, 3) scratch."""
    d1, d2, r = w[0], w[1], w[2]
    for k in range(3):
        d1[k] = q1[k] - p1[k]
        d2[k] = q2[k] - p2[k]
        r[k] = p1[k] - p2[k]
    a, e, f = _dot(d1, d1), _dot(d2, d2), _dot(d2, r)
    s = 0.0
    t = 0.0
    if a <= 1e-30 and e <= 1e-30:
        return _dot(r, r)
    if a <= 1e-30:
        t = min(max(f / e, 0.0), 1.0)
    else:
        c = _dot(d1, r)
        if e <= 1e-30:
            s = min(max(-c / a, 0.0), 1.0)
        else:
            b = _dot(d1, d2)
            den = a * e - b * b
            s = min(max((b * f - c * e) / den, 0.0), 1.0) if den > 0.0 else 0.0
            t = (b * s + f) / e
            if t < 0.0:
                t = 0.0
                s = min(max(-c / a, 0.0), 1.0)
            elif t > 1.0:
                t = 1.0
                s = min(max((b - c) / a, 0.0), 1.0)
    total = 0.0
    for k in range(3):
        x = r[k] + d1[k] * s - d2[k] * t
        total += x * x
    return total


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


#: Inner points per bounding sphere: a block whose spheres reach nothing at a placement skips its points' tests.
BLOCK = 32


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _row(b, rot, trans, ie, ir, centres, radii, oe, orad, bc, br, bh, ii_ok, io, oo, pi, po, keep):
    """``keep[b, :]`` for outer placement ``b`` (see :func:`collision_keep_parallel`)."""
    w = np.empty((3, 3))
    for k in range(oo.shape[0]):
        i, j = oo[k, 0], oo[k, 1]
        if seg_seg2(oe[i, b, 0], oe[i, b, 1], oe[j, b, 0], oe[j, b, 1], w) <= (orad[i] + orad[j]) ** 2:
            keep[b, :] = 0
            return
    for k in range(po.shape[0]):
        i, j = po[k, 0], po[k, 1]
        if seg_box2(oe[i, b, 0], oe[i, b, 1], bc[j], br[j], bh[j], w) <= orad[i] ** 2:
            keep[b, :] = 0
            return
    t = trans[b]
    r = rot[b]
    # everything in frame F at this placement: the inner capsules and their bounds are there already
    seg_f = np.empty((oe.shape[0], 2, 3))
    for j in range(oe.shape[0]):
        for e in range(2):
            _unplace(r, t, oe[j, b, e], seg_f[j, e])
    box_c = np.empty((bc.shape[0], 3))
    box_r = np.empty((bc.shape[0], 3, 3))
    for j in range(bc.shape[0]):
        _unplace(r, t, bc[j], box_c[j])
        for x in range(3):
            for y in range(3):
                box_r[j, x, y] = r[0, x] * br[j, 0, y] + r[1, x] * br[j, 1, y] + r[2, x] * br[j, 2, y]
    near_p = np.zeros(pi.shape[0], np.bool_)  # the pairs a block's bounding spheres reach at this placement
    near_o = np.zeros(io.shape[0], np.bool_)
    n_in = ie.shape[1]
    for blk in range(centres.shape[1]):
        lo, hi = blk * BLOCK, min(n_in, (blk + 1) * BLOCK)
        any_near = False
        for k in range(pi.shape[0]):
            i, j = pi[k, 0], pi[k, 1]
            c = centres[i, blk]
            near_p[k] = seg_box2(c, c, box_c[j], box_r[j], bh[j], w) <= radii[i, blk] ** 2
            any_near |= near_p[k]
        for k in range(io.shape[0]):
            i, j = io[k, 0], io[k, 1]
            c = centres[i, blk]
            near_o[k] = seg_seg2(c, c, seg_f[j, 0], seg_f[j, 1], w) <= (radii[i, blk] + orad[j]) ** 2
            any_near |= near_o[k]
        for n in range(lo, hi):
            ok = ii_ok[n]
            if ok and any_near:
                for k in range(pi.shape[0]):
                    i, j = pi[k, 0], pi[k, 1]
                    if near_p[k] and seg_box2(ie[i, n, 0], ie[i, n, 1], box_c[j], box_r[j], bh[j], w) <= ir[i] ** 2:
                        ok = 0
                        break
                if ok:
                    for k in range(io.shape[0]):
                        i, j = io[k, 0], io[k, 1]
                        if (
                            near_o[k]
                            and seg_seg2(ie[i, n, 0], ie[i, n, 1], seg_f[j, 0], seg_f[j, 1], w)
                            <= (ir[i] + orad[j]) ** 2
                        ):
                            ok = 0
                            break
            keep[b, n] = ok


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _bounds(ie, ir):
    """Bounding spheres (centres (L, K, 3), radii (L, K)) of each inner capsule over blocks of :data:`BLOCK` points."""
    count = (ie.shape[1] + BLOCK - 1) // BLOCK
    centres = np.zeros((ie.shape[0], count, 3))
    radii = np.zeros((ie.shape[0], count))
    for i in range(ie.shape[0]):
        for blk in range(count):
            lo, hi = blk * BLOCK, min(ie.shape[1], (blk + 1) * BLOCK)
            for n in range(lo, hi):
                for e in range(2):
                    centres[i, blk] += ie[i, n, e]
            centres[i, blk] /= 2 * (hi - lo)
            for n in range(lo, hi):
                for e in range(2):
                    d = ie[i, n, e] - centres[i, blk]
                    radii[i, blk] = max(radii[i, blk], np.sqrt(_dot(d, d)))
            radii[i, blk] += ir[i]
    return centres, radii


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _inner_ok(ie, ir, ii):
    """1 where no pair ``ii`` of inner capsules collides (independent of the outer placement)."""
    ok = np.ones(ie.shape[1], np.uint8)
    w = np.empty((3, 3))
    for n in range(ie.shape[1]):
        for k in range(ii.shape[0]):
            i, j = ii[k, 0], ii[k, 1]
            if seg_seg2(ie[i, n, 0], ie[i, n, 1], ie[j, n, 0], ie[j, n, 1], w) <= (ir[i] + ir[j]) ** 2:
                ok[n] = 0
                break
    return ok


@nb.njit(parallel=True, cache=True, nogil=True, error_model="numpy")
def collision_keep_parallel(rot, trans, ie, ir, oe, orad, bc, br, bh, ii, io, oo, pi, po, keep):
    """``keep[b, n]`` = 1 where no tested pair of stand-ins collides at configuration (b, n).

    ``ie`` (L_in, N, 2, 3), ``ir``: inner capsules in frame F; ``oe`` (L_out, B, 2, 3), ``orad``: outer capsules in
    the base frame; ``bc``, ``br``, ``bh``: boxes; pairs ``ii`` (inner, inner), ``io`` (inner, outer), ``oo``
    (outer, outer), ``pi`` (inner, box), ``po`` (outer, box), each (K, 2) int64.
    """
    ii_ok = _inner_ok(ie, ir, ii)
    centres, radii = _bounds(ie, ir)
    for b in nb.prange(rot.shape[0]):
        _row(b, rot, trans, ie, ir, centres, radii, oe, orad, bc, br, bh, ii_ok, io, oo, pi, po, keep)


@nb.njit(cache=True, nogil=True, error_model="numpy")
def collision_keep_serial(rot, trans, ie, ir, oe, orad, bc, br, bh, ii, io, oo, pi, po, keep):
    """:func:`collision_keep_parallel` on the calling thread."""
    ii_ok = _inner_ok(ie, ir, ii)
    centres, radii = _bounds(ie, ir)
    for b in range(rot.shape[0]):
        _row(b, rot, trans, ie, ir, centres, radii, oe, orad, bc, br, bh, ii_ok, io, oo, pi, po, keep)
