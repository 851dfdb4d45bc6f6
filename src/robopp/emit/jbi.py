"""Yaskawa INFORM jobs (``.JBI``): render from a :class:`RobotProgram`, read back.

Layout written (NX100 / DX / YRC "Job Data Format")::

    /JOB
    //NAME DOOR
    //POS
    ///NPOS 3,0,0,0,0,0
    ///TOOL 1
    ///POSTYPE PULSE
    ///PULSE
    C00000=12345,-2345,...
    //INST
    ///DATE 2024/05/01 12:00
    ///ATTR SC,RW
    ///GROUP1 RB1
    NOP
    'robopp: door.cls
    MOVJ C00000 VJ=50.00 PL=0
    MOVL C00001 V=33.3 PL=0
    END

With ``cartesian=True`` the positions are TCP poses in the user frame (``///USER n``,
``///TOOL n``, ``///POSTYPE USER``, ``///RECTAN``, ``///RCONF ...`` before the first position
and wherever the flags change; x, y, z [mm] with 3 decimals, Rx, Ry, Rz [deg] with 4,
fixed-axis X-Y-Z), and the job is a relative job (``///ATTR SC,RW,RJ``, ``////FRAME USER n``).

Speeds: rapids ``VJ=`` [%, 2 decimals]; feed moves ``V=`` in the controller's linear speed
unit (profile setting ``linear_speed_unit``: 0.1 mm/s steps by default, whole cm/min where the
controller's parameter selects that, :data:`LINEAR_SPEED_UNITS`), rounded down so that the robot
never runs faster than the timed speed (and the CAM feed). A MOVL
whose duration is set by the tool's rotation rather than its travel (a tool-axis change at a
corner: a few µm of TCP travel while the wrist turns degrees, far below the 0.1 mm/s that
``V=`` takes) is written with the TCP's angular speed ``VR=`` [deg/s, 0.1 .. 180.0 in 0.1
steps] instead: the rotation angle of the TCP frame between the two written positions over
the timed duration, rounded down, so the move lasts at least that long (see
:func:`~robopp.emit._common.written_speeds` for which moves). A feed below 0.1 mm/s that no
``VR=`` can time is refused. :func:`written_speed` and :func:`written_duration` give what the
controller runs.

Splitting: a program with more than ``max_points`` positions becomes a main job ``NAME`` that
only calls its parts (``CALL JOB:<part>`` ...) and the parts, each with at most ``max_points``
positions, cut before rapids (see :func:`~robopp.emit._common.split_points`). The job the
user asked for keeps its name and is the one to start; each part begins with a move to its
own first point, so the motion is the same as unsplit. Part names are a cut of the name, a
hash of the whole name and the part number (:func:`~robopp.emit._common.page_names`); each
part's first comment names its main job (``'robopp part 2/3 of NAME``).

``///RCONF`` lines have :func:`~robopp.emit.config.rconf_fields` fields (the profile's controller
``generation``: NX100 6, DX100 and later 24).

Profile settings used (``[controller_settings]``): ``job_name_max``, ``max_points``,
``position_level``, ``user_frame``, ``tool``, ``rapid_vj`` (VJ for rapids without a speed),
``linear_speed_unit``, ``generation`` / ``rconf_fields``.
"""

from __future__ import annotations

import math
import re
from datetime import datetime

import numpy as np

from robopp.emit._common import (NO_DATE, NUMBER, Columns, Emitter, ReadProgram, SpeedUnit, WrittenSpeeds,
                                 ascii_text, decimal_values, decimals, defined_rows, fixed, fixed_pattern,
                                 int_setting, moves_in_blocks, page_names, part_mark, position_table, program_names,
                                 rows_text, run_pattern, run_table, scan_lines, si_speeds, speed_texts, split_points,
                                 within_pattern, written_speeds)
from robopp.emit.config import (RCONF_READ_FIELDS, check_turn_boundaries, check_unflagged_axes, rconf_fields,
                                rconf_from_joints, rconf_turn_boundaries, rconf_unflagged_axes)
from robopp.errors import EmitError, ParseError
from robopp.toolpath import MotionKind

__all__ = ["render_jbi", "recomment_jbi", "read_jbi", "written_speed", "written_duration", "feed_units",
           "linear_speed_unit", "LINEAR_SPEED_UNITS", "lint_jbi", "EMITTER"]

CONTROLLER = "yaskawa"
#: INFORM limits that do not depend on the robot.
COMMENT_MAX = 32           # characters of a ' comment line
PULSE_MAX = 9_999_999      # |pulses| of one axis
MM_MAX = 99_999.999        # |x|, |y|, |z| [mm]
POSITION_INDEX_MAX = 99_999  # C00000 .. C99999


#: ``VJ=`` of rapids [% of the joint speed limits], ``V=`` of feed moves and ``VR=``, the
#: TCP's angular speed [deg/s] of feed moves timed by the tool's rotation.
RAPID_UNIT = SpeedUnit("% (VJ=)", 100.0, 2, 0.01, 100.0)
ANGLE_UNIT = SpeedUnit("deg/s (VR=)", 1.0, 1, 0.1, 180.0, angular=True)
#: ``V=`` in the controller's linear speed unit, by the profile's ``linear_speed_unit``: 0.1 mm/s
#: (the default: mm/s with one decimal) or cm/min (whole numbers; the unit a controller
#: parameter can select, as RoboDK's Motoman post's ``SPEED_CM_MIN`` allows). The tops are the
#: same speed, 9999.9 mm/s.
LINEAR_SPEED_UNITS = {
    "0.1mm/s": SpeedUnit("mm/s (V=)", 1.0, 1, 0.1, 9999.9),
    "cm/min": SpeedUnit("cm/min (V=)", 6.0, 0, 1.0, 59999.0),
}
FEED_UNIT = LINEAR_SPEED_UNITS["0.1mm/s"]
#: Units of a MOVL with the default linear speed unit, preferred first (:func:`feed_units`).
FEED_UNITS = (FEED_UNIT, ANGLE_UNIT)


def linear_speed_unit(profile) -> str:
    """The profile's ``[controller_settings] linear_speed_unit``: ``"0.1mm/s"`` (default) or ``"cm/min"``.

    Raises
    ------
    ProfileError
        Another value.
    """
    from robopp.errors import ProfileError

    value = profile.controller_settings.get("linear_speed_unit", "0.1mm/s")
    key = str(value).replace(" ", "").lower()
    if key not in LINEAR_SPEED_UNITS:
        raise ProfileError(profile.source, "controller_settings.linear_speed_unit",
                           f"expected one of {', '.join(LINEAR_SPEED_UNITS)}, got {value!r}")
    return key


def feed_units(profile) -> tuple[SpeedUnit, SpeedUnit]:
    """Units of a MOVL for this profile, preferred first: ``V=`` in its linear speed unit, ``VR=``."""
    return LINEAR_SPEED_UNITS[linear_speed_unit(profile)], ANGLE_UNIT


def _written_poses(program, profile, cartesian: bool) -> tuple[np.ndarray, np.ndarray]:
    """(n,) chord [mm] and TCP rotation [deg] of each move between the positions as written
    (rounded to 3 and 4 decimals, or to whole pulses), as the controller and ``robopp check``
    read them back."""
    import warnings

    from robopp.errors import UnverifiedValueWarning
    from robopp.timing._replay import tcp_chords_and_angles, tcp_moves

    if cartesian:
        from robopp.robot.transforms import pose_from_xyzwpr, xyzwpr_from_pose

        def moves(rows: slice):
            v = xyzwpr_from_pose(program.T_user_tcp[rows])
            return tcp_chords_and_angles(
                pose_from_xyzwpr(np.concatenate((np.round(v[:, :3], 3), np.round(v[:, 3:], 4)), axis=1)))
    else:
        from robopp.robot.conventions import joints_from_pulses, pulses_from_joints

        def moves(rows: slice):
            with warnings.catch_warnings():        # said once, by the position lines
                warnings.simplefilter("ignore", UnverifiedValueWarning)
                q = joints_from_pulses(profile, pulses_from_joints(profile, program.q[rows]))
            return tcp_moves(profile.kinematics, q, program.T_flange_tcp)

    chord, angle = moves_in_blocks(program.n_points, moves)
    return 1000.0 * chord, np.degrees(angle)


def _written(program, profile, cartesian: bool) -> WrittenSpeeds:
    chord, angle = _written_poses(program, profile, cartesian)
    return written_speeds(program, CONTROLLER, rapid=RAPID_UNIT, rapid_default=float(profile.setting("rapid_vj")),
                          feeds=feed_units(profile), chord=chord, angle=angle)


def written_speed(program, profile, *, cartesian: bool = False) -> np.ndarray:
    """The speed of each move as the job written by :func:`render_jbi` makes the controller run it.

    Parameters
    ----------
    program : RobotProgram
    profile : Profile
        A Yaskawa profile (``rapid_vj`` for the first rapid).
    cartesian : bool
        As for :func:`render_jbi` (the written positions give the chords and angles of
        ``VR=`` moves).

    Returns
    -------
    ndarray, shape (n,)
        Feed moves: ``V=`` [m/s], or for a ``VR=`` move its written chord over its duration
        (see :func:`written_duration`); rapids: ``VJ=`` as a fraction of the joint speed limits.
    """
    return _written(program, profile, cartesian).speed


def written_duration(program, profile, *, cartesian: bool = False) -> np.ndarray:
    """Duration [s] of each ``VR=`` move of the job :func:`render_jbi` writes (the TCP's rotation
    between the written positions over ``VR=``), NaN for the other moves."""
    return _written(program, profile, cartesian).duration


def _position_lines(program, profile, index: range, cartesian: bool, user: int, tool: int) -> list[str]:
    lines: list[str] = []
    if not cartesian:
        from robopp.robot.conventions import pulses_from_joints

        pulses = pulses_from_joints(profile, program.q[index.start:index.stop])
        bad = np.abs(pulses) > PULSE_MAX
        if bad.any():
            i = index.start + int(np.argwhere(bad)[0][0])
            raise EmitError(CONTROLLER, f"point {i} (line {int(program.source_line[i])}): pulses beyond ±{PULSE_MAX}",
                            int(pulses[bad][0]))
        lines += [f"///TOOL {tool}", "///POSTYPE PULSE", "///PULSE"]
        pulses = np.asarray(pulses).astype(np.int64)      # whole pulses (towards zero, as int())
        return lines + rows_text("C%05d=" + ",".join(["%d"] * pulses.shape[1]), np.arange(len(pulses)), pulses)
    from robopp.robot.transforms import xyzwpr_from_pose

    check_unflagged_axes(profile, program.q[index.start:index.stop], program.source_line[index.start:index.stop],
                         CONTROLLER, rconf_unflagged_axes, first=index.start)
    check_turn_boundaries(profile, program.q[index.start:index.stop], program.source_line[index.start:index.stop],
                          CONTROLLER, rconf_turn_boundaries, flags="///RCONF",
                          advice="write pulse positions (no --cartesian)", first=index.start)
    v = xyzwpr_from_pose(program.T_user_tcp[index.start:index.stop])
    mm = np.array(fixed(v[:, :3], 3, MM_MAX, CONTROLLER, "TCP position [mm]")).reshape(-1, 3)
    deg = np.array(fixed(v[:, 3:], 4, 180.0, CONTROLLER, "TCP angle [deg]")).reshape(-1, 3)
    rconf = rconf_from_joints(profile, program.q[index.start:index.stop])
    padding = (0,) * (rconf_fields(profile) - rconf.shape[1])
    lines += [f"///USER {user}", f"///TOOL {tool}", "///POSTYPE USER", "///RECTAN"]
    flags = np.hstack([np.asarray(rconf).astype(np.int64), np.zeros((len(rconf), len(padding)), dtype=np.int64)])
    positions = rows_text("C%05d=%s,%s,%s,%s,%s,%s", np.arange(len(index)), mm, deg)
    # a ///RCONF line before the first position and wherever the flags change
    starts = np.flatnonzero(np.r_[True, np.any(flags[1:] != flags[:-1], axis=1)])
    for start, stop, rconf_line in zip(starts, [*starts[1:], len(index)],
                                       rows_text("///RCONF " + ",".join(["%d"] * flags.shape[1]), flags[starts])):
        lines += [rconf_line, *positions[start:stop]]
    return lines


def _motion_lines(kind, speeds: WrittenSpeeds, units: tuple[SpeedUnit, ...], level: int):
    """The motion lines of the points of a range (positions numbered from 0 in it):
    ``MOVL C00000 V=250.0 PL=0`` (``VR=`` an angular speed) / ``MOVJ C00001 VJ=50.00 PL=0``,
    formatted from the range's arrays (a job's texts at a time)."""
    angular_units = [k for k, u in enumerate(units) if u.angular]

    def motions(index: range) -> list[str]:
        at = slice(index.start, index.stop)
        feed = np.asarray(kind[at]) == MotionKind.FEED
        move = np.where(feed, "MOVL", "MOVJ").astype(object)
        tag = np.where(~feed, "VJ", np.where(np.isin(speeds.unit[at], angular_units), "VR", "V")).astype(object)
        value = speed_texts(speeds, units, RAPID_UNIT, feed, at)
        return rows_text(f"%s C%05d %s=%s PL={level}", move, np.arange(len(index)), tag, value)

    return motions


def _job(name: str, pos_lines: list[str], n_pos: int, body: list[str], created: datetime,
         cartesian: bool, user: int) -> str:
    lines = ["/JOB", f"//NAME {name}", "//POS", f"///NPOS {n_pos},0,0,0,0,0", *pos_lines,
             "//INST", f"///DATE {created:%Y/%m/%d %H:%M}"]
    if cartesian and n_pos:
        lines += ["///ATTR SC,RW,RJ", f"////FRAME USER {user}"]
    else:
        lines.append("///ATTR SC,RW")
    lines += ["///GROUP1 RB1", "NOP", *body, "END"]
    return "\n".join(lines) + "\n"


def render_jbi(program, profile, *, cartesian: bool = False, max_points: int | None = None,
               created: datetime | None = None) -> dict[str, str]:
    """Render a program as Yaskawa INFORM jobs.

    Parameters
    ----------
    program : RobotProgram
        Joint positions (URDF, rad), TCP poses in the user frame [m], kinds and speeds.
    profile : Profile
        A Yaskawa profile (pulses per degree, kinematics, ``[controller_settings]``).
    cartesian : bool
        Write TCP poses in the user frame with RCONF flags instead of pulses.
    max_points : int, optional
        Positions per job before paging; default ``profile.setting("max_points")``.
    created : datetime, optional
        Date for ``///DATE``; 2000/01/01 00:00 when not given (rendering never reads the clock).

    Returns
    -------
    dict of str to str
        Job name -> job text (``"\\n"`` line ends), the main job first.

    Raises
    ------
    EmitError
        Name that cannot be made valid, pulses or coordinates beyond the number format, a
        feed below 0.1 mm/s that ``VR=`` cannot time either (names the point and its source line).
    ProfileError
        A setting or the pulses per degree missing from the profile.

    Warns
    -----
    ClampWarning
        Name or comment cut to length, speed clamped into the controller's range.
    RobotppWarning
        A cut longer than ``max_points`` split inside (names where).
    UnverifiedValueWarning
        The profile's pulses per degree are unverified (pulse jobs).
    """
    name_max, max_points = _job_limits(program, profile, max_points)
    chunks = split_points(program.kind, max_points, program.source_line)
    main, parts = page_names(program.name, CONTROLLER, len(chunks), max_len=name_max)
    created = created or NO_DATE
    level = int_setting(profile, "position_level", 0, 8)
    user = int_setting(profile, "user_frame", 0, 63)
    tool = int_setting(profile, "tool", 0, 63)
    comments = _comment_lines(program)
    motions = _motion_lines(program.kind, _written(program, profile, cartesian), feed_units(profile), level)

    jobs: dict[str, str] = {}
    if not parts:
        body = comments + motions(chunks[0])
        jobs[main] = _job(main, _position_lines(program, profile, chunks[0], cartesian, user, tool),
                          program.n_points, body, created, cartesian, user)
        return jobs
    jobs[main] = _main_job(main, parts, comments, created, cartesian, user)
    for number, (part, index) in enumerate(zip(parts, chunks), start=1):
        body = [f"'{line}" for line in part_mark(number, len(parts), main, COMMENT_MAX)]
        body += motions(index)
        jobs[part] = _job(part, _position_lines(program, profile, index, cartesian, user, tool), len(index),
                          body, created, cartesian, user)
    return jobs


def _job_limits(program, profile, max_points: int | None) -> tuple[int, int]:
    """The longest job name and the positions per job (``max_points``, else the profile's); refused
    for another controller, a ``max_points`` out of range, a program without points."""
    if profile.controller != CONTROLLER:
        raise EmitError(CONTROLLER, f"profile '{profile.name}' is for a {profile.controller} controller", profile.name)
    name_max = int_setting(profile, "job_name_max", 1, 32)
    max_points = max_points if max_points is not None else int_setting(profile, "max_points", 1, POSITION_INDEX_MAX + 1)
    if not 1 <= max_points <= POSITION_INDEX_MAX + 1:
        raise EmitError(CONTROLLER, f"max_points must be in [1, {POSITION_INDEX_MAX + 1}]", max_points)
    if program.n_points == 0:
        raise EmitError(CONTROLLER, "a job needs at least one position", 0)
    return name_max, max_points


def _comment_lines(program) -> list[str]:
    """The program's comments as ``'`` lines, each cut to :data:`COMMENT_MAX` characters (with a warning)."""
    return [f"'{ascii_text(c, COMMENT_MAX, 'comment')}" for c in program.comments]


def _main_job(main: str, parts: list[str], comments: list[str], created: datetime, cartesian: bool, user: int) -> str:
    """The main job of a program split into ``parts``: its comment lines and a CALL of each part."""
    return _job(main, [], 0, comments + [f"CALL JOB:{p}" for p in parts], created, cartesian, user)


def recomment_jbi(files: dict[str, str], program, profile, *, cartesian: bool = False,
                  max_points: int | None = None, created: datetime | None = None) -> dict[str, str] | None:
    """The jobs :func:`render_jbi` writes for ``program``, from ``files``: its jobs for a program
    that differs from ``program`` in its comments alone, rendered with the same options.

    Only the main job of a split program holds the comments: it is rendered again, the parts are
    kept. None for a program in one job (render it again).
    """
    del max_points      # the parts are those of ``files``
    main, *parts = program_names(files)
    if not parts:
        return None
    user = int_setting(profile, "user_frame", 0, 63)
    return {main: _main_job(main, parts, _comment_lines(program), created or NO_DATE, cartesian, user),
            **{name: text for name, text in files.items() if name != main}}


# ----------------------------------------------------------------------------- reading

_POSITION = re.compile(r"^(C|P|BC|BP|EC|EX)(\d{3,5})=(.*)$")
_MOVE = re.compile(r"^(MOVJ|MOVL)\s+C(\d{4,5})\s+(VJ|VR|V)=(\S+)((?:\s+(?:PL=\d+|NWAIT|ACC=\d+|DEC=\d+))*)\s*$")
_CALL = re.compile(r"^CALL\s+JOB:([A-Za-z0-9_]+)\s*$")
_FRAME = re.compile(r"^/{3,4}FRAME\s+(BASE|ROBOT|USER\s+\d+)\s*$")
_CARTESIAN = ("USER", "ROBOT", "BASE")
#: Instructions that move the robot or change the flow, which a check cannot follow.
_UNREAD = {"MOVC": "circular moves", "MOVS": "spline moves", "IMOV": "incremental moves",
           "SMOVL": "synchronised moves", "SMOVC": "synchronised moves", "REFP": "reference points",
           "JUMP": "jumps", "RET": "returns", "SFTON": "shifts", "MSHIFT": "shifts",
           "SPEED": "speed overrides", "MFRAME": "user frames set at run time",
           "SETTOOL": "tools set at run time"}
_INSTRUCTION = re.compile(r"^\*?[A-Z][A-Z0-9_]*")
#: INFORM instructions that do not move the robot: read, counted in ``ignored`` (and ``*LABEL``).
_NO_MOTION = frozenset("""DOUT DIN AOUT PULSE WAIT TIMER MSG PAUSE HAND HSEN TOOLON TOOLOF ARCON ARCOF ARCSET
    SET SETE SETS SETFILE GETE GETS GETFILE GETPOS ADD SUB MUL DIV INC DEC AND OR NOT XOR CLEAR CNVRT
    SQRT SIN COS ATAN SFTOF ADVINIT ADVSTOP SPOT GUNCHG""".split())


#: Runs of lines as robopp writes them, read as whole arrays (issue 17): positions of a pulse or a
#: Cartesian block, motion lines. Every other line, and a run the state before it makes the
#: per-line reading refuse, is read by :meth:`_JobReader.line`, the definition of the format.
_PULSE_RUN = run_pattern(r"(?:C\d{5}=-?\d{1,15}(?:,-?\d{1,15}){5}\n)++")
#: Decimals of x, y, z and Rx, Ry, Rz as :func:`_position_lines` writes them.
_RECTAN_PLACES = (3, 3, 3, 4, 4, 4)
_RECTAN_RUN = run_pattern(r"(?:C\d{5}=" + ",".join(fixed_pattern(p) for p in _RECTAN_PLACES) + r"\n)++")
#: The words of a motion run -> numbers, for :func:`run_table`: MOVJ 0, MOVL 1; VJ 0, V 1, VR 2.
_MOVE_WORDS = (("MOVJ C", "0 "), ("MOVL C", "1 "), (" VJ=", " 0 "), (" V=", " 1 "), (" VR=", " 2 "), (" PL=", " "),
               (".", ""))
_VJ, _V, _VR = 0, 1, 2
#: The words of a position run -> spaces, for :func:`run_table`: ``C`` and the points out, ``=`` and ``,`` blanks.
_POSITION_WORDS = str.maketrans("=,", "  ", "C.")


def _move_rows(text: str, offset: int, units: tuple[SpeedUnit, SpeedUnit, SpeedUnit]):
    """The run of motion lines as robopp writes them at ``offset`` of ``text``, with ``VJ=``, ``V=``,
    ``VR=`` in ``units`` (their decimals): ``(match, table, value)``, ``table`` (k, 5) integers (MOVJ 0
    / MOVL 1, C index, VJ 0 / V 1 / VR 2, speed, PL) and ``value`` (k,) each speed as written; None
    where no run starts."""
    vj, v, vr = (fixed_pattern(u.decimals, signed=False) for u in units)
    m = run_pattern(rf"(?:MOV(?:J C\d{{5}} VJ={vj}|L C\d{{5}} (?:V={v}|VR={vr})) PL=\d{{1,9}}+\n)++").match(text, offset)
    if m is None:
        return None
    table = run_table(m.group(), 5, _MOVE_WORDS)
    return m, table, decimal_values(table[:, 3], np.array([u.decimals for u in units])[table[:, 2]])


def read_jbi(text: str, *, source: str = "<string>", speed_unit: str = "0.1mm/s") -> ReadProgram:
    """Read an INFORM job: robopp's, another post-processor's or a controller's.

    Positions: ``C`` positions in ``///POSTYPE PULSE`` (``///PULSE``) and Cartesian blocks
    (``///POSTYPE USER`` with ``///USER n``, ``ROBOT``, ``BASE``; ``///RECTAN``, ``///RCONF`` of
    6, 8 or 24 fields, the ones after the sixth 0), mixed in one job and each with the
    ``///TOOL n`` before it, as RoboDK's Motoman post and the controllers write them; position
    variables (``P``) are read and not used. Instructions: MOVJ of C positions with ``VJ=``,
    MOVL with ``V=`` (in ``speed_unit``, read as m/s) or ``VR=`` (deg/s, read as rad/s in
    ``angular_speed``, ``speed`` NaN), optional ``PL=``, ``NWAIT``, ``ACC=``, ``DEC=``; ``CALL JOB:``; ``'``
    comments; ``///FRAME`` / ``////FRAME`` BASE, ROBOT or USER n; other non-motion instructions
    (DOUT, TIMER, WAIT, ...) are counted in ``ignored``. CRLF or LF line ends. The
    :class:`ReadProgram` is in SI (Cartesian positions in m and rad; pulses as written).

    Parameters
    ----------
    text : str
    source : str
        File name, for messages.
    speed_unit : str
        The controller's linear speed unit ``V=`` is in (:data:`LINEAR_SPEED_UNITS`).

    Raises
    ------
    ParseError
        Anything else, with the line number and what was expected: circular, spline or
        incremental moves, jumps, base or station axes, 7-axis positions, positions used but
        not defined, NPOS that does not match the positions, a Cartesian block without
        ``///USER`` or ``///RCONF``.
    """
    if speed_unit not in LINEAR_SPEED_UNITS:
        raise ValueError(f"speed_unit must be one of {', '.join(LINEAR_SPEED_UNITS)}, got {speed_unit!r}")
    reader = _JobReader(text.replace("\r\n", "\n"), source, LINEAR_SPEED_UNITS[speed_unit])
    if reader.lines[0].strip() != "/JOB":
        raise reader.fail(1, "a job starts with /JOB", ("/JOB",))
    scan_lines(reader.text, reader.lines, 2, len(reader.lines) + 1, len(reader.lines[0]) + 1, reader.run, reader.line)
    return reader.result()


class _JobReader:
    """The state of :func:`read_jbi` through a job: the block's position type, frame, tool and
    RCONF, the positions (by C index) and moves read so far."""

    def __init__(self, text: str, source: str, v_unit: SpeedUnit):
        self.text, self.source, self.v_unit = text, source, v_unit
        self.lines = text.split("\n")
        self.name = self.npos = None
        self.state = {"postype": None, "rep": None, "user": None, "tool": None, "rconf": None}
        self.positions = Columns(index=(int, ()), values=(float, (6,)), kind=("<U9", ()), rconf=(int, (6,)),
                                 frame=(int, ()), tool=(int, ()), line=(int, ()))
        self.moves = Columns(kind=(np.int8, ()), index=(int, ()), speed=(float, ()), angular=(float, ()),
                             line=(int, ()))
        self.variables = 0
        self.calls: list[str] = []
        self.comments: list[str] = []
        self.ignored: dict[str, int] = {}
        self.fields_seen: set[int] = set()
        self.section = "head"
        self.ended = False

    def fail(self, lineno: int, message: str, expected: tuple[str, ...] = ()) -> ParseError:
        lines = self.lines
        return ParseError(self.source, lineno, 0, message, lines[lineno - 1] if 0 < lineno <= len(lines) else "",
                          expected)

    # -------------------------------------------------------------------- runs (whole arrays)

    def run(self, offset: int, lineno: int):
        """Read the run of position or motion lines at ``offset`` as whole arrays (see :func:`scan_lines`)."""
        if self.ended or self.section not in ("pos", "inst"):
            return None
        if self.section == "inst":
            return self._move_run(offset, lineno)
        state = self.state
        pulse = state["postype"] == "PULSE"
        if state["postype"] is None or state["rep"] is None or not pulse and (
                state["rconf"] is None or state["postype"] == "USER" and state["user"] is None):
            return None                     # the per-line reading says what is missing
        m = (_PULSE_RUN if pulse else _RECTAN_RUN).match(self.text, offset)
        if m is None:
            return None
        table = run_table(m.group().translate(_POSITION_WORDS), 7)
        k = len(table)
        frame = -1 if pulse else state["user"] if state["postype"] == "USER" else -1
        self.positions.add(k, index=table[:, 0], values=table[:, 1:] if pulse else
                           decimal_values(table[:, 1:], _RECTAN_PLACES), kind="pulse" if pulse else "cartesian",
                           rconf=0 if pulse else state["rconf"], frame=frame,
                           tool=-1 if state["tool"] is None else state["tool"], line=np.arange(lineno, lineno + k))
        return k, m.end()

    def _move_run(self, offset: int, lineno: int):
        rows = _move_rows(self.text, offset, (RAPID_UNIT, self.v_unit, ANGLE_UNIT))
        if rows is None:
            return None
        m, table, value = rows
        key = table[:, 2]
        value = np.where(key == _V, value / self.v_unit.scale, value)                 # -> mm/s
        self.moves.add(len(table), kind=np.where(table[:, 0] == 0, MotionKind.RAPID, MotionKind.FEED),
                       index=table[:, 1], speed=np.where(key == _VR, np.nan, value),
                       angular=np.where(key == _VR, value, np.nan), line=np.arange(lineno, lineno + len(table)))
        return len(table), m.end()

    # -------------------------------------------------------------------- one line

    def line(self, lineno: int, raw: str) -> None:
        """Read one line of the job (the definition of the format: every error is worded here)."""
        line = raw.strip()
        if not line:
            return
        if self.ended:
            raise self.fail(lineno, "text after END")
        if self._header(lineno, line):
            return
        if self.section == "pos" and (m := _POSITION.match(line)):
            self._position(lineno, *m.groups())
        elif self.section == "inst" and (m := _MOVE.match(line)):
            self._move(lineno, *m.groups()[:4])
        elif self.section == "inst" and (m := _CALL.match(line)):
            self.calls.append(m.group(1))
        elif self.section == "inst" and line.startswith("'"):
            self.comments.append(line[1:])
        elif line == "END":
            self.ended = True
        elif self.section == "inst" and (m := _INSTRUCTION.match(line)):
            self._instruction(lineno, line, m.group(0))
        else:
            raise self.fail(lineno, "unexpected line", ("C00000=...", "MOVJ", "MOVL", "CALL JOB:", "'comment", "END"))

    def _header(self, lineno: int, line: str) -> bool:
        """Read a line of the job's head or a block's head (``//``, ``///``, NOP); False for any other."""
        state = self.state
        if line.startswith("//NAME "):
            self.name = line[7:].strip()
        elif line in ("//POS", "//INST"):
            self.section = "pos" if line == "//POS" else "inst"
        elif line.startswith("///NPOS "):
            try:
                self.npos = [int(v) for v in line[8:].split(",")]
            except ValueError:
                raise self.fail(lineno, "NPOS needs six integers", ("///NPOS C,BC,EC,P,BP,EX",)) from None
        elif line.startswith(("///USER ", "///TOOL ")):
            try:
                number = int(line[8:])
            except ValueError:
                raise self.fail(lineno, f"{line[3:7]} needs a number", (f"{line[:7]} n",)) from None
            state["user" if line.startswith("///USER") else "tool"] = number
        elif line.startswith("///POSTYPE "):
            kind_text = line[11:].strip()
            if kind_text not in ("PULSE", *_CARTESIAN):
                raise self.fail(lineno, f"position type {kind_text} is not read (tool and master-tool coordinates "
                                f"move with the robot)", ("PULSE", *_CARTESIAN))
            if (kind_text == "PULSE") != (state["rep"] == "PULSE"):     # controllers repeat RECTAN only
                state["rep"] = None                                       # when the representation changes
            state["postype"] = kind_text
        elif line in ("///PULSE", "///RECTAN"):
            if state["postype"] is None:
                raise self.fail(lineno, f"{line} before ///POSTYPE", ("///POSTYPE PULSE|USER|ROBOT|BASE",))
            if (line == "///PULSE") != (state["postype"] == "PULSE"):
                raise self.fail(lineno, f"{line} in a ///POSTYPE {state['postype']} block",
                                ("///PULSE" if state["postype"] == "PULSE" else "///RECTAN",))
            state["rep"] = line[3:]
        elif line.startswith("///RCONF "):
            self._rconf(lineno, line)
        elif line.startswith(("///FRAME", "////FRAME")) and not _FRAME.match(line):
            raise self.fail(lineno, "unknown FRAME", ("///FRAME BASE", "///FRAME ROBOT", "///FRAME USER n"))
        else:
            # the job's frame (each block names its own), the other /// lines, NOP
            return line.startswith("///") or line == "NOP"
        return True

    def _rconf(self, lineno: int, line: str) -> None:
        try:
            rconf = tuple(int(v) for v in line[9:].split(","))
        except ValueError:
            raise self.fail(lineno, "RCONF needs integers", ("///RCONF l,m,n,o,p,q[,...]",)) from None
        if len(rconf) not in RCONF_READ_FIELDS:
            raise self.fail(lineno, f"RCONF has {len(rconf)} fields; controllers write 6 (NX100), 24 (DX100 and "
                            f"later) or 8", ("6, 8 or 24 fields",))
        if any(v not in (0, 1) for v in rconf[:6]) or any(rconf[6:]):
            raise self.fail(lineno, "RCONF fields l..q are 0 or 1 and the unused ones after them 0",
                            ("0|1 x 6, then 0",))
        self.state["rconf"] = rconf[:6]
        self.fields_seen.add(len(rconf))

    def _position(self, lineno: int, letter: str, index: str, body: str) -> None:
        state = self.state
        if letter in ("BC", "BP", "EC", "EX"):
            raise self.fail(lineno, "base and station axes are not read: robopp checks a 6-axis robot",
                            ("C00000=...",))
        if state["postype"] is None or state["rep"] is None:
            raise self.fail(lineno, "position before ///POSTYPE and ///PULSE or ///RECTAN",
                            ("///POSTYPE ...", "///PULSE", "///RECTAN"))
        if letter == "P":
            self.variables += 1
            return
        try:
            values = [float(v) for v in body.split(",")]
        except ValueError:
            raise self.fail(lineno, "a position needs six numbers") from None
        if len(values) == 7 and state["postype"] != "PULSE":
            raise self.fail(lineno, "a 7-axis position (Re) is not read: robopp checks a 6-axis robot")
        if len(values) != 6:
            raise self.fail(lineno, f"a position needs six numbers, got {len(values)}")
        tool = -1 if state["tool"] is None else state["tool"]
        if state["postype"] == "PULSE":
            if any(v != int(v) for v in values):
                raise self.fail(lineno, "pulse positions are integers")
            self.positions.add(1, index=int(index), values=values, kind="pulse", rconf=0, frame=-1, tool=tool,
                               line=lineno)
            return
        if state["rconf"] is None:
            raise self.fail(lineno, "a Cartesian position needs a ///RCONF before it", ("///RCONF l,m,n,o,p,q",))
        if state["postype"] == "USER" and state["user"] is None:
            raise self.fail(lineno, "///POSTYPE USER position without a ///USER n before it", ("///USER n",))
        frame = state["user"] if state["postype"] == "USER" else -1
        self.positions.add(1, index=int(index), values=values, kind="cartesian", rconf=state["rconf"], frame=frame,
                           tool=tool, line=lineno)

    def _move(self, lineno: int, move: str, index: str, key: str, speed: str) -> None:
        if (move == "MOVJ") != (key == "VJ"):
            raise self.fail(lineno, f"{move} takes {'VJ' if move == 'MOVJ' else 'V or VR'}=")
        try:
            value = float(speed)
        except ValueError:
            raise self.fail(lineno, f"{key}= needs a number") from None
        if key == "V":
            value /= self.v_unit.scale                                      # -> mm/s
        self.moves.add(1, kind=MotionKind.RAPID if move == "MOVJ" else MotionKind.FEED, index=int(index),
                       speed=math.nan if key == "VR" else value, angular=value if key == "VR" else math.nan,
                       line=lineno)

    def _instruction(self, lineno: int, line: str, word: str) -> None:
        """An instruction other than MOVJ / MOVL of the form read, CALL JOB:, a comment or END."""
        if word in ("MOVJ", "MOVL"):
            raise self.fail(lineno, f"{word} of a form robopp does not read (to one C position with "
                            f"{'VJ=' if word == 'MOVJ' else 'V= or VR='} and PL=, NWAIT, ACC=, DEC=; no base or "
                            f"station axes)", ("MOVJ C00000 VJ=50.00 PL=0", "MOVL C00001 V=20.0 PL=0"))
        if word in _UNREAD or word.startswith(("MOV", "SMOV")) or word == "CALL" or " IF " in f" {line} ":
            what = _UNREAD.get(word, "conditional instructions and calls other than CALL JOB:, and other moves,")
            raise self.fail(lineno, f"{word}: {what} are not checked (robopp follows MOVJ and MOVL of C "
                            f"positions in order)", ("MOVJ C... VJ=", "MOVL C... V=", "CALL JOB:"))
        if word not in _NO_MOTION and not word.startswith("*"):
            raise self.fail(lineno, f"unexpected line: {word} is not an instruction robopp reads",
                            ("MOVJ", "MOVL", "CALL JOB:", "'comment", "DOUT, WAIT, TIMER, ... (no motion)", "END"))
        self.ignored[word] = self.ignored.get(word, 0) + 1

    # -------------------------------------------------------------------- the program read

    def result(self) -> ReadProgram:
        """The :class:`ReadProgram` of the job read, once its head and positions are checked."""
        npos, moves, positions = self.npos, self.moves, self.positions
        if self.name is None:
            raise self.fail(2, "missing //NAME", ("//NAME",))
        if not self.ended:
            raise self.fail(len(self.lines), "missing END", ("END",))
        if npos is None or len(npos) != 6:
            raise self.fail(2, "missing or bad ///NPOS", ("///NPOS C,BC,EC,P,BP,EX",))
        rows, n_positions = defined_rows(positions["index"], moves["index"])
        if npos[0] != n_positions:
            raise self.fail(2, f"///NPOS says {npos[0]} positions, the job defines {n_positions}")
        if npos[3] != self.variables:
            raise self.fail(2, f"///NPOS says {npos[3]} position variables, the job defines {self.variables}")
        if (rows < 0).any():
            i = int(np.flatnonzero(rows < 0)[0])
            raise self.fail(int(moves["line"][i]), f"position C{int(moves['index'][i]):05d} is not defined")
        kinds, values, config = position_table(positions["kind"][rows], positions["values"][rows],
                                               positions["rconf"][rows])
        n = len(rows)
        pulse, cart = kinds == "pulse", kinds == "cartesian"
        mixed = pulse.any() and cart.any()
        tools, frames = positions["tool"][rows], positions["frame"][rows]
        cart_frames = sorted(set(frames[cart].tolist()))
        kind = moves["kind"]
        return ReadProgram(
            name=self.name, controller=CONTROLLER, kind=kind, speed=si_speeds(kind, moves["speed"]),
            angular_speed=np.radians(moves["angular"]),
            positions="mixed" if mixed else "cartesian" if cart.any() else "pulse",
            pulses=np.where(pulse[:, None], values, 0).astype(np.int64) if pulse.any() or not n else None,
            joints=None, xyzwpr=np.where(cart[:, None], values, np.nan) if cart.any() else None,
            config=config if cart.any() else None,
            user_frame=cart_frames[0] if len(cart_frames) == 1 and cart_frames[0] >= 0 else None,
            tool=int(tools[0]) if n and len(set(tools.tolist())) == 1 and tools[0] >= 0 else None,
            calls=tuple(self.calls), comments=tuple(self.comments), source=self.source,
            point_positions=kinds if mixed else None, frames=frames, tools=tools, lines=moves["line"],
            position_lines=positions["line"][rows], config_fields=tuple(sorted(self.fields_seen)),
            ignored=tuple(sorted(self.ignored.items())), n_positions=n_positions)


_LINT_POSITION = re.compile(r"^C(\d+)=(.*)$")
_LINT_MOVE = re.compile(r"^(MOVJ|MOVL)\s+C\d+\s+(VJ|VR|V)=(\S+)")
#: Runs of lines whose numbers are all within the controller's formats, as robopp writes them
#: (issue 17): pulses of at most ``len(str(PULSE_MAX))`` digits (PULSE_MAX is all nines); x, y, z
#: within ±MM_MAX (99 999.999) with at most 3 decimals and angles within ±180 with at most 4.
_PULSE_DIGITS = len(str(PULSE_MAX))
_LINT_PULSE_RUN = run_pattern(rf"(?:C\d{{5}}=-?\d{{1,{_PULSE_DIGITS}}}(?:,-?\d{{1,{_PULSE_DIGITS}}})*+\n)++")
_MM, _DEG = within_pattern(MM_MAX, 3), within_pattern(180.0, 4)
_LINT_RECTAN_RUN = run_pattern(rf"(?:C\d{{5}}={_MM},{_MM},{_MM},{_DEG},{_DEG},{_DEG}\n)++")


def lint_jbi(lines: list[str], profile):
    """Number formats of a job's lines against the controller: C indices, pulses (integers within
    ±:data:`PULSE_MAX`), x, y, z (±:data:`MM_MAX`, 3 decimals), Rx, Ry, Rz (±180, 4 decimals),
    ``VJ=``, ``V=`` (the profile's linear speed unit), ``VR=`` in their ranges and decimals.

    Yields
    ------
    str
        ``"line 12: ..."`` for each number out of format.
    """
    lint = _JobLint(lines, {"VJ": RAPID_UNIT, "V": feed_units(profile)[0], "VR": ANGLE_UNIT})
    scan_lines(lint.text, lines, 1, len(lines) + 1, 0, lint.run, lint.line)
    yield from lint.messages


class _JobLint:
    """:func:`lint_jbi` through a job: the block's position type, the messages so far."""

    def __init__(self, lines: list[str], units: dict[str, SpeedUnit]):
        self.text = "\n".join(lines)
        self.units = units
        self.postype = None
        self.messages: list[str] = []
        self.runs = True        # False once a run of motion lines holds a speed out of range

    def run(self, offset: int, lineno: int):
        """Skip the run of lines at ``offset`` whose numbers are all in format (see :func:`scan_lines`)."""
        m = (_LINT_PULSE_RUN if self.postype == "PULSE" else _LINT_RECTAN_RUN).match(self.text, offset)
        if m is not None:
            return m.group().count("\n"), m.end()
        units = tuple(self.units[key] for key in ("VJ", "V", "VR"))          # numbered as _VJ, _V, _VR
        rows = _move_rows(self.text, offset, units) if self.runs else None
        if rows is None:
            return None
        m, table, value = rows
        key = table[:, 2]
        low, high = np.array([u.low for u in units])[key], np.array([u.high for u in units])[key]
        if not ((low <= value) & (value <= high)).all():
            self.runs = False           # the per-line check words the speeds out of range
            return None
        return len(table), m.end()

    def line(self, lineno: int, raw: str) -> None:
        """Check one line (the definition of the check: every message is worded here)."""
        line = raw.strip()
        if line.startswith("///POSTYPE "):
            self.postype = line[11:].strip()
        elif m := _LINT_POSITION.match(line):
            self._position(lineno, m.group(1), [v.strip() for v in m.group(2).split(",")])
        elif m := _LINT_MOVE.match(line):
            key, v = m.group(2), m.group(3)
            unit = self.units[key]
            if not re.fullmatch(NUMBER, v) or not unit.low <= float(v) <= unit.high or decimals(v) > unit.decimals:
                self.messages.append(f"line {lineno}: {key}={v} is not within [{unit.low:g}, {unit.high:g}] with at "
                                     f"most {unit.decimals} decimals")

    def _position(self, lineno: int, index: str, values: list[str]) -> None:
        if int(index) > POSITION_INDEX_MAX:
            self.messages.append(f"line {lineno}: position index C{index} beyond C{POSITION_INDEX_MAX}")
        if self.postype == "PULSE":
            for v in values:
                if not re.fullmatch(r"[-+]?\d+", v) or abs(int(v)) > PULSE_MAX:
                    self.messages.append(f"line {lineno}: pulse value '{v}' is not an integer within ±{PULSE_MAX}")
            return
        for axis, v in enumerate(values[:6]):
            limit, places = (MM_MAX, 3) if axis < 3 else (180.0, 4)
            if not re.fullmatch(NUMBER, v) or abs(float(v)) > limit or decimals(v) > places:
                self.messages.append(f"line {lineno}: {'XYZ'[axis] if axis < 3 else 'R' + 'xyz'[axis - 3]} = '{v}' "
                                     f"is not a number within ±{limit} with at most {places} decimals")


def reading_notes(profile, reads) -> list[str]:
    """A note when the jobs read have ``///RCONF`` lines of another field count than the profile writes."""
    from robopp.emit.config import rconf_fields

    written = rconf_fields(profile)
    other = sorted({c for r in reads for c in r.config_fields if c != written})
    if not other:
        return []
    return [f"///RCONF lines of {', '.join(map(str, other))} fields; the profile's controller "
            f"writes {written} (the fields after the sixth are unused)"]


def _match_config(profile, q_branches, ok, config):
    from robopp.emit.config import joints_matching_rconf

    return joints_matching_rconf(profile, q_branches, ok, config)


EMITTER = Emitter(suffix="jbi", controller=CONTROLLER, render=render_jbi, read=read_jbi, recomment=recomment_jbi,
                  written_speed=written_speed, joint_positions={"cartesian": False},
                  written_duration=written_duration,
                  read_options=lambda profile: {"speed_unit": linear_speed_unit(profile)}, lint=lint_jbi,
                  name_setting="job_name_max", name_letter_first=False, match_config=_match_config,
                  turn_boundaries=rconf_turn_boundaries, cell_numbers=("user_frame", "tool"),
                  render_flags={"cartesian": "writes Yaskawa ///RECTAN positions (jobs are in pulses without it)"},
                  default_render={"cartesian": False}, required_keys=("pulses_per_degree",),
                  reading_notes=reading_notes, default_robot="mh80")
