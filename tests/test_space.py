"""Design spaces: variables, constraints, groups, enumeration, sampling and their TOML form."""

from __future__ import annotations

import math
import sys

import pytest

from hand_design import HandParameters
from hand_design.exceptions import ConfigError, GridTooLargeError, UnknownNameError
from hand_design.params import FINGER_NAMES
from hand_design.study.space import ParameterSpace, paper_space
from hand_design.study.space_designs import linked_blocks
from hand_design.study.space_toml import read_space
from hand_design.study.variables import Constraint, Group, Variable

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


def _integer_designs(total: int, minimum: int, ordered: bool) -> set[tuple[int, int, int]]:
    """Every (a, b, c) of whole hundredths summing to ``total``, each >= ``minimum`` (the test's own oracle)."""
    out = set()
    for a in range(minimum, total + 1):
        for b in range(minimum, total + 1):
            c = total - a - b
            if c >= minimum and (not ordered or a >= b >= c):
                out.add((a, b, c))
    return out


def _hundredths(xs) -> tuple[int, ...]:
    return tuple(round(100 * x) for x in xs)


def test_paper_space_holds_exactly_the_paper_design_set():
    space = paper_space()
    designs = space.enumerate()
    thumbs = _integer_designs(51, 10, True)
    fingers = _integer_designs(45, 10, True)
    assert (len(thumbs), len(fingers)) == (48, 27)
    got = set()
    for d in designs:
        p = space.params(d)
        assert len({p.lengths_of(f) for f in FINGER_NAMES}) == 1  # the group ties the fingers
        got.add((_hundredths(p.thumb), _hundredths(p.lengths_of("little"))))
    assert len(designs) == 1296
    assert got == {(t, f) for t in thumbs for f in fingers}
    # distal lengths are the dependent ones; only four variables are searched
    assert [v.name for v in space.free] == ["thumb_metacarpal", "thumb_proximal", "index_proximal", "index_middle"]


def test_unordered_rules_give_the_relaxed_set():
    base = HandParameters()
    space = ParameterSpace(
        base=base,
        variables=tuple(Variable(p, 0.10, 0.31, 0.01) for p in ("thumb_metacarpal", "thumb_proximal", "thumb_distal")),
        constraints=(Constraint("sum", ("thumb_metacarpal", "thumb_proximal", "thumb_distal"), 0.51),),
        paper_rules=False,
    )
    designs = space.enumerate()
    want = _integer_designs(51, 10, False)
    assert len(want) == 253
    assert {_hundredths(space.params(d).thumb) for d in designs} == want


def test_user_sum_replaces_the_paper_sum_for_a_shorter_little_finger():
    base = HandParameters()
    names = ("little_proximal", "little_middle", "little_distal")
    space = ParameterSpace(
        base=base,
        variables=tuple(Variable(p, 0.10, 0.20, 0.01) for p in names),
        constraints=(Constraint("sum", names, 0.40),),
    )
    sums = [c for c in space.all_constraints if c.kind == "sum"]
    assert len(sums) == 1 and sums[0].value == 0.40
    designs = space.enumerate()
    assert {_hundredths(space.params(d).lengths_of("little")) for d in designs} == {
        d for d in _integer_designs(40, 10, True) if max(d) <= 20
    }
    for d in designs:  # the other fingers keep the paper's lengths
        p = space.params(d)
        assert p.lengths_of("index") == (0.15, 0.15, 0.15)
        assert math.isclose(sum(p.lengths_of("little")), 0.40, abs_tol=1e-12)


def test_constraint_violation_arithmetic():
    v = {"a": 0.3, "b": 0.2, "c": 0.25}
    names = ("thumb_metacarpal", "thumb_proximal", "thumb_distal")
    vals = dict(zip(names, v.values()))
    assert Constraint("sum", names, 0.70).violation(vals) == pytest.approx(0.05)
    assert Constraint("order", names).violation(vals) == pytest.approx(0.05)  # 0.2 < 0.25
    assert Constraint("minimum", names, 0.22).violation(vals) == pytest.approx(0.02)
    assert Constraint("maximum", names, 0.26).violation(vals) == pytest.approx(0.04)
    assert Constraint("order", names[:2]).violation(vals) == 0.0


def test_variable_grid_and_snap():
    v = Variable("thumb_a0", 0.05, 0.15, 0.025)
    assert v.grid() == [0.05, 0.075, 0.1, 0.125, 0.15]
    assert v.snap(0.11) == 0.1 and v.snap(1.0) == 0.15 and v.snap(-1) == 0.05
    assert v.from_unit(0.5) == 0.1
    c = Variable("index_roll", -0.5, 0.5)
    assert c.count is None and c.snap(0.123) == 0.123


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"name": "thumb_nope", "lower": 0, "upper": 1}, "design parameter"),
        ({"name": "thumb_a0", "lower": 0.2, "upper": 0.1}, "impossible"),
        ({"name": "thumb_a0", "lower": 0.1, "upper": 0.2, "step": 0.03}, "does not divide"),
        ({"name": "thumb_a0", "lower": 0.1, "upper": 0.2, "step": -0.01}, "must be > 0"),
        ({"name": "thumb_a0", "lower": math.nan, "upper": 0.2}, "finite"),
    ],
)
def test_bad_variables_name_the_problem(kwargs, match):
    with pytest.raises((ConfigError, UnknownNameError), match=match):
        Variable(**kwargs)


def test_groups_tie_fingers_and_refuse_followers_as_variables():
    base = HandParameters()
    g = Group.of_chains(("index", "little"))
    space = ParameterSpace(base=base, variables=(Variable("index_roll", -0.2, 0.2, 0.1),), groups=(g,))
    p = space.params({"index_roll": 0.1})
    assert p.value("little_roll") == pytest.approx(0.1) and p.value("middle_roll") == 0.0
    assert p.value("little_offset") == base.value("little_offset")  # offsets are never tied by a chain group
    with pytest.raises(ConfigError, match=r"little_roll.*tied"):
        ParameterSpace(base=base, variables=(Variable("little_roll", -0.2, 0.2, 0.1),), groups=(g,))
    with pytest.raises(UnknownNameError):
        Group.of_chains(("index", "thumb"))


def test_constraint_without_variables_that_fails_is_an_error():
    with pytest.raises(ConfigError, match="no design is feasible"):
        ParameterSpace(
            base=HandParameters(),
            variables=(Variable("thumb_a0", 0.05, 0.15, 0.05),),
            constraints=(Constraint("minimum", ("index_proximal",), 0.2),),
        )


def test_enumeration_refuses_continuous_and_huge_spaces():
    base = HandParameters()
    cont = ParameterSpace(base=base, variables=(Variable("index_roll", -0.2, 0.2),))
    with pytest.raises(ConfigError, match="continuous"):
        cont.enumerate()
    big = ParameterSpace(
        base=base, variables=tuple(Variable(f"{f}_roll", -0.5, 0.5, 0.001) for f in ("index", "middle", "ring"))
    )
    with pytest.raises(GridTooLargeError, match="cmaes"):
        big.enumerate()


def test_sample_is_seeded_feasible_and_distinct():
    space = paper_space()
    a, b = space.sample(40, 3), space.sample(40, 3)
    assert a == b and a != space.sample(40, 4)
    assert len({space.key(d) for d in a}) == 40
    assert all(space.violation(d) == 0 for d in a)


def test_blocks_split_unlinked_variables():
    blocks = linked_blocks(paper_space())
    assert sorted([v.name for v in b] for b in blocks) == [
        ["index_proximal", "index_middle"],
        ["thumb_metacarpal", "thumb_proximal"],
    ]


SPACE_TOML = """
[space]
paper_rules = true

[[variable]]
name = "little_proximal"
lower = 0.10
upper = 0.20
step = 0.01

[[variable]]
name = "little_middle"
lower = 0.10
upper = 0.20
step = 0.01

[[variable]]
name = "little_distal"
lower = 0.10
upper = 0.20
step = 0.01

[[variable]]
name = "index_roll"
lower_deg = -20
upper_deg = 20
step_deg = 10

[[constraint]]
kind = "sum"
parameters = ["little_proximal", "little_middle", "little_distal"]
value = 0.40

[[group]]
chains = ["index", "middle"]
"""


def test_read_space_from_toml():
    space = read_space(tomllib.loads(SPACE_TOML), HandParameters())
    names = [v.name for v in space.variables]
    assert names == ["little_proximal", "little_middle", "little_distal", "index_roll"]
    roll = space.variables[3]
    assert roll.lower == pytest.approx(math.radians(-20)) and roll.step == pytest.approx(math.radians(10))
    p = space.params({**dict.fromkeys(names[:3], 0.0), "little_proximal": 0.2, "little_middle": 0.1,
                      "little_distal": 0.1, "index_roll": math.radians(10)})  # fmt: skip
    assert p.value("middle_roll") == pytest.approx(math.radians(10))


@pytest.mark.parametrize(
    ("edit", "key"),
    [
        (("lower_deg = -20", "lower = -20"), "variable[3].lower"),
        (
            (
                'lower = 0.10\nupper = 0.20\nstep = 0.01\n\n[[variable]]\nname = "little_middle"',
                'lower_deg = 0.10\nupper = 0.20\nstep = 0.01\n\n[[variable]]\nname = "little_middle"',
            ),
            "variable[0].lower_deg",
        ),
        (('name = "index_roll"', 'name = "index_rol"'), "design parameter"),
        (("step_deg = 10", "stepp_deg = 10"), "variable[3].stepp_deg"),
        (('kind = "sum"', 'kind = "total"'), "constraint[0].kind"),
        (('chains = ["index", "middle"]', 'chains = ["index", "thumb"]'), "thumb"),
        (("paper_rules = true", "paper_rules = 1"), "space.paper_rules"),
        (("step_deg = 10", "step_deg = 10\ncontinuous = true"), "variable[3].step_deg"),
        (("upper_deg = 20", "upper_deg = -30"), "impossible"),
    ],
)
def test_toml_errors_name_the_key(edit, key):
    text = SPACE_TOML.replace(*edit, 1)
    assert text != SPACE_TOML
    with pytest.raises((ConfigError, UnknownNameError)) as info:
        read_space(tomllib.loads(text), HandParameters())
    assert key in str(info.value)


def test_sample_draws_each_block_alone_so_several_ordered_chains_sample_fast():
    """Three ordered chains leave ~0.1 % of the joint box feasible; drawn block by block, 64 designs come at once."""
    base = HandParameters()
    little = ("little_proximal", "little_middle", "little_distal")
    variables = [Variable(p, 0.10, 0.31, 0.01) for p in ("thumb_metacarpal", "thumb_proximal", "thumb_distal")]
    variables += [Variable(p, 0.10, 0.25, 0.01) for p in ("index_proximal", "index_middle", "index_distal")]
    variables += [Variable(p, 0.10, 0.20, 0.01) for p in little]
    space = ParameterSpace(
        base=base,
        variables=tuple(variables),
        constraints=(Constraint("sum", little, 0.40),),
        groups=(Group.of_chains(("index", "middle", "ring")),),
    )
    designs = space.sample(64, 0)
    assert len({space.key(d) for d in designs}) == 64
    assert all(space.violation(d) == 0 for d in designs)
    # every block varies: the sample is not stuck on one thumb or one little finger
    assert len({d["thumb_metacarpal"] for d in designs}) > 5 and len({d["little_proximal"] for d in designs}) > 3
