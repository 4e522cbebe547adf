"""show --model: any model (URDF, Xacro with --arg, MJCF) through the same evaluation as evaluate-model."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

FIXTURES = Path(__file__).parent / "fixtures"
GRIPPER = FIXTURES / "tiny_gripper.urdf.xacro"
TIPS = ["--tip", "f1_tip", "--tip", "f2_tip", "--thumb-tip", "th_tip"]
#: The gripper's joint limits [deg] as its template writes them: abduction, MCP, PIP of every digit.
LIMITS_DEG = ((-20, 20), (-10, 90), (0, 90))


def _cli(*args, **kw):
    return subprocess.run([sys.executable, "-m", "hand_design", *args], capture_output=True, text=True, **kw)


def _reach(x: float, y: float, palm_h: float, prox: float, dist: float) -> float:
    """The outstretched digit of the template's comment: base point distance + both phalanges."""
    return math.sqrt(x * x + y * y + palm_h * palm_h) + prox + dist


def _expected_voxel(args: dict[str, float]) -> float:
    a = {"f_prox": 0.05, "f_dist": 0.04, "th_prox": 0.045, "th_dist": 0.035, "gap": 0.04, "palm_h": 0.06, **args}
    finger = _reach(a["gap"] / 2, 0.015, a["palm_h"], a["f_prox"], a["f_dist"])
    thumb = _reach(0.0, -0.015, a["palm_h"], a["th_prox"], a["th_dist"])
    return max(finger, thumb) / 40


def _expand(args: dict[str, str]) -> str:
    """The template's URDF by xacro itself (not through the package)."""
    import xacro

    return xacro.process_file(str(GRIPPER), mappings=dict(args)).toxml()


def _oracle_voxels(urdf: str, tip: str, step_deg: float, voxel: float) -> set[tuple[int, int, int]]:
    """floor(p / voxel + 1e-9) of the tip over the digit's grid, by a plain Pinocchio loop."""
    import pinocchio as pin

    model = pin.buildModelFromXML(urdf)
    data = model.createData()
    digit = tip.split("_")[0]
    idx = [model.joints[model.getJointId(f"{digit}_{j}")].idx_q for j in ("abd", "mcp", "pip")]
    axes = [np.radians(np.arange(lo, hi + 1e-9, step_deg)) for lo, hi in LIMITS_DEG]
    fid = model.getFrameId(tip)
    out = set()
    q = pin.neutral(model)
    for a in axes[0]:
        for b in axes[1]:
            for c in axes[2]:
                q[idx[0]], q[idx[1]], q[idx[2]] = a, b, c
                pin.framesForwardKinematics(model, data, q)
                p = data.oMf[fid].translation
                out.add(tuple(int(v) for v in np.floor(p / voxel + 1e-9)))
    return out


def _counts(stderr: str) -> dict[str, int]:
    """``{chain: voxels}`` of show's workspace lines."""
    return {
        m.group(1): int(m.group(2).replace(",", ""))
        for m in re.finditer(r"^workspace/(\S+): .*?([\d,]+) voxels", stderr, flags=re.M)
    }


def _overlaps(stderr: str) -> dict[str, int]:
    return {
        m.group(1): int(m.group(2).replace(",", ""))
        for m in re.finditer(r"^overlap/(\S+): ([\d,]+) voxels shared", stderr, flags=re.M)
    }


def test_model_scene_voxels_are_the_oracles_and_the_default_voxel_is_the_rule():
    """The scene of the Xacro gripper with an --arg: voxel edge reach / 40, voxels those of a Pinocchio loop."""
    from hand_design import HandModel
    from hand_design.sampling import Sampling
    from hand_design.spec import HandSpec
    from hand_design.viz.scene import model_scene

    hand = HandModel.load(GRIPPER, args={"f_prox": "0.07"})
    spec = HandSpec.from_tips(["f1_tip", "f2_tip"], thumb="th_tip")
    scene, ev = model_scene(hand, spec, Sampling(step=math.radians(5)), points=50)
    voxel = _expected_voxel({"f_prox": 0.07})
    assert voxel == pytest.approx(0.175 / 40, rel=1e-12)  # the arg changed the largest reach
    assert ev.voxel_size == pytest.approx(voxel, rel=1e-12)
    urdf = _expand({"f_prox": "0.07"})
    assert set(scene.clouds) == {"f1_tip", "f2_tip", "th_tip"}
    for tip, cloud in scene.clouds.items():
        assert cloud.voxels.voxel_size == pytest.approx(voxel, rel=1e-12)
        got = {tuple(k) for k in np.floor(cloud.voxels.centers() / voxel).astype(int).tolist()}
        assert got == _oracle_voxels(urdf, tip, 5, voxel), tip
        assert cloud.total == 9 * 21 * 19
    thumb = _oracle_voxels(urdf, "th_tip", 5, voxel)
    shared = {tip: len(thumb & _oracle_voxels(urdf, tip, 5, voxel)) for tip in ("f1_tip", "f2_tip")}
    assert {tip: v.count for tip, v in scene.overlaps.items()} == shared
    assert min(shared.values()) > 0, "no overlap: the comparison checks nothing"


def test_show_model_matches_evaluate_model(tmp_path):
    """show --model FILE.xacro --arg ...: the voxel edge printed and every chain's voxels are evaluate-model's."""
    html = tmp_path / "g.html"
    common = [str(GRIPPER), "--arg", "f_prox:=0.07", "--arg", "th_dist:=0.05", "--step", "5"]
    normals = ["--pad-normal", "f1_tip", "flexion", "--pad-normal", "f2_tip", "flexion", "--pad-normal", "th_tip"]
    normals += ["flexion", "--opposition", "60"]
    res = _cli("show", "--model", *common, *TIPS, *normals, "--html", str(html), timeout=300)
    assert res.returncode == 0, res.stderr
    ev = _cli("evaluate-model", *common, *TIPS[:4], "--thumb", "th_tip", *normals, "--json", timeout=300)
    assert ev.returncode == 0, ev.stderr
    doc = json.loads(ev.stdout)
    voxel = _expected_voxel({"f_prox": 0.07, "th_dist": 0.05})
    assert doc["voxel_size"] == pytest.approx(voxel, rel=1e-12)
    m = re.search(r"voxel size ([0-9.e-]+) \(largest reach ([0-9.e-]+) / 40\)", res.stderr)
    assert m, res.stderr
    assert float(m.group(1)) == pytest.approx(voxel, rel=1e-5)
    counts = _counts(res.stderr)
    assert counts == {tip: e["voxels"] for tip, e in doc["tips"].items()}
    assert "coloured by orientation reachability" in res.stderr  # the pad normals reached the scene
    overlaps = _overlaps(res.stderr)
    opposable = {}
    for tip in ("f1_tip", "f2_tip"):
        assert overlaps[tip] == round(doc["tips"][tip]["overlap"] / doc["voxel_size"] ** 3)
        opp = re.search(rf"^opposable/{tip}: ([\d,]+) of", res.stderr, flags=re.M)
        opposable[tip] = int(opp.group(1).replace(",", ""))
        assert opposable[tip] == round(doc["tips"][tip]["opposable"] / doc["voxel_size"] ** 3)
    # Neither comparison is trivial: some opposable voxels, and fewer than the shared ones.
    assert 0 < sum(opposable.values()) < sum(overlaps.values())
    assert html.stat().st_size > 100_000


def test_urdf_is_an_alias_of_model(tmp_path):
    """--urdf FILE gives the same scene as --model FILE."""
    urdf = tmp_path / "g.urdf"
    urdf.write_text(_expand({}))
    outs = []
    for flag in ("--model", "--urdf"):
        res = _cli("show", flag, str(urdf), *TIPS, "--step", "10", "--html", str(tmp_path / f"{flag}.html"))
        assert res.returncode == 0, res.stderr
        outs.append([ln for ln in res.stderr.splitlines() if ln.startswith(("workspace/", "overlap/", "voxel"))])
    assert outs[0] == outs[1] and len(outs[0]) >= 6
    assert f"voxel size {_expected_voxel({}):.6g}" in outs[0][0]


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (["--arg", "f_prox=0.07"], "NAME:=VALUE"),
        (["--arg", "nope:=1"], "nope"),
        (["--arg", "f_prox:=abc"], "xacro cannot expand"),
        (["--tip", "nowhere"], "nowhere"),
        (["--pad-normal", "f1_tip", "0", "0"], "pad-normal"),
    ],
)
def test_bad_model_options_are_one_line_and_write_nothing(tmp_path, extra, needle):
    """A bad --arg (form, name, value), tip or pad normal: one line, exit 2, no HTML."""
    html = tmp_path / "bad.html"
    res = _cli("show", "--model", str(GRIPPER), *TIPS, *extra, "--html", str(html), timeout=120)
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], res.stderr
    assert not html.exists()


def test_arg_for_a_plain_urdf_is_refused(tmp_path):
    """--arg applies to templates only."""
    res = _cli("show", "--urdf", str(FIXTURES / "three_finger.urdf"), "--tip", "f1_tip", "--arg", "a:=1",
               "--html", str(tmp_path / "x.html"))  # fmt: skip
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert not (tmp_path / "x.html").exists()


def test_mjcf_model_scene_draws_its_geoms(tmp_path):
    """An MJCF hand's scene: its site is a tip, and every <geom> of the file is drawn (Pinocchio's geometry)."""
    import xml.etree.ElementTree as ET

    from test_mjcf import FINGER_MJCF

    from hand_design import HandModel
    from hand_design.sampling import Sampling
    from hand_design.spec import HandSpec
    from hand_design.viz.draw import scene_geometry
    from hand_design.viz.scene import model_scene

    path = tmp_path / "finger.xml"
    path.write_text(FINGER_MJCF)
    sc, ev = model_scene(
        HandModel.load(path), HandSpec.from_tips(["tip"]), Sampling(step=math.radians(30), fit_step=True)
    )
    visual, error = scene_geometry(sc)
    assert error is None
    assert visual.ngeoms == len(ET.fromstring(FINGER_MJCF).findall(".//geom")) == 3
    assert sc.clouds["tip"].voxels.count == ev.metrics["tip"].voxels.count > 0
    assert sc.overlaps == {} and sc.thumb is None


def test_a_hand_on_a_base_frame_is_drawn_where_its_clouds_are():
    """With a base below the wrist (clouds in the base frame), the hand is drawn moved by the base's inverse: the
    tip frame drawn at q is where the chain's own kinematics put the tip, at a wrist angle that is not 0."""
    import pinocchio as pin

    from hand_design import HandModel
    from hand_design.sampling import Sampling
    from hand_design.spec import HandSpec
    from hand_design.viz.scene import model_scene

    hand = HandModel.from_urdf(FIXTURES / "three_finger.urdf")
    spec = HandSpec.from_tips(["f3_tip"], base="hand")
    sc, _ = model_scene(hand, spec, Sampling(step=math.radians(30)), joint_values={"wrist": 0.3})
    data = hand.model.createData()
    pin.framesForwardKinematics(hand.model, data, sc.q)
    drawn = sc.base @ data.oMf[hand.model.getFrameId("f3_tip")].homogeneous
    np.testing.assert_allclose(sc.base @ data.oMf[hand.model.getFrameId("hand")].homogeneous, np.eye(4), atol=1e-12)
    chain = hand.make_chain("f3", "f3_tip", base="hand")
    values = {n: sc.q[hand.model.joints[hand.model.getJointId(n)].idx_q] for n in chain.joint_names}
    np.testing.assert_allclose(drawn[:3, 3], hand.tip_position(chain, values), atol=1e-12)
    assert not np.allclose(sc.base, np.eye(4))  # the wrist turns the base


def test_the_camera_frames_what_the_base_joint_moves():
    """hand_points(below=wrist): the frames the wrist moves (f2, f3), not f1's, which hangs off the palm."""
    import pinocchio as pin

    from hand_design import HandModel
    from hand_design.viz.camera import hand_points

    model = HandModel.from_urdf(FIXTURES / "three_finger.urdf").model
    q = pin.neutral(model)
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    wrist = model.getJointId("wrist")
    moved = [data.oMf[k].translation for k, f in enumerate(model.frames) if wrist in model.supports[f.parentJoint]]
    np.testing.assert_array_equal(hand_points(model, None, q, wrist), np.array(moved))
    assert len(hand_points(model, None, q)) == model.nframes > len(moved) > 0
