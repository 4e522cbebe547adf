"""The single-design commands: ``urdf`` and ``evaluate``.

``urdf`` writes the URDF of one hand design (to stdout or a file);
``evaluate`` computes every chain's metrics and the terms of one (thumb, finger)
design pair and prints them as a table or JSON. :func:`register` adds both
subcommands to the parser.
"""

from __future__ import annotations

import argparse
import sys

from .common import ENGINE_HELP, add_design_args, params_from_args, parse_float


def _cmd_urdf(args: argparse.Namespace) -> int:
    from .._io import atomic_write_text
    from ..urdf import generate_urdf, validate_urdf

    params = params_from_args(args)
    text = generate_urdf(params)
    validate_urdf(text)
    if args.output in (None, "-"):
        sys.stdout.write(text)
    else:
        atomic_write_text(args.output, text)
    return 0


def _settings_from_args(args: argparse.Namespace):
    import math

    from ..engines import check_engine, default_engine
    from ..grid import check_step
    from ..metrics import MetricSettings
    from ..voxels import check_voxel_size

    thumb_step = check_step(parse_float(args.thumb_step, "thumb step"), "thumb joint step")
    finger_step = check_step(parse_float(args.finger_step, "finger step"), "finger joint step")
    voxel = check_voxel_size(parse_float(args.voxel, "voxel size"))
    return MetricSettings(
        thumb_step=math.radians(thumb_step),
        finger_step=math.radians(finger_step),
        voxel_size=voxel,
        engine=check_engine(args.engine or default_engine()),
    )


def _cmd_evaluate(args: argparse.Namespace) -> int:
    import json

    from ..metrics import evaluate_pair
    from ..params import to_degrees

    params = params_from_args(args)
    settings = _settings_from_args(args)
    ev = evaluate_pair(params.thumb, params.finger, settings, params)

    def chain(m) -> dict:
        return {
            "lengths": list(m.lengths),
            "joint_step_deg": to_degrees(m.joint_step),
            "configurations": m.n_configurations,
            "manipulability": m.manipulability,
            "voxels": m.voxels.count,
            "volume": m.volume,
            "sensitivity": m.sensitivity,
        }

    out = {
        "voxel_size": settings.voxel_size,
        "engine": settings.engine,
        "thumb": chain(ev.thumb),
        "fingers": {name: {**chain(m), "overlap": ev.terms.overlaps[name]} for name, m in ev.fingers.items()},
        "terms": ev.terms.as_dict(),
        "feasible": ev.terms.feasible,
    }
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    t = out["thumb"]
    print(f"voxel size {settings.voxel_size:g}, engine {settings.engine}")
    print(f"{'chain':<8}{'lengths':<20}{'configs':>10}{'W':>12}{'volume':>10}{'s':>8}{'overlap':>10}")
    rows = [("thumb", t, None)] + [(n, f, f["overlap"]) for n, f in out["fingers"].items()]
    for name, m, ovr in rows:
        lengths = "/".join(f"{x:.2f}" for x in m["lengths"])
        ovr_s = "" if ovr is None else f"{ovr:10.5f}"
        print(
            f"{name:<8}{lengths:<20}{m['configurations']:>10}{m['manipulability']:>12.6f}"
            f"{m['volume']:>10.5f}{m['sensitivity']:>8.4f}{ovr_s}"
        )
    terms = "  ".join(f"{k}={v:.6g}" for k, v in out["terms"].items())
    print(f"terms: {terms}  feasible={out['feasible']}")
    return 0


def _add_metric_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--thumb-step", default="5", metavar="DEG", help="thumb joint step in degrees (default 5)")
    p.add_argument("--finger-step", default="3", metavar="DEG", help="finger joint step in degrees (default 3)")
    p.add_argument("--voxel", default="0.05", metavar="SIZE", help="voxel edge, fraction of hand length (0.05)")
    p.add_argument(
        "--engine",
        help=ENGINE_HELP,
    )


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``urdf`` and ``evaluate`` subcommands to ``sub``."""
    p = sub.add_parser("urdf", help="write the URDF of a hand design", description="Write the URDF of a hand design.")
    add_design_args(p)
    p.add_argument("-o", "--output", metavar="FILE", help="output file (default: stdout)")
    p.set_defaults(func=_cmd_urdf)

    p = sub.add_parser(
        "evaluate",
        help="metrics and terms of one (thumb, finger) design pair",
        description="Evaluate one (thumb, finger) design pair: every chain's metrics and the pair's terms.",
    )
    add_design_args(p)
    _add_metric_args(p)
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(func=_cmd_evaluate)
