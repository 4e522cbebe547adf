"""Figures of a study (matplotlib, Agg backend, PNG) in ``OUTPUT/figures/``, linked from ``report.md``."""

from __future__ import annotations

import json
import os
import signal
import time
from collections.abc import Callable
from pathlib import Path

from ... import __version__
from ..._io import atomic_write_text, output_dir
from ..cache import content_key
from ..run import StudyResult
from .design_figures import (
    case_objectives,
    design_distributions,
    group_ratios,
    pareto_projections,
    resolution_plot,
    ternary_weight_map,
)
from .plotting import pyplot
from .summary import summary
from .tables import designs_csv, pairs_csv_bytes
from .workspace_figures import has_orientations, optimum_clouds, optimum_opposition

FigureJob = tuple[str, Callable[[StudyResult, Path], Path], str]

#: Every figure a study may draw: (title, function, file name); the last two only with their data.
FIGURES: tuple[FigureJob, ...] = (
    ("Per-design metrics", design_distributions, "designs.png"),
    ("Objective of every case", case_objectives, "objectives.png"),
    ("Phalanx ratios of each group", group_ratios, "ratios.png"),
    ("Workspace and overlap of the case-1 and case-2 optima", optimum_clouds, "clouds.png"),
    ("Pareto front", pareto_projections, "pareto.png"),
    ("Weight map", ternary_weight_map, "weight_map.png"),
    ("Orientation reachability and opposable overlap of the optima", optimum_opposition, "opposition.png"),
    ("Resolution study", resolution_plot, "resolution.png"),
)


#: CPU seconds each figure takes at the paper's defaults (measured), by which the figures are shared out; and
#: ``pairs.csv``, which this process makes meanwhile (for :func:`~hand_design.study.outputs.write_outputs`).
FIGURE_SECONDS = {
    "designs.png": 1.1, "objectives.png": 1.35, "ratios.png": 0.37, "clouds.png": 0.53, "pareto.png": 0.48,
    "weight_map.png": 0.38, "opposition.png": 1.13, "resolution.png": 0.4, "pairs.csv": 0.65,
}  # fmt: skip


def share_out(jobs: list[FigureJob], loads: list[float]) -> list[list[FigureJob]]:
    """``jobs`` in lists of about equal :data:`FIGURE_SECONDS` plus ``loads`` (longest first, each to the least loaded).

    ``loads``: the seconds each list's process has to do besides.
    """
    shares: list[list[FigureJob]] = [[] for _ in loads]
    loads = list(loads)
    for job in sorted(jobs, key=lambda j: -FIGURE_SECONDS.get(j[2], 0.5)):
        k = loads.index(min(loads))
        shares[k].append(job)
        loads[k] += FIGURE_SECONDS.get(job[2], 0.5)
    return shares


def _draw_all(
    result: StudyResult, d: Path, jobs: list[FigureJob], meanwhile: tuple[float, Callable[[], object]] | None = None
) -> None:
    """Draw every figure; on a POSIX machine with more than one core, about half of them in a forked child.

    Matplotlib is imported before the fork (once for both). ``meanwhile`` (its seconds, a call): work for this process
    while the child draws, the figures shared out around it. The child exits when done or when this process is gone;
    whatever it did not draw is drawn here.
    """
    output_dir(d.parent, d.name)
    fork = len(jobs) > 1 and (os.cpu_count() or 1) > 1 and hasattr(os, "fork")
    mine, theirs = share_out(jobs, [0.0 if meanwhile is None else meanwhile[0], 0.0]) if fork else (jobs, [])
    if theirs:
        pyplot()
    pid = _fork_drawer(result, d, theirs) if theirs else None
    try:
        if pid is not None and meanwhile is not None:
            meanwhile[1]()
        for job in jobs if pid is None else mine:
            job[1](result, d / job[2])
        status = 0 if pid is None else os.waitpid(pid, 0)[1]
    except BaseException:  # the child writes nothing more
        if pid is not None:
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
        raise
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
    """Write every figure into ``directory`` (unless ``manifest.json`` holds the same results' digest).

    Returns:
        ``{title: path relative to the parent of directory}``.

    """
    d = Path(directory)
    digest = content_key({"package": __version__, "summary": summary(result), "designs": designs_csv(result)})
    manifest = d / "manifest.json"
    try:
        old = json.loads(manifest.read_text())
        if old.get("digest") == digest and all((d.parent / p).is_file() for p in old["figures"].values()):
            return dict(old["figures"])
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        pass
    skip = {"opposition.png": not has_orientations(result), "resolution.png": result.resolution is None}
    jobs = [job for job in FIGURES if not skip.get(job[2])]
    _draw_all(result, d, jobs, (FIGURE_SECONDS["pairs.csv"], lambda: pairs_csv_bytes(result, keep=True)))
    figures = {title: f"{d.name}/{name}" for title, _, name in jobs}
    atomic_write_text(manifest, json.dumps({"digest": digest, "figures": figures}, indent=2) + "\n")
    return figures
