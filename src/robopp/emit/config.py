"""Arm configuration flags written next to Cartesian positions (Yaskawa RCONF, Fanuc CONFIG).

A Cartesian position names a pose; the controller's inverse kinematics has up to eight
solutions for it, plus ±360° turns of the axes that can go past ±180°. The flags pick one.
They are derived here from the joint angles ``q`` the program was planned with, so that
the controller runs the same joints robopp chose.

Geometry (both controllers) is computed from the forward kinematics only, without
assuming a parameterisation of the arm:

- wrist centre ``W``: the midpoint of the flange origins at wrist angles (q4, q5, q6) = (0, 0, 0)
  and (0, pi, 0) (a spherical wrist turns the flange about ``W``);
- elbow ``E`` and shoulder ``L``: the centres of the circles ``W`` runs on when q3, resp. q2,
  turn (three samples each);
- *front*: ``W`` lies on the same side of the S/J1 axis as at q2 = q3 = 0 (the arm's own
  forward direction, which turns with q1). A boundary point is the shoulder singularity;
- *upper arm* (elbow up): the elbow lies on the same side of the line L→W as at
  q2 = q3 = 0, where the upper arm is vertical and the forearm horizontal (elbow up by
  construction). A boundary point is the elbow singularity.

Yaskawa ``///RCONF l,m,n,o,p,q[,...]``: six fields in the NX100 "Job Data Format" (§4.1,
``///RCONF <l>,<m>,<n>,<o>,<p>,<q>``); the DX100 one (and DX200, YRC1000) adds ``r1`` to ``r18``,
"unused", 24 fields in all. Other writers use 8 (RoboDK's Motoman post, PowerMill). The count a
job is written with is :func:`rconf_fields` (the profile's controller generation); the reader
takes 6, 8 or 24 fields, the ones after the sixth 0:

===== ============================ ===================================================
field 0                            1
===== ============================ ===================================================
l     Flip                         No flip
m     Upper arm                    Lower arm
n     Front                        Rear
o     R < 180                      R >= 180   (|θR| >= 180°)
p     T < 180                      T >= 180   (|θT| >= 180°)
q     S < 180                      S >= 180   (|θS| >= 180°)
===== ============================ ===================================================

*Flip* follows the NX100 operator's manual ("Manipulator Types", §3.9): the R-axis is in
the flip position when θR, taken modulo 360°, lies in (-90°, 90°]; of the two wrist
solutions (R, B, T) and (R ± 180°, -B, T ± 180°) exactly one is "flip".

Fanuc ``CONFIG : 'F U T, t1, t2, t3'``: ``F``/``N`` wrist flip (F when J5 > 0), ``U``/``D``
elbow up/down, ``T``/``B`` front (toward)/back; the three turn numbers count the joints of the
controller's ``$SCR_GRP[1].$TURN_AXIS`` (:func:`fanuc_turn_axes`, J1, J4, J6 on the R-2000iC),
each ``floor((deg + 180) / 360)``, so 0 for angles in [-180°, 180°). The manual's table puts
-180° in turn -1 instead: an angle on a turn boundary is refused in Cartesian positions
(:func:`check_turn_boundaries`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "ArmSides",
    "arm_sides",
    "RCONF_FIELDS",
    "rconf_fields",
    "fanuc_turn_axes",
    "rconf_from_joints",
    "fanuc_config_from_joints",
    "fanuc_config_text",
    "fanuc_config_from_text",
    "turn_numbers",
    "joints_matching_rconf",
    "joints_matching_fanuc_config",
    "check_unflagged_axes",
    "check_turn_boundaries",
    "rconf_unflagged_axes",
    "fanuc_unflagged_axes",
    "rconf_turn_boundaries",
    "fanuc_turn_boundaries",
]


@dataclass(frozen=True, slots=True)
class ArmSides:
    """Which side of its singular boundaries each arm pose lies on.

    Attributes
    ----------
    front : ndarray, shape (n,), bool
        Wrist centre in front of the S/J1 axis.
    upper : ndarray, shape (n,), bool
        Elbow up (upper arm configuration).
    """

    front: np.ndarray
    upper: np.ndarray


def _flange_positions(kin, q: np.ndarray) -> np.ndarray:
    """(n, 3) flange positions [m], base frame: the TCP positions of a tool at the flange."""
    from robopp.robot.cell import tcp_positions

    return tcp_positions(kin, q, np.eye(4))


def _wrist_centre(kin, q: np.ndarray) -> np.ndarray:
    a = q.copy()
    a[:, 3:] = 0.0
    b = a.copy()
    b[:, 4] = np.pi
    return 0.5 * (_flange_positions(kin, a) + _flange_positions(kin, b))


def _circle_centre(p0: np.ndarray, p1: np.ndarray, p2: np.ndarray) -> np.ndarray:
    u, v = p1 - p0, p2 - p0
    w = np.cross(u, v)
    ww = np.einsum("ij,ij->i", w, w)
    num = (np.einsum("ij,ij->i", u, u)[:, None] * np.cross(v, w)
           + np.einsum("ij,ij->i", v, v)[:, None] * np.cross(w, u))
    return p0 + num / (2.0 * ww[:, None])


def _turned(q: np.ndarray, axis: int, angle: float) -> np.ndarray:
    out = q.copy()
    out[:, axis] += angle
    return out


def _circles(kin, q: np.ndarray, W: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(n, 3) centres of the circles the wrist centre ``W`` of each pose runs on when L turns (the
    shoulder's) and when U turns (the elbow's), each through three wrist centres 120° apart."""
    step = 2.0 * np.pi / 3.0
    E = _circle_centre(W, _wrist_centre(kin, _turned(q, 2, step)), _wrist_centre(kin, _turned(q, 2, 2 * step)))
    L = _circle_centre(W, _wrist_centre(kin, _turned(q, 1, step)), _wrist_centre(kin, _turned(q, 1, 2 * step)))
    return L, E


def _distinct_rows(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The first row of each distinct row of ``a`` (n, k), bit for bit, and for each row the index
    of its own among them: ``a[first][inverse]`` is ``a``."""
    a = np.ascontiguousarray(a)
    keys = a.view(np.dtype((np.void, a.dtype.itemsize * a.shape[1]))).reshape(-1)
    _, first, inverse = np.unique(keys, return_index=True, return_inverse=True)
    return first, inverse.reshape(-1)


def arm_sides(kin, q) -> ArmSides:
    """Front/back and elbow up/down of joint positions.

    Parameters
    ----------
    kin : OPWParameters
        The arm's kinematics (``profile.kinematics``), used only through ``fk``.
    q : array_like, shape (n, 6) or (6,)
        Joint angles [rad], URDF convention.

    Returns
    -------
    ArmSides
        Arrays of shape (n,) (or scalars' shape (1,) for a single pose).
    """
    front, upper = _sides(kin, np.atleast_2d(np.asarray(q, dtype=float)))
    return ArmSides(front=front, upper=upper)


def _sides(kin, q: np.ndarray, want_front: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(n,) front and (n,) upper of :func:`arm_sides`; with ``want_front`` (n,) bool, upper only where
    front is the one wanted (False elsewhere: the rows a configuration cannot match anyway).

    The wrist centres depend on S, L, U alone and those of the reference pose (L = U = 0) on S
    alone: each distinct arm and each distinct S is taken once (the eight IK branches of a pose
    share four arms and two S angles), bit for bit the numbers of each row alone.
    """
    arm, arm_at = _distinct_rows(q[:, :3])
    shoulder, shoulder_at = _distinct_rows(q[:, :1])
    ref = q[shoulder]
    ref[:, 1:3] = 0.0
    W_arm, W_ref = _wrist_centre(kin, q[arm]), _wrist_centre(kin, ref)
    W, W0 = W_arm[arm_at], W_ref[shoulder_at]
    front = np.einsum("ij,ij->i", W[:, :2], W0[:, :2]) >= 0.0
    rows = np.arange(len(q)) if want_front is None else np.flatnonzero(front == want_front)
    arms, arm_rows = np.unique(arm_at[rows], return_inverse=True)
    shoulders, shoulder_rows = np.unique(shoulder_at[rows], return_inverse=True)
    L, E = (v[arm_rows.reshape(-1)] for v in _circles(kin, q[arm[arms]], W_arm[arms]))
    L0, E0 = (v[shoulder_rows.reshape(-1)] for v in _circles(kin, ref[shoulders], W_ref[shoulders]))
    # Arm-plane normal fixed by the reference pose (it turns with q1 only).
    normal = np.cross(E0 - L0, W0[rows] - L0)
    upper = np.zeros(len(q), dtype=bool)
    upper[rows] = np.einsum("ij,ij->i", np.cross(E - L, W[rows] - L), normal) >= 0.0
    return front, upper


def _controller_degrees(profile, q: np.ndarray) -> np.ndarray:
    from robopp.robot.conventions import controller_from_joints

    return np.degrees(np.asarray(controller_from_joints(profile, q), dtype=float))


def _wrap180(deg: np.ndarray) -> np.ndarray:
    """Angles [deg] wrapped into (-180, 180]."""
    return 180.0 - np.mod(180.0 - deg, 360.0)


#: ``///RCONF`` fields by Yaskawa controller generation (NX100 and DX100 "Job Data Format" §4.1).
RCONF_FIELDS = {"NX100": 6, "DX100": 24, "DX200": 24, "YRC1000": 24, "YRC1000MICRO": 24}
#: Field counts the reader takes (6 and 24 from the manuals, 8 from RoboDK's and PowerMill's posts).
RCONF_READ_FIELDS = (6, 8, 24)


def rconf_fields(profile) -> int:
    """Fields a ``///RCONF`` line is written with for this profile's controller.

    ``[controller_settings] rconf_fields`` (6, 8 or 24) when given, else from ``generation``
    (:data:`RCONF_FIELDS`: NX100 6; DX100, DX200, YRC1000 24); a profile with neither writes 8,
    robopp's former layout (as RoboDK's Motoman post does).

    Raises
    ------
    ProfileError
        A count other than 6, 8, 24, or an unknown generation.
    """
    from robopp.errors import ProfileError

    settings = profile.controller_settings
    if "rconf_fields" in settings:
        value = settings["rconf_fields"]
        if isinstance(value, bool) or value not in RCONF_READ_FIELDS:
            raise ProfileError(profile.source, "controller_settings.rconf_fields",
                               f"expected one of {', '.join(map(str, RCONF_READ_FIELDS))}, got {value!r}")
        return int(value)
    if "generation" in settings:
        generation = str(settings["generation"]).upper().replace(" ", "")
        if generation not in RCONF_FIELDS:
            raise ProfileError(profile.source, "controller_settings.generation",
                               f"expected one of {', '.join(RCONF_FIELDS)}, got {settings['generation']!r}")
        return RCONF_FIELDS[generation]
    return 8


def fanuc_turn_axes(profile) -> tuple[int, int, int]:
    """The joints (0-based, ascending) whose turns the three CONFIG turn numbers count.

    ``[controller_settings] turn_axes`` (1-based, the controller's ``$SCR_GRP[1].$TURN_AXIS``),
    default J1, J4, J6.

    Raises
    ------
    ProfileError
        Not three different joints in 1..6.
    """
    from robopp.errors import ProfileError

    value = profile.controller_settings.get("turn_axes", [1, 4, 6])
    ok = (isinstance(value, list) and len(value) == 3 and len(set(value)) == 3
          and all(isinstance(v, int) and not isinstance(v, bool) and 1 <= v <= 6 for v in value))
    if not ok:
        raise ProfileError(profile.source, "controller_settings.turn_axes",
                           f"expected three different joints in 1..6 ($SCR_GRP[1].$TURN_AXIS), got {value!r}")
    return tuple(sorted(int(v) - 1 for v in value))


def rconf_unflagged_axes(profile) -> tuple[tuple[int, ...], tuple[str, ...]]:
    """Joints (0-based) and names whose turns ``///RCONF`` does not name: L, U, B."""
    return (1, 2, 4), ("L", "U", "B")


def fanuc_unflagged_axes(profile) -> tuple[tuple[int, ...], tuple[str, ...]]:
    """Joints (0-based) and names outside the CONFIG turn axes (:func:`fanuc_turn_axes`)."""
    turns = fanuc_turn_axes(profile)
    axes = tuple(j for j in range(6) if j not in turns)
    return axes, tuple(f"J{j + 1}" for j in axes)


def _rconf_flip(deg: np.ndarray) -> np.ndarray:
    """(n,) R (J4) within (-90°, 90°] of controller angles ``deg`` (n, 6): RCONF ``l`` is its negation."""
    r_wrapped = _wrap180(deg[:, 3])
    return (r_wrapped > -90.0) & (r_wrapped <= 90.0)


def rconf_from_joints(profile, q) -> np.ndarray:
    """Yaskawa ``///RCONF`` fields of joint positions.

    Parameters
    ----------
    profile : Profile
        A Yaskawa profile (kinematics and joint conventions).
    q : array_like, shape (n, 6)
        Joint angles [rad], URDF convention.

    Returns
    -------
    rconf : ndarray, shape (n, 6), int
        ``l, m, n, o, p, q`` as in the module table (a job pads them with zeros to
        :func:`rconf_fields`).
    """
    q = np.atleast_2d(np.asarray(q, dtype=float))
    deg = _controller_degrees(profile, q)
    sides = arm_sides(profile.kinematics, q)
    out = np.zeros((len(q), 6), dtype=int)
    out[:, 0] = ~_rconf_flip(deg)
    out[:, 1] = ~sides.upper
    out[:, 2] = ~sides.front
    out[:, 3] = np.abs(deg[:, 3]) >= 180.0
    out[:, 4] = np.abs(deg[:, 5]) >= 180.0
    out[:, 5] = np.abs(deg[:, 0]) >= 180.0
    return out


def check_unflagged_axes(profile, q, lines, controller: str, unflagged, *, first: int = 0) -> None:
    """Refuse Cartesian positions whose flags cannot name the joints.

    RCONF says nothing about L/U/B, CONFIG nothing about the joints outside its turn axes
    (:func:`fanuc_turn_axes`; J2/J3/J5 by default): an angle beyond ±180° there has a twin
    360° away that reaches the same pose and may also lie within the limits, and the
    controller would be free to choose. Such points must be written as joint positions.

    Parameters
    ----------
    profile : Profile
    q : ndarray, shape (n, 6)
        Joint angles [rad], URDF convention.
    lines : ndarray, shape (n,)
        Source lines, for the message.
    controller : str
        For the error.
    unflagged : callable
        ``unflagged(profile) -> (axes, names)``: :func:`rconf_unflagged_axes`,
        :func:`fanuc_unflagged_axes`.
    first : int
        Index of ``q[0]`` in the whole program, for the message.

    Raises
    ------
    TurnBoundaryError
        The first point with such an angle.
    """
    from robopp.errors import TurnBoundaryError

    axes, names = unflagged(profile)
    deg = _controller_degrees(profile, np.atleast_2d(q))[:, list(axes)]
    bad = np.abs(deg) > 180.0
    if bad.any():
        i, j = (int(v) for v in np.argwhere(bad)[0])
        raise TurnBoundaryError(controller, f"point {first + i} (line {int(lines[i])}): {names[j]} = {deg[i, j]:.2f} "
                                "deg is beyond ±180 deg, which the configuration flags cannot express; write joint "
                                "positions", deg[i, j])


AMBIGUOUS_TURN_DEG = 0.05   # |angle| this close to a turn boundary: the controller's IK noise can land on either side


def check_turn_boundaries(profile, q, lines, controller: str, boundaries, *, flags: str, advice: str,
                          first: int = 0) -> None:
    """Refuse Cartesian positions with a turn-flagged axis on a turn boundary, where the flags cannot name the turn.

    Yaskawa ``///RCONF`` says |R|, |T|, |S| < 180° or >= 180°, and +180° and -180° satisfy
    the same flag (:func:`rconf_turn_boundaries`). A Fanuc turn number (of a joint of
    :func:`fanuc_turn_axes`) is ``floor((deg + 180) / 360)``, so at 180° + k·360° it changes by
    one while the pose stays (and the manual's turn table puts exactly -180° in turn -1, robopp's
    floor rule in 0; :func:`fanuc_turn_boundaries`). Either way the controller may pick the other
    turn and turn the axis a whole revolution between neighbouring points. Within
    :data:`AMBIGUOUS_TURN_DEG` of such a boundary the position must be written in joint values
    instead (Yaskawa pulses, Fanuc ``--joints``).

    Parameters
    ----------
    profile : Profile
    q : ndarray, shape (n, 6)
        Joint angles [rad], URDF convention.
    lines : ndarray, shape (n,)
        Source lines, for the message.
    controller : str
        For the error.
    boundaries : callable
        ``boundaries(profile, q) -> (bad, deg, names)``, e.g. :func:`rconf_turn_boundaries`.
    flags, advice : str
        What cannot name the turn (``"///RCONF"``) and what to do instead, for the message.
    first : int
        Index of ``q[0]`` in the whole program, for the message.

    Raises
    ------
    TurnBoundaryError
        The first such point, with its source line and angle.
    """
    from robopp.errors import TurnBoundaryError

    bad, deg, names = boundaries(profile, q)
    if bad.any():
        i, j = (int(v) for v in np.argwhere(bad)[0])
        raise TurnBoundaryError(controller, f"point {first + i} (line {int(lines[i])}): {names[j]} = {deg[i, j]:.4f} deg "
                        f"is at a turn boundary, where {flags} cannot tell the controller which turn "
                        f"to take ({int(bad.any(axis=1).sum())} such points); {advice}", deg[i, j])


def rconf_turn_boundaries(profile, q) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    """Where R, T or S lies within :data:`AMBIGUOUS_TURN_DEG` of ±180° (``///RCONF`` names |angle| >= 180°).

    Returns ``bad`` (n, 3) bool, the joints' controller angles ``deg`` (n, 3) [deg] and their names.
    """
    deg = _controller_degrees(profile, np.atleast_2d(q))[:, [3, 5, 0]]
    return np.abs(np.abs(deg) - 180.0) < AMBIGUOUS_TURN_DEG, deg, ("R", "T", "S")


def fanuc_turn_boundaries(profile, q) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    """Where a joint of :func:`fanuc_turn_axes` lies within :data:`AMBIGUOUS_TURN_DEG` of 180° + k·360°.

    Returns ``bad`` (n, 3) bool, the joints' controller angles ``deg`` (n, 3) [deg] and their names.
    """
    axes = fanuc_turn_axes(profile)
    deg = _controller_degrees(profile, np.atleast_2d(q))[:, list(axes)]
    turn = np.mod(deg + 180.0, 360.0)
    return np.minimum(turn, 360.0 - turn) < AMBIGUOUS_TURN_DEG, deg, tuple(f"J{j + 1}" for j in axes)


def turn_numbers(deg) -> np.ndarray:
    """Fanuc turn numbers ``floor((deg + 180) / 360)`` of angles [deg]."""
    turns = np.floor((np.asarray(deg, dtype=float) + 180.0) / 360.0)
    return np.where(np.isfinite(turns), turns, 0).astype(int)  # NaN: IK branch that does not exist


def fanuc_config_from_joints(profile, q) -> np.ndarray:
    """Fanuc ``CONFIG`` of joint positions.

    Parameters
    ----------
    profile : Profile
        A Fanuc profile.
    q : array_like, shape (n, 6)
        Joint angles [rad], URDF convention.

    Returns
    -------
    config : ndarray, shape (n, 6), int
        ``flip`` (1 = ``F``), ``up`` (1 = ``U``), ``front`` (1 = ``T``), then the turn
        numbers of the joints of :func:`fanuc_turn_axes` (controller angles; J1, J4, J6 by default).
    """
    q = np.atleast_2d(np.asarray(q, dtype=float))
    deg = _controller_degrees(profile, q)
    sides = arm_sides(profile.kinematics, q)
    out = np.zeros((len(q), 6), dtype=int)
    out[:, 0] = deg[:, 4] > 0.0
    out[:, 1] = sides.upper
    out[:, 2] = sides.front
    out[:, 3:] = turn_numbers(deg[:, list(fanuc_turn_axes(profile))])
    return out


def fanuc_config_text(config) -> str:
    """``'N U T, 0, 0, 0'``-style text (without quotes) of one row of :func:`fanuc_config_from_joints`."""
    flip, up, front, t1, t4, t6 = (int(v) for v in config)
    return f"{'F' if flip else 'N'} {'U' if up else 'D'} {'T' if front else 'B'}, {t1}, {t4}, {t6}"


def fanuc_config_from_text(text: str) -> np.ndarray:
    """Inverse of :func:`fanuc_config_text`; raises ``ValueError`` on anything else."""
    head, *turns = [part.strip() for part in text.split(",")]
    letters = head.split()
    if len(letters) != 3 or len(turns) != 3:
        raise ValueError(f"CONFIG '{text}' is not 'F|N U|D T|B, t1, t4, t6'")
    table = ({"F": 1, "N": 0}, {"U": 1, "D": 0}, {"T": 1, "B": 0})
    try:
        flags = [table[i][letter.upper()] for i, letter in enumerate(letters)]
        return np.array(flags + [int(t) for t in turns], dtype=int)
    except (KeyError, ValueError):
        raise ValueError(f"CONFIG '{text}' is not 'F|N U|D T|B, t1, t4, t6'") from None


def _branches_deg(profile, q_branches: np.ndarray) -> np.ndarray:
    n = q_branches.shape[0]
    return _controller_degrees(profile, q_branches.reshape(-1, 6)).reshape(n, -1, 6)


def _pick(kin, q_branches: np.ndarray, candidate: np.ndarray, front: np.ndarray, upper: np.ndarray
          ) -> tuple[np.ndarray, np.ndarray]:
    """The first of the IK branches ``q_branches`` (n, k, 6) of each pose that is a ``candidate``
    (n, k) (it exists, its wrist flag is the one wanted) with the arm sides wanted (``front``,
    ``upper`` (n,) bool), and whether there is one. The sides are found for the candidates only,
    and the elbow's only where the front is the one wanted (:func:`_sides`)."""
    n, k, _ = q_branches.shape
    rows = np.flatnonzero(candidate.reshape(-1))
    want_front, want_upper = np.repeat(front, k)[rows], np.repeat(upper, k)[rows]
    have_front, have_upper = _sides(kin, q_branches.reshape(-1, 6)[rows], want_front)
    match = np.zeros(n * k, dtype=bool)
    match[rows] = (have_front == want_front) & (have_upper == want_upper)
    match = match.reshape(n, k)
    return q_branches[np.arange(n), np.argmax(match, axis=1)], match.any(axis=1)


def joints_matching_rconf(profile, q_branches, ok, rconf) -> tuple[np.ndarray, np.ndarray]:
    """Choose, among IK branches, the joints a Yaskawa controller runs for ``///RCONF`` flags.

    Parameters
    ----------
    profile : Profile
        Yaskawa profile.
    q_branches : ndarray, shape (n, 8, 6)
        All IK solutions [rad] (from ``robopp.robot.kinematics.ik``).
    ok : ndarray, shape (n, 8), bool
        Which solutions exist.
    rconf : array_like, shape (n, >=6), int
        The flags read from the job.

    Returns
    -------
    q : ndarray, shape (n, 6)
        Joint angles [rad], with R, T and S moved by ±360° when their flag says >= 180°.
    found : ndarray, shape (n,), bool
        False where no branch has the flags (then ``q`` is meaningless).
    """
    from robopp.robot.conventions import joints_from_controller

    q_branches = np.asarray(q_branches, dtype=float)
    n, k, _ = q_branches.shape
    rconf = np.asarray(rconf, dtype=int)[:, :6]
    deg = _wrap180(_branches_deg(profile, q_branches))
    flat = np.radians(deg).reshape(-1, 6)
    q_flat = np.asarray(joints_from_controller(profile, flat)).reshape(n, k, 6)
    l, m, f = rconf[:, 0], rconf[:, 1], rconf[:, 2]        # flip, not upper, not front (rconf_from_joints)
    wrist = (~_rconf_flip(_controller_degrees(profile, q_flat.reshape(-1, 6)))).astype(int).reshape(n, k)
    candidate = (np.asarray(ok, dtype=bool) & (wrist == l[:, None])
                 & (np.isin(m, (0, 1)) & np.isin(f, (0, 1)))[:, None])
    q, found = _pick(profile.kinematics, q_flat, candidate, f == 0, m == 0)
    deg = _controller_degrees(profile, q)
    for axis, flag in ((3, 3), (5, 4), (0, 5)):
        shift = rconf[:, flag] == 1
        deg[shift, axis] -= 360.0 * np.where(deg[shift, axis] > 0.0, 1.0, -1.0)
    return np.asarray(joints_from_controller(profile, np.radians(deg))), found


def joints_matching_fanuc_config(profile, q_branches, ok, config) -> tuple[np.ndarray, np.ndarray]:
    """Choose, among IK branches, the joints a Fanuc controller runs for a ``CONFIG``.

    Parameters and returns as :func:`joints_matching_rconf`, with ``config`` the (n, 6)
    integer rows of :func:`fanuc_config_from_joints`; the turn axes (:func:`fanuc_turn_axes`)
    get their turn numbers, the other joints (controller convention) lie in (-180°, 180°].
    """
    from robopp.robot.conventions import joints_from_controller

    q_branches = np.asarray(q_branches, dtype=float)
    n, k, _ = q_branches.shape
    config = np.asarray(config, dtype=int)
    turns = list(fanuc_turn_axes(profile))
    others = [j for j in range(6) if j not in turns]
    deg = _branches_deg(profile, q_branches)
    deg[..., others] = _wrap180(deg[..., others])   # no turn number
    deg[..., turns] -= 360.0 * turn_numbers(deg[..., turns])
    q_flat = np.asarray(joints_from_controller(profile, np.radians(deg).reshape(-1, 6))).reshape(n, k, 6)
    flip, up, front = config[:, 0], config[:, 1], config[:, 2]              # fanuc_config_from_joints
    wrist = (_controller_degrees(profile, q_flat.reshape(-1, 6))[:, 4] > 0.0).astype(int).reshape(n, k)
    candidate = (np.asarray(ok, dtype=bool) & (wrist == flip[:, None])
                 & (np.isin(up, (0, 1)) & np.isin(front, (0, 1)))[:, None])
    q, found = _pick(profile.kinematics, q_flat, candidate, front == 1, up == 1)
    deg = _controller_degrees(profile, q)
    deg[:, turns] += 360.0 * config[:, 3:]
    return np.asarray(joints_from_controller(profile, np.radians(deg))), found
