"""The check's kinematics as whole-array operations in bounded chunks (issue 17): every joint move
of a program swept in chunked forward-kinematics calls gives, bit for bit, the numbers of sweeping
each move alone; the rapid repair sweeps only the toolpath's rapids; the deviation limits from
chunked Jacobians are those of one Jacobian over all points."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import robopp.checking.match as match_module
import robopp.checking.sweeps as sweeps_module
import robopp.robot.cell as cell
from robopp.checking import joint_sweeps
from robopp.checking.match import ORDERED_MATCH_TOL
from robopp.limits import DEFAULT_LIMITS, RAPID_SAMPLES
from robopp.rapids import _outside
from robopp.robot.chain import ChainKinematics
from robopp.robot.profile import load_profile
from robopp.toolpath import MotionKind, Toolpath

from toolpaths import random_joint_motion

FIELDS = ("sweep", "dip", "length", "excess", "step", "step_joint")


def _profile(name: str, chain: bool):
    profile = load_profile(name)
    return replace(profile, kinematics=ChainKinematics(profile.chain)) if chain else profile


def _bits(sweeps, rows=slice(None)) -> list[bytes]:
    return [np.ascontiguousarray(getattr(sweeps, name)[rows]).tobytes() for name in FIELDS]


@pytest.mark.parametrize("name, chain", [("mh80", False), ("lrmate200ic", False), ("kr120r2500pro", False),
                                         ("mh80", True)])
def test_chunked_sweeps_are_the_sweeps_of_each_move_alone_bit_for_bit(monkeypatch, name, chain):
    profile = _profile(name, chain)
    q, kind = random_joint_motion(profile, 61, 3, 0.4)
    moves = np.flatnonzero(kind[1:] != MotionKind.FEED) + 1
    assert len(moves) > 10
    whole = joint_sweeps(profile, q, kind)
    monkeypatch.setattr(sweeps_module, "MAX_SWEEP_POSES", 3 * (RAPID_SAMPLES + 1) + 1)   # 3 moves a call
    assert _bits(joint_sweeps(profile, q, kind)) == _bits(whole)
    for i in moves:
        alone = joint_sweeps(profile, q[i - 1:i + 1], np.array([MotionKind.FEED, kind[i]], np.int8))
        assert _bits(alone, 1) == _bits(whole, i), f"move {i}"
    feed = np.ones(len(q), bool)
    feed[moves] = False
    assert np.isnan(whole.sweep[feed]).all() and np.isnan(whole.excess[feed]).all()


def test_one_forward_kinematics_call_takes_at_most_the_chunk_of_samples(monkeypatch):
    profile = load_profile("mh80")
    q, kind = random_joint_motion(profile, 200, 4, 0.4)
    sizes = []
    real = cell.tcp_poses

    def counted(kinematics, samples, T_flange_tcp):
        sizes.append(len(samples))
        return real(kinematics, samples, T_flange_tcp)

    monkeypatch.setattr(cell, "tcp_poses", counted)
    monkeypatch.setattr(sweeps_module, "MAX_SWEEP_POSES", 10 * (RAPID_SAMPLES + 1))
    joint_sweeps(profile, q, kind)
    moves = int(np.sum(kind[1:] != MotionKind.FEED))
    assert sum(sizes) == moves * (RAPID_SAMPLES + 1)
    assert len(sizes) == -(-moves // 10) and max(sizes) == 10 * (RAPID_SAMPLES + 1)


def test_the_rapid_repair_sweeps_only_the_toolpaths_rapids():
    profile = load_profile("mh80")
    q, kind = random_joint_motion(profile, 80, 5, 0.4)
    every_move = _outside(profile, q, DEFAULT_LIMITS)
    rapids_only = _outside(profile, q, DEFAULT_LIMITS, kind)
    rapid = kind[1:] == MotionKind.RAPID
    assert every_move[rapid].any() and every_move[~rapid].any()    # random joints: many leave the corridor
    assert np.array_equal(rapids_only[rapid], every_move[rapid])
    assert not rapids_only[~rapid].any()


@pytest.mark.parametrize("name", ["mh80", "lrmate200ic"])
def test_quantisation_error_from_chunked_jacobians_is_that_of_one_jacobian_bit_for_bit(monkeypatch, name):
    profile = load_profile(name)
    q = np.random.default_rng(6).uniform(profile.q_min, profile.q_max, (103, 6))
    step = np.radians([1.1e-3, 0.9e-3, 1.3e-3, 2.1e-3, 1.7e-3, 3.3e-3])
    J = cell.jacobian_tcp(profile.kinematics, q, profile.T_flange_tcp)
    one = (np.linalg.norm(J[:, :3, :], axis=1) @ step, np.linalg.norm(J[:, 3:, :], axis=1) @ step)
    for chunk in (1, 5, 64, 4096):
        monkeypatch.setattr(match_module, "JACOBIAN_CHUNK", chunk)
        chunked = match_module.quantisation_error(profile, q, step)
        assert [a.tobytes() for a in chunked] == [a.tobytes() for a in one], f"chunks of {chunk}"


def _ordered_one_by_one(x: np.ndarray, p: np.ndarray, tol: float):
    """The rule of :func:`robopp.checking.match.ordered_segments`, one program point at a time: as
    many program points within ``tol`` of a CL point as there are CL points, each of its own in
    turn, the others between them, are the match; else the walk."""
    m, n = len(p), len(x)
    if m < 2 or n < m:
        return None
    xs, ps = x.tolist(), p.tolist()
    near = [min(math.dist(a, b) for b in ps) <= tol for a in xs]
    if sum(near) == m:
        c, start = 0, np.empty(n, int)
        for i in range(n):
            if near[i] and math.dist(xs[i], ps[c]) <= tol:
                start[i], c = max(c - 1, 0), c + 1
            elif near[i] or not 0 < c < m:
                break
            else:
                start[i] = c - 1
        else:
            return start, np.array(near)
    start, exact = np.empty(n, int), np.zeros(n, bool)
    c = 0
    for i in range(n):
        d = math.dist(xs[i], ps[c]) if c < m else math.inf
        if d <= tol and not (i + 1 < n and math.dist(xs[i + 1], ps[c]) < d):
            start[i], exact[i] = max(c - 1, 0), True
            c += 1
        elif 0 < c < m:
            start[i] = c - 1
        else:
            return None
    return (start, exact) if c == m else None


@settings(max_examples=300, deadline=None)
@given(m=st.integers(2, 120), vias=st.lists(st.tuples(st.integers(0, 130), st.integers(1, 4)), max_size=12),
       spacing=st.sampled_from([1e-3, 1e-4, 0.99e-4, 3e-5]), noise=st.sampled_from([0.0, 1e-6, 9.99e-5, 1e-4]),
       seed=st.integers(0, 2**16), extra=st.sampled_from(["none", "before", "after", "drop"]))
def test_ordered_matching_is_the_point_by_point_walk(m, vias, spacing, noise, seed, extra):
    """CL points spaced near the tolerance, program points off them by up to and at it, via points
    between them (some nearer a CL point than the tolerance), points before, after or missing:
    the match found as a whole is the walk's."""
    rng = np.random.default_rng(seed)
    p = np.cumsum(rng.normal(size=(m, 3)) * spacing, axis=0) + [1.2, -0.3, 0.4]
    x = p + noise * _unit(rng.normal(size=(m, 3)))
    for at, count in sorted(vias, reverse=True):
        at = min(at, m - 1)
        t = rng.uniform(0.0, 1.0, (count, 1))
        x = np.insert(x, at + 1, p[at] + t * (p[min(at + 1, m - 1)] - p[at]), axis=0)
    if extra == "before":
        x = np.vstack([x[:1] + 0.5, x])
    elif extra == "after":
        x = np.vstack([x, x[-1:] + 0.5])
    elif extra == "drop":
        x = np.delete(x, len(x) // 2, axis=0)
    T = np.zeros((len(x), 4, 4))
    T[:, :3, 3] = x
    tp = replace(_path(m), p=p)
    expected = _ordered_one_by_one(x, p, ORDERED_MATCH_TOL)
    got = match_module.ordered_segments(T, tp, ORDERED_MATCH_TOL)
    assert (got is None) == (expected is None)
    if got is not None:
        assert np.array_equal(got[0], expected[0]) and np.array_equal(got[1], expected[1])


@pytest.mark.parametrize("spacing, walked", [(1e-3, False), (3e-5, True)])
def test_ordered_matching_is_found_as_a_whole_unless_cl_points_lie_closer_than_the_tolerance(
        monkeypatch, spacing, walked):
    rng = np.random.default_rng(8)
    p = np.cumsum(rng.normal(size=(400, 3)) * spacing, axis=0)
    x = np.insert(p + 1e-6, [50, 50, 300], [p[49] + 0.3 * (p[50] - p[49]), p[49] + 0.6 * (p[50] - p[49]),
                                          p[299] + 0.5 * (p[300] - p[299])], axis=0)
    T = np.zeros((len(x), 4, 4))
    T[:, :3, 3] = x
    walks = []
    real = match_module._walk_in_order
    monkeypatch.setattr(match_module, "_walk_in_order", lambda *args: walks.append(1) or real(*args))
    got = match_module.ordered_segments(T, replace(_path(len(p)), p=p), ORDERED_MATCH_TOL)
    expected = _ordered_one_by_one(x, p, ORDERED_MATCH_TOL)
    assert bool(walks) == walked
    assert np.array_equal(got[0], expected[0]) and np.array_equal(got[1], expected[1])
    assert np.flatnonzero(~got[1]).tolist() == [50, 51, 302]          # the via points


def test_cl_points_closer_together_than_the_written_rounding_each_have_their_program_point():
    """CL points microns apart (a CAM file's near-duplicates) written as pulses, whose rounding is
    tens of microns, with a rapid's via point elsewhere: the program point of the next CL point may
    be nearer this CL point than this one's own, and the program is still matched in order."""
    p = np.array([[0.0, 0.0, 0.0], [0.02, 0.0, 0.0], [0.02 + 3.4e-6, 0.0, 0.0], [0.02 + 6.8e-6, 0.0, 0.0],
                  [0.05, 0.0, 0.0], [0.08, 0.0, 0.0]])
    x = p + [[0, 0, 0], [0, 2e-5, 0], [0, 2e-6, 0], [0, -1e-5, 0], [0, 0, 0], [0, 0, 0]]
    x = np.insert(x, 5, [0.065, 0.0, 0.0], axis=0)               # a via point between CL points 4 and 5
    T = np.zeros((len(x), 4, 4))
    T[:, :3, 3] = x
    assert match_module._walk_in_order(x, p, ORDERED_MATCH_TOL) is None     # the nearer-next rule alone fails
    got = match_module.ordered_segments(T, replace(_path(len(p)), p=p), ORDERED_MATCH_TOL)
    assert got is not None
    assert got[1].tolist() == [True, True, True, True, True, False, True]
    assert got[0].tolist() == [0, 0, 1, 2, 3, 4, 4]
    assert _ordered_one_by_one(x, p, ORDERED_MATCH_TOL) is not None


def test_distances_at_the_tolerance_and_ties_are_decided_as_math_dist_decides_them():
    p = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.2, 0.0, 0.0]])
    at_tol = np.array([ORDERED_MATCH_TOL, 0.0, 0.0])
    cases = [
        np.vstack([p[0], p[1] + at_tol, p[2]]),                       # exactly the tolerance away: a match
        np.vstack([p[0], p[1] + np.nextafter(at_tol, 1.0), p[2]]),    # one ulp more: between
        np.vstack([p[0], p[1] + at_tol / 2, p[1] - at_tol / 2, p[2]]),   # a tie: the first is the point
        np.vstack([p[0], p[1] + [3e-5, 4e-5, 0.0], p[1] + [0.0, 4e-5, 3e-5], p[2]]),
        np.vstack([p[0], p[1] + 1e-160, p[2]]),                        # squares underflow
    ]
    for x in cases:
        T = np.zeros((len(x), 4, 4))
        T[:, :3, 3] = x
        got = match_module.ordered_segments(T, replace(_path(3), p=p), ORDERED_MATCH_TOL)
        expected = _ordered_one_by_one(x, p, ORDERED_MATCH_TOL)
        assert (got is None) == (expected is None)
        if got is not None:
            assert np.array_equal(got[0], expected[0]) and np.array_equal(got[1], expected[1])


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def _path(m: int) -> Toolpath:
    return Toolpath(p=np.zeros((m, 3)), axis=np.tile([0.0, 0.0, 1.0], (m, 1)), kind=np.ones(m, np.int8),
                    feed=np.full(m, 0.02), source_line=np.arange(1, m + 1), operation=np.zeros(m, int))
