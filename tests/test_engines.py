"""The three engines: compiled kernels against independent computations, agreement, threads, no-numba fallback.

Oracles: numpy's own floor/unique for voxel sets of known points, numpy's SVD for
manipulability, Pinocchio per configuration (the reference engine) for whole
chains, and the numpy engine for every split the composition can take.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import threading

import numpy as np
import pytest
from test_chains import ARM_HAND

from hand_design import HandModel, HandParameters
from hand_design.engines import ENGINES, compiled, default_engine
from hand_design.engines import _kernels as kernels
from hand_design.engines import numpy as numpy_engine
from hand_design.grid import JointGrid
from hand_design.kinematics import ChainKinematics
from hand_design.metrics import evaluate_chain
from hand_design.sampling import Sampling
from hand_design.study.config import StudyConfig
from hand_design.voxel_accumulator import VoxelAccumulator
from hand_design.voxels import VoxelSet


def _rel(a, b):
    return abs(a - b) / max(abs(a), abs(b), 1e-300)


def _rotation(rng):
    q, r = np.linalg.qr(rng.standard_normal((3, 3)))
    return q * np.sign(np.diag(r))


def test_engine_names_and_default():
    assert ENGINES == ("compiled", "numpy", "reference")
    assert default_engine() == "compiled"
    assert StudyConfig().metrics.engine == "compiled"  # the study resolves it once (its cache keys name it)


#: The kernels' "no mask" arguments.
NO_MASK = (np.ones((1, 1), np.uint8), False)


def test_occupancy_kernel_marks_exactly_the_voxels_of_known_points():
    """R_b p_n + t_b for random rotations: the bitmap's voxels are numpy's floor/unique of those points."""
    rng = np.random.default_rng(3)
    inner = rng.uniform(-0.3, 0.3, size=(500, 3))
    rot = np.stack([_rotation(rng) for _ in range(7)])
    trans = rng.uniform(-0.2, 0.2, size=(7, 3))
    pts = np.einsum("bij,nj->bni", rot, inner).reshape(-1, 3) + np.repeat(trans, len(inner), axis=0)
    size = 0.037
    expected = VoxelSet.from_points(pts, size)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    for kernel in (kernels.occupancy_parallel, kernels.occupancy_serial):
        acc = VoxelAccumulator.for_bounds(lo, hi, size)
        shift = acc.shift()
        kernel(inner / size, rot, trans / size + shift, acc.dims, acc.bitmap, *NO_MASK)
        assert acc.bitmap[-1] == 0  # nothing outside the bounds
        assert acc.result() == expected


def test_masked_kernels_count_only_the_kept_configurations():
    """With a keep mask, the voxels and the sums are those of the kept (placement, point) pairs alone."""
    rng = np.random.default_rng(11)
    inner = rng.uniform(-0.3, 0.3, size=(300, 3))
    rot = np.stack([_rotation(rng) for _ in range(5)])
    trans = rng.uniform(-0.2, 0.2, size=(5, 3))
    keep = (rng.random((5, 300)) < 0.3).astype(np.uint8)
    pts = np.einsum("bij,nj->bni", rot, inner) + trans[:, None, :]
    size = 0.041
    acc = VoxelAccumulator.for_bounds(pts.reshape(-1, 3).min(axis=0), pts.reshape(-1, 3).max(axis=0), size)
    kernels.occupancy_parallel(inner / size, rot, trans / size + acc.shift(), acc.dims, acc.bitmap, keep, True)
    assert acc.result() == VoxelSet.from_points(pts[keep.astype(bool)], size)
    cols = np.ascontiguousarray(rng.standard_normal((300, 4, 3)))
    out = np.zeros((1, 2))
    empty = np.zeros((1, 0, 3))
    kernels.jacobian_sums_serial(inner, cols, empty, empty, empty, np.zeros(0, np.int64), 4, 3, 1, True, True, out,
                                 keep[:1], True)  # fmt: skip
    kept = np.transpose(cols[keep[0].astype(bool)], (0, 2, 1))
    assert _rel(out[0, 0], np.linalg.svd(kept, compute_uv=False).prod(axis=1).sum()) < 1e-12
    assert _rel(out[0, 1], np.linalg.norm(kept[:, :, 1], axis=1).sum()) < 1e-12


def test_occupancy_kernel_flags_non_finite_points():
    """A NaN or infinite point marks the out-of-bounds byte instead of writing anywhere."""
    acc = VoxelAccumulator(np.zeros(3, np.int64), np.array([4, 4, 4]), 1.0)
    inner = np.array([[0.5, 0.5, 0.5], [np.nan, 0.0, 0.0], [np.inf, 1.0, 1.0], [9.0, 0.0, 0.0]])
    kernels.occupancy_serial(inner, np.eye(3)[None], np.zeros((1, 3)), acc.dims, acc.bitmap, *NO_MASK)
    assert acc.bitmap[-1] == 1
    assert acc.result() == VoxelSet.from_indices(np.array([[0, 0, 0]]), 1.0)


@pytest.mark.parametrize("rank", [0, 1, 2, 3])
def test_jacobian_kernel_measure_equals_singular_value_products(rank):
    """Per configuration, the kernel's measure of a rank-r Jacobian is the product of its r non-zero singular values."""
    rng = np.random.default_rng(rank)
    m = 5
    # J = A B with A (3 x r), B (r x m): rank r exactly; as columns (N, m, 3)
    jac = rng.standard_normal((64, 3, rank)) @ rng.standard_normal((64, rank, m))
    cols = np.ascontiguousarray(np.transpose(jac, (0, 2, 1)))
    # one outer placement, no outer joints: the kernel sums the inner columns' measure
    out = np.zeros((1, 2))
    empty = np.zeros((1, 0, 3))
    for kernel in (kernels.jacobian_sums_parallel, kernels.jacobian_sums_serial):
        kernel(
            np.zeros((64, 3)), cols, empty, empty, empty, np.zeros(0, np.int64), m, rank, 2, True, True, out, *NO_MASK
        )
        sv = np.linalg.svd(np.transpose(cols, (0, 2, 1)), compute_uv=False)
        expected = sv[:, :rank].prod(axis=1).sum() if rank else 0.0  # rank 0: no motion, W = 0
        assert out[0, 0] == expected == 0.0 if rank == 0 else _rel(out[0, 0], expected) < 1e-12
        assert _rel(out[0, 1], np.linalg.norm(cols[:, 2], axis=1).sum()) < 1e-12


@pytest.fixture(scope="module")
def arm_hand():
    return HandModel.from_urdf(ARM_HAND)


@pytest.mark.parametrize("inner_limit", [1, 3, 9, 27, 2**16])
def test_compiled_kernels_equal_numpy_passes_at_every_split(arm_hand, inner_limit):
    """A coupled chain on a base frame with a held joint: same voxels and sums whichever split is taken."""
    chain = arm_hand.make_chain("b", "b_tip", base="palm", hold={"a_abd": 0.1})
    grid = JointGrid(tuple(np.linspace(lo, hi, 5) for lo, hi in zip(chain.lower, chain.upper)))
    kin = ChainKinematics(arm_hand.model, chain, grid, inner_limit=inner_limit, chunk_points=7)
    lo, hi = kin.position_bounds()
    a, b = VoxelAccumulator.for_bounds(lo, hi, 0.004), VoxelAccumulator.for_bounds(lo, hi, 0.004)
    compiled.fill_voxels(kin, a, 1e-9)
    numpy_engine.add_positions(kin, b, 1e-9)
    assert a.result() == b.result()
    for rank in (1, 2, 3):
        w_c, s_c = compiled.jacobian_sums(kin, rank, chain.distal, True, True)
        w_n, s_n = numpy_engine.jacobian_sums(kin, rank, chain.distal, True, True)
        assert _rel(w_c, w_n) < 1e-12 and _rel(s_c, s_n) < 1e-12


def test_engines_agree_on_random_configurations_at_paper_steps_of_a_coupled_chain(arm_hand):
    """A coupled (mimic) 6-joint chain: each axis is a random subset of its 3-degree samples."""
    chain = arm_hand.make_chain("a", "a_tip")
    full = JointGrid.for_chain(chain, math.radians(3), fit_step=True)
    rng = np.random.default_rng(7)
    grid = JointGrid(tuple(np.sort(rng.choice(v, size=min(4, v.size), replace=False)) for v in full.values))
    out = {
        e: evaluate_chain(arm_hand, chain, Sampling.paper(voxel_size=0.003, engine=e), grid=grid, step=0.05)
        for e in ENGINES
    }
    ref = out["reference"]
    assert ref.rank == 3 and len(ref.voxels) > 10
    for e in ("compiled", "numpy"):
        assert out[e].voxels == ref.voxels, e
        assert _rel(out[e].manipulability, ref.manipulability) < 1e-12, e
        assert _rel(out[e].sensitivity, ref.sensitivity) < 1e-12, e


def test_concurrent_threads_get_the_sequential_numbers():
    """Two threads in the compiled engine at once (one runs the serial kernels): same numbers as one at a time."""
    hand = HandModel.from_parameters(HandParameters())
    settings = Sampling.paper(thumb_step=math.radians(10), finger_step=math.radians(10))
    chains = ["thumb", "index", "middle", "ring", "little", "thumb"]
    expected = {c: evaluate_chain(hand, c, settings) for c in set(chains)}
    got: dict[int, object] = {}
    errors: list[BaseException] = []

    def run(k: int, chain: str) -> None:
        try:
            for _ in range(3):
                got[k] = evaluate_chain(hand, chain, settings)
        except BaseException as exc:  # pragma: no cover - reported below
            errors.append(exc)

    threads = [threading.Thread(target=run, args=(k, c)) for k, c in enumerate(chains)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    for k, c in enumerate(chains):
        r, e = got[k], expected[c]
        assert r.voxels == e.voxels and r.manipulability == e.manipulability and r.sensitivity == e.sensitivity


def _run_python(code: str, *, pythonpath: str | None = None) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ)
    if pythonpath:
        env["PYTHONPATH"] = pythonpath + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, env=env)


_FALLBACK = """\
import math, sys
from dataclasses import replace
{block}
from hand_design import HandModel, HandParameters
from hand_design.engines import default_engine
from hand_design.sampling import Sampling
from hand_design.metrics import evaluate_chain
hand = HandModel.from_parameters(HandParameters())
s = Sampling.paper(thumb_step=math.radians(15), finger_step=math.radians(15), engine=ENGINE)
a = evaluate_chain(hand, "index", s)
b = evaluate_chain(hand, "thumb", s)
n = evaluate_chain(hand, "index", replace(s, engine="numpy"))
print(default_engine(), a.voxels == n.voxels, a.manipulability == n.manipulability, len(b.voxels) > 0)
"""


def test_missing_numba_falls_back_to_numpy_with_one_warning_line():
    res = _run_python(_FALLBACK.format(block="sys.modules['numba'] = None  # as if not installed\nENGINE = None"))
    assert res.returncode == 0, res.stderr
    assert res.stdout.split() == ["numpy", "True", "True", "True"]
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "numba" in lines[0] and "numpy engine" in lines[0]


def test_broken_numba_falls_back_at_first_use_with_one_warning_line(tmp_path):
    """numba is found but its import fails (a broken llvmlite): the compiled engine runs the numpy one."""
    (tmp_path / "numba").mkdir()
    (tmp_path / "numba" / "__init__.py").write_text("raise OSError('libllvmlite.so: cannot open shared object')\n")
    # named: grids this small would run on numpy without touching numba (engines.NUMPY_BELOW)
    res = _run_python(_FALLBACK.format(block="ENGINE = 'compiled'"), pythonpath=str(tmp_path))
    assert res.returncode == 0, res.stderr
    assert res.stdout.split() == ["compiled", "True", "True", "True"]
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "libllvmlite" in lines[0] and "numpy engine" in lines[0]


def test_compiled_without_numba_is_a_clear_error():
    code = (
        "import sys\n"
        "sys.modules['numba'] = None\n"
        "from hand_design.sampling import Sampling\n"
        "from hand_design.exceptions import InvalidParameterError\n"
        "try:\n"
        "    Sampling.paper(engine='compiled')\n"
        "except InvalidParameterError as exc:\n"
        "    print('error:', exc)\n"
        "from hand_design.cli import main\n"
        "sys.exit(main(['evaluate', '--engine', 'compiled', '--thumb-step', '30', '--finger-step', '30']))\n"
    )
    res = _run_python(code)
    assert res.returncode == 2
    out = res.stdout.strip().splitlines()
    assert out[0].startswith("error: engine 'compiled' needs numba") and "pip install numba" in out[0]
    err = res.stderr.strip().splitlines()
    assert len(err) == 1 and "needs numba" in err[0] and "Traceback" not in res.stderr
