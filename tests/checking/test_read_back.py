"""Reading a program back for the check (robopp.verify, robopp.checking.report): called programs
found beside the main one in any case, and the reading notes counted over whole arrays."""

from __future__ import annotations

import numpy as np
import pytest

from robopp.checking.report import ReadingNotes
from robopp.emit import render_jbi, write_program
from robopp.emit._common import ReadProgram
from robopp.errors import ParseError
from robopp.program import RobotProgram
from robopp.robot.cell import tcp_poses
from robopp.robot.profile import load_profile
from robopp.robot.transforms import invert_transform
from robopp.verify import read_program_files

pytestmark = pytest.mark.filterwarnings("ignore::robopp.errors.UnverifiedValueWarning")


def _program(profile, n: int) -> RobotProgram:
    rng = np.random.default_rng(7)
    q = rng.uniform(0.5 * profile.q_min, 0.5 * profile.q_max, (n, 6))
    T_user_tcp = invert_transform(profile.T_base_workpiece) @ tcp_poses(profile.kinematics, q, profile.T_flange_tcp)
    kind = np.where(np.arange(n) % 3 == 0, 0, 1).astype(np.int8)
    return RobotProgram(name="DOOR", q=q, T_user_tcp=T_user_tcp, kind=kind, speed=np.where(kind == 0, 0.5, 0.02),
                        source_line=np.arange(1, n + 1), T_flange_tcp=profile.T_flange_tcp, comments=())


def test_called_jobs_are_read_beside_the_main_job_in_any_case_and_a_missing_one_is_named(tmp_path):
    profile = load_profile("mh80")
    files = render_jbi(_program(profile, 12), profile, max_points=3)
    assert len(files) > 3                                  # a main job calling its parts
    main = write_program(files, tmp_path / "DOOR.JBI", profile)[0]
    reference = read_program_files(main, profile)
    part = next(p for p in tmp_path.iterdir() if p.name != main.name)
    part.rename(part.with_name(part.name.lower()))         # sub.jbi for CALL JOB:SUB
    (tmp_path / f"{part.stem}.LS").write_text("not a job\n")   # the same name, another format: not read
    motion = read_program_files(main, profile)
    assert [f.name for f in motion.files].count(part.name.lower()) == 1
    assert np.array_equal(motion.q, reference.q) and np.array_equal(motion.kind, reference.kind)
    part.with_name(part.name.lower()).unlink()
    with pytest.raises(ParseError, match=rf"DOOR\.JBI.*called program {part.stem}\.JBI not found beside it"):
        read_program_files(main, profile)


def _read(kinds, frames=None, tools=None) -> ReadProgram:
    n = len(kinds)
    return ReadProgram(name="FOREIGN", controller="yaskawa", kind=np.zeros(n, np.int8), speed=np.full(n, 0.5),
                       positions="mixed", pulses=None, joints=None, xyzwpr=None, config=None, user_frame=None,
                       tool=None, calls=(), comments=(), source="FOREIGN.JBI", point_positions=np.array(kinds),
                       frames=None if frames is None else np.array(frames),
                       tools=None if tools is None else np.array(tools), ignored=(("DOUT", 2),))


def test_reading_notes_count_the_position_kinds_and_name_the_frames_and_tools_of_all_files():
    profile = load_profile("mh80")
    reads = (_read(["pulse", "cartesian", "cartesian", "pulse"], frames=[-1, 2, 1, 3], tools=[0, 1, 1, 0]),
             _read(["cartesian", "joint"], frames=[-1, 5], tools=[2, 2]))
    tally = ReadingNotes()
    for read in reads:
        tally.add(read)
    notes = tally.notes(profile)
    assert "mixed positions: 3 cartesian, 1 joint, 2 pulse" in notes
    # user frames of the Cartesian positions only (3 and 5 belong to pulse and joint positions)
    assert "positions in robot frame, user frame 1, user frame 2, tool 0, tool 1, tool 2" in notes
    assert "instructions without motion, not checked: 4 × DOUT" in notes
