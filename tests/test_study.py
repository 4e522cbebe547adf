"""The study end to end on reduced settings: tables, normalisation, objective, search, cache, resume."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from study_utils import REDUCED_TOML, output_bytes, read_csv

from hand_design.exceptions import NoFeasiblePairError
from hand_design.study.cache import DesignCache
from hand_design.study.config import StudyConfig
from hand_design.study.outputs import write_outputs
from hand_design.study.pairs import PairTable, normalisation, objective, search
from hand_design.study.run import run_study

FINGERS = ("index", "middle", "ring", "little")


@pytest.fixture(scope="module")
def reduced_config():
    return StudyConfig.from_toml(REDUCED_TOML)


@pytest.fixture(scope="module")
def reduced_run(tmp_path_factory, reduced_config):
    """One reduced study with its outputs and cache."""
    out = tmp_path_factory.mktemp("study")
    cache = DesignCache(out / "cache")
    t0 = time.perf_counter()
    result = run_study(reduced_config, cache=cache, executor="serial", quiet=True)
    write_outputs(result, out)
    return result, out, time.perf_counter() - t0


def test_reduced_study_runs_in_seconds(reduced_run):
    """The reduced study evaluates every design and writes every output."""
    result, out, seconds = reduced_run
    assert seconds < 60
    assert result.stats.computed == len(result.thumb_designs) + len(result.finger_designs)
    for name in ("designs.csv", "pairs.csv", "summary.json", "report.md"):
        assert (out / name).stat().st_size > 0
    for case in range(1, 8):
        assert (out / "urdf" / f"case_{case}.urdf").exists()
    assert not list(out.rglob("*.tmp"))


def _recompute(out: Path):
    """Normalisation and objectives from the written tables alone."""
    designs = read_csv(out / "designs.csv")
    pairs = read_csv(out / "pairs.csv")
    summary = json.loads((out / "summary.json").read_text())
    thumb = {r["design"]: r for r in designs if r["chain"] == "thumb"}
    index = {r["design"]: r for r in designs if r["chain"] == "index"}
    z = []
    for p in pairs:
        t, i = thumb[p["thumb_design"]], index[p["finger_design"]]
        ovr = [float(p[f"overlap_{f}"]) for f in FINGERS]
        z1 = 0.5 * float(t["manipulability"]) + 0.5 * float(i["manipulability"])
        z2w = 0.5 * float(t["volume"]) + 0.5 * float(i["volume"])
        z2o = 0.25 * sum(ovr)
        z3 = 0.5 * float(t["sensitivity"]) + 0.5 * float(i["sensitivity"])
        z.append((p, z1, z2w, z2o, 0.5 * z2w + 0.5 * z2o, z3, all(o > 0 for o in ovr)))
    return summary, z


def test_normalisation_and_objective_match_direct_recomputation(reduced_run):
    """z_m, z_w, z_s and every case's objective and optimum, recomputed from designs.csv and pairs.csv."""
    _, out, _ = reduced_run
    summary, z = _recompute(out)
    norm = [r for r in z if r[0]["in_normalisation_set"] == "1" and r[6]]
    z_m = max(r[1] for r in norm)
    z_w = max(r[2] for r in norm) + max(r[3] for r in norm)
    z_s = max(r[5] for r in norm)
    n = summary["normalisation"]
    assert n["z_m"] == pytest.approx(z_m, rel=1e-12)
    assert n["z_w"] == pytest.approx(z_w, rel=1e-12)
    assert n["z_s"] == pytest.approx(z_s, rel=1e-12)
    for name, case in summary["cases"].items():
        c1, c2, c3 = case["weights"]
        best = None
        for p, z1, _, _, z2, z3, ok in z:
            assert p["feasible"] == str(int(ok))
            f = c1 * z1 / z_m + c2 * z2 / z_w - c3 * z3 / z_s
            if ok:
                assert float(p[f"f_case_{name}"]) == pytest.approx(f, rel=1e-12, abs=1e-15)
            else:
                assert p[f"f_case_{name}"] == ""
            if ok and p["in_design_set"] == "1" and (best is None or f > best[0] + 1e-12):
                best = (f, p)
        assert case["objective"] == pytest.approx(best[0], rel=1e-12)
        assert "/".join(f"{x:.2f}" for x in case["thumb"]) == best[1]["thumb"]
        assert "/".join(f"{x:.2f}" for x in case["finger"]) == best[1]["finger"]


def test_overlaps_match_independent_intersection(reduced_run):
    """Overlap volumes of a few pairs equal Python-set intersections of the voxel sets."""
    result, _, _ = reduced_run
    d3 = result.config.metrics.voxel_size**3
    for i, j in [(0, 0), (3, 5), (len(result.thumb) - 1, len(result.fingers) - 1)]:
        t = set(result.thumb[i].voxels.keys.tolist())
        for f in FINGERS:
            expected = len(t & set(result.fingers[j][f].voxels.keys.tolist())) * d3
            assert result.pairs.overlaps[f][i, j] == pytest.approx(expected, abs=1e-15)


def test_groups_and_case_comparison(reduced_run):
    """Groups partition the cases by optimum; the case-1 comparison is a percent change."""
    _result, out, _ = reduced_run
    summary = json.loads((out / "summary.json").read_text())
    flat = sorted(c for g in summary["groups"] for c in g)
    assert flat == list(range(1, 8))
    for g in summary["groups"]:
        optima = {(tuple(summary["cases"][str(c)]["thumb"]), tuple(summary["cases"][str(c)]["finger"])) for c in g}
        assert len(optima) == 1
    base = summary["cases"]["1"]["terms"]
    for case in summary["cases"].values():
        for t, v in case["vs_case_1_percent"].items():
            assert v == pytest.approx(100 * (case["terms"][t] - base[t]) / base[t], rel=1e-9, abs=1e-9)
    assert set(summary["settings"]) >= {"thumb_step_deg", "finger_step_deg", "voxel_size", "package_version"}
    assert summary["settings"]["thumb_step_deg"] == 30


def _table(f_values, feasible):
    f_values = np.asarray(f_values, dtype=float)
    feasible = np.asarray(feasible, dtype=bool)
    zeros = np.zeros_like(f_values)
    table = PairTable(
        thumb=tuple((float(i),) for i in range(f_values.shape[0])),
        finger=tuple((float(j),) for j in range(f_values.shape[1])),
        overlaps={f: feasible.astype(float) for f in FINGERS},
        z1=f_values,
        z2w=zeros,
        z2o=zeros,
        z2=zeros,
        z3=zeros,
        feasible=feasible,
    )
    return table


def test_tie_breaking_takes_the_first_in_design_order():
    """Equal objectives: the earlier thumb design wins, then the earlier finger design."""
    f = [[0.1, 0.5, 0.2], [0.5, 0.5, 0.3]]
    table = _table(f, np.ones((2, 3)))
    opt = search(table, np.asarray(f))
    assert (opt.thumb_index, opt.finger_index, opt.ties) == (0, 1, 3)
    # within the tolerance is a tie too
    f2 = np.array([[0.5 - 1e-14, 0.1], [0.5, 0.2]])
    assert search(_table(f2, np.ones((2, 2))), f2).thumb_index == 0
    f3 = np.array([[0.5 - 1e-6, 0.1], [0.5, 0.2]])
    assert search(_table(f3, np.ones((2, 2))), f3).thumb_index == 1


def test_infeasible_pairs_are_skipped():
    """The best objective of an infeasible pair never wins; no feasible pair is an error."""
    f = np.array([[9.0, 0.1], [0.3, 0.2]])
    feasible = np.array([[False, True], [True, True]])
    table = _table(f, feasible)
    norm = normalisation(table)
    assert norm.z_m == 0.3 and norm.feasible_pairs == 3
    obj = objective(table, norm, (1.0, 0.0, 0.0))
    assert math.isnan(obj[0, 0])
    opt = search(table, obj)
    assert (opt.thumb_index, opt.finger_index) == (1, 0)
    with pytest.raises(NoFeasiblePairError):
        normalisation(_table(f, np.zeros((2, 2))))


def test_warm_cache_recomputes_nothing(reduced_run, reduced_config, monkeypatch):
    """A rerun takes every design from the cache; evaluate_chain is never called."""
    import hand_design.study.jobs as jobs_mod

    calls = []
    real = jobs_mod.evaluate_chain
    monkeypatch.setattr(jobs_mod, "evaluate_chain", lambda *a, **k: calls.append(1) or real(*a, **k))
    result, out, _ = reduced_run
    again = run_study(reduced_config, cache=DesignCache(out / "cache"), executor="serial", quiet=True)
    assert calls == []
    assert again.stats.computed == 0
    assert again.stats.cached == len(result.thumb_designs) + len(result.finger_designs)
    assert again.optima == result.optima


def test_corrupted_cache_entry_is_recomputed(reduced_run, reduced_config, tmp_path, caplog):
    """A truncated and a bit-flipped entry are reported, recomputed, and the outputs are unchanged."""
    import shutil

    _result, out, _ = reduced_run
    cache_dir = tmp_path / "cache"
    shutil.copytree(out / "cache", cache_dir)
    entries = sorted((cache_dir / "designs").rglob("*.hdc"))
    truncated, flipped = entries[0], entries[len(entries) // 2]
    truncated.write_bytes(truncated.read_bytes()[:-40])
    data = bytearray(flipped.read_bytes())
    data[len(data) // 2] ^= 0xFF
    flipped.write_bytes(bytes(data))
    with caplog.at_level("WARNING", logger="hand_design.cache"):
        again = run_study(reduced_config, cache=DesignCache(cache_dir), executor="serial", quiet=True)
    assert again.stats.computed == 2
    assert again.stats.corrupt == 2
    assert sum("corrupt" in r.message for r in caplog.records) == 2
    write_outputs(again, tmp_path / "out")
    assert output_bytes(tmp_path / "out") == output_bytes(out)


def _cli(*args, **kw):
    return subprocess.Popen(
        [sys.executable, "-m", "hand_design", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        **kw,
    )


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGINT])
def test_killed_run_resumes_with_identical_outputs(reduced_run, tmp_path, sig, user_cache):
    """Kill a serial reproduce mid-sweep; the rerun recomputes only the missing designs."""
    result, out, _ = reduced_run
    cfg = tmp_path / "study.toml"
    cfg.write_text(REDUCED_TOML)
    run_dir = tmp_path / "run"
    proc = _cli("reproduce", "--config", str(cfg), "-o", str(run_dir), "--executor", "serial", "--quiet")
    entries = user_cache / "designs"  # the user's cache (HAND_DESIGN_CACHE), not OUTPUT/cache
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if entries.exists() and sum(1 for _ in entries.rglob("*.hdc")) >= 20:
            break
        time.sleep(0.01)
    assert proc.poll() is None, "the run finished before it could be killed"
    proc.send_signal(sig)
    proc.communicate(timeout=60)
    assert proc.returncode != 0
    assert not (run_dir / "pairs.csv").exists()
    done = sum(1 for _ in entries.rglob("*.hdc"))
    total = len(result.thumb_designs) + len(result.finger_designs)
    assert 20 <= done < total
    res = subprocess.run(
        [sys.executable, "-m", "hand_design", "reproduce", "--config", str(cfg), "-o", str(run_dir),
         "--executor", "serial"],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert f"{total - done} designs computed, {done} from cache" in res.stderr
    assert output_bytes(run_dir, tables_only=True) == output_bytes(out, tables_only=True)
    assert not list(run_dir.rglob("*.tmp"))


def test_processes_executor_gives_identical_outputs(reduced_run, reduced_config, tmp_path):
    """The process pool and the serial executor write the same bytes."""
    result, out, _ = reduced_run
    again = run_study(reduced_config, cache=DesignCache(tmp_path / "cache"), executor="processes", quiet=True)
    assert again.stats.computed == len(result.thumb_designs) + len(result.finger_designs)
    write_outputs(again, tmp_path / "out")
    assert output_bytes(tmp_path / "out") == output_bytes(out)


def test_user_weights_add_a_case(reduced_config):
    """--weights adds case 8 after the seven built-in ones."""
    cfg = reduced_config.with_weights((0.5, 0.5, 0.0))
    assert [c.name for c in cfg.cases] == [str(i) for i in range(1, 9)]
    assert cfg.case(8).weights == (0.5, 0.5, 0.0)


def test_progress_logs_one_line_per_stage_when_not_a_tty(tmp_path):
    """Without a TTY, reproduce logs a line per stage (no bar); --quiet logs nothing."""
    cfg = tmp_path / "study.toml"
    cfg.write_text(REDUCED_TOML)
    res = subprocess.run(
        [sys.executable, "-m", "hand_design", "reproduce", "--config", str(cfg), "-o", str(tmp_path / "o")],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    lines = res.stderr.strip().splitlines()
    assert any(line.startswith("hand-design: designs:") for line in lines)
    assert any(line.startswith("hand-design: pairs:") for line in lines)
    assert "\r" not in res.stderr
    quiet = subprocess.run(
        [sys.executable, "-m", "hand_design", "reproduce", "--config", str(cfg), "-o", str(tmp_path / "o"), "--quiet"],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert quiet.returncode == 0 and quiet.stderr == ""


def test_no_cache_flag(tmp_path, user_cache):
    """--no-cache leaves no cache directory: neither the user's cache nor OUTPUT/cache."""
    cfg = tmp_path / "study.toml"
    cfg.write_text(REDUCED_TOML)
    res = subprocess.run(
        [sys.executable, "-m", "hand_design", "reproduce", "--config", str(cfg), "-o", str(tmp_path / "o"),
         "--no-cache", "--quiet"],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert not (tmp_path / "o" / "cache").exists()
    assert not user_cache.exists()
    assert os.path.exists(tmp_path / "o" / "summary.json")


def test_pareto_and_weight_map_outputs(reduced_run):
    """pareto.csv lists the non-dominated feasible design pairs; weight_map.csv shares sum to 1."""
    result, out, _ = reduced_run
    summary = json.loads((out / "summary.json").read_text())
    pareto = read_csv(out / "pareto.csv")
    assert len(pareto) == summary["pareto"]["pairs"] == int(result.pareto.sum())
    pairs = [p for p in read_csv(out / "pairs.csv") if p["in_design_set"] == "1" and p["feasible"] == "1"]
    terms = [(float(p["z1"]), float(p["z2"]), -float(p["z3"]), p["thumb"], p["finger"]) for p in pairs]
    # terms within 1e-9 of the term's largest magnitude are equal (s is the distal length, up to rounding)
    tol = [1e-9 * max(abs(t[k]) for t in terms) for k in range(3)]

    def dominates(q, p):
        signs = [0 if abs(q[k] - p[k]) <= tol[k] else (1 if q[k] > p[k] else -1) for k in range(3)]
        return min(signs) >= 0 and max(signs) > 0

    front = {(p[3], p[4]) for p in terms if not any(dominates(q, p) for q in terms)}
    assert {(p["thumb"], p["finger"]) for p in pareto} == front
    wmap = read_csv(out / "weight_map.csv")
    assert sum(int(r["triples"]) for r in wmap) == summary["weight_map"]["triples"] == 5151
    assert abs(sum(float(r["share"]) for r in wmap) - 1) < 1e-12
    named = {c for r in wmap for c in r["cases"].split()}
    assert named == {str(i) for i in range(1, 8)}


def test_parquet_tables_hold_the_csv_values(reduced_run, tmp_path):
    """--table-format parquet: designs and pairs with the CSV's values, typed; the report names the files."""
    import pyarrow.parquet as pq

    result, out, _ = reduced_run
    write_outputs(result, tmp_path, table_format="parquet")
    assert not (tmp_path / "pairs.csv").exists() and not (tmp_path / "designs.csv").exists()
    for name in ("designs", "pairs"):
        table = pq.read_table(tmp_path / f"{name}.parquet")
        rows = read_csv(out / f"{name}.csv")
        assert table.num_rows == len(rows) and table.schema.names == list(rows[0])
        assert str(table.schema.field("in_design_set").type) == "int8"
        for got, want in zip(table.to_pylist(), rows):
            for key, text in want.items():
                value = got[key]
                if isinstance(value, float):
                    assert (math.isnan(value) and text == "") or repr(value) == text, (name, key)
                else:
                    assert str(value) == text, (name, key)
    report = (tmp_path / "report.md").read_text()
    assert "`pairs.parquet`" in report and "`pairs.csv`" not in report


def test_parquet_without_pyarrow_is_one_line_before_any_work(tmp_path):
    cfg = tmp_path / "study.toml"
    cfg.write_text(REDUCED_TOML)
    out = tmp_path / "o"
    code = (
        "import sys\n"
        "sys.modules['pyarrow'] = None\n"
        "from hand_design.cli import main\n"
        f"sys.exit(main(['reproduce', '--config', {str(cfg)!r}, '-o', {str(out)!r}, '--table-format', 'parquet']))\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "needs pyarrow" in lines[0] and "csv" in lines[0], res.stderr
    assert not out.exists() or not any(out.iterdir())


def test_pairs_table_cache_is_checked_and_refreshed(reduced_run, tmp_path):
    """pairs.csv comes from the cache when its inputs match; a damaged cached copy is discarded, not copied."""
    result, out, _ = reduced_run
    cache = DesignCache(tmp_path / "cache")
    write_outputs(result, tmp_path / "a", cache=cache)
    (entry,) = cache.tables_dir.glob("pairs-*.csv")
    expected = (out / "pairs.csv").read_bytes()
    assert entry.read_bytes() == expected == (tmp_path / "a" / "pairs.csv").read_bytes()
    entry.write_bytes(expected.replace(b"T000", b"T999", 1))  # damaged, same name
    write_outputs(result, tmp_path / "b", cache=cache)
    assert (tmp_path / "b" / "pairs.csv").read_bytes() == expected
    (again,) = cache.tables_dir.glob("pairs-*.csv")
    assert again.read_bytes() == expected
