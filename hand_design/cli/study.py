"""The study commands: ``reproduce`` (the whole study) and ``resolution`` (volume by voxel size and joint step)."""

from __future__ import annotations

import argparse
import contextlib
import logging
import math
import sys
import time
from pathlib import Path

from .._io import atomic_write_text, new_output, output_lock, remove_temporary, staging
from ..exceptions import InvalidParameterError
from ..params import json_text
from ..study import run  # run.run_study looked up when called (tests replace it)
from ..study.outputs import remove_leftovers, write_figures, write_outputs
from ..study.outputs.tables import check_table_format
from ..study.resolution import resolution_study
from .common import cache_for, check_output_dir, load_config, setup_logging


def _cmd_reproduce(args: argparse.Namespace) -> int:
    config = load_config(args)  # every input is checked before anything is written
    if args.print_config:
        sys.stdout.write(config.to_toml())
        return 0
    if args.scheduler is not None:
        if args.executor not in (None, "dask"):
            raise InvalidParameterError(f"--scheduler needs --executor dask, not {args.executor!r}")
        args.executor = "dask"
    check_table_format(args.table_format)
    setup_logging(args.quiet)
    out = Path(args.output)
    t0 = time.perf_counter()
    with new_output(out):  # a run refused (HandDesignError) leaves no folder it made
        cache = cache_for(args)
        check_output_dir(out, "figures", "urdf")
        with output_lock(out):  # a second run on this folder is an error until this one ends
            remove_leftovers(out)
            where = {"executor": args.executor, "workers": args.workers, "scheduler": args.scheduler}
            result = run.run_study(config, cache=cache, **where, quiet=args.quiet, with_resolution=args.resolution)
            with staging((out, out / "figures", out / "urdf")):  # every file appears at once, at the end
                figures = write_figures(result, out / "figures")
                written = write_outputs(result, out, figures=figures, cache=cache, table_format=args.table_format)
    if not args.quiet:
        stats = (time.perf_counter() - t0, result.stats.computed, result.stats.cached)
        done = "wrote %d files to %s in %.1f s (%d designs computed, %d from cache)"
        logging.getLogger("hand_design").info(done, len(written), out, *stats)
    return 0


def _cmd_resolution(args: argparse.Namespace) -> int:
    config = load_config(args)
    setup_logging(args.quiet)
    out = None if args.output is None else Path(args.output)
    with contextlib.nullcontext() if out is None else new_output(out):
        cache = cache_for(args)
        if out is not None:
            check_output_dir(out)
        with contextlib.nullcontext() if out is None else output_lock(out):
            if out is not None:
                remove_temporary(out, ("resolution.json",))
            study = resolution_study(config, cache=cache)
            doc = study.as_dict(config.resolution.tolerance)
            if out is not None:
                atomic_write_text(out / "resolution.json", json_text(doc) + "\n")
    if args.json:
        print(json_text(doc))
        return 0
    steps = sorted({r.joint_step for r in study.rows}, reverse=True)
    print(f"workspace volume by joint step (deg); * = chosen (within {100 * config.resolution.tolerance:g}%)")
    print(f"{'chain':<7}{'voxel':>7}" + "".join(f"{math.degrees(s):>11.0f}" for s in steps))
    for chain in ("thumb", "index"):
        for size in config.resolution.voxel_sizes:
            c = study.choice(chain, size)
            marks = ["*" if (st == c.joint_step and c.converged) else " " for st in steps]
            cells = [f"{study.volume(chain, size, st):>10.5f}{m}" for st, m in zip(steps, marks)]
            print(f"{chain:<7}{size:>7g}" + "".join(cells))
    return 0
