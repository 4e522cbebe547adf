"""The ``evaluate-model`` command (alias ``evaluate-urdf``) and ``compare``: any URDF, MJCF or Xacro hand."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from ..exceptions import InvalidParameterError
from ..hand_metrics import evaluate_hand
from ..params import json_text
from .chains import hand_from_args, load_model
from .common import orientation_from_args, pad_normals_from_args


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
