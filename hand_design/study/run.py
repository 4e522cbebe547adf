"""The whole study: sweep both design sets, build the pair tables, normalise, search every case."""

from __future__ import annotations

import logging
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from ..design_sets import DesignSpace
from ..metrics import ChainMetrics
from ..params import FINGER_NAMES
from .cache import DesignCache
from .config import StudyConfig
from .jobs import DesignJob
from .optima import Optimum, groups, percent_change, search
from .pairs import ChainTable, Normalisation, PairTable, normalisation, objective, pair_table
from .pareto import Region, WeightMap, pareto_front, simplex_weights, weight_map
from .resolution import ResolutionStudy, resolution_study
from .sweep import Progress, SweepStats, sweep

log = logging.getLogger("hand_design.study")


@dataclass(frozen=True)
class StudyResult:
    """Everything the study computed.

    Attributes:
        thumb_designs: Every thumb design evaluated (normalisation set, then design-set extras).
        fingers: ``{finger: metrics}`` per finger design.
        design_rows: Rows of the design set's thumb designs in ``thumb_designs`` (``design_cols``: its finger
            designs' columns; ``norm_rows``, ``norm_cols``: the normalisation set's).
        objectives: ``{case: f}`` over every evaluated pair (NaN where infeasible).
        optima: ``{case: Optimum}`` over the design set (indices into the design set).
        vs_case1: ``{case: {term: percent change from the first case's optimum}}``.
        pareto: Mask of the Pareto-optimal design-set pairs (z1 up, z2 up, z3 down).
        weight_map: The winner of every weight triple of the simplex (step 0.01).
        optima_by_overlap: ``{overlap term: {case: Optimum}}`` with the paper's overlap term (``"z2o"``) and,
            when the voxels carry orientation masks, with z2p replacing it; ``config.overlap_term``'s is ``optima``.
        normalisation_by_overlap: ``{overlap term: Normalisation}`` of the same runs.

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

    def chain_table(self, chain: str) -> ChainTable:
        """Per-design metrics of one chain."""
        if chain == "thumb":
            return ChainTable.from_metrics("thumb", self.thumb_designs, self.thumb)
        return ChainTable.from_metrics(chain, self.finger_designs, [f[chain] for f in self.fingers])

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


def _evaluate_designs(
    config: StudyConfig,
    thumbs: tuple[tuple[float, ...], ...],
    fingers: tuple[tuple[float, ...], ...],
    cache: DesignCache,
    quiet: bool,
    **executors: Any,
) -> tuple[tuple[ChainMetrics, ...], tuple[dict[str, ChainMetrics], ...], SweepStats]:
    """Sweep every thumb and finger design: thumb metrics, ``{finger: metrics}`` per finger design, the stats."""
    jobs = [DesignJob("thumb", t, config.hand, config.metrics) for t in thumbs]
    jobs += [DesignJob("finger", f, config.hand, config.metrics) for f in fingers]
    results, stats = sweep(jobs, cache=cache, quiet=quiet, **executors)
    thumb_metrics = tuple(r[0] for r in results[: len(thumbs)])
    finger_metrics = tuple(dict(zip(FINGER_NAMES, r)) for r in results[len(thumbs) :])
    return thumb_metrics, finger_metrics, stats


def _pair_terms(
    config: StudyConfig,
    thumb_metrics: tuple[ChainMetrics, ...],
    finger_metrics: tuple[dict[str, ChainMetrics], ...],
    quiet: bool,
) -> PairTable:
    """The pair table of every evaluated thumb and finger design, with a progress bar unless ``quiet``."""
    bar = Progress(len(FINGER_NAMES), "pairs", quiet=quiet, unit="finger")
    table = pair_table(
        thumb_metrics,
        finger_metrics,
        on_finger=lambda _f: bar.update(),
        opposition=config.metrics.opposition,
        overlap_term=config.overlap_term,
    )
    bar.close("")
    return table


def _resolution(config: StudyConfig, cache: DesignCache, quiet: bool) -> ResolutionStudy:
    """The resolution study of ``config``, with a progress bar and a log line unless ``quiet``."""
    bar = Progress(2 * len(config.resolution.joint_steps), "resolution study", quiet=quiet, unit="grid")
    res = resolution_study(config, cache=cache, on_step=lambda _c, _s: bar.update())
    bar.close(f"{len(res.rows)} rows")
    return res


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
    thumb_metrics, finger_metrics, stats = _evaluate_designs(config, thumbs, fingers, cache, quiet, **executors)
    table = _pair_terms(config, thumb_metrics, finger_metrics, quiet)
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
    vs_case1 = {name: percent_change(opt.terms, base) for name, opt in optima.items()}
    if not quiet:
        log.info(
            "pairs: %d terms, %d feasible normalisation pairs, %d cases searched in %.1f s",
            table.z1.size,
            main.normalisation.feasible_pairs,
            len(optima),
            time.perf_counter() - t0,
        )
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
        resolution=_resolution(config, cache, quiet) if with_resolution else None,
        stats=stats,
        optima_by_overlap={t: by_overlap[t].optima for t in ("z2o", "z2p") if t in by_overlap},
        normalisation_by_overlap={t: by_overlap[t].normalisation for t in ("z2o", "z2p") if t in by_overlap},
    )
