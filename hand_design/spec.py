"""What to measure on a hand: its named chains, which one is the thumb, and which are the fingers."""

from __future__ import annotations

import fnmatch
import logging
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from .chain import Chain
from .chain_builder import FLEXION_POSES, reference_tip, with_pad_normal
from .exceptions import InvalidParameterError, UnknownNameError
from .hand_parameters import HandParameters
from .model import HandModel
from .params import CHAIN_NAMES, FINGER_NAMES
from .terms import MEAN, check_finger_terms

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class ChainSpec:
    """One chain to measure: from a base frame to a point of a tip frame.

    ``flexion``: mask of the sampled joints the sensitivity grid samples (all when None, but for the joints
    matching the ``fnmatch`` patterns ``non_flexion``, e.g. ``"*_abd"``); ``pad_normal``: (x, y, z) in the tip
    frame, ``"flexion"``, or None (no orientation metrics).
    """

    tip: str
    name: str = ""
    tip_offset: tuple[float, float, float] | None = None
    base: str | None = None
    hold: Mapping[str, float] = field(default_factory=dict)
    ranges: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    flexion: tuple[bool, ...] | None = None
    pad_normal: tuple[float, float, float] | str | None = None
    non_flexion: tuple[str, ...] = ()

    @property
    def chain_name(self) -> str:
        """The chain's name: ``name``, or the tip frame's."""
        return self.name or self.tip

    def build(self, hand: HandModel) -> Chain:
        """Build the chain on ``hand`` (see :meth:`~hand_design.model.HandModel.make_chain` for the errors)."""

        def make(flexion: tuple[bool, ...] | None) -> Chain:
            return hand.make_chain(
                self.chain_name,
                self.tip,
                base=self.base,
                hold=dict(self.hold) or None,
                ranges=dict(self.ranges) or None,
                tip_offset=self.tip_offset,
                flexion=flexion,
                pad_normal=self.pad_normal,
            )

        chain = make(self.flexion)
        if self.flexion is None and self.non_flexion:
            mask = tuple(not any(fnmatch.fnmatchcase(j, p) for p in self.non_flexion) for j in chain.joint_names)
            chain = make(mask)
        return chain


@dataclass(frozen=True)
class HandSpec:
    """The chains of a hand, the thumb among them, and the fingers that oppose it.

    InvalidParameterError: no finger, the thumb listed as a finger, or two chains of one name; UnknownNameError:
    the thumb, a finger or ``finger_terms`` names no chain.
    """

    chains: tuple[ChainSpec, ...]
    fingers: tuple[str, ...]
    thumb: str | None = None
    finger_terms: str = MEAN

    def __post_init__(self) -> None:
        names = [c.chain_name for c in self.chains]
        if len(set(names)) != len(names):
            dup = next(n for n in names if names.count(n) > 1)
            raise InvalidParameterError(f"two chains are named {dup!r}", name="chains", value=dup)
        if not self.fingers:
            raise InvalidParameterError(
                "a hand spec needs at least one finger (a tip to measure)", name="fingers", fix=("tips",)
            )
        for f in self.fingers:
            if f not in names:
                raise UnknownNameError("finger chain", f, names)
        if len(set(self.fingers)) != len(self.fingers):
            raise InvalidParameterError(f"fingers {list(self.fingers)} list a finger twice", name="fingers")
        if self.thumb is not None:
            if self.thumb not in names:
                raise UnknownNameError("thumb chain", self.thumb, names)
            if self.thumb in self.fingers:
                raise InvalidParameterError(
                    f"the thumb {self.thumb!r} is also listed as a finger; it opposes the fingers",
                    name="thumb",
                    value=self.thumb,
                )
        check_finger_terms(self.finger_terms, self.fingers)

    @classmethod
    def from_tips(
        cls,
        tips: Sequence[str],
        *,
        thumb: str | None = None,
        base: str | None = None,
        hold: Mapping[str, float] | None = None,
        ranges: Mapping[str, tuple[float, float]] | None = None,
        tip_offsets: Mapping[str, Sequence[float]] | None = None,
        pad_normals: Mapping[str, Sequence[float] | str] | None = None,
        finger_terms: str = MEAN,
        non_flexion: Sequence[str] = (),
    ) -> HandSpec:
        """A spec whose chains are named after their tip frames, all from one ``base`` with the same holds and ranges.

        ``tip_offsets`` and ``pad_normals`` are keyed by tip frame; ``non_flexion`` as in :class:`ChainSpec`. An
        offset or pad normal naming a frame that is no tip, no tip, or the thumb among ``tips``: InvalidParameterError.
        """
        fingers = [tips] if isinstance(tips, str) else list(dict.fromkeys(tips))
        frames = [*fingers, *([thumb] if thumb is not None and thumb not in fingers else [])]
        # the thumb listed among the tips stays a finger too, which the class refuses
        offsets, normals = dict(tip_offsets or {}), dict(pad_normals or {})
        for what, key, given in (("tip offset", "tip_offset", offsets), ("pad normal", "pad_normal", normals)):
            for frame in given:
                if frame not in frames:
                    raise InvalidParameterError(
                        f"{what} given for frame {frame!r}, which is not a tip {frames}",
                        name=key,
                        value=frame,
                        fix=(key,),
                    )

        def one(tip: str) -> ChainSpec:
            off, normal = offsets.get(tip), normals.get(tip)
            return ChainSpec(
                tip=tip,
                tip_offset=None if off is None else (float(off[0]), float(off[1]), float(off[2])),
                base=base,
                hold=dict(hold or {}),
                ranges=dict(ranges or {}),
                pad_normal=normal if normal is None or isinstance(normal, str) else tuple(normal),  # type: ignore[arg-type]
                non_flexion=tuple(non_flexion),
            )

        return cls(tuple(one(t) for t in frames), tuple(fingers), thumb, finger_terms)

    @classmethod
    def paper(cls, params: HandParameters | None = None) -> HandSpec:
        """The paper hand's spec: each chain to its ``<chain>_tip`` frame, with its flexion mask and pad normal."""
        params = HandParameters() if params is None else params

        def one(name: str) -> ChainSpec:
            mask = params.thumb_flexion if name == "thumb" else params.finger_flexion
            return ChainSpec(tip=f"{name}_tip", name=name, flexion=tuple(mask), pad_normal="flexion")

        return cls(chains=tuple(one(c) for c in CHAIN_NAMES), fingers=FINGER_NAMES, thumb="thumb", finger_terms="index")

    @property
    def names(self) -> tuple[str, ...]:
        """Every chain's name, in order."""
        return tuple(c.chain_name for c in self.chains)

    def chain(self, name: str) -> ChainSpec:
        """The chain named ``name``, or an :class:`UnknownNameError`."""
        for c in self.chains:
            if c.chain_name == name:
                return c
        raise UnknownNameError("chain", name, self.names)

    def build(self, hand: HandModel) -> dict[str, Chain]:
        """``{chain name: Chain}`` of every chain on ``hand``, in order.

        A ``"flexion"`` pad normal moves the tip towards the opposing tips (docs/method.md, "Opposition-aware
        dexterity"); with no thumb, the range rule (logged).
        """
        derived = {c.chain_name: c.pad_normal for c in self.chains if isinstance(c.pad_normal, str)}
        chains = {c.chain_name: (replace(c, pad_normal=None) if c.chain_name in derived else c).build(hand)
                  for c in self.chains}  # fmt: skip
        if not derived:
            return chains
        if self.thumb is None:
            logger.warning("flexion pad normals of %s from the range rule: no thumb to flex towards", list(derived))
            return {n: with_pad_normal(hand, c, derived[n]) if n in derived else c for n, c in chains.items()}
        tips = {k: {n: reference_tip(hand, c, k)[0] for n, c in chains.items()} for k in FLEXION_POSES}
        thumb = self.thumb

        def target(name: str) -> dict[str, np.ndarray]:
            others = self.fingers if name == thumb else (thumb,)
            return {k: np.mean([tips[k][o] for o in others], axis=0) for k in FLEXION_POSES}

        return {n: with_pad_normal(hand, c, derived[n], target(n)) if n in derived else c for n, c in chains.items()}
