"""KUKA KRL programs (``.src`` + ``.dat``): render from a :class:`RobotProgram`, read back.

Layout written (KSS 8, KR C4)::

    DOOR.src                                  DOOR.dat
    &ACCESS RVP                               &ACCESS RVP
    &REL 1                                    &REL 1
    DEF DOOR( )                               DEFDAT DOOR
    ;robopp: door.cls                         DECL E6POS XP1={X 12.000,Y -3.500,Z 25.000,A 0.000,
    $BASE={X 1700.000,Y 0.000,Z 300.000,          B 0.000,C 180.000,S 2,T 35,E1 0.0,...,E6 0.0}
          A 0.000,B 0.000,C 0.000}            DECL E6POS XP2={...}
    $TOOL={X 0.000,...}                       ENDDAT
    $IPO_MODE=#BASE
    $APO.CDIS=0.500
    $VEL.ORI1=200.0
    $VEL.ORI2=200.0
    $VEL_AXIS[1]=50 ... $VEL_AXIS[6]=50
    PTP XP1
    $VEL.CP=0.0250
    LIN XP2 C_DIS
    END

Positions (``.dat``) are ``E6POS`` TCP poses in ``$BASE`` (the workpiece frame): X, Y, Z [mm]
and A, B, C [deg], the ZYX Euler angles of KUKA (A about Z, then B about the new Y, then C about
the newest X: R = Rz(A)·Ry(B)·Rx(C), which is the fixed-axis X-Y-Z rotation (C, B, A) of the
Fanuc W, P, R), 3 decimals, with Status and Turn (:func:`status_turn_from_joints`); or, with
``joints=True``, ``E6AXIS`` joint angles A1..A6 [deg] in the controller convention (the profile's
``conventions``). ``$BASE`` and ``$TOOL`` are written as the cell's values (``FRAME`` aggregates;
the profile settings ``base_data``/``tool_data`` = 0), or as ``BASE_DATA[n]``/``TOOL_DATA[n]``
(those settings 1..32 / 1..16, the controller's tables holding the profile's cell). ``$TOOL`` is
the TCP in the KUKA flange frame, which is the URDF ``tool0`` (kuka_experimental: "This frame
corresponds to the $FLANGE coordinate system in KUKA KRC controllers").

Speeds: rapids are ``PTP`` with ``$VEL_AXIS[1..6]`` [% of each axis' top speed, whole numbers],
written when they change; feed moves ``LIN ... C_DIS`` (approximated by ``$APO.CDIS`` [mm],
setting ``cdis_mm``; 0 writes exact ``LIN``) with ``$VEL.CP`` [m/s, 4 decimals], rounded down
so that the robot never runs faster than timed. A LIN whose duration is set by the tool's
rotation rather than its travel (a tool-axis change at a corner) is timed by the orientation
speeds ``$VEL.ORI1`` (swivel) and ``$VEL.ORI2`` (rotation) [deg/s, 1 decimal], both set to the
TCP's angular speed over √2, so that the larger of the two parts of the rotation lasts at least
the timed duration; the next speed-timed move sets them back to the profile's
``orientation_speed_deg_s`` (:func:`~robopp.emit._common.written_speeds` chooses the unit).

Splitting is as for JBI/LS: a main program ``NAME`` of calls ``PART( )`` and parts of at most
``max_points`` positions each, cut before rapids, each with a first comment ``;robopp part 2/3
of NAME``; every part sets ``$BASE``, ``$TOOL`` and its speeds itself.

Profile settings used (``[controller_settings]``): ``program_name_max``, ``max_points``,
``newline``, ``base_data``, ``tool_data``, ``cdis_mm``, ``rapid_percent`` (rapids without a
speed), ``orientation_speed_deg_s``.

References
----------
Status bits (KUKA System Software 8, expert programming, as quoted by the SINUMERIK programming
manual's KUKA-compatible STAT): bit 0 = 1 when the wrist point lies behind the A1 axis (negative x
in the A1 coordinate system, "overhead area"); bit 1 = 1 when A3 is at or beyond the angle where the
wrist point crosses the line through A2 and A3 (A3 >= 0 for robots whose A3 and A4 intersect; the
offset moves it: -2.35° on the KR 120 R2500 pro); bit 2 = 1 when A5 < 0. Turn bit i = 1 when axis
A(i+1) < 0.
"""

from __future__ import annotations

import math
import re
from dataclasses import replace
from datetime import datetime

import numpy as np

from robopp.emit._common import (NOT_NUMBER, NUMBER, Columns, Emitter, ReadProgram, SpeedUnit, WrittenSpeeds,
                                 ascii_text, decimal_values, decimals, defined_rows, fixed, fixed_pattern,
                                 int_setting, page_names, part_mark, position_table, program_names, quantize,
                                 row_texts, rows_text, run_pattern, run_table, scan_lines, speed_texts,
                                 split_points, within_pattern, written_chords, written_speeds)
from robopp.emit.config import check_turn_boundaries
from robopp.errors import EmitError, ParseError, ProfileError
from robopp.toolpath import MotionKind

__all__ = ["render_krl", "recomment_krl", "read_krl", "written_speed", "written_duration", "lint_krl",
           "status_turn_from_joints", "joints_matching_status_turn", "feed_units", "RAPID_UNIT", "EMITTER"]

CONTROLLER = "kuka"
COMMENT_MAX = 80          # characters of a ; comment robopp writes
NUMBER_MAX = 99_999.999   # |x|, |y|, |z| [mm] and |A1..A6| [deg] as written
DECIMALS = 3              # of positions and angles
#: |angle| [deg] of a turn-flagged axis this close to 0 has its sign (its Turn bit) set by rounding.
AMBIGUOUS_TURN_DEG = 0.05
#: A read angle within this of the Turn bit's side of 0 [deg] is taken as 0 (rounded positions).
TURN_READ_TOL_DEG = 0.01
#: Tool number the reader gives ``$TOOL=$NULLFRAME`` (the flange, ``tool0``).
NULL_TOOL = 999

#: Speed of PTP moves [% of the axes' top speeds] (``$VEL_AXIS[i]``).
RAPID_UNIT = SpeedUnit("%", 100.0, 0, 1.0, 100.0)
#: ``$VEL.CP`` [m/s] per mm/s.
_CP = SpeedUnit("m/s", 1e-3, 4, 1e-4, math.inf)
#: ``$VEL.ORI1``/``$VEL.ORI2`` [deg/s] per deg/s of the TCP's angular speed (each part of the rotation
#: is at most the whole, and the larger at least 1/√2 of it: written over √2, no move is shorter).
_ORI = SpeedUnit("deg/s", 1.0 / math.sqrt(2.0), 1, 0.1, math.inf, angular=True)


def feed_units(profile) -> tuple[SpeedUnit, SpeedUnit]:
    """(``$VEL.CP``, ``$VEL.ORI``) units with their tops: the robot's TCP limit
    (``floor(tcp_speed_max)`` mm/s, at least 1) and 0.1 deg/s below ``orientation_speed_deg_s`` (the
    reader tells a move timed by its orientation by its ``$VEL.ORI`` below that default)."""
    top = max(1.0, math.floor(profile.tcp_speed_max * 1000.0))
    return (replace(_CP, high=float(quantize(top * _CP.scale, _CP.decimals))),
            replace(_ORI, high=round(_orientation_default(profile) - 0.1, 1)))


def _orientation_default(profile) -> float:
    value = profile.setting("orientation_speed_deg_s")
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0.1 <= value <= 1000.0:
        raise ProfileError(profile.source, "controller_settings.orientation_speed_deg_s",
                           f"expected a number in [0.1, 1000] deg/s, got {value!r}")
    return float(round(value, 1))


def _written(program, profile, joints: bool) -> WrittenSpeeds:
    return written_speeds(program, CONTROLLER, rapid=RAPID_UNIT,
                          rapid_default=float(profile.setting("rapid_percent")), feeds=feed_units(profile),
                          chord=written_chords(program, profile, joints, DECIMALS))


def written_speed(program, profile, *, joints: bool = False) -> np.ndarray:
    """The speed of each move as the program :func:`render_krl` writes makes the controller run it.

    Returns
    -------
    ndarray, shape (n,)
        LIN moves: TCP speed [m/s] (a move timed by its orientation: its written chord over its
        duration, :func:`written_duration`); PTP moves: ``$VEL_AXIS`` as a fraction of the axes' top speeds.
    """
    return _written(program, profile, joints).speed


def written_duration(program, profile, *, joints: bool = False) -> np.ndarray:
    """Duration [s] of each LIN timed by ``$VEL.ORI1``/``$VEL.ORI2`` (the TCP's rotation over
    √2 × the written speed), NaN for the other moves."""
    return _written(program, profile, joints).duration


# ----------------------------------------------------------------------------- configuration

def status_turn_from_joints(profile, q) -> np.ndarray:
    """KUKA Status and Turn of joint positions.

    Parameters
    ----------
    profile : Profile
    q : array_like, shape (n, 6)
        Joint angles [rad], URDF convention.

    Returns
    -------
    ndarray, shape (n, 2), int
        Status (bit 0: wrist point behind the A1 axis; bit 1: elbow up, A3 at or beyond the
        stretched arm; bit 2: A5 < 0) and Turn (bit i: A(i+1) < 0), controller angles.
    """
    from robopp.emit.config import arm_sides
    from robopp.robot.conventions import controller_from_joints

    q = np.atleast_2d(np.asarray(q, dtype=float))
    deg = np.degrees(np.asarray(controller_from_joints(profile, q), dtype=float)).reshape(-1, 6)
    sides = arm_sides(profile.kinematics, q)
    status = (~sides.front).astype(int) + 2 * sides.upper.astype(int) + 4 * (deg[:, 4] < 0.0).astype(int)
    turn = ((deg < 0.0).astype(int) << np.arange(6)).sum(axis=1)
    return np.stack([status, turn], axis=1)


def joints_matching_status_turn(profile, q_branches, ok, config) -> tuple[np.ndarray, np.ndarray]:
    """Choose, among IK branches, the joints a KUKA controller runs for a Status and Turn.

    Parameters
    ----------
    profile : Profile
    q_branches : ndarray, shape (n, 8, 6)
        All IK solutions [rad] (``robopp.robot.kinematics.ik``).
    ok : ndarray, shape (n, 8), bool
    config : array_like, shape (n, 2), int
        Status and Turn read.

    Returns
    -------
    q : ndarray, shape (n, 6)
        Joint angles [rad, URDF]: the branch with the Status, each axis the angle of the sign its
        Turn bit gives (within ±360°; an angle within :data:`TURN_READ_TOL_DEG` of 0 on the other
        side is 0, the rounding of the written pose).
    found : ndarray, shape (n,), bool
        False where no branch has the Status.
    """
    from robopp.robot.conventions import controller_from_joints, joints_from_controller

    q_branches = np.asarray(q_branches, dtype=float)
    n, k, _ = q_branches.shape
    config = np.asarray(config, dtype=int).reshape(n, 2)
    have = status_turn_from_joints(profile, q_branches.reshape(-1, 6)).reshape(n, k, 2)[..., 0]
    match = np.asarray(ok, dtype=bool) & (have == config[:, :1])
    found = match.any(axis=1)
    q = q_branches[np.arange(n), np.argmax(match, axis=1)]
    a = np.mod(np.degrees(np.asarray(controller_from_joints(profile, q), dtype=float)), 360.0)
    negative = ((config[:, 1:2] >> np.arange(6)) & 1).astype(bool)
    deg = np.where(negative, np.where(a <= TURN_READ_TOL_DEG, a, a - 360.0),
                   np.where(a >= 360.0 - TURN_READ_TOL_DEG, a - 360.0, a))
    return np.asarray(joints_from_controller(profile, np.radians(deg))), found


def turn_boundary_points(profile, q) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    """Axes whose sign (Turn bit) rounding may set, with a twin 360° away inside the joint limits.

    Returns ``bad`` (n, 6) bool, the controller angles ``deg`` (n, 6) [deg] and the names A1..A6.
    """
    from robopp.robot.conventions import controller_from_joints

    q = np.atleast_2d(np.asarray(q, dtype=float))
    deg = np.degrees(np.asarray(controller_from_joints(profile, q), dtype=float)).reshape(-1, 6)
    low = np.degrees(np.minimum(*(controller_from_joints(profile, b) for b in (profile.q_min, profile.q_max))))
    high = np.degrees(np.maximum(*(controller_from_joints(profile, b) for b in (profile.q_min, profile.q_max))))
    twin = (high >= 360.0 - AMBIGUOUS_TURN_DEG) | (low <= -360.0 + AMBIGUOUS_TURN_DEG)   # a ±360° twin of 0 in range
    bad = (np.abs(deg) < AMBIGUOUS_TURN_DEG) & twin[None, :]
    return bad, deg, tuple(f"A{i + 1}" for i in range(6))


# ----------------------------------------------------------------------------- rendering

def _frame_text(v) -> str:
    """``{X 1.000,Y ...,C ...}`` of x, y, z [mm], w, p, r [deg] (fixed X-Y-Z) as KUKA X..Z, A, B, C."""
    mm = fixed(v[:3], DECIMALS, NUMBER_MAX, CONTROLLER, "frame position [mm]")
    deg = fixed([v[5], v[4], v[3]], DECIMALS, 180.0, CONTROLLER, "frame angle [deg]")
    return "{" + ",".join(f"{a} {t}" for a, t in zip("XYZABC", mm + deg)) + "}"


def _frames(profile) -> list[str]:
    from robopp.robot.transforms import xyzwpr_from_pose

    out = []
    for var, table, key, high, T in (("$BASE", "BASE_DATA", "base_data", 32, profile.T_base_workpiece),
                                     ("$TOOL", "TOOL_DATA", "tool_data", 16, profile.T_flange_tcp)):
        number = int_setting(profile, key, 0, high)
        out.append(f"{var}={table}[{number}]" if number else f"{var}={_frame_text(xyzwpr_from_pose(T))}")
    return out


def _positions(program, profile, index: range, joints: bool) -> list[str]:
    q = program.q[index.start:index.stop]
    zeros = ",".join(f"E{i} 0.0" for i in range(1, 7))
    if joints:
        from robopp.robot.conventions import controller_from_joints

        deg = np.degrees(controller_from_joints(profile, q))
        text = np.array(fixed(deg, DECIMALS, NUMBER_MAX, CONTROLLER, "joint angle [deg]")).reshape(-1, 6)
        return rows_text("DECL E6AXIS XP%d={" + ",".join(f"A{a + 1} %s" for a in range(6)) + f",{zeros}}}",
                         np.arange(1, len(index) + 1), text)
    from robopp.robot.transforms import xyzwpr_from_pose

    lines = program.source_line[index.start:index.stop]
    check_turn_boundaries(profile, q, lines, CONTROLLER, turn_boundary_points, flags="the Turn bit (the sign)",
                          advice="write E6AXIS positions (--joints)", first=index.start)
    v = xyzwpr_from_pose(program.T_user_tcp[index.start:index.stop])
    mm = np.array(fixed(v[:, :3], DECIMALS, NUMBER_MAX, CONTROLLER, "TCP position [mm]")).reshape(-1, 3)
    deg = np.array(fixed(v[:, [5, 4, 3]], DECIMALS, 180.0, CONTROLLER, "TCP angle [deg]")).reshape(-1, 3)
    st = status_turn_from_joints(profile, q)
    return rows_text("DECL E6POS XP%d={" + ",".join(f"{a} %s" for a in "XYZABC") + f",S %d,T %d,{zeros}}}",
                     np.arange(1, len(index) + 1), mm, deg, np.asarray(st).astype(np.int64))


def _carried(want: np.ndarray) -> np.ndarray:
    """(n,) object: the last value of ``want`` that is not None at or before each row (None before any)."""
    last = np.maximum.accumulate(np.where(want != None, np.arange(len(want)), -1))   # noqa: E711
    return np.where(last >= 0, want[np.maximum(last, 0)], None)


def _changes(want: np.ndarray, fmt: str, count: int) -> np.ndarray:
    """(n,) object: ``fmt`` of a row's value where it is not None and differs from the value
    carried from the rows before (``count`` values a row), else ``""``."""
    carried = _carried(want)
    before = np.r_[[None], carried[:-1]]
    change = (want != None) & (want != before)   # noqa: E711
    text = np.full(len(want), "", dtype=object)
    text[change] = row_texts(fmt, *([want[change]] * count))
    return text


def _motion_lines(kind, speeds: WrittenSpeeds, units: tuple[SpeedUnit, SpeedUnit], ori_default: str,
                  approximate: str):
    """The motion lines of the points of a range (positions numbered from 1 in it), formatted
    from the range's arrays (a program's texts at a time): ``$VEL`` settings where they change
    within the program (from none), then ``LIN XPk`` / ``PTP XPk``. A move in the orientation
    unit keeps ``$VEL.CP`` (the top speed if none is set); one in the TCP unit sets
    ``$VEL.ORI1/2`` to ``ori_default``."""
    cp_unit, ori_unit = units

    def motions(index: range) -> list[str]:
        at = slice(index.start, index.stop)
        feed = np.asarray(kind[at]) == MotionKind.FEED
        value = speed_texts(speeds, units, RAPID_UNIT, feed, at)
        by_cp = feed & (speeds.unit[at] == 0)
        by_ori = feed & (speeds.unit[at] == 1)
        ori = np.where(by_cp, ori_default, np.where(by_ori, value, None))
        want_cp = np.where(by_cp, value, None)
        axis = np.where(feed, None, value)
        move = np.where(feed, "LIN", "PTP").astype(object)
        option = np.where(feed, approximate, "").astype(object)
        want_cp[by_ori & (_carried(want_cp) == None)] = cp_unit.text(cp_unit.high)   # noqa: E711
        pieces = [_changes(ori, "$VEL.ORI1=%s\n$VEL.ORI2=%s\n", 2), _changes(want_cp, "$VEL.CP=%s\n", 1),
                  _changes(axis, "".join(f"$VEL_AXIS[{a}]=%s\n" for a in range(1, 7)), 6)]
        return rows_text("%s%s%s%s XP%d%s", *pieces, move, np.arange(1, len(index) + 1), option)

    return motions


def _src(name: str, body: list[str]) -> str:
    return "\n".join(["&ACCESS RVP", "&REL 1", f"DEF {name}( )", *body, "END"]) + "\n"


def _dat(name: str, decls: list[str]) -> str:
    return "\n".join(["&ACCESS RVP", "&REL 1", f"DEFDAT {name}", *decls, "ENDDAT"]) + "\n"


def render_krl(program, profile, *, joints: bool = False, max_points: int | None = None,
               created: datetime | None = None) -> dict[str, str]:
    """Render a program as KUKA KRL: a ``.src`` module and its ``.dat`` per program.

    Parameters
    ----------
    program : RobotProgram
        Joint positions (URDF, rad), TCP poses in the user frame [m], kinds and speeds.
    profile : Profile
        A KUKA profile (kinematics, conventions, cell, ``[controller_settings]``).
    joints : bool
        Write ``E6AXIS`` joint positions instead of ``E6POS`` poses with Status and Turn.
    max_points : int, optional
        Positions per program before splitting; default ``profile.setting("max_points")``.
    created : datetime, optional
        Not written (KRL modules carry no date); accepted like the other emitters.

    Returns
    -------
    dict of str to str
        ``NAME`` -> ``.src`` text and ``NAME.dat`` -> ``.dat`` text (``"\\n"`` line ends), the main
        program first (a main of calls has no ``.dat``).

    Raises
    ------
    EmitError
        A name that cannot be made valid, numbers beyond the format, a feed move slower than
        ``$VEL.CP`` and ``$VEL.ORI`` can write.
    TurnBoundaryError
        A Cartesian position with an axis at 0 whose Turn bit rounding decides
        (:func:`~robopp.emit.render_unambiguous` then writes ``E6AXIS``).
    ProfileError
        A setting missing from the profile.
    """
    del created     # rendering is pure; KRL modules have no date field
    if profile.controller != CONTROLLER:
        raise EmitError(CONTROLLER, f"profile '{profile.name}' is for a {profile.controller} controller", profile.name)
    name_max, max_points = _program_limits(profile, max_points)
    cdis = profile.setting("cdis_mm")
    if isinstance(cdis, bool) or not isinstance(cdis, (int, float)) or not 0.0 <= cdis <= 1000.0:
        raise ProfileError(profile.source, "controller_settings.cdis_mm",
                           f"expected a number in [0, 1000], got {cdis!r}")
    if program.n_points == 0:
        raise EmitError(CONTROLLER, "a program needs at least one position", 0)
    chunks = split_points(program.kind, max_points, program.source_line)
    main, parts = page_names(program.name, CONTROLLER, len(chunks), max_len=name_max)
    comments = _comment_lines(program)
    setup = [*_frames(profile), "$IPO_MODE=#BASE", f"$APO.CDIS={cdis:.3f}"]
    motions = _motion_lines(program.kind, _written(program, profile, joints), feed_units(profile),
                            f"{_orientation_default(profile):.1f}", " C_DIS" if cdis > 0 else "")
    programs: dict[str, str] = {}
    if not parts:
        index = chunks[0]
        programs[main] = _src(main, comments + setup + motions(index))
        programs[f"{main}.dat"] = _dat(main, _positions(program, profile, index, joints))
        return programs
    programs[main] = _main_src(main, parts, comments)
    for number, (part, index) in enumerate(zip(parts, chunks), start=1):
        mark = [f";{line}" for line in part_mark(number, len(parts), main, COMMENT_MAX)]
        programs[part] = _src(part, mark + setup + motions(index))
        programs[f"{part}.dat"] = _dat(part, _positions(program, profile, index, joints))
    return programs


def _program_limits(profile, max_points: int | None) -> tuple[int, int]:
    """The longest program name and the positions per program (``max_points``, else the profile's)."""
    name_max = int_setting(profile, "program_name_max", 1, 24)
    max_points = max_points if max_points is not None else int_setting(profile, "max_points", 1, 100_000)
    if max_points < 1:
        raise EmitError(CONTROLLER, "max_points must be at least 1", max_points)
    return name_max, max_points


def _comment_lines(program) -> list[str]:
    """The program's comments as ``;`` lines, each cut to :data:`COMMENT_MAX` characters (with a warning)."""
    return [f";{ascii_text(c, COMMENT_MAX, 'comment')}" for c in program.comments]


def _main_src(main: str, parts: list[str], comments: list[str]) -> str:
    """The main ``.src`` of a program split into ``parts``: its comment lines and a call of each part."""
    return _src(main, comments + [f"{p}( )" for p in parts])


def recomment_krl(files: dict[str, str], program, profile, *, joints: bool = False,
                  max_points: int | None = None, created: datetime | None = None) -> dict[str, str] | None:
    """The files :func:`render_krl` writes for ``program``, from ``files``: its files for a program
    that differs from ``program`` in its comments alone, rendered with the same options.

    Only the main ``.src`` of a split program (it has no ``.dat``) holds the comments: it is
    rendered again, the parts are kept. None for a program in one module (render it again).
    """
    del joints, created, max_points     # a main program of calls holds no positions; KRL modules have no date
    main, *parts = program_names(files)
    if not parts:
        return None
    return {main: _main_src(main, parts, _comment_lines(program)),
            **{name: text for name, text in files.items() if name != main}}


# ----------------------------------------------------------------------------- reading

_N = rf"({NUMBER})"
_FRAME_AGG = re.compile(r"^\{\s*" + r"\s*,\s*".join(rf"{a}\s+{_N}" for a in "XYZABC") + r"\s*\}$", re.I)
_E6POS = re.compile(r"^DECL\s+(E6POS|POS)\s+([A-Z_][A-Z0-9_]*)\s*=\s*\{(.*)\}$", re.I)
_E6AXIS = re.compile(r"^DECL\s+(E6AXIS|AXIS)\s+([A-Z_][A-Z0-9_]*)\s*=\s*\{(.*)\}$", re.I)
_FIELD = re.compile(rf"^([A-Z][A-Z0-9]*)\s+('B[01]+'|{NUMBER})$", re.I)
_ASSIGN = re.compile(r"^(\$[A-Z_][A-Z0-9_.]*(?:\[\d+\])?)\s*=\s*(.+)$", re.I)
_MOVE = re.compile(r"^(PTP|LIN)\s+([A-Z_][A-Z0-9_]*)(?:\s+(C_DIS|C_PTP|C_VEL|C_ORI))?$", re.I)
_CALL = re.compile(r"^([A-Z_][A-Z0-9_]*)\s*\(\s*\)$", re.I)
_TABLE = re.compile(r"^(BASE_DATA|TOOL_DATA)\[(\d+)\]$", re.I)
#: Assignments that do not change the path (accelerations, the program's own advance run).
_NO_PATH = re.compile(r"^\$(ACC(\.CP|\.ORI1|\.ORI2)?|ACC_AXIS\[\d\]|ADVANCE|OV_PRO)$", re.I)
#: Words of KRL the reader does not follow, and what they are.
_UNREAD = {"IF": "conditions", "FOR": "loops", "WHILE": "loops", "LOOP": "loops", "REPEAT": "loops",
           "GOTO": "jumps", "SWITCH": "conditions", "CIRC": "circular moves", "SPLINE": "splines",
           "SPL": "splines", "SLIN": "splines", "SPTP": "spline PTP moves", "SCIRC": "splines",
           "PTP_REL": "relative moves", "LIN_REL": "relative moves", "INTERRUPT": "interrupts",
           "TRIGGER": "triggers"}
#: Statements that do not move the robot: read, counted in ``ignored``.
_NO_MOTION = frozenset("WAIT HALT BAS INI CONTINUE".split())


def _fields(body: str, fail, lineno: int) -> dict[str, str]:
    out = {}
    for item in body.split(","):
        m = _FIELD.match(item.strip())
        if not m:
            raise fail(lineno, f"'{item.strip()}' is not 'NAME value'", ("X 1.000", "S 2", "S 'B010'"))
        out[m.group(1).upper()] = m.group(2)
    return out


def _integer(text: str) -> int:
    return int(text[2:-1], 2) if text.upper().startswith("'B") else int(float(text))


#: Runs of lines as robopp writes them, read as whole arrays (issue 17): ``E6POS`` / ``E6AXIS``
#: positions of a ``.dat``, ``PTP`` / ``LIN`` lines of a ``.src``. Every other line, and a run the
#: state before it makes the per-line reading refuse, is read line by line (the definition).
_NUM = fixed_pattern(DECIMALS)
_ZERO_AXES = ",".join(rf"E{i} 0\.0" for i in range(1, 7))
_ZERO_TAIL = "," + ",".join(f"E{i} 0.0" for i in range(1, 7)) + "}"          # as written
_E6POS_RUN = run_pattern(r"(?:DECL E6POS XP[1-9]\d{0,8}+=\{" + ",".join(f"{a} {_NUM}" for a in "XYZABC")
                        + rf",S \d{{1,9}},T \d{{1,9}},{_ZERO_AXES}\}}\n)++")
_E6AXIS_RUN = run_pattern(r"(?:DECL E6AXIS XP[1-9]\d{0,8}+=\{" + ",".join(f"A{i} {_NUM}" for i in range(1, 7))
                         + rf",{_ZERO_AXES}\}}\n)++")
_MOVE_RUN = run_pattern(r"(?:(?:PTP|LIN) XP[1-9]\d*+(?: C_DIS)?\n)++")


def _read_dat(source: str, text: str, name: str) -> Columns:
    """Positions of a ``.dat``: columns ``name``, ``kind``, ``values`` (six), ``config`` ((S, T), 0 for
    joint positions) and ``line``, in file order (a later one of a name replaces an earlier one)."""
    reader = _DataReader(text.replace("\r\n", "\n"), source, name)
    scan_lines(reader.text, reader.lines, 1, len(reader.lines) + 1, 0, reader.run, reader.line)
    if not reader.ended:
        raise reader.fail(len(reader.lines), "missing ENDDAT", ("ENDDAT",))
    return reader.positions


def _dat_columns() -> Columns:
    return Columns(name=(object, ()), kind=("<U9", ()), values=(float, (6,)), config=(int, (2,)), line=(int, ()))


class _DataReader:
    """The state of :func:`_read_dat` through a data list."""

    def __init__(self, text: str, source: str, name: str):
        self.text, self.source, self.name = text, source, name
        self.lines = text.split("\n")
        self.positions = _dat_columns()
        self.started = self.ended = False

    def fail(self, lineno: int, message: str, expected: tuple[str, ...] = ()) -> ParseError:
        lines = self.lines
        return ParseError(self.source, lineno, 0, message, lines[lineno - 1] if 0 < lineno <= len(lines) else "",
                          expected)

    def run(self, offset: int, lineno: int):
        """Read the run of ``E6POS`` or ``E6AXIS`` lines at ``offset`` as whole arrays (see :func:`scan_lines`)."""
        if not self.started or self.ended:
            return None
        pose = _E6POS_RUN.match(self.text, offset)
        m = pose or _E6AXIS_RUN.match(self.text, offset)
        if m is None:
            return None
        # the words and the zero external axes out: n of XPn, then X, Y, Z, A, B, C, S, T or (i, Ai) x 6
        run = m.group().replace(_ZERO_TAIL, "").replace("DECL E6POS XP" if pose else "DECL E6AXIS XP", "")
        if pose:
            table = run_table(run.translate(NOT_NUMBER), 9)
            values, config = decimal_values(table[:, [1, 2, 3, 6, 5, 4]], DECIMALS), table[:, 7:9]  # x .. r
        else:
            table = run_table(run.translate(NOT_NUMBER), 13)
            values, config = decimal_values(table[:, 2::2], DECIMALS), 0
        k = len(table)
        self.positions.add(k, name=np.array(rows_text("XP%d", table[:, 0].astype(np.int64)), dtype=object),
                           kind="cartesian" if pose else "joint", values=values, config=config,
                           line=np.arange(lineno, lineno + k))
        return k, m.end()

    def line(self, lineno: int, raw: str) -> None:
        """Read one line of the data list (the definition of the format: every error is worded here)."""
        line = raw.split(";", 1)[0].strip()
        if not line or line.startswith("&"):
            return
        name, fail = self.name, self.fail
        if not self.started:
            m = re.match(r"^DEFDAT\s+([A-Z_][A-Z0-9_]*)(\s+PUBLIC)?$", line, re.I)
            if not m or m.group(1).upper() != name.upper():
                raise fail(lineno, f"the data list of {name} starts with DEFDAT {name}", (f"DEFDAT {name}",))
            self.started = True
        elif self.ended:
            raise fail(lineno, "text after ENDDAT")
        elif line.upper() == "ENDDAT":
            self.ended = True
        elif (m := _E6POS.match(line)) is not None:
            f = _fields(m.group(3), fail, lineno)
            missing = [a for a in ("X", "Y", "Z", "A", "B", "C", "S", "T") if a not in f]
            if missing:
                raise fail(lineno, f"{m.group(2)}: no {', '.join(missing)} (robopp reads poses with Status and "
                           f"Turn, which name the arm's configuration)", ("{X ..,Y ..,Z ..,A ..,B ..,C ..,S ..,T ..}",))
            _no_external(f, fail, lineno)
            values = [float(f[a]) for a in "XYZ"] + [float(f[a]) for a in "CBA"]   # x, y, z, w, p, r
            self.positions.add(1, name=m.group(2).upper(), kind="cartesian", values=values,
                               config=(_integer(f["S"]), _integer(f["T"])), line=lineno)
        elif (m := _E6AXIS.match(line)) is not None:
            f = _fields(m.group(3), fail, lineno)
            missing = [f"A{i}" for i in range(1, 7) if f"A{i}" not in f]
            if missing:
                raise fail(lineno, f"{m.group(2)}: no {', '.join(missing)}", ("{A1 ..,A2 ..,...,A6 ..}",))
            _no_external(f, fail, lineno)
            self.positions.add(1, name=m.group(2).upper(), kind="joint",
                               values=[float(f[f"A{i}"]) for i in range(1, 7)], config=0, line=lineno)
        elif not re.match(r"^DECL\s", line, re.I):      # other data (FDAT, LDAT, variables): no position
            raise fail(lineno, "unexpected text in the data list", ("DECL E6POS NAME={...}", "ENDDAT"))


def _no_external(f: dict, fail, lineno: int) -> None:
    for key, value in f.items():
        if re.fullmatch(r"E[1-6]", key) and float(value) != 0.0:
            raise fail(lineno, f"external axis {key} = {value}: robopp checks a 6-axis robot", (f"{key} 0.0",))


def _frame_value(text: str, var: str, fail, lineno: int):
    """(number, 4x4 or None) of a ``$BASE``/``$TOOL`` value: ``{X..C}``, ``XXX_DATA[n]``, ``$NULLFRAME``."""
    from robopp.robot.transforms import pose_from_xyzwpr

    text = text.strip()
    if text.upper() == "$NULLFRAME":
        return "null", None
    if (m := _TABLE.match(text)) is not None:
        if m.group(1).upper() != ("BASE_DATA" if var == "$BASE" else "TOOL_DATA"):
            table = "BASE_DATA" if var == "$BASE" else "TOOL_DATA"
            raise fail(lineno, f"{var} from {m.group(1)}", (f"{var}={table}[n]",))
        return int(m.group(2)), None
    if (m := _FRAME_AGG.match(text)) is not None:
        x, y, z, a, b, c = (float(v) for v in m.groups())
        return "values", pose_from_xyzwpr([x, y, z, c, b, a])
    raise fail(lineno, f"{var}: robopp reads a frame {{X ..,Y ..,Z ..,A ..,B ..,C ..}}, "
               f"{'BASE_DATA' if var == '$BASE' else 'TOOL_DATA'}[n] or $NULLFRAME",
               (f"{var}={{X 0,Y 0,Z 0,A 0,B 0,C 0}}",))


def read_krl(text: str, *, source: str = "<string>", companions: dict | None = None,
             orientation_default: float | None = None) -> ReadProgram:
    """Read a KUKA ``.src`` module with its ``.dat`` (robopp's, or a simple one of another writer).

    Reads ``PTP``/``LIN`` to named ``E6POS``/``POS`` (with S and T) and ``E6AXIS``/``AXIS`` positions
    of the ``.dat``, with ``C_DIS``/``C_PTP``/``C_VEL``/``C_ORI``; ``$VEL.CP`` [m/s] (in ``speed``),
    ``$VEL_AXIS[i]`` [%] (the smallest of the six, as a fraction in ``speed`` of PTP moves),
    ``$VEL.ORI1``/``$VEL.ORI2`` [deg/s] (a LIN while they are below ``orientation_default`` is timed
    by them: ``angular_speed`` [rad/s] = √2 × the smaller); ``$BASE``/``$TOOL`` as frames, ``BASE_DATA[n]`` /
    ``TOOL_DATA[n]`` or ``$NULLFRAME``; ``$IPO_MODE=#BASE``; ``$APO``; calls ``NAME( )``; comments.
    Accelerations, WAIT, HALT, BAS and INI are counted in ``ignored``. The :class:`ReadProgram` is in
    SI (positions in m and rad).

    Parameters
    ----------
    text : str
        The ``.src`` text.
    source : str
        Its file name, for messages.
    companions : dict, optional
        ``{"dat": (file name, text)}``; needed when the module moves.
    orientation_default : float, optional
        ``$VEL.ORI1``/``$VEL.ORI2`` [deg/s] of moves timed by their travel (the profile's
        ``orientation_speed_deg_s``); None: every LIN is timed by ``$VEL.CP``.

    Raises
    ------
    ParseError
        Anything else, with the file, the line and what was expected: loops, conditions, CIRC and
        splines, ``$IPO_MODE=#TCP``, a position used but not declared, a LIN before any
        ``$VEL.CP``, a missing ``.dat``, external axes.
    """
    reader = _ModuleReader(text.replace("\r\n", "\n"), source, orientation_default)
    scan_lines(reader.text, reader.lines, 1, len(reader.lines) + 1, 0, reader.run, reader.line)
    if reader.name is None:
        raise reader.fail(1, "a module starts with DEF NAME( )", ("DEF NAME( )",))
    if not reader.ended:
        raise reader.fail(len(reader.lines), "missing END", ("END",))
    return reader.result((companions or {}).get("dat"))


class _ModuleReader:
    """The state of :func:`read_krl` through a module: the speeds, frame and tool set, the moves read."""

    def __init__(self, text: str, source: str, orientation_default: float | None):
        self.text, self.source, self.orientation_default = text, source, orientation_default
        self.lines = text.split("\n")
        self.name = None
        self.ended = False
        self.moves = Columns(kind=(np.int8, ()), target=(object, ()), speed=(float, ()), angular=(float, ()),
                             line=(int, ()), base=(int, ()), tool=(int, ()))
        self.calls: list[str] = []
        self.comments: list[str] = []
        self.ignored: dict[str, int] = {}
        self.vel = {"cp": None, "ori1": None, "ori2": None, "axis": [None] * 6}
        self.frame_values: dict = {}
        self.tool_values: dict = {}
        self.active = {"$BASE": -1, "$TOOL": -1}
        self.explicit: dict[str, list] = {"$BASE": [], "$TOOL": []}
        self.runs = True        # False once a run moves before its speed is set: the per-line reading words it

    def fail(self, lineno: int, message: str, expected: tuple[str, ...] = ()) -> ParseError:
        lines = self.lines
        return ParseError(self.source, lineno, 0, message, lines[lineno - 1] if 0 < lineno <= len(lines) else "",
                          expected)

    def _number_of(self, var: str, value) -> int:
        """The number of a ``$BASE`` / ``$TOOL`` value (:func:`_frame_value`): its table's, -1 for the
        robot's own frame, :data:`NULL_TOOL` for the flange, 0 / 1001, 1002, ... for values given."""
        kind, T = value
        if kind == "null":
            if var == "$BASE":
                return -1                       # the robot's own frame
            self.tool_values[NULL_TOOL] = np.eye(4)  # the flange
            return NULL_TOOL
        if T is None:
            return int(kind)
        table, store = self.explicit[var], (self.frame_values if var == "$BASE" else self.tool_values)
        for number, seen in table:
            if np.allclose(seen, T, atol=1e-12):
                return number
        number = 0 if not table else 1000 + len(table)
        table.append((number, T))
        store[number] = T
        return number

    def _speeds(self, move: str, lineno: int) -> tuple[float, float]:
        """(speed, angular speed) of a ``PTP`` or ``LIN`` with the speeds set before it."""
        vel = self.vel
        if move == "PTP":
            if None in vel["axis"]:
                raise self.fail(lineno, "PTP before all six $VEL_AXIS[i] are set", ("$VEL_AXIS[1]=50",))
            return float(min(vel["axis"])) / 100.0, math.nan
        if vel["cp"] is None:
            raise self.fail(lineno, "LIN before $VEL.CP is set", ("$VEL.CP=0.05",))
        ori = min(v for v in (vel["ori1"], vel["ori2"]) if v is not None) \
            if vel["ori1"] is not None or vel["ori2"] is not None else None
        if self.orientation_default is not None and ori is not None and ori < self.orientation_default - 1e-9:
            return math.nan, ori * math.sqrt(2.0)
        return vel["cp"], math.nan

    def run(self, offset: int, lineno: int):
        """Read the run of ``PTP`` / ``LIN`` lines at ``offset`` as whole arrays (see :func:`scan_lines`)."""
        if self.name is None or self.ended or not self.runs:
            return None
        m = _MOVE_RUN.match(self.text, offset)
        if m is None:
            return None
        words = m.group().replace(" C_DIS", "").split()
        moves, targets = words[0::2], words[1::2]
        rapid = np.array(moves) == "PTP"
        if rapid.any() and None in self.vel["axis"] or not rapid.all() and self.vel["cp"] is None:
            self.runs = False               # the per-line reading says which speed is missing
            return None
        ptp = self._speeds("PTP", lineno) if rapid.any() else (math.nan, math.nan)
        lin = self._speeds("LIN", lineno) if not rapid.all() else (math.nan, math.nan)
        k = len(targets)
        self.moves.add(k, kind=np.where(rapid, MotionKind.RAPID, MotionKind.FEED),
                       target=np.array(targets, dtype=object), speed=np.where(rapid, ptp[0], lin[0]),
                       angular=np.where(rapid, ptp[1], lin[1]), line=np.arange(lineno, lineno + k),
                       base=self.active["$BASE"], tool=self.active["$TOOL"])
        return k, m.end()

    def line(self, lineno: int, raw: str) -> None:
        """Read one line of the module (the definition of the format: every error is worded here)."""
        stripped = raw.strip()
        if ";" in stripped:
            stripped, comment = stripped.split(";", 1)
            stripped = stripped.strip()
            if not stripped and self.name is not None:
                self.comments.append(comment)
        if not stripped or stripped.startswith("&"):
            return
        if self.name is None:
            m = re.match(r"^(?:GLOBAL\s+)?DEF\s+([A-Z_][A-Z0-9_]*)\s*\(\s*\)$", stripped, re.I)
            if not m:
                raise self.fail(lineno, "a module starts with DEF NAME( )", ("DEF NAME( )",))
            self.name = m.group(1)
            return
        if self.ended:
            raise self.fail(lineno, "text after END (robopp reads one routine per module)", ())
        if stripped.upper() == "END":
            self.ended = True
        elif (mv := _MOVE.match(stripped)) is not None:
            move = mv.group(1).upper()
            speed, angular = self._speeds(move, lineno)
            self.moves.add(1, kind=MotionKind.RAPID if move == "PTP" else MotionKind.FEED,
                           target=mv.group(2).upper(), speed=speed, angular=angular, line=lineno,
                           base=self.active["$BASE"], tool=self.active["$TOOL"])
        elif (asg := _ASSIGN.match(stripped)) is not None:
            self._assignment(lineno, asg.group(1).upper(), asg.group(2).strip())
        elif (cl := _CALL.match(stripped)) is not None:
            self.calls.append(cl.group(1))
        else:
            word = re.match(r"^[A-Z_$][A-Z0-9_]*", stripped, re.I)
            key = word.group(0).upper() if word else ""
            if key not in _NO_MOTION:
                what = _UNREAD.get(key, "")
                raise self.fail(lineno, f"{what or 'unsupported statement'}: robopp follows PTP and LIN moves in "
                                f"order", ("PTP NAME", "LIN NAME C_DIS", "$VEL.CP=v", "NAME( )", ";comment"))
            self.ignored[key] = self.ignored.get(key, 0) + 1

    def _assignment(self, lineno: int, var: str, value: str) -> None:
        vel = self.vel
        if var in ("$BASE", "$TOOL"):
            self.active[var] = self._number_of(var, _frame_value(value, var, self.fail, lineno))
        elif var == "$IPO_MODE":
            if value.upper() != "#BASE":
                raise self.fail(lineno, f"$IPO_MODE={value}: robopp reads a tool on the flange (#BASE)",
                                ("$IPO_MODE=#BASE",))
        elif var in ("$VEL.CP", "$VEL.ORI1", "$VEL.ORI2", "$APO.CDIS", "$APO.CPTP", "$APO.CVEL", "$APO.CORI") \
                or re.fullmatch(r"\$VEL_AXIS\[[1-6]\]", var):
            try:
                v = float(value)
            except ValueError:
                raise self.fail(lineno, f"{var}={value}: robopp reads numbers, not expressions",
                                (f"{var}=n",)) from None
            if var.startswith("$VEL") and not v > 0:
                raise self.fail(lineno, f"{var}={value}: a speed must be positive")
            if var in ("$VEL.CP", "$VEL.ORI1", "$VEL.ORI2"):
                vel[var[5:].lower()] = v
            elif var.startswith("$VEL_AXIS"):
                vel["axis"][int(var[-2]) - 1] = v
        elif _NO_PATH.match(var):
            self.ignored[var] = self.ignored.get(var, 0) + 1
        else:
            raise self.fail(lineno, f"assignment to {var} is not followed (it may change the motion)",
                            ("$VEL.CP=v", "$VEL_AXIS[i]=p", "$BASE={...}", "$TOOL={...}", "$APO.CDIS=d"))

    def result(self, dat) -> ReadProgram:
        """The :class:`ReadProgram` of the module read with its data list ``dat`` ((file name, text) or None)."""
        name, moves = self.name, self.moves
        targets = moves["target"]
        if dat is not None:
            positions = _read_dat(dat[0], dat[1], name)
        elif moves.n:
            raise self.fail(int(moves["line"][0]), f"the module moves to {targets[0]}, but its data list "
                            f"{name}.dat is not beside it", (f"{name}.dat",))
        else:
            positions = _dat_columns()
        rows, n_positions = defined_rows(positions["name"], targets)
        if (rows < 0).any():
            i = int(np.flatnonzero(rows < 0)[0])
            raise self.fail(int(moves["line"][i]), f"position {targets[i]} is not declared in {name}.dat")
        kinds, values, config = position_table(positions["kind"][rows], positions["values"][rows],
                                               positions["config"][rows])
        n = len(rows)
        cart, joint = kinds == "cartesian", kinds == "joint"
        mixed = cart.any() and joint.any()
        frames = np.where(cart, moves["base"], -1)
        tools = moves["tool"]
        single = sorted(set(frames[cart].tolist()))
        return ReadProgram(
            name=name, controller=CONTROLLER, kind=moves["kind"], speed=moves["speed"],
            angular_speed=np.radians(moves["angular"]),
            positions="mixed" if mixed else "joint" if joint.any() else "cartesian", pulses=None,
            joints=np.where(joint[:, None], values, np.nan) if joint.any() else None,
            xyzwpr=np.where(cart[:, None], values, np.nan) if cart.any() or not n else None,
            config=config if cart.any() or not n else None,
            user_frame=(single[0] if len(single) == 1 else None) if cart.any() else None,
            tool=int(tools[0]) if n and len(set(tools.tolist())) == 1 else None,
            calls=tuple(self.calls), comments=tuple(self.comments), source=self.source,
            point_positions=kinds if mixed else None, frames=frames, tools=tools, lines=moves["line"],
            position_lines=positions["line"][rows], ignored=tuple(sorted(self.ignored.items())),
            n_positions=n_positions, frame_values=self.frame_values, tool_values=self.tool_values)


# ----------------------------------------------------------------------------- lint

_LINT_SPEED = re.compile(r"^\s*(\$VEL\.CP|\$VEL\.ORI[12]|\$VEL_AXIS\[\d\])\s*=\s*(" + NUMBER + r")\s*$", re.I)
_LINT_VALUE = re.compile(r"\b(X|Y|Z|A|B|C|A[1-6])\s+(" + NUMBER + r")")
#: Runs of lines with no number out of format, as robopp writes them (issue 17): lines that start
#: with a letter other than D (a statement, a move; neither a ``$VEL`` setting nor a ``DECL``), a
#: ``&`` or a ``;``; positions within ±NUMBER_MAX (A, B, C within ±180) with 3 decimals at most.
_MM, _DEG = within_pattern(NUMBER_MAX, DECIMALS), within_pattern(180.0, DECIMALS)
_LINT_RUN = run_pattern(
    r"(?:(?:[&;A-CE-Za-ce-z][^\n]*+"
    rf"|DECL E6POS XP\d++=\{{X {_MM},Y {_MM},Z {_MM},A {_DEG},B {_DEG},C {_DEG},S \d++,T \d++,{_ZERO_AXES}\}}"
    r"|DECL E6AXIS XP\d++=\{" + ",".join(f"A{i} {_MM}" for i in range(1, 7)) + rf",{_ZERO_AXES}\}}"
    r")\n)++")


def lint_krl(lines: list[str], profile):
    """Number formats of a ``.src`` or ``.dat``: ``$VEL.CP`` within (0, the robot's TCP limit] m/s
    with at most 4 decimals, ``$VEL.ORI`` within (0, ``orientation_speed_deg_s``] deg/s, ``$VEL_AXIS``
    whole percent in [1, 100], positions within ±limit (A, B, C within ±180°) with at most 3 decimals.

    Yields
    ------
    str
        ``"line 12: ..."`` for each number out of format.
    """
    cp, ori = feed_units(profile)
    ori = replace(ori, high=_orientation_default(profile))
    messages: list[str] = []

    def run(offset: int, lineno: int):
        m = _LINT_RUN.match(text, offset)
        return None if m is None else (m.group().count("\n"), m.end())

    def line(lineno: int, raw: str) -> None:
        code = raw.split(";", 1)[0]
        if m := _LINT_SPEED.match(code):
            var, v = m.group(1).upper(), m.group(2)
            unit = cp if var == "$VEL.CP" else ori if var.startswith("$VEL.ORI") else RAPID_UNIT
            if not unit.low <= float(v) <= unit.high or decimals(v) > unit.decimals:
                messages.append(f"line {lineno}: {var}={v} is not within [{unit.text(unit.low)}, "
                                f"{unit.text(unit.high)}] {unit.name} with at most {unit.decimals} decimals")
        if re.match(r"^\s*DECL\s+E6(POS|AXIS)\b", code, re.I):
            for key, v in _LINT_VALUE.findall(code):
                limit = 180.0 if key.upper() in ("A", "B", "C") else NUMBER_MAX
                if abs(float(v)) > limit or decimals(v) > DECIMALS:
                    messages.append(f"line {lineno}: {key} {v} is not within ±{limit} with at most {DECIMALS} "
                                    f"decimals")

    text = "\n".join(lines)
    scan_lines(text, lines, 1, len(lines) + 1, 0, run, line)
    yield from messages


def _read_options(profile) -> dict:
    return {"orientation_default": _orientation_default(profile)}


EMITTER = Emitter(suffix="src", controller=CONTROLLER, render=render_krl, read=read_krl, recomment=recomment_krl,
                  written_speed=written_speed, joint_positions={"joints": True},
                  written_duration=written_duration, read_options=_read_options, lint=lint_krl,
                  name_setting="program_name_max", name_letter_first=True,
                  match_config=joints_matching_status_turn, turn_boundaries=turn_boundary_points,
                  cell_numbers=("base_data", "tool_data"), flange_tools=(), companions=("dat",),
                  render_flags={"joints": "writes KUKA E6AXIS joint positions (programs are E6POS poses without it)"},
                  default_render={"joints": False}, default_robot="kr120r2500pro", upper_suffix=False)
