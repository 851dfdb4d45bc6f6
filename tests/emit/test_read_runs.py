"""The readers and lints take runs of robopp's own lines as whole arrays (issue 17); the per-line
path is the definition. Every test compares the two: the same text with a blank at the end of
each line goes through the per-line path alone (no run pattern allows it), and must read, lint
and fail exactly as the text itself."""

from __future__ import annotations

import re
import sys
from dataclasses import fields

import numpy as np
import pytest

from robopp.emit import get_emitter, read_jbi, read_krl, read_ls, render_jbi, render_krl, render_ls
from robopp.emit import jbi as jbi_module
from robopp.emit._common import POSSESSIVE_REPEATS, without_possessive
from robopp.emit.jbi import lint_jbi
from robopp.emit.krl import lint_krl
from robopp.emit.ls import lint_ls
from robopp.errors import ParseError
from robopp.robot.profile import load_profile

pytestmark = pytest.mark.filterwarnings("ignore::robopp.errors.UnverifiedValueWarning")


def _per_line(text: str) -> str:
    """``text`` with a blank at the end of every line: no run pattern takes such a line."""
    return text.replace("\n", " \n")


def _assert_same(fast, slow) -> None:
    for f in fields(fast):
        a, b = getattr(fast, f.name), getattr(slow, f.name)
        if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
            assert a is not None and b is not None, f.name
            assert a.dtype == b.dtype and a.shape == b.shape, f.name
            np.testing.assert_array_equal(a, b, err_msg=f.name)
            if a.dtype.kind == "f":                 # -0.0 is not 0.0 to atan2 and the formats
                np.testing.assert_array_equal(np.signbit(a), np.signbit(b), err_msg=f.name)
        elif isinstance(a, dict):
            assert a.keys() == b.keys(), f.name
            for key in a:
                np.testing.assert_array_equal(a[key], b[key], err_msg=f.name)
        elif f.name != "source":
            assert a == b, f.name


@pytest.fixture(scope="module")
def kr120():
    return load_profile("kr120r2500pro")


def _jobs(make_program, mh80, cartesian):
    return render_jbi(make_program(mh80, 40, seed=3), mh80, cartesian=cartesian, max_points=25)


def _programs(make_program, lrmate, joints):
    return render_ls(make_program(lrmate, 40, seed=3), lrmate, joints=joints, max_points=25)


def _modules(make_program, kr120, joints):
    return render_krl(make_program(kr120, 40, seed=3), kr120, joints=joints, max_points=25)


def _read_krl(files, name, text=None, dat=None):
    dat = files.get(f"{name}.dat") if dat is None else dat
    return read_krl(files[name] if text is None else text, source=f"{name}.src", orientation_default=200.0,
                    companions={"dat": (f"{name}.dat", dat)} if dat is not None else None)


@pytest.mark.parametrize("cartesian", [False, True])
def test_jbi_runs_read_as_the_lines(make_program, mh80, cartesian):
    for text in _jobs(make_program, mh80, cartesian).values():
        _assert_same(read_jbi(text), read_jbi(_per_line(text)))


@pytest.mark.parametrize("joints", [False, True])
def test_ls_runs_read_as_the_lines(make_program, lrmate, joints):
    for text in _programs(make_program, lrmate, joints).values():
        _assert_same(read_ls(text), read_ls(_per_line(text)))


@pytest.mark.parametrize("joints", [False, True])
def test_krl_runs_read_as_the_lines(make_program, kr120, joints):
    files = _modules(make_program, kr120, joints)
    for name in get_emitter("src").program_names(files):
        dat = files.get(f"{name}.dat")
        slow = _read_krl(files, name, _per_line(files[name]), None if dat is None else _per_line(dat))
        _assert_same(_read_krl(files, name), slow)


def test_negative_zero_and_other_decimals_read_as_the_lines(make_program, mh80, lrmate, kr120):
    """A run's numbers are read as integers over a power of ten: ``-0.000`` (-0.0, not 0) and numbers
    with other decimals than robopp writes are left to the per-line path."""
    job = next(iter(render_jbi(make_program(mh80, 40, seed=3), mh80, cartesian=True).values()))
    job = re.sub(r"^(C\d{5}=)[^,]+,", r"\g<1>-0.000,", job, count=15, flags=re.M)
    job = re.sub(r"^(C\d{5}=[^,]+),[^,]+,", r"\1,12.5,", job, count=7, flags=re.M)
    _assert_same(read_jbi(job), read_jbi(_per_line(job)))
    assert np.signbit(read_jbi(job).xyzwpr[:15, 0]).all()
    program = next(iter(render_ls(make_program(lrmate, 40, seed=3), lrmate).values()))
    program = re.sub(r"X = *-?\d+\.\d+", "X =     -0.000", program, count=9)
    _assert_same(read_ls(program), read_ls(_per_line(program)))
    files = _modules(make_program, kr120, False)
    name = get_emitter("src").program_names(files)[1]
    dat = re.sub(r"\{X -?\d+\.\d+", "{X -0.000", files[f"{name}.dat"], count=9)
    _assert_same(_read_krl(files, name, dat=dat), _read_krl(files, name, _per_line(files[name]), _per_line(dat)))


def test_runs_are_taken(make_program, mh80, monkeypatch):
    """A job robopp wrote goes through the per-line path for its head lines only."""
    text = render_jbi(make_program(mh80, 40, seed=3), mh80)["DOOR"]
    calls = []
    line = jbi_module._JobReader.line
    monkeypatch.setattr(jbi_module._JobReader, "line", lambda self, n, raw: calls.append(n) or line(self, n, raw))
    read_jbi(text)
    assert 0 < len(calls) < 20 < text.count("\n")


def _error(read, text):
    with pytest.raises(ParseError) as info:
        read(text)
    return info.value.line, info.value.message, info.value.expected


def _swap_line(text: str, lineno: int, new: str) -> str:
    lines = text.split("\n")
    lines[lineno - 1] = new
    return "\n".join(lines)


def _line_of(text: str, pattern: str, k: int = 10) -> int:
    return [i for i, line in enumerate(text.split("\n"), start=1) if re.match(pattern, line)][k]


@pytest.mark.parametrize("cartesian", [False, True])
def test_jbi_errors_inside_a_run_are_the_lines(make_program, mh80, cartesian):
    text = next(iter(render_jbi(make_program(mh80, 40, seed=3), mh80, cartesian=cartesian).values()))
    position, move = _line_of(text, r"C\d{5}="), _line_of(text, r"MOV[JL] ")
    for bad in (_swap_line(text, position, "C00010=1,2,3"), _swap_line(text, position, "C00010=1,2,3,4,5,6,7"),
                _swap_line(text, position, "BC00010=1,2,3,4,5,6"), _swap_line(text, move, "MOVJ C00099 V=5.0 PL=0"),
                _swap_line(text, move, "MOVL C99999 V=5.0 PL=0"), _swap_line(text, move, "MOVC C00001 V=5.0")):
        assert _error(read_jbi, bad) == _error(read_jbi, _per_line(bad))


@pytest.mark.parametrize("joints", [False, True])
def test_ls_errors_inside_a_run_are_the_lines(make_program, lrmate, joints):
    text = next(iter(render_ls(make_program(lrmate, 40, seed=3), lrmate, joints=joints).values()))
    move = _line_of(text, r" *\d+:[JL] ")
    number = int(text.split("\n")[move - 1].split(":")[0])
    block = _line_of(text, r"P\[\d+\]\{")
    bad_block = text.replace(f"P[{number}]{{", f"P[{number}]{{\n   GP2:", 1)
    bad_config = re.sub(r"CONFIG : '[^']*'", "CONFIG : 'X Y Z, 0, 0, 0'", text, count=12)
    for bad in (_swap_line(text, move, f"{number + 1:4d}:L P[2] 25mm/sec CNT100    ;"),
                _swap_line(text, move, f"{number:4d}:L PR[2] 25mm/sec CNT100    ;"),
                _swap_line(text, move, f"{number:4d}:L P[99] 25mm/sec CNT100    ;"),
                _swap_line(text, block, "P[7]{ x"), bad_block, bad_config if not joints else bad_block):
        assert _error(read_ls, bad) == _error(read_ls, _per_line(bad))


@pytest.mark.parametrize("joints", [False, True])
def test_krl_errors_inside_a_run_are_the_lines(make_program, kr120, joints):
    files = _modules(make_program, kr120, joints)
    name = get_emitter("src").program_names(files)[1]
    src, dat = files[name], files[f"{name}.dat"]
    decl = _line_of(dat, r"DECL ", 5)
    bad_dat = _swap_line(dat, decl, dat.split("\n")[decl - 1].replace("E1 0.0", "E1 5.0"))
    bad_src = _swap_line(src, _line_of(src, r"(LIN|PTP) ", 5), "CIRC XP1 XP2")
    missing = _swap_line(src, _line_of(src, r"(LIN|PTP) ", 5), "LIN XP999 C_DIS")
    for text, data in ((src, bad_dat), (bad_src, dat), (missing, dat)):
        def read(t, per_line=False):
            return _read_krl(files, name, t, _per_line(data) if per_line else data)
        assert _error(read, text) == _error(lambda t: read(t, True), _per_line(text))


def _lint_both(lint, text, profile):
    fast = list(lint(text.split("\n"), profile))
    assert fast == list(lint(_per_line(text).split("\n"), profile))
    return fast


def test_jbi_lint_runs_are_the_lines(make_program, mh80):
    for cartesian in (False, True):
        text = next(iter(render_jbi(make_program(mh80, 40, seed=3), mh80, cartesian=cartesian).values()))
        assert _lint_both(lint_jbi, text, mh80) == []
        position, move = _line_of(text, r"C\d{5}="), _line_of(text, r"MOV[JL] ", 20)
        bad = _swap_line(text, position, "C00010=99999999,1,2,3,4,5" if not cartesian else
                         "C00010=1.0001,2,3,181.0,4,5")
        bad = _swap_line(bad, move, "MOVL C00012 V=0.0 PL=0")
        found = _lint_both(lint_jbi, bad, mh80)
        assert [m.split(":")[0] for m in found[:1]] == [f"line {position}"] and f"line {move}" in found[-1]


def test_ls_lint_runs_are_the_lines(make_program, lrmate):
    for joints in (False, True):
        text = next(iter(render_ls(make_program(lrmate, 40, seed=3), lrmate, joints=joints).values()))
        assert _lint_both(lint_ls, text, lrmate) == []
        move = _line_of(text, r" *\d+:[JL] ", 20)
        number = int(text.split("\n")[move - 1].split(":")[0])
        bad = _swap_line(text, move, f"{number:4d}:L P[2] 99999mm/sec CNT100    ;")
        bad = re.sub(r"(X =|J1=) *(-?\d+\.\d+)", r"\1 123456.0", bad, count=3)
        found = _lint_both(lint_ls, bad, lrmate)
        assert len(found) == 4 and any(f"line {move}:" in m for m in found)


def test_krl_lint_runs_are_the_lines(make_program, kr120):
    for joints in (False, True):
        files = _modules(make_program, kr120, joints)
        for text in files.values():
            assert _lint_both(lint_krl, text, kr120) == []
        name = get_emitter("src").program_names(files)[1]
        dat = re.sub(r"(\{X|\{A1) (-?\d+\.\d+)", r"\1 123456.0", files[f"{name}.dat"], count=2)
        src = re.sub(r"\$VEL\.CP=\S+", "$VEL.CP=9.0", files[name], count=1)
        assert len(_lint_both(lint_krl, dat, kr120)) == 2
        assert len(_lint_both(lint_krl, src, kr120)) == 1


def test_run_patterns_match_the_same_without_possessive_repeats(make_program, mh80, lrmate, kr120):
    """Python 3.10, and 3.11 before 3.11.5, compile the run patterns without their possessive
    repeats (:func:`run_pattern`): they must match the same runs."""
    from robopp.emit import krl as krl_module, ls as ls_module

    patterns = [jbi_module._PULSE_RUN, jbi_module._RECTAN_RUN, jbi_module._LINT_PULSE_RUN,
                jbi_module._LINT_RECTAN_RUN, ls_module._CART_RUN, ls_module._JOINT_RUN, ls_module._MN_RUN,
                ls_module._LINT_POS_RUN, krl_module._E6POS_RUN, krl_module._E6AXIS_RUN, krl_module._MOVE_RUN,
                krl_module._LINT_RUN]
    texts = [t for cartesian in (False, True) for t in _jobs(make_program, mh80, cartesian).values()]
    texts += [t for joints in (False, True) for t in _programs(make_program, lrmate, joints).values()]
    texts += [t for joints in (False, True) for t in _modules(make_program, kr120, joints).values()]
    for pattern in patterns:
        plain = re.compile(without_possessive(pattern.pattern))
        assert (plain.pattern != pattern.pattern) == (sys.version_info >= POSSESSIVE_REPEATS)   # or compiled it plain
        for text in texts:
            starts = [0] + [m.end() for m in re.finditer("\n", text)]
            assert [(s, m.end()) for s in starts if (m := pattern.match(text, s))] == \
                [(s, m.end()) for s in starts if (m := plain.match(text, s))]
