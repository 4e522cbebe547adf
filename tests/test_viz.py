"""The meshcat scene, its static HTML in a real browser, the show server, and the study figures."""

from __future__ import annotations

import math
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import psutil
import pytest

from hand_design import HandParameters
from hand_design.exceptions import InvalidParameterError
from hand_design.sampling import Sampling
from hand_design.viz.draw import draw
from hand_design.viz.legend import CHAIN_COLORS
from hand_design.viz.scene import paper_scene, parse_q

COARSE = Sampling.paper(thumb_step=math.radians(30), finger_step=math.radians(30))
SHOW_COARSE = ["--thumb-step", "30", "--finger-step", "30", "--points", "3000"]


def _cli(*args, **kw):
    return subprocess.run([sys.executable, "-m", "hand_design", *args], capture_output=True, text=True, **kw)


def test_parse_q_checks_chain_count_and_limits():
    """--q values are degrees per chain, checked against the joint limits."""
    from hand_design import HandModel

    hand = HandModel.from_parameters()
    q = parse_q(["thumb=0,-45,10,-30,-30", "ring=10,-90,0,0"], hand)
    np.testing.assert_allclose(q["thumb"], np.radians([0, -45, 10, -30, -30]))
    for bad, needle in [
        ("thumb=0,0", "has 2 values"),
        ("pinky=0,0,0,0", "CHAIN one of"),
        ("index=0,40,0,0", "outside [-90, 30]"),
        ("index=a,0,0,0", "must be numbers"),
        ("index", "CHAIN=DEG"),
    ]:
        with pytest.raises(InvalidParameterError, match=needle.replace("[", r"\[").replace("]", r"\]")):
            parse_q([bad], hand)


def test_scene_clouds_subsample_and_overlaps():
    """Each cloud is a stated subsample of its grid; overlaps are thumb ∩ finger voxels."""
    sc = paper_scene(HandParameters(), COARSE, points=500)
    for _chain, cloud in sc.clouds.items():
        assert 0 < len(cloud.points) <= cloud.total
        assert abs(len(cloud.points) - min(500, cloud.total)) <= 10
        assert cloud.voxels.count > 0
    for f, vox in sc.overlaps.items():
        assert vox.count == sc.clouds["thumb"].voxels.intersection_count(sc.clouds[f].voxels)


class _Recorder:
    """Wraps a meshcat Visualizer and records the paths drawn into."""

    def __init__(self, vis):
        self.vis, self.paths = vis, []

    def __getitem__(self, path):
        self.paths.append(path)
        return self.vis[path]

    def __getattr__(self, name):
        return getattr(self.vis, name)


def test_scene_tree_is_organised():
    """hand, workspace/<chain>, overlap/<finger>, and compare/... for a second design."""
    from hand_design.viz.draw import open_viewer
    from hand_design.viz.server import MeshcatServer

    sc = paper_scene(HandParameters(), COARSE, points=200)
    with MeshcatServer.start() as server:
        rec = _Recorder(open_viewer(server.zmq_url))
        draw(rec, sc)
        draw(rec, sc, prefix="compare/")
    paths = set(rec.paths)
    for prefix in ("", "compare/"):
        assert any(p.startswith(f"{prefix}hand") for p in paths)
        for chain in CHAIN_COLORS:
            assert f"{prefix}workspace/{chain}" in paths
        for f in ("index", "middle", "ring", "little"):
            assert f"{prefix}overlap/{f}" in paths or sc.overlaps[f].count == 0


def _chromium() -> str | None:
    return shutil.which("chromium") or shutil.which("chromium-browser")


def _screenshot(html: Path, png: Path) -> None:
    exe = _chromium()
    if exe is None:
        if os.environ.get("CI") == "true":
            pytest.fail("chromium is not installed, but CI=true requires the browser test to run")
        pytest.skip("chromium is not installed (apt-get install chromium); the browser test needs it")
    with tempfile.TemporaryDirectory() as profile:
        subprocess.run(
            [
                exe,
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--no-first-run",
                f"--user-data-dir={profile}",
                "--window-size=1200,900",
                "--virtual-time-budget=10000",
                f"--screenshot={png}",
                html.as_uri(),
            ],
            capture_output=True,
            timeout=180,
            check=False,
        )
    assert png.exists(), "chromium wrote no screenshot"


@pytest.mark.browser
def test_static_html_renders_in_headless_chromium(tmp_path):
    """The static HTML (--color-by chain) draws a non-blank canvas with every chain's workspace colour."""
    import matplotlib.image as mpimg

    html = tmp_path / "scene.html"
    res = _cli("show", *SHOW_COARSE, "--color-by", "chain", "--html", str(html), "--quiet", timeout=300)
    assert res.returncode == 0, res.stderr
    assert html.stat().st_size > 100_000
    png = tmp_path / "shot.png"
    _screenshot(html, png)
    img = mpimg.imread(png)[:, :, :3]
    flat = img.reshape(-1, 3)
    assert flat.std(axis=0).max() > 0.05, "the page is one colour"
    distinct = np.unique((flat * 15).round().astype(int), axis=0)
    assert len(distinct) > 50
    for chain, rgb in CHAIN_COLORS.items():
        near = np.abs(flat - np.array(rgb)).max(axis=1) < 0.12
        assert near.sum() > 30, f"{chain} cloud colour {rgb} not found in the screenshot"


def test_show_serves_on_loopback_and_leaves_no_process():
    """The meshcat server listens on 127.0.0.1 only, and Ctrl-C stops it and its server."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "hand_design", "show", *SHOW_COARSE, "--quiet"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        line = proc.stdout.readline()
        assert line.startswith("meshcat: http://127.0.0.1:"), line + proc.stderr.read()
        me = psutil.Process(proc.pid)
        servers = [
            p for p in psutil.process_iter(["cmdline"]) if "hand_design.viz.server" in " ".join(p.info["cmdline"] or [])
        ]
        servers = [p for p in servers if p.ppid() == proc.pid]
        assert len(servers) == 1
        server = servers[0]
        listening = [c for c in server.net_connections(kind="inet") if c.status == psutil.CONN_LISTEN]
        assert listening
        assert {c.laddr.ip for c in listening} == {"127.0.0.1"}
        port = int(re.search(r"127\.0\.0\.1:(\d+)/", line).group(1))
        assert port in {c.laddr.port for c in listening}
        assert me.is_running()
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=30)
        assert proc.returncode == 0
        deadline = time.monotonic() + 10
        while server.is_running() and server.status() != psutil.STATUS_ZOMBIE and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not server.is_running() or server.status() == psutil.STATUS_ZOMBIE
    finally:
        if proc.poll() is None:
            proc.kill()


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--case", "9"], "weight case '9'"),
        (["--thumb", "0.2", "0.2", "0.2"], "sum to"),
        (["--q", "index=0,0"], "has 2 values"),
        (["--q", "thumb=0,0,0,0,45"], "outside"),
        (["--html", "/nonexistent/dir/scene.html"], "cannot write"),
    ],
)
def test_show_bad_input_is_exit_2(tmp_path, args, needle):
    """Unknown case, bad lengths, bad --q, unwritable path: one line, exit 2."""
    res = _cli("show", *SHOW_COARSE, "--results", str(tmp_path), *args, timeout=120)
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], res.stderr


def test_figures_are_written_and_not_trivial(tmp_path):
    """Every figure exists, is a sizeable PNG, and is not one colour."""
    import matplotlib.image as mpimg
    from study_utils import REDUCED_TOML

    from hand_design.study.config import StudyConfig
    from hand_design.study.outputs import write_figures
    from hand_design.study.run import run_study

    result = run_study(StudyConfig.from_toml(REDUCED_TOML), executor="serial", quiet=True, with_resolution=True)
    figures = write_figures(result, tmp_path / "figures")
    assert len(figures) == 8
    assert "figures/opposition.png" in figures.values()
    for title, rel in figures.items():
        path = tmp_path / rel
        img = mpimg.imread(path)
        assert img.shape[0] > 300 and img.shape[1] > 400, title
        assert img[:, :, :3].reshape(-1, 3).std(axis=0).max() > 0.05, title


def test_show_urdf_writes_html_for_a_users_hand(tmp_path):
    """``show --urdf FILE --tip ...`` draws each tip's cloud and the thumb's overlaps."""
    fixture = Path(__file__).parent / "fixtures" / "three_finger.urdf"
    html = tmp_path / "u.html"
    res = _cli(
        "show",
        "--urdf",
        str(fixture),
        "--tip",
        "f3_tip",
        "--thumb-tip",
        "f1_tip",
        "--step",
        "15",
        "--voxel",
        "0.01",
        "--fit-step",
        "--html",
        str(html),
        timeout=300,
    )
    assert res.returncode == 0, res.stderr
    assert "workspace/f3_tip: 175 of 175 fingertip positions" in res.stderr
    assert "overlap/f3_tip:" in res.stderr
    assert html.stat().st_size > 100_000
    bad = _cli("show", "--urdf", str(fixture), "--tip", "nope", "--html", str(tmp_path / "v.html"), timeout=120)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "v.html").exists()


# --- pose within limits, camera framing, meshes of a real hand ---------------------------------------------------

POSE_URDF = """<robot name="pose_test">
  <link name="base"/>
  <joint name="offset" type="revolute"><parent link="base"/><child link="a"/><axis xyz="1 0 0"/>
    <limit lower="0.263" upper="1.396" effort="1" velocity="1"/></joint>
  <link name="a"/>
  <joint name="negative" type="revolute"><parent link="a"/><child link="b"/><origin xyz="0 0 0.05"/>
    <axis xyz="0 1 0"/><limit lower="-1.2" upper="-0.4" effort="1" velocity="1"/></joint>
  <link name="b"/>
  <joint name="slide" type="prismatic"><parent link="b"/><child link="c"/><axis xyz="0 0 1"/>
    <limit lower="0.01" upper="0.03" effort="1" velocity="1"/></joint>
  <link name="c"/>
  <joint name="spin" type="continuous"><parent link="c"/><child link="d"/><axis xyz="0 0 1"/></joint>
  <link name="d"/>
  <joint name="follower" type="revolute"><parent link="d"/><child link="tip"/><origin xyz="0 0 0.02"/>
    <axis xyz="0 1 0"/><limit lower="-0.5" upper="0.5" effort="1" velocity="1"/>
    <mimic joint="negative" multiplier="-0.5" offset="0.1"/></joint>
  <link name="tip"/>
</robot>"""


def _limits_from_xml(text):
    """{joint: (lower, upper)} read from the URDF text itself (not from Pinocchio)."""
    import xml.etree.ElementTree as ET

    out = {}
    for j in ET.fromstring(text).iter("joint"):
        lim = j.find("limit")
        if j.get("type") in ("revolute", "prismatic") and lim is not None:
            out[j.get("name")] = (float(lim.get("lower")), float(lim.get("upper")))
    return out


def _value(model, q, name):
    jm = model.joints[model.getJointId(name)]
    return q[jm.idx_q : jm.idx_q + jm.nq]


def test_joint_pose_stays_inside_the_limits():
    """mid, zero (clipped), lower, upper from the URDF limits; explicit values; mimic joints follow their driver."""
    import pinocchio as pin

    from hand_design.viz.pose import joint_pose, parse_joint_values

    model = pin.buildModelFromXML(POSE_URDF)
    limits = _limits_from_xml(POSE_URDF)
    couplings = {"follower": ("negative", -0.5, 0.1)}
    for name, pick in [
        ("mid", lambda lo, hi: (lo + hi) / 2),
        ("zero", lambda lo, hi: min(max(0.0, lo), hi)),
        ("lower", lambda lo, hi: lo),
        ("upper", lambda lo, hi: hi),
    ]:
        q = joint_pose(model, name, couplings=couplings)
        for joint in ("offset", "negative", "slide"):
            assert _value(model, q, joint)[0] == pytest.approx(pick(*limits[joint]), abs=1e-15), (name, joint)
        assert _value(model, q, "spin") == pytest.approx([1.0, 0.0])  # continuous: angle 0
        follower = -0.5 * pick(*limits["negative"]) + 0.1  # lower: 0.7, clipped into [-0.5, 0.5]
        assert _value(model, q, "follower")[0] == pytest.approx(min(max(follower, -0.5), 0.5))
    q = joint_pose(model, "zero")
    assert _value(model, q, "offset")[0] == 0.263 and _value(model, q, "negative")[0] == -0.4  # never q = 0 there
    values = parse_joint_values(["offset=45", "slide=0.02", "spin=90"], model)
    assert values == pytest.approx({"offset": math.radians(45), "slide": 0.02, "spin": math.radians(90)})
    q = joint_pose(model, "mid", values, couplings)
    assert _value(model, q, "offset")[0] == pytest.approx(math.radians(45))
    assert _value(model, q, "spin") == pytest.approx([0.0, 1.0])
    for bad, needle in [
        ({"offset": 0.0}, "outside its limits [15.0688 deg, 79.9849 deg]"),
        ({"slide": 0.05}, "outside its limits [0.01, 0.03]"),
        ({"follower": 0.1}, "mimic joint following 'negative'"),
        ({"nope": 0.1}, "not a joint of the model"),
    ]:
        with pytest.raises(InvalidParameterError, match=re.escape(needle)):
            joint_pose(model, "mid", bad, couplings)
    with pytest.raises(InvalidParameterError, match="not one of"):
        joint_pose(model, "open")
    with pytest.raises(InvalidParameterError, match="is not a number"):
        parse_joint_values(["offset=x"], model)


def _look_at_projection(points, target, eye, fov_deg, aspect):
    """Normalised image coordinates of points seen by a z-up pinhole camera at target + eye looking at target."""
    cam = np.asarray(target) + np.asarray(eye)
    forward = (np.asarray(target) - cam) / np.linalg.norm(eye)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    rel = np.asarray(points) - cam
    depth = rel @ forward
    t = math.tan(math.radians(fov_deg) / 2)
    return (rel @ right) / (depth * t * aspect), (rel @ up) / (depth * t), depth


@pytest.mark.parametrize("seed", range(6))
def test_camera_placement_fills_and_centres_the_view(seed):
    """Every point projects inside the fill fraction, one side reaches it, and the image is centred."""
    from hand_design.viz.camera import box_corners, camera_placement

    rng = np.random.default_rng(seed)
    points = rng.normal(size=(200, 3)) * rng.uniform(0.01, 2.0, 3) + rng.normal(size=3)
    direction = rng.normal(size=3)
    direction[2] = abs(direction[2]) * 0.5
    aspect, fill, fov = rng.uniform(0.6, 2.0), rng.uniform(0.5, 0.95), 75.0
    for pts in (points, box_corners(points.min(axis=0), points.max(axis=0))):
        c = camera_placement(pts, direction=direction, fov_deg=fov, aspect=aspect, fill=fill)
        np.testing.assert_allclose(c.eye / np.linalg.norm(c.eye), direction / np.linalg.norm(direction), atol=1e-12)
        u, v, depth = _look_at_projection(pts, c.target, c.eye, fov, aspect)
        assert depth.min() > c.near > 0 and depth.max() < c.far
        assert max(np.abs(u).max(), np.abs(v).max()) == pytest.approx(fill, abs=1e-9)
        assert np.abs(u).max() <= fill + 1e-9 and np.abs(v).max() <= fill + 1e-9
        assert abs(u.max() + u.min()) < 1e-6 and abs(v.max() + v.min()) < 1e-6


def test_hand_points_are_the_drawn_geometry(tmp_path):
    """Mesh vertices (scaled, placed) and primitive boxes at q match yourdfpy's scene of the same URDF at q."""
    import io

    import pinocchio as pin
    import trimesh
    import yourdfpy

    from hand_design.viz.camera import bounds, hand_points
    from hand_design.viz.pose import joint_pose

    mesh = tmp_path / "m.stl"
    trimesh.creation.icosphere(subdivisions=2, radius=0.01).apply_translation([0.005, 0, 0]).export(mesh)
    text = POSE_URDF.replace(
        '<link name="b"/>',
        '<link name="b"><visual><origin xyz="0.01 0.02 0.03" rpy="0.3 -0.2 0.5"/><geometry>'
        f'<mesh filename="{mesh}" scale="2 1 3"/></geometry></visual></link>',
    ).replace(
        '<link name="tip"/>',
        '<link name="tip"><visual><origin xyz="0 0 0.01" rpy="0 0.4 0"/><geometry><box size="0.02 0.01 0.04"/>'
        "</geometry></visual></link>",
    )
    model = pin.buildModelFromXML(text)
    visual = pin.buildGeomFromUrdfString(model, text, pin.GeometryType.VISUAL)
    q = joint_pose(model, "mid", {"offset": 0.9, "spin": 0.7}, {"follower": ("negative", -0.5, 0.1)})
    robot = yourdfpy.URDF.load(io.StringIO(text), load_meshes=True)
    cfg = {}
    for name in robot.actuated_joint_names:
        jm = model.joints[model.getJointId(name)]
        v = q[jm.idx_q : jm.idx_q + jm.nq]
        cfg[name] = math.atan2(v[1], v[0]) if jm.nq == 2 else v[0]
    robot.update_cfg(cfg)
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    frames = np.array([f.translation for f in data.oMf])
    lo, hi = bounds(hand_points(model, visual, q))
    np.testing.assert_allclose(lo, np.minimum(robot.scene.bounds[0], frames.min(axis=0)), atol=1e-9)
    np.testing.assert_allclose(hi, np.maximum(robot.scene.bounds[1], frames.max(axis=0)), atol=1e-9)


def _allegro():
    from test_meshes import _erd

    from hand_design.sources.models import ALLEGRO_RIGHT

    return _erd() / ALLEGRO_RIGHT


ALLEGRO_TIPS = ["--tip", "link_3.0_tip", "--tip", "link_7.0_tip", "--tip", "link_11.0_tip"]


def test_allegro_scene_mid_pose_and_meshes(monkeypatch):
    """The real Allegro: drawn at mid-range (joint_12.0 is not at 0), with all 21 meshes, no ROS variable."""
    import xml.etree.ElementTree as ET

    from hand_design import HandModel
    from hand_design.sampling import Sampling
    from hand_design.spec import HandSpec
    from hand_design.viz.draw import scene_geometry
    from hand_design.viz.scene import model_scene

    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    path = _allegro()
    spec = HandSpec.from_tips(["link_3.0_tip"], thumb="link_15.0_tip")
    sc, _ = model_scene(HandModel.load(path), spec, Sampling(step=math.radians(30), fit_step=True), points=50)
    model = sc.hand.model
    limits = _limits_from_xml(path.read_text())
    assert limits["joint_12.0"][0] > 0
    for name, (lo, hi) in limits.items():
        assert _value(model, sc.q, name)[0] == pytest.approx((lo + hi) / 2, abs=1e-15)
    visual, error = scene_geometry(sc)
    assert error is None and sc.missing_meshes == ()
    n_visual = sum(1 for _ in ET.fromstring(path.read_text()).iter("visual"))
    assert visual.ngeoms == n_visual == 21
    assert all(Path(o.meshPath).is_file() for o in visual.geometryObjects)


def test_show_urdf_with_a_missing_mesh_warns_and_draws_the_rest(tmp_path):
    """A mesh that cannot be found is named on stderr; the hand is drawn without it, exit 0."""
    fixture = Path(__file__).parent / "fixtures" / "three_finger.urdf"
    text = fixture.read_text().replace(
        '<link name="palm"/>',
        '<link name="palm"><visual><geometry><mesh filename="package://nowhere/palm.stl"/></geometry></visual>'
        '<visual><geometry><box size="0.1 0.1 0.01"/></geometry></visual></link>',
    )
    urdf = tmp_path / "hand.urdf"
    urdf.write_text(text)
    html = tmp_path / "u.html"
    res = _cli(
        "show", "--urdf", str(urdf), "--tip", "f1_tip", "--step", "45", "--fit-step", "--points", "50",
        "--html", str(html), "--pose", "upper", "--joint", "f1_j1=30", timeout=300,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert "1 mesh file not found" in res.stderr and "package://nowhere/palm.stl" in res.stderr
    assert "hand: hand.urdf (1 visual geometries, 0 from mesh files); 1 mesh files not found" in res.stderr
    assert html.is_file()
    for args, needle in [
        (["--joint", "f1_j1=120"], "outside its limits"),
        (["--pose", "open"], "pose of the paper hand"),
        (["--joint", "f3_j3=10"], "mimic joint"),
    ]:
        bad = _cli("show", "--urdf", str(urdf), "--tip", "f1_tip", "--html", str(tmp_path / "b.html"), *args)
        assert bad.returncode == 2 and needle in bad.stderr and len(bad.stderr.strip().splitlines()) == 1, bad.stderr


@pytest.mark.browser
def test_allegro_html_shows_the_hand_centred_and_filling_the_view(tmp_path):
    """The static page of the real Allegro: its dark meshes are drawn, centred, and the scene fills the view."""
    import matplotlib.image as mpimg

    path = _allegro()
    html = tmp_path / "allegro.html"
    res = _cli(
        "show", "--urdf", str(path), *ALLEGRO_TIPS, "--thumb-tip", "link_15.0_tip", "--step", "30", "--fit-step",
        "--points", "1500", "--voxel", "0.01", "--html", str(html), timeout=300,
        env={k: v for k, v in os.environ.items() if k != "ROS_PACKAGE_PATH"},
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert "21 visual geometries, 21 from mesh files" in res.stderr
    # The legend overlay (at the end of the body) is not part of the framed scene: take it out.
    page = html.read_text()
    html.write_text(page[: page.index('<div id="hand-design-legend"')] + page[page.rindex("</body>") :])
    png = tmp_path / "shot.png"
    _screenshot(html, png)
    img = mpimg.imread(png)[:, :, :3]
    h, w = img.shape[:2]
    dark = img.max(axis=2) < 0.25  # Allegro's links are near-black; the page is white to light grey
    assert dark.sum() > 0.03 * h * w, "the hand's meshes are not drawn"
    background = (img.min(axis=2) > 0.85) & (np.ptp(img, axis=2) < 0.06)
    drawn = ~background
    drawn[:40, w - 260 :] = False  # meshcat's "Open Controls" bar
    # Rows and columns with a few drawn pixels: meshcat's axes are one-pixel lines and do not count.
    rows, cols = np.nonzero(drawn.sum(axis=1) >= 4)[0], np.nonzero(drawn.sum(axis=0) >= 4)[0]
    top, bottom, left, right = rows.min(), rows.max(), cols.min(), cols.max()
    # The camera is aimed for a 4:3 view at 85 %: the scene spans that fraction of the height, centred.
    assert (bottom - top) / h > 0.75
    assert abs((top + bottom) / 2 - h / 2) < 0.05 * h and abs((left + right) / 2 - w / 2) < 0.08 * w
    ys, xs = np.nonzero(dark)
    assert abs(ys.mean() - h / 2) < 0.2 * h and abs(xs.mean() - w / 2) < 0.2 * w  # the hand is in the middle


def test_subsample_of_a_tiny_count_on_a_large_grid_has_points():
    """--points far below the grid size: each chunk's share rounds at random, and at least one point comes out."""
    import math

    from hand_design import HandModel, HandParameters
    from hand_design.grid import JointGrid
    from hand_design.kinematics import ChainKinematics
    from hand_design.viz.scene import _subsample

    hand = HandModel.from_parameters(HandParameters())

    def subsample(chain, count):
        grid = JointGrid.for_chain(hand.chain(chain), math.radians(3))
        kin = ChainKinematics(hand.model, hand.chain(chain), grid)
        return _subsample(kin, count, np.random.default_rng(0)), grid.size

    pts, size = subsample("thumb", 10)
    assert size > 10**7 and 1 <= len(pts) <= 40 and pts.shape[1] == 3
    many, _ = subsample("index", 5000)
    assert 4000 <= len(many) <= 6000
