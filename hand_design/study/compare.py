"""``compare``: several hand models side by side, in size-normalised metrics.

A ``hands.toml`` holds one ``[[hand]]`` table per hand:

.. code-block:: toml

    [[hand]]
    name = "allegro"                       # unique; [A-Za-z0-9_.-]+
    model = "path/to/allegro.urdf"         # URDF or MJCF (.xml); relative to the TOML file,
                                           # or "example-robot-data:robots/..." inside that package
    thumb = "link_15.0_tip"                # optional: overlaps are the thumb's with every tip
    tips = ["link_3.0_tip", "link_7.0_tip"]
    base = "palm"                          # optional: frame to evaluate from
    hold = { joint_a = 0.0 }               # optional: degrees (model units for prismatic joints)
    ranges = { joint_b = [-90, 90] }       # optional: degrees
    tip_offsets = { frame = [0, 0, 0.02] } # optional: model units
    pad_normal = { frame = [1, 0, 0], other = "flexion" }  # optional: pad normal in the tip frame,
                                           # or "flexion" (see hand_design.model.flexion_normal)
    step_deg = 10                          # optional (default 10)
    voxel = 0.004                          # optional (default: largest reach / 40)
    length = 0.1                           # optional (default: mean base-to-tip distance at mid-range)
    fit_step = true                        # optional (default true)
    mimic = { j2 = { joint = "j1", multiplier = 1.0, offset = 0.0 } }  # optional: fix <mimic> tags

Every hand is evaluated by :func:`hand_design.hand_metrics.evaluate_hand`. Tips with a
pad normal get a reachability index, and when the thumb has one too an opposable
overlap (``compare --bins K --opposition DEG`` set the orientation bins).
"""

from __future__ import annotations

import csv
import io
import math
import re
import sys
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from .._io import atomic_write_text
from ..exceptions import ConfigError, InvalidParameterError
from ..hand_metrics import HandMetrics, evaluate_hand
from ..model import HandModel
from ..orientation import DEFAULT_BINS, DEFAULT_OPPOSITION
from ..sources import models
from .compare_figures import write_compare_figures

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: Prefix of a model path inside the example-robot-data package.
ERD_PREFIX = "example-robot-data:"
_NAME = re.compile(r"[A-Za-z0-9_.-]+")


@dataclass(frozen=True)
class HandEntry:
    """One ``[[hand]]`` table, checked (angles still in degrees, as written)."""

    name: str
    model: Path
    tips: tuple[str, ...]
    thumb: str | None = None
    base: str | None = None
    hold: dict[str, float] = field(default_factory=dict)
    ranges: dict[str, tuple[float, float]] = field(default_factory=dict)
    tip_offsets: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    step_deg: float = 10.0
    voxel: float | None = None
    length: float | None = None
    fit_step: bool = True
    mimic: dict[str, tuple[str, float, float]] = field(default_factory=dict)
    pad_normals: dict[str, tuple[float, ...] | str] = field(default_factory=dict)


def example_robot_data_dir() -> Path:
    """The data folder of the installed ``example-robot-data`` package (``.../share/example-robot-data``).

    Raises:
        ConfigError: The package is not installed (``pip install example-robot-data``).

    """
    found = models.example_robot_data_dir()
    if found is None:
        raise ConfigError(
            None,
            "example-robot-data is not installed; install it with `pip install example-robot-data` "
            "(or `pip install 'hand_design[models]'`)",
        )
    return found


def _key(prefix: str, key: str) -> str:
    return f"{prefix}.{key}"


def _number(prefix: str, key: str, value: Any, *, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError.wrong_type(_key(prefix, key), value, "a number")
    v = float(value)
    if not math.isfinite(v) or (positive and v <= 0):
        raise ConfigError(_key(prefix, key), f"{value!r} must be a finite number{' > 0' if positive else ''}")
    return v


def _string(prefix: str, key: str, value: Any) -> str:
    if not isinstance(value, str) or not value:
        raise ConfigError.wrong_type(_key(prefix, key), value, "a non-empty string")
    return value


def _table(prefix: str, key: str, value: Any) -> Mapping[str, Any]:
    if not isinstance(value, dict):
        raise ConfigError.wrong_type(_key(prefix, key), value, "a table")
    return value


def _vector(prefix: str, key: str, value: Any, n: int) -> tuple[float, ...]:
    if not isinstance(value, list) or len(value) != n:
        raise ConfigError.wrong_type(_key(prefix, key), value, f"a list of {n} numbers")
    return tuple(_number(prefix, f"{key}[{i}]", v) for i, v in enumerate(value))


#: Schema of a [[hand]] table: key -> (required, parser(prefix, key, value, root)).
_SCHEMA: dict[str, tuple[bool, Callable[[str, str, Any, Path], Any]]] = {
    "name": (True, lambda p, k, v, _: _string(p, k, v)),
    "model": (True, lambda p, k, v, root: _model_path(p, k, v, root)),
    "tips": (True, lambda p, k, v, _: _tips(p, k, v)),
    "thumb": (False, lambda p, k, v, _: _string(p, k, v)),
    "base": (False, lambda p, k, v, _: _string(p, k, v)),
    "hold": (False, lambda p, k, v, _: {j: _number(p, f"{k}.{j}", x) for j, x in _table(p, k, v).items()}),
    "ranges": (False, lambda p, k, v, _: {j: _vector(p, f"{k}.{j}", x, 2) for j, x in _table(p, k, v).items()}),
    "tip_offsets": (False, lambda p, k, v, _: {f: _vector(p, f"{k}.{f}", x, 3) for f, x in _table(p, k, v).items()}),
    "step_deg": (False, lambda p, k, v, _: _number(p, k, v, positive=True)),
    "voxel": (False, lambda p, k, v, _: _number(p, k, v, positive=True)),
    "length": (False, lambda p, k, v, _: _number(p, k, v, positive=True)),
    "fit_step": (False, lambda p, k, v, _: _bool(p, k, v)),
    "mimic": (False, lambda p, k, v, _: {j: _mimic(p, f"{k}.{j}", x) for j, x in _table(p, k, v).items()}),
    "pad_normal": (False, lambda p, k, v, _: {f: _normal(p, f"{k}.{f}", x) for f, x in _table(p, k, v).items()}),
}
#: Fields of :class:`HandEntry` named differently from their key.
_FIELDS = {"pad_normal": "pad_normals"}


def _normal(prefix: str, key: str, value: Any) -> tuple[float, ...] | str:
    if value == "flexion":
        return "flexion"
    if not isinstance(value, list) or len(value) != 3:
        raise ConfigError.wrong_type(_key(prefix, key), value, 'a list of 3 numbers, or "flexion"')
    v = tuple(_number(prefix, f"{key}[{i}]", x) for i, x in enumerate(value))
    if math.hypot(*v) <= 1e-12:
        raise ConfigError(_key(prefix, key), f"{value!r} is zero; a pad normal needs a direction", value=value)
    return v


def _mimic(prefix: str, key: str, value: Any) -> tuple[str, float, float]:
    table = _table(prefix, key, value)
    for k in table:
        if k not in ("joint", "multiplier", "offset"):
            raise ConfigError.unknown_key(_key(prefix, f"{key}.{k}"), ["joint", "multiplier", "offset"])
    if "joint" not in table:
        raise ConfigError(_key(prefix, f"{key}.joint"), "is required")
    return (
        _string(prefix, f"{key}.joint", table["joint"]),
        _number(prefix, f"{key}.multiplier", table.get("multiplier", 1.0)),
        _number(prefix, f"{key}.offset", table.get("offset", 0.0)),
    )


def _bool(prefix: str, key: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise ConfigError.wrong_type(_key(prefix, key), value, "true or false")
    return value


def _tips(prefix: str, key: str, value: Any) -> tuple[str, ...]:
    if not isinstance(value, list) or not value:
        raise ConfigError.wrong_type(_key(prefix, key), value, "a non-empty list of frame names")
    return tuple(_string(prefix, f"{key}[{i}]", t) for i, t in enumerate(value))


def _model_path(prefix: str, key: str, value: Any, root: Path) -> Path:
    text = _string(prefix, key, value)
    if text.startswith(ERD_PREFIX):
        return example_robot_data_dir() / text[len(ERD_PREFIX) :]
    path = Path(text)
    return path if path.is_absolute() else root / path


def parse_hands(doc: Mapping[str, Any], root: Path) -> list[HandEntry]:
    """Check a parsed ``hands.toml``: ``[[hand]]`` tables only, every key known and of its type.

    Raises:
        ConfigError: The message names the key (``hand[2].tips``, ...).

    """
    for key in doc:
        if key != "hand":
            raise ConfigError.unknown_key(key, ["hand"])
    hands = doc.get("hand")
    if not isinstance(hands, list) or not hands or not all(isinstance(h, dict) for h in hands):
        raise ConfigError.wrong_type("hand", hands, "one or more [[hand]] tables")
    out: list[HandEntry] = []
    for i, table in enumerate(hands):
        prefix = f"hand[{i}]"
        values: dict[str, Any] = {}
        for key, value in table.items():
            if key not in _SCHEMA:
                raise ConfigError.unknown_key(_key(prefix, key), list(_SCHEMA))
            values[_FIELDS.get(key, key)] = _SCHEMA[key][1](prefix, key, value, root)
        for key, (required, _) in _SCHEMA.items():
            if required and key not in values:
                raise ConfigError(_key(prefix, key), "is required")
        frames = {*values["tips"], values.get("thumb")}
        for frame in values.get("pad_normals", {}):
            if frame not in frames:
                raise ConfigError(
                    _key(prefix, f"pad_normal.{frame}"), f"{frame!r} is not a tip of this hand (tips and thumb)"
                )
        if not _NAME.fullmatch(values["name"]):
            raise ConfigError(_key(prefix, "name"), f"{values['name']!r} must match [A-Za-z0-9_.-]+")
        if values["name"] in {h.name for h in out}:
            raise ConfigError(_key(prefix, "name"), f"{values['name']!r} names two hands")
        out.append(HandEntry(**values))
    return out


def load_hands(path: str | Path) -> list[HandEntry]:
    """Read and check a ``hands.toml``.

    Raises:
        ConfigError: The file cannot be read or is not TOML.
        ConfigError: A key is unknown, missing or of the wrong type.

    """
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise ConfigError(None, f"cannot read {str(p)!r}: {exc.strerror or exc}") from None
    try:
        doc = tomllib.loads(data.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise ConfigError(None, f"{str(p)!r} is not UTF-8 text (byte {exc.start})") from None
    except (tomllib.TOMLDecodeError, RecursionError) as exc:
        raise ConfigError(None, f"{str(p)!r} is not valid TOML: {exc}") from None
    return parse_hands(doc, p.parent)


@dataclass(frozen=True)
class HandResult:
    """One compared hand: its entry, model and metrics, and the seconds it took."""

    entry: HandEntry
    hand: HandModel = field(repr=False)
    metrics: HandMetrics = field(repr=False)
    seconds: float


def evaluate_entry(entry: HandEntry, *, bins: int = DEFAULT_BINS, opposition: float = DEFAULT_OPPOSITION) -> HandResult:
    """Load and evaluate one hand of a ``hands.toml`` (``bins`` orientation bins, tolerance ``opposition`` [rad])."""
    t0 = time.perf_counter()
    hand = HandModel.load(entry.model, mimic=entry.mimic)

    def value(joint: str, deg: float) -> float:
        hand.check_sampled(joint, "value")
        return deg if hand.joint_kind(joint) == "prismatic" else math.radians(deg)

    metrics = evaluate_hand(
        hand,
        list(entry.tips),
        thumb=entry.thumb,
        base=entry.base,
        hold={j: value(j, v) for j, v in entry.hold.items()},
        ranges={j: (value(j, lo), value(j, hi)) for j, (lo, hi) in entry.ranges.items()},
        tip_offsets=entry.tip_offsets,
        pad_normals=entry.pad_normals,
        bins=bins,
        opposition=opposition,
        step=math.radians(entry.step_deg),
        voxel_size=entry.voxel,
        fit_step=entry.fit_step,
        length=entry.length,
    )
    return HandResult(entry, hand, metrics, time.perf_counter() - t0)


HANDS_COLUMNS = (
    "hand", "tip", "is_thumb", "joints", "rank", "measure", "configurations", "step_deg", "voxel_size",
    "length", "voxels", "volume", "volume_norm", "manipulability", "manipulability_norm", "sensitivity",
    "sensitivity_norm", "overlap", "overlap_norm", "reachability_index", "opposable", "opposable_norm",
    "opposable_fraction",
)  # fmt: skip


def _fraction(hm: HandMetrics, tip: str) -> float:
    """The opposable share of ``tip``'s overlap with the thumb (NaN for an empty overlap)."""
    ovr = hm.overlaps.get(tip, 0.0)
    return hm.opposable[tip] / ovr if ovr > 0 else math.nan


def hands_csv(results: list[HandResult]) -> str:
    """``hands.csv``: one row per hand and chain."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(HANDS_COLUMNS)
    for r in results:
        hm = r.metrics
        for tip, m in hm.chains.items():
            n = hm.normalised(tip)
            c = hm.definitions[tip]
            w.writerow(
                [
                    r.entry.name, tip, int(tip == hm.thumb), " ".join(c.joint_names), m.rank, m.measure,
                    m.n_configurations, repr(r.entry.step_deg), repr(hm.voxel_size), repr(hm.length), m.voxels.count,
                    repr(m.volume), repr(n["volume"]), repr(m.manipulability), repr(n["manipulability"]),
                    repr(m.sensitivity), repr(n["sensitivity"]), repr(hm.overlaps.get(tip, "")) if tip in hm.overlaps
                    else "", repr(n["overlap"]) if "overlap" in n else "",
                    repr(hm.reachability[tip]) if tip in hm.reachability else "",
                    repr(hm.opposable[tip]) if tip in hm.opposable else "",
                    repr(n["opposable"]) if "opposable" in n else "",
                    repr(_fraction(hm, tip)) if tip in hm.opposable and hm.overlaps.get(tip, 0.0) > 0 else "",
                ]
            )  # fmt: skip
    return buf.getvalue()


def report_md(results: list[HandResult], figures: list[str]) -> str:
    """``report.md``: per hand its settings, warnings and a table of raw and normalised metrics."""
    lines = ["# Hand comparison", ""]
    lines += [
        "Metrics per chain, raw (model units) and normalised by each hand's characteristic length L:",
        "volume / L^3, W / L^r (r the chain's rank), s / L, overlap with the thumb / L^3.",
        "Tips with a pad normal: R, the orientation reachability index (mean over the tip's voxels of the",
        "fraction of the orientation bins reached there), and, when the thumb has one too, the opposable",
        "overlap (the overlap's voxels where a thumb pad and the tip's pad can face each other) / L^3 and as a",
        "share of the overlap.",
        "",
    ]
    for r in results:
        hm = r.metrics
        lines += [
            f"## {r.entry.name}",
            "",
            f"- model: `{r.entry.model.name}`; base: `{r.entry.base or 'model root'}`; "
            f"thumb: `{hm.thumb or '-'}`; held: {', '.join(f'{j} = {v:g}' for j, v in r.entry.hold.items()) or 'none'}",
            f"- joint step {r.entry.step_deg:g} deg; voxel {hm.voxel_size:.4g} ({hm.voxel_source}); "
            f"L = {hm.length:.4g} ({hm.length_source}); {r.seconds:.1f} s",
        ]
        if hm.reachability:
            normals = ", ".join(
                f"{t} ({', '.join(f'{x:.3g}' for x in c.pad_normal_tip)})"
                for t, c in hm.definitions.items()
                if c.pad_normal_tip is not None
            )
            lines.append(
                f"- {hm.bins} orientation bins, opposition {math.degrees(hm.opposition):g} deg; pad normals: {normals}"
            )
        lines += [f"- warning: {w}" for w in hm.warnings]
        lines += [
            "",
            "| tip | joints | rank | configurations | W | W/L^r | volume | volume/L^3 | s | s/L | overlap/L^3 | R "
            "| opposable/L^3 | opposable/overlap |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for tip, m in hm.chains.items():
            n = hm.normalised(tip)
            ovr = f"{n['overlap']:.4g}" if "overlap" in n else "-"
            reach = f"{hm.reachability[tip]:.4g}" if tip in hm.reachability else "-"
            opp = "- | -"
            if tip in hm.opposable:
                share = f"{_fraction(hm, tip):.3g}" if hm.overlaps.get(tip, 0.0) > 0 else "-"
                opp = f"{n['opposable']:.4g} | {share}"
            lines.append(
                f"| {tip} | {hm.definitions[tip].dof} | {m.rank} | {m.n_configurations} | {m.manipulability:.4g} | "
                f"{n['manipulability']:.4g} | {m.volume:.4g} | {n['volume']:.4g} | {m.sensitivity:.4g} | "
                f"{n['sensitivity']:.4g} | {ovr} | {reach} | {opp} |"
            )
        lines.append("")
    if figures:
        lines += ["## Figures", ""] + [f"![{f}](figures/{f})" for f in figures] + [""]
    return "\n".join(lines)


def with_pad_normals(entries: list[HandEntry], pad_normals: Mapping[str, tuple[float, ...] | str]) -> list[HandEntry]:
    """``entries`` with ``pad_normals`` set (replacing the file's) in every hand that has the frame as a tip.

    Raises:
        InvalidParameterError: A frame is a tip (or thumb) of no hand.

    """
    for frame in pad_normals:
        if not any(frame in (*e.tips, e.thumb) for e in entries):
            names = sorted({t for e in entries for t in (*e.tips, *([e.thumb] if e.thumb else []))})
            raise InvalidParameterError(
                f"pad normal given for frame {frame!r}, which is a tip of no hand {names}",
                name="pad_normal",
                value=frame,
                fix=("pad_normal",),
            )
    out = []
    for e in entries:
        given = {f: v for f, v in pad_normals.items() if f in (*e.tips, e.thumb)}
        out.append(replace(e, pad_normals={**e.pad_normals, **given}) if given else e)
    return out


def compare_hands(
    path: str | Path,
    output: str | Path,
    *,
    progress: Callable[[str], None] | None = None,
    pad_normals: Mapping[str, tuple[float, ...] | str] | None = None,
    bins: int = DEFAULT_BINS,
    opposition: float = DEFAULT_OPPOSITION,
) -> list[HandResult]:
    """Evaluate every hand of ``path`` and write ``hands.csv``, ``report.md`` and figures under ``output``.

    Every hand is loaded and checked before anything is written. ``pad_normals``
    (``{frame: normal}``) set the pad normal of that tip frame in every hand that has
    it (over the file's); ``bins`` and ``opposition`` [rad] are those of every hand.
    """
    entries = with_pad_normals(load_hands(path), pad_normals or {})
    out = Path(output)
    results = []
    for i, entry in enumerate(entries, 1):
        results.append(evaluate_entry(entry, bins=bins, opposition=opposition))
        if progress is not None:
            progress(f"[{i}/{len(entries)}] {entry.name}: {len(entry.tips)} tips in {results[-1].seconds:.1f} s")
    out.mkdir(parents=True, exist_ok=True)
    figures = write_compare_figures(results, out / "figures")
    atomic_write_text(out / "hands.csv", hands_csv(results))
    atomic_write_text(out / "report.md", report_md(results, figures))
    return results
