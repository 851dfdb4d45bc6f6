"""Program points matched to the CL points they came from, and the deviation limits of each point.

Three ways, tried in order (:func:`match_toolpath`): point by point when the counts agree; the
CL points in order with other program points between them (a rapid's via points), each of
those measured against its own CL segment (:func:`ordered_segments`); else every program
point against the nearest segment of the CL polyline (:func:`nearest_segment_deviation`).
Lengths [m], angles [rad]; poses in the workpiece frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from robopp.limits import Limits
from robopp.toolpath import Toolpath

__all__ = ["Deviation", "match_toolpath", "nearest_segment_deviation", "ordered_segments", "nearest_segment",
           "ORDERED_MATCH_TOL", "LONG_SEGMENTS", "JACOBIAN_CHUNK"]

#: A program point this close [m] to the next CL point is that point (:func:`ordered_segments`).
ORDERED_MATCH_TOL = 1e-4
#: Relative difference [1] below which :func:`ordered_segments` compares two distances, or a distance
#: and the tolerance, again with :func:`math.dist` (numpy's norm is within a few units in the last
#: place of it), and differences [m] so small (their squares underflow) that it does too.
DIST_ROUNDING, TINY_DIST = 1e-13, 1e-100
#: Long CL segments every program point is also matched against (:func:`nearest_segment_deviation`).
LONG_SEGMENTS = 256
#: Configurations whose TCP Jacobians (:func:`quantisation_error`) are taken at once (~7 MB of
#: intermediate arrays, against ~1.5 KB a point for all at once).
JACOBIAN_CHUNK = 4096


@dataclass(frozen=True, slots=True)
class Deviation:
    """How far each program point is from the CL points, and what it may be.

    Attributes
    ----------
    position_error, axis_error : ndarray, shape (n,)
        Distance [m] and tool-axis angle [rad] from the matched CL point or segment.
    position_tol, angle_tol : ndarray, shape (n,)
        The limits of each point [m], [rad] (:func:`deviation_limits`).
    matched : ndarray, shape (n,), int
        The CL point whose move each program point is matched to (for its CAM feed).
    matching : str
        How the points were matched, for the report.
    notes : tuple of str
        What the reader should know about the matching.
    tol_range : dict of str to (float, float)
        Smallest and largest ``position_tol`` [m] of the pulse and joint positions, by kind
        (:func:`limit_notes`).
    """

    position_error: np.ndarray
    axis_error: np.ndarray
    position_tol: np.ndarray
    angle_tol: np.ndarray
    matched: np.ndarray
    matching: str
    notes: tuple[str, ...]
    tol_range: dict


def match_toolpath(profile, q: np.ndarray, T_user_tcp: np.ndarray, toolpath: Toolpath, point_kinds: np.ndarray,
                   limits: Limits) -> Deviation:
    """Match the program's TCP poses to the CL points and measure the deviation against its limits.

    Parameters
    ----------
    profile : Profile
        The robot and its cell.
    q : ndarray, shape (n, 6)
        Joint values [rad], URDF convention.
    T_user_tcp : ndarray, shape (n, 4, 4)
        TCP poses in the workpiece frame [m].
    toolpath : Toolpath
        The CL points.
    point_kinds : ndarray, shape (n,), str
        ``"pulse"``, ``"joint"`` or ``"cartesian"``: how each position is written.
    limits : Limits
        ``position_tol`` and ``angle_tol``.
    """
    from robopp.verify import deviation_from_toolpath

    n = len(T_user_tcp)
    axis_per_m = np.zeros(n)            # how a position error turns the interpolated CL axis [rad/m]
    notes = []
    if n == toolpath.n_points:
        position_error, axis_error = deviation_from_toolpath(T_user_tcp, toolpath)
        matched, matching = np.arange(n), "point by point"
    elif (ordered := ordered_segments(T_user_tcp, toolpath, ORDERED_MATCH_TOL)) is not None:
        start, exact = ordered
        position_error, axis_error, matched = nearest_segment(T_user_tcp, toolpath, start=start[:, None])
        position_error[exact], axis_error[exact] = deviation_from_toolpath(T_user_tcp[exact], toolpath)
        matched[exact] = np.arange(toolpath.n_points)
        # between CL points the axis is interpolated by the position along the segment, so a
        # position off by dp turns it by (the segment's axis turn / its length) × dp
        seg = np.linalg.norm(np.diff(toolpath.p, axis=0), axis=1)
        turn = np.arccos(np.clip(np.sum(toolpath.axis[1:] * toolpath.axis[:-1], axis=1), -1.0, 1.0))
        axis_per_m = np.where(exact, 0.0, turn[start] / np.maximum(seg[start], 1e-9))
        matching = f"CL points in order, {n - toolpath.n_points} program points between them"
        notes.append(f"the program has {n - toolpath.n_points} points more than the CL file, between its "
                     f"points in order (via points of rapids); each is measured against its CL segment")
    else:
        position_error, axis_error, matched = nearest_segment(T_user_tcp, toolpath)
        matching = f"nearest CL segment (program {n} points, CL {toolpath.n_points} points)"
        notes.append(f"point counts differ: each program point is matched to the nearest CL segment "
                     f"({n} program points, {toolpath.n_points} CL points)")
    position_tol, angle_tol, tol_range = deviation_limits(profile, q, point_kinds, limits)
    return Deviation(position_error, axis_error, position_tol, angle_tol + axis_per_m * position_tol, matched,
                     matching, tuple(notes), tol_range)


#: What a pulse and a joint position may be off by (:func:`deviation_limits`), for the notes.
QUANTISED = {"pulse": "half a pulse", "joint": "half of 0.001°"}


def deviation_limits(profile, q: np.ndarray, point_kinds: np.ndarray, limits: Limits
                     ) -> tuple[np.ndarray, np.ndarray, dict]:
    """Position [m] and angle [rad] limits of each point, and the smallest and largest position limit
    [m] of each kind of position there is among the pulse and joint ones (:func:`limit_notes`).

    ``limits.position_tol`` and ``angle_tol``; a pulse position is exact to half a pulse per
    joint (tighter than the limits: that is its limit), a joint position may be off by half its
    last printed digit (0.001°) per joint (the limit is widened to that); both through the TCP
    Jacobian (:func:`quantisation_error`).
    """
    n = len(q)
    position_tol, angle_tol = np.full(n, limits.position_tol), np.full(n, limits.angle_tol)
    tol_range = {}
    for kind_of in QUANTISED:
        at = point_kinds == kind_of
        if not at.any():
            continue
        at = slice(None) if at.all() else at       # the joints as they are, not a copy of them
        if kind_of == "pulse":      # pulse programs are exact to half a pulse, tighter than the limits
            step = 0.5 * np.radians(1.0 / np.asarray(profile.pulses_per_degree, float))
            position_tol[at], angle_tol[at] = quantisation_error(profile, q[at], step)
        else:
            qp, qa = quantisation_error(profile, q[at], np.full(6, 0.5 * np.radians(1e-3)))
            position_tol[at], angle_tol[at] = np.maximum(position_tol[at], qp), np.maximum(angle_tol[at], qa)
        position_tol[at], angle_tol[at] = position_tol[at] + 1e-9, angle_tol[at] + 1e-9
        tol_range[kind_of] = (position_tol[at].min(), position_tol[at].max())
    return position_tol, angle_tol, tol_range


def limit_notes(tol_range: dict) -> list[str]:
    """A note per kind of position of ``tol_range`` (:attr:`Deviation.tol_range`), in the order of
    :data:`QUANTISED`."""
    return [f"deviation limits of {kind_of} positions are {QUANTISED[kind_of]} per joint through the Jacobian "
            f"({1e3 * tol_range[kind_of][0]:.4f}..{1e3 * tol_range[kind_of][1]:.4f} mm)"
            for kind_of in QUANTISED if kind_of in tol_range]


def quantisation_error(profile, q: np.ndarray, step: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position [m] and angle [rad] error of the TCP that a rounding of ``step`` (6,) [rad] per joint can make.

    The Jacobians are taken :data:`JACOBIAN_CHUNK` configurations at a time (each row its own, so
    the same numbers, in bounded memory); the sums over the joints are one product over all points,
    whose rounding depends on how the rows are grouped.
    """
    from robopp.robot.cell import jacobian_tcp

    linear, angular = np.empty((len(q), 6)), np.empty((len(q), 6))
    for start in range(0, len(q), JACOBIAN_CHUNK):
        J = jacobian_tcp(profile.kinematics, q[start:start + JACOBIAN_CHUNK], profile.T_flange_tcp)
        linear[start:start + len(J)] = np.linalg.norm(J[:, :3, :], axis=1)
        angular[start:start + len(J)] = np.linalg.norm(J[:, 3:, :], axis=1)
    return linear @ step, angular @ step


def nearest_segment_deviation(T_user_tcp: np.ndarray, toolpath: Toolpath, *, k: int = 8
                              ) -> tuple[np.ndarray, np.ndarray]:
    """Deviation of each TCP pose from the nearest segment of the CL polyline.

    For programs whose points are not the CL points one to one (another post-processor's
    output, arcs expanded differently). The tool axis is interpolated linearly along the
    segment at the foot of the perpendicular and normalised.

    Parameters
    ----------
    T_user_tcp : ndarray, shape (n, 4, 4)
        TCP poses in the workpiece frame [m].
    toolpath : Toolpath
        CL points (m >= 1 of them), workpiece frame [m].
    k : int
        Nearest CL vertices whose adjacent segments are tried.

    Returns
    -------
    position_error : ndarray, shape (n,)
        Distance to the nearest segment [m].
    axis_error : ndarray, shape (n,)
        Angle between the TCP z axis and minus the interpolated CL axis [rad].
    """
    position_error, axis_error, _ = nearest_segment(T_user_tcp, toolpath, k=k)
    return position_error, axis_error


def ordered_segments(T_user_tcp: np.ndarray, toolpath: Toolpath, tol: float):
    """Match a program whose points are the CL points in order (within ``tol`` [m]), with other
    points between them (a rapid's via points); None when it is not such a program.

    Returns (start, exact): ``start`` (n,) the CL segment each program point is measured
    against, ``exact`` (n,) bool, True where the program point is the CL point ``start + 1``
    (or 0 for the first). A program that crosses its own path is then not matched to the wrong pass.

    The rule walks the program with a pointer to the next CL point (:func:`_walk_in_order`). Its
    result is found as a whole: the program points within ``tol`` of any CL point are taken as the
    CL points, and the walk's decision at every point, with the pointer that gives, is checked to be
    that (:func:`_walk_agrees`); a program for which it is not (CL points closer together than
    ``tol``, or no match) is walked point by point.
    """
    from scipy.spatial import cKDTree

    p, x = np.asarray(toolpath.p, float), T_user_tcp[:, :3, 3]
    m, n = len(p), len(x)
    if m < 2 or n < m:
        return None
    exact = np.isfinite(cKDTree(p).query(x, distance_upper_bound=tol)[0])
    pointer = np.cumsum(exact) - exact                  # the next CL point when the walk reaches each point
    if pointer[-1] + exact[-1] == m and (_walk_agrees(x, p, exact, pointer, tol)
                                         or _each_in_turn(x, p, exact, pointer, tol)):
        return np.where(exact, np.maximum(pointer - 1, 0), pointer - 1), exact
    return _walk_in_order(x, p, tol)


def _each_in_turn(x: np.ndarray, p: np.ndarray, exact: np.ndarray, pointer: np.ndarray, tol: float) -> bool:
    """Whether the program points within ``tol`` of a CL point, as many as there are CL points, are
    the CL points in turn (each within ``tol`` of its own) and the others lie between them: the match
    when CL points lie closer together than the written positions' rounding (near-duplicates microns
    apart written as pulses), where the walk's nearer-next rule can take a CL point's program point
    for a via point."""
    m = len(p)
    if not (np.all(pointer[~exact] > 0) and np.all(pointer[~exact] < m)):
        return False
    return all(math.dist(a, b) <= tol for a, b in zip(x[exact].tolist(), p.tolist()))


def _walk_in_order(x: np.ndarray, p: np.ndarray, tol: float):
    """:func:`ordered_segments` one program point at a time: a point within ``tol`` of the next CL
    point is that point, unless the next program point is closer still (points split on a segment
    can lie closer together than tol); any other lies between the CL points before and after it."""
    m, n = len(p), len(x)
    xs, ps = x.tolist(), p.tolist()
    start, exact = np.empty(n, int), np.zeros(n, bool)
    c = 0
    for i in range(n):
        if c < m and _is_the_point(xs[i], xs[i + 1] if i + 1 < n else None, ps[c], tol):
            start[i], exact[i] = max(c - 1, 0), True
            c += 1
        elif 0 < c < m:
            start[i] = c - 1                # between CL points c - 1 and c
        else:
            return None
    return (start, exact) if c == m else None


def _is_the_point(x_i, x_next, p_c, tol: float) -> bool:
    """The walk's decision: program point ``x_i`` (3,) is CL point ``p_c`` (3,) [m] (``x_next``: the
    next program point, None at the end)."""
    d = math.dist(x_i, p_c)
    return d <= tol and not (x_next is not None and math.dist(x_next, p_c) < d)


def _walk_agrees(x: np.ndarray, p: np.ndarray, exact: np.ndarray, pointer: np.ndarray, tol: float) -> bool:
    """Whether :func:`_walk_in_order`, at each program point with CL pointer ``pointer`` (n,), decides
    ``exact`` (n,) there and goes on; then (by induction over the points) it gives that match."""
    m = len(p)
    between = ~exact
    if not (np.all(pointer[between] > 0) and np.all(pointer < m)):
        return False
    p_c = p[pointer]
    diff, diff_next = x - p_c, x[1:] - p_c[:-1]
    d = np.linalg.norm(diff, axis=1)
    d_next = np.r_[np.linalg.norm(diff_next, axis=1), np.inf]
    decided = (d <= tol) & ~(d_next < d)
    # numpy's norm and math.dist may differ in the last bits: where that could change a comparison,
    # or where the squares underflow, the decision is math.dist's
    tiny = _underflows(diff)
    tiny[:-1] |= _underflows(diff_next)
    doubtful = ((np.abs(d - tol) <= DIST_ROUNDING * tol) | (np.abs(d_next - d) <= DIST_ROUNDING * d) | tiny
                | ~np.isfinite(d))
    n = len(x)
    for i in np.flatnonzero(doubtful):
        decided[i] = _is_the_point(x[i].tolist(), x[i + 1].tolist() if i + 1 < n else None, p_c[i].tolist(), tol)
    return bool(np.array_equal(decided, exact))


def _underflows(diff: np.ndarray) -> np.ndarray:
    """(k,) whether a difference vector (k, 3) [m] is not zero but all its components are below
    :data:`TINY_DIST` (its squares would underflow)."""
    largest = np.abs(diff).max(axis=1, initial=0.0)
    return (largest > 0.0) & (largest < TINY_DIST)


def nearest_segment(T_user_tcp: np.ndarray, toolpath: Toolpath, *, k: int = 8, start: np.ndarray | None = None
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`nearest_segment_deviation` and, per pose, the CL point its move is matched to.

    That point is the nearest segment's end (the CL move arriving there), or its start when the
    foot of the perpendicular is the start itself. ``start`` (n, c): the candidate segments of
    each pose (default: :func:`candidate_segments`).
    """
    p, axis = np.asarray(toolpath.p, float), np.asarray(toolpath.axis, float)
    x = T_user_tcp[:, :3, 3]
    z = T_user_tcp[:, :3, 2]
    m = len(p)
    if m == 0 or len(x) == 0:
        return np.zeros(len(x)), np.zeros(len(x)), np.zeros(len(x), int)
    if start is None:
        start = candidate_segments(p, x, k)
    a = p[start]                                        # (n, c, 3)
    b = p[np.minimum(start + 1, m - 1)]
    d = b - a
    dd = np.einsum("ncj,ncj->nc", d, d)
    t = np.where(dd > 0, np.einsum("ncj,ncj->nc", x[:, None, :] - a, d) / np.where(dd > 0, dd, 1.0), 0.0)
    t = np.clip(t, 0.0, 1.0)
    foot = a + t[..., None] * d
    dist = np.linalg.norm(x[:, None, :] - foot, axis=2)
    best = np.argmin(dist, axis=1)
    rows = np.arange(len(x))
    s, tb = start[rows, best], t[rows, best]
    axis_at = (1 - tb)[:, None] * axis[s] + tb[:, None] * axis[np.minimum(s + 1, m - 1)]
    axis_at /= np.linalg.norm(axis_at, axis=1, keepdims=True)
    cosine = np.clip(np.einsum("ni,ni->n", z, -axis_at), -1.0, 1.0)
    axis_error = np.arctan2(np.linalg.norm(np.cross(z, -axis_at), axis=1), cosine)
    matched = np.where(tb > 0.0, np.minimum(s + 1, m - 1), s)
    return dist[rows, best], axis_error, matched


def candidate_segments(p: np.ndarray, x: np.ndarray, k: int) -> np.ndarray:
    """(n, c) CL segments (by start index) each of the points ``x`` (n, 3) [m] is tried against: those
    at its ``k`` nearest CL points ``p`` (m, 3), and the long ones (a point in the middle of a long
    segment, a rapid, can be far from both its ends): longer than 10 × the median, at most
    :data:`LONG_SEGMENTS` of them."""
    from scipy.spatial import cKDTree

    m = len(p)
    if m == 1:
        return np.zeros((len(x), 1), int)
    _, near = cKDTree(p).query(x, k=min(k, m))
    near = np.asarray(near).reshape(len(x), -1)
    start = np.clip(np.concatenate([near - 1, near], axis=1), 0, m - 2)
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
    long = np.flatnonzero(seg > 10 * np.median(seg))
    long = long[np.argsort(seg[long])[::-1][:LONG_SEGMENTS]]
    if len(long):
        start = np.concatenate([start, np.broadcast_to(long, (len(x), len(long)))], axis=1)
    return start
