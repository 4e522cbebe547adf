"""Benchmark the metrics engines against a bare Pinocchio loop; JIT compile cost; the 2-degree thumb.

Measured in the same run, on this machine:

1. **Baseline**: the loop a user would write instead, per configuration
   ``computeFrameJacobian(..., LOCAL_WORLD_ALIGNED)`` plus ``updateFramePlacement``
   of the tip frame (kinematics only: no voxels, no manipulability), timed on
   ``--loop-sample`` configurations of the grid and scaled to the full grid.
2. The ``compiled``, ``numpy`` and ``reference`` engines on one thumb design at 5°
   and one finger chain at 3°, all metrics (W, voxels, s); the model build is
   timed separately and excluded. The reference engine runs on a subsample and
   is scaled like the baseline.
3. The first call's JIT compile, in a fresh process with an empty numba cache,
   and the same call in a second process that loads the kernels from that cache.
4. The thumb at 2° (~480 M configurations) in a subprocess: time and peak RSS.

Targets (2 cores): thumb 5° <= 0.04 s and >= 150x the bare loop, finger 3° <= 0.015 s,
thumb 2° <= 1.5 s with peak RSS <= 1 GB.

    python benchmarks/bench_metrics.py [--repeat 15] [--loop-sample 100000] [--skip-2deg] [--skip-jit]
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time

import pinocchio as pin

from hand_design import HandModel, HandParameters
from hand_design.engines.reference import iter_kinematics
from hand_design.grid import JointGrid
from hand_design.metrics import evaluate_chain
from hand_design.sampling import Sampling

THUMB = (0.21, 0.17, 0.13)
FINGER = (0.19, 0.14, 0.12)


def _hand() -> HandModel:
    return HandModel.from_parameters(HandParameters(thumb=THUMB, finger=FINGER))


def _median_time(fn, repeat: int) -> tuple[float, float, float]:
    fn()  # warm-up: imports, kernels
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), min(times), max(times)


def bare_loop_seconds(hand: HandModel, chain: str, step: float, sample: int) -> tuple[float, int, int]:
    """Seconds of the bare Pinocchio loop on the first ``sample`` grid configurations, the sample and grid sizes."""
    c = hand.chain(chain)
    grid = JointGrid.for_chain(c, step)
    model = hand.model
    data = model.createData()
    q = pin.neutral(model)
    idx = [int(i) for i in c.idx_q]
    fid = c.tip_frame_id
    lwa = pin.LOCAL_WORLD_ALIGNED
    n = min(sample, grid.size)
    configs = list(itertools.islice(itertools.product(*(v.tolist() for v in grid.values)), n))
    t0 = time.perf_counter()
    for values in configs:
        for i, v in zip(idx, values):
            q[i] = v
        pin.computeFrameJacobian(model, data, q, fid, lwa)
        pin.updateFramePlacement(model, data, fid)
    return time.perf_counter() - t0, n, grid.size


def reference_seconds(hand: HandModel, chain: str, step: float, sample: int) -> tuple[float, int]:
    """Seconds of the reference engine's kinematics on the first ``sample`` configurations."""
    c = hand.chain(chain)
    grid = JointGrid.for_chain(c, step)
    n = min(sample, grid.size)
    t0 = time.perf_counter()
    for _ in iter_kinematics(hand.model, c, grid, limit=n):
        pass
    return time.perf_counter() - t0, n


_CHILD = (
    "import json, math, resource, time, sys\n"
    "t0 = time.perf_counter()\n"
    "from hand_design import HandModel, HandParameters\n"
    "from hand_design.sampling import Sampling\n"
    "from hand_design.metrics import evaluate_chain\n"
    "hand = HandModel.from_parameters(HandParameters(thumb={thumb!r}))\n"
    "t1 = time.perf_counter()\n"
    "m = evaluate_chain(hand, 'thumb', Sampling.paper(thumb_step=math.radians({step})))\n"
    "t2 = time.perf_counter()\n"
    "rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024\n"
    "print(json.dumps({{'setup': t1 - t0, 'seconds': t2 - t1, 'peak_rss': rss, 'configs': m.n_configurations,"
    " 'volume': m.volume, 'W': m.manipulability}}))\n"
)


def child(step_deg: float, env: dict[str, str] | None = None) -> dict:
    """Evaluate the thumb at ``step_deg`` in a fresh Python process; its timings and peak RSS."""
    code = _CHILD.format(thumb=THUMB, step=step_deg)
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, env={**os.environ, **(env or {})}
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=15)
    ap.add_argument("--loop-sample", type=int, default=100_000)
    ap.add_argument("--ref-sample", type=int, default=50_000)
    ap.add_argument("--skip-2deg", action="store_true")
    ap.add_argument("--skip-jit", action="store_true")
    args = ap.parse_args()

    print(f"design thumb {THUMB}, finger {FINGER}; {os.cpu_count()} cores; medians of {args.repeat}")
    build, _, _ = _median_time(_hand, args.repeat)
    print(f"model build (xacro + Pinocchio), excluded below: {build:.3f} s")
    hand = _hand()
    targets = {"thumb": 0.04, "index": 0.015}
    print(
        f"{'chain':<7}{'step':>5}{'configs':>11}{'bare loop s':>13}{'compiled s':>12}{'numpy s':>9}"
        f"{'reference s':>13}{'vs loop':>9}{'vs numpy':>10}{'target':>8}"
    )
    for chain, step_deg in (("thumb", 5), ("index", 3)):
        step = math.radians(step_deg)
        row = {}
        for engine in ("compiled", "numpy"):
            settings = Sampling.paper(engine=engine)
            row[engine] = _median_time(
                lambda s=settings, c=chain, st=step: evaluate_chain(hand, c, s, step=st), args.repeat
            )
        t_loop, n_loop, size = bare_loop_seconds(hand, chain, step, args.loop_sample)
        loop = t_loop * size / n_loop
        t_ref, n_ref = reference_seconds(hand, chain, step, args.ref_sample)
        ref = t_ref * size / n_ref
        comp, nump = row["compiled"][0], row["numpy"][0]
        ok = "ok" if comp <= targets[chain] else "MISSED"
        print(
            f"{chain:<7}{step_deg:>4}°{size:>11,}{loop:>13.2f}{comp:>12.4f}{nump:>9.3f}{ref:>13.1f}"
            f"{loop / comp:>8.0f}x{nump / comp:>9.1f}x{ok:>8}"
        )
        print(
            f"  bare loop: {n_loop:,} configurations in {t_loop:.2f} s ({t_loop / n_loop * 1e6:.2f} us each), "
            f"scaled to {size:,}; reference: {t_ref / n_ref * 1e6:.2f} us each; compiled min {row['compiled'][1]:.4f} "
            f"max {row['compiled'][2]:.4f} s"
        )
        if chain == "thumb":
            print(f"  thumb ratio to the bare loop: target >= 150x: {'ok' if loop / comp >= 150 else 'MISSED'}")
    if not args.skip_jit:
        with tempfile.TemporaryDirectory() as cache:
            env = {"NUMBA_CACHE_DIR": cache}
            cold = child(5, env)
            warm = child(5, env)
        print(
            f"first call in a fresh process, empty numba cache (JIT compile): {cold['seconds']:.2f} s; "
            f"same call loading the cached kernels: {warm['seconds']:.3f} s "
            f"(one-off cost {cold['seconds'] - warm['seconds']:.2f} s)"
        )
    if not args.skip_2deg:
        runs = [child(2) for _ in range(3)]
        secs = statistics.median(r["seconds"] for r in runs)
        rss = max(r["peak_rss"] for r in runs)
        r = runs[0]
        print(
            f"thumb at 2°: {r['configs']:,} configurations in {secs:.2f} s (median of 3, kernels cached; "
            f"target <= 1.5 s: {'ok' if secs <= 1.5 else 'MISSED'}), peak RSS {rss / 2**30:.2f} GiB "
            f"(target <= 1 GB: {'ok' if rss <= 1e9 else 'MISSED'}), volume {r['volume']:.5f}"
        )


if __name__ == "__main__":
    main()
