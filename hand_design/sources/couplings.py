"""Couplings that an MJCF model imposes: linear joint and tendon equalities, and fixed tendons in a narrow band.

An equality reads ``x1 - x1_0 = c0 + c1 (x2 - x2_0)`` (``x``: a joint's ``q`` or a fixed tendon's length
``sum coef_j q_j``, ``_0`` at ``qpos0``); a narrow limited fixed tendon is taken at its band's centre.
"""

from __future__ import annotations

import functools
import logging
import math
from typing import Any, NamedTuple

from ..exceptions import ModelError

logger = logging.getLogger(__name__)

#: The wrap type of a fixed tendon's joint (``mjWRAP_JOINT``).
WRAP_JOINT = 1


def _name(m: Any, kind: Any, i: int, fallback: str) -> str:
    import mujoco

    return mujoco.mj_id2name(m, kind, i) or f"{fallback}{i}"


def joint_name(m: Any, j: int) -> str:
    """Joint ``j``'s name; an unnamed one: ``<body>Joint_<k>``, the k-th joint of its body (Pinocchio's naming)."""
    import mujoco

    b = int(m.jnt_bodyid[j])
    return mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) or (
        f"{_name(m, mujoco.mjtObj.mjOBJ_BODY, b, 'body')}Joint_{j - int(m.body_jntadr[b])}"
    )


class Band(NamedTuple):
    """A fixed tendon's band: configurations with ``lower <= sum coefficient * q[joint] <= upper`` are kept."""

    source: str
    coefficients: tuple[tuple[str, float], ...]
    lower: float
    upper: float

    def describe(self) -> str:
        """``'0.01 <= FFJ0 - 1.1418 * FFJ1 <= 0.02'``."""
        terms = " + ".join(f"{a:g} * {j}" for j, a in self.coefficients).replace("+ -", "- ")
        return f"{self.lower:g} <= {terms} <= {self.upper:g}"


#: A fixed tendon whose limits leave a band at most this fraction of its span over its joints' limits couples them.
TENDON_BAND_TOLERANCE = 0.1


def _tendon(m: Any, t: int, name: str) -> dict[int, float]:
    """``{joint id: coefficient}`` of fixed tendon ``t`` (ModelError: spatial, a coefficient or range not finite)."""
    out: dict[int, float] = {}
    bounds = [float(v) for v in m.tendon_range[t]] if m.tendon_limited[t] else []
    for w in range(int(m.tendon_adr[t]), int(m.tendon_adr[t] + m.tendon_num[t])):
        if int(m.wrap_type[w]) != WRAP_JOINT:
            raise ModelError(f"MJCF equality constraint names tendon {name!r}, which is spatial, not fixed")
        c = float(m.wrap_prm[w])
        if not all(math.isfinite(v) for v in (c, *bounds)):
            what = f"range {bounds}" if math.isfinite(c) else f"joint coefficient {c}"
            raise ModelError(f"MJCF tendon {name!r} has a {what} that is not finite; give finite numbers")
        out[int(m.wrap_objid[w])] = out.get(int(m.wrap_objid[w]), 0.0) + c
    return out


def narrow_tendons(m: Any, tolerance: float) -> list[tuple[str, dict[int, float], float, float, float]]:
    """``(name, {joint id: coefficient}, lower, upper, span)`` of the limited fixed tendons over several limited
    joints whose band is at most ``tolerance`` of their span (none when ``tolerance`` is negative).
    """  # noqa: D205
    import mujoco

    out = []
    for t in range(m.ntendon):
        name = _name(m, mujoco.mjtObj.mjOBJ_TENDON, t, "tendon")
        if not m.tendon_limited[t] or any(int(m.wrap_type[w]) != WRAP_JOINT for w in range(
                int(m.tendon_adr[t]), int(m.tendon_adr[t] + m.tendon_num[t]))):  # fmt: skip
            continue
        coefs = _tendon(m, t, name)
        if len(coefs) < 2 or not all(m.jnt_limited[j] for j in coefs):
            continue
        lo, hi = (float(v) for v in m.tendon_range[t])
        span = sum(abs(a) * float(m.jnt_range[j][1] - m.jnt_range[j][0]) for j, a in coefs.items())
        if hi - lo <= tolerance * span:
            out.append((name, coefs, lo, hi, span))
    return out


def tendon_bands(m: Any, kept: set[int], tolerance: float = TENDON_BAND_TOLERANCE) -> tuple[Band, ...]:
    """The narrow fixed tendons over joints of the built model, kept as bands (``--keep-tendon-bands``)."""
    bands = []
    for name, coefs, lo, hi, _ in narrow_tendons(m, tolerance):
        if set(coefs) <= kept:
            bands.append(Band(f"tendon {name!r}", tuple((joint_name(m, j), a) for j, a in coefs.items()), lo, hi))
            logger.info("fixed tendon %r kept as a band: %s", name, bands[-1].describe())
    return tuple(bands)


def _equations(m: Any, kept: set[int], tolerance: float) -> list[tuple[dict[int, float], float, str]]:
    """Linear equations ``sum a_j q_j = b`` over joint ids, each with the equality or tendon it comes from.

    Narrow tendon bands (within ``tolerance``) are equations at their centre; a negative ``tolerance`` keeps none.
    """
    import mujoco

    eqs: list[tuple[dict[int, float], float, str]] = []
    for k in range(m.neq):
        kind, name = int(m.eq_type[k]), _name(m, mujoco.mjtObj.mjOBJ_EQUALITY, k, "equality")
        if kind not in (int(mujoco.mjtEq.mjEQ_JOINT), int(mujoco.mjtEq.mjEQ_TENDON)) or not m.eq_active0[k]:
            continue
        coef = [float(v) for v in m.eq_data[k][:5]]
        if not all(math.isfinite(c) for c in coef):
            raise ModelError(f"MJCF equality {name!r} has a polycoef that is not finite: {coef}")
        if any(c != 0.0 for c in coef[2:]):
            raise ModelError(
                f"MJCF equality {name!r} is not linear (polycoef {coef}); hand_design couples joints linearly"
            )
        c0, c1 = coef[:2]
        ids = [i for i in (int(m.eq_obj1id[k]), int(m.eq_obj2id[k])) if i >= 0]
        if kind == int(mujoco.mjtEq.mjEQ_JOINT):
            sides = [({i: 1.0}, float(m.qpos0[m.jnt_qposadr[i]])) for i in ids]
            what = f"equality {name!r}"
        else:
            tendon = [_tendon(m, i, _name(m, mujoco.mjtObj.mjOBJ_TENDON, i, "tendon")) for i in ids]
            sides = [(t, float(m.tendon_length0[i])) for t, i in zip(tendon, ids)]
            what = f"tendon equality {name!r}"
        (first, ref1), (second, ref2) = [*sides, ({}, 0.0)][:2]
        coefs = dict(first)
        for j, a in second.items():
            coefs[j] = coefs.get(j, 0.0) - c1 * a
        eqs.append((coefs, c0 + ref1 - c1 * ref2, what))
    for name, coefs, lo, hi, span in narrow_tendons(m, tolerance):
        logger.info(
            "fixed tendon %r limited to [%g, %g], %.1f%% of its span: a coupling at the band's centre",
            name, lo, hi, 100 * (hi - lo) / span,
        )  # fmt: skip
        eqs.append((coefs, 0.5 * (lo + hi), f"tendon {name!r} (band centre)"))
    return [e for e in eqs if set(e[0]) & kept]


def mujoco_couplings(
    m: Any, kept: set[int], tolerance: float = TENDON_BAND_TOLERANCE
) -> dict[str, tuple[str, float, float, str]]:
    """``{joint: (driver, scale, offset, source)}`` of the couplings MuJoCo's equalities and narrow tendons impose.

    Each equation makes its most distal free joint (``joint1`` of a joint equality) depend on the others; the
    dependents are then expressed in the independent joints. ``kept``: ids of the joints in the built model.
    ModelError: a non-linear or non-finite polycoef, a spatial tendon, joints outside the model, a cycle, or a joint
    left depending on several joints or on none.
    """
    name = functools.partial(joint_name, m)
    defined: dict[int, tuple[dict[int, float], float, str]] = {}  # q_d = b + sum c_k q_k
    for coefs, rhs, what in _equations(m, kept, tolerance):
        if not set(coefs) <= kept:
            raise ModelError(f"MJCF {what} couples joints outside the hand: {sorted(name(j) for j in coefs)}")
        free = [j for j, a in coefs.items() if a != 0.0 and j not in defined]
        if not free:
            raise ModelError(f"MJCF {what} forms a coupling cycle over joints {sorted(name(j) for j in coefs)}")
        d = free[0] if what.startswith("equality") and free[0] == next(iter(coefs)) else max(free)
        a = coefs[d]
        defined[d] = ({j: -c / a for j, c in coefs.items() if j != d and c != 0.0}, rhs / a, what)

    def resolve(j: int, seen: tuple[int, ...]) -> tuple[dict[int, float], float]:
        if j not in defined:
            return {j: 1.0}, 0.0
        if j in seen:
            raise ModelError(f"MJCF couplings form a cycle: {' -> '.join(name(k) for k in (*seen, j))}")
        coefs, const, _ = defined[j]
        out: dict[int, float] = {}
        for k, c in coefs.items():
            sub, b = resolve(k, (*seen, j))
            const += c * b
            for i, v in sub.items():
                out[i] = out.get(i, 0.0) + c * v
        return {i: v for i, v in out.items() if abs(v) > 1e-15}, const

    result: dict[str, tuple[str, float, float, str]] = {}
    for j, (_, _, what) in defined.items():
        coefs, const = resolve(j, ())
        if len(coefs) != 1:
            drivers = sorted(name(k) for k in coefs) or "no joint"
            raise ModelError(
                f"MJCF {what} makes joint {name(j)!r} depend on {drivers}; hand_design couples a joint to one driver"
            )
        ((driver, scale),) = coefs.items()
        result[name(j)] = (name(driver), scale, const, what)
    return result
