"""The toppra back-end: constraints on the piecewise-linear path, windows, failures."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
import toppra.algorithm as ta

from robopp.errors import TimingError
from robopp.timing import (TimingStatus, joint_acceleration, joint_path, joint_velocity,
                           parametrize, plot_timing, tcp_acceleration, tcp_speed, time_motion)
from robopp.timing._toppra import _reachability
from robopp.toolpath import MotionKind

from .conftest import line_joints


def wavy_joint_path(n=600):
    u = np.linspace(0.0, 1.0, n)
    q = np.column_stack([0.4 * np.sin(2 * np.pi * k * u + k) for k in range(1, 7)])
    p = np.column_stack((0.5 * np.cos(3 * u), 0.5 * np.sin(3 * u), 0.05 * np.sin(9 * u)))
    return joint_path(q, p, np.full(n - 1, 0.3))


LIMITS = SimpleNamespace(dq_max=np.full(6, 2.0), ddq_max=np.full(6, 6.0))
INFEASIBLE = SimpleNamespace(ddq_max=np.array([6.0, 6.0, -1.0, 6.0, 6.0, 6.0]))     # a negative limit


def constraints():
    return [joint_velocity(LIMITS), joint_acceleration(LIMITS), tcp_speed(2.0), tcp_acceleration(4.0)]


def duration(path, sd):
    return float(np.sum(2 * np.diff(path.s) / (sd[1:] + sd[:-1])))


def test_windows_stitch_to_the_single_window_optimum():
    path = wavy_joint_path()
    whole = parametrize(path, constraints(), segment="test", window=10_000)
    pieces = parametrize(path, constraints(), segment="test", window=100)
    assert whole[0] == pieces[0] == 0 and whole[-1] == pieces[-1] == 0
    assert duration(path, pieces) == pytest.approx(duration(path, whole), rel=2e-3)
    assert duration(path, pieces) >= duration(path, whole) * (1 - 1e-6)


def test_profile_respects_every_constraint():
    path = wavy_joint_path()
    sd = parametrize(path, constraints(), segment="test", window=150)
    x = sd ** 2
    u = np.diff(x) / (2 * np.diff(path.s))            # constant path acceleration per stage
    dq = np.maximum(np.abs(path.dq), np.abs(path.dq_back)) * sd[:, None]
    assert np.all(dq <= LIMITS.dq_max * (1 + 1e-6))
    tangent = 0.5 * (path.dq + path.dq_back)[:-1]
    corner = np.abs(tangent * u[:, None]) + np.abs(path.ddq[:-1]) * x[:-1, None]
    along = path.dq[:-1] * u[:, None]
    assert np.all(np.abs(corner) <= LIMITS.ddq_max * (1 + 1e-4))
    assert np.all(np.abs(along) <= LIMITS.ddq_max * (1 + 1e-4))
    tcp = np.linalg.norm(path.dp, axis=1) * sd
    assert np.all(tcp <= 0.3 * (1 + 1e-6))
    acc = 0.5 * (path.dp + path.dp_back)[:-1] * u[:, None] + path.ddp[:-1] * x[:-1, None]
    assert np.all(np.linalg.norm(acc, axis=1) <= 4.0 * (1 + 1e-4))
    assert np.any(np.abs(corner) > 0.9 * LIMITS.ddq_max)      # the limits do bind


def test_path_between_waypoints_is_linear_no_overshoot():
    path = wavy_joint_path(50)
    mid = 0.5 * (path.s[:-1] + path.s[1:])
    q_mid = path(mid)
    np.testing.assert_allclose(q_mid, 0.5 * (path.q[:-1] + path.q[1:]), atol=1e-12)
    np.testing.assert_allclose(path(mid, 1), path.dq[:-1])


def test_infeasible_limit_raises_timing_error_naming_it():
    path = wavy_joint_path(100)
    with pytest.raises(TimingError) as info:
        parametrize(path, [joint_velocity(LIMITS), joint_acceleration(INFEASIBLE)], segment="run 3")
    err = info.value
    assert err.segment == "run 3"
    assert err.status == TimingStatus.UNCONTROLLABLE.value
    assert "Joint acceleration limit" in err.detail and "Joint velocity" not in err.detail


@pytest.mark.parametrize("sd_start, limits", [(0.0, constraints), (0.2, constraints), (50.0, constraints),
                                              (0.0, lambda: [joint_velocity(LIMITS), joint_acceleration(INFEASIBLE)])],
                         ids=["from rest", "from a speed", "from too high a speed", "infeasible"])
def test_the_reachability_passes_give_toppras_profile_to_the_bit(sd_start, limits):
    part = wavy_joint_path(300).chunk(40, 260)
    algo = ta.TOPPRA(limits(), part, gridpoints=part.s, solver_wrapper="seidel")
    algo.compute_parameterization(sd_start / part.scale, 0.0)
    code, sd = _reachability(limits(), part, sd_start / part.scale)
    assert code == algo.problem_data.return_code
    if code == ta.ParameterizationReturnCode.Ok:
        assert np.array_equal(sd, algo.problem_data.sd_vec) and sd[1:-1].min() > 0
    else:
        assert code == ta.ParameterizationReturnCode.FailUncontrollable and sd is None


def test_plot_timing_writes_png(mh80, tmp_path):
    q = line_joints(mh80, np.radians([0, 20, -10, 0, -60, 0]), [1.0, 0.0, 0.0], 0.2, 41)
    kind = np.full(41, int(MotionKind.FEED))
    kind[0] = int(MotionKind.RAPID)
    timing = time_motion(mh80, q, kind, np.full(41, 0.1))
    out = tmp_path / "timing.png"
    fig = plot_timing(timing, out)
    assert out.stat().st_size > 1000
    assert len(fig.axes) == 2
    assert fig.axes[0].get_ylabel() == "TCP speed [mm/s]"


def test_chord_tcp_derivative_matches_the_jacobian_on_dense_points(mh80):
    # the TCP speed constraint uses the chord of each move; on dense CL points it is the
    # Jacobian's |J_v(q) q'(s)| to well below the 0.5 % replay tolerance
    from robopp.robot.kinematics import fk, jacobian

    q = line_joints(mh80, np.radians([0, 20, -10, 0, -60, 0]), [0.3, 1.0, -0.2], 0.3, 301)
    p = (fk(mh80.kinematics, q) @ mh80.T_flange_tcp)[:, :3, 3]
    path = joint_path(q, p, np.full(300, 0.1))
    J = jacobian(mh80.kinematics, q, tcp=mh80.T_flange_tcp[:3, 3])
    v_jac = np.linalg.norm(np.einsum("nij,nj->ni", J[:-1, :3], path.dq[:-1]), axis=1)
    np.testing.assert_allclose(v_jac, np.linalg.norm(path.dp[:-1], axis=1), rtol=1e-3)
