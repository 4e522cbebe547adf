"""Issue 22, numbers and sizes of searches: every numeric input in a named range, every search sized before it runs.

Each test reproduces a red-team case that gave a traceback, a hang, a blow-up or a wrong number with exit 0; the
CLI runs are in-process (``hand_design.cli.main``), and a hang is turned into a failure by an alarm.
"""

from __future__ import annotations

import contextlib
import json
import math
import signal
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from hand_design.chain_builder import check_normal
from hand_design.cli import WARNINGS_LOGGER, main
from hand_design.exceptions import ConfigError, GridTooLargeError, InvalidParameterError
from hand_design.hand_metrics import voxel_edge
from hand_design.hand_parameters import HandParameters
from hand_design.params import json_text
from hand_design.sampling import Sampling
from hand_design.study.optimise_config import ObjectiveSettings, OptimiseConfig, OptimiserSettings
from hand_design.study.space import ParameterSpace
from hand_design.study.variables import Constraint, Group, Variable

FIXTURES = Path(__file__).parent / "fixtures"
FAST = ["--quiet", "--no-paper", "--executor", "serial"]
COARSE = '[sampling]\nthumb_step_deg = 30\nfinger_step_deg = 30\n[objective]\ncase = "1"\nfinger_terms = "index"\n'
SPACE = """
[[variable]]
name = "thumb_metacarpal"
lower = 0.17
upper = 0.21
step = 0.01

[[variable]]
name = "thumb_distal"
lower = 0.10
upper = 0.14
step = 0.01
"""
#: One continuous variable that a one-parameter sum fixes: the space has a single design.
FIXED = """
[space]
paper_rules = false
[[variable]]
name = "thumb_metacarpal"
lower = 0.1
upper = 0.3
continuous = true
[[constraint]]
kind = "sum"
parameters = ["thumb_metacarpal"]
value = 0.2
"""


@contextlib.contextmanager
def within(seconds: int) -> Iterator[None]:
    """Fail (instead of hanging) when the block takes longer than ``seconds``."""

    def fail(*_: object) -> None:
        raise AssertionError(f"did not finish within {seconds} s")

    old = signal.signal(signal.SIGALRM, fail)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    """``main(argv)``'s status and stderr; the contract: 0, or 2 and one line, never a traceback."""
    status = main(argv)
    err = capsys.readouterr().err
    assert "Traceback" not in err and "Warning" not in err, err
    if status != 0:
        assert status == 2 and len(err.strip().splitlines()) == 1, err
    return status, err


def optimise_toml(tmp_path: Path, optimiser: str, body: str = SPACE, extra: str = "") -> Path:
    path = tmp_path / "space.toml"
    path.write_text(f"[optimiser]\n{optimiser}\n{extra}{COARSE}{body}")
    return path


# ------------------------------------------------------------------ numbers of the search
@pytest.mark.parametrize(
    ("settings", "key"),
    [
        ({"seed": 2**32}, "optimiser.seed"),
        ({"seed": -1}, "optimiser.seed"),
        ({"population": 10**8}, "optimiser.population"),
        ({"restarts": 10**9}, "optimiser.restarts"),
        ({"budget": 10**18}, "optimiser.budget"),
    ],
)
def test_optimiser_numbers_out_of_range_name_key_and_range(settings, key):
    with pytest.raises(ConfigError, match=rf"{key}.*must be a whole number in \["):
        OptimiserSettings(**settings)


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ("[normalisation]\nmethod = 'sample'\nsamples = 100000000\n", r"normalisation.samples.*\[2, 100,000\]"),
        ("[normalisation]\nmethod = 'sample'\nseed = 4294967296\n", r"normalisation.seed"),
    ],
)
def test_normalisation_numbers_out_of_range(tmp_path, table, message):
    path = optimise_toml(tmp_path, 'method = "cmaes"', extra=table)
    with within(20), pytest.raises(ConfigError, match=message):
        OptimiseConfig.from_file(path)


def test_cmaes_restarts_whose_population_doubles_past_the_limit_are_refused(tmp_path):
    """The last restart's population is popsize 2^restarts: 6 x 2^15 = 196,608 > 100,000; 6 x 2^14 fits."""
    with pytest.raises(ConfigError, match=r"optimiser.restarts.*196,608.*at most 14 restarts"):
        OptimiseConfig.from_file(optimise_toml(tmp_path, 'method = "cmaes"\nrestarts = 15'))
    OptimiseConfig.from_file(optimise_toml(tmp_path, 'method = "cmaes"\nrestarts = 14'))


def test_cmaes_seed_below_2_32_runs(tmp_path, capsys):
    """The largest seed runs (CMA-ES's per-restart seeds stay in NumPy's 32 bits: a ValueError before)."""
    cfg = optimise_toml(tmp_path, 'method = "cmaes"\nbudget = 2\nseed = 4294967295')
    assert run(["optimise", "--config", str(cfg), "-o", str(tmp_path / "out"), *FAST], capsys)[0] == 0
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["seed"] == 2**32 - 1


def test_cmaes_many_restarts_on_a_finite_space_stop_when_it_is_exhausted(tmp_path, capsys):
    """14 restarts on a 5-point space: the search ends once every grid point was proposed, not after 14 runs."""
    cfg = optimise_toml(tmp_path, 'method = "cmaes"\nbudget = 400\nrestarts = 14')
    with within(60):
        assert run(["optimise", "--config", str(cfg), "-o", str(tmp_path / "out"), *FAST], capsys)[0] == 0
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["evaluations"] == 2  # metacarpal 0.20 and 0.21 leave a distal of 0.11 and 0.10 (sum 0.51)
    assert summary["runs"] < 15


@pytest.mark.parametrize("method", ["nsga2", "cmaes", "exhaustive"])
def test_a_space_without_free_variable_is_its_single_design(tmp_path, capsys, method):
    """NSGA-II gave a TypeError, CMA-ES and the sample hung: the space's one design (metacarpal 0.2) is evaluated."""
    body = FIXED if method != "exhaustive" else FIXED.replace("continuous = true", "step = 0.01")
    cfg = optimise_toml(tmp_path, f'method = "{method}"', body)
    with within(60):
        assert run(["optimise", "--config", str(cfg), "-o", str(tmp_path / "out"), *FAST], capsys)[0] == 0
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["best"]["values"] == {"thumb_metacarpal": 0.2}
    assert summary["free_variables"] == []


def test_sampling_a_space_without_free_variable_returns_its_design_or_a_named_error():
    base = HandParameters()
    var = (Variable("thumb_metacarpal", 0.1, 0.3),)
    space = ParameterSpace(base=base, variables=var, constraints=(Constraint("sum", ("thumb_metacarpal",), 0.2),),
                           paper_rules=False)  # fmt: skip
    with within(10):
        assert space.sample(5, 0) == [{"thumb_metacarpal": 0.2}]
    outside = ParameterSpace(base=base, variables=var, constraints=(Constraint("sum", ("thumb_metacarpal",), 0.35),),
                             paper_rules=False)  # fmt: skip
    with within(10), pytest.raises(ConfigError, match="no design satisfies the constraints"):
        outside.sample(5, 0)


def test_an_exhaustive_block_is_sized_before_it_is_enumerated():
    """2,101 x 2,101 = 4.4e6 linked grid points (over 1e6): refused at once (enumerated for minutes before)."""
    step = 0.0001
    variables = tuple(Variable(f"thumb_{p}", 0.1, 0.31, step) for p in ("metacarpal", "proximal", "distal"))
    space = ParameterSpace(base=HandParameters(), variables=variables)
    with within(5), pytest.raises(GridTooLargeError, match=r"span 4,414,201 grid points \(at most 1,000,000"):
        space.enumerate()


# ------------------------------------------------------------------ the paper's rules through a group
def test_a_group_tying_a_finger_to_the_thumb_keeps_the_fingers_sum_rule():
    """index_proximal tied to thumb_metacarpal: the index keeps its sum (0.45), order and minimum (was skipped)."""
    base = HandParameters()
    variables = (Variable("thumb_metacarpal", 0.1, 0.31, 0.01), Variable("thumb_proximal", 0.1, 0.31, 0.01))
    space = ParameterSpace(base=base, variables=variables, groups=(Group(("thumb_metacarpal", "index_proximal")),))
    index_total = math.fsum(base.lengths_of("index"))
    sums = {(c.kind, c.parameters): c.value for c in space.all_constraints}
    assert sums[("sum", ("index_proximal", "index_middle", "index_distal"))] == pytest.approx(index_total)
    designs = space.enumerate()
    assert designs
    for d in designs:
        hand = space.params(d)
        assert math.fsum(hand.lengths_of("index")) == pytest.approx(index_total, abs=1e-9)
        assert math.fsum(hand.lengths_of("thumb")) == pytest.approx(math.fsum(base.lengths_of("thumb")), abs=1e-9)
        assert list(hand.lengths_of("index")) == sorted(hand.lengths_of("index"), reverse=True)


# ------------------------------------------------------------------ lengths, multipliers, normals, weights
@pytest.mark.parametrize("length", ["5e-324", "1e-300", "1e300", "nan", "1e-10"])
def test_characteristic_lengths_out_of_range_are_one_line(capsys, length):
    argv = ["evaluate-model", str(FIXTURES / "opposed_fingers.urdf"), "--tip", "a_tip", "--tip", "b_tip"]
    status, err = run([*argv, "--step", "30", "--length", length, "--json"], capsys)
    assert status == 2 and f"characteristic length {float(length)!r}" in err and "[1e-09, 1e+09]" in err
    with pytest.raises(InvalidParameterError, match="characteristic length"):
        Sampling(length=float(length))


def test_compare_length_out_of_range_is_one_line(tmp_path, capsys):
    toml = tmp_path / "hands.toml"
    toml.write_text(
        f'[[hand]]\nname = "h"\nmodel = "{FIXTURES / "three_finger.urdf"}"\nthumb = "f1_tip"\ntips = ["f3_tip"]\n'
        "step_deg = 30\nvoxel = 0.01\nranges = { f2_j1 = [-90, 90] }\nlength = 5e-324\n"
    )
    status, err = run(["compare", str(toml), "-o", str(tmp_path / "out")], capsys)
    assert status == 2 and "5e-324" in err
    assert not (tmp_path / "out" / "hands.csv").exists()


def _urdf(tmp_path: Path, origin: str = "0.03 0 0", mimic: str = "") -> Path:
    path = tmp_path / "r.urdf"
    limit = '<limit lower="0" upper="1" effort="1" velocity="1"/>'
    path.write_text(
        '<robot name="r"><link name="base"/><link name="l0"/><link name="l1"/><link name="t"/>'
        f'<joint name="j0" type="revolute"><parent link="base"/><child link="l0"/><axis xyz="0 0 1"/>{limit}</joint>'
        '<joint name="j1" type="revolute"><parent link="l0"/><child link="l1"/><origin xyz="0.05 0 0"/>'
        f'<axis xyz="0 0 1"/>{limit}{mimic}</joint>'
        f'<joint name="j2" type="fixed"><parent link="l1"/><child link="t"/><origin xyz="{origin}"/></joint></robot>'
    )
    return path


@pytest.mark.parametrize(("multiplier", "ok"), [("1e300", False), ("-3", False), ("1", True), ("1.5", True)])
def test_a_mimic_follower_far_past_its_limits_is_a_named_error(tmp_path, capsys, multiplier, ok):
    """j1 = m j0 on j0's [0, 1] against j1's limits [0, 1] and a slack of one span: [-1, 2] is allowed."""
    path = _urdf(tmp_path, mimic=f'<mimic joint="j0" multiplier="{multiplier}"/>')
    status, err = run(["evaluate-model", str(path), "--tip", "t", "--step", "30"], capsys)
    assert status == (0 if ok else 2), err
    if not ok:
        assert "mimic joint 'j1'" in err and "outside its own limits [0, 1]" in err


@pytest.mark.parametrize(("given", "unit"), [((1e155, 1e155, 0.0), (2**-0.5, 2**-0.5, 0.0)),
                                             ((1.7e308, 0.0, -1.7e308), (2**-0.5, 0.0, -(2**-0.5))),
                                             ((0.0, 3e-7, 4e-7), (0.0, 0.6, 0.8))])  # fmt: skip
def test_pad_normals_are_normalised_without_overflow(given, unit):
    np.testing.assert_allclose(check_normal(given, "t"), unit, rtol=1e-15, atol=1e-15)


def test_huge_weights_are_refused_before_the_objective_overflows(tmp_path, capsys):
    with pytest.raises(ConfigError, match=r"objective.weights.*\[0, 1e\+09\]"):
        ObjectiveSettings(weights=(1.7e308, 1.7e308, 0.0))
    cfg = optimise_toml(tmp_path, 'method = "exhaustive"', extra="")
    cfg.write_text(cfg.read_text().replace('case = "1"', "weights = [1.7e308, 1.7e308, 0]"))
    status, err = run(["optimise", "--config", str(cfg), "-o", str(tmp_path / "out"), *FAST], capsys)
    assert status == 2 and "1.7e+308" in err
    assert not (tmp_path / "out" / "summary.json").exists()


# ------------------------------------------------------------------ JSON, sizes of geometry, stderr
def _strict(text: str) -> object:
    def refuse(constant: str) -> None:
        raise AssertionError(f"non-standard JSON constant {constant}")

    return json.loads(text, parse_constant=refuse)


def test_json_text_writes_nan_as_null_and_refuses_infinities():
    assert _strict(json_text({"a": [1.0, math.nan, {"b": np.float64(2.5)}]})) == {"a": [1.0, None, {"b": 2.5}]}
    with pytest.raises(InvalidParameterError, match=r"best.objective is inf"):
        json_text({"best": {"objective": math.inf}})
    with pytest.raises(InvalidParameterError, match=r"x\[1\] is -inf"):
        json_text({"x": (0.0, -math.inf)})


def test_evaluate_model_json_is_strict_json(capsys):
    argv = ["evaluate-model", str(FIXTURES / "opposed_fingers.urdf"), "--tip", "a_tip", "--tip", "b_tip"]
    assert main([*argv, "--step", "30", "--json"]) == 0
    _strict(capsys.readouterr().out)


@pytest.mark.parametrize("origin", ["1e300 0 0", "1e200 1e200 0"])
def test_huge_geometry_names_the_reach_and_prints_no_warning(tmp_path, capsys, origin):
    """NumPy's overflow RuntimeWarning came first, and the reach was called zero."""
    status, err = run(["evaluate-model", str(_urdf(tmp_path, origin)), "--tip", "t", "--step", "30"], capsys)
    assert status == 2 and "largest fingertip reach" in err and "(over 1e+09)" in err and "(zero)" not in err
    status, err = run(["evaluate-model", str(_urdf(tmp_path, origin)), "--tip", "t", "--voxel", "0.01"], capsys)
    assert status == 2 and "not finite" in err and "at least inf" not in err


def test_a_non_finite_reach_is_named_so():
    with pytest.raises(InvalidParameterError, match=r"reach nan \(non-finite\)"):
        voxel_edge({"a": 0.1, "b": math.nan}, Sampling())
    with pytest.raises(InvalidParameterError, match=r"reach 0.0 \(zero\)"):
        voxel_edge({"a": 0.0}, Sampling())


def test_warnings_of_a_command_go_to_the_debug_log_not_stderr(monkeypatch, capsys):
    import logging
    import warnings

    from hand_design.cli import design

    records: list[logging.LogRecord] = []
    handler = logging.Handler(logging.DEBUG)
    handler.emit = records.append  # type: ignore[method-assign]
    logger = logging.getLogger(WARNINGS_LOGGER)
    logger.addHandler(handler)
    old_level = logger.level
    logger.setLevel(logging.DEBUG)

    def noisy(args: object) -> int:
        warnings.warn("overflow encountered in dot", RuntimeWarning, stacklevel=1)
        np.ones(2) / np.zeros(2)  # numpy's own RuntimeWarning
        raise InvalidParameterError("the real problem")

    monkeypatch.setattr(design, "_cmd_urdf", noisy)
    try:
        status, err = run(["urdf"], capsys)
    finally:
        logger.removeHandler(handler)
        logger.setLevel(old_level)
    assert status == 2 and err.strip() == "hand-design: error: the real problem"
    text = " ".join(r.getMessage() for r in records)
    assert "overflow encountered in dot" in text and "divide by zero" in text


def test_a_3000_joint_chain_with_fit_step_is_one_line(tmp_path, capsys):
    """2^3000 configurations: the message formats counts no float holds (an OverflowError before)."""
    limit = '<limit lower="0" upper="0.1" effort="1" velocity="1"/>'
    joints = "".join(
        f'<joint name="j{i}" type="revolute"><parent link="{"base" if i == 0 else f"l{i - 1}"}"/><child link="l{i}"/>'
        f'<origin xyz="0.01 0 0"/><axis xyz="0 0 1"/>{limit}</joint>'
        for i in range(3000)
    )
    links = '<link name="base"/>' + "".join(f'<link name="l{i}"/>' for i in range(3000))
    path = tmp_path / "long.urdf"
    path.write_text(f'<robot name="r">{links}{joints}</robot>')
    status, err = run(["evaluate-model", str(path), "--tip", "l2999", "--step", "30", "--fit-step"], capsys)
    # Pinocchio's data for 3000 joints is refused first (before createData); the grid's message formats the count
    assert status == 2 and "would need 1.57 TiB" in err and len(err.strip().splitlines()) == 1, err
    from hand_design.exceptions import GridTooLargeError
    from hand_design.grid import check_grid_size

    with pytest.raises(GridTooLargeError, match=r"joint grid of 3000 joints = 1e\+903 configurations"):
        check_grid_size([2] * 3000)


@pytest.mark.parametrize(
    ("optimiser", "body", "message"),
    [
        (
            'method = "exhaustive"',
            "".join(
                f'[[variable]]\nname = "thumb_{p}"\nlower = 0.1\nupper = 0.31\nstep = 0.0001\n'
                for p in ("metacarpal", "proximal", "distal")
            ),
            "4,414,201 grid points",
        ),
        ('method = "nsga2"', FIXED.replace("value = 0.2", "value = 0.35"), "no design satisfies"),
    ],
)
def test_a_search_that_cannot_run_is_refused_before_the_output_folder_is_made(tmp_path, capsys, optimiser, body,
                                                                              message):  # fmt: skip
    """The block size and the single design are checked before ``out/`` and its lock exist (they were left before)."""
    cfg = optimise_toml(tmp_path, optimiser, body)
    with within(30):
        status, err = run(["optimise", "--config", str(cfg), "-o", str(tmp_path / "out"), *FAST], capsys)
    assert status == 2 and message in err
    assert not (tmp_path / "out").exists()
