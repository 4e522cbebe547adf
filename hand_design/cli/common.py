"""Helpers shared by several ``hand-design`` commands: parsing the options' values, logging, output checks.

The options themselves are declared in :mod:`hand_design.cli.options` (light to import).
"""

from __future__ import annotations

import argparse
import logging
import math
import os
import sys
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

from .._io import check_target, output_dir
from ..design_sets import FINGER_DESIGN_RULE, FINGER_NORMALISATION_RULE, THUMB_DESIGN_RULE, THUMB_NORMALISATION_RULE
from ..exceptions import InvalidParameterError, OutputError
from ..grid import check_positive, check_step
from ..hand_parameters import HandParameters
from ..orientation import MAX_BINS
from ..params import FINGER_NAMES, parse_lengths
from ..sampling import Sampling
from .options import PROG

if TYPE_CHECKING:
    from ..study.cache import DesignCache
    from ..study.config import StudyConfig


def params_from_args(args: argparse.Namespace) -> HandParameters:
    """The :class:`HandParameters` of the parsed length arguments, checked against the chosen rule set."""
    rules = {
        "design": (THUMB_DESIGN_RULE, FINGER_DESIGN_RULE),
        "normalisation": (THUMB_NORMALISATION_RULE, FINGER_NORMALISATION_RULE),
    }
    if args.design_set in rules:
        thumb_rule, finger_rule = rules[args.design_set]
        thumb = thumb_rule.check("thumb", args.thumb)
        finger = finger_rule.check("finger", args.finger)
    else:
        thumb = parse_lengths("thumb", args.thumb)
        finger = parse_lengths("finger", args.finger)
    return HandParameters(thumb=thumb, finger=finger)


def parse_float(text: str, what: str) -> float:
    """``text`` as a float, or an :class:`InvalidParameterError` naming ``what``."""
    try:
        return float(text)
    except ValueError:
        raise InvalidParameterError(f"{what} {text!r} is not a number") from None


def parse_int(text: str, what: str, lower: int, upper: int) -> int:
    """``text`` as a whole number in ``[lower, upper]``, or an :class:`InvalidParameterError` naming ``what``."""
    try:
        value = int(text)
    except ValueError:
        raise InvalidParameterError(f"{what} {text!r} is not a whole number", name=what, value=text) from None
    if not lower <= value <= upper:
        raise InvalidParameterError(f"{what} {value} must be in [{lower}, {upper}]", name=what, value=value)
    return value


class _StderrHandler(logging.StreamHandler):  # type: ignore[type-arg]
    """Writes to the ``sys.stderr`` of the moment: each command's own, not the stream of an earlier call.

    A warning is written once per kind and subject (its message template and first argument, e.g. a chain name):
    a sweep over 105 designs of one template states each chain's warning once, not for every design.
    """

    def __init__(self) -> None:
        super().__init__()
        self.seen: set[tuple[object, object]] = set()

    def filter(self, record: logging.LogRecord) -> bool:  # type: ignore[override]
        """Whether ``record`` is written: progress always, a warning the first time its kind and subject appear."""
        if record.levelno >= logging.WARNING:
            first = record.args[0] if isinstance(record.args, tuple) and record.args else None
            key = getattr(record, "subject", None) or (str(record.msg), str(first))  # subject: from a worker
            if key in self.seen:
                return False
            self.seen.add(key)
        return super().filter(record)

    @property  # type: ignore[override]
    def stream(self) -> TextIO:
        return sys.stderr

    @stream.setter
    def stream(self, value: object) -> None:  # StreamHandler.__init__ sets it; the property ignores it
        pass


def setup_logging(quiet: bool) -> None:
    """Log progress lines to stderr (nothing when ``quiet``)."""
    logger = logging.getLogger("hand_design")
    if not any(isinstance(h, _StderrHandler) for h in logger.handlers):
        handler = _StderrHandler()
        handler.setFormatter(logging.Formatter(f"{PROG}: %(message)s"))
        logger.addHandler(handler)
    for h in logger.handlers:
        if isinstance(h, _StderrHandler):
            h.seen.clear()  # each command states its warnings anew
    logger.setLevel(logging.WARNING if quiet else logging.INFO)
    logger.propagate = False


def load_config(args: argparse.Namespace) -> StudyConfig:
    """The study configuration of ``--config`` (the defaults without it), with ``--weights`` and ``--overlap-term``."""
    from ..study.config import StudyConfig
    from ..study.weight_cases import MAX_CASES, WeightCase, invalid_weights

    config = StudyConfig() if args.config is None else StudyConfig.from_file(args.config)
    given = getattr(args, "weights", None) or []
    if len(config.cases) + len(given) > MAX_CASES:
        raise InvalidParameterError(
            f"{len(given)} --weights cases and {len(config.cases)} configured cases are more than the "
            f"{MAX_CASES} weight cases a study may have",
            name="--weights",
            value=len(given),
        )
    weights: list[tuple[float, ...]] = []
    for w in given:
        if len(w) not in (3, 4):
            raise invalid_weights("--weights", w)
        try:
            weights.append(WeightCase("--weights", *(float(x) for x in w)).all_weights[: len(w)])
        except ValueError:
            raise invalid_weights("--weights", w) from None
    no_bins = config.metrics.bins == 0
    term = getattr(args, "overlap_term", None)
    if term is not None:
        if term == "z2p" and no_bins:
            raise InvalidParameterError(
                "--overlap-term z2p needs orientation bins, but the configuration sets "
                "sampling.orientation_bins = 0 (no opposable overlap)",
                name="--overlap-term",
                value=term,
            )
        config = replace(config, overlap_term=term)
    if no_bins and any(len(w) == 4 and w[3] != 0 for w in weights):
        raise InvalidParameterError(
            "--weights with C4 > 0 weights the opposable overlap z2p, which needs orientation bins, but the "
            "configuration sets sampling.orientation_bins = 0",
            name="--weights",
            value=next(w for w in weights if len(w) == 4 and w[3] != 0),
        )
    return config.with_weights(*weights) if weights else config


def cache_for(args: argparse.Namespace) -> DesignCache:
    """The user's design cache (:func:`~hand_design.study.cache.cache_root`), ``--cache-dir``, or ``--no-cache``."""
    from ..study.cache import cache_root

    cache = cache_root(args.cache_dir, enabled=not args.no_cache)
    if cache.directory is not None:
        logging.getLogger("hand_design").info("design cache: %s", cache.directory)
    return cache


def check_output_dir(out: Path, *subfolders: str) -> None:
    """Create the writable folder ``out`` (:func:`~hand_design._io.output_dir`; ``subfolders``, if any, are folders)."""
    output_dir(out, *subfolders, create=False)


def check_output_file(path: Path) -> None:
    """Raise :class:`OutputError` unless ``path`` can be written (its folder exists, it is no folder)."""
    parent = path.parent if str(path.parent) else type(path)(".")
    check_target(path)
    if path.is_dir():
        raise OutputError(f"cannot write {str(path)!r}: it is a directory")
    if not parent.is_dir() or not os.access(parent, os.W_OK):
        raise OutputError(f"cannot write {str(path)!r}: directory {str(parent)!r} is missing or not writable")


def orientation_from_args(args: argparse.Namespace) -> tuple[int, float]:
    """``(bins, opposition [rad])`` of ``--bins`` and ``--opposition``, checked."""
    bins = parse_int(args.bins, "--bins", 0, MAX_BINS)
    if bins == 1:
        raise InvalidParameterError(f"--bins {bins}: give 0 (no orientation bins) or 2 to {MAX_BINS}", name="--bins")
    deg = parse_float(args.opposition, "--opposition")
    if not (math.isfinite(deg) and 0.0 <= deg <= 180.0):
        raise InvalidParameterError(
            f"--opposition {args.opposition!r} must be in [0, 180] degrees", name="--opposition"
        )
    return bins, math.radians(deg)


def sampling_from_args(args: argparse.Namespace, base: Sampling | None = None) -> Sampling:
    """``base`` (default ``Sampling()``) with the sampling flags ``args`` has and gives; degrees become radians.

    ``--step`` sets every chain's step, ``--thumb-step`` the thumb's and ``--finger-step`` the fingers'. Raises
    InvalidParameterError when a flag's value is no number or out of its range (the message names the flag).
    """
    base = Sampling() if base is None else base
    flags = {k: v for k, v in vars(args).items() if v is not None}
    changes: dict[str, Any] = {}
    steps = dict(base.steps)
    for dest, chains in (("step", ()), ("thumb_step", ("thumb",)), ("finger_step", FINGER_NAMES)):
        if dest in flags:
            flag = "--" + dest.replace("_", "-")
            rad = math.radians(check_step(parse_float(flags[dest], flag), f"joint step ({flag}, degrees)"))
            steps.update(dict.fromkeys(chains, rad))
            changes.update({"step": rad} if dest != "thumb_step" else {})
    for dest, flag in (("linear_step", "--linear-step"), ("length", "--length")):
        if dest in flags:
            changes[dest] = parse_float(flags[dest], flag)
    if "voxel" in flags:
        changes["voxel_size"] = check_positive(parse_float(flags["voxel"], "--voxel"), "voxel size (--voxel)")
    orientation = orientation_from_args(argparse.Namespace(**{"bins": "0", "opposition": "0", **flags}))
    changes.update({k: v for k, v in zip(("bins", "opposition"), orientation) if k in flags})
    changes.update({k: flags[k] for k in ("engine", "collisions") if k in flags})
    return replace(base, **changes, steps=steps, fit_step=base.fit_step or bool(flags.get("fit_step")))


def pad_normals_from_args(items: list[list[str]] | None) -> dict[str, tuple[float, float, float] | str]:
    """``{frame: (x, y, z), "flexion" or "-flexion"}`` of the ``--pad-normal`` items, each checked (once)."""
    out: dict[str, tuple[float, float, float] | str] = {}
    for frame, *rest in items or []:
        if frame in out:
            raise InvalidParameterError(f"--pad-normal given twice for frame {frame!r}", name="--pad-normal")
        if rest in (["flexion"], ["-flexion"]):
            out[frame] = rest[0]
            continue
        if len(rest) != 3:
            raise InvalidParameterError(
                f"--pad-normal {' '.join([frame, *rest])!r} must be FRAME X Y Z, FRAME flexion or FRAME -flexion",
                name="--pad-normal",
            )
        x, y, z = (parse_float(v, f"--pad-normal {frame} coordinate") for v in rest)
        if not all(math.isfinite(v) for v in (x, y, z)) or math.hypot(x, y, z) <= 1e-12:
            raise InvalidParameterError(
                f"--pad-normal {frame} {' '.join(rest)}: the normal must be finite and non-zero", name="--pad-normal"
            )
        out[frame] = (x, y, z)
    return out
