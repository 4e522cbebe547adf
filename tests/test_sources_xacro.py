"""Any Xacro template: its declared arguments, its expansion, and the errors of bad templates."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from hand_design.exceptions import ModelError, UnknownNameError
from hand_design.sources.xacro import XacroTemplate, argument_text, is_xacro

TEMPLATE = """<?xml version="1.0"?>
<robot name="two_link" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:arg name="l1" default="0.05"/>
  <xacro:arg name="l2" default="${0.01 * 3}"/>
  <xacro:include filename="inc.xacro"/>
  <link name="base"/>
  <link name="l1_link"/>
  <link name="tip"/>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="l1_link"/>
    <origin xyz="0 0 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
  <joint name="j_tip" type="fixed">
    <parent link="l1_link"/><child link="tip"/>
    <origin xyz="$(arg l1) 0 $(arg l2)"/>
  </joint>
</robot>
"""
INCLUDE = """<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro"><xacro:arg name="from_include" default="7"/></robot>
"""


@pytest.fixture()
def template(tmp_path: Path) -> Path:
    (tmp_path / "inc.xacro").write_text(INCLUDE)
    path = tmp_path / "two.urdf.xacro"
    path.write_text(TEMPLATE)
    return path


def _tip_origin(text: str) -> list[float]:
    robot = ET.fromstring(text)
    joint = next(j for j in robot.iter("joint") if j.get("name") == "j_tip")
    return [float(x) for x in joint.find("origin").get("xyz").split()]


def test_declared_arguments_with_their_evaluated_defaults(template: Path) -> None:
    """Every xacro:arg, the included file's too, with xacro's evaluation of its default."""
    t = XacroTemplate.read(template)
    assert dict(t.defaults) == {"l1": "0.05", "l2": "0.03", "from_include": "7"}


def test_expand_applies_given_arguments_and_defaults(template: Path) -> None:
    """A given argument lands in the URDF; the others keep their defaults."""
    t = XacroTemplate.read(template)
    assert _tip_origin(t.expand()) == pytest.approx([0.05, 0.0, 0.03])
    assert _tip_origin(t.expand({"l1": 0.125})) == pytest.approx([0.125, 0.0, 0.03])


def test_undeclared_argument_is_named(template: Path) -> None:
    """An argument the template does not declare is an error naming it and the valid ones."""
    t = XacroTemplate.read(template)
    with pytest.raises(UnknownNameError, match=r"'l3'.*l1"):
        t.expand({"l3": 1.0})


def test_template_xacro_cannot_expand_names_the_file(tmp_path: Path) -> None:
    """xacro's own message, with the file's name."""
    bad = tmp_path / "bad.urdf.xacro"
    bad.write_text('<robot xmlns:xacro="http://www.ros.org/wiki/xacro"><link name="${undefined_name}"/></robot>')
    with pytest.raises(ModelError, match=r"bad\.urdf\.xacro.*undefined_name"):
        XacroTemplate.read(bad)


def test_expansion_without_robot_is_refused(tmp_path: Path) -> None:
    """A template that yields no <robot> is refused (and says what it yields)."""
    bad = tmp_path / "scene.xacro"
    bad.write_text('<mujoco xmlns:xacro="http://www.ros.org/wiki/xacro"><worldbody/></mujoco>')
    t = XacroTemplate.read(bad)
    with pytest.raises(ModelError, match="<mujoco>"):
        t.expand()


def test_missing_template(tmp_path: Path) -> None:
    """A missing file is a ModelError naming it."""
    with pytest.raises(ModelError, match="nothere"):
        XacroTemplate.read(tmp_path / "nothere.xacro")


def test_argument_text_and_suffix() -> None:
    """Floats keep every digit, booleans are xacro's, and .xacro files are recognised."""
    assert argument_text(0.1 + 0.2) == "0.30000000000000004"
    assert argument_text(True) == "true"
    assert is_xacro("a/hand.urdf.xacro") and is_xacro("H.XACRO") and not is_xacro("hand.urdf")
