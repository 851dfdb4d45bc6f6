"""How ``robopp convert`` grows with the number of CL points: the stage table, the ratio to a
numpy-only read of the same file, and peak memory.

Generates a zig-zag raster over the sample part's surface (``samples/make_part.py``'s surface,
small steps) with about 10k, 100k and 1M points and, for each, in fresh processes:

- ``robopp convert FILE --robot mh80 -o OUT.JBI`` end to end (wall time, peak RSS), with the
  stiffness objective and with a fixed γ;
- the same conversion in process with each stage timed (imports, parse, the fixed-γ comparison,
  poses, via points on the rapids, timing, render + read back + check, write);
- a numpy-only read of the file (the GOTO numbers by ``np.loadtxt``, interpreter start
  included), the floor any reader of that file pays.

Targets (issue "Performance"): 100k points end to end <= 5 s and <= 12x the numpy read, the
stiffness objective <= 1.2x a fixed γ, every stage <= 1 s; 1M points <= 30 s and <= 0.5 GB.
``--profile N`` prints cProfile's top entries of an N-point conversion.

Usage::

    python benchmarks/bench_scale.py [--sizes 10000,100000,1000000] [--robot mh80] [--profile N]
"""

from __future__ import annotations

import argparse
import cProfile
import importlib.util
import io
import json
import math
import pstats
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
TARGETS = {"100k_s": 5.0, "numpy_ratio": 12.0, "stiffness_over_fixed": 1.2, "stage_s": 1.0, "1M_s": 30.0,
           "1M_GB": 0.5}


def _make_part():
    spec = importlib.util.spec_from_file_location("make_part", REPO / "samples" / "make_part.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault(spec.name, module)
    spec.loader.exec_module(module)
    return module


def _gb(maxrss_kb: float) -> float:
    """GB (10^9 bytes, the unit of the target) of a peak RSS in KiB (``ru_maxrss`` on Linux)."""
    return maxrss_kb * 1024 / 1e9


def raster_cls(n_points: int) -> str:
    """A CLS raster over the sample surface with about ``n_points`` CL points (each pass adds 2 rapids)."""
    part = _make_part()
    n_lines = max(2, int(round(math.sqrt(n_points) * part.LENGTH_Y / part.LENGTH_X)))
    per_line = max(2, int(round(n_points / n_lines)) - 2)
    return "\n".join(part.operation("SCALE_RASTER", "BALL_D10", part.raster("x", n_lines, per_line), 1500.0)) + "\n"


#: Runs argv[1:] as a child and prints its wall time and peak RSS (RUSAGE_CHILDREN: that child alone).
_WRAPPER = """
import json, resource, subprocess, sys, time
start = time.perf_counter()
done = subprocess.run(sys.argv[1:], capture_output=True, text=True)
wall = time.perf_counter() - start
usage = resource.getrusage(resource.RUSAGE_CHILDREN)
print(json.dumps({"rc": done.returncode, "wall_s": wall, "maxrss_kb": usage.ru_maxrss,
                  "user_s": usage.ru_utime, "stderr": done.stderr[-1500:]}))
"""

#: The numpy-only read of a CLS file: the six numbers of every GOTO line (argv[1]).
_NUMPY_READ = """
import sys, time
start = time.perf_counter()
import numpy as np
with open(sys.argv[1], encoding="ascii") as f:
    rows = [line[5:] for line in f if line.startswith("GOTO/")]
xyz = np.loadtxt(rows, delimiter=",", usecols=(0, 1, 2), ndmin=2)
print(len(xyz), time.perf_counter() - start)
"""

#: Writes the raster of about argv[1] points to argv[2], in a child: a child's peak RSS starts at
#: its parent's RSS when it was forked (Linux keeps the high-water mark across exec), so the
#: parent never holds the big text.
_WRITE_RASTER = """
import sys
sys.path.insert(0, sys.argv[3])
from bench_scale import raster_cls
with open(sys.argv[2], "w", encoding="ascii") as f:
    f.write(raster_cls(int(sys.argv[1])))
"""

#: One conversion in process, every stage timed (argv: CLS file, robot, objective, output file).
_STAGES = """
import json, math, resource, sys, time, warnings
start = time.perf_counter()
import robopp.pipeline as pipeline
import robopp.rapids as rapids
from robopp.emit import write_program
from robopp.robot.profile import load_profile
from robopp.blas import single_blas_thread
from robopp.forking import allow_forking
from robopp._lazy import defer_import
stages = {"imports": time.perf_counter() - start}
single_blas_thread()                  # as the command line runs (robopp.cli.console.start_run)
allow_forking()
defer_import("matplotlib.pyplot")
source, robot, objective, out = sys.argv[1:5]
warnings.simplefilter("ignore")

def timed(name, function):
    def run(*args, **kwargs):
        t = time.perf_counter()
        try:
            return function(*args, **kwargs)
        finally:
            stages[name] = stages.get(name, 0.0) + time.perf_counter() - t
    return run

pipeline._plan = timed("poses", pipeline._plan)
rapids.add_via_points = timed("via points", rapids.add_via_points)
marks = []
def peak_mib():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
def progress(stage):
    marks.append((stage, time.perf_counter(), peak_mib()))
profile = load_profile(robot)
options = pipeline.ConvertOptions(objective=objective)
peaks = {"imports": peak_mib()}
t = time.perf_counter()
toolpath = pipeline.read_toolpath(open(source, encoding="ascii").read(), source=source, options=options)
stages["parse"], peaks["parse"] = time.perf_counter() - t, peak_mib()
result = pipeline.convert_toolpath(toolpath, profile, name="SCALE", suffix=out[out.rfind("."):], options=options,
                                   progress=progress, timing_profiles=False)   # as robopp convert without a plot
marks.append(("end", time.perf_counter(), peak_mib()))
spans = {name: t1 - t0 for (name, t0, _), (_, t1, _) in zip(marks, marks[1:])}
peak_after = {name: mb for (name, _, _), (_, _, mb) in zip(marks, marks[1:])}
peaks["poses"] = peaks["via points"] = peak_after.get("choosing poses", math.nan)
peaks["timing"] = peak_after.get("timing the motion", math.nan)
peaks["render + check"] = peak_after.get("writing and checking the program", math.nan)
peaks["fixed-γ comparison"] = peak_after.get("comparing with a fixed γ", math.nan)
stages["timing"] = spans.get("timing the motion", 0.0)
stages["render + check"] = spans.get("writing and checking the program", 0.0)
stages["fixed-γ comparison"] = spans.get("comparing with a fixed γ", 0.0)
t = time.perf_counter()
write_program(result.files, out, profile)
stages["write"] = time.perf_counter() - t
stages["total"] = time.perf_counter() - start
stages["other"] = stages["total"] - sum(v for k, v in stages.items() if k != "total")
peaks["write"] = peaks["other"] = peaks["total"] = peak_mib()
print(json.dumps({"stages": stages, "peaks": peaks, "points": toolpath.n_points, "programs": len(result.files),
                  "maxrss_kb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss}))
"""

#: Rows of the stage table; "other" is the rest of the total: modules imported on first use
#: (toppra, the emitters), the profile, the report.
STAGE_ORDER = ("imports", "parse", "fixed-γ comparison", "poses", "via points", "timing", "render + check", "write",
               "other", "total")


def _python(script: str, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", script, *args], capture_output=True, text=True, check=True)


def end_to_end(cls_path: Path, out: Path, robot: str, objective: str) -> dict:
    """``robopp convert`` in a fresh wrapper process: wall time, CPU time and peak RSS of that conversion alone."""
    exe = shutil.which("robopp") or str(Path(sys.executable).with_name("robopp"))
    done = _python(_WRAPPER, exe, "convert", str(cls_path), "--robot", robot, "-o", str(out),
                   "--objective", objective)
    return json.loads(done.stdout.strip().splitlines()[-1])


def numpy_read(cls_path: Path, repeat: int = 3) -> float:
    """Best wall time [s] of the numpy-only read of ``cls_path``, interpreter start included."""
    best = math.inf
    for _ in range(repeat):
        t = time.perf_counter()
        _python(_NUMPY_READ, str(cls_path))
        best = min(best, time.perf_counter() - t)
    return best


def stage_times(cls_path: Path, out: Path, robot: str, objective: str) -> dict:
    """The in-process conversion of :data:`_STAGES`: seconds per stage, points, peak RSS."""
    return json.loads(_python(_STAGES, str(cls_path), robot, objective, str(out)).stdout.strip().splitlines()[-1])


def profile_in_process(text: str, robot: str, objective: str, folder: Path, top: int = 25) -> str:
    """cProfile of read + convert + write of ``text``: the top entries by cumulative and own time."""
    import warnings

    from robopp.blas import single_blas_thread
    from robopp.emit import write_program
    from robopp.pipeline import ConvertOptions, convert_toolpath, read_toolpath
    from robopp.robot.profile import load_profile

    single_blas_thread()                  # as the command line runs, but on one core (robopp.forking off):
    profile = load_profile(robot)         # cProfile sees this process alone
    options = ConvertOptions(objective=objective)
    profiler = cProfile.Profile()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        profiler.enable()
        path = read_toolpath(text, source="scale.cls", options=options)
        result = convert_toolpath(path, profile, name="SCALE", suffix=".jbi", options=options)
        write_program(result.files, folder / "profiled.jbi", profile)
        profiler.disable()
    out = io.StringIO()
    for key in ("cumulative", "tottime"):
        out.write(f"\n--- top {top} by {key}\n")
        pstats.Stats(profiler, stream=out).strip_dirs().sort_stats(key).print_stats(top)
    return out.getvalue()


def _table(columns: dict[int, dict], key: str = "stages", unit: str = "[s]", digits: int = 2) -> str:
    sizes = sorted(columns)
    lines = [f"{'stage ' + unit:<14}points " + "".join(f"{columns[n]['points']:>12,d}" for n in sizes)]
    for stage in STAGE_ORDER:
        lines.append(f"{stage:<21}" + "".join(f"{columns[n][key].get(stage, math.nan):12.{digits}f}" for n in sizes))
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sizes", default="10000,100000,1000000", help="comma list of CL point counts")
    parser.add_argument("--robot", default="mh80")
    parser.add_argument("--profile", type=int, default=0, metavar="N", help="cProfile an N-point conversion")
    args = parser.parse_args(argv)
    sizes = [int(s) for s in args.sizes.split(",") if s]
    suffix = ".jbi" if args.robot == "mh80" else ".ls"
    stages, summary = {}, []
    with tempfile.TemporaryDirectory(prefix="robopp-scale-") as tmp:
        folder = Path(tmp)
        for n in sizes:
            cls_path = folder / f"raster_{n}.cls"
            _python(_WRITE_RASTER, str(n), str(cls_path), str(Path(__file__).resolve().parent))
            runs = {}
            for objective in ("stiffness", "fixed"):
                out_dir = folder / f"out_{n}_{objective}"
                out_dir.mkdir()
                runs[objective] = end_to_end(cls_path, out_dir / f"SCALE{suffix}", args.robot, objective)
                if runs[objective]["rc"]:
                    print(f"{n:,d} points, {objective}: exit {runs[objective]['rc']}: "
                          f"{runs[objective]['stderr'].strip().splitlines()[-1]}")
            stage_dir = folder / f"stages_{n}"
            stage_dir.mkdir()
            stages[n] = stage_times(cls_path, stage_dir / f"SCALE{suffix}", args.robot, "stiffness")
            floor = numpy_read(cls_path)
            stiff, fixed = runs["stiffness"], runs["fixed"]
            summary.append((stages[n]["points"], stiff, fixed, floor, cls_path.stat().st_size))
            print(f"{stages[n]['points']:>9,d} points: {stiff['wall_s']:6.1f} s end to end ({fixed['wall_s']:.1f} s "
                  f"fixed γ), peak {_gb(stiff['maxrss_kb']):.3f} GB, numpy read {floor:.2f} s", flush=True)
        print("\npoints     end to end [s]  fixed γ [s]  stiffness/fixed  numpy read [s]  ratio  peak RSS [MiB]  "
              "bytes/point")
        for points, stiff, fixed, floor, _ in summary:
            rss = stiff["maxrss_kb"] * 1024
            print(f"{points:>9,d}  {stiff['wall_s']:14.1f}  {fixed['wall_s']:11.1f}  "
                  f"{stiff['wall_s'] / fixed['wall_s']:15.2f}  {floor:14.2f}  {stiff['wall_s'] / floor:5.1f}  "
                  f"{rss / 2**20:14.0f}  {rss / points:11.0f}")
        print("\nstages of the stiffness conversion, in process (imports to write; total includes the imports):")
        print(_table(stages))
        print("\npeak RSS of that process at the end of each stage (what streaming must keep flat):")
        print(_table(stages, "peaks", "[MiB]", 0))
        for points, stiff, fixed, floor, _ in summary:
            if 90_000 <= points <= 110_000:
                worst = max((v, k) for k, v in stages_of(stages, points).items() if k != "total")
                print(f"\n100k targets: {stiff['wall_s']:.1f} s (<= {TARGETS['100k_s']}), "
                      f"{stiff['wall_s'] / floor:.1f}x numpy read (<= {TARGETS['numpy_ratio']}), stiffness/fixed "
                      f"{stiff['wall_s'] / fixed['wall_s']:.2f} (<= {TARGETS['stiffness_over_fixed']}), slowest "
                      f"stage {worst[1]} {worst[0]:.2f} s (<= {TARGETS['stage_s']})")
            if points >= 900_000:
                print(f"1M targets: {stiff['wall_s']:.0f} s (<= {TARGETS['1M_s']:.0f}), "
                      f"{_gb(stiff['maxrss_kb']):.3f} GB (<= {TARGETS['1M_GB']}; {stiff['maxrss_kb'] / 2**20:.3f} GiB)")
        if args.profile:
            print(f"\ncProfile of a {args.profile:,d}-point conversion (stiffness):")
            print(profile_in_process(raster_cls(args.profile), args.robot, "stiffness", folder))
    return 0


def stages_of(stages: dict, points: int) -> dict:
    """The stage times of the size that gave ``points`` points."""
    return next(s["stages"] for s in stages.values() if s["points"] == points)


if __name__ == "__main__":
    sys.exit(main())
