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
from .summary import summary
from .tables import designs_csv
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


def _draw_all(result: StudyResult, d: Path, jobs: list[FigureJob]) -> None:
    """Draw every figure; on a POSIX machine with more than one core, half of them in a forked child.

    The child exits when done or when this process is gone; whatever it did not draw is drawn here.
    """
    output_dir(d.parent, d.name)
    theirs = jobs[1::2] if len(jobs) > 1 and (os.cpu_count() or 1) > 1 and hasattr(os, "fork") else []
    pid = _fork_drawer(result, d, theirs) if theirs else None
    try:
        for job in jobs if pid is None else jobs[0::2]:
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
    _draw_all(result, d, jobs)
    figures = {title: f"{d.name}/{name}" for title, _, name in jobs}
    atomic_write_text(manifest, json.dumps({"digest": digest, "figures": figures}, indent=2) + "\n")
    return figures
