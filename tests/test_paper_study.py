"""Paper-scale check (slow; ``pytest -m slow``): ``hand-design reproduce`` at the paper's defaults."""

from __future__ import annotations

import json
import subprocess
import sys

import pinocchio as pin
import pytest
from study_utils import read_csv

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    res = subprocess.run(
        [sys.executable, "-m", "hand_design", "reproduce", "-o", str(out), "--resolution"],
        capture_output=True, text=True, timeout=3600,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    return out


def test_structure(paper_run):
    """Counts, keys and files of the paper study."""
    s = json.loads((paper_run / "summary.json").read_text())
    assert s["design_counts"]["design"] == {"thumb": 48, "finger": 27, "pairs": 1296}
    assert s["design_counts"]["normalisation"] == {"thumb": 253, "finger": 136, "pairs": 34408}
    assert set(s["normalisation"]) >= {"z_m", "z_w", "z_s"}
    assert sorted(s["cases"], key=int) == [str(i) for i in range(1, 8)]
    assert s["settings"]["thumb_step_deg"] == 5 and s["settings"]["finger_step_deg"] == 3
    assert s["settings"]["voxel_size"] == 0.05
    assert sorted(c for g in s["groups"] for c in g) == list(range(1, 8))
    designs = read_csv(paper_run / "designs.csv")
    assert len(designs) == 253 + 4 * 136
    assert {int(r["configurations"]) for r in designs if r["chain"] == "thumb"} == {5_640_625}
    assert {int(r["configurations"]) for r in designs if r["chain"] != "thumb"} == {827_421}
    assert len(read_csv(paper_run / "pairs.csv")) == 253 * 136
    assert len(read_csv(paper_run / "resolution.csv")) == 2 * 4 * 7
    assert "## Resolution study" in (paper_run / "report.md").read_text()


def test_optima_are_consistent(paper_run):
    """Each optimum is a feasible, ordered design-set pair whose objective is the best in pairs.csv."""
    s = json.loads((paper_run / "summary.json").read_text())
    pairs = read_csv(paper_run / "pairs.csv")
    design = [p for p in pairs if p["in_design_set"] == "1" and p["feasible"] == "1"]
    assert len(design) == s["design_counts"]["feasible_pairs"]["design"]
    for name, case in s["cases"].items():
        assert case["thumb"][0] >= case["thumb"][1] >= case["thumb"][2] >= 0.1
        assert case["finger"][0] >= case["finger"][1] >= case["finger"][2] >= 0.1
        assert abs(sum(case["thumb"]) - 0.51) < 1e-9 and abs(sum(case["finger"]) - 0.45) < 1e-9
        best = max(float(p[f"f_case_{name}"]) for p in design)
        assert case["objective"] == pytest.approx(best, rel=1e-12)
        c1, c2, c3 = case["weights"]
        t, n = case["terms"], s["normalisation"]
        f = c1 * t["z1"] / n["z_m"] + c2 * t["z2"] / n["z_w"] - c3 * t["z3"] / n["z_s"]
        assert f == pytest.approx(case["objective"], rel=1e-12)
        assert t["z3"] == pytest.approx(0.5 * case["thumb"][2] + 0.5 * case["finger"][2], rel=1e-12)
        model = pin.buildModelFromUrdf(str(paper_run / case["urdf"]))
        q3 = model.getJointId("thumb_q3")
        assert model.jointPlacements[q3].translation[0] == pytest.approx(case["thumb"][0], abs=1e-15)
