"""Pieces the controller emitters share: names, splitting, speeds, number checks, read-back records, writing."""

from __future__ import annotations

import functools
import math
import re
import sys
import warnings
import zlib
from dataclasses import dataclass, field, replace
from datetime import datetime
from pathlib import Path
from typing import Callable

import numpy as np

from robopp.errors import ClampWarning, EmitError, ProfileError, RobotppError, RobotppWarning
from robopp.fileio import write_files_atomic
from robopp.toolpath import MotionKind

__all__ = ["Emitter", "ReadProgram", "SpeedUnit", "WrittenSpeeds", "write_program", "render_unambiguous", "recommented"]

#: Date written when the caller gives no ``created`` (rendering never reads the clock).
NO_DATE = datetime(2000, 1, 1, 0, 0, 0)


#: The :class:`ReadProgram` attributes with one entry per point.
_PER_POINT = ("kind", "speed", "pulses", "joints", "xyzwpr", "config", "duration", "angular_speed",
              "point_positions", "frames", "tools", "lines", "position_lines")


@dataclass(frozen=True, slots=True)
class ReadProgram:
    """A controller program read back from its text (one file), in SI units.

    Lengths [m], angles [rad], speeds [m/s] and [rad/s], durations [s], whatever the file's
    units (the readers convert them); rapid speeds are a fraction of the joint speed limits, as
    in :attr:`robopp.program.RobotProgram.speed`; encoder pulses stay integers.

    One entry per motion instruction, in program order (a position used twice appears twice).

    Attributes
    ----------
    name : str
        Job / program name from the file header.
    controller : str
        ``Profile.controller`` of the format (``"yaskawa"``, ``"fanuc"``, ``"kuka"``).
    kind : ndarray, shape (n,), int8
        :class:`robopp.toolpath.MotionKind`: RAPID for MOVJ / ``J``, FEED for MOVL / ``L``.
    speed : ndarray, shape (n,)
        Feed moves: TCP speed [m/s] (``V=``, ``mm/sec``, ``cm/min``, ``inch/min``, ``$VEL.CP``
        converted), NaN for a move written by its duration or angular speed (see ``duration``,
        ``angular_speed``). Rapids: fraction (0, 1] of the joint speed limits (``VJ=``, ``%``,
        ``$VEL_AXIS`` over 100).
    positions : str
        ``"pulse"`` (Yaskawa PULSE), ``"joint"`` (Fanuc J1..J6) or ``"cartesian"``.
    pulses : ndarray, shape (n, 6), int, or None
        Encoder pulses S..T (``positions == "pulse"``).
    joints : ndarray, shape (n, 6), or None
        Controller joint angles [rad] (Fanuc J3 from the horizontal; ``"joint"``).
    xyzwpr : ndarray, shape (n, 6), or None
        TCP in its user frame (``frames``): x, y, z [m], w, p, r [rad] fixed-axis X-Y-Z
        (``"cartesian"``; :func:`robopp.robot.transforms.matrix_from_euler_xyz`).
    config : ndarray, shape (n, 8) or (n, 6), int, or None
        Yaskawa RCONF fields or Fanuc CONFIG rows (see :mod:`robopp.emit.config`).
    user_frame, tool : int or None
        User frame and tool numbers the positions refer to.
    calls : tuple of str
        Jobs / programs called, in order.
    comments : tuple of str
        Comment lines, in order.
    source : str
        File name, for messages.
    duration : ndarray, shape (n,), or None
        Duration [s] of time-based feed moves (Fanuc ``sec`` / ``msec``), NaN for the others;
        None for formats without time-based moves.
    angular_speed : ndarray, shape (n,), or None
        Angular speed [rad/s] of the TCP for feed moves written by it (Yaskawa ``MOVL ... VR=``),
        NaN for the others (``speed`` is NaN for these); None for formats without it. Such a
        move lasts the rotation angle of the TCP frame between its two positions over this
        speed (:func:`robopp.timing.rotation_angle`): the replay computes it from the poses.
    point_positions : ndarray, shape (n,), str, or None
        ``"pulse"``, ``"joint"`` or ``"cartesian"`` per point, for programs that mix them
        (``positions == "mixed"``; the rows of ``pulses``, ``joints``, ``xyzwpr`` and ``config``
        of the other kinds are 0 or NaN). None: every point is of kind ``positions``.
    frames : ndarray, shape (n,), int, or None
        User frame number each Cartesian position is in; -1 for the robot's own frame
        (Yaskawa ``ROBOT``, ``BASE``; Fanuc ``UF 0``, the world frame) and for joint positions.
    tools : ndarray, shape (n,), int, or None
        Tool number each point is taught (or, Fanuc, moved) with.
    lines : ndarray, shape (n,), int, or None
        Source line of each motion instruction.
    position_lines : ndarray, shape (n,), int, or None
        Source line of each point's position.
    config_fields : tuple of int
        Field counts of the configuration lines read (Yaskawa ``///RCONF``).
    n_positions : int or None
        Positions the file defines (used or not), for the controller's per-program limit.
    ignored : tuple of (str, int)
        Instructions read and left out of the motion (no effect on the path), with their counts.
    frame_values, tool_values : dict of int to ndarray (4, 4)
        User frames [base frame, m] and tools [flange frame, m] whose values the program itself
        holds (KRL ``$BASE = {X ...}``), by the number ``frames`` / ``tools`` give them.
    """

    name: str
    controller: str
    kind: np.ndarray
    speed: np.ndarray
    positions: str
    pulses: np.ndarray | None
    joints: np.ndarray | None
    xyzwpr: np.ndarray | None
    config: np.ndarray | None
    user_frame: int | None
    tool: int | None
    calls: tuple[str, ...]
    comments: tuple[str, ...]
    source: str
    duration: np.ndarray | None = None
    angular_speed: np.ndarray | None = None
    point_positions: np.ndarray | None = None
    frames: np.ndarray | None = None
    tools: np.ndarray | None = None
    lines: np.ndarray | None = None
    position_lines: np.ndarray | None = None
    config_fields: tuple[int, ...] = ()
    ignored: tuple[tuple[str, int], ...] = ()
    n_positions: int | None = None
    frame_values: dict = field(default_factory=dict)
    tool_values: dict = field(default_factory=dict)

    @property
    def n_points(self) -> int:
        return len(self.kind)

    def kinds(self) -> np.ndarray:
        """(n,) position kind of every point (``point_positions``, else ``positions`` throughout)."""
        if self.point_positions is not None:
            return np.asarray(self.point_positions)
        return np.full(self.n_points, self.positions)

    def header(self) -> "ReadProgram":
        """This read without its points (each per-point array empty, its own copy): what it says of the
        file as a whole, held at no cost a point."""
        return replace(self, **{name: np.array(getattr(self, name)[:0]) for name in _PER_POINT
                                if getattr(self, name) is not None})


@dataclass(frozen=True, slots=True)
class Emitter:
    """One controller output format, registered under the ``robopp.emitters`` entry points.

    Attributes
    ----------
    suffix : str
        File suffix without the dot, lower case (``"jbi"``, ``"ls"``); the entry point's name.
    controller : str
        ``Profile.controller`` value this format is for.
    render : callable
        ``render(program, profile, *, max_points=None, created=None, **options)
        -> dict[str, str]`` (name -> text, main first); options are the format's own
        (``cartesian=`` for JBI, ``joints=`` for LS).
    read : callable
        ``read(text, *, source="<string>") -> ReadProgram``.
    written_speed : callable, optional
        ``written_speed(program, profile, **options) -> ndarray (n,)``: the speed of each move
        as the controller will run it after the format's rounding (feed moves [m/s], rapids
        fraction of the joint limits); the same options as ``render``. None: the format
        writes ``program.speed`` as it is.
    written_duration : callable, optional
        ``written_duration(program, profile, **options) -> ndarray (n,)``: the duration [s]
        of each feed move the format writes by its time or by the TCP's angular speed (Fanuc
        ``sec`` / ``msec``, Yaskawa ``VR=``), NaN for the others (they last chord / speed).
        With ``written_speed`` it is what :func:`robopp.timing.replay_speeds` needs
        (``duration=``) to replay the written program. None: no such moves.
    joint_positions : dict
        The render options that write joint positions (``{"joints": True}`` for LS,
        ``{"cartesian": False}`` for JBI): what :func:`render_unambiguous` falls back to.
    read_options : callable, optional
        ``read_options(profile) -> dict``: keyword arguments of ``read`` that come from the
        profile (the JBI ``V=`` unit); used by :meth:`read_for`. None: ``read`` needs none.
    lint : callable, optional
        ``lint(lines, profile) -> iterable of str``: the controller's number formats broken
        by the text's lines (``"line 12: ..."``), for ``robopp check``; run on the program file
        and on each companion. None: not checked.
    name_setting : str, optional
        The profile setting of the longest program name (``"job_name_max"``); None: the naming
        rules of the controller's own emitter (:func:`robopp.emit.emitter_for`) apply.
    name_letter_first : bool
        Program names start with a letter A-Z (then A-Z, 0-9, _); else any of A-Z, 0-9, _.
    match_config : callable, optional
        ``match_config(profile, q_branches (n, 8, 6), ok (n, 8), config) -> (q (n, 6), found (n,))``:
        the joints [rad, URDF] the controller runs for a Cartesian position's configuration
        (``ReadProgram.config`` rows), among the IK branches. None: Cartesian positions not read.
    turn_boundaries : callable, optional
        ``turn_boundaries(profile, q) -> (bad (n, k), deg (n, k), names)``: joints on a boundary
        where the configuration names either turn, for the reader's warning. None: no such boundary.
    cell_numbers : tuple of (str, str), optional
        The profile settings that number its cell's user frame and tool (``("uframe", "utool")``).
    flange_tools : tuple of int
        Tool numbers that stand for the flange itself (Fanuc ``UT 0``).
    companions : tuple of str
        Suffixes of the files written and read with each program file (KRL ``.dat``); ``render``
        returns them under ``"NAME.suffix"`` keys and ``read`` takes them as ``companions=``.
    render_flags : dict
        Boolean render options by name -> what they write (``{"joints": "E6AXIS positions"}``):
        the options a command may pass (the others are refused with what they are for).
    default_render : dict
        What each flag of ``render_flags`` does when not given (positions written by default).
    required_keys : tuple of str
        Top-level profile keys a profile for this controller must have (``pulses_per_degree``).
    reading_notes : callable, optional
        ``reading_notes(profile, reads) -> list of str``: remarks on the files read (each's
        :meth:`ReadProgram.header`: all but its points), for the check report (the JBI
        ``///RCONF`` field counts).
    default_robot : str, optional
        The packaged profile a command uses for this format when ``--robot`` is not given.
    upper_suffix : bool
        The controller's files are ``NAME.JBI``, ``NAME.LS`` (True); False: ``NAME.src`` with its
        ``NAME.dat`` (KRL). The name is always the program's own (:meth:`file_name`).
    recomment : callable, optional
        ``recomment(files, program, profile, *, max_points=None, created=None, **options)
        -> dict[str, str] | None``: what ``render`` writes for ``program``, from the ``files`` it
        wrote with the same options for a program that differs from ``program`` in its comments
        alone: the files that hold the comments rendered again (the main program of calls of a
        split program), the others kept; None where every file holds them (render again). Used
        by :func:`recommented`. None: always render again.
    """

    suffix: str
    controller: str
    render: Callable
    read: Callable
    written_speed: Callable | None = None
    joint_positions: dict = field(default_factory=dict)
    written_duration: Callable | None = None
    read_options: Callable | None = None
    lint: Callable | None = None
    name_setting: str | None = None
    name_letter_first: bool = True
    match_config: Callable | None = None
    turn_boundaries: Callable | None = None
    cell_numbers: tuple[str, str] | None = None
    flange_tools: tuple[int, ...] = ()
    companions: tuple[str, ...] = ()
    render_flags: dict = field(default_factory=dict)
    default_render: dict = field(default_factory=dict)
    required_keys: tuple[str, ...] = ()
    reading_notes: Callable | None = None
    default_robot: str | None = None
    upper_suffix: bool = True
    recomment: Callable | None = None

    def name_max(self, profile) -> int | None:
        """Longest program name of this format for ``profile``: its ``name_setting``, or that of the
        controller's own emitter (:func:`robopp.emit.emitter_for`) when it has none (a plugin's
        format); None: no limit."""
        if self.name_setting is None:
            from robopp.emit import emitter_for

            own = emitter_for(self.controller)
            return own.name_max(profile) if own is not self else None
        return int(profile.setting(self.name_setting))

    def name_for(self, name: str, profile) -> str:
        """The name the controller gives the program asked for as ``name`` (a file stem, ``--name``):
        :func:`controller_name` cut to :meth:`name_max`, without a warning."""
        return controller_name(name, self.controller, max_len=self.name_max(profile))

    def file_name(self, program: str, suffix: str | None = None) -> str:
        """The file of program ``program`` (a rendered name) as the controller sees it:
        ``PROGRAM.JBI``, ``PROGRAM.LS``; ``PROGRAM.src`` and ``PROGRAM.dat`` where the controller's
        suffixes are lower case (:attr:`upper_suffix` False, KRL). ``suffix``: a companion's
        (``"dat"``) instead of the format's own."""
        suffix = self.suffix if suffix is None else suffix
        return f"{program}.{suffix.upper() if self.upper_suffix else suffix.lower()}"

    @property
    def name_charset(self) -> str:
        """The characters a program name takes, in words (for messages)."""
        return "A-Z then A-Z, 0-9, _" if self.name_letter_first else "A-Z, 0-9, _"

    def name_ok(self, name: str) -> bool:
        """Whether ``name`` is made of :attr:`name_charset` (its length is checked apart)."""
        return re.fullmatch(r"[A-Z][A-Z0-9_]*" if self.name_letter_first else r"[A-Z0-9_]+", name) is not None

    def render_options(self, options) -> dict:
        """The render flags of this format taken from ``options`` (an object with attributes, e.g.
        ``ConvertOptions``, or a dict); a flag it does not have is left at :attr:`default_render`."""
        get = options.get if isinstance(options, dict) else lambda k, d: getattr(options, k, d)
        return {flag: bool(get(flag, self.default_render.get(flag, False))) for flag in self.render_flags}

    def program_names(self, files: dict[str, str]) -> list[str]:
        """The programs among rendered ``files`` (their companions, ``"NAME.dat"``, left out), main first."""
        return program_names(files)

    def companion_files(self, path: Path) -> dict[str, Path]:
        """The companions of program file ``path`` that exist beside it, by suffix (any case)."""
        path = Path(path)
        found = {}
        for suffix in self.companions:
            for candidate in _same_name(path.parent, f"{path.stem}.{suffix}"):
                found[suffix] = candidate
        return found

    def read_file(self, profile, path: Path) -> "ReadProgram":
        """Read program file ``path`` (and its companions) with :meth:`read_for`."""
        path = Path(path)
        text = path.read_text(encoding="latin-1")
        if not self.companions:
            return self.read_for(profile, text, source=str(path))
        companions = {k: (str(p), p.read_text(encoding="latin-1")) for k, p in self.companion_files(path).items()}
        return self.read_for(profile, text, source=str(path), companions=companions)

    def read_for(self, profile, text: str, *, source: str = "<string>", **more) -> "ReadProgram":
        """``read`` with the options this profile's controller needs (``read_options``)."""
        options = self.read_options(profile) if self.read_options is not None else {}
        return self.read(text, source=source, **options, **more)

    def write(self, files: dict[str, str], path: Path, profile, *, force: bool = False) -> list[Path]:
        """Write rendered files; see :func:`write_program`."""
        return write_program(files, path, profile, force=force)


def render_unambiguous(emitter: Emitter, program, profile, **options) -> dict[str, str]:
    """``emitter.render``, falling back to joint positions where Cartesian ones cannot name a turn.

    A Cartesian position with J1/J4/J6 (Fanuc) or S/R/T (Yaskawa) on a turn boundary is
    ambiguous to the controller (:class:`robopp.errors.TurnBoundaryError`); the program is
    then written in the emitter's ``joint_positions`` instead, with a warning that says so.
    """
    from robopp.errors import RobotppWarning, TurnBoundaryError

    try:
        return emitter.render(program, profile, **options)
    except TurnBoundaryError as error:
        if not emitter.joint_positions or all(options.get(k) == v for k, v in emitter.joint_positions.items()):
            raise
        warnings.warn(f"wrote joint positions instead of Cartesian ones: {error.limit.split(';')[0]}",
                      RobotppWarning, stacklevel=2)
        return emitter.render(program, profile, **{**options, **emitter.joint_positions})


def program_names(files: dict[str, str]) -> list[str]:
    """The programs among rendered ``files`` (their companions, ``"NAME.dat"``, left out), main first,
    then the parts it calls in order."""
    return [name for name in files if "." not in name]


def recommented(emitter: Emitter, files: dict[str, str], program, profile, **options) -> dict[str, str]:
    """:func:`render_unambiguous` of ``program``, from the ``files`` it gave with the same ``options``
    for a program that differs from ``program`` in its comments alone (a new cycle time in the
    header): only the files that hold the comments are rendered again where the emitter says which
    (:attr:`Emitter.recomment`; a main program of calls holds no position, so the joint positions
    :func:`render_unambiguous` may have fallen back to do not change it), else all of them."""
    if emitter.recomment is not None:
        again = emitter.recomment(files, program, profile, **options)
        if again is not None:
            return again
    return render_unambiguous(emitter, program, profile, **options)


def newline_of(profile) -> str:
    """Line end the profile asks for (``setting("newline")``: ``"crlf"`` or ``"lf"``)."""
    value = str(profile.setting("newline"))
    table = {"crlf": "\r\n", "\r\n": "\r\n", "lf": "\n", "\n": "\n"}
    if value.lower() not in table:
        raise ProfileError(profile.source, "newline", f"expected 'crlf' or 'lf', got {value!r}")
    return table[value.lower()]


def int_setting(profile, key: str, low: int, high: int) -> int:
    """An integer controller setting within [low, high], or ``ProfileError``."""
    value = profile.setting(key)
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not low <= value <= high:
        raise ProfileError(profile.source, key, f"expected an integer in [{low}, {high}], got {value!r}")
    return int(value)


# ----------------------------------------------------------------------------- names

_INVALID = re.compile(r"[^A-Z0-9_]+")


def _cleaned(name: str, controller: str) -> str:
    """``name`` upper-cased, each run of characters outside A-Z, 0-9, _ one ``_``, no ``_`` at the
    ends, ``P`` in front when it starts with a digit."""
    cleaned = _INVALID.sub("_", name.strip().upper()).strip("_")
    if not cleaned:
        raise EmitError(controller, "program name needs at least one of A-Z, 0-9", name)
    return cleaned if cleaned[0].isalpha() else "P" + cleaned


def controller_name(name: str, controller: str, *, max_len: int | None) -> str:
    """The name a controller gives the program asked for as ``name`` (the one naming rule of
    ``convert``, ``post``, ``batch`` and every emitter).

    Upper case; each run of characters outside A-Z, 0-9, _ becomes one ``_``; no ``_`` at the
    ends; ``P`` in front of a name that starts with a digit (Fanuc and KUKA names start with a
    letter; robopp's do for every controller, ``2nd op.nc`` -> ``P2ND_OP``); cut to ``max_len``
    characters (None: not cut), without the ``_`` the cut leaves at the end
    (``mech491_variable_axis.cls`` -> ``MECH491``, not ``MECH491_``).

    Raises
    ------
    EmitError
        No letter or digit in ``name``.
    """
    return _cleaned(name, controller)[:max_len].rstrip("_")


def clean_name(name: str, controller: str, *, max_len: int) -> str:
    """:func:`controller_name`, with a :class:`ClampWarning` when the name is cut (the name is not a
    value the program depends on)."""
    cleaned = _cleaned(name, controller)
    named = controller_name(name, controller, max_len=max_len)
    if len(cleaned) > max_len:
        warnings.warn(f"program name '{cleaned}' cut to {max_len} characters: '{named}'", ClampWarning, stacklevel=3)
    return named


_BASE36 = "0123456789ABCDEFGHIJKLMNOPQRSTUVWXYZ"
#: Characters of the name hash in part names (36³ = 46656 values).
NAME_HASH_LENGTH = 3


def name_hash(name: str, length: int = NAME_HASH_LENGTH) -> str:
    """``length`` base-36 characters (0-9, A-Z) of the CRC-32 of ``name`` (deterministic)."""
    value = zlib.crc32(name.encode("utf-8")) % 36 ** length
    return "".join(_BASE36[value // 36 ** k % 36] for k in reversed(range(length)))


def page_names(name: str, controller: str, n_pages: int, *, max_len: int) -> tuple[str, list[str]]:
    """Main name and the names of its ``n_pages`` parts, each at most ``max_len`` characters.

    A part name is a cut of the main name, :data:`NAME_HASH_LENGTH` base-36 characters of a
    hash of the whole (cleaned, uncut) main name, and the part number with a fixed number of
    digits: ``HUMMAN_A`` -> ``HUMW841``, ``HUMMAN_B`` -> ``HUMLCU1``. Two programs with
    different names get different part names but by a hash collision (which
    :func:`write_program` catches). The hash is shortened to 2 characters when the number
    needs the room; when no part name fits, or a part name would be the main name,
    :class:`EmitError`.
    """
    main = clean_name(name, controller, max_len=max_len)
    if n_pages == 1:
        return main, []
    full = _cleaned(name, controller)
    digits = len(str(n_pages))
    length = min(NAME_HASH_LENGTH, max_len - digits - 1)
    if length < 2:
        raise EmitError(controller, f"no part names for {n_pages} parts fit in {max_len} characters", name)
    base = full[:max_len - digits - length]
    parts = [f"{base}{name_hash(full, length)}{k:0{digits}d}" for k in range(1, n_pages + 1)]
    if main in parts:
        raise EmitError(controller, f"part name {main} would be the main program's name; rename the program", name)
    return main, parts


#: Marker of a part's comment that names its main program (``robopp part 2/3 of DOOR``).
PART_MARK = "robopp part"
_MARK = re.compile(rf"^{PART_MARK} (\d+)/(\d+) of(?: ([A-Z0-9_]+))?\s*$")


def part_mark(k: int, n: int, main: str, limit: int) -> list[str]:
    """Comment lines that tie part ``k`` of ``n`` to its main program (read by :func:`owner_of`).

    One line ``robopp part k/n of MAIN``, or two (``robopp part k/n of``, ``MAIN``) when that
    is longer than the controller's ``limit`` characters per comment.
    """
    line = f"{PART_MARK} {k}/{n} of {main}"
    return [line] if len(line) <= limit else [f"{PART_MARK} {k}/{n} of", main]


def owner_of(read: ReadProgram) -> tuple[str, str]:
    """The main program a read file belongs to, and what it is: ``("DOOR", "part 2/3 of program
    DOOR")`` for a part (from its :func:`part_mark`), ``("DOOR", "program DOOR")`` for any other."""
    comments = [c.strip() for c in read.comments]
    for j, comment in enumerate(comments):
        match = _MARK.match(comment)
        if match:
            owner = match.group(3) or (comments[j + 1] if j + 1 < len(comments) else "")
            return owner, f"part {match.group(1)}/{match.group(2)} of program {owner}"
    return read.name, f"program {read.name}"


# ----------------------------------------------------------------------------- splitting

class Columns:
    """The rows a reader gathers in file order, column by column: a run of lines at a time (whole
    arrays, :func:`run_table`) or one line (one value per column).

    Parameters
    ----------
    **columns : (dtype, tuple)
        Each column's dtype and the shape of one row of it (``()`` for one value a row).
    """

    def __init__(self, **columns):
        self._shapes = columns
        self._chunks: dict[str, list[np.ndarray]] = {name: [] for name in columns}
        self.n = 0

    def add(self, n: int, **values) -> None:
        """Append ``n`` rows; each column is given as ``n`` rows or as one row for all of them."""
        for name, (dtype, shape) in self._shapes.items():
            value = np.asarray(values[name], dtype=dtype)
            self._chunks[name].append(value if value.shape == (n, *shape) else np.broadcast_to(value, (n, *shape)))
        self.n += n

    def __getitem__(self, name: str) -> np.ndarray:
        dtype, shape = self._shapes[name]
        chunks = self._chunks[name]
        return np.concatenate(chunks) if chunks else np.zeros((0, *shape), dtype=dtype)


def run_table(text: str, width: int, words=()) -> np.ndarray:
    """(k, width) integers of a run of lines a reader's pattern matched, once its words are replaced
    by spaces (and each ``(word, number)`` of ``words`` by its number, e.g. ``MOVJ`` by 0):
    ``k * width`` integers separated by blanks, in one call. Numbers with a fixed number of
    decimals go in with their point taken out (:func:`decimal_values`)."""
    for word, number in words:
        text = text.replace(word, number)
    return np.fromstring(text, dtype=np.int64, sep=" ").reshape(-1, width)


def decimal_values(digits, places) -> np.ndarray:
    """Numbers written with ``places`` decimals and read with their point taken out (``-12.345`` ->
    -12345) -> the numbers, exactly as ``float()`` reads their text: the written value is the
    integer over ``10 ** places``, and one division rounds it correctly."""
    return np.asarray(digits) / 10.0 ** np.asarray(places)


@functools.lru_cache(maxsize=64)
def run_pattern(pattern: str) -> re.Pattern:
    """Compile the pattern of a run of lines. Its possessive repeats (``++``, ``*+``, ``{m,n}+``,
    Python 3.11) never need to give back what they took (a number stops at a letter or a comma, a
    run at the first line of another kind), so without them it matches the same text (more slowly):
    so it is compiled on Python 3.10, and before 3.11.5, whose possessive repeats could match what
    the plain ones do not (CPython gh-106052, gh-100061; Debian 12's python3 is 3.11.2). ASCII:
    ``\\d`` is 0-9 alone, the only digits of a file read as latin-1, and matched about 1.6 times as
    fast as every Unicode digit (a text with others goes to the per-line reading, the definition)."""
    return re.compile(pattern if sys.version_info >= POSSESSIVE_REPEATS else without_possessive(pattern), re.ASCII)


#: The first Python whose possessive repeats match as documented (CPython gh-106052, gh-100061).
POSSESSIVE_REPEATS = (3, 11, 5)


def without_possessive(pattern: str) -> str:
    """``pattern`` without its possessive repeats (``\\d++`` -> ``\\d+``, ``*+`` -> ``*``), as Python
    3.10 takes it; a pattern has no ``+`` after a repeat but those."""
    return re.sub(r"(?<=[*+?}])\+", "", pattern)


def fixed_pattern(places: int, *, signed: bool = True) -> str:
    """Regular expression of a number with exactly ``places`` decimals as :func:`fixed` writes it (no
    ``-`` before a zero: ``-0.000`` is -0.0, its digits 0), for the runs :func:`decimal_values` reads."""
    sign = r"(?:-(?=[0-9.]*?[1-9]))?" if signed else ""
    return sign + (rf"\d{{1,9}}+\.\d{{{places}}}" if places else r"\d{1,9}+")     # exact in float and int64


def defined_rows(keys, wanted) -> tuple[np.ndarray, int]:
    """Row of the last definition of each of ``wanted`` among ``keys`` (-1: none; a later definition
    of a position replaces an earlier one, as the controller takes it), and how many keys differ."""
    keys, wanted = np.asarray(keys), np.asarray(wanted)
    if not len(keys):
        return np.full(len(wanted), -1, dtype=np.int64), 0
    order = np.argsort(keys, kind="stable")            # each key's definitions in file order
    ordered = keys[order]
    last = np.r_[ordered[1:] != ordered[:-1], True]    # the last definition of each key
    distinct, rows = ordered[last], order[last]
    at = np.minimum(np.searchsorted(distinct, wanted), len(distinct) - 1)
    return np.where(distinct[at] == wanted, rows[at], -1).astype(np.int64), len(distinct)


def position_table(kinds: np.ndarray, values: np.ndarray, config: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The positions of the moves a reader found, as :class:`ReadProgram` holds them: ``kinds``
    (n,) ``"pulse"``, ``"joint"`` or ``"cartesian"``, ``values`` (n, 6) in file units -> kinds,
    values in SI (:func:`si_positions`), ``config`` (n, k) int with the rows of the non-Cartesian
    positions zero."""
    kinds = np.asarray(kinds, dtype="<U9")
    cart = kinds == "cartesian"
    config = np.where(cart[:, None], np.asarray(config, dtype=int), 0)
    return kinds, si_positions(kinds, np.asarray(values, dtype=float).reshape(-1, 6)), config


def scan_lines(text: str, lines: list[str], first: int, stop: int, offset: int, run, line) -> None:
    """Read lines ``first`` .. ``stop - 1`` (1-based) of ``text``, whose line ``first`` starts at
    character ``offset`` (``lines`` is ``text.split("\\n")``).

    ``run(offset, lineno)`` reads the run of lines that starts there as whole arrays and returns
    ``(lines read, offset after them)``, or None where none starts (a run holds lines of its own
    kind only, so it never reaches past ``stop``); ``line(lineno, text)`` reads one line: the
    definition of the format, which also words every error.
    """
    lineno = first
    while lineno < stop:
        took = run(offset, lineno)
        if took is not None:
            count, offset = took
            lineno += count
            continue
        raw = lines[lineno - 1]
        line(lineno, raw)
        offset += len(raw) + 1
        lineno += 1


#: Every character of a run but digits and ``-`` -> space, points out: the integers of
#: :func:`run_table` (:func:`decimal_values` puts the points back).
NOT_NUMBER = str.maketrans({chr(c): None if chr(c) == "." else " " for c in range(128) if chr(c) not in "0123456789-"})


def within_pattern(limit: float, places: int) -> str:
    """Regular expression of a signed number with 1 to ``places`` decimals and ``|value| <= limit``,
    for the limits of the formats: 180 [deg] or all nines (99 999.999 with ``places`` 3)."""
    if limit == 180.0:
        return rf"-?(?:(?:1[0-7]\d|\d{{1,2}})\.\d{{1,{places}}}|180\.0{{1,{places}}})"
    digits = len(str(int(limit)))
    if not math.isclose(limit, 10.0 ** digits - 10.0 ** -places):
        raise ValueError(f"no pattern for the limit {limit} with {places} decimals")
    return rf"-?\d{{1,{digits}}}\.\d{{1,{places}}}"


def si_positions(kinds: np.ndarray, values: np.ndarray) -> np.ndarray:
    """(n, 6) position values as a file writes them -> SI, row by row by ``kinds``: pulses as they
    are; joint angles [deg] -> [rad]; Cartesian x, y, z [mm] -> [m] and w, p, r [deg] -> [rad]."""
    out = np.array(values, dtype=float)
    joint, cart = kinds == "joint", kinds == "cartesian"
    out[joint] = np.radians(out[joint])
    out[cart, :3] = out[cart, :3] / 1000.0
    out[cart, 3:] = np.radians(out[cart, 3:])
    return out


def si_speeds(kind: np.ndarray, written: np.ndarray) -> np.ndarray:
    """(n,) speeds as read -> :attr:`ReadProgram.speed`: feed moves [mm/s] -> [m/s], rapids [%] ->
    fraction of the joint speed limits."""
    written = np.asarray(written, dtype=float)
    return np.where(np.asarray(kind) == MotionKind.FEED, written * 1e-3, written / 100.0)


def split_points(kind, max_points: int, source_line) -> list[range]:
    """Point ranges of at most ``max_points`` each, cut where the tool is off the part.

    A program is cut only before a RAPID point, so that each part starts with a rapid and
    the robot never waits on the surface between two programs: whole cuts (a rapid and the
    feed moves after it) are packed greedily into parts. Only a cut longer than
    ``max_points`` is split inside, with a :class:`RobotppWarning` naming the points and
    source lines where the robot will stop on the surface.

    Parameters
    ----------
    kind : array_like, shape (n,)
        :class:`~robopp.toolpath.MotionKind` of each point.
    max_points : int
        Positions per program (>= 1).
    source_line : array_like, shape (n,)
        Source line of each point, for the warning.

    Returns
    -------
    list of range
        Consecutive ranges covering ``0 .. n`` (one range when ``n <= max_points``).
    """
    if max_points < 1:
        raise EmitError("robopp", "max_points must be at least 1", max_points)
    kind = np.asarray(kind)
    n = len(kind)
    if n <= max_points:
        return [range(0, n)]
    cut_starts = [0, *(int(i) for i in np.flatnonzero(kind[1:] == MotionKind.RAPID) + 1), n]
    parts: list[range] = []
    mid_cut: list[int] = []
    start = 0
    for a, b in zip(cut_starts[:-1], cut_starts[1:]):
        if b - start <= max_points:
            continue
        if a > start:
            parts.append(range(start, a))
            start = a
        while b - start > max_points:
            parts.append(range(start, start + max_points))
            start += max_points
            mid_cut.append(start)
    parts.append(range(start, n))
    if mid_cut:
        lines = np.asarray(source_line)
        where = ", ".join(f"point {i} (line {int(lines[i])})" for i in mid_cut[:5])
        more = f" and {len(mid_cut) - 5} more" if len(mid_cut) > 5 else ""
        warnings.warn(f"a cut is longer than the {max_points} positions a program holds; split inside the cut "
                      f"at {where}{more}: the robot stops on the surface there between two programs",
                      RobotppWarning, stacklevel=3)
    return parts


# ----------------------------------------------------------------------------- numbers

def fixed(values: np.ndarray, decimals: int, limit: float, controller: str, what: str) -> list[str]:
    """Format numbers with ``decimals`` decimals; ``EmitError`` when one is beyond ``limit``."""
    values = np.asarray(values, dtype=float)
    rounded = np.round(values, decimals)
    bad = ~np.isfinite(rounded) | (np.abs(rounded) > limit)
    if bad.any():
        index = int(np.flatnonzero(bad.ravel())[0])
        raise EmitError(controller, f"{what} outside the number format ±{limit}", float(values.ravel()[index]))
    # ``+ 0.0`` turns -0.0 into 0.0, so a tiny negative value never prints as "-0.000".
    return fixed_text(rounded.ravel() + 0.0, decimals)


def fixed_text(values: np.ndarray, decimals: int) -> list[str]:
    """``f"{v:.{decimals}f}"`` of every value (flattened), in one formatting call."""
    return rows_text(f"%.{decimals}f", np.asarray(values, dtype=float).ravel())


def rows_text(fmt: str, *columns) -> list[str]:
    """``fmt % row`` for every row of ``columns``, in one ``%`` over all rows.

    A 100k-point program's position and motion lines are one string formatting of whole arrays
    instead of a Python formatting per point (issue 17).

    Parameters
    ----------
    fmt : str
        printf-style format of one row; a ``fmt`` with ``\n`` in it gives that many lines more
        per row.
    *columns : array_like, shape (n,) or (n, m)
        Values of each row in the order ``fmt`` takes them: numbers, or text (already formatted).

    Returns
    -------
    list of str
        The lines, row by row.
    """
    return _formatted(fmt, columns, "\n")


def row_texts(fmt: str, *columns) -> list[str]:
    """``fmt % row`` for every row of ``columns`` (as :func:`rows_text`), one text a row however
    many lines it has."""
    return _formatted(fmt, columns, "\x00")


def _formatted(fmt: str, columns, end: str) -> list[str]:
    """``fmt % row`` of every row, each followed by ``end``, split at ``end``."""
    if not len(columns[0]):
        return []
    table = np.column_stack([np.asarray(c, dtype=object).reshape(len(c), -1) for c in columns])
    return (((fmt + end) * len(table)) % tuple(table.ravel().tolist())).split(end)[:-1]


def speed_texts(speeds: "WrittenSpeeds", feeds: tuple["SpeedUnit", ...], rapid: "SpeedUnit",
                 is_feed: np.ndarray, at: slice = slice(None)) -> np.ndarray:
    """(k,) object array: the number of the speed of each move ``at`` as written (:meth:`SpeedUnit.text` of
    its unit, ``rapid`` for the others), formatted unit by unit; ``is_feed`` (k,): of those moves."""
    value, unit = speeds.value[at], speeds.unit[at]
    text = np.empty(len(value), dtype=object)
    for k, feed_unit in enumerate(feeds):
        take = is_feed & (unit == k)
        text[take] = fixed_text(value[take], feed_unit.decimals)
    text[~is_feed] = fixed_text(value[~is_feed], rapid.decimals)
    return text


def ascii_text(text: str, limit: int, what: str, *, warn: bool = True) -> str:
    """Comment text in printable ASCII, cut to ``limit`` characters with a :class:`ClampWarning`
    (``warn=False``: silently, for a label whose full text the program holds elsewhere)."""
    clean = "".join(c if 32 <= ord(c) < 127 else "?" for c in text)
    if warn and len(clean) > limit:
        warnings.warn(f"{what} cut to the controller's {limit} characters: '{clean}' -> '{clean[:limit]}'",
                      ClampWarning, stacklevel=3)
    return clean[:limit]


#: A number as the controllers write it (sign, digits, optional decimals and exponent).
NUMBER = r"[-+]?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?"


def decimals(text: str) -> int:
    """Decimals written in a number's text (``"1.250"`` -> 3)."""
    return len(text.split(".", 1)[1]) if "." in text and "e" not in text.lower() else 0


# ----------------------------------------------------------------------------- speeds

#: A written speed may exceed the timed one by this fraction (0.01 %), floating-point noise only.
SPEED_ROUNDING_EXCESS = 1e-4
#: A feed speed goes in the first unit that writes it within this fraction below it (0.5 %).
FEED_UNIT_TOLERANCE = 0.005


@dataclass(frozen=True, slots=True)
class SpeedUnit:
    """A unit a controller takes the speed of a move in.

    Attributes
    ----------
    name : str
        As written after the number (``"mm/sec"``, ``"cm/min"``, ``"sec"``, ``"%"``).
    scale : float
        Written value per unit of what it stands for: per mm/s for a TCP speed, per second
        for a duration (``time``), per deg/s for an angular speed (``angular``), per unit
        fraction of the joint speed limits for a rapid.
    decimals : int
        Decimals the controller takes.
    low, high : float
        Range of the written value.
    time : bool
        The value is the duration of the move instead of a speed.
    angular : bool
        The value is the angular speed of the TCP (the rotation of its frame between the two
        positions over the move's duration), e.g. Yaskawa ``VR=``.
    """

    name: str
    scale: float
    decimals: int
    low: float
    high: float
    time: bool = False
    angular: bool = False

    def text(self, value: float) -> str:
        """The number as written (``16``, ``2.5``)."""
        return f"{value:.{self.decimals}f}"


def quantize(values, decimals: int, *, up: bool = False) -> np.ndarray:
    """Values to ``decimals`` places, down (``up``: up) but for floating-point noise: to the
    nearest when that is at most :data:`SPEED_ROUNDING_EXCESS` past the value, so a cruise at
    24.99999 mm/s is written 25 and FEDRAT 1000 mm/min (16.67 mm/s) 16, not 17."""
    values = np.asarray(values, dtype=float)
    scale = 10.0 ** decimals
    nearest = np.round(values * scale) / scale
    if up:
        return np.where(nearest >= values / (1.0 + SPEED_ROUNDING_EXCESS), nearest,
                        np.ceil(values * scale - 1e-9) / scale)
    return np.where(nearest <= values * (1.0 + SPEED_ROUNDING_EXCESS), nearest,
                    np.floor(values * scale + 1e-9) / scale)


def clamp_speeds(values: np.ndarray, low: float, high: float, what: str, unit: str, lines: np.ndarray) -> np.ndarray:
    """Clamp speeds into [low, high] with one :class:`ClampWarning` naming the first point (said where
    the emitter asked for its :func:`written_speeds`)."""
    from robopp.robot.cell import point_blocks

    values = np.asarray(values, dtype=float)
    clamped = np.clip(values, low, high)
    changed, first = 0, None
    for rows in point_blocks(len(values)):          # the comparison's arrays in bounded memory
        at = np.flatnonzero(~np.isclose(clamped[rows], values[rows], rtol=0.0, atol=1e-12))
        changed, first = changed + len(at), first if first is not None or not len(at) else rows.start + int(at[0])
    if changed:
        warnings.warn(f"{changed} {what} clamped into [{low}, {high}] {unit}; first: point {first} "
                      f"(line {int(lines[first])}): {values[first]:.6g} -> {clamped[first]:.6g} {unit}",
                      ClampWarning, stacklevel=4)
    return clamped


@dataclass(frozen=True, slots=True)
class WrittenSpeeds:
    """The speed of every move as written, and as the controller will run it.

    Attributes
    ----------
    unit : ndarray, shape (n,), int
        Feed moves: index of the unit in the emitter's feed units; rapids: -1.
    value : ndarray, shape (n,)
        The number written: in that unit (feed moves), in the rapid unit (rapids).
    speed : ndarray, shape (n,)
        What the controller runs: feed moves TCP speed [m/s] (the written chord over the
        duration for a move in a time or angle unit; 0 for a move that only turns the tool),
        rapids fraction of the joint speed limits.
    duration : ndarray, shape (n,)
        Duration [s] of the feed moves written in a time or angle unit (the written time, or
        the written angle over the written angular speed); NaN for the others.
    """

    unit: np.ndarray
    value: np.ndarray
    speed: np.ndarray
    duration: np.ndarray


def moves_in_blocks(n: int, moves) -> tuple[np.ndarray, np.ndarray]:
    """(n,) chord and (n,) rotation angle of the TCP over the move ending at each of ``n`` points (0
    for point 0), ``moves(rows)`` giving those of the points ``rows`` (a slice) as
    :func:`robopp.timing.tcp_chords_and_angles` does, a block of points at a time
    (:func:`robopp.robot.cell.point_blocks`), each from the point before it: each move's numbers are
    its own, in bounded memory."""
    from robopp.robot.cell import point_blocks

    chord, angle = np.zeros(n), np.zeros(n)
    for rows in point_blocks(n):
        before = min(rows.start, 1)
        block_chord, block_angle = moves(slice(rows.start - before, rows.stop))
        chord[rows], angle[rows] = block_chord[before:], block_angle[before:]
    return chord, angle


def written_tcp(program, profile, joints: bool, decimals: int = 3, rows: slice = slice(None)) -> np.ndarray:
    """(k, 3) TCP positions [mm] of the points ``rows`` as the written positions put them (rounded to
    ``decimals`` as written), in the user frame (Cartesian) or the base frame (joint positions,
    controller convention, through the forward kinematics): no move is shorter than its chord
    between these."""
    if not joints:
        from robopp.robot.transforms import xyzwpr_from_pose

        return np.round(xyzwpr_from_pose(program.T_user_tcp[rows])[:, :3], decimals)
    from robopp.robot.cell import tcp_positions
    from robopp.robot.conventions import controller_from_joints, joints_from_controller

    deg = np.round(np.degrees(controller_from_joints(profile, program.q[rows])), decimals)
    q = joints_from_controller(profile, np.radians(deg))
    return 1000.0 * tcp_positions(profile.kinematics, q, program.T_flange_tcp)


def written_chords(program, profile, joints: bool, decimals: int = 3) -> np.ndarray:
    """(n,) chord [mm] between the written positions of each move (:func:`written_tcp`; 0 for point 0), a
    block of points at a time (:func:`robopp.robot.cell.point_blocks`), each from the point before it."""
    from robopp.robot.cell import point_blocks

    chord = np.zeros(program.n_points)
    for rows in point_blocks(program.n_points):
        before = min(rows.start, 1)
        tcp = written_tcp(program, profile, joints, decimals, slice(rows.start - before, rows.stop))
        chord[rows.start + 1 - before:rows.stop] = np.linalg.norm(np.diff(tcp, axis=0), axis=1)
    return chord


def written_speeds(program, controller: str, *, rapid: SpeedUnit, rapid_default: float,
                   feeds: tuple[SpeedUnit, ...], chord: np.ndarray | None = None,
                   angle: np.ndarray | None = None) -> WrittenSpeeds:
    """Choose the unit and number of every move's speed (the one speed formatter of the emitters).

    Rapids: ``program.speed`` (fraction) in ``rapid``, to the nearest step, clamped into its
    range with a :class:`ClampWarning`; NaN (the first move) is ``rapid_default``.

    Feed moves: the timed duration of each move is ``feed_duration(chord, speed)``
    (:func:`robopp.timing.feed_duration`, the chord between ``program.T_user_tcp``). Each unit
    writes the move so that it is never faster than timed (but for
    :data:`SPEED_ROUNDING_EXCESS`): a speed unit rounds the speed down; a time unit (``time``)
    rounds the duration up; an angle unit (``angular``) rounds the TCP's angular speed (the
    written rotation over the duration) down.

    - A move timed by its travel goes in the first unit of ``feeds`` that runs it within
      :data:`FEED_UNIT_TOLERANCE` of its timed speed (duration; in a time unit also the
      written chord over the written time, the speed the controller runs), else in the one that
      comes closest from below; its duration in a time or angle unit is also at least the
      written chord over the speed.
    - A move whose duration is set by the tool's rotation rather than its travel (TCP chord <
      ``JOINT_LENGTH_SCALE`` × its rotation [rad], the timing's own scale,
      :data:`robopp.timing._constraints.JOINT_LENGTH_SCALE`; a tool-axis change at a corner)
      tries the time and angle units first: over a chord of a few µm the rounding of the
      written positions decides how long a speed takes. A unit is taken only where it is safe
      over the written chord: a speed unit when the written chord over it lasts at least the
      timed duration (the joints are never faster), a time or angle unit when the written
      chord over its duration is not above the timed speed (the TCP is never faster than the
      feed), or below the slowest speed a speed unit takes (rounding, not a feed). The first
      safe one within the tolerance, else the safe one closest from below, else (no unit is
      safe) the time or angle unit closest from below: it keeps the joints.

    A speed above the first unit's range is clamped with a :class:`ClampWarning`.

    Parameters
    ----------
    program : RobotProgram
        Kinds, speeds (feed [m/s], rapid fraction or NaN), TCP poses and source lines.
    controller : str
        For messages.
    rapid : SpeedUnit
        Unit of rapids (``scale`` 100 for percent).
    rapid_default : float
        Rapid speed for NaN, in ``rapid``'s unit.
    feeds : tuple of SpeedUnit
        Units of feed moves, preferred first; the first is a speed unit.
    chord : ndarray, shape (n,), optional
        Length [mm] of the written move ending at each point (between the written, rounded
        positions); default the chord of ``program.T_user_tcp``.
    angle : ndarray, shape (n,), optional
        Rotation [deg] of the TCP frame between the written positions of each move, for
        angle units; default that of ``program.T_user_tcp``.

    Raises
    ------
    EmitError
        A feed move without a positive speed, or one slower than every unit can write
        (names the point and its source line).
    """
    from robopp.robot.cell import point_blocks

    kind = np.asarray(program.kind)
    speed = np.asarray(program.speed, dtype=float)
    lines = np.asarray(program.source_line)
    n = len(kind)
    out_unit, out_value, out_speed, out_duration = np.full(n, -1), np.zeros(n), np.zeros(n), np.full(n, np.nan)
    is_rapid = kind != MotionKind.FEED
    if is_rapid.any():
        value = _rapid_values(speed[is_rapid], rapid, rapid_default, lines[is_rapid])
        out_value[is_rapid], out_speed[is_rapid] = value, value / rapid.scale
    index = np.flatnonzero(~is_rapid)
    if not len(index):
        return WrittenSpeeds(out_unit, out_value, out_speed, out_duration)
    mm_s = _feed_speeds(program, index, controller, feeds)
    none, first_none = 0, None          # moves no unit writes, and the first of them (index in ``index``)
    for points in point_blocks(n):                  # the moves ending at a block of points, in bounded memory
        block = slice(*np.searchsorted(index, [points.start, points.stop]))
        if block.start == block.stop:
            continue
        moves = _feed_timing(program, index[block], points.start, mm_s[block], feeds, chord, angle)
        values, fractions, choices, durations = _unit_options(feeds, moves)
        unit = _chosen_units(feeds, moves.by_rotation, fractions, choices)
        unwritten = np.flatnonzero(unit < 0)
        if len(unwritten):
            first_none = first_none if first_none is not None else block.start + int(unwritten[0])
            none += len(unwritten)
            continue
        rows, at = np.arange(len(unit)), index[block]
        value = np.array(values).reshape(len(feeds), len(unit))[unit, rows]
        run_time = np.array(durations).reshape(len(feeds), len(unit))[unit, rows]
        timed = np.isfinite(run_time)
        with np.errstate(divide="ignore", invalid="ignore"):
            run = np.where(timed, moves.length / np.where(timed, run_time, 1.0),
                           value / np.array([feeds[k].scale for k in unit]))
        out_unit[at], out_value[at], out_speed[at], out_duration[at] = unit, value, run / 1000.0, run_time
    if none:
        i = int(index[first_none])
        slowest = ", ".join(f"{u.text(u.low)} {u.name}" for u in feeds if not (u.time or u.angular))
        raise EmitError(controller, f"feed move {i} (line {int(lines[i])}) at {mm_s[first_none]:.4g} mm/s is "
                        f"slower than the controller takes (slowest {slowest}; {none} such moves)",
                        float(mm_s[first_none]))
    return WrittenSpeeds(out_unit, out_value, out_speed, out_duration)


def _rapid_values(fraction: np.ndarray, rapid: SpeedUnit, rapid_default: float, lines: np.ndarray) -> np.ndarray:
    """Rapids' speeds (fractions of the joint limits, NaN: ``rapid_default``) in ``rapid``, to the
    nearest step, clamped into its range with a :class:`ClampWarning`."""
    value = fraction * rapid.scale
    value = np.where(np.isfinite(value), value, rapid_default)
    value = clamp_speeds(value, rapid.low, rapid.high, f"joint speeds ({rapid.name})", rapid.name, lines)
    return np.clip(np.round(value, rapid.decimals), rapid.low, rapid.high)


@dataclass(frozen=True, slots=True)
class _FeedTiming:
    """The feed moves of :func:`written_speeds`, each (m,) array one value a move.

    Attributes
    ----------
    mm_s : TCP speed [mm/s], clamped into the first unit's range.
    length, turn : written chord [mm] and TCP rotation [deg].
    by_rotation : the duration is set by the tool's rotation rather than its travel.
    duration : timed duration [s] (a move timed by its travel: at least the written chord over the speed).
    at_timed_speed : how long the move takes over the written chord at the timed speed [s].
    noise : a TCP speed below the slowest a speed unit writes [mm/s]: the rounding of the written positions.
    """

    mm_s: np.ndarray
    length: np.ndarray
    turn: np.ndarray
    by_rotation: np.ndarray
    duration: np.ndarray
    at_timed_speed: np.ndarray
    noise: float


def _feed_speeds(program, index: np.ndarray, controller: str, feeds: tuple[SpeedUnit, ...]) -> np.ndarray:
    """(m,) TCP speed [mm/s] of the feed moves ``index`` of ``program``, clamped into the first unit's
    range (one :class:`ClampWarning` for them all); refused for a move without a positive speed."""
    speed = np.asarray(program.speed, dtype=float)
    lines = np.asarray(program.source_line)
    mm_s = speed[index] * 1000.0
    bad = np.flatnonzero(~(np.isfinite(mm_s) & (mm_s > 0)))
    if len(bad):
        i = int(index[bad[0]])
        raise EmitError(controller, f"feed move {i} (line {int(lines[i])}) has no speed", float(speed[i]))
    top = feeds[0].high / feeds[0].scale
    return clamp_speeds(mm_s, 0.0, top, "TCP speeds", "mm/s", lines[index])


def _feed_timing(program, index: np.ndarray, start: int, mm_s: np.ndarray, feeds: tuple[SpeedUnit, ...], chord,
                 angle) -> _FeedTiming:
    """The timing of the feed moves ``index`` of ``program`` (see :func:`written_speeds`), all ending at
    points ``start``.. of it, at their speeds ``mm_s`` (:func:`_feed_speeds`); each move's numbers are
    its own (its chord from the point before it)."""
    from robopp.timing import feed_duration
    from robopp.timing._constraints import JOINT_LENGTH_SCALE
    from robopp.timing._replay import tcp_chords_and_angles

    before = min(start, 1)                          # the point before the first of the block
    moves = tcp_chords_and_angles(program.T_user_tcp[start - before:index[-1] + 1])
    true_chord, true_angle = (a[index - start + before] for a in moves)
    length = 1000.0 * true_chord if chord is None else np.asarray(chord, dtype=float)[index]
    turn = np.degrees(true_angle) if angle is None else np.asarray(angle, dtype=float)[index]
    # the timed duration; a move timed by its travel also never faster than the timed speed over
    # the written chord (a move timed by the tool's rotation: its written chord is µm of rounding)
    by_rotation = true_chord < JOINT_LENGTH_SCALE * true_angle
    timed = feed_duration(true_chord, mm_s / 1000.0)
    duration = np.where(by_rotation, timed, np.maximum(timed, length / mm_s))
    # a move timed by its travel runs the written chord over the written time: its timed duration
    # scaled by the written chord over the true one is how long it takes at the timed speed
    true_mm = 1000.0 * true_chord
    with np.errstate(divide="ignore", invalid="ignore"):
        at_timed_speed = np.where(by_rotation | (true_mm <= 0), duration,
                                  np.minimum(duration, timed * length / true_mm))
    noise = min(u.low / u.scale for u in feeds if not (u.time or u.angular))
    return _FeedTiming(mm_s, length, turn, by_rotation, duration, at_timed_speed, noise)


def _unit_options(feeds: tuple[SpeedUnit, ...], moves: _FeedTiming) -> tuple[list, list, list, list]:
    """For each unit of ``feeds``: the value each move would be written with, the fraction of its
    timed speed (or duration) that runs (-inf where the unit cannot write it), that fraction where
    the unit is also safe (else -inf), and the duration it runs [s] (NaN for a speed unit)."""
    m = len(moves.mm_s)
    mm_s, length, turn, by_rotation, duration = moves.mm_s, moves.length, moves.turn, moves.by_rotation, moves.duration
    values, fractions, choices, durations = [], [], [], []
    for u in feeds:
        with np.errstate(divide="ignore", invalid="ignore"):
            if u.time:
                v = np.clip(quantize(duration * u.scale, u.decimals, up=True), u.low, None)
                run_time = v / u.scale
            elif u.angular:
                exact = turn / duration * u.scale
                v = np.minimum(quantize(exact, u.decimals), u.high)
                run_time = np.where(v > 0, turn * u.scale / v, np.inf)
            else:
                v = quantize(mm_s * u.scale, u.decimals)
                run_time = np.full(m, np.nan)
            ok = (v >= u.low - 1e-9) & (v <= u.high + 1e-9)
            if u.time or u.angular:
                # never shorter than timed; within the tolerance in its duration and, a time unit
                # on a move timed by its travel, in the speed it runs (5.8557 mm at 1.07 mm/s in
                # 5.5 sec is -0.49 %, over the written 5.855 mm -0.51 %); timed by its rotation:
                # its TCP speed safe too
                fraction = (moves.at_timed_speed if u.time else duration) / run_time
                tcp = length / run_time
                safe = ~by_rotation | (tcp <= mm_s * (1.0 + SPEED_ROUNDING_EXCESS)) | (tcp <= moves.noise)
            else:
                # never faster than the timed speed; a move timed by its rotation: its duration
                # over the written chord must not be shorter than timed either
                fraction = np.where(by_rotation, duration * (v / u.scale) / length, v / u.scale / mm_s)
                safe = fraction <= 1.0 + SPEED_ROUNDING_EXCESS
        ok &= fraction > 0
        values.append(v)
        fractions.append(np.where(ok, fraction, -np.inf))
        choices.append(np.where(ok & safe, fraction, -np.inf))
        durations.append(run_time)
    return values, fractions, choices, durations


def _chosen_units(feeds: tuple[SpeedUnit, ...], by_rotation: np.ndarray, fractions: list, choices: list
                  ) -> np.ndarray:
    """(m,) index in ``feeds`` of the unit each move is written in (-1: none writes it): the first
    safe one within :data:`FEED_UNIT_TOLERANCE` (speed units first, or time and angle units first
    for a move timed by its rotation), else the closest from below (see :func:`written_speeds`)."""
    m = len(by_rotation)
    speed_first = list(range(len(feeds)))
    timed_first = ([k for k, u in enumerate(feeds) if u.time or u.angular]
                   + [k for k, u in enumerate(feeds) if not (u.time or u.angular)])
    unit = np.full(m, -1)
    for order, rows in ((speed_first, ~by_rotation), (timed_first, by_rotation)):
        for k in order:
            take = rows & (unit < 0) & (choices[k] >= 1.0 - FEED_UNIT_TOLERANCE)
            unit[take] = k
    # else the safe unit that comes closest from below; a move timed by its rotation that no unit
    # writes safely: the closest that keeps the joints (time, angle), whatever its TCP speed
    rows = np.arange(m)
    for table in (np.array(choices).reshape(len(feeds), m),
                  np.array([f if (u.time or u.angular) else np.full(m, -np.inf)
                            for u, f in zip(feeds, fractions)]).reshape(len(feeds), m)):
        best = np.argmax(table, axis=0)
        rest = (unit < 0) & np.isfinite(table[best, rows])
        unit[rest] = best[rest]
    fraction = np.array(fractions).reshape(len(feeds), m)
    best = np.argmax(fraction, axis=0)
    rest = (unit < 0) & ~by_rotation & np.isfinite(fraction[best, rows])
    unit[rest] = best[rest]
    return unit


# ----------------------------------------------------------------------------- writing

def _entries_by_name(folder: Path) -> dict[str, list[Path]]:
    """The entries of ``folder`` by their name in upper case, in listing order ({} for no folder)."""
    found: dict[str, list[Path]] = {}
    try:
        for entry in folder.iterdir():
            found.setdefault(entry.name.upper(), []).append(entry)
    except FileNotFoundError:
        pass
    return found


def _same_name(folder: Path, name: str, entries: dict[str, list[Path]] | None = None) -> list[Path]:
    """Files in ``folder`` named ``name`` but for case (the readers find calls that way); ``entries``:
    :func:`_entries_by_name` of ``folder`` when the caller has listed it."""
    entries = _entries_by_name(folder) if entries is None else entries
    return [p for p in entries.get(name.upper(), []) if p.is_file()]


def _owner(file: Path, suffix: str, profile, parts: list[str]) -> tuple[str | None, str]:
    """(main program, description) of an existing file; (None, why) when it does not read, or when
    it is a main program that calls none of ``parts`` while both have parts: another program whose
    name was cut to the same (``HUMMAN_A_LEFT`` and ``HUMMAN_A`` are one job of 8 characters)."""
    from robopp.emit import get_emitter

    try:
        read = get_emitter(suffix).read_file(profile, file)
    except (RobotppError, OSError, UnicodeError, ValueError):
        return None, "a file robopp does not read as a program"
    if read.calls and parts and not {c.upper() for c in read.calls} & {p.upper() for p in parts}:
        return None, (f"program {read.name} with other parts ({', '.join(read.calls[:3])}"
                      f"{', ...' if len(read.calls) > 3 else ''}: another program cut to the same name)")
    return owner_of(read)


def program_targets(files: dict[str, str], path: Path, profile) -> dict[Path, str]:
    """The file each text of ``files`` goes to (:func:`write_program`: named as the controller names it,
    in the folder of ``path``), main first: file -> text.

    Raises
    ------
    EmitError
        Two texts that would go to one file (a part over the main file).
    """
    from robopp.emit import emitter_for, get_emitter

    path = Path(path)
    emitter = get_emitter(path.suffix) if path.suffix else emitter_for(profile.controller)
    targets: dict[Path, str] = {}
    taken = set()
    for name, text in files.items():
        stem, dot, extension = name.partition(".")
        target = path.parent / emitter.file_name(stem.upper(), extension if dot else None)
        if target.name.upper() in taken:
            raise EmitError(profile.controller, f"part {name} would overwrite {target}", str(target))
        taken.add(target.name.upper())
        targets[target] = text
    return targets


def write_program(files: dict[str, str], path: Path, profile, *, force: bool = False) -> list[Path]:
    """Write a rendered program: the main file where ``path`` says, the parts beside it.

    Every file is named as the controller names it (:meth:`Emitter.file_name`): the main
    program ``NAME.JBI`` in the folder of ``path`` whatever case ``path`` is typed in
    (``-o part.jbi`` writes ``PART.JBI``, beside its parts ``PARTM5U1.JBI``), KRL ``NAME.src``
    with ``NAME.dat``. Before anything is written, every target that exists (by name, but for
    case) must belong to this program: the main program itself (same name: a re-run) or one of
    its parts (marked with :func:`part_mark`); a main program of the same name that calls other
    parts is another program whose name was cut to the same. A file of another program is not
    overwritten unless ``force``. A file overwritten that has its name in another case
    (``part.jbi`` where ``PART.JBI`` goes) is removed: the controller would see both as one.

    Parameters
    ----------
    files : dict of str to str
        Program name -> text with ``"\\n"`` line ends, main program first (as the
        ``render_*`` functions return it); companions under ``"NAME.suffix"``.
    path : Path
        The main program's path as given: its folder, and its suffix (the format; the
        profile's controller's own format when it has none).
    profile : Profile
        Gives the line end (``setting("newline")``).
    force : bool
        Overwrite files of other programs.

    Returns
    -------
    list of Path
        The files written, main first. All appear, or none (atomic rename).

    Raises
    ------
    EmitError
        A part would overwrite the main file; a target belongs to another program (or does
        not read as a program) and ``force`` is not set.
    ProfileError
        ``newline`` missing or not ``crlf``/``lf``.
    """
    from robopp.emit import emitter_for, get_emitter

    path = Path(path)
    newline = newline_of(profile)
    emitter = get_emitter(path.suffix) if path.suffix else emitter_for(profile.controller)
    names = list(files)
    targets = program_targets(files, path, profile)
    companions = {target for target, name in zip(targets, names) if "." in name}
    entries = _entries_by_name(path.parent)         # listed once: a program of many parts is not n² stats
    parts = [n for n in names[1:] if "." not in n]
    if not force:
        for target in targets:
            if target in companions:        # belongs to its program file, whose owner is checked
                continue
            for existing in _same_name(target.parent, target.name, entries):
                owner, what = _owner(existing, emitter.suffix, profile, parts)
                if owner is None or owner.upper() != names[0].upper():
                    raise EmitError(profile.controller, f"{existing.name} is {what}; writing {names[0]} would "
                                    f"overwrite it (--force to overwrite)", str(existing))
    # a file it overwrites under another case (part.jbi of an earlier run, where PART.JBI goes) goes too:
    # the controller would see both as one
    other_case = [existing for target in targets for existing in _same_name(target.parent, target.name, entries)
                  if existing.name != target.name]
    write_files_atomic(targets, newline=newline)
    for existing in other_case:
        existing.unlink(missing_ok=True)
    return list(targets)
