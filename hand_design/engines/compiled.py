"""The compiled engine: the split composition fused into numba kernels (:mod:`hand_design.engines._kernels`).

One kernel maps outer placements x inner points straight into the voxel
bitmap; another forms each configuration's Jacobian columns (outer columns
summed into their drivers' columns for coupled chains, inner columns as
composed) and sums the Cauchy-Binet measure of the chain's rank and the distal
column norm. Nothing the size of the grid is built.

Kernels run on every core (``prange`` over outer placements) when called from
one thread at a time; a call made while another is running, such as from a
second Python thread, runs serially on its own thread instead, since numba's
default threading layer does not allow concurrent parallel regions. Workers of
a process pool set ``NUMBA_NUM_THREADS=1`` (they already use every core).

Kernels are compiled on first use and cached on disk (numba ``cache=True``, in
the package's ``__pycache__`` or numba's user cache directory), so a fresh
install pays the compile once.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np

from ..exceptions import ModelError
from ..kinematics import ChainKinematics
from ..voxels import VoxelAccumulator
from .numpy import add_positions

_PARALLEL = threading.Lock()


@contextmanager
def _kernel(name: str) -> Iterator[Any]:
    """The parallel kernel ``name`` when no other parallel call is running, else its serial twin."""
    from . import _kernels

    if _PARALLEL.acquire(blocking=False):
        try:
            yield getattr(_kernels, f"{name}_parallel")
        finally:
            _PARALLEL.release()
    else:
        yield getattr(_kernels, f"{name}_serial")


def _c(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64)


def fill_voxels(kin: ChainKinematics, acc: VoxelAccumulator, eps: float) -> None:
    """Mark every grid position of ``kin`` in ``acc``'s bitmap (numpy positions when the bounds are sparse)."""
    bitmap = acc.bitmap
    if bitmap is None:
        add_positions(kin, acc, eps)
        return
    parts = kin.parts
    scale = 1.0 / acc.voxel_size
    inner = _c(parts.inner.points * scale)
    trans = _c(parts.outer.translations * scale + acc.shift(eps))
    bins, masks = acc.bins, acc.masks
    if bins is None or masks is None:
        with _kernel("occupancy") as run:
            run(inner, _c(parts.outer.rotations), trans, acc.dims.astype(np.int64), bitmap)
    else:
        normals = parts.inner.normals
        if normals is None:
            raise ModelError(f"chain {kin.chain.name!r} has no pad normal: its orientation bins cannot be collected")
        import numba

        with _kernel("occupancy_bins") as run:
            copies = numba.get_num_threads() if run.__name__.endswith("parallel") else 1
            per_thread = np.zeros((copies, *masks.shape), dtype=np.uint64)
            run(inner, _c(normals), _c(parts.outer.rotations), trans, acc.dims.astype(np.int64), bitmap,
                per_thread, bins.directions, bins.cells, bins.offsets, bins.candidates)  # fmt: skip
        masks |= np.bitwise_or.reduce(per_thread, axis=0)
    if bitmap[-1]:  # a position outside the bounds can only be a NaN or an infinity
        raise ModelError(f"tip positions of chain {kin.chain.name!r} are not all finite numbers")


def jacobian_sums(kin: ChainKinematics, rank: int, distal: int, want_w: bool, want_s: bool) -> tuple[float, float]:
    """Sums over ``kin``'s grid of the measure of rank ``rank`` and of column ``distal``'s norm."""
    parts = kin.parts
    ax, lin, org = kin.outer_motion_in_f()
    col_axes = np.asarray(parts.outer.column_axes, dtype=np.int64)
    out = np.zeros((len(ax), 2))
    with _kernel("jacobian_sums") as run:
        run(
            _c(parts.inner.points),
            _c(parts.inner.columns),
            _c(ax),
            _c(lin),
            _c(org),
            col_axes,
            kin.chain.dof,
            rank,
            distal,
            want_w,
            want_s,
            out,
        )
    w_sum, s_sum = out.sum(axis=0)
    return float(w_sum), float(s_sum)
