"""Joint grids (docs/method.md, "Sampling"): each joint sampled q_k = q_min + k * step, both ends included."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .budget import (
    GRID_HINT,
    check_kinematics,
    configuration_limit,
    configuration_source,
    format_bytes,
    format_count,
    most_sampled,
)
from .chain import Chain
from .exceptions import GridError, GridTooLargeError, InvalidParameterError
from .params import invalid_range

#: Relative tolerance on ``(upper - lower) / step`` being a whole number.
DIVISION_TOLERANCE = 1e-9
#: Looser tolerance for limits written with few digits (URDF limits in radians such as 2.0943951 = 119.99999986
#: deg): within it the range is sampled evenly from end to end (``numpy.linspace``).
LIMIT_DIGITS_TOLERANCE = 1e-6
#: Absolute tolerance [rad] on a revolute range being a whole number of steps: limits written in radians with few
#: digits (1.5708 for 90 deg) are sampled end to end, with that number of intervals (docs/method.md, "Sampling").
LIMIT_RADIANS_TOLERANCE = 1e-4
#: Smallest joint step, in the unit it is given in (rad, degrees on the command line, model length units for
#: prismatic joints): finer steps give sample counts that are meaningless or not representable (1e-320 rad).
MIN_STEP = 1e-9


def check_positive(value: object, what: str) -> float:
    """Return ``value`` as a float, or raise :class:`GridError` unless it is a finite number > 0 (a step or size)."""
    number = not isinstance(value, bool) and isinstance(value, (int, float, np.floating, np.integer))
    v = float(value) if number else math.nan  # type: ignore[arg-type]
    if not math.isfinite(v) or v <= 0:
        raise GridError(f"{what} {value!r} must be a finite number > 0", name=what, value=value)
    return v


def check_step(value: object, what: str = "joint step") -> float:
    """Return ``value`` as a float, or raise :class:`GridError` unless finite and at least :data:`MIN_STEP`."""
    v = check_positive(value, what)
    if v < MIN_STEP:
        raise GridError(
            f"{what} {value!r} is below the smallest step {MIN_STEP:g}; use a step of at least {MIN_STEP:g}",
            name=what,
            value=value,
            fix=("step",),
        )
    return v


def _tolerance(ratio: float, step: float, *, linear: bool) -> float:
    """Tolerance on ``ratio = span / step`` being whole: relative, and for a revolute joint at least 1e-4 rad."""
    relative = LIMIT_DIGITS_TOLERANCE * max(1.0, abs(ratio))
    return relative if linear else max(relative, min(0.5, LIMIT_RADIANS_TOLERANCE / step))


def _division_error(joint: str, lower: float, upper: float, step: float, *, fit: bool) -> GridError:
    lo, hi, st = math.degrees(lower), math.degrees(upper), math.degrees(step)
    span = hi - lo
    message = (
        f"joint step {st:.10g} deg does not divide the range of {joint} [{lo:.10g}, {hi:.10g}] deg "
        f"(span {span:.10g} deg = {(upper - lower) / step:.8g} steps, not within {LIMIT_RADIANS_TOLERANCE:g} rad of "
        f"a whole number of steps); use a step that divides {span:.10g}"
    )
    if fit:
        message += (
            f", give {joint} a range, or sample every such joint with the largest step below the requested "
            "one that divides its range (fit_step=True)"
        )
    return GridError(message, name=joint, value=step, fix=("ranges", "fit_step") if fit else ())


def _coarse_error(joint: str, lower: float, upper: float, step: float, *, linear: bool, fit: bool) -> GridError:
    """A step larger than a joint's (non-empty) range: an error, since one sample must be asked for (hold=)."""
    fix: tuple[str, ...]
    if linear:
        what, unit, lo, hi = f"linear step {step:g}", "", lower, upper
        name, fix = f"prismatic joint {joint!r}", ("linear_step", "hold")
    else:
        lo, hi = math.degrees(lower), math.degrees(upper)
        what, unit, name, fix = f"joint step {math.degrees(step):.10g} deg", " deg", joint, ("step", "hold")
    message = (
        f"{what} is larger than the range of {name} [{lo:.10g}, {hi:.10g}]{unit} (span {hi - lo:.10g}{unit}); "
        f"use a step of at most {hi - lo:.10g}{unit}, or give {joint} one sample: hold it at a value (hold=) "
        "or give it a zero-width range"
    )
    if fit:
        message += ", or fit the step to the range (fit_step=True: both ends)"
        fix = (*fix, "fit_step")
    return GridError(message, name=joint, value=step, fix=fix)


def sample_count(lower: float, upper: float, step: float, *, joint: str = "joint") -> int:
    """Number of samples ``lower + k * step`` up to ``upper``; ``step`` must divide the range (zero width: one).

    A range within 1e-4 rad of a whole number of steps divides (:data:`LIMIT_RADIANS_TOLERANCE`).

    Raises:
        GridError: ``step`` is no finite number >= :data:`MIN_STEP`, exceeds a non-empty range or does not divide
            it; the range is not finite.
        GridTooLargeError: The count is not representable.

    """
    return _fitted_count(joint, lower, upper, check_step(step), None, "revolute")


def _samples(lower: float, upper: float, step: float, n: int) -> np.ndarray:
    """``n`` read-only samples ``lower + k * step`` (evenly spaced when the step does not divide the range)."""
    ratio = (upper - lower) / step
    if abs(ratio - (n - 1)) <= DIVISION_TOLERANCE * max(1.0, abs(ratio)):
        values = lower + np.arange(n, dtype=np.float64) * step
    else:
        values = np.linspace(lower, upper, n)
    values.setflags(write=False)
    return values


def _hours(configurations: int) -> float | int:
    """Hours of streamed evaluation with the numpy engine (4e7 configurations a second); an int past floats."""
    return configurations / 4e7 / 3600 if configurations < 10**300 else configurations // 144_000_000_000


def check_grid_size(
    shape: Sequence[int], max_configurations: int | None = None, names: Sequence[str] | None = None
) -> None:
    """Raise :class:`GridTooLargeError` when a grid of ``shape`` exceeds ``max_configurations``."""
    shape = tuple(int(n) for n in shape)
    size = math.prod(shape)
    limit = configuration_limit(max_configurations)
    if size > limit:
        dims = " x ".join(map(str, shape)) if len(shape) <= 12 else f"of {len(shape)} joints"
        hint = "use a coarser step"
        if names is not None and len(names) == len(shape):
            hint = f"the joints with the most samples are {most_sampled(shape, names)}; {GRID_HINT}"
        source = configuration_source(max_configurations)
        raise GridTooLargeError(
            f"joint grid {dims} = {format_count(size)} configurations exceeds the limit of {limit:.3g} ({source}; "
            f"positions alone would be {format_bytes(size * 24)}; about {format_count(_hours(size))} h "
            f"of streamed evaluation with the numpy engine); {hint}",
            value=size,
            fix=("hold", "ranges", "base", "step") if names is not None else ("step",),
        )


def _fitted_count(name: str, lo: float, hi: float, step: float, fit: bool | None, kind: str) -> int:
    """Samples of a range at ``step``, checked; with ``fit``, at the largest step below that divides it (too coarse: 2).

    ``fit`` False: the errors suggest fitting; None: they do not.
    """
    span, linear = hi - lo, kind == "prismatic"
    if not math.isfinite(span):
        raise GridError(
            f"the range of {name} [{lo!r}, {hi!r}] is not finite; give it a finite range (ranges=)",
            name=name,
            value=(lo, hi),
            fix=("ranges",),
        )
    ratio = span / step
    if not math.isfinite(ratio):
        raise GridTooLargeError(
            f"the range of {name} [{lo:g}, {hi:g}] at step {step:g} has more samples than can be counted "
            f"({span:g} / {step:g}); give {name} a narrower range (ranges=) or use a coarser step",
            name=name,
            value=step,
            fix=("ranges", "step"),
        )
    tolerance = _tolerance(ratio, step, linear=linear)
    coarse = span > 0 and ratio < 1.0 - tolerance
    if coarse and not fit:
        raise _coarse_error(name, lo, hi, step, linear=linear, fit=fit is False)
    k = round(ratio)
    if not coarse and k >= 0 and abs(ratio - k) <= tolerance:
        return k + 1
    if fit:
        return math.ceil(ratio) + 1
    if linear and fit is not None:
        raise InvalidParameterError(
            f"linear step {step:.10g} does not divide the range of prismatic joint {name!r} "
            f"[{lo:.10g}, {hi:.10g}] (span {hi - lo:.10g}); use a step that divides it, give a range, "
            "or fit the step (fit_step=True)",
            name=name,
            value=step,
            fix=("linear_step", "ranges", "fit_step"),
        )
    raise _division_error(name, lo, hi, step, fit=fit is not None)


@dataclass(frozen=True)
class JointGrid:
    """Cartesian product of per-joint samples, in chain order."""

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
        max_configurations: int | None = None,
        memory_budget: int | None = None,
    ) -> JointGrid:
        """Grid over a chain's joint ranges, at ``step`` [rad] (``linear_step`` for prismatic joints).

        ``only``: sample only the joints where it is True, the others held at ``hold``. ``fit_step``: where a step
        does not divide a range, sample it with the largest step below that does (a step larger than the range: its
        two ends) instead of raising (None: raise, without suggesting it). ``max_configurations`` and
        ``memory_budget`` default to :mod:`hand_design.budget`'s, and are checked before allocating anything.

        Raises:
            InvalidParameterError: A sampled joint has no finite range, or a prismatic one no ``linear_step``.
            GridError: A step is below :data:`MIN_STEP`, or (unless ``fit_step``) too large or not dividing a range.
            GridTooLargeError: The grid exceeds ``max_configurations``, or its kinematics the memory budget.

        """
        step = check_step(step)
        mask = [True] * chain.dof if only is None else list(only)
        steps = []
        joints = list(zip(chain.joint_names, chain.lower, chain.upper, mask, chain.kinds))
        for name, lo, hi, sampled, kind in joints:
            if sampled and not (math.isfinite(lo) and math.isfinite(hi)):
                raise invalid_range(f"{name} (continuous: give it a range)", lo, hi)
            linear = sampled and kind == "prismatic"
            if linear and linear_step is None:
                raise InvalidParameterError(
                    f"prismatic joint {name!r} needs a linear step in the model's length units (linear_step=)",
                    name=name,
                    fix=("linear_step",),
                )
            steps.append(check_step(linear_step, "linear step") if linear else step)
        counts = [
            _fitted_count(name, lo, hi, st, fit_step, kind) if sampled else 1
            for (name, lo, hi, sampled, kind), st in zip(joints, steps)
        ]
        check_grid_size(counts, max_configurations, chain.joint_names)
        check_kinematics(chain, counts, budget=memory_budget)
        held = np.array([hold], dtype=np.float64)
        held.setflags(write=False)
        values = (_samples(lo, hi, st, n) if s else held for (_, lo, hi, s, _), st, n in zip(joints, steps, counts))
        return cls(tuple(values))

    @property
    def shape(self) -> tuple[int, ...]:
        """Number of samples of each joint."""
        return tuple(len(v) for v in self.values)

    @property
    def steps(self) -> tuple[float | None, ...]:
        """The step each joint is sampled at (fitted or not; None for one sample), in the joint's unit."""
        return tuple(float(v[-1] - v[0]) / (len(v) - 1) if len(v) > 1 else None for v in self.values)

    @property
    def size(self) -> int:
        """Number of configurations."""
        return math.prod(self.shape)

    def unravel(self, flat: np.ndarray) -> np.ndarray:
        """Multi-indices (B, m) of C-order flat indices ``flat`` (B,)."""
        return np.stack(np.unravel_index(np.asarray(flat), self.shape), axis=1)
