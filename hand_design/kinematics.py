"""Batched chain kinematics on a joint grid, built from the Pinocchio model.

Pinocchio has no batched forward kinematics, so this module asks it for what it
does know: each joint's placement ``model.jointPlacements[j]`` and its motion
``jmodel.calc(jdata, q)`` at every sampled value of that joint (so Pinocchio runs
once per sample per joint, not once per configuration), plus each joint's motion
subspace ``jdata.S`` and the fingertip frame's placement. Numpy then composes the
Cartesian product.

The grid is split at a joint ``k``: the *inner* joints ``k..m-1`` and the tip are
expanded once, in the frame ``F`` of joint ``k``'s parent; the *outer* joints
``0..k-1`` are expanded to their ``prod(n_0..n_{k-1})`` placements. A chunk of
outer placements times all inner points is one matrix product. Jacobian columns
are formed in frame ``F`` too: ``J J^T`` and column norms do not depend on the
frame, so inner columns never need rotating.
"""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from .grid import JointGrid
from .model import Chain

#: Largest number of inner-grid points expanded once.
INNER_LIMIT = 2**16
#: Target number of configurations per streamed chunk.
CHUNK_POINTS = 2**20


def _joint_configuration(jmodel, q: np.ndarray, value: float) -> None:
    """Write joint value ``value`` into the full configuration ``q``."""
    i = jmodel.idx_q
    if jmodel.nq == 1:
        q[i] = value
    elif jmodel.nq == 2:  # continuous joint: (cos, sin)
        q[i] = math.cos(value)
        q[i + 1] = math.sin(value)
    else:  # pragma: no cover - rejected by HandModel
        raise ValueError(f"joint with nq={jmodel.nq} is not a one-DoF joint")


def _rotate_all(rotations: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """``out[k, n] = rotations[k] @ vectors[n]`` as one matrix product: (K, 3, 3), (N, 3) -> (K, N, 3)."""
    k = len(rotations)
    prod = vectors @ rotations.reshape(3 * k, 3).T  # (N, 3K): [n, (k, i)]
    return prod.reshape(len(vectors), k, 3).transpose(1, 0, 2)


@dataclass(frozen=True)
class JointSamples:
    """A joint's local placements at its sampled values.

    Attributes:
        rotations: (n, 3, 3) rotation of ``parent_M_joint(q_k)``.
        translations: (n, 3) translation of ``parent_M_joint(q_k)``.
        linear: (3,) linear part of the motion subspace, in the joint frame.
        angular: (3,) angular part of the motion subspace, in the joint frame.

    """

    rotations: np.ndarray
    translations: np.ndarray
    linear: np.ndarray
    angular: np.ndarray


def joint_samples(model, joint_id: int, values: np.ndarray) -> JointSamples:
    """Evaluate joint ``joint_id``'s placement ``jointPlacements[j] * M_j(q)`` at each of ``values``."""
    import pinocchio as pin

    jmodel = model.joints[joint_id]
    jdata = jmodel.createData()
    placement = model.jointPlacements[joint_id]
    q = pin.neutral(model)
    n = len(values)
    rot = np.empty((n, 3, 3))
    trans = np.empty((n, 3))
    for k, v in enumerate(values):
        _joint_configuration(jmodel, q, float(v))
        jmodel.calc(jdata, q)
        m = placement * jdata.M
        rot[k] = m.rotation
        trans[k] = m.translation
    s = np.array(jdata.S).reshape(6, -1)[:, 0]
    for a in (rot, trans):
        a.setflags(write=False)
    return JointSamples(rot, trans, s[:3].copy(), s[3:].copy())


class ChainKinematics:
    """Batched fingertip positions and Jacobians of one chain over one joint grid.

    Args:
        model: The Pinocchio model.
        chain: The chain (joints from the root to the tip).
        grid: The joint grid, one sample array per chain joint.
        inner_limit: Largest number of inner-grid points expanded once.
        chunk_points: Target number of configurations per streamed chunk.

    """

    def __init__(
        self,
        model,
        chain: Chain,
        grid: JointGrid,
        *,
        inner_limit: int = INNER_LIMIT,
        chunk_points: int = CHUNK_POINTS,
    ) -> None:
        self.inner_limit = int(inner_limit)
        self.chunk_points = int(chunk_points)
        if len(grid.values) != chain.dof:
            raise ValueError(f"grid has {len(grid.values)} joints, chain {chain.name!r} has {chain.dof}")
        self.chain = chain
        self.grid = grid
        self.joints = tuple(joint_samples(model, j, v) for j, v in zip(chain.joint_ids, grid.values))
        tip = model.frames[chain.tip_frame_id]
        if int(tip.parentJoint) != chain.joint_ids[-1]:  # pragma: no cover - guaranteed by HandModel
            raise ValueError("the tip frame must hang from the chain's last joint")
        self.tip = np.array(tip.placement.translation, dtype=np.float64)

    # ------------------------------------------------------------------ pointwise
    def forward(self, indices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Tip positions and translational Jacobians at grid multi-indices.

        Args:
            indices: (B, m) integer multi-indices into the grid.

        Returns:
            positions (B, 3) in the root frame, and Jacobians (B, 3, m) in the root
            frame's orientation (Pinocchio ``LOCAL_WORLD_ALIGNED``) [length/rad].

        """
        indices = np.asarray(indices)
        b = len(indices)
        rot = np.broadcast_to(np.eye(3), (b, 3, 3))
        trans = np.zeros((b, 3))
        axes, lins, origins = [], [], []
        for j, js in enumerate(self.joints):
            k = indices[:, j]
            trans = trans + np.einsum("bij,bj->bi", rot, js.translations[k])
            rot = rot @ js.rotations[k]
            axes.append(rot @ js.angular)
            lins.append(rot @ js.linear)
            origins.append(trans)
        pos = trans + rot @ self.tip
        jac = np.stack(
            [lin + np.cross(ax, pos - o) for ax, lin, o in zip(axes, lins, origins)],
            axis=2,
        )
        return pos, jac

    # ------------------------------------------------------------------ grid split
    def split_level(self) -> int:
        """Index ``k`` of the first inner joint: the longest suffix with at most ``inner_limit`` points.

        The last joint is always inner.
        """
        inner_limit = self.inner_limit
        shape = self.grid.shape
        k = len(shape)
        size = 1
        while k > 0 and size * shape[k - 1] <= inner_limit:
            k -= 1
            size *= shape[k]
        return min(k, len(shape) - 1) if k == len(shape) else k

    @functools.cached_property
    def _parts(self):
        k = self.split_level()
        return k, self._inner(k), self._outer(k)

    def position_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounds (lo (3,), hi (3,)) enclosing every grid position.

        Each position is ``R p_in + t`` for an outer placement ``(R, t)``, so it
        lies within ``max |p_in|`` of ``t``.
        """
        _, (inner, _), (_, trans, *_) = self._parts
        radius = float(np.sqrt((inner**2).sum(axis=1)).max())
        return trans.min(axis=0) - radius, trans.max(axis=0) + radius

    def _inner(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Inner tip positions (N, 3) and Jacobian columns (N, m-k, 3), in frame F.

        Built from the tip backwards: prepending joint j maps points and columns
        by its placement, and adds the column ``S_lin + S_ang x p`` of joint j in
        its own frame.
        """
        pts = self.tip[None, :]
        cols = np.zeros((1, 0, 3))
        for js in reversed(self.joints[k:]):
            own = js.linear + np.cross(js.angular, pts)  # (N, 3), joint frame
            cols = np.concatenate([own[:, None, :], cols], axis=1)
            pts = (_rotate_all(js.rotations, pts) + js.translations[:, None, :]).reshape(-1, 3)
            c = cols.shape[1]
            cols = _rotate_all(js.rotations, cols.reshape(-1, 3)).reshape(-1, c, 3)
        return pts, cols

    def _outer(self, k: int) -> tuple[np.ndarray, np.ndarray, list[np.ndarray], list[np.ndarray], list[np.ndarray]]:
        """Outer placements of frame F (R (M,3,3), t (M,3)) and outer joint axes/linear/origins."""
        rot = np.eye(3)[None]
        trans = np.zeros((1, 3))
        axes: list[np.ndarray] = []
        lins: list[np.ndarray] = []
        origins: list[np.ndarray] = []
        for js in self.joints[:k]:
            n = len(js.translations)
            trans = (trans[:, None, :] + np.einsum("aij,kj->aki", rot, js.translations)).reshape(-1, 3)
            rot = np.einsum("aij,kjl->akil", rot, js.rotations).reshape(-1, 3, 3)
            axes = [np.repeat(a, n, axis=0) for a in axes] + [rot @ js.angular]
            lins = [np.repeat(a, n, axis=0) for a in lins] + [rot @ js.linear]
            origins = [np.repeat(a, n, axis=0) for a in origins] + [trans]
        return rot, trans, axes, lins, origins

    def iter_positions(self, *, scale: float = 1.0, shift: float | np.ndarray = 0.0) -> Iterator[np.ndarray]:
        """Stream ``scale * p + shift`` for every grid configuration, in chunks of about ``chunk_points``.

        The order of points within and across chunks is not the grid order; the
        multiset of points is the grid's.

        Yields:
            (N, 3) arrays.

        """
        _, (inner, _), (rot, trans, *_) = self._parts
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

    def iter_jacobian_columns(self) -> Iterator[np.ndarray]:
        """Stream the translational Jacobian of every configuration, in a chunk-wise frame.

        Each chunk's Jacobians are expressed in frame F of its configurations, a
        rotation of the root frame: quantities invariant under rotation (``J J^T``
        determinant, column norms) are those of Pinocchio's ``LOCAL_WORLD_ALIGNED``
        Jacobian.

        Yields:
            (N, m, 3) arrays: N configurations, m columns.

        """
        k, (inner_pts, inner_cols), (rot, trans, axes, lins, origins) = self._parts
        n_in = len(inner_pts)
        m = self.chain.dof
        if k == 0:
            yield inner_cols
            return
        # Outer axes, linear parts and origins in frame F: R^T (x) and R^T (o - t).
        rt = np.transpose(rot, (0, 2, 1))
        ax_f = np.stack([np.einsum("aij,aj->ai", rt, a) for a in axes], axis=1)  # (M, k, 3)
        lin_f = np.stack([np.einsum("aij,aj->ai", rt, a) for a in lins], axis=1)
        org_f = np.stack([np.einsum("aij,aj->ai", rt, o - trans) for o in origins], axis=1)
        per = max(1, self.chunk_points // n_in)
        for start in range(0, len(rot), per):
            sl = slice(start, start + per)
            b = len(ax_f[sl])
            out = np.empty((b, n_in, m, 3))
            rel = inner_pts[None, :, None, :] - org_f[sl][:, None, :, :]  # (b, n_in, k, 3)
            out[:, :, :k, :] = lin_f[sl][:, None] + np.cross(ax_f[sl][:, None], rel)
            out[:, :, k:, :] = inner_cols[None]
            yield out.reshape(b * n_in, m, 3)


def manipulability(cols: np.ndarray) -> np.ndarray:
    """``sqrt(det(J J^T))`` of a stack of 3 x m Jacobians given as columns (N, m, 3).

    Evaluated by the Cauchy-Binet formula, ``det(J J^T) = sum over column
    triples S of det(J_S)^2``: a sum of non-negative terms, each a triple
    product. Unlike expanding ``det`` of the Gram matrix, it has no cancellation
    near singular configurations, where ``sqrt`` would amplify rounding to
    ~1e-9. Chains with fewer than three joints have ``det(J J^T) = 0``.
    """
    cols = np.asarray(cols)
    n, m, _ = cols.shape
    if m < 3:
        return np.zeros(n)
    x, y, z = (np.ascontiguousarray(cols[:, :, i].T) for i in range(3))  # (m, N) each
    total = np.zeros(n)
    for b, c in itertools.combinations(range(1, m), 2):
        # cross(col_b, col_c), then its dot with every earlier column a < b
        cx = y[b] * z[c] - z[b] * y[c]
        cy = z[b] * x[c] - x[b] * z[c]
        cz = x[b] * y[c] - y[b] * x[c]
        for a in range(b):
            d = x[a] * cx + y[a] * cy + z[a] * cz
            total += d * d
    return np.sqrt(total)
