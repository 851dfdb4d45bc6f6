"""Atomic writes (all files or none, usual permissions, orphans of killed runs cleared) and the CSV table reader."""

import os
import stat
import subprocess
import sys

import numpy as np
import pytest

from robopp.errors import DataError, IgnoredRecordWarning
from robopp.fileio import read_data_text, read_table, write_files_atomic, write_text_atomic


def test_writes_with_newline_and_usual_permissions(tmp_path):
    target = tmp_path / "A.JBI"
    write_text_atomic(target, "NOP\nEND\n", newline="\r\n")
    assert target.read_bytes() == b"NOP\r\nEND\r\n"
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(target.stat().st_mode) == 0o666 & ~umask
    assert [p.name for p in tmp_path.iterdir()] == ["A.JBI"]


def test_files_are_synced_to_the_disk_before_they_are_renamed_into_place(tmp_path, monkeypatch):
    synced = []
    monkeypatch.setattr(os, "fsync", synced.append)
    files = {tmp_path / "A.JBI": "a\n", tmp_path / "B.JBI": "b\n"}
    write_files_atomic(files)
    assert len(synced) == 2 and (tmp_path / "B.JBI").read_text() == "b\n"


def test_the_check_of_a_rendered_program_syncs_nothing(samples_dir, monkeypatch):
    from robopp.pipeline import convert_source
    from robopp.robot.profile import load_profile

    synced = []
    monkeypatch.setattr(os, "fsync", synced.append)
    square = "G21 G90 G17\nG0 X0 Y0 Z50\nG1 Z0 F600\nG1 X50 Y0\nG1 X50 Y50\nG0 Z50\nM30\n"
    convert_source(square, load_profile("lrmate200ic"), source="square.nc", name="SQUARE", suffix=".LS")
    assert synced == []


def test_a_failure_writes_none_of_the_files(tmp_path):
    with pytest.raises(UnicodeEncodeError):
        write_files_atomic({tmp_path / "A.LS": "ok\n", tmp_path / "B.LS": "γ\n"})
    assert list(tmp_path.iterdir()) == []


def test_orphans_of_dead_writers_are_removed_and_live_ones_kept(tmp_path):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)
    orphan = tmp_path / f".A.JBI.{dead.stdout.strip()}.x1.tmp"
    live = tmp_path / f".A.JBI.{os.getpid()}.x2.tmp"
    orphan.write_text("half")
    live.write_text("being written")
    write_text_atomic(tmp_path / "A.JBI", "END\n")
    assert not orphan.exists() and live.exists()



# ------------------------------------------------------------------------- CSV data tables

QS = tuple(f"q{i}" for i in range(1, 7))


def _read(text, **kw):
    kw = {"required": ("s", "fn"), "optional": ("ft",) + QS, "groups": (QS,), "choices": {"set": ("fit", "verify")},
          "what": "force file", **kw}
    return read_table(text, "t.csv", **kw)


def test_a_table_reads_named_columns_in_any_order_with_their_lines():
    table = _read("# a comment\n\nFN, S ,set\n# between rows\n200,0,Fit\n250,1.5,verify\n")
    assert set(table.columns) == {"s", "fn"}
    np.testing.assert_array_equal(table.columns["s"], [0, 1.5])
    np.testing.assert_array_equal(table.columns["fn"], [200, 250])
    assert table.text == {"set": ["fit", "verify"]}
    assert table.line.tolist() == [5, 6]


@pytest.mark.parametrize("text, line, column, words", [
    ("", None, None, "no header row (a force file needs columns s,fn)"),
    ("s,fn,s\n1,2,3\n", 1, "s", "column appears more than once"),
    ("s,ft\n1,2\n", 1, "fn", "required column missing (a force file needs s,fn; optional q1..q6, ft, set)"),
    ("ft\n1\n", 1, "s", "required columns missing: s, fn"),
    ("s,fn,q1,q2\n1,2,3,4\n", 1, "q3",
     "column group q1..q6 is incomplete (all of it or none; the header has only q1,q2)"),
    ("s,fn\n# nothing\n", 1, None, "no data rows after the header"),
    ("s,fn\n1,2,3\n", 2, None, "3 fields, the header has 2"),
    ("s,fn\n1\n", 2, None, "1 fields, the header has 2"),
    ("s,fn\n1,abc\n", 2, "fn", "'abc' is not a number"),
    ("s,fn\n1, \n", 2, "fn", "no value where a number was expected"),
    ("s,fn\n0,1\ninf,2\n", 3, "s", "'inf' is not a finite number"),
    ("s,fn,set\n1,2,train\n", 2, "set", "'train' is not 'fit' or 'verify'"),
])
def test_a_bad_table_is_refused_with_file_line_column_and_what_was_expected(text, line, column, words):
    with pytest.raises(DataError) as info:
        _read(text)
    error = info.value
    assert words in str(error), str(error)
    assert (error.source, error.line, error.column) == ("t.csv", line, column)
    assert str(error).startswith("t.csv" + (f":{line}" if line else "") + ":")


def test_unused_columns_are_ignored_with_a_warning_naming_the_header_line():
    with pytest.warns(IgnoredRecordWarning, match=r"t\.csv:2: ignoring column\(s\) colour, who"):
        table = _read("# x\ns,fn,colour,who\n1,2,red,me\n")
    assert set(table.columns) == {"s", "fn"}


def test_the_needs_text_names_units(tmp_path):
    with pytest.raises(DataError, match=r"needs s \[mm\], fn \[N\]"):
        _read("ft\n1\n", needs="s [mm], fn [N]")


def test_a_data_file_is_read_as_utf8_without_its_byte_order_mark(tmp_path):
    path = tmp_path / "f.csv"
    path.write_bytes(b"\xef\xbb\xbfs,fn\n0,1\n")
    assert read_data_text(path) == ("s,fn\n0,1\n", str(path))
    with pytest.raises(DataError, match="cannot read the file"):
        read_data_text(tmp_path / "missing.csv")


def test_orphans_of_every_file_of_a_write_are_removed_and_others_kept(tmp_path):
    """One write of several files clears the orphans of each (one listing of the folder) and keeps
    temporaries of other files, and of a name the target's only begins."""
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True).stdout.strip()
    orphans = [tmp_path / f".{name}.{dead}.k_{i}.tmp" for i, name in enumerate(["MAIN.JBI", "MAIN1.JBI"])]
    kept = [tmp_path / f".OTHER.JBI.{dead}.q1.tmp", tmp_path / f".MAIN.JBI.X.{dead}.q2.tmp"]
    for path in orphans + kept:
        path.write_text("half")
    write_files_atomic({tmp_path / "MAIN.JBI": "END\n", tmp_path / "MAIN1.JBI": "END\n"})
    assert not any(p.exists() for p in orphans) and all(p.exists() for p in kept)
