"""Everything a study writes: CSV tables, the JSON summary, the Markdown report, URDFs and figures.

One module per kind of output (:mod:`.tables`, :mod:`.summary`, :mod:`.report`,
:mod:`.figures`); :func:`write_outputs` writes them all. Every file is written
atomically (temporary file, then rename), so a rerun gives byte-identical files.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from ..._io import atomic_open, atomic_write_bytes, atomic_write_text
from ...urdf import cached_urdf
from ..cache import DesignCache
from ..run import StudyResult
from .figures import write_figures
from .report import report_md
from .summary import summary
from .tables import (
    check_table_format,
    designs_csv,
    pairs_digest,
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
    done: dict[tuple[tuple[float, ...], tuple[float, ...]], str] = {}  # cases often share their optimum
    for c in result.config.cases:
        opt = result.optima[c.name]
        key = (opt.thumb, opt.finger)
        if key not in done:
            done[key] = cached_urdf(result.config.hand.with_lengths(thumb=opt.thumb, finger=opt.finger), urdf_cache)
        out[c.name] = done[key]
    return out


#: Largest ``pairs.csv`` kept in the cache (bytes): at the paper's defaults it is 5 MiB.
TABLE_CACHE_LIMIT = 2**26


def _write_pairs_csv(result: StudyResult, path: Path, tables: Path | None) -> None:
    """Write ``pairs.csv``, or copy it from the cache when its contents have not changed.

    Formatting half a million floats is most of a warm run. A cached table is
    named by the digest of its contents' inputs and by the sha256 of its bytes,
    checked on reading; a damaged copy is discarded and the table written anew.
    """
    key = None if tables is None else pairs_digest(result)
    if tables is not None:
        for hit in tables.glob(f"pairs-{key}-*.csv"):
            try:
                data = hit.read_bytes()
            except OSError:
                continue
            if hashlib.sha256(data).hexdigest()[:16] == hit.stem.rsplit("-", 1)[1]:
                atomic_write_bytes(path, data)
                return
            hit.unlink(missing_ok=True)
    with atomic_open(path) as fh:
        write_pairs_csv(result, fh)
    if tables is not None and path.stat().st_size <= TABLE_CACHE_LIMIT:
        data = path.read_bytes()
        tables.mkdir(parents=True, exist_ok=True)
        name = f"pairs-{key}-{hashlib.sha256(data).hexdigest()[:16]}.csv"
        atomic_write_bytes(tables / name, data, durable=False)  # checked on reading


def write_outputs(
    result: StudyResult,
    output: str | Path,
    *,
    figures: dict[str, str] | None = None,
    cache: DesignCache | None = None,
    table_format: str = "csv",
) -> list[Path]:
    """Write every table, the summary, the optima's URDFs and the report under ``output``.

    Args:
        result: The study.
        output: The output directory (created if missing).
        figures: ``{title: path relative to output}`` of figures to link from the
            report, as returned by :func:`write_figures`.
        cache: The study's cache: the optima's URDFs are read from (or added to) its
            URDF cache, and ``pairs.csv`` from (or to) its tables, by a digest of
            the table's contents (tables up to :data:`TABLE_CACHE_LIMIT` bytes).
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
        _write_pairs_csv(result, out / "pairs.csv", None if cache is None else cache.tables_dir)
        written.append(out / "pairs.csv")
    put("summary.json", json.dumps(summary(result), indent=2) + "\n")
    put("pareto.csv", pareto_csv(result))
    put("weight_map.csv", weight_map_csv(result))
    if result.resolution is not None:
        put("resolution.csv", resolution_csv(result))
    for name, urdf in optimum_urdfs(result, None if cache is None else cache.urdf_dir).items():
        put(f"urdf/case_{name}.urdf", urdf)
    put("report.md", report_md(result, figures, table_format=table_format))
    return written


__all__ = ["optimum_urdfs", "write_figures", "write_outputs"]
