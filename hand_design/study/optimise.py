"""Search a design space: exhaustive, CMA-ES (``cma``) or NSGA-II (``pymoo``), over cached evaluations.

The designs are evaluated by :mod:`hand_design.study.optimise_evaluator` (sharing the design cache of
``reproduce`` on the paper's space), normalised by :mod:`hand_design.study.optimise_normalisation` and
searched by :mod:`hand_design.study.optimise_search`; see docs/method.md, "Design spaces beyond the paper".
"""

from __future__ import annotations

import logging
import time
from contextlib import ExitStack
from dataclasses import dataclass, field

from ..exceptions import ConfigError, NoFeasiblePairError
from .cache import DesignCache
from .executors import default_executor, worker_pool
from .optimise_config import OptimiseConfig
from .optimise_evaluator import DesignEvaluator, Evaluation, front_points, pareto_indices, reference_point, weighted
from .optimise_normalisation import NormalisationInfo, normalise
from .optimise_normalisation import is_paper_space as is_paper_space  # re-exported: the search's API
from .optimise_search import Search, require_method, run_cmaes, run_nsga2
from .pairs import Normalisation
from .pareto import hypervolume
from .sweep import Progress, SweepStats

log = logging.getLogger("hand_design.study")


# ---------------------------------------------------------------------- result
@dataclass
class OptimiseResult:
    """What a search found.

    Attributes:
        evaluations: Every evaluated design, in order.
        best: The best feasible design of the search.
        convergence: ``(distinct designs evaluated, best objective so far)`` after each design of the search.
        front: Indices into ``evaluations`` of the non-dominated feasible designs (on ``objectives``).
        hypervolume: Hypervolume of the front (normalised objectives, see :func:`front_points`).
        restarts: CMA-ES runs (1 + restarts used); generations for NSGA-II.
        rejected: Designs the search proposed that violate the constraints (not evaluated).
        searched: Indices into ``evaluations`` of the designs the search visited, in order.

    """

    config: OptimiseConfig
    evaluations: list[Evaluation]
    best: Evaluation
    normalisation: NormalisationInfo
    convergence: list[tuple[int, float]]
    front: list[int]
    hypervolume: float
    restarts: int
    rejected: int
    stats: SweepStats
    seconds: float
    evaluator: DesignEvaluator = field(repr=False)
    searched: list[int] = field(default_factory=list)

    @property
    def search_evaluations(self) -> int:
        """Distinct designs the search visited (a sample design it visits counts; the rest of the sample not)."""
        return len(self.searched)


def run_optimise(
    config: OptimiseConfig,
    *,
    cache: DesignCache | None = None,
    executor: str | None = None,
    workers: int | None = None,
    quiet: bool = False,
) -> OptimiseResult:
    """Search the design space of ``config``.

    Args:
        config: The space, the search and the study settings.
        cache: The design cache (``DesignCache(None)``: none).
        executor: ``serial`` or ``processes`` (default: :func:`~hand_design.study.sweep.default_executor`).
        workers: Worker processes for ``processes``.
        quiet: No progress bar or log lines.

    Raises:
        ConfigError: The method's package is missing, or the normalisation cannot apply.
        NoFeasiblePairError: No evaluated design is feasible.

    """
    t0 = time.perf_counter()
    cache = cache or DesignCache(None)
    executor = executor or default_executor()
    if executor not in ("serial", "processes"):
        raise ConfigError("executor", f"optimise runs on 'serial' or 'processes', not {executor!r}")
    obj = config.objective
    require_method(config.optimiser.method)
    if config.source is not None:
        for name in config.source.unchanged_variables(config.space.variables):
            log.warning("variable %r: its bounds leave the template's URDF as its default does (no effect)", name)
        if not quiet:
            log.info("voxel edge %.6g (%s)", config.source.sampling.voxel_size, config.source.voxel_source)
    with ExitStack() as stack:
        pool = stack.enter_context(worker_pool(workers)) if executor == "processes" else None
        ev = DesignEvaluator(
            config.space, config.study.metrics, finger_terms=obj.finger_terms, cache=cache,
            executor=executor, pool=pool, source=config.source,
        )  # fmt: skip
        info = normalise(config, ev, cache, executor, pool, quiet)
        ev.objective = lambda terms: weighted(terms, info.values, obj.weights)
        ev.rescore()
        if not quiet:
            log.info("normalisation: %s", info.description)
        search, runs = _search(config, ev, info.values, quiet)
    return _result(config, ev, info, search, runs, t0)


def _search(config: OptimiseConfig, ev: DesignEvaluator, norm: Normalisation, quiet: bool) -> tuple[Search, int]:
    """Run the configuration's search on ``ev``; the search's record, and its runs (restarts, generations)."""
    opt = config.optimiser
    designs = config.space.enumerate() if opt.method == "exhaustive" else None
    total = len(designs) if designs is not None else opt.budget
    progress = Progress(total, f"{opt.method} search", quiet=quiet)
    search = Search(ev, total, progress)
    if designs is not None:
        runs = 1
        for start in range(0, len(designs), 256):
            search.evaluate(designs[start : start + 256])
    elif opt.method == "cmaes":
        runs = run_cmaes(config, search)
    else:
        runs = run_nsga2(config, search, norm)
    progress.close(f"{search.count} designs evaluated")
    return search, runs


def _result(
    config: OptimiseConfig, ev: DesignEvaluator, info: NormalisationInfo, search: Search, runs: int, t0: float
) -> OptimiseResult:
    """The result of a finished search: its best design, its front and their hypervolume.

    Raises:
        NoFeasiblePairError: No design the search visited is feasible.

    """
    obj = config.objective
    evals = ev.evaluations
    searched = [evals[e.index] for e in search.seen.values()]  # rescored objects, in visiting order
    if info.stats is not None:  # the relaxed set's sweep counts as the run's work too
        ev.add_stats(info.stats)
    found = [e for e in searched if e.feasible]
    if not found:
        raise NoFeasiblePairError(f"none of the {search.count} designs the search evaluated is feasible")
    best = max(found, key=lambda e: (e.objective, -e.index))
    front = []  # a weighted search has no front to speak of
    if config.optimiser.method != "cmaes":
        front = [searched[i].index for i in pareto_indices(searched, obj.objectives, info.values)]
    hv = 0.0
    if front:
        pts = front_points(found, obj.objectives, info.values)
        hv = hypervolume(front_points([evals[i] for i in front], obj.objectives, info.values), reference_point(pts))
    return OptimiseResult(
        config=config, evaluations=evals, best=best, normalisation=info, convergence=search.convergence,
        front=front, hypervolume=hv, restarts=runs, rejected=ev.rejected, stats=ev.stats,
        seconds=time.perf_counter() - t0, evaluator=ev, searched=[e.index for e in searched],
    )  # fmt: skip
