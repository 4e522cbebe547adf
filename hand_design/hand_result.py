"""What :func:`hand_design.hand_metrics.evaluate_hand` returns: :class:`HandMetrics`, and its JSON and text forms."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from .chain import Chain
from .metrics import ChainMetrics
from .orientation import DEFAULT_BINS, DEFAULT_OPPOSITION
from .sources.urdf import Coupling
from .terms import Terms

#: Workspace names by dimension.
DIMENSION_NAMES = {0: "point", 1: "curve", 2: "surface", 3: "volume"}


def _rounded(x: float) -> float:
    return float(f"{x:.12g}")


@dataclass(frozen=True)
class HandMetrics:
    """Potential-dexterity metrics of the chains of a hand model."""

    chains: dict[str, ChainMetrics]
    definitions: dict[str, Chain] = field(repr=False)
    thumb: str | None
    overlaps: dict[str, float]
    samples: dict[str, tuple[int, ...]]
    step: float
    linear_step: float | None
    voxel_size: float
    voxel_source: str
    reach: dict[str, float]
    length: float
    length_source: str
    engine: str
    warnings: tuple[str, ...] = ()
    reachability: dict[str, float] = field(default_factory=dict)
    opposable: dict[str, float] = field(default_factory=dict)
    bins: int = DEFAULT_BINS
    opposition: float = DEFAULT_OPPOSITION
    fingers: tuple[str, ...] = ()
    terms: Terms | None = None
    finger_terms: str = "mean"
    couplings: tuple[Coupling, ...] = ()
    steps: dict[str, tuple[float | None, ...]] = field(default_factory=dict)
    collisions: str = "none"

    def normalised(self, tip: str) -> dict[str, float]:
        """``{"volume", "manipulability", "sensitivity", "overlap"?, "opposable"?}`` of ``tip`` / L^3, L^r, L, L^3."""
        m = self.chains[tip]
        ln = self.length
        out = {
            "volume": m.volume / ln**3,
            "manipulability": m.manipulability / ln ** min(m.rank, 3),
            "sensitivity": m.sensitivity / ln,
        }
        if tip in self.overlaps:
            out["overlap"] = self.overlaps[tip] / ln**3
        if tip in self.opposable:
            out["opposable"] = self.opposable[tip] / ln**3
        return out

    def as_dict(self) -> dict:
        """JSON-ready data: settings, then per tip its joints, rank, measure, raw and normalised metrics."""
        tips: dict[str, dict] = {}
        for tip, m in self.chains.items():
            c = self.definitions[tip]
            ranges = [
                [lo, hi] if kind == "prismatic" else [_rounded(math.degrees(lo)), _rounded(math.degrees(hi))]
                for lo, hi, kind in zip(c.lower, c.upper, c.kinds)
            ]
            entry: dict[str, object] = {
                "joints": list(c.joint_names),
                "joint_types": list(c.kinds),
                "ranges": ranges,
                "samples": list(self.samples[tip]),
                "steps": self._steps(tip),
                "held": {j: _rounded(math.degrees(v)) for j, v in c.held},
                "mimic": {j: {"joint": d, "multiplier": s, "offset": o} for j, (d, s, o) in c.mimic().items()},
                "configurations": m.n_configurations,
                "rank": m.rank,
                "workspace_dimension": DIMENSION_NAMES[m.rank],
                "manipulability": m.manipulability,
                "manipulability_measure": m.measure,
                "voxels": m.voxels.count,
                "volume": m.volume,
                "sensitivity": m.sensitivity,
                "reach": self.reach[tip],
            }
            normal = None if c.pad_normal_tip is None else list(c.pad_normal_tip)
            bands = [b.source for b in c.bands] or None
            entry.update(
                {} if m.collision_free_fraction is None else {"collision_free_fraction": m.collision_free_fraction}
            )
            optional = {"overlap": self.overlaps.get(tip), "pad_normal": normal, "tendon_bands": bands}
            optional.update(reachability_index=self.reachability.get(tip), opposable=self.opposable.get(tip))
            entry.update({k: v for k, v in optional.items() if v is not None})
            tips[tip] = {**entry, "normalised": self.normalised(tip)}
        return {
            "thumb": self.thumb,
            "base": next(iter(self.definitions.values())).base_frame if self.definitions else None,
            "joint_step_deg": _rounded(math.degrees(self.step)),
            "linear_step": self.linear_step,
            "voxel_size": self.voxel_size,
            "voxel_size_source": self.voxel_source,
            "characteristic_length": self.length,
            "characteristic_length_source": self.length_source,
            "engine": self.engine,
            "collisions": self.collisions,
            "orientation_bins": self.bins,
            "opposition_deg": _rounded(math.degrees(self.opposition)),
            "warnings": list(self.warnings),
            "couplings": {c.joint: c.as_dict() for c in self.couplings},
            "tips": tips,
            **({} if self.terms is None else {"terms": self.terms_dict()}),
        }

    def _steps(self, tip: str) -> list[float | None]:
        """The steps ``tip``'s joints are sampled at, as ``ranges``: degrees, model units if prismatic."""
        kinds = self.definitions[tip].kinds
        steps = self.steps.get(tip, (None,) * len(kinds))
        return [s if s is None or k == "prismatic" else _rounded(math.degrees(s)) for s, k in zip(steps, kinds)]

    def _step_note(self, tip: str, step: float | None, kind: str) -> str:
        """`` (6.43 deg)`` for a step of ``tip`` that differs from the one asked for (fitted), else nothing."""
        asked = self.linear_step if kind == "prismatic" else math.degrees(self.chains[tip].joint_step)
        shown = "" if step is None else f"{step:.6g}"
        unit = "" if kind == "prismatic" else " deg"
        return "" if asked is None or shown in ("", f"{asked:.6g}") else f" ({shown}{unit})"

    def terms_dict(self) -> dict[str, object]:
        """The objective's terms (NaN as None), the feasibility and the finger aggregate, JSON-ready."""
        assert self.terms is not None
        values = {k: (v if math.isfinite(v) else None) for k, v in self.terms.as_dict().items()}
        return {**values, "feasible": bool(self.terms.feasible), "finger_terms": self.finger_terms}

    def table(self) -> str:
        """A plain-text table: one row per tip (raw and normalised metrics), then each tip's joints."""
        d = self.as_dict()
        thumb = f", thumb {self.thumb}" if self.thumb else ""
        oriented = bool(self.reachability)
        bins = f", {self.bins} orientation bins, opposition {d['opposition_deg']:g} deg" if oriented else ""
        lines = [
            f"joint step {d['joint_step_deg']:g} deg, voxel size {self.voxel_size:.6g} ({self.voxel_source}), "
            f"L = {self.length:.6g} ({self.length_source}), engine {self.engine}{thumb}{bins}"
            + ("" if self.collisions == "none" else f", collisions {self.collisions}")
        ]
        width = max(8, *(len(t) for t in d["tips"])) + 2
        lines.append(
            f"{'tip':<{width}}{'joints':>7}{'rank':>5}{'configs':>11}{'W':>12}{'W/L^r':>10}{'voxels':>8}"
            f"{'volume':>11}{'vol/L^3':>10}{'s':>10}{'s/L':>8}"
            + (f"{'reach idx':>10}" if oriented else "")
            + f"{'overlap':>11}{'ovr/L^3':>10}"
            + (f"{'opposable':>11}{'opp/L^3':>10}" if self.opposable else "")
        )
        none = f"{'-':>11}{'-':>10}" if self.opposable else ""
        for tip, e in d["tips"].items():
            n = e["normalised"]
            reach = (
                (f"{e['reachability_index']:10.4g}" if "reachability_index" in e else f"{'-':>10}") if oriented else ""
            )
            ovr, opp = (f"{e[k]:11.4g}{n[k]:10.4g}" if k in e else none for k in ("overlap", "opposable"))
            lines.append(
                f"{tip:<{width}}{len(e['joints']):>7}{e['rank']:>5}{e['configurations']:>11}"
                f"{e['manipulability']:>12.4g}{n['manipulability']:>10.4g}{e['voxels']:>8}{e['volume']:>11.4g}"
                f"{n['volume']:>10.4g}{e['sensitivity']:>10.4g}{n['sensitivity']:>8.4g}{reach}{ovr}{opp}"
            )
        for tip, e in d["tips"].items():
            joints = zip(e["joints"], e["joint_types"], e["ranges"], e["samples"], e["steps"])
            parts = [
                f"{j} [{lo:g}, {hi:g}]{'' if kind == 'prismatic' else ' deg'} x{n}{self._step_note(tip, st, kind)}"
                for j, kind, (lo, hi), n, st in joints
            ]
            parts += [f"{j} = {c['multiplier']:g} * {c['joint']} + {c['offset']:g}" for j, c in e["mimic"].items()]
            parts += [f"{j} held at {v:g} deg" for j, v in e["held"].items()]
            if "pad_normal" in e:
                parts.append("pad normal (" + ", ".join(f"{x:.4g}" for x in e["pad_normal"]) + ")")
            if "collision_free_fraction" in e:
                parts.append(f"{100 * e['collision_free_fraction']:.4g}% of the configurations free of collisions")
            if "tendon_bands" in e:
                kept = f"{e['configurations']} of {math.prod(e['samples'])} configurations"
                parts.append(f"inside {', '.join(e['tendon_bands'])} ({kept})")
            lines.append(f"{tip} ({e['manipulability_measure']}): " + ", ".join(parts))
        if self.couplings:
            lines.append("couplings: " + ", ".join(c.describe() for c in self.couplings))
        if self.terms is not None:
            t = self.terms_dict()
            shown = "  ".join(f"{k}={v:.6g}" for k, v in t.items() if isinstance(v, float))
            lines.append(f"terms ({t['finger_terms']} over the fingers): {shown}  feasible={t['feasible']}")
        return "\n".join(line.rstrip() for line in lines) + "\n"
