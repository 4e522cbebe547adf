"""Benchmark ``compare`` on the README's real hands: the time per hand, against a bare Pinocchio loop.

For each hand of ``examples/hands/hands.toml`` (Allegro, Ability, Dex3 from the
example-robot-data wheel) it times ``evaluate_entry`` (model load, every chain's
grid, W, voxels, s and overlaps), the median of ``--repeat`` runs. The baseline,
measured in the same run, is what a user would write instead: for every chain a
bare per-configuration Pinocchio loop (``computeFrameJacobian(...,
LOCAL_WORLD_ALIGNED)`` after ``updateFramePlacement``, kinematics only, no voxels
and no manipulability), timed on up to ``--sample`` configurations and scaled to
the chain's grid.

    python benchmarks/bench_compare.py [--repeat 5] [--sample 100000]
"""

from __future__ import annotations

import argparse
import itertools
import statistics
import time
from pathlib import Path

import pinocchio as pin

from hand_design.grid import JointGrid
from hand_design.study.compare import evaluate_entry
from hand_design.study.hand_table import load_hand_tables as load_hands

EXAMPLE = Path(__file__).parent.parent / "examples" / "hands" / "hands.toml"


def _bare_loop_seconds(model, chain, grid: JointGrid, sample: int) -> float:
    """Seconds per configuration of a bare Pinocchio loop on the chain's grid (couplings set by hand)."""
    data = model.createData()
    q = pin.neutral(model)
    idx = [int(model.joints[p.joint_id].idx_q) for p in chain.path]
    axes = [p.axis for p in chain.path]
    scale = [(p.scale, p.offset, p.native, p.held, p.value) for p in chain.path]
    fid = chain.tip_frame_id
    n = min(sample, grid.size)
    configs = itertools.islice(itertools.product(*grid.values), n)
    t0 = time.perf_counter()
    for values in configs:
        for i, a, (s, o, native, held, v) in zip(idx, axes, scale):
            x = v if held else values[a]
            q[i] = x if native else s * x + o
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacement(model, data, fid)
        pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
    return (time.perf_counter() - t0) / n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--sample", type=int, default=100_000)
    args = ap.parse_args()
    entries = load_hands(EXAMPLE)
    print(f"{'hand':<10}{'chains':>7}{'configurations':>16}{'compare (median)':>18}{'bare loop':>12}{'ratio':>8}")
    for entry in entries:
        times, result = [], None
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            result = evaluate_entry(entry)
            times.append(time.perf_counter() - t0)
        assert result is not None
        hm = result.metrics
        total = sum(m.n_configurations for m in hm.chains.values())
        baseline = 0.0
        for chain in hm.definitions.values():
            grid = JointGrid.for_chain(chain, hm.step, fit_step=True)
            baseline += _bare_loop_seconds(result.hand.model, chain, grid, args.sample) * grid.size
        med = statistics.median(times)
        print(
            f"{entry.name:<10}{len(hm.chains):>7}{total:>16,}{med:>16.3f} s{baseline:>10.2f} s{baseline / med:>7.0f}x"
        )
    print("compare: median of", args.repeat, "runs; bare loop: Pinocchio per configuration (kinematics only), "
          f"timed on up to {args.sample:,} configurations per chain and scaled; same run")  # fmt: skip


if __name__ == "__main__":
    main()
