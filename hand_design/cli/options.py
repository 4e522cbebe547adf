"""The options of ``hand-design``'s commands, declared without importing the computation (``--help`` stays fast).

Parsing their values (degrees to radians, checks) is :mod:`hand_design.cli.common`'s.
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING, Any

from ..choices import COLLISIONS, NUMPY_BELOW

if TYPE_CHECKING:
    from ..exceptions import HandDesignError

PROG = "hand-design"
EXIT_USAGE = 2

#: The command-line flags of the library parameters named by :attr:`HandDesignError.fix`.
FLAG_HINTS: dict[str, str] = {
    "ranges": "--range JOINT LO HI",
    "fit_step": "--fit-step (a model file's default: drop --exact-step)",
    "hold": "--hold JOINT=DEG",
    "mimic": "--mimic JOINT=MASTER:MULT:OFFSET",
    "linear_step": "--linear-step SIZE",
    "base": "--base FRAME",
    "step": "a coarser --step (--thumb-step, --finger-step)",
    "pad_normal": "--pad-normal FRAME X Y Z",
    "args": "--arg NAME:=VALUE",
    "tips": "--tip FRAME",
}


def error_line(exc: HandDesignError) -> str:
    """The one-line CLI message of a library error: its message, then the flags that would mend the input."""
    flags = [FLAG_HINTS[f] for f in exc.fix if f in FLAG_HINTS]
    hint = f" (on the command line: {', '.join(flags)})" if flags else ""
    return " ".join(f"{PROG}: error: {exc}{hint}".splitlines())


REFERENCE_THUMB = ("0.17", "0.17", "0.17")
REFERENCE_FINGER = ("0.15", "0.15", "0.15")


def positive_int(text: str) -> int:
    """Argparse type: a whole number >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} must be >= 1")
    return value


#: Help of ``--engine``.
ENGINE_HELP = (
    f"compiled, numpy or reference (Pinocchio per configuration; slow); default: numpy below {NUMPY_BELOW:,} "
    "configurations, else compiled (numpy when numba is missing)"
)
#: Options several commands share, declared once: ``{name: (flags, add_argument keywords)}``.
OPTIONS: dict[str, tuple[tuple[str, ...], dict[str, Any]]] = {
    "quiet": (("--quiet",), {"action": "store_true", "help": "no progress bars or log lines"}),
    "json": (("--json",), {"action": "store_true", "help": "print JSON instead of a table"}),
    "print_config": (("--print-config",), {"action": "store_true", "help": "print the configuration as TOML and exit"}),
    "workers": (
        ("--workers",),
        {"type": positive_int, "metavar": "N", "help": "worker processes (default: all cores)"},
    ),
    "engine": (("--engine",), {"help": ENGINE_HELP}),
    "cache_dir": (
        ("--cache-dir",),
        {
            "metavar": "DIR",
            "help": "per-design cache, shared by every output folder "
            "(default: $HAND_DESIGN_CACHE, else $XDG_CACHE_HOME/hand_design, else ~/.cache/hand_design)",
        },
    ),
    "no_cache": (("--no-cache",), {"action": "store_true", "help": "do not read or write the cache"}),
}


def add_options(p: argparse.ArgumentParser | argparse._ArgumentGroup, *names: str, **overrides: Any) -> None:
    """Add the shared options ``names`` of :data:`OPTIONS` to ``p``; ``overrides``: keywords of each that differ."""
    for name in names:
        flags, kw = OPTIONS[name]
        p.add_argument(*flags, **{**kw, **overrides.get(name, {})})


def add_design_args(p: argparse.ArgumentParser) -> None:
    """Add the thumb and finger length arguments (and the design rule set) to ``p``."""
    parts = {
        "thumb": "metacarpal, proximal, distal (fractions of hand length; ",
        "finger": "proximal, middle, distal (",
    }
    for chain, ref in (("thumb", REFERENCE_THUMB), ("finger", REFERENCE_FINGER)):
        text = f"three {chain} lengths: {parts[chain]}default {' '.join(ref)})"
        p.add_argument(f"--{chain}", nargs="+", metavar="A", default=list(ref), help=text)
    p.add_argument(
        "--set",
        dest="design_set",
        choices=("free", "design", "normalisation"),
        default="free",
        help="membership to enforce: free (sums and positivity only), normalisation "
        "(also the 0.10 minimum) or design (also proximal >= middle >= distal); default free",
    )


def add_study_args(p: argparse.ArgumentParser) -> None:
    """Add ``--config``, the cache arguments and ``--quiet`` to ``p``."""
    p.add_argument("--config", metavar="FILE", help="study configuration (TOML); default: the paper's study")
    add_options(p, "cache_dir", "no_cache", "quiet")


def add_orientation_args(p: argparse.ArgumentParser) -> None:
    """Add ``--bins K`` and ``--opposition DEG`` (orientation bins of the pad normals, opposition tolerance)."""
    p.add_argument(
        "--bins",
        default="64",
        metavar="K",
        help="orientation bins of the pad normals on the sphere (default 64; 0: no orientation metrics)",
    )
    p.add_argument(
        "--opposition",
        default="30",
        metavar="DEG",
        help="opposition tolerance: pads oppose when their normals are at least 180 - DEG apart (default 30)",
    )


def add_pad_normal_arg(p: argparse.ArgumentParser) -> None:
    """Add ``--pad-normal FRAME X Y Z`` (or ``FRAME flexion``, ``FRAME -flexion``), repeatable."""
    p.add_argument(
        "--pad-normal",
        dest="pad_normals",
        nargs="+",
        action="append",
        metavar=("FRAME", "X"),
        help="pad normal of tip FRAME: X Y Z in FRAME's coordinates, or 'flexion' (the direction the tip moves "
        "when the distal joint flexes, towards the opposing tips), or '-flexion' (its opposite); gives the tip a "
        "reachability index and, with the thumb's, an opposable overlap (repeatable)",
    )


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
