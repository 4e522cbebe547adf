"""Pareto front and weight-simplex map, checked against brute-force recomputations."""

from __future__ import annotations

import dataclasses
import time
from collections import Counter

import numpy as np
import pytest
from study_utils import REDUCED_TOML

from hand_design.exceptions import InvalidParameterError
from hand_design.study.config import StudyConfig
from hand_design.study.pairs import Normalisation, PairTable, normalisation, objective, search
from hand_design.study.pareto import (
    heavy_weight_counterexamples,
    pareto_front,
    simplex_weights,
    weight_map,
)
from hand_design.study.run import run_study

FINGERS = ("index", "middle", "ring", "little")
PAPER = [(0.33, 0.33, 0.33), (0.8, 0.1, 0.1), (0.1, 0.8, 0.1), (0.1, 0.1, 0.8), (0.4, 0.4, 0.2), (0.4, 0.2, 0.4)]
PAPER.append((0.2, 0.4, 0.4))


def _table(z1, z2, z3, feasible):
    """A PairTable with the given terms (z2w = z2o = z2, so z2 = 0.5 z2w + 0.5 z2o)."""
    z1, z2, z3 = (np.asarray(z, dtype=float) for z in (z1, z2, z3))
    feasible = np.asarray(feasible, dtype=bool)
    return PairTable(
        thumb=tuple((float(i), 1.0) for i in range(z1.shape[0])),
        finger=tuple((float(j), 2.0) for j in range(z1.shape[1])),
        overlaps={f: feasible.astype(float) for f in FINGERS},
        z1=z1,
        z2w=z2,
        z2o=z2,
        z2=z2,
        z3=z3,
        feasible=feasible,
    )


def _random_table(seed, shape=(23, 31), levels=None):
    """Random terms and feasibility; ``levels`` draws integers (many coordinate ties); some duplicated triples."""
    rng = np.random.default_rng(seed)
    if levels:
        z = [rng.integers(1, levels + 1, size=shape).astype(float) for _ in range(3)]
    else:
        z = [rng.uniform(0.1, 2.0, size=shape) for _ in range(3)]
    flat = [a.ravel() for a in z]
    src = rng.choice(flat[0].size, size=flat[0].size // 10, replace=False)
    dst = rng.choice(flat[0].size, size=src.size, replace=False)
    for a in flat:
        a[dst] = a[src]
    feasible = rng.random(shape) < 0.7
    return _table(*z, feasible)


def _brute_front(table, rtol=1e-9):
    """Double Python loop over every pair; terms closer than rtol x the term's largest magnitude are equal."""
    rows, cols = table.z1.shape
    pairs = [(i, j) for i in range(rows) for j in range(cols) if table.feasible[i, j]]
    vals = {p: (table.z1[p], table.z2[p], -table.z3[p]) for p in pairs}  # all maximised
    tol = [rtol * max(abs(v[k]) for v in vals.values()) for k in range(3)] if pairs else [0.0] * 3

    def better(b, a, k):  # -1 worse, 0 equal, 1 better
        return 0 if abs(b - a) <= tol[k] else (1 if b > a else -1)

    front = np.zeros((rows, cols), dtype=bool)
    for p in pairs:
        dominated = False
        for q in pairs:
            cmp = [better(vals[q][k], vals[p][k], k) for k in range(3)]
            if min(cmp) >= 0 and max(cmp) > 0:
                dominated = True
                break
        front[p] = not dominated
    return front


def test_pareto_front_ignores_last_bit_differences():
    """Terms equal but for rounding noise tie: perturbing them by 1e-15 leaves the front of the exact values."""
    table = _random_table(5, levels=3)  # few distinct values: many exact ties
    exact = pareto_front(table)
    rng = np.random.default_rng(0)
    noisy = dataclasses.replace(
        table,
        z1=table.z1 * (1 + 1e-15 * rng.standard_normal(table.z1.shape)),
        z3=table.z3 * (1 + 1e-15 * rng.standard_normal(table.z3.shape)),
    )
    assert np.array_equal(pareto_front(noisy), exact)
    assert not np.array_equal(pareto_front(noisy, rtol=0), exact)  # exact comparison breaks the ties


@pytest.mark.parametrize(("seed", "levels"), [(0, None), (1, None), (2, 4), (3, 3), (4, 8)])
def test_pareto_front_matches_brute_force(seed, levels):
    table = _random_table(seed, levels=levels)
    front = pareto_front(table)
    assert front.shape == table.z1.shape and front.dtype == bool
    expected = _brute_front(table)
    assert np.array_equal(front, expected)
    assert expected.sum() >= 2
    assert not front[~table.feasible].any()
    # small blocks give the same front
    assert np.array_equal(pareto_front(table, block=7), expected)


def test_pareto_front_duplicates_and_infeasible():
    # (0,0) and (0,1) identical and best: both stay; (1,0) infeasible dominates everything but does not count.
    z1 = [[2.0, 2.0], [9.0, 1.0]]
    z2 = [[2.0, 2.0], [9.0, 1.0]]
    z3 = [[1.0, 1.0], [0.0, 1.0]]
    table = _table(z1, z2, z3, [[True, True], [False, True]])
    assert pareto_front(table).tolist() == [[True, True], [False, False]]
    assert not pareto_front(_table(z1, z2, z3, np.zeros((2, 2)))).any()


def test_simplex_weights():
    w = simplex_weights(0.01)
    assert w.shape == (5151, 3)
    assert np.all(w >= 0)
    assert np.abs(w.sum(axis=1) - 1).max() <= 1e-12
    expected = [(k1, k2, 100 - k1 - k2) for k1 in range(100, -1, -1) for k2 in range(100 - k1, -1, -1)]
    assert np.array_equal(np.rint(w * 100).astype(int), np.array(expected))
    assert np.array_equal(w, np.array(expected) / 100)
    assert len({tuple(r) for r in w.tolist()}) == 5151
    assert w[0].tolist() == [1.0, 0.0, 0.0] and w[-1].tolist() == [0.0, 0.0, 1.0]
    assert w[1].tolist() == [0.99, 0.01, 0.0]
    assert simplex_weights(0.1).shape == (66, 3)
    assert simplex_weights(1).tolist() == [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    assert simplex_weights(0.25).shape == (15, 3)
    for bad in (0.0, -0.1, 1.5, 0.3, 0.07, float("nan"), float("inf"), "0.1", True):
        with pytest.raises(InvalidParameterError):
            simplex_weights(bad)


def _check_against_search(table, norm, weights, tol):
    wm = weight_map(table, norm, np.asarray(weights), tol)
    for r, w in enumerate(weights):
        opt = search(table, objective(table, norm, tuple(float(c) for c in w)), tol)
        assert (opt.thumb_index, opt.finger_index) == (wm.winner_thumb[r], wm.winner_finger[r]), (r, w)
    small = weight_map(table, norm, np.asarray(weights), tol, block_bytes=64)  # one triple per block
    assert np.array_equal(small.winner_thumb, wm.winner_thumb) and np.array_equal(small.winner_finger, wm.winner_finger)
    return wm


@pytest.mark.parametrize(("seed", "levels"), [(0, None), (2, 4), (5, 2)])
def test_weight_map_matches_search_on_random_tables(seed, levels):
    table = _random_table(seed, levels=levels)
    norm = normalisation(table)
    grid = simplex_weights(0.01)
    rng = np.random.default_rng(seed)
    sample = grid[np.sort(rng.choice(len(grid), size=200, replace=False))]
    for tol in (1e-12, 0.0, 1e-3):
        _check_against_search(table, norm, sample, tol)
        _check_against_search(table, norm, PAPER, tol)
    full = weight_map(table, norm, grid)
    assert np.array_equal(full.weights, grid)
    assert not full.winner_thumb.flags.writeable


def test_weight_map_exact_at_the_tolerance_boundary():
    """A pair exactly at, or one ulp either side of, the tie threshold is decided as search decides."""
    norm = Normalisation(z_m=1.0, z_w=1.0, z_s=1.0, max_z2w=0.5, max_z2o=0.5, feasible_pairs=2)
    for tol in (1e-12, 1e-9, 0.0):
        thr = 1.0 - tol * 1.0
        for v in (np.nextafter(thr, -np.inf), thr, np.nextafter(thr, np.inf)):
            table = _table([[v, 1.0]], [[0.0, 0.0]], [[0.0, 0.0]], [[True, True]])
            wm = _check_against_search(table, norm, [(1.0, 0.0, 0.0), (0.5, 0.5, 0.0)], tol)
            assert wm.winner_finger[0] == (0 if v >= thr else 1)


def _winner_for(wm, weights):
    """The winner of the grid triple nearest to ``weights``."""
    r = int(np.argmin(((wm.weights - np.asarray(weights, dtype=np.float64)) ** 2).sum(axis=1)))
    return int(wm.winner_thumb[r]), int(wm.winner_finger[r])


def test_regions_and_winners():
    table = _random_table(7, levels=5)
    grid = simplex_weights(0.02)
    wm = weight_map(table, normalisation(table), grid)
    regions = wm.regions()
    assert sum(r.count for r in regions) == len(grid)
    assert sum(r.share for r in regions) == pytest.approx(1.0, abs=1e-12)
    counts = Counter(zip(wm.winner_thumb.tolist(), wm.winner_finger.tolist()))
    assert {(r.thumb_index, r.finger_index): r.count for r in regions} == dict(counts)
    keys = [(-r.share, r.thumb_index, r.finger_index) for r in regions]
    assert keys == sorted(keys)
    for r in regions:
        won = grid[(wm.winner_thumb == r.thumb_index) & (wm.winner_finger == r.finger_index)]
        assert r.weight_min == tuple(won.min(axis=0)) and r.weight_max == tuple(won.max(axis=0))
        assert np.allclose(r.centroid, won.mean(axis=0))
        assert r.thumb == table.thumb[r.thumb_index] and r.finger == table.finger[r.finger_index]
        assert r.share == r.count / len(grid) and r.cases == ()
    # equal shares: ordered by (thumb_index, finger_index); each simplex vertex wins its term's best pair
    small = _table([[1.0, 1.0], [1.0, 5.0]], [[1.0, 5.0], [1.0, 1.0]], [[5.0, 5.0], [0.5, 5.0]], np.ones((2, 2)))
    vertices = weight_map(small, normalisation(small), simplex_weights(1.0)).regions()
    assert [(r.thumb_index, r.finger_index, r.count) for r in vertices] == [(0, 1, 1), (1, 0, 1), (1, 1, 1)]
    assert [r.centroid for r in vertices] == [(0.0, 1.0, 0.0), (0.0, 0.0, 1.0), (1.0, 0.0, 0.0)]
    top = regions[0]
    named = wm.regions(cases={"a": (top.thumb_index, top.finger_index), "b": (-1, -1)})
    assert named[0].cases == ("a",) and all(r.cases == () for r in named[1:])
    for row in (0, 17, len(grid) - 1):
        expected = (wm.winner_thumb[row], wm.winner_finger[row])
        assert _winner_for(wm, tuple(grid[row])) == expected
        assert _winner_for(wm, tuple(grid[row] + 1e-4)) == expected


def _direct_counterexamples(wm, table):
    ok = table.feasible
    best = {"z1": table.z1[ok].max(), "z2": table.z2[ok].max(), "z3": table.z3[ok].min()}
    out = {"z1": 0, "z2": 0, "z3": 0}
    for w, i, j in zip(wm.weights.tolist(), wm.winner_thumb.tolist(), wm.winner_finger.tolist()):
        for k, name in enumerate(("z1", "z2", "z3")):
            if w[k] >= 0.5 and table.term(name)[i, j] != best[name]:
                out[name] += 1
    return out


def test_heavy_weight_counterexamples_on_random_table():
    table = _random_table(11)
    wm = weight_map(table, normalisation(table), simplex_weights(0.01))
    got = heavy_weight_counterexamples(wm, table)
    assert got == _direct_counterexamples(wm, table)
    assert sum(got.values()) > 0
    with pytest.raises(InvalidParameterError):
        heavy_weight_counterexamples(wm, table.subset([0, 1], [0, 1]))


# --- the reduced study ------------------------------------------------------------


@pytest.fixture(scope="module")
def reduced():
    result = run_study(StudyConfig.from_toml(REDUCED_TOML), executor="serial", quiet=True)
    table = result.design_pairs
    t0 = time.perf_counter()
    wm = weight_map(table, result.normalisation, simplex_weights(0.01), result.config.tie_tolerance)
    seconds = time.perf_counter() - t0
    print(f"weight_map: {len(wm.weights)} triples x {int(table.feasible.sum())} feasible pairs in {seconds:.3f} s")
    return result, table, wm


def test_reduced_weight_map_matches_search(reduced):
    result, table, wm = reduced
    tol, norm = result.config.tie_tolerance, result.normalisation
    rng = np.random.default_rng(0)
    rows = np.sort(rng.choice(len(wm.weights), size=200, replace=False))
    for r in rows:
        opt = search(table, objective(table, norm, tuple(wm.weights[r].tolist())), tol)
        assert (opt.thumb_index, opt.finger_index) == (wm.winner_thumb[r], wm.winner_finger[r])
    # the paper's seven cases, in one call, equal the study's own optima
    cases = weight_map(table, norm, np.array([c.weights for c in result.config.cases]), tol)
    for r, c in enumerate(result.config.cases):
        opt = result.optima[c.name]
        assert (opt.thumb_index, opt.finger_index) == (cases.winner_thumb[r], cases.winner_finger[r])
    _check_against_search(table, norm, PAPER, tol)


def test_reduced_regions_and_pareto(reduced):
    result, table, wm = reduced
    regions = wm.regions({c: (o.thumb_index, o.finger_index) for c, o in result.optima.items()})
    assert sum(r.count for r in regions) == len(wm.weights) == 5151
    assert sum(r.share for r in regions) == pytest.approx(1.0, abs=1e-12)
    assert sorted(c for r in regions for c in r.cases) <= sorted(result.optima)
    front = pareto_front(table)
    assert np.array_equal(front, _brute_front(table))
    positive = (wm.weights > 0).all(axis=1)
    assert positive.sum() == 4851  # k1, k2, k3 >= 1: C(99, 2)
    assert front[wm.winner_thumb[positive], wm.winner_finger[positive]].all()
    for r in regions:
        assert table.feasible[r.thumb_index, r.finger_index]


def test_reduced_heavy_weight_counterexamples(reduced):
    _, table, wm = reduced
    got = heavy_weight_counterexamples(wm, table)
    assert got == _direct_counterexamples(wm, table)
    assert set(got) == {"z1", "z2", "z3"}
    assert all(0 <= v <= (wm.weights >= 0.5).sum() for v in got.values())


def test_vertices_of_the_simplex_win_their_term(reduced):
    """Weight (1, 0, 0) wins a pair of best z1, (0, 1, 0) of best z2, (0, 0, 1) of best z3."""
    _, table, wm = reduced
    ok = table.feasible
    for triple, term, best in [((1, 0, 0), "z1", np.max), ((0, 1, 0), "z2", np.max), ((0, 0, 1), "z3", np.min)]:
        i, j = _winner_for(wm, triple)
        assert table.term(term)[i, j] == best(table.term(term)[ok])
