"""How a hand is sampled and measured: the one settings value of every evaluation."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace

from .collisions import check_collisions
from .engines import check_engine
from .exceptions import InvalidParameterError
from .grid import check_step
from .orientation import DEFAULT_BINS, DEFAULT_OPPOSITION, check_bins, check_opposition
from .voxels import VOXEL_EPS, check_voxel_size

#: Default voxel edge of a model = largest fingertip reach / this.
VOXELS_PER_REACH = 40

#: Range of a characteristic length (model units): its cube divides volumes, so it stays far from under/overflow.
LENGTH_RANGE = (1e-9, 1e9)


def check_length(value: object, what: str, hint: str = "") -> float:
    """``value`` as a float, or InvalidParameterError naming ``what`` and :data:`LENGTH_RANGE` (``hint``: a fix)."""
    lo, hi = LENGTH_RANGE
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and lo <= value <= hi  # False for NaN
    if not ok:
        raise InvalidParameterError(f"{what} {value!r} must be a number in [{lo:g}, {hi:g}]{hint}", name="length")
    return float(value)  # type: ignore[arg-type]


@dataclass(frozen=True)
class Sampling:
    """How chains are sampled and measured (angles in radians, lengths in the model's units).

    ``steps`` overrides ``step`` for some chains; ``voxel_size`` None: the largest fingertip reach /
    ``voxels_per_reach``; ``engine`` None: the default engine; pads oppose when their normals are at least
    pi - ``opposition`` apart; ``fit_step``: sample a range the step does not divide with the largest step below
    that does; ``sensitivity_hold``: the non-flexion joints' value on the sensitivity grid;
    ``first_joint_invariance``: W with a chain's first joint held where it only turns the chain rigidly;
    ``length`` None: the mean base-to-tip distance at the mid-range pose; ``collisions``: what a configuration must
    not collide with to count (:data:`~hand_design.collisions.COLLISIONS`).

    Raises:
        InvalidParameterError: A value is out of its range (the message names it).

    """

    step: float = math.radians(10)
    steps: Mapping[str, float] = field(default_factory=dict)
    linear_step: float | None = None
    voxel_size: float | None = None
    voxels_per_reach: float = VOXELS_PER_REACH
    eps: float = VOXEL_EPS
    engine: str | None = None
    bins: int = DEFAULT_BINS
    opposition: float = DEFAULT_OPPOSITION
    fit_step: bool = False
    sensitivity_hold: float = 0.0
    first_joint_invariance: bool = True
    length: float | None = None
    max_configurations: int | None = None
    memory_budget: int | None = None
    collisions: str = "none"

    def __post_init__(self) -> None:
        check_step(self.step)
        check_collisions(self.collisions)
        for chain, s in self.steps.items():
            check_step(s, f"joint step of chain {chain!r}")
        if self.linear_step is not None:
            check_step(self.linear_step, "linear step")
        if self.voxel_size is not None:
            check_voxel_size(self.voxel_size)
        if not (isinstance(self.voxels_per_reach, (int, float)) and math.isfinite(self.voxels_per_reach)) or not (
            1 <= self.voxels_per_reach <= 10_000
        ):
            raise InvalidParameterError(
                f"voxels per reach {self.voxels_per_reach!r} must be a number in [1, 10000]", name="voxels_per_reach"
            )
        if not (math.isfinite(self.eps) and 0 <= self.eps < 0.5):
            raise InvalidParameterError(f"voxel eps {self.eps!r} must be a finite number in [0, 0.5)", name="eps")
        if self.engine is not None:
            check_engine(self.engine)
        if self.bins != 0:
            check_bins(self.bins)
        check_opposition(self.opposition)
        if not math.isfinite(self.sensitivity_hold):
            raise InvalidParameterError(f"sensitivity_hold {self.sensitivity_hold!r} must be finite")
        if self.length is not None:
            check_length(self.length, "characteristic length")

    def step_for(self, chain: str) -> float:
        """Joint step [rad] of chain ``chain``."""
        return self.steps.get(chain, self.step)

    @classmethod
    def paper(
        cls, *, thumb_step: float = math.radians(5), finger_step: float = math.radians(3), **changes: object
    ) -> Sampling:
        """The paper's sampling: ``thumb_step`` 5 deg, ``finger_step`` 3 deg, voxel 0.05, with ``changes`` over it."""
        fingers = {f: finger_step for f in ("index", "middle", "ring", "little")}
        base = cls(step=finger_step, steps={"thumb": thumb_step, **fingers}, voxel_size=0.05)
        return replace(base, **changes)  # type: ignore[arg-type]
