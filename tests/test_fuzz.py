"""Property-based fuzzing of the command line, study configurations and URDF input (hypothesis).

Every run, whatever its input, must either succeed (exit 0) or print exactly one
line on stderr and exit 2: no traceback, no other status, and no file written
outside the run's own folder. The runs are in-process (``hand_design.cli.main``)
so that hundreds of examples fit in about a minute; the examples are drawn from
pools of hostile values (non-numbers, signs, zero, tiny and huge magnitudes, NaN,
inf, unicode, path tricks) mixed with valid ones, so most runs get past parsing.

The default run is bounded (``FUZZ_EXAMPLES`` examples per property); ``-m slow``
runs the ``slow`` variants with ten times as many.
"""

from __future__ import annotations

import contextlib
import io
import os
import traceback
from pathlib import Path

import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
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


def _outside(base: Path, run: Path) -> tuple[int, int]:
    """Modification times of the folders beside ``run``: a run may write only inside ``run`` (its working folder).

    A new entry beside ``base`` or beside ``run`` changes its folder's mtime. Comparing
    two stamps keeps each check O(1); listing the shared temporary folder, which grows
    by one folder an example, made the long runs quadratic.
    """
    return base.parent.stat().st_mtime_ns, base.stat().st_mtime_ns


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


@_FUZZ
@given(parts=evaluate_args)
def test_fuzz_evaluate(parts, tmp_path_factory):
    _check(_evaluate_argv(parts), tmp_path_factory.mktemp("fuzz_eval"))


@_FUZZ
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


# ------------------------------------------------------------------ longer runs
@pytest.mark.slow
@settings(_FUZZ, max_examples=10 * FUZZ_EXAMPLES)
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


def test_the_outside_check_catches_a_write_beside_the_folder(tmp_path_factory):
    """The property's own check can fail: ``urdf -o ../x.urdf`` writes beside the run's folder."""
    with pytest.raises(AssertionError, match="wrote beside its folder"):
        _check(["urdf", "-o", "../escape.urdf"], tmp_path_factory.mktemp("fuzz_check"))
