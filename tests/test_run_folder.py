"""Runs that survive anything (issue 18), through the real command line: kills at random
moments, a second writer, symlinks, I/O errors, SIGTERM, damaged folders."""

import json
import os
import random
import resource
import signal
import subprocess
import sys
import time

import meshio
import numpy as np
import pytest

from tests.test_run import CHAIN, committed, scene_file
from tests.test_scenes import ROOT, hairsim

pytestmark = pytest.mark.slow  # runs the CLI: not in `make test-fast`


def start(*args, **kwargs):
    return subprocess.Popen([sys.executable, "-m", "hairsim", *map(str, args)], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kwargs)


def wait_for(predicate, timeout=300):
    deadline = time.time() + timeout
    while time.time() < deadline and not predicate():
        time.sleep(0.02)
    assert predicate(), "timed out"


def rows(out):
    return json.loads((out / "summary.json").read_text())["frames"]


def pvd_entries(out):
    import re

    return re.findall(r'timestep="([^"]+)"[^>]*file="([^"]+)"', (out / "sim.pvd").read_text())


def same_run(a, b, frames):
    """Bit-identical frames and checkpoint; the same rows (but wall times); every frame
    listed once in the summary and in the PVD with its own time."""
    for k in range(frames + 1):
        name = f"mesh/frame_{k:05d}.vtu"
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    with np.load(a / "checkpoint.npz") as ca, np.load(b / "checkpoint.npz") as cb:
        assert ca.files == cb.files and all(np.array_equal(ca[k], cb[k]) for k in ca.files)
    ra, rb = rows(a), rows(b)
    assert len(ra) == len(rb) == frames + 1
    strip = [{k: v for k, v in r.items() if k != "wall_s"} for r in ra]
    assert strip == [{k: v for k, v in r.items() if k != "wall_s"} for r in rb]
    assert pvd_entries(a) == pvd_entries(b) == [(f"{r['t']:.17g}", f"mesh/frame_{k:05d}.vtu")
                                                for k, r in enumerate(ra)]
    sa, sb = (json.loads((d / "summary.json").read_text()) for d in (a, b))
    assert sa["status"] == sb["status"] == "completed" and sa["files"] == sb["files"]


def test_twenty_random_kills_then_resume_end_bit_identical(tmp_path):
    frames = 60
    path = scene_file(tmp_path, frames=frames, dt=1e-6)
    full, cut = tmp_path / "full", tmp_path / "cut"
    assert hairsim("run", path, "--out", full, "--no-render", "--quiet").returncode == 0
    frame_s = float(np.median([r["wall_s"] for r in rows(full)[1:]]))
    rng = random.Random(18)
    proc = start("run", path, "--out", cut, "--no-render", "--quiet")
    kills = 0
    while kills < 20:
        wait_for(lambda: committed(cut) >= 1 or proc.poll() is not None)
        time.sleep(rng.uniform(0.0, 1.5 * frame_s))  # anywhere: inside a frame, a write, the commit
        if proc.poll() is not None:
            break  # finished before this kill
        os.kill(proc.pid, signal.SIGKILL)
        proc.communicate()
        kills += 1
        seen = committed(cut)
        proc = start("run", "--resume", cut, "--quiet")
        wait_for(lambda: committed(cut) > seen or proc.poll() is not None)  # progress between kills
    out, err = proc.communicate()
    assert proc.returncode == 0, err
    assert kills >= 10  # the run is long enough for most kills to land mid-run
    same_run(full, cut, frames)
    assert not [p for p in cut.rglob(".*.tmp")]  # no temporary file left behind


def test_a_second_run_into_the_same_folder_is_refused_at_once(tmp_path):
    path = scene_file(tmp_path, frames=40, dt=2e-6)
    out = tmp_path / "out"
    first = start("run", path, "--out", out, "--no-render", "--quiet")
    wait_for(lambda: (out / ".hairsim.lock").exists())
    for command in (["run", path, "--out", out, "--overwrite"], ["run", "--resume", out], ["render", out]):
        t0 = time.time()
        r = hairsim(*command, "--quiet") if command[0] == "run" else hairsim(*command)
        assert r.returncode == 2 and f"pid {first.pid}" in r.stderr, r.stderr
        assert time.time() - t0 < 60
    _, err = first.communicate()
    assert first.returncode == 0, err
    assert len(rows(out)) == 41


def test_symlinks_in_the_run_folder_are_refused(tmp_path):
    path = scene_file(tmp_path, frames=2)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (tmp_path / "linked").symlink_to(elsewhere)
    r = hairsim("run", path, "--out", tmp_path / "linked", "--quiet", "--no-render")
    assert r.returncode == 2 and "symlink" in r.stderr
    out = tmp_path / "out"
    assert hairsim("run", path, "--out", out, "--quiet", "--no-render").returncode == 0
    for sub in ("mesh", "frames"):
        target = elsewhere / sub
        target.mkdir()
        (target / "frame_00000.vtu").write_text("theirs")
        saved = out / f"{sub}.saved"
        if (out / sub).exists():
            (out / sub).rename(saved)
        (out / sub).symlink_to(target)
        for flags in (["--overwrite"], ["--resume"]):
            r = hairsim("run", *([path] if flags == ["--overwrite"] else []), *flags, "--out", out, "--quiet")
            assert r.returncode == 2 and "symlink" in r.stderr and len(r.stderr.strip().splitlines()) == 1
        assert [p.name for p in target.iterdir()] == ["frame_00000.vtu"]
        assert (target / "frame_00000.vtu").read_text() == "theirs"
        (out / sub).unlink()
        if saved.exists():
            saved.rename(out / sub)


def test_unusable_folders_exit_2_and_io_errors_during_the_run_exit_4(tmp_path):
    path = scene_file(tmp_path, frames=40)
    (tmp_path / "afile").write_text("")
    r = hairsim("run", path, "--out", tmp_path / "afile", "--quiet")
    assert r.returncode == 2 and "not a folder" in r.stderr and "Traceback" not in r.stderr
    out = tmp_path / "full"

    def small_files():  # every file may grow to 6 kB: the journal outgrows it mid-run
        resource.setrlimit(resource.RLIMIT_FSIZE, (6000, 6000))

    r = subprocess.run([sys.executable, "-m", "hairsim", "run", str(path), "--out", str(out), "--no-render",
                        "--quiet"], cwd=ROOT, capture_output=True, text=True, preexec_fn=small_files)
    assert r.returncode == 4, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "journal.jsonl" in lines[0] and "File too large" in lines[0]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "io_error" and "File too large" in summary["diagnosis"]
    assert 1 < len(summary["frames"]) < 41
    for k in range(len(summary["frames"])):  # the frames before the failure stay valid
        assert meshio.read(out / "mesh" / f"frame_{k:05d}.vtu").points.shape == (4, 3)
    r = hairsim("run", "--resume", out, "--quiet")  # room again: the run finishes
    assert r.returncode == 0, r.stderr
    assert len(rows(out)) == 41


def test_sigterm_is_an_interrupt_and_the_run_resumes(tmp_path):
    path = scene_file(tmp_path, frames=40, dt=2e-6)
    out = tmp_path / "out"
    proc = start("run", path, "--out", out, "--no-render", "--quiet")
    wait_for(lambda: committed(out) >= 3)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate()
    assert proc.returncode == 143 and "terminated" in err and "Traceback" not in err, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted"
    assert len(summary["frames"]) == committed(out)  # the summary claims exactly what exists
    assert all((out / "mesh" / f"frame_{k:05d}.vtu").exists() for k in range(len(summary["frames"])))
    proc = start("run", path, "--out", tmp_path / "int", "--no-render", "--quiet")
    wait_for(lambda: committed(tmp_path / "int") >= 3)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate()
    assert proc.returncode == 130 and "Traceback" not in err, err
    assert len(rows(tmp_path / "int")) == committed(tmp_path / "int")
    assert hairsim("run", "--resume", out, "--quiet").returncode == 0
    assert len(rows(out)) == 41


def test_an_interrupt_while_starting_gives_no_traceback(tmp_path):
    path = scene_file(tmp_path, frames=2)
    # from 0.5 s on: the interpreter's own start-up (site packages, before any hairsim code
    # runs) can take a few hundred ms on a loaded machine, and an interrupt there is Python's
    for delay in (0.5, 0.9, 1.4):
        proc = start("run", path, "--out", tmp_path / f"o{delay}", "--quiet", "--no-render")
        time.sleep(delay)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate()
        assert "Traceback" not in err and proc.returncode in (0, 130, -signal.SIGINT), err


def test_resume_keeps_the_original_flags(tmp_path):
    text = CHAIN.format(frames=30, dt=2e-6) + "\n[output]\nrender = true\nwidth = 64\nheight = 48\n"
    path = scene_file(tmp_path, text)
    out = tmp_path / "out"
    proc = start("run", path, "--out", out, "--no-render", "--quiet")
    wait_for(lambda: committed(out) >= 3)
    os.kill(proc.pid, signal.SIGKILL)
    proc.communicate()
    r = hairsim("run", "--resume", out, "--quiet")
    assert r.returncode == 0, r.stderr
    assert not (out / "frames").exists() and not list(out.glob("video.*"))  # still --no-render


def test_damaged_run_folders_are_refused_with_one_line(tmp_path):
    path = scene_file(tmp_path, frames=6)
    base = tmp_path / "base"
    assert hairsim("run", path, "--out", base, "--no-render", "--quiet").returncode == 0
    ck = (base / "checkpoint.npz").read_bytes()

    def damaged(name, harm, command=("run", "--resume"), message=""):
        out = tmp_path / name
        subprocess.run(["cp", "-a", str(base), str(out)], check=True)
        harm(out)
        r = hairsim(*command, out, "--quiet") if command[0] == "run" else hairsim(*command, out)
        lines = r.stderr.strip().splitlines()
        assert r.returncode == 2 and len(lines) == 1 and "Traceback" not in r.stderr, (name, r.stderr)
        assert message in lines[0], (name, lines[0])

    damaged("truncated", lambda o: (o / "checkpoint.npz").write_bytes(ck[: len(ck) // 2]), message="damaged")
    damaged("no_frame_below", lambda o: (o / "mesh" / "frame_00002.vtu").unlink(), message="frame_00002.vtu")
    damaged("edited_frame", lambda o: (o / "mesh" / "frame_00003.vtu").write_bytes(b"x" * 10), message="changed")

    def renumber(o):  # the checkpoint says frame 2, its state is frame 6's
        with np.load(o / "checkpoint.npz") as c:
            arrays = {k: c[k] for k in c.files}
        arrays["frame"] = np.array(2)
        np.savez(o / "checkpoint.npz", **arrays)

    damaged("renumbered", renumber, message="checkpoint")

    def moved(o):  # a changed state: the checkpoint's seal no longer matches
        with np.load(o / "checkpoint.npz") as c:
            arrays = {k: c[k] for k in c.files}
        arrays["x"] = arrays["x"] + 1.0
        np.savez(o / "checkpoint.npz", **arrays)

    damaged("moved", moved, message="changed")

    def retimed(o):  # a journal row edited to another time
        lines = (o / "journal.jsonl").read_text().splitlines(keepends=True)
        lines[3] = lines[3].replace('"t":', '"t":-1,"was":', 1)
        (o / "journal.jsonl").write_text("".join(lines))

    damaged("retimed", retimed, message="line 4")
    damaged("no_journal", lambda o: (o / "journal.jsonl").unlink(), message="nothing to resume")
    damaged("garbage_vtu", lambda o: (o / "mesh" / "frame_00004.vtu").write_text("<VTKFile garbage"),
            command=("render",), message="frame_00004.vtu")
    damaged("summary_keys", lambda o: (o / "summary.json").write_text('{"files": []}'), command=("render",),
            message="summary.json")


def test_overwrite_survives_a_malformed_summary_and_clears_stale_temporaries(tmp_path):
    path = scene_file(tmp_path, frames=2)
    out = tmp_path / "out"
    assert hairsim("run", path, "--out", out, "--no-render", "--quiet").returncode == 0
    (out / "summary.json").write_text(json.dumps({"files": [1, {"a": 2}, "../../escape", "/etc/passwd"]}))
    (out / ".checkpoint.npz.x1y2.tmp").write_text("left by a kill")
    (out / "mine.txt").write_text("mine")
    r = hairsim("run", path, "--out", out, "--no-render", "--quiet", "--overwrite")
    assert r.returncode == 0, r.stderr
    assert (out / "mine.txt").read_text() == "mine" and not list(out.glob(".*.tmp"))
    assert len(rows(out)) == 3


def test_an_internal_error_is_one_line_and_a_log(tmp_path, monkeypatch, capsys):
    from hairsim import cli, runner

    def broken(*args, **kwargs):
        raise RuntimeError("a bug")

    monkeypatch.setattr(runner, "run", broken)
    out = tmp_path / "out"
    out.mkdir()
    code = cli.main(["run", str(scene_file(tmp_path, frames=2)), "--out", str(out), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1 and len(err) == 1 and "internal error: RuntimeError: a bug" in err[0]
    log = out / "hairsim-error.log"
    assert str(log) in err[0] and "Traceback" in log.read_text() and "a bug" in log.read_text()


@pytest.mark.parametrize("integrator", ["implicit_euler", "baraff_witkin", "selle"])
def test_implicit_solvers_resume_bit_identically_from_a_checkpoint(tmp_path, integrator):
    """The Newton and CG solves start from the last step's solution: the checkpoint
    carries it, so a restored run continues exactly (it differed by 1e-13 without)."""
    from hairsim.scene import build

    text = CHAIN.format(frames=6, dt=1e-3).replace('"symplectic_euler"', f'"{integrator}"')
    path = scene_file(tmp_path, text)
    straight = build(path)
    for _ in range(6):
        straight.system.advance(1 / 30, straight.dt, straight.integrator)
    first = build(path)
    for _ in range(3):
        first.system.advance(1 / 30, first.dt, first.integrator)
    saved = {k: np.array(v) for k, v in first.system.save().items()}
    resumed = build(path)
    resumed.system.restore(saved)
    for _ in range(3):
        resumed.system.advance(1 / 30, resumed.dt, resumed.integrator)
    assert np.array_equal(resumed.system.state.x, straight.system.state.x)
    assert np.array_equal(resumed.system.state.v, straight.system.state.v)


def test_a_run_killed_before_its_first_checkpoint_starts_again_on_resume(tmp_path):
    path = scene_file(tmp_path, frames=6)
    base = tmp_path / "base"
    assert hairsim("run", path, "--out", base, "--no-render", "--quiet").returncode == 0
    for name, harm in (("header_only", lambda o: (o / "journal.jsonl").write_text(
                            (o / "journal.jsonl").read_text().splitlines(keepends=True)[0])),
                       ("no_checkpoint", lambda o: (o / "checkpoint.npz").unlink())):
        out = tmp_path / name
        subprocess.run(["cp", "-a", str(base), str(out)], check=True)
        harm(out)
        r = hairsim("run", "--resume", out, "--quiet")
        assert r.returncode == 0, (name, r.stderr)
        same_run(base, out, 6)


def test_resume_refuses_new_options(tmp_path):
    path = scene_file(tmp_path, frames=2)
    out = tmp_path / "out"
    assert hairsim("run", path, "--out", out, "--no-render", "--quiet").returncode == 0
    for extra in (["--set", "simulation.drag=0.5"], ["--frames", "5"]):
        r = hairsim("run", "--resume", out, *extra, "--quiet")
        assert r.returncode == 2 and "--resume" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    r = hairsim("run", path, "--resume", "--out", out, "--quiet")
    assert r.returncode == 2 and "SCENE" in r.stderr


def test_a_full_disk_is_exit_4_and_the_summary_says_io_error(tmp_path):
    disk = tmp_path / "disk"
    disk.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=120k", "tmpfs", str(disk)],
                      capture_output=True).returncode != 0:
        pytest.skip("cannot mount a small tmpfs here (needs root)")
    try:
        path = scene_file(tmp_path, frames=200)
        out = disk / "run"
        r = hairsim("run", path, "--out", out, "--no-render", "--quiet")
        assert r.returncode == 4, r.stderr
        assert len(r.stderr.strip().splitlines()) == 1 and "No space left" in r.stderr
        summary = json.loads((out / "summary.json").read_text())
        assert summary["status"] == "io_error" and "No space left" in summary["diagnosis"]
        for k in range(len(summary["frames"])):  # every frame the summary lists is there and readable
            assert meshio.read(out / "mesh" / f"frame_{k:05d}.vtu").points.shape == (4, 3)
    finally:
        subprocess.run(["umount", str(disk)], capture_output=True)


def test_render_lists_its_files_and_renders_only_the_frames_the_run_wrote(tmp_path):
    out = tmp_path / "out"
    assert hairsim("run", scene_file(tmp_path, frames=4), "--out", out, "--no-render", "--quiet").returncode == 0
    (out / ".frames.x.tmp").write_text("left by a kill")
    r = hairsim("render", out, "--video", "gif", "--set", "output.width=64", "--set", "output.height=48")
    assert r.returncode == 0, r.stderr
    files = json.loads((out / "summary.json").read_text())["files"]
    assert {"video.gif", "frames/frame_00004.png"} <= set(files) and not (out / ".frames.x.tmp").exists()
    (out / "mesh" / "frame_00004.vtu").write_bytes((out / "mesh" / "frame_00001.vtu").read_bytes())
    r = hairsim("render", out)
    assert r.returncode == 2 and "frame_00004.vtu" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    (out / "mesh" / "frame_00004.vtu").unlink()
    pvd = (out / "sim.pvd").read_text().replace('file="mesh/frame_00004.vtu"', 'file="/etc/hostname"')
    (out / "sim.pvd").write_text(pvd)
    (out / "journal.jsonl").unlink()
    r = hairsim("render", out)
    assert r.returncode == 2 and "outside the run folder" in r.stderr
