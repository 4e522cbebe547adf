"""The paper's design space: thumb and index lengths on a grid, the other fingers tied to the index."""

from __future__ import annotations

import math

from ..hand_parameters import HandParameters
from ..params import FINGER_NAMES
from .space import ParameterSpace
from .variables import CHAIN_LENGTHS, Group, Variable, round12


def paper_space(
    base: HandParameters | None = None, *, length_step: float = 0.01, minimum: float = 0.10
) -> ParameterSpace:
    """The paper's design space: thumb and index lengths on a grid, middle to little tied to the index.

    With the paper rules (sums 0.51 and 0.45, ordered, at least 0.10) it holds the
    48 thumb x 27 finger designs of :func:`hand_design.design_sets.paper_design_set`.
    """
    base = HandParameters() if base is None else base
    variables = []
    for chain in ("thumb", "index"):
        total = math.fsum(base.lengths_of(chain))
        upper = round12(total - 2 * minimum)
        for p in CHAIN_LENGTHS[chain]:
            variables.append(Variable(p, minimum, upper, length_step))
    return ParameterSpace(
        base=base,
        variables=tuple(variables),
        groups=(Group.of_chains(FINGER_NAMES),),
        minimum=minimum,
    )
