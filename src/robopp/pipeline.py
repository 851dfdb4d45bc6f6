"""The convert pipeline: CL text -> toolpath -> poses -> timing -> controller program.

Shared by ``robopp convert``, ``post`` and ``batch``. Reads no files but through the parsers
and writes none but through the emitters' writer.
"""

from __future__ import annotations

import logging
import math
import os
import re
import stat
import time
import warnings
from dataclasses import dataclass, field, replace
from datetime import datetime, timezone
from pathlib import Path
from typing import Callable, Iterable

import numpy as np

from robopp.errors import ParseError, RobotppError, TimingError
from robopp.limits import DEFAULT_LIMITS, Limits
from robopp.program import RobotProgram
from robopp.toolpath import MotionKind, Toolpath

__all__ = ["ConvertOptions", "ConvertResult", "read_toolpath", "toolpath_format", "convert_toolpath",
           "convert_source", "read_source", "input_date", "program_emitter", "render_checked", "grouped_warnings",
           "reissue_warnings", "STAGES"]

_log = logging.getLogger(__name__)

CLS_SUFFIXES = (".cls", ".clsf", ".apt", ".aptsource", ".cl")
GCODE_SUFFIXES = (".nc", ".gcode", ".ngc", ".tap", ".mpf", ".cnc", ".g", ".iso")


@dataclass(frozen=True, slots=True)
class ConvertOptions:
    """Choices of ``robopp convert`` in SI units.

    Attributes
    ----------
    objective : str
        ``"stiffness"``, ``"stiffness-min"``, ``"min-rotation"`` or ``"fixed"`` (see
        :mod:`robopp.redundancy`).
    gamma : float
        γ [rad] for ``fixed``, start value for ``min-rotation``.
    stiff_dir : ndarray, shape (3,), or None
        Direction (workpiece frame) to be stiff in instead of the feed direction.
    limits : Limits
        Every limit the program must respect (:mod:`robopp.limits`): the planner plans
        within them and the program is checked against them before it is written.
    chord_tol : float or None
        Arc expansion tolerance [m]; None: the file's own.
    machine : str or None
        Machine layout for 5-axis G-code rotary words.
    cartesian : bool
        Yaskawa: ``///RECTAN`` positions instead of pulses.
    joints : bool
        Fanuc: joint positions instead of Cartesian P[n].
    max_points : int or None
        Points per program before it is split; None: the profile's.
    tcp_acc_max : float or None
        TCP acceleration limit along feed moves [m/s^2]; None: joint limits only.
    work_offset : ndarray, shape (4, 4), or None
        G-code: where the program's work offset G54 sits in the workpiece frame [m] (a post
        writes coordinates in its machine coordinate system; NX: the CLS's ``MSYS``). None:
        G54 is the workpiece frame.
    auto_frame : bool
        Place the part first (:func:`robopp.placement.place`, ``--frame auto``): the workpiece
        frame of the profile is replaced by the best one found for the objective (the stiffness
        objectives; ``stiffness`` for the others).
    """

    objective: str = "stiffness"
    gamma: float = 0.0
    stiff_dir: np.ndarray | None = None
    limits: Limits = DEFAULT_LIMITS
    chord_tol: float | None = None
    machine: str | None = None
    cartesian: bool = False
    joints: bool = False
    max_points: int | None = None
    tcp_acc_max: float | None = None
    work_offset: np.ndarray | None = None
    auto_frame: bool = False


@dataclass(frozen=True, slots=True)
class ConvertResult:
    """What a conversion made: the program texts by name (main first), and the pieces behind them.

    ``toolpath`` is the path the program follows: the CL points and any via points added to
    rapids (:mod:`robopp.rapids`); ``selection`` and ``timing`` are on its points.
    ``check_rows`` is the table of the program's own check (:func:`robopp.verify.check_rendered`),
    every row passed; its per-point arrays are not kept (~200 B a point): ``robopp.check`` of the
    written files gives them.
    """

    files: dict[str, str]
    program: RobotProgram
    selection: object
    timing: object
    report: dict = field(default_factory=dict)
    toolpath: Toolpath | None = None
    check_rows: tuple = ()
    profile: object = None          # the robot and cell the program was made for (with --frame auto: the placed one)


def toolpath_format(name: str, text: str | None = None) -> str:
    """``"cls"`` or ``"gcode"`` from the file suffix, else from the text."""
    suffix = Path(name).suffix.lower()
    if suffix in CLS_SUFFIXES:
        return "cls"
    if suffix in GCODE_SUFFIXES:
        return "gcode"
    if text is not None and re.search(r"^\s*(GOTO|TOOL PATH|FEDRAT|MSYS)\s*/", text, re.MULTILINE | re.IGNORECASE):
        return "cls"
    return "gcode"


def read_toolpath(text: str, *, source: str, options: ConvertOptions = ConvertOptions()) -> Toolpath:
    """Parse CLS or G-code text (format by ``source``'s suffix, else by content) into a Toolpath."""
    if toolpath_format(source, text) == "cls":
        from robopp.parse.cls import parse_cls

        return parse_cls(text, source=source, chord_tol=options.chord_tol)
    from robopp.parse.gcode import parse_gcode

    offsets = None if options.work_offset is None else {"G54": options.work_offset}
    return parse_gcode(text, source=source, machine=options.machine, chord_tol=options.chord_tol,
                       work_offsets=offsets)


def require_motion(toolpath: Toolpath) -> Toolpath:
    """The toolpath, refused (:class:`RobotppError` naming its file) when it has no CL point."""
    if toolpath.n_points == 0:
        raise RobotppError(f"{toolpath.source}: the toolpath has no motion (no GOTO / G0-G3 moves)")
    return toolpath


def program_name(path_or_name: str) -> str:
    """The program name a user expects from an output file name: its stem, upper case."""
    return Path(path_or_name).stem.upper()


def input_date(path: Path | None = None, *, fd: int | None = None) -> datetime:
    """The date a program header shows: when its input was last changed, in UTC.

    A file's modification time; for a stream (``fd``, e.g. 0 for stdin) the modification time
    when it is a regular file (a shell redirect ``< part.cls``), else ``SOURCE_DATE_EPOCH``
    when set (reproducible builds), else now. UTC, so the same input gives the same bytes in
    every time zone.
    """
    if path is not None:
        return datetime.fromtimestamp(int(Path(path).stat().st_mtime), timezone.utc).replace(tzinfo=None)
    if fd is not None:
        try:
            info = os.fstat(fd)
        except OSError:
            info = None
        if info is not None and stat.S_ISREG(info.st_mode):
            return datetime.fromtimestamp(int(info.st_mtime), timezone.utc).replace(tzinfo=None)
    epoch = os.environ.get("SOURCE_DATE_EPOCH")
    if epoch is not None:
        try:
            return datetime.fromtimestamp(int(epoch), timezone.utc).replace(tzinfo=None)
        except ValueError:
            raise RobotppError(f"SOURCE_DATE_EPOCH must be whole seconds since 1970, got {epoch!r}") from None
    return datetime.now(timezone.utc).replace(tzinfo=None, microsecond=0)


def _cell_comments(profile) -> list[str]:
    """The user frame and tool the positions assume, as the controller must have them set
    (mm, deg, fixed-axis XYZ): ``UF 1300,0,-100,0,0,0`` and ``UT 0,-150,250,90,0,0``."""
    from robopp.robot.transforms import xyzwpr_from_pose

    def short(T):
        return ",".join(f"{v:.6g}" for v in np.round(xyzwpr_from_pose(T), 3) + 0.0)

    return [f"UF {short(profile.T_base_workpiece)}", f"UT {short(profile.T_flange_tcp)}"]


#: Times a cut's segments are split where no pose keeps the joint-step bound, and into how many parts.
SPLIT_ROUNDS, SPLIT_PIECES = 3, 4


def _plan(profile, toolpath: Toolpath, options: ConvertOptions, gamma_map: bool):
    """Poses for the toolpath; where no pose keeps the joint-step bound between two CL points
    (a pass near a singularity), the segments around them are split on their straight lines
    (what the controller runs between the points) and the path planned again.

    Returns (toolpath with any points added, PoseSelection, notes).
    """
    from robopp.errors import StepBoundError
    from robopp.redundancy import select_poses
    from robopp.toolpath import subdivide

    notes, round_ = [], 0
    while True:
        try:
            selection = select_poses(profile, toolpath, objective=options.objective, gamma=options.gamma,
                                     stiff_dir=options.stiff_dir, limits=options.limits, gamma_map=gamma_map)
            return toolpath, selection, notes
        except StepBoundError as error:
            near = np.unique(np.clip(np.add.outer(np.asarray(error.indices), np.arange(-2, 4)).ravel(), 1,
                                     toolpath.n_points - 1))
            ends = near[toolpath.kind[near] == MotionKind.FEED]
            if round_ == SPLIT_ROUNDS or not len(ends):
                raise
            notes.append(f"{toolpath.where(int(ends[0]))}: {len(ends)} segment(s) split in {SPLIT_PIECES} on their "
                         f"straight lines, where the joints turn too fast between the CL points for the "
                         f"joint-step bound")
            toolpath = subdivide(toolpath, ends, SPLIT_PIECES)
            round_ += 1


#: The stages a conversion reports to its ``progress`` callback, in order (``placing the part``
#: only with ``--frame auto``).
STAGES = ("reading the toolpath", "placing the part", "comparing with a fixed γ", "choosing poses",
          "timing the motion", "writing and checking the program")


def _no_progress(stage: str) -> None:
    """The ``progress`` callback of a conversion nobody watches."""


def plan_motion(profile, toolpath: Toolpath, options: ConvertOptions = ConvertOptions(), *, gamma_map: bool = False,
                progress: Callable[[str], None] = _no_progress):
    """Poses (segments split where the joint-step bound needs it), via points on the rapids that
    need them (:mod:`robopp.rapids`) and the timing: everything of a conversion but the program.

    ``progress`` is called with the name of each stage (:data:`STAGES`) as it starts. Returns
    (toolpath with any added points, PoseSelection, notes, Timing). Raises what
    :func:`convert_toolpath` raises for these stages.
    """
    from robopp.rapids import add_via_points
    from robopp.timing import time_motion

    started = time.perf_counter()
    progress("choosing poses")
    toolpath, selection, notes = _plan(profile, toolpath, options, gamma_map)
    toolpath, selection, rapid_notes = add_via_points(profile, toolpath, selection, options.limits)
    _log.info("%s: poses chosen in %.1f s; timing the motion", toolpath.source, time.perf_counter() - started)
    progress("timing the motion")
    try:
        timing = time_motion(profile, selection.q, toolpath.kind, toolpath.feed,
                             T_flange_tcp=profile.T_flange_tcp, tcp_acc_max=options.tcp_acc_max,
                             source_line=toolpath.source_line,
                             operation=np.array([op.name for op in toolpath.operations] or [""],
                                                dtype=object)[toolpath.operation])
    except TimingError as error:        # name the file: the timing stage knows only lines
        raise TimingError(f"{toolpath.source}: {error.segment}", error.status, error.detail) from error
    return toolpath, selection, notes + rapid_notes, timing


def _margin_report(profile, toolpath: Toolpath, q: np.ndarray, limits: Limits) -> dict:
    """Per soft margin (joint, wrist, elbow): its size, how many points pass inside it, the
    closest [deg] and its point and source line (docs/architecture.md, Limits: margins are preferences)."""
    from robopp.redundancy import margin_incursions

    out = {}
    for name, info in margin_incursions(profile.kinematics, profile.q_min, profile.q_max, q, limits).items():
        at = info["at"]
        out[name] = {"margin_deg": math.degrees(info["margin"]), "points_inside": int(len(info["points"])),
                     "closest_deg": None if at is None else math.degrees(info["closest"]),
                     "closest_point": at, "closest_line": None if at is None else int(toolpath.source_line[at])}
    return out


def _comments(toolpath: Toolpath, profile, cycle_time: float) -> tuple[str, ...]:
    """Header comments: the source, the cycle time [s], the cell, the operations and their comments."""
    return tuple([f"robopp: {Path(toolpath.source).name}", f"cycle time {cycle_time:.1f} s"] + _cell_comments(profile)
                 + [c for op in toolpath.operations for c in (op.name, *op.comments)])


def warning_kind(text: str) -> str:
    """What a warning says with its particulars (the quoted texts) left out: the warnings of one
    kind (``comment cut to the controller's 32 characters: '…' -> '…'``) are shown as one line."""
    return re.sub(r"(?<!\w)'[^']*'(?!\w)", "'…'", text)       # not the ' of "controller's"


def _first_of_each_kind(texts: Iterable[str]) -> dict[str, tuple[str, int]]:
    """Per kind (:func:`warning_kind`), in order of first appearance: its first distinct text and how many there are."""
    kinds: dict[str, list] = {}
    for text in dict.fromkeys(texts):
        kinds.setdefault(warning_kind(text), []).append(text)
    return {kind: (found[0], len(found)) for kind, found in kinds.items()}


def _with_count(text: str, count: int) -> str:
    return text if count == 1 else f"{text} (and {count - 1} more like it)"


def grouped_warnings(texts: Iterable[str]) -> list[str]:
    """Distinct warning texts, one line per kind: the first, with ``(and N more like it)``."""
    return [_with_count(text, count) for text, count in _first_of_each_kind(texts).values()]


def reissue_warnings(caught) -> dict[str, warnings.WarningMessage]:
    """Show recorded warnings again, one line per kind (:func:`grouped_warnings`); returns them
    all, by message, for the report."""
    unique = {str(w.message): w for w in caught}
    for text, count in _first_of_each_kind(unique).values():
        warning = unique[text]
        message = warning.message if count == 1 else warning.category(_with_count(text, count))
        warnings.warn_explicit(message, warning.category, warning.filename, warning.lineno)
    return unique


def _check_feeds(toolpath: Toolpath) -> None:
    """Refuse feed moves without a positive, finite feed (FEDRAT/0, F0, F-100) at their source line."""
    feed = np.asarray(toolpath.feed, dtype=float)
    bad = np.flatnonzero((np.asarray(toolpath.kind) == MotionKind.FEED) & ~(np.isfinite(feed) & (feed > 0)))
    if bad.size:
        i = int(bad[0])
        raise ParseError(toolpath.source, int(toolpath.source_line[i]), 0,
                         f"feed move {i} has feed {1e3 * 60 * feed[i]:g} mm/min; a feed must be a positive "
                         f"number ({bad.size} such moves)")


def program_emitter(profile, suffix: str):
    """The emitter of ``suffix``; refused (RobotppError) when it writes another controller's programs."""
    from robopp.emit import emitter_for, get_emitter

    emitter = get_emitter(suffix)
    if emitter.controller != profile.controller:
        raise RobotppError(
            f"output '{suffix}' is a {emitter.controller} program but robot '{profile.name}' has a "
            f"{profile.controller} controller; use .{emitter_for(profile.controller).suffix.upper()}")
    return emitter


#: Times a program whose replay runs a joint over its speed limit is slowed there and rendered again
#: (:func:`render_checked`), and how far below the limit a slowed move is aimed (its written speed
#: is rounded).
SPEED_REPAIRS, SPEED_REPAIR_MARGIN = 3, 0.005


def render_checked(program: RobotProgram, profile, suffix: str, toolpath: Toolpath, options: ConvertOptions, *,
                   comments, created: datetime | None = None):
    """Render ``program``, read it back and check it against ``toolpath`` with ``options.limits``
    (:func:`robopp.verify.check_rendered`); the header's cycle time is the replay of what was written.

    Where the check fails only because the controller would run a joint over its speed limit (a
    short feed move planned near the limit whose written positions' rounding shortens it: it is
    run at the planned TCP speed over a shorter chord), those moves are slowed by their excess
    and the program is rendered again, with a warning (:data:`SPEED_REPAIRS` times at most).

    ``comments(cycle_time)`` gives the header comments for a cycle time [s]; ``options`` also
    gives ``cartesian``/``joints``/``max_points``. Returns ``(files, program, checked)``.

    Raises
    ------
    ProgramCheckError
        The rendered program fails its own check (it must not be written).
    """
    from robopp.checking.report import JOINT_SPEED_CHECK
    from robopp.emit import recommented, render_unambiguous
    from robopp.errors import ProgramCheckError
    from robopp.verify import check_rendered

    emitter = program_emitter(profile, suffix)
    render_options = {"max_points": options.max_points, "created": created, **emitter.render_options(options)}
    planned = program.speed
    for repair in range(SPEED_REPAIRS + 1):
        files = render_unambiguous(emitter, program, profile, **render_options)
        try:
            checked = check_rendered(files, suffix, profile, toolpath=toolpath, limits=options.limits)
            break
        except ProgramCheckError as error:
            slower = None if repair == SPEED_REPAIRS or set(error.checks) != {JOINT_SPEED_CHECK} else \
                _slowed_where_joints_run_over(program, files, suffix, profile, options.limits)
            if slower is None:
                raise
            program = slower
    if program.speed is not planned:
        _warn_slowed(program, planned)
    if f"{checked.cycle_time:.1f}" != f"{program.cycle_time:.1f}":
        program = replace(program, comments=comments(checked.cycle_time), cycle_time=checked.cycle_time)
        files = recommented(emitter, files, program, profile, **render_options)
    return files, program, checked


def _slowed_where_joints_run_over(program: RobotProgram, files: dict[str, str], suffix: str, profile,
                                  limits: Limits) -> RobotProgram | None:
    """``program`` with each feed move whose replayed fastest joint (the rendered ``files``,
    :func:`robopp.verify.replayed_joint_speed_ratio`) runs over ``limits.speed_ratio`` slowed by
    that excess and :data:`SPEED_REPAIR_MARGIN`; None when no feed move does."""
    from robopp.verify import replayed_joint_speed_ratio

    ratio = replayed_joint_speed_ratio(files, suffix, profile)
    over = (ratio > limits.speed_ratio) & (np.asarray(program.kind) == MotionKind.FEED)
    if not over.any():
        return None
    speed = np.array(program.speed, dtype=float)
    speed[over] *= limits.speed_ratio / (ratio[over] * (1.0 + SPEED_REPAIR_MARGIN))
    return replace(program, speed=speed)


def _warn_slowed(program: RobotProgram, planned: np.ndarray) -> None:
    """The warning of :func:`render_checked`'s slowed moves: how many, by how much, the first's point and line."""
    slowed = np.flatnonzero(program.speed < planned)
    i = int(slowed[0])
    most = float(np.max(1.0 - program.speed[slowed] / planned[slowed]))
    warnings.warn(f"{len(slowed)} feed move(s) slowed by up to {100 * most:.1f} % (first: point {i}, line "
                  f"{int(program.source_line[i])}): the written positions' rounding shortens them, and the "
                  f"controller would run a joint over its speed limit at the planned speed", stacklevel=3)


def _checked_program(toolpath: Toolpath, selection, timing, profile, *, name: str, suffix: str,
                     options: ConvertOptions, created: datetime | None):
    """The program of the poses ``selection`` timed by ``timing``, rendered and checked
    (:func:`render_checked`): (files, program, replayed cycle time [s], the check's rows). The
    check's per-point arrays go with it (~200 B a point)."""
    program = RobotProgram(
        name=name, q=selection.q, T_user_tcp=selection.T_user_tcp, kind=toolpath.kind,
        speed=timing.segment_speed, source_line=toolpath.source_line, T_flange_tcp=profile.T_flange_tcp,
        comments=_comments(toolpath, profile, timing.cycle_time), cycle_time=timing.cycle_time)
    files, program, checked = render_checked(
        program, profile, suffix, toolpath, options,
        comments=lambda cycle_time: _comments(toolpath, profile, cycle_time), created=created)
    return files, program, checked.cycle_time, checked.rows


def convert_toolpath(toolpath: Toolpath, profile, *, name: str, suffix: str,
                     options: ConvertOptions = ConvertOptions(), created: datetime | None = None,
                     gamma_map: bool = False, parse_warnings: tuple[str, ...] = (),
                     progress: Callable[[str], None] = _no_progress, compare_fixed: bool = True,
                     timing_profiles: bool = True) -> ConvertResult:
    """Choose poses, time the motion and render the program for the controller of ``suffix``.

    ``created`` is the date in the program header (see :func:`input_date`); None: the
    emitters' fixed placeholder date. ``gamma_map`` keeps the data for the γ map plot
    (:func:`robopp.redundancy.plot_gamma_map`); it costs time, so only ask for it to plot.
    ``timing_profiles`` keeps each feed run's toppra profile in the result's timing
    (``MotionTiming.runs``, for :func:`robopp.timing.plot_timing`; ~110 bytes a point); False lets
    them go before the program is written (the peak memory of a long path), the rest the same.
    ``parse_warnings`` (the reader's messages) go into the report's ``warnings`` too.
    ``progress`` is called with the name of each stage (:data:`STAGES`) as it starts.
    ``compare_fixed``: plan the path again with γ fixed for the report's ``fixed_gamma`` entry
    (False: no such entry, e.g. for a CAM hook that writes no report).

    Rapids whose joint move would leave its corridor get via points (:mod:`robopp.rapids`),
    and the rendered program is checked with ``options.limits`` before it is returned
    (:func:`robopp.verify.check_rendered`); the cycle time in its header and the report is
    the replay of what was written.

    Raises
    ------
    ReachError
        A point the robot cannot reach within its limits, or a rapid no via points keep in
        its corridor (names the source line and limit).
    ProgramCheckError
        The rendered program fails its own check (a bug to report: it is never written).
    TimingError, EmitError
        As raised by the timing and emit stages.
    """
    from robopp.redundancy import selection_summary
    from robopp.robot.cell import point_blocks

    program_emitter(profile, suffix)
    require_motion(toolpath)
    _check_feeds(toolpath)
    started = time.perf_counter()
    placement, cl_path = None, toolpath
    if options.auto_frame:
        progress("placing the part")
        profile, placement = _auto_frame(profile, toolpath, options)
    fixed = None
    if compare_fixed:       # first, while the plan's arrays are not yet held (the peak memory of a long path)
        progress("comparing with a fixed γ")
        fixed = _fixed_stiffness(profile, cl_path, options)
    _log.info("%s: choosing poses for %d points (objective %s)", toolpath.source, toolpath.n_points,
              options.objective)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        n_cl = toolpath.n_points
        toolpath, selection, via_notes, timing = plan_motion(profile, toolpath, options, gamma_map=gamma_map,
                                                             progress=progress)
        if not timing_profiles:
            timing = replace(timing, runs=())
        _log.info("%s: motion timed (cycle %.1f s) after %.1f s; writing the program", toolpath.source,
                  timing.cycle_time, time.perf_counter() - started)
        progress("writing and checking the program")
        files, program, cycle_time, check_rows = _checked_program(toolpath, selection, timing, profile, name=name,
                                                                  suffix=suffix, options=options, created=created)
    reissue_warnings(caught)
    step = np.empty(max(toolpath.n_points - 1, 0))     # each step's length [m], a block at a time (a long path)
    for rows in point_blocks(len(step)):
        step[rows] = np.linalg.norm(np.diff(toolpath.p[rows.start:rows.stop + 1], axis=0), axis=1)
    summary = selection_summary(selection, toolpath)
    report = {
        "program": name,
        "source": toolpath.source,
        "robot": profile.name,
        "files": list(files),
        "points": int(n_cl),
        "path_length_mm": float(1e3 * step.sum()),
        "feed_path_length_mm": float(1e3 * step[toolpath.kind[1:] == MotionKind.FEED].sum()),
        "cycle_time_s": float(cycle_time),
        "via_points": int(toolpath.n_points - n_cl),
        **summary,
        **({"fixed_gamma": _fixed_comparison(options, fixed, summary)} if compare_fixed else {}),
        "frame": _xyzwpr(profile.T_base_workpiece),
        "tool": _xyzwpr(profile.T_flange_tcp),
        **({"placement": placement} if placement is not None else {}),
        "margins": _margin_report(profile, toolpath, selection.q, options.limits),
        "limits": [{"limit": name, "value": value, "kind": kind} for name, value, kind in options.limits.describe()],
        "checked": "ok",
        "warnings": sorted({str(w.message) for w in caught} | set(selection.warnings) | set(parse_warnings)),
        "notes": via_notes,
    }
    return ConvertResult(files, program, selection, timing, report, toolpath, check_rows, profile)


def _xyzwpr(T) -> list[float]:
    """X,Y,Z [mm], RX,RY,RZ [deg] of a transform, for the report."""
    from robopp.robot.transforms import xyzwpr_from_pose

    return [float(v) for v in xyzwpr_from_pose(T)]


def _auto_frame(profile, toolpath: Toolpath, options: ConvertOptions):
    """``--frame auto``: the profile in the best frame :func:`robopp.placement.place` finds, and
    the report entry of the candidates (frame, reach margin, min/mean H, cycle time)."""
    from robopp.placement import frame_text, place
    from robopp.robot.profile import with_cell

    objective = options.objective if options.objective in ("stiffness", "stiffness-min") else "stiffness"
    found = place(profile, toolpath, objective=objective, limits=options.limits, stiff_dir=options.stiff_dir,
                  options=options).best
    _log.info("%s: placed at --frame %s", toolpath.source, frame_text(found[0].T_base_workpiece))
    entry = {"objective": objective, "candidates": [placement_row(p) for p in found]}
    return with_cell(profile, T_base_workpiece=found[0].T_base_workpiece), entry


def placement_row(p) -> dict:
    """A :class:`robopp.placement.Placement` for a report: frame [mm, deg], reach margin [mm],
    min/mean feed-direction stiffness [N/mm], cycle time [s]."""
    return {"frame": [round(float(v), 3) for v in p.frame], "reach_margin_mm": 1e3 * p.reach_margin,
            "feed_stiffness_min_N_per_mm": p.H_min / 1e3, "feed_stiffness_mean_N_per_mm": p.H_mean / 1e3,
            "cycle_time_s": p.cycle_time}


def _fixed_stiffness(profile, cl: Toolpath, options: ConvertOptions) -> dict | None:
    """Min/mean feed-direction stiffness [N/mm] over the feed points (all points when there are none)
    with γ fixed at ``options.gamma`` on the CL points ``cl`` (the same limits), as the report's
    ``fixed_gamma`` fields; ``refused`` says why when the fixed γ cannot run the path. None for the
    objective ``"fixed"``: its own plan is that."""
    from robopp.redundancy import fixed_gamma_stiffness

    if options.objective == "fixed":
        return None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            H = fixed_gamma_stiffness(profile, cl, gamma=options.gamma, stiff_dir=options.stiff_dir,
                                      limits=options.limits)
    except RobotppError as error:
        return {"feed_stiffness_min_N_per_mm": None, "feed_stiffness_mean_N_per_mm": None, "refused": str(error)}
    H = H[np.asarray(cl.kind) == MotionKind.FEED] if np.any(cl.kind == MotionKind.FEED) else H
    return {"feed_stiffness_min_N_per_mm": float(H.min() / 1e3), "feed_stiffness_mean_N_per_mm": float(H.mean() / 1e3)}


def _fixed_comparison(options: ConvertOptions, fixed: dict | None, summary: dict) -> dict:
    """The report's ``fixed_gamma`` entry: γ [deg] and the fields of :func:`_fixed_stiffness`
    (``fixed``), or with the objective ``"fixed"`` those of its own plan (``summary``)."""
    if fixed is None:
        fixed = {key: summary[key] for key in ("feed_stiffness_min_N_per_mm", "feed_stiffness_mean_N_per_mm")}
    return {"gamma_deg": math.degrees(options.gamma), **fixed}


def read_source(text: str, *, source: str, options: ConvertOptions = ConvertOptions(),
                progress: Callable[[str], None] = _no_progress) -> tuple[Toolpath, tuple[str, ...]]:
    """The reading stage of :func:`convert_source`: the toolpath of CLS or G-code ``text``
    (:func:`read_toolpath`) and its reader's warnings, shown once (one line per kind) and
    returned as texts for the report (``parse_warnings`` of :func:`convert_toolpath`).

    A caller that lets go of ``text`` once this returns converts a long file without holding it
    (``robopp convert``: ~60 bytes a point)."""
    progress("reading the toolpath")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        toolpath = read_toolpath(text, source=source, options=options)
    return toolpath, tuple(reissue_warnings(caught))


def convert_source(text: str, profile, *, source: str, name: str, suffix: str,
                   options: ConvertOptions = ConvertOptions(), created: datetime | None = None,
                   gamma_map: bool = False, progress: Callable[[str], None] = _no_progress,
                   compare_fixed: bool = True) -> tuple[Toolpath, ConvertResult]:
    """Parse CLS or G-code text and convert it (:func:`read_source`, :func:`convert_toolpath`).

    The reader's warnings are shown once and listed in the report with the others. ``progress``
    is called with the name of each stage (:data:`STAGES`) as it starts. Returns the toolpath
    the program follows (``result.toolpath``: with any via points) and the result.
    """
    toolpath, parse_warnings = read_source(text, source=source, options=options, progress=progress)
    result = convert_toolpath(toolpath, profile, name=name, suffix=suffix, options=options, created=created,
                              gamma_map=gamma_map, parse_warnings=parse_warnings, progress=progress,
                              compare_fixed=compare_fixed)
    return result.toolpath, result
