"""Time-optimal parametrisation of a feed run with toppra, on a grid chosen for it, in chunks.

toppra's reachability algorithm is run with its ``seidel`` solver on an explicit grid with
the path parameter normalised to [0, 1]: the backward pass of controllable sets, then the
greedy forward pass, as ``toppra.algorithm.TOPPRA.compute_parameterization`` makes them (the
same linear programs in the same order with the same safeguards, so the same profile to the
bit), driven on toppra's solver wrapper without the ``TOPPRA`` object's solver discovery on
every call and its bookkeeping at every stage (:func:`_reachability`; a test holds it to
``TOPPRA``). The grid is the run's waypoints, fewer where they are much denser than the path
needs (:func:`~robopp.timing._grid.coarse_grid`); the profile on a coarser grid is checked
at every waypoint against every constraint and the grid refined where one does not hold
(:mod:`robopp.timing._grid`), and a run that toppra cannot time on a coarser grid is timed,
or refused, on the full one.

Runs longer than one chunk are solved in overlapping windows: window k starts at the path
speed where window k-1 was cut and ends at rest; it is cut at the last node of its second
half where the solution touches the feasible speed limit (there the end of the window cannot
have influenced the speed, so the stitched profile equals the single-run optimum), or at
three quarters of the window when no such node exists (still feasible: the kept start speed
can always brake within the window, which the next window contains).
"""

from __future__ import annotations

import math

import numpy as np
import toppra.algorithm as ta
from toppra.algorithm import ParameterizationReturnCode
from toppra.constants import MAX_TRIES, SMALL, TINY
from toppra.solverwrapper.cy_seidel_solverwrapper import seidelWrapper

from ..errors import TimingError
from ._constraints import JointPath
from ._grid import (coarse_grid, constraint_rows, mergeable_waypoints, profile_at_waypoints, refine,
                    unverified_stages)
from ._status import TimingStatus

__all__ = ["parametrize", "WINDOW"]

#: Number of path stages toppra solves at once.
WINDOW = 2000
_TOUCH = 1e-4   # toppra stays a hair (~1e-6 relative) below active bounds
#: Refinements of a coarser grid before the run is timed on all its waypoints.
MAX_REFINEMENTS = 4
#: Largest fraction of the waypoints a coarser grid may keep: one that needs more saves less
#: than a second toppra pass after the check can cost, so the run is timed on all of them.
MAX_GRID_FRACTION = 0.2


def parametrize(path: JointPath, constraints, *, segment: str, window: int = WINDOW) -> np.ndarray:
    """Time-optimal path speed at the waypoints, rest to rest.

    Parameters
    ----------
    path : JointPath
        A whole run (``s`` in [m]).
    constraints : list of toppra constraints
        From :mod:`robopp.timing._constraints`.
    segment : str
        Where the run is, for messages (``"operation 2 'FINISH', points 17-4120"``).
    window : int
        Stages per toppra call (at least 8).

    Returns
    -------
    sd : ndarray, shape (m,)
        ds/dt at the waypoints [m/s of path parameter]; 0 at both ends. Every constraint
        holds at every waypoint, whatever grid toppra ran on.

    Raises
    ------
    TimingError
        When toppra finds the run uncontrollable or fails numerically (on the full grid).
    """
    sd = _on_coarser_grid(path, constraints, segment, window)
    return _solve(path, constraints, segment, window) if sd is None else sd


def _on_coarser_grid(path: JointPath, constraints, segment: str, window: int) -> np.ndarray | None:
    """The profile at every waypoint from toppra on :func:`coarse_grid`, refined until every
    constraint holds at every waypoint; None (time the run on all its waypoints) for a run
    without dense moves, when the grid keeps more than :data:`MAX_GRID_FRACTION` of them,
    when toppra fails or stops on it (the full grid then times the run or names the limit
    as it always did) or after :data:`MAX_REFINEMENTS`."""
    merge = mergeable_waypoints(path)
    if not merge.any():
        return None
    rows = constraint_rows(path, constraints)
    grid = coarse_grid(path, rows, merge)
    for _ in range(MAX_REFINEMENTS + 1):
        if len(grid) > MAX_GRID_FRACTION * len(path.s):
            return None
        try:
            sd_grid = _solve(path.nodes(grid), constraints, segment, window)
        except TimingError:
            return None
        if not np.all(sd_grid[1:-1] > 0):
            return None
        sd = profile_at_waypoints(path, grid, sd_grid)
        stages = unverified_stages(path, rows, sd, grid)
        if not stages.size:
            return sd
        grid = refine(grid, stages)
    return None


def _solve(path: JointPath, constraints, segment: str, window: int) -> np.ndarray:
    """toppra's profile on the grid ``path.s``, in windows of ``window`` stages."""
    n_stages = len(path.s) - 1
    sd = np.zeros(n_stages + 1)
    lo, sd_lo = 0, 0.0
    while True:
        hi = min(lo + window, n_stages)
        part = path.chunk(lo, hi)
        code, sd_part = _reachability(constraints, part, sd_lo / part.scale)
        if code != ParameterizationReturnCode.Ok:
            raise TimingError(segment, _status(code), _detail(path, constraints, lo, hi))
        sd_part = sd_part * part.scale
        if hi == n_stages:
            sd[lo:] = sd_part
            return sd
        cut = _cut(part, constraints, sd_part, window)
        sd[lo:lo + cut + 1] = sd_part[:cut + 1]
        lo, sd_lo = lo + cut, sd_part[cut]


def _reachability(constraints, path: JointPath,
                  sd_start: float) -> tuple[ParameterizationReturnCode, np.ndarray | None]:
    """toppra's time-optimal profile on the grid ``path.s`` from ``sd_start`` to rest.

    What ``TOPPRA(constraints, path, gridpoints=path.s, solver_wrapper="seidel")
    .compute_parameterization(sd_start, 0.0)`` gives as ``(return_code, sd_vec)``, to the bit.

    Returns
    -------
    code : ParameterizationReturnCode
    sd : ndarray, shape (m,)
        Path speed at the grid points [units of s per s]; None unless ``code`` is ``Ok``
        or ``ErrUnknown`` (NaN where the forward pass gave up).
    """
    solver = seidelWrapper(constraints, path, path.s, solve_lp1d=True)
    K = _controllable_sets(solver)
    x_start = sd_start ** 2
    if K is None or x_start + SMALL < K[0, 0] or K[0, 1] + SMALL < x_start:
        return ParameterizationReturnCode.FailUncontrollable, None
    sd = np.sqrt(_forward_pass(solver, K, x_start))
    return (ParameterizationReturnCode.ErrUnknown if np.isnan(sd).any() else ParameterizationReturnCode.Ok), sd


def _controllable_sets(solver) -> np.ndarray | None:
    """(N + 1, 2) lowest and highest ``x = sd^2`` from which rest at the end is reachable
    (toppra's ``compute_controllable_sets(0, 0)``); None where one cannot be computed."""
    n_stages = solver.get_no_stages()
    g_upper = np.zeros(solver.get_no_vars())
    g_upper[0], g_upper[1] = 1e-9, -1.0
    g_lower = -g_upper
    K = np.zeros((n_stages + 1, 2))
    solver.setup_solver()
    for i in range(n_stages - 1, -1, -1):
        x_next_low, x_next_high = K[i + 1]
        x_high = solver.solve_stagewise_optim(i, None, g_upper, np.nan, np.nan, x_next_low, x_next_high)[1]
        x_low = solver.solve_stagewise_optim(i, None, g_lower, np.nan, np.nan, x_next_low, x_next_high)[1]
        if math.isnan(x_low) or math.isnan(x_high):
            return None
        K[i] = max(x_low, 0.0), x_high
    solver.close_solver()
    return K


def _forward_pass(solver, K: np.ndarray, x_start: float) -> np.ndarray:
    """(N + 1,) ``x = sd^2``: the greedy forward pass of toppra's ``compute_parameterization``
    (the largest path acceleration that stays controllable, each step a hair below it; a
    step the solver cannot take is retried from a slightly lower speed, up to toppra's
    ``MAX_TRIES``, then the rest is NaN)."""
    n_stages = solver.get_no_stages()
    deltas = solver.get_deltas()
    g = np.zeros(solver.get_no_vars())
    g[1] = -1.0
    xs = np.zeros(n_stages + 1)
    xs[0] = x_start
    tries, i = 0, 0
    solver.setup_solver()
    while i < n_stages:
        g[0] = -2 * deltas[i]
        u = solver.solve_stagewise_optim(i, None, g, xs[i], xs[i], K[i + 1, 0], K[i + 1, 1])[0]
        if math.isnan(u):
            if tries == MAX_TRIES:
                xs[i + 1:] = np.nan
                break
            xs[i] = max(xs[i] - TINY, 0.999 * xs[i])
            tries += 1
            continue
        tries = 0
        x_next = xs[i] + 2 * deltas[i] * u
        x_next = max(x_next - TINY, 0.9999 * x_next)
        xs[i + 1] = min(K[i + 1, 1], max(K[i + 1, 0], x_next))
        i += 1
    solver.close_solver()
    return xs


def _cut(part: JointPath, constraints, sd_part: np.ndarray, window: int) -> int:
    """Last node of the window's second half where the speed touches its feasible maximum."""
    first = window // 2
    half = part.chunk(first, len(part.s) - 1)
    algo = ta.TOPPRA(constraints, half, gridpoints=half.s, solver_wrapper="seidel")
    x_max = algo.compute_feasible_sets()[:, 1] * half.scale ** 2
    touching = np.flatnonzero(sd_part[first:-1] ** 2 >= (1 - _TOUCH) * x_max[:-1])
    return first + int(touching[-1]) if touching.size else (3 * window) // 4


def _status(code: ParameterizationReturnCode) -> str:
    if code == ParameterizationReturnCode.FailUncontrollable:
        return TimingStatus.UNCONTROLLABLE.value
    return f"{TimingStatus.NUMERICAL.value} ({code.value})"


def _detail(path: JointPath, constraints, lo: int, hi: int) -> str:
    """Name the first node where a limit alone admits no speed, and that limit."""
    part = path.chunk(lo, hi)
    first_bad = {}
    for c in constraints:
        alone = ta.TOPPRA([c], part, gridpoints=part.s, solver_wrapper="seidel")
        x_range = alone.compute_feasible_sets()
        bad = np.flatnonzero(np.isnan(x_range).any(axis=1) | (x_range[:, 1] < 0))
        if bad.size:
            first_bad[c._format_string.strip()] = int(bad[0])
    if not first_bad:
        return f"stages {lo}-{hi} of the run: the limits together admit no speed profile"
    node = min(first_bad.values())
    names = "; ".join(name for name, i in first_bad.items() if i == node)
    return f"node {lo + node} of the run: infeasible under {names}"
