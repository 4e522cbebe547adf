"""The options that pick a model's chains and sample them, shared by ``evaluate-model`` and ``show``.

:func:`hand_from_args` turns them into a model, its spec and a sampling; degrees become radians here.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import NamedTuple

from ..collisions import COLLISIONS, HandGeometry
from ..exceptions import InvalidParameterError
from ..model import HandModel
from ..sampling import Sampling
from ..sources.load import HandSource, parse_arguments
from ..spec import HandSpec
from ..terms import MEAN
from .common import (
    add_options,
    add_orientation_args,
    add_pad_normal_arg,
    pad_normals_from_args,
    parse_float,
    sampling_from_args,
)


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


def add_engine_args(p: argparse.ArgumentParser) -> None:
    """Add ``--engine``, ``--collisions`` and ``--skip-missing-geometry`` to ``p``."""
    add_options(p, "engine")
    p.add_argument(
        "--collisions",
        choices=COLLISIONS,
        help="count only configurations free of collisions: none (default), palm (the chain's links against its "
        "base body and the links fixed to it) or self (palm, and the chain's non-adjacent links)",
    )
    p.add_argument(
        "--skip-missing-geometry",
        action="store_true",
        help="with --collisions: a link whose collision mesh cannot be read has no geometry (else an error)",
    )


def add_model_args(p: argparse.ArgumentParser, *, thumb_flag: str = "--thumb", length: bool = True) -> None:
    """Add the options that pick and sample a model's chains to ``p`` (``length``: also ``--length``)."""
    p.add_argument(
        "--arg",
        dest="xacro_args",
        action="append",
        metavar="NAME:=VALUE",
        help="value of an argument a Xacro template (*.xacro) declares (repeatable; the others keep their defaults)",
    )
    p.add_argument("--tip", dest="tips", action="append", metavar="FRAME", help="tip frame or MJCF site (repeatable)")
    p.add_argument("--body", metavar="NAME", help="the top-level body of an MJCF scene that is the hand")
    p.add_argument(
        "--keep-tendon-bands",
        action="store_true",
        help="MJCF: drop the configurations outside a narrow tendon band instead of coupling its joints at the centre",
    )
    p.add_argument(
        thumb_flag, dest="thumb_tip", metavar="FRAME", help="thumb tip frame: report every tip's overlap with it"
    )
    p.add_argument(
        "--finger-terms",
        metavar="NAME",
        help="'mean' (default) or the tip frame whose W, volume and s stand for all fingers in the terms",
    )
    p.add_argument(
        "--non-flexion",
        action="append",
        metavar="PATTERN",
        help="joints that are no flexion joints (fnmatch pattern, e.g. '*_abd'; repeatable): "
        "held on the sensitivity grid",
    )
    p.add_argument("--base", metavar="FRAME", help="evaluate from this frame (e.g. the palm of a hand on an arm)")
    p.add_argument(
        "--hold", action="append", metavar="JOINT=DEG", help="hold a joint at a value: off the grid and out of J"
    )
    p.add_argument(
        "--tip-offset",
        dest="tip_offsets",
        nargs=4,
        action="append",
        metavar=("FRAME", "X", "Y", "Z"),
        help="tip point in FRAME's coordinates (model units), for a tip frame that is not at the fingertip",
    )
    p.add_argument(
        "--range",
        dest="ranges",
        nargs=3,
        action="append",
        metavar=("JOINT", "LO", "HI"),
        help="sample JOINT from LO to HI (within its limits) instead of its limits: degrees, or model units "
        "for a prismatic joint (repeatable; needed for continuous joints)",
    )
    p.add_argument(
        "--mimic",
        action="append",
        metavar="JOINT=MASTER:MULT:OFFSET",
        help="couple JOINT to MASTER, replacing its <mimic> tag or MJCF coupling (fix one that names a missing "
        "joint); repeatable",
    )
    add_pad_normal_arg(p)
    p.add_argument("--step", default="10", metavar="DEG", help="revolute joint step in degrees (default 10)")
    p.add_argument("--linear-step", metavar="SIZE", help="prismatic joint step in model units")
    p.add_argument(
        "--voxel", metavar="SIZE", help="voxel edge in model units (default: the largest fingertip reach / 40)"
    )
    exact = p.add_mutually_exclusive_group()
    exact.add_argument(
        "--fit-step",
        action="store_true",
        help="sample a range the step does not divide with the largest step below it that does (the default)",
    )
    exact.add_argument(
        "--exact-step",
        action="store_true",
        help="refuse a range the step does not divide (within 1e-4 rad) instead of fitting the step to it",
    )
    add_orientation_args(p)
    add_engine_args(p)
    if length:
        p.add_argument("--length", metavar="L", help="characteristic length (default: mean base-to-tip distance)")
