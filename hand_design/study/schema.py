"""A small declarative TOML schema: tables of typed, checked keys that set attributes (errors name the key)."""

from __future__ import annotations

import contextlib
import json
import math
import sys
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, get_args

from .._io import read_bounded
from ..exceptions import ConfigError, HandDesignError, InvalidParameterError
from ..params import to_degrees

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: Array types of :class:`Key` (``tuple[float, ...]`` is any non-empty length).
Triple = tuple[float, float, float]
Numbers = tuple[float, ...]
Pair = tuple[float, float]

_KEEP = object()  # Key.omit of a key always written

#: Largest configuration file read (bytes); the paper's study is 2 KiB.
MAX_CONFIG_BYTES = 2**20


def positive(value: Any) -> None:
    """Check: every number of ``value`` is > 0."""
    if not all(x > 0 for x in _floats(value)):
        raise InvalidParameterError(f"{_show(value)} must be > 0")


def non_negative(value: Any) -> None:
    """Check: every number of ``value`` is >= 0."""
    if not all(x >= 0 for x in _floats(value)):
        raise InvalidParameterError(f"{_show(value)} must be >= 0")


def distinct(value: Any) -> None:
    """Check: no number of ``value`` appears twice."""
    xs = list(_floats(value))
    if len(set(xs)) != len(xs):
        raise InvalidParameterError(f"{_show(value)} has repeated values; each must appear once")


def every(*checks: Callable[[Any], object]) -> Callable[[Any], None]:
    """Check: each of ``checks``, in order."""

    def check(value: Any) -> None:
        for c in checks:
            c(value)

    return check


@contextlib.contextmanager
def about(key: str) -> Iterator[None]:
    """Re-raise a library error from the block as a ConfigError naming ``key``."""
    try:
        yield
    except ConfigError:
        raise
    except HandDesignError as exc:
        raise ConfigError(key, str(exc)) from exc


@dataclass(frozen=True)
class Key:
    """One TOML key: the attribute it sets, its type (``float``, ``int``, ``bool``, ``str`` or a ``tuple[...]``).

    ``check`` raises a HandDesignError on an impossible value (in TOML units); ``degrees``: degrees in TOML, radians
    in the attribute; ``make`` builds the attribute from the checked value and ``unmake`` is its inverse; a document
    written leaves the key out when its attribute is ``omit`` (a later setting at its default: older outputs stay).
    """

    attr: str
    type: Any
    check: Callable[[Any], object] | None = None
    degrees: bool = False
    make: Callable[[Any], Any] | None = None
    unmake: Callable[[Any], Any] | None = None
    omit: Any = _KEEP

    def read(self, key: str, value: Any) -> Any:
        """The attribute value of TOML ``value``, or an error naming ``key``."""
        out = _as_type(value, self.type)
        if out is _WRONG:
            raise _wrong_type(key, value, describe(self.type))
        if not all(math.isfinite(x) for x in _floats(out)):
            raise ConfigError(key, f"{_short(value)} must be finite", value=value)
        if self.check is not None:
            with about(key):
                self.check(out)
        if self.degrees:
            out = _map_floats(math.radians, out)
        return out if self.make is None else self.make(out)

    def dump(self, value: Any) -> Any:
        """The TOML value of attribute ``value`` (lists for tuples, degrees for angles)."""
        return _dump(value if self.unmake is None else self.unmake(value), self.degrees)


@dataclass(frozen=True)
class Table:
    """One TOML table: the name of the object its keys set, ``{TOML key: Key}``, or the Key of any entry."""

    owner: str
    keys: Mapping[str, Key] = field(default_factory=dict)
    entries: Key | None = None


def read(schema: Mapping[str, Table], doc: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """Check ``doc`` against ``schema`` (``{dotted table name: Table}``): ``{owner: {attribute: value}}``."""
    out: dict[str, dict[str, Any]] = {t.owner: {} for t in schema.values()}
    for name, key, value in _leaves(schema, doc, ""):
        table = schema[name]
        if table.entries is not None:
            out[table.owner][key] = table.entries.read(f"{name}.{key}", value)
        else:
            spec = table.keys[key]
            out[table.owner][spec.attr] = spec.read(f"{name}.{key}", value)
    return out


def _leaves(schema: Mapping[str, Table], doc: Mapping[str, Any], name: str) -> Iterator[tuple[str, str, Any]]:
    table = schema.get(name)
    keys = {} if table is None else table.keys
    children = [t.rpartition(".")[2] for t in schema if t.rpartition(".")[0] == name]
    for key, value in doc.items():
        dotted = f"{name}.{key}" if name else key
        if dotted in schema:
            if not isinstance(value, Mapping):
                raise _wrong_type(dotted, value, "a table")
            yield from _leaves(schema, value, dotted)
        elif key in keys or (table is not None and table.entries is not None):
            yield name, key, value
        else:
            raise ConfigError.unknown_key(dotted, [*keys, *children])


def describe(tp: Any, plural: bool = False) -> str:
    """A Key type in words: ``a number``, ``a list of 3 numbers``, ``a non-empty list of numbers``."""
    words = {
        float: ("a number", "numbers"),
        int: ("a whole number", "whole numbers"),
        bool: ("true or false", "booleans"),
        str: ("a string", "strings"),
        Pair: ("a [lower, upper] pair", "[lower, upper] pairs"),
    }
    if tp in words:
        return words[tp][plural]
    args = get_args(tp)
    if args[-1] is Ellipsis:
        return ("non-empty lists of " if plural else "a non-empty list of ") + describe(args[0], True)
    return ("lists of " if plural else "a list of ") + f"{len(args)} {describe(args[0], True)}"


_WRONG = object()


def _as_type(value: Any, tp: Any) -> Any:
    """``value`` as ``tp`` (arrays as tuples, integers as floats), or ``_WRONG``."""
    if tp is bool or tp is str:
        return value if isinstance(value, tp) else _WRONG
    if tp is int:
        return value if isinstance(value, int) and not isinstance(value, bool) else _WRONG
    if tp is float:
        return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else _WRONG
    args = get_args(tp)
    if not isinstance(value, list) or not value:
        return _WRONG
    items = args[:1] * len(value) if args[-1] is Ellipsis else args
    if len(items) != len(value):
        return _WRONG
    out = tuple(_as_type(v, t) for v, t in zip(value, items))
    return _WRONG if any(o is _WRONG for o in out) else out


def _floats(value: Any) -> Iterator[float]:
    if isinstance(value, tuple):
        for v in value:
            yield from _floats(v)
    elif isinstance(value, float):
        yield value


def _map_floats(f: Callable[[float], float], value: Any) -> Any:
    if isinstance(value, tuple):
        return tuple(_map_floats(f, v) for v in value)
    return f(value) if isinstance(value, float) else value


def _dump(value: Any, degrees: bool) -> Any:
    if isinstance(value, tuple):
        return [_dump(v, degrees) for v in value]
    return to_degrees(value) if degrees else value


def _show(value: Any) -> str:
    return _short(list(value) if isinstance(value, tuple) else value)


def _wrong_type(key: str, value: Any, expected: str) -> ConfigError:
    """:meth:`ConfigError.wrong_type`, with a long value cut short."""
    return ConfigError(key, f"{_short(value)} has type {type(value).__name__}; expected {expected}", value=value)


#: Longest value shown in a message (characters of its repr).
_SHOWN = 80


def _short(value: Any) -> str:
    """``repr(value)``, cut to :data:`_SHOWN` characters (a TOML value can be megabytes)."""
    try:
        text = repr(value)
    except RecursionError:
        return f"a deeply nested {type(value).__name__}"
    return text if len(text) <= _SHOWN else text[: _SHOWN - 3] + "..."


def dump_toml(doc: Mapping[str, Any], prefix: str = "") -> str:
    """Write nested dicts of scalars and lists as TOML (tables after their scalars)."""
    lines = []
    scalars = {k: v for k, v in doc.items() if not isinstance(v, Mapping)}
    tables = {k: v for k, v in doc.items() if isinstance(v, Mapping)}
    if prefix and scalars:
        lines.append(f"\n[{prefix}]")
    for k, v in scalars.items():
        lines.append(f"{k} = {_toml_value(v)}")
    text = "\n".join(lines) + ("\n" if lines else "")
    for k, v in tables.items():
        text += dump_toml(v, f"{prefix}.{k}" if prefix else k)
    return text


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise InvalidParameterError(f"cannot write {v!r} as TOML", value=v)  # pragma: no cover


def parse_toml(text: str, source: str = "<string>") -> dict[str, Any]:
    """The TOML document of ``text``, or a :class:`ConfigError` naming ``source``."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(None, f"{source}: not valid TOML: {exc}") from exc
    except RecursionError:
        raise ConfigError(None, f"{source}: arrays or inline tables are nested too deeply") from None


def read_config_text(path: str | Path) -> str:
    """The text of a configuration file (UTF-8, at most :data:`MAX_CONFIG_BYTES`), or a ConfigError naming it."""
    name = repr(str(path))
    try:
        data = read_bounded(path, MAX_CONFIG_BYTES)
    except OSError as exc:
        raise ConfigError(None, f"cannot read config {name}: {exc.strerror or exc}") from exc
    except ValueError:
        raise ConfigError(
            None, f"config {name} is larger than {MAX_CONFIG_BYTES // 1024} KiB; a study configuration is a few KiB"
        ) from None
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ConfigError(
            None, f"config {name} is not UTF-8 text (byte 0x{data[exc.start]:02x} at offset {exc.start})"
        ) from None
