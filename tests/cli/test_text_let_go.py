"""A conversion lets go of the toolpath's text once it is read (issue 17: a 1M-point file is ~60 MB
of text): by the time the poses are chosen no one holds it, from the command line, the CAM hook, the
library's front door and the batch."""

from __future__ import annotations

from pathlib import Path

import pytest
from click.testing import CliRunner

import robopp
import robopp.pipeline as pipeline
from robopp.batch import BatchItem, BatchJob, convert_job
from robopp.cli import main


class _Text(str):
    """A toolpath text that records when it is freed."""

    freed: list = []

    def __del__(self):
        _Text.freed.append(len(self))


@pytest.fixture
def watched(monkeypatch):
    """Every .cls file reads as a :class:`_Text`; returns, per start of the poses stage, whether
    the text read was freed by then."""
    read_text = Path.read_text

    def reading(self, *args, **kwargs):
        text = read_text(self, *args, **kwargs)
        return _Text(text) if self.suffix.lower() == ".cls" else text

    monkeypatch.setattr(Path, "read_text", reading)
    monkeypatch.setattr(_Text, "freed", [])
    plan_motion, at_poses = pipeline.plan_motion, []

    def planning(*args, **kwargs):
        at_poses.append(bool(_Text.freed))
        return plan_motion(*args, **kwargs)

    monkeypatch.setattr(pipeline, "plan_motion", planning)
    return at_poses


@pytest.mark.filterwarnings("ignore")
@pytest.mark.parametrize("how", ["convert", "post", "front", "batch"])
def test_the_text_is_let_go_before_the_poses_are_chosen(how, watched, samples_dir, tmp_path):
    cls = samples_dir / "part.cls"
    if how == "front":
        robopp.convert(cls, robot="mh80", output=tmp_path / "part.jbi")
    elif how == "batch":
        item = BatchItem(cls, "part.cls", "PART", tmp_path / "PART.JBI")
        job = BatchJob(item, "mh80", None, None, pipeline.ConvertOptions(), ".JBI")
        assert convert_job(job).status == "ok"
    else:
        args = {"convert": ["convert", str(cls), "--robot", "mh80", "-o", str(tmp_path / "part.jbi")],
                "post": ["post", str(cls), "--robot", "mh80", "-o", str(tmp_path / "part.jbi")]}[how]
        result = CliRunner().invoke(main, args, catch_exceptions=False)
        assert result.exit_code == 0, result.output
    assert watched == [True]
