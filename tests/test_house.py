"""The package's shape does not regress: no import cycles, no bare built-in raises, few in-function imports.

The measures come from `tests/house.py`, which reads the source with `ast`; the first tests check it on a
small package written here, whose cycles, imports and raises are known by construction.
"""

from pathlib import Path

import house


def _package(root: Path, files: dict[str, str]) -> Path:
    for name, text in files.items():
        path = root / "hand_design" / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return root


TOY = {
    "__init__.py": "",
    # a -> b (a module named by `from . import`), b -> sub.c (in a function), sub.c -> a (TYPE_CHECKING)
    "a.py": "from . import b\nthing = 1\n",
    "b.py": "def f():\n    from .sub import c\n    return c\n",
    "sub/__init__.py": "from ..a import thing\n",  # a name of module a, not a module: sub -> a
    "sub/c.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from hand_design import a\n",
    "d.py": "import hand_design.d\nimport numpy\n",  # a self-loop; numpy is not the package's
    "e.py": (
        "from .exceptions import Bad\n"
        "def g(x):\n"
        "    if x:\n        raise ValueError('x')\n"
        "    if x > 1:\n        raise KeyError\n"
        "    raise Bad('fine')\n" + "    pass\n" * 75
    ),
    "exceptions.py": "class Bad(Exception):\n    pass\n",
}


def test_house_reads_the_toy_package(tmp_path):
    root = _package(tmp_path, TOY)
    edges = {(e.source, e.target, e.kind) for e in house.imports(root)}
    assert edges == {
        ("hand_design.a", "hand_design.b", "top"),
        ("hand_design.b", "hand_design.sub.c", "function"),
        ("hand_design.sub", "hand_design.a", "top"),
        ("hand_design.sub.c", "hand_design.a", "type_checking"),
        ("hand_design.d", "hand_design.d", "top"),
        ("hand_design.e", "hand_design.exceptions", "top"),
    }
    assert house.cycles(house.imports(root)) == [
        ["hand_design.a", "hand_design.b", "hand_design.sub.c"],
        ["hand_design.d"],
    ]
    assert house.function_import_statements(root) == [("hand_design.b", 2)]
    assert house.bare_raises(root) == [("hand_design.e", 4, "ValueError"), ("hand_design.e", 6, "KeyError")]
    assert house.long_functions(root) == [("hand_design.e:g", 6 + 75)]  # lines 2..81
    assert house.package_lines(root) == sum(text.count("\n") for text in TOY.values())
    assert house.long_modules(root, limit=80) == [("hand_design.e", 82)]


#: In-function imports of the package's own modules (statements). The ceiling only goes down: an
#: in-function import is for an optional or heavy dependency, not for the package's own modules.
FUNCTION_IMPORTS_CEILING = 7
#: Physical lines of the package (issue 20: at most 16,000; issue 21, MJCF read by MuJoCo, raised it to 16,240;
#: issue 21's tendon bands, issue 22's hardening and issue 23's collision engines to 18,140; issue 23's study
#: configs, colliding layer, pair groups and exact default, and issue 24's lazy CLI, URDF checks and xacro
#: cache to 18,880; issue 24's traced Xacro and vectorised kernels, and issue 23's vectorised collision kernels, to
#: 19,700).
#: The ceiling only goes down, and a capability that must raise it says why in its issue note.
PACKAGE_LINES_CEILING = 19_700


def test_in_function_imports_of_the_package_stay_under_the_ceiling():
    statements = house.function_import_statements()
    assert len(statements) <= FUNCTION_IMPORTS_CEILING, "\n".join(f"{m}:{line}" for m, line in statements)


def test_the_package_stays_under_its_line_ceiling():
    assert house.package_lines() <= PACKAGE_LINES_CEILING, house.long_modules(limit=300)


def test_no_import_cycles_among_the_package_modules():
    """Top-level, in-function and TYPE_CHECKING imports all count."""
    edges = house.imports()
    found = house.cycles(edges)
    assert not found, "\n".join(
        f"{e.source}:{e.line} -> {e.target} ({e.kind})" for c in found for e in house.cycle_edges(edges, c)
    )


def test_no_bare_builtin_raises_in_the_package():
    """No bare ValueError, KeyError, RuntimeError, TypeError or IndexError: HandDesignError subclasses instead."""
    found = house.bare_raises()
    assert not found, "\n".join(f"{m}:{line} {exc}" for m, line, exc in found)


def test_no_module_over_400_lines_and_no_function_over_80():
    """A long module or function is a sign of two concepts in one room (DESIGN.md): split it."""
    assert not house.long_modules(), house.long_modules()
    assert not house.long_functions(), house.long_functions()
