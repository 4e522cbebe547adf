"""The ``evaluate-model`` command (alias ``evaluate-urdf``) and ``compare``: any URDF, MJCF or Xacro hand."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from ..exceptions import InvalidParameterError
from ..hand_metrics import evaluate_hand
from ..params import json_text
from .chains import add_model_args, hand_from_args, load_model
from .common import add_options, add_orientation_args, add_pad_normal_arg, orientation_from_args, pad_normals_from_args


def run_command(args: argparse.Namespace) -> int:
    """Handler of ``evaluate-model``: print the report as a table or JSON; return 0."""
    hand = load_model(args)
    if args.list_tips:
        found = hand.frame_positions(hand.leaf_frames())
        sys.stdout.write("".join(f"{n}  {x:.6g} {y:.6g} {z:.6g}\n" for n, (x, y, z) in found.items()))
        return 0
    hand, spec, sampling = hand_from_args(args, hand)
    if args.resolution:
        from ..study.resolution import model_resolution

        report: Any = model_resolution(hand, spec, sampling)
    else:
        report = evaluate_hand(hand, spec, sampling)
        for line in report.warnings:
            print(f"warning: {line}", file=sys.stderr)
    sys.stdout.write(json_text(report.as_dict()) + "\n" if args.json else report.table())
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``evaluate-model`` and its alias ``evaluate-urdf`` to an argparse subparsers object."""
    p = sub.add_parser(
        "evaluate-model",
        aliases=["evaluate-urdf"],
        help="potential-dexterity metrics of the chains of any URDF, MJCF or Xacro hand",
        description="Evaluate the chain from the base (the model root, or --base) to every tip frame of a URDF, "
        "MJCF (.xml) or Xacro template (*.xacro, with --arg NAME:=VALUE) model: global manipulability (by rank), "
        "workspace voxels and volume, distal "
        "sensitivity, each tip's workspace overlap with the thumb, and each of them normalised by a "
        "characteristic length. Mimic joints follow their master; --hold fixes joints. Tips given a "
        "--pad-normal also get an orientation reachability index and, when the thumb has one, an opposable "
        "overlap (the overlap's voxels where the two pads can face each other).",
    )
    p.add_argument("file", metavar="FILE", help="URDF file, MJCF (.xml), or Xacro template (*.xacro; see --arg)")
    add_model_args(p)
    p.add_argument(
        "--tips",
        dest="list_tips",
        choices=["auto"],
        help="list candidate tips (sites and leaf frames, fingertip-like names first) with their positions at "
        "mid-range, and exit",
    )
    p.add_argument("--resolution", action="store_true", help="run the convergence study (steps x voxel sizes)")
    add_options(p, "json")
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
    normals = pad_normals_from_args(args.pad_normals)
    results = compare_hands(args.hands, out, progress=progress, pad_normals=normals, bins=bins, opposition=opposition)
    for r in results:
        for line in r.metrics.warnings:
            progress(f"warning: {r.entry.name}: {line}")
    print(f"wrote {out / 'hands.csv'} and {out / 'report.md'} ({len(results)} hands)")
    return 0


def register_compare(sub: argparse._SubParsersAction) -> None:
    """Add ``compare HANDS.toml -o DIR``."""
    p = sub.add_parser(
        "compare",
        help="several URDF, MJCF or Xacro hands side by side, in size-normalised metrics",
        description="Evaluate every [[hand]] of a TOML file (name, model: URDF, MJCF or Xacro template, thumb, "
        "tips, and optional args (a template's xacro:arg values), finger_terms, base, hold, ranges, tip_offsets, "
        "pad_normal, step_deg, voxel, length, fit_step, mimic) and write hands.csv, report.md and figures. "
        "--pad-normal FRAME ... sets (or replaces) the pad normal of FRAME in every hand that has that tip.",
    )
    p.add_argument("hands", metavar="HANDS.toml")
    add_pad_normal_arg(p)
    add_orientation_args(p)
    p.add_argument("-o", "--output", default="compare", metavar="DIR", help="output folder (default compare/)")
    add_options(p, "quiet", quiet={"help": "no progress lines"})
    p.set_defaults(func=run_compare)
