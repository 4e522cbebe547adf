"""Search a design space: exhaustive, CMA-ES (``cma``) or NSGA-II (``pymoo``), over cached evaluations.

Each design of a :class:`~hand_design.study.space.ParameterSpace` is a whole hand.
Its thumb and its fingers are evaluated as the study's chain jobs
(:class:`~hand_design.study.sweep.DesignJob`): the thumb job holds only the
thumb's parameters, and the four fingers make one job when they share every
parameter but their base offsets (the paper's fingers), else one job each. So
two designs that share a chain share its evaluation, within a run (in memory)
and across runs (the design cache), and a run on the paper's space shares the
cache of ``hand-design reproduce``. An interrupted run resumes from the cache.
A design of a template's space (:mod:`hand_design.study.optimise_template`) is
evaluated whole: one job per design (expand, build, every chain of the spec),
cached by its URDF text, its spec and its sampling, through the same sweep.

The objective is the study's, ``f = c1 z1/z_m + c2 z2/z_w - c3 z3/z_s + c4 z2p/z_p``
(:func:`hand_design.study.pairs.objective`; ``z2`` of the objective's overlap term,
``z2o`` or ``z2p``), maximised. Its normalisation
values come from the paper's relaxed set when the space is the paper's design
set (``normalisation.method = "auto"`` or ``"paper"``); otherwise from a
sample of the space (``"sample"``: ``samples`` designs drawn with ``seed``,
the same maxima over its feasible designs); from every feasible design of a
finite space (``"space"``, at most :data:`~hand_design.study.space_toml.MAX_SPACE_DESIGNS`);
or as given (``"fixed"``). A design is *feasible* when it
meets the constraints and its thumb's workspace overlaps every finger's.

The searches are deterministic for a seed: CMA-ES runs on the free variables'
unit cube (each coordinate snapped to its grid before evaluation), with
restarts from random points and a doubled population each time (IPOP); NSGA-II
runs on the same cube with the designs snapped by a repair step, constraint
violations as pymoo's inequality constraints. Both stop at ``budget`` distinct
designs. Every evaluated design is kept (:attr:`OptimiseResult.evaluations`).
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Mapping, Sequence
from contextlib import ExitStack
from dataclasses import dataclass, field

import numpy as np

from ..exceptions import ConfigError, NoFeasiblePairError
from ..hand_parameters import DESIGN_PARAMETERS, HandParameters
from ..metrics import ChainMetrics, MetricSettings, PairTerms, pair_terms
from ..params import FINGER_NAMES
from .cache import DesignCache
from .optimise_config import OptimiseConfig
from .optimise_normalisation import NormalisationInfo, normalise
from .optimise_normalisation import is_paper_space as is_paper_space  # re-exported: the search's API
from .optimise_normalisation import sample_normalisation as sample_normalisation
from .optimise_template import TemplateJob, TemplateSource, spec_terms
from .pairs import Normalisation, weighted_terms
from .pareto import hypervolume, nondominated
from .space import ParameterSpace
from .sweep import DesignJob, Progress, SweepStats, WorkerPool, default_executor, sweep, worker_pool

log = logging.getLogger("hand_design.study")

#: Parameters of the thumb's job; every other design parameter belongs to the fingers.
THUMB_PARAMETERS: tuple[str, ...] = tuple(p for p in DESIGN_PARAMETERS if p.startswith("thumb_"))
FINGER_PARAMETERS: tuple[str, ...] = tuple(p for p in DESIGN_PARAMETERS if not p.startswith("thumb_"))
#: A CMA-ES run ends after this many generations in a row that propose no design the search has not visited.
STALL_GENERATIONS = 10
#: Objective value (minimised, internally) of a design that violates the constraints or is infeasible.
PENALTY = 1e3


def _require(module: str, method: str) -> None:
    import importlib.util

    if importlib.util.find_spec(module) is None:
        raise ConfigError(
            "optimiser.method",
            f"{method} needs the {module!r} package: pip install 'hand_design[optimise]'",
        )


@dataclass(frozen=True)
class Evaluation:
    """One evaluated design.

    Attributes:
        index: Order of evaluation (0-based).
        values: ``{variable: value}`` [length, or rad].
        stage: ``"normalisation"`` (a sample design) or ``"search"``.
        terms: Its terms.
        objective: The weighted objective (NaN when infeasible).

    """

    index: int
    values: Mapping[str, float]
    stage: str
    terms: PairTerms
    objective: float = math.nan

    @property
    def feasible(self) -> bool:
        """Its thumb overlaps every finger."""
        return self.terms.feasible


def term_value(terms: PairTerms, name: str, overlap_term: str = "z2o") -> float:
    """Term ``name`` of one design; ``z2`` is ``0.5 z2w + 0.5 z2p`` when ``overlap_term`` is ``"z2p"``."""
    if name == "z2" and overlap_term == "z2p":
        return 0.5 * terms.z2w + 0.5 * terms.z2p
    return float(getattr(terms, name))


def weighted(terms: PairTerms, norm: Normalisation, weights: Sequence[float]) -> float:
    """The study's objective of one design (NaN when infeasible), the same sum as :func:`~.pairs.objective`.

    ``z2`` is that of the normalisation's overlap term; ``weights`` are 3 or 4 (c4: z2p).

    Raises:
        NoFeasiblePairError: A weighted term's normaliser is 0 or NaN.

    """
    if not terms.feasible:
        return math.nan
    f = 0.0
    for _, c, name, sign, scale in weighted_terms(norm, weights, norm.overlap_term):
        f += sign * c * term_value(terms, name, norm.overlap_term) / scale
    return f


class DesignEvaluator:
    """Evaluates designs of a space, each chain job once (memory, then the design cache)."""

    def __init__(
        self,
        space: ParameterSpace,
        settings: MetricSettings,
        *,
        finger_terms: str,
        cache: DesignCache,
        executor: str | None = None,
        pool: WorkerPool | None = None,
        quiet: bool = True,
        source: TemplateSource | None = None,
    ) -> None:
        self.space, self.settings, self.finger_terms, self.source = space, settings, finger_terms, source
        self._designs: dict[tuple[float, ...], TemplateJob] = {}  # a template space's job of each design
        self._metrics: dict[str, tuple[ChainMetrics, ...]] = {}  # ... and its chains' metrics, by cache key
        self.cache, self.executor, self.pool, self.quiet = cache, executor or default_executor(), pool, quiet
        self._chains: dict[DesignJob, tuple[ChainMetrics, ...]] = {}
        self._thumb_jobs: dict[tuple[float, ...], DesignJob] = {}
        self._finger_jobs: dict[tuple[float, ...], list[DesignJob]] = {}
        self._done: dict[tuple[float, ...], Evaluation] = {}
        self.evaluations: list[Evaluation] = []
        self.rejected = 0
        self.stats = SweepStats()
        self.objective: Callable[[PairTerms], float] | None = None

    def jobs(self, params: HandParameters) -> tuple[DesignJob, list[DesignJob]]:
        """The thumb job and the finger job(s) of a hand (each holding only its chains' parameters).

        Jobs are memoised on the values of their parameters: designs that share a
        chain's values share its job without building it again.
        """
        base, s = self.space.base, self.settings
        assert base is not None, "a paper space's jobs"
        thumb_values = tuple(params.value(p) for p in THUMB_PARAMETERS)
        thumb = self._thumb_jobs.get(thumb_values)
        if thumb is None:
            thumb_hand = base.with_values(dict(zip(THUMB_PARAMETERS, thumb_values)))
            thumb = self._thumb_jobs[thumb_values] = DesignJob("thumb", thumb_hand.thumb, thumb_hand, s)
        finger_values = tuple(params.value(p) for p in FINGER_PARAMETERS)
        fingers = self._finger_jobs.get(finger_values)
        if fingers is None:
            fingers = self._finger_jobs[finger_values] = self._fingers(dict(zip(FINGER_PARAMETERS, finger_values)))
        return thumb, fingers

    def _fingers(self, values: dict[str, float]) -> list[DesignJob]:
        base, s = self.space.base, self.settings
        assert base is not None, "a paper space's jobs"
        finger_hand = base.with_values(values)
        if finger_hand.fingers_identical:
            return [DesignJob("finger", finger_hand.finger, finger_hand, s)]
        out = []
        for f in FINGER_NAMES:
            hand = base.with_values({p: v for p, v in values.items() if p.startswith(f"{f}_") or p == "finger_d"})
            out.append(DesignJob(f, hand.lengths_of(f), hand, s))
        return out

    def known(self, values: Mapping[str, float]) -> Evaluation | None:
        """The evaluation of a design evaluated before, or None."""
        return self._done.get(self.space.key(values))

    def _design_job(self, values: Mapping[str, float]) -> TemplateJob:
        """The job of a template space's design (memoised on its key)."""
        assert self.source is not None
        k = self.space.key(values)
        job = self._designs.get(k)
        if job is None:
            job = self._designs[k] = self.source.job(self.space.parameter_values(values))
        return job

    def _run(self, todo: Sequence[DesignJob] | Sequence[TemplateJob]) -> list[tuple[ChainMetrics, ...]]:
        results, stats = sweep(  # a TemplateJob is a job of the sweep too (sweep.evaluate_job)
            todo,  # type: ignore[arg-type]
            cache=self.cache,
            executor=self.executor,
            quiet=True,
            calibrate=False,
            pool=self.pool,  # type: ignore[arg-type]
        )
        self.stats.computed += stats.computed
        self.stats.cached += stats.cached
        self.stats.corrupt += stats.corrupt
        return results

    def _evaluate_designs(self, designs: Sequence[Mapping[str, float]], stage: str) -> None:
        """Evaluate a template space's designs: one job each, a URDF evaluated once."""
        assert self.source is not None
        space, spec, sampling = self.space, self.source.spec, self.source.sampling
        plan: dict[tuple[float, ...], tuple[Mapping[str, float], str]] = {}
        todo: dict[str, TemplateJob] = {}
        for d in designs:
            k = space.key(d)
            if k in self._done or k in plan:
                continue
            if space.violation(d) > 0:
                self.rejected += 1
                continue
            job = self._design_job(d)
            key = job.cache_key(job.urdf_text)
            plan[k] = (d, key)
            if key not in self._metrics:
                todo.setdefault(key, job)
        if todo:
            self._metrics.update(zip(todo, self._run(list(todo.values()))))
        for k, (d, key) in plan.items():
            terms = spec_terms(self._metrics[key], spec, sampling)
            f = math.nan if self.objective is None else self.objective(terms)
            ev = Evaluation(len(self.evaluations), dict(d), stage, terms, f)
            self.evaluations.append(ev)
            self._done[k] = ev

    def evaluate(self, designs: Sequence[Mapping[str, float]], stage: str = "search") -> list[Evaluation | None]:
        """Evaluate designs (None for one that violates the constraints); repeated designs cost nothing."""
        if self.source is not None:
            self._evaluate_designs(designs, stage)
            return [self._done.get(self.space.key(d)) for d in designs]
        space = self.space
        plan: dict[tuple[float, ...], tuple[Mapping[str, float], DesignJob, list[DesignJob]]] = {}
        for d in designs:
            k = space.key(d)
            if k in self._done or k in plan:
                continue
            if space.violation(d) > 0:
                self.rejected += 1
                continue
            plan[k] = (d, *self.jobs(space.params(d)))
        todo = list(dict.fromkeys(j for _, t, fs in plan.values() for j in (t, *fs) if j not in self._chains))
        if todo:
            self._chains.update(zip(todo, self._run(todo)))
        for k, (d, t, fs) in plan.items():
            thumb = self._chains[t][0]
            if len(fs) == 1 and fs[0].kind == "finger":
                fingers = dict(zip(FINGER_NAMES, self._chains[fs[0]]))
            else:
                fingers = {j.kind: self._chains[j][0] for j in fs}
            terms = pair_terms(thumb, fingers, finger_terms=self.finger_terms, opposition=self.settings.opposition)
            f = math.nan if self.objective is None else self.objective(terms)
            ev = Evaluation(len(self.evaluations), dict(d), stage, terms, f)
            self.evaluations.append(ev)
            self._done[k] = ev
        return [self._done.get(space.key(d)) for d in designs]

    def rescore(self) -> None:
        """Recompute every evaluation's objective (after the normalisation is known)."""
        assert self.objective is not None
        for i, ev in enumerate(self.evaluations):
            new = Evaluation(ev.index, ev.values, ev.stage, ev.terms, self.objective(ev.terms))
            self.evaluations[i] = new
            self._done[self.space.key(ev.values)] = new

    def chain_metrics(self, values: Mapping[str, float]) -> dict[str, ChainMetrics]:
        """``{chain: metrics}`` of an evaluated design."""
        if self.source is not None:
            job = self._design_job(values)
            return dict(zip(self.source.spec.names, self._metrics[job.cache_key(job.urdf_text)]))
        t, fs = self.jobs(self.space.params(values))
        out = {"thumb": self._chains[t][0]}
        if len(fs) == 1 and fs[0].kind == "finger":
            out.update(zip(FINGER_NAMES, self._chains[fs[0]]))
        else:
            out.update({j.kind: self._chains[j][0] for j in fs})
        return out


# ---------------------------------------------------------------------- result
@dataclass
class OptimiseResult:
    """What a search found.

    Attributes:
        config: The configuration.
        evaluations: Every evaluated design, in order.
        best: The best feasible design of the search.
        normalisation: The normalisation used.
        convergence: ``(distinct designs evaluated, best objective so far)`` after each design of the search.
        front: Indices into ``evaluations`` of the non-dominated feasible designs (on ``objectives``).
        hypervolume: Hypervolume of the front (normalised objectives, see :func:`front_points`).
        restarts: CMA-ES runs (1 + restarts used); generations for NSGA-II.
        rejected: Designs the search proposed that violate the constraints (not evaluated).
        stats: Chain jobs computed and taken from the cache.
        seconds: Wall time.
        evaluator: The evaluator (its chain metrics, for figures).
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


def front_points(evals: Sequence[Evaluation], objectives: Sequence[str], norm: Normalisation) -> np.ndarray:
    """Minimised, normalised objective values (n, k): ``-z/scale`` for z1, z2, z2w, z2o, z2p and ``z3/z_s``.

    ``z2`` is that of the normalisation's overlap term.
    """
    scale = {"z1": norm.z_m, "z2": norm.z_w, "z3": norm.z_s, "z2w": norm.max_z2w, "z2o": norm.max_z2o, "z2p": norm.z_p}
    cols = []
    for t in objectives:
        v = np.array([term_value(e.terms, t, norm.overlap_term) for e in evals], dtype=np.float64) / (scale[t] or 1.0)
        cols.append(v if t == "z3" else -v)
    return np.stack(cols, axis=1) if cols else np.zeros((0, 0))


def reference_point(points: np.ndarray) -> np.ndarray:
    """The hypervolume's reference point: the worst value of each objective over ``points``, plus 1e-9."""
    return points.max(axis=0) + 1e-9


def pareto_indices(evals: Sequence[Evaluation], objectives: Sequence[str], norm: Normalisation) -> list[int]:
    """Indices (into ``evals``) of the non-dominated feasible designs."""
    ok = [i for i, e in enumerate(evals) if e.feasible]
    if not ok:
        return []
    mask = nondominated(front_points([evals[i] for i in ok], objectives, norm))
    return [i for i, m in zip(ok, mask) if m]


# ---------------------------------------------------------------------- searches
class _Budget(Exception):
    """The search has evaluated its budget of distinct designs."""


class _Search:
    """Evaluation bookkeeping shared by the methods: budget, convergence, progress."""

    def __init__(self, evaluator: DesignEvaluator, budget: int, progress: Progress) -> None:
        self.ev, self.budget, self.progress = evaluator, budget, progress
        self.count = 0
        self.seen: dict[tuple[float, ...], Evaluation] = {}
        self.best = -math.inf
        self.convergence: list[tuple[int, float]] = []

    def evaluate(self, designs: list[dict[str, float]]) -> list[Evaluation | None]:
        """Evaluate designs, counting the ones the search has not visited against the budget; record convergence.

        A design evaluated before for the normalisation sample costs no computation, but
        counts as visited.

        Raises:
            _Budget: The designs hold more unvisited ones than the budget has left (those that fit are evaluated).

        """
        space, ev = self.ev.space, self.ev
        unique = {space.key(d): d for d in designs}
        fresh = [k for k, d in unique.items() if k not in self.seen and space.violation(d) == 0]
        room = self.budget - self.count
        over = len(fresh) > room
        if over:
            fresh = fresh[:room]
            allowed = set(fresh)
            designs = [d for d in designs if space.key(d) in allowed]
        out = ev.evaluate(designs, "search")
        for k in fresh:
            e = ev.known(unique[k])
            assert e is not None
            self.seen[k] = e
            self.count += 1
            if e.feasible and e.objective > self.best:
                self.best = e.objective
            self.convergence.append((self.count, self.best))
            self.progress.update()
        if over:
            raise _Budget
        return out


def _fitness(e: Evaluation | None, violation: float) -> float:
    """CMA-ES / NSGA-II value to minimise: -f, or a penalty growing with the violation."""
    if e is None:
        return PENALTY + violation
    if not e.feasible:
        return PENALTY
    return -e.objective


def run_cmaes(config: OptimiseConfig, search: _Search) -> int:
    """CMA-ES with IPOP restarts on the free variables' unit cube; returns the runs made."""
    _require("cma", "cmaes")
    import cma

    opt = config.optimiser
    space = search.ev.space
    n = len(space.free)
    dim = max(n, 2)  # CMA-ES needs two coordinates; a second one is ignored for a one-variable space
    rng = np.random.default_rng(opt.seed)
    x0 = np.full(dim, 0.5)
    x0[:n] = space.to_unit(space.snap([v.snap((v.lower + v.upper) / 2) for v in space.free]))
    runs = 0
    popsize = opt.population or (4 + int(3 * math.log(dim)))
    steps = [1.0 if v.step is None or v.upper == v.lower else v.step / (v.upper - v.lower) for v in space.free]
    try:
        for r in range(opt.restarts + 1):
            runs += 1
            options = {
                "bounds": [0.0, 1.0], "seed": opt.seed * 1000 + r + 1, "popsize": popsize * 2**r,
                "verbose": -9, "tolfun": 1e-12, "tolx": 1e-6, "maxiter": 10_000,
                "minstd": [0.5 * s if s < 1 else 0.0 for s in steps] + [0.0] * (dim - n),
            }  # fmt: skip
            es = cma.CMAEvolutionStrategy(list(x0), opt.sigma0, options)
            stalled = 0
            while not es.stop() and stalled < STALL_GENERATIONS:
                xs = es.ask()
                designs = [space.from_unit(x[:n]) for x in xs]
                before = search.count
                evs = search.evaluate(designs)
                es.tell(xs, [_fitness(e, space.violation(d)) for e, d in zip(evs, designs)])
                stalled = 0 if search.count > before else stalled + 1
            x0 = rng.random(dim)
    except _Budget:
        pass
    return runs


def run_nsga2(config: OptimiseConfig, search: _Search, norm: Normalisation) -> int:
    """NSGA-II (pymoo) on the free variables' unit cube; returns the generations run."""
    _require("pymoo", "nsga2")
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.problem import Problem
    from pymoo.core.repair import Repair
    from pymoo.optimize import minimize

    opt, objectives = config.optimiser, config.objective.objectives
    space = search.ev.space
    n = len(space.free)

    def snapped(x: np.ndarray) -> np.ndarray:
        return np.array([space.to_unit(space.from_unit(row)) for row in x])

    class Snap(Repair):  # type: ignore[misc]
        def _do(self, problem: object, X: np.ndarray, **kwargs: object) -> np.ndarray:
            return snapped(np.clip(X, 0.0, 1.0))

    class HandProblem(Problem):  # type: ignore[misc]
        def __init__(self) -> None:
            super().__init__(n_var=n, n_obj=len(objectives), n_ieq_constr=1, xl=0.0, xu=1.0)

        def _evaluate(self, X: np.ndarray, out: dict, *args: object, **kwargs: object) -> None:
            designs = [space.from_unit(x) for x in X]
            evs = search.evaluate(designs)
            F = np.full((len(X), len(objectives)), PENALTY)
            G = np.zeros((len(X), 1))
            for i, (e, d) in enumerate(zip(evs, designs)):
                if e is None:
                    G[i, 0] = 1.0 + space.violation(d)
                elif not e.feasible:
                    G[i, 0] = 1.0
                else:
                    F[i] = front_points([e], objectives, norm)[0]
            out["F"], out["G"] = F, G

    gens = 0
    pop = opt.population or 40

    def count(algorithm: object) -> None:
        nonlocal gens
        gens += 1

    try:
        minimize(
            HandProblem(), NSGA2(pop_size=pop, repair=Snap(), eliminate_duplicates=True),
            ("n_gen", opt.generations), seed=opt.seed, verbose=False, callback=count,
        )  # fmt: skip
    except _Budget:
        pass
    return gens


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
    opt, obj = config.optimiser, config.objective
    if opt.method in ("cmaes", "nsga2"):
        _require("cma" if opt.method == "cmaes" else "pymoo", opt.method)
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
        designs = config.space.enumerate() if opt.method == "exhaustive" else None
        total = len(designs) if designs is not None else opt.budget
        progress = Progress(total, f"{opt.method} search", quiet=quiet)
        search = _Search(ev, total, progress)
        if designs is not None:
            runs = 1
            for start in range(0, len(designs), 256):
                search.evaluate(designs[start : start + 256])
        elif opt.method == "cmaes":
            runs = run_cmaes(config, search)
        else:
            runs = run_nsga2(config, search, info.values)
        progress.close(f"{search.count} designs evaluated")
    evals = ev.evaluations
    searched = [evals[e.index] for e in search.seen.values()]  # rescored objects, in visiting order
    if info.stats is not None:  # the relaxed set's sweep counts as the run's work too
        ev.stats.computed += info.stats.computed
        ev.stats.cached += info.stats.cached
        ev.stats.corrupt += info.stats.corrupt
    found = [e for e in searched if e.feasible]
    if not found:
        raise NoFeasiblePairError(f"none of the {search.count} designs the search evaluated is feasible")
    best = max(found, key=lambda e: (e.objective, -e.index))
    front = []  # a weighted search has no front to speak of
    if opt.method != "cmaes":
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
