"""Exceptions of hand_design: every error raised on bad input derives from :class:`HandDesignError`.

::

    HandDesignError
    ├── InvalidParameterError (ValueError)  a value breaks a rule
    │   ├── InvalidLengthError              phalanx lengths (count, number, sum, order, minimum)
    │   ├── GridError                       joint steps, step division, voxel sizes
    │   │   └── GridTooLargeError           a grid, bitmap or design set over its budget
    │   └── ConfigError                     a TOML file or key (the key is named)
    ├── UnknownNameError (KeyError)         a frame, chain, joint, case or choice that does not exist
    ├── ModelError                          a URDF/MJCF/template that cannot be read, built or sampled
    ├── OutputError (OSError)               an output that cannot be written
    ├── ExecutorError                       a worker pool, cluster or viewer server that cannot run
    └── NoFeasiblePairError                 no design pair has every overlap non-zero
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence


def one_line(text: object, limit: int = 400) -> str:
    """A (multi-line, C++) error message on one line, from Pinocchio's ``message:`` on, at most ``limit`` long."""
    lines = [ln.strip() for ln in str(text).splitlines() if ln.strip()]
    first = next((i for i, ln in enumerate(lines) if ln.startswith("message:")), None)
    if first is not None:
        lines = [lines[first][len("message:") :].strip(), *lines[first + 1 :]]
    out = " ".join(ln for ln in lines if ln)
    return out if len(out) <= limit else out[: limit - 3] + "..."


class HandDesignError(Exception):
    """Base class of every error raised by hand_design; ``fix`` names the parameters that would mend the input."""

    fix: tuple[str, ...] = ()

    def __init__(self, message: str, *, fix: Sequence[str] = ()) -> None:
        super().__init__(message)
        self.fix = tuple(fix)


class InvalidParameterError(HandDesignError, ValueError):
    """A hand, chain or study parameter has an invalid value."""

    def __init__(self, message: str, *, name: str | None = None, value: object = None, fix: Sequence[str] = ()) -> None:
        super().__init__(message, fix=fix)
        self.name, self.value = name, value


class InvalidLengthError(InvalidParameterError):
    """Phalanx lengths break a rule."""

    def __init__(self, name: str, values: Sequence[object], rule: str, message: str) -> None:
        super().__init__(message, name=name, value=tuple(values))
        self.values, self.rule = tuple(values), rule


class GridError(InvalidParameterError):
    """A joint grid or voxel grid cannot be built (bad step, step that does not divide a range, bad voxel size)."""


class GridTooLargeError(GridError):
    """A grid, bitmap or design set would exceed its budget; the message states its size and what to change."""


class ConfigError(InvalidParameterError):
    """A configuration file (TOML) cannot be read, or one of its keys is invalid."""

    def __init__(self, key: str | None, message: str, *, value: object = None) -> None:
        super().__init__(message if key is None else f"config key {key!r}: {message}", name=key, value=value)
        self.key = key

    @classmethod
    def unknown_key(cls, key: str, valid: Iterable[str]) -> ConfigError:
        """A key that the schema does not know, with the valid keys of its table."""
        return cls(key, f"unknown key; valid keys here are {list(valid)}")

    @classmethod
    def wrong_type(cls, key: str, value: object, expected: str) -> ConfigError:
        """A value of the wrong type."""
        return cls(key, f"{value!r} has type {type(value).__name__}; expected {expected}", value=value)


class UnknownNameError(HandDesignError, KeyError, ValueError):
    """A name that is not one of the valid ones: a frame, chain, joint, weight case, engine, ..."""

    def __init__(self, kind: str, name: object, valid: Iterable[object], *, note: str = "") -> None:
        self.kind, self.name, self.valid = kind, name, tuple(valid)
        super().__init__(f"{kind} {name!r} is not one of {list(self.valid)}{note}")

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0])


class ModelError(HandDesignError):
    """A model (the Xacro template, a URDF or MJCF file, a chain of it) cannot be read, built or sampled."""

    def __init__(self, message: str, *, source: object = None, fix: Sequence[str] = ()) -> None:
        super().__init__(message, fix=fix)
        self.source = source

    @classmethod
    def unreadable(cls, path: object, reason: str) -> ModelError:
        """A model file that cannot be read."""
        return cls(f"cannot read model file {str(path)!r}: {reason}", source=path)

    @classmethod
    def mimic(cls, joint: str, problem: str, *, fix: Sequence[str] = ()) -> ModelError:
        """A ``<mimic>`` tag that cannot be honoured (missing or fixed master, bad number, cycle)."""
        return cls(f"mimic joint {joint!r}: {problem}", source=joint, fix=fix)


class OutputError(HandDesignError, OSError):
    """An output file or folder cannot be written."""

    def __str__(self) -> str:  # OSError would format its own way
        return str(self.args[0])


class ExecutorError(HandDesignError):
    """A sweep executor, a cluster or the viewer's server cannot run."""


class NoFeasiblePairError(HandDesignError):
    """No design pair is feasible (every pair has a zero thumb-finger overlap)."""


__all__ = [
    "ConfigError",
    "ExecutorError",
    "GridError",
    "GridTooLargeError",
    "HandDesignError",
    "InvalidLengthError",
    "InvalidParameterError",
    "ModelError",
    "NoFeasiblePairError",
    "OutputError",
    "UnknownNameError",
]
