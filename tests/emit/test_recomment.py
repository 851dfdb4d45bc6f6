"""A new cycle time in the header renders again only the files that hold the comments
(:func:`robopp.emit.recommented`): the same files as a whole render of the new program."""

from __future__ import annotations

from dataclasses import replace

import pytest

from robopp.emit import get_emitter, recommented, render_unambiguous
from robopp.robot.profile import load_profile

pytestmark = pytest.mark.filterwarnings("ignore::robopp.errors.UnverifiedValueWarning",
                                        "ignore::robopp.errors.ClampWarning")

CASES = [("jbi", "mh80", {"cartesian": False}), ("jbi", "mh80", {"cartesian": True}),
         ("ls", "lrmate200ic", {"joints": False}), ("ls", "lrmate200ic", {"joints": True}),
         ("src", "kr120r2500pro", {"joints": False})]


def _programs(make_program, profile, first: str):
    before = make_program(profile, 30, seed=3, comments=(first, "cycle time 12.3 s", "OP_1"))
    return before, replace(before, comments=(first, "cycle time 12.4 s", "OP_1"))


@pytest.mark.parametrize("suffix, robot, options", CASES)
@pytest.mark.parametrize("max_points", [7, 30])
def test_recommented_files_are_a_whole_render_of_the_new_comments(make_program, suffix, robot, options, max_points):
    profile, emitter = load_profile(robot), get_emitter(suffix)
    before, after = _programs(make_program, profile, "robopp: door.cls")
    render = {"max_points": max_points, **options}
    files = render_unambiguous(emitter, before, profile, **render)
    again = recommented(emitter, files, after, profile, **render)
    whole = render_unambiguous(emitter, after, profile, **render)
    assert list(again) == list(whole) and again == whole
    assert again != files
    kept = [name for name in files if files[name] is again[name]]
    if max_points == 30:
        assert not kept                               # one program: rendered again
    else:
        assert len(kept) == len(files) - 1            # the parts kept, the main program rendered again


def test_a_new_first_comment_renders_the_fanuc_parts_again(make_program):
    """The parts' /ATTR COMMENT is the first comment: when it changes, every program is new."""
    profile, emitter = load_profile("lrmate200ic"), get_emitter("ls")
    before, _ = _programs(make_program, profile, "robopp: door.cls")
    after = replace(before, comments=("robopp: hood.cls", *before.comments[1:]))
    files = render_unambiguous(emitter, before, profile, max_points=7)
    again = recommented(emitter, files, after, profile, max_points=7)
    assert again == render_unambiguous(emitter, after, profile, max_points=7)
    assert all(again[name] != files[name] for name in files)
