"""The Pinocchio model of a hand (:class:`HandModel`), and how it builds its chains."""

from __future__ import annotations

import math
import os
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .budget import check_bytes
from .chain import Chain, joint_kind, set_joint_value
from .chain_builder import build_chain, joint_limits, outside_limits
from .collisions import HandGeometry
from .exceptions import InvalidParameterError, ModelError, UnknownNameError
from .hand_parameters import HandParameters
from .params import CHAIN_NAMES, FINGER_NAMES
from .sources.couplings import Band
from .sources.load import HandSource
from .sources.urdf import Coupling, LoadedModel, load_urdf
from .typed import PinModel
from .urdf import generate_urdf


def data_bytes(model: PinModel) -> int:
    """Peak bytes of Pinocchio's ``Data`` of ``model``: 64 nv^3, 64 KiB a joint and frame (pin 4.1: 538 MB at 200)."""
    return 64 * int(model.nv) ** 3 + 2**16 * (int(model.njoints) + int(model.nframes))


#: Names that look like fingertips (a regular expression over lower-case frame names).
TIP_LIKE = r"tip|distal|nail|pad"


class HandModel:
    """A Pinocchio model of a hand, its mimic couplings, and its named chains.

    ``broken``: ``{joint: problem}`` of mimic tags that could not be honoured (the joint must be held); ``path``:
    the model file (a template's, for an expansion); ``origin``: where the model came from, for messages.
    """

    def __init__(
        self,
        model: PinModel,
        *,
        urdf: str | None = None,
        couplings: Mapping[str, Coupling] | None = None,
        broken: Mapping[str, str] | None = None,
        path: Path | None = None,
        origin: str = "",
        bands: Sequence[Band] = (),
    ) -> None:
        self.model: PinModel = model
        self.origin = origin
        self.urdf = urdf
        self.couplings: dict[str, Coupling] = dict(couplings or {})
        self.broken: dict[str, str] = dict(broken or {})
        self.path = path
        self.bands: tuple[Band, ...] = tuple(bands)
        self.chains: dict[str, Chain] = {}
        self.collision_geometry: HandGeometry | None = None

    @classmethod
    def from_urdf(
        cls,
        source: str | os.PathLike[str],
        tips: Mapping[str, str] | Sequence[str] = (),
        *,
        mimic: Mapping[str, tuple[str, float, float]] | None = None,
    ) -> HandModel:
        """Load a URDF (text, or a path object), with its mimic joints, and add a chain per tip.

        ``tips``: ``{chain name: tip frame}``, or tip frames (chains named after them); every chain from the model
        root, nothing held. ``mimic``: ``{joint: (master, multiplier, offset)}`` replacing ``<mimic>`` tags.
        Errors: see :func:`hand_design.sources.urdf.load_urdf`.
        """
        hand = cls._of(load_urdf(source, mimic=mimic))
        named = dict(tips) if isinstance(tips, Mapping) else {t: t for t in tips}
        for name, frame in named.items():
            hand.add_chain(name, frame)
        return hand

    @classmethod
    def load(
        cls,
        path: str | os.PathLike[str] | HandSource,
        *,
        args: Mapping[str, object] | None = None,
        mimic: Mapping[str, tuple[str, float, float]] | None = None,
    ) -> HandModel:
        """Load a model file: URDF (``.urdf``), MJCF (``.xml``, ``.mjcf``), or a Xacro template (``*.xacro``).

        ``path`` may be a :class:`~hand_design.sources.load.HandSource` (then no ``args`` or ``mimic``); ``args``:
        a template's ``{argument: value}`` (others at their defaults); ``mimic``: ``{joint: (master, multiplier,
        offset)}`` replacing ``<mimic>`` tags. Errors: those of :class:`~hand_design.sources.load.HandSource`.
        """
        source = path if isinstance(path, HandSource) else HandSource(Path(path), dict(args or {}), dict(mimic or {}))
        return cls._of(source.read())

    @classmethod
    def _of(cls, m: LoadedModel) -> HandModel:
        model, what = m.model, m.origin or (f"model {m.path.name!r}" if m.path else "the URDF")
        size = f"Pinocchio's data of {what} ({model.nv} degrees of freedom, {model.nframes} frames)"
        check_bytes(size, data_bytes(model), hint="load a model of the hand alone, with fewer joints")
        return cls(
            model, urdf=m.urdf, couplings=m.couplings, broken=m.broken, path=m.path, origin=m.origin, bands=m.bands
        )

    @classmethod
    def from_parameters(
        cls,
        params: HandParameters | None = None,
        *,
        urdf: str | None = None,
        chains: tuple[str, ...] = CHAIN_NAMES,
    ) -> HandModel:
        """Build the paper's hand of ``params`` (reference when None) through Xacro, or from ``urdf`` text.

        ``chains``: the chains to build (the generated URDF holds just those, e.g. one finger).
        """
        import pinocchio as pin

        params = HandParameters() if params is None else params
        for name in chains:
            if name not in CHAIN_NAMES:
                raise UnknownNameError("chain", name, CHAIN_NAMES)
        if urdf is None:
            urdf = generate_urdf(params, thumb="thumb" in chains, fingers=tuple(f for f in FINGER_NAMES if f in chains))
        try:
            model = pin.buildModelFromXML(urdf)
        except Exception as exc:
            raise ModelError(f"Pinocchio cannot build the URDF: {exc}") from exc
        hand = cls(model, urdf=urdf)
        for name in chains:
            mask = params.thumb_flexion if name == "thumb" else params.finger_flexion
            hand.add_chain(name, f"{name}_tip", flexion=mask, pad_normal="flexion")
        return hand

    def geometry(self) -> HandGeometry:
        """The hand's collision geometry (``collision_geometry``; read from its file on first use when None)."""
        if self.collision_geometry is None:
            self.collision_geometry = HandGeometry.of(self)
        return self.collision_geometry

    def frame_id(self, name: str) -> int:
        """Return the id of frame ``name``, or raise :class:`UnknownNameError`."""
        m = self.model
        if not m.existFrame(name):
            note = f" (frames of {self.origin})" if self.origin else ""
            raise UnknownNameError("frame", name, [f.name for f in m.frames], note=note)
        return int(m.getFrameId(name))

    def chain(self, name: str) -> Chain:
        """Return chain ``name``, or raise :class:`UnknownNameError`."""
        try:
            return self.chains[name]
        except KeyError:
            raise UnknownNameError("chain", name, self.chains) from None

    def neutral(self) -> np.ndarray:
        """Neutral configuration of the whole model."""
        import pinocchio as pin

        return pin.neutral(self.model)

    def sampled_joints(self) -> tuple[str, ...]:
        """Names of the joints that can be sampled, held or given a range: one-DoF joints that are no mimic."""
        m = self.model
        return tuple(
            m.names[j] for j in range(1, m.njoints) if m.joints[j].nv == 1 and m.names[j] not in self.couplings
        )

    def joint_kind(self, joint: str) -> str:
        """``"revolute"``, ``"continuous"`` or ``"prismatic"`` of a sampled joint."""
        m = self.model
        return joint_kind(m.joints[m.getJointId(joint)])

    def joint_limits(self, joint: str) -> tuple[float, float]:
        """Limits of a sampled joint [rad or length]; +-inf for a continuous joint."""
        return joint_limits(self.model, int(self.model.getJointId(joint)))

    def leaf_frames(self) -> list[str]:
        """Candidate tip frames: sites, and body frames no body hangs from, that a joint moves.

        Fingertip-like names (:data:`TIP_LIKE`) come first, then the others, each in model order.
        """
        import pinocchio as pin

        frames = list(self.model.frames)
        parents = {int(f.parentFrame) for f in frames if f.type != pin.FrameType.OP_FRAME}
        kinds = (pin.FrameType.BODY, pin.FrameType.OP_FRAME)
        out = [
            f.name
            for i, f in enumerate(frames)
            if f.type in kinds and f.parentJoint != 0 and (f.type == pin.FrameType.OP_FRAME or i not in parents)
        ]
        return sorted(out, key=lambda name: re.search(TIP_LIKE, name.lower()) is None)

    def frame_positions(self, names: Sequence[str]) -> dict[str, np.ndarray]:
        """World positions of frames ``names`` at the mid-range pose (model units)."""
        import pinocchio as pin

        data = self.model.createData()
        pin.framesForwardKinematics(self.model, data, self.configuration(self.pose("mid")))
        return {n: np.asarray(data.oMf[self.frame_id(n)].translation) for n in names}

    def configuration(self, values: Mapping[str, float] | None = None) -> np.ndarray:
        """The model configuration with sampled joints at ``values`` (others neutral), couplings applied."""
        m = self.model
        q = self.neutral()
        values = dict(values or {})
        for j in range(1, m.njoints):
            name = m.names[j]
            c = self.couplings.get(name)
            if c is not None:
                if c.native:
                    continue
                v = c.scale * float(values.get(c.driver, 0.0)) + c.offset
            elif name in values:
                v = float(values[name])
            else:
                continue
            set_joint_value(m.joints[j], q, v)
        return q

    def pose(self, kind: str = "mid", values: Mapping[str, float] | None = None) -> dict[str, float]:
        """A pose inside every joint's limits, ``{sampled joint: value}``, with explicit ``values`` over it.

        ``kind``: ``"mid"`` (mid-range), ``"zero"`` (0 clipped into the limits), ``"lower"`` or ``"upper"``;
        continuous joints are at 0.

        Raises:
            UnknownNameError: ``kind`` is not one of those.
            InvalidParameterError: An explicit value lies outside its joint's limits.

        """
        kinds = ("mid", "zero", "lower", "upper")
        if kind not in kinds:
            raise UnknownNameError("pose", kind, kinds)
        out: dict[str, float] = {}
        for name in self.sampled_joints():
            lo, hi = self.joint_limits(name)
            at = {"mid": 0.5 * (lo + hi), "zero": min(max(0.0, lo), hi), "lower": lo, "upper": hi}[kind]
            out[name] = at if math.isfinite(lo) and math.isfinite(hi) else 0.0
        for name, v in (values or {}).items():
            self.check_value(name, float(v), "pose value")
            out[name] = float(v)
        return out

    def check_value(self, joint: str, value: float, what: str = "value") -> float:
        """Return ``value`` if ``joint`` is a sampled joint and ``value`` lies within its limits.

        Raises InvalidParameterError (a mimic joint, or outside the limits) or UnknownNameError (no sampled joint).
        """
        self.check_sampled(joint, what)
        lo, hi = self.joint_limits(joint)
        tol = 1e-12 * max(1.0, abs(lo), abs(hi)) if math.isfinite(lo) and math.isfinite(hi) else 0.0
        if not math.isfinite(value) or value < lo - tol or value > hi + tol:
            if self.joint_kind(joint) == "prismatic":
                raise InvalidParameterError(
                    f"{what} {value:g} of prismatic joint {joint!r} is outside its limits [{lo:g}, {hi:g}]"
                )
            raise outside_limits(joint, value, lo, hi, what)
        return value

    def check_sampled(self, joint: str, what: str = "value") -> None:
        """Raise unless ``joint`` is a sampled joint (one-DoF, no mimic); ``what`` names the use in the message."""
        if joint in self.couplings:
            driver = self.couplings[joint].driver
            raise InvalidParameterError(
                f"joint {joint!r} is a mimic joint driven by {driver!r} and cannot be given a {what}; "
                f"give the {what} of {driver!r}",
                name=joint,
            )
        if joint not in self.sampled_joints():
            raise UnknownNameError("sampled joint", joint, self.sampled_joints())

    make_chain = build_chain

    def add_chain(self, name: str, tip: str, **options: Any) -> Chain:
        """Build a chain with :meth:`make_chain` (same arguments) and register it under ``name``."""
        self.chains[name] = self.make_chain(name, tip, **options)
        return self.chains[name]

    def tip_position(self, chain: Chain, values: Mapping[str, float] | None = None) -> np.ndarray:
        """Position (3,) of ``chain``'s tip point in its base frame at ``values`` (held joints held, others neutral)."""
        import pinocchio as pin

        m = self.model
        q = self.configuration({**(values or {}), **dict(chain.held)})
        data = m.createData()
        pin.framesForwardKinematics(m, data, q)
        world = data.oMf[chain.tip_frame_id].act(np.asarray(chain.tip_offset))
        base = data.oMf[chain.base_frame_id]
        return np.asarray(base.actInv(world))
