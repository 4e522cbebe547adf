"""The compiled engine's helpers rewritten for speed (issue 24) against independent computations."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from hand_design.engines.compiled import unique_rows
from hand_design.study.outputs import tables
from hand_design.study.outputs.figures import FIGURE_SECONDS, FIGURES, share_out

pytest.importorskip("numba")


def oracle_unique(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distinct rows, sorted, and each row's index among them, by Python tuples (-0.0 equals 0.0)."""
    rows = [tuple(float(x) for x in r) for r in a]
    distinct = sorted(set(rows))
    where = {r: i for i, r in enumerate(distinct)}
    return np.array(distinct, dtype=np.float64).reshape(-1, 3), np.array([where[r] for r in rows], dtype=np.int64)


def check(a: np.ndarray) -> None:
    got, inverse = unique_rows(a)
    want, want_inverse = oracle_unique(a)
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(inverse, want_inverse)
    assert inverse.dtype == np.int64 and got.flags.c_contiguous
    np.testing.assert_array_equal(got[inverse], a)


@pytest.mark.parametrize("seed", range(4))
def test_unique_rows_equals_sorted_distinct_tuples_on_random_repeats(seed):
    rng = np.random.default_rng(seed)
    pool = np.round(rng.standard_normal((int(rng.integers(1, 3000)), 3)), 12) + 0.0
    a = pool[rng.integers(0, len(pool), size=20000)]  # many repeats, more distinct rows than the first table holds
    check(a)
    want, want_inverse = np.unique(a, axis=0, return_inverse=True)
    got, inverse = unique_rows(a)
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(inverse, want_inverse.reshape(-1))


def test_unique_rows_edge_inputs():
    rng = np.random.default_rng(7)
    check(np.array([[1.0, 2.0, 3.0]]))
    check(np.zeros((50, 3)))
    check(np.array([[0.0, -0.0, 1.0], [-0.0, 0.0, 1.0], [0.0, 0.0, -1.0]]))  # signed zeros are one value
    # rows that differ in one column only, in every column, and all distinct
    base = rng.standard_normal(3)
    check(np.array([base + np.eye(3)[k] * d for k in range(3) for d in (0.0, 1e-15, -1e-15)]))
    check(rng.standard_normal((5000, 3)))
    # a strided, non-float64 view
    check(rng.integers(-3, 3, size=(400, 6)).astype(np.float32)[:, ::2])


def test_unique_rows_keeps_nan_rows_apart():
    a = np.array([[np.nan, 0.0, 0.0], [np.nan, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    rows, inverse = unique_rows(a)
    assert len(rows) == 3 and inverse[2] == inverse[3] == 0  # NaN equals nothing, sorted last
    assert inverse[0] != inverse[1] and np.isnan(rows[1:, 0]).all()


def test_figures_are_shared_out_within_the_longest_first_bound():
    """Every figure drawn once; the busier share within 7/6 of the best split (Graham's bound for two)."""
    jobs = list(FIGURES)
    mine, theirs = share_out(jobs, [0.0, 0.0])
    assert sorted(j[2] for j in mine + theirs) == sorted(j[2] for j in jobs)
    cost = [FIGURE_SECONDS[j[2]] for j in jobs]
    best = min(
        max(sum(c for c, s in zip(cost, side) if s), sum(c for c, s in zip(cost, side) if not s))
        for side in itertools.product((0, 1), repeat=len(jobs))
    )
    loads = [sum(FIGURE_SECONDS[j[2]] for j in share) for share in (mine, theirs)]
    assert max(loads) <= best * 7 / 6 + 1e-12
    assert max(loads) - min(loads) <= max(cost)
    # the old split (every other figure) is worse at the measured costs
    alternate = [sum(cost[i::2]) for i in (0, 1)]
    assert max(loads) < max(alternate)


def test_figures_shared_out_around_other_work():
    """A process with other work first gets less drawing: each share's total within the largest figure."""
    jobs = list(FIGURES)
    extra = FIGURE_SECONDS["objectives.png"] + 0.5
    mine, theirs = share_out(jobs, [extra, 0.0])
    loads = [extra + sum(FIGURE_SECONDS[j[2]] for j in mine), sum(FIGURE_SECONDS[j[2]] for j in theirs)]
    assert abs(loads[0] - loads[1]) <= max(FIGURE_SECONDS[j[2]] for j in jobs)
    assert "objectives.png" in [j[2] for j in theirs]  # the longest goes to the idle process


class _Result:
    """Stands in for a StudyResult (any object a weak reference can point to)."""


def test_pairs_csv_is_made_once_for_the_result_it_was_kept_for(monkeypatch):
    made = []

    def write(result, fh):
        made.append(id(result))  # not the object: it must be free to go
        fh.write(f"pairs of {id(result)}\n")

    monkeypatch.setattr(tables, "write_pairs_csv", write)
    a, b = _Result(), _Result()
    first = tables.pairs_csv_bytes(a, keep=True)
    assert first == f"pairs of {id(a)}\n".encode() and made == [id(a)]
    assert tables.pairs_csv_bytes(b) == f"pairs of {id(b)}\n".encode() and made == [id(a), id(b)]  # another result
    tables.pairs_csv_bytes(a, keep=True)
    assert tables.pairs_csv_bytes(a) is not None and made == [id(a), id(b), id(a)]  # kept once, then taken
    assert tables.pairs_csv_bytes(a) and made == [id(a), id(b), id(a), id(a)]  # taken: made again
    tables.pairs_csv_bytes(b, keep=True)
    assert tables._PAIRS_CSV[1]
    del b  # its result gone, nothing is held
    assert tables._PAIRS_CSV == [None, b""]
