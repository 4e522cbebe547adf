"""MJCF (MuJoCo) hands as Pinocchio models with one joint per hinge.

``pin.buildModelFromMJCF`` turns a body with several joints into one ``JointModelComposite``;
:func:`split_composite_joints` replaces it by its one-DoF sub-joints (same ``q`` layout, same kinematics).
Pinocchio 4.1's parser does not follow ``<include>``, reads only the first top-level body and drops the pose
and sites of a top-level body without joints: :func:`load_mjcf` hands it a prepared copy (:func:`_prepared`).
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from ..exceptions import ModelError, one_line

if TYPE_CHECKING:
    from ..typed import GeometryModel, PinModel

#: Prefix Pinocchio gives a body's composite joint.
COMPOSITE_PREFIX = "Composite_"


def _read_tree(path: Path, seen: tuple[Path, ...] = ()) -> ET.Element:
    """The MJCF root element with every ``<include file=...>`` replaced by the included file's children."""
    try:
        root = ET.parse(path).getroot()
    except OSError as exc:
        raise ModelError(f"cannot read MJCF file {str(path)!r}: {exc.strerror or exc}") from None
    except ET.ParseError as exc:
        raise ModelError(f"MJCF file {str(path)!r} is not well-formed XML: {exc}") from None
    base = (seen[0] if seen else path).parent  # MuJoCo resolves includes from the main file's folder
    for parent in list(root.iter()):
        for k, child in enumerate(list(parent)):
            if child.tag != "include" or child.get("file") is None:
                continue
            target = Path(child.get("file", ""))
            target = target if target.is_absolute() else base / target
            if target in seen or target == path:
                raise ModelError(f"MJCF file {str(path)!r} includes itself through {str(target)!r}")
            included = _read_tree(target, (*(seen or (path,)), target))
            parent.remove(child)
            for offset, element in enumerate(list(included)):
                parent.insert(k + offset, element)
    return root


def _joint_names(root: ET.Element) -> dict[str, list[str]]:
    """``{body: [its joint names]}`` of every body with several joints (unnamed: Pinocchio's ``<body>Joint_<k>``)."""
    out: dict[str, list[str]] = {}
    for body in root.iter("body"):
        name = body.get("name")
        joints = [j for j in body if j.tag in ("joint", "freejoint")]
        if name is None or len(joints) < 2:
            continue
        out[name] = [j.get("name") or f"{name}Joint_{k}" for k, j in enumerate(joints)]
    return out


#: Order of the top-level MJCF sections in the file handed to Pinocchio.
_SECTION_ORDER = {"compiler": 0, "option": 1, "size": 1, "visual": 1, "statistic": 1, "default": 2, "asset": 3}

#: Name of the fixed body that :func:`load_mjcf` wraps the hand's top-level body in.
WRAPPER_BODY = "mjcf_world"


def _prepared(root: ET.Element, path: Path, folder: Path, body: str | None) -> Path:
    """Write ``root`` (includes expanded) as one file in ``folder``, worked around Pinocchio 4.1's MJCF parser.

    Asset folders are made absolute (they still point to the original folder); compiler settings, defaults and
    assets are moved before ``<worldbody>`` (Pinocchio reads in one pass); only ``body`` (or the only top-level
    body with joints) is kept, wrapped in a fixed body :data:`WRAPPER_BODY` whose pose and sites are kept.
    """
    base = path.absolute().parent
    children = sorted(enumerate(root), key=lambda item: (_SECTION_ORDER.get(item[1].tag, len(_SECTION_ORDER)), item[0]))
    for element in list(root):
        root.remove(element)
    root.extend(element for _, element in children)
    compilers = list(root.iter("compiler"))
    if not compilers:
        compilers = [ET.Element("compiler")]
        root.insert(0, compilers[0])
    for compiler in compilers:
        for attribute in ("meshdir", "texturedir", "assetdir"):
            value = compiler.get(attribute)
            if value is not None and not Path(value).is_absolute():
                compiler.set(attribute, str(base / value))
        if compiler.get("meshdir") is None and compiler.get("assetdir") is None:
            compiler.set("meshdir", str(base))
    worlds = list(root.iter("worldbody"))
    tops = [(w, b) for w in worlds for b in w if b.tag == "body"]
    names = [b.get("name") or "(unnamed)" for _, b in tops]
    if body is not None:
        chosen = [(w, b) for w, b in tops if b.get("name") == body]
        if not chosen:
            raise ModelError(
                f"MJCF file {str(path)!r} has no top-level body {body!r}; its top-level bodies are {names}"
            )
    elif len(tops) > 1:
        chosen = [(w, b) for w, b in tops if any(e.tag in ("joint", "freejoint") for e in b.iter())]
        if len(chosen) != 1:
            raise ModelError(
                f"MJCF file {str(path)!r} has {len(tops)} top-level bodies {names}, {len(chosen)} of them with "
                "joints; Pinocchio reads only one: choose it with body=NAME"
            )
    else:
        chosen = tops
    for world, element in tops:
        index = list(world).index(element)
        world.remove(element)
        if (world, element) in chosen:
            world.insert(index, ET.Element("body", {"name": WRAPPER_BODY}))
            world[index].append(element)
    out = folder / path.name
    ET.ElementTree(root).write(out, encoding="unicode")
    return out


#: The joint limits ``Model.addJoint`` takes, in its order; those in :data:`_Q_LIMITS` are per ``q``, others per ``v``.
_LIMITS = (
    "lowerEffortLimit upperEffortLimit lowerVelocityLimit upperVelocityLimit lowerPositionLimit upperPositionLimit "
    "positionLimitMargin lowerDryFrictionLimit upperDryFrictionLimit damping"
).split()
_Q_LIMITS = ("lowerPositionLimit", "upperPositionLimit", "positionLimitMargin")


def _split(model: PinModel, names: Mapping[str, Sequence[str]]) -> tuple[PinModel, dict[int, int]]:
    """The split model, and ``{old frame id: new frame id}``."""
    import pinocchio as pin

    new = pin.Model()
    new.name = model.name
    new.gravity = model.gravity
    joint_map = {0: 0}
    sub_ids: dict[int, list[int]] = {}
    body_of: dict[int, str] = {}
    for f in model.frames:  # the first body frame of a joint is the body that holds it
        if f.type == pin.FrameType.BODY:
            body_of.setdefault(int(f.parentJoint), f.name)
    by_first = {v[0]: list(v) for v in names.values() if len(v)}
    for j in range(1, model.njoints):
        jm = model.joints[j]
        parent = joint_map[int(model.parents[j])]
        if jm.shortname() == "JointModelComposite":
            comp = jm.extract()
            subs = list(comp.joints)
            placements = [model.jointPlacements[j] * comp.jointPlacements[0], *list(comp.jointPlacements)[1:]]
            first = model.names[j][len(COMPOSITE_PREFIX) :] if model.names[j].startswith(COMPOSITE_PREFIX) else ""
            given = names.get(model.names[j]) or by_first.get(first) or names.get(body_of.get(j, ""))
            if given is not None and len(given) == len(subs):
                sub_names = list(given)
            else:
                sub_names = [first or f"{model.names[j]}_0", *(f"{model.names[j]}_{k}" for k in range(1, len(subs)))]
        else:
            subs, placements, sub_names = [jm], [model.jointPlacements[j]], [model.names[j]]
        iq, iv = jm.idx_q, jm.idx_v
        ids = []
        for sub, placement, name in zip(subs, placements, sub_names):
            sq, sv = slice(iq, iq + sub.nq), slice(iv, iv + sub.nv)
            limits = [getattr(model, a)[sq if a in _Q_LIMITS else sv] for a in _LIMITS]
            ids.append(new.addJoint(parent, sub, placement, name, *limits))
            parent = ids[-1]
            iq, iv = iq + sub.nq, iv + sub.nv
        joint_map[j] = ids[-1]
        sub_ids[j] = ids
        new.inertias[ids[-1]] = model.inertias[j]
    for attribute in ("armature", "rotorInertia", "rotorGearRatio"):
        getattr(new, attribute)[:] = getattr(model, attribute)
    for entry in model.referenceConfigurations:  # e.g. MJCF keyframes; the q layout is unchanged
        new.referenceConfigurations[entry.key()] = entry.data()
    frame_map = {0: 0}
    for k in range(1, model.nframes):
        f = model.frames[k]
        parent_frame = frame_map[int(f.parentFrame)]
        if f.type == pin.FrameType.JOINT:
            for nid in sub_ids[int(f.parentJoint)]:
                parent_frame = new.addJointFrame(nid, parent_frame)
            frame_map[k] = parent_frame
        else:
            frame = pin.Frame(f.name, joint_map[int(f.parentJoint)], parent_frame, f.placement, f.type, f.inertia)
            frame_map[k] = new.addFrame(frame, False)
    return new, frame_map


def split_composite_joints(model: PinModel, names: Mapping[str, Sequence[str]] | None = None) -> PinModel:
    """A copy of ``model`` with every ``JointModelComposite`` replaced by its sub-joints in sequence.

    Same ``q`` and ``v`` layout, limits per sub-joint, each composite's inertia and body/site frames on its last
    sub-joint. ``names``: sub-joint names keyed by the composite's name or its body's (a list whose first name is
    the one after ``Composite_`` also matches); otherwise the first takes the name after ``Composite_`` and the
    others ``<composite name>_<k>``.
    """
    return _split(model, names or {})[0]


def _build(path: Path, body: str | None) -> tuple[PinModel, dict[str, list[str]], dict[str, GeometryModel]]:
    import tempfile

    import pinocchio as pin

    root = _read_tree(path)  # also rejects files that are not XML (Pinocchio reads some of them)
    names = _joint_names(root)
    with tempfile.TemporaryDirectory(prefix="hand_design_mjcf_") as folder:
        source = _prepared(root, path, Path(folder), body)
        try:
            original = pin.buildModelFromMJCF(str(source))
            geometry = {
                kind: pin.buildGeomFromMJCF(original, str(source), gtype)
                for kind, gtype in (("visual", pin.GeometryType.VISUAL), ("collision", pin.GeometryType.COLLISION))
            }
        except Exception as exc:
            raise ModelError(
                f"Pinocchio cannot build MJCF file {str(path)!r}: {one_line(exc) or type(exc).__name__}"
            ) from None
    return original, names, geometry


def load_mjcf(path: str | os.PathLike[str], body: str | None = None) -> PinModel:
    """The Pinocchio model of an MJCF file (``<include>`` followed), one joint per MJCF joint.

    ``body``: the top-level body of ``<worldbody>`` to load; None: the only one (with joints).

    Raises:
        ModelError: The file cannot be read, is not XML, has several top-level bodies with joints and no
            ``body``, or Pinocchio refuses it (one line).

    """
    original, names, _ = _build(Path(path), body)
    return split_composite_joints(original, names)


def build_mjcf_geometry(
    path: str | os.PathLike[str], kind: str = "visual", body: str | None = None
) -> tuple[PinModel, GeometryModel]:
    """The split model of an MJCF file and its ``pin.GeometryModel`` (``kind``: ``visual`` or ``collision``).

    Pinocchio builds (and classifies) the geometry; each object moves to the split model. ``body`` as for
    :func:`load_mjcf`, whose errors it raises, and ModelError when Pinocchio cannot build the geometry.
    """
    if kind not in ("visual", "collision"):
        raise ModelError(f"geometry kind {kind!r} is not 'visual' or 'collision'")
    original, names, geometries = _build(Path(path), body)
    model, frame_map = _split(original, names)
    geometry = geometries[kind]
    for obj in geometry.geometryObjects:
        frame = frame_map[int(obj.parentFrame)]
        obj.parentFrame = frame
        obj.parentJoint = model.frames[frame].parentJoint
    return model, geometry
