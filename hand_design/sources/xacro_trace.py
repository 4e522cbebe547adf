"""Traced Xacro: a template expanded once with its numeric arguments as symbols, then filled in for each design.

A design sweep expands one template hundreds of times, and most of the time only numbers change: phalanx lengths,
spacings, radii. The second time a template is expanded with the same *other* arguments, it is expanded once more
with every numeric argument replaced by a symbol. xacro runs as usual; each expression that involves an argument
yields a small expression tree instead of a number, and the URDF text holds a token where its value goes. Each
later design evaluates those trees (the same Python operations, in the same order, on its own values) and puts
``str`` of each value in place of its token: the text plain xacro would give, byte for byte.

What may depend on an argument only through values, never through the document's shape:

- a test of its value (``xacro:if``, a comparison, ``bool``, ``int``/``float`` inside Python, a format) makes that
  argument part of the template's structure: it is expanded with its value, and a new trace is made per value;
- an argument's text inside an expression (``${$(arg gap) / 2}``) is used when it is a plain unsigned number; a
  design whose text is not expands plainly, as does a design whose text is no number at all;
- ``$(eval ...)`` reads the arguments' text: the numeric arguments it names (as words) stay structural;
  ``xacro.arg()`` gives the text as a traced value (``float(xacro.arg('l1'))`` is traced).

A trace is kept only if it gives, for the design expanded just before it (or the next one it can fill in), exactly
the text plain xacro gave; if not, that template and structure always expand plainly. Traces are kept per process,
per template file version (its includes' too) and per value of the structural arguments. The module only holds
state; ``run_xacro`` uses it under xacro's lock.
"""

from __future__ import annotations

import ast
import functools
import math
import operator
import os
import re
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

#: Whether :func:`expand` traces templates (False: every expansion is plain xacro's).
ENABLED = True
_TOKEN = re.compile("\ue000([AE])(\\d+)\ue001")
_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")
_UNSIGNED = re.compile(r"(?:0|[1-9]\d*|\d+\.\d*|\.\d+)(?:[eE][+-]?\d+)?|\d+[eE][+-]?\d+")
_UNSAFE = re.compile("[&<>\"'\r\n\t\ue000\ue001]")  # characters xml escapes, and our own marks
_WRAPPED = ("abs", "min", "max", "round", "float", "int", "str", "repr", "sum", "pow", "divmod")
_MAX_TRACES = 64


class _Untraceable(Exception):
    """An argument's value decides the document (a test, a conversion): those arguments stay structural."""

    def __init__(self, leaves: frozenset[str]) -> None:
        super().__init__(", ".join(sorted(leaves)))
        self.leaves = leaves


class _Fallback(Exception):
    """A design that cannot be filled in from its trace (a text that is no plain number, a value xml would escape)."""


class _Node:
    """A value computed from template arguments: ``fn(*args)``, or the argument ``args[0]`` itself (``fn`` None)."""

    __slots__ = ("args", "fn", "leaves", "token")
    leaves: frozenset[str]

    def __init__(self, fn: Callable[..., Any] | None, args: tuple[Any, ...], leaves: frozenset[str] = frozenset()):
        self.fn, self.args, self.token = fn, args, -1
        self.leaves = leaves.union(*(a.leaves for a in args if isinstance(a, _Node)))

    def __str__(self) -> str:  # where xacro writes the value: a token the design's text replaces
        if _STATE.trace is None:
            return f"<traced value of {', '.join(sorted(self.leaves))}>"
        if self.token < 0:
            self.token = len(_STATE.trace.nodes)
            _STATE.trace.nodes.append(self)
        return f"\ue000E{self.token}\ue001"

    def _refuse(self, *_: object) -> Any:
        raise _Untraceable(self.leaves)

    __bool__ = __float__ = __int__ = __index__ = __complex__ = __len__ = __iter__ = __hash__ = _refuse
    __eq__ = __ne__ = __lt__ = __le__ = __gt__ = __ge__ = __contains__ = __getitem__ = __format__ = _refuse

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__"):
            raise AttributeError(name)
        raise _Untraceable(self.leaves)


def _binary(fn: Callable[[Any, Any], Any]) -> tuple[Callable[..., _Node], Callable[..., _Node]]:
    return (lambda a, b: _Node(fn, (a, b))), (lambda a, b: _Node(fn, (b, a)))


for _name in ("add", "sub", "mul", "truediv", "floordiv", "mod", "pow", "divmod"):
    _fn = getattr(operator, _name, divmod)
    setattr(_Node, f"__{_name}__", _binary(_fn)[0])
    setattr(_Node, f"__r{_name}__", _binary(_fn)[1])


def _unary(fn: Callable[[Any], Any]) -> Callable[[Any], _Node]:
    return lambda a: _Node(fn, (a,))


for _name in ("neg", "pos", "abs"):
    setattr(_Node, f"__{_name}__", _unary(getattr(operator, _name)))
_Node.__round__ = lambda a, *n: _Node(round, (a, *n))  # type: ignore[attr-defined]


def _leaf(name: str) -> _Node:
    """The argument ``name`` (its value: the argument's text)."""
    return _Node(None, (name,), frozenset({name}))


def _value(node: _Node, texts: dict[str, str], memo: dict[int, Any]) -> Any:
    """``node`` evaluated for argument texts ``texts`` (each node once: ``memo``)."""
    key = id(node)
    if key not in memo:
        if node.fn is None:
            memo[key] = texts[node.args[0]]
        else:
            memo[key] = node.fn(*(_value(a, texts, memo) if isinstance(a, _Node) else a for a in node.args))
    return memo[key]


def _code_literal(text: str) -> Any:
    """An argument's text as the number it is inside an expression (only a plain unsigned number is taken)."""
    if not _UNSIGNED.fullmatch(text):
        raise _Fallback(text)
    return ast.literal_eval(text)


class _Locals(dict):  # type: ignore[type-arg]
    """An expression's own names, then the scope xacro evaluates it in (eval looks a dict subclass up by item)."""

    def __init__(self, names: dict[str, Any], scope: Any) -> None:
        super().__init__(names)
        self.scope = scope

    def __missing__(self, name: str) -> Any:
        return self.scope[name]


@dataclass
class _Trace:
    """One template expanded with symbols: its text with tokens, the arguments' names by index, and its nodes."""

    text: str = ""
    args: list[str] = field(default_factory=list)
    nodes: list[_Node] = field(default_factory=list)
    added: dict[str, str] = field(default_factory=dict)  # the defaults xacro adds to the mappings

    def fill(self, mappings: dict[str, str]) -> str:
        """The text for argument texts ``mappings`` (``_Fallback`` when it cannot be filled in)."""
        if any(not _NUMBER.fullmatch(mappings[a]) for a in self.args):
            raise _Fallback("an argument is no plain number")
        memo: dict[int, Any] = {}

        def value(m: re.Match[str]) -> str:
            if m.group(1) == "A":
                return mappings[self.args[int(m.group(2))]]
            text = str(_value(self.nodes[int(m.group(2))], mappings, memo))
            if _UNSAFE.search(text):
                raise _Fallback(text)
            return text

        for name, text in self.added.items():
            mappings.setdefault(name, _TOKEN.sub(value, text))
        return _TOKEN.sub(value, self.text)


class _State:
    """What the traced expansions of this process know."""

    def __init__(self) -> None:
        self.trace: _Trace | None = None  # the one being made
        self.filled = 0  # expansions filled in from a trace
        self.files: list[tuple[str, int, int, int]] = []  # the files it read
        #: (mode, the values of the structural arguments found before) -> arguments found structural in that context
        self.structural: dict[tuple[Any, ...], set[str]] = {}
        self.first: dict[tuple[Any, ...], tuple[dict[str, str], str]] = {}  # key -> the plain expansion
        #: key -> (trace, the files it read, whether it was checked against a plain expansion), or None
        self.traces: dict[tuple[Any, ...], tuple[_Trace, tuple[tuple[str, int, int, int], ...], bool] | None] = {}


_STATE = _State()


def file_key(path: str) -> tuple[str, int, int, int]:
    """A file's identity on disk (path, mtime, size, inode); recorded for each file a trace reads."""
    st = os.stat(path)
    key = (path, st.st_mtime_ns, st.st_size, st.st_ino)
    if _STATE.trace is not None:
        _STATE.files.append(key)
    return key


def _fresh(files: tuple[tuple[str, int, int, int], ...]) -> bool:
    try:
        return all(file_key(f[0]) == f for f in files)
    except OSError:
        return False


def _untraceable_in(exc: BaseException | None) -> _Untraceable | None:
    """The :class:`_Untraceable` behind ``exc`` (xacro wraps exceptions in its own, as ``exc`` or as context)."""
    seen = 0
    while exc is not None and seen < 50:
        if isinstance(exc, _Untraceable):
            return exc
        exc = getattr(exc, "exc", None) or exc.__cause__ or exc.__context__
        seen += 1
    return None


def _key(mode: tuple[Any, ...], mappings: dict[str, str]) -> tuple[Any, ...]:
    """A trace's key: the mode, the structural arguments' values, the traced arguments' names.

    Arguments are found structural given the values of those found before (a capsule radius > 0 makes the lengths
    structural only where it is > 0): the set grows from the mode's until no context adds to it.
    """
    known: set[str] = set()
    while True:
        context = tuple(sorted((k, mappings[k]) for k in known if k in mappings))
        more = _STATE.structural.get((mode, context), set()) - known
        if not more:
            break
        known |= more
    numeric = tuple(sorted(k for k, v in mappings.items() if k not in known and _NUMBER.fullmatch(v)))
    return mode, context, numeric


def expand(path: str, mappings: dict[str, str], plain: Callable[[dict[str, str]], str], xacro: Any) -> str:
    """The expansion of template ``path`` for ``mappings`` (mutated as xacro does): from a trace when one holds.

    ``plain(mappings)`` is the plain expansion; ``xacro`` the module, patched by the caller for fast parsing.
    """
    mode = (path, tuple(sorted((k, v) for k, v in mappings.items() if not _NUMBER.fullmatch(v))))
    key = _key(mode, mappings)
    if not ENABLED or not key[2]:
        return plain(mappings)
    if key not in _STATE.traces and key in _STATE.first:
        if len(_STATE.traces) >= _MAX_TRACES:
            _STATE.traces.clear()
        _make(key, plain, xacro)
        key = _key(mode, mappings)  # arguments found structural change this design's key
    entry, filled = _STATE.traces.get(key), None
    if entry is not None and not _fresh(entry[1]):  # the template or an include changed on disk
        del _STATE.traces[key]
    elif entry is not None:
        copy = dict(mappings)  # filled into a copy: a design that cannot be filled in leaves the mappings as given
        try:
            filled = entry[0].fill(copy)
        except Exception:  # _Fallback, or a value this design's own expansion fails on: expand it plainly
            pass
        if filled is not None and entry[2]:
            _STATE.filled += 1
            mappings.update(copy)
            return filled
    given = dict(mappings)
    text = plain(mappings)
    if entry is not None and filled is not None:  # not checked yet (the design before it could not be filled in)
        _STATE.traces[key] = (entry[0], entry[1], True) if filled == text else None
    if key not in _STATE.traces:
        if len(_STATE.first) >= _MAX_TRACES:
            _STATE.first.clear()
        _STATE.first[key] = (given, text)
    return text


def _make(key: tuple[Any, ...], plain: Callable[..., str], xacro: Any) -> None:
    """Trace the design kept for ``key`` (arguments found structural on the way leave the trace, and the key).

    The trace is kept if it gives that design's text exactly, else None is (that key expands plainly).
    """
    given, text = _STATE.first.pop(key)
    while True:
        trace = _Trace(args=list(key[2]))
        symbols = {k: (f"\ue000A{key[2].index(k)}\ue001" if k in key[2] else v) for k, v in given.items()}
        _STATE.trace, _STATE.files = trace, []
        try:
            with _patched(xacro, trace):
                trace.text = plain(symbols)
            trace.added = {k: v for k, v in symbols.items() if k not in given}
            break
        except Exception as exc:
            untraceable = _untraceable_in(exc)
            if untraceable is None:
                _STATE.traces[key] = None
                return
            _STATE.structural.setdefault(key[:2], set()).update(untraceable.leaves)  # structural, in this context
            key = _key(key[0], given)
            if not key[2]:
                return
        finally:
            _STATE.trace = None
    try:
        same: bool | None = trace.fill(dict(given)) == text
    except _Fallback:  # that design cannot be filled in: the next one that can is checked
        same = None
    except Exception:
        same = False
    _STATE.traces[key] = None if same is False else (trace, tuple(_STATE.files), bool(same))


@contextmanager
def _patched(xacro: Any, trace: _Trace) -> Iterator[None]:
    """Xacro's evaluation, for the time of one trace: arguments as nodes, and every test of a node refused."""
    table, saved = xacro.Table, (xacro.Table._eval_literal, xacro.get_boolean_value, xacro.eval_extension)
    safe_eval = xacro.safe_eval
    symbols = xacro._global_symbols
    spaces = [symbols, symbols["math"], symbols["python"]]
    old = [(space, name, dict.__getitem__(space, name)) for space in spaces for name in list(dict.keys(space))]
    old.append((symbols["xacro"], "arg", dict.__getitem__(symbols["xacro"], "arg")))

    def leaves_of(text: str) -> frozenset[str]:
        found = _TOKEN.findall(text)
        return frozenset(trace.args[int(i)] for k, i in found if k == "A").union(
            *(trace.nodes[int(i)].leaves for k, i in found if k == "E")
        )

    def eval_literal(value: Any) -> Any:
        if isinstance(value, str) and _TOKEN.fullmatch(value):
            kind, i = _TOKEN.fullmatch(value).groups()  # type: ignore[union-attr]
            inner = _leaf(trace.args[int(i)]) if kind == "A" else _Node(str, (trace.nodes[int(i)],))
            return _Node(saved[0], (inner,))
        return saved[0](value)

    def boolean(value: Any, condition: Any) -> Any:
        if isinstance(value, str) and "\ue000" in value:
            raise _Untraceable(leaves_of(value))
        return saved[1](value, condition)

    def extension(text: str) -> Any:  # $(eval) reads arguments by name: those it names stay structural
        if text.startswith("$(eval"):
            named = frozenset(a for a in trace.args if re.search(rf"\b{re.escape(a)}\b", text))
            if named:
                raise _Untraceable(named)
        return saved[2](text)

    def traced_eval(expr: object, globals_: Any, local: Any = None) -> Any:
        if isinstance(expr, str) and "\ue000" in expr:
            found = _TOKEN.findall(expr)
            if any(k == "E" for k, _ in found):
                raise _Untraceable(leaves_of(expr))
            names = {f"_hd_arg{i}": _Node(_code_literal, (_leaf(trace.args[int(i)]),)) for _, i in found}
            expr = _TOKEN.sub(lambda m: f"_hd_arg{m.group(2)}", expr)
            local = _Locals(names, globals_ if local is None else local)
        return safe_eval(expr, globals_, local)

    def arg(name: str) -> Any:  # a traced argument's text, as a node (its value is the text)
        return _leaf(name) if name in trace.args else old[-1][2](name)

    def traced_call(fn: Callable[..., Any]) -> Callable[..., Any]:
        def call(*args: Any, **kwargs: Any) -> Any:
            if any(isinstance(a, _Node) for a in (*args, *kwargs.values())):  # a node in kwargs: no trace holds
                return _Node(functools.partial(fn, **kwargs) if kwargs else fn, args)
            return fn(*args, **kwargs)

        return call

    for space, name, value in old[:-1]:
        if callable(value) and (getattr(math, name, None) is value or name in _WRAPPED):
            dict.__setitem__(space, name, traced_call(value))
    dict.__setitem__(symbols["xacro"], "arg", arg)
    table._eval_literal = staticmethod(eval_literal)
    xacro.get_boolean_value, xacro.eval_extension, xacro.safe_eval = boolean, extension, traced_eval
    try:
        yield
    finally:
        table._eval_literal = staticmethod(saved[0])
        xacro.get_boolean_value, xacro.eval_extension, xacro.safe_eval = saved[1], saved[2], safe_eval
        for space, name, value in old:
            dict.__setitem__(space, name, value)
