"""Joint grids (SPEC section 3): each joint sampled q_k = q_min + k * step, both ends included.

Steps and ranges are radians here; the CLI and configuration layer convert degrees.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .exceptions import GridTooLargeError, InvalidStepError, StepDivisionError
from .model import Chain

#: Relative tolerance on ``(upper - lower) / step`` being a whole number.
DIVISION_TOLERANCE = 1e-9
#: Largest grid (configurations) accepted by default: about an hour of batched evaluation.
MAX_CONFIGURATIONS = 2**34


def check_step(value: object, what: str = "joint step") -> float:
    """Return ``value`` as a float, or raise :class:`InvalidStepError` unless finite and > 0."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise InvalidStepError(what, value)
    v = float(value)
    if not math.isfinite(v) or v <= 0:
        raise InvalidStepError(what, value)
    return v


def sample_range(lower: float, upper: float, step: float, *, joint: str = "joint") -> np.ndarray:
    """Samples ``lower + k * step``, ``k = 0 .. n-1``, with ``lower + (n-1) * step == upper``.

    Args:
        lower: Lower limit [rad].
        upper: Upper limit [rad].
        step: Step [rad].
        joint: Joint name for error messages.

    Raises:
        InvalidStepError: ``step`` is not a finite positive number.
        StepDivisionError: ``step`` does not divide ``upper - lower``.
    """
    step = check_step(step)
    span = upper - lower
    ratio = span / step
    k = round(ratio)
    if abs(ratio - k) > DIVISION_TOLERANCE * max(1.0, abs(ratio)) or k < 0:
        raise StepDivisionError(joint, math.degrees(lower), math.degrees(upper), math.degrees(step))
    values = lower + np.arange(k + 1, dtype=np.float64) * step
    values.setflags(write=False)
    return values


@dataclass(frozen=True)
class JointGrid:
    """Cartesian product of per-joint samples, in chain order.

    Attributes:
        values: One read-only array of samples [rad] per joint.
    """

    values: tuple[np.ndarray, ...]

    @classmethod
    def for_chain(
        cls,
        chain: Chain,
        step: float,
        *,
        only: Sequence[bool] | None = None,
        hold: float = 0.0,
        max_configurations: int = MAX_CONFIGURATIONS,
    ) -> JointGrid:
        """Grid over a chain's joint limits.

        Args:
            chain: The chain.
            step: Joint step [rad].
            only: If given, sample only the joints where it is True and hold the others at ``hold``.
            hold: Value [rad] of the joints not sampled.
            max_configurations: Raise :class:`GridTooLargeError` above this many configurations.
        """
        mask = [True] * chain.dof if only is None else list(only)
        values = []
        for name, lo, hi, sampled in zip(chain.joint_names, chain.lower, chain.upper, mask):
            if sampled:
                values.append(sample_range(lo, hi, step, joint=name))
            else:
                held = np.array([hold], dtype=np.float64)
                held.setflags(write=False)
                values.append(held)
        grid = cls(tuple(values))
        grid.check_size(max_configurations)
        return grid

    @property
    def shape(self) -> tuple[int, ...]:
        """Number of samples of each joint."""
        return tuple(len(v) for v in self.values)

    @property
    def size(self) -> int:
        """Number of configurations."""
        return math.prod(self.shape)

    def check_size(self, max_configurations: int = MAX_CONFIGURATIONS) -> None:
        """Raise :class:`GridTooLargeError` when the grid exceeds ``max_configurations``."""
        if self.size > max_configurations:
            shape = " x ".join(map(str, self.shape))
            raise GridTooLargeError(
                f"joint grid {shape} = {self.size:,} configurations exceeds the limit of "
                f"{max_configurations:,} (estimated {self.size * 3 * 8 / 2**30:,.1f} GiB of positions, "
                f"about {self.size / 5e7 / 3600:,.1f} h of evaluation); use a coarser step"
            )

    def configurations(self, indices: np.ndarray) -> np.ndarray:
        """Joint values (B, m) [rad] at grid multi-indices ``indices`` (B, m)."""
        indices = np.asarray(indices)
        return np.stack([v[indices[:, j]] for j, v in enumerate(self.values)], axis=1)

    def unravel(self, flat: np.ndarray) -> np.ndarray:
        """Multi-indices (B, m) of C-order flat indices ``flat`` (B,)."""
        return np.stack(np.unravel_index(np.asarray(flat), self.shape), axis=1)
