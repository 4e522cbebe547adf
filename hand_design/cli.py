"""Command-line interface: ``hand-design <command> ...``.

Every :class:`~hand_design.exceptions.HandDesignError` becomes a one-line
message on stderr and exit status 2, with no traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

from .exceptions import HandDesignError

PROG = "hand-design"
EXIT_USAGE = 2

REFERENCE_THUMB = ("0.17", "0.17", "0.17")
REFERENCE_FINGER = ("0.15", "0.15", "0.15")


def _add_design_args(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--thumb",
        nargs="+",
        metavar="A",
        default=list(REFERENCE_THUMB),
        help="three thumb lengths: metacarpal, proximal, distal (fractions of hand length; default 0.17 0.17 0.17)",
    )
    p.add_argument(
        "--finger",
        nargs="+",
        metavar="A",
        default=list(REFERENCE_FINGER),
        help="three finger lengths: proximal, middle, distal (default 0.15 0.15 0.15)",
    )
    p.add_argument(
        "--set",
        dest="design_set",
        choices=("free", "design", "normalisation"),
        default="free",
        help="membership to enforce: free (sums and positivity only), normalisation "
        "(also the 0.10 minimum) or design (also proximal >= middle >= distal); default free",
    )


def _params_from_args(args: argparse.Namespace):
    from .design_sets import (
        FINGER_DESIGN_RULE,
        FINGER_NORMALISATION_RULE,
        THUMB_DESIGN_RULE,
        THUMB_NORMALISATION_RULE,
    )
    from .params import HandParameters, parse_lengths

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


def _cmd_urdf(args: argparse.Namespace) -> int:
    from ._io import atomic_write_text
    from .urdf import generate_urdf, validate_urdf

    params = _params_from_args(args)
    text = generate_urdf(params)
    validate_urdf(text)
    if args.output in (None, "-"):
        sys.stdout.write(text)
    else:
        atomic_write_text(args.output, text)
    return 0


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of ``hand-design``."""
    parser = argparse.ArgumentParser(
        prog=PROG,
        description="Kinematic design of multi-fingered robot hands from potential dexterity.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    p = sub.add_parser("urdf", help="write the URDF of a hand design", description="Write the URDF of a hand design.")
    _add_design_args(p)
    p.add_argument("-o", "--output", metavar="FILE", help="output file (default: stdout)")
    p.set_defaults(func=_cmd_urdf)

    for register in _EXTRA_COMMANDS:
        register(sub)
    return parser


#: Functions that add further subcommands (filled by later modules).
_EXTRA_COMMANDS: list[Callable[[argparse._SubParsersAction], None]] = []


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI and return its exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except HandDesignError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
