"""Benchmark designing a user's Xacro template: designs/s of the plain loop and of ``hand-design optimise``.

The space is ``examples/templates/gripper3_space.toml`` (105 designs of a three-digit
gripper: finger and thumb phalanx splits, finger spacing; 10° steps, 3-joint chains,
voxel 0.005 m). Measured in the same run, each a median over ``--repeats``
(interleaved, so that load from other processes hits each alike):

1. **Baseline**: the loop a user would write without the package, per design: xacro
   with the design's arguments, ``pin.buildModelFromXML``, then per chain a joint grid
   from the URDF limits and a bare Pinocchio loop (``computeFrameJacobian`` +
   ``updateFramePlacement`` per configuration), the voxel sets, the overlaps and the
   terms. It is the per-design evaluation of the independent oracle
   ``tests/template_oracle.py`` (imported by path; it imports nothing of hand_design).
2. **Library**: :func:`library_sweep`, the same space through ``hand-design optimise``
   (``run_optimise``, exhaustive, ``space`` normalisation, no cache; ``--executor``
   ``serial`` by default, one process like the loop). The benchmark checks that its terms
   equal the baseline's (rel 1e-10, feasibility exactly) and prints the ratio.

    python benchmarks/bench_template.py [--repeats 5] [--designs N] [--quick] [--executor serial|processes]
"""

from __future__ import annotations

import argparse
import importlib.util
import math
import os
import statistics
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SPACE = ROOT / "examples" / "templates" / "gripper3_space.toml"
TERMS = ("z1", "z2w", "z2o", "z3")
REL = 1e-10


def _load_oracle():
    spec = importlib.util.spec_from_file_location("template_oracle", ROOT / "tests" / "template_oracle.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["template_oracle"] = module
    spec.loader.exec_module(module)
    return module


oracle = _load_oracle()


# ---------------------------------------------------------------------------------------------------------------
#: The library's executor (``--executor``): ``serial`` compares one process with the plain loop.
EXECUTOR = {"name": "serial"}


def library_sweep(space_path: Path) -> Sequence[Mapping[str, float | bool]]:
    """Evaluate every design of ``space_path`` with the library (exhaustive, as ``hand-design optimise`` does).

    The whole run of :func:`hand_design.study.optimise.run_optimise`: the configuration read
    (the template's arguments, the voxel edge), every design expanded, built and evaluated
    as one sweep job (no cache), the ``space`` normalisation and the exhaustive search.

    Returns:
        One mapping per design, in the space's enumeration order (the oracle's), with the
        keys ``z1``, ``z2w``, ``z2o``, ``z3`` and ``feasible``.

    """
    from hand_design.study.cache import DesignCache
    from hand_design.study.optimise import run_optimise
    from hand_design.study.optimise_config import OptimiseConfig

    config = OptimiseConfig.from_file(space_path).with_method("exhaustive")
    result = run_optimise(config, cache=DesignCache(None), executor=EXECUTOR["name"], quiet=True)
    by_design = {tuple(sorted(e.values.items())): e for e in result.evaluations}
    out = []
    for d in oracle.enumerate_designs(oracle.read_space(space_path)):
        e = by_design[tuple(sorted(d.items()))]
        out.append({**{k: getattr(e.terms, k) for k in TERMS}, "feasible": e.feasible})
    return out


# ---------------------------------------------------------------------------------------------------------------


def baseline(space, designs: Sequence[Mapping[str, float]]) -> list[dict[str, float | bool]]:
    """The plain loop: each design expanded, built and evaluated on its own, nothing shared."""
    out = []
    for d in designs:
        t, _ = oracle.design_terms(space, dict(d))
        out.append({**{k: getattr(t, k) for k in TERMS}, "feasible": t.feasible})
    return out


def check(got: Sequence[Mapping], want: Sequence[Mapping]) -> None:
    """Every design's terms equal the baseline's (rel 1e-10), and so does its feasibility."""
    if len(got) != len(want):
        raise SystemExit(f"library: {len(got)} designs, the baseline {len(want)}")
    for i, (g, w) in enumerate(zip(got, want)):
        for k in TERMS:
            if not math.isclose(g[k], w[k], rel_tol=REL, abs_tol=0.0):
                raise SystemExit(f"library: design {i}: {k} = {g[k]!r}, the baseline's {w[k]!r}")
        if bool(g["feasible"]) != w["feasible"]:
            raise SystemExit(f"library: design {i}: feasible {g['feasible']}, the baseline's {w['feasible']}")


def _timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--designs", type=int, default=None, help="the first N designs (default: all)")
    ap.add_argument("--quick", action="store_true", help="a smoke test: 10 designs, 1 repeat")
    ap.add_argument("--executor", choices=("serial", "processes"), default="serial", help="the library's executor")
    args = ap.parse_args()
    EXECUTOR["name"] = args.executor
    repeats = 1 if args.quick else args.repeats
    space = oracle.read_space(SPACE)
    designs = oracle.enumerate_designs(space)
    if args.quick or args.designs:
        designs = designs[: 10 if args.quick else args.designs]
    n = len(designs)
    print(
        f"{SPACE.relative_to(ROOT)}: {n} designs; {os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}; "
        f"medians of {repeats}"
    )
    baseline(space, designs[:1])  # warm-up: imports, xacro
    try:
        library_sweep(SPACE)  # warm-up: JIT kernels, pools
        has_library = True
    except NotImplementedError as exc:
        print(f"library: not measured ({exc})")
        has_library = False

    times: dict[str, list[float]] = {"baseline": [], **({"library": []} if has_library else {})}
    total = {"baseline": n}  # designs per run (the library sweeps the whole space, the baseline maybe its first n)
    for r in range(repeats):
        t, want = _timed(lambda: baseline(space, designs))
        times["baseline"].append(t)
        if has_library:
            t, got = _timed(lambda: list(library_sweep(SPACE)))
            times["library"].append(t)
            total["library"] = len(got)
            check(got[:n], want)
        shown = ", ".join(f"{k} {v[-1]:.2f} s" for k, v in times.items())
        print(f"  repeat {r + 1}: {shown}; load {os.getloadavg()[0]:.2f}", flush=True)

    med = {k: statistics.median(v) for k, v in times.items()}
    rate = {k: total[k] / med[k] for k in times}
    print(f"{'run':<28}{'median s':>10}{'min s':>8}{'max s':>8}{'designs/s':>11}")
    for k, v in times.items():
        print(f"{k:<28}{med[k]:>10.2f}{min(v):>8.2f}{max(v):>8.2f}{rate[k]:>11.2f}")
    print(f"baseline: {med['baseline'] / n * 1e3:.1f} ms a design (xacro, build, 3 chains, terms)")
    if has_library:
        print(f"terms equal the baseline's for all {n} designs, every run (rel {REL:g})")
        print(
            f"summary: library {rate['library']:.2f} designs/s, "
            f"{rate['library'] / rate['baseline']:.2f}x the plain loop's {rate['baseline']:.2f}"
        )


if __name__ == "__main__":
    main()
