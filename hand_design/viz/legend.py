"""The colours of a drawn scene and their key (meshcat has no colour bar: an HTML overlay, or text lines)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from html import escape

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import InvalidParameterError
from ..orientation import reachability
from .scene import DesignScene

#: RGB colour of each chain's cloud (saturated, easy to tell apart).
CHAIN_COLORS: dict[str, tuple[float, float, float]] = {
    "thumb": (0.90, 0.10, 0.10),
    "index": (0.10, 0.35, 0.95),
    "middle": (0.05, 0.75, 0.15),
    "ring": (1.00, 0.55, 0.00),
    "little": (0.65, 0.15, 0.85),
}
#: Colours of chains that are not the paper hand's (cycled).
PALETTE: tuple[tuple[float, float, float], ...] = (
    *tuple(CHAIN_COLORS.values()),
    (0.0, 0.7, 0.7),
    (0.6, 0.4, 0.1),
    (0.9, 0.4, 0.7),
)
#: How a workspace is coloured: by the orientation reachability index of its voxels, or by chain.
COLOR_MODES = ("reachability", "chain")
#: The (perceptually uniform) colour map of the reachability index.
COLORMAP = "viridis"


def chain_colors(scene: DesignScene) -> dict[str, tuple[float, float, float]]:
    """``{chain: RGB}`` of the scene's chains: the paper hand's by name; else the thumb's red, the others in turn."""
    out, k = {}, 0
    for name in scene.clouds:
        if name in CHAIN_COLORS:
            out[name] = CHAIN_COLORS[name]
        elif name == scene.thumb:
            out[name] = CHAIN_COLORS["thumb"]
        else:
            out[name] = PALETTE[1 + k % (len(PALETTE) - 1)]
            k += 1
    return out


#: How far a colliding configuration's point is dimmed towards grey (0: the chain's colour, 1: grey).
COLLIDING_DIM = 0.7
_GREY = 0.55


def colliding_color(rgb: Sequence[float]) -> tuple[float, float, float]:
    """The dimmed colour of a chain's colliding configurations (``colliding/<chain>``)."""
    r, g_, b = ((1 - COLLIDING_DIM) * c + COLLIDING_DIM * _GREY for c in rgb[:3])
    return (r, g_, b)


def check_color_mode(mode: str) -> str:
    """``mode`` if one of :data:`COLOR_MODES`, else an :class:`InvalidParameterError`."""
    if mode not in COLOR_MODES:
        raise InvalidParameterError(f"colour mode {mode!r} is not one of {list(COLOR_MODES)}", name="color_by")
    return mode


@dataclass(frozen=True)
class ColorScale:
    """The colour scale of the reachability index: :data:`COLORMAP` from ``lo`` (one bin) to ``hi`` (the largest)."""

    lo: float
    hi: float
    bins: int

    def fraction(self, index: ArrayLike) -> np.ndarray:
        """Position (N,) in [0, 1] of each index on the scale (0 everywhere when ``hi == lo``)."""
        x = np.asarray(index, dtype=np.float64)
        if self.hi <= self.lo:
            return np.zeros_like(x)
        return np.clip((x - self.lo) / (self.hi - self.lo), 0.0, 1.0)

    def colors(self, index: ArrayLike) -> np.ndarray:
        """RGB colours (N, 3) float32 in [0, 1] of the indices."""
        import matplotlib

        return np.asarray(matplotlib.colormaps[COLORMAP](self.fraction(index))[..., :3], dtype=np.float32)


def color_scale(scenes: Sequence[DesignScene]) -> ColorScale | None:
    """The one colour scale of every workspace drawn of ``scenes`` (None when no voxel set has orientation bins)."""
    found = [
        (float(reachability(v.orientations, v.bins).max()), v.bins)
        for sc in scenes
        for v in (c.voxels for c in sc.clouds.values())
        if v.orientations is not None and v.count
    ]
    if not found:
        return None
    bins = max(k for _, k in found)
    lo = 1.0 / bins
    return ColorScale(lo, max(lo, *(hi for hi, _ in found)), bins)


def legend_lines(scenes: Sequence[DesignScene], color_by: str, scale: ColorScale | None) -> list[str]:
    """The key of the drawing as text (for the console: the served page has no overlay)."""
    if color_by == "reachability" and scale is not None:
        top = round(scale.hi * scale.bins)
        out = [
            f"colours: orientation reachability index of each workspace voxel (fraction of the {scale.bins} "
            f"pad-normal bins reached), {COLORMAP} from {scale.lo:.3f} (1 bin) to {scale.hi:.3f} ({top} bins)"
        ]
    else:
        out = ["colours: each chain's workspace in its colour"]
        if color_by == "reachability":
            out[0] += " (no voxel set has orientation bins)"
    if any(sc.overlaps for sc in scenes):
        out.append(
            "overlap/<finger>: translucent boxes of thumb ∩ finger"
            + (
                "; opposable/<finger>: the smaller solid boxes inside them, where pads can oppose"
                if any(sc.opposable for sc in scenes)
                else "; no opposable overlap (the voxels carry no orientation bins)"
            )
        )
    hit = [f"{c.chain} {c.n_colliding:,}" for sc in scenes for c in sc.clouds.values() if len(c.colliding)]
    if hit:
        out.append(
            "colliding/<chain>: dimmed points, fingertips of colliding configurations (not counted): " + ", ".join(hit)
        )
    return out


def _css(rgb: Sequence[float], alpha: float = 1.0) -> str:
    r, g_, b = (round(255 * c) for c in rgb[:3])
    return f"rgba({r},{g_},{b},{alpha:g})"


def _colour_key(scenes: Sequence[DesignScene], color_by: str, scale: ColorScale | None) -> list[str]:
    """The legend's first block: the colour bar of the reachability index, or the chain colours."""
    if color_by == "reachability" and scale is not None:
        stops = ", ".join(
            f"{_css(c)} {100 * k / 10:g}%" for k, c in enumerate(ColorScale(0.0, 1.0, 1).colors(np.linspace(0, 1, 11)))
        )
        top = round(scale.hi * scale.bins)
        mid = (scale.lo + scale.hi) / 2
        return [
            "<div style='font-weight:bold'>Orientation reachability index</div>",
            f"<div style='font-size:12px'>fraction of the {scale.bins} pad-normal bins reached in each workspace "
            f"voxel (workspace/&lt;chain&gt;, one square per voxel)</div>",
            f"<div id='hand-design-colorbar' style='height:16px;margin:6px 0 2px;border:1px solid #888;"
            f"background:linear-gradient(to right, {stops})'></div>",
            "<div style='display:flex;justify-content:space-between;font-size:12px'>"
            f"<span>{scale.lo:.3f} (1 bin)</span><span>{mid:.3f}</span>"
            f"<span>{scale.hi:.3f} ({top} bin{'s' if top != 1 else ''})</span></div>",
        ]
    items = [
        f"<span style='white-space:nowrap;margin-right:10px'><span style='display:inline-block;"
        f"width:11px;height:11px;background:{_css(rgb)};margin-right:4px'></span>{escape(chain)}</span>"
        for sc in scenes[:1]
        for chain, rgb in chain_colors(sc).items()
    ]
    out = ["<div style='font-weight:bold'>Workspaces (fingertip positions)</div>", f"<div>{''.join(items)}</div>"]
    if color_by == "reachability":
        out.append("<div style='font-size:12px'>no orientation bins: coloured by chain</div>")
    return out


def _overlap_key(scenes: Sequence[DesignScene]) -> list[str]:
    """The legend's overlap block: what the boxes are, and each finger's shared (and opposable) voxel counts."""
    shown = [(n, sc) for n, sc in enumerate(scenes) if sc.overlaps]
    if not shown:
        return []
    with_opp = [sc for _, sc in shown if sc.opposable]
    theta = "" if not with_opp else f" within {math.degrees(with_opp[0].opposition or 0.0):g}°"
    counts = " (shared / opposable voxels)" if with_opp else " (shared voxels)"
    parts = [
        f"<div style='font-weight:bold;margin-top:8px'>Thumb–finger overlap{counts}</div>",
        "<div style='font-size:12px'>translucent box: shared with the thumb (overlap/&lt;finger&gt;)"
        + (f"; solid box: pads can oppose{theta} (opposable/&lt;finger&gt;)" if with_opp else "")
        + "</div>",
    ]
    for n, sc in shown:
        colors = chain_colors(sc)
        if len(scenes) > 1:
            where = "compare/" if n else ""
            parts.append(f"<div style='font-size:12px;margin-top:4px'>{where}{escape(sc.label)}</div>")
        items = []
        for finger, vox in sc.overlaps.items():
            rgb = colors[finger]
            opp = sc.opposable.get(finger)
            inner = (
                f"<span style='position:absolute;left:3px;top:3px;width:8px;height:8px;background:{_css(rgb)}'></span>"
                if opp is not None
                else ""
            )
            swatch = (
                f"<span style='display:inline-block;width:14px;height:14px;background:{_css(rgb, 0.3)};"
                f"border:1px solid {_css(rgb)};vertical-align:middle;margin-right:4px;position:relative'>"
                f"{inner}</span>"
            )
            text = f"{escape(finger)}: {vox.count:,}" + (f" / {opp.count:,}" if opp is not None else "")
            items.append(f"<div class='hand-design-overlap' style='white-space:nowrap'>{swatch}{text}</div>")
        parts.append(
            "<div style='display:grid;grid-template-columns:repeat(2, max-content);column-gap:18px'>"
            + "".join(items)
            + "</div>"
        )
    return parts


def _colliding_key(scenes: Sequence[DesignScene]) -> list[str]:
    """The legend's block of the colliding configurations (dimmed chain colours), when any is drawn."""
    shown = [(c, chain_colors(sc)[c.chain]) for sc in scenes for c in sc.clouds.values() if len(c.colliding)]
    items = [
        f"<span style='white-space:nowrap;margin-right:10px'><span style='display:inline-block;width:11px;height:11px;"
        f"background:{_css(colliding_color(rgb))};margin-right:4px'></span>{escape(c.chain)} {c.n_colliding:,}</span>"
        for c, rgb in shown
    ]
    if not items:
        return []
    return [
        "<div style='font-weight:bold;margin-top:8px'>Colliding configurations (not counted)</div>",
        "<div style='font-size:12px'>dimmed points: fingertips where the hand collides (colliding/&lt;chain&gt;)"
        f"</div><div>{''.join(items)}</div>",
    ]


def legend_html(scenes: Sequence[DesignScene], color_by: str, scale: ColorScale | None) -> str:
    """An HTML overlay ``<div id="hand-design-legend">`` with the key of the drawing, fixed at the upper left."""
    parts = [
        '<div id="hand-design-legend" style="position:fixed;left:12px;top:12px;z-index:1000;'
        "pointer-events:none;background:rgba(255,255,255,0.92);border:1px solid #bbb;border-radius:6px;"
        'padding:8px 10px;font:13px/1.35 sans-serif;color:#222;max-width:400px">',
        *_colour_key(scenes, color_by, scale),
        *_overlap_key(scenes),
        *_colliding_key(scenes),
    ]
    groups = ["hand", "workspace"]
    groups += ["colliding"] if any(len(c.colliding) for sc in scenes for c in sc.clouds.values()) else []
    groups += ["overlap"] if any(sc.overlaps for sc in scenes) else []
    groups += ["opposable"] if any(sc.opposable for sc in scenes) else []
    groups += ["compare"] if len(scenes) > 1 else []
    parts.append(
        "<div style='font-size:11px;color:#666;margin-top:6px'>Open Controls → Scene toggles "
        f"{', '.join(groups[:-1])} and {groups[-1]}</div></div>"
    )
    return "".join(parts)


def with_legend(page: str, legend: str) -> str:
    """``page`` (meshcat's static HTML) with ``legend`` added at the end of its body."""
    at = page.rfind("</body>")
    return page + legend if at < 0 else page[:at] + legend + page[at:]
