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


def _parse_float(text: str, what: str) -> float:
    from .exceptions import InvalidParameterError

    try:
        return float(text)
    except ValueError:
        raise InvalidParameterError(f"{what} {text!r} is not a number") from None


def _settings_from_args(args: argparse.Namespace):
    import math

    from .grid import check_step
    from .metrics import MetricSettings, check_engine
    from .voxels import check_voxel_size

    thumb_step = check_step(_parse_float(args.thumb_step, "thumb step"), "thumb joint step")
    finger_step = check_step(_parse_float(args.finger_step, "finger step"), "finger joint step")
    voxel = check_voxel_size(_parse_float(args.voxel, "voxel size"))
    return MetricSettings(
        thumb_step=math.radians(thumb_step),
        finger_step=math.radians(finger_step),
        voxel_size=voxel,
        engine=check_engine(args.engine),
    )


def _cmd_evaluate(args: argparse.Namespace) -> int:
    import json
    import math

    from .metrics import evaluate_pair

    params = _params_from_args(args)
    settings = _settings_from_args(args)
    ev = evaluate_pair(params.thumb, params.finger, settings, params)

    def chain(m) -> dict:
        return {
            "lengths": list(m.lengths),
            "joint_step_deg": float(f"{math.degrees(m.joint_step):.12g}"),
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
        default="batched",
        help="batched (default) or reference (Pinocchio per configuration; slow)",
    )


def _setup_logging(quiet: bool) -> None:
    import logging

    logger = logging.getLogger("hand_design")
    if not logger.handlers:
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter(f"{PROG}: %(message)s"))
        logger.addHandler(handler)
    logger.setLevel(logging.WARNING if quiet else logging.INFO)
    logger.propagate = False


def _load_config(args: argparse.Namespace):
    from .study.config import StudyConfig

    config = StudyConfig() if args.config is None else StudyConfig.from_file(args.config)
    weights: list[tuple[float, float, float]] = []
    for w in getattr(args, "weights", None) or []:
        from .exceptions import InvalidWeightsError

        if len(w) != 3:
            raise InvalidWeightsError("--weights", w)
        try:
            c1, c2, c3 = (float(x) for x in w)
            weights.append((c1, c2, c3))
        except ValueError:
            raise InvalidWeightsError("--weights", w) from None
    return config.with_weights(*weights) if weights else config


def _cache_for(args: argparse.Namespace, output):
    from .study.sweep import cache_root

    return cache_root(output, args.cache_dir, not args.no_cache)


def _cmd_reproduce(args: argparse.Namespace) -> int:
    import time
    from pathlib import Path

    from .study.report import write_outputs
    from .study.run import run_study

    config = _load_config(args)
    if args.print_config:
        sys.stdout.write(config.to_toml())
        return 0
    _setup_logging(args.quiet)
    if args.scheduler is not None:
        if args.executor not in (None, "dask"):
            from .exceptions import InvalidParameterError

            raise InvalidParameterError(f"--scheduler needs --executor dask, not {args.executor!r}")
        args.executor = "dask"
    out = Path(args.output)
    _check_output_dir(out)
    t0 = time.perf_counter()
    result = run_study(
        config,
        cache=_cache_for(args, out),
        executor=args.executor,
        workers=args.workers,
        scheduler=args.scheduler,
        quiet=args.quiet,
        with_resolution=args.resolution,
    )
    from .figures import write_figures

    figures = write_figures(result, out / "figures")
    written = write_outputs(result, out, figures=figures)
    if not args.quiet:
        import logging

        logging.getLogger("hand_design").info(
            "wrote %d files to %s in %.1f s (%d designs computed, %d from cache)",
            len(written),
            out,
            time.perf_counter() - t0,
            result.stats.computed,
            result.stats.cached,
        )
    return 0


def _check_output_dir(out) -> None:  # type: ignore[no-untyped-def]
    from .exceptions import OutputError

    if out.exists() and not out.is_dir():
        raise OutputError(f"output {str(out)!r} exists and is not a directory")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create output directory {str(out)!r}: {exc.strerror or exc}") from exc
    import os

    if not os.access(out, os.W_OK):
        raise OutputError(f"output directory {str(out)!r} is not writable")


def _cmd_resolution(args: argparse.Namespace) -> int:
    import json
    import math
    from pathlib import Path

    from ._io import atomic_write_text
    from .study.resolution import resolution_study

    config = _load_config(args)
    _setup_logging(args.quiet)
    out = None if args.output is None else Path(args.output)
    if out is not None:
        _check_output_dir(out)
    cache = _cache_for(args, out) if out is not None or args.cache_dir else _cache_for(args, ".")
    if out is None and args.cache_dir is None:
        from .study.cache import DesignCache

        cache = DesignCache(None)
    study = resolution_study(config, cache=cache)
    doc = {
        "rows": [
            {
                "chain": r.chain,
                "voxel_size": r.voxel_size,
                "joint_step_deg": float(f"{math.degrees(r.joint_step):.12g}"),
                "voxels": r.voxels,
                "volume": r.volume,
            }
            for r in study.rows
        ],
        "chosen": [
            {
                "chain": c.chain,
                "voxel_size": c.voxel_size,
                "joint_step_deg": float(f"{math.degrees(c.joint_step):.12g}"),
                "converged": c.converged,
            }
            for c in study.choices
        ],
        "tolerance": config.resolution.tolerance,
    }
    if out is not None:
        atomic_write_text(out / "resolution.json", json.dumps(doc, indent=2) + "\n")
    if args.json:
        print(json.dumps(doc, indent=2))
        return 0
    steps = sorted({r.joint_step for r in study.rows}, reverse=True)
    print(f"workspace volume by joint step (deg); * = chosen (within {100 * config.resolution.tolerance:g}%)")
    print(f"{'chain':<7}{'voxel':>7}" + "".join(f"{math.degrees(s):>11.0f}" for s in steps))
    for chain in ("thumb", "index"):
        for size in config.resolution.voxel_sizes:
            c = study.choice(chain, size)
            cells = []
            for st in steps:
                mark = "*" if (st == c.joint_step and c.converged) else " "
                cells.append(f"{study.volume(chain, size, st):>10.5f}{mark}")
            print(f"{chain:<7}{size:>7g}" + "".join(cells))
    return 0


def _design_for_case(args: argparse.Namespace, config, case: str):  # type: ignore[no-untyped-def]
    """Lengths of a case's optimum: from RESULTS/summary.json, or by running the study."""
    import json
    from pathlib import Path

    config.case(case)  # raises UnknownCaseError
    summary_path = Path(args.results) / "summary.json"
    if summary_path.is_file():
        doc = json.loads(summary_path.read_text())
        if case in doc.get("cases", {}):
            c = doc["cases"][case]
            return tuple(c["thumb"]), tuple(c["finger"])
    from .study.run import run_study

    _setup_logging(args.quiet)
    result = run_study(config, cache=_cache_for(args, Path(args.results)), quiet=args.quiet)
    opt = result.optima[case]
    return opt.thumb, opt.finger


def _cmd_show(args: argparse.Namespace) -> int:
    import math
    from pathlib import Path

    from .metrics import MetricSettings
    from .params import HandParameters, parse_lengths
    from .viz.scene import build_scene, parse_q

    if args.urdf is not None:
        return _show_urdf(args)
    config = _load_config(args)
    base = config.hand

    def design(case, thumb, finger, label):  # type: ignore[no-untyped-def]
        if case is not None:
            t, f = _design_for_case(args, config, str(case))
            return base.with_lengths(thumb=t, finger=f), f"case {case}: thumb {t}, finger {f}"
        t = parse_lengths("thumb", thumb)
        f = parse_lengths("finger", finger)
        return HandParameters(**{**base.__dict__, "thumb": t, "finger": f}), f"{label}: thumb {t}, finger {f}"

    if args.html is not None:
        _check_output_file(Path(args.html))
    m = config.metrics
    settings = MetricSettings(
        thumb_step=m.thumb_step if args.thumb_step is None else math.radians(float(args.thumb_step)),
        finger_step=m.finger_step if args.finger_step is None else math.radians(float(args.finger_step)),
        voxel_size=m.voxel_size if args.voxel is None else float(args.voxel),
        eps=m.eps,
    )
    params, label = design(args.case, args.thumb, args.finger, "design")
    from .model import HandModel

    q = parse_q(args.q or [], HandModel.from_parameters(params))
    scenes = [build_scene(params, settings, q=q, pose_name=args.pose, points=args.points, label=label)]
    if args.compare_case is not None or args.compare_thumb is not None or args.compare_finger is not None:
        cparams, clabel = design(
            args.compare_case,
            args.compare_thumb or list(REFERENCE_THUMB),
            args.compare_finger or list(REFERENCE_FINGER),
            "compare",
        )
        scenes.append(
            build_scene(
                cparams, settings, q=q, pose_name=args.pose, points=args.points, label=clabel, offset=(1.5, 0.0, 0.0)
            )
        )
    return _serve(args, scenes)


def _show_urdf(args: argparse.Namespace) -> int:
    import math
    from pathlib import Path

    from .anyhand import read_urdf
    from .exceptions import InvalidParameterError
    from .viz.scene import build_urdf_scene

    if not args.tip:
        raise InvalidParameterError("--urdf needs at least one --tip FRAME")
    if args.html is not None:
        _check_output_file(Path(args.html))
    ranges = {}
    for joint, lo, hi in args.range or []:
        ranges[joint] = (math.radians(_parse_float(lo, "range")), math.radians(_parse_float(hi, "range")))
    step = math.radians(_parse_float(args.step, "--step"))
    voxel = _parse_float(args.voxel or "0.05", "--voxel")
    scene = build_urdf_scene(
        read_urdf(Path(args.urdf)),
        args.tip,
        thumb=args.thumb_tip,
        step=step,
        voxel_size=voxel,
        ranges=ranges,
        fit_step=args.fit_step,
        points=args.points,
    )
    return _serve(args, [scene])


def _serve(args: argparse.Namespace, scenes) -> int:  # type: ignore[no-untyped-def]
    """Draw the scenes into a loopback meshcat server; write --html, or serve until Ctrl-C."""
    import signal
    import time

    import numpy as np

    from ._io import atomic_write_text
    from .viz.scene import draw, open_viewer, set_camera
    from .viz.server import MeshcatServer

    with MeshcatServer.start() as server:
        vis = open_viewer(server.zmq_url)
        lines = []
        for i, sc in enumerate(scenes):
            lines += draw(vis, sc, prefix="" if i == 0 else "compare/")
        if len(scenes) == 1 and scenes[0].params is None:  # a user's URDF: frame its clouds
            pts = np.concatenate([c.points for c in scenes[0].clouds.values()])
            lo, hi = pts.min(axis=0), pts.max(axis=0)
            extent = float(np.max(hi - lo)) or 1.0
            set_camera(vis, target=tuple((lo + hi) / 2), eye=tuple(extent * np.array([1.0, 1.3, 0.9])))
        elif len(scenes) == 1:
            set_camera(vis)
        else:
            set_camera(vis, target=(1.2, 0.0, 0.3), eye=(0.2, 2.4, 0.9))
        if not args.quiet:
            for line in lines:
                print(line, file=sys.stderr)
        if args.html is not None:
            atomic_write_text(args.html, vis.static_html())
            print(f"wrote {args.html}")
            return 0
        print(f"meshcat: {server.web_url}  (Ctrl-C to stop)", flush=True)
        signal.signal(signal.SIGTERM, lambda *_: (_ for _ in ()).throw(KeyboardInterrupt()))
        try:
            while server.process.poll() is None:
                time.sleep(0.2)
        except KeyboardInterrupt:
            pass
    return 0


def _check_output_file(path) -> None:  # type: ignore[no-untyped-def]
    import os

    from .exceptions import OutputError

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

    p = sub.add_parser(
        "evaluate",
        help="metrics and terms of one (thumb, finger) design pair",
        description="Evaluate one (thumb, finger) design pair: every chain's metrics and the pair's terms.",
    )
    _add_design_args(p)
    _add_metric_args(p)
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(func=_cmd_evaluate)

    p = sub.add_parser(
        "reproduce",
        help="run the paper study (or a configured one) end to end",
        description="Run the study: evaluate both design sets, normalise, search every weight case, "
        "and write tables, URDFs of the optima and a report.",
    )
    p.add_argument("-o", "--output", default="results", metavar="DIR", help="output directory (default: results)")
    _add_study_args(p)
    p.add_argument("--print-config", action="store_true", help="print the configuration as TOML and exit")
    p.add_argument(
        "--weights",
        nargs="+",
        action="append",
        metavar="C",
        help="add a weight case C1 C2 C3 (repeatable; named by the next free case number)",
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
    p.add_argument("--workers", type=_positive_int, metavar="N", help="worker processes (default: all cores)")
    p.add_argument("--resolution", action="store_true", help="also run the resolution study")
    p.set_defaults(func=_cmd_reproduce)

    p = sub.add_parser(
        "resolution",
        help="the resolution and voxel study of the reference design",
        description="Tabulate the workspace volume of the thumb and the index finger by voxel size and "
        "joint step, and mark the chosen step of each voxel size.",
    )
    p.add_argument("-o", "--output", metavar="DIR", help="also write resolution.json (and the cache) here")
    _add_study_args(p)
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(func=_cmd_resolution)

    p = sub.add_parser(
        "show",
        help="show a design in meshcat with its workspace clouds and overlap voxels",
        description="Show a hand design in meshcat (loopback only): the hand, each chain's workspace as a "
        "point cloud, and the thumb-finger overlap voxels. Without a design, the reference design.",
    )
    p.add_argument("--case", help="show the optimum of this weight case (from RESULTS/summary.json, else computed)")
    p.add_argument("--thumb", nargs="+", metavar="A", default=list(REFERENCE_THUMB), help="thumb lengths")
    p.add_argument("--finger", nargs="+", metavar="A", default=list(REFERENCE_FINGER), help="finger lengths")
    p.add_argument("--compare-case", metavar="N", help="also show this case's optimum, offset beside it")
    p.add_argument("--compare-thumb", nargs="+", metavar="A", help="also show a second design (thumb lengths)")
    p.add_argument("--compare-finger", nargs="+", metavar="A", help="... and its finger lengths")
    p.add_argument("--pose", default="open", choices=("open", "zero", "grasp"), help="named pose (default open)")
    p.add_argument(
        "--q", action="append", metavar="CHAIN=DEG,...", help="joint values of one chain in degrees (repeatable)"
    )
    p.add_argument("--points", type=_positive_int, default=20_000, help="points per workspace cloud (20000)")
    p.add_argument("--thumb-step", metavar="DEG", help="thumb joint step for the clouds (default: config)")
    p.add_argument("--finger-step", metavar="DEG", help="finger joint step for the clouds (default: config)")
    p.add_argument("--voxel", metavar="SIZE", help="voxel size of the overlap boxes (default: config)")
    p.add_argument("--results", default="results", metavar="DIR", help="where reproduce wrote summary.json")
    p.add_argument("--html", metavar="FILE", help="write the scene as a self-contained HTML file and exit")
    g = p.add_argument_group("a hand URDF of your own (see evaluate-urdf)")
    g.add_argument("--urdf", metavar="FILE", help="show this URDF's tip workspaces instead of the paper hand")
    g.add_argument("--tip", action="append", metavar="FRAME", help="a fingertip frame (repeatable)")
    g.add_argument("--thumb-tip", metavar="FRAME", help="the thumb's tip frame (for overlap boxes)")
    g.add_argument("--step", default="10", metavar="DEG", help="joint step in degrees (default 10)")
    g.add_argument("--range", nargs=3, action="append", metavar=("JOINT", "LO", "HI"), help="joint range, degrees")
    g.add_argument("--fit-step", action="store_true", help="fit the step to ranges it does not divide")
    _add_study_args(p)
    p.set_defaults(func=_cmd_show)

    from .anyhand import register as register_evaluate_urdf

    register_evaluate_urdf(sub)

    for register in _EXTRA_COMMANDS:
        register(sub)
    return parser


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} must be >= 1")
    return value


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
