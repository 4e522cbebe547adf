"""Hand parameters -> URDF text through the Xacro template, and URDF validation."""

from __future__ import annotations

import contextlib
import logging
import os
import re
import sys
import xml.etree.ElementTree as ET
from collections.abc import Callable, Sequence
from functools import lru_cache
from pathlib import Path

from ._io import atomic_write_text, read_bounded
from .exceptions import ModelError, one_line
from .hand_parameters import HandParameters
from .sources.models import MAX_MODEL_BYTES
from .sources.xacro import run_xacro

_TEMPLATE_NAME = "hand.urdf.xacro"


def template_dir() -> Path:
    """Directory of the Xacro templates (inside the wheel, or the source checkout)."""
    here = Path(__file__).resolve().parent
    for candidate in (here / "urdf_templates", here.parent / "urdf_templates"):
        if (candidate / _TEMPLATE_NAME).is_file():
            return candidate
    raise ModelError(f"cannot find {_TEMPLATE_NAME} next to the package ({here}); reinstall hand_design")


def template_path() -> Path:
    """Path of the hand template ``hand.urdf.xacro``."""
    return template_dir() / _TEMPLATE_NAME


@lru_cache(maxsize=1)
def template_digest() -> str:
    """sha256 of every template file, for cache keys."""
    import hashlib

    h = hashlib.sha256()
    for path in sorted(template_dir().glob("*.xacro")):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def generate_urdf(
    params: HandParameters | None = None,
    *,
    thumb: bool = True,
    fingers: bool | Sequence[str] = True,
    visuals: bool = True,
) -> str:
    """Expand the hand template for ``params`` (reference design when None); ModelError when xacro fails.

    ``thumb``, ``fingers`` (True, False, or finger names): the chains included; without ``visuals`` xacro takes a
    third less time.
    """
    params = HandParameters() if params is None else params
    mappings = params.xacro_arguments(thumb=thumb, fingers=fingers, visuals=visuals)
    return run_xacro(template_path(), mappings)


@lru_cache(maxsize=1)
def _xacro_version() -> str:
    from importlib.metadata import version

    return version("xacro")


def urdf_arguments_digest(
    params: HandParameters, *, thumb: bool = True, fingers: bool | Sequence[str] = True, visuals: bool = True
) -> str:
    """sha256 of everything the generated URDF depends on: templates, xacro arguments, xacro version."""
    import hashlib
    import json

    payload = {
        "templates": template_digest(),
        "arguments": params.xacro_arguments(thumb=thumb, fingers=fingers, visuals=visuals),
        "xacro": _xacro_version(),
    }
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()


#: The last line of a cached URDF: the sha256 of its arguments digest and text.
_CHECKSUM = re.compile(r"<!-- sha256:([0-9a-f]{64}) -->\n\Z")

log = logging.getLogger("hand_design.cache")


def _entry_checksum(text: str, digest: str) -> str:
    import hashlib

    return hashlib.sha256(f"{digest}\n{text}".encode()).hexdigest()


def store_cached_urdf(
    params: HandParameters,
    directory: str | os.PathLike[str],
    text: str,
    *,
    thumb: bool = True,
    fingers: bool | Sequence[str] = True,
    visuals: bool = True,
) -> None:
    """Cache ``text``, the URDF :func:`generate_urdf` gives for these arguments (from a worker), unless cached."""
    digest = urdf_arguments_digest(params, thumb=thumb, fingers=fingers, visuals=visuals)
    path = Path(directory) / f"{digest}.urdf"
    if not path.exists():
        _write_entry(path, text, digest)


def _write_entry(path: Path, text: str, digest: str) -> None:
    """Write ``text`` to ``path``, then a comment line with the sha256 of its name ``digest`` and the text."""
    path.parent.mkdir(parents=True, exist_ok=True)
    entry = f"{text}<!-- sha256:{_entry_checksum(text, digest)} -->\n"
    atomic_write_text(path, entry, durable=False)  # checksummed: no fsync needed


def _load_cached(path: Path, digest: str) -> str | None:
    """The URDF text of the entry at ``path``, or None when it is missing or does not verify (then removed)."""
    try:
        entry = read_bounded(path, MAX_MODEL_BYTES).decode("utf-8")  # no FIFO or device, bounded
        match = _CHECKSUM.search(entry)
        if match is None:
            raise ModelError("no checksum line (truncated, or written by an older version)", source=digest)
        if match.group(1) != _entry_checksum(entry[: match.start()], digest):
            raise ModelError("checksum mismatch (edited or corrupted)", source=digest)
        return entry[: match.start()]
    except FileNotFoundError:
        return None
    except (OSError, ValueError, ModelError) as exc:  # ValueError: not UTF-8, or too large
        log.warning("URDF cache entry %s is corrupt (%s); regenerating", path, exc)
        if isinstance(exc, ModelError):
            with contextlib.suppress(OSError):
                path.unlink()
        return None


def find_cached_urdf(
    params: HandParameters,
    directory: str | os.PathLike[str] | None,
    *,
    thumb: bool = True,
    fingers: bool | Sequence[str] = True,
    visuals: bool = True,
) -> str | None:
    """The URDF cached under ``directory`` for these arguments, or None when not cached or not valid (then removed)."""
    if directory is None:
        return None
    digest = urdf_arguments_digest(params, thumb=thumb, fingers=fingers, visuals=visuals)
    return _load_cached(Path(directory) / f"{digest}.urdf", digest)


def cached_urdf(
    params: HandParameters,
    directory: str | os.PathLike[str] | None,
    *,
    thumb: bool = True,
    fingers: bool | Sequence[str] = True,
    visuals: bool = True,
) -> str:
    """:func:`generate_urdf`, cached under ``directory`` by :func:`urdf_arguments_digest`.

    An entry that does not verify is logged as corrupt (``hand_design.cache`` logger), removed and regenerated.
    """
    text = find_cached_urdf(params, directory, thumb=thumb, fingers=fingers, visuals=visuals)
    if text is None:
        text = generate_urdf(params, thumb=thumb, fingers=fingers, visuals=visuals)
        if directory is not None:
            digest = urdf_arguments_digest(params, thumb=thumb, fingers=fingers, visuals=visuals)
            _write_entry(Path(directory) / f"{digest}.urdf", text, digest)
    return text


#: URDF joint types.
JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")
#: Numeric attributes under a ``<joint>``, ``<link>`` or ``<material>``: (path, attributes, how many numbers (0: 1
#: or 3), required).
_NUMBERS = {
    "joint": (
        (".//origin", "xyz rpy", 3, False), ("axis", "xyz", 3, False),
        ("limit", "lower upper effort velocity", 1, False), ("mimic", "multiplier offset", 1, False),
        ("calibration", "rising falling", 1, False),
        ("safety_controller", "soft_lower_limit soft_upper_limit k_position k_velocity", 1, False),
    ),
    "link": (
        (".//origin", "xyz rpy", 3, False), ("inertial/mass", "value", 1, False),
        ("inertial/inertia", "ixx ixy ixz iyy iyz izz", 1, False), ("*/geometry/box", "size", 3, True),
        ("*/geometry/cylinder", "radius length", 1, True), ("*/geometry/sphere", "radius", 1, True),
        ("*/geometry/mesh", "scale", 0, False), (".//color", "rgba", 4, False),
    ),
    "material": (("color", "rgba", 4, False),),
}  # fmt: skip


def _numbers(text: str, count: int) -> bool:
    parts = text.replace(",", " ").split()
    try:
        [float(x) for x in parts]
    except ValueError:
        return False
    return len(parts) in ((1, 3) if count == 0 else (count,))


def _joint_problems(joint: ET.Element, name: str | None) -> list[str]:
    kind = joint.get("type")
    problems = [] if kind in JOINT_TYPES else [f"joint {name!r} has type {kind!r}, not one of {list(JOINT_TYPES)}"]
    for end in ("parent", "child"):
        if not any(e.get("link") for e in joint.findall(end)):
            problems.append(f"The <{end}> of joint {name!r} is missing.")
    limit, bounded = joint.find("limit"), kind in ("revolute", "prismatic")
    if limit is None:
        return problems + ([f"The <limit> of the {kind} joint {name!r} is missing."] if bounded else [])
    needed = ("lower", "upper", "effort", "velocity") if bounded else ("effort", "velocity")
    missing = [a for a in needed if limit.get(a) is None]
    return problems + [f"Tag <limit> of joint {name!r} is missing attribute {a!r}." for a in missing]


def urdf_problems(robot: ET.Element) -> list[str]:
    """What makes a URDF ``<robot>`` invalid, by yourdfpy's checks but without yourdfpy (whose meshes need trimesh).

    Names of the robot, links and joints; joint types, parents, children and limits; geometry shapes; numbers.
    """
    problems = [] if robot.get("name") else ["The <robot> tag misses a 'name' attribute."]
    for top in robot:
        name = top.get("name")
        if top.tag in ("link", "joint") and not name:
            problems.append(f"The <{top.tag}> tag misses a 'name' attribute.")
        if top.tag == "joint":
            problems += _joint_problems(top, name)
        for part in top.findall("visual") + top.findall("collision") if top.tag == "link" else []:
            geometry = part.find("geometry")
            shape = [] if geometry is None else [e.tag for e in geometry][:1]
            if shape not in (["box"], ["cylinder"], ["sphere"], ["mesh"]):
                problems.append(
                    f"a <{part.tag}> of link {name!r} needs a <geometry> of <box>, <cylinder>, <sphere> or <mesh>"
                    + (f", not <{shape[0]}>" if shape else "")
                )
        for path, attributes, count, required in _NUMBERS.get(top.tag, ()):
            for e in top.iterfind(path):
                for a in attributes.split():
                    text = e.get(a)
                    if (text is None and required) or not (text is None or _numbers(text, count)):
                        what = {0: "1 or 3 numbers", 1: "a number"}.get(count, f"{count} numbers")
                        problems.append(f"{top.tag} {name!r}: <{e.tag} {a}={text!r}> must be {what}")
    return problems


def validate_urdf(text: str) -> None:
    """Raise ModelError unless the URDF ``text`` passes :func:`urdf_problems` and Pinocchio builds it.

    Pinocchio's refusals come with urdfdom's stderr, in one line.
    """
    import pinocchio as pin

    try:
        robot = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ModelError(f"the URDF is not well-formed XML: {exc}") from None
    problems = urdf_problems(robot) if robot.tag == "robot" else [f"its root element is <{robot.tag}>, not <robot>"]
    if problems:
        raise ModelError(f"the URDF is invalid: {'; '.join(problems)}")
    error, console = capture_stderr(lambda: pin.buildModelFromXML(text))
    if error is not None:
        details = [
            ln.strip()[len("Error:") :].strip() for ln in console.splitlines() if ln.strip().startswith("Error:")
        ]
        why = f" (urdfdom: {'; '.join(dict.fromkeys(details))})" if details else ""
        raise ModelError(f"Pinocchio cannot build the URDF: {one_line(error)}{why}") from error


def capture_stderr(call: Callable[[], object]) -> tuple[Exception | None, str]:
    """Run ``call()`` with fd 2 captured (urdfdom prints there): ``(the exception it raised or None, the text)``."""
    import tempfile

    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError):  # no usable fd 2: run uncaptured
        saved = -1
    error: Exception | None = None
    with tempfile.TemporaryFile() as tmp:
        if saved >= 0:
            os.dup2(tmp.fileno(), 2)
        try:
            call()
        except Exception as exc:
            error = exc
        finally:
            if saved >= 0:
                os.dup2(saved, 2)
                os.close(saved)
        tmp.seek(0)
        text = tmp.read().decode("utf-8", errors="replace")
    return error, text
