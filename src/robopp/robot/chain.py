"""Kinematics of any serial arm of six revolute joints, from its joint chain: for arms that are not OPW.

:class:`ChainKinematics` holds the chain of a :class:`robopp.robot.profile.UrdfChain` (frames
without rotation at the zero configuration, base frame = the controller's robot frame, end frame
= ``tool0``) and evaluates it for stacks of configurations with no Python loop over them:

- forward kinematics and the geometric Jacobian, joint by joint (six matrix products per stack);
- inverse kinematics by damped Newton (Levenberg–Marquardt) iterations on all poses and branches at
  once, seeded per branch by the analytical IK of the nearest OPW arm (:func:`robopp.robot.opw_fit.fit_opw`),
  first moved towards the chain within the branch (:data:`SEED_ROUNDS` analytical IKs of the target
  corrected by the chain's difference from the OPW arm at the seed).

Branches keep the layout of :func:`robopp.robot.kinematics.ik` (``index = 4 * shoulder +
2 * elbow + wrist``); a branch is the one the nearest OPW arm gives the same joint values
(:meth:`ChainKinematics.branch_of`), and a solution that converges into another branch is dropped
(NaN) rather than listed twice. The nearest OPW arm's ``a1, a2, b, c1, c2, c3, c4`` are attributes
too, for reach estimates and messages. Use it through :mod:`robopp.robot.kinematics`' functions,
which dispatch on the kinematics type.

Singularity measures follow the OPW definitions with the chain's own axes: wrist, the sine of the
angle between the J4 and J6 axes; elbow, the sine of the angle between the J2->J3 and J3->wrist
lines in the plane square to J2 (the wrist point: on J4, nearest the fitted wrist centre);
shoulder, the wrist point's distance from the J1 axis.
"""

from __future__ import annotations

import numpy as np

from robopp.robot.kinematics import wrap_angle
from robopp.robot.opw_fit import fit_opw, joint_lines
from robopp.robot.transforms import invert_transform, matrix_from_axis_angle

__all__ = ["ChainKinematics", "pose_error", "NEWTON_ITERATIONS", "IK_TOLERANCE", "SEED_ROUNDS"]

#: Largest number of Newton iterations per pose and branch.
NEWTON_ITERATIONS = 60
#: Position [m] and rotation [rad] residual below which an IK solution is accepted.
IK_TOLERANCE = 1e-11
_CHUNK = 2048          # poses per Newton batch (x 8 branches): bounds the memory of the Jacobians
#: Rounds of branch-keeping seed refinement before Newton (:meth:`ChainKinematics._refined_seeds`).
SEED_ROUNDS = 3
_STEP_MAX = 0.5        # largest joint step [rad] per iteration
_STALL = 6             # iterations without halving the error before a Newton problem is given up
# Reach slack of the seeding OPW IK: a pose just out of the OPW arm's reach (it differs from the
# chain's) is seeded from its stretched or folded arm, which Newton then moves onto the chain.
_SEED_SLACK = 0.5


class ChainKinematics:
    """A six-revolute-joint arm evaluated from its chain (module docstring).

    Parameters
    ----------
    chain : robopp.robot.profile.UrdfChain

    Attributes
    ----------
    chain : UrdfChain
    approx : OPWParameters
        The nearest OPW arm (IK seeds, branch labels, reach estimates).
    deviations : dict of str to float
        How far the chain is from OPW, per condition [m or rad] (:class:`robopp.robot.opw_fit.OPWFit`).
    a1, a2, b, c1, c2, c3, c4 : float
        Lengths of the nearest OPW arm [m].
    """

    def __init__(self, chain):
        fit = fit_opw(chain)
        points, dirs, _ = joint_lines(chain)
        self.chain = chain
        self.approx = fit.params
        self.deviations = dict(fit.deviations)
        self._origins = np.array(chain.joint_origin, dtype=float)
        self._origins[0] = points[0]
        self._axes = dirs
        self._T_link6_tool0 = chain.T_link6_tool0
        on_j4 = points[3] + ((fit.wrist_centre - points[3]) @ dirs[3]) * dirs[3]
        self._wrist_from_j3 = on_j4 - points[2]
        for name in ("a1", "a2", "b", "c1", "c2", "c3", "c4"):
            setattr(self, name, getattr(fit.params, name))

    # ------------------------------------------------------------------ chain evaluation

    def _frames(self, q: np.ndarray):
        """Joint origins (n, 6, 3), world joint axes (n, 6, 3) and link rotations (n, 6, 3, 3)."""
        n = len(q)
        R = np.broadcast_to(np.eye(3), (n, 3, 3))
        p = np.zeros((n, 3))
        origins, axes, rotations = [], [], []
        for i in range(6):
            p = p + R @ self._origins[i]
            axes.append(R @ self._axes[i])
            R = R @ matrix_from_axis_angle(self._axes[i], q[:, i])
            origins.append(p)
            rotations.append(R)
        return np.stack(origins, axis=1), np.stack(axes, axis=1), np.stack(rotations, axis=1)

    def _flange(self, origins, rotations) -> np.ndarray:
        T = np.zeros((len(origins), 4, 4))
        R6 = rotations[:, 5]
        T[:, :3, :3] = R6 @ self._T_link6_tool0[:3, :3]
        T[:, :3, 3] = origins[:, 5] + R6 @ self._T_link6_tool0[:3, 3]
        T[:, 3, 3] = 1.0
        return T

    def fk(self, q) -> np.ndarray:
        """Flange (``tool0``) poses [m] (n, 4, 4) in the base frame for joint values q (n, 6) [rad]."""
        origins, _, rotations = self._frames(q)
        return self._flange(origins, rotations)

    def jacobian(self, q, tcp=None) -> np.ndarray:
        """Geometric Jacobian (n, 6, 6), rows ``[v; omega]`` in base axes, at the TCP ``tcp`` (3,)
        given in the flange frame [m] (default the flange origin); see :func:`robopp.robot.kinematics.jacobian`."""
        return self._fk_and_jacobian(q, tcp)[1]

    def _fk_and_jacobian(self, q, tcp=None):
        """Flange poses (n, 4, 4) and the Jacobian (n, 6, 6) at ``tcp`` from one pass along the chain."""
        origins, axes, rotations = self._frames(q)
        T = self._flange(origins, rotations)
        p_tcp = T[:, :3, 3] if tcp is None else T[:, :3, 3] + T[:, :3, :3] @ np.asarray(tcp, float).reshape(3)
        J = np.empty((len(q), 6, 6))
        J[:, :3, :] = np.swapaxes(np.cross(axes, p_tcp[:, None, :] - origins), 1, 2)
        J[:, 3:, :] = np.swapaxes(axes, 1, 2)
        return T, J

    # ------------------------------------------------------------------ inverse kinematics

    def branch_of(self, q) -> np.ndarray:
        """Branch index (n,) of joint values (n, 6): the nearest OPW arm's (module docstring)."""
        from robopp.robot.kinematics import branch_of

        return np.atleast_1d(branch_of(self.approx, q))

    def ik(self, T_base_flange):
        """All eight branches by damped Newton from the nearest OPW arm's solutions.

        Parameters
        ----------
        T_base_flange : ndarray, shape (n, 4, 4)
            Flange poses in the base frame [m].

        Returns
        -------
        q : ndarray, shape (n, 8, 6)
            Joint values [rad] in [-pi, pi), NaN where no solution of that branch was found.
        ok : ndarray, shape (n, 8), bool
            The branch converged (position residual below 1e-11 m and rotation below 1e-11 rad)
            and lies in its own branch.
        """
        T = np.asarray(T_base_flange, dtype=float).reshape(-1, 4, 4)
        q = np.full((len(T), 8, 6), np.nan)
        ok = np.zeros((len(T), 8), dtype=bool)
        for start in range(0, len(T), _CHUNK):
            part = slice(start, start + _CHUNK)
            q[part], ok[part] = self._ik_chunk(T[part])
        return q, ok

    def _ik_chunk(self, T: np.ndarray):
        from robopp.robot.kinematics import ik

        seeds, seeded = ik(self.approx, T, tol=_SEED_SLACK)
        target = np.repeat(T, 8, axis=0)
        branch = np.tile(np.arange(8), len(T))
        q = np.nan_to_num(seeds.reshape(-1, 6))
        good = self._newton(q, target, seeded.reshape(-1)) & (self.branch_of(q) == branch)
        retry = np.flatnonzero(~good)
        if retry.size:
            q_retry, seeded_retry = self._refined_seeds(seeds.reshape(-1, 6)[retry], seeded.reshape(-1)[retry],
                                                        target[retry], branch[retry])
            found = self._newton(q_retry, target[retry], seeded_retry) & (self.branch_of(q_retry) == branch[retry])
            q[retry[found]] = q_retry[found]
            good[retry[found]] = True
        q = wrap_angle(q)
        q[q >= np.pi] -= 2.0 * np.pi           # (-pi - 1e-17) % 2pi rounds to 2pi
        good &= self.branch_of(q) == branch    # wrapping can flip the sign of a J5 of ~1e-16
        q[~good] = np.nan
        return q.reshape(-1, 8, 6), good.reshape(-1, 8)

    def _refined_seeds(self, q, seeded, target, branch):
        """Seeds moved towards the chain within their branch: ``q <- ik_OPW(T @ inv(fk_chain(q)) @
        fk_OPW(q))`` (the target corrected by the chain's difference from the OPW arm at ``q``),
        :data:`SEED_ROUNDS` times; the analytical step keeps each seed in its branch."""
        from robopp.robot.kinematics import fk, ik

        q = np.nan_to_num(q)
        rows = np.arange(len(q))
        for _ in range(SEED_ROUNDS):
            correction = invert_transform(self.fk(q)) @ fk(self.approx, q)
            moved, ok = ik(self.approx, target @ correction, tol=_SEED_SLACK)
            ok = ok[rows, branch]
            q = np.where(ok[:, None], np.nan_to_num(moved[rows, branch]), q)
            seeded = seeded | ok
        return q, seeded

    def _newton(self, q: np.ndarray, target: np.ndarray, active: np.ndarray) -> np.ndarray:
        """Damped Newton on ``q`` (m, 6) in place towards ``target`` (m, 4, 4); which converged.

        A problem whose error has not halved in :data:`_STALL` iterations is given up (its pose is
        out of that branch's reach)."""
        converged = np.zeros(len(q), dtype=bool)
        todo = np.flatnonzero(active)
        best = np.full(len(q), np.inf)
        stalled = np.zeros(len(q), dtype=int)
        for _ in range(NEWTON_ITERATIONS):
            if todo.size == 0:
                break
            T, J = self._fk_and_jacobian(q[todo])
            err = pose_error(target[todo], T)
            size = np.abs(err).max(axis=1)
            better = size < 0.5 * best[todo]
            best[todo[better]] = size[better]
            stalled[todo] = np.where(better, 0, stalled[todo] + 1)
            done = size < IK_TOLERANCE
            converged[todo[done]] = True
            keep = ~done & (stalled[todo] < _STALL)
            todo, err, size, J = todo[keep], err[keep], size[keep], J[keep]
            JT = np.swapaxes(J, 1, 2)
            damping = (1e-4 * size)[:, None, None] * np.eye(6)     # Levenberg-Marquardt, fading at convergence
            step = np.linalg.solve(JT @ J + damping, (JT @ err[:, :, None]))[:, :, 0]
            scale = np.minimum(1.0, _STEP_MAX / np.maximum(np.abs(step).max(axis=1), 1e-300))
            q[todo] += step * scale[:, None]
        return converged

    # ------------------------------------------------------------------ singularities

    def _wrist_point(self, origins, rotations) -> np.ndarray:
        return origins[:, 2] + rotations[:, 2] @ self._wrist_from_j3

    def wrist_singularity_measure(self, q) -> np.ndarray:
        """``|sin|`` of the angle between the J4 and J6 axes (n,): 0 when parallel."""
        _, axes, _ = self._frames(q)
        return np.linalg.norm(np.cross(axes[:, 3], axes[:, 5]), axis=1)

    def elbow_singularity_measure(self, q) -> np.ndarray:
        """``|sin|`` of the angle between the J2->J3 and J3->wrist lines square to J2 (n,): 0 stretched or folded."""
        origins, axes, rotations = self._frames(q)
        normal = axes[:, 1]
        upper = origins[:, 2] - origins[:, 1]
        fore = self._wrist_point(origins, rotations) - origins[:, 2]
        upper = upper - np.einsum("ij,ij->i", upper, normal)[:, None] * normal
        fore = fore - np.einsum("ij,ij->i", fore, normal)[:, None] * normal
        sine = np.einsum("ij,ij->i", np.cross(upper, fore), normal)
        return np.abs(sine) / (np.linalg.norm(upper, axis=1) * np.linalg.norm(fore, axis=1))

    def shoulder_singularity_distance(self, q) -> np.ndarray:
        """Distance [m] (n,) of the wrist point from the J1 axis (shoulder singular at 0)."""
        origins, axes, rotations = self._frames(q)
        rel = self._wrist_point(origins, rotations) - origins[:, 0]
        return np.linalg.norm(np.cross(rel, axes[:, 0]), axis=1)


def pose_error(T_target: np.ndarray, T: np.ndarray) -> np.ndarray:
    """Pose error (n, 6) ``[p_target - p; omega]`` [m, rad] in base axes, ``omega`` the rotation
    vector of ``R_target @ R.T`` (what turns ``T`` onto ``T_target``)."""
    R_err = T_target[:, :3, :3] @ np.swapaxes(T[:, :3, :3], 1, 2)
    vee = 0.5 * np.stack([R_err[:, 2, 1] - R_err[:, 1, 2], R_err[:, 0, 2] - R_err[:, 2, 0],
                          R_err[:, 1, 0] - R_err[:, 0, 1]], axis=1)
    sin = np.linalg.norm(vee, axis=1)
    cos = 0.5 * (np.trace(R_err, axis1=1, axis2=2) - 1.0)
    angle = np.arctan2(sin, cos)
    ratio = np.where(sin > 1e-12, angle / np.maximum(sin, 1e-12), 1.0)
    return np.concatenate([T_target[:, :3, 3] - T[:, :3, 3], vee * ratio[:, None]], axis=1)
