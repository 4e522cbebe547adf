"""Type aliases for the untyped third-party objects that ``hand_design`` passes around."""

from __future__ import annotations

from typing import Any, TypeAlias

PinModel: TypeAlias = Any
"""A ``pinocchio.Model`` (the kinematic tree: joints, frames, limits)."""

JointModel: TypeAlias = Any
"""A Pinocchio joint model, an element of ``PinModel.joints`` (``pinocchio.JointModel``)."""

GeometryModel: TypeAlias = Any
"""A ``pinocchio.GeometryModel``: the visual or collision geometry of a ``pinocchio.Model``."""

Visualizer: TypeAlias = Any
"""A ``meshcat.Visualizer`` connected to a server."""
