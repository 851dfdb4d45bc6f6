"""The joint path and the toppra constraints built from a robot profile.

The controller moves in a straight line between consecutive CL points, so the joint path
is *piecewise linear* between the waypoints and the toppra grid is the waypoints
themselves: no spline, hence no overshoot between dense CL points. On such a path the
joint and TCP velocities are exact at the grid (x = sd^2 is linear in s on a stage of
constant path acceleration, so bounds at both ends of a stage hold inside it). The corner
at a waypoint, where the joint direction q'(s) changes, is an acceleration
``q''_i = (q'_i - q'_{i-1}) / ((Δs_{i-1} + Δs_i) / 2)`` about the mean tangent
``(q'_{i-1} + q'_i) / 2``: the velocity change the controller makes while it blends from
one segment into the next. It is bounded for either sign of the path acceleration (see
``_JointAcceleration``).

All constraints here are :class:`toppra.constraint.LinearConstraint` subclasses in
toppra's canonical form ``a u + b x + c = v, F v <= g, xbound`` with ``x = sd^2`` and
``u = sdd`` (collocation at the grid).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from toppra.constraint import LinearConstraint
from toppra.interpolator import AbstractGeometricPath

__all__ = [
    "JointPath", "joint_path", "joint_velocity", "joint_acceleration", "tcp_speed",
    "tcp_acceleration",
]

#: Length [m] that one radian of the largest joint step counts as in the path parameter.
#: A move that turns the joints more than 1 rad per 10 mm of TCP travel (a re-orientation
#: near a singularity) is parametrised by its joint motion instead of its TCP length, so
#: the parameter never stalls while the joints move.
JOINT_LENGTH_SCALE = 0.01

#: Moves shorter than this [m of path parameter] are dropped (zero-length moves).
MIN_STEP = 1e-9

#: Longest toppra stage [m of path parameter]: longer moves are split into pieces, shorter
#: ones (dense CL points) merged into stages of about this length (:mod:`._grid`).
MAX_STAGE = 2e-3


@dataclass(frozen=True, slots=True, eq=False)
class JointPath(AbstractGeometricPath):
    """A piecewise-linear joint path q(s) through waypoints, with its TCP path.

    Attributes
    ----------
    s : ndarray, shape (m,)
        Path parameter at the waypoints, strictly increasing, ``s[0] = 0``; [m] for a
        whole run, normalised to [0, 1] for a chunk (see :meth:`chunk`).
    q : ndarray, shape (m, 6)
        Joint waypoints [rad], URDF convention.
    dq, dq_back : ndarray, shape (m, 6)
        dq/ds of the segment that starts (``dq``) and ends (``dq_back``) at each waypoint
        [rad per unit of s]; the last (first) row repeats its neighbour.
    ddq : ndarray, shape (m, 6)
        Corner acceleration d2q/ds2 at each waypoint (zero at both ends).
    dp, dp_back, ddp : ndarray, shape (m, 3)
        The same for the TCP position in the robot base frame [m per unit of s].
    feed : ndarray, shape (m - 1,)
        Programmed TCP speed of each segment [m/s].
    scale : float
        Length of s in the parent run that one unit of this path's s stands for
        (1 for a whole run, the chunk's length for a chunk).
    """

    s: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    dq_back: np.ndarray
    ddq: np.ndarray
    dp: np.ndarray
    dp_back: np.ndarray
    ddp: np.ndarray
    feed: np.ndarray
    scale: float = 1.0

    @property
    def dof(self) -> int:
        return 6

    @property
    def path_interval(self) -> np.ndarray:
        return np.array([self.s[0], self.s[-1]])

    @property
    def waypoints(self):
        return self.s, self.q

    def __call__(self, path_positions, order: int = 0) -> np.ndarray:
        """Evaluate q(s) (order 0), dq/ds (1, right-continuous) or the corner term (2).

        Between waypoints d2q/ds2 is zero; at a waypoint it is the corner acceleration.
        """
        ss = np.atleast_1d(np.asarray(path_positions, dtype=float))
        i = np.clip(np.searchsorted(self.s, ss, side="right") - 1, 0, len(self.s) - 2)
        if order == 0:
            w = (ss - self.s[i]) / (self.s[i + 1] - self.s[i])
            out = self.q[i] + w[:, None] * (self.q[i + 1] - self.q[i])
        elif order == 1:
            out = self.dq[np.where(ss >= self.s[-1], len(self.s) - 1, i)]
        elif order == 2:
            at_node = np.isclose(ss, self.s[i]) | np.isclose(ss, self.s[-1])
            node = np.where(np.isclose(ss, self.s[-1]), len(self.s) - 1, i)
            out = np.where(at_node[:, None], self.ddq[node], 0.0)
        else:
            raise ValueError(f"order must be 0, 1 or 2, got {order}")
        return out[0] if np.ndim(path_positions) == 0 else out

    def chunk(self, lo: int, hi: int) -> "JointPath":
        """Waypoints ``lo..hi`` (inclusive) with s normalised to [0, 1].

        Derivatives are those of the whole run, rescaled, so that a constraint on a chunk
        is exactly the constraint on the same waypoints of the whole run.
        """
        length = self.s[hi] - self.s[lo]
        sl = slice(lo, hi + 1)
        s = (self.s[sl] - self.s[lo]) / length
        s[-1] = 1.0
        return JointPath(s=s, q=self.q[sl], dq=self.dq[sl] * length,
                         dq_back=self.dq_back[sl] * length, ddq=self.ddq[sl] * length ** 2,
                         dp=self.dp[sl] * length, dp_back=self.dp_back[sl] * length,
                         ddp=self.ddp[sl] * length ** 2, feed=self.feed[lo:hi],
                         scale=self.scale * length)

    def nodes(self, index: np.ndarray) -> "JointPath":
        """The waypoints ``index`` (increasing, first and last included) as a coarser grid.

        Every row is the one of this path at that waypoint (its derivatives, its corner),
        ``s`` is unchanged, and each stage gets the feed of this path's first segment in it:
        a grid for toppra on which a constraint at a node is exactly the constraint at that
        waypoint of this path. The waypoints left out are not looked at.
        """
        return JointPath(s=self.s[index], q=self.q[index], dq=self.dq[index],
                         dq_back=self.dq_back[index], ddq=self.ddq[index], dp=self.dp[index],
                         dp_back=self.dp_back[index], ddp=self.ddp[index],
                         feed=self.feed[index[:-1]], scale=self.scale)


def joint_path(q: np.ndarray, p_tcp: np.ndarray, feed: np.ndarray) -> JointPath:
    """Build the piecewise-linear joint path of one run of feed moves.

    Parameters
    ----------
    q : ndarray, shape (m, 6)
        Joint waypoints [rad], zero-length moves already removed.
    p_tcp : ndarray, shape (m, 3)
        TCP positions at the waypoints, robot base frame [m].
    feed : ndarray, shape (m - 1,)
        Programmed TCP speed of each move [m/s].

    Returns
    -------
    JointPath
        s = cumulative ``max(TCP chord, JOINT_LENGTH_SCALE * max |Δq|)`` [m].
    """
    dq_seg = np.diff(q, axis=0)
    dp_seg = np.diff(p_tcp, axis=0)
    ds = path_steps(dq_seg, dp_seg)
    s = np.concatenate(([0.0], np.cumsum(ds)))
    dq, dq_back, ddq = _piecewise_derivatives(dq_seg / ds[:, None], ds)
    dp, dp_back, ddp = _piecewise_derivatives(dp_seg / ds[:, None], ds)
    return JointPath(s=s, q=q, dq=dq, dq_back=dq_back, ddq=ddq, dp=dp, dp_back=dp_back,
                     ddp=ddp, feed=np.asarray(feed, dtype=float))


def path_steps(dq_seg: np.ndarray, dp_seg: np.ndarray) -> np.ndarray:
    """Path-parameter length [m] of each move, ``max(TCP chord, JOINT_LENGTH_SCALE * max |Δq|)``,
    from its joint step ``dq_seg`` (k, 6) [rad] and TCP step ``dp_seg`` (k, 3) [m]."""
    return np.maximum(np.linalg.norm(dp_seg, axis=1), JOINT_LENGTH_SCALE * np.max(np.abs(dq_seg), axis=1))


def segment_ends(per_segment: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A value per segment (k, ...) at the nodes (k + 1, ...): that of the segment that starts
    at each node (the last node repeats its neighbour's) and that of the one that ends there
    (the first node repeats its neighbour's)."""
    return (np.concatenate((per_segment, per_segment[-1:])),
            np.concatenate((per_segment[:1], per_segment)))


def _piecewise_derivatives(d_seg: np.ndarray, ds: np.ndarray):
    """Forward and backward first derivatives and corner second derivatives at the nodes."""
    fwd, back = segment_ends(d_seg)
    corner = np.zeros_like(fwd)
    corner[1:-1] = (d_seg[1:] - d_seg[:-1]) / (0.5 * (ds[1:] + ds[:-1]))[:, None]
    return fwd, back, corner


def _check_grid(path: JointPath, gridpoints: np.ndarray) -> None:
    if gridpoints is path.s:
        return
    if len(gridpoints) != len(path.s) or not np.max(np.abs(gridpoints - path.s)) <= 1e-12:
        raise ValueError("the toppra grid must be the path's waypoints (JointPath.s)")


class _JointVelocity(LinearConstraint):
    """|q'(s)| sd <= dq_max on both segments that meet at each waypoint."""

    def __init__(self, dq_max: np.ndarray):
        super().__init__()
        self.dq_max = np.asarray(dq_max, dtype=float)
        self.dof = 6
        self._format_string = f"    Joint velocity limit [rad/s]: {self.dq_max}\n"

    def compute_constraint_params(self, path, gridpoints, *args, **kwargs):
        _check_grid(path, gridpoints)
        slope = np.maximum(np.abs(path.dq), np.abs(path.dq_back)) / self.dq_max
        xbound = np.zeros((len(gridpoints), 2))
        xbound[:, 1] = 1.0 / np.maximum(np.max(slope, axis=1), 1e-300) ** 2
        return None, None, None, None, None, None, xbound


class _JointAcceleration(LinearConstraint):
    """Joint acceleration limits at the corners and along the moves.

    At waypoint i: ``|q'_i| |sdd| + |q''_i| sd^2 <= ddq_max`` with the corner tangent
    ``q'_i = (dq_back + dq) / 2`` and the corner term ``q''_i`` (two linear rows, ``±``);
    and along the move that starts there (straight in q): ``|dq_i sdd| <= ddq_max``.
    Bounding the corner with both signs of ``sdd`` is slightly conservative, but it never
    pins the path acceleration at a corner: at the corner's speed limit ``sdd = 0`` is
    allowed, so the profile does not collapse right after a corner on the discrete grid.
    """

    def __init__(self, ddq_max: np.ndarray):
        super().__init__()
        self.ddq_max = np.asarray(ddq_max, dtype=float)
        self.dof = 6
        self.identical = True
        self._format_string = f"    Joint acceleration limit [rad/s^2]: {self.ddq_max}\n"
        # v = (corner with +sdd, corner with -sdd, along the move): |v_j| <= ddq_max, the last both signs
        eye = np.eye(6)
        self._F = np.zeros((24, 18))
        self._F[0:6, 0:6] = eye
        self._F[6:12, 6:12] = eye
        self._F[12:18, 12:18] = eye
        self._F[18:24, 12:18] = -eye
        self._g = np.tile(self.ddq_max, 4)
        self._F.flags.writeable = self._g.flags.writeable = False

    def compute_constraint_params(self, path, gridpoints, *args, **kwargs):
        _check_grid(path, gridpoints)
        tangent = 0.5 * (path.dq + path.dq_back)
        corner = np.abs(path.ddq)
        a = np.concatenate((tangent, -tangent, path.dq), axis=1)
        b = np.concatenate((corner, corner, np.zeros_like(corner)), axis=1)
        return a, b, np.zeros_like(a), self._F, self._g, None, None


class _TcpSpeed(LinearConstraint):
    """|p'(s)| sd <= min(feed, v_max) on both segments that meet at each waypoint."""

    def __init__(self, v_max: float):
        super().__init__()
        self.v_max = float(v_max)
        self._format_string = f"    TCP speed limit: feed, at most {self.v_max} m/s\n"

    def compute_constraint_params(self, path, gridpoints, *args, **kwargs):
        _check_grid(path, gridpoints)
        v_fwd, v_back = segment_ends(np.minimum(path.feed, self.v_max))
        ratio = np.maximum(np.linalg.norm(path.dp, axis=1) / v_fwd,
                           np.linalg.norm(path.dp_back, axis=1) / v_back)
        xbound = np.zeros((len(gridpoints), 2))
        with np.errstate(divide="ignore"):          # a move that only turns the tool: no bound (inf)
            xbound[:, 1] = 1.0 / np.maximum(ratio, 1e-300) ** 2
        return None, None, None, None, None, None, xbound


class _TcpAcceleration(LinearConstraint):
    """||p'(s) sdd + p''(s) sd^2|| <= a_max, inside a 16-gon inscribed in the circle.

    At a waypoint the TCP acceleration splits into a part along the corner tangent
    ``t = (dp_back + dp) / |dp_back + dp|``, at most ``α = |p'| |u| + |t·p''| x``, and a
    part across it, ``β = |p'' - (t·p'') t| x``; (α, β) must lie in the disc of radius
    ``a_max``. The first-quadrant facets of a 16-gon with vertices on the circle at
    ``θ = 2πk/16``, ``α cos θ_k + β sin θ_k <= a_max cos(π/16)`` with
    ``θ_k = 2π(k + 1/2)/16``, keep (α, β) inside the disc, give pure tangential (and pure
    centripetal) acceleration the full limit and give away at most 2 % elsewhere; ``|u|``
    is two rows, ``±u``. Along the straight move that starts at the waypoint,
    ``|dp| |u| <= a_max``.
    """

    N_FACETS = 16

    def __init__(self, a_max: float):
        super().__init__()
        self.a_max = float(a_max)
        self.identical = True
        self._format_string = f"    TCP acceleration limit: {self.a_max} m/s^2\n"

    def compute_constraint_params(self, path, gridpoints, *args, **kwargs):
        _check_grid(path, gridpoints)
        tangent = 0.5 * (path.dp + path.dp_back)
        speed = np.linalg.norm(tangent, axis=1)
        t = tangent / np.maximum(speed, 1e-300)[:, None]
        along = np.sum(t * path.ddp, axis=1)
        across = np.linalg.norm(path.ddp - along[:, None] * t, axis=1)
        zero = np.zeros_like(speed)
        # v = (α with +u, α with -u, β, along-move tangential acceleration)
        a = np.column_stack((speed, -speed, zero, np.linalg.norm(path.dp, axis=1)))
        b = np.column_stack((np.abs(along), np.abs(along), across, zero))
        theta = 2 * np.pi * (np.arange(self.N_FACETS // 4) + 0.5) / self.N_FACETS
        k = len(theta)
        F = np.zeros((2 * k + 2, 4))
        F[:k, 0], F[k:2 * k, 1] = np.cos(theta), np.cos(theta)
        F[:2 * k, 2] = np.tile(np.sin(theta), 2)
        F[-2, 3], F[-1, 3] = 1.0, -1.0
        g = np.concatenate((np.full(2 * k, self.a_max * np.cos(np.pi / self.N_FACETS)),
                            [self.a_max, self.a_max]))
        return a, b, np.zeros_like(a), F, g, None, None


def joint_velocity(profile) -> LinearConstraint:
    """Joint speed limits ``profile.dq_max`` (6,) [rad/s] along a :class:`JointPath`."""
    return _JointVelocity(profile.dq_max)


def joint_acceleration(profile) -> LinearConstraint:
    """Joint acceleration limits ``profile.ddq_max`` (6,) [rad/s^2], corners included."""
    return _JointAcceleration(profile.ddq_max)


def tcp_speed(v_max: float = np.inf) -> LinearConstraint:
    """TCP speed at most the programmed feed of each segment and at most ``v_max`` [m/s]."""
    return _TcpSpeed(v_max)


def tcp_acceleration(a_max: float) -> LinearConstraint:
    """TCP acceleration magnitude at most ``a_max`` [m/s^2] (tangential and centripetal)."""
    return _TcpAcceleration(a_max)

