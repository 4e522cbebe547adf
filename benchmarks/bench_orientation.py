"""Benchmark orientation bins: what binning the pad normals costs on top of the positions, in the same run.

Measured on this machine, everything in one process, the runs of the settings
being compared interleaved (A B A B ...) so that load on the machine hits both:

1. ``evaluate_chain(HandModel.from_parameters(), chain, settings)`` (W, voxels, s; the
   model build is timed on its own and excluded) with ``orientation_bins=0``
   (positions only), 64 (the default) and 256, for the thumb at the paper's 5°
   and the index finger at 3°. Target (issue 15): one thumb design with 64 bins
   costs at most 2x the position-only cost.
2. The position pass alone: ``VoxelAccumulator.for_bounds`` + ``compiled.fill_voxels``
   + ``result()`` on kinematics built once, with and without bins.
3. Without ``--quick``: the thumb's pass at finer voxel sizes, where the voxel
   bounds grow as the cube of 1 / voxel size (the compiled kernel flags a byte per
   (voxel of the bounds, bin)).

Figures are medians of ``--repeat`` runs after one warm-up (numba kernels loaded,
inner parts cached); ratios are of medians measured in the same run.

    python benchmarks/bench_orientation.py [--repeat 15] [--quick]
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import time
from collections.abc import Callable

from hand_design import HandModel
from hand_design.engines import compiled
from hand_design.grid import JointGrid
from hand_design.kinematics import ChainKinematics
from hand_design.metrics import evaluate_chain
from hand_design.orientation import bins_for
from hand_design.sampling import Sampling
from hand_design.voxel_accumulator import VoxelAccumulator
from hand_design.voxels import VOXEL_EPS

#: Issue 15: binned cost / position-only cost of one thumb design, at most.
TARGET = 2.0


def _load() -> str:
    return "load average " + " ".join(f"{x:.2f}" for x in os.getloadavg())


def interleaved(fns: dict[str, Callable[[], object]], repeat: int) -> dict[str, float]:
    """Median seconds of each function over ``repeat`` rounds, one call of each per round, after a warm-up round."""
    for fn in fns.values():
        fn()
    times: dict[str, list[float]] = {name: [] for name in fns}
    for _ in range(repeat):
        for name, fn in fns.items():
            t0 = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - t0)
    return {name: statistics.median(t) for name, t in times.items()}


def chain_rows(hand: HandModel, chain: str, step_deg: float, counts: tuple[int, ...], repeat: int) -> dict[int, float]:
    """Median seconds of ``evaluate_chain`` of ``chain`` at ``step_deg`` for each bin count."""
    step = math.radians(step_deg)
    settings = {k: Sampling.paper(bins=k) for k in counts}
    fns = {str(k): (lambda s=settings[k]: evaluate_chain(hand, chain, s, step=step)) for k in counts}
    return {int(k): t for k, t in interleaved(fns, repeat).items()}


def pass_rows(
    hand: HandModel, chain: str, step_deg: float, voxel_size: float, counts: tuple[int, ...], repeat: int
) -> tuple[dict[int, float], int, int]:
    """Median seconds of the voxel pass alone (accumulator, fill_voxels, result) per bin count; bounds and voxels."""
    c = hand.chain(chain)
    grid = JointGrid.for_chain(c, math.radians(step_deg))
    kin = ChainKinematics(hand.model, c, grid)
    lo, hi = kin.position_bounds()
    out: list[int] = []

    def run(k: int) -> None:
        acc = VoxelAccumulator.for_bounds(
            lo, hi, voxel_size, VOXEL_EPS, configurations=grid.size, bins=bins_for(k) if k else None
        )
        compiled.fill_voxels(kin, acc, VOXEL_EPS)
        out[:] = [math.prod(int(d) for d in acc.dims), len(acc.result())]

    times = interleaved({str(k): (lambda k=k: run(k)) for k in counts}, repeat)
    return {int(k): t for k, t in times.items()}, out[0], out[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=15, help="timed runs per figure (at least 7)")
    ap.add_argument("--quick", action="store_true", help="7 runs, no 256 bins, no finer voxel sizes")
    args = ap.parse_args()
    repeat = 7 if args.quick else max(7, args.repeat)
    counts = (0, 64) if args.quick else (0, 64, 256)

    print(f"{os.cpu_count()} cores; medians of {repeat} after a warm-up; {_load()}")
    t0 = time.perf_counter()
    hand = HandModel.from_parameters()
    print(f"model build (xacro + Pinocchio), excluded below: {time.perf_counter() - t0:.3f} s")

    print("\nevaluate_chain (W, voxels, s), voxel size 0.05:")
    head = "".join(f"{f'K={k} ms':>11}" for k in counts)
    ratios = "".join(f"{f'K={k}/K=0':>10}" for k in counts if k)
    print(f"{'chain':<7}{'step':>5}{'configs':>11}{head}{ratios}")
    verdict = None
    for chain, step_deg in (("thumb", 5), ("index", 3)):
        t = chain_rows(hand, chain, step_deg, counts, repeat)
        size = JointGrid.for_chain(hand.chain(chain), math.radians(step_deg)).size
        cells = "".join(f"{t[k] * 1e3:>11.1f}" for k in counts)
        rel = "".join(f"{t[k] / t[0]:>9.2f}x" for k in counts if k)
        print(f"{chain:<7}{step_deg:>4}°{size:>11,}{cells}{rel}")
        if chain == "thumb":
            verdict = t[64] / t[0]

    print("\nvoxel pass alone (accumulator + fill_voxels + result), kinematics built once:")
    print(f"{'chain':<7}{'step':>5}{'voxel':>7}{'bounds':>11}{'occupied':>10}{head}{ratios}")
    sizes = (0.05,) if args.quick else (0.05, 0.025, 0.0125)
    for chain, step_deg in (("thumb", 5), ("index", 3)):
        for v in sizes if chain == "thumb" else (0.05,):
            ks = counts if v >= 0.025 else tuple(k for k in counts if k <= 64)  # 256 flags a voxel: too big
            t, bounds, occupied = pass_rows(hand, chain, step_deg, v, ks, repeat)
            cells = "".join(f"{t[k] * 1e3:>11.1f}" if k in t else f"{'-':>11}" for k in counts)
            rel = "".join(f"{t[k] / t[0]:>9.2f}x" if k in t else f"{'-':>10}" for k in counts if k)
            print(f"{chain:<7}{step_deg:>4}°{v:>7g}{bounds:>11,}{occupied:>10,}{cells}{rel}")

    assert verdict is not None
    ok = "PASS" if verdict <= TARGET else "FAIL"
    print(f"\nthumb 5°, 64 bins vs positions only: {verdict:.2f}x (target <= {TARGET:g}x): {ok}; {_load()}")


if __name__ == "__main__":
    main()
