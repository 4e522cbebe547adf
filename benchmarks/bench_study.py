"""Benchmark ``hand-design reproduce`` at the paper's defaults: cold and warm cache, against a bare Pinocchio loop.

Runs ``reproduce`` three times cold (each in a fresh output directory: no design
cache, xacro and figures included; numba's kernels are already compiled, their
one-off JIT cost is in ``bench_metrics.py``), then three times warm in the last
directory, and prints the medians with their targets. It then extrapolates, from
measured samples, the time the same designs would take with a bare Pinocchio
loop (``computeFrameJacobian`` + ``updateFramePlacement`` per configuration,
kinematics only, one core), the fastest plain thing a user would write, and with
the reference engine.

Targets (2-core machine): cold <= 15 s, warm <= 1 s.

    python benchmarks/bench_study.py [--sample 100000] [--repeat 3]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench_metrics import bare_loop_seconds

from hand_design import HandModel
from hand_design.engines.reference import iter_kinematics
from hand_design.grid import JointGrid
from hand_design.study.config import StudyConfig


def _reproduce(out: Path, *extra: str) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "hand_design", "reproduce", "-o", str(out), "--quiet", *extra], check=True)
    return time.perf_counter() - t0


def _bare_loop_seconds(sample: int) -> float:
    """The bare Pinocchio loop's time for every configuration of the study's designs, extrapolated."""
    cfg = StudyConfig()
    hand = HandModel.from_parameters(cfg.hand)
    norm = cfg.normalisation_space()
    total = 0.0
    for chain, step, designs, chains in (
        ("thumb", cfg.metrics.step_for("thumb"), len(norm.thumb), 1),
        ("index", cfg.metrics.step_for("index"), len(norm.finger), 4),
    ):
        t, n, size = bare_loop_seconds(hand, chain, step, sample)
        total += t / n * size * designs * chains
    return total


def _reference_seconds(sample: int) -> tuple[float, dict[str, float]]:
    cfg = StudyConfig()
    hand = HandModel.from_parameters(cfg.hand)
    per = {}
    configs = {}
    for chain, step in (("thumb", cfg.metrics.step_for("thumb")), ("index", cfg.metrics.step_for("index"))):
        c = hand.chain(chain)
        grid = JointGrid.for_chain(c, step)
        sens = JointGrid.for_chain(c, step, only=c.flexion)
        t0 = time.perf_counter()
        for _ in iter_kinematics(hand.model, c, grid, limit=sample):
            pass
        per[chain] = (time.perf_counter() - t0) / min(sample, grid.size)
        configs[chain] = grid.size + sens.size
    norm = cfg.normalisation_space()
    total = len(norm.thumb) * configs["thumb"] * per["thumb"] + len(norm.finger) * 4 * configs["index"] * per["index"]
    return total, per


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sample", type=int, default=100_000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        cold = [_reproduce(Path(tmp) / f"cold{k}") for k in range(args.repeat)]
        warm = [_reproduce(Path(tmp) / "cold0") for _ in range(args.repeat)]
        resolution = _reproduce(Path(tmp) / "resolution", "--resolution")
    cold_med, warm_med = statistics.median(cold), statistics.median(warm)
    loop = _bare_loop_seconds(args.sample)
    ref, per = _reference_seconds(args.sample // 2)
    print("reproduce at paper defaults (253 + 136 designs, thumb 5°, fingers 3°, voxel 0.05), 2 workers")
    print(
        f"  cold cache: {cold_med:6.2f} s  (median of {args.repeat}: {', '.join(f'{c:.2f}' for c in cold)}; "
        f"target <= 15 s: {'ok' if cold_med <= 15 else 'MISSED'})"
    )
    print(
        f"  warm cache: {warm_med:6.2f} s  (median of {args.repeat}: {', '.join(f'{w:.2f}' for w in warm)}; "
        f"target <= 1 s: {'ok' if warm_med <= 1 else 'MISSED'})"
    )
    print(f"  cold with --resolution (the README's main command): {resolution:.1f} s")
    print(
        f"  bare Pinocchio loop, extrapolated: {loop:7.0f} s (kinematics only, one core): "
        f"{loop / cold_med:.0f}x the cold run"
    )
    print(
        f"  reference engine, extrapolated: {ref:7.0f} s = {ref / 3600:.1f} h "
        f"(measured {per['thumb'] * 1e6:.2f} us/config thumb, {per['index'] * 1e6:.2f} us/config finger; "
        f"kinematics only, so a lower bound): {ref / cold_med:.0f}x the cold run"
    )


if __name__ == "__main__":
    main()
