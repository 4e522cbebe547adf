"""Orientation bins: the sphere of pad-normal directions in K bins, and which bins oppose which.

See docs/method.md, "Opposition-aware dexterity": Fibonacci-lattice bin centres, a cube map whose cells list
the only bins that can be nearest (exactly the brute-force nearest centre), bin masks of uint64 words.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from .exceptions import InvalidParameterError
from .voxels import VoxelSet

#: Default number of bins (one uint64 word per voxel).
DEFAULT_BINS = 64
#: Largest number of bins (16 words per voxel).
MAX_BINS = 1024
#: Default opposition tolerance theta [rad]: pads oppose when their normals are at least 180 - 30 deg apart.
DEFAULT_OPPOSITION = math.radians(30.0)
#: Cube-map cells per face edge.
CUBE_CELLS = 64


def check_bins(count: object) -> int:
    """``count`` as an int, or an :class:`InvalidParameterError` unless a whole number in [2, MAX_BINS]."""
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or not 2 <= int(count) <= MAX_BINS:
        raise InvalidParameterError(
            f"orientation bins {count!r} must be a whole number in [2, {MAX_BINS}]", name="bins", value=count
        )
    return int(count)


def check_opposition(angle: object) -> float:
    """``angle`` [rad] as a float, or an error unless finite and in [0, pi]."""
    if isinstance(angle, bool) or not isinstance(angle, (int, float)) or not (0.0 <= float(angle) <= math.pi):
        raise InvalidParameterError(
            f"opposition tolerance {angle!r} rad must be in [0, pi] (0 to 180 deg)", name="opposition", value=angle
        )
    return float(angle)


def fibonacci_directions(count: int) -> np.ndarray:
    """``count`` unit vectors (count, 3) of the Fibonacci lattice: z_i = 1 - (2i + 1)/count, golden-angle longitudes."""
    i = np.arange(count, dtype=np.float64)
    z = 1.0 - (2.0 * i + 1.0) / count
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    phi = i * (math.pi * (3.0 - math.sqrt(5.0)))
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def words(count: int) -> int:
    """uint64 words of a mask of ``count`` bins."""
    return (count + 63) // 64


def cube_cell(v: np.ndarray, cells: int) -> np.ndarray:
    """Cube-map cell index of directions (N, 3): ``face * cells^2 + row * cells + col`` (face 0..5 = +x, -x, ...)."""
    a = np.abs(v)
    axis = np.argmax(a, axis=1)  # ties to the lowest axis, as the kernel does
    rows = np.arange(len(v))
    face = 2 * axis + (v[rows, axis] < 0)
    scale = np.where(a[rows, axis] > 0, 1.0 / np.where(a[rows, axis] > 0, a[rows, axis], 1.0), 0.0)
    iu, iw = (
        np.clip(((v[rows, (axis + k) % 3] * scale + 1.0) * 0.5 * cells).astype(np.int64), 0, cells - 1) for k in (1, 2)
    )
    return (face * cells + iu) * cells + iw


def _cell_directions(cells: int) -> tuple[np.ndarray, np.ndarray]:
    """Centres (6 c^2, 3) and corners (6 c^2, 4, 3) of every cube-map cell, as unit vectors (face, row, col order)."""
    edges = np.linspace(-1.0, 1.0, cells + 1)
    mids = 0.5 * (edges[:-1] + edges[1:])
    grid_u, grid_w = np.meshgrid(np.arange(cells), np.arange(cells), indexing="ij")
    iu, iw = grid_u.ravel(), grid_w.ravel()
    centres, corners = [], []
    for face in range(6):
        axis, sign = face // 2, -1.0 if face % 2 else 1.0
        u_axis, w_axis = (axis + 1) % 3, (axis + 2) % 3
        c = np.zeros((len(iu), 3))
        c[:, axis], c[:, u_axis], c[:, w_axis] = sign, mids[iu], mids[iw]
        centres.append(c)
        k = np.zeros((len(iu), 4, 3))
        for q, (du, dw) in enumerate(((0, 0), (0, 1), (1, 0), (1, 1))):
            k[:, q, axis], k[:, q, u_axis], k[:, q, w_axis] = sign, edges[iu + du], edges[iw + dw]
        corners.append(k)
    cen = np.concatenate(centres)
    cor = np.concatenate(corners)
    return cen / np.linalg.norm(cen, axis=1, keepdims=True), cor / np.linalg.norm(cor, axis=2, keepdims=True)


@dataclass(frozen=True)
class OrientationBins:
    """K direction bins on the sphere, with the cube map that finds a direction's bin."""

    count: int = DEFAULT_BINS
    cells: int = CUBE_CELLS
    directions: np.ndarray = field(init=False, repr=False, compare=False)
    offsets: np.ndarray = field(init=False, repr=False, compare=False)
    candidates: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        k = check_bins(self.count)
        dirs = fibonacci_directions(k)
        centres, corners = _cell_directions(self.cells)
        radius = np.arccos(np.clip(np.einsum("cki,ci->ck", corners, centres), -1.0, 1.0)).max(axis=1)
        angles = np.arccos(np.clip(centres @ dirs.T, -1.0, 1.0))  # (cells, K)
        nearest = angles.min(axis=1)
        keep = angles <= (nearest + 2.0 * radius + 1e-9)[:, None]
        offsets = np.zeros(len(centres) + 1, dtype=np.int64)
        offsets[1:] = np.cumsum(keep.sum(axis=1))
        candidates = np.nonzero(keep)[1].astype(np.int64)  # row-major: ascending bins within each cell
        for name, value in (("directions", dirs), ("offsets", offsets), ("candidates", candidates)):
            object.__setattr__(self, name, value)

    @property
    def words(self) -> int:
        """uint64 words per voxel mask."""
        return words(self.count)

    def assign(self, normals: np.ndarray) -> np.ndarray:
        """The bin (N,) int64 of each direction (N, 3) (need not be unit length; zero vectors go to bin 0)."""
        v = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
        cell = cube_cell(v, self.cells)
        out = np.zeros(len(v), dtype=np.int64)
        best = np.where(np.any(v != 0, axis=1), -np.inf, np.inf)  # a zero vector keeps bin 0
        lo, hi = self.offsets[cell], self.offsets[cell + 1]
        width = int((hi - lo).max()) if len(v) else 0
        for k in range(width):
            ok = lo + k < hi
            j = np.where(ok, self.candidates[np.minimum(lo + k, len(self.candidates) - 1)], 0)
            d = np.einsum("ni,ni->n", v, self.directions[j])
            better = ok & (d > best)
            out[better] = j[better]
            best[better] = d[better]
        return out

    def masks(self, bins: np.ndarray) -> np.ndarray:
        """One-bin masks (N, words) uint64 of bin indices (N,)."""
        b = np.asarray(bins, dtype=np.int64)
        out = np.zeros((len(b), self.words), dtype=np.uint64)
        out[np.arange(len(b)), b >> 6] = np.left_shift(np.uint64(1), (b & 63).astype(np.uint64))
        return out


def popcount(masks: np.ndarray) -> np.ndarray:
    """Set bits of each row of masks (N, words) uint64 -> (N,) int64."""
    m = np.ascontiguousarray(masks, dtype=np.uint64)
    if m.ndim != 2:
        raise InvalidParameterError(f"masks of shape {m.shape}: expected (N, words)", name="masks", value=m.shape)
    return np.unpackbits(m.view(np.uint8), axis=-1).reshape(len(m), 64 * m.shape[1]).sum(axis=1).astype(np.int64)


def opposable(thumb: np.ndarray, finger: np.ndarray, opposing: np.ndarray) -> np.ndarray:
    """Per voxel (rows of the two (N, words) mask arrays): whether some thumb bin opposes some finger bin."""
    return np.any(reach_masks(thumb, opposing) & np.asarray(finger, dtype=np.uint64), axis=1)


@functools.lru_cache(maxsize=16)
def bins_for(count: int) -> OrientationBins:
    """The :class:`OrientationBins` of ``count`` bins (built once per process)."""
    return OrientationBins(check_bins(count))


@functools.lru_cache(maxsize=64)
def opposing_masks(count: int, theta: float) -> np.ndarray:
    """(K, words) uint64, read-only: row i has bit j set when angle(centre i, centre j) >= pi - theta (built once)."""
    k, theta = check_bins(count), check_opposition(theta)
    dirs = fibonacci_directions(k)
    # angle >= pi - theta  <=>  cos(angle) <= cos(pi - theta) = -cos(theta)
    i, j = np.nonzero(dirs @ dirs.T <= -math.cos(theta) + 1e-12)
    out = np.zeros((k, words(k)), dtype=np.uint64)
    np.bitwise_or.at(out, (i, j >> 6), np.left_shift(np.uint64(1), (j & 63).astype(np.uint64)))
    out.setflags(write=False)
    return out


def reach_masks(masks: np.ndarray, opposing: np.ndarray) -> np.ndarray:
    """Per voxel (rows of ``masks`` (N, words)): the OR of the opposing masks of its bins (N, words)."""
    m = np.asarray(masks, dtype=np.uint64)
    out = np.zeros_like(m)
    for i in range(len(opposing)):
        sel = ((m[:, i >> 6] >> np.uint64(i & 63)) & np.uint64(1)).astype(bool)
        if sel.any():
            out[sel] |= opposing[i]
    return out


def reachability(masks: np.ndarray, count: int) -> np.ndarray:
    """Orientation reachability index of each voxel: the fraction of the ``count`` bins its masks reach."""
    return popcount(masks) / float(count)


def opposable_count(thumb: VoxelSet, finger: VoxelSet, opposing: np.ndarray) -> int:
    """Voxels of ``thumb ∩ finger`` where a thumb bin opposes a finger bin (both sets need orientation masks)."""
    if thumb.orientations is None or finger.orientations is None:
        raise InvalidParameterError("opposable overlap needs voxel sets with orientation masks", name="orientations")
    if thumb.bins != finger.bins:
        raise InvalidParameterError(f"orientation bins differ: {thumb.bins} and {finger.bins}", name="bins")
    _, i, j = np.intersect1d(thumb.keys, finger.keys, assume_unique=True, return_indices=True)
    if not len(i):
        return 0
    return int(opposable(thumb.orientations[i], finger.orientations[j], opposing).sum())
