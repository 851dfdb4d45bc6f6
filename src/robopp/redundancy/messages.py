"""Messages of the pose planner: why a point is infeasible (reach, a joint limit, a singularity),
what to do about it (``robopp place``, a larger robot), and the warnings for margins, turns of
J4/J6 and reconfigurations, each naming the point and its source line.
"""

from __future__ import annotations

import math

import numpy as np

from robopp.errors import ReachError, RobotppError, StepBoundError
from robopp.limits import DEFAULT_LIMITS, Limits
from robopp.redundancy.problem import (_evaluate, _flange_poses, _Problem, _singularity_angles,
                                       _wrist_distance)
from robopp.robot.cell import point_blocks, replaces
from robopp.robot.kinematics import elbow_singularity_measure, wrap_angle, wrist_singularity_measure
from robopp.toolpath import Toolpath


def _reason(prob: _Problem, i: int, gamma: float, branch_pos: int | None) -> tuple[float, str]:
    """Why the pose at point i, γ is infeasible: reach, a joint limit or a singularity margin.

    Returns (how far from feasible, sentence); branch_pos None: the allowed branch that is
    nearest to feasible (reach failures count as farthest).
    """
    q, _, _, _ = _evaluate(prob, np.array([i]), np.array([[gamma]]), need_H=False)
    q = q[0, 0]
    kin = prob.kin
    reasons = []
    for pos in (range(len(prob.branches)) if branch_pos is None else [branch_pos]):
        qb = q[pos]
        b = int(prob.branches[pos])
        tag = f" (IK branch {b})" if branch_pos is None else ""
        if np.any(np.isnan(qb)):
            T = _flange_poses(prob, np.array([i]), np.array([[gamma]]))[0, 0]
            dist, _ = _wrist_distance(kin, T, back=b >= 4)
            dist = float(dist)
            forearm = math.hypot(kin.a2, kin.c3)
            if dist > kin.c2 + forearm:
                text = (f"out of reach: wrist centre {1e3 * dist:.0f} mm from shoulder, reach "
                        f"{1e3 * (kin.c2 + forearm):.0f} mm")
            else:
                text = (f"out of reach: wrist centre {1e3 * dist:.0f} mm from shoulder, closer than "
                        f"{1e3 * abs(kin.c2 - forearm):.0f} mm")
            reasons.append((1e9 + dist, text + tag))
            continue
        worst = (0.0, "feasible")
        for j in range(6):
            v = qb[j]
            if prob.wraps[j]:
                v = prob.lo[j] + np.mod(v - prob.lo[j], 2 * np.pi)
            excess = max(prob.lo[j] - v, v - prob.hi[j], 0.0)
            if excess > worst[0]:
                worst = (excess, f"J{j + 1} = {math.degrees(v):.1f}° outside [{math.degrees(prob.lo[j]):.1f}°, "
                                     f"{math.degrees(prob.hi[j]):.1f}°]")
        wrist, elbow = (float(v[0]) for v in _singularity_angles(prob, qb[None]))
        for value, floor, what in (
                (wrist, prob.limits.wrist_floor, "wrist singularity: J4 and J6 axes {:.1f}° from parallel, "
                                                 "the least that runs is {:.1f}°"),
                (elbow, prob.limits.elbow_floor, "elbow singularity: arm {:.1f}° from stretched or folded, "
                                                 "the least that runs is {:.1f}°")):
            if value < floor and floor - value > worst[0]:
                worst = (floor - value, what.format(math.degrees(value), math.degrees(floor)))
        reasons.append((worst[0], worst[1] + tag))
    return min(reasons)



def _listing(toolpath: Toolpath, bad, noun: str = "points") -> str:
    """``"; 12 points in all: 20 (line 47), 21 (line 49), ..."``: the first five, for messages."""
    bad = [int(i) for i in bad]
    if len(bad) <= 1:
        return ""
    named = ", ".join(f"{i} (line {int(toolpath.source_line[i])})" for i in bad[:5])
    return f"; {len(bad)} {noun} in all: {named}" + (", …" if len(bad) > 5 else "")



def margin_incursions(kinematics, q_min, q_max, q: np.ndarray, limits: Limits = DEFAULT_LIMITS) -> dict:
    """Where poses pass inside the soft margins (joint limits, wrist, elbow).

    Parameters
    ----------
    kinematics : OPWParameters
        The arm (``Profile.kinematics``).
    q_min, q_max : array_like, shape (6,)
        Joint limits [rad].
    q : ndarray, shape (n, 6)
        Joint values [rad], URDF convention, on the turns the robot runs.
    limits : Limits
        The margins.

    Returns
    -------
    dict
        For ``"joint"``, ``"wrist"`` and ``"elbow"``: ``points`` (indices inside the margin),
        ``closest`` [rad] (smallest distance: from a joint limit, or the wrist/elbow angle from
        singular) and ``at`` (its index), ``margin`` [rad]; ``joint`` also ``joints`` (1-based,
        per point of ``points``).
    """
    q = np.asarray(q, float).reshape(-1, 6)
    q_min, q_max = np.asarray(q_min, float), np.asarray(q_max, float)

    def blocks():                                   # the (n, 6) distances a block at a time
        for rows in point_blocks(len(q)):
            yield (rows.start, np.minimum(q[rows] - q_min, q_max - q[rows]),
                   _from_singular(wrist_singularity_measure(kinematics, q[rows])),
                   _from_singular(elbow_singularity_measure(kinematics, q[rows])))

    return _incursions(blocks(), limits)


def incursions_of_measures(dist: np.ndarray, wrist_measure, elbow_measure, limits: Limits = DEFAULT_LIMITS) -> dict:
    """:func:`margin_incursions` from what a caller already has of the poses: each joint's distance
    from its nearer limit (n, 6) [rad] and the wrist and elbow singularity measures (n,) (0
    singular, 1 far; :mod:`robopp.robot.kinematics`)."""
    return _incursions([(0, dist, _from_singular(wrist_measure), _from_singular(elbow_measure))], limits)


def _from_singular(measure) -> np.ndarray:
    """Angle from singular [rad] (n,) of wrist or elbow singularity measures (n,)."""
    return np.arcsin(np.minimum(measure, 1.0)).reshape(-1)


class _Inside:
    """Where a measure passes inside its margin, over blocks of points in order: the points, and the
    smallest value and its point where ``np.argmin`` of the whole array finds it (the first of equal
    values, the first NaN)."""

    def __init__(self, margin: float):
        self.margin, self.points, self.closest, self.at = margin, [], math.inf, None

    def add(self, start: int, value: np.ndarray) -> np.ndarray:
        """The values (k,) of points ``start`` ... ``start + k - 1``; returns those inside (indices)."""
        inside = start + np.flatnonzero(value < self.margin)
        self.points.append(inside)
        if len(value):
            i = int(np.argmin(value))
            if self.at is None or replaces(value[i], self.closest, lowest=True):
                self.closest, self.at = float(value[i]), start + i
        return inside

    def found(self) -> dict:
        return {"points": np.concatenate(self.points) if self.points else np.zeros(0, dtype=np.intp),
                "closest": self.closest, "at": self.at, "margin": self.margin}


def _incursions(blocks, limits: Limits) -> dict:
    """:func:`margin_incursions` from blocks of points in order: (first point, each joint's distance
    [rad] (k, 6) from its nearer limit, wrist and elbow angles from singular [rad] (k,))."""
    joint, wrist, elbow = _Inside(limits.joint_margin), _Inside(limits.wrist_margin), _Inside(limits.elbow_margin)
    joints = []
    for start, dist, wrist_angle, elbow_angle in blocks:
        inside = joint.add(start, dist.min(axis=1))
        joints.append(np.argmin(dist, axis=1)[inside - start] + 1)
        wrist.add(start, wrist_angle)
        elbow.add(start, elbow_angle)
    out = {"joint": joint.found(), "wrist": wrist.found(), "elbow": elbow.found()}
    out["joint"]["joints"] = np.concatenate(joints) if joints else np.zeros(0, dtype=np.intp)
    return out



def _margin_warnings(prob: _Problem, toolpath: Toolpath, q: np.ndarray) -> list[str]:
    """One warning per soft margin the path passes inside, naming the points and the closest."""
    found = margin_incursions(prob.kin, prob.lo, prob.hi, q, prob.limits)
    what = {"joint": "a joint within {m:.1f}° of its limit", "wrist": "the wrist within {m:.1f}° of singular",
            "elbow": "the elbow within {m:.1f}° of stretched or folded"}
    out = []
    for name, info in found.items():
        pts = info["points"]
        if not len(pts):
            continue
        i = int(info["at"])
        joint = f" (J{int(info['joints'][np.searchsorted(pts, i)])})" if name == "joint" else ""
        out.append(f"{len(pts)} points pass with {what[name].format(m=math.degrees(info['margin']))}; closest "
                   f"{math.degrees(info['closest']):.1f}°{joint} at {toolpath.where(i)}: the timing slows the "
                   f"motion where the joints bind" + _listing(toolpath, pts))
    return out



def _no_gamma_error(prob, toolpath, bad, grid) -> ReachError:
    """No γ at some points: the nearest reason in the user's words and what to do about it."""
    i = int(bad[0])
    excess, text, g = min(_reason(prob, i, float(gg), None) + (gg,) for gg in grid)
    more = _listing(toolpath, bad)
    place = f"`robopp place {_short(toolpath.source)} --robot {prob.robot}` finds a workpiece frame where it fits"
    head = ""
    if excess >= 1e9:                                   # out of reach on every branch and γ
        arm = prob.kin.c2 + math.hypot(prob.kin.a2, prob.kin.c3)
        dist = excess - 1e9
        if dist > arm:
            larger = _larger_robots(dist, prob.robot)
            head = (f"the part is {1e3 * (dist - arm):.0f} mm beyond the reach of {prob.robot} at "
                    f"{toolpath.where(i)}; {place}" + (f", or use a larger robot ({', '.join(larger)})" if larger else "")
                    + ". ")
        else:
            head = f"the part is too close to the robot's shoulder at {toolpath.where(i)}; {place}. "
    elif "singularity" in text:
        head = (f"the wrist or elbow would flip (pass a singularity) at {toolpath.where(i)} for every γ; "
                f"{place}. ")
    else:
        head = f"a joint limit is in the way at {toolpath.where(i)} for every γ; {place}. "
    return ReachError(bad, f"{head}{toolpath.where(i)}: no γ (grid of {len(grid)}) is feasible in any allowed IK "
                           f"branch; nearest at γ = {math.degrees(wrap_angle(g)):.0f}°: {text}{more}")



def _short(source: str) -> str:
    """The file name of a source for a command line (``PART`` for stdin)."""
    name = str(source).replace("\\", "/").rsplit("/", 1)[-1]
    return name if name and not name.startswith("<") else "PART"



def _larger_robots(dist: float, robot: str) -> list[str]:
    """Registered robots whose wrist-centre reach [m] exceeds ``dist``, smallest first."""
    from robopp.robot.profile import list_profiles, load_profile

    found = []
    for name in list_profiles():
        if name == robot:
            continue
        try:
            k = load_profile(name).kinematics
        except (RobotppError, ImportError, AttributeError, OSError, ValueError):
            continue                    # a profile (or plugin) that does not load is not suggested
        arm = k.c2 + math.hypot(k.a2, k.c3)
        if arm > dist:
            found.append((arm, name))
    return [name for _, name in sorted(found)]



def _fine_error(prob, toolpath, a, qm, failure, gam, bpos, objective) -> ReachError:
    kind, what = failure
    if kind == "pose":
        i = int(what[0])
        _, text = _reason(prob, i, float(gam[i]), int(bpos[i]))
        return ReachError(what, (
            f"{toolpath.where(i)}: {text} at γ = {math.degrees(wrap_angle(gam[i])):.1f}°, "
            f"IK branch {int(prob.branches[bpos[i]])} (objective {objective})" + _listing(toolpath, what)))
    if kind == "turns":
        return ReachError([a], f"{toolpath.where(a)}: {what[1]}")
    w = int(what[0])
    d = np.abs(qm[w] - qm[w - 1])
    j = int(np.argmax(d))
    i = a + w
    return StepBoundError(a + what, (
        f"{toolpath.where(i)}: J{j + 1} moves {math.degrees(d[j]):.1f}° from the point before, more than "
        f"the {math.degrees(prob.pair_bound[i - 1]):.1f}° allowed (max_joint_step per point, per mm of "
        f"path beyond 1 mm; objective {objective})"
        + _listing(toolpath, a + what, "such steps")))



def _operation_name(toolpath: Toolpath, i: int) -> str:
    op = int(toolpath.operation[i])
    return toolpath.operations[op].name if op < len(toolpath.operations) else str(op)



def _death_reason(prob, toolpath, death, pos, grid) -> str:
    """Why the chains of branch position ``pos`` end at ``death`` = (point, some γ feasible there)."""
    i, feasible = death
    b = int(prob.branches[pos])
    if not feasible:
        _, text = min(_reason(prob, i, float(g), pos) for g in grid)
        return f"{toolpath.where(i)} is not reachable on IK branch {b} at any γ (nearest: {text})"
    return (f"no γ on IK branch {b} links {toolpath.where(i)} to the path before within the joint-step bound"
            + (" and the rapid corridor" if prob.rapid[i] else ""))



def _swing_warnings(prob, toolpath, qm, a, swings) -> list[str]:
    """Warnings for the rapids where a wrapping joint changes turn (qm: poses from point a on)."""
    out = []
    for i, j in swings:
        turn = math.degrees(qm[i - a, j] - qm[i - a - 1, j])
        out.append(f"J{j + 1} turns by {turn:.0f}° at the rapid to {toolpath.where(i)}: the path winds J{j + 1} "
                   f"further than its range [{math.degrees(prob.lo[j]):.0f}°, {math.degrees(prob.hi[j]):.0f}°] "
                   f"(less the joint margin) holds on one turn")
    return out



def _reconfiguration(prob, toolpath, a, q_before, q_after, old_pos, new_pos, gammas, why) -> str:
    """Warning for a rapid where the robot changes branch or γ is not linked: where, why, how far."""
    dq = np.degrees(np.abs(q_after - q_before))
    j = int(np.argmax(dq))
    if old_pos != new_pos:
        head = (f"IK branch {int(prob.branches[old_pos])} → {int(prob.branches[new_pos])} at the rapid to "
                f"{toolpath.where(a)}")
    else:
        head = (f"the arm reconfigures at the rapid to {toolpath.where(a)} (γ {math.degrees(wrap_angle(gammas[0])):.0f}° "
                f"→ {math.degrees(wrap_angle(gammas[1])):.0f}°, IK branch {int(prob.branches[new_pos])})")
    return f"{head}: {why}; the joint move there turns J{j + 1} by {dq[j]:.0f}°"



def _fixed_text(gamma: np.ndarray) -> str:
    """``γ = 30.0°``, or ``the given γ`` when it differs between the points (radians in)."""
    return f"γ = {math.degrees(gamma[0]):.1f}°" if np.ptp(gamma) < 1e-12 else "the given γ"


def _least_turning_warning(toolpath: Toolpath, a: int, b: int, wound: tuple) -> str:
    """Warning for the points [a, b) planned as min-rotation: ``wound`` (joint, sentence) says how
    the stiffest γ winds a joint past its range there."""
    return (f"{toolpath.where(a)} to {toolpath.where(b - 1)}: the stiffest γ winds J{wound[0] + 1} past its range "
            f"whichever way it is planned ({wound[1]}); used min-rotation there")


def _flat_warning(toolpath: Toolpath, flat_runs) -> str:
    """Warning for the runs [a, b) where γ does not change the arm's pose (H the same for every γ)."""
    pts = sum(b - a for a, b in flat_runs)
    return (f"γ does not change the arm's pose on {pts} points (first at {toolpath.where(flat_runs[0][0])}): "
            f"the tool axis lies on the J6 axis, so the feed-direction stiffness is the same for every γ; "
            f"used min-rotation there")
