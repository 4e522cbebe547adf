"""MJCF hands read by MuJoCo: one joint per hinge, checked against the same finger written as URDF and against
Pinocchio's own MJCF parser (which joins a body's hinges into one composite joint)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hand_design.exceptions import HandDesignError, ModelError
from hand_design.sources.mjcf import read_mujoco
from hand_design.sources.mjcf_geometry import mjcf_visual

pytest.importorskip("mujoco")


def load_mjcf(path, body=None):
    """The Pinocchio model of an MJCF file, as hand_design builds it."""
    return read_mujoco(path, body).model


def build_mjcf_geometry(path):
    model = load_mjcf(path)
    return model, mjcf_visual(path, model)


# One finger: "proximal" carries two hinges at its base (abduction about x, flexion about y), then two single-hinge
# bodies (the last about an unaligned axis) and a tip site. Orientations are single-axis rotations (axisangle), so
# the URDF below is its exact transcription: origin rpy "0 0 0.4" is Rz(0.4), "0.2 0 0" is Rx(0.2). The two hinges
# sit at their own points p1, p2 of the body (MuJoCo's joint pos): the body moves by T(p1) R1 T(-p1) T(p2) R2 T(-p2),
# so in URDF abd sits at pos + Rz(0.4) p1, mcp at p2 - p1 from it, and what hangs on the body is shifted by -p2.
FINGER_MJCF = """<mujoco model="finger">
  <compiler angle="radian"/>
  <worldbody>
    <body name="palm">
      <body name="proximal" pos="0.01 0.02 0.03" axisangle="0 0 1 0.4">
        <joint name="abd" type="hinge" axis="1 0 0" range="-0.3 0.4" pos="0 0.002 0"/>
        <joint name="mcp" type="hinge" axis="0 1 0" range="-0.2 1.5" pos="0 0 0.003"/>
        <inertial pos="0 0 0.02" mass="0.05" diaginertia="2e-5 2.5e-5 1e-5"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.04" size="0.008"/>
        <body name="middle" pos="0 0.001 0.04" axisangle="1 0 0 0.2">
          <joint name="pip" type="hinge" axis="0 1 0" range="0 1.6"/>
          <inertial pos="0 0 0.015" mass="0.03" diaginertia="1e-5 2e-5 1e-5"/>
          <geom type="box" pos="0 0 0.015" size="0.006 0.007 0.015"/>
          <body name="distal" pos="0.002 0 0.03">
            <joint name="dip" type="hinge" axis="0 0.8 0.6" range="0 1.2"/>
            <inertial pos="0 0 0.01" mass="0.02" diaginertia="1e-5 1e-5 5e-7"/>
            <geom type="sphere" pos="0 0 0.02" size="0.006"/>
            <site name="tip" pos="0.001 0 0.025"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""

FINGER_URDF = f"""<robot name="finger">
  <link name="palm"/>
  <joint name="abd" type="revolute"><parent link="palm"/><child link="abd_link"/>
    <origin xyz="{0.01 - 0.002 * math.sin(0.4)!r} {0.02 + 0.002 * math.cos(0.4)!r} 0.03" rpy="0 0 0.4"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.3" upper="0.4" effort="1" velocity="1"/></joint>
  <link name="abd_link"/>
  <joint name="mcp" type="revolute"><parent link="abd_link"/><child link="proximal"/>
    <origin xyz="0 -0.002 0.003"/><axis xyz="0 1 0"/><limit lower="-0.2" upper="1.5" effort="1" velocity="1"/></joint>
  <link name="proximal"><inertial><origin xyz="0 0 0.017"/><mass value="0.05"/>
    <inertia ixx="2e-5" iyy="2.5e-5" izz="1e-5" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="pip" type="revolute"><parent link="proximal"/><child link="middle"/>
    <origin xyz="0 0.001 0.037" rpy="0.2 0 0"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="1.6" effort="1" velocity="1"/></joint>
  <link name="middle"><inertial><origin xyz="0 0 0.015"/><mass value="0.03"/>
    <inertia ixx="1e-5" iyy="2e-5" izz="1e-5" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="dip" type="revolute"><parent link="middle"/><child link="distal"/>
    <origin xyz="0.002 0 0.03"/><axis xyz="0 0.8 0.6"/>
    <limit lower="0" upper="1.2" effort="1" velocity="1"/></joint>
  <link name="distal"><inertial><origin xyz="0 0 0.01"/><mass value="0.02"/>
    <inertia ixx="1e-5" iyy="1e-5" izz="5e-7" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="tip_joint" type="fixed"><parent link="distal"/><child link="tip"/>
    <origin xyz="0.001 0 0.025"/></joint>
  <link name="tip"/>
</robot>
"""


@pytest.fixture
def finger(tmp_path):
    path = tmp_path / "finger.xml"
    path.write_text(FINGER_MJCF)
    return path


def _joint_names(model):
    return [model.names[j] for j in range(1, model.njoints)]


def _random_q(lower, upper, rng, n):
    return lower + (upper - lower) * rng.random((n, len(lower)))


def test_finger_matches_the_hand_written_urdf(finger):
    """Same joints in order, same limits, and the tip's placement and 3 x n Jacobian agree to 1e-12 at 200 q."""
    import pinocchio as pin

    model = load_mjcf(finger)
    ref = pin.buildModelFromXML(FINGER_URDF)
    assert _joint_names(model) == _joint_names(ref) == ["abd", "mcp", "pip", "dip"]
    assert all(model.joints[j].nq == 1 for j in range(1, model.njoints))
    np.testing.assert_array_equal(model.lowerPositionLimit, [-0.3, -0.2, 0.0, 0.0])
    np.testing.assert_array_equal(model.upperPositionLimit, [0.4, 1.5, 1.6, 1.2])
    tip = model.getFrameId("tip")
    assert model.frames[tip].type == pin.FrameType.OP_FRAME  # an MJCF site is a frame, usable as a fingertip
    assert model.names[model.frames[tip].parentJoint] == "dip"
    rtip = ref.getFrameId("tip")
    data, rdata = model.createData(), ref.createData()
    rng = np.random.default_rng(7)
    worst_p = worst_j = worst_m = 0.0
    for q in _random_q(ref.lowerPositionLimit, ref.upperPositionLimit, rng, 200):
        jac = pin.computeFrameJacobian(model, data, q, tip, pin.LOCAL_WORLD_ALIGNED)[:3]
        rjac = pin.computeFrameJacobian(ref, rdata, q, rtip, pin.LOCAL_WORLD_ALIGNED)[:3]
        pin.updateFramePlacements(model, data)
        pin.updateFramePlacements(ref, rdata)
        worst_p = max(worst_p, np.abs(data.oMf[tip].homogeneous - rdata.oMf[rtip].homogeneous).max())
        worst_j = max(worst_j, np.abs(jac - rjac).max())
        worst_m = max(worst_m, np.abs(pin.crba(model, data, q) - pin.crba(ref, rdata, q)).max())
    assert worst_p < 1e-12 and worst_j < 1e-12
    assert worst_m < 1e-15  # inertias on the right joints: the mass matrices agree too (entries ~1e-5)


def test_model_keeps_pinocchio_composite_kinematics(finger):
    """Against Pinocchio's own parser (a composite joint): every frame, the mass matrix, and the geometry agree."""
    import pinocchio as pin

    raw = pin.buildModelFromMJCF(str(finger))
    model, visual = build_mjcf_geometry(finger)
    raw_visual = pin.buildGeomFromMJCF(raw, str(finger), pin.GeometryType.VISUAL)
    assert visual.ngeoms == raw_visual.ngeoms == FINGER_MJCF.count("<geom ")
    data, rdata = model.createData(), raw.createData()
    gdata, rgdata = visual.createData(), raw_visual.createData()
    rng = np.random.default_rng(3)
    names = [f.name for f in raw.frames if f.type != pin.FrameType.JOINT]
    for q in _random_q(raw.lowerPositionLimit, raw.upperPositionLimit, rng, 50):
        pin.framesForwardKinematics(model, data, q)
        pin.framesForwardKinematics(raw, rdata, q)
        for name in names:
            a, b = data.oMf[model.getFrameId(name)], rdata.oMf[raw.getFrameId(name)]
            np.testing.assert_allclose(a.homogeneous, b.homogeneous, atol=1e-14)
        np.testing.assert_allclose(pin.crba(model, data, q), pin.crba(raw, rdata, q), atol=1e-18)
        pin.updateGeometryPlacements(model, data, visual, gdata, q)
        pin.updateGeometryPlacements(raw, rdata, raw_visual, rgdata, q)
        for a, b in zip(gdata.oMg, rgdata.oMg):  # the same centre and axis (a capsule may be turned end to end)
            np.testing.assert_allclose(a.translation, b.translation, atol=1e-14)
            assert abs(float(a.rotation[:, 2] @ b.rotation[:, 2])) == pytest.approx(1.0, abs=1e-12)


def test_names_through_includes_and_unnamed_joints(tmp_path):
    """Joint names come from included files too; an unnamed joint takes Pinocchio's name; no names: fallbacks."""
    import pinocchio as pin

    body = (
        '<body name="b1" pos="0 0 0.1"><joint type="hinge" axis="1 0 0" range="-1 1"/>'
        '<joint name="second" type="hinge" axis="0 1 0" range="-0.5 0.5"/><site name="s" pos="0 0 0.05"/></body>'
    )
    (tmp_path / "body.xml").write_text(f"<mujoco>{body}</mujoco>")
    main = tmp_path / "main.xml"
    main.write_text(
        '<mujoco model="m"><worldbody><include file="body.xml"/></worldbody><compiler angle="radian"/></mujoco>'
    )
    with pytest.raises(RuntimeError, match="No such node"):
        pin.buildModelFromMJCF(str(main))  # Pinocchio 4.1 alone does not follow <include>
    model = load_mjcf(main)  # the compiler settings after <worldbody> apply too (angles in radians)
    assert _joint_names(model) == ["b1Joint_0", "second"]
    np.testing.assert_array_equal(model.upperPositionLimit, [1.0, 0.5])
    flat = tmp_path / "flat.xml"
    flat.write_text(f'<mujoco model="m"><compiler angle="radian"/><worldbody>{body}</worldbody></mujoco>')
    raw = pin.buildModelFromMJCF(str(flat))
    q = np.array([0.3, -0.2])
    d1, d2 = model.createData(), raw.createData()
    pin.framesForwardKinematics(model, d1, q)
    pin.framesForwardKinematics(raw, d2, q)
    expected = np.array([0, 0, 0.1]) + _rx(0.3) @ _ry(-0.2) @ np.array([0, 0, 0.05])  # by hand
    np.testing.assert_allclose(d1.oMf[model.getFrameId("s")].translation, expected, atol=1e-15)
    np.testing.assert_allclose(d2.oMf[raw.getFrameId("s")].translation, expected, atol=1e-15)


def _rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ('<mujoco><worldbody><body name="a"><joint name="j"/></body></worldbod></mujoco>', "not well-formed XML"),
        (
            '<mujoco><worldbody><body name="a"><joint name="j" type="wobble"/></body></worldbody></mujoco>',
            "invalid keyword: 'wobble'",
        ),
        ('<robot name="x"/>', "its root element is <robot>, not <mujoco>"),
        ('<mujoco><worldbody><include file="missing.xml"/></worldbody></mujoco>', "'missing.xml', which is missing"),
    ],
)
def test_bad_mjcf_is_one_line_model_error(tmp_path, text, needle):
    """Files that are not XML, that MuJoCo refuses, or that include a missing file: one-line ModelError."""
    path = tmp_path / "bad.xml"
    path.write_text(text)
    for call in (load_mjcf, build_mjcf_geometry):
        with pytest.raises(ModelError, match=needle) as info:
            call(path)
        assert isinstance(info.value, HandDesignError)
        assert "\n" not in str(info.value) and "From file" not in str(info.value)
    with pytest.raises(ModelError, match="cannot read MJCF file"):
        load_mjcf(tmp_path / "nope.xml")


def test_scenery_bodies_and_a_fixed_root_pose(tmp_path):
    """Several top-level bodies: the only jointed one that is no object is loaded; a jointless root keeps its pose
    and sites."""
    import pinocchio as pin

    hand = (
        '<body name="mount" pos="0.5 0 0.2" axisangle="0 0 1 0.5"><site name="m_site" pos="0 0 0.01"/>'
        '<body name="f" pos="0.1 0 0"><joint name="j" type="hinge" axis="0 1 0" range="-1 1"/>'
        '<site name="tip" pos="0 0 0.05"/></body></body>'
    )
    path = tmp_path / "scene.xml"
    path.write_text(
        f'<mujoco><compiler angle="radian"/><worldbody><body name="floor"><site name="mark"/></body>{hand}'
        '<body name="object"><freejoint/></body></worldbody></mujoco>'
    )
    assert _joint_names(load_mjcf(path)) == ["j"]  # the object (a free joint) is skipped: the mount is the hand
    with pytest.raises(ModelError, match="no top-level body 'nope'"):
        load_mjcf(path, body="nope")
    model = load_mjcf(path, body="mount")
    assert _joint_names(model) == ["j"]
    data = model.createData()
    pin.framesForwardKinematics(model, data, np.array([0.4]))
    rz = np.array([[math.cos(0.5), -math.sin(0.5), 0], [math.sin(0.5), math.cos(0.5), 0], [0, 0, 1]])
    mount = np.array([0.5, 0, 0.2])
    expected_tip = mount + rz @ (np.array([0.1, 0, 0]) + _ry(0.4) @ np.array([0, 0, 0.05]))  # by hand
    np.testing.assert_allclose(data.oMf[model.getFrameId("tip")].translation, expected_tip, atol=1e-15)
    np.testing.assert_allclose(
        data.oMf[model.getFrameId("m_site")].translation, mount + np.array([0, 0, 0.01]), atol=1e-15
    )
    # Pinocchio alone reads the first body (the floor) and nothing else.
    assert pin.buildModelFromMJCF(str(path)).nq == 0


def test_mjcf_hand_is_drawn_and_framed(tmp_path):
    """The model's geometry draws in meshcat; a floor plane is neither drawn nor framed."""
    import pinocchio as pin

    from hand_design.viz.camera import bounds, camera_placement, hand_points
    from hand_design.viz.draw import draw_model, open_viewer, set_camera
    from hand_design.viz.pose import joint_pose
    from hand_design.viz.server import MeshcatServer

    plain = tmp_path / "finger.xml"
    plain.write_text(FINGER_MJCF)
    floor = tmp_path / "floor.xml"
    floor.write_text(FINGER_MJCF.replace("<worldbody>", '<worldbody><geom name="floor" type="plane" size="1 1 1"/>'))
    model, visual = build_mjcf_geometry(plain)
    fmodel, fvisual = build_mjcf_geometry(floor)
    assert fvisual.ngeoms == visual.ngeoms == 3
    q = joint_pose(model, "mid")
    np.testing.assert_allclose(q, (model.lowerPositionLimit + model.upperPositionLimit) / 2)
    lo, hi = bounds(hand_points(fmodel, fvisual, q))
    np.testing.assert_array_equal((lo, hi), bounds(hand_points(model, visual, q)))
    # The sphere on the distal body (radius 0.006 at z = 0.02) is inside the framed box.
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    centre = data.oMf[model.getFrameId("distal")].act(np.array([0.0, 0.0, 0.02]))
    assert np.all(centre - 0.006 >= lo - 1e-15) and np.all(centre + 0.006 <= hi + 1e-15)
    placement = camera_placement(hand_points(model, visual, q))

    class Recorder:
        def __init__(self, vis):
            self.vis, self.paths = vis, []

        def __getitem__(self, path):
            self.paths.append(path)
            return self.vis[path]

        def __getattr__(self, name):
            return getattr(self.vis, name)

    with MeshcatServer.start() as server:
        rec = Recorder(open_viewer(server.zmq_url))
        draw_model(rec, fmodel, fvisual, q, "hand")
        set_camera(rec, placement.target, placement.eye, near=placement.near, far=placement.far)
        assert len(rec.vis.static_html()) > 10_000
    drawn = {p.rsplit("/", 1)[-1] for p in rec.paths if p.startswith("hand/visuals/")}
    assert drawn == {o.name for o in fvisual.geometryObjects}


def test_evaluate_model_gives_the_same_numbers_for_mjcf_and_urdf(finger, tmp_path, capsys):
    """evaluate-model on the MJCF finger and on its URDF twin: identical rank, W, s, voxels and volume."""
    import json

    from hand_design import cli

    urdf = tmp_path / "finger.urdf"
    urdf.write_text(FINGER_URDF)
    out = []
    for path in (finger, urdf):
        args = ["evaluate-model", str(path), "--tip", "tip", "--step", "10", "--fit-step", "--voxel", "0.002", "--json"]
        assert cli.main(args) == 0
        out.append(json.loads(capsys.readouterr().out)["tips"]["tip"])
    mj, ur = out
    assert mj["joints"] == ur["joints"] and mj["rank"] == ur["rank"] == 3
    assert mj["voxels"] == ur["voxels"] and mj["configurations"] == ur["configurations"]
    for key in ("manipulability", "sensitivity", "volume"):
        assert math.isclose(mj[key], ur[key], rel_tol=1e-12), key
