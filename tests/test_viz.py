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
from hand_design.metrics import MetricSettings
from hand_design.viz.scene import CHAIN_COLORS, InvalidConfigurationError, build_scene, draw, parse_q

COARSE = MetricSettings(thumb_step=math.radians(30), finger_step=math.radians(30))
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
        with pytest.raises(InvalidConfigurationError, match=needle.replace("[", r"\[").replace("]", r"\]")):
            parse_q([bad], hand)


def test_scene_clouds_subsample_and_overlaps():
    """Each cloud is a stated subsample of its grid; overlaps are thumb ∩ finger voxels."""
    sc = build_scene(HandParameters(), COARSE, points=500)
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
    from hand_design.viz.scene import open_viewer
    from hand_design.viz.server import MeshcatServer

    sc = build_scene(HandParameters(), COARSE, points=200)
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
    """The static HTML draws a non-blank canvas with every chain's workspace colour."""
    import matplotlib.image as mpimg

    html = tmp_path / "scene.html"
    res = _cli("show", *SHOW_COARSE, "--html", str(html), "--quiet", timeout=300)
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
    assert len(figures) == 7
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
        "f1_tip",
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
