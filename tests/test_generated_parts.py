"""Generated parts (issue 11, point 10): random reachable 5-axis parts in random cells, for every
packaged robot, through the real reader, ``robopp convert`` and ``robopp check``.

Each seed makes one part and one cell (``tests/partgen.py``; seed S uses robot
``ROBOTS[S % 3]``). It passes when convert exits 0 and ``check`` passes on the program, or
when convert exits 2 naming a point that has no feasible γ (and the generator agrees that
the point has no clear γ). A failure prints the seed, the robot, the message and the failing
check rows; reproduce it with::

    python benchmarks/bench_generated.py --seed S --robot R --cases 1 --keep DIR

The last tests check the generator itself: determinism, the variety the cases promise, and
that every CL point the reader makes of a part is reachable.
"""

from __future__ import annotations

import collections
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

import partgen  # noqa: E402

SEEDS = range(60)            # 20 cases per robot


@pytest.fixture(scope="module")
def cases():
    return {seed: partgen.make_case(seed) for seed in SEEDS}


@pytest.mark.parametrize("seed", SEEDS)
def test_generated_part_converts_and_checks(seed, tmp_path, cases):
    case = cases[seed]
    outcome = partgen.run_case(case, tmp_path)
    passed = outcome.passed
    assert passed, "\n" + outcome.report()


#: Cases of the 1,000-case benchmark that once failed, with what they exercise: a contour on the
#: R-2000iC whose J4/J6 the path winds past ±360° across its rapids (planned with the joints held
#: in one turn), LR Mate rapids whose joint move only stays on its line with the wrist turned
#: over for a stretch around it (robopp.rapids; 586 also has segments split near the wrist
#: singularity, which check matches to the CL points in order), a
#: corner that turns the tool in place (951, timed by its rotation), a --cartesian job whose
#: U axis passes 180° (5526: written in pulses instead, with a warning), CL points microns apart
#: around a rapid with a via point (1485: check matched them in order only with the written
#: rounding taken into account), and short moves planned with J4 near its speed limit whose pulses'
#: rounding shortens them (1428, 1493: slowed there and rendered again, with a warning), and a
#: stiffest branch that winds J4 past its range whichever way it is planned, the rapids left to
#: unwind it a whole turn (3140: planned on the other wrist branch instead), and a stiffest γ that
#: winds J4 past its range inside a move on every branch (7523: planned as min-rotation, with a
#: warning).
REGRESSIONS = [(758, "r2000ic165f"), (418, "lrmate200ic"), (586, "lrmate200ic"), (146, "r2000ic165f"),
               (951, "mh80"), (5526, "mh80"), (1485, "mh80"), (1428, "mh80"), (1493, "r2000ic165f"),
               (3140, "r2000ic165f"), (7523, "r2000ic165f")]


@pytest.mark.parametrize("seed, robot", REGRESSIONS)
def test_benchmark_cases_that_once_failed(seed, robot, tmp_path):
    outcome = partgen.run_case(partgen.make_case(seed, robot), tmp_path)
    assert outcome.passed, "\n" + outcome.report()


def test_a_stiffest_gamma_that_winds_a_joint_past_its_range_is_planned_as_min_rotation_with_a_warning():
    """Case 7523: every branch's stiffness plan winds J4 past [-360°, 360°] inside a move; min-rotation does not."""
    import warnings

    from robopp.front import robot_profile
    from robopp.pipeline import read_toolpath
    from robopp.redundancy import select_poses
    from robopp.robot.transforms import pose_from_xyzwpr

    case = partgen.make_case(7523, "r2000ic165f")
    profile = robot_profile(case.robot, frame=pose_from_xyzwpr(case.frame), tool=pose_from_xyzwpr(case.tool))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        toolpath = read_toolpath(case.text, source="part.cls")
        stiffness = select_poses(profile, toolpath, objective="stiffness")
        least = select_poses(profile, toolpath, objective="min-rotation")
    wound = [w for w in stiffness.warnings if "used min-rotation there" in w]
    assert len(wound) == 1 and "the stiffest γ winds J4 past its range" in wound[0], stiffness.warnings
    assert np.array_equal(stiffness.q, least.q)         # that stretch is the whole part: the min-rotation plan


# ----------------------------------------------------------------------------- the generator


def test_generator_is_deterministic():
    a, b = partgen.make_case(7), partgen.make_case(7)
    assert a.text == b.text and a.frame == b.frame and a.tool == b.tool and a.options == b.options
    assert partgen.make_case(8).text != a.text


def test_cases_cover_what_the_issue_asks_for(cases):
    cs = list(cases.values())
    robots = collections.Counter(c.robot for c in cs)
    assert set(robots) == set(partgen.ROBOTS) and min(robots.values()) >= 20
    features = collections.Counter(f for c in cs for f in c.features)
    for wanted in ("raster-zigzag", "raster-oneway", "tilted", "stepover", "circle-record", "lead-arc",
                   "lead-ramp", "plunge", "holes", "msys"):
        assert features[wanted] >= 2, (wanted, features)
    assert any(f.startswith("contour-") for f in features)
    assert sum(c.fmt == "gcode" for c in cs) >= 3
    assert sum(len(c.operations) > 1 for c in cs) >= 10
    assert max(len(c.operations) for c in cs) == 4
    assert min(c.feed_range[0] for c in cs) < 80 and max(c.feed_range[1] for c in cs) > 2500
    assert min(c.size_mm for c in cs) < 40 and max(c.size_mm for c in cs) > 250
    assert sum(c.frame is not None for c in cs) >= 40
    assert any(c.tool is not None for c in cs if c.robot != "mh80")
    assert max(c.n_points for c in cs) <= 1.25 * partgen.DEFAULT_MAX_POINTS + 40


@pytest.mark.parametrize("seed", [0, 1, 2, 3, 4, 5, 10, 11, 13, 16])
def test_every_read_point_is_reachable(seed, cases):
    """What the reader makes of the text (arcs expanded, MSYS applied) passes the generator's check."""
    from robopp.pipeline import read_toolpath

    case = cases[seed]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        toolpath = read_toolpath(case.text, source="part" + case.suffix)
    assert abs(toolpath.n_points - case.n_points) <= 2
    profile = partgen.cell_profile(case.robot, case.frame, case.tool)
    ok = partgen.feasibility(profile, toolpath.p, toolpath.axis, partgen.REACHABLE)
    assert ok.any(axis=(1, 2)).all(), np.flatnonzero(~ok.any(axis=(1, 2)))[:10]
