"""Files: atomic output, and the one reader of robopp's CSV data tables.

- Output: every file robopp writes goes to a temporary file first, then is renamed
  (:func:`write_text_atomic`, :func:`write_files_atomic`, :func:`write_bytes_atomic`,
  :func:`save_figure`).
- Input: the CSV tables of docs/file-formats.md (hemming path, forces and trial, stiffness
  measurements) share one layout — ``#`` comment lines, one header row, comma-separated
  rows, columns in any order, extra columns ignored with a warning — and one reader,
  :func:`read_table`, that refuses a bad table with file, line, column and what was expected
  (:class:`robopp.errors.DataError`). Units stay as the file has them; the callers convert.
"""

from __future__ import annotations

import csv
import io
import math
import os
import re
import tempfile
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from robopp.errors import DataError, IgnoredRecordWarning

__all__ = ["write_text_atomic", "write_files_atomic", "encoded", "write_bytes_atomic", "save_figure", "Table", "read_table",
           "read_data_text"]

_UMASK = os.umask(0o022)
os.umask(_UMASK)


def write_text_atomic(path: Path, text: str, *, newline: str = "\n", encoding: str = "ascii") -> None:
    """Write ``text`` to ``path`` through a temporary file in the same folder, then rename.

    ``newline`` replaces every ``"\\n"`` in ``text`` (``"\\r\\n"`` for controllers that want CRLF).
    A failure leaves any earlier ``path`` untouched and no temporary file behind.
    """
    write_files_atomic({Path(path): text}, newline=newline, encoding=encoding)


def _temporary_prefix(path: Path) -> str:
    """``.NAME.PID.``: the writer's process id lets a later run tell an orphan from a live write."""
    return f".{path.name}.{os.getpid()}."


#: A temporary of :func:`write_bytes_atomic`: ``.NAME.PID.RANDOM.tmp`` (mkstemp's random part has no dot).
_TEMPORARY = re.compile(r"^\.(?P<name>.+)\.(?P<pid>\d+)\.[^.]*\.tmp$")


def _remove_orphans(folder: Path, names: set[str]) -> None:
    """Delete the temporaries of the files ``names`` in ``folder`` left by writers that were killed
    (their process is gone); the folder is listed once for all of them."""
    with os.scandir(folder) as entries:
        found = [(entry.path, _TEMPORARY.match(entry.name)) for entry in entries if entry.name.endswith(".tmp")]
    for candidate, match in found:
        if match is None or match.group("name") not in names:
            continue
        try:
            os.kill(int(match.group("pid")), 0)
        except ProcessLookupError:
            Path(candidate).unlink(missing_ok=True)
        except (PermissionError, OverflowError):
            pass


def write_files_atomic(files: dict[Path, str], *, newline: str = "\n", encoding: str = "ascii") -> None:
    """Write several text files so that either all of them appear or none does.

    ``newline`` replaces every ``"\\n"``; a text that does not encode fails before any file
    is touched. Each is encoded as it is written (a program of many parts is not held twice). See
    :func:`write_bytes_atomic` for the order of the renames.
    """
    for text in files.values():
        encoded(text, newline=newline, encoding=encoding)
    _write_atomic({Path(path): text for path, text in files.items()},
                  lambda text: encoded(text, newline=newline, encoding=encoding))


def encoded(text: str, *, newline: str = "\n", encoding: str = "ascii") -> bytes:
    """The bytes of ``text`` as a file holds them: every ``"\\n"`` replaced by ``newline``."""
    return (text.replace("\n", newline) if newline != "\n" else text).encode(encoding)


def write_bytes_atomic(files: dict[Path, bytes]) -> None:
    """Write several files so that either all of them appear or none does.

    Each is written to a temporary file beside its target; only when all are written, flushed
    and synced to the disk are they renamed into place, the first file last: a main program
    (given first) never appears before the parts it calls. Temporaries that a killed earlier run
    left beside a target are removed first.
    """
    _write_atomic(files, lambda data: data)


def _write_atomic(files: dict[Path, object], to_bytes) -> None:
    """:func:`write_bytes_atomic` of ``to_bytes(content)`` for each file's content, made as it is written."""
    temporaries: list[tuple[str, Path]] = []
    folders: dict[Path, set[str]] = {}
    for path in files:
        folders.setdefault(Path(path).parent, set()).add(Path(path).name)
    try:
        for folder, names in folders.items():
            folder.mkdir(parents=True, exist_ok=True)
            _remove_orphans(folder, names)
        for path, content in files.items():
            path = Path(path)
            fd, tmp = tempfile.mkstemp(prefix=_temporary_prefix(path), suffix=".tmp", dir=path.parent)
            temporaries.append((tmp, path))
            os.chmod(tmp, 0o666 & ~_UMASK)
            with os.fdopen(fd, "wb") as handle:
                handle.write(to_bytes(content))
                handle.flush()
                os.fsync(handle.fileno())
        for tmp, path in reversed(temporaries):
            os.replace(tmp, path)
        temporaries.clear()
    finally:
        for tmp, _ in temporaries:
            try:
                os.unlink(tmp)
            except FileNotFoundError:
                pass


#: Resolution of robopp's figures [dots per inch].
FIGURE_DPI = 110


def figure_bytes(fig, suffix: str, *, dpi: int = FIGURE_DPI) -> bytes:
    """A matplotlib figure as the bytes of an image file of ``suffix`` (``".png"``, ``".svg"``, …;
    PNG when empty) at ``dpi`` [dots per inch]."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format=suffix.lstrip(".").lower() or "png", dpi=dpi)
    return buffer.getvalue()


def save_figure(fig, path: Path, *, dpi: int = FIGURE_DPI) -> None:
    """Save a matplotlib figure atomically; the format follows the suffix (PNG when there is none)."""
    path = Path(path)
    write_bytes_atomic({path: figure_bytes(fig, path.suffix, dpi=dpi)})


# ------------------------------------------------------------------------- CSV data tables


@dataclass(frozen=True)
class Table:
    """The rows of a CSV data table (:func:`read_table`).

    Attributes
    ----------
    columns : dict of str to ndarray, shape (n,)
        Every numeric column the table has, by its lower-case name, in the file's units.
    text : dict of str to list of str
        Every choice column the table has: its values, lower case.
    line : ndarray of int, shape (n,)
        The 1-based source line of each row.
    """

    columns: dict[str, np.ndarray]
    text: dict[str, list[str]]
    line: np.ndarray


def read_data_text(path) -> tuple[str, str]:
    """The text of a data file (UTF-8, a byte-order mark skipped) and its name for messages.

    Raises
    ------
    DataError
        The file cannot be read or is not UTF-8.
    """
    path = Path(path)
    try:
        return path.read_text(encoding="utf-8-sig"), str(path)
    except (OSError, UnicodeDecodeError) as exc:
        raise DataError(str(path), f"cannot read the file: {exc}") from exc


def _names(columns) -> str:
    """``q1..q6`` for a run of numbered columns, else the names joined by commas."""
    parts = [re.fullmatch(r"(\D+)(\d+)", c) for c in columns]
    if len(columns) > 3 and all(parts) and len({m.group(1) for m in parts}) == 1:
        numbers = [int(m.group(2)) for m in parts]
        if numbers == list(range(numbers[0], numbers[0] + len(numbers))):
            return f"{columns[0]}..{columns[-1]}"
    return ",".join(columns)


def _header(rows, source: str, required, optional, groups, choices, what: str, needs: str) -> list[str]:
    """The header's lower-case names, checked: no repeats, every required column, whole groups."""
    if not rows:
        raise DataError(source, f"no header row (a {what} needs columns {needs})")
    header_line, header_text = rows[0]
    header = [h.strip().lower() for h in next(csv.reader([header_text]))]
    for name in header:
        if header.count(name) > 1:
            raise DataError(source, "column appears more than once", line=header_line, column=name)
    missing = [c for c in required if c not in header]
    if missing:
        known = [_names(g) for g in groups] + [c for c in optional + tuple(choices) if not any(c in g for g in groups)]
        listed = f": {', '.join(missing)}" if len(missing) > 1 else ""
        raise DataError(source, f"required column{'s' * (len(missing) > 1)} missing{listed} (a {what} needs {needs}; "
                                f"optional {', '.join(known) or 'none'})", line=header_line, column=missing[0])
    for group in groups:
        present = [c for c in group if c in header]
        if present and len(present) != len(group):
            raise DataError(source, f"column group {_names(group)} is incomplete (all of it or none; the header has "
                                    f"only {','.join(present)})", line=header_line,
                            column=next(c for c in group if c not in header))
    extra = [h for h in header if h not in required and h not in optional and h not in choices]
    if extra:
        warnings.warn(IgnoredRecordWarning(f"{source}:{header_line}: ignoring column(s) {', '.join(extra)}"),
                      stacklevel=4)
    if len(rows) == 1:
        raise DataError(source, f"no data rows after the header (a {what} needs at least one row)", line=header_line)
    return header


def _number(field: str, source: str, line: int, column: str) -> float:
    try:
        value = float(field)
    except ValueError:
        got = field.strip()
        raise DataError(source, f"'{got}' is not a number" if got else "no value where a number was expected",
                        line=line, column=column) from None
    if not math.isfinite(value):
        raise DataError(source, f"'{field.strip()}' is not a finite number", line=line, column=column)
    return value


def read_table(text: str, source: str, *, required: tuple[str, ...], optional: tuple[str, ...] = (),
               groups: tuple[tuple[str, ...], ...] = (), choices: dict[str, tuple[str, ...]] | None = None,
               what: str = "table", needs: str | None = None) -> Table:
    """Read a CSV data table: ``#`` comment and blank lines skipped, one header row, then rows.

    Parameters
    ----------
    text : str
        The file's text.
    source : str
        File name for messages.
    required, optional : tuple of str
        Numeric column names (lower case) the table must have / may have; the header is read
        case-insensitively and in any order, other columns are ignored with a warning.
    groups : tuple of tuple of str
        Optional columns that come all together or not at all (``("mx", "my", "mz")``).
    choices : dict of str to tuple of str, optional
        Optional text columns and the values each accepts (case-insensitive).
    what : str
        What the table is, for messages (``"hemming path"``).
    needs : str, optional
        The required columns as the messages name them (with units); default the names.

    Returns
    -------
    Table

    Raises
    ------
    DataError
        No header, a column twice, a required column missing, part of a group, no rows, a row
        with more or fewer fields than the header, a value that is not a (finite) number or
        not one of its choices; with the file, line and column.

    Warns
    -----
    IgnoredRecordWarning
        Columns the table does not use, with the header's line.
    """
    choices = choices or {}
    needs = needs or ",".join(required)
    rows = [(i + 1, raw) for i, raw in enumerate(text.splitlines()) if raw.strip() and not raw.lstrip().startswith("#")]
    header = _header(rows, source, tuple(required), tuple(optional), groups, choices, what, needs)
    numeric = [c for c in header if c in required or c in optional]
    columns = {c: np.empty(len(rows) - 1) for c in numeric}
    labels: dict[str, list[str]] = {c: [] for c in header if c in choices}
    line = np.empty(len(rows) - 1, dtype=int)
    for r, (number, raw) in enumerate(rows[1:]):
        fields = next(csv.reader([raw]))
        if len(fields) != len(header):
            raise DataError(source, f"{len(fields)} fields, the header has {len(header)}", line=number)
        line[r] = number
        for name, field in zip(header, fields):
            if name in columns:
                columns[name][r] = _number(field, source, number, name)
            elif name in labels:
                label = field.strip().lower()
                if label not in choices[name]:
                    raise DataError(source, f"'{field.strip()}' is not " + " or ".join(f"'{c}'" for c in choices[name]),
                                    line=number, column=name)
                labels[name].append(label)
    return Table(columns=columns, text=labels, line=line)
