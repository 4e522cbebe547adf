"""Potential-dexterity report of any hand URDF: every tip's chain, its metrics, thumb overlaps.

For each tip frame the chain is the path of actuated joints from the URDF's root
to the tip (fixed joints are merged by Pinocchio; a joint shared by several tips,
such as a wrist, belongs to each of their chains and each chain samples its own
grid). Every sampled joint of a chain is sampled over its range, none is held,
and the metrics are those of :mod:`hand_design.metrics`: global manipulability
``W`` (mean ``sqrt(det(J J^T))``, J the 3 x n translational Jacobian with respect
to the sampled joints, in the root frame's orientation), the workspace voxels
``floor(p / voxel_size + eps)`` in the root frame, and the distal sensitivity
``s`` (mean norm of the Jacobian column of the joint that drives the chain's last
joint). Lengths are in the URDF's units.

Joint kinds:

- revolute and prismatic joints are sampled over their URDF limits, or over a
  range given by the caller (radians, or URDF length units for prismatic joints,
  which are sampled with their own ``linear_step``);
- continuous joints have no limits and need a range;
- mimic joints (``<mimic joint= multiplier= offset=>``) are not sampled: their
  value is ``multiplier * master + offset``, resolved through chains of mimics,
  and their Jacobian column adds ``multiplier`` times their own motion to the
  master's column. The tags are parsed here, because Pinocchio 4.1's own mimic
  support refuses mimics of mimics and mimics involving continuous joints.

Chains without mimic joints run on the batched engine of
:mod:`hand_design.kinematics`; chains with mimic joints are composed
configuration by configuration, in vectorised chunks, by
:class:`CoupledChainKinematics`. ``engine="reference"`` calls Pinocchio once per
configuration for every chain.
"""

from .chains import URDFChain
from .command import register, run_command
from .coupled import COUPLED_CHUNK, REFERENCE_BLOCK, CoupledChainKinematics, iter_pinocchio
from .hand import URDFHand
from .mimic import Mimic, parse_mimics, resolve_mimic
from .report import URDFReport, evaluate_urdf
from .source import parse_urdf_xml, read_urdf

__all__ = [
    "COUPLED_CHUNK",
    "REFERENCE_BLOCK",
    "CoupledChainKinematics",
    "Mimic",
    "URDFChain",
    "URDFHand",
    "URDFReport",
    "evaluate_urdf",
    "iter_pinocchio",
    "parse_mimics",
    "parse_urdf_xml",
    "read_urdf",
    "register",
    "resolve_mimic",
    "run_command",
]
