"""Every limit a robot program must respect, defined once, for the planner and for ``robopp check``.

The planner (:mod:`robopp.redundancy`), the rapid repair and the checker (:mod:`robopp.checking`)
import :class:`Limits` and the kernels below; nothing else states a limit. What ``convert``,
``hem``, ``post`` and ``batch`` write is checked with the same :class:`Limits` before it is
renamed into place, so their programs pass ``robopp check`` with the same settings.

Two kinds of limit:

*Hard* — a program that breaks one is refused (or repaired): the joint ranges themselves,
the singularity floor (``singularity_floor``: the wrist or elbow so close to singular that the
motion itself fails), the joint step between neighbouring points of a cut, the corridor and
dip of a joint-interpolated rapid, the programmed speed against the CAM feed, and the
controller's name, point and number formats (held by the emitters).

*Soft* — preferences with a cost that grows as the limit is approached: the joint-limit
margin (``joint_margin``) and the wrist and elbow margins (``wrist_margin``,
``elbow_margin``). A path that passes inside one converts; the timing slows it where the
joints bind, and the warning and the report name the points and their margin.

Units are SI inside (metres, radians); the command-line options take mm and degrees.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from robopp.robot.cell import point_blocks

__all__ = ["Limits", "DEFAULT_LIMITS", "RAPID_SAMPLES", "RAPID_SLACK", "STEP_TOLERANCE", "step_travel",
           "step_bound", "rapid_corridor", "margin_cost"]

#: Intervals a joint-interpolated rapid is sampled in, by the planner and by ``check`` alike
#: (linear in joint values, end points included: between samples the TCP can go further by
#: at most the bow of one 1/24 part of the move, 0.1 % of the radius for a 120° J1 swing).
RAPID_SAMPLES = 24
#: The planner keeps rapids this far [m] inside their corridor and dip limit, so that the
#: rounding of the written positions (a pulse, 0.001 mm) cannot take them outside.
RAPID_SLACK = 1e-4
#: ``check`` allows a joint step this much [rad] over :func:`step_bound` (0.01°): the written
#: joint values are rounded, and Cartesian positions are solved back through the IK.
STEP_TOLERANCE = math.radians(0.01)


@dataclass(frozen=True, slots=True)
class Limits:
    """The limits of a program, with their defaults.

    Attributes
    ----------
    joint_margin : float
        Preferred distance of every joint from its limit [rad] (2°; soft: room for
        deflection compensation). ``--joint-margin DEG``.
    wrist_margin : float
        Preferred angle of J5 from its singular position [rad] (10°; soft: J4/J6 rates
        for a rotation about the lost axis grow like 1/sin θ5, 5.8× at 10°). ``--wrist-margin DEG``.
    elbow_margin : float
        Preferred angle of the elbow from stretched or folded [rad] (5°; soft: the arm-plane
        Jacobian determinant is then 8.7 % of its best). ``--elbow-margin DEG``.
    singularity_floor : float
        Hard floor of the wrist and elbow angles [rad] (2°): J4/J6 would have to turn 29×
        faster than the tool there; a point closer has no usable pose. ``--singularity-floor DEG``.
    max_joint_step : float
        Largest change of any joint between neighbouring points of a cut [rad] (5°), for
        points up to :attr:`step_length` apart, and per :attr:`step_length` beyond (see
        :func:`step_bound`). ``--max-joint-step DEG``.
    step_length : float
        Travel over which one ``max_joint_step`` is allowed [m] (1 mm).
    step_lever : float
        Lever [m] that turns a tool-axis rotation into travel (0.1 m: a 0.01 rad turn of the
        axis counts as 1 mm).
    sweep_limit : float
        Smallest corridor radius of a joint-interpolated rapid (MOVJ / ``J``) [m] (10 mm):
        the TCP may leave the straight segment between the end points by
        ``max(sweep_limit, sweep_ratio × length)``. 10 mm is less than the usual clearance
        of a retract. ``--sweep-limit MM``.
    sweep_ratio : float
        Part of the segment length the corridor radius reaches on long rapids (0.25: a long
        traverse may bow as a joint move naturally does).
    dip_limit : float
        Largest depth of the TCP below the lower end point of a rapid, along the tool axis
        (towards the work) [m] (1 mm). ``--dip-limit MM``.
    feed_excess : float
        Largest relative excess of a programmed feed speed over the CAM feed (0.5 %).
    speed_ratio : float
        Largest joint speed over its limit, and TCP speed over ``tcp_speed_max`` (1).
    position_tol : float
        Largest TCP distance from its CL point [m] (0.01 mm, widened by the program's own
        resolution in ``check``).
    angle_tol : float
        Largest tool-axis angle from the CL axis [rad] (0.01°, widened likewise).
    """

    joint_margin: float = math.radians(2.0)
    wrist_margin: float = math.radians(10.0)
    elbow_margin: float = math.radians(5.0)
    singularity_floor: float = math.radians(2.0)
    max_joint_step: float = math.radians(5.0)
    step_length: float = 1e-3
    step_lever: float = 0.1
    sweep_limit: float = 0.010
    sweep_ratio: float = 0.25
    dip_limit: float = 1e-3
    feed_excess: float = 0.005
    speed_ratio: float = 1.0
    position_tol: float = 1e-5
    angle_tol: float = math.radians(0.01)

    def __post_init__(self):
        for name in self.__slots__:
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"Limits.{name} must be a finite number >= 0, got {value!r}")
        for name in ("max_joint_step", "step_length", "speed_ratio"):
            if not getattr(self, name) > 0:
                raise ValueError(f"Limits.{name} must be positive, got {getattr(self, name)!r}")
        if self.singularity_floor >= math.pi / 2:
            raise ValueError(f"Limits.singularity_floor must be below 90°, got {math.degrees(self.singularity_floor)}°")

    @property
    def wrist_floor(self) -> float:
        """Hard floor of the wrist angle [rad]: the smaller of the floor and the margin."""
        return min(self.singularity_floor, self.wrist_margin)

    @property
    def elbow_floor(self) -> float:
        """Hard floor of the elbow angle [rad]: the smaller of the floor and the margin."""
        return min(self.singularity_floor, self.elbow_margin)

    def describe(self) -> list[tuple[str, str, str]]:
        """(name, value with unit, hard or soft) of every limit, for reports and docs."""
        deg, mm = math.degrees, 1e3
        return [
            ("joint margin", f"{deg(self.joint_margin):g}°", "soft"),
            ("wrist margin", f"{deg(self.wrist_margin):g}°", "soft"),
            ("elbow margin", f"{deg(self.elbow_margin):g}°", "soft"),
            ("singularity floor (wrist, elbow)", f"{deg(self.singularity_floor):g}°", "hard"),
            ("joint limits", "profile q_min..q_max", "hard"),
            ("joint step", f"{deg(self.max_joint_step):g}° per {mm * self.step_length:g} mm of travel "
                           f"(tip + {self.step_lever:g} m × axis turn)", "hard"),
            ("rapid corridor", f"max({mm * self.sweep_limit:g} mm, {self.sweep_ratio:g} × length)", "hard"),
            ("rapid dip", f"{mm * self.dip_limit:g} mm below the lower end, along the tool axis", "hard"),
            ("feed speed", f"<= CAM feed + {100 * self.feed_excess:g} %", "hard"),
            ("joint and TCP speed", f"<= {self.speed_ratio:g} × limit", "hard"),
            ("deviation", f"{mm * self.position_tol:g} mm, {deg(self.angle_tol):g}° (+ program resolution)",
             "hard"),
        ]


#: The defaults, for callers that take ``limits=None``.
DEFAULT_LIMITS = Limits()


def step_travel(p: np.ndarray, axis: np.ndarray, limits: Limits = DEFAULT_LIMITS) -> np.ndarray:
    """Travel between neighbouring points [m]: tip distance plus ``step_lever`` × tool-axis turn.

    Parameters
    ----------
    p : ndarray, shape (n, 3)
        Tool-tip positions [m] (any one frame).
    axis : ndarray, shape (n, 3)
        Unit tool axes (either sign convention, the same at every point).

    Returns
    -------
    ndarray, shape (n - 1,)
        Computed a block of steps at a time (:func:`robopp.robot.cell.point_blocks`: bounded memory).
    """
    p, axis = np.asarray(p, float), np.asarray(axis, float)
    travel = np.empty(max(len(p) - 1, 0))
    for steps in point_blocks(len(travel)):
        ends = slice(steps.start, steps.stop + 1)                   # the points of those steps
        tip, ax = p[ends], axis[ends]
        turn = np.arccos(np.clip(np.sum(ax[1:] * ax[:-1], axis=1), -1.0, 1.0))
        travel[steps] = np.linalg.norm(np.diff(tip, axis=0), axis=1) + limits.step_lever * turn
    return travel


def step_bound(p: np.ndarray, axis: np.ndarray, limits: Limits = DEFAULT_LIMITS) -> np.ndarray:
    """Largest joint change allowed between neighbouring points [rad], shape (n - 1,).

    ``max_joint_step`` for points up to ``step_length`` of :func:`step_travel` apart, and per
    ``step_length`` beyond: the controller interpolates between sparse points in Cartesian
    space, so their joint steps grow with the distance.
    """
    bound = step_travel(p, axis, limits)
    bound /= limits.step_length
    np.maximum(bound, 1.0, out=bound)
    bound *= limits.max_joint_step
    return bound


def rapid_corridor(x: np.ndarray, up: np.ndarray, limits: Limits = DEFAULT_LIMITS):
    """How far the sampled TCP path of joint-interpolated rapids leaves its corridor.

    Parameters
    ----------
    x : ndarray, shape (k, s, 3)
        TCP positions [m] along each of k moves, ``s >= 2`` samples from the start point
        (``x[:, 0]``) to the end point (``x[:, -1]``).
    up : ndarray, shape (k, 3)
        Unit direction out of the work at each move (minus the mean TCP z axis of its end
        points: the tool axis from the tip towards the spindle).

    Returns
    -------
    excess : ndarray, shape (k,)
        The larger of (sweep less its limit) and (dip less its limit) [m]; <= 0: the move is
        inside its corridor.
    sweep : ndarray, shape (k,)
        Largest distance of the TCP from the straight segment between the end points [m].
    dip : ndarray, shape (k,)
        Largest depth of the TCP below the lower end point along ``up`` [m] (>= 0).
    length : ndarray, shape (k,)
        Length of the segment [m].
    """
    x = np.asarray(x, float)
    start, end = x[:, :1, :], x[:, -1:, :]
    d = end - start
    dd = np.einsum("kij,kij->ki", d, d)
    t = np.clip(np.einsum("ksj,kij->ks", x - start, d) / np.where(dd > 0, dd, 1.0), 0.0, 1.0)
    sweep = np.linalg.norm(x - (start + t[..., None] * d), axis=2).max(axis=1)
    height = np.einsum("ksj,kj->ks", x, up)
    dip = np.maximum(np.minimum(height[:, 0], height[:, -1]) - height.min(axis=1), 0.0)
    length = np.sqrt(dd[:, 0])
    excess = np.maximum(sweep - np.maximum(limits.sweep_limit, limits.sweep_ratio * length), dip - limits.dip_limit)
    return excess, sweep, dip, length


def margin_cost(distance: np.ndarray, margin: float, floor: float) -> np.ndarray:
    """Soft cost of being ``distance`` from a limit whose preferred margin is ``margin``.

    0 at or beyond the margin, rising quadratically to 1 at the ``floor`` (and beyond it),
    in units of one point's normalised objective: the planner pays up to the whole stiffness
    of a point to keep it out of the margin.
    """
    distance = np.asarray(distance, float)
    if margin <= floor:
        return np.zeros_like(distance)
    inside = np.clip((margin - distance) / (margin - floor), 0.0, 1.0)
    return inside ** 2
