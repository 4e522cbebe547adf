"""The parsers of ``hand-design``'s commands.

Each names its handler ``"module:function"`` (a module of this package), imported only when the command runs, so
that ``--help`` imports none of the computation.
"""

from __future__ import annotations

import argparse
import functools
import importlib
from typing import Any

from ..exceptions import HandDesignError
from .options import (
    REFERENCE_FINGER,
    REFERENCE_THUMB,
    add_design_args,
    add_model_args,
    add_options,
    add_orientation_args,
    add_pad_normal_arg,
    add_study_args,
)

#: Bounds of ``--points``.
POINTS_RANGE = (10, 1_000_000)

#: What installs each optional (or separately installable) package a command may import when it runs.
INSTALL = {
    "cma": "'hand_design[optimise]'",
    "pymoo": "'hand_design[optimise]'",
    "pyarrow": "'hand_design[parquet]'",
    "mujoco": "'hand_design[mjcf]'",
    "dask": "'dask[distributed]'",
    "distributed": "'dask[distributed]'",
    **{name: name for name in ("matplotlib", "meshcat", "trimesh", "yourdfpy", "xacro", "coal", "psutil", "tqdm")},
}


def _run(target: str, args: argparse.Namespace) -> Any:
    module, _, name = target.partition(":")
    try:
        return getattr(importlib.import_module(f"{__package__}.{module}"), name)(args)
    except ImportError as exc:  # a missing package a command needs: one line naming it, not a traceback
        missing = (exc.name or "").partition(".")[0]
        if missing not in INSTALL:
            raise
        raise HandDesignError(
            f"this command needs the package {missing!r}, which is not installed: pip install {INSTALL[missing]}"
        ) from None


def _handler(target: str) -> Any:
    """The handler ``target`` (``"module:function"`` of this package): imported when it is called."""
    return functools.partial(_run, target)


def _add_metric_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--thumb-step", default="5", metavar="DEG", help="thumb joint step in degrees (default 5)")
    p.add_argument("--finger-step", default="3", metavar="DEG", help="finger joint step in degrees (default 3)")
    p.add_argument("--voxel", default="0.05", metavar="SIZE", help="voxel edge, fraction of hand length (0.05)")
    add_orientation_args(p)
    add_options(p, "engine")


def register_design(sub: argparse._SubParsersAction) -> None:
    """Add the ``urdf`` and ``evaluate`` subcommands to ``sub``."""
    p = sub.add_parser("urdf", help="write the URDF of a hand design", description="Write the URDF of a hand design.")
    add_design_args(p)
    p.add_argument("-o", "--output", metavar="FILE", help="output file (default: stdout)")
    p.set_defaults(func=_handler("design:_cmd_urdf"))

    p = sub.add_parser(
        "evaluate",
        help="metrics and terms of one (thumb, finger) design pair",
        description="Evaluate one (thumb, finger) design pair: every chain's metrics and the pair's terms.",
    )
    add_design_args(p)
    _add_metric_args(p)
    add_options(p, "json")
    p.set_defaults(func=_handler("design:_cmd_evaluate"))


def register_study(sub: argparse._SubParsersAction) -> None:
    """Add the ``reproduce`` and ``resolution`` subcommands to ``sub``."""
    p = sub.add_parser(
        "reproduce",
        help="run the paper study (or a configured one) end to end",
        description="Run the study: evaluate both design sets, normalise, search every weight case, "
        "and write tables, URDFs of the optima and a report.",
    )
    p.add_argument("-o", "--output", default="results", metavar="DIR", help="output directory (default: results)")
    add_study_args(p)
    add_options(p, "print_config")
    p.add_argument(
        "--weights",
        nargs="+",
        action="append",
        metavar="C",
        help="add a weight case C1 C2 C3 [C4] (repeatable; named by the next free case number; "
        "C4 weights the opposable overlap z2p, default 0)",
    )
    p.add_argument(
        "--overlap-term",
        choices=("z2o", "z2p"),
        help="the overlap term of z2: z2o (the paper's overlap; default) or z2p (the opposable overlap, "
        "where the thumb and finger pads can face each other, replaces it); overrides [search] overlap_term",
    )
    p.add_argument(
        "--executor",
        choices=("serial", "processes", "dask"),
        help="design sweep executor (default: processes on more than one core)",
    )
    p.add_argument(
        "--scheduler",
        metavar="tcp://HOST:PORT",
        help="with --executor dask: a running dask.distributed scheduler (default: start a LocalCluster)",
    )
    add_options(
        p, "workers", workers={"help": "worker processes (default: all cores; at most 4 per core and 1 per design)"}
    )
    p.add_argument("--resolution", action="store_true", help="also run the resolution study")
    p.add_argument(
        "--table-format",
        choices=("csv", "parquet"),
        default="csv",
        help="designs and pairs tables as csv (default) or parquet (needs pyarrow: pip install 'hand_design[parquet]')",
    )
    p.set_defaults(func=_handler("study:_cmd_reproduce"))

    p = sub.add_parser(
        "resolution",
        help="the resolution and voxel study of the reference design",
        description="Tabulate the workspace volume of the thumb and the index finger by voxel size and "
        "joint step, and mark the chosen step of each voxel size.",
    )
    p.add_argument("-o", "--output", metavar="DIR", help="also write resolution.json here")
    add_study_args(p)
    add_options(p, "json")
    p.set_defaults(func=_handler("study:_cmd_resolution"))


def register_optimise(sub: argparse._SubParsersAction) -> None:
    """Add the ``optimise`` subcommand to ``sub``."""
    p = sub.add_parser(
        "optimise",
        help="search a design space (TOML) with exhaustive search, CMA-ES or NSGA-II",
        description="Search a design space of template parameters (the paper hand's phalanx lengths of each "
        "finger, base positions and orientations, joint ranges; or any Xacro template's arguments, with "
        "[hand] model = ...) and write the best design's URDF, every evaluated design, the Pareto front, a "
        "convergence plot and a report (against the paper's optimum, on the paper hand).",
    )
    p.add_argument("--config", metavar="FILE", help="design space and search (TOML); default: the paper's space")
    p.add_argument("-o", "--output", default="optimise", metavar="DIR", help="output directory (default: optimise)")
    add_options(p, "print_config")
    p.add_argument(
        "--list-parameters", action="store_true", help="print the design parameters (template arguments) and exit"
    )
    p.add_argument("--method", choices=("exhaustive", "cmaes", "nsga2"), help="override [optimiser] method")
    p.add_argument("--seed", type=int, metavar="N", help="override [optimiser] seed")
    p.add_argument("--case", metavar="NAME", help="use the weights of weight case NAME (of [cases])")
    p.add_argument(
        "--executor", choices=("serial", "processes"), help="design evaluation (default: processes on >1 core)"
    )
    add_options(p, "workers")
    p.add_argument("--no-paper", action="store_true", help="skip the paper study the report compares with")
    add_options(p, "cache_dir", "no_cache", "quiet")
    p.set_defaults(func=_handler("optimise:_cmd_optimise"))


def register_model(sub: argparse._SubParsersAction) -> None:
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
    p.set_defaults(func=_handler("model:run_command"))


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
    p.set_defaults(func=_handler("model:run_compare"))


def register_show(sub: argparse._SubParsersAction) -> None:
    """Add the ``show`` subcommand (``show --model`` included) to ``sub``."""
    p = sub.add_parser(
        "show",
        help="show a design, or any hand model, in meshcat with its workspaces, overlap and opposable-overlap voxels",
        description="Show a hand in meshcat (loopback only): the hand, each chain's workspace "
        "(its voxels coloured by the orientation reachability index, or its fingertip positions), the "
        "thumb-finger overlap voxels and, among them, those where the pads can oppose. Without --model, a design "
        "of the paper hand (by default the reference design); with --model FILE, any URDF, Xacro template "
        "(--arg NAME:=VALUE) or MJCF file, its chains picked and sampled as for evaluate-model.",
    )
    p.add_argument("--case", help="show the optimum of this weight case (from RESULTS/summary.json, else computed)")
    p.add_argument("--thumb", nargs="+", metavar="A", default=list(REFERENCE_THUMB), help="thumb lengths")
    p.add_argument("--finger", nargs="+", metavar="A", default=list(REFERENCE_FINGER), help="finger lengths")
    p.add_argument("--compare-case", metavar="N", help="also show this case's optimum, offset beside it")
    p.add_argument("--compare-thumb", nargs="+", metavar="A", help="also show a second design (thumb lengths)")
    p.add_argument("--compare-finger", nargs="+", metavar="A", help="... and its finger lengths")
    p.add_argument(
        "--pose",
        choices=("open", "zero", "grasp", "mid", "lower", "upper"),
        help="named pose: open (the default), zero or grasp of the paper hand; mid, lower or upper from the joint "
        "limits; with --model: mid (the default), zero (clipped into the limits), lower or upper",
    )
    p.add_argument(
        "--q", action="append", metavar="CHAIN=DEG,...", help="joint values of one chain in degrees (repeatable)"
    )
    p.add_argument(
        "--points",
        default="20000",
        metavar="N",
        help=f"points per workspace cloud of fingertip positions (--color-by chain, or a workspace without "
        f"orientation bins), {POINTS_RANGE[0]:,} to {POINTS_RANGE[1]:,} (default 20,000)",
    )
    p.add_argument("--thumb-step", metavar="DEG", help="paper hand: thumb joint step (default: config)")
    p.add_argument("--finger-step", metavar="DEG", help="paper hand: finger joint step (default: config)")
    p.add_argument(
        "--color-by",
        choices=("reachability", "chain"),
        default="reachability",
        help="reachability (the default): one point per workspace voxel, coloured (viridis) by the fraction of "
        "pad-normal orientation bins reached there; chain: the fingertip positions in each chain's colour "
        "(workspaces without orientation bins, such as a model's tips without --pad-normal, are always coloured "
        "by chain)",
    )
    p.add_argument(
        "--hide-colliding",
        action="store_true",
        help="with collisions tested: leave out the colliding configurations (by default drawn apart, dimmed, as "
        "colliding/<chain>)",
    )
    p.add_argument("--results", default="results", metavar="DIR", help="where reproduce wrote summary.json")
    p.add_argument(
        "--html", metavar="FILE", help="write the scene as a self-contained HTML file (- is stdout) and exit"
    )
    g = p.add_argument_group(
        "any hand model (the options of evaluate-model; --voxel, --bins and --opposition apply to the paper hand "
        "too, where they default to the config's)"
    )
    g.add_argument(
        "--model", "--urdf", dest="model", metavar="FILE", help="show this URDF, Xacro template or MJCF file"
    )
    add_model_args(g, thumb_flag="--thumb-tip", length=False)  # type: ignore[arg-type]
    g.add_argument(
        "--joint",
        action="append",
        metavar="JOINT=VALUE",
        help="draw this joint at VALUE (degrees; prismatic: model units)",
    )
    g.add_argument(
        "--package-dir",
        action="append",
        metavar="DIR",
        help="where to look for package://NAME meshes: a folder NAME or a folder holding it (repeatable); the "
        "model's folder, its ancestors and their children are searched too",
    )
    add_study_args(p)
    # --voxel, --bins and --opposition not given: the paper hand takes the config's, a model evaluate-model's.
    shared = ("model", "step", "voxel", "bins", "opposition")
    only = {a.dest: a.option_strings[0] for a in g._group_actions if a.dest not in shared}
    p.set_defaults(func=_handler("show:_cmd_show"), bins=None, opposition=None, model_only=only)


#: Every command's parser, in the order ``--help`` lists them.
REGISTERS = (register_design, register_study, register_optimise, register_model, register_compare, register_show)
