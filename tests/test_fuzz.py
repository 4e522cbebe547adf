"""Property-based fuzzing of the command line, study configurations and URDF input (hypothesis).

Every run, whatever its input, must either succeed (exit 0) or print exactly one
line on stderr and exit 2: no traceback, no other status, and no file written
outside the run's own folder. The runs are in-process (``hand_design.cli.main``)
so that hundreds of examples fit in about a minute; the examples are drawn from
pools of hostile values (non-numbers, signs, zero, tiny and huge magnitudes, NaN,
inf, unicode, path tricks) mixed with valid ones, so most runs get past parsing.

The default run is bounded (``FUZZ_EXAMPLES`` examples per property, fewer for the
costly ones; under a minute here); ``-m slow`` runs the ``slow`` variants with five
to two times as many. The optimise and hands.toml properties also run the red-team's
cases of issue 22 as explicit examples, and every JSON a run writes must be strict.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import traceback
from pathlib import Path

import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, example, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from hand_design.cli import main  # noqa: E402

FUZZ_EXAMPLES = int(os.environ.get("FUZZ_EXAMPLES", "400"))

NUMBERS = [
    "abc", "", " ", "-", "1e", "0x10", "nan", "NaN", "inf", "-inf", "1e308", "-1e308", "1e-320", "5e-324",
    "0", "-0", "-1", "-30", "1e9", "-1e9", "1e12", "0.0000001", "1e-5", "3", "5", "10", "15", "30", "45",
    "90", "360", "0.05", "0.1", "0.2", "0.17", "0.5", "1", "2", "٣", "1_0", "１０",
]  # fmt: skip
LENGTH_TRIPLES = [
    ["0.17", "0.17", "0.17"], ["0.15", "0.15", "0.15"], ["0.2", "0.2", "0.11"], ["1", "2"], ["a", "b", "c"],
    ["0.17", "0.17", "nan"], ["-0.1", "0.3", "0.31"], ["0.5", "0.0", "0.01"], ["1e308", "1e308", "1e308"],
]  # fmt: skip
NAMES = ["thumb", "index", "1", "8", "x/../../EVIL", "..", "", "a b", "é", "case_1", "../up", "/abs"]


def _run(argv: list[str], cwd: Path) -> tuple[int, str]:
    """Run the CLI in ``cwd``; return (status, stderr). An escaping exception is reported as status -1."""
    err = io.StringIO()
    out = io.StringIO()
    old = Path.cwd()
    os.chdir(cwd)
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
            try:
                status = main(argv)
            except SystemExit as exc:  # argparse
                status = exc.code if isinstance(exc.code, int) else 2
            except BaseException:
                return -1, traceback.format_exc()
    finally:
        os.chdir(old)
    return status, err.getvalue()


def _check(argv: list[str], base: Path) -> None:
    """Run ``argv`` in a fresh folder under ``base``; assert the exit contract and that nothing escaped it."""
    run = base / f"run{len(list(base.iterdir()))}"
    run.mkdir()
    before = _outside(base, run)
    status, err = _run(argv, run)
    assert status != -1, f"{argv}: exception escaped\n{err}"
    assert "Traceback" not in err, f"{argv}:\n{err}"
    if status == 0:
        pass
    else:
        lines = [ln for ln in err.splitlines() if ln.strip()]
        assert status == 2, f"{argv}: exit {status}\n{err}"
        assert len(lines) == 1, f"{argv}: {len(lines)} stderr lines\n{err}"
    after = _outside(base, run)
    assert after == before, f"{argv}: wrote beside its folder, in {base.parent} or {base}"
    for path in run.rglob("*.json"):  # strict JSON: no NaN or Infinity
        json.loads(path.read_text(), parse_constant=_no_constant)


def _no_constant(name: str) -> None:
    raise AssertionError(f"non-standard JSON constant {name}")


def _outside(base: Path, run: Path) -> tuple[int, int]:
    """Modification times of the folders beside ``run``: a run may write only inside ``run`` (its working folder).

    A new entry beside ``base`` or beside ``run`` changes its folder's mtime. Comparing
    two stamps keeps each check O(1); listing the shared temporary folder, which grows
    by one folder an example, made the long runs quadratic.
    """
    return base.parent.stat().st_mtime_ns, base.stat().st_mtime_ns


def _examples(name: str, values: list[str]):
    """Hypothesis ``@example`` for each of ``values`` (argument ``name``): the known cases run every time."""

    def decorate(test):
        for value in reversed(values):
            test = example(**{name: value})(test)
        return test

    return decorate


def _opt(flag: str, pool: list[str]):
    return st.one_of(st.just([]), st.sampled_from(pool).map(lambda v: [flag, v]))


evaluate_args = st.tuples(
    _opt("--thumb-step", NUMBERS),
    _opt("--finger-step", NUMBERS),
    _opt("--voxel", NUMBERS),
    _opt("--engine", ["compiled", "numpy", "gpu", ""]),
    st.one_of(st.just([]), st.sampled_from(LENGTH_TRIPLES).map(lambda v: ["--thumb", *v])),
    st.one_of(st.just([]), st.sampled_from(LENGTH_TRIPLES).map(lambda v: ["--finger", *v])),
    st.one_of(st.just([]), st.just(["--set", "design"]), st.just(["--set", "bogus"])),
)

urdf_args = st.tuples(
    st.one_of(st.just([]), st.sampled_from(LENGTH_TRIPLES).map(lambda v: ["--thumb", *v])),
    st.one_of(st.just([]), st.sampled_from(LENGTH_TRIPLES).map(lambda v: ["--finger", *v])),
    st.one_of(st.just([]), st.sampled_from(["out.urdf", "sub/out.urdf", "missing/dir/out.urdf", "", "."]).map(
        lambda v: ["-o", v]
    )),
)  # fmt: skip

COARSE = ["--thumb-step", "30", "--finger-step", "30"]


def _evaluate_argv(parts) -> list[str]:
    argv = ["evaluate", *(a for p in parts for a in p)]
    # keep the valid runs quick: coarse steps unless the example sets its own
    if "--thumb-step" not in argv:
        argv += ["--thumb-step", "30"]
    if "--finger-step" not in argv:
        argv += ["--finger-step", "30"]
    return argv


_FUZZ = settings(
    max_examples=FUZZ_EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
    derandomize=True,
)


@settings(_FUZZ, max_examples=FUZZ_EXAMPLES // 2)  # the slow variant runs four times this
@given(parts=evaluate_args)
def test_fuzz_evaluate(parts, tmp_path_factory):
    _check(_evaluate_argv(parts), tmp_path_factory.mktemp("fuzz_eval"))


@settings(_FUZZ, max_examples=FUZZ_EXAMPLES // 2)
@given(parts=urdf_args)
def test_fuzz_urdf(parts, tmp_path_factory):
    _check(["urdf", *(a for p in parts for a in p)], tmp_path_factory.mktemp("fuzz_urdf"))


# ------------------------------------------------------------------ study configurations
TOML_VALUES = [
    "1", "0", "-1", "1e308", "-1e308", "1e-320", "0.000001", "0.0001", "nan", "inf", '"x"', '""', "true", "[]",
    "[1, 2]", "[0.17, 0.17, 0.17]", "{}", '"../../EVIL"', "0.05", "5", "3", "30", "0.01", "[[1]]",
]  # fmt: skip
TOML_KEYS = [
    ("designs", "length_step"), ("sampling", "thumb_step_deg"), ("sampling", "finger_step_deg"),
    ("sampling", "voxel_size"), ("sampling", "voxel_eps"), ("sampling", "engine"), ("sampling", "sensitivity_hold_deg"),
    ("search", "tie_tolerance"), ("resolution", "thumb"), ("resolution", "tolerance"), ("resolution", "voxel_sizes"),
    ("hand", "thumb_length"), ("hand", "reference_finger"), ("hand.layout", "middle"), ("bogus", "key"),
    ("cases", "1"), ("cases", "x/../../EVIL"), ("cases", ""), ("cases", "é"),
]  # fmt: skip


def _toml(entries) -> str:
    tables: dict[str, list[str]] = {}
    for (table, key), value in entries:
        key_text = key if key.replace("_", "").isalnum() and key.isascii() else f'"{key}"'
        tables.setdefault(table, []).append(f"{key_text} = {value}")
    return "".join(f"[{t}]\n" + "\n".join(lines) + "\n" for t, lines in tables.items())


toml_docs = st.lists(st.tuples(st.sampled_from(TOML_KEYS), st.sampled_from(TOML_VALUES)), max_size=4).map(_toml)
raw_docs = st.one_of(
    toml_docs,
    st.binary(max_size=200).map(lambda b: b.decode("latin-1")),
    st.just("[" * 5000),
    st.just("a = " + "[" * 20000 + "]" * 20000),
    st.just("\ufeff[designs]\nlength_step = 0.01\n"),
)


WEIGHTS = [["1", "0", "0"], ["0.3", "0.3", "0.3"], ["nan", "0", "0"], ["-1", "2", "0"], ["1", "1"], ["a", "b", "c"]]


@_FUZZ
@given(doc=raw_docs, weights=st.one_of(st.just([]), st.sampled_from(WEIGHTS).map(lambda w: ["--weights", *w])))
def test_fuzz_study_config(doc, weights, tmp_path_factory):
    """Loading and printing any configuration: exit 0 or one line and 2."""
    base = tmp_path_factory.mktemp("fuzz_cfg")
    cfg = base.parent / f"{base.name}.toml"  # beside the folder: written before the snapshot
    cfg.write_bytes(doc.encode("utf-8", "surrogateescape") if isinstance(doc, str) else doc)
    _check(["reproduce", "--config", str(cfg), "--print-config", *weights], base)


show_args = st.tuples(
    _opt("--thumb-step", NUMBERS),
    _opt("--finger-step", NUMBERS),
    _opt("--voxel", ["0.05", "0.1", "abc", "0", "-1", "1e308", "nan"]),
    _opt("--points", ["1000", "0", "-5", "abc", "1e12", "5000"]),
    _opt("--pose", ["open", "zero", "grasp", "bogus"]),
    _opt("--case", ["99", "", "../x", "0"]),  # a valid case would run the whole study
    _opt("--q", ["thumb=10,20,30,40,50", "thumb=abc", "index=1e308", "bogus=1", "thumb="]),
    st.one_of(st.just([]), st.sampled_from(LENGTH_TRIPLES).map(lambda v: ["--thumb", *v])),
)


@settings(_FUZZ, max_examples=max(10, FUZZ_EXAMPLES // 8))  # each valid run starts a meshcat server
@given(parts=show_args, html=st.sampled_from(["scene.html", "sub/scene.html", "", "."]))
def test_fuzz_show_html(parts, html, tmp_path_factory):
    argv = ["show", "--html", html, "--no-cache", "--quiet", *(a for p in parts for a in p)]
    for flag, coarse in (("--thumb-step", "30"), ("--finger-step", "30"), ("--points", "1000")):
        if flag not in argv:
            argv += [flag, coarse]
    _check(argv, tmp_path_factory.mktemp("fuzz_show"))


# ------------------------------------------------------------------ URDF input
LINK = '<link name="{n}"/>'
JOINT = (
    '<joint name="{n}" type="{kind}"><parent link="{p}"/><child link="{c}"/>'
    '<origin xyz="{xyz}" rpy="0 0 0"/><axis xyz="{axis}"/>'
    '<limit lower="{lo}" upper="{hi}" effort="1" velocity="1"/>{mimic}</joint>'
)
URDF_NUMBERS = ["0", "1", "-1", "0.5", "1e9", "-1e9", "nan", "inf", "abc", "", "1e-320", "3.14159"]


@st.composite
def urdfs(draw):
    n = draw(st.integers(1, 4))
    links = [LINK.format(n="base")] + [LINK.format(n=f"l{i}") for i in range(n)]
    joints = []
    for i in range(n):
        parent = "base" if i == 0 else draw(st.sampled_from(["base", f"l{i - 1}", f"l{i}", "missing"]))
        mimic = draw(
            st.sampled_from(
                ["", f'<mimic joint="j{max(0, i - 1)}" multiplier="{draw(st.sampled_from(URDF_NUMBERS))}"/>']
            )
        )
        joints.append(
            JOINT.format(
                n=f"j{i}",
                kind=draw(st.sampled_from(["revolute", "prismatic", "continuous", "fixed", "floating", "bogus"])),
                p=parent,
                c=f"l{i}",
                xyz=" ".join(draw(st.sampled_from(URDF_NUMBERS)) for _ in range(3)),
                axis=draw(st.sampled_from(["0 0 1", "1 0 0", "0 0 0", "nan 0 1", "1 1"])),
                lo=draw(st.sampled_from(URDF_NUMBERS)),
                hi=draw(st.sampled_from(URDF_NUMBERS)),
                mimic=mimic,
            )
        )
    body = "".join(links + joints)
    return draw(st.sampled_from([f'<robot name="r">{body}</robot>', f"<robot>{body}", body, "<robot/>", "not xml"]))


@_FUZZ
@given(text=urdfs(), tips=st.sampled_from([["--tips", "auto"], ["--tip", "l0"], ["--tip", "l3", "--tip", "l1"]]),
       step=st.sampled_from(["30", "90", "abc", "1e-320", "1e12", "-5"]))  # fmt: skip
def test_fuzz_evaluate_model(text, tips, step, tmp_path_factory):
    base = tmp_path_factory.mktemp("fuzz_model")
    path = base.parent / f"{base.name}.urdf"
    path.write_text(text)
    _check(["evaluate-model", str(path), *tips, "--step", step, "--fit-step"], base)


# ------------------------------------------------------------------ optimise TOML and hands.toml
FIXTURES = Path(__file__).parent / "fixtures"
HOSTILE = ["0", "-1", "1", "2", "3", "1e308", "5e-324", "nan", "inf", "-inf", "4294967296", "100000000", "1e9",
           "0.5", '"x"', "true", "[]", "[1, 2]"]  # fmt: skip
OPTIMISER_KEYS = [
    ("optimiser", "method", ['"cmaes"', '"nsga2"', '"exhaustive"', '"bogus"']), ("optimiser", "seed", HOSTILE),
    ("optimiser", "restarts", HOSTILE), ("optimiser", "population", HOSTILE), ("optimiser", "generations", HOSTILE),
    ("optimiser", "sigma0", HOSTILE), ("normalisation", "method", ['"sample"', '"space"', '"fixed"', '"paper"']),
    ("normalisation", "samples", HOSTILE), ("normalisation", "seed", HOSTILE), ("normalisation", "z_m", HOSTILE),
    ("objective", "weights", ["[1.7e308, 1.7e308, 0]", "[nan, 0, 0]", "[1, 0, 0]", "[0, 0, 0]", "[1e9, 1, 1]"]),
    ("objective", "objectives", ['["z1", "z2"]', '["z1", "z1"]', "[]"]), ("space", "tolerance", HOSTILE),
    ("space", "paper_rules", ["false", "true", "1"]), ("space", "minimum", HOSTILE),
]  # fmt: skip
VARIABLES = ["thumb_metacarpal", "thumb_proximal", "thumb_distal", "index_proximal", "index_middle", "bogus"]
VALID_SPACE = "".join(
    f'\n[[variable]]\nname = "{n}"\nlower = {lo}\nupper = {hi}\nstep = 0.01\n'
    for n, lo, hi in (("thumb_metacarpal", 0.17, 0.21), ("thumb_distal", 0.10, 0.14))
)
BOUNDS = ["0.1", "0.17", "0.2", "0.31", "0.0001", "-1", "1e308", "nan", "inf", "5e-324"]


@st.composite
def optimise_docs(draw) -> str:
    """An optimise configuration: coarse sampling, a small budget, hostile values for some keys and variables."""
    head = {
        "optimiser": {"budget": "3", "method": '"cmaes"'},
        "sampling": {"thumb_step_deg": "30", "finger_step_deg": "30"},
        "objective": {"case": '"1"', "finger_terms": '"index"'},
        "normalisation": {"samples": "2"},
    }
    for table, key, pool in draw(st.lists(st.sampled_from(OPTIMISER_KEYS), max_size=2)):
        head.setdefault(table, {})[key] = draw(st.sampled_from(pool))
    if "weights" in head["objective"]:
        del head["objective"]["case"]
    text = "".join(f"[{t}]\n" + "".join(f"{k} = {v}\n" for k, v in kv.items()) for t, kv in head.items())
    if draw(st.integers(0, 2)):  # a valid space (2 designs), to which the draws below add
        text += VALID_SPACE
    for _ in range(draw(st.sampled_from([0, 0, 1, 2]))):
        lo, hi = draw(st.sampled_from(BOUNDS)), draw(st.sampled_from(BOUNDS))
        step = draw(st.sampled_from(["step = 0.01", "step = 0.0001", "continuous = true", "step = nan", "step = 0"]))
        text += f'\n[[variable]]\nname = "{draw(st.sampled_from(VARIABLES))}"\nlower = {lo}\nupper = {hi}\n{step}\n'
    if draw(st.integers(0, 3)) == 0:
        params = draw(st.lists(st.sampled_from(VARIABLES), min_size=1, max_size=2))
        value = draw(st.sampled_from(BOUNDS))
        text += f'\n[[constraint]]\nkind = "sum"\nparameters = {json.dumps(params)}\nvalue = {value}\n'
    if draw(st.integers(0, 3)) == 0:
        text += f"\n[[group]]\nparameters = {json.dumps(draw(st.lists(st.sampled_from(VARIABLES), max_size=3)))}\n"
    if "[[variable]]" not in text or draw(st.booleans()):
        text += VALID_SPACE.replace("thumb_metacarpal", "index_proximal").replace("thumb_distal", "index_distal")
    return text


_HEAD = "[sampling]\nthumb_step_deg = 30\nfinger_step_deg = 30\n[normalisation]\nsamples = 2\n"
_OBJ = '[objective]\ncase = "1"\nfinger_terms = "index"\n'
_FIXED = '[space]\npaper_rules = false\n[[variable]]\nname = "thumb_metacarpal"\nlower = 0.1\nupper = 0.3\n'
_HUGE_WEIGHTS = '[objective]\nweights = [1.7e308, 1.7e308, 0]\nfinger_terms = "index"\n'
#: The red-team's optimise cases (issue 22): each gave a traceback, a hang or an invalid JSON before.
OPTIMISE_CASES = [
    f'[optimiser]\nmethod = "cmaes"\nbudget = 2\nseed = 4294967296\n{_HEAD}{_OBJ}{VALID_SPACE}',
    f'[optimiser]\nmethod = "cmaes"\nbudget = 4000\nrestarts = 1000000000\n{_HEAD}{_OBJ}{VALID_SPACE}',
    f'[optimiser]\nmethod = "nsga2"\npopulation = 100000000\n{_HEAD}{_OBJ}{VALID_SPACE}',
    f"[optimiser]\nbudget = 2\n{_HEAD.replace('samples = 2', 'samples = 100000000')}{_OBJ}{VALID_SPACE}",
    f'[optimiser]\nmethod = "nsga2"\n{_HEAD}{_OBJ}{_FIXED}continuous = true\n'
    '[[constraint]]\nkind = "sum"\nparameters = ["thumb_metacarpal"]\nvalue = 0.2\n',
    f'[optimiser]\nmethod = "exhaustive"\n{_HEAD}{_HUGE_WEIGHTS}{VALID_SPACE}',
    f'[optimiser]\nmethod = "exhaustive"\n{_HEAD}{_OBJ}{VALID_SPACE}'
    '[[group]]\nparameters = ["thumb_metacarpal", "index_proximal"]\n',
    f'[optimiser]\nmethod = "cmaes"\n{_HEAD}{_OBJ}{_FIXED.replace("upper = 0.3", "upper = 1e308")}step = 5e-324\n',
]


@settings(_FUZZ, max_examples=max(10, FUZZ_EXAMPLES // 10))
@given(doc=optimise_docs())
@_examples("doc", OPTIMISE_CASES)
def test_fuzz_optimise_config(doc, tmp_path_factory):
    """Any optimise configuration: exit 0 or one line and 2, and strict JSON (the runs in-process, serial)."""
    base = tmp_path_factory.mktemp("fuzz_opt")
    cfg = base.parent / f"{base.name}.toml"
    cfg.write_text(doc)
    _check(["optimise", "--config", str(cfg), "-o", "out", "--no-paper", "--executor", "serial", "--quiet"], base)


HAND_VALUES = {
    "step_deg": ["30", "45", "0", "-1", "nan", "inf", "1e-320", "1e308"],
    "voxel": ["0.01", "0.005", "0", "-1", "nan", "1e308", "5e-324"],
    "length": ["0.1", "5e-324", "1e300", "nan", "-1", "1e-10"],
    "pad_normal": ['{ f1_tip = [1e155, 1e155, 0] }', '{ f1_tip = [0, 0, 0] }', '{ f1_tip = "flexion" }',
                   '{ f1_tip = [nan, 0, 1] }', '{ f3_tip = [1.7e308, 0, -1.7e308] }'],
    "mimic": ['{ f2_j1 = { joint = "f1_j1", multiplier = 1e300 } }', '{ f2_j1 = { joint = "f1_j1", offset = nan } }',
              '{ f2_j1 = { joint = "bogus" } }', '{ f2_j1 = { joint = "f1_j1", offset = 1e308 } }'],
    "hold": ["{ f2_j1 = 1e308 }", "{ f2_j1 = nan }", "{ f2_j1 = 0 }", "{ bogus = 0 }"],
    "ranges": ["{ f2_j1 = [-90, 90] }", "{ f2_j1 = [90, -90] }", "{ f2_j1 = [nan, 1] }", "{ f2_j1 = [-1e308, 1e308] }"],
    "voxels_per_reach": ["40", "0", "1e308", "nan"],
}  # fmt: skip


@st.composite
def hands_docs(draw) -> str:
    """A hands.toml of one or two hands on the three-finger fixture, some keys hostile."""
    text = ""
    for i in range(draw(st.integers(1, 2))):
        keys = {"step_deg": "30", "voxel": "0.01", "ranges": "{ f2_j1 = [-90, 90] }"}
        for key in draw(st.lists(st.sampled_from(sorted(HAND_VALUES)), max_size=2)):
            keys[key] = draw(st.sampled_from(HAND_VALUES[key]))
        name = draw(st.sampled_from([f"h{i}", "h0", "a/b", ""]))
        text += (
            f'[[hand]]\nname = "{name}"\nmodel = "{FIXTURES / "three_finger.urdf"}"\nthumb = "f1_tip"\n'
            f'tips = ["f3_tip"]\n' + "".join(f"{k} = {v}\n" for k, v in keys.items())
        )
    return text


_HAND = f'[[hand]]\nname = "h"\nmodel = "{FIXTURES / "three_finger.urdf"}"\nthumb = "f1_tip"\ntips = ["f3_tip"]\n'
_HAND += "step_deg = 30\nvoxel = 0.01\nranges = { f2_j1 = [-90, 90] }\n"
#: The red-team's hands.toml cases (issue 22).
HANDS_CASES = [
    f"{_HAND}length = 5e-324\n",
    f"{_HAND}length = 1e300\n",
    f'{_HAND}mimic = {{ f2_j2 = {{ joint = "f2_j1", multiplier = 1e300 }} }}\n',
    f"{_HAND}pad_normal = {{ f1_tip = [1e155, 1e155, 0], f3_tip = [0, 1e200, 0] }}\n",
]


@settings(_FUZZ, max_examples=max(10, FUZZ_EXAMPLES // 32))  # a valid run draws figures
@given(doc=hands_docs())
@_examples("doc", HANDS_CASES)
def test_fuzz_compare_hands(doc, tmp_path_factory):
    """Any hands.toml: exit 0 or one line and 2, and strict JSON."""
    base = tmp_path_factory.mktemp("fuzz_hands")
    toml = base.parent / f"{base.name}.toml"
    toml.write_text(doc)
    _check(["compare", str(toml), "-o", "out", "--quiet"], base)


# ------------------------------------------------------------------ longer runs
@pytest.mark.slow
@settings(_FUZZ, max_examples=2 * FUZZ_EXAMPLES)
@given(parts=evaluate_args)
def test_fuzz_evaluate_long(parts, tmp_path_factory):
    _check(_evaluate_argv(parts), tmp_path_factory.mktemp("fuzz_eval"))


@pytest.mark.slow
@settings(_FUZZ, max_examples=10 * FUZZ_EXAMPLES)
@given(doc=raw_docs)
def test_fuzz_study_config_long(doc, tmp_path_factory):
    base = tmp_path_factory.mktemp("fuzz_cfg")
    cfg = base.parent / f"{base.name}.toml"
    cfg.write_bytes(doc.encode("utf-8", "surrogateescape"))
    _check(["reproduce", "--config", str(cfg), "--print-config"], base)


@pytest.mark.slow
@settings(_FUZZ, max_examples=10 * FUZZ_EXAMPLES)
@given(text=urdfs(), step=st.sampled_from(["30", "90", "abc", "1e12"]))
def test_fuzz_evaluate_model_long(text, step, tmp_path_factory):
    base = tmp_path_factory.mktemp("fuzz_model")
    path = base.parent / f"{base.name}.urdf"
    path.write_text(text)
    _check(["evaluate-model", str(path), "--tips", "auto", "--step", step], base)


@pytest.mark.slow
@settings(_FUZZ, max_examples=FUZZ_EXAMPLES // 4)
@given(doc=optimise_docs())
def test_fuzz_optimise_config_long(doc, tmp_path_factory):
    test_fuzz_optimise_config.hypothesis.inner_test(doc, tmp_path_factory)


@pytest.mark.slow
@settings(_FUZZ, max_examples=FUZZ_EXAMPLES // 16)
@given(doc=hands_docs())
def test_fuzz_compare_hands_long(doc, tmp_path_factory):
    test_fuzz_compare_hands.hypothesis.inner_test(doc, tmp_path_factory)


def test_the_outside_check_catches_a_write_beside_the_folder(tmp_path_factory):
    """The property's own check can fail: ``urdf -o ../x.urdf`` writes beside the run's folder."""
    with pytest.raises(AssertionError, match="wrote beside its folder"):
        _check(["urdf", "-o", "../escape.urdf"], tmp_path_factory.mktemp("fuzz_check"))
