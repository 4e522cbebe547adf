"""Hostile configuration files and command-line values: one-line errors, exit 2, nothing written.

Each case here was a traceback, a file written outside the output folder, or
work done before a bad input was noticed.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from hand_design.cli import main
from hand_design.exceptions import ConfigError, HandDesignError, InvalidParameterError
from hand_design.study.config import StudyConfig
from hand_design.study.weight_cases import MAX_CASES, WeightCase, check_case_name

ROOT = Path(__file__).resolve().parents[1]


def run_cli(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run(
        [sys.executable, "-m", "hand_design", *args], capture_output=True, text=True, cwd=cwd, timeout=300, env=env
    )


def assert_one_line_error(res: subprocess.CompletedProcess[str], needle: str) -> str:
    """Exit 2, exactly one line on stderr containing ``needle``, no traceback."""
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert "Traceback" not in res.stderr
    assert lines[0].startswith("hand-design: error: ")
    assert needle in lines[0], lines[0]
    return lines[0]


def files_under(path: Path) -> set[str]:
    return {str(p.relative_to(path)) for p in path.rglob("*")}


# ---------------------------------------------------------------------- config files

DEEP = 100_000


@pytest.mark.parametrize(
    ("name", "data", "needle"),
    [
        ("latin1.toml", "[sampling]\n# café\nvoxel_size = 0.05\n".encode("latin-1"), "is not UTF-8 text"),
        ("binary.toml", bytes(range(256)) * 4, "is not UTF-8 text"),
        ("nul.toml", b"[sampling]\x00\x00\x00\n", "not valid TOML"),
        ("arrays.toml", b"a = " + b"[" * DEEP + b"]" * DEEP + b"\n", "nested too deeply"),
        ("tables.toml", b"a = " + b"{b = " * DEEP + b"}" * DEEP + b"\n", "nested too deeply"),
        ("huge.toml", b"# " + b"x" * (2**20) + b"\n", "larger than 1024 KiB"),
    ],
)
def test_unreadable_config_file_is_one_line_naming_the_file(tmp_path, name, data, needle):
    """Not UTF-8, binary, nested 100,000 deep or too large: one line naming the file, no output folder."""
    (tmp_path / name).write_bytes(data)
    res = run_cli("reproduce", "--config", name, "-o", "out", cwd=tmp_path)
    line = assert_one_line_error(res, needle)
    assert name in line
    assert files_under(tmp_path) == {name}


def test_config_file_errors_in_the_library(tmp_path):
    """The library raises ConfigError (key None, file named) for the same files; a UTF-8 BOM is accepted."""
    bad = tmp_path / "bad.toml"
    bad.write_bytes(b"\xff\xfe[sampling]\n")
    with pytest.raises(ConfigError, match=r"bad\.toml.*not UTF-8 text \(byte 0xff at offset 0\)") as info:
        StudyConfig.from_file(bad)
    assert info.value.key is None
    with pytest.raises(ConfigError, match="nested too deeply") as info:
        StudyConfig.from_toml("a = " + "[" * DEEP + "]" * DEEP)
    assert info.value.key is None
    bom = tmp_path / "bom.toml"
    bom.write_bytes(b"\xef\xbb\xbf[sampling]\nvoxel_size = 0.025\n")
    assert StudyConfig.from_file(bom).metrics.voxel_size == 0.025


def test_long_values_are_cut_short_in_messages():
    """A megabyte-long wrong value is shown in at most 80 characters."""
    with pytest.raises(ConfigError) as info:
        StudyConfig.from_toml("[sampling]\nvoxel_size = [" + ", ".join(["1"] * 100_000) + "]\n")
    assert info.value.key == "sampling.voxel_size"
    assert len(str(info.value)) < 200
    assert "..." in str(info.value)


# ---------------------------------------------------------------------- case names and counts

BAD_NAMES = ["", ".", "..", "a/b", "x/../../../../tmp/fx/EVIL", "a..b", "../x", "a b", "é", "01", "x" * 65, "a\\b"]


@pytest.mark.parametrize("name", BAD_NAMES)
def test_bad_case_names_are_refused_when_the_config_loads(name):
    """Case names become file names: only [A-Za-z0-9_.-], not '.', no '..', no leading zero, <= 64 characters."""
    with pytest.raises(ConfigError) as info:
        StudyConfig.from_toml(f"[cases]\n{json.dumps(name)} = [1, 0, 0]\n")
    assert info.value.key == f"cases.{name}"
    assert "A-Z a-z 0-9 _ . -" in str(info.value)
    with pytest.raises(InvalidParameterError):
        WeightCase(name, 1.0, 0.0, 0.0)


@pytest.mark.parametrize("name", ["1", "10", "0", "high_z1", "a-b.c", "x" * 64, ".hidden"])
def test_good_case_names_are_accepted(name):
    assert check_case_name(name) == name
    assert StudyConfig.from_toml(f"[cases]\n{json.dumps(name)} = [1, 0, 0]\n").cases[0].name == name


def test_case_name_that_climbs_out_writes_nothing_anywhere(tmp_path):
    """The hostile-user case: 'x/../../../../tmp/fx/EVIL' wrote a URDF outside the output folder with exit 0."""
    escape = tmp_path / "fx"
    name = f"x/../../{escape.name}/EVIL"
    (tmp_path / "work").mkdir()
    (tmp_path / "work" / "evil.toml").write_text(f'[cases]\n"{name}" = [1, 0, 0]\n"1" = [0, 1, 0]\n')
    res = run_cli("reproduce", "--config", "evil.toml", "-o", "out", cwd=tmp_path / "work")
    assert_one_line_error(res, f"config key 'cases.{name}'")
    assert files_under(tmp_path) == {"work", "work/evil.toml"}


def test_too_many_cases_in_the_config(tmp_path):
    """More than MAX_CASES cases is a ConfigError on 'cases', before any is built; the CLI writes nothing."""
    text = "[cases]\n" + "".join(f"c{i} = [1, 0, 0]\n" for i in range(MAX_CASES + 1))
    with pytest.raises(ConfigError, match=f"{MAX_CASES + 1} weight cases; at most {MAX_CASES}") as info:
        StudyConfig.from_toml(text)
    assert info.value.key == "cases"
    assert len(StudyConfig.from_toml(text.rsplit("c", 1)[0]).cases) == MAX_CASES
    (tmp_path / "many.toml").write_text(text)
    res = run_cli("reproduce", "--config", "many.toml", "-o", "out", cwd=tmp_path)
    assert_one_line_error(res, "at most 1000")
    assert files_under(tmp_path) == {"many.toml"}


def test_too_many_weights_flags(tmp_path, capsys):
    """More --weights cases than the bound are refused before the output folder is made."""
    argv = ["reproduce", "-o", str(tmp_path / "out")]
    for _ in range(MAX_CASES):
        argv += ["--weights", "1", "0", "0"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--weights" in err[0] and "1000 weight cases" in err[0], err
    assert not (tmp_path / "out").exists()
    # 993 more cases than the paper's 7 are still fine
    argv = ["reproduce", "--print-config"] + ["--weights", "1", "0", "0"] * (MAX_CASES - 7)
    assert main(argv) == 0
    assert len(StudyConfig.from_toml(capsys.readouterr().out).cases) == MAX_CASES


def test_200000_weight_cases_in_the_library():
    """The hostile-user count: 200,000 added cases are a ConfigError on 'cases'."""
    with pytest.raises(ConfigError, match="200007 weight cases; at most 1000") as info:
        StudyConfig().with_weights(*[(1.0, 0.0, 0.0)] * 200_000)
    assert info.value.key == "cases"


# ---------------------------------------------------------------------- [resolution] and [sampling] keys


@pytest.mark.parametrize(
    ("text", "key", "needle"),
    [
        ("thumb = [0.5, -0.1, 0.1]", "resolution.thumb", "must be > 0"),
        ("thumb = [0.2, 0.2, 0.2]", "resolution.thumb", "must sum to 0.51"),
        ("finger = [0.2, 0.2, 0.2]", "resolution.finger", "must sum to 0.45"),
        ("finger = [0.1, 0.1]", "resolution.finger", "expected a list of 3 numbers"),
        ("joint_steps_deg = [7]", "resolution.joint_steps_deg", "does not divide"),
        ("joint_steps_deg = [0.001]", "resolution.joint_steps_deg", "exceeds the limit"),
        ("joint_steps_deg = [10, 10]", "resolution.joint_steps_deg", "repeated"),
        ("joint_steps_deg = [10, -5]", "resolution.joint_steps_deg", "must be > 0"),
        ("voxel_sizes = [0.05, 0.05]", "resolution.voxel_sizes", "repeated"),
        ("voxel_sizes = []", "resolution.voxel_sizes", "non-empty list"),
        ("tolerance = -0.1", "resolution.tolerance", "must be >= 0"),
        ("tolerance = nan", "resolution.tolerance", "must be finite"),
    ],
)
def test_every_resolution_key_is_checked_when_the_config_loads(tmp_path, text, key, needle):
    """[resolution] keys are checked by the loader, not when the resolution study runs."""
    with pytest.raises(ConfigError) as info:
        StudyConfig.from_toml(f"[resolution]\n{text}\n")
    assert info.value.key == key
    assert needle in str(info.value)
    (tmp_path / "r.toml").write_text(f"[resolution]\n{text}\n")
    res = run_cli("resolution", "--config", "r.toml", "-o", "out", cwd=tmp_path)
    assert_one_line_error(res, f"config key {key!r}")
    assert files_under(tmp_path) == {"r.toml"}


def test_a_sampling_step_whose_grid_is_too_large_is_refused_when_the_config_loads():
    """A step that divides the ranges but gives an astronomically large grid is a ConfigError at load."""
    with pytest.raises(ConfigError, match="exceeds the limit") as info:
        StudyConfig.from_toml("[sampling]\nthumb_step_deg = 0.001\n")
    assert info.value.key == "sampling.thumb_step_deg"


def test_parquet_without_pyarrow_writes_nothing(tmp_path, monkeypatch, capsys):
    """The table format is checked before the output folder is created."""
    from hand_design.study.outputs import tables

    def missing() -> None:
        raise InvalidParameterError("table format 'parquet' needs pyarrow, which is not installed")

    monkeypatch.setattr(tables, "_pyarrow", missing)
    assert main(["reproduce", "-o", str(tmp_path / "out"), "--table-format", "parquet"]) == 2
    assert "needs pyarrow" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


# ---------------------------------------------------------------------- show


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--thumb-step", "abc"], "--thumb-step 'abc' is not a number"),
        (["--finger-step", "abc"], "--finger-step 'abc' is not a number"),
        (["--voxel", "abc"], "--voxel 'abc' is not a number"),
        (["--thumb-step", "0"], "(--thumb-step, degrees) 0.0 must be a finite number > 0"),
        (["--finger-step", "inf"], "(--finger-step, degrees) inf must be a finite number > 0"),
        (["--voxel", "-1"], "(--voxel) -1.0 must be a finite number > 0"),
        (["--voxel", "nan"], "(--voxel) nan must be a finite number > 0"),
        (["--points", "1"], "--points 1 must be in [10, 1000000]"),
        (["--points", "abc"], "--points 'abc' is not a whole number"),
        (["--points", "100000000"], "--points 100000000 must be in"),
        (["--urdf", "hand.urdf", "--tip", "t", "--step", "abc"], "--step 'abc' is not a number"),
        (["--urdf", "hand.urdf", "--tip", "t", "--step", "-5"], "(--step, degrees) -5.0 must be"),
        (["--urdf", "hand.urdf", "--tip", "t", "--points", "0"], "--points 0 must be in"),
        (["--urdf", "hand.urdf", "--tip", "t", "--voxel", "0"], "(--voxel) 0.0 must be"),
    ],
)
def test_show_option_values_are_one_line_errors(tmp_path, args, needle):
    """show's numbers go through the CLI's parsers and range checks: no traceback, no HTML written."""
    (tmp_path / "hand.urdf").write_text("<robot name='r'/>")
    res = run_cli("show", *args, "--html", "scene.html", cwd=tmp_path)
    assert_one_line_error(res, needle)
    assert files_under(tmp_path) == {"hand.urdf"}


@pytest.mark.parametrize(
    ("content", "needle"),
    [
        (b"[1, 2]", "no 'cases' table"),
        (b'{"cases": [1]}', "no 'cases' table"),
        (b"{not json", "is not a study summary (Expecting"),
        (b"\xff\xfe{}", "is not a study summary ('utf-8' codec"),
        (b"[" * DEEP + b"]" * DEEP, "nested too deeply"),
        (b'{"cases": {"1": [0.17, 0.17, 0.17]}}', "cases.1.thumb is not a list of 3 numbers"),
        (b'{"cases": {"1": {"thumb": "abc", "finger": [0.15, 0.15, 0.15]}}}', "cases.1.thumb is not a list"),
        (b'{"cases": {"1": {"thumb": [0.17, 0.17, 0.17], "finger": [0.15, true, 0.15]}}}', "cases.1.finger"),
        (b'{"cases": {"1": {"thumb": [0.1, 0.1, 0.2], "finger": [0.15, 0.15, 0.15]}}}', "does not fit"),
    ],
)
def test_show_case_with_a_corrupt_summary(tmp_path, content, needle):
    """show --case reads RESULTS/summary.json: a corrupt or wrongly shaped one is a one-line error."""
    (tmp_path / "results").mkdir()
    (tmp_path / "results" / "summary.json").write_bytes(content)
    res = run_cli("show", "--case", "1", "--html", "scene.html", cwd=tmp_path)
    line = assert_one_line_error(res, needle)
    assert "summary.json" in line
    assert files_under(tmp_path) == {"results", "results/summary.json"}


def test_show_case_not_in_the_config_is_unknown(tmp_path):
    """A case name that no case has (a path, say) is an unknown case, whatever summary.json holds."""
    res = run_cli("show", "--case", "../x", "--html", "scene.html", cwd=tmp_path)
    assert_one_line_error(res, "weight case '../x' is not one of")
    assert files_under(tmp_path) == set()


def test_errors_are_hand_design_errors():
    """Every refusal above is a HandDesignError (the CLI's one-line contract)."""
    for text in ('[cases]\n"a/b" = [1, 0, 0]\n', "[resolution]\nthumb = [1, 1, 1]\n", "a = " + "[" * DEEP):
        with pytest.raises(HandDesignError):
            StudyConfig.from_toml(text)
