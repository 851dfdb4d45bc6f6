"""The pose planner's grid evaluation: the joint-by-joint (pruned) evaluation of an OPW arm gives the
bits of the full one on every feasible cell."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from robopp.limits import Limits
from robopp.redundancy.problem import _evaluate, _make_problem, feed_directions
from robopp.robot.profile import load_profile


@pytest.fixture(scope="module")
def part(samples_dir):
    """The sample part (samples/part.cls), its reader's notes silenced."""
    from robopp.pipeline import read_toolpath

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return read_toolpath((samples_dir / "part.cls").read_text(), source="part.cls")


def _bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=float).view(np.int64)


@pytest.mark.parametrize("robot, branches", [("mh80", None), ("mh80", range(8)), ("lrmate200ic", [1, 2, 5]),
                                             ("kr120r2500pro", range(8)), ("r2000ic165f", [0, 3])])
def test_pruned_evaluation_is_the_full_one_on_feasible_cells(part, robot, branches):
    """_evaluate with every_pose False (the wrist solved only for arms whose J1-J3 are in range, J4
    and J6 only where J5 is) gives the full evaluation's feasibility, cost and H to the bit, its
    poses on the feasible cells and NaN on the others; the robots cover windowed and wrapping
    joints, all eight branches and odd subsets of them (a wrist without its pair)."""
    profile = load_profile(robot)
    prob = _make_problem(profile, part, feed_directions(part), Limits(), branches)
    idx = np.arange(0, len(part.p), 7)
    gam = np.linspace(0.0, 2 * np.pi, 72, endpoint=False)[None, :] + 0.01 * np.arange(len(idx))[:, None]
    q, ok, H, cost = _evaluate(prob, idx, gam, need_H=True)
    q_p, ok_p, H_p, cost_p = _evaluate(prob, idx, gam, need_H=True, every_pose=False)
    assert ok.any() and not ok.all()
    np.testing.assert_array_equal(ok_p, ok)
    np.testing.assert_array_equal(_bits(cost_p), _bits(cost))
    np.testing.assert_array_equal(_bits(H_p), _bits(H))
    np.testing.assert_array_equal(_bits(q_p[ok]), _bits(q[ok]))
    assert np.isnan(q_p[~ok]).all()
