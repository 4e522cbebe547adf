"""A shorter little finger (lengths sum 0.40): the optimum hand against the paper's, for weight cases 1 and 2.

A control runs the same space with the little finger at the paper's 0.45 (its own
lengths still, so only the shortening differs); ``--no-control`` skips it.
"""

from dataclasses import replace
from pathlib import Path

from _common import arguments, best, config, lengths, ratios, run, show, table

from hand_design.study import DesignCache, StudyConfig, run_study
from hand_design.study.optimise import OptimiseResult
from hand_design.study.optimise_config import OptimiseConfig
from hand_design.study.optimise_evaluator import weighted
from hand_design.study.run import StudyResult
from hand_design.study.variables import Variable

NAME = "shorter_little"
CASES = ("1", "2")
#: The little finger's tightest bounds for the paper's sum 0.45 (the control).
LITTLE_045 = {"little_proximal": (0.15, 0.25), "little_middle": (0.10, 0.17), "little_distal": (0.10, 0.15)}


def control(cfg: OptimiseConfig) -> OptimiseConfig:
    """The same space with the little finger's sum at the paper's 0.45 (the paper rule; no user constraint)."""
    variables = tuple(
        Variable(v.name, *LITTLE_045[v.name], v.step) if v.name in LITTLE_045 else v for v in cfg.space.variables
    )
    return replace(cfg, space=replace(cfg.space, variables=variables, constraints=()))


def rows_of(label: str, cfg: OptimiseConfig, result: OptimiseResult, paper: StudyResult) -> list[list[object]]:
    """One row per case and normalisation: the optimum's thumb, index-ring and little lengths."""
    rows = []
    for case in CASES:
        w = cfg.study.case(case).weights
        for norm_label, norm in (("sample", None), ("paper", paper.normalisation)):
            e, f = best(result, w, norm)
            rows.append(
                [case, label, norm_label, show(lengths(e.values, cfg, "thumb")), show(lengths(e.values, cfg, "index")),
                 show(lengths(e.values, cfg, "little")), f"{f:.4f}"]
            )  # fmt: skip
        # the paper's thumb and finger lengths in this space (the little finger at its best split)
        opt = paper.optima[case]
        thumb, finger = (tuple(round(x, 6) for x in t) for t in (opt.thumb, opt.finger))
        same = [
            result.evaluations[i]
            for i in result.searched
            if result.evaluations[i].feasible
            and lengths(result.evaluations[i].values, cfg, "thumb") == thumb
            and lengths(result.evaluations[i].values, cfg, "index") == finger
        ]
        if same:
            e = max(same, key=lambda e: weighted(e.terms, paper.normalisation, w))
            f = weighted(e.terms, paper.normalisation, w)
            rows.append(
                [case, f"{label}, paper's thumb and index-ring", "paper", show(opt.thumb), show(opt.finger),
                 show(lengths(e.values, cfg, "little")), f"{f:.4f}"]
            )  # fmt: skip
    return rows


def main() -> None:
    args = arguments(NAME, __doc__, no_control="skip the control run (little finger sum 0.45)")
    out = Path(args.output)
    cfg = config(NAME)
    result = run(cfg, out, cache=out / "cache", quiet=args.quiet)
    runs = [("little 0.40", cfg, result)]
    if not args.no_control:
        cfg45 = control(cfg)
        runs.append(("little 0.45", cfg45, run(cfg45, out / "control_0.45", cache=out / "cache", quiet=args.quiet)))
    # the paper's study (same cache): its optima and its normalisation values
    paper = run_study(StudyConfig(), cache=DesignCache(out / "cache"), quiet=True)

    rows = []
    for case in CASES:
        opt = paper.optima[case]
        rows.append([case, "paper's design set", "paper", show(opt.thumb), show(opt.finger), "(= index)", "-"])
    for label, c, r in runs:
        rows += rows_of(label, c, r, paper)
    rows.sort(key=lambda r: r[0])
    print()
    print(table(["case", "space", "normalisation", "thumb", "index-ring", "little", "f"], rows))

    # the little finger's split against the index finger's, at the case-1 optimum
    print("\ncase-1 optima as fractions of each chain (sample normalisation):")
    for label, c, r in runs:
        e, _ = best(r, c.study.case("1").weights)
        finger, little = lengths(e.values, c, "index"), lengths(e.values, c, "little")
        print(f"  {label}: index-ring {ratios(finger)}, little {ratios(little)}")
    opt = paper.optima["1"]
    print(f"  paper: finger {ratios(opt.finger)}")

    # every little split with the case-1 optimum's thumb and index-ring lengths
    e, _ = best(result, cfg.study.case("1").weights)
    others = {k: v for k, v in e.values.items() if not k.startswith("little_")}
    norm, w = result.normalisation.values, cfg.study.case("1").weights
    splits = []
    for i in result.searched:
        ev = result.evaluations[i]
        if all(ev.values[k] == v for k, v in others.items()):
            f = weighted(ev.terms, norm, w) if ev.feasible else float("nan")
            splits.append((f, lengths(ev.values, cfg, "little"), ev.terms.overlaps["little"]))
    splits.sort(key=lambda s: -s[0] if s[0] == s[0] else float("inf"))
    voxel = cfg.study.metrics.voxel_size**3
    print("\nlittle splits (sum 0.40) at the case-1 optimum's thumb and index-ring, best first (sample normalisation):")
    print(
        table(
            ["little", "fractions", "thumb-little overlap [voxels]", "f (case 1)"],
            [[show(x), ratios(x), round(o / voxel), f"{f:.4f}"] for f, x, o in splits],
        )
    )


if __name__ == "__main__":  # the process pool re-imports this module in its workers
    main()
