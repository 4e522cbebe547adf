"""Study outputs: designs.csv, pairs.csv, summary.json, urdf/case_<N>.urdf, report.md, resolution tables.

Every file is written atomically (temporary file, then rename), and every
number is written as Python's shortest round-trip repr, so a rerun gives
byte-identical tables.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from .. import __version__
from .._io import atomic_write_text
from ..params import FINGER_NAMES, to_degrees
from ..urdf import generate_urdf
from .run import StudyResult
from .tables import TERMS


def _num(x: float) -> str:
    return "" if (isinstance(x, float) and math.isnan(x)) else repr(float(x))


def _lengths(d: tuple[float, ...]) -> str:
    return "/".join(f"{x:.2f}" for x in d)


def _case_id(name: str) -> int | str:
    return int(name) if name.isdigit() else name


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
    sets = {"thumb": (set(design.thumb), set(norm.thumb)), "finger": (set(design.finger), set(norm.finger))}
    for i, m in enumerate(result.thumb):
        d = result.thumb_designs[i]
        rows.append(_design_row("thumb", "thumb", f"T{i:03d}", d, sets["thumb"], m))
    for j, fd in enumerate(result.fingers):
        d = result.finger_designs[j]
        for name in FINGER_NAMES:
            rows.append(_design_row("finger", name, f"F{j:03d}", d, sets["finger"], fd[name]))
    return _csv(rows)


def _design_row(kind, chain, ident, d, sets, m) -> list[object]:  # type: ignore[no-untyped-def]
    return [
        kind,
        chain,
        ident,
        *(_num(x) for x in d),
        int(d in sets[0]),
        int(d in sets[1]),
        m.n_configurations,
        _num(m.manipulability),
        m.voxels.count,
        _num(m.volume),
        _num(m.sensitivity),
    ]


def pairs_rows(result: StudyResult) -> Iterator[list[object]]:
    """Rows of pairs.csv (header first), one thumb design at a time, for streaming."""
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
    fingers = [(f"F{j:03d}", _lengths(fd), j in dcols, j in ncols) for j, fd in enumerate(t.finger)]
    for i, td in enumerate(t.thumb):
        tid, tl = f"T{i:03d}", _lengths(td)
        values = [[_num(x) for x in col[i].tolist()] for col in columns]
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


def pairs_csv(result: StudyResult) -> str:
    """Every evaluated pair: terms, feasibility, the objective of every case."""
    return _csv(list(pairs_rows(result)))


def summary(result: StudyResult) -> dict:
    """The summary document (see README)."""
    cfg = result.config
    design, norm = cfg.design_space(), cfg.normalisation_space()
    dt = result.design_pairs
    n = result.normalisation
    out: dict = {
        "package": {"name": "hand_design", "version": __version__},
        "design_counts": {
            "design": design.counts,
            "normalisation": norm.counts,
            "feasible_pairs": {"design": int(dt.feasible.sum()), "normalisation": n.feasible_pairs},
        },
        "normalisation": {"z_m": n.z_m, "z_w": n.z_w, "z_s": n.z_s, "max_z2w": n.max_z2w, "max_z2o": n.max_z2o},
        "cases": {},
        "groups": [[_case_id(c) for c in g] for g in result.groups],
        "settings": {
            **cfg.to_dict()["sampling"],
            "length_step": cfg.length_step,
            "minimum": cfg.minimum,
            "tie_tolerance": cfg.tie_tolerance,
            "package_version": __version__,
        },
    }
    first = cfg.cases[0].name
    for c in cfg.cases:
        opt = result.optima[c.name]
        out["cases"][c.name] = {
            "weights": list(c.weights),
            "thumb": list(opt.thumb),
            "finger": list(opt.finger),
            "objective": opt.objective,
            "terms": dict(opt.terms),
            f"vs_case_{first}_percent": dict(result.vs_case1[c.name]),
            "ties": opt.ties,
            "urdf": f"urdf/case_{c.name}.urdf",
        }
    if result.pareto is not None:
        out["pareto"] = {
            "pairs": int(result.pareto.sum()),
            "of": int(dt.feasible.size),
            "feasible": int(dt.feasible.sum()),
            "objectives": "z1 maximised, z2 maximised, z3 minimised",
            "case_optima_on_front": sorted(
                {name for name, o in result.optima.items() if result.pareto[o.thumb_index, o.finger_index]},
                key=lambda c: (not c.isdigit(), int(c) if c.isdigit() else 0, c),
            ),
        }
    if result.weight_map is not None:
        from .pareto import heavy_weight_counterexamples

        regions = _regions(result)
        out["weight_map"] = {
            "step": 0.01,
            "triples": len(result.weight_map.weights),
            "winners": [
                {
                    "thumb": list(r.thumb),
                    "finger": list(r.finger),
                    "triples": r.count,
                    "share": r.share,
                    "weight_min": list(r.weight_min),
                    "weight_max": list(r.weight_max),
                    "centroid": list(r.centroid),
                    "cases": [_case_id(c) for c in r.cases],
                }
                for r in regions
            ],
            "heavy_weight_misses": heavy_weight_counterexamples(result.weight_map, dt),
        }
    if result.resolution is not None:
        out["resolution"] = result.resolution.as_dict(cfg.resolution.tolerance)
    return out


def pareto_csv(result: StudyResult) -> str:
    """The Pareto-optimal design-set pairs (z1 up, z2 up, z3 down), with the cases they are optimal for."""
    assert result.pareto is not None
    t = result.design_pairs
    optimal: dict[tuple[int, int], list[str]] = {(o.thumb_index, o.finger_index): [] for o in result.optima.values()}
    for name, o in result.optima.items():
        optimal[(o.thumb_index, o.finger_index)].append(name)
    rows: list[list[object]] = [
        ["thumb_design", "finger_design", "thumb", "finger", "z1", "z2w", "z2o", "z2", "z3", "optimum_of_cases"]
    ]
    for i, j in zip(*np.nonzero(result.pareto)):
        rows.append(
            [
                f"T{result.design_rows[i]:03d}",
                f"F{result.design_cols[j]:03d}",
                _lengths(t.thumb[i]),
                _lengths(t.finger[j]),
                *(_num(t.term(n)[i, j]) for n in TERMS),
                " ".join(optimal.get((int(i), int(j)), [])),
            ]
        )
    return _csv(rows)


def _regions(result: StudyResult):  # type: ignore[no-untyped-def]
    assert result.weight_map is not None
    cases = {c: (o.thumb_index, o.finger_index) for c, o in result.optima.items()}
    return result.weight_map.regions(cases)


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
    for r in _regions(result):
        rows.append(
            [
                _lengths(r.thumb),
                _lengths(r.finger),
                r.count,
                _num(r.share),
                *(_num(v) for pair in zip(r.weight_min, r.weight_max) for v in pair),
                *(_num(v) for v in r.centroid),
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
                _num(r.voxel_size),
                _num(to_degrees(r.joint_step)),
                r.voxels,
                _num(r.volume),
                int(chosen[(r.chain, r.voxel_size)] == r.joint_step),
            ]
        )
    return _csv(rows)


def _ratios(d: tuple[float, ...]) -> str:
    total = sum(d)
    return ":".join(f"{100 * x / total:.0f}" for x in d)


def report_md(result: StudyResult, figures: dict[str, str] | None = None) -> str:
    """A human-readable report of the study."""
    cfg = result.config
    s = summary(result)
    lines = ["# hand_design study report", ""]
    st = s["settings"]
    lines += [
        f"hand_design {__version__}. Joint steps: thumb {st['thumb_step_deg']:g}°, fingers "
        f"{st['finger_step_deg']:g}°; voxel size {st['voxel_size']:g} (fraction of hand length), "
        f"eps {st['voxel_eps']:g}; engine {st['engine']}.",
        "",
        "## Design sets",
        "",
        "| set | thumb designs | finger designs | pairs | feasible pairs |",
        "|---|---:|---:|---:|---:|",
    ]
    dc = s["design_counts"]
    for label in ("design", "normalisation"):
        c = dc[label]
        lines.append(f"| {label} | {c['thumb']} | {c['finger']} | {c['pairs']} | {dc['feasible_pairs'][label]} |")
    n = s["normalisation"]
    lines += [
        "",
        "## Normalisation values",
        "",
        "Over the feasible pairs of the normalisation set (all four overlaps non-zero):",
        "",
        "| value | definition | |",
        "|---|---|---:|",
        f"| z_m | max z1 | {n['z_m']:.6g} |",
        f"| z_w | max z2w + max z2o | {n['z_w']:.6g} |",
        f"| | max z2w | {n['max_z2w']:.6g} |",
        f"| | max z2o | {n['max_z2o']:.6g} |",
        f"| z_s | max z3 | {n['z_s']:.6g} |",
        "",
        "## Optimum of each case",
        "",
        "Objective f = c1·z1/z_m + c2·z2/z_w − c3·z3/z_s over the feasible design-set pairs. Lengths are "
        "thumb metacarpal/proximal/distal and finger proximal/middle/distal; ratios are percent of the "
        "chain length.",
        "",
        "| case | c1, c2, c3 | thumb | thumb ratio | finger | finger ratio | f | z1 | z2w | z2o | z3 |",
        "|---|---|---|---|---|---|---:|---:|---:|---:|---:|",
    ]
    for c in cfg.cases:
        o = s["cases"][c.name]
        t = o["terms"]
        w = ", ".join(f"{x:g}" for x in o["weights"])
        lines.append(
            f"| {c.name} | {w} | {_lengths(tuple(o['thumb']))} | {_ratios(tuple(o['thumb']))} | "
            f"{_lengths(tuple(o['finger']))} | {_ratios(tuple(o['finger']))} | {o['objective']:.4f} | "
            f"{t['z1']:.5f} | {t['z2w']:.4f} | {t['z2o']:.5f} | {t['z3']:.3f} |"
        )
    first = cfg.cases[0].name
    lines += ["", f"Change of each term from the case-{first} optimum, percent:", ""]
    lines += ["| case | " + " | ".join(TERMS) + " |", "|---|" + "---:|" * len(TERMS)]
    for c in cfg.cases:
        p = result.vs_case1[c.name]
        lines.append(f"| {c.name} | " + " | ".join(f"{p[t]:+.1f}" for t in TERMS) + " |")
    lines += ["", "## Groups", "", "Cases whose optima coincide:", ""]
    for g in result.groups:
        o = result.optima[g[0]]
        lines.append(f"- cases {', '.join(g)}: thumb {_lengths(o.thumb)}, finger {_lengths(o.finger)}")
    ties = [c.name for c in cfg.cases if result.optima[c.name].ties > 1]
    if ties:
        lines += ["", f"Cases with tied optima (broken by design order): {', '.join(ties)}."]
    lines += _pareto_md(result, s)
    if result.resolution is not None:
        lines += _resolution_md(result)
    if figures:
        lines += ["", "## Figures", ""]
        for title, path in figures.items():
            lines += [f"### {title}", "", f"![{title}]({path})", ""]
    lines += [
        "",
        "## Files",
        "",
        "`designs.csv` (per chain design), `pairs.csv` (per pair, with the objective of every case), "
        "`summary.json`, `urdf/case_<N>.urdf` (each case's optimum)"
        + ", `pareto.csv`, `weight_map.csv`"
        + (", `resolution.csv`" if result.resolution is not None else "")
        + ".",
        "",
    ]
    return "\n".join(lines)


def _pareto_md(result: StudyResult, s: dict) -> list[str]:
    lines: list[str] = []
    if "pareto" in s:
        p = s["pareto"]
        on = ", ".join(p["case_optima_on_front"]) or "none"
        lines += [
            "",
            "## Pareto front",
            "",
            f"{p['pairs']} of the {p['of']} design-set pairs ({p['feasible']} feasible) are Pareto-optimal on "
            f"(z1 up, z2 up, z3 down); they are listed in `pareto.csv`. Case optima on the front: {on}.",
        ]
    if "weight_map" in s:
        w = s["weight_map"]
        lines += [
            "",
            "## Weight map",
            "",
            f"The winner of each of the {w['triples']:,} weight triples on the simplex at step {w['step']:g} "
            f"(`weight_map.csv`): {len(w['winners'])} distinct winners.",
            "",
            "| thumb | finger | share | c1 range | c2 range | c3 range | cases |",
            "|---|---|---:|---|---|---|---|",
        ]
        for r in w["winners"][:15]:
            rng = [f"{lo:.2f}–{hi:.2f}" for lo, hi in zip(r["weight_min"], r["weight_max"])]
            lines.append(
                f"| {_lengths(tuple(r['thumb']))} | {_lengths(tuple(r['finger']))} | {100 * r['share']:.1f}% | "
                f"{rng[0]} | {rng[1]} | {rng[2]} | {', '.join(map(str, r['cases']))} |"
            )
        if len(w["winners"]) > 15:
            lines.append(f"| … | {len(w['winners']) - 15} more in `weight_map.csv` | | | | | |")
        miss = w["heavy_weight_misses"]
        lines += [
            "",
            "A heavy weight does not guarantee its metric: of the triples whose weight on a term is at least 0.5, "
            f"{miss['z1']} (z1), {miss['z2']} (z2) and {miss['z3']} (z3) pick a winner that does not attain that "
            "term's best value among feasible pairs.",
        ]
    return lines


def _resolution_md(result: StudyResult) -> list[str]:
    res = result.resolution
    assert res is not None
    cfg = result.config.resolution
    steps = sorted({r.joint_step for r in res.rows}, reverse=True)
    lines = [
        "",
        "## Resolution study",
        "",
        f"Workspace volume of the reference design (thumb {_lengths(cfg.thumb)}, finger {_lengths(cfg.finger)}). "
        f"**Bold**: the coarsest step whose volume is within {100 * cfg.tolerance:g}% of the next finer step's.",
        "",
        "| chain | voxel | " + " | ".join(f"{to_degrees(s):g}°" for s in steps) + " | chosen |",
        "|---|---|" + "---:|" * len(steps) + "---|",
    ]
    for ch in ("thumb", "index"):
        for size in cfg.voxel_sizes:
            c = res.choice(ch, size)
            cells = []
            for s in steps:
                v = res.volume(ch, size, s)
                txt = f"{v:.5g}"
                cells.append(f"**{txt}**" if s == c.joint_step and c.converged else txt)
            chosen = f"{to_degrees(c.joint_step):g}°" if c.converged else f"none ({to_degrees(c.joint_step):g}° finest)"
            lines.append(f"| {ch} | {size:g} | " + " | ".join(cells) + f" | {chosen} |")
    m = result.config.metrics
    lines += [
        "",
        f"The study runs at thumb {to_degrees(m.thumb_step):g}°, fingers {to_degrees(m.finger_step):g}°, voxel "
        f"{m.voxel_size:g}; the procedure above picks thumb "
        f"{to_degrees(res.choice('thumb', m.voxel_size).joint_step):g}° "
        f"and index {to_degrees(res.choice('index', m.voxel_size).joint_step):g}° at that voxel size."
        if m.voxel_size in cfg.voxel_sizes
        else "",
    ]
    return lines


def write_outputs(result: StudyResult, output: str | Path, *, figures: dict[str, str] | None = None) -> list[Path]:
    """Write every output file under ``output``; return their paths."""
    out = Path(output)
    (out / "urdf").mkdir(parents=True, exist_ok=True)
    written = []

    def put(name: str, text: str) -> None:
        atomic_write_text(out / name, text)
        written.append(out / name)

    put("designs.csv", designs_csv(result))
    from .._io import atomic_open

    with atomic_open(out / "pairs.csv") as fh:  # streamed: millions of rows at fine length steps
        csv.writer(fh, lineterminator="\n").writerows(pairs_rows(result))
    written.append(out / "pairs.csv")
    put("summary.json", json.dumps(summary(result), indent=2) + "\n")
    if result.pareto is not None:
        put("pareto.csv", pareto_csv(result))
    if result.weight_map is not None:
        put("weight_map.csv", weight_map_csv(result))
    if result.resolution is not None:
        put("resolution.csv", resolution_csv(result))
    for c in result.config.cases:
        opt = result.optima[c.name]
        params = result.config.hand.with_lengths(thumb=opt.thumb, finger=opt.finger)
        put(f"urdf/case_{c.name}.urdf", generate_urdf(params))
    put("report.md", report_md(result, figures))
    return written


__all__ = [
    "designs_csv",
    "pairs_csv",
    "pairs_rows",
    "pareto_csv",
    "report_md",
    "resolution_csv",
    "summary",
    "weight_map_csv",
    "write_outputs",
]
