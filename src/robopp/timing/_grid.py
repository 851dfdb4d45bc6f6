"""The toppra grid of a feed run, and the check of a speed profile at every waypoint.

A run's waypoints (its CL points, long moves split into pieces of at most ``MAX_STAGE``)
are the grid toppra needs wherever they are about ``MAX_STAGE`` apart or more: the sample
parts and ordinary CAM output keep exactly that grid. CL points much closer together (a
fine raster: moves shorter than :data:`DENSE_STEP`) add grid points the path does not
need, each one a step of toppra's Python loop. There :func:`coarse_grid` keeps one
waypoint per :data:`COARSE_STAGE` of path where the speed limit is flat, and every
waypoint where it is not:

* every waypoint where the feed changes and both ends of any move that is not dense;
* every waypoint within one speed ramp of either end of the run, where the speed rises
  from rest and falls to it, or of a kink (:data:`KINK`) of the speed limit at zero path
  acceleration (the maximum velocity curve of all the constraints, :func:`speed_limit`): a
  corner of the joint path, a joint speed limit taking over from the feed, where the profile
  dips. The ramp is ``x_top / (2 u_min)``, the distance in which the fastest speed any
  waypoint admits is reached at the lowest path acceleration any admits at rest
  (:func:`acceleration_limit`), at most ``COARSE_STAGE``, and one waypoint more: toppra gets
  the waypoints to brake into a dip and leave it, to start and to stop, as on the full grid.
  Where the limit varies smoothly, the check below refines the stages it needs.

On a coarser grid toppra keeps the constraints at its own grid points only. The profile on
the whole path follows from the one on the grid: toppra's stages have constant path
acceleration, so ``x = sd^2`` is linear in s across a stage (:func:`profile_at_waypoints`),
with the stage's acceleration on each of its moves. :func:`unverified_stages` then
evaluates every constraint toppra was given, in its canonical form, at every waypoint
toppra did not see, with that (u, x): joint speeds, TCP feed, joint (and TCP) accelerations
at the corners and along the moves. A stage where one does not hold is given back all its
waypoints (:func:`refine`) and toppra runs again, so the profile kept meets at every CL
point the constraints the full grid imposes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._constraints import MAX_STAGE, JointPath

__all__ = ["DENSE_STEP", "COARSE_STAGE", "mergeable_waypoints", "coarse_grid", "speed_limit",
           "acceleration_limit", "ConstraintRows", "constraint_rows", "profile_at_waypoints",
           "unverified_stages", "refine"]

#: Moves shorter than this [m of path parameter] are dense: more than three of them per
#: ``MAX_STAGE``. Only runs of dense moves are merged into coarser toppra stages; a path whose
#: moves are longer (the sample parts, 1.1 mm and more; hemming paths, 1 mm) keeps every
#: waypoint.
DENSE_STEP = MAX_STAGE / 3

#: Length [m of path parameter] of the stages dense moves are merged into. Where the speed
#: limit is flat the optimal profile is at it or on an acceleration ramp, both linear in
#: ``x = sd^2``, so a stage this long follows it as closely as stages of ``MAX_STAGE``.
COARSE_STAGE = 4 * MAX_STAGE

#: Relative tolerance of the check: a constraint holds at a waypoint when it holds to this
#: fraction of its limit (toppra's own profile on the full grid stays below every limit).
CHECK_TOLERANCE = 1e-9

#: Second difference of the speed limit over three neighbouring waypoints, relative to it,
#: above which the limit has a kink there (a corner of the joint path, a joint's speed limit
#: taking over from the feed); a limit that varies smoothly stays below it.
KINK = 1e-2


@dataclass(frozen=True, slots=True)
class ConstraintRows:
    """Every constraint of a run at every waypoint, in toppra's canonical form.

    Attributes
    ----------
    m : int
        Number of waypoints.
    linear : tuple of (Fa, Fb, room)
        One per constraint with linear rows, each (m, k): row r at waypoint i reads
        ``Fa[i, r] u + Fb[i, r] x <= room[i, r]`` (``F a``, ``F b`` and ``g - F c``).
    xbound, ubound : tuple of ndarray, shape (m, 2)
        Lower and upper bounds on ``x = sd^2`` and on ``u = sdd``, one per constraint with them.
    """

    m: int
    linear: tuple
    xbound: tuple
    ubound: tuple


def constraint_rows(path: JointPath, constraints) -> ConstraintRows:
    """The constraints at every waypoint of ``path``, as toppra gets them on the full grid."""
    params = [c.compute_constraint_params(path, path.s) for c in constraints]
    m = len(path.s)
    return ConstraintRows(
        m=m,
        linear=tuple((_times(F, a), _times(F, b), _room(F, c, g, m))
                     for a, b, c, F, g, _, _ in params if a is not None),
        xbound=tuple(p[6] for p in params if p[6] is not None),
        ubound=tuple(p[5] for p in params if p[5] is not None))


def _room(F: np.ndarray, c: np.ndarray, g: np.ndarray, m: int) -> np.ndarray:
    """``g - F c`` at every waypoint (m, k); where ``c`` is zero (every constraint of
    :mod:`._constraints`) that is ``g`` itself, broadcast, not a product and a new array."""
    return g - _times(F, c) if c.any() else np.broadcast_to(g, (m, F.shape[-2]))


def _times(F: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``F v`` at every waypoint: F (k, j) shared by all or (m, k, j), v (m, j) -> (m, k).

    A shared F is transposed into a contiguous copy first: OpenBLAS multiplies by a
    transposed view several hundred times slower on a few thousand rows.
    """
    return v @ np.ascontiguousarray(F.T) if F.ndim == 2 else np.einsum("nkj,nj->nk", F, v)


def mergeable_waypoints(path: JointPath) -> np.ndarray:
    """(m,) bool: waypoints between two dense moves of the same feed, not the second or the
    second last; all False for a path without dense moves."""
    dense = np.diff(path.s) < DENSE_STEP
    merge = np.zeros(len(path.s), dtype=bool)
    merge[2:-2] = dense[1:-2] & dense[2:-1] & (path.feed[1:-2] == path.feed[2:-1])
    return merge


def coarse_grid(path: JointPath, rows: ConstraintRows, merge: np.ndarray) -> np.ndarray:
    """Indices of the waypoints of ``path`` that toppra needs as grid points (see module doc).

    Parameters
    ----------
    path : JointPath
    rows : ConstraintRows
        The constraints at every waypoint (:func:`constraint_rows`).
    merge : ndarray, shape (m,), bool
        :func:`mergeable_waypoints` of the path.

    Returns
    -------
    ndarray, shape (k,), int
        Increasing, with the first and last waypoint.
    """
    x_max = speed_limit(rows)
    with np.errstate(divide="ignore", invalid="ignore"):
        ramp = np.max(x_max[np.isfinite(x_max)], initial=0.0) / (2 * np.min(acceleration_limit(rows)))
    reach = min(ramp, COARSE_STAGE)
    kink = np.zeros(len(x_max), dtype=bool)
    with np.errstate(invalid="ignore"):             # inf - inf where nothing bounds the speed
        kink[1:-1] = np.abs(x_max[:-2] - 2 * x_max[1:-1] + x_max[2:]) > KINK * x_max[1:-1]
    near = (path.s <= reach) | (path.s >= path.s[-1] - reach)
    changes = path.s[kink]
    if changes.size:
        after = np.searchsorted(changes, path.s)          # the first kink at or after each waypoint
        before, next_ = changes[np.maximum(after - 1, 0)], changes[np.minimum(after, changes.size - 1)]
        near |= np.minimum(np.abs(path.s - before), np.abs(next_ - path.s)) <= reach
    near[1:] |= near[:-1]                                  # and the first waypoint beyond
    near[:-1] |= near[1:]
    merge = merge & ~near
    band = np.floor(path.s / COARSE_STAGE)
    first_in_band = np.concatenate(([True], band[1:] != band[:-1]))
    return np.flatnonzero(~merge | first_in_band)


def speed_limit(rows: ConstraintRows) -> np.ndarray:
    """Largest ``x = sd^2`` each waypoint admits at zero path acceleration (the maximum
    velocity curve) under the constraints ``rows``; inf where none bounds it."""
    x_max = np.full(rows.m, np.inf)
    for xbound in rows.xbound:
        x_max = np.minimum(x_max, xbound[:, 1])
    for Fa, Fb, room in rows.linear:
        with np.errstate(divide="ignore", invalid="ignore"):
            x_max = np.minimum(x_max, np.where(Fb > 0, room / Fb, np.inf).min(axis=1))
    return x_max


def acceleration_limit(rows: ConstraintRows) -> np.ndarray:
    """Largest path acceleration ``|u| = |sdd|`` each waypoint admits at rest, of either sign,
    under the constraints ``rows``; inf where none bounds it."""
    u_max = np.full(rows.m, np.inf)
    for ubound in rows.ubound:
        u_max = np.minimum(u_max, np.minimum(ubound[:, 1], -ubound[:, 0]))
    for Fa, Fb, room in rows.linear:
        with np.errstate(divide="ignore", invalid="ignore"):
            u_max = np.minimum(u_max, np.where(Fa != 0, room / np.abs(Fa), np.inf).min(axis=1))
    return u_max


def profile_at_waypoints(path: JointPath, grid: np.ndarray, sd_grid: np.ndarray) -> np.ndarray:
    """Path speed [m/s of path parameter] at every waypoint of ``path`` from toppra's on ``grid``.

    ``sd^2`` is linear in s across each stage of the grid (constant path acceleration), so
    the waypoints inside a stage get ``sd = sqrt(x_k + (x_{k+1} - x_k) w)`` at their fraction
    ``w`` of the stage's length; the grid's own waypoints keep toppra's values.
    """
    x = sd_grid ** 2
    stage = np.repeat(np.arange(len(grid) - 1), np.diff(grid))
    start = path.s[grid[stage]]
    w = (path.s[:-1] - start) / (path.s[grid[stage + 1]] - start)
    sd = np.sqrt(np.append(x[stage] + w * (x[stage + 1] - x[stage]), x[-1]))
    sd[grid] = sd_grid
    return sd


def unverified_stages(path: JointPath, rows: ConstraintRows, sd: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Stages of ``grid`` (index k: waypoints ``grid[k]..grid[k+1]``) with a waypoint inside
    where the profile ``sd`` (m,) breaks a constraint of ``rows`` (:func:`constraint_rows`).

    At waypoint i, ``x = sd_i^2`` and ``u = (x_{i+1} - x_i) / (2 Δs_i)``, the acceleration of
    the move that starts there: ``F (a u + b x + c) <= g`` (all but the last waypoint),
    ``u`` within ``ubound`` and ``x`` within ``xbound``, each to :data:`CHECK_TOLERANCE`.
    """
    x = sd ** 2
    u = np.diff(x) / (2 * np.diff(path.s))
    broken = np.zeros(len(x), dtype=bool)
    for xbound in rows.xbound:
        broken |= _outside(x, xbound)
    for ubound in rows.ubound:
        broken[:-1] |= _outside(u, ubound[:-1])
    for Fa, Fb, room in rows.linear:
        lhs = Fa[:-1] * u[:, None] + Fb[:-1] * x[:-1, None]
        broken[:-1] |= np.any(lhs > room[:-1] + CHECK_TOLERANCE * np.abs(room[:-1]), axis=1)
    broken[grid] = False        # toppra kept every constraint at its own grid points
    return np.unique(np.searchsorted(grid, np.flatnonzero(broken), side="right") - 1)


def _outside(value: np.ndarray, bounds: np.ndarray) -> np.ndarray:
    """Where ``value`` (n,) lies outside ``bounds`` (n, 2) by more than :data:`CHECK_TOLERANCE`."""
    slack = CHECK_TOLERANCE * np.abs(bounds)
    return (value > bounds[:, 1] + slack[:, 1]) | (value < bounds[:, 0] - slack[:, 0])


def refine(grid: np.ndarray, stages: np.ndarray) -> np.ndarray:
    """``grid`` with every waypoint of the given stages added."""
    inside = np.zeros(grid[-1] + 2, dtype=int)
    np.add.at(inside, grid[stages], 1)
    np.add.at(inside, grid[stages + 1], -1)
    keep = np.cumsum(inside)[:-1] > 0
    keep[grid] = True
    return np.flatnonzero(keep)
