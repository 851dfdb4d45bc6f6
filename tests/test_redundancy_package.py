"""The robopp.redundancy package: its public names, functions of a readable length, the γ map's marks."""

from __future__ import annotations

import ast
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import robopp.placement
import robopp.redundancy
from robopp.limits import DEFAULT_LIMITS
from robopp.redundancy import plot_gamma_map, select_poses
from robopp.redundancy.plot import _EVENTS, _gamma_events
from robopp.robot.profile import load_profile
from robopp.toolpath import MotionKind, Operation, Toolpath

MAX_FUNCTION_LINES = 80


def test_public_names_stay_where_callers_import_them():
    names = {"OBJECTIVES", "PoseSelection", "select_poses", "path_optimum", "pose_table", "tcp_rotation",
             "feed_directions", "margin_incursions", "selection_summary", "plot_gamma_map", "MAX_GAMMA_STEP",
             "ROTATION_COST", "SMOOTHNESS"}
    assert names <= set(robopp.redundancy.__all__)
    for name in robopp.redundancy.__all__:
        assert getattr(robopp.redundancy, name) is not None


def _functions(path: Path):
    """(qualified name, length in lines) of every function and method in a source file."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    out = []

    def walk(node, prefix):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                name = f"{prefix}{child.name}"
                if not isinstance(child, ast.ClassDef):
                    out.append((name, child.end_lineno - child.lineno + 1))
                walk(child, name + ".")

    walk(tree, "")
    return out


def test_no_function_of_the_planner_is_over_80_lines():
    files = sorted(Path(robopp.redundancy.__file__).parent.glob("*.py")) + [Path(robopp.placement.__file__)]
    assert len(files) >= 8
    long = [f"{path.name}:{name} ({length} lines)" for path in files for name, length in _functions(path)
            if length > MAX_FUNCTION_LINES]
    assert not long, f"functions over {MAX_FUNCTION_LINES} lines: {', '.join(long)}"


def test_the_length_check_sees_a_long_function(tmp_path):
    lines = ["class A:", "    def f(self):"] + [f"        x{i} = {i}" for i in range(MAX_FUNCTION_LINES)]
    source = tmp_path / "long.py"
    source.write_text("\n".join(lines) + "\n", encoding="utf-8")
    assert dict(_functions(source))["A.f"] == MAX_FUNCTION_LINES + 1


# ----------------------------------------------------------------------------- the γ map's marks

def _line(n: int = 14) -> Toolpath:
    """A straight cut along Y in front of the MH80, a rapid at points 0 and 7 (workpiece frame, m)."""
    s = np.arange(n) * 2e-3
    p = np.stack([np.zeros(n), -0.05 + s, np.zeros(n)], axis=1)
    axis = np.tile([0.0, 0.0, 1.0], (n, 1))
    kind = np.full(n, MotionKind.FEED, dtype=np.int8)
    kind[[0, 7]] = MotionKind.RAPID
    feed = np.where(kind == MotionKind.FEED, 0.02, np.nan)
    return Toolpath(p, axis, kind, feed, np.arange(n) + 10, np.zeros(n, dtype=int), (Operation("LINE"),),
                    "line.cls")


@pytest.fixture(scope="module")
def marked():
    """A real plan of :func:`_line` with one of each abrupt change written into it."""
    tp = _line()
    sel = select_poses(load_profile("mh80"), tp)
    gamma = np.zeros(tp.n_points)
    gamma[3] = math.radians(30.0)               # in the cut: up at 3, down at 4
    gamma[7:] = math.radians(60.0)              # across the rapid to 7
    branch = sel.branch.copy()
    branch[7:] = branch[0] + 1                  # another IK branch from the rapid on
    q = sel.q.copy()
    q[10:, 5] += 2 * math.pi                    # J6 onto another turn at 10
    feed_dir = sel.feed_dir.copy()
    feed_dir[12] = [0.0, 0.0, 1.0]              # a plunge
    return tp, replace(sel, gamma=gamma, branch=branch, q=q, feed_dir=feed_dir)


def test_gamma_events_name_each_abrupt_change(marked):
    tp, sel = marked
    events = _gamma_events(sel, tp)
    assert {name: events[name].tolist() for name in events} == {
        "axial": [12], "cut_turn": [3, 4], "rapid_turn": [7], "branch": [7], "turn": [10]}


def test_gamma_map_legend_explains_every_mark(marked, tmp_path):
    tp, sel = marked
    fig = plot_gamma_map(sel, tp, tmp_path / "gamma.png")
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    for name, (label, _, _) in _EVENTS.items():
        count = {"cut_turn": 2}.get(name, 1)
        assert f"{label}: {count}" in labels
    assert any(label.startswith("chosen γ across a rapid") for label in labels)
    assert fig.axes[0].get_ylabel() == "γ about the tool axis [deg]"
    assert fig.axes[0].get_xlim() == (-0.5, tp.n_points - 0.5)


def test_gamma_map_of_a_plain_plan_lists_no_marks(marked):
    tp, _ = marked
    sel = select_poses(load_profile("mh80"), tp)
    fig = plot_gamma_map(sel, tp)
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert not any(label.startswith(_EVENTS[name][0]) for name in ("cut_turn", "rapid_turn", "branch", "turn")
                   for label in labels)


def test_planner_feed_stiffness_is_the_compliance_kernel():
    from robopp.redundancy.problem import _make_problem, _stiffness_index
    from robopp.robot.cell import jacobian_tcp
    from robopp.stiffness import cartesian_compliance, feed_stiffness_index

    profile = load_profile("mh80")
    tp = _line()
    prob = _make_problem(profile, tp, robopp.redundancy.feed_directions(tp), DEFAULT_LIMITS)
    q = np.random.default_rng(3).uniform(-1.5, 1.5, (50, 6))
    r = np.random.default_rng(4).normal(size=(50, 3))
    r /= np.linalg.norm(r, axis=1, keepdims=True)
    C = cartesian_compliance(jacobian_tcp(profile.kinematics, q, profile.T_flange_tcp), profile.stiffness)
    np.testing.assert_allclose(_stiffness_index(prob, q, r), feed_stiffness_index(C, r), rtol=1e-12)


def test_rapid_test_with_its_start_given_is_the_test_computing_it():
    """The DP's first rapid test passes the TCP at the start of the joint moves (computed once per start
    pose): the corridor's excess, sweep and dip are those of the test that computes it for each move."""
    from robopp.redundancy.dp import _MIDPOINT
    from robopp.redundancy.problem import _joint_move, _make_problem, _rapid_excess
    from robopp.robot.cell import tcp_positions

    profile = load_profile("mh80")
    tp = _line()
    prob = _make_problem(profile, tp, robopp.redundancy.feed_directions(tp), DEFAULT_LIMITS)
    rng = np.random.default_rng(5)
    starts = rng.uniform(-1.5, 1.5, (7, 6))
    q0 = starts[rng.integers(0, 7, 60)]                      # several moves from each start pose
    q0[:3] = 0.0
    q1 = q0 + rng.normal(0, 0.4, q0.shape)
    i = rng.integers(1, tp.n_points, 60)
    q_from, dq = _joint_move(prob, q0, q1)
    want = _rapid_excess(prob, i, q_from, dq, _MIDPOINT)
    got = _rapid_excess(prob, i, q_from, dq, _MIDPOINT, start=tcp_positions(profile.kinematics, q0, prob.T_ft))
    for g, w in zip(got, want):
        np.testing.assert_array_equal(g, w)
    assert (want[0] > 0).any() and (want[0] <= 0).any()      # moves both inside and outside their corridor
