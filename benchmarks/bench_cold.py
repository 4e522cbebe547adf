"""Benchmark the two runs xacro weighs on: a cold ``reproduce`` and a template sweep, against same-run baselines.

1. **Cold reproduce**: ``hand-design reproduce --no-cache --quiet`` at the paper's defaults as a whole process,
   each repeat in a fresh temporary folder (numba's kernels already compiled: the first, warm-up run compiles
   them). Its baseline is the bare Pinocchio loop (``bench_metrics.bare_loop_seconds``:
   ``computeFrameJacobian`` + ``updateFramePlacement`` per configuration, the paper thumb at 5°), measured in
   the same run; one **unit** is that loop's time per 100k configurations. Target: at most 100 units.
2. **Template sweep**: ``examples/templates/gripper3_space.toml`` (105 designs, 10°) through ``hand-design
   optimise`` (``run_optimise``, exhaustive, no cache, the ``processes`` executor on 2 workers), in-process
   after a warm-up, and the whole command as a process; against the time plain xacro alone takes to expand
   the same 105 designs (``xacro.process_file(...).toprettyxml(indent="  ")``, one process). Target: at least
   20 designs/s.

Medians over ``--repeats`` (default 3; the cold reproduce takes 10-50 s a run on a loaded 2-core machine).

    python benchmarks/bench_cold.py [--repeats 3] [--skip-reproduce] [--skip-sweep]
"""

from __future__ import annotations

import argparse
import logging
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

from bench_metrics import bare_loop_seconds
from bench_template import SPACE, oracle

from hand_design import HandModel, HandParameters

ROOT = Path(__file__).resolve().parents[1]
WORKERS = 2


def _process(args: list[str]) -> float:
    """Wall seconds of ``python -m hand_design ARGS`` (its output dropped; its errors end the benchmark)."""
    t0 = time.perf_counter()
    run = subprocess.run([sys.executable, "-m", "hand_design", *args], capture_output=True, text=True)
    if run.returncode:
        raise SystemExit(f"hand-design {' '.join(args)} failed: {run.stderr.strip()}")
    return time.perf_counter() - t0


def unit_seconds(sample: int = 100_000) -> float:
    """The bare Pinocchio loop's seconds per 100k configurations (paper thumb, 5°)."""
    t, n, _ = bare_loop_seconds(HandModel.from_parameters(HandParameters()), "thumb", math.radians(5), sample)
    return t / n * 100_000


def cold_reproduce(repeats: int) -> None:
    """Cold ``reproduce`` runs, each in a fresh folder, interleaved with the bare loop; medians and units."""
    runs, units = [], []
    with tempfile.TemporaryDirectory() as tmp:
        _process(["reproduce", "--no-cache", "--quiet", "-o", f"{tmp}/warm"])  # numba's kernels, imports
        for k in range(repeats):
            units.append(unit_seconds())
            runs.append(_process(["reproduce", "--no-cache", "--quiet", "-o", f"{tmp}/cold{k}"]))
            print(f"  reproduce {k + 1}: {runs[-1]:.2f} s, unit {units[-1]:.3f} s; load {os.getloadavg()[0]:.2f}")
    run, unit = statistics.median(runs), statistics.median(units)
    ok = "ok" if run / unit <= 100 else "MISSED"
    print(f"cold reproduce: {run:.2f} s (median of {repeats}); bare loop {unit:.3f} s per 100k configurations")
    print(f"summary: cold reproduce = {run / unit:.0f} bare-loop units (target <= 100: {ok})")


def plain_xacro_seconds(designs: list[dict[str, float]]) -> float:
    """Seconds plain xacro takes to expand every design of the gripper3 space (the template's own text)."""
    import xacro

    path = str(SPACE.parent / "gripper3.urdf.xacro")
    cwd = os.getcwd()
    t0 = time.perf_counter()
    for d in designs:
        xacro.process_file(path, mappings={k: repr(float(v)) for k, v in d.items()}).toprettyxml(indent="  ")
        os.chdir(cwd)
    return time.perf_counter() - t0


def template_sweep(repeats: int) -> None:
    """Designs/s of ``optimise`` on gripper3 (in-process and as a process), against plain xacro's expansion time."""
    from hand_design.study.cache import DesignCache
    from hand_design.study.optimise import run_optimise
    from hand_design.study.optimise_config import OptimiseConfig

    designs = oracle.enumerate_designs(oracle.read_space(SPACE))
    n = len(designs)

    def sweep() -> float:
        t0 = time.perf_counter()
        config = OptimiseConfig.from_file(SPACE).with_method("exhaustive")
        run_optimise(config, cache=DesignCache(None), executor="processes", workers=WORKERS, quiet=True)
        return time.perf_counter() - t0

    logging.disable(logging.WARNING)  # the template's "flexion sense ambiguous" lines, once a design
    warnings.simplefilter("ignore")
    sweep()  # warm-up: imports, kernels
    inproc, whole, xacro_s = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(repeats):
            xacro_s.append(plain_xacro_seconds(designs))
            inproc.append(sweep())
            args = ["optimise", "--config", str(SPACE), "--no-cache", "--quiet", "--executor", "processes"]
            whole.append(_process([*args, "--workers", str(WORKERS), "-o", f"{tmp}/g{k}"]))
            print(
                f"  sweep {k + 1}: in-process {inproc[-1]:.2f} s, process {whole[-1]:.2f} s, "
                f"plain xacro {xacro_s[-1]:.2f} s; load {os.getloadavg()[0]:.2f}"
            )
    t, w, x = statistics.median(inproc), statistics.median(whole), statistics.median(xacro_s)
    ok = "ok" if n / t >= 20 else "MISSED"
    print(f"template sweep, gripper3 at 10°, {n} designs, {WORKERS} workers (medians of {repeats}):")
    print(f"  run_optimise in-process {t:.2f} s = {n / t:.1f} designs/s (target >= 20: {ok})")
    print(f"  the whole command {w:.2f} s = {n / w:.1f} designs/s (imports and start-up included)")
    print(f"  plain xacro alone {x:.2f} s = {n / x:.1f} designs/s; the sweep takes {t / x:.2f}x xacro's time")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--skip-reproduce", action="store_true")
    ap.add_argument("--skip-sweep", action="store_true")
    args = ap.parse_args()
    print(f"{os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}; medians of {args.repeats}")
    if not args.skip_reproduce:
        cold_reproduce(args.repeats)
    if not args.skip_sweep:
        template_sweep(args.repeats)


if __name__ == "__main__":
    main()
