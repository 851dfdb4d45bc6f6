"""Replay of the emitted speeds the way the controller runs them (:func:`replay_speeds`).

A FEED move runs on the straight TCP chord at the constant speed it was given, so it lasts
``max(chord, MIN_CHORD) / speed`` (:func:`~robopp.timing.feed_duration`); a move written by
its duration (Fanuc ``sec`` / ``msec``) lasts that long, and one written by the TCP's
angular speed (Yaskawa ``VR=``) lasts the rotation angle of the TCP frame between its two
positions (:func:`rotation_angle`) over that speed. A RAPID move runs every joint on a
trapezoidal profile at ``fraction * dq_max`` with the profile's acceleration, synchronised
to the slowest joint (the model behind :func:`~robopp.timing.joint_speed_fraction`). Joint
speeds of a feed move are the mean over the move, ``|Δq| / duration`` (for dense CL points
the speed varies little along a move). A move that cannot run (a feed move without a positive
speed or duration, or joints that move in no time) makes the cycle time infinite.

The replay gives the whole program's figures and those of every move (:class:`Replay`), for
the timing's own check and for ``robopp check`` (:mod:`robopp.checking.replay`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..toolpath import MotionKind
from ._motion import feed_duration

__all__ = ["Replay", "replay_motion", "replay_speeds", "rotation_angle", "tcp_chords_and_angles", "tcp_moves",
           "POSE_BLOCK"]

#: Configurations whose TCP poses :func:`tcp_moves` takes at once: the forward kinematics of a
#: stack holds ~1 KB of intermediate arrays a point, so a block of them holds ~16 MB, whatever
#: the length of the program.
POSE_BLOCK = 1 << 14


def rotation_angle(R_a, R_b) -> np.ndarray:
    """Angle [rad] of the rotation from each frame of ``R_a`` to the one of ``R_b`` (..., 3, 3).

    ``2 asin(||R_a - R_b||_F / (2 sqrt 2))``, accurate for small angles too; the same in any
    fixed frame and for any fixed tool offset (``R C`` for a constant ``C``).
    """
    d = np.linalg.norm(np.asarray(R_a, dtype=float) - np.asarray(R_b, dtype=float), axis=(-2, -1))
    return 2.0 * np.arcsin(np.clip(d / (2.0 * np.sqrt(2.0)), 0.0, 1.0))


def tcp_chords_and_angles(T_tcp, turns=None) -> tuple[np.ndarray, np.ndarray]:
    """(n,) chord [m] and rotation angle [rad] (:func:`rotation_angle`) of the TCP over the move ending
    at each point of the poses ``T_tcp`` (n, 4, 4) [m] (0 for point 0), in their frame; ``turns``
    (n,) bool: the moves whose angle is wanted (the others 0), default all."""
    T = np.asarray(T_tcp, dtype=float)
    chord, angle = np.zeros(len(T)), np.zeros(len(T))
    if len(T) > 1:
        chord[1:] = np.linalg.norm(np.diff(T[:, :3, 3], axis=0), axis=1)
        if turns is None:
            angle[1:] = rotation_angle(T[:-1, :3, :3], T[1:, :3, :3])
        else:
            at = np.flatnonzero(np.asarray(turns, dtype=bool)[1:]) + 1
            angle[at] = rotation_angle(T[at - 1, :3, :3], T[at, :3, :3])
    return chord, angle


def tcp_moves(kinematics, q, T_flange_tcp, *, angles: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
    """:func:`tcp_chords_and_angles` of the TCP poses of ``q`` (n, 6) [rad] in the robot base frame
    (``fk(q) @ T_flange_tcp``), the poses taken :data:`POSE_BLOCK` at a time (each block from the
    last point of the one before: the same numbers as of all the poses at once, in bounded memory).
    ``angles`` False: the chords alone (angle None)."""
    from ..robot.cell import tcp_poses

    q = np.asarray(q, dtype=float).reshape(-1, 6)
    n = len(q)
    chord, angle = np.zeros(n), np.zeros(n) if angles else None
    for start in range(0, n - 1, POSE_BLOCK):
        stop = min(start + POSE_BLOCK + 1, n)
        T = tcp_poses(kinematics, q[start:stop], T_flange_tcp)
        chord[start + 1:stop] = np.linalg.norm(np.diff(T[:, :3, 3], axis=0), axis=1)
        if angles:
            angle[start + 1:stop] = rotation_angle(T[:-1, :3, :3], T[1:, :3, :3])
    return chord, angle


@dataclass(frozen=True, slots=True)
class Replay:
    """What the controller does with the emitted speeds.

    Arrays have one entry per point: the move ending at that point (point 0: no move, 0).

    Attributes
    ----------
    segment_time : ndarray, shape (n,)
        Duration of the move ending at each point [s] (inf or NaN for a move that cannot run).
    cycle_time : float
        Total [s]; inf when a move cannot run.
    joint_speed_ratio : float
        Largest joint speed over its limit, over all moves (<= 1 when the limits hold).
    tcp_speed_ratio : float
        Largest TCP speed over the programmed feed, over the feed moves.
    joint_ratio : ndarray, shape (n,)
        Largest joint speed over its limit on each move: ``max |Δq| / dq_max / duration`` for a
        feed move (inf for joints that move in no time, 0 for a move that cannot run), the
        fraction for a rapid that moves.
    worst_joint : ndarray, shape (n,), int
        Which joint (0-based) has the largest ``|Δq| / dq_max`` on each move.
    tcp_speed : ndarray, shape (n,)
        TCP speed of each feed move [m/s]: its speed, or for a move written by its duration or
        angular speed, its chord over its duration; NaN for rapids. Point 0 of a program that
        starts with a feed move: the speed given.
    chord : ndarray, shape (n,)
        Straight-line TCP distance of each move [m].
    """

    segment_time: np.ndarray
    cycle_time: float
    joint_speed_ratio: float
    tcp_speed_ratio: float
    joint_ratio: np.ndarray
    worst_joint: np.ndarray
    tcp_speed: np.ndarray
    chord: np.ndarray


def replay_motion(profile, q, kind, feed, timing, *, T_flange_tcp=None) -> Replay:
    """Replay ``timing.segment_speed`` along ``q`` as the controller would.

    ``timing`` is a :class:`~robopp.timing.MotionTiming` from :func:`~robopp.timing.time_motion`
    on the same motion; the other parameters are those of :func:`replay_speeds`.
    """
    return replay_speeds(profile, q, kind, timing.segment_speed, feed=feed, T_flange_tcp=T_flange_tcp)


def replay_speeds(profile, q, kind, speed, *, feed=None, T_flange_tcp=None, duration=None,
                  angular_speed=None, tcp=None) -> Replay:
    """Replay the speed of every move along ``q`` as the controller runs it.

    Give it what a program says, e.g. ``Emitter.written_speed`` and ``Emitter.written_duration``
    (the speeds and durations after the controller format's rounding), to get the cycle time
    of the written program; or what a program read back says (:class:`robopp.emit.ReadProgram`
    ``speed``, ``duration`` and ``angular_speed``, in these units already).

    Parameters
    ----------
    profile : Profile
        Limits ``dq_max``, ``ddq_max`` and the kinematics.
    q : array_like, shape (n, 6)
        Joint positions [rad].
    kind : array_like, shape (n,)
        Motion kind of the move ending at each point.
    speed : array_like, shape (n,)
        FEED: TCP speed [m/s] (> 0; not used, may be NaN, where ``duration`` or
        ``angular_speed`` is given); RAPID: fraction (0, 1] of the joint speed limits.
        Point 0 (no move) is not used.
    feed : array_like, shape (n,), optional
        CAM feed [m/s], for :attr:`Replay.tcp_speed_ratio` (0 without it).
    T_flange_tcp : ndarray, shape (4, 4), optional
        TCP in the flange frame [m]; default ``profile.T_flange_tcp``.
    duration : array_like, shape (n,), optional
        Duration [s] of feed moves written by their time (Fanuc ``sec`` / ``msec``), NaN for
        the others.
    angular_speed : array_like, shape (n,), optional
        Angular speed [rad/s] of the TCP for feed moves written by it (Yaskawa ``VR=``),
        NaN for the others: such a move lasts :func:`rotation_angle` between its two TCP
        frames over it.
    tcp : (ndarray, ndarray), shapes (n,) and (n,), optional
        Chord [m] and rotation angle [rad] of the TCP over each move (:func:`tcp_moves` of ``q``
        and ``T_flange_tcp``), when the caller has them; else computed.
    """
    q = np.asarray(q, dtype=float).reshape(-1, 6)
    kind = np.asarray(kind)
    speed = np.asarray(speed, dtype=float)
    n = len(q)
    first = np.where(kind[:1] == MotionKind.FEED, speed[:1], np.nan)
    if n < 2:
        zeros = np.zeros(n)
        return Replay(zeros, 0.0, 0.0, 0.0, zeros, np.zeros(n, int), first, zeros)
    if tcp is None:
        T_flange_tcp = profile.T_flange_tcp if T_flange_tcp is None else np.asarray(T_flange_tcp)
        by_angle = angular_speed is not None and np.isfinite(np.asarray(angular_speed, dtype=float)[1:]).any()
        tcp = tcp_moves(profile.kinematics, q, T_flange_tcp, angles=by_angle)
    chord, angle = tcp[0][1:], None if tcp[1] is None else tcp[1][1:]
    is_feed = kind[1:] == MotionKind.FEED
    move_dt, timed = _feed_times(angle, chord, speed[1:], duration, angular_speed)
    step_max, worst_joint = _joint_steps(profile, q)
    rapid = np.flatnonzero(~is_feed)
    dt = move_dt.copy()
    dt[rapid] = _rapid_times(profile, np.abs(q[rapid + 1] - q[rapid]), speed[1:][rapid])
    moves = step_max > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        feed_ratio = np.where(np.isfinite(dt) & (dt > 0), step_max / np.where(dt > 0, dt, 1.0),
                              np.where(moves & (dt == 0), np.inf, 0.0))
        run = np.where(timed, chord / np.where(timed, dt, 1.0), speed[1:])
    ratio = np.where(is_feed, feed_ratio, np.where(moves, speed[1:], 0.0))
    tcp_speed = np.concatenate([first, np.where(is_feed, run, np.nan)])
    tcp_ratio = run[is_feed] / np.asarray(feed, dtype=float)[1:][is_feed] if feed is not None else np.zeros(0)
    unrunnable = ~np.isfinite(dt) | (moves & ~(dt > 0))
    segment_time = np.r_[0.0, dt]
    return Replay(segment_time=segment_time,
                  cycle_time=float("inf") if unrunnable.any() else float(segment_time.sum()),
                  joint_speed_ratio=float(ratio.max(initial=0.0)),
                  tcp_speed_ratio=float(tcp_ratio.max(initial=0.0)),
                  joint_ratio=np.r_[0.0, ratio], worst_joint=np.r_[0, worst_joint],
                  tcp_speed=tcp_speed, chord=np.r_[0.0, chord])


def _joint_steps(profile, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(n-1,) the largest ``|Δq| / dq_max`` of each move [s at full speed] and (n-1,) its joint, the
    moves taken :data:`POSE_BLOCK` at a time (row by row the same numbers, in bounded memory)."""
    dq_max = np.asarray(profile.dq_max, dtype=float)
    step_max, worst_joint = np.empty(len(q) - 1), np.empty(len(q) - 1, dtype=np.int64)
    for start in range(0, len(q) - 1, POSE_BLOCK):
        stop = min(start + POSE_BLOCK, len(q) - 1)
        step = np.abs(q[start + 1:stop + 1] - q[start:stop]) / dq_max
        step_max[start:stop], worst_joint[start:stop] = step.max(axis=1), np.argmax(step, axis=1)
    return step_max, worst_joint


def _feed_times(angle, chord, speed, duration, angular_speed) -> tuple[np.ndarray, np.ndarray]:
    """(n-1,) duration [s] of each move run as a feed move, and whether it is written by its time
    or angular speed (else it lasts ``feed_duration(chord, speed)``); ``angle`` (n-1,) the TCP's
    rotation over each move [rad] (None: no move is written by its angular speed)."""
    move_dt = feed_duration(chord, speed)
    timed = np.zeros(len(chord), bool)
    if duration is not None:
        written = np.asarray(duration, dtype=float)[1:]
        timed = np.isfinite(written)
        move_dt = np.where(timed, written, move_dt)
    if angular_speed is not None:
        omega = np.asarray(angular_speed, dtype=float)[1:]
        by_angle = np.isfinite(omega)
        if by_angle.any():
            with np.errstate(divide="ignore", invalid="ignore"):
                move_dt = np.where(by_angle, angle / np.where(by_angle, omega, 1.0), move_dt)
            timed = timed | by_angle
    return move_dt, timed


def _rapid_times(profile, d, fraction) -> np.ndarray:
    """(n-1,) duration [s] of each move run as a rapid: every joint on a trapezoid over its ``d``
    (n-1, 6) [rad] at ``fraction`` of its speed limit with its acceleration limit, synchronised to
    the slowest."""
    dq_max = np.asarray(profile.dq_max, dtype=float)
    ddq_max = np.asarray(profile.ddq_max, dtype=float)
    v = fraction[:, None] * dq_max
    with np.errstate(divide="ignore", invalid="ignore"):
        trapezoid = np.where(d >= v ** 2 / ddq_max, d / v + v / ddq_max, 2 * np.sqrt(d / ddq_max))
    return trapezoid.max(axis=1, initial=0.0)
