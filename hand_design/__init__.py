"""hand_design: kinematic design of multi-fingered robot hands from potential dexterity.

The public names are imported on first use (PEP 562), so ``import hand_design`` (and the CLI's ``--help``)
loads neither numpy nor the computation modules.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .chain import Chain
    from .design_sets import DesignSpace, enumerate_designs, paper_design_set, paper_normalisation_set
    from .exceptions import HandDesignError
    from .hand_parameters import HandParameters
    from .metrics import ChainMetrics, evaluate_chain
    from .model import HandModel
    from .orientation import OrientationBins
    from .pair_terms import evaluate_pair
    from .params import DesignRule, FingerLayout, JointRange, Mount
    from .urdf import generate_urdf, validate_urdf

__version__ = "0.1.0"

#: The module of each public name, imported when the name is first read.
_HOMES = {
    name: module
    for module, names in {
        "chain": "Chain", "design_sets": "DesignSpace enumerate_designs paper_design_set paper_normalisation_set",
        "exceptions": "HandDesignError", "hand_parameters": "HandParameters", "metrics": "ChainMetrics evaluate_chain",
        "model": "HandModel", "orientation": "OrientationBins", "pair_terms": "evaluate_pair",
        "params": "DesignRule FingerLayout JointRange Mount", "urdf": "generate_urdf validate_urdf",
    }.items()
    for name in names.split()
}  # fmt: skip

__all__ = [
    "Chain", "ChainMetrics", "DesignRule", "DesignSpace", "FingerLayout", "HandDesignError", "HandModel",
    "HandParameters", "JointRange", "Mount", "OrientationBins", "__version__", "enumerate_designs", "evaluate_chain",
    "evaluate_pair", "generate_urdf", "paper_design_set", "paper_normalisation_set", "validate_urdf",
]  # fmt: skip


def __getattr__(name: str) -> Any:
    """The public name ``name``, imported from its module on first use."""
    if name not in _HOMES:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{_HOMES[name]}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    """The module's names, the lazy public ones included."""
    return sorted({*globals(), *__all__})
