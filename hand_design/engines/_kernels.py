"""Numba kernels of the compiled engine (import them through :mod:`hand_design.engines.compiled`).

Each ``*_parallel`` / ``*_serial`` pair shares its per-placement body (``prange`` or ``range`` over the outer
placements). Per-placement sums land in an array the caller reduces, so results do not depend on the number
of threads; the arithmetic (operation order, no fast-math) is the numpy engine's.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from ._collide import fold_keep, pair_keep_parallel, pair_keep_serial  # noqa: F401  (reached through _compiled)


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _occupy(x, y, z, rot, trans, b, dims, occ, idx, keep, masked):
    """Mark the voxel of ``rot[b] @ (x, y, z)[n] + trans[b]`` for every n in ``occ`` (outside: its last byte)."""
    _voxel_indices(x, y, z, rot, trans, b, dims, idx, keep, masked)
    for n in range(x.shape[0]):
        occ[idx[n]] = 1


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _voxel_indices(x, y, z, rot, trans, b, dims, idx, keep, masked):
    """``idx[n]``: the voxel of ``rot[b] @ (x, y, z)[n] + trans[b]`` (C order; outside the bounds: one past the last).

    Without branches, so that the loop vectorises. ``masked``: a point with ``keep[b, n] == 0`` is outside too.
    """
    d0, d1, d2 = dims[0], dims[1], dims[2]
    f0, f1, f2 = float(d0), float(d1), float(d2)
    outside = d0 * d1 * d2
    r00, r01, r02 = rot[b, 0, 0], rot[b, 0, 1], rot[b, 0, 2]
    r10, r11, r12 = rot[b, 1, 0], rot[b, 1, 1], rot[b, 1, 2]
    r20, r21, r22 = rot[b, 2, 0], rot[b, 2, 1], rot[b, 2, 2]
    t0, t1, t2 = trans[b, 0], trans[b, 1], trans[b, 2]
    for n in range(x.shape[0]):
        u = x[n] * r00 + y[n] * r01 + z[n] * r02 + t0
        v = x[n] * r10 + y[n] * r11 + z[n] * r12 + t1
        w = x[n] * r20 + y[n] * r21 + z[n] * r22 + t2
        # within the bounds u, v, w >= 0, where truncation is floor; NaN fails every comparison
        inside = (u >= 0.0) & (u < f0) & (v >= 0.0) & (v < f1) & (w >= 0.0) & (w < f2)
        lin = (np.int64(u) * d1 + np.int64(v)) * d2 + np.int64(w)
        idx[n] = lin if inside else outside
    if masked:
        for n in range(x.shape[0]):
            if keep[b, n] == 0:
                idx[n] = outside


@nb.njit(parallel=True, cache=True, nogil=True, error_model="numpy")
def occupancy_parallel(inner, rot, trans, dims, occ, keep, masked):
    """Mark the voxel of ``R_b p_n + t_b`` for every (b, n) in the flat bitmap ``occ`` (C order, plus one)."""
    x, y, z = inner[:, 0].copy(), inner[:, 1].copy(), inner[:, 2].copy()
    for b in nb.prange(rot.shape[0]):
        idx = np.empty(x.shape[0], np.int64)
        _occupy(x, y, z, rot, trans, b, dims, occ, idx, keep, masked)


@nb.njit(cache=True, nogil=True, error_model="numpy")
def occupancy_serial(inner, rot, trans, dims, occ, keep, masked):
    """:func:`occupancy_parallel` on the calling thread."""
    x, y, z = inner[:, 0].copy(), inner[:, 1].copy(), inner[:, 2].copy()
    idx = np.empty(x.shape[0], np.int64)
    for b in range(rot.shape[0]):
        _occupy(x, y, z, rot, trans, b, dims, occ, idx, keep, masked)


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _measures(jac, count, rank, total, cross):
    """Cauchy-Binet manipulability ``total[n]`` of the first ``count`` Jacobians ``jac`` (m, 3, T) (row a: column a).

    Point by point in the one-Jacobian order of terms; the loops over the points vectorise (``cross`` (3, T): scratch).
    """
    m = jac.shape[0]
    total[:count] = 0.0
    if rank == 1:
        for a in range(m):
            for n in range(count):
                total[n] += jac[a, 0, n] * jac[a, 0, n] + jac[a, 1, n] * jac[a, 1, n] + jac[a, 2, n] * jac[a, 2, n]
    elif rank == 2 or rank == 3:
        for b in range(1 if rank == 3 else 0, m):
            for c in range(b + 1, m):
                for n in range(count):
                    cross[0, n] = jac[b, 1, n] * jac[c, 2, n] - jac[b, 2, n] * jac[c, 1, n]
                    cross[1, n] = jac[b, 2, n] * jac[c, 0, n] - jac[b, 0, n] * jac[c, 2, n]
                    cross[2, n] = jac[b, 0, n] * jac[c, 1, n] - jac[b, 1, n] * jac[c, 0, n]
                if rank == 2:
                    for n in range(count):
                        cx, cy, cz = cross[0, n], cross[1, n], cross[2, n]
                        total[n] += cx * cx + cy * cy + cz * cz
                    continue
                for a in range(b):  # the triple product of columns a < b < c
                    for n in range(count):
                        d = jac[a, 0, n] * cross[0, n] + jac[a, 1, n] * cross[1, n] + jac[a, 2, n] * cross[2, n]
                        total[n] += d * d
    for n in range(count):
        total[n] = np.sqrt(total[n])


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _jacobian_tile(b, lo, count, inner_pts, inner_cols, ax, lin, org, col_axes, jac):
    """``jac[:, :, t]`` (m, 3, T): the Jacobian of outer placement ``b`` at inner point ``lo + t``, ``t < count``."""
    m = jac.shape[0]
    k = m - inner_cols.shape[1]
    jac[:k, :, :count] = 0.0
    for e in range(ax.shape[1]):
        ox, oy, oz = org[b, e, 0], org[b, e, 1], org[b, e, 2]
        ux, uy, uz = ax[b, e, 0], ax[b, e, 1], ax[b, e, 2]
        l0, l1, l2 = lin[b, e, 0], lin[b, e, 1], lin[b, e, 2]
        a = col_axes[e]
        for t in range(count):
            rx, ry, rz = inner_pts[lo + t, 0] - ox, inner_pts[lo + t, 1] - oy, inner_pts[lo + t, 2] - oz
            jac[a, 0, t] += l0 + (uy * rz - uz * ry)
            jac[a, 1, t] += l1 + (uz * rx - ux * rz)
            jac[a, 2, t] += l2 + (ux * ry - uy * rx)
    for q in range(m - k):
        for i in range(3):
            for t in range(count):
                jac[k + q, i, t] = inner_cols[lo + t, q, i]


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _jacobian_block(b, inner_pts, inner_cols, ax, lin, org, col_axes, rank, distal, want_w, want_s, jac, scratch, keep,
                    masked):  # fmt: skip
    """Sums over the inner points of outer placement ``b``: (sum of the measure, sum of the distal norm).

    The points go by tiles of ``jac``'s (m, 3, T), ``scratch`` (5, T). ``masked``: only over the points with
    ``keep[b, n] != 0``, each weighted by it. Neumaier-compensated sums (plain ones of 1e4 terms drift ~1e-12).
    """
    tile = jac.shape[2]
    measure, norm = scratch[0], scratch[1]
    sw = cw = ss = cs = 0.0
    for lo in range(0, inner_pts.shape[0], tile):
        count = min(tile, inner_pts.shape[0] - lo)
        _jacobian_tile(b, lo, count, inner_pts, inner_cols, ax, lin, org, col_axes, jac)
        if want_w:
            _measures(jac, count, rank, measure, scratch[2:])
        if want_s:
            for t in range(count):
                dx, dy, dz = jac[distal, 0, t], jac[distal, 1, t], jac[distal, 2, t]
                norm[t] = np.sqrt(dx * dx + dy * dy + dz * dz)
        for t in range(count):
            weight = 1.0
            if masked:
                weight = keep[b, lo + t]
                if weight == 0:
                    continue
            if want_w:
                sw, cw = _add(sw, cw, measure[t] * weight)
            if want_s:
                ss, cs = _add(ss, cs, norm[t] * weight)
    return sw + cw, ss + cs


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _add(total, carry, x):
    """Neumaier's compensated step: (total + x, carry + the rounding error lost)."""
    t = total + x
    if abs(total) >= abs(x):
        carry += (total - t) + x
    else:
        carry += (x - t) + total
    return t, carry


#: Inner points per tile of the Jacobian kernels; ranges of outer placements the parallel one shares out.
_TILE, _CHUNKS = 256, 16


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _jacobian_range(lo, hi, inner_pts, inner_cols, ax, lin, org, col_axes, m, rank, distal, want_w, want_s, out, keep,
                    masked):  # fmt: skip
    """``out[b]`` for the outer placements ``lo <= b < hi`` (one set of scratch arrays for all of them)."""
    jac = np.empty((m, 3, _TILE))
    scratch = np.empty((5, _TILE))
    for b in range(lo, hi):
        out[b, 0], out[b, 1] = _jacobian_block(
            b, inner_pts, inner_cols, ax, lin, org, col_axes, rank, distal, want_w, want_s, jac, scratch, keep, masked
        )


@nb.njit(parallel=True, cache=True, nogil=True, error_model="numpy")
def jacobian_sums_parallel(
    inner_pts, inner_cols, ax, lin, org, col_axes, m, rank, distal, want_w, want_s, out, keep, masked
):
    """Per outer placement b: ``out[b] = (sum of the measure, sum of the distal column norm)`` over the inner points.

    Outer column ``e`` (``lin[b, e] + ax[b, e] x (p - org[b, e])``, frame F) adds to Jacobian column ``col_axes[e]``.
    """
    count = ax.shape[0]
    chunks = min(count, _CHUNKS)
    for t in nb.prange(chunks):
        _jacobian_range(
            t * count // chunks, (t + 1) * count // chunks, inner_pts, inner_cols, ax, lin, org, col_axes, m, rank,
            distal, want_w, want_s, out, keep, masked,
        )  # fmt: skip


@nb.njit(cache=True, nogil=True, error_model="numpy")
def jacobian_sums_serial(
    inner_pts, inner_cols, ax, lin, org, col_axes, m, rank, distal, want_w, want_s, out, keep, masked
):
    """:func:`jacobian_sums_parallel` on the calling thread."""
    args = (ax, lin, org, col_axes, m, rank, distal, want_w, want_s, out, keep, masked)
    _jacobian_range(0, ax.shape[0], inner_pts, inner_cols, *args)


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _cube_cell(nx, ny, nz, cells):
    """The cube-map cell of direction (nx, ny, nz) (:func:`~hand_design.orientation.cube_cell`), without branches."""
    ax, ay, az = abs(nx), abs(ny), abs(nz)
    on_x = (ax >= ay) & (ax >= az)
    on_y = ay >= az
    a = ax if on_x else (ay if on_y else az)
    major = nx if on_x else (ny if on_y else nz)
    u = ny if on_x else (nz if on_y else nx)
    w = nz if on_x else (nx if on_y else ny)
    face = 2 * (0 if on_x else (1 if on_y else 2)) + (1 if major < 0 else 0)
    scale = 1.0 / a if a > 0 else 0.0
    iu = min(max(np.int64((u * scale + 1.0) * 0.5 * cells), 0), cells - 1)
    iw = min(max(np.int64((w * scale + 1.0) * 0.5 * cells), 0), cells - 1)
    return (face * cells + iu) * cells + iw


@nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _best_bin(nx, ny, nz, cell, dirs, offsets, cands):
    """The candidate of ``cell`` nearest direction (nx, ny, nz); a zero vector keeps bin 0."""
    best = -np.inf if (nx != 0) | (ny != 0) | (nz != 0) else np.inf
    out = 0
    for k in range(offsets[cell], offsets[cell + 1]):
        j = cands[k]
        d = nx * dirs[j, 0] + ny * dirs[j, 1] + nz * dirs[j, 2]
        if d > best:
            best = d
            out = j
    return out


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _bin_of(nx, ny, nz, dirs, cells, offsets, cands):
    """The orientation bin of direction (nx, ny, nz): :meth:`OrientationBins.assign`, one direction."""
    return _best_bin(nx, ny, nz, _cube_cell(nx, ny, nz, cells), dirs, offsets, cands)


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _occupy_bins(x, y, z, unique, inverse, rot, trans, b, dims, masks, idx, ubins, rotated, dirs, cells, offsets,
                 cands, keep, masked):  # fmt: skip
    """:func:`_occupy`'s voxel indices, and a flag per (voxel, bin) of each point's normal ``rot[b] @ n`` in ``masks``.

    ``masks`` (voxels + 1, K) uint8 takes stores of 1, so threads may share it; each distinct inner normal
    ``unique[inverse[n]]`` is binned once per placement (``ubins``, ``rotated``: :func:`_bin_unique`'s scratch).
    The voxels are marked after, from ``masks`` (:func:`_occupied_rows`).
    """
    _voxel_indices(x, y, z, rot, trans, b, dims, idx, keep, masked)
    _bin_unique(unique, rot, b, ubins, rotated, dirs, cells, offsets, cands)
    for n in range(x.shape[0]):
        masks[idx[n], ubins[inverse[n]]] = 1


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _bin_unique(unique, rot, b, ubins, rotated, dirs, cells, offsets, cands):
    """``ubins[d]`` = the bin of ``rot[b] @ unique[d]`` for every distinct inner normal d (``rotated`` (D, 3) scratch).

    Two passes: the rotated normals and their cube cells (no branches, so they vectorise), then the candidates.
    """
    r00, r01, r02 = rot[b, 0, 0], rot[b, 0, 1], rot[b, 0, 2]
    r10, r11, r12 = rot[b, 1, 0], rot[b, 1, 1], rot[b, 1, 2]
    r20, r21, r22 = rot[b, 2, 0], rot[b, 2, 1], rot[b, 2, 2]
    for d in range(unique.shape[0]):
        nx, ny, nz = unique[d, 0], unique[d, 1], unique[d, 2]
        u = nx * r00 + ny * r01 + nz * r02
        v = nx * r10 + ny * r11 + nz * r12
        w = nx * r20 + ny * r21 + nz * r22
        rotated[d, 0], rotated[d, 1], rotated[d, 2] = u, v, w
        ubins[d] = _cube_cell(u, v, w, cells)
    for d in range(unique.shape[0]):
        ubins[d] = _best_bin(rotated[d, 0], rotated[d, 1], rotated[d, 2], ubins[d], dirs, offsets, cands)


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _occupied_rows(masks, occ, lo, hi):
    """``occ[v] = 1`` for every row ``lo <= v < hi`` of ``masks`` holding a flag."""
    for v in range(lo, hi):
        for j in range(masks.shape[1]):
            if masks[v, j]:
                occ[v] = 1
                break


@nb.njit(parallel=True, cache=True, nogil=True, error_model="numpy")
def occupancy_bins_parallel(
    inner, unique, inverse, rot, trans, dims, occ, masks, dirs, cells, offsets, cands, keep, masked
):
    """:func:`occupancy_parallel` and each voxel's orientation bins as flags ``masks`` (voxels + 1, K) uint8.

    ``masks`` starts with no flags: a voxel is marked in ``occ`` when its row of ``masks`` holds one.
    """
    x, y, z = inner[:, 0].copy(), inner[:, 1].copy(), inner[:, 2].copy()
    for b in nb.prange(rot.shape[0]):
        idx = np.empty(x.shape[0], np.int64)
        ubins = np.empty(unique.shape[0], np.int64)
        rotated = np.empty((unique.shape[0], 3))
        _occupy_bins(
            x, y, z, unique, inverse, rot, trans, b, dims, masks, idx, ubins, rotated, dirs, cells, offsets,
            cands, keep, masked,
        )  # fmt: skip
    rows = 4096
    for c in nb.prange((masks.shape[0] + rows - 1) // rows):
        _occupied_rows(masks, occ, c * rows, min((c + 1) * rows, masks.shape[0]))


@nb.njit(cache=True, nogil=True, error_model="numpy")
def occupancy_bins_serial(
    inner, unique, inverse, rot, trans, dims, occ, masks, dirs, cells, offsets, cands, keep, masked
):
    """:func:`occupancy_bins_parallel` on the calling thread."""
    x, y, z = inner[:, 0].copy(), inner[:, 1].copy(), inner[:, 2].copy()
    idx = np.empty(x.shape[0], np.int64)
    ubins = np.empty(unique.shape[0], np.int64)
    rotated = np.empty((unique.shape[0], 3))
    for b in range(rot.shape[0]):
        _occupy_bins(
            x, y, z, unique, inverse, rot, trans, b, dims, masks, idx, ubins, rotated, dirs, cells, offsets,
            cands, keep, masked,
        )  # fmt: skip
    _occupied_rows(masks, occ, 0, masks.shape[0])


@nb.njit(cache=True, nogil=True, error_model="numpy")
def occupancy_bins_or_serial(
    inner, unique, inverse, rot, trans, dims, occ, masks, dirs, cells, offsets, cands, keep, masked
):
    """:func:`occupancy_bins_serial`, ORing bits into ``masks`` (voxels + 1, words) uint64 on one thread."""
    x, y, z = inner[:, 0].copy(), inner[:, 1].copy(), inner[:, 2].copy()
    idx = np.empty(x.shape[0], np.int64)
    ubins = np.empty(unique.shape[0], np.int64)
    rotated = np.empty((unique.shape[0], 3))
    one = np.uint64(1)
    for b in range(rot.shape[0]):
        _occupy(x, y, z, rot, trans, b, dims, occ, idx, keep, masked)
        _bin_unique(unique, rot, b, ubins, rotated, dirs, cells, offsets, cands)
        for n in range(x.shape[0]):
            k = ubins[inverse[n]]
            masks[idx[n], k >> 6] |= one << np.uint64(k & 63)


@nb.njit(cache=True, nogil=True)
def _mix(h):
    """MurmurHash3's 64-bit finaliser: every bit of ``h`` reaches every bit of the result."""
    s = np.uint64(33)
    h = (h ^ (h >> s)) * np.uint64(0xFF51AFD7ED558CCD)
    h = (h ^ (h >> s)) * np.uint64(0xC4CEB9FE1A85EC53)
    return h ^ (h >> s)


@nb.njit(cache=True, nogil=True)
def _slot(bits, i, mask):
    """The hash of row ``i`` of ``bits`` (N, 3) uint64, masked to a slot."""
    return np.int64(_mix(bits[i, 0] ^ _mix(bits[i, 1] ^ _mix(bits[i, 2]))) & np.uint64(mask))


@nb.njit(cache=True, nogil=True)
def distinct_rows(a, bits, inverse):
    """The first row of each distinct row of ``a`` (N, 3) (first occurrences, in order); ``inverse[n]``: its number.

    Rows are equal as numbers (NaN equals nothing); ``bits`` is ``(a + 0.0)`` viewed as uint64 (equal rows hash alike).
    An open-addressing table of the groups, doubled when a quarter full.
    """
    first = np.empty(a.shape[0], np.int64)
    table = np.full(64, -1, np.int64)
    count = 0
    for i in range(a.shape[0]):
        mask = table.shape[0] - 1
        slot = _slot(bits, i, mask)
        while True:
            g = table[slot]
            if g < 0:
                table[slot] = count
                first[count] = i
                inverse[i] = count
                count += 1
                break
            j = first[g]
            if a[j, 0] == a[i, 0] and a[j, 1] == a[i, 1] and a[j, 2] == a[i, 2]:
                inverse[i] = g
                break
            slot = (slot + 1) & mask
        if 4 * count > table.shape[0]:
            table = np.full(2 * table.shape[0], -1, np.int64)
            mask = table.shape[0] - 1
            for g in range(count):
                slot = _slot(bits, first[g], mask)
                while table[slot] >= 0:
                    slot = (slot + 1) & mask
                table[slot] = g
    return first[:count]
