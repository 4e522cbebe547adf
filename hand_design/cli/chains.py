"""What the options that pick a model's chains and sample them choose, for ``evaluate-model`` and ``show``.

The options are declared in :func:`hand_design.cli.options.add_model_args`; :func:`hand_from_args` turns them
into a model, its spec and a sampling; degrees become radians here.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import NamedTuple

from ..collisions import HandGeometry
from ..exceptions import InvalidParameterError
from ..model import HandModel
from ..sampling import Sampling
from ..sources.load import HandSource, parse_arguments
from ..spec import HandSpec
from ..terms import MEAN
from .common import pad_normals_from_args, parse_float, sampling_from_args


class ModelChoice(NamedTuple):
    """What the options choose: the hand model, its spec and the sampling."""

    hand: HandModel
    spec: HandSpec
    sampling: Sampling


def _joint_value(hand: HandModel, joint: str, text: str, what: str) -> float:
    value = parse_float(text, what)
    hand.check_sampled(joint, what)
    return value if hand.joint_kind(joint) == "prismatic" else math.radians(value)


def _holds(hand: HandModel, items: list[str]) -> dict[str, float]:
    out: dict[str, float] = {}
    for item in items:
        joint, sep, text = item.partition("=")
        if not sep or not joint:
            raise InvalidParameterError(f"--hold {item!r} must be JOINT=DEG (URDF units for a prismatic joint)")
        if joint in out:
            raise InvalidParameterError(f"--hold given twice for joint {joint!r}")
        out[joint] = _joint_value(hand, joint, text, f"--hold {joint} value")
    return out


def _ranges(hand: HandModel, items: list[list[str]]) -> dict[str, tuple[float, float]]:
    out: dict[str, tuple[float, float]] = {}
    for joint, lo, hi in items:
        if joint in out:
            raise InvalidParameterError(f"--range given twice for joint {joint!r}")
        out[joint] = (
            _joint_value(hand, joint, lo, f"--range {joint} lower end"),
            _joint_value(hand, joint, hi, f"--range {joint} upper end"),
        )
    return out


def _offsets(items: list[list[str]]) -> dict[str, tuple[float, float, float]]:
    out: dict[str, tuple[float, float, float]] = {}
    for frame, *xyz in items:
        if frame in out:
            raise InvalidParameterError(f"--tip-offset given twice for frame {frame!r}")
        x, y, z = (parse_float(v, f"--tip-offset {frame} coordinate") for v in xyz)
        if not all(math.isfinite(v) for v in (x, y, z)):
            raise InvalidParameterError(f"--tip-offset {frame} {list(xyz)} must be finite numbers")
        out[frame] = (x, y, z)
    return out


def _mimics(items: list[str]) -> dict[str, tuple[str, float, float]]:
    """``{joint: (master, multiplier, offset)}`` of ``JOINT=MASTER[:MULT:OFFSET]`` (names may hold ``:``)."""
    out: dict[str, tuple[str, float, float]] = {}
    for item in items:
        joint, sep, rest = item.partition("=")
        parts = rest.rsplit(":", 2)
        numbers = len(parts) == 3 and all(_is_number(p) for p in parts[1:])
        master, mult, off = (parts[0], parts[1], parts[2]) if numbers else (rest, "1", "0")
        if not sep or not joint or not master:
            raise InvalidParameterError(f"--mimic {item!r} must be JOINT=MASTER or JOINT=MASTER:MULTIPLIER:OFFSET")
        out[joint] = (master, parse_float(mult, "--mimic multiplier"), parse_float(off, "--mimic offset"))
    return out


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def source_from_args(args: argparse.Namespace, file: str | None = None) -> HandSource:
    """The model file (``file``, else ``args.file``), its ``--arg`` values and ``--mimic`` overrides.

    Raises InvalidParameterError when an ``--arg`` is not ``NAME:=VALUE``, or is given for a model that is no template.
    """
    path = Path(file if file is not None else args.file)
    return HandSource(
        path,
        parse_arguments(getattr(args, "xacro_args", None) or []),
        _mimics(getattr(args, "mimic", None) or []),
        getattr(args, "body", None),
        bool(getattr(args, "keep_tendon_bands", False)),
    )


def load_model(args: argparse.Namespace, file: str | None = None) -> HandModel:
    """The hand model of :func:`source_from_args`."""
    return HandModel.load(source_from_args(args, file))


def spec_from_args(hand: HandModel, args: argparse.Namespace) -> HandSpec:
    """The chains of the tips (``--tip``), the thumb, the base, holds, ranges, tip offsets and pad normals.

    Raises InvalidParameterError for no ``--tip``, the thumb also given as a ``--tip``, or a bad value.
    """
    tips = list(args.tips or [])
    if not tips:
        raise InvalidParameterError("at least one --tip FRAME is needed (--tips auto lists candidates)", name="tips")
    thumb = getattr(args, "thumb_tip", None)
    if thumb is not None and thumb in tips:
        raise InvalidParameterError(
            f"the thumb {thumb!r} is also given as a --tip; the tips are the fingers that oppose the thumb",
            name="thumb",
            value=thumb,
        )
    return HandSpec.from_tips(
        tips,
        thumb=thumb,
        base=args.base,
        hold=_holds(hand, args.hold or []),
        ranges=_ranges(hand, args.ranges or []),
        tip_offsets=_offsets(args.tip_offsets or []),
        pad_normals=pad_normals_from_args(getattr(args, "pad_normals", None)),
        finger_terms=getattr(args, "finger_terms", None) or MEAN,
        non_flexion=tuple(getattr(args, "non_flexion", None) or ()),
    )


def hand_from_args(args: argparse.Namespace, hand: HandModel | None = None) -> ModelChoice:
    """The model (loaded unless given), its spec and the sampling of the parsed options."""
    # a model's steps are fitted to its ranges unless --exact-step; the flags' values are checked before it is read
    sampling = sampling_from_args(args, Sampling(fit_step=not getattr(args, "exact_step", False)))
    hand = load_model(args) if hand is None else hand
    if sampling.collisions != "none":
        dirs = getattr(args, "package_dirs", None) or ()
        skip = bool(getattr(args, "skip_missing_geometry", False))
        hand.collision_geometry = HandGeometry.of(hand, dirs, skip_missing=skip)
    return ModelChoice(hand, spec_from_args(hand, args), sampling)
