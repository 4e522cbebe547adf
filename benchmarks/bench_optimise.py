"""Benchmark the optimiser's design evaluator on a general design space: designs/s, serial and processes.

The space is not the paper's: thumb lengths (sum 0.51), index lengths (sum 0.45)
that the middle and ring fingers follow, the little finger's own three lengths
(sum 0.40), and ``index_roll`` in [-10, 10]° at 5° (the middle and ring rolls
follow it); the paper's rules otherwise (ordered, each >= 0.10) and its sampling
(thumb 5°, fingers 3°, voxel 0.05, the compiled engine). ``--designs`` distinct
feasible designs are drawn with ``space.sample(N, seed)``.

Measured in the same run, on this machine, each a median over ``--repeats``
(interleaved, so that load from other processes hits each alike):

1. **Baseline**: the loop a user would write instead, per design
   ``HandModel.from_parameters(space.params(d))`` (xacro + Pinocchio, the whole
   hand), ``evaluate_chain`` of the thumb and the four fingers, the overlaps with
   ``VoxelSet.intersection_count`` and the terms (``finger_terms = "mean"``);
   serial, nothing shared between designs, the same (compiled) engine.
2. ``DesignEvaluator.evaluate(designs)``, a fresh evaluator each repeat, no
   design cache (``DesignCache(None)``): the designs' chain jobs (one thumb job,
   one job per finger here, since the little finger differs), each distinct job
   once, with the ``serial`` executor;
3. the same with the ``processes`` executor: on a persistent ``worker_pool()``
   opened (and warmed with one design) before the repeats (steady state), and
   on a pool opened and closed around each batch (including its start-up).

Every evaluator run's terms (z1, z2w, z2o, z3) must equal the baseline's to
rel 1e-12, or the benchmark fails. The JIT is warmed (one design, both ways)
before anything is timed.

    python benchmarks/bench_optimise.py [--designs 64] [--repeats 3] [--seed 7] [--quick]
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import time
from collections.abc import Mapping, Sequence

from hand_design import HandModel, HandParameters
from hand_design.metrics import evaluate_chain
from hand_design.params import FINGER_NAMES
from hand_design.sampling import Sampling
from hand_design.study.cache import DesignCache
from hand_design.study.executors import worker_pool
from hand_design.study.optimise_evaluator import DesignEvaluator
from hand_design.study.space import ParameterSpace
from hand_design.study.variables import CHAIN_LENGTHS, Constraint, Group, Variable

TERMS = ("z1", "z2w", "z2o", "z3")
REL = 1e-12
#: How z1 and z3 use the fingers (the optimiser's default): their mean over the four fingers.
FINGER_TERMS = "mean"


def general_space() -> ParameterSpace:
    """Per-finger lengths (index-ring tied, the little finger's own, sum 0.40), thumb lengths and index roll."""
    little = CHAIN_LENGTHS["little"]
    variables = (
        *(Variable(p, 0.10, 0.31, 0.01) for p in CHAIN_LENGTHS["thumb"]),
        *(Variable(p, 0.10, 0.25, 0.01) for p in CHAIN_LENGTHS["index"]),
        *(Variable(p, 0.10, 0.20, 0.01) for p in little),
        Variable("index_roll", math.radians(-10), math.radians(10), math.radians(5)),
    )
    return ParameterSpace(
        base=HandParameters(),
        variables=variables,
        constraints=(Constraint("sum", little, 0.40),),
        groups=(Group.of_chains(("index", "middle", "ring")),),
    )


def baseline(space: ParameterSpace, designs: Sequence[Mapping[str, float]], settings: Sampling) -> list[dict]:
    """The plain loop: build each design's hand, evaluate its five chains, compute the terms."""
    chains = ("thumb", *FINGER_NAMES)
    v3 = settings.voxel_size**3
    out = []
    for d in designs:
        hand = HandModel.from_parameters(space.params(d))
        m = {c: evaluate_chain(hand, c, settings) for c in chains}
        t, fs = m["thumb"], [m[f] for f in FINGER_NAMES]
        overlaps = [t.voxels.intersection_count(f.voxels) * v3 for f in fs]
        out.append(
            {
                "z1": 0.5 * t.manipulability + 0.5 * sum(f.manipulability for f in fs) / len(fs),
                "z2w": 0.5 * t.volume + 0.5 * sum(f.volume for f in fs) / len(fs),
                "z2o": 0.25 * sum(overlaps),
                "z3": 0.5 * t.sensitivity + 0.5 * sum(f.sensitivity for f in fs) / len(fs),
                "feasible": all(o > 0 for o in overlaps),
            }
        )
    return out


def run_evaluator(space, designs, settings, executor, pool=None) -> tuple[list[dict], DesignEvaluator]:
    """A fresh evaluator (no design cache) over ``designs``; its terms per design."""
    ev = DesignEvaluator(
        space, settings, finger_terms=FINGER_TERMS, cache=DesignCache(None), executor=executor, pool=pool
    )
    evs = ev.evaluate(designs)
    if any(e is None for e in evs):
        raise SystemExit("a sampled design violates the constraints")
    return [{**{k: getattr(e.terms, k) for k in TERMS}, "feasible": e.feasible} for e in evs], ev


def check(label: str, got: list[dict], want: list[dict]) -> None:
    """Every design's terms equal the baseline's (rel 1e-12), and so does its feasibility."""
    for i, (g, w) in enumerate(zip(got, want, strict=True)):
        for k in TERMS:
            if not math.isclose(g[k], w[k], rel_tol=REL, abs_tol=0.0):
                raise SystemExit(f"{label}: design {i}: {k} = {g[k]!r}, the baseline's {w[k]!r}: not the same terms")
        if g["feasible"] != w["feasible"]:
            raise SystemExit(f"{label}: design {i}: feasible {g['feasible']}, the baseline's {w['feasible']}")


def job_counts(ev: DesignEvaluator, designs: Sequence[Mapping[str, float]]) -> dict[str, int]:
    """Distinct chain jobs of ``designs`` per kind."""
    kinds: dict[str, set] = {}
    for d in designs:
        thumb, fingers = ev.jobs(ev.space.params(d))
        for j in (thumb, *fingers):
            kinds.setdefault(j.kind, set()).add(j)
    return {k: len(v) for k, v in kinds.items()}


def _timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def measure(space, designs, warm, settings, repeats, pool) -> tuple[dict[str, list[float]], dict[str, int], int]:
    """Seconds of each run per repeat (interleaved), the distinct jobs per kind, and the jobs the evaluator computed.

    ``start-up`` is a fresh pool's open, first design and close, less the same design on the warm pool.
    """
    keys = ("baseline", "serial", "processes", "processes+start", "start-up")
    times: dict[str, list[float]] = {k: [] for k in keys}
    jobs: dict[str, int] = {}
    computed = 0
    for r in range(repeats):
        t, want = _timed(lambda: baseline(space, designs, settings))
        times["baseline"].append(t)
        t, (got, ev) = _timed(lambda: run_evaluator(space, designs, settings, "serial"))
        times["serial"].append(t)
        check("serial", got, want)
        if r == 0:
            jobs, computed = job_counts(ev, designs), ev.stats.computed
        t, (got, _) = _timed(lambda: run_evaluator(space, designs, settings, "processes", pool))
        times["processes"].append(t)
        check("processes", got, want)
        t0 = time.perf_counter()
        with worker_pool() as fresh:
            got, _ = run_evaluator(space, designs, settings, "processes", fresh)
        times["processes+start"].append(time.perf_counter() - t0)
        check("processes (fresh pool)", got, want)
        t0 = time.perf_counter()
        with worker_pool() as fresh:
            run_evaluator(space, warm, settings, "processes", fresh)
        cold = time.perf_counter() - t0
        t, _ = _timed(lambda: run_evaluator(space, warm, settings, "processes", pool))
        times["start-up"].append(cold - t)
        shown = ", ".join(f"{k} {v[-1]:.2f} s" for k, v in times.items())
        print(f"  repeat {r + 1}: {shown}; load {os.getloadavg()[0]:.2f}", flush=True)
    return times, jobs, computed


LABELS = {
    "baseline": "baseline (plain loop, serial)",
    "serial": "evaluator, serial",
    "processes": "evaluator, processes (steady)",
    "processes+start": "evaluator, processes (+ start-up)",
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--designs", type=int, default=64)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--quick", action="store_true", help="a smoke test: 6 designs, 1 repeat")
    args = ap.parse_args()
    n, repeats = (6, 1) if args.quick else (args.designs, args.repeats)

    space = general_space()
    settings = Sampling.paper(engine="compiled")  # the paper's sampling: thumb 5°, fingers 3°, voxel 0.05
    # The paper's order rule on three chains leaves ~0.12 % of the variables' box feasible: rejection
    # sampling needs ~800 draws a design, more than sample()'s default 200 (a few seconds, not timed).
    designs = space.sample(n + 1, args.seed, max_tries=2000)
    warm, designs = designs[:1], designs[1:]
    print(
        f"general space ({len(space.free)} free variables): thumb, index (middle, ring follow), little (sum 0.40) "
        f"lengths and index_roll; {n} designs (seed {args.seed}); {os.cpu_count()} cores, "
        f"load {os.getloadavg()[0]:.2f}; medians of {repeats}"
    )

    # warm-up: JIT kernels, xacro, imports (one design, both ways); then a persistent pool, warmed too
    baseline(space, warm, settings)
    run_evaluator(space, warm, settings, "serial")
    t0 = time.perf_counter()
    with worker_pool() as pool:
        t_open = time.perf_counter() - t0
        t_warm, _ = _timed(lambda: run_evaluator(space, warm, settings, "processes", pool))
        print(
            f"persistent pool ({len(pool.procs)} workers): open {t_open:.2f} s, "
            f"first design (worker imports, kernels loaded) {t_warm:.2f} s"
        )
        times, jobs, computed = measure(space, designs, warm, settings, repeats, pool)

    med = {k: statistics.median(v) for k, v in times.items()}
    rate = {k: n / med[k] for k in LABELS}
    ratio = {k: rate[k] / rate["baseline"] for k in LABELS}
    paired = {k: statistics.median(b / t for b, t in zip(times["baseline"], times[k])) for k in LABELS}
    total_jobs = sum(jobs.values())
    assert total_jobs == computed, (total_jobs, computed)
    print(f"terms equal the baseline's for all {n} designs, every run (z1, z2w, z2o, z3 to rel {REL:g})")
    print(
        f"chain jobs: {total_jobs} for {n} designs ({total_jobs / n:.2f} per design; the baseline evaluates "
        f"{5 * n} chains, 5 per design): " + ", ".join(f"{k} {v}" for k, v in jobs.items())
    )
    print(f"{'run':<34}{'median s':>10}{'min s':>8}{'max s':>8}{'designs/s':>11}{'vs baseline':>13}{'paired':>8}")
    for k, label in LABELS.items():
        v = times[k]
        print(
            f"{label:<34}{med[k]:>10.2f}{min(v):>8.2f}{max(v):>8.2f}{rate[k]:>11.2f}"
            f"{ratio[k]:>12.2f}x{paired[k]:>7.2f}x"
        )
    print("  (vs baseline: ratio of the medians; paired: median over the repeats of each repeat's ratio)")
    print(
        f"per chain: baseline {med['baseline'] / (5 * n) * 1e3:.1f} ms (a fifth of a design's xacro, build and "
        f"5 chains), evaluator serial {med['serial'] / total_jobs * 1e3:.1f} ms per job (its own xacro and build): "
        f"the gain is the dedupe ({5 * n / total_jobs:.2f}x fewer chains)"
    )
    print(
        f"pool start-up (open, worker imports and kernels, close; {repeats} fresh pools): "
        f"{med['start-up']:.2f} s per pool (min {min(times['start-up']):.2f} s)"
    )
    print(
        f"summary: {rate['serial']:.2f} designs/s serial ({ratio['serial']:.2f}x the plain loop's "
        f"{rate['baseline']:.2f}), {rate['processes']:.2f} with processes ({ratio['processes']:.2f}x; "
        f"{rate['processes+start']:.2f} incl. pool start-up), {total_jobs / n:.2f} chain jobs per design"
    )


if __name__ == "__main__":
    main()
