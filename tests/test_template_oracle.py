"""Checks of the template oracle (``tests/template_oracle.py``) against hand computations.

The oracle is the ground truth for ``hand-design optimise`` over Xacro templates, so it
is checked here against closed forms written in this file: a finger (abduction, MCP,
PIP and a DIP that mimics the PIP) whose tip position, manipulability and distal column
are trigonometric sums; voxel sets of known points; hand-listed design enumerations.
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import template_oracle as oracle
import xacro

TEMPLATES = Path(__file__).resolve().parents[1] / "examples" / "templates"

#: A finger at the origin (abduction about y, then MCP, PIP, DIP about x; DIP = ratio * PIP)
#: and a plain 3R thumb at (th_x, th_y, 0), turned by pi about z so that it closes towards the finger.
#: Moving the thumb away (th_x = 1 m) also lengthens its distal link (0.03 + 0.05 th_x), so such a design
#: has no overlap but the largest z1, z2w and z3: the normalisers must leave it out.
TEMPLATE = """<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="oracle_test">
  <xacro:arg name="l1" default="0.05"/>
  <xacro:arg name="l2" default="0.03"/>
  <xacro:arg name="l3" default="0.02"/>
  <xacro:arg name="ratio" default="0.6"/>
  <xacro:arg name="th_x" default="0.0"/>
  <xacro:arg name="th_y" default="-0.03"/>
  <xacro:macro name="rev" params="name parent child xyz rpy axis lower upper">
    <joint name="${name}" type="revolute">
      <parent link="${parent}"/><child link="${child}"/>
      <origin xyz="${xyz}" rpy="${rpy}"/><axis xyz="${axis}"/>
      <limit lower="${lower}" upper="${upper}" effort="1" velocity="1"/>
    </joint>
    <link name="${child}"/>
  </xacro:macro>
  <link name="base"/>
  <xacro:rev name="f_abd" parent="base" child="f_k" xyz="0 0 0" rpy="0 0 0" axis="0 1 0" lower="-0.5" upper="0.5"/>
  <xacro:rev name="f_mcp" parent="f_k" child="f_p" xyz="0 0 0" rpy="0 0 0" axis="1 0 0" lower="-0.3" upper="1.2"/>
  <xacro:rev name="f_pip" parent="f_p" child="f_m" xyz="0 0 $(arg l1)" rpy="0 0 0" axis="1 0 0" lower="0" upper="1.4"/>
  <joint name="f_dip" type="revolute">
    <parent link="f_m"/><child link="f_d"/>
    <origin xyz="0 0 $(arg l2)" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="1.4" effort="1" velocity="1"/>
    <mimic joint="f_pip" multiplier="$(arg ratio)"/>
  </joint>
  <link name="f_d"/>
  <joint name="f_tip_joint" type="fixed">
    <parent link="f_d"/><child link="f_tip"/><origin xyz="0 0 $(arg l3)" rpy="0 0 0"/>
  </joint>
  <link name="f_tip"/>
  <xacro:rev name="th_abd" parent="base" child="th_k" xyz="$(arg th_x) $(arg th_y) 0" rpy="0 0 ${pi}"
             axis="0 1 0" lower="-0.5" upper="0.5"/>
  <xacro:rev name="th_mcp" parent="th_k" child="th_p" xyz="0 0 0" rpy="0 0 0" axis="1 0 0" lower="0" upper="1.5"/>
  <xacro:rev name="th_pip" parent="th_p" child="th_d" xyz="0 0 0.04" rpy="0 0 0" axis="1 0 0" lower="0" upper="1.5"/>
  <joint name="th_tip_joint" type="fixed">
    <parent link="th_d"/><child link="th_tip"/><origin xyz="0 0 ${0.03 + 0.05 * $(arg th_x)}" rpy="0 0 0"/>
  </joint>
  <link name="th_tip"/>
</robot>
"""

#: The finger's grids at a 30 degree step, by hand: [-0.5, 0.5] in 2 intervals (1 / 0.5236 = 1.91),
#: [-0.3, 1.2] in 3 (1.5 / 0.5236 = 2.86), [0, 1.4] in 3 (2.67).
ABD = [-0.5, 0.0, 0.5]
MCP = [-0.3, 0.2, 0.7, 1.2]
PIP = [0.0, 1.4 / 3, 2.8 / 3, 1.4]


def write_space(tmp_path: Path, body: str, *, voxel: float = 0.01, weights=(0.33, 0.33, 0.33)) -> Path:
    (tmp_path / "t.urdf.xacro").write_text(TEMPLATE)
    path = tmp_path / "space.toml"
    path.write_text(
        f"""
[hand]
model = "t.urdf.xacro"
thumb = "th_tip"
tips = ["f_tip"]
step_deg = 30
voxel = {voxel}
pad_normal = {{ th_tip = "flexion", f_tip = "flexion" }}
args = {{ }}
[optimiser]
method = "exhaustive"
[objective]
weights = {list(weights)}
finger_terms = "mean"
[normalisation]
method = "space"
{body}
"""
    )
    return path


def finger_closed_form(l1, l2, l3, r, a, q1, q2):
    """Tip position, |det J| and the PIP column of the finger, by trigonometry.

    In the abduction-rotated plane the tip is (0, -u, v) with u = sum l_i sin(phi_i),
    v = sum l_i cos(phi_i), phi = (q1, q1 + q2, q1 + q2 + r q2); the abduction Ry(a) maps it to
    (v sin a, -u, v cos a). The abduction column (v cos a, 0, -v sin a) is orthogonal to the
    plane, so |det J| = |v| |det of the planar 2 x 2 Jacobian|.
    """
    p1, p2, p3 = q1, q1 + q2, q1 + q2 + r * q2
    u = l1 * math.sin(p1) + l2 * math.sin(p2) + l3 * math.sin(p3)
    v = l1 * math.cos(p1) + l2 * math.cos(p2) + l3 * math.cos(p3)
    du1 = l1 * math.cos(p1) + l2 * math.cos(p2) + l3 * math.cos(p3)
    dv1 = -u
    du2 = l2 * math.cos(p2) + (1 + r) * l3 * math.cos(p3)
    dv2 = -(l2 * math.sin(p2) + (1 + r) * l3 * math.sin(p3))
    det = abs(v) * abs(du1 * dv2 - dv1 * du2)
    # d/dq2 of (v sin a, -u, v cos a)
    col2 = (dv2 * math.sin(a), -du2, dv2 * math.cos(a))
    return (v * math.sin(a), -u, v * math.cos(a)), det, col2


def test_joint_grid_fits_the_step_and_keeps_both_ends():
    """A range the step does not divide gets the largest even step below it; a float-exact divisor keeps its step."""
    np.testing.assert_allclose(oracle.joint_grid(0.0, 1.4, math.radians(30)), PIP, rtol=0, atol=1e-15)
    np.testing.assert_allclose(oracle.joint_grid(-0.3, 1.2, math.radians(30)), MCP, rtol=0, atol=1e-15)
    g = oracle.joint_grid(math.radians(-50), math.radians(100), math.radians(10))  # 15.000000000000002 steps
    assert len(g) == 16
    np.testing.assert_allclose(np.diff(g), math.radians(10), rtol=1e-14)
    assert list(oracle.joint_grid(0.2, 0.2, 0.1)) == [0.2]
    # limits in radians: 1.5708 is 6 steps of 15 deg to within 1.2e-5 rad: 6 intervals, not 7
    np.testing.assert_allclose(oracle.joint_grid(0.0, 1.5708, math.radians(15)), np.linspace(0, 1.5708, 7), atol=0)


def test_finger_chain_matches_closed_form(tmp_path):
    """W, s and the voxel set of the mimic finger equal the trigonometric closed form on the hand-made grid."""
    l1, l2, l3, r, voxel = 0.05, 0.03, 0.02, 0.6, 0.01
    space = oracle.read_space(
        write_space(tmp_path, '[[variable]]\nname = "l1"\nlower = 0.05\nupper = 0.05\nstep = 0.01')
    )
    _, chains = oracle.design_terms(space, {"l1": l1})
    f = chains["f_tip"]
    assert f.joints == ("f_abd", "f_mcp", "f_pip")
    assert f.samples == (3, 4, 4)
    ws, vox = [], set()
    for a, q1, q2 in itertools.product(ABD, MCP, PIP):
        p, det, _ = finger_closed_form(l1, l2, l3, r, a, q1, q2)
        ws.append(det)
        vox.add(tuple(math.floor(c / voxel + 1e-9) for c in p))
    assert f.manipulability == pytest.approx(sum(ws) / len(ws), rel=1e-12)
    assert f.voxels == vox
    assert f.volume == pytest.approx(len(vox) * voxel**3, rel=1e-15)
    # s: abduction held at 0, MCP x PIP grid; the distal column is the PIP's (it drives the DIP)
    norms = [math.hypot(*finger_closed_form(l1, l2, l3, r, 0.0, q1, q2)[2]) for q1, q2 in itertools.product(MCP, PIP)]
    assert f.sensitivity == pytest.approx(sum(norms) / len(norms), rel=1e-12)


def test_positions_match_pinocchio_with_native_mimic():
    """The closed form agrees with Pinocchio's own mimic joints at random configurations (a check of the check)."""
    l1, l2, l3, r = 0.05, 0.03, 0.02, 0.6
    doc = xacro.parse(TEMPLATE)
    xacro.process_doc(doc)
    model = pin.buildModelFromXML(doc.toxml(), mimic=True)
    data = model.createData()
    fid = model.getFrameId("f_tip")
    rng = np.random.default_rng(3)
    for _ in range(5):
        a, q1, q2 = rng.uniform(-1, 1, 3)
        q = pin.neutral(model)
        for name, value in (("f_abd", a), ("f_mcp", q1), ("f_pip", q2)):
            q[model.joints[model.getJointId(name)].idx_q] = value
        pin.framesForwardKinematics(model, data, q)
        p, _, _ = finger_closed_form(l1, l2, l3, r, a, q1, q2)
        np.testing.assert_allclose(data.oMf[fid].translation, p, rtol=0, atol=1e-15)


MASK_TEMPLATE = """<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="mask">
  <link name="base"/><link name="a"/><link name="b"/><link name="c"/><link name="tip"/>
  <joint name="m_flex" type="revolute"><parent link="base"/><child link="a"/><origin xyz="0 0 0"/>
    <axis xyz="1 0 0"/><limit lower="0" upper="1.2" effort="1" velocity="1"/></joint>
  <joint name="m_abd" type="revolute"><parent link="a"/><child link="b"/><origin xyz="0 0 0.04"/>
    <axis xyz="0 1 0"/><limit lower="-0.6" upper="0.6" effort="1" velocity="1"/></joint>
  <joint name="m_dist" type="revolute"><parent link="b"/><child link="c"/><origin xyz="0 0 0.03"/>
    <axis xyz="1 0 0"/><limit lower="0" upper="1.2" effort="1" velocity="1"/>
    <mimic joint="m_flex" multiplier="1"/></joint>
  <joint name="t" type="fixed"><parent link="c"/><child link="tip"/><origin xyz="0 0 0.02"/></joint>
</robot>"""


def test_sensitivity_holds_abduction_at_zero(tmp_path):
    """s averages over the flexion grid only (``*_abd`` held at 0): an abduction between two coupled joints matters.

    The distal joint m_dist follows m_flex, so the distal column is d p / d q_flex; it is
    checked by central differences of Pinocchio's tip position, with m_abd = 0 and
    q_flex on [0, 1.2] in 3 intervals (1.2 / 0.5236 = 2.29).
    """
    (tmp_path / "mask.urdf.xacro").write_text(MASK_TEMPLATE)
    space = oracle.Space(tmp_path / "mask.urdf.xacro", "tip", (), math.radians(30), 0.01, {}, (1, 1, 1), (), ())
    doc = oracle.expand(space.template, {})
    model = pin.buildModelFromXML(doc.toxml())
    m = oracle.chain_metrics(model, oracle.mimic_table(doc), "tip", space)
    assert m.joints == ("m_flex", "m_abd") and m.samples == (4, 4)
    data = model.createData()
    fid = model.getFrameId("tip")

    def tip(q_flex: float, q_abd: float) -> np.ndarray:
        pin.framesForwardKinematics(model, data, np.array([q_flex, q_abd, q_flex]))
        return data.oMf[fid].translation.copy()

    h = 1e-6
    norms = [np.linalg.norm((tip(q + h, 0.0) - tip(q - h, 0.0)) / (2 * h)) for q in (0.0, 0.4, 0.8, 1.2)]
    assert m.sensitivity == pytest.approx(sum(norms) / 4, rel=1e-8)
    everywhere = [
        np.linalg.norm((tip(q + h, a) - tip(q - h, a)) / (2 * h))
        for q in (0, 0.4, 0.8, 1.2)
        for a in (-0.6, -0.2, 0.2, 0.6)
    ]
    assert abs(sum(everywhere) / 16 - m.sensitivity) > 1e-4  # the mask changes the answer here


def test_voxels_of_known_points_on_faces(tmp_path):
    """An arm of 0.1 about z sampled at 0, 30, 60, 90 deg: voxels (2,0,0), (1,1,0), (0,2,0) at an edge of 0.05."""
    (tmp_path / "arm.urdf.xacro").write_text(
        """<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="arm">
  <link name="base"/><link name="arm"/><link name="tip"/>
  <joint name="q" type="revolute"><parent link="base"/><child link="arm"/><origin xyz="0 0 0"/>
    <axis xyz="0 0 1"/><limit lower="0" upper="${pi/2}" effort="1" velocity="1"/></joint>
  <joint name="t" type="fixed"><parent link="arm"/><child link="tip"/><origin xyz="0.1 0 0.01"/></joint>
</robot>"""
    )
    space = oracle.Space(tmp_path / "arm.urdf.xacro", "tip", (), math.radians(30), 0.05, {}, (1, 1, 1), (), ())
    model = pin.buildModelFromXML(oracle.expand(space.template, {}).toxml())
    m = oracle.chain_metrics(model, {}, "tip", space)
    # points (0.1, 0), (0.0866, 0.05), (0.05, 0.0866), (0, 0.1): 0.05 / 0.05 is a face, floor(1 + 1e-9) = 1
    assert m.voxels == {(2, 0, 0), (1, 1, 0), (0, 2, 0)}
    assert m.samples == (4,)
    assert m.manipulability == 0.0  # one column: no 3 x 3 minor


def test_enumeration_lists_the_designs_by_hand(tmp_path):
    """Integer-step grids, product in declaration order, sum / order / minimum / maximum within 1e-9."""
    body = """
[[variable]]
name = "l1"
lower = 0.03
upper = 0.06
step = 0.01
[[variable]]
name = "l2"
lower = 0.02
upper = 0.05
step = 0.01
[[variable]]
name = "ratio"
lower = 0.5
upper = 1.0
step = 0.25
[[constraint]]
kind = "sum"
parameters = ["l1", "l2"]
value = 0.08
[[constraint]]
kind = "order"
parameters = ["l1", "l2"]
[[constraint]]
kind = "maximum"
parameters = ["ratio"]
value = 0.75
[[constraint]]
kind = "minimum"
parameters = ["l2"]
value = 0.03
"""
    designs = oracle.enumerate_designs(oracle.read_space(write_space(tmp_path, body)))
    # l1 + l2 = 0.08 with l1 >= l2 >= 0.03: (0.04, 0.04), (0.05, 0.03); ratio 0.5 or 0.75
    want = [(0.04, 0.04, 0.5), (0.04, 0.04, 0.75), (0.05, 0.03, 0.5), (0.05, 0.03, 0.75)]
    assert [(d["l1"], d["l2"], d["ratio"]) for d in designs] == want


def test_terms_normalisation_and_optimum(tmp_path):
    """Terms from the chain metrics, infeasible designs left out of the normalisers, f and its argmax by hand."""
    body = """
[[variable]]
name = "l1"
lower = 0.04
upper = 0.06
step = 0.01
[[variable]]
name = "th_x"
lower = 0.0
upper = 1.0
step = 1.0
"""
    weights = (0.5, 0.3, 0.2)
    r = oracle.run(write_space(tmp_path, body, voxel=0.03, weights=weights), keep_chains=True)
    assert [(d["l1"], d["th_x"]) for d in r.designs] == [
        (0.04, 0.0),
        (0.04, 1.0),
        (0.05, 0.0),
        (0.05, 1.0),
        (0.06, 0.0),
        (0.06, 1.0),
    ]
    v3 = 0.03**3
    for d, t, ch in zip(r.designs, r.terms, r.chains):
        th, fi = ch["th_tip"], ch["f_tip"]
        overlap = len(th.voxels & fi.voxels) * v3
        assert t.overlaps == (overlap,)
        assert t.feasible == (overlap > 0) == (d["th_x"] == 0.0)  # a thumb a metre away meets nothing
        assert t.z1 == pytest.approx((th.manipulability + fi.manipulability) / 2, rel=1e-15)
        assert t.z2w == pytest.approx((th.volume + fi.volume) / 2, rel=1e-15)
        assert t.z2 == pytest.approx(t.z2w / 2 + overlap / 2, rel=1e-15)
        assert t.z3 == pytest.approx((th.sensitivity + fi.sensitivity) / 2, rel=1e-15)
    ok = [t for t in r.terms if t.feasible]
    z_m, z_w, z_s = max(t.z1 for t in ok), max(t.z2w for t in ok) + max(t.z2o for t in ok), max(t.z3 for t in ok)
    assert r.normalisers == pytest.approx((z_m, z_w, z_s), rel=1e-15)
    f = [0.5 * t.z1 / z_m + 0.3 * t.z2 / z_w - 0.2 * t.z3 / z_s if t.feasible else None for t in r.terms]
    for got, want in zip(r.terms, f):
        assert (got.f is None and want is None) or got.f == pytest.approx(want, rel=1e-12)
    best = max((v, -i) for i, v in enumerate(f) if v is not None)
    assert r.best == -best[1] and r.feasible == 3


def test_example_spaces_enumerate_as_documented():
    """gripper3: 7 finger splits x 5 thumb splits x 3 gaps; hand4: the 8 ordered triples summing to 0.09 x 6 ratios."""
    g = oracle.enumerate_designs(oracle.read_space(TEMPLATES / "gripper3_space.toml"))
    assert len(g) == 7 * 5 * 3
    assert all(
        abs(d["f_prox"] + d["f_dist"] - 0.09) < 1e-12 and abs(d["th_prox"] + d["th_dist"] - 0.08) < 1e-12 for d in g
    )
    h = oracle.enumerate_designs(oracle.read_space(TEMPLATES / "hand4_space.toml"))
    triples = [
        (40, 25, 25),
        (40, 30, 20),
        (40, 35, 15),
        (45, 25, 20),
        (45, 30, 15),
        (50, 20, 20),
        (50, 25, 15),
        (55, 20, 15),
    ]
    ratios = [0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
    want = [(p / 1000, m / 1000, d / 1000, k) for p, m, d in triples for k in ratios]
    assert [(d["f_prox"], d["f_mid"], d["f_dist"], d["dip_ratio"]) for d in h] == want


def test_example_templates_build_with_their_tips_and_mimics():
    """Both templates expand, build, name their tips, and the DIP mimic carries dip_ratio."""
    doc = oracle.expand(TEMPLATES / "gripper3.urdf.xacro", {"f_prox": "0.055"})
    model = pin.buildModelFromXML(doc.toxml())
    assert model.nq == 9
    assert all(model.existFrame(t) for t in ("f1_tip", "f2_tip", "th_tip"))
    doc = oracle.expand(TEMPLATES / "hand4_mimic.urdf.xacro", {"dip_ratio": "0.8"})
    mimic = oracle.mimic_table(doc)
    assert mimic == {f"{f}_dip": (f"{f}_pip", 0.8, 0.0) for f in ("index", "middle", "ring", "little")}
    model = pin.buildModelFromXML(doc.toxml(), mimic=True)
    assert all(model.existFrame(f"{t}_tip") for t in ("th", "index", "middle", "ring", "little"))
