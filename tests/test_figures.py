"""Figures: drawing in a forked child, and the parent's fallback; the reachability and opposition figure."""

import pytest


def test_figures_drawn_by_a_forked_child_fall_back_to_the_parent(tmp_path):
    """Every other figure is drawn in a forked child; when the child fails, the parent draws its share."""
    import os

    from hand_design.study.outputs.figures import _draw_all

    parent = os.getpid()

    def draw(tag, fail_in_child):
        def run(result, path):
            if os.getpid() != parent and fail_in_child:
                raise RuntimeError("fails in the child only")
            path.write_text(f"{tag} {os.getpid() == parent}")
            return path

        return run

    for fail, expected in (
        (False, {"a": "True", "b": "False", "c": "True", "d": "False"}),
        (True, dict.fromkeys("abcd", "True")),
    ):
        out = tmp_path / str(fail)
        jobs = [(t, draw(t, fail and t == "b"), f"{t}.txt") for t in ("a", "b", "c", "d")]
        _draw_all(None, out, jobs)
        assert {p.stem: p.read_text().split()[1] for p in out.glob("*.txt")} == expected


def test_max_projection_is_the_largest_index_of_each_column():
    """The heat map of the reachability figure: per (x, y) cell the max over z, NaN where no voxel."""
    import numpy as np

    from hand_design.study.outputs.workspace_figures import _max_projection
    from hand_design.voxels import VoxelSet

    rng = np.random.default_rng(3)
    ijk = np.unique(rng.integers(-4, 5, size=(120, 3)), axis=0)
    v = VoxelSet.from_indices(ijk, 0.05)
    index = rng.random(v.count)
    image, extent = _max_projection(v, index, axis=2)
    got = v.indices
    lo = got.min(axis=0)
    for row in range(image.shape[0]):
        for col in range(image.shape[1]):
            sel = (got[:, 0] - lo[0] == col) & (got[:, 1] - lo[1] == row)
            if sel.any():
                assert image[row, col] == index[sel].max()
            else:
                assert np.isnan(image[row, col])
    hi = got.max(axis=0) + 1
    assert extent == pytest.approx((lo[0] * 0.05, hi[0] * 0.05, lo[1] * 0.05, hi[1] * 0.05))


@pytest.fixture(scope="module")
def reduced_result():
    from study_utils import REDUCED_TOML

    from hand_design.study.config import StudyConfig
    from hand_design.study.run import run_study

    return run_study(StudyConfig.from_toml(REDUCED_TOML), executor="serial", quiet=True)


def test_opposition_figure_is_a_png_listed_in_figure_files(tmp_path, reduced_result):
    """opposition.png is written (a PNG, not one colour) and named in FIGURE_FILES; without masks it is left out."""
    from dataclasses import replace

    import matplotlib.image as mpimg

    from hand_design.study.outputs import FIGURE_FILES, write_figures
    from hand_design.study.outputs.workspace_figures import optimum_opposition
    from hand_design.voxels import VoxelSet

    path = optimum_opposition(reduced_result, tmp_path / "opposition.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    img = mpimg.imread(path)
    assert img.shape[0] > 500 and img.shape[1] > 1000
    assert img[:, :, :3].reshape(-1, 3).std(axis=0).max() > 0.05
    figures = write_figures(reduced_result, tmp_path / "figures")
    assert "figures/opposition.png" in figures.values()
    for rel in figures.values():
        assert rel.split("/", 1)[1] in FIGURE_FILES
        assert (tmp_path / rel).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    bare = replace(
        reduced_result,
        thumb=tuple(replace(m, voxels=VoxelSet(m.voxels.keys, m.voxels.voxel_size)) for m in reduced_result.thumb),
    )
    assert "figures/opposition.png" not in write_figures(bare, tmp_path / "bare" / "figures").values()
