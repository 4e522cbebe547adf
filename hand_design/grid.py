"""Joint grids (docs/method.md, "Sampling"): each joint sampled q_k = q_min + k * step, both ends included.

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


def sample_count(lower: float, upper: float, step: float, *, joint: str = "joint") -> int:
    """Number of samples of :func:`sample_range`, checking that ``step`` divides the range."""
    step = check_step(step)
    ratio = (upper - lower) / step
    k = round(ratio) if math.isfinite(ratio) else -1
    if k < 0 or abs(ratio - k) > DIVISION_TOLERANCE * max(1.0, abs(ratio)):
        raise StepDivisionError(joint, math.degrees(lower), math.degrees(upper), math.degrees(step))
    return k + 1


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
    n = sample_count(lower, upper, step, joint=joint)
    values = lower + np.arange(n, dtype=np.float64) * check_step(step)
    values.setflags(write=False)
    return values


def _check_size(shape: tuple[int, ...], max_configurations: int) -> None:
    size = math.prod(shape)
    if size > max_configurations:
        dims = " x ".join(map(str, shape))
        raise GridTooLargeError(
            f"joint grid {dims} = {size:.3g} configurations exceeds the limit of {max_configurations:.3g} "
            f"(positions alone would be {size * 24 / 2**30:.3g} GiB; about {size / 4e7 / 3600:.3g} h "
            "of streamed evaluation); use a coarser step"
        )


def check_grid_size(shape: Sequence[int], max_configurations: int = MAX_CONFIGURATIONS) -> None:
    """Raise :class:`GridTooLargeError` when a grid of ``shape`` exceeds ``max_configurations``.

    Call it with the sample counts before allocating the samples.
    """
    _check_size(tuple(int(n) for n in shape), max_configurations)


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
        from .exceptions import InvalidJointRangeError

        mask = [True] * chain.dof if only is None else list(only)
        for name, lo, hi, sampled in zip(chain.joint_names, chain.lower, chain.upper, mask):
            if sampled and not (math.isfinite(lo) and math.isfinite(hi)):
                raise InvalidJointRangeError(f"{name} (continuous: give it a range)", lo, hi)
        counts = [
            sample_count(lo, hi, step, joint=name) if sampled else 1
            for name, lo, hi, sampled in zip(chain.joint_names, chain.lower, chain.upper, mask)
        ]
        _check_size(tuple(counts), max_configurations)
        values = []
        for name, lo, hi, sampled in zip(chain.joint_names, chain.lower, chain.upper, mask):
            if sampled:
                values.append(sample_range(lo, hi, step, joint=name))
            else:
                held = np.array([hold], dtype=np.float64)
                held.setflags(write=False)
                values.append(held)
        return cls(tuple(values))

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
        _check_size(self.shape, max_configurations)

    def configurations(self, indices: np.ndarray) -> np.ndarray:
        """Joint values (B, m) [rad] at grid multi-indices ``indices`` (B, m)."""
        indices = np.asarray(indices)
        return np.stack([v[indices[:, j]] for j, v in enumerate(self.values)], axis=1)

    def unravel(self, flat: np.ndarray) -> np.ndarray:
        """Multi-indices (B, m) of C-order flat indices ``flat`` (B,)."""
        return np.stack(np.unravel_index(np.asarray(flat), self.shape), axis=1)
