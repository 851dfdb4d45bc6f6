"""Timing of a whole motion: toppra along runs of feed moves, ruckig for rapids.

What the controller is told
---------------------------
For a FEED point i the controller gets one TCP speed for the straight move ending at i;
robopp gives it ``max(length_i, MIN_CHORD) / duration_i`` from the time-optimal profile, so
the move takes as long as toppra says (:func:`feed_duration` turns it back into that
duration), never faster than the feed and never faster than the joints allow. A move that
mostly turns the tool (a few µm of TCP travel while the wrist turns degrees) therefore gets
a TCP speed far below 1 mm/s: the emitters write such moves by their duration (Fanuc
``sec`` / ``msec``) or by the tool's angular speed (Yaskawa ``VR=``), see
:mod:`robopp.emit`. For a RAPID point it gets a joint-speed fraction (MOVJ VJ / J %) that
makes its joint move last about as long as ruckig's jerk-limited move.

The TCP path derivative along a move is the chord of the move over its path-parameter
length, not ``J(q) q'(s)``: the controller moves the TCP on that chord, so the speed it is
told is the chord speed, and the replayed TCP speed never exceeds the feed.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, replace
import numpy as np

from ..errors import ClampWarning, TimingError
from ..toolpath import MotionKind
from ._constraints import (MAX_STAGE, MIN_STEP, joint_acceleration, joint_path, joint_velocity, path_steps,
                           segment_ends, tcp_acceleration, tcp_speed)
from ._ruckig import joint_speed_fraction, rapid_duration
from ._status import TimingStatus
from ._toppra import parametrize

__all__ = ["TimingStatus", "Timing", "MotionTiming", "time_motion", "feed_duration", "MIN_CHORD"]

#: Most pieces one move is split into (of at most MAX_STAGE each).
MAX_PIECES = 1000

#: Shortest chord [m] a feed move's speed refers to (1 nm): ``segment_speed = max(chord,
#: MIN_CHORD) / segment_time``, so a move that only turns the tool (TCP chord ~ 0) still has a
#: positive speed that gives back its duration (:func:`feed_duration`).
MIN_CHORD = 1e-9


def feed_duration(chord, speed):
    """Duration [s] of feed moves from their TCP chord [m] and speed [m/s]: ``max(chord, MIN_CHORD) / speed``.

    The inverse of :attr:`MotionTiming.segment_speed` for feed moves: with the chord between
    the move's TCP positions it gives back :attr:`MotionTiming.segment_time` (the chords
    of a program's ``T_user_tcp`` are those of the timed joints within ~1e-15 m). NaN or
    inf where ``speed`` is not positive.
    """
    chord = np.asarray(chord, dtype=float)
    speed = np.asarray(speed, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(speed > 0, np.maximum(chord, MIN_CHORD) / np.where(speed > 0, speed, 1.0),
                        np.where(speed == 0, np.inf, np.nan))


@dataclass(frozen=True, slots=True)
class Timing:
    """Time-optimal profile of one run of feed moves, sampled at its waypoints.

    The joint positions and speeds at the samples are not stored but rebuilt from the run's
    waypoints when asked for (:attr:`q`, :attr:`dq`), to the bit the values toppra was given:
    a run holds a few numbers per sample.

    Attributes
    ----------
    points : ndarray, shape (k,), int
        For each sample, the index of the point that ends the move it lies on (the run's
        first point for the first sample). Moves longer than ``MAX_STAGE`` are sampled at
        several points; zero-length moves are left out.
    t : ndarray, shape (k,)
        Time from the start of the motion [s].
    s : ndarray, shape (k,)
        Path parameter from the start of the run [m] (TCP arc length; see
        ``JOINT_LENGTH_SCALE`` for moves that mostly turn the tool).
    sd : ndarray, shape (k,)
        ds/dt [m/s]; 0 at both ends.
    tcp_speed : ndarray, shape (k,)
        TCP speed [m/s], the larger of the two moves that meet at each waypoint.
    feed : ndarray, shape (k,)
        Programmed feed [m/s], the smaller of the two moves that meet at each waypoint.
    waypoints : ndarray, shape (m, 6)
        Joint positions [rad] of the run's points, from the one before its first feed move,
        zero-length moves left out: a view of the ``q`` given to :func:`time_motion` when
        there are none.
    pieces : ndarray, shape (m - 1,), int
        Number of stages each move is split into (more than 1 for moves longer than
        ``MAX_STAGE``).
    ds : ndarray, shape (k - 1,)
        Path-parameter length of each stage [m].
    status : TimingStatus
    q : ndarray, shape (k, 6)
        Joint positions [rad] at the samples (from ``waypoints`` and ``pieces``).
    dq : ndarray, shape (k, 6)
        Joint speed [rad/s], the larger of the two moves that meet at each waypoint.
    """

    points: np.ndarray
    t: np.ndarray
    s: np.ndarray
    sd: np.ndarray
    tcp_speed: np.ndarray
    feed: np.ndarray
    waypoints: np.ndarray
    pieces: np.ndarray
    ds: np.ndarray
    status: TimingStatus = TimingStatus.OK

    @property
    def q(self) -> np.ndarray:
        return _on_pieces(self.pieces, self.waypoints)[0]

    @property
    def dq(self) -> np.ndarray:
        forward, backward = segment_ends(np.diff(self.q, axis=0) / self.ds[:, None])
        return np.maximum(np.abs(forward), np.abs(backward)) * self.sd[:, None]


@dataclass(frozen=True, slots=True)
class MotionTiming:
    """Timing of a whole motion, per point and per feed run.

    Attributes
    ----------
    segment_speed : ndarray, shape (n,)
        Speed for the move ending at each point: FEED -> TCP speed [m/s] in
        ``(0, feed]``, ``max(chord, MIN_CHORD) / segment_time`` (a move that mostly turns
        the tool gets far less than 1 mm/s: its duration is what counts, see
        :func:`feed_duration`); RAPID -> fraction (0, 1] of the maximum joint speeds. Point 0
        (no move before it) and zero-length moves get their feed, or NaN for a rapid: the
        controller's default rapid speed (profile setting ``rapid_vj`` / ``rapid_percent``)
        moves it there.
    segment_time : ndarray, shape (n,)
        Duration of the move ending at each point [s]; 0 for point 0 and zero-length moves.
        For a feed move ``feed_duration(chord, segment_speed)`` (toppra's time, or the chord
        at the feed where toppra's mean speed is above it by rounding).
    t : ndarray, shape (n,)
        Time at which each point is reached [s], ``cumsum(segment_time)``.
    cycle_time : float
        Total motion time [s].
    runs : tuple of Timing
        The toppra profile of each feed run, for plots and checks.
    dq_max : ndarray, shape (6,)
        Joint speed limits used [rad/s].
    """

    segment_speed: np.ndarray
    segment_time: np.ndarray
    t: np.ndarray
    cycle_time: float
    runs: tuple[Timing, ...]
    dq_max: np.ndarray


def time_motion(profile, q, kind, feed, *, T_flange_tcp=None, tcp_acc_max: float | None = None,
                source_line=None, operation=None) -> MotionTiming:
    """Time a motion: toppra along each run of feed moves, ruckig for the rapids.

    A run of feed moves starts at the point before its first FEED point and is
    time-optimal from rest to rest under the feed (TCP speed <= feed of each move, and <=
    ``profile.tcp_speed_max``), the joint speed and acceleration limits, and optionally a
    TCP acceleration limit. Each rapid is a jerk-limited rest-to-rest joint move.

    Parameters
    ----------
    profile : robopp.robot.profile.Profile
        Uses ``kinematics``, ``dq_max`` (6,) [rad/s], ``ddq_max`` (6,) [rad/s^2],
        ``tcp_speed_max`` [m/s] and ``T_flange_tcp``.
    q : array_like, shape (n, 6)
        Joint positions [rad], URDF convention.
    kind : array_like, shape (n,)
        :class:`~robopp.toolpath.MotionKind` of the move ending at each point.
    feed : array_like, shape (n,)
        Programmed TCP speed [m/s] of each FEED move (ignored for rapids).
    T_flange_tcp : ndarray, shape (4, 4), optional
        TCP in the flange frame [m]; default ``profile.T_flange_tcp``.
    tcp_acc_max : float, optional
        TCP acceleration limit [m/s^2]; none when omitted.
    source_line : array_like, shape (n,), optional
        Source line of each point, for messages.
    operation : sequence of str, shape (n,), optional
        Name of the operation (CAM ``TOOL PATH``) of each point, for messages.

    Returns
    -------
    MotionTiming

    Raises
    ------
    TimingError
        Bad input (non-positive feed, non-finite joints, non-positive limits), or a run or
        rapid that cannot be timed; ``segment`` names the points (and lines), ``status``
        is a :class:`TimingStatus` message and ``detail`` the limit involved.

    Warns
    -----
    ClampWarning
        When a feed is above the robot's TCP speed limit (the limit is used).
    """
    q = np.asarray(q, dtype=float)
    kind = np.asarray(kind)
    feed = np.asarray(feed, dtype=float)
    n = len(q)
    places = (None if source_line is None else np.asarray(source_line), operation)
    if q.shape != (n, 6) or kind.shape != (n,) or feed.shape != (n,):
        raise ValueError(f"q must be (n, 6), kind and feed (n,); got {q.shape}, {kind.shape}, {feed.shape}")
    dq_max = np.asarray(profile.dq_max, dtype=float)
    ddq_max = np.asarray(profile.ddq_max, dtype=float)
    _check_input(q, kind, feed, dq_max, ddq_max, profile.tcp_speed_max, places)
    T_flange_tcp = profile.T_flange_tcp if T_flange_tcp is None else np.asarray(T_flange_tcp, dtype=float)
    motion = _Motion(q=q, feed=feed, kinematics=profile.kinematics, T_flange_tcp=T_flange_tcp,
                     tcp_speed_max=profile.tcp_speed_max, constraints=_run_constraints(profile, tcp_acc_max),
                     places=places)

    is_feed = kind == MotionKind.FEED
    segment_time, segment_speed = _time_rapids(q, is_feed, feed, dq_max, ddq_max, places)
    timed = [run for first, last in _feed_runs(is_feed)
             if (run := _time_feed_run(first, last, motion, segment_time, segment_speed)) is not None]
    t = np.cumsum(segment_time)
    runs = tuple(replace(run, t=run.t + t[run.points[0]]) for run in timed)
    return MotionTiming(segment_speed=segment_speed, segment_time=segment_time, t=t,
                        cycle_time=float(t[-1]) if n else 0.0, runs=runs, dq_max=dq_max)


def _time_rapids(q, is_feed, feed, dq_max, ddq_max, places) -> tuple[np.ndarray, np.ndarray]:
    """Segment times [s] (n,) with every rapid's ruckig duration (feed moves still 0), and
    segment speeds (n,): each rapid's fraction of the joint speeds, the feed for feed moves,
    NaN for a first rapid (the controller's default rapid speed)."""
    n = len(q)
    segment_time = np.zeros(n)
    segment_speed = np.where(is_feed, feed, 1.0)
    if n and not is_feed[0]:
        segment_speed[0] = np.nan     # from wherever the robot stands: the controller's default rapid speed
    for i in np.flatnonzero(~is_feed[1:]) + 1:
        where = _where(i - 1, i, places, "rapid")
        segment_time[i] = rapid_duration(q[i - 1], q[i], dq_max, ddq_max, segment=where)
        segment_speed[i] = joint_speed_fraction(q[i - 1], q[i], dq_max, ddq_max, segment_time[i])
    return segment_time, segment_speed


def _run_constraints(profile, tcp_acc_max: float | None) -> list:
    """toppra constraints of a feed run: joint speed and acceleration, TCP speed, and the TCP
    acceleration [m/s^2] when given."""
    constraints = [joint_velocity(profile), joint_acceleration(profile),
                   tcp_speed(profile.tcp_speed_max)]
    if tcp_acc_max is not None:
        if not tcp_acc_max > 0:
            raise TimingError("time_motion", TimingStatus.BAD_INPUT.value,
                              f"tcp_acc_max must be > 0 m/s^2, got {tcp_acc_max}")
        constraints.append(tcp_acceleration(tcp_acc_max))
    return constraints


@dataclass(frozen=True, slots=True)
class _Motion:
    """What the feed runs of a motion are timed from."""

    q: np.ndarray               # (n, 6) joint positions [rad]
    feed: np.ndarray            # (n,) programmed feed [m/s]
    kinematics: object          # the profile's kinematics
    T_flange_tcp: np.ndarray    # (4, 4) TCP in the flange frame [m]
    tcp_speed_max: float        # [m/s]
    constraints: list           # toppra constraints (_run_constraints)
    places: tuple               # (source lines, operation names) for messages


def _time_feed_run(first: int, last: int, motion: _Motion, segment_time: np.ndarray,
                   segment_speed: np.ndarray) -> Timing | None:
    """Time the feed moves ``first..last`` (from rest at point ``first - 1`` to rest at
    ``last``) with toppra; writes their ``segment_time`` [s] and ``segment_speed`` [m/s] in
    place and returns the run's :class:`Timing` with ``t`` from the start of the run, or None
    when the run does not move (every step below :data:`MIN_STEP`).

    Everything here is built for this run alone (its TCP positions, its grid and joint path)
    and freed with it; only the Timing is kept.
    """
    from ..robot.cell import tcp_positions

    where = _where(first - 1, last, motion.places, "feed run")
    q = motion.q[first - 1:last + 1]
    p = tcp_positions(motion.kinematics, q, motion.T_flange_tcp)
    step = path_steps(np.diff(q, axis=0), np.diff(p, axis=0))
    moves = step >= MIN_STEP
    if not moves.any():
        return None
    nodes = np.arange(first - 1, last + 1)
    if not moves.all():                 # leave out the zero-length moves
        keep = np.concatenate(([True], moves))
        nodes, q, p, step = nodes[keep], q[keep], p[keep], step[moves]
    feed = motion.feed[nodes[1:]]
    grid = _subdivide(q, p, feed, step)
    path = joint_path(grid.q, grid.p, grid.feed)
    sd = parametrize(path, motion.constraints, segment=where)
    _check_stall(sd, path, nodes[grid.move + 1], motion.constraints, where)
    t_grid = np.concatenate(([0.0], np.cumsum(2 * np.diff(path.s) / (sd[1:] + sd[:-1]))))
    dt = np.diff(t_grid[grid.node])
    length = np.linalg.norm(np.diff(p, axis=0), axis=1)
    v_feed = np.minimum(feed, motion.tcp_speed_max)
    # never faster than toppra's time: a move that turns the tool over a few µm keeps its duration
    segment_speed[nodes[1:]] = np.minimum(np.maximum(length, MIN_CHORD) / dt, v_feed)
    segment_time[nodes[1:]] = np.maximum(dt, feed_duration(length, segment_speed[nodes[1:]]))
    return _run_timing(nodes, q, grid, path, sd, t_grid)


def _check_input(q, kind, feed, dq_max, ddq_max, tcp_speed_max, places) -> None:
    bad_status = TimingStatus.BAD_INPUT.value
    if not (np.all(dq_max > 0) and np.all(ddq_max > 0) and tcp_speed_max > 0):
        raise TimingError("robot profile", bad_status,
                          f"joint limits must be > 0: dq_max = {dq_max} rad/s, ddq_max = "
                          f"{ddq_max} rad/s^2, tcp_speed_max = {tcp_speed_max} m/s")
    if not np.isin(kind, [MotionKind.RAPID, MotionKind.FEED]).all():
        i = int(np.flatnonzero(~np.isin(kind, [MotionKind.RAPID, MotionKind.FEED]))[0])
        raise TimingError(_where(i, i, places, "point"), bad_status,
                          f"motion kind must be RAPID (0) or FEED (1), got {kind[i]}")
    bad = np.flatnonzero(~np.isfinite(q).all(axis=1))
    if bad.size:
        raise TimingError(_where(bad[0], bad[0], places, "point"), bad_status,
                          f"joint values must be finite, got {q[bad[0]]}")
    is_feed = kind == MotionKind.FEED
    bad = np.flatnonzero(is_feed & ~(feed > 0))
    if bad.size:
        raise TimingError(_where(bad[0], bad[0], places, "point"), bad_status,
                          f"feed must be > 0 m/s, got {feed[bad[0]]} ({bad.size} such points)")
    fast = np.flatnonzero(is_feed & (feed > tcp_speed_max))
    if fast.size:
        warnings.warn(f"{_where(fast[0], fast[0], places, 'point')}: feed {feed[fast[0]]:.4g} m/s above "
                      f"the robot's TCP speed limit {tcp_speed_max:.4g} m/s, timed at the limit "
                      f"({fast.size} points)", ClampWarning, stacklevel=3)


def _feed_runs(is_feed: np.ndarray):
    """(first, last) indices of each maximal run of FEED points, excluding point 0."""
    flags = np.concatenate(([False], is_feed[1:], [False])).astype(np.int8)
    edges = np.diff(flags)
    return zip(np.flatnonzero(edges == 1) + 1, np.flatnonzero(edges == -1))


def _where(first, last, places, what: str) -> str:
    """``"feed run, points 3-9 (lines 20-26) of operation FINISH"``; ``places`` = (lines, operation)."""
    lines, operation = places
    text = f"{what}, points {first}-{last}" if first != last else f"{what} {first}"
    if lines is not None:
        text += f" (lines {lines[first]}-{lines[last]})" if first != last else f" (line {lines[first]})"
    if operation is not None:
        text += f" of operation {operation[last]}"
    return text


def _check_stall(sd, path, nodes, constraints, where) -> None:
    """Raise when the profile stops (sd = 0) at an interior waypoint, naming the limit there."""
    stalled = np.flatnonzero(~(sd[1:-1] > 0)) + 1
    if not stalled.size:
        return
    k = int(stalled[0])
    bounds = []
    for c in constraints:
        xbound = c.compute_constraint_params(path, path.s)[-1]
        if xbound is not None:
            bounds.append((np.sqrt(max(xbound[k, 1], 0.0)), c._format_string.strip()))
    limit = min(bounds)[1] if bounds else "joint/TCP acceleration"
    raise TimingError(where, TimingStatus.STALLED.value,
                      f"path speed 0 at point {nodes[k]}; limiting: {limit}")


def _run_timing(nodes, waypoints, grid, path, sd, t) -> Timing:
    """The Timing of a run with waypoints ``waypoints`` (the run's points ``nodes``), its
    grid, joint path and profile ``sd``; ``t`` [s] at the grid points."""
    tcp = np.maximum(np.linalg.norm(path.dp, axis=1), np.linalg.norm(path.dp_back, axis=1)) * sd
    point = np.concatenate((nodes[:1], nodes[grid.move + 1]))
    return Timing(points=point, t=t, s=path.s, sd=sd, tcp_speed=tcp, feed=np.minimum(*segment_ends(path.feed)),
                  waypoints=waypoints, pieces=grid.pieces,
                  ds=path_steps(np.diff(grid.q, axis=0), np.diff(grid.p, axis=0)))


@dataclass(frozen=True, slots=True)
class _Grid:
    """A run's waypoints with long moves split into pieces of at most MAX_STAGE."""

    q: np.ndarray      # (k, 6) rad
    p: np.ndarray      # (k, 3) m
    feed: np.ndarray   # (k - 1,) m/s per piece
    move: np.ndarray   # (k - 1,) index of the run's move each piece belongs to
    node: np.ndarray   # (m,) grid index of each of the run's waypoints
    pieces: np.ndarray  # (m - 1,) pieces of each move


def _subdivide(q, p, feed, step) -> _Grid:
    """Split each move into ``ceil(step / MAX_STAGE)`` equal pieces (at least 2 in all).

    The controller moves linearly along a move, so the pieces add grid points without
    changing the path; toppra can then accelerate, cruise and brake within a long move.
    """
    pieces = np.clip(np.ceil(step / MAX_STAGE), 1, MAX_PIECES).astype(int)
    if pieces.sum() < 2:
        pieces[0] = 2
    move = _piece_moves(pieces)
    q_grid, p_grid = _on_pieces(pieces, q, p)
    return _Grid(q=q_grid, p=p_grid, feed=feed[move], move=move,
                 node=np.concatenate(([0], np.cumsum(pieces))), pieces=pieces)


def _on_pieces(pieces: np.ndarray, *values: np.ndarray) -> list[np.ndarray]:
    """Each of ``values`` (m, d) at a run's waypoints, at the ends of its moves' ``pieces``
    (m - 1,): (k, d), linear along each move; the arrays themselves (not copies) when no move
    is split."""
    if pieces.max() == 1:
        return list(values)
    move = _piece_moves(pieces)
    w = (np.arange(len(move)) - np.repeat(np.cumsum(pieces) - pieces, pieces))[:, None] / pieces[move, None]
    return [np.vstack((x[move] + w * (x[move + 1] - x[move]), x[-1:])) for x in values]


def _piece_moves(pieces: np.ndarray) -> np.ndarray:
    """(k - 1,) the move each piece lies on, for ``pieces`` (m - 1,) pieces per move."""
    return np.repeat(np.arange(len(pieces)), pieces)
