"""The one reader of a hand's TOML table: ``[[hand]]`` of ``compare``, ``[hand]`` of ``optimise``.

The keys are listed in docs/method.md ("Any template: a hand engineer's own Xacro") and in :data:`_SCHEMA`.
"""

from __future__ import annotations

import contextlib
import math
import re
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from ..collisions import HandGeometry, check_collisions
from ..exceptions import ConfigError, HandDesignError, InvalidParameterError
from ..model import HandModel
from ..sampling import VOXELS_PER_REACH, Sampling
from ..sources import models
from ..sources.load import HandSource, model_kind
from ..spec import HandSpec
from ..terms import MEAN
from . import schema
from .schema import Key, Pair, Table, Triple, parse_toml, positive, read_config_text

#: Prefix of a model path inside the example-robot-data package.
ERD_PREFIX = "example-robot-data:"
_NAME = re.compile(r"[A-Za-z0-9_.-]{1,64}")


@dataclass(frozen=True)
class HandEntry:
    """One hand table, checked (angles still in degrees, as written); ``key`` is its key in the file (``hand[2]``)."""

    name: str
    model: Path
    tips: tuple[str, ...]
    thumb: str | None = None
    base: str | None = None
    body: str | None = None
    keep_tendon_bands: bool = False
    collisions: str = "none"
    skip_missing_geometry: bool = False
    hold: dict[str, float] = field(default_factory=dict)
    ranges: dict[str, tuple[float, float]] = field(default_factory=dict)
    tip_offsets: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    step_deg: float = 10.0
    voxel: float | None = None
    length: float | None = None
    fit_step: bool = True
    mimic: dict[str, tuple[str, float, float]] = field(default_factory=dict)
    pad_normals: dict[str, tuple[float, ...] | str] = field(default_factory=dict)
    args: dict[str, str | float | int | bool] = field(default_factory=dict)
    finger_terms: str = MEAN
    non_flexion: tuple[str, ...] = ()
    voxels_per_reach: float = VOXELS_PER_REACH
    key: str = "hand"

    def load(self) -> HandModel:
        """The hand model (errors name this hand, see :func:`about_hand`)."""
        with about_hand(self):
            source = HandSource(self.model, dict(self.args), dict(self.mimic), self.body, self.keep_tendon_bands)
            hand = HandModel.load(source)
            if self.collisions != "none":
                hand.collision_geometry = HandGeometry.of(hand, skip_missing=self.skip_missing_geometry)
            return hand

    def spec(self, hand: HandModel) -> HandSpec:
        """The spec of this hand on its loaded model: holds and ranges in radians (model units if prismatic)."""
        with about_hand(self):

            def value(joint: str, deg: float) -> float:
                hand.check_sampled(joint, "value")
                return deg if hand.joint_kind(joint) == "prismatic" else math.radians(deg)

            return HandSpec.from_tips(
                self.tips,
                thumb=self.thumb,
                base=self.base,
                hold={j: value(j, v) for j, v in self.hold.items()},
                ranges={j: (value(j, lo), value(j, hi)) for j, (lo, hi) in self.ranges.items()},
                tip_offsets=self.tip_offsets,
                pad_normals=self.pad_normals,
                finger_terms=self.finger_terms,
                non_flexion=self.non_flexion,
            )

    def sampling(self, **changes: Any) -> Sampling:
        """The sampling of this hand (its step, voxel, length and fit_step), with ``changes`` over it."""
        base = Sampling(
            step=math.radians(self.step_deg), voxel_size=self.voxel, length=self.length, fit_step=self.fit_step,
            voxels_per_reach=self.voxels_per_reach, collisions=self.collisions,
        )  # fmt: skip
        with about_hand(self):
            return replace(base, **changes)


@contextlib.contextmanager
def about_hand(entry: HandEntry) -> Iterator[None]:
    """Re-raise a library error from the block with the hand's name and key in front of its message."""
    try:
        yield
    except HandDesignError as exc:
        prefix = f"hand {entry.name!r} ({entry.key}): "
        if not str(exc).startswith(prefix):
            exc.args = (prefix + str(exc), *exc.args[1:])
        raise


def example_robot_data_dir() -> Path:
    """The data folder of the installed ``example-robot-data`` package (ConfigError when it is not installed)."""
    found = models.example_robot_data_dir()
    if found is None:
        raise ConfigError(
            None,
            "example-robot-data is not installed; install it with `pip install example-robot-data` "
            "(or `pip install 'hand_design[models]'`)",
        )
    return found


def _nonempty(value: str | tuple[str, ...]) -> None:
    """Check: no name of ``value`` is empty."""
    if "" in (value if isinstance(value, tuple) else (value,)):
        raise InvalidParameterError(f"{value!r}: a name must not be empty", value=value)


def _table(key: str, value: Any) -> Mapping[str, Any]:
    if not isinstance(value, dict):
        raise ConfigError.wrong_type(key, value, "a table")
    return value


def _one(tp: Any, check: Callable[[Any], object] | None = None) -> Callable[[str, Any, Path], Any]:
    """The parser of a key of type ``tp`` (a schema :class:`~hand_design.study.schema.Key`)."""
    return lambda k, v, _: Key(k, tp, check).read(k, v)


def _each(parse: Callable[[str, Any], Any]) -> Callable[[str, Any, Path], Any]:
    """The parser of a table of named entries, each parsed by ``parse(key, value)``."""
    return lambda k, v, _: {name: parse(f"{k}.{name}", x) for name, x in _table(k, v).items()}


def _normal(key: str, value: Any) -> tuple[float, ...] | str:
    if value in ("flexion", "-flexion"):
        return str(value)
    if not isinstance(value, list):
        raise ConfigError.wrong_type(key, value, 'a list of 3 numbers, "flexion" or "-flexion"')
    v = Key(key, Triple).read(key, value)
    if math.hypot(*v) <= 1e-12:
        raise ConfigError(key, f"{value!r} is zero; a pad normal needs a direction", value=value)
    return v


_MIMIC = Table("mimic", {k: Key(k, str if k == "joint" else float) for k in ("joint", "multiplier", "offset")})


def _mimic(key: str, value: Any) -> tuple[str, float, float]:
    got = schema.read({key: _MIMIC}, {key: value})["mimic"]
    if "joint" not in got:
        raise ConfigError(f"{key}.joint", "is required")
    return (got["joint"], got.get("multiplier", 1.0), got.get("offset", 0.0))


def _patterns(key: str, value: Any, _: Path) -> tuple[str, ...]:
    if not isinstance(value, list) or not all(isinstance(x, str) and x for x in value):
        raise ConfigError.wrong_type(key, value, "a list of joint-name patterns (e.g. ['*_abd'])")
    return tuple(value)


def _argument(key: str, value: Any) -> str | float | int | bool:
    if isinstance(value, (str, bool, int, float)) and not (isinstance(value, float) and not math.isfinite(value)):
        return value
    raise ConfigError.wrong_type(key, value, "a string, number or boolean")


def _model_path(key: str, value: Any, root: Path) -> Path:
    text = Key(key, str, _nonempty).read(key, value)
    if text.startswith(ERD_PREFIX):
        return example_robot_data_dir() / text[len(ERD_PREFIX) :]
    installed = models.installed_path(text)  # myosuite:..., gymnasium-robotics:..., fourier-robot-descriptions:...
    if installed is not None:
        return installed
    path = Path(text)
    return path if path.is_absolute() else root / path


_NAME_KEY, _POSITIVE = _one(str, _nonempty), _one(float, positive)
#: Schema of a hand table: key -> (required, parser(dotted key, value, root)).
_SCHEMA: dict[str, tuple[bool, Callable[[str, Any, Path], Any]]] = {
    "name": (True, _NAME_KEY),
    "model": (True, _model_path),
    "args": (False, _each(_argument)),
    "tips": (True, _one(tuple[str, ...], _nonempty)),
    "thumb": (False, _NAME_KEY),
    "finger_terms": (False, _NAME_KEY),
    "base": (False, _NAME_KEY),
    "body": (False, _NAME_KEY),
    "keep_tendon_bands": (False, _one(bool)),
    "collisions": (False, _one(str, check_collisions)),
    "skip_missing_geometry": (False, _one(bool)),
    "hold": (False, _each(Key("hold", float).read)),
    "ranges": (False, _each(Key("ranges", Pair).read)),
    "tip_offsets": (False, _each(Key("tip_offsets", Triple).read)),
    "step_deg": (False, _POSITIVE),
    "voxel": (False, _POSITIVE),
    "length": (False, _POSITIVE),
    "fit_step": (False, _one(bool)),
    "mimic": (False, _each(_mimic)),
    "pad_normal": (False, _each(_normal)),
    "non_flexion": (False, _patterns),
    "voxels_per_reach": (False, _POSITIVE),
}
#: Fields of :class:`HandEntry` named differently from their key.
_FIELDS = {"pad_normal": "pad_normals"}


def _check_names(prefix: str, values: Mapping[str, Any]) -> None:
    """The cross-key checks of one table: the thumb, finger_terms, pad normals, args."""
    tips, thumb = values["tips"], values.get("thumb")
    if len(set(tips)) != len(tips):
        raise ConfigError(f"{prefix}.tips", f"{list(tips)} list a tip twice")
    if thumb is not None and thumb in tips:
        raise ConfigError(
            f"{prefix}.thumb", f"{thumb!r} is also listed in tips; tips are the fingers that oppose the thumb"
        )
    agg = values.get("finger_terms", MEAN)
    if agg != MEAN and agg not in tips:
        raise ConfigError(f"{prefix}.finger_terms", f"{agg!r} is not one of {[MEAN, *tips]}", value=agg)
    for key, field_ in (("pad_normal", "pad_normals"), ("tip_offsets", "tip_offsets")):
        for frame in values.get(field_, {}):
            if frame not in {*tips, thumb}:
                raise ConfigError(f"{prefix}.{key}.{frame}", f"{frame!r} is not a tip of this hand (tips and thumb)")
    if values.get("args") and model_kind(values["model"]) != "xacro":
        name = next(iter(values["args"]))
        raise ConfigError(
            f"{prefix}.args.{name}",
            f"the model {values['model'].name!r} is no Xacro template (*.xacro); args apply only to templates",
        )
    if not _NAME.fullmatch(values["name"]):
        raise ConfigError(f"{prefix}.name", f"{values['name']!r} must match [A-Za-z0-9_.-]{{1,64}}")


def read_hand_table(table: Mapping[str, Any], *, prefix: str = "hand", root: Path | str = ".") -> HandEntry:
    """Check one hand table (key ``prefix`` in the file; model paths from ``root``); ConfigErrors name the key."""
    if not isinstance(table, Mapping):
        raise ConfigError.wrong_type(prefix, table, "a table")
    values: dict[str, Any] = {}
    for key, value in table.items():
        if key not in _SCHEMA:
            raise ConfigError.unknown_key(f"{prefix}.{key}", list(_SCHEMA))
        values[_FIELDS.get(key, key)] = _SCHEMA[key][1](f"{prefix}.{key}", value, Path(root))
    for key, (required, _) in _SCHEMA.items():
        if required and key not in values:
            raise ConfigError(f"{prefix}.{key}", "is required")
    _check_names(prefix, values)
    return HandEntry(**values, key=prefix)


def load_comparison(path: str | Path) -> tuple[list[HandEntry], str | None]:
    """The ``[[hand]]`` tables of a file (model paths relative to it) and its optional ``reference = "NAME"``.

    The file is UTF-8, at most 1 MiB; the reference is the hand the others are measured against.

    Raises:
        ConfigError: An unknown, missing or malformed key; two hands of one name; a reference naming no hand.

    """
    p = Path(path)
    doc = parse_toml(read_config_text(p), str(p))
    for key in doc:
        if key not in ("hand", "reference"):
            raise ConfigError.unknown_key(key, ["hand", "reference"])
    hands = doc.get("hand")
    if not isinstance(hands, list) or not hands or not all(isinstance(h, dict) for h in hands):
        raise ConfigError.wrong_type("hand", hands, "one or more [[hand]] tables")
    out: list[HandEntry] = []
    for i, table in enumerate(hands):
        entry = read_hand_table(table, prefix=f"hand[{i}]", root=p.parent)
        if entry.name in {h.name for h in out}:
            raise ConfigError(f"hand[{i}].name", f"{entry.name!r} names two hands")
        out.append(entry)
    reference = doc.get("reference")
    if reference is not None and reference not in [h.name for h in out]:
        raise ConfigError("reference", f"{reference!r} is not one of the hands {[h.name for h in out]}")
    return out, reference


def load_hand_tables(path: str | Path) -> list[HandEntry]:
    """The ``[[hand]]`` tables of a file (see :func:`load_comparison`)."""
    return load_comparison(path)[0]
