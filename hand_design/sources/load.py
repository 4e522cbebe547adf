"""One dispatch from a model file to a built Pinocchio model: URDF, MJCF, or a Xacro template with arguments."""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path

from ..exceptions import InvalidParameterError
from .mjcf import read_mujoco
from .urdf import LoadedModel, load_urdf
from .xacro import XacroTemplate, argument_text, is_xacro

#: File name endings of MJCF models.
MJCF_SUFFIXES = (".xml", ".mjcf")


def model_kind(path: str | os.PathLike[str]) -> str:
    """``"xacro"``, ``"mjcf"`` or ``"urdf"`` of a model file, by its name."""
    if is_xacro(path):
        return "xacro"
    if Path(path).suffix.lower() in MJCF_SUFFIXES:
        return "mjcf"
    return "urdf"


def parse_arguments(items: Iterable[str], what: str = "--arg") -> dict[str, str]:
    """``{NAME: VALUE}`` of items ``NAME:=VALUE`` (InvalidParameterError for another form or a name given twice)."""
    out: dict[str, str] = {}
    for item in items:
        name, sep, value = str(item).partition(":=")
        name = name.strip()
        if not sep or not name:
            raise InvalidParameterError(f"{what} {item!r} must be NAME:=VALUE", name=what, value=item)
        if name in out:
            raise InvalidParameterError(f"{what} given twice for argument {name!r}", name=what, value=name)
        out[name] = value
    return out


@dataclass(frozen=True)
class HandSource:
    """A hand model file: URDF, MJCF, or a Xacro template with argument values.

    ``mimic``: ``{joint: (master, multiplier, offset)}`` over the file's couplings; ``body``: an MJCF scene's
    top-level body to load (None: the only jointed one); ``keep_tendon_bands``: an MJCF's narrow tendon bands drop
    the configurations outside them instead of coupling their joints at the centre. ``args`` for no Xacro
    template, ``body`` or ``keep_tendon_bands`` for no MJCF, is an InvalidParameterError.
    """

    path: Path
    args: Mapping[str, object] = field(default_factory=dict)
    mimic: Mapping[str, tuple[str, float, float]] = field(default_factory=dict)
    body: str | None = None
    keep_tendon_bands: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "path", Path(self.path))
        if self.body is not None and self.kind != "mjcf":
            raise InvalidParameterError(
                f"body {self.body!r} given for {str(self.path)!r}, which is a {self.kind.upper()} model; "
                "a body is chosen only in an MJCF scene",
                name="body",
                value=self.body,
            )
        if self.keep_tendon_bands and self.kind != "mjcf":
            raise InvalidParameterError(
                f"keep_tendon_bands given for {str(self.path)!r}, which is a {self.kind.upper()} model; "
                "tendon bands exist only in MJCF",
                name="keep_tendon_bands",
                value=True,
            )
        if self.args and self.kind != "xacro":
            name = next(iter(self.args))
            raise InvalidParameterError(
                f"template argument {name!r} given for {str(self.path)!r}, which is a {self.kind.upper()} model, "
                "not a Xacro template (*.xacro); arguments apply only to templates",
                name="args",
                value=name,
            )

    @property
    def kind(self) -> str:
        """``"xacro"``, ``"mjcf"`` or ``"urdf"``."""
        return model_kind(self.path)

    def describe(self) -> str:
        """``template 'g.urdf.xacro' with a:=1`` or ``model 'hand.urdf'``, for messages."""
        if self.kind == "xacro":
            given = ", ".join(f"{k}:={argument_text(v)}" for k, v in self.args.items())
            return f"template {self.path.name!r} with {given or 'its default arguments'}"
        return f"model {self.path.name!r}"

    def read(self) -> LoadedModel:
        """Read (expand, for a template) and build the model.

        ModelError: the file cannot be read or built, xacro fails, or the expansion is no ``<robot>``;
        UnknownNameError: an argument the template does not declare.
        """
        kind = self.kind
        if kind == "mjcf":
            return read_mujoco(self.path, self.body, dict(self.mimic), keep_bands=self.keep_tendon_bands)
        if kind == "xacro":
            text = XacroTemplate.read(self.path).expand(self.args)
            src = load_urdf(text, mimic=dict(self.mimic) or None)
            return replace(src, path=self.path.resolve(), origin=f"the expansion of {self.describe()}")
        return load_urdf(self.path, mimic=dict(self.mimic) or None)
