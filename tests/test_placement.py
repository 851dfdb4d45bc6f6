"""Placement (robopp.placement): the searched workpiece frame makes a part reachable and stiff."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robopp.errors import ReachError
from robopp.placement import frame_text, place
from robopp.redundancy import select_poses
from robopp.robot.profile import load_profile, with_cell
from robopp.robot.transforms import pose_from_xyzwpr
from robopp.toolpath import MotionKind, Operation, Toolpath


def pocket(offset_mm=(0.0, 0.0, 0.0), n=120) -> Toolpath:
    """A 60 x 40 mm rounded pocket contour, tool axis tilted 10°, ``offset_mm`` from the workpiece origin."""
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    p = np.stack([0.03 * np.cos(t), 0.02 * np.sin(t), np.full(n, -0.005)], axis=1) + np.asarray(offset_mm) * 1e-3
    axis = np.stack([np.full(n, math.sin(math.radians(10))), np.zeros(n), np.full(n, math.cos(math.radians(10)))],
                    axis=1)
    kind = np.full(n, MotionKind.FEED, dtype=np.int8)
    kind[0] = MotionKind.RAPID
    feed = np.where(kind == MotionKind.FEED, 0.01, np.nan)
    return Toolpath(p, axis, kind, feed, np.arange(n) + 10, np.zeros(n, dtype=int), (Operation("POCKET"),),
                    "pocket.cls")


@pytest.fixture(scope="module")
def lrmate():
    return load_profile("lrmate200ic")


def test_a_part_out_of_reach_is_placed_where_every_point_is_reachable(lrmate):
    tp = pocket((700.0, 0.0, 0.0))
    with pytest.raises(ReachError, match="beyond the reach"):
        select_poses(lrmate, tp)
    found = place(lrmate, tp)
    best = found.best[0]
    sel = select_poses(with_cell(lrmate, T_base_workpiece=best.T_base_workpiece), tp)
    assert sel.H[tp.kind == MotionKind.FEED].mean() == pytest.approx(best.H_mean, rel=1e-9)   # feed points
    assert best.reach_margin > 0 and best.planned and best.cycle_time > 0
    # the candidates are sorted by the objective and the frame text reads back as the same frame, bit for bit
    assert [p.H_mean for p in found.best] == sorted((p.H_mean for p in found.best), reverse=True)
    for p in found.best:
        assert np.array_equal(pose_from_xyzwpr([float(v) for v in frame_text(p.T_base_workpiece).split(",")]),
                              p.T_base_workpiece)
    # the grid shows a clear region, and the part stays above the robot's foot
    assert found.clear.max() == 1.0
    p = tp.p @ best.T_base_workpiece[:3, :3].T + best.T_base_workpiece[:3, 3]
    assert p[:, 2].min() >= -lrmate.chain.T_base_link_base[2, 3] - 1e-9


def test_placement_is_not_less_stiff_than_the_cell_it_starts_from(lrmate):
    tp = pocket()
    own = select_poses(lrmate, tp)
    found = place(lrmate, tp, objective="stiffness")
    assert found.best[0].H_mean >= own.H[tp.kind == MotionKind.FEED].mean() * (1 - 1e-12)


def test_stiffness_min_placement_maximises_the_weakest_point(lrmate):
    tp = pocket()
    found = place(lrmate, tp, objective="stiffness-min", n_best=2)
    assert [p.H_min for p in found.best] == sorted((p.H_min for p in found.best), reverse=True)
    own = select_poses(lrmate, tp, objective="stiffness-min")
    assert found.best[0].H_min >= own.H[tp.kind == MotionKind.FEED].min() * (1 - 1e-12)


def test_a_part_no_frame_can_hold_is_refused_with_a_reason(lrmate):
    tp = pocket()
    big = Toolpath(tp.p * 40.0, tp.axis, tp.kind, tp.feed, tp.source_line, tp.operation, tp.operations, tp.source)
    with pytest.raises(ReachError, match="no workpiece frame found"):
        place(lrmate, big)


def test_a_frame_is_printed_to_the_decimals_it_has():
    from robopp.placement import numbers_text

    assert numbers_text([611.1000000000001, -0.0, -1e-13, 1500.25, -67.5, 0.1234567]) == \
        "611.1,0.0,0.0,1500.25,-67.5,0.123457"
