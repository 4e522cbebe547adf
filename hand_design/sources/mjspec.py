"""MJCF read by MuJoCo itself (``mujoco.MjSpec``), turned into a Pinocchio model with one joint per MJCF joint.

MuJoCo resolves includes, defaults, compiler settings and orientations; the compiled ``MjModel`` gives each body's
pose in its parent, each joint's anchor and axis in its body, ``qpos0`` and the limits. A hinge at anchor ``p`` about
axis ``a`` moves its body by ``T(p) R(a, q - q0) T(-p)``; a body's joints act in the order of the file. Mesh files
that cannot be found are left out (kinematics do not need them), with one warning.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..exceptions import ModelError, one_line
from .mimic import Mimic, resolve_mimic
from .urdf import Coupling, LoadedModel

if TYPE_CHECKING:
    from ..typed import PinModel

logger = logging.getLogger(__name__)

#: MuJoCo's joint types (``mjtJoint``) and the one wrap type of a fixed tendon (``mjWRAP_JOINT``).
FREE, BALL, SLIDE, HINGE = 0, 1, 2, 3
WRAP_JOINT = 1


def mujoco_available() -> bool:
    """Whether ``mujoco`` (with ``MjSpec``) can be imported."""
    try:
        import mujoco
    except ImportError:
        return False
    return hasattr(mujoco, "MjSpec")


def _missing_file(spec: Any, asset: Any, folder: str) -> bool:
    file = getattr(asset, "file", "")
    if not file:
        return False
    path = Path(file)
    if not path.is_absolute():
        path = Path(spec.modelfiledir or ".") / (folder or "") / path
    return not path.is_file()


def _drop_missing_assets(spec: Any, path: Path) -> list[str]:
    """Remove meshes (and the geoms on them), textures and height fields whose files are missing; their names."""
    missing = [m for m in spec.meshes if _missing_file(spec, m, spec.meshdir)]
    names = {m.name for m in missing}
    for geom in list(spec.geoms):
        if geom.meshname in names:
            spec.delete(geom)
    textures = [t for t in spec.textures if _missing_file(spec, t, spec.texturedir)]
    for material in spec.materials:
        if any(name in {t.name for t in textures} for name in material.textures):
            material.textures = [""] * len(material.textures)
    hfields = [h for h in spec.hfields if _missing_file(spec, h, spec.meshdir)]
    gone = [*missing, *textures, *hfields]
    for asset in gone:
        spec.delete(asset)
    if gone:  # massless bodies then compile; kinematics do not depend on inertia
        spec.compiler.boundmass = max(spec.compiler.boundmass, 1e-6)
        spec.compiler.boundinertia = max(spec.compiler.boundinertia, 1e-12)
        logger.warning(
            "%s: %d asset file(s) not found, left out (kinematics do not need them), e.g. %s",
            path.name,
            len(gone),
            gone[0].file,
        )
    return [a.name for a in gone]


def compile_mjcf(path: str | Path) -> Any:
    """The ``mujoco.MjModel`` of an MJCF file, compiled by MuJoCo with missing asset files left out.

    Raises:
        ModelError: MuJoCo cannot parse or compile the file (its message, on one line).

    """
    import mujoco

    path = Path(path)
    try:
        spec = mujoco.MjSpec.from_file(str(path))
        _drop_missing_assets(spec, path)
        return spec.compile()
    except ValueError as exc:
        raise ModelError(f"MuJoCo cannot read MJCF file {str(path)!r}: {one_line(exc)}") from None


def top_bodies(m: Any) -> list[int]:
    """Ids of the bodies directly below the world."""
    return [b for b in range(1, m.nbody) if int(m.body_parentid[b]) == 0]


def _name(m: Any, kind: Any, i: int, fallback: str) -> str:
    import mujoco

    return mujoco.mj_id2name(m, kind, i) or f"{fallback}{i}"


def choose_body(m: Any, path: Path, body: str | None) -> int:
    """The top-level body to build: ``body``, else the only one with joints that is no free-floating object.

    Raises:
        ModelError: ``body`` names no top-level body, or the choice is ambiguous.

    """
    import mujoco

    tops = top_bodies(m)
    names = [_name(m, mujoco.mjtObj.mjOBJ_BODY, b, "body") for b in tops]
    if body is not None:
        if body not in names:
            raise ModelError(
                f"MJCF file {str(path)!r} has no top-level body {body!r}; its top-level bodies are {names}"
            )
        return tops[names.index(body)]
    subtree = m.body_rootid
    jointed = [b for b in tops if any(int(subtree[int(m.jnt_bodyid[j])]) == b for j in range(m.njnt))]
    objects = [b for b in jointed if m.body_jntnum[b] and int(m.jnt_type[m.body_jntadr[b]]) == FREE]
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


def _z_to(axis: np.ndarray) -> np.ndarray:
    """A rotation taking the z axis to unit vector ``axis``."""
    import pinocchio as pin

    a = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    return np.asarray(pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), a).matrix())


def pin_model(m: Any, root: int, path: Path) -> PinModel:
    """The Pinocchio model of body ``root``'s subtree of MjModel ``m`` (joint values equal MuJoCo's ``qpos``).

    Hinges become revolute joints (unlimited ones continuous), slides prismatic joints, a free joint a fixed one
    (at the body's pose in the file, announced); bodies become body frames, sites operational frames.

    Raises:
        ModelError: A ball joint.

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
            kind, name = int(m.jnt_type[j]), _name(m, mujoco.mjtObj.mjOBJ_JOINT, j, "joint")
            if kind == FREE:
                logger.info("%s: free joint %r held at the body's pose in the file", path.name, name)
                continue
            if kind == BALL:
                raise ModelError(f"MJCF joint {name!r} is a ball joint; hand_design samples hinges and slides only")
            anchor = pin.SE3(_z_to(m.jnt_axis[j]), np.asarray(m.jnt_pos[j], dtype=float))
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
        inertia = pin.Inertia(
            float(m.body_mass[b]),
            np.zeros(3),
            np.diag(np.asarray(m.body_inertia[b], dtype=float)),
        )
        model.appendBodyToJoint(joint, inertia, placement * _se3(m.body_ipos[b], m.body_iquat[b]))
        frame = model.addBodyFrame(name, joint, placement, frame)
        at[b] = (joint, placement, frame)
    for s in range(m.nsite):
        b = int(m.site_bodyid[s])
        if b in at and (b != 0 or root == 0):
            joint, placement, frame = at[b]
            site = pin.Frame(
                _name(m, mujoco.mjtObj.mjOBJ_SITE, s, "site"),
                joint,
                frame,
                placement * _se3(m.site_pos[s], m.site_quat[s]),
                pin.FrameType.OP_FRAME,
            )
            model.addFrame(site, False)
    return model


#: A fixed tendon whose limits leave a band at most this fraction of its span over its joints' limits couples them.
TENDON_BAND_TOLERANCE = 0.1


def _tendon(m: Any, t: int, name: str) -> dict[int, float]:
    """``{joint id: coefficient}`` of fixed tendon ``t`` (ModelError for a spatial tendon)."""
    out: dict[int, float] = {}
    for w in range(int(m.tendon_adr[t]), int(m.tendon_adr[t] + m.tendon_num[t])):
        if int(m.wrap_type[w]) != WRAP_JOINT:
            raise ModelError(f"MJCF equality constraint names tendon {name!r}, which is spatial, not fixed")
        out[int(m.wrap_objid[w])] = out.get(int(m.wrap_objid[w]), 0.0) + float(m.wrap_prm[w])
    return out


def _polycoef(m: Any, k: int, name: str) -> tuple[float, float]:
    coef = [float(v) for v in m.eq_data[k][:5]]
    if not all(math.isfinite(c) for c in coef):
        raise ModelError(f"MJCF equality {name!r} has a polycoef that is not finite: {coef}")
    if any(c != 0.0 for c in coef[2:]):
        raise ModelError(f"MJCF equality {name!r} is not linear (polycoef {coef}); hand_design couples joints linearly")
    return coef[0], coef[1]


def _equations(m: Any, kept: set[int], tolerance: float) -> list[tuple[dict[int, float], float, str]]:
    """Linear equations ``sum a_j q_j = b`` over joint ids, each with the equality or tendon it comes from."""
    import mujoco

    eqs: list[tuple[dict[int, float], float, str]] = []
    for k in range(m.neq):
        kind, name = int(m.eq_type[k]), _name(m, mujoco.mjtObj.mjOBJ_EQUALITY, k, "equality")
        if kind not in (int(mujoco.mjtEq.mjEQ_JOINT), int(mujoco.mjtEq.mjEQ_TENDON)) or not m.eq_active0[k]:
            continue
        c0, c1 = _polycoef(m, k, name)
        one, two = int(m.eq_obj1id[k]), int(m.eq_obj2id[k])
        if kind == int(mujoco.mjtEq.mjEQ_JOINT):
            first, second = {one: 1.0}, ({two: 1.0} if two >= 0 else {})
            ref1 = float(m.qpos0[m.jnt_qposadr[one]])
            ref2 = float(m.qpos0[m.jnt_qposadr[two]]) if two >= 0 else 0.0
            what = f"equality {name!r}"
        else:
            first = _tendon(m, one, _name(m, mujoco.mjtObj.mjOBJ_TENDON, one, "tendon"))
            second = _tendon(m, two, _name(m, mujoco.mjtObj.mjOBJ_TENDON, two, "tendon")) if two >= 0 else {}
            ref1 = float(m.tendon_length0[one])
            ref2 = float(m.tendon_length0[two]) if two >= 0 else 0.0
            what = f"tendon equality {name!r}"
        coefs = dict(first)
        for j, a in second.items():
            coefs[j] = coefs.get(j, 0.0) - c1 * a
        eqs.append((coefs, c0 + ref1 - c1 * ref2, what))
    for t in range(m.ntendon):
        name = _name(m, mujoco.mjtObj.mjOBJ_TENDON, t, "tendon")
        if not m.tendon_limited[t] or any(int(m.wrap_type[w]) != WRAP_JOINT for w in range(
                int(m.tendon_adr[t]), int(m.tendon_adr[t] + m.tendon_num[t]))):  # fmt: skip
            continue
        coefs = _tendon(m, t, name)
        if len(coefs) < 2 or not all(m.jnt_limited[j] for j in coefs):
            continue
        lo, hi = (float(v) for v in m.tendon_range[t])
        span = sum(abs(a) * float(m.jnt_range[j][1] - m.jnt_range[j][0]) for j, a in coefs.items())
        if hi - lo <= tolerance * span:
            logger.info(
                "fixed tendon %r limited to [%g, %g], %.1f%% of its span: a coupling at the band's centre",
                name, lo, hi, 100 * (hi - lo) / span,
            )  # fmt: skip
            eqs.append((coefs, 0.5 * (lo + hi), f"tendon {name!r} (band centre)"))
    return [e for e in eqs if set(e[0]) & kept]


def mujoco_couplings(
    m: Any, kept: set[int], tolerance: float = TENDON_BAND_TOLERANCE
) -> dict[str, tuple[str, float, float, str]]:
    """``{joint: (driver, scale, offset, source)}`` of the couplings MuJoCo's equalities and narrow tendons impose.

    Each equation makes its most distal free joint (``joint1`` of a joint equality) depend on the others; the
    dependents are then expressed in the independent joints. ``kept``: ids of the joints in the built model.

    Raises:
        ModelError: A non-linear or non-finite polycoef, a spatial tendon, joints outside the model, a cycle, or a
            joint left depending on several joints or on none.

    """
    import mujoco

    def name(j: int) -> str:
        return _name(m, mujoco.mjtObj.mjOBJ_JOINT, j, "joint")

    defined: dict[int, tuple[dict[int, float], float, str]] = {}  # q_d = b + sum c_k q_k
    for coefs, rhs, what in _equations(m, kept, tolerance):
        if not set(coefs) <= kept:
            raise ModelError(f"MJCF {what} couples joints outside the hand: {sorted(name(j) for j in coefs)}")
        free = [j for j, a in coefs.items() if a != 0.0 and j not in defined]
        if not free:
            raise ModelError(f"MJCF {what} forms a coupling cycle over joints {sorted(name(j) for j in coefs)}")
        d = free[0] if what.startswith("equality") and free[0] == next(iter(coefs)) else max(free)
        a = coefs[d]
        defined[d] = ({j: -c / a for j, c in coefs.items() if j != d and c != 0.0}, rhs / a, what)

    def resolve(j: int, seen: tuple[int, ...]) -> tuple[dict[int, float], float]:
        if j not in defined:
            return {j: 1.0}, 0.0
        if j in seen:
            raise ModelError(f"MJCF couplings form a cycle: {' -> '.join(name(k) for k in (*seen, j))}")
        coefs, const, _ = defined[j]
        out: dict[int, float] = {}
        for k, c in coefs.items():
            sub, b = resolve(k, (*seen, j))
            const += c * b
            for i, v in sub.items():
                out[i] = out.get(i, 0.0) + c * v
        return {i: v for i, v in out.items() if abs(v) > 1e-15}, const

    result: dict[str, tuple[str, float, float, str]] = {}
    for j, (_, _, what) in defined.items():
        coefs, const = resolve(j, ())
        if len(coefs) != 1:
            drivers = sorted(name(k) for k in coefs) or "no joint"
            raise ModelError(
                f"MJCF {what} makes joint {name(j)!r} depend on {drivers}; hand_design couples a joint to one driver"
            )
        ((driver, scale),) = coefs.items()
        result[name(j)] = (name(driver), scale, const, what)
    return result


def read_mujoco(
    path: str | Path,
    body: str | None = None,
    mimic: Mapping[str, tuple[str, float, float]] | None = None,
    tolerance: float = TENDON_BAND_TOLERANCE,
) -> LoadedModel:
    """The hand of an MJCF file as MuJoCo reads it: its Pinocchio model and its couplings (``mimic`` over them).

    ``body``: the top-level body to build (see :func:`choose_body`); ``mimic``: ``{joint: (master, multiplier,
    offset)}`` replacing or adding couplings; ``tolerance``: see :data:`TENDON_BAND_TOLERANCE`.

    Raises:
        ModelError: MuJoCo cannot read the file; a bad ``body``; a coupling that cannot be honoured; a ``mimic``
            naming a joint the model does not have.

    """
    import mujoco

    path = Path(path)
    m = compile_mjcf(path)
    model = pin_model(m, choose_body(m, path, body), path)
    joints = {model.names[j] for j in range(1, model.njoints)}
    kept = {j for j in range(m.njnt) if _name(m, mujoco.mjtObj.mjOBJ_JOINT, j, "joint") in joints}
    found = mujoco_couplings(m, kept, tolerance)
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
    return LoadedModel(None, model, couplings, {}, path.resolve(), f"MJCF file {path.name!r} as MuJoCo reads it")
