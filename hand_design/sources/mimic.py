"""URDF mimic joints: parse the ``<mimic>`` tags of a ``<robot>`` element and resolve chains of mimics."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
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


def _limits(joint: ET.Element) -> tuple[float, float] | None:
    """The ``<limit>`` of a revolute or prismatic joint, or None (another type, or limits that are no numbers)."""
    tag = joint.find("limit")
    if joint.get("type") not in ("revolute", "prismatic") or tag is None:
        return None
    try:
        lo, hi = float(tag.get("lower", "0")), float(tag.get("upper", "0"))
    except ValueError:
        return None
    return (lo, hi) if math.isfinite(lo) and math.isfinite(hi) and lo <= hi else None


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
    limits = {j.get("name", ""): _limits(j) for j in robot.findall("joint")}
    for name, m in out.items():  # a follower stays within its limits over its master's limits
        if limits[name] is not None and limits[m.master] is not None:
            check_follower(name, m.master, m.multiplier, m.offset, limits[m.master], limits[name])  # type: ignore[arg-type]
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


#: How far a follower may leave its own limits over its master's range: this fraction of its span (at least 1e-6).
#: Real models are loose: the Psyonic Ability's q2 goes 11% of its span past its limits, the MPL's index DIP 65%.
FOLLOWER_SLACK = 1.0


def check_follower(joint: str, master: str, scale: float, offset: float, master_range: Sequence[float],
                   limits: Sequence[float]) -> None:  # fmt: skip
    """ModelError when ``scale * q + offset`` over the master's ``master_range`` leaves the follower's ``limits``.

    A follower without finite limits (continuous) is not checked; ``FOLLOWER_SLACK`` of its span is allowed.
    """
    lo_f, hi_f = (float(x) for x in limits)
    if not (math.isfinite(lo_f) and math.isfinite(hi_f)):
        return
    ends = [scale * float(q) + offset for q in master_range]
    slack = max(1e-6, FOLLOWER_SLACK * (hi_f - lo_f))
    if not (min(ends) >= lo_f - slack and max(ends) <= hi_f + slack):  # also False for NaN
        lo, hi = master_range
        raise ModelError.mimic(
            joint,
            f"following {master!r} as {scale:g} q + {offset:g} over its range [{lo:g}, {hi:g}] it reaches "
            f"[{min(ends):.4g}, {max(ends):.4g}], outside its own limits [{lo_f:g}, {hi_f:g}]; fix the multiplier "
            f"and offset (mimic={{{joint!r}: (master, multiplier, offset)}}), or narrow {master!r}'s range",
            fix=("mimic", "ranges"),
        )
