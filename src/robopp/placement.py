"""Placement: the workpiece frame in which a whole part is reachable, clear of every margin and stiff.

A CAM program fixes the part's geometry in the workpiece frame; where that frame sits in the
robot's base frame (the cell's user frame, ``--frame``) decides whether the arm can reach
every point and how stiff it is there. :func:`place` searches it, coarse to fine:

1. candidates: the part's centre (of its bounding box) at a distance ``rho`` from the J1 axis
   in front of the robot (+X of the base frame: J1 turns the rest) and a height ``z``, the
   part turned by ``rz`` about the vertical, and optionally tilted by ``rx``, ``ry`` up to
   ``tilt``; the part's lowest point no lower than the robot's foot and every point at least
   a quarter of the reach from the J1 axis (off the robot's base);
2. each candidate judged on a sub-sample of the points (:func:`robopp.redundancy.pose_table`:
   the same IK, limits and margins the planner uses): the fraction of points that have a γ
   clear of every margin on one IK branch, then the stiffness objective on the best γ per point
   (mean or weakest H), then the reach margin;
3. the best few refined on a finer grid around them and a larger sub-sample;
4. the best ``n_best`` of those planned on the whole path (:func:`robopp.redundancy.select_poses`,
   the objective asked for) and timed (:func:`robopp.timing.time_motion`): reach margin, min and
   mean H and cycle time of the plan itself. A candidate whose plan fails is dropped.

Frames and units: the frame is ``T_base_workpiece`` (4×4, m), printed as X,Y,Z,RX,RY,RZ [mm,
deg, fixed-axis XYZ] (docs/architecture.md, Frames), the form ``--frame`` reads.
"""

from __future__ import annotations

import itertools
import logging
import math
from dataclasses import dataclass, field, replace

import numpy as np

from robopp.errors import ReachError, RobotppError
from robopp.limits import DEFAULT_LIMITS, Limits
from robopp.toolpath import Toolpath

__all__ = ["Placement", "PlacementSearch", "place", "frame_text", "numbers_text", "plot_placement"]

logger = logging.getLogger(__name__)
logger.addHandler(logging.NullHandler())

_COARSE = dict(points=48, n_gamma=12, rho=7, z=7, rz=8)      # stage 2: sub-sample and grid sizes
_FINE = dict(points=160, n_gamma=24)                          # stage 3
_KEEP = 4                                                     # coarse candidates refined
_BASE_CLEARANCE = 0.25                                        # points at least this × reach from the J1 axis


@dataclass(frozen=True)
class Placement:
    """One workpiece frame and how the part fares in it.

    Attributes
    ----------
    T_base_workpiece : ndarray, shape (4, 4)
        The frame in the robot base frame [m].
    clear_fraction : float
        Share of the judged points with a γ clear of every margin on the branch judged best.
    reach_margin : float
        Smallest reach margin over the points [m] (reach less the wrist centre's distance from
        the shoulder): over the planned poses when ``planned``, else the best γ of the sub-sample.
    H_min, H_mean : float
        Feed-direction stiffness [N/m], of the plan (``planned``) or of the best γ per judged point.
    cycle_time : float or None
        Estimated cycle time of the plan [s] (None when not planned).
    planned : bool
        Whether the whole path was planned in this frame.
    error : str or None
        Why planning the whole path failed here.
    """

    T_base_workpiece: np.ndarray
    clear_fraction: float
    reach_margin: float
    H_min: float
    H_mean: float
    cycle_time: float | None = None
    planned: bool = False
    error: str | None = None
    selection: object = field(default=None, repr=False)

    @property
    def frame(self) -> np.ndarray:
        """X, Y, Z [mm], RX, RY, RZ [deg] (fixed-axis XYZ), as ``--frame`` takes them."""
        from robopp.robot.transforms import xyzwpr_from_pose

        return xyzwpr_from_pose(self.T_base_workpiece)


def frame_text(T_base_workpiece) -> str:
    """``X,Y,Z,RX,RY,RZ`` [mm, deg] of a frame, as ``--frame`` reads it: to one decimal, more
    where the frame has them (a cell given with more), so that it reads back as that frame."""
    from robopp.robot.transforms import xyzwpr_from_pose

    return numbers_text(xyzwpr_from_pose(T_base_workpiece))


def numbers_text(values) -> str:
    """The numbers ``values`` comma-separated, each to the fewest decimals (at least one, at most
    six) that keep it within 1e-9 of its value; no ``-0.0``."""
    def text(v: float) -> str:
        for places in range(1, 7):
            out = f"{v:.{places}f}"
            if abs(float(out) - v) <= 1e-9:
                break
        return "0.0" if float(out) == 0.0 else out

    return ",".join(text(float(v)) for v in values)


def _frame(centre, rho, z, rx, ry, rz) -> np.ndarray:
    """T_base_workpiece putting the part's ``centre`` (workpiece frame) at (rho, 0, z) [m] in the base
    frame, to the tenth of a mm and degree: the frame exactly as ``--frame`` reads its text
    (:func:`frame_text`), so that the frame printed is the frame planned."""
    from robopp.robot.transforms import pose_from_xyzwpr

    angles = [round(math.degrees(a), 1) for a in (rx, ry, rz)]
    R = pose_from_xyzwpr([0.0, 0.0, 0.0, *angles])[:3, :3]
    origin = np.round(1e3 * (np.array([rho, 0.0, z]) - R @ centre), 1)
    rounded = pose_from_xyzwpr([*origin, *angles])
    return pose_from_xyzwpr([float(v) for v in frame_text(rounded).split(",")])   # its angles as printed


def _subsample(toolpath: Toolpath, count: int) -> np.ndarray:
    """About ``count`` point indices: evenly along the path, plus the extreme points of each coordinate."""
    n = toolpath.n_points
    even = np.unique(np.linspace(0, n - 1, min(count, n)).round().astype(int))
    extremes = np.concatenate([np.argmin(toolpath.p, axis=0), np.argmax(toolpath.p, axis=0)])
    return np.union1d(even, extremes)


@dataclass(frozen=True)
class PlacementSearch:
    """What :func:`place` found.

    Attributes
    ----------
    best : list of Placement
        The candidates planned on the whole path, best first.
    rho, z : ndarray, shape (a,), (b,)
        The coarse grid of the part centre's distance from the J1 axis and height [m], base frame.
    clear, H : ndarray, shape (a, b)
        Over that grid, the best over the part's rotations of the share of points clear of every
        margin and of the stiffness objective [N/m] (0 where no point is clear).
    """

    best: list
    rho: np.ndarray
    z: np.ndarray
    clear: np.ndarray
    H: np.ndarray


@dataclass(frozen=True)
class _Judged:
    key: tuple              # sort key, larger is better
    params: tuple           # (rho, z, rx, ry, rz)
    placement: Placement


def _judge(profile, toolpath, idx, params, centre, *, n_gamma, limits, objective, stiff_dir, floor,
           clearance) -> _Judged:
    """Score one candidate frame on the points ``idx`` (see the module docstring, stage 2)."""
    from robopp.redundancy import pose_table
    from robopp.robot.profile import with_cell

    T = _frame(centre, *params)
    p_base = toolpath.p[idx] @ T[:3, :3].T + T[:3, 3]
    if p_base[:, 2].min() < floor or np.hypot(p_base[:, 0], p_base[:, 1]).min() < clearance:
        return _Judged((-1.0, -1.0, -np.inf, -np.inf), params, Placement(T, 0.0, -np.inf, 0.0, 0.0))
    cell = with_cell(profile, T_base_workpiece=T)
    ok, clear, H, reach = pose_table(cell, toolpath, idx, n_gamma=n_gamma, limits=limits, stiff_dir=stiff_dir)
    frac_clear = clear.any(axis=1).mean(axis=0)             # (B,)
    frac_ok = ok.any(axis=1).mean(axis=0)
    best_H = np.max(np.where(clear, H, 0.0), axis=1)        # (m, B): the best clear γ per point
    stat = best_H.min(axis=0) if objective == "stiffness-min" else best_H.mean(axis=0)
    b = int(np.lexsort((stat, frac_ok, frac_clear))[-1])
    margin = float(reach.min())
    key = (float(frac_clear[b]), float(frac_ok[b]), float(stat[b]), margin)
    return _Judged(key, params, Placement(T, float(frac_clear[b]), margin, float(best_H[:, b].min()),
                                          float(best_H[:, b].mean())))


def _plan(profile, toolpath, judged: _Judged, *, options) -> Placement:
    """Stage 4: plan, give the rapids their via points and time the whole path in the candidate's
    frame, as a conversion does (:func:`robopp.pipeline.plan_motion`)."""
    import warnings

    from robopp.pipeline import plan_motion
    from robopp.redundancy.problem import _wrist_distance
    from robopp.robot.kinematics import fk
    from robopp.robot.profile import with_cell
    from robopp.toolpath import MotionKind

    T = judged.placement.T_base_workpiece
    cell = with_cell(profile, T_base_workpiece=T)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            path, sel, _, timing = plan_motion(cell, toolpath, options)
    except RobotppError as error:
        return Placement(T, judged.placement.clear_fraction, judged.placement.reach_margin, 0.0, 0.0,
                         planned=False, error=str(error))
    flange = fk(cell.kinematics, sel.q)
    margin = np.full(len(sel.q), np.inf)
    for back in (False, True):
        mask = sel.branch >= 4 if back else sel.branch < 4
        if mask.any():
            dist, arm = _wrist_distance(cell.kinematics, flange[mask], back=back)
            margin[mask] = arm - dist
    feed = np.asarray(path.kind) == MotionKind.FEED
    H = sel.H[feed] if feed.any() else sel.H
    return Placement(T, judged.placement.clear_fraction, float(margin.min()), float(H.min()), float(H.mean()),
                     cycle_time=float(timing.cycle_time), planned=True, selection=sel)


@dataclass(frozen=True)
class _CoarseGrid:
    """Stage 2's candidates (module docstring): the part centre's distance from the J1 axis and
    height [m], base frame, its turn about the vertical and tilts [rad], and the grid steps."""

    rho: np.ndarray
    z: np.ndarray
    rz: np.ndarray
    tilts: list
    d_rho: float
    d_z: float
    d_rz: float

    @classmethod
    def of(cls, kin, reach: float, tilt: float) -> _CoarseGrid:
        """The grid for an arm of ``kin`` with wrist-centre reach ``reach`` [m], tilts up to ``tilt`` [rad]."""
        d_rho = 0.8 * reach / (_COARSE["rho"] - 1)
        d_z = 1.6 * reach / (_COARSE["z"] - 1)
        d_rz = 2 * math.pi / _COARSE["rz"]
        return cls(rho=kin.a1 + 0.2 * reach + d_rho * np.arange(_COARSE["rho"]),
                   z=kin.c1 - 0.9 * reach + d_z * np.arange(_COARSE["z"]), rz=d_rz * np.arange(_COARSE["rz"]),
                   tilts=[0.0] if tilt <= 0 else [-tilt, 0.0, tilt], d_rho=d_rho, d_z=d_z, d_rz=d_rz)


def _coarse_stage(profile, toolpath, grid: _CoarseGrid, centre, common):
    """Stage 2: every candidate of the coarse grid judged on a small sub-sample, best first, and over
    (rho, z) the best share of clear points and stiffness objective [N/m] (for :func:`plot_placement`)."""
    idx = _subsample(toolpath, _COARSE["points"])
    coarse = [_judge(profile, toolpath, idx, (rho, z, rx, ry, rz), centre, n_gamma=_COARSE["n_gamma"], **common)
              for rho in grid.rho for z in grid.z for rx in grid.tilts for ry in grid.tilts for rz in grid.rz]
    clear_map = np.zeros((len(grid.rho), len(grid.z)))
    H_map = np.zeros((len(grid.rho), len(grid.z)))
    for j in coarse:
        a, b = int(np.argmin(np.abs(grid.rho - j.params[0]))), int(np.argmin(np.abs(grid.z - j.params[1])))
        if j.key[0] > clear_map[a, b] or (j.key[0] == clear_map[a, b] and j.key[2] > H_map[a, b]):
            clear_map[a, b], H_map[a, b] = j.key[0], max(j.key[2], 0.0)
    coarse.sort(key=lambda j: j.key, reverse=True)
    logger.info("placement: %d coarse candidates, best %s", len(coarse), coarse[0].key)
    return coarse, clear_map, H_map


def _fine_stage(profile, toolpath, coarse, grid: _CoarseGrid, tilt: float, centre, common) -> list:
    """Stage 3: around the best :data:`_KEEP` coarse candidates, half a grid step each way in rho, z
    and rz (and in the tilts), judged on a larger sub-sample; best first."""
    idx = _subsample(toolpath, _FINE["points"])
    d_tilt = tilt / 2
    tilt_steps = [(0.0, 0.0)] if tilt <= 0 else [(0.0, 0.0), (d_tilt, 0.0), (-d_tilt, 0.0), (0.0, d_tilt),
                                                 (0.0, -d_tilt)]
    seen, fine = set(), []
    for best in coarse[:_KEEP]:
        rho0, z0, rx0, ry0, rz0 = best.params
        for dr, dz, drz, (dtx, dty) in itertools.product((-0.5, 0.0, 0.5), (-0.5, 0.0, 0.5), (-0.5, 0.0, 0.5),
                                                         tilt_steps):
            params = (rho0 + dr * grid.d_rho, z0 + dz * grid.d_z, float(np.clip(rx0 + dtx, -tilt, tilt)),
                      float(np.clip(ry0 + dty, -tilt, tilt)), rz0 + drz * grid.d_rz)
            k = tuple(round(v, 6) for v in params)
            if k not in seen:
                seen.add(k)
                fine.append(_judge(profile, toolpath, idx, params, centre, n_gamma=_FINE["n_gamma"], **common))
    fine.sort(key=lambda j: j.key, reverse=True)
    return fine


def _plan_stage(profile, toolpath, fine, n_best: int, options):
    """Stage 4: plan the whole path in the best few, and in the profile's own cell (so a placement is
    never less stiff than where the part already is). Returns (planned, failed) placements."""
    own = Placement(profile.T_base_workpiece, 0.0, -np.inf, 0.0, 0.0)
    planned, failed = [], []
    finalists = [j for j in fine[:max(2 * n_best, n_best + 2)]]
    for judged in finalists + [_Judged((), (), own)]:
        if len(planned) >= n_best and judged.placement is not own:
            continue
        result = _plan(profile, toolpath, judged, options=options)
        (planned if result.planned else failed).append(result)
    return planned, failed


def place(profile, toolpath: Toolpath, *, objective: str = "stiffness", limits: Limits | None = None,
          tilt: float = 0.0, stiff_dir=None, n_best: int = 3, options=None) -> PlacementSearch:
    """Search the workpiece frame for ``toolpath`` on the robot of ``profile`` (see the module docstring).

    Parameters
    ----------
    profile : robopp.robot.profile.Profile
        The robot and its tool (its workpiece frame is ignored).
    objective : {"stiffness", "stiffness-min"}
        Maximise the mean or the weakest feed-direction stiffness (then the mean).
    limits : Limits, optional
        The limits and margins (:mod:`robopp.limits`).
    tilt : float
        Largest tilt of the part about the base X and Y axes [rad] (0: the part stays level).
    n_best : int
        How many candidates to plan on the whole path and return.
    options : robopp.pipeline.ConvertOptions, optional
        The conversion's other choices (timing limits, ...) for stage 4; ``objective``,
        ``limits`` and ``stiff_dir`` are those given here.

    Returns
    -------
    PlacementSearch
        ``best``: the planned candidates, best first (every margin clear on more points first,
        then the objective), at least one; and the coarse grid, for :func:`plot_placement`.

    Raises
    ------
    ReachError
        No candidate frame lets the whole path be planned (the message gives the best one's reason).
    """
    from robopp.pipeline import ConvertOptions

    if objective not in ("stiffness", "stiffness-min"):
        raise RobotppError(f"placement maximises 'stiffness' or 'stiffness-min', got {objective!r}")
    lim = DEFAULT_LIMITS if limits is None else limits
    kin = profile.kinematics
    reach = kin.c2 + math.hypot(kin.a2, kin.c3)
    centre = (toolpath.p.min(axis=0) + toolpath.p.max(axis=0)) / 2
    options = replace(options or ConvertOptions(), objective=objective, limits=lim, stiff_dir=stiff_dir,
                      auto_frame=False)
    common = dict(limits=lim, objective=objective, stiff_dir=stiff_dir,
                  floor=-float(profile.chain.T_base_link_base[2, 3]),          # the robot's foot, base frame [m]
                  clearance=_BASE_CLEARANCE * reach)
    grid = _CoarseGrid.of(kin, reach, tilt)
    coarse, clear_map, H_map = _coarse_stage(profile, toolpath, grid, centre, common)
    fine = _fine_stage(profile, toolpath, coarse, grid, tilt, centre, common)
    planned, failed = _plan_stage(profile, toolpath, fine, n_best, options)
    if not planned:
        best = failed[0] if failed else fine[0].placement
        why = (best.error or f"{100 * best.clear_fraction:.0f} % of the points clear").split("; `robopp place")[0]
        raise ReachError([], f"{toolpath.source}: no workpiece frame found in which robot '{profile.name}' reaches "
                             f"the whole part within its limits and margins (best frame "
                             f"{frame_text(best.T_base_workpiece)}: {why}); use a larger robot, try --tilt, or "
                             f"split the part")
    if objective == "stiffness-min":
        planned.sort(key=lambda p: (p.H_min, p.H_mean), reverse=True)
    else:
        planned.sort(key=lambda p: (p.H_mean, p.H_min), reverse=True)
    return PlacementSearch(planned[:n_best], grid.rho, grid.z, clear_map, H_map)


def plot_placement(search: PlacementSearch, toolpath: Toolpath, profile, path=None):
    """Draw where the part can go: over the part centre's distance from J1 and height (base frame,
    mm), the share of points clear of every margin (contours) and the stiffness objective (colour,
    N/mm), with the best frame's part and the arm's reach. Writes a PNG to ``path`` when given."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    kin = profile.kinematics
    fig, ax = plt.subplots(figsize=(7.5, 6))
    R, Z = np.meshgrid(1e3 * search.rho, 1e3 * search.z, indexing="ij")
    H = np.where(search.clear >= 1.0, search.H / 1e3, np.nan)
    mesh = ax.pcolormesh(R, Z, H, shading="nearest", cmap="viridis")
    fig.colorbar(mesh, ax=ax, label="feed-direction stiffness H [N/mm] (whole part clear)")
    if np.ptp(search.clear) > 0:
        cs = ax.contour(R, Z, search.clear, levels=[0.5, 0.9, 0.999], colors="w", linewidths=0.8)
        ax.clabel(cs, fmt=lambda v: f"{100 * v:.0f} % clear", fontsize=7)
    best = search.best[0]
    p = toolpath.p @ best.T_base_workpiece[:3, :3].T + best.T_base_workpiece[:3, 3]
    ax.plot(1e3 * np.hypot(p[:, 0], p[:, 1]), 1e3 * p[:, 2], ".", color="tab:red", ms=1.5, label="part (best frame)")
    reach = kin.c2 + math.hypot(kin.a2, kin.c3)
    t = np.linspace(-math.pi / 2, math.pi / 2, 100)
    ax.plot(1e3 * (kin.a1 + reach * np.cos(t)), 1e3 * (kin.c1 + reach * np.sin(t)), "--", color="0.5",
            label="wrist-centre reach")
    ax.set_xlabel("distance from the J1 axis [mm]")
    ax.set_ylabel("height in the base frame [mm]")
    ax.set_title(f"{profile.name}: where {toolpath.source.rsplit('/', 1)[-1]} fits ({frame_text(best.T_base_workpiece)})",
                 fontsize=9)
    ax.set_aspect("equal")
    ax.legend(loc="lower left", fontsize=7)
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig
