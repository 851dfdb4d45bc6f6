"""The pose-selection problem: TCP frames, the cell in the robot base frame, and the evaluation of
CL points × γ × IK branches (IK, hard limits, margin cost, feed-direction stiffness H) and of the
joint moves of rapids against their corridor.

Frames (docs/architecture.md, Frames): ``z = -axis`` of the CL point; at γ = 0 the TCP x axis is
the workpiece X axis projected onto the plane normal to z (the Y axis where X is within 8° of
z); γ turns x and y about z. Lengths in metres, angles in radians, H in N/m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from robopp.forking import TwoHalves
from robopp.limits import RAPID_SAMPLES, RAPID_SLACK, Limits, margin_cost, rapid_corridor, step_bound
from robopp.robot.cell import jacobian_tcp, point_blocks, tcp_positions
from robopp.robot.kinematics import (REACH_TOL, OPWParameters, _arm_solutions, _joint_from_theta, _wrist_bend,
                                     _wrist_rotation, _wrist_turns, elbow_singularity_measure, ik, turn_remainder,
                                     wrap_angle, wrist_singularity_measure)
from robopp.stiffness.compliance import translational_feed_stiffness
from robopp.toolpath import MotionKind, Toolpath

_X_NEAR_AXIS = math.cos(math.radians(8.0))   # |X·z| above this: the γ = 0 reference is Y
_TRAVEL_SLACK = 0.05e-3                      # travel [m] a written program's rounding may take off a step's bound
_CHUNK = 4096                                # poses per IK call (keeps arrays in cache)
_FORK_CHUNKS = 32                            # IK calls from which an evaluation takes a second core (~0.15 s)
_RAPID_FRACTIONS = np.linspace(0.0, 1.0, RAPID_SAMPLES + 1)   # where a rapid's joint interpolation is checked
_WRAP_SPAN = math.radians(420.0)             # joints with this much range wind across turns (robopp.redundancy)
_FRONT_BRANCHES = (0, 1, 2, 3)               # default: shoulder front (module docstring of kinematics)


def tcp_rotation(z, gamma=0.0) -> np.ndarray:
    """TCP frame orientation from its z axis and the rotation γ about it.

    Parameters
    ----------
    z : array_like, shape (n, 3)
        Unit TCP z axes (``-axis`` of the CL points), workpiece frame.
    gamma : float or array_like, shape (n,)
        Rotation about z [rad].

    Returns
    -------
    R_user_tcp : ndarray, shape (n, 3, 3)
        Columns x, y, z of the TCP frame in the workpiece frame. At γ = 0, x is the workpiece
        X axis projected onto the plane normal to z, or the Y axis where |X·z| > cos 8°.
    """
    z = np.asarray(z, dtype=float).reshape(-1, 3)
    ref = np.zeros_like(z)
    near = np.abs(z[:, 0]) > _X_NEAR_AXIS
    ref[~near, 0] = 1.0
    ref[near, 1] = 1.0
    x0 = ref - np.sum(ref * z, axis=1, keepdims=True) * z
    x0 /= np.linalg.norm(x0, axis=1, keepdims=True)
    y0 = np.cross(z, x0)
    c = np.cos(np.broadcast_to(np.asarray(gamma, dtype=float), (len(z),)))[:, None]
    s = np.sin(np.broadcast_to(np.asarray(gamma, dtype=float), (len(z),)))[:, None]
    return np.stack([c * x0 + s * y0, -s * x0 + c * y0, z], axis=-1)


def tcp_z_axes(axis) -> np.ndarray:
    """Unit TCP z axes (k, 3), workpiece frame, of CL tool axes ``axis`` (k, 3): ``-axis`` normalised
    (row by row: a block of rows has the numbers of the whole stack)."""
    z = -np.asarray(axis, dtype=float)
    return z / np.linalg.norm(z, axis=1, keepdims=True)


class TcpPoses:
    """TCP poses in the workpiece frame, shape (n, 4, 4) [m], made a block of rows at a time when
    indexed (``poses[rows]``, ``poses[i, :3, 3]``): the rotation :func:`tcp_rotation` of the z axes
    :func:`tcp_z_axes` of ``axis`` (n, 3) and γ ``gamma`` (n,) [rad], the translation ``p`` (n, 3)
    [m]; the rows ``given_rows`` (sorted) are the poses ``given`` (k, 4, 4) instead (via points: from
    their joints). It holds its arrays (a toolpath's and a plan's), not the poses' 128 bytes a point;
    ``np.asarray(poses)`` makes them all. Each row's numbers are its own, so a block has those of the
    whole stack."""

    __slots__ = ("p", "axis", "gamma", "given_rows", "given")
    ndim = 3
    dtype = np.dtype(float)

    def __init__(self, p: np.ndarray, axis: np.ndarray, gamma: np.ndarray, given_rows=None, given=None):
        self.p, self.axis, self.gamma = p, axis, gamma
        self.given_rows = np.zeros(0, dtype=int) if given_rows is None else np.asarray(given_rows, dtype=int)
        self.given = np.zeros((0, 4, 4)) if given is None else np.asarray(given, dtype=float)

    @property
    def shape(self) -> tuple[int, int, int]:
        return (len(self.p), 4, 4)

    def __len__(self) -> int:
        return len(self.p)

    def __getitem__(self, key) -> np.ndarray:
        rows, rest = (key[0], key[1:]) if isinstance(key, tuple) else (key, ())
        if rows is Ellipsis:
            return self._rows(slice(None))[key]
        if isinstance(rows, (int, np.integer)):
            return self._rows(np.array([rows]))[(0, *rest)]
        return self._rows(rows)[(slice(None), *rest)]

    def __array__(self, dtype=None, copy=None) -> np.ndarray:
        T = self._rows(slice(None))
        return T if dtype is None else T.astype(dtype, copy=False)

    def _rows(self, index) -> np.ndarray:
        """The poses (k, 4, 4) of the rows ``index`` (a slice, an int array or a bool mask)."""
        p = self.p[index]
        T = np.zeros((len(p), 4, 4))
        T[:, :3, :3] = tcp_rotation(tcp_z_axes(self.axis[index]), self.gamma[index])
        T[:, :3, 3], T[:, 3, 3] = p, 1.0
        if len(self.given_rows):
            n = len(self.p)
            if isinstance(index, slice):
                at = np.arange(*index.indices(n))
            else:
                index = np.asarray(index)
                at = np.flatnonzero(index) if index.dtype == bool else index % n
            pos = np.minimum(np.searchsorted(self.given_rows, at), len(self.given_rows) - 1)
            hit = self.given_rows[pos] == at
            T[hit] = self.given[pos[hit]]
        return T



def _moves(kind: np.ndarray) -> list[tuple[int, int]]:
    """[start, stop) ranges of points between rapids (a rapid's end point starts a move)."""
    starts = np.flatnonzero(np.asarray(kind) == MotionKind.RAPID)
    starts = np.union1d([0], starts)
    stops = np.append(starts[1:], len(kind))
    return [(int(a), int(b)) for a, b in zip(starts, stops) if b > a]



def feed_directions(toolpath: Toolpath) -> np.ndarray:
    """Unit feed direction r̂ at every point, workpiece frame.

    Central differences of the CL points inside each move, one-sided at its ends; rapids
    break moves (a rapid's end point uses the direction of the move that leaves it). Repeated
    points take the direction of the nearest point that has one; a single-point move takes
    the direction of the rapid that reaches it (or +X for a lone point).

    Returns
    -------
    r_hat : ndarray, shape (n, 3)
    """
    p = np.asarray(toolpath.p, dtype=float)
    r = np.zeros_like(p)
    for a, b in _moves(toolpath.kind):
        if b - a == 1:
            r[a] = p[a] - p[a - 1] if a > 0 else 0.0
            continue
        np.subtract(p[a + 2:b], p[a:b - 2], out=r[a + 1:b - 1])
        r[a] = p[a + 1] - p[a]
        r[b - 1] = p[b - 1] - p[b - 2]
    norm = np.empty(len(p))
    for rows in point_blocks(len(p)):
        norm[rows] = np.linalg.norm(r[rows], axis=1)
    good = norm > 1e-12
    if not np.any(good):
        r[:] = [1.0, 0.0, 0.0]
        return r
    bad = np.flatnonzero(~good)
    if len(bad):
        # nearest point with a direction (ties to the earlier one)
        idx = np.flatnonzero(good)
        pos = np.searchsorted(idx, bad)
        left = idx[np.clip(pos - 1, 0, len(idx) - 1)]
        right = idx[np.clip(pos, 0, len(idx) - 1)]
        take = np.where(np.abs(bad - left) <= np.abs(right - bad), left, right)
        r[bad], norm[bad] = r[take], norm[take]
    r /= norm[:, None]
    return r



@dataclass(frozen=True)
class _Problem:
    """Everything the evaluation of a pose needs, in the robot base frame."""

    kin: object
    axis: np.ndarray          # (n, 3) CL tool axes, workpiece frame (the toolpath's): TCP z = tcp_z_axes(axis)
    R_bw: np.ndarray          # (3, 3) the workpiece frame's rotation in the base frame
    p: np.ndarray             # (n, 3) TCP positions, base frame
    r: np.ndarray             # (n, 3) stiff directions, base frame
    T_ft: np.ndarray          # (4, 4) T_flange_tcp [m]
    R_ft: np.ndarray          # (3, 3) its rotation
    p_ft: np.ndarray          # (3,) its translation [m]
    lo: np.ndarray            # (6,) joint limits (hard)
    hi: np.ndarray
    wraps: np.ndarray         # (6,) bool: range of 420° or more, run on whichever turn fits (_resolve_turns)
    windowed: np.ndarray      # (6,) bool: kept in the 360° window about window_centre (range under 420°: the middle)
    window_centre: np.ndarray  # (6,) [rad]
    stiffness: np.ndarray     # (6,) N·m/rad
    limits: Limits            # margins (soft, a cost) and floors (hard)
    branches: np.ndarray      # allowed branch indices
    home: np.ndarray          # (6,)
    half_range: np.ndarray    # (6,)
    pair_bound: np.ndarray    # (n - 1,) joint-step bound [rad] from point i to i + 1
    cum_bound: np.ndarray     # (n,) its running sum, from 0
    rapid: np.ndarray         # (n,) bool: point i is reached by a rapid (a joint move)
    robot: str = ""           # the profile's name, for messages



def _make_problem(profile, toolpath: Toolpath, feed: np.ndarray, lim: Limits, branches=None, home=None):
    """The :class:`_Problem` of ``toolpath`` in the cell of ``profile`` (stiff directions ``feed``
    (n, 3), workpiece frame)."""
    R_bw, p_bw = profile.T_base_workpiece[:3, :3], profile.T_base_workpiece[:3, 3]
    axis = np.asarray(toolpath.axis, dtype=float)
    p = toolpath.p @ R_bw.T             # one product for the whole path: BLAS may take another kernel for a block
    p += p_bw
    q_min, q_max = np.asarray(profile.q_min, float), np.asarray(profile.q_max, float)
    branches = np.asarray(sorted(set(int(x) for x in (_FRONT_BRANCHES if branches is None else branches))))
    span = q_max - q_min
    # beyond step_length the bound grows with the travel, which the written program's rounded
    # positions (pulses: hundredths of a mm at the TCP) shorten: the planner keeps that much in hand
    pair_bound = step_bound(toolpath.p, toolpath.axis, lim)
    slack = pair_bound - lim.max_joint_step * _TRAVEL_SLACK / lim.step_length
    np.maximum(np.minimum(pair_bound, lim.max_joint_step, out=pair_bound), slack, out=pair_bound)
    prob = _Problem(
        kin=profile.kinematics, axis=axis, R_bw=R_bw, p=p,
        r=feed @ R_bw.T, T_ft=np.asarray(profile.T_flange_tcp, float), R_ft=profile.T_flange_tcp[:3, :3], p_ft=profile.T_flange_tcp[:3, 3],
        lo=q_min, hi=q_max, wraps=span >= _WRAP_SPAN, windowed=(span > 2 * np.pi) & (span < _WRAP_SPAN),
        window_centre=(q_min + q_max) / 2,
        stiffness=np.asarray(profile.stiffness, float),
        limits=lim, branches=branches,
        home=(q_min + q_max) / 2 if home is None else np.asarray(home, float), half_range=span / 2,
        pair_bound=pair_bound, cum_bound=np.concatenate([[0.0], np.cumsum(pair_bound)]),
        rapid=np.asarray(toolpath.kind) == MotionKind.RAPID, robot=str(getattr(profile, "name", "")))
    return prob



def _wrist_distance(kin, T_base_flange: np.ndarray, back: bool):
    """Distance [m] of the wrist centre from the shoulder (J2 axis) for flange poses (..., 4, 4), on
    the front or back shoulder branches, and the arm's reach (c2 + forearm) [m]."""
    c = T_base_flange[..., :3, 3] - kin.c4 * T_base_flange[..., :3, 2]
    radial = np.sqrt(np.maximum(c[..., 0] ** 2 + c[..., 1] ** 2 - kin.b ** 2, 0.0)) + (kin.a1 if back else -kin.a1)
    return np.hypot(radial, c[..., 2] - kin.c1), kin.c2 + math.hypot(kin.a2, kin.c3)



def _base_frames(prob: _Problem, idx: np.ndarray) -> np.ndarray:
    """R_base_tcp (m, 3, 3) at γ = 0 at points idx (m,): made when asked (72 bytes a point, not held)."""
    return prob.R_bw @ tcp_rotation(tcp_z_axes(prob.axis[idx]))



def _flange_poses(prob: _Problem, idx: np.ndarray, gam: np.ndarray, frames: np.ndarray | None = None) -> np.ndarray:
    """T_base_flange (m, g, 4, 4) at points idx (m,) and γ values gam (m, g); ``frames``: their
    :func:`_base_frames` (m, 3, 3) when the caller has them."""
    A = _base_frames(prob, idx) if frames is None else frames
    c, s = np.cos(gam)[..., None], np.sin(gam)[..., None]
    x = c * A[:, None, :, 0] + s * A[:, None, :, 1]
    y = -s * A[:, None, :, 0] + c * A[:, None, :, 1]
    z = np.broadcast_to(A[:, None, :, 2], x.shape)
    R_bt = np.stack([x, y, z], axis=-1)
    R_bf = R_bt @ np.ascontiguousarray(prob.R_ft.T)          # a contiguous operand: BLAS's fast path, the same bits
    T = np.zeros(gam.shape + (4, 4))
    T[..., :3, :3] = R_bf
    T[..., :3, 3] = prob.p[idx][:, None, :] - R_bf @ prob.p_ft
    T[..., 3, 3] = 1.0
    return T



def _joint_distance(prob: _Problem, q: np.ndarray, joint: int) -> np.ndarray:
    """Distance [rad] of the values q (any shape) of one joint (index 0-5) from its nearer limit; a
    wrapping joint on its best turn (-inf where no turn is inside)."""
    lo, hi = prob.lo[joint], prob.hi[joint]
    if not prob.wraps[joint]:
        return np.minimum(q - lo, hi - q)
    v = lo + turn_remainder(q - lo)                                 # lowest turn at or above the lower limit
    best = np.full(v.shape, -np.inf)
    for turn in 2 * np.pi * np.arange(3):                          # that turn and the next two, where inside
        t = v + turn
        inside = t <= hi
        if inside.any():
            np.maximum(best, np.where(inside, np.minimum(t - lo, hi - t), -np.inf), out=best)
    return best


def _limit_distance(prob: _Problem, q: np.ndarray) -> np.ndarray:
    """Distance of each joint from its nearer limit [rad], (k, 6); wrapping joints on their best turn."""
    return np.stack([_joint_distance(prob, q[:, j], j) for j in range(6)], axis=1)


def _joint_value(prob: _Problem, theta: np.ndarray, joint: int) -> np.ndarray:
    """Value [rad] of one joint as :func:`_evaluate` gives it (the IK range; a windowed joint in its
    window) from its OPW angles theta (any shape) [rad]."""
    q = _joint_from_theta(prob.kin, theta, joint)
    if prob.windowed[joint]:
        centre = prob.window_centre[joint]
        q = centre + wrap_angle(q - centre)
    return q



def _singularity_angles(prob: _Problem, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Wrist and elbow angles from singular [rad], (k,) each."""
    return (np.arcsin(np.minimum(wrist_singularity_measure(prob.kin, q), 1.0)),
            np.arcsin(np.minimum(elbow_singularity_measure(prob.kin, q), 1.0)))



def _feasible(prob: _Problem, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Hard limits and the soft cost of the margins at joint values q (..., 6).

    Feasible: inside the joint limits (whole turns allowed on wrapping joints) and the wrist
    and elbow at least their floor from singular. Cost (0 where not feasible): the sum of
    :func:`robopp.limits.margin_cost` over the joint-limit, wrist and elbow margins.
    """
    flat = q.reshape(-1, 6)
    cost = np.zeros(len(flat))
    with np.errstate(invalid="ignore"):
        dist = _limit_distance(prob, flat)
        ok = np.all(dist >= 0.0, axis=1)
        rows = np.flatnonzero(ok)                  # the singularity measures only where the limits hold
        if len(rows):
            ok[rows], cost[rows] = _margins(prob, flat[rows], dist[rows])
    cost[~ok] = 0.0
    return ok.reshape(q.shape[:-1]), cost.reshape(q.shape[:-1])


def _margins(prob: _Problem, q: np.ndarray, dist: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Singularity floors and the margins' cost (see :func:`_feasible`) of poses q (k, 6) [rad] inside
    the joint limits, their distances dist (k, 6) [rad] from them: feasible (k,), cost (k,)."""
    lim = prob.limits
    wrist, elbow = _singularity_angles(prob, q)
    ok = (wrist >= lim.wrist_floor - 1e-12) & (elbow >= lim.elbow_floor - 1e-12)
    return ok, (margin_cost(dist, lim.joint_margin, 0.0).sum(axis=1) + margin_cost(wrist, lim.wrist_margin, lim.wrist_floor)
                + margin_cost(elbow, lim.elbow_margin, lim.elbow_floor))



def _stiffness_index(prob: _Problem, q: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Feed-direction stiffness H = 1 / ||C_xx r|| [N/m] at joint values q (k, 6), unit stiff
    directions r (k, 3) in the base frame (:func:`robopp.stiffness.compliance.translational_feed_stiffness`:
    the translational Jacobian rows only, the process moment neglected as in the milling-stiffness
    paper, Eq. 13), in chunks of :data:`_CHUNK` poses."""
    halves = TwoHalves(-(-len(q) // _CHUNK), at_least=_FORK_CHUNKS)   # half of them in a child when long
    out = halves.array(len(q))

    def chunks(a, b):
        for s in range(a * _CHUNK, min(b * _CHUNK, len(q)), _CHUNK):
            J_v = jacobian_tcp(prob.kin, q[s:s + _CHUNK], prob.T_ft)[:, :3, :]
            out[s:s + _CHUNK] = translational_feed_stiffness(J_v, prob.stiffness, r[s:s + _CHUNK])

    halves.run(chunks)
    return out


def _all_poses(prob: _Problem, T: np.ndarray):
    """IK of flange poses T (n, 4, 4) on the allowed branches and their tests (:func:`_feasible`):
    q (n, B, 6) [rad], feasible (n, B), cost (n, B) (0 where not feasible)."""
    qs, oks = ik(prob.kin, T, branches=prob.branches)       # only the allowed branches' arms solved
    qs = qs[:, prob.branches]
    if prob.windowed.any():
        centre = prob.window_centre[prob.windowed]
        qs[..., prob.windowed] = centre + wrap_angle(qs[..., prob.windowed] - centre)
    feasible, c = _feasible(prob, qs)
    ok = oks[:, prob.branches] & feasible
    return qs, ok, np.where(ok, c, 0.0)


def _feasible_poses(prob: _Problem, T: np.ndarray):
    """:func:`_all_poses` of an OPW arm, each joint tested against its range as soon as its value is
    known: the wrist is solved only for the arms whose J1-J3 are inside, J4 and J6 only where J5 is
    on one of the two wrists. The same q, feasible and cost on the cells that get that far (q complete
    on both wrists of such an arm, NaN elsewhere)."""
    kin, B = prob.kin, len(prob.branches)
    arms = sorted({int(b) // 2 for b in prob.branches})
    column = {int(b): (arms.index(int(b) // 2), int(b) % 2) for b in prob.branches}
    slot = np.full((len(arms), 2), -1)                       # branch position of (arm column, wrist); -1: not allowed
    for k, b in enumerate(prob.branches):
        slot[column[int(b)]] = k
    R = T[:, :3, :3]
    theta_arm = _arm_solutions(kin, T[:, :3, 3] - kin.c4 * R[:, :, 2], arms, REACH_TOL)
    q_arm = [_joint_value(prob, theta_arm[j], j) for j in range(3)]              # (n, arms) each
    d_arm = [_joint_distance(prob, q_arm[j], j) for j in range(3)]
    pose, arm = np.nonzero(theta_arm[3] & (d_arm[0] >= 0.0) & (d_arm[1] >= 0.0) & (d_arm[2] >= 0.0))
    Rce = _wrist_rotation(*(theta_arm[j][pose, arm][:, None] for j in range(3)), R[pose])[:, 0]
    t5 = _wrist_bend(Rce)
    q5 = [_joint_value(prob, (1 - 2 * w) * t5, 4) for w in (0, 1)]
    d5 = [_joint_distance(prob, q5[w], 4) for w in (0, 1)]
    in5 = [(slot[arm, w] >= 0) & (d5[w] >= 0.0) for w in (0, 1)]
    keep = np.flatnonzero(in5[0] | in5[1])
    t4, t6 = _wrist_turns(Rce[keep])
    q = np.full((len(T), B, 6), np.nan)
    ok = np.zeros((len(T), B), dtype=bool)
    cost = np.zeros((len(T), B))
    p_k, a_k = pose[keep], arm[keep]
    for w in (0, 1):
        qw = np.stack([q_arm[0][p_k, a_k], q_arm[1][p_k, a_k], q_arm[2][p_k, a_k], _joint_value(prob, t4 + np.pi * w, 3),
                       q5[w][keep], _joint_value(prob, t6 - np.pi * w, 5)], axis=1)
        here = slot[a_k, w] >= 0
        q[p_k[here], slot[a_k[here], w]] = qw[here]
        dist = np.stack([d_arm[0][p_k, a_k], d_arm[1][p_k, a_k], d_arm[2][p_k, a_k], _joint_distance(prob, qw[:, 3], 3),
                         d5[w][keep], _joint_distance(prob, qw[:, 5], 5)], axis=1)
        rows = np.flatnonzero(in5[w][keep] & (dist[:, 3] >= 0.0) & (dist[:, 5] >= 0.0))
        okw, cw = _margins(prob, qw[rows], dist[rows])
        ok[p_k[rows], slot[a_k[rows], w]] = okw
        cost[p_k[rows], slot[a_k[rows], w]] = np.where(okw, cw, 0.0)
    return q, ok, cost


def _evaluate(prob: _Problem, idx: np.ndarray, gam: np.ndarray, need_H: bool, every_pose: bool = True):
    """IK, feasibility, margin cost and H at points idx (m,) for γ values gam (m, g), allowed branches.

    Returns q (m, g, B, 6) [rad, IK range], feasible (m, g, B), H (m, g, B) (NaN where
    infeasible or not asked), cost (m, g, B) (see :func:`_feasible`). ``every_pose`` False: q only
    on the feasible cells (NaN elsewhere), which an OPW arm solves and tests joint by joint
    (:func:`_feasible_poses`); the same values there.
    """
    m, g = gam.shape
    B = len(prob.branches)
    rows = max(1, _CHUNK // g)
    halves = TwoHalves(-(-m // rows), at_least=_FORK_CHUNKS)   # half of the IK calls in a child when long
    q = halves.array((m, g, B, 6))
    ok = halves.array((m, g, B), bool)
    cost = halves.array((m, g, B))
    staged = not every_pose and isinstance(prob.kin, OPWParameters)

    def chunks(a, b):
        lo, hi = min(a * rows, m), min(b * rows, m)
        for block in point_blocks(hi - lo, rows):           # the frames of a block of whole chunks at once
            frames = _base_frames(prob, idx[lo + block.start:lo + block.stop])
            for s in range(lo + block.start, lo + block.stop, rows):
                at = s - lo - block.start
                T = _flange_poses(prob, idx[s:s + rows], gam[s:s + rows], frames[at:at + rows]).reshape(-1, 4, 4)
                qs, oks, c = _feasible_poses(prob, T) if staged else _all_poses(prob, T)
                k = len(qs) // g
                q[s:s + k] = qs.reshape(k, g, B, 6)
                ok[s:s + k] = oks.reshape(k, g, B)
                cost[s:s + k] = c.reshape(k, g, B)

    halves.run(chunks)
    H = np.full((m, g, B), np.nan)
    if need_H and np.any(ok):
        # H is the same on both wrist branches of an arm pose (J4 and J6 turned by pi, J5 negated:
        # the translational Jacobian columns are the same but J5's, whose sign cancels in
        # J K⁻¹ Jᵀ), so it is computed once per pair, on the pose of the pair's first branch
        pos = {int(b): k for k, b in enumerate(prob.branches)}
        rep = np.array([pos.get(int(b) & ~1, k) for k, b in enumerate(prob.branches)])
        need = np.zeros_like(ok)
        for k, r in enumerate(rep):
            need[:, :, r] |= ok[:, :, k]
        where = np.nonzero(need)
        H[where] = _stiffness_index(prob, q[where], prob.r[idx[where[0]]])
        H = np.where(ok, H[:, :, rep], np.nan)
    if not every_pose:
        q[~ok] = np.nan
    return q, ok, H, cost


def _joint_move(prob: _Problem, q0: np.ndarray, q1: np.ndarray):
    """(q0, dq): start and change (k, 6) [rad] of the joint move q0 -> q1, wrapping joints the short way."""
    dq = q1 - q0
    dq[:, prob.wraps] = wrap_angle(dq[:, prob.wraps])
    return q0, dq



def _rapid_excess(prob: _Problem, i: int, q0: np.ndarray, dq: np.ndarray, s: np.ndarray = _RAPID_FRACTIONS,
                  start: np.ndarray | None = None, end: np.ndarray | None = None):
    """How far the joint-interpolated rapid from point i - 1 to point i leaves its corridor.

    Parameters
    ----------
    i : int or ndarray, shape (k,)
        Point reached by the rapid (one for all candidates, or one per candidate).
    q0, dq : ndarray, shape (k, 6)
        Joint values [rad] at point i - 1 and the joint change of the move, for k candidates.
    s : ndarray, shape (ns,)
        Fractions of the move at which the TCP is computed (forward kinematics), 0 and 1 among them.
    start : ndarray, shape (k, 3), optional
        The TCP positions [m] at ``s[0]`` = 0 when the caller has them (the forward kinematics of
        q0, computed once for the candidates that start from one pose); else computed here.
    end : ndarray, shape (k, 3), optional
        The same at ``s[-1]`` = 1 (the forward kinematics of q0 + dq).

    Returns
    -------
    excess, sweep, dip : ndarray, shape (k,)
        As :func:`robopp.limits.rapid_corridor` [m], the excess raised by
        :data:`robopp.limits.RAPID_SLACK` (the move is acceptable where it is <= 0). "Up" is
        the mean tool axis of the two end points.
    """
    k = len(q0)
    inner = s[(0 if start is None else 1):(len(s) if end is None else len(s) - 1)]
    qs = (q0[:, None, :] + inner[None, :, None] * dq[:, None, :]).reshape(-1, 6)
    x = tcp_positions(prob.kin, qs, prob.T_ft).reshape(k, len(inner), 3)
    parts = ([] if start is None else [start[:, None, :]]) + [x] + ([] if end is None else [end[:, None, :]])
    x = np.concatenate(parts, axis=1) if len(parts) > 1 else x
    ends, which = np.unique(np.broadcast_to(np.asarray(i), (k,)), return_inverse=True)
    z_before, z_after = np.split(_base_frames(prob, np.concatenate([ends - 1, ends]))[:, :, 2], 2)
    up = -(z_before + z_after)                                      # one per rapid, not per candidate
    up = up / np.array([max(float(np.linalg.norm(u)), 1e-12) for u in up])[:, None]
    excess, sweep, dip, _ = rapid_corridor(x, up[which.reshape(-1)], prob.limits)
    return excess + RAPID_SLACK, sweep, dip
