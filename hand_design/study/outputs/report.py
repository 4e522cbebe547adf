"""The study's Markdown report (``report.md``): settings, normalisation, optima, groups, front, resolution."""

from __future__ import annotations

from typing import Any

from ... import __version__
from ...params import to_degrees
from ..pairs import TERMS
from ..run import StudyResult
from .summary import summary
from .tables import format_lengths


def _ratios(d: tuple[float, ...]) -> str:
    total = sum(d)
    return ":".join(f"{100 * x / total:.0f}" for x in d)


def _pair(d: dict[str, Any]) -> str:
    """``thumb | finger`` lengths of a summary entry, as table cells."""
    return f"{format_lengths(tuple(d['thumb']))} | {format_lengths(tuple(d['finger']))}"


def report_md(result: StudyResult, figures: dict[str, str] | None = None, *, table_format: str = "csv") -> str:
    """A human-readable report of the study."""
    s = summary(result)
    lines = ["# hand_design study report", ""]
    lines += _settings_md(s)
    lines += _normalisation_md(s, result.config.overlap_term)
    lines += _optima_md(result, s)
    lines += _groups_md(result)
    lines += _opposition_md(s)
    lines += _pareto_md(s)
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
        f"`designs.{table_format}` (per chain design), `pairs.{table_format}` (per pair, with the objective of every "
        "case), `summary.json`, `urdf/case_<N>.urdf` (each case's optimum), `pareto.csv`, `weight_map.csv`"
        + (", `resolution.csv`." if result.resolution is not None else "."),
        "",
    ]
    return "\n".join(lines)


def _settings_md(s: dict[str, Any]) -> list[str]:
    """The version, the sampling settings and the sizes of both design sets."""
    st = s["settings"]
    lines = [
        f"hand_design {__version__}. Joint steps: thumb {st['thumb_step_deg']:g}°, fingers "
        f"{st['finger_step_deg']:g}°; voxel size {st['voxel_size']:g} (fraction of hand length), "
        f"eps {st['voxel_eps']:g}; engine {st['engine']}"
        + (f"; collisions {st['collisions']} (radius {st.get('collision_radius', 0):g})" if "collisions" in st else "")
        + ".",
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
    return lines


def _normalisation_md(s: dict[str, Any], term: str) -> list[str]:
    """The normalisation values, with ``term`` the overlap term of z2."""
    n = s["normalisation"]
    return [
        "",
        "## Normalisation values",
        "",
        "Over the feasible pairs of the normalisation set (all four overlaps non-zero):",
        "",
        "| value | definition | |",
        "|---|---|---:|",
        f"| z_m | max z1 | {n['z_m']:.6g} |",
        f"| z_w | max z2w + max {term} | {n['z_w']:.6g} |",
        f"| | max z2w | {n['max_z2w']:.6g} |",
        f"| | max z2o | {n['max_z2o']:.6g} |",
        f"| z_s | max z3 | {n['z_s']:.6g} |",
        *([f"| z_p | max z2p | {n['z_p']:.6g} |"] if n["z_p"] is not None else []),
    ]


def _optima_md(result: StudyResult, s: dict[str, Any]) -> list[str]:
    """Each case's optimum, and the change of each term from the first case's."""
    cfg = result.config
    term = cfg.overlap_term
    c4 = any(c.c4 != 0 for c in cfg.cases)
    lines = [
        "",
        "## Optimum of each case",
        "",
        "Objective f = c1·z1/z_m + c2·z2/z_w − c3·z3/z_s"
        + (" + c4·z2p/z_p" if c4 else "")
        + " over the feasible design-set pairs"
        + (", with z2 = ½ z2w + ½ z2p (z2p replaces z2o)" if term == "z2p" else "")
        + ". Lengths are "
        "thumb metacarpal/proximal/distal and finger proximal/middle/distal; ratios are percent of the "
        "chain length.",
        "",
        f"| case | c1, c2, c3{', c4' if c4 else ''} | thumb | thumb ratio | finger | finger ratio | f | z1 | z2w | z2o "
        "| z3 |",
        "|---|---|---|---|---|---|---:|---:|---:|---:|---:|",
    ]
    for c in cfg.cases:
        o = s["cases"][c.name]
        t = o["terms"]
        w = ", ".join(f"{x:g}" for x in (c.all_weights if c4 else c.weights))
        lines.append(
            f"| {c.name} | {w} | {format_lengths(tuple(o['thumb']))} | {_ratios(tuple(o['thumb']))} | "
            f"{format_lengths(tuple(o['finger']))} | {_ratios(tuple(o['finger']))} | {o['objective']:.4f} | "
            f"{t['z1']:.5f} | {t['z2w']:.4f} | {t['z2o']:.5f} | {t['z3']:.3f} |"
        )
    first = cfg.cases[0].name
    lines += ["", f"Change of each term from the case-{first} optimum, percent:", ""]
    lines += ["| case | " + " | ".join(TERMS) + " |", "|---|" + "---:|" * len(TERMS)]
    for c in cfg.cases:
        p = result.vs_case1[c.name]
        lines.append(f"| {c.name} | " + " | ".join(f"{p[t]:+.1f}" for t in TERMS) + " |")
    return lines


def _groups_md(result: StudyResult) -> list[str]:
    """The groups of cases whose optima coincide, and the cases with tied optima."""
    lines = ["", "## Groups", "", "Cases whose optima coincide:", ""]
    for g in result.groups:
        o = result.optima[g[0]]
        lines.append(f"- cases {', '.join(g)}: thumb {format_lengths(o.thumb)}, finger {format_lengths(o.finger)}")
    ties = [c.name for c in result.config.cases if result.optima[c.name].ties > 1]
    if ties:
        lines += ["", f"Cases with tied optima (broken by design order): {', '.join(ties)}."]
    return lines


def _opposition_md(s: dict[str, Any]) -> list[str]:
    alt = s["z2p_replaces_z2o"]
    if alt is None:
        return []
    st = s["settings"]
    lines = [
        "",
        "## Opposable overlap: z2p replaces z2o",
        "",
        f"z2p is the overlap where a thumb pad normal and a finger pad normal oppose (at least "
        f"{180 - st['opposition_deg']:g}° apart; {st['orientation_bins']} orientation bins); with it in place of "
        f"z2o, z2 = ½ z2w + ½ z2p and z_w = max z2w + max z2p = {alt['normalisation']['z_w']:.6g}. Each case's "
        "optimum with the same weights, and the share z2p/z2o of its overlap where the pads can oppose:",
        "",
        "| case | z2o optimum: thumb | finger | z2p/z2o | z2p optimum: thumb | finger | z2p/z2o | differs |",
        "|---|---|---|---:|---|---|---:|---|",
    ]

    def ratio(x: float | None) -> str:
        return "" if x is None else f"{x:.3f}"

    for name, c in alt["cases"].items():
        old = c["z2o_optimum"]
        cells = [_pair(old), ratio(old["opposable_ratio"]), _pair(c), ratio(c["opposable_ratio"])]
        lines.append(f"| {name} | {' | '.join(cells)} | {'yes' if c['differs'] else 'no'} |")
    diff = ", ".join(map(str, alt["differing_cases"])) or "none"
    groups = "; ".join("{" + ", ".join(map(str, g)) + "}" for g in alt["groups"])
    lines += ["", f"Cases whose optimum changes: {diff}. Groups with z2p: {groups}."]
    return lines


def _pareto_md(s: dict[str, Any]) -> list[str]:
    p = s["pareto"]
    on = ", ".join(p["case_optima_on_front"]) or "none"
    lines = [
        "",
        "## Pareto front",
        "",
        f"{p['pairs']} of the {p['of']} design-set pairs ({p['feasible']} feasible) are Pareto-optimal on "
        f"(z1 up, z2 up, z3 down); they are listed in `pareto.csv`. Case optima on the front: {on}.",
    ]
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
            f"| {_pair(r)} | {100 * r['share']:.1f}% | {' | '.join(rng)} | {', '.join(map(str, r['cases']))} |"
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
        f"Workspace volume of the reference design (thumb {format_lengths(cfg.thumb)}, "
        f"finger {format_lengths(cfg.finger)}). "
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
        f"The study runs at thumb {to_degrees(m.step_for('thumb')):g}°, "
        f"fingers {to_degrees(m.step_for('index')):g}°, voxel "
        f"{m.voxel_size:g}; the procedure above picks thumb "
        f"{to_degrees(res.choice('thumb', m.voxel_size).joint_step):g}° "
        f"and index {to_degrees(res.choice('index', m.voxel_size).joint_step):g}° at that voxel size."
        if m.voxel_size in cfg.voxel_sizes
        else "",
    ]
    return lines


__all__ = ["report_md"]
