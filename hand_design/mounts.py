"""Where the chains sit: the fingers' base offsets and the mounts that move a chain's base pose."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .params import FINGER_NAMES, check_real


@dataclass(frozen=True)
class FingerLayout:
    """Base offsets ``a1`` of the four fingers (an interpretation: docs/method.md, "Finger layout").

    The offset moves a finger's base along the hand frame's z axis. The default
    puts the fingers one spacing (0.18) apart, index nearest the thumb, so the
    index-to-little width is the paper's HW = 3 x 0.18 = 0.54. The layout is the
    only description of the hand's width: nothing else depends on it.
    """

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
    """A change of a chain's base pose (docs/method.md, "Template arguments beyond the paper").

    The whole chain turns by R = Rz(yaw) Ry(pitch) Rx(roll) (URDF's rpy
    convention, about the axes of the hand frame O) about its base point p (see
    :meth:`HandParameters.base_point`), then moves by (dx, dy, dz) in O:
    ``T = Trans(d) Trans(p) R Trans(-p)`` premultiplies the chain's DH product.
    """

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

    def rotation(self) -> np.ndarray:
        """R = Rz(yaw) Ry(pitch) Rx(roll) (3 x 3)."""
        cr, sr = math.cos(self.roll), math.sin(self.roll)
        cp, sp = math.cos(self.pitch), math.sin(self.pitch)
        cy, sy = math.cos(self.yaw), math.sin(self.yaw)
        return np.array(
            [
                [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                [-sp, cp * sr, cp * cr],
            ]
        )

    def transform(self, base_point: Sequence[float]) -> np.ndarray:
        """The mount ``Trans(d) Trans(p) R Trans(-p)`` about ``base_point`` p (4 x 4 homogeneous)."""
        p = np.asarray(base_point, dtype=np.float64).reshape(3)
        rot = self.rotation()
        out = np.eye(4)
        out[:3, :3] = rot
        out[:3, 3] = np.array([self.dx, self.dy, self.dz]) + p - rot @ p
        return out
