"""Benchmark sweeps that outgrow one core: serial vs processes, and a 0.005 length-step study.

1. The paper-default normalisation sweep (253 thumb + 136 finger designs, no cache)
   under the ``serial`` and ``processes`` executors, in the same run, and the speed-up
   (target >= 1.7x on 2 cores).
2. ``hand-design reproduce`` of the study on a 0.005 length grid (946 x 496 designs in
   the normalisation set), with CSV and with Parquet tables: design counts, wall time
   (target <= 60 s), and the peak memory of the whole process tree, sampled every
   0.2 s (target <= 1 GB).

    python benchmarks/bench_scale.py [--skip-fine]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import psutil

from hand_design.study.cache import DesignCache
from hand_design.study.config import StudyConfig
from hand_design.study.jobs import DesignJob
from hand_design.study.sweep import sweep


def _sweep_seconds(executor: str) -> float:
    cfg = StudyConfig()
    norm = cfg.normalisation_space()
    jobs = [DesignJob("thumb", t, cfg.hand, cfg.metrics) for t in norm.thumb]
    jobs += [DesignJob("finger", f, cfg.hand, cfg.metrics) for f in norm.finger]
    t0 = time.perf_counter()
    sweep(jobs, cache=DesignCache(None), executor=executor, quiet=True, calibrate=False)
    return time.perf_counter() - t0


def _tree_rss(proc: psutil.Process) -> int:
    total = 0
    for p in [proc, *proc.children(recursive=True)]:
        try:
            total += p.memory_info().rss
        except psutil.Error:
            pass
    return total


def _fine_study(table_format: str = "csv") -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        cfg = Path(tmp) / "fine.toml"
        cfg.write_text("[designs]\nlength_step = 0.005\n")
        counts = StudyConfig.from_file(cfg).normalisation_space().counts
        t0 = time.perf_counter()
        proc = subprocess.Popen(
            [sys.executable, "-m", "hand_design", "reproduce", "--config", str(cfg), "-o", f"{tmp}/out", "--quiet",
             "--table-format", table_format]
        )  # fmt: skip
        ps = psutil.Process(proc.pid)
        peak = 0
        while proc.poll() is None:
            peak = max(peak, _tree_rss(ps))
            time.sleep(0.2)
        seconds = time.perf_counter() - t0
        if proc.returncode != 0:
            raise SystemExit(f"reproduce failed with {proc.returncode}")
        size = Path(f"{tmp}/out/pairs.{table_format}").stat().st_size
    return {"counts": counts, "seconds": seconds, "peak": peak, "pairs": size}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--skip-fine", action="store_true", help="skip the 0.005-step study")
    args = ap.parse_args()
    serial = _sweep_seconds("serial")
    procs = _sweep_seconds("processes")
    print("normalisation sweep at paper defaults (389 designs, no cache)")
    print(f"  serial:    {serial:7.1f} s")
    print(f"  processes: {procs:7.1f} s   speed-up {serial / procs:.2f}x (target >= 1.7x, {psutil.cpu_count()} cores)")
    if not args.skip_fine:
        print("study at length step 0.005 (hand-design reproduce, processes executor, no cache)")
        for fmt in ("csv", "parquet"):
            r = _fine_study(fmt)
            c = r["counts"]
            if fmt == "csv":
                print(f"  normalisation set: {c['thumb']} thumb x {c['finger']} finger designs = {c['pairs']:,} pairs")
            ok = "ok" if r["seconds"] <= 60 and r["peak"] <= 1e9 else "MISSED"
            print(
                f"  --table-format {fmt:<8} wall time {r['seconds']:5.1f} s (target <= 60 s); peak RSS of the process "
                f"tree {r['peak'] / 2**30:.2f} GiB (target <= 1 GB): {ok}; pairs.{fmt} {r['pairs'] / 2**20:.0f} MiB"
            )


if __name__ == "__main__":
    main()
