"""MJCF read by MuJoCo itself (``mujoco.MjSpec``), turned into a Pinocchio model with one joint per MJCF joint.

A hinge at anchor ``p`` about axis ``a`` moves its body by ``T(p) R(a, q - q0) T(-p)``; a body's joints act in the
order of the file. Missing mesh files are left out (kinematics do not need them), with one warning.
"""

from __future__ import annotations

import logging
import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..exceptions import ModelError, one_line
from .couplings import TENDON_BAND_TOLERANCE, _name, joint_name, mujoco_couplings, tendon_bands
from .mimic import Mimic, resolve_mimic
from .models import installed_path, read_model, usable_asset
from .urdf import Coupling, LoadedModel

if TYPE_CHECKING:
    from ..typed import PinModel

logger = logging.getLogger(__name__)

#: MuJoCo's joint types (``mjtJoint``).
FREE, BALL, SLIDE, HINGE = 0, 1, 2, 3


def _missing_file(spec: Any, asset: Any, folder: str) -> bool:
    file = getattr(asset, "file", "")
    if not file:
        return False
    path = Path(file)
    if not path.is_absolute():
        path = Path(spec.modelfiledir or ".") / (folder or "") / path
    return not usable_asset(path)


def _drop_missing_assets(spec: Any, path: Path) -> set[str]:
    """Remove meshes (and geoms), textures and height fields of missing or special files; the bodies that lost geoms."""
    missing = [m for m in spec.meshes if _missing_file(spec, m, spec.meshdir)]
    names, bodies = {m.name for m in missing}, set()
    for geom in list(spec.geoms):
        if geom.meshname in names:
            bodies.add(geom.parent.name)
            spec.delete(geom)
    textures = [t for t in spec.textures if _missing_file(spec, t, spec.texturedir)]
    for material in spec.materials:
        if any(name in {t.name for t in textures} for name in material.textures):
            material.textures = [""] * len(material.textures)
    hfields = [h for h in spec.hfields if _missing_file(spec, h, spec.meshdir)]
    gone = [*missing, *textures, *hfields]
    for asset in gone:
        spec.delete(asset)
    if gone:
        logger.warning(
            "%s: %d asset file(s) not found, left out (kinematics do not need them), e.g. %s",
            path.name,
            len(gone),
            gone[0].file,
        )
    return bodies


def _without_assets(spec: Any) -> None:
    """Kinematics need no asset file: meshes, height fields, textures, skins removed, geoms on them small spheres."""
    import mujoco

    shaped = (mujoco.mjtGeom.mjGEOM_MESH, mujoco.mjtGeom.mjGEOM_HFIELD)
    for geom in spec.geoms:
        if geom.meshname or geom.hfieldname or geom.type in shaped:
            geom.type, geom.meshname, geom.hfieldname, geom.size = mujoco.mjtGeom.mjGEOM_SPHERE, "", "", [1e-3, 0, 0]
    for material in spec.materials:
        material.textures = [""] * len(material.textures)
    for asset in [*spec.meshes, *spec.hfields, *spec.textures, *spec.skins]:
        spec.delete(asset)


#: Most include elements followed, deepest body nesting (across includes), most bodies (``<replicate>`` counted).
MAX_INCLUDES, MAX_BODY_DEPTH, MAX_BODIES = 1000, 200, 10_000


def _scan(path: Path) -> tuple[bytes, str, list[tuple[str, Path, int, int]], int, int]:
    """Bytes, root tag, includes and ``<model file>`` s (written, resolved, depth, multiplicity), depth, bodies."""
    import xml.etree.ElementTree as ET

    data = read_model(path)
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        raise ModelError(f"MJCF file {str(path)!r} is not well-formed XML: {exc}") from None
    includes, deepest, bodies = [], 0, 0
    todo = [(root, 0, 1)]
    while todo:
        element, depth, times = todo.pop()
        for child in element:
            count = child.get("count", "1") if child.tag == "replicate" else "1"
            d, n = depth + (child.tag == "body"), times * (int(count) if count.isdigit() else 1)
            deepest, bodies = max(deepest, d), bodies + n * (child.tag == "body")
            if child.tag == "include" or (child.tag == "model" and element.tag == "asset"):
                text = child.get("file", "")
                target = installed_path(text) or Path(text)
                includes.append((text, target if target.is_absolute() else path.parent / target, d, n))
            todo.append((child, d, n))
    return data, str(root.tag), includes[::-1], deepest, bodies


def _mentions(scene: Path, name: str) -> bool:
    try:
        return name in read_model(scene).decode("utf-8", errors="replace")
    except ModelError:
        return False


def _check_includes(path: Path) -> tuple[bytes, dict[str, bytes]]:
    """The bytes of ``path`` and of every file it includes (by the name written), each checked and read once.

    MuJoCo is given these bytes (it opens no XML file itself): what was checked is what it reads.
    """
    if not path.is_file():
        raise ModelError(f"cannot read MJCF file {str(path)!r}: it is missing or no regular file")
    data, tag, includes, depth, bodies = _scan(path)
    if tag == "mujocoinclude":
        folder = path.parent
        scenes = sorted(
            str(p.relative_to(folder.parent))
            for p in [*folder.glob("*.xml"), *folder.parent.glob("*.xml")]
            if p != path and p.is_file() and _mentions(p, path.name)
        )
        hint = f"load a scene that includes it: {scenes}" if scenes else "write a scene that includes it"
        raise ModelError(f"MJCF file {str(path)!r} is an include fragment (<mujocoinclude>), not a model; {hint}")
    if tag != "mujoco":
        raise ModelError(f"{str(path)!r} is no MJCF model: its root element is <{tag}>, not <mujoco>")
    trees, read = [path.parent.resolve()], dict[str, tuple[Path, bytes]]()
    todo: list[tuple[tuple[Path, ...], str, Path, int, int]] = [((path.resolve(),), *i) for i in includes]
    count = 0
    while _limits(path, count, depth, bodies) and todo:
        chain, text, target, at, times = todo.pop()
        parent = chain[-1]
        count += 1
        if not target.is_file():
            raise ModelError(f"MJCF file {str(parent)!r} includes {text!r}, which is missing or no regular file")
        if target.resolve() in chain:
            raise ModelError(f"MJCF file {str(parent)!r} includes {text!r}, which includes it: an include loop")
        if installed_path(text) is not None:
            trees.append(target.resolve().parent)
        elif not any(target.resolve().is_relative_to(tree) for tree in trees):
            raise ModelError(f"MJCF file {str(parent)!r} includes {text!r}, outside the model's folder tree")
        inner_data, _, inner, deepest, n = _scan(target)
        if read.setdefault(text, (target.resolve(), inner_data))[0] != target.resolve():
            raise ModelError(f"MJCF file {str(path)!r} includes {text!r} from two folders: two different files")
        depth, bodies = max(depth, at + deepest), bodies + times * n
        todo += [((*chain, target.resolve()), t, p, at + d, times * k) for t, p, d, k in inner]
    return data, {text: inner for text, (_, inner) in read.items()}


def _limits(path: Path, includes: int, depth: int, bodies: int) -> bool:
    counts = (("include elements", includes, MAX_INCLUDES), ("levels of body nesting", depth, MAX_BODY_DEPTH))
    for what, value, limit in (*counts, ("bodies", bodies, MAX_BODIES)):
        if value > limit:
            raise ModelError(f"MJCF file {str(path)!r} has more than {limit} {what} ({value} with its includes so far)")
    return True


def compile_mjcf(path: str | Path, bare_bodies: set[str] | None = None, *, meshes: bool = False) -> Any:
    """The ``mujoco.MjModel`` of an MJCF file, compiled by MuJoCo.

    ``meshes``: read the mesh, texture and height-field files (for drawing; missing ones are left out, and
    ``bare_bodies`` filled with the names of the bodies whose mesh geoms were); else none is read (kinematics).
    Includes may name files of installed wheels (``myosuite:envs/...``, see :func:`.models.installed_path`).

    Raises:
        ModelError: A bad include, or MuJoCo cannot parse or compile the file (its message, on one line).

    """
    try:
        import mujoco
    except ImportError:
        raise ModelError(f"reading MJCF file {str(path)!r} needs MuJoCo: pip install 'hand_design[mjcf]'") from None
    path = Path(path)
    data, include = _check_includes(path)
    previous = mujoco.get_mju_user_warning()  # MuJoCo's own prints to stderr and appends to ./MUJOCO_LOG.TXT
    mujoco.set_mju_user_warning(lambda text: logger.warning("%s: MuJoCo: %s", path.name, text))
    try:
        spec = mujoco.MjSpec.from_string(data.decode("utf-8", errors="replace"), include=include)
        spec.modelfiledir = str(path.parent.absolute()) + os.sep  # asset files relative to the model's folder
        if meshes:
            (bare_bodies if bare_bodies is not None else set()).update(_drop_missing_assets(spec, path))
        else:
            _without_assets(spec)
        # massless bodies (no geom, or only missing meshes) compile too: kinematics do not depend on inertia
        spec.compiler.boundmass = max(spec.compiler.boundmass, 1e-9)
        spec.compiler.boundinertia = max(spec.compiler.boundinertia, 1e-15)
        return spec.compile()
    except ValueError as exc:
        raise ModelError(f"MuJoCo cannot read MJCF file {str(path)!r}: {one_line(exc)}") from None
    finally:
        mujoco.set_mju_user_warning(previous)


def choose_body(m: Any, path: Path, body: str | None) -> int:
    """The top-level body to build: ``body``, else the only one with joints that is no free-floating object.

    An object: a body whose joints are all free or unlimited (a hand's joints have limits). ModelError: ``body``
    names no top-level body, or the choice is ambiguous.
    """
    import mujoco

    tops = [b for b in range(1, m.nbody) if int(m.body_parentid[b]) == 0]
    names = [_name(m, mujoco.mjtObj.mjOBJ_BODY, b, "body") for b in tops]
    if body is not None:
        if body not in names:
            raise ModelError(
                f"MJCF file {str(path)!r} has no top-level body {body!r}; its top-level bodies are {names}"
            )
        return tops[names.index(body)]
    joints = {b: [j for j in range(m.njnt) if int(m.body_rootid[int(m.jnt_bodyid[j])]) == b] for b in tops}
    jointed = [b for b in tops if joints[b]]
    objects = [b for b in jointed if all(int(m.jnt_type[j]) == FREE or not m.jnt_limited[j] for j in joints[b])]
    hands = [b for b in jointed if b not in objects]
    if len(hands) == 1:
        for b in objects:
            logger.info("%s: skipped free-floating body %r (an object)", path.name, names[tops.index(b)])
        return hands[0]
    if len(tops) == 1:
        return tops[0]
    raise ModelError(
        f"MJCF file {str(path)!r} has {len(tops)} top-level bodies {names}, {len(hands)} of them jointed and not "
        "free-floating; choose the hand with --body NAME (body=NAME)"
    )


def _se3(pos: np.ndarray, quat: np.ndarray) -> Any:
    import pinocchio as pin

    w, x, y, z = (float(v) for v in quat)
    return pin.SE3(pin.Quaternion(w, x, y, z).normalized().matrix(), np.asarray(pos, dtype=float))


def _checked_axis(m: Any, j: int, name: str) -> np.ndarray:
    """Joint ``j``'s axis; ModelError unless it is a direction and its range and reference are finite."""
    values = {"range": m.jnt_range[j], "reference": m.qpos0[m.jnt_qposadr[j]], "axis": m.jnt_axis[j]}
    for key, value in values.items():
        v = np.atleast_1d(np.asarray(value, dtype=float))
        if not np.isfinite(v).all() or (key == "axis" and not abs(float(np.linalg.norm(v)) - 1.0) < 1e-9):
            unit = " (radians)" if key != "axis" and int(m.jnt_type[j]) == HINGE else ""
            raise ModelError(f"MJCF joint {name!r} has {key} {' '.join(f'{x:g}' for x in v)}{unit}: give finite "
                             "numbers and a non-zero axis (and no range to an unlimited joint)")  # fmt: skip
    return np.asarray(m.jnt_axis[j], dtype=float)


def pin_model(m: Any, root: int, path: Path) -> PinModel:
    """The Pinocchio model of body ``root``'s subtree of MjModel ``m`` (joint values equal MuJoCo's ``qpos``).

    Hinges become revolute joints (unlimited ones continuous), slides prismatic joints, a free joint a fixed one
    (at the body's pose in the file, announced), a ball joint a ModelError; bodies become body frames, sites
    operational frames.
    """
    import mujoco
    import pinocchio as pin

    model = pin.Model()
    model.name = Path(path).stem
    at: dict[int, tuple[int, Any, int]] = {0: (0, pin.SE3.Identity(), 0)}  # body -> (joint, placement, frame)
    for b in range(1, m.nbody):
        parent = int(m.body_parentid[b])
        if parent not in at or (parent == 0 and b != root):
            continue
        joint, placement, frame = at[parent]
        placement = placement * _se3(m.body_pos[b], m.body_quat[b])
        for j in range(int(m.body_jntadr[b]), int(m.body_jntadr[b] + m.body_jntnum[b])):
            kind, name = int(m.jnt_type[j]), joint_name(m, j)
            if kind == FREE:
                logger.info("%s: free joint %r held at the body's pose in the file", path.name, name)
                continue
            if kind == BALL:
                raise ModelError(f"MJCF joint {name!r} is a ball joint; hand_design samples hinges and slides only")
            axis = _checked_axis(m, j, name)
            z_to_axis = np.asarray(pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), axis).matrix())
            anchor = pin.SE3(z_to_axis, np.asarray(m.jnt_pos[j], dtype=float))
            ref = float(m.qpos0[m.jnt_qposadr[j]])
            limited = bool(m.jnt_limited[j])
            lo, hi = (float(v) for v in m.jnt_range[j]) if limited else (-math.inf, math.inf)
            if kind == HINGE:
                jm = pin.JointModelRZ() if limited else pin.JointModelRUBZ()
                after = pin.SE3(pin.utils.rotate("z", -ref), np.zeros(3))
            else:
                jm, after = pin.JointModelPZ(), pin.SE3(np.eye(3), np.array([0.0, 0.0, -ref]))
            big = np.array([1e10])
            bounds = (np.array([lo]), np.array([hi])) if jm.nq == 1 else (np.full(2, -1.01), np.full(2, 1.01))
            joint = model.addJoint(joint, jm, placement * anchor, name, big, big, *bounds)
            frame = model.addJointFrame(joint, frame)
            placement = after * anchor.inverse()
        name = _name(m, mujoco.mjtObj.mjOBJ_BODY, b, "body")
        inertia = pin.Inertia(float(m.body_mass[b]), np.zeros(3), np.diag(np.asarray(m.body_inertia[b], dtype=float)))
        model.appendBodyToJoint(joint, inertia, placement * _se3(m.body_ipos[b], m.body_iquat[b]))
        frame = model.addBodyFrame(name, joint, placement, frame)
        at[b] = (joint, placement, frame)
    for s in range(m.nsite):
        b = int(m.site_bodyid[s])
        if b in at and (b != 0 or root == 0):
            joint, placement, frame = at[b]
            site_at = placement * _se3(m.site_pos[s], m.site_quat[s])
            name = _name(m, mujoco.mjtObj.mjOBJ_SITE, s, "site")
            model.addFrame(pin.Frame(name, joint, frame, site_at, pin.FrameType.OP_FRAME), False)
    placements = [*zip(model.names, model.jointPlacements), *((f.name, f.placement) for f in model.frames)]
    if (bad := next((n for n, at in placements if not np.isfinite(at.homogeneous).all()), None)) is not None:
        raise ModelError(f"MJCF body, joint or site {bad!r} has a position or orientation that is not finite")
    return model


def read_mujoco(
    path: str | Path,
    body: str | None = None,
    mimic: Mapping[str, tuple[str, float, float]] | None = None,
    tolerance: float = TENDON_BAND_TOLERANCE,
    keep_bands: bool = False,
) -> LoadedModel:
    """The hand of an MJCF file as MuJoCo reads it: its Pinocchio model and its couplings (``mimic`` over them).

    ``body``: the top-level body to build (see :func:`choose_body`); ``mimic``: ``{joint: (master, multiplier,
    offset)}`` replacing or adding couplings; ``tolerance``: see :data:`TENDON_BAND_TOLERANCE`; ``keep_bands``:
    narrow tendon bands are kept as bands (configurations outside are dropped), not coupled at their centres.
    ModelError: MuJoCo cannot read the file, a bad ``body``, a coupling that cannot be honoured, or a ``mimic``
    naming no joint.
    """
    path = Path(path)
    m = compile_mjcf(path)
    model = pin_model(m, choose_body(m, path, body), path)
    joints = {model.names[j] for j in range(1, model.njoints)}
    kept = {j for j in range(m.njnt) if joint_name(m, j) in joints}
    found = mujoco_couplings(m, kept, -1.0 if keep_bands else tolerance)
    bands = tendon_bands(m, kept, tolerance) if keep_bands else ()
    mimics = {j: Mimic(j, d, s, o) for j, (d, s, o, _) in found.items()}
    sources = {j: w for j, (_, _, _, w) in found.items()}
    for joint, (master, multiplier, offset) in (mimic or {}).items():
        for name in (joint, master):
            if name not in joints:
                raise ModelError.mimic(joint, f"a mimic override names {name!r}, which is not a joint of the model")
        mimics[joint], sources[joint] = Mimic(joint, master, float(multiplier), float(offset)), "mimic override"
    couplings = {}
    for joint in mimics:
        driver, scale, offset = resolve_mimic(mimics, joint)
        couplings[joint] = Coupling(joint, driver, scale, offset, False, sources[joint])
        logger.info("%s: coupling %s", path.name, couplings[joint].describe())
    origin = f"MJCF file {path.name!r} as MuJoCo reads it"
    return LoadedModel(None, model, couplings, {}, path.resolve(), origin, bands)
