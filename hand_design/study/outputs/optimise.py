"""What ``hand-design optimise`` writes (README: optimise); ``summary.json`` last, nothing from the clock or cache."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..._io import atomic_write_text, check_target, output_dir, output_lock, remove_temporary, staging
from ...hand_parameters import DESIGN_PARAMETERS
from ...params import FINGER_NAMES, json_text
from ...urdf import generate_urdf
from ..optimise import Evaluation, OptimiseResult
from ..optimise_evaluator import term_value
from ..pairs import TERMS
from ..run import StudyResult
from .plotting import pyplot, save_png
from .summary import number
from .tables import csv_text

#: Files ``optimise`` writes at the top of its output folder.
OPTIMISE_FILES = ("best.urdf", "evaluations.csv", "pareto.csv", "config.toml", "report.md", "summary.json")
#: Figures it writes into ``figures/``.
OPTIMISE_FIGURES = ("convergence.png",)


def _shown(name: str, value: float, kinds: Mapping[str, str] = DESIGN_PARAMETERS) -> float:
    """A variable's value for output: degrees for angles, rounded to 12 significant digits."""
    if kinds[name] == "angle":  # grid values are radians: 10 digits of degrees drop their rounding
        return float(f"{math.degrees(value):.10g}")
    return float(f"{value:.12g}")


def _column(name: str, kinds: Mapping[str, str] = DESIGN_PARAMETERS) -> str:
    return f"{name}_deg" if kinds[name] == "angle" else name


def finger_names(result: OptimiseResult) -> tuple[str, ...]:
    """The fingers whose overlaps with the thumb the outputs list (the paper's four, or the spec's)."""
    source = result.config.source
    return FINGER_NAMES if source is None else source.spec.fingers


def evaluations_csv(result: OptimiseResult, rows: list[Evaluation] | None = None) -> str:
    """One row per evaluated design: index, stage, variables, feasible, objective, terms, overlaps."""
    kinds = result.config.space.parameter_kinds
    names = [v.name for v in result.config.space.variables]
    fingers = finger_names(result)
    header: list[object] = ["index", "stage", *(_column(n, kinds) for n in names), "feasible", "objective"]
    header += [*TERMS, *(f"overlap_{f}" for f in fingers)]
    header += [*(f"opposable_{f}" for f in fingers), "z2p"]
    out: list[list[object]] = [header]
    for e in result.evaluations if rows is None else rows:
        t = e.terms
        out.append(
            [e.index, e.stage, *(_shown(n, e.values[n], kinds) for n in names), int(e.feasible), e.objective,
             *(getattr(t, k) for k in TERMS), *(t.overlaps[f] for f in fingers),
             *(t.opposable.get(f, math.nan) for f in fingers), t.z2p]
        )  # fmt: skip
    return csv_text(out)


def best_design(result: OptimiseResult) -> dict[str, Any]:
    """The best design for the summary: variables, every parameter, (the paper's) chain lengths, objective, terms."""
    b, space = result.best, result.config.space
    kinds = space.parameter_kinds
    if space.is_template:
        parameters = {**space.parameters, **space.parameter_values(b.values)}  # type: ignore[dict-item]
        lengths: dict[str, Any] = {}
    else:
        params = space.params(b.values)
        parameters = {p: params.value(p) for p in DESIGN_PARAMETERS}
        fingers = {f: [float(f"{x:.12g}") for x in params.lengths_of(f)] for f in FINGER_NAMES}
        lengths = {"thumb": [float(f"{x:.12g}") for x in params.thumb], "finger": fingers["index"], "fingers": fingers}
    terms = {k: term_value(b.terms, k, result.config.objective.overlap_term) for k in TERMS}
    return {
        "index": b.index,
        "values": {_column(k, kinds): _shown(k, v, kinds) for k, v in b.values.items()},
        "parameters": {_column(k, kinds): _shown(k, v, kinds) for k, v in parameters.items()},
        **lengths,
        "objective": b.objective,
        "terms": terms,
        "overlaps": dict(b.terms.overlaps),
        "opposable": {f: number(b.terms.opposable.get(f, math.nan)) for f in finger_names(result)},
        "z2p": number(b.terms.z2p),
    }


def paper_optimum(study: StudyResult) -> dict[str, Any]:
    """The paper study's optimum of its only case, for the summary."""
    (opt,) = study.optima.values()
    lengths = {"thumb": list(opt.thumb), "finger": list(opt.finger)}
    return {**lengths, "objective": opt.objective, "terms": dict(opt.terms), "z2p": number(opt.z2p)}


def summary(result: OptimiseResult, paper: StudyResult | None) -> dict[str, Any]:
    """The summary document (JSON-ready)."""
    cfg, info = result.config, result.normalisation
    n = info.values
    doc: dict[str, Any] = {
        "method": cfg.optimiser.method,
        "seed": cfg.optimiser.seed,
        "weights": list(cfg.objective.weights),
        "finger_terms": cfg.objective.finger_terms,
        "overlap_term": cfg.objective.overlap_term,
        "collisions": cfg.study.metrics.collisions,
        "variables": [v.name for v in cfg.space.variables],
        "free_variables": [v.name for v in cfg.space.free],
        "normalisation": {
            "method": info.method, "description": info.description, "samples": info.samples, "seed": info.seed,
            "z_m": n.z_m, "z_w": n.z_w, "z_s": n.z_s, "z_p": number(n.z_p),
        },
        "evaluations": result.search_evaluations,
        "normalisation_evaluations": sum(1 for e in result.evaluations if e.stage == "normalisation")
        - sum(1 for i in result.searched if result.evaluations[i].stage == "normalisation"),
        "rejected": result.rejected,
        "runs": result.restarts,
        "best": best_design(result),
    }  # fmt: skip
    if result.front:
        doc["pareto"] = {
            "objectives": list(cfg.objective.objectives),
            "size": len(result.front),
            "hypervolume": result.hypervolume,
        }
    if paper is not None:
        p = paper_optimum(paper)
        b = doc["best"]
        p["same_design"] = bool(
            all(abs(x - y) <= 1e-9 for x, y in zip(p["thumb"], b["thumb"]))
            and all(abs(x - y) <= 1e-9 for f in FINGER_NAMES for x, y in zip(p["finger"], b["fingers"][f]))
        )
        doc["paper_optimum"] = p
    return doc


def convergence_plot(result: OptimiseResult, path: Path, paper: StudyResult | None) -> Path:
    """Best objective so far against the distinct designs the search evaluated."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    pts = [(n, f) for n, f in result.convergence if math.isfinite(f)]
    if pts:
        xs, ys = zip(*pts)
        ax.step(xs, ys, where="post", color="#1a59f2", label=f"{result.config.optimiser.method}: best so far")
    if paper is not None and result.normalisation.method == "paper":
        (opt,) = paper.optima.values()
        ax.axhline(opt.objective, color="#e61a1a", ls="--", lw=1, label="paper study's optimum (exhaustive)")
    ax.set_xlabel("designs evaluated")
    ax.set_ylabel("objective f (normalised)")
    ax.set_title("Convergence")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    return save_png(fig, path)


def _lengths(xs: list[float]) -> str:
    return "/".join(f"{x:.3g}" for x in xs)


def report_md(result: OptimiseResult, paper: StudyResult | None) -> str:
    """The Markdown report."""
    s = summary(result, paper)
    lines = [*_space_section(result), *_search_section(result, s), *_optimum_section(s["best"])]
    if "paper_optimum" in s:
        lines += _paper_section(result, s["paper_optimum"], s["best"])
    if "pareto" in s:
        lines += _pareto_section(s)
    return "\n".join(lines)


def _space_section(result: OptimiseResult) -> list[str]:
    cfg = result.config
    return [
        "# Design-space optimisation",
        "",
        f"Method **{cfg.optimiser.method}** (seed {cfg.optimiser.seed}), weights "
        f"({'c1, c2, c3, c4' if len(cfg.objective.weights) == 4 else 'c1, c2, c3'}) = "
        f"{tuple(cfg.objective.weights)}, finger terms: {cfg.objective.finger_terms}"
        + (", z2 = ½ z2w + ½ z2p (z2p replaces z2o)" if cfg.objective.overlap_term == "z2p" else "")
        + ("" if cfg.study.metrics.collisions == "none" else f"; collisions {cfg.study.metrics.collisions}")
        + ".",
        "",
        "## Design space",
        "",
        *(cfg.source.describe() if cfg.source is not None else []),
        *cfg.space.describe(),
        "",
        f"Normalisation: {result.normalisation.description}.",
        "",
    ]


def _search_section(result: OptimiseResult, s: dict[str, Any]) -> list[str]:
    cfg = result.config
    return [
        "## Search",
        "",
        f"- distinct designs evaluated by the search: {s['evaluations']}"
        + (
            f" (plus {s['normalisation_evaluations']} sample designs it did not visit, for the normalisation)"
            if s["normalisation_evaluations"]
            else ""
        ),
        f"- proposals rejected by the constraints (not evaluated): {s['rejected']}",
        f"- {'runs (1 + restarts)' if cfg.optimiser.method == 'cmaes' else 'runs/generations'}: {s['runs']}",
        "",
        "![convergence](figures/convergence.png)",
        "",
    ]


def _optimum_section(b: dict[str, Any]) -> list[str]:
    return [
        "## Optimum",
        "",
        "| parameter | value |",
        "|---|---|",
        *(f"| `{k}` | {v:.6g} |" for k, v in b["values"].items()),
        "",
        (
            f"Thumb {_lengths(b['thumb'])}; "
            + "; ".join(f"{f} {_lengths(b['fingers'][f])}" for f in FINGER_NAMES)
            + ". "
            if "thumb" in b
            else ""
        )
        + f"Objective f = {b['objective']:.6f}"
        + (f"; opposable overlap z2p = {b['z2p']:.5g}" if b["z2p"] is not None else "")
        + ".",
        "",
    ]


def _paper_section(result: OptimiseResult, p: dict[str, Any], b: dict[str, Any]) -> list[str]:
    return [
        "## Against the paper's optimum at the same weights",
        "",
        "The paper study (exhaustive over its 48 x 27 design set, its own normalisation) with these weights:",
        "",
        "| | thumb | finger | " + " | ".join(TERMS) + " |",
        "|---|---|---|" + "---|" * len(TERMS),
        f"| paper optimum | {_lengths(p['thumb'])} | {_lengths(p['finger'])} | "
        + " | ".join(f"{p['terms'][k]:.5g}" for k in TERMS) + " |",
        f"| this optimum | {_lengths(b['thumb'])} | {_lengths(b['finger'])} | "
        + " | ".join(f"{b['terms'][k]:.5g}" for k in TERMS) + " |",
        "| change | | | "
        + " | ".join(
            f"{100 * (b['terms'][k] - p['terms'][k]) / p['terms'][k]:+.1f} %" if p["terms"][k] else ""
            for k in TERMS
        )
        + " |",
        "",
        ("The search found the paper's optimum." if p["same_design"] else "The optimum differs from the paper's.")
        + (
            f" Paper objective {p['objective']:.6f}, this one {b['objective']:.6f} (same normalisation)."
            if result.normalisation.method == "paper"
            else " (The objectives are normalised differently: compare the terms.)"
        ),
        "",
    ]  # fmt: skip


def _pareto_section(s: dict[str, Any]) -> list[str]:
    return [
        "## Pareto front",
        "",
        f"{s['pareto']['size']} non-dominated feasible designs on {', '.join(s['pareto']['objectives'])} "
        f"(`pareto.csv`); hypervolume {s['pareto']['hypervolume']:.6g} (normalised objectives, reference point: "
        "the worst evaluated value of each).",
        "",
    ]


def best_urdf(result: OptimiseResult) -> str:
    """The best design's URDF: the paper's template with its parameters, or the space's template expanded."""
    space, source = result.config.space, result.config.source
    if source is not None:
        return source.expand(space.parameter_values(result.best.values))
    return generate_urdf(space.params(result.best.values))


def write_optimise_outputs(result: OptimiseResult, output: str | Path, paper: StudyResult | None = None) -> list[Path]:
    """Write every file of ``optimise`` under ``output``, all at once at the end; the paths.

    OutputError when another process locks it, or an output path is a link or a special file.
    """
    out = Path(output)
    with output_lock(output_dir(out)), staging((out, out / "figures")) as st:
        output_dir(out, "figures")
        remove_temporary(out, OPTIMISE_FILES)
        remove_temporary(out / "figures", OPTIMISE_FIGURES)
        atomic_write_text(out / "best.urdf", best_urdf(result))
        atomic_write_text(out / "evaluations.csv", evaluations_csv(result))
        front = [result.evaluations[i] for i in result.front]
        if front:
            atomic_write_text(out / "pareto.csv", evaluations_csv(result, front))
        check_target(out / "pareto.csv")
        atomic_write_text(out / "config.toml", result.config.to_toml())
        convergence_plot(result, out / "figures" / "convergence.png", paper)
        atomic_write_text(out / "report.md", report_md(result, paper))
        atomic_write_text(out / "summary.json", json_text(summary(result, paper)) + "\n")
        return st.commit([] if result.front else [out / "pareto.csv"])
