"""Hand models shipped in Python wheels: where ``example-robot-data`` put its robots."""

from __future__ import annotations

import site
import sys
from pathlib import Path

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
