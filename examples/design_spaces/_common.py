"""Helpers shared by the design-space examples: arguments, a cached run, optima under other weights."""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Mapping, Sequence
from pathlib import Path

from hand_design.study import DesignCache
from hand_design.study.optimise import OptimiseResult, run_optimise
from hand_design.study.optimise_config import OptimiseConfig
from hand_design.study.optimise_evaluator import Evaluation, weighted
from hand_design.study.outputs.optimise import write_optimise_outputs
from hand_design.study.pairs import Normalisation

HERE = Path(__file__).resolve().parent


def arguments(name: str, doc: str | None, **flags: str) -> argparse.Namespace:
    """``-o DIR`` (default ``results/<name>``), ``--quiet`` and a ``--flag`` per keyword (its help)."""
    p = argparse.ArgumentParser(description=(doc or "").strip().splitlines()[0])
    p.add_argument("-o", "--output", default=f"results/{name}", help="output folder (default: %(default)s)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    for flag, text in flags.items():
        p.add_argument(f"--{flag.replace('_', '-')}", action="store_true", help=text)
    return p.parse_args()


def config(name: str) -> OptimiseConfig:
    """The example's configuration, ``<name>.toml`` next to this file."""
    return OptimiseConfig.from_file(HERE / f"{name}.toml")


def run(cfg: OptimiseConfig, out: Path, *, cache: Path, quiet: bool) -> OptimiseResult:
    """Run ``cfg`` with the design cache ``cache`` and write its outputs to ``out``."""
    t0 = time.perf_counter()
    result = run_optimise(cfg, cache=DesignCache(cache), quiet=quiet)
    write_optimise_outputs(result, out)
    print(
        f"{out}: {result.search_evaluations} designs, {result.stats.computed} chain jobs computed, "
        f"{result.stats.cached} from the cache; normalisation {result.normalisation.method} "
        f"({result.normalisation.description}); {time.perf_counter() - t0:.1f} s"
    )
    return result


def best(
    result: OptimiseResult, weights: Sequence[float], norm: Normalisation | None = None
) -> tuple[Evaluation, float]:
    """The best searched feasible design for ``weights`` (and normalisation ``norm``), and its objective."""
    norm = norm or result.normalisation.values
    scored = []
    for i in result.searched:
        e = result.evaluations[i]
        if e.feasible:
            scored.append((weighted(e.terms, norm, weights), -e.index, e))
    f, _, e = max(scored, key=lambda t: (t[0], t[1]))
    return e, f


def lengths(values: Mapping[str, float], cfg: OptimiseConfig, chain: str) -> tuple[float, float, float]:
    """The three lengths of ``chain`` in a design (tied and fixed ones included)."""
    p = cfg.space.params(values)
    a, b, c = p.lengths_of(chain)
    return (round(a, 6), round(b, 6), round(c, 6))


def show(x: Sequence[float]) -> str:
    """``0.21/0.20/0.10``."""
    return "/".join(f"{v:.2f}" for v in x)


def ratios(x: Sequence[float]) -> str:
    """Each length as a fraction of the chain's sum: ``0.47/0.36/0.22``."""
    s = math.fsum(x)
    return "/".join(f"{v / s:.2f}" for v in x)


def table(header: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    """A Markdown table."""
    cells = [[str(c) for c in header], *[[str(c) for c in r] for r in rows]]
    width = [max(len(r[i]) for r in cells) for i in range(len(header))]
    lines = ["| " + " | ".join(c.ljust(w) for c, w in zip(r, width)) + " |" for r in cells]
    lines.insert(1, "|" + "|".join("-" * (w + 2) for w in width) + "|")
    return "\n".join(lines)
