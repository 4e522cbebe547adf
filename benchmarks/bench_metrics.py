"""Benchmark the metrics engine: batched vs reference, and peak memory of a 2-degree thumb.

Prints, for the thumb at 5 degrees and a finger at 3 degrees (all metrics of one
chain design, URDF generation included), the median wall time of the batched
engine and the reference engine's time, measured in the same run, and their ratio.
The reference engine runs on a fixed subsample of each grid (``--ref-sample``
configurations) and is scaled to the full grid; this is stated in the output.
Then it runs the thumb at 2 degrees (~480 M configurations) in a subprocess and
prints that subprocess's peak RSS.

Targets (2-core machine): thumb <= 0.3 s, >= 50x the reference, 2-degree thumb < 1.5 GB.

    python benchmarks/bench_metrics.py [--repeat 7] [--ref-sample 200000] [--skip-2deg]
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import subprocess
import sys
import time

from hand_design import HandModel, HandParameters
from hand_design.grid import JointGrid
from hand_design.metrics import MetricSettings, evaluate_chain
from hand_design.reference import iter_kinematics

THUMB = (0.21, 0.17, 0.13)
FINGER = (0.19, 0.14, 0.12)


def _batched(chain: str, settings: MetricSettings) -> float:
    t0 = time.perf_counter()
    params = HandParameters(thumb=THUMB, finger=FINGER)
    hand = HandModel.from_parameters(params)
    evaluate_chain(hand, chain, settings)
    return time.perf_counter() - t0


def _reference_time(chain: str, step: float, sample: int) -> tuple[float, int, int]:
    """Time of the reference engine on the first ``sample`` configurations, and the grid size."""
    hand = HandModel.from_parameters(HandParameters(thumb=THUMB, finger=FINGER))
    c = hand.chain(chain)
    grid = JointGrid.for_chain(c, step)
    n = min(sample, grid.size)
    t0 = time.perf_counter()
    for _ in iter_kinematics(hand.model, c, grid, limit=n):
        pass
    return time.perf_counter() - t0, n, grid.size


def _peak_rss_2deg() -> dict:
    code = (
        "import json, math, resource, time\n"
        "from hand_design import HandModel, HandParameters\n"
        "from hand_design.metrics import MetricSettings, evaluate_chain\n"
        f"hand = HandModel.from_parameters(HandParameters(thumb={THUMB!r}))\n"
        "t0 = time.perf_counter()\n"
        "m = evaluate_chain(hand, 'thumb', MetricSettings(thumb_step=math.radians(2)))\n"
        "dt = time.perf_counter() - t0\n"
        "rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024\n"
        "print(json.dumps({'seconds': dt, 'peak_rss': rss, 'configs': m.n_configurations,"
        " 'volume': m.volume, 'W': m.manipulability}))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--ref-sample", type=int, default=200_000)
    ap.add_argument("--skip-2deg", action="store_true")
    args = ap.parse_args()

    settings = MetricSettings()
    print(f"design thumb {THUMB}, finger {FINGER}; voxel {settings.voxel_size}")
    print(f"{'chain':<8}{'step':>6}{'configs':>10}{'batched s':>11}{'reference s':>13}{'ratio':>8}")
    for chain, step_deg in (("thumb", 5), ("index", 3)):
        step = math.radians(step_deg)
        _batched(chain, settings)  # warm-up (imports, caches)
        times = [_batched(chain, settings) for _ in range(args.repeat)]
        med = statistics.median(times)
        t_ref, n, size = _reference_time(chain, step, args.ref_sample)
        ref_full = t_ref * size / n
        print(f"{chain:<8}{step_deg:>5}°{size:>10}{med:>11.3f}{ref_full:>13.1f}{ref_full / med:>7.0f}x")
        print(
            f"  batched: median of {args.repeat} (min {min(times):.3f}, max {max(times):.3f}); reference: "
            f"{n:,} configurations in {t_ref:.2f} s ({t_ref / n * 1e6:.2f} us each), scaled to {size:,}"
        )
    if not args.skip_2deg:
        r = _peak_rss_2deg()
        print(
            f"thumb at 2°: {r['configs']:,} configurations in {r['seconds']:.1f} s, "
            f"peak RSS {r['peak_rss'] / 2**30:.2f} GiB (target < 1.5 GB), volume {r['volume']:.5f}"
        )


if __name__ == "__main__":
    main()
