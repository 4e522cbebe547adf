"""Search a design space: exhaustive, CMA-ES (``cma``) or NSGA-II (``pymoo``), over cached evaluations.

The objective's normalisation, ``[normalisation] method``, is ``paper`` (the paper's relaxed set), ``sample``,
``space``, ``fixed`` or ``auto`` (``paper`` on the paper's design set, else ``sample``); see docs/method.md, "Design
spaces beyond the paper" and "Weights and normalisation methods".
"""

from __future__ import annotations

import logging
import math
import time
from contextlib import ExitStack
from dataclasses import dataclass, field

from ..exceptions import ConfigError, HandDesignError, NoFeasiblePairError
from ..params import FINGER_NAMES
from .cache import DesignCache
from .executors import WorkerPool, default_executor, worker_pool
from .optimise_config import OptimiseConfig, check_space_normalisation
from .optimise_evaluator import DesignEvaluator, Evaluation, front_points, pareto_indices, reference_point, weighted
from .optimise_search import Search, require_method, run_cmaes, run_nsga2
from .pairs import Normalisation, normalisation, term_maxima
from .pareto import hypervolume
from .run import evaluate_designs
from .space_designs import check_blocks
from .sweep import Progress, SweepStats

log = logging.getLogger("hand_design.study")


@dataclass(frozen=True)
class NormalisationInfo:
    """The normalisation values, their method, a line for the report, the designs (or pairs) they came from.

    ``stats`` are the chain jobs of the relaxed set's sweep (``paper``).
    """

    values: Normalisation
    method: str
    description: str
    samples: int
    seed: int | None = None
    stats: SweepStats | None = field(default=None, compare=False)


def is_paper_space(config: OptimiseConfig) -> bool:
    """Whether the space's designs are exactly the paper's design set of ``config.study`` (same hand otherwise)."""
    space, study = config.space, config.study
    if config.source is not None:
        return False
    lengths = {"thumb_metacarpal", "thumb_proximal", "thumb_distal", "index_proximal", "index_middle", "index_distal"}
    if not space.is_finite or {v.name for v in space.variables} != lengths:
        return False
    try:
        designs = space.enumerate(limit=100_000)
    except HandDesignError:
        return False
    paper = study.design_space()
    want = {(t, f) for t in paper.thumb for f in paper.finger}
    if len(designs) != len(want):
        return False
    got = set()
    for d in designs:
        p = space.params(d)
        fingers = {p.lengths_of(f) for f in FINGER_NAMES}
        if len(fingers) != 1 or p != study.hand.with_lengths(thumb=p.thumb, finger=p.finger):
            return False
        got.add((tuple(round(x, 9) for x in p.thumb), tuple(round(x, 9) for x in p.finger)))
    return got == {(tuple(round(x, 9) for x in t), tuple(round(x, 9) for x in f)) for t, f in want}


def paper_normalisation(config: OptimiseConfig, cache: DesignCache, executor: str | None, pool: WorkerPool | None,
                        quiet: bool) -> NormalisationInfo:  # fmt: skip
    """The paper's normalisation: the maxima over the feasible pairs of the relaxed (normalisation) set."""
    study = config.study
    norm = study.normalisation_space()
    sweep_args = {"executor": executor, "pool": pool, "desc": "normalisation set"}
    table, _, _, stats = evaluate_designs(study, norm.thumb, norm.finger, cache, quiet, **sweep_args)
    values = normalisation(table)
    n = len(norm.thumb) * len(norm.finger)
    return NormalisationInfo(
        values, "paper", f"the paper's relaxed set: {len(norm.thumb)} thumb x {len(norm.finger)} finger designs "
        f"({n:,} pairs, {values.feasible_pairs:,} feasible)", n, stats=stats,
    )  # fmt: skip


def _maxima(ev: DesignEvaluator, designs: list[dict[str, float]], what: str, term: str) -> tuple[Normalisation, int]:
    """The maxima of the terms over the feasible designs, and the designs evaluated (``z_w`` by ``term``)."""
    evs = [e for e in ev.evaluate(designs, stage="normalisation") if e is not None]
    ok = [e.terms for e in evs if e.feasible]
    if not ok:
        raise NoFeasiblePairError(
            f"none of the {len(evs)} {what} is feasible (a finger never overlaps the thumb); "
            "the objective cannot be normalised"
        )
    return term_maxima({k: [getattr(t, k) for t in ok] for k in ("z1", "z2w", "z2o", "z3", "z2p")}, term), len(evs)


def fixed_normalisation(config: OptimiseConfig) -> NormalisationInfo:
    """The normalisation values the configuration gives (``method = "fixed"``)."""
    n = config.normalisation
    assert n.z_m is not None and n.z_w is not None and n.z_s is not None
    z_p = math.nan if n.z_p is None else float(n.z_p)
    values = Normalisation(
        z_m=float(n.z_m), z_w=float(n.z_w), z_s=float(n.z_s), max_z2w=float(n.z_w), max_z2o=float(n.z_w),
        feasible_pairs=0, z_p=z_p, overlap_term=config.objective.overlap_term,
    )  # fmt: skip
    text = f"as given: z_m = {n.z_m:.6g}, z_w = {n.z_w:.6g}, z_s = {n.z_s:.6g}" + (
        f", z_p = {n.z_p:.6g}" if n.z_p is not None else ""
    )
    return NormalisationInfo(values, "fixed", text, 0)


def normalise(
    config: OptimiseConfig,
    evaluator: DesignEvaluator,
    cache: DesignCache,
    executor: str | None,
    pool: WorkerPool | None,
    quiet: bool,
) -> NormalisationInfo:
    """The normalisation ``config`` asks for (see the module docstring).

    Raises ConfigError (``paper`` off the paper's design space; ``space`` on a continuous or too large space),
    NoFeasiblePairError (no design the normalisation evaluates is feasible).
    """
    method = config.normalisation.method
    if method == "paper" or (method == "auto" and is_paper_space(config)):  # (check_search checked 'paper')
        return paper_normalisation(config, cache, executor, pool, quiet)
    if method == "fixed":
        return fixed_normalisation(config)
    s, term = config.normalisation, config.objective.overlap_term
    if method == "space":  # every design of a finite space
        values, n = _maxima(evaluator, check_space_normalisation(evaluator.space), "designs of the space", term)
        text = f"every design of the space: {n} designs, {values.feasible_pairs} feasible"
        return NormalisationInfo(values, "space", text, n)
    values, n = _maxima(evaluator, evaluator.space.sample(s.samples, s.seed), "sampled designs", term)
    text = f"a sample of {n} designs of the space (seed {s.seed}; {values.feasible_pairs} feasible)"
    return NormalisationInfo(values, "sample", text, n, s.seed)


@dataclass
class OptimiseResult:
    """What a search found."""

    config: OptimiseConfig
    evaluations: list[Evaluation]
    best: Evaluation
    normalisation: NormalisationInfo
    convergence: list[tuple[int, float]]  # (distinct designs evaluated, best objective so far) after each one
    front: list[int]  # indices into ``evaluations`` of the non-dominated feasible designs (on ``objectives``)
    hypervolume: float
    restarts: int  # CMA-ES runs (1 + restarts used); generations for NSGA-II
    rejected: int  # designs the search proposed that violate the constraints (not evaluated)
    stats: SweepStats
    seconds: float
    evaluator: DesignEvaluator = field(repr=False)
    searched: list[int] = field(default_factory=list)  # indices into ``evaluations`` the search visited, in order

    @property
    def search_evaluations(self) -> int:
        """Distinct designs the search visited (a sample design it visits counts; the rest of the sample not)."""
        return len(self.searched)


def check_search(config: OptimiseConfig, executor: str | None = None) -> None:
    """The checks of :func:`run_optimise` that evaluate nothing: a CLI makes them before it writes anything.

    ConfigError: ``executor`` is not ``serial`` or ``processes``, the method's package is missing, ``paper``
    normalisation off the paper's space, no design satisfies a space without free variable; GridTooLargeError: an
    exhaustive search's linked block is too large.
    """
    if executor is not None and executor not in ("serial", "processes"):
        raise ConfigError("executor", f"optimise runs on 'serial' or 'processes', not {executor!r}")
    require_method(config.optimiser.method)
    if config.normalisation.method == "paper" and not is_paper_space(config):
        raise ConfigError(
            "normalisation.method",
            "'paper' needs the paper's design space (the paper's design set and hand); use 'sample', 'space', "
            "'fixed' or 'auto'",
        )
    if not config.space.free:
        config.space.sample(1, 0)  # its single design, or ConfigError
    elif config.optimiser.method == "exhaustive":
        check_blocks(config.space)


def run_optimise(
    config: OptimiseConfig,
    *,
    cache: DesignCache | None = None,
    executor: str | None = None,
    workers: int | None = None,
    quiet: bool = False,
) -> OptimiseResult:
    """Search the design space of ``config``.

    ``executor`` is ``serial`` or ``processes`` (default: :func:`~hand_design.study.executors.default_executor`). Raises
    ConfigError (the method's package is missing, or the normalisation cannot apply), NoFeasiblePairError (no evaluated
    design is feasible).
    """
    t0 = time.perf_counter()
    cache = cache or DesignCache(None)
    executor = executor or default_executor()
    check_search(config, executor)
    obj = config.objective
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
    designs = None
    if not config.space.free:  # every variable set by a sum: the space's single design
        designs = config.space.sample(1, 0)
    elif opt.method == "exhaustive":
        designs = config.space.enumerate()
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

    Raises NoFeasiblePairError (no design the search visited is feasible).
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
