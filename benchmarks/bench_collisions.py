"""Benchmark collision-free workspaces: the compiled engine with ``self`` collisions against its two baselines.

On the paper template with capsules (``collision_radius`` 0.018, the link radius) it times, medians of
``--repeat`` runs of ``evaluate_chain``:

- the thumb at ``--step`` (default 5 deg) without collisions, and with ``self`` collisions (target: at most 3x),
  as the load average picks the collision kernels' path, then on each path forced (threads, one thread), the
  four runs in turn (a drift of the machine's speed hits each alike);
- the thumb at ``--ref-step`` (default 10 deg) with ``self`` collisions in the compiled engine, and a bare
  Pinocchio + coal loop on the same grid (``computeCollisions`` per configuration, what a user would write: the
  reference engine's mask, without its kinematics), timed on up to ``--sample`` configurations and scaled
  (target: the compiled engine at least 50x faster).

Both ratios come from one run; the machine's load average is printed with them (a loaded machine slows the
parallel kernels most), and the CPU times (all threads) beside the wall times.

    python benchmarks/bench_collisions.py [--repeat 5] [--step 5] [--ref-step 10] [--sample 20000]
"""

from __future__ import annotations

import argparse
import itertools
import math
import os
import statistics
import time
from pathlib import Path

import pinocchio as pin

from hand_design import HandModel
from hand_design.collisions import chain_collisions, geometry_data
from hand_design.engines import _collide
from hand_design.grid import JointGrid
from hand_design.metrics import evaluate_chain
from hand_design.sampling import Sampling
from hand_design.sources.load import HandSource

TEMPLATE = Path(__file__).parent.parent / "urdf_templates" / "hand.urdf.xacro"


def _medians(fns, repeat: int) -> list[tuple[float, float]]:
    """Per function of ``fns``, the medians of its wall time and of the process's CPU time (all threads), the
    functions run in turn ``repeat`` times: a drift of the machine's speed during the run hits each alike.
    """
    wall: list[list[float]] = [[] for _ in fns]
    cpu: list[list[float]] = [[] for _ in fns]
    for _ in range(repeat):
        for k, fn in enumerate(fns):
            t0, c0 = time.perf_counter(), time.process_time()
            fn()
            wall[k].append(time.perf_counter() - t0)
            cpu[k].append(time.process_time() - c0)
    return [(statistics.median(w), statistics.median(c)) for w, c in zip(wall, cpu, strict=True)]


def _coal_loop_seconds(hand: HandModel, chain, grid: JointGrid, sample: int) -> float:
    """Seconds per configuration of a bare per-configuration Pinocchio + coal collision loop."""
    tested = chain_collisions(hand.geometry(), hand.model, chain, "self")
    model, geom = hand.model, tested.geometry
    data, gdata = model.createData(), geometry_data(geom)
    q = pin.neutral(model)
    idx = [(int(model.joints[p.joint_id].idx_q), p.axis) for p in chain.path]
    n = min(sample, grid.size)
    t0 = time.perf_counter()
    for values in itertools.islice(itertools.product(*grid.values), n):
        for i, a in idx:
            q[i] = values[a]
        pin.computeCollisions(model, data, geom, gdata, q, True)
    return (time.perf_counter() - t0) / n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--step", type=float, default=5.0)
    ap.add_argument("--ref-step", type=float, default=10.0)
    ap.add_argument("--sample", type=int, default=20_000)
    args = ap.parse_args()
    hand = HandModel.load(HandSource(TEMPLATE, {"collision_radius": 0.018}))
    chain = hand.make_chain("thumb", "thumb_tip")

    def evaluation(step: float, mode: str, busy: bool | None = None):
        """One evaluation (compiled and warmed); ``busy``: force that path of _collide's load switch."""
        sampling = Sampling(step=math.radians(step), voxel_size=0.05, collisions=mode, engine="compiled")
        evaluate_chain(hand, chain, sampling)

        def run() -> None:
            _collide._busy = busy_by_load if busy is None else lambda: busy
            try:
                evaluate_chain(hand, chain, sampling)
            finally:
                _collide._busy = busy_by_load

        return run

    print(f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} at the start")
    busy_by_load = _collide._busy
    runs = [evaluation(args.step, m, b) for m, b in (("none", None), ("self", None), ("self", False), ("self", True))]
    free, coll, *forced = _medians(runs, args.repeat)
    size = JointGrid.for_chain(chain, math.radians(args.step)).size
    print(f"thumb at {args.step:g} deg ({size} configurations), medians of {args.repeat}, the four runs in turn:")
    print(f"  no collisions      {free[0]:9.3f} s   (CPU {free[1]:.3f} s)")
    print(
        f"  self collisions    {coll[0]:9.3f} s   (CPU {coll[1]:.3f} s)   ratio {coll[0] / free[0]:6.1f}x "
        f"(CPU {coll[1] / free[1]:.1f}x)   (target <= 3x)"
    )
    for (wall, cpu), path in zip(forced, ("threads", "one thread"), strict=True):  # each path of the switch, forced
        print(f"    {path:<16} {wall:9.3f} s   (CPU {cpu:.3f} s)   ratio {wall / free[0]:6.1f}x")
    grid = JointGrid.for_chain(chain, math.radians(args.ref_step))
    compiled = _medians([evaluation(args.ref_step, "self")], args.repeat)[0][0]
    coal = _coal_loop_seconds(hand, chain, grid, args.sample) * grid.size
    print(f"thumb at {args.ref_step:g} deg ({grid.size} configurations):")
    print(f"  compiled, self     {compiled:9.3f} s")
    print(f"  coal loop (mask)   {coal:9.3f} s   ratio {coal / compiled:6.1f}x   (target >= 50x)")
    print(f"load average {os.getloadavg()[0]:.1f} at the end")


if __name__ == "__main__":
    main()
