"""Collisions in the study front-ends: the configs, the design cache, and ``show``'s colliding layer (issue 23).

Every expected value is computed here: grid sizes from the joint ranges, and the colliding set of a planar finger by
a closed-form sphere-box distance (``test_collisions.PLANAR``).
"""

from __future__ import annotations

import itertools
import math
import re
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from test_collisions import BOX_HI, BOX_LO, L1, L2, PLANAR, R

from hand_design import HandModel
from hand_design.cli import main
from hand_design.exceptions import ConfigError, ModelError
from hand_design.hand_parameters import HandParameters
from hand_design.metrics import ChainMetrics
from hand_design.sampling import Sampling
from hand_design.study.cache import DesignCache, decode, encode
from hand_design.study.config import StudyConfig
from hand_design.study.jobs import DesignJob
from hand_design.study.sweep import sweep
from hand_design.voxels import VoxelSet

ROOT = Path(__file__).resolve().parents[1]
PINCH = ROOT / "tests" / "fixtures" / "templates" / "pinch2_space.toml"


# --- configs -------------------------------------------------------------------------------------------------------


def test_study_config_reads_and_writes_collisions_and_the_capsule_radius():
    text = '[sampling]\ncollisions = "palm"\n[hand]\ncollision_radius = 0.04\n'
    config = StudyConfig.from_toml(text)
    assert config.metrics.collisions == "palm" and config.hand.collision_radius == 0.04
    assert StudyConfig.from_toml(config.to_toml()) == config
    assert 'collisions = "palm"' in config.to_toml() and "collision_radius = 0.04" in config.to_toml()
    default = StudyConfig().to_toml()  # the paper study's config.toml is as it was
    assert "collision" not in default
    # the radius reaches the template: one capsule per phalanx, and the palm box
    args = config.hand.xacro_arguments(thumb=True, fingers=False, visuals=False)
    assert args["collision_radius"] == "0.04"
    assert "collision_radius" not in HandParameters().xacro_arguments()


@pytest.mark.parametrize(
    "toml,needles",
    [
        ('[sampling]\ncollisions = "elbow"\n', ["sampling.collisions", "'elbow'", "'none'", "'palm'", "'self'"]),
        ("[sampling]\ncollisions = 1\n", ["sampling.collisions", "expected a string"]),
        ('[sampling]\ncollisions = "self"\n', ["sampling.collisions", "hand.collision_radius > 0"]),
        ("[hand]\ncollision_radius = -0.01\n", ["hand.collision_radius", "-0.01", ">= 0"]),
    ],
)
def test_bad_collision_settings_are_one_line_exit_2_and_nothing_written(tmp_path, capsys, toml, needles):
    config = tmp_path / "c.toml"
    config.write_text(toml)
    out = tmp_path / "out"
    assert main(["reproduce", "--config", str(config), "--no-cache", "--quiet", "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    for needle in needles:
        assert needle in err, (needle, err)
    assert not out.exists()


def _pinch(tmp_path: Path, hand: str = "", sampling: str = "") -> Path:
    """The test template space with lines added to its ``[hand]`` and a ``[sampling]`` table."""
    shutil.copy(PINCH.parent / "pinch2.urdf.xacro", tmp_path / "pinch2.urdf.xacro")
    text = PINCH.read_text().replace('non_flexion = ["*_abd"]\n', f'non_flexion = ["*_abd"]\n{hand}')
    path = tmp_path / "space.toml"
    path.write_text(text + (f"\n[sampling]\n{sampling}" if sampling else ""))
    return path


def test_a_template_space_takes_collisions_from_its_hand_or_sampling_table(tmp_path):
    from hand_design.study.optimise_config import OptimiseConfig

    for hand, sampling, want in (
        ("", "", "none"),
        ('collisions = "self"\n', "", "self"),
        ("", 'collisions = "palm"\n', "palm"),
        ('collisions = "palm"\n', 'collisions = "palm"\n', "palm"),
    ):
        config = OptimiseConfig.from_file(_pinch(tmp_path, hand, sampling))
        assert config.study.metrics.collisions == want  # what the outputs name
        assert config.source is not None and config.source.sampling.collisions == want  # what each design runs
        job = config.source.job({})
        assert job.sampling.collisions == want
    with pytest.raises(ConfigError, match=r"hand\.collisions.*'self' is not sampling\.collisions 'palm'"):
        OptimiseConfig.from_file(_pinch(tmp_path, 'collisions = "self"\n', 'collisions = "palm"\n'))
    with pytest.raises(ConfigError, match=r"hand\.collisions.*'elbow'"):
        OptimiseConfig.from_file(_pinch(tmp_path, 'collisions = "elbow"\n'))


# --- cache ---------------------------------------------------------------------------------------------------------


def test_a_cache_entry_round_trips_the_collision_free_fraction():
    voxels = VoxelSet(np.array([3, 7, 11], dtype=np.int64), 0.05)
    chains = [
        ChainMetrics("thumb", (0.2, 0.2, 0.11), 0.1, 1980, 0.0173, 0.16, voxels, collision_free_fraction=0.99),
        ChainMetrics("index", (0.2, 0.2, 0.11), 0.1, 2000, 0.0121, 0.15, voxels),
    ]
    back = decode(encode("k", chains), "k")
    assert [m.collision_free_fraction for m in back] == [0.99, None]
    assert [(m.n_configurations, m.manipulability) for m in back] == [(1980, 0.0173), (2000, 0.0121)]


def _thumb(sampling: Sampling, cache: DesignCache) -> tuple[ChainMetrics, int]:
    """The paper thumb of capsule radius 0.06 swept once: its metrics and how many came from ``cache``."""
    hand = HandParameters(collision_radius=0.06)
    (result,), stats = sweep(
        [DesignJob("thumb", hand.thumb, hand, sampling)], cache=cache, executor="serial", quiet=True
    )
    return result[0], stats.cached


def _same(a: ChainMetrics, b: ChainMetrics) -> bool:
    fields = ("n_configurations", "manipulability", "sensitivity", "collision_free_fraction")
    return all(getattr(a, f) == getattr(b, f) for f in fields) and a.voxels == b.voxels


def test_a_cached_none_result_never_answers_a_self_run(tmp_path):
    """One cache, two settings, in both orders: each run equals its no-cache run, and only a repeat hits."""
    base = replace(Sampling.paper(thumb_step=math.radians(30), finger_step=math.radians(30)), voxel_size=0.1)
    none, free = base, replace(base, collisions="self")
    grid = 5 * 5 * 5 * 4 * 4  # thumb ranges 120, 120, 120, 90, 90 degrees at 30 degrees
    fresh = {s.collisions: _thumb(s, DesignCache(None))[0] for s in (none, free)}
    assert fresh["none"].n_configurations == grid and fresh["none"].collision_free_fraction is None
    assert 0 < fresh["self"].n_configurations < grid  # the capsules do collide: the comparison is not trivial
    assert fresh["self"].collision_free_fraction == fresh["self"].n_configurations / grid
    for order in ((none, free), (free, none)):
        cache = DesignCache(tmp_path / "".join(s.collisions for s in order))
        for s in order:
            got, cached = _thumb(s, cache)
            assert cached == 0 and _same(got, fresh[s.collisions])
        for s in order:
            got, cached = _thumb(s, cache)  # a repeat: from the cache, the fraction with it
            assert cached == 1 and _same(got, fresh[s.collisions])


def test_a_template_job_key_names_the_collision_setting():
    from hand_design.spec import HandSpec
    from hand_design.study.optimise_template import TemplateJob

    spec, s = HandSpec.from_tips(["tip"]), Sampling(voxel_size=0.01)
    keys = {c: TemplateJob("<robot/>", spec, replace(s, collisions=c)).cache_key("<robot/>") for c in ("none", "self")}
    assert keys["none"] != keys["self"]


# --- show ----------------------------------------------------------------------------------------------------------


def _planar_tips(step_deg: int = 10) -> tuple[set, set]:
    """Tip positions (rounded) of the planar finger's free and colliding configurations, by the closed form."""
    free, hit = set(), set()
    for a, b in itertools.product(np.radians(np.arange(-90, 91, step_deg)), np.radians(np.arange(0, 141, step_deg))):
        p = np.array([L1 * math.sin(a) + L2 * math.sin(a + b), 0.0, L1 * math.cos(a) + L2 * math.cos(a + b)])
        gap = float(np.linalg.norm(p - np.clip(p, BOX_LO, BOX_HI)))
        (free if gap > R else hit).add(tuple(np.round(p, 9)))
    return free, hit


@pytest.fixture
def planar(tmp_path):
    path = tmp_path / "planar.urdf"
    path.write_text(PLANAR)
    return path


@pytest.mark.parametrize("engine", ["compiled", "reference"])
def test_the_colliding_layer_holds_exactly_the_colliding_configurations(planar, engine):
    from hand_design.spec import HandSpec
    from hand_design.viz.scene import model_scene

    free, hit = _planar_tips()
    assert free and hit
    sampling = Sampling(step=math.radians(10), voxel_size=0.004, collisions="self", engine=engine)
    hand = HandModel.load(planar)
    scene, _ = model_scene(hand, HandSpec.from_tips(["tip"]), sampling, points=10**6)  # every point drawn
    cloud = scene.clouds["tip"]
    assert {tuple(np.round(p, 9)) for p in cloud.colliding} == hit and len(cloud.colliding) == cloud.n_colliding
    assert {tuple(np.round(p, 9)) for p in cloud.points} == free
    hidden, _ = model_scene(hand, HandSpec.from_tips(["tip"]), sampling, points=10**6, colliding=False)
    assert len(hidden.clouds["tip"].colliding) == 0 and len(hidden.clouds["tip"].points) == len(free)


def test_show_draws_the_colliding_layer_and_its_key(planar, tmp_path, capsys):
    from hand_design.viz.legend import legend_html
    from hand_design.viz.scene import model_scene

    free, hit = _planar_tips()
    html = tmp_path / "s.html"
    args = ["show", "--model", str(planar), "--tip", "tip", "--step", "10", "--voxel", "0.004", "--color-by", "chain"]
    assert main([*args, "--points", "100000", "--collisions", "self", "--html", str(html)]) == 0
    err = capsys.readouterr().err
    m = re.search(r"^colliding/tip: ([\d,]+) of the ([\d,]+) colliding", err, flags=re.M)
    assert m and int(m.group(1).replace(",", "")) == int(m.group(2).replace(",", "")) == len(hit), err
    m = re.search(r"^workspace/tip: ([\d,]+) of", err, flags=re.M)
    assert m and int(m.group(1).replace(",", "")) == len(free)
    assert f"tip {len(hit)}" in err  # the console key counts them
    assert "Colliding configurations" in html.read_text() and "colliding/&lt;chain&gt;" in html.read_text()
    assert main([*args, "--collisions", "self", "--hide-colliding", "--html", str(html)]) == 0
    assert "colliding/" not in capsys.readouterr().err
    assert "Colliding configurations" not in html.read_text()
    from hand_design.spec import HandSpec

    scene, _ = model_scene(HandModel.load(planar), HandSpec.from_tips(["tip"]), Sampling(step=math.radians(10)))
    assert "Colliding" not in legend_html([scene], "chain", None)  # no collisions tested: no key


def test_compare_names_the_setting_and_the_free_fraction(planar, tmp_path):
    import csv

    free, hit = _planar_tips()
    table = tmp_path / "hands.toml"
    entry = '[[hand]]\nname = "{0}"\nmodel = "planar.urdf"\ntips = ["tip"]\nvoxel = 0.004\n{1}'
    table.write_text(entry.format("plain", "") + "\n" + entry.format("free", 'collisions = "self"\n'))
    assert main(["compare", str(table), "-o", str(tmp_path / "out"), "--quiet"]) == 0
    rows = {r["hand"]: r for r in csv.DictReader((tmp_path / "out" / "hands.csv").open())}
    assert rows["plain"]["collisions"] == "none" and rows["plain"]["collision_free_fraction"] == ""
    assert rows["free"]["collisions"] == "self" and int(rows["free"]["configurations"]) == len(free)
    assert float(rows["free"]["collision_free_fraction"]) == pytest.approx(len(free) / (len(free) + len(hit)))
    assert "collisions self" in (tmp_path / "out" / "report.md").read_text()


def test_a_template_jobs_collision_meshes_are_found_beside_the_template(tmp_path):
    """A design of a template space finds its relative collision meshes, as the same URDF loaded from beside the
    template does; a missing one is an error unless ``skip_missing_geometry`` (which the cache key then names)."""
    import trimesh

    from hand_design.collisions import HandGeometry
    from hand_design.metrics import evaluate_chain
    from hand_design.study.optimise_config import OptimiseConfig

    (tmp_path / "meshes").mkdir()
    trimesh.creation.box(extents=(0.08, 0.08, 0.02)).export(tmp_path / "meshes" / "palm.stl")
    trimesh.creation.box(extents=(0.01, 0.01, 0.03)).export(tmp_path / "meshes" / "bone.stl")
    space = _pinch(tmp_path, 'collisions = "palm"\n')
    template = tmp_path / "pinch2.urdf.xacro"
    mesh = '<collision><origin xyz="0 0 {z}"/><geometry><mesh filename="meshes/{m}.stl"/></geometry></collision>'
    text = template.read_text()
    text = text.replace('<link name="palm"/>', f'<link name="palm">{mesh.format(z=-0.012, m="palm")}</link>')
    for link, z in (("f_prox", 0.025), ("f_dist", 0.015)):  # palm and f_prox adjacent (the module docstring)
        text = text.replace(f'<link name="{link}"/>', f'<link name="{link}">{mesh.format(z=z, m="bone")}</link>')
    template.write_text(text)
    config = OptimiseConfig.from_file(space)
    assert config.source is not None
    job = config.source.job({"f_prox": 0.05, "f_dist": 0.04})
    _, metrics, _ = job.evaluate()
    (tmp_path / "design.urdf").write_text(job.urdf_text)  # the independent path: a file beside the template
    hand = HandModel.load(tmp_path / "design.urdf")
    hand.collision_geometry = HandGeometry.of(hand)
    built = config.source.spec.build(hand)
    alone = evaluate_chain(hand, built["f_tip"], job.sampling)
    got = metrics[config.source.spec.names.index("f_tip")]
    assert got.collision_free_fraction == alone.collision_free_fraction < 1  # the palm box is met
    assert got.voxels == alone.voxels and got.manipulability == alone.manipulability

    (tmp_path / "meshes" / "bone.stl").unlink()
    with pytest.raises(ModelError, match=r"bone\.stl"):
        job.evaluate()
    skipping = replace(job, skip_missing_geometry=True)
    _, metrics, _ = skipping.evaluate()
    assert metrics[config.source.spec.names.index("f_tip")].collision_free_fraction == 1.0  # no bone: nothing met
    assert skipping.cache_key(job.urdf_text) != job.cache_key(job.urdf_text)


def test_with_enclosing_stand_ins_a_small_evaluation_defaults_to_the_exact_answer(tmp_path):
    """Named no engine, an evaluation whose compiled stand-ins only enclose a link (a box bone) runs on numpy, whose
    collision test is coal's: it equals the reference engine; with exact stand-ins (spheres) it stays compiled."""
    from hand_design.hand_metrics import evaluate_chains

    boxy = PLANAR.replace(f'<sphere radius="{R}"/>', f'<box size="{2 * R} {2 * R} {2 * R}"/>')
    assert boxy != PLANAR
    runs = {}
    for name, text in (("round", PLANAR), ("boxy", boxy)):
        (tmp_path / f"{name}.urdf").write_text(text)
        hand = HandModel.from_urdf(tmp_path / f"{name}.urdf", ["tip"])
        for engine in (None, "reference", "compiled"):
            s = Sampling(step=math.radians(5), voxel_size=0.005, collisions="palm", engine=engine)
            runs[name, engine] = evaluate_chains(hand, hand.chains, s)
    assert runs["round", None].engine == "compiled" and runs["boxy", None].engine == "numpy"
    free = {k: ev.metrics["tip"].collision_free_fraction for k, ev in runs.items()}
    assert free["boxy", None] == free["boxy", "reference"]
    assert free["boxy", "compiled"] < free["boxy", "reference"] < 1  # the enclosing capsule adds collisions
    assert runs["boxy", None].metrics["tip"].voxels == runs["boxy", "reference"].metrics["tip"].voxels
