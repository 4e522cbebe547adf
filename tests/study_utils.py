"""Shared helpers of the study tests: a reduced study that runs in seconds."""

from __future__ import annotations

import csv
from pathlib import Path

REDUCED_TOML = """
[designs]
minimum = 0.13

[sampling]
thumb_step_deg = 30
finger_step_deg = 15

[resolution]
voxel_sizes = [0.05, 0.025]
joint_steps_deg = [30, 15, 10]
"""


def read_csv(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def output_bytes(directory: Path, *, tables_only: bool = False) -> dict[str, bytes]:
    """Every output file by relative path; with ``tables_only``, no figures or report.

    A ``cache`` folder is left out: library tests keep their ``DesignCache`` there (the CLI's cache is the user's).
    """
    skip = {"cache", "figures", "report.md"} if tables_only else {"cache"}
    return {
        str(p.relative_to(directory)): p.read_bytes()
        for p in sorted(directory.rglob("*"))
        if p.is_file() and not skip & set(p.relative_to(directory).parts)
    }
