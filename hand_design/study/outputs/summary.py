"""The study's JSON summary (described key by key in the README, ``summary.json``)."""

from __future__ import annotations

import math
from typing import Any

from ... import __version__
from ..pairs import Optimum, groups
from ..pareto import heavy_weight_counterexamples
from ..run import StudyResult


def number(x: float) -> float | None:
    """A number for JSON: None (``null``) for NaN."""
    return None if math.isnan(x) else x


def opposition_of(opt: Optimum) -> dict[str, Any]:
    """An optimum's opposable overlaps ``{finger: volume}``, ``z2p`` and ``opposable_ratio`` (null without masks)."""
    return {
        "opposable": {f: number(v) for f, v in opt.opposable.items()},
        "z2p": number(opt.z2p),
        "opposable_ratio": number(opt.opposable_ratio),
    }


def z2p_replaces_z2o(result: StudyResult) -> dict[str, Any] | None:
    """Each case's optimum when z2p replaces z2o (same weights), against its z2o optimum; None without masks."""
    by = result.optima_by_overlap
    if "z2p" not in by or "z2o" not in by:
        return None
    n = result.normalisation_by_overlap["z2p"]
    cases: dict[str, Any] = {}
    for c in result.config.cases:
        new, old = by["z2p"][c.name], by["z2o"][c.name]
        cases[c.name] = {
            **_optimum(c.listed, new),
            **opposition_of(new),
            "ties": new.ties,
            "differs": (new.thumb_index, new.finger_index) != (old.thumb_index, old.finger_index),
            "z2o_optimum": {"thumb": list(old.thumb), "finger": list(old.finger), **opposition_of(old)},
        }
    return {
        "normalisation": {"z_w": n.z_w, "max_z2w": n.max_z2w, "max_z2p": number(n.z_p)},
        "cases": cases,
        "differing_cases": [case_id(c) for c, v in cases.items() if v["differs"]],
    }


def _optimum(weights: list[float], opt: Optimum) -> dict[str, Any]:
    """A case's weights and its optimum's lengths, objective and terms (the summary's keys, in order)."""
    lengths = {"thumb": list(opt.thumb), "finger": list(opt.finger)}
    return {"weights": weights, **lengths, "objective": opt.objective, "terms": dict(opt.terms)}


def case_id(name: str) -> int | str:
    """A case name as JSON: ``"3"`` becomes 3, other names stay strings."""
    return int(name) if name.isdigit() else name


def summary(result: StudyResult) -> dict[str, Any]:
    """The summary document of ``result`` (JSON-ready)."""
    cfg = result.config
    design, norm = cfg.design_space(), cfg.normalisation_space()
    dt = result.design_pairs
    n = result.normalisation
    out: dict[str, Any] = {
        "package": {"name": "hand_design", "version": __version__},
        "design_counts": {
            "design": design.counts,
            "normalisation": norm.counts,
            "feasible_pairs": {"design": int(dt.feasible.sum()), "normalisation": n.feasible_pairs},
        },
        "normalisation": {
            **{k: getattr(n, k) for k in ("z_m", "z_w", "z_s", "max_z2w", "max_z2o")},
            "z_p": number(n.z_p),
            "overlap_term": n.overlap_term,
        },
        "cases": _cases(result),
        "groups": [[case_id(c) for c in g] for g in result.groups],
        "settings": {
            **cfg.to_dict()["sampling"],  # with "collisions" when not "none"
            **({"collision_radius": cfg.hand.collision_radius} if cfg.hand.collision_radius else {}),
            "length_step": cfg.length_step,
            "minimum": cfg.minimum,
            "tie_tolerance": cfg.tie_tolerance,
            "overlap_term": cfg.overlap_term,
            "package_version": __version__,
        },
    }
    out["pareto"] = {
        "pairs": int(result.pareto.sum()),
        "of": int(dt.feasible.size),
        "feasible": int(dt.feasible.sum()),
        "objectives": "z1 maximised, z2 maximised, z3 minimised",
        "case_optima_on_front": sorted(
            {name for name, (i, j) in result.optimum_pairs.items() if result.pareto[i, j]},
            key=lambda c: (not c.isdigit(), int(c) if c.isdigit() else 0, c),
        ),
    }
    out["weight_map"] = _weight_map(result)
    alt = z2p_replaces_z2o(result)
    if alt is not None:
        alt["groups"] = [[case_id(c) for c in g] for g in groups(result.optima_by_overlap["z2p"])]
    out["z2p_replaces_z2o"] = alt
    if result.resolution is not None:
        out["resolution"] = result.resolution.as_dict(cfg.resolution.tolerance)
    return out


def _cases(result: StudyResult) -> dict[str, Any]:
    """Each case's weights, optimum, terms, change from the first case's optimum and opposable overlaps."""
    first = result.config.cases[0].name
    out: dict[str, Any] = {}
    for c in result.config.cases:
        opt = result.optima[c.name]
        out[c.name] = {
            **_optimum(c.listed, opt),
            f"vs_case_{first}_percent": dict(result.vs_case1[c.name]),
            "ties": opt.ties,
            "urdf": f"urdf/case_{c.name}.urdf",
            **opposition_of(opt),
        }
    return out


def _weight_map(result: StudyResult) -> dict[str, Any]:
    """The weight map's winners and the triples whose heavy weight misses its term's best value."""
    return {
        "step": 0.01,
        "triples": len(result.weight_map.weights),
        "winners": [
            {
                **{"thumb": list(r.thumb), "finger": list(r.finger), "triples": r.count, "share": r.share},
                **{k: list(getattr(r, k)) for k in ("weight_min", "weight_max", "centroid")},
                "cases": [case_id(c) for c in r.cases],
            }
            for r in result.weight_regions()
        ],
        "heavy_weight_misses": heavy_weight_counterexamples(result.weight_map, result.design_pairs),
    }


__all__ = ["case_id", "number", "opposition_of", "summary", "z2p_replaces_z2o"]
