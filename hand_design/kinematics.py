"""Batched chain kinematics on a joint grid, built from the Pinocchio model.

Pinocchio has no batched forward kinematics, so this module asks it for what it
does know: each path joint's placement ``model.jointPlacements[j]`` and its motion
``jmodel.calc(jdata, q)`` at every sampled value of its driver (so Pinocchio runs
once per sample per joint, not once per configuration), plus each joint's motion
subspace ``jdata.S`` and the tip point. Numpy then composes the Cartesian product.

The chain's path is split at a path joint ``K`` where no grid axis drives joints
on both sides: the *inner* joints ``K..`` and the tip are expanded once over the
inner axes, in the frame ``F`` of joint ``K``'s parent; the *outer* joints ``..K-1``
are expanded to one placement of ``F`` per outer grid point. A chunk of outer
placements times all inner points is one matrix product. Jacobian columns are
formed in frame ``F`` too: ``J J^T`` and column norms do not depend on the frame,
so inner columns never need rotating.

Coupling (mimic joints) is part of the same composition: a path joint driven by
an axis already present is composed point by point with that axis's samples
instead of adding a grid dimension, and its Jacobian column, times its scale, is
added to its driver's column. A held joint is a one-sample joint with no column.
"""

from __future__ import annotations

import collections
import copy
import functools
import itertools
import threading
from collections.abc import Iterator
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .budget import CHUNK_POINTS, INNER_LIMIT, check_kinematics, split_level
from .chain import Chain, PathJoint, set_joint_value
from .exceptions import InvalidParameterError, ModelError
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
    """A joint's local placements at its sampled values.

    Attributes:
        rotations: (n, 3, 3) rotation of ``parent_M_joint(q_k)``.
        translations: (n, 3) translation of ``parent_M_joint(q_k)``.
        linear: (3,) linear part of the motion subspace, in the joint frame, times
            the joint's column scale.
        angular: (3,) angular part of the motion subspace, in the joint frame, times
            the joint's column scale.

    """

    rotations: np.ndarray
    translations: np.ndarray
    linear: np.ndarray
    angular: np.ndarray


def joint_samples(model: PinModel, joint_id: int, values: np.ndarray, *, column_scale: float = 1.0) -> JointSamples:
    """Evaluate joint ``joint_id``'s placement ``jointPlacements[j] * M_j(q)`` at each of ``values``.

    Args:
        model: The Pinocchio model.
        joint_id: The joint.
        values: Values given to the joint model (for a native mimic joint, its driver's values).
        column_scale: Factor applied to the motion subspace (the coupling's scale).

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
    s = np.array(jdata.S).reshape(6, -1)[:, 0]
    if column_scale != 1.0:
        s = s * column_scale
    for a in (rot, trans):
        a.setflags(write=False)
    return JointSamples(rot, trans, s[:3].copy(), s[3:].copy())


def path_samples(model: PinModel, chain: Chain, grid: JointGrid) -> tuple[JointSamples, ...]:
    """The samples of every path joint of ``chain``: its driver's grid values, or its held value."""

    def values(p: PathJoint) -> np.ndarray:
        return p.model_values(np.array([p.value]) if p.held else grid.values[p.axis])

    return tuple(joint_samples(model, p.joint_id, values(p), column_scale=p.column_scale) for p in chain.path)


class InnerPart(NamedTuple):
    """The inner joints expanded once over the inner grid axes, in frame F.

    Attributes:
        points: (N, 3) tip positions.
        columns: (N, m - k, 3) Jacobian columns of the inner axes ``k..m-1``, in axis order.
        normals: (N, 3) pad normals, or None when the chain has none.

    """

    points: np.ndarray
    columns: np.ndarray
    normals: np.ndarray | None = None


class OuterPart(NamedTuple):
    """Placements of frame F for every outer grid point, and the outer joints' motion in the base frame.

    Attributes:
        rotations: (M, 3, 3) ``base_R_F``.
        translations: (M, 3) ``base_t_F``.
        axes: Per moving outer path joint, (M, 3) angular motion (scaled).
        linear: Per moving outer path joint, (M, 3) linear motion (scaled).
        origins: Per moving outer path joint, (M, 3) joint origin.
        column_axes: Per moving outer path joint, the grid axis its column adds to.

    """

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


class ChainKinematics:
    """Batched tip positions and Jacobians of one chain over one joint grid.

    Args:
        model: The Pinocchio model.
        chain: The chain (path, drivers, holds, base and tip point).
        grid: The joint grid, one sample array per sampled joint.
        inner_limit: Largest number of inner-grid points expanded once.
        chunk_points: Target number of configurations per streamed chunk.
        memory_budget: Bytes the samples, parts and chunks may take
            (:func:`hand_design.budget.memory_budget` when None).

    Raises:
        GridTooLargeError: The samples, parts and chunks would exceed the memory
            budget (checked before Pinocchio samples anything).

    """

    def __init__(
        self,
        model: PinModel,
        chain: Chain,
        grid: JointGrid,
        *,
        inner_limit: int = INNER_LIMIT,
        chunk_points: int = CHUNK_POINTS,
        memory_budget: int | None = None,
    ) -> None:
        self.inner_limit = int(inner_limit)
        self.chunk_points = int(chunk_points)
        if len(grid.values) != chain.dof:
            raise InvalidParameterError(
                f"grid has {len(grid.values)} joints, chain {chain.name!r} has {chain.dof}",
                name="grid",
                value=grid.shape,
            )
        check_kinematics(
            chain.name,
            chain.joint_names,
            chain.path,
            grid.shape,
            budget=memory_budget,
            inner_limit=self.inner_limit,
            chunk_points=self.chunk_points,
        )
        self.chain = chain
        self.grid = grid
        self.joints = path_samples(model, chain, grid)
        self.tip = np.array(chain.tip_point, dtype=np.float64)
        self.base_rotation = None if chain.base_rotation is None else np.array(chain.base_rotation)
        self.base_translation = None if chain.base_translation is None else np.array(chain.base_translation)

    # ------------------------------------------------------------------ pointwise
    def forward(self, indices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Tip positions and translational Jacobians at grid multi-indices.

        Args:
            indices: (B, m) integer multi-indices into the grid.

        Returns:
            positions (B, 3) in the base frame, and Jacobians (B, 3, m) with respect
            to the sampled joints, in the base frame's orientation (Pinocchio
            ``LOCAL_WORLD_ALIGNED`` for the root) [length/rad].

        """
        indices = np.asarray(indices)
        b = len(indices)
        if self.base_rotation is None or self.base_translation is None:
            rot = np.broadcast_to(np.eye(3), (b, 3, 3))
            trans = np.zeros((b, 3))
        else:
            rot = np.broadcast_to(self.base_rotation, (b, 3, 3))
            trans = np.broadcast_to(self.base_translation, (b, 3)).copy()
        frames = []
        for p, js in zip(self.chain.path, self.joints):
            k = np.zeros(b, dtype=np.int64) if p.held else indices[:, p.axis]
            trans = trans + np.einsum("bij,bj->bi", rot, js.translations[k])
            rot = rot @ js.rotations[k]
            if not p.held:
                frames.append((p.axis, rot @ js.angular, rot @ js.linear, trans))
        pos = trans + rot @ self.tip
        jac = np.zeros((b, 3, self.chain.dof))
        for a, ax, lin, origin in frames:
            jac[:, :, a] += lin + np.cross(ax, pos - origin)
        return pos, jac

    # ------------------------------------------------------------------ grid split
    def split_level(self) -> int:
        """Path index ``K`` of the first inner joint (see :func:`split_level`)."""
        return split_level(self.chain.path, self.grid.shape, self.inner_limit)

    @functools.cached_property
    def parts(self) -> SplitParts:
        """The split composition: inner points and columns, outer placements and joint motions."""
        level = self.split_level()
        axes = len({p.axis for p in self.chain.path[:level] if not p.held})
        return SplitParts(level, axes, self._shared_inner(level), self._outer(level))

    def _shared_inner(self, level: int) -> InnerPart:
        """:meth:`_inner`, reused across chains whose inner joints sample the same motions (the paper's fingers)."""
        key = self._inner_key(level)
        with _INNER_LOCK:
            hit = _INNER_CACHE.get(key)
            if hit is not None:
                _INNER_CACHE.move_to_end(key)
                return hit
        part = self._inner(level)
        for a in part:
            if a is not None:
                a.setflags(write=False)
        with _INNER_LOCK:
            _INNER_CACHE[key] = part
            while len(_INNER_CACHE) > INNER_CACHE_SIZE:
                _INNER_CACHE.popitem(last=False)
        return part

    def _inner_key(self, level: int) -> tuple[object, ...]:
        """Everything :meth:`_inner` reads: the inner joints' samples and drivers, the inner grid shape, the tip."""
        pad = self.chain.pad_normal
        key: list[object] = [level, self.tip.tobytes(), None if pad is None else np.asarray(pad).tobytes()]
        for p, js in zip(self.chain.path[level:], self.joints[level:]):
            key += [p.held, -1 if p.held else p.axis, -1 if p.held else self.grid.shape[p.axis]]
            key += [js.rotations.tobytes(), js.translations.tobytes(), js.linear.tobytes(), js.angular.tobytes()]
        return tuple(key)

    def first_sample(self) -> ChainKinematics | None:
        """The chain on this grid with the first joint held at its first sample, sharing the inner part.

        Available when the first grid axis is the leading outer axis of the split
        (its samples vary slowest over the outer placements): the outer
        placements with its first sample are then the leading ``M / n_0``.
        None otherwise, or when the first axis has one sample already.
        """
        parts = self.parts
        n0 = self.grid.shape[0]
        leading = next((p.axis for p in self.chain.path[: parts.level] if not p.held), None)
        if n0 == 1 or leading != 0:
            return None
        keep = len(parts.outer.rotations) // n0
        o = parts.outer
        outer = OuterPart(
            o.rotations[:keep],
            o.translations[:keep],
            [a[:keep] for a in o.axes],
            [a[:keep] for a in o.linear],
            [a[:keep] for a in o.origins],
            o.column_axes,
        )
        view = copy.copy(self)
        view.grid = JointGrid((self.grid.values[0][:1], *self.grid.values[1:]))
        view.joints = tuple(
            JointSamples(js.rotations[:1], js.translations[:1], js.linear, js.angular)
            if not p.held and p.axis == 0
            else js
            for p, js in zip(self.chain.path, self.joints)
        )
        view.__dict__["parts"] = SplitParts(parts.level, parts.axes, parts.inner, outer)
        return view

    def position_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounds (lo (3,), hi (3,)) enclosing every grid position.

        Each position is ``R p_in + t`` for an outer placement ``(R, t)``, so it
        lies within ``max |p_in|`` of ``t``.
        """
        parts = self.parts
        inner, trans = parts.inner.points, parts.outer.translations
        radius = float(np.sqrt((inner**2).sum(axis=1)).max())
        return trans.min(axis=0) - radius, trans.max(axis=0) + radius

    def _inner(self, level: int) -> InnerPart:
        """Inner tip positions (N, 3) and Jacobian columns (N, m-k, 3), in frame F.

        Built from the tip backwards: prepending joint j maps points and columns
        by its placement, and adds the column ``S_lin + S_ang x p`` of joint j in
        its own frame (to its driver's column when that axis is already there).
        """
        shape = self.grid.shape
        pts = self.tip[None, :]
        pad = self.chain.pad_normal
        nrm = None if pad is None else np.asarray(pad, dtype=np.float64)[None, :]
        cols = np.zeros((1, 0, 3))
        order: list[int] = []  # grid axes of the point dimensions, leading first
        col_axes: list[int] = []
        for p, js in zip(reversed(self.chain.path[level:]), reversed(self.joints[level:])):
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
        return InnerPart(pts, cols, nrm)

    def _outer(self, level: int) -> OuterPart:
        """Outer placements of frame F (R (M,3,3), t (M,3)) and the moving outer joints' motion."""
        shape = self.grid.shape
        if self.base_rotation is None or self.base_translation is None:
            rot = np.eye(3)[None]
            trans = np.zeros((1, 3))
        else:
            rot = self.base_rotation[None].copy()
            trans = self.base_translation[None].copy()
        axes: list[np.ndarray] = []
        lins: list[np.ndarray] = []
        origins: list[np.ndarray] = []
        col_axes: list[int] = []
        order: list[int] = []
        for p, js in zip(self.chain.path[:level], self.joints[:level]):
            if not p.held and p.axis in order:
                k = _axis_index(order, shape, p.axis)
                trans = trans + np.einsum("aij,aj->ai", rot, js.translations[k])
                rot = np.einsum("aij,ajl->ail", rot, js.rotations[k])
            else:
                n = len(js.translations)
                trans = (trans[:, None, :] + np.einsum("aij,kj->aki", rot, js.translations)).reshape(-1, 3)
                rot = np.einsum("aij,kjl->akil", rot, js.rotations).reshape(-1, 3, 3)
                axes = [np.repeat(a, n, axis=0) for a in axes]
                lins = [np.repeat(a, n, axis=0) for a in lins]
                origins = [np.repeat(a, n, axis=0) for a in origins]
                if p.held:
                    continue
                order.append(p.axis)
            axes.append(rot @ js.angular)
            lins.append(rot @ js.linear)
            origins.append(trans)
            col_axes.append(p.axis)
        return OuterPart(rot, trans, axes, lins, origins, tuple(col_axes))

    def iter_positions(self, *, scale: float = 1.0, shift: float | np.ndarray = 0.0) -> Iterator[np.ndarray]:
        """Stream ``scale * p + shift`` for every grid configuration, in chunks of about ``chunk_points``.

        The order of points within and across chunks is not the grid order; the
        multiset of points is the grid's.

        Yields:
            (N, 3) arrays.

        """
        parts = self.parts
        inner = parts.inner.points
        rot, trans = parts.outer.rotations, parts.outer.translations
        n_in = len(inner)
        # Homogeneous inner points [s p_in, 1] and outer rows [R^T; s t + shift]:
        # out[n, b, i] = sum_j inner[n, j] R_b[i, j] + t_b[i], one matrix product a chunk.
        inner_h = np.empty((n_in, 4))
        inner_h[:, :3] = inner * scale
        inner_h[:, 3] = 1.0
        outer_h = np.empty((len(rot), 4, 3))
        outer_h[:, :3, :] = np.transpose(rot, (0, 2, 1))
        outer_h[:, 3, :] = trans * scale + shift
        per = max(1, self.chunk_points // n_in)
        for start in range(0, len(rot), per):
            block = outer_h[start : start + per]
            b = len(block)
            mat = np.transpose(block, (1, 0, 2)).reshape(4, 3 * b)
            yield (inner_h @ mat).reshape(n_in * b, 3)

    def iter_normals(self) -> Iterator[np.ndarray]:
        """Stream the pad normal (base frame) of every grid configuration, chunk for chunk as :meth:`iter_positions`.

        Raises:
            ValueError: The chain has no pad normal.

        """
        parts = self.parts
        normals = parts.inner.normals
        if normals is None:
            raise ModelError(f"chain {self.chain.name!r} has no pad normal")
        rot = parts.outer.rotations
        n_in = len(normals)
        rot_t = np.transpose(rot, (0, 2, 1))
        per = max(1, self.chunk_points // n_in)
        for start in range(0, len(rot), per):
            block = rot_t[start : start + per]
            b = len(block)
            mat = np.transpose(block, (1, 0, 2)).reshape(3, 3 * b)
            yield (normals @ mat).reshape(n_in * b, 3)

    def outer_motion_in_f(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The moving outer joints' motion in frame F, per outer grid point: axes, linear parts, origins.

        Returns:
            Three (M, e, 3) arrays ``R^T a``, ``R^T l`` and ``R^T (o - t)`` for the
            ``e`` moving outer joints (``e = 0`` and ``M = 1`` when the whole path is
            inner). Outer joint ``e``'s column at inner point ``p`` is
            ``l + a x (p - o)``, added to Jacobian column ``parts.outer.column_axes[e]``.

        """
        outer = self.parts.outer
        rot, trans = outer.rotations, outer.translations
        if not outer.axes:
            empty = np.zeros((len(rot), 0, 3))
            return empty, empty.copy(), empty.copy()
        rt = np.transpose(rot, (0, 2, 1))
        ax_f = np.stack([np.einsum("aij,aj->ai", rt, a) for a in outer.axes], axis=1)
        lin_f = np.stack([np.einsum("aij,aj->ai", rt, a) for a in outer.linear], axis=1)
        org_f = np.stack([np.einsum("aij,aj->ai", rt, o - trans) for o in outer.origins], axis=1)
        return ax_f, lin_f, org_f

    def iter_jacobian_columns(self) -> Iterator[np.ndarray]:
        """Stream the translational Jacobian of every configuration, in a chunk-wise frame.

        Each chunk's Jacobians are expressed in frame F of its configurations, a
        rotation of the base frame: quantities invariant under rotation (``J J^T``
        determinant, column norms) are those of Pinocchio's ``LOCAL_WORLD_ALIGNED``
        Jacobian.

        Yields:
            (N, m, 3) arrays: N configurations, m columns (one per sampled joint).

        """
        parts = self.parts
        k = parts.axes
        inner_pts, inner_cols = parts.inner.points, parts.inner.columns
        outer = parts.outer
        n_in = len(inner_pts)
        m = self.chain.dof
        if parts.level == 0:
            yield inner_cols
            return
        ax_f, lin_f, org_f = self.outer_motion_in_f()
        one_to_one = outer.column_axes == tuple(range(k))
        per = max(1, self.chunk_points // n_in)
        for start in range(0, len(ax_f), per):
            sl = slice(start, start + per)
            b = len(ax_f[sl])
            out = np.empty((b, n_in, m, 3))
            rel = inner_pts[None, :, None, :] - org_f[sl][:, None, :, :]  # (b, n_in, e, 3)
            if one_to_one:
                out[:, :, :k, :] = lin_f[sl][:, None] + np.cross(ax_f[sl][:, None], rel)
            else:
                cols = lin_f[sl][:, None] + np.cross(ax_f[sl][:, None], rel)
                out[:, :, :k, :] = 0.0
                for e, a in enumerate(outer.column_axes):
                    out[:, :, a, :] += cols[:, :, e, :]
            out[:, :, k:, :] = inner_cols[None]
            yield out.reshape(b * n_in, m, 3)


def measure_name(rank: int, dof: int) -> str:
    """The manipulability measure used for a chain of generic Jacobian rank ``rank`` and ``dof`` joints."""
    if rank >= 3:
        return "sqrt(det(J J^T))"
    if rank == dof:
        return "sqrt(det(J^T J))"
    return f"product of the {rank} non-zero singular values"


def manipulability(cols: np.ndarray, rank: int | None = None) -> np.ndarray:
    """Manipulability of a stack of 3 x m Jacobians given as columns (N, m, 3).

    With ``rank`` r (default ``min(m, 3)``), the product of J's r largest singular
    values: ``sqrt(det(J J^T))`` for r = 3, ``sqrt(det(J^T J))`` for r = m < 3
    (for m = 1 the tip speed ``|J|``). It is evaluated by the Cauchy-Binet
    formula, as the square root of the sum of the squared r x r minors of J: for
    r = 3 the triple products of column triples, for r = 2 the squared cross
    products of column pairs, for r = 1 the squared column norms. A sum of
    non-negative terms, it has no cancellation near singular configurations,
    where expanding ``det`` of the Gram matrix would lose ~1e-9 to rounding
    under the square root.
    """
    cols = np.asarray(cols)
    n, m, _ = cols.shape
    r = min(m, 3) if rank is None else int(rank)
    if r > m or r < 0 or r > 3:
        raise InvalidParameterError(
            f"rank {r} is not possible for a 3 x {m} Jacobian (0 to {min(m, 3)})", name="rank", value=r
        )
    if r == 0:
        return np.zeros(n)
    x, y, z = (np.ascontiguousarray(cols[:, :, i].T) for i in range(3))  # (m, N) each
    total = np.zeros(n)
    if r == 1:
        for a in range(m):
            total += x[a] * x[a] + y[a] * y[a] + z[a] * z[a]
        return np.sqrt(total)
    if r == 2:
        for a, b in itertools.combinations(range(m), 2):
            cx = y[a] * z[b] - z[a] * y[b]
            cy = z[a] * x[b] - x[a] * z[b]
            cz = x[a] * y[b] - y[a] * x[b]
            total += cx * cx + cy * cy + cz * cz
        return np.sqrt(total)
    for b, c in itertools.combinations(range(1, m), 2):
        # cross(col_b, col_c), then its dot with every earlier column a < b
        cx = y[b] * z[c] - z[b] * y[c]
        cy = z[b] * x[c] - x[b] * z[c]
        cz = x[b] * y[c] - y[b] * x[c]
        for a in range(b):
            d = x[a] * cx + y[a] * cy + z[a] * cz
            total += d * d
    return np.sqrt(total)


def jacobian_rank(kin: ChainKinematics, *, samples: int = 256, seed: int = 0, rtol: float = 1e-9) -> int:
    """Generic rank of the chain's 3 x m translational Jacobian: its largest numerical rank on a sample.

    The rank is counted at ``samples`` grid configurations drawn with ``seed``
    (every configuration when the grid is smaller): singular values above
    ``rtol`` times the largest singular value seen.
    """
    grid = kin.grid
    if grid.size <= samples:
        flat = np.arange(grid.size)
    else:
        flat = np.random.default_rng(seed).integers(0, grid.size, size=samples)
    _, jac = kin.forward(grid.unravel(flat))
    sv = np.linalg.svd(jac, compute_uv=False)  # (B, min(3, m))
    top = float(sv.max()) if sv.size else 0.0
    if top == 0.0:
        return 0
    return int((sv > rtol * top).sum(axis=1).max())
