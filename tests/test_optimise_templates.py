"""``optimise`` over a Xacro template's arguments (issue 20): against the independent oracle, and the formulas.

The oracle (``tests/template_oracle.py``) imports nothing of ``hand_design``: xacro and
Pinocchio per configuration, the terms, the ``space`` normalisation and the optimum.
The formulas of the weighted objective and the normalisations are written out here again,
from the docs (docs/method.md, "Design spaces beyond the paper").
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import pytest
import template_oracle as oracle

from hand_design.cli import main
from hand_design.exceptions import ConfigError, UnknownNameError
from hand_design.study.cache import DesignCache
from hand_design.study.optimise import run_optimise
from hand_design.study.optimise_config import OptimiseConfig

ROOT = Path(__file__).resolve().parents[1]
PINCH = ROOT / "tests" / "fixtures" / "templates" / "pinch2_space.toml"
EXAMPLES = {
    "gripper3": ROOT / "examples" / "templates" / "gripper3_space.toml",
    "hand4": ROOT / "examples" / "templates" / "hand4_space.toml",
}
REL = 1e-9


def _close(a: float, b: float) -> bool:
    return math.isclose(a, b, rel_tol=REL, abs_tol=1e-300)


def _edited(tmp_path: Path, replace: dict[str, str] | None = None, append: str = "") -> Path:
    """A copy of the pinch space next to its template, with text replaced and appended."""
    shutil.copy(PINCH.parent / "pinch2.urdf.xacro", tmp_path / "pinch2.urdf.xacro")
    text = PINCH.read_text()
    for a, b in (replace or {}).items():
        assert a in text, a
        text = text.replace(a, b)
    path = tmp_path / "space.toml"
    path.write_text(text + append)
    return path


def _run(path: Path, method: str | None = None, cache: DesignCache | None = None):
    config = OptimiseConfig.from_file(path)
    if method is not None:
        config = config.with_method(method)
    return run_optimise(config, cache=cache or DesignCache(None), executor="serial", quiet=True)


def _objective(t, norm: tuple[float, float, float], c: tuple[float, ...]) -> float:
    """f = c1 z1/z_m + c2 z2/z_w - c3 z3/z_s (z2 = z2w/2 + z2o/2)."""
    z_m, z_w, z_s = norm
    return c[0] * t.z1 / z_m + c[1] * (0.5 * t.z2w + 0.5 * t.z2o) / z_w - c[2] * t.z3 / z_s


@pytest.fixture(scope="module")
def pinch_cache(tmp_path_factory):
    return DesignCache(tmp_path_factory.mktemp("template-cache"))


@pytest.fixture(scope="module")
def pinch(pinch_cache):
    return oracle.run(PINCH), _run(PINCH, cache=pinch_cache)


@pytest.mark.parametrize("method", ["cmaes", "nsga2"])
def test_pinch_searches_find_the_oracle_optimum_from_the_cache(pinch, pinch_cache, method):
    want, exhaustive = pinch
    got = _run(PINCH, method, pinch_cache)
    assert got.stats.computed == 0 and got.stats.cached > 0  # one cached job per design, shared across runs
    assert got.best.values == pytest.approx(want.optimum, abs=1e-12)
    assert got.best.objective == exhaustive.best.objective


def test_pinch_every_design_matches_the_oracle(pinch):
    want, got = pinch
    by_key = {tuple(sorted(e.values.items())): e for e in got.evaluations}
    assert len(by_key) == len(want.designs) == 12
    for d, t in zip(want.designs, want.terms):
        e = by_key[tuple(sorted(d.items()))]
        assert e.feasible == t.feasible
        for k in ("z1", "z2w", "z2o", "z2", "z3"):
            assert _close(getattr(e.terms, k), getattr(t, k)), (d, k, getattr(e.terms, k), getattr(t, k))
        assert _close(e.objective, t.f)
    n = got.normalisation.values
    assert all(_close(a, b) for a, b in zip((n.z_m, n.z_w, n.z_s), want.normalisers))
    assert got.best.values == pytest.approx(want.optimum, abs=1e-12)
    assert _close(got.best.objective, want.f)


def test_space_normalisation_and_weights_are_the_documented_formulas(pinch):
    _, got = pinch
    ok = [e.terms for e in got.evaluations if e.feasible]
    z_m = max(t.z1 for t in ok)
    z_w = max(t.z2w for t in ok) + max(t.z2o for t in ok)
    z_s = max(t.z3 for t in ok)
    n = got.normalisation.values
    assert (n.z_m, n.z_w, n.z_s) == (z_m, z_w, z_s)
    assert got.normalisation.method == "space"
    c = got.config.objective.weights
    assert c == (0.5, 0.3, 0.2)
    for e in got.evaluations:
        assert _close(e.objective, _objective(e.terms, (z_m, z_w, z_s), c))
    # the terms from the chains' metrics: thumb T, fingers F (here one), mean over F
    spec = got.config.source.spec
    voxel3 = got.config.source.sampling.voxel_size**3
    for e in got.evaluations[:4]:
        m = got.evaluator.chain_metrics(e.values)
        th, fs = m[spec.thumb], [m[f] for f in spec.fingers]
        overlaps = [th.voxels.intersection_count(f.voxels) * voxel3 for f in fs]
        assert _close(e.terms.z1, 0.5 * th.manipulability + 0.5 * sum(f.manipulability for f in fs) / len(fs))
        assert _close(e.terms.z2w, 0.5 * th.volume + 0.5 * sum(f.volume for f in fs) / len(fs))
        assert _close(e.terms.z2o, sum(overlaps) / len(overlaps))
        assert _close(e.terms.z3, 0.5 * th.sensitivity + 0.5 * sum(f.sensitivity for f in fs) / len(fs))
        assert e.feasible == all(o > 0 for o in overlaps)


def test_fixed_normalisation_and_other_weights(tmp_path, pinch):
    _, base = pinch
    z = (3e-5, 2e-4, 0.05)
    path = _edited(
        tmp_path,
        {"weights = [0.5, 0.3, 0.2]": "weights = [1.0, 0.0, 2.0]", 'method = "space"': 'method = "fixed"'},
        append="",
    )
    text = path.read_text().replace('method = "fixed"', f'method = "fixed"\nz_m = {z[0]}\nz_w = {z[1]}\nz_s = {z[2]}')
    path.write_text(text)
    got = _run(path)
    assert got.normalisation.method == "fixed"
    assert len(got.evaluations) == 12  # exhaustive; a fixed normalisation evaluates nothing of its own
    for e in got.evaluations:
        assert _close(e.objective, _objective(e.terms, z, (1.0, 0.0, 2.0)))
    best = max(base.evaluations, key=lambda e: _objective(e.terms, z, (1.0, 0.0, 2.0)))
    assert got.best.values == best.values


def test_cli_writes_best_urdf_and_parameters(tmp_path, capsys):
    path = _edited(tmp_path)
    out = tmp_path / "out"
    args = ["optimise", "--config", str(path), "-o", str(out), "--quiet", "--executor", "processes", "--workers", "2"]
    assert main(args) == 0  # the designs' jobs go through the worker pool
    summary = json.loads((out / "summary.json").read_text())
    best = summary["best"]
    want = oracle.run(path)
    assert best["values"] == pytest.approx(want.optimum, abs=1e-12)
    assert best["parameters"] == {
        "f_prox": best["values"]["f_prox"], "f_dist": best["values"]["f_dist"], "th_len": 0.06,
        "gap": best["values"]["gap"], "unused": 1.0,
    }  # fmt: skip
    urdf = (out / "best.urdf").read_text()
    expected = oracle.expand(tmp_path / "pinch2.urdf.xacro", {k: repr(v) for k, v in want.optimum.items()})
    assert urdf == expected.toprettyxml(indent="  ")
    assert "overlap_f_tip" in (out / "evaluations.csv").read_text().splitlines()[0]
    again = OptimiseConfig.from_file(out / "config.toml")  # config.toml reruns the same space
    first = OptimiseConfig.from_file(path)
    assert again.space.variables == first.space.variables and again.space.constraints == first.space.constraints
    assert again.source.spec == first.source.spec and again.source.sampling == first.source.sampling
    assert again.normalisation == first.normalisation and again.objective == first.objective
    assert main(["optimise", "--config", str(path), "--list-parameters"]) == 0
    listed = capsys.readouterr().out.splitlines()
    assert listed[0] == "# arguments of pinch2.urdf.xacro"
    names = [line.split()[0] for line in listed[1:]]
    assert names == ["f_prox", "f_dist", "th_len", "gap", "unused", "label"]
    assert "non-numeric" in listed[-1] and "variable (dependent)" in listed[2]


@pytest.mark.parametrize(
    ("replace", "append", "message"),
    [
        ({'name = "gap"': 'name = "nope"'}, "", "'nope'"),
        ({'name = "gap"': 'name = "label"'}, "", "non-numeric"),
        ({}, '\n[[variable]]\nname = "unused"\nlower = 1.0\nupper = 2.0\ncontinuous = true\n', "continuous"),
        ({"step = 0.02": "step = 0.00001"}, "", "at most 5,000"),
        ({'non_flexion = ["*_abd"]': "args = { nope = 1 }"}, "", "'nope'"),
        ({'tips = ["f_tip"]': 'tips = ["f_tip"]\ntemplate = "x"'}, "", "hand.template"),
    ],
)
def test_bad_input_is_one_line_exit_2_nothing_written(tmp_path, capsys, replace, append, message):
    path = _edited(tmp_path, replace, append)
    out = tmp_path / "out"
    assert main(["optimise", "--config", str(path), "-o", str(out), "--quiet", "--executor", "serial"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err and message in err, err
    assert not out.exists() or not any(out.iterdir())


def test_unchanged_variable_is_a_warning_naming_it(tmp_path, caplog):
    path = _edited(tmp_path, append='\n[[variable]]\nname = "unused"\nlower = 1.0\nupper = 2.0\nstep = 1.0\n')
    config = OptimiseConfig.from_file(path)
    assert config.source.unchanged_variables(config.space.variables) == ["unused"]
    with caplog.at_level("WARNING", logger="hand_design.study"):
        run_optimise(config, cache=DesignCache(None), executor="serial", quiet=True)
    assert any("'unused'" in r.getMessage() for r in caplog.records)


def test_space_rejects_paper_names_and_groups_of_chains(tmp_path):
    with pytest.raises(UnknownNameError, match="thumb_proximal"):
        OptimiseConfig.from_file(_edited(tmp_path, {'name = "gap"': 'name = "thumb_proximal"'}))
    with pytest.raises(ConfigError, match="group"):
        OptimiseConfig.from_file(_edited(tmp_path, append='\n[[group]]\nchains = ["index", "middle"]\n'))


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(EXAMPLES))
def test_examples_exhaustive_and_cmaes_find_the_oracle_optimum(name, tmp_path):
    want = oracle.run(EXAMPLES[name])
    cache = DesignCache(tmp_path / "cache")
    exhaustive = _run(EXAMPLES[name], "exhaustive", cache)
    cmaes = _run(EXAMPLES[name], "cmaes", cache)
    n = exhaustive.normalisation.values
    assert all(_close(a, b) for a, b in zip((n.z_m, n.z_w, n.z_s), want.normalisers))
    for got in (exhaustive, cmaes):
        assert got.best.values == pytest.approx(want.optimum, abs=1e-12), got.config.optimiser.method
        assert _close(got.best.objective, want.f)
        t = want.terms[want.best]
        assert all(_close(getattr(got.best.terms, k), getattr(t, k)) for k in ("z1", "z2w", "z2o", "z2", "z3"))


def test_voxel_rule_is_evaluated_once_on_the_defaults(tmp_path):
    path = _edited(tmp_path, {"voxel = 0.01\n": ""})
    source = OptimiseConfig.from_file(path).source
    # reach = joint-to-joint distances along the path + the tip point: thumb 0 + 0 + 0.06 + 0.03,
    # finger |(0, gap, 0)| + 0 + f_prox + f_dist = 0.05 + 0.05 + 0.04 at the defaults
    assert source.sampling.voxel_size == pytest.approx(0.14 / 40, rel=1e-12)
    assert "0.14 / 40" in source.voxel_source and "defaults" in source.voxel_source


def test_paper_summary_gains_every_parameter_of_the_best_design():
    from study_utils import REDUCED_TOML

    from hand_design.hand_parameters import DESIGN_PARAMETERS
    from hand_design.study.outputs.optimise import summary

    text = REDUCED_TOML + (
        '\n[optimiser]\nmethod = "exhaustive"\n[normalisation]\nmethod = "fixed"\nz_m = 1.0\nz_w = 1.0\nz_s = 1.0\n'
        '[space]\npaper_rules = false\n[[variable]]\nname = "index_roll"\nlower_deg = -10\nupper_deg = 10\n'
        "step_deg = 10\n"
    )
    config = OptimiseConfig.from_toml(text)
    result = run_optimise(config, cache=DesignCache(None), executor="serial", quiet=True)
    best = summary(result, None)["best"]
    params = config.space.params(result.best.values)
    assert len(best["parameters"]) == len(DESIGN_PARAMETERS)
    for name, kind in DESIGN_PARAMETERS.items():
        key = f"{name}_deg" if kind == "angle" else name
        want = math.degrees(params.value(name)) if kind == "angle" else params.value(name)
        assert best["parameters"][key] == pytest.approx(want, abs=1e-9), name
    assert best["parameters"]["index_roll_deg"] == best["values"]["index_roll_deg"]
    assert best["thumb"] == pytest.approx(list(params.thumb))


def test_evaluate_model_terms_of_a_template_design_equal_the_oracle(capsys: pytest.CaptureFixture[str]) -> None:
    """``evaluate-model TEMPLATE --arg ... --thumb --json`` reports the design's terms, as the oracle computes them."""
    path = EXAMPLES["gripper3"]
    space = oracle.read_space(path)
    x = {"f_prox": 0.055, "f_dist": 0.035, "th_prox": 0.04, "th_dist": 0.04, "finger_gap": 0.04}
    want, _ = oracle.design_terms(space, x)
    argv = ["evaluate-model", str(space.template), "--thumb", "th_tip", "--tip", "f1_tip", "--tip", "f2_tip"]
    argv += [a for k, v in x.items() for a in ("--arg", f"{k}:={v!r}")]
    argv += ["--step", "10", "--fit-step", "--voxel", repr(space.voxel), "--non-flexion", "*_abd", "--json"]
    assert main(argv) == 0
    got = json.loads(capsys.readouterr().out)["terms"]
    for k in ("z1", "z2w", "z2o", "z2", "z3"):
        assert got[k] == pytest.approx(getattr(want, k), rel=1e-9, abs=0), k
    assert got["feasible"] is want.feasible and got["finger_terms"] == "mean" and got["z2p"] is None
