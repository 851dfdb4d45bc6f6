"""The render's and the check's per-move numbers taken in bounded blocks (issue 17): the TCP positions,
chords and angles of a program's joints, the replay's joint steps and the check of a program read back
block by block are, bit for bit, those of whole arrays at once."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import robopp.robot.cell as cell_module
import robopp.timing._replay as replay_module
from robopp.checking.report import MAX_LISTED
from robopp.errors import RobotppWarning
from robopp.limits import DEFAULT_LIMITS
from robopp.robot.cell import tcp_poses, tcp_positions
from robopp.robot.chain import ChainKinematics
from robopp.robot.profile import load_profile
from robopp.timing import replay_speeds
from robopp.timing._replay import tcp_chords_and_angles, tcp_moves
from robopp.toolpath import MotionKind

from toolpaths import random_joint_motion

pytestmark = pytest.mark.filterwarnings("ignore::robopp.errors.UnverifiedValueWarning")


def _bits(*arrays) -> list[bytes]:
    return [np.ascontiguousarray(a).tobytes() for a in arrays]


def _mh80_motion(chain: bool):
    """The MH80 (its OPW kinematics, or its URDF chain) and 53 random joint positions [rad]."""
    profile = load_profile("mh80")
    if chain:
        profile = replace(profile, kinematics=ChainKinematics(profile.chain))
    return profile, random_joint_motion(profile, 53, 1, 0.3)[0]


@pytest.mark.parametrize("chain", [False, True])
def test_tcp_moves_in_blocks_are_those_of_all_the_poses_at_once(monkeypatch, chain):
    profile, q = _mh80_motion(chain)
    whole = tcp_chords_and_angles(tcp_poses(profile.kinematics, q, profile.T_flange_tcp))
    for block in (1, 2, 7, 52, 53, 4096):
        monkeypatch.setattr(replay_module, "POSE_BLOCK", block)
        assert _bits(*tcp_moves(profile.kinematics, q, profile.T_flange_tcp)) == _bits(*whole), f"blocks of {block}"
    chord, angle = tcp_moves(profile.kinematics, q, profile.T_flange_tcp, angles=False)
    assert _bits(chord) == _bits(whole[0]) and angle is None


@pytest.mark.parametrize("chain", [False, True])
def test_tcp_positions_in_blocks_are_those_of_all_the_poses_at_once(monkeypatch, chain):
    profile, q = _mh80_motion(chain)
    tools = np.broadcast_to(profile.T_flange_tcp, (len(q), 4, 4)).copy()
    tools[::2, :3, 3] += 0.05                                       # a tool per configuration too
    for T_flange_tcp in (profile.T_flange_tcp, tools):
        whole = tcp_poses(profile.kinematics, q, T_flange_tcp)[:, :3, 3]
        for block in (1, 2, 7, 52, 53, 4096):
            monkeypatch.setattr(cell_module, "POSITION_BLOCK", block)
            got = tcp_positions(profile.kinematics, q, T_flange_tcp)
            assert got.flags.c_contiguous and _bits(got) == _bits(whole), f"blocks of {block}"


def test_the_angles_asked_for_alone_are_those_of_all_moves():
    profile = load_profile("mh80")
    q, _ = random_joint_motion(profile, 40, 2, 0.3)
    T = tcp_poses(profile.kinematics, q, profile.T_flange_tcp)
    turns = np.random.default_rng(3).random(40) < 0.3
    chord, angle = tcp_chords_and_angles(T)
    some_chord, some_angle = tcp_chords_and_angles(T, turns)
    turns[0] = False
    assert _bits(some_chord) == _bits(chord)
    assert _bits(some_angle[turns]) == _bits(angle[turns]) and not some_angle[~turns].any()


def test_replay_in_blocks_is_the_replay_of_whole_arrays(monkeypatch):
    profile = load_profile("mh80")
    q, kind = random_joint_motion(profile, 61, 4, 0.3)
    rng = np.random.default_rng(5)
    speed = np.where(kind == MotionKind.FEED, rng.uniform(0.01, 0.5, 61), rng.uniform(0.1, 1.0, 61))
    angular = np.where(rng.random(61) < 0.2, 0.3, np.nan)
    whole = replay_speeds(profile, q, kind, speed, angular_speed=angular)
    monkeypatch.setattr(replay_module, "POSE_BLOCK", 4)
    blocks = replay_speeds(profile, q, kind, speed, angular_speed=angular)
    given = replay_speeds(profile, q, kind, speed, angular_speed=angular,
                          tcp=tcp_chords_and_angles(tcp_poses(profile.kinematics, q, profile.T_flange_tcp)))
    for replay in (blocks, given):
        assert replay.cycle_time == whole.cycle_time
        assert _bits(replay.segment_time, replay.joint_ratio, replay.worst_joint, replay.tcp_speed, replay.chord) == \
            _bits(whole.segment_time, whole.joint_ratio, whole.worst_joint, whole.tcp_speed, whole.chord)


def _random_program(profile, n: int, seed: int):
    """A program of n random joint positions (30 % joint moves) at random speeds, and CL points near its
    TCP poses (some off by more than the deviation limit, some feeds below the written speed)."""
    from robopp.program import RobotProgram
    from robopp.robot.transforms import invert_transform
    from robopp.toolpath import Toolpath

    q, kind = random_joint_motion(profile, n, seed, 0.3)
    rng = np.random.default_rng(seed)
    speed = np.where(kind == MotionKind.FEED, rng.uniform(0.01, 0.5, n), rng.uniform(0.2, 1.0, n))
    T = invert_transform(profile.T_base_workpiece) @ tcp_poses(profile.kinematics, q, profile.T_flange_tcp)
    program = RobotProgram("RANDOM", q, T, kind, speed, np.arange(1, n + 1), T_flange_tcp=profile.T_flange_tcp)
    off = rng.random(n) < 0.2
    p = T[:, :3, 3] + np.where(off[:, None], 1e-4, 1e-7) * rng.standard_normal((n, 3))
    feed = np.where(kind == MotionKind.FEED, speed * rng.uniform(0.99, 1.2, n), np.nan)
    toolpath = Toolpath(p, -T[:, :3, 2], kind, feed, np.arange(1, n + 1), np.zeros(n, int), source="random.cls")
    return program, toolpath


def _arrays(result) -> list[bytes]:
    sweeps = [getattr(result.sweeps, name) for name in type(result.sweeps).__slots__]
    return _bits(result.q, result.kind, result.margin, result.wrist, result.elbow, result.position_error,
                 result.axis_error, result.position_tol, result.angle_tol, result.speed_ratio, result.tcp_speed,
                 result.cl_feed, *sweeps)


@pytest.mark.parametrize("robot, suffix, options", [("mh80", ".JBI", {}), ("lrmate200ic", ".LS", {"joints": True}),
                                                    ("kr120r2500pro", ".src", {"joints": True})])
def test_the_check_in_blocks_is_the_check_of_the_whole_program(tmp_path, monkeypatch, robot, suffix, options):
    """A program of some 25 files read and checked a few points at a time (blocks of whole files) gives the
    rows, notes, cycle time and arrays of the program in one block, bit for bit; also matched to a
    toolpath of other points (as a whole, read again) and without one; the summary is the result's."""
    from robopp.checking import check_program, check_program_summary
    from robopp.emit import get_emitter, write_program

    profile = load_profile(robot)
    program, toolpath = _random_program(profile, 300, 7)
    with pytest.warns(RobotppWarning, match="split inside the cut"):
        files = get_emitter(suffix).render(program, profile, max_points=13, **options)
    main = write_program(files, tmp_path / f"RANDOM{suffix}", profile)[0]
    tight = replace(DEFAULT_LIMITS, max_joint_step=np.radians(0.5), speed_ratio=0.5, sweep_limit=1e-3,
                    singularity_floor=np.radians(30.0), wrist_margin=np.radians(45.0))
    others = toolpath.subset(np.arange(0, 300, 3))
    for cl in (toolpath, others, None):
        monkeypatch.setattr(cell_module, "POSITION_BLOCK", 10 ** 9)
        whole = check_program(main, profile, toolpath=cl, limits=tight)
        assert len(whole.files) > 20 and max(len(r.messages) for r in whole.rows) == MAX_LISTED
        for block in (1, 5, 40):
            monkeypatch.setattr(cell_module, "POSITION_BLOCK", block)
            blocks = check_program(main, profile, toolpath=cl, limits=tight)
            assert (blocks.rows, blocks.notes, blocks.cycle_time) == (whole.rows, whole.notes, whole.cycle_time)
            assert _arrays(blocks) == _arrays(whole) if cl is not None else _bits(blocks.q) == _bits(whole.q)
            summary = check_program_summary(main, profile, toolpath=cl, limits=tight)
            assert (summary.rows, summary.notes, summary.cycle_time, summary.n_points, summary.files,
                    summary.positions) == (whole.rows, whole.notes, whole.cycle_time, 300, whole.files, whole.positions)


@pytest.mark.filterwarnings("ignore:a cut is longer than the 13 positions:robopp.errors.RobotppWarning")
def test_a_last_point_alone_is_checked_with_the_block_before(tmp_path, monkeypatch):
    """Programs whose last file holds one point: no block is that point alone (numpy rounds the deviation
    limits of a single row otherwise), and the check in blocks is the check at once."""
    from robopp.checking import check_program
    from robopp.emit import cell_frames, get_emitter, write_program
    from robopp.verify import motion_blocks, program_reads

    profile = load_profile("mh80")
    for seed in range(20):
        program, toolpath = _random_program(profile, 27, seed)
        files = get_emitter(".JBI").render(program, profile, max_points=13)
        main = write_program(files, tmp_path / f"S{seed}" / "RANDOM.JBI", profile)[0]
        monkeypatch.setattr(cell_module, "POSITION_BLOCK", 10 ** 9)
        whole = check_program(main, profile, toolpath=toolpath)
        monkeypatch.setattr(cell_module, "POSITION_BLOCK", 26)
        blocks = [b.n_points for b in motion_blocks(program_reads(main, profile), profile, cell_frames(profile))]
        assert sum(blocks) == 27 and 1 not in blocks
        blocked = check_program(main, profile, toolpath=toolpath)
        assert blocked.rows == whole.rows and _arrays(blocked) == _arrays(whole), f"seed {seed}"
