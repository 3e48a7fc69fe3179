"""Every bad input is refused before anything runs (issue 18): each case of the generated
corpus (tests/robustness/corpus.py) raises SceneError or MeshError in one line naming the
file and the key; a few go through the real CLI (exit 2, one line on stderr, no
traceback, no files written). Valid variants next to them must still build."""

from __future__ import annotations

import signal
import subprocess
import sys

import numpy as np
import pytest

from hairsim.errors import MeshError, SceneError
from hairsim.mesh import load
from hairsim.output import toml_bytes
from hairsim.scene import build, limits
from hairsim.scene.checks import colour
from hairsim.scene.colours import NAMES

from tests.robustness.corpus import CASES, FINITE, base, generate, obj, plain, scene, sim, table, write_case


@pytest.fixture
def no_hang():
    """Fail instead of blocking forever (a FIFO opened for reading waits for a writer)."""
    def alarm(signum, frame):
        raise TimeoutError("building the scene blocked")

    previous = signal.signal(signal.SIGALRM, alarm)
    signal.alarm(30)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, previous)


@pytest.mark.parametrize("name, how, expected", CASES, ids=[c[0] for c in CASES])
def test_a_bad_input_is_refused_in_one_line_naming_the_file_and_key(tmp_path, no_hang, name, how, expected):
    path = write_case(tmp_path, name, how)
    with pytest.raises((SceneError, MeshError)) as err:
        build(path)
    text = str(err.value)
    assert expected in text, text
    assert text.startswith(str(path)), text
    assert "\n" not in text and len(text) < 400, text


def test_the_finite_cases_spell_nan_and_inf_in_toml(tmp_path):
    for name, how, _ in FINITE:
        text = write_case(tmp_path, name, how).read_text()
        assert "nan" in text or "inf" in text, name


def test_the_corpus_covers_every_case_of_the_issue():
    names = {c[0] for c in CASES}
    assert len(names) == len(CASES)  # no duplicate names
    for needed in ("gravity nan", "velocity inf", "velocities nan", "sphere center nan", "sphere path centers inf",
                   "plane point nan", "wind speed nan", "wind phase inf", "attractor strength inf",
                   "event position nan", "motion angles nan", "points 2-D", "springs triples", "spring index 0.5",
                   "spring index true", "attach to itself", "release never dragged", "background not a colour",
                   "duration rounds to 0 frames", "head count 1e9", "cloth 100000^2", "tet_box k 5000",
                   "segments 1e9", "dt 1e-300", "fps 1e300", "width 1e6", "scene is a FIFO", "scene is a folder",
                   "scene nested 3000 deep", "empty .obj", "face-less .obj", "scene is binary garbage"):
        assert needed in names, needed


def test_an_empty_or_face_less_obj_is_a_mesh_error(tmp_path):
    for text, problem in (("", "has no points"), ("v 0 0 0\nv 1 0 0\n", "no line, triangle or tetrahedron")):
        (tmp_path / "m.obj").write_text(text)
        with pytest.raises(MeshError, match=problem):
            load(tmp_path / "m.obj")


def test_the_scene_file_size_is_bounded(tmp_path, monkeypatch):
    import hairsim.scene.spec as spec

    monkeypatch.setattr(spec, "MAX_SCENE_BYTES", 100)
    path = tmp_path / "big.toml"
    path.write_bytes(toml_bytes(base()) + b"#" * 200 + b"\n")
    with pytest.raises(SceneError, match="a scene file is at most 0 MiB"):
        build(path)


def test_frames_given_to_build_are_bounded():
    with pytest.raises(SceneError, match="--frames: must be between 1 and 1,000,000"):
        build(base(), frames=10**9)


def test_memory_counts_every_object_and_mesh_files_once_read(tmp_path, monkeypatch):
    monkeypatch.setattr(limits, "memory_bytes", lambda: 100 * limits.PARTICLE_BYTES)
    d = base()
    d["object"] = [{"kind": "particles", "points": [[i, 0, 0] for i in range(60)]}] * 2
    with pytest.raises(SceneError, match=r"#2: 60 points: .* \(with the objects before it 120 and 0\) need about"):
        build(d)
    (tmp_path / "grid.obj").write_text("".join(f"v {i % 11} {i // 11} 0\n" for i in range(121)) +
                                       "".join(f"f {k + 1} {k + 2} {k + 13}\n" for k in range(9)))
    d = base()
    d["object"] = [{"kind": "cloth", "mesh": "grid.obj"}]
    (tmp_path / "s.toml").write_bytes(toml_bytes(d))
    with pytest.raises(SceneError, match="mesh grid.obj: about 121 particles"):
        build(tmp_path / "s.toml")


def test_the_output_of_a_run_is_bounded_by_the_free_disk_and_memory(tmp_path, monkeypatch):
    s = build(scene(r=plain("output", render=True)))
    disk, kept = limits.output_size(s, render=True)
    assert disk > 3 * 800 * 600 and kept == 3 * 4 * limits.FRAME_PARTICLE_BYTES
    limits.check_output(s, tmp_path / "not" / "yet", render=True)  # the nearest existing parent is asked
    monkeypatch.setattr(limits, "_free_space", lambda folder: 1000)
    with pytest.raises(SceneError, match=r"would write about .* \(3 frames of 4 particles\); the disk has 1 kB free"):
        limits.check_output(s, tmp_path, render=True)
    monkeypatch.setattr(limits, "_free_space", lambda folder: None)
    monkeypatch.setattr(limits, "memory_bytes", lambda: 10)
    with pytest.raises(SceneError, match="rendering keeps every frame in memory"):
        limits.check_output(s, tmp_path, render=True)
    limits.check_output(s, tmp_path, render=False)


def test_the_colour_names_checked_without_pyvista_are_pyvista_colours():
    import pyvista.plotting.colors as pv_colours

    for name in NAMES:
        pv_colours.Color(name)
    tables = ("_CSS_COLORS", "_PARAVIEW_COLORS", "_TABLEAU_COLORS", "_VTK_COLORS")
    theirs = {pv_colours._format_color_name(n) for t in tables for n in getattr(pv_colours, t)}
    theirs |= {pv_colours._format_color_name(n) for n in pv_colours.color_synonyms}
    assert NAMES == theirs  # a pyvista upgrade that adds or drops a name shows here
    assert colour("Light Gray") is None and colour("tab:blue") is None and colour("#12345") is not None
    assert colour("no_such_colour") is not None


CONTROLS = {
    "the base scene": {},
    "nail = [] (nothing nailed)": {"o": obj(nail=[])},
    "springs = []": {"o": obj(springs=[])},
    "one mass per point": {"o": obj(mass=[1, 2, 3, 4])},
    "velocities per point": {"o": obj(velocities=[[0, 0, 1]] * 4)},
    "drag then release": {"e": table("event", {"time": 0.01, "action": "drag", "particle": 2, "target": [0, 0, 1]},
                                     {"time": 0.02, "action": "release", "particle": 2})},
    "create then attach and release": {"e": table(
        "event", {"time": 0.01, "action": "create", "position": [0, 0, 1]},
        {"time": 0.01, "action": "attach", "particles": [4, 1]},
        {"time": 0.015, "action": "drag", "particle": 4, "target": [0, 0, 2]},
        {"time": 0.02, "action": "release", "particle": 4})},
    "hex colour": {"r": plain("render", background="#336699")},
    "hex colour with alpha": {"r": plain("render", background="#33669980")},
    "colour name with case and spaces": {"r": plain("render", background="Light Grey")},
    "duration of 1.5 frames": {"s": lambda d: d.__setitem__("simulation", {"duration": 0.05})},
    "the smallest dt": {"s": sim(frames=1, dt=1e-9)},
    "the largest frames": {"o": plain("output", width=8192, height=8192)},
    "a manual camera": {"r": plain("render", camera="manual", position=[0, -3, 0], focal_point=[0, 0, 0])},
    "a small head": {"g": generate("hair", "head", count=3, segments=2)},
    "a small tet box": {"g": generate("volume", "tet_box", k=1)},
}


@pytest.mark.parametrize("name", CONTROLS)
def test_valid_variants_still_build(name):
    s = build(scene(**CONTROLS[name]))
    assert s.system.state.n >= 4
    if name.startswith("nail = []"):
        assert np.all(s.system.state.inv_mass > 0)
    if name == "duration of 1.5 frames":
        assert s.frames == 2


def test_a_valid_obj_mesh_builds(tmp_path):
    (tmp_path / "tri.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3\n")
    d = base()
    d["object"] = [{"kind": "cloth", "mesh": "tri.obj", "nail": []}]
    (tmp_path / "s.toml").write_bytes(toml_bytes(d))
    assert build(tmp_path / "s.toml").layout.n_written == 4


CLI_CASES = ["gravity nan", "points 2-D", "release never dragged", "duration rounds to 0 frames", "head count 1e9",
             "dt 1e-300", "scene is a FIFO", "scene nested 3000 deep", "empty .obj", "background not a colour"]


@pytest.mark.slow
@pytest.mark.parametrize("name", CLI_CASES)
def test_the_cli_exits_2_with_one_line_and_writes_nothing(tmp_path, name):
    _, how, expected = next(c for c in CASES if c[0] == name)
    (tmp_path / "in").mkdir()
    path = write_case(tmp_path / "in", name, how)
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "hairsim", "run", str(path), "--out", str(out), "--no-render",
                        "--quiet"], capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and expected in lines[0], r.stderr
    assert "Traceback" not in r.stderr + r.stdout
    assert not out.exists() or not any(p.is_file() for p in out.rglob("*"))
