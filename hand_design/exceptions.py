"""Exceptions of hand_design.

Every error the package raises on bad input derives from :class:`HandDesignError`,
and each subclass names the offending value and what would be valid.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence


def _fmt(values: Iterable[object]) -> str:
    return "(" + ", ".join(repr(v) for v in values) + ")"


class HandDesignError(Exception):
    """Base class of every error raised by hand_design."""


# --- parameters -----------------------------------------------------------------


class InvalidParameterError(HandDesignError, ValueError):
    """A hand or study parameter has an invalid value."""


class LengthCountError(InvalidParameterError):
    """A chain was given the wrong number of lengths."""

    def __init__(self, name: str, values: Sequence[object], expected: int) -> None:
        self.name, self.values, self.expected = name, tuple(values), expected
        super().__init__(f"{name} lengths {_fmt(values)} have {len(values)} values; expected exactly {expected}")


class NonNumericLengthError(InvalidParameterError):
    """A length is not a number."""

    def __init__(self, name: str, value: object) -> None:
        self.name, self.value = name, value
        super().__init__(f"{name} length {value!r} is not a number")


class NonFiniteLengthError(InvalidParameterError):
    """A length is NaN or infinite."""

    def __init__(self, name: str, value: float) -> None:
        self.name, self.value = name, value
        super().__init__(f"{name} length {value!r} is not finite; lengths must be finite numbers")


class NonPositiveLengthError(InvalidParameterError):
    """A length is zero or negative."""

    def __init__(self, name: str, value: float) -> None:
        self.name, self.value = name, value
        super().__init__(f"{name} length {value!r} must be > 0")


class LengthSumError(InvalidParameterError):
    """Phalanx lengths do not add up to the chain length."""

    def __init__(self, name: str, values: Sequence[float], total: float, tol: float) -> None:
        self.name, self.values, self.total, self.tol = name, tuple(values), total, tol
        super().__init__(
            f"{name} lengths {_fmt(values)} sum to {sum(values)!r}; they must sum to {total!r} (within {tol:g})"
        )


class LengthOrderError(InvalidParameterError):
    """Phalanx lengths are not non-increasing from proximal to distal."""

    def __init__(self, name: str, values: Sequence[float]) -> None:
        self.name, self.values = name, tuple(values)
        super().__init__(
            f"{name} lengths {_fmt(values)} are not ordered; the design set demands "
            "proximal >= middle >= distal (first >= second >= third)"
        )


class LengthMinimumError(InvalidParameterError):
    """A phalanx length is below the design set's minimum."""

    def __init__(self, name: str, value: float, minimum: float) -> None:
        self.name, self.value, self.minimum = name, value, minimum
        super().__init__(f"{name} length {value!r} is below the minimum {minimum!r}")


class InvalidJointRangeError(InvalidParameterError):
    """A joint range is empty, reversed or not finite."""

    def __init__(self, joint: str, lower: float, upper: float) -> None:
        self.joint, self.lower, self.upper = joint, lower, upper
        super().__init__(f"joint {joint} range [{lower!r}, {upper!r}] is invalid; need finite lower <= upper")


class InvalidDesignRuleError(InvalidParameterError):
    """A design-set rule (total, minimum, step) is impossible."""


class UnknownChoiceError(InvalidParameterError):
    """A name is not one of the valid choices."""

    def __init__(self, what: str, value: object, choices: Iterable[object]) -> None:
        self.what, self.value, self.choices = what, value, tuple(choices)
        super().__init__(f"{what} {value!r} is not one of {list(self.choices)}")


# --- URDF and model -------------------------------------------------------------


class URDFGenerationError(HandDesignError):
    """Xacro failed to expand the hand template."""


class URDFValidationError(HandDesignError):
    """A URDF does not validate or does not load."""


class FrameNotFoundError(HandDesignError, KeyError):
    """A frame name is not in the model."""

    def __init__(self, name: str, frames: Iterable[str]) -> None:
        self.name, self.frames = name, tuple(frames)
        super().__init__(f'Name "{name}" is not a frame of the model in {list(self.frames)}')

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0])


class UnknownChainError(HandDesignError, KeyError):
    """A chain name is not in the hand model."""

    def __init__(self, name: str, chains: Iterable[str]) -> None:
        self.name, self.chains = name, tuple(chains)
        super().__init__(f'Chain "{name}" is not a chain of the hand in {list(self.chains)}')

    def __str__(self) -> str:
        return str(self.args[0])


# --- output -----------------------------------------------------------------------


class OutputError(HandDesignError, OSError):
    """An output file cannot be written."""


# --- grids, voxels, engines -------------------------------------------------------


class GridError(InvalidParameterError):
    """A joint grid or voxel grid cannot be built."""


class InvalidStepError(GridError):
    """A joint step is zero, negative, NaN or infinite."""

    def __init__(self, what: str, value: object) -> None:
        self.what, self.value = what, value
        super().__init__(f"{what} {value!r} must be a finite number > 0")


class StepDivisionError(GridError):
    """A joint step does not divide a joint range."""

    def __init__(self, joint: str, lower_deg: float, upper_deg: float, step_deg: float) -> None:
        self.joint, self.lower_deg, self.upper_deg, self.step_deg = joint, lower_deg, upper_deg, step_deg
        span = upper_deg - lower_deg
        super().__init__(
            f"joint step {step_deg:g} deg does not divide the range of {joint} "
            f"[{lower_deg:g}, {upper_deg:g}] deg (span {span:g} deg); "
            f"use a step that divides {span:g}"
        )


class InvalidVoxelSizeError(GridError):
    """A voxel size is zero, negative, NaN or infinite."""

    def __init__(self, value: object) -> None:
        self.value = value
        super().__init__(f"voxel size {value!r} must be a finite number > 0")


class GridTooLargeError(GridError):
    """A grid would take too long or too much memory; the message states its size."""


# --- study ----------------------------------------------------------------------


class ConfigError(InvalidParameterError):
    """A study configuration (TOML) is invalid; the message names the key."""

    def __init__(self, key: str, message: str) -> None:
        self.key = key
        super().__init__(f"config key {key!r}: {message}")


class UnknownConfigKeyError(ConfigError):
    """A configuration key is not known."""

    def __init__(self, key: str, valid: Iterable[str]) -> None:
        self.valid = tuple(valid)
        super().__init__(key, f"unknown key; valid keys here are {list(self.valid)}")


class ConfigTypeError(ConfigError):
    """A configuration value has the wrong type."""

    def __init__(self, key: str, value: object, expected: str) -> None:
        self.value, self.expected = value, expected
        super().__init__(key, f"{value!r} has type {type(value).__name__}; expected {expected}")


class ConfigValueError(ConfigError):
    """A configuration value is impossible."""


class ConfigFileError(HandDesignError):
    """A configuration file cannot be read or parsed."""


class InvalidWeightsError(InvalidParameterError):
    """Objective weights are negative, non-finite or all zero."""

    def __init__(self, case: str, weights: Sequence[object]) -> None:
        self.case, self.weights = case, tuple(weights)
        super().__init__(
            f"weights {_fmt(weights)} of case {case!r} are invalid; need three finite numbers >= 0, not all zero"
        )


class UnknownCaseError(HandDesignError, KeyError):
    """A weight case is not defined."""

    def __init__(self, case: object, cases: Iterable[str]) -> None:
        self.case, self.cases = case, tuple(cases)
        super().__init__(f"weight case {case!r} is not one of {list(self.cases)}")

    def __str__(self) -> str:
        return str(self.args[0])


class NoFeasiblePairError(HandDesignError):
    """No design pair is feasible (every pair has a zero thumb-finger overlap)."""


class CacheError(HandDesignError):
    """A cache entry is unreadable or corrupt."""


class ExecutorError(HandDesignError):
    """An executor of a design sweep cannot run."""


# --- any-hand URDF reports ----------------------------------------------------------


class URDFParseError(URDFValidationError):
    """A URDF text is not well-formed XML or its root element is not ``<robot>``."""


class URDFFileError(HandDesignError, OSError):
    """A URDF file cannot be read."""

    def __init__(self, path: object, reason: str) -> None:
        self.path, self.reason = path, reason
        super().__init__(f"cannot read URDF file {str(path)!r}: {reason}")

    def __str__(self) -> str:  # OSError would format its own way
        return str(self.args[0])


class URDFMimicError(URDFValidationError):
    """A ``<mimic>`` tag of a URDF joint is invalid (unknown or fixed master, bad number, cycle)."""

    def __init__(self, joint: str, problem: str) -> None:
        self.joint, self.problem = joint, problem
        super().__init__(f"mimic joint {joint!r}: {problem}")


class UnknownJointError(HandDesignError, KeyError):
    """A joint name is not a joint of the model that can be sampled."""

    def __init__(self, name: str, joints: Iterable[str]) -> None:
        self.name, self.joints = name, tuple(joints)
        super().__init__(f"joint {name!r} is not a sampled joint of the model; valid joints are {list(self.joints)}")

    def __str__(self) -> str:
        return str(self.args[0])


class MissingJointRangeError(InvalidParameterError):
    """A sampled joint has no finite limits (a continuous joint) and no range was given."""

    def __init__(self, joints: Sequence[str]) -> None:
        self.joints = tuple(joints)
        self.joint = self.joints[0]
        names = ", ".join(repr(j) for j in self.joints)
        subject = f"joint {names} has" if len(self.joints) == 1 else f"joints {names} have"
        super().__init__(
            f"{subject} no finite limits (continuous); pass --range JOINT LO HI (degrees) "
            f"or ranges={{JOINT: (lo, hi)}} (radians) for each, e.g. --range {self.joint} -180 180"
        )


class MimicJointRangeError(InvalidParameterError):
    """A mimic joint was given a range, a held value or a pose value: it follows another joint and is not sampled."""

    def __init__(self, joint: str, driver: str, what: str = "range") -> None:
        self.joint, self.driver = joint, driver
        super().__init__(
            f"joint {joint!r} is a mimic joint driven by {driver!r} and cannot be given a {what}; "
            f"give the {what} of {driver!r}"
        )


class JointStepDivisionError(StepDivisionError):
    """A joint step does not divide a URDF joint's range; the message also suggests ``fit_step``."""

    def __init__(self, joint: str, lower_deg: float, upper_deg: float, step_deg: float) -> None:
        super().__init__(joint, lower_deg, upper_deg, step_deg)
        self.args = (
            f"{self.args[0]}, pass --range {joint} LO HI, or sample every such joint with the largest step "
            "below the requested one that divides its range (--fit-step, fit_step=True)",
        )


class MissingLinearStepError(InvalidParameterError):
    """A chain samples a prismatic joint but no linear step (URDF length units) was given."""

    def __init__(self, joint: str) -> None:
        self.joint = joint
        super().__init__(
            f"prismatic joint {joint!r} needs a linear step in URDF length units: "
            "pass --linear-step SIZE (linear_step=SIZE)"
        )


# --- other model sources ------------------------------------------------------------


class ModelError(HandDesignError, ValueError):
    """A robot model file of another format (MJCF) cannot be read, parsed or built by Pinocchio."""
