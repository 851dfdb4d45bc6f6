"""The γ map: feed-direction stiffness over (point, γ), with the γ that was chosen.

Fig. 6 (b) of "A Feed-Direction Stiffness Based Trajectory Optimization Method for a Milling
Robot" draws H against γ along a tool path; this is the same picture for the
whole program, one panel per operation, with the infeasible poses blanked out and the
path-wide choice of :func:`robopp.redundancy.select_poses` drawn over it. Where γ or the arm
changes abruptly the plot says why: γ across a rapid (a joint move, the tool off the part) is
drawn dotted, and points where γ turns 10° or more from the point before (the planner's bound
in a cut: a steep ramp, e.g. γ meeting the next move's across a rapid), the IK branch changes,
a wrapping joint (J4, J6) goes onto another turn, or the feed runs along the tool axis (a
plunge or retract: another H over γ, the map's narrow columns) are marked, each with its legend
entry. Colours: viridis for H and the Okabe-Ito palette for the marks (both colour-blind safe).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from robopp.fileio import save_figure
from robopp.robot.kinematics import wrap_angle
from robopp.toolpath import MotionKind

__all__ = ["plot_gamma_map"]

_BIG_TURN = math.radians(10.0)      # a change of γ between neighbours this large is marked (the cut's bound)
_MASKED = "0.85"                    # infeasible cells (the axes' background)
#: The marked events: (label, marker, Okabe-Ito colour).
_EVENTS = {                         # drawn in this order, the later on top
    "axial": ("feed along the tool axis (plunge, retract): H over γ differs there", "v", "#F0E442"),
    "cut_turn": ("γ turns ≥ 10° from the point before in a cut (the bound; beyond it, a warning)", "X", "#D55E00"),
    "rapid_turn": ("γ turns ≥ 10° across a rapid (tool off the part)", "o", "#E69F00"),
    "branch": ("IK branch changes (at a rapid)", "^", "#56B4E9"),
    "turn": ("J4/J6 onto another turn (at a rapid)", "D", "#CC79A7"),
}
_AXIAL = math.cos(math.radians(30.0))   # |r̂·axis| above this: the stiff direction is along the tool axis


def _edges(x: np.ndarray) -> np.ndarray:
    """Cell edges around sorted centres x (m,) for pcolormesh."""
    x = np.asarray(x, dtype=float)
    if len(x) == 1:
        return np.array([x[0] - 0.5, x[0] + 0.5])
    mid = (x[1:] + x[:-1]) / 2
    return np.concatenate([[x[0] - (mid[0] - x[0])], mid, [x[-1] + (x[-1] - mid[-1])]])


def _broken(gamma_deg: np.ndarray) -> np.ndarray:
    """γ in degrees with NaN inserted where it wraps from +180 to -180 (no vertical lines)."""
    out = np.asarray(gamma_deg, dtype=float).copy()
    out[1:][np.abs(np.diff(out)) > 180.0] = np.nan
    return out


def _gamma_events(selection, toolpath) -> dict[str, np.ndarray]:
    """Points where γ or the arm changes abruptly, by kind (the keys of :data:`_EVENTS`).

    Returns
    -------
    dict of str to ndarray of int
        ``cut_turn``, ``rapid_turn``: points i where γ turns by 10° or more from point i - 1,
        inside a move or across the rapid that reaches i; ``branch``: the IK branch differs from
        point i - 1's; ``turn``: some joint moves by more than 180° from point i - 1 (a wrapping
        joint onto another turn); ``axial``: the stiff direction ``selection.feed_dir`` lies within
        30° of the tool axis (a plunge or retract: the heat map's narrow columns of another H).
    """
    gamma = np.asarray(selection.gamma, dtype=float)
    axial = np.flatnonzero(np.abs(np.sum(np.asarray(selection.feed_dir) * np.asarray(toolpath.axis), axis=1)) > _AXIAL)
    if len(gamma) < 2:
        return {name: np.zeros(0, dtype=int) for name in _EVENTS} | {"axial": axial}
    rapid = np.asarray(toolpath.kind)[1:] == MotionKind.RAPID
    turned = np.abs(wrap_angle(np.diff(gamma))) >= _BIG_TURN - 1e-6
    dq = np.abs(np.diff(np.asarray(selection.q, dtype=float), axis=0))
    return {
        "cut_turn": np.flatnonzero(turned & ~rapid) + 1,
        "rapid_turn": np.flatnonzero(turned & rapid) + 1,
        "branch": np.flatnonzero(np.diff(np.asarray(selection.branch)) != 0) + 1,
        "turn": np.flatnonzero(np.any(dq > np.pi, axis=1)) + 1,
        "axial": axial,
    }


def _chosen_gamma(ax, points: np.ndarray, gamma_deg: np.ndarray, rapid: np.ndarray) -> None:
    """The chosen γ of one panel's points: solid along the moves, dotted across the rapids between them."""
    from matplotlib import patheffects

    outline = [patheffects.withStroke(linewidth=2.8, foreground="black")]
    y = _broken(gamma_deg)
    y[1:][rapid[points[1:]]] = np.nan                     # a rapid's end point starts a new solid piece
    ax.plot(points, y, color="white", lw=1.4, path_effects=outline)
    x_r, y_r = [], []
    for k in np.flatnonzero(rapid[points[1:]]) + 1:
        if abs(gamma_deg[k] - gamma_deg[k - 1]) <= 180.0:
            x_r += [points[k - 1], points[k], np.nan]
            y_r += [gamma_deg[k - 1], gamma_deg[k], np.nan]
    if x_r:
        ax.plot(x_r, y_r, color="white", lw=1.4, ls=":", path_effects=outline)


def _legend_handles(objective: str, events: dict) -> list:
    """Legend entries: the chosen γ in and between moves, the infeasible cells, the marks that occur."""
    from matplotlib import patheffects
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    outline = [patheffects.withStroke(linewidth=2.8, foreground="black")]
    handles = [Line2D([], [], color="white", lw=1.4, path_effects=outline,
                      label=f"chosen γ ({objective}), along a move"),
               Line2D([], [], color="white", lw=1.4, ls=":", path_effects=outline,
                      label="chosen γ across a rapid (joint move)"),
               Patch(facecolor=_MASKED, edgecolor="0.5", label="infeasible pose (limits, reach, singularity)")]
    for name, (label, marker, colour) in _EVENTS.items():
        if len(events[name]):
            handles.append(Line2D([], [], ls="none", marker=marker, color=colour, markeredgecolor="black",
                                  label=f"{label}: {len(events[name])}"))
    return handles


def plot_gamma_map(selection, toolpath, path=None):
    """Draw the γ map of a pose selection.

    Parameters
    ----------
    selection : robopp.redundancy.PoseSelection
        With its ``map_*`` fields filled (``select_poses(..., gamma_map=True)``, the default).
    toolpath : Toolpath
        The toolpath the selection was made for (operations name the panels).
    path : str or Path, optional
        PNG file to write; when omitted the figure is only returned.

    Returns
    -------
    matplotlib.figure.Figure
        One panel per operation: H [N/mm] as a heat map over point index (x) and γ [deg] (y),
        infeasible poses masked (grey), the chosen γ in white (dotted across rapids), abrupt
        changes marked (:func:`_gamma_events`); the legend below the panels, the colour bar
        to their right.
    """
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    idx = np.asarray(selection.map_index, dtype=int)
    order = np.argsort(np.degrees(selection.map_gamma))
    gamma_deg = np.degrees(np.asarray(selection.map_gamma))[order] if len(idx) else np.zeros(0)
    H = np.asarray(selection.map_H)[:, order] / 1e3 if len(idx) else np.zeros((0, 0))
    ops = [int(o) for o in np.unique(toolpath.operation)] or [0]
    chosen = np.degrees(np.asarray(selection.gamma, dtype=float))
    rapid = np.asarray(toolpath.kind) == MotionKind.RAPID
    events = _gamma_events(selection, toolpath)
    fig = Figure(figsize=(10, 2.6 * len(ops) + 1.4), layout="constrained")
    axes = np.atleast_1d(fig.subplots(len(ops), 1, squeeze=False)[:, 0])
    finite = H[np.isfinite(H)]
    vmin, vmax = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    mesh = None
    for ax, op in zip(axes, ops):
        points = np.flatnonzero(toolpath.operation == op)
        cols = np.flatnonzero(toolpath.operation[idx] == op) if len(idx) else np.zeros(0, dtype=int)
        if len(cols):
            masked = np.ma.masked_invalid(H[cols].T)
            mesh = ax.pcolormesh(_edges(idx[cols]), _edges(gamma_deg), masked, shading="flat",
                                 cmap="viridis", vmin=vmin, vmax=vmax)
        else:
            ax.text(0.5, 0.5, "no γ map (gamma_map=False)", ha="center", va="center", transform=ax.transAxes)
        _chosen_gamma(ax, points, chosen[points], rapid)
        for name, (label, marker, colour) in _EVENTS.items():
            here = events[name][toolpath.operation[events[name]] == op]
            if len(here):
                ax.plot(here, chosen[here], ls="none", marker=marker, ms=6 if name == "axial" else 8, color=colour,
                        markeredgecolor="black")
        name = toolpath.operations[op].name if op < len(toolpath.operations) else f"operation {op}"
        ax.set_title(name, fontsize="medium")
        ax.set_ylabel("γ about the tool axis [deg]")
        if len(points):
            ax.set_xlim(points[0] - 0.5, points[-1] + 0.5)
        ax.set_ylim(-180, 180)
        ax.set_yticks(np.arange(-180, 181, 90))
        ax.set_facecolor(_MASKED)            # masked (infeasible) cells show the background
    axes[-1].set_xlabel("CL point index (program order)")
    if mesh is not None:
        fig.colorbar(mesh, ax=list(axes), label="feed-direction stiffness H [N/mm]")
    fig.legend(handles=_legend_handles(selection.objective, events), loc="outside lower center", ncols=2,
               fontsize="small", frameon=False)
    fig.suptitle(f"{Path(toolpath.source).name}: feed-direction stiffness H over (point, γ) and the chosen γ")
    if path is not None:
        save_figure(fig, path)
    return fig
