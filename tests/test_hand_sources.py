"""Any Xacro template through evaluate-model and compare: its arguments, its numbers, and its bad inputs.

The oracle is a per-configuration Pinocchio loop written here, on the URDF that
xacro itself expands (not the package's expansion): tip positions, voxel keys,
volumes and thumb overlaps must equal the command's output exactly.
"""

from __future__ import annotations

import csv
import itertools
import json
import math
import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import tomllib
import xacro

from hand_design.cli import main
from hand_design.exceptions import ConfigError, InvalidParameterError, UnknownNameError
from hand_design.model import HandModel
from hand_design.study.hand_table import load_hand_tables, read_hand_table

# Three planar digits (two revolute joints each) on a palm; the thumb turned by 180 deg.
# Ranges: j1 in [-30, 60] deg, j2 in [0, 90] deg, so a 15 deg step divides both.
GRIPPER = """<?xml version="1.0"?>
<robot name="gripper3" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:arg name="prox_len" default="0.05"/>
  <xacro:arg name="dist_len" default="0.03"/>
  <xacro:property name="p_len" value="$(arg prox_len)"/>
  <xacro:property name="d_len" value="$(arg dist_len)"/>
  <link name="palm"/>
  <xacro:macro name="digit" params="name x yaw">
    <link name="${name}_l1"/>
    <link name="${name}_l2"/>
    <link name="${name}_tip"/>
    <joint name="${name}_j1" type="revolute">
      <parent link="palm"/><child link="${name}_l1"/>
      <origin xyz="${x} 0 0" rpy="0 0 ${yaw}"/><axis xyz="0 1 0"/>
      <limit lower="-0.5235987755982988" upper="1.0471975511965976" effort="1" velocity="1"/>
    </joint>
    <joint name="${name}_j2" type="revolute">
      <parent link="${name}_l1"/><child link="${name}_l2"/>
      <origin xyz="0 0 ${p_len}"/><axis xyz="1 0 0"/>
      <limit lower="0" upper="1.5707963267948966" effort="1" velocity="1"/>
    </joint>
    <joint name="${name}_jt" type="fixed">
      <parent link="${name}_l2"/><child link="${name}_tip"/>
      <origin xyz="0 0 ${d_len}"/>
    </joint>
  </xacro:macro>
  <xacro:digit name="f1" x="0.02" yaw="0"/>
  <xacro:digit name="f2" x="-0.02" yaw="0"/>
  <xacro:digit name="th" x="0" yaw="3.141592653589793"/>
</robot>
"""
STEP_DEG = 15
VOXEL = 0.004
EPS = 1e-9


@pytest.fixture()
def gripper(tmp_path: Path) -> Path:
    path = tmp_path / "models" / "gripper3.urdf.xacro"
    path.parent.mkdir()
    path.write_text(GRIPPER)
    return path


def _oracle_keys(path: Path, args: dict[str, str], tip: str) -> set[tuple[int, int, int]]:
    """Voxel keys of ``tip`` over the 15 deg grid: xacro's own expansion, Pinocchio per configuration."""
    doc = xacro.process_file(str(path), mappings=dict(args))
    model = pin.buildModelFromXML(doc.toprettyxml(indent="  "))
    data = model.createData()
    digit = tip.split("_")[0]
    j1 = np.radians(np.arange(-30, 60 + 1, STEP_DEG))
    j2 = np.radians(np.arange(0, 90 + 1, STEP_DEG))
    fid = model.getFrameId(tip)
    keys = set()
    for a, b in itertools.product(j1, j2):
        q = pin.neutral(model)
        q[model.joints[model.getJointId(f"{digit}_j1")].idx_q] = a
        q[model.joints[model.getJointId(f"{digit}_j2")].idx_q] = b
        pin.framesForwardKinematics(model, data, q)
        p = data.oMf[fid].translation
        keys.add(tuple(math.floor(x / VOXEL + EPS) for x in p))
    return keys


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = main(argv)
    out = capsys.readouterr()
    return code, out.out, out.err


def test_template_with_arg_matches_a_pinocchio_loop(gripper: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """evaluate-model on the .xacro with --arg: voxel counts, volumes and overlaps equal the oracle's exactly."""
    argv = ["evaluate-model", str(gripper), "--arg", "prox_len:=0.08", "--tip", "f1_tip", "--tip", "f2_tip"]
    argv += ["--thumb", "th_tip", "--step", str(STEP_DEG), "--voxel", str(VOXEL), "--bins", "0", "--json"]
    code, out, err = _run(argv, capsys)
    assert code == 0, err
    report = json.loads(out)
    keys = {t: _oracle_keys(gripper, {"prox_len": "0.08"}, t) for t in ("f1_tip", "f2_tip", "th_tip")}
    assert list(report["tips"]) == ["f1_tip", "f2_tip", "th_tip"]
    for tip, k in keys.items():
        entry = report["tips"][tip]
        assert entry["configurations"] == 7 * 7
        assert entry["voxels"] == len(k)
        assert entry["volume"] == pytest.approx(len(k) * VOXEL**3, rel=1e-12)
        # the outstretched chain: palm offset, then the proximal (the argument) and distal lengths
        assert entry["reach"] == pytest.approx(math.hypot(0.02 if tip != "th_tip" else 0.0, 0) + 0.08 + 0.03)
    for tip in ("f1_tip", "f2_tip"):
        shared = len(keys["th_tip"] & keys[tip])
        assert report["tips"][tip]["overlap"] == pytest.approx(shared * VOXEL**3, rel=1e-12)
    # the argument changed the model: the default proximal length gives other voxels
    assert _oracle_keys(gripper, {}, "f1_tip") != keys["f1_tip"]


def test_hand_model_load_keeps_the_template_path(gripper: Path) -> None:
    """The loaded template's path is the file (relative meshes resolve against its folder)."""
    hand = HandModel.load(gripper, args={"dist_len": 0.04})
    assert hand.path == gripper.resolve()
    placement = hand.model.frames[hand.frame_id("f1_tip")].placement.translation
    assert placement[2] == pytest.approx(0.04)


def _bad(tmp_path: Path, gripper: Path) -> dict[str, tuple[list[str], str]]:
    broken = tmp_path / "broken.urdf.xacro"
    broken.write_text('<robot xmlns:xacro="http://www.ros.org/wiki/xacro"><link name="${nowhere}"/></robot>')
    scene = tmp_path / "scene.xacro"
    scene.write_text('<?xml version="1.0"?><sdf xmlns:xacro="http://www.ros.org/wiki/xacro"><model/></sdf>')
    urdf = tmp_path / "plain.urdf"
    urdf.write_text(
        '<robot name="r"><link name="a"/><link name="b"/><joint name="j" type="revolute"><parent link="a"/>'
        '<child link="b"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>'
    )
    g = str(gripper)
    return {
        "cannot expand": (["evaluate-model", str(broken), "--tip", "x"], r"broken\.urdf\.xacro.*nowhere"),
        "undeclared argument": (["evaluate-model", g, "--arg", "f_prox:=1", "--tip", "f1_tip"], r"'f_prox'.*prox_len"),
        "missing tip": (
            ["evaluate-model", g, "--arg", "prox_len:=0.07", "--tip", "f9_tip"],
            r"'f9_tip'.*gripper3\.urdf\.xacro.*prox_len:=0\.07",
        ),
        "no finger": (["evaluate-model", g, "--thumb", "th_tip"], r"at least one --tip"),
        "thumb as finger": (["evaluate-model", g, "--tip", "th_tip", "--thumb", "th_tip"], r"thumb 'th_tip'.*--tip"),
        "finger_terms": (
            ["evaluate-model", g, "--tip", "f1_tip", "--thumb", "th_tip", "--finger-terms", "f2_tip"],
            r"finger_terms 'f2_tip'.*f1_tip",
        ),
        "no robot": (["evaluate-model", str(scene), "--tip", "x"], r"scene\.xacro.*<sdf>"),
        "arg on urdf": (["evaluate-model", str(urdf), "--arg", "a:=1", "--tip", "b"], r"'a'.*plain\.urdf.*not a Xacro"),
        "bad arg form": (["evaluate-model", g, "--arg", "prox_len=1", "--tip", "f1_tip"], r"NAME:=VALUE"),
    }


@pytest.mark.parametrize(
    "case",
    [
        "cannot expand",
        "undeclared argument",
        "missing tip",
        "no finger",
        "thumb as finger",
        "finger_terms",
        "no robot",
        "arg on urdf",
        "bad arg form",
    ],
)
def test_bad_input_is_one_line_exit_2(
    case: str, tmp_path: Path, gripper: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """Each bad input: exit 2, one line on stderr naming what is wrong, no traceback, nothing written."""
    monkeypatch.chdir(tmp_path)
    argv, pattern = _bad(tmp_path, gripper)[case]
    before = sorted(p.name for p in tmp_path.rglob("*"))
    code, out, err = _run(argv, capsys)
    assert code == 2
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith("hand-design: error: ") and "Traceback" not in err
    assert re.search(pattern, lines[0]), lines[0]
    assert out == ""
    assert sorted(p.name for p in tmp_path.rglob("*")) == before


HANDS = """
[[hand]]
name = "short"
model = "models/gripper3.urdf.xacro"
thumb = "th_tip"
tips = ["f1_tip", "f2_tip"]
step_deg = 15

[[hand]]
name = "long"
model = "models/gripper3.urdf.xacro"
args = { prox_len = 0.08, dist_len = "0.04" }
thumb = "th_tip"
tips = ["f1_tip", "f2_tip"]
finger_terms = "f1_tip"
step_deg = 15
"""


def test_hands_toml_with_args(tmp_path: Path, gripper: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """compare reads args (model paths relative to the TOML file); the rule voxel = largest reach / 40 follows them."""
    toml = tmp_path / "hands.toml"
    toml.write_text(HANDS)
    monkeypatch.chdir(gripper.parent)  # not the TOML's folder
    out = tmp_path / "cmp"
    assert main(["compare", str(toml), "-o", str(out), "--quiet", "--bins", "0"]) == 0
    with open(out / "hands.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    voxel = {r["hand"]: float(r["voxel_size"]) for r in rows}
    assert voxel["short"] == pytest.approx((0.02 + 0.05 + 0.03) / 40, rel=1e-12)
    assert voxel["long"] == pytest.approx((0.02 + 0.08 + 0.04) / 40, rel=1e-12)
    entries = load_hand_tables(toml)
    assert entries[1].args == {"prox_len": 0.08, "dist_len": "0.04"} and entries[1].finger_terms == "f1_tip"
    assert entries[1].model == tmp_path / "models" / "gripper3.urdf.xacro"


@pytest.mark.parametrize(
    ("extra", "key"),
    [
        ('args = { prox_len = [1, 2] }\nmodel = "m.xacro"', "hand.args.prox_len"),
        ('args = { prox_len = 1 }\nmodel = "m.urdf"', "hand.args.prox_len"),
        ('finger_terms = "th_tip"\nmodel = "m.xacro"', "hand.finger_terms"),
        ('tips = ["f1_tip", "th_tip"]\nmodel = "m.xacro"', "hand.thumb"),
    ],
)
def test_hand_table_errors_name_the_key(extra: str, key: str) -> None:
    """read_hand_table (the [hand] table of optimise too) names the bad key."""
    doc = tomllib.loads('name = "h"\nthumb = "th_tip"\n' + extra + ("" if "tips" in extra else '\ntips = ["f1_tip"]'))
    with pytest.raises(ConfigError, match=re.escape(repr(key))):
        read_hand_table(doc, prefix="hand", root=Path("."))


@pytest.mark.parametrize(
    ("old", "new", "pattern"),
    [
        ('args = { prox_len = 0.08, dist_len = "0.04" }', "args = { f_prox = 1 }", r"'f_prox'.*dist_len"),
        ('finger_terms = "f1_tip"', 'tips = ["f1_tip", "f7_tip"]', r"'f7_tip'.*prox_len:=0\.08"),
    ],
)
def test_compare_errors_name_the_hand(
    old: str, new: str, pattern: str, tmp_path: Path, gripper: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """An undeclared argument, or a tip the expansion lacks: one line naming the hand; nothing written."""
    text = HANDS.replace(old, new)
    if new.startswith("tips"):  # the second hand's tips replaced
        head, tail = text.rsplit('tips = ["f1_tip", "f2_tip"]\n', 1)
        text = head + tail
    toml = tmp_path / "hands.toml"
    toml.write_text(text)
    out = tmp_path / "cmp_bad"
    code = main(["compare", str(toml), "-o", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert re.search(r"hand 'long' \(hand\[1\]\): .*" + pattern, lines[0]), lines[0]
    assert not out.exists()


def test_args_for_a_urdf_are_refused() -> None:
    """HandModel.load with args for a model that is no template."""
    with pytest.raises(InvalidParameterError, match="not a Xacro template"):
        HandModel.load(Path(__file__).parent / "fixtures" / "three_finger.urdf", args={"a": 1})


def test_undeclared_argument_through_load(gripper: Path) -> None:
    """HandModel.load names the undeclared argument and the declared ones."""
    with pytest.raises(UnknownNameError, match=r"'nope'.*dist_len.*prox_len"):
        HandModel.load(gripper, args={"nope": 1})


def test_non_flexion_patterns_hold_joints_on_the_sensitivity_grid() -> None:
    """``non_flexion = ["*_abd"]`` holds the abduction joint at 0 for s, as a Pinocchio loop in the test does."""
    from hand_design.hand_metrics import evaluate_chains
    from hand_design.sampling import Sampling
    from hand_design.spec import ChainSpec

    path = Path(__file__).parent / "fixtures" / "tiny_gripper.urdf.xacro"
    hand = HandModel.load(path)
    spec = ChainSpec("f1_tip", non_flexion=("*_abd",))
    chain = spec.build(hand)
    assert chain.flexion == tuple(not j.endswith("_abd") for j in chain.joint_names)
    step = math.radians(15)
    sampling = Sampling(step=step, voxel_size=0.01, fit_step=True, bins=0)
    s_lib = evaluate_chains(hand, {"f1": chain}, sampling).metrics["f1"].sensitivity
    assert ChainSpec("f1_tip").build(hand).flexion == (True, True, True)

    model = pin.buildModelFromXML(xacro.process_file(str(path)).toxml())
    data = model.createData()
    fid = model.getFrameId("f1_tip")
    ids = [model.getJointId(n) for n in ("f1_abd", "f1_mcp", "f1_pip")]

    def samples(j: int) -> np.ndarray:
        lo, hi = model.lowerPositionLimit[model.joints[j].idx_q], model.upperPositionLimit[model.joints[j].idx_q]
        n = math.ceil((hi - lo) / step - 1e-9)
        return np.linspace(lo, hi, n + 1)

    norms = []
    for a, b in itertools.product(samples(ids[1]), samples(ids[2])):
        q = pin.neutral(model)
        q[model.joints[ids[1]].idx_q], q[model.joints[ids[2]].idx_q] = a, b
        jac = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
        norms.append(np.linalg.norm(jac[:3, model.joints[ids[2]].idx_v]))
    assert s_lib == pytest.approx(float(np.mean(norms)), rel=1e-12)
