"""Splitting at rapids, part names that cannot collide, and a writer that keeps other programs' files."""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest
from hypothesis import assume, given, settings, strategies as st

from robopp.emit import get_emitter, render_jbi, render_ls, write_program
from robopp.emit._common import _cleaned, name_hash, page_names, split_points
from robopp.errors import EmitError, RobotppWarning
from robopp.toolpath import MotionKind
from robopp.verify import read_program_files

pytestmark = pytest.mark.filterwarnings("ignore::robopp.errors.UnverifiedValueWarning",
                                        "ignore::robopp.errors.ClampWarning")

RAPID, FEED = int(MotionKind.RAPID), int(MotionKind.FEED)


# ----------------------------------------------------------------------------- splitting

@settings(max_examples=200, deadline=None)
@given(kind=st.lists(st.sampled_from([RAPID, FEED, FEED, FEED]), min_size=1, max_size=60),
       max_points=st.integers(1, 15))
def test_split_covers_the_points_and_cuts_only_before_rapids_unless_a_cut_is_too_long(kind, max_points):
    kind = np.array(kind)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        parts = split_points(kind, max_points, np.arange(len(kind)) + 100)
    assert parts[0].start == 0 and parts[-1].stop == len(kind)
    assert all(a.stop == b.start for a, b in zip(parts, parts[1:]))
    assert all(1 <= len(p) <= max_points for p in parts)
    cut_starts = [0, *np.flatnonzero(kind[1:] == RAPID) + 1, len(kind)]
    longest_cut = max(np.diff(cut_starts))
    mid_cut = [p.start for p in parts[1:] if kind[p.start] != RAPID]
    messages = " ".join(str(w.message) for w in caught if issubclass(w.category, RobotppWarning))
    if longest_cut <= max_points:
        assert not mid_cut and not messages
    for start in mid_cut[:5]:
        assert f"point {start} (line {start + 100})" in messages
    # greedy packing: no part could have taken the next whole cut
    for part, following in zip(parts, parts[1:]):
        if kind[following.start] == RAPID:
            next_cut_end = next(c for c in cut_starts if c > following.start)
            assert next_cut_end - part.start > max_points


def test_split_lands_on_rapids_in_the_written_jobs(make_program, mh80):
    program = make_program(mh80, 30, seed=7)          # rapids every third point
    jobs = render_jbi(program, mh80, max_points=7)    # 2 cuts of 3 per part
    parts = list(jobs)[1:]
    assert len(parts) == 5
    for name in parts:
        first_move = next(line for line in jobs[name].splitlines() if line.startswith("MOV"))
        assert first_move.startswith("MOVJ C00000 ")


def test_a_cut_longer_than_a_program_is_split_inside_with_a_warning(make_program, lrmate):
    from dataclasses import replace

    program = make_program(lrmate, 12, seed=3)
    kind = np.array([RAPID] + [FEED] * 11, dtype=np.int8)
    speed = np.where(kind == RAPID, 0.5, 0.01)
    with pytest.warns(RobotppWarning, match=r"split inside the cut at point 5 \(line 6\), point 10 \(line 11\)"):
        programs = render_ls(replace(program, kind=kind, speed=speed), lrmate, max_points=5)
    assert len(programs) == 4


# ----------------------------------------------------------------------------- names

NAMES = st.text(alphabet="ABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_ -", min_size=1, max_size=20).filter(
    lambda s: s.strip(" _-")[:1].isalpha())


@settings(max_examples=200, deadline=None)
@given(name=NAMES, n=st.integers(2, 150), max_len=st.integers(5, 12))
def test_part_names_fit_the_controller_and_never_equal_the_main_name(name, n, max_len):
    if 1 + 2 + len(str(n)) > max_len:             # a letter, 2 hash characters and the number
        with pytest.raises(EmitError, match=f"no part names for {n} parts fit in {max_len} characters"):
            page_names(name, "fanuc", n, max_len=max_len)
        return
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        main, parts = page_names(name, "fanuc", n, max_len=max_len)
        assert (main, parts) == page_names(name, "fanuc", n, max_len=max_len)
    assert len(parts) == len(set(parts)) == n and main not in parts
    assert all(len(p) <= max_len and re.fullmatch(r"[A-Z][A-Z0-9_]*", p) for p in [main, *parts])


@settings(max_examples=200, deadline=None)
@given(a=NAMES, b=NAMES, n=st.integers(2, 30))
def test_two_names_never_share_a_part_name(a, b, n):
    full_a, full_b = _cleaned(a, "fanuc"), _cleaned(b, "fanuc")
    assume(full_a != full_b)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        parts_a = page_names(a, "fanuc", n, max_len=8)[1]
        parts_b = page_names(b, "fanuc", n, max_len=8)[1]
    if name_hash(full_a) != name_hash(full_b):    # else 1 in 46656: the writer catches it
        assert not set(parts_a) & set(parts_b)


# ----------------------------------------------------------------------------- writing

def _motion_matches(path, profile, program, tol):
    motion = read_program_files(path, profile)
    assert motion.q.shape == program.q.shape
    assert np.max(np.abs(motion.q - program.q)) < tol


@pytest.mark.parametrize("robot, suffix, render", [("mh80", ".jbi", render_jbi), ("lrmate", ".ls", render_ls)])
def test_two_long_names_in_one_folder_keep_their_own_motion(make_program, mh80, lrmate, tmp_path, robot,
                                                             suffix, render):
    """The issue's case: HUMMAN_A and HUMMAN_B in one folder keep their own parts; HUMMAN_A_LEFT, whose
    name is cut to the same 8 characters (one job on the controller), does not overwrite HUMMAN_A."""
    profile = {"mh80": mh80, "lrmate": lrmate}[robot]
    programs = [make_program(profile, 30, seed=s, name=name)
                for s, name in enumerate(("HUMMAN_A", "HUMMAN_B", "HUMMAN_A_LEFT"))]
    options = {"joints": True} if suffix == ".ls" else {}
    written = {}
    for program in programs[:2]:
        files = render(program, profile, max_points=10, **options)
        written[program.name] = write_program(files, tmp_path / f"{program.name.lower()}{suffix}", profile)
    names = [p.name.upper() for paths in written.values() for p in paths]
    assert len(names) == len(set(names)) == 2 * (1 + 4)          # 30 points in cuts of 3: parts of 9, 9, 9, 3
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")                           # the cut, said by the renderer
        left = render(programs[2], profile, max_points=10, **options)
    before = sorted(p.name for p in tmp_path.iterdir())
    with pytest.raises(EmitError, match=rf"HUMMAN_A{suffix.upper()} is program HUMMAN_A with other parts .*another "
                                        rf"program cut to the same name\); writing HUMMAN_A would overwrite it"):
        write_program(left, tmp_path / f"humman_a_left{suffix}", profile)
    assert sorted(p.name for p in tmp_path.iterdir()) == before
    tol = np.radians(0.5 / profile.pulses_per_degree.min()) + 1e-9 if suffix == ".jbi" else np.radians(1.1e-3)
    for program in programs[:2]:
        _motion_matches(written[program.name][0], profile, program, tol)


def test_a_part_of_another_program_is_not_overwritten_without_force(make_program, mh80, tmp_path):
    a = render_jbi(make_program(mh80, 9, seed=1, name="HUMMAN_A"), mh80, max_points=3)
    write_program(a, tmp_path / "humman_a.jbi", mh80)
    write_program(a, tmp_path / "humman_a.jbi", mh80)                  # a re-run is fine
    b = render_jbi(make_program(mh80, 9, seed=2, name="HUMMAN_B"), mh80, max_points=3)
    stolen = list(a)[2]                                                 # a hash collision, made
    b = {("HUMMAN_B" if name == "HUMMAN_B" else stolen if name == list(b)[2] else name): text
         for name, text in b.items()}
    before = sorted(p.name for p in tmp_path.iterdir())
    with pytest.raises(EmitError, match=rf"{stolen}.JBI is part 2/3 of program HUMMAN_A; writing HUMMAN_B would "
                                        rf"overwrite it \(--force to overwrite\)"):
        write_program(b, tmp_path / "humman_b.jbi", mh80)
    assert sorted(p.name for p in tmp_path.iterdir()) == before          # nothing written
    write_program(b, tmp_path / "humman_b.jbi", mh80, force=True)
    taken = get_emitter(".jbi").read((tmp_path / f"{stolen}.JBI").read_text())
    assert taken.comments[0] == "robopp part 2/3 of HUMMAN_B"


def test_another_main_program_at_a_part_path_is_not_overwritten(make_program, mh80, tmp_path):
    door = render_jbi(make_program(mh80, 9, name="DOOR"), mh80, max_points=3)
    part = list(door)[1]
    other = render_jbi(make_program(mh80, 2, name=part), mh80)          # a job that has a part's name
    write_program(other, tmp_path / f"{part}.JBI", mh80)
    with pytest.raises(EmitError, match=rf"{part}.JBI is program {part}; writing DOOR"):
        write_program(door, tmp_path / "door.jbi", mh80)
    (tmp_path / "door.jbi").write_text("not a job\n")
    with pytest.raises(EmitError, match="door.jbi is a file robopp does not read as a program"):
        write_program(render_jbi(make_program(mh80, 2, name="DOOR"), mh80), tmp_path / "door.jbi", mh80)


def test_a_long_main_name_is_marked_on_two_comment_lines(make_program, mh80, tmp_path):
    """A 24-character job name does not fit one 32-character comment with the mark."""
    from dataclasses import replace

    wide = replace(mh80, controller_settings={**mh80.controller_settings, "job_name_max": 24})
    name = "FRONT_DOOR_INNER_PANEL_L"
    jobs = render_jbi(make_program(mh80, 9, name=name), wide, max_points=3)
    part = get_emitter(".jbi").read(jobs[list(jobs)[2]])
    assert part.comments == ("robopp part 2/3 of", name)
    write_program(jobs, tmp_path / "door.jbi", wide)
    other = render_jbi(make_program(mh80, 9, name=name[:-1] + "R"), wide, max_points=3)
    other = {(name[:-1] + "R" if k == 0 else list(jobs)[2] if k == 2 else n): t
             for k, (n, t) in enumerate(other.items())}
    with pytest.raises(EmitError, match=f"is part 2/3 of program {name}; writing {name[:-1]}R would"):
        write_program(other, tmp_path / "door_r.jbi", wide)


def test_the_moves_read_back_across_the_files_are_those_of_the_whole_program(make_program, tmp_path):
    """The TCP chords and angles the check reads back file by file (for the replay) are those of
    all its joints at once, across the files' boundaries too."""
    from dataclasses import replace

    from robopp.robot.cell import tcp_poses
    from robopp.robot.profile import load_profile, with_cell
    from robopp.robot.transforms import invert_transform
    from robopp.timing._replay import tcp_chords_and_angles

    T_flange_tcp = np.eye(4)
    T_flange_tcp[2, 3] = 0.25                         # on the J6 axis: a J6 turn alone only turns the tool
    profile = with_cell(load_profile("mh80"), T_flange_tcp=T_flange_tcp)
    program = make_program(profile, 40, seed=8)
    q = program.q.copy()
    turns = np.arange(2, 40, 3)                       # feed moves (every third point is a rapid)
    q[turns] = q[turns - 1] + [0.0, 0.0, 0.0, 0.0, 0.0, 0.2]
    T_user_tcp = invert_transform(profile.T_base_workpiece) @ tcp_poses(profile.kinematics, q, T_flange_tcp)
    program = replace(program, q=q, T_user_tcp=T_user_tcp, T_flange_tcp=T_flange_tcp)
    write_program(render_jbi(program, profile, max_points=7), tmp_path / "DOOR.JBI", profile)
    motion = read_program_files(tmp_path / "DOOR.JBI", profile)
    assert len(motion.reads) > 5
    chord, angle = tcp_chords_and_angles(tcp_poses(profile.kinematics, motion.q, profile.T_flange_tcp))
    read_chord, read_angle = motion.tcp_moves
    angular = np.concatenate([r.angular_speed for r in motion.reads if r.n_points])
    by_angle = np.isfinite(angular)
    assert by_angle.sum() >= 5                        # VR= moves
    assert read_chord.tobytes() == chord.tobytes()
    assert read_angle[by_angle].tobytes() == angle[by_angle].tobytes() and not read_angle[~by_angle].any()


@settings(max_examples=300, deadline=None)
@given(keys=st.lists(st.integers(0, 12), max_size=25), wanted=st.lists(st.integers(0, 15), max_size=25),
       names=st.booleans())
def test_defined_rows_are_the_last_definition_of_each_position(keys, wanted, names):
    """The readers' table of positions: each wanted key's last row among the keys (-1: none), and the
    number of distinct keys, as a dictionary built in file order gives them (numbers or KRL names)."""
    from robopp.emit._common import defined_rows

    if names:
        keys, wanted = [f"XP{k}" for k in keys], [f"XP{k}" for k in wanted]
    table = {key: row for row, key in enumerate(keys)}
    rows, distinct = defined_rows(np.array(keys), np.array(wanted))
    assert rows.tolist() == [table.get(key, -1) for key in wanted] and rows.dtype == np.int64
    assert distinct == len(table)
