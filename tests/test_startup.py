"""Start-up: each entry point imports only what it uses; the size-chosen engine gives the compiled engine's results."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import hand_design
from hand_design.cli import main
from hand_design.engines import NUMPY_BELOW, choose_engine, default_engine
from hand_design.hand_metrics import evaluate_hand
from hand_design.model import HandModel
from hand_design.sampling import Sampling
from hand_design.spec import HandSpec

ROOT = Path(__file__).resolve().parent.parent
FIXTURE = Path(__file__).parent / "fixtures" / "three_finger.urdf"
#: Packages no small evaluation needs: meshes, drawing, distribution, parquet, searches, numba (and what they pull in).
HEAVY = ("trimesh", "yourdfpy", "scipy", "numba", "llvmlite", "matplotlib", "meshcat", "dask", "distributed")
HEAVY += ("pyarrow", "cma", "pymoo", "mujoco", "psutil", "tqdm")
#: ``--help`` needs not even these.
HELP_HEAVY = (*HEAVY, "numpy", "pinocchio", "xacro", "lxml")
SMALL = ["evaluate-model", str(FIXTURE), "--thumb", "f1_tip", "--tip", "f3_tip", "--step", "15", "--voxel", "0.01"]


def _imported_after(code: str) -> list[str]:
    """The top-level packages in ``sys.modules`` after ``code`` runs in a fresh interpreter (its stdout is dropped)."""
    script = (
        "import contextlib, io, json, sys\n"
        f"with contextlib.redirect_stdout(io.StringIO()):\n{textwrap.indent(code, '    ')}\n"
        "print(json.dumps(sorted({m.split('.')[0] for m in sys.modules if sys.modules[m] is not None})))\n"
    )
    res = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout.splitlines()[-1])


def test_help_and_every_command_help_import_no_computation():
    commands = ["urdf", "evaluate", "reproduce", "resolution", "optimise", "evaluate-model", "compare", "show"]
    code = (
        "import hand_design, hand_design.cli\n"
        f"for argv in [['--help']] + [[c, '--help'] for c in {commands!r}]:\n"
        "    with contextlib.suppress(SystemExit):\n"
        "        hand_design.cli.main(argv)"
    )
    found = _imported_after(code)
    assert "hand_design" in found
    assert [m for m in HELP_HEAVY if m in found] == []


def test_a_small_evaluate_model_imports_no_meshes_drawing_or_numba():
    found = _imported_after(f"import hand_design.cli; assert hand_design.cli.main({SMALL!r}) == 0")
    assert "pinocchio" in found and "numpy" in found  # it did evaluate
    assert [m for m in HEAVY if m in found] == []


def test_the_package_names_resolve_on_first_use():
    for name in hand_design.__all__:
        value = getattr(hand_design, name)
        home = hand_design._HOMES.get(name)
        assert home is None or value is getattr(sys.modules[f"hand_design.{home}"], name)
    assert set(hand_design.__all__) == {*hand_design._HOMES, "__version__"}
    assert set(hand_design.__all__) <= set(dir(hand_design))
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        hand_design.nothing  # noqa: B018


def test_the_engine_is_chosen_by_size_unless_named():
    assert choose_engine(None, NUMPY_BELOW - 1) == "numpy"
    assert choose_engine(None, NUMPY_BELOW) == default_engine() == "compiled"
    assert choose_engine(None, 10, collisions=True) == "compiled"  # numpy would test collisions by the reference loop
    assert choose_engine("compiled", 10) == "compiled" and choose_engine("reference", 10**9) == "reference"


def test_the_size_chosen_engine_gives_the_compiled_results():
    hand = HandModel.load(FIXTURE)
    spec = HandSpec.from_tips(["f3_tip"], thumb="f1_tip")
    sampling = Sampling(step=math.radians(15), voxel_size=0.01)
    auto = evaluate_hand(hand, spec, sampling)
    named = evaluate_hand(hand, spec, Sampling(step=math.radians(15), voxel_size=0.01, engine="compiled"))
    assert auto.engine == "numpy" and named.engine == "compiled"
    assert sum(m.n_configurations for m in auto.chains.values()) < NUMPY_BELOW
    assert auto.overlaps == named.overlaps
    for tip, m in named.chains.items():
        a = auto.chains[tip]
        assert a.voxels == m.voxels and a.n_configurations == m.n_configurations and a.rank == m.rank
        assert a.manipulability == pytest.approx(m.manipulability, rel=1e-12)
        assert a.sensitivity == pytest.approx(m.sensitivity, rel=1e-12)


def test_a_missing_optional_package_is_one_line_and_nothing_written(tmp_path, monkeypatch, capsys):
    toml = tmp_path / "hands.toml"
    hand = f'name = "three"\nmodel = "{FIXTURE}"\nthumb = "f1_tip"\ntips = ["f3_tip"]\nstep_deg = 15\n'
    toml.write_text(f"[[hand]]\n{hand}")
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # as if not installed: compare draws its figures with it
    assert main(["compare", str(toml), "-o", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err.splitlines()
    needs = "this command needs the package 'matplotlib', which is not installed: pip install matplotlib"
    assert err == [f"hand-design: error: {needs}"]
    assert not (tmp_path / "out").exists()
