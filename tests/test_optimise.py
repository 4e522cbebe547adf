"""hand-design optimise: the paper's space as a search, CMA-ES and NSGA-II against exhaustive search, outputs."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest
from study_utils import REDUCED_TOML, output_bytes, read_csv

from hand_design import HandModel, HandParameters
from hand_design.cli import main
from hand_design.exceptions import ConfigError
from hand_design.metrics import evaluate_chain
from hand_design.params import FINGER_NAMES
from hand_design.study.cache import DesignCache
from hand_design.study.config import StudyConfig
from hand_design.study.optimise import hypervolume, is_paper_space, run_optimise
from hand_design.study.optimise_config import OptimiseConfig, OptimiserSettings
from hand_design.study.optimise_evaluator import front_points, reference_point
from hand_design.study.outputs.optimise import write_optimise_outputs
from hand_design.study.run import run_study
from hand_design.study.space import paper_space
from hand_design.study.weight_cases import WeightCase


def _reduced(method: str = "cmaes", case: str = "1", **optimiser) -> OptimiseConfig:
    """The paper's space on the reduced study (minimum 0.13, coarse joint steps): seconds, not minutes."""
    study = StudyConfig.from_toml(REDUCED_TOML)
    return OptimiseConfig(
        study=study,
        space=paper_space(study.hand, minimum=study.minimum),
        optimiser=OptimiserSettings(method=method, **optimiser),
        objective=replace(OptimiseConfig.paper(case).objective),
    )


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return DesignCache(tmp_path_factory.mktemp("optimise-cache"))


@pytest.fixture(scope="module")
def reduced_study(cache):
    study = StudyConfig.from_toml(REDUCED_TOML)
    return run_study(study, cache=cache, executor="serial", quiet=True)


def test_paper_config_round_trips_and_is_the_paper_space():
    config = OptimiseConfig.paper("1")
    again = OptimiseConfig.from_toml(config.to_toml())
    assert again == config
    assert again.optimiser.method == "cmaes" and again.objective.weights == (0.33, 0.33, 0.33)
    assert is_paper_space(config)
    moved = replace(config, space=replace(config.space, variables=config.space.variables[:-1]))
    assert not is_paper_space(moved)


def test_exhaustive_search_finds_every_case_optimum_of_the_study(cache, reduced_study):
    for case, opt in reduced_study.optima.items():
        result = run_optimise(_reduced("exhaustive", case), cache=cache, executor="serial", quiet=True)
        assert result.normalisation.method == "paper"
        assert result.normalisation.values == reduced_study.normalisation
        p = result.config.space.params(result.best.values)
        assert (p.thumb, p.lengths_of("index")) == (opt.thumb, opt.finger), case
        assert result.best.objective == pytest.approx(opt.objective, rel=1e-12)
        assert result.search_evaluations == len(reduced_study.design_rows) * len(reduced_study.design_cols)


def test_cmaes_finds_case_1_of_the_paper_space_within_its_budget(paper_cache):
    """The paper's own 48 x 27 space (every case: -m slow)."""
    study, cache = paper_cache
    opt = study.optima["1"]
    result = run_optimise(OptimiseConfig.paper("1"), cache=cache, executor="serial", quiet=True)
    p = result.config.space.params(result.best.values)
    assert (p.thumb, p.lengths_of("index")) == (opt.thumb, opt.finger)
    assert result.best.objective == pytest.approx(opt.objective, rel=1e-12)
    assert result.search_evaluations <= 400 < 1296
    assert result.stats.computed == 0  # the paper study's cache held every chain job


def test_nsga2_front_reaches_the_exhaustive_hypervolume(cache):
    ex = run_optimise(_reduced("exhaustive"), cache=cache, executor="serial", quiet=True)
    ns = run_optimise(_reduced("nsga2", generations=15, population=20), cache=cache, executor="serial", quiet=True)
    objectives = ex.config.objective.objectives
    norm = ex.normalisation.values
    everything = front_points([e for e in ex.evaluations if e.feasible], objectives, norm)
    ref = reference_point(everything)
    hv_ex = hypervolume(front_points([ex.evaluations[i] for i in ex.front], objectives, norm), ref)
    hv_ns = hypervolume(front_points([ns.evaluations[i] for i in ns.front], objectives, norm), ref)
    assert hv_ex > 0 and hv_ns >= 0.95 * hv_ex
    assert hv_ns <= hv_ex * (1 + 1e-12)  # nothing beats the whole space's front


def test_hypervolume_of_a_known_staircase():
    # two points in 2-D with reference (1, 1): boxes 0.5 x 0.8 and 0.8 x 0.5 overlapping in 0.5 x 0.5
    pts = np.array([[0.5, 0.2], [0.2, 0.5]])
    assert hypervolume(pts, np.array([1.0, 1.0])) == pytest.approx(0.4 + 0.4 - 0.25)


def test_rerun_is_byte_identical_and_outputs_are_complete(tmp_path, cache):
    config = _reduced("cmaes", budget=40)
    paper = run_study(replace(config.study, cases=(WeightCase("optimise", *config.objective.weights),)),
                      cache=cache, executor="serial", quiet=True)  # fmt: skip
    outs = []
    for name in ("a", "b"):
        r = run_optimise(config, cache=DesignCache(None), executor="serial", quiet=True)
        write_optimise_outputs(r, tmp_path / name, paper)
        outs.append(output_bytes(tmp_path / name))
    assert outs[0] == outs[1]
    assert {"best.urdf", "evaluations.csv", "config.toml", "report.md", "summary.json",
            "figures/convergence.png"} <= set(outs[0])  # fmt: skip
    s = json.loads(outs[0]["summary.json"])
    assert set(s["best"]) >= {"thumb", "finger", "objective"}
    rows = read_csv(tmp_path / "a" / "evaluations.csv")
    assert len(rows) == s["evaluations"] and s["evaluations"] <= 40


def test_general_space_terms_match_a_direct_evaluation(tmp_path):
    """A per-finger design's terms equal those of the chains evaluated directly on its generated hand."""
    text = (
        REDUCED_TOML
        + """
[optimiser]
method = "exhaustive"

[normalisation]
samples = 4
seed = 2

[[variable]]
name = "little_proximal"
lower = 0.13
upper = 0.14
step = 0.01

[[variable]]
name = "little_middle"
lower = 0.13
upper = 0.14
step = 0.01

[[variable]]
name = "little_distal"
lower = 0.13
upper = 0.14
step = 0.01

[[variable]]
name = "index_roll"
lower_deg = 0
upper_deg = 10
step_deg = 10

[[constraint]]
kind = "sum"
parameters = ["little_proximal", "little_middle", "little_distal"]
value = 0.40
"""
    )
    config = OptimiseConfig.from_toml(text)
    assert not is_paper_space(config)
    result = run_optimise(config, executor="serial", quiet=True)
    assert result.normalisation.method == "sample" and result.normalisation.seed == 2
    assert result.search_evaluations == 2  # little (0.14, 0.13, 0.13), the only ordered split of 0.40; two rolls
    for e in result.evaluations[:2]:
        params = config.space.params(e.values)
        hand = HandModel.from_parameters(params)
        m = {c: evaluate_chain(hand, c, config.study.metrics) for c in ("thumb", *FINGER_NAMES)}
        w = 0.5 * m["thumb"].manipulability + 0.5 * np.mean([m[f].manipulability for f in FINGER_NAMES])
        assert e.terms.z1 == pytest.approx(w, rel=1e-12)
        for f in FINGER_NAMES:
            ovr = m["thumb"].voxels.intersection_count(m[f].voxels) * config.study.metrics.voxel_size**3
            assert e.terms.overlaps[f] == pytest.approx(ovr, rel=1e-12)


def test_cli_print_config_runs_as_printed(tmp_path, capsys):
    assert main(["optimise", "--print-config"]) == 0
    text = capsys.readouterr().out
    assert "[[variable]]" in text and 'method = "cmaes"' in text
    assert OptimiseConfig.from_toml(text) == OptimiseConfig.paper("1")


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        ('method = "cmaes"', 'method = "annealing"'),
        ("budget = 400", "budget = 0"),
        ('[[variable]]\nname = "thumb_metacarpal"', '[[variable]]\nname = "thumb_metacarpa"'),
    ],
)
def test_cli_bad_config_is_one_line_and_exit_2(tmp_path, capsys, edit, message):
    main(["optimise", "--print-config"])
    text = capsys.readouterr().out.replace(edit, message, 1)
    path = tmp_path / "space.toml"
    path.write_text(text)
    out = tmp_path / "out"
    assert main(["optimise", "--config", str(path), "-o", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert not out.exists() or not any(out.iterdir())


def test_config_errors_name_their_keys():
    base = OptimiseConfig.paper().to_toml()
    for edit, key in (
        (('finger_terms = "index"', 'finger_terms = "all"'), "finger_terms"),
        (("samples = 64", "samples = 1"), "normalisation.samples"),
        (("sigma0 = 0.3", "sigma0 = 2"), "optimiser.sigma0"),
        (("[optimiser]", "[optimiser]\nspeed = 1"), "optimiser.speed"),
    ):
        with pytest.raises(Exception) as info:
            OptimiseConfig.from_toml(base.replace(*edit, 1))
        assert key in str(info.value)


@pytest.mark.slow
@pytest.mark.parametrize("case", ["1", "2", "3", "4", "5", "6", "7"])
def test_cmaes_finds_each_paper_case_optimum(case, paper_cache):
    """The paper's own space (48 x 27): CMA-ES finds each case's exhaustive optimum within its budget."""
    study, cache = paper_cache
    opt = study.optima[case]
    result = run_optimise(OptimiseConfig.paper(case), cache=cache, executor="processes", quiet=True)
    p = result.config.space.params(result.best.values)
    assert (p.thumb, p.lengths_of("index")) == (opt.thumb, opt.finger)
    assert result.best.objective == pytest.approx(opt.objective, rel=1e-12)
    assert result.search_evaluations <= 400


@pytest.mark.slow
def test_nsga2_paper_front_hypervolume(paper_cache):
    study, cache = paper_cache
    ex = run_optimise(OptimiseConfig.paper("1", "exhaustive"), cache=cache, executor="processes", quiet=True)
    ns = run_optimise(OptimiseConfig.paper("1", "nsga2"), cache=cache, executor="processes", quiet=True)
    assert len(ex.front) == int(study.pareto.sum())
    objectives, norm = ex.config.objective.objectives, ex.normalisation.values
    ref = reference_point(front_points([e for e in ex.evaluations if e.feasible], objectives, norm))
    hv_ex = hypervolume(front_points([ex.evaluations[i] for i in ex.front], objectives, norm), ref)
    hv_ns = hypervolume(front_points([ns.evaluations[i] for i in ns.front], objectives, norm), ref)
    assert hv_ns >= 0.95 * hv_ex


@pytest.fixture(scope="module")
def paper_cache(tmp_path_factory):
    cache = DesignCache(tmp_path_factory.mktemp("paper-optimise-cache"))
    return run_study(StudyConfig(), cache=cache, executor="processes", quiet=True), cache


def test_objective_is_nan_only_for_infeasible(cache):
    r = run_optimise(_reduced("cmaes", budget=20), cache=cache, executor="serial", quiet=True)
    for e in r.evaluations:
        assert math.isnan(e.objective) == (not e.feasible)


def test_paper_normalisation_refused_off_the_paper_space():
    config = OptimiseConfig.paper()
    other = replace(config, space=replace(config.space, variables=config.space.variables[:-1]),
                    normalisation=replace(config.normalisation, method="paper"))  # fmt: skip
    with pytest.raises(ConfigError, match="paper's design space"):
        run_optimise(other, executor="serial", quiet=True)


def test_base_hand_is_untouched_by_a_search():
    assert paper_space().base == HandParameters()


def _reduced_toml(method: str = "cmaes", budget: int = 60) -> str:
    return OptimiseConfig(
        study=StudyConfig.from_toml(REDUCED_TOML),
        space=paper_space(StudyConfig.from_toml(REDUCED_TOML).hand, minimum=0.13),
        optimiser=OptimiserSettings(method=method, budget=budget),
        objective=OptimiseConfig.paper("1").objective,
    ).to_toml()


def test_cli_runs_a_config_quietly_and_with_progress(tmp_path, capsys, reduced_study):
    path = tmp_path / "space.toml"
    path.write_text(_reduced_toml("exhaustive"))
    out = tmp_path / "out"
    assert main(["optimise", "--config", str(path), "-o", str(out), "--quiet", "--executor", "serial"]) == 0
    captured = capsys.readouterr()
    assert captured.err == "" and captured.out == ""
    s = json.loads((out / "summary.json").read_text())
    opt = reduced_study.optima["1"]
    assert (tuple(s["best"]["thumb"]), tuple(s["best"]["finger"])) == (opt.thumb, opt.finger)
    assert s["best"]["objective"] == pytest.approx(opt.objective, rel=1e-12)
    assert s["paper_optimum"]["same_design"] is True
    assert "found the paper's optimum" in (out / "report.md").read_text()
    assert main(["optimise", "--config", str(path), "-o", str(tmp_path / "loud"), "--executor", "serial"]) == 0
    err = capsys.readouterr().err
    assert "normalisation: the paper's relaxed set" in err and "best objective" in err


@pytest.mark.slow
def test_cli_print_config_as_printed_finds_case_1(tmp_path, capsys, paper_cache, monkeypatch):
    """`optimise --print-config` > space.toml; `optimise --config space.toml` finds case 1's exhaustive optimum.

    As the README runs it: no --cache-dir, the user's cache (here HAND_DESIGN_CACHE) holds the paper study.
    """
    study, cache = paper_cache
    assert main(["optimise", "--print-config"]) == 0
    path = tmp_path / "space.toml"
    path.write_text(capsys.readouterr().out)
    out = tmp_path / "out"
    monkeypatch.setenv("HAND_DESIGN_CACHE", str(cache.directory))
    assert main(["optimise", "--config", str(path), "-o", str(out), "--quiet"]) == 0
    assert not (out / "cache").exists()
    s = json.loads((out / "summary.json").read_text())
    opt = study.optima["1"]
    assert (tuple(s["best"]["thumb"]), tuple(s["best"]["finger"])) == (opt.thumb, opt.finger)
    assert s["best"]["objective"] == pytest.approx(opt.objective, rel=1e-12)
    assert s["evaluations"] <= 400 < 1296


def test_space_must_stand_on_the_study_hand():
    config = OptimiseConfig.paper()
    wider = replace(config.study.hand, finger_d=0.6)
    with pytest.raises(ConfigError, match="base hand"):
        replace(config, study=replace(config.study, hand=wider))


def test_angle_values_are_written_in_clean_degrees():
    from hand_design.study.outputs.optimise import _shown
    from hand_design.study.variables import Variable

    v = Variable("index_roll", math.radians(-60), math.radians(60), math.radians(10))
    assert [_shown("index_roll", x) for x in v.grid()] == [float(d) for d in range(-60, 61, 10)]
