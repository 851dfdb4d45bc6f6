"""robopp.forking: the second half of a loop in a forked child gives what the one loop gives."""

from __future__ import annotations

import os
import sys
import warnings

import numpy as np
import pytest

from robopp import forking

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="robopp forks on Linux only")


@pytest.fixture
def forks(monkeypatch):
    """Forking on for the test; the pids of the children it made."""
    made = []
    fork = os.fork

    def counted():
        pid = fork()
        if pid:
            made.append(pid)
        return pid

    monkeypatch.setattr(os, "fork", counted)
    monkeypatch.setattr(forking, "_allowed", True)
    return made


def _squares(out):
    """work(a, b): squares of a..b-1 written into ``out`` and returned, with the pid that made them."""
    def work(a, b):
        out[a:b] = np.arange(a, b) ** 2
        return os.getpid(), out[a:b].copy()
    return work


def test_the_halves_give_the_loop_and_the_second_is_made_in_a_child(forks):
    out = np.zeros(9)
    (pid_a, first), (pid_b, second) = forking.TwoHalves(9, at_least=2).run(_squares(out))
    assert np.array_equal(np.concatenate([first, second]), np.arange(9) ** 2)
    assert pid_a == os.getpid() and pid_b == forks[0] != os.getpid()
    assert np.array_equal(out[:4], np.arange(4) ** 2) and not out[4:].any()     # the child's writes stay there


@pytest.mark.parametrize("allowed, n", [(False, 9), (True, 3)])
def test_no_child_when_forking_is_off_or_the_loop_is_short(forks, monkeypatch, allowed, n):
    monkeypatch.setattr(forking, "_allowed", allowed)
    out = np.zeros(n)
    (pid_a, _), (pid_b, _) = forking.TwoHalves(n, at_least=4).run(_squares(out))
    assert not forks and pid_a == pid_b == os.getpid()
    assert np.array_equal(out, np.arange(n) ** 2)


def test_the_childs_warnings_come_here_after_the_first_halfs(forks):
    def work(a, b):
        for i in range(a, b):
            warnings.warn(f"item {i}", UserWarning)
        return b - a

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert forking.TwoHalves(4, at_least=2).run(work) == (2, 2)
    assert [str(w.message) for w in caught] == ["item 0", "item 1", "item 2", "item 3"] and forks


@pytest.mark.parametrize("how", ["raises", "dies", "unpicklable"])
def test_a_half_that_fails_in_the_child_is_made_here(forks, how):
    parent = os.getpid()

    def work(a, b):
        if os.getpid() != parent:
            if how == "raises":
                raise RuntimeError("only in the child")
            if how == "dies":
                os._exit(3)
            return lambda: None                    # cannot be pickled
        return list(range(a, b))

    assert forking.TwoHalves(6, at_least=2).run(work) == ([0, 1, 2], [3, 4, 5]) and forks


def test_an_error_in_the_first_half_is_raised_and_the_child_ended(forks):
    parent = os.getpid()

    def work(a, b):
        if os.getpid() == parent:
            raise ValueError("the first half")
        import time
        time.sleep(30)                             # ended by the parent, not waited for

    with pytest.raises(ValueError, match="the first half"):
        forking.TwoHalves(6, at_least=2).run(work)
    with pytest.raises(ChildProcessError):         # reaped: no child is left running
        os.waitpid(forks[0], os.WNOHANG)


def test_neither_half_forks_again(forks):
    def work(a, b):
        return forking.forking_allowed()

    assert forking.TwoHalves(4, at_least=2).run(work) == (False, False)
    assert forking.forking_allowed() and len(forks) == 1


@pytest.mark.parametrize("shared", [True, False])
def test_a_childs_writes_are_seen_here_in_an_array_of_the_halves(forks, shared):
    out = forking.TwoHalves(6, at_least=2).array((6, 2)) if shared else np.zeros((6, 2))

    def work(a, b):
        out[a:b] = np.arange(a, b)[:, None] + 1.0

    forking.TwoHalves(6, at_least=2).run(work)
    assert forks and np.array_equal(out[:3, 0], [1, 2, 3])
    assert np.array_equal(out[3:, 0], [4, 5, 6] if shared else [0, 0, 0])
    assert not forking.TwoHalves(6, at_least=2).array((0, 3)).size
