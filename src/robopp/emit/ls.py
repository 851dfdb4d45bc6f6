"""Fanuc TP source programs (``.LS``): render from a :class:`RobotProgram`, read back.

Layout written::

    /PROG  DOOR
    /ATTR
    OWNER       = MNEDITOR;
    COMMENT     = "robopp: door.cls";
    PROG_SIZE   = 1234;
    CREATE      = DATE 24-05-01  TIME 12:00:00;
    MODIFIED    = DATE 24-05-01  TIME 12:00:00;
    FILE_NAME   = ;
    VERSION     = 0;
    LINE_COUNT  = 5;
    MEMORY_SIZE = 1234;
    PROTECT     = READ_WRITE;
    TCD:  STACK_SIZE    = 0, ... PAUSE_REQUEST = 0;
    DEFAULT_GROUP   = 1,*,*,*,*;
    CONTROL_CODE    = 00000000 00000000;
    /MN
       1:  UFRAME_NUM=1 ;
       2:  UTOOL_NUM=1 ;
       3:  !robopp: door.cls ;
       4:J P[1] 50% FINE    ;
       5:L P[2] 33mm/sec CNT100    ;
    /POS
    P[1]{
       GP1:
        UF : 1, UT : 1,     CONFIG : 'N U T, 0, 0, 0',
        X =  1234.567  mm,  Y = ...  mm,  Z = ...  mm,
        W =  -180.000 deg,  P = ... deg,  R = ... deg
    };
    /END

Positions are TCP poses in the user frame (x, y, z [mm], w, p, r [deg] fixed-axis X-Y-Z,
3 decimals) with CONFIG from :mod:`robopp.emit.config`, or with ``joints=True`` joint
angles J1..J6 [deg] in the controller convention (J3 from the horizontal). Rapids are
``J ... n% FINE`` (n from the program's speed fraction). Feed moves are ``L ... v CNTc`` with
the speed in the first unit of :data:`FEED_UNITS` that writes the timed speed within 0.5 %
and never above it: ``25mm/sec`` (integer), ``5cm/min`` (integer; F50 mm/min),
``16.6inch/min`` (one decimal), else the move's duration ``2.5sec`` (one decimal) or
``250msec`` (integer), rounded up: the timed duration (the chord of the program's poses over
its speed, :func:`robopp.timing.feed_duration`), and at least the chord between the written
positions over the speed; when none is that close, the one that comes closest from below.
A move whose duration is set by the tool's rotation rather than its travel (a tool-axis
change at a corner: a few µm of TCP travel while the wrist turns degrees) tries the
duration first, since the controller would run a speed over the rounded written chord; it
takes whichever unit keeps both the joints and the TCP over the written chord no faster than
timed (:func:`~robopp.emit._common.written_speeds`).
:func:`written_speed` and :func:`written_duration` give what the controller runs. ``LINE_COUNT`` is the number of ``/MN`` lines; ``PROG_SIZE``
and ``MEMORY_SIZE`` are the byte size of the ``/MN`` and ``/POS`` text, informative only
(the controller recomputes them when it loads the file).

Splitting is as for JBI: a main program ``NAME`` of ``CALL <part> ;`` lines and parts of at
most ``max_points`` positions each, cut before rapids, named from a cut of the name, its
hash and the part number, each with a first remark ``!robopp part 2/3 of NAME``.

Profile settings used (``[controller_settings]``): ``program_name_max``, ``max_points``,
``uframe``, ``utool``, ``group``, ``cnt``, ``rapid_percent`` (for rapids without a speed).
"""

from __future__ import annotations

import math
import re
from dataclasses import replace
from datetime import datetime

import numpy as np

from robopp.emit._common import (NOT_NUMBER, NO_DATE, NUMBER, Columns, Emitter, ReadProgram, SpeedUnit,
                                 WrittenSpeeds, ascii_text, decimal_values, decimals, defined_rows, fixed,
                                 fixed_pattern, int_setting, page_names, part_mark, position_table, program_names,
                                 quantize, rows_text, run_pattern, run_table, scan_lines, si_speeds, speed_texts,
                                 split_points, within_pattern, written_chords, written_speeds)
from robopp.emit.config import (check_turn_boundaries, check_unflagged_axes, fanuc_config_from_joints,
                                fanuc_config_from_text, fanuc_config_text, fanuc_turn_boundaries,
                                fanuc_unflagged_axes)
from robopp.errors import EmitError, ParseError
from robopp.toolpath import MotionKind

__all__ = ["render_ls", "recomment_ls", "read_ls", "written_speed", "written_duration", "feed_units", "lint_ls",
           "FEED_UNITS", "RAPID_UNIT", "EMITTER"]

CONTROLLER = "fanuc"
COMMENT_MAX = 32          # characters of a ! remark line
PROG_COMMENT_MAX = 16     # characters of the /ATTR COMMENT
NUMBER_MAX = 99_999.999   # |x|, |y|, |z| [mm] and |J| [deg]
POSITION_INDEX_MAX = 9_999


def _remark(text: str, limit: int, what: str, *, warn: bool = True) -> str:
    """``text`` as a TP comment: :func:`ascii_text` without the ``;`` and ``"`` that end one."""
    return ascii_text(text, limit, what, warn=warn).replace(";", ",").replace('"', "'")


#: Speed of joint moves [% of the joint speed limits].
RAPID_UNIT = SpeedUnit("%", 100.0, 0, 1.0, 100.0)
#: Units of a linear move's speed, in the order robopp prefers them, with the teach pendant's
#: ranges (R-30iA/B); the tops of the speed units are the robot's (:func:`feed_units`).
FEED_UNITS = (
    SpeedUnit("mm/sec", 1.0, 0, 1.0, math.inf),
    SpeedUnit("cm/min", 6.0, 0, 1.0, math.inf),
    SpeedUnit("inch/min", 60.0 / 25.4, 1, 0.1, math.inf),
    SpeedUnit("sec", 1.0, 1, 0.1, 3200.0, time=True),
    SpeedUnit("msec", 1000.0, 0, 1.0, 32000.0, time=True),
)


def feed_units(profile) -> tuple[SpeedUnit, ...]:
    """:data:`FEED_UNITS` with the speed units' tops at the robot's TCP limit
    (``floor(tcp_speed_max)`` mm/sec, at least 1, and the same speed in the other units)."""
    top = max(1.0, math.floor(profile.tcp_speed_max * 1000.0))
    return tuple(u if u.time else replace(u, high=float(quantize(top * u.scale, u.decimals)))
                 for u in FEED_UNITS)


def _written(program, profile, joints: bool) -> WrittenSpeeds:
    return written_speeds(program, CONTROLLER, rapid=RAPID_UNIT,
                          rapid_default=float(profile.setting("rapid_percent")), feeds=feed_units(profile),
                          chord=written_chords(program, profile, joints))


def written_speed(program, profile, *, joints: bool = False) -> np.ndarray:
    """The speed of each move as the program written by :func:`render_ls` makes the controller run it.

    Parameters
    ----------
    program : RobotProgram
    profile : Profile
        A Fanuc profile (``tcp_speed_max``, ``rapid_percent`` for the first rapid).
    joints : bool
        As for :func:`render_ls` (the chords of time-based moves are between the written positions).

    Returns
    -------
    ndarray, shape (n,)
        Feed moves: TCP speed [m/s] (a time-based move: its written chord over its duration,
        see :func:`written_duration`); rapids: the ``%`` as a fraction of the joint speed limits.
    """
    return _written(program, profile, joints).speed


def written_duration(program, profile, *, joints: bool = False) -> np.ndarray:
    """Duration [s] of each time-based move (``sec`` / ``msec``) of the program :func:`render_ls`
    writes, NaN for the other moves."""
    return _written(program, profile, joints).duration


def _positions(program, profile, index: range, joints: bool, group: int, uframe: int, utool: int) -> list[str]:
    q = program.q[index.start:index.stop]
    if joints:
        from robopp.robot.conventions import controller_from_joints

        deg = np.degrees(controller_from_joints(profile, q))
        text = np.array(fixed(deg, 3, NUMBER_MAX, CONTROLLER, "joint angle [deg]")).reshape(-1, 6)
        j = [f"J{a + 1}=%10s deg" for a in range(6)]
        return rows_text("\n".join(["P[%d]{", f"   GP{group}:", f"\tUF : {uframe}, UT : {utool},\t",
                                    f"\t{j[0]},\t{j[1]},\t{j[2]},", f"\t{j[3]},\t{j[4]},\t{j[5]}", "};"]),
                         np.arange(1, len(index) + 1), text)
    from robopp.robot.transforms import xyzwpr_from_pose

    check_unflagged_axes(profile, program.q[index.start:index.stop], program.source_line[index.start:index.stop],
                         CONTROLLER, fanuc_unflagged_axes, first=index.start)
    check_turn_boundaries(profile, program.q[index.start:index.stop], program.source_line[index.start:index.stop],
                          CONTROLLER, fanuc_turn_boundaries, flags="the CONFIG turn number",
                          advice="write joint positions (--joints)", first=index.start)
    v = xyzwpr_from_pose(program.T_user_tcp[index.start:index.stop])
    mm = np.array(fixed(v[:, :3], 3, NUMBER_MAX, CONTROLLER, "TCP position [mm]")).reshape(-1, 3)
    deg = np.array(fixed(v[:, 3:], 3, 180.0, CONTROLLER, "TCP angle [deg]")).reshape(-1, 3)
    config = [fanuc_config_text(c) for c in fanuc_config_from_joints(profile, q)]
    x, y, z = (f"{a} = %10s  mm" for a in "XYZ")
    w, p, r = (f"{a} = %10s deg" for a in "WPR")
    return rows_text("\n".join(["P[%d]{", f"   GP{group}:", f"\tUF : {uframe}, UT : {utool},\t\tCONFIG : '%s',",
                                f"\t{x},\t{y},\t{z},", f"\t{w},\t{p},\t{r}", "};"]),
                     np.arange(1, len(index) + 1), config, mm, deg)


def _motion_lines(kind, speeds: WrittenSpeeds, units: tuple[SpeedUnit, ...], cnt: int):
    """The motion lines of the points of a range (positions numbered from 1 in it):
    ``L P[2] 25mm/sec CNT100    ;`` / ``J P[1] 50% FINE    ;``, formatted from the range's arrays (a
    program's texts at a time)."""
    unit_names = np.array([u.name for u in units] + [RAPID_UNIT.name], dtype=object)

    def motions(index: range) -> list[str]:
        at = slice(index.start, index.stop)
        feed = np.asarray(kind[at]) == MotionKind.FEED
        move = np.where(feed, "L", "J").astype(object)
        unit_name = unit_names[np.where(feed, speeds.unit[at], len(units))]
        termination = np.where(feed, f"CNT{cnt}", "FINE").astype(object)
        value = speed_texts(speeds, units, RAPID_UNIT, feed, at)
        return rows_text("%s P[%d] %s%s %s    ;", move, np.arange(1, len(index) + 1), value, unit_name, termination)

    return motions


def _program(name: str, comment: str, mn: list[str], pos: list[str], created: datetime, group: int) -> str:
    body_mn = rows_text("%4d:%s", np.arange(1, len(mn) + 1), np.array(mn, dtype=object))
    body = "\n".join(["/MN", *body_mn, "/POS", *pos]) + "\n"
    size = len(body.encode("ascii"))
    date = f"DATE {created:%y-%m-%d}  TIME {created:%H:%M:%S}"
    head = [f"/PROG  {name}", "/ATTR", "OWNER\t\t= MNEDITOR;", _attr_comment(comment),
            f"PROG_SIZE\t= {size};", f"CREATE\t\t= {date};", f"MODIFIED\t= {date};", "FILE_NAME\t= ;",
            "VERSION\t\t= 0;", f"LINE_COUNT\t= {len(mn)};", f"MEMORY_SIZE\t= {size};", "PROTECT\t\t= READ_WRITE;",
            "TCD:  STACK_SIZE\t= 0,", "      TASK_PRIORITY\t= 50,", "      TIME_SLICE\t= 0,",
            "      BUSY_LAMP_OFF\t= 0,", "      ABORT_REQUEST\t= 0,", "      PAUSE_REQUEST\t= 0;",
            "DEFAULT_GROUP\t= " + ",".join("1" if g == group else "*" for g in range(1, 6)) + ";",
            "CONTROL_CODE\t= 00000000 00000000;"]
    return "\n".join(head) + "\n" + body + "/END\n"


def render_ls(program, profile, *, joints: bool = False, max_points: int | None = None,
              created: datetime | None = None) -> dict[str, str]:
    """Render a program as Fanuc TP source (``.LS``).

    Parameters
    ----------
    program : RobotProgram
        Joint positions (URDF, rad), TCP poses in the user frame [m], kinds and speeds.
    profile : Profile
        A Fanuc profile (kinematics, conventions, ``[controller_settings]``).
    joints : bool
        Write joint positions J1..J6 instead of Cartesian poses with CONFIG.
    max_points : int, optional
        Positions per program before paging; default ``profile.setting("max_points")``.
    created : datetime, optional
        Date for CREATE / MODIFIED; 00-01-01 00:00:00 when not given.

    Returns
    -------
    dict of str to str
        Program name -> text (``"\\n"`` line ends), the main program first.

    Raises
    ------
    EmitError
        Name that cannot be made valid, numbers beyond the format, more than 9999 positions
        per program, a feed move slower than any unit can write.
    ProfileError
        A setting missing from the profile.

    Warns
    -----
    ClampWarning
        Name or comment cut to length, speed clamped into the controller's range.
    RobotppWarning
        A cut longer than ``max_points`` split inside (names where).
    """
    if profile.controller != CONTROLLER:
        raise EmitError(CONTROLLER, f"profile '{profile.name}' is for a {profile.controller} controller", profile.name)
    created = created or NO_DATE
    name_max, max_points = _program_limits(profile, max_points)
    group = int_setting(profile, "group", 1, 5)
    uframe = int_setting(profile, "uframe", 0, 61)
    utool = int_setting(profile, "utool", 0, 29)
    cnt = int_setting(profile, "cnt", 0, 100)
    n = program.n_points
    if n == 0:
        raise EmitError(CONTROLLER, "a program needs at least one position", 0)
    chunks = split_points(program.kind, max_points, program.source_line)
    main, parts = page_names(program.name, CONTROLLER, len(chunks), max_len=name_max)
    comment, remarks = _label(program), _remarks(program)
    frames = [f"  UFRAME_NUM={uframe} ;", f"  UTOOL_NUM={utool} ;"]
    motions = _motion_lines(program.kind, _written(program, profile, joints), feed_units(profile), cnt)

    programs: dict[str, str] = {}
    if not parts:
        mn = frames + remarks + motions(chunks[0])
        programs[main] = _program(main, comment, mn, _positions(program, profile, chunks[0], joints, group, uframe, utool),
                                  created, group)
        return programs
    programs[main] = _main_program(main, parts, comment, remarks, created, group)
    for number, (part, index) in enumerate(zip(parts, chunks), start=1):
        mn = frames + [f"  !{line} ;" for line in part_mark(number, len(parts), main, COMMENT_MAX)]
        mn += motions(index)
        programs[part] = _program(part, comment, mn, _positions(program, profile, index, joints, group, uframe, utool),
                                  created, group)
    return programs


def _program_limits(profile, max_points: int | None) -> tuple[int, int]:
    """The longest program name and the positions per program (``max_points``, else the profile's)."""
    name_max = int_setting(profile, "program_name_max", 1, 36)
    max_points = max_points if max_points is not None else int_setting(profile, "max_points", 1, POSITION_INDEX_MAX)
    if not 1 <= max_points <= POSITION_INDEX_MAX:
        raise EmitError(CONTROLLER, f"max_points must be in [1, {POSITION_INDEX_MAX}]", max_points)
    return name_max, max_points


def _label(program) -> str:
    """The ``/ATTR`` COMMENT of every program and part: the first comment, a label cut silently
    (the first remark holds it whole, and warns when cut)."""
    return _remark(program.comments[0], PROG_COMMENT_MAX, "program comment", warn=False) if program.comments else ""


def _remarks(program) -> list[str]:
    """The program's comments as ``!`` remarks of the main program."""
    return [f"  !{_remark(c, COMMENT_MAX, 'comment')} ;" for c in program.comments]


def _main_program(main: str, parts: list[str], comment: str, remarks: list[str], created: datetime, group: int) -> str:
    """The main program of a program split into ``parts``: its remarks and a CALL of each part."""
    return _program(main, comment, remarks + [f"  CALL {p}    ;" for p in parts], [], created, group)


def _attr_comment(comment: str) -> str:
    return f'COMMENT\t\t= "{comment}";'


def recomment_ls(files: dict[str, str], program, profile, *, joints: bool = False,
                 max_points: int | None = None, created: datetime | None = None) -> dict[str, str] | None:
    """The programs :func:`render_ls` writes for ``program``, from ``files``: its programs for a
    program that differs from ``program`` in its comments alone, rendered with the same options.

    The main program of a split program holds the remarks: it is rendered again; the parts are
    kept while their ``/ATTR`` COMMENT (the first comment) is the same. None for a program in one
    file or a new first comment (render it again).
    """
    del joints, max_points      # a main program of calls holds no positions; the parts are those of ``files``
    main, *parts = program_names(files)
    comment = _label(program)
    if not parts or files[parts[0]].split("\n", 4)[3] != _attr_comment(comment):
        return None
    group = int_setting(profile, "group", 1, 5)
    return {main: _main_program(main, parts, comment, _remarks(program), created or NO_DATE, group),
            **{name: text for name, text in files.items() if name != main}}


# ----------------------------------------------------------------------------- reading

_MN_LINE = re.compile(r"^\s*(\d+):(.*?)\s*;\s*$")
_MOVE = re.compile(r"^([JL])\s+(P|PR)\[(\d+)(?::[^\]]*)?\]\s+(\d+(?:\.\d*)?)\s*"
                   r"(%|mm/sec|cm/min|inch/min|deg/sec|msec|sec)\s+(FINE|CNT\s*\d+)((?:\s+\S+)*)\s*$")
_UNITS = {u.name: u for u in FEED_UNITS}
_CALL = re.compile(r"^CALL\s+([A-Za-z][A-Za-z0-9_]*)$")
_FRAME = re.compile(r"^(UFRAME_NUM|UTOOL_NUM)\s*=\s*(\S+)$")
_POS_BLOCK = re.compile(r"P\[(\d+)(?::[^\]]*)?\]\s*\{(.*?)\}\s*;", re.S)
_NUMBER = r"([-+]?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?)"
_CART = re.compile(r"\bX\s*=\s*{0}\s*mm\s*,\s*Y\s*=\s*{0}\s*mm\s*,\s*Z\s*=\s*{0}\s*mm\s*,\s*"
                   r"W\s*=\s*{0}\s*deg\s*,\s*P\s*=\s*{0}\s*deg\s*,\s*R\s*=\s*{0}\s*deg".format(_NUMBER))
_JOINTS = re.compile(r"\s*,\s*".join(rf"J{i}\s*=\s*{_NUMBER}\s*deg" for i in range(1, 7)))
_UFUT = re.compile(r"UF\s*:\s*(\d+)\s*,\s*UT\s*:\s*(\d+)")
_CONFIG = re.compile(r"CONFIG\s*:\s*'([^']*)'")
_DEFAULT_GROUP = re.compile(r"^DEFAULT_GROUP\s*=\s*([^;]*);")
#: Motion options read (ACC changes the acceleration only); others change the path and are refused.
_MOTION_OPTIONS = re.compile(r"^ACC\d+$")
#: Instructions that change the flow or the path, which a check cannot follow.
_UNREAD = {"JMP": "jumps", "IF": "conditions", "SELECT": "conditions", "FOR": "loops", "ENDFOR": "loops",
           "RUN": "parallel programs", "C": "circular moves", "A": "circular arcs", "CALL": "calls with arguments",
           "UFRAME": "frame changes from registers", "UTOOL": "tool changes from registers"}
_WORD = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*")
#: TP instructions that do not move the robot: read, counted in ``ignored``.
_NO_MOTION = frozenset("""DO RO AO GO SDO SO UO WAIT R PR F M TIMER PAYLOAD OVERRIDE UALM MESSAGE ABORT PAUSE END
    LBL SKIP OFFSET TOOL_OFFSET COL RSR ACC""".split())


def _default_group(lines: list[str], mn_at: int, fail) -> int | None:
    """Line of a ``DEFAULT_GROUP`` without group 1 (a program that moves nothing), else None.

    Takes 5 to 8 fields (R-30iA writes 5, later controllers 7 or 8), group 1 alone or none.
    """
    for lineno in range(2, mn_at):
        m = _DEFAULT_GROUP.match(lines[lineno - 1].strip())
        if m:
            groups = [g.strip() for g in m.group(1).split(",")]
            if not 5 <= len(groups) <= 8 or groups[0] not in ("1", "*") or any(g != "*" for g in groups[1:]):
                raise fail(lineno, f"DEFAULT_GROUP {m.group(1).strip()}: robopp reads programs of motion group 1 "
                           f"alone (5 to 8 fields)", ("DEFAULT_GROUP = 1,*,*,*,*;", "DEFAULT_GROUP = 1,*,*,*,*,*,*;"))
            return lineno if groups[0] == "*" else None
    return None


#: Runs of text as robopp writes it, read as whole arrays (issue 17): motion lines of /MN, and
#: Cartesian or joint positions of /POS. Every other line or block, and a run whose numbering or
#: CONFIG the per-line reading would refuse, is read by :class:`_ProgramReader`'s per-line path.
#: Decimals of positions and joint angles as :func:`_positions` writes them.
_PLACES = 3
_NUM = fixed_pattern(_PLACES)
_BLOCK_HEAD = r"P\[\d{1,9}+\]\{\n   GP1:\n\tUF : \d{1,9}+, UT : \d{1,9}+,\t"
_CART_BLOCK = (_BLOCK_HEAD + r"\tCONFIG : '[A-Z0-9 ,-]*+',\n\tX = *+#  mm,\tY = *+#  mm,\tZ = *+#  mm,\n"
               r"\tW = *+# deg,\tP = *+# deg,\tR = *+# deg\n\};").replace("#", _NUM)
_JOINT_BLOCK = (_BLOCK_HEAD + r"\n\tJ1= *+# deg,\tJ2= *+# deg,\tJ3= *+# deg,\n"
                r"\tJ4= *+# deg,\tJ5= *+# deg,\tJ6= *+# deg\n\};").replace("#", _NUM)
_CART_RUN = run_pattern(rf"\n?{_CART_BLOCK}(?:\n{_CART_BLOCK})*+")
_JOINT_RUN = run_pattern(rf"\n?{_JOINT_BLOCK}(?:\n{_JOINT_BLOCK})*+")
#: Lines of one /POS block robopp writes.
_BLOCK_LINES = 6
#: The units of a move, numbered for the runs (J moves in %); the words of a run -> numbers, longest
#: unit first (``mm/sec`` before ``sec``), the points out.
_RUN_UNITS = (RAPID_UNIT, *FEED_UNITS)
_MN_WORDS = ((":J P[", " 0 "), (":L P[", " 1 "), ("] ", " "),
             *((u.name, f" {k}") for k, u in sorted(enumerate(_RUN_UNITS), key=lambda ku: -len(ku[1].name))),
             (" FINE", " -1"), (" CNT", " "), (";", ""), (".", ""))
_MN_RUN = run_pattern(rf"(?: *+\d{{1,9}}+:(?:J P\[\d{{1,9}}+\] {fixed_pattern(RAPID_UNIT.decimals, signed=False)}%"
                     r"|L P\[\d{1,9}+\] (?:"
                     + "|".join(fixed_pattern(u.decimals, signed=False) + re.escape(u.name) for u in FEED_UNITS)
                     + r")) (?:FINE|CNT\d{1,9}+) {4};\n)++")


def _mn_rows(text: str, offset: int):
    """The run of /MN motion lines as robopp writes them at ``offset`` of ``text``: ``(match, table,
    value)``, ``table`` (k, 6) integers (line number, J 0 / L 1, P index, speed, unit in
    :data:`_RUN_UNITS`, CNT or -1 for FINE) and ``value`` (k,) each speed as written; None where no
    run starts."""
    m = _MN_RUN.match(text, offset)
    if m is None:
        return None
    table = run_table(m.group(), 6, _MN_WORDS)
    return m, table, decimal_values(table[:, 3], np.array([u.decimals for u in _RUN_UNITS])[table[:, 4]])


def read_ls(text: str, *, source: str = "<string>") -> ReadProgram:
    """Read a Fanuc ``.LS`` program: robopp's or another post-processor's (RoboDK, the teach pendant).

    Reads ``J`` moves in ``%`` (as a fraction in ``speed``) and ``L`` moves in ``mm/sec``,
    ``cm/min``, ``inch/min`` (as m/s in ``speed``) or ``sec``, ``msec`` (as seconds in ``duration``) to ``P[n]`` with FINE/CNT and
    ACC; ``UFRAME_NUM`` / ``UTOOL_NUM`` changes anywhere in ``/MN``; ``!`` remarks, ``//``
    commented-out lines, ``CALL NAME``; other instructions that do not move (DO, WAIT, R[],
    ...) are counted in ``ignored``. Positions of group 1, Cartesian with CONFIG and joint
    (J1..J6) mixed as the moves need them; each Cartesian one must be taught in the frame and
    tool active at its move. ``DEFAULT_GROUP`` of 5 to 8 fields; CRLF or LF line ends. The
    :class:`ReadProgram` is in SI (positions in m and rad).

    Raises
    ------
    ParseError
        Anything else, with its line and what was expected: position registers, jumps and
        conditions, circular moves, path options (Offset, Tool_Offset, INC), frames set from
        registers, other motion groups; LINE_COUNT that does not match the /MN lines;
        positions used but not defined; a Cartesian position taught in another UF/UT than the
        one active at its move (the controller refuses it).
    """
    reader = _ProgramReader(text.replace("\r\n", "\n"), source)
    lines = reader.lines
    first = lines[0].split() if lines else []
    if len(first) < 2 or first[0] != "/PROG":
        raise reader.fail(1, "a program starts with /PROG NAME", ("/PROG",))
    (mn_at, mn_offset), (pos_at, pos_offset), (end_at, end_offset) = reader.sections()
    stripped = [line.strip() for line in lines[:mn_at]]
    line_count = None
    for lineno in range(2, mn_at):
        m = re.match(r"^LINE_COUNT\s*=\s*(\d+)\s*;", stripped[lineno - 1])
        if m:
            line_count = int(m.group(1))
    no_group = _default_group(lines, mn_at, reader.fail)
    scan_lines(reader.text, lines, mn_at + 1, pos_at, mn_offset + len(lines[mn_at - 1]) + 1, reader.mn_run,
               reader.mn_line)
    if reader.moves.n and no_group is not None:
        raise reader.fail(no_group, "DEFAULT_GROUP has no motion group, but the program moves",
                          ("DEFAULT_GROUP = 1,*,*,*,*;",))
    if line_count is None:
        raise reader.fail(2, "missing LINE_COUNT in /ATTR", ("LINE_COUNT",))
    if line_count != reader.n_mn:
        raise reader.fail(mn_at, f"LINE_COUNT = {line_count}, but /MN has {reader.n_mn} lines")
    reader.read_positions(reader.text[pos_offset + len(lines[pos_at - 1]) + 1:end_offset - 1],
                          pos_at + 1)
    return reader.result(first[1])


class _ProgramReader:
    """The state of :func:`read_ls` through a program: the frame and tool active in /MN, the
    moves and the positions (by P index) read so far."""

    def __init__(self, text: str, source: str):
        self.text, self.source = text, source
        self.lines = text.split("\n")
        self.active = {"UFRAME_NUM": None, "UTOOL_NUM": None}
        self.moves = Columns(kind=(np.int8, ()), index=(int, ()), speed=(float, ()), duration=(float, ()),
                             line=(int, ()), uframe=(int, ()), utool=(int, ()))
        self.positions = Columns(index=(int, ()), values=(float, (6,)), kind=("<U9", ()), config=(int, (6,)),
                                 uf=(int, ()), ut=(int, ()), line=(int, ()))
        self.calls: list[str] = []
        self.comments: list[str] = []
        self.ignored: dict[str, int] = {}
        self.n_mn = 0
        self.runs = True        # False once a run holds an error: the per-line reading finds and words it

    def fail(self, lineno: int, message: str, expected: tuple[str, ...] = ()) -> ParseError:
        lines = self.lines
        return ParseError(self.source, lineno, 0, message, lines[lineno - 1] if 0 < lineno <= len(lines) else "",
                          expected)

    def sections(self) -> list[tuple[int, int]]:
        """(line, offset) of the first ``/MN``, ``/POS`` and ``/END`` lines, in that order."""
        text = self.text
        found = []
        for word in ("/MN", "/POS", "/END"):
            at = text.find(word)
            while at >= 0:                  # the first line that is the word alone
                start = text.rfind("\n", 0, at) + 1
                stop = text.find("\n", at)
                if text[start:stop if stop >= 0 else len(text)].strip() == word:
                    break
                at = text.find(word, at + 1)
            if at < 0:
                raise self.fail(len(self.lines), f"missing {word}", (word,))
            found.append((text.count("\n", 0, start) + 1, start))
        if not found[0][0] < found[1][0] < found[2][0]:
            raise self.fail(found[1][0], "sections must come in the order /MN, /POS, /END")
        return found

    # -------------------------------------------------------------------- /MN

    def mn_run(self, offset: int, lineno: int):
        """Read the run of motion lines at ``offset`` as whole arrays (see :func:`scan_lines`)."""
        rows = _mn_rows(self.text, offset) if self.runs else None
        if rows is None:
            return None
        m, table, value = rows
        k = len(table)
        if not np.array_equal(table[:, 0], np.arange(self.n_mn + 1, self.n_mn + k + 1)):
            self.runs = False               # the per-line reading says which number is wrong
            return None
        self.n_mn += k
        unit = table[:, 4].astype(int)
        scale = np.array([u.scale for u in _RUN_UNITS])[unit]
        timed = np.array([u.time for u in _RUN_UNITS])[unit]
        rapid = table[:, 1] == 0
        self.moves.add(k, kind=np.where(rapid, MotionKind.RAPID, MotionKind.FEED), index=table[:, 2],
                       speed=np.where(rapid, value, np.where(timed, np.nan, value / scale)),
                       duration=np.where(~rapid & timed, value / scale, np.nan), line=np.arange(lineno, lineno + k),
                       **self._active())
        return k, m.end()

    def _active(self) -> dict:
        """The frame and tool numbers active (-1: none set), as move columns."""
        return {"uframe": -1 if self.active["UFRAME_NUM"] is None else self.active["UFRAME_NUM"],
                "utool": -1 if self.active["UTOOL_NUM"] is None else self.active["UTOOL_NUM"]}

    def mn_line(self, lineno: int, raw: str) -> None:
        """Read one /MN line (the definition of the format: every error is worded here)."""
        if not raw.strip():
            return
        m = _MN_LINE.match(raw)
        if not m:
            raise self.fail(lineno, "a /MN line is 'n:instruction ;'", ("n:... ;",))
        self.n_mn += 1
        if int(m.group(1)) != self.n_mn:
            raise self.fail(lineno, f"line number {m.group(1)}, expected {self.n_mn}")
        instruction = m.group(2).strip()
        if not instruction or instruction.startswith("//"):
            return
        if instruction.startswith("!"):
            self.comments.append(instruction[1:])
        elif mv := _MOVE.match(instruction):
            self._move(lineno, *mv.groups())
        elif fr := _FRAME.match(instruction):
            if not fr.group(2).isdigit():
                raise self.fail(lineno, f"{fr.group(1)}={fr.group(2)}: robopp reads frame numbers, not registers",
                                (f"{fr.group(1)}=n",))
            self.active[fr.group(1)] = int(fr.group(2))
        elif cl := _CALL.match(instruction):
            self.calls.append(cl.group(1))
        elif (word := _WORD.match(instruction)) is not None and word.group(0).upper() in _NO_MOTION:
            self.ignored[word.group(0).upper()] = self.ignored.get(word.group(0).upper(), 0) + 1
        else:
            what = _UNREAD.get(word.group(0).upper(), "") if word else ""
            raise self.fail(lineno, f"{what or 'unsupported instruction'}: robopp follows J and L moves to P[n] in "
                            f"order", ("J P[n] v% FINE", "L P[n] v mm/sec CNTc", "!remark", "UFRAME_NUM=n",
                                       "UTOOL_NUM=n", "CALL NAME"))

    def _move(self, lineno: int, move: str, register: str, index: str, value: str, unit: str, _: str,
              options: str) -> None:
        if register == "PR":
            raise self.fail(lineno, f"PR[{index}]: a position register's value is in the controller, not in the "
                            f"file, so the move cannot be checked", ("P[n]",))
        for option in options.split():
            if not _MOTION_OPTIONS.match(option):
                raise self.fail(lineno, f"motion option {option} is not checked (it changes the path)", ("ACCn",))
        if (move == "J") != (unit == "%") or (move == "L" and unit not in _UNITS):
            raise self.fail(lineno, "robopp reads J moves in %" if move == "J" else
                            f"robopp reads L moves in {', '.join(_UNITS)}")
        if move == "J":
            speed, duration = float(value), math.nan
        elif _UNITS[unit].time:
            speed, duration = math.nan, float(value) / _UNITS[unit].scale
        else:
            speed, duration = float(value) / _UNITS[unit].scale, math.nan
        self.moves.add(1, kind=MotionKind.RAPID if move == "J" else MotionKind.FEED, index=int(index), speed=speed,
                       duration=duration, line=lineno, **self._active())

    # -------------------------------------------------------------------- /POS

    def read_positions(self, pos_text: str, first_line: int) -> None:
        """Read the /POS blocks (``pos_text``, from line ``first_line``): runs of robopp's blocks as
        whole arrays, any other block by :meth:`_block`."""
        consumed = 0
        counted = [0, first_line]           # an offset and its line, counted on as the blocks go

        def line_at(offset: int) -> int:
            counted[1] += pos_text.count("\n", counted[0], offset)
            counted[0] = offset
            return counted[1]

        while True:
            run = self._block_run(pos_text, consumed, line_at(consumed))
            if run is not None:
                consumed = run
                continue
            block = _POS_BLOCK.search(pos_text, consumed)
            if block is None:
                break
            lineno = line_at(block.start())
            if pos_text[consumed:block.start()].strip():
                raise self.fail(lineno, "unexpected text in /POS", ("P[n]{ ... };",))
            consumed = block.end()
            self._block(lineno, int(block.group(1)), block.group(2))
        if pos_text[consumed:].strip():
            raise self.fail(line_at(consumed), "unexpected text in /POS", ("P[n]{ ... };",))

    def _block_run(self, pos_text: str, offset: int, lineno: int) -> int | None:
        """Read the run of robopp's Cartesian or joint blocks at ``offset``; the offset after it, or
        None where none starts (or a CONFIG in it does not read: :meth:`_block` says which)."""
        cart = _CART_RUN.match(pos_text, offset) if self.runs else None
        m = cart or (_JOINT_RUN.match(pos_text, offset) if self.runs else None)
        if m is None:
            return None
        run = m.group()
        first = lineno + run.startswith("\n")
        if cart:
            pieces = run.split("'")         # the CONFIG texts are between the quotes
            try:
                texts, where = np.unique(pieces[1::2], return_inverse=True)
                config = np.array([fanuc_config_from_text(t) for t in texts]).reshape(-1, 6)[where]
            except ValueError:
                self.runs = False           # the per-line reading says which CONFIG does not read
                return None
            table = run_table(" ".join(pieces[0::2]).translate(NOT_NUMBER), 10)   # P, 1 of GP1, UF, UT, X .. R
            values = decimal_values(table[:, 4:], _PLACES)
        else:
            table = run_table(run.translate(NOT_NUMBER), 16)                      # P, 1, UF, UT, (i, Ji) x 6
            values, config = decimal_values(table[:, 5::2], _PLACES), 0
        k = len(table)
        self.positions.add(k, index=table[:, 0], values=values, kind="cartesian" if cart else "joint", config=config,
                           uf=table[:, 2], ut=table[:, 3], line=first + _BLOCK_LINES * np.arange(k))
        return m.end()

    def _block(self, lineno: int, index: int, body: str) -> None:
        """Read one /POS block (the definition of the format: every error is worded here)."""
        if re.search(r"\bGP([2-9])\s*:", body) or not re.search(r"\bGP1\s*:", body):
            raise self.fail(lineno, "robopp reads positions of motion group 1 alone (GP1:)", ("GP1:",))
        if re.search(r"\bE\d\s*=", body):
            raise self.fail(lineno, "extended axes (E1=...) are not read: robopp checks a 6-axis robot")
        ufut = _UFUT.search(body)
        if not ufut:
            raise self.fail(lineno, "position without 'UF : n, UT : n'", ("UF : n, UT : n",))
        uf, ut = int(ufut.group(1)), int(ufut.group(2))
        if (cm := _CART.search(body)) is not None:
            config = _CONFIG.search(body)
            if not config:
                raise self.fail(lineno, "Cartesian position without CONFIG", ("CONFIG : 'N U T, 0, 0, 0'",))
            try:
                row = fanuc_config_from_text(config.group(1))
            except ValueError as exc:
                raise self.fail(lineno, str(exc)) from None
            self.positions.add(1, index=index, values=[float(v) for v in cm.groups()], kind="cartesian", config=row,
                               uf=uf, ut=ut, line=lineno)
        elif (jm := _JOINTS.search(body)) is not None:
            self.positions.add(1, index=index, values=[float(v) for v in jm.groups()], kind="joint", config=0,
                               uf=uf, ut=ut, line=lineno)
        else:
            raise self.fail(lineno, "position is neither X..R nor J1..J6", ("X = ... mm", "J1= ... deg"))

    # -------------------------------------------------------------------- the program read

    def _taught_elsewhere(self, rows: np.ndarray, cart: np.ndarray) -> np.ndarray:
        """(n,) bool: moves to a position not defined, or to a Cartesian one taught in another UF or
        UT than the one active at the move."""
        moves, positions = self.moves, self.positions
        uf, ut = positions["uf"][rows], positions["ut"][rows]
        uframe, utool = moves["uframe"], moves["utool"]
        return (rows < 0) | cart & ((uframe >= 0) & (uf != uframe) | (utool >= 0) & (ut != utool))

    def _move_error(self, i: int, rows: np.ndarray) -> ParseError:
        """The error of move ``i``, one :meth:`_taught_elsewhere` names."""
        index, lineno = int(self.moves["index"][i]), int(self.moves["line"][i])
        if rows[i] < 0:
            return self.fail(lineno, f"position P[{index}] is not defined in /POS")
        uf, ut, pos_line = (int(self.positions[key][rows[i]]) for key in ("uf", "ut", "line"))
        for what, taught, now in (("UF", uf, int(self.moves["uframe"][i])), ("UT", ut, int(self.moves["utool"][i]))):
            if now >= 0 and taught != now:
                number = "UFRAME_NUM" if what == "UF" else "UTOOL_NUM"
                return self.fail(lineno, f"P[{index}] is taught in {what} {taught} (line {pos_line}), but "
                                 f"{number}={now} is active here; the controller refuses the move",
                                 (f"{number}={taught}", f"{what} : {now}"))
        raise AssertionError(f"move {i} has no error")

    def result(self, name: str) -> ReadProgram:
        """The :class:`ReadProgram` of the program read, once each move's position is checked."""
        moves, positions = self.moves, self.positions
        rows, n_positions = defined_rows(positions["index"], moves["index"])
        cart = positions["kind"][rows] == "cartesian"
        bad = self._taught_elsewhere(rows, cart)
        if bad.any():
            raise self._move_error(int(np.flatnonzero(bad)[0]), rows)
        kinds, values, config = position_table(positions["kind"][rows], positions["values"][rows],
                                               positions["config"][rows])
        n = len(rows)
        joint = kinds == "joint"
        mixed = cart.any() and joint.any()
        uf, utool = positions["uf"][rows], moves["utool"]
        frames = np.where(cart & (uf != 0), uf, -1)
        tools = np.where(utool >= 0, utool, positions["ut"][rows])
        single = sorted(set(frames[cart].tolist()))
        kind = moves["kind"]
        return ReadProgram(
            name=name, controller=CONTROLLER, kind=kind, speed=si_speeds(kind, moves["speed"]),
            duration=moves["duration"], positions="mixed" if mixed else "joint" if joint.any() else "cartesian",
            pulses=None, joints=np.where(joint[:, None], values, np.nan) if joint.any() else None,
            xyzwpr=np.where(cart[:, None], values, np.nan) if cart.any() or not n else None,
            config=config if cart.any() or not n else None,
            user_frame=(max(single[0], 0) if len(single) == 1 else None) if cart.any() else None,
            tool=int(tools[0]) if n and len(set(tools.tolist())) == 1 else None,
            calls=tuple(self.calls), comments=tuple(self.comments), source=self.source,
            point_positions=kinds if mixed else None, frames=frames, tools=tools, lines=moves["line"],
            position_lines=positions["line"][rows], ignored=tuple(sorted(self.ignored.items())),
            n_positions=n_positions)


_LINT_VALUE = re.compile(r"\b([XYZWPR]|J[1-6])\s*=\s*(" + NUMBER + r")")
_LINT_MOVE = re.compile(r"^\s*\d+:\s*([JL])\s+P\[(\d+)[^\]]*\]\s+(\S+?)(%|mm/sec|cm/min|inch/min|msec|sec)\s")
#: Runs of /POS lines whose numbers are all within the format, as robopp writes them (issue 17):
#: x, y, z and J1..J6 within ±NUMBER_MAX (99 999.999), w, p, r within ±180, 3 decimals at most.
_MM, _DEG = within_pattern(NUMBER_MAX, 3), within_pattern(180.0, 3)
_LINT_POS_RUN = run_pattern(
    r"(?:(?:P\[\d++\]\{|   GP1:|\tUF : \d++, UT : \d++,\t(?:\tCONFIG : '[A-Z0-9 ,-]*+',)?|\};"
    rf"|\tX = *+{_MM}  mm,\tY = *+{_MM}  mm,\tZ = *+{_MM}  mm,|\tW = *+{_DEG} deg,\tP = *+{_DEG} deg,\tR = *+{_DEG} deg"
    rf"|\tJ1= *+{_MM} deg,\tJ2= *+{_MM} deg,\tJ3= *+{_MM} deg,|\tJ4= *+{_MM} deg,\tJ5= *+{_MM} deg,\tJ6= *+{_MM} deg)"
    r"\n)++")


def lint_ls(lines: list[str], profile):
    """Number formats of a program's lines against the controller: speeds in the range and decimals
    of their unit (``%`` for J moves; :func:`feed_units` with the robot's TCP limit for L moves),
    P indices, positions within ±limit with 3 decimals.

    Yields
    ------
    str
        ``"line 12: ..."`` for each number out of format.
    """
    lint = _ProgramLint(lines, feed_units(profile))
    scan_lines(lint.text, lines, 1, len(lines) + 1, 0, lint.run, lint.line)
    yield from lint.messages


class _ProgramLint:
    """:func:`lint_ls` through a program: the units, the messages so far."""

    def __init__(self, lines: list[str], feeds: tuple[SpeedUnit, ...]):
        self.text = "\n".join(lines)
        self.run_units = (RAPID_UNIT, *feeds)           # numbered as _RUN_UNITS
        self.units = {u.name: u for u in self.run_units}
        self.messages: list[str] = []
        self.runs = True        # False once a run of motion lines holds a number out of range

    def run(self, offset: int, lineno: int):
        """Skip the run of lines at ``offset`` whose numbers are all in format (see :func:`scan_lines`)."""
        m = _LINT_POS_RUN.match(self.text, offset)
        if m is not None:
            return m.group().count("\n"), m.end()
        rows = _mn_rows(self.text, offset) if self.runs else None
        if rows is None:
            return None
        m, table, value = rows
        unit = table[:, 4]
        low = np.array([u.low for u in self.run_units])[unit]
        high = np.array([u.high for u in self.run_units])[unit]
        if not ((low <= value) & (value <= high) & (table[:, 2] <= POSITION_INDEX_MAX)).all():
            self.runs = False           # the per-line check words the numbers out of range
            return None
        return len(table), m.end()

    def line(self, lineno: int, raw: str) -> None:
        """Check one line (the definition of the check: every message is worded here)."""
        if m := _LINT_MOVE.match(raw):
            move, v, unit = m.group(1), m.group(3), self.units[m.group(4)]
            if (move == "J") != (unit is RAPID_UNIT):
                self.messages.append(f"line {lineno}: a {move} move in {unit.name}")
            if (not re.fullmatch(r"\d+(\.\d*)?", v) or not unit.low <= float(v) <= unit.high
                    or decimals(v) > unit.decimals):
                self.messages.append(f"line {lineno}: speed {v}{unit.name} is not within [{unit.text(unit.low)}, "
                                     f"{unit.text(unit.high)}] with at most {unit.decimals} decimals")
            if int(m.group(2)) > POSITION_INDEX_MAX:
                self.messages.append(f"line {lineno}: P[{m.group(2)}] beyond P[{POSITION_INDEX_MAX}]")
        for name, v in _LINT_VALUE.findall(raw):
            limit = 180.0 if name in "WPR" else NUMBER_MAX
            if abs(float(v)) > limit or decimals(v) > 3:
                self.messages.append(f"line {lineno}: {name} = {v} is not within ±{limit} with at most 3 decimals")


def _match_config(profile, q_branches, ok, config):
    from robopp.emit.config import joints_matching_fanuc_config

    return joints_matching_fanuc_config(profile, q_branches, ok, config)


EMITTER = Emitter(suffix="ls", controller=CONTROLLER, render=render_ls, read=read_ls, recomment=recomment_ls,
                  written_speed=written_speed, joint_positions={"joints": True},
                  written_duration=written_duration, lint=lint_ls,
                  name_setting="program_name_max", name_letter_first=True, match_config=_match_config,
                  turn_boundaries=fanuc_turn_boundaries, cell_numbers=("uframe", "utool"), flange_tools=(0,),
                  render_flags={"joints": "writes Fanuc joint positions J1..J6 (programs are Cartesian without it)"},
                  default_render={"joints": False}, default_robot="lrmate200ic")
