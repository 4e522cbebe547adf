"""The ``show`` command: a hand design, or any hand model, in meshcat (served, or written as HTML with a legend)."""

from __future__ import annotations

import argparse
import contextlib
import json
import signal
import sys
import threading
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from .._io import atomic_write_text, read_bounded
from ..exceptions import HandDesignError, InvalidParameterError
from ..hand_parameters import HandParameters
from ..model import HandModel
from ..params import parse_lengths
from ..study.run import run_study
from ..viz.draw import draw, frame_camera, open_viewer
from ..viz.legend import color_scale, legend_html, legend_lines, with_legend
from ..viz.pose import LIMIT_POSES
from ..viz.scene import DesignScene, model_scene, paper_scene, parse_q
from ..viz.server import MeshcatServer
from .chains import hand_from_args, source_from_args
from .commands import POINTS_RANGE
from .common import cache_for, check_output_file, load_config, parse_int, sampling_from_args, setup_logging
from .options import REFERENCE_FINGER, REFERENCE_THUMB

if TYPE_CHECKING:
    from ..study.config import StudyConfig


#: Largest ``summary.json`` read by ``show --case`` (bytes); the paper study's is about 20 KiB.
MAX_SUMMARY_BYTES = 2**26


def _summary_optimum(path: Path, case: str, hand: HandParameters) -> tuple[tuple[float, ...], tuple[float, ...]] | None:
    """Lengths of case ``case``'s optimum in the ``summary.json`` at ``path``; None when it has no such case.

    Raises InvalidParameterError when the file cannot be read, is no summary, or its optimum does not fit ``hand``.
    """

    def bad(why: str) -> InvalidParameterError:
        return InvalidParameterError(
            f"{str(path)!r} is not a study summary ({why}); run 'hand-design reproduce' again, "
            "or give --results the folder it wrote",
            name="--results",
            value=str(path),
        )

    try:
        doc = json.loads(read_bounded(path, MAX_SUMMARY_BYTES).decode("utf-8"))
    except OSError as exc:
        raise InvalidParameterError(
            f"cannot read {str(path)!r}: {exc.strerror or exc}", name="--results", value=str(path)
        ) from exc
    except ValueError as exc:  # too large, not UTF-8 (UnicodeDecodeError), not JSON (JSONDecodeError)
        raise bad(str(exc).splitlines()[0][:120]) from None
    except RecursionError:
        raise bad("nested too deeply") from None
    cases = doc.get("cases") if isinstance(doc, dict) else None
    if not isinstance(cases, dict):
        raise bad("no 'cases' table")
    if case not in cases:
        return None
    entry = cases[case]
    lengths = []
    for chain in ("thumb", "finger"):
        value = entry.get(chain) if isinstance(entry, dict) else None
        if not (isinstance(value, list) and len(value) == 3 and all(type(x) in (int, float) for x in value)):
            raise bad(f"cases.{case}.{chain} is not a list of 3 numbers")
        lengths.append(tuple(float(x) for x in value))
    try:
        hand.with_lengths(thumb=lengths[0], finger=lengths[1])
    except HandDesignError as exc:
        raise bad(f"the optimum of case {case} does not fit the configured hand: {exc}") from None
    return lengths[0], lengths[1]


def _design_for_case(
    args: argparse.Namespace, config: StudyConfig, case: str
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Lengths of a case's optimum: from RESULTS/summary.json, or by running the study."""
    config.case(case)  # raises UnknownNameError
    summary_path = Path(args.results) / "summary.json"
    if summary_path.is_file():
        found = _summary_optimum(summary_path, case, config.hand)
        if found is not None:
            return found
    setup_logging(args.quiet)
    result = run_study(config, cache=cache_for(args), quiet=args.quiet)
    opt = result.optima[case]
    return opt.thumb, opt.finger


def _cmd_show(args: argparse.Namespace) -> int:
    if args.html not in (None, "-"):
        check_output_file(Path(args.html))
    points = parse_int(args.points, "--points", *POINTS_RANGE)
    if args.model is not None:
        return _show_model(args, points)
    given = [flag for dest, flag in args.model_only.items() if getattr(args, dest, None)]
    if given:
        raise InvalidParameterError(
            f"{given[0]} is an option of a hand model: give the model with --model FILE (URDF, Xacro or MJCF)",
            name=given[0],
        )
    config = load_config(args)
    base = config.hand

    def design(case: str | None, thumb: Sequence[str], finger: Sequence[str], label: str) -> tuple[HandParameters, str]:
        if case is not None:
            t, f = _design_for_case(args, config, str(case))
            return base.with_lengths(thumb=t, finger=f), f"case {case}: thumb {t}, finger {f}"
        t = parse_lengths("thumb", thumb)
        f = parse_lengths("finger", finger)
        return HandParameters(**{**base.__dict__, "thumb": t, "finger": f}), f"{label}: thumb {t}, finger {f}"

    settings = sampling_from_args(argparse.Namespace(**{**vars(args), "step": None}), config.metrics)
    params, label = design(args.case, args.thumb, args.finger, "design")
    q = parse_q(args.q or [], HandModel.from_parameters(params))
    pose = args.pose or "open"
    apart = not args.hide_colliding
    scenes = [paper_scene(params, settings, q=q, pose_name=pose, points=points, label=label, colliding=apart)]
    if args.compare_case is not None or args.compare_thumb is not None or args.compare_finger is not None:
        cparams, clabel = design(
            args.compare_case,
            args.compare_thumb or list(REFERENCE_THUMB),
            args.compare_finger or list(REFERENCE_FINGER),
            "compare",
        )
        scenes.append(
            paper_scene(
                cparams, settings, q=q, pose_name=pose, points=points, label=clabel, offset=(1.5, 0, 0), colliding=apart
            )
        )
    return _serve(args, scenes)


def _show_model(args: argparse.Namespace, points: int) -> int:
    """``show --model FILE``: the chains of the shared model options, evaluated as ``evaluate-model`` does."""
    pose = args.pose or "mid"
    if pose not in LIMIT_POSES:
        raise InvalidParameterError(
            f"--pose {pose} is a pose of the paper hand; with --model use {', '.join(LIMIT_POSES)}"
        )
    if args.q:
        raise InvalidParameterError("--q sets the paper hand's chains; with --model use --joint JOINT=DEG")
    sampling_from_args(args)  # the flags' values are checked before the model is read
    source = source_from_args(args, args.model)
    hand, spec, sampling = hand_from_args(args, HandModel.load(source))
    scene, ev = model_scene(
        hand, spec, sampling, points=points, pose_name=pose, joint_items=args.joint or (),
        package_dirs=args.package_dir or (), label=source.describe() if source.args else source.path.name,
        colliding=not args.hide_colliding,
    )  # fmt: skip
    if not args.quiet:
        print(f"voxel size {ev.voxel_size:.6g} ({ev.voxel_source})", file=sys.stderr)
    return _serve(args, [scene])


@contextlib.contextmanager
def _hangup_stops() -> Iterator[None]:
    """Inside the block (on the main thread), SIGTERM and SIGHUP raise KeyboardInterrupt, like Ctrl-C."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(_signum: int, _frame: object) -> None:
        raise KeyboardInterrupt

    saved = {sig: signal.signal(sig, interrupt) for sig in (signal.SIGTERM, signal.SIGHUP)}
    try:
        yield
    finally:
        for sig, handler in saved.items():
            signal.signal(sig, handler)


def _serve(args: argparse.Namespace, scenes: Sequence[DesignScene]) -> int:
    """Draw the scenes into a loopback meshcat server; write --html, or serve until Ctrl-C (or SIGTERM, SIGHUP)."""
    color_by = args.color_by
    # None for colours by chain, or when no voxel set has orientation bins (a URDF's tips have no pad normal)
    scale = color_scale(scenes) if color_by == "reachability" else None
    with _hangup_stops(), MeshcatServer.start() as server:
        vis = open_viewer(server.zmq_url)
        lines = []
        for i, sc in enumerate(scenes):
            lines += draw(vis, sc, prefix="" if i == 0 else "compare/", color_by=color_by, scale=scale)
        # Frame the hands with their clouds; a side-by-side comparison is seen from the front.
        frame_camera(
            vis,
            scenes,
            direction=(1.0, 1.3, 0.9) if len(scenes) == 1 else (0.15, 1.0, 0.35),
            workspace_voxels=scale is not None,
        )
        if not args.quiet:
            for line in [*lines, *legend_lines(scenes, color_by, scale)]:
                print(line, file=sys.stderr)
        if args.html is not None:
            html = with_legend(vis.static_html(), legend_html(scenes, color_by, scale))
            if args.html == "-":
                sys.stdout.write(html)
            else:
                atomic_write_text(args.html, html)
                print(f"wrote {args.html}")
            return 0
        with contextlib.suppress(KeyboardInterrupt):  # the URL line included: a signal may come as soon as it is out
            print(f"meshcat: {server.web_url}  (Ctrl-C to stop)", flush=True)
            while server.process.poll() is None:
                time.sleep(0.2)
    return 0
