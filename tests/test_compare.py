"""``compare``: hands.toml checking, outputs, and real hands from the example-robot-data wheel."""

from __future__ import annotations

import csv
import importlib.util
import itertools
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from hand_design import cli
from hand_design.exceptions import ConfigError
from hand_design.grid import JointGrid
from hand_design.kinematics import ChainKinematics
from hand_design.model import HandModel
from hand_design.study.compare import compare_hands
from hand_design.study.hand_table import example_robot_data_dir
from hand_design.study.hand_table import load_hand_tables as load_hands

FIXTURE = Path(__file__).parent / "fixtures" / "three_finger.urdf"
EXAMPLE = Path(__file__).parent.parent / "examples" / "hands" / "hands.toml"

GOOD = f"""
[[hand]]
name = "three"
model = "{FIXTURE}"
thumb = "f1_tip"
tips = ["f3_tip"]
step_deg = 15
voxel = 0.01
ranges = {{ f2_j1 = [-90, 90] }}

[[hand]]
name = "three_scaled_L"
model = "{FIXTURE}"
thumb = "f1_tip"
tips = ["f3_tip"]
step_deg = 15
voxel = 0.01
length = 0.2
"""


def test_compare_writes_one_row_per_hand_and_chain(tmp_path):
    """hands.csv has a row per (hand, tip); normalised columns are the raw ones over L^3, L^r, L."""
    toml = tmp_path / "hands.toml"
    toml.write_text(GOOD)
    compare_hands(toml, tmp_path / "out")
    rows = list(csv.DictReader((tmp_path / "out" / "hands.csv").open()))
    assert [(r["hand"], r["tip"]) for r in rows] == [
        ("three", "f3_tip"), ("three", "f1_tip"), ("three_scaled_L", "f3_tip"), ("three_scaled_L", "f1_tip")
    ]  # fmt: skip
    for r in rows:
        ln, rank = float(r["length"]), int(r["rank"])
        assert math.isclose(float(r["volume_norm"]), float(r["volume"]) / ln**3, rel_tol=1e-12)
        assert math.isclose(float(r["manipulability_norm"]), float(r["manipulability"]) / ln**rank, rel_tol=1e-12)
        assert math.isclose(float(r["sensitivity_norm"]), float(r["sensitivity"]) / ln, rel_tol=1e-12)
    assert rows[2]["length"] == "0.2"
    assert rows[0]["volume"] == rows[2]["volume"]  # same hand, another L: raw values unchanged
    assert (tmp_path / "out" / "report.md").read_text().count("## three") == 2
    assert sorted(p.name for p in (tmp_path / "out" / "figures").iterdir()) == [
        "clouds_three.png", "clouds_three_scaled_L.png", "normalised_metrics.png"
    ]  # fmt: skip


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("[[hand]]\nname = 'a'\ntips = ['x']\n", "'hand[0].model': is required"),
        ("[[hand]]\nname = 'a'\nmodel = 'm.urdf'\ntips = ['x']\ncolour = 1\n", "'hand[0].colour': unknown key"),
        ("[[hand]]\nname = 'a'\nmodel = 'm.urdf'\ntips = 'x'\n", "'hand[0].tips'"),
        ("[[hand]]\nname = 'a/b'\nmodel = 'm.urdf'\ntips = ['x']\n", "'hand[0].name'"),
        ("[[hand]]\nname = 'a'\nmodel = 'm.urdf'\ntips = ['x']\nstep_deg = -1\n", "'hand[0].step_deg'"),
        ("[[hand]]\nname = 'a'\nmodel = 'm.urdf'\ntips = ['x']\nhold = { j = 'up' }\n", "'hand[0].hold.j'"),
        (
            "[[hand]]\nname = 'a'\nmodel = 'm.urdf'\ntips = ['x']\n[[hand]]\nname = 'a'\nmodel = 'm'\ntips = ['x']\n",
            "'hand[1].name'",
        ),
        ("hands = 1\n", "'hands': unknown key"),
    ],
)
def test_malformed_hands_toml_names_the_key(tmp_path, text, needle):
    """Every malformed table is a ConfigError naming its key."""
    p = tmp_path / "hands.toml"
    p.write_text(text)
    with pytest.raises(ConfigError, match=needle.replace("[", r"\[").replace("]", r"\]")):
        load_hands(p)


def test_compare_cli_bad_input_is_one_line_and_writes_nothing(tmp_path, capsys):
    """A broken TOML, an unknown tip, an unreadable file: exit 2, one stderr line, no output folder."""
    for body in ("[[hand]\n", GOOD.replace('tips = ["f3_tip"]', 'tips = ["nope"]', 1)):
        p = tmp_path / "hands.toml"
        p.write_text(body)
        assert cli.main(["compare", str(p), "-o", str(tmp_path / "out")]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "error:" in err
        assert not (tmp_path / "out").exists()
    with pytest.raises(ConfigError):
        load_hands(tmp_path / "missing.toml")


def _erd_available() -> bool:
    try:
        example_robot_data_dir()
    except ConfigError:
        return False
    return True


needs_erd = pytest.mark.skipif(not _erd_available(), reason="example-robot-data is not installed")


@needs_erd
def test_real_ability_coupled_finger_equals_pinocchio_per_configuration():
    """The Ability hand's index (q2 = 1.0585 q1 + 0.7235, fixed by --mimic) against a Pinocchio loop."""
    path = example_robot_data_dir() / "robots/alex_description/urdf/alex_psyonic_hands.urdf"
    mult, off = 1.05851325, 0.72349796
    hand = HandModel.load(path, mimic={"Right_index_q2": ("Right_index_q1", mult, off)})
    chain = hand.make_chain("i", "Right_index_anchor", base="RightPsyonicAbilityBaseLink")
    assert chain.joint_names == ("Right_index_q1",)
    grid = JointGrid.for_chain(chain, math.radians(5), fit_step=True)
    pos, jac = ChainKinematics(hand.model, chain, grid).forward(grid.unravel(np.arange(grid.size)))
    # the oracle: a model without mimic joints, q2 set by hand, columns summed by hand
    model = pin.buildModelFromUrdf(str(path))
    data = model.createData()
    q = pin.neutral(model)
    j1, j2 = (model.joints[model.getJointId(n)] for n in ("Right_index_q1", "Right_index_q2"))
    fid, bid = model.getFrameId("Right_index_anchor"), model.getFrameId("RightPsyonicAbilityBaseLink")
    for n, v in enumerate(grid.values[0]):
        q[j1.idx_q], q[j2.idx_q] = v, mult * v + off
        pin.framesForwardKinematics(model, data, q)
        j6 = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
        b = data.oMf[bid]
        np.testing.assert_allclose(pos[n], b.actInv(data.oMf[fid].translation), atol=1e-12)
        np.testing.assert_allclose(
            jac[n, :, 0], b.rotation.T @ (j6[:3, j1.idx_v] + mult * j6[:3, j2.idx_v]), atol=1e-12
        )


@needs_erd
def test_real_allegro_grid_matches_pinocchio_loop():
    """Allegro's index finger, split composition, equals Pinocchio per configuration on a coarse grid."""
    path = example_robot_data_dir() / "robots/allegro_hand_description/urdf/allegro_right_hand.urdf"
    hand = HandModel.load(path)
    chain = hand.make_chain("index", "link_3.0_tip")
    grid = JointGrid(tuple(np.linspace(lo, hi, 4) for lo, hi in zip(chain.lower, chain.upper)))
    pos, jac = ChainKinematics(hand.model, chain, grid).forward(grid.unravel(np.arange(grid.size)))
    model, data = hand.model, hand.model.createData()
    q = pin.neutral(model)
    fid = model.getFrameId("link_3.0_tip")
    for n, values in enumerate(itertools.product(*grid.values)):
        q[list(chain.idx_q)] = values
        pin.framesForwardKinematics(model, data, q)
        j6 = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
        np.testing.assert_allclose(pos[n], data.oMf[fid].translation, atol=1e-12)
        np.testing.assert_allclose(jac[n], j6[:3, list(chain.idx_v)], atol=1e-12)


@needs_erd
def test_example_hands_compare_end_to_end(tmp_path):
    """The README's three real hands run through compare; every chain has its expected rank."""
    results = compare_hands(EXAMPLE, tmp_path)
    ranks = {(r.entry.name, t): m.rank for r in results for t, m in r.metrics.chains.items()}
    assert ranks[("allegro", "link_3.0_tip")] == 3
    assert ranks[("ability", "Right_index_anchor")] == 1  # one motor per finger
    assert ranks[("ability", "Right_thumb_anchor")] == 2
    assert ranks[("dex3", "right_hand_thumb_2_link")] == 3
    assert all(m.volume > 0 for r in results for m in r.metrics.chains.values())
    # every tip has a pad normal: a reachability index, and an opposable part of each overlap
    for r in results:
        hm = r.metrics
        assert set(hm.reachability) == set(hm.chains) and all(0 < x < 1 for x in hm.reachability.values())
        assert set(hm.opposable) == set(hm.overlaps)
        assert all(0 <= hm.opposable[t] <= hm.overlaps[t] for t in hm.opposable)
    allegro = results[0].metrics
    assert allegro.opposable["link_3.0_tip"] > 0  # the index: opposable voxels, a small part of the overlap
    assert allegro.opposable["link_3.0_tip"] < 0.1 * allegro.overlaps["link_3.0_tip"]


def test_tips_auto_lists_the_leaf_frames(capsys):
    """--tips auto prints the body frames no link hangs from, that some joint moves, with their positions."""
    assert cli.main(["evaluate-model", str(FIXTURE), "--tips", "auto"]) == 0
    rows = [line.split() for line in capsys.readouterr().out.splitlines()]
    assert [r[0] for r in rows] == ["f1_tip", "f2_tip", "f3_tip"] and all(len(r) == 4 for r in rows)


def test_resolution_study_chooses_the_coarsest_converged_step(capsys):
    """--resolution: per voxel size, the chosen step is the coarsest within 2% of the next finer (recomputed here)."""
    import json

    args = ["evaluate-model", str(FIXTURE), "--tip", "f1_tip", "--resolution", "--json"]
    assert cli.main(args) == 0
    doc = json.loads(capsys.readouterr().out)
    for choice in doc["chosen"]:
        vols = {r["joint_step_deg"]: r["volume"] for r in doc["rows"] if r["voxel_size"] == choice["voxel_size"]}
        steps = sorted(vols, reverse=True)
        ok = [c for c, f in itertools.pairwise(steps) if abs(vols[c] - vols[f]) <= 0.02 * vols[f]]
        assert choice["joint_step_deg"] == (ok[0] if ok else steps[-1])
        assert choice["converged"] == bool(ok)


def test_reference_hand_ratios_in_the_report(tmp_path, capsys):
    """reference = "three": the report divides each hand's mean over its chains by the reference's, from hands.csv."""
    toml = tmp_path / "hands.toml"
    toml.write_text('reference = "three"\n' + GOOD)
    compare_hands(toml, tmp_path / "out")
    rows = list(csv.DictReader((tmp_path / "out" / "hands.csv").open()))
    report = (tmp_path / "out" / "report.md").read_text()
    table = report.split("## Relative to the reference hand (three)")[1].split("## Figures")[0]
    cells = {
        line.split("|")[1].strip(): line.split("|")[2:-1] for line in table.splitlines() if line.startswith("| three")
    }

    def mean(hand, column):
        return np.mean([float(r[column]) for r in rows if r["hand"] == hand and r[column] != ""])

    for column, k in (("volume_norm", 0), ("manipulability_norm", 1), ("sensitivity_norm", 2), ("overlap_norm", 3)):
        assert float(cells["three"][k]) == 1
        expected = mean("three_scaled_L", column) / mean("three", column)
        assert float(cells["three_scaled_L"][k]) == pytest.approx(expected, rel=2e-4)  # printed to 4 digits
    toml.write_text('reference = "four"\n' + GOOD)
    assert cli.main(["compare", str(toml), "-o", str(tmp_path / "bad")]) == 2
    assert (
        "config key 'reference': 'four' is not one of the hands ['three', 'three_scaled_L']" in capsys.readouterr().err
    )
    assert not (tmp_path / "bad").exists()


def test_human_and_robots_example_myohand_and_mpl():
    """The human-hand example's MyoHand (from the myosuite wheel, meshes absent) has a thumb-index opposable
    overlap above 0; its MPL is coupled by the file's equalities."""
    pytest.importorskip("mujoco")
    if importlib.util.find_spec("myosuite") is None:
        pytest.skip("myosuite is not installed")
    from hand_design.study.compare import evaluate_entry
    from hand_design.study.hand_table import load_comparison

    entries, reference = load_comparison(EXAMPLE.parent / "human_and_robots.toml")
    assert reference == "myohand"
    by_name = {e.name: e for e in entries}
    human = evaluate_entry(by_name["myohand"]).metrics
    assert human.thumb == "THtip" and human.opposable["IFtip"] > 0
    mpl = evaluate_entry(by_name["mpl"])
    assert mpl.hand.couplings["prosthesis/index_DIP"].driver == "prosthesis/index_MCP"
    assert mpl.metrics.definitions["prosthesis/index_distal"].joint_names == (
        "prosthesis/index_ABD", "prosthesis/index_MCP"
    )  # fmt: skip
