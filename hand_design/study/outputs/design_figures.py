"""Figures of the design set: per-design metrics, objectives, ratios, Pareto front, weight map, resolution."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ...params import to_degrees
from ..run import StudyResult
from .plotting import CASE_MARKERS, pyplot, save_png
from .tables import format_lengths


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
        (("thumb", f.max(axis=1), set(result.design_rows)), ("index", f.max(axis=0), set(result.design_cols)))
    ):
        chains = result.thumb if chain == "thumb" else [fd[chain] for fd in result.fingers]
        table = {attr: np.array([getattr(m, attr) for m in chains]) for attr, _ in metrics}
        order = np.argsort(table["volume"], kind="stable")
        b = best[order]
        finite = np.isfinite(b)
        vmin, vmax = (float(b[finite].min()), float(b[finite].max())) if finite.any() else (0.0, 1.0)
        member = np.array([i in in_design for i in order])
        x = np.arange(len(order))
        norm, des, scale = finite & ~member, finite & member, {"cmap": "viridis", "vmin": vmin, "vmax": vmax}
        edge = {"edgecolors": "black", "linewidths": 0.6}
        for col, (attr, label) in enumerate(metrics):
            ax = axes[row, col]
            values = table[attr][order]
            ax.scatter(x[~finite], values[~finite], s=12, color="0.8", label="no feasible partner")
            sc = ax.scatter(x[norm], values[norm], s=14, c=b[norm], **scale, marker="o", label="normalisation set")
            ax.scatter(x[des], values[des], s=30, c=b[des], **scale, **edge, marker="D", label="design set")
            ax.set(xlabel=f"{chain} designs, sorted by workspace volume", ylabel=label, title=f"{chain}: {attr}")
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
        ax.set(xlabel="finger design (design-set order)", ylabel="thumb design (design-set order)")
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
                x, y = b.get_x() + b.get_width() / 2, b.get_y() + v / 2
                ax.text(x, y, f"{v:.0f}%\n({L:.2f})", ha="center", va="center", fontsize=8, color="white")
            bottom += ratios[:, j]
        ax.set(
            ylabel="share of chain length [%]", ylim=(0, 100), title=f"{kind} phalanx ratios of each group's optimum"
        )
        ax.legend(loc="upper right", fontsize=8, framealpha=0.9)
    return save_png(fig, path)


def pareto_projections(result: StudyResult, path: Path) -> Path:
    """Pairwise projections of the feasible design-set pairs, the Pareto front and the cases' optima."""
    plt = pyplot()
    t = result.design_pairs
    ok = t.feasible
    front = result.pareto
    fig, axes = plt.subplots(1, 3, figsize=(16, 5), constrained_layout=True)
    names = {"z1": "z1, manipulability [HL³/rad³]", "z2": "z2, workspace [HL³]", "z3": "z3, sensitivity [HL/rad]"}
    arrow = {"z1": " ↑", "z2": " ↑", "z3": " ↓"}
    ring = {"facecolors": "none", "edgecolors": "red", "linewidths": 1.5}
    for ax, (a, b) in zip(axes, (("z1", "z2"), ("z1", "z3"), ("z2", "z3"))):
        x, y = t.term(a), t.term(b)
        ax.scatter(x[ok & ~front], y[ok & ~front], s=8, color="0.7", label="feasible pair")
        ax.scatter(x[front], y[front], s=18, color="#1f77b4", label=f"Pareto front ({int(front.sum())})")
        for k, (name, o) in enumerate(result.optima.items()):
            i, j = o.thumb_index, o.finger_index
            marker = CASE_MARKERS[k % len(CASE_MARKERS)]
            ax.scatter([x[i, j]], [y[i, j]], s=90, marker=marker, **ring, label=f"case {name}")
        ax.set(xlabel=names[a] + arrow[a], ylabel=names[b] + arrow[b], title=f"{a} vs {b}")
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
        f"T {format_lengths(r.thumb)}, F {format_lengths(r.finger)}: "
        f"{100 * r.share:.1f}%" + (f" (cases {', '.join(r.cases)})" if r.cases else "")
        for r in regions[:12]
    ]
    legend = {"title": "winner (share of the simplex)", "title_fontsize": 9, "framealpha": 0.95}
    ax.legend(handles, texts, fontsize=8, loc="upper right", **legend)
    ax.set(aspect="equal", xlim=(-0.08, 1.08), ylim=(-0.12, 0.95))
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
            rows = sorted((r for r in res.rows if (r.chain, r.voxel_size) == (chain, size)), key=lambda r: r.joint_step)
            x = [to_degrees(r.joint_step) for r in rows]
            y = [r.volume for r in rows]
            color = cmap(k / max(1, len(sizes) - 1))
            ax.plot(x, y, marker="o", color=color, label=f"voxel {size:g}")
            ch = res.choice(chain, size)
            if ch.converged:
                volume = res.volume(chain, size, ch.joint_step)
                ax.plot([to_degrees(ch.joint_step)], [volume], "o", ms=14, mfc="none", mec="red", mew=2)
        ax.plot([], [], "o", ms=10, mfc="none", mec="red", mew=2, label="chosen step")
        ax.set(xlabel="joint step [deg]", ylabel="workspace volume [HL³]", title=f"{chain}: volume vs joint step")
        ax.invert_xaxis()
        ax.legend(fontsize=8)
    return save_png(fig, path)
