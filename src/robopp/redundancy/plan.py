"""The planner's entry: :func:`select_poses` (γ and the IK branch at every CL point, for each
objective of :mod:`robopp.redundancy`), :func:`path_optimum` (its exact reference) and the
:class:`PoseSelection` they return.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from robopp.errors import ReachError, RobotppError, StepBoundError
from robopp.limits import DEFAULT_LIMITS, Limits
from robopp.redundancy.dp import _MAX_SHIFT, _STIFFNESS, ROTATION_COST, SMOOTHNESS, _sample_points, _solve_run
from robopp.redundancy.messages import (_death_reason, _fine_error, _fixed_text, _flat_warning,
                                        _least_turning_warning, _listing, _margin_warnings, _operation_name, _reason,
                                        _reconfiguration, _swing_warnings)
from robopp.redundancy.problem import (TcpPoses, _evaluate, _make_problem, _moves, _rapid_excess,
                                       _stiffness_index, feed_directions)
from robopp.redundancy.repair import _fewer_turns, _fine_repaired
from robopp.redundancy.turns import _fine
from robopp.robot.kinematics import wrap_angle
from robopp.toolpath import MotionKind, Toolpath

OBJECTIVES = ("stiffness", "stiffness-min", "min-rotation", "fixed")
#: Points the dynamic programme solves as one chain at most: a longer path is planned a stretch of
#: whole moves at a time, each from the pose and γ the one before ends on (its memory is that of
#: a stretch, not of the path)
STRETCH_POINTS = 50_000
MAX_GAMMA_STEP = math.radians(10.0)          # default largest change of γ between neighbours of a cut [rad]
_OPEN_SHIFT = 12                             # grid steps of γ per DP step without a bound on γ's step (path_optimum)


@dataclass(frozen=True)
class PoseSelection:
    """Chosen robot poses along a toolpath.

    Attributes
    ----------
    q : ndarray, shape (n, 6)
        Joint values [rad], URDF convention, inside the profile limits (joints with more than
        360° of range already on the turn the robot runs).
    gamma : ndarray, shape (n,)
        Rotation of the TCP frame about the tool axis [rad], normalised to [-pi, pi).
    branch : ndarray, shape (n,), int
        IK branch (order of :func:`robopp.robot.kinematics.ik`); changes only at rapids, and
        only where the path ahead is infeasible on it.
    H : ndarray, shape (n,)
        Feed-direction stiffness 1 / ||C_xx r̂|| [N/m] at the chosen poses.
    T_user_tcp : TcpPoses, shape (n, 4, 4)
        TCP poses in the workpiece frame [m] (in the base frame: :attr:`T_base_tcp`), indexed like
        an array and made a block of rows at a time (:class:`robopp.redundancy.problem.TcpPoses`).
    T_base_workpiece : ndarray, shape (4, 4)
        The workpiece frame in the base frame [m] the poses were chosen in.
    feed_dir : ndarray, shape (n, 3)
        Unit direction r̂ (workpiece frame) in which H is measured: the feed direction, or
        ``stiff_dir`` when given.
    objective : str
        The objective asked for (see module docstring).
    warnings : list of str
        Things the caller should tell the user (e.g. a fall-back to min-rotation).
    limits : Limits
        The limits the poses were chosen within (:mod:`robopp.limits`).
    map_index : ndarray, shape (m,), int
        Point indices of the γ map's columns (the DP samples).
    map_gamma : ndarray, shape (g,)
        γ grid [rad] of the map.
    map_H : ndarray, shape (m, g)
        H [N/m] in the branch chosen at each sample; NaN where the pose is infeasible.
    rapid_deviation : ndarray, shape (n,)
        At each point reached by a rapid: the largest distance [m] of the TCP from the
        straight segment while the controller runs the rapid as a joint move (sampled); NaN
        at the other points and at a first point.
    """

    q: np.ndarray
    gamma: np.ndarray
    branch: np.ndarray
    H: np.ndarray
    T_user_tcp: np.ndarray
    T_base_workpiece: np.ndarray
    feed_dir: np.ndarray
    objective: str
    warnings: list = field(default_factory=list)
    limits: Limits = DEFAULT_LIMITS
    map_index: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    map_gamma: np.ndarray = field(default_factory=lambda: np.zeros(0))
    map_H: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    rapid_deviation: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def T_base_tcp(self) -> np.ndarray:
        """TCP poses in the base frame (n, 4, 4) [m] (made when asked: 128 bytes a point)."""
        return self.T_base_workpiece @ self.T_user_tcp

    @property
    def max_joint_step(self) -> float:
        """The joint-step bound [rad] per point up to ``limits.step_length`` of travel, per step beyond."""
        return self.limits.max_joint_step



def select_poses(profile, toolpath: Toolpath, *, objective: str = "stiffness", gamma: float = 0.0,
                 stiff_dir=None, limits: Limits | None = None, n_gamma: int = 72, rotation_cost: float | None = None,
                 smoothness: float | None = None, branches=None, home=None,
                 sample_spacing: float = 0.01, sample_angle: float = math.radians(3.0),
                 refine: bool = True, gamma_map: bool = True,
                 max_gamma_step: float | None = MAX_GAMMA_STEP) -> PoseSelection:
    """Choose γ and the IK branch at every CL point.

    Parameters
    ----------
    profile : robopp.robot.profile.Profile
        Kinematics, limits, joint stiffness, workpiece frame and TCP.
    toolpath : Toolpath
        CL points in the workpiece frame.
    objective : {"stiffness", "stiffness-min", "min-rotation", "fixed"}
        See :mod:`robopp.redundancy`.
    gamma : float or array_like, shape (n,)
        γ [rad] for ``"fixed"`` (one per point: a frame the process fixes, e.g. a hemming
        roller rolling along the path); the start value for ``"min-rotation"`` (and for moves
        where γ does not change the arm's pose); the grid of the dynamic programme contains it.
        With ``"fixed"`` and ``stiff_dir``, the branch of an operation is the stiffest along
        ``stiff_dir`` of those feasible at every point (else the one nearest ``home``).
    stiff_dir : array_like, shape (3,) or (n, 3), optional
        Direction(s) (workpiece frame, any length) to be stiff in instead of the feed direction.
    limits : robopp.limits.Limits, optional
        The joint-step bound (:func:`robopp.limits.step_bound`), joint limits and singularity
        floors (hard), margins (soft, :func:`robopp.limits.margin_cost`) and rapid corridor;
        default :data:`robopp.limits.DEFAULT_LIMITS`.
    n_gamma : int
        Grid size of γ over one turn for the dynamic programme (72: 5° steps).
    rotation_cost, smoothness : float, optional
        Penalties on changes of γ in units of the normalised objective (H over its largest
        feasible value along the move, summed over points): per radian of rotation, and per
        (radian per point)² at each point (keeps the rate of γ even). Default 0.3 and 0.1 for
        the stiffness objectives (priced in :mod:`robopp.redundancy`), 10 and 2.5 for
        ``"min-rotation"`` and ``"fixed"``, where they are the whole objective.
    branches : sequence of int, optional
        IK branches allowed (order of :func:`robopp.robot.kinematics.ik`); default the four
        with the shoulder in front (0-3; the back-shoulder poses reach over the robot's top:
        ``range(8)`` to allow them). The branch changes (at a rapid, with a warning) only where
        the path ahead is infeasible on it.
    home : array_like, shape (6,), optional
        Joint values [rad] that break ties between branches (default: mid-range).
    sample_spacing, sample_angle : float
        DP sample spacing along the path [m] and in tool-axis turn [rad]; 0, 0: every point.
    refine : bool
        ``"stiffness"``: γ off the grid, at the vertex of a parabola through H at the chosen cell.
    gamma_map : bool
        Fill the ``map_*`` fields (``"fixed"``, ``"min-rotation"``: H of every grid pose, slower).
    max_gamma_step : float or None
        For the stiffness objectives, the largest change of γ [rad] between neighbouring points
        of a cut (10°: no jumps of the spindle about its axis); None: only the joint-step bound
        (γ may turn by up to 60° per DP step instead of 15°), as in :func:`path_optimum`.

    Returns
    -------
    PoseSelection

    Raises
    ------
    ReachError
        A point outside the reach or the limits for every allowed γ and branch (``"fixed"``: at
        ``gamma``), or a stretch where no choice keeps the joint-step bound; the message names
        the point, its source line and the limit.
    RobotppError
        Unknown objective, or ``stiff_dir`` of the wrong shape or zero length.
    """
    if objective not in OBJECTIVES:
        raise RobotppError(f"objective must be one of {', '.join(OBJECTIVES)}, got {objective!r}")
    stiff = objective in _STIFFNESS
    kw = dict(gamma=gamma, stiff_dir=stiff_dir, limits=limits, n_gamma=n_gamma,
              rotation_cost=ROTATION_COST[stiff] if rotation_cost is None else rotation_cost,
              smoothness=SMOOTHNESS[stiff] if smoothness is None else smoothness, branches=branches, home=home,
              gamma_map=gamma_map, max_gamma_step=max_gamma_step)
    if objective == "stiffness-min":
        return _stiffest_weakest(profile, toolpath, sample_spacing=sample_spacing, sample_angle=sample_angle,
                                 refine=refine, **kw)
    return _bounded(profile, toolpath, objective=objective, sample_spacing=sample_spacing,
                    sample_angle=sample_angle, refine=refine, **kw)


def _stiffest_weakest(profile, toolpath: Toolpath, *, sample_spacing, sample_angle, refine, **kw) -> PoseSelection:
    """``"stiffness-min"``: the weakest point on every point (a sample's minimum says nothing of the
    points between), or the summed plan when its weakest point is as stiff (the grid's max-min is
    not the continuum's)."""
    weakest = _bounded(profile, toolpath, objective="stiffness-min", sample_spacing=0.0, sample_angle=0.0,
                       refine=False, **kw)
    summed = _bounded(profile, toolpath, objective="stiffness", sample_spacing=sample_spacing,
                      sample_angle=sample_angle, refine=refine, **kw)
    if (summed.H.min(), summed.H.sum()) > (weakest.H.min(), weakest.H.sum()):
        return replace(summed, objective="stiffness-min")
    return weakest


def _bounded(profile, toolpath: Toolpath, *, objective, max_gamma_step, **kw) -> PoseSelection:
    """:func:`_select_poses`; where no chain keeps γ's step within ``max_gamma_step`` (and the joint
    steps within theirs), the plan without that bound and with samples by path length and tool-axis
    turn only (DP steps over a single point, at a corner of the feed, can find no grid transition
    where an off-grid chain exists), with a warning."""
    try:
        return _select_poses(profile, toolpath, objective=objective, max_gamma_step=max_gamma_step, **kw)
    except StepBoundError as error:
        if max_gamma_step is None or objective not in _STIFFNESS:
            raise
        where = error.indices[0] if len(error.indices) else 0
    sel = _select_poses(profile, toolpath, objective=objective, max_gamma_step=math.inf, **kw)
    cut = np.asarray(toolpath.kind[1:]) != MotionKind.RAPID
    if not np.any(np.abs(wrap_angle(np.diff(sel.gamma)))[cut] > max_gamma_step + 1e-9):
        return sel
    return replace(sel, warnings=sel.warnings + [
        f"γ turns by more than {math.degrees(max_gamma_step):.0f}° between neighbouring points near "
        f"{toolpath.where(int(where))}: no plan keeps every joint step within its bound otherwise"])



def path_optimum(profile, toolpath: Toolpath, *, stiff_dir=None, limits: Limits | None = None, n_gamma: int = 72,
                 branches=None) -> PoseSelection:
    """The exact path optimum of the summed feed-direction stiffness: the reference for ``"stiffness"``.

    The dynamic programme of :func:`select_poses` on every CL point (no sampling), over the full
    γ grid (``n_gamma`` values, 72: 5°) on every allowed IK branch (``branches``, default the
    planner's), under the same hard limits, margin costs, joint-step bound and rapid corridor,
    with no smoothness or rotation penalty, no sub-grid refinement and no bound on γ's step but
    the joint-step bound. Slow (every point × grid × branch); for benchmarks and tests.
    """
    return select_poses(profile, toolpath, objective="stiffness", stiff_dir=stiff_dir, limits=limits,
                        n_gamma=n_gamma, rotation_cost=0.0, smoothness=0.0, branches=branches, sample_spacing=0.0,
                        sample_angle=0.0, refine=False, gamma_map=False, max_gamma_step=None)



def fixed_gamma_stiffness(profile, toolpath: Toolpath, *, gamma: float = 0.0, stiff_dir=None,
                          limits: Limits | None = None) -> np.ndarray:
    """Stiffness along the feed (or ``stiff_dir``) direction H [N/m], shape (n,), at every point of
    the plan ``select_poses(profile, toolpath, objective="fixed", gamma=gamma, stiff_dir=stiff_dir,
    limits=limits)`` makes (the same values), without the rest of its :class:`PoseSelection` (the
    TCP poses, rapid deviations and warnings): a fixed γ to set beside a chosen objective. Raises
    what that call raises (ReachError where γ = ``gamma`` cannot run the path)."""
    _, gamma_points = _point_gammas(gamma, "fixed", toolpath.n_points)
    prob = _make_problem(profile, toolpath, _stiff_directions(toolpath, stiff_dir),
                         DEFAULT_LIMITS if limits is None else limits)
    plan = _Plan.unfilled(toolpath.n_points)
    _plan_fixed(prob, toolpath, plan, None, gamma_points, 0.0, 0.0, False, by_stiffness=stiff_dir is not None)
    return _stiffness_index(prob, plan.q, prob.r)


@dataclass
class _Plan:
    """The plan being built, point by point (filled by :func:`_plan_fixed` or :func:`_plan_chain`)."""

    gamma: np.ndarray       # (n,) γ [rad], continuous along each run
    bpos: np.ndarray        # (n,) positions in the problem's allowed branches
    q: np.ndarray           # (n, 6) joint values [rad] on the turns the robot runs
    warnings: list = field(default_factory=list)
    map_idx: list = field(default_factory=list)     # per run: the γ map's sample point indices
    map_H: list = field(default_factory=list)       # per run: H (m, G) [N/m] at them, NaN infeasible
    flat_runs: list = field(default_factory=list)   # (a, b): runs where H does not depend on γ

    @classmethod
    def unfilled(cls, n: int) -> "_Plan":
        """A plan of n points, its arrays not yet filled."""
        return cls(np.empty(n), np.empty(n, dtype=int), np.empty((n, 6)))


@dataclass(frozen=True)
class _Resample:
    """A stretch whose check failed between samples in ``move`` ((start, stop) points): plan that
    move on every point."""

    move: tuple


def _point_gammas(gamma, objective: str, n: int):
    """(γ of the grid's first cell [rad], γ per point (n,) [rad]): a γ per point is for ``"fixed"``."""
    if np.ndim(gamma) == 0:
        return gamma, np.full(n, float(gamma))
    gamma_points = np.asarray(gamma, dtype=float)
    if objective != "fixed" or gamma_points.shape != (n,):
        raise RobotppError(f"a γ per point needs objective 'fixed' and shape ({n},), got {objective!r} "
                           f"and {gamma_points.shape}")
    return 0.0, gamma_points


def _stiff_directions(toolpath: Toolpath, stiff_dir) -> np.ndarray:
    """Unit directions (n, 3), workpiece frame, to be stiff in: the feed directions, or ``stiff_dir``."""
    n = toolpath.n_points
    if stiff_dir is None:
        return feed_directions(toolpath)
    sd = np.asarray(stiff_dir, dtype=float)
    if sd.shape not in ((3,), (n, 3)):
        raise RobotppError(f"stiff_dir must have shape (3,) or ({n}, 3), got {sd.shape}")
    sd = np.broadcast_to(sd, (n, 3))
    norm = np.linalg.norm(sd, axis=1)
    if np.any(~(norm > 1e-12)):
        raise RobotppError(f"stiff_dir has zero length at {toolpath.where(int(np.argmin(norm)))}")
    return sd / norm[:, None]


def _select_poses(profile, toolpath: Toolpath, *, objective, gamma, stiff_dir, limits, n_gamma, rotation_cost,
                  smoothness, branches, home, sample_spacing, sample_angle, refine, gamma_map,
                  max_gamma_step) -> PoseSelection:
    """:func:`select_poses` for one objective, with its sampling as given."""
    n = toolpath.n_points
    gamma, gamma_points = _point_gammas(gamma, objective, n)
    lim = DEFAULT_LIMITS if limits is None else limits
    if n_gamma < 4:
        raise RobotppError(f"n_gamma must be at least 4, got {n_gamma}")
    feed = _stiff_directions(toolpath, stiff_dir)
    prob = _make_problem(profile, toolpath, feed, lim, branches, home)
    grid = gamma + np.arange(n_gamma) * (2 * np.pi / n_gamma)
    plan = _Plan.unfilled(n)
    if objective == "fixed":
        _plan_fixed(prob, toolpath, plan, grid, gamma_points, sample_spacing, sample_angle, gamma_map,
                    by_stiffness=stiff_dir is not None)
    else:
        stiff = objective in _STIFFNESS
        _plan_chain(prob, toolpath, plan, sample_spacing, sample_angle, refine=refine, lam=smoothness,
                    mu=rotation_cost, objective=objective, gamma0=gamma, grid=grid, bound=lim.max_joint_step,
                    want_map=gamma_map, gamma_step=max_gamma_step if stiff else None,
                    max_shift=_OPEN_SHIFT if max_gamma_step is None and stiff else _MAX_SHIFT,
                    sample_dirs=prob.r if stiff and max_gamma_step != math.inf else None)
    return _selection(profile, toolpath, prob, plan, feed, grid, objective, gamma_map)


def _plan_fixed(prob, toolpath, plan: _Plan, grid, gamma_points, sample_spacing, sample_angle, gamma_map, *,
                by_stiffness: bool) -> None:
    """``"fixed"``: γ as given, one run per operation (a contiguous stretch of points), its branch
    (:func:`_fixed_branch`) kept across the rapids and from the operation before where it can be."""
    n = toolpath.n_points
    moves = _moves(toolpath.kind)
    plan.gamma[:] = gamma_points
    q_prev, prefer = prob.home, None
    cuts = np.flatnonzero(np.diff(toolpath.operation)) + 1
    for a, b in zip(np.concatenate([[0], cuts]), np.concatenate([cuts, [n]])):
        a, b = int(a), int(b)
        pos, poses = _fixed_branch(prob, toolpath, np.arange(a, b), gamma_points[a:b], prefer,
                                   by_stiffness=by_stiffness)
        plan.bpos[a:b] = pos
        qm, failure, swings = _fine(prob, a, b, plan.gamma[a:b], plan.bpos[a:b], q_prev, poses)
        if failure is not None and failure[0] != "rapid":
            raise _fine_error(prob, toolpath, a, qm, failure, plan.gamma, plan.bpos, "fixed")
        plan.warnings += _swing_warnings(prob, toolpath, qm, a, swings)
        if prefer is not None and pos != prefer:
            plan.warnings.append(_reconfiguration(prob, toolpath, a, q_prev, qm[0], prefer, pos, None,
                                                  f"IK branch {int(prob.branches[prefer])} is infeasible at "
                                                  f"{_fixed_text(gamma_points[a:b])} somewhere in operation "
                                                  f"{_operation_name(toolpath, a)}"))
        if gamma_map:
            sub = replace(prob, branches=prob.branches[[pos]])
            samples = np.concatenate([_sample_points(toolpath, u, v, sample_spacing, sample_angle)
                                      for u, v in moves if a <= u < b])
            _, okc, Hc, _ = _evaluate(sub, samples, np.broadcast_to(grid, (len(samples), len(grid))), True)
            plan.map_idx.append(samples)
            plan.map_H.append(np.where(okc, Hc, np.nan)[:, :, 0])
        plan.q[a:b], q_prev, prefer = qm, qm[-1], pos


def _plan_chain(prob, toolpath, plan: _Plan, sample_spacing, sample_angle, *, refine, lam, mu, **kw) -> None:
    """The DP objectives: the rest of the path (up to :data:`STRETCH_POINTS` points of whole moves)
    as one chain, cut at a rapid only where the branch cannot go on (:func:`_plan_stretch`). A
    stretch that fails its check between samples in a move is solved again with that move on
    every point (the others sampled, one chain), and where that move fails again, the whole
    stretch on every point. Warns where the robot changes branch or γ is not linked at a rapid."""
    moves = _moves(toolpath.kind)
    K, k, why = len(moves), 0, None
    move_ends = np.array([v for _, v in moves])
    spacing, angle = sample_spacing, sample_angle
    q_prev, prefer, gamma_prev = prob.home, None, None
    exact_moves = set()
    while k < K:
        last = max(k + 1, int(np.searchsorted(move_ends, moves[k][0] + STRETCH_POINTS, side="right")))
        stretch = _plan_stretch(prob, toolpath, moves, k, last, spacing, angle, q_prev,
                                refine=refine and (spacing > 0 or angle > 0), prefer=prefer, start_gamma=gamma_prev,
                                lam=lam, mu=mu, exact_moves=frozenset(exact_moves), **kw)
        if isinstance(stretch, _Resample):
            exact_moves.add(stretch.move)   # that move on every point, the rest of the stretch sampled
            continue
        if stretch is None:
            spacing, angle = 0.0, 0.0       # solve this stretch again on every point: exact, slower
            continue
        res, chosen, qm, failure, swings = stretch
        end, a, b = res.end, moves[k][0], moves[res.end - 1][1]
        plan.gamma[a:b], plan.bpos[a:b] = res.gamma, chosen
        if failure is not None and failure[0] != "rapid":
            raise _fine_error(prob, toolpath, a, qm, failure, plan.gamma, plan.bpos, kw["objective"])
        plan.warnings += _swing_warnings(prob, toolpath, qm, a, swings)
        if res.wound is not None:
            plan.warnings.append(_least_turning_warning(toolpath, a, b, res.wound))
        if k > 0 and (prefer != chosen or (why is not None and np.any(
                np.abs(qm[0] - q_prev) > prob.pair_bound[a - 1] + 1e-9))):
            plan.warnings.append(_reconfiguration(prob, toolpath, a, q_prev, qm[0], prefer, chosen,
                                                  (gamma_prev, res.gamma[0]), why))
        why = _death_reason(prob, toolpath, res.death, chosen, kw["grid"]) if end < last else None
        if res.flat:
            plan.flat_runs.append((a, b))
        plan.map_idx.append(res.map_idx)
        plan.map_H.append(res.map_H)
        plan.q[a:b], q_prev, prefer, gamma_prev = qm, qm[-1], chosen, res.gamma[-1]
        k, spacing, angle = end, sample_spacing, sample_angle


def _plan_stretch(prob, toolpath, moves, k, K, spacing, angle, q_prev, *, refine, prefer, start_gamma, lam,
                  mu, **kw):
    """Plan the moves [k, K) as far as one branch goes, with its repairs.

    The run over those moves picks the branch (:func:`robopp.redundancy.dp._solve_run`); where it
    is cut, the moves up to the cut are solved again on that branch. Then the check at every
    point with the window repairs (:func:`robopp.redundancy.repair._fine_repaired`) and, where γ
    winds a joint past its range, :func:`robopp.redundancy.repair._fewer_turns`.

    Returns (run result, its ``death`` that of the first run, with ``gamma`` the repaired γ;
    branch position; poses; failure; swings). When the check fails on a sampled run:
    :class:`_Resample` of the move of the first failing point, or None when that move already
    was on every point (the caller solves the whole stretch on every point).
    """
    run = dict(start_gamma=start_gamma, lam=lam, mu=mu, **kw)
    res = _solve_run(prob, toolpath, moves, k, K, spacing, angle, refine=refine, prefer=prefer, **run)
    chosen, death = res.branch_pos, res.death
    sub = replace(prob, branches=prob.branches[[chosen]])
    if res.end < K:
        res = _solve_run(sub, toolpath, moves, k, res.end, spacing, angle, refine=refine, **run)
    end = res.end
    a = moves[k][0]
    gam_run = res.gamma.copy()
    qm, failure, swings = _fine_repaired(prob, chosen, toolpath, moves[k:end], a, gam_run, q_prev,
                                         lam=lam, mu=mu, **kw)
    if failure is not None and failure[0] in ("pose", "step") and spacing > 0:
        first = int(failure[1][0]) + (a if failure[0] == "step" else 0)
        move = moves[k + int(np.searchsorted([u for u, _ in moves[k:end]], first, side="right")) - 1]
        return None if move in kw["exact_moves"] else _Resample(move)
    res, gam_run, qm, failure, swings, chosen = _fewer_turns(prob, chosen, toolpath, moves, k, end, spacing,
                                                             angle, q_prev, (res, gam_run, qm, failure, swings), **run)
    res.gamma, res.death = gam_run, death
    return res, chosen, qm, failure, swings


def _selection(profile, toolpath, prob, plan: _Plan, feed, grid, objective, gamma_map) -> PoseSelection:
    """The :class:`PoseSelection` of a finished plan: H at its poses, the rapids' deviations and the
    warnings for flat runs and margins."""
    n, q, warns = toolpath.n_points, plan.q, plan.warnings
    H = _stiffness_index(prob, q, prob.r)
    if plan.flat_runs and objective in _STIFFNESS:
        warns.append(_flat_warning(toolpath, plan.flat_runs))
    # the rapids as the controller runs them (joint moves): the TCP's distance from the straight line
    # (robopp.rapids gives via points to those that leave their corridor)
    rapid_dev = np.full(n, np.nan)
    ends = np.flatnonzero(prob.rapid[1:]) + 1
    if len(ends):
        rapid_dev[ends] = _rapid_excess(prob, ends, q[ends - 1], q[ends] - q[ends - 1])[1]
    warns += _margin_warnings(prob, toolpath, q)
    have_map = gamma_map and len(plan.map_idx) > 0
    return PoseSelection(
        q=q, gamma=wrap_angle(plan.gamma), branch=prob.branches[plan.bpos], H=H,
        T_user_tcp=TcpPoses(toolpath.p, toolpath.axis, plan.gamma),
        T_base_workpiece=profile.T_base_workpiece, feed_dir=feed, objective=objective, warnings=warns,
        limits=prob.limits, rapid_deviation=rapid_dev,
        map_index=np.concatenate(plan.map_idx) if have_map else np.zeros(0, dtype=int),
        map_gamma=wrap_angle(grid) if have_map else np.zeros(0),
        map_H=np.concatenate(plan.map_H) if have_map else np.zeros((0, len(grid))))


def _fixed_branch(prob, toolpath, pts, gamma, prefer=None, *, by_stiffness: bool = False):
    """Position in prob.branches of the branch kept along one operation at the fixed γ (m,) [rad],
    and its poses there: (q (m, 6), feasible (m,)).

    ``prefer`` (the branch of the operation before) when it is feasible at every point of the
    operation; else, of the branches that are, the stiffest along ``prob.r`` (summed index H)
    with ``by_stiffness``, or the one nearest the middle of the joint ranges at its first point.
    Without ``by_stiffness`` the branches are evaluated one at a time in that order, up to the
    first that is feasible everywhere (the poses of one branch held, not of all).
    """
    gam = np.asarray(gamma, dtype=float).reshape(-1, 1)
    if by_stiffness:
        q, ok, H, _ = _evaluate(prob, pts, gam, need_H=True)
        score = -np.where(ok[:, 0], H[:, 0], 0.0).sum(axis=0)
        poses = {pos: (q[:, 0, pos], ok[:, 0, pos]) for pos in range(len(prob.branches))}
    else:
        score = np.sum(((_evaluate(prob, pts[:1], gam[:1], need_H=False)[0][0, 0] - prob.home)
                        / prob.half_range) ** 2, axis=1)
        poses = {}
    order = np.argsort(np.where(np.isnan(score), np.inf, score), kind="stable")
    if prefer is not None:
        order = np.concatenate([[prefer], order[order != prefer]])
    for pos in order:
        if pos not in poses:
            q, ok, _, _ = _evaluate(replace(prob, branches=prob.branches[[pos]]), pts, gam, need_H=False)
            poses[pos] = (q[:, 0, 0], ok[:, 0, 0])
        if poses[pos][1].all():
            return int(pos), poses[pos]
    ok = np.stack([poses[pos][1] for pos in range(len(prob.branches))], axis=1)
    pos = int(max(order, key=lambda p_: ok[:, p_].sum()))
    bad = pts[~ok[:, pos]]
    i = int(bad[0])
    _, text = _reason(prob, i, float(gamma[i - pts[0]]), pos)
    raise ReachError(bad, (
        f"{toolpath.where(i)}: {text} at γ = {math.degrees(gamma[i - pts[0]]):.1f}° "
        f"(objective fixed, IK branch {int(prob.branches[pos])}, the one feasible at most points of "
        f"the operation)" + _listing(toolpath, bad)))
