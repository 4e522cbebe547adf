"""Design sets (docs/method.md, "Design sets"), enumerated in integer hundredths."""

from __future__ import annotations

import itertools

import pytest

from hand_design import DesignRule, enumerate_designs, paper_design_set, paper_normalisation_set
from hand_design.exceptions import InvalidParameterError


def _brute_force(total_units, minimum_units, ordered):
    out = set()
    for a, b in itertools.product(range(total_units + 1), repeat=2):
        c = total_units - a - b
        if min(a, b, c) < minimum_units:
            continue
        if ordered and not (a >= b >= c):
            continue
        out.add((a, b, c))
    return out


def test_paper_counts():
    """48 thumb x 27 finger ordered designs; 253 x 136 in the normalisation set."""
    assert paper_design_set().counts == {"thumb": 48, "finger": 27, "pairs": 1296}
    assert paper_normalisation_set().counts == {"thumb": 253, "finger": 136, "pairs": 34408}


@pytest.mark.parametrize("ordered", [True, False])
@pytest.mark.parametrize(("total", "minimum"), [(0.51, 0.10), (0.45, 0.10), (0.45, 0.12), (0.30, 0.05)])
def test_sets_equal_brute_force(total, minimum, ordered):
    """The enumeration equals a brute-force filter of all integer triples."""
    designs = enumerate_designs(DesignRule(total=total, minimum=minimum, ordered=ordered))
    units = {tuple(round(x * 100) for x in d) for d in designs}
    assert len(units) == len(designs)
    assert units == _brute_force(round(total * 100), round(minimum * 100), ordered)


def test_lengths_are_exact_hundredths_and_sum():
    """Every length is the float nearest k/100 and each design sums to the total."""
    for design in paper_normalisation_set().thumb:
        for x in design:
            assert x == round(x * 100) / 100
        assert abs(sum(design) - 0.51) < 1e-12
    for design in paper_design_set().finger:
        assert design[0] >= design[1] >= design[2] >= 0.10


def test_design_set_is_subset_of_normalisation_set():
    """The ordered set is the ordered part of the normalisation set."""
    d, n = paper_design_set(), paper_normalisation_set()
    assert set(d.thumb) == {t for t in n.thumb if t[0] >= t[1] >= t[2]}
    assert set(d.finger) <= set(n.finger)


def test_half_hundredth_step():
    """A 0.005 step works and gives the brute-force count."""
    designs = enumerate_designs(DesignRule(total=0.45, minimum=0.10, ordered=False, step=0.005))
    assert len(designs) == len(_brute_force(90, 20, False))


@pytest.mark.parametrize(
    "rule",
    [
        DesignRule(total=0.455, minimum=0.10),
        DesignRule(total=0.45, minimum=0.10, step=0.003),
        DesignRule(total=0.45, minimum=-0.1),
        DesignRule(total=float("nan")),
    ],
)
def test_bad_rules(rule):
    """Totals off the step grid, steps that are not 1/n and negative minima are errors."""
    with pytest.raises(InvalidParameterError):
        enumerate_designs(rule)
