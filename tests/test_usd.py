"""USD export (issue 17): DIR/sim.usdc read back with pxr.Usd matches the VTU frames."""

import json

import meshio
import numpy as np
import pytest

pxr = pytest.importorskip("pxr")
from pxr import Usd, UsdGeom  # noqa: E402

from tests.test_scenes import hairsim  # noqa: E402

SCENE = """
[simulation]
frames = 3
fps = 30
dt = 1e-4
integrator = "symplectic_euler"

[[object]]
name = "hair"
kind = "hair"
generate = { type = "straight_strands", roots = [[0.5, 0, 0.3], [0.52, 0, 0.3]], length = 0.1, segments = 4 }
stretch_stiffness = 1.0
bending_stiffness = 1e-7
twist_stiffness = 1e-7
mass = 0.001

[[object]]
name = "cloth"
kind = "cloth"
generate = { type = "cloth_grid", nx = 4, ny = 3, width = 0.2, height = 0.2 }
transform = { translate = [-0.1, -0.1, 0.4] }

[[object]]
name = "jelly"
kind = "volume"
generate = { type = "tet_box", k = 2, size = [0.1, 0.1, 0.1], origin = [0.3, 0.3, 0.1] }

[[object]]
kind = "particles"
points = [[-0.3, 0, 0.2], [-0.3, 0.1, 0.2]]
springs = [[0, 1]]

[[collider]]
kind = "sphere"
center = [0, 0, 0.2]
radius = 0.1
path = { times = [0.0, 0.1], centers = [[0, 0, 0.2], [0, 0, 0.3]] }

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

[[event]]
time = 0.05
action = "create"
position = [0.0, -0.4, 0.5]

[output]
render = false
usd = {usd}
"""


def _scene(tmp_path, usd=True):
    path = tmp_path / "s.toml"
    path.write_text(SCENE.replace("{usd}", "true" if usd else "false"))
    return path


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    from hairsim.pipeline import run_and_render
    from hairsim.runner import RunOptions

    tmp = tmp_path_factory.mktemp("usd")
    result = run_and_render(_scene(tmp), RunOptions(tmp / "out"))
    assert result.status == "completed", result.error
    return tmp / "out"


def _vtu(out, k):
    return meshio.read(out / "mesh" / f"frame_{k:05d}.vtu")


def test_the_run_lists_the_usd_file_and_the_stage_metadata(run_dir):
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["status"] == "completed" and "sim.usdc" in summary["files"]
    assert (run_dir / "sim.usdc").read_bytes()[:8] == b"PXR-USDC"  # binary crate
    stage = Usd.Stage.Open(str(run_dir / "sim.usdc"))
    assert stage.GetTimeCodesPerSecond() == 30 and stage.GetFramesPerSecond() == 30
    assert (stage.GetStartTimeCode(), stage.GetEndTimeCode()) == (0, 3)
    assert UsdGeom.GetStageMetersPerUnit(stage) == 1.0
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z
    assert stage.GetDefaultPrim().GetPath() == "/World"


@pytest.mark.parametrize("name, schema, object_id", [("hair", UsdGeom.BasisCurves, 0), ("cloth", UsdGeom.Mesh, 1),
                                                     ("jelly", UsdGeom.Mesh, 2), ("particles", UsdGeom.Points, 3)])
def test_every_time_sample_equals_the_vtu_frame(run_dir, name, schema, object_id):
    stage = Usd.Stage.Open(str(run_dir / "sim.usdc"))
    prim = stage.GetPrimAtPath(f"/World/Objects/{name}")
    assert prim.IsA(schema)
    geom = schema(prim)
    index = np.asarray(prim.GetAttribute("hairsim:index").Get())
    ids = _vtu(run_dir, 0).point_data["object_id"]
    mine = np.flatnonzero(ids == object_id)
    assert set(index) <= set(mine) and (name == "jelly" or set(index) == set(mine))
    assert geom.GetPointsAttr().GetTimeSamples() == [0.0, 1.0, 2.0, 3.0]
    for k in range(4):
        vtu = _vtu(run_dir, k)
        np.testing.assert_array_equal(np.asarray(geom.GetPointsAttr().Get(k)), vtu.points[index].astype(np.float32))
        np.testing.assert_array_equal(np.asarray(geom.GetVelocitiesAttr().Get(k)),
                                      vtu.point_data["velocity"][index].astype(np.float32))


def test_hair_curves_cloth_and_volume_meshes_have_the_vtu_topology(run_dir):
    stage = Usd.Stage.Open(str(run_dir / "sim.usdc"))
    vtu = _vtu(run_dir, 0)
    hair = UsdGeom.BasisCurves(stage.GetPrimAtPath("/World/Objects/hair"))
    assert hair.GetTypeAttr().Get() == UsdGeom.Tokens.linear
    assert list(hair.GetCurveVertexCountsAttr().Get()) == [5, 5]
    assert list(hair.GetWidthsAttr().Get()) == [pytest.approx(2 * 40e-6)]  # the human_hair radius, as a diameter
    assert hair.GetWidthsInterpolation() == UsdGeom.Tokens.constant
    index = np.asarray(hair.GetPrim().GetAttribute("hairsim:index").Get())
    segments = {tuple(sorted(s)) for s in vtu.cells_dict["line"].tolist()}
    strands = np.split(index, 2)
    assert all(tuple(sorted(p)) in segments for s in strands for p in zip(s[:-1], s[1:]))
    assert [vtu.points[s[0], 2] for s in strands] == [0.3, 0.3]  # root first
    for name, faces in (("cloth", 2 * 3 * 2), ("jelly", 6 * 4 * 2)):
        mesh = UsdGeom.Mesh(stage.GetPrimAtPath(f"/World/Objects/{name}"))
        index = np.asarray(mesh.GetPrim().GetAttribute("hairsim:index").Get())
        tris = index[np.asarray(mesh.GetFaceVertexIndicesAttr().Get()).reshape(-1, 3)]
        assert list(mesh.GetFaceVertexCountsAttr().Get()) == [3] * faces
        if name == "cloth":
            assert {tuple(sorted(t)) for t in tris.tolist()} == {tuple(sorted(t)) for t in vtu.cells_dict["triangle"]}


def test_created_particles_are_points_whose_count_changes(run_dir):
    stage = Usd.Stage.Open(str(run_dir / "sim.usdc"))
    created = UsdGeom.Points(stage.GetPrimAtPath("/World/Objects/created"))
    for k in range(4):
        vtu = _vtu(run_dir, k)
        extra = vtu.points[vtu.point_data["object_id"] == 4]
        assert len(extra) == (1 if k >= 2 else 0)
        np.testing.assert_array_equal(np.asarray(created.GetPointsAttr().Get(k)).reshape(-1, 3),
                                      extra.astype(np.float32))


def test_a_moving_collider_is_time_sampled_and_static_ones_are_not(run_dir):
    from hairsim.collide import Sphere

    stage = Usd.Stage.Open(str(run_dir / "sim.usdc"))
    moving = UsdGeom.Sphere(stage.GetPrimAtPath("/World/Colliders/sphere_0"))
    (op,) = moving.GetOrderedXformOps()
    assert op.GetOpType() == UsdGeom.XformOp.TypeTranslate and op.GetTimeSamples() == [0.0, 1.0, 2.0, 3.0]
    path = Sphere((0, 0, 0.2), 0.1, times=(0.0, 0.1), centers=((0, 0, 0.2), (0, 0, 0.3)))
    for k in range(4):
        np.testing.assert_allclose(op.Get(k), path.center_at(k / 30), atol=1e-12)
    assert moving.GetRadiusAttr().Get() == 0.1
    for name, schema in (("sphere_1", UsdGeom.Sphere), ("capsule_2", UsdGeom.Capsule), ("plane_3", UsdGeom.Mesh)):
        prim = stage.GetPrimAtPath(f"/World/Colliders/{name}")
        assert prim.IsA(schema)
        assert all(a.GetNumTimeSamples() == 0 for a in prim.GetAttributes()), name
    capsule = UsdGeom.Xformable(stage.GetPrimAtPath("/World/Colliders/capsule_2"))
    m = capsule.ComputeLocalToWorldTransform(0)
    half = UsdGeom.Capsule(capsule.GetPrim()).GetHeightAttr().Get() / 2
    np.testing.assert_allclose([m.Transform(pxr.Gf.Vec3d(0, 0, s * half)) for s in (-1, 1)],
                               [[-0.5, 0, 0.05], [-0.5, 0.3, 0.1]], atol=1e-12)
    plane = UsdGeom.Mesh(stage.GetPrimAtPath("/World/Colliders/plane_3"))
    assert np.all(np.asarray(plane.GetPointsAttr().Get())[:, 2] == 0)


@pytest.mark.slow
def test_hairsim_export_writes_the_same_stage_and_refuses_a_bad_folder(tmp_path, run_dir):
    out = tmp_path / "out"
    r = hairsim("run", _scene(tmp_path, usd=False), "--out", out, "--quiet")
    assert r.returncode == 0, r.stderr
    assert not (out / "sim.usdc").exists()
    r = hairsim("export", out)
    assert r.returncode == 0, r.stderr
    assert "sim.usdc" in json.loads((out / "summary.json").read_text())["files"]  # --overwrite removes it
    ours, theirs = (Usd.Stage.Open(str(d / "sim.usdc")) for d in (out, run_dir))
    for name in ("hair", "cloth", "jelly"):
        a, b = (UsdGeom.PointBased(s.GetPrimAtPath(f"/World/Objects/{name}")) for s in (ours, theirs))
        for k in range(4):
            np.testing.assert_array_equal(np.asarray(a.GetPointsAttr().Get(k)), np.asarray(b.GetPointsAttr().Get(k)))
    r = hairsim("export", out, "--usd", tmp_path / "copy.usda")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "copy.usda").read_text().startswith("#usda 1.0")
    (tmp_path / "empty").mkdir()
    for bad in (["export", tmp_path / "empty"], ["export", tmp_path / "missing"], ["export", out, "--usd", "x.abc"]):
        r = hairsim(*bad)
        lines = r.stderr.strip().splitlines()
        assert r.returncode == 2 and len(lines) == 1 and "Traceback" not in r.stderr, (bad, r.stderr)
