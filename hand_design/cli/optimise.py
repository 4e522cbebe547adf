"""The ``optimise`` command: search a design space from TOML (:mod:`hand_design.study.outputs.optimise` writes it)."""

from __future__ import annotations

import argparse
import logging
import math
import sys
import time
from dataclasses import replace
from pathlib import Path

from .._io import new_output, output_lock
from ..study import optimise, run  # their functions looked up when called (tests replace them)
from ..study.optimise_config import OptimiseConfig
from ..study.outputs.optimise import write_optimise_outputs
from ..study.weight_cases import WeightCase
from .common import cache_for, check_output_dir, setup_logging

#: The last log line of ``optimise``.
DONE = "best objective %.6f after %d designs (%d chain jobs computed, %d from cache); wrote %d files to %s in %.1f s"


def _config(args: argparse.Namespace) -> OptimiseConfig:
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
    config = _config(args)  # every input is checked before anything is written
    if args.print_config:
        sys.stdout.write(config.to_toml())
        return 0
    if args.list_parameters:
        sys.stdout.write("\n".join(parameter_lines(config)) + "\n")
        return 0
    setup_logging(args.quiet)
    out = Path(args.output)
    optimise.check_search(config, args.executor)  # a search that cannot run: an error before the folder is made
    t0 = time.perf_counter()
    with new_output(out):  # a run refused (HandDesignError) leaves no folder it made: no lock, no cache entry
        cache = cache_for(args)
        check_output_dir(out, "figures")
        with output_lock(out):
            where = {"executor": args.executor, "workers": args.workers}
            result = optimise.run_optimise(config, cache=cache, **where, quiet=args.quiet)
            paper = None
            if not args.no_paper and config.source is None:  # a template's space has no paper optimum to compare
                study = replace(config.study, cases=(WeightCase("optimise", *config.objective.weights),))
                paper = run.run_study(study, cache=cache, executor=args.executor, workers=args.workers, quiet=True)
            written = write_optimise_outputs(result, out, paper)
    if not args.quiet:
        numbers = (result.best.objective, result.search_evaluations, result.stats.computed, result.stats.cached)
        logging.getLogger("hand_design").info(DONE, *numbers, len(written), out, time.perf_counter() - t0)
    return 0
