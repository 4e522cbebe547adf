"""Run the paper study from Python and write its tables, summary, URDFs and report."""

import sys

from hand_design.study import StudyConfig, run_study, write_outputs


def main(output: str = "results") -> None:
    """Run the study with the paper's defaults (about a minute and a half on 2 cores) into ``output``."""
    config = StudyConfig()  # or StudyConfig.from_file("study.toml")
    result = run_study(config, quiet=True)
    write_outputs(result, output)
    for name, opt in result.optima.items():
        print(f"case {name}: thumb {opt.thumb}, finger {opt.finger}, f = {opt.objective:.4f}")
    print("groups:", result.groups, "->", output)


if __name__ == "__main__":  # the process pool re-imports this module in its workers
    main(*sys.argv[1:])
