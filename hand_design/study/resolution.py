"""The resolution study (docs/method.md, "Resolution study"): workspace volumes over joint steps and voxel sizes.

One procedure (:func:`sweep_volumes`, :func:`choose`) for the paper hand (:func:`resolution_study`, its thumb and
index at the reference design) and any model (:func:`model_resolution`, every chain). Per chain and voxel size the
chosen step is the coarsest whose volume is within the tolerance (2%) of the next finer step's; when none is, the
finest, marked as not converged.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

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
        for r in self.rows:
            if (r.chain, r.voxel_size, r.joint_step) == (chain, voxel_size, joint_step):
                return r.volume
        raise UnknownNameError(
            "resolution row",
            (chain, voxel_size, joint_step),
            [(r.chain, r.voxel_size, r.joint_step) for r in self.rows],
        )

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


def sweep_volumes(
    hand: HandModel,
    chains: Sequence[str],
    steps: Sequence[float],
    voxel_sizes: Sequence[float],
    sampling: Sampling,
    *,
    skip_too_large: bool = False,
    cached: Callable[[str, float, Callable[[], list[int]]], list[int]] | None = None,
    on_step: Callable[[str, float], None] | None = None,
) -> tuple[list[ResolutionRow], dict[str, list[float]]]:
    """The one resolution sweep: each chain's voxel count at each joint step and voxel size.

    Args:
        hand: The hand model; ``chains`` name chains of it.
        chains: The chains, in order.
        steps: Joint steps [rad].
        voxel_sizes: Voxel edges.
        sampling: Its ``eps``, ``linear_step``, ``fit_step`` and ``max_configurations`` apply.
        skip_too_large: A grid over the budget is skipped (and reported) instead of raising.
        cached: ``cached(chain, step, compute)``: the counts of one chain and step, from a cache
            or ``compute()``.
        on_step: Called after each chain and step.

    Returns:
        The rows (chain, then step, then voxel size) and ``{chain: skipped steps}``.

    """
    rows: list[ResolutionRow] = []
    skipped: dict[str, list[float]] = {c: [] for c in chains}
    for chain in chains:
        for step in steps:

            def compute(chain: str = chain, step: float = step) -> list[int]:
                grid = JointGrid.for_chain(
                    hand.chain(chain),
                    step,
                    linear_step=sampling.linear_step,
                    fit_step=sampling.fit_step,
                    max_configurations=sampling.max_configurations,
                )
                sets = workspace_voxels(hand, chain, step, voxel_sizes, eps=sampling.eps, grid=grid)
                return [sets[v].count for v in voxel_sizes]

            try:
                counts = compute() if cached is None else cached(chain, step, compute)
            except GridTooLargeError:
                if not skip_too_large:
                    raise
                skipped[chain].append(step)
                continue
            rows += [ResolutionRow(chain, v, step, int(n), int(n) * v**3) for v, n in zip(voxel_sizes, counts)]
            if on_step is not None:
                on_step(chain, step)
    return rows, skipped


def choose(rows: Sequence[ResolutionRow], tolerance: float) -> tuple[ResolutionChoice, ...]:
    """Per chain and voxel size (in the rows' order), the chosen step (:func:`choose_steps`)."""
    choices = []
    for chain, size in dict.fromkeys((r.chain, r.voxel_size) for r in rows):
        vols = {r.joint_step: r.volume for r in rows if r.chain == chain and r.voxel_size == size}
        step, ok, change = choose_steps(vols, tolerance)
        choices.append(ResolutionChoice(chain, size, step, ok, change))
    return tuple(choices)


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
    sampling = config.metrics
    eps = sampling.eps

    def cached(chain: str, step: float, compute: Callable[[], list[int]]) -> list[int]:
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
            counts = compute()
            cache.store_json(key, counts)
        return counts

    rows, _ = sweep_volumes(
        hand, CHAINS, res.joint_steps, res.voxel_sizes, replace(sampling, max_configurations=None), cached=cached,
        on_step=on_step,
    )  # fmt: skip
    return ResolutionStudy(tuple(rows), choose(rows, res.tolerance), res.tolerance)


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
    names = list(chains)
    reach = max(chain_reach(hand.model, hand.chain(t)) for t in names)
    sizes = [reach * f for f in VOXEL_FRACTIONS]
    steps = [math.radians(deg) for deg in steps_deg]
    rows, skipped = sweep_volumes(hand, names, steps, sizes, sampling, skip_too_large=True)
    return ResolutionStudy(tuple(rows), choose(rows, tolerance), tolerance, skipped)
