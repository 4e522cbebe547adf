"""Joint grids (docs/method.md, "Sampling"): each joint sampled q_k = q_min + k * step, both ends included.

Steps and ranges are radians here; the CLI and configuration layer convert degrees.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .chain import Chain
from .exceptions import GridError, GridTooLargeError, InvalidParameterError
from .params import invalid_range

#: Relative tolerance on ``(upper - lower) / step`` being a whole number.
DIVISION_TOLERANCE = 1e-9
#: Looser tolerance for limits written with few digits (URDF limits in radians such as 2.0943951 = 119.99999986
#: deg): within it the range is sampled evenly from end to end (``numpy.linspace``).
LIMIT_DIGITS_TOLERANCE = 1e-6
#: Largest grid (configurations) accepted by default: about an hour of evaluation with the numpy engine.
MAX_CONFIGURATIONS = 2**34


def check_positive(value: object, what: str) -> float:
    """Return ``value`` as a float, or raise :class:`GridError` unless it is a finite number > 0.

    The one check of a step or a size (joint steps, voxel sizes, linear steps).
    """
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise GridError(f"{what} {value!r} must be a finite number > 0", name=what, value=value)
    v = float(value)
    if not math.isfinite(v) or v <= 0:
        raise GridError(f"{what} {value!r} must be a finite number > 0", name=what, value=value)
    return v


def check_step(value: object, what: str = "joint step") -> float:
    """Return ``value`` as a float, or raise :class:`GridError` unless finite and > 0."""
    return check_positive(value, what)


def _division_error(joint: str, lower: float, upper: float, step: float, *, fit: bool) -> GridError:
    lo, hi, st = math.degrees(lower), math.degrees(upper), math.degrees(step)
    span = hi - lo
    message = (
        f"joint step {st:g} deg does not divide the range of {joint} [{lo:g}, {hi:g}] deg (span {span:g} deg); "
        f"use a step that divides {span:g}"
    )
    if fit:
        message += (
            f", give {joint} a range, or sample every such joint with the largest step below the requested "
            "one that divides its range (fit_step=True)"
        )
    return GridError(message, name=joint, value=step, fix=("ranges", "fit_step") if fit else ())


def sample_count(lower: float, upper: float, step: float, *, joint: str = "joint") -> int:
    """Number of samples of :func:`sample_range`, checking that ``step`` divides the range."""
    step = check_step(step)
    ratio = (upper - lower) / step
    k = round(ratio) if math.isfinite(ratio) else -1
    if k < 0 or abs(ratio - k) > LIMIT_DIGITS_TOLERANCE * max(1.0, abs(ratio)):
        raise _division_error(joint, lower, upper, step, fit=False)
    return k + 1


def sample_range(lower: float, upper: float, step: float, *, joint: str = "joint") -> np.ndarray:
    """Samples ``lower + k * step``, ``k = 0 .. n-1``, with ``lower + (n-1) * step == upper``.

    Args:
        lower: Lower limit [rad].
        upper: Upper limit [rad].
        step: Step [rad].
        joint: Joint name for error messages.

    Raises:
        GridError: ``step`` is not a finite positive number.
        GridError: ``step`` does not divide ``upper - lower``.

    """
    n = sample_count(lower, upper, step, joint=joint)
    ratio = (upper - lower) / check_step(step)
    if abs(ratio - (n - 1)) <= DIVISION_TOLERANCE * max(1.0, abs(ratio)):
        values = lower + np.arange(n, dtype=np.float64) * step
    else:
        values = np.linspace(lower, upper, n)
    values.setflags(write=False)
    return values


def _check_size(shape: tuple[int, ...], max_configurations: int, names: Sequence[str] | None = None) -> None:
    size = math.prod(shape)
    if size > max_configurations:
        dims = " x ".join(map(str, shape))
        hint = "use a coarser step"
        if names is not None and len(names) == len(shape):
            most = sorted(zip(shape, names), key=lambda t: -t[0])[:3]
            joints = ", ".join(f"{n} ({c} samples)" for c, n in most)
            hint = (
                f"the joints with the most samples are {joints}; hold joints at fixed values "
                "(hold=), evaluate from a frame nearer the tips (base=), or use a coarser step"
            )
        raise GridTooLargeError(
            f"joint grid {dims} = {size:.3g} configurations exceeds the limit of {max_configurations:.3g} "
            f"(positions alone would be {size * 24 / 2**30:.3g} GiB; about {size / 4e7 / 3600:.3g} h "
            f"of streamed evaluation); {hint}",
            value=size,
            fix=("hold", "base", "step") if names is not None else ("step",),
        )


def check_grid_size(shape: Sequence[int], max_configurations: int = MAX_CONFIGURATIONS) -> None:
    """Raise :class:`GridTooLargeError` when a grid of ``shape`` exceeds ``max_configurations``.

    Call it with the sample counts before allocating the samples.
    """
    _check_size(tuple(int(n) for n in shape), max_configurations)


def _fitted_count(name: str, lo: float, hi: float, step: float, fit: bool | None, kind: str) -> int:
    """Samples of a joint's range at ``step``; with ``fit``, of the largest step below it that divides the range."""
    try:
        return sample_count(lo, hi, step, joint=name)
    except GridError:
        if fit:
            return math.ceil((hi - lo) / step) + 1
        if fit is None:
            raise
        if kind == "prismatic":
            raise InvalidParameterError(
                f"linear step {step:g} does not divide the range of prismatic joint {name!r} "
                f"[{lo:g}, {hi:g}] (span {hi - lo:g}); use a step that divides it, give a range, "
                "or fit the step (fit_step=True)",
                name=name,
                value=step,
                fix=("linear_step", "ranges", "fit_step"),
            ) from None
        raise _division_error(name, lo, hi, step, fit=True) from None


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
        linear_step: float | None = None,
        fit_step: bool | None = None,
        max_configurations: int = MAX_CONFIGURATIONS,
    ) -> JointGrid:
        """Grid over a chain's joint ranges.

        Args:
            chain: The chain.
            step: Step of revolute and continuous joints [rad].
            only: If given, sample only the joints where it is True and hold the others at ``hold``.
            hold: Value [rad] of the joints not sampled.
            linear_step: Step of prismatic joints [length]; needed when the chain has one.
            fit_step: Where a step does not divide a range, sample the range evenly with
                the largest step below it that does, instead of raising (None: raise,
                without suggesting it).
            max_configurations: Raise :class:`GridTooLargeError` above this many configurations.

        Raises:
            InvalidParameterError: A sampled joint has no finite range (continuous).
            InvalidParameterError: The chain has a prismatic joint and ``linear_step`` is None.
            GridError: A step does not divide a range and ``fit_step`` is False.
            GridTooLargeError: The grid exceeds ``max_configurations`` (checked before allocating).

        """
        step = check_step(step)
        mask = [True] * chain.dof if only is None else list(only)
        steps = []
        for name, lo, hi, sampled, kind in zip(chain.joint_names, chain.lower, chain.upper, mask, chain.kinds):
            if sampled and not (math.isfinite(lo) and math.isfinite(hi)):
                raise invalid_range(f"{name} (continuous: give it a range)", lo, hi)
            if kind != "prismatic":
                steps.append(step)
            elif not sampled:
                steps.append(step)
            elif linear_step is None:
                raise InvalidParameterError(
                    f"prismatic joint {name!r} needs a linear step in the model's length units (linear_step=)",
                    name=name,
                    fix=("linear_step",),
                )
            else:
                steps.append(check_step(linear_step, "linear step"))
        counts = [
            _fitted_count(name, lo, hi, st, fit_step, kind) if sampled else 1
            for name, lo, hi, st, sampled, kind in zip(
                chain.joint_names, chain.lower, chain.upper, steps, mask, chain.kinds
            )
        ]
        _check_size(tuple(counts), max_configurations, chain.joint_names)
        values = []
        for name, lo, hi, st, n, sampled in zip(chain.joint_names, chain.lower, chain.upper, steps, counts, mask):
            if not sampled:
                held = np.array([hold], dtype=np.float64)
                held.setflags(write=False)
                values.append(held)
                continue
            try:
                values.append(sample_range(lo, hi, st, joint=name))
            except GridError:
                v = np.linspace(lo, hi, n)
                v.setflags(write=False)
                values.append(v)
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
