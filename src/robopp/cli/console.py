"""What the command line prints besides its results, on stderr: warnings (each text once per
run), the stage lines of ``-v``, the progress line (:mod:`robopp.cli.progress`), and with ``-q``
none of them — errors always.

``-v`` and ``-q`` are accepted before and after a command's name (``robopp -q convert ...``,
``robopp convert ... -q``): both set the state here, for the run.
"""

from __future__ import annotations

import logging
import sys
import warnings

import click

__all__ = ["start_run", "set_verbosity", "is_quiet"]

_STAGES = logging.StreamHandler(sys.stderr)     # robopp's stage messages (-v)
_STAGES.setFormatter(logging.Formatter("robopp: %(message)s"))

_shown: set[str] = set()     # the warnings shown in this run: each is shown once
_quiet = False


def start_run() -> None:
    """A new run: warnings shown once each, none shown yet, robopp's stage
    lines off (``-v`` turns them on), the libraries' own log at WARNING, one BLAS thread
    (:mod:`robopp.blas`), a second core for a long γ search (:mod:`robopp.forking`), and
    matplotlib.pyplot imported when a plot uses it: toppra imports it for its own plots (~0.2 s),
    which no command draws (:func:`robopp._lazy.defer_import`)."""
    from robopp._lazy import defer_import
    from robopp.blas import single_blas_thread
    from robopp.forking import allow_forking

    global _quiet
    single_blas_thread()
    allow_forking()
    defer_import("matplotlib.pyplot")
    warnings.showwarning = _show_warning
    _shown.clear()
    _quiet = False
    _STAGES.setStream(sys.stderr)              # this run's stderr (a test runner swaps it)
    logging.basicConfig(level=logging.WARNING, stream=sys.stderr, format="robopp: %(name)s: %(message)s")
    log = logging.getLogger("robopp")          # robopp's own stages, without the libraries' chatter
    if _STAGES not in log.handlers:
        log.addHandler(_STAGES)
        log.propagate = False
    log.setLevel(logging.WARNING)


def set_verbosity(*, verbose: bool = False, quiet: bool = False) -> None:
    """``-v``: robopp's stage lines on; ``-q``: warnings, stage lines and progress off (it wins over ``-v``)."""
    global _quiet
    _quiet = _quiet or quiet
    log = logging.getLogger("robopp")
    if _quiet:
        log.setLevel(logging.ERROR)
    elif verbose:
        log.setLevel(logging.INFO)


def is_quiet() -> bool:
    """Whether ``-q`` was given in this run."""
    return _quiet


def _show_warning(message, category, filename, lineno, file=None, line=None):
    text = str(message)
    if _quiet or text in _shown:
        return
    _shown.add(text)
    click.echo(f"robopp: warning: {text}", err=True)


def show_warning_text(text: str) -> None:
    """Show a warning's text as :mod:`warnings` would (once per run, none with ``-q``): for
    messages gathered elsewhere (``batch``'s workers)."""
    _show_warning(text, UserWarning, "", 0)
