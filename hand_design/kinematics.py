"""Batched chain kinematics on a joint grid, built from the Pinocchio model.

Pinocchio gives each path joint's placement and motion at every sampled value of its driver; numpy composes
the Cartesian product. The path is split at a joint ``K`` where no grid axis drives joints on both sides: the
inner joints ``K..`` and the tip are expanded once over the inner axes, in the frame ``F`` of ``K``'s parent;
the outer joints to one placement of ``F`` per outer grid point; a chunk of outer placements times all inner
points is one matrix product. Jacobian columns stay in ``F`` (``J J^T`` and column norms do not depend on
the frame). A mimic joint is composed point by point with its driver's samples, its column times its scale
added to the driver's; a held joint is a one-sample joint with no column.
"""

from __future__ import annotations

import copy
import functools
import itertools
from collections.abc import Iterator

import numpy as np

from .budget import CHUNK_POINTS, INNER_LIMIT, check_kinematics, split_level
from .chain import Chain
from .exceptions import InvalidParameterError, ModelError
from .grid import JointGrid
from .split_parts import JointSamples, OuterPart, SplitParts, outer_part, path_samples, shared_inner_part
from .typed import PinModel


class ChainKinematics:
    """Batched tip positions and Jacobians of one chain over one joint grid.

    ``inner_limit``: largest number of inner-grid points expanded once; ``chunk_points``: target configurations
    per streamed chunk. The samples, parts and chunks are checked against ``memory_budget`` first
    (:class:`~hand_design.exceptions.GridTooLargeError`).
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
        check_kinematics(chain, grid.shape, budget=memory_budget, inner_limit=inner_limit, chunk_points=chunk_points)
        self.chain = chain
        self.grid = grid
        self.joints = path_samples(model, chain, grid)
        self.tip = np.array(chain.tip_point, dtype=np.float64)
        root = chain.base_rotation is None or chain.base_translation is None
        self.base_rotation = np.eye(3) if root else np.array(chain.base_rotation)
        self.base_translation = np.zeros(3) if root else np.array(chain.base_translation)

    def forward(self, indices: np.ndarray, *, normals: bool = False) -> tuple[np.ndarray, ...]:
        """Tip positions (B, 3) and translational Jacobians (B, 3, m) at grid multi-indices ``indices`` (B, m).

        In the base frame (its orientation: ``LOCAL_WORLD_ALIGNED`` for the root), with respect to the sampled joints;
        ``normals``: the pad normals (B, 3) too (ModelError: the chain has none).
        """
        indices = np.asarray(indices)
        b = len(indices)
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
        if not normals:
            return pos, jac
        if self.chain.pad_normal is None:
            raise ModelError(f"chain {self.chain.name!r} has no pad normal")
        return pos, jac, rot @ np.asarray(self.chain.pad_normal)

    @functools.cached_property
    def parts(self) -> SplitParts:
        """The split composition: inner points and columns, outer placements and joint motions."""
        level = split_level(self.chain.path, self.grid.shape, self.inner_limit)  # the first inner joint
        axes = len({p.axis for p in self.chain.path[:level] if not p.held})
        path, joints, shape = self.chain.path, self.joints, self.grid.shape
        inner = shared_inner_part(path[level:], joints[level:], shape, self.tip, self.chain.pad_normal)
        outer = outer_part(path[:level], joints[:level], shape, self.base_rotation, self.base_translation)
        return SplitParts(level, axes, inner, outer)

    def first_sample(self) -> ChainKinematics | None:
        """The chain on this grid with the first joint held at its first sample, sharing the inner part.

        None unless the first grid axis is the leading outer axis of the split (then the outer placements with
        its first sample are the leading ``M / n_0``) and has more than one sample.
        """
        parts = self.parts
        n0 = self.grid.shape[0]
        leading = next((p.axis for p in self.chain.path[: parts.level] if not p.held), None)
        if n0 == 1 or leading != 0:
            return None
        keep, o = len(parts.outer.rotations) // n0, parts.outer
        axes, linear, origins = ([a[:keep] for a in motion] for motion in (o.axes, o.linear, o.origins))
        outer = OuterPart(o.rotations[:keep], o.translations[:keep], axes, linear, origins, o.column_axes)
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
        """Axis-aligned bounds (lo (3,), hi (3,)) enclosing every grid position (``R p_in + t``: within |p_in| of t)."""
        parts = self.parts
        sq, trans = parts.inner.points**2, parts.outer.translations
        radius = float(np.sqrt((sq[:, 0] + sq[:, 1] + sq[:, 2]).max()))  # sqrt is monotonic: the largest norm
        return trans.min(axis=0) - radius, trans.max(axis=0) + radius

    def iter_positions(self, *, scale: float = 1.0, shift: float | np.ndarray = 0.0) -> Iterator[np.ndarray]:
        """Stream (N, 3) arrays ``scale * p + shift`` of all grid configurations (not in grid order), by chunks."""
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
        yield from self._stream(inner_h, outer_h)

    def _stream(self, inner: np.ndarray, outer: np.ndarray) -> Iterator[np.ndarray]:
        """``inner (n, r) @ outer[b] (r, 3)`` for every outer row b, about ``chunk_points`` products at a time."""
        n_in, r = inner.shape
        per = max(1, self.chunk_points // n_in)
        for start in range(0, len(outer), per):
            block = outer[start : start + per]
            b = len(block)
            mat = np.transpose(block, (1, 0, 2)).reshape(r, 3 * b)
            yield (inner @ mat).reshape(n_in * b, 3)

    def chunk_masks(self, keep: np.ndarray) -> Iterator[np.ndarray]:
        """``keep`` (outer placements, inner points) as boolean masks of :meth:`iter_positions`' chunks."""
        per = max(1, self.chunk_points // len(self.parts.inner.points))
        for start in range(0, len(keep), per):
            yield keep[start : start + per].T.reshape(-1) != 0

    def iter_normals(self) -> Iterator[np.ndarray]:
        """Stream the pad normals (base frame) chunk for chunk as :meth:`iter_positions` (ModelError: none)."""
        parts = self.parts
        normals = parts.inner.normals
        if normals is None:
            raise ModelError(f"chain {self.chain.name!r} has no pad normal")
        yield from self._stream(normals, np.transpose(parts.outer.rotations, (0, 2, 1)))

    def outer_motion_in_f(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The moving outer joints' motion in frame F per outer grid point: (M, e, 3) axes, linear parts, origins.

        ``R^T a``, ``R^T l`` and ``R^T (o - t)`` (``e = 0``, ``M = 1`` when the whole path is inner): joint ``e``'s
        column at inner point ``p`` is ``l + a x (p - o)``, added to column ``parts.outer.column_axes[e]``.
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
        """Stream (N, m, 3) Jacobian columns of every configuration, in frame F (a rotation of the base frame)."""
        parts = self.parts
        k, outer, m = parts.axes, parts.outer, self.chain.dof
        inner_pts, inner_cols = parts.inner.points, parts.inner.columns
        n_in = len(inner_pts)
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
            cols = lin_f[sl][:, None] + np.cross(ax_f[sl][:, None], rel)
            if one_to_one:
                out[:, :, :k, :] = cols
            else:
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
    """Manipulability of a stack of 3 x m Jacobians (N, m, 3): the product of its r largest singular values.

    r is ``rank`` (default ``min(m, 3)``). Evaluated by Cauchy-Binet, as the root of the sum of the squared
    r x r minors (no cancellation near singular configurations; docs/method.md, "Any hand model").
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
    pairs = itertools.combinations(range(1 if r == 3 else 0, m), 2)
    for b, c in pairs:
        cx = y[b] * z[c] - z[b] * y[c]
        cy = z[b] * x[c] - x[b] * z[c]
        cz = x[b] * y[c] - y[b] * x[c]
        if r == 2:
            total += cx * cx + cy * cy + cz * cz
            continue
        for a in range(b):  # the triple product of columns a < b < c
            d = x[a] * cx + y[a] * cy + z[a] * cz
            total += d * d
    return np.sqrt(total)


def numerical_rank(jac: np.ndarray, rtol: float = 1e-9) -> int:
    """Largest numerical rank of Jacobians (B, 3, m): singular values counted above ``rtol`` times the largest."""
    sv = np.linalg.svd(jac, compute_uv=False)  # (B, min(3, m))
    top = float(sv.max()) if sv.size else 0.0
    return int((sv > rtol * top).sum(axis=1).max()) if top > 0 else 0


def jacobian_rank(kin: ChainKinematics, *, samples: int = 256, seed: int = 0, rtol: float = 1e-9) -> int:
    """Generic rank of the chain's 3 x m Jacobian: its :func:`numerical_rank` at ``samples`` configurations."""
    grid = kin.grid
    rng = np.random.default_rng(seed)
    flat = np.arange(grid.size) if grid.size <= samples else rng.integers(0, grid.size, size=samples)
    return numerical_rank(kin.forward(grid.unravel(flat))[1], rtol)
