"""Repairs of a plan that fails its point-by-point check: the points around a failure solved again
at full resolution with the window's ends held, and a run planned again with wrapping joints held
in one turn (so that no chain winds them past their range).
"""

from __future__ import annotations

import itertools
from dataclasses import replace

import numpy as np

from robopp.errors import ReachError
from robopp.redundancy.dp import _MAX_SHIFT, _STIFFNESS, ROTATION_COST, SMOOTHNESS, _solve_run
from robopp.redundancy.problem import _evaluate, _Problem
from robopp.redundancy.turns import _fine, _in_one_turn
from robopp.robot.kinematics import wrap_angle


def _repair_window(sub, toolpath, move, i, a, gam_run, *, lam, mu, **kw) -> bool:
    """Solve the points around point i again at full resolution, the window's end points held.

    The window grows (4, 16, 64, 256, 1024 points each side, then the whole ``move`` =
    (start, stop)) until a chain through it keeps every pose feasible and every joint step,
    the window's edges included, within the bound. ``gam_run`` (γ of the points from ``a``
    on) is updated in place when one does; returns whether one did.
    """
    u, v = move
    for half in (4, 16, 64, 256, 1024, None):
        w0, w1 = (u, v) if half is None else (max(u, i - half), min(v, i + half + 1))
        if w1 - w0 >= 3:
            try:
                res = _solve_run(sub, toolpath, [(w0, w1)], 0, 1, 0.0, 0.0, refine=False,
                                 anchor=(float(gam_run[w0 - a]), float(gam_run[w1 - 1 - a])), lam=lam, mu=mu, **kw)
            except ReachError:          # a point of the window infeasible on this branch: not a window's fix
                return False
            if res is not None:
                trial = gam_run.copy()
                trial[w0 - a:w1 - a] = res.gamma
                e0, e1 = max(w0 - 1, a), min(w1 + 1, a + len(gam_run))
                q, ok, _, _ = _evaluate(sub, np.arange(e0, e1), trial[e0 - a:e1 - a, None], need_H=False)
                dq = np.diff(q[:, 0, 0], axis=0)
                dq[:, sub.wraps] = wrap_angle(dq[:, sub.wraps])
                if ok.all() and np.all(np.abs(dq) <= sub.pair_bound[e0:e1 - 1, None] + 1e-9):
                    gam_run[:] = trial
                    return True
        if (w0, w1) == (u, v):
            return False
    return False



def _held_in_one_turn(prob: _Problem, chosen: int, joints, toolpath, moves, k: int, end: int,
                      q0: np.ndarray, q_prev, spacing: float, angle: float, *, start_gamma, lam, mu, **kw):
    """Plan the moves [k, end) again with the wrapping ``joints`` kept in one turn, so that no
    chain can wind them past their range: about their values ``q0`` at the run's first point,
    else about the middle or either end of their range, on branch position ``chosen`` or
    another that lasts as long.

    Returns (run result, γ of its points, poses, failure, swings, branch position) of the first
    plan whose poses pass :func:`_fine` with no swing (rapids may still need via points), or None.
    """
    a, b = moves[k][0], moves[end - 1][1]
    centres = (q0, (prob.lo + prob.hi) / 2, prob.lo + np.pi, prob.hi - np.pi)
    for centre, branches in itertools.product(centres, (prob.branches[[chosen]], prob.branches)):
        held = _in_one_turn(replace(prob, branches=branches), centre, joints)
        try:
            retry = _solve_run(held, toolpath, moves, k, end, spacing, angle, refine=False,
                               prefer=0 if len(branches) == 1 else chosen, start_gamma=start_gamma, lam=lam, mu=mu,
                               **kw)
        except ReachError:
            continue
        if retry is None or retry.end != end:
            continue
        pos = int(np.flatnonzero(prob.branches == branches[retry.branch_pos])[0])
        gam_run = retry.gamma.copy()
        qm, failure, swings = _fine_repaired(replace(held, branches=prob.branches), pos, toolpath,
                                             moves[k:end], a, gam_run, q_prev, lam=lam, mu=mu, **kw)
        if _passes(failure) and not swings:
            return retry, gam_run, qm, failure, swings, pos
    return None



def _fine_repaired(prob: _Problem, pos: int, toolpath, moves, a: int, gam_run: np.ndarray, q_prev,
                   *, lam, mu, **kw):
    """:func:`_fine` on the run of ``moves`` (starting at point ``a``) on branch position ``pos``,
    repairing up to three times where γ interpolated between samples (or refined) breaks a limit
    or the step bound: the points around each failure are solved again on every point with the
    window's ends held, wider until it holds (:func:`_repair_window`); it stops early when no
    window could be repaired. ``gam_run`` is updated in place. Returns what :func:`_fine`
    returns for the last try.
    """
    b = moves[-1][1]
    sub = replace(prob, branches=prob.branches[[pos]])
    starts = np.array([u for u, _ in moves])
    qm, failure, swings = _fine(prob, a, b, gam_run, np.full(b - a, pos), q_prev)
    for _ in range(3):
        if failure is None or failure[0] not in ("pose", "step"):
            break
        bad = failure[1] if failure[0] == "pose" else a + failure[1]
        repaired = [_repair_window(sub, toolpath, moves[int(np.searchsorted(starts, i, side="right")) - 1],
                                   int(i), a, gam_run, lam=lam, mu=mu, **kw)
                    for i in bad[np.concatenate([[True], np.diff(bad) > 1])]]     # the first point of each stretch
        if not any(repaired):           # γ unchanged: the check would fail the same way again
            break
        qm, failure, swings = _fine(prob, a, b, gam_run, np.full(b - a, pos), q_prev)
    return qm, failure, swings


def _fewer_turns(prob: _Problem, chosen: int, toolpath, moves, k: int, end: int, spacing: float,
                 angle: float, q_prev, current, *, start_gamma, lam, mu, **kw):
    """Where the plan ``current`` of the moves [k, end) winds a wrapping joint past its range (a
    "turns" failure, or swings at rapids): its repairs on branch position ``chosen``
    (:func:`_unwound`); where they leave it winding, the first other branch position whose plan,
    with the same repairs, does not (a wrist that spins a whole turn in a rapid is often more than
    via points can keep on the line; ``current`` stands when none does). A stiffness plan still
    refused for winding a joint past its range is planned as min-rotation (:func:`_least_turning`).

    ``current`` and the return value: (run result, γ of its points, poses, failure, swings), and
    the return value the branch position last.
    """
    run = dict(start_gamma=start_gamma, lam=lam, mu=mu, **kw)
    out = _unwound(prob, chosen, toolpath, moves, k, end, spacing, angle, q_prev, current, **run)
    if not _winds(out[3], out[4]):
        return out
    other = _other_branch(prob, chosen, toolpath, moves, k, end, spacing, angle, q_prev, **run)
    if other is not None:
        return other
    if out[3] is not None and out[3][0] == "turns" and kw["objective"] in _STIFFNESS:
        least = _least_turning(prob, out[5], toolpath, moves, k, end, spacing, angle, q_prev, start_gamma=start_gamma,
                               **kw)
        if least is not None:
            least[0].wound = out[3][1]
            return least
    return out


def _other_branch(prob: _Problem, chosen: int, toolpath, moves, k: int, end: int, spacing: float, angle: float,
                  q_prev, *, start_gamma, lam, mu, **kw):
    """The moves [k, end) on the first other branch position than ``chosen`` whose plan, with the
    repairs of :func:`_unwound`, passes with no swing (rapids may still need via points): what
    :func:`_fewer_turns` returns, or None."""
    a = moves[k][0]
    for pos in (p for p in range(len(prob.branches)) if p != chosen):
        try:
            retry = _solve_run(replace(prob, branches=prob.branches[[pos]]), toolpath, moves, k, end, spacing, angle,
                               refine=False, start_gamma=start_gamma, lam=lam, mu=mu, **kw)
        except ReachError:              # a point infeasible on that branch, or no chain keeps its steps
            continue
        if retry is None or retry.end != end:
            continue
        gam_run = retry.gamma.copy()
        fine = _fine_repaired(prob, pos, toolpath, moves[k:end], a, gam_run, q_prev, lam=lam, mu=mu, **kw)
        other = _unwound(prob, pos, toolpath, moves, k, end, spacing, angle, q_prev, (retry, gam_run, *fine),
                         start_gamma=start_gamma, lam=lam, mu=mu, **kw)
        if _passes(other[3]) and not other[4]:
            return other
    return None


def _least_turning(prob: _Problem, chosen: int, toolpath, moves, k: int, end: int, spacing: float, angle: float,
                   q_prev, *, start_gamma, objective, gamma_step, max_shift, sample_dirs, **kw):
    """The moves [k, end) planned as ``"min-rotation"`` plans them (its objective and penalties, no
    bound on γ's step but the joint steps'), on branch position ``chosen`` when it lasts, with the
    repairs of :func:`_fewer_turns` for that objective: what it returns when its check passes (swings
    at rapids left to their via points, as for the objective ``"min-rotation"``), else None."""
    lam, mu = SMOOTHNESS[0], ROTATION_COST[0]
    least = dict(objective="min-rotation", gamma_step=None, max_shift=_MAX_SHIFT, sample_dirs=None, **kw)
    try:
        retry = _solve_run(prob, toolpath, moves, k, end, spacing, angle, refine=False, prefer=chosen,
                           start_gamma=start_gamma, lam=lam, mu=mu, **least)
    except ReachError:
        return None
    if retry is None or retry.end != end:
        return None
    pos, gam_run = retry.branch_pos, retry.gamma.copy()
    fine = _fine_repaired(prob, pos, toolpath, moves[k:end], moves[k][0], gam_run, q_prev, lam=lam, mu=mu, **least)
    out = _fewer_turns(prob, pos, toolpath, moves, k, end, spacing, angle, q_prev, (retry, gam_run, *fine),
                       start_gamma=start_gamma, lam=lam, mu=mu, **least)
    return out if _passes(out[3]) else None


def _passes(failure) -> bool:
    """Whether a plan's check passes (a rapid out of its corridor is left to its via points)."""
    return failure is None or failure[0] == "rapid"


def _winds(failure, swings) -> bool:
    """Whether a plan's check says it winds a wrapping joint past its range."""
    return (failure is not None and failure[0] == "turns") or bool(swings)


def _unwound(prob: _Problem, chosen: int, toolpath, moves, k: int, end: int, spacing: float,
             angle: float, q_prev, current, *, start_gamma, lam, mu, **kw):
    """Where the plan ``current`` of the moves [k, end) on branch position ``chosen`` winds a
    wrapping joint past its range (:func:`_winds`): plan them again with 10x the rotation
    penalties, kept when its check passes with fewer swings; where that does not do, with the
    joints held in one turn (:func:`_held_in_one_turn`). Arguments and return value as
    :func:`_fewer_turns`.
    """
    res, gam_run, qm, failure, swings = current
    a, b = moves[k][0], moves[end - 1][1]
    if _winds(failure, swings):
        sub = replace(prob, branches=prob.branches[[chosen]])
        retry = _solve_run(sub, toolpath, moves, k, end, spacing, angle, refine=False,
                           start_gamma=start_gamma, lam=10 * lam, mu=10 * mu, **kw)
        if retry is not None and retry.end == end:
            q_try, f_try, s_try = _fine(prob, a, b, retry.gamma, np.full(b - a, chosen), q_prev)
            if _passes(f_try) and (failure is not None or len(s_try) < len(swings)):
                res, gam_run, qm, failure, swings = retry, retry.gamma, q_try, f_try, s_try
    if _winds(failure, swings):
        joints = [j for _, j in swings] if failure is None or failure[0] != "turns" else [failure[1][0]]
        held = _held_in_one_turn(prob, chosen, joints, toolpath, moves, k, end, qm[0], q_prev,
                                 spacing, angle, start_gamma=start_gamma, lam=lam, mu=mu, **kw)
        if held is not None:
            res, gam_run, qm, failure, swings, chosen = held
    return res, gam_run, qm, failure, swings, chosen
