"""Reading model files (bounded, regular files only), and hand models in Python wheels (example-robot-data, ...)."""

from __future__ import annotations

import os
import site
import sys
from pathlib import Path

from .._io import read_bounded
from ..exceptions import ModelError

#: Largest model file read (a URDF, MJCF, Xacro file or include), and largest mesh or texture file drawn.
MAX_MODEL_BYTES, MAX_ASSET_BYTES = 64 * 2**20, 512 * 2**20


def read_model(path: str | os.PathLike[str]) -> bytes:
    """The bytes of model file ``path``: ModelError unless it is a regular file of at most :data:`MAX_MODEL_BYTES`."""
    try:
        return read_bounded(path, MAX_MODEL_BYTES)
    except OSError as exc:
        raise ModelError.unreadable(path, exc.strerror or str(exc)) from None
    except ValueError:
        raise ModelError.unreadable(path, f"larger than {MAX_MODEL_BYTES >> 20} MiB; a model file is smaller") from None


def usable_asset(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` is a regular file (no FIFO or device) of at most :data:`MAX_ASSET_BYTES`: a mesh to draw."""
    try:
        return Path(path).is_file() and os.stat(path).st_size <= MAX_ASSET_BYTES
    except OSError:
        return False


#: The folder of example-robot-data below a site-packages folder.
EXAMPLE_ROBOT_DATA_SHARE = Path("cmeel.prefix", "share", "example-robot-data")
#: Allegro's right hand below that folder.
ALLEGRO_RIGHT = Path("robots", "allegro_hand_description", "urdf", "allegro_right_hand.urdf")


def example_robot_data_dir() -> Path | None:
    """The installed ``share/example-robot-data`` folder (holding ``robots/``), or None when not installed."""
    try:
        from example_robot_data import getModelPath

        found = Path(getModelPath(str(ALLEGRO_RIGHT)))
        for folder in (found, *found.parents):
            if (folder / "robots").is_dir() and folder.name == "example-robot-data":
                return folder
    except Exception:  # not installed, or a release without the module or the function
        pass
    folders = [*sys.path, *site.getsitepackages(), site.getusersitepackages()]
    for entry in dict.fromkeys(folders):
        candidate = Path(entry) / EXAMPLE_ROBOT_DATA_SHARE
        if (candidate / "robots").is_dir():
            return candidate
    return None


def _package_dir(module: str) -> Path | None:
    """The folder of an installed package, found without importing it (myosuite's import needs gym and torch)."""
    import importlib.util

    try:
        spec = importlib.util.find_spec(module)
    except (ImportError, ValueError):
        return None
    if spec is None or not spec.submodule_search_locations:
        return None
    return Path(next(iter(spec.submodule_search_locations)))


#: ``prefix: (folder finder, pip requirement)`` of the wheels whose model files a path ``prefix:relative`` names.
PACKAGES = {
    "example-robot-data": (example_robot_data_dir, "example-robot-data"),
    "myosuite": (lambda: _package_dir("myosuite"), "myosuite==3.0.0 --no-deps"),
    "gymnasium-robotics": (lambda: _package_dir("gymnasium_robotics"), "gymnasium-robotics==1.4.2 --no-deps"),
    "fourier-robot-descriptions": (
        lambda: _package_dir("fourier_robot_descriptions"),
        "fourier-robot-descriptions==0.2.7 --no-deps",
    ),
}


def installed_path(text: str) -> Path | None:
    """The file that ``PACKAGE:relative/path`` names in an installed wheel (:data:`PACKAGES`); None for no prefix.

    A ModelError, giving the ``pip install`` line, when the package is not installed.
    """
    prefix, sep, rest = text.partition(":")
    if not sep or prefix not in PACKAGES:
        return None
    find, requirement = PACKAGES[prefix]
    folder = find()
    if folder is None:
        raise ModelError(f"{text!r} names a file of {prefix}, which is not installed: pip install {requirement}")
    return folder / rest
