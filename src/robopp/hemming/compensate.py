"""Roll-hemming compensation: choose poses, predict the deviation, solve the fixed point.

Sign convention
---------------
All vectors are in the workpiece frame. The *deviation* ``d(X_c)`` is where the hem forms
minus where the roller was commanded (what a trial measures as ``measured − commanded``):

    d(X_c) = Δ_robot + Δ_sheet (+ fitted effects),
    Δ_robot = R_wbᵀ [J K⁻¹ Jᵀ F]_xyz,   F = [−fn u − ft t̂; 0]  (reaction on the robot, base frame)
    Δ_sheet = −δ_sheet(fn) u            (the flange gives way; the hem forms short of the roller)

with J the full 6×6 Jacobian at the TCP at the pose that runs ``X_c`` (Eq. 8 of
"A Trajectory Compensation Model for Roll Hemming Applications" — the hemming paper —
corrected, as listed in docs/architecture.md). Both terms point back out of the sheet,
against u. The compensated
command solves ``X_c + d(X_c) = X_d``: the roller is commanded deeper (along u) by what the
robot and the sheet will give way, so that under load the hem forms at X_d. The hemming
paper's Eq. (43) writes the same as ``X_n = X_d + Δ_robot + Δ_sheet`` with its Δ's taken for the
force the tool applies to the sheet (= −F), i.e. ``X_n = X_d − d``.

Because J depends on the pose of X_c, the command is a fixed point,
``X_c ← X_d − d(X_c)``, iterated from X_c = X_d until the correction changes by less than
``tol`` (1 µm) at every point (:func:`compensate`). ``gain`` G < 1 then commands only the
fraction G of that correction, ``X_d + G (X_c − X_d)``: a first trial with a model nobody has
verified yet.

The roller rolls: its TCP frame has z along the pressing direction u, x along the rolling
direction (the path tangent made normal to u) and y along its axle, so the rotation γ about
u is fixed by the path (:func:`roller_gamma`). The planner chooses only the IK branch (the
stiffest along the process force, or the branch a trial ran on) and the J4/J6 turns; the
pose at every iterate keeps that branch and the roller's γ.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from robopp.errors import ReachError, RobotppWarning
from robopp.hemming.effects import EFFECT_IDS, HemData, HemPrior, candidate_effects, initial_wavelength
from robopp.hemming.io import ForceProfile, HemPath, Trial, forces_on_path
from robopp.hemming.sheet import DEFAULT_SHEET, REGIME_NAMES, SheetParameters, flange_deflection
from robopp.toolpath import MotionKind, Operation, Toolpath

__all__ = ["HemSetup", "Compensation", "TrialFit", "path_geometry", "rolling_direction", "roller_gamma",
           "plan_hem", "poses_at", "hem_data", "predict_deviation", "compensate", "hem_program", "fit_trial",
           "held_out", "sheet_summary", "trial_branch", "trial_pose_difference", "deflection_range",
           "DEFAULT_SPEED", "N_BLOCKS", "VERIFY_EVERY", "STIFFNESS_RANGE", "TRIAL_POSE_TOLERANCE",
           "ConvergenceWarning"]

#: Roller speed [m/s] where the path file gives none (100 mm/s).
DEFAULT_SPEED = 0.1
#: The trial is cut into this many contiguous blocks of equal arc length ...
N_BLOCKS = 10
#: ... and every VERIFY_EVERY-th block (blocks 5 and 10 of 10) is held out for verification.
VERIFY_EVERY = 5
#: An estimated stiffness may be off by this factor either way: the open-loop report gives the
#: predicted deflection over it.
STIFFNESS_RANGE = (0.5, 2.0)
#: The program's poses may differ from a trial's by this much [rad] (1°) before the report says
#: the fitted model is applied at poses it was not fitted on.
TRIAL_POSE_TOLERANCE = math.radians(1.0)


class ConvergenceWarning(RobotppWarning):
    """The compensation fixed point did not settle within its iteration limit."""


@dataclass(frozen=True)
class HemSetup:
    """A hemming job with its poses chosen (inputs of every later step), SI units.

    Attributes
    ----------
    profile : Profile
    path : HemPath
    forces : ForceProfile
    sheet : SheetParameters
    s : ndarray, shape (n,)
        Arc length of the desired path from its first point [m].
    tangent, normal : ndarray, shape (n, 3)
        Unit feed direction; unit direction to the centre of curvature (zero on straight
        stretches), workpiece frame.
    curvature : ndarray, shape (n,)
        [1/m].
    speed : ndarray, shape (n,)
        Roller speed [m/s] (the file's ``v``, else the default).
    fn, ft : ndarray, shape (n,)
        Forces on the path [N].
    toolpath : Toolpath
        The desired path as a toolpath (axis = −u, first point a rapid).
    gamma : ndarray, shape (n,)
        Rotation about the pressing direction [rad] that puts the TCP x axis along the
        rolling direction (:func:`roller_gamma`).
    branch : ndarray, shape (n,), int
        IK branch.
    q : ndarray, shape (n, 6)
        Joint values at the desired points [rad].
    selection : PoseSelection
    """

    profile: object
    path: HemPath
    forces: ForceProfile
    sheet: SheetParameters
    s: np.ndarray
    tangent: np.ndarray
    normal: np.ndarray
    curvature: np.ndarray
    speed: np.ndarray
    fn: np.ndarray
    ft: np.ndarray
    toolpath: Toolpath
    gamma: np.ndarray
    branch: np.ndarray
    q: np.ndarray
    selection: object

    @property
    def n_points(self) -> int:
        return self.path.n_points


@dataclass(frozen=True)
class Compensation:
    """The compensated command and what the model predicts for it.

    Attributes
    ----------
    xc : ndarray, shape (n, 3)
        Commanded roller points, workpiece frame [m].
    q : ndarray, shape (n, 6)
        Joint values that run them [rad].
    deviation : ndarray, shape (n, 3)
        Predicted deviation d(xc) (hem − command) [m].
    error : ndarray, shape (n, 3)
        Predicted hem − desired, xc + d(xc) − X_d [m] (the fixed point's leftover).
    iterations : int
    converged : bool
    change : float
        Largest change of the command in the last iteration [m].
    regime : ndarray, shape (n,), int8
        Sheet regime at each point.
    """

    xc: np.ndarray
    q: np.ndarray
    deviation: np.ndarray
    error: np.ndarray
    iterations: int
    converged: bool
    change: float
    regime: np.ndarray


def path_geometry(p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Arc length, unit tangent, curvature normal and curvature of a polyline.

    Parameters
    ----------
    p : ndarray, shape (n, 3)
        Points [m], no two consecutive ones equal.

    Returns
    -------
    s : (n,) [m]; tangent : (n, 3); normal : (n, 3) towards the centre of curvature, zero where
    the curvature is below 1e-6 /m; curvature : (n,) [1/m] (finite differences in s).
    """
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    tangent = np.gradient(p, s, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    if len(s) >= 3:
        dt = np.gradient(tangent, s, axis=0)
        dt -= np.sum(dt * tangent, axis=1, keepdims=True) * tangent
    else:
        dt = np.zeros_like(p)
    curvature = np.linalg.norm(dt, axis=1)
    curved = curvature > 1e-6
    normal = np.zeros_like(p)
    normal[curved] = dt[curved] / curvature[curved, None]
    curvature = np.where(curved, curvature, 0.0)
    return s, tangent, normal, curvature


def rolling_direction(tangent: np.ndarray, u: np.ndarray) -> np.ndarray:
    """The unit rolling direction (n, 3): the path tangent made normal to the pressing direction u."""
    t = tangent - np.sum(tangent * u, axis=1, keepdims=True) * u
    return t / np.linalg.norm(t, axis=1, keepdims=True)


def roller_gamma(tangent: np.ndarray, u: np.ndarray) -> np.ndarray:
    """γ (n,) [rad] about u that puts the TCP x axis of :func:`robopp.redundancy.tcp_rotation`
    along the rolling direction (workpiece frame)."""
    from robopp.redundancy import tcp_rotation

    frame = tcp_rotation(u, 0.0)
    t = rolling_direction(tangent, u)
    return np.arctan2(np.einsum("ni,ni->n", t, frame[:, :, 1]), np.einsum("ni,ni->n", t, frame[:, :, 0]))


def plan_hem(profile, path: HemPath, forces: ForceProfile, sheet: SheetParameters = DEFAULT_SHEET, *,
             speed: float = DEFAULT_SPEED, limits=None, branch: int | None = None) -> HemSetup:
    """Geometry, forces on the path, and the poses: the roller along the path (:func:`roller_gamma`)
    on the IK branch stiffest in the process-force direction, or on ``branch`` (e.g. the one
    a trial ran on, :func:`trial_branch`).

    ``limits`` (:class:`robopp.limits.Limits`, None: the defaults) bound the poses.

    Raises
    ------
    DataError
        The force file does not cover the path length.
    ReachError
        A point the robot cannot reach within its limits (from :func:`robopp.redundancy.select_poses`).
    """
    from robopp.redundancy import select_poses

    s, tangent, normal, curvature = path_geometry(path.p)
    fn, ft = forces_on_path(forces, s)
    n = path.n_points
    v = np.where(np.isfinite(path.v), path.v, speed)
    kind = np.full(n, MotionKind.FEED, dtype=np.int8)
    kind[0] = MotionKind.RAPID
    feed = np.where(kind == MotionKind.FEED, v, np.nan)
    toolpath = Toolpath(p=path.p, axis=-path.u, kind=kind, feed=feed, source_line=path.line,
                        operation=np.zeros(n, dtype=int), operations=(Operation("roll hemming"),), source=path.source)
    direction = fn[:, None] * path.u + ft[:, None] * tangent
    no_force = np.linalg.norm(direction, axis=1) < 1e-9
    direction[no_force] = path.u[no_force]
    selection = select_poses(profile, toolpath, objective="fixed", gamma=roller_gamma(tangent, path.u),
                             stiff_dir=direction, limits=limits, branches=None if branch is None else [branch])
    return HemSetup(profile=profile, path=path, forces=forces, sheet=sheet, s=s, tangent=tangent, normal=normal,
                    curvature=curvature, speed=v, fn=fn, ft=ft, toolpath=toolpath, gamma=selection.gamma,
                    branch=np.asarray(selection.branch), q=selection.q, selection=selection)


def _along(setup: HemSetup, s):
    """Path quantities at arc lengths s (m,) [m]: exact at the path's own points, else interpolated."""
    s = np.asarray(s, float)
    if s.shape == setup.s.shape and np.allclose(s, setup.s, rtol=0, atol=1e-9):
        return (setup.path.u, setup.tangent, setup.normal, setup.curvature, setup.speed, setup.gamma,
                setup.branch, setup.q)

    def interp(a):
        return np.column_stack([np.interp(s, setup.s, a[:, c]) for c in range(a.shape[1])])

    u = interp(setup.path.u)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    tangent = interp(setup.tangent)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    normal = interp(setup.normal)
    nn = np.linalg.norm(normal, axis=1, keepdims=True)
    normal = np.where(nn > 1e-9, normal / np.maximum(nn, 1e-300), 0.0)
    nearest = np.clip(np.searchsorted(setup.s, s), 0, setup.n_points - 1)
    gamma = np.interp(s, setup.s, np.unwrap(setup.gamma))
    return (u, tangent, normal, np.interp(s, setup.s, setup.curvature), np.interp(s, setup.s, setup.speed),
            gamma, setup.branch[nearest], setup.q[nearest])


def poses_at(setup: HemSetup, xc, *, s=None) -> np.ndarray:
    """Joint values [rad] (m, 6) that put the roller at ``xc`` (m, 3) [m, workpiece frame]
    with the pressing direction, γ and IK branch of the desired path at arc lengths ``s``
    (default: the path's own points).

    Raises
    ------
    ReachError
        A point outside the reach or the joint limits (names the point and its line).
    """
    from robopp.redundancy import tcp_rotation
    from robopp.robot.cell import flange_poses
    from robopp.robot.kinematics import ik, within_limits, wrap_to_reference

    profile = setup.profile
    s = setup.s if s is None else np.asarray(s, float)
    u, _, _, _, _, gamma, branch, q_ref = _along(setup, s)
    xc = np.asarray(xc, float)
    T = np.zeros((len(s), 4, 4))
    T[:, :3, :3], T[:, :3, 3], T[:, 3, 3] = tcp_rotation(u, gamma), xc, 1.0
    q_all, ok = ik(profile.kinematics, flange_poses(T, profile.T_base_workpiece, profile.T_flange_tcp))
    rows = np.arange(len(s))
    q = wrap_to_reference(q_all[rows, branch], q_ref, profile.q_min, profile.q_max)
    good = ok[rows, branch] & np.all(np.isfinite(q), axis=1) & within_limits(profile, q)
    if not np.all(good):
        bad = np.flatnonzero(~good)
        i = int(bad[0])
        near = int(np.clip(np.searchsorted(setup.s, s[i]), 0, setup.n_points - 1))
        raise ReachError(bad, f"{len(bad)} compensated point(s) out of reach or joint limits, first at s = "
                              f"{s[i] * 1e3:.2f} mm (near {setup.path.where(near)}): "
                              f"({', '.join(f'{v * 1e3:.3f}' for v in xc[i])}) mm")
    return q


def hem_data(setup: HemSetup, xc, *, s=None, fn=None, ft=None, q=None) -> HemData:
    """The loop's data at commanded points ``xc`` (m, 3) [m] and arc lengths ``s`` (default the
    path's points); forces from the force file unless ``fn`` (m,) [N] is given, poses by IK
    unless ``q`` (m, 6) [rad] is given. Observations zero (see :meth:`HemData.with_observation`)."""
    from robopp.robot.cell import jacobian_tcp
    from robopp.stiffness.compliance import joint_compliance, joint_deflection_terms

    profile = setup.profile
    s = setup.s if s is None else np.asarray(s, float)
    u, tangent, normal, curvature, speed, _, _, _ = _along(setup, s)
    f_n, f_t = forces_on_path(setup.forces, s)
    fn = f_n if fn is None else np.asarray(fn, float)
    ft = f_t if ft is None else np.asarray(ft, float)
    if q is None:
        q = poses_at(setup, xc, s=s)
    J = jacobian_tcp(profile.kinematics, np.asarray(q, float), profile.T_flange_tcp)
    R_bw = profile.T_base_workpiece[:3, :3]
    force_w = -fn[:, None] * u - ft[:, None] * tangent
    wrench = np.zeros((len(s), 6))
    wrench[:, :3] = force_w @ R_bw.T
    terms_base = joint_deflection_terms(J, joint_compliance(profile.stiffness), wrench)[:, :3, :]
    joint_terms = np.einsum("ji,njk->nik", R_bw, terms_base)
    sheet, regime = flange_deflection(fn, setup.sheet)
    span = max(float(np.ptp(s)), 1e-12)
    block = np.clip(((s - s.min()) / span * N_BLOCKS).astype(int), 0, N_BLOCKS - 1)
    return HemData(s=s, u=u, tangent=tangent, normal=normal, curvature=curvature, speed=speed, fn=fn, ft=ft,
                   joint_terms=joint_terms, sheet=sheet, regime=regime, block=block, y=np.zeros(3 * len(s)))


def _prior_model():
    return [HemPrior()], np.ones(1)


def predict_deviation(setup: HemSetup, xc=None, model=None, params=None, *, fn=None, ft=None) -> np.ndarray:
    """Predicted deviation d (n, 3) [m] of the hem line from the command ``xc`` (default the
    desired path, i.e. no compensation) under ``model`` (default the prior: profile stiffness
    and the sheet formula) and forces ``fn``, ``ft`` (default the force file's)."""
    from robopp.loop import predict

    if model is None:
        model, params = _prior_model()
    xc = setup.path.p if xc is None else np.asarray(xc, float)
    data = hem_data(setup, xc, fn=fn, ft=ft)
    return predict(model, data, params).reshape(-1, 3)


def compensate(setup: HemSetup, model=None, params=None, *, gain: float = 1.0, tol: float = 1e-6,
               max_iter: int = 30) -> Compensation:
    """Solve X_c + d(X_c) = X_d by fixed-point iteration and command ``X_d + gain (X_c − X_d)``
    (see the module docstring).

    Parameters
    ----------
    model, params : list of Effect, ndarray
        The deviation model and its flat parameters (as :class:`robopp.loop.FitResult`);
        default the prior model.
    gain : float
        Fraction of the correction commanded, 0..1 (1: all of it).
    tol : float
        Stop when the command moves by less than this at every point [m] (1 µm).
    max_iter : int

    Warns
    -----
    ConvergenceWarning
        When the correction still changes by ``tol`` or more after ``max_iter`` iterations.

    Raises
    ------
    ReachError
        A compensated point out of reach.
    """
    from robopp.loop import predict

    if model is None:
        model, params = _prior_model()
    xd = setup.path.p
    xc = xd.copy()
    change = math.inf
    converged = False
    for iteration in range(1, max_iter + 1):
        data = hem_data(setup, xc)
        deviation = predict(model, data, params).reshape(-1, 3)
        new = xd - deviation
        change = float(np.max(np.linalg.norm(new - xc, axis=1)))
        xc = new
        if change < tol:
            converged = True
            break
    xc = xd + gain * (xc - xd)
    q = poses_at(setup, xc)
    data = hem_data(setup, xc, q=q)
    deviation = predict(model, data, params).reshape(-1, 3)
    if not converged:
        warnings.warn(ConvergenceWarning(
            f"compensation did not converge: after {max_iter} iterations the command still moves by "
            f"{change * 1e3:.4f} mm (limit {tol * 1e3:.4f} mm)"), stacklevel=2)
    return Compensation(xc=xc, q=q, deviation=deviation, error=xc + deviation - xd, iterations=iteration,
                        converged=converged, change=change, regime=data.regime)


def deflection_range(setup: HemSetup, xc=None, factors=STIFFNESS_RANGE) -> dict:
    """The predicted deviation's 3-D RMS over the path [m] with the profile's stiffness and with
    every joint's stiffness times each of ``factors`` (the sheet term as it is), at commands
    ``xc`` (default the desired path): ``{"nominal": ..., "range": (low, high)}``."""
    from robopp.hemming.effects import StiffnessScale
    from robopp.loop import predict

    xc = setup.path.p if xc is None else np.asarray(xc, float)
    data = hem_data(setup, xc)
    model = [HemPrior(), StiffnessScale()]

    def rms(factor):
        d = predict(model, data, np.concatenate([[1.0], np.full(6, 1.0 / factor - 1.0)]))
        return float(np.sqrt(np.mean(np.sum(d.reshape(-1, 3) ** 2, axis=1))))

    values = [rms(f) for f in factors]
    return {"nominal": rms(1.0), "range": (min(values), max(values))}


def trial_branch(profile, trial: Trial) -> int | None:
    """The IK branch (order of :func:`robopp.robot.kinematics.ik`) most of a trial's logged poses
    are on; None when the trial has no joint columns."""
    from robopp.robot.kinematics import branch_of

    if trial.q is None:
        return None
    return int(np.bincount(np.asarray(branch_of(profile.kinematics, trial.q), int).ravel(), minlength=8).argmax())


def trial_pose_difference(setup: HemSetup, q_program: np.ndarray, trial: Trial) -> tuple[float, int, int]:
    """The largest difference [rad] between a trial's logged joints and the program's joints
    ``q_program`` (n, 6) at the trial's arc lengths (interpolated along the path; whole turns
    apart count as equal), with the trial row and the joint index (0-5) where it is; (0, 0, 0)
    without logged joints."""
    from robopp.robot.kinematics import wrap_angle

    if trial.q is None:
        return 0.0, 0, 0
    program = np.column_stack([np.interp(trial.s, setup.s, q_program[:, j]) for j in range(6)])
    diff = np.abs(wrap_angle(np.asarray(trial.q, float) - program))   # turns: the same pose
    row, joint = np.unravel_index(int(np.argmax(diff)), diff.shape)
    return float(diff[row, joint]), int(row), int(joint)


def sheet_summary(setup: HemSetup, regime) -> dict:
    """Counts of points per sheet regime and a sentence for the folding regime."""
    regime = np.asarray(regime)
    counts = {name: int(np.sum(regime == k)) for k, name in enumerate(REGIME_NAMES)}
    out = {"regime_points": counts,
           "elastic_limit_force_N": setup.sheet.elastic_limit_force,
           "collapse_force_N": setup.sheet.collapse_force}
    if counts["folding"]:
        out["note"] = (f"folding regime at {counts['folding']} of {len(regime)} points: fn above the collapse load "
                       f"{setup.sheet.collapse_force:.3g} N; the flange term is held at its collapse value "
                       f"{flange_deflection([2 * setup.sheet.collapse_force], setup.sheet)[0][0] * 1e3:.4f} mm "
                       "(fit the real response with --measured)")
    return out


def hem_program(setup: HemSetup, comp: Compensation, *, name: str, suffix: str, comments=(), limits=None,
                cartesian: bool = False, joints: bool = False, max_points: int | None = None, created=None):
    """The controller program of a compensated path, timed along it, checked before it is returned.

    The rendered program is read back and checked against the commanded path with ``limits``
    (:func:`robopp.pipeline.render_checked`; None: the limits the poses were planned with); the
    cycle time in its header is the replay of what was written. ``cartesian``, ``joints``,
    ``max_points`` and ``created`` (the header date) are as for ``robopp convert``.

    Returns
    -------
    files : dict of str to str
        Program texts (main first), as the emitters render them.
    program : RobotProgram
    timing : MotionTiming

    Raises
    ------
    RobotppError
        The output format's controller differs from the robot's.
    ProgramCheckError
        The rendered program fails its own check (it must not be written).
    TimingError, EmitError
    """
    from dataclasses import replace

    from robopp.pipeline import ConvertOptions, program_emitter, render_checked
    from robopp.program import RobotProgram
    from robopp.redundancy import tcp_rotation
    from robopp.timing import time_motion

    profile = setup.profile
    program_emitter(profile, suffix)
    tp = setup.toolpath
    timing = time_motion(profile, comp.q, tp.kind, tp.feed, source_line=tp.source_line)
    n = setup.n_points
    T = np.zeros((n, 4, 4))
    T[:, :3, :3], T[:, :3, 3], T[:, 3, 3] = tcp_rotation(setup.path.u, setup.gamma), comp.xc, 1.0
    program = RobotProgram(
        name=name, q=comp.q, T_user_tcp=T, kind=tp.kind, speed=timing.segment_speed, source_line=tp.source_line,
        T_flange_tcp=profile.T_flange_tcp,
        comments=tuple(comments) + (f"cycle time {timing.cycle_time:.1f} s",), cycle_time=timing.cycle_time)
    options = ConvertOptions(limits=setup.selection.limits if limits is None else limits, cartesian=cartesian,
                             joints=joints, max_points=max_points)
    files, program, _ = render_checked(program, profile, suffix, replace(tp, p=comp.xc), options,
                                       comments=lambda cycle: tuple(comments) + (f"cycle time {cycle:.1f} s",),
                                       created=created)
    return files, program, timing


@dataclass(frozen=True)
class TrialFit:
    """What the loop found in a trial.

    Attributes
    ----------
    report : LoopReport
    model : list of Effect
        The final model (base first).
    params : ndarray
        Its flat parameters.
    train, verify : HemData
        Fit data and held-out data.
    start_wavelength : float
        The wrinkle's reference wavelength [m]: the periodogram peak of the base model's
        residual. Each round the wrinkle starts again from the residual of the model of that
        round (the report's steps give those start values).
    """

    report: object
    model: list
    params: np.ndarray
    train: HemData
    verify: HemData
    start_wavelength: float


def held_out(block: np.ndarray) -> np.ndarray:
    """Points held out for verification: blocks 5 and 10 of the 10 (bool mask)."""
    return np.asarray(block) % VERIFY_EVERY == VERIFY_EVERY - 1


def fit_trial(setup: HemSetup, trial: Trial, *, noise: float | None = None, effects=EFFECT_IDS,
              alpha: float = 0.01, max_effects: int = 5, random_state: int = 0) -> TrialFit:
    """Close the loop on a trial: fit the base model's free parameter (the sheet gain), add the
    candidate effects the data support (:func:`robopp.loop.refine`), report the error on the
    held-out blocks.

    The observation is ``measured − commanded`` at every trial point; the model predicts it as
    d(xc) (module docstring) at the logged joint angles, or at robopp's own poses for ``xc``
    when the trial has none, and at the logged force (else the force file's).

    Parameters
    ----------
    noise : float, optional
        Measurement noise per component [m]; when omitted the residual's correlations alone
        judge whether structure is left.

    Raises
    ------
    DataError
        The force file does not cover the trial's s range; too few points.
    """
    from robopp.loop import fit_model, predict, refine

    data = hem_data(setup, trial.xc, s=trial.s, fn=trial.fn, q=trial.q).with_observation(trial.x - trial.xc, noise)
    verify_mask = held_out(data.block)
    train, verify = data.subset(~verify_mask), data.subset(verify_mask)
    base = [HemPrior()]
    fit0 = fit_model(base, train)
    resid = (train.y - predict(base, train, fit0.params)).reshape(-1, 3)
    wavelength = initial_wavelength(train.s, np.sum(resid * train.u, axis=1))
    candidates = candidate_effects(effects, wavelength=wavelength)
    report = refine(base, candidates, train, verify, alpha=alpha, max_effects=max_effects, random_state=random_state)
    return TrialFit(report=report, model=list(report.final_model), params=report.final_fit.params,
                    train=train, verify=verify, start_wavelength=wavelength)
