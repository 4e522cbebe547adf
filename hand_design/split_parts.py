"""The parts of a chain's split composition: joint samples, the inner part and the outer part."""

from __future__ import annotations

import collections
import threading
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .chain import Chain, PathJoint, set_joint_value
from .grid import JointGrid
from .typed import PinModel

#: Decimals the inner pad normals are rounded to (unit vectors: 1e-12 is far below any bin's width).
NORMAL_DIGITS = 12
#: Inner parts kept for reuse (a few MB each).
INNER_CACHE_SIZE = 8
_INNER_CACHE: collections.OrderedDict[tuple[object, ...], InnerPart] = collections.OrderedDict()
_INNER_LOCK = threading.Lock()


def _rotate_all(rotations: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """``out[k, n] = rotations[k] @ vectors[n]``: (K, 3, 3), (N, 3) -> (K, N, 3), C-contiguous."""
    return np.matmul(vectors, rotations.transpose(0, 2, 1))


@dataclass(frozen=True)
class JointSamples:
    """A joint's local placements at its sampled values."""

    rotations: np.ndarray
    translations: np.ndarray
    linear: np.ndarray
    angular: np.ndarray


def joint_samples(model: PinModel, joint_id: int, values: np.ndarray, *, column_scale: float = 1.0) -> JointSamples:
    """Joint ``joint_id``'s placement ``jointPlacements[j] * M_j(q)`` at each of ``values``.

    ``values`` of a native mimic are its driver's; ``column_scale``: factor of the motion subspace (the coupling's).
    """
    import pinocchio as pin

    jmodel = model.joints[joint_id]
    jdata = jmodel.createData()
    placement = model.jointPlacements[joint_id]
    q = pin.neutral(model)
    n = len(values)
    rot = np.empty((n, 3, 3))
    trans = np.empty((n, 3))
    for k, v in enumerate(values):
        set_joint_value(jmodel, q, float(v))
        jmodel.calc(jdata, q)
        m = placement * jdata.M
        rot[k] = m.rotation
        trans[k] = m.translation
    s = np.array(jdata.S).reshape(6, -1)[:, 0] * column_scale  # exact for a scale of 1
    for a in (rot, trans):
        a.setflags(write=False)
    return JointSamples(rot, trans, s[:3].copy(), s[3:].copy())


def path_samples(model: PinModel, chain: Chain, grid: JointGrid) -> tuple[JointSamples, ...]:
    """The samples of every path joint of ``chain``: its driver's grid values, or its held value."""

    def values(p: PathJoint) -> np.ndarray:
        return p.model_values(np.array([p.value]) if p.held else grid.values[p.axis])

    return tuple(joint_samples(model, p.joint_id, values(p), column_scale=p.column_scale) for p in chain.path)


class InnerPart(NamedTuple):
    """The inner joints expanded once over the inner grid axes, in frame F."""

    points: np.ndarray
    columns: np.ndarray
    normals: np.ndarray | None = None


class OuterPart(NamedTuple):
    """Placements of frame F for every outer grid point, and the outer joints' motion in the base frame."""

    rotations: np.ndarray
    translations: np.ndarray
    axes: list[np.ndarray]
    linear: list[np.ndarray]
    origins: list[np.ndarray]
    column_axes: tuple[int, ...]


class SplitParts(NamedTuple):
    """The chain split at path joint ``level``: ``axes`` outer grid axes, the rest inner."""

    level: int
    axes: int
    inner: InnerPart
    outer: OuterPart


def _axis_index(order: list[int], shape: tuple[int, ...], axis: int) -> np.ndarray:
    """Sample index of ``axis`` for every point of a C-ordered product over the axes ``order``."""
    dims = [shape[a] for a in order]
    pos = order.index(axis)
    stride = int(np.prod(dims[pos + 1 :], dtype=np.int64))
    return (np.arange(int(np.prod(dims, dtype=np.int64))) // stride) % dims[pos]


def shared_inner_part(
    path: Sequence[PathJoint],
    joints: Sequence[JointSamples],
    shape: tuple[int, ...],
    tip: np.ndarray,
    pad_normal: object,
) -> InnerPart:
    """Inner tip positions (N, 3) and Jacobian columns (N, m-k, 3), in frame F, of the inner joints ``K..``.

    Built from the tip backwards: prepending joint j maps points and columns by its placement and adds its column
    ``S_lin + S_ang x p`` (to its driver's column when that axis is already there). Read-only, and shared by chains
    whose inner joints sample the same motions.
    """
    key: list[object] = [tip.tobytes(), None if pad_normal is None else np.asarray(pad_normal).tobytes()]
    for p, js in zip(path, joints):
        key += [p.held, -1 if p.held else p.axis, -1 if p.held else shape[p.axis]]
        key += [js.rotations.tobytes(), js.translations.tobytes(), js.linear.tobytes(), js.angular.tobytes()]
    frozen = tuple(key)
    with _INNER_LOCK:
        hit = _INNER_CACHE.get(frozen)
        if hit is not None:
            _INNER_CACHE.move_to_end(frozen)
            return hit
    pts = tip[None, :]
    nrm = None if pad_normal is None else np.asarray(pad_normal, dtype=np.float64)[None, :]
    cols = np.zeros((1, 0, 3))
    order: list[int] = []  # grid axes of the point dimensions, leading first
    col_axes: list[int] = []
    for p, js in zip(reversed(path), reversed(joints)):
        if not p.held and p.axis in order:
            own = js.linear + np.cross(js.angular, pts)
            cols = cols.copy()
            cols[:, col_axes.index(p.axis)] += own
            k = _axis_index(order, shape, p.axis)
            pts = np.einsum("nij,nj->ni", js.rotations[k], pts) + js.translations[k]
            cols = np.einsum("nij,ncj->nci", js.rotations[k], cols)
            if nrm is not None:
                nrm = np.einsum("nij,nj->ni", js.rotations[k], nrm)
            continue
        if not p.held:
            own = js.linear + np.cross(js.angular, pts)  # (N, 3), joint frame
            cols = np.concatenate([own[:, None, :], cols], axis=1)
            col_axes.insert(0, p.axis)
            order.insert(0, p.axis)
        pts = (_rotate_all(js.rotations, pts) + js.translations[:, None, :]).reshape(-1, 3)
        if nrm is not None:
            nrm = _rotate_all(js.rotations, nrm).reshape(-1, 3)
        c = cols.shape[1]
        if c:
            cols = _rotate_all(js.rotations, cols.reshape(-1, 3)).reshape(-1, c, 3)
        else:  # a held joint nearest the tip: no column yet
            cols = np.zeros((len(pts), 0, 3))
    if col_axes != sorted(col_axes):
        cols = cols[:, np.argsort(col_axes)]
    if nrm is not None:  # rounding noise off: normals equal in exact arithmetic become equal (few distinct)
        nrm = np.ascontiguousarray(np.round(nrm, NORMAL_DIGITS)) + 0.0  # + 0.0: no negative zeros
    part = InnerPart(pts, cols, nrm)
    for a in part:
        if a is not None:
            a.setflags(write=False)
    with _INNER_LOCK:
        _INNER_CACHE[frozen] = part
        while len(_INNER_CACHE) > INNER_CACHE_SIZE:
            _INNER_CACHE.popitem(last=False)
    return part


def outer_part(
    path: Sequence[PathJoint],
    joints: Sequence[JointSamples],
    shape: tuple[int, ...],
    base_rotation: np.ndarray,
    base_translation: np.ndarray,
) -> OuterPart:
    """Outer placements of frame F (R (M,3,3), t (M,3)) and the moving outer joints' motion (joints ``..K-1``)."""
    rot = base_rotation[None].copy()
    trans = base_translation[None].copy()
    axes: list[np.ndarray] = []
    lins: list[np.ndarray] = []
    origins: list[np.ndarray] = []
    col_axes: list[int] = []
    order: list[int] = []
    for p, js in zip(path, joints):
        if not p.held and p.axis in order:
            k = _axis_index(order, shape, p.axis)
            trans = trans + np.einsum("aij,aj->ai", rot, js.translations[k])
            rot = np.einsum("aij,ajl->ail", rot, js.rotations[k])
        else:
            n = len(js.translations)
            trans = (trans[:, None, :] + np.einsum("aij,kj->aki", rot, js.translations)).reshape(-1, 3)
            rot = np.einsum("aij,kjl->akil", rot, js.rotations).reshape(-1, 3, 3)
            axes, lins, origins = ([np.repeat(a, n, axis=0) for a in motion] for motion in (axes, lins, origins))
            if p.held:
                continue
            order.append(p.axis)
        axes.append(rot @ js.angular)
        lins.append(rot @ js.linear)
        origins.append(trans)
        col_axes.append(p.axis)
    return OuterPart(rot, trans, axes, lins, origins, tuple(col_axes))
