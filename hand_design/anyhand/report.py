"""The potential-dexterity report of a URDF (:class:`URDFReport`) and the function that computes it.

:func:`evaluate_urdf` evaluates the chain of every tip frame on its own joint
grid and the thumb's workspace overlap with every other tip; the report renders
as JSON-ready data (:meth:`URDFReport.as_dict`) or a plain-text table
(:meth:`URDFReport.table`).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from ..exceptions import InvalidParameterError
from ..grid import MAX_CONFIGURATIONS, check_step
from ..metrics import ChainMetrics, MetricSettings
from ..voxels import VOXEL_EPS
from .hand import URDFHand


def _rounded(x: float) -> float:
    return float(f"{x:.12g}")


@dataclass(frozen=True)
class URDFReport:
    """Potential-dexterity metrics of the chains of a URDF.

    Attributes:
        chains: ``{tip frame: metrics}``; voxels in the URDF's root frame, lengths
            in its units, ``lengths`` empty.
        thumb: The thumb's tip frame, or None.
        overlaps: ``{tip: |V_thumb ∩ V_tip| voxel_size^3}`` for every tip but the
            thumb; empty without a thumb.
        joints: ``{tip: sampled joint names, in grid order}``.
        kinds: ``{tip: "revolute" | "continuous" | "prismatic" per sampled joint}``.
        ranges: ``{tip: ((lower, upper) per sampled joint)}`` [rad, or length for prismatic].
        samples: ``{tip: number of samples per sampled joint}``.
        mimic: ``{tip: {mimic joint on the path: (driving joint, scale, offset)}}``.
        step: Joint step [rad].
        linear_step: Prismatic joint step [length], or None.
        voxel_size: Voxel edge [length].
        engine: ``"batched"`` or ``"reference"``.

    """

    chains: dict[str, ChainMetrics]
    thumb: str | None
    overlaps: dict[str, float]
    joints: dict[str, tuple[str, ...]]
    kinds: dict[str, tuple[str, ...]] = field(default_factory=dict)
    ranges: dict[str, tuple[tuple[float, float], ...]] = field(default_factory=dict)
    samples: dict[str, tuple[int, ...]] = field(default_factory=dict)
    mimic: dict[str, dict[str, tuple[str, float, float]]] = field(default_factory=dict)
    step: float = math.radians(10)
    linear_step: float | None = None
    voxel_size: float = 0.05
    engine: str = "batched"

    def as_dict(self) -> dict:
        """JSON-ready data.

        Returns:
            ``{"thumb", "joint_step_deg", "linear_step", "voxel_size", "engine", "tips"}``;
            ``tips`` maps each tip to ``joints``, ``joint_types``, ``ranges`` (degrees
            for revolute and continuous joints, URDF units for prismatic ones),
            ``samples``, ``mimic``, ``configurations``, ``manipulability``,
            ``voxels`` (count), ``volume``, ``sensitivity`` and, for every tip but
            the thumb when there is one, ``overlap``.

        """
        tips: dict[str, dict] = {}
        for tip, m in self.chains.items():
            kinds = self.kinds.get(tip, ("revolute",) * len(self.joints[tip]))
            ranges = [
                [lo, hi] if kind == "prismatic" else [_rounded(math.degrees(lo)), _rounded(math.degrees(hi))]
                for (lo, hi), kind in zip(self.ranges.get(tip, ()), kinds)
            ]
            entry: dict[str, object] = {
                "joints": list(self.joints[tip]),
                "joint_types": list(kinds),
                "ranges": ranges,
                "samples": list(self.samples.get(tip, ())),
                "mimic": {
                    j: {"joint": d, "multiplier": s, "offset": o} for j, (d, s, o) in self.mimic.get(tip, {}).items()
                },
                "configurations": m.n_configurations,
                "manipulability": m.manipulability,
                "voxels": m.voxels.count,
                "volume": m.volume,
                "sensitivity": m.sensitivity,
            }
            if tip in self.overlaps:
                entry["overlap"] = self.overlaps[tip]
            tips[tip] = entry
        return {
            "thumb": self.thumb,
            "joint_step_deg": _rounded(math.degrees(self.step)),
            "linear_step": self.linear_step,
            "voxel_size": self.voxel_size,
            "engine": self.engine,
            "tips": tips,
        }

    def table(self) -> str:
        """A plain-text table of the report (one row per tip, then each tip's joints)."""
        d = self.as_dict()
        thumb = f", thumb {self.thumb}" if self.thumb else ""
        lines = [f"joint step {d['joint_step_deg']:g} deg, voxel size {self.voxel_size:g}, engine {self.engine}{thumb}"]
        width = max(8, *(len(t) for t in d["tips"])) + 2
        lines.append(
            f"{'tip':<{width}}{'joints':>7}{'configs':>11}{'W':>14}{'voxels':>8}{'volume':>13}{'s':>10}{'overlap':>13}"
        )
        for tip, e in d["tips"].items():
            ovr = f"{e['overlap']:13.6g}" if "overlap" in e else f"{'':13}"
            lines.append(
                f"{tip:<{width}}{len(e['joints']):>7}{e['configurations']:>11}{e['manipulability']:>14.6g}"
                f"{e['voxels']:>8}{e['volume']:>13.6g}{e['sensitivity']:>10.5g}{ovr}"
            )
        for tip, e in d["tips"].items():
            parts = []
            for name, kind, (lo, hi), n in zip(e["joints"], e["joint_types"], e["ranges"], e["samples"]):
                unit = "" if kind == "prismatic" else " deg"
                parts.append(f"{name} [{lo:g}, {hi:g}]{unit} x{n}")
            for j, c in e["mimic"].items():
                parts.append(f"{j} = {c['multiplier']:g} * {c['joint']} + {c['offset']:g}")
            lines.append(f"{tip}: " + ", ".join(parts))
        return "\n".join(line.rstrip() for line in lines) + "\n"


def evaluate_urdf(
    urdf: str | os.PathLike[str],
    tips: Sequence[str],
    *,
    thumb: str | None = None,
    step: float,
    voxel_size: float = 0.05,
    eps: float = VOXEL_EPS,
    ranges: Mapping[str, tuple[float, float]] | None = None,
    engine: str = "batched",
    linear_step: float | None = None,
    fit_step: bool = False,
    max_configurations: int = MAX_CONFIGURATIONS,
) -> URDFReport:
    """Evaluate the chain of every tip frame of a URDF, and the thumb's overlap with each other tip.

    Args:
        urdf: URDF text (a ``str``), or the path of a URDF file (a path object).
        tips: Tip frame names; each tip's chain is evaluated on its own grid.
        thumb: The thumb's tip frame (evaluated too if not among ``tips``); None for no overlaps.
        step: Joint step of revolute and continuous joints [rad].
        voxel_size: Voxel edge [URDF length units].
        eps: Voxel face tolerance.
        ranges: ``{joint: (lower, upper)}`` overriding the URDF limits [rad, or
            URDF units for prismatic joints]; continuous joints need one.
        engine: ``"batched"`` or ``"reference"`` (Pinocchio per configuration).
        linear_step: Joint step of prismatic joints [URDF units]; needed when a chain has one.
        fit_step: Where a step does not divide a joint's range, sample it evenly with
            the largest step below ``step`` that does, instead of raising.
        max_configurations: Largest grid of any chain.

    Returns:
        The report.

    Raises:
        HandDesignError: On bad input; see :class:`URDFHand` and :meth:`URDFHand.grid`
            for the subclasses (plus :class:`InvalidStepError`,
            :class:`~hand_design.exceptions.InvalidVoxelSizeError` and
            :class:`~hand_design.exceptions.UnknownChoiceError` for the engine).

    """
    step = check_step(step)
    if linear_step is not None:
        linear_step = check_step(linear_step, "linear step")
    settings = MetricSettings(
        thumb_step=step,
        finger_step=step,
        voxel_size=voxel_size,
        eps=eps,
        engine=engine,
        max_configurations=max_configurations,
    )
    if isinstance(tips, str):
        tips = [tips]
    names = list(dict.fromkeys(tips))
    if not names:
        raise InvalidParameterError("at least one tip frame is needed")
    if thumb is not None and thumb not in names:
        names.append(thumb)
    hand = URDFHand(urdf, names, ranges=ranges)
    grids = {
        t: hand.grid(t, step, linear_step=linear_step, fit_step=fit_step, max_configurations=max_configurations)
        for t in names
    }
    chains = {t: hand.evaluate(t, grids[t], settings, step=step) for t in names}
    overlaps: dict[str, float] = {}
    if thumb is not None:
        v = chains[thumb]
        overlaps = {
            t: v.voxels.intersection_count(chains[t].voxels) * settings.voxel_size**3 for t in names if t != thumb
        }
    return URDFReport(
        chains=chains,
        thumb=thumb,
        overlaps=overlaps,
        joints={t: hand.chains[t].joints for t in names},
        kinds={t: hand.chains[t].kinds for t in names},
        ranges={t: tuple(zip(hand.chains[t].lower, hand.chains[t].upper)) for t in names},
        samples={t: grids[t].shape for t in names},
        mimic={t: hand.chains[t].mimic() for t in names},
        step=step,
        linear_step=linear_step,
        voxel_size=settings.voxel_size,
        engine=settings.engine,
    )
