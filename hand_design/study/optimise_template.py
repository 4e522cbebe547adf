"""Design spaces over any Xacro template (``[hand] model = "my_hand.urdf.xacro"``): its numeric arguments.

A design is one job of the study's sweep (:class:`TemplateJob`); the voxel edge is one for all designs.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

from .. import __version__
from ..collisions import HandGeometry
from ..exceptions import ConfigError
from ..hand_metrics import chain_reach, evaluate_chains, voxel_edge
from ..metrics import ChainMetrics
from ..model import HandModel
from ..sampling import Sampling
from ..sources.xacro import XacroTemplate, is_xacro
from ..spec import HandSpec
from .cache import content_key
from .hand_table import read_hand_table


def _number(text: str) -> float | None:
    try:
        value = float(text)
    except ValueError:
        return None
    return value if math.isfinite(value) else None


@dataclass(frozen=True)
class TemplateJob:
    """One design of a template space: its expanded URDF, measured on every chain of the spec.

    ``mimic`` is ``{joint: (master, multiplier, offset)}`` replacing ``<mimic>`` tags.
    """

    urdf_text: str = field(repr=False)
    spec: HandSpec
    sampling: Sampling
    mimic: tuple[tuple[str, tuple[str, float, float]], ...] = ()
    kind: str = "design"  # its kind in the sweep's statistics
    template: str = ""  # the template's path: collision meshes are found relative to it
    skip_missing_geometry: bool = False

    def urdf(self, urdf_dir: str | None = None, *, generate: bool = True) -> str:
        """The design's URDF text (the sweep's cache look-up; nothing is generated)."""
        return self.urdf_text

    def cache_key(self, urdf: str) -> str:
        """Content hash of the URDF text, the spec and the sampling."""
        return content_key(
            {
                "package": __version__,
                "urdf": content_key({"text": urdf}),
                "spec": repr(self.spec),
                "sampling": {k: repr(v) for k, v in asdict(self.sampling).items() if k != "opposition"},
                "mimic": repr(self.mimic),
                **({"skip_missing_geometry": True} if self.skip_missing_geometry else {}),
            }
        )

    def evaluate(self, urdf_dir: str | None = None) -> tuple[str, tuple[ChainMetrics, ...], None]:
        """``(cache key, metrics of every chain in spec order, None)``: what a sweep's worker returns."""
        hand = HandModel.from_urdf(self.urdf_text, mimic=dict(self.mimic) or None)
        if self.sampling.collisions != "none":  # its meshes relative to the template, as the hand table's load does
            hand.path = Path(self.template) if self.template else None
            hand.collision_geometry = HandGeometry.of(hand, skip_missing=self.skip_missing_geometry)
        return self.cache_key(self.urdf_text), evaluate_spec(hand, self.spec, self.sampling), None


def evaluate_spec(hand: HandModel, spec: HandSpec, sampling: Sampling) -> tuple[ChainMetrics, ...]:
    """The metrics of every chain of ``spec`` on ``hand``, in spec order (by ``hand_metrics.evaluate_chains``)."""
    assert sampling.voxel_size is not None, "a study's voxel edge is fixed before its designs are evaluated"
    metrics = evaluate_chains(hand, spec.build(hand), sampling).metrics
    return tuple(metrics[n] for n in spec.names)


@dataclass(frozen=True)
class TemplateSource:
    """A Xacro template whose declared arguments are design parameters, ``args`` of them held fixed."""

    template: XacroTemplate
    spec: HandSpec
    sampling: Sampling
    args: Mapping[str, object] = field(default_factory=dict)
    mimic: Mapping[str, tuple[str, float, float]] = field(default_factory=dict)
    voxel_source: str = "given"
    skip_missing_geometry: bool = False

    def __post_init__(self) -> None:
        if self.spec.thumb is None:
            raise ConfigError("hand.thumb", "a design space needs a thumb (the chain the fingers oppose)")
        object.__setattr__(self, "args", self.template.check_arguments(self.args))

    @property
    def defaults(self) -> dict[str, str]:
        """Every declared argument's value before the design: the template's defaults, the fixed ``args`` over them."""
        return {**self.template.defaults, **{k: str(v) for k, v in self.args.items()}}

    def parameters(self) -> dict[str, float]:
        """``{argument: default}`` of every numeric argument (the design parameters), in declaration order."""
        return {k: x for k, v in self.defaults.items() if (x := _number(v)) is not None}

    def check_variable(self, name: str, key: str) -> None:
        """Raise unless ``name`` is a numeric argument of the template.

        Raises ConfigError (the argument's default is not a number), UnknownNameError (the template declares no such
        argument).
        """
        self.template.check_arguments({name: 0})
        if _number(self.defaults[name]) is None:
            raise ConfigError(
                key, f"template argument {name!r} has the non-numeric default {self.defaults[name]!r}; "
                "only numeric arguments can be design variables",
            )  # fmt: skip

    def expand(self, values: Mapping[str, float] | None = None) -> str:
        """The template's URDF text with the fixed ``args`` and the design's ``values``."""
        return self.template.expand({**self.args, **dict(values or {})})

    def job(self, values: Mapping[str, float]) -> TemplateJob:
        """The sweep job of the design with arguments ``values``."""
        mimic = tuple(sorted(self.mimic.items()))
        return TemplateJob(self.expand(values), self.spec, self.sampling, mimic, template=str(self.template.path),
                           skip_missing_geometry=self.skip_missing_geometry)  # fmt: skip

    def resolve_voxel(self, hand: HandModel | None = None) -> TemplateSource:
        """The source with its voxel edge fixed: the given one, or the rule on the template's default arguments.

        ``hand`` is the template's model at its defaults (with the fixed ``args``), if built already. Raises
        InvalidParameterError when the reach of the default hand is zero.
        """
        s = self.sampling
        if s.voxel_size is not None:
            return self
        if hand is None:
            hand = HandModel.from_urdf(self.expand(), mimic=dict(self.mimic) or None)
        reach = {c.chain_name: chain_reach(hand.model, c.build(hand)) for c in self.spec.chains}
        voxel, rule = voxel_edge(reach, s)
        voxel = float(f"{voxel:.12g}")
        return replace(
            self, sampling=replace(s, voxel_size=voxel), voxel_source=f"{rule} on the template's defaults = {voxel:.6g}"
        )

    def unchanged_variables(self, variables: Sequence[object]) -> list[str]:
        """The variables (``.name``, ``.lower``, ``.upper``) whose bounds both leave the URDF as the defaults do."""
        base = self.expand()
        out = []
        for v in variables:
            ends = {float(v.lower), float(v.upper)}  # type: ignore[attr-defined]
            if all(self.expand({v.name: x}) == base for x in ends):  # type: ignore[attr-defined]
                out.append(v.name)  # type: ignore[attr-defined]
        return out

    def describe(self) -> list[str]:
        """Lines for the report: the template, the chains, the fixed arguments, the voxel edge."""
        fingers = ", ".join(f"`{f}`" for f in self.spec.fingers)
        lines = [
            f"- template `{self.template.path.name}`; thumb `{self.spec.thumb}`, fingers {fingers} "
            f"(finger terms: {self.spec.finger_terms})"
        ]
        if self.args:
            lines.append("- fixed arguments: " + ", ".join(f"`{k} = {v}`" for k, v in self.args.items()))
        lines.append(f"- voxel edge {self.sampling.voxel_size:.6g} ({self.voxel_source})")
        patterns = sorted({p for c in self.spec.chains for p in c.non_flexion})
        if patterns:
            lines.append("- held on the sensitivity grid: joints matching " + ", ".join(patterns))
        return lines


def read_template_hand(
    table: Mapping[str, object], root: Path, *, finger_terms: str, metrics: Sampling
) -> tuple[TemplateSource, dict[str, object]]:
    """The template source of a ``[hand] model = "x.urdf.xacro"`` table, and the table as run.

    The keys are a hand table's (``name`` optional); the sampling's shared keys are ``[sampling]``'s. Raises ConfigError
    (a key is unknown or has a bad value; the model is not a Xacro template), UnknownNameError (a fixed argument the
    template does not declare), ModelError (xacro cannot expand the template with its defaults).
    """
    if "finger_terms" in table:
        raise ConfigError("hand.finger_terms", "a design space takes finger_terms in [objective]")
    name = re.sub(r"[^A-Za-z0-9_.-]", "_", Path(str(table.get("model", "template"))).name) or "template"
    entry = read_hand_table({"name": name, **table}, prefix="hand", root=root)
    if entry.thumb is None:
        raise ConfigError("hand.thumb", "is required for a design space (the digit the fingers oppose)")
    if not is_xacro(entry.model):
        raise ConfigError(
            "hand.model", f"{str(entry.model)!r} is not a Xacro template (*.xacro); a design space needs one"
        )
    entry = replace(entry, finger_terms=finger_terms)
    hand = entry.load()  # the template at its defaults (and the fixed args): the spec's joints, the voxel rule
    shared = ("engine", "bins", "opposition", "eps", "sensitivity_hold", "first_joint_invariance", "collisions")
    sampling = entry.sampling(**{k: getattr(metrics, k) for k in shared})
    source = TemplateSource(
        XacroTemplate.read(entry.model),
        entry.spec(hand),
        sampling,
        args=entry.args,
        mimic=entry.mimic,
        skip_missing_geometry=entry.skip_missing_geometry,
    ).resolve_voxel(hand)
    run = dict(table)
    run["model"] = str(source.template.path)
    run["voxel"] = source.sampling.voxel_size
    return source, run


__all__ = ["TemplateJob", "TemplateSource", "evaluate_spec", "read_template_hand"]
