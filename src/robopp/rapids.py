"""Rapids that stay in their corridor: via points for joint moves that would leave it.

The controller runs a rapid as a joint move (MOVJ / ``J``): the joints interpolate linearly
and the TCP follows whatever curve that gives. :func:`add_via_points` takes the poses the
planner chose (:func:`robopp.redundancy.select_poses`) and, for every rapid whose joint move
would leave its corridor or dip below its lower end (:func:`robopp.limits.rapid_corridor`,
the same kernel ``robopp check`` applies), inserts via points on the straight segment — 1,
3, 7, … evenly spaced, tool axis and γ interpolated — until every piece stays inside. γ may
take whole extra turns along the rapid (the TCP stays on its line while the flange turns),
which is how a joint that must unwind a turn (J6 with an off-axis spindle) does so without
swinging the tool. A rapid that via points alone do not fix is tried with the wrist turned over
(J4 + 180°, J5 negated, J6 + 180°: the same TCP poses) from its end point to a later rapid; one
that nothing fixes (the arm changes configuration there, a joint must unwind a whole turn, or
the straight line leaves the reach) is refused with the rapid named.

The via points are rapids of their own (each a joint move), at the source line of the rapid
they belong to.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from robopp.errors import ReachError
from robopp.limits import DEFAULT_LIMITS, RAPID_SLACK, Limits
from robopp.toolpath import MotionKind, Toolpath

__all__ = ["add_via_points"]

#: Via points tried per rapid: 1, 3, 7, ... up to this many.
MAX_VIAS = 63
#: Rapids before and after tried as the ends of a stretch whose wrist is turned over (:func:`_flip_around`).
MAX_FLIP_RAPIDS = 8


def _outside(profile, q: np.ndarray, limits: Limits, kind: np.ndarray | None = None) -> np.ndarray:
    """(n - 1,) whether the joint move to each point of the chain q (from the one before) leaves
    its corridor, with the planner's slack (:data:`robopp.limits.RAPID_SLACK`); only the rapids
    of ``kind`` (n,) are swept (the feed moves are False), every move without it."""
    from robopp.checking import joint_sweeps

    if kind is None:
        kind = np.full(len(q), MotionKind.RAPID, dtype=np.int8)
    return joint_sweeps(profile, q, kind, limits=limits).excess[1:] + RAPID_SLACK > 0


def _vias(profile, toolpath: Toolpath, selection, i: int, k: int, turns: int, limits: Limits):
    """Joint values (k, 6) of k via points on the rapid to point i, γ turning ``turns`` extra
    whole turns; None when one is unreachable on the end point's branch or breaks a hard limit."""
    from robopp.redundancy import tcp_rotation
    from robopp.robot.cell import flange_poses
    from robopp.robot.kinematics import (elbow_singularity_measure, ik, within_limits, wrap_to_reference,
                                         wrist_singularity_measure)

    t = np.arange(1, k + 1) / (k + 1)
    p = (1 - t)[:, None] * toolpath.p[i - 1] + t[:, None] * toolpath.p[i]
    axis = (1 - t)[:, None] * toolpath.axis[i - 1] + t[:, None] * toolpath.axis[i]
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    g0, g1 = float(selection.gamma[i - 1]), float(selection.gamma[i])
    dg = (g1 - g0 + math.pi) % (2 * math.pi) - math.pi + 2 * math.pi * turns
    T = np.zeros((k, 4, 4))
    T[:, :3, :3], T[:, :3, 3], T[:, 3, 3] = tcp_rotation(-axis, g0 + t * dg), p, 1.0
    q_all, ok = ik(profile.kinematics, flange_poses(T, profile.T_base_workpiece, profile.T_flange_tcp))
    b = int(selection.branch[i])
    if not ok[:, b].all():
        return None
    # each via on the turn nearest the straight joint interpolation between the end points
    ref = (1 - t)[:, None] * selection.q[i - 1] + t[:, None] * selection.q[i]
    q = wrap_to_reference(q_all[:, b], ref, profile.q_min, profile.q_max)
    floor_w, floor_e = math.sin(limits.wrist_floor), math.sin(limits.elbow_floor)
    if not (within_limits(profile, q).all() and np.all(wrist_singularity_measure(profile.kinematics, q) >= floor_w)
            and np.all(elbow_singularity_measure(profile.kinematics, q) >= floor_e)):
        return None
    return q


def _fix(profile, toolpath, selection, i: int, limits: Limits):
    """Via joint values (k, 6) that keep every piece of the rapid to point i in its corridor, or None."""
    k = 1
    while k <= MAX_VIAS:
        for turns in (0, -1, 1, -2, 2):
            q = _vias(profile, toolpath, selection, i, k, turns, limits)
            if q is None:
                continue
            chain = np.concatenate([selection.q[i - 1:i], q, selection.q[i:i + 1]])
            if not _outside(profile, chain, limits).any():
                return q
        k = 2 * k + 1
    return None


def add_via_points(profile, toolpath: Toolpath, selection, limits: Limits = DEFAULT_LIMITS):
    """Insert via points into every rapid whose joint move leaves its corridor.

    Parameters
    ----------
    profile : Profile
        The robot and its cell (the one the poses were chosen for).
    toolpath : Toolpath
        The CL points the poses belong to.
    selection : PoseSelection
        The chosen poses (:func:`robopp.redundancy.select_poses`).
    limits : Limits
        The corridor and the hard limits the via points keep.

    Returns
    -------
    toolpath : Toolpath
        With the via points (kind RAPID, no feed, the rapid's source line and operation).
    selection : PoseSelection
        With their poses (γ interpolated, the end point's branch; H NaN: not cut there), and
        the stretches whose wrist was turned over.
    notes : list of str
        One sentence per rapid that got via points, and per stretch turned over.

    Raises
    ------
    ReachError
        A rapid that no via points keep in its corridor, named with the reason.
    """
    rapid = np.flatnonzero(np.asarray(toolpath.kind)[1:] == MotionKind.RAPID) + 1
    if not len(rapid):
        return toolpath, selection, []
    outside = np.concatenate([[False], _outside(profile, selection.q, limits, toolpath.kind)])
    failing = [int(i) for i in rapid if outside[i]]
    if not failing:
        return toolpath, selection, []
    inserts, flipped = {}, []
    for i in failing:
        if i in inserts or (flipped and not _outside(profile, selection.q[i - 1:i + 1], limits)[0]):
            continue                            # fixed by the wrist flip of a stretch before it
        q = _fix(profile, toolpath, selection, i, limits)
        if q is None and (found := _flip_around(profile, toolpath, selection, i, rapid, limits, set(inserts))) is not None:
            selection, fixes, stretch = found
            inserts.update(fixes)
            flipped.append(stretch)
            q = fixes.get(i)
            if q is None:
                continue
        if q is None:
            raise ReachError([i], _refusal(profile, toolpath, selection, i, limits))
        inserts[i] = q
    notes = _notes(toolpath, inserts) + [
        f"the wrist is turned over (J4 + 180°, J5 negated, J6 + 180°: the same TCP poses) from {toolpath.where(a)} "
        + (f"to {toolpath.where(b)}" if b < toolpath.n_points else "to the end")
        + ", so the rapids there stay on their lines" for a, b in flipped]
    if not inserts:                             # only wrist flips
        return toolpath, selection, notes
    return _insert(profile, toolpath, selection, inserts) + (notes,)


def _flip_around(profile, toolpath, selection, i: int, rapid: np.ndarray, limits: Limits, taken: set):
    """A stretch [a, b) around the rapid to point i (from a rapid or the start, to a rapid or the
    end; shortest first; none holding a rapid in ``taken``, whose via points are already chosen)
    whose poses, with the wrist turned over, keep that rapid and the stretch's end rapids on
    their lines (with via points where needed).

    Returns (selection with the stretch turned over, {rapid: via joint values}, (a, b)) or None.
    """
    n = toolpath.n_points
    starts = [i, *rapid[rapid < i][::-1][:MAX_FLIP_RAPIDS], 0]
    stops = [*rapid[rapid > i][:MAX_FLIP_RAPIDS], n]
    for a, b in sorted({(int(a), int(b)) for a in starts for b in stops}, key=lambda ab: ab[1] - ab[0]):
        if any(a <= j <= b for j in taken):
            continue
        other = _wrist_flipped(profile, selection, toolpath.kind, a, b)
        if other is None:
            continue
        fixes = {}
        for j in sorted(({a, i, b} | {int(r) for r in rapid if a < r < b}) - {0, n}):
            if _outside(profile, other.q[j - 1:j + 1], limits)[0]:
                fixes[j] = _fix(profile, toolpath, other, j, limits)
                if fixes[j] is None:
                    break
        else:
            return other, fixes, (a, b)
    return None


def _wrist_flipped(profile, selection, kind, a: int, b: int):
    """``selection`` with points [a, b) on the other wrist branch (the same TCP poses: J4 and J6
    turned by 180°, J5 negated, each on the turn nearest the pose before that lies in the
    limits); None when that breaks a joint limit or changes a joint step inside the stretch."""
    from robopp.robot.kinematics import within_limits, wrap_to_reference

    q = selection.q.copy()
    flip = q[a:b] + np.array([0.0, 0.0, 0.0, math.pi, 0.0, math.pi])
    flip[:, 4] = -flip[:, 4]
    ref = q[a - 1] if a > 0 else flip[0]
    for r in range(len(flip)):
        flip[r] = ref = wrap_to_reference(flip[r], ref, profile.q_min, profile.q_max)
    # the same joint steps along the cuts inside the stretch (no joint put on another turn mid-cut)
    cut = np.asarray(kind[a + 1:b]) == MotionKind.FEED
    changed = np.abs(np.abs(np.diff(flip, axis=0)) - np.abs(np.diff(q[a:b], axis=0)))[cut]
    if not within_limits(profile, flip).all() or changed.max(initial=0.0) > 1e-9:
        return None
    q[a:b] = flip
    branch = selection.branch.copy()
    branch[a:b] = branch[a:b] ^ 1
    return replace(selection, q=q, branch=branch)


def _refusal(profile, toolpath, selection, i, limits) -> str:
    """Why the rapid to point i cannot be kept in its corridor, in the user's words."""
    from robopp.checking import joint_sweeps

    sweeps = joint_sweeps(profile, selection.q[i - 1:i + 1], np.full(2, MotionKind.RAPID, dtype=np.int8),
                          limits=limits)
    head = (f"the rapid to {toolpath.where(i)} runs as a joint move that goes {1e3 * sweeps.sweep[1]:.1f} mm off "
            f"its straight line and {1e3 * sweeps.dip[1]:.1f} mm below its lower end (corridor "
            f"{1e3 * max(limits.sweep_limit, limits.sweep_ratio * sweeps.length[1]):.1f} mm, dip "
            f"{1e3 * limits.dip_limit:g} mm)")
    turned = np.flatnonzero(np.abs(selection.q[i] - selection.q[i - 1]) > math.radians(300.0))
    if selection.branch[i - 1] != selection.branch[i]:
        why = (f"the arm changes configuration there (IK branch {int(selection.branch[i - 1])} → "
               f"{int(selection.branch[i])}), which no point on the line avoids")
    elif len(turned):
        why = (f"{', '.join(f'J{j + 1}' for j in turned)} must unwind a whole turn there (the path winds "
               f"{'it' if len(turned) == 1 else 'them'} further than {'its' if len(turned) == 1 else 'their'} "
               f"range holds), which no point on the line avoids")
    else:
        why = "no via points on the straight line keep it inside (the line leaves the reach or a joint limit)"
    return (f"{head}: {why}; add a retract point on the way in the CAM system, move the part (--frame), "
            f"or allow more with --sweep-limit/--dip-limit")


def _insert(profile, toolpath: Toolpath, selection, inserts: dict):
    """Toolpath and PoseSelection with the via joint values ``inserts`` {point: (k, 6)} before their points."""
    from robopp.redundancy.problem import TcpPoses, tcp_rotation

    n = toolpath.n_points
    count = np.zeros(n, int)
    for i, q in inserts.items():
        count[i] = len(q)
    order = np.repeat(np.arange(n), count + 1)               # old index of each new row (vias take their point's)
    # (indexing by ``order`` makes new arrays: the via rows are written into them)
    is_via = np.zeros(len(order), bool)
    new_index = np.cumsum(count + 1) - 1                     # where each old point lands
    for i, q in inserts.items():
        is_via[new_index[i] - len(q):new_index[i]] = True
    via_q = np.concatenate([inserts[i] for i in sorted(inserts)])
    q = selection.q[order]
    q[is_via] = via_q
    # via poses: their position and axis on the segment, from the forward kinematics of their joints
    from robopp.robot.cell import tcp_poses

    T_via = np.linalg.inv(profile.T_base_workpiece) @ tcp_poses(profile.kinematics, via_q, profile.T_flange_tcp)
    p, axis = toolpath.p[order], toolpath.axis[order]
    p[is_via], axis[is_via] = T_via[:, :3, 3], -T_via[:, :3, 2]
    poses = selection.T_user_tcp
    given = np.zeros(len(order), bool)
    given[new_index[poses.given_rows]] = True          # rows given before keep their poses
    given |= is_via
    T_given = np.empty((int(given.sum()), 4, 4))
    T_given[is_via[given]] = T_via
    T_given[~is_via[given]] = poses.given
    T_user_tcp = TcpPoses(p, axis, poses.gamma[order], np.flatnonzero(given), T_given)
    kind = toolpath.kind[order]
    kind[is_via] = MotionKind.RAPID
    new_tp = Toolpath(p=p, axis=axis, kind=kind, feed=np.where(is_via, np.nan, toolpath.feed[order]),
                      source_line=toolpath.source_line[order], operation=toolpath.operation[order],
                      operations=toolpath.operations, source=toolpath.source)
    # γ of a via: the angle of its TCP x axis from the γ = 0 reference about its z axis
    R0 = tcp_rotation(T_via[:, :3, 2])
    x = T_via[:, :3, 0]
    gamma = selection.gamma[order]
    gamma[is_via] = np.arctan2(np.einsum("ni,ni->n", x, R0[:, :, 1]), np.einsum("ni,ni->n", x, R0[:, :, 0]))
    H = selection.H[order]
    H[is_via] = np.nan
    deviation = np.full(len(order), np.nan)
    if len(selection.rapid_deviation):
        deviation = selection.rapid_deviation[order]
    from robopp.checking import joint_sweeps

    # the sweeps of the joint moves that changed: the via points' and those of the rapids they split
    changed = is_via.copy()
    changed[new_index[list(inserts)]] = True
    deviation[changed] = joint_sweeps(profile, q, np.where(changed, MotionKind.RAPID, MotionKind.FEED)).sweep[changed]
    new_sel = replace(selection, q=q, gamma=gamma, branch=selection.branch[order], H=H, T_user_tcp=T_user_tcp,
                      feed_dir=selection.feed_dir[order], rapid_deviation=deviation,
                      map_index=new_index[selection.map_index] if len(selection.map_index) else selection.map_index)
    return new_tp, new_sel


def _notes(toolpath: Toolpath, inserts: dict) -> list[str]:
    """One sentence per rapid that got via points."""
    return [f"the rapid to {toolpath.where(i)} got {len(q)} via point(s) on its straight line: as one joint move it "
            f"would leave its corridor" for i, q in sorted(inserts.items())]
