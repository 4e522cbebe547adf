"""The searches of ``hand-design optimise``: CMA-ES (``cma``) and NSGA-II (``pymoo``) over a space's unit cube."""

from __future__ import annotations

import importlib.util
import math

import numpy as np

from ..exceptions import ConfigError
from .optimise_config import SEED_LIMIT, OptimiseConfig, cmaes_popsize
from .optimise_evaluator import DesignEvaluator, Evaluation, front_points
from .pairs import Normalisation
from .sweep import Progress

#: A CMA-ES run ends after this many generations in a row that propose no design the search has not visited.
STALL_GENERATIONS = 10
#: Objective value (minimised, internally) of a design that violates the constraints or is infeasible.
PENALTY = 1e3


def require_method(method: str) -> None:
    """Raise :class:`~hand_design.exceptions.ConfigError` if the package of search ``method`` is missing."""
    module = {"cmaes": "cma", "nsga2": "pymoo"}.get(method)
    if module is not None and importlib.util.find_spec(module) is None:
        raise ConfigError(
            "optimiser.method", f"{method} needs the {module!r} package: pip install 'hand_design[optimise]'"
        )


class _Budget(Exception):
    """The search has evaluated its budget of distinct designs."""


class Search:
    """Evaluates designs for a method, counts the distinct ones against the budget and records the convergence."""

    def __init__(self, evaluator: DesignEvaluator, budget: int, progress: Progress) -> None:
        self.ev, self.budget, self.progress = evaluator, budget, progress
        self.count = 0
        self.seen: dict[tuple[float, ...], Evaluation] = {}
        self.best = -math.inf
        self.convergence: list[tuple[int, float]] = []
        self.proposed: set[tuple[float, ...]] = set()
        space = evaluator.space
        self.points = math.prod(v.count or 1 for v in space.free) if space.is_finite else math.inf

    @property
    def exhausted(self) -> bool:
        """Every grid point of a finite space has been proposed: no restart or generation can find another."""
        return len(self.proposed) >= self.points

    def evaluate(self, designs: list[dict[str, float]]) -> list[Evaluation | None]:
        """Evaluate designs, counting the ones the search has not visited against the budget; record convergence.

        Raises _Budget when the designs have more unvisited ones than the budget has left; those that fit are evaluated.
        """
        space, ev = self.ev.space, self.ev
        unique = {space.key(d): d for d in designs}
        self.proposed.update(unique)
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


def run_cmaes(config: OptimiseConfig, search: Search) -> int:
    """CMA-ES with IPOP restarts on the free variables' unit cube; returns the runs made."""
    require_method("cmaes")
    import cma

    opt = config.optimiser
    space = search.ev.space
    n = len(space.free)
    dim = max(n, 2)  # CMA-ES needs two coordinates; a second one is ignored for a one-variable space
    rng = np.random.default_rng(opt.seed)
    x0 = np.full(dim, 0.5)
    x0[:n] = space.to_unit(space.snap([v.snap((v.lower + v.upper) / 2) for v in space.free]))
    runs = 0
    popsize = cmaes_popsize(opt.population, n)
    steps = [1.0 if v.step is None or v.upper == v.lower else v.step / (v.upper - v.lower) for v in space.free]
    try:
        for r in range(opt.restarts + 1):
            runs += 1
            options = {
                "bounds": [0.0, 1.0], "seed": 1 + (opt.seed * 1000 + r) % (SEED_LIMIT - 1), "popsize": popsize * 2**r,
                "verbose": -9, "tolfun": 1e-12, "tolx": 1e-6, "maxiter": 10_000,
                "minstd": [0.5 * s if s < 1 else 0.0 for s in steps] + [0.0] * (dim - n),
            }  # fmt: skip
            es = cma.CMAEvolutionStrategy(list(x0), opt.sigma0, options)
            stalled = 0
            while not es.stop() and stalled < STALL_GENERATIONS and not search.exhausted:
                xs = es.ask()
                designs = [space.from_unit(x[:n]) for x in xs]
                before = search.count
                evs = search.evaluate(designs)
                es.tell(xs, [_fitness(e, space.violation(d)) for e, d in zip(evs, designs)])
                stalled = 0 if search.count > before else stalled + 1
            if search.exhausted:
                break
            x0 = rng.random(dim)
    except _Budget:
        pass
    return runs


def run_nsga2(config: OptimiseConfig, search: Search, norm: Normalisation) -> int:
    """NSGA-II (pymoo) on the free variables' unit cube; returns the generations run."""
    require_method("nsga2")
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.problem import Problem
    from pymoo.core.repair import Repair
    from pymoo.optimize import minimize

    opt, objectives = config.optimiser, config.objective.objectives
    space = search.ev.space
    n = len(space.free)

    class Snap(Repair):  # type: ignore[misc]
        def _do(self, problem: object, X: np.ndarray, **kwargs: object) -> np.ndarray:
            return np.array([space.to_unit(space.from_unit(row)) for row in np.clip(X, 0.0, 1.0)])

    class HandProblem(Problem):  # type: ignore[misc]
        def __init__(self) -> None:
            super().__init__(n_var=n, n_obj=len(objectives), n_ieq_constr=1, xl=0.0, xu=1.0)

        def _evaluate(self, X: np.ndarray, out: dict, *args: object, **kwargs: object) -> None:
            designs = [space.from_unit(x) for x in X]
            if search.exhausted:
                raise _Budget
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

    generations: list[object] = []  # the algorithm, once per generation
    try:
        minimize(
            HandProblem(), NSGA2(pop_size=opt.population or 40, repair=Snap(), eliminate_duplicates=True),
            ("n_gen", opt.generations), seed=opt.seed, verbose=False, callback=generations.append,
        )  # fmt: skip
    except _Budget:
        pass
    return len(generations)
