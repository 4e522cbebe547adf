"""The resolution and voxel study (docs/method.md, "Resolution study").

For each voxel size and joint step, the workspace volume of the thumb and the
index finger at the reference design. For each chain and voxel size, the
chosen step is the coarsest whose volume is within ``tolerance`` (2%) of the
next finer step's; when no step qualifies, the finest is reported, marked as
not converged.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass

from .. import __version__
from ..exceptions import UnknownNameError
from ..metrics import workspace_voxels
from ..model import HandModel
from ..params import to_degrees
from ..urdf import cached_urdf
from .cache import DesignCache, content_key
from .config import StudyConfig

CHAINS: tuple[str, ...] = ("thumb", "index")


@dataclass(frozen=True)
class ResolutionRow:
    """Volume of one chain at one voxel size and joint step."""

    chain: str
    voxel_size: float
    joint_step: float
    voxels: int
    volume: float


@dataclass(frozen=True)
class ResolutionChoice:
    """The chosen joint step of one chain at one voxel size."""

    chain: str
    voxel_size: float
    joint_step: float
    converged: bool
    change: float  # relative change to the next finer step


@dataclass(frozen=True)
class ResolutionStudy:
    """All rows and choices."""

    rows: tuple[ResolutionRow, ...]
    choices: tuple[ResolutionChoice, ...]

    def volume(self, chain: str, voxel_size: float, joint_step: float) -> float:
        """The tabulated volume."""
        for r in self.rows:
            if (r.chain, r.voxel_size, r.joint_step) == (chain, voxel_size, joint_step):
                return r.volume
        raise UnknownNameError(
            "resolution row",
            (chain, voxel_size, joint_step),
            [(r.chain, r.voxel_size, r.joint_step) for r in self.rows],
        )

    def as_dict(self, tolerance: float) -> dict:
        """JSON-ready rows and choices (steps in degrees)."""
        return {
            "rows": [
                {
                    "chain": r.chain,
                    "voxel_size": r.voxel_size,
                    "joint_step_deg": to_degrees(r.joint_step),
                    "voxels": r.voxels,
                    "volume": r.volume,
                }
                for r in self.rows
            ],
            "chosen": [
                {
                    "chain": c.chain,
                    "voxel_size": c.voxel_size,
                    "joint_step_deg": to_degrees(c.joint_step),
                    "converged": c.converged,
                    "relative_change": None if math.isnan(c.change) else c.change,
                }
                for c in self.choices
            ],
            "tolerance": tolerance,
        }

    def choice(self, chain: str, voxel_size: float) -> ResolutionChoice:
        """The choice of one chain and voxel size."""
        for c in self.choices:
            if (c.chain, c.voxel_size) == (chain, voxel_size):
                return c
        raise UnknownNameError(
            "resolution choice", (chain, voxel_size), [(c.chain, c.voxel_size) for c in self.choices]
        )


def choose_steps(volumes: dict[float, float], tolerance: float) -> tuple[float, bool, float]:
    """The coarsest step whose volume is within ``tolerance`` of the next finer step's.

    Args:
        volumes: ``{joint step: volume}``.
        tolerance: Relative tolerance.

    Returns:
        (step, converged, relative change to the next finer step).

    """
    steps = sorted(volumes, reverse=True)
    for coarse, fine in itertools.pairwise(steps):
        change = abs(volumes[coarse] - volumes[fine]) / volumes[fine] if volumes[fine] else math.inf
        if change <= tolerance:
            return coarse, True, change
    return steps[-1], False, math.nan


def resolution_study(
    config: StudyConfig,
    *,
    cache: DesignCache | None = None,
    on_step: Callable[[str, float], None] | None = None,
) -> ResolutionStudy:
    """Run the resolution study of ``config.resolution`` (cached per chain and step)."""
    res = config.resolution
    cache = cache or DesignCache(None)
    params = config.hand.with_lengths(thumb=res.thumb, finger=res.finger)
    urdf = cached_urdf(params, cache.urdf_dir)
    hand = HandModel.from_parameters(params, urdf=urdf)
    eps = config.metrics.eps
    rows = []
    for chain in CHAINS:
        for step in res.joint_steps:
            key = content_key(
                {
                    "package": __version__,
                    "kind": "resolution",
                    "urdf": content_key({"text": urdf}),
                    "chain": chain,
                    "step": repr(step),
                    "voxel_sizes": [repr(v) for v in res.voxel_sizes],
                    "eps": repr(eps),
                }
            )
            counts = cache.load_json(key)
            if counts is None:
                sets = workspace_voxels(hand, chain, step, res.voxel_sizes, eps=eps)
                counts = [sets[v].count for v in res.voxel_sizes]
                cache.store_json(key, counts)
            for size, n in zip(res.voxel_sizes, counts):
                rows.append(ResolutionRow(chain, size, step, int(n), int(n) * size**3))
            if on_step is not None:
                on_step(chain, step)
    choices = []
    for chain in CHAINS:
        for size in res.voxel_sizes:
            vols = {r.joint_step: r.volume for r in rows if r.chain == chain and r.voxel_size == size}
            step, ok, change = choose_steps(vols, res.tolerance)
            choices.append(ResolutionChoice(chain, size, step, ok, change))
    return ResolutionStudy(tuple(rows), tuple(choices))
