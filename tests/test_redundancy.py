"""Pose selection (robopp.redundancy): frames, feed directions, the DP, limits and messages."""

from __future__ import annotations

import itertools
import math
import re
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from robopp.errors import ReachError, RobotppError
from robopp.limits import Limits
from robopp.rapids import add_via_points
from robopp.redundancy import (feed_directions, path_optimum, plot_gamma_map, select_poses, selection_summary,
                               tcp_rotation)
from robopp.redundancy.dp import _shifts, _viterbi
from robopp.robot.kinematics import (elbow_singularity_measure, fk, jacobian, within_limits,
                                     wrist_singularity_measure)
from robopp.robot.profile import load_profile, with_cell
from robopp.robot.transforms import pose_from_xyzwpr
from robopp.stiffness import cartesian_compliance, feed_stiffness_index
from robopp.toolpath import MotionKind, Operation, Toolpath

#: A spindle mounted 150 mm off the J6 axis: γ then moves the whole arm (xyzwpr, mm / deg).
OFFSET_TOOL = [0.0, 150.0, 200.0, 0.0, 0.0, 0.0]


@pytest.fixture(scope="module")
def mh80():
    return load_profile("mh80")


@pytest.fixture(scope="module")
def sample_toolpath(samples_dir):
    """The sample part (samples/part.cls), its reader's notes on ignored records silenced."""
    import warnings

    from robopp.pipeline import read_toolpath

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return read_toolpath((samples_dir / "part.cls").read_text(), source="part.cls")


@pytest.fixture(scope="module")
def mh80_offset(mh80):
    return with_cell(mh80, T_flange_tcp=pose_from_xyzwpr(OFFSET_TOOL))


def curve(n=200, spacing=0.5e-3, tilt_deg=20.0, amp=0.15, centre=(0.0, 0.0, 0.0), phase=0.0,
          rapids=(0,), source="synthetic.cls", operation=None) -> Toolpath:
    """A smooth 5-axis curve in the workpiece frame; axes tilted up to tilt_deg from +Z.

    The CL axis points up from the tip to the spindle, so the TCP z points down into the table.
    """
    s = np.arange(n) * spacing                     # curve parameter [m], about the arc length
    p = np.stack([amp * np.sin(2 * np.pi * s / 0.6 + phase), -0.1 + 0.6 * s, 0.02 * np.sin(2 * np.pi * s / 0.1)],
                 axis=1) + np.asarray(centre)
    a = np.radians(tilt_deg) * np.sin(2 * np.pi * s / 0.25 + phase)
    b = np.radians(tilt_deg) * 0.5 * np.cos(2 * np.pi * s / 0.4)
    axis = np.stack([np.sin(a) * np.cos(b), np.sin(b), np.cos(a) * np.cos(b)], axis=1)
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    kind = np.full(n, MotionKind.FEED, dtype=np.int8)
    kind[list(rapids)] = MotionKind.RAPID
    feed = np.where(kind == MotionKind.FEED, 0.02, np.nan)
    op = np.zeros(n, dtype=int) if operation is None else np.asarray(operation)
    ops = tuple(Operation(f"OP{i}") for i in range(int(op.max()) + 1))
    return Toolpath(p, axis, kind, feed, np.arange(n) * 2 + 7, op, ops, source)


def check_poses(profile, tp, sel, *, vias=True):
    """Limits, singularity floors, step bound, that the poses put the TCP on the CL points, and
    (``vias``) that the rapids, with the via points robopp.rapids gives them, keep their corridor."""
    floor = math.sin(Limits().singularity_floor)
    assert np.all(within_limits(profile, sel.q, margin=-1e-12))
    assert np.all(wrist_singularity_measure(profile.kinematics, sel.q) >= floor - 1e-12)
    assert np.all(elbow_singularity_measure(profile.kinematics, sel.q) >= floor - 1e-12)
    inside = tp.kind[1:] != MotionKind.RAPID
    travel = np.linalg.norm(np.diff(tp.p, axis=0), axis=1) + 0.1 * np.arccos(
        np.clip(np.sum(tp.axis[1:] * tp.axis[:-1], axis=1), -1, 1))
    bound = sel.max_joint_step * np.maximum(1.0, travel / 1e-3)     # per point, per mm beyond 1 mm
    steps = np.abs(np.diff(sel.q, axis=0))
    assert np.all(steps[inside] <= bound[inside, None] + 1e-9)
    T_base_tcp = fk(profile.kinematics, sel.q) @ profile.T_flange_tcp
    np.testing.assert_allclose(T_base_tcp, sel.T_base_tcp, atol=1e-9)
    z_base = -tp.axis @ profile.T_base_workpiece[:3, :3].T
    np.testing.assert_allclose(sel.T_base_tcp[:, :3, 2], z_base, atol=1e-9)
    np.testing.assert_allclose(sel.T_base_tcp[:, :3, 3], tp.p @ profile.T_base_workpiece[:3, :3].T
                               + profile.T_base_workpiece[:3, 3], atol=1e-9)
    # the branch changes only across rapids
    changes = np.flatnonzero(np.diff(sel.branch)) + 1
    assert np.all(tp.kind[changes] == MotionKind.RAPID)
    # every rapid moves no joint more than max_joint_step per mm of travel (away from a reconfiguration)
    keep = np.setdiff1d(np.flatnonzero(tp.kind[1:] == MotionKind.RAPID) + 1, changes)
    assert np.all(steps[keep - 1] <= bound[keep - 1, None] + 1e-9)
    # ... and, run as a joint move with its via points, keeps the TCP in its corridor
    if not vias:
        return
    tp_v, sel_v, _ = add_via_points(profile, tp, sel)
    rapids = np.flatnonzero(tp_v.kind[1:] == MotionKind.RAPID) + 1
    dev, allowed, dip, dip_allowed = rapid_corridor(profile, tp_v, sel_v.q, rapids)
    assert np.all(dev <= allowed + 1e-9) and np.all(dip <= dip_allowed + 1e-9)


def rapid_corridor(profile, tp, q, rapids, samples=49):
    """The rapids' joint moves replayed in joint space (linear interpolation, forward kinematics).

    Returns, per rapid (end point indices ``rapids``): the largest TCP distance from the
    straight segment [m], the corridor max(10 mm, 0.25 × length) [m], the largest depth
    below the lower end point along the mean tool axis [m] (workpiece frame) and the depth
    allowed, 1 mm (with 0.05 mm for the sampling: these samples are not the planner's).
    """
    T_wb = np.linalg.inv(profile.T_base_workpiece)
    dev, allowed, dip, dip_allowed = [], [], [], []
    s = np.linspace(0.0, 1.0, samples)[:, None]
    for i in rapids:
        T = T_wb @ fk(profile.kinematics, q[i - 1] + s * (q[i] - q[i - 1])) @ profile.T_flange_tcp
        p = T[:, :3, 3]
        a, b = tp.p[i - 1], tp.p[i]
        seg = b - a
        t = np.clip((p - a) @ seg / max(seg @ seg, 1e-24), 0, 1)
        dev.append(np.linalg.norm(p - (a + t[:, None] * seg), axis=1).max())
        allowed.append(max(0.010, 0.25 * np.linalg.norm(seg)))
        dip_allowed.append(1.05e-3)
        up = tp.axis[i - 1] + tp.axis[i]
        up /= np.linalg.norm(up)
        dip.append(min(a @ up, b @ up) - (p @ up).min())
    return np.array(dev), np.array(allowed), np.array(dip), np.array(dip_allowed)


def raster(n_pass=6, per_pass=60, spacing=2e-3, clearance=0.025, stepover=0.01) -> Toolpath:
    """Zig-zag passes with a rapid approach point above each pass and a rapid retract after it.

    The feed direction reverses from pass to pass, so the stiffest γ of one pass is not that
    of the next: a one-point move optimised on its own swings the arm.
    """
    P, A, K = [], [], []
    for k in range(n_pass):
        y = np.arange(per_pass) * spacing
        y = (y if k % 2 == 0 else y[::-1]) - per_pass * spacing / 2
        tilt = np.radians(10) * np.sin(2 * np.pi * y / 0.2)
        ax = np.stack([np.zeros(per_pass), np.sin(tilt), np.cos(tilt)], 1)
        pts = np.stack([np.full(per_pass, k * stepover - 0.03), y, 0.005 * np.sin(2 * np.pi * y / 0.15)], 1)
        P += [pts[0] + clearance * ax[0], *pts, pts[-1] + clearance * ax[-1]]
        A += [ax[0], *ax, ax[-1]]
        K += [MotionKind.RAPID] + [MotionKind.FEED] * per_pass + [MotionKind.RAPID]
    K = np.array(K, dtype=np.int8)
    n = len(K)
    return Toolpath(np.array(P), np.array(A), K, np.where(K == MotionKind.FEED, 0.02, np.nan),
                    np.arange(n) * 2 + 5, np.zeros(n, dtype=int), (Operation("RASTER"),), "raster.cls")


# ----------------------------------------------------------------------------- frames, directions

def test_tcp_rotation_follows_the_convention():
    z = np.array([[0.0, 0.0, -1.0], [0.3, 0.0, -0.954], [0.999, 0.0, -0.0447]])
    z /= np.linalg.norm(z, axis=1, keepdims=True)
    R = tcp_rotation(z)
    np.testing.assert_allclose(np.einsum("nij,nik->njk", R, R), np.broadcast_to(np.eye(3), R.shape), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(R), 1.0)
    np.testing.assert_allclose(R[:, :, 2], z)
    # γ = 0: x in the plane of workpiece X and z (no Y component) ...
    assert np.allclose(R[:2, 1, 0], 0.0) and np.all(R[:2, 0, 0] > 0)
    # ... except with X near the tool axis, where workpiece Y is projected instead
    assert abs(R[2, 0, 0]) < 1e-9 and R[2, 1, 0] > 0.99
    R30 = tcp_rotation(z, math.radians(30))
    np.testing.assert_allclose(R30[:, :, 0], math.cos(math.radians(30)) * R[:, :, 0]
                               + math.sin(math.radians(30)) * R[:, :, 1], atol=1e-12)


def test_feed_directions_central_differences_and_rapids_break_moves():
    p = np.array([[0, 0, 0], [1, 0, 0], [2, 1, 0], [2, 1, 0], [5, 5, 0], [5, 6, 0]], dtype=float) * 1e-3
    kind = np.array([0, 1, 1, 1, 0, 1], dtype=np.int8)
    tp = Toolpath(p, np.tile([0, 0, 1.0], (6, 1)), kind, np.full(6, 0.01), np.arange(6) + 1, np.zeros(6, int))
    r = feed_directions(tp)
    np.testing.assert_allclose(np.linalg.norm(r, axis=1), 1.0)
    np.testing.assert_allclose(r[0], [1, 0, 0])                                # one-sided at the start
    np.testing.assert_allclose(r[1], np.array([2, 1, 0]) / math.sqrt(5))       # central
    np.testing.assert_allclose(r[2], np.array([1, 1, 0]) / math.sqrt(2))
    np.testing.assert_allclose(r[3], r[2])                                     # repeated point: neighbour
    np.testing.assert_allclose(r[4], [0, 1, 0])                                # rapid end: leaving move
    np.testing.assert_allclose(r[5], [0, 1, 0])


def test_stiff_dir_overrides_feed_direction(mh80_offset):
    tp = curve(60)
    sel = select_poses(mh80_offset, tp, objective="fixed", stiff_dir=[0, 0, 2.0])
    np.testing.assert_allclose(sel.feed_dir, np.tile([0, 0, 1.0], (60, 1)))
    per_point = np.tile([1.0, 0, 0], (60, 1))
    sel2 = select_poses(mh80_offset, tp, objective="fixed", stiff_dir=per_point)
    np.testing.assert_allclose(sel2.feed_dir, per_point)
    assert not np.allclose(sel.H, sel2.H)
    with pytest.raises(RobotppError, match="stiff_dir"):
        select_poses(mh80_offset, tp, stiff_dir=np.zeros(3))
    with pytest.raises(RobotppError, match="shape"):
        select_poses(mh80_offset, tp, stiff_dir=np.ones((3, 3)))


def test_unknown_objective_is_refused(mh80):
    with pytest.raises(RobotppError, match="objective must be one of"):
        select_poses(mh80, curve(10), objective="fastest")


# ----------------------------------------------------------------------------- the dynamic programme

def random_programme(rng, m: int, B: int, G: int, width: int, infeasible: float, allowed: float):
    """A random DP of m samples, B branches, G cells and shifts up to ``width``: (obj, trans,
    penalty, twist, shifts, start) for :func:`_viterbi`, a fraction of cells infeasible and of
    transitions allowed."""
    shifts = _shifts(width)
    obj = rng.uniform(0, 1, (m, B, G))
    obj[rng.uniform(size=obj.shape) < infeasible] = -np.inf
    trans = rng.uniform(size=(m - 1, B, G, len(shifts))) < allowed
    penalty = rng.uniform(0, 0.3, (m - 1, len(shifts)))
    twist = rng.integers(-1, 2, m - 1)
    return obj, trans, penalty, twist, shifts, rng.uniform(0, 0.2, G)


@pytest.mark.parametrize("seed", range(6))
def test_viterbi_equals_brute_force(seed):
    rng = np.random.default_rng(seed)
    m, B, G = 4, 2, 6
    obj, trans, penalty, twist, shifts, start = random_programme(rng, m, B, G, 1, 0.2, 0.8)
    score, back, reach = _viterbi(obj, trans, penalty, twist, shifts, start)

    best = np.full((B, G), -np.inf)
    for b in range(B):
        for path in itertools.product(range(G), repeat=m):
            total = obj[0, b, path[0]] - start[path[0]]
            for i in range(m - 1):
                s = [k for k, sh in enumerate(shifts) if (path[i] + sh + twist[i]) % G == path[i + 1]]
                if not s or not trans[i, b, path[i + 1], s[0]]:
                    total = -np.inf
                    break
                total += obj[i + 1, b, path[i + 1]] - penalty[i, s[0]]
            best[b, path[-1]] = max(best[b, path[-1]], total)
    if (reach == m).any():
        np.testing.assert_allclose(score, best)
    else:
        assert np.all(np.isneginf(best))
    # a branch's chains last to the end exactly when brute force finds one that does
    np.testing.assert_array_equal(reach == m, np.isfinite(best).any(axis=1))


@pytest.mark.parametrize("seed", range(4))
def test_viterbi_resumed_after_bans_is_the_whole_pass(seed):
    """A pass started again at a checkpoint before the first changed transition gives exactly
    (bit for bit) what a whole pass over the changed transitions gives (the ban rounds' shortcut)."""
    from robopp.redundancy.dp import _CHECKPOINT

    rng = np.random.default_rng(seed)
    m = 5 * _CHECKPOINT + 7
    obj, trans, penalty, twist, shifts, start = random_programme(rng, m, 2, 12, 2, 0.05, 0.9)
    checkpoints = {}
    first = _viterbi(obj, trans, penalty, twist, shifts, start, checkpoints=checkpoints)
    assert sorted(checkpoints) == list(range(0, m - 1, _CHECKPOINT))
    banned = np.sort(np.append(rng.choice(np.arange(2 * _CHECKPOINT + 4, m - 1), 4, replace=False),
                               2 * _CHECKPOINT + 3))
    trans[banned] &= rng.uniform(size=trans[banned].shape) < 0.3
    again = max(i for i in checkpoints if i <= banned[0])
    assert again == 2 * _CHECKPOINT
    resumed = _viterbi(obj, trans, penalty, twist, shifts, start, resume=(again, *checkpoints[again], first[1]),
                       checkpoints=checkpoints)
    whole = _viterbi(obj, trans, penalty, twist, shifts, start)
    for r, w in zip(resumed, whole):
        np.testing.assert_array_equal(r, w)
    assert not np.array_equal(first[1], whole[1])               # the bans changed the chains (the test can fail)


@pytest.mark.parametrize("gamma_deg", [0.0, 30.0, 90.0, 200.0])
@pytest.mark.parametrize("stiff_dir", [None, (0.0, 0.0, 1.0)])
def test_fixed_gamma_stiffness_is_that_of_the_fixed_plan(mh80, sample_toolpath, gamma_deg, stiff_dir):
    """The fixed-γ comparison's H is select_poses(objective="fixed")'s to the bit, and where that plan
    is refused (J5 beyond its limit at 30° and 90° on the sample) it is refused with the same words."""
    from robopp.redundancy import fixed_gamma_stiffness

    toolpath = sample_toolpath
    kw = dict(gamma=math.radians(gamma_deg), stiff_dir=stiff_dir)
    try:
        want = select_poses(mh80, toolpath, objective="fixed", gamma_map=False, **kw).H
    except ReachError as error:
        with pytest.raises(ReachError) as got:
            fixed_gamma_stiffness(mh80, toolpath, **kw)
        assert str(got.value) == str(error) and gamma_deg in (30.0, 90.0)
        return
    assert gamma_deg not in (30.0, 90.0)
    np.testing.assert_array_equal(fixed_gamma_stiffness(mh80, toolpath, **kw), want)


def _viterbi_every_branch(obj, trans_ok, penalty, twist, shifts, start_cost):
    """The max-sum programme written out over every branch at every step (the reference)."""
    m, B, G = obj.shape
    score, back, reach = obj[0] - start_cost[None, :], np.zeros((m - 1, B, G), dtype=np.int8), np.full(B, m)
    reach[~np.isfinite(score).any(axis=1)] = 0
    for i in range(m - 1):
        prev = score[:, (np.arange(G)[:, None] - shifts[None, :] - int(twist[i])) % G] - penalty[i][None, None, :]
        prev = np.where(trans_ok[i], prev, -np.inf)
        back[i] = np.argmax(prev, axis=2)
        score = np.max(prev, axis=2) + obj[i + 1]
        reach[(reach == m) & ~np.isfinite(score).any(axis=1)] = i + 1
    return score, back, reach


@pytest.mark.parametrize("seed", range(4))
def test_viterbi_skipping_dead_branches_is_the_whole_pass(seed):
    """Branches whose chains have all ended are not computed further: score, back pointers and
    reach are still bit for bit those of the programme over every branch at every step."""
    rng = np.random.default_rng(seed)
    m, B, G = 60, 4, 12
    obj, trans, penalty, twist, shifts, start = random_programme(rng, m, B, G, 2, 0.05, 0.9)
    obj[10 + 5 * seed, 1] = -np.inf                            # branch 1 dies there, branch 3 at the start
    obj[0, 3] = -np.inf
    got = _viterbi(obj, trans, penalty, twist, shifts, start)
    want = _viterbi_every_branch(obj, trans, penalty, twist, shifts, start)
    assert got[2][1] == 10 + 5 * seed and got[2][3] == 0
    for g, w in zip(got, want):
        np.testing.assert_array_equal(g, w)


@pytest.mark.parametrize("seed", range(3))
def test_transitions_of_a_sparse_branch_are_those_of_the_dense_rule(seed):
    """The DP's transitions, with a branch feasible at few samples compared on those steps alone,
    are cell for cell the rule written out: both cells feasible, the shift allowed, every joint
    (wrapping ones the short way) within the step's bound."""
    from types import SimpleNamespace

    from robopp.redundancy.dp import _chunk_transitions

    rng = np.random.default_rng(seed)
    T, G, B = 30, 12, 3
    shifts = _shifts(2)
    q = rng.uniform(-4, 4, (1, 1, B, 6)) + 0.02 * np.arange(G)[None, :, None, None]   # smooth along γ and t
    q = q + np.cumsum(rng.normal(0, 0.03, (T + 1, G, B, 6)), axis=0)
    ok = rng.uniform(size=(T + 1, G, B)) < 0.8
    ok[:, :, 2] &= (np.arange(T + 1) % 7 == 0)[:, None] | (np.arange(T + 1) % 7 == 1)[:, None]   # sparse
    q[~ok] = np.nan
    limit = rng.uniform(0.05, 0.2, T)
    twist = rng.integers(-1, 2, T)
    allowed = rng.uniform(size=(T, len(shifts))) < 0.8
    wraps = np.array([False, False, True, True, False, True])
    got = _chunk_transitions(SimpleNamespace(wraps=wraps), q, ok, limit, twist, shifts, allowed)
    want = np.zeros_like(got)
    for t, b, g, k in itertools.product(range(T), range(B), range(G), range(len(shifts))):
        gp = (g - shifts[k] - twist[t]) % G
        d = q[t + 1, g, b] - q[t, gp, b]
        d[wraps] = (d[wraps] + np.pi) % (2 * np.pi) - np.pi
        want[t, b, g, k] = ok[t, gp, b] and ok[t + 1, g, b] and allowed[t, k] and np.all(np.abs(d) <= limit[t])
    np.testing.assert_array_equal(got, want)
    assert want[:, 2].any() and not want[:, 2].all()          # the sparse branch has some transitions


def test_dp_on_every_point_matches_brute_force_over_the_grid(mh80_offset):
    """select_poses on a 4-point move with a 12-step grid: no γ sequence on that grid scores more."""
    tp = curve(4, spacing=2e-3, rapids=(0,))
    kw = dict(n_gamma=12, sample_spacing=0.0, sample_angle=0.0, refine=False, branches=[0],
              limits=Limits(max_joint_step=math.radians(170)), rotation_cost=0.5, smoothness=0.0)
    sel = select_poses(mh80_offset, tp, **kw)
    grid = sel.map_gamma
    H = sel.map_H                                            # (4, 12), NaN infeasible
    dgrid = 2 * math.pi / 12
    norm = np.nanmax(H)

    def score(gi):
        total = 0.0
        for i, g in enumerate(gi):
            if not np.isfinite(H[i, g]):
                return -np.inf
            total += H[i, g] / norm
        steps = [((b - a + 6) % 12) - 6 for a, b in zip(gi[:-1], gi[1:])]
        if any(abs(s) > 3 for s in steps):                  # at most 3 grid steps per point
            return -np.inf
        return total - sum(0.5 * dgrid * abs(s) for s in steps)

    best = max(itertools.product(range(12), repeat=4), key=score)
    chosen = [int(np.argmin(np.abs(((grid - g) + np.pi) % (2 * np.pi) - np.pi))) for g in sel.gamma]
    assert score(chosen) == pytest.approx(score(best), rel=1e-12)


def test_H_is_the_same_on_both_wrist_branches(mh80_offset):
    """_evaluate computes H once per wrist pair (branches 2k, 2k + 1); check that it may."""
    from robopp.robot.kinematics import ik

    rng = np.random.default_rng(3)
    q = rng.uniform(-1.0, 1.0, (50, 6))
    qs, ok = ik(mh80_offset.kinematics, fk(mh80_offset.kinematics, q))
    r = rng.normal(size=3)
    H = [feed_stiffness_index(cartesian_compliance(jacobian(mh80_offset.kinematics, qs[:, b],
                                                            tcp=mh80_offset.T_flange_tcp[:3, 3]),
                                                   mh80_offset.stiffness), r / np.linalg.norm(r)) for b in range(8)]
    for b in range(0, 8, 2):
        both = ok[:, b] & ok[:, b + 1]
        assert both.sum() > 10
        np.testing.assert_allclose(H[b][both], H[b + 1][both], rtol=1e-12)


def test_stiffness_beats_fixed_and_respects_limits(mh80_offset):
    tp = curve(300)
    fixed = select_poses(mh80_offset, tp, objective="fixed")
    stiff = select_poses(mh80_offset, tp, objective="stiffness")
    assert stiff.H.mean() >= fixed.H.mean()
    assert stiff.H.mean() > 1.05 * fixed.H.mean()            # γ matters with this tool
    for sel in (fixed, stiff):
        check_poses(mh80_offset, tp, sel)
    assert np.all(fixed.gamma == 0.0) and len(set(fixed.branch)) == 1
    # γ is not quantised to the 5° grid after refinement
    off_grid = np.abs(np.degrees(stiff.gamma) / 5.0 - np.round(np.degrees(stiff.gamma) / 5.0))
    assert off_grid.max() > 0.05


def test_H_is_the_compliance_modules_feed_stiffness(mh80_offset):
    tp = curve(40)
    sel = select_poses(mh80_offset, tp, objective="stiffness")
    J = jacobian(mh80_offset.kinematics, sel.q, tcp=mh80_offset.T_flange_tcp[:3, 3])
    r_base = sel.feed_dir @ mh80_offset.T_base_workpiece[:3, :3].T
    H = feed_stiffness_index(cartesian_compliance(J, mh80_offset.stiffness), r_base)
    np.testing.assert_allclose(sel.H, H, rtol=1e-12)


def test_min_rotation_keeps_gamma_when_it_is_feasible(mh80_offset):
    tp = curve(120)
    sel = select_poses(mh80_offset, tp, objective="min-rotation", gamma=math.radians(10))
    np.testing.assert_allclose(sel.gamma, math.radians(10))
    check_poses(mh80_offset, tp, sel)


def test_gamma_is_linked_across_a_rapid(mh80_offset):
    tp = curve(200, rapids=(0, 100))
    sel = select_poses(mh80_offset, tp)
    check_poses(mh80_offset, tp, sel)
    jumps = np.abs(((np.diff(sel.gamma) + np.pi) % (2 * np.pi)) - np.pi)
    assert np.degrees(jumps).max() < 10.0
    assert len(set(sel.branch)) == 1


@pytest.mark.parametrize("objective", ["stiffness", "min-rotation", "fixed"])
def test_rapids_keep_branch_and_corridor_on_a_raster_with_retracts(mh80_offset, objective):
    tp = raster()
    sel = select_poses(mh80_offset, tp, objective=objective)
    check_poses(mh80_offset, tp, sel)
    assert len(set(sel.branch)) == 1 and not sel.warnings
    rapids = np.flatnonzero(tp.kind[1:] == MotionKind.RAPID) + 1
    change = np.degrees(np.abs(sel.q[rapids] - sel.q[rapids - 1])).max()
    assert change < 10.0                                     # 25 mm retracts, 10 mm step-overs
    dev, _, _, _ = rapid_corridor(mh80_offset, tp, sel.q, rapids)
    np.testing.assert_allclose(sel.rapid_deviation[rapids], dev, atol=1e-6)
    s = selection_summary(sel, tp)
    assert s["largest_rapid_joint_change_deg"] == pytest.approx(change)
    assert s["largest_rapid_deviation_mm"] == pytest.approx(1e3 * np.nanmax(sel.rapid_deviation), rel=1e-12)
    if objective == "stiffness":
        assert sel.H.mean() > select_poses(mh80_offset, tp, objective="fixed").H.mean()


def test_sample_part_rapids_are_joint_moves_near_the_straight_line(samples_dir):
    """samples/part.cls on the MH80: one branch, every rapid in its corridor, small joint moves."""
    from robopp.parse.cls import read_cls

    mh80 = load_profile("mh80")
    tp = read_cls(samples_dir / "part.cls")
    stiff = select_poses(mh80, tp, gamma_map=False)
    fixed = select_poses(mh80, tp, objective="fixed", gamma_map=False)
    check_poses(mh80, tp, stiff)
    rapids = np.flatnonzero(tp.kind[1:] == MotionKind.RAPID) + 1
    assert len(rapids) == 37 and len(set(stiff.branch)) == 1 and not stiff.warnings
    assert np.degrees(np.abs(stiff.q[rapids] - stiff.q[rapids - 1])).max() < 30.0
    dev, _, dip, _ = rapid_corridor(mh80, tp, stiff.q, rapids)
    assert dev.max() < 0.010 and dip.max() < 0.5e-3
    feed = tp.kind == MotionKind.FEED
    assert stiff.H[feed].mean() > 1.2 * fixed.H[feed].mean()


def test_branch_changes_at_the_rapid_before_an_infeasible_move_and_says_so(mh80):
    """J1 limited to ±100°: a line at 50° about the base is reachable only with the shoulder in
    front, one at 130° only from behind; the branch changes at the rapid between them."""
    tight = replace(mh80, q_min=np.array(mh80.q_min) * [100 / 180, 1, 1, 1, 1, 1],
                    q_max=np.array(mh80.q_max) * [100 / 180, 1, 1, 1, 1, 1])

    def line(phi_deg, n=20):
        c = np.array([1.2 * math.cos(math.radians(phi_deg)), 1.2 * math.sin(math.radians(phi_deg)), 0.1])
        return c - mh80.T_base_workpiece[:3, 3] + np.stack([np.zeros(n), np.arange(n) * 1e-3, np.zeros(n)], 1)

    p = np.concatenate([line(50), line(130)])
    kind = np.full(40, MotionKind.FEED, dtype=np.int8)
    kind[[0, 20]] = MotionKind.RAPID
    tp = Toolpath(p, np.tile([0, 0, 1.0], (40, 1)), kind, np.where(kind == MotionKind.FEED, 0.02, np.nan),
                  np.arange(40) * 2 + 5, np.zeros(40, dtype=int), (Operation("OP"),), "two.cls")
    sel = select_poses(tight, tp, branches=range(8))
    check_poses(tight, tp, sel, vias=False)
    assert sel.branch[0] < 4 <= sel.branch[20] and len(set(sel.branch[:20])) == len(set(sel.branch[20:])) == 1
    assert any(re.match(rf"IK branch {sel.branch[0]} → {sel.branch[20]} at the rapid to point 20 \(two\.cls line 45\): "
                        r"point 20 \(two\.cls line 45\) is not reachable on IK branch \d at any γ \(nearest: J1 = "
                        r"\d+\.\d° outside \[-100\.0°, 100\.0°\]\); the joint move there turns J\d by \d+°", w)
               for w in sel.warnings), sel.warnings
    # the reconfiguration swings the tool far off the rapid's line: no via point helps, so it is refused
    with pytest.raises(ReachError, match=r"the rapid to point 20 \(two\.cls line 45\) runs as a joint move that goes "
                                         r"\d+\.\d mm off its straight line.*the arm changes configuration there"):
        add_via_points(tight, tp, sel)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(amp=st.floats(0.0, 0.2), tilt=st.floats(0.0, 20.0), phase=st.floats(0.0, 2 * math.pi),
       cx=st.floats(-0.15, 0.15), cy=st.floats(-0.15, 0.15), cz=st.floats(0.0, 0.15),
       n=st.integers(20, 160), spacing=st.floats(0.3e-3, 2e-3),
       objective=st.sampled_from(["stiffness", "min-rotation"]))
def test_property_no_limit_margin_or_step_bound_broken(mh80_offset, amp, tilt, phase, cx, cy, cz, n, spacing,
                                                       objective):
    tp = curve(n, spacing=spacing, tilt_deg=tilt, amp=amp, centre=(cx, cy, cz), phase=phase, rapids=(0, n // 2))
    sel = select_poses(mh80_offset, tp, objective=objective)
    check_poses(mh80_offset, tp, sel)
    assert np.all(np.isfinite(sel.H)) and np.all(sel.H > 0)


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(amp=st.floats(0.0, 0.2), tilt=st.floats(0.0, 20.0), phase=st.floats(0.0, 2 * math.pi),
       cx=st.floats(-0.15, 0.15), cy=st.floats(-0.15, 0.15), n=st.integers(20, 120),
       spacing=st.floats(0.3e-3, 2e-3))
def test_property_stiffness_min_is_never_weaker_than_stiffness(mh80_offset, amp, tilt, phase, cx, cy, n, spacing):
    tp = curve(n, spacing=spacing, tilt_deg=tilt, amp=amp, centre=(cx, cy, 0.0), phase=phase, rapids=(0, n // 2))
    summed = select_poses(mh80_offset, tp, objective="stiffness")
    weakest = select_poses(mh80_offset, tp, objective="stiffness-min")
    check_poses(mh80_offset, tp, weakest)
    assert weakest.objective == "stiffness-min"
    assert weakest.H.min() >= summed.H.min() * (1 - 1e-12)


def test_bottleneck_viterbi_equals_brute_force():
    rng = np.random.default_rng(3)
    m, B, G = 5, 2, 6
    shifts = _shifts(1)
    obj = rng.uniform(0, 1, (m, B, G))
    obj[rng.uniform(size=obj.shape) < 0.15] = -np.inf
    trans = rng.uniform(size=(m - 1, B, G, len(shifts))) < 0.8
    score, _, reach = _viterbi(obj, trans, np.zeros((m - 1, len(shifts))), np.zeros(m - 1, int), shifts,
                               np.zeros(G), bottleneck=True)
    best = np.full((B, G), -np.inf)
    for b in range(B):
        for path in itertools.product(range(G), repeat=m):
            ok = all(any(trans[i, b, path[i + 1], s] and (path[i + 1] - shifts[s]) % G == path[i]
                         for s in range(len(shifts))) for i in range(m - 1))
            if ok:
                best[b, path[-1]] = max(best[b, path[-1]], min(obj[i, b, path[i]] for i in range(m)))
    assert (reach == m).any()
    np.testing.assert_allclose(score, best)


def test_planner_reaches_97_percent_of_the_path_optimum(mh80_offset):
    """(c) against (d) on a small path: within 3 % of the exact optimum, the step bound kept, no γ jumps."""
    tp = curve(300, spacing=0.5e-3, tilt_deg=20.0, rapids=(0, 150))
    planned = select_poses(mh80_offset, tp)
    optimum = path_optimum(mh80_offset, tp)
    check_poses(mh80_offset, tp, planned)
    check_poses(mh80_offset, tp, optimum)
    assert planned.H.mean() >= 0.97 * optimum.H.mean()
    # the optimum is at least as good as every plan on its grid with the same limits: here, any fixed γ
    for gamma in np.radians([0.0, 90.0, 180.0, 270.0]):
        try:
            fixed = select_poses(mh80_offset, tp, objective="fixed", gamma=float(gamma))
        except ReachError:
            continue
        assert optimum.H.sum() >= fixed.H.sum() * (1 - 1e-12)
    cut = tp.kind[1:] != MotionKind.RAPID
    assert np.degrees(np.abs(((np.diff(planned.gamma) + np.pi) % (2 * np.pi)) - np.pi))[cut].max() <= 10.0 + 1e-6


def test_a_long_path_is_planned_a_stretch_at_a_time_from_the_pose_before(mh80_offset, monkeypatch):
    """With at most 120 points per chain, a 300-point path of three moves is planned one move at a
    time: the same limits kept, the step bound across the rapids between the stretches, no
    reconfiguration, and within 2 % as stiff as the one chain (here every move is a stretch of its own,
    the far end of what stretches of 50,000 points do to a path)."""
    import robopp.redundancy.plan as plan_module

    tp = curve(300, spacing=0.5e-3, tilt_deg=20.0, rapids=(0, 100, 200))
    whole = select_poses(mh80_offset, tp)
    chains = []
    plan_stretch = plan_module._plan_stretch

    def recorded(prob, toolpath, moves, k, last, *args, **kw):
        chains.append((k, last))
        return plan_stretch(prob, toolpath, moves, k, last, *args, **kw)

    monkeypatch.setattr(plan_module, "STRETCH_POINTS", 120)
    monkeypatch.setattr(plan_module, "_plan_stretch", recorded)
    stretched = select_poses(mh80_offset, tp)
    assert chains == [(0, 1), (1, 2), (2, 3)]
    check_poses(mh80_offset, tp, stretched)
    assert not stretched.warnings and len(set(stretched.branch)) == 1
    assert stretched.H.sum() >= 0.98 * whole.H.sum()


@pytest.mark.filterwarnings("ignore::robopp.errors.IgnoredRecordWarning")    # the part's PAINT, COOLNT, TLDATA
def test_a_move_that_fails_its_sampled_check_is_planned_on_every_point_within_the_chain(mh80, samples_dir,
                                                                                      monkeypatch):
    """A ~7000-point version of the sample part fails the check between samples in two moves even
    after the window repairs: the stretch is solved again with those moves on every point and the
    rest sampled (not the whole path on every point), and the plan keeps every limit and the
    step bound across its rapids and is as stiff as the plan on every point."""
    import importlib.util

    import robopp.redundancy.plan as plan_module
    from robopp.parse import parse_cls

    spec = importlib.util.spec_from_file_location("make_part", samples_dir / "make_part.py")
    make_part = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(make_part)
    tp = parse_cls("\n".join(make_part.part_lines(7000)) + "\n", source="part7000.cls")
    tries = []
    plan_stretch = plan_module._plan_stretch

    def recorded(prob, toolpath, moves, k, last, spacing, angle, *args, **kw):
        out = plan_stretch(prob, toolpath, moves, k, last, spacing, angle, *args, **kw)
        tries.append((spacing, out))
        return out

    monkeypatch.setattr(plan_module, "_plan_stretch", recorded)
    planned = select_poses(mh80, tp)
    monkeypatch.undo()
    resampled = [out.move for _, out in tries if isinstance(out, plan_module._Resample)]
    assert len(resampled) >= 1 and len(set(resampled)) == len(resampled)
    assert all(spacing > 0 for spacing, _ in tries)             # never the whole stretch on every point
    check_poses(mh80, tp, planned)
    every_point = select_poses(mh80, tp, sample_spacing=0.0, sample_angle=0.0)
    assert planned.H.sum() >= 0.995 * every_point.H.sum() and planned.H.min() >= 0.97 * every_point.H.min()


# ----------------------------------------------------------------------------- errors and warnings

def test_reach_error_names_point_line_and_joint_limit(mh80_offset):
    tight = replace(mh80_offset, q_min=np.array(mh80_offset.q_min) * [1, 1, 1, 1, 0.05, 1],
                    q_max=np.array(mh80_offset.q_max) * [1, 1, 1, 1, 0.05, 1])
    tp = curve(30)
    with pytest.raises(ReachError) as info:
        select_poses(tight, tp, objective="fixed", limits=Limits(wrist_margin=0.0))
    msg = str(info.value)
    hi = f"{math.degrees(tight.q_max[4]):.1f}"          # degrees, like the message
    assert re.match(rf"point (\d+) \(synthetic\.cls line (\d+)\): J5 = -?\d+\.\d° outside "
                    rf"\[-{hi}°, {hi}°\] at γ", msg), msg
    i, line = map(int, re.match(r"point (\d+) \(synthetic\.cls line (\d+)\)", msg).groups())
    assert tp.source_line[i] == line and i in info.value.indices


def test_reach_error_out_of_reach(mh80_offset):
    tp = curve(30)
    far = Toolpath(tp.p + [2.0, 0, 0] * (np.arange(30) >= 20)[:, None], tp.axis, tp.kind, tp.feed,
                   tp.source_line, tp.operation, tp.operations, tp.source)
    for objective in ("fixed", "stiffness"):
        with pytest.raises(ReachError) as info:
            select_poses(mh80_offset, far, objective=objective)
        msg = str(info.value)
        assert re.search(r"point 20 \(synthetic\.cls line 47\).*out of reach: wrist centre \d{4} mm from "
                         r"shoulder, reach 1916 mm", msg), msg
        assert info.value.indices[0] == 20 and len(info.value.indices) == 10
        # the first five named with their lines, and the count
        assert "; 10 points in all: 20 (line 47), 21 (line 49), 22 (line 51), 23 (line 53), 24 (line 55), …" in msg


def test_step_bound_too_small_is_reported(mh80_offset):
    tp = curve(50, spacing=5e-3, tilt_deg=20)
    with pytest.raises(ReachError, match=r"point \d+ \(synthetic\.cls line \d+\): J\d moves \d+\.\d° from the "
                                         r"point before, more than the \d+\.\d° allowed"):
        select_poses(mh80_offset, tp, objective="fixed", limits=Limits(max_joint_step=math.radians(0.01)))
    with pytest.raises(ReachError, match=r"no γ and IK branch keeps every joint step within max_joint_step"):
        select_poses(mh80_offset, tp, objective="stiffness", limits=Limits(max_joint_step=math.radians(0.01)))


def test_tool_on_j6_axis_falls_back_to_min_rotation(mh80):
    on_axis = with_cell(mh80, T_flange_tcp=pose_from_xyzwpr([0.0, 0.0, 200.0, 0.0, 0.0, 0.0]))
    tp = curve(80)
    sel = select_poses(on_axis, tp, objective="stiffness", gamma=math.radians(20))
    assert any("J6 axis" in w and "min-rotation" in w for w in sel.warnings)
    np.testing.assert_allclose(sel.gamma, math.radians(20))
    check_poses(on_axis, tp, sel)


# ----------------------------------------------------------------------------- report, plot

def test_selection_summary_and_plot(mh80_offset, tmp_path):
    tp = curve(80, rapids=(0, 40), operation=(np.arange(80) >= 40).astype(int))
    sel = select_poses(mh80_offset, tp)
    s = selection_summary(sel, tp)
    assert s["objective"] == "stiffness"
    feed = tp.kind == MotionKind.FEED
    assert s["feed_stiffness_min_N_per_mm"] == pytest.approx(sel.H[feed].min() / 1e3)
    assert s["feed_stiffness_mean_N_per_mm"] == pytest.approx(sel.H[feed].mean() / 1e3)
    inside = np.arange(1, 80) != 40
    assert s["largest_joint_step_deg"] == pytest.approx(np.degrees(np.abs(np.diff(sel.q, axis=0))[inside].max()))
    assert sel.map_H.shape == (len(sel.map_index), 72)
    out = tmp_path / "gamma.png"
    fig = plot_gamma_map(sel, tp, out)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(fig.axes) == 3                                  # two operations + colour bar
