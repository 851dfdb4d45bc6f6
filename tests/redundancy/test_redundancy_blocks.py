"""The pose stage's whole-path arrays taken a block of points at a time (issue 17,
:func:`robopp.robot.cell.point_blocks`): the problem, the feed directions, the chosen poses and their
TCP frames, the fixed-γ comparison, the margins and the report's summary are, bit for bit, those of the
whole path in one block."""

from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np
import pytest

import robopp.robot.cell as cell_module
from robopp.limits import DEFAULT_LIMITS, step_bound
from robopp.redundancy import fixed_gamma_stiffness, margin_incursions, select_poses, selection_summary
from robopp.redundancy.problem import _base_frames, _evaluate, _make_problem, feed_directions
from robopp.redundancy.turns import _step_violations, _unwrap
from robopp.robot.chain import ChainKinematics
from robopp.robot.profile import load_profile
from robopp.toolpath import Toolpath

from toolpaths import random_joint_motion

pytestmark = pytest.mark.filterwarnings("ignore::robopp.errors.UnverifiedValueWarning")

#: Block sizes tried against one block of the whole path: one point, odd sizes, one short of the path
SMALL_BLOCKS = (1, 97, 2016)
WHOLE = 1 << 30


@pytest.fixture(scope="module")
def part(samples_dir):
    """The sample part (samples/part.cls, 2017 points: longer than the blocks tried), its reader's notes silenced."""
    from robopp.pipeline import read_toolpath

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return read_toolpath((samples_dir / "part.cls").read_text(), source="part.cls")


def _bits(value):
    """Every array of a result (nested in dicts, lists, dataclasses) as bytes, with its shape and dtype."""
    if isinstance(value, np.ndarray):
        return value.dtype.str, value.shape, np.ascontiguousarray(value).tobytes()
    if isinstance(value, dict):
        return {k: _bits(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_bits(v) for v in value]
    return value


def _in_blocks(monkeypatch, compute):
    """``compute()`` with each of :data:`SMALL_BLOCKS` as the block size, and with the whole path in one."""
    results = {}
    for block in SMALL_BLOCKS + (WHOLE,):
        monkeypatch.setattr(cell_module, "POSITION_BLOCK", block)
        results[block] = _bits(compute())
    for block in SMALL_BLOCKS:
        assert results[block] == results[WHOLE], f"blocks of {block}"


def _selection_arrays(sel):
    return [sel.q, sel.gamma, sel.branch, sel.H, np.asarray(sel.T_user_tcp), sel.feed_dir, sel.rapid_deviation, sel.map_index,
            sel.map_H, sel.warnings]


@pytest.mark.parametrize("robot", ["mh80", "kr120r2500pro"])
def test_problem_in_blocks_is_that_of_the_whole_path(monkeypatch, part, robot):
    profile = load_profile(robot)

    def problem():
        prob = _make_problem(profile, part, feed_directions(part), DEFAULT_LIMITS)
        return [_base_frames(prob, np.arange(part.n_points)), prob.p, prob.r, prob.pair_bound, prob.cum_bound,
                step_bound(part.p, part.axis)]

    _in_blocks(monkeypatch, problem)


def test_grid_evaluation_in_blocks_is_that_of_the_whole_path(monkeypatch, part):
    """IK, feasibility, cost and H on a γ grid, the base frames made a block of whole chunks at a time."""
    profile = load_profile("mh80")
    prob = _make_problem(profile, part, feed_directions(part), DEFAULT_LIMITS)
    idx = np.arange(part.n_points)
    gam = np.linspace(0.0, 2 * np.pi, 72, endpoint=False)[None, :] + 0.01 * (idx % 5)[:, None]
    _in_blocks(monkeypatch, lambda: _evaluate(prob, idx, gam, need_H=True))


@pytest.mark.parametrize("objective", ["stiffness", "fixed"])
def test_poses_in_blocks_are_those_of_the_whole_path(monkeypatch, part, objective):
    """The chosen poses, their H and TCP frames, the rapids' deviations, the warnings and the report's
    summary of them; with ``"fixed"`` the turns of a whole operation are resolved in blocks too."""
    profile = load_profile("mh80")

    def poses():
        sel = select_poses(profile, part, objective=objective, gamma=0.3)
        return _selection_arrays(sel) + [selection_summary(sel, part)]

    _in_blocks(monkeypatch, poses)


def test_fixed_gamma_comparison_in_blocks_is_that_of_the_whole_path(monkeypatch, part):
    profile = load_profile("mh80")
    _in_blocks(monkeypatch, lambda: fixed_gamma_stiffness(profile, part, gamma=0.3))
    np.testing.assert_array_equal(fixed_gamma_stiffness(profile, part, gamma=0.3),
                                  select_poses(profile, part, objective="fixed", gamma=0.3).H)


@pytest.mark.parametrize("chain", [False, True])
def test_margin_incursions_in_blocks_are_those_of_the_whole_path(monkeypatch, chain):
    """Poses near the joint limits, the wrist and the elbow singular (OPW arm and URDF chain)."""
    profile = load_profile("mh80")
    if chain:
        profile = replace(profile, kinematics=ChainKinematics(profile.chain))
    q = random_joint_motion(profile, 300, 3, 0.0)[0]
    q[::7] = np.where(np.arange(6) % 2, profile.q_max, profile.q_min) * 0.999      # at the joint limits
    q[3::11, 4] = 0.01                                                              # wrist nearly singular
    found = {}

    def incursions():
        found.update(margin_incursions(profile.kinematics, profile.q_min, profile.q_max, q, DEFAULT_LIMITS))
        return found

    _in_blocks(monkeypatch, incursions)
    assert all(len(info["points"]) for info in found.values()), "every margin has points inside"


@pytest.mark.parametrize("seed", range(20))
def test_closest_over_blocks_is_where_argmin_of_the_whole_array_finds_it(seed):
    """Equal values and NaN split across blocks: the first of the smallest, the first NaN."""
    from robopp.redundancy.messages import _Inside

    rng = np.random.default_rng(seed)
    value = rng.choice([0.1, 0.2, 0.3, 0.5], size=int(rng.integers(1, 60)))
    if seed % 2:
        value[rng.integers(0, len(value), 2)] = np.nan
    cuts = np.unique(np.concatenate([[0], rng.integers(0, len(value), 4), [len(value)]]))
    inside = _Inside(0.25)
    for start, stop in zip(cuts[:-1], cuts[1:]):
        inside.add(int(start), value[start:stop])
    found = inside.found()
    assert found["at"] == int(np.argmin(value))
    assert np.array_equal(found["closest"], value[np.argmin(value)], equal_nan=True)
    assert np.array_equal(found["points"], np.flatnonzero(value < 0.25))


def test_feed_directions_of_repeated_points_in_blocks_are_their_neighbours(monkeypatch, part):
    """Points repeated (no direction of their own) across block ends take the unit direction of the
    nearest point that has one (the earlier one on a tie), bit for bit."""
    keep = np.repeat(np.arange(part.n_points), np.where(np.arange(part.n_points) % 13 == 5, 3, 1))
    p, axis = part.p[keep], part.axis[keep]
    tp = Toolpath(p, axis, part.kind[keep], part.feed[keep], part.source_line[keep], part.operation[keep])
    found = {}

    def directions():
        found["r"] = feed_directions(tp)
        return found["r"]

    _in_blocks(monkeypatch, directions)
    r = found["r"]
    repeated = np.flatnonzero(np.all(np.diff(p, axis=0) == 0, axis=1)) + 1
    middle = repeated[np.isin(repeated + 1, repeated)]      # the middle one of three copies: no direction of its own
    assert len(middle) > 100 and np.array_equal(r[middle], r[middle - 1])  # its neighbours tie: the earlier one


def test_unwrap_and_step_checks_in_blocks_are_those_of_numpy_on_the_whole_path(monkeypatch):
    """The turns' unwrap (its running sum carried across blocks) and the joint-step check, with steps
    of exactly ±π (numpy's boundary case) among random ones."""
    rng = np.random.default_rng(7)
    x = np.mod(np.cumsum(rng.normal(scale=2.0, size=3000)) + np.pi, 2 * np.pi) - np.pi
    x[100:106] = [0.0, np.pi, 0.0, -np.pi, 0.0, 2 * np.pi]
    q = np.stack([x, 0.5 * x, -x, x, 2 * x, x], axis=1)
    bound = np.full(len(q) - 1, 1.0)
    for block in SMALL_BLOCKS + (WHOLE,):
        monkeypatch.setattr(cell_module, "POSITION_BLOCK", block)
        assert _bits(_unwrap(x)) == _bits(np.unwrap(x)), f"blocks of {block}"
        whole = np.flatnonzero(np.any(np.abs(np.diff(q, axis=0)) > bound[:, None] + 1e-9, axis=1)) + 1
        assert _bits(_step_violations(q, bound)) == _bits(whole), f"blocks of {block}"
    assert _unwrap(x[:1]).tolist() == x[:1].tolist() and _unwrap(x[:0]).shape == (0,)
