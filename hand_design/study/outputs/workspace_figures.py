"""Figures of the optima's workspaces: voxel clouds with the overlaps, reachability with the opposable overlap."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ...orientation import opposable, opposing_masks, reachability
from ...params import FINGER_NAMES
from ...voxels import VoxelSet
from ..run import StudyResult
from .plotting import CHAIN_COLORS, pyplot, save_png
from .tables import format_lengths

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.image import AxesImage

    from ..pairs import Optimum


def optimum_clouds(result: StudyResult, path: Path, cases: tuple[str, ...] = ("1", "2")) -> Path:
    """Workspace voxel clouds and thumb-finger overlaps of two cases' optima, in 3D."""
    plt = pyplot()
    names = _figure_cases(result, cases)
    fig = plt.figure(figsize=(7 * len(names), 6.5), constrained_layout=True)
    for k, name in enumerate(names):
        ax = fig.add_subplot(1, len(names), k + 1, projection="3d")
        opt, thumb, fingers = _optimum_voxels(result, name)
        for chain, vox in (("thumb", thumb), *((f, fingers[f]) for f in FINGER_NAMES)):
            c = vox.centers()
            ax.scatter(*c.T, s=5, alpha=0.45, color=CHAIN_COLORS[chain], label=chain, depthshade=False)
        shared = [thumb.intersection(fingers[f]).centers() for f in FINGER_NAMES]
        allshared = np.concatenate(shared) if shared else np.zeros((0, 3))
        label = f"thumb-finger overlap ({len(allshared)} voxels)"
        ax.scatter(*allshared.T, s=5, color="black", marker="s", alpha=0.9, depthshade=False, label=label)
        every = np.concatenate([thumb.centers(), *(fingers[f].centers() for f in FINGER_NAMES)])
        ax.set_box_aspect(tuple(np.ptp(every, axis=0) + 1e-9))
        ax.set(xlabel="x [HL]", ylabel="y [HL]", zlabel="z [HL]")
        ax.set_title(f"case {name}: thumb {format_lengths(opt.thumb)}, finger {format_lengths(opt.finger)}", size=10)
        ax.view_init(elev=25, azim=-60)
        leg = ax.legend(loc="upper left", fontsize=8, markerscale=3)
        for h in leg.legend_handles:
            h.set_alpha(1.0)
    fig.suptitle("Workspace voxels (voxel centres) and thumb-finger overlap of the optima")
    return save_png(fig, path)


def has_orientations(result: StudyResult, cases: tuple[str, ...] = ("1", "2")) -> bool:
    """Whether the voxel sets of the optima of ``cases`` (or of the first case) carry orientation masks."""
    for name in _figure_cases(result, cases):
        _, thumb, fingers = _optimum_voxels(result, name)
        if any(v.orientations is None for v in (thumb, *fingers.values())):
            return False
    return True


def _figure_cases(result: StudyResult, cases: tuple[str, ...]) -> list[str]:
    return [c for c in cases if c in result.optima] or [result.config.cases[0].name]


def _max_projection(
    voxels: VoxelSet, index: np.ndarray, axis: int
) -> tuple[np.ndarray, tuple[float, float, float, float]]:
    """The max of ``index`` over ``axis`` on the voxels' grid (NaN where no voxel), and its imshow extent."""
    ijk = voxels.indices
    a, b = [k for k in range(3) if k != axis]
    lo = ijk.min(axis=0)
    shape = ijk.max(axis=0) - lo + 1
    image = np.full((int(shape[b]), int(shape[a])), -np.inf)
    np.maximum.at(image, (ijk[:, b] - lo[b], ijk[:, a] - lo[a]), index)
    image[np.isneginf(image)] = np.nan
    s = voxels.voxel_size
    extent = (lo[a] * s, (lo[a] + shape[a]) * s, lo[b] * s, (lo[b] + shape[b]) * s)
    x0, x1, y0, y1 = (float(x) for x in extent)
    return image, (x0, x1, y0, y1)


def _optimum_voxels(result: StudyResult, name: str) -> tuple[Optimum, VoxelSet, dict[str, VoxelSet]]:
    """Case ``name``'s optimum, its thumb's voxel set and its fingers' voxel sets by finger."""
    opt = result.optima[name]
    thumb = result.thumb[result.design_rows[opt.thumb_index]].voxels
    fingers = {f: m.voxels for f, m in result.fingers[result.design_cols[opt.finger_index]].items()}
    return opt, thumb, fingers


def optimum_opposition(result: StudyResult, path: Path, cases: tuple[str, ...] = ("1", "2")) -> Path:
    """Per optimum: the thumb's and index finger's reachability (max along z), the overlap seen along y."""
    plt = pyplot()
    rows = [(name, *_optimum_voxels(result, name)) for name in _figure_cases(result, cases)]
    every = [v for _, _, t, fs in rows for v in (t, *fs.values()) if v.count and v.orientations is not None]
    bins = max(v.bins for v in every)
    index = {id(v): reachability(v.orientations, v.bins) for v in every if v.orientations is not None}
    lo = 1.0 / bins
    hi = max(lo * 1.0001, max(float(x.max()) for x in index.values()))
    fig, axes = plt.subplots(
        len(rows), 3, figsize=(18, 5 * len(rows)), constrained_layout=True, squeeze=False,
        gridspec_kw={"width_ratios": (1.0, 1.0, 0.8)},
    )  # fmt: skip
    for r, (name, opt, thumb, fingers) in enumerate(rows):
        im = _reachability_panels(axes[r, 0], axes[r, 1], name, thumb, fingers, index, (lo, hi))
        if im is not None:
            fig.colorbar(im, ax=axes[r, :2].tolist(), shrink=0.9, label=f"reachability index (fraction of {bins} bins)")
        _overlap_panel(axes[r, 2], name, thumb, fingers, bins, result.config.metrics.opposition)
        axes[r, 0].annotate(
            f"thumb {format_lengths(opt.thumb)}, finger {format_lengths(opt.finger)}",
            (0, 1.22), xycoords="axes fraction", fontsize=11, weight="bold",
        )  # fmt: skip
    fig.suptitle("Orientation reachability (max projection along z) and opposable overlap of the optima")
    return save_png(fig, path)


def _reachability_panels(
    thumb_ax: Axes,
    finger_ax: Axes,
    name: str,
    thumb: VoxelSet,
    fingers: dict[str, VoxelSet],
    index: dict[int, np.ndarray],
    limits: tuple[float, float],
) -> AxesImage | None:
    """Draw the thumb's and the index finger's reachability heat maps; the last image drawn, for the colour bar."""
    im = None
    finger = fingers.get("index") or next(iter(fingers.values()))
    fname = "index" if "index" in fingers else next(iter(fingers))
    for ax, chain, vox in ((thumb_ax, "thumb", thumb), (finger_ax, fname, finger)):
        if vox.count == 0 or id(vox) not in index:
            ax.text(0.5, 0.5, "no voxels", ha="center", va="center", transform=ax.transAxes)
            continue
        image, extent = _max_projection(vox, index[id(vox)], axis=2)
        im = ax.imshow(
            np.ma.masked_invalid(image), origin="lower", extent=extent, cmap="viridis", vmin=limits[0],
            vmax=limits[1], interpolation="nearest",
        )  # fmt: skip
        ax.set(aspect="equal", xlabel="x [HL]", ylabel="y [HL]")
        ax.set_title(
            f"case {name}: {chain} reachability, max over z\n"
            f"(mean {index[id(vox)].mean():.3f} over {vox.count:,} voxels)",
            fontsize=10,
        )
    return im


def _overlap_panel(ax: Axes, name: str, thumb: VoxelSet, fingers: dict[str, VoxelSet], bins: int, theta: float) -> None:
    """Draw the thumb-finger overlap voxels seen along y, cells with an opposable voxel filled."""
    from matplotlib.lines import Line2D

    opp = opposing_masks(bins, float(theta))
    handles, texts, filled_cells = [], [], []
    for f, fv in fingers.items():
        keys, i, j = np.intersect1d(thumb.keys, fv.keys, assume_unique=True, return_indices=True)
        if thumb.orientations is None or fv.orientations is None:
            continue
        ok = opposable(thumb.orientations[i], fv.orientations[j], opp) if len(keys) else np.zeros(0, bool)
        shared = VoxelSet(keys, thumb.voxel_size).centers()
        # one marker per (x, z) cell: filled when some voxel of the column along y is opposable
        cells: dict[tuple[float, float], bool] = {}
        for (x, _, z), o in zip(shared, ok):
            cells[(x, z)] = cells.get((x, z), False) or bool(o)
        xz = np.array(list(cells), dtype=float).reshape(-1, 2)
        filled = np.array(list(cells.values()), dtype=bool)
        color = CHAIN_COLORS.get(f, "0.3")
        ax.scatter(xz[~filled, 0], xz[~filled, 1], s=30, marker="s", facecolors="none", edgecolors=color, lw=1)
        filled_cells.append((xz[filled], color))  # drawn over every hollow marker
        handles.append(Line2D([], [], marker="s", ls="", color=color, ms=7))
        texts.append(f"{f}: {int(ok.sum()):,} of {len(keys):,} opposable")
    for xz, color in filled_cells:
        ax.scatter(xz[:, 0], xz[:, 1], s=30, marker="s", color=color)
    handles.append(Line2D([], [], marker="s", ls="", mfc="none", mec="0.3", ms=7))
    texts.append("hollow: none opposable")
    ax.legend(handles, texts, fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0), framealpha=0.9)
    ax.set(aspect="equal", xlabel="x [HL]", ylabel="z [HL]")
    ax.set_title(
        f"case {name}: thumb-finger overlap voxels, seen along y\n"
        f"filled: pads can oppose (within {math.degrees(theta):g} deg) in a voxel of the column",
        fontsize=10,
    )
