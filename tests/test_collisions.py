"""Collision-free workspaces: exact sets of colliding angles, and independent coal and MuJoCo loops.

Every expected set here is computed by the test itself: a closed-form sphere-box distance for a planar finger,
a Pinocchio + coal loop over the URDF's own link tree for Allegro, and MuJoCo's contacts for an MJCF finger.
"""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest
from hand_utils import evaluate_tips

from hand_design import HandModel
from hand_design.cli import main
from hand_design.exceptions import ModelError, UnknownNameError
from hand_design.sampling import Sampling

L1, L2, R = 0.04, 0.03, 0.006
BOX_LO, BOX_HI = np.array([0.005, -0.05, -0.05]), np.array([0.1, 0.05, 0.05])

# A planar 2R finger (axes y) on a palm box beside it: folding forward (q1 > 0) drives the tip sphere into the box.
PLANAR = f"""<robot name="planar">
  <link name="palm"><collision><origin xyz="{(BOX_LO[0] + BOX_HI[0]) / 2} 0 0"/>
    <geometry><box size="{BOX_HI[0] - BOX_LO[0]} 0.1 0.1"/></geometry></collision></link>
  <joint name="j1" type="revolute"><parent link="palm"/><child link="l1"/><axis xyz="0 1 0"/>
    <limit lower="{-math.pi / 2!r}" upper="{math.pi / 2!r}" effort="1" velocity="1"/></joint>
  <link name="l1"><collision><origin xyz="0 0 0.02"/><geometry><sphere radius="0.004"/></geometry></collision></link>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0 0 {L1}"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="{math.radians(140)!r}" effort="1" velocity="1"/></joint>
  <link name="l2"><collision><origin xyz="0 0 {L2}"/><geometry><sphere radius="{R}"/></geometry></collision></link>
  <joint name="tj" type="fixed"><parent link="l2"/><child link="tip"/><origin xyz="0 0 {L2}"/></joint>
  <link name="tip"/>
</robot>
"""


@pytest.fixture
def planar(tmp_path):
    path = tmp_path / "planar.urdf"
    path.write_text(PLANAR)
    return path


@pytest.mark.parametrize("engine", ["compiled", "numpy", "reference"])
@pytest.mark.parametrize("mode", ["palm", "self"])
def test_planar_finger_folding_into_the_palm_box(planar, engine, mode):
    """The free configurations are exactly those whose tip sphere stays out of the box (closed form)."""
    step, size = math.radians(10), 0.004
    q1 = np.radians(np.arange(-90, 91, 10))
    q2 = np.radians(np.arange(0, 141, 10))
    pts, w = [], []
    for a, b in itertools.product(q1, q2):
        p = np.array([L1 * math.sin(a) + L2 * math.sin(a + b), 0.0, L1 * math.cos(a) + L2 * math.cos(a + b)])
        gap = np.linalg.norm(p - np.clip(p, BOX_LO, BOX_HI))
        assert abs(gap - R) > 1e-9  # no grid point touches the box exactly
        if gap > R:
            pts.append(p)
            w.append(L1 * L2 * abs(math.sin(b)))  # sqrt(det(J J^T)) of the planar 2R chain
    total = len(q1) * len(q2)
    assert 0 < len(pts) < total  # some configurations collide
    r = evaluate_tips(HandModel.load(planar), ["tip"], step=step, voxel_size=size, engine=engine, collisions=mode)
    m = r.chains["tip"]
    assert m.n_configurations == len(pts)
    assert m.collision_free_fraction == pytest.approx(len(pts) / total, rel=1e-15)
    expected = {tuple(int(x) for x in v) for v in np.floor(np.array(pts) / size + 1e-9)}
    assert {tuple(int(x) for x in v) for v in m.voxels.indices} == expected
    assert m.manipulability == pytest.approx(float(np.mean(w)), rel=1e-10)


def test_collisions_none_counts_every_configuration(planar):
    r = evaluate_tips(HandModel.load(planar), ["tip"], step=math.radians(10), voxel_size=0.004)
    assert r.chains["tip"].n_configurations == 19 * 15 and r.chains["tip"].collision_free_fraction is None


ALLEGRO = "example-robot-data:robots/allegro_hand_description/urdf/allegro_right_hand.urdf"


def _allegro():
    from hand_design.sources.models import installed_path

    path = installed_path(ALLEGRO)
    if path is None:
        pytest.skip("example-robot-data is not installed")
    return path


@pytest.mark.parametrize("tip,mode", [("link_15.0_tip", "self"), ("link_15.0_tip", "palm"), ("link_3.0_tip", "self")])
def test_allegro_against_a_coal_loop_over_the_urdf_link_tree(tip, mode):
    """An independent loop: every pair of the URDF's collision objects, filtered by the test's own rules."""
    import xml.etree.ElementTree as ET

    import pinocchio as pin

    path = _allegro()
    hand = HandModel.load(path)
    step, size = math.radians(20), 0.005
    r = evaluate_tips(hand, [tip], step=step, voxel_size=size, fit_step=True, collisions=mode, engine="reference")
    chain = r.definitions[tip]
    model = hand.model
    geom = pin.buildGeomFromUrdf(model, str(path), pin.GeometryType.COLLISION)
    parent = {j.find("child").get("link"): j.find("parent").get("link") for j in ET.parse(path).getroot().iter("joint")}
    link = {i: model.frames[g.parentFrame].name for i, g in enumerate(geom.geometryObjects)}
    chain_links, t = set(), model.frames[model.getFrameId(tip)].name
    while t in parent:  # the tip's links up to the palm, which every finger and the thumb hang from
        chain_links.add(t)
        t = parent[t]
    assert t == "palm_link"

    def rigid(a):  # a fixed joint's child is one body with its parent (the *_tip links)
        while a in parent and ET.parse(path).getroot().find(f"joint/child[@link='{a}']/..").get("type") == "fixed":
            a = parent[a]
        return a

    pairs = []
    for i, j in itertools.combinations(range(len(geom.geometryObjects)), 2):
        a, b = rigid(link[i]), rigid(link[j])
        if a not in chain_links:
            a, b = b, a
        allowed = {"palm_link"} | (chain_links if mode == "self" else set())
        if a in chain_links and b in allowed and a != b and parent.get(a) != b and parent.get(b) != a:
            pairs.append((i, j))
    for i, j in pairs:
        geom.addCollisionPair(pin.CollisionPair(i, j))
    data, gdata = model.createData(), pin.GeometryData(geom)
    q = pin.neutral(model)
    pin.computeCollisions(model, data, geom, gdata, q, False)
    rest = {k for k, res in enumerate(gdata.collisionResults) if res.isCollision()}  # overlapping at rest: skipped
    axes = [np.linspace(lo, hi, n) for lo, hi, n in zip(chain.lower, chain.upper, r.samples[tip])]
    ids = [model.getJointId(n) for n in chain.joint_names]
    free_pts = []
    for values in itertools.product(*axes):
        q = pin.neutral(model)
        for jid, v in zip(ids, values):
            q[model.joints[jid].idx_q] = v
        pin.computeCollisions(model, data, geom, gdata, q, False)
        if not any(res.isCollision() for k, res in enumerate(gdata.collisionResults) if k not in rest):
            pin.framesForwardKinematics(model, data, q)
            free_pts.append(data.oMf[model.getFrameId(tip)].translation.copy())
    m = r.chains[tip]
    assert 0 < m.n_configurations == len(free_pts) < math.prod(r.samples[tip])
    expected = {tuple(int(x) for x in v) for v in np.floor(np.array(free_pts) / size + 1e-9)}
    assert {tuple(int(x) for x in v) for v in m.voxels.indices} == expected


@pytest.mark.parametrize("tip", ["link_15.0_tip", "link_3.0_tip"])
def test_allegro_compiled_capsules_only_add_collisions(tip):
    """The compiled engine's stand-ins enclose Allegro's boxes: its free set lies within the exact one."""
    hand = HandModel.load(_allegro())
    kw = dict(step=math.radians(20), voxel_size=0.005, fit_step=True, collisions="self")
    exact = evaluate_tips(hand, [tip], engine="reference", **kw).chains[tip]
    approx = evaluate_tips(hand, [tip], engine="compiled", **kw).chains[tip]
    assert 0 < approx.n_configurations <= exact.n_configurations
    assert set(approx.voxels.keys.tolist()) <= set(exact.voxels.keys.tolist())


MJCF_FINGER = """<mujoco>
  <compiler angle="radian"/>
  <worldbody>
    <body name="palm"><geom type="box" size="0.03 0.04 0.01" pos="0.02 0 -0.012"/>
      <body name="p1"><joint name="m1" axis="0 1 0" range="-1.2 1.57"/>
        <geom type="capsule" fromto="0 0 0.004 0 0 0.036" size="0.006"/>
        <body name="p2" pos="0 0 0.04"><joint name="m2" axis="0 1 0" range="0 2.6"/>
          <geom type="capsule" fromto="0 0 0.004 0 0 0.026" size="0.006"/>
          <body name="p3" pos="0 0 0.03"><joint name="m3" axis="0 1 0" range="0 2.6"/>
            <geom type="capsule" fromto="0 0 0.004 0 0 0.02" size="0.005"/><site name="tip" pos="0 0 0.025"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


@pytest.mark.parametrize("engine", ["compiled", "reference"])
@pytest.mark.parametrize("mode", ["palm", "self"])
def test_mjcf_capsule_finger_against_mujoco_contacts(tmp_path, mode, engine):
    """MuJoCo's own collision detection (mj_collision) decides which configurations collide.

    MuJoCo does not filter a static body's contacts with its children; adjacent links are never tested here, so
    the test drops parent-child contacts itself.
    """
    mujoco = pytest.importorskip("mujoco")
    path = tmp_path / "finger.xml"
    path.write_text(MJCF_FINGER)
    hand = HandModel.load(path)
    step, size = math.radians(15), 0.004
    r = evaluate_tips(hand, ["tip"], step=step, voxel_size=size, fit_step=True, collisions=mode, engine=engine)
    chain = r.definitions["tip"]
    m = mujoco.MjModel.from_xml_path(str(path))
    d = mujoco.MjData(m)
    palm = m.body("palm").id
    axes = [np.linspace(lo, hi, n) for lo, hi, n in zip(chain.lower, chain.upper, r.samples["tip"])]
    free = []
    for values in itertools.product(*axes):
        d.qpos[:] = values
        mujoco.mj_kinematics(m, d)
        mujoco.mj_collision(m, d)
        pairs = [(int(m.geom_bodyid[c.geom1]), int(m.geom_bodyid[c.geom2])) for c in d.contact[: d.ncon]]
        apart = [{a, b} for a, b in pairs if m.body_parentid[a] != b and m.body_parentid[b] != a]
        hits = [b for b in apart if mode == "self" or palm in b]
        if not hits:
            free.append(d.site_xpos[m.site("tip").id].copy())
    got = r.chains["tip"]
    assert 0 < got.n_configurations == len(free) < math.prod(r.samples["tip"])
    expected = {tuple(int(x) for x in v) for v in np.floor(np.array(free) / size + 1e-9)}
    assert {tuple(int(x) for x in v) for v in got.voxels.indices} == expected


def test_cli_collisions_json_and_bad_values(planar, capsys):
    args = ["evaluate-model", str(planar), "--tip", "tip", "--step", "10", "--voxel", "0.004", "--json"]
    assert main([*args, "--collisions", "palm"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["collisions"] == "palm" and 0 < out["tips"]["tip"]["collision_free_fraction"] < 1
    with pytest.raises(SystemExit) as exit_info:
        main([*args, "--collisions", "elbow"])
    assert exit_info.value.code == 2 and "invalid choice: 'elbow'" in capsys.readouterr().err
    with pytest.raises(UnknownNameError, match="collisions"):
        Sampling(collisions="elbow")


def test_a_collision_mesh_that_cannot_be_read_names_its_link(planar, tmp_path, capsys):
    text = PLANAR.replace(
        '<geometry><sphere radius="0.004"/></geometry>', '<geometry><mesh filename="gone.stl"/></geometry>'
    )
    path = tmp_path / "broken.urdf"
    path.write_text(text)
    hand = HandModel.load(path)
    from hand_design.collisions import HandGeometry

    with pytest.raises(ModelError, match=r"'gone\.stl' of link 'l1'"):
        HandGeometry.of(hand)
    args = ["evaluate-model", str(path), "--tip", "tip", "--step", "10", "--voxel", "0.004", "--collisions", "self"]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "--skip-missing-geometry" in err
    assert main([*args, "--skip-missing-geometry"]) == 0


def test_capsule_and_box_distances_against_coal():
    """The compiled engine's segment-segment and segment-box distances equal coal's capsule distances."""
    pytest.importorskip("numba")
    from hand_design.capsules import box_shape, capsule_shape, coal_distance
    from hand_design.engines._collide import seg_box2, seg_seg2

    rng = np.random.default_rng(7)
    w = np.empty((3, 3))
    for _ in range(300):
        p1, q1, p2, q2 = rng.normal(scale=0.05, size=(4, 3))
        if rng.random() < 0.2:
            q1 = p1.copy()  # a sphere
        r1, r2 = rng.uniform(0.001, 0.02, size=2)
        gap = coal_distance(capsule_shape(p1, q1, r1), capsule_shape(p2, q2, r2))
        if gap > 1e-9:
            assert math.sqrt(seg_seg2(p1, q1, p2, q2, w)) - r1 - r2 == pytest.approx(gap, abs=1e-9)
        else:
            assert seg_seg2(p1, q1, p2, q2, w) <= (r1 + r2 + 1e-9) ** 2
        rot = np.linalg.qr(rng.normal(size=(3, 3)))[0]
        half = rng.uniform(0.005, 0.04, size=3)
        centre = rng.normal(scale=0.05, size=3)
        gap = coal_distance(capsule_shape(p1, q1, r1), box_shape(centre, rot, half))
        if gap > 1e-9:
            assert math.sqrt(seg_box2(p1, q1, centre, rot, half, w)) - r1 == pytest.approx(gap, abs=1e-9)
        else:
            assert seg_box2(p1, q1, centre, rot, half, w) <= (r1 + 1e-9) ** 2


@pytest.mark.parametrize("tip", ["thumb_tip", "index_tip"])
def test_paper_template_capsules_compiled_equals_reference(tip):
    """The template's capsules (a cylinder and its end spheres) and palm box: the two engines agree exactly."""
    from pathlib import Path

    from hand_design.sources.load import HandSource

    template = Path(__file__).parent.parent / "urdf_templates" / "hand.urdf.xacro"
    hand = HandModel.load(HandSource(template, {"collision_radius": 0.018}))
    kw = dict(step=math.radians(15), voxel_size=0.05, collisions="self")
    exact = evaluate_tips(hand, [tip], engine="reference", **kw).chains[tip]
    fast = evaluate_tips(hand, [tip], engine="compiled", **kw).chains[tip]
    assert 0 < fast.n_configurations == exact.n_configurations < fast.n_configurations / fast.collision_free_fraction
    assert fast.voxels == exact.voxels
    assert fast.manipulability == pytest.approx(exact.manipulability, rel=1e-12)
    assert fast.sensitivity == pytest.approx(exact.sensitivity, rel=1e-12)


def test_mjcf_mesh_geoms_collide_as_their_hulls_and_missing_files_name_the_body(tmp_path):
    """A mesh geom is its convex hull (not kinematics' stand-in dot); a mesh file that is missing names its body."""
    pytest.importorskip("mujoco")
    from hand_design.collisions import HandGeometry

    text = MJCF_FINGER.replace(
        '<compiler angle="radian"/>',
        '<compiler angle="radian"/><asset><mesh name="tet" vertex="0 0 0  0.02 0 0  0 0.02 0  0 0 0.02"/></asset>',
    ).replace('<geom type="capsule" fromto="0 0 0.004 0 0 0.02" size="0.005"/>', '<geom type="mesh" mesh="tet"/>')
    path = tmp_path / "mesh.xml"
    path.write_text(text)
    geometry = HandGeometry.of(HandModel.load(path)).geometry
    hull = [g.geometry for g in geometry.geometryObjects if type(g.geometry).__name__ not in ("Box", "Capsule")]
    assert len(hull) == 1 and hull[0].num_points == 4
    path.write_text(text.replace('vertex="0 0 0  0.02 0 0  0 0.02 0  0 0 0.02"', 'file="gone.stl"'))
    hand = HandModel.load(path)
    with pytest.raises(ModelError, match="of link 'p3' cannot be read"):
        HandGeometry.of(hand)
    assert HandGeometry.of(hand, skip_missing=True).without == ("p3",)
