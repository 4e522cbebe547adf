"""The study's tables: designs, pairs, Pareto front, weight map, resolution.

CSV numbers are Python's shortest round-trip repr (NaN empty); the designs and pairs tables may be Parquet.
"""

from __future__ import annotations

import csv
import io
import math
import os
import weakref
from collections.abc import Iterator, Sequence
from typing import IO, Any

import numpy as np

from ... import __version__
from ...exceptions import InvalidParameterError, UnknownNameError
from ...metrics import ChainMetrics
from ...params import FINGER_NAMES, to_degrees
from ..pairs import TERMS
from ..run import StudyResult


def format_number(x: float) -> str:
    """A number as its shortest round-trip repr; NaN as the empty string."""
    return "" if (isinstance(x, float) and math.isnan(x)) else repr(float(x))


def format_lengths(lengths: tuple[float, ...]) -> str:
    """Lengths as ``0.17/0.17/0.17``."""
    return "/".join(f"{x:.2f}" for x in lengths)


def csv_text(rows: list[list[object]]) -> str:
    """CSV text of ``rows``, floats written by :func:`format_number`."""
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows(
        [format_number(x) if isinstance(x, float) else x for x in r] for r in rows
    )
    return buf.getvalue()


#: Columns of the designs table.
DESIGN_COLUMNS = (
    "kind", "chain", "design", "length_1", "length_2", "length_3", "in_design_set", "in_normalisation_set",
    "configurations", "manipulability", "voxels", "volume", "sensitivity", "reachability_index",
)  # fmt: skip


def design_columns(result: StudyResult) -> tuple[str, ...]:
    """Columns of the designs table: :data:`DESIGN_COLUMNS`, and ``collision_free_fraction`` when tested."""
    return DESIGN_COLUMNS + (("collision_free_fraction",) if result.config.metrics.collisions != "none" else ())


def designs_csv(result: StudyResult) -> str:
    """One row per chain design: every metric."""
    return csv_text([list(design_columns(result)), *designs_rows(result)])


def designs_rows(result: StudyResult) -> list[list[object]]:
    """Rows of the designs table (:func:`design_columns`): str names, int counts and flags, float metrics."""
    tested = result.config.metrics.collisions != "none"
    design = result.config.design_space()
    norm = result.config.normalisation_space()
    sets = {kind: (set(getattr(design, kind)), set(getattr(norm, kind))) for kind in ("thumb", "finger")}

    def row(kind: str, chain: str, ident: str, lengths: tuple[float, ...], m: ChainMetrics) -> list[object]:
        flags = [int(lengths in s) for s in sets[kind]]
        metrics = [m.n_configurations, float(m.manipulability), m.voxels.count, float(m.volume), float(m.sensitivity)]
        free = [float("nan") if m.collision_free_fraction is None else m.collision_free_fraction] if tested else []
        return [kind, chain, ident, *(float(x) for x in lengths), *flags, *metrics, m.reachability_index, *free]

    rows = [row("thumb", "thumb", f"T{i:03d}", result.thumb_designs[i], m) for i, m in enumerate(result.thumb)]
    for j, fd in enumerate(result.fingers):
        rows += [row("finger", name, f"F{j:03d}", result.finger_designs[j], fd[name]) for name in FINGER_NAMES]
    return rows


def write_designs_parquet(result: StudyResult, path: str | os.PathLike[str] | IO[bytes]) -> None:
    """Write the designs table to ``path`` (or a binary file) as Parquet (needs pyarrow): str, int and float columns."""
    pa, pq = _pyarrow()
    rows, names = designs_rows(result), design_columns(result)
    columns = [[r[k] for r in rows] for k in range(len(names))]
    pq.write_table(_arrow_table(pa, names, columns, 3), _sink(path))


def pairs_header(result: StudyResult) -> list[str]:
    """Column names of the pairs table."""
    return [
        *("thumb_design", "finger_design", "thumb", "finger", "in_design_set", "in_normalisation_set", "feasible"),
        *(f"overlap_{f}" for f in FINGER_NAMES),
        *TERMS,
        *(f"f_case_{c.name}" for c in result.config.cases),
        *(f"opposable_{f}" for f in FINGER_NAMES),
        "z2p",
    ]


def pairs_blocks(result: StudyResult) -> Iterator[list[Sequence[object]]]:
    """The pairs table one thumb design at a time, as columns in :func:`pairs_header` order (str, int, float)."""
    t = result.pairs
    drows, dcols = set(result.design_rows), set(result.design_cols)
    nrows, ncols = set(result.norm_rows), set(result.norm_cols)
    columns = _pair_columns(result)
    n = len(t.finger)
    finger_ids = [f"F{j:03d}" for j in range(n)]
    finger_lengths = [format_lengths(fd) for fd in t.finger]
    in_d = [int(j in dcols) for j in range(n)]
    in_n = [int(j in ncols) for j in range(n)]
    for i, td in enumerate(t.thumb):
        yield [
            [f"T{i:03d}"] * n,
            finger_ids,
            [format_lengths(td)] * n,
            finger_lengths,
            in_d if i in drows else [0] * n,
            in_n if i in nrows else [0] * n,
            t.feasible[i].astype(int).tolist(),
            *(col[i].tolist() for col in columns),
        ]


def _pair_columns(result: StudyResult) -> list[np.ndarray]:
    """The (thumb, finger) arrays of the pairs table after its flags, in :func:`pairs_header` order."""
    t = result.pairs
    columns = [*(t.overlaps[f] for f in FINGER_NAMES), *(t.term(n) for n in TERMS)]
    columns += [result.objectives[c.name] for c in result.config.cases]
    return [*columns, *(t.opposable[f] for f in FINGER_NAMES), t.z2p]


def pairs_digest(result: StudyResult) -> str:
    """sha256 of everything the pairs table is made of (what :func:`pairs_blocks` reads), and the package version."""
    import hashlib

    t = result.pairs
    h = hashlib.sha256()
    parts = (__version__, pairs_header(result), t.thumb, t.finger, result.design_rows, result.design_cols)
    for part in (*parts, result.norm_rows, result.norm_cols):
        h.update(repr(part).encode())
    for a in [t.feasible, *_pair_columns(result)]:
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


def write_pairs_csv(result: StudyResult, fh: IO[str]) -> None:
    """Stream ``pairs.csv`` to ``fh``; no field needs quoting, so rows are joined directly."""
    fh.write(",".join(pairs_header(result)) + "\n")
    for block in pairs_blocks(result):
        text = [c if isinstance(c[0], str) else ["" if x != x else repr(x) for x in c] for c in block if c]
        if text:
            fh.write("\n".join(map(",".join, zip(*text))) + "\n")


#: The last ``pairs.csv`` made by :func:`pairs_csv_bytes`: (a reference to its result, its bytes).
_PAIRS_CSV: list[Any] = [None, b""]


def pairs_csv_bytes(result: StudyResult, *, keep: bool = False) -> bytes:
    """``pairs.csv`` of ``result`` (UTF-8); ``keep``: hold it for the next call on the same result, while it lives.

    (The figures' writer makes it while a forked child draws, for :func:`~hand_design.study.outputs.write_outputs`.)
    """
    ref, data = _PAIRS_CSV
    if ref is None or ref() is not result:
        buf = io.StringIO(newline="\n")
        write_pairs_csv(result, buf)
        data = buf.getvalue().encode()
    _PAIRS_CSV[:] = [weakref.ref(result, _forget), data] if keep else [None, b""]
    return data


def _forget(ref: weakref.ref) -> None:
    if _PAIRS_CSV[0] is ref:  # its result is gone
        _PAIRS_CSV[:] = [None, b""]


def write_pairs_parquet(result: StudyResult, path: str | os.PathLike[str] | IO[bytes]) -> None:
    """Write the pairs table to ``path`` (or a binary file) as Parquet in row groups of about :data:`PARQUET_ROWS`."""
    pa, pq = _pyarrow()
    header = pairs_header(result)
    writer = None
    try:
        batch: list[list[Sequence[object]]] = []
        rows = 0
        for block in pairs_blocks(result):
            batch.append(block)
            rows += len(block[0])
            if rows >= PARQUET_ROWS:
                writer = _write_group(pa, pq, path, header, batch, writer)
                batch, rows = [], 0
        if batch or writer is None:
            writer = _write_group(pa, pq, path, header, batch, writer)
    finally:
        if writer is not None:
            writer.close()


#: Rows per Parquet row group of the pairs table.
PARQUET_ROWS = 1 << 17
#: Parquet types of the integer columns of the designs and pairs tables (the others after the ids are float64).
_INT_COLUMNS: dict[str, type[np.integer]] = {"in_design_set": np.int8, "in_normalisation_set": np.int8}
_INT_COLUMNS.update(feasible=np.int8, configurations=np.int64, voxels=np.int64)


def _sink(path: str | os.PathLike[str] | IO[bytes]) -> str | IO[bytes]:
    return os.fspath(path) if isinstance(path, (str, os.PathLike)) else path


def _arrow_table(pa: Any, names: Sequence[str], columns: Sequence[Sequence[object]], strings: int) -> Any:
    """A pyarrow table of ``columns``: the first ``strings`` as str, then :data:`_INT_COLUMNS`, the others float64."""
    arrays = [
        pa.array(list(v), type=pa.string()) if k < strings else pa.array(np.asarray(v, _INT_COLUMNS.get(n, np.float64)))
        for k, (n, v) in enumerate(zip(names, columns))
    ]
    return pa.Table.from_arrays(arrays, names=list(names))


def _write_group(
    pa: Any, pq: Any, path: str | os.PathLike[str] | IO[bytes], header: list[str], batch: list, writer: Any
) -> Any:
    columns = [[x for block in batch for x in block[k]] for k in range(len(header))]
    table = _arrow_table(pa, header, columns, 4)
    if writer is None:
        writer = pq.ParquetWriter(_sink(path), table.schema)
    writer.write_table(table)
    return writer


#: Formats of the designs and pairs tables.
TABLE_FORMATS = ("csv", "parquet")


def check_table_format(table_format: str) -> str:
    """Return ``table_format`` if it is one of :data:`TABLE_FORMATS` that can be written here (parquet: pyarrow)."""
    if table_format not in TABLE_FORMATS:
        raise UnknownNameError("table format", table_format, TABLE_FORMATS)
    if table_format == "parquet":
        _pyarrow()
    return table_format


def _pyarrow() -> tuple[Any, Any]:
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError as exc:
        raise InvalidParameterError(
            "table format 'parquet' needs pyarrow, which is not installed: "
            "pip install 'hand_design[parquet]', or use table format 'csv'",
            name="table_format",
            value="parquet",
            fix=("table_format",),
        ) from exc
    return pa, pq


def pareto_csv(result: StudyResult) -> str:
    """The Pareto-optimal design-set pairs (z1 up, z2 up, z3 down), with the cases they are optimal for."""
    t = result.design_pairs
    optimal: dict[tuple[int, int], list[str]] = {}
    for name, pair in result.optimum_pairs.items():
        optimal.setdefault(pair, []).append(name)
    rows: list[list[object]] = [
        ["thumb_design", "finger_design", "thumb", "finger", "z1", "z2w", "z2o", "z2", "z3", "optimum_of_cases"]
    ]
    for i, j in zip(*np.nonzero(result.pareto)):
        ids = (f"T{result.design_rows[i]:03d}", f"F{result.design_cols[j]:03d}")
        lengths = (format_lengths(t.thumb[i]), format_lengths(t.finger[j]))
        cases = " ".join(optimal.get((int(i), int(j)), []))
        rows.append([*ids, *lengths, *(float(t.term(n)[i, j]) for n in TERMS), cases])
    return csv_text(rows)


def weight_map_csv(result: StudyResult) -> str:
    """Each distinct winner over the weight simplex (step 0.01): its share and region of weights."""
    header = ["thumb", "finger", "triples", "share", *(f"c{i}_{e}" for i in (1, 2, 3) for e in ("min", "max"))]
    rows: list[list[object]] = [[*header, "c1_mean", "c2_mean", "c3_mean", "cases"]]
    for r in result.weight_regions():
        ranges = [float(v) for pair in zip(r.weight_min, r.weight_max) for v in pair]
        lengths = (format_lengths(r.thumb), format_lengths(r.finger))
        rows.append([*lengths, r.count, float(r.share), *ranges, *map(float, r.centroid), " ".join(r.cases)])
    return csv_text(rows)


def resolution_csv(result: StudyResult) -> str:
    """The resolution table: one row per chain, voxel size and joint step, the chosen ones marked."""
    assert result.resolution is not None
    chosen = {(c.chain, c.voxel_size): c.joint_step for c in result.resolution.choices}
    rows: list[list[object]] = [["chain", "voxel_size", "joint_step_deg", "voxels", "volume", "chosen"]]
    for r in result.resolution.rows:
        mark = int(chosen[(r.chain, r.voxel_size)] == r.joint_step)
        rows.append([r.chain, float(r.voxel_size), float(to_degrees(r.joint_step)), r.voxels, float(r.volume), mark])
    return csv_text(rows)
