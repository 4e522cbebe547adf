"""The single-design commands: ``urdf`` (one design's URDF) and ``evaluate`` (one design pair's metrics and terms)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from .._io import atomic_write_text
from ..hand_metrics import evaluate_hand
from ..model import HandModel
from ..params import json_text, to_degrees
from ..sampling import Sampling
from ..spec import HandSpec
from ..study.outputs.summary import number
from ..urdf import generate_urdf, validate_urdf
from .common import params_from_args, sampling_from_args


def _cmd_urdf(args: argparse.Namespace) -> int:
    params = params_from_args(args)
    text = generate_urdf(params)
    validate_urdf(text)
    if args.output in (None, "-"):
        sys.stdout.write(text)
    else:
        atomic_write_text(args.output, text)
    return 0


def _cmd_evaluate(args: argparse.Namespace) -> int:
    params = params_from_args(args)
    sampling = sampling_from_args(args, Sampling.paper())
    hm = evaluate_hand(HandModel.from_parameters(params), HandSpec.paper(params), sampling)
    assert hm.terms is not None  # the paper's spec has a thumb

    def chain(name: str) -> dict:
        m = hm.chains[name]
        return {
            "lengths": list(params.thumb if name == "thumb" else params.finger),
            "joint_step_deg": to_degrees(m.joint_step),
            "configurations": m.n_configurations,
            "manipulability": m.manipulability,
            "voxels": m.voxels.count,
            "volume": m.volume,
            "sensitivity": m.sensitivity,
            "reachability_index": number(m.reachability_index),
        }

    def finger(name: str) -> dict:
        return {**chain(name), "overlap": hm.overlaps[name], "opposable_overlap": hm.opposable.get(name)}

    out: dict[str, Any] = {
        "voxel_size": hm.voxel_size,
        "engine": hm.engine,
        "orientation_bins": hm.bins,
        "opposition_deg": to_degrees(hm.opposition),
        "thumb": chain("thumb"),
        "fingers": {name: finger(name) for name in hm.fingers},
        "terms": {k: number(v) for k, v in hm.terms.as_dict().items()},
        "feasible": bool(hm.terms.feasible),
    }
    if args.json:
        print(json_text(out))
        return 0
    bins = hm.bins
    oriented = f", {bins} orientation bins, opposition {out['opposition_deg']:g} deg" if bins else ""
    print(f"voxel size {hm.voxel_size:g}, engine {hm.engine}{oriented}")
    head = f"{'chain':<8}{'lengths':<20}{'configs':>10}{'W':>12}{'volume':>10}{'s':>8}"
    print(head + (f"{'reach idx':>10}" if bins else "") + f"{'overlap':>10}" + (f"{'opposable':>11}" if bins else ""))
    rows = [("thumb", out["thumb"], None)] + [(n, f, f["overlap"]) for n, f in out["fingers"].items()]
    for name, m, ovr in rows:
        lengths = "/".join(f"{x:.2f}" for x in m["lengths"])
        reach = f"{m['reachability_index']:10.4f}" if bins else ""
        ovr_s = "" if ovr is None else f"{ovr:10.5f}"
        opp = m.get("opposable_overlap")
        opp_s = "" if opp is None else f"{opp:11.5f}"
        print(
            f"{name:<8}{lengths:<20}{m['configurations']:>10}{m['manipulability']:>12.6f}"
            f"{m['volume']:>10.5f}{m['sensitivity']:>8.4f}{reach}{ovr_s}{opp_s}"
        )
    terms = "  ".join(f"{k}={v:.6g}" for k, v in out["terms"].items() if v is not None)
    print(f"terms: {terms}  feasible={out['feasible']}")
    return 0
