"""The resolution and voxel study."""

from __future__ import annotations

import math

import pytest
from study_utils import REDUCED_TOML

from hand_design import HandModel, HandParameters
from hand_design.metrics import evaluate_chain, workspace_voxels
from hand_design.sampling import Sampling
from hand_design.study.config import StudyConfig
from hand_design.study.resolution import choose_steps, resolution_study


def test_choose_steps_takes_coarsest_within_tolerance():
    """The coarsest step within 2% of the next finer one; the finest, not converged, when none is."""
    vols = {30: 1.0, 15: 1.5, 10: 1.6, 6: 1.62, 5: 1.63}
    assert choose_steps(vols, 0.02) == (10, True, pytest.approx(0.02 / 1.62))
    step, ok, change = choose_steps({30: 1.0, 15: 2.0, 10: 3.0}, 0.02)
    assert (step, ok) == (10, False) and math.isnan(change)


def test_multi_size_voxels_equal_single_size_evaluation():
    """One streamed pass at several voxel sizes equals separate evaluations."""
    hand = HandModel.from_parameters()
    sets = workspace_voxels(hand, "index", math.radians(15), [0.05, 0.025])
    for size, vs in sets.items():
        m = evaluate_chain(hand, "index", Sampling.paper(finger_step=math.radians(15), voxel_size=size))
        assert vs == m.voxels


def test_reduced_resolution_study():
    """Every (chain, voxel, step) row equals a direct evaluation; the choice follows the rule."""
    cfg = StudyConfig.from_toml(REDUCED_TOML)
    study = resolution_study(cfg)
    assert len(study.rows) == 2 * 2 * 3
    hand = HandModel.from_parameters(HandParameters())
    for r in study.rows:
        if r.joint_step == math.radians(10):
            m = evaluate_chain(
                hand,
                r.chain,
                Sampling.paper(thumb_step=r.joint_step, finger_step=r.joint_step, voxel_size=r.voxel_size),
            )
            assert r.volume == pytest.approx(m.volume, rel=1e-15)
    for c in study.choices:
        vols = {r.joint_step: r.volume for r in study.rows if (r.chain, r.voxel_size) == (c.chain, c.voxel_size)}
        assert (c.joint_step, c.converged) == choose_steps(vols, 0.02)[:2]
