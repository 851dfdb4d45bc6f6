"""Errors and warnings a caller can act on.

Every message carries the numbers and the place, e.g.
``"point 4127 (line 8811): J5 = 138.1° outside [-123.0°, 123.0°]"``.
The CLI maps :class:`RobotppError` to exit status 2.
"""

from __future__ import annotations



class RobotppError(Exception):
    """Base class of every error robopp raises on purpose."""


class ParseError(RobotppError):
    """Input file that does not follow its format.

    Parameters
    ----------
    source : str
        File name (or ``"<stdin>"``).
    line, column : int
        1-based position of the offending text (column 0 when unknown).
    message : str
        What is wrong, in a sentence.
    context : str
        The offending line with a caret under the column, or ``""``.
    expected : tuple of str
        What the grammar would have accepted there.
    """

    def __init__(self, source: str, line: int, column: int, message: str,
                 context: str = "", expected: tuple[str, ...] = ()):
        self.source, self.line, self.column = source, line, column
        self.message, self.context, self.expected = message, context, tuple(expected)
        super().__init__(str(self))

    def __str__(self) -> str:
        where = f"{self.source}:{self.line}" + (f":{self.column}" if self.column else "")
        text = f"{where}: {self.message}"
        if self.expected:
            text += f" (expected one of: {', '.join(sorted(self.expected))})"
        if self.context:
            text += "\n" + _printable(self.context.rstrip("\n"))
        return text


def _printable(text: str) -> str:
    """Control and non-ASCII bytes of a (possibly binary) input shown as escapes, not sent to the terminal."""
    return "".join(c if c == "\n" or " " <= c <= "~" else
                   f"\\x{ord(c):02x}" if ord(c) < 256 else f"\\u{ord(c):04x}" for c in text)


class ProfileError(RobotppError):
    """Robot profile that is missing a key or holds a bad value, or a profile that cannot be found.

    ``key`` is None when the message is about the whole file (missing, not TOML); ``file`` is
    None as well when no profile file or name could be found (the message names what was asked).
    """

    def __init__(self, file: str | None, key: str | None, message: str):
        self.file, self.key, self.message = file, key, message
        where = "" if file is None else f"{file}: " + ("" if key is None else f"key '{key}': ")
        super().__init__(where + message)


class ReachError(RobotppError):
    """Points the robot cannot reach, or can reach only outside its limits.

    Parameters
    ----------
    indices : tuple of int
        Point indices (0-based) into the toolpath.
    reason : str
        A sentence that names the first bad point's source line and the limit it breaks.
    """

    def __init__(self, indices, reason: str):
        self.indices = tuple(int(i) for i in indices)
        self.reason = reason
        super().__init__(reason)


class StepBoundError(ReachError):
    """Neighbouring points that no pose keeps within the joint-step bound (a pass near a
    singularity, or CL points too far apart for how fast the joints must turn there)."""


class TimingError(RobotppError):
    """A motion segment that could not be time-parametrised."""

    def __init__(self, segment: str, status: str, detail: str = ""):
        self.segment, self.status, self.detail = segment, status, detail
        super().__init__(f"{segment}: {status}" + (f": {detail}" if detail else ""))


class EmitError(RobotppError):
    """A program that would break a controller limit (name, size, number format)."""

    def __init__(self, controller: str, limit: str, value):
        self.controller, self.limit, self.value = controller, limit, value
        super().__init__(f"{controller}: {limit} (got {value!r})")


class TurnBoundaryError(EmitError):
    """A Cartesian position the configuration flags cannot name: a turn-counted axis on a turn
    boundary (±180° + k·360°), or an axis without a flag beyond ±180°; joint positions can
    (see ``robopp.emit.render_unambiguous``)."""


class ProgramCheckError(RobotppError):
    """A rendered program that fails its own check (:func:`robopp.verify.check_rendered`); never written.

    Parameters
    ----------
    program : str
        The program's name.
    failures : list of str
        One line per failing check: what, where, the first violations.
    checks : tuple of str
        The names of the failing checks (the table's ``check`` column).
    """

    def __init__(self, program: str, failures: list[str], checks: tuple[str, ...] = ()):
        self.program, self.failures, self.checks = program, list(failures), tuple(checks)
        super().__init__(f"program {program} fails its own check, so it was not written: " + "; ".join(failures))


class DataError(RobotppError):
    """A CSV data file (hemming path, forces, measurements) with a bad column or row."""

    def __init__(self, source: str, message: str, line: int | None = None, column: str | None = None):
        self.source, self.line, self.column, self.message = source, line, column, message
        where = source + (f":{line}" if line is not None else "")
        col = f" column '{column}':" if column else ""
        super().__init__(f"{where}:{col} {message}")


class NotFittedError(RobotppError):
    """An estimator used before ``fit``."""


class RobotppWarning(UserWarning):
    """Base class of robopp's warnings."""


class ClampWarning(RobotppWarning):
    """A value that was clamped or rounded; the message gives both numbers and the place."""


class IgnoredRecordWarning(RobotppWarning):
    """Input records that robopp read but does not act on (counted, reported once)."""


class IdentifiabilityWarning(RobotppWarning):
    """A parameter that the data cannot identify."""


class UnverifiedValueWarning(RobotppWarning):
    """A profile value that is an estimate (e.g. Yaskawa pulses per degree not yet set by the user)."""
