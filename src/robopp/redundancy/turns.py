"""Turns of the wrapping joints and the point-by-point check of a plan.

Joints with 420° of range or more (J4 and J6, J3 of the MH80) may run at ``q ± 2π``: their
values are unwrapped along a run and shifted by whole turns into the limits, nearest the pose
before, changing turn only at a rapid. :func:`_fine` checks a plan at every point: the hard
limits, the turns, the joint-step bound and the rapids' joint moves against their corridor.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from robopp.redundancy.problem import _evaluate, _Problem, _rapid_excess
from robopp.robot.cell import point_blocks


def _resolve_turns(prob: _Problem, q: np.ndarray, q_prev: np.ndarray, blocks=None):
    """Unwrap wrapping joints along a run and shift them by whole turns into the limits.

    ``blocks``: indices (into q) where the run may change turn, i.e. its rapids; where the
    run winds a joint further than its range on one turn, it is split at the first of them
    that lets the pieces fit (greedily, longest pieces first), nearest the pose before.

    Returns (q, problem, swings): q the given array, changed in place (a whole path's poses are not
    copied); problem None or (joint, sentence) (a stretch between two blocks that fits on no turn);
    swings a list of (index, joint) where the turn changes.
    """
    cuts = np.union1d([0, len(q)], [] if blocks is None else blocks).astype(int)
    swings = []
    for j in np.flatnonzero(prob.wraps):
        u = _unwrap(q[:, j])

        def turns(lo_u, hi_u):
            return np.arange(math.ceil((prob.lo[j] - lo_u) / (2 * np.pi) - 1e-12),
                             math.floor((prob.hi[j] - hi_u) / (2 * np.pi) + 1e-12) + 1)

        pieces, start, lo_u, hi_u = [], 0, np.inf, -np.inf
        for c0, c1 in zip(cuts[:-1], cuts[1:]):
            lo_b, hi_b = u[c0:c1].min(), u[c0:c1].max()
            if len(turns(min(lo_u, lo_b), max(hi_u, hi_b))):
                lo_u, hi_u = min(lo_u, lo_b), max(hi_u, hi_b)
                continue
            if c0 == start or not len(turns(lo_b, hi_b)):
                return q, (int(j), f"J{j + 1} winds from {math.degrees(lo_b):.0f}° to {math.degrees(hi_b):.0f}° "
                                   f"(mod 360°) along the move: no whole turn puts that inside "
                                   f"[{math.degrees(prob.lo[j]):.0f}°, {math.degrees(prob.hi[j]):.0f}°]"), swings
            pieces.append((start, c0, lo_u, hi_u))
            start, lo_u, hi_u = c0, lo_b, hi_b
        pieces.append((start, len(q), lo_u, hi_u))
        ref = q_prev[j]
        for p0, p1, lo_u, hi_u in pieces:
            options = turns(lo_u, hi_u)
            best = options[np.argmin(np.abs(u[p0] + 2 * np.pi * options - ref))]
            q[p0:p1, j] = u[p0:p1] + 2 * np.pi * best
            ref = q[p1 - 1, j]
            if p0 > 0:
                swings.append((p0, int(j)))
    return q, None, swings



def _unwrap(x: np.ndarray) -> np.ndarray:
    """``np.unwrap(x)`` [rad] of a 1-D array, the same numbers, a block of steps at a time (numpy's holds
    six arrays of the path's length): the running sum of the corrections goes on from block to block."""
    u = np.array(x, dtype=float)
    total = None
    for steps in point_blocks(len(x) - 1):
        step = np.diff(x[steps.start:steps.stop + 1])
        wrapped = np.mod(step + np.pi, 2 * np.pi) - np.pi           # the step, in [-pi, pi)
        np.copyto(wrapped, np.pi, where=(wrapped == -np.pi) & (step > 0))
        correction = wrapped - step
        np.copyto(correction, 0, where=np.abs(step) < np.pi)
        if total is not None:
            correction[0] += total[-1]                              # one sum in order along the whole path
        total = np.cumsum(correction)
        u[steps.start + 1:steps.stop + 1] += total
    return u



def _in_one_turn(prob: _Problem, q0: np.ndarray, joints) -> _Problem:
    """``prob`` with the wrapping ``joints`` kept in the 360° window about their values ``q0`` [rad]
    (moved inside the limits): a path can then not wind them further than one turn."""
    held = np.zeros(6, bool)
    held[list(joints)] = True
    held &= prob.wraps
    centre = prob.window_centre.copy()
    centre[held] = np.clip(q0[held], prob.lo[held] + np.pi, prob.hi[held] - np.pi)
    return replace(prob, wraps=prob.wraps & ~held, windowed=prob.windowed | held, window_centre=centre)



def _step_violations(q: np.ndarray, bound: np.ndarray) -> np.ndarray:
    """Indices k (into the move) where some joint changes by more than bound[k-1] from k-1 to k (a
    block of steps at a time: bounded memory)."""
    if len(q) < 2:
        return np.zeros(0, dtype=int)
    return np.concatenate([
        np.flatnonzero(np.any(np.abs(np.diff(q[steps.start:steps.stop + 1], axis=0)) > bound[steps, None] + 1e-9,
                              axis=1)) + steps.start + 1
        for steps in point_blocks(len(q) - 1)])



def _fine(prob, a, b, gamma, bpos, q_prev, poses=None):
    """Poses at every point of the run [a, b) for γ (n_run,) and branch positions (n_run,).

    ``poses``: (q (n_run, 6), ok (n_run,)) of :func:`robopp.redundancy.problem._evaluate` at those γ
    and branches, when the caller has them (the same values: they are not computed again); their q
    becomes the returned q (turned in place).

    Returns (q (n_run, 6) on the turns the robot runs, failure, swings) with failure None or
    one of ("pose", bad point indices), ("turns", (joint, sentence)), ("step", run-relative indices),
    ("rapid", point indices of rapids inside the run whose joint move leaves the corridor);
    swings: (point index, joint) of rapids where a wrapping joint must change turn.
    """
    if poses is None:
        used, column = np.unique(bpos, return_inverse=True)     # only the branches the run is on
        q, ok, _, _ = _evaluate(replace(prob, branches=prob.branches[used]), np.arange(a, b), gamma[:, None],
                                need_H=False)
        r = np.arange(b - a)
        poses = q[r, 0, column], ok[r, 0, column]
    qm, okm = poses
    if not okm.all():
        return qm, ("pose", a + np.flatnonzero(~okm)), []
    qm, problem, swings = _resolve_turns(prob, qm, q_prev, np.flatnonzero(prob.rapid[a:b]))
    swings = [(a + i, j) for i, j in swings]
    if problem is not None:
        return qm, ("turns", problem), swings
    swung = {w for w, _ in swings}                          # a change of turn is a swing by design (warned)
    jumps = np.array([w for w in _step_violations(qm, prob.pair_bound[a:b - 1]) if a + w not in swung], dtype=int)
    if len(jumps):
        return qm, ("step", jumps), swings
    rapids = np.array([i for i in a + 1 + np.flatnonzero(prob.rapid[a + 1:b]) if i not in swung], dtype=int)
    if len(rapids):
        bad = rapids[_rapid_excess(prob, rapids, qm[rapids - a - 1], qm[rapids - a] - qm[rapids - a - 1])[0] > 0]
        if len(bad):
            return qm, ("rapid", bad), swings
    return qm, None, swings
