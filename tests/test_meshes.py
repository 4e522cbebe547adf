"""Mesh references of a URDF resolved on disk: package://, relative, absolute, missing; the real Allegro."""

from __future__ import annotations

import io
import logging
import os
from pathlib import Path

import numpy as np
import pytest

from hand_design.sources.meshes import resolve_mesh_paths
from hand_design.sources.models import ALLEGRO_RIGHT, EXAMPLE_ROBOT_DATA_SHARE, example_robot_data_dir


def _box_stl(path: Path, extents) -> Path:
    import trimesh

    path.parent.mkdir(parents=True, exist_ok=True)
    trimesh.creation.box(extents=extents).export(path)
    return path


def _link(name: str, filename: str, z: float) -> str:
    return (
        f'<link name="{name}"><visual><origin xyz="0 0 {z}"/><geometry><mesh filename="{filename}"/></geometry>'
        f'</visual><collision><geometry><mesh filename="{filename}"/></geometry></collision></link>'
    )


@pytest.fixture
def package_tree(tmp_path):
    """A workspace: the URDF in ws/src/my_hand/urdf, meshes in its package, a sibling package, elsewhere."""
    ws = tmp_path / "ws" / "src"
    meshes = {
        "own": _box_stl(ws / "my_hand" / "meshes" / "palm.stl", (0.1, 0.02, 0.1)),
        "sibling": _box_stl(ws / "other_pkg" / "meshes" / "f.stl", (0.01, 0.01, 0.04)),
        "relative": _box_stl(ws / "my_hand" / "meshes" / "rel.stl", (0.02, 0.01, 0.03)),
        "absolute": _box_stl(tmp_path / "abs" / "a b.stl", (0.03, 0.01, 0.01)),
        "user": _box_stl(tmp_path / "elsewhere" / "ext_pkg" / "m" / "e.stl", (0.01, 0.05, 0.01)),
        "user_self": _box_stl(tmp_path / "self" / "self_pkg" / "s.stl", (0.04, 0.04, 0.01)),
    }
    refs = {
        "own": "package://my_hand/meshes/palm.stl",
        "sibling": "package://other_pkg/meshes/f.stl",
        "relative": "../meshes/rel.stl",
        "absolute": str(meshes["absolute"]),
        "file": "file://" + str(meshes["absolute"]).replace(" ", "%20"),
        "user": "package://ext_pkg/m/e.stl",
        "user_self": "package://self_pkg/s.stl",
        "missing": "package://nope/x.stl",
        "missing_rel": "../meshes/gone.stl",
    }
    joints = "".join(
        f'<joint name="j{k}" type="revolute"><parent link="base"/><child link="l_{key}"/>'
        f'<axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
        for k, key in enumerate(refs)
    )
    links = "".join(_link(f"l_{key}", ref, 0.01 * k) for k, (key, ref) in enumerate(refs.items()))
    text = f'<?xml version="1.0"?>\n<robot name="t"><!-- a comment --><link name="base"/>{links}{joints}</robot>'
    urdf = ws / "my_hand" / "urdf" / "hand.urdf"
    urdf.parent.mkdir(parents=True)
    urdf.write_text(text)
    user_dirs = [str(tmp_path / "elsewhere"), str(tmp_path / "self" / "self_pkg")]
    return urdf, refs, meshes, user_dirs


def test_references_resolve_by_the_rules(package_tree, caplog):
    """Each kind of reference lands on the file written for it; missing ones are named and their elements dropped."""
    import pinocchio as pin

    urdf, refs, meshes, user_dirs = package_tree
    text = urdf.read_text()
    with caplog.at_level(logging.WARNING, logger="hand_design.sources.meshes"):
        res = resolve_mesh_paths(text, urdf, user_dirs)
    expected = {refs[k]: str(meshes[k]) for k in ("own", "sibling", "relative", "absolute", "user", "user_self")}
    expected[refs["file"]] = str(meshes["absolute"])
    assert dict(res.resolved) == expected
    assert res.missing == (refs["missing"], refs["missing_rel"])
    assert len(caplog.records) == 1
    message = caplog.records[0].getMessage()
    assert "2 mesh files not found" in message and refs["missing"] in message and refs["missing_rel"] in message
    # Pinocchio draws every found mesh from the rewritten text, once as visual and once as collision geometry.
    model = pin.buildModelFromXML(text)
    for kind in (pin.GeometryType.VISUAL, pin.GeometryType.COLLISION):
        geom = pin.buildGeomFromUrdfString(model, res.urdf, kind)
        by_link = {model.frames[o.parentFrame].name: o.meshPath for o in geom.geometryObjects}
        want = {f"l_{k}": str(meshes["absolute" if k == "file" else k]) for k in refs if not k.startswith("missing")}
        assert by_link == want
    # The package folders returned are what Pinocchio's own package:// lookup needs.
    pkg_only = text.replace(refs["relative"], refs["own"]).replace(refs["absolute"], refs["own"])
    pkg_only = pkg_only.replace(refs["file"], refs["own"]).replace(refs["missing"], refs["own"])
    pkg_only = pkg_only.replace(refs["missing_rel"], refs["own"])
    geom = pin.buildGeomFromUrdfString(model, pkg_only, pin.GeometryType.VISUAL, package_dirs=list(res.package_dirs))
    assert {os.path.realpath(o.meshPath) for o in geom.geometryObjects} == {
        os.path.realpath(meshes[k]) for k in ("own", "sibling", "user", "user_self")
    }


def test_rewritten_text_loads_in_yourdfpy_with_the_same_meshes(package_tree):
    """An independent loader reads the same files: yourdfpy's mesh bounds are the boxes written."""
    import yourdfpy

    urdf, refs, meshes, user_dirs = package_tree
    res = resolve_mesh_paths(urdf.read_text(), urdf, user_dirs)
    robot = yourdfpy.URDF.load(io.StringIO(res.urdf), load_meshes=True, build_scene_graph=True)
    sizes = sorted(tuple(np.round(g.extents, 6)) for g in robot.scene.geometry.values())
    import trimesh

    files = [meshes["absolute" if k == "file" else k] for k in refs if not k.startswith("missing")]
    want = sorted(tuple(np.round(trimesh.load(f).extents, 6)) for f in files)
    assert sizes == want


def test_no_change_keeps_the_text_and_text_without_a_file(tmp_path, monkeypatch):
    """Text with nothing to rewrite comes back as it was; without a file, relative paths use the working directory."""
    mesh = _box_stl(tmp_path / "m.stl", (0.01, 0.01, 0.01))
    text = f'<robot name="t">{_link("a", str(mesh), 0)}</robot>'
    res = resolve_mesh_paths(text, tmp_path / "x.urdf")
    assert res.urdf is text and res.missing == () and res.resolved == {str(mesh): str(mesh)}
    monkeypatch.chdir(tmp_path)
    res = resolve_mesh_paths(f'<robot name="t">{_link("a", "m.stl", 0)}</robot>')
    assert res.resolved == {"m.stl": str(mesh)}
    res = resolve_mesh_paths(f'<robot name="t">{_link("a", "package://p/m.stl", 0)}</robot>', None, [str(tmp_path)])
    assert res.missing == ("package://p/m.stl",)
    (tmp_path / "p").mkdir()
    (tmp_path / "p" / "m.stl").write_bytes(mesh.read_bytes())
    res = resolve_mesh_paths(f'<robot name="t">{_link("a", "package://p/m.stl", 0)}</robot>', None, [str(tmp_path)])
    assert res.resolved == {"package://p/m.stl": str(tmp_path / "p" / "m.stl")}
    assert res.package_dirs == (str(tmp_path),)


def test_example_robot_data_dir_searches_site_folders(tmp_path, monkeypatch):
    """A cmeel.prefix tree on sys.path is found (the layout ``pip install example-robot-data`` makes)."""
    share = tmp_path / EXAMPLE_ROBOT_DATA_SHARE
    (share / "robots").mkdir(parents=True)
    monkeypatch.setitem(__import__("sys").modules, "example_robot_data", None)  # no Python module
    monkeypatch.syspath_prepend(str(tmp_path))
    assert example_robot_data_dir() == share


def _erd() -> Path:
    env = os.environ.get("EXAMPLE_ROBOT_DATA_DIR")
    if env:
        root = Path(env)
        for candidate in (root, root / EXAMPLE_ROBOT_DATA_SHARE):
            if (candidate / ALLEGRO_RIGHT).is_file():
                return candidate
        pytest.skip(f"EXAMPLE_ROBOT_DATA_DIR={env} holds no {ALLEGRO_RIGHT}")
    found = example_robot_data_dir()
    if found is None or not (found / ALLEGRO_RIGHT).is_file():
        pytest.skip(
            "example-robot-data is not installed (pip install 'hand_design[models]', or set EXAMPLE_ROBOT_DATA_DIR "
            "to an unzipped wheel)"
        )
    return found


@pytest.fixture
def allegro(monkeypatch):
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    return _erd() / ALLEGRO_RIGHT


def test_allegro_meshes_resolve_without_ros(allegro):
    """Every Allegro mesh (package://example-robot-data/...) is found from the URDF's own ancestors."""
    import pinocchio as pin

    text = allegro.read_text()
    res = resolve_mesh_paths(text, allegro)
    assert res.missing == ()
    meshes_dir = allegro.parent.parent / "meshes"
    refs = set(res.resolved)
    assert len(refs) == 11 and all(r.startswith("package://example-robot-data/") for r in refs)
    for ref, path in res.resolved.items():
        assert Path(path) == meshes_dir / ref.rsplit("/", 1)[1]
    model = pin.buildModelFromXML(text)
    with pytest.raises(ValueError, match="could not be found"):
        pin.buildGeomFromUrdfString(model, text, pin.GeometryType.VISUAL)  # no ROS: Pinocchio alone fails
    geom = pin.buildGeomFromUrdfString(model, res.urdf, pin.GeometryType.VISUAL)
    assert geom.ngeoms == text.count("<visual>")
    geom = pin.buildGeomFromUrdfString(model, text, pin.GeometryType.VISUAL, package_dirs=list(res.package_dirs))
    assert geom.ngeoms == text.count("<visual>")
