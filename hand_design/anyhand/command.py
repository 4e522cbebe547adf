"""The ``evaluate-urdf`` command line: its argparse subcommand and its handler.

:func:`register` adds the subcommand to the ``hand-design`` CLI;
:func:`run_command` converts its arguments (degrees to radians, except for
prismatic joints' ranges, which stay in URDF units), calls
:func:`~hand_design.anyhand.evaluate_urdf` and prints the report as a table or
JSON.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path

from ..exceptions import InvalidParameterError
from ..grid import check_step
from .report import evaluate_urdf
from .source import read_urdf


def _number(text: str, what: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise InvalidParameterError(f"{what} {text!r} is not a number") from None


def _ranges_from_args(hand_ranges: Sequence[Sequence[str]], prismatic: frozenset[str]) -> dict[str, tuple]:
    out: dict[str, tuple[float, float]] = {}
    for joint, lo_text, hi_text in hand_ranges:
        if joint in out:
            raise InvalidParameterError(f"--range given twice for joint {joint!r}")
        lo, hi = _number(lo_text, f"--range {joint} lower end"), _number(hi_text, f"--range {joint} upper end")
        out[joint] = (lo, hi) if joint in prismatic else (math.radians(lo), math.radians(hi))
    return out


def _prismatic_joints(text: str) -> frozenset[str]:
    try:
        robot = ET.fromstring(text)
    except ET.ParseError:
        return frozenset()  # evaluate_urdf reports it
    return frozenset(j.get("name", "") for j in robot.findall("joint") if j.get("type") == "prismatic")


def run_command(args: argparse.Namespace) -> int:
    """Handler of ``evaluate-urdf``: print the report as a table or JSON; return 0.

    Raises:
        HandDesignError: On bad input (the CLI prints one line and exits 2).

    """
    text = read_urdf(Path(args.file))
    step_deg = check_step(_number(args.step, "--step"), "joint step (--step, degrees)")
    voxel = _number(args.voxel, "--voxel")
    linear = None if args.linear_step is None else _number(args.linear_step, "--linear-step")
    report = evaluate_urdf(
        text,
        args.tips,
        thumb=args.thumb,
        step=math.radians(step_deg),
        voxel_size=voxel,
        ranges=_ranges_from_args(args.ranges or [], _prismatic_joints(text)),
        engine=args.engine,
        linear_step=linear,
        fit_step=args.fit_step,
    )
    if args.json:
        sys.stdout.write(json.dumps(report.as_dict(), indent=2) + "\n")
    else:
        sys.stdout.write(report.table())
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``evaluate-urdf`` command to an argparse subparsers object.

    ``evaluate-urdf FILE --tip FRAME [--tip FRAME ...] [--thumb FRAME] [--step DEG]
    [--voxel SIZE] [--range JOINT LO HI ...] [--linear-step SIZE] [--fit-step]
    [--engine NAME] [--json]``; its handler is ``args.func``.
    """
    p = sub.add_parser(
        "evaluate-urdf",
        help="potential-dexterity metrics of the chains of any hand URDF",
        description="Evaluate the chain from the root to every tip frame of a URDF: global manipulability, "
        "workspace voxels and volume, distal sensitivity, and each tip's workspace overlap with the thumb. "
        "Every joint of a chain is sampled over its URDF limits (or --range); mimic joints follow their master.",
    )
    p.add_argument("file", metavar="FILE", help="URDF file")
    p.add_argument("--tip", dest="tips", action="append", required=True, metavar="FRAME", help="tip frame (repeatable)")
    p.add_argument("--thumb", metavar="FRAME", help="thumb tip frame: report every other tip's overlap with it")
    p.add_argument("--step", default="10", metavar="DEG", help="revolute joint step in degrees (default 10)")
    p.add_argument("--voxel", default="0.05", metavar="SIZE", help="voxel edge in URDF units (default 0.05)")
    p.add_argument(
        "--range",
        dest="ranges",
        nargs=3,
        action="append",
        metavar=("JOINT", "LO", "HI"),
        help="sample JOINT from LO to HI instead of its limits: degrees, or URDF units for a prismatic joint "
        "(repeatable; needed for continuous joints)",
    )
    p.add_argument("--linear-step", metavar="SIZE", help="prismatic joint step in URDF units")
    p.add_argument(
        "--fit-step",
        action="store_true",
        help="sample a range the step does not divide evenly, with the largest step below it that does",
    )
    p.add_argument(
        "--engine", default="batched", help="batched (default) or reference (Pinocchio per configuration; slow)"
    )
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(func=run_command)
