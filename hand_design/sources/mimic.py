"""URDF mimic joints: parse the ``<mimic>`` tags of a ``<robot>`` element and resolve chains of mimics."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass

from ..exceptions import ModelError


@dataclass(frozen=True)
class Mimic:
    """A URDF mimic joint: ``value = multiplier * value(master) + offset``."""

    joint: str
    master: str
    multiplier: float = 1.0
    offset: float = 0.0


def _mimic_number(joint: str, element: ET.Element, attribute: str, default: float) -> float:
    raw = element.get(attribute)
    if raw is None:
        return default
    try:
        value = float(raw)
    except ValueError:
        raise ModelError.mimic(joint, f"{attribute} {raw!r} is not a number") from None
    if not math.isfinite(value):
        raise ModelError.mimic(joint, f"{attribute} {raw!r} is not finite")
    return value


def parse_mimics(robot: ET.Element) -> tuple[dict[str, Mimic], dict[str, str]]:
    """The mimic joints of a ``<robot>`` element ``{joint: Mimic}``, and the broken ones ``{joint: problem}``.

    Broken: a tag naming no joint, a joint the URDF does not have, or a fixed joint; tags of fixed joints are
    ignored. ModelError: a multiplier or offset is not a finite number, or the mimics form a cycle.
    """
    types = {j.get("name", ""): j.get("type", "") for j in robot.findall("joint")}
    out: dict[str, Mimic] = {}
    broken: dict[str, str] = {}
    for j in robot.findall("joint"):
        name, tag = j.get("name", ""), j.find("mimic")
        if tag is None or types.get(name) == "fixed":
            continue
        master = tag.get("joint")
        multiplier = _mimic_number(name, tag, "multiplier", 1.0)
        offset = _mimic_number(name, tag, "offset", 0.0)
        if not master:
            broken[name] = "its <mimic> tag names no joint"
        elif master not in types:
            broken[name] = f"it mimics {master!r}, which is not a joint of the URDF"
        elif types[master] == "fixed":
            broken[name] = f"it mimics {master!r}, a fixed joint"
        else:
            out[name] = Mimic(name, master, multiplier, offset)
    for name in list(out):
        driver, _, _ = resolve_mimic(out, name)  # raises on cycles
        if driver in broken:
            broken[name] = f"it mimics {out[name].master!r}, whose own <mimic> tag is broken"
    for name in broken:
        out.pop(name, None)
    return out, broken


def resolve_mimic(mimics: Mapping[str, Mimic], joint: str) -> tuple[str, float, float]:
    """The independent joint driving ``joint`` (itself if no mimic) and ``(scale, offset)``; ModelError on cycles."""
    scale, offset, seen = 1.0, 0.0, [joint]
    current = joint
    while current in mimics:
        m = mimics[current]
        offset += scale * m.offset
        scale *= m.multiplier
        current = m.master
        if current in seen:
            cycle = " -> ".join([*seen[seen.index(current) :], current])
            raise ModelError.mimic(joint, f"mimic joints form a cycle ({cycle})")
        seen.append(current)
    return current, scale, offset
