"""Timing benchmark: a 100,000-point feed path through toppra, then the replay figures.

Run: ``python benchmarks/bench_timing.py [n_points]``. Prints the wall and CPU time of
``time_motion`` (target: at most 5 s for 100,000 points in one run; the CPU time, which
counts every thread, is the figure to compare on a shared machine, with
``OPENBLAS_NUM_THREADS=1`` as the command line runs) and what the controller does with
the emitted speeds: largest joint speed over its limit (must be <= 1), largest TCP speed
over the feed (<= 1.005) and the replayed cycle time against toppra's optimum (within 2 %).
It also times a 6,000-point part of the path in one toppra window and in windows of 2,000
stages, to show what the stitching costs, and one raster line with CL points 0.1 mm apart on
the grid toppra is given (``robopp.timing._grid``: a coarser one for dense points, checked
at every point) against the full grid of every CL point: grid size, path time and wall time.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from robopp.robot.cell import flange_poses, tcp_poses, tcp_positions
from robopp.robot.kinematics import ik
from robopp.robot.profile import load_profile
from robopp.timing import (joint_acceleration, joint_path, joint_velocity, parametrize,
                           replay_motion, tcp_speed, time_motion)
from robopp.toolpath import MotionKind


def raster_path(profile, n_points: int, spacing: float = 0.5e-3):
    """A zig-zag finishing path over a wavy surface, tool tilted 10° along the feed."""
    kin = profile.kinematics
    q_home = np.radians([0.0, 10.0, -10.0, 0.0, -70.0, 0.0])
    T_home = tcp_poses(kin, q_home, profile.T_flange_tcp)[0]
    line_length, step_over = 0.4, 2e-3
    per_line = int(line_length / spacing)
    k = np.arange(n_points)
    line, j = k // per_line, k % per_line
    u = np.where(line % 2 == 0, j, per_line - 1 - j) * spacing
    x = u - line_length / 2
    y = line * step_over - 0.1
    z = 0.01 * np.sin(2 * np.pi * x / 0.2) * np.cos(2 * np.pi * y / 0.3)
    tilt = np.radians(10.0) * np.where(line % 2 == 0, 1.0, -1.0)
    T = np.repeat(T_home[None], n_points, axis=0)
    c, s = np.cos(tilt), np.sin(tilt)
    R_tilt = np.zeros((n_points, 3, 3))
    R_tilt[:, 0, 0], R_tilt[:, 0, 2], R_tilt[:, 1, 1] = c, s, 1.0
    R_tilt[:, 2, 0], R_tilt[:, 2, 2] = -s, c
    T[:, :3, :3] = T_home[:3, :3] @ R_tilt
    T[:, :3, 3] += np.column_stack((x, y, z))
    q_all, ok = ik(kin, flange_poses(T, np.eye(4), profile.T_flange_tcp))
    q = np.empty((n_points, 6))
    ref = q_home
    for i in range(n_points):          # branch continuity (one pass, cheap next to timing)
        cand = np.where(ok[i][:, None], q_all[i], np.inf)
        q[i] = cand[np.argmin(np.abs(cand - ref).sum(axis=1))]
        ref = q[i]
    kind = np.full(n_points, MotionKind.FEED, dtype=np.int8)
    kind[0] = MotionKind.RAPID
    kind[j == 0] = MotionKind.RAPID    # each line starts with a rapid link
    feed = np.where(kind == MotionKind.FEED, 0.1, np.nan)
    return q, kind, feed


def timed(work):
    """((wall [s], CPU [s] of this process), what ``work()`` returns)."""
    wall, cpu = time.perf_counter(), time.process_time()
    result = work()
    return (time.perf_counter() - wall, time.process_time() - cpu), result


def main(n_points: int = 100_000) -> None:
    profile = load_profile("mh80")
    q, kind, feed = raster_path(profile, n_points)
    # one long run: make the links feed moves too, so toppra sees a single 100k run
    kind_long = np.where(np.arange(n_points) == 0, MotionKind.RAPID, MotionKind.FEED).astype(np.int8)

    for v, tcp_acc_max in ((0.1, None), (1.0, 5.0)):
        feed_long = np.full(n_points, v)
        (wall, cpu), timing = timed(lambda: time_motion(profile, q, kind_long, feed_long, tcp_acc_max=tcp_acc_max))
        print(f"time_motion, {n_points} points in one feed run at {v} m/s, TCP acceleration "
              f"limit {tcp_acc_max} m/s^2: {wall:.2f} s wall, {cpu:.2f} s CPU (target <= 5 s)")
        report(f"one run {v} m/s", profile, q, kind_long, feed_long, timing)
        top = max(float((run.dq / profile.dq_max).max()) for run in timing.runs)
        print(f"  [one run {v} m/s] toppra max joint speed / limit {top:.4f}")

    (wall, cpu), timing_raster = timed(lambda: time_motion(profile, q, kind, feed))
    print(f"time_motion, {n_points} points, {len(timing_raster.runs)} runs with rapids between: "
          f"{wall:.2f} s wall, {cpu:.2f} s CPU")
    report("raster", profile, q, kind, feed, timing_raster)

    m = min(6001, n_points)
    p_tcp = tcp_positions(profile.kinematics, q[:m], profile.T_flange_tcp)
    path = joint_path(q[:m], p_tcp, np.full(m - 1, 0.1))
    cons = [joint_velocity(profile), joint_acceleration(profile), tcp_speed(profile.tcp_speed_max)]
    for window in (m, 2000):
        t0 = time.perf_counter()
        sd = parametrize(path, cons, segment="bench", window=window)
        wall = time.perf_counter() - t0
        duration = np.sum(2 * np.diff(path.s) / (sd[1:] + sd[:-1]))
        print(f"  {m - 1} stages, window {window}: {duration:.4f} s path time, {wall:.2f} s wall")
    dense_line(profile, cons)


def dense_line(profile, cons, spacing: float = 0.1e-3) -> None:
    """One 0.4 m raster line with CL points ``spacing`` [m] apart: the chosen grid against the full one."""
    from robopp.timing._grid import coarse_grid, constraint_rows, mergeable_waypoints
    from robopp.timing._toppra import _solve

    q, _, _ = raster_path(profile, int(0.4 / spacing), spacing=spacing)
    path = joint_path(q, tcp_positions(profile.kinematics, q, profile.T_flange_tcp), np.full(len(q) - 1, 0.1))
    grid = coarse_grid(path, constraint_rows(path, cons), mergeable_waypoints(path))
    for name, solve in (("chosen grid", lambda: parametrize(path, cons, segment="bench")),
                        ("full grid", lambda: _solve(path, cons, "bench", len(path.s)))):
        t0 = time.perf_counter()
        sd = solve()
        wall = time.perf_counter() - t0
        duration = np.sum(2 * np.diff(path.s) / (sd[1:] + sd[:-1]))
        points = len(grid) if name == "chosen grid" else len(path.s)
        print(f"  one line, CL points {1e3 * spacing:.1f} mm apart, {name} of {points} points: "
              f"{duration:.6f} s path time, {wall:.2f} s wall")


def report(name, profile, q, kind, feed, timing) -> None:
    replay = replay_motion(profile, q, kind, feed, timing)
    print(f"  [{name}] toppra cycle time {timing.cycle_time:.3f} s, replayed {replay.cycle_time:.3f} s "
          f"({100 * (replay.cycle_time / timing.cycle_time - 1):+.3f} %, target within 2 %)")
    print(f"  [{name}] max joint speed / limit {replay.joint_speed_ratio:.4f} (<= 1), "
          f"max TCP speed / feed {replay.tcp_speed_ratio:.4f} (<= 1.005)")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 100_000)
