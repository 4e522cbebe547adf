"""Metacarpal orientation of the index and little fingers: the thumb's overlap with each finger against the angles."""

import math
from pathlib import Path

from _common import arguments, best, config, run, table

NAME = "metacarpal_orientation"
AXES = ("roll", "pitch", "yaw")
FINGERS = ("index", "little")


def main() -> None:
    args = arguments(NAME, __doc__)
    out = Path(args.output)
    cfg = config(NAME)
    result = run(cfg, out, cache=out / "cache", quiet=args.quiet)
    voxel = cfg.study.metrics.voxel_size**3
    evals = [result.evaluations[i] for i in result.searched]

    def angles(e):
        return tuple(round(math.degrees(e.values[f"index_{a}"])) for a in AXES)

    by_angles = {angles(e): e for e in evals}
    grid = sorted({a for k in by_angles for a in k})

    def overlap(finger, roll=0, pitch=0, yaw=0):
        return round(by_angles[(roll, pitch, yaw)].terms.overlaps[finger] / voxel)

    # one axis at a time (the other two at 0): overlap in voxels of edge 0.05
    curves = {(f, a): [overlap(f, **{a: x}) for x in grid] for f in FINGERS for a in AXES}
    print("\nthumb-finger overlap [voxels of 0.05^3] with one axis turned, the others at 0:")
    header = ["angle [deg]", *(f"{f} {a}" for f in FINGERS for a in AXES)]
    rows = [[x, *(curves[(f, a)][i] for f in FINGERS for a in AXES)] for i, x in enumerate(grid)]
    print(table(header, rows))
    z = by_angles[(0, 0, 0)].terms
    print(f"(middle {round(z.overlaps['middle'] / voxel)}, ring {round(z.overlaps['ring'] / voxel)} voxels throughout)")

    # the best orientation of each finger over the whole grid, and the objective's optimum
    print("\nlargest overlap over the 3-D grid (roll, pitch, yaw in degrees):")
    rows = []
    for f in FINGERS:
        e = max(evals, key=lambda e: (e.terms.overlaps[f], -sum(abs(a) for a in angles(e))))
        rows.append([f, angles(e), round(e.terms.overlaps[f] / voxel), overlap(f)])
    print(table(["finger", "(roll, pitch, yaw)", "overlap", "at (0, 0, 0)"], rows))
    feasible = sum(e.feasible for e in evals)
    print(f"\n{feasible} of {len(evals)} orientations are feasible (the thumb overlaps every finger)")
    for case in ("1", "2"):
        e, f = best(result, cfg.study.case(case).weights)
        ov = ", ".join(f"{k} {round(v / voxel)}" for k, v in e.terms.overlaps.items())
        print(f"case {case} optimum: (roll, pitch, yaw) = {angles(e)} deg, f = {f:.4f}, overlaps {ov}")

    plot(curves, grid, out / "overlap_vs_angle.png")
    print(f"\nplot: {out / 'overlap_vs_angle.png'}")


def plot(curves, grid, path):
    """Overlap against angle, one panel per finger, one line per axis."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4), layout="constrained")
    for ax, f in zip(axes, FINGERS):
        for a, style in zip(AXES, ("o-", "s-", "^-")):
            ax.plot(grid, curves[(f, a)], style, label=f"{f}_{a}")
        ax.axvline(0, color="0.7", lw=0.8)
        ax.set_title(f"thumb-{f} overlap, one mount angle turned")
        ax.set_xlabel("mount angle [deg]")
        ax.grid(alpha=0.3)
        ax.legend()
    for ax in axes:
        ax.set_ylabel("overlap [voxels of 0.05 HL edge]")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":  # the process pool re-imports this module in its workers
    main()
