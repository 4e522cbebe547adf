"""The ``hand-design urdf`` command."""

from __future__ import annotations

import subprocess
import sys

import pinocchio as pin
import pytest

from hand_design.cli import main


def run_cli(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "hand_design", *args], capture_output=True, text=True, cwd=cwd, timeout=120
    )


def test_urdf_to_file_loads_in_pinocchio(tmp_path):
    """``hand-design urdf -o hand.urdf`` writes a URDF that Pinocchio loads."""
    out = tmp_path / "hand.urdf"
    res = run_cli("urdf", "-o", str(out))
    assert res.returncode == 0, res.stderr
    model = pin.buildModelFromUrdf(str(out))
    assert model.nq == 21
    assert model.existFrame("thumb_tip")


def test_urdf_to_stdout_uses_given_lengths(capsys):
    """Without -o the URDF goes to stdout, with the requested lengths."""
    assert main(["urdf", "--thumb", "0.31", "0.1", "0.1", "--finger", "0.25", "0.1", "0.1"]) == 0
    text = capsys.readouterr().out
    model = pin.buildModelFromXML(text)
    q3 = model.getJointId("thumb_q3")
    assert model.jointPlacements[q3].translation[0] == pytest.approx(0.31, abs=1e-15)


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--thumb", "0.2", "0.2", "0.2"], "sum to"),
        (["--thumb", "0.2", "0.2"], "expected exactly 3"),
        (["--finger", "0.15", "abc", "0.15"], "not a number"),
        (["--finger", "0.15", "nan", "0.15"], "not finite"),
        (["--finger", "0.5", "-0.05", "0.0"], "must be > 0"),
        (["--set", "design", "--finger", "0.1", "0.15", "0.2"], "not ordered"),
        (["--set", "normalisation", "--finger", "0.3", "0.09", "0.06"], "minimum"),
    ],
)
def test_bad_input_is_one_line_exit_2_and_no_file(tmp_path, args, needle):
    """Bad lengths: one line on stderr, exit 2, no traceback, no output file."""
    out = tmp_path / "hand.urdf"
    res = run_cli("urdf", *args, "-o", str(out))
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert needle in lines[0]
    assert "Traceback" not in res.stderr
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []


def test_unwritable_output_is_exit_2(tmp_path):
    """An output path in a missing directory is a one-line error."""
    res = run_cli("urdf", "-o", str(tmp_path / "missing" / "hand.urdf"))
    assert res.returncode == 2
    assert len(res.stderr.strip().splitlines()) == 1
    assert "cannot write" in res.stderr


@pytest.mark.parametrize("command", [[], ["urdf"]])
def test_help(command):
    """--help works on every command."""
    res = run_cli(*command, "--help")
    assert res.returncode == 0
    assert "usage: hand-design" in res.stdout


def test_evaluate_json_structure():
    """``evaluate --json`` has thumb, fingers.{index..little} and terms, consistent with each other."""
    import json

    res = run_cli("evaluate", "--thumb-step", "30", "--finger-step", "15", "--json")
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    keys = {"lengths", "manipulability", "volume", "sensitivity"}
    assert keys <= set(out["thumb"])
    assert set(out["fingers"]) == {"index", "middle", "ring", "little"}
    for f in out["fingers"].values():
        assert keys | {"overlap"} <= set(f)
    assert set(out["terms"]) == {"z1", "z2w", "z2o", "z2", "z3", "z2p"}
    t, i = out["thumb"], out["fingers"]["index"]
    assert out["terms"]["z1"] == pytest.approx(0.5 * t["manipulability"] + 0.5 * i["manipulability"])
    assert out["terms"]["z2o"] == pytest.approx(sum(f["overlap"] for f in out["fingers"].values()) / 4)
    # orientation: a reachability index per chain, an opposable part of each overlap, and z2p their mean
    assert out["orientation_bins"] == 64 and out["opposition_deg"] == 30
    for c in (t, *out["fingers"].values()):
        assert 0 < c["reachability_index"] <= 1
    for f in out["fingers"].values():
        assert 0 <= f["opposable_overlap"] <= f["overlap"]
    assert i["opposable_overlap"] > 0
    assert out["terms"]["z2p"] == pytest.approx(sum(f["opposable_overlap"] for f in out["fingers"].values()) / 4)
    assert t["lengths"] == [0.17, 0.17, 0.17]
    assert t["sensitivity"] == pytest.approx(0.17)


def test_evaluate_orientation_flags():
    """--bins 0: no orientation metrics (JSON nulls, z2p too); --opposition 180: every overlap voxel is opposable."""
    import json

    base = ("evaluate", "--thumb-step", "30", "--finger-step", "15", "--json")
    none = json.loads(run_cli(*base, "--bins", "0").stdout)
    assert none["orientation_bins"] == 0 and none["thumb"]["reachability_index"] is None
    assert all(f["opposable_overlap"] is None for f in none["fingers"].values())
    assert none["terms"]["z2p"] is None
    full = json.loads(run_cli(*base, "--opposition", "180", "--bins", "16").stdout)
    assert all(f["opposable_overlap"] == f["overlap"] for f in full["fingers"].values())
    text = run_cli("evaluate", "--thumb-step", "30", "--finger-step", "15").stdout
    assert "reach idx" in text.splitlines()[1] and "opposable" in text.splitlines()[1]


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--voxel", "0"], "voxel size"),
        (["--voxel", "-0.05"], "voxel size"),
        (["--voxel", "nan"], "voxel size"),
        (["--thumb-step", "7"], "does not divide"),
        (["--finger-step", "0"], "joint step (--finger-step, degrees) 0.0"),
        (["--finger-step", "abc"], "not a number"),
        (["--engine", "gpu"], "engine 'gpu'"),
        (["--thumb-step", "0.000001"], "exceeds the limit"),
        (["--bins", "1"], "--bins 1"),
        (["--bins", "many"], "--bins 'many'"),
        (["--bins", "5000"], "--bins 5000"),
        (["--opposition", "-1"], "--opposition"),
        (["--opposition", "nan"], "--opposition"),
    ],
)
def test_evaluate_bad_input(args, needle):
    """Bad steps, voxel sizes, engines and oversized grids: one line, exit 2."""
    res = run_cli("evaluate", *args)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], res.stderr


def test_usage_errors_are_one_line(capsys):
    """argparse errors (bad choice, missing value, no command) are one line and exit 2, like every other error."""
    from hand_design.cli import main

    for argv in (["evaluate", "--set", "bogus"], ["evaluate", "--thumb-step"], [], ["no-such-command"]):
        with pytest.raises(SystemExit) as info:
            main(argv)
        assert info.value.code == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "error:" in err[0] and "--help" in err[0], (argv, err)


def test_length_sum_overflow_is_an_invalid_length_error():
    """Three finite lengths whose sum overflows (1e308 x 3) are refused like any wrong sum."""
    from hand_design.exceptions import InvalidLengthError
    from hand_design.hand_parameters import HandParameters

    with pytest.raises(InvalidLengthError, match="sum to inf"):
        HandParameters(finger=(1e308, 1e308, 1e308))


def test_huge_voxel_is_a_one_line_error(capsys):
    """--voxel 1e308 (found by the fuzz suite): its cube overflowed; now a GridError, one line, exit 2."""
    from hand_design.cli import main

    assert main(["evaluate", "--voxel", "1e308", "--thumb-step", "30", "--finger-step", "30"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "voxel size" in err[0] and "1e+06" in err[0]


def test_subnormal_length_step_is_a_config_error(tmp_path):
    """length_step = 1e-320 (found by the fuzz suite): 1/step overflowed; now a ConfigError naming the key."""
    from hand_design.exceptions import ConfigError
    from hand_design.study.config import StudyConfig

    path = tmp_path / "s.toml"
    path.write_text("[designs]\nlength_step = 1e-320\n")
    with pytest.raises(ConfigError, match=r"length step 1e-320 must be a finite number in \[1e-09, 1\]"):
        StudyConfig.from_file(path)


def test_log_lines_go_to_the_stderr_of_each_call():
    """A second command in one process logs to its own stderr, not to the (closed) stream of an earlier call."""
    import io
    import logging
    import sys

    from hand_design.cli.common import setup_logging

    old = sys.stderr
    try:
        first = io.StringIO()
        sys.stderr = first
        setup_logging(False)
        logging.getLogger("hand_design").info("one")
        first.close()
        second = io.StringIO()
        sys.stderr = second
        setup_logging(False)
        logging.getLogger("hand_design").info("two")
    finally:
        sys.stderr = old
    assert second.getvalue() == "hand-design: two\n"


def test_a_warning_is_stated_once_per_kind_and_subject_also_from_workers(capsys):
    """A sweep repeats a chain's warning for every design: the CLI writes it once per chain (issue 22's noise)."""
    import logging

    from hand_design.cli.common import setup_logging

    setup_logging(True)
    log = logging.getLogger("hand_design.chain_builder")
    for value in (0.1, 0.2, 0.3):
        log.warning("chain %r: ambiguous (mean cos %.2f)", "f1", value)
    log.warning("chain %r: ambiguous (mean cos %.2f)", "f2", 0.4)
    log.warning("another kind of warning about %s", "f1")
    worker = log.makeRecord(log.name, logging.WARNING, "x", 1, "chain 'f2': ambiguous (mean cos 0.50)", None, None)
    worker.subject = ("chain %r: ambiguous (mean cos %.2f)", "f2")  # as a worker sends it (executors._pool_worker)
    log.handle(worker)
    log.info("progress is not a warning")  # quiet: not written
    assert capsys.readouterr().err.splitlines() == [
        "hand-design: chain 'f1': ambiguous (mean cos 0.10)",
        "hand-design: chain 'f2': ambiguous (mean cos 0.40)",
        "hand-design: another kind of warning about f1",
    ]
    setup_logging(True)  # the next command states its warnings anew
    log.warning("chain %r: ambiguous (mean cos %.2f)", "f1", 0.6)
    assert capsys.readouterr().err == "hand-design: chain 'f1': ambiguous (mean cos 0.60)\n"
