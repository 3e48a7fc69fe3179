"""ParaView, completed (issue 17): the colliders as their own blocks of sim.pvd, and the
point arrays strain, nailed and strand, with the object names as field data, checked
against independent computations from the points read back."""

import json
import xml.etree.ElementTree as ET

import meshio
import numba
import numpy as np
import pytest

from hairsim.paraview import names_of
from hairsim.runner import RunOptions, run

pytestmark = pytest.mark.slow  # runs whole scenes

FRAMES = 6
SEGMENTS = 4
ROOTS = [[0.0, 0.0, 0.6], [0.03, 0.0, 0.6], [0.06, 0.0, 0.6]]
NX, NY = 5, 4
CLOTH_NAIL = [0, NX - 1]
MOVING = {"times": [0.0, 0.2], "centers": [[0.0, 0.0, 0.0], [0.0, 0.1, 0.05]]}

SCENE = f"""
[simulation]
frames = {FRAMES}
fps = 30
dt = 1e-4
integrator = "symplectic_euler"

[[object]]
name = "hair"
kind = "hair"
generate = {{ type = "straight_strands", roots = {ROOTS}, length = 0.12, segments = {SEGMENTS} }}
stretch_stiffness = 0.5
bending_stiffness = 1e-8
twist_stiffness = 1e-8
mass = 0.001

[[object]]
name = "cloth \u00e9"
kind = "cloth"
generate = {{ type = "cloth_grid", nx = {NX}, ny = {NY}, width = 0.2, height = 0.15 }}
transform = {{ translate = [-0.1, -0.05, 0.3] }}
stretch_stiffness = 50.0
nail = {CLOTH_NAIL}

[[collider]]
kind = "sphere"
center = [0.0, 0.0, 0.0]
radius = 0.1
path = {{ times = {MOVING["times"]}, centers = {MOVING["centers"]} }}

[[collider]]
kind = "sphere"
center = [0.5, 0.5, 0.2]
radius = 0.05

[[collider]]
kind = "capsule"
a = [-0.5, 0, 0.05]
b = [-0.5, 0.3, 0.1]
radius = 0.03

[[collider]]
kind = "plane"
point = [0, 0, -0.2]

[output]
render = false
"""

N_HAIR = len(ROOTS) * (SEGMENTS + 1)


def _run(path, out, **kw):
    result = run(path, RunOptions(out, render=False, **kw))
    assert result.status in ("completed", "interrupted"), result.error
    return result


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    d = tmp_path_factory.mktemp("pv")
    (d / "s.toml").write_text(SCENE)
    _run(d / "s.toml", d / "out")
    return d / "out"


def rows(out):
    return json.loads((out / "summary.json").read_text())["frames"]


def frame(out, k):
    return meshio.read(out / "mesh" / f"frame_{k:05d}.vtu")


def stretch_edges(mesh0):
    """The stretch springs, found from frame 0's cells alone: every hair segment, and the
    cloth triangles' edges along the grid (not the cells' diagonals)."""
    edges = [block.data for block in mesh0.cells if block.type == "line"]
    tris = np.concatenate([block.data for block in mesh0.cells if block.type == "triangle"])
    e = np.sort(np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]]), axis=1)
    e = np.unique(e, axis=0)
    d = mesh0.points[e[:, 0]] - mesh0.points[e[:, 1]]
    along_grid = np.sum(np.abs(d) > 1e-12, axis=1) == 1
    return np.concatenate(edges + [e[along_grid]])


def test_strain_is_the_worst_stretch_at_each_particle(folder):
    mesh0 = frame(folder, 0)
    edges = stretch_edges(mesh0)
    assert len(edges) == len(ROOTS) * SEGMENTS + (NX - 1) * NY + NX * (NY - 1)
    rest = np.linalg.norm(mesh0.points[edges[:, 0]] - mesh0.points[edges[:, 1]], axis=1)  # starts at rest
    worst = 0.0
    for k, row in enumerate(rows(folder)):
        m = frame(folder, k)
        length = np.linalg.norm(m.points[edges[:, 0]] - m.points[edges[:, 1]], axis=1)
        strain = np.abs(length / rest - 1.0)
        expect = np.zeros(len(m.points))
        for end in (0, 1):
            np.maximum.at(expect, edges[:, end], strain)
        got = m.point_data["strain"]
        assert got.dtype == np.float64 and got.shape == (len(m.points),)
        np.testing.assert_allclose(got, expect, rtol=1e-9, atol=1e-13)
        assert got.max() == row["max_strain"]  # the same numbers as the frame's summary
        worst = max(worst, got.max())
    assert worst > 1e-4  # the test saw real stretch


def test_nailed_strand_and_object_names(folder):
    hair_roots = np.arange(len(ROOTS)) * (SEGMENTS + 1)
    nails = np.r_[hair_roots, N_HAIR + np.asarray(CLOTH_NAIL)]
    strands = np.r_[np.repeat(np.arange(len(ROOTS)), SEGMENTS + 1), np.full(NX * NY, -1)]
    for k in range(FRAMES + 1):
        m = frame(folder, k)
        assert m.point_data["nailed"].dtype == np.uint8
        assert np.flatnonzero(m.point_data["nailed"]).tolist() == nails.tolist()
        assert m.point_data["strand"].dtype == np.int32
        assert m.point_data["strand"].tolist() == strands.tolist()
        assert m.point_data["object_id"].tolist() == [0] * N_HAIR + [1] * (NX * NY)  # the contract is kept
        assert m.point_data["velocity"].shape == (len(m.points), 3)
        assert names_of(m.field_data["object_names"]) == ["hair", "cloth \u00e9"]
        assert bytes(m.field_data["object_names"]) == "hair\0cloth \u00e9\0".encode()
    # the hair hangs from its roots: along each strand the ids run from root to tip
    m = frame(folder, FRAMES)
    for s in range(len(ROOTS)):
        on = np.flatnonzero(m.point_data["strand"] == s)
        assert on.tolist() == list(range(s * (SEGMENTS + 1), (s + 1) * (SEGMENTS + 1)))
        assert np.all(np.diff(m.points[on, 2]) < 0)


def test_pvd_lists_objects_and_colliders_per_timestep(folder):
    root = ET.fromstring((folder / "sim.pvd").read_text())
    sets = root.findall("./Collection/DataSet")
    times = [row["t"] for row in rows(folder)]
    assert len(sets) == 2 * len(times)
    by_time = {}
    for ds in sets:
        by_time.setdefault(float(ds.get("timestep")), {})[ds.get("part")] = ds.get("file")
    assert list(by_time) == times
    for k, t in enumerate(times):
        assert by_time[t] == {"0": f"mesh/frame_{k:05d}.vtu", "1": f"mesh/colliders_{k:05d}.vtu"}
    journal = [json.loads(line) for line in (folder / "journal.jsonl").read_text().splitlines()[1:]]
    for k, entry in enumerate(journal):  # both are frame files: sized and hashed in the journal
        assert set(entry["files"]) == {f"mesh/frame_{k:05d}.vtu", f"mesh/colliders_{k:05d}.vtu"}


def _segment_distance(p, a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    s = np.clip((p - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
    return np.linalg.norm(p - (a + s[:, None] * (b - a)), axis=1)


def test_collider_files_hold_the_colliders_at_the_frame_time(folder):
    centres = []
    for k, row in enumerate(rows(folder)):
        path = folder / "mesh" / f"colliders_{k:05d}.vtu"
        assert path.stat().st_size < 10_000  # two spheres, a capsule and a plane
        c = meshio.read(path)
        assert [b.type for b in c.cells] == ["triangle"]
        assert names_of(c.field_data["collider_kinds"]) == ["sphere", "sphere", "capsule", "plane"]
        ids = c.point_data["collider_id"]
        centre = np.array([np.interp(row["t"], MOVING["times"], [p[i] for p in MOVING["centers"]]) for i in range(3)])
        centres.append(centre)
        tol = 1e-6  # float32 points
        assert np.abs(np.linalg.norm(c.points[ids == 0] - centre, axis=1) - 0.1).max() < tol
        assert np.abs(np.linalg.norm(c.points[ids == 1] - [0.5, 0.5, 0.2], axis=1) - 0.05).max() < tol
        caps = c.points[ids == 2]
        assert np.abs(_segment_distance(caps, [-0.5, 0, 0.05], [-0.5, 0.3, 0.1]) - 0.03).max() < tol
        plane = c.points[ids == 3]
        assert len(plane) == 4 and np.abs(plane[:, 2] + 0.2).max() < tol and np.ptp(plane[:, 0]) > 1.0
        assert (ids == 0).sum() > 100  # a UV sphere, not a token
    assert np.linalg.norm(centres[-1] - centres[0]) > 0.02  # the moving sphere moved


def test_vtk_reads_the_arrays_and_the_series(folder):
    pv = pytest.importorskip("pyvista")
    reader = pv.get_reader(str(folder / "sim.pvd"))
    assert reader.time_values == pytest.approx([row["t"] for row in rows(folder)], abs=0)
    reader.set_active_time_value(reader.time_values[-1])
    blocks = reader.read()
    assert blocks.n_blocks == 2
    objects, colliders = blocks[0], blocks[1]
    assert {"velocity", "object_id", "strain", "nailed", "strand"} <= set(objects.point_data.keys())
    assert names_of(objects.field_data["object_names"]) == ["hair", "cloth \u00e9"]
    assert "collider_id" in colliders.point_data.keys()


def test_resume_and_threads_give_the_same_bytes(folder, tmp_path):
    scene = folder.parent / "s.toml"
    cut = tmp_path / "cut"

    def stop(k, *_):
        if k == 2:
            raise KeyboardInterrupt

    assert _run(scene, cut, progress=stop).status == "interrupted"
    assert not (cut / "mesh" / f"colliders_{FRAMES:05d}.vtu").exists()
    assert _run(None, cut, resume=True).status == "completed"
    one = tmp_path / "one"
    try:
        _run(scene, one, threads=1)
    finally:
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    names = sorted(p.name for p in (folder / "mesh").iterdir())
    assert len(names) == 2 * (FRAMES + 1)
    for other in (cut, one):
        assert sorted(p.name for p in (other / "mesh").iterdir()) == names
        for name in names:
            assert (other / "mesh" / name).read_bytes() == (folder / "mesh" / name).read_bytes(), (other, name)
        assert (other / "sim.pvd").read_bytes() == (folder / "sim.pvd").read_bytes()


def test_resume_verifies_the_collider_files(tmp_path):
    from hairsim.errors import SceneError

    (tmp_path / "s.toml").write_text(SCENE)
    out = tmp_path / "out"

    def stop(k, *_):
        if k == 2:
            raise KeyboardInterrupt

    _run(tmp_path / "s.toml", out, progress=stop)
    path = out / "mesh" / "colliders_00001.vtu"
    path.write_bytes(path.read_bytes().replace(b"collider_id", b"collider_ix"))
    with pytest.raises(SceneError, match="colliders_00001.vtu"):
        run(None, RunOptions(out, resume=True))


def test_scenes_without_colliders_write_no_collider_file(tmp_path):
    text = SCENE[:SCENE.index("[[collider]]")] + "[output]\nrender = false\n"
    (tmp_path / "s.toml").write_text(text.replace(f"frames = {FRAMES}", "frames = 1"))
    _run(tmp_path / "s.toml", tmp_path / "out")
    assert sorted(p.name for p in (tmp_path / "out" / "mesh").iterdir()) == ["frame_00000.vtu", "frame_00001.vtu"]
    assert 'part="1"' not in (tmp_path / "out" / "sim.pvd").read_text()
