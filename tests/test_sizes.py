"""Sizes checked in bytes before anything is allocated, step rules, and the URDF cache's checksums.

Hostile inputs run in a subprocess under a low address-space limit (RLIMIT_AS):
an input that allocated its grid, bitmap or tables before checking would die of
a MemoryError with a traceback there, where the checked one exits 2 with one line.
"""

from __future__ import annotations

import math
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from study_utils import REDUCED_TOML, output_bytes

from hand_design import budget
from hand_design.design_sets import DesignSpace, design_count, enumerate_designs
from hand_design.exceptions import GridError, GridTooLargeError, InvalidParameterError
from hand_design.grid import MIN_STEP, JointGrid, sample_count
from hand_design.hand_parameters import HandParameters
from hand_design.kinematics import ChainKinematics
from hand_design.metrics import evaluate_chain
from hand_design.model import HandModel
from hand_design.params import DesignRule
from hand_design.sampling import Sampling
from hand_design.urdf import cached_urdf, find_cached_urdf, generate_urdf, store_cached_urdf, urdf_arguments_digest
from hand_design.voxel_accumulator import DENSE_LIMIT, VoxelAccumulator
from hand_design.voxels import VoxelSet, overlap_counts, voxel_indices

ROOT = Path(__file__).resolve().parents[1]
FIXTURES = Path(__file__).parent / "fixtures"
THREE = FIXTURES / "three_finger.urdf"
#: Address space of the hostile-input subprocesses: enough for Python, Pinocchio and numba, far below the
#: gigabytes every one of these inputs allocated before it was checked.
LOW_AS = 1_500_000_000
GIB = 2**30


def run_limited(*args: str, address_space: int = LOW_AS, env: dict | None = None, timeout: float = 120):
    """``hand-design ARGS`` in a subprocess whose address space is limited to ``address_space`` bytes."""
    code = (
        "import resource, sys\n"
        f"resource.setrlimit(resource.RLIMIT_AS, ({address_space}, {address_space}))\n"
        "from hand_design.cli import main\n"
        "sys.exit(main(sys.argv[1:]))\n"
    )
    full_env = {**os.environ, "PYTHONPATH": str(ROOT), **(env or {})}
    return subprocess.run(
        [sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=timeout, env=full_env
    )


def one_line_error(res: subprocess.CompletedProcess) -> str:
    """The single stderr line of a refused input (exit 2, no traceback)."""
    assert res.returncode == 2, (res.returncode, res.stderr[-2000:])
    assert "Traceback" not in res.stderr and "MemoryError" not in res.stderr, res.stderr[-2000:]
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith("hand-design: error: "), lines[0]
    return lines[0]


def gib(text: str) -> list[float]:
    """Every size in GiB named in ``text`` (sizes in TiB and above counted in GiB)."""
    scale = {"GiB": 1, "TiB": 2**10, "PiB": 2**20, "EiB": 2**30}
    return [float(v) * scale[u] for v, u in re.findall(r"([\d.]+(?:e\+\d+)?) (GiB|TiB|PiB|EiB)", text)]


# ---------------------------------------------------------------------- the budget


def test_memory_budget_defaults_to_half_the_ram(monkeypatch):
    """Without argument or environment variable, the budget is half of psutil's total memory (or of ulimit -v)."""
    import resource

    import psutil

    monkeypatch.delenv(budget.MEMORY_BUDGET_ENV, raising=False)
    ram = psutil.virtual_memory().total
    soft = resource.getrlimit(resource.RLIMIT_AS)[0]
    limited = soft != resource.RLIM_INFINITY and soft < ram
    assert budget.memory_budget() == (soft if limited else ram) // 2
    assert ("address-space limit" if limited else "RAM") in budget.budget_source()


def test_memory_budget_environment_and_argument(monkeypatch):
    """HAND_DESIGN_MEMORY_BUDGET (bytes) replaces the default; an argument replaces both; junk is refused."""
    monkeypatch.setenv(budget.MEMORY_BUDGET_ENV, "123456789")
    assert budget.memory_budget() == 123456789
    assert budget.memory_budget(1000) == 1000
    assert budget.budget_source() == budget.MEMORY_BUDGET_ENV
    for bad in ("lots", "-5", "1.5", "0"):
        monkeypatch.setenv(budget.MEMORY_BUDGET_ENV, bad)
        with pytest.raises(InvalidParameterError, match=budget.MEMORY_BUDGET_ENV):
            budget.memory_budget()
    with pytest.raises(InvalidParameterError, match="memory_budget"):
        budget.memory_budget(0)


def test_budget_follows_a_lower_address_space_limit():
    """Under ``ulimit -v`` the default budget is half of the limit, not of the RAM."""
    code = (
        "import resource\n"
        "resource.setrlimit(resource.RLIMIT_AS, (1 << 31, 1 << 31))\n"
        "from hand_design import budget\n"
        "print(budget.memory_budget(), budget.budget_source())\n"
    )
    res = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)}
    )
    half, source = res.stdout.split(" ", 1)
    assert int(half) == 1 << 30
    assert "address-space limit" in source


def test_format_bytes():
    """Human-readable binary units, three digits."""
    assert budget.format_bytes(512) == "512 B"
    assert budget.format_bytes(int(13.2 * GIB)) == "13.2 GiB"
    assert budget.format_bytes(3 * 2**40) == "3 TiB"
    assert budget.format_bytes(10**400) == "1e+400 B"


# ---------------------------------------------------------------------- step rules


def test_step_below_the_minimum_is_a_grid_error():
    """Steps below MIN_STEP (1e-320 overflowed the sample count) are refused by the one step check."""
    for bad in (1e-320, MIN_STEP / 2):
        with pytest.raises(GridError, match=r"below the smallest step 1e-09"):
            sample_count(0.0, 1.0, bad)
    assert sample_count(0.0, 1e-6, 1e-9) == 1001


def test_step_larger_than_the_range_is_an_error():
    """A step larger than a non-empty range names the joint, range and step; a zero-width range has one sample."""
    with pytest.raises(GridError, match=r"joint step 5\.7\d*e\+13 deg is larger than the range of q \[0, 57\.29") as e:
        sample_count(0.0, 1.0, 1e12, joint="q")
    assert "hold=" in str(e.value) and e.value.fix == ("step", "hold") and e.value.name == "q"
    assert sample_count(0.5, 0.5, 1e12) == 1  # zero-width: one sample on purpose
    assert sample_count(0.0, 1.0, 1.0) == 2
    assert sample_count(0.0, 1.0, 1.0 + 1e-9) == 2  # within the limit-digits tolerance


def test_counts_that_cannot_be_represented_are_refused():
    """A range too wide to count at the step is a GridTooLargeError; a range that is not finite a GridError."""
    with pytest.raises(GridTooLargeError, match="more samples than can be counted"):
        sample_count(0.0, 1e300, 1e-9)
    with pytest.raises(GridError, match="not finite"):
        sample_count(-1e308, 1e308, 1.0)


def test_thumb_step_larger_than_the_range_is_refused_and_holding_gives_one_sample():
    """--thumb-step 1e12 became a one-sample grid; now it is refused; one sample needs holding the joint."""
    hand = HandModel.from_parameters()
    chain = hand.chain("thumb")
    with pytest.raises(GridError, match=r"larger than the range of thumb_q1 \[-30, 90\] deg"):
        JointGrid.for_chain(chain, 1e12)
    with pytest.raises(GridError, match=r"larger than the range of thumb_q1"):
        evaluate_chain(hand, "thumb", Sampling.paper(thumb_step=1e12))
    held = JointGrid.for_chain(chain, 1e12, only=[False] * chain.dof)
    assert held.shape == (1,) * chain.dof


def test_fit_step_fits_a_step_larger_than_the_range_to_its_two_ends():
    """With fit_step=True a too-coarse step is fitted to the range: both ends, never one sample."""
    hand = HandModel.from_urdf(THREE.read_text())
    chain = hand.make_chain("f1", "f1_tip")
    grid = JointGrid.for_chain(chain, 1e12, fit_step=True)
    assert grid.shape == (2, 2)
    assert grid.values[0].tolist() == [0.0, math.pi / 2]
    with pytest.raises(GridError, match="fit_step=True: both ends"):
        JointGrid.for_chain(chain, 1e12, fit_step=False)


def test_zero_width_range_stays_one_sample():
    """A zero-width range (a joint given lower == upper) is a one-sample joint at any step."""
    hand = HandModel.from_urdf(THREE.read_text())
    chain = hand.make_chain("f1", "f1_tip", ranges={"f1_j2": (0.3, 0.3)})
    assert JointGrid.for_chain(chain, math.radians(10)).shape == (10, 1)


def test_study_config_refuses_a_huge_step():
    """thumb_step_deg = 1e308 is refused while the configuration loads, naming the key and the range."""
    from hand_design.exceptions import ConfigError
    from hand_design.study.config import StudyConfig

    with pytest.raises(ConfigError, match=r"sampling\.thumb_step_deg.*larger than the range of thumb joint 1"):
        StudyConfig.from_toml("[sampling]\nthumb_step_deg = 1e308\n")


# ---------------------------------------------------------------------- grids and kinematics


def test_configuration_limit_is_the_documented_work_budget(monkeypatch):
    """A thumb at 1 deg (1.47e10 configurations) is refused; the limit is 2^32 unless overridden."""
    monkeypatch.delenv(budget.CONFIGURATIONS_ENV, raising=False)
    hand = HandModel.from_parameters()
    with pytest.raises(GridTooLargeError, match=r"1\.47e\+10 configurations exceeds the limit of 4\.29e\+09"):
        JointGrid.for_chain(hand.chain("thumb"), math.radians(1))
    monkeypatch.setenv(budget.CONFIGURATIONS_ENV, "1000")
    assert budget.configuration_limit() == 1000
    with pytest.raises(GridTooLargeError, match=r"exceeds the limit of 1e\+03 \(HAND_DESIGN_MAX_CONFIGURATIONS"):
        JointGrid.for_chain(hand.chain("index"), math.radians(15))


def test_kinematics_estimate_bounds_what_is_allocated():
    """The estimate covers the grid's samples, the placements and the split parts actually built."""
    hand = HandModel.from_parameters()
    for name, step in (("thumb", 5), ("index", 3)):
        chain = hand.chain(name)
        grid = JointGrid.for_chain(chain, math.radians(step))
        kin = ChainKinematics(hand.model, chain, grid)
        size = budget.kinematics_bytes(chain.path, grid.shape)
        assert size.values == sum(v.nbytes for v in grid.values)
        assert size.placements == sum(js.rotations.nbytes + js.translations.nbytes for js in kin.joints)
        parts = kin.parts
        assert size.inner_points == len(parts.inner.points)
        assert size.outer_points == len(parts.outer.rotations)
        outer = parts.outer
        built_outer = sum(a.nbytes for a in (outer.rotations, outer.translations, *outer.axes, *outer.linear))
        built_outer += sum(a.nbytes for a in outer.origins)
        assert size.inner >= parts.inner.points.nbytes + parts.inner.columns.nbytes
        assert size.outer >= built_outer
        chunk = next(kin.iter_jacobian_columns())
        assert size.chunk >= chunk.nbytes
        assert size.chunk_points >= len(chunk)


def test_grid_over_the_memory_budget_names_its_size():
    """A grid whose kinematics exceed the budget is a GridTooLargeError with both sizes and the joints."""
    hand = HandModel.from_parameters()
    chain = hand.chain("thumb")
    size = budget.kinematics_bytes(chain.path, (25, 25, 25, 19, 19))
    with pytest.raises(GridTooLargeError) as e:
        JointGrid.for_chain(chain, math.radians(5), memory_budget=size.total - 1)
    msg = str(e.value)
    assert budget.format_bytes(size.total) in msg
    assert f"memory budget of {budget.format_bytes(size.total - 1)} (memory_budget=)" in msg
    assert "thumb_q1 (25 samples)" in msg and "hold=" in msg
    assert e.value.fix == ("hold", "ranges", "base", "step")
    JointGrid.for_chain(chain, math.radians(5), memory_budget=size.total)
    grid = JointGrid.for_chain(chain, math.radians(5))
    with pytest.raises(GridTooLargeError, match="chain 'thumb' on its joint grid 25 x 25 x 25 x 19 x 19"):
        ChainKinematics(hand.model, chain, grid, memory_budget=size.total - 1)


def _wide_urdf(tmp_path: Path, limit: str) -> Path:
    """The three-finger fixture with f1's joint limits set to +-``limit`` rad."""
    text = THREE.read_text().replace('lower="0" upper="1.5707963267948966"', f'lower="-{limit}" upper="{limit}"', 2)
    path = tmp_path / f"wide_{limit}.urdf"
    path.write_text(text)
    return path


def test_evaluate_urdf_huge_limits_are_refused_before_allocating(tmp_path):
    """Joint limits of +-1e9 rad: 1.1e10 samples a joint; refused by the count, nothing allocated."""
    res = run_limited("evaluate-urdf", str(_wide_urdf(tmp_path, "1e9")), "--tip", "f1_tip", "--hold", "f1_j2=0")
    line = one_line_error(res)
    assert "joint grid 11459155904 = 1.15e+10 configurations exceeds the limit of 4.29e+09" in line
    assert "f1_j1 (11459155904 samples)" in line


def test_evaluate_urdf_wide_limits_under_the_count_are_refused_by_bytes(tmp_path):
    """+-1e7 rad at 10 deg: 1.15e8 configurations (under the count limit) but about 60 GiB: a clean refusal."""
    res = run_limited("evaluate-urdf", str(_wide_urdf(tmp_path, "1e7")), "--tip", "f1_tip", "--hold", "f1_j2=0")
    line = one_line_error(res)
    assert "chain 'f1_tip' on its joint grid 114591560 = 1.15e+08 configurations" in line
    needed = gib(line.split("would need", 1)[1])[0]
    assert 30 < needed < 200
    assert "over the memory budget of" in line and "address-space limit" in line


def test_continuous_joint_with_a_huge_range_is_refused_by_bytes():
    """--range f2_j1 -1e9 1e9 (degrees) on a continuous joint: 2e8 samples, 13 GiB of placements before."""
    res = run_limited(
        "evaluate-urdf", str(THREE), "--tip", "f2_tip", "--range", "f2_j1", "-1000000000", "1000000000",
        "--hold", "wrist=0", "--hold", "f2_j2=0", "--hold", "f2_j3=0",
    )  # fmt: skip
    line = one_line_error(res)
    assert "joint grid 200000001 = 2e+08 configurations" in line
    placements = re.search(r"placements ([\d.]+ GiB)", line)
    assert placements is not None and placements.group(1) == budget.format_bytes(200000001 * 96)


def test_step_1e_320_with_fit_step_is_a_grid_error():
    """--step 1e-320 --fit-step overflowed the fitted count; now the step check refuses it."""
    res = run_limited("evaluate-urdf", str(THREE), "--tip", "f1_tip", "--step", "1e-320", "--fit-step")
    assert "below the smallest step 1e-09" in one_line_error(res)


def test_thumb_step_1e12_is_refused():
    """hand-design evaluate --thumb-step 1e12: an error naming the joint, its range and the step."""
    line = one_line_error(run_limited("evaluate", "--thumb-step", "1e12"))
    assert "joint step 1e+12 deg is larger than the range of thumb_q1 [-30, 90] deg (span 120 deg)" in line
    assert "--hold" in line  # the CLI's flag hint for hold=


def test_thumb_step_1_is_refused_at_once():
    """hand-design evaluate --thumb-step 1 ran for minutes; now it is refused by the work budget."""
    t0 = time.perf_counter()
    line = one_line_error(run_limited("evaluate", "--thumb-step", "1"))
    assert time.perf_counter() - t0 < 60
    assert "121 x 121 x 121 x 91 x 91 = 1.47e+10 configurations exceeds the limit of 4.29e+09" in line


# ---------------------------------------------------------------------- voxels


def test_voxel_1e_12_is_refused_naming_the_size_that_fits():
    """--voxel 1e-12 overflowed int32 strides; now a GridTooLargeError with the voxel size that would fit."""
    line = one_line_error(run_limited("evaluate", "--voxel", "1e-12"))
    match = re.search(r"voxel size 1e-12 is too fine .* reach ([\d.e+]+), .* at least ([\d.e+-]+)", line)
    assert match is not None, line
    assert float(match.group(1)) > 2**20
    fit = float(match.group(2))
    assert 1e-7 < fit < 1e-5


def test_suggested_voxel_size_fits_and_a_finer_one_does_not():
    """The suggested voxel size builds an accumulator; one percent finer does not fit the key fields."""
    lo, hi = np.array([-0.4, -0.3, -0.2]), np.array([0.5, 0.6, 0.7])
    with pytest.raises(GridTooLargeError, match=r"voxel size 1e-12 .* at least (\S+)") as e:
        VoxelAccumulator.for_bounds(lo, hi, 1e-12)
    fit = float(re.search(r"at least (\S+)$", str(e.value)).group(1))
    acc = VoxelAccumulator.for_bounds(lo, hi, fit)
    assert not acc.dense
    with pytest.raises(GridTooLargeError):
        VoxelAccumulator.for_bounds(lo, hi, fit * 0.99)
    with pytest.raises(GridTooLargeError, match="too fine"):
        VoxelAccumulator.for_bounds(lo, hi, 1e-320)


def test_voxel_1e_5_uses_sorted_keys_without_overflow():
    """--voxel 1e-5 overflowed int32 strides; its bounds fit the key fields, so the sparse keys are used."""
    hand = HandModel.from_parameters()
    m = evaluate_chain(hand, "index", Sampling.paper(voxel_size=1e-5, finger_step=math.radians(15)))
    grid = JointGrid.for_chain(hand.chain("index"), math.radians(15))
    kin = ChainKinematics(hand.model, hand.chain("index"), grid)
    points = np.concatenate(list(kin.iter_positions()))
    assert m.voxels == VoxelSet.from_points(points, 1e-5)
    assert 0 < m.voxels.count <= grid.size


def test_sparse_voxel_keys_over_the_budget_are_refused():
    """Keys of many positions at a fine voxel size: refused with the bytes and a voxel size for a dense bitmap."""
    lo, hi = np.zeros(3), np.ones(3)
    with pytest.raises(GridTooLargeError) as e:
        VoxelAccumulator.for_bounds(lo, hi, 1e-4, configurations=10**9, memory_budget=GIB)
    msg = str(e.value)
    assert "sorted keys" in msg and "29.8 GiB" in msg and "memory budget of 1 GiB" in msg
    fit = float(re.search(r"at least (\S+) \(a dense bitmap\)", msg).group(1))
    assert VoxelAccumulator.for_bounds(lo, hi, fit, configurations=10**9, memory_budget=GIB).dense
    with pytest.raises(GridTooLargeError, match="voxel bitmap"):
        VoxelAccumulator.for_bounds(lo, hi, 0.01, configurations=10**6, memory_budget=10**5)


def test_dense_bitmap_result_matches_the_keys():
    """The dense bitmap's keys, now made in blocks, are those of the points."""
    rng = np.random.default_rng(1)
    points = rng.uniform(-0.3, 0.4, size=(20000, 3))
    acc = VoxelAccumulator.for_bounds(points.min(axis=0), points.max(axis=0), 0.01)
    assert acc.dense and int(np.prod(acc.dims)) <= DENSE_LIMIT
    acc.add(points / 0.01 + acc.shift())
    assert acc.result() == VoxelSet.from_indices(voxel_indices(points, 0.01), 0.01)


def test_overlap_counts_check_their_bytes():
    """The membership rows of the overlap counts are sized first."""
    a = VoxelSet.from_indices(np.arange(3000).reshape(-1, 3), 0.1)
    with pytest.raises(GridTooLargeError, match="voxel sets"):
        overlap_counts([a] * 10, [a] * 10, memory_budget=10**4)
    assert overlap_counts([a], [a]).tolist() == [[1000]]


def test_study_voxel_1e_12_is_refused(tmp_path):
    """A study with voxel_size = 1e-12 is refused at its first design, one line, nothing allocated."""
    cfg = tmp_path / "fine.toml"
    cfg.write_text("[sampling]\nvoxel_size = 1e-12\n")
    res = run_limited("reproduce", "--config", str(cfg), "-o", str(tmp_path / "out"), "--executor", "serial", "--quiet")
    assert "voxel size 1e-12 is too fine" in one_line_error(res)


def test_study_thumb_step_1_is_refused(tmp_path):
    """thumb_step_deg = 1 ran for an hour; its first thumb design is refused by the work budget."""
    cfg = tmp_path / "fine.toml"
    cfg.write_text("[sampling]\nthumb_step_deg = 1\n")
    res = run_limited("reproduce", "--config", str(cfg), "-o", str(tmp_path / "out"), "--executor", "serial", "--quiet")
    assert "1.47e+10 configurations exceeds the limit of 4.29e+09" in one_line_error(res)


# ---------------------------------------------------------------------- design sets


@pytest.mark.parametrize("ordered", [True, False])
@pytest.mark.parametrize(("total", "minimum", "step"), [(0.51, 0.1, 0.01), (0.45, 0.1, 0.005), (0.3, 0.13, 0.01)])
@pytest.mark.parametrize("count", [2, 3, 4])
def test_design_count_is_the_enumeration_length(ordered, total, minimum, step, count):
    """The arithmetic count equals the number of designs enumerated."""
    rule = DesignRule(total=total, minimum=minimum, ordered=ordered, step=step)
    assert design_count(rule, count) == len(enumerate_designs(rule, count))


@pytest.mark.parametrize("step", [0.000001, 0.0001])
def test_study_length_step_is_refused_while_loading(tmp_path, step):
    """length_step = 1e-6 reached 5.9 GB while loading (1e-4: 1.8 GB); now one line, at once."""
    cfg = tmp_path / "fine.toml"
    cfg.write_text(f"[designs]\nlength_step = {step}\n")
    t0 = time.perf_counter()
    line = one_line_error(run_limited("reproduce", "--config", str(cfg), "--print-config", address_space=GIB))
    assert time.perf_counter() - t0 < 30
    assert f"config key 'designs': length step {step:g} gives " in line
    assert "thumb and" in line and "finger designs" in line and " pairs" in line
    assert "a length step of at least 1/" in line
    assert gib(line.split("would need", 1)[1])[0] > 100


def test_design_space_refusal_names_counts_bytes_and_the_step_that_fits():
    """The counts, the estimated bytes and the finest fitting step are exact; that step fits, a finer one does not."""
    thumb = DesignRule(total=0.51, minimum=0.1, ordered=False, step=0.001)
    finger = DesignRule(total=0.45, minimum=0.1, ordered=False, step=0.001)
    allowed = 4 * GIB
    nbytes = budget.design_set_bytes(22366, 11476)
    with pytest.raises(GridTooLargeError) as e:
        DesignSpace.from_rules(thumb, finger, memory_budget=allowed)
    msg = str(e.value)
    assert "length step 0.001 gives 22366 thumb and 11476 finger designs, 2.57e+08 pairs" in msg
    assert f"would need {budget.format_bytes(nbytes)}, over the memory budget of 4 GiB" in msg
    assert e.value.fix == ("length_step",)
    n = int(re.search(r"at least 1/(\d+)", msg).group(1))
    assert n % 100 == 0

    def at(n: int) -> tuple[DesignRule, DesignRule]:
        return DesignRule(0.51, 0.1, False, 1 / n), DesignRule(0.45, 0.1, False, 1 / n)

    space = DesignSpace.from_rules(*at(n), memory_budget=allowed)
    assert budget.design_set_bytes(len(space.thumb), len(space.finger)) <= allowed
    with pytest.raises(GridTooLargeError):
        DesignSpace.from_rules(*at(n + 100), memory_budget=allowed)


def test_enumerate_designs_checks_its_own_count():
    """enumerate_designs alone refuses a step whose designs it cannot hold, without enumerating."""
    rule = DesignRule(total=0.51, minimum=0.1, ordered=False, step=1e-6)
    with pytest.raises(GridTooLargeError, match=r"2\.21e\+10 designs: enumerating them would need"):
        enumerate_designs(rule)


# ---------------------------------------------------------------------- URDF cache integrity


def test_cached_urdf_carries_a_checksum_and_returns_the_generated_text(tmp_path):
    """The entry is the text and a checksum line; the text returned (and given to Pinocchio) is the generated one."""
    params = HandParameters()
    text = cached_urdf(params, tmp_path, visuals=False)
    assert text == generate_urdf(params, visuals=False)
    digest = urdf_arguments_digest(params, visuals=False)
    entry = (tmp_path / f"{digest}.urdf").read_text()
    assert entry.startswith(text)
    assert re.fullmatch(r"<!-- sha256:[0-9a-f]{64} -->\n", entry[len(text) :])
    assert find_cached_urdf(params, tmp_path, visuals=False) == text


def test_edited_urdf_entry_is_discarded_and_regenerated(tmp_path, caplog):
    """Editing one number of a cached URDF no longer changes results: the entry fails its checksum."""
    params = HandParameters()
    text = cached_urdf(params, tmp_path, visuals=False)
    path = tmp_path / f"{urdf_arguments_digest(params, visuals=False)}.urdf"
    edited = path.read_text().replace('xyz="0.17 0.0 0.0"', 'xyz="0.18 0.0 0.0"', 1)
    assert edited != path.read_text()
    path.write_text(edited)
    with caplog.at_level("WARNING", logger="hand_design.cache"):
        assert find_cached_urdf(params, tmp_path, visuals=False) is None
    assert any("corrupt" in r.message and "checksum mismatch" in r.message for r in caplog.records)
    assert not path.exists()
    assert cached_urdf(params, tmp_path, visuals=False) == text
    for broken in (text, path.read_text()[:-10], path.read_text() + " "):  # old format, truncated, appended
        path.write_text(broken)
        assert cached_urdf(params, tmp_path, visuals=False) == text
    renamed = tmp_path / "renamed"
    renamed.mkdir()
    other = HandParameters().with_lengths(thumb=(0.31, 0.1, 0.1))
    shutil.copy(path, renamed / f"{urdf_arguments_digest(other, visuals=False)}.urdf")
    assert find_cached_urdf(other, renamed, visuals=False) is None  # an entry under another name


def test_store_cached_urdf_writes_the_checked_format(tmp_path):
    """URDFs handed back by remote workers are stored in the same checked format."""
    params = HandParameters()
    text = generate_urdf(params, thumb=False, visuals=False)
    store_cached_urdf(params, tmp_path, text, thumb=False, visuals=False)
    assert find_cached_urdf(params, tmp_path, thumb=False, visuals=False) == text


def test_study_with_an_edited_urdf_entry_recomputes_it(tmp_path, caplog):
    """A study whose cached URDF was edited recomputes that design and writes the same tables as before."""
    from hand_design.study.cache import DesignCache
    from hand_design.study.config import StudyConfig
    from hand_design.study.outputs import write_outputs
    from hand_design.study.run import run_study

    config = StudyConfig.from_toml(REDUCED_TOML)
    first = run_study(config, cache=DesignCache(tmp_path / "cache"), executor="serial", quiet=True)
    write_outputs(first, tmp_path / "first")
    entry = sorted((tmp_path / "cache" / "urdf").glob("*.urdf"))[0]
    entry.write_text(re.sub(r'xyz="0\.(\d)', r'xyz="0.9\1', entry.read_text(), count=1))
    with caplog.at_level("WARNING", logger="hand_design.cache"):
        again = run_study(config, cache=DesignCache(tmp_path / "cache"), executor="serial", quiet=True)
    assert again.stats.computed == 1
    assert sum("URDF cache entry" in r.message and "corrupt" in r.message for r in caplog.records) == 1
    write_outputs(again, tmp_path / "again")
    assert output_bytes(tmp_path / "again", tables_only=True) == output_bytes(tmp_path / "first", tables_only=True)
