"""Benchmark start-up: whole ``hand-design`` processes against ``python -c "import pinocchio, numpy"``.

Each entry point runs as a fresh process, outside any checkout, with its bytecode cached (``PYTHONPYCACHEPREFIX``,
after one untimed run) as an installed package has it; the figure is the median wall time of ``--repeats`` runs
(default 5), interleaved with the baseline's runs so that load from other processes hits each alike:

- ``hand-design --help``;
- ``hand-design evaluate`` at the paper's defaults (thumb step 5°, finger step 3°, voxel 0.05);
- ``hand-design evaluate-model`` on the three-chain gripper (``examples/templates/gripper3.urdf.xacro``, expanded
  once by xacro in the set-up): ``--thumb th_tip --tip f1_tip --tip f2_tip --step 10 --voxel 0.005``
  (3 chains of 3 joints, 550 configurations each).

``--compare DIR`` also runs every entry point with ``PYTHONPATH=DIR`` (another checkout, e.g. ``main``) in the same
rounds: the figures before and after.

``--crossover`` measures where the engine choice of :func:`hand_design.engines.choose_engine` switches: the paper
thumb (5 joints, 64 orientation bins) at several steps, evaluated by ``evaluate_chain`` in a fresh process with
``engine="numpy"`` and with ``engine="compiled"`` (whose first use imports numba and loads its cached kernels).

    python benchmarks/bench_startup.py [--repeats 5] [--compare /work/main] [--crossover]
"""

from __future__ import annotations

import argparse
import atexit
import itertools
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
GRIPPER = ROOT / "examples" / "templates" / "gripper3.urdf.xacro"
BASELINE = [sys.executable, "-c", "import pinocchio, numpy"]
#: The thumb steps (degrees) of ``--crossover`` and the fresh-process evaluation it times.
CROSSOVER_STEPS = (15.0, 10.0, 7.5, 6.0, 5.0)
CHAIN_RUN = (
    "import math, sys; from hand_design import HandModel, HandParameters, evaluate_chain; "
    "from hand_design.sampling import Sampling; "
    "s = Sampling.paper(thumb_step=math.radians(float(sys.argv[1])), engine=sys.argv[2]); "
    "print(evaluate_chain(HandModel.from_parameters(HandParameters()), 'thumb', s).n_configurations)"
)


#: Bytecode of every run goes here (as an installed package has its own), not into the checkouts.
PYCACHE = tempfile.mkdtemp(prefix="bench_startup_pycache_")
atexit.register(shutil.rmtree, PYCACHE, ignore_errors=True)


def _wall(cmd: Sequence[str], pythonpath: str | None) -> tuple[float, str]:
    """Wall time and stdout of ``cmd``, run outside any checkout (``PYTHONPATH`` alone picks the package)."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONDONTWRITEBYTECODE")}
    env["PYTHONPYCACHEPREFIX"] = PYCACHE
    if pythonpath is not None:
        env["PYTHONPATH"] = pythonpath
    t0 = time.perf_counter()
    res = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=tempfile.gettempdir(), check=False)
    elapsed = time.perf_counter() - t0
    if res.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({res.returncode}): {res.stderr.strip()[-500:]}")
    return elapsed, res.stdout


def _medians(rows: dict[str, tuple[list[str], str | None]], repeats: int) -> dict[str, float]:
    times: dict[str, list[float]] = {name: [] for name in rows}
    for cmd, path in rows.values():  # untimed: writes the bytecode
        _wall(cmd, path)
    for _ in range(repeats):
        for name, (cmd, path) in rows.items():
            times[name].append(_wall(cmd, path)[0])
    return {name: statistics.median(t) for name, t in times.items()}


def _gripper_urdf(folder: Path) -> Path:
    import xacro

    path = folder / "gripper3.urdf"
    path.write_text(xacro.process_file(str(GRIPPER)).toxml())
    return path


def startup(repeats: int, compare: str | None) -> None:
    """Print the median wall time of each entry point and its ratio to the baseline's."""
    with tempfile.TemporaryDirectory() as tmp:
        urdf = _gripper_urdf(Path(tmp))
        cli = [sys.executable, "-m", "hand_design"]
        model = ["evaluate-model", str(urdf), "--thumb", "th_tip", "--tip", "f1_tip", "--tip", "f2_tip"]
        entries = {
            "hand-design --help": [*cli, "--help"],
            "evaluate (paper defaults)": [*cli, "evaluate"],
            "evaluate-model (3-chain gripper)": [*cli, *model, "--step", "10", "--voxel", "0.005"],
        }
        trees = {"": str(ROOT)} if compare is None else {"": str(ROOT), " [compare]": compare}
        rows: dict[str, tuple[list[str], str | None]] = {"baseline": (BASELINE, None)}
        rows.update({f"{name}{tag}": (cmd, tree) for name, cmd in entries.items() for tag, tree in trees.items()})
        medians = _medians(rows, repeats)
    base = medians["baseline"]
    print(f"baseline python -c 'import pinocchio, numpy': {base:.3f} s (median of {repeats})")
    for name, value in medians.items():
        if name != "baseline":
            print(f"{name:<44} {value:7.3f} s  {value / base:5.2f}x baseline")
    if compare is not None:
        print(f"[compare]: the same commands with PYTHONPATH={compare}")


def crossover(repeats: int) -> None:
    """Print the fresh-process time of the paper thumb on each engine by grid size, and where they cross."""
    rows = []
    for step in CROSSOVER_STEPS:
        t: dict[str, list[float]] = {"numpy": [], "compiled": []}
        size = _wall([sys.executable, "-c", CHAIN_RUN, str(step), "numpy"], str(ROOT))[1]  # untimed: the bytecode
        for _ in range(repeats):
            for engine in t:
                elapsed, size = _wall([sys.executable, "-c", CHAIN_RUN, str(step), engine], str(ROOT))
                t[engine].append(elapsed)
        rows.append((int(size), statistics.median(t["numpy"]), statistics.median(t["compiled"])))
        print(f"thumb step {step:4g} deg: {int(size):>9,} configurations  numpy {rows[-1][1]:6.3f} s  "
              f"compiled {rows[-1][2]:6.3f} s", flush=True)  # fmt: skip
    for (n0, a0, b0), (n1, a1, b1) in itertools.pairwise(rows):
        d0, d1 = a0 - b0, a1 - b1
        if d0 <= 0 < d1:  # numpy faster at n0, compiled at n1: interpolate linearly in the size
            print(f"crossover: about {n0 + (n1 - n0) * (-d0) / (d1 - d0):,.0f} configurations")
            return
    print("no crossover in the measured sizes")


def main() -> None:
    """Run the start-up benchmark (or, with ``--crossover``, the engine crossover)."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--compare", metavar="DIR", help="also run every entry point with PYTHONPATH=DIR")
    parser.add_argument("--crossover", action="store_true", help="measure the engines' crossover instead")
    args = parser.parse_args()
    if args.crossover:
        crossover(args.repeats)
    else:
        startup(args.repeats, args.compare)


if __name__ == "__main__":
    main()
