"""How ``hand-design optimise`` evaluates designs (:class:`DesignEvaluator`) and scores them."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..hand_parameters import DESIGN_PARAMETERS, HandParameters
from ..metrics import ChainMetrics
from ..pair_terms import pair_terms
from ..params import FINGER_NAMES
from ..sampling import Sampling
from ..terms import Terms
from .cache import DesignCache
from .executors import WorkerPool, default_executor
from .jobs import DesignJob
from .optimise_template import TemplateJob, TemplateSource
from .pairs import Normalisation, weighted_terms
from .pareto import nondominated
from .space import ParameterSpace
from .sweep import SweepStats, sweep

#: Parameters of the thumb's job; every other design parameter belongs to the fingers.
THUMB_PARAMETERS: tuple[str, ...] = tuple(p for p in DESIGN_PARAMETERS if p.startswith("thumb_"))
FINGER_PARAMETERS: tuple[str, ...] = tuple(p for p in DESIGN_PARAMETERS if not p.startswith("thumb_"))


@dataclass(frozen=True)
class Evaluation:
    """One evaluated design: its order of evaluation, ``{variable: value}``, stage, terms and objective.

    ``stage`` is ``"normalisation"`` (a sample design) or ``"search"``; the objective is NaN when infeasible.
    """

    index: int
    values: Mapping[str, float]
    stage: str
    terms: Terms
    objective: float = math.nan

    @property
    def feasible(self) -> bool:
        """Its thumb overlaps every finger."""
        return self.terms.feasible


def term_value(terms: Terms, name: str, overlap_term: str = "z2o") -> float:
    """Term ``name`` of one design; ``z2`` is ``0.5 z2w + 0.5 z2p`` when ``overlap_term`` is ``"z2p"``."""
    if name == "z2" and overlap_term == "z2p":
        return 0.5 * terms.z2w + 0.5 * terms.z2p
    return float(getattr(terms, name))


def weighted(terms: Terms, norm: Normalisation, weights: Sequence[float]) -> float:
    """The study's objective of one design (NaN when infeasible), the same sum as :func:`~.pairs.objective`.

    ``z2`` is that of the normalisation's overlap term; ``weights`` are 3 or 4 (c4: z2p).
    """
    if not terms.feasible:
        return math.nan
    f = 0.0
    for _, c, name, sign, scale in weighted_terms(norm, weights, norm.overlap_term):
        f += sign * c * term_value(terms, name, norm.overlap_term) / scale
    return f


class DesignEvaluator:
    """Evaluates designs of a space, each chain job once (memory, then the design cache).

    A paper space's design is a thumb job and one finger job (or one per finger when they differ
    in more than their base offsets); a template space's design is one :class:`TemplateJob`.
    """

    def __init__(
        self,
        space: ParameterSpace,
        settings: Sampling,
        *,
        finger_terms: str,
        cache: DesignCache,
        executor: str | None = None,
        pool: WorkerPool | None = None,
        quiet: bool = True,
        source: TemplateSource | None = None,
    ) -> None:
        self.space, self.settings, self.finger_terms, self.source = space, settings, finger_terms, source
        self.cache, self.executor, self.pool, self.quiet = cache, executor or default_executor(), pool, quiet
        self._designs: dict[tuple[float, ...], TemplateJob] = {}  # a template space's job of each design
        self._chains: dict[object, tuple[ChainMetrics, ...]] = {}  # by job (a template's: by its URDF text)
        self._thumb_jobs: dict[tuple[float, ...], DesignJob] = {}
        self._finger_jobs: dict[tuple[float, ...], list[DesignJob]] = {}
        self._done: dict[tuple[float, ...], Evaluation] = {}
        self.evaluations: list[Evaluation] = []
        self.rejected = 0
        self.stats = SweepStats()
        self.objective: Callable[[Terms], float] | None = None

    def jobs(self, params: HandParameters) -> tuple[DesignJob, list[DesignJob]]:
        """The thumb job and the finger job(s) of a paper hand, memoised on their parameters' values."""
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

    def _jobs(self, values: Mapping[str, float]) -> tuple[DesignJob | TemplateJob, ...]:
        """The jobs of a design (a template space's memoised on the design's key)."""
        if self.source is None:
            thumb, fingers = self.jobs(self.space.params(values))
            return (thumb, *fingers)
        k = self.space.key(values)
        if k not in self._designs:
            self._designs[k] = self.source.job(self.space.parameter_values(values))
        return (self._designs[k],)

    @staticmethod
    def _memo(job: DesignJob | TemplateJob) -> object:
        return job.urdf_text if isinstance(job, TemplateJob) else job

    def _by_chain(self, jobs: Sequence[DesignJob | TemplateJob]) -> dict[str, ChainMetrics]:
        if self.source is not None:
            return dict(zip(self.source.spec.names, self._chains[self._memo(jobs[0])]))
        out = {"thumb": self._chains[jobs[0]][0]}
        if len(jobs) == 2 and jobs[1].kind == "finger":
            out.update(zip(FINGER_NAMES, self._chains[jobs[1]]))
        else:
            out.update({j.kind: self._chains[j][0] for j in jobs[1:]})
        return out

    def _terms(self, jobs: Sequence[DesignJob | TemplateJob]) -> Terms:
        m = self._by_chain(jobs)
        if self.source is None:
            fingers = {k: v for k, v in m.items() if k != "thumb"}
            return pair_terms(m["thumb"], fingers, finger_terms=self.finger_terms, opposition=self.settings.opposition)
        spec, opposition = self.source.spec, self.source.sampling.opposition
        fingers = {f: m[f] for f in spec.fingers}
        return pair_terms(m[str(spec.thumb)], fingers, finger_terms=spec.finger_terms, opposition=opposition)

    def add_stats(self, stats: SweepStats) -> None:
        """Count a sweep's designs (computed, cached, corrupt) in :attr:`stats`."""
        for k in ("computed", "cached", "corrupt"):
            setattr(self.stats, k, getattr(self.stats, k) + getattr(stats, k))

    def evaluate(self, designs: Sequence[Mapping[str, float]], stage: str = "search") -> list[Evaluation | None]:
        """Evaluate designs (None for one that violates the constraints); repeated designs cost nothing."""
        space = self.space
        plan: dict[tuple[float, ...], tuple[Mapping[str, float], tuple[DesignJob | TemplateJob, ...]]] = {}
        for d in designs:
            k = space.key(d)
            if k in self._done or k in plan:
                continue
            if space.violation(d) > 0:
                self.rejected += 1
                continue
            plan[k] = (d, self._jobs(d))
        todo = {self._memo(j): j for _, jobs in plan.values() for j in jobs if self._memo(j) not in self._chains}
        if todo:
            results, stats = sweep(  # a TemplateJob is a job of the sweep too (sweep.evaluate_job)
                list(todo.values()),  # type: ignore[arg-type]
                cache=self.cache, executor=self.executor, quiet=True, calibrate=False, pool=self.pool,  # type: ignore[arg-type]
            )  # fmt: skip
            self.add_stats(stats)
            self._chains.update(zip(todo, results))
        for k, (d, jobs) in plan.items():
            terms = self._terms(jobs)
            f = math.nan if self.objective is None else self.objective(terms)
            self._done[k] = Evaluation(len(self.evaluations), dict(d), stage, terms, f)
            self.evaluations.append(self._done[k])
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
        return self._by_chain(self._jobs(values))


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
