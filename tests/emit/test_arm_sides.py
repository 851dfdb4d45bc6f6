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


@pytest.mark.parametrize("robot, match, flags", [("mh80", "joints_matching_rconf", "rconf_from_joints"),
                                                 ("lrmate200ic", "joints_matching_fanuc_config",
                                                  "fanuc_config_from_joints")])
def test_the_branch_matched_is_the_first_whose_flags_are_the_ones_read(robot, match, flags):
    """The match finds the sides of the candidate branches only (and the elbow's only where the
    front is the one wanted): the same branch as the flags of every branch compared with the ones read."""
    from robopp.emit import config

    profile = load_profile(robot)
    rng = np.random.default_rng(8)
    q = rng.uniform(profile.q_min, profile.q_max, (300, 6))
    branches, ok = ik(profile.kinematics, fk(profile.kinematics, q))
    read = getattr(config, flags)(profile, q)
    read[::3, :3] = rng.integers(0, 3, (100, 3))             # other flags, some no branch has (2)
    q_found, found = getattr(config, match)(profile, branches, ok, read)
    # the definition: the first existing branch (as the match turns it) with the three flags read
    n, k, _ = branches.shape
    turned = np.array([getattr(config, match)(profile, branches[:, b:b + 1], ok[:, b:b + 1], read)[0]
                       for b in range(k)]).swapaxes(0, 1)     # each branch alone, as the match returns it
    have = np.array([getattr(config, flags)(profile, turned[:, b]) for b in range(k)]).swapaxes(0, 1)
    exists = np.array([getattr(config, match)(profile, branches[:, b:b + 1], ok[:, b:b + 1], read)[1]
                       for b in range(k)]).T
    first = np.argmax(exists, axis=1)
    assert np.array_equal(found, exists.any(axis=1)) and 0.2 < found.mean() < 1.0
    assert q_found[found].tobytes() == turned[np.arange(n), first][found].tobytes()
    assert (have[np.arange(n), first][found][:, :3] == read[found][:, :3]).all()
