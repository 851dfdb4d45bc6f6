"""Where the TCP goes during each joint move (MOVJ / ``J`` / ``PTP``), sampled in joint space.

The corridor it must stay in is :func:`robopp.limits.rapid_corridor`, the one kernel the
planner's rapid repair applies too (:mod:`robopp.rapids`). Lengths [m], angles [rad].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robopp.limits import DEFAULT_LIMITS, RAPID_SAMPLES, Limits, rapid_corridor
from robopp.toolpath import MotionKind

__all__ = ["JointSweeps", "joint_sweeps", "MAX_SWEEP_POSES"]

#: Sample poses put through the forward kinematics in one call: the intermediate arrays (about
#: 0.55 KB a sample, ~110 MB a call) stay bounded whatever the number of joint moves.
MAX_SWEEP_POSES = 200_000


@dataclass(frozen=True, slots=True)
class JointSweeps:
    """Where the TCP goes during each joint-interpolated move (MOVJ / ``J``).

    Every array has one entry per point: the move ending at that point. Entries of feed
    moves and of the first point (a joint move from wherever the robot stands) are NaN.

    Attributes
    ----------
    sweep : ndarray, shape (n,)
        Largest distance of the TCP from the straight segment between the move's end points [m].
    dip : ndarray, shape (n,)
        How far the TCP goes below the lower end point along the tool axis [m] (>= 0), as
        :func:`robopp.limits.rapid_corridor` measures it.
    length : ndarray, shape (n,)
        Length of that segment [m].
    excess : ndarray, shape (n,)
        :func:`robopp.limits.rapid_corridor`'s excess [m] (> 0: outside the corridor).
    step : ndarray, shape (n,)
        Largest joint change over the move [rad], controller joint values.
    step_joint : ndarray, shape (n,), int
        Which joint (0-based) that is.
    """

    sweep: np.ndarray
    dip: np.ndarray
    length: np.ndarray
    excess: np.ndarray
    step: np.ndarray
    step_joint: np.ndarray


def joint_sweeps(profile, q: np.ndarray, kind: np.ndarray, *, limits: Limits = DEFAULT_LIMITS) -> JointSweeps:
    """Sample each joint move in joint space and measure how far the TCP leaves its corridor.

    The controller interpolates a MOVJ / ``J`` move linearly in its own joint values (Fanuc:
    J3 from the horizontal, see :mod:`robopp.robot.conventions`), so the samples
    (:data:`robopp.limits.RAPID_SAMPLES` intervals, as the planner takes them) are taken there,
    turned back to URDF values and put through the forward kinematics with the profile's TCP
    (:func:`robopp.robot.cell.tcp_poses`), all moves in whole-array calls of at most
    :data:`MAX_SWEEP_POSES` samples; "down" is along the mean tool axis of the end points,
    towards the work.

    Parameters
    ----------
    profile : Profile
        The robot with its cell (user frame, TCP).
    q : ndarray, shape (n, 6)
        Joint values [rad], URDF convention, in execution order.
    kind : ndarray, shape (n,)
        MotionKind of the move ending at each point (RAPID = joint move).
    limits : Limits
        The corridor (:func:`robopp.limits.rapid_corridor`).

    Returns
    -------
    JointSweeps
    """
    from robopp.robot.conventions import controller_from_joints

    n = len(q)
    out = {name: np.full(n, np.nan) for name in ("sweep", "dip", "length", "excess", "step")}
    step_joint = np.zeros(n, int)
    moves = np.flatnonzero(np.asarray(kind)[1:] != MotionKind.FEED) + 1 if n > 1 else np.zeros(0, int)
    if len(moves):
        a, b = controller_from_joints(profile, q[moves - 1]), controller_from_joints(profile, q[moves])   # (m, 6)
        per_call = max(1, MAX_SWEEP_POSES // (RAPID_SAMPLES + 1))
        for start in range(0, len(moves), per_call):
            chunk = slice(start, start + per_call)
            at = moves[chunk]
            out["excess"][at], out["sweep"][at], out["dip"][at], out["length"][at] = _corridor(
                profile, a[chunk], b[chunk], limits)
        change = np.abs(b - a)
        out["step"][moves] = change.max(axis=1)
        step_joint[moves] = np.argmax(change, axis=1)
    return JointSweeps(step_joint=step_joint, **out)


def _corridor(profile, a: np.ndarray, b: np.ndarray, limits: Limits):
    """:func:`robopp.limits.rapid_corridor` (excess, sweep, dip, length) of the joint moves from
    controller joint values a (m, 6) to b (m, 6) [rad], sampled linearly between them."""
    from robopp.robot.cell import tcp_poses
    from robopp.robot.conventions import joints_from_controller

    s = np.linspace(0.0, 1.0, RAPID_SAMPLES + 1)[None, :, None]
    samples = joints_from_controller(profile, a[:, None, :] + s * (b - a)[:, None, :]).reshape(-1, 6)
    T = tcp_poses(profile.kinematics, samples, profile.T_flange_tcp).reshape(len(a), RAPID_SAMPLES + 1, 4, 4)
    up = -(T[:, 0, :3, 2] + T[:, -1, :3, 2])
    up /= np.maximum(np.linalg.norm(up, axis=1, keepdims=True), 1e-12)
    return rapid_corridor(T[:, :, :3, 3], up, limits)
