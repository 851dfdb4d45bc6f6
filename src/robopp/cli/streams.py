"""``-`` for stdin and stdout: a toolpath read from stdin (``convert -``, ``post``, ``check
--against -``), a data file read from stdin (``hem -``, ``--forces -``, ``--measured -``,
``calibrate -``), a program written to stdout (``convert -o -``, ``post`` without ``-o``), a
JSON report written to stdout (``--report -``)."""

from __future__ import annotations

import io
import json
import os
import sys
from datetime import datetime
from pathlib import Path
from typing import NamedTuple

import click

from robopp.errors import RobotppError

__all__ = ["STDIO", "STDIN_SOURCE", "ToolpathInput", "data_input", "input_name", "is_stdio", "read_toolpath_input",
           "parse_toolpath_input", "refuse_companions_on_stdout", "refuse_shared_stdin", "write_report", "write_stdout",
           "write_text_stdout"]

#: The name of stdin or stdout where a file name goes.
STDIO = "-"
#: The name of stdin in messages when no file is redirected into it.
STDIN_SOURCE = "<stdin>"


def is_stdio(path) -> bool:
    """Whether a path option or argument is ``-`` (stdin or stdout)."""
    return path is not None and str(path) == STDIO


def input_name(path) -> str:
    """An input's name for progress lines and messages: the file's name, ``<stdin>`` for ``-``."""
    return STDIN_SOURCE if is_stdio(path) else Path(path).name


def refuse_shared_stdin(inputs: dict[str, object]) -> None:
    """Refuse two inputs that are both ``-`` (``inputs``: option or argument name -> path):
    stdin holds one file."""
    on_stdin = [name for name, path in inputs.items() if is_stdio(path)]
    if len(on_stdin) > 1:
        raise RobotppError(f"{' and '.join(f'{name} -' for name in on_stdin)}: stdin holds one file; "
                           f"give all but one of them a file name")


def _stdin_data_text(what: str, example: str) -> str:
    """The UTF-8 text piped into stdin for ``what`` (``--forces``); refused on a terminal."""
    from robopp.errors import DataError

    if sys.stdin.isatty():
        raise RobotppError(f"{what} -: stdin is a terminal; pipe the file in ({example})")
    try:
        return click.get_binary_stream("stdin").read().decode("utf-8-sig")
    except UnicodeDecodeError as error:
        raise DataError(STDIN_SOURCE, f"cannot read the data: not UTF-8 ({error})") from None


def data_input(path, parse, *extra, what: str, example: str):
    """A data input as the front door takes it: ``path`` itself, or for ``-`` the text piped into
    stdin parsed by ``parse(text, *extra, source="<stdin>")``, so that messages name ``<stdin>``
    and the line. ``what`` names the input in a refusal, ``example`` shows how to pipe it."""
    if not is_stdio(path):
        return path
    return parse(_stdin_data_text(what, example), *extra, source=STDIN_SOURCE)


class ToolpathInput(NamedTuple):
    """A toolpath's text and where it came from: ``source`` names it in messages and in the
    program comment; ``stem_source`` is whether its stem may name the program (not for a pipe);
    ``created`` is the program header's date (:func:`robopp.pipeline.input_date`)."""

    text: str
    source: str
    stem_source: bool
    created: datetime


def _stdin_fd() -> int | None:
    try:
        return sys.stdin.fileno()
    except (AttributeError, OSError, ValueError, io.UnsupportedOperation):
        return None


def _stdin_file(fd: int | None) -> Path | None:
    """The file a shell redirected into stdin (``< part.cls``), where the system tells (Linux)."""
    if fd is None:
        return None
    try:
        target = Path(os.readlink(f"/proc/self/fd/{fd}"))
    except OSError:
        return None
    return target if target.is_file() else None


def read_toolpath_input(path: Path, *, source_name: str | None = None, example: str) -> ToolpathInput:
    """The toolpath ``path`` names, ``-`` for stdin (refused on a terminal, with ``example``:
    how to pipe a program in). ``source_name`` names stdin in messages instead of the file
    redirected into it (or ``<stdin>``)."""
    from robopp.pipeline import input_date

    if not is_stdio(path):
        if not Path(path).is_file():
            raise RobotppError(f"{path}: no such file")
        return ToolpathInput(Path(path).read_text(encoding="latin-1"), str(path), True, input_date(path))
    if sys.stdin.isatty():
        raise RobotppError(f"give a PATH, or pipe a program into stdin ({example})")
    text = click.get_binary_stream("stdin").read().decode("latin-1")
    redirected = _stdin_file(_stdin_fd())
    source = source_name or (str(redirected) if redirected is not None else STDIN_SOURCE)
    return ToolpathInput(text, source, source != STDIN_SOURCE, input_date(fd=_stdin_fd()))


def parse_toolpath_input(source: ToolpathInput, options, progress):
    """The toolpath of ``source`` and its reader's warnings (:func:`robopp.pipeline.read_source`),
    and ``source`` without its text: a caller that takes that in place of ``source`` converts a long
    file without holding its text (~60 bytes a point)."""
    from robopp.pipeline import read_source

    toolpath, parse_warnings = read_source(source.text, source=source.source, options=options, progress=progress)
    return toolpath, parse_warnings, source._replace(text="")


def refuse_companions_on_stdout(emitter, suffix: str) -> None:
    """Refuse stdout for a format whose program comes with companion files (KRL's ``.DAT``),
    before any work: stdout takes one file."""
    if emitter.companions:
        raise RobotppError(f"a {suffix} program comes with its "
                           f"{', '.join('.' + c.upper() for c in emitter.companions)} file and stdout takes one "
                           f"file: give -o NAME{suffix}")


def write_stdout(files: dict[str, str], profile) -> None:
    """The program files, main first, one after another on stdout with the controller's line ends."""
    from robopp.emit._common import newline_of

    write_text_stdout("".join(files.values()).replace("\n", newline_of(profile)), encoding="ascii")


def write_text_stdout(text: str, *, encoding: str = "utf-8") -> None:
    """``text`` on stdout as it would be in a file (``\\n`` line ends)."""
    stdout = click.get_binary_stream("stdout")
    stdout.write(text.encode(encoding))
    stdout.flush()


def write_report(report, document: dict, write_file=None) -> None:
    """``--report``: nothing for None; the JSON ``document`` on stdout for ``-``; else the file,
    through ``write_file(path)`` (a result's own writer) or as indented JSON."""
    from robopp.fileio import write_text_atomic

    if report is None:
        return
    if is_stdio(report):
        write_text_stdout(json.dumps(document, indent=2, ensure_ascii=False) + "\n")
    elif write_file is not None:
        write_file(Path(report))
    else:
        write_text_atomic(Path(report), json.dumps(document, indent=2) + "\n")
