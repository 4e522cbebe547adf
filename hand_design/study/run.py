"""The whole study: sweep both design sets, build the pair tables, normalise, search every case."""

from __future__ import annotations

import logging
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from ..design_sets import DesignSpace
from ..metrics import ChainMetrics
from ..params import FINGER_NAMES
from .cache import DesignCache
from .config import StudyConfig
from .jobs import DesignJob
from .pairs import TERMS, Normalisation, Optimum, PairTable, groups, normalisation, objective, pair_table, search
from .pareto import Region, WeightMap, pareto_front, simplex_weights, weight_map
from .resolution import ResolutionStudy, resolution_study
from .sweep import Progress, SweepStats, sweep

log = logging.getLogger("hand_design.study")


@dataclass(frozen=True)
class StudyResult:
    """Everything the study computed.

    Attributes:
        thumb_designs: Every thumb design evaluated (normalisation set, then design-set extras).
        design_rows: Rows of the design set's thumb designs in ``thumb_designs`` (``design_cols``: its finger
            designs' columns; ``norm_rows``, ``norm_cols``: the normalisation set's).
        objectives: ``{case: f}`` over every evaluated pair (NaN where infeasible).
        optima: ``{case: Optimum}`` over the design set (indices into the design set).
        vs_case1: ``{case: {term: percent change from the first case's optimum}}``.
        optima_by_overlap: ``{overlap term: {case: Optimum}}`` with ``"z2o"`` and, when the voxels carry
            orientation masks, ``"z2p"`` (``normalisation_by_overlap``: their normalisations).

    """

    config: StudyConfig
    thumb_designs: tuple[tuple[float, ...], ...]
    finger_designs: tuple[tuple[float, ...], ...]
    thumb: tuple[ChainMetrics, ...]
    fingers: tuple[Mapping[str, ChainMetrics], ...]
    design_rows: tuple[int, ...]
    design_cols: tuple[int, ...]
    norm_rows: tuple[int, ...]
    norm_cols: tuple[int, ...]
    pairs: PairTable
    normalisation: Normalisation
    objectives: Mapping[str, np.ndarray]
    optima: Mapping[str, Optimum]
    groups: list[list[str]]
    vs_case1: Mapping[str, Mapping[str, float]]
    pareto: np.ndarray
    weight_map: WeightMap
    resolution: ResolutionStudy | None = None
    stats: SweepStats = field(default_factory=SweepStats)
    optima_by_overlap: Mapping[str, Mapping[str, Optimum]] = field(default_factory=dict)
    normalisation_by_overlap: Mapping[str, Normalisation] = field(default_factory=dict)

    @property
    def design_pairs(self) -> PairTable:
        """Terms of the design set's pairs."""
        return self.pairs.subset(self.design_rows, self.design_cols)

    @property
    def optimum_pairs(self) -> dict[str, tuple[int, int]]:
        """``{case: (thumb_index, finger_index)}`` of each case's optimum in the design set."""
        return {name: (o.thumb_index, o.finger_index) for name, o in self.optima.items()}

    def weight_regions(self) -> list[Region]:
        """The regions of :attr:`weight_map`, each naming the cases whose optimum it is."""
        return self.weight_map.regions(self.optimum_pairs)


class _Index(NamedTuple):
    """A design set's rows and columns in the evaluated designs (:func:`_indices`), and their ``np.ix_``."""

    rows: tuple[int, ...]
    cols: tuple[int, ...]
    ix: tuple[np.ndarray, ...]


def _indices(
    thumbs: tuple[tuple[float, ...], ...], fingers: tuple[tuple[float, ...], ...], space: DesignSpace
) -> _Index:
    """The rows of ``space``'s thumb designs in ``thumbs`` and the columns of its finger designs in ``fingers``."""
    row = {d: i for i, d in enumerate(thumbs)}
    col = {d: j for j, d in enumerate(fingers)}
    rows, cols = tuple(row[d] for d in space.thumb), tuple(col[d] for d in space.finger)
    return _Index(rows, cols, np.ix_(np.asarray(rows, dtype=np.intp), np.asarray(cols, dtype=np.intp)))


class _Searched(NamedTuple):
    """Every case searched on one pair table: the normalisation, the design set's table, objectives, optima."""

    normalisation: Normalisation
    design_table: PairTable
    objectives: dict[str, np.ndarray]
    optima: dict[str, Optimum]


def _search_cases(table: PairTable, config: StudyConfig, norm: _Index, design: _Index) -> _Searched:
    """Normalise ``table`` over the normalisation set's pairs ``norm``, then search every case over ``design``."""
    norm_values = normalisation(table.subset(norm.rows, norm.cols))
    design_table = table.subset(design.rows, design.cols)
    objectives = {c.name: objective(table, norm_values, c.all_weights) for c in config.cases}
    optima = {c.name: search(design_table, objectives[c.name][design.ix], config.tie_tolerance) for c in config.cases}
    return _Searched(norm_values, design_table, objectives, optima)


def evaluate_designs(
    config: StudyConfig,
    thumbs: Sequence[tuple[float, ...]],
    fingers: Sequence[tuple[float, ...]],
    cache: DesignCache,
    quiet: bool,
    **sweep_args: Any,
) -> tuple[PairTable, tuple[ChainMetrics, ...], tuple[dict[str, ChainMetrics], ...], SweepStats]:
    """Sweep every thumb and finger design, and build their pair table: it, thumb metrics, finger metrics, stats."""
    jobs = [DesignJob("thumb", t, config.hand, config.metrics) for t in thumbs]
    jobs += [DesignJob("finger", f, config.hand, config.metrics) for f in fingers]
    results, stats = sweep(jobs, cache=cache, quiet=quiet, **sweep_args)
    thumb_metrics = tuple(r[0] for r in results[: len(thumbs)])
    finger_metrics = tuple(dict(zip(FINGER_NAMES, r)) for r in results[len(thumbs) :])
    bar = Progress(len(FINGER_NAMES), "pairs", quiet=quiet, unit="finger")
    opposition, term = config.metrics.opposition, config.overlap_term
    table = pair_table(
        thumb_metrics, finger_metrics, on_finger=lambda _f: bar.update(), opposition=opposition, overlap_term=term
    )
    bar.close("")
    return table, thumb_metrics, finger_metrics, stats


def run_study(
    config: StudyConfig,
    *,
    cache: DesignCache | None = None,
    executor: str | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    dask_processes: bool = True,
    quiet: bool = False,
    with_resolution: bool = False,
) -> StudyResult:
    """Run the study of ``config``; the executor arguments are :func:`~hand_design.study.sweep.sweep`'s."""
    cache = cache or DesignCache(None)
    design, norm = config.design_space(), config.normalisation_space()
    thumbs = tuple(dict.fromkeys((*norm.thumb, *design.thumb)))
    fingers = tuple(dict.fromkeys((*norm.finger, *design.finger)))
    if not quiet:
        log.info(
            "design set %d x %d, normalisation set %d x %d: %d thumb and %d finger designs to evaluate",
            *map(len, (design.thumb, design.finger, norm.thumb, norm.finger, thumbs, fingers)),
        )
    executors = {"executor": executor, "workers": workers, "scheduler": scheduler, "dask_processes": dask_processes}
    table, thumb_metrics, finger_metrics, stats = evaluate_designs(config, thumbs, fingers, cache, quiet, **executors)
    t0 = time.perf_counter()
    norm_index, index = _indices(thumbs, fingers, norm), _indices(thumbs, fingers, design)
    main = _search_cases(table, config, norm_index, index)
    by_overlap: dict[str, _Searched] = {config.overlap_term: main}
    if table.has_opposition:  # each case again with the other overlap term (same weights)
        other = "z2p" if config.overlap_term == "z2o" else "z2o"
        by_overlap[other] = _search_cases(table.with_overlap_term(other), config, norm_index, index)
    optima = main.optima
    pareto = pareto_front(main.design_table)
    wmap = weight_map(main.design_table, main.normalisation, simplex_weights(0.01), config.tie_tolerance)
    base = optima[config.cases[0].name].terms
    vs_case1 = {name: _percent_change(opt.terms, base) for name, opt in optima.items()}
    if not quiet:
        log.info(
            "pairs: %d terms, %d feasible normalisation pairs, %d cases searched in %.1f s",
            table.z1.size,
            main.normalisation.feasible_pairs,
            len(optima),
            time.perf_counter() - t0,
        )
    resolution = None
    if with_resolution:
        bar = Progress(2 * len(config.resolution.joint_steps), "resolution study", quiet=quiet, unit="grid")
        resolution = resolution_study(config, cache=cache, on_step=lambda _c, _s: bar.update())
        bar.close(f"{len(resolution.rows)} rows")
    return StudyResult(
        config=config,
        thumb_designs=thumbs,
        finger_designs=fingers,
        thumb=thumb_metrics,
        fingers=finger_metrics,
        design_rows=index.rows,
        design_cols=index.cols,
        norm_rows=norm_index.rows,
        norm_cols=norm_index.cols,
        pairs=table,
        normalisation=main.normalisation,
        objectives=main.objectives,
        optima=optima,
        groups=groups(optima),
        vs_case1=vs_case1,
        pareto=pareto,
        weight_map=wmap,
        resolution=resolution,
        stats=stats,
        optima_by_overlap={t: by_overlap[t].optima for t in ("z2o", "z2p") if t in by_overlap},
        normalisation_by_overlap={t: by_overlap[t].normalisation for t in ("z2o", "z2p") if t in by_overlap},
    )


def _percent_change(terms: Mapping[str, float], base: Mapping[str, float]) -> dict[str, float]:
    """``100 (terms - base) / base`` per term."""
    return {t: 100.0 * (terms[t] - base[t]) / base[t] if base[t] != 0 else float("nan") for t in TERMS}
