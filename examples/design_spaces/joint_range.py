"""Widen one joint's range and see whether the phalanx it moves gets longer at the optimum (paper space, exhaustive).

``--unordered`` adds two runs without the rule proximal >= middle >= distal (the
paper's unordered set of 34,408 designs, ~1.5 min each): the paper ranges and the
thumb's MCP q4 widened, whose proximal phalanx the rule holds at or below the
metacarpal's length.
"""

import sys
from pathlib import Path

from _common import HERE, arguments, best, run, show, table

from hand_design.study.optimise_config import OptimiseConfig

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

NAME = "joint_range"
CASES = ("1", "2")
#: Paper ranges [deg]: thumb q1..q5, finger q2..q5.
THUMB = [[-30, 90], [-90, 30], [-60, 60], [-90, 0], [-90, 0]]
FINGER = [[-30, 30], [-90, 30], [-90, 0], [-90, 0]]
#: (label, chain, joint index in its ranges, widened range, the phalanx the joint moves)
VARIANTS = (
    ("finger MCP q3 -120..30", "finger", 1, [-120, 30], "finger proximal"),
    ("finger PIP q4 -120..0", "finger", 2, [-120, 0], "finger middle"),
    ("finger DIP q5 -120..0", "finger", 3, [-120, 0], "finger distal"),
    ("thumb CMC q2 -120..30", "thumb", 1, [-120, 30], "thumb metacarpal"),
    ("thumb MCP q4 -120..0", "thumb", 3, [-120, 0], "thumb proximal"),
)


def variant(
    doc: dict, chain: str = "", joint: int = 0, widened: list[int] | None = None, *, ordered: bool = True
) -> OptimiseConfig:
    """The configuration with one joint's range widened (the hand, its space and its normalisation follow).

    ``ordered=False`` drops the order rule: the sum and minimum rules become user
    constraints, and the study's design set is unordered too, so the space is still
    the study's design set (the paper normalisation applies).
    """
    ranges = {"thumb": [list(r) for r in THUMB], "finger": [list(r) for r in FINGER]}
    if widened is not None:
        ranges[chain][joint] = widened
    doc = {**doc, "hand": {**doc.get("hand", {}), "joint_ranges_deg": ranges}}
    if not ordered:
        chains = {"thumb": (["thumb_metacarpal", "thumb_proximal", "thumb_distal"], 0.51),
                  "index": (["index_proximal", "index_middle", "index_distal"], 0.45)}  # fmt: skip
        doc["designs"] = {**doc.get("designs", {}), "design_ordered": False}
        doc["space"] = {**doc.get("space", {}), "paper_rules": False}
        doc["constraint"] = [
            {"kind": kind, "parameters": params, "value": value if kind == "sum" else 0.10}
            for params, value in chains.values()
            for kind in ("sum", "minimum")
        ]
    return OptimiseConfig.from_dict(doc)


def main() -> None:
    args = arguments(NAME, __doc__, unordered="also run without the order rule (paper ranges, thumb q4 widened)")
    out = Path(args.output)
    doc = tomllib.loads((HERE / f"{NAME}.toml").read_text())
    runs = [("paper ranges", "-", OptimiseConfig.from_dict(doc))]
    runs += [(label, moved, variant(doc, chain, j, r)) for label, chain, j, r, moved in VARIANTS]
    if args.unordered:
        label, chain, j, r, moved = VARIANTS[-1]
        runs += [("paper ranges, unordered", "-", variant(doc, ordered=False))]
        runs += [(f"{label}, unordered", moved, variant(doc, chain, j, r, ordered=False))]
    results = []
    for label, _, cfg in runs:
        name = "paper" if label.startswith("paper") else "_".join(label.split(",")[0].split()[::2])  # finger_q3
        folder = out / (name + ("_unordered" if "unordered" in label else ""))
        results.append(run(cfg, folder, cache=out / "cache", quiet=args.quiet))
    base = results[0]

    rows = []
    for case in CASES:
        w = runs[0][2].study.case(case).weights
        for (label, moved, cfg), r in zip(runs, results):
            e, f = best(r, w)
            e0, _ = best(r, w, base.normalisation.values)  # the same designs scored on the paper ranges' scale
            p, p0 = cfg.space.params(e.values), cfg.space.params(e0.values)
            rows.append(
                [case, label, moved, r.normalisation.method, show(p.thumb), show(p.finger), f"{f:.4f}",
                 f"{show(p0.thumb)}, {show(p0.finger)}"]
            )  # fmt: skip
    print()
    header = ["case", "ranges", "phalanx moved", "normalisation", "thumb", "finger", "f",
              "optimum on the paper ranges' normalisation (thumb, finger)"]  # fmt: skip
    print(table(header, rows))
    print("\nnormalisation values (z_m, z_w, z_s) of each run:")
    for (label, _, _), r in zip(runs, results):
        n = r.normalisation.values
        print(f"  {label}: {n.z_m:.6g}, {n.z_w:.6g}, {n.z_s:.6g} ({r.normalisation.description})")


if __name__ == "__main__":  # the process pool re-imports this module in its workers
    main()
