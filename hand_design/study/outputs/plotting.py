"""Matplotlib for the study's figures: ``pyplot`` on the Agg backend, the atomic PNG writer, the chain colours."""

from __future__ import annotations

from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING

from ..._io import atomic_open

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: Colour of each chain in every figure.
CHAIN_COLORS = {"thumb": "#e61a1a", "index": "#1a59f2", "middle": "#0dbf26", "ring": "#ff8c00", "little": "#a626d9"}
#: Markers of the cases, in case order.
CASE_MARKERS = "o^sDvP*Xh"


def pyplot() -> ModuleType:
    """Matplotlib's ``pyplot`` on the Agg backend (imported on first use)."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def save_png(fig: Figure, path: Path) -> Path:
    """Write ``fig`` to ``path`` as PNG atomically, close it, and return ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_open(path, "wb") as fh:
        fig.savefig(fh, format="png", dpi=110)
    pyplot().close(fig)
    return path
