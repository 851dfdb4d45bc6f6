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

__all__ = ["Replay", "replay_motion", "replay_speeds", "rotation_angle"]


def rotation_angle(R_a, R_b) -> np.ndarray:
    """Angle [rad] of the rotation from each frame of ``R_a`` to the one of ``R_b`` (..., 3, 3).

    ``2 asin(||R_a - R_b||_F / (2 sqrt 2))``, accurate for small angles too; the same in any
    fixed frame and for any fixed tool offset (``R C`` for a constant ``C``).
    """
    d = np.linalg.norm(np.asarray(R_a, dtype=float) - np.asarray(R_b, dtype=float), axis=(-2, -1))
    return 2.0 * np.arcsin(np.clip(d / (2.0 * np.sqrt(2.0)), 0.0, 1.0))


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
                  angular_speed=None, T_tcp=None) -> Replay:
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
    T_tcp : ndarray, shape (n, 4, 4), optional
        TCP poses of ``q`` in the robot base frame [m] (``fk(q) @ T_flange_tcp``), when the caller
        has them; else computed.
    """
    from ..robot.cell import tcp_poses

    q = np.asarray(q, dtype=float).reshape(-1, 6)
    kind = np.asarray(kind)
    speed = np.asarray(speed, dtype=float)
    n = len(q)
    first = np.where(kind[:1] == MotionKind.FEED, speed[:1], np.nan)
    if n < 2:
        zeros = np.zeros(n)
        return Replay(zeros, 0.0, 0.0, 0.0, zeros, np.zeros(n, int), first, zeros)
    if T_tcp is None:
        T_flange_tcp = profile.T_flange_tcp if T_flange_tcp is None else np.asarray(T_flange_tcp)
        T_tcp = tcp_poses(profile.kinematics, q, T_flange_tcp)
    chord = np.linalg.norm(np.diff(T_tcp[:, :3, 3], axis=0), axis=1)
    is_feed = kind[1:] == MotionKind.FEED
    move_dt, timed = _feed_times(T_tcp, chord, speed[1:], duration, angular_speed)
    dq = np.abs(np.diff(q, axis=0))
    step = dq / np.asarray(profile.dq_max, dtype=float)                    # [s at full speed]
    dt = np.where(is_feed, move_dt, _rapid_times(profile, dq, speed[1:]))
    moves = step.max(axis=1) > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        feed_ratio = np.where(np.isfinite(dt) & (dt > 0), step.max(axis=1) / np.where(dt > 0, dt, 1.0),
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
                  joint_ratio=np.r_[0.0, ratio], worst_joint=np.r_[0, np.argmax(step, axis=1)],
                  tcp_speed=tcp_speed, chord=np.r_[0.0, chord])


def _feed_times(T_tcp, chord, speed, duration, angular_speed) -> tuple[np.ndarray, np.ndarray]:
    """(n-1,) duration [s] of each move run as a feed move, and whether it is written by its time
    or angular speed (else it lasts ``feed_duration(chord, speed)``)."""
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
            angle = rotation_angle(T_tcp[:-1, :3, :3], T_tcp[1:, :3, :3])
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
