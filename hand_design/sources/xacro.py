"""Xacro templates: any ``.xacro`` file, its declared ``xacro:arg`` s, and its expansion to URDF text."""

from __future__ import annotations

import io
import os
import re
import threading
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from ..exceptions import ModelError, UnknownNameError, one_line
from .models import read_model

#: File name endings of Xacro templates.
XACRO_SUFFIXES = (".xacro",)
# xacro keeps module-level state: serialise calls within a process.
_XACRO_LOCK = threading.Lock()
_ROOT = re.compile(r"<([A-Za-z_][\w.:-]*)")


def is_xacro(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` names a Xacro template (``*.xacro``, e.g. ``hand.urdf.xacro``)."""
    return Path(path).name.lower().endswith(XACRO_SUFFIXES)


def run_xacro(path: Path, mappings: dict[str, str]) -> str:
    """Expand the Xacro file ``path`` with ``mappings`` (mutated: xacro adds the defaults) to URDF text.

    Raises:
        ModelError: xacro fails; the message names the file and gives xacro's own message.

    """
    import xacro

    def parse(inp: object, filename: str | None = None) -> object:  # the file and its includes: bounded reads
        if inp is None and filename is not None:
            inp = io.BytesIO(read_model(os.path.join(xacro.root_dir, filename)))
        return xacro_parse(inp, filename)

    with _XACRO_LOCK:
        cwd, xacro_parse = os.getcwd(), xacro.parse
        xacro.parse = parse
        try:
            doc = xacro.process_file(str(path), mappings=mappings)
        except Exception as exc:  # xacro raises bare Exceptions of several kinds
            raise ModelError(f"xacro cannot expand {str(path)!r}: {one_line(exc) or type(exc).__name__}") from exc
        finally:
            os.chdir(cwd)
            xacro.parse = xacro_parse
    return doc.toprettyxml(indent="  ")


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
