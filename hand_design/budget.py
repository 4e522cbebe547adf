"""The memory and work budgets, and the sizes in bytes checked against them before anything is allocated.

See docs/method.md, "Limits": the estimates are upper bounds of what the code holds at once, final arrays
and temporaries, with the factors stated per function.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass

from .chain import Chain, PathJoint
from .exceptions import GridTooLargeError, InvalidParameterError

#: Environment variable: the memory budget in bytes (default: half of the machine's RAM).
MEMORY_BUDGET_ENV = "HAND_DESIGN_MEMORY_BUDGET"
#: Environment variable: the largest joint grid, in configurations (default :data:`MAX_CONFIGURATIONS`).
CONFIGURATIONS_ENV = "HAND_DESIGN_MAX_CONFIGURATIONS"
#: Largest joint grid of one chain (configurations) by default: the work budget (docs/method.md, "Limits").
MAX_CONFIGURATIONS = 2**32

#: Bytes of one sample of a sampled joint (float64).
VALUE_BYTES = 8
#: Bytes of one placement (3 x 3 rotation and translation, float64) of a path joint at one sample.
PLACEMENT_BYTES = 96
#: Bytes per design held by a study: its lengths, its chains' metrics and voxel keys.
DESIGN_BYTES = 32 * 1024
#: Bytes per design of :func:`~hand_design.design_sets.enumerate_designs` alone (two tuples and a list slot).
ENUMERATED_DESIGN_BYTES = 512
#: Bytes per (thumb, finger) pair held by a study: overlaps, terms, objectives, feasibility, temporaries.
PAIR_BYTES = 256
#: Largest number of inner-grid points :class:`~hand_design.kinematics.ChainKinematics` expands once.
INNER_LIMIT = 2**16
#: Target number of configurations per streamed chunk of the kinematics.
CHUNK_POINTS = 2**20


def _read_env(name: str) -> int | None:
    text = os.environ.get(name, "").strip()
    if not text:
        return None
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value >= 1 and value == int(value)):
        raise InvalidParameterError(
            f"environment variable {name}={text!r} must be a whole number >= 1", name=name, value=text
        )
    return int(value)


def _ram() -> int:
    """The machine's RAM in bytes: what psutil reads on POSIX, without importing it (0.05-0.1 s)."""
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, ValueError, OSError):  # pragma: no cover - not POSIX
        import psutil

        return int(psutil.virtual_memory().total)


def _default_budget() -> tuple[int, str]:
    ram = _ram()
    try:  # the address-space limit (RLIMIT_AS, as ulimit -v sets it)
        import resource

        limit = resource.getrlimit(resource.RLIMIT_AS)[0]
    except (ImportError, OSError, ValueError, AttributeError):  # pragma: no cover - not POSIX
        limit = -1
    if 0 < limit < ram and limit != resource.RLIM_INFINITY:
        return limit // 2, f"half of this process's {format_bytes(limit)} address-space limit"
    return ram // 2, f"half of this machine's {format_bytes(ram)} of RAM"


def memory_budget(budget: int | None = None) -> int:
    """The memory budget in bytes: ``budget``, else :data:`MEMORY_BUDGET_ENV`, else half the RAM (or ``ulimit -v``).

    InvalidParameterError when ``budget`` or the environment variable is not a whole number >= 1.
    """
    if budget is not None:
        if isinstance(budget, bool) or not isinstance(budget, int) or budget < 1:
            raise InvalidParameterError(
                f"memory_budget {budget!r} must be a whole number of bytes >= 1", name="memory_budget", value=budget
            )
        return budget
    env = _read_env(MEMORY_BUDGET_ENV)
    return _default_budget()[0] if env is None else env


def budget_source(budget: int | None = None) -> str:
    """Where :func:`memory_budget` took its value from, for messages."""
    if budget is not None:
        return "memory_budget="
    if _read_env(MEMORY_BUDGET_ENV) is not None:
        return f"{MEMORY_BUDGET_ENV}"
    return f"{_default_budget()[1]}; {MEMORY_BUDGET_ENV} sets it in bytes"


def configuration_limit(limit: int | None = None) -> int:
    """The largest joint grid (configurations): ``limit``, else :data:`CONFIGURATIONS_ENV`, else the default."""
    if limit is not None:
        return int(limit)
    env = _read_env(CONFIGURATIONS_ENV)
    return MAX_CONFIGURATIONS if env is None else env


def configuration_source(limit: int | None = None) -> str:
    """Where :func:`configuration_limit` took ``limit`` from, for messages."""
    env = _read_env(CONFIGURATIONS_ENV)
    if limit is None or limit == configuration_limit():
        return CONFIGURATIONS_ENV if env is not None else f"the default work budget; {CONFIGURATIONS_ENV} sets it"
    return "max_configurations="


def format_count(n: int | float) -> str:
    """A count for messages: ``'5.64e+06'``, ``'27'``, or ``'1e+600'`` for counts no float holds."""
    if isinstance(n, int) and abs(n) >= 10**300:
        return f"1e+{len(str(abs(n))) - 1}"
    return f"{n:.3g}" if abs(n) >= 10**6 else f"{n:g}"


def format_bytes(n: float) -> str:
    """``n`` bytes in binary units, 3 significant digits: ``'13.2 GiB'``, ``'512 B'``."""
    if isinstance(n, int) and n >= 10**300:
        return f"{format_count(n)} B"
    units = ("B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB")
    value = float(n)
    for unit in units:
        if abs(value) < 1024 or unit == units[-1]:
            break
        value /= 1024
    return f"{int(n)} B" if unit == "B" else f"{value:.3g} {unit}"


def check_bytes(
    what: str,
    nbytes: int,
    *,
    budget: int | None = None,
    hint: str,
    fix: Sequence[str] = (),
    name: str | None = None,
    value: object = None,
) -> None:
    """Raise :class:`GridTooLargeError` when ``nbytes`` exceeds the memory budget.

    ``what`` names what would be allocated (``"the voxel keys of chain 'thumb'"``), ``hint`` what to change;
    ``fix``, ``name`` and ``value`` go to the error's fields.
    """
    limit = memory_budget(budget)
    if nbytes <= limit:
        return
    raise GridTooLargeError(
        f"{what} would need {format_bytes(nbytes)}, over the memory budget of {format_bytes(limit)} "
        f"({budget_source(budget)}); {hint}",
        name=name,
        value=value,
        fix=fix,
    )


@dataclass(frozen=True)
class KinematicsSize:
    """Estimated bytes of one chain's kinematics over its grid (see :func:`kinematics_bytes`)."""

    configurations: int
    values: int
    placements: int
    inner_points: int
    inner: int
    outer_points: int
    outer: int
    chunk_points: int
    chunk: int

    @property
    def total(self) -> int:
        """Bytes held at once, at most."""
        return self.values + self.placements + self.inner + self.outer + self.chunk

    def breakdown(self) -> str:
        """``'joint samples 1.2 GiB, placements ...'`` for messages."""
        return (
            f"joint samples {format_bytes(self.values)}, placements {format_bytes(self.placements)}, "
            f"inner part of {self.inner_points:.4g} points {format_bytes(self.inner)}, "
            f"outer part of {self.outer_points:.4g} placements {format_bytes(self.outer)}, "
            f"streamed chunks {format_bytes(self.chunk)}"
        )


def split_level(path: Sequence[PathJoint], shape: Sequence[int], inner_limit: int = INNER_LIMIT) -> int:
    """Path index ``K`` of the first inner joint: the smallest valid split with at most ``inner_limit`` inner points."""

    def inner_axes(k: int) -> set[int]:
        return {p.axis for p in path[k:] if not p.held}

    valid = [k for k in range(len(path)) if not ({p.axis for p in path[:k] if not p.held} & inner_axes(k))]
    for k in valid:
        if math.prod(int(shape[a]) for a in inner_axes(k)) <= inner_limit:
            return k
    return valid[-1]


def kinematics_bytes(
    path: Sequence[PathJoint], shape: Sequence[int], *, inner_limit: int = INNER_LIMIT, chunk_points: int = CHUNK_POINTS
) -> KinematicsSize:
    """Bytes of :class:`~hand_design.kinematics.ChainKinematics` over a grid of ``shape``, from the counts alone.

    Split as :func:`split_level` splits it; the factors per sample, point, placement and chunk are those of
    docs/method.md, "Limits" (a chunk: the larger of the positions pass, 96 B a configuration, and the Jacobian
    pass, ``48 m + 72 e + 32`` B).
    """
    shape = [int(n) for n in shape]
    level = split_level(path, shape, inner_limit)
    inner_axes = {p.axis for p in path[level:] if not p.held}
    outer = [p.axis for p in path[:level] if not p.held]
    outer_axes, moving_outer = set(outer), len(outer)
    n_in = math.prod(shape[a] for a in inner_axes)
    n_out = math.prod(shape[a] for a in outer_axes)
    per = max(1, chunk_points // max(1, n_in))
    chunk = min(per, n_out) * n_in
    m = len(shape)
    return KinematicsSize(
        configurations=math.prod(shape),
        values=VALUE_BYTES * sum(shape),
        placements=PLACEMENT_BYTES * sum(1 if p.held else shape[p.axis] for p in path),
        inner_points=n_in,
        inner=n_in * (2 * 24 * (1 + len(inner_axes)) + 96),
        outer_points=n_out,
        outer=n_out * 3 * (96 + 72 * moving_outer),
        chunk_points=chunk,
        chunk=chunk * max(96, 48 * m + 72 * moving_outer + 32),
    )


def most_sampled(shape: Sequence[int], names: Sequence[str], count: int = 3) -> str:
    """``'j1 (121 samples), j2 (91 samples)'``: the joints with the most samples, for messages."""
    most = sorted(zip(shape, names), key=lambda t: -t[0])[:count]
    return ", ".join(f"{n} ({c} samples)" for c, n in most)


#: What to change when a chain's grid is too large (the library's parameter names).
GRID_HINT = (
    "hold joints at fixed values (hold=), give them narrower ranges (ranges=), "
    "evaluate from a frame nearer the tips (base=), or use a coarser step"
)


def check_kinematics(
    chain: Chain,
    shape: Sequence[int],
    *,
    budget: int | None = None,
    inner_limit: int = INNER_LIMIT,
    chunk_points: int = CHUNK_POINTS,
) -> KinematicsSize:
    """Raise :class:`GridTooLargeError` when ``chain``'s kinematics on ``shape`` exceed the budget; return the size."""
    size = kinematics_bytes(chain.path, shape, inner_limit=inner_limit, chunk_points=chunk_points)
    dims, n = " x ".join(str(int(n)) for n in shape), size.configurations
    check_bytes(
        f"chain {chain.name!r} on its joint grid {dims} = {n:.3g} configurations ({size.breakdown()})",
        size.total,
        budget=budget,
        hint=f"the joints with the most samples are {most_sampled(shape, chain.joint_names)}; {GRID_HINT}",
        fix=("hold", "ranges", "base", "step"),
        name=chain.name,
        value=size.configurations,
    )
    return size


#: Largest flag array (bytes: one per voxel of the bounds and bin) of the compiled engine's binned pass; larger
#: bounds have their bits ORed on one thread instead.
FLAG_LIMIT = 2**26


def voxel_bytes(
    voxels: int, configurations: int | None, *, dense: bool, chunk_points: int | None = None, words: int = 0
) -> int:
    """Bytes of a voxel accumulator over bounds of ``voxels`` voxels fed ``configurations`` points.

    Dense: the bitmap and 16 B per occupied voxel; sparse: 32 B per kept key (docs/method.md, "Limits");
    ``configurations`` None: the bitmap alone (sparse: 0). Orientation masks of ``words`` uint64 words add,
    dense, the compiled engine's flag bytes and padded copy (64 words B each per voxel, within
    :data:`FLAG_LIMIT`), the packed words and masks and the result's masks (8 words B each); sparse, each kept
    key's mask and its sorted copy.
    """
    mask = 8 * words
    if dense:
        occupied = voxels if configurations is None else min(voxels, configurations)
        binned = 0
        if words:
            flags = (voxels + 1) * 64 * words <= FLAG_LIMIT  # the compiled engine's flag bytes (else ORed bits)
            binned = (voxels + 1) * ((128 * words if flags else 0) + 2 * mask) + mask * occupied
        return voxels + 1 + 16 * occupied + binned
    if configurations is None:
        return 0
    per = CHUNK_POINTS if chunk_points is None else max(1, int(chunk_points))
    chunks = max(1, -(-configurations // per))
    return (32 + 2 * mask) * min(configurations, chunks * voxels)


def design_set_bytes(thumb: int, finger: int) -> int:
    """Bytes of a study over ``thumb`` x ``finger`` designs: :data:`DESIGN_BYTES` each, :data:`PAIR_BYTES` a pair."""
    return (thumb + finger) * DESIGN_BYTES + thumb * finger * PAIR_BYTES
