"""``robopp convert``: a CLS or G-code file (or stdin) into a controller program (or stdout)."""

from __future__ import annotations

import math
from pathlib import Path

import click

from robopp.cli.options import (AUTO_FRAME, OUTPUT_PATH, PLOT_SUFFIXES, REPORT_SUFFIXES, STDIN_NAME, Output,
                                SuggestingChoice, check_outputs, chord_tol_option, force_option, format_option, frame_auto_option,
                                limits_from, limits_options, load_robot, machine_option, name_option, plot_option,
                                plot_timing_option, program_options, program_suffix, refuse_idle_options,
                                report_option, robot_option, stiff_dir_option, tcp_acc_plausible, tool_option,
                                work_offset_option)
from robopp.cli.streams import is_stdio

#: The ``--objective`` choices of a conversion (:mod:`robopp.redundancy`).
OBJECTIVES = ("stiffness", "stiffness-min", "min-rotation", "fixed")


def _finite(ctx, param, value):
    if value is not None and not math.isfinite(value):
        raise click.BadParameter(f"needs a finite number of degrees, e.g. {param.opts[0]} 90 (got {value})")
    return value


def conversion_options(command):
    """The options that shape a conversion, shared by ``convert``, ``post`` and ``batch``."""
    for option in reversed([
        robot_option, frame_auto_option, tool_option,
        click.option("--objective", type=SuggestingChoice(OBJECTIVES),
                     default="stiffness", show_default=True,
                     help="How to choose the rotation γ about the tool axis: the most summed feed-direction "
                          "stiffness, the stiffest weakest point (then the sum), the least rotation, or a fixed γ."),
        click.option("--gamma", type=float, default=0.0, show_default=True, metavar="DEG", callback=_finite,
                     help="γ for --objective fixed (start value for min-rotation) [deg]."),
        stiff_dir_option,
        click.option("--tcp-acc-max", type=click.FloatRange(min=0.0, min_open=True), metavar="MM/S2",
                     callback=tcp_acc_plausible,
                     help="TCP acceleration limit along feed moves [mm/s²]; default: joint limits only."),
        chord_tol_option,
        machine_option,
        work_offset_option,
        program_options,
        limits_options,
    ]):
        command = option(command)
    return command


def options_from(kwargs: dict):
    """ConvertOptions (SI) from the click keyword arguments of :func:`conversion_options`."""
    from robopp.pipeline import ConvertOptions

    return ConvertOptions(
        objective=kwargs["objective"], gamma=math.radians(kwargs["gamma"]), stiff_dir=kwargs["stiff_dir"],
        limits=limits_from(kwargs),
        chord_tol=None if kwargs["chord_tol"] is None else kwargs["chord_tol"] * 1e-3,
        machine=kwargs["machine"], cartesian=kwargs["cartesian"], joints=kwargs["joints"],
        max_points=kwargs["max_points"],
        tcp_acc_max=None if kwargs["tcp_acc_max"] is None else kwargs["tcp_acc_max"] * 1e-3,
        work_offset=kwargs["work_offset"], auto_frame=_is_auto(kwargs["frame"]))


def cell_frame(kwargs: dict):
    """The ``--frame`` transform to load the robot with: None (the profile's) for ``--frame auto``,
    whose frame the conversion finds (:attr:`robopp.pipeline.ConvertOptions.auto_frame`)."""
    return None if _is_auto(kwargs["frame"]) else kwargs["frame"]


def _is_auto(frame) -> bool:
    return isinstance(frame, str) and frame == AUTO_FRAME


def refuse_idle_conversion_options(kwargs: dict, profile, inputs: str, formats) -> None:
    """:func:`~robopp.cli.options.refuse_idle_options` for the options of :func:`conversion_options`."""
    refuse_idle_options(profile, inputs, formats, joints=kwargs["joints"], cartesian=kwargs["cartesian"],
                        machine=kwargs["machine"], work_offset=kwargs["work_offset"])


def program_name_for(name: str | None, output: Path | None, source) -> str:
    """The program's name: ``--name``, else the stem of ``-o`` (a file), else of the input file
    (a :class:`robopp.cli.streams.ToolpathInput`; for stdin the file redirected into it), else
    :data:`~robopp.cli.options.STDIN_NAME`."""
    from robopp.pipeline import program_name

    if name is not None:
        return name
    if output is not None:
        return program_name(output.name)
    return program_name(Path(source.source).name) if source.stem_source else STDIN_NAME


def refuse_several_files_on_stdout(files: dict[str, str], suffix: str) -> None:
    """``-o -`` takes one program file: refuse a program split into parts (``--max-points``)."""
    from robopp.errors import RobotppError

    if len(files) > 1:
        raise RobotppError(f"-o -: the program is split into {len(files)} programs ({', '.join(files)}) and stdout "
                           f"takes one file; "
                           f"give -o NAME{suffix}, or raise --max-points, or use robopp post (it writes them all "
                           f"to stdout, main first)")


@click.command()
@click.argument("toolpath", type=click.Path(exists=True, dir_okay=False, allow_dash=True, path_type=Path))
@click.option("-o", "--output", required=True, type=OUTPUT_PATH, metavar="NAME.JBI|NAME.LS|NAME.SRC|-",
              help="Program to write (its parts and companion files beside it): NAME.JBI (Yaskawa), NAME.LS "
                   "(Fanuc), NAME.SRC (KUKA); - writes one program file to stdout (the format: --format, "
                   "else the robot's).")
@format_option
@name_option
@conversion_options
@report_option
@plot_option("Draw the γ map: feed-direction stiffness over (point, γ) with the chosen γ")
@plot_timing_option
@force_option
def convert(toolpath: Path, output: Path, fmt: str | None, name: str | None, report: Path | None,
            plot: Path | None, plot_timing: Path | None, force: bool, **kwargs) -> None:
    """Convert a CLS or G-code file TOOLPATH (- for stdin) into a controller program.

    \b
    Example:
      robopp convert samples/part.cls --robot mh80 -o part.jbi
      robopp convert samples/part.cls --robot lrmate200ic -o part.ls --report part.json
      robopp convert - --robot kr120r2500pro -o part.src < samples/part.cls
    """
    from robopp.cli.progress import StageProgress
    from robopp.cli.streams import (parse_toolpath_input, read_toolpath_input, refuse_companions_on_stdout,
                                    write_report, write_stdout)
    from robopp.emit import get_emitter
    from robopp.front import convert as run_conversion
    from robopp.pipeline import toolpath_format

    program_file = None if is_stdio(output) else output
    profile = load_robot(kwargs["robot"], cell_frame(kwargs), kwargs["tool"], output=program_file, fmt=fmt)
    suffix = program_suffix(profile, output=program_file, fmt=fmt)
    if program_file is None:
        refuse_companions_on_stdout(get_emitter(suffix), suffix)
    check_outputs([Output("-o", output, stdout=True), Output("--report", report, REPORT_SUFFIXES, stdout=True),
                   Output("--plot", plot, PLOT_SUFFIXES), Output("--plot-timing", plot_timing, PLOT_SUFFIXES)])
    source = read_toolpath_input(toolpath, example="robopp convert - -o PART.JBI < part.cls")
    refuse_idle_conversion_options(kwargs, profile, source.source, {toolpath_format(source.source, source.text)})
    options = options_from(kwargs)
    with StageProgress(Path(source.source).name) as progress:
        parsed, parse_warnings, source = parse_toolpath_input(source, options, progress)
        done = run_conversion(parsed, profile, program_file, format=suffix,
                              name=program_name_for(name, program_file, source), options=options,
                              created=source.created, gamma_map=plot is not None,
                              timing_profiles=plot_timing is not None, force=force, progress=progress,
                              parse_warnings=parse_warnings)
    if program_file is None:
        refuse_several_files_on_stdout(done.files, suffix)
        write_stdout(done.files, profile)
    write_report(report, done.report, done.write_report)
    if plot is not None:
        done.plot_gamma_map(plot)
    if plot_timing is not None:
        done.plot_timing(plot_timing)
    for line in done.summary(target=str(program_file or "<stdout>")):
        click.echo(line, err=True)
