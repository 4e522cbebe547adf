"""Opposition-aware dexterity in the study: opposable overlaps, z2p, the overlap term and the c4 weight (issue 15)."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest
from study_utils import REDUCED_TOML, read_csv

from hand_design.cli import main
from hand_design.exceptions import ConfigError, InvalidParameterError, NoFeasiblePairError
from hand_design.orientation import opposable_count, opposing_masks, reachability
from hand_design.params import FINGER_NAMES
from hand_design.sampling import Sampling
from hand_design.study.cache import DesignCache
from hand_design.study.config import StudyConfig
from hand_design.study.opposable import ThumbReach, opposable_matrix
from hand_design.study.optimise_config import OptimiseConfig
from hand_design.study.outputs import write_outputs
from hand_design.study.outputs.summary import summary
from hand_design.study.pairs import PairTable, normalisation, objective, pair_table, search
from hand_design.study.pareto import pareto_front, simplex_weights, weight_map
from hand_design.study.run import run_study
from hand_design.study.weight_cases import WeightCase
from hand_design.voxels import VoxelSet

EXTRA_CASES = (WeightCase("z", 0.2, 0.3, 0.1, 0.4), WeightCase("p", 0.0, 0.0, 0.0, 1.0))


@pytest.fixture(scope="module")
def reduced(tmp_path_factory):
    """The reduced study (with masks, 64 bins), its cache and outputs, plus two cases with c4."""
    out = tmp_path_factory.mktemp("opposition")
    config = StudyConfig.from_toml(REDUCED_TOML)
    config = replace(config, cases=config.cases + EXTRA_CASES)
    result = run_study(config, cache=DesignCache(out / "cache"), executor="serial", quiet=True)
    write_outputs(result, out)
    return result, out


@pytest.fixture(scope="module")
def no_bins(tmp_path_factory):
    """The reduced study without orientation bins (the paper's metrics only)."""
    out = tmp_path_factory.mktemp("no_bins")
    base = StudyConfig.from_toml(REDUCED_TOML)
    config = replace(base, metrics=replace(base.metrics, bins=0))
    result = run_study(config, cache=DesignCache(out / "cache"), executor="serial", quiet=True)
    write_outputs(result, out)
    return result, out


def _sets(result, finger):
    return [t.voxels for t in result.thumb], [fd[finger].voxels for fd in result.fingers]


# ---------------------------------------------------------------------- the opposable overlaps
def test_opposable_is_at_most_the_overlap(reduced):
    """Every pair of the reduced study: 0 <= opposable <= overlap per finger, and z2p <= z2o."""
    t = reduced[0].pairs
    assert t.has_opposition
    for f in FINGER_NAMES:
        assert (t.opposable[f] >= 0).all() and (t.opposable[f] <= t.overlaps[f]).all()
    assert (t.z2p <= t.z2o).all()
    assert (t.z2p > 0).any() and (t.z2p < t.z2o).any()  # the test says something: some, not all, oppose


def test_opposition_of_180_degrees_makes_every_overlap_opposable(reduced):
    """At theta = 180 deg every pair of directions opposes (at least 0 deg apart): opposable == overlap exactly."""
    result = reduced[0]
    table = pair_table(result.thumb, result.fingers, opposition=math.pi)
    for f in FINGER_NAMES:
        assert np.array_equal(table.opposable[f], table.overlaps[f])
    assert np.array_equal(table.z2p, table.z2o)
    # and at 0 deg only exactly antipodal bin centres oppose: fewer
    narrow = pair_table(result.thumb, result.fingers, opposition=0.0)
    assert (narrow.z2p <= result.pairs.z2p).all()


def test_pair_table_matrices_equal_per_pair_opposable_count(reduced):
    """The table's opposable matrices are opposable_count of each pair, called pair by pair."""
    result = reduced[0]
    opp = opposing_masks(result.config.metrics.bins, result.config.metrics.opposition)
    d3 = result.config.metrics.voxel_size**3
    for f in FINGER_NAMES:
        thumbs, fingers = _sets(result, f)
        want = np.array([[opposable_count(a, b, opp) for b in fingers] for a in thumbs], dtype=np.int64)
        assert np.array_equal(result.pairs.opposable[f], want * d3)
        assert np.array_equal(opposable_matrix(thumbs, fingers, opp, block_bytes=1), want)  # one thumb per block


def _random_sets(rng, n, bins, universe=400, density=0.3, empty=()):
    words = (bins + 63) // 64
    out = []
    for i in range(n):
        keys = np.sort(rng.choice(universe, size=0 if i in empty else int(universe * density), replace=False))
        masks = rng.integers(0, 2**63, size=(len(keys), words), dtype=np.int64).astype(np.uint64)
        masks &= rng.integers(0, 2**63, size=masks.shape, dtype=np.int64).astype(np.uint64)  # sparser bins
        if bins % 64:
            masks[:, -1] &= np.uint64((1 << (bins % 64)) - 1)
        out.append(VoxelSet(keys.astype(np.int64), 0.05, orientations=masks, bins=bins))
    return out


@pytest.mark.parametrize("bins", [16, 64, 100, 128])
def test_opposable_matrix_equals_opposable_count_per_pair_on_random_sets(bins):
    """Random masks of 1 and 2 words, empty sets among them: the matrix of orientation.opposable_count per pair."""
    rng = np.random.default_rng(bins)
    thumbs = _random_sets(rng, 7, bins, empty=(2,))
    fingers = _random_sets(rng, 5, bins, empty=(0,))
    for theta in (0.3, 1.0, math.pi):
        opp = opposing_masks(bins, theta)
        want = np.array([[opposable_count(a, b, opp) for b in fingers] for a in thumbs], dtype=np.int64)
        assert np.array_equal(opposable_matrix(thumbs, fingers, opp), want)
        within = np.unique(np.concatenate([s.keys for s in fingers]))
        assert np.array_equal(opposable_matrix(ThumbReach.of(thumbs, opp, within), fingers, opp), want)
    assert opposable_matrix([], fingers, opp).shape == (0, 5)
    assert opposable_matrix(thumbs, [], opp).shape == (7, 0)


def test_fast_reachability_index_is_the_mean_bin_fraction(reduced):
    """ChainMetrics.reachability_index (numpy's bit count) is the mean of orientation.reachability exactly."""
    result = reduced[0]
    for m in (*result.thumb, *(fd[f] for fd in result.fingers for f in FINGER_NAMES)):
        assert m.reachability_index == float(reachability(m.voxels.orientations, m.voxels.bins).mean())


def test_opposable_matrix_needs_masks():
    plain = [VoxelSet(np.arange(3, dtype=np.int64), 0.05)]
    with pytest.raises(InvalidParameterError, match="orientation masks"):
        opposable_matrix(plain, plain, opposing_masks(64, 0.5))


# ---------------------------------------------------------------------- without masks
def test_without_masks_z2p_is_nan_and_everything_else_works(no_bins):
    """orientation_bins = 0: opposable and z2p are NaN, written empty / null; the study runs and writes."""
    result, out = no_bins
    t = result.pairs
    assert not t.has_opposition
    assert np.isnan(t.z2p).all() and all(np.isnan(t.opposable[f]).all() for f in FINGER_NAMES)
    assert math.isnan(result.normalisation.z_p)
    assert set(result.optima_by_overlap) == {"z2o"}
    s = json.loads((out / "summary.json").read_text())
    assert s["z2p_replaces_z2o"] is None and s["normalisation"]["z_p"] is None
    assert s["cases"]["1"]["z2p"] is None and s["cases"]["1"]["opposable_ratio"] is None
    assert s["settings"]["orientation_bins"] == 0
    rows = read_csv(out / "pairs.csv")
    assert {r["z2p"] for r in rows} == {""} and {r["opposable_index"] for r in rows} == {""}
    assert {r["reachability_index"] for r in read_csv(out / "designs.csv")} == {""}
    assert "z2p replaces z2o" not in (out / "report.md").read_text()


def test_overlap_term_z2o_gives_the_same_optima_as_without_masks(reduced, no_bins):
    """The paper's objective is untouched by the masks: optima, objectives, front and weight map are bit-identical."""
    with_masks, without = reduced[0], no_bins[0]
    n1, n0 = with_masks.normalisation, without.normalisation
    assert (n1.z_m, n1.z_w, n1.z_s, n1.max_z2w, n1.max_z2o) == (n0.z_m, n0.z_w, n0.z_s, n0.max_z2w, n0.max_z2o)
    for c in without.config.cases:
        a, b = with_masks.optima[c.name], without.optima[c.name]
        assert (a.thumb_index, a.finger_index, a.thumb, a.finger, a.ties) == (
            b.thumb_index, b.finger_index, b.thumb, b.finger, b.ties,
        )  # fmt: skip
        assert a.objective == b.objective and dict(a.terms) == dict(b.terms)
        assert with_masks.objectives[c.name].tobytes() == without.objectives[c.name].tobytes()
    assert np.array_equal(with_masks.pareto, without.pareto)
    assert np.array_equal(with_masks.weight_map.winner_thumb, without.weight_map.winner_thumb)
    assert np.array_equal(with_masks.weight_map.winner_finger, without.weight_map.winner_finger)
    # the written tables: the columns both runs have are byte for byte the same
    for name, extra in (("pairs.csv", 5), ("designs.csv", 1)):
        cut = [
            [",".join(line.split(",")[:-extra]) for line in (d / name).read_text().splitlines()]
            for d in (reduced[1], no_bins[1])
        ]
        a = cut[0] if name == "designs.csv" else _drop_cases(cut[0], ("z", "p"))
        assert a == cut[1]


def _drop_cases(lines, names):
    header = lines[0].split(",")
    keep = [i for i, h in enumerate(header) if h not in {f"f_case_{n}" for n in names}]
    return [",".join(line.split(",")[i] for i in keep) for line in lines]


# ---------------------------------------------------------------------- the objective
def _independent(table: PairTable, norm_rows, norm_cols, weights, term):
    """``f`` from the table's arrays by the formula, with numpy only."""
    ix = np.ix_(norm_rows, norm_cols)
    ok = table.feasible[ix]
    z2o, z2p, z2w = table.z2o, table.z2p, table.z2w
    over = z2o if term == "z2o" else z2p
    z_m = table.z1[ix][ok].max()
    z_w = z2w[ix][ok].max() + over[ix][ok].max()
    z_s = table.z3[ix][ok].max()
    z_p = z2p[ix][ok].max()
    c1, c2, c3, c4 = (*weights, 0.0)[:4]
    f = c1 * table.z1 / z_m + c2 * (0.5 * z2w + 0.5 * over) / z_w - c3 * table.z3 / z_s
    if c4:
        f = f + c4 * z2p / z_p
    return np.where(table.feasible, f, np.nan)


@pytest.mark.parametrize("term", ["z2o", "z2p"])
def test_z2p_objective_and_c4_match_the_formula(reduced, term):
    """Both overlap terms and the c4 weight: objective() and the search agree with the formula over the table."""
    result = reduced[0]
    table = result.pairs.with_overlap_term(term)
    assert np.array_equal(table.z2, 0.5 * table.z2w + 0.5 * (table.z2o if term == "z2o" else table.z2p))
    norm = normalisation(table.subset(result.norm_rows, result.norm_cols))
    assert norm.overlap_term == term
    rows, cols = np.asarray(result.design_rows), np.asarray(result.design_cols)
    for c in result.config.cases:
        want = _independent(table, np.asarray(result.norm_rows), np.asarray(result.norm_cols), c.all_weights, term)
        got = objective(table, norm, c.all_weights)
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-15)
        assert np.array_equal(np.isnan(got), ~table.feasible)
        design = want[np.ix_(rows, cols)]
        i, j = np.unravel_index(np.nanargmax(design), design.shape)
        opt = result.optima_by_overlap[term][c.name]
        assert (opt.thumb_index, opt.finger_index) == (i, j)
        assert opt.z2p == table.z2p[rows[i], cols[j]]
    if term == result.config.overlap_term:
        for c in result.config.cases:
            np.testing.assert_array_equal(result.objectives[c.name], objective(table, norm, c.all_weights))


def test_c4_needs_a_nonzero_z_p():
    """c4 > 0 with z_p = 0 (no opposable overlap) or NaN (no masks) is a NoFeasiblePairError saying why."""
    ones = np.ones((2, 2))
    base = dict(thumb=((1.0,), (2.0,)), finger=((1.0,), (2.0,)), overlaps={f: ones for f in FINGER_NAMES},
                z1=ones, z2w=ones, z2o=ones, z2=ones, z3=ones, feasible=ones.astype(bool))  # fmt: skip
    zero = PairTable(**base, z2p=np.zeros((2, 2)), opposable={f: np.zeros((2, 2)) for f in FINGER_NAMES})
    norm = normalisation(zero)
    assert norm.z_p == 0
    objective(zero, norm, (1.0, 0.0, 0.0, 0.0))  # c4 = 0 drops the term
    with pytest.raises(NoFeasiblePairError, match="z_p is 0"):
        objective(zero, norm, (1.0, 0.0, 0.0, 0.5))
    nan = PairTable(**base)
    assert np.isnan(nan.z2p).all()
    with pytest.raises(NoFeasiblePairError, match=r"z_p is NaN.*orientation_bins"):
        objective(nan, normalisation(nan), (0.0, 0.0, 0.0, 1.0))
    with pytest.raises(NoFeasiblePairError, match=r"z_w is NaN.*z2p replaces z2o"):
        t = nan.with_overlap_term("z2p")
        objective(t, normalisation(t), (0.0, 1.0, 0.0))
    with pytest.raises(InvalidParameterError, match="overlap term"):
        objective(nan.with_overlap_term("z2p"), normalisation(nan), (1.0, 1.0, 1.0))
    with pytest.raises(InvalidParameterError, match="3 numbers"):
        objective(nan, normalisation(nan), (1.0, 1.0))


def test_pareto_front_and_weight_map_follow_the_overlap_term(reduced):
    """On a z2p table both use z2 = 0.5 z2w + 0.5 z2p: the map's winners are search()'s, the front is z2p's."""
    result = reduced[0]
    table = result.pairs.with_overlap_term("z2p").subset(result.design_rows, result.design_cols)
    norm = result.normalisation_by_overlap["z2p"]
    weights = simplex_weights(0.1)
    wm = weight_map(table, norm, weights)
    for k, w in enumerate(weights):
        opt = search(table, objective(table, norm, tuple(w)))
        assert (opt.thumb_index, opt.finger_index) == (wm.winner_thumb[k], wm.winner_finger[k])
    front = pareto_front(table, rtol=0)
    z = np.stack([table.z1, 0.5 * table.z2w + 0.5 * table.z2p, -table.z3], axis=-1)[table.feasible]
    want = np.zeros(table.z1.shape, dtype=bool)
    for (i, j), p in zip(np.argwhere(table.feasible), z):  # brute force, exact: non-dominated on (z1, z2, -z3)
        want[i, j] = not (np.all(z >= p, axis=1) & np.any(z > p, axis=1)).any()
    assert np.array_equal(front, want)
    paper = pareto_front(result.pairs.subset(result.design_rows, result.design_cols), rtol=0)
    assert not np.array_equal(front, paper)  # the front did change with the term


# ---------------------------------------------------------------------- outputs
def test_outputs_carry_the_opposable_columns_and_sections(reduced):
    result, out = reduced
    header = (out / "pairs.csv").read_text().splitlines()[0].split(",")
    cases = [f"f_case_{c.name}" for c in result.config.cases]
    assert header[-5:] == [*(f"opposable_{f}" for f in FINGER_NAMES), "z2p"]
    assert header[-5 - len(cases) : -5] == cases  # existing columns keep their positions
    rows = read_csv(out / "pairs.csv")
    k = 0
    for i in range(len(result.pairs.thumb)):
        for j in range(len(result.pairs.finger)):
            assert float(rows[k]["z2p"]) == result.pairs.z2p[i, j]
            k += 1
    designs = read_csv(out / "designs.csv")
    assert list(designs[0])[-1] == "reachability_index"
    assert float(designs[0]["reachability_index"]) == result.thumb[0].reachability_index
    assert all(0 < float(r["reachability_index"]) <= 1 for r in designs)
    s = json.loads((out / "summary.json").read_text())
    for c in result.config.cases:
        case = s["cases"][c.name]
        opt = result.optima[c.name]
        assert case["z2p"] == opt.z2p and case["opposable"] == dict(opt.opposable)
        assert case["opposable_ratio"] == pytest.approx(opt.z2p / opt.terms["z2o"], rel=1e-12)
        assert case["weights"] == (list(c.all_weights) if c.c4 else list(c.weights))
    alt = s["z2p_replaces_z2o"]
    assert set(alt["cases"]) == {c.name for c in result.config.cases}
    for name, case in alt["cases"].items():
        new, old = result.optima_by_overlap["z2p"][name], result.optima_by_overlap["z2o"][name]
        assert case["thumb"] == list(new.thumb) and case["finger"] == list(new.finger)
        assert case["differs"] == ((new.thumb_index, new.finger_index) != (old.thumb_index, old.finger_index))
        assert case["z2o_optimum"]["thumb"] == list(old.thumb)
    assert s["normalisation"]["z_p"] == result.normalisation.z_p
    report = (out / "report.md").read_text()
    assert "## Opposable overlap: z2p replaces z2o" in report
    assert "c4·z2p/z_p" in report


def test_parquet_tables_carry_the_new_columns(reduced):
    """designs.parquet and pairs.parquet: the same new columns as the CSV tables, as float64."""
    pq = pytest.importorskip("pyarrow.parquet")
    import io

    from hand_design.study.outputs.tables import write_designs_parquet, write_pairs_parquet

    result = reduced[0]
    buf = io.BytesIO()
    write_pairs_parquet(result, buf)
    pairs = pq.read_table(io.BytesIO(buf.getvalue()))
    assert pairs.column_names[-5:] == [*(f"opposable_{f}" for f in FINGER_NAMES), "z2p"]
    assert str(pairs.schema.field("z2p").type) == "double"
    assert np.array_equal(pairs.column("z2p").to_numpy(), result.pairs.z2p.ravel())
    buf = io.BytesIO()
    write_designs_parquet(result, buf)
    designs = pq.read_table(io.BytesIO(buf.getvalue()))
    assert designs.column_names[-1] == "reachability_index"
    assert designs.column("reachability_index").to_numpy()[0] == result.thumb[0].reachability_index


def test_a_z2p_study_replaces_z2o(reduced):
    """overlap_term = "z2p": the optima are those of the z2p objective; the section compares with z2o."""
    result = reduced[0]
    config = replace(result.config, overlap_term="z2p")
    again = run_study(config, cache=DesignCache(reduced[1] / "cache"), executor="serial", quiet=True)
    assert again.stats.computed == 0  # the overlap term is no chain metric: every design from the cache
    assert again.pairs.overlap_term == "z2p" and again.normalisation.overlap_term == "z2p"
    assert again.normalisation.z_w == again.normalisation.max_z2w + again.normalisation.z_p
    for c in config.cases:
        a, b = again.optima[c.name], result.optima_by_overlap["z2p"][c.name]
        assert (a.thumb_index, a.finger_index, a.objective) == (b.thumb_index, b.finger_index, b.objective)
        o, p = result.optima_by_overlap["z2o"][c.name], again.optima_by_overlap["z2o"][c.name]
        assert (p.thumb_index, p.finger_index, p.objective) == (o.thumb_index, o.finger_index, o.objective)
    assert summary(again)["settings"]["overlap_term"] == "z2p"


# ---------------------------------------------------------------------- configuration and CLI
def test_toml_round_trip_of_the_new_keys():
    text = (
        '[search]\noverlap_term = "z2p"\n[sampling]\norientation_bins = 32\nopposition_deg = 45\n'
        "[cases]\na = [0.5, 0.2, 0.1, 0.2]\nb = [1, 0, 0]\n"
    )
    c = StudyConfig.from_toml(text)
    assert c.overlap_term == "z2p" and c.metrics.bins == 32
    assert c.metrics.opposition == pytest.approx(math.radians(45))
    assert c.case("a").all_weights == (0.5, 0.2, 0.1, 0.2) and c.case("b").c4 == 0
    assert StudyConfig.from_toml(c.to_toml()) == c
    assert "a = [0.5, 0.2, 0.1, 0.2]" in c.to_toml() and "b = [1.0, 0.0, 0.0]" in c.to_toml()
    assert StudyConfig().to_dict()["search"]["overlap_term"] == "z2o"


@pytest.mark.parametrize(
    ("text", "key"),
    [
        ('[search]\noverlap_term = "z3"', "search.overlap_term"),
        ("[search]\noverlap_term = 2", "search.overlap_term"),
        ("[cases]\nx = [1, 0]", "cases.x"),
        ("[cases]\nx = [1, 0, 0, 0, 1]", "cases.x"),
        ("[cases]\nx = [1, 0, 0, -1]", "cases.x"),
        ("[sampling]\norientation_bins = 1", "sampling.orientation_bins"),
        ("[sampling]\norientation_bins = 64.5", "sampling.orientation_bins"),
        ("[sampling]\norientation_bins = 2000", "sampling.orientation_bins"),
        ('[sampling]\norientation_bins = "64"', "sampling.orientation_bins"),
        ("[sampling]\nopposition_deg = 181", "sampling.opposition_deg"),
        ("[sampling]\nopposition_deg = -1", "sampling.opposition_deg"),
        ('[sampling]\norientation_bins = 0\n[search]\noverlap_term = "z2p"', "search.overlap_term"),
        ("[sampling]\norientation_bins = 0\n[cases]\nx = [1, 1, 1, 1]", "cases.x"),
    ],
)
def test_toml_errors_name_the_key(text, key):
    with pytest.raises(ConfigError) as err:
        StudyConfig.from_toml(text)
    assert err.value.key == key or f"'{key}'" in str(err.value)


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--weights", "1", "2"], "--weights"),
        (["--weights", "1", "0", "0", "0", "1"], "--weights"),
        (["--weights", "1", "0", "0", "x"], "--weights"),
        (["--weights", "0", "0", "0", "0"], "--weights"),
        (["--weights", "1", "0", "0", "-1"], "--weights"),
    ],
)
def test_cli_weight_errors_name_the_flag(args, needle, capsys):
    assert main(["reproduce", "--print-config", *args]) == 2
    assert needle in capsys.readouterr().err


def test_cli_weights_and_overlap_term(tmp_path, capsys):
    assert main(["reproduce", "--print-config", "--weights", "1", "0", "0", "0.5", "--overlap-term", "z2p"]) == 0
    c = StudyConfig.from_toml(capsys.readouterr().out)
    assert c.overlap_term == "z2p" and c.case("8").all_weights == (1.0, 0.0, 0.0, 0.5)
    with pytest.raises(SystemExit):
        main(["reproduce", "--print-config", "--overlap-term", "z3"])
    capsys.readouterr()
    cfg = tmp_path / "nobins.toml"
    cfg.write_text("[sampling]\norientation_bins = 0\n")
    assert main(["reproduce", "--config", str(cfg), "--print-config", "--overlap-term", "z2p"]) == 2
    assert "--overlap-term z2p needs orientation bins" in capsys.readouterr().err
    assert main(["reproduce", "--config", str(cfg), "--print-config", "--weights", "1", "1", "1", "1"]) == 2
    assert "--weights with C4" in capsys.readouterr().err
    assert main(["reproduce", "--config", str(cfg), "--print-config", "--weights", "1", "1", "1", "0"]) == 0


def test_weight_case_c4_defaults_to_zero():
    c = WeightCase("x", 0.1, 0.2, 0.3)
    assert c.c4 == 0 and c.weights == (0.1, 0.2, 0.3) and c.all_weights == (0.1, 0.2, 0.3, 0.0)
    assert WeightCase("y", 0, 0, 0, 1).listed == [0.0, 0.0, 0.0, 1.0]
    with pytest.raises(InvalidParameterError):
        WeightCase("x", 0, 0, 0, 0)
    with pytest.raises(InvalidParameterError):
        WeightCase("x", 1, 0, 0, math.nan)


# ---------------------------------------------------------------------- optimise
def test_optimise_config_paper_round_trip_and_the_new_keys():
    paper = OptimiseConfig.paper()
    again = OptimiseConfig.from_toml(paper.to_toml())
    assert again == paper and again.objective.overlap_term == "z2o"
    text = paper.to_toml().replace('overlap_term = "z2o"', 'overlap_term = "z2p"')
    both = OptimiseConfig.from_toml(text)  # [search] and [objective] both say z2p
    assert both.objective.overlap_term == both.study.overlap_term == "z2p"
    assert OptimiseConfig.from_toml(both.to_toml()) == both
    # [objective] alone sets the study's term; four weights; z2p as an NSGA-II objective
    lines = [ln for ln in paper.to_toml().splitlines() if not ln.startswith(("overlap_term", "case =", "weights ="))]
    text = (
        "\n".join(lines)
        .replace("[objective]", '[objective]\noverlap_term = "z2p"\nweights = [0.3, 0.3, 0.2, 0.2]')
        .replace('objectives = ["z1", "z2", "z3"]', 'objectives = ["z1", "z2p", "z3"]')
    )
    own = OptimiseConfig.from_toml(text)
    assert own.study.overlap_term == "z2p" and own.objective.weights == (0.3, 0.3, 0.2, 0.2)
    assert own.objective.objectives == ("z1", "z2p", "z3")
    assert OptimiseConfig.from_toml(own.to_toml()) == own


@pytest.mark.parametrize(
    ("edit", "key"),
    [
        (('overlap_term = "z2o"\nobjectives', 'overlap_term = "z2p"\nobjectives'), "objective.overlap_term"),
        (('overlap_term = "z2o"\nobjectives', 'overlap_term = "z9"\nobjectives'), "objective.overlap_term"),
        (("weights = [0.33, 0.33, 0.33]", "weights = [0.33, 0.33]"), "objective.weights"),
        (('objectives = ["z1", "z2", "z3"]', 'objectives = ["z1", "z2q"]'), "objective term"),
    ],
)
def test_optimise_config_errors_name_the_key(edit, key):
    text = OptimiseConfig.paper().to_toml().replace('case = "1"\n', "").replace(*edit)
    with pytest.raises(Exception) as err:
        OptimiseConfig.from_toml(text)
    assert key in str(err.value)


def test_optimise_without_bins_rejects_z2p():
    text = OptimiseConfig.paper().to_toml().replace("orientation_bins = 64", "orientation_bins = 0")
    OptimiseConfig.from_toml(text)
    for a, b, key in (
        ('overlap_term = "z2o"\nobjectives', 'overlap_term = "z2p"\nobjectives', "objective.overlap_term"),
        ('objectives = ["z1", "z2", "z3"]', 'objectives = ["z1", "z2p"]', "objective.objectives"),
        ("weights = [0.33, 0.33, 0.33]", "weights = [0.33, 0.33, 0.33, 0.1]", "objective.weights"),
    ):
        with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
            OptimiseConfig.from_toml(text.replace('case = "1"\n', "").replace(a, b))


def _small_space_toml(extra_objective: str) -> str:
    return (
        REDUCED_TOML
        + '\n[optimiser]\nmethod = "exhaustive"\n'
        + '[objective]\nfinger_terms = "index"\n'
        + extra_objective
        + '\n[normalisation]\nmethod = "sample"\nsamples = 8\n'
        + '[[variable]]\nname = "index_roll"\nlower_deg = 0\nupper_deg = 20\nstep_deg = 10\n'
        + '[[variable]]\nname = "thumb_roll"\nlower_deg = 0\nupper_deg = 10\nstep_deg = 10\n'
    )


def test_optimise_evaluations_carry_z2p_and_the_objective_uses_it(tmp_path):
    """An exhaustive search with z2p replacing z2o and a c4 weight: evaluations.csv and the objective formula."""
    from hand_design.study.optimise import run_optimise
    from hand_design.study.optimise_evaluator import term_value
    from hand_design.study.outputs.optimise import evaluations_csv
    from hand_design.study.outputs.optimise import summary as opt_summary

    text = _small_space_toml('overlap_term = "z2p"\nweights = [0.3, 0.3, 0.2, 0.2]\nobjectives = ["z1", "z2p", "z3"]')
    config = OptimiseConfig.from_toml(text)
    result = run_optimise(config, cache=DesignCache(tmp_path / "cache"), executor="serial", quiet=True)
    n = result.normalisation.values
    assert n.overlap_term == "z2p" and n.z_p > 0 and n.z_w == n.max_z2w + n.z_p
    for e in result.evaluations:
        assert not math.isnan(e.terms.z2p)
        if e.feasible:
            c1, c2, c3, c4 = config.objective.weights
            z2 = 0.5 * e.terms.z2w + 0.5 * e.terms.z2p
            f = c1 * e.terms.z1 / n.z_m + c2 * z2 / n.z_w - c3 * e.terms.z3 / n.z_s + c4 * e.terms.z2p / n.z_p
            assert e.objective == pytest.approx(f, rel=1e-12)
            assert term_value(e.terms, "z2", "z2p") == z2
    rows = evaluations_csv(result).splitlines()
    header = rows[0].split(",")
    assert header[-5:] == [*(f"opposable_{f}" for f in FINGER_NAMES), "z2p"]
    first = dict(zip(header, rows[1].split(",")))
    assert float(first["z2p"]) == result.evaluations[0].terms.z2p
    s = opt_summary(result, None)
    assert s["overlap_term"] == "z2p" and s["best"]["z2p"] == result.best.terms.z2p
    assert s["weights"] == [0.3, 0.3, 0.2, 0.2] and s["normalisation"]["z_p"] == n.z_p
    assert result.front  # exhaustive: a front on (z1, z2p, z3)


def test_metric_settings_opposition_reaches_the_pair_terms(reduced):
    """pair_table's opposition angle is the study's: a study at 60 deg gives z2p of opposing_masks(64, 60 deg)."""
    result = reduced[0]
    wide = pair_table(result.thumb, result.fingers, opposition=math.radians(60))
    assert (wide.z2p >= result.pairs.z2p).all() and (wide.z2p > result.pairs.z2p).any()
    assert Sampling.paper().opposition == result.config.metrics.opposition


# ---------------------------------------------------------------------- paper scale
@pytest.mark.slow
def test_paper_scale_opposable_and_z2p_optima(tmp_path_factory):
    """The paper's study: opposable <= overlap on all 1,296 design pairs; the z2p-replaces-z2o optima, listed."""
    out = tmp_path_factory.mktemp("paper_opposition")
    result = run_study(StudyConfig(), cache=DesignCache(out / "cache"), quiet=True)
    d = result.design_pairs
    assert d.z1.size == 1296
    for f in FINGER_NAMES:
        assert (d.opposable[f] <= d.overlaps[f]).all()
    assert (result.pairs.z2p <= result.pairs.z2o).all()
    s = summary(result)
    alt = s["z2p_replaces_z2o"]
    assert set(alt["cases"]) == {str(i) for i in range(1, 8)}
    for name, case in alt["cases"].items():
        old = case["z2o_optimum"]
        print(
            f"case {name}: z2o {old['thumb']} {old['finger']} -> z2p {case['thumb']} {case['finger']} "
            f"(differs: {case['differs']}, z2p/z2o {case['opposable_ratio']:.3f})"
        )
        opt = result.optima_by_overlap["z2p"][name]
        assert case["thumb"][0] >= case["thumb"][1] >= case["thumb"][2]
        assert opt.objective == np.nanmax(
            objective(result.pairs.with_overlap_term("z2p"), result.normalisation_by_overlap["z2p"],
                      StudyConfig().case(name).all_weights)[np.ix_(result.design_rows, result.design_cols)]
        )  # fmt: skip
