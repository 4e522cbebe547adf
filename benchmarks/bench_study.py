"""Benchmark ``hand-design reproduce`` at the paper's defaults: cold and warm cache, and the reference engine.

Runs ``reproduce`` twice in a fresh output directory (cold cache, then warm),
prints both wall times with their targets, and extrapolates the time the
reference engine (Pinocchio per configuration) would need for the same study
from a measured sample of its per-configuration cost.

Targets (2-core machine): cold <= 60 s, warm <= 5 s.

    python benchmarks/bench_study.py [--sample 100000]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from hand_design import HandModel
from hand_design.engines.reference import iter_kinematics
from hand_design.grid import JointGrid
from hand_design.study.config import StudyConfig


def _reproduce(out: Path) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "hand_design", "reproduce", "-o", str(out), "--quiet"], check=True)
    return time.perf_counter() - t0


def _reference_seconds(sample: int) -> tuple[float, dict[str, float]]:
    cfg = StudyConfig()
    hand = HandModel.from_parameters(cfg.hand)
    per = {}
    configs = {}
    for chain, step in (("thumb", cfg.metrics.thumb_step), ("index", cfg.metrics.finger_step)):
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
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "results"
        cold = _reproduce(out)
        warm = [_reproduce(out) for _ in range(3)]
    warm_med = sorted(warm)[1]
    ref, per = _reference_seconds(args.sample)
    print("reproduce at paper defaults (253 + 136 designs, thumb 5°, fingers 3°, voxel 0.05)")
    print(f"  cold cache: {cold:7.1f} s   (target <= 60 s)")
    print(f"  warm cache: {warm_med:7.1f} s   (median of 3: {', '.join(f'{w:.2f}' for w in warm)}; target <= 5 s)")
    print(
        f"  reference engine, extrapolated: {ref:7.0f} s = {ref / 3600:.1f} h "
        f"(measured {per['thumb'] * 1e6:.2f} us/config thumb, {per['index'] * 1e6:.2f} us/config finger "
        f"on {args.sample:,}-configuration samples; kinematics only, so a lower bound)"
    )
    print(f"  speed-up of the cold run over the reference: {ref / cold:.0f}x")


if __name__ == "__main__":
    main()
