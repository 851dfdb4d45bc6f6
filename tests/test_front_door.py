"""The front door (robopp.convert, hem, calibrate, check) makes what the commands make: the same
program bytes, the same --report content and the same console lines, run on the bundled samples."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import robopp
from robopp import front
from robopp.cli import main
from robopp.checking import check_program
from robopp.errors import ProfileError, RobotppError
from robopp.pipeline import ConvertOptions, input_date, read_toolpath
from robopp.robot.profile import load_profile

SAMPLES = Path(__file__).resolve().parents[1] / "samples"


def _cli(*args: str) -> list[str]:
    """Run ``robopp ARGS`` in-process; the lines it printed (stdout, then stderr) but warnings."""
    result = CliRunner().invoke(main, list(args))
    assert result.exit_code in (0, 1), result.output
    return [line for line in (result.stdout + result.stderr).splitlines() if not line.startswith("robopp: warning:")]


def _readme_output(command: str) -> list[str]:
    """The console lines README.md shows under ``$ robopp COMMAND ...`` (its worked examples)."""
    lines = (SAMPLES.parent / "README.md").read_text(encoding="utf-8").splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(f"$ robopp {command} "))
    return lines[start + 1:lines.index("```", start)]


def _named(folder: Path, name: str) -> Path:
    """The file of ``folder`` named ``name`` but for case (a controller may want its names upper case)."""
    return next(p for p in folder.iterdir() if p.name.lower() == name.lower())


def _files(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


@pytest.fixture(scope="module")
def converted(tmp_path_factory):
    """The sample converted for the MH80 by the command (in cli/) and by robopp.convert (in api/)."""
    root = tmp_path_factory.mktemp("convert")
    (root / "cli").mkdir()
    (root / "api").mkdir()
    lines = _cli("convert", str(SAMPLES / "part.cls"), "--robot", "mh80", "-o", str(root / "cli" / "part.jbi"),
                 "--report", str(root / "cli.json"))
    with pytest.warns(robopp.errors.RobotppWarning):
        done = robopp.convert(SAMPLES / "part.cls", robot="mh80", output=root / "api" / "part.jbi",
                              report=root / "api.json")
    return root, lines, done


def test_convert_writes_the_commands_programs_byte_for_byte(converted):
    root, _, done = converted
    written = _files(root / "api")
    assert written == _files(root / "cli")
    assert len(written) == 3
    assert list(done.files) == ["PART", "PARTM5U1", "PARTM5U2"]
    assert [p.name for p in done.written] == sorted(written)


def test_convert_is_the_pipeline_and_the_emitters_writer(converted, tmp_path):
    from robopp.emit import write_program
    from robopp.pipeline import convert_source

    root, _, done = converted
    profile = load_profile("mh80")
    with pytest.warns(robopp.errors.RobotppWarning):
        _, result = convert_source((SAMPLES / "part.cls").read_text(encoding="latin-1"), profile,
                                   source=str(SAMPLES / "part.cls"), name="PART", suffix=".JBI",
                                   created=input_date(SAMPLES / "part.cls"))
    write_program(result.files, tmp_path / "part.jbi", profile)
    assert _files(tmp_path) == _files(root / "api")
    assert done.report == result.report


def test_convert_report_is_the_commands_report(converted):
    root, _, done = converted
    command = json.loads((root / "cli.json").read_text())
    assert json.loads((root / "api.json").read_text()) == command
    assert json.loads(json.dumps(done.report)) == command


def test_convert_summary_is_the_commands_console_line(converted):
    root, lines, done = converted
    assert [line.replace(str(root / "cli"), str(root / "api")) for line in lines] == done.summary()
    assert "2017 points, 3 program(s)" in done.summary()[0]


def test_convert_text_without_output_returns_the_programs_unwritten(converted, tmp_path):
    root, _, done = converted
    text = (SAMPLES / "part.cls").read_text(encoding="latin-1")
    with pytest.warns(robopp.errors.RobotppWarning):
        again = robopp.convert(text, robot="mh80", name="PART", source=str(SAMPLES / "part.cls"),
                               created=input_date(SAMPLES / "part.cls"))
    assert again.output is None and not list(tmp_path.iterdir())
    assert again.files["PART"] == _named(root / "api", "part.jbi").read_text()
    assert again.summary()[0].startswith("PART: 2017 points")


def test_convert_plots_need_the_gamma_map(converted, tmp_path):
    _, _, done = converted
    with pytest.raises(RobotppError, match="gamma_map=True"):
        done.plot_gamma_map(tmp_path / "gamma.png")
    done.plot_timing(tmp_path / "timing.png")
    assert (tmp_path / "timing.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_conversion_without_timing_profiles_writes_the_same_and_cannot_plot_them(converted, tmp_path):
    root, _, done = converted
    text = (SAMPLES / "part.cls").read_text(encoding="latin-1")
    with pytest.warns(robopp.errors.RobotppWarning):
        lean = robopp.convert(text, robot="mh80", name="PART", source=str(SAMPLES / "part.cls"),
                              created=input_date(SAMPLES / "part.cls"), timing_profiles=False)
    assert lean.files == done.files and lean.report == done.report
    assert lean.result.timing.runs == () and done.result.timing.runs
    assert np.array_equal(lean.result.timing.segment_time, done.result.timing.segment_time)
    with pytest.raises(RobotppError, match="timing_profiles=True"):
        lean.plot_timing(tmp_path / "timing.png")


def _sample_toolpath():
    """The sample's CL points, parsed as ``robopp check --against`` parses them."""
    with pytest.warns(robopp.errors.RobotppWarning):
        return read_toolpath((SAMPLES / "part.cls").read_text(encoding="latin-1"), source=str(SAMPLES / "part.cls"),
                             options=ConvertOptions())


def test_check_matches_the_command(converted, tmp_path):
    root, _, _ = converted
    program = _named(root / "cli", "part.jbi")
    lines = _cli("check", str(program), "--against", str(SAMPLES / "part.cls"), "--robot", "mh80",
                 "--report", str(tmp_path / "cli.json"))
    with pytest.warns(robopp.errors.RobotppWarning):
        found = front.check(program, against=SAMPLES / "part.cls", robot="mh80", report=tmp_path / "api.json")
    assert found.ok
    assert json.loads((tmp_path / "api.json").read_text()) == json.loads((tmp_path / "cli.json").read_text())
    assert found.summary() == lines
    assert found.violations() == []
    direct = check_program(program, load_profile("mh80"), toolpath=_sample_toolpath())
    assert found.summary() == direct.table().splitlines()
    assert found.report == direct.to_dict()


def test_hem_matches_the_command(tmp_path):
    (tmp_path / "cli").mkdir()
    (tmp_path / "api").mkdir()
    inputs = [str(SAMPLES / "door.csv"), "--forces", str(SAMPLES / "f.csv"), "--measured", str(SAMPLES / "trial.csv")]
    lines = _cli("hem", *inputs, "-o", str(tmp_path / "cli" / "door.ls"), "--report", str(tmp_path / "cli.json"))
    done = robopp.hem(SAMPLES / "door.csv", SAMPLES / "f.csv", output=tmp_path / "api" / "door.ls",
                      measured=SAMPLES / "trial.csv", report=tmp_path / "api.json")
    assert _files(tmp_path / "api") == _files(tmp_path / "cli")
    command = json.loads((tmp_path / "cli.json").read_text())
    assert json.loads((tmp_path / "api.json").read_text()) == command == json.loads(json.dumps(done.report))
    assert done.summary() == [line.replace(str(tmp_path / "cli"), str(tmp_path / "api")) for line in lines]
    assert done.summary()[-3:] == _readme_output("hem")
    for plot in (done.plot_deviation, done.plot_paths, done.plot_trial):
        plot(tmp_path / f"{plot.__name__}.png")
        assert (tmp_path / f"{plot.__name__}.png").stat().st_size > 1000


def test_hem_without_a_trial_is_unverified_and_has_no_trial_plot(tmp_path):
    done = robopp.hem(SAMPLES / "door.csv", SAMPLES / "f.csv", robot="lrmate200ic", sheet={"thickness_mm": 0.8})
    assert done.output is None and done.fit is None
    assert done.report["compensation_verified"] is False
    assert done.report["sheet"]["thickness_mm"] == 0.8
    assert any(line.startswith("unverified compensation:") for line in done.summary())
    with pytest.raises(RobotppError, match="no trial"):
        done.plot_trial(tmp_path / "trial.png")


def test_calibrate_matches_the_command(tmp_path):
    (tmp_path / "cli").mkdir()
    (tmp_path / "api").mkdir()
    lines = _cli("calibrate", str(SAMPLES / "meas.csv"), "--robot", "mh80", "-o", str(tmp_path / "cli" / "k.toml"),
                 "--report", str(tmp_path / "cli" / "cal.json"), "--report-md", str(tmp_path / "cli" / "cal.md"))
    done = robopp.calibrate(SAMPLES / "meas.csv", robot="mh80", output=tmp_path / "api" / "k.toml",
                            report=tmp_path / "api" / "cal.json", report_md=tmp_path / "api" / "cal.md")
    cli_files, api_files = _files(tmp_path / "cli"), _files(tmp_path / "api")
    assert set(api_files) == set(cli_files) == {"k.toml", "cal.json", "cal.md", "cal_deflection.png", "cal_residual.png"}
    for name in ("k.toml", "cal.json", "cal.md"):
        assert api_files[name] == cli_files[name], name
    assert done.report == json.loads(cli_files["cal.json"])
    assert done.summary() + done.cautions() == lines
    assert done.report["effects_added"] == ["backlash"]
    assert [line.replace(str(SAMPLES / "meas.csv"), "samples/meas.csv") for line in done.summary()[:4]] \
        == _readme_output("calibrate")


def test_calibrate_report_says_whether_the_profile_was_written():
    done = robopp.calibrate(SAMPLES / "meas.csv")
    assert done.report["stiffness_written_Nm_per_rad"] is None
    identified = done.identified_profile()
    np.testing.assert_allclose(identified.stiffness, done.stiffness)
    assert identified.stiffness_source.startswith("robopp calibrate meas.csv: 3-D RMS")


def test_calibrate_refuses_the_rotation_noise_alone():
    with pytest.raises(RobotppError, match="translation noise too"):
        robopp.calibrate(SAMPLES / "meas.csv", noise_rot=1e-4)


def test_robot_from_a_mapping_in_another_cell():
    from robopp.robot.profile import profile_to_dict

    data = profile_to_dict(load_profile("mh80"))
    data["name"] = "mh80_cell_b"
    frame = np.eye(4)
    frame[:3, 3] = [1.3, 0.1, -0.1]
    profile = front.robot_profile(data, frame=frame)
    assert profile.name == "mh80_cell_b"
    np.testing.assert_allclose(profile.T_base_workpiece, frame)
    with pytest.raises(ProfileError, match="rigid transform"):
        front.robot_profile("mh80", tool=np.zeros((4, 4)))


def test_output_without_a_suffix_is_refused_before_any_work(tmp_path):
    with pytest.raises(RobotppError, match="no suffix"):
        robopp.convert(SAMPLES / "part.cls", robot="mh80", output=tmp_path / "part")
    assert not list(tmp_path.iterdir())


def test_import_robopp_loads_no_front_door_until_asked():
    code = ("import sys, robopp; before = [m in sys.modules for m in ('robopp.front', 'numpy')]; robopp.convert; "
            "print(*before, 'robopp.front' in sys.modules, 'robopp.hemming' in sys.modules, "
            "'robopp.stiffness' in sys.modules)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.split() == ["False", "False", "True", "False", "False"]
    with pytest.raises(AttributeError, match="no attribute 'nonesuch'"):
        robopp.nonesuch  # noqa: B018
