"""Robot profiles: one TOML file per robot and controller (``postprocessors/NAME.toml``).

File units are millimetres and degrees; :class:`Profile` holds SI values (m, rad).

Schema
------
Top level (keys other tools read are marked *)::

    name* = "mh80"                      # profile name (= file stem for packaged profiles)
    controller* = "yaskawa"             # a registered emitter's: "yaskawa" | "fanuc" | "kuka" | a plugin's
    model = "..."                       # human-readable robot + controller
    tcp_speed_max_mm_s = 2000.0
    pulses_per_degree* = [6 numbers]    # Yaskawa only, S..T (omit for Fanuc)
    pulses_verified = false             # false: estimates, UnverifiedValueWarning on use
    stiffness_Nm_per_rad* = [6 numbers] # joint stiffness [N·m/rad], J1..J6
    stiffness_estimated = false
    stiffness_source = "..."

    [kinematics]                        # URDF facts (ROS-Industrial xacro), base_link frame
    kind = "opw"                        # "opw" (default): analytical IK from [kinematics.opw];
                                        # "chain": numerical IK on the chain below (no opw table)
    base_mm = [x, y, z]                 # base_link -> base (controller robot frame) offset
    joint_origin_mm = [[x, y, z] x 6]   # joint i origin in the parent link (rpy all zero)
    joint_axis = [[x, y, z] x 6]        # unit joint axes in the joint frame
    flange_mm = [x, y, z]               # link_6 -> flange offset
    tool0_rpy_deg = [r, p, y]           # flange -> tool0 rotation (URDF rpy)

    [kinematics.opw]                    # the same arm as OPW parameters, base frame
    a1_mm, a2_mm, b_mm, c1_mm, c2_mm, c3_mm, c4_mm = ...
    offsets_deg = [6 numbers]           # theta_opw = sign * q_urdf - offset
    sign_corrections = [6 integers]

    [limits]                            # URDF convention
    q_min_deg = [...]; q_max_deg = [...]
    dq_max_deg_s = [...]
    ddq_max_deg_s2 = [...]; ddq_estimated = true; ddq_source = "..."

    [conventions]                       # controller joint values from URDF ones
    joint_sign = [6 numbers]            # q_ctrl = sign * (q_urdf - j23_coupling * [0,0,q2,0,0,0])
    j23_coupling = 0 | 1                # Fanuc: 1 (J3_fanuc = q3_urdf - q2_urdf)

    [cell]                              # default cell, fixed-axis XYZ angles R = Rz Ry Rx
    frame = [x, y, z, rx, ry, rz]       # workpiece (user) frame in the base frame [mm, deg]
    tool = [x, y, z, rx, ry, rz]        # TCP in the flange (tool0) frame [mm, deg]

    [controller_settings]               # emitter settings, read with Profile.setting(key)
                                        # (not [controller]: it would clash with that key)
    ...                                 # e.g. Yaskawa generation, linear_speed_unit; Fanuc
                                        # turn_axes (robopp.emit.config, robopp.emit.jbi)

On load the OPW parameters are checked against the URDF chain (forward kinematics at a few
configurations must agree to 1e-9 m), so the two descriptions cannot drift apart. A ``"chain"``
profile has :class:`robopp.robot.chain.ChainKinematics` built from the chain alone.
:func:`robopp.robot.from_urdf.profile_from_urdf` writes either kind from a URDF.

Profiles are found by name in the ``robopp.robots`` entry-point group, where the packaged
ones (``postprocessors/``, :mod:`robopp.robot.builtin`) register like a plugin's: an entry point
loads to a path of a TOML file, a dict with the schema above, or a callable returning either.
Any other argument is a file path.
"""

from __future__ import annotations

import difflib
import functools
import math
import os
import re
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping

import numpy as np

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as tomllib

from robopp.errors import ProfileError
from robopp.robot.kinematics import OPWParameters
from robopp.robot.transforms import (matrix_from_axis_angle, matrix_from_euler_xyz, pose_from_xyzwpr, transform,
                                     xyzwpr_from_pose)

if TYPE_CHECKING:   # imported where a chain profile is read or written: an OPW robot needs neither it nor its fit
    from robopp.robot.chain import ChainKinematics

__all__ = [
    "UrdfChain",
    "Profile",
    "PROFILE_DIR",
    "ENTRY_POINT_GROUP",
    "load_profile",
    "list_profiles",
    "profile_from_dict",
    "profile_to_dict",
    "kinematics_to_dict",
    "profile_to_toml",
    "with_stiffness",
    "with_cell",
    "registered_controllers",
]

PROFILE_DIR = Path(__file__).resolve().parent.parent / "postprocessors"
#: ``[kinematics] kind`` values: analytical OPW, or numerical IK on the chain.
KINEMATICS_KINDS = ("opw", "chain")
ENTRY_POINT_GROUP = "robopp.robots"


def registered_controllers() -> tuple[str, ...]:
    """The ``controller`` values a profile may have: those of the registered emitters
    (``robopp.emitters`` entry points, :func:`robopp.emit.controllers`), sorted."""
    from robopp.emit import controllers

    return tuple(sorted(controllers()))


@dataclass(frozen=True, eq=False)
class UrdfChain:
    """Serial chain as in the ROS-Industrial URDF (all joint origins without rotation).

    Attributes
    ----------
    T_base_link_base : ndarray, shape (4, 4)
        ``base`` frame in ``base_link`` [m].
    joint_origin : ndarray, shape (6, 3)
        Joint i origin in its parent link frame [m].
    joint_axis : ndarray, shape (6, 3)
        Unit axis of joint i in its own frame.
    flange : ndarray, shape (3,)
        ``flange`` origin in the last link frame [m].
    tool0_rpy : ndarray, shape (3,)
        URDF rpy [rad] of ``tool0`` in ``flange``.
    """

    T_base_link_base: np.ndarray
    joint_origin: np.ndarray
    joint_axis: np.ndarray
    flange: np.ndarray
    tool0_rpy: np.ndarray

    @property
    def T_link6_tool0(self) -> np.ndarray:
        """``tool0`` in the last link frame (4, 4) [m]."""
        return transform(matrix_from_euler_xyz(self.tool0_rpy), self.flange)

    def fk(self, q) -> np.ndarray:
        """``tool0`` pose (n, 4, 4) in the ``base`` frame [m] for joint values q (n, 6) [rad]."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        T = np.broadcast_to(np.linalg.inv(self.T_base_link_base), (len(q), 4, 4)).copy()
        for i in range(6):
            T = T @ transform(np.eye(3), self.joint_origin[i]) @ transform(
                matrix_from_axis_angle(self.joint_axis[i], q[:, i]), np.zeros(3))
        return T @ self.T_link6_tool0


@dataclass(frozen=True, eq=False)
class Profile:
    """A robot with its controller, limits, stiffness and default cell (SI units).

    Attributes
    ----------
    name, controller, model : str
        Profile name, the controller of a registered emitter (``"yaskawa"``, ``"fanuc"``,
        ``"kuka"``, :func:`registered_controllers`), and a readable description.
    source : str
        Where the profile came from (file path or ``entry point NAME``).
    kinematics : OPWParameters or robopp.robot.chain.ChainKinematics
        Analytical (``[kinematics] kind = "opw"``) or numerical (``"chain"``) kinematics.
    q_min, q_max : ndarray, shape (6,)
        Position limits [rad], URDF convention.
    dq_max, ddq_max : ndarray, shape (6,)
        Speed [rad/s] and acceleration [rad/s^2] limits.
    ddq_max_estimated : bool
    stiffness : ndarray, shape (6,)
        Joint stiffness [N·m/rad].
    stiffness_estimated : bool
    stiffness_source : str
    pulses_per_degree : ndarray, shape (6,), or None
        Yaskawa encoder pulses per degree, S..T.
    pulses_verified : bool
    T_base_workpiece : ndarray, shape (4, 4)
        Workpiece (user) frame in the base frame [m].
    T_flange_tcp : ndarray, shape (4, 4)
        TCP in the flange (``tool0``) frame [m].
    tcp_speed_max : float
        Largest programmable TCP speed [m/s].
    controller_settings : dict
        The ``[controller_settings]`` table (emitter settings, file units).
    chain : UrdfChain
        The URDF description (the OPW parameters were checked against it).
    joint_sign : ndarray, shape (6,)
        Controller joint signs (see :mod:`robopp.robot.conventions`).
    j23_coupling : float
        1 for Fanuc (J3_ctrl = q3 - q2), 0 otherwise.
    ddq_source : str
        Where the acceleration limits come from.
    """

    name: str
    controller: str
    model: str
    source: str
    kinematics: OPWParameters | ChainKinematics
    q_min: np.ndarray
    q_max: np.ndarray
    dq_max: np.ndarray
    ddq_max: np.ndarray
    ddq_max_estimated: bool
    stiffness: np.ndarray
    stiffness_estimated: bool
    stiffness_source: str
    pulses_per_degree: np.ndarray | None
    pulses_verified: bool
    T_base_workpiece: np.ndarray
    T_flange_tcp: np.ndarray
    tcp_speed_max: float
    controller_settings: dict
    chain: UrdfChain
    joint_sign: np.ndarray
    j23_coupling: float
    ddq_source: str = ""

    def setting(self, key: str):
        """A ``[controller_settings]`` value; ProfileError naming the key and file when absent."""
        try:
            return self.controller_settings[key]
        except KeyError:
            raise ProfileError(self.source, f"controller_settings.{key}", "missing setting") from None


# ----------------------------------------------------------------------------- reading

class _Reader:
    """Typed access to a nested dict that raises ProfileError(file, dotted key, message)."""

    def __init__(self, data: Mapping, source: str, prefix: str = ""):
        self.data, self.source, self.prefix = data, source, prefix

    def key(self, k):
        return self.prefix + k

    def error(self, k, message):
        return ProfileError(self.source, self.key(k), message)

    def table(self, k, required=True):
        if k not in self.data:
            if required:
                raise self.error(k, "missing table")
            return None
        v = self.data[k]
        if not isinstance(v, Mapping):
            raise self.error(k, f"expected a table, got {type(v).__name__}")
        return _Reader(v, self.source, self.key(k) + ".")

    def raw(self, k, default=...):
        if k not in self.data:
            if default is ...:
                raise self.error(k, "missing key")
            return default
        return self.data[k]

    def str(self, k, default=..., choices=None):
        v = self.raw(k, default)
        if not isinstance(v, str):
            raise self.error(k, f"expected a string, got {v!r}")
        if choices is not None and v not in choices:
            raise self.error(k, f"expected one of {', '.join(choices)}, got {v!r}")
        return v

    def bool(self, k, default=...):
        v = self.raw(k, default)
        if not isinstance(v, bool):
            raise self.error(k, f"expected true or false, got {v!r}")
        return v

    def number(self, k, default=..., positive=False):
        v = self.raw(k, default)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise self.error(k, f"expected a finite number, got {v!r}")
        if positive and v <= 0:
            raise self.error(k, f"expected a positive number, got {v!r}")
        return float(v)

    def array(self, k, shape, default=..., positive=False):
        v = self.raw(k, default)
        if v is None:
            return None
        what = "x".join(str(s) for s in shape)
        try:
            ok = _is_numeric_nested(v)
            a = np.array(v, dtype=float) if ok else None
        except (TypeError, ValueError):
            a = None
        if a is None or a.shape != tuple(shape):
            raise self.error(k, f"expected {what} numbers, got {v!r}")
        if not np.all(np.isfinite(a)):
            raise self.error(k, f"expected finite numbers, got {v!r}")
        if positive and np.any(a <= 0):
            raise self.error(k, f"expected positive numbers, got {v!r}")
        return a


def _is_numeric_nested(v) -> bool:
    if isinstance(v, list):
        return all(_is_numeric_nested(x) for x in v)
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _frozen(a):
    if a is not None:
        a = np.array(a, dtype=float)
        a.setflags(write=False)
    return a


def profile_from_dict(data: Mapping[str, Any], source: str = "<dict>") -> Profile:
    """Build a :class:`Profile` from a dict in the file schema (mm, degrees).

    Raises
    ------
    ProfileError
        Missing key, wrong type or length, ``q_min >= q_max``, or OPW parameters that
        disagree with the URDF chain; the message names ``source`` and the dotted key.
    """
    r = _Reader(data, source)
    name = r.str("name")
    controller = r.str("controller")
    known = registered_controllers()
    if controller not in known:
        raise r.error("controller", f"no emitter is registered for controller {controller!r} (registered: "
                      f"{', '.join(known)}; a plugin adds one under the robopp.emitters entry points)")
    model = r.str("model", default=name)

    kin_t = r.table("kinematics")
    chain = UrdfChain(
        T_base_link_base=transform(np.eye(3), kin_t.array("base_mm", (3,)) / 1000.0),
        joint_origin=kin_t.array("joint_origin_mm", (6, 3)) / 1000.0,
        joint_axis=kin_t.array("joint_axis", (6, 3)),
        flange=kin_t.array("flange_mm", (3,)) / 1000.0,
        tool0_rpy=np.radians(kin_t.array("tool0_rpy_deg", (3,))),
    )
    norms = np.linalg.norm(chain.joint_axis, axis=1)
    if np.any(np.abs(norms - 1.0) > 1e-9):
        raise kin_t.error("joint_axis", f"axes must be unit vectors, norms {norms.tolist()}")
    kin = _kinematics(kin_t, chain, source)

    lim = r.table("limits")
    q_min = np.radians(lim.array("q_min_deg", (6,)))
    q_max = np.radians(lim.array("q_max_deg", (6,)))
    if np.any(q_min >= q_max):
        bad = [i + 1 for i in np.flatnonzero(q_min >= q_max)]
        raise lim.error("q_min_deg", f"q_min >= q_max for joint(s) {bad}")
    dq_max = np.radians(lim.array("dq_max_deg_s", (6,), positive=True))
    ddq_max = np.radians(lim.array("ddq_max_deg_s2", (6,), positive=True))

    conv = r.table("conventions")
    joint_sign = conv.array("joint_sign", (6,))
    if not np.all(np.abs(joint_sign) == 1.0):
        raise conv.error("joint_sign", f"expected +1 or -1, got {joint_sign.tolist()}")
    j23 = conv.number("j23_coupling")
    if j23 not in (0.0, 1.0):
        raise conv.error("j23_coupling", f"expected 0 or 1, got {j23!r}")

    cell = r.table("cell")
    T_base_workpiece = pose_from_xyzwpr(cell.array("frame", (6,)))
    T_flange_tcp = pose_from_xyzwpr(cell.array("tool", (6,)))

    ppd = r.array("pulses_per_degree", (6,), default=None, positive=True)
    from robopp.emit import emitter_for

    for key in emitter_for(controller).required_keys:
        if key not in data:
            raise r.error(key, f"missing key (required for controller {controller})")

    settings_t = r.table("controller_settings")
    settings = dict(settings_t.data)

    return Profile(
        name=name, controller=controller, model=model, source=source, kinematics=kin,
        q_min=_frozen(q_min), q_max=_frozen(q_max), dq_max=_frozen(dq_max), ddq_max=_frozen(ddq_max),
        ddq_max_estimated=lim.bool("ddq_estimated"), ddq_source=lim.str("ddq_source", default=""),
        stiffness=_frozen(r.array("stiffness_Nm_per_rad", (6,), positive=True)),
        stiffness_estimated=r.bool("stiffness_estimated"),
        stiffness_source=r.str("stiffness_source"),
        pulses_per_degree=_frozen(ppd), pulses_verified=r.bool("pulses_verified", default=False),
        T_base_workpiece=_frozen(T_base_workpiece), T_flange_tcp=_frozen(T_flange_tcp),
        tcp_speed_max=r.number("tcp_speed_max_mm_s", positive=True) / 1000.0,
        controller_settings=settings, chain=chain, joint_sign=_frozen(joint_sign), j23_coupling=j23,
    )


def _kinematics(kin_t: _Reader, chain: UrdfChain, source: str) -> OPWParameters | ChainKinematics:
    """The ``[kinematics]`` table's model: OPW parameters checked against the chain, or the chain itself."""
    kind = kin_t.str("kind", default="opw", choices=KINEMATICS_KINDS)
    if kind == "chain":
        if "opw" in kin_t.data:
            raise kin_t.error("opw", 'not read with kind = "chain" (remove it, or set kind = "opw")')
        from robopp.robot.chain import ChainKinematics

        return ChainKinematics(chain)
    opw_t = kin_t.table("opw")
    signs = opw_t.array("sign_corrections", (6,))
    if not np.all(np.abs(signs) == 1.0):
        raise opw_t.error("sign_corrections", f"expected +1 or -1, got {signs.tolist()}")
    kin = OPWParameters(
        **{k: opw_t.number(f"{k}_mm") / 1000.0 for k in ("a1", "a2", "b", "c1", "c2", "c3", "c4")},
        offsets=np.radians(opw_t.array("offsets_deg", (6,))), signs=signs)
    _check_opw_against_chain(kin, chain, source)
    return kin


_CHECK_Q = np.array([[0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                     [0.3, -0.4, 0.5, -0.6, 0.7, -0.8],
                     [-1.1, 0.9, -0.7, 1.3, -1.2, 2.1],
                     [2.5, 0.2, 1.4, -2.2, 0.4, -0.3]])


def _check_opw_against_chain(kin: OPWParameters, chain: UrdfChain, source: str) -> None:
    from robopp.robot.kinematics import fk

    err = np.abs(fk(kin, _CHECK_Q) - chain.fk(_CHECK_Q)).max()
    if not err <= 1e-9:
        raise ProfileError(source, "kinematics.opw",
                           f"OPW parameters disagree with the URDF chain by {err:.3g} (m / 1) "
                           "in forward kinematics")


def _read_toml(path: Path) -> dict:
    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except FileNotFoundError:
        raise ProfileError(str(path), None, "no such file") from None
    except IsADirectoryError:
        raise ProfileError(str(path), None, "is a folder, not a profile file") from None
    except tomllib.TOMLDecodeError as exc:
        raise ProfileError(str(path), None, f"not valid TOML: {exc}") from None


def _entry_points() -> dict:
    from robopp.registry import entry_points

    return {ep.name: ep for ep in entry_points(ENTRY_POINT_GROUP)}


def looks_like_path(s: str) -> bool:
    """Whether a ``--robot`` value names a file (ends in ``.toml`` or holds a path separator)
    rather than a registered profile."""
    return s.endswith(".toml") or os.sep in s or "/" in s


def did_you_mean(value: str, known) -> str | None:
    """``"did you mean a or b?"`` for the names in ``known`` close to ``value``
    (:func:`difflib.get_close_matches`), None when none is."""
    close = difflib.get_close_matches(value, list(known), n=3, cutoff=0.6)
    return f"did you mean {_either(close)}?" if close else None


def is_packaged(profile) -> bool:
    """Whether a profile comes from an installed package (robopp's own profiles, a plugin's), which
    the user should copy (``robopp robots show NAME > my-NAME.toml``) rather than edit."""
    return _is_packaged_source(str(profile.source))


@functools.lru_cache(maxsize=64)
def _is_packaged_source(source: str) -> bool:
    """:func:`is_packaged` of a profile's ``source``, once per source (each warning about a
    profile asks; resolving the paths costs ~0.4 ms)."""
    import sysconfig

    if source.startswith("entry point "):
        return True
    path = Path(source).resolve()
    roots = {PROFILE_DIR.resolve()} | {Path(sysconfig.get_path(key)).resolve() for key in ("purelib", "platlib")}
    return any(path.is_relative_to(root) for root in roots)


def unknown_profile_message(name: str) -> str:
    """What to say about a profile name that is not registered: the close names, else every known one."""
    known = list_profiles()
    close = did_you_mean(name, known)
    if close:
        return f"no robot profile '{name}'; {close} (robopp robots lists them)"
    return f"no robot profile '{name}'; known: {', '.join(known) or 'none'}"


def _either(names: list[str]) -> str:
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " or " + names[-1]


def load_profile(name_or_path: str | os.PathLike) -> Profile:
    """Load a profile by name (packaged or plugin) or from a TOML file.

    Parameters
    ----------
    name_or_path : str or path-like
        A name registered in the ``robopp.robots`` entry-point group — the packaged
        ``"mh80"``, ``"lrmate200ic"``, ``"r2000ic165f"`` (:mod:`robopp.robot.builtin`) or a
        plugin's — or a path to a TOML file.

    Raises
    ------
    ProfileError
        Unknown name, unreadable file, or malformed profile (file and key in the message).
    """
    if isinstance(name_or_path, os.PathLike) or looks_like_path(str(name_or_path)):
        path = Path(name_or_path)
        return profile_from_dict(_read_toml(path), str(path))
    name = str(name_or_path)
    eps = _entry_points()
    if name in eps:
        obj = eps[name].load()
        if callable(obj):
            obj = obj()
        if isinstance(obj, Mapping):
            return profile_from_dict(obj, f"entry point {name}")
        path = Path(obj)
        return profile_from_dict(_read_toml(path), str(path))
    if Path(name).is_file():
        return profile_from_dict(_read_toml(Path(name)), name)
    raise ProfileError(None, None, unknown_profile_message(name))


def list_profiles() -> list[str]:
    """Names registered in the ``robopp.robots`` entry points (the packaged ones among them), sorted."""
    return sorted(_entry_points())


# ----------------------------------------------------------------------------- writing

def _deg(a):
    return [float(x) for x in np.degrees(a)]


def _mm(a):
    return [float(x) for x in np.asarray(a) * 1000.0]


def _tidy(x: float) -> float:
    """Round away conversion noise (deg <-> rad, m <-> mm) below 1e-9 of the unit."""
    r = round(x, 9)
    return r if abs(r - x) < 1e-11 else x


def _tidy_nested(v):
    if isinstance(v, list):
        return [_tidy_nested(x) for x in v]
    if isinstance(v, float):
        return _tidy(v)
    return v


def kinematics_to_dict(chain: UrdfChain, kin: OPWParameters | ChainKinematics) -> dict:
    """The ``[kinematics]`` table (mm, degrees) of a chain and its model: with ``[kinematics.opw]``
    for OPW parameters, ``kind = "chain"`` for chain kinematics."""
    from robopp.robot.chain import ChainKinematics

    d: dict[str, Any] = {"kind": "chain"} if isinstance(kin, ChainKinematics) else {}
    d.update({
        "base_mm": _mm(chain.T_base_link_base[:3, 3]),
        "joint_origin_mm": [_mm(o) for o in chain.joint_origin],
        "joint_axis": [[float(x) for x in a] for a in chain.joint_axis],
        "flange_mm": _mm(chain.flange),
        "tool0_rpy_deg": _deg(chain.tool0_rpy),
    })
    if isinstance(kin, OPWParameters):
        d["opw"] = {
            **{f"{k}_mm": getattr(kin, k) * 1000.0 for k in ("a1", "a2", "b", "c1", "c2", "c3", "c4")},
            "offsets_deg": _deg(kin.offsets),
            "sign_corrections": [int(s) for s in kin.signs],
        }
    return d


def profile_to_dict(profile: Profile) -> dict:
    """The profile as a dict in the file schema (mm, degrees); :func:`profile_from_dict` inverts it."""
    d: dict[str, Any] = {
        "name": profile.name,
        "controller": profile.controller,
        "model": profile.model,
        "tcp_speed_max_mm_s": profile.tcp_speed_max * 1000.0,
    }
    if profile.pulses_per_degree is not None:
        d["pulses_per_degree"] = [float(x) for x in profile.pulses_per_degree]
        d["pulses_verified"] = bool(profile.pulses_verified)
    d["stiffness_Nm_per_rad"] = [float(x) for x in profile.stiffness]
    d["stiffness_estimated"] = bool(profile.stiffness_estimated)
    d["stiffness_source"] = profile.stiffness_source
    d["kinematics"] = kinematics_to_dict(profile.chain, profile.kinematics)
    d["limits"] = {
        "q_min_deg": _deg(profile.q_min),
        "q_max_deg": _deg(profile.q_max),
        "dq_max_deg_s": _deg(profile.dq_max),
        "ddq_max_deg_s2": _deg(profile.ddq_max),
        "ddq_estimated": bool(profile.ddq_max_estimated),
        "ddq_source": profile.ddq_source,
    }
    d["conventions"] = {
        "joint_sign": [int(s) for s in profile.joint_sign],
        "j23_coupling": int(profile.j23_coupling),
    }
    d["cell"] = {
        "frame": [float(x) for x in xyzwpr_from_pose(profile.T_base_workpiece)],
        "tool": [float(x) for x in xyzwpr_from_pose(profile.T_flange_tcp)],
    }
    d["controller_settings"] = dict(profile.controller_settings)
    return _tidy_nested_dict(d)


def _tidy_nested_dict(d):
    return {k: (_tidy_nested_dict(v) if isinstance(v, dict) else _tidy_nested(v)) for k, v in d.items()}


_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def _toml_key(k: str) -> str:
    return k if _BARE_KEY.match(k) else _toml_str(k)


def _toml_str(s: str) -> str:
    out = s.replace("\\", "\\\\").replace('"', '\\"')
    out = out.replace("\n", "\\n").replace("\r", "\\r").replace("\t", "\\t")
    out = "".join(c if ord(c) >= 0x20 and ord(c) != 0x7F else f"\\u{ord(c):04x}" for c in out)
    return f'"{out}"'


def _toml_value(v, key: str) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        v = float(v)
        if not math.isfinite(v):
            return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")
        return repr(v)
    if isinstance(v, str):
        return _toml_str(v)
    if isinstance(v, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_toml_value(x, key) for x in v) + "]"
    raise TypeError(f"cannot write {key} = {v!r} ({type(v).__name__}) as TOML")


def _toml_table(d: Mapping, path: list[str], lines: list[str]) -> None:
    scalars = [(k, v) for k, v in d.items() if not isinstance(v, Mapping)]
    tables = [(k, v) for k, v in d.items() if isinstance(v, Mapping)]
    if path and (scalars or not tables):
        lines.append("")
        lines.append("[" + ".".join(_toml_key(p) for p in path) + "]")
    for k, v in scalars:
        lines.append(f"{_toml_key(k)} = {_toml_value(v, '.'.join(path + [k]))}")
    for k, v in tables:
        _toml_table(v, path + [k], lines)


def to_toml(d: Mapping) -> str:
    """Write a dict of str/int/float/bool/lists/nested dicts as TOML (enough for profiles)."""
    lines: list[str] = []
    _toml_table(d, [], lines)
    return "\n".join(lines) + "\n"


def profile_to_toml(profile: Profile) -> str:
    """The profile as TOML text in the file schema; :func:`load_profile` reads it back."""
    header = (f"# robopp robot profile '{profile.name}' (written by robopp; schema in the\n"
              f"# robopp.robot.profile module docstring). Units: mm, degrees.\n")
    return header + to_toml(profile_to_dict(profile))


# ----------------------------------------------------------------------------- variants

def with_stiffness(profile: Profile, stiffness, source: str, *, estimated: bool = False) -> Profile:
    """A copy of ``profile`` with new joint stiffness.

    Parameters
    ----------
    stiffness : array_like, shape (6,)
        Joint stiffness [N·m/rad], positive and finite.
    source : str
        Where the values come from (e.g. ``"robopp calibrate meas.csv 2024-05-01"``).
    estimated : bool
        Whether the new values are estimates (identified values are not).
    """
    k = np.asarray(stiffness, dtype=float)
    if k.shape != (6,) or not np.all(np.isfinite(k)) or np.any(k <= 0):
        raise ProfileError(profile.source, "stiffness_Nm_per_rad",
                           f"expected 6 positive finite numbers, got {np.asarray(stiffness).tolist()}")
    return replace(profile, stiffness=_frozen(k), stiffness_estimated=bool(estimated),
                   stiffness_source=str(source))


def with_cell(profile: Profile, T_base_workpiece=None, T_flange_tcp=None) -> Profile:
    """A copy of ``profile`` with another workpiece frame and/or TCP (4×4 transforms [m])."""
    changes = {}
    for key, T in (("T_base_workpiece", T_base_workpiece), ("T_flange_tcp", T_flange_tcp)):
        if T is None:
            continue
        T = np.asarray(T, dtype=float)
        R = T[:3, :3] if T.shape == (4, 4) else None
        if R is None or not np.allclose(R @ R.T, np.eye(3), atol=1e-9) or np.linalg.det(R) < 0 \
                or not np.allclose(T[3], [0, 0, 0, 1]):
            raise ProfileError(profile.source, key, "expected a 4x4 rigid transform")
        changes[key] = _frozen(T)
    return replace(profile, **changes)
