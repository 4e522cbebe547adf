"""Everything a study writes: CSV tables, the JSON summary, the Markdown report, URDFs and figures.

One module per kind of output (:mod:`.tables`, :mod:`.summary`, :mod:`.report`,
:mod:`.figures`); :func:`write_outputs` writes them all. Every file is written
atomically (temporary file, then rename), so a rerun gives byte-identical files.
"""

from __future__ import annotations

import json
from pathlib import Path

from ..._io import atomic_open, atomic_write_text
from ...urdf import cached_urdf
from ..run import StudyResult
from .figures import write_figures
from .report import report_md
from .summary import summary
from .tables import (
    check_table_format,
    designs_csv,
    pareto_csv,
    resolution_csv,
    weight_map_csv,
    write_designs_parquet,
    write_pairs_csv,
    write_pairs_parquet,
)


def optimum_urdfs(result: StudyResult, urdf_cache: str | Path | None = None) -> dict[str, str]:
    """``{case: URDF text}`` of each case's optimum hand, generated or read from the URDF cache ``urdf_cache``."""
    out = {}
    for c in result.config.cases:
        opt = result.optima[c.name]
        out[c.name] = cached_urdf(result.config.hand.with_lengths(thumb=opt.thumb, finger=opt.finger), urdf_cache)
    return out


def write_outputs(
    result: StudyResult,
    output: str | Path,
    *,
    figures: dict[str, str] | None = None,
    urdf_cache: str | Path | None = None,
    table_format: str = "csv",
) -> list[Path]:
    """Write every table, the summary, the optima's URDFs and the report under ``output``.

    Args:
        result: The study.
        output: The output directory (created if missing).
        figures: ``{title: path relative to output}`` of figures to link from the
            report, as returned by :func:`write_figures`.
        urdf_cache: URDF cache directory for the optima (see :func:`~hand_design.urdf.cached_urdf`).
        table_format: ``"csv"`` or ``"parquet"`` (pyarrow) for the designs and pairs tables.

    Returns:
        The paths written.

    """
    check_table_format(table_format)
    out = Path(output)
    (out / "urdf").mkdir(parents=True, exist_ok=True)
    written = []

    def put(name: str, text: str) -> None:
        atomic_write_text(out / name, text)
        written.append(out / name)

    if table_format == "parquet":
        for name, write in (("designs.parquet", write_designs_parquet), ("pairs.parquet", write_pairs_parquet)):
            with atomic_open(out / name, "wb") as fh:
                write(result, fh)
            written.append(out / name)
    else:
        put("designs.csv", designs_csv(result))
        with atomic_open(out / "pairs.csv") as fh:
            write_pairs_csv(result, fh)
        written.append(out / "pairs.csv")
    put("summary.json", json.dumps(summary(result), indent=2) + "\n")
    put("pareto.csv", pareto_csv(result))
    put("weight_map.csv", weight_map_csv(result))
    if result.resolution is not None:
        put("resolution.csv", resolution_csv(result))
    for name, urdf in optimum_urdfs(result, urdf_cache).items():
        put(f"urdf/case_{name}.urdf", urdf)
    put("report.md", report_md(result, figures, table_format=table_format))
    return written


__all__ = ["optimum_urdfs", "write_figures", "write_outputs"]
