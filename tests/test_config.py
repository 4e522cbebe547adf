"""Study configuration: TOML round trip, and errors that name the key."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys

import pytest

from hand_design.exceptions import ConfigError, HandDesignError, InvalidParameterError, UnknownNameError
from hand_design.sampling import Sampling
from hand_design.study.config import StudyConfig
from hand_design.study.weight_cases import PAPER_CASES, WeightCase


def test_defaults_are_the_paper_study():
    """Paper defaults: 5 and 3 degrees, voxel 0.05, seven cases, 48 x 27 and 253 x 136 designs."""
    c = StudyConfig()
    assert c.metrics.step_for("thumb") == math.radians(5)
    assert c.metrics.step_for("index") == math.radians(3)
    assert c.metrics.voxel_size == 0.05
    assert [x.weights for x in c.cases] == [
        (0.33, 0.33, 0.33), (0.8, 0.1, 0.1), (0.1, 0.8, 0.1), (0.1, 0.1, 0.8),
        (0.4, 0.4, 0.2), (0.4, 0.2, 0.4), (0.2, 0.4, 0.4),
    ]  # fmt: skip
    assert c.design_space().counts["pairs"] == 48 * 27
    assert c.normalisation_space().counts["pairs"] == 253 * 136


def test_round_trip_of_defaults_and_of_a_changed_config():
    """to_toml then from_toml gives the same configuration."""
    base = StudyConfig()
    assert StudyConfig.from_toml(base.to_toml()) == base
    changed = dataclasses.replace(
        base.with_weights((0.5, 0.25, 0.25)),
        minimum=0.12,
        metrics=Sampling.paper(thumb_step=math.radians(10), finger_step=math.radians(6), voxel_size=0.025),
    )
    again = StudyConfig.from_toml(changed.to_toml())
    assert again == changed
    assert again.case("8").weights == (0.5, 0.25, 0.25)


def test_partial_file_keeps_other_defaults():
    """Only the keys given change."""
    c = StudyConfig.from_toml("[sampling]\nvoxel_size = 0.025\n")
    assert c.metrics.voxel_size == 0.025
    assert c.metrics.step_for("thumb") == math.radians(5)
    assert c.cases == PAPER_CASES


@pytest.mark.parametrize(
    ("text", "error", "key"),
    [
        ("[sampling]\nvoxl_size = 0.05\n", ConfigError, "sampling.voxl_size"),
        ("[smpling]\nvoxel_size = 0.05\n", ConfigError, "smpling"),
        ("[hand.layout]\nthumb = 0.1\n", ConfigError, "hand.layout.thumb"),
        ("[hand]\nhand_width = 0.6\n", ConfigError, "hand.hand_width"),  # the layout is the width
        ('[sampling]\nvoxel_size = "big"\n', ConfigError, "sampling.voxel_size"),
        ("[sampling]\nfirst_joint_invariance = 1\n", ConfigError, "sampling.first_joint_invariance"),
        ("[cases]\n1 = [0.3, 0.3]\n", ConfigError, "cases.1"),
        ("[sampling]\nvoxel_size = -0.05\n", ConfigError, "sampling.voxel_size"),
        ("[sampling]\nthumb_step_deg = 7\n", ConfigError, "sampling.thumb_step_deg"),
        ('[sampling]\nengine = "gpu"\n', ConfigError, "sampling.engine"),
        ("[cases]\n1 = [0, 0, 0]\n", ConfigError, "cases.1"),
        ("[cases]\n1 = [0.5, -0.1, 0.1]\n", ConfigError, "cases.1"),
        ("[designs]\nminimum = 0.2\n", ConfigError, "designs.minimum"),
        ("[designs]\nlength_step = 0.003\n", ConfigError, "designs"),
        ("[hand]\nthumb_length = 0.6\n", ConfigError, "hand"),
        ("[hand.joint_ranges_deg]\nfinger = [[0, 1]]\n", ConfigError, "hand.joint_ranges_deg.finger"),
        ("[resolution]\nvoxel_sizes = [0.05, 0]\n", ConfigError, "resolution.voxel_sizes"),
    ],
)
def test_errors_name_the_key(text, error, key):
    """Unknown keys, wrong types and impossible values raise their own subclass naming the key."""
    with pytest.raises(error) as info:
        StudyConfig.from_toml(text)
    assert info.value.key == key
    assert repr(key) in str(info.value)
    assert isinstance(info.value, HandDesignError)


def test_bad_toml_and_missing_file(tmp_path):
    """A syntax error or an unreadable file is a ConfigError."""
    with pytest.raises(ConfigError, match="not valid TOML"):
        StudyConfig.from_toml("[sampling\n")
    with pytest.raises(ConfigError, match="cannot read"):
        StudyConfig.from_file(tmp_path / "missing.toml")


def test_weight_cases_validate():
    """Weights must be finite, non-negative and not all zero; unknown cases are errors."""
    WeightCase("x", 0.0, 0.0, 1.0)
    for bad in [(0, 0, 0), (-0.1, 0.5, 0.5), (math.nan, 0.5, 0.5), (math.inf, 0, 0)]:
        with pytest.raises(InvalidParameterError):
            WeightCase("x", *bad)
    with pytest.raises(UnknownNameError, match="'9'"):
        StudyConfig().case("9")


def test_print_config_round_trips_through_the_cli(tmp_path):
    """``reproduce --print-config`` writes TOML that loads back to the defaults."""
    res = subprocess.run(
        [sys.executable, "-m", "hand_design", "reproduce", "--print-config"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert res.returncode == 0
    assert StudyConfig.from_toml(res.stdout) == StudyConfig()


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--config", "missing.toml"], "cannot read config"),
        (["--weights", "1", "x", "0"], "weights"),
        (["--weights", "0", "0", "0"], "not all zero"),
        (["--config", "bad.toml"], "'sampling.voxl'"),
    ],
)
def test_reproduce_bad_input_is_exit_2(tmp_path, args, needle):
    """One line on stderr, exit 2, no outputs written."""
    (tmp_path / "bad.toml").write_text("[sampling]\nvoxl = 1\n")
    res = subprocess.run(
        [sys.executable, "-m", "hand_design", "reproduce", *args, "-o", str(tmp_path / "out")],
        capture_output=True, text=True, timeout=120, cwd=tmp_path,
    )  # fmt: skip
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], res.stderr
    assert not (tmp_path / "out").exists()


def test_partial_finger_layout_is_refused_not_filled_in():
    """A [hand.layout] naming only some fingers is an error naming the missing ones (they were silently kept)."""
    import pytest

    from hand_design.exceptions import ConfigError
    from hand_design.study.config import StudyConfig

    with pytest.raises(ConfigError, match="not ring, little"):
        StudyConfig.from_toml("[hand.layout]\nindex = 0.0\nmiddle = 0.18\n")
    full = StudyConfig.from_toml("[hand.layout]\nindex = 0.0\nmiddle = 0.2\nring = 0.36\nlittle = 0.54\n")
    assert full.hand.layout.middle == 0.2
