"""MJCF read by MuJoCo: the Pinocchio model against MuJoCo's own kinematics, and couplings from the file.

The oracle is MuJoCo itself (``mj_kinematics``, ``mj_jacSite``), stepped through by the tests, with the couplings
applied by the tests from the numbers written in the fixtures.
"""

from __future__ import annotations

import importlib.util
import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest
from hand_utils import evaluate_tips

from hand_design import HandModel
from hand_design.cli import main
from hand_design.exceptions import InvalidParameterError, ModelError, UnknownNameError

mujoco = pytest.importorskip("mujoco")

HALF, SIXTH = math.pi / 2, math.pi / 6

# Finger 1: abduction and MCP in one body (MCP with ref 0.1), PIP = MCP through a narrow limited tendon
# (|0.01 pip - 0.01 mcp| <= 5e-4), DIP = (8/7) PIP through a tendon equality. Finger 2: b = 0.05 + 0.5 (a - 0.2)
# through a joint equality, a with ref 0.2. A free-floating object beside the hand is skipped.
COUPLED = f"""<mujoco model="coupled">
  <compiler angle="radian"/>
  <worldbody>
    <body name="palm" pos="0.01 -0.02 0.03" euler="0.1 0.2 0.3">
      <geom type="box" size="0.03 0.03 0.01"/>
      <body name="prox" pos="0.02 0 0.01" euler="0 0 0.4">
        <joint name="abd" axis="1 0 0" range="{-SIXTH!r} {SIXTH!r}" pos="0 0.003 0"/>
        <joint name="mcp" axis="0 1 0" range="0 {HALF!r}" ref="0.1" pos="0 0 0.002"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.04" size="0.008"/>
        <body name="mid" pos="0 0 0.04">
          <joint name="pip" axis="0 1 0" range="0 1.6"/>
          <geom type="capsule" fromto="0 0 0 0 0 0.03" size="0.007"/>
          <body name="dist" pos="0 0 0.03">
            <joint name="dip" axis="0 0.6 0.8" range="0 1.6"/>
            <geom type="sphere" size="0.006"/>
            <site name="tip" pos="0.001 0 0.02"/>
          </body>
        </body>
      </body>
      <body name="f2" pos="-0.02 0 0.01">
        <joint name="a" axis="0 1 0" range="{-SIXTH!r} {SIXTH!r}" ref="0.2"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.04" size="0.008"/>
        <body name="f2b" pos="0 0 0.04">
          <joint name="b" axis="0 1 0" range="-1 1"/>
          <geom type="sphere" size="0.006"/>
          <site name="tip2" pos="0 0 0.03"/>
        </body>
      </body>
    </body>
    <body name="ball" pos="0.3 0 0"><freejoint/><geom type="sphere" size="0.02"/></body>
  </worldbody>
  <tendon>
    <fixed name="T_pd"><joint joint="dip" coef="0.007"/><joint joint="pip" coef="-0.008"/></fixed>
    <fixed name="T_pm" limited="true" range="-0.0005 0.0005"><joint joint="pip" coef="0.01"/><joint joint="mcp"
      coef="-0.01"/></fixed>
  </tendon>
  <equality>
    <tendon name="E_pd" tendon1="T_pd"/>
    <joint name="E_ab" joint1="b" joint2="a" polycoef="0.05 0.5 0 0 0"/>
  </equality>
</mujoco>
"""

#: The couplings of COUPLED, from the numbers above: (driver, scale, offset).
EXPECTED = {"pip": ("mcp", 1.0, 0.0), "dip": ("mcp", 8 / 7, 0.0), "b": ("a", 0.5, 0.05 - 0.5 * 0.2)}


@pytest.fixture
def coupled(tmp_path):
    path = tmp_path / "coupled.xml"
    path.write_text(COUPLED)
    return path


def _samples(lo, hi, step):
    return lo + np.arange(round((hi - lo) / step) + 1) * step


def _compiled_without_meshes(path):
    """MuJoCo's model of ``path`` with every mesh (and geom on one) removed: the wheels' meshes are not shipped."""
    spec = mujoco.MjSpec.from_file(str(path))
    for geom in list(spec.geoms):
        if geom.type == mujoco.mjtGeom.mjGEOM_MESH:
            spec.delete(geom)
    for mesh in list(spec.meshes):
        spec.delete(mesh)
    spec.compiler.boundmass, spec.compiler.boundinertia = 1e-6, 1e-12
    return spec.compile()


def _mujoco_loop(path, site, drivers, couplings, step, fitted=None, bands=()):
    """Site positions, Jacobians reduced to the drivers' columns, at every grid point, by MuJoCo.

    ``fitted``: the number of samples per driver (end to end over its range) instead of ``step``; ``bands``: fixed
    tendons whose length (MuJoCo's ``ten_length``) must lie in their range for a grid point to count.
    """
    m = _compiled_without_meshes(path)
    d = mujoco.MjData(m)
    sid = m.site(site).id

    def joint(name):
        return m.joint(name)

    if fitted is None:
        axes = [_samples(*joint(n).range, step) for n in drivers]
    else:
        axes = [np.linspace(*joint(n).range, k) for n, k in zip(drivers, fitted)]
    pts, jacs = [], []
    for values in itertools.product(*axes):
        d.qpos[:] = m.qpos0
        given = dict(zip(drivers, values))
        for j, (driver, scale, offset) in couplings.items():
            if driver in given:
                given[j] = scale * given[driver] + offset
        for n, v in given.items():
            d.qpos[joint(n).qposadr[0]] = v
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_tendon(m, d)
        ranges = [m.tendon_range[m.tendon(t).id] for t in bands]
        if any(not (lo - 1e-9 <= d.ten_length[m.tendon(t).id] <= hi + 1e-9) for t, (lo, hi) in zip(bands, ranges)):
            continue
        jp = np.zeros((3, m.nv))
        mujoco.mj_jacSite(m, d, jp, None, sid)
        cols = []
        for n in drivers:
            col = jp[:, joint(n).dofadr[0]].copy()
            for j, (driver, scale, _) in couplings.items():
                if driver == n:
                    col += scale * jp[:, joint(j).dofadr[0]]
            cols.append(col)
        pts.append(d.site_xpos[sid].copy())
        jacs.append(np.stack(cols, axis=1))
    return np.array(pts), np.array(jacs)


def test_couplings_come_from_the_equalities_and_the_narrow_tendon(coupled):
    hand = HandModel.load(coupled)
    got = {j: (c.driver, c.scale, c.offset) for j, c in hand.couplings.items()}
    assert set(got) == set(EXPECTED)
    for j, (driver, scale, offset) in EXPECTED.items():
        assert got[j][0] == driver and got[j][1:] == pytest.approx((scale, offset), abs=1e-12)
    assert hand.sampled_joints() == ("abd", "mcp", "a")
    assert "ball" not in [f.name for f in hand.model.frames]  # the free-floating object is skipped
    assert hand.couplings["pip"].source.startswith("tendon 'T_pm'")


def test_model_equals_mujoco_kinematics_at_random_configurations(coupled):
    """Every site's position and 3 x nv Jacobian equal MuJoCo's (joint refs included) at 100 random qpos."""
    import pinocchio as pin

    hand = HandModel.load(coupled)
    model, data = hand.model, hand.model.createData()
    m = mujoco.MjModel.from_xml_path(str(coupled))
    d = mujoco.MjData(m)
    rng = np.random.default_rng(3)
    worst = 0.0
    for _ in range(100):
        q = pin.neutral(model)
        for j in range(m.njnt):
            if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE:
                lo, hi = m.jnt_range[j]
                d.qpos[m.jnt_qposadr[j]] = value = lo + (hi - lo) * rng.random()
                q[model.joints[model.getJointId(m.joint(j).name)].idx_q] = value
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        for site in ("tip", "tip2"):
            sid, fid = m.site(site).id, model.getFrameId(site)
            jp = np.zeros((3, m.nv))
            mujoco.mj_jacSite(m, d, jp, None, sid)
            ours = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
            hinges = [j for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
            hinge_cols = [model.joints[model.getJointId(m.joint(j).name)].idx_v for j in hinges]
            mj_cols = [m.jnt_dofadr[j] for j in hinges]
            worst = max(worst, np.abs(data.oMf[fid].translation - d.site_xpos[sid]).max())
            worst = max(worst, np.abs(ours[:, hinge_cols] - jp[:, mj_cols]).max())
    assert worst < 1e-14


@pytest.mark.parametrize("tip,drivers", [("tip", ("abd", "mcp")), ("tip2", ("a",))])
def test_coupled_chain_metrics_equal_a_mujoco_loop(coupled, tip, drivers):
    """Voxels, W and s of each coupled chain equal a loop over MuJoCo's kinematics with the couplings applied."""
    step, size = math.radians(10), 0.004
    r = evaluate_tips(HandModel.load(coupled), [tip], step=step, voxel_size=size)
    couplings = {j: c for j, c in EXPECTED.items() if c[0] in drivers}
    pts, jacs = _mujoco_loop(coupled, tip, drivers, couplings, step)
    m = r.chains[tip]
    assert r.definitions[tip].joint_names == drivers
    assert m.n_configurations == len(pts)
    ours = {tuple(int(x) for x in v) for v in m.voxels.indices}
    assert ours == {tuple(int(x) for x in v) for v in np.floor(pts / size + 1e-9)}
    w = np.mean([np.linalg.svd(j, compute_uv=False).prod() for j in jacs])
    assert m.manipulability == pytest.approx(float(w), rel=1e-12)
    assert m.sensitivity == pytest.approx(float(np.mean(np.linalg.norm(jacs[:, :, -1], axis=1))), rel=1e-12)


def test_cli_prints_and_writes_the_couplings(coupled, capsys):
    assert main(["evaluate-model", str(coupled), "--tip", "tip", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["couplings"]["dip"]["joint"] == "mcp"
    assert doc["couplings"]["dip"]["multiplier"] == pytest.approx(8 / 7, abs=1e-12)
    assert main(["evaluate-model", str(coupled), "--tip", "tip"]) == 0
    assert "pip = 1 * mcp + 0 (tendon 'T_pm' (band centre))" in capsys.readouterr().out


def test_mimic_overrides_a_coupling_and_names_with_colons_parse(coupled, tmp_path, capsys):
    hand = HandModel.load(coupled, mimic={"dip": ("pip", 0.5, 0.0)})
    assert (hand.couplings["dip"].driver, hand.couplings["dip"].scale) == ("mcp", 0.5)
    colons = tmp_path / "colons.xml"
    colons.write_text(COUPLED.replace('"dip"', '"r0:dip"').replace('"pip"', '"r0:pip"').replace('"mcp"', '"r0:mcp"'))
    assert main(["evaluate-model", str(colons), "--tip", "tip", "--json", "--mimic", "r0:dip=r0:pip:0.5:0"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["couplings"]["r0:dip"] == {
        "joint": "r0:mcp",
        "multiplier": 0.5,
        "offset": 0.0,
        "source": "mimic override",
    }
    assert main(["evaluate-model", str(coupled), "--tip", "tip", "--mimic", "nosuch=mcp"]) == 2
    assert "'nosuch', which is not a joint of the model" in capsys.readouterr().err


def test_tips_auto_lists_sites_first(coupled, capsys):
    assert main(["evaluate-model", str(coupled), "--tips", "auto"]) == 0
    rows = [line.split() for line in capsys.readouterr().out.splitlines()]
    assert [r[0] for r in rows[:2]] == ["tip", "tip2"]
    m = mujoco.MjModel.from_xml_path(str(coupled))
    d = mujoco.MjData(m)
    d.qpos[:] = m.qpos0
    for name in ("abd", "mcp", "a"):  # the listed positions are at mid-range
        j = m.joint(name)
        d.qpos[j.qposadr[0]] = 0.5 * sum(j.range)
    d.qpos[m.joint("pip").qposadr[0]] = d.qpos[m.joint("mcp").qposadr[0]]
    d.qpos[m.joint("dip").qposadr[0]] = 8 / 7 * d.qpos[m.joint("mcp").qposadr[0]]
    d.qpos[m.joint("b").qposadr[0]] = 0.5 * d.qpos[m.joint("a").qposadr[0]] - 0.05
    mujoco.mj_kinematics(m, d)
    np.testing.assert_allclose([float(x) for x in rows[0][1:]], d.site_xpos[m.site("tip").id], atol=1e-6)


@pytest.mark.parametrize(
    "edit,needle",
    [
        (('polycoef="0.05 0.5 0 0 0"', 'polycoef="0 0.5 0.1 0 0"'), "is not linear"),
        (
            (
                '<joint name="E_ab" joint1="b" joint2="a"',
                '<joint name="E_ba" joint1="a" joint2="b"/><joint joint1="b" joint2="a"',
            ),
            "cycle",
        ),
        (
            (
                '<joint joint="mcp"\n      coef="-0.01"/>',
                '<joint joint="mcp" coef="-0.01"/><joint joint="abd" coef="1"/>',
            ),
            "depend on",
        ),
        (('joint1="b"', 'joint1="nosuch"'), "nosuch"),
        (('polycoef="0.05 0.5 0 0 0"', 'polycoef="0.05 nan 0 0 0"'), "not finite|nan"),
    ],
)
def test_bad_couplings_are_one_line_errors(coupled, edit, needle):
    coupled.write_text(COUPLED.replace(*edit))
    assert COUPLED.replace(*edit) != COUPLED
    with pytest.raises(ModelError, match=needle) as info:
        HandModel.load(coupled)
    assert "\n" not in str(info.value)


def test_body_choice(coupled, capsys):
    with pytest.raises(ModelError, match=r"no top-level body 'nope'.*'palm', 'ball'"):
        HandModel.load(_source(coupled, "nope"))
    assert main(["evaluate-model", str(coupled), "--body", "nope", "--tip", "tip"]) == 2
    assert "no top-level body 'nope'" in capsys.readouterr().err
    hand = HandModel.load(_source(coupled, "ball"))
    assert hand.model.njoints == 1  # the object's free joint is held: no sampled joint
    with pytest.raises(UnknownNameError, match="nosite"):
        HandModel.load(coupled).frame_id("nosite")
    with pytest.raises(InvalidParameterError, match="only in an MJCF scene"):
        _source(Path("hand.urdf"), "palm")


def _source(path, body):
    from hand_design.sources.load import HandSource

    return HandSource(Path(path), body=body)


# ------------------------------------------------------------------ real hands from the pip wheels (when installed)


def _installed(package, *parts):
    spec = importlib.util.find_spec(package)
    if spec is None or not spec.submodule_search_locations:
        pytest.skip(f"{package} is not installed")
    return Path(next(iter(spec.submodule_search_locations)), *parts)


@pytest.mark.parametrize("finger", ["ff", "mf", "rf", "lf"])
def test_gym_shadow_tendon_bands_couple_the_distal_joints(finger, capsys):
    """gymnasium-robotics' Shadow hand: T_*J1c (±1 mm) couples J0 = (0.00805 / 0.00705) J1 in each finger."""
    path = _installed("gymnasium_robotics", "envs", "assets", "hand", "reach.xml")
    hand = HandModel.load(path)
    f = finger.upper()
    c = hand.couplings[f"robot0:{f}J0"]
    assert c.driver == f"robot0:{f}J1" and c.scale == pytest.approx(0.00805 / 0.00705, rel=1e-12)
    _check_against_mujoco(hand, path, f"robot0:S_{finger}tip", {"robot0:WRJ1": 0.0, "robot0:WRJ0": 0.0})
    assert main(["evaluate-model", str(path), "--tips", "auto"]) == 0
    listed = [line.split()[0] for line in capsys.readouterr().out.splitlines()]
    assert f"robot0:S_{finger}tip" in listed[: listed.index("robot0:S_thtip") + 1]  # the tip sites come first


@pytest.mark.parametrize(
    "finger,engine", [("ff", "compiled"), ("mf", "compiled"), ("rf", "compiled"), ("lf", "compiled"),
                      ("ff", "numpy"), ("lf", "reference")],
)  # fmt: skip
def test_gym_shadow_tendon_bands_kept_drop_the_configurations_outside(finger, engine, capsys):
    """--keep-tendon-bands: J0 and J1 sampled apart, and only the grid points inside T_*J1c (±1 mm) count."""
    from hand_design.sources.load import HandSource

    path = _installed("gymnasium_robotics", "envs", "assets", "hand", "reach.xml")
    hand = HandModel.load(HandSource(path, keep_tendon_bands=True))
    f = finger.upper()
    assert f"robot0:{f}J0" not in hand.couplings
    tendon = f"robot0:T_{f}J1c"
    assert f"tendon {tendon!r}" in [b.source for b in hand.bands]
    _check_against_mujoco(
        hand, path, f"robot0:S_{finger}tip", {"robot0:WRJ1": 0.0, "robot0:WRJ0": 0.0}, [tendon], engine
    )
    args = ["evaluate-model", str(path), "--keep-tendon-bands", "--tip", f"robot0:S_{finger}tip", "--json"]
    assert main([*args, "--hold", "robot0:WRJ1=0", "--hold", "robot0:WRJ0=0", "--step", "15"]) == 0
    tip = json.loads(capsys.readouterr().out)["tips"][f"robot0:S_{finger}tip"]
    assert tip["tendon_bands"] == [f"tendon {tendon!r}"] and tip["configurations"] < math.prod(tip["samples"])


def test_kept_band_on_the_coupled_fixture(coupled):
    """COUPLED's T_pm kept as a band: pip is sampled, dip follows it, and |pip - mcp| <= 0.05 selects the points."""
    from hand_design.sources.load import HandSource

    hand = HandModel.load(HandSource(coupled, keep_tendon_bands=True))
    assert set(hand.couplings) == {"dip", "b"} and [b.source for b in hand.bands] == ["tendon 'T_pm'"]
    _check_against_mujoco(hand, coupled, "tip", {}, ["T_pm"])
    with pytest.raises(InvalidParameterError, match="tendon bands exist only in MJCF"):
        HandSource(coupled.with_suffix(".urdf"), keep_tendon_bands=True)


def _check_against_mujoco(hand, path, tip, hold, bands=(), engine=None):
    """The chain to ``tip`` (``hold`` held) equals a MuJoCo loop that applies the couplings (and ``bands``) itself."""
    step, size = math.radians(15), 0.005
    r = evaluate_tips(hand, [tip], step=step, voxel_size=size, hold=hold, fit_step=True, engine=engine)
    chain, m = r.definitions[tip], r.chains[tip]
    couplings = {j: (c.driver, c.scale, c.offset) for j, c in hand.couplings.items() if c.driver in chain.joint_names}
    assert couplings or bands  # the chain is coupled, or banded
    pts, jacs = _mujoco_loop(path, tip, chain.joint_names, couplings, step, fitted=r.samples[tip], bands=bands)
    assert m.n_configurations == len(pts) < (math.prod(r.samples[tip]) if bands else math.inf)
    assert {tuple(int(x) for x in v) for v in m.voxels.indices} == {
        tuple(int(x) for x in v) for v in np.floor(pts / size + 1e-9)
    }
    w = np.mean([np.linalg.svd(j, compute_uv=False).prod() for j in jacs])
    assert m.manipulability == pytest.approx(float(w), rel=1e-10)


@pytest.mark.parametrize("finger", ["index", "middle", "ring", "pinky"])
def test_mpl_couplings_from_tendon_and_joint_equalities(tmp_path, finger):
    """myosuite's MPL hand: PIP = MCP, DIP = (0.00805 / 0.00705) MCP, ring_ABD = 0.5 pinky_ABD."""
    folder = _installed("myosuite", "envs", "myo", "assets", "MPL_sim", "assets")
    text = (
        '<mujoco><compiler angle="radian"/><include file="{0}/handL_assets.xml"/>'
        '<worldbody><include file="{0}/handL_chain.xml"/></worldbody></mujoco>'
    )
    scene, oracle = tmp_path / "mpl.xml", tmp_path / "mpl_absolute.xml"
    scene.write_text(text.format("myosuite:envs/myo/assets/MPL_sim/assets"))  # read from the installed wheel
    oracle.write_text(text.format(folder))
    hand = HandModel.load(scene)  # its meshes are not where the file says: left out
    p = "prosthesis/"
    for f in ("index", "middle", "ring", "pinky"):
        assert hand.couplings[f"{p}{f}_PIP"].driver == f"{p}{f}_MCP"
        dip = hand.couplings[f"{p}{f}_DIP"]
        assert dip.driver == f"{p}{f}_MCP" and dip.scale == pytest.approx(0.00805 / 0.00705, rel=1e-12)
    assert hand.couplings[f"{p}ring_ABD"].driver == f"{p}pinky_ABD"
    assert hand.couplings[f"{p}ring_ABD"].scale == 0.5
    wrist = {f"{p}wrist_{j}": 0.0 for j in ("PRO", "UDEV", "FLEX")}
    _check_against_mujoco(hand, oracle, f"{p}{finger}_distal", wrist)


@pytest.mark.parametrize(
    "files,needle",
    [
        (
            {"loop.xml": '<mujocoinclude><include file="loop.xml"/></mujocoinclude>'},
            "'loop.xml', which includes it: an include loop",
        ),
        ({}, "includes 'part.xml', which is missing"),
        ({"part.xml": "<mujocoinclude/>", "../outside.xml": "<mujocoinclude/>"}, "outside the model's folder tree"),
        ({"part.xml": "<mujocoinclude/>", "fifo": None}, "'fifo', which is missing or no regular file"),
    ],
)
def test_bad_includes_name_the_file(tmp_path, files, needle):
    import os

    folder = tmp_path / "model"
    folder.mkdir()
    includes = "".join(f'<include file="{name}"/>' for name in files) or '<include file="part.xml"/>'
    main_file = folder / "main.xml"
    main_file.write_text(f"<mujoco>{includes}<worldbody/></mujoco>")
    for name, text in files.items():
        if text is None:
            os.mkfifo(folder / name)
        else:
            (folder / name).write_text(text)
    with pytest.raises(ModelError, match=needle) as info:
        HandModel.load(main_file)
    assert "\n" not in str(info.value)


def test_a_fragment_names_the_scenes_that_include_it(tmp_path):
    (tmp_path / "parts").mkdir()
    (tmp_path / "parts" / "body.xml").write_text('<mujocoinclude><body name="b"/></mujocoinclude>')
    (tmp_path / "scene.xml").write_text('<mujoco><worldbody><include file="parts/body.xml"/></worldbody></mujoco>')
    with pytest.raises(ModelError, match=r"include fragment .*load a scene that includes it: \['scene.xml'\]"):
        HandModel.load(tmp_path / "parts" / "body.xml")


def test_viewer_geometry_uses_mujoco_meshes_and_stands_in_for_missing_ones(tmp_path, caplog):
    """A present mesh is drawn from MuJoCo's compiled vertices; a body whose mesh is missing gets capsules."""
    import trimesh

    from hand_design.sources.mjcf_geometry import mjcf_visual

    trimesh.creation.box(extents=(0.02, 0.01, 0.04)).export(tmp_path / "box.stl")
    (tmp_path / "hand.xml").write_text(
        '<mujoco><asset><mesh name="box" file="box.stl"/><mesh name="gone" file="gone.stl"/></asset><worldbody>'
        '<body name="a"><joint name="j1" axis="0 1 0" range="0 1"/><geom type="mesh" mesh="box"/>'
        '<body name="b" pos="0 0 0.04"><joint name="j2" axis="0 1 0" range="0 1"/><geom type="mesh" mesh="gone"/>'
        '<site name="tip" pos="0 0 0.03"/></body></body></worldbody></mujoco>'
    )
    with caplog.at_level("WARNING"):
        hand = HandModel.load(tmp_path / "hand.xml")  # kinematics read no mesh: nothing to warn about
        assert not caplog.records
        visual = mjcf_visual(tmp_path / "hand.xml", hand.model)
    (line,) = [r.getMessage() for r in caplog.records]
    assert line == "hand.xml: 1 asset file(s) not found, left out (kinematics do not need them), e.g. gone.stl"
    objects = {o.name: o for o in visual.geometryObjects}
    assert set(objects) == {"geom0", "b_link0"}
    m = mujoco.MjModel.from_xml_string((tmp_path / "hand.xml").read_text().replace(
        '<mesh name="gone" file="gone.stl"/>', "").replace('<geom type="mesh" mesh="gone"/>', '<geom size="0.01"/>'),
        {"box.stl": (tmp_path / "box.stl").read_bytes()})  # fmt: skip
    assert objects["geom0"].geometry.num_vertices == m.mesh_vertnum[0]
    stick = objects["b_link0"]  # from b's origin to its site, 0.03 long, on b's joint
    assert stick.geometry.halfLength == pytest.approx(0.015) and hand.model.names[stick.parentJoint] == "j2"
    import pinocchio as pin

    data = hand.model.createData()
    pin.forwardKinematics(hand.model, data, pin.neutral(hand.model))
    world = data.oMi[stick.parentJoint] * stick.placement  # midway between b (z = 0.04) and its site (z = 0.07)
    np.testing.assert_allclose(world.translation, [0, 0, 0.055], atol=1e-12)
    np.testing.assert_allclose(world.rotation[:, 2], [0, 0, 1], atol=1e-12)


def test_sites_of_the_gym_hands_equal_mujoco():
    """Adroit and Shadow: every site of the hand where MuJoCo puts it (the Shadow's touch sites take their position
    from a default class, which Pinocchio's own MJCF parser does not apply: 18 mm off)."""
    import pinocchio as pin

    folder = _installed("gymnasium_robotics", "envs", "assets")
    for name, body in (("adroit_hand/adroit_pen.xml", "forearm"), ("hand/reach.xml", None)):
        path = folder / name
        ours = HandModel.load(_source(path, body)).model
        m = _compiled_without_meshes(path)
        d = mujoco.MjData(m)
        mujoco.mj_kinematics(m, d)
        data = ours.createData()
        pin.framesForwardKinematics(ours, data, pin.neutral(ours))
        sites = [s for s in range(m.nsite) if ours.existFrame(m.site(s).name)]  # not the table's, object's, target's
        assert len(sites) >= 10
        for s in sites:
            np.testing.assert_allclose(
                data.oMf[ours.getFrameId(m.site(s).name)].translation, d.site_xpos[s], atol=1e-12
            )


def test_a_hand_table_chooses_the_body(coupled, tmp_path):
    from hand_design.study.hand_table import load_hand_tables

    toml = tmp_path / "hands.toml"
    text = '[[hand]]\nname = "c"\nmodel = "coupled.xml"\nthumb = "tip2"\ntips = ["tip"]\nbody = "{}"\n'
    toml.write_text(text.format("palm"))
    (entry,) = load_hand_tables(toml)
    assert entry.load().sampled_joints() == ("abd", "mcp", "a")
    toml.write_text(text.format("nope"))
    with pytest.raises(ModelError, match=r"hand 'c'.*no top-level body 'nope'"):
        load_hand_tables(toml)[0].load()
