"""Potential dexterity of any hand model: every tip's chain, its metrics, and the thumb's overlaps.

For each tip frame the chain runs from the base frame (the model root by
default) to the tip point, through the joints below the base (see
:meth:`hand_design.model.HandModel.make_chain`): a joint shared by several tips
belongs to each of their chains; mimic joints follow their driver; held joints
are fixed. Metrics are those of :func:`hand_design.metrics.evaluate_chain`, with
every sampled joint on the sensitivity grid and the distal column that of the
joint driving the chain's last moving joint.

Orientations. A tip given a pad normal (a direction in its tip frame, or
``"flexion"``: see :func:`hand_design.model.flexion_normal`) has its voxels
binned by the direction of that normal too (:mod:`hand_design.orientation`):
its *reachability index* is the mean over its voxels of the fraction of the K
bins reached there, and when the thumb has a pad normal as well, the tip's
*opposable overlap* is the volume of the voxels of its overlap with the thumb
where some thumb normal and some tip normal are at least 180 deg - theta apart.

Units. Lengths are the model's (metres for most URDFs). The default voxel edge
is relative to the hand: the largest fingertip *reach* (the length of the
outstretched chain: the sum of the joint-to-joint distances along the path from
the base, plus the tip point's) divided by :data:`VOXELS_PER_REACH`. So that
hands of different sizes compare, each metric is also reported divided by a
characteristic length ``L`` (by default the mean distance from the base to the
tips at the mid-range pose): volume / L^3, W / L^r (r the chain's rank), s / L
and overlap / L^3 (and opposable overlap / L^3).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from .budget import configuration_limit
from .chain import Chain
from .engines import default_engine
from .exceptions import InvalidParameterError
from .grid import JointGrid, check_step
from .metrics import ChainMetrics, MetricSettings, evaluate_chain
from .model import HandModel
from .orientation import DEFAULT_BINS, DEFAULT_OPPOSITION, check_bins, check_opposition, opposable_count, opposing_masks
from .typed import PinModel
from .voxels import VOXEL_EPS, check_voxel_size

#: Default voxel edge = largest fingertip reach / this.
VOXELS_PER_REACH = 40
#: Workspace names by dimension.
DIMENSION_NAMES = {0: "point", 1: "curve", 2: "surface", 3: "volume"}


def _rounded(x: float) -> float:
    return float(f"{x:.12g}")


def check_bin_count(count: object) -> int:
    """``count`` as an int: 0 (no orientation bins) or a bin count accepted by :func:`~.orientation.check_bins`."""
    if isinstance(count, (int, np.integer)) and not isinstance(count, bool) and count == 0:
        return 0
    return check_bins(count)


def chain_reach(model: PinModel, chain: Chain) -> float:
    """Length of the outstretched chain: an upper bound of the tip's distance from the base frame's origin.

    The sum of the distances between consecutive joint origins along the path,
    from the base frame, plus the tip point's distance from the last joint; a
    prismatic joint adds the largest magnitude of its range.
    """
    total = 0.0 if chain.base_translation is None else float(np.linalg.norm(chain.base_translation))
    ranges = dict(zip(chain.joint_names, zip(chain.lower, chain.upper)))
    for p in chain.path:
        total += float(np.linalg.norm(model.jointPlacements[p.joint_id].translation))
        if not p.held and chain.kinds[p.axis] == "prismatic":
            lo, hi = ranges[chain.joint_names[p.axis]]
            total += abs(p.scale) * max(abs(lo), abs(hi)) + abs(p.offset)
    return total + float(np.linalg.norm(chain.tip_point))


def step_displacement(model: PinModel, chain: Chain, step: float, linear_step: float | None) -> float:
    """Upper bound of how far the tip moves when one sampled joint moves by one step.

    A revolute joint's step moves the tip by at most ``|scale| * step`` times its
    distance to the tip, bounded by the chain's length from that joint on.
    """
    placements = [float(np.linalg.norm(model.jointPlacements[p.joint_id].translation)) for p in chain.path]
    tip = float(np.linalg.norm(chain.tip_point))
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


@dataclass(frozen=True)
class HandMetrics:
    """Potential-dexterity metrics of the chains of a hand model.

    Attributes:
        chains: ``{tip frame: metrics}``; voxels in the base frame, lengths in the model's units.
        definitions: ``{tip frame: Chain}``.
        thumb: The thumb's tip frame, or None.
        overlaps: ``{tip: |V_thumb ∩ V_tip| voxel_size^3}`` for every tip but the thumb.
        samples: ``{tip: samples per sampled joint}``.
        step: Joint step [rad].
        linear_step: Prismatic joint step [length], or None.
        voxel_size: Voxel edge [length].
        voxel_source: ``"given"``, or how the default was set.
        reach: ``{tip: chain length}`` (see :func:`chain_reach`).
        length: Characteristic length L [length].
        length_source: ``"given"``, or how it was computed.
        engine: The engine used (see :mod:`hand_design.engines`).
        warnings: One-line warnings (rank-deficient workspaces, under-resolved steps).
        reachability: ``{tip: reachability index}`` (in [0, 1]) of every tip with a pad
            normal (absent without one, or without bins).
        opposable: ``{tip: opposable overlap volume}`` of every tip but the thumb, when
            the tip and the thumb both have pad normals (and there are bins).
        bins: Orientation bins K (0: none).
        opposition: Opposition tolerance theta [rad].

    """

    chains: dict[str, ChainMetrics]
    definitions: dict[str, Chain] = field(repr=False)
    thumb: str | None
    overlaps: dict[str, float]
    samples: dict[str, tuple[int, ...]]
    step: float
    linear_step: float | None
    voxel_size: float
    voxel_source: str
    reach: dict[str, float]
    length: float
    length_source: str
    engine: str
    warnings: tuple[str, ...] = ()
    reachability: dict[str, float] = field(default_factory=dict)
    opposable: dict[str, float] = field(default_factory=dict)
    bins: int = DEFAULT_BINS
    opposition: float = DEFAULT_OPPOSITION

    def normalised(self, tip: str) -> dict[str, float]:
        """``{"volume", "manipulability", "sensitivity", "overlap"?, "opposable"?}`` of ``tip`` / L^3, L^r, L, L^3."""
        m = self.chains[tip]
        ln = self.length
        out = {
            "volume": m.volume / ln**3,
            "manipulability": m.manipulability / ln ** min(m.rank, 3),
            "sensitivity": m.sensitivity / ln,
        }
        if tip in self.overlaps:
            out["overlap"] = self.overlaps[tip] / ln**3
        if tip in self.opposable:
            out["opposable"] = self.opposable[tip] / ln**3
        return out

    def as_dict(self) -> dict:
        """JSON-ready data: settings, then per tip its joints, rank, measure, raw and normalised metrics."""
        tips: dict[str, dict] = {}
        for tip, m in self.chains.items():
            c = self.definitions[tip]
            ranges = [
                [lo, hi] if kind == "prismatic" else [_rounded(math.degrees(lo)), _rounded(math.degrees(hi))]
                for lo, hi, kind in zip(c.lower, c.upper, c.kinds)
            ]
            entry: dict[str, object] = {
                "joints": list(c.joint_names),
                "joint_types": list(c.kinds),
                "ranges": ranges,
                "samples": list(self.samples[tip]),
                "held": {j: _rounded(math.degrees(v)) for j, v in c.held},
                "mimic": {j: {"joint": d, "multiplier": s, "offset": o} for j, (d, s, o) in c.mimic().items()},
                "configurations": m.n_configurations,
                "rank": m.rank,
                "workspace_dimension": DIMENSION_NAMES[m.rank],
                "manipulability": m.manipulability,
                "manipulability_measure": m.measure,
                "voxels": m.voxels.count,
                "volume": m.volume,
                "sensitivity": m.sensitivity,
                "reach": self.reach[tip],
            }
            if tip in self.overlaps:
                entry["overlap"] = self.overlaps[tip]
            if c.pad_normal_tip is not None:
                entry["pad_normal"] = list(c.pad_normal_tip)
            if tip in self.reachability:
                entry["reachability_index"] = self.reachability[tip]
            if tip in self.opposable:
                entry["opposable"] = self.opposable[tip]
            entry["normalised"] = self.normalised(tip)
            tips[tip] = entry
        return {
            "thumb": self.thumb,
            "base": next(iter(self.definitions.values())).base_frame if self.definitions else None,
            "joint_step_deg": _rounded(math.degrees(self.step)),
            "linear_step": self.linear_step,
            "voxel_size": self.voxel_size,
            "voxel_size_source": self.voxel_source,
            "characteristic_length": self.length,
            "characteristic_length_source": self.length_source,
            "engine": self.engine,
            "orientation_bins": self.bins,
            "opposition_deg": _rounded(math.degrees(self.opposition)),
            "warnings": list(self.warnings),
            "tips": tips,
        }

    def table(self) -> str:
        """A plain-text table: one row per tip (raw and normalised metrics), then each tip's joints."""
        d = self.as_dict()
        thumb = f", thumb {self.thumb}" if self.thumb else ""
        oriented = bool(self.reachability)
        bins = f", {self.bins} orientation bins, opposition {d['opposition_deg']:g} deg" if oriented else ""
        lines = [
            f"joint step {d['joint_step_deg']:g} deg, voxel size {self.voxel_size:.6g} ({self.voxel_source}), "
            f"L = {self.length:.6g} ({self.length_source}), engine {self.engine}{thumb}{bins}"
        ]
        width = max(8, *(len(t) for t in d["tips"])) + 2
        lines.append(
            f"{'tip':<{width}}{'joints':>7}{'rank':>5}{'configs':>11}{'W':>12}{'W/L^r':>10}{'voxels':>8}"
            f"{'volume':>11}{'vol/L^3':>10}{'s':>10}{'s/L':>8}"
            + (f"{'reach idx':>10}" if oriented else "")
            + f"{'overlap':>11}{'ovr/L^3':>10}"
            + (f"{'opposable':>11}{'opp/L^3':>10}" if self.opposable else "")
        )
        for tip, e in d["tips"].items():
            n = e["normalised"]
            reach = (
                (f"{e['reachability_index']:10.4g}" if "reachability_index" in e else f"{'-':>10}") if oriented else ""
            )
            ovr = (
                f"{e['overlap']:11.4g}{n['overlap']:10.4g}"
                if "overlap" in e
                else (f"{'-':>11}{'-':>10}" if self.opposable else "")
            )
            opp = (
                f"{e['opposable']:11.4g}{n['opposable']:10.4g}"
                if "opposable" in e
                else (f"{'-':>11}{'-':>10}" if self.opposable else "")
            )
            lines.append(
                f"{tip:<{width}}{len(e['joints']):>7}{e['rank']:>5}{e['configurations']:>11}"
                f"{e['manipulability']:>12.4g}{n['manipulability']:>10.4g}{e['voxels']:>8}{e['volume']:>11.4g}"
                f"{n['volume']:>10.4g}{e['sensitivity']:>10.4g}{n['sensitivity']:>8.4g}{reach}{ovr}{opp}"
            )
        for tip, e in d["tips"].items():
            parts = []
            for name, kind, (lo, hi), n in zip(e["joints"], e["joint_types"], e["ranges"], e["samples"]):
                unit = "" if kind == "prismatic" else " deg"
                parts.append(f"{name} [{lo:g}, {hi:g}]{unit} x{n}")
            for j, c in e["mimic"].items():
                parts.append(f"{j} = {c['multiplier']:g} * {c['joint']} + {c['offset']:g}")
            for j, v in e["held"].items():
                parts.append(f"{j} held at {v:g} deg")
            if "pad_normal" in e:
                parts.append("pad normal (" + ", ".join(f"{x:.4g}" for x in e["pad_normal"]) + ")")
            lines.append(f"{tip} ({e['manipulability_measure']}): " + ", ".join(parts))
        return "\n".join(line.rstrip() for line in lines) + "\n"


def hand_chains(
    hand: HandModel,
    tips: Sequence[str],
    *,
    thumb: str | None = None,
    base: str | None = None,
    hold: Mapping[str, float] | None = None,
    ranges: Mapping[str, tuple[float, float]] | None = None,
    tip_offsets: Mapping[str, Sequence[float]] | None = None,
    pad_normals: Mapping[str, Sequence[float] | str] | None = None,
) -> dict[str, Chain]:
    """The chain of every tip (and of the thumb), each named after its tip frame; see :func:`evaluate_hand`."""
    names = [tips] if isinstance(tips, str) else list(dict.fromkeys(tips))
    if not names:
        raise InvalidParameterError("at least one tip frame is needed")
    if thumb is not None and thumb not in names:
        names.append(thumb)
    offsets = dict(tip_offsets or {})
    for frame in offsets:
        if frame not in names:
            raise InvalidParameterError(f"tip offset given for frame {frame!r}, which is not a tip {names}")
    normals = dict(pad_normals or {})
    for frame in normals:
        if frame not in names:
            raise InvalidParameterError(
                f"pad normal given for frame {frame!r}, which is not a tip {names}",
                name="pad_normal",
                value=frame,
                fix=("pad_normal",),
            )
    return {
        t: hand.make_chain(
            t, t, base=base, hold=hold, ranges=ranges, tip_offset=offsets.get(t), pad_normal=normals.get(t)
        )
        for t in names
    }


def evaluate_hand(
    hand: HandModel,
    tips: Sequence[str],
    *,
    thumb: str | None = None,
    base: str | None = None,
    hold: Mapping[str, float] | None = None,
    ranges: Mapping[str, tuple[float, float]] | None = None,
    tip_offsets: Mapping[str, Sequence[float]] | None = None,
    pad_normals: Mapping[str, Sequence[float] | str] | None = None,
    bins: int = DEFAULT_BINS,
    opposition: float = DEFAULT_OPPOSITION,
    step: float,
    linear_step: float | None = None,
    voxel_size: float | None = None,
    eps: float = VOXEL_EPS,
    engine: str | None = None,
    fit_step: bool = False,
    length: float | None = None,
    max_configurations: int | None = None,
    memory_budget: int | None = None,
) -> HandMetrics:
    """Evaluate the chain of every tip frame of a hand model, and the thumb's overlap with each other tip.

    With pad normals, also each such tip's orientation reachability index and (when
    the thumb has one too) its opposable overlap with the thumb.

    Args:
        hand: The hand model (any source).
        tips: Tip frame names; each tip's chain is evaluated on its own grid.
        thumb: The thumb's tip frame (evaluated too if not among ``tips``); None for no overlaps.
        base: Frame every chain starts from and positions are expressed in (the model root when None).
        hold: ``{joint: value}`` held fixed [rad, or length for prismatic joints].
        ranges: ``{joint: (lower, upper)}`` sampled instead of the limits; continuous joints need one.
        tip_offsets: ``{tip frame: (x, y, z)}``, the tip point in the tip frame.
        pad_normals: ``{tip frame: (x, y, z)}``, the pad normal in the tip frame (need not
            be unit length), or ``"flexion"`` to derive it from the chain's distal joint
            (:func:`hand_design.model.flexion_normal`); tips without one get no orientation metrics.
        bins: Orientation bins K (0: none, so no orientation metrics); see :mod:`hand_design.orientation`.
        opposition: Opposition tolerance theta [rad] (in [0, pi]): pads oppose when their
            normals are at least pi - theta apart.
        step: Joint step of revolute and continuous joints [rad].
        linear_step: Joint step of prismatic joints [model length units].
        voxel_size: Voxel edge [model length units]; None: largest reach / ``VOXELS_PER_REACH``.
        eps: Voxel face tolerance.
        engine: ``"compiled"``, ``"numpy"`` or ``"reference"`` (Pinocchio per configuration);
            by default ``compiled``, or ``numpy`` without numba.
        fit_step: Where a step does not divide a joint's range, sample it evenly with
            the largest step below ``step`` that does, instead of raising.
        length: Characteristic length L; None: mean distance from the base to the tips
            at the mid-range pose.
        max_configurations: Largest grid of any chain (:func:`hand_design.budget.configuration_limit`
            when None).
        memory_budget: Bytes any chain's grid, kinematics and voxels may take
            (:func:`hand_design.budget.memory_budget` when None).

    Raises:
        HandDesignError: On bad input; see :meth:`HandModel.make_chain` and
            :meth:`JointGrid.for_chain` for the subclasses.

    """
    step = check_step(step)
    if linear_step is not None:
        linear_step = check_step(linear_step, "linear step")
    bins = check_bin_count(bins)
    opposition = check_opposition(opposition)
    chains = hand_chains(
        hand, tips, thumb=thumb, base=base, hold=hold, ranges=ranges, tip_offsets=tip_offsets, pad_normals=pad_normals
    )
    names = list(chains)
    grids = {
        t: JointGrid.for_chain(
            c,
            step,
            linear_step=linear_step,
            fit_step=fit_step,
            max_configurations=max_configurations,
            memory_budget=memory_budget,
        )
        for t, c in chains.items()
    }
    reach = {t: chain_reach(hand.model, c) for t, c in chains.items()}
    if voxel_size is None:
        voxel = max(reach.values()) / VOXELS_PER_REACH
        if not (math.isfinite(voxel) and voxel > 0):
            raise InvalidParameterError("cannot size the voxels from the fingertip reach (zero); give a voxel size")
        voxel_source = f"largest reach {max(reach.values()):.6g} / {VOXELS_PER_REACH}"
    else:
        voxel = check_voxel_size(voxel_size)
        voxel_source = "given"
    settings = MetricSettings(
        thumb_step=step, finger_step=step, voxel_size=voxel, eps=eps,
        engine=default_engine() if engine is None else engine,
        max_configurations=configuration_limit(max_configurations), orientation_bins=bins, opposition=opposition,
    )  # fmt: skip
    metrics = {
        t: evaluate_chain(hand, chains[t], settings, grid=grids[t], step=step, memory_budget=memory_budget)
        for t in names
    }
    overlaps: dict[str, float] = {}
    if thumb is not None:
        v = metrics[thumb].voxels
        overlaps = {t: v.intersection_count(metrics[t].voxels) * voxel**3 for t in names if t != thumb}
    reachability = {t: m.reachability_index for t, m in metrics.items() if m.voxels.orientations is not None}
    opposable: dict[str, float] = {}
    if thumb is not None and thumb in reachability:
        opp = opposing_masks(bins, opposition)
        tv = metrics[thumb].voxels
        opposable = {
            t: opposable_count(tv, metrics[t].voxels, opp) * voxel**3 for t in names if t != thumb and t in reachability
        }
    if length is None:
        pose = hand.pose("mid")
        ln = float(np.mean([np.linalg.norm(hand.tip_position(c, pose)) for c in chains.values()]))
        length_source = "mean base-to-tip distance at mid-range"
    else:
        ln = float(length)
        length_source = "given"
    if not (math.isfinite(ln) and ln > 0):
        raise InvalidParameterError(f"characteristic length {ln!r} must be a finite number > 0")
    warnings = []
    if bins == 0 and any(c.pad_normal is not None for c in chains.values()):
        warnings.append("pad normals given with 0 orientation bins: no reachability or opposable overlap")
    for t, m in metrics.items():
        if m.rank < 3:
            warnings.append(
                f"tip {t!r}: the workspace is a {DIMENSION_NAMES[m.rank]} (Jacobian rank {m.rank}); its 'volume' "
                f"counts the voxels the {DIMENSION_NAMES[m.rank]} passes through, and W is the {m.measure}"
            )
        moved = step_displacement(hand.model, chains[t], step, linear_step)
        if moved > voxel:
            suggested = math.degrees(step) * voxel / moved
            warnings.append(
                f"tip {t!r}: one joint step moves the tip up to {moved:.3g} (> voxel {voxel:.3g}); "
                f"a step of at most {suggested:.2g} deg keeps it within one voxel"
            )
    return HandMetrics(
        chains=metrics,
        definitions=chains,
        thumb=thumb,
        overlaps=overlaps,
        samples={t: g.shape for t, g in grids.items()},
        step=step,
        linear_step=linear_step,
        voxel_size=voxel,
        voxel_source=voxel_source,
        reach=reach,
        length=ln,
        length_source=length_source,
        engine=settings.engine,
        warnings=tuple(warnings),
        reachability=reachability,
        opposable=opposable,
        bins=bins,
        opposition=opposition,
    )
