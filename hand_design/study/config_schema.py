"""The study configuration's TOML document, table by table (:data:`SCHEMA`), with the checks of its keys."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from ..collisions import check_collisions
from ..engines import check_engine
from ..exceptions import InvalidParameterError
from ..orientation import MAX_BINS
from ..params import FINGER_JOINT_LABELS, FINGER_NAMES, THUMB_JOINT_LABELS, JointRange
from .pairs import check_overlap_term
from .schema import Key, Numbers, Pair, Table, Triple, distinct, every, non_negative, positive


def _ranges_of(chain: str, labels: tuple[str, ...]) -> Callable[[Any], None]:
    """Check: each ``[lower, upper]`` pair (degrees) of the joints ``labels`` has lower <= upper."""

    def check(value: Any) -> None:
        for label, (lo, hi) in zip(labels, value):
            JointRange(lo, hi).check(f"{chain} {label} (degrees)")

    return check


def _joint_ranges(pairs: tuple[Pair, ...]) -> tuple[JointRange, ...]:
    return tuple(JointRange(lo, hi) for lo, hi in pairs)


def _range_pairs(ranges: tuple[JointRange, ...]) -> tuple[Pair, ...]:
    return tuple((r.lower, r.upper) for r in ranges)


def _orientation_bins(count: float) -> None:
    """Check: 0 (no orientation bins) or a whole number in [2, MAX_BINS]."""
    if count != 0 and not (count.is_integer() and 2 <= count <= MAX_BINS):
        raise InvalidParameterError(
            f"{count!r} must be 0 (no orientation bins) or a whole number in [2, {MAX_BINS}]",
            name="orientation_bins",
            value=count,
        )


def _opposition_deg(angle: float) -> None:
    """Check: an opposition tolerance in [0, 180] degrees."""
    if not 0 <= angle <= 180:
        raise InvalidParameterError(f"{angle!r} must be in [0, 180] degrees", name="opposition", value=angle)


ThumbRanges = tuple[Pair, Pair, Pair, Pair, Pair]
FingerRanges = tuple[Pair, Pair, Pair, Pair]

#: The TOML document, table by table, in the order :meth:`StudyConfig.to_toml` writes them.
SCHEMA: dict[str, Table] = {
    "hand": Table(
        "hand",
        {
            "thumb_length": Key("thumb_length", float, positive),
            "finger_length": Key("finger_length", float, positive),
            "thumb_a0": Key("thumb_a0", float, positive),
            "thumb_a1": Key("thumb_a1", float, positive),
            "finger_d": Key("finger_d", float, positive),
            "reference_thumb": Key("thumb", Triple),
            "reference_finger": Key("finger", Triple),
            "collision_radius": Key("collision_radius", float, non_negative, omit=0.0),
        },
    ),
    "hand.layout": Table("hand.layout", {f: Key(f, float) for f in FINGER_NAMES}),
    "hand.joint_ranges_deg": Table(
        "hand",
        {
            chain: Key(f"{chain}_ranges", tp, _ranges_of(chain, labels), True, _joint_ranges, _range_pairs)
            for chain, tp, labels in (
                ("thumb", ThumbRanges, THUMB_JOINT_LABELS),
                ("finger", FingerRanges, FINGER_JOINT_LABELS),
            )
        },
    ),
    "hand.flexion": Table(
        "hand",
        {c: Key(f"{c}_flexion", tuple[(bool,) * n]) for c, n in (("thumb", 5), ("finger", 4))},  # type: ignore[misc]
    ),
    "designs": Table(
        "",
        {
            "length_step": Key("length_step", float, positive),
            "minimum": Key("minimum", float, positive),
            "design_ordered": Key("design_ordered", bool),
            "normalisation_ordered": Key("normalisation_ordered", bool),
        },
    ),
    "sampling": Table(
        "metrics",
        {
            "thumb_step_deg": Key("thumb_step", float, positive, degrees=True),
            "finger_step_deg": Key("finger_step", float, positive, degrees=True),
            "voxel_size": Key("voxel_size", float, positive),
            "voxel_eps": Key("eps", float, non_negative),
            "sensitivity_hold_deg": Key("sensitivity_hold", float, degrees=True),
            "first_joint_invariance": Key("first_joint_invariance", bool),
            "engine": Key("engine", str, check_engine),
            "orientation_bins": Key("bins", float, _orientation_bins, make=int),
            "opposition_deg": Key("opposition", float, _opposition_deg, degrees=True),
            "collisions": Key("collisions", str, check_collisions, omit="none"),
        },
    ),
    "search": Table(
        "",
        {
            "tie_tolerance": Key("tie_tolerance", float, non_negative),
            "overlap_term": Key("overlap_term", str, check_overlap_term),
        },
    ),
    "cases": Table("cases", entries=Key("weights", Numbers)),  # checked by weight_cases.check_weights
    "resolution": Table(
        "resolution",
        {
            "voxel_sizes": Key("voxel_sizes", Numbers, every(positive, distinct)),
            "joint_steps_deg": Key("joint_steps", Numbers, every(positive, distinct), degrees=True),
            "tolerance": Key("tolerance", float, non_negative),
            "thumb": Key("thumb", Triple),
            "finger": Key("finger", Triple),
        },
    ),
}
