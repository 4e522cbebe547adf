"""``show``'s clouds of a chain with tendon bands, with collisions on every engine (issue 23).

A planar 2R finger in MJCF, the URDF of ``test_collisions.PLANAR`` with a fixed tendon over both joints kept as a band.
The expected sets are computed here: the band from the joint angles, the collisions by the closed-form sphere-box gap.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from test_collisions import BOX_HI, BOX_LO, L1, L2, R

from hand_design import HandModel
from hand_design.sampling import Sampling
from hand_design.sources.load import HandSource
from hand_design.spec import HandSpec
from hand_design.viz.scene import model_scene

LOW, HIGH = 0.6, 1.0  # the band: LOW <= j2 - j1 <= HIGH [rad] (narrow: kept), no grid point within 0.02 rad of an end
CENTRE, HALF = ((BOX_LO + BOX_HI) / 2).tolist(), ((BOX_HI - BOX_LO) / 2).tolist()
PLANAR_MJCF = f"""<mujoco model="planar_band">
  <compiler angle="radian"/>
  <worldbody>
    <body name="palm">
      <geom type="box" pos="{CENTRE[0]!r} {CENTRE[1]!r} {CENTRE[2]!r}" size="{HALF[0]!r} {HALF[1]!r} {HALF[2]!r}"/>
      <body name="l1">
        <joint name="j1" axis="0 1 0" range="{-math.pi / 2!r} {math.pi / 2!r}"/>
        <geom type="sphere" pos="0 0 0.02" size="0.004"/>
        <body name="l2" pos="0 0 {L1!r}">
          <joint name="j2" axis="0 1 0" range="0 {math.radians(140)!r}"/>
          <geom type="sphere" pos="0 0 {L2!r}" size="{R!r}"/>
          <site name="tip" pos="0 0 {L2!r}"/>
        </body>
      </body>
    </body>
  </worldbody>
  <tendon>
    <fixed name="T_band" limited="true" range="{0.01 * LOW!r} {0.01 * HIGH!r}">
      <joint joint="j2" coef="0.01"/><joint joint="j1" coef="-0.01"/>
    </fixed>
  </tendon>
</mujoco>
"""


def _expected() -> tuple[set, set]:
    """Tip positions (rounded) inside the band: the collision-free ones and the colliding ones."""
    free, hit = set(), set()
    for a, b in itertools.product(np.radians(np.arange(-90, 91, 10)), np.radians(np.arange(0, 141, 10))):
        assert min(abs(b - a - LOW), abs(b - a - HIGH)) > 0.02
        if not LOW <= b - a <= HIGH:
            continue
        p = np.array([L1 * math.sin(a) + L2 * math.sin(a + b), 0.0, L1 * math.cos(a) + L2 * math.cos(a + b)])
        gap = float(np.linalg.norm(p - np.clip(p, BOX_LO, BOX_HI)))
        (free if gap > R else hit).add(tuple(np.round(p, 9)))
    return free, hit


@pytest.mark.parametrize("engine", ["compiled", "numpy", "reference"])
def test_a_banded_chain_draws_only_its_free_configurations_inside_the_band(tmp_path, engine):
    path = tmp_path / "planar_band.xml"
    path.write_text(PLANAR_MJCF)
    hand = HandModel.load(HandSource(path, keep_tendon_bands=True))
    assert [b.source for b in hand.bands] == ["tendon 'T_band'"]
    free, hit = _expected()
    assert free and hit
    sampling = Sampling(step=math.radians(10), voxel_size=0.004, collisions="self", engine=engine)
    scene, _ = model_scene(hand, HandSpec.from_tips(["tip"]), sampling, points=10**6)  # every point drawn
    cloud = scene.clouds["tip"]
    assert {tuple(np.round(p, 9)) for p in cloud.points} == free
    assert {tuple(np.round(p, 9)) for p in cloud.colliding} == hit
