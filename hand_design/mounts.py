"""Where the chains sit: the fingers' base offsets and the mounts that move a chain's base pose."""

from __future__ import annotations

from dataclasses import dataclass

from .params import FINGER_NAMES, check_real


@dataclass(frozen=True)
class FingerLayout:
    """Base offsets ``a1`` of the four fingers along the hand frame's z axis (docs/method.md, "Finger layout")."""

    index: float = 0.00
    middle: float = 0.18
    ring: float = 0.36
    little: float = 0.54

    def __post_init__(self) -> None:
        for name in FINGER_NAMES:
            check_real(f"finger layout offset {name}", getattr(self, name))

    def offsets(self) -> dict[str, float]:
        """Return ``{finger: a1}`` in finger order."""
        return {name: float(getattr(self, name)) for name in FINGER_NAMES}


#: The six fields of a :class:`Mount`: translation (lengths), then roll, pitch, yaw [rad].
MOUNT_FIELDS: tuple[str, ...] = ("dx", "dy", "dz", "roll", "pitch", "yaw")


@dataclass(frozen=True)
class Mount:
    """A change of a chain's base pose (docs/method.md, "Template arguments beyond the paper")."""

    dx: float = 0.0
    dy: float = 0.0
    dz: float = 0.0
    roll: float = 0.0
    pitch: float = 0.0
    yaw: float = 0.0

    def __post_init__(self) -> None:
        for name in MOUNT_FIELDS:
            object.__setattr__(self, name, check_real(name, getattr(self, name)))

    @property
    def is_identity(self) -> bool:
        """Whether all six fields are zero (the chain keeps the paper's base pose)."""
        return all(getattr(self, name) == 0.0 for name in MOUNT_FIELDS)
