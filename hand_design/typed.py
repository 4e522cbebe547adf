"""Type aliases for the untyped third-party objects that ``hand_design`` passes around.

Pinocchio and meshcat ship no type stubs (and mypy runs with
``ignore_missing_imports``), so to a type checker their objects are ``Any``
whatever the annotation says. The aliases below are therefore ``Any`` too: the
honest type, which checks nothing about these objects, but names in signatures
and in this reference what a function expects. This module imports none of
those packages, so modules that use the aliases keep them lazily imported.
"""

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
