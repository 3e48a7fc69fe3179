"""The scene runner's contract: outputs, rendering, bad input, divergence, resume."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import meshio
import numpy as np
import pytest

from tests.test_scenes import ROOT, hairsim

pytestmark = pytest.mark.slow  # runs the CLI or whole scenes: not in `make test-fast`

CHAIN = """
[simulation]
frames = {frames}
fps = 30
dt = {dt}
integrator = "symplectic_euler"
drag = 0.02

[[object]]
kind = "particles"
points = [[0, 0, 0], [0.1, 0, 0], [0.2, 0, 0], [0.3, 0, 0]]
springs = [[0, 1], [1, 2], [2, 3]]
ks = 300.0
kd = 0.2
mass = 0.02
nail = [0]

[[collider]]
kind = "plane"
point = [0, 0, -0.5]
"""


def scene_file(tmp_path, text=None, name="s.toml", frames=10, dt=1e-4):
    p = tmp_path / name
    p.write_text(CHAIN.format(frames=frames, dt=dt) if text is None else text)
    return p


def test_outputs_read_back_and_match_the_state(tmp_path):
    from hairsim.runner import RunOptions, run

    result = run(scene_file(tmp_path, frames=6), RunOptions(tmp_path / "out", render=False))
    assert result.status == "completed"
    out = tmp_path / "out"
    pvd = (out / "sim.pvd").read_text()
    assert pvd.count('part="0"') == pvd.count('part="1"') == 7 and 'file="mesh/frame_00006.vtu"' in pvd
    last = meshio.read(out / "mesh" / "frame_00006.vtu")
    # the written positions are the state after 6 frames: rerun in memory and compare
    from hairsim.scene import build

    scene = build(tmp_path / "s.toml")
    for _ in range(6):
        scene.system.advance(1 / 30, scene.dt, scene.integrator)
    np.testing.assert_array_equal(last.points, scene.system.state.x)
    np.testing.assert_array_equal(last.point_data["velocity"], scene.system.state.v)
    assert last.point_data["object_id"].tolist() == [0, 0, 0, 0]
    summary = json.loads((out / "summary.json").read_text())
    for key in ("scene", "scene_sha256", "hairsim", "numba", "numpy", "integrator", "dt", "frames", "totals",
                "status", "files"):
        assert key in summary
    entry = summary["frames"][-1]
    assert set(entry) >= {"t", "kinetic", "potential", "max_speed", "max_strain", "substeps", "cg_iterations",
                          "wall_s"}
    assert entry["substeps"] == 334 and entry["t"] == pytest.approx(0.2)


def test_rendered_frames_and_video(tmp_path):
    import imageio.v3 as iio

    out = tmp_path / "out"
    text = (ROOT / "scenes" / "demo.toml").read_text().replace("width = 800", "width = 320").replace(
        "height = 600", "height = 240")
    r = hairsim("run", scene_file(tmp_path, text), "--out", out, "--frames", 3, "--quiet")
    assert r.returncode == 0, r.stderr
    pngs = sorted((out / "frames").glob("frame_*.png"))
    assert len(pngs) == 4
    first, last = iio.imread(pngs[0]), iio.imread(pngs[-1])
    assert first.shape == (240, 320, 3)
    background = first[0, 0]
    covered = np.any(np.abs(first.astype(int) - background) > 30, axis=2).mean()
    assert covered > 0.05  # the cloth, ball and floor cover a real share of the picture
    assert np.abs(first.astype(int) - last.astype(int)).max() > 30  # and it moves
    # decode the whole video back with imageio, in a child process: imageio-ffmpeg's reader
    # leaves ffmpeg's stdin pipe to the garbage collector (a ResourceWarning here)
    probe = ("import imageio.v2 as im, sys, json; r = im.get_reader(sys.argv[1]); "
             "f = [a.shape for a in r]; print(json.dumps([len(f), list(f[0])]))")
    r = subprocess.run([sys.executable, "-c", probe, str(out / "video.mp4")], capture_output=True, text=True,
                       timeout=120)
    assert json.loads(r.stdout) == [4, [240, 320, 3]], r.stderr


@pytest.mark.parametrize("edit, message", [
    (lambda t: t.replace("drag = 0.02", "drag = 0.02\nstiffnes = 3"), "unknown key 'stiffnes'"),
    (lambda t: t.replace("ks = 300.0", 'ks = "stiff"'), "key 'ks' must be a number"),
    (lambda t: t.replace("dt = 0.0001", "dt = -1e-4"), "key 'dt' must be > 0"),
    (lambda t: t.replace('kind = "particles"', 'kind = "cloth"\nmesh = "missing.obj"'), "missing.obj: no such file"),
    (lambda t: t.replace('kind = "particles"', 'kind = "cloth"\nmesh = "bad.ply"'), "bad.ply"),
    (lambda t: t + "\n[[ojbect]]\nkind = 'hair'\n", "unknown table 'ojbect'"),
])
def test_bad_input_exits_2_with_one_line(tmp_path, edit, message):
    (tmp_path / "bad.ply").write_bytes(b"ply\nformat ascii 1.0\nelement vertex 2\nend_header\n0 0\n")
    text = edit(CHAIN.format(frames=2, dt="0.0001"))
    if "mesh =" in text:  # a mesh-based cloth takes no particle keys
        text = "\n".join(ln for ln in text.splitlines() if not ln.startswith(("points", "springs", "ks", "kd",
                                                                             "mass", "nail")))
    path = scene_file(tmp_path, text)
    for command in (["check", path], ["run", path, "--out", tmp_path / "o", "--quiet"]):
        r = hairsim(*command)
        assert r.returncode == 2, (command, r.stdout, r.stderr)
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and message in lines[0] and "Traceback" not in r.stderr
    assert not (tmp_path / "o" / "summary.json").exists()


def test_existing_output_is_refused_and_overwrite_keeps_user_files(tmp_path):
    path = scene_file(tmp_path, frames=2)
    out = tmp_path / "out"
    assert hairsim("run", path, "--out", out, "--no-render", "--quiet").returncode == 0
    (out / "notes.txt").write_text("mine")
    r = hairsim("run", path, "--out", out, "--no-render", "--quiet")
    assert r.returncode == 2 and "--overwrite" in r.stderr
    assert hairsim("run", path, "--out", out, "--no-render", "--quiet", "--overwrite").returncode == 0
    assert (out / "notes.txt").read_text() == "mine"


def test_divergence_exits_3_and_keeps_the_frames_before(tmp_path):
    path = scene_file(tmp_path, frames=30, dt=0.03)  # one substep of 1/30 s: 4x the stable step
    out = tmp_path / "out"
    r = hairsim("run", path, "--out", out, "--no-render")
    assert r.returncode == 3, r.stderr
    assert "diverged" in r.stderr and "worst particles" in r.stderr and "dt <=" in r.stderr
    assert "warning" in r.stderr  # warned before the run started
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "diverged"
    for k in range(len(summary["frames"])):
        assert np.all(np.isfinite(meshio.read(out / "mesh" / f"frame_{k:05d}.vtu").points))


def test_kill_minus_9_then_resume_is_bit_identical(tmp_path):
    path = scene_file(tmp_path, frames=40, dt=2e-6)  # slow enough to be killed mid-run
    full, cut = tmp_path / "full", tmp_path / "cut"
    assert hairsim("run", path, "--out", full, "--no-render", "--quiet").returncode == 0
    proc = subprocess.Popen([sys.executable, "-m", "hairsim", "run", str(path), "--out", str(cut), "--no-render",
                             "--quiet"], cwd=ROOT)
    deadline = time.time() + 300
    while time.time() < deadline and committed(cut) < 8:
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    done = committed(cut)
    assert 8 <= done < 41
    r = hairsim("run", "--resume", cut, "--no-render", "--quiet")
    assert r.returncode == 0, r.stderr
    assert (cut / "mesh" / "frame_00040.vtu").read_bytes() == (full / "mesh" / "frame_00040.vtu").read_bytes()
    assert json.loads((cut / "summary.json").read_text())["status"] == "completed"


def committed(out) -> int:
    """Frames committed to a run folder's journal so far (its lines after the header)."""
    try:
        return max(0, (out / "journal.jsonl").read_bytes().count(b"\n") - 1)
    except OSError:
        return 0


def test_info_reports_what_a_mesh_becomes(tmp_path):
    r = hairsim("info", Path(__import__("pyvista").examples.__file__).parent / "sphere.ply")
    assert r.returncode == 0, r.stderr
    assert "840 triangles" in r.stdout and "as cloth" in r.stdout
    bad = tmp_path / "bad.vtu"
    bad.write_text("nope")
    r = hairsim("info", bad)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1


def test_render_command_rerenders_a_saved_run(tmp_path):
    out = tmp_path / "out"
    assert hairsim("run", scene_file(tmp_path, frames=2), "--out", out, "--no-render", "--quiet").returncode == 0
    r = hairsim("render", out, "--video", "gif")
    assert r.returncode == 0, r.stderr
    assert len(list((out / "frames").glob("*.png"))) == 3 and (out / "video.gif").exists()


def test_set_overrides_a_scene_key_and_is_recorded(tmp_path):
    out = tmp_path / "o"
    r = hairsim("run", ROOT / "scenes" / "hanging_chain.toml", "--out", out, "--frames", "2", "--no-render", "--quiet",
                "--set", "simulation.dt=2e-4", "--set", "object.chain.ks=1e4")
    assert r.returncode == 0, r.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["dt"] == 2e-4 and summary["overrides"] == [["simulation.dt", 2e-4], ["object.chain.ks", 1e4]]
    plain = tmp_path / "p"
    assert hairsim("run", ROOT / "scenes" / "hanging_chain.toml", "--out", plain, "--frames", "2", "--no-render",
                   "--quiet").returncode == 0
    assert json.loads((plain / "summary.json").read_text())["scene_sha256"] != summary["scene_sha256"]
    bad = hairsim("run", ROOT / "scenes" / "hanging_chain.toml", "--out", tmp_path / "b", "--set", "simulation.dt")
    assert bad.returncode == 2 and "PATH=VALUE" in bad.stderr


def test_implicit_run_reports_solver_convergence_per_frame(tmp_path):
    from hairsim.runner import RunOptions, run

    text = CHAIN.format(frames=3, dt=1 / 60).replace('"symplectic_euler"', '"implicit_euler"')
    result = run(scene_file(tmp_path, text), RunOptions(tmp_path / "out", render=False))
    assert result.status == "completed"
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    for entry in summary["frames"][1:]:
        assert entry["solver_iterations"] >= entry["newton_iterations"] >= 1
        assert entry["capped_solves"] == 0 and 0 <= entry["solver_residual"] <= 1e-4
    assert summary["frames"][0]["capped_solves"] is None  # frame 0 is the initial state
