"""The resolution study (docs/method.md, "Resolution study"): workspace volumes over joint steps and voxel sizes.

One procedure (:func:`sweep_volumes`) for the paper hand (:func:`resolution_study`) and any model.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

from .. import __version__
from ..exceptions import GridTooLargeError, UnknownNameError
from ..grid import JointGrid
from ..hand_metrics import chain_reach
from ..metrics import workspace_voxels
from ..model import HandModel
from ..params import to_degrees
from ..sampling import Sampling
from ..spec import HandSpec
from ..urdf import cached_urdf
from .cache import DesignCache, content_key
from .config import StudyConfig

CHAINS: tuple[str, ...] = ("thumb", "index")
#: Joint steps of a model's study [deg].
STEPS_DEG: tuple[float, ...] = (30, 15, 10, 6, 5, 3, 2)
#: Voxel sizes of a model's study, as fractions of the largest fingertip reach (the paper's 0.05 .. 0.005 HL).
VOXEL_FRACTIONS: tuple[float, ...] = (1 / 20, 1 / 40, 1 / 100, 1 / 200)
#: Largest grid evaluated by a model's study.
STUDY_MAX_CONFIGURATIONS = 5 * 10**7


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
    """All rows and choices, the tolerance, and the steps skipped per chain (a model's study; None: the paper's)."""

    rows: tuple[ResolutionRow, ...]
    choices: tuple[ResolutionChoice, ...]
    tolerance: float = 0.02
    skipped: dict[str, list[float]] | None = field(default=None)

    def volume(self, chain: str, voxel_size: float, joint_step: float) -> float:
        """The tabulated volume."""
        return _find(self.rows, "resolution row", chain, voxel_size, joint_step).volume

    def as_dict(self, tolerance: float | None = None) -> dict:
        """JSON-ready rows and choices (steps in degrees); ``tolerance`` replaces the study's."""

        def entry(x: ResolutionRow | ResolutionChoice, **rest: object) -> dict:
            return {"chain": x.chain, "voxel_size": x.voxel_size, "joint_step_deg": to_degrees(x.joint_step), **rest}

        doc = {
            "rows": [entry(r, voxels=r.voxels, volume=r.volume) for r in self.rows],
            "chosen": [
                entry(c, converged=c.converged, relative_change=None if math.isnan(c.change) else c.change)
                for c in self.choices
            ],
            "tolerance": self.tolerance if tolerance is None else tolerance,
        }
        if self.skipped is not None:
            doc["skipped_steps_deg"] = {c: [to_degrees(s) for s in steps] for c, steps in self.skipped.items() if steps}
        return doc

    def table(self) -> str:
        """Plain text: per chain and voxel size the volume at each step, and the chosen step."""
        lines = [f"resolution study: chosen step = coarsest within {self.tolerance:.0%} of the next finer step"]
        for chain in dict.fromkeys(r.chain for r in self.rows):
            for size in dict.fromkeys(r.voxel_size for r in self.rows if r.chain == chain):
                vols = "  ".join(
                    f"{math.degrees(r.joint_step):g}deg:{r.volume:.4g}"
                    for r in self.rows
                    if (r.chain, r.voxel_size) == (chain, size)
                )
                c = self.choice(chain, size)
                mark = f"{math.degrees(c.joint_step):g} deg" + ("" if c.converged else " (not converged)")
                lines.append(f"{chain} voxel {size:.4g}: {vols}  -> {mark}")
            if self.skipped and self.skipped.get(chain):
                steps = ", ".join(f"{math.degrees(s):g}" for s in self.skipped[chain])
                lines.append(f"{chain}: skipped (grid too large): {steps}")
        return "\n".join(lines) + "\n"

    def choice(self, chain: str, voxel_size: float) -> ResolutionChoice:
        """The choice of one chain and voxel size."""
        return _find(self.choices, "resolution choice", chain, voxel_size)


def _find(items: Sequence[Any], what: str, *key: object) -> Any:
    """The item of ``items`` whose (chain, voxel size[, joint step]) is ``key``, else UnknownNameError."""
    keys = [(x.chain, x.voxel_size, x.joint_step)[: len(key)] for x in items]
    if key not in keys:
        raise UnknownNameError(what, key, keys)
    return items[keys.index(key)]


def choose_steps(volumes: dict[float, float], tolerance: float) -> tuple[float, bool, float]:
    """``(step, converged, relative change)``: the coarsest step of ``{step: volume}`` within ``tolerance``.

    The change is relative to the next finer step's volume; when no step converges, the finest (change NaN).
    """
    steps = sorted(volumes, reverse=True)
    for coarse, fine in itertools.pairwise(steps):
        change = abs(volumes[coarse] - volumes[fine]) / volumes[fine] if volumes[fine] else math.inf
        if change <= tolerance:
            return coarse, True, change
    return steps[-1], False, math.nan


def _counts(hand: HandModel, chain: str, step: float, voxel_sizes: Sequence[float], sampling: Sampling) -> list[int]:
    grid = JointGrid.for_chain(
        hand.chain(chain),
        step,
        linear_step=sampling.linear_step,
        fit_step=sampling.fit_step,
        max_configurations=sampling.max_configurations,
    )
    sets = workspace_voxels(hand, chain, step, voxel_sizes, eps=sampling.eps, grid=grid)
    return [sets[v].count for v in voxel_sizes]


def sweep_volumes(
    hand: HandModel,
    chains: Sequence[str],
    steps: Sequence[float],
    voxel_sizes: Sequence[float],
    sampling: Sampling,
    tolerance: float,
    *,
    skip_too_large: bool = False,
    cache: DesignCache = DesignCache(None),  # noqa: B008 (it holds no state when disabled)
    cache_key: Mapping[str, object] = {},
    on_step: Callable[[str, float], None] | None = None,
) -> ResolutionStudy:
    """The one resolution study: each chain's voxel count at each joint step [rad] and voxel size, and the choices.

    Of ``sampling``, ``eps``, ``linear_step``, ``fit_step`` and ``max_configurations`` apply. With ``skip_too_large`` a
    grid over the budget is skipped (and reported) instead of raising. The counts of each chain and step are cached in
    ``cache`` under ``cache_key`` (what they depend on besides them); ``on_step`` is called after each.
    """
    rows: list[ResolutionRow] = []
    skipped: dict[str, list[float]] = {c: [] for c in chains}
    for chain, step in itertools.product(chains, steps):
        key = content_key({**cache_key, "chain": chain, "step": repr(step)})
        counts = cache.load_json(key)
        if counts is None:
            try:
                counts = _counts(hand, chain, step, voxel_sizes, sampling)
            except GridTooLargeError:
                if not skip_too_large:
                    raise
                skipped[chain].append(step)
                continue
            cache.store_json(key, counts)
        rows += [ResolutionRow(chain, v, step, int(n), int(n) * v**3) for v, n in zip(voxel_sizes, counts)]
        if on_step is not None:
            on_step(chain, step)
    choices = []
    for chain, size in dict.fromkeys((r.chain, r.voxel_size) for r in rows):
        vols = {r.joint_step: r.volume for r in rows if r.chain == chain and r.voxel_size == size}
        choices.append(ResolutionChoice(chain, size, *choose_steps(vols, tolerance)))
    return ResolutionStudy(tuple(rows), tuple(choices), tolerance, skipped if skip_too_large else None)


def resolution_study(
    config: StudyConfig, *, cache: DesignCache | None = None, on_step: Callable[[str, float], None] | None = None
) -> ResolutionStudy:
    """Run the resolution study of ``config.resolution`` (cached per chain and step)."""
    res = config.resolution
    cache = cache or DesignCache(None)
    params = config.hand.with_lengths(thumb=res.thumb, finger=res.finger)
    urdf = cached_urdf(params, cache.urdf_dir)
    sampling = replace(config.metrics, max_configurations=None)
    key = {
        "package": __version__,
        "kind": "resolution",
        "urdf": content_key({"text": urdf}),
        "voxel_sizes": [repr(v) for v in res.voxel_sizes],
        "eps": repr(sampling.eps),
    }
    hand = HandModel.from_parameters(params, urdf=urdf)
    return sweep_volumes(
        hand, CHAINS, res.joint_steps, res.voxel_sizes, sampling, res.tolerance, cache=cache, cache_key=key,
        on_step=on_step,
    )  # fmt: skip


def model_resolution(
    hand: HandModel,
    spec: HandSpec,
    sampling: Sampling | None = None,
    *,
    steps_deg: Sequence[float] = STEPS_DEG,
    tolerance: float = 0.02,
    max_configurations: int = STUDY_MAX_CONFIGURATIONS,
) -> ResolutionStudy:
    """The resolution study of every chain of ``spec``, at voxel sizes :data:`VOXEL_FRACTIONS` of the largest reach.

    Of ``sampling`` the linear step and eps are used; every step is fitted to its ranges, and a grid over
    ``max_configurations`` is skipped. Pad normals are checked (the chains are built) but bin no voxels.
    """
    sampling = replace(
        Sampling() if sampling is None else sampling, fit_step=True, max_configurations=max_configurations
    )
    chains = spec.build(hand)
    hand.chains.update(chains)
    reach = max(chain_reach(hand.model, c) for c in chains.values())
    sizes = [reach * f for f in VOXEL_FRACTIONS]
    steps = [math.radians(deg) for deg in steps_deg]
    return sweep_volumes(hand, list(chains), steps, sizes, sampling, tolerance, skip_too_large=True)
