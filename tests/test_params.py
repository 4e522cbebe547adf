"""Parameter validation: one exception root, a subclass per rule."""

from __future__ import annotations

import math

import pytest

from hand_design import DesignRule, FingerLayout, HandDesignError, HandParameters, JointRange
from hand_design.exceptions import InvalidLengthError, InvalidParameterError

DESIGN = DesignRule(total=0.51, minimum=0.10, ordered=True)


@pytest.mark.parametrize(
    ("thumb", "error"),
    [
        ((0.2, 0.2, 0.2), InvalidLengthError),
        ((0.17, 0.17), InvalidLengthError),
        ((0.17, 0.17, 0.17, 0.0), InvalidLengthError),
        ((0.17, math.nan, 0.17), InvalidLengthError),
        ((0.17, math.inf, 0.17), InvalidLengthError),
        ((0.61, -0.1, 0.0), InvalidLengthError),
        ((0.17, "x", 0.17), InvalidLengthError),
        ((0.17, None, 0.17), InvalidLengthError),
        ((0.17, True, 0.17), InvalidLengthError),
    ],
)
def test_bad_thumb_lengths_raise_specific_errors(thumb, error):
    """Each broken rule has its own subclass of the package root, naming the value."""
    with pytest.raises(error) as info:
        HandParameters(thumb=thumb)
    assert isinstance(info.value, HandDesignError)
    assert isinstance(info.value, InvalidParameterError)
    assert "thumb" in str(info.value)


def test_sum_message_names_values_and_rule():
    """The sum error states the lengths, their sum and the required total."""
    with pytest.raises(InvalidLengthError, match=r"\(0\.2, 0\.2, 0\.2\).*0\.51"):
        HandParameters(thumb=(0.2, 0.2, 0.2))


def test_sum_tolerance_is_1e_9():
    """A sum off by less than 1e-9 passes; off by more fails."""
    HandParameters(finger=(0.15, 0.15, 0.15 + 5e-10))
    with pytest.raises(InvalidLengthError):
        HandParameters(finger=(0.15, 0.15, 0.15 + 5e-9))


def test_string_lengths_are_parsed():
    """CLI strings go through the same checks and become floats."""
    p = HandParameters(thumb=("0.31", "0.1", "0.1"))
    assert p.thumb == (0.31, 0.1, 0.1)


def test_design_rule_ordering_and_minimum():
    """The design set demands non-increasing lengths and the 0.10 minimum."""
    assert DESIGN.check("thumb", (0.17, 0.17, 0.17)) == (0.17, 0.17, 0.17)
    with pytest.raises(InvalidLengthError, match="not ordered"):
        DESIGN.check("thumb", (0.11, 0.2, 0.2))
    with pytest.raises(InvalidLengthError, match=r"0\.09.*minimum 0\.1"):
        DESIGN.check("thumb", (0.32, 0.1, 0.09))
    unordered = DesignRule(total=0.51, minimum=0.10, ordered=False)
    assert unordered.check("thumb", (0.11, 0.2, 0.2)) == (0.11, 0.2, 0.2)


def test_joint_range_checks():
    """Reversed or infinite ranges are rejected; degrees are converted once."""
    assert JointRange.from_degrees(-90, 30).lower == pytest.approx(-math.pi / 2)
    with pytest.raises(InvalidParameterError, match="q3"):
        JointRange.from_degrees(10, -10, joint="q3")
    with pytest.raises(InvalidParameterError):
        HandParameters(thumb_ranges=(JointRange(0, math.inf),) * 5)
    with pytest.raises(InvalidParameterError, match="expected 4"):
        HandParameters(finger_ranges=(JointRange(0, 1),) * 3)


def test_layout_must_be_finite():
    """A NaN finger offset is rejected."""
    with pytest.raises(InvalidParameterError, match="ring"):
        FingerLayout(ring=math.nan)


def test_xacro_arguments_are_strings_and_complete():
    """Every mapping is a string, and each finger gets its own lengths and offset."""
    args = HandParameters(thumb=(0.31, 0.1, 0.1)).xacro_arguments()
    assert all(isinstance(v, str) for v in args.values())
    assert args["thumb_metacarpal"] == "0.31"
    assert args["ring_offset"] == "0.36"
    assert args["little_distal"] == "0.15"
    assert float(args["thumb_q1_upper"]) == pytest.approx(math.pi / 2)
