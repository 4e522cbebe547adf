"""The values some settings choose from, in a module light to import (the CLI's parsers read them)."""

from __future__ import annotations

#: Evaluation engines (:mod:`hand_design.engines`).
ENGINES: tuple[str, ...] = ("compiled", "numpy", "reference")
#: What a configuration must not collide with to count (:mod:`hand_design.collisions`).
COLLISIONS: tuple[str, ...] = ("none", "palm", "self")
#: Configurations (the position grids of an evaluation's chains, summed) below which an evaluation that names no
#: engine runs on ``numpy`` (:func:`hand_design.engines.choose_engine`; ``benchmarks/bench_startup.py --crossover``).
NUMPY_BELOW = 1_000_000
#: Configurations below which an evaluation that tests collisions, names no engine and has links whose compiled
#: stand-ins only enclose their geometry (boxes, meshes) runs on ``numpy``, whose collision test is coal's, exact
#: (about 20 µs a configuration: 2 s at this size).
EXACT_COLLISIONS_BELOW = 100_000
