"""Units (issue 21, item 7): limits written in radians, fitted steps for models, the steps printed, mixed units.

The expected sample counts and steps are computed here with numpy from the limits written in the test's URDF.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from hand_design import HandModel
from hand_design.cli import build_parser, main
from hand_design.cli.chains import hand_from_args
from hand_design.exceptions import GridError
from hand_design.grid import JointGrid, sample_count
from hand_design.hand_metrics import evaluate_hand
from hand_design.sampling import Sampling
from hand_design.spec import HandSpec

STEP = math.radians(10)
#: j1 [-0.5, 1.5708] rad (no whole number of 10 deg steps), j2 [-1.5708, 1.5708] rad (18 steps, 2.1e-5 rad over pi).
LIMITS = {"j1": (-0.5, 1.5708), "j2": (-1.5708, 1.5708)}
JOINT = (
    '<joint name="{n}" type="{kind}"><parent link="{p}"/><child link="{c}"/><origin xyz="0 0 0.04"/>'
    '<axis xyz="{axis}"/><limit lower="{lo}" upper="{hi}" effort="1" velocity="1"/></joint>'
)


def _urdf(slide: bool = False) -> str:
    joints = [("j1", "revolute", "0 1 0", *LIMITS["j1"]), ("j2", "revolute", "0 1 0", *LIMITS["j2"])]
    joints += [("s", "prismatic", "0 0 1", 0.0, 0.02)] if slide else []
    links = ["base", *(f"l{i}" for i in range(len(joints)))]
    body = "".join(
        JOINT.format(n=n, kind=k, p=links[i], c=links[i + 1], axis=a, lo=lo, hi=hi)
        for i, (n, k, a, lo, hi) in enumerate(joints)
    )
    tip = f'<joint name="tip_j" type="fixed"><parent link="{links[-1]}"/><child link="tip"/></joint>'
    return f'<robot name="r">{"".join(f"<link name={n!r}/>" for n in [*links, "tip"])}{body}{tip}</robot>'


def _expected(lo: float, hi: float, step: float, *, fit: bool) -> np.ndarray | None:
    """Samples by the rule: within 1e-4 rad of k steps: k intervals end to end; else (fit) ceil(span / step)."""
    span = hi - lo
    k = round(span / step)
    if k >= 1 and abs(span - k * step) <= 1e-4:
        return np.linspace(lo, hi, k + 1)
    return np.linspace(lo, hi, math.ceil(span / step) + 1) if fit else None


@pytest.fixture
def model_file(tmp_path):
    path = tmp_path / "radians.urdf"
    path.write_text(_urdf())
    return path


def test_radian_limits_are_sampled_end_to_end_without_fitting():
    """[-1.5708, 1.5708] at 10 deg: 19 samples from lo to hi exactly, with or without fit_step."""
    lo, hi = LIMITS["j2"]
    want = _expected(lo, hi, STEP, fit=False)
    assert want is not None and len(want) == 19
    chain = HandModel.from_urdf(_urdf()).make_chain("tip", "tip", ranges={"j1": (0.0, math.radians(90))})
    for fit in (False, True):
        values = JointGrid.for_chain(chain, STEP, fit_step=fit).values[1]
        assert values[0] == lo and values[-1] == hi
        np.testing.assert_allclose(values, want, rtol=0, atol=1e-15)
    assert sample_count(lo, hi, STEP) == 19


@pytest.mark.parametrize(("extra", "divides"), [(0.9e-4, True), (-0.9e-4, True), (1.1e-4, False), (-1.1e-4, False)])
def test_the_tolerance_is_1e_4_rad_of_span(extra, divides):
    """A span 0.9e-4 rad off 6 steps is sampled end to end in 6 intervals; 1.1e-4 rad off is refused (exact)."""
    lo, hi = 0.2, 0.2 + 6 * STEP + extra
    if divides:
        assert sample_count(lo, hi, STEP) == 7
    else:
        with pytest.raises(GridError, match="does not divide"):
            sample_count(lo, hi, STEP)


def test_exact_refuses_with_enough_digits_and_fit_samples_ceil():
    """j1's span (118.65 deg) is no whole number of steps: refused with its digits; fitted: 13 samples."""
    hand = HandModel.from_urdf(_urdf())
    chain = hand.make_chain("tip", "tip")
    lo, hi = LIMITS["j1"]
    with pytest.raises(GridError) as info:
        JointGrid.for_chain(chain, STEP, fit_step=False)
    span = math.degrees(hi - lo)
    assert f"[{math.degrees(lo):.10g}, {math.degrees(hi):.10g}] deg (span {span:.10g} deg" in str(info.value)
    grid = JointGrid.for_chain(chain, STEP, fit_step=True)
    for values, (lo, hi) in zip(grid.values, LIMITS.values()):
        np.testing.assert_allclose(values, _expected(lo, hi, STEP, fit=True), rtol=0, atol=1e-15)
    assert grid.shape == (13, 19)
    np.testing.assert_allclose(grid.steps, [(hi - lo) / (n - 1) for (lo, hi), n in zip(LIMITS.values(), (13, 19))])


def test_the_span_is_printed_with_its_digits():
    """The issue's message read "span 180 deg" for a span that was not 180 deg; now its digits are shown."""
    lo, hi = -1.5713, 1.5713  # 5e-4 rad over pi each side: beyond the tolerance
    with pytest.raises(GridError) as info:
        sample_count(lo, hi, STEP, joint="q")
    message = str(info.value)
    assert f"span {math.degrees(hi - lo):.10g} deg" in message and "span 180 deg" not in message
    assert f"use a step that divides {math.degrees(hi - lo):.10g}" in message


def test_evaluate_model_fits_by_default_and_prints_the_steps(model_file, capsys):
    """evaluate-model: fitted steps without a flag (as with --fit-step), in the JSON and in the table."""
    outs = []
    for flag in ([], ["--fit-step"]):
        assert main(["evaluate-model", str(model_file), "--tip", "tip", "--voxel", "0.01", "--json", *flag]) == 0
        outs.append(json.loads(capsys.readouterr().out))
    assert outs[0] == outs[1]
    tip = outs[0]["tips"]["tip"]
    want = [_expected(lo, hi, STEP, fit=True) for lo, hi in LIMITS.values()]
    assert tip["samples"] == [len(w) for w in want] == [13, 19]
    np.testing.assert_allclose(tip["steps"], [math.degrees(w[1] - w[0]) for w in want], rtol=1e-11)
    assert main(["evaluate-model", str(model_file), "--tip", "tip", "--voxel", "0.01"]) == 0
    table = capsys.readouterr().out
    fitted = math.degrees((LIMITS["j1"][1] - LIMITS["j1"][0]) / 12)
    assert f"deg x13 ({fitted:.6g} deg)" in table
    assert "deg x19," in table or table.rstrip().endswith("deg x19")  # end to end at 10 deg: no note


def test_exact_step_refuses_in_one_line(model_file, capsys):
    """--exact-step: the old refusal, one line, exit 2, naming the joint; with --fit-step it is a usage error."""
    assert main(["evaluate-model", str(model_file), "--tip", "tip", "--exact-step"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "joint step 10 deg does not divide the range of j1" in err[0]
    assert err[0].endswith(
        "(on the command line: --range JOINT LO HI, --fit-step (a model file's default: drop --exact-step))"
    )
    with pytest.raises(SystemExit) as info:
        main(["evaluate-model", str(model_file), "--tip", "tip", "--exact-step", "--fit-step"])
    assert info.value.code == 2
    assert "not allowed with argument" in capsys.readouterr().err


def test_show_model_fits_by_default(model_file):
    """show --model takes the same default: fitted, --exact-step exact."""
    parser = build_parser()
    for flags, fit in (([], True), (["--fit-step"], True), (["--exact-step"], False)):
        args = parser.parse_args(["show", "--model", str(model_file), "--tip", "tip", *flags])
        assert hand_from_args(args, HandModel.from_urdf(_urdf())).sampling.fit_step is fit


def test_the_paper_sampling_stays_exact():
    """The paper study keeps exact steps: 7 deg on the paper hand is refused."""
    assert Sampling.paper().fit_step is False and Sampling().fit_step is False
    hand = HandModel.from_parameters()
    with pytest.raises(GridError, match="7 deg does not divide the range of thumb_q1"):
        JointGrid.for_chain(hand.chain("thumb"), math.radians(7), fit_step=Sampling.paper().fit_step)


def test_mixed_slide_and_hinge_chain_warns_once():
    """A chain sampling a prismatic and revolute joints warns in one line; held, or without a slide, it does not."""
    hand = HandModel.from_urdf(_urdf(slide=True))
    sampling = Sampling(step=STEP, linear_step=0.005, voxel_size=0.01, fit_step=True, bins=0)
    mixed = [w for w in evaluate_hand(hand, HandSpec.from_tips(["tip"]), sampling).warnings if "mixes units" in w]
    assert mixed == [
        "tip 'tip': W mixes units (metres and radians): the chain samples prismatic joints s beside revolute ones; "
        "hold them or start the chain below them (base) for W in one unit"
    ]
    held = evaluate_hand(hand, HandSpec.from_tips(["tip"], hold={"s": 0.01}), sampling)
    assert not any("mixes units" in w for w in held.warnings)
    plain = evaluate_hand(HandModel.from_urdf(_urdf()), HandSpec.from_tips(["tip"]), sampling)
    assert not any("mixes units" in w for w in plain.warnings)
