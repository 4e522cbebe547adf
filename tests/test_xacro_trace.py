"""Traced Xacro expansion (hand_design.sources.xacro_trace) against plain xacro, byte for byte.

The oracle is xacro itself: ``xacro.process_file(path, mappings=...).toprettyxml(indent="  ")``, called directly,
outside the package's fast path. Each test also checks that designs were in fact filled in from a trace, so a trace
that silently never holds fails here instead of only being slow.
"""

from __future__ import annotations

import random
import shutil
from dataclasses import replace
from pathlib import Path

import pytest
import xacro
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hand_design.exceptions import ModelError
from hand_design.hand_parameters import HandParameters
from hand_design.sources import xacro_trace
from hand_design.sources.xacro import XacroTemplate, run_xacro
from hand_design.urdf import generate_urdf, template_path

ROOT = Path(__file__).resolve().parents[1]
TRICKY = ROOT / "tests" / "fixtures" / "templates" / "tricky.urdf.xacro"


def plain(path: Path, mappings: dict[str, str]) -> tuple[str, dict[str, str]]:
    """Plain xacro's text for ``mappings``, and the mappings as xacro leaves them (with the defaults it adds)."""
    args = dict(mappings)
    return xacro.process_file(str(path), mappings=args).toprettyxml(indent="  "), args


def paper_designs(n: int, seed: int) -> list[HandParameters]:
    """``n`` paper hands with random thumb and finger splits of the paper's total lengths."""
    rng, base, out = random.Random(seed), HandParameters(), []
    for _ in range(n):
        lengths = {}
        for kind in ("thumb", "finger"):
            total = sum(base.lengths_of("index" if kind == "finger" else kind))
            a, b = sorted(rng.uniform(0.15, 0.85) for _ in range(2))
            lengths[kind] = (total * a, total * (b - a), total - total * b)
        out.append(base.with_lengths(**lengths))
    return out


@pytest.mark.parametrize(
    "chains",
    [
        {"thumb": True, "fingers": False, "visuals": False},
        {"thumb": False, "fingers": True, "visuals": False},
        {"thumb": False, "fingers": ("ring",), "visuals": False},
        {"thumb": True, "fingers": True, "visuals": True},
    ],
)
def test_paper_template_designs_equal_plain_xacro(chains: dict[str, object]) -> None:
    filled = xacro_trace._STATE.filled
    designs = paper_designs(7, seed=len(str(chains)))
    for params in designs:
        mappings = params.xacro_arguments(**chains)  # type: ignore[arg-type]
        assert generate_urdf(params, **chains) == plain(template_path(), mappings)[0]  # type: ignore[arg-type]
    if not chains["visuals"]:  # kinematics only: no argument decides the document, so all but two are filled in
        assert xacro_trace._STATE.filled - filled >= len(designs) - 2


def _random_args(template: XacroTemplate, rng: random.Random) -> dict[str, object]:
    """Every numeric default of ``template`` scaled by a random factor (its other arguments at their defaults)."""
    out: dict[str, object] = {}
    for name, text in template.defaults.items():
        try:
            value = float(text)
        except ValueError:
            continue
        out[name] = value * rng.uniform(0.5, 1.5) if value else rng.uniform(0.0, 0.1)
    return out


@pytest.mark.parametrize(
    "path",
    [
        ROOT / "examples" / "templates" / "gripper3.urdf.xacro",
        ROOT / "examples" / "templates" / "hand4_mimic.urdf.xacro",
        ROOT / "tests" / "fixtures" / "templates" / "pinch2.urdf.xacro",
        ROOT / "tests" / "fixtures" / "tiny_gripper.urdf.xacro",
    ],
    ids=lambda p: p.name,
)
def test_example_templates_equal_plain_xacro(path: Path) -> None:
    template, rng = XacroTemplate.read(path), random.Random(path.name)
    filled = xacro_trace._STATE.filled
    for _ in range(6):
        args = template.arguments(_random_args(template, rng))
        assert template.expand(dict(args)) == plain(template.path, args)[0]
    assert xacro_trace._STATE.filled - filled >= 4


def test_an_argument_structural_in_one_context_is_traced_in_another() -> None:
    """With capsules (collision_radius > 0) the lengths decide the document; without, they are still traced."""
    for params in paper_designs(4, seed=11):
        generate_urdf(replace(params, collision_radius=0.04), thumb=True, fingers=False, visuals=False)
    filled = xacro_trace._STATE.filled
    designs = paper_designs(6, seed=12)
    for params in designs:
        mappings = params.xacro_arguments(thumb=True, fingers=False, visuals=False)
        assert generate_urdf(params, thumb=True, fingers=False, visuals=False) == plain(template_path(), mappings)[0]
    assert xacro_trace._STATE.filled - filled >= len(designs) - 2


def test_mappings_gain_the_defaults_plain_xacro_adds() -> None:
    for a in ("0.05", "0.07", "0.03"):
        ours = {"a": a, "b": "3"}
        text = run_xacro(TRICKY, ours)
        theirs_text, theirs = plain(TRICKY, {"a": a, "b": "3"})
        assert (text, ours) == (theirs_text, theirs)
    assert ours["d"] == repr(2 * 0.03)  # an argument's default computed from another one, filled in


NUMBER_TEXT = st.one_of(
    st.floats(-2, 2, allow_nan=False).map(repr),
    st.floats(-2, 2, allow_nan=False).map(lambda x: f"{x:.3f}"),
    st.floats(0, 2, allow_nan=False).map(lambda x: f"{x:e}"),
    st.integers(-3, 5).map(str),
    st.sampled_from(["+0.5", ".5", "5.", "-0", "0", "1e-3", "2E1", "007", "-0.0", "0.25"]),
)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.fixed_dictionaries({k: NUMBER_TEXT for k in ("a", "b", "c", "n", "flag", "fmt", "e", "s")}))
def test_tricky_template_equals_plain_xacro(args: dict[str, str]) -> None:
    """Every way a number can reach the text: raw, expressions, math, tests of values, formats, ``$(eval)``."""
    args["n"] = str(min(max(int(float(args["n"])), -1), 4))  # a recursion depth
    try:
        expected: tuple[str, dict[str, str]] | None = plain(TRICKY, args)
    except Exception:  # e.g. sqrt of a negative number: ours must fail too
        expected = None
    ours = dict(args)
    if expected is None:
        with pytest.raises(ModelError):
            run_xacro(TRICKY, ours)
    else:
        assert (run_xacro(TRICKY, ours), ours) == expected


def test_tricky_template_is_traced(monkeypatch: pytest.MonkeyPatch) -> None:
    """Of the tricky template's arguments, exactly those whose value decides the document stay structural."""
    monkeypatch.setattr(xacro_trace, "_STATE", xacro_trace._State())  # what a fresh process learns
    for k in range(5):
        args = {"a": f"0.0{k + 1}", "c": f"-0.{k + 1}", "e": f"{k + 1}.5", "s": "0.5", "flag": "0", "n": "2", "b": "2"}
        args["fmt"] = "0.125"
        run_xacro(TRICKY, args)
    found = [k for k in xacro_trace._STATE.structural if k[0][0] == str(TRICKY)]
    structural = set().union(*(xacro_trace._STATE.structural[k] for k in found))
    # flag, n and s are tested (xacro:if, k > 0, ps > 0), fmt is formatted with '%.3f', b is read by $(eval)
    assert structural == {"flag", "n", "s", "fmt", "b"}
    traces = [v for k, v in xacro_trace._STATE.traces.items() if k[0][0] == str(TRICKY)]
    assert any(v is not None for v in traces)


def test_a_changed_template_is_expanded_again(tmp_path: Path) -> None:
    path = tmp_path / "g.urdf.xacro"
    shutil.copy(ROOT / "examples" / "templates" / "gripper3.urdf.xacro", path)
    for gap in ("0.03", "0.035", "0.04"):
        run_xacro(path, {"finger_gap": gap})
    text = path.read_text()
    assert 'effort="1"' in text or "effort=" in text
    path.write_text(text.replace("effort=", 'velocity_x="2" effort=', 1))
    args = {"finger_gap": "0.045"}
    assert run_xacro(path, dict(args)) == plain(path, args)[0]
    assert 'velocity_x="2"' in run_xacro(path, {"finger_gap": "0.05"})


def test_a_changed_yaml_file_is_read_again(tmp_path: Path) -> None:
    (tmp_path / "p.yaml").write_text("k: 2.0\n")
    path = tmp_path / "y.urdf.xacro"
    path.write_text(
        '<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="y"><xacro:arg name="a" default="0.1"/>'
        '<xacro:property name="p" value="${xacro.load_yaml(\'p.yaml\')}"/>'
        '<link name="l"><inertial><mass value="${p[\'k\'] * $(arg a)}"/></inertial></link></robot>'
    )
    assert [run_xacro(path, {"a": a}).count('value="0.') for a in ("0.1", "0.2", "0.3")] == [1, 1, 1]
    (tmp_path / "p.yaml").write_text("k: 30.0\n")
    args = {"a": "0.4"}
    assert run_xacro(path, dict(args)) == plain(path, args)[0]
    assert 'value="12.0"' in run_xacro(path, {"a": "0.4"})


def test_disabled_tracing_gives_the_same_text(monkeypatch: pytest.MonkeyPatch) -> None:
    params = paper_designs(3, seed=5)
    traced = [generate_urdf(p, thumb=True, fingers=False, visuals=False) for p in params]
    monkeypatch.setattr(xacro_trace, "ENABLED", False)
    filled = xacro_trace._STATE.filled
    assert [generate_urdf(p, thumb=True, fingers=False, visuals=False) for p in params] == traced
    assert xacro_trace._STATE.filled == filled
