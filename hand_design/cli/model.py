"""The ``evaluate-model`` command (alias ``evaluate-urdf``): potential dexterity of any URDF or MJCF hand.

:func:`add_model_args` adds the arguments that pick chains out of a model
(tips, thumb, base, holds, ranges, tip offsets, pad normals, steps);
:func:`chains_from_args` turns them into keyword arguments of
:func:`hand_design.hand_metrics.evaluate_hand`, converting degrees to radians
except for prismatic joints, whose values stay in the model's length units.
``--bins`` and ``--opposition`` set the orientation bins of the pad normals.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import TypedDict

from ..exceptions import InvalidParameterError
from ..grid import check_step
from ..hand_metrics import evaluate_hand
from ..model import HandModel
from .common import (
    ENGINE_HELP,
    add_orientation_args,
    add_pad_normal_arg,
    orientation_from_args,
    pad_normals_from_args,
    parse_float,
)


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
    out: dict[str, tuple[str, float, float]] = {}
    for item in items:
        joint, sep, rest = item.partition("=")
        parts = rest.split(":")
        if not sep or not joint or len(parts) not in (1, 3) or not parts[0]:
            raise InvalidParameterError(f"--mimic {item!r} must be JOINT=MASTER or JOINT=MASTER:MULTIPLIER:OFFSET")
        mult, off = (1.0, 0.0) if len(parts) == 1 else (parse_float(parts[1], "--mimic multiplier"),
                                                         parse_float(parts[2], "--mimic offset"))  # fmt: skip
        out[joint] = (parts[0], mult, off)
    return out


def load_model(args: argparse.Namespace) -> HandModel:
    """The model of ``args.file`` (URDF, or MJCF for ``.xml``), with ``--mimic`` fixes applied."""
    return HandModel.load(Path(args.file), mimic=_mimics(getattr(args, "mimic", None) or []))


class ChainOptions(TypedDict):
    """The keyword arguments of :func:`~hand_design.hand_metrics.evaluate_hand` that pick and sample the chains.

    ``model_resolution`` (``evaluate-model --resolution``) takes the same.
    """

    tips: list[str]
    thumb: str | None
    base: str | None
    hold: dict[str, float]
    ranges: dict[str, tuple[float, float]]
    tip_offsets: dict[str, tuple[float, float, float]]
    pad_normals: dict[str, tuple[float, float, float] | str]
    step: float
    linear_step: float | None
    voxel_size: float | None
    fit_step: bool


def chains_from_args(hand: HandModel, args: argparse.Namespace) -> ChainOptions:
    """Keyword arguments of :func:`~hand_design.hand_metrics.evaluate_hand` from the parsed arguments."""
    if not args.tips:
        raise InvalidParameterError("at least one --tip FRAME is needed (--tips auto lists candidates)")
    step_deg = check_step(parse_float(args.step, "--step"), "joint step (--step, degrees)")
    return {
        "tips": args.tips,
        "thumb": args.thumb,
        "base": args.base,
        "hold": _holds(hand, args.hold or []),
        "ranges": _ranges(hand, args.ranges or []),
        "tip_offsets": _offsets(args.tip_offsets or []),
        "pad_normals": pad_normals_from_args(getattr(args, "pad_normals", None)),
        "step": math.radians(step_deg),
        "linear_step": None if args.linear_step is None else parse_float(args.linear_step, "--linear-step"),
        "voxel_size": None if args.voxel is None else parse_float(args.voxel, "--voxel"),
        "fit_step": args.fit_step,
    }


def _list_tips(hand: HandModel) -> int:
    for name in hand.leaf_frames():
        sys.stdout.write(name + "\n")
    return 0


def run_command(args: argparse.Namespace) -> int:
    """Handler of ``evaluate-model``: print the report as a table or JSON; return 0.

    Raises:
        HandDesignError: On bad input (the CLI prints one line and exits 2).

    """
    hand = load_model(args)
    if args.list_tips:
        return _list_tips(hand)
    kwargs = chains_from_args(hand, args)
    bins, opposition = orientation_from_args(args)
    length = None if args.length is None else parse_float(args.length, "--length")
    if args.resolution:
        from ..study.model_resolution import model_resolution

        study = model_resolution(hand, **kwargs)
        sys.stdout.write(json.dumps(study.as_dict(), indent=2) + "\n" if args.json else study.table())
        return 0
    report = evaluate_hand(hand, engine=args.engine, length=length, bins=bins, opposition=opposition, **kwargs)
    for line in report.warnings:
        print(f"warning: {line}", file=sys.stderr)
    if args.json:
        sys.stdout.write(json.dumps(report.as_dict(), indent=2) + "\n")
    else:
        sys.stdout.write(report.table())
    return 0


def add_model_args(p: argparse.ArgumentParser, *, tip_flag: str = "--tip") -> None:
    """Add the chain-selection arguments (tips, base, holds, ranges, offsets, steps) to ``p``."""
    p.add_argument(tip_flag, dest="tips", action="append", metavar="FRAME", help="tip frame (repeatable)")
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
        help="replace JOINT's <mimic> tag (fix one that names a missing joint); repeatable",
    )
    add_pad_normal_arg(p)
    p.add_argument("--step", default="10", metavar="DEG", help="revolute joint step in degrees (default 10)")
    p.add_argument("--linear-step", metavar="SIZE", help="prismatic joint step in model units")
    p.add_argument(
        "--voxel", metavar="SIZE", help="voxel edge in model units (default: the largest fingertip reach / 40)"
    )
    p.add_argument(
        "--fit-step",
        action="store_true",
        help="sample a range the step does not divide evenly, with the largest step below it that does",
    )
    add_orientation_args(p)


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``evaluate-model`` and its alias ``evaluate-urdf`` to an argparse subparsers object."""
    p = sub.add_parser(
        "evaluate-model",
        aliases=["evaluate-urdf"],
        help="potential-dexterity metrics of the chains of any URDF or MJCF hand",
        description="Evaluate the chain from the base (the model root, or --base) to every tip frame of a URDF "
        "or MJCF (.xml) model: global manipulability (by rank), workspace voxels and volume, distal "
        "sensitivity, each tip's workspace overlap with the thumb, and each of them normalised by a "
        "characteristic length. Mimic joints follow their master; --hold fixes joints. Tips given a "
        "--pad-normal also get an orientation reachability index and, when the thumb has one, an opposable "
        "overlap (the overlap's voxels where the two pads can face each other).",
    )
    p.add_argument("file", metavar="FILE", help="URDF file, or MJCF (.xml)")
    add_model_args(p)
    p.add_argument("--tips", dest="list_tips", choices=["auto"], help="list the leaf frames (candidate tips) and exit")
    p.add_argument("--thumb", metavar="FRAME", help="thumb tip frame: report every other tip's overlap with it")
    p.add_argument("--length", metavar="L", help="characteristic length (default: mean base-to-tip distance)")
    p.add_argument("--resolution", action="store_true", help="run the convergence study (steps x voxel sizes)")
    p.add_argument(
        "--engine",
        help=ENGINE_HELP,
    )
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(func=run_command)


def run_compare(args: argparse.Namespace) -> int:
    """Handler of ``compare``: evaluate every hand of HANDS.toml and write the tables, report and figures."""
    from ..study.compare import compare_hands

    out = Path(args.output)
    if out.exists() and not out.is_dir():
        raise InvalidParameterError(f"output {str(out)!r} exists and is not a folder")

    def progress(line: str) -> None:
        if not args.quiet:
            print(line, file=sys.stderr, flush=True)

    bins, opposition = orientation_from_args(args)
    results = compare_hands(
        args.hands,
        out,
        progress=progress,
        pad_normals=pad_normals_from_args(args.pad_normals),
        bins=bins,
        opposition=opposition,
    )
    for r in results:
        for line in r.metrics.warnings:
            progress(f"warning: {r.entry.name}: {line}")
    print(f"wrote {out / 'hands.csv'} and {out / 'report.md'} ({len(results)} hands)")
    return 0


def register_compare(sub: argparse._SubParsersAction) -> None:
    """Add ``compare HANDS.toml -o DIR``."""
    p = sub.add_parser(
        "compare",
        help="several URDF/MJCF hands side by side, in size-normalised metrics",
        description="Evaluate every [[hand]] of a TOML file (name, model, thumb, tips, and optional base, hold, "
        "ranges, tip_offsets, pad_normal, step_deg, voxel, length) and write hands.csv, report.md and figures. "
        "--pad-normal FRAME ... sets (or replaces) the pad normal of FRAME in every hand that has that tip.",
    )
    p.add_argument("hands", metavar="HANDS.toml")
    add_pad_normal_arg(p)
    add_orientation_args(p)
    p.add_argument("-o", "--output", default="compare", metavar="DIR", help="output folder (default compare/)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(func=run_compare)
