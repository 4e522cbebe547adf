"""Potential-dexterity report of any hand URDF: every tip's chain, its metrics, thumb overlaps.

For each tip frame the chain is the path of actuated joints from the URDF's root
to the tip (fixed joints are merged by Pinocchio; a joint shared by several tips,
such as a wrist, belongs to each of their chains and each chain samples its own
grid). Every sampled joint of a chain is sampled over its range, none is held,
and the metrics are those of :mod:`hand_design.metrics`: global manipulability
``W`` (mean ``sqrt(det(J J^T))``, J the 3 x n translational Jacobian with respect
to the sampled joints, in the root frame's orientation), the workspace voxels
``floor(p / voxel_size + eps)`` in the root frame, and the distal sensitivity
``s`` (mean norm of the Jacobian column of the joint that drives the chain's last
joint). Lengths are in the URDF's units.

Joint kinds:

- revolute and prismatic joints are sampled over their URDF limits, or over a
  range given by the caller (radians, or URDF length units for prismatic joints,
  which are sampled with their own ``linear_step``);
- continuous joints have no limits and need a range;
- mimic joints (``<mimic joint= multiplier= offset=>``) are not sampled: their
  value is ``multiplier * master + offset``, resolved through chains of mimics,
  and their Jacobian column adds ``multiplier`` times their own motion to the
  master's column. The tags are parsed here, because Pinocchio 4.1's own mimic
  support refuses mimics of mimics and mimics involving continuous joints.

Chains without mimic joints run on the batched engine of
:mod:`hand_design.kinematics`; chains with mimic joints are composed
configuration by configuration, in vectorised chunks, by
:class:`CoupledChainKinematics`. ``engine="reference"`` calls Pinocchio once per
configuration for every chain.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import os
import sys
import xml.etree.ElementTree as ET
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from .exceptions import (
    InvalidJointRangeError,
    InvalidParameterError,
    JointStepDivisionError,
    MimicJointRangeError,
    MissingJointRangeError,
    MissingLinearStepError,
    StepDivisionError,
    UnknownJointError,
    URDFFileError,
    URDFMimicError,
    URDFParseError,
)
from .grid import MAX_CONFIGURATIONS, JointGrid, check_grid_size, check_step, sample_count, sample_range
from .kinematics import _joint_configuration, joint_samples, manipulability
from .metrics import ChainMetrics, MetricSettings, evaluate_chain_grid
from .model import Chain, ChainStructureError, HandModel
from .urdf import validate_urdf
from .voxels import VOXEL_EPS, VoxelSet, pack, voxel_indices

#: Configurations per chunk of the coupled (mimic) kinematics.
COUPLED_CHUNK = 2**15
#: Configurations per block of the per-configuration Pinocchio engine.
REFERENCE_BLOCK = 2**12

_PRISMATIC = ("JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned")


# --------------------------------------------------------------------------- URDF text


def read_urdf(source: str | os.PathLike[str]) -> str:
    """Return URDF text: ``source`` itself if it is a ``str``, the file's text if it is a path.

    Raises:
        URDFFileError: The file cannot be read or is not UTF-8.

    """
    if isinstance(source, str):
        return source
    try:
        return Path(source).read_text(encoding="utf-8")
    except OSError as exc:
        raise URDFFileError(source, exc.strerror or str(exc)) from exc
    except UnicodeDecodeError as exc:
        raise URDFFileError(source, f"not UTF-8 text ({exc.reason} at byte {exc.start})") from exc


def parse_urdf_xml(text: str) -> ET.Element:
    """Parse URDF text and return its ``<robot>`` element.

    Raises:
        URDFParseError: The text is not well-formed XML, or its root is not ``<robot>``.

    """
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise URDFParseError(f"the URDF is not well-formed XML: {exc}") from None
    if root.tag != "robot":
        raise URDFParseError(f"the URDF's root element is <{root.tag}>, not <robot>")
    return root


# --------------------------------------------------------------------------- mimic joints


@dataclass(frozen=True)
class Mimic:
    """A URDF mimic joint: ``value = multiplier * value(master) + offset``.

    Attributes:
        joint: The mimic joint.
        master: The joint it follows (possibly a mimic joint itself).
        multiplier: The URDF multiplier (default 1).
        offset: The URDF offset (default 0).

    """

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
        raise URDFMimicError(joint, f"{attribute} {raw!r} is not a number") from None
    if not math.isfinite(value):
        raise URDFMimicError(joint, f"{attribute} {raw!r} is not finite")
    return value


def parse_mimics(robot: ET.Element) -> dict[str, Mimic]:
    """The mimic joints of a ``<robot>`` element, ``{joint: Mimic}``.

    Mimic tags of fixed joints are ignored (a fixed joint has no value).

    Raises:
        URDFMimicError: A mimic names no joint, an unknown or fixed joint, has a
            non-numeric multiplier or offset, or mimics form a cycle.

    """
    types = {j.get("name", ""): j.get("type", "") for j in robot.findall("joint")}
    out: dict[str, Mimic] = {}
    for j in robot.findall("joint"):
        name, tag = j.get("name", ""), j.find("mimic")
        if tag is None or types.get(name) == "fixed":
            continue
        master = tag.get("joint")
        if not master:
            raise URDFMimicError(name, "the <mimic> tag names no joint")
        if master not in types:
            raise URDFMimicError(name, f"mimics {master!r}, which is not a joint of the URDF")
        if types[master] == "fixed":
            raise URDFMimicError(name, f"mimics {master!r}, a fixed joint")
        out[name] = Mimic(
            name, master, _mimic_number(name, tag, "multiplier", 1.0), _mimic_number(name, tag, "offset", 0.0)
        )
    for name in out:
        resolve_mimic(out, name)  # raises on cycles
    return out


def resolve_mimic(mimics: Mapping[str, Mimic], joint: str) -> tuple[str, float, float]:
    """The independent joint driving ``joint``, and ``(scale, offset)`` with ``q_joint = scale * q_driver + offset``.

    A joint that is no mimic drives itself: ``(joint, 1.0, 0.0)``.

    Raises:
        URDFMimicError: The mimics form a cycle.

    """
    scale, offset, seen = 1.0, 0.0, [joint]
    current = joint
    while current in mimics:
        m = mimics[current]
        offset += scale * m.offset
        scale *= m.multiplier
        current = m.master
        if current in seen:
            cycle = " -> ".join([*seen[seen.index(current) :], current])
            raise URDFMimicError(joint, f"mimic joints form a cycle ({cycle})")
        seen.append(current)
    return current, scale, offset


# --------------------------------------------------------------------------- chains


@dataclass(frozen=True)
class URDFChain:
    """The chain of one tip frame: joints on the path, sampled joints, couplings and ranges.

    Path joint ``i`` has value ``scale[i] * q[axis[i]] + offset[i]``, ``q`` the
    values of the sampled joints (the grid axes).

    Attributes:
        tip: Tip frame name.
        tip_frame_id: Its Pinocchio frame id.
        path: Pinocchio joint ids from the root to the tip.
        path_names: Their names.
        joint_ids: Pinocchio ids of the sampled joints, in grid order (order of
            first appearance along the path; a mimic's master may lie off the path).
        joints: Their names.
        kinds: ``"revolute"``, ``"continuous"`` or ``"prismatic"`` per sampled joint.
        axis: Per path joint, the index of its driving sampled joint.
        scale: Per path joint, ``d q_path / d q_driver``.
        offset: Per path joint, the offset of its value.
        lower: Lower end of each sampled joint's range [rad or length].
        upper: Upper end of each sampled joint's range [rad or length].
        chain: The path as a :class:`~hand_design.model.Chain` with these ranges
            (used as is when the chain has no mimic joint).

    """

    tip: str
    tip_frame_id: int
    path: tuple[int, ...]
    path_names: tuple[str, ...]
    joint_ids: tuple[int, ...]
    joints: tuple[str, ...]
    kinds: tuple[str, ...]
    axis: tuple[int, ...]
    scale: tuple[float, ...]
    offset: tuple[float, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    chain: Chain = field(repr=False)

    @property
    def dof(self) -> int:
        """Number of sampled joints."""
        return len(self.joints)

    @property
    def coupled(self) -> bool:
        """Whether some path joint is a mimic joint."""
        return self.axis != tuple(range(len(self.path))) or any(
            s != 1.0 or o != 0.0 for s, o in zip(self.scale, self.offset)
        )

    @property
    def distal(self) -> int:
        """Grid axis of the joint that drives the last joint of the path (the sensitivity column)."""
        return self.axis[-1]

    @property
    def first_joint_invariant(self) -> bool:
        """Whether the first sampled joint drives the first path joint only.

        Then it moves everything after it rigidly: ``w(q)`` and column norms do
        not depend on it.
        """
        return self.axis.count(0) == 1

    def mimic(self) -> dict[str, tuple[str, float, float]]:
        """``{mimic path joint: (driving joint, scale, offset)}``."""
        return {
            name: (self.joints[a], s, o)
            for name, j, a, s, o in zip(self.path_names, self.path, self.axis, self.scale, self.offset)
            if self.joint_ids[a] != j
        }


def _joint_kind(jmodel) -> str:
    name = jmodel.shortname()
    if name in _PRISMATIC:
        return "prismatic"
    return "continuous" if jmodel.nq == 2 else "revolute"


def _check_range(joint: str, value: Any) -> tuple[float, float]:
    try:
        lo_raw, hi_raw = value
        lo, hi = float(lo_raw), float(hi_raw)
    except (TypeError, ValueError):
        raise InvalidParameterError(
            f"range of joint {joint!r} must be a pair (lower, upper) of numbers, not {value!r}"
        ) from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
        raise InvalidJointRangeError(joint, lo, hi)
    return lo, hi


class URDFHand:
    """A URDF loaded for evaluation: its Pinocchio model, mimic joints and one chain per tip.

    Args:
        urdf: URDF text, or the path of a URDF file.
        tips: Tip frame names (repeats are dropped).
        ranges: ``{joint: (lower, upper)}`` overriding URDF limits [rad, or URDF
            length units for prismatic joints]; needed for continuous joints.

    Raises:
        URDFFileError: The file cannot be read.
        URDFParseError: The text is not XML, or not a ``<robot>``.
        URDFValidationError: yourdfpy or Pinocchio refuses the URDF.
        URDFMimicError: A mimic tag is invalid.
        FrameNotFoundError: A tip is not a frame of the model.
        ChainStructureError: A tip has no actuated joint (:class:`NoActuatedJointError`)
            or a joint of more than one degree of freedom on its path.
        UnknownJointError: A range names a joint that is not a sampled joint of the model.
        MimicJointRangeError: A range names a mimic joint.
        InvalidJointRangeError: A range is reversed or not finite.
        MissingJointRangeError: A sampled joint of some chain has no finite limits and no range.

    """

    def __init__(
        self,
        urdf: str | os.PathLike[str],
        tips: Sequence[str],
        *,
        ranges: Mapping[str, tuple[float, float]] | None = None,
    ) -> None:
        text = read_urdf(urdf)
        robot = parse_urdf_xml(text)
        self.mimics = parse_mimics(robot)
        validate_urdf(text)
        self.urdf = text
        names = list(dict.fromkeys(tips))
        if not names:
            raise InvalidParameterError("at least one tip frame is needed")
        self.hand = HandModel(text, {t: t for t in names})
        self.model = self.hand.model
        self.ranges = self._check_ranges(ranges or {})
        self.chains: dict[str, URDFChain] = {}
        missing: list[str] = []
        for t in names:
            self.chains[t] = self._make_chain(self.hand.chain(t), missing)
        if missing:
            raise MissingJointRangeError(list(dict.fromkeys(missing)))

    def sampled_joints(self) -> tuple[str, ...]:
        """Names of the joints that can be sampled (and take a range): one-DoF joints that are no mimic."""
        m = self.model
        return tuple(m.names[j] for j in range(1, m.njoints) if m.joints[j].nv == 1 and m.names[j] not in self.mimics)

    def _check_ranges(self, ranges: Mapping[str, object]) -> dict[str, tuple[float, float]]:
        valid = self.sampled_joints()
        out = {}
        for name, value in ranges.items():
            if name in self.mimics:
                raise MimicJointRangeError(name, resolve_mimic(self.mimics, name)[0])
            if name not in valid:
                raise UnknownJointError(name, valid)
            out[name] = _check_range(name, value)
        return out

    def _make_chain(self, chain: Chain, missing: list[str]) -> URDFChain:
        model = self.model
        drivers: list[int] = []
        axis, scale, offset = [], [], []
        for j in chain.joint_ids:
            name, s, o = resolve_mimic(self.mimics, model.names[j])
            d = int(model.getJointId(name))
            if d >= model.njoints or model.joints[d].nv != 1:
                raise ChainStructureError(
                    f"chain {chain.name!r}: joint {model.names[j]!r} mimics {name!r}, which is not a one-DoF joint"
                )
            if d not in drivers:
                drivers.append(d)
            axis.append(drivers.index(d))
            scale.append(float(s))
            offset.append(float(o))
        lower, upper = [], []
        for d in drivers:
            name = model.names[d]
            if name in self.ranges:
                lo, hi = self.ranges[name]
            else:
                jm = model.joints[d]
                lo, hi = float(model.lowerPositionLimit[jm.idx_q]), float(model.upperPositionLimit[jm.idx_q])
                if jm.nq != 1 or not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
                    missing.append(name)
            lower.append(lo)
            upper.append(hi)
        plain = tuple(axis) == tuple(range(len(axis)))
        c = replace(chain, lower=tuple(lower), upper=tuple(upper)) if plain else chain
        return URDFChain(
            tip=chain.tip_frame,
            tip_frame_id=chain.tip_frame_id,
            path=chain.joint_ids,
            path_names=chain.joint_names,
            joint_ids=tuple(drivers),
            joints=tuple(model.names[d] for d in drivers),
            kinds=tuple(_joint_kind(model.joints[d]) for d in drivers),
            axis=tuple(axis),
            scale=tuple(scale),
            offset=tuple(offset),
            lower=tuple(lower),
            upper=tuple(upper),
            chain=c,
        )

    # ------------------------------------------------------------------ grids
    def grid(
        self,
        tip: str,
        step: float,
        *,
        linear_step: float | None = None,
        fit_step: bool = False,
        max_configurations: int = MAX_CONFIGURATIONS,
    ) -> JointGrid:
        """The joint grid of ``tip``'s chain: each sampled joint from its lower to its upper end.

        Args:
            tip: Tip frame name.
            step: Step of revolute and continuous joints [rad].
            linear_step: Step of prismatic joints [URDF length units].
            fit_step: Where a step does not divide a range, sample the range evenly
                with the largest step below it that does (otherwise raise).
            max_configurations: Largest grid accepted.

        Raises:
            InvalidStepError: A step is not finite and > 0.
            MissingLinearStepError: The chain has a prismatic joint and ``linear_step`` is None.
            JointStepDivisionError: A step does not divide a range and ``fit_step`` is False.
            GridTooLargeError: The grid exceeds ``max_configurations``.

        """
        c = self.chains[tip]
        step = check_step(step)
        steps = []
        for name, kind in zip(c.joints, c.kinds):
            if kind != "prismatic":
                steps.append(step)
            elif linear_step is None:
                raise MissingLinearStepError(name)
            else:
                steps.append(check_step(linear_step, "linear step"))
        counts = [
            _count(name, lo, hi, st, fit_step, kind)
            for name, lo, hi, st, kind in zip(c.joints, c.lower, c.upper, steps, c.kinds)
        ]
        check_grid_size(counts, max_configurations)
        values = []
        for name, lo, hi, st, n in zip(c.joints, c.lower, c.upper, steps, counts):
            try:
                values.append(sample_range(lo, hi, st, joint=name))
            except StepDivisionError:
                v = np.linspace(lo, hi, n)
                v.setflags(write=False)
                values.append(v)
        return JointGrid(tuple(values))

    def kinematics(self, tip: str, grid: JointGrid) -> CoupledChainKinematics:
        """Pointwise and chunked kinematics of ``tip``'s chain on ``grid`` (any chain, coupled or not)."""
        return CoupledChainKinematics(self.model, self.chains[tip], grid)

    def evaluate(self, tip: str, grid: JointGrid, settings: MetricSettings, *, step: float) -> ChainMetrics:
        """Metrics of ``tip``'s chain over ``grid``.

        Args:
            tip: Tip frame name.
            grid: Its joint grid (see :meth:`grid`).
            settings: Voxel size, eps, engine and first-joint invariance.
            step: Joint step [rad] to record in the result.

        """
        c = self.chains[tip]
        if settings.engine == "reference":
            w, s, voxels = _evaluate_pinocchio(self.model, c, grid, settings)
        elif not c.coupled:
            return evaluate_chain_grid(self.model, c.chain, grid, settings, step=step)
        else:
            w, s, voxels = _evaluate_coupled(self.model, c, grid, settings)
        return ChainMetrics(
            chain=tip,
            lengths=(),
            joint_step=step,
            n_configurations=grid.size,
            manipulability=w,
            sensitivity=s,
            voxels=voxels,
        )


def _count(name: str, lo: float, hi: float, step: float, fit: bool, kind: str) -> int:
    try:
        return sample_count(lo, hi, step, joint=name)
    except StepDivisionError as exc:
        if not fit:
            if kind == "prismatic":
                raise InvalidParameterError(
                    f"linear step {step:g} does not divide the range of prismatic joint {name!r} "
                    f"[{lo:g}, {hi:g}] (span {hi - lo:g}); use a step that divides it, pass --range, "
                    "or --fit-step (fit_step=True)"
                ) from None
            raise JointStepDivisionError(exc.joint, exc.lower_deg, exc.upper_deg, exc.step_deg) from None
        return math.ceil((hi - lo) / step) + 1


# --------------------------------------------------------------------------- kinematics


class CoupledChainKinematics:
    """Fingertip positions and Jacobians of a chain whose joints may be coupled (mimic joints).

    Each path joint's placements are sampled by Pinocchio at ``scale * q + offset``
    for every sample ``q`` of its driving grid axis; a configuration's placement is
    the sequential product along the path, as in
    :meth:`hand_design.kinematics.ChainKinematics.forward`. Configurations are
    evaluated in chunks of the full Cartesian product: correct for any coupling,
    slower than the batched engine's split composition.

    Args:
        model: The Pinocchio model.
        chain: The chain.
        grid: One sample array per sampled joint of the chain.
        chunk_points: Configurations per chunk.

    """

    def __init__(self, model, chain: URDFChain, grid: JointGrid, *, chunk_points: int = COUPLED_CHUNK) -> None:
        if len(grid.values) != chain.dof:
            raise ValueError(f"grid has {len(grid.values)} joints, chain {chain.tip!r} samples {chain.dof}")
        self.chain = chain
        self.grid = grid
        self.chunk_points = int(chunk_points)
        self.joints = tuple(
            joint_samples(model, j, s * grid.values[a] + o)
            for j, a, s, o in zip(chain.path, chain.axis, chain.scale, chain.offset)
        )
        self.tip = np.array(model.frames[chain.tip_frame_id].placement.translation, dtype=np.float64)

    def forward(self, indices: np.ndarray, *, jacobian: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
        """Tip positions and translational Jacobians at grid multi-indices.

        Args:
            indices: (B, n) integer multi-indices into the grid (n sampled joints).
            jacobian: Also compute the Jacobians.

        Returns:
            positions (B, 3) in the root frame, and Jacobians (B, 3, n) with
            respect to the sampled joints, in the root frame's orientation
            (Pinocchio ``LOCAL_WORLD_ALIGNED``), or None without ``jacobian``.

        """
        indices = np.asarray(indices)
        b = len(indices)
        rot = np.broadcast_to(np.eye(3), (b, 3, 3))
        trans = np.zeros((b, 3))
        frames = []
        for js, a in zip(self.joints, self.chain.axis):
            k = indices[:, a]
            trans = trans + np.einsum("bij,bj->bi", rot, js.translations[k])
            rot = rot @ js.rotations[k]
            if jacobian:
                frames.append((rot @ js.angular, rot @ js.linear, trans))
        pos = trans + rot @ self.tip
        if not jacobian:
            return pos, None
        jac = np.zeros((b, 3, self.chain.dof))
        for (ax, lin, origin), a, s in zip(frames, self.chain.axis, self.chain.scale):
            jac[:, :, a] += s * (lin + np.cross(ax, pos - origin))
        return pos, jac

    def iter_forward(
        self, shape: Sequence[int] | None = None, *, jacobian: bool = True
    ) -> Iterator[tuple[np.ndarray, np.ndarray | None]]:
        """:meth:`forward` over every configuration of a leading sub-grid, in C order and in chunks.

        Args:
            shape: Sub-grid shape, at most the grid's per axis (the first
                ``shape[i]`` samples of axis ``i``); the whole grid when None.
            jacobian: Also compute the Jacobians.

        """
        shape = tuple(self.grid.shape if shape is None else shape)
        size = math.prod(shape)
        for start in range(0, size, self.chunk_points):
            flat = np.arange(start, min(size, start + self.chunk_points))
            yield self.forward(np.stack(np.unravel_index(flat, shape), axis=1), jacobian=jacobian)


def iter_pinocchio(model, chain: URDFChain, grid: JointGrid) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """``(positions (B, 3), Jacobians (B, 3, n))`` blocks from Pinocchio, one call per configuration, in C order.

    Mimic joints get ``scale * q + offset`` in the configuration, and their
    Jacobian column, times ``scale``, is added to their driver's.
    """
    import pinocchio as pin

    data = model.createData()
    q = pin.neutral(model)
    jms = [model.joints[j] for j in chain.path]
    idx_v = [int(jm.idx_v) for jm in jms]
    mix = np.zeros((len(chain.path), chain.dof))  # path columns -> sampled-joint columns
    for i, (a, s) in enumerate(zip(chain.axis, chain.scale)):
        mix[i, a] = s
    fid = chain.tip_frame_id
    configs = itertools.product(*grid.values)
    done = 0
    while done < grid.size:
        b = min(REFERENCE_BLOCK, grid.size - done)
        pos = np.empty((b, 3))
        jac = np.empty((b, 3, chain.dof))
        for r, values in enumerate(itertools.islice(configs, b)):
            for jm, a, s, o in zip(jms, chain.axis, chain.scale, chain.offset):
                _joint_configuration(jm, q, s * float(values[a]) + o)
            pin.framesForwardKinematics(model, data, q)
            j6 = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
            pos[r] = data.oMf[fid].translation
            jac[r] = j6[:3, idx_v] @ mix
        done += b
        yield pos, jac


def _voxel_keys(pos: np.ndarray, settings: MetricSettings) -> np.ndarray:
    return np.unique(pack(voxel_indices(pos, settings.voxel_size, settings.eps)))


def _distal_norms(jac: np.ndarray, distal: int) -> np.ndarray:
    return np.sqrt((jac[:, :, distal] ** 2).sum(axis=1))


def _evaluate_coupled(
    model, chain: URDFChain, grid: JointGrid, settings: MetricSettings
) -> tuple[float, float, VoxelSet]:
    kin = CoupledChainKinematics(model, chain, grid)
    reduced = settings.first_joint_invariance and chain.first_joint_invariant and grid.shape[0] > 1
    keys = []
    w_sum = s_sum = 0.0
    for pos, jac in kin.iter_forward(jacobian=not reduced):
        keys.append(_voxel_keys(pos, settings))
        if jac is not None:
            w_sum += float(manipulability(np.transpose(jac, (0, 2, 1))).sum())
            s_sum += float(_distal_norms(jac, chain.distal).sum())
    n = grid.size
    if reduced:
        shape = (1, *grid.shape[1:])
        n = math.prod(shape)
        for _, jac in kin.iter_forward(shape):
            assert jac is not None
            w_sum += float(manipulability(np.transpose(jac, (0, 2, 1))).sum())
            s_sum += float(_distal_norms(jac, chain.distal).sum())
    voxels = VoxelSet(np.unique(np.concatenate(keys)), settings.voxel_size)
    return w_sum / n, s_sum / n, voxels


def _evaluate_pinocchio(
    model, chain: URDFChain, grid: JointGrid, settings: MetricSettings
) -> tuple[float, float, VoxelSet]:
    keys = []
    w_sum = s_sum = 0.0
    for pos, jac in iter_pinocchio(model, chain, grid):
        keys.append(_voxel_keys(pos, settings))
        w_sum += float(manipulability(np.transpose(jac, (0, 2, 1))).sum())
        s_sum += float(_distal_norms(jac, chain.distal).sum())
    voxels = VoxelSet(np.unique(np.concatenate(keys)), settings.voxel_size)
    return w_sum / grid.size, s_sum / grid.size, voxels


# --------------------------------------------------------------------------- report


def _rounded(x: float) -> float:
    return float(f"{x:.12g}")


@dataclass(frozen=True)
class URDFReport:
    """Potential-dexterity metrics of the chains of a URDF.

    Attributes:
        chains: ``{tip frame: metrics}``; voxels in the URDF's root frame, lengths
            in its units, ``lengths`` empty.
        thumb: The thumb's tip frame, or None.
        overlaps: ``{tip: |V_thumb ∩ V_tip| voxel_size^3}`` for every tip but the
            thumb; empty without a thumb.
        joints: ``{tip: sampled joint names, in grid order}``.
        kinds: ``{tip: "revolute" | "continuous" | "prismatic" per sampled joint}``.
        ranges: ``{tip: ((lower, upper) per sampled joint)}`` [rad, or length for prismatic].
        samples: ``{tip: number of samples per sampled joint}``.
        mimic: ``{tip: {mimic joint on the path: (driving joint, scale, offset)}}``.
        step: Joint step [rad].
        linear_step: Prismatic joint step [length], or None.
        voxel_size: Voxel edge [length].
        engine: ``"batched"`` or ``"reference"``.

    """

    chains: dict[str, ChainMetrics]
    thumb: str | None
    overlaps: dict[str, float]
    joints: dict[str, tuple[str, ...]]
    kinds: dict[str, tuple[str, ...]] = field(default_factory=dict)
    ranges: dict[str, tuple[tuple[float, float], ...]] = field(default_factory=dict)
    samples: dict[str, tuple[int, ...]] = field(default_factory=dict)
    mimic: dict[str, dict[str, tuple[str, float, float]]] = field(default_factory=dict)
    step: float = math.radians(10)
    linear_step: float | None = None
    voxel_size: float = 0.05
    engine: str = "batched"

    def as_dict(self) -> dict:
        """JSON-ready data.

        Returns:
            ``{"thumb", "joint_step_deg", "linear_step", "voxel_size", "engine", "tips"}``;
            ``tips`` maps each tip to ``joints``, ``joint_types``, ``ranges`` (degrees
            for revolute and continuous joints, URDF units for prismatic ones),
            ``samples``, ``mimic``, ``configurations``, ``manipulability``,
            ``voxels`` (count), ``volume``, ``sensitivity`` and, for every tip but
            the thumb when there is one, ``overlap``.

        """
        tips: dict[str, dict] = {}
        for tip, m in self.chains.items():
            kinds = self.kinds.get(tip, ("revolute",) * len(self.joints[tip]))
            ranges = [
                [lo, hi] if kind == "prismatic" else [_rounded(math.degrees(lo)), _rounded(math.degrees(hi))]
                for (lo, hi), kind in zip(self.ranges.get(tip, ()), kinds)
            ]
            entry: dict[str, object] = {
                "joints": list(self.joints[tip]),
                "joint_types": list(kinds),
                "ranges": ranges,
                "samples": list(self.samples.get(tip, ())),
                "mimic": {
                    j: {"joint": d, "multiplier": s, "offset": o} for j, (d, s, o) in self.mimic.get(tip, {}).items()
                },
                "configurations": m.n_configurations,
                "manipulability": m.manipulability,
                "voxels": m.voxels.count,
                "volume": m.volume,
                "sensitivity": m.sensitivity,
            }
            if tip in self.overlaps:
                entry["overlap"] = self.overlaps[tip]
            tips[tip] = entry
        return {
            "thumb": self.thumb,
            "joint_step_deg": _rounded(math.degrees(self.step)),
            "linear_step": self.linear_step,
            "voxel_size": self.voxel_size,
            "engine": self.engine,
            "tips": tips,
        }

    def table(self) -> str:
        """A plain-text table of the report (one row per tip, then each tip's joints)."""
        d = self.as_dict()
        thumb = f", thumb {self.thumb}" if self.thumb else ""
        lines = [f"joint step {d['joint_step_deg']:g} deg, voxel size {self.voxel_size:g}, engine {self.engine}{thumb}"]
        width = max(8, *(len(t) for t in d["tips"])) + 2
        lines.append(
            f"{'tip':<{width}}{'joints':>7}{'configs':>11}{'W':>14}{'voxels':>8}{'volume':>13}{'s':>10}{'overlap':>13}"
        )
        for tip, e in d["tips"].items():
            ovr = f"{e['overlap']:13.6g}" if "overlap" in e else f"{'':13}"
            lines.append(
                f"{tip:<{width}}{len(e['joints']):>7}{e['configurations']:>11}{e['manipulability']:>14.6g}"
                f"{e['voxels']:>8}{e['volume']:>13.6g}{e['sensitivity']:>10.5g}{ovr}"
            )
        for tip, e in d["tips"].items():
            parts = []
            for name, kind, (lo, hi), n in zip(e["joints"], e["joint_types"], e["ranges"], e["samples"]):
                unit = "" if kind == "prismatic" else " deg"
                parts.append(f"{name} [{lo:g}, {hi:g}]{unit} x{n}")
            for j, c in e["mimic"].items():
                parts.append(f"{j} = {c['multiplier']:g} * {c['joint']} + {c['offset']:g}")
            lines.append(f"{tip}: " + ", ".join(parts))
        return "\n".join(line.rstrip() for line in lines) + "\n"


def evaluate_urdf(
    urdf: str | os.PathLike[str],
    tips: Sequence[str],
    *,
    thumb: str | None = None,
    step: float,
    voxel_size: float = 0.05,
    eps: float = VOXEL_EPS,
    ranges: Mapping[str, tuple[float, float]] | None = None,
    engine: str = "batched",
    linear_step: float | None = None,
    fit_step: bool = False,
    max_configurations: int = MAX_CONFIGURATIONS,
) -> URDFReport:
    """Evaluate the chain of every tip frame of a URDF, and the thumb's overlap with each other tip.

    Args:
        urdf: URDF text (a ``str``), or the path of a URDF file (a path object).
        tips: Tip frame names; each tip's chain is evaluated on its own grid.
        thumb: The thumb's tip frame (evaluated too if not among ``tips``); None for no overlaps.
        step: Joint step of revolute and continuous joints [rad].
        voxel_size: Voxel edge [URDF length units].
        eps: Voxel face tolerance.
        ranges: ``{joint: (lower, upper)}`` overriding the URDF limits [rad, or
            URDF units for prismatic joints]; continuous joints need one.
        engine: ``"batched"`` or ``"reference"`` (Pinocchio per configuration).
        linear_step: Joint step of prismatic joints [URDF units]; needed when a chain has one.
        fit_step: Where a step does not divide a joint's range, sample it evenly with
            the largest step below ``step`` that does, instead of raising.
        max_configurations: Largest grid of any chain.

    Returns:
        The report.

    Raises:
        HandDesignError: On bad input; see :class:`URDFHand` and :meth:`URDFHand.grid`
            for the subclasses (plus :class:`InvalidStepError`,
            :class:`~hand_design.exceptions.InvalidVoxelSizeError` and
            :class:`~hand_design.exceptions.UnknownChoiceError` for the engine).

    """
    step = check_step(step)
    if linear_step is not None:
        linear_step = check_step(linear_step, "linear step")
    settings = MetricSettings(
        thumb_step=step,
        finger_step=step,
        voxel_size=voxel_size,
        eps=eps,
        engine=engine,
        max_configurations=max_configurations,
    )
    if isinstance(tips, str):
        tips = [tips]
    names = list(dict.fromkeys(tips))
    if not names:
        raise InvalidParameterError("at least one tip frame is needed")
    if thumb is not None and thumb not in names:
        names.append(thumb)
    hand = URDFHand(urdf, names, ranges=ranges)
    grids = {
        t: hand.grid(t, step, linear_step=linear_step, fit_step=fit_step, max_configurations=max_configurations)
        for t in names
    }
    chains = {t: hand.evaluate(t, grids[t], settings, step=step) for t in names}
    overlaps: dict[str, float] = {}
    if thumb is not None:
        v = chains[thumb]
        overlaps = {
            t: v.voxels.intersection_count(chains[t].voxels) * settings.voxel_size**3 for t in names if t != thumb
        }
    return URDFReport(
        chains=chains,
        thumb=thumb,
        overlaps=overlaps,
        joints={t: hand.chains[t].joints for t in names},
        kinds={t: hand.chains[t].kinds for t in names},
        ranges={t: tuple(zip(hand.chains[t].lower, hand.chains[t].upper)) for t in names},
        samples={t: grids[t].shape for t in names},
        mimic={t: hand.chains[t].mimic() for t in names},
        step=step,
        linear_step=linear_step,
        voxel_size=settings.voxel_size,
        engine=settings.engine,
    )


# --------------------------------------------------------------------------- command line


def _number(text: str, what: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise InvalidParameterError(f"{what} {text!r} is not a number") from None


def _ranges_from_args(hand_ranges: Sequence[Sequence[str]], prismatic: frozenset[str]) -> dict[str, tuple]:
    out: dict[str, tuple[float, float]] = {}
    for joint, lo_text, hi_text in hand_ranges:
        if joint in out:
            raise InvalidParameterError(f"--range given twice for joint {joint!r}")
        lo, hi = _number(lo_text, f"--range {joint} lower end"), _number(hi_text, f"--range {joint} upper end")
        out[joint] = (lo, hi) if joint in prismatic else (math.radians(lo), math.radians(hi))
    return out


def _prismatic_joints(text: str) -> frozenset[str]:
    try:
        robot = ET.fromstring(text)
    except ET.ParseError:
        return frozenset()  # evaluate_urdf reports it
    return frozenset(j.get("name", "") for j in robot.findall("joint") if j.get("type") == "prismatic")


def run_command(args: argparse.Namespace) -> int:
    """Handler of ``evaluate-urdf``: print the report as a table or JSON; return 0.

    Raises:
        HandDesignError: On bad input (the CLI prints one line and exits 2).

    """
    text = read_urdf(Path(args.file))
    step_deg = check_step(_number(args.step, "--step"), "joint step (--step, degrees)")
    voxel = _number(args.voxel, "--voxel")
    linear = None if args.linear_step is None else _number(args.linear_step, "--linear-step")
    report = evaluate_urdf(
        text,
        args.tips,
        thumb=args.thumb,
        step=math.radians(step_deg),
        voxel_size=voxel,
        ranges=_ranges_from_args(args.ranges or [], _prismatic_joints(text)),
        engine=args.engine,
        linear_step=linear,
        fit_step=args.fit_step,
    )
    if args.json:
        sys.stdout.write(json.dumps(report.as_dict(), indent=2) + "\n")
    else:
        sys.stdout.write(report.table())
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``evaluate-urdf`` command to an argparse subparsers object.

    ``evaluate-urdf FILE --tip FRAME [--tip FRAME ...] [--thumb FRAME] [--step DEG]
    [--voxel SIZE] [--range JOINT LO HI ...] [--linear-step SIZE] [--fit-step]
    [--engine NAME] [--json]``; its handler is ``args.func``.
    """
    p = sub.add_parser(
        "evaluate-urdf",
        help="potential-dexterity metrics of the chains of any hand URDF",
        description="Evaluate the chain from the root to every tip frame of a URDF: global manipulability, "
        "workspace voxels and volume, distal sensitivity, and each tip's workspace overlap with the thumb. "
        "Every joint of a chain is sampled over its URDF limits (or --range); mimic joints follow their master.",
    )
    p.add_argument("file", metavar="FILE", help="URDF file")
    p.add_argument("--tip", dest="tips", action="append", required=True, metavar="FRAME", help="tip frame (repeatable)")
    p.add_argument("--thumb", metavar="FRAME", help="thumb tip frame: report every other tip's overlap with it")
    p.add_argument("--step", default="10", metavar="DEG", help="revolute joint step in degrees (default 10)")
    p.add_argument("--voxel", default="0.05", metavar="SIZE", help="voxel edge in URDF units (default 0.05)")
    p.add_argument(
        "--range",
        dest="ranges",
        nargs=3,
        action="append",
        metavar=("JOINT", "LO", "HI"),
        help="sample JOINT from LO to HI instead of its limits: degrees, or URDF units for a prismatic joint "
        "(repeatable; needed for continuous joints)",
    )
    p.add_argument("--linear-step", metavar="SIZE", help="prismatic joint step in URDF units")
    p.add_argument(
        "--fit-step",
        action="store_true",
        help="sample a range the step does not divide evenly, with the largest step below it that does",
    )
    p.add_argument(
        "--engine", default="batched", help="batched (default) or reference (Pinocchio per configuration; slow)"
    )
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(func=run_command)
