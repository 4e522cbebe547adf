"""Numba kernels of the compiled engine (import them through :mod:`hand_design.engines.compiled`).

Each ``*_parallel`` / ``*_serial`` pair shares its per-placement body (``prange`` or ``range`` over the outer
placements). Per-placement sums land in an array the caller reduces, so results do not depend on the number
of threads; the arithmetic (operation order, no fast-math) is the numpy engine's.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from ._collide import pair_keep_parallel, pair_keep_serial  # noqa: F401  (reached through _compiled)


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _occupy(x, y, z, rot, trans, b, dims, occ, idx, keep, masked):
    """Mark the voxel of ``rot[b] @ (x, y, z)[n] + trans[b]`` for every n in ``occ`` (outside: its last byte).

    Two loops: voxel indices without branches (so they vectorise), then the stores. ``masked``: a point with
    ``keep[b, n] == 0`` is sent to the last byte too.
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
    for n in range(x.shape[0]):
        occ[idx[n]] = 1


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
def _measure(jac, m, rank):
    """Cauchy-Binet manipulability of one 3 x m Jacobian given as rows ``jac[a] = column a``."""
    total = 0.0
    if rank == 1:
        for a in range(m):
            total += jac[a, 0] * jac[a, 0] + jac[a, 1] * jac[a, 1] + jac[a, 2] * jac[a, 2]
    elif rank == 2:
        for a in range(m):
            for b in range(a + 1, m):
                cx = jac[a, 1] * jac[b, 2] - jac[a, 2] * jac[b, 1]
                cy = jac[a, 2] * jac[b, 0] - jac[a, 0] * jac[b, 2]
                cz = jac[a, 0] * jac[b, 1] - jac[a, 1] * jac[b, 0]
                total += cx * cx + cy * cy + cz * cz
    elif rank == 3:
        for b in range(1, m):
            for c in range(b + 1, m):
                cx = jac[b, 1] * jac[c, 2] - jac[b, 2] * jac[c, 1]
                cy = jac[b, 2] * jac[c, 0] - jac[b, 0] * jac[c, 2]
                cz = jac[b, 0] * jac[c, 1] - jac[b, 1] * jac[c, 0]
                for a in range(b):
                    d = jac[a, 0] * cx + jac[a, 1] * cy + jac[a, 2] * cz
                    total += d * d
    return np.sqrt(total)


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _jacobian_block(b, inner_pts, inner_cols, ax, lin, org, col_axes, rank, distal, want_w, want_s, jac, keep, masked):
    """Sums over the inner points of outer placement ``b``: (sum of the measure, sum of the distal norm).

    ``masked``: only over the points with ``keep[b, n] != 0``, each weighted by it.
    """
    m = jac.shape[0]
    c = inner_cols.shape[1]
    k = m - c
    outer = ax.shape[1]
    # Neumaier-compensated sums: tens of thousands of near-equal terms would otherwise drift ~1e-12
    sw, cw = 0.0, 0.0
    ss, cs = 0.0, 0.0
    for n in range(inner_pts.shape[0]):
        weight = 1.0
        if masked:
            weight = keep[b, n]
            if weight == 0:
                continue
        px, py, pz = inner_pts[n, 0], inner_pts[n, 1], inner_pts[n, 2]
        for q in range(k):
            jac[q, 0] = 0.0
            jac[q, 1] = 0.0
            jac[q, 2] = 0.0
        for e in range(outer):
            rx, ry, rz = px - org[b, e, 0], py - org[b, e, 1], pz - org[b, e, 2]
            ux, uy, uz = ax[b, e, 0], ax[b, e, 1], ax[b, e, 2]
            a = col_axes[e]
            jac[a, 0] += lin[b, e, 0] + (uy * rz - uz * ry)
            jac[a, 1] += lin[b, e, 1] + (uz * rx - ux * rz)
            jac[a, 2] += lin[b, e, 2] + (ux * ry - uy * rx)
        for q in range(c):
            jac[k + q, 0] = inner_cols[n, q, 0]
            jac[k + q, 1] = inner_cols[n, q, 1]
            jac[k + q, 2] = inner_cols[n, q, 2]
        if want_w:
            sw, cw = _add(sw, cw, _measure(jac, m, rank) * weight)
        if want_s:
            dx, dy, dz = jac[distal, 0], jac[distal, 1], jac[distal, 2]
            ss, cs = _add(ss, cs, np.sqrt(dx * dx + dy * dy + dz * dz) * weight)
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


@nb.njit(parallel=True, cache=True, nogil=True, error_model="numpy")
def jacobian_sums_parallel(
    inner_pts, inner_cols, ax, lin, org, col_axes, m, rank, distal, want_w, want_s, out, keep, masked
):
    """Per outer placement b: ``out[b] = (sum of the measure, sum of the distal column norm)`` over the inner points.

    Outer column ``e`` (``lin[b, e] + ax[b, e] x (p - org[b, e])``, frame F) adds to Jacobian column ``col_axes[e]``.
    """
    for b in nb.prange(ax.shape[0]):
        jac = np.zeros((m, 3))
        sw, ss = _jacobian_block(
            b, inner_pts, inner_cols, ax, lin, org, col_axes, rank, distal, want_w, want_s, jac, keep, masked
        )
        out[b, 0] = sw
        out[b, 1] = ss


@nb.njit(cache=True, nogil=True, error_model="numpy")
def jacobian_sums_serial(
    inner_pts, inner_cols, ax, lin, org, col_axes, m, rank, distal, want_w, want_s, out, keep, masked
):
    """:func:`jacobian_sums_parallel` on the calling thread."""
    jac = np.zeros((m, 3))
    for b in range(ax.shape[0]):
        sw, ss = _jacobian_block(
            b, inner_pts, inner_cols, ax, lin, org, col_axes, rank, distal, want_w, want_s, jac, keep, masked
        )
        out[b, 0] = sw
        out[b, 1] = ss


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _bin_of(nx, ny, nz, dirs, cells, offsets, cands):
    """The orientation bin of direction (nx, ny, nz): :meth:`OrientationBins.assign`, one direction."""
    ax, ay, az = abs(nx), abs(ny), abs(nz)
    if ax >= ay and ax >= az:
        axis, major, a, u, w = 0, nx, ax, ny, nz
    elif ay >= az:
        axis, major, a, u, w = 1, ny, ay, nz, nx
    else:
        axis, major, a, u, w = 2, nz, az, nx, ny
    face = 2 * axis + (1 if major < 0 else 0)
    scale = 1.0 / a if a > 0 else 0.0
    iu = np.int64((u * scale + 1.0) * 0.5 * cells)
    iw = np.int64((w * scale + 1.0) * 0.5 * cells)
    iu = min(max(iu, 0), cells - 1)
    iw = min(max(iw, 0), cells - 1)
    cell = (face * cells + iu) * cells + iw
    best = -np.inf if a > 0 else np.inf  # a zero vector keeps bin 0
    out = 0
    for k in range(offsets[cell], offsets[cell + 1]):
        j = cands[k]
        d = nx * dirs[j, 0] + ny * dirs[j, 1] + nz * dirs[j, 2]
        if d > best:
            best = d
            out = j
    return out


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _occupy_bins(x, y, z, unique, inverse, rot, trans, b, dims, occ, masks, idx, ubins, dirs, cells, offsets, cands,
                 keep, masked):  # fmt: skip
    """:func:`_occupy`, and a flag per (voxel, bin) of each point's normal ``rot[b] @ n`` in ``masks``.

    ``masks`` (voxels + 1, K) uint8 takes stores of 1, so threads may share it; each distinct inner normal
    ``unique[inverse[n]]`` is binned once per placement.
    """
    _occupy(x, y, z, rot, trans, b, dims, occ, idx, keep, masked)
    _bin_unique(unique, rot, b, ubins, dirs, cells, offsets, cands)
    for n in range(x.shape[0]):
        masks[idx[n], ubins[inverse[n]]] = 1


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _bin_unique(unique, rot, b, ubins, dirs, cells, offsets, cands):
    """``ubins[d]`` = the bin of ``rot[b] @ unique[d]`` for every distinct inner normal d."""
    r00, r01, r02 = rot[b, 0, 0], rot[b, 0, 1], rot[b, 0, 2]
    r10, r11, r12 = rot[b, 1, 0], rot[b, 1, 1], rot[b, 1, 2]
    r20, r21, r22 = rot[b, 2, 0], rot[b, 2, 1], rot[b, 2, 2]
    for d in range(unique.shape[0]):
        nx, ny, nz = unique[d, 0], unique[d, 1], unique[d, 2]
        u = nx * r00 + ny * r01 + nz * r02
        v = nx * r10 + ny * r11 + nz * r12
        w = nx * r20 + ny * r21 + nz * r22
        ubins[d] = _bin_of(u, v, w, dirs, cells, offsets, cands)


@nb.njit(parallel=True, cache=True, nogil=True, error_model="numpy")
def occupancy_bins_parallel(
    inner, unique, inverse, rot, trans, dims, occ, masks, dirs, cells, offsets, cands, keep, masked
):
    """:func:`occupancy_parallel` and each voxel's orientation bins as flags ``masks`` (voxels + 1, K) uint8."""
    x, y, z = inner[:, 0].copy(), inner[:, 1].copy(), inner[:, 2].copy()
    for b in nb.prange(rot.shape[0]):
        idx = np.empty(x.shape[0], np.int64)
        ubins = np.empty(unique.shape[0], np.int64)
        _occupy_bins(
            x, y, z, unique, inverse, rot, trans, b, dims, occ, masks, idx, ubins, dirs, cells, offsets,
            cands, keep, masked,
        )  # fmt: skip


@nb.njit(cache=True, nogil=True, error_model="numpy")
def occupancy_bins_serial(
    inner, unique, inverse, rot, trans, dims, occ, masks, dirs, cells, offsets, cands, keep, masked
):
    """:func:`occupancy_bins_parallel` on the calling thread."""
    x, y, z = inner[:, 0].copy(), inner[:, 1].copy(), inner[:, 2].copy()
    idx = np.empty(x.shape[0], np.int64)
    ubins = np.empty(unique.shape[0], np.int64)
    for b in range(rot.shape[0]):
        _occupy_bins(
            x, y, z, unique, inverse, rot, trans, b, dims, occ, masks, idx, ubins, dirs, cells, offsets,
            cands, keep, masked,
        )  # fmt: skip


@nb.njit(cache=True, nogil=True, error_model="numpy")
def occupancy_bins_or_serial(
    inner, unique, inverse, rot, trans, dims, occ, masks, dirs, cells, offsets, cands, keep, masked
):
    """:func:`occupancy_bins_serial`, ORing bits into ``masks`` (voxels + 1, words) uint64 on one thread."""
    x, y, z = inner[:, 0].copy(), inner[:, 1].copy(), inner[:, 2].copy()
    idx = np.empty(x.shape[0], np.int64)
    ubins = np.empty(unique.shape[0], np.int64)
    one = np.uint64(1)
    for b in range(rot.shape[0]):
        _occupy(x, y, z, rot, trans, b, dims, occ, idx, keep, masked)
        _bin_unique(unique, rot, b, ubins, dirs, cells, offsets, cands)
        for n in range(x.shape[0]):
            k = ubins[inverse[n]]
            masks[idx[n], k >> 6] |= one << np.uint64(k & 63)
