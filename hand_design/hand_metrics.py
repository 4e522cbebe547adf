"""Potential dexterity of any hand: :func:`evaluate_hand` (a model, its spec, a sampling) -> :class:`HandMetrics`.

See docs/method.md, "Any hand model" (chains, units, size normalisation) and "Opposition-aware dexterity".
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import replace
from typing import NamedTuple

import numpy as np

from .chain import Chain
from .exceptions import InvalidParameterError
from .grid import JointGrid
from .hand_result import DIMENSION_NAMES, HandMetrics
from .metrics import ChainMetrics, chain_grids, engine_for, evaluate_chain
from .model import HandModel
from .orientation import opposable_count, opposing_masks
from .sampling import LENGTH_RANGE, Sampling, check_length
from .spec import HandSpec
from .terms import ChainValues, Terms, combine
from .typed import PinModel


def chain_reach(model: PinModel, chain: Chain) -> float:
    """Length of the outstretched chain, an upper bound of the tip's distance from the base frame's origin."""
    total = 0.0 if chain.base_translation is None else math.hypot(*chain.base_translation)
    ranges = dict(zip(chain.joint_names, zip(chain.lower, chain.upper)))
    for p in chain.path:
        total += math.hypot(*model.jointPlacements[p.joint_id].translation)
        if not p.held and chain.kinds[p.axis] == "prismatic":
            lo, hi = ranges[chain.joint_names[p.axis]]
            total += abs(p.scale) * max(abs(lo), abs(hi)) + abs(p.offset)
    return total + math.hypot(*chain.tip_point)


def step_displacement(model: PinModel, chain: Chain, step: float, linear_step: float | None) -> float:
    """Upper bound of how far the tip moves when one sampled joint moves by one step (``|scale| step`` x its arm)."""
    placements = [math.hypot(*model.jointPlacements[p.joint_id].translation) for p in chain.path]
    tip = math.hypot(*chain.tip_point)
    per_axis = [0.0] * chain.dof
    for i, p in enumerate(chain.path):
        if p.held:
            continue
        if chain.kinds[p.axis] == "prismatic":
            per_axis[p.axis] += abs(p.scale) * (linear_step or 0.0)
        else:
            arm = sum(placements[i + 1 :]) + tip
            per_axis[p.axis] += abs(p.scale) * step * arm
    return max(per_axis) if per_axis else 0.0


class ChainEvaluation(NamedTuple):
    """The chains of a hand evaluated at one sampling (see :func:`evaluate_chains`)."""

    metrics: dict[str, ChainMetrics]
    grids: dict[str, JointGrid]
    reach: dict[str, float]
    voxel_size: float
    voxel_source: str
    engine: str


def voxel_edge(reach: Mapping[str, float], sampling: Sampling) -> tuple[float, str]:
    """The voxel edge of ``sampling`` (given, or its rule on ``reach``; never zero) and where it comes from."""
    if sampling.voxel_size is not None:
        return sampling.voxel_size, "given"
    top = max(reach.values(), key=lambda r: r if math.isfinite(r) else math.inf)
    voxel = top / sampling.voxels_per_reach
    if not (math.isfinite(top) and 0 < top <= LENGTH_RANGE[1] and voxel > 0):
        problem = "non-finite" if not math.isfinite(top) else "zero" if voxel <= 0 else f"over {LENGTH_RANGE[1]:g}"
        raise InvalidParameterError(
            f"cannot size the voxels from the largest fingertip reach {top!r} ({problem}); give a voxel size"
        )
    return voxel, f"largest reach {top:.6g} / {sampling.voxels_per_reach:g}"


def evaluate_chains(hand: HandModel, chains: Mapping[str, Chain], sampling: Sampling) -> ChainEvaluation:
    """Evaluate each chain on its own grids (:func:`hand_design.metrics.chain_grids`): W, workspace voxels, s."""
    both = {t: chain_grids(c, sampling) for t, c in chains.items()}
    reach = {t: chain_reach(hand.model, c) for t, c in chains.items()}
    voxel, voxel_source = voxel_edge(reach, sampling)
    size = sum(g.size for g, _ in both.values())
    engine = engine_for(hand, tuple(chains.values()), sampling, size)
    at = replace(sampling, voxel_size=voxel, engine=engine)
    metrics = {t: evaluate_chain(hand, c, at, grid=both[t][0], sensitivity_grid=both[t][1]) for t, c in chains.items()}
    grids = {t: g for t, (g, _) in both.items()}
    return ChainEvaluation(metrics, grids, reach, voxel, voxel_source, engine)


def _step_warnings(hand: HandModel, chains: Mapping[str, Chain], ev: ChainEvaluation, sampling: Sampling) -> list[str]:
    warnings = []
    if sampling.bins == 0 and any(c.pad_normal is not None for c in chains.values()):
        warnings.append("pad normals given with 0 orientation bins: no reachability or opposable overlap")
    voxel = ev.voxel_size
    for t, m in ev.metrics.items():
        if m.rank < 3:
            warnings.append(
                f"tip {t!r}: the workspace is a {DIMENSION_NAMES[m.rank]} (Jacobian rank {m.rank}); its 'volume' "
                f"counts the voxels the {DIMENSION_NAMES[m.rank]} passes through, and W is the {m.measure}"
            )
        step = sampling.step_for(t)
        moved = step_displacement(hand.model, chains[t], step, sampling.linear_step)
        if moved > voxel:
            suggested = math.degrees(step) * voxel / moved
            warnings.append(
                f"tip {t!r}: one joint step moves the tip up to {moved:.3g} (> voxel {voxel:.3g}); "
                f"a step of at most {suggested:.2g} deg keeps it within one voxel"
            )
    return warnings


def unit_warnings(chains: Mapping[str, Chain]) -> list[str]:
    """One line per chain whose sampled joints mix prismatic and revolute ones: its W mixes units."""
    warnings = []
    for t, c in chains.items():
        slides = [j for j, k in zip(c.joint_names, c.kinds) if k == "prismatic"]
        if slides and len(slides) < len(c.kinds):
            warnings.append(
                f"tip {t!r}: W mixes units (metres and radians): the chain samples prismatic joints "
                f"{', '.join(slides)} beside revolute ones; hold them or start the chain below them (base) for W "
                "in one unit"
            )
    return warnings


def _length(hand: HandModel, chains: Mapping[str, Chain], sampling: Sampling) -> tuple[float, str]:
    if sampling.length is not None:
        return float(sampling.length), "given"
    pose = hand.pose("mid")
    with np.errstate(all="ignore"):
        ln = float(np.mean([np.linalg.norm(hand.tip_position(c, pose)) for c in chains.values()]))
    return check_length(ln, "characteristic length (mean base-to-tip distance)", "; give one (length)"), (
        "mean base-to-tip distance at mid-range"
    )


def thumb_overlaps(
    thumb: ChainMetrics, others: Mapping[str, ChainMetrics], opposition: float
) -> tuple[dict[str, float], dict[str, float]]:
    """The thumb's overlap volume with each other chain, and its opposable overlap with those with orientation masks.

    The opposable overlaps (tolerance ``opposition`` [rad]) are empty when the thumb's voxels carry no masks.
    """
    tv, d3 = thumb.voxels, thumb.voxel_size**3
    overlaps = {t: tv.intersection_count(m.voxels) * d3 for t, m in others.items()}
    if tv.orientations is None:
        return overlaps, {}
    opp = opposing_masks(tv.bins, float(opposition))
    oriented = {t: m.voxels for t, m in others.items() if m.voxels.orientations is not None}
    return overlaps, {t: opposable_count(tv, v, opp) * d3 for t, v in oriented.items()}


def chain_terms(
    thumb: ChainMetrics,
    fingers: Mapping[str, ChainMetrics],
    overlaps: Mapping[str, float],
    opposable: Mapping[str, float],
    finger_terms: str,
) -> Terms:
    """:func:`~hand_design.terms.combine` of the chains' metrics and :func:`thumb_overlaps` (z2p: every finger's)."""

    def values(m: ChainMetrics) -> ChainValues:
        return ChainValues(m.manipulability, m.volume, m.sensitivity)

    opp = {f: opposable[f] for f in fingers} if all(f in opposable for f in fingers) else None
    over = {f: overlaps[f] for f in fingers}
    return combine(values(thumb), {f: values(m) for f, m in fingers.items()}, over, opp, finger_terms=finger_terms)


def evaluate_hand(hand: HandModel, spec: HandSpec, sampling: Sampling) -> HandMetrics:
    """Evaluate every chain of ``spec`` on ``hand``, the thumb's (opposable) overlap with each finger, and the terms.

    Bad input raises a HandDesignError (see :meth:`HandModel.make_chain` and :meth:`JointGrid.for_chain`).
    """
    chains = spec.build(hand)
    ev = evaluate_chains(hand, chains, sampling)
    metrics, thumb, fingers = ev.metrics, spec.thumb, list(spec.fingers)
    reachability = {t: m.reachability_index for t, m in metrics.items() if m.voxels.orientations is not None}
    overlaps: dict[str, float] = {}
    opposable: dict[str, float] = {}
    terms = None
    if thumb is not None:
        others = {t: m for t, m in metrics.items() if t != thumb}
        overlaps, opposable = thumb_overlaps(metrics[thumb], others, sampling.opposition)
        terms = chain_terms(metrics[thumb], {f: metrics[f] for f in fingers}, overlaps, opposable, spec.finger_terms)
    ln, length_source = _length(hand, chains, sampling)
    return HandMetrics(
        chains=metrics,
        definitions=chains,
        thumb=thumb,
        overlaps=overlaps,
        samples={t: g.shape for t, g in ev.grids.items()},
        steps={t: g.steps for t, g in ev.grids.items()},
        step=sampling.step,
        linear_step=sampling.linear_step,
        voxel_size=ev.voxel_size,
        voxel_source=ev.voxel_source,
        reach=ev.reach,
        length=ln,
        length_source=length_source,
        engine=ev.engine,
        warnings=tuple(_step_warnings(hand, chains, ev, sampling) + unit_warnings(chains)),
        reachability=reachability,
        opposable=opposable,
        bins=sampling.bins,
        opposition=sampling.opposition,
        fingers=tuple(fingers),
        terms=terms,
        finger_terms=spec.finger_terms,
        couplings=tuple(c for c in hand.couplings.values() if any(c.joint in ch.mimic() for ch in chains.values())),
        collisions=sampling.collisions,
    )
