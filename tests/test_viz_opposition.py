"""show: workspace voxels coloured by the orientation reachability index, and the opposable overlap."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from hand_design import HandParameters
from hand_design.exceptions import InvalidParameterError
from hand_design.orientation import bins_for
from hand_design.sampling import Sampling
from hand_design.viz import draw as draw_mod
from hand_design.viz.draw import OPPOSABLE_BOX_FRACTION, draw
from hand_design.viz.legend import CHAIN_COLORS, color_scale, legend_html, with_legend
from hand_design.viz.scene import ChainCloud, DesignScene, opposable_voxels, paper_scene
from hand_design.voxels import VoxelSet

COARSE = Sampling.paper(thumb_step=math.radians(30), finger_step=math.radians(30))
K = 64


class _Node:
    def __init__(self, owner, path):
        self.owner, self.path = owner, path

    def set_object(self, obj, material=None):
        self.owner.objects[self.path] = (obj, material)

    def set_transform(self, matrix):
        self.owner.transforms[self.path] = matrix


class _FakeViewer:
    """Records what :func:`draw` sends to each path (no meshcat server)."""

    def __init__(self):
        self.objects, self.transforms = {}, {}

    def __getitem__(self, path):
        return _Node(self, path)


@pytest.fixture
def no_hand(monkeypatch):
    """Draw no hand geometry (it needs a meshcat server): only the workspaces and the boxes."""
    monkeypatch.setattr(draw_mod, "scene_geometry", lambda scene: (None, "not drawn in this test"))


def _bits(masks_row) -> list[int]:
    """The bins set in one voxel's mask row, by a plain loop over its words and bits."""
    return [64 * w + b for w, word in enumerate(masks_row) for b in range(64) if (int(word) >> b) & 1]


def _viridis(t):
    import matplotlib

    return np.array(matplotlib.colormaps["viridis"](t)[:3])


def _mask(bins, words=1):
    row = [0] * words
    for b in bins:
        row[b // 64] |= 1 << (b % 64)
    return row


def _synthetic_scene(voxels: dict[str, VoxelSet], overlaps=None, opposable=None) -> DesignScene:
    from hand_design import HandModel

    hand = HandModel.from_parameters()
    clouds = {c: ChainCloud(c, v.centers(), v.count, v) for c, v in voxels.items()}
    return DesignScene(
        hand, hand.neutral(), clouds, overlaps or {}, "synthetic",
        opposable=opposable or {}, opposition=math.radians(30) if opposable else None,
    )  # fmt: skip


def test_voxel_colours_follow_the_reachability_index(no_hand):
    """All bins -> the top of viridis, one bin -> its bottom, in between on the linear scale [1/K, max]."""
    bins = [list(range(K)), [5], [0, 1, 2, 3], list(range(0, K, 2))]
    keys = np.array([10, 20, 30, 40], dtype=np.int64)
    masks = np.array([_mask(b) for b in bins], dtype=np.uint64)
    v = VoxelSet(keys, 0.05, masks, K)
    sc = _synthetic_scene({"thumb": v})
    vis = _FakeViewer()
    lines = draw(vis, sc, point_size=0.01)
    points, _ = vis.objects["workspace/thumb"]
    colors = np.asarray(points.geometry.color).T
    np.testing.assert_allclose(np.asarray(points.geometry.position).T, v.centers(), atol=1e-6)
    index = np.array([len(_bits(row)) / K for row in masks])
    assert index.tolist() == [1.0, 1 / K, 4 / K, 0.5]
    lo, hi = 1 / K, 1.0
    for c, x in zip(colors, index):
        np.testing.assert_allclose(c, _viridis((x - lo) / (hi - lo)), atol=1e-6)
    np.testing.assert_allclose(colors[0], _viridis(1.0), atol=1e-6)  # all bins: top colour
    np.testing.assert_allclose(colors[1], _viridis(0.0), atol=1e-6)  # one bin: bottom colour
    assert any("coloured by orientation reachability" in line for line in lines)
    scale = color_scale([sc])
    assert (scale.lo, scale.hi, scale.bins) == (1 / K, 1.0, K)


def test_paper_workspace_colours_match_an_independent_index(no_hand):
    """The paper hand's clouds: one point per voxel, its colour from the index counted bit by bit, several colours."""
    sc = paper_scene(HandParameters(), COARSE, points=100)
    vis = _FakeViewer()
    scale = color_scale([sc])
    draw(vis, sc, point_size=0.01, scale=scale)
    every = {c: np.array([len(_bits(r)) / K for r in cl.voxels.orientations]) for c, cl in sc.clouds.items()}
    hi = max(x.max() for x in every.values())
    assert scale.hi == pytest.approx(hi) and scale.lo == 1 / K and hi > 2 / K
    for chain, cloud in sc.clouds.items():
        points, _ = vis.objects[f"workspace/{chain}"]
        colors = np.asarray(points.geometry.color).T
        assert len(colors) == cloud.voxels.count
        expected = np.array([_viridis((x - 1 / K) / (hi - 1 / K)) for x in every[chain]])
        np.testing.assert_allclose(colors, expected, atol=1e-6)
    thumb = np.asarray(vis.objects["workspace/thumb"][0].geometry.color).T
    assert len(np.unique(thumb.round(3), axis=0)) >= 5, "the thumb's voxels are all one colour"


def test_chain_colours_and_no_bins_fall_back_to_the_fingertip_cloud(no_hand):
    """--color-by chain, or voxels without masks: the fingertip positions in the chain's colour."""
    sc = paper_scene(HandParameters(), COARSE, points=100)
    vis = _FakeViewer()
    draw(vis, sc, point_size=0.01, color_by="chain")
    points, _ = vis.objects["workspace/index"]
    np.testing.assert_allclose(np.asarray(points.geometry.position).T, sc.clouds["index"].points, atol=1e-6)
    colors = np.asarray(points.geometry.color).T
    np.testing.assert_allclose(colors, np.tile(CHAIN_COLORS["index"], (len(colors), 1)), atol=1e-6)
    bare = _synthetic_scene({"thumb": VoxelSet(np.array([1, 2], dtype=np.int64), 0.05)})
    vis = _FakeViewer()
    lines = draw(vis, bare, point_size=0.01)
    assert color_scale([bare]) is None
    assert any("no orientation bins, coloured by chain" in line for line in lines)
    with pytest.raises(InvalidParameterError, match="colour mode"):
        draw(vis, bare, point_size=0.01, color_by="rainbow")


def _opposable_by_loop(thumb: VoxelSet, finger: VoxelSet, theta: float) -> set[int]:
    """Keys of thumb ∩ finger where some thumb bin centre is at least pi - theta from some finger bin centre."""
    dirs = bins_for(thumb.bins).directions
    fkeys = {int(k): r for k, r in zip(finger.keys, finger.orientations)}
    out = set()
    for key, trow in zip(thumb.keys, thumb.orientations):
        frow = fkeys.get(int(key))
        if frow is None:
            continue
        found = False
        for t in _bits(trow):
            for f in _bits(frow):
                angle = math.acos(max(-1.0, min(1.0, float(dirs[t] @ dirs[f]))))
                if angle >= math.pi - theta - 1e-9:
                    found = True
                    break
            if found:
                break
        if found:
            out.add(int(key))
    return out


@pytest.mark.parametrize("deg", [30, 60])
def test_opposable_path_holds_exactly_the_opposable_voxels(no_hand, deg):
    """opposable/<finger> boxes sit at the voxels an independent loop over voxels and bins finds, and only there."""
    theta = math.radians(deg)
    settings = Sampling.paper(thumb_step=math.radians(15), finger_step=math.radians(15), opposition=theta)
    sc = paper_scene(HandParameters(), settings, points=100)
    assert sc.opposition == theta
    vis = _FakeViewer()
    lines = draw(vis, sc, point_size=0.01)
    thumb = sc.clouds["thumb"].voxels
    total = 0
    for finger in ("index", "middle", "ring", "little"):
        fv = sc.clouds[finger].voxels
        expected = _opposable_by_loop(thumb, fv, theta)
        got = sc.opposable[finger]
        assert set(got.keys.tolist()) == expected, finger
        assert expected <= set(sc.overlaps[finger].keys.tolist())
        total += len(expected)
        assert f"opposable/{finger}: {len(expected):,} of {sc.overlaps[finger].count:,} shared voxels" in "\n".join(
            lines
        )
        if not expected:
            assert f"opposable/{finger}" not in vis.objects
            continue
        mesh, material = vis.objects[f"opposable/{finger}"]
        boxes = np.asarray(mesh.vertices).reshape(-1, 8, 3)
        centres = boxes.mean(axis=1)
        want = VoxelSet(np.array(sorted(expected), dtype=np.int64), thumb.voxel_size).centers()
        assert len(centres) == len(want)
        np.testing.assert_allclose(np.sort(centres, axis=0), np.sort(want, axis=0), atol=1e-6)
        np.testing.assert_allclose(np.ptp(boxes, axis=1), thumb.voxel_size * OPPOSABLE_BOX_FRACTION, atol=1e-6)
        assert not material.transparent and material.opacity == 1.0
        plain, plain_material = vis.objects[f"overlap/{finger}"]
        assert len(np.asarray(plain.vertices)) == 8 * sc.overlaps[finger].count and plain_material.transparent
    assert total > 0, "no opposable voxel at all: the test checks nothing"


def test_opposable_voxels_needs_masks():
    """Sets without orientation masks give None (nothing to draw), not an error."""
    a = VoxelSet(np.array([1, 2], dtype=np.int64), 0.05)
    b = VoxelSet(np.array([2], dtype=np.int64), 0.05, np.array([[1]], dtype=np.uint64), K)
    assert opposable_voxels(a, b, 0.5) is None and opposable_voxels(b, a, 0.5) is None
    assert opposable_voxels(b, b, 0.5).count == 0  # bin 0 does not oppose itself


def test_legend_html_names_the_scale_and_the_counts():
    """The overlay holds the colour bar with its ends, the overlap and opposable counts, and goes into the body."""
    sc = paper_scene(HandParameters(), COARSE, points=100)
    scale = color_scale([sc])
    legend = legend_html([sc], "reachability", scale)
    assert 'id="hand-design-legend"' in legend and "hand-design-colorbar" in legend
    assert "(shared / opposable voxels)" in legend and "within 30°" in legend
    assert "linear-gradient" in legend and f"{scale.lo:.3f} (1 bin)" in legend and f"{scale.hi:.3f}" in legend
    for finger, vox in sc.overlaps.items():
        assert f"{finger}: {vox.count:,} / {sc.opposable[finger].count:,}</div>" in legend
    page = with_legend("<html><body><div id='meshcat-pane'></div></body></html>", legend)
    assert page.index(legend) < page.index("</body>")
    chains = legend_html([sc], "chain", None)
    assert "hand-design-colorbar" not in chains and "thumb" in chains


def _cli(*args, **kw):
    return subprocess.run([sys.executable, "-m", "hand_design", *args], capture_output=True, text=True, **kw)


SHOW_COARSE = ["--thumb-step", "30", "--finger-step", "30", "--points", "500"]


def test_show_opposition_and_color_by_flags(tmp_path):
    """--opposition DEG sets theta of the opposable boxes; the HTML carries the legend; bad values exit 2."""
    html = tmp_path / "s.html"
    res = _cli("show", *SHOW_COARSE, "--opposition", "60", "--html", str(html), timeout=300)
    assert res.returncode == 0, res.stderr
    assert "opposable/index:" in res.stderr and "(within 60 deg)" in res.stderr
    assert "viridis from 0.016 (1 bin)" in res.stderr
    text = html.read_text()
    assert 'id="hand-design-legend"' in text and "within 60°" in text
    res = _cli("show", *SHOW_COARSE, "--color-by", "chain", "--html", str(html), timeout=300)
    assert res.returncode == 0, res.stderr
    assert "fingertip positions" in res.stderr and "hand-design-colorbar" not in html.read_text()
    for bad in (["--opposition", "200"], ["--opposition", "x"], ["--color-by", "rainbow"]):
        res = _cli("show", *SHOW_COARSE, *bad, "--html", str(tmp_path / "b.html"), timeout=120)
        assert res.returncode == 2, (bad, res.stderr)
        assert not (tmp_path / "b.html").exists()


@pytest.mark.browser
def test_reachability_html_renders_the_colours_and_the_legend(tmp_path):
    """In Chromium: the voxels show several viridis colours, and the legend's colour bar spans the whole map."""
    import matplotlib
    import matplotlib.image as mpimg
    from test_viz import _screenshot

    html = tmp_path / "scene.html"
    res = _cli("show", *SHOW_COARSE, "--html", str(html), "--quiet", timeout=300)
    assert res.returncode == 0, res.stderr
    png = tmp_path / "shot.png"
    _screenshot(html, png)
    img = mpimg.imread(png)[:, :, :3]
    viridis = matplotlib.colormaps["viridis"](np.linspace(0, 1, 256))[:, :3]

    def segments(pixels):
        """Pixels within 0.02 of a viridis colour, counted in 16 segments of the map."""
        d = np.abs(pixels[:, None, :] - viridis[None, :, :]).max(axis=2)
        near = d.min(axis=1) < 0.02
        return np.bincount(d.argmin(axis=1)[near] // 16, minlength=16)

    legend = img[:300, :460].reshape(-1, 3)  # the overlay sits at the upper left
    scene = np.concatenate([img[300:].reshape(-1, 3), img[:300, 460:].reshape(-1, 3)])
    scene = scene[:: max(1, len(scene) // 200_000)]
    in_scene, in_legend = segments(scene), segments(legend)
    assert (in_legend > 30).sum() >= 14, f"the colour bar is not drawn: {in_legend}"
    assert in_scene[0] > 200, "no voxel at the bottom colour (one bin)"
    assert (in_scene > 5).sum() >= 4, f"the voxels are nearly one colour: {in_scene}"
    dark_text = (img[:300, :460].max(axis=2) < 0.3).sum()
    assert dark_text > 500, "the legend's text is not drawn"
