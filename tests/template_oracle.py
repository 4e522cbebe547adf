"""An independent oracle for ``hand-design optimise`` over a Xacro template's arguments (issue 20).

It imports nothing of ``hand_design``: only xacro, pinocchio, numpy and the
standard library (tomllib, math, itertools, time, the minidom xacro returns).
Given a design-space TOML (``[hand] model = "x.urdf.xacro"``, see
``examples/templates/*_space.toml``) it

1. enumerates the designs: every ``[[variable]]`` on its grid
   ``lower + k * step`` (integer k, rounded to 12 significant digits), the
   Cartesian product in declaration order (the first variable slowest, the last
   fastest), keeping the combinations that satisfy every ``[[constraint]]``
   within 1e-9 (``sum``: |sum - value| <= 1e-9; ``order``: non-increasing;
   ``minimum`` / ``maximum``: each parameter >= / <= value);
2. expands each design with xacro (the design's values plus ``[hand] args``,
   all as strings) and builds a Pinocchio model (``pin.buildModelFromXML``,
   *without* Pinocchio's mimic support: a mimic joint is an ordinary joint of
   the model whose value this oracle sets to ``multiplier * q_master + offset``);
3. evaluates every chain (the thumb ``[hand] thumb`` and the fingers
   ``[hand] tips``; a chain is the path of joints from the model root to the tip
   frame):

   * its *independent* joints are the drivers of its moving path joints (a
     mimic follower is driven by its master), in order of first appearance;
   * each is sampled from its URDF lower to upper limit, both ends included,
     in n equal intervals: n = round(span / step) when the span is within
     1e-4 rad of n steps (limits written in radians, 1.5708), else
     n = ceil(span / step - 1e-9) (the largest step <= the given one that
     divides the span evenly; ``step_deg`` in radians);
   * per configuration (``pin.computeFrameJacobian(..., LOCAL_WORLD_ALIGNED)``,
     first 3 rows, then ``pin.updateFramePlacement``): the tip position p; the
     reduced Jacobian Jc, one column per independent joint (a follower's column
     times its multiplier is added to its master's); w = sqrt(det(Jc Jc^T)),
     computed by Cauchy-Binet as the root of the sum of the squared 3 x 3
     minors of Jc (the same number; 0 when Jc has fewer than 3 columns);
   * W = mean w; voxels V = {floor(p / voxel + 1e-9) per axis};
     Vol = |V| voxel^3;
   * s = mean |distal column| over the grid of the flexion joints alone, every
     other independent joint (and so its followers) held at 0; the distal
     column is Jc's column of the joint driving the last moving joint of the path.

   **Flexion mask (an assumption the library's hand spec must share):** an
   independent joint is a *non*-flexion joint exactly when its name ends with
   ``_abd`` (the abduction joints of ``gripper3.urdf.xacro`` and
   ``hand4_mimic.urdf.xacro``, including the thumb's CMC abduction ``th_cmc_abd``);
   every other joint is a flexion/extension joint.

4. computes the terms of each design (thumb T, fingers F, ``finger_terms = "mean"``):
   z1 = W_T/2 + mean_F W_F/2; z2w = Vol_T/2 + mean_F Vol_F/2;
   z2o = mean_F |V_T ∩ V_F| voxel^3; z2 = z2w/2 + z2o/2; z3 = s_T/2 + mean_F s_F/2;
   feasible iff every overlap |V_T ∩ V_F| > 0;
5. normalises over the feasible designs of the whole space (``method = "space"``):
   z_m = max z1, z_w = max z2w + max z2o, z_s = max z3, and scores
   f = c1 z1 / z_m + c2 z2 / z_w - c3 z3 / z_s (``[objective] weights``);
   the optimum is the feasible design of largest f, the first in enumeration
   order among those within 1e-12 * max(1, |f_best|) of it.

Pad normals (``[hand] pad_normal``) are not used: the objective has three weights.

Run it as a script for a summary: ``python tests/template_oracle.py SPACE.toml``.
"""

from __future__ import annotations

import itertools
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin
import tomllib
import xacro

#: Tolerance of constraints (sums, orders, bounds).
CONSTRAINT_TOL = 1e-9
#: The voxel face tolerance in floor(p / voxel + eps).
VOXEL_EPS = 1e-9
#: Relative tolerance of a tie with the best objective.
TIE_TOL = 1e-12
#: Suffix of the names of non-flexion (abduction) joints.
NON_FLEXION_SUFFIX = "_abd"


# ---------------------------------------------------------------------------------------------- the space
class Variable(NamedTuple):
    """A template argument on a grid ``lower + k step``."""

    name: str
    lower: float
    upper: float
    step: float

    def values(self) -> list[float]:
        """Every grid value, ends included, by integer steps (rounded to 12 significant digits)."""
        ratio = (self.upper - self.lower) / self.step
        n = round(ratio)
        if abs(ratio - n) > 1e-6 * max(1.0, ratio):
            raise ValueError(f"variable {self.name}: step {self.step} does not divide [{self.lower}, {self.upper}]")
        return [float(f"{self.lower + k * self.step:.12g}") for k in range(n + 1)]


class Constraint(NamedTuple):
    """``sum`` / ``order`` / ``minimum`` / ``maximum`` over template arguments."""

    kind: str
    parameters: tuple[str, ...]
    value: float | None

    def holds(self, x: dict[str, float]) -> bool:
        """Whether the values ``x`` satisfy the constraint within :data:`CONSTRAINT_TOL`."""
        v = [x[p] for p in self.parameters]
        if self.kind == "sum":
            return abs(math.fsum(v) - self.value) <= CONSTRAINT_TOL
        if self.kind == "order":
            return all(a >= b - CONSTRAINT_TOL for a, b in itertools.pairwise(v))
        if self.kind == "minimum":
            return all(a >= self.value - CONSTRAINT_TOL for a in v)
        if self.kind == "maximum":
            return all(a <= self.value + CONSTRAINT_TOL for a in v)
        raise ValueError(f"unknown constraint kind {self.kind!r}")


@dataclass(frozen=True)
class Space:
    """What the oracle reads from a design-space TOML."""

    template: Path
    thumb: str
    tips: tuple[str, ...]
    step: float  # rad
    voxel: float
    args: dict[str, str]
    weights: tuple[float, float, float]
    variables: tuple[Variable, ...]
    constraints: tuple[Constraint, ...]


def _arg_text(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return str(v)


def read_space(path: str | Path) -> Space:
    """Read a design-space TOML (the format of ``examples/templates/gripper3_space.toml``)."""
    path = Path(path)
    doc = tomllib.loads(path.read_text())
    hand = doc["hand"]
    if doc.get("optimiser", {}).get("method", "exhaustive") != "exhaustive":
        raise ValueError("the oracle only runs method = 'exhaustive'")
    if doc.get("objective", {}).get("finger_terms", "mean") != "mean":
        raise ValueError("the oracle only computes finger_terms = 'mean'")
    if doc.get("normalisation", {}).get("method", "space") != "space":
        raise ValueError("the oracle only normalises over the space (method = 'space')")
    weights = tuple(float(c) for c in doc["objective"]["weights"])
    if len(weights) != 3:
        raise ValueError(f"weights {weights}: the oracle takes three (c1, c2, c3)")
    variables = tuple(
        Variable(t["name"], float(t["lower"]), float(t["upper"]), float(t["step"])) for t in doc["variable"]
    )
    constraints = tuple(
        Constraint(t["kind"], tuple(t["parameters"]), None if t.get("value") is None else float(t["value"]))
        for t in doc.get("constraint", [])
    )
    return Space(
        template=(path.parent / hand["model"]).resolve(),
        thumb=hand["thumb"],
        tips=tuple(hand["tips"]),
        step=math.radians(float(hand["step_deg"])),
        voxel=float(hand["voxel"]),
        args={k: _arg_text(v) for k, v in hand.get("args", {}).items()},
        weights=weights,  # type: ignore[arg-type]
        variables=variables,
        constraints=constraints,
    )


def enumerate_designs(space: Space) -> list[dict[str, float]]:
    """Every admissible design, in enumeration order (product in declaration order, last variable fastest)."""
    names = [v.name for v in space.variables]
    fixed = {k: float(v) for k, v in space.args.items() if _is_number(v)}
    out = []
    for combo in itertools.product(*(v.values() for v in space.variables)):
        x = dict(zip(names, combo))
        scope = {**fixed, **x}
        for c in space.constraints:
            missing = [p for p in c.parameters if p not in scope]
            if missing:
                raise ValueError(f"constraint {c.kind} names {missing}: neither a variable nor a numeric [hand] arg")
        if all(c.holds({**fixed, **x}) for c in space.constraints):
            out.append(x)
    return out


def _is_number(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


# ---------------------------------------------------------------------------------------------- one model
def expand(template: Path, args: dict[str, str]):
    """The xacro document of ``template`` with ``args`` (a minidom Document)."""
    return xacro.process_file(str(template), mappings=dict(args))


def mimic_table(doc) -> dict[str, tuple[str, float, float]]:
    """``{follower joint: (master joint, multiplier, offset)}`` from the URDF's ``<mimic>`` tags."""
    out = {}
    for joint in doc.getElementsByTagName("joint"):
        for m in joint.getElementsByTagName("mimic"):
            mult = m.getAttribute("multiplier")
            off = m.getAttribute("offset")
            out[joint.getAttribute("name")] = (
                m.getAttribute("joint"),
                float(mult) if mult else 1.0,
                float(off) if off else 0.0,
            )
    return out


class ChainMetrics(NamedTuple):
    """One chain's metrics."""

    joints: tuple[str, ...]  # independent joints, grid order
    samples: tuple[int, ...]  # grid values per joint
    manipulability: float  # W
    voxels: frozenset  # V
    volume: float  # |V| voxel^3
    sensitivity: float  # s


def joint_grid(lower: float, upper: float, step: float) -> np.ndarray:
    """``lower`` to ``upper``, both included, in n equal intervals: round(span/step) within 1e-4 rad, else ceil."""
    span = upper - lower
    if span < 0:
        raise ValueError(f"joint range [{lower}, {upper}] is empty")
    if span == 0:
        return np.array([lower])
    n = round(span / step)
    if n < 1 or abs(span - n * step) > 1e-4:
        n = math.ceil(span / step - 1e-9)
    return np.linspace(lower, upper, n + 1)


def _minor(a: list[float], b: list[float], c: list[float]) -> float:
    """det[a b c] of three 3-vectors, a . (b x c)."""
    return a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) + a[2] * (b[0] * c[1] - b[1] * c[0])


def _w(jc: np.ndarray) -> float:
    """sqrt(det(Jc Jc^T)) by Cauchy-Binet: the root of the sum of the squared 3 x 3 minors (0 for < 3 columns)."""
    cols = jc.T.tolist()
    if len(cols) < 3:
        return 0.0
    return math.sqrt(math.fsum(_minor(*(cols[i] for i in c)) ** 2 for c in itertools.combinations(range(len(cols)), 3)))


def chain_metrics(model: pin.Model, mimic: dict[str, tuple[str, float, float]], tip: str, space: Space) -> ChainMetrics:
    """Sample the chain from the root to frame ``tip`` and compute W, V, Vol and s."""
    data = model.createData()
    fid = model.getFrameId(tip)
    if fid >= model.nframes:
        raise ValueError(f"tip frame {tip!r} is not in the model")
    path = []  # joint ids, root to tip
    j = model.frames[fid].parentJoint
    while j > 0:
        path.append(j)
        j = model.parents[j]
    path.reverse()
    drivers: list[str] = []  # independent joints, order of first appearance
    followers: dict[str, list[tuple[str, float, float]]] = {}  # master -> [(joint, mult, offset)], itself first
    for jid in path:
        name = model.names[jid]
        if model.joints[jid].nq != 1:
            raise ValueError(f"joint {name}: only one-DoF revolute joints are supported")
        master, mult, off = mimic.get(name, (name, 1.0, 0.0))
        if master in mimic:
            raise ValueError(f"joint {name} mimics {master}, itself a mimic")
        if master not in drivers:
            drivers.append(master)
            followers[master] = [(master, 1.0, 0.0)]
        if master != name:
            followers[master].append((name, mult, off))
    # a master off the path still moves itself; every follower of a driver moves with it, on the path or not
    for f, (master, mult, off) in mimic.items():
        if master in followers and all(f != g for g, _, _ in followers[master]):
            followers[master].append((f, mult, off))
    # every moved joint n, as a row of the coupling matrix: q_n = mult * q_driver + offset, column n adds mult x
    moved = [(n, k, mult, off) for k, d in enumerate(drivers) for n, mult, off in followers[d]]
    joint_of = {n: model.joints[model.getJointId(n)] for n, _, _, _ in moved}
    iq = np.array([joint_of[n].idx_q for n, _, _, _ in moved])
    iv = np.array([joint_of[n].idx_v for n, _, _, _ in moved])
    coupling = np.zeros((len(moved), len(drivers)))
    offsets = np.zeros(len(moved))
    for row, (_, k, mult, off) in enumerate(moved):
        coupling[row, k] = mult
        offsets[row] = off
    grids = []
    for d in drivers:
        i = joint_of[d].idx_q
        grids.append(joint_grid(model.lowerPositionLimit[i], model.upperPositionLimit[i], space.step))
    distal = drivers.index(mimic.get(model.names[path[-1]], (model.names[path[-1]],))[0])
    q = np.zeros(model.nq)

    def evaluate(values) -> tuple[np.ndarray, np.ndarray]:
        q[iq] = coupling @ np.asarray(values) + offsets
        # (a 6 x 1 Jacobian comes back as a flat array)
        j6 = np.reshape(pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED), (6, model.nv))
        pin.updateFramePlacement(model, data, fid)
        return data.oMf[fid].translation.copy(), j6[:3, iv] @ coupling

    ws, voxels = [], set()
    for values in itertools.product(*grids):
        p, jc = evaluate(values)
        ws.append(_w(jc))
        voxels.add(tuple(math.floor(c / space.voxel + VOXEL_EPS) for c in p))
    flex_grids = [g if not d.endswith(NON_FLEXION_SUFFIX) else np.array([0.0]) for d, g in zip(drivers, grids)]
    norms = [float(np.linalg.norm(evaluate(values)[1][:, distal])) for values in itertools.product(*flex_grids)]
    return ChainMetrics(
        joints=tuple(drivers),
        samples=tuple(len(g) for g in grids),
        manipulability=math.fsum(ws) / len(ws),
        voxels=frozenset(voxels),
        volume=len(voxels) * space.voxel**3,
        sensitivity=math.fsum(norms) / len(norms),
    )


# ---------------------------------------------------------------------------------------------- designs
class Terms(NamedTuple):
    """One design's terms; ``f`` is None for an infeasible design."""

    z1: float
    z2w: float
    z2o: float
    z2: float
    z3: float
    overlaps: tuple[float, ...]  # |V_T ∩ V_F| voxel^3, per finger
    feasible: bool
    f: float | None = None


def design_terms(space: Space, x: dict[str, float]) -> tuple[Terms, dict[str, ChainMetrics]]:
    """Expand, build and evaluate design ``x``; its terms (f not set) and every chain's metrics."""
    doc = expand(space.template, {**space.args, **{k: repr(v) for k, v in x.items()}})
    model = pin.buildModelFromXML(doc.toxml())
    mimic = mimic_table(doc)
    chains = {t: chain_metrics(model, mimic, t, space) for t in (space.thumb, *space.tips)}
    th, fs = chains[space.thumb], [chains[t] for t in space.tips]
    v3 = space.voxel**3
    overlaps = tuple(len(th.voxels & f.voxels) * v3 for f in fs)
    z2w = 0.5 * th.volume + 0.5 * math.fsum(f.volume for f in fs) / len(fs)
    z2o = math.fsum(overlaps) / len(overlaps)
    terms = Terms(
        z1=0.5 * th.manipulability + 0.5 * math.fsum(f.manipulability for f in fs) / len(fs),
        z2w=z2w,
        z2o=z2o,
        z2=0.5 * z2w + 0.5 * z2o,
        z3=0.5 * th.sensitivity + 0.5 * math.fsum(f.sensitivity for f in fs) / len(fs),
        overlaps=overlaps,
        feasible=all(o > 0 for o in overlaps),
    )
    return terms, chains


@dataclass(frozen=True)
class OracleResult:
    """The oracle's answer over a space.

    Attributes:
        designs: Every admissible design (its variables' values), in enumeration order.
        terms: Each design's terms (``f`` None when infeasible).
        normalisers: ``(z_m, z_w, z_s)`` over the feasible designs.
        best: Index of the optimum in ``designs``.
        seconds: Wall time of the run.

    """

    designs: list[dict[str, float]]
    terms: list[Terms]
    normalisers: tuple[float, float, float]
    best: int
    seconds: float
    chains: list[dict[str, ChainMetrics]] = field(default_factory=list, repr=False)

    @property
    def optimum(self) -> dict[str, float]:
        """The optimum's variable values."""
        return self.designs[self.best]

    @property
    def f(self) -> float:
        """The optimum's objective."""
        value = self.terms[self.best].f
        assert value is not None
        return value

    @property
    def feasible(self) -> int:
        """Number of feasible designs."""
        return sum(t.feasible for t in self.terms)


def run(space_path: str | Path, *, keep_chains: bool = False) -> OracleResult:
    """Enumerate, evaluate, normalise and search the space of ``space_path``."""
    t0 = time.perf_counter()
    space = read_space(space_path)
    designs = enumerate_designs(space)
    if not designs:
        raise ValueError(f"{space_path}: no design satisfies the constraints")
    evaluated = [design_terms(space, x) for x in designs]
    raw = [t for t, _ in evaluated]
    ok = [t for t in raw if t.feasible]
    if not ok:
        raise ValueError(f"{space_path}: no feasible design (every design has a zero overlap)")
    z_m = max(t.z1 for t in ok)
    z_w = max(t.z2w for t in ok) + max(t.z2o for t in ok)
    z_s = max(t.z3 for t in ok)
    c1, c2, c3 = space.weights
    terms = [t._replace(f=c1 * t.z1 / z_m + c2 * t.z2 / z_w - c3 * t.z3 / z_s) if t.feasible else t for t in raw]
    f_best = max(t.f for t in terms if t.f is not None)
    tie = TIE_TOL * max(1.0, abs(f_best))
    best = next(i for i, t in enumerate(terms) if t.f is not None and t.f >= f_best - tie)
    return OracleResult(
        designs=designs,
        terms=terms,
        normalisers=(z_m, z_w, z_s),
        best=best,
        seconds=time.perf_counter() - t0,
        chains=[c for _, c in evaluated] if keep_chains else [],
    )


def main(argv: list[str]) -> None:
    """Print the summary of each space TOML in ``argv``."""
    for path in argv:
        r = run(path)
        fs = sorted((t.f for t in r.terms if t.f is not None), reverse=True)
        print(f"{path}: {len(r.designs)} designs, {r.feasible} feasible, {r.seconds:.2f} s")
        print(f"  normalisers z_m={r.normalisers[0]!r} z_w={r.normalisers[1]!r} z_s={r.normalisers[2]!r}")
        print(f"  optimum #{r.best}: {r.optimum}  f={r.f!r}")
        print(f"  terms {r.terms[r.best]}")
        if len(fs) > 1:
            print(f"  runner-up f={fs[1]!r} (margin {fs[0] - fs[1]:.3g})")


if __name__ == "__main__":
    main(sys.argv[1:])
