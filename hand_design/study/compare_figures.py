"""Figures of ``compare``: normalised metrics per hand as grouped bars, and each hand's workspace clouds."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

import numpy as np

from ..grid import JointGrid
from ..kinematics import ChainKinematics
from .outputs.plotting import pyplot, save_png

if TYPE_CHECKING:
    from ..hand_result import HandMetrics
    from ..model import HandModel


class _Named(Protocol):
    @property
    def name(self) -> str: ...


class ComparedHand(Protocol):
    """What the figures need of a compared hand (:class:`~hand_design.study.compare.HandResult`)."""

    @property
    def entry(self) -> _Named:
        """The hand's entry (its ``name``)."""

    @property
    def hand(self) -> HandModel:
        """The loaded hand."""

    @property
    def metrics(self) -> HandMetrics:
        """Its metrics."""


#: Normalised metrics drawn as bars: (key, label).
BARS = (
    ("volume", "volume / L^3"),
    ("manipulability", "W / L^r"),
    ("sensitivity", "s / L"),
    ("overlap", "overlap / L^3"),
)
#: Orientation metrics drawn as bars when some hand has them: (key, label).
ORIENTATION_BARS = (("reachability_index", "reachability index"), ("opposable", "opposable overlap / L^3"))


def _values(result: ComparedHand, key: str) -> list[float]:
    """The metric ``key`` of every chain of ``result`` that has it (normalised, or the reachability index)."""
    hm = result.metrics
    if key == "reachability_index":
        return list(hm.reachability.values())
    return [hm.normalised(t)[key] for t in hm.chains if key in hm.normalised(t)]


def metric_bars(results: Sequence[ComparedHand], path: Path) -> Path:
    """One panel per normalised metric: per hand, the mean over its chains, with each chain as a dot."""
    plt = pyplot()
    bars = list(BARS) + [(k, label) for k, label in ORIENTATION_BARS if any(_values(r, k) for r in results)]
    fig, axes = plt.subplots(1, len(bars), figsize=(4 * len(bars), 3.6))
    names = [r.entry.name for r in results]
    x = np.arange(len(results))
    for ax, (key, label) in zip(axes, bars):
        for i, r in enumerate(results):
            vals = _values(r, key)
            if vals:
                ax.bar(i, float(np.mean(vals)), color=f"C{i}", alpha=0.7)
                ax.plot([i] * len(vals), vals, "k.", ms=4)
        ax.set_xticks(x, names, rotation=30, ha="right")
        ax.set_title(label)
    fig.suptitle("Size-normalised potential dexterity (bar: mean over chains, dots: chains)")
    fig.tight_layout()
    return save_png(fig, path)


def hand_clouds(result: ComparedHand, path: Path, points: int = 4000, seed: int = 0) -> Path:
    """Three orthogonal projections of every chain's workspace (a uniform subsample), in the base frame."""
    plt = pyplot()
    rng = np.random.default_rng(seed)
    hm = result.metrics
    fig, axes = plt.subplots(1, 3, figsize=(12, 4))
    for k, (tip, c) in enumerate(hm.definitions.items()):
        grid = JointGrid.for_chain(c, hm.step, linear_step=hm.linear_step, fit_step=True)
        flat = rng.integers(0, grid.size, size=min(points, grid.size))
        pos, _ = ChainKinematics(result.hand.model, c, grid).forward(grid.unravel(flat))
        for ax, (i, j) in zip(axes, ((0, 1), (0, 2), (1, 2))):
            ax.scatter(pos[:, i], pos[:, j], s=1, color=f"C{k}", alpha=0.4, label=tip if i == 0 and j == 1 else None)
    for ax, (a, b) in zip(axes, (("x", "y"), ("x", "z"), ("y", "z"))):
        ax.set(xlabel=a, ylabel=b)
        ax.set_aspect("equal", adjustable="datalim")
    axes[0].legend(markerscale=8, fontsize=7, loc="best")
    fig.suptitle(
        f"{result.entry.name}: workspace of each tip (base frame {next(iter(hm.definitions.values())).base_frame})"
    )
    fig.tight_layout()
    return save_png(fig, path)


def write_compare_figures(results: Sequence[ComparedHand], directory: Path) -> list[str]:
    """Write the bars and one cloud figure per hand; return the file names."""
    names = [metric_bars(results, directory / "normalised_metrics.png").name]
    for r in results:
        names.append(hand_clouds(r, directory / f"clouds_{r.entry.name}.png").name)
    return names
