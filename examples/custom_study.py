"""Run a smaller study from Python with changed settings and extra weights."""

import tempfile

from hand_design.study import DesignCache, StudyConfig, run_study, write_outputs

SETTINGS = """
[designs]
minimum = 0.12

[sampling]
thumb_step_deg = 15
finger_step_deg = 10
"""


def main() -> None:
    """Run the study and print each case's optimum."""
    config = StudyConfig.from_toml(SETTINGS).with_weights((0.5, 0.5, 0.0))
    out = tempfile.mkdtemp(prefix="hand_design_")
    result = run_study(config, cache=DesignCache(f"{out}/cache"), quiet=True)
    write_outputs(result, out)
    for name, opt in result.optima.items():
        print(f"case {name}: thumb {opt.thumb} finger {opt.finger} f={opt.objective:.4f}")
    print("groups:", result.groups, "->", out)


if __name__ == "__main__":  # the process pool re-imports this module in its workers
    main()
