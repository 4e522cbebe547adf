"""Figures of a study (matplotlib, Agg backend, PNG).

Written by ``hand-design reproduce`` into ``OUTPUT/figures/`` and linked from
``report.md``. Each function returns the figure's path.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING

import numpy as np

from ... import __version__
from ..._io import atomic_open, atomic_write_text
from ...orientation import opposable, opposing_masks, reachability
from ...params import FINGER_NAMES, to_degrees
from ...voxels import VoxelSet
from ..cache import content_key
from ..run import StudyResult
from .summary import summary
from .tables import designs_csv

if TYPE_CHECKING:
    from matplotlib.figure import Figure

CHAIN_COLORS = {
    "thumb": "#e61a1a",
    "index": "#1a59f2",
    "middle": "#0dbf26",
    "ring": "#ff8c00",
    "little": "#a626d9",
}
CASE_MARKERS = "o^sDvP*Xh"


def pyplot() -> ModuleType:
    """Matplotlib's ``pyplot`` on the Agg backend (imported on first use)."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def save_png(fig: Figure, path: Path) -> Path:
    """Write ``fig`` to ``path`` as PNG atomically, close it, and return ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_open(path, "wb") as fh:
        fig.savefig(fh, format="png", dpi=110)
    pyplot().close(fig)
    return path


def _group_of(result: StudyResult) -> dict[str, int]:
    return {c: i + 1 for i, g in enumerate(result.groups) for c in g}


def design_distributions(result: StudyResult, path: Path) -> Path:
    """Per-design volume, manipulability and sensitivity, coloured by each design's best case objective."""
    plt = pyplot()
    first = result.config.cases[0].name
    f = np.where(np.isnan(result.objectives[first]), -np.inf, result.objectives[first])
    metrics = (
        ("volume", "workspace volume [HL³]"),
        ("manipulability", "global manipulability W [HL³/rad³]"),
        ("sensitivity", "distal sensitivity s [HL/rad]"),
    )
    fig, axes = plt.subplots(2, 3, figsize=(15, 8), constrained_layout=True)
    for row, (chain, best, in_design) in enumerate(
        (
            ("thumb", f.max(axis=1), set(result.design_rows)),
            ("index", f.max(axis=0), set(result.design_cols)),
        )
    ):
        table = result.chain_table(chain)
        order = np.argsort(table.volume, kind="stable")
        b = best[order]
        finite = np.isfinite(b)
        vmin, vmax = (float(b[finite].min()), float(b[finite].max())) if finite.any() else (0.0, 1.0)
        member = np.array([i in in_design for i in order])
        x = np.arange(len(order))
        for col, (attr, label) in enumerate(metrics):
            ax = axes[row, col]
            values = getattr(table, attr)[order]
            ax.scatter(x[~finite], values[~finite], s=12, color="0.8", label="no feasible partner")
            sc = ax.scatter(
                x[finite & ~member],
                values[finite & ~member],
                s=14,
                c=b[finite & ~member],
                cmap="viridis",
                vmin=vmin,
                vmax=vmax,
                marker="o",
                label="normalisation set",
            )
            ax.scatter(
                x[finite & member],
                values[finite & member],
                s=30,
                c=b[finite & member],
                cmap="viridis",
                vmin=vmin,
                vmax=vmax,
                marker="D",
                edgecolors="black",
                linewidths=0.6,
                label="design set",
            )
            ax.set_xlabel(f"{chain} designs, sorted by workspace volume")
            ax.set_ylabel(label)
            ax.set_title(f"{chain}: {attr}")
            if col == 0:
                ax.legend(loc="upper left", fontsize=8)
        fig.colorbar(sc, ax=axes[row, :].tolist(), label=f"best objective f (case {first}) over partners")
    fig.suptitle(f"Per-design metrics of the normalisation set, coloured by the case-{first} objective")
    return save_png(fig, path)


def case_objectives(result: StudyResult, path: Path) -> Path:
    """The objective over all feasible design-set pairs of every case, optimum marked, groups labelled."""
    plt = pyplot()
    cases = result.config.cases
    groups = _group_of(result)
    n = len(cases)
    cols = min(4, n)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.8 * rows), constrained_layout=True, squeeze=False)
    ix = np.ix_(np.asarray(result.design_rows), np.asarray(result.design_cols))
    for k, c in enumerate(cases):
        ax = axes[k // cols, k % cols]
        f = result.objectives[c.name][ix]
        im = ax.imshow(np.ma.masked_invalid(f), aspect="auto", cmap="viridis", interpolation="nearest")
        opt = result.optima[c.name]
        ax.plot(opt.finger_index, opt.thumb_index, marker="*", color="red", ms=16, mec="white", label="optimum")
        w = ", ".join(f"{x:g}" for x in c.weights)
        ax.set_title(f"case {c.name} ({w}), group {groups[c.name]}", fontsize=10)
        ax.set_xlabel("finger design (design-set order)")
        ax.set_ylabel("thumb design (design-set order)")
        fig.colorbar(im, ax=ax, label="objective f")
        if k == 0:
            ax.legend(loc="lower left", fontsize=8)
    for k in range(n, rows * cols):
        axes[k // cols, k % cols].axis("off")
    fig.suptitle("Objective over the design set (white: infeasible pairs)")
    return save_png(fig, path)


def group_ratios(result: StudyResult, path: Path) -> Path:
    """Phalanx length ratios of each group's optimum, as stacked bars."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), constrained_layout=True)
    labels = [f"group {i + 1}\n(cases {', '.join(g)})" for i, g in enumerate(result.groups)]
    parts = {"thumb": ("metacarpal", "proximal", "distal"), "finger": ("proximal", "middle", "distal")}
    colors = ("#4c72b0", "#dd8452", "#55a868")
    for ax, kind in zip(axes, ("thumb", "finger")):
        lengths = np.array([getattr(result.optima[g[0]], kind) for g in result.groups])
        ratios = 100 * lengths / lengths.sum(axis=1, keepdims=True)
        bottom = np.zeros(len(labels))
        for j, name in enumerate(parts[kind]):
            bars = ax.bar(labels, ratios[:, j], bottom=bottom, color=colors[j], label=name)
            for b, v, L in zip(bars, ratios[:, j], lengths[:, j]):
                ax.text(
                    b.get_x() + b.get_width() / 2,
                    b.get_y() + v / 2,
                    f"{v:.0f}%\n({L:.2f})",
                    ha="center",
                    va="center",
                    fontsize=8,
                    color="white",
                )
            bottom += ratios[:, j]
        ax.set_ylabel("share of chain length [%]")
        ax.set_ylim(0, 100)
        ax.set_title(f"{kind} phalanx ratios of each group's optimum")
        ax.legend(loc="upper right", fontsize=8, framealpha=0.9)
    return save_png(fig, path)


def optimum_clouds(result: StudyResult, path: Path, cases: tuple[str, ...] = ("1", "2")) -> Path:
    """Workspace voxel clouds and thumb-finger overlaps of two cases' optima, in 3D."""
    plt = pyplot()
    names = [c for c in cases if c in result.optima] or [result.config.cases[0].name]
    fig = plt.figure(figsize=(7 * len(names), 6.5), constrained_layout=True)
    for k, name in enumerate(names):
        ax = fig.add_subplot(1, len(names), k + 1, projection="3d")
        opt = result.optima[name]
        i = result.design_rows[opt.thumb_index]
        j = result.design_cols[opt.finger_index]
        thumb = result.thumb[i].voxels
        for chain, vox in (("thumb", thumb), *((f, result.fingers[j][f].voxels) for f in FINGER_NAMES)):
            c = vox.centers()
            ax.scatter(
                c[:, 0], c[:, 1], c[:, 2], s=5, alpha=0.45, color=CHAIN_COLORS[chain], label=chain, depthshade=False
            )
        shared = [thumb.intersection(result.fingers[j][f].voxels).centers() for f in FINGER_NAMES]
        allshared = np.concatenate(shared) if shared else np.zeros((0, 3))
        ax.scatter(
            allshared[:, 0],
            allshared[:, 1],
            allshared[:, 2],
            s=5,
            color="black",
            marker="s",
            alpha=0.9,
            depthshade=False,
            label=f"thumb-finger overlap ({len(allshared)} voxels)",
        )
        every = np.concatenate([thumb.centers(), *(result.fingers[j][f].voxels.centers() for f in FINGER_NAMES)])
        ax.set_box_aspect(tuple(np.ptp(every, axis=0) + 1e-9))
        ax.set_xlabel("x [HL]")
        ax.set_ylabel("y [HL]")
        ax.set_zlabel("z [HL]")
        ax.set_title(
            f"case {name}: thumb {'/'.join(f'{x:.2f}' for x in opt.thumb)}, "
            f"finger {'/'.join(f'{x:.2f}' for x in opt.finger)}",
            fontsize=10,
        )
        ax.view_init(elev=25, azim=-60)
        leg = ax.legend(loc="upper left", fontsize=8, markerscale=3)
        for h in leg.legend_handles:
            h.set_alpha(1.0)
    fig.suptitle("Workspace voxels (voxel centres) and thumb-finger overlap of the optima")
    return save_png(fig, path)


def _has_orientations(result: StudyResult, cases: tuple[str, ...] = ("1", "2")) -> bool:
    """Whether the voxel sets of the optima of ``cases`` (or of the first case) carry orientation masks."""
    for name in _figure_cases(result, cases):
        opt = result.optima[name]
        sets = [result.thumb[result.design_rows[opt.thumb_index]].voxels]
        sets += [m.voxels for m in result.fingers[result.design_cols[opt.finger_index]].values()]
        if any(v.orientations is None for v in sets):
            return False
    return True


def _figure_cases(result: StudyResult, cases: tuple[str, ...]) -> list[str]:
    return [c for c in cases if c in result.optima] or [result.config.cases[0].name]


def _max_projection(voxels: VoxelSet, index: np.ndarray, axis: int) -> tuple[np.ndarray, tuple[float, ...]]:
    """The max of ``index`` over ``axis`` on the voxels' grid (NaN where no voxel), and its imshow extent.

    The image's rows are the second remaining axis (drawn upwards), its columns the first.
    """
    ijk = voxels.indices
    a, b = [k for k in range(3) if k != axis]
    lo = ijk.min(axis=0)
    shape = ijk.max(axis=0) - lo + 1
    image = np.full((int(shape[b]), int(shape[a])), -np.inf)
    np.maximum.at(image, (ijk[:, b] - lo[b], ijk[:, a] - lo[a]), index)
    image[np.isneginf(image)] = np.nan
    s = voxels.voxel_size
    extent = (lo[a] * s, (lo[a] + shape[a]) * s, lo[b] * s, (lo[b] + shape[b]) * s)
    return image, tuple(float(x) for x in extent)


def optimum_opposition(result: StudyResult, path: Path, cases: tuple[str, ...] = ("1", "2")) -> Path:
    """Orientation reachability and opposable overlap of two cases' optima (one row per optimum).

    Columns: the thumb's and the index finger's reachability index (the fraction of
    orientation bins reached per voxel) as a max projection along z onto the x-y
    plane; and the thumb-finger overlap voxels seen along y (x-z plane), the cells
    where some overlap voxel is opposable (a thumb pad normal opposes a finger pad
    normal within the study's tolerance) filled, the others hollow.
    """
    plt = pyplot()
    from matplotlib.lines import Line2D

    names = _figure_cases(result, cases)
    theta = result.config.metrics.opposition
    rows = []
    for name in names:
        opt = result.optima[name]
        thumb = result.thumb[result.design_rows[opt.thumb_index]].voxels
        fingers = {f: m.voxels for f, m in result.fingers[result.design_cols[opt.finger_index]].items()}
        rows.append((name, opt, thumb, fingers))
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
        im = None
        finger = fingers.get("index") or next(iter(fingers.values()))
        fname = "index" if "index" in fingers else next(iter(fingers))
        for ax, chain, vox in ((axes[r, 0], "thumb", thumb), (axes[r, 1], fname, finger)):
            if vox.count == 0 or id(vox) not in index:
                ax.text(0.5, 0.5, "no voxels", ha="center", va="center", transform=ax.transAxes)
                continue
            image, extent = _max_projection(vox, index[id(vox)], axis=2)
            im = ax.imshow(
                np.ma.masked_invalid(image), origin="lower", extent=extent, cmap="viridis", vmin=lo, vmax=hi,
                interpolation="nearest",
            )  # fmt: skip
            ax.set_aspect("equal")
            ax.set_xlabel("x [HL]")
            ax.set_ylabel("y [HL]")
            ax.set_title(
                f"case {name}: {chain} reachability, max over z\n"
                f"(mean {index[id(vox)].mean():.3f} over {vox.count:,} voxels)",
                fontsize=10,
            )
        ax = axes[r, 2]
        if im is not None:
            fig.colorbar(im, ax=axes[r, :2].tolist(), shrink=0.9, label=f"reachability index (fraction of {bins} bins)")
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
        ax.set_aspect("equal")
        ax.set_xlabel("x [HL]")
        ax.set_ylabel("z [HL]")
        ax.set_title(
            f"case {name}: thumb-finger overlap voxels, seen along y\n"
            f"filled: pads can oppose (within {math.degrees(theta):g} deg) in a voxel of the column",
            fontsize=10,
        )
        axes[r, 0].annotate(
            f"thumb {'/'.join(f'{x:.2f}' for x in opt.thumb)}, finger {'/'.join(f'{x:.2f}' for x in opt.finger)}",
            (0, 1.22), xycoords="axes fraction", fontsize=11, weight="bold",
        )  # fmt: skip
    fig.suptitle("Orientation reachability (max projection along z) and opposable overlap of the optima")
    return save_png(fig, path)


def pareto_projections(result: StudyResult, path: Path) -> Path:
    """Pairwise projections of the feasible design-set pairs, the Pareto front and the cases' optima."""
    plt = pyplot()
    t = result.design_pairs
    ok = t.feasible
    front = result.pareto
    fig, axes = plt.subplots(1, 3, figsize=(16, 5), constrained_layout=True)
    names = {"z1": "z1, manipulability [HL³/rad³]", "z2": "z2, workspace [HL³]", "z3": "z3, sensitivity [HL/rad]"}
    for ax, (a, b) in zip(axes, (("z1", "z2"), ("z1", "z3"), ("z2", "z3"))):
        x, y = t.term(a), t.term(b)
        ax.scatter(x[ok & ~front], y[ok & ~front], s=8, color="0.7", label="feasible pair")
        ax.scatter(x[front], y[front], s=18, color="#1f77b4", label=f"Pareto front ({int(front.sum())})")
        for k, (name, o) in enumerate(result.optima.items()):
            ax.scatter(
                [x[o.thumb_index, o.finger_index]],
                [y[o.thumb_index, o.finger_index]],
                s=90,
                marker=CASE_MARKERS[k % len(CASE_MARKERS)],
                facecolors="none",
                edgecolors="red",
                linewidths=1.5,
                label=f"case {name}",
            )
        ax.set_xlabel(names[a] + (" ↑" if a != "z3" else " ↓"))
        ax.set_ylabel(names[b] + (" ↑" if b != "z3" else " ↓"))
        ax.set_title(f"{a} vs {b}")
    axes[0].legend(fontsize=8, loc="best", ncol=2)
    fig.suptitle(f"Pareto front of the design set: {int(front.sum())} of {front.size} pairs ({int(ok.sum())} feasible)")
    return save_png(fig, path)


def ternary_weight_map(result: StudyResult, path: Path) -> Path:
    """The weight simplex coloured by winning pair, with the seven cases marked."""
    plt = pyplot()
    from matplotlib.colors import ListedColormap

    wm = result.weight_map
    regions = result.weight_regions()
    code = {(r.thumb_index, r.finger_index): k for k, r in enumerate(regions)}
    labels = np.array([code[(int(i), int(j))] for i, j in zip(wm.winner_thumb, wm.winner_finger)])
    w = wm.weights
    # barycentric -> 2D: c1 at (0, 0), c2 at (1, 0), c3 at (0.5, sqrt(3)/2)
    xy = np.stack([w[:, 1] + 0.5 * w[:, 2], np.sqrt(3) / 2 * w[:, 2]], axis=1)
    base = plt.get_cmap("tab20").colors
    cmap = ListedColormap([base[k % len(base)] for k in range(len(regions))])
    fig, ax = plt.subplots(figsize=(10, 8.5), constrained_layout=True)
    ax.scatter(xy[:, 0], xy[:, 1], c=labels, cmap=cmap, vmin=-0.5, vmax=len(regions) - 0.5, s=9, marker="h")
    ax.plot([0, 1, 0.5, 0], [0, 0, np.sqrt(3) / 2, 0], color="black", lw=1)
    for name, c in (
        ("c1 = 1\n(manipulability)", (0, 0)),
        ("c2 = 1\n(workspace)", (1, 0)),
        ("c3 = 1\n(sensitivity)", (0.5, np.sqrt(3) / 2)),
    ):
        ax.annotate(name, c, textcoords="offset points", xytext=(0, -28 if c[1] == 0 else 10), ha="center")
    for case in result.config.cases:
        _, c2, c3 = np.array(case.weights) / sum(case.weights)
        p = (c2 + 0.5 * c3, np.sqrt(3) / 2 * c3)
        ax.plot(*p, marker="*", ms=15, color="black", mec="white")
        ax.annotate(f"case {case.name}", p, textcoords="offset points", xytext=(6, 6), fontsize=9, weight="bold")
    handles = [plt.Line2D([], [], marker="h", ls="", color=cmap(k), ms=9) for k in range(min(len(regions), 12))]
    texts = [
        f"T {'/'.join(f'{x:.2f}' for x in r.thumb)}, F {'/'.join(f'{x:.2f}' for x in r.finger)}: "
        f"{100 * r.share:.1f}%" + (f" (cases {', '.join(r.cases)})" if r.cases else "")
        for r in regions[:12]
    ]
    ax.legend(
        handles,
        texts,
        fontsize=8,
        loc="upper right",
        title="winner (share of the simplex)",
        title_fontsize=9,
        framealpha=0.95,
    )
    ax.set_aspect("equal")
    ax.set_xlim(-0.08, 1.08)
    ax.set_ylim(-0.12, 0.95)
    ax.axis("off")
    ax.set_title(
        f"Winning design over {len(w):,} weight triples (step 0.01); "
        f"{len(regions)} distinct winners. Case weights are normalised to sum 1."
    )
    return save_png(fig, path)


def resolution_plot(result: StudyResult, path: Path) -> Path:
    """Volume against joint step per voxel size, thumb and index, chosen steps circled."""
    plt = pyplot()
    res = result.resolution
    assert res is not None
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), constrained_layout=True)
    sizes = result.config.resolution.voxel_sizes
    cmap = plt.get_cmap("viridis")
    for ax, chain in zip(axes, ("thumb", "index")):
        for k, size in enumerate(sizes):
            rows = sorted(
                (r for r in res.rows if r.chain == chain and r.voxel_size == size), key=lambda r: r.joint_step
            )
            x = [to_degrees(r.joint_step) for r in rows]
            y = [r.volume for r in rows]
            color = cmap(k / max(1, len(sizes) - 1))
            ax.plot(x, y, marker="o", color=color, label=f"voxel {size:g}")
            ch = res.choice(chain, size)
            if ch.converged:
                ax.plot(
                    [to_degrees(ch.joint_step)],
                    [res.volume(chain, size, ch.joint_step)],
                    "o",
                    ms=14,
                    mfc="none",
                    mec="red",
                    mew=2,
                )
        ax.plot([], [], "o", ms=10, mfc="none", mec="red", mew=2, label="chosen step")
        ax.set_xlabel("joint step [deg]")
        ax.set_ylabel("workspace volume [HL³]")
        ax.set_title(f"{chain}: volume vs joint step")
        ax.invert_xaxis()
        ax.legend(fontsize=8)
    return save_png(fig, path)


def _digest(result: StudyResult) -> str:
    return content_key({"package": __version__, "summary": summary(result), "designs": designs_csv(result)})


FigureJob = tuple[str, Callable[[StudyResult, Path], Path], str]


def _draw_all(result: StudyResult, d: Path, jobs: list[FigureJob]) -> None:
    """Draw every figure; on a POSIX machine with more than one core, half of them in a forked child.

    Drawing is single-threaded matplotlib (3 s for the paper study), so a child
    draws every other figure while this process draws the rest. The child
    inherits the result (no pickling), writes its PNGs atomically, and exits as
    soon as it is done, or as soon as this process is gone; whatever it did not
    draw (it failed, or could not start) is drawn here.
    """
    d.mkdir(parents=True, exist_ok=True)
    theirs = jobs[1::2] if len(jobs) > 1 and (os.cpu_count() or 1) > 1 and hasattr(os, "fork") else []
    pid = _fork_drawer(result, d, theirs) if theirs else None
    for job in jobs if pid is None else jobs[0::2]:
        job[1](result, d / job[2])
    if pid is not None:
        _, status = os.waitpid(pid, 0)
        if status != 0:
            for job in theirs:
                job[1](result, d / job[2])


def _fork_drawer(result: StudyResult, d: Path, jobs: list[FigureJob]) -> int | None:
    """Fork a child that draws ``jobs`` and exits with 0 (1 on any error); its pid, or None when fork fails."""
    import threading

    parent = os.getpid()
    try:
        pid = os.fork()
    except OSError:
        return None
    if pid:
        return pid
    code = 1
    try:  # the child: no exception may leave this block (it would run the parent's code)

        def orphaned() -> None:
            while True:
                if os.getppid() != parent:
                    os._exit(1)
                time.sleep(0.1)

        threading.Thread(target=orphaned, daemon=True).start()
        for _, draw, name in jobs:
            draw(result, d / name)
        code = 0
    except BaseException:
        code = 1
    finally:
        os._exit(code)


def write_figures(result: StudyResult, directory: str | Path) -> dict[str, str]:
    """Write every figure into ``directory``; return ``{title: path relative to its parent}``.

    The figures are a function of the study's results: when ``directory`` holds
    figures of the same results (``manifest.json``, a sha256 of the summary and the
    per-design table), they are not drawn again.
    """
    d = Path(directory)
    digest = _digest(result)
    manifest = d / "manifest.json"
    try:
        old = json.loads(manifest.read_text())
        if old.get("digest") == digest and all((d.parent / p).is_file() for p in old["figures"].values()):
            return dict(old["figures"])
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        pass
    jobs: list[FigureJob] = [
        ("Per-design metrics", design_distributions, "designs.png"),
        ("Objective of every case", case_objectives, "objectives.png"),
        ("Phalanx ratios of each group", group_ratios, "ratios.png"),
        ("Workspace and overlap of the case-1 and case-2 optima", optimum_clouds, "clouds.png"),
        ("Pareto front", pareto_projections, "pareto.png"),
        ("Weight map", ternary_weight_map, "weight_map.png"),
    ]
    if _has_orientations(result):
        jobs.append(
            ("Orientation reachability and opposable overlap of the optima", optimum_opposition, "opposition.png")
        )
    if result.resolution is not None:
        jobs.append(("Resolution study", resolution_plot, "resolution.png"))
    _draw_all(result, d, jobs)
    figures = {title: f"{d.name}/{name}" for title, _, name in jobs}
    atomic_write_text(manifest, json.dumps({"digest": digest, "figures": figures}, indent=2) + "\n")
    return figures
