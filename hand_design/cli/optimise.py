"""The ``optimise`` command: search a design space from TOML (:mod:`hand_design.study.outputs.optimise` writes it)."""

from __future__ import annotations

import argparse
import logging
import math
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

from .._io import new_output, output_lock
from .common import add_options, cache_for, check_output_dir, setup_logging

if TYPE_CHECKING:
    from ..study.optimise_config import OptimiseConfig


#: The last log line of ``optimise``.
DONE = "best objective %.6f after %d designs (%d chain jobs computed, %d from cache); wrote %d files to %s in %.1f s"


def _config(args: argparse.Namespace) -> OptimiseConfig:
    from ..study.optimise_config import OptimiseConfig

    if args.config is None:
        config = OptimiseConfig.paper(args.case or "1")
    else:
        config = OptimiseConfig.from_file(args.config)
        if args.case is not None:
            c = config.study.case(args.case)
            config = replace(config, objective=replace(config.objective, weights=tuple(c.listed), case=c.name))
    if args.method is not None:
        config = config.with_method(args.method)
    if args.seed is not None:
        config = replace(config, optimiser=replace(config.optimiser, seed=args.seed))
    return config


def parameter_lines(config: OptimiseConfig) -> list[str]:
    """The design parameters of the configuration's source (a template's arguments), one line each."""
    space = config.space
    kinds = space.parameter_kinds
    variables = {v.name: v for v in space.variables}
    rows = []
    for name in (space.parameters or {}) if space.is_template else sorted(kinds):
        v = space.default(name)
        shown = f"{math.degrees(v):.10g} deg" if kinds[name] == "angle" else f"{v:.12g}"
        role = ""
        if name in variables:
            role = "variable" + (" (dependent)" if name in space.dependents else "")
        elif name in space.leader:
            role = f"tied to {space.leader[name]}"
        rows.append((name, kinds[name], shown, role))
    if config.source is not None:
        for name, text in config.source.defaults.items():
            if name not in (space.parameters or {}):
                rows.append((name, "text", repr(text), "non-numeric: not a design parameter"))
    width = max(len(r[0]) for r in rows)
    head = (
        f"# arguments of {config.source.template.path.name}" if config.source is not None
        else "# design parameters of the paper's hand"
    )  # fmt: skip
    return [head, *(f"{n:<{width}}  {k:<6}  {d:<14}  {r}".rstrip() for n, k, d, r in rows)]


def _cmd_optimise(args: argparse.Namespace) -> int:
    from ..study.optimise import check_search, run_optimise
    from ..study.outputs.optimise import write_optimise_outputs
    from ..study.run import run_study
    from ..study.weight_cases import WeightCase

    config = _config(args)  # every input is checked before anything is written
    if args.print_config:
        sys.stdout.write(config.to_toml())
        return 0
    if args.list_parameters:
        sys.stdout.write("\n".join(parameter_lines(config)) + "\n")
        return 0
    setup_logging(args.quiet)
    out = Path(args.output)
    check_search(config, args.executor)  # a search that cannot run is an error before the output folder is made
    t0 = time.perf_counter()
    with new_output(out):  # a run refused (HandDesignError) leaves no folder it made: no lock, no cache entry
        cache = cache_for(args)
        check_output_dir(out, "figures")
        with output_lock(out):
            result = run_optimise(config, cache=cache, executor=args.executor, workers=args.workers, quiet=args.quiet)
            paper = None
            if not args.no_paper and config.source is None:  # a template's space has no paper optimum to compare
                study = replace(config.study, cases=(WeightCase("optimise", *config.objective.weights),))
                paper = run_study(study, cache=cache, executor=args.executor, workers=args.workers, quiet=True)
            written = write_optimise_outputs(result, out, paper)
    if not args.quiet:
        numbers = (result.best.objective, result.search_evaluations, result.stats.computed, result.stats.cached)
        logging.getLogger("hand_design").info(DONE, *numbers, len(written), out, time.perf_counter() - t0)
    return 0


def register(sub: argparse._SubParsersAction) -> None:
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
    p.set_defaults(func=_cmd_optimise)
