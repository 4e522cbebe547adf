"""hand_design: kinematic design of multi-fingered robot hands from potential dexterity."""

from __future__ import annotations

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

__all__ = [
    "Chain",
    "ChainMetrics",
    "DesignRule",
    "DesignSpace",
    "FingerLayout",
    "HandDesignError",
    "HandModel",
    "HandParameters",
    "JointRange",
    "Mount",
    "OrientationBins",
    "__version__",
    "enumerate_designs",
    "evaluate_chain",
    "evaluate_pair",
    "generate_urdf",
    "paper_design_set",
    "paper_normalisation_set",
    "validate_urdf",
]
