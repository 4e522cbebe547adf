"""Hostile model and config files (issue 22, "Reading a path", "Meshes only when drawing", model numbers).

Every read is of a regular file of bounded size (a FIFO or device is refused, never opened blocking); MJCF
includes, body nesting and bodies are counted without recursion; Pinocchio's data is sized before it is built;
kinematics read no mesh; non-finite or degenerate joints are ModelErrors naming the joint and the value.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from hand_design._io import read_bounded
from hand_design.cli import main
from hand_design.exceptions import GridTooLargeError, ModelError
from hand_design.model import HandModel, data_bytes
from hand_design.sources.load import HandSource

mujoco = pytest.importorskip("mujoco")

pytestmark = pytest.mark.timeout(60)  # a FIFO opened blocking would hang: fail instead

HAND = """<mujoco model="h"><worldbody><body name="palm"><geom type="box" size="0.01 0.01 0.01"/>
  <body name="p1" pos="0 0 0.02"><joint name="j1" axis="1 0 0" range="0 90"/>
    <geom type="capsule" fromto="0 0 0 0 0 0.04" size="0.005"/>
    <body name="p2" pos="0 0 0.04"><joint name="j2" {J2}/>{GEOM}<site name="tip" pos="0 0 0.03"/></body>
  </body></body></worldbody>{EXTRA}</mujoco>"""
J2 = 'axis="1 0 0" range="0 90"'
CAPSULE = '<geom type="capsule" fromto="0 0 0 0 0 0.03" size="0.005"/>'


def mjcf(path: Path, j2: str = J2, geom: str = CAPSULE, extra: str = "") -> Path:
    path.write_text(HAND.format(J2=j2, GEOM=geom, EXTRA=extra))
    return path


def urdf(path: Path, axis: str = "1 0 0", limits: str = 'lower="0" upper="1.5"') -> Path:
    joint = '<joint name="{n}" type="revolute"><parent link="{p}"/><child link="{c}"/><origin xyz="0 0 0.03"/>'
    joint += '<axis xyz="{a}"/><limit {lim} effort="1" velocity="1"/></joint>'
    j1 = joint.format(n="j1", p="palm", c="p1", a=axis, lim=limits)
    j2 = joint.format(n="j2", p="p1", c="tip", a="1 0 0", lim='lower="0" upper="1.5"')
    path.write_text(f'<robot name="h"><link name="palm"/><link name="p1"/><link name="tip"/>{j1}{j2}</robot>')
    return path


def one_line_error(capsys: pytest.CaptureFixture[str], argv: list[str]) -> str:
    """Run the CLI in-process: exit 2 and one line on stderr (returned)."""
    assert main(argv) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("hand-design: error: "), lines
    return lines[0]


# ---------------------------------------------------------------------- reading a path


def test_read_bounded_refuses_fifos_devices_and_folders_without_blocking(tmp_path):
    os.mkfifo(tmp_path / "fifo")
    for path, kind in ((tmp_path / "fifo", "a FIFO"), ("/dev/zero", "a device node"), (tmp_path, "a directory")):
        with pytest.raises(OSError, match=f"it is {kind}, not a regular file"):
            read_bounded(path, 10)
    (tmp_path / "f").write_bytes(b"x" * 11)
    assert read_bounded(tmp_path / "f", 11) == b"x" * 11
    with pytest.raises(ValueError, match="more than 10 bytes"):
        read_bounded(tmp_path / "f", 10)


@pytest.mark.parametrize("what", ["config", "hands", "urdf", "mjcf", "include", "xacro include", "dev-zero model"])
def test_a_fifo_or_device_anywhere_is_a_one_line_error(tmp_path, capsys, what):
    """Each of these hung (a FIFO opened blocking) or read without bound (/dev/zero) before."""
    fifo = tmp_path / {"config": "c.toml", "hands": "h.toml", "urdf": "h.urdf", "mjcf": "h.xml"}.get(what, "part.xml")
    os.mkfifo(fifo)
    out = str(tmp_path / "out")
    if what == "include":
        mjcf(tmp_path / "scene.xml", extra='<include file="part.xml"/>')
        argv, needle = ["evaluate-model", str(tmp_path / "scene.xml"), "--tip", "tip"], "part.xml"
    elif what == "xacro include":
        (tmp_path / "h.urdf.xacro").write_text(
            '<robot name="h" xmlns:xacro="http://www.ros.org/wiki/xacro"><xacro:include filename="part.xml"/>'
            '<link name="palm"/></robot>'
        )
        argv, needle = ["evaluate-model", str(tmp_path / "h.urdf.xacro"), "--tip", "palm"], "it is a FIFO"
    elif what == "dev-zero model":
        (tmp_path / "h.toml").write_text('[[hand]]\nname = "z"\nmodel = "/dev/zero"\nthumb = "t"\ntips = ["u"]\n')
        argv, needle = ["compare", str(tmp_path / "h.toml"), "-o", out], "'/dev/zero': it is a device"
    elif what in ("config", "hands"):
        argv = (
            ["reproduce", "--config", str(fifo), "-o", out] if what == "config" else ["compare", str(fifo), "-o", out]
        )
        needle = "it is a FIFO, not a regular file"
    else:
        argv, needle = ["evaluate-model", str(fifo), "--tip", "tip"], "no regular file" if what == "mjcf" else "FIFO"
    start = time.monotonic()
    assert needle in one_line_error(capsys, argv)
    assert time.monotonic() - start < 20
    assert not (tmp_path / "out").exists()


def test_compare_of_dev_zero_and_a_linked_model_are_refused(tmp_path, capsys):
    assert "'/dev/zero': it is a device" in one_line_error(capsys, ["compare", "/dev/zero", "-o", str(tmp_path / "o")])
    (tmp_path / "hand.urdf").symlink_to("/dev/zero")
    line = one_line_error(capsys, ["evaluate-model", str(tmp_path / "hand.urdf"), "--tip", "tip"])
    assert "it is a device node, not a regular file" in line


def test_a_model_file_over_the_size_limit_is_refused(tmp_path, monkeypatch):
    from hand_design.sources import models

    path = urdf(tmp_path / "h.urdf")
    monkeypatch.setattr(models, "MAX_MODEL_BYTES", path.stat().st_size - 1)
    for p in (path, mjcf(tmp_path / "h.xml")):
        with pytest.raises(ModelError, match=r"cannot read model file .*larger than 0 MiB"):
            HandModel.load(p)


def test_an_mjcf_model_asset_file_is_checked_and_read_like_an_include(tmp_path):
    """``<asset><model file=...>`` (MuJoCo's attachable models) is read by us, bounded, never by MuJoCo."""
    os.mkfifo(tmp_path / "other.xml")
    path = mjcf(tmp_path / "h.xml", extra='<asset><model name="o" file="other.xml"/></asset>')
    start = time.monotonic()
    with pytest.raises(ModelError, match=r"includes 'other.xml', which is missing or no regular file"):
        HandModel.load(path)
    assert time.monotonic() - start < 10
    os.unlink(tmp_path / "other.xml")
    (tmp_path / "other.xml").write_text("<mujoco><worldbody><body name='o'/></worldbody></mujoco>")
    assert HandModel.load(path).model.existFrame("tip")


def test_mujoco_compiles_the_bytes_that_were_checked_not_the_file_at_its_path(tmp_path, monkeypatch):
    """No time-of-check race: a file replaced after our check is not read again (by MuJoCo or by us)."""
    from hand_design.sources import mjcf as mjcf_module

    (tmp_path / "part.xml").write_text('<mujoco><worldbody><body name="checked"/></worldbody></mujoco>')
    path = mjcf(tmp_path / "scene.xml", extra='<include file="part.xml"/>')
    check = mjcf_module._check_includes

    def check_then_swap(p: Path) -> tuple[bytes, dict[str, bytes]]:
        found = check(p)
        (tmp_path / "part.xml").write_text('<mujoco><worldbody><body name="swapped"/></worldbody></mujoco>')
        p.write_text(p.read_text().replace('name="tip"', 'name="swapped_tip"'))
        return found

    monkeypatch.setattr(mjcf_module, "_check_includes", check_then_swap)
    m = mjcf_module.compile_mjcf(path)
    names = {m.body(i).name for i in range(m.nbody)} | {m.site(i).name for i in range(m.nsite)}
    assert {"checked", "tip"} <= names and not {"swapped", "swapped_tip"} & names


# ---------------------------------------------------------------------- MJCF counts, iteratively


def _chain_of_includes(folder: Path, n: int, body: str = "", times: int = 1) -> Path:
    """``main.xml`` including ``d0.xml``, each ``d<i>`` including ``d<i+1>`` ``times`` times (inside ``body``)."""
    for i in range(n):
        inner = f'<include file="d{i + 1}.xml"/>' * times if i < n - 1 else ""
        wrapped = f'<body name="b{i}"{body}>{inner}</body>' if body else inner
        (folder / f"d{i}.xml").write_text(f"<mujocoinclude>{wrapped}</mujocoinclude>")
    where = "<worldbody>" if body else '<mujoco model="h">'
    path = mjcf(folder / "main.xml")
    path.write_text(path.read_text().replace(where, f'{where}<include file="d0.xml"/>', 1))
    return path


@pytest.mark.parametrize(
    ("case", "needle"),
    [
        ("bomb", "more than 1000 include elements"),  # 8 files, each including the next 12 times: 12^7 includes
        ("deep includes", "more than 1000 include elements"),  # 1,500 deep
        ("deep bodies", "more than 200 levels of body nesting"),  # 2,000 nested bodies in one file
        ("bodies across includes", "more than 200 levels of body nesting"),  # one body a file, 300 files deep
        ("replicate bomb", "more than 10000 bodies"),  # 100 x 100 x 100 replicated bodies
    ],
)
def test_mjcf_includes_nesting_and_bodies_are_bounded(tmp_path, case, needle):
    if case == "bomb":
        path = _chain_of_includes(tmp_path, 8, times=12)
    elif case == "deep includes":
        path = _chain_of_includes(tmp_path, 1500)
    elif case == "bodies across includes":
        path = _chain_of_includes(tmp_path, 300, body=' pos="0 0 0.001"')
    else:
        n = 2000 if case == "deep bodies" else 3
        opening = '<body name="b{i}"><geom size="0.001"/>' if case == "deep bodies" else '<replicate count="100">'
        closing = "</body>" if case == "deep bodies" else "</replicate>"
        tree = "".join(opening.format(i=i) for i in range(n)) + '<body><geom size="0.001"/></body>' + closing * n
        path = tmp_path / "main.xml"
        path.write_text(f"<mujoco><worldbody>{tree}</worldbody></mujoco>")
    start = time.monotonic()
    with pytest.raises(ModelError, match=needle):
        HandModel.load(path)
    assert time.monotonic() - start < 10


def test_pinocchio_data_is_sized_before_it_is_built(tmp_path):
    """700 one-joint fingers: Pinocchio's data would be 64 nv^3 bytes (22 GB), refused before createData."""
    import pinocchio as pin

    links = ['<link name="palm"/>'] + [f'<link name="f{k}"/>' for k in range(700)]
    joints = [
        f'<joint name="j{k}" type="revolute"><parent link="palm"/><child link="f{k}"/><axis xyz="1 0 0"/>'
        '<limit lower="0" upper="1" effort="1" velocity="1"/></joint>'
        for k in range(700)
    ]
    (tmp_path / "fingers.urdf").write_text(f'<robot name="r">{"".join(links + joints)}</robot>')
    with pytest.raises(GridTooLargeError, match=r"Pinocchio's data of .*700 degrees of freedom.* over the memory"):
        HandModel.load(tmp_path / "fingers.urdf")
    # the estimate against the peak resident memory (VmHWM) createData adds in a fresh process, at 160 DoF (270 MB)
    script = (
        "import re, pinocchio as pin\n"
        "m = pin.Model()\n"
        "for k in range(160): m.addJoint(0, pin.JointModelRX(), pin.SE3.Identity(), f'j{k}')\n"
        "peak = lambda: 1024 * int(re.search(r'VmHWM:\\s*(\\d+)', open('/proc/self/status').read()).group(1))\n"
        "before = peak(); d = m.createData(); print(peak() - before, m.nv, m.njoints, m.nframes)\n"
    )
    grown, *sizes = (int(v) for v in subprocess.run([sys.executable, "-c", script], capture_output=True,
                                                    text=True, check=True, timeout=120).stdout.split())  # fmt: skip
    model = pin.Model()
    for k in range(sizes[0]):
        model.addJoint(0, pin.JointModelRX(), pin.SE3.Identity(), f"j{k}")
    assert (model.nv, model.njoints, model.nframes) == tuple(sizes)
    assert 0.8 * data_bytes(model) <= grown <= 1.2 * data_bytes(model), (grown, data_bytes(model))


# ---------------------------------------------------------------------- meshes only when drawing


def test_kinematics_read_no_mesh_and_keep_every_frame(tmp_path, caplog):
    """A mesh file MuJoCo cannot decode used to fail the load; now only drawing reads it (and leaves nothing)."""
    (tmp_path / "bad.stl").write_bytes(b"solid nonsense\n" * 100)
    path = mjcf(tmp_path / "h.xml", geom='<geom type="mesh" mesh="m"/>', extra='<asset><mesh name="m" file="bad.stl"/>'
                '<texture name="t" type="2d" file="gone.png"/><material name="x" texture="t"/></asset>')  # fmt: skip
    with caplog.at_level("WARNING"):
        hand = HandModel.load(path)
    assert not caplog.records and hand.model.existFrame("tip")
    with pytest.raises(ValueError):
        mujoco.MjModel.from_xml_path(str(path))  # what a full compile makes of that mesh


def test_frames_without_meshes_equal_the_full_compile_of_a_shipped_hand():
    """Adroit (its meshes ship in gymnasium-robotics): every body and site where MuJoCo's full compile puts it."""
    import pinocchio as pin

    from hand_design.sources.models import installed_path

    path = installed_path("gymnasium-robotics:envs/assets/adroit_hand/adroit_pen.xml")
    if path is None or not path.is_file():
        pytest.skip("gymnasium-robotics is not installed")
    full = mujoco.MjModel.from_xml_path(str(path))
    assert full.nmesh > 5 and full.mesh_vertnum.sum() > 1000  # meshes really read
    hand = HandModel.load(HandSource(path, body="forearm"))
    ours, d = hand.model, mujoco.MjData(full)
    rng = np.random.default_rng(22)
    for _ in range(5):
        values = {n: rng.uniform(*hand.joint_limits(n)) for n in hand.sampled_joints()}
        coupled = {n: c.scale * values[c.driver] + c.offset for n, c in hand.couplings.items()}
        d.qpos[:] = full.qpos0
        for n, v in {**values, **coupled}.items():
            d.qpos[full.joint(n).qposadr[0]] = v
        mujoco.mj_kinematics(full, d)
        data = ours.createData()
        pin.framesForwardKinematics(ours, data, hand.configuration(values))
        names = [(full.site(s).name, d.site_xpos[s]) for s in range(full.nsite)]
        names += [(full.body(b).name, d.xpos[b]) for b in range(1, full.nbody)]
        checked = [(n, x) for n, x in names if ours.existFrame(n)]
        assert len(checked) >= 40
        for n, x in checked:
            np.testing.assert_allclose(data.oMf[ours.getFrameId(n)].translation, x, atol=1e-12, err_msg=n)


def test_mujoco_warnings_are_logged_not_written_to_the_working_folder(tmp_path, monkeypatch, caplog):
    monkeypatch.chdir(tmp_path)
    with caplog.at_level("WARNING"), pytest.raises(ModelError):
        HandModel.load(mjcf(tmp_path / "h.xml", j2='axis="nan 0 0" range="0 90"'))
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
    assert [r.getMessage() for r in caplog.records] == [
        "h.xml: MuJoCo: XML contains a 'NaN'. Please check it carefully."
    ]


# ---------------------------------------------------------------------- model numbers


@pytest.mark.parametrize(
    ("j2", "needle"),
    [
        ('axis="1 0 0" range="nan 10"', "joint 'j2' has range nan 10"),
        ('axis="1 0 0" range="nan 10" limited="true"', "joint 'j2' has range nan 0.174533"),
        ('axis="1 0 0" range="-inf inf" limited="true"', "joint 'j2' has range -inf inf"),
        ('axis="1 0 0" range="0 90" ref="nan"', "joint 'j2' has reference nan"),
        ('axis="nan 0 0" range="0 90"', "joint 'j2' has axis nan 0 0"),
        ('axis="1 0 0" range="0 90" pos="0 nan 0"', "'j2' has a position or orientation that is not finite"),
    ],
)
def test_mjcf_joints_with_non_finite_numbers_are_model_errors(tmp_path, j2, needle):
    with pytest.raises(ModelError, match=needle):
        HandModel.load(mjcf(tmp_path / "h.xml", j2=j2))


def test_mjcf_joint_with_no_range_is_unlimited(tmp_path):
    """MuJoCo's limited="auto" without a range: unlimited, so a continuous joint (kept as it was)."""
    hand = HandModel.load(mjcf(tmp_path / "h.xml", j2='axis="1 0 0"'))
    assert hand.joint_limits("j2") == (-np.inf, np.inf) and hand.joint_kind("j2") == "continuous"


@pytest.mark.parametrize(
    ("axis", "limits", "needle"),
    [
        ("0 0 0", 'lower="0" upper="1.5"', "joint 'j1' has axis xyz='0 0 0', which is no direction"),
        ("1e-200 0 0", 'lower="0" upper="1.5"', "axis xyz='1e-200 0 0'"),  # below what Pinocchio normalises
        ("1e300 1e300 0", 'lower="0" upper="1.5"', "axis xyz='1e300 1e300 0'"),  # its norm overflows
        ("1 0 0", 'lower="1.5" upper="0"', "joint 'j1' has limits lower=1.5 > upper=0"),
    ],
)
def test_urdf_joints_with_a_zero_axis_or_reversed_limits_are_model_errors(tmp_path, axis, limits, needle):
    """The zero axis was accepted (rank 0, first-round residue); reversed limits read as a continuous joint."""
    with pytest.raises(ModelError, match=needle):
        HandModel.load(urdf(tmp_path / "h.urdf", axis, limits))
    assert HandModel.load(urdf(tmp_path / "ok.urdf", "0 2 0")).joint_limits("j1") == (0.0, 1.5)


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        ('<equality><joint joint1="j2" joint2="nope"/></equality>', "unknown element 'nope'"),
        ('<equality><joint joint1="j2" joint2="j1" polycoef="0 inf 0 0 0"/></equality>', "polycoef that is not finite"),
        ('<tendon><fixed name="t"><joint joint="nope" coef="1"/></fixed></tendon>', "joint 'nope' not found"),
        ('<tendon><fixed name="t"><joint joint="j2" coef="nan"/><joint joint="j1" coef="1"/></fixed></tendon>'
         '<equality><tendon tendon1="t"/></equality>', "tendon 't' has a joint coefficient nan"),
        ('<tendon><fixed name="t" limited="true" range="nan 0.01"><joint joint="j2" coef="1"/>'
         '<joint joint="j1" coef="-1"/></fixed></tendon>', r"tendon 't' has a range \[nan, 0.01\]"),
    ],
)  # fmt: skip
def test_couplings_naming_missing_joints_or_non_finite_numbers_are_model_errors(tmp_path, extra, needle):
    with pytest.raises(ModelError, match=needle):
        HandModel.load(mjcf(tmp_path / "h.xml", extra=extra))
