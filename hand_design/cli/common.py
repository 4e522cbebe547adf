"""Helpers shared by several ``hand-design`` commands.

The program name and usage exit status, the reference lengths, the argument
groups common to several subcommands (design lengths, study configuration and
cache), their conversion to parameters and configurations, logging set-up and
the checks of output files and directories. Heavy modules are imported inside
the functions, so that building the parser stays cheap.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from ..params import HandParameters
    from ..study.config import StudyConfig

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


def _params_from_args(args: argparse.Namespace) -> HandParameters:
    from ..design_sets import (
        FINGER_DESIGN_RULE,
        FINGER_NORMALISATION_RULE,
        THUMB_DESIGN_RULE,
        THUMB_NORMALISATION_RULE,
    )
    from ..params import HandParameters, parse_lengths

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


def _parse_float(text: str, what: str) -> float:
    from ..exceptions import InvalidParameterError

    try:
        return float(text)
    except ValueError:
        raise InvalidParameterError(f"{what} {text!r} is not a number") from None


def _setup_logging(quiet: bool) -> None:
    import logging

    logger = logging.getLogger("hand_design")
    if not logger.handlers:
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter(f"{PROG}: %(message)s"))
        logger.addHandler(handler)
    logger.setLevel(logging.WARNING if quiet else logging.INFO)
    logger.propagate = False


def _load_config(args: argparse.Namespace) -> StudyConfig:
    from ..study.config import StudyConfig

    config = StudyConfig() if args.config is None else StudyConfig.from_file(args.config)
    weights: list[tuple[float, float, float]] = []
    for w in getattr(args, "weights", None) or []:
        from ..exceptions import InvalidWeightsError

        if len(w) != 3:
            raise InvalidWeightsError("--weights", w)
        try:
            c1, c2, c3 = (float(x) for x in w)
            weights.append((c1, c2, c3))
        except ValueError:
            raise InvalidWeightsError("--weights", w) from None
    return config.with_weights(*weights) if weights else config


def _cache_for(args: argparse.Namespace, output):
    from ..study.sweep import cache_root

    return cache_root(output, args.cache_dir, not args.no_cache)


def _check_output_dir(out) -> None:  # type: ignore[no-untyped-def]
    from ..exceptions import OutputError

    if out.exists() and not out.is_dir():
        raise OutputError(f"output {str(out)!r} exists and is not a directory")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create output directory {str(out)!r}: {exc.strerror or exc}") from exc
    import os

    if not os.access(out, os.W_OK):
        raise OutputError(f"output directory {str(out)!r} is not writable")


def _check_output_file(path: Path) -> None:
    import os

    from ..exceptions import OutputError

    parent = path.parent if str(path.parent) else type(path)(".")
    if path.is_dir():
        raise OutputError(f"cannot write {str(path)!r}: it is a directory")
    if not parent.is_dir() or not os.access(parent, os.W_OK):
        raise OutputError(f"cannot write {str(path)!r}: directory {str(parent)!r} is missing or not writable")


def _add_study_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", metavar="FILE", help="study configuration (TOML); default: the paper's study")
    p.add_argument("--cache-dir", metavar="DIR", help="per-design cache (default: OUTPUT/cache)")
    p.add_argument("--no-cache", action="store_true", help="do not read or write the cache")
    p.add_argument("--quiet", action="store_true", help="no progress bars or log lines")


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} must be >= 1")
    return value
