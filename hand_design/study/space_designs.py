"""The designs of a design space (:meth:`ParameterSpace.enumerate` and ``sample``): linked blocks, enumeration."""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from typing import Protocol

import numpy as np

from ..exceptions import ConfigError, GridTooLargeError
from .variables import Constraint, Variable

#: Most designs of an exhaustive enumeration.
MAX_DESIGNS = 2_000_000
#: Most grid points of one linked block an enumeration tests (about 13 us each: 1e6 points take ~15 s).
MAX_BLOCK_POINTS = 1_000_000


class _Space(Protocol):
    """What the search reads of a :class:`~hand_design.study.space.ParameterSpace`."""

    @property
    def variables(self) -> tuple[Variable, ...]: ...
    @property
    def tolerance(self) -> float: ...
    @property
    def free(self) -> tuple[Variable, ...]: ...
    @property
    def dependents(self) -> dict[str, int]: ...
    @property
    def all_constraints(self) -> tuple[Constraint, ...]: ...
    @property
    def is_finite(self) -> bool: ...
    def resolve(self, p: str) -> str: ...
    def value_of(self, p: str, values: Mapping[str, float]) -> float: ...
    def complete(self, free_values: Sequence[float]) -> dict[str, float]: ...
    def violation(self, values: Mapping[str, float]) -> float: ...
    def key(self, values: Mapping[str, float]) -> tuple[float, ...]: ...


def linked_blocks(space: _Space) -> list[list[Variable]]:
    """Free variables split into groups that no constraint links (each enumerated on its own)."""
    free = space.free
    index = {v.name: i for i, v in enumerate(free)}
    parent = list(range(len(free)))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    dependents = space.dependents
    for c in space.all_constraints:
        members: set[int] = set()
        for p in c.parameters:
            r = space.resolve(p)
            if r in index:
                members.add(index[r])
            elif r in dependents:  # a dependent links the free variables of its sum
                for q in space.all_constraints[dependents[r]].parameters:
                    if space.resolve(q) in index:
                        members.add(index[space.resolve(q)])
        ms = sorted(members)
        for a in ms[1:]:
            parent[find(a)] = find(ms[0])
    groups: dict[int, list[Variable]] = {}
    for i, v in enumerate(free):
        groups.setdefault(find(i), []).append(v)
    return list(groups.values())


def check_blocks(space: _Space) -> list[list[Variable]]:
    """The linked blocks of a finite space, each sized before it is enumerated (errors: see enumerate_designs)."""
    cont = [v.name for v in space.variables if v.step is None]
    if cont:
        raise ConfigError(
            f"variable {cont[0]!r}", "is continuous; an exhaustive search needs a step for every variable"
        )
    blocks = linked_blocks(space)
    for block in blocks:
        size = math.prod(v.count or 1 for v in block)
        if size > MAX_BLOCK_POINTS:
            raise GridTooLargeError(
                f"variables {[v.name for v in block]} span {size:,} grid points "
                f"(at most {MAX_BLOCK_POINTS:,} per linked block); use method cmaes or nsga2, or coarser steps"
            )
    return blocks


def enumerate_designs(space: _Space, *, limit: int = MAX_DESIGNS) -> list[dict[str, float]]:
    """Every feasible design of a finite space, in lexicographic order of the free variables.

    Raises ConfigError (a variable is continuous), GridTooLargeError (a block has too many grid points, or the space
    more than ``limit`` feasible designs).
    """
    free = space.free
    per_block: list[list[dict[str, float]]] = []
    for block in check_blocks(space):
        ok, names = _block_check(space, block), [v.name for v in block]
        points = (dict(zip(names, point)) for point in itertools.product(*(v.grid() for v in block)))
        per_block.append([part for part in points if ok(part)])
    total = math.prod(len(f) for f in per_block)
    if total == 0:
        raise ConfigError("variable", "no design satisfies the constraints")
    if total > limit:
        raise GridTooLargeError(
            f"the design space has {total:,} feasible designs (at most {limit:,} for an exhaustive "
            "search); use method cmaes or nsga2, or coarser steps"
        )
    out = []
    for combo in itertools.product(*per_block):
        free_values = {k: x for part in combo for k, x in part.items()}
        out.append(space.complete([free_values[v.name] for v in free]))
    out.sort(key=lambda d: tuple(d[v.name] for v in free))
    return out


def _block_check(space: _Space, block: list[Variable]) -> Callable[[Mapping[str, float]], bool]:
    """A test of the constraints (and dependent variables) that involve ``block``, for its values alone."""
    mine = {v.name for v in block}
    deps = {
        d
        for d, i in space.dependents.items()
        if any(space.resolve(p) in mine for p in space.all_constraints[i].parameters)
    }
    relevant = [c for c in space.all_constraints if {space.resolve(p) for p in c.parameters} & (mine | deps)]
    placeholders = {v.name: v.snap(v.lower) for v in space.free if v.name not in mine}  # other blocks' values
    dep_vars = [v for v in space.variables if v.name in deps]

    def ok(part: Mapping[str, float]) -> bool:
        vals = {**placeholders, **part}
        full = space.complete([vals[v.name] for v in space.free])
        for c in relevant:
            if c.violation({p: space.value_of(p, full) for p in c.parameters}) > space.tolerance:
                return False
        return all(var.admits(full[var.name], space.tolerance) for var in dep_vars)

    return ok


def sample_designs(space: _Space, n: int, seed: int, *, max_tries: int = 10_000) -> list[dict[str, float]]:
    """``n`` distinct feasible designs, uniform over the feasible grid points (or the continuous box).

    Each block of linked variables is drawn by rejection; a space of at most ``4 n`` grid points is enumerated. Raises
    ConfigError (a block found no feasible value in ``max_tries`` draws, or fewer than ``n`` designs were found).
    """
    rng = np.random.default_rng(seed)
    if not space.free:  # every variable set by a sum: one design, or none
        d = space.complete([])
        if space.violation(d) > 0:
            raise ConfigError("variable", "no design satisfies the constraints (every variable is set by a sum)")
        return [d]
    if space.is_finite and math.prod(v.count or 1 for v in space.free) <= 4 * n:
        designs = enumerate_designs(space)
        if len(designs) <= n:
            return designs
        pick = rng.choice(len(designs), size=n, replace=False)
        return [designs[i] for i in sorted(pick)]
    checks = [(block, _block_check(space, block)) for block in linked_blocks(space)]
    out: dict[tuple[float, ...], dict[str, float]] = {}
    draws = 0
    while len(out) < n and draws < max_tries * n:
        values: dict[str, float] = {}
        for block, ok in checks:
            for _ in range(max_tries):
                draws += 1
                part = {v.name: v.from_unit(u) for v, u in zip(block, rng.random(len(block)))}
                if ok(part):
                    values.update(part)
                    break
            else:
                raise ConfigError(
                    "normalisation.samples",
                    f"no feasible value of {[v.name for v in block]} in {max_tries} draws; "
                    "the constraints leave almost none of their box: narrow the bounds",
                )
        d = space.complete([values[v.name] for v in space.free])
        if space.violation(d) == 0.0:
            out.setdefault(space.key(d), d)
    if len(out) < n:
        raise ConfigError(
            "normalisation.samples",
            f"found only {len(out)} distinct feasible designs; lower the sample size or widen the space",
        )
    return list(out.values())
