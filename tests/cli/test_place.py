"""``robopp place`` and ``--frame auto`` on convert, post and batch."""

from __future__ import annotations

import json

import numpy as np
from click.testing import CliRunner

from robopp.cli import main


def run(args, input=None):
    return CliRunner().invoke(main, [str(a) for a in args], input=input)


def far_part(path, offset_mm=700.0):
    """A small CLS contour programmed ``offset_mm`` from its workpiece origin (out of the LR Mate's default cell)."""
    lines = ["TOOL PATH/CONTOUR,TOOL,EM6", "RAPID", f"GOTO/{offset_mm + 30:.4f},0.0000,5.0000,0.0,0.0,1.0",
             "FEDRAT/MMPM,600.0000"]
    for t in np.linspace(0, 2 * np.pi, 90):
        lines.append(f"GOTO/{offset_mm + 30 * np.cos(t):.4f},{20 * np.sin(t):.4f},-2.0000,0.0,0.0,1.0")
    lines.append("END-OF-PATH")
    path.write_text("\n".join(lines) + "\n")
    return path


def test_frame_auto_converts_a_far_part_and_check_passes_with_the_printed_frame(tmp_path):
    part = far_part(tmp_path / "far.cls")
    refused = run(["convert", part, "--robot", "lrmate200ic", "-o", tmp_path / "x.ls"])
    assert refused.exit_code == 2
    assert "beyond the reach of lrmate200ic" in refused.output and "robopp place far.cls" in refused.output
    report = tmp_path / "far.json"
    (tmp_path / "auto").mkdir()
    result = run(["convert", part, "--robot", "lrmate200ic", "--frame", "auto", "-o", tmp_path / "auto" / "far.ls",
                  "--report", report])
    assert result.exit_code == 0, result.output
    r = json.loads(report.read_text())
    assert r["placement"]["candidates"][0]["frame"] == [round(v, 3) for v in r["frame"]]
    # the frame printed is the frame planned, to the bit: the controller's user frame typed from it,
    # `robopp check` and a conversion given it all see the same cell
    frame = result.output.split("placed at --frame ")[1].split()[0]
    check = run(["check", tmp_path / "auto" / "FAR.LS", "--against", part, "--robot", "lrmate200ic",
                 "--frame", frame, "--position-tol", "0.001"])
    assert check.exit_code == 0, check.output
    (tmp_path / "given").mkdir()
    given = run(["convert", part, "--robot", "lrmate200ic", "--frame", frame, "-o", tmp_path / "given" / "far.ls"])
    assert given.exit_code == 0, given.output
    assert (tmp_path / "given" / "FAR.LS").read_text() == (tmp_path / "auto" / "FAR.LS").read_text()


def test_frame_auto_is_not_less_stiff_than_the_default_cell(tmp_path, samples_dir):
    part = samples_dir / "part.cls"
    own, auto = tmp_path / "own.json", tmp_path / "auto.json"
    assert run(["convert", part, "--robot", "lrmate200ic", "-o", tmp_path / "a.ls", "--report", own]).exit_code == 0
    assert run(["convert", part, "--robot", "lrmate200ic", "-o", tmp_path / "b.ls", "--report", auto,
                "--frame", "auto"]).exit_code == 0
    h_own = json.loads(own.read_text())["feed_stiffness_mean_N_per_mm"]
    h_auto = json.loads(auto.read_text())["feed_stiffness_mean_N_per_mm"]
    assert h_auto >= h_own * (1 - 1e-9)


def test_place_prints_a_frame_that_converts_and_draws_its_plot(tmp_path, samples_dir):
    part = samples_dir / "part.cls"
    result = run(["place", part, "--robot", "lrmate200ic", "--plot", tmp_path / "region.png",
                  "--report", tmp_path / "place.json"])
    assert result.exit_code == 0, result.output
    first = result.stdout.splitlines()[0]
    assert first.startswith("--frame ")
    assert "reach margin [mm]" in result.stdout and "cycle [s]" in result.stdout
    assert (tmp_path / "region.png").stat().st_size > 0
    frame = first.split()[1]
    assert json.loads((tmp_path / "place.json").read_text())["candidates"]
    converted = run(["convert", part, "--robot", "lrmate200ic", "--frame", frame, "-o", tmp_path / "p.ls"])
    assert converted.exit_code == 0, converted.output


def test_convert_reports_the_objective_against_fixed_gamma(tmp_path, samples_dir):
    report = tmp_path / "r.json"
    result = run(["convert", samples_dir / "part.cls", "--robot", "mh80", "-o", tmp_path / "p.jbi",
                  "--objective", "stiffness-min", "--report", report])
    assert result.exit_code == 0, result.output
    r = json.loads(report.read_text())
    assert r["objective"] == "stiffness-min"
    fixed = r["fixed_gamma"]
    assert fixed["gamma_deg"] == 0.0 and fixed["feed_stiffness_min_N_per_mm"] is not None
    assert r["feed_stiffness_min_N_per_mm"] >= fixed["feed_stiffness_min_N_per_mm"] - 1e-9
    assert "mean/min H" in result.output and "(fixed γ = 0°:" in result.output
    assert len(r["frame"]) == 6 and len(r["tool"]) == 6


def test_frame_auto_on_post_and_batch(tmp_path, samples_dir):
    part = far_part(tmp_path / "in" / "far.cls" if (tmp_path / "in").mkdir() is None else None)
    post = run(["post", part, "--robot", "lrmate200ic", "--frame", "auto", "-o", tmp_path / "post.ls",
                "--report", tmp_path / "post.json"])
    assert post.exit_code == 0, post.output
    report = json.loads((tmp_path / "post.json").read_text())
    assert "placement" in report
    # the CAM hook says where it put the part (the cell's user frame to set), as convert does
    assert f"far.cls: placed at --frame {','.join(f'{v:.1f}' for v in report['frame'])}".replace("-0.0", "0.0") \
        in post.stderr
    batch = run(["batch", tmp_path / "in", "-o", tmp_path / "out", "--robot", "lrmate200ic", "--frame", "auto",
                 "--jobs", "1"])
    assert batch.exit_code == 0, batch.output
    assert (tmp_path / "out" / "FAR.LS").exists()


def test_frame_auto_is_refused_where_it_means_nothing(tmp_path, samples_dir):
    result = run(["check", tmp_path / "none.ls", "--against", samples_dir / "part.cls", "--frame", "auto"])
    assert result.exit_code == 2
