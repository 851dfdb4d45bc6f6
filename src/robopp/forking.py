"""A second process for the second half of a long loop of array work: two cores for one conversion.

numpy's per-point work holds the GIL between its loops, so threads do not run it side by side
(two threads sped the γ search up by 12 %); a forked child does. The child is a copy of this
process made at the call (``os.fork``: nothing is sent to it), runs ``work`` on its half, writes
its arrays into memory shared with this process (:meth:`TwoHalves.array`) and sends anything else
back through a pipe, and ends without running anything else of this process (no exit handlers,
no flush of its streams). Each half computes what the one loop would, so the result is the same
to the bit. robopp uses it for the grid passes of a long γ search (``robopp.redundancy.dp``) and
for pose evaluations and stiffness of 32 IK calls and more (``robopp.redundancy.problem``: the
fixed-γ comparison and the point-by-point check of a long path).

Forking is off for a library caller (the default) and in a batch worker (its pool is the
parallelism); the command line turns it on (:func:`allow_forking`). Where it is off, on
platforms without ``fork``, for short loops, or when the child fails, both halves run here, one
after the other.
"""

from __future__ import annotations

import mmap
import os
import pickle
import signal
import sys
import warnings

import numpy as np

__all__ = ["allow_forking", "forking_allowed", "TwoHalves"]

_allowed = False


def allow_forking(allowed: bool = True) -> None:
    """Let :class:`TwoHalves` run half of a loop in a forked child (Linux only)."""
    global _allowed
    _allowed = bool(allowed)


def forking_allowed() -> bool:
    """Whether a long :class:`TwoHalves` loop forks: allowed, on Linux."""
    return _allowed and sys.platform.startswith("linux")


class TwoHalves:
    """A loop of ``n`` items run in two halves, ``work(0, h)`` and ``work(h, n)`` (h = n // 2): the
    second in a forked child when :func:`forking_allowed` and n >= ``at_least``, else here after
    the first. Decided once, when made, so that the arrays for the results (:meth:`array`) are
    shared with the child exactly when there is one.
    """

    def __init__(self, n: int, *, at_least: int):
        self.n = n
        self.forks = forking_allowed() and n >= at_least

    def array(self, shape, dtype=float) -> np.ndarray:
        """A zero-filled array for the results of :meth:`run`'s work: in an anonymous shared mapping
        when the loop forks, so that the child's writes are this process's (nothing sent back, no
        copy); else an ordinary one."""
        if not self.forks:
            return np.zeros(shape, dtype)
        size = int(np.prod(shape, dtype=np.int64)) * np.dtype(dtype).itemsize
        return np.frombuffer(mmap.mmap(-1, max(size, 1)), dtype=dtype,
                             count=size // np.dtype(dtype).itemsize).reshape(shape)

    def run(self, work):
        """(``work(0, h)``, ``work(h, n)``).

        ``work(a, b)`` must give the result of items [a, b) from the state at the call alone and
        return it picklable; it may write into arrays of this process, whose writes from a child
        stay in the child unless they are :meth:`array`'s; neither half forks again. The child's
        warnings are issued here after the first half's, as the one loop would issue them.
        """
        h = self.n // 2
        if not self.forks:
            return work(0, h), work(h, self.n)
        return _forked(work, h, self.n)


def _child(write_fd: int, work, a: int, b: int) -> None:
    """In the forked child: ``work(a, b)`` with its warnings recorded (the parent issues them) and
    no child of its own, the outcome pickled into ``write_fd``; never returns."""
    global _allowed
    _allowed = False
    try:
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                result = work(a, b)
            outcome = ("ok", result, [(str(w.message), w.category, w.filename, w.lineno) for w in caught])
        except BaseException:                   # noqa: BLE001 -- the parent runs the half again and raises
            outcome = ("failed", None, [])
        with os.fdopen(write_fd, "wb") as pipe:
            pickle.dump(outcome, pipe, protocol=pickle.HIGHEST_PROTOCOL)
    finally:
        os._exit(0)


def _alone(work, a: int, b: int):
    """``work(a, b)`` here with no child of its own (the two cores are in use)."""
    global _allowed
    _allowed = False
    try:
        return work(a, b)
    finally:
        _allowed = True


def _forked(work, h: int, n: int):
    """:meth:`TwoHalves.run` with a child for ``work(h, n)``."""
    read_fd, write_fd = os.pipe()
    for stream in (sys.stdout, sys.stderr):     # nothing buffered here that the child could also hold
        if stream is not None:
            stream.flush()
    with warnings.catch_warnings():             # 3.12+ warns of fork in a process with threads (BLAS's idle pool)
        warnings.filterwarnings("ignore", message=r".*use of fork\(\) may lead to deadlocks", category=DeprecationWarning)
        pid = os.fork()
    if pid == 0:
        os.close(read_fd)
        _child(write_fd, work, h, n)
    os.close(write_fd)
    pipe = os.fdopen(read_fd, "rb")
    try:
        first = _alone(work, 0, h)
        try:
            status, second, caught = pickle.load(pipe)
        except (EOFError, pickle.UnpicklingError):      # the child died before it sent (killed, out of memory)
            status, second, caught = "failed", None, []
    except BaseException:
        os.kill(pid, signal.SIGKILL)
        raise
    finally:
        pipe.close()
        os.waitpid(pid, 0)
    if status != "ok":
        return first, work(h, n)
    for message, category, filename, lineno in caught:
        warnings.warn_explicit(message, category, filename, lineno)
    return first, second
