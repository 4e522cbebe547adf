"""A URDF loaded for evaluation (:class:`URDFHand`): its Pinocchio model, mimic joints, and one chain per tip.

:class:`URDFHand` reads and validates the URDF, builds each tip's
:class:`~hand_design.anyhand.URDFChain` with the caller's joint ranges, samples
its joint grid, and evaluates its metrics: on the batched engine of
:mod:`hand_design.kinematics` when the chain has no mimic joint, with
:class:`~hand_design.anyhand.CoupledChainKinematics` when it has, and with
Pinocchio per configuration for ``engine="reference"``.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import replace

import numpy as np

from ..exceptions import (
    InvalidParameterError,
    MimicJointRangeError,
    MissingJointRangeError,
    MissingLinearStepError,
    StepDivisionError,
    UnknownJointError,
)
from ..grid import MAX_CONFIGURATIONS, JointGrid, check_grid_size, check_step, sample_range
from ..metrics import ChainMetrics, MetricSettings, evaluate_chain_grid
from ..model import Chain, ChainStructureError, HandModel
from ..urdf import validate_urdf
from .chains import URDFChain, _check_range, _count, _joint_kind
from .coupled import CoupledChainKinematics, _evaluate_coupled, _evaluate_pinocchio
from .mimic import parse_mimics, resolve_mimic
from .source import parse_urdf_xml, read_urdf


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
