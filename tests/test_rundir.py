"""The run folder and its journal, without simulating: one writer, no writes outside the
folder, the umask honoured, and a journal that survives a torn write."""

import json
import os
import subprocess
import sys

import pytest

from hairsim.errors import OutputError, SceneError
from hairsim.journal import JOURNAL, Journal
from hairsim.rundir import LOCK, RunFolder


def test_a_second_writer_is_refused_with_the_holders_pid(tmp_path):
    with RunFolder.open(tmp_path / "run"):
        with pytest.raises(SceneError, match=f"pid {os.getpid()}"):
            RunFolder.open(tmp_path / "run")
        # another process is refused as well (flock is per open file, not per process)
        code = (f"from hairsim.rundir import RunFolder\nfrom hairsim.errors import SceneError\n"
                f"try:\n    RunFolder.open({str(tmp_path / 'run')!r})\nexcept SceneError as e:\n    print(e)\n")
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True).stdout
        assert f"pid {os.getpid()}" in out
    with RunFolder.open(tmp_path / "run") as folder:  # released on close
        assert folder.is_empty()  # the lock file does not count


def test_symlinks_are_refused_and_never_followed(tmp_path):
    outside = tmp_path / "outside"
    outside.mkdir()
    (tmp_path / "link").symlink_to(outside)
    with pytest.raises(SceneError, match="symlink"):
        RunFolder.open(tmp_path / "link")
    run = tmp_path / "run"
    run.mkdir()
    (run / "mesh").symlink_to(outside)
    with pytest.raises(SceneError, match="symlink"):
        RunFolder.open(run)
    (run / "mesh").unlink()
    with RunFolder.open(run) as folder:
        (run / "frames").symlink_to(outside)  # appears after the checks
        with pytest.raises(OutputError, match="symlink"):
            folder.write("frames/frame_00000.png", b"x")
        (outside / "target").write_text("theirs")
        (run / "summary.json").symlink_to(outside / "target")
        folder.write("summary.json", b"{}")  # replaces the link, not the file it names
        assert folder.read("summary.json") == b"{}" and (outside / "target").read_text() == "theirs"
        with pytest.raises(OutputError):
            folder.write("../escape", b"x")
    assert sorted(p.name for p in outside.iterdir()) == ["target"]


def test_a_path_that_is_a_file_is_refused(tmp_path):
    (tmp_path / "f").write_text("")
    with pytest.raises(SceneError, match="not a folder"):
        RunFolder.open(tmp_path / "f")
    with pytest.raises(SceneError, match="no such run folder"):
        RunFolder.open(tmp_path / "missing", create=False)


@pytest.mark.parametrize("mask, mode", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_files_honour_the_umask(tmp_path, mask, mode):
    old = os.umask(mask)
    try:
        with RunFolder.open(tmp_path / "run") as folder:
            folder.write("mesh/a.vtu", b"x")
            folder.append(JOURNAL, b"{}\n")
    finally:
        os.umask(old)
    for rel in ("mesh/a.vtu", JOURNAL):
        assert (tmp_path / "run" / rel).stat().st_mode & 0o777 == mode


def test_stale_temporary_files_are_removed(tmp_path):
    run = tmp_path / "run"
    (run / "mesh").mkdir(parents=True)
    for rel in (".checkpoint.npz.abc123.tmp", "mesh/.frame_00003.vtu.99.0.tmp", "keep.tmp", "notes.txt"):
        (run / rel).write_text("x")
    with RunFolder.open(run) as folder:
        assert sorted(folder.remove_stale_temps()) == [".checkpoint.npz.abc123.tmp", "mesh/.frame_00003.vtu.99.0.tmp"]
    assert sorted(p.name for p in run.rglob("*") if p.is_file()) == sorted([LOCK, "keep.tmp", "notes.txt"])


def row(t):
    return {"t": t, "kinetic": 1.0, "potential": -1.0, "max_speed": 0.5, "max_strain": 0.0, "substeps": 10,
            "wall_s": 0.01, "solver_iterations": None}


def _journal(folder, frames):
    journal = Journal.start(folder, {"scene": "s.toml"})
    for k in range(frames):
        data = f"frame {k}".encode()
        folder.write(f"mesh/f{k}.vtu", data)
        journal.commit(k, row(k / 30), {f"mesh/f{k}.vtu": data})
    return journal


def test_journal_round_trip_torn_tail_and_rewind(tmp_path):
    with RunFolder.open(tmp_path / "run") as folder:
        _journal(folder, 5)
        whole = (tmp_path / "run" / JOURNAL).read_bytes()
        folder.append(JOURNAL, b'{"frame": 5, "row": {"t": 0.1')  # a kill inside the append
        back = Journal.read(folder)
        assert [r["t"] for r in back.rows] == [k / 30 for k in range(5)]
        assert back.header == {"scene": "s.toml"} and back.files() == {f"mesh/f{k}.vtu" for k in range(5)}
        back.verify()
        back.rewind(3)  # the checkpoint's frame: later lines and the torn tail go
        assert (tmp_path / "run" / JOURNAL).read_bytes() == whole[: len(whole) - len(whole.split(b"\n")[-2]) - 1]
        again = Journal.read(folder)
        assert len(again.rows) == 4
        again.commit(4, row(4 / 30), {})  # appending continues after the rewind
        assert len(Journal.read(folder).rows) == 5


def test_journal_verification_finds_changed_and_missing_frames(tmp_path):
    with RunFolder.open(tmp_path / "run") as folder:
        _journal(folder, 4)
        (tmp_path / "run" / "mesh" / "f2.vtu").write_bytes(b"frame X")  # same size, other bytes
        with pytest.raises(SceneError, match="f2.vtu.*changed"):
            Journal.read(folder).verify()
        (tmp_path / "run" / "mesh" / "f2.vtu").unlink()
        with pytest.raises(SceneError, match="f2.vtu.*missing"):
            Journal.read(folder).verify()


def _line(frame, **change):
    return json.dumps({"frame": frame, "row": {**row(frame / 30), **change}, "files": {}}).encode() + b"\n"


HEADER = b'{"header": {"scene": "s"}}\n'


@pytest.mark.parametrize("text, message", [
    (b"", "no header"),
    (HEADER + b'{"frame": 1, "row": {}, "files": {}}\n', "line 2"),
    (HEADER + b"not json\n", "line 2"),
    (HEADER + _line(0, t=-1.0), "line 2"),  # a time before the start
    (HEADER + _line(0) + _line(1, t=0.0), "line 3"),  # time not after the previous frame's
    (HEADER + _line(0, substeps="many"), "line 2"),
    (HEADER + _line(0, kinetic=float("inf")).replace(b"Infinity", b"1e999"), "line 2"),
    (HEADER + _line(0).replace(b'"frame": 0', b'"frame": true'), "line 2"),
    (HEADER + _line(0).replace(b'"files": {}', b'"files": {"../../x": [1, "ab"]}'), "line 2"),
    (HEADER + _line(0).replace(b'"files": {}', b'"files": {"/etc/passwd": [1, "ab"]}'), "line 2"),
])
def test_a_damaged_journal_is_refused(tmp_path, text, message):
    with RunFolder.open(tmp_path / "run") as folder:
        folder.write(JOURNAL, text)
        with pytest.raises(SceneError, match=message):
            Journal.read(folder)


def test_a_journal_with_only_its_header_has_no_frames(tmp_path):
    with RunFolder.open(tmp_path / "run") as folder:
        folder.write(JOURNAL, HEADER)
        assert Journal.read(folder).rows == []


def test_the_lock_and_hard_links_are_never_written_through(tmp_path):
    outside = tmp_path / "outside"
    outside.write_text("theirs")
    run = tmp_path / "run"
    run.mkdir()
    os.link(outside, run / LOCK)
    with pytest.raises(SceneError, match="hard link"):
        RunFolder.open(run)
    (run / LOCK).unlink()
    with RunFolder.open(run) as folder:
        folder.remove(LOCK)  # never removed: the lock is what keeps a second writer out
        assert (run / LOCK).exists()
        os.link(outside, run / JOURNAL)
        with pytest.raises(OutputError, match="hard link"):
            folder.append(JOURNAL, b"x")
        folder.write(JOURNAL, b"mine")  # replaces the link, not the file it shares
    assert outside.read_text() == "theirs"


def test_journal_lines_are_plain_json(tmp_path):
    with RunFolder.open(tmp_path / "run") as folder:
        _journal(folder, 2)
    lines = (tmp_path / "run" / JOURNAL).read_text().splitlines()
    assert json.loads(lines[0]) == {"header": {"scene": "s.toml"}}
    assert json.loads(lines[2])["files"]["mesh/f1.vtu"][0] == len(b"frame 1")
