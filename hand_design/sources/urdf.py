"""URDF model source: read URDF text, parse its mimic tags, and build the Pinocchio model."""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..exceptions import ModelError
from ..urdf import capture_stderr, validate_urdf
from .mimic import parse_mimics, resolve_mimic
from .models import read_model

if TYPE_CHECKING:
    from ..typed import PinModel
    from .couplings import Band


@dataclass(frozen=True)
class Coupling:
    """A coupled joint ``q_joint = scale * q_driver + offset`` (``native``: Pinocchio applies it itself).

    ``source``: where it comes from (a ``<mimic>`` tag, an MJCF equality or tendon, an override).
    """

    joint: str
    driver: str
    scale: float
    offset: float
    native: bool
    source: str = "<mimic>"

    def describe(self) -> str:
        """``'dip = 1.1418 * mcp + 0 (tendon equality 'E')'``."""
        return f"{self.joint} = {self.scale:.6g} * {self.driver} + {self.offset:.6g} ({self.source})"

    def as_dict(self) -> dict[str, object]:
        """JSON-ready ``{"joint": driver, "multiplier", "offset", "source"}``."""
        return {"joint": self.driver, "multiplier": self.scale, "offset": self.offset, "source": self.source}


@dataclass(frozen=True)
class LoadedModel:
    """A model read from a source (``urdf``: its URDF text, None for MJCF), before it becomes a ``HandModel``."""

    urdf: str | None
    model: PinModel = field(repr=False)
    couplings: Mapping[str, Coupling] = field(default_factory=dict)
    broken: Mapping[str, str] = field(default_factory=dict)
    path: Path | None = None
    origin: str = ""
    bands: tuple[Band, ...] = ()


def _strip_mimics(robot: ET.Element, joints: set[str]) -> str:
    for j in robot.findall("joint"):
        tag = j.find("mimic")
        if tag is not None and j.get("name", "") in joints:
            j.remove(tag)
    return ET.tostring(robot, encoding="unicode")


def _override_mimics(robot: ET.Element, overrides: Mapping[str, tuple[str, float, float]]) -> str:
    joints = {j.get("name", ""): j for j in robot.findall("joint")}
    for name, (master, multiplier, offset) in overrides.items():
        if name not in joints:
            raise ModelError.mimic(name, f"a mimic override names {name!r}, which is not a joint of the URDF")
        if master not in joints:
            raise ModelError.mimic(name, f"an override makes it follow {master!r}, which is not a joint of the URDF")
        j = joints[name]
        old = j.find("mimic")
        if old is not None:
            j.remove(old)
        ET.SubElement(
            j, "mimic", {"joint": master, "multiplier": repr(float(multiplier)), "offset": repr(float(offset))}
        )
    return ET.tostring(robot, encoding="unicode")


def _check_joints(model: PinModel, robot: ET.Element) -> None:
    """ModelError for a joint with lower > upper, or an axis that is no direction (zero, too small or large)."""
    for j in range(1, model.njoints):
        jm, name, lower, upper = model.joints[j], model.names[j], model.lowerPositionLimit, model.upperPositionLimit
        if not abs(float(np.linalg.norm(getattr(jm.extract(), "axis", np.ones(1)))) - 1.0) < 1e-9:
            xyz = [a.get("xyz") for e in robot.iter("joint") if e.get("name") == name for a in e.iter("axis")]
            raise ModelError(
                f"URDF joint {name!r} has axis xyz={xyz[0]!r}, which is no direction; give a non-zero axis"
            )
        if jm.nq == 1 and not lower[jm.idx_q] <= upper[jm.idx_q]:
            lo, hi = lower[jm.idx_q], upper[jm.idx_q]
            raise ModelError(f"URDF joint {name!r} has limits lower={lo:g} > upper={hi:g}; give lower <= upper")


def load_urdf(
    source: str | os.PathLike[str], *, mimic: Mapping[str, tuple[str, float, float]] | None = None
) -> LoadedModel:
    """Read (``str``: URDF text, else a file path), validate and build a URDF.

    ``mimic``: ``{joint: (master, multiplier, offset)}`` replacing or adding ``<mimic>`` tags.

    Raises:
        ModelError: The file cannot be read; the text is not XML or not a ``<robot>``; a mimic multiplier or
            offset is not a number, or mimics form a cycle; :func:`~hand_design.urdf.validate_urdf` refuses the URDF.

    """
    import pinocchio as pin

    path = None if isinstance(source, str) else Path(source)
    try:
        text = source if isinstance(source, str) else read_model(source).decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ModelError.unreadable(source, f"not UTF-8 text ({exc.reason} at byte {exc.start})") from exc
    try:
        robot = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ModelError(f"the URDF is not well-formed XML: {exc}") from None
    if robot.tag != "robot":
        raise ModelError(f"the URDF's root element is <{robot.tag}>, not <robot>")
    if mimic:
        text = _override_mimics(robot, mimic)
    mimics, broken = parse_mimics(robot)
    if broken:
        text = _strip_mimics(robot, set(broken))
    validate_urdf(text)
    # Pinocchio (>= 3.4) builds JointModelMimic joints, whose Jacobian columns it sums into the
    # master's itself; it refuses mimics of mimics and mimics of continuous joints, and for those
    # URDFs the couplings are applied here instead, on a model whose mimic joints are independent.
    native = bool(mimics) and capture_stderr(lambda: pin.buildModelFromXML(text, mimic=True))[0] is None
    model = pin.buildModelFromXML(text, mimic=native)  # validate_urdf has built it without mimics
    _check_joints(model, robot)
    couplings = {}
    for name in mimics:
        driver, scale, offset = resolve_mimic(mimics, name)
        couplings[name] = Coupling(name, driver, float(scale), float(offset), native)
    return LoadedModel(text, model, couplings, broken, path)
