"""Xacro templates: any ``.xacro`` file, its declared ``xacro:arg`` s, and its expansion to URDF text."""

from __future__ import annotations

import contextlib
import io
import os
import re
import threading
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any
from xml.dom import minidom

from ..exceptions import ModelError, UnknownNameError, one_line
from . import xacro_trace
from .models import read_model
from .xacro_trace import file_key

#: File name endings of Xacro templates.
XACRO_SUFFIXES = (".xacro",)
# xacro keeps module-level state: serialise calls within a process.
_XACRO_LOCK = threading.Lock()
_ROOT = re.compile(r"<([A-Za-z_][\w.:-]*)")
#: Parsed files (never processed; xacro processes a deep copy), by path and the file's identity on disk.
_PARSED: dict[tuple[str, int, int, int], object] = {}
_PARSED_MAX = 64
_clone_node: Any = minidom._clone_node  # type: ignore[attr-defined]  # minidom's own copy of other nodes
_ELEMENT, _TEXT, _COMMENT = minidom.Node.ELEMENT_NODE, minidom.Node.TEXT_NODE, minidom.Node.COMMENT_NODE


class _Element(minidom.Element):
    """A minidom element whose deep copy (xacro copies a macro's body at each call) is a plain walk of the tree.

    minidom's generic ``cloneNode`` goes through ``setAttributeNS`` per attribute; the copy here builds the same
    tree (the same names, namespaces, values and order) in a fraction of the time.
    """

    __slots__ = ()

    def cloneNode(self, deep: bool) -> Any:  # type: ignore[override]
        """A copy of this element, owned by its document (the whole subtree when ``deep``)."""
        return _copy(self, self.ownerDocument) if deep else super().cloneNode(deep)


def _copy(node: Any, doc: Any) -> Any:
    """A deep copy of element ``node`` owned by ``doc`` (text and comments copied; other nodes as minidom does)."""
    out: Any = _Element(node.tagName, node.namespaceURI, node.prefix)
    out.ownerDocument = doc
    if node._attrs:
        out._attrs, out._attrsNS = {}, {}
        for old in node._attrs.values():
            attr: Any = minidom.Attr(old.name, old.namespaceURI, old.localName, old.prefix)
            attr.ownerDocument, attr.ownerElement = doc, out
            attr._value = attr.childNodes[0].data = old.value
            attr.specified = old.specified
            out._attrs[attr.name] = out._attrsNS[(attr.namespaceURI, attr.localName)] = attr
    previous: Any = None
    for child in node.childNodes:
        kind, new = child.nodeType, None
        if kind == _TEXT or kind == _COMMENT:
            new = minidom.Text() if kind == _TEXT else minidom.Comment(child.data)
            new.data, new.ownerDocument = child.data, doc
        elif kind == _ELEMENT:
            new = _copy(child, doc)
        else:
            new = _clone_node(child, True, doc)
        new.parentNode, new.previousSibling = out, previous
        if previous is not None:
            previous.nextSibling = new
        out.childNodes.append(new)
        previous = new
    return out


def _copy_document(doc: Any) -> Any:
    """A deep copy of ``doc`` whose elements are :class:`_Element` (fast to copy again)."""
    out = minidom.Document()
    for name in ("encoding", "standalone", "version"):
        setattr(out, name, getattr(doc, name))
    for child in doc.childNodes:
        out.appendChild(_copy(child, out) if child.nodeType == _ELEMENT else _clone_node(child, True, out))
    return out


def _parsed(path: str, parse: Callable[..., Any]) -> Any:
    """A fresh copy of the DOM of file ``path``, parsed once per version of the file (bounded, regular files only)."""
    key = file_key(path)
    doc = _PARSED.get(key)
    if doc is None:
        doc = _copy_document(parse(io.BytesIO(read_model(path)), path))  # read_model: bounded, no FIFO or device
        if len(_PARSED) >= _PARSED_MAX:
            _PARSED.clear()
        _PARSED[key] = doc
    return _copy_document(doc)


@lru_cache(maxsize=4096)
def _compiled(expr: str, exception: type[Exception]) -> Any:
    """The code of ``expr`` as xacro's ``safe_eval`` compiles it, once per expression text."""
    code = compile(expr.strip(), "<expression>", "eval")
    invalid = [n for n in code.co_names if n.startswith("__")]
    if invalid:
        raise exception("Use of invalid name(s): ", ", ".join(invalid))
    return code


@contextlib.contextmanager
def _fast_xacro() -> Iterator[Any]:
    """Run xacro with its files parsed once, its expressions compiled once and text without ``$`` returned as is.

    Same results as plain xacro: ``eval_text`` of a text without ``$`` is the text (one TEXT token), ``safe_eval``
    compiles as xacro does. Every file xacro opens (the template, its includes, ``xacro.load_yaml``) is read through
    :func:`~hand_design.sources.models.read_model` (bounded, regular files only). Hold ``_XACRO_LOCK``.
    """
    import xacro

    saved = {k: getattr(xacro, k) for k in ("parse", "eval_text", "safe_eval")}
    parse, eval_text = saved["parse"], saved["eval_text"]

    def fast_parse(inp: object, filename: str | None = None) -> Any:
        if inp is None and filename is not None:
            try:
                return _parsed(os.path.join(xacro.root_dir, filename), parse)
            except FileNotFoundError as exc:  # as xacro's own parse: an optional include may be missing
                xacro.filestack.pop()
                raise xacro.XacroException(f"{exc.strerror}: {exc.filename}", exc=exc) from None
        return parse(inp, filename)

    def fast_eval_text(text: object, symbols: Any) -> Any:
        return text if isinstance(text, str) and "$" not in text else eval_text(text, symbols)

    def fast_safe_eval(expr: object, symbols: Any, local: Any = None) -> Any:
        if not isinstance(expr, str):
            return saved["safe_eval"](expr, symbols, local)
        code = _compiled(expr, xacro.XacroException)
        symbols.update(__builtins__={})
        return eval(code, symbols, local)

    def bounded_open(file: str, *args: object, **kwargs: object) -> io.StringIO:  # load_yaml's only call
        file_key(file)  # a trace depends on it
        return io.StringIO(read_model(file).decode("utf-8", errors="replace"))

    cwd = os.getcwd()
    xacro.parse, xacro.eval_text, xacro.safe_eval = fast_parse, fast_eval_text, fast_safe_eval
    xacro.open = bounded_open  # shadows the builtin inside xacro: parse is ours, so only load_yaml reads through it
    try:
        yield xacro
    finally:
        os.chdir(cwd)
        for k, v in saved.items():
            setattr(xacro, k, v)
        del xacro.open


def is_xacro(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` names a Xacro template (``*.xacro``, e.g. ``hand.urdf.xacro``)."""
    return Path(path).name.lower().endswith(XACRO_SUFFIXES)


def run_xacro(path: Path, mappings: dict[str, str]) -> str:
    """Expand the Xacro file ``path`` with ``mappings`` (mutated: xacro adds the defaults) to URDF text.

    The text is plain xacro's (``process_file(...).toprettyxml(indent="  ")``), byte for byte; files are parsed once
    per process (and again when they change on disk), and a template expanded again with other numbers is filled in
    from its trace (:mod:`~hand_design.sources.xacro_trace`).

    Raises:
        ModelError: xacro fails, or a file it reads is no regular file or too large; the message names the file and
            gives xacro's own message.

    """
    with _XACRO_LOCK, _fast_xacro() as xacro:

        def plain(args: dict[str, str]) -> str:
            try:
                return str(xacro.process_file(str(path), mappings=args).toprettyxml(indent="  "))
            except Exception as exc:  # xacro raises bare Exceptions of several kinds
                raise ModelError(f"xacro cannot expand {str(path)!r}: {one_line(exc) or type(exc).__name__}") from exc

        return xacro_trace.expand(str(path), mappings, plain, xacro)


def argument_text(value: object) -> str:
    """A template argument's value as xacro wants it (a string): ``repr`` of a float, ``true``/``false``."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


@dataclass(frozen=True)
class XacroTemplate:
    """A Xacro template and the arguments it declares."""

    path: Path
    defaults: Mapping[str, str] = field(default_factory=dict)

    @classmethod
    def read(cls, path: str | os.PathLike[str]) -> XacroTemplate:
        """Read the template at ``path`` and its declared arguments (ModelError: missing, or xacro fails)."""
        p = Path(path).resolve()
        if not p.is_file():
            raise ModelError(f"no Xacro template at {str(path)!r}")
        declared: dict[str, str] = {}
        run_xacro(p, declared)
        return cls(p, dict(declared))

    def check_arguments(self, args: Mapping[str, object]) -> dict[str, str]:
        """``args`` as xacro strings, or UnknownNameError for an argument the template does not declare."""
        for name in args:
            if name not in self.defaults:
                raise UnknownNameError(f"argument of template {self.path.name!r}", name, sorted(self.defaults))
        return {k: argument_text(v) for k, v in args.items()}

    def arguments(self, args: Mapping[str, object] | None = None) -> dict[str, str]:
        """Every declared argument's value: the defaults, with ``args`` (checked) over them."""
        return {**self.defaults, **self.check_arguments(args or {})}

    def expand(self, args: Mapping[str, object] | None = None) -> str:
        """The URDF text of the template with ``args`` (every other argument at its default).

        UnknownNameError: an argument the template does not declare; ModelError: xacro fails, or the expansion is
        no ``<robot>``.
        """
        text = run_xacro(self.path, self.arguments(args))
        body = re.sub(r"^\s*<\?xml[^>]*\?>", "", text, count=1)
        body = re.sub(r"^\s*(<!--.*?-->\s*)*", "", body, flags=re.S)
        root = _ROOT.match(body)
        if root is None or root.group(1) != "robot":
            what = f"<{root.group(1)}>" if root else "no element"
            raise ModelError(f"the expansion of {str(self.path)!r} yields {what}, not a URDF <robot>")
        return text
