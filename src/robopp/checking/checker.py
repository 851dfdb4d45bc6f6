""":func:`check_program`: read a program back and run every check on it (see :mod:`robopp.checking`).

The program is read and checked block by block (:func:`robopp.verify.motion_blocks`: whole files, at
least :data:`robopp.robot.cell.POSITION_BLOCK` points a block): the rows' tallies
(:mod:`robopp.checking.report`) take each block's numbers, each move's from the point before it, so
what is held is a block and, for :func:`check_program`, the result's per-point arrays.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from robopp.checking.match import QUANTISED, limit_notes, match_toolpath
from robopp.checking.replay import read_column, replay_moves
from robopp.checking.report import (CheckResult, CheckSummary, DeviationRows, FeedRow, Locator, MarginNotes,
                                    MarginRows, ReadingNotes, SingularityRows, SpeedRows, StepRow, SweepRows,
                                    controller_rows)
from robopp.checking.sweeps import JointSweeps, joint_sweeps
from robopp.limits import DEFAULT_LIMITS, Limits
from robopp.toolpath import Toolpath

__all__ = ["check_program", "check_program_summary"]

#: The per-point arrays of a :class:`CheckResult` (with the :class:`JointSweeps` ones).
_ARRAYS = ("q", "kind", "margin", "wrist", "elbow", "position_error", "axis_error", "position_tol", "angle_tol",
           "speed_ratio", "tcp_speed", "cl_feed")


def check_program(path, profile, *, toolpath: Toolpath | None = None,
                  limits: Limits = DEFAULT_LIMITS, user_frames: dict | None = None,
                  tools: dict | None = None) -> CheckResult:
    """Re-read a program of any registered format and check it against the robot (and the CL points).

    Parameters
    ----------
    path : path-like
        The main program (``.JBI``, ``.LS``, ``.src`` with its ``.dat``, a plugin's); called
        programs are read from beside it.
    profile : Profile
        The robot, with the cell (user frame, TCP) the program was made for.
    toolpath : Toolpath, optional
        The CL points; without it the deviation is not checked.
    limits : Limits
        What counts as a violation (the planner's limits, :mod:`robopp.limits`).
    user_frames, tools : dict of int to ndarray (4, 4), optional
        User frames [robot base frame, m] and tools [flange frame, m] by number, for programs
        that name others than the profile's cell (:func:`robopp.emit.cell_frames`).

    Returns
    -------
    CheckResult
        ``result.ok`` is False when anything is violated.

    Raises
    ------
    ParseError
        A program file that does not read (file and line), a called program missing, or a
        position in a user frame or with a tool whose values are not known.
    RobotppError
        A program for another controller than ``profile``'s, or a Cartesian position with
        no IK solution in its configuration.
    """
    tally = _checked(Path(path), profile, toolpath, limits, user_frames, tools, arrays=True)
    deviation = {name: tally.array(name) if toolpath is not None else None
                 for name in ("position_error", "axis_error", "position_tol", "angle_tol")}
    sweeps = JointSweeps(**{name: tally.array(name) for name in JointSweeps.__slots__})
    return CheckResult(
        **tally.summary_fields(), q=tally.array("q"), kind=tally.array("kind"), margin=tally.array("margin"),
        wrist=tally.array("wrist"), elbow=tally.array("elbow"), matching=tally.matching, **deviation,
        speed_ratio=tally.array("speed_ratio"), tcp_speed=tally.array("tcp_speed"),
        cl_feed=tally.array("cl_feed") if toolpath is not None else None, sweeps=sweeps)


def check_program_summary(path, profile, *, toolpath: Toolpath | None = None, limits: Limits = DEFAULT_LIMITS,
                          user_frames: dict | None = None, tools: dict | None = None) -> CheckSummary:
    """:func:`check_program` without the result's per-point arrays: the rows, notes and cycle time, in
    memory bounded by a block of the program (a writer's check of its own program,
    :func:`robopp.verify.check_rendered`). Parameters and errors as :func:`check_program`."""
    tally = _checked(Path(path), profile, toolpath, limits, user_frames, tools, arrays=False)
    return CheckSummary(n_points=tally.n, **tally.summary_fields())


def _checked(path: Path, profile, toolpath, limits: Limits, user_frames, tools, *, arrays: bool,
             points: float | None = None) -> "_Tally":
    """Every block of the program through one :class:`_Tally`. A program with another number of points
    than ``toolpath`` is matched to it as a whole (read again in one block): its points are not the CL
    points one to one. So is one of several blocks with a single pulse or joint position among others
    (mixed positions): the deviation limits of a single row round otherwise
    (:func:`robopp.checking.match.quantisation_error`)."""
    from robopp.emit import cell_frames, get_emitter
    from robopp.errors import RobotppError
    from robopp.verify import motion_blocks, program_reads

    emitter = get_emitter(path.suffix)
    if emitter.controller != profile.controller:
        raise RobotppError(f"{path}: a {emitter.controller} program cannot be checked against robot "
                           f"'{profile.name}' ({profile.controller} controller)")
    frames = cell_frames(profile, user_frames=user_frames, tools=tools)
    tally = _Tally(path, profile, toolpath, limits, arrays, whole=points == math.inf)
    for block in motion_blocks(program_reads(path, profile), profile, frames, points):
        tally.add(block)
        if tally.unmatched:
            break
    if tally.unmatched or (toolpath is not None and not tally.whole and tally.n != toolpath.n_points) or (
            tally.single_row and tally.blocks > 1):
        return _checked(path, profile, toolpath, limits, user_frames, tools, arrays=arrays, points=math.inf)
    return tally


class _Tally:
    """The check of a program's blocks, taken in order (:meth:`add`): the rows' tallies, the notes,
    the replayed move durations (8 B a point, summed as one array) and, with ``arrays``, the
    :class:`CheckResult` arrays of each block. ``whole``: the program comes in one block, matched
    to the toolpath as a whole (:func:`robopp.checking.match.match_toolpath`); else point by point."""

    def __init__(self, path: Path, profile, toolpath, limits: Limits, arrays: bool, whole: bool):
        self.path, self.profile, self.toolpath, self.limits, self.whole = path, profile, toolpath, limits, whole
        self.n, self.before, self.blocks = 0, None, 0       # before: the last point of the block before
        self.files, self.counts, self.where, self.unmatched, self.single_row = [], [], Locator(), False, False
        self.positions, self.reading, self.margin_notes = set(), ReadingNotes(), MarginNotes(limits)
        self.deviation, self.margins = DeviationRows(), MarginRows(profile)
        self.singular, self.step = SingularityRows(limits), StepRow(profile, limits)
        self.speeds, self.sweeps = SpeedRows(profile, limits), SweepRows(limits)
        self.feed = FeedRow(toolpath, limits.feed_excess) if toolpath is not None else None
        self.matching, self.deviation_notes, self.tol_range = None, (), {}
        self.segment_time, self.unrunnable, self.reorientations = [], False, 0
        self.arrays = {name: [] for name in _ARRAYS + JointSweeps.__slots__} if arrays else None

    def add(self, block) -> None:
        """The files of ``block`` (:class:`robopp.verify.MotionBlock`) and the checks of its points."""
        moving = []
        for file, read in zip(block.files, block.reads):
            self.files.append(file)
            self.counts.append(read.n_points)
            self.reading.add(read)
            if read.n_points:
                self.where.add(file, read.n_points)
                self.positions.add(read.positions)
                moving.append(read)
        n = block.start + block.n_points
        if self.toolpath is not None and not self.whole and n > self.toolpath.n_points:
            self.n, self.unmatched = n, True         # more points than CL points: not matched point by point
        elif block.n_points or not self.blocks:      # a program without motion: its checks of no points
            self._points(block, moving)
        self.blocks += 1

    def _points(self, block, moving) -> None:
        profile, limits, where, offset = self.profile, self.limits, self.where, block.start
        q, kind, T = block.q, np.asarray(block.kind), block.T_user_tcp
        n = self.n = offset + len(q)
        keep = self._keep
        keep(q=q, kind=kind)
        columns = {name: read_column(moving, name) for name in ("speed", "duration", "angular_speed")}
        if self.toolpath is not None:
            point_kinds = np.concatenate([r.kinds() for r in moving]) if moving else np.zeros(0, "<U9")
            matched = self._deviation(offset, q, T, point_kinds)
        before = self.before                         # each move's numbers from the point before it
        ext = (lambda a, name: np.concatenate([before[name], a])) if before is not None else (lambda a, name: a)
        first = offset - (before is not None)
        q_e, kind_e, T_e = ext(q, "q"), ext(kind, "kind"), ext(T, "T")
        self.step.add(first, q_e, kind_e, T_e, where)
        q_min, q_max = np.asarray(profile.q_min, float), np.asarray(profile.q_max, float)
        margin = np.minimum(q - q_min, q_max - q) if len(q) else np.zeros((0, 6))
        self.margins.add(offset, q, margin, where)
        wrist, elbow = _singularity_measures(profile, q)
        self.singular.add(offset, wrist, elbow, where)
        self.margin_notes.add(offset, margin, wrist, elbow)
        keep(margin=margin, wrist=wrist, elbow=elbow)
        mine = slice(len(q_e) - len(q), None)        # the block's own points of the extended arrays
        speeds = replay_moves(profile, q_e, kind_e, *(ext(columns[name], name) for name in columns),
                              tuple(ext(a, name) for a, name in zip(block.tcp_moves, ("chord", "angle"))))
        ratio, tcp_speed = speeds.speed_ratio[mine], speeds.tcp_speed[mine]
        self.speeds.add(offset, ratio, speeds.worst_joint[mine], tcp_speed, where)
        self.segment_time.append(speeds.segment_time[mine])
        self.unrunnable |= not math.isfinite(speeds.cycle_time)
        self.reorientations += speeds.reorientations
        keep(speed_ratio=ratio, tcp_speed=tcp_speed)
        if self.toolpath is not None:
            linear = np.isfinite(tcp_speed)
            cl_feed = np.where(linear, np.asarray(self.toolpath.feed, float)[matched], np.nan) if n else np.zeros(0)
            self.feed.add(offset, tcp_speed, cl_feed, matched, where)
            keep(cl_feed=cl_feed)
        sweeps = joint_sweeps(profile, q_e, kind_e, limits=limits)
        sweeps = JointSweeps(**{name: getattr(sweeps, name)[mine] for name in JointSweeps.__slots__})
        self.sweeps.add(offset, sweeps, where)
        keep(**{name: getattr(sweeps, name) for name in JointSweeps.__slots__})
        if len(q):
            self.before = {"q": q[-1:], "kind": kind[-1:], "T": T[-1:], "chord": block.tcp_moves[0][-1:],
                           "angle": block.tcp_moves[1][-1:], **{name: a[-1:] for name, a in columns.items()}}

    def _deviation(self, offset: int, q, T, point_kinds) -> np.ndarray:
        """Deviation of the block's points from their CL points (the block's own, or, ``whole``, the
        toolpath matched to the whole program); the CL point each is matched to."""
        toolpath = self.toolpath if self.whole else self.toolpath.subset(slice(offset, offset + len(q)))
        self.single_row |= any(np.count_nonzero(point_kinds == kind_of) == 1 for kind_of in QUANTISED)
        deviation = match_toolpath(self.profile, q, T, toolpath, point_kinds, self.limits)
        self.matching, self.deviation_notes = deviation.matching, deviation.notes
        for kind_of, (low, high) in deviation.tol_range.items():
            was = self.tol_range.get(kind_of, (low, high))
            self.tol_range[kind_of] = (np.minimum(was[0], low), np.maximum(was[1], high))
        self.deviation.add(offset, deviation, self.where)
        self._keep(**{name: getattr(deviation, name) for name in ("position_error", "axis_error", "position_tol",
                                                                   "angle_tol")})
        return deviation.matched if self.whole else deviation.matched + offset

    def _keep(self, **arrays) -> None:
        """The block's :class:`CheckResult` arrays, when they are kept."""
        if self.arrays is not None:
            for name, a in arrays.items():
                self.arrays[name].append(a)

    def array(self, name: str) -> np.ndarray:
        """The kept array ``name`` of the whole program."""
        parts = self.arrays[name]
        return parts[0] if len(parts) == 1 else np.concatenate(parts)

    def summary_fields(self) -> dict:
        """The :class:`CheckSummary` fields but ``n_points``, from all the blocks."""
        where, toolpath = self.where, self.toolpath
        notes = self.reading.notes(self.profile)
        rows = []
        if toolpath is not None:
            notes += [*self.deviation_notes, *limit_notes(self.tol_range)]
            rows += self.deviation.rows(where)
        rows += self.margins.rows(where)
        rows += self.singular.rows(where)
        notes += self.margin_notes.notes(where)
        rows.append(self.step.row(where))
        rows += self.speeds.rows(where)
        if toolpath is not None:
            rows.append(self.feed.row(where))
        rows += self.sweeps.rows(where)
        if self.reorientations:
            notes.append(f"{self.reorientations} linear move(s) only turn the tool; their joint speed depends on "
                         f"the controller's orientation speed and is not checked")
        rows += controller_rows(self.profile, self.files, self.reading.headers, self.counts)
        positions = (next(iter(self.positions)) if len(self.positions) == 1 else "mixed") if self.positions \
            else "none"
        cycle_time = float("inf") if self.unrunnable else float(np.concatenate(self.segment_time).sum())
        return dict(program=str(self.path), robot=self.profile.name, files=tuple(str(f) for f in self.files),
                    positions=positions, cycle_time=cycle_time, rows=tuple(rows), notes=tuple(notes),
                    limits=self.limits)


def _singularity_measures(profile, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(n,) wrist and (n,) elbow singularity measures (0 singular, 1 far) of the joints ``q``."""
    from robopp.robot.kinematics import elbow_singularity_measure, wrist_singularity_measure

    if not len(q):
        return np.zeros(0), np.zeros(0)
    return (np.asarray(wrist_singularity_measure(profile.kinematics, q), float).reshape(-1),
            np.asarray(elbow_singularity_measure(profile.kinematics, q), float).reshape(-1))
