"""``robopp post``: the CAM post-processor hook — a program on stdin, the robot program on stdout.

A CAM system's post runs ``robopp post --robot mh80 < part.cls > PART.JBI`` (or with a path
and ``-o``). When the program is split into several jobs (``--max-points``), stdout gets all of
them, main first, one after the other in the order the controller loads them; ``-o`` writes
them as separate files beside each other, as ``robopp convert`` does.

Exit codes: 0 the program was written; 2 the input or the options were refused (the message
names file, line and what was expected) and nothing was written — stdout stays empty.
"""

from __future__ import annotations

from pathlib import Path

import click

from robopp.cli.convert import (cell_frame, conversion_options, options_from, program_name_for,
                                refuse_idle_conversion_options)
from robopp.cli.options import (OUTPUT_PATH, PLOT_SUFFIXES, REPORT_SUFFIXES, Output, check_outputs, force_option,
                                format_option, load_robot, name_option, plot_option, program_suffix, report_option)
from robopp.cli.streams import STDIO, is_stdio


@click.command()
@click.argument("toolpath", default=STDIO, type=click.Path(dir_okay=False, allow_dash=True, path_type=Path),
                metavar="[PATH|-]")
@click.option("-o", "--output", type=OUTPUT_PATH, metavar="NAME.JBI|NAME.LS|NAME.SRC",
              help="Write the program here (parts beside it) instead of to stdout (- : stdout).")
@format_option
@name_option
@click.option("--source-name", metavar="FILE",
              help="For stdin: the file name to show in messages and in the program comment; "
                   "its suffix also tells CLS from G-code (default: the redirected file's, else by content).")
@conversion_options
@report_option
@plot_option("Draw the γ map: feed-direction stiffness over (point, γ) with the chosen γ")
@force_option
def post(toolpath: Path, output: Path | None, fmt: str | None, name: str | None, source_name: str | None,
         report: Path | None, plot: Path | None, force: bool, **kwargs) -> None:
    """Post-process a CLS or G-code program from PATH or stdin to a robot program on stdout.

    \b
    Exit codes: 0 written; 2 input or options refused, nothing written.
    The header date is the input file's modification time (UTC); from a pipe it is
    SOURCE_DATE_EPOCH when set, else now.

    \b
    Example:
      robopp post --robot mh80 < part.cls > PART.JBI
      robopp post part.nc --robot lrmate200ic -o PART.LS
    """
    from robopp.cli.progress import StageProgress
    from robopp.cli.streams import (parse_toolpath_input, read_toolpath_input, refuse_companions_on_stdout,
                                    write_report, write_stdout)
    from robopp.emit import get_emitter, write_program
    from robopp.pipeline import convert_toolpath, toolpath_format

    output = None if is_stdio(output) else output           # -o - is stdout, as no -o
    profile = load_robot(kwargs["robot"], cell_frame(kwargs), kwargs["tool"], output=output, fmt=fmt)
    suffix = program_suffix(profile, output=output, fmt=fmt)
    emitter = get_emitter(suffix)
    if output is None:
        refuse_companions_on_stdout(emitter, suffix)
    check_outputs([Output("-o", output or STDIO, stdout=True), Output("--report", report, REPORT_SUFFIXES, stdout=True),
                   Output("--plot", plot, PLOT_SUFFIXES)])
    source = read_toolpath_input(toolpath, source_name=source_name, example="robopp post < part.cls")
    refuse_idle_conversion_options(kwargs, profile, Path(source.source).name,
                                   {toolpath_format(source.source, source.text)})
    options = options_from(kwargs)
    with StageProgress(Path(source.source).name) as progress:
        parsed, parse_warnings, source = parse_toolpath_input(source, options, progress)
        result = convert_toolpath(parsed, profile, name=program_name_for(name, output, source), suffix=suffix,
                                  options=options, created=source.created, gamma_map=plot is not None,
                                  parse_warnings=parse_warnings, progress=progress, compare_fixed=report is not None,
                                  timing_profiles=False)
    write_report(report, result.report)
    if output is not None:
        write_program(result.files, output, profile, force=force)
    else:
        write_stdout(result.files, profile)
    if plot is not None:
        from robopp.redundancy import plot_gamma_map

        plot_gamma_map(result.selection, result.toolpath, plot)
    r = result.report
    if "placement" in r:
        from robopp.front._convert import placement_line

        click.echo(placement_line(source.source, r), err=True)
    click.echo(f"{output or '<stdout>'}: {r['points']} points, {len(emitter.program_names(result.files))} program(s), "
               f"cycle time {r['cycle_time_s']:.1f} s", err=True)
