"""Everything a study writes, atomically: CSV tables, the JSON summary, the Markdown report, URDFs and figures.

An output folder holds one run's outputs (older ones removed, other files left alone); ``summary.json`` comes last.
"""

from __future__ import annotations

import fnmatch
import hashlib
import json
import os
import stat
from collections.abc import Collection
from pathlib import Path

from ..._io import (
    atomic_open,
    atomic_write_bytes,
    atomic_write_text,
    check_target,
    output_dir,
    output_lock,
    remove_temporary,
    staging,
)
from ...urdf import cached_urdf
from ..cache import DesignCache
from ..run import StudyResult
from .figures import FIGURES, write_figures
from .report import report_md
from .summary import summary
from .tables import (
    check_table_format,
    designs_csv,
    pairs_csv_bytes,
    pairs_digest,
    pareto_csv,
    resolution_csv,
    weight_map_csv,
    write_designs_parquet,
    write_pairs_parquet,
)

#: Files a study writes at the top of its output folder (each run writes some of them).
TOP_FILES = (
    "designs.csv", "pairs.csv", "designs.parquet", "pairs.parquet", "pareto.csv", "weight_map.csv", "resolution.csv",
    "report.md", "summary.json",
)  # fmt: skip

#: Files :func:`write_figures` writes into ``figures/``.
FIGURE_FILES = (*(name for *_, name in FIGURES), "manifest.json")

#: The optima's URDFs in ``urdf/``: ``case_<name>.urdf``.
URDF_PATTERN = "case_*.urdf"

#: Files other commands write into an output folder (``hand-design resolution -o``): never stale, but
#: their temporary files are swept.
OTHER_FILES = ("resolution.json",)


def output_files(output: str | Path) -> list[Path]:
    """The files in ``output`` with the names a study writes (:data:`TOP_FILES`, figures, URDFs), sorted.

    OutputError when one of them, or ``figures/`` or ``urdf/``, is a link or a special file (it is never removed).
    """
    out = Path(output)
    names = [out / n for n in TOP_FILES] + [out / "figures" / n for n in FIGURE_FILES]
    urdf = out / "urdf"
    output_dir(out, "figures", "urdf", create=False)  # real folders, if there
    if urdf.is_dir():
        names += [urdf / n for n in os.listdir(urdf) if fnmatch.fnmatchcase(n, URDF_PATTERN)]
    for p in names:
        check_target(p)
    return sorted(p for p in names if os.path.lexists(p))


def stale(output: str | Path, keep: Collection[str | Path]) -> list[Path]:
    """The study outputs in ``output`` (:func:`output_files`) not in ``keep``."""
    kept = {os.path.normpath(os.fspath(p)) for p in keep}
    return [p for p in output_files(output) if os.path.normpath(os.fspath(p)) not in kept]


def remove_stale(output: str | Path, keep: Collection[str | Path]) -> list[Path]:
    """Remove every study output in ``output`` (:func:`output_files`) not in ``keep``; return the files removed."""
    removed = stale(output, keep)
    for p in removed:
        os.unlink(p)
    return removed


def remove_leftovers(output: str | Path) -> list[Path]:
    """Remove (and return) the temporary files of study outputs a killed writer left in ``output``."""
    out = Path(output)
    return [
        *remove_temporary(out, (*TOP_FILES, *OTHER_FILES)),
        *remove_temporary(out / "figures", FIGURE_FILES),
        *remove_temporary(out / "urdf", (URDF_PATTERN,)),
    ]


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
    """Write ``pairs.csv``, or copy it from the cache (named by its inputs' digest and its bytes' sha256, checked)."""
    key = None if tables is None else pairs_digest(result)
    if tables is not None:
        for hit in tables.glob(f"pairs-{key}-*.csv"):
            try:
                if not stat.S_ISREG(os.lstat(hit).st_mode) or hit.stat().st_size > TABLE_CACHE_LIMIT:
                    raise OSError
                data = hit.read_bytes()
            except OSError:
                continue
            if hashlib.sha256(data).hexdigest()[:16] == hit.stem.rsplit("-", 1)[1]:
                atomic_write_bytes(path, data)
                return
            hit.unlink(missing_ok=True)
    data = pairs_csv_bytes(result)
    atomic_write_bytes(path, data)
    if tables is not None and len(data) <= TABLE_CACHE_LIMIT:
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
    """Write every table, the summary, the optima's URDFs and the report under ``output`` (locked); the paths.

    Every file (and the figures written in an enclosing :func:`~hand_design._io.staging`) appears at the end, at once;
    outputs of an earlier run that this one does not write are removed then, ``summary.json`` first and written last.

    ``figures`` (``{title: path relative to output}`` of :func:`write_figures`) are linked from the report, the other
    figures removed (all of them when None); ``cache`` serves the optima's URDFs and ``pairs.csv``. OutputError
    when the folder is locked by another process.
    """
    check_table_format(table_format)
    out = Path(output)
    urdfs = optimum_urdfs(result, None if cache is None else cache.urdf_dir)
    tables = ("designs.parquet", "pairs.parquet") if table_format == "parquet" else ("designs.csv", "pairs.csv")
    names = [*tables, "pareto.csv", "weight_map.csv", "report.md", "summary.json"]
    if result.resolution is not None:
        names.append("resolution.csv")
    names += [f"urdf/case_{name}.urdf" for name in urdfs]
    shown = [] if figures is None else [*figures.values(), "figures/manifest.json"]

    def put(name: str, text: str) -> None:
        atomic_write_text(out / name, text)

    with output_lock(output_dir(out)), staging((out, out / "figures", out / "urdf")) as st:
        output_dir(out, "figures", "urdf")
        remove_leftovers(out)
        if table_format == "parquet":
            for name, write in (("designs.parquet", write_designs_parquet), ("pairs.parquet", write_pairs_parquet)):
                with atomic_open(out / name, "wb") as fh:
                    write(result, fh)
        else:
            put("designs.csv", designs_csv(result))
            _write_pairs_csv(result, out / "pairs.csv", None if cache is None else cache.tables_dir)
        put("pareto.csv", pareto_csv(result))
        put("weight_map.csv", weight_map_csv(result))
        if result.resolution is not None:
            put("resolution.csv", resolution_csv(result))
        for name, urdf in urdfs.items():
            put(f"urdf/case_{name}.urdf", urdf)
        put("report.md", report_md(result, figures, table_format=table_format))
        put("summary.json", json.dumps(summary(result), indent=2) + "\n")
        written = st.commit(stale(out, [out / n for n in (*names, *shown)]))  # summary.json last: the set is complete
    return written


__all__ = [
    "FIGURE_FILES",
    "TOP_FILES",
    "URDF_PATTERN",
    "optimum_urdfs",
    "output_files",
    "remove_leftovers",
    "remove_stale",
    "stale",
    "write_figures",
    "write_outputs",
]
