"""Opposition-aware dexterity of any hand model, against a brute-force oracle on two facing planar fingers.

The fixture (tests/fixtures/opposed_fingers.urdf) holds two planar 2R fingers in the palm's z = 0 plane:
``a`` from (-0.05, 0) and its mirror image ``b`` (other lengths) from (+0.05, 0), whose pad normals point
at each other at the zero pose. Everything the package computes is recomputed here without it: the
tip positions and pad normals in closed form on the same joint grid, each position's voxel
``floor(p / voxel + 1e-9)``, each normal's bin as the nearest centre of this file's own Fibonacci lattice
(argmax of the dot products), then per voxel the bins reached, the reachability index (mean over the
voxels of bins reached / K) and the opposable voxels of the overlap: those where some bin of ``a`` and
some bin of ``b`` have centres at least 180 deg - theta apart.
"""

from __future__ import annotations

import csv
import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest
from hand_utils import evaluate_tips

from hand_design import cli
from hand_design.exceptions import ConfigError, InvalidParameterError
from hand_design.model import HandModel
from hand_design.study.compare import compare_hands
from hand_design.study.hand_table import load_hand_tables as load_hands

FIXTURE = Path(__file__).parent / "fixtures" / "opposed_fingers.urdf"
STEP = math.radians(3)
VOXEL = 0.005
HALF = math.pi / 2
#: Each finger: base x, mirrored, link lengths, ranges of q1 and q2 (see the fixture's comment).
FINGERS = {
    "a_tip": (-0.05, False, 0.05, 0.03, (-HALF, 0.0), (0.0, HALF)),
    "b_tip": (0.05, True, 0.04, 0.035, (-HALF, 0.0), (0.0, HALF)),
}
AXIAL = {"a_tip": (1.0, 0.0, 0.0), "b_tip": (1.0, 0.0, 0.0)}  # along the distal link: facing at the zero pose

# ------------------------------------------------------------------ the oracle (no package code)


def samples(lo, hi, step):
    """The package's grid of one joint: lo + k step, k = 0 .. (hi - lo) / step."""
    n = round((hi - lo) / step) + 1
    return lo + np.arange(n) * step


def closed_form(tip, step, normal):
    """Positions (N, 3) and pad normals (N, 3) of ``tip`` at every grid configuration.

    ``normal`` is the pad normal in the tip frame, whose x axis is the distal link's direction
    (angle q1 + q2, mirrored in x for b) and whose y axis is its turn by +90 deg about the joint axis.
    """
    base, mirrored, l1, l2, r1, r2 = FINGERS[tip]
    q = np.array(list(itertools.product(samples(*r1, step), samples(*r2, step))))
    q1, s = q[:, 0], q[:, 0] + q[:, 1]
    sx = -1.0 if mirrored else 1.0
    x = base + sx * (l1 * np.cos(q1) + l2 * np.cos(s))
    y = l1 * np.sin(q1) + l2 * np.sin(s)
    ex = np.stack([sx * np.cos(s), np.sin(s)], axis=1)  # the tip frame's x axis, in the palm
    ey = np.stack([-sx * np.sin(s), np.cos(s)], axis=1)  # its y axis (the joint axis is -z for b)
    nx, ny, _ = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    n = nx * ex + ny * ey
    zeros = np.zeros((len(q), 1))
    return np.hstack([x[:, None], y[:, None], zeros]), np.hstack([n, zeros])


def fibonacci(k):
    """This test's own bin centres: z_i = 1 - (2i + 1)/K, r = sqrt(1 - z^2), phi_i = i pi (3 - sqrt 5)."""
    i = np.arange(k, dtype=float)
    z = 1.0 - (2.0 * i + 1.0) / k
    r = np.sqrt(1.0 - z * z)
    phi = i * math.pi * (3.0 - math.sqrt(5.0))
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def voxel_bins(tip, k, step=STEP, voxel=VOXEL, normal=AXIAL["a_tip"]):
    """``{voxel (i, j, l): {bins reached there}}`` of ``tip``, by brute force."""
    p, n = closed_form(tip, step, normal)
    cells = np.floor(p / voxel + 1e-9).astype(int)
    bins = np.argmax(n @ fibonacci(k).T, axis=1)  # nearest centre, ties to the lowest index
    out: dict[tuple[int, ...], set[int]] = {}
    for cell, b in zip(map(tuple, cells), bins):
        out.setdefault(cell, set()).add(int(b))
    return out


def opposable_voxels(thumb, finger, k, theta_deg):
    """Voxels of both where some pair of bins has angle(centre_t, centre_f) >= 180 - theta."""
    c = fibonacci(k)
    angle = np.degrees(np.arccos(np.clip(c @ c.T, -1.0, 1.0)))
    opposing = angle >= 180.0 - theta_deg - 1e-9
    both = thumb.keys() & finger.keys()
    return {v for v in both if any(opposing[i, j] for i in thumb[v] for j in finger[v])}


def reachability(sets, k):
    return sum(len(b) for b in sets.values()) / (k * len(sets))


# ------------------------------------------------------------------ helpers


def package_bins(report, tip):
    """``{voxel: {bins}}`` of the package's voxel set of ``tip`` (its keys and orientation masks)."""
    v = report.chains[tip].voxels
    assert v.orientations is not None
    bits = np.unpackbits(np.ascontiguousarray(v.orientations).view(np.uint8), axis=1, bitorder="little")
    return {tuple(int(x) for x in cell): set(np.flatnonzero(row).tolist()) for cell, row in zip(v.indices, bits)}


def evaluate(k=64, theta_deg=30.0, engine=None, normals=AXIAL, **kw):
    return evaluate_tips(
        HandModel.load(FIXTURE), ["b_tip"], thumb="a_tip", pad_normals=normals, step=STEP, voxel_size=VOXEL,
        bins=k, opposition=math.radians(theta_deg), engine=engine, **kw,
    )  # fmt: skip


# ------------------------------------------------------------------ the exact fixture


@pytest.fixture(scope="module")
def oracle64():
    return {t: voxel_bins(t, 64) for t in FINGERS}


def test_fixture_is_not_trivial(oracle64):
    """Some overlap voxels are opposable at 30 and 90 deg and some are not; none at 0; all at 180."""
    a, b = oracle64["a_tip"], oracle64["b_tip"]
    both = a.keys() & b.keys()
    counts = [len(opposable_voxels(a, b, 64, th)) for th in (0, 30, 90, 180)]
    assert (len(a), len(b), len(both)) == (130, 126, 38)
    assert counts == [0, 21, 34, 38]


@pytest.mark.parametrize("theta", [0, 30, 90, 180])
def test_opposable_overlap_equals_brute_force(oracle64, theta):
    """evaluate_hand's opposable overlap (thumb a, tip b) is the oracle's voxel count, exactly, at each theta."""
    r = evaluate(theta_deg=theta)
    expected = opposable_voxels(oracle64["a_tip"], oracle64["b_tip"], 64, theta)
    assert round(r.opposable["b_tip"] / VOXEL**3) == len(expected)
    assert r.opposable["b_tip"] == len(expected) * VOXEL**3
    assert r.overlaps["b_tip"] == len(oracle64["a_tip"].keys() & oracle64["b_tip"].keys()) * VOXEL**3
    for tip in FINGERS:
        assert r.reachability[tip] == pytest.approx(reachability(oracle64[tip], 64), rel=1e-12)
    d = r.as_dict()
    assert d["tips"]["b_tip"]["opposable"] == r.opposable["b_tip"]
    assert d["tips"]["b_tip"]["normalised"]["opposable"] == pytest.approx(r.opposable["b_tip"] / r.length**3)
    assert "opposable" not in d["tips"]["a_tip"] and "reachability_index" in d["tips"]["a_tip"]


@pytest.mark.parametrize("engine", ["compiled", "numpy", "reference"])
def test_voxel_bins_equal_brute_force_in_every_engine(oracle64, engine):
    """Every voxel's bin set, in all three engines, is the oracle's."""
    r = evaluate(engine=engine)
    for tip in FINGERS:
        assert package_bins(r, tip) == oracle64[tip]


@pytest.mark.parametrize(("k", "theta"), [(16, 30), (16, 90), (200, 30), (200, 90), (2, 90)])
def test_other_bin_counts(k, theta):
    """The same at K = 2, 16 and 200 (several words of mask at 200)."""
    a, b = voxel_bins("a_tip", k), voxel_bins("b_tip", k)
    r = evaluate(k=k, theta_deg=theta)
    assert package_bins(r, "a_tip") == a and package_bins(r, "b_tip") == b
    assert r.opposable["b_tip"] == len(opposable_voxels(a, b, k, theta)) * VOXEL**3
    assert r.reachability["b_tip"] == pytest.approx(reachability(b, k), rel=1e-12)


def _closed_form_flexion_sense(tip):
    """+1 or -1: the sense of q2 whose tip motion (+y of the tip frame as q2 grows) points at the other tip, by the
    cosines over the zero pose (q = 0 clipped: (0, 0)) and the mid-range pose (-pi/4, pi/4), weighted by the
    distances; below 0.1 the range rule: +1 (q2 in [0, pi/2])."""
    lengths = {"a_tip": (-0.05, 1.0, 0.05, 0.03), "b_tip": (0.05, -1.0, 0.04, 0.035)}

    def at(name, q1, q2):
        x0, sx, l1, l2 = lengths[name]
        pos = [x0 + sx * (l1 * math.cos(q1) + l2 * math.cos(q1 + q2)), l1 * math.sin(q1) + l2 * math.sin(q1 + q2)]
        return np.array(pos), np.array([-sx * math.sin(q1 + q2), math.cos(q1 + q2)])  # d pos / d q2, unit

    other = "b_tip" if tip == "a_tip" else "a_tip"
    dots, dists = [], []
    for q in ((0.0, 0.0), (-math.pi / 4, math.pi / 4)):
        (p, v), (o, _) = at(tip, *q), at(other, *q)
        dots.append(v @ (o - p))
        dists.append(np.linalg.norm(o - p))
    mean = sum(dots) / sum(dists)
    return float(np.sign(mean)) if abs(mean) >= 0.1 else 1.0


def test_flexion_normals_equal_brute_force():
    """'flexion' gives each tip frame's +y: at mid-range the tips have crossed, so the geometry is ambiguous
    (weighted cosines +-0.08) and the range rule decides; the oracle agrees."""
    r = evaluate(normals={"a_tip": "flexion", "b_tip": "flexion"}, theta_deg=60)
    sa, sb = _closed_form_flexion_sense("a_tip"), _closed_form_flexion_sense("b_tip")
    assert (sa, sb) == (1.0, 1.0)
    assert r.definitions["a_tip"].pad_normal_tip == pytest.approx((0.0, sa, 0.0))
    assert r.definitions["b_tip"].pad_normal_tip == pytest.approx((0.0, sb, 0.0))
    a, b = voxel_bins("a_tip", 64, normal=(0, sa, 0)), voxel_bins("b_tip", 64, normal=(0, sb, 0))
    assert package_bins(r, "a_tip") == a and package_bins(r, "b_tip") == b
    expected = opposable_voxels(a, b, 64, 60)
    assert 0 < len(expected) < len(a.keys() & b.keys())
    assert r.opposable["b_tip"] == len(expected) * VOXEL**3


def test_tips_without_pad_normals_get_no_orientation_metrics():
    """Only the tips given a normal are binned; no opposable overlap unless the thumb has one; bins 0: none."""
    r = evaluate(normals={"b_tip": (1, 0, 0)})
    assert list(r.reachability) == ["b_tip"] and r.opposable == {}
    assert r.chains["a_tip"].voxels.orientations is None and math.isnan(r.chains["a_tip"].reachability_index)
    assert "reachability_index" not in r.as_dict()["tips"]["a_tip"]
    none = evaluate(k=0)
    assert none.reachability == {} and none.opposable == {} and none.bins == 0
    assert any("0 orientation bins" in w for w in none.warnings)
    assert none.overlaps == r.overlaps
    plain = evaluate(normals=None)
    assert plain.reachability == {} and plain.opposable == {} and "reach idx" not in plain.table()


@pytest.mark.parametrize(
    ("kw", "needle"),
    [
        ({"normals": {"palm": (1, 0, 0)}}, "pad normal given for frame 'palm', which is not a tip"),
        ({"normals": {"a_tip": (0, 0, 0)}}, "must be finite and non-zero"),
        ({"normals": {"a_tip": (1, math.nan, 0)}}, "must be finite and non-zero"),
        ({"normals": {"a_tip": (1, 0)}}, "must be three numbers"),
        ({"normals": {"a_tip": "up"}}, "give three numbers, 'flexion' or '-flexion'"),
        ({"k": 1}, "orientation bins 1"),
        ({"theta_deg": 181}, "opposition tolerance"),
    ],
)
def test_bad_orientation_input(kw, needle):
    with pytest.raises(InvalidParameterError, match=needle.replace("(", r"\(")):
        evaluate(**kw)


# ------------------------------------------------------------------ the commands


def test_evaluate_model_cli_matches_the_oracle(oracle64, capsys):
    """evaluate-model --pad-normal ... --json: the oracle's opposable volume and reachability; the table shows them."""
    argv = ["evaluate-model", str(FIXTURE), "--tip", "b_tip", "--thumb", "a_tip", "--step", "3", "--voxel", "0.005"]
    argv += ["--pad-normal", "a_tip", "1", "0", "0", "--pad-normal", "b_tip", "2", "0", "0", "--opposition", "90"]
    assert cli.main([*argv, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["orientation_bins"] == 64 and out["opposition_deg"] == 90
    b = out["tips"]["b_tip"]
    assert b["pad_normal"] == [1.0, 0.0, 0.0]
    assert b["opposable"] == len(opposable_voxels(oracle64["a_tip"], oracle64["b_tip"], 64, 90)) * VOXEL**3
    assert b["reachability_index"] == pytest.approx(reachability(oracle64["b_tip"], 64), rel=1e-12)
    assert cli.main(argv) == 0
    text = capsys.readouterr().out
    assert "reach idx" in text and "opposable" in text and "pad normal (1, 0, 0)" in text


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (["--pad-normal", "palm", "1", "0", "0"], "'palm', which is not a tip"),
        (["--pad-normal", "b_tip", "0", "0", "0"], "finite and non-zero"),
        (["--pad-normal", "b_tip", "inf", "0", "0"], "finite and non-zero"),
        (["--pad-normal", "b_tip", "1", "0"], "must be FRAME X Y Z, FRAME flexion or FRAME -flexion"),
        (["--pad-normal", "b_tip", "1", "x", "0"], "is not a number"),
        (["--pad-normal", "b_tip", "flexion", "--pad-normal", "b_tip", "1", "0", "0"], "given twice"),
        (["--bins", "1"], "--bins 1"),
        (["--opposition", "-5"], "--opposition"),
    ],
)
def test_evaluate_model_cli_bad_orientation_input_is_one_line(capsys, extra, needle):
    argv = ["evaluate-model", str(FIXTURE), "--tip", "b_tip", "--thumb", "a_tip", "--step", "15", *extra]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err, err


HANDS = f"""
[[hand]]
name = "facing"
model = "{FIXTURE}"
thumb = "a_tip"
tips = ["b_tip"]
step_deg = 3
voxel = 0.005
pad_normal = {{ a_tip = [1, 0, 0], b_tip = [1, 0, 0] }}

[[hand]]
name = "facing_flexion"
model = "{FIXTURE}"
thumb = "a_tip"
tips = ["b_tip"]
step_deg = 3
voxel = 0.005
pad_normal = {{ a_tip = "flexion", b_tip = "flexion" }}
"""


def test_compare_has_reachability_and_opposable_columns(tmp_path, oracle64):
    """hands.csv and report.md carry the reachability index and the opposable overlap (raw, / L^3, share)."""
    toml = tmp_path / "hands.toml"
    toml.write_text(HANDS)
    results = compare_hands(toml, tmp_path / "out")
    rows = {(r["hand"], r["tip"]): r for r in csv.DictReader((tmp_path / "out" / "hands.csv").open())}
    b = rows[("facing", "b_tip")]
    expected = len(opposable_voxels(oracle64["a_tip"], oracle64["b_tip"], 64, 30)) * VOXEL**3
    assert float(b["opposable"]) == expected
    assert float(b["opposable_norm"]) == pytest.approx(expected / float(b["length"]) ** 3, rel=1e-12)
    assert float(b["opposable_fraction"]) == pytest.approx(expected / float(b["overlap"]), rel=1e-12)
    assert float(b["reachability_index"]) == pytest.approx(reachability(oracle64["b_tip"], 64), rel=1e-12)
    a = rows[("facing", "a_tip")]
    assert a["opposable"] == "" and a["reachability_index"] != ""
    assert results[1].metrics.definitions["b_tip"].pad_normal_tip == pytest.approx(
        (0.0, _closed_form_flexion_sense("b_tip"), 0.0)
    )
    report = (tmp_path / "out" / "report.md").read_text()
    assert "| opposable/L^3 | opposable/overlap |" in report
    assert "pad normals: b_tip (1, 0, 0), a_tip (1, 0, 0)" in report


def test_compare_cli_pad_normal_and_bins(tmp_path, capsys):
    """compare --pad-normal sets the tip's normal in every hand that has it; a frame no hand has is an error."""
    toml = tmp_path / "hands.toml"
    toml.write_text(HANDS)
    out = tmp_path / "out"
    argv = ["compare", str(toml), "-o", str(out), "--quiet", "--bins", "16", "--opposition", "180"]
    assert cli.main([*argv, "--pad-normal", "b_tip", "0", "-1", "0"]) == 0
    rows = list(csv.DictReader((out / "hands.csv").open()))
    for r in rows:
        if r["tip"] == "b_tip":
            assert r["opposable"] == r["overlap"]  # theta 180: every overlap voxel
    capsys.readouterr()
    assert cli.main([*argv, "-o", str(tmp_path / "other"), "--pad-normal", "c_tip", "1", "0", "0"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "'c_tip', which is a tip of no hand" in err
    assert not (tmp_path / "other").exists()


@pytest.mark.parametrize(
    ("value", "needle"),
    [
        ("{ a_tip = [1, 0] }", "'hand[0].pad_normal.a_tip'"),
        ("{ a_tip = [0, 0, 0] }", "'hand[0].pad_normal.a_tip': [0, 0, 0] is zero"),
        ("{ a_tip = [1, 'x', 0] }", "'hand[0].pad_normal.a_tip': [1, 'x', 0]"),
        ("{ a_tip = 'up' }", "'hand[0].pad_normal.a_tip'"),
        ("{ palm = [1, 0, 0] }", "'hand[0].pad_normal.palm': 'palm' is not a tip"),
        ("[1, 0, 0]", "'hand[0].pad_normal'"),
    ],
)
def test_malformed_pad_normal_names_the_key(tmp_path, value, needle):
    p = tmp_path / "hands.toml"
    p.write_text(f"[[hand]]\nname = 'a'\nmodel = 'm.urdf'\nthumb = 'a_tip'\ntips = ['b_tip']\npad_normal = {value}\n")
    with pytest.raises(ConfigError, match=needle.replace("[", r"\[").replace("]", r"\]")):
        load_hands(p)
