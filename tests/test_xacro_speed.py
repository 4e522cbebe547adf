"""The fast Xacro expansion (files parsed once, expressions compiled once) gives plain xacro's text, byte for byte.

The independent computation is plain ``xacro.process_file(path, mappings=...).toprettyxml(indent="  ")``, run here
without the package's hooks; bad files that xacro reads (``xacro.load_yaml`` of a device or a FIFO) fail in one line.
"""

from __future__ import annotations

import os
import threading
from pathlib import Path

import pytest

from hand_design import HandParameters
from hand_design.cli import main
from hand_design.exceptions import ModelError
from hand_design.sources.xacro import XacroTemplate, run_xacro
from hand_design.urdf import generate_urdf, template_path

TEMPLATES = Path(__file__).resolve().parents[1] / "examples" / "templates"
REFERENCE = HandParameters()
#: Designs of the paper template: other lengths, a mount and per-finger lengths and ranges.
DESIGNS = (
    REFERENCE,
    HandParameters(thumb=(0.21, 0.17, 0.13), finger=(0.19, 0.14, 0.12)),
    REFERENCE.with_values({"thumb_dx": 0.02, "index_roll": 0.1, "little_distal": 0.11, "ring_q3_lower": -1.2}),
)
#: ``(design, thumb, fingers, visuals)``: the whole hand (as written to a study's outputs), a thumb job's, a
#: four-finger job's, one finger's and two fingers' URDF (as a sweep's jobs expand them, without visuals).
CASES = (
    (0, True, True, True),
    (1, True, True, True),
    (2, True, True, True),
    (1, True, False, False),
    (2, True, False, False),
    (1, False, True, False),
    (2, False, True, False),
    (2, False, ("index",), False),
    (2, True, ("middle", "little"), True),
)


def plain_xacro(path: Path, mappings: dict[str, str]) -> str:
    """What xacro alone gives (it may change the working directory: restored)."""
    import xacro

    cwd = os.getcwd()
    try:
        return xacro.process_file(str(path), mappings=dict(mappings)).toprettyxml(indent="  ")
    finally:
        os.chdir(cwd)


@pytest.mark.parametrize(("design", "thumb", "fingers", "visuals"), CASES)
def test_paper_template_as_plain_xacro(design: int, thumb: bool, fingers: object, visuals: bool) -> None:
    """The paper template's expansion for a design and a chain subset: plain xacro's bytes."""
    params = DESIGNS[design]
    got = generate_urdf(params, thumb=thumb, fingers=fingers, visuals=visuals)
    assert got == plain_xacro(template_path(), params.xacro_arguments(thumb=thumb, fingers=fingers, visuals=visuals))


def test_paper_template_with_capsules_as_plain_xacro() -> None:
    """With collision capsules (``collision_radius``), with and without visuals: plain xacro's bytes."""
    for visuals in (True, False):
        args = {**DESIGNS[2].xacro_arguments(visuals=visuals), "collision_radius": "0.012"}
        assert run_xacro(template_path(), dict(args)) == plain_xacro(template_path(), args)


def test_chain_subsets_hold_only_their_chains() -> None:
    """A thumb job's URDF has no finger joint, a one-finger job's only that finger's (counted in the text)."""
    thumb = generate_urdf(REFERENCE, fingers=False, visuals=False)
    assert thumb.count('type="revolute"') == 5 and "index_" not in thumb and "<visual>" not in thumb
    index = generate_urdf(REFERENCE, thumb=False, fingers=("index",), visuals=False)
    assert index.count('type="revolute"') == 4 and "thumb_" not in index and "middle_" not in index


@pytest.mark.parametrize(
    ("name", "args"),
    [
        ("gripper3.urdf.xacro", {}),
        ("gripper3.urdf.xacro", {"f_prox": 0.06, "f_dist": 0.03, "finger_gap": 0.05}),
        ("gripper3.urdf.xacro", {"th_prox": 0.031, "th_dist": 0.049, "palm_h": 0.07, "digit_r": 0.01}),
        ("hand4_mimic.urdf.xacro", {}),
    ],
)
def test_user_templates_as_plain_xacro(name: str, args: dict[str, float]) -> None:
    """A user's template with several argument sets: the expansion is plain xacro's, with the same arguments."""
    template = XacroTemplate.read(TEMPLATES / name)
    assert template.expand(args) == plain_xacro(template.path, template.arguments(args))


def test_edited_template_is_parsed_again(tmp_path: Path) -> None:
    """The parse cache follows the file: an edited template (or include) expands as its new text does."""
    inc = tmp_path / "inc.xacro"
    inc.write_text('<robot xmlns:xacro="http://www.ros.org/wiki/xacro"><link name="a"/></robot>')
    top = tmp_path / "t.urdf.xacro"
    top.write_text(
        '<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="r"><xacro:include filename="inc.xacro"/></robot>'
    )
    assert '<link name="a"/>' in run_xacro(top, {})
    inc.write_text('<robot xmlns:xacro="http://www.ros.org/wiki/xacro"><link name="bb"/></robot>')
    assert run_xacro(top, {}) == plain_xacro(top, {}) and '<link name="bb"/>' in plain_xacro(top, {})


def test_missing_includes_as_plain_xacro(tmp_path: Path) -> None:
    """A missing optional include is skipped, a missing required one is a ModelError naming it, as in xacro."""
    top = tmp_path / "t.urdf.xacro"
    top.write_text(
        '<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="r">'
        '<xacro:include filename="nowhere.xacro" optional="true"/><link name="a"/></robot>'
    )
    assert run_xacro(top, {}) == plain_xacro(top, {}) and '<link name="a"/>' in plain_xacro(top, {})
    top.write_text(top.read_text().replace(' optional="true"', ""))
    with pytest.raises(ModelError, match=r"nowhere\.xacro"):
        run_xacro(top, {})


def _yaml_template(tmp_path: Path, target: str) -> Path:
    path = tmp_path / "y.urdf.xacro"
    path.write_text(
        '<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="r">'
        f'<xacro:property name="d" value="${{xacro.load_yaml(\'{target}\')}}"/><link name="${{d[\'name\']}}"/></robot>'
    )
    return path


def test_load_yaml_of_a_regular_file_as_plain_xacro(tmp_path: Path) -> None:
    """``xacro.load_yaml`` of a YAML file still reads it: the text is plain xacro's."""
    (tmp_path / "v.yaml").write_text("name: base_from_yaml\n")
    path = _yaml_template(tmp_path, "v.yaml")
    assert run_xacro(path, {}) == plain_xacro(path, {}) and 'name="base_from_yaml"' in plain_xacro(path, {})


def _expand_guarded(path: Path) -> BaseException | None:
    """Expand ``path`` in a thread, failing the test if it has not finished within 20 s (a blocking read)."""
    outcome: list[BaseException | None] = []

    def run() -> None:
        try:
            XacroTemplate.read(path)
            outcome.append(None)
        except BaseException as exc:  # handed to the test
            outcome.append(exc)

    worker = threading.Thread(target=run, daemon=True)
    worker.start()
    worker.join(20)
    assert not worker.is_alive(), "xacro blocked reading the file"
    return outcome[0]


@pytest.mark.parametrize("kind", ["device", "fifo"])
def test_load_yaml_of_a_device_or_fifo_is_one_line_model_error(tmp_path: Path, kind: str, capsys) -> None:
    """``xacro.load_yaml('/dev/zero')`` or of a FIFO: ModelError naming the file, one line; exit 2 on the CLI."""
    if kind == "fifo":
        target = str(tmp_path / "pipe.yaml")
        os.mkfifo(target)
    else:
        target = "/dev/zero"
    path = _yaml_template(tmp_path, target)
    err = _expand_guarded(path)
    assert isinstance(err, ModelError), err
    assert target in str(err) and "not a regular file" in str(err) and "\n" not in str(err)
    assert main(["evaluate-model", str(path), "--thumb", "a", "--tip", "b"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and target in lines[0] and "Traceback" not in lines[0]


def test_invalid_names_refused_every_time(tmp_path: Path) -> None:
    """xacro's refusal of ``__`` names stands with expressions compiled once: the second expansion fails too."""
    path = tmp_path / "bad.urdf.xacro"
    path.write_text(
        '<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="r"><link name="${().__class__}"/></robot>'
    )
    for _ in range(2):
        with pytest.raises(ModelError, match="invalid name"):
            run_xacro(path, {})
