"""The study's CSV tables: designs, pairs, Pareto front, weight map, resolution.

Every number is written as Python's shortest round-trip repr (NaN as an empty
cell), so a rerun gives byte-identical tables.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterator, Set
from typing import IO

import numpy as np

from ...metrics import ChainMetrics
from ...params import FINGER_NAMES, to_degrees
from ..run import StudyResult
from ..tables import TERMS


def format_number(x: float) -> str:
    """A number as its shortest round-trip repr; NaN as the empty string."""
    return "" if (isinstance(x, float) and math.isnan(x)) else repr(float(x))


def format_lengths(lengths: tuple[float, ...]) -> str:
    """Lengths as ``0.17/0.17/0.17``."""
    return "/".join(f"{x:.2f}" for x in lengths)


def _csv(rows: list[list[object]]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows(rows)
    return buf.getvalue()


def designs_csv(result: StudyResult) -> str:
    """One row per chain design: every metric."""
    design = result.config.design_space()
    norm = result.config.normalisation_space()
    header = [
        "kind",
        "chain",
        "design",
        "length_1",
        "length_2",
        "length_3",
        "in_design_set",
        "in_normalisation_set",
        "configurations",
        "manipulability",
        "voxels",
        "volume",
        "sensitivity",
    ]
    rows: list[list[object]] = [list(header)]
    thumb_sets = (set(design.thumb), set(norm.thumb))
    finger_sets = (set(design.finger), set(norm.finger))
    for i, m in enumerate(result.thumb):
        rows.append(_design_row("thumb", "thumb", f"T{i:03d}", result.thumb_designs[i], thumb_sets, m))
    for j, fd in enumerate(result.fingers):
        d = result.finger_designs[j]
        for name in FINGER_NAMES:
            rows.append(_design_row("finger", name, f"F{j:03d}", d, finger_sets, fd[name]))
    return _csv(rows)


def _design_row(
    kind: str,
    chain: str,
    ident: str,
    lengths: tuple[float, ...],
    sets: tuple[Set[tuple[float, ...]], Set[tuple[float, ...]]],
    m: ChainMetrics,
) -> list[object]:
    return [
        kind,
        chain,
        ident,
        *(format_number(x) for x in lengths),
        int(lengths in sets[0]),
        int(lengths in sets[1]),
        m.n_configurations,
        format_number(m.manipulability),
        m.voxels.count,
        format_number(m.volume),
        format_number(m.sensitivity),
    ]


def pairs_rows(result: StudyResult) -> Iterator[list[object]]:
    """Rows of ``pairs.csv`` (header first), one thumb design at a time, for streaming.

    Every evaluated pair: overlaps, terms, feasibility and the objective of every case.
    """
    t = result.pairs
    cases = [c.name for c in result.config.cases]
    yield [
        "thumb_design",
        "finger_design",
        "thumb",
        "finger",
        "in_design_set",
        "in_normalisation_set",
        "feasible",
        *(f"overlap_{f}" for f in FINGER_NAMES),
        *TERMS,
        *(f"f_case_{c}" for c in cases),
    ]
    drows, dcols = set(result.design_rows), set(result.design_cols)
    nrows, ncols = set(result.norm_rows), set(result.norm_cols)
    columns = [t.overlaps[f] for f in FINGER_NAMES] + [t.term(n) for n in TERMS] + [result.objectives[c] for c in cases]
    fingers = [(f"F{j:03d}", format_lengths(fd), j in dcols, j in ncols) for j, fd in enumerate(t.finger)]
    for i, td in enumerate(t.thumb):
        tid, tl = f"T{i:03d}", format_lengths(td)
        values = [[format_number(x) for x in col[i].tolist()] for col in columns]
        feasible = t.feasible[i].tolist()
        for j, (fid, fl, in_d, in_n) in enumerate(fingers):
            yield [
                tid,
                fid,
                tl,
                fl,
                int(i in drows and in_d),
                int(i in nrows and in_n),
                int(feasible[j]),
                *(v[j] for v in values),
            ]


def write_pairs_csv(result: StudyResult, fh: IO[str]) -> None:
    """Stream ``pairs.csv`` to ``fh`` (millions of rows at fine length steps)."""
    csv.writer(fh, lineterminator="\n").writerows(pairs_rows(result))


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
        rows.append(
            [
                f"T{result.design_rows[i]:03d}",
                f"F{result.design_cols[j]:03d}",
                format_lengths(t.thumb[i]),
                format_lengths(t.finger[j]),
                *(format_number(t.term(n)[i, j]) for n in TERMS),
                " ".join(optimal.get((int(i), int(j)), [])),
            ]
        )
    return _csv(rows)


def weight_map_csv(result: StudyResult) -> str:
    """Each distinct winner over the weight simplex (step 0.01): its share and region of weights."""
    rows: list[list[object]] = [
        [
            "thumb",
            "finger",
            "triples",
            "share",
            "c1_min",
            "c1_max",
            "c2_min",
            "c2_max",
            "c3_min",
            "c3_max",
            "c1_mean",
            "c2_mean",
            "c3_mean",
            "cases",
        ]
    ]
    for r in result.weight_regions():
        rows.append(
            [
                format_lengths(r.thumb),
                format_lengths(r.finger),
                r.count,
                format_number(r.share),
                *(format_number(v) for pair in zip(r.weight_min, r.weight_max) for v in pair),
                *(format_number(v) for v in r.centroid),
                " ".join(r.cases),
            ]
        )
    return _csv(rows)


def resolution_csv(result: StudyResult) -> str:
    """The resolution table: one row per chain, voxel size and joint step, the chosen ones marked."""
    assert result.resolution is not None
    chosen = {(c.chain, c.voxel_size): c.joint_step for c in result.resolution.choices}
    rows: list[list[object]] = [["chain", "voxel_size", "joint_step_deg", "voxels", "volume", "chosen"]]
    for r in result.resolution.rows:
        rows.append(
            [
                r.chain,
                format_number(r.voxel_size),
                format_number(to_degrees(r.joint_step)),
                r.voxels,
                format_number(r.volume),
                int(chosen[(r.chain, r.voxel_size)] == r.joint_step),
            ]
        )
    return _csv(rows)


__all__ = [
    "designs_csv",
    "format_lengths",
    "format_number",
    "pairs_rows",
    "pareto_csv",
    "resolution_csv",
    "weight_map_csv",
    "write_pairs_csv",
]
