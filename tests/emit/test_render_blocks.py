"""The render's per-move numbers taken a block of points at a time (issue 17: the written speeds, chords
and clamps of a long program in bounded memory) give the texts of the whole program at once."""

from __future__ import annotations

import numpy as np
import pytest

import robopp.robot.cell as cell_module
from robopp.emit import get_emitter
from robopp.errors import ClampWarning
from robopp.program import RobotProgram
from robopp.robot.cell import tcp_poses
from robopp.robot.profile import load_profile
from robopp.robot.transforms import invert_transform
from robopp.toolpath import MotionKind

pytestmark = pytest.mark.filterwarnings("ignore::robopp.errors.UnverifiedValueWarning")


def _program(profile, n: int = 120, seed: int = 3) -> RobotProgram:
    """n points along a slow wave (small joint steps) at random feeds, some beyond the fastest a
    controller writes (clamped), some moves only turning the tool, a joint move every 17 points."""
    rng = np.random.default_rng(seed)
    centre = 0.5 * (np.asarray(profile.q_min) + np.asarray(profile.q_max))
    q = centre + 0.2 * np.sin(np.linspace(0.0, 3.0, n)[:, None] + np.arange(6))
    kind = np.where(np.arange(n) % 17 == 0, MotionKind.RAPID, MotionKind.FEED).astype(np.int8)
    speed = np.where(kind == MotionKind.FEED, rng.uniform(0.005, 0.4, n), rng.uniform(0.2, 1.0, n))
    speed[[5, 66]] = 50.0
    T = invert_transform(profile.T_base_workpiece) @ tcp_poses(profile.kinematics, q, profile.T_flange_tcp)
    T[41:44, :3, 3] = T[40, :3, 3]                          # moves that only turn the tool (timed by it)
    return RobotProgram("WAVE", q, T, kind, speed, np.arange(1, n + 1), T_flange_tcp=profile.T_flange_tcp)


@pytest.mark.parametrize("robot, suffix, options", [
    ("mh80", ".JBI", {}), ("mh80", ".JBI", {"cartesian": True}), ("lrmate200ic", ".LS", {}),
    ("lrmate200ic", ".LS", {"joints": True}), ("kr120r2500pro", ".src", {}), ("kr120r2500pro", ".src", {"joints": True})])
def test_a_program_rendered_in_blocks_of_points_is_the_program_rendered_at_once(monkeypatch, robot, suffix, options):
    profile = load_profile(robot)
    program = _program(profile)
    emitter = get_emitter(suffix)
    monkeypatch.setattr(cell_module, "POSITION_BLOCK", 10 ** 9)
    with pytest.warns(ClampWarning) as whole_warnings:
        whole = emitter.render(program, profile, max_points=50, **options)
    for block in (1, 2, 7, 64):
        monkeypatch.setattr(cell_module, "POSITION_BLOCK", block)
        with pytest.warns(ClampWarning) as blocks_warnings:
            assert emitter.render(program, profile, max_points=50, **options) == whole, f"blocks of {block}"
        assert [str(w.message) for w in blocks_warnings] == [str(w.message) for w in whole_warnings]
