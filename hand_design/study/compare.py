"""``compare``: several hand models (the ``[[hand]]`` tables of :mod:`.hand_table`) in size-normalised metrics."""

from __future__ import annotations

import fnmatch
import math
import os
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from .._io import atomic_write_text, check_target, new_output, output_dir, output_lock, remove_temporary, staging
from ..exceptions import InvalidParameterError
from ..grid import JointGrid
from ..hand_metrics import evaluate_hand
from ..hand_result import HandMetrics
from ..kinematics import ChainKinematics
from ..model import HandModel
from ..orientation import DEFAULT_BINS, DEFAULT_OPPOSITION
from ..spec import HandSpec
from .hand_table import HandEntry, about_hand, load_comparison
from .outputs.plotting import pyplot, save_png
from .outputs.tables import csv_text


@dataclass(frozen=True)
class HandResult:
    """One compared hand: its entry, model and metrics, and the seconds it took."""

    entry: HandEntry
    hand: HandModel = field(repr=False)
    metrics: HandMetrics = field(repr=False)
    seconds: float


def evaluate_entry(
    entry: HandEntry,
    *,
    bins: int = DEFAULT_BINS,
    opposition: float = DEFAULT_OPPOSITION,
    loaded: tuple[HandModel, HandSpec] | None = None,
) -> HandResult:
    """Load and evaluate one hand of a ``hands.toml`` (``bins`` orientation bins, tolerance ``opposition`` [rad]).

    ``loaded``: its model and spec, already checked (:func:`check_entry`).

    Raises:
        HandDesignError: The hand cannot be loaded or evaluated; the message names the hand.

    """
    t0 = time.perf_counter()
    hand, spec = check_entry(entry, bins, opposition) if loaded is None else loaded
    sampling = entry.sampling(bins=bins, opposition=opposition)
    with about_hand(entry):
        metrics = evaluate_hand(hand, spec, sampling)
    return HandResult(entry, hand, metrics, time.perf_counter() - t0)


def check_entry(entry: HandEntry, bins: int, opposition: float) -> tuple[HandModel, HandSpec]:
    """The hand's model and spec, its chains built and its sampling checked (errors name the hand)."""
    hand = entry.load()
    spec = entry.spec(hand)
    entry.sampling(bins=bins, opposition=opposition)
    with about_hand(entry):
        spec.build(hand)
    return hand, spec


HANDS_COLUMNS = (
    "hand", "tip", "is_thumb", "joints", "rank", "measure", "configurations", "step_deg", "voxel_size",
    "length", "voxels", "volume", "volume_norm", "manipulability", "manipulability_norm", "sensitivity",
    "sensitivity_norm", "overlap", "overlap_norm", "reachability_index", "opposable", "opposable_norm",
    "opposable_fraction", "collisions", "collision_free_fraction",
)  # fmt: skip


def _fraction(hm: HandMetrics, tip: str) -> float:
    """The opposable share of ``tip``'s overlap with the thumb (NaN for an empty overlap)."""
    ovr = hm.overlaps.get(tip, 0.0)
    return hm.opposable[tip] / ovr if ovr > 0 else math.nan


def hands_csv(results: list[HandResult]) -> str:
    """``hands.csv``: one row per hand and chain (an empty cell where a chain has no such value)."""
    rows: list[list[object]] = [list(HANDS_COLUMNS)]
    for r in results:
        hm = r.metrics
        for tip, m in hm.chains.items():
            n = hm.normalised(tip)
            head = [r.entry.name, tip, int(tip == hm.thumb), " ".join(hm.definitions[tip].joint_names), m.rank]
            head += [m.measure, m.n_configurations, r.entry.step_deg, hm.voxel_size, hm.length, m.voxels.count]
            raw = [m.volume, n["volume"], m.manipulability, n["manipulability"], m.sensitivity, n["sensitivity"]]
            fraction = _fraction(hm, tip) if tip in hm.opposable and hm.overlaps.get(tip, 0.0) > 0 else ""
            given = ((hm.overlaps, tip), (n, "overlap"), (hm.reachability, tip), (hm.opposable, tip), (n, "opposable"))
            free = "" if m.collision_free_fraction is None else m.collision_free_fraction
            rows.append([*head, *raw, *(d.get(k, "") for d, k in given), fraction, hm.collisions, free])
    return csv_text(rows)


def relative(results: Sequence[HandResult], reference: str) -> dict[str, dict[str, float]]:
    """``{hand: {metric: its mean over chains / the reference hand's}}`` of the bars' normalised metrics."""
    means = {r.entry.name: {k: _values(r, k) for k, _ in (*BARS, *ORIENTATION_BARS)} for r in results}
    ref = {k: float(np.mean(v)) if v else math.nan for k, v in means[reference].items()}
    return {
        hand: {k: float(np.mean(v)) / ref[k] if v and ref[k] > 0 else math.nan for k, v in values.items()}
        for hand, values in means.items()
    }


def _relative_md(results: Sequence[HandResult], reference: str) -> list[str]:
    labels = [label for _, label in (*BARS, *ORIENTATION_BARS)]
    lines = [f"## Relative to the reference hand ({reference})", ""]
    lines += ["Each hand's mean over its chains of a size-normalised metric, divided by the reference hand's.", ""]
    lines += ["| hand | " + " | ".join(labels) + " |", "|---|" + "---|" * len(labels)]
    for hand, ratios in relative(results, reference).items():
        lines.append(f"| {hand} | " + " | ".join("-" if math.isnan(x) else f"{x:.4g}" for x in ratios.values()) + " |")
    return [*lines, ""]


def report_md(results: list[HandResult], figures: list[str], reference: str | None = None) -> str:
    """``report.md``: per hand its settings, warnings and metrics; with a ``reference`` hand, the ratios to it."""
    lines = ["# Hand comparison", ""]
    lines += [
        "Metrics per chain, raw (model units) and normalised by each hand's characteristic length L:",
        "volume / L^3, W / L^r (r the chain's rank), s / L, overlap with the thumb / L^3.",
        "Tips with a pad normal: R, the orientation reachability index (mean over the tip's voxels of the",
        "fraction of the orientation bins reached there), and, when the thumb has one too, the opposable",
        "overlap (the overlap's voxels where a thumb pad and the tip's pad can face each other) / L^3 and as a",
        "share of the overlap.",
        "",
    ]
    for r in results:
        hm = r.metrics
        lines += [
            f"## {r.entry.name}",
            "",
            f"- model: `{r.entry.model.name}`; base: `{r.entry.base or 'model root'}`; "
            f"thumb: `{hm.thumb or '-'}`; held: {', '.join(f'{j} = {v:g}' for j, v in r.entry.hold.items()) or 'none'}",
            f"- joint step {r.entry.step_deg:g} deg; voxel {hm.voxel_size:.4g} ({hm.voxel_source}); "
            f"L = {hm.length:.4g} ({hm.length_source}); {r.seconds:.1f} s"
            + ("" if hm.collisions == "none" else f"; collisions {hm.collisions} (free configurations only)"),
        ]
        if hm.reachability:
            normals = ", ".join(
                f"{t} ({', '.join(f'{x:.3g}' for x in c.pad_normal_tip)})"
                for t, c in hm.definitions.items()
                if c.pad_normal_tip is not None
            )
            lines.append(
                f"- {hm.bins} orientation bins, opposition {math.degrees(hm.opposition):g} deg; pad normals: {normals}"
            )
        lines += [f"- warning: {w}" for w in hm.warnings]
        lines += [
            "",
            "| tip | joints | rank | configurations | W | W/L^r | volume | volume/L^3 | s | s/L | overlap/L^3 | R "
            "| opposable/L^3 | opposable/overlap |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for tip, m in hm.chains.items():
            n = hm.normalised(tip)
            ovr = f"{n['overlap']:.4g}" if "overlap" in n else "-"
            reach = f"{hm.reachability[tip]:.4g}" if tip in hm.reachability else "-"
            opp = "- | -"
            if tip in hm.opposable:
                share = f"{_fraction(hm, tip):.3g}" if hm.overlaps.get(tip, 0.0) > 0 else "-"
                opp = f"{n['opposable']:.4g} | {share}"
            raw = (m.manipulability, n["manipulability"], m.volume, n["volume"], m.sensitivity, n["sensitivity"])
            cells = [tip, hm.definitions[tip].dof, m.rank, m.n_configurations, *(f"{x:.4g}" for x in raw), ovr, reach]
            lines.append(f"| {' | '.join(map(str, cells))} | {opp} |")
        lines.append("")
    if reference is not None:
        lines += _relative_md(results, reference)
    if figures:
        lines += ["## Figures", ""] + [f"![{f}](figures/{f})" for f in figures] + [""]
    return "\n".join(lines)


def with_pad_normals(entries: list[HandEntry], pad_normals: Mapping[str, tuple[float, ...] | str]) -> list[HandEntry]:
    """``entries`` with ``pad_normals`` set (replacing the file's) in every hand that has the frame as a tip.

    Raises:
        InvalidParameterError: A frame is a tip (or thumb) of no hand.

    """
    for frame in pad_normals:
        if not any(frame in (*e.tips, e.thumb) for e in entries):
            names = sorted({t for e in entries for t in (*e.tips, *([e.thumb] if e.thumb else []))})
            raise InvalidParameterError(
                f"pad normal given for frame {frame!r}, which is a tip of no hand {names}",
                name="pad_normal",
                value=frame,
                fix=("pad_normal",),
            )
    out = []
    for e in entries:
        given = {f: v for f, v in pad_normals.items() if f in (*e.tips, e.thumb)}
        out.append(replace(e, pad_normals={**e.pad_normals, **given}) if given else e)
    return out


def compare_hands(
    path: str | Path,
    output: str | Path,
    *,
    progress: Callable[[str], None] | None = None,
    pad_normals: Mapping[str, tuple[float, ...] | str] | None = None,
    bins: int = DEFAULT_BINS,
    opposition: float = DEFAULT_OPPOSITION,
) -> list[HandResult]:
    """Evaluate every hand of ``path`` (all before anything is written); write ``hands.csv``, ``report.md``, figures.

    ``pad_normals`` (``{frame: normal}``) replace the file's in every hand with that tip (:func:`with_pad_normals`).
    """
    entries, reference = load_comparison(path)
    entries = with_pad_normals(entries, pad_normals or {})
    loaded = [check_entry(e, bins, opposition) for e in entries]  # every hand checked before anything is made
    out = Path(output)
    with new_output(out):  # a refused run leaves no folder it made
        with output_lock(output_dir(out, "figures", create=False)):
            remove_temporary(out, ("hands.csv", "report.md"))
            remove_temporary(out / "figures", COMPARE_FIGURES)
            results = []
            for i, (entry, hl) in enumerate(zip(entries, loaded), 1):
                results.append(evaluate_entry(entry, bins=bins, opposition=opposition, loaded=hl))
                if progress is not None:
                    took = results[-1].seconds
                    progress(f"[{i}/{len(entries)}] {entry.name}: {len(entry.tips)} tips in {took:.1f} s")
            with staging((out, out / "figures")) as st:  # every file appears at once; old figures removed then
                output_dir(out, "figures")
                figures = write_compare_figures(results, out / "figures", reference)
                atomic_write_text(out / "hands.csv", hands_csv(results))
                atomic_write_text(out / "report.md", report_md(results, figures, reference))
                st.commit(_stale_figures(out / "figures", figures), last="report.md")
    return results


#: The figures ``compare`` writes into ``figures/`` (``fnmatch`` patterns).
COMPARE_FIGURES = ("normalised_metrics.png", "clouds_*.png")


def _stale_figures(directory: Path, keep: Sequence[str]) -> list[Path]:
    """The compare figures in ``directory`` not in ``keep`` (OutputError when one is a link or special file)."""
    stale = [directory / n for n in sorted(os.listdir(directory)) if n not in keep]
    stale = [p for p in stale if any(fnmatch.fnmatchcase(p.name, pat) for pat in COMPARE_FIGURES)]
    for p in stale:
        check_target(p)
    return stale


#: Normalised metrics drawn as bars: (key, label).
BARS = (
    ("volume", "volume / L^3"),
    ("manipulability", "W / L^r"),
    ("sensitivity", "s / L"),
    ("overlap", "overlap / L^3"),
)
#: Orientation metrics drawn as bars when some hand has them: (key, label).
ORIENTATION_BARS = (("reachability_index", "reachability index"), ("opposable", "opposable overlap / L^3"))


def _values(result: HandResult, key: str) -> list[float]:
    """The metric ``key`` of every chain of ``result`` that has it (normalised, or the reachability index)."""
    hm = result.metrics
    if key == "reachability_index":
        return list(hm.reachability.values())
    return [hm.normalised(t)[key] for t in hm.chains if key in hm.normalised(t)]


def metric_bars(results: Sequence[HandResult], path: Path, reference: str | None = None) -> Path:
    """One panel per normalised metric: per hand its chains' mean (bar) and values (dots); the reference's dashed."""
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
        ref = [r for r in results if r.entry.name == reference and _values(r, key)]
        if ref:
            ax.axhline(float(np.mean(_values(ref[0], key))), color="k", ls="--", lw=1, label=f"{reference} (reference)")
            ax.legend(fontsize=7, loc="best")
        ax.set_xticks(x, names, rotation=30, ha="right")
        ax.set_title(label)
    fig.suptitle("Size-normalised potential dexterity (bar: mean over chains, dots: chains)")
    fig.tight_layout()
    return save_png(fig, path)


def hand_clouds(result: HandResult, path: Path, points: int = 4000, seed: int = 0) -> Path:
    """Three orthogonal projections of every chain's workspace (a uniform subsample), in the base frame."""
    plt = pyplot()
    rng = np.random.default_rng(seed)
    hm = result.metrics
    fig, axes = plt.subplots(1, 3, figsize=(12, 4))
    for k, (tip, c) in enumerate(hm.definitions.items()):
        grid = JointGrid.for_chain(c, hm.step, linear_step=hm.linear_step, fit_step=True)
        keep = c.keep(grid.values)
        pool = np.arange(grid.size) if keep is None else np.flatnonzero(keep)
        flat = pool[rng.integers(0, len(pool), size=min(points, len(pool)))]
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


def write_compare_figures(results: Sequence[HandResult], directory: Path, reference: str | None = None) -> list[str]:
    """Write the bars and one cloud figure per hand; return the file names."""
    names = [metric_bars(results, directory / "normalised_metrics.png", reference).name]
    for r in results:
        names.append(hand_clouds(r, directory / f"clouds_{r.entry.name}.png").name)
    return names
