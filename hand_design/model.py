"""The Pinocchio model of a hand, with each chain's joints and fingertip frame.

Later code takes joint ids, configuration indices and frame ids from a
:class:`Chain`, never by looking names up itself.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from .exceptions import FrameNotFoundError, HandDesignError, UnknownChainError, URDFValidationError
from .params import CHAIN_NAMES, FINGER_NAMES, HandParameters


def _limit(model, joint: int, limits, unbounded: float) -> float:  # type: ignore[no-untyped-def]
    """A one-DoF joint's limit; a continuous joint (stored as cos, sin) has none: +-inf."""
    jm = model.joints[joint]
    return unbounded if jm.nq == 2 else float(limits[jm.idx_q])


class ChainStructureError(HandDesignError):
    """A chain from the model root to a tip frame cannot be evaluated."""


class NoActuatedJointError(ChainStructureError):
    """A tip frame hangs from the root through fixed joints only: its chain has no joint to sample."""

    def __init__(self, chain: str, frame: str) -> None:
        self.chain, self.frame = chain, frame
        super().__init__(f"chain {chain!r}: frame {frame!r} has no actuated joint between it and the root")


@dataclass(frozen=True)
class Chain:
    """One serial chain of the model, from the root to a tip frame.

    Attributes:
        name: Chain name, e.g. ``"thumb"``.
        tip_frame: Name of the fingertip frame.
        tip_frame_id: Pinocchio frame id of the fingertip.
        joint_ids: Pinocchio joint ids from the root to the tip.
        joint_names: Their names.
        idx_q: Index of each joint in the configuration vector.
        idx_v: Index of each joint in the velocity vector (Jacobian column).
        lower: Lower joint limits [rad] (-inf for a continuous joint).
        upper: Upper joint limits [rad] (+inf for a continuous joint).
        flexion: Whether each joint is a flexion/extension joint.
        distal: Position in the chain of the distal joint (the last by default).

    """

    name: str
    tip_frame: str
    tip_frame_id: int
    joint_ids: tuple[int, ...]
    joint_names: tuple[str, ...]
    idx_q: tuple[int, ...]
    idx_v: tuple[int, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    flexion: tuple[bool, ...]
    distal: int

    @property
    def dof(self) -> int:
        """Number of joints of the chain."""
        return len(self.joint_ids)


class HandModel:
    """Owns a Pinocchio model built from URDF text and its named chains.

    Args:
        urdf: URDF XML text.
        tips: ``{chain name: tip frame name}``.
        flexion: ``{chain name: flexion mask}``; every joint is a flexion joint
            where a chain is missing.

    """

    def __init__(
        self,
        urdf: str,
        tips: Mapping[str, str],
        flexion: Mapping[str, Sequence[bool]] | None = None,
    ) -> None:
        import pinocchio as pin

        try:
            self.model = pin.buildModelFromXML(urdf)
        except Exception as exc:
            raise URDFValidationError(f"Pinocchio cannot build the URDF: {exc}") from exc
        self.urdf = urdf
        flexion = dict(flexion or {})
        self.chains: dict[str, Chain] = {
            name: self._make_chain(name, frame, flexion.get(name)) for name, frame in tips.items()
        }

    @classmethod
    def from_parameters(
        cls,
        params: HandParameters | None = None,
        *,
        urdf: str | None = None,
        chains: tuple[str, ...] = CHAIN_NAMES,
    ) -> HandModel:
        """Build the hand of ``params`` (generated through Xacro unless ``urdf`` is given).

        Args:
            params: The hand parameters (reference design when None).
            urdf: URDF text to use instead of generating it.
            chains: The chains to build; with only the thumb or only the fingers,
                the generated URDF holds just those.

        """
        from .urdf import generate_urdf

        params = HandParameters() if params is None else params
        for name in chains:
            if name not in CHAIN_NAMES:
                raise UnknownChainError(name, CHAIN_NAMES)
        if urdf is None:
            urdf = generate_urdf(params, thumb="thumb" in chains, fingers=any(f in chains for f in FINGER_NAMES))
        text = urdf
        tips = {name: f"{name}_tip" for name in chains}
        flexion = {"thumb": params.thumb_flexion, **{f: params.finger_flexion for f in FINGER_NAMES}}
        return cls(text, tips, flexion)

    def frame_id(self, name: str) -> int:
        """Return the id of frame ``name``, or raise :class:`FrameNotFoundError`."""
        if not self.model.existFrame(name):
            raise FrameNotFoundError(name, [f.name for f in self.model.frames])
        return int(self.model.getFrameId(name))

    def chain(self, name: str) -> Chain:
        """Return chain ``name``, or raise :class:`UnknownChainError`."""
        try:
            return self.chains[name]
        except KeyError:
            raise UnknownChainError(name, self.chains) from None

    def neutral(self) -> np.ndarray:
        """Neutral configuration of the whole model."""
        import pinocchio as pin

        return pin.neutral(self.model)

    def _make_chain(self, name: str, frame: str, flexion: Sequence[bool] | None) -> Chain:
        model = self.model
        fid = self.frame_id(frame)
        joint = int(model.frames[fid].parentJoint)
        path: list[int] = []
        while joint != 0:
            path.append(joint)
            joint = int(model.parents[joint])
        path.reverse()
        if not path:
            raise NoActuatedJointError(name, frame)
        for j in path:
            jm = model.joints[j]
            if jm.nv != 1:
                raise ChainStructureError(
                    f"chain {name!r}: joint {model.names[j]!r} ({jm.shortname()}) has {jm.nv} DoF; "
                    "only one-DoF joints are supported"
                )
        idx_q = tuple(int(model.joints[j].idx_q) for j in path)
        mask = tuple(bool(b) for b in flexion) if flexion is not None else (True,) * len(path)
        if len(mask) != len(path):
            raise ChainStructureError(
                f"chain {name!r} has {len(path)} joints but its flexion mask has {len(mask)} entries"
            )
        return Chain(
            name=name,
            tip_frame=frame,
            tip_frame_id=fid,
            joint_ids=tuple(path),
            joint_names=tuple(model.names[j] for j in path),
            idx_q=idx_q,
            idx_v=tuple(int(model.joints[j].idx_v) for j in path),
            lower=tuple(_limit(model, j, model.lowerPositionLimit, -math.inf) for j in path),
            upper=tuple(_limit(model, j, model.upperPositionLimit, math.inf) for j in path),
            flexion=mask,
            distal=len(path) - 1,
        )
