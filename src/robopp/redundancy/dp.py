"""The dynamic programme of the pose planner: γ on a periodic grid × IK branch along a chain of
moves (Viterbi, max-sum or max-min), with the joint-step bound, the bound on γ's step, the
rotation and smoothness penalties and the rapids' corridor (see :mod:`robopp.redundancy`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from robopp.errors import StepBoundError
from robopp.forking import TwoHalves
from robopp.redundancy.messages import _no_gamma_error
from robopp.redundancy.problem import (_CHUNK, _evaluate, _joint_move, _Problem, _rapid_excess, tcp_rotation,
                                       tcp_z_axes)
from robopp.robot.cell import tcp_positions
from robopp.robot.kinematics import wrap_angle
from robopp.toolpath import Toolpath

_STIFFNESS = ("stiffness", "stiffness-min")           # the objectives that maximise H
_FLAT_H = 1e-6                               # relative spread of H over γ below this: flat
_MAX_SHIFT = 3                               # grid steps of γ per DP step, at most
_FEED_TURN = 3.0                             # a sample every this × sample_angle of feed-direction turn (γ follows
                                             # within _MAX_SHIFT grid steps per DP step)
ROTATION_COST = (10.0, 0.3)                  # default rotation_cost: (min-rotation and fixed, the stiffness objectives)
SMOOTHNESS = (2.5, 0.1)                      # default smoothness, the same
_BAN_ROUNDS = 50                             # rounds of exact rapid checks per dynamic programme
_CHECKPOINT = 64                             # samples between the scores a ban round's pass starts again from
_SWING = 0.05                                # a rapid whose midpoint is this far [m] out of its corridor is banned
_MIDPOINT = np.array([0.0, 0.5, 1.0])        # where that first test computes the TCP (fractions of the move)
_RAPID_BATCH = 20_000                        # candidate joint moves per call of that test
_FORK_CHUNKS = 8                             # chunks of samples from which a grid pass takes a second core


def _shifts(width: int) -> np.ndarray:
    """Grid shifts 0, -1, +1, -2, +2, ...: ties go to the smallest change of γ."""
    out = [0]
    for w in range(1, width + 1):
        out += [-w, w]
    return np.array(out)



def _viterbi(obj: np.ndarray, trans_ok, penalty: np.ndarray, twist: np.ndarray, shifts: np.ndarray,
             start_cost: np.ndarray, bottleneck: bool = False, *, resume=None, checkpoints: dict | None = None):
    """Max-sum dynamic programme over a periodic γ grid, one chain per branch.

    ``bottleneck``: max-min instead (a chain's score is its smallest cell, penalties ignored,
    every cell with a finite ``start_cost`` may start one).

    ``checkpoints``: a dict filled with ``i: (score, reach)`` at every :data:`_CHECKPOINT`-th
    sample the pass reaches; ``resume`` = (i, score, reach, back) of an earlier pass over the
    same cells: the pass starts again at sample i, the steps before it (whose ``trans_ok`` must
    be unchanged) taken from ``back`` (not modified) — the same result as a whole pass.

    Parameters
    ----------
    obj : ndarray, shape (m, B, G)
        Objective of each cell; -inf where infeasible.
    trans_ok : ndarray, shape (m - 1, B, G, S), bool
        Whether cell (i+1, b, g) may follow (i, b, (g - shifts[s] - twist[i]) mod G).
    penalty : ndarray, shape (m - 1, S)
        Cost of each shift at each step.
    twist : ndarray, shape (m - 1,), int
        Grid offset of the γ reference between steps (usually 0).
    shifts : ndarray, shape (S,), int
    start_cost : ndarray, shape (G,)

    Returns
    -------
    score : ndarray, shape (B, G)
        Best total of a chain ending in each cell (-inf: none).
    back : ndarray, shape (m - 1, B, G), int8
        Index into ``shifts`` of the best predecessor.
    reach : ndarray, shape (B,), int
        Number of samples each branch's chains survive (m: to the end; the first sample
        without a finite score otherwise).
    """
    m, B, G = obj.shape
    if resume is None:
        first = 0
        score = np.where(np.isfinite(start_cost), obj[0], -np.inf) if bottleneck else obj[0] - start_cost[None, :]
        back = np.zeros((max(m - 1, 0), B, G), dtype=np.int8)
        reach = np.where(np.isfinite(score).any(axis=1), m, 0)
    else:
        first, score, reach, back = resume[0], resume[1].copy(), resume[2].copy(), resume[3].copy()
        back[first:] = 0
    cols, S, twists = np.arange(G), len(shifts), twist.tolist()
    cache = {}
    live = np.flatnonzero(reach == m)          # a branch without a finite score keeps -inf and back 0
    rows, cells = _rows(live), np.arange(len(live) * G)
    for i in range(first, m - 1):
        if checkpoints is not None and i % _CHECKPOINT == 0:
            checkpoints[i] = (score.copy(), reach.copy())
        if not len(live):
            break
        t = twists[i]
        if t not in cache:
            cache[t] = (cols[:, None] - shifts[None, :] - t) % G
        prev = score[rows].take(cache[t], axis=1)                                       # (b, G, S)
        if not bottleneck:
            prev -= penalty[i]
        prev = np.where(trans_ok[i, rows], prev, -np.inf)
        arg = prev.argmax(axis=2)
        back[i, rows] = arg
        best = prev.reshape(-1, S)[cells, arg.ravel()].reshape(arg.shape)      # the value at the argmax: the max
        new = np.minimum(best, obj[i + 1, rows]) if bottleneck else best + obj[i + 1, rows]
        score[rows] = new
        died = live[~np.isfinite(new).any(axis=1)]
        if len(died):
            reach[died] = i + 1
            live = np.flatnonzero(reach == m)
            rows, cells = _rows(live), np.arange(len(live) * G)
    return score, back, reach



def _rows(live: np.ndarray):
    """The branches ``live`` (sorted indices) as a slice when they are consecutive (views, not copies)."""
    return slice(live[0], live[-1] + 1) if len(live) and live[-1] - live[0] + 1 == len(live) else live


def _backtrack(back: np.ndarray, twist: np.ndarray, shifts: np.ndarray, b: int, g_end: int, G: int):
    """Grid indices (m,) and continuous (unwrapped) grid positions (m,) of a chain."""
    m = len(back) + 1
    chosen, shift, turn = back[:, b], shifts.tolist(), twist.tolist()       # Python ints in the loop
    g, step = [0] * m, [0] * (m - 1)
    g[-1] = int(g_end)
    for i in range(m - 2, -1, -1):
        step[i] = shift[chosen[i, g[i + 1]]] + turn[i]
        g[i] = (g[i + 1] - step[i]) % G
    pos = g[0] + np.concatenate([[0], np.cumsum(np.array(step, dtype=int))])
    return np.array(g, dtype=int), pos



def _reference_twist(prob: _Problem, idx: np.ndarray, dgrid: float) -> np.ndarray:
    """Grid steps (len(idx) - 1,) by which the γ = 0 reference turns between samples."""
    if len(idx) < 2:
        return np.zeros(0, dtype=int)
    R = tcp_rotation(tcp_z_axes(prob.axis[idx]))
    x_prev, x_next, z_next = R[:-1, :, 0], R[1:, :, 0], R[1:, :, 2]
    ang = np.arctan2(np.sum(np.cross(x_prev, x_next) * z_next, axis=1), np.sum(x_prev * x_next, axis=1))
    return np.rint(-ang / dgrid).astype(int)



@dataclass
class _RunResult:
    branch_pos: int
    end: int                # the run covers moves [k0, end); end < k1: the branch dies in move ``end``
    gamma: np.ndarray       # (points of the run,) continuous γ (empty when cut)
    map_idx: np.ndarray     # sample point indices
    map_H: np.ndarray       # (m, G) H in the chosen branch, NaN where infeasible
    flat: bool              # H does not depend on γ on this run
    death: tuple | None     # cut: (point where the branch's chains end, whether some γ is feasible there)
    wound: tuple | None = None  # planned as min-rotation: the stiffness plan's "turns" failure (joint, sentence)



def _sample_points(toolpath: Toolpath, a: int, b: int, spacing: float, angle: float, r=None) -> np.ndarray:
    """Sample indices of the move [a, b): both ends, and every ``spacing`` [m] of path, ``angle``
    [rad] of turn of the tool axis, or ``_FEED_TURN`` × ``angle`` of turn of the stiff direction ``r``
    (n, 3) (the feed direction: the stiffest γ turns with it, on a contour as fast as the path curves)."""
    if b - a <= 2 or (spacing <= 0 and angle <= 0):
        return np.arange(a, b)
    p, ax = toolpath.p[a:b], toolpath.axis[a:b]
    u = np.zeros(b - a)
    if spacing > 0:
        u[1:] += np.linalg.norm(np.diff(p, axis=0), axis=1) / spacing
    if angle > 0:
        u[1:] += np.arccos(np.clip(np.sum(ax[1:] * ax[:-1], axis=1), -1, 1)) / angle
        if r is not None:
            rr = r[a:b]
            u[1:] += np.arccos(np.clip(np.sum(rr[1:] * rr[:-1], axis=1), -1, 1)) / (_FEED_TURN * angle)
    cell = np.floor(np.cumsum(u) + 1e-12)
    take = np.flatnonzero(np.diff(cell) > 0) + 1
    return a + np.unique(np.concatenate([[0], take, [b - a - 1]]))



def _grid_pass(prob, idx, grid, step_bound, shifts, twist, allowed, need_H, offset):
    """Cells and transitions of the DP on samples idx; q is kept one chunk at a time.

    The cells of sample i are at γ = grid + offset[i]. Returns ok (m, B, G), H (m, B, G)
    [N/m], cost (m, B, G) (the margins', :func:`_feasible`), trans (m-1, B, G, S) bool,
    q0 (G, B, 6) at the first sample. A long run's second half of chunks is computed in a
    forked child (:class:`robopp.forking.TwoHalves`; the same values).
    """
    m, G, S, B = len(idx), len(grid), len(shifts), len(prob.branches)
    rows = 4 * max(1, _CHUNK // G)                          # four full IK calls per chunk
    halves = TwoHalves(-(-m // rows), at_least=_FORK_CHUNKS)
    ok_all = halves.array((m, B, G), bool)
    H_all = halves.array((m, B, G))
    cost_all = halves.array((m, B, G))
    trans = halves.array((max(m - 1, 0), B, G, S), bool)

    def cells(s, with_H=need_H):
        return _evaluate(prob, idx[s:s + rows], grid[None, :] + offset[s:s + rows, None], with_H, every_pose=False)

    def chunks(a, b):
        """Fill the arrays for chunks [a, b) (the chunk before a evaluated again, its poses alone, for
        the steps from it)."""
        carry = tuple(x[-1:] for x in cells((a - 1) * rows, with_H=False)[:2]) if a > 0 else None
        for s in range(a * rows, min(b * rows, m), rows):
            q, ok, H, cost = cells(s)
            n_s = len(q)
            ok_all[s:s + n_s] = np.swapaxes(ok, 1, 2)
            H_all[s:s + n_s] = np.swapaxes(H, 1, 2)
            cost_all[s:s + n_s] = np.swapaxes(cost, 1, 2)
            if carry is not None:
                q, ok, first = np.concatenate([carry[0], q]), np.concatenate([carry[1], ok]), s - 1
            else:
                first = s
            carry = (q[-1:], ok[-1:])
            T = len(q) - 1
            if T <= 0:
                continue
            steps = np.arange(first, first + T)
            active = np.flatnonzero(ok.any(axis=(0, 1)))          # branches feasible somewhere here
            if len(active) == 0:
                continue
            tw_steps = twist[steps]
            every = len(active) == B
            good = _chunk_transitions(prob, q if every else q[:, :, active], ok if every else ok[:, :, active],
                                      step_bound[steps] + 1e-9, tw_steps, shifts, allowed[steps])
            _ban_swinging_rapids(prob, idx[steps + 1], q, active, good, tw_steps, shifts)
            trans[first:first + T, active] = good

    halves.run(chunks)                                       # the arrays shared with the child that fills half
    q0 = _evaluate(prob, idx[:1], grid[None, :] + offset[:1, None], False)[0][0]   # every pose of the first sample
    return ok_all, H_all, cost_all, trans, q0


def _ban_swinging_rapids(prob, reached, q, active, good, tw_steps, shifts) -> None:
    """Clear the transitions ``good`` (T, b, G, S) (in place) of the rapids among the steps whose
    joint move's midpoint swings more than :data:`_SWING` out of its corridor; the steps reach the
    points ``reached`` (T,) from poses q (T + 1, G, B, 6) (branches ``active`` (b,) of B). The exact
    check is lazy, in :func:`_chain_in_corridor`; what is left outside gets via points (robopp.rapids)."""
    G = q.shape[1]
    rapid_steps = np.flatnonzero(prob.rapid[reached])
    t, bi, gi, si = np.nonzero(good[rapid_steps])
    if not len(t):
        return
    t = rapid_steps[t]
    for part in range(0, len(t), _RAPID_BATCH):                      # candidates of every rapid at once
        c = slice(part, part + _RAPID_BATCH)
        gp = (gi[c] - shifts[si[c]] - tw_steps[t[c]]) % G
        q_start, q_end = q[t[c], gp, active[bi[c]]], q[t[c] + 1, gi[c], active[bi[c]]]
        q_from, dq = _joint_move(prob, q_start, q_end)
        start = _tcp_once(prob, q_start, (t[c] * G + gp) * len(active) + bi[c])
        reached_pose = q_from + dq                         # where _rapid_excess's interpolation ends
        same = np.all(reached_pose.view(np.int64) == q_end.view(np.int64), axis=1)   # most: the end pose to the bit
        end = np.empty((len(q_end), 3))
        end[same] = _tcp_once(prob, q_end[same], ((t[c] + 1) * G + gi[c])[same] * len(active) + bi[c][same])
        end[~same] = tcp_positions(prob.kin, reached_pose[~same], prob.T_ft)
        bad = _rapid_excess(prob, reached[t[c]], q_from, dq, _MIDPOINT, start, end)[0] > _SWING
        good[t[c][bad], bi[c][bad], gi[c][bad], si[c][bad]] = False


def _tcp_once(prob, q: np.ndarray, key: np.ndarray) -> np.ndarray:
    """TCP positions (k, 3) [m, base frame] of poses q (k, 6) [rad], computed once per distinct ``key``
    (k,) int (equal keys: equal poses)."""
    _, first, each = np.unique(key, return_index=True, return_inverse=True)
    return tcp_positions(prob.kin, q[first], prob.T_ft)[each.reshape(-1)]


def _chunk_transitions(prob, q, ok, limit, tw_steps, shifts, allowed) -> np.ndarray:
    """:func:`_step_transitions` of consecutive samples with poses q (T + 1, G, b, 6) [rad] and
    feasibility ok (T + 1, G, b): (T, b, G, S) bool. A branch with feasible cells at both ends of
    fewer than half the steps is compared on those steps alone (on the others no cell may follow any)."""
    okb = np.moveaxis(ok, 2, 1)                                          # (T + 1, b, G)
    qj = np.ascontiguousarray(np.transpose(q, (3, 0, 2, 1)))            # (6, T + 1, b, G)
    T, b, G = okb.shape[0] - 1, okb.shape[1], okb.shape[2]
    live = okb[:-1].any(axis=2) & okb[1:].any(axis=2)                   # (T, b)
    dense = live.mean(axis=0) >= 0.5
    groups = [(np.arange(T), np.flatnonzero(dense))]
    groups += [(np.flatnonzero(live[:, k]), np.array([k])) for k in np.flatnonzero(~dense & live.any(axis=0))]
    good = np.zeros((T, b, G, len(shifts)), dtype=bool)
    for steps, branches in groups:
        if not len(branches):
            continue
        cells = np.ix_(steps, branches)
        good[cells] = _step_transitions(okb[:-1][cells], okb[1:][cells], qj[:, steps[:, None], branches[None, :]],
                                        qj[:, steps[:, None] + 1, branches[None, :]], prob.wraps, limit[steps],
                                        tw_steps[steps], shifts, allowed[steps])
    return good


def _step_transitions(ok_from, ok_to, q_from, q_to, wraps, limit, tw_steps, shifts, allowed) -> np.ndarray:
    """Which cells may follow which between pairs of samples: (T, b, G, S) bool.

    Cell g of the later sample may follow cell (g - shift - twist) mod G of the earlier one
    when both are feasible (``ok_from``, ``ok_to`` (T, b, G)), the shift is ``allowed`` (T, S)
    and every joint (``q_from``, ``q_to``: six (T, b, G) arrays [rad] each, ``wraps`` the joints
    compared the short way round) moves by at most ``limit`` (T,) [rad]. The earlier sample's
    cells are read through a view of them repeated along γ (no copies), the joint differences
    into one reused buffer.
    """
    T, b, G = ok_from.shape
    good = np.empty((T, b, G, len(shifts)), dtype=bool)
    ok_rep = np.concatenate([ok_from, ok_from], axis=2)
    q_rep = [np.concatenate([qj, qj], axis=2) for qj in q_from]
    for tw in np.unique(tw_steps):
        r = slice(None) if (tw_steps == tw).all() else np.flatnonzero(tw_steps == tw)
        lim = limit[r][:, None, None]
        n = T if isinstance(r, slice) else len(r)
        d, largest = np.empty((n, b, G)), np.empty((n, b, G))
        for si, sh in enumerate(shifts):
            start = G - int(sh + tw) % G                       # rolled by sh + tw along γ: [start, start + G)
            for j in range(6):                                  # one joint at a time: small temporaries
                np.subtract(q_to[j][r], q_rep[j][r, :, start:start + G], out=d)
                if wraps[j]:
                    wrap_angle(d, out=d)
                np.abs(d, out=d)
                if j == 0:
                    largest[...] = d
                else:
                    np.maximum(largest, d, out=largest)        # NaN (an infeasible pose) stays NaN
            good[r, :, :, si] = (ok_rep[r, :, start:start + G] & ok_to[r] & allowed[r, si][:, None, None]
                                 & (largest <= lim))
    return good



@dataclass(frozen=True)
class _Steps:
    """The samples of a run and the steps of its dynamic programme (see :func:`_run_steps`)."""

    idx: np.ndarray         # (m,) sample point indices
    a: int                  # the run covers the points [a, b)
    b: int
    grid: np.ndarray        # (G,) γ grid [rad]
    offset: np.ndarray      # (m,) γ offset of each sample's cells [rad] (a held window's shift and shear)
    end_cell: int | None    # a held window: the grid cell of its last γ (None: free)
    k: np.ndarray           # (m - 1,) points per step
    step_bound: np.ndarray  # (m - 1,) joint-step bound per step [rad], summed over its points
    shifts: np.ndarray      # (S,) grid shifts of γ (:func:`_shifts`)
    allowed: np.ndarray     # (m - 1, S) bool: shifts within the step's bound on γ
    penalty: np.ndarray     # (m - 1, S) rotation and smoothness cost of each shift
    twist: np.ndarray       # (m - 1,) grid steps the γ = 0 reference turns (:func:`_reference_twist`)
    weight: np.ndarray      # (m,) points each sample stands for
    rapid_steps: np.ndarray  # steps t whose sample t + 1 is reached by a rapid
    exact: np.ndarray       # (m,) bool: the sample lies in a move planned on every point (kept on the grid)

    @property
    def dgrid(self) -> float:
        """Grid step of γ [rad]."""
        return 2 * np.pi / len(self.grid)


def _run_steps(prob, toolpath, moves, spacing, angle, grid, *, anchor, sample_dirs, gamma_step, max_shift,
               lam, mu, exact_moves=frozenset()) -> _Steps:
    """The samples of the run over ``moves`` and the DP's steps between them (see :func:`_solve_run`);
    the moves in ``exact_moves`` ((start, stop) point ranges) are sampled at every point.

    γ may turn, per DP step, by the joint-step bound summed over its points, and in a cut by at
    most ``gamma_step`` per point (no jumps); in grid steps, at most ``max_shift``. The rotation
    cost ``mu`` is per radian of γ, the smoothness ``lam`` per squared rate (radian per point);
    a rapid is priced at least as min-rotation prices it (γ turned there swings the arm through
    the air).
    """
    G = len(grid)
    dgrid = 2 * np.pi / G
    samples = [_sample_points(toolpath, u, v, *((0.0, 0.0) if (u, v) in exact_moves else (spacing, angle)),
                              sample_dirs) for u, v in moves]
    idx = np.concatenate(samples)
    exact = np.concatenate([np.full(len(x), (u, v) in exact_moves) for x, (u, v) in zip(samples, moves)])
    a, b = moves[0][0], moves[-1][1]
    m = len(idx)
    offset, end_cell = np.zeros(m), None
    if anchor is not None:
        n_end = int(round((anchor[1] - anchor[0]) / dgrid))
        offset = anchor[0] + (anchor[1] - anchor[0] - n_end * dgrid) * (idx - a) / max(b - 1 - a, 1)
        grid, end_cell = np.arange(G) * dgrid, n_end % G
    k = np.diff(idx)
    step_bound = prob.cum_bound[idx[1:]] - prob.cum_bound[idx[:-1]]
    turn = step_bound
    if gamma_step is not None and m > 1:
        turn = np.where(prob.rapid[idx[1:]], step_bound,
                        np.minimum(step_bound, gamma_step * k - np.abs(np.diff(offset))))    # a held window's shear
    width_i = np.clip(np.floor(turn / dgrid + 1e-9), 1, max_shift).astype(int)
    shifts = _shifts(int(width_i.max()) if m > 1 else 1)
    on_rapid = prob.rapid[idx[1:]][:, None] if m > 1 else np.zeros((0, 1), bool)
    mu_t = np.where(on_rapid, max(mu, ROTATION_COST[0]) if mu > 0 else 0.0, mu)
    lam_t = np.where(on_rapid, max(lam, SMOOTHNESS[0]) if lam > 0 else 0.0, lam)
    penalty = mu_t * dgrid * np.abs(shifts)[None, :] + lam_t * dgrid ** 2 * shifts[None, :] ** 2 / np.maximum(k[:, None], 1)
    weight = np.ones(m)
    if m > 1:
        weight = np.concatenate([[k[0] / 2 + 0.5], (k[:-1] + k[1:]) / 2, [k[-1] / 2 + 0.5]])
    return _Steps(idx, a, b, grid, offset, end_cell, k, step_bound, shifts,
                  np.abs(shifts)[None, :] <= width_i[:, None], penalty, _reference_twist(prob, idx, dgrid),
                  weight, np.flatnonzero(prob.rapid[idx[1:]]), exact)


def _refuse_empty_samples(prob, toolpath, st: _Steps, ok: np.ndarray) -> None:
    """Raise the no-γ error (:func:`robopp.redundancy.messages._no_gamma_error`) when a sample has no
    feasible cell, listing every infeasible point between the good samples around the bad ones."""
    empty = ~ok.any(axis=(1, 2))
    if not empty.any():
        return
    lo_s = np.concatenate([[st.a], st.idx[:-1]])[empty]
    hi_s = np.concatenate([st.idx[1:], [st.b - 1]])[empty]
    pts = np.unique(np.concatenate([np.arange(u, v + 1) for u, v in zip(lo_s, hi_s)]))
    G = len(st.grid)
    _, okp, _, _ = _evaluate(prob, pts, np.broadcast_to(st.grid, (len(pts), G)), need_H=False)
    raise _no_gamma_error(prob, toolpath, pts[~okp.any(axis=(1, 2))], st.grid)


def _objective_cells(ok, H, cost, weight, objective):
    """The DP's objective of each cell (m, B, G): H normalised by its largest feasible value for the
    stiffness objectives (0 where H does not depend on γ, or for the others), less the margins'
    cost, per point the sample stands for; -inf where infeasible. Returns (obj, flat, top): flat,
    whether H's relative spread over γ is below :data:`_FLAT_H` everywhere; top (m, B) the
    largest feasible H per sample and branch (None for the other objectives)."""
    flat, top, obj = False, None, None
    if objective in _STIFFNESS:
        top = np.max(np.where(ok, H, -np.inf), axis=2)
        bottom = np.min(np.where(ok, H, np.inf), axis=2)
        with np.errstate(invalid="ignore"):
            spread = np.where(np.isfinite(top), (top - bottom) / top, 0.0)
        flat = bool(np.max(spread) < _FLAT_H)
        if not flat:
            obj = np.where(ok, H / np.max(top), -np.inf)
    if obj is None:
        obj = np.where(ok, 0.0, -np.inf)
    obj -= cost
    obj *= weight[:, None, None]
    return obj, flat, top


def _start_cost(st: _Steps, objective, flat, start_gamma, gamma0, lam, mu) -> np.ndarray:
    """Cost (G,) of starting the chain in each grid cell: a held window starts on its first γ; after a
    reconfiguration, for min-rotation or where H is flat, the turn from ``start_gamma`` (else
    ``gamma0``) costs as everywhere else; otherwise nothing."""
    G = len(st.grid)
    if st.end_cell is not None:
        start = np.full(G, np.inf)
        start[0] = 0.0
        return start
    if start_gamma is not None or objective == "min-rotation" or flat:
        centre = start_gamma if start_gamma is not None else gamma0
        dg = wrap_angle(st.grid - centre)
        return mu * np.abs(dg) + lam * dg ** 2
    return np.zeros(G)


def _weakest_first(obj, ok, H, top, cost, trans, st: _Steps, start) -> np.ndarray:
    """``"stiffness-min"``: ``obj`` kept only on the cells at least as stiff as the best chain's
    weakest cell (a max-min programme per branch), so the summed one that follows runs over them."""
    value = np.where(ok, H / np.max(top) - cost, -np.inf)
    low, _, _ = _viterbi(value, trans, st.penalty, st.twist, st.shifts, start, bottleneck=True)
    if st.end_cell is not None:
        low[:, np.arange(len(st.grid)) != st.end_cell] = -np.inf
    floor = np.max(low, axis=1)                         # (B,)
    return np.where(value >= floor[None, :, None] - 1e-12, obj, -np.inf)


def _chain_in_corridor(prob, st: _Steps, obj, trans, start, q0, prefer):
    """The best chain and its branch, its rapids checked exactly against their corridor.

    A rapid of the chosen chain whose joint move leaves the corridor has its transition banned
    (in ``trans``, in place) and the programme runs again, up to :data:`_BAN_ROUNDS` times; when
    the bans leave no chain the last one is kept (its rapids get via points, robopp.rapids).
    Returns (score, back, reach, branch position) as :func:`_viterbi` gives them, or None for a
    held window that no chain joins.
    """
    G, m = len(st.grid), len(st.idx)
    kept, resume, checkpoints = None, None, {}
    for _ in range(_BAN_ROUNDS):
        score, back, reach = _viterbi(obj, trans, st.penalty, st.twist, st.shifts, start, resume=resume,
                                      checkpoints=checkpoints)
        if st.end_cell is not None:
            score[:, np.arange(G) != st.end_cell] = -np.inf
            if not np.isfinite(score).any():
                return None
        bpos = _pick_branch(prob, score, reach, q0, prefer)
        if reach[bpos] < m:
            return kept if kept is not None else (score, back, reach, bpos)
        kept = (score, back, reach, bpos)
        g_idx, pos = _backtrack(back, st.twist, st.shifts, bpos, int(np.argmax(score[bpos])), G)
        ts = st.rapid_steps
        if not len(ts):
            break
        ends = np.stack([ts, ts + 1], axis=1).ravel()                # both samples of every rapid step
        qq = _evaluate(prob, st.idx[ends], (st.grid[0] + pos[ends] * st.dgrid)[:, None], need_H=False)[0]
        q_from, dq = _joint_move(prob, qq[0::2, 0, bpos], qq[1::2, 0, bpos])
        banned = ts[_rapid_excess(prob, st.idx[ts + 1], q_from, dq)[0] > 0]
        if not len(banned):
            break
        trans[banned, bpos, g_idx[banned + 1], back[banned, bpos, g_idx[banned + 1]]] = False
        again = max(i for i in checkpoints if i <= min(banned))      # the steps before it are unchanged
        resume = (again, *checkpoints[again], back)
    return kept


def _cut_run(prob, toolpath, moves, k0, st: _Steps, ok, reach, bpos, flat, bound) -> _RunResult | None:
    """The run whose chains on branch position ``bpos`` end before its last sample: cut at the rapid
    before the move where they end (a :class:`_RunResult` without γ), None for a held window, and a
    StepBoundError when they end inside the first move (no chain keeps the joint-step bound)."""
    d = int(reach[bpos])
    starts = np.array([u for u, _ in moves])
    j = k0 + int(np.searchsorted(starts, st.idx[d], side="right")) - 1
    if st.end_cell is not None:
        return None
    if j == k0:
        i0, i1 = int(st.idx[d - 1]), int(st.idx[d])
        step = 1e3 * prob.limits.step_length
        raise StepBoundError(list(range(i0, i1 + 1)), (
            f"{toolpath.where(i0)} to {toolpath.where(i1)}: no γ and IK branch keeps every joint step "
            f"within max_joint_step = {math.degrees(bound):.1f}° per point (per {step:g} "
            f"mm beyond {step:g} mm) with the joint limits and singularity floors; "
            f"the path passes too close to a singularity there (raise --max-joint-step, or move the part)"))
    return _RunResult(bpos, j, np.zeros(0), st.idx, np.zeros((0, len(st.grid))), flat,
                      (int(st.idx[d]), bool(ok[d, bpos].any())))


def _refined(prob, st: _Steps, h, g_idx, gam_s, gamma_step) -> np.ndarray:
    """γ at the samples (m,) [rad] moved off the grid to the vertex of the parabola through H (m, G)
    at the chosen cell and its neighbours, by at most half a grid step; the rapids keep their
    checked poses, and where a refined step of a cut turns γ faster than ``gamma_step`` per point,
    both its ends stay on the grid."""
    G, m = len(st.grid), len(st.idx)
    r = np.arange(m)
    hm, h0, hp = h[r, (g_idx - 1) % G], h[r, g_idx], h[r, (g_idx + 1) % G]
    den = hm - 2 * h0 + hp
    with np.errstate(invalid="ignore", divide="ignore"):
        delta = np.where(np.isfinite(den) & (den < 0), 0.5 * (hm - hp) / den, 0.0)
    delta[st.rapid_steps] = delta[st.rapid_steps + 1] = 0.0
    delta[st.exact] = 0.0
    delta = np.clip(delta, -0.5, 0.5)
    if gamma_step is not None and m > 1:
        cut = ~prob.rapid[st.idx[1:]]
        while True:
            fast = np.flatnonzero(cut & (np.abs(np.diff(gam_s + delta * st.dgrid)) > gamma_step * st.k + 1e-12)
                                  & ((delta[:-1] != 0) | (delta[1:] != 0)))
            if not len(fast):
                break
            delta[fast] = delta[fast + 1] = 0.0
    return gam_s + delta * st.dgrid


def _solve_run(prob, toolpath, moves, k0, k1, spacing, angle, *, objective, gamma0, grid, lam, mu,
               bound, refine, prefer=None, start_gamma=None, anchor=None, want_map=False, gamma_step=None,
               max_shift=_MAX_SHIFT, sample_dirs=None, exact_moves=frozenset()) -> _RunResult | None:
    """Dynamic programme over the moves [k0, k1) as one chain; γ at every point they cover.

    The moves are linked across the rapids between them like neighbouring points, with the
    rotation and smoothness penalties, the joint-step bound and the rapid corridor (see
    :func:`robopp.redundancy.select_poses`), so a one-point move is chosen with its neighbours,
    never alone. The branch: ``prefer`` (the branch the robot is on) whenever it lasts to the
    end of the moves; else the best branch that does; else the one that lasts longest, and the
    run is cut at the rapid before the move where it ends (``end``; ``gamma`` is then empty and
    the caller solves [k0, end) again on that branch). ``start_gamma``: γ [rad] at the end of
    the path before (a reconfiguration), from which turning costs as everywhere else. Raises
    ReachError when a sample has no feasible cell or the chains end inside move k0.

    ``anchor`` = (γ at the first point, γ at the last point) [rad, continuous]: a repair of the
    one move k0 with both ends held (the rapids at its ends stay as checked); the grid is
    shifted to start at the first value and sheared linearly to end on the last. Returns
    None when no chain joins the two.

    ``exact_moves``: (start, stop) point ranges of moves sampled at every point, their γ on the
    grid (moves whose check failed between samples, :func:`robopp.redundancy.plan._plan_chain`).
    """
    st = _run_steps(prob, toolpath, moves[k0:k1], spacing, angle, grid, anchor=anchor,
                    sample_dirs=sample_dirs, gamma_step=gamma_step, max_shift=max_shift, lam=lam, mu=mu,
                    exact_moves=exact_moves)
    ok, H, cost, trans, q0 = _grid_pass(prob, st.idx, st.grid, st.step_bound, st.shifts, st.twist, st.allowed,
                                        need_H=objective in _STIFFNESS or want_map, offset=st.offset)
    _refuse_empty_samples(prob, toolpath, st, ok)
    obj, flat, top = _objective_cells(ok, H, cost, st.weight, objective)
    start = _start_cost(st, objective, flat, start_gamma, gamma0, lam, mu)
    if objective == "stiffness-min" and not flat:
        obj = _weakest_first(obj, ok, H, top, cost, trans, st, start)
    chain = _chain_in_corridor(prob, st, obj, trans, start, q0, prefer)
    if chain is None:
        return None
    score, back, reach, bpos = chain
    if reach[bpos] < len(st.idx):
        return _cut_run(prob, toolpath, moves[k0:k1], k0, st, ok, reach, bpos, flat, bound)
    g_idx, pos = _backtrack(back, st.twist, st.shifts, bpos, int(np.argmax(score[bpos])), len(st.grid))
    gam_s = st.grid[0] + pos * st.dgrid + st.offset
    h = H[:, bpos]                                          # (m, G)
    if refine and objective == "stiffness" and not flat and anchor is None:
        gam_s = _refined(prob, st, h, g_idx, gam_s, gamma_step)
    gamma = np.interp(np.arange(st.a, st.b), st.idx, gam_s)
    return _RunResult(bpos, k1, gamma, st.idx, np.where(ok[:, bpos], h, np.nan), flat, None)


def _pick_branch(prob, score, reach, q0, prefer) -> int:
    """The branch a run keeps (see :func:`_solve_run`); ties: nearest the middle of the joint ranges."""
    m_full = reach.max()
    last = reach == m_full
    if prefer is not None and last[prefer]:
        return int(prefer)
    best = np.max(score, axis=1)
    if np.isfinite(best[last]).any():
        top = last & (best >= best[last].max() - 1e-9 * max(1.0, abs(best[last].max())))
        g_top = np.argmax(score, axis=1)
    else:
        top, g_top = last, np.zeros(len(reach), dtype=int)
    cand = np.flatnonzero(top)
    dist = [np.sum(((q0[g_top[bb], bb] - prob.home) / prob.half_range) ** 2) for bb in cand]
    dist = np.where(np.isnan(dist), np.inf, dist)
    return int(cand[int(np.argmin(dist))])
