"""Engines: one chain over its joint grids to ``W``, ``s``, the workspace voxels and the Jacobian rank.

``compiled`` (numba kernels, the default when numba imports), ``numpy`` (the same split composition streamed
in chunks) and ``reference`` (Pinocchio per configuration) give identical voxel sets and ``W``, ``s`` within
1e-12 relative (docs/method.md, "Interpretations and their parameters"); a chain with tendon bands is
evaluated on the configurations inside them, by the reference engine's loop (batched). Without numba the default is
``numpy``, after one warning line, and asking for ``compiled`` is an error.

When no engine is named, an evaluation smaller than :data:`NUMPY_BELOW` configurations runs on ``numpy``
(:func:`choose_engine`): the compiled engine's first use in a process imports numba and loads its cached kernels,
which costs more than the numpy engine needs for such a grid.
"""

from __future__ import annotations

import functools
import logging
import sys
from collections.abc import Callable

import numpy as np

from ..chain import Chain
from ..choices import ENGINES, EXACT_COLLISIONS_BELOW, NUMPY_BELOW
from ..exceptions import InvalidParameterError, ModelError, UnknownNameError
from ..kinematics import ChainKinematics, jacobian_rank
from ..typed import PinModel
from ..voxel_accumulator import VoxelAccumulator
from . import compiled, reference
from . import numpy as numpy_engine
from .base import EngineGrids, EngineOptions, EngineResult

log = logging.getLogger("hand_design")


@functools.lru_cache(maxsize=1)
def _numba_status() -> str:
    """Empty when the compiled kernels import, else why not (one line)."""
    try:
        from . import _kernels  # noqa: F401  (compiles nothing yet: kernels compile on first call)
    except Exception as exc:  # ImportError, or a broken install (llvmlite mismatch, missing symbols, ...)
        return f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}".rstrip(": ")
    return ""


def _numba_found() -> bool:
    """Whether numba is installed, without importing it (0.2 s)."""
    import importlib.util

    try:
        return importlib.util.find_spec("numba") is not None  # None too when sys.modules["numba"] is None
    except ValueError:  # a module without a spec in sys.modules
        return sys.modules.get("numba") is not None


@functools.lru_cache(maxsize=1)
def _fallback_warning() -> None:
    log.warning("numba is not usable (%s): using the numpy engine, several times slower", _numba_status())


def default_engine() -> str:
    """``compiled`` when numba is installed (not imported here), else ``numpy`` (after one warning line per process)."""
    if _numba_found():
        return "compiled"
    _fallback_warning()
    return "numpy"


def choose_engine(
    engine: str | None, configurations: int, *, collisions: bool = False, approximate: bool = False
) -> str:
    """``engine`` if named, else ``numpy`` below :data:`NUMPY_BELOW` configurations, else :func:`default_engine`.

    An evaluation that tests collisions keeps the default (the numpy engine tests them with the reference loop),
    unless some stand-ins of the compiled engine only enclose their links' geometry (``approximate``): then ``numpy``
    below :data:`EXACT_COLLISIONS_BELOW` configurations, for the exact answer.
    """
    if engine is not None:
        return engine
    if collisions:
        return "numpy" if approximate and configurations < EXACT_COLLISIONS_BELOW else default_engine()
    return "numpy" if configurations < NUMPY_BELOW else default_engine()


def check_engine(engine: str) -> str:
    """Return ``engine`` if it can run here (UnknownNameError: no engine; InvalidParameterError: no numba)."""
    if engine not in ENGINES:
        raise UnknownNameError("engine", engine, ENGINES)
    if engine == "compiled" and not _numba_found():
        raise InvalidParameterError(
            f"engine 'compiled' needs numba, which cannot be imported ({_numba_status()}); "
            "install it (pip install numba) or use engine 'numpy'",
            name="engine",
            value=engine,
        )
    return engine


#: ``voxels(kin, accumulator, eps, keep)`` fills the accumulator with every position of ``kin``'s grid (where
#: ``keep``, (outer placements, inner points), is nonzero; None: everywhere).
VoxelPass = Callable[[ChainKinematics, VoxelAccumulator, float, "np.ndarray | None"], None]
#: ``sums(kin, rank, distal, want_w, want_s, keep)`` -> (sum of the measure, sum of the distal column norm).
SumPass = Callable[[ChainKinematics, int, int, bool, bool, "np.ndarray | None"], tuple[float, float]]


def run_split(
    model: PinModel, chain: Chain, grids: EngineGrids, options: EngineOptions, voxels: VoxelPass, sums: SumPass
) -> EngineResult:
    """An engine over the split composition: a pass for the voxels, one or two for the sums.

    With ``options.collisions`` (the compiled engine only): over the configurations free of collisions of the
    capsule stand-ins (:func:`hand_design.engines.compiled.collision_keep`).
    """
    budget = options.memory_budget
    kin = ChainKinematics(model, chain, grids.positions, memory_budget=budget)
    tested = options.collisions
    keep = None if tested is None else compiled.collision_keep(model, kin, tested, budget)
    count = kin.grid.size if keep is None else int(np.count_nonzero(keep))
    if count == 0:
        raise ModelError(f"no configuration of chain {chain.name!r} ({kin.grid.size}) is free of collisions")
    r = jacobian_rank(kin) if options.rank is None else options.rank
    lo, hi = kin.position_bounds()
    acc = VoxelAccumulator.for_bounds(
        lo, hi, options.voxel_size, options.eps, configurations=kin.grid.size, memory_budget=budget,
        bins=options.bins if chain.pad_normal is not None else None,
    )  # fmt: skip
    voxels(kin, acc, options.eps, keep)
    w_grid, w_keep = grids.manipulability, keep
    if w_grid is grids.positions:
        w_kin = kin
    else:  # the first joint held at its first sample: share kin's inner part when the split allows
        first = w_grid.values[0].size == 1 and w_grid.values[0][0] == kin.grid.values[0][0]
        view = kin.first_sample() if first else None
        if keep is not None and view is not None:  # each point weighted by its free first-joint samples
            w_keep = keep.reshape(kin.grid.shape[0], -1, keep.shape[1]).sum(axis=0, dtype=np.int32).astype(np.float64)
        elif keep is not None:
            view, w_grid = kin, grids.positions
        w_kin = ChainKinematics(model, chain, w_grid, memory_budget=budget) if view is None else view
    if keep is None:
        shared = grids.sensitivity_on_manipulability or grids.sensitivity is w_grid
    else:  # s, invariant to the first joint too, shares the weights only on the position grid itself
        shared = grids.sensitivity is grids.positions
    w_sum, s_sum = sums(w_kin, r, chain.distal, True, shared, w_keep)
    s_grid = w_grid if shared else grids.sensitivity  # the grid s is averaged over
    s_count = count
    if not shared:
        s_kin = ChainKinematics(model, chain, s_grid, memory_budget=budget)
        s_keep = None if tested is None else compiled.collision_keep(model, s_kin, tested, budget)
        s_count = s_grid.size if s_keep is None else max(1, int(np.count_nonzero(s_keep)))
        _, s_sum = sums(s_kin, r, chain.distal, False, True, s_keep)
    if keep is None:
        return EngineResult(w_sum / w_grid.size, s_sum / s_grid.size, acc.result(), r)
    return EngineResult(w_sum / count, s_sum / s_count, acc.result(), r, count, count / kin.grid.size)


def evaluate(engine: str, model: PinModel, chain: Chain, grids: EngineGrids, options: EngineOptions) -> EngineResult:
    """Evaluate ``chain`` of ``model`` on ``grids`` with ``engine`` (see :data:`ENGINES`).

    With ``options.bins`` and a chain with a pad normal, the voxels carry the orientation bins each reaches.

    Raises:
        GridTooLargeError: What the engine would allocate exceeds the memory budget (checked before allocating).

    """
    check_engine(engine)
    if engine == "compiled" and _numba_status():  # installed, but broken
        _fallback_warning()
        engine = "numpy"
    if engine == "reference" or chain.bands or (options.collisions is not None and engine == "numpy"):
        return reference.evaluate(model, chain, grids, options, fast=engine != "reference")
    if engine == "numpy":  # the split engines differ only in their two passes
        return run_split(model, chain, grids, options, numpy_engine.add_positions, numpy_engine.jacobian_sums)
    return run_split(model, chain, grids, options, compiled.fill_voxels, compiled.jacobian_sums)
