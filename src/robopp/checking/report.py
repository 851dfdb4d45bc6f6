"""The check's table: one :class:`CheckRow` per check, the :class:`CheckResult` (and its
:class:`CheckSummary`), and the notes.

Each tally (``*Rows``, ``*Row``) takes one kind of measurement of a program block by block (points
``offset``.. of it, :func:`robopp.checking.check_program`) and turns those of all the blocks into rows
with the worst value, its limit, where it is (:class:`Locator`: ``point i (FILE move k)``) and the first
:data:`MAX_LISTED` violations: the worst point and the violations of the whole arrays at once
(:class:`Worst`). The notes say what is not a violation but worth knowing (soft margins, matching,
instructions left out).
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from robopp.checking.sweeps import JointSweeps
from robopp.limits import DEFAULT_LIMITS, STEP_TOLERANCE, Limits, step_bound
from robopp.robot.cell import replaces
from robopp.toolpath import MotionKind, Toolpath

__all__ = ["CheckRow", "CheckResult", "CheckSummary", "MAX_LISTED", "Locator", "Worst", "DeviationRows", "MarginRows",
           "SingularityRows", "StepRow", "SpeedRows", "FeedRow", "SweepRows", "controller_rows", "MarginNotes",
           "ReadingNotes"]

#: Largest number of individual violations listed per check in a report.
MAX_LISTED = 50


@dataclass(frozen=True, slots=True)
class CheckRow:
    """One line of the check table.

    Attributes
    ----------
    check : str
        What was checked, with its unit (``"deviation position [mm]"``).
    worst : float or None
        The worst value found, in the unit of ``check`` (None when there is nothing to measure).
    limit : str
        The threshold, as text (``"<= 0.0100"``).
    point : int or None
        Index of the worst point in execution order (0-based).
    where : str
        File and move number of the worst point, or other detail.
    violations : int
        How many points (or items) break the limit.
    messages : tuple of str
        The first :data:`MAX_LISTED` violations, each naming its place and numbers.
    """

    check: str
    worst: float | None
    limit: str
    point: int | None
    where: str
    violations: int
    messages: tuple[str, ...] = ()

    @property
    def ok(self) -> bool:
        return self.violations == 0


class _Verdict:
    """``ok`` of a check's ``rows``: shared by :class:`CheckResult` and :class:`CheckSummary`."""

    __slots__ = ()

    @property
    def ok(self) -> bool:
        """True when no row has a violation."""
        return all(row.ok for row in self.rows)


@dataclass(frozen=True, slots=True)
class CheckResult(_Verdict):
    """Everything :func:`robopp.checking.check_program` measured.

    Attributes
    ----------
    program : str
        The main program's path.
    robot : str
        Profile name.
    files : tuple of str
        Every file read, main first.
    positions : str
        ``"pulse"``, ``"joint"`` or ``"cartesian"`` (of the files with motion).
    q : ndarray, shape (n, 6)
        Joint angles [rad], URDF convention, in execution order.
    kind : ndarray, shape (n,)
        MotionKind per point.
    position_error, axis_error : ndarray, shape (n,), or None
        Deviation from the CL points [m], [rad] (None without a toolpath).
    position_tol, angle_tol : ndarray, shape (n,), or None
        The thresholds used per point [m], [rad].
    matching : str or None
        ``"point by point"`` or ``"nearest CL segment (program n points, CL m points)"``.
    margin : ndarray, shape (n, 6)
        Distance of each joint from its nearer limit [rad] (negative: outside).
    wrist, elbow : ndarray, shape (n,)
        Singularity measures (0 singular, 1 far), see the kinematics module.
    speed_ratio : ndarray, shape (n,)
        Largest joint speed over its limit on the move ending at each point (0 for the first).
    tcp_speed : ndarray, shape (n,)
        Programmed TCP speed of linear moves [m/s] (NaN for joint moves).
    cl_feed : ndarray, shape (n,), or None
        CAM feed of the CL point each linear move is matched to [m/s] (NaN for joint moves and
        rapid CL points; None without a toolpath).
    sweeps : JointSweeps
        TCP path of every joint move.
    cycle_time : float
        Replayed duration of the motion [s].
    rows : tuple of CheckRow
        The table, in order.
    notes : tuple of str
        Things the reader should know (matching mode, unchecked items).
    limits : Limits
        The limits checked against (for the plot's limit lines).
    """

    program: str
    robot: str
    files: tuple[str, ...]
    positions: str
    q: np.ndarray
    kind: np.ndarray
    position_error: np.ndarray | None
    axis_error: np.ndarray | None
    position_tol: np.ndarray | None
    angle_tol: np.ndarray | None
    matching: str | None
    margin: np.ndarray
    wrist: np.ndarray
    elbow: np.ndarray
    speed_ratio: np.ndarray
    tcp_speed: np.ndarray
    cl_feed: np.ndarray | None
    sweeps: JointSweeps
    cycle_time: float
    rows: tuple[CheckRow, ...]
    notes: tuple[str, ...] = field(default_factory=tuple)
    limits: Limits = DEFAULT_LIMITS

    @property
    def n_points(self) -> int:
        return len(self.q)

    def table(self) -> str:
        """The rows as a fixed-width text table."""
        header = ("check", "worst", "limit", "where", "result")
        body = []
        for row in self.rows:
            worst = "-" if row.worst is None else f"{row.worst:.4f}"
            result = "ok" if row.ok else f"FAIL ({row.violations})"
            body.append((row.check, worst, row.limit, row.where, result))
        widths = [max(len(r[i]) for r in [header, *body]) for i in range(5)]
        lines = [f"{self.program}: {self.n_points} points in {len(self.files)} file(s), robot {self.robot}, "
                 f"{self.positions} positions, replayed cycle time {self.cycle_time:.1f} s"]
        lines += [f"  note: {note}" for note in self.notes]
        lines.append("  ".join(h.ljust(w) for h, w in zip(header, widths)).rstrip())
        lines.append("  ".join("-" * w for w in widths))
        lines += ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in body]
        lines.append("result: " + ("ok" if self.ok else
                                   f"{sum(not r.ok for r in self.rows)} check(s) violated"))
        return "\n".join(lines)

    def to_dict(self) -> dict:
        """JSON-ready summary: the rows with their violations, and per-check extremes."""
        def fmt(v):
            return None if v is None or not np.isfinite(v) else float(v)

        return {
            "program": self.program,
            "robot": self.robot,
            "files": list(self.files),
            "positions": self.positions,
            "points": self.n_points,
            "matching": self.matching,
            "cycle_time_s": fmt(self.cycle_time),
            "ok": self.ok,
            "notes": list(self.notes),
            "checks": [{"check": r.check, "worst": fmt(r.worst), "limit": r.limit, "point": r.point,
                        "where": r.where, "violations": r.violations, "ok": r.ok,
                        "messages": list(r.messages)} for r in self.rows],
            "max_position_error_mm": None if self.position_error is None or not self.n_points
            else float(1e3 * self.position_error.max()),
            "max_axis_error_deg": None if self.axis_error is None or not self.n_points
            else float(np.degrees(self.axis_error.max())),
            "min_joint_margin_deg": [fmt(v) for v in np.degrees(self.margin.min(axis=0, initial=np.inf))],
            "min_wrist_measure": fmt(self.wrist.min(initial=np.inf)),
            "min_elbow_measure": fmt(self.elbow.min(initial=np.inf)),
            "max_joint_speed_ratio": fmt(self.speed_ratio.max(initial=0.0)),
            "max_joint_move_sweep_mm": fmt(1e3 * np.nanmax(self.sweeps.sweep, initial=-np.inf)),
            "max_joint_move_dip_mm": fmt(1e3 * np.nanmax(self.sweeps.dip, initial=-np.inf)),
            "max_joint_move_step_deg": fmt(np.degrees(np.nanmax(self.sweeps.step, initial=-np.inf))),
        }


@dataclass(frozen=True, slots=True)
class CheckSummary(_Verdict):
    """What :func:`robopp.checking.check_program_summary` found: a :class:`CheckResult` without its
    per-point arrays (the attributes are those of the same name there).

    Attributes
    ----------
    program, robot, files, positions, cycle_time, rows, notes, limits
        As :class:`CheckResult`.
    n_points : int
        Points of the motion.
    """

    program: str
    robot: str
    files: tuple[str, ...]
    positions: str
    n_points: int
    cycle_time: float
    rows: tuple[CheckRow, ...]
    notes: tuple[str, ...] = field(default_factory=tuple)
    limits: Limits = DEFAULT_LIMITS



class Locator:
    """point index -> 'FILE move k' (1-based move number within its file) of the files with motion
    :meth:`add` ed so far, in execution order."""

    def __init__(self):
        self.names, self.starts = [], [0]

    def add(self, file: Path, n_points: int) -> None:
        self.names.append(file.name)
        self.starts.append(self.starts[-1] + n_points)

    def __call__(self, i: int) -> str:
        k = min(bisect.bisect_right(self.starts, i) - 1, len(self.names) - 1)
        return f"point {i} ({self.names[k]} move {i - self.starts[k] + 1})"


# ----------------------------------------------------------------------------- rows, block by block

class Worst:
    """The worst of a measure over blocks of points where ``np.argmax`` (``lowest``: ``np.argmin``) of the
    whole array finds it (the first of equal values, the first NaN), with what its row says of it; and
    the violations: how many, with the messages of the first :data:`MAX_LISTED`."""

    def __init__(self, lowest: bool = False):
        self.lowest, self.score, self.kept, self.count, self.messages = lowest, None, None, 0, []

    def add(self, score: np.ndarray, bad: np.ndarray, keep, message) -> None:
        """``score`` (k,) and ``bad`` (k,) bool of a block's points; ``keep(i)``: what the row takes of
        point ``i`` of the block if it is the worst; ``message(i)``: the text of violation ``i``."""
        if len(score):
            i = int(np.argmin(score) if self.lowest else np.argmax(score))
            if self.score is None or replaces(score[i], self.score, lowest=self.lowest):
                self.score, self.kept = score[i], keep(i)
        found = np.flatnonzero(bad)
        self.messages += [message(int(i)) for i in found[:MAX_LISTED - len(self.messages)]]
        self.count += len(found)


class _Range:
    """Smallest and largest value over blocks (NaN if any is), and the first."""

    def __init__(self):
        self.first = self.low = self.high = None

    def add(self, values: np.ndarray) -> None:
        if len(values):
            low, high = values.min(), values.max()
            self.first = values[0] if self.first is None else self.first
            self.low, self.high = (low, high) if self.low is None else (np.minimum(self.low, low),
                                                                       np.maximum(self.high, high))


class _RatioRow:
    """A row for a value with a per-point limit: the worst is the point nearest its limit."""

    def __init__(self, check: str, what: str):
        self.check, self.what, self.worst, self.limit = check, what, Worst(), _Range()

    def add(self, offset: int, value: np.ndarray, limit: np.ndarray, where) -> None:
        ratio = value / limit
        self.worst.add(ratio, ratio > 1.0, lambda i: (offset + i, value[i], limit[i]),
                       lambda i: f"{where(offset + i)}: {value[i]:.4f} {self.what} (limit {limit[i]:.4f})")
        self.limit.add(limit)

    def row(self, where) -> CheckRow:
        if self.limit.first is None:
            return CheckRow(self.check, None, "-", None, "", 0)
        worst, value, limit = self.worst.kept
        low, high = self.limit.low, self.limit.high
        same = high - low < 1e-12 * max(1.0, float(high))
        text = f"<= {self.limit.first:.4f}" if same else f"<= {limit:.4f} here ({low:.4f}..{high:.4f})"
        return CheckRow(self.check, float(value), text, worst, where(worst), self.worst.count,
                        tuple(self.worst.messages))


class DeviationRows:
    """Position [mm] and tool-axis [deg] deviation from the CL points (:class:`robopp.checking.match.Deviation`)."""

    def __init__(self):
        self.position = _RatioRow("deviation position [mm]", "from its CL point")
        self.axis = _RatioRow("deviation tool axis [deg]", "tool axis off")

    def add(self, offset: int, deviation, where) -> None:
        self.position.add(offset, 1e3 * deviation.position_error, 1e3 * deviation.position_tol, where)
        self.axis.add(offset, np.degrees(deviation.axis_error), np.degrees(deviation.angle_tol), where)

    def rows(self, where) -> list[CheckRow]:
        return [self.position.row(where), self.axis.row(where)]


class MarginRows:
    """One row per joint: its smallest margin to the joint limits [deg] (negative: outside)."""

    def __init__(self, profile):
        self.q_min, self.q_max = np.asarray(profile.q_min, float), np.asarray(profile.q_max, float)
        self.worst = [Worst(lowest=True) for _ in range(6)]

    def add(self, offset: int, q: np.ndarray, margin: np.ndarray, where) -> None:
        """``margin`` (k, 6) [rad] of the joints ``q`` (k, 6) [rad] of points ``offset``.."""
        for j, worst in enumerate(self.worst):
            values = np.degrees(margin[:, j])
            worst.add(values, margin[:, j] < 0.0, lambda i: (offset + i, values[i]),
                      lambda i: f"{where(offset + i)}: J{j + 1} = {np.degrees(q[i, j]):.3f}° outside "
                                f"[{np.degrees(self.q_min[j]):.3f}, {np.degrees(self.q_max[j]):.3f}]°")

    def rows(self, where) -> list[CheckRow]:
        rows = []
        for j, worst in enumerate(self.worst):
            at, value = worst.kept or (None, None)
            rows.append(CheckRow(f"joint margin J{j + 1} [deg]", None if at is None else float(value), ">= 0", at,
                                 "" if at is None else where(at), worst.count, tuple(worst.messages)))
        return rows


class SingularityRows:
    """The wrist and elbow singularity measures against their floors."""

    def __init__(self, limits: Limits):
        self.checks = [(label, floor, Worst(lowest=True)) for label, floor in
                       (("wrist |sin θ5|", limits.wrist_floor), ("elbow measure", limits.elbow_floor))]

    def add(self, offset: int, wrist: np.ndarray, elbow: np.ndarray, where) -> None:
        for (label, floor, worst), measure in zip(self.checks, (wrist, elbow)):
            worst.add(measure, measure < math.sin(floor) - 1e-12, lambda i: (offset + i, measure[i]),
                      lambda i: f"{where(offset + i)}: {label} = {measure[i]:.4f} within {math.degrees(floor):g}° "
                                f"of singular")

    def rows(self, where) -> list[CheckRow]:
        rows = []
        for label, floor, worst in self.checks:
            at, value = worst.kept or (None, None)
            rows.append(CheckRow(f"singularity {label}", None if at is None else float(value),
                                 f">= {math.sin(floor):.4f} ({math.degrees(floor):g}°)", at,
                                 "" if at is None else where(at), worst.count, tuple(worst.messages)))
        return rows


class StepRow:
    """Largest joint change of each linear move over its bound (:func:`robopp.limits.step_bound`)."""

    def __init__(self, profile, limits: Limits):
        self.profile, self.limits, self.worst, self.linear = profile, limits, Worst(), False

    def add(self, offset: int, q, kind, T_user_tcp, where) -> None:
        """The moves ending at points 1.. of the joints ``q`` (k, 6) [rad], kinds and TCP poses (k, 4, 4)
        [m] of points ``offset``.. (point 0 the one before the block, or the program's first)."""
        from robopp.robot.conventions import controller_from_joints

        at = np.flatnonzero(np.asarray(kind)[1:] == MotionKind.FEED)
        if not len(at):
            return
        self.linear = True
        qc = controller_from_joints(self.profile, q)
        step = np.abs(qc[at + 1] - qc[at])
        change, joint = step.max(axis=1), np.argmax(step, axis=1)
        bound = step_bound(T_user_tcp[:, :3, 3], T_user_tcp[:, :3, 2], self.limits)[at]
        ratio = change / (bound + STEP_TOLERANCE)
        point = offset + 1 + at
        self.worst.add(ratio, ratio > 1.0, lambda k: (int(point[k]), ratio[k], joint[k]),
                       lambda k: f"{where(int(point[k]))}: J{joint[k] + 1} moves {np.degrees(change[k]):.2f}° from "
                                 f"the point before, bound {np.degrees(bound[k]):.2f}°")

    def row(self, where) -> CheckRow:
        text = (f"<= 1 (bound {math.degrees(self.limits.max_joint_step):g}° per "
                f"{1e3 * self.limits.step_length:g} mm)")
        if not self.linear:
            return CheckRow("joint step / bound", None, text, None, "", 0)
        at, ratio, joint = self.worst.kept
        return CheckRow("joint step / bound", float(ratio), text, at, f"{where(at)} J{joint + 1}", self.worst.count,
                        tuple(self.worst.messages))


#: The name of the check row of the joints' replayed speeds over their limits.
JOINT_SPEED_CHECK = "joint speed / limit"


class SpeedRows:
    """Joint speed over its limit and TCP speed [mm/s] of the replayed program
    (:class:`robopp.checking.replay.ReplayedSpeeds`)."""

    def __init__(self, profile, limits: Limits):
        self.profile, self.limits, self.joint, self.tcp, self.linear = profile, limits, Worst(), Worst(), False

    def add(self, offset: int, ratio, worst_joint, tcp_speed, where) -> None:
        """Speed ratio (k,), its joint (k,) and TCP speed (k,) [m/s] of points ``offset``.."""
        dq_max = self.profile.dq_max
        self.joint.add(ratio, ratio > self.limits.speed_ratio, lambda i: (offset + i, ratio[i], worst_joint[i]),
                       lambda i: f"{where(offset + i)}: J{worst_joint[i] + 1} at {ratio[i]:.3f} × its limit "
                                 f"{np.degrees(dq_max[worst_joint[i]]):.1f}°/s")
        linear = np.isfinite(tcp_speed)
        self.linear |= bool(linear.any())
        tcp_ratio = np.where(linear, tcp_speed / self.profile.tcp_speed_max, 0.0)
        self.tcp.add(np.where(linear, tcp_speed, -np.inf), tcp_ratio > self.limits.speed_ratio,
                     lambda i: (offset + i, tcp_speed[i]),
                     lambda i: f"{where(offset + i)}: V = {1e3 * tcp_speed[i]:.1f} mm/s")

    def rows(self, where) -> list[CheckRow]:
        at, ratio, joint = self.joint.kept or (None, None, None)
        joint_row = CheckRow(
            JOINT_SPEED_CHECK, None if at is None else float(ratio), f"<= {self.limits.speed_ratio:g}",
            at, "" if at is None else f"{where(at)} J{joint + 1}", self.joint.count, tuple(self.joint.messages))
        at, speed = self.tcp.kept if self.linear else (None, None)
        tcp_row = CheckRow(
            "TCP speed [mm/s]", None if at is None else float(1e3 * speed),
            f"<= {1e3 * self.profile.tcp_speed_max * self.limits.speed_ratio:g}", at,
            "" if at is None else where(at), self.tcp.count, tuple(self.tcp.messages))
        return [joint_row, tcp_row]


class FeedRow:
    """Programmed TCP speed of linear moves against the CAM feed of their CL point [%]."""

    def __init__(self, toolpath: Toolpath, excess: float):
        self.line, self.source = np.asarray(toolpath.source_line), Path(toolpath.source).name
        self.excess, self.worst, self.known = excess, Worst(), False

    def add(self, offset: int, tcp_speed, cl_feed, matched, where) -> None:
        """TCP speeds [m/s] of points ``offset``.., the CAM feed [m/s] of the CL points ``matched`` to them."""
        known = np.isfinite(tcp_speed) & np.isfinite(cl_feed) & (np.nan_to_num(cl_feed) > 0)
        over = np.full(len(tcp_speed), -np.inf)
        over[known] = 100.0 * (tcp_speed[known] / cl_feed[known] - 1.0)
        self.known |= bool(known.any())
        line = self.line[matched]
        self.worst.add(over, over > 100.0 * self.excess, lambda i: (offset + i, over[i], line[i]),
                       lambda i: f"{where(offset + i)}: V = {1e3 * tcp_speed[i]:.2f} mm/s, CL feed "
                                 f"{1e3 * cl_feed[i]:.2f} mm/s ({self.source} line {line[i]}), {over[i]:+.2f} %")

    def row(self, where) -> CheckRow:
        limit = f"<= {100.0 * self.excess:g}"
        if not self.known:
            return CheckRow("feed speed over CL feed [%]", None, limit, None, "", 0)
        at, over, line = self.worst.kept
        return CheckRow("feed speed over CL feed [%]", float(over), limit, at,
                        f"{where(at)}, {self.source} line {line}", self.worst.count, tuple(self.worst.messages))


class SweepRows:
    """Rows for the joint-move sweep, dip and largest joint change (:class:`JointSweeps`)."""

    def __init__(self, limits: Limits):
        self.limits, self.sweep, self.dip, self.step = limits, Worst(), Worst(), Worst()

    def add(self, offset: int, sweeps: JointSweeps, where) -> None:
        limits = self.limits
        moves = np.flatnonzero(np.isfinite(sweeps.sweep))
        sweep_limit = np.maximum(limits.sweep_limit, limits.sweep_ratio * sweeps.length)

        def detail(k: int) -> str:
            i = moves[k]
            return (f"{where(offset + int(i))}: joint move from point {offset + i - 1} goes "
                    f"{1e3 * sweeps.sweep[i]:.1f} mm off its {1e3 * sweeps.length[i]:.1f} mm chord (limit "
                    f"{1e3 * sweep_limit[i]:.1f}) and {1e3 * sweeps.dip[i]:.2f} mm below its lower end along the "
                    f"tool axis (limit {1e3 * limits.dip_limit:g}); largest step J{sweeps.step_joint[i] + 1} "
                    f"{np.degrees(sweeps.step[i]):.1f}°")

        def point(values):
            return lambda k: (offset + int(moves[k]), values[moves[k]])

        ratio, dip = sweeps.sweep[moves] / sweep_limit[moves], sweeps.dip[moves]
        self.sweep.add(ratio, ratio > 1.0, point(sweeps.sweep), detail)
        self.dip.add(dip, dip > limits.dip_limit, point(sweeps.dip), detail)
        self.step.add(sweeps.step[moves], np.zeros(0, bool),
                      lambda k: (offset + int(moves[k]), sweeps.step[moves[k]], sweeps.step_joint[moves[k]]), detail)

    def rows(self, where) -> list[CheckRow]:
        limits = self.limits
        sweep_text = f"<= max({1e3 * limits.sweep_limit:g}, {limits.sweep_ratio:g} × chord)"
        dip_text = f"<= {1e3 * limits.dip_limit:g} below lower end"
        if self.sweep.kept is None:
            return [CheckRow("joint move sweep [mm]", None, sweep_text, None, "", 0),
                    CheckRow("joint move dip [mm]", None, dip_text, None, "", 0),
                    CheckRow("joint move largest step [deg]", None, "reported", None, "", 0)]
        (i_sweep, sweep), (i_dip, dip), (i_step, step, joint) = self.sweep.kept, self.dip.kept, self.step.kept
        return [
            CheckRow("joint move sweep [mm]", float(1e3 * sweep), sweep_text, i_sweep, where(i_sweep),
                     self.sweep.count, tuple(self.sweep.messages)),
            CheckRow("joint move dip [mm]", float(1e3 * dip), dip_text, i_dip, where(i_dip), self.dip.count,
                     tuple(self.dip.messages)),
            CheckRow("joint move largest step [deg]", float(np.degrees(step)), "reported", i_step,
                     f"{where(i_step)} J{joint + 1}", 0),
        ]


def controller_rows(profile, files, reads, n_points) -> list[CheckRow]:
    """Names (length, characters), positions per program and number formats (the emitter's ``lint``)
    of each file against the controller: one row each. ``reads``: what each file read (its
    :meth:`robopp.emit.ReadProgram.header` will do), ``n_points``: the points of each."""
    from robopp.emit import emitter_for, get_emitter

    found: dict[str, list[str]] = {"names": [], "points per program": [], "number formats": []}
    emitter = get_emitter(files[0].suffix) if files else emitter_for(profile.controller)
    if emitter.name_setting is None:
        emitter = emitter_for(profile.controller)
    name_max = int(profile.setting(emitter.name_setting))
    max_points = int(profile.setting("max_points"))
    longest = most = 0
    lint_emitters: dict[str, object] = {}           # by suffix: get_emitter looks through the entry points
    for file, read, count in zip(files, reads, n_points):
        name = read.name
        longest = max(longest, len(name))
        if len(name) > name_max:
            found["names"].append(f"{file.name}: name '{name}' has {len(name)} characters, the controller "
                                  f"takes {name_max}")
        if not emitter.name_ok(name):
            found["names"].append(f"{file.name}: name '{name}' has characters outside {emitter.name_charset}")
        n_pos = read.n_positions if read.n_positions is not None else count
        most = max(most, n_pos)
        if n_pos > max_points:
            found["points per program"].append(f"{file.name}: {n_pos} positions, max_points is {max_points}")
        suffix = file.suffix.lower()
        if suffix not in lint_emitters:
            lint_emitters[suffix] = get_emitter(suffix)
        found["number formats"] += _lint(profile, file, lint_emitters[suffix])
    worst = {"names": float(longest), "points per program": float(most), "number formats": None}
    limit = {"names": f"<= {name_max} chars, {emitter.name_charset}", "points per program": f"<= {max_points}",
             "number formats": "range, decimals"}
    return [CheckRow(f"controller {check}", worst[check], limit[check], None, f"{len(files)} file(s)",
                     len(messages), tuple(messages[:MAX_LISTED])) for check, messages in found.items()]


def _lint(profile, file: Path, emitter) -> list[str]:
    """The number formats the program file and its companions break (``emitter``'s ``lint``, the
    emitter of the file's suffix)."""
    if emitter.lint is None:
        return []
    found = []
    for each in (file, *emitter.companion_files(file).values()):
        text = each.read_text(encoding="latin-1").replace("\r\n", "\n").split("\n")
        found += [f"{each.name}: {message}" for message in emitter.lint(text, profile)]
    return found


# ----------------------------------------------------------------------------- notes

class MarginNotes:
    """Notes on poses inside the soft margins (not violations: the planner prices them), from the
    joints' distances from their limits (k, 6) [rad] and the wrist and elbow singularity measures (k,)
    of each block (:func:`robopp.redundancy.messages.incursions_of_measures`)."""

    def __init__(self, limits: Limits):
        self.limits, self.found = limits, {}

    def add(self, offset: int, margin: np.ndarray, wrist: np.ndarray, elbow: np.ndarray) -> None:
        from robopp.redundancy.messages import incursions_of_measures

        for name, info in incursions_of_measures(margin, wrist, elbow, self.limits).items():
            count, closest, at, _ = self.found.get(name, (0, None, None, info["margin"]))
            if info["at"] is not None and (closest is None or replaces(info["closest"], closest, lowest=True)):
                closest, at = info["closest"], offset + info["at"]
            self.found[name] = (count + len(info["points"]), closest, at, info["margin"])

    def notes(self, where) -> list[str]:
        return [f"{count} point(s) inside the {name} margin ({math.degrees(margin):g}°), closest "
                f"{math.degrees(closest):.1f}° at {where(at)}"
                for name, (count, closest, at, margin) in self.found.items() if count]


class ReadingNotes:
    """What the reader saw that the user should know, from the files :meth:`add` ed: mixed position
    kinds, the user frames and tools the positions use, instructions left out, the emitter's own notes
    (``reading_notes``, of the files' :meth:`robopp.emit.ReadProgram.header`)."""

    def __init__(self):
        self.kinds, self.frames, self.tools, self.headers = {}, set(), set(), []

    def add(self, read) -> None:
        self.headers.append(read.header())
        if not read.n_points:
            return
        kinds = read.kinds().astype(str)
        for kind, count in zip(*np.unique(kinds, return_counts=True)):
            self.kinds[str(kind)] = self.kinds.get(str(kind), 0) + int(count)
        if read.frames is not None:
            self.frames.update(np.asarray(read.frames)[kinds == "cartesian"].astype(int).tolist())
        if read.tools is not None:
            self.tools.update(np.asarray(read.tools).astype(int).tolist())

    def notes(self, profile) -> list[str]:
        from robopp.emit import emitter_for

        notes = []
        if len(self.kinds) > 1:
            notes.append("mixed positions: " + ", ".join(f"{self.kinds[k]} {k}" for k in sorted(self.kinds)))
        emitter = emitter_for(profile.controller)
        frames_note = _frames_note(profile, emitter, sorted(self.frames), sorted(self.tools))
        if frames_note:
            notes.append(frames_note)
        ignored: dict[str, int] = {}
        for r in self.headers:
            for word, count in r.ignored:
                ignored[word] = ignored.get(word, 0) + count
        if ignored:
            notes.append("instructions without motion, not checked: "
                         + ", ".join(f"{count} × {word}" for word, count in sorted(ignored.items())))
        if emitter.reading_notes is not None:
            notes += emitter.reading_notes(profile, tuple(self.headers))
        return notes


def _frames_note(profile, emitter, frames: list[int], tools: list[int]) -> str | None:
    """'positions in user frame 2, tool 3' when the positions use other frames or tools than the cell's
    (``frames``: the user frames of the Cartesian positions, ``tools``: the tools, each sorted once)."""
    own = profile.controller_settings
    frame_key, tool_key = emitter.cell_numbers or (None, None)
    own_frames = {own.get(frame_key)}
    own_tools = {own.get(tool_key), -1}
    if not (len(frames) > 1 or len(tools) > 1 or set(frames) - own_frames or set(tools) - own_tools):
        return None
    named = [("robot frame" if f < 0 else f"user frame {f}") for f in frames]
    named += [f"tool {t}" for t in tools if t >= 0]
    return "positions in " + ", ".join(named)
