"""time_motion: analytic straight lines, a near-singular path, replay, rapids, errors."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from robopp.errors import ClampWarning, TimingError
from robopp.timing import (JERK_PER_ACCELERATION, MotionTiming, TimingStatus, replay_motion,
                           time_motion)
from robopp.toolpath import MotionKind

from .conftest import line_joints

Q_START = np.radians([0.0, 20.0, -10.0, 0.0, -60.0, 0.0])
FEED, RAPID = int(MotionKind.FEED), int(MotionKind.RAPID)


def feed_kind(n):
    kind = np.full(n, FEED, dtype=np.int8)
    kind[0] = RAPID
    return kind


def test_straight_line_time_is_length_over_feed_plus_ramps(mh80):
    # 0.5 m at 0.1 m/s with a 0.5 m/s^2 TCP acceleration limit: the ramps take 10 mm
    # (4 moves of 2.5 mm) each, so T = L/v + v/a = 5.2 s exactly on this grid.
    length, v, a, n = 0.5, 0.1, 0.5, 201
    q = line_joints(mh80, Q_START, [1.0, 0.0, 0.0], length, n)
    timing = time_motion(mh80, q, feed_kind(n), np.full(n, v), tcp_acc_max=a)
    assert timing.cycle_time == pytest.approx(length / v + v / a, rel=1e-4)
    assert np.all(timing.segment_speed[1:] <= v)
    assert np.all(timing.segment_speed[1:] > 0)
    # cruise in the middle at the feed
    assert timing.segment_speed[100] == pytest.approx(v, rel=1e-5)


def test_straight_line_without_tcp_acceleration_limit_is_joint_limited(mh80):
    length, v, n = 0.5, 0.1, 201
    q = line_joints(mh80, Q_START, [1.0, 0.0, 0.0], length, n)
    timing = time_motion(mh80, q, feed_kind(n), np.full(n, v))
    # faster ramps than 0.5 m/s^2, never faster than the feed
    assert length / v < timing.cycle_time < length / v + v / 0.5
    run = timing.runs[0]
    assert np.all(run.dq <= mh80.dq_max * (1 + 1e-6))
    assert np.all(np.diff(run.t) > 0)


def test_near_wrist_singularity_slows_down_within_joint_limits(mh80):
    # a line at fixed orientation that passes q5 = 0.3 deg: the wrist (J4, J6) swings
    # through ~150 deg, fastest near the middle, so the TCP must slow far below the feed.
    q_mid = np.radians([0.0, 20.0, -10.0, 0.0, 0.3, 0.0])
    n, half = 601, 0.15
    direction = np.array([0.0, 1.0, 0.0])
    q_start = line_joints(mh80, q_mid, -direction, half, 2)[-1]
    q = line_joints(mh80, q_start, direction, 2 * half, n)
    step = 2 * half / (n - 1)
    v = 0.2
    # at the feed the wrist would need several times its speed limit
    assert np.abs(np.diff(q[:, 3])).max() / step * v > 3 * mh80.dq_max[3]
    assert np.degrees(np.abs(q[:, 4])).min() < 0.31
    timing = time_motion(mh80, q, feed_kind(n), np.full(n, v))
    run = timing.runs[0]
    assert np.all(run.dq <= mh80.dq_max * (1 + 1e-6))
    middle = run.tcp_speed[n // 2 - 10: n // 2 + 10]
    assert middle.min() < 0.25 * v
    assert run.tcp_speed.max() == pytest.approx(v, rel=1e-6)   # at the feed away from it
    replay = replay_motion(mh80, q, feed_kind(n), np.full(n, v), timing)
    assert replay.joint_speed_ratio <= 1.0 + 1e-9


def test_replay_of_emitted_speeds_keeps_limits_and_time(mh80):
    # feed run, rapid link, second feed run with a different feed
    q1 = line_joints(mh80, Q_START, [1.0, 0.2, 0.0], 0.2, 81)
    q2 = line_joints(mh80, q1[-1] + np.radians([10, 5, -5, 0, 5, 0]), [0.0, 1.0, 0.1], 0.15, 61)
    q = np.vstack((q1, q2))
    kind = np.concatenate((feed_kind(81), feed_kind(61)))
    feed = np.concatenate((np.full(81, 0.3), np.full(61, 0.05)))
    timing = time_motion(mh80, q, kind, feed)
    assert len(timing.runs) == 2
    replay = replay_motion(mh80, q, kind, feed, timing)
    assert replay.joint_speed_ratio <= 1.0 + 1e-9
    assert replay.tcp_speed_ratio <= 1.005
    assert replay.cycle_time == pytest.approx(timing.cycle_time, rel=0.02)
    # the rapid: a joint-speed fraction in (0, 1] whose replay takes the ruckig time
    assert 0 < timing.segment_speed[81] <= 1.0
    assert replay.segment_time[81] == pytest.approx(timing.segment_time[81], rel=1e-6)


def test_rapid_matches_analytic_jerk_limited_rest_to_rest(mh80):
    # one joint, long move: jerk ramps, full acceleration, cruise at dq_max:
    # T = D/v + v/a + a/j
    D = 3.0
    q = np.zeros((2, 6))
    q[1, 0] = D
    timing = time_motion(mh80, q, np.array([RAPID, RAPID]), np.full(2, np.nan))
    v, a = mh80.dq_max[0], mh80.ddq_max[0]
    j = JERK_PER_ACCELERATION * a
    assert timing.cycle_time == pytest.approx(D / v + v / a + a / j, rel=1e-6)
    assert timing.segment_speed[1] == pytest.approx(
        # trapezoid at f * v lasting the same time: D/(f v) + f v/a = T
        (a * timing.cycle_time - np.sqrt((a * timing.cycle_time) ** 2 - 4 * a * D)) / (2 * v))


def test_ruckig_gets_no_intermediate_waypoints(mh80, monkeypatch):
    import ruckig

    real = ruckig.Ruckig
    calls = []

    class SpyRuckig:
        def __init__(self, dofs, *args, **kwargs):
            calls.append(("init", args, kwargs))
            self._otg = real(dofs, *args, **kwargs)

        def calculate(self, inp, trajectory, *args):
            calls.append(("calculate", list(inp.intermediate_positions)))
            return self._otg.calculate(inp, trajectory, *args)

    monkeypatch.setattr(ruckig, "Ruckig", SpyRuckig)
    q = np.array([Q_START, Q_START + 0.3, Q_START - 0.2])
    time_motion(mh80, q, np.full(3, RAPID), np.full(3, np.nan))
    assert [c[0] for c in calls] == ["init", "calculate"] * 2
    for c in calls:
        if c[0] == "init":
            assert c[1] == () and c[2] == {}         # no delta_time, no waypoint capacity
        else:
            assert c[1] == []


def test_zero_length_moves_are_dropped(mh80):
    q = line_joints(mh80, Q_START, [1.0, 0.0, 0.0], 0.1, 41)
    q = np.insert(q, [10, 10, 30], q[[10, 10, 30]], axis=0)   # repeated points
    n = len(q)
    timing = time_motion(mh80, q, feed_kind(n), np.full(n, 0.1))
    repeated = np.flatnonzero(np.all(np.diff(q, axis=0) == 0, axis=1)) + 1
    assert repeated.size == 3
    assert np.all(timing.segment_time[repeated] == 0)
    assert np.isnan(timing.segment_speed[0]) and np.all(timing.segment_speed[1:] > 0)   # first rapid: default
    sampled = timing.runs[0].points
    assert not np.isin(repeated, sampled).any()
    assert np.isin(np.setdiff1d(np.arange(n), repeated), sampled).all()


@pytest.mark.parametrize("repeat", [False, True], ids=["every move moves", "with zero-length moves"])
def test_a_run_gives_its_joints_and_joint_speeds_at_every_sample(mh80, repeat):
    # 11 points 9 mm apart: each move is split into 5 stages of 1.8 mm (at most MAX_STAGE, 2 mm)
    q = line_joints(mh80, Q_START, [1.0, 0.0, 0.0], 0.09, 11)
    if repeat:
        q = np.insert(q, [4, 7], q[[4, 7]], axis=0)
    run = time_motion(mh80, q, feed_kind(len(q)), np.full(len(q), 0.1)).runs[0]
    assert np.shares_memory(run.waypoints, q) != repeat     # held as a view unless points are left out
    moves = np.any(np.diff(q, axis=0) != 0, axis=1)
    assert np.array_equal(run.waypoints, q[np.concatenate(([True], moves))])
    assert np.array_equal(run.pieces, np.full(10, 5)) and len(run.q) == len(run.t) == 51
    # the samples lie evenly on each move's straight joint segment, its ends the waypoints
    np.testing.assert_array_equal(run.q[::5], run.waypoints)
    inside = run.q.reshape(-1)[:-6].reshape(10, 5, 6)
    fraction = np.arange(5)[None, :, None] / 5
    np.testing.assert_allclose(inside, run.waypoints[:-1, None] + fraction * np.diff(run.waypoints, axis=0)[:, None],
                               rtol=0, atol=1e-12)
    # each stage's mean joint speed is at most the larger of its ends' (the two moves meeting there)
    mean_speed = np.abs(np.diff(run.q, axis=0)) / np.diff(run.t)[:, None]
    assert np.all(mean_speed <= np.maximum(run.dq[:-1], run.dq[1:]) * (1 + 1e-9))
    assert run.dq.max() > 0 and np.all(run.dq[[0, -1]] == 0)


def test_bad_feed_raises_timing_error_with_line(mh80):
    q = line_joints(mh80, Q_START, [1.0, 0.0, 0.0], 0.1, 11)
    feed = np.full(11, 0.1)
    feed[4] = 0.0
    with pytest.raises(TimingError) as info:
        time_motion(mh80, q, feed_kind(11), feed, source_line=np.arange(11) + 100,
                    operation=["ROUGH"] * 5 + ["FINISH"] * 6)
    err = info.value
    assert err.status == TimingStatus.BAD_INPUT.value
    assert "point 4" in err.segment and "line 104" in err.segment and "operation ROUGH" in err.segment
    assert "feed must be > 0" in err.detail


def test_feed_above_robot_limit_warns_and_is_capped(mh80):
    q = line_joints(mh80, Q_START, [1.0, 0.0, 0.0], 0.5, 11)
    feed = np.full(11, 2 * mh80.tcp_speed_max)
    with pytest.warns(ClampWarning, match="TCP speed limit"):
        timing = time_motion(mh80, q, feed_kind(11), feed)
    assert timing.segment_speed[1:].max() <= mh80.tcp_speed_max


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(0.01, 0.5))
def test_random_joint_walks_give_positive_bounded_speeds(mh80, seed, v):
    rng = np.random.default_rng(seed)
    n = 30
    q = Q_START + np.cumsum(rng.normal(0.0, 0.01, (n, 6)), axis=0)
    kind = rng.choice([RAPID, FEED], size=n, p=[0.2, 0.8]).astype(np.int8)
    feed = np.full(n, v)
    timing = time_motion(mh80, q, kind, feed)
    assert isinstance(timing, MotionTiming)
    is_feed = kind == FEED
    assert np.all(timing.segment_speed[is_feed] > 0)
    assert np.all(timing.segment_speed[is_feed] <= v)
    rapid = np.flatnonzero(~is_feed)
    rapid = rapid[rapid > 0]                      # a first rapid has NaN: the controller's default
    assert np.all((timing.segment_speed[rapid] > 0) & (timing.segment_speed[rapid] <= 1))
    assert is_feed[0] or np.isnan(timing.segment_speed[0])
    assert np.all(timing.segment_time[1:] > 0)
    assert np.all(np.diff(timing.t) >= 0)
    replay = replay_motion(mh80, q, kind, feed, timing)
    assert replay.joint_speed_ratio <= 1 + 1e-9
    assert replay.cycle_time == pytest.approx(timing.cycle_time, rel=1e-9)


def test_a_move_that_only_turns_the_tool_keeps_its_duration(mh80):
    """J6 alone turns 2° per move with the TCP on its axis (chord ~ 0): the speed is not raised
    above ``max(chord, MIN_CHORD) / time`` (it used to be raised to 1 mm/s), so the replay of the
    speeds takes toppra's time and keeps the joint limits."""
    from dataclasses import replace

    from robopp.robot.kinematics import fk
    from robopp.timing import MIN_CHORD, feed_duration

    profile = replace(mh80, T_flange_tcp=np.eye(4))
    q = line_joints(profile, Q_START, [1.0, 0.0, 0.0], 0.02, 21)
    spin = q[10] + np.outer(np.arange(1, 4), np.radians([0, 0, 0, 0, 0, 2.0]))
    q = np.vstack((q[:11], spin, q[11:] + spin[-1] - q[10]))
    n = len(q)
    timing = time_motion(profile, q, feed_kind(n), np.full(n, 0.02))
    p = fk(profile.kinematics, q)[:, :3, 3]
    chord = np.r_[0.0, np.linalg.norm(np.diff(p, axis=0), axis=1)]
    turns = np.arange(11, 14)
    assert np.all(chord[turns] < 1e-12)
    assert np.all(timing.segment_time[turns] >= np.radians(2.0) / profile.dq_max[5])
    np.testing.assert_allclose(timing.segment_speed[turns], MIN_CHORD / timing.segment_time[turns], rtol=1e-12)
    np.testing.assert_allclose(feed_duration(chord[1:], timing.segment_speed[1:]), timing.segment_time[1:], rtol=1e-9)
    replay = replay_motion(profile, q, feed_kind(n), np.full(n, 0.02), timing)
    assert replay.joint_speed_ratio <= 1 + 1e-9
    assert replay.cycle_time == pytest.approx(timing.cycle_time, rel=1e-9)
    np.testing.assert_allclose(replay.segment_time[turns], timing.segment_time[turns], rtol=1e-9)
