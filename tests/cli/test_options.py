"""The shared options and the checks every command makes before any work: one set of limit
options on convert, post, batch, hem and check; output paths and suffixes refused (exit 2, one
line, no file) before anything is computed; values in the wrong unit warned about; options
that do nothing for the robot or input refused."""

from __future__ import annotations

import math
import os
from pathlib import Path

import click
import pytest
from click.testing import CliRunner

from robopp.cli import main
from robopp.cli.options import LIMIT_OPTIONS, limits_from
from robopp.errors import RobotppError
from robopp.limits import DEFAULT_LIMITS, Limits

from toolpaths import short_cls

SAMPLES = Path(__file__).resolve().parents[2] / "samples"
DOOR, FORCES = str(SAMPLES / "door.csv"), str(SAMPLES / "f.csv")
LIMIT_COMMANDS = ("convert", "post", "batch", "hem", "check")
SOFT_LIMITS = {"joint_margin", "wrist_margin", "elbow_margin"}          # the others are hard
UNIT = {"DEG": ("deg", math.degrees(1.0)), "MM": ("mm", 1e3), "PERCENT": ("%", 100.0)}   # name, per SI unit

CLS = short_cls("OPT")


def command(name: str) -> click.Command:
    """The ``robopp`` command ``name`` (its module imported on first use)."""
    return main.get_command(click.Context(main), name)


def run(args, **kwargs):
    return CliRunner().invoke(main, [str(a) for a in args], **kwargs)


@pytest.fixture
def cls(tmp_path):
    path = tmp_path / "in" / "part.cls"
    path.parent.mkdir()
    path.write_text(CLS)
    return path


class Stop(RobotppError):
    """Raised by a stand-in for the library's work, after it recorded its arguments."""


@pytest.fixture
def captured(monkeypatch):
    """Stand-ins for the library calls that do the work: they record their keyword
    arguments and stop the command (exit 2), so a test sees what the options became."""
    import robopp.batch
    import robopp.checking
    import robopp.hemming
    import robopp.pipeline

    calls = {}

    def recorder(name):
        def stand_in(*args, **kwargs):
            calls[name] = kwargs
            raise Stop(f"stopped in {name}")
        return stand_in

    for module, name in ((robopp.pipeline, "convert_toolpath"), (robopp.checking, "check_program"),
                         (robopp.hemming, "plan_hem"), (robopp.batch, "run_batch")):
        monkeypatch.setattr(module, name, recorder(name))
    return calls


def limit_params(command: click.Command) -> dict[str, click.Parameter]:
    fields = {spec.field for spec in LIMIT_OPTIONS}
    return {p.name: p for p in command.params if p.name in fields}


# ----------------------------------------------------------------------------- one set of limit options

def test_the_limit_options_are_the_same_on_every_command():
    seen = {name: limit_params(command(name)) for name in LIMIT_COMMANDS}
    reference = seen["convert"]
    assert set(reference) == {spec.field for spec in LIMIT_OPTIONS} and len(reference) == 10
    for name, params in seen.items():
        assert set(params) == set(reference), name
        for field, param in params.items():
            ref = reference[field]
            assert (param.opts, param.metavar, param.help, param.default, repr(param.type)) == \
                   (ref.opts, ref.metavar, ref.help, ref.default, repr(ref.type)), (name, field)
            assert param.default is None


@pytest.mark.parametrize("spec", LIMIT_OPTIONS, ids=lambda s: s.flag)
def test_limit_help_states_unit_default_and_kind(spec):
    param = limit_params(command("convert"))[spec.field]
    unit, scale = UNIT[spec.unit]
    assert f"[{unit}]" in param.help
    assert f"Default: {getattr(Limits(), spec.field) * scale:.6g}." in param.help
    assert ("Soft:" if spec.field in SOFT_LIMITS else "Hard:") in param.help


def test_the_docs_list_every_limit_option_with_its_default():
    text = (Path(__file__).resolve().parents[2] / "docs" / "commands.md").read_text(encoding="utf-8")
    rows = {}
    for line in text.split("## Limits", 1)[1].split("\n## ", 1)[0].splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        if len(cells) == 5 and cells[0].startswith("`--"):
            rows[cells[0].strip("`")] = cells[1:4]
    for spec in LIMIT_OPTIONS:
        unit, scale = UNIT[spec.unit]
        kind = "soft" if spec.field in SOFT_LIMITS else "hard"
        assert rows.pop(spec.flag) == [unit, f"{getattr(Limits(), spec.field) * scale:.6g}", kind], spec.flag
    assert rows == {}


def test_limits_from_converts_to_si():
    kwargs = {spec.field: None for spec in LIMIT_OPTIONS}
    assert limits_from(kwargs) == DEFAULT_LIMITS
    kwargs.update(wrist_margin=12.0, sweep_limit=20.0, feed_excess=1.0, max_joint_step=3.0)
    limits = limits_from(kwargs)
    assert limits.wrist_margin == pytest.approx(math.radians(12.0))
    assert limits.sweep_limit == pytest.approx(0.020)
    assert limits.feed_excess == pytest.approx(0.01)
    assert limits.max_joint_step == pytest.approx(math.radians(3.0))
    assert limits.joint_margin == DEFAULT_LIMITS.joint_margin


def as_dict(limits: Limits) -> dict[str, float]:
    return {field: getattr(limits, field) for field in Limits.__dataclass_fields__}


LIMIT_ARGS = ["--wrist-margin", "12", "--sweep-limit", "20", "--feed-tolerance", "1", "--singularity-floor", "1.5"]
EXPECTED = Limits(wrist_margin=math.radians(12), sweep_limit=0.020, feed_excess=0.01,
                  singularity_floor=math.radians(1.5))


@pytest.mark.parametrize("command", LIMIT_COMMANDS)
def test_limit_options_reach_the_library(command, captured, cls, tmp_path):
    program = tmp_path / "in" / "P.JBI"
    program.write_text("")
    args = {"convert": ["convert", cls, "-o", tmp_path / "p.jbi"],
            "post": ["post", cls],
            "batch": ["batch", cls.parent, "-o", tmp_path / "out"],
            "hem": ["hem", DOOR, "--forces", FORCES, "-o", tmp_path / "d.ls"],
            "check": ["check", program]}[command]
    result = run([*args, *LIMIT_ARGS])
    assert result.exit_code == 2 and "stopped in" in result.output, result.output
    (kwargs,) = captured.values()
    limits = kwargs["options"].limits if "options" in kwargs else kwargs["limits"]
    assert as_dict(limits) == pytest.approx(as_dict(EXPECTED))


def test_singularity_tol_is_a_hidden_alias_that_warns(captured, tmp_path):
    program = tmp_path / "P.JBI"
    program.write_text("")
    assert "--singularity-tol" not in run(["check", "--help"]).output
    result = run(["check", program, "--singularity-tol", "3"])
    assert "stopped in check_program" in result.output
    assert "robopp: warning: --singularity-tol is deprecated: use --singularity-floor" in result.output
    assert captured["check_program"]["limits"].singularity_floor == pytest.approx(math.radians(3))
    both = run(["check", program, "--singularity-tol", "3", "--singularity-floor", "2"])
    assert both.exit_code == 2 and "--singularity-floor alone" in both.output


@pytest.mark.parametrize("args, message", [
    (["--max-joint-step", "0"], "--max-joint-step"),
    (["--singularity-floor", "90"], "--singularity-floor"),
    (["--dip-limit", "-1"], "--dip-limit"),
    (["--sweep-limit", "inf"], "finite"),
])
def test_bad_limit_values_are_usage_errors(args, message, cls, tmp_path):
    result = run(["convert", cls, "-o", tmp_path / "p.jbi", *args])
    assert result.exit_code == 2 and message in result.output and "Traceback" not in result.output
    assert not (tmp_path / "p.jbi").exists()


# ----------------------------------------------------------------------------- output paths first

def files_below(folder: Path) -> set[Path]:
    return {p for p in folder.rglob("*")}


def assert_refused(result, before: set[Path], folder: Path, *words):
    """Exit 2, one ``robopp: error:`` line naming ``words``, no traceback, nothing written."""
    assert result.exit_code == 2, result.output
    errors = [line for line in result.output.splitlines() if line.startswith("robopp: error:")]
    assert len(errors) == 1, result.output
    for word in words:
        assert word in errors[0], result.output
    assert "Traceback" not in result.output
    assert files_below(folder) == before


@pytest.fixture
def cell(tmp_path, cls):
    """tmp_path with the input, a regular file ``notes.txt`` and a CLS program to check."""
    (tmp_path / "notes.txt").write_text("a regular file")
    program = tmp_path / "in" / "P.JBI"
    program.write_text("")
    return tmp_path


def command_args(command: str, cell: Path) -> list:
    """A command line that would run (and write) but for the outputs the test adds."""
    cls = cell / "in" / "part.cls"
    return {"convert": ["convert", cls],
            "post": ["post", cls],
            "hem": ["hem", DOOR, "--forces", FORCES],
            "check": ["check", cell / "in" / "P.JBI"],
            "batch": ["batch", cell / "in"],
            "calibrate": ["calibrate", SAMPLES / "meas.csv"],
            "simulate stiffness": ["simulate", "stiffness"],
            "simulate hem": ["simulate", "hem", DOOR, "--forces", FORCES]}[command]


BAD_OUTPUTS = [
    # command, output options (with {cell}), words of the message
    ("convert", ["-o", "p.jbi", "--plot", "g.txt"], ["--plot", "suffix '.txt'", ".png, .pdf or .svg"]),
    ("convert", ["-o", "p.jbi", "--plot", "g"], ["--plot", "no suffix"]),
    ("convert", ["-o", "p.jbi", "--plot-timing", "notes.txt/t.png"], ["--plot-timing", "is a file, not a folder"]),
    ("convert", ["-o", "p.jbi", "--report", "notes.txt/r.json"], ["--report", "notes.txt is a file"]),
    ("convert", ["-o", "p.jbi", "--report", "missing/r.json"], ["--report", "does not exist"]),
    ("convert", ["-o", "p.jbi", "--report", "r.txt"], ["--report", ".json"]),
    ("convert", ["-o", "p.jbi", "--report", "in"], ["--report", "suffix"]),
    ("convert", ["-o", "missing/p.jbi"], ["-o", "folder", "does not exist"]),
    ("convert", ["-o", "p.cls"], ["-o", "no emitter", "'.cls'"]),
    ("convert", ["--robot", "mh80", "-o", "p.ls"], ["-o", "fanuc programs", "yaskawa controller", ".JBI"]),
    ("convert", ["-o", "p"], ["-o", "no suffix", "p.JBI"]),
    ("convert", ["-o", "p.jbi", "--plot", "g.png", "--plot-timing", "g.png"], ["--plot-timing", "same file"]),
    ("post", ["-o", "notes.txt/P.JBI"], ["-o", "is a file"]),
    ("post", ["-o", "P.JBI", "--format", "ls"], ["disagree"]),
    ("post", ["--report", "missing/r.json"], ["--report", "does not exist"]),
    ("hem", ["--robot", "lrmate200ic", "-o", "d.jbi"], ["-o", "yaskawa programs", "fanuc controller"]),
    ("hem", ["-o", "d.ls", "--plot", "notes.txt/door.png"], ["--plot", "notes.txt is a file"]),
    ("hem", ["-o", "d.ls", "--plot", "missing/door.png"], ["--plot", "does not exist"]),
    ("hem", ["-o", "d.ls", "--plot", "door"], ["--plot door:", "no suffix"]),
    ("hem", ["-o", "d.ls", "--report", "d.txt"], ["--report", ".json"]),
    ("check", ["--plot", "c.txt"], ["--plot", ".png, .pdf or .svg"]),
    ("check", ["--report", "notes.txt/c.json"], ["--report", "is a file"]),
    ("batch", ["-o", "notes.txt/out"], ["-o", "notes.txt is a file"]),
    ("batch", ["-o", "out", "--report", "notes.txt/b.json"], ["--report", "is a file"]),
    ("batch", ["-o", "out", "--format", "cls"], ["--format cls", "no emitter"]),
    ("calibrate", ["-o", "mh80.jbi"], ["-o", ".toml"]),
    ("calibrate", ["--report-md", "missing/cal.md"], ["--report-md", "does not exist"]),
    ("calibrate", ["--report", "notes.txt/cal.json"], ["--report", "is a file"]),
    ("simulate stiffness", ["-o", "m.txt"], ["-o", ".csv"]),
    ("simulate hem", ["-o", "missing/t.csv"], ["-o", "does not exist"]),
]


@pytest.mark.parametrize("command, outputs, words", BAD_OUTPUTS,
                         ids=[f"{c}:{' '.join(o)}" for c, o, _ in BAD_OUTPUTS])
def test_bad_output_is_refused_before_any_work(command, outputs, words, cell, monkeypatch):
    monkeypatch.chdir(cell)
    before = files_below(cell)
    result = run([*command_args(command, cell), *outputs])
    assert_refused(result, before, cell, *words)


def test_batch_creates_its_missing_folders(cell, captured):
    """batch alone creates missing folders: the check passes them (the writer makes them)."""
    out, report = cell / "new" / "out", cell / "new" / "reports" / "b.json"
    result = run(["batch", cell / "in", "-o", out, "--report", report])
    assert "stopped in run_batch" in result.output


def test_plot_pdf_and_svg_are_accepted(cell, captured):
    result = run(["convert", cell / "in" / "part.cls", "-o", cell / "p.jbi", "--plot", cell / "g.PDF",
                  "--plot-timing", cell / "t.svg"])
    assert "stopped in convert_toolpath" in result.output


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into any folder")
def test_unwritable_folder_is_refused(cell):
    locked = cell / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        before = files_below(cell)
        result = run(["convert", cell / "in" / "part.cls", "-o", locked / "p.jbi"])
        assert_refused(result, before, cell, "-o", "not writable")
    finally:
        locked.chmod(0o700)


def test_an_unwritable_folder_is_named(cell, monkeypatch):
    """As root every folder is writable; os.access is what decides, so it stands in here."""
    real = os.access
    monkeypatch.setattr(os, "access", lambda path, mode: False if Path(path) == cell / "locked" else real(path, mode))
    (cell / "locked").mkdir()
    before = files_below(cell)
    result = run(["check", cell / "in" / "P.JBI", "--report", cell / "locked" / "c.json"])
    assert_refused(result, before, cell, "--report", "locked is not writable")


# ----------------------------------------------------------------------------- plausibility

@pytest.mark.parametrize("args, words", [
    (["--tool", "0.1,0,0.25,0,0,1.5708"], ["--tool 0.1,0,0.25,0,0,1.5708", "metres?", "radians?"]),
    (["--tool", "0,-150,250,1.5708,0,0"], ["--tool", "radians?"]),
    (["--frame", "1.3,0,-0.1,0,0,0"], ["--frame", "metres?", "mm and degrees"]),
    (["--tcp-acc-max", "5"], ["--tcp-acc-max 5", "m/s²?"]),
])
def test_values_in_the_wrong_unit_are_warned_about(args, words, cls, tmp_path, captured):
    result = run(["convert", cls, "-o", tmp_path / "p.jbi", *args])
    assert "stopped in convert_toolpath" in result.output
    warning = next(line for line in result.output.splitlines() if line.startswith("robopp: warning:"))
    for word in words:
        assert word in warning


@pytest.mark.parametrize("args", [["--tool", "0,0,0,0,0,0"], ["--tool", "0,-150,250,90,0,0"],
                                  ["--frame", "1300,0,-100,0,0,3"], ["--tcp-acc-max", "500"]])
def test_plausible_values_give_no_warning(args, cls, tmp_path, captured):
    result = run(["convert", cls, "-o", tmp_path / "p.jbi", *args])
    assert "stopped in convert_toolpath" in result.output and "warning" not in result.output


@pytest.mark.parametrize("command", ["hem", "simulate hem"])
def test_youngs_modulus_in_mpa_is_warned_about(command, tmp_path, captured):
    output = tmp_path / ("d.ls" if command == "hem" else "t.csv")
    result = run([*command.split(), DOOR, "--forces", FORCES, "-o", output, "--youngs-modulus", "210000"])
    assert "stopped in plan_hem" in result.output
    assert "robopp: warning: --youngs-modulus 210000: over 1000 GPa" in result.output and "MPa?" in result.output
    fine = run([*command.split(), DOOR, "--forces", FORCES, "-o", output, "--youngs-modulus", "210"])
    assert "warning" not in fine.output


# ----------------------------------------------------------------------------- options that do nothing

GCODE = "G21 G90\nG0 X-80 Y-60 Z20\nG1 Z1 F1500\nG1 X-70\n"


@pytest.mark.parametrize("args, words", [
    (["--robot", "mh80", "-o", "p.jbi", "--joints"], ["--joints", "'mh80'", "yaskawa"]),
    (["--robot", "lrmate200ic", "-o", "p.ls", "--cartesian"], ["--cartesian", "'lrmate200ic'", "fanuc"]),
    (["-o", "p.jbi", "--machine", "haas_umc750"], ["--machine", "part.cls is CLS"]),
    (["-o", "p.jbi", "--work-offset", "76.2,76.2,0,0,0,0"], ["--work-offset", "is CLS"]),
])
def test_idle_options_are_refused_on_convert(args, words, cell, monkeypatch):
    monkeypatch.chdir(cell)
    before = files_below(cell)
    result = run(["convert", cell / "in" / "part.cls", *args])
    assert_refused(result, before, cell, *words)


def test_idle_options_are_refused_on_post_batch_and_check(cell):
    before = files_below(cell)
    post = run(["post", "--machine", "haas_umc750", "--source-name", "op.cls"], input=CLS)
    assert_refused(post, before, cell, "--machine", "op.cls is CLS")
    assert post.stdout == ""
    batch = run(["batch", cell / "in", "-o", cell / "out", "--work-offset", "1,2,3,0,0,0"])
    assert_refused(batch, before, cell, "--work-offset", "every file below")
    against = run(["check", cell / "in" / "P.JBI", "--against", cell / "in" / "part.cls", "--machine", "haas_umc750"])
    assert_refused(against, before, cell, "--machine", "part.cls is CLS")
    alone = run(["check", cell / "in" / "P.JBI", "--machine", "haas_umc750"])
    assert_refused(alone, before, cell, "--machine", "--against")


def test_machine_on_gcode_is_not_refused(cell, captured):
    gcode = cell / "in" / "op.nc"
    gcode.write_text(GCODE)
    result = run(["convert", gcode, "-o", cell / "p.jbi", "--work-offset", "1,2,3,0,0,0"])
    assert "stopped in convert_toolpath" in result.output and "warning" not in result.output
    batch = run(["batch", cell / "in", "-o", cell / "out", "--work-offset", "1,2,3,0,0,0"])
    assert "stopped in run_batch" in batch.output


# ----------------------------------------------------------------------------- --force

@pytest.mark.parametrize("command", ["convert", "post", "hem"])
def test_a_file_of_another_program_is_kept_unless_force(command, cell):
    typed = cell / ("d.ls" if command == "hem" else "p.jbi")
    target = cell / ("D.LS" if command == "hem" else "P.JBI")                  # the file -o typed writes
    target.write_text("someone else's file\n")
    args = [*command_args(command, cell), "-o", typed, *(["--objective", "fixed"] if command != "hem" else [])]
    refused = run(args)
    assert refused.exit_code == 2 and "--force" in refused.output, refused.output
    assert target.read_text() == "someone else's file\n"
    forced = run([*args, "--force"])
    assert forced.exit_code == 0, forced.output
    assert target.read_text() != "someone else's file\n"


def test_batch_force_overwrites_a_file_of_another_program(cell):
    out = cell / "out"
    out.mkdir()
    (out / "PART.JBI").write_text("someone else's file\n")
    os.utime(out / "PART.JBI", (0, 0))                      # older than the input: not skipped
    args = ["batch", cell / "in", "-o", out, "--objective", "fixed", "-j", "1"]
    refused = run(args)
    assert refused.exit_code == 1 and "--force" in refused.output, refused.output
    assert (out / "PART.JBI").read_text() == "someone else's file\n"
    assert run([*args, "--force"]).exit_code == 0
    assert (out / "PART.JBI").read_text().startswith("/JOB")


@pytest.mark.parametrize("output, fmt, robot", [
    ("p.jbi", None, "mh80"), ("P.LS", None, "lrmate200ic"), (None, "ls", "lrmate200ic"),
    (None, None, "mh80"), ("p.cls", None, "mh80"), ("p.src", None, "kr120r2500pro"),
])
def test_default_robot_follows_the_program_format(output, fmt, robot):
    """Without --robot, every program-writing command takes the robot of the output's controller."""
    from robopp.cli.options import default_robot

    assert default_robot(output=None if output is None else Path(output), fmt=fmt) == robot


def test_plot_files_one_rule():
    """--plot FILE.png: the file itself for one plot, FILE_<name>.png for each of several."""
    from robopp.cli.options import plot_files

    assert plot_files(Path("d/x.png"), ["gamma"]) == {"gamma": Path("d/x.png")}
    assert plot_files(Path("d/x.svg"), ["paths", "trial"]) == {"paths": Path("d/x_paths.svg"),
                                                               "trial": Path("d/x_trial.svg")}
    assert plot_files(None, ["a", "b"]) == {}
