"""The cell's TCP: flange poses, TCP poses and the TCP Jacobian from joint values, in one place.

Frames (docs/architecture.md): the robot base frame (URDF ``base``), the flange (``tool0``), the
TCP (``T_flange_tcp``, the tool), the workpiece (user) frame ``T_base_workpiece``. Lengths in
metres, angles in radians. Every function takes stacks of configurations and has no Python loop
over points (:func:`tcp_positions` loops over blocks of them, for bounded memory: :func:`point_blocks`,
which the whole-path computations elsewhere share, with :func:`replaces` the rule of their tallies).

- :func:`tcp_poses`: ``T_base_tcp = fk(q) @ T_flange_tcp``
- :func:`tcp_positions`: their translations
- :func:`flange_poses`: ``T_base_flange = T_base_workpiece @ T_user_tcp @ inv(T_flange_tcp)``
- :func:`jacobian_tcp`: the geometric Jacobian with the TCP as reference point
"""

from __future__ import annotations

import math

import numpy as np

from robopp.robot.kinematics import fk, jacobian
from robopp.robot.transforms import invert_transform

__all__ = ["tcp_poses", "tcp_positions", "flange_poses", "jacobian_tcp", "point_blocks", "replaces"]


def tcp_poses(kinematics, q, T_flange_tcp: np.ndarray) -> np.ndarray:
    """TCP poses in the robot base frame.

    Parameters
    ----------
    kinematics
        The arm's kinematics (a profile's ``kinematics``).
    q : array_like, shape (..., 6)
        Joint values [rad].
    T_flange_tcp : ndarray, shape (4, 4) or (n, 4, 4)
        TCP in the flange frame [m].

    Returns
    -------
    ndarray, shape (n, 4, 4)
        ``T_base_tcp`` [m], one per configuration (the leading axes of ``q`` flattened).
    """
    return np.asarray(fk(kinematics, q)).reshape(-1, 4, 4) @ np.asarray(T_flange_tcp, float)


#: Configurations (points) a whole-path computation takes at once (:func:`point_blocks`): the forward
#: kinematics of a stack holds ~1 KB of intermediate arrays a point, so a block holds ~16 MB whatever
#: the number of points (each row's numbers are its own, the same as of all the rows at once).
POSITION_BLOCK = 1 << 14


def point_blocks(n: int, unit: int = 1):
    """Slices [start, stop) that cover ``range(n)``: the one loop of a per-point computation in bounded
    memory. Each has :data:`POSITION_BLOCK` rows rounded down to whole ``unit`` rows (at least one
    unit; chunks of ``unit`` inside keep their bounds), the last one shorter."""
    block = unit * max(1, POSITION_BLOCK // unit)
    return (slice(start, min(start + block, n)) for start in range(0, n, block))


def replaces(value, than, *, lowest: bool = False) -> bool:
    """Whether ``value``, the largest (``lowest``: smallest) of a later block, takes the place of
    ``than``, that of the blocks before, where ``np.argmax`` (``np.argmin``) of the whole array
    would find it: the first NaN wins, and of equal values the first. The tally of a per-point
    extreme over :func:`point_blocks`."""
    if math.isnan(than):
        return False
    return math.isnan(value) or (value < than if lowest else value > than)


def tcp_positions(kinematics, q, T_flange_tcp: np.ndarray) -> np.ndarray:
    """TCP positions in the robot base frame [m], shape (n, 3), contiguous (not a view that would keep
    the (n, 4, 4) poses alive), computed a block of configurations at a time (:func:`point_blocks`);
    see :func:`tcp_poses`."""
    q = np.asarray(q, dtype=float).reshape(-1, 6)
    T_ft = np.asarray(T_flange_tcp, float)
    p = np.empty((len(q), 3))
    for rows in point_blocks(len(q)):
        p[rows] = tcp_poses(kinematics, q[rows], T_ft if T_ft.ndim == 2 else T_ft[rows])[:, :3, 3]
    return p


def flange_poses(T_user_tcp: np.ndarray, T_base_workpiece: np.ndarray, T_flange_tcp: np.ndarray) -> np.ndarray:
    """Flange poses in the robot base frame that put the TCP at the given workpiece-frame poses.

    Parameters
    ----------
    T_user_tcp : ndarray, shape (..., 4, 4)
        TCP poses in the workpiece (user) frame [m].
    T_base_workpiece : ndarray, shape (4, 4)
        Workpiece frame in the robot base frame [m].
    T_flange_tcp : ndarray, shape (4, 4)
        TCP in the flange frame [m].

    Returns
    -------
    ndarray, shape (..., 4, 4)
        ``T_base_flange = T_base_workpiece @ T_user_tcp @ inv(T_flange_tcp)`` [m].
    """
    return np.asarray(T_base_workpiece, float) @ np.asarray(T_user_tcp, float) @ invert_transform(T_flange_tcp)


def jacobian_tcp(kinematics, q, T_flange_tcp: np.ndarray) -> np.ndarray:
    """Geometric Jacobian with the TCP as reference point, base frame.

    Parameters
    ----------
    kinematics
        The arm's kinematics.
    q : array_like, shape (..., 6)
        Joint values [rad].
    T_flange_tcp : ndarray, shape (4, 4)
        TCP in the flange frame [m] (only its translation moves the reference point).

    Returns
    -------
    ndarray, shape (n, 6, 6)
        Rows [v (m/rad); omega (rad/rad)], one per configuration.
    """
    return np.asarray(jacobian(kinematics, q, tcp=np.asarray(T_flange_tcp, float)[:3, 3])).reshape(-1, 6, 6)
