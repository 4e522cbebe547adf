"""Parameter validation: one exception root, a subclass per rule."""

from __future__ import annotations

import math

import pytest

from hand_design import DesignRule, FingerLayout, HandDesignError, HandParameters, JointRange
from hand_design.exceptions import InvalidLengthError, InvalidParameterError, UnknownNameError
from hand_design.hand_parameters import DESIGN_PARAMETERS
from hand_design.params import FINGER_RANGES, THUMB_RANGES, Mount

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
    """Reversed or infinite ranges are rejected."""
    with pytest.raises(InvalidParameterError, match="q3"):
        JointRange(10, -10).check("q3")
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


# ---------------------------------------------------------------- beyond the paper: mounts, per-finger parameters

FINGERS = ("index", "middle", "ring", "little")
CHAINS = ("thumb", *FINGERS)
SPEC_FINGER_DEG = [(-30, 30), (-90, 30), (-90, 0), (-90, 0)]


def test_mount_is_identity_only_when_all_fields_are_zero():
    """Mount.is_identity: every field zero (a negative zero too); the smallest non-zero angle is no identity."""
    assert Mount().is_identity and Mount(-0.0).is_identity
    assert not Mount(yaw=1e-300).is_identity


@pytest.mark.parametrize("field", ["dx", "dy", "dz", "roll", "pitch", "yaw"])
@pytest.mark.parametrize("bad", [math.nan, math.inf, "0.1", None, True])
def test_mount_fields_must_be_finite_numbers(field, bad):
    """A Mount field that is no finite number raises InvalidParameterError naming the field."""
    with pytest.raises(InvalidParameterError, match=field) as info:
        Mount(**{field: bad})
    assert info.value.name == field


def test_identity_overrides_are_canonicalised_away():
    """Identity mounts and overrides equal to the shared values leave the paper's hand, equal and hashed equal."""
    paper = HandParameters()
    same = HandParameters(
        finger_lengths=(("ring", (0.15, 0.15, 0.15)),),
        finger_joint_ranges=(("little", FINGER_RANGES),),
        mounts=(("thumb", Mount()), ("middle", Mount(0.0, -0.0))),
    )
    assert same == paper and hash(same) == hash(paper)
    assert same.finger_lengths == same.finger_joint_ranges == same.mounts == ()
    assert same.fingers_identical


def test_four_equal_finger_overrides_become_the_shared_values():
    """All four fingers with the same lengths/ranges equal the paper's hand with those shared values."""
    lengths = (0.2, 0.15, 0.1)
    given = HandParameters(finger_lengths=tuple((f, lengths) for f in reversed(FINGERS)))
    paper = HandParameters().with_lengths(finger=lengths)
    assert given == paper and hash(given) == hash(paper)
    assert given.finger == lengths and given.finger_lengths == () and given.finger_length == 0.45
    # another total: finger_length becomes the sum
    longer = HandParameters(finger_lengths=tuple((f, (0.2, 0.2, 0.2)) for f in FINGERS))
    assert longer.finger == (0.2, 0.2, 0.2) and longer.finger_length == pytest.approx(0.6, abs=1e-15)
    rngs = (JointRange(-0.1, 0.1), JointRange(-1.0, 0.2), JointRange(-1.5, 0.0), JointRange(-1.2, 0.0))
    given = HandParameters(finger_joint_ranges=tuple((f, rngs) for f in FINGERS))
    assert given == HandParameters(finger_ranges=rngs)


def test_overrides_are_sorted_and_looked_up_per_chain():
    """Overrides come out in chain order; lengths_of/ranges_of/mount_of give each chain's own."""
    r3 = JointRange(-1.0, 0.25)
    ring_ranges = (FINGER_RANGES[0], r3, FINGER_RANGES[2], FINGER_RANGES[3])
    m = Mount(dz=0.01, yaw=0.2)
    p = HandParameters(
        finger_lengths=(("little", (0.12, 0.1, 0.08)), ("index", (0.2, 0.16, 0.1))),
        finger_joint_ranges={"ring": [(r.lower, r.upper) for r in ring_ranges]},  # pairs and a mapping
        mounts=(("little", m), ("thumb", Mount(roll=0.1))),
        layout=FingerLayout(little=0.5),
        thumb_a0=0.12,
        finger_d=0.5,
    )
    assert [n for n, _ in p.finger_lengths] == ["index", "little"]
    assert [n for n, _ in p.mounts] == ["thumb", "little"]
    assert p.lengths_of("index") == (0.2, 0.16, 0.1)
    assert p.lengths_of("middle") == p.finger == (0.15, 0.15, 0.15)
    assert p.lengths_of("thumb") == p.thumb
    assert p.ranges_of("ring") == ring_ranges and p.ranges_of("middle") == FINGER_RANGES
    assert p.ranges_of("thumb") == THUMB_RANGES
    assert p.mount_of("little") == m and p.mount_of("ring") == Mount()
    assert not p.fingers_identical
    assert HandParameters(mounts=(("thumb", Mount(yaw=1.0)),)).fingers_identical  # a thumb mount is no finger's
    assert not HandParameters(mounts=(("ring", Mount(yaw=1.0)),)).fingers_identical
    for call in (p.lengths_of, p.ranges_of, p.mount_of):
        with pytest.raises(UnknownNameError, match="pinky"):
            call("pinky")


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"finger_lengths": (("thumb", (0.1, 0.1, 0.1)),)}, UnknownNameError, "thumb"),
        ({"finger_lengths": (("ring", (0.1, -0.1, 0.1)),)}, InvalidLengthError, "ring"),
        ({"finger_lengths": (("ring", (0.1, 0.1)),)}, InvalidLengthError, "ring"),
        ({"finger_lengths": (("ring", (0.1, 0.1, 0.1)), ("ring", (0.2, 0.1, 0.1)))}, InvalidParameterError, "twice"),
        ({"finger_lengths": ("ring",)}, InvalidParameterError, "pair"),
        ({"finger_joint_ranges": (("ring", FINGER_RANGES[:3]),)}, InvalidParameterError, "4 ranges"),
        ({"finger_joint_ranges": (("ring", (JointRange(1, 0), *FINGER_RANGES[1:])),)}, InvalidParameterError, "q2"),
        ({"finger_joint_ranges": (("pinky", FINGER_RANGES),)}, UnknownNameError, "pinky"),
        ({"mounts": (("palm", Mount(dx=0.1)),)}, UnknownNameError, "palm"),
        ({"mounts": (("ring", (0.1, 0, 0, 0, 0, 0)),)}, InvalidParameterError, "Mount"),
    ],
)
def test_bad_overrides_raise(kwargs, error, match):
    """Unknown chain names, bad lengths and ranges, duplicates and non-Mounts are rejected by name."""
    with pytest.raises(error, match=match):
        HandParameters(**kwargs)


def _expected_design_parameters():
    """The registry as the issue lists it, written out independently of the package."""
    out = {"finger_d": "length", "thumb_a0": "length", "thumb_a1": "length"}
    for part in ("metacarpal", "proximal", "distal", "dx", "dy", "dz"):
        out[f"thumb_{part}"] = "length"
    for part in ("roll", "pitch", "yaw"):
        out[f"thumb_{part}"] = "angle"
    for k in range(1, 6):
        out[f"thumb_q{k}_lower"] = out[f"thumb_q{k}_upper"] = "angle"
    for f in FINGERS:
        for part in ("proximal", "middle", "distal", "offset", "dx", "dy", "dz"):
            out[f"{f}_{part}"] = "length"
        for part in ("roll", "pitch", "yaw"):
            out[f"{f}_{part}"] = "angle"
        for k in range(2, 6):
            out[f"{f}_q{k}_lower"] = out[f"{f}_q{k}_upper"] = "angle"
    return out


def test_design_parameter_registry():
    """DESIGN_PARAMETERS holds exactly the listed names with their kinds."""
    assert DESIGN_PARAMETERS == _expected_design_parameters()
    assert len(DESIGN_PARAMETERS) == 3 + 6 + 3 + 10 + 4 * (7 + 3 + 8)


def test_paper_values_of_every_design_parameter():
    """value() reads the paper's hand: lengths, offsets, zero mounts, SPEC ranges in radians."""
    p = HandParameters()
    expected = {"finger_d": 0.55, "thumb_a0": 0.10, "thumb_a1": 0.10}
    expected.update({f"thumb_{n}": 0.17 for n in ("metacarpal", "proximal", "distal")})
    for k, (lo, hi) in enumerate([(-30, 90), (-90, 30), (-60, 60), (-90, 0), (-90, 0)], start=1):
        expected[f"thumb_q{k}_lower"], expected[f"thumb_q{k}_upper"] = math.radians(lo), math.radians(hi)
    for f, off in zip(FINGERS, (0.0, 0.18, 0.36, 0.54)):
        expected[f"{f}_offset"] = off
        expected.update({f"{f}_{n}": 0.15 for n in ("proximal", "middle", "distal")})
        for k, (lo, hi) in enumerate(SPEC_FINGER_DEG, start=2):
            expected[f"{f}_q{k}_lower"], expected[f"{f}_q{k}_upper"] = math.radians(lo), math.radians(hi)
    for c in CHAINS:
        expected.update({f"{c}_{n}": 0.0 for n in ("dx", "dy", "dz", "roll", "pitch", "yaw")})
    assert {n: p.value(n) for n in DESIGN_PARAMETERS} == pytest.approx(expected, abs=1e-15)


def _new_value(name, old):
    if name.endswith("_lower"):
        return old - 0.05
    if name.endswith("_upper"):
        return old + 0.05
    return old + (0.1 if name.endswith(("roll", "pitch", "yaw")) else 0.01)


@pytest.mark.parametrize("name", sorted(_expected_design_parameters()))
def test_with_values_round_trip(name):
    """Setting one design parameter changes that value and no other (thumb_length follows the thumb)."""
    p = HandParameters()
    before = {n: p.value(n) for n in DESIGN_PARAMETERS}
    v = _new_value(name, before[name])
    q = p.with_values({name: v})
    after = {n: q.value(n) for n in DESIGN_PARAMETERS}
    assert after[name] == v
    assert {n: x for n, x in after.items() if n != name} == {n: x for n, x in before.items() if n != name}
    assert q != p
    if name in ("thumb_metacarpal", "thumb_proximal", "thumb_distal"):
        assert q.thumb_length == pytest.approx(0.52)
    assert q.with_values({name: before[name]}) == p  # and back to the paper's hand, canonical again


def test_with_values_canonical_forms():
    """Four equal finger lengths set by name equal with_lengths; one finger becomes an override."""
    p = HandParameters()
    lengths = (0.2, 0.15, 0.1)
    values = {f"{f}_{part}": v for f in FINGERS for part, v in zip(("proximal", "middle", "distal"), lengths)}
    assert p.with_values(values) == p.with_lengths(finger=lengths)
    q = p.with_values({"ring_proximal": 0.2, "little_q3_lower": -1.0, "ring_yaw": 0.3, "thumb_a1": 0.12})
    assert q.finger_lengths == (("ring", (0.2, 0.15, 0.15)),)
    assert [n for n, _ in q.finger_joint_ranges] == ["little"]
    assert q.ranges_of("little")[1] == JointRange(-1.0, math.radians(30))
    assert q.mounts == (("ring", Mount(yaw=0.3)),)
    assert q.thumb_a1 == 0.12 and q.finger == p.finger and q.finger_ranges == p.finger_ranges
    # setting both ends of a range at once may pass through an empty one
    r = p.with_values({"ring_q2_lower": 0.6, "ring_q2_upper": 0.7})
    assert r.ranges_of("ring")[0] == JointRange(0.6, 0.7)


@pytest.mark.parametrize(
    ("values", "error", "match"),
    [
        ({"pinky_proximal": 0.1}, UnknownNameError, "pinky_proximal"),
        ({"finger_proximal": 0.1}, UnknownNameError, "finger_proximal"),
        ({"ring_middle": -0.1}, InvalidParameterError, "ring_middle"),
        ({"thumb_distal": 0.0}, InvalidParameterError, "thumb_distal"),
        ({"finger_d": math.nan}, InvalidParameterError, "finger_d"),
        ({"thumb_yaw": math.inf}, InvalidParameterError, "thumb_yaw"),
        ({"index_dx": "0.1"}, InvalidParameterError, "index_dx"),
        ({"little_offset": True}, InvalidParameterError, "little_offset"),
        ({"little_q3_lower": 1.0}, InvalidParameterError, "little_q3"),
        ({"thumb_q1_upper": -1.0}, InvalidParameterError, "thumb_q1"),
    ],
)
def test_with_values_errors_name_the_parameter(values, error, match):
    """Unknown names and invalid values raise errors that name the design parameter (or its joint)."""
    with pytest.raises(error, match=match) as info:
        HandParameters().with_values(values)
    if error is UnknownNameError:
        assert info.value.kind == "design parameter"
        assert "finger_d" in info.value.valid
    else:
        assert match in str(info.value.name)
    with pytest.raises(UnknownNameError, match="design parameter"):
        HandParameters().value(next(iter(values)) + "_x")


def test_xacro_arguments_of_new_parameters_only_when_they_differ():
    """Paper hands keep their arguments; a mount, a range override or a finger subset adds only its own."""
    paper = HandParameters().xacro_arguments()
    assert HandParameters().xacro_arguments(fingers=FINGERS) == paper
    assert HandParameters().xacro_arguments(fingers=("little", "index", "ring", "middle")) == paper
    assert HandParameters().xacro_arguments(fingers=()) == HandParameters().xacro_arguments(fingers=False)
    one = HandParameters().xacro_arguments(fingers=("ring",))
    assert {k: v for k, v in one.items() if k != "fingers"} == paper and one["fingers"] == "ring"
    assert HandParameters().xacro_arguments(fingers="ring index")["fingers"] == "index ring"
    with pytest.raises(UnknownNameError, match="pinky"):
        HandParameters().xacro_arguments(fingers=("pinky",))
    p = HandParameters().with_values({"ring_yaw": 0.3, "ring_dx": 0.01, "little_q3_lower": -1.0, "ring_distal": 0.1})
    args = p.xacro_arguments()
    extra = {k: v for k, v in args.items() if k not in paper}
    assert extra == {
        "ring_yaw": "0.3",
        "ring_dx": "0.01",
        **{
            f"little_q{k}_{b}": repr(math.radians(d[i]))
            for k, d in zip(range(2, 6), SPEC_FINGER_DEG)
            for i, b in enumerate(("lower", "upper"))
        },
        "little_q3_lower": "-1.0",
    }
    assert args["ring_distal"] == "0.1" and args["index_distal"] == "0.15"
    # chains that are not emitted get none of the new arguments
    assert not {k for k in p.xacro_arguments(fingers=("index",)) if k not in paper} - {"fingers"}
