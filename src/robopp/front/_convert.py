"""``robopp.convert``: a CLS or G-code toolpath into a controller program, as ``robopp convert``."""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, replace
from datetime import datetime
from pathlib import Path

from robopp.front._inputs import input_dates, is_path, program_suffix, robot_profile, write_outputs

__all__ = ["Conversion", "convert", "placement_line", "stiffness_line"]


@dataclass(frozen=True, eq=False)
class Conversion:
    """What :func:`convert` made.

    Attributes
    ----------
    result : robopp.pipeline.ConvertResult
        The pipeline's result: programs, poses, timing, the program's own check.
    source : str
        The toolpath's name (its path as given, or ``source=`` for text).
    output : Path or None
        The main program's file as written (``PART.JBI`` for ``output="part.jbi"``); None: not
        written.
    suffix : str
        The program format (``".JBI"``).
    objective : str
        The γ objective asked for.
    written : tuple of Path
        The program files written, main first (names as the controller wants them).
    """

    result: object
    source: str
    output: Path | None
    suffix: str
    objective: str
    written: tuple[Path, ...] = ()

    @property
    def files(self) -> dict[str, str]:
        """The program texts by name, main program first (``"\\n"`` line ends)."""
        return self.result.files

    @property
    def report(self) -> dict:
        """The figures ``robopp convert --report`` writes (docs/file-formats.md).

        Points, lengths [mm], cycle time [s], feed-direction stiffness [N/mm], frame and tool
        [mm, deg], margins, limits, warnings."""
        return self.result.report

    @property
    def profile(self):
        """The robot and cell the program was made for (with ``frame="auto"`` the placed one)."""
        return self.result.profile

    @property
    def toolpath(self):
        """The path the program follows, the CL points and any via points added to rapids."""
        return self.result.toolpath

    def summary(self, target: str | None = None) -> list[str]:
        """The lines ``robopp convert`` prints: where the part was placed (``frame="auto"``), then
        points, programs, cycle time [s], objective and the min/mean feed-direction stiffness [N/mm].

        The last line names the main program's file as written (``PART.JBI`` for
        ``output="part.jbi"``); for a program not written, ``target`` (``"<stdout>"``), default
        the program's name.
        """
        from robopp.emit import get_emitter

        r = self.report
        lines = []
        if "placement" in r:
            lines.append(placement_line(self.source, r))
        where = self.output if self.output is not None else (target or r["program"])
        programs = get_emitter(self.suffix).program_names(self.files)
        lines.append(f"{where}: {r['points']} points, {len(programs)} program(s), "
                     f"cycle time {r['cycle_time_s']:.1f} s, objective {r.get('objective', self.objective)}, "
                     f"{stiffness_line(r)}")
        return lines

    def write_report(self, path) -> None:
        """Write :attr:`report` to ``path`` as JSON, as ``robopp convert --report`` does."""
        from robopp.fileio import write_text_atomic

        write_text_atomic(Path(path), json.dumps(self.report, indent=2) + "\n")

    def plot_gamma_map(self, path=None):
        """Draw the γ map: feed-direction stiffness over (point, γ) with the chosen γ.

        Needs ``convert(..., gamma_map=True)``. ``path`` (``.png``, ``.pdf``, ``.svg``) is
        written; None: the figure is returned.

        Raises
        ------
        RobotppError
            The conversion did not keep the γ map.
        """
        from robopp.errors import RobotppError
        from robopp.redundancy import plot_gamma_map

        if not len(self.result.selection.map_index):
            raise RobotppError("the conversion kept no γ map; convert with gamma_map=True to plot it")
        return plot_gamma_map(self.result.selection, self.toolpath, path)

    def plot_timing(self, path=None):
        """Draw the TCP speed against the feed [mm/s] and the joint speeds against their limits;
        ``path`` is written, None: the figure is returned.

        Raises
        ------
        RobotppError
            The conversion did not keep the timing profiles (``convert(..., timing_profiles=False)``).
        """
        from robopp.errors import RobotppError
        from robopp.timing import plot_timing
        from robopp.toolpath import MotionKind

        if not self.result.timing.runs and (self.result.toolpath.kind == MotionKind.FEED).any():
            raise RobotppError("the conversion kept no timing profiles; convert with timing_profiles=True to plot them")
        return plot_timing(self.result.timing, path)


def placement_line(source: str, report: dict) -> str:
    """``part.cls: placed at --frame 242.6,0.0,-162.2,0.0,0.0,-90.0``: the frame ``--frame auto``
    found, from a conversion report, as ``--frame`` reads it back (the frame planned, to the bit)."""
    from robopp.placement import numbers_text

    return f"{source}: placed at --frame {numbers_text(report['frame'])}"


def stiffness_line(report: dict) -> str:
    """``mean/min H 282/137 N/mm (fixed γ = 0°: 250/120)``: the objective's feed-direction
    stiffness beside a fixed γ's, from a conversion report; empty without stiffness figures."""
    fixed = report.get("fixed_gamma") or {}
    mean, low = report.get("feed_stiffness_mean_N_per_mm"), report.get("feed_stiffness_min_N_per_mm")
    if mean is None:
        return ""
    text = f"mean/min H {mean:.0f}/{low:.0f} N/mm"
    if report.get("objective") != "fixed" and fixed:
        if fixed.get("feed_stiffness_mean_N_per_mm") is None:
            text += f" (fixed γ = {fixed['gamma_deg']:g}° cannot run the path)"
        else:
            text += (f" (fixed γ = {fixed['gamma_deg']:g}°: {fixed['feed_stiffness_mean_N_per_mm']:.0f}/"
                     f"{fixed['feed_stiffness_min_N_per_mm']:.0f})")
    return text


def convert(toolpath, robot=None, output=None, *, report=None, format: str | None = None,
            name: str | None = None, source: str | None = None, frame=None, tool=None, options=None,
            gamma_map: bool = False, timing_profiles: bool = True, created: datetime | None = None,
            force: bool = False,
            progress: Callable[[str], None] | None = None, parse_warnings: tuple[str, ...] = (),
            **settings) -> Conversion:
    """Convert a CLS or G-code toolpath into a controller program, as ``robopp convert`` does.

    Parameters
    ----------
    toolpath : str, path-like or Toolpath
        A CLS or G-code file (format by suffix, else by content); its text (a ``str`` with a
        line break, or any ``str`` when ``source`` is given); or a parsed
        :class:`~robopp.toolpath.Toolpath`.
    robot : str, path-like, mapping or Profile, optional
        The robot (:func:`robopp.front.robot_profile`); None: the output format's robot
        (``.JBI``: mh80, ``.LS``: lrmate200ic, ``.SRC``: kr120r2500pro).
    output : path-like, optional
        The main program to write (``part.jbi``; parts beside it); its suffix picks the format
        and its stem the program name. None: nothing is written, :attr:`Conversion.files` holds
        the texts.
    report : path-like, optional
        Write :attr:`Conversion.report` there as JSON (``--report``).
    format : str, optional
        The program format without ``output`` (``"jbi"``, ``"ls"``, ``"src"``, a plugin's);
        default: the robot's controller's.
    name : str, optional
        The program name; default: the stem of ``output``, else of the toolpath file (else
        ``PROGRAM``), upper case.
    source : str, optional
        The name of the toolpath in messages and the report when it is given as text
        (default ``<text>``).
    frame : ndarray, shape (4, 4), or "auto", optional
        Workpiece frame in the robot base frame [m]; None: the profile's. ``"auto"``: place the
        part first (:func:`robopp.placement.place`), the frame found is in the report.
    tool : ndarray, shape (4, 4), optional
        TCP in the flange frame [m]; None: the profile's.
    options : ConvertOptions, optional
        Every conversion choice at once (:class:`robopp.pipeline.ConvertOptions`, SI); the
        keywords below override its fields.
    gamma_map : bool
        Keep the data of :meth:`Conversion.plot_gamma_map` (costs time).
    timing_profiles : bool
        Keep the data of :meth:`Conversion.plot_timing` (each feed run's speed profile: ~110
        bytes a point, let go before the program is written when False).
    created : datetime, optional
        The date in the program header; default: the toolpath file's modification time (UTC),
        or the emitters' fixed date for text and Toolpath input.
    force : bool
        Overwrite program files that belong to another program.
    progress : callable, optional
        Called with the name of each stage as it starts (:data:`robopp.pipeline.STAGES`).
    parse_warnings : tuple of str
        For a Toolpath read beforehand (:func:`robopp.pipeline.read_source`): its reader's
        warnings, listed in the report with the others.

    Other Parameters
    ----------------
    objective : {"stiffness", "stiffness-min", "min-rotation", "fixed"}
        How γ about the tool axis is chosen.
    gamma : float
        γ [rad] for ``"fixed"``, start value for ``"min-rotation"``.
    stiff_dir : ndarray, shape (3,)
        Unit direction (workpiece frame) to be stiff in instead of the feed direction.
    limits : Limits
        The limits the program must respect (:class:`robopp.limits.Limits`, SI).
    chord_tol : float
        Arc expansion tolerance [m].
    machine : str
        Machine layout for 5-axis G-code rotary words.
    work_offset : ndarray, shape (4, 4)
        Where G-code's G54 sits in the workpiece frame [m].
    cartesian : bool
        Yaskawa: ``///RECTAN`` positions instead of pulses.
    joints : bool
        Fanuc: joint positions instead of Cartesian P[n].
    max_points : int
        Points per program before it is split.
    tcp_acc_max : float
        TCP acceleration limit along feed moves [m/s²].

    Returns
    -------
    Conversion

    Raises
    ------
    ParseError
        The toolpath does not read (file, line and what was expected).
    ProfileError
        The robot does not load, or ``frame``/``tool`` is not a rigid transform.
    ReachError
        A point the robot cannot reach within the limits.
    RobotppError
        A format of another controller than the robot's, an empty toolpath; see also
        :func:`robopp.pipeline.convert_toolpath`.
    EmitError
        ``output`` would overwrite another program's files (without ``force``).

    Examples
    --------
    >>> import robopp
    >>> done = robopp.convert("samples/part.cls", robot="mh80", output="part.jbi")  # doctest: +SKIP
    >>> print("\\n".join(done.summary()))  # doctest: +SKIP
    """
    from robopp.pipeline import ConvertOptions, convert_toolpath, program_name, read_source
    from robopp.toolpath import Toolpath

    auto = isinstance(frame, str) and frame == "auto"
    options = replace(options or ConvertOptions(), **settings, **({"auto_frame": True} if auto else {}))
    output = None if output is None else Path(output)
    suffix_hint = output.suffix if output is not None and output.suffix else format
    profile = robot_profile(robot, frame=None if auto else frame, tool=tool, suffix=suffix_hint)
    suffix = program_suffix(profile, output=output, format=format)
    given_path = not isinstance(toolpath, Toolpath) and is_path(toolpath, source=source)
    if isinstance(toolpath, Toolpath):
        source = toolpath.source
    elif given_path:
        source = str(toolpath)
    if name is None:
        name = program_name(output.name if output is not None else Path(source or "program").name)
    if created is None and given_path:
        created = input_dates(toolpath)
    stages = {} if progress is None else {"progress": progress}
    if not isinstance(toolpath, Toolpath):      # the text is let go once read: a long file is not held
        source = source or "<text>"
        toolpath, parse_warnings = read_source(Path(toolpath).read_text(encoding="latin-1") if given_path else toolpath,
                                               source=source, options=options, **stages)
    result = convert_toolpath(toolpath, profile, name=name, suffix=suffix, options=options, created=created,
                              gamma_map=gamma_map, timing_profiles=timing_profiles, parse_warnings=parse_warnings,
                              **stages)
    return write_outputs(Conversion(result, source, output, suffix, options.objective), report, force=force)

