"""Metrics of one chain: W, the workspace voxels and s (docs/method.md, "Metrics")."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .capsules import approximated_links
from .chain import Chain
from .choices import EXACT_COLLISIONS_BELOW
from .collisions import chain_collisions
from .engines import EngineGrids, EngineOptions, check_engine, choose_engine, default_engine, evaluate
from .engines.compiled import fill_voxels
from .engines.reference import iter_kinematics
from .exceptions import InvalidParameterError
from .grid import JointGrid, check_step
from .kinematics import ChainKinematics, measure_name
from .model import HandModel
from .orientation import bins_for, popcount
from .sampling import Sampling
from .voxel_accumulator import VoxelAccumulator
from .voxels import VOXEL_EPS, VoxelSet, check_voxel_size


def as_sampling(settings: Sampling | None) -> Sampling:
    """``settings``, or the paper's :class:`~hand_design.sampling.Sampling` when None."""
    return Sampling.paper() if settings is None else settings


@dataclass(frozen=True)
class ChainMetrics:
    """Every metric of one chain design.

    Attributes:
        lengths: Its three design lengths (empty for a model that is no paper design).
        manipulability: Global manipulability W, the mean of the measure ``measure`` [length^r / rad^r].
        sensitivity: Mean distal column norm s [length/rad].
        rank: Generic rank r of the 3 x m translational Jacobian: the workspace's
            dimension (1 curve, 2 surface, 3 volume).
        collision_free_fraction: Free configurations / grid configurations (inside the bands), when tested.

    """

    chain: str
    lengths: tuple[float, ...]
    joint_step: float
    n_configurations: int
    manipulability: float
    sensitivity: float
    voxels: VoxelSet = field(repr=False)
    rank: int = 3
    measure: str = "sqrt(det(J J^T))"
    collision_free_fraction: float | None = None

    @property
    def voxel_size(self) -> float:
        """Voxel edge length."""
        return self.voxels.voxel_size

    @property
    def volume(self) -> float:
        """Workspace volume ``|V| voxel_size^3``."""
        return self.voxels.volume

    @property
    def reachability_index(self) -> float:
        """Mean over the workspace's voxels of the fraction of orientation bins reached (NaN without bins)."""
        v = self.voxels
        if v.orientations is None or not v.count:
            return math.nan
        count = getattr(np, "bitwise_count", None)  # numpy >= 2: 10 times faster than popcount
        bits = popcount(v.orientations) if count is None else count(v.orientations).sum(axis=1, dtype=np.int64)
        return float((bits / float(v.bins)).mean())


def _manipulability_grid(chain: Chain, grid: JointGrid, invariance: bool) -> JointGrid:
    if not (invariance and chain.first_joint_invariant) or grid.shape[0] == 1:
        return grid
    return JointGrid((grid.values[0][:1], *grid.values[1:]))


def _differ_in_first_joint_only(chain: Chain, a: JointGrid, b: JointGrid, invariance: bool) -> bool:
    """Grids ``a`` and ``b`` hold the first joint (at any values) and agree on the others, and it moves J rigidly."""
    held = invariance and chain.first_joint_invariant and a.values[0].size == 1 and b.values[0].size == 1
    return bool(held) and all(np.array_equal(x, y) for x, y in zip(a.values[1:], b.values[1:]))


def chain_grids(
    chain: Chain, sampling: Sampling, step: float | None = None, memory_budget: int | None = None
) -> tuple[JointGrid, JointGrid | None]:
    """The joint grid of ``chain`` at ``sampling`` (step ``sampling.step_for(chain)`` unless given), and its
    sensitivity grid: the flexion joints alone (the others at ``sampling.sensitivity_hold``) when the chain's
    flexion mask leaves some out, else None (the joint grid itself).
    """  # noqa: D205
    step = sampling.step_for(chain.name) if step is None else check_step(step)
    budget = sampling.memory_budget if memory_budget is None else memory_budget
    common: dict[str, Any] = dict(linear_step=sampling.linear_step, fit_step=sampling.fit_step, memory_budget=budget)
    grid = JointGrid.for_chain(chain, step, max_configurations=sampling.max_configurations, **common)
    if all(chain.flexion):
        return grid, None
    return grid, JointGrid.for_chain(chain, step, only=chain.flexion, hold=sampling.sensitivity_hold, **common)


def engine_for(hand: HandModel, chains: Sequence[Chain], sampling: Sampling, configurations: int) -> str:
    """The engine of an evaluation of ``chains`` (:func:`~hand_design.engines.choose_engine`).

    With collisions and no engine named, whether some compiled stand-in only encloses its link decides it.
    """
    tested = sampling.collisions != "none"
    approximate = (
        tested
        and sampling.engine is None
        and configurations < EXACT_COLLISIONS_BELOW
        and any(
            approximated_links(hand.model, c, t)
            for c in chains
            if (t := chain_collisions(hand.geometry(), hand.model, c, sampling.collisions)) is not None
        )
    )
    return choose_engine(sampling.engine, configurations, collisions=tested, approximate=approximate)


def evaluate_chain(
    hand: HandModel,
    chain: str | Chain,
    settings: Sampling | None = None,
    *,
    grid: JointGrid | None = None,
    sensitivity_grid: JointGrid | None = None,
    lengths: Sequence[float] = (),
    step: float | None = None,
    rank: int | None = None,
    memory_budget: int | None = None,
) -> ChainMetrics:
    """Evaluate one chain of a hand model: W, workspace voxels and s.

    ``chain``: a chain of ``hand`` (its name), or any chain of its model; ``settings``: the sampling (the paper's
    when None), whose voxel edge must be given (:func:`hand_design.hand_metrics.evaluate_chains` resolves a rule);
    ``grid`` and ``sensitivity_grid``: by default those of :func:`chain_grids` (when ``grid`` is given: ``grid``
    itself for both); ``lengths``: design lengths to record; ``step`` [rad]: ``settings.step_for(chain)`` when None;
    ``rank``: of the measure, by default the Jacobian's generic rank; ``memory_budget``: bytes the grid, the
    kinematics and the voxels may take (the sampling's when None).

    Raises:
        UnknownNameError: ``chain`` names no chain of ``hand``.
        InvalidParameterError: The sampling gives no voxel edge.
        GridError: The grid cannot be built (see :meth:`JointGrid.for_chain`).
        GridTooLargeError: The grid, or what the evaluation would allocate, exceeds its budget.

    """
    sampling = as_sampling(settings)
    if sampling.voxel_size is None:
        raise InvalidParameterError("a chain's evaluation needs a voxel edge (voxel_size); the rule is the hand's")
    c = hand.chain(chain) if isinstance(chain, str) else chain
    step = sampling.step_for(c.name) if step is None else check_step(step)
    budget = sampling.memory_budget if memory_budget is None else memory_budget
    if grid is None:
        grid, own_sensitivity = chain_grids(c, sampling, step, budget)
        if sensitivity_grid is None:
            sensitivity_grid = own_sensitivity
    if len(grid.values) != c.dof:
        raise InvalidParameterError(f"grid has {len(grid.values)} joints, chain {c.name!r} has {c.dof}", name="grid")
    mode = sampling.collisions
    tested = None if mode == "none" else chain_collisions(hand.geometry(), hand.model, c, mode)
    invariance = sampling.first_joint_invariance
    w_grid = _manipulability_grid(c, grid, invariance)
    sens_grid = grid if sensitivity_grid is None else sensitivity_grid
    grids = EngineGrids(
        positions=grid,
        manipulability=w_grid,
        sensitivity=sens_grid,
        sensitivity_on_manipulability=sens_grid is grid
        or _differ_in_first_joint_only(c, sens_grid, w_grid, invariance),
    )
    padded = c.pad_normal is not None or c.pad_normal_tip is not None  # the bins are built (0.1 s) only if used
    bins = bins_for(sampling.bins) if sampling.bins and padded else None
    engine = engine_for(hand, (c,), sampling, grid.size)
    options = EngineOptions(sampling.voxel_size, sampling.eps, rank, budget, bins, tested)
    w, s, voxels, r, kept, free = evaluate(engine, hand.model, c, grids, options)
    if free is None and sampling.collisions != "none":
        free = 1.0  # nothing to test: every configuration is free
    return ChainMetrics(
        chain=c.name,
        lengths=tuple(float(x) for x in lengths),
        joint_step=step,
        n_configurations=grid.size if kept is None else kept,
        manipulability=w,
        sensitivity=s,
        voxels=voxels,
        rank=r,
        measure=measure_name(r, c.dof),
        collision_free_fraction=free,
    )


def workspace_voxels(
    hand: HandModel,
    chain: str,
    step: float,
    voxel_sizes: Sequence[float],
    *,
    eps: float = VOXEL_EPS,
    max_configurations: int | None = None,
    grid: JointGrid | None = None,
    engine: str | None = None,
    memory_budget: int | None = None,
) -> dict[float, VoxelSet]:
    """Workspace voxel sets ``{voxel_size: VoxelSet}`` of one chain at several voxel sizes.

    ``grid`` replaces the chain's grid at ``step``. The compiled engine makes one fused pass per size; the
    others stream the positions once for every size. Sizes are checked against ``memory_budget`` first.
    """
    sizes = [check_voxel_size(v) for v in voxel_sizes]
    engine = check_engine(default_engine() if engine is None else engine)
    c = hand.chain(chain)
    if grid is None:
        grid = JointGrid.for_chain(
            c, check_step(step), max_configurations=max_configurations, memory_budget=memory_budget
        )
    kin = ChainKinematics(hand.model, c, grid, memory_budget=memory_budget)
    lo, hi = kin.position_bounds()
    accs = {
        size: VoxelAccumulator.for_bounds(lo, hi, size, eps, configurations=grid.size, memory_budget=memory_budget)
        for size in sizes
    }
    if engine == "compiled":
        for acc in accs.values():
            fill_voxels(kin, acc, eps)
    else:
        chunks = kin.iter_positions() if engine == "numpy" else (pos for pos, _ in iter_kinematics(hand.model, c, grid))
        for chunk in chunks:
            for size, acc in accs.items():
                acc.add(chunk * (1.0 / size) + acc.shift(eps))
    return {size: acc.result() for size, acc in accs.items()}
