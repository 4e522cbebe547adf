"""The paper's resolution procedure for any hand model: workspace volume over joint steps and voxel sizes.

For each tip's chain, each joint step of :data:`STEPS_DEG` and each voxel size
(the largest fingertip reach times :data:`VOXEL_FRACTIONS`, the paper's 0.05,
0.025, 0.01 and 0.005 of a hand length), the workspace volume; per chain and
voxel size, the chosen step is the coarsest whose volume is within 2% of the
next finer step's (:func:`~hand_design.study.resolution.choose`). Steps
that do not divide a range are fitted to it; grids over ``max_configurations``
are skipped and reported.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

from ..hand_metrics import chain_reach
from ..model import HandModel
from ..sampling import Sampling
from ..spec import HandSpec
from .resolution import choose, sweep_volumes

#: Joint steps of the study [deg].
STEPS_DEG: tuple[float, ...] = (30, 15, 10, 6, 5, 3, 2)
#: Voxel sizes of the study, as fractions of the largest fingertip reach.
VOXEL_FRACTIONS: tuple[float, ...] = (1 / 20, 1 / 40, 1 / 100, 1 / 200)
#: Largest grid evaluated by the study.
STUDY_MAX_CONFIGURATIONS = 5 * 10**7


@dataclass(frozen=True)
class ModelResolution:
    """Volumes ``{tip: {voxel size: {step [rad]: volume}}}``, the chosen steps and the skipped grids."""

    volumes: dict[str, dict[float, dict[float, float]]]
    chosen: dict[str, dict[float, tuple[float, bool, float]]]
    skipped: dict[str, list[float]]
    tolerance: float

    def as_dict(self) -> dict:
        """JSON-ready rows (steps in degrees) and choices."""
        rows = [
            {"tip": t, "voxel_size": v, "joint_step_deg": round(math.degrees(s), 9), "volume": vol}
            for t, by_size in self.volumes.items()
            for v, by_step in by_size.items()
            for s, vol in by_step.items()
        ]
        chosen = [
            {
                "tip": t,
                "voxel_size": v,
                "joint_step_deg": round(math.degrees(s), 9),
                "converged": ok,
                "change": None if math.isnan(ch) else ch,
            }
            for t, by_size in self.chosen.items()
            for v, (s, ok, ch) in by_size.items()
        ]
        skipped = {t: [round(math.degrees(s), 9) for s in steps] for t, steps in self.skipped.items() if steps}
        return {"tolerance": self.tolerance, "rows": rows, "chosen": chosen, "skipped_steps_deg": skipped}

    def table(self) -> str:
        """Plain text: one line per tip and voxel size with the volume at each step, then the chosen step."""
        lines = [f"resolution study: chosen step = coarsest within {self.tolerance:.0%} of the next finer step"]
        for t, by_size in self.volumes.items():
            for v, by_step in by_size.items():
                vols = "  ".join(f"{math.degrees(s):g}deg:{vol:.4g}" for s, vol in by_step.items())
                s, ok, _ = self.chosen[t][v]
                mark = f"{math.degrees(s):g} deg" + ("" if ok else " (not converged)")
                lines.append(f"{t} voxel {v:.4g}: {vols}  -> {mark}")
            if self.skipped.get(t):
                lines.append(
                    f"{t}: skipped (grid too large): " + ", ".join(f"{math.degrees(s):g}" for s in self.skipped[t])
                )
        return "\n".join(lines) + "\n"


def model_resolution(
    hand: HandModel,
    spec: HandSpec,
    sampling: Sampling | None = None,
    *,
    steps_deg: Sequence[float] = STEPS_DEG,
    tolerance: float = 0.02,
    max_configurations: int = STUDY_MAX_CONFIGURATIONS,
) -> ModelResolution:
    """Run the resolution procedure on every chain of ``spec`` (the sampling's step and voxel edge are swept).

    Of ``sampling`` the linear step and eps are used (every step is fitted to its ranges; a grid over
    ``max_configurations`` is skipped). The procedure is :func:`~hand_design.study.resolution.sweep_volumes`,
    the paper's. The study is of workspace volumes: pad normals are checked (the chains are built) but
    bin no voxels.
    """
    sampling = replace(
        Sampling() if sampling is None else sampling, fit_step=True, max_configurations=max_configurations
    )
    chains = spec.build(hand)
    hand.chains.update(chains)
    names = list(chains)
    reach = max(chain_reach(hand.model, hand.chain(t)) for t in names)
    sizes = [reach * f for f in VOXEL_FRACTIONS]
    steps = [math.radians(deg) for deg in steps_deg]
    rows, skipped = sweep_volumes(hand, names, steps, sizes, sampling, skip_too_large=True)
    volumes: dict[str, dict[float, dict[float, float]]] = {t: {v: {} for v in sizes} for t in names}
    for r in rows:
        volumes[r.chain][r.voxel_size][r.joint_step] = r.volume
    chosen: dict[str, dict[float, tuple[float, bool, float]]] = {t: {} for t in names}
    for c in choose(rows, tolerance):
        chosen[c.chain][c.voxel_size] = (c.joint_step, c.converged, c.change)
    return ModelResolution(volumes, chosen, skipped, tolerance)
