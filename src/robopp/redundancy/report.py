"""What the planner reports: :func:`pose_table` (every pose of some points on a γ grid, the kernel
:mod:`robopp.placement` judges a cell with) and :func:`selection_summary` (the report fields of a
plan, docs/file-formats.md).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from robopp.limits import DEFAULT_LIMITS, Limits, step_bound
from robopp.redundancy.plan import PoseSelection
from robopp.redundancy.problem import _evaluate, _flange_poses, _make_problem, _wrist_distance, feed_directions
from robopp.robot.cell import point_blocks
from robopp.toolpath import MotionKind, Toolpath


def pose_table(profile, toolpath: Toolpath, points, *, n_gamma: int = 24, limits: Limits | None = None,
               stiff_dir=None, branches=None):
    """Every pose of some CL points on a γ grid: the kernel :mod:`robopp.placement` judges a cell with.

    Parameters
    ----------
    points : array_like of int, shape (m,)
        Point indices; the feed directions are those of the whole ``toolpath``.
    n_gamma : int
        γ values over one turn (24: 15°).

    Returns
    -------
    feasible : ndarray, shape (m, n_gamma, B), bool
        Inside the hard limits (joint ranges, singularity floors) on each allowed branch.
    clear : ndarray, shape (m, n_gamma, B), bool
        Feasible and clear of every soft margin (joint limits, wrist, elbow).
    H : ndarray, shape (m, n_gamma, B)
        Feed-direction stiffness [N/m]; NaN where not feasible.
    reach : ndarray, shape (m,)
        Reach margin [m]: the arm's reach less the distance of the wrist centre from the shoulder,
        the best over γ and the branches (negative: out of reach by that much).
    """
    lim = DEFAULT_LIMITS if limits is None else limits
    idx = np.asarray(points, dtype=int)
    feed = feed_directions(toolpath) if stiff_dir is None else np.broadcast_to(
        np.asarray(stiff_dir, float) / np.linalg.norm(stiff_dir), (toolpath.n_points, 3))
    sub = replace(toolpath, p=toolpath.p[idx], axis=toolpath.axis[idx], kind=np.full(len(idx), MotionKind.FEED),
                  feed=toolpath.feed[idx], source_line=toolpath.source_line[idx],
                  operation=toolpath.operation[idx])
    prob = _make_problem(profile, sub, feed[idx], lim, branches)
    grid = np.arange(n_gamma) * (2 * np.pi / n_gamma)
    m = len(idx)
    q, ok, H, cost = _evaluate(prob, np.arange(m), np.broadcast_to(grid, (m, n_gamma)), need_H=True)
    T = _flange_poses(prob, np.arange(m), np.broadcast_to(grid, (m, n_gamma)))
    reach = np.full(m, -np.inf)
    for b in prob.branches:
        dist, arm = _wrist_distance(prob.kin, T, back=b >= 4)
        reach = np.maximum(reach, np.max(arm - dist, axis=1))
    return ok, ok & (cost <= 0.0), H, reach



def selection_summary(selection: PoseSelection, toolpath: Toolpath) -> dict:
    """Report fields (docs/file-formats.md, Reports): objective, feed-direction stiffness, largest joint step.

    Returns
    -------
    dict
        ``objective``; ``feed_stiffness_min_N_per_mm``, ``feed_stiffness_mean_N_per_mm`` over
        the feed points (all points when there are none); ``largest_joint_step_deg`` between
        neighbours of a move (rapids excluded) and ``largest_joint_step_joint`` (1-based, or
        None); ``largest_rapid_joint_change_deg``, the largest change of a joint over a rapid
        (a joint move; None without rapids); ``largest_rapid_deviation_mm``, the largest
        distance of the TCP from a rapid's straight segment during its joint move (None
        without rapids); ``gamma_range_deg`` (min, max of γ); ``branches`` used;
        ``largest_joint_step_bound_ratio``, the largest joint step of a cut over its bound
        (:func:`robopp.limits.step_bound`, <= 1).
    """
    kind = np.asarray(toolpath.kind)
    feed = kind == MotionKind.FEED
    Hs = selection.H[feed] if feed.any() else selection.H[np.isfinite(selection.H)]
    q = selection.q
    step = np.empty(max(len(q) - 1, 0))         # largest joint change [rad] of each step, a block at a time
    for steps in point_blocks(len(step)):
        step[steps] = np.abs(np.diff(q[steps.start:steps.stop + 1], axis=0)).max(axis=1)
    inside = kind[1:] != MotionKind.RAPID
    largest, joint, ratio = 0.0, None, 0.0
    if inside.any():                            # (no masked copies of the whole path's steps)
        k = int(np.argmax(np.where(inside, step, -np.inf)))     # the first step with the largest change
        largest, joint = float(np.degrees(step[k])), int(np.argmax(np.abs(q[k + 1] - q[k]))) + 1
        over = step_bound(toolpath.p, toolpath.axis, selection.limits)     # each step over its bound
        np.divide(step, over, out=over)
        ratio = float(np.max(over, where=inside, initial=-np.inf))
    rapid = np.flatnonzero(kind[1:] == MotionKind.RAPID)
    dev = selection.rapid_deviation[rapid + 1] if len(selection.rapid_deviation) else np.zeros(0)
    return {
        "objective": selection.objective,
        "feed_stiffness_min_N_per_mm": float(Hs.min() / 1e3) if len(Hs) else None,
        "feed_stiffness_mean_N_per_mm": float(Hs.mean() / 1e3) if len(Hs) else None,
        "largest_joint_step_deg": largest,
        "largest_joint_step_joint": joint,
        "largest_joint_step_bound_ratio": ratio,
        "largest_rapid_joint_change_deg": float(np.degrees(step[rapid].max())) if len(rapid) else None,
        "largest_rapid_deviation_mm": float(1e3 * np.nanmax(dev)) if np.isfinite(dev).any() else None,
        "gamma_range_deg": [float(np.degrees(selection.gamma.min())), float(np.degrees(selection.gamma.max()))]
        if len(selection.gamma) else None,
        "branches": sorted(int(b) for b in np.unique(selection.branch)),
    }
