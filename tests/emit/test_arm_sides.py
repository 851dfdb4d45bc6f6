"""The arm's sides (front/back, elbow up/down) of many joint positions at once, each distinct arm
and shoulder angle computed once (issue 17: the eight IK branches of a read-back Cartesian
position share them), are those of each position alone."""

from __future__ import annotations

import numpy as np
import pytest

from robopp.emit.config import arm_sides
from robopp.robot.kinematics import fk, ik
from robopp.robot.profile import load_profile


@pytest.mark.parametrize("robot", ["mh80", "lrmate200ic", "kr120r2500pro"])
def test_the_sides_of_ik_branches_at_once_are_those_of_each_branch_alone(robot):
    profile = load_profile(robot)
    q = np.random.default_rng(7).uniform(profile.q_min, profile.q_max, (12, 6))
    branches, _ = ik(profile.kinematics, fk(profile.kinematics, q))
    rows = np.concatenate([branches.reshape(-1, 6), q[:3], -0.0 * q[:2]])     # shared arms, NaN, repeats, -0.0
    together = arm_sides(profile.kinematics, rows)
    alone = [arm_sides(profile.kinematics, row[None, :]) for row in rows]
    assert together.front.tolist() == [s.front[0] for s in alone]
    assert together.upper.tolist() == [s.upper[0] for s in alone]
    assert together.front.any() and not together.front.all() and together.upper.any() and not together.upper.all()
