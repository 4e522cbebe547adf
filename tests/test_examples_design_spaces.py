"""The design-space examples (examples/design_spaces): their configurations parse and their spaces enumerate.

The studies themselves are not run here (they take minutes); see examples/design_spaces/README.md.
"""

import importlib.util
import math
import sys
from pathlib import Path

import pytest

from hand_design.study.optimise import is_paper_space
from hand_design.study.optimise_config import OptimiseConfig

HERE = Path(__file__).resolve().parents[1] / "examples" / "design_spaces"


def load(name: str) -> OptimiseConfig:
    return OptimiseConfig.from_file(HERE / f"{name}.toml")


@pytest.fixture
def script(monkeypatch):
    """Import an example script (its folder on sys.path, for ``_common``)."""
    monkeypatch.syspath_prepend(str(HERE))

    def load_script(name: str):
        spec = importlib.util.spec_from_file_location(f"example_{name}", HERE / f"{name}.py")
        module = importlib.util.module_from_spec(spec)
        monkeypatch.setitem(sys.modules, spec.name, module)
        spec.loader.exec_module(module)
        return module

    return load_script


def test_every_toml_has_a_script_and_a_readme_entry():
    tomls = sorted(p.stem for p in HERE.glob("*.toml"))
    assert tomls == ["joint_range", "metacarpal_orientation", "shorter_little"]
    readme = (HERE / "README.md").read_text()
    for name in tomls:
        assert (HERE / f"{name}.py").is_file()
        assert f"{name}.py" in readme


def test_shorter_little_space():
    cfg = load("shorter_little")
    assert cfg.optimiser.method == "exhaustive" and cfg.objective.finger_terms == "mean"
    space = cfg.space
    designs = space.enumerate()
    assert len(designs) == 48 * 27 * 14  # thumb x index-ring x little (sum 0.40, ordered, >= 0.10)
    little = {(d["little_proximal"], d["little_middle"], d["little_distal"]) for d in designs}
    assert len(little) == 14 and all(math.isclose(sum(x), 0.40) for x in little)
    d = designs[0]
    p = space.params(d)
    assert p.lengths_of("middle") == p.lengths_of("ring") == p.lengths_of("index")
    assert math.isclose(sum(p.lengths_of("index")), 0.45)
    # the user sum replaced the paper's 0.45 for the little finger: one sum over its lengths
    sums = [c for c in space.all_constraints if c.kind == "sum" and c.parameters[0] == "little_proximal"]
    assert len(sums) == 1 and sums[0].value == 0.40 and not sums[0].default
    assert not is_paper_space(cfg)
    sample = space.sample(cfg.normalisation.samples, cfg.normalisation.seed)
    assert len(sample) == cfg.normalisation.samples and all(space.violation(s) == 0 for s in sample)


def test_shorter_little_control(script):
    cfg = script("shorter_little").control(load("shorter_little"))
    designs = cfg.space.enumerate()
    assert len(designs) == 48 * 27 * 27
    assert all(math.isclose(sum(cfg.space.params(d).lengths_of("little")), 0.45) for d in designs[:50])


def test_metacarpal_orientation_space():
    cfg = load("metacarpal_orientation")
    assert cfg.study.hand.thumb == (0.21, 0.20, 0.10) and cfg.study.hand.finger == (0.19, 0.16, 0.10)
    designs = cfg.space.enumerate()
    assert len(designs) == 13**3
    p = cfg.space.params(designs[0])
    for axis in ("roll", "pitch", "yaw"):
        assert p.value(f"little_{axis}") == p.value(f"index_{axis}") == pytest.approx(math.radians(-60))
        assert p.value(f"middle_{axis}") == 0.0
    assert p.thumb == (0.21, 0.20, 0.10) and p.lengths_of("little") == (0.19, 0.16, 0.10)
    assert len(cfg.space.sample(cfg.normalisation.samples, cfg.normalisation.seed)) == cfg.normalisation.samples


def test_joint_range_space_and_variants(script):
    cfg = load("joint_range")
    assert cfg.space == OptimiseConfig.paper("2", "exhaustive").space
    assert len(cfg.space.enumerate()) == 1296 and is_paper_space(cfg)
    module = script("joint_range")
    doc = module.tomllib.loads((HERE / "joint_range.toml").read_text())
    for _, chain, joint, widened, _ in module.VARIANTS:
        v = module.variant(doc, chain, joint, widened)
        ranges = v.study.hand.thumb_ranges if chain == "thumb" else v.study.hand.finger_ranges
        got = ranges[joint]
        assert (math.degrees(got.lower), math.degrees(got.upper)) == pytest.approx(tuple(widened))
        assert v.space.base == v.study.hand  # the space evaluates the widened hand
        assert len(v.space.enumerate()) == 1296
    assert is_paper_space(v)  # normalisation "auto" uses the paper's relaxed set of the widened hand
    unordered = module.variant(doc, ordered=False)
    assert not unordered.study.design_ordered and not unordered.space.paper_rules
    assert {c.kind for c in unordered.space.all_constraints} == {"sum", "minimum"}
