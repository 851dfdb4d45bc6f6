"""OPW kinematics against the ROS-Industrial xacros, pinocchio and finite differences."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from robopp.robot.kinematics import (
    N_BRANCHES, branch_of, elbow_singularity_measure, fk, ik, jacobian, near_elbow_singularity,
    near_wrist_singularity, shoulder_singularity_distance, turn_remainder, within_limits,
    wrap_angle, wrap_to_reference, wrist_singularity_measure)
from robopp.robot.profile import load_profile

from xacro_reader import SHARED_URDF, XACRO_OF, fk_base_tool0, read_joints, revolute

ROBOTS = ["mh80", "lrmate200ic", "r2000ic165f", "kr120r2500pro"]


def _angle_diff(a, b):
    return np.abs((a - b + np.pi) % (2 * np.pi) - np.pi)


@pytest.fixture(scope="module", params=ROBOTS)
def profile(request):
    return load_profile(request.param)


@pytest.fixture(scope="module")
def xacro_joints(profile):
    path = SHARED_URDF / XACRO_OF[profile.name]
    if not path.is_file():
        pytest.skip(f"{path} not available")
    return read_joints(path)


def test_fk_matches_xacro_chain(profile, xacro_joints):
    rng = np.random.default_rng(1)
    q = rng.uniform(profile.q_min, profile.q_max, (200, 6))
    T = fk(profile.kinematics, q)
    ref = np.array([fk_base_tool0(xacro_joints, qi) for qi in q])
    assert np.abs(T[:, :3, 3] - ref[:, :3, 3]).max() < 1e-9
    assert np.abs(T[:, :3, :3] - ref[:, :3, :3]).max() < 1e-9


def test_limits_match_xacro(profile, xacro_joints):
    joints = revolute(xacro_joints)
    lower = np.array([j["lower"] for j in joints])
    upper = np.array([j["upper"] for j in joints])
    velocity = np.array([j["velocity"] for j in joints])
    if profile.name == "mh80":
        assert velocity[4] == 230.0          # the xacro's units bug (SOURCES.md) ...
        velocity[4] = np.radians(230.0)      # ... the profile carries the intended 230 deg/s
    # Fanuc xacros round radians to 4 decimals; the profiles hold whole degrees.
    np.testing.assert_allclose(profile.q_min, lower, atol=1e-4, rtol=0)
    np.testing.assert_allclose(profile.q_max, upper, atol=1e-4, rtol=0)
    np.testing.assert_allclose(profile.dq_max, velocity, atol=1e-4, rtol=0)


def test_chain_matches_xacro(profile, xacro_joints):
    joints = revolute(xacro_joints)
    np.testing.assert_allclose(profile.chain.joint_origin, [j["T"][:3, 3] for j in joints], atol=1e-12)
    np.testing.assert_allclose(profile.chain.joint_axis, [j["axis"] for j in joints], atol=1e-12)


def test_fk_single_and_stack_agree(profile):
    q = np.array([0.1, 0.2, -0.3, 0.4, -0.5, 0.6])
    np.testing.assert_array_equal(fk(profile.kinematics, q), fk(profile.kinematics, q[None])[0])


def test_ik_round_trip_10000_poses(profile):
    kin = profile.kinematics
    rng = np.random.default_rng(7)
    q = rng.uniform(profile.q_min, profile.q_max, (10_000, 6))
    T = fk(kin, q)
    Q, ok = ik(kin, T)
    assert Q.shape == (10_000, N_BRANCHES, 6) and ok.shape == (10_000, N_BRANCHES)
    assert np.all(np.isnan(Q[~ok])) and not np.any(np.isnan(Q[ok]))
    assert np.all((Q[ok] >= -np.pi) & (Q[ok] <= np.pi))
    T_branches = fk(kin, Q[ok])
    T_ref = np.broadcast_to(T[:, None], Q.shape[:2] + (4, 4))[ok]
    pos_err = np.abs(T_branches[:, :3, 3] - T_ref[:, :3, 3]).max()
    rot_err = np.abs(T_branches[:, :3, :3] - T_ref[:, :3, :3]).max()
    assert pos_err < 1e-9 and rot_err < 1e-9, (pos_err, rot_err)
    # The configuration we started from is one of the branches (modulo 2 pi) ...
    dist = np.where(ok, _angle_diff(Q, q[:, None]).max(axis=2), np.inf)
    found = dist.min(axis=1)
    assert found.max() < 1e-8, found.max()
    # ... the one branch_of names, and every returned branch has its own index.
    np.testing.assert_array_equal(dist.argmin(axis=1), branch_of(kin, q))
    index = np.broadcast_to(np.arange(N_BRANCHES), ok.shape)
    np.testing.assert_array_equal(branch_of(kin, Q[ok]), index[ok])


@pytest.mark.parametrize("wanted", [[0, 1, 2, 3], [4, 5, 6, 7], [0], [3], [6], [1, 4], [2, 3, 5]])
def test_ik_of_some_branches_is_those_branches_of_all_eight(profile, wanted):
    """Asking for some branches solves their arms (both wrists each) bit for bit as asking for all
    eight; the other arms' branches come back NaN and not ok."""
    kin = profile.kinematics
    rng = np.random.default_rng(8)
    q = rng.uniform(profile.q_min, profile.q_max, (2_000, 6))
    q[::5, 4] = 0.0                                            # wrist singular: the flip branches coincide
    T = fk(kin, q)
    T[::7, :3, 3] *= 3.0                                       # some out of reach
    Q, ok = ik(kin, T)
    Qs, oks = ik(kin, T, branches=wanted)
    mine = sorted({2 * (b // 2) + w for b in wanted for w in (0, 1)})
    other = [b for b in range(8) if b not in mine]
    np.testing.assert_array_equal(Qs[:, mine], Q[:, mine])              # bit for bit, NaN where unreachable
    np.testing.assert_array_equal(oks[:, mine], ok[:, mine])
    assert np.isnan(Qs[:, other]).all() and not oks[:, other].any()


def test_ik_single_pose_and_unreachable(profile):
    kin = profile.kinematics
    q = np.array([0.3, 0.1, 0.2, -0.4, 0.8, 1.0])
    Q, ok = ik(kin, fk(kin, q))
    assert Q.shape == (8, 6) and ok.shape == (8,) and ok[branch_of(kin, q)]
    far = np.eye(4)
    far[0, 3] = 10.0 * (kin.c2 + kin.c3)
    Q, ok = ik(kin, far)
    assert not ok.any() and np.isnan(Q).all()


def test_elbow_up_is_geometric(profile):
    """Branch bit 1 = 0 puts the elbow above the J2 -> wrist-centre line (wrist to the right)."""
    kin = profile.kinematics
    rng = np.random.default_rng(3)
    q = rng.uniform(profile.q_min, profile.q_max, (2000, 6))
    th = kin.theta_from_q(q)
    u = np.stack([np.cos(th[:, 0]), np.sin(th[:, 0]), np.zeros(len(q))], axis=1)
    p2 = kin.a1 * u + kin.c1 * np.array([0, 0, 1.0])
    elbow = p2 + kin.c2 * (np.sin(th[:, 1])[:, None] * u + np.cos(th[:, 1])[:, None] * np.array([0, 0, 1.0]))
    T = fk(kin, q)
    wrist = T[:, :3, 3] - kin.c4 * T[:, :3, 2]
    # in-plane coordinates, r axis pointing from J1 towards the wrist centre
    r_dir = np.sign(np.einsum("ij,ij->i", wrist, u))[:, None] * u
    d = np.stack([np.einsum("ij,ij->i", wrist - p2, r_dir), wrist[:, 2] - p2[:, 2]], axis=1)
    e = np.stack([np.einsum("ij,ij->i", elbow - p2, r_dir), elbow[:, 2] - p2[:, 2]], axis=1)
    above = d[:, 0] * e[:, 1] - d[:, 1] * e[:, 0] > 0
    elbow_bit = (branch_of(kin, q) // 2) % 2
    np.testing.assert_array_equal(elbow_bit == 0, above)


def test_jacobian_matches_pinocchio(profile):
    pin = pytest.importorskip("pinocchio")
    from robopp.robot.pinocchio_model import build_model

    model, data = build_model(profile)
    frame = model.getFrameId("tcp")
    tcp = profile.T_flange_tcp[:3, 3]
    rng = np.random.default_rng(11)
    q = rng.uniform(profile.q_min, profile.q_max, (100, 6))
    J = jacobian(profile.kinematics, q, tcp)
    T = fk(profile.kinematics, q) @ profile.T_flange_tcp
    for qi, Ji, Ti in zip(q, J, T):
        pin.computeJointJacobians(model, data, qi)
        pin.updateFramePlacements(model, data)
        np.testing.assert_allclose(pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED),
                                   Ji, atol=1e-12, rtol=0)
        np.testing.assert_allclose(data.oMf[frame].homogeneous, Ti, atol=1e-12, rtol=0)


def test_jacobian_matches_finite_differences(profile):
    kin = profile.kinematics
    tcp = np.array([0.03, -0.02, 0.25])
    rng = np.random.default_rng(5)
    q = rng.uniform(profile.q_min, profile.q_max, (50, 6))
    J = jacobian(kin, q, tcp)
    h = 1e-6
    T_tcp = np.eye(4)
    T_tcp[:3, 3] = tcp
    for k in range(6):
        dq = np.zeros(6)
        dq[k] = h
        Tp, Tm = fk(kin, q + dq) @ T_tcp, fk(kin, q - dq) @ T_tcp
        v = (Tp[:, :3, 3] - Tm[:, :3, 3]) / (2 * h)
        W = (Tp[:, :3, :3] - Tm[:, :3, :3]) / (2 * h) @ np.swapaxes(fk(kin, q)[:, :3, :3], 1, 2)
        w = np.stack([W[:, 2, 1], W[:, 0, 2], W[:, 1, 0]], axis=1)
        np.testing.assert_allclose(J[:, :3, k], v, atol=1e-8, rtol=0)
        np.testing.assert_allclose(J[:, 3:, k], w, atol=1e-8, rtol=0)
    np.testing.assert_array_equal(jacobian(kin, q[0], tcp), J[0])
    np.testing.assert_allclose(jacobian(kin, q)[:, 3:], J[:, 3:], atol=0)


def test_singularity_measures(profile):
    kin = profile.kinematics
    q = np.array([0.2, 0.3, -0.2, 0.5, 0.6, -0.4])
    assert not near_wrist_singularity(kin, q) and not near_elbow_singularity(kin, q)
    wrist = q.copy()
    wrist[4] = 0.01
    assert near_wrist_singularity(kin, wrist) and wrist_singularity_measure(kin, wrist) == pytest.approx(np.sin(0.01))
    assert not near_wrist_singularity(kin, wrist, tol=0.005)
    elbow = q.copy()   # theta3 = -atan2(a2, c3): J2, J3 and the wrist centre in a line
    elbow[2] = kin.q_from_theta(np.array([0, 0, -np.arctan2(kin.a2, kin.c3), 0, 0, 0]))[2]
    assert elbow_singularity_measure(kin, elbow) < 1e-12 and near_elbow_singularity(kin, elbow)
    # Both are real singularities: the 6x6 Jacobian loses rank there.
    for qs in (wrist, elbow):
        s = np.linalg.svd(jacobian(kin, qs, profile.T_flange_tcp[:3, 3]), compute_uv=False)
        s_ok = np.linalg.svd(jacobian(kin, q, profile.T_flange_tcp[:3, 3]), compute_uv=False)
        assert s[-1] < 0.05 * s_ok[-1]
    shoulder = kin.q_from_theta(np.array([0.3, 0, 0, 0, 0, 0]))  # arm straight up (a1 != 0 offsets it)
    assert shoulder_singularity_distance(kin, shoulder) == pytest.approx(abs(kin.a1 + kin.a2), abs=1e-12)


def test_within_limits_and_margin(profile):
    mid = (profile.q_min + profile.q_max) / 2
    edge = mid.copy()
    edge[1] = profile.q_max[1] - 0.01
    out = mid.copy()
    out[5] = profile.q_min[5] - 1e-9
    np.testing.assert_array_equal(within_limits(profile, np.stack([mid, edge, out])), [True, True, False])
    np.testing.assert_array_equal(within_limits(profile, np.stack([mid, edge]), margin=0.02), [True, False])
    assert not within_limits(profile, np.full(6, np.nan))


def test_wrap_to_reference():
    q_min = np.radians([-180, -90, -170, -360, -125, -360])
    q_max = np.radians([180, 135, 251, 360, 125, 360])
    q = np.radians([[170, 0, -160, -170, 0, 10]])
    ref = np.radians([[-170, 0, 100, 170, 0, 700]])
    out = np.degrees(wrap_to_reference(q, ref, q_min, q_max))
    # J1 has no equivalent of 170 near -170 inside +-180; J3 -160 -> 200 (inside 251);
    # J4 -170 -> 190; J6 10 -> 370 would be outside, the best inside is 10.
    np.testing.assert_allclose(out, [[170, 0, 200, 190, 0, 10]], atol=1e-9)
    np.testing.assert_allclose(np.degrees(wrap_to_reference(q, ref)), [[-190, 0, 200, 190, 0, 730]], atol=1e-9)


_ANGLES = st.floats(allow_nan=True, allow_infinity=True, width=64) | st.sampled_from(
    [k * np.pi for k in range(-9, 10)] + [np.nextafter(k * np.pi, d) for k in range(-9, 10) for d in (-np.inf, np.inf)]
    + [0.0, -0.0, 5e-324, -5e-324])


@given(st.lists(_ANGLES, min_size=1, max_size=40))
def test_wrap_angle_is_the_modulo_formula_to_the_bit(values):
    """wrap_angle (fmod and Python's sign rule) gives exactly (a + pi) % (2 pi) - pi, on arrays, in
    place and on a single value, and turn_remainder exactly a % (2 pi), including multiples of pi,
    their neighbours, zeros and non-finite values."""
    a = np.array(values)
    with np.errstate(invalid="ignore"):
        want = (a + np.pi) % (2.0 * np.pi) - np.pi
        got, in_place = wrap_angle(a), a.copy()
        wrap_angle(in_place, out=in_place)
        single = wrap_angle(float(a[0]))
    np.testing.assert_array_equal(got.view(np.int64), want.view(np.int64))
    np.testing.assert_array_equal(in_place.view(np.int64), want.view(np.int64))
    assert np.float64(single).view(np.int64) == want[:1].view(np.int64)[0]
    with np.errstate(invalid="ignore"):
        np.testing.assert_array_equal(turn_remainder(a).view(np.int64), np.mod(a, 2.0 * np.pi).view(np.int64))
