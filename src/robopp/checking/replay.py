"""The program's own speeds, replayed as the controller runs them: joint speeds, TCP speeds, cycle time.

One model, :func:`robopp.timing.replay_speeds`, takes what the files say (:class:`robopp.emit.ReadProgram`
``speed``, ``duration``, ``angular_speed``, in SI): a MOVL / ``L`` move at its TCP speed along the
straight chord takes ``chord / V`` (or its written duration, or its rotation over ``VR=``) and each
joint moves ``|Δq|`` in that time; a MOVJ / ``J`` move runs at its fraction of every joint's limit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robopp.toolpath import MotionKind

__all__ = ["ReplayedSpeeds", "replay_program", "replay_moves", "read_column", "REORIENTATION_CHORD"]

#: A linear move whose TCP moves less than this [m] (1 µm) only turns the tool: the controller's
#: orientation speed sets its duration, which the program does not say, so its joint speed is not checked.
REORIENTATION_CHORD = 1e-6


@dataclass(frozen=True, slots=True)
class ReplayedSpeeds:
    """Speeds of every move of a program read back, as the controller runs them.

    Attributes
    ----------
    speed_ratio : ndarray, shape (n,)
        Largest joint speed over its limit on the move ending at each point (0 for the first,
        and for linear moves that only turn the tool).
    worst_joint : ndarray, shape (n,), int
        The joint (0-based) of that speed.
    tcp_speed : ndarray, shape (n,)
        TCP speed of linear moves [m/s] (NaN for joint moves).
    segment_time : ndarray, shape (n,)
        Duration of each move [s] (0 for the first; inf or NaN for a move that cannot run).
    cycle_time : float
        Replayed duration of the motion [s] (inf when a move cannot run).
    reorientations : int
        Linear moves that only turn the tool (TCP chord < :data:`REORIENTATION_CHORD`).
    """

    speed_ratio: np.ndarray
    worst_joint: np.ndarray
    tcp_speed: np.ndarray
    segment_time: np.ndarray
    cycle_time: float
    reorientations: int


def replay_program(profile, q: np.ndarray, kind: np.ndarray, reads, tcp=None) -> ReplayedSpeeds:
    """Replay the speeds the files give along the joints read from them.

    Parameters
    ----------
    profile : Profile
        Joint speed and acceleration limits, the kinematics and the TCP.
    q : ndarray, shape (n, 6)
        Joint values [rad], URDF convention, in execution order.
    kind : ndarray, shape (n,)
        MotionKind of each move.
    reads : sequence of ReadProgram
        The files with motion, in execution order (their points make up ``q``).
    tcp : (ndarray, ndarray), optional
        Chord [m] and rotation angle [rad] of the TCP over each move, base frame, the profile's
        tool, when known (:attr:`robopp.verify.ProgramMotion.tcp_moves`).
    """
    columns = (read_column(reads, name) for name in ("speed", "duration", "angular_speed"))
    return replay_moves(profile, q, kind, *columns, tcp)


def replay_moves(profile, q: np.ndarray, kind: np.ndarray, speed: np.ndarray, duration: np.ndarray,
                 angular_speed: np.ndarray, tcp=None) -> ReplayedSpeeds:
    """:func:`replay_program` of the (n,) columns ``speed``, ``duration`` and ``angular_speed`` of the
    files (:class:`robopp.emit.ReadProgram`, NaN where a file has none). Each move's numbers are its
    own: those of the moves ending at points 1.. of a part of the motion from the point before it are
    the whole motion's."""
    from robopp.timing import replay_speeds

    replay = replay_speeds(profile, q, kind, speed, duration=duration, angular_speed=angular_speed, tcp=tcp)
    feed = np.asarray(kind) == MotionKind.FEED
    timed = np.isfinite(duration) | np.isfinite(angular_speed)
    turning = np.r_[False, np.abs(np.diff(q, axis=0)).max(axis=1) > 1e-9] if len(q) else np.zeros(0, bool)
    short = feed & ~timed & (replay.chord < REORIENTATION_CHORD)
    short[:1] = False
    return ReplayedSpeeds(speed_ratio=np.where(short, 0.0, replay.joint_ratio), worst_joint=replay.worst_joint,
                          tcp_speed=replay.tcp_speed, segment_time=replay.segment_time,
                          cycle_time=replay.cycle_time, reorientations=int(np.sum(short & turning)))


def read_column(reads, name: str) -> np.ndarray:
    """(n,) one ``ReadProgram`` array over all files, NaN for files without it."""
    return (np.concatenate([np.full(r.n_points, np.nan) if getattr(r, name) is None else getattr(r, name)
                            for r in reads]) if reads else np.zeros(0))
