"""The normalisation of ``optimise``'s objective: the paper's relaxed set, a sample, the whole space, or given.

``[normalisation] method`` is ``paper``, ``sample``, ``space``, ``fixed`` or ``auto`` (``paper`` on the
paper's design set, else ``sample``); see docs/method.md, "Weights and normalisation methods".
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..exceptions import ConfigError, HandDesignError, NoFeasiblePairError
from ..params import FINGER_NAMES
from .cache import DesignCache
from .executors import WorkerPool
from .jobs import DesignJob
from .optimise_config import OptimiseConfig, check_space_normalisation
from .optimise_evaluator import DesignEvaluator
from .pairs import Normalisation, normalisation, pair_table
from .sweep import SweepStats, sweep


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
    jobs = [DesignJob("thumb", t, study.hand, study.metrics) for t in norm.thumb]
    jobs += [DesignJob("finger", f, study.hand, study.metrics) for f in norm.finger]
    results, stats = sweep(jobs, cache=cache, executor=executor, quiet=quiet, desc="normalisation set", pool=pool)
    thumbs = results[: len(norm.thumb)]
    fingers = [dict(zip(FINGER_NAMES, r)) for r in results[len(norm.thumb) :]]
    table = pair_table(
        [t[0] for t in thumbs], fingers, opposition=study.metrics.opposition, overlap_term=config.objective.overlap_term
    )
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
    max_z2w, max_z2o = max(t.z2w for t in ok), max(t.z2o for t in ok)
    z_p = math.nan if any(math.isnan(t.z2p) for t in ok) else max(t.z2p for t in ok)
    return Normalisation(
        z_m=max(t.z1 for t in ok), z_w=max_z2w + (max_z2o if term == "z2o" else z_p),
        z_s=max(t.z3 for t in ok), max_z2w=max_z2w, max_z2o=max_z2o, feasible_pairs=len(ok),
        z_p=z_p, overlap_term=term,
    ), len(evs)  # fmt: skip


def sample_normalisation(ev: DesignEvaluator, samples: int, seed: int, overlap_term: str = "z2o") -> NormalisationInfo:
    """Normalisation values from ``samples`` designs of the space drawn with ``seed`` (``z_w`` by ``overlap_term``)."""
    values, n = _maxima(ev, ev.space.sample(samples, seed), "sampled designs", overlap_term)
    text = f"a sample of {n} designs of the space (seed {seed}; {values.feasible_pairs} feasible)"
    return NormalisationInfo(values, "sample", text, n, seed)


def space_normalisation(evaluator: DesignEvaluator, overlap_term: str = "z2o") -> NormalisationInfo:
    """Normalisation values over every feasible design of a finite space (the maxima of each term).

    Raises:
        ConfigError: The space is continuous, or has more than :data:`MAX_SPACE_DESIGNS` designs.

    """
    designs = check_space_normalisation(evaluator.space)
    values, n = _maxima(evaluator, designs, "designs of the space", overlap_term)
    return NormalisationInfo(
        values, "space", f"every design of the space: {n} designs, {values.feasible_pairs} feasible", n
    )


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

    Raises:
        ConfigError: ``paper`` off the paper's design space.
        NoFeasiblePairError: No design the normalisation evaluates is feasible.

    """
    method = config.normalisation.method
    paper = is_paper_space(config) if method in ("auto", "paper") else False
    if method == "paper" and not paper:
        raise ConfigError(
            "normalisation.method",
            "'paper' needs the paper's design space (the paper's design set and hand); use 'sample', 'space', "
            "'fixed' or 'auto'",
        )
    term = config.objective.overlap_term
    if paper:
        return paper_normalisation(config, cache, executor, pool, quiet)
    if method == "space":
        return space_normalisation(evaluator, term)
    if method == "fixed":
        return fixed_normalisation(config)
    return sample_normalisation(evaluator, config.normalisation.samples, config.normalisation.seed, term)
