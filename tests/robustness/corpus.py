"""A generated corpus of bad scene inputs (issue 18, "every bad value refused").

Each case is (name, how, expected): ``how`` is a mutation of a tiny valid scene dict
(written to a .toml file with TOML's own ``nan`` and ``inf``), or the raw bytes of a
scene file, or a function of a folder that makes the scene file (FIFOs, folders, mesh
files) and returns its path; ``expected`` is a substring of the one-line error, naming
the key (or the file's problem when no key can be named).
"""

from __future__ import annotations

import copy
import os
from pathlib import Path

from hairsim.output import toml_bytes

NAN, INF = float("nan"), float("inf")

BASE = {
    "simulation": {"frames": 2, "dt": 1e-3},
    "object": [{"kind": "particles", "points": [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]],
                "springs": [[0, 1], [1, 2], [2, 3]], "nail": [0]}],
    "output": {"render": False, "video": "none"},
}
HAIR = {"kind": "hair", "generate": {"type": "straight_strands", "roots": [[0, 0, 0]], "segments": 3}}


def base() -> dict:
    return copy.deepcopy(BASE)


def sim(**keys):
    return lambda d: d["simulation"].update(keys)


def obj(**keys):
    return lambda d: d["object"][0].update(keys)


def hair(**keys):
    """Replace the object with a small generated hair object, with ``keys``."""
    return lambda d: d["object"].__setitem__(0, {**copy.deepcopy(HAIR), **keys})


def generate(kind, type, **params):
    """Replace the object with a ``kind`` object from generator ``type`` with ``params``."""
    return lambda d: d["object"].__setitem__(0, {"kind": kind, "generate": {"type": type, **params}})


def table(name, *rows):
    return lambda d: d.__setitem__(name, [dict(r) for r in rows])


def plain(name, **keys):
    return lambda d: d.setdefault(name, {}).update(keys)


def scene(**mutations):
    """A scene dict: the base with each mutation applied (for controls)."""
    d = base()
    for m in mutations.values():
        m(d)
    return d


FINITE = [  # 1. every number finite, vectors and nested tables included (TOML nan / inf)
    ("gravity nan", sim(gravity=[0, 0, NAN]), "[simulation]: key 'gravity'"),
    ("gravity inf", sim(gravity=[0, INF, -9.81]), "key 'gravity'"),
    ("dt nan", sim(dt=NAN), "key 'dt'"),
    ("fps inf", sim(fps=INF), "key 'fps'"),
    ("duration inf", lambda d: d.__setitem__("simulation", {"duration": INF}), "key 'duration'"),
    ("drag nan", sim(drag=NAN), "key 'drag'"),
    ("velocity inf", obj(velocity=[0, INF, 0]), "key 'velocity'"),
    ("velocities nan", obj(velocities=[[0, 0, 0]] * 3 + [[0, NAN, 0]]), "key 'velocities'"),
    ("points nan", obj(points=[[0, 0, 0], [NAN, 0, 0]], springs=[]), "key 'points'"),
    ("ks inf", obj(ks=INF), "key 'ks'"),
    ("rest nan", obj(rest=[1, NAN, 1]), "key 'rest'"),
    ("mass inf", obj(mass=INF), "key 'mass'"),
    ("masses nan", obj(mass=[1, 1, NAN, 1]), "key 'mass'"),
    ("sphere center nan", table("collider", {"kind": "sphere", "center": [NAN, 0, 0]}), "key 'center'"),
    ("sphere path centers inf", table("collider", {"kind": "sphere", "path": {"times": [0, 1], "centers": [
        [0, 0, 0], [INF, 0, 0]]}}), "path: key 'centers'"),
    ("sphere path times nan", table("collider", {"kind": "sphere", "path": {"times": [0, NAN], "centers": [
        [0, 0, 0], [1, 0, 0]]}}), "path: key 'times'"),
    ("sphere radius inf", table("collider", {"kind": "sphere", "radius": INF}), "key 'radius'"),
    ("plane point nan", table("collider", {"kind": "plane", "point": [0, NAN, 0]}), "key 'point'"),
    ("plane normal inf", table("collider", {"kind": "plane", "normal": [0, 0, INF]}), "key 'normal'"),
    ("capsule end nan", table("collider", {"kind": "capsule", "a": [NAN, 0, 0]}), "key 'a'"),
    ("friction nan", table("collider", {"kind": "plane", "friction": NAN}), "key 'friction'"),
    ("wind speed nan", table("field", {"kind": "wind", "speed": NAN}), "key 'speed'"),
    ("wind phase inf", table("field", {"kind": "wind", "phase": INF}), "key 'phase'"),
    ("wind gust -inf", table("field", {"kind": "wind", "gust_amplitude": -INF}), "key 'gust_amplitude'"),
    ("wind direction nan", table("field", {"kind": "wind", "direction": [NAN, 0, 0]}), "key 'direction'"),
    ("attractor strength inf", table("field", {"kind": "attractor", "strength": INF}), "key 'strength'"),
    ("vortex center nan", table("field", {"kind": "vortex", "center": [0, 0, NAN]}), "key 'center'"),
    ("event time inf", table("event", {"time": INF, "action": "gravity", "gravity": [0, 0, 0]}), "key 'time'"),
    ("event position nan", table("event", {"time": 0.01, "action": "create", "position": [NAN, 0, 0]}),
     "key 'position'"),
    ("event velocity inf", table("event", {"time": 0.01, "action": "create", "position": [0, 0, 0],
                                           "velocity": [0, INF, 0]}), "key 'velocity'"),
    ("event mass nan", table("event", {"time": 0.01, "action": "create", "position": [0, 0, 0], "mass": NAN}),
     "key 'mass'"),
    ("event target nan", table("event", {"time": 0.01, "action": "drag", "particle": 1, "target": [NAN, 0, 0]}),
     "key 'target'"),
    ("event path points inf", table("event", {"time": 0.01, "action": "drag", "particle": 1, "path": {
        "times": [0, 1], "points": [[0, 0, 0], [0, INF, 0]]}}), "path: key 'points'"),
    ("event gravity nan", table("event", {"time": 0.01, "action": "gravity", "gravity": [0, 0, NAN]}),
     "key 'gravity'"),
    ("event ks inf", table("event", {"time": 0.01, "action": "attach", "particles": [0, 1], "ks": INF}), "key 'ks'"),
    ("motion angles nan", obj(motion={"times": [0, 1], "angles": [0, NAN]}), "motion: key 'angles'"),
    ("motion translations inf", obj(motion={"times": [0, 1], "translations": [[0, 0, 0], [INF, 0, 0]]}),
     "motion: key 'translations'"),
    ("motion pivot nan", obj(motion={"times": [0, 1], "pivot": [0, NAN, 0]}), "motion: key 'pivot'"),
    ("motion times inf", obj(motion={"times": [0, INF]}), "motion: key 'times'"),
    ("transform translate nan", hair(transform={"translate": [NAN, 0, 0]}), "transform: key 'translate'"),
    ("transform rotate inf", hair(transform={"rotate": [0, INF, 0]}), "transform: key 'rotate'"),
    ("transform scale nan", hair(transform={"scale": NAN}), "transform: key 'scale'"),
    ("nail box nan", obj(nail={"box": [[0, 0, 0], [NAN, 1, 1]]}), "nail: key 'box'"),
    ("roots nan", generate("hair", type="straight_strands", roots=[[0, NAN, 0]]), "generate: key 'roots'"),
    ("strand direction inf", generate("hair", type="straight_strands", roots=[[0, 0, 0]], direction=[0, 0, INF]),
     "generate: key 'direction'"),
    ("head center nan", generate("hair", type="head", count=2, center=[NAN, 0, 0]), "generate: key 'center'"),
    ("head radius inf", generate("hair", type="head", count=2, radius=INF), "generate: key 'radius'"),
    ("cloth width inf", generate("cloth", type="cloth_grid", nx=3, ny=3, width=INF), "generate: key 'width'"),
    ("tet_box origin nan", generate("volume", type="tet_box", k=1, origin=[0, NAN, 0]), "generate: key 'origin'"),
    ("density nan", hair(density=NAN), "key 'density'"),
    ("stiffness inf", hair(stretch_stiffness=INF), "key 'stretch_stiffness'"),
    ("camera position nan", plain("render", camera="manual", position=[NAN, 0, 0], focal_point=[0, 0, 0]),
     "key 'position'"),
    ("line width inf", plain("render", line_width=INF), "key 'line_width'"),
    ("view nan", plain("render", view=[NAN, 1, 1]), "key 'view'"),
]

SHAPES = [  # 2. arrays of the exact shape, no bool as a number or index
    ("points 2-D", obj(points=[[0, 0], [1, 0], [0, 1], [1, 1], [2, 0], [2, 1]], springs=[]), "key 'points'"),
    ("points ragged", obj(points=[[0, 0, 0], [1, 0]], springs=[]), "key 'points'"),
    ("points flat", obj(points=[0, 0, 0, 1, 0, 0], springs=[]), "key 'points'"),
    ("points nested", obj(points=[[[0, 0, 0]]], springs=[]), "key 'points'"),
    ("points empty", obj(points=[], springs=[], nail=[]), "key 'points'"),
    ("points bool", obj(points=[[True, 0, 0], [1, 0, 0]], springs=[]), "key 'points'"),
    ("springs triples", obj(springs=[[0, 1, 2], [1, 2, 3]]), "key 'springs'"),
    ("spring index 0.5", obj(springs=[[0.5, 1]]), "key 'springs'"),
    ("spring index true", obj(springs=[[True, 1]]), "key 'springs'"),
    ("spring index negative", obj(springs=[[-1, 1]]), "key 'springs'"),
    ("spring index out of range", obj(springs=[[0, 9]]), "key 'springs'"),
    ("spring to itself", obj(springs=[[1, 1]]), "key 'springs'"),
    ("springs flat", obj(springs=[0, 1]), "key 'springs'"),
    ("nail 0.5", obj(nail=[0.5]), "key 'nail'"),
    ("nail true", obj(nail=[True]), "key 'nail'"),
    ("nail out of range", obj(nail=[9]), "key 'nail'"),
    ("nail box flat", obj(nail={"box": [0, 0, 0, 1, 1, 1]}), "nail: key 'box'"),
    ("velocity bool", obj(velocity=[True, 0, 0]), "key 'velocity'"),
    ("velocity 2-D", obj(velocity=[0, 1]), "key 'velocity'"),
    ("velocities too few", obj(velocities=[[0, 0, 0]] * 3), "key 'velocities'"),
    ("gravity 2 numbers", sim(gravity=[0, -9.81]), "key 'gravity'"),
    ("gravity 4 numbers", sim(gravity=[0, 0, -9.81, 0]), "key 'gravity'"),
    ("gravity bool", sim(gravity=[0, 0, False]), "key 'gravity'"),
    ("rest wrong count", obj(rest=[1, 1]), "rest"),
    ("rest bool", obj(rest=[True, 1, 1]), "key 'rest'"),
    ("mass bool", obj(mass=True), "key 'mass'"),
    ("masses wrong count", obj(mass=[1, 1]), "key 'mass'"),
    ("masses bool", obj(mass=[1, True, 1, 1]), "key 'mass'"),
    ("mass zero", obj(mass=0), "key 'mass'"),
    ("frames bool", sim(frames=True), "key 'frames'"),
    ("frames float", sim(frames=2.0), "key 'frames'"),
    ("dt bool", sim(dt=True), "key 'dt'"),
    ("segments 2.5", generate("hair", type="straight_strands", roots=[[0, 0, 0]], segments=2.5), "key 'segments'"),
    ("segments true", generate("hair", type="straight_strands", roots=[[0, 0, 0]], segments=True), "key 'segments'"),
    ("count beyond 64 bits", generate("hair", type="head", count=2**70), "key 'count'"),
    ("motion count mismatch", obj(motion={"times": [0, 1], "angles": [0, 1, 2]}), "motion needs one"),
    ("motion times not increasing", obj(motion={"times": [1, 0]}), "motion: key 'times'"),
    ("path count mismatch", table("collider", {"kind": "sphere", "path": {"times": [0, 1], "centers": [[0, 0, 0]]}}),
     "path.centers"),
    ("drag path count mismatch", table("event", {"time": 0.01, "action": "drag", "particle": 1, "path": {
        "times": [0, 1], "points": [[0, 0, 0]]}}), "path.points"),
    ("event particles triple", table("event", {"time": 0.01, "action": "attach", "particles": [0, 1, 2]}),
     "key 'particles'"),
    ("event particles 0.5", table("event", {"time": 0.01, "action": "attach", "particles": [0.5, 1]}),
     "key 'particles'"),
    ("event particles bool", table("event", {"time": 0.01, "action": "attach", "particles": [True, 1]}),
     "key 'particles'"),
    ("event particle float", table("event", {"time": 0.01, "action": "nail", "particle": 1.0}), "key 'particle'"),
    ("event particle bool", table("event", {"time": 0.01, "action": "nail", "particle": True}), "key 'particle'"),
    ("event position 2-D", table("event", {"time": 0.01, "action": "create", "position": [0, 0]}), "key 'position'"),
    ("particles with transform", obj(transform={"scale": 2.0}), "key 'transform'"),
    ("particles with density", obj(density=2.0), "key 'density'"),
    ("render up zero", plain("render", up=[0, 0, 0]), "key 'up'"),
]

EVENTS = [  # 3. what would fail at an event's time, or at render time, refused up front
    ("attach to itself", table("event", {"time": 0.01, "action": "attach", "particles": [2, 2]}), "key 'particles'"),
    ("attach missing particle", table("event", {"time": 0.01, "action": "attach", "particles": [0, 7]}),
     "key 'particles'"),
    ("release never dragged", table("event", {"time": 0.01, "action": "release", "particle": 2}), "key 'particle'"),
    ("release before its drag", table("event", {"time": 0.01, "action": "release", "particle": 2},
                                      {"time": 0.02, "action": "drag", "particle": 2, "target": [0, 0, 0]}),
     "key 'particle'"),
    ("release twice", table("event", {"time": 0.01, "action": "drag", "particle": 2, "target": [0, 0, 0]},
                            {"time": 0.02, "action": "release", "particle": 2},
                            {"time": 0.03, "action": "release", "particle": 2}), "key 'particle'"),
    ("nail missing particle", table("event", {"time": 0.01, "action": "nail", "particle": 4}), "key 'particle'"),
    ("event after the run ends", table("event", {"time": 100.0, "action": "nail", "particle": 2}), "key 'time'"),
    ("unnail of a free particle", table("event", {"time": 0.01, "action": "unnail", "particle": 2}),
     "key 'particle'"),
    ("unnail twice", table("event", {"time": 0.01, "action": "unnail", "particle": 0},
                           {"time": 0.02, "action": "unnail", "particle": 0}), "key 'particle'"),
    ("two objects with one name", lambda d: d["object"].append(copy.deepcopy(d["object"][0])), "key 'name'"),
    ("background not a colour", plain("render", background="notacolour"), "key 'background'"),
    ("background bad hex", plain("render", background="#12345"), "key 'background'"),
    ("duration rounds to 0 frames", lambda d: d.__setitem__("simulation", {"duration": 1e-9}), "key 'duration'"),
    ("frames 0", sim(frames=0), "key 'frames'"),
    ("manual camera without position", plain("render", camera="manual", focal_point=[0, 0, 0]), "key 'position'"),
    ("manual camera looking at itself", plain("render", camera="manual", position=[1, 0, 0],
                                              focal_point=[1, 0, 0]), "key 'position'"),
]

SIZES = [  # 4. bounded before allocation
    ("head count 1e9", generate("hair", type="head", count=10**9), "generate head (count = 1,000,000,000"),
    ("cloth 100000^2", generate("cloth", type="cloth_grid", nx=100000, ny=100000), "generate cloth_grid"),
    ("tet_box k 5000", generate("volume", type="tet_box", k=5000), "generate tet_box (k = 5,000)"),
    ("segments 1e9", generate("hair", type="straight_strands", roots=[[0, 0, 0]], segments=10**9),
     "segments = 1,000,000,000"),
    ("dt 1e-300", sim(dt=1e-300), "key 'dt'"),
    ("dt zero", sim(dt=0.0), "key 'dt'"),
    ("substeps beyond 1e10", sim(frames=300, dt=1e-9), "substeps"),
    ("fps 1e300", sim(fps=1e300), "key 'fps'"),
    ("fps 0", sim(fps=0), "key 'fps'"),
    ("frames 1e7", sim(frames=10**7), "key 'frames'"),
    ("duration 1e300", lambda d: d.__setitem__("simulation", {"duration": 1e300}), "key 'duration'"),
    ("width 1e6", plain("output", width=10**6, height=10**6), "key 'width'"),
    ("height 1e6", plain("output", height=10**6), "key 'height'"),
    ("width 0", plain("output", width=0), "key 'width'"),
]


def _fifo(folder: Path) -> Path:
    path = folder / "fifo.toml"
    os.mkfifo(path)
    return path


def _folder(folder: Path) -> Path:
    (folder / "dir.toml").mkdir()
    return folder / "dir.toml"


def _with_mesh(name: str, text: str):
    def make(folder: Path) -> Path:
        (folder / name).write_text(text)
        d = base()
        d["object"][0] = {"kind": "cloth", "mesh": name}
        (folder / "mesh.toml").write_bytes(toml_bytes(d))
        return folder / "mesh.toml"
    return make


def _mesh_fifo(folder: Path) -> Path:
    os.mkfifo(folder / "pipe.obj")
    d = base()
    d["object"][0] = {"kind": "cloth", "mesh": "pipe.obj"}
    (folder / "mesh.toml").write_bytes(toml_bytes(d))
    return folder / "mesh.toml"


DEEP = b"[simulation]\nframes = 2\n[[object]]\nkind = \"particles\"\npoints = " + b"[" * 3000 + b"]" * 3000 + b"\n"

FILES = [  # 5. files that are not scene files, and meshes that are no meshes
    ("scene is a FIFO", _fifo, "is not a regular file"),
    ("scene is a folder", _folder, "is a folder"),
    ("scene nested 3000 deep", DEEP, "nested too deeply"),
    ("scene is binary garbage", bytes(range(256)) * 4, "is not a UTF-8 text file"),
    ("scene is latin-1", "[simulation]\nframes = 2 # caf\u00e9\n".encode("latin-1"), "is not a UTF-8 text file"),
    ("scene is not TOML", b"[simulation\nframes = = 2\n", "is not valid TOML"),
    ("scene has NUL bytes", b"[simulation]\x00\nframes = 2\n", "is not valid TOML"),
    ("empty .obj", _with_mesh("empty.obj", ""), "empty.obj: the mesh has no points"),
    ("comment-only .obj", _with_mesh("note.obj", "# nothing here\n"), "note.obj: the mesh has no points"),
    ("face-less .obj", _with_mesh("points.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n"),
     "points.obj: the mesh has no line, triangle or tetrahedron cells"),
    ("mesh is a FIFO", _mesh_fifo, "not a regular file"),
]

CASES = FINITE + SHAPES + EVENTS + SIZES + FILES


def write_case(folder: Path, name: str, how) -> Path:
    """The scene file of one case, in ``folder``."""
    if callable(how) and how in [h for _, h, _ in FILES]:
        return how(folder)
    path = folder / (name.replace(" ", "_").replace("/", "_") + ".toml")
    if isinstance(how, bytes):
        path.write_bytes(how)
    else:
        d = base()
        how(d)
        path.write_bytes(toml_bytes(d))
    return path
