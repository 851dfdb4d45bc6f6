"""Verification by re-reading: an emitted program, read back and put through forward kinematics,
compared with the CL points it was made from.

Used by the tests of every emitter, by ``robopp check``, and by every writer before it renames
its files into place (:func:`check_rendered`).
"""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from robopp.errors import ParseError
from robopp.toolpath import Toolpath

__all__ = ["ProgramMotion", "MotionBlock", "read_program_files", "program_reads", "motion_blocks",
           "deviation_from_toolpath", "check_rendered", "replayed_joint_speed_ratio"]


@dataclass(frozen=True, slots=True)
class ProgramMotion:
    """The motion of a program and the programs it calls, in execution order.

    Attributes
    ----------
    reads : tuple of ReadProgram
        Every file read: the main program first, then the called ones in call order.
    files : tuple of Path
        The file each read came from.
    q : ndarray, shape (n, 6)
        Joint angles [rad], URDF convention, of every motion instruction in execution order.
    T_user_tcp : ndarray, shape (n, 4, 4)
        TCP poses in the user frame [m].
    kind : ndarray, shape (n,)
        MotionKind of each instruction.
    tcp_moves : (ndarray, ndarray), shapes (n,) and (n,), or None
        Chord [m] and rotation angle [rad] of the TCP over the move ending at each point (0 for
        the first; the angle only of the moves written by the TCP's angular speed, 0 for the
        others), in the robot base frame with the profile's tool (:func:`robopp.timing._replay.tcp_moves`
        of ``q``): what the replay of the program's speeds times its moves with
        (:func:`robopp.timing.replay_speeds`); None: the replay computes them.
    """

    reads: tuple
    files: tuple
    q: np.ndarray
    T_user_tcp: np.ndarray
    kind: np.ndarray
    tcp_moves: tuple | None = None


@dataclass(frozen=True, slots=True)
class MotionBlock:
    """Whole files of a program's motion, in execution order (:func:`motion_blocks`).

    Attributes
    ----------
    start : int
        Index of the block's first point in the whole motion.
    files, reads : tuple of Path, tuple of ReadProgram
        The files read since the block before, with motion or without, and what each read.
    q, T_user_tcp, kind, tcp_moves
        As :class:`ProgramMotion`, of the block's points only (``tcp_moves`` of each from the
        point before it, across blocks too).
    """

    start: int
    files: tuple
    reads: tuple
    q: np.ndarray
    T_user_tcp: np.ndarray
    kind: np.ndarray
    tcp_moves: tuple

    @property
    def n_points(self) -> int:
        return len(self.q)


def read_program_files(path: Path, profile, *, T_base_user=None, T_flange_tcp=None, frames=None) -> ProgramMotion:
    """Read a program (any registered format, with its companion files) and the programs it calls
    (beside it, ``NAME.<suffix>``).

    The motion is the main program's own instructions followed by each called program's, in
    call order (robopp's own main programs hold only calls). Poses are in the workpiece frame,
    each position through the user frame and tool its numbers name: ``frames``
    (:func:`robopp.emit.cell_frames`), default the profile's cell with ``T_base_user`` and
    ``T_flange_tcp``.

    Raises
    ------
    ParseError
        A file that does not read, a called program that is missing, a position in a user
        frame or with a tool whose values are not known.
    """
    from robopp.emit import cell_frames

    if frames is None:
        frames = cell_frames(profile, T_base_user=T_base_user, T_flange_tcp=T_flange_tcp)
    read = list(program_reads(Path(path), profile))
    files, reads = (tuple(column) for column in zip(*read))
    moving = [r for r in reads if r.n_points]
    if not moving:
        return ProgramMotion(reads, files, np.zeros((0, 6)), np.zeros((0, 4, 4)),
                             np.zeros(0, dtype=np.int8), (np.zeros(0), np.zeros(0)))
    n = sum(r.n_points for r in moving)          # filled block by block: no second copy of the whole motion
    q, poses, kind = (np.empty((n, 6)), np.empty((n, 4, 4)),
                      np.empty(n, dtype=np.result_type(*(r.kind for r in moving))))
    chord, angle = np.empty(n), np.empty(n)
    for block in motion_blocks(read, profile, frames):
        rows = slice(block.start, block.start + block.n_points)
        q[rows], poses[rows], kind[rows] = block.q, block.T_user_tcp, block.kind
        chord[rows], angle[rows] = block.tcp_moves
    return ProgramMotion(reads, files, q, poses, kind, (chord, angle))


def program_reads(path: Path, profile):
    """(file, ReadProgram) of a program and of the programs it calls, read one at a time in execution
    order: the main program first, then each called one (beside its caller) where it is called.

    Raises
    ------
    ParseError
        A file that does not read, a called program that is missing.
    """
    from robopp.emit import get_emitter

    emitter = get_emitter(path.suffix)
    beside: dict[Path, dict[str, Path]] = {}        # folder -> {NAME: the first program file so called}

    def visit(file: Path, caller: str | None, line: int):
        if not file.exists():
            raise ParseError(caller or str(file), line, 0, f"called program {file.name} not found beside it")
        read = emitter.read_file(profile, file)
        yield file, read
        if read.calls and file.parent not in beside:
            programs = beside[file.parent] = {}
            for p in file.parent.iterdir():
                if p.suffix.lower() == path.suffix.lower():
                    programs.setdefault(p.stem.upper(), p)
        for call in read.calls:
            yield from visit(beside[file.parent].get(call.upper(), file.parent / f"{call}{path.suffix.upper()}"),
                             str(file), 0)

    return visit(path, None, 0)


def motion_blocks(reads, profile, frames, points: float | None = None):
    """The motion of ``reads`` ((file, ReadProgram) in execution order, e.g. :func:`program_reads`) as
    :class:`MotionBlock` s of whole files in the frames ``frames`` (:func:`robopp.emit.cell_frames`),
    each of at least ``points`` points (the last may have fewer, or none, but not one point alone:
    numpy multiplies a single row by a vector in another rounding than a stack of rows; ``math.inf``:
    one block). Each file's numbers are its own whatever the block (its chords from the last point
    before it).

    A block is made once its files are read, so what is held is a block's files and motion, not the
    program's. Default ``points``: :data:`robopp.robot.cell.POSITION_BLOCK` (bounded intermediate
    arrays, ~1 KB a point, in few enough blocks that their calls cost nothing).
    """
    from robopp.robot.cell import POSITION_BLOCK

    points = POSITION_BLOCK if points is None else points
    ready, pending, start, count = [], [], 0, 0     # ready: a block's files, made once more than a point follows
    last = np.zeros((0, 4, 4))          # the TCP pose [base frame] before a file's first point
    for file, read in reads:
        pending.append((file, read))
        count += read.n_points
        if ready and count > 1:
            block, last = _block(ready, start, last, profile, frames)
            yield block
            ready, start = [], start + block.n_points
        if count >= points and not ready:
            ready, pending, count = pending, [], 0
    if count == 1:                      # a last point alone goes with the block before
        ready, pending = ready + pending, []
    for files in (ready, pending):
        if files:
            block, last = _block(files, start, last, profile, frames)
            yield block
            start += block.n_points


def _block(pending, start: int, last: np.ndarray, profile, frames) -> tuple[MotionBlock, np.ndarray]:
    """The :class:`MotionBlock` of the (file, read) pairs ``pending`` from point ``start`` on, after the
    TCP pose ``last`` (1, 4, 4) [base frame] (none: (0, 4, 4)); and the pose after it."""
    from robopp.timing._replay import tcp_chords_and_angles

    q, poses, kind, chord, angle = [], [], [], [], []
    for _, read in pending:
        if not read.n_points:
            continue
        q_read, poses_read, T_base_tcp = _read_motion(profile, read, frames)
        by_angle = np.isfinite(read.angular_speed) if read.angular_speed is not None else np.zeros(read.n_points, bool)
        moves = tcp_chords_and_angles(np.concatenate([last, T_base_tcp]), np.r_[np.zeros(len(last), bool), by_angle])
        q.append(q_read)
        poses.append(poses_read)
        kind.append(read.kind)
        chord.append(moves[0][len(last):])
        angle.append(moves[1][len(last):])
        last = T_base_tcp[-1:]
    files, reads = (tuple(column) for column in zip(*pending))
    if not q:
        return MotionBlock(start, files, reads, np.zeros((0, 6)), np.zeros((0, 4, 4)), np.zeros(0, dtype=np.int8),
                           (np.zeros(0), np.zeros(0))), last
    joined = (np.concatenate(q), np.concatenate(poses), np.concatenate(kind), np.concatenate(chord),
              np.concatenate(angle)) if len(q) > 1 else (q[0], poses[0], kind[0], chord[0], angle[0])
    return MotionBlock(start, files, reads, *joined[:3], joined[3:]), last


def _read_motion(profile, read, frames) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One file's (n, 6) joints [rad], (n, 4, 4) TCP poses in the workpiece frame and in the base frame
    with the profile's tool [m], through one forward kinematics of its joints."""
    from robopp.emit import joints_from_read, poses_from_read
    from robopp.robot.kinematics import fk

    q = joints_from_read(profile, read, frames=frames)
    T_base_flange = np.asarray(fk(profile.kinematics, q)).reshape(-1, 4, 4)
    T_user_tcp = poses_from_read(profile, read, frames=frames, T_base_flange=T_base_flange)
    return q, T_user_tcp, T_base_flange @ np.asarray(profile.T_flange_tcp, float)


def deviation_from_toolpath(T_user_tcp: np.ndarray, toolpath: Toolpath) -> tuple[np.ndarray, np.ndarray]:
    """Distance of each TCP pose from its CL point.

    Parameters
    ----------
    T_user_tcp : ndarray, shape (n, 4, 4)
        TCP poses in the workpiece frame [m], one per CL point.
    toolpath : Toolpath
        The CL points (n of them).

    Returns
    -------
    position_error : ndarray, shape (n,)
        |p_tcp - p_cl| [m].
    axis_error : ndarray, shape (n,)
        Angle between the TCP z axis and -axis_cl [rad] (docs/architecture.md, Frames: z_TCP = -(i,j,k)).
    """
    if len(T_user_tcp) != toolpath.n_points:
        raise ValueError(f"{len(T_user_tcp)} poses for {toolpath.n_points} CL points")
    position_error = np.linalg.norm(T_user_tcp[:, :3, 3] - toolpath.p, axis=1)
    cosine = np.clip(np.einsum("ni,ni->n", T_user_tcp[:, :3, 2], -toolpath.axis), -1.0, 1.0)
    axis_error = np.arctan2(np.linalg.norm(np.cross(T_user_tcp[:, :3, 2], -toolpath.axis), axis=1), cosine)
    return position_error, axis_error


def check_rendered(files: dict[str, str], suffix: str, profile, *, toolpath: Toolpath, limits=None):
    """Run ``robopp check`` on rendered program texts before they are written.

    The texts go into a private temporary folder with the profile's line ends, one file at a time
    (the names and bytes :func:`robopp.emit.write_program` would write), and
    :func:`robopp.checking.check_program_summary` reads them back against ``toolpath`` with ``limits``,
    block by block.

    Parameters
    ----------
    files : dict of str to str
        Program name -> text, main first (an emitter's ``render``).
    suffix : str
        The output suffix (``".JBI"``, ``".LS"``).
    profile : Profile
        The robot and cell the program was made for.
    toolpath : Toolpath
        The points the program must follow, one per motion instruction.
    limits : Limits, optional
        Default :data:`robopp.limits.DEFAULT_LIMITS`.

    Returns
    -------
    CheckSummary
        The rows, notes and replayed cycle time (no per-point arrays).

    Raises
    ------
    ProgramCheckError
        Any check violated: the program must not be written.
    """
    from robopp.checking import check_program_summary
    from robopp.errors import ProgramCheckError
    from robopp.limits import DEFAULT_LIMITS

    with _written_to_temporary_files(files, suffix, profile) as main:
        result = check_program_summary(main, profile, toolpath=toolpath,
                                       limits=DEFAULT_LIMITS if limits is None else limits)
    if not result.ok:
        failing = [row for row in result.rows if not row.ok]
        failures = [f"{row.check}: worst {'-' if row.worst is None else format(row.worst, '.4g')} against "
                    f"{row.limit} at {row.where}"
                    + (f" ({row.messages[0]})" if row.messages else "") for row in failing]
        raise ProgramCheckError(next(iter(files)), failures, tuple(row.check for row in failing))
    return result


def replayed_joint_speed_ratio(files: dict[str, str], suffix: str, profile) -> np.ndarray:
    """(n,) each move's fastest joint over its speed limit as the controller runs the rendered program
    texts ``files`` (read back as :func:`check_rendered` reads them; :func:`robopp.checking.replay.replay_program`)."""
    from robopp.checking.replay import replay_program

    with _written_to_temporary_files(files, suffix, profile) as main:
        motion = read_program_files(main, profile)
    moving = [read for read in motion.reads if read.n_points]
    return replay_program(profile, motion.q, motion.kind, moving, motion.tcp_moves).speed_ratio


@contextmanager
def _written_to_temporary_files(files: dict[str, str], suffix: str, profile):
    """The main file of the program texts ``files`` written into a private temporary folder with the
    profile's line ends, one file at a time (the names and bytes :func:`robopp.emit.write_program`
    would write); the folder goes when the block ends."""
    import tempfile

    from robopp.emit._common import newline_of, program_targets
    from robopp.fileio import encoded

    name = next(iter(files))
    newline = newline_of(profile)
    with tempfile.TemporaryDirectory(prefix="robopp-check-") as folder:
        targets = program_targets(files, Path(folder) / f"{name}.{suffix.lstrip('.')}", profile)
        for target, text in targets.items():     # encoded one at a time: not a second copy of the program
            target.write_bytes(encoded(text, newline=newline))
        yield next(iter(targets))
