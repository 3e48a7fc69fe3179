"""USD export of a run: ``DIR/sim.usdc`` (``[output] usd = true`` or ``hairsim export DIR``).

One binary USD (crate) stage with the run's frames as time samples, written with Pixar's
``usd-core`` (``pxr``):

* ``/World/Objects/<name>``, one prim per object: hair as ``BasisCurves`` (linear, one
  curve per strand from root to tip, widths = twice the strand radius [m]), cloth as a
  ``Mesh`` of its triangles, a volume as a ``Mesh`` of its tetrahedra's boundary
  triangles, free particles as ``Points``; particles created during the run as one more
  ``Points`` prim (``created``) whose count may change from sample to sample. Every prim
  carries ``points`` [m] and ``velocities`` [m/s] at every frame, and ``hairsim:index``:
  the output (VTU) index of each of its points, so a point's sample k is the VTU frame
  k's point ``hairsim:index[i]``;
* ``/World/Colliders/<kind>_<n>``: a ``Sphere`` (a moving one has its ``translate``
  sampled at every frame), a ``Capsule`` (axis Z, oriented onto its segment) and a plane
  as a square ``Mesh`` a few times the scene's size, centred under the scene;
* stage metadata: time code = frame time x fps (``timeCodesPerSecond`` = ``framesPerSecond``
  = fps, so time code k is frame k), start/end time codes, ``metersPerUnit`` = 1, up axis Z.

The frames come from the pipeline's in-memory frames or from the saved mesh series
(``sim.pvd``); the file is written through the locked run folder (``write(rel, bytes)``).
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import numpy as np
from pxr import Gf, Sdf, Tf, Usd, UsdGeom, Vt

from . import collide, output
from .errors import MeshError, SceneError
from .mesh.material import PRESETS
from .render import boundary_faces, load_series

USD_FILE = "sim.usdc"
#: File endings ``hairsim export --usd`` writes (.usda is text, the others binary crate).
SUFFIXES = (".usdc", ".usd", ".usda")
#: A free particle's drawn width [m], as a share of the scene's size (particles have none).
POINT_WIDTH_SHARE = 0.01
#: A plane collider's square side, in multiples of the scene's size.
PLANE_SIZE = 4.0


def export_run(out, scene, frames=None, write=None, rel: str = USD_FILE) -> list:
    """Write the USD stage of the run in ``out`` as ``rel``; returns ``[rel]``.

    ``scene`` is the built Scene (objects, layout, colliders, fps); ``frames`` are
    ``output.Frame`` objects (default: read from ``out/sim.pvd``); ``write(rel, bytes)``
    writes into the run folder (default: an atomic write of ``out/rel``)."""
    frames = load_series(Path(out)) if frames is None else frames
    data = stage_bytes(scene, frames)
    if write is None:
        output.atomic_write(Path(out, rel), data)
    else:
        write(rel, data)
    return [rel]


def export_folder(out, target=None) -> Path:
    """``hairsim export DIR --usd FILE``: the USD stage of the saved run in DIR, written to
    FILE (default DIR/sim.usdc; inside DIR through the locked run folder, and listed in
    the summary's ``files``). A folder that is not a finished hairsim run is a SceneError."""
    from .record import list_files
    from .rundir import RunFolder
    from .scene import build

    out = Path(out)
    target = out / USD_FILE if target is None else Path(target)
    if target.suffix not in SUFFIXES:
        raise SceneError(str(target), f"a USD file must end in {', '.join(SUFFIXES)}")
    with RunFolder.open(out, create=False) as folder:
        summary = _run_summary(folder, out)
        if folder.read("sim.pvd") is None:
            raise SceneError(str(out), "the run wrote no mesh series (sim.pvd) to export")
        scene = build(summary["scene"], frames=1, overrides=tuple(tuple(o) for o in summary.get("overrides", [])))
        if scene.sha256 != summary.get("scene_sha256"):
            raise SceneError(summary["scene"], "the scene file changed since the run; cannot export its objects")
        data = stage_bytes(scene, load_series(out), target.suffix)
        if target.resolve().parent == out.resolve():
            folder.write(target.name, data)
            list_files(folder, summary, [target.name])
        else:
            output.atomic_write(target, data)
    return target


def _run_summary(folder, out: Path) -> dict:
    """The run's summary.json, checked to name its scene (SceneError if not)."""
    try:
        summary = json.loads(folder.read("summary.json") or b"")
        if not isinstance(summary, dict) or not isinstance(summary["scene"], str):
            raise TypeError
        if not isinstance(summary.get("overrides", []), list) or not isinstance(summary.get("files", []), list):
            raise TypeError
    except (ValueError, KeyError, TypeError):
        raise SceneError(str(out), "not a hairsim run folder (no readable summary.json naming its scene)") from None
    return summary


def stage_bytes(scene, frames, suffix: str = ".usdc") -> bytes:
    """The run as a USD file (binary crate for .usdc and .usd, text for .usda): the stage
    is exported to a file in the system's temporary folder (a crate file cannot be
    exported to a string) and read back."""
    stage = build_stage(scene, frames)
    with tempfile.TemporaryDirectory(prefix="hairsim-usd-") as d:
        path = os.path.join(d, "sim" + suffix)
        if not stage.GetRootLayer().Export(path):
            raise MeshError(path, "usd-core could not write the stage")
        return Path(path).read_bytes()


def build_stage(scene, frames):
    """An in-memory ``Usd.Stage`` of the scene's objects and colliders over ``frames``
    (MeshError if there are none, or if they have fewer points than the scene writes)."""
    if not frames or min(len(f.points) for f in frames) < scene.layout.n_written:
        raise MeshError(scene.name, f"the frames do not hold the scene's {scene.layout.n_written} written particles")
    stage = Usd.Stage.CreateInMemory()
    codes = time_codes(frames, scene.fps)
    stage.SetTimeCodesPerSecond(scene.fps)
    stage.SetFramesPerSecond(scene.fps)
    stage.SetStartTimeCode(codes[0])
    stage.SetEndTimeCode(codes[-1])
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    world = UsdGeom.Xform.Define(stage, "/World")
    stage.SetDefaultPrim(world.GetPrim())
    for group in ("Objects", "Colliders"):
        UsdGeom.Xform.Define(stage, f"/World/{group}")
    lo, hi = _bounds(frames)
    width = POINT_WIDTH_SHARE * float(np.linalg.norm(hi - lo))
    names = _Names()
    for b, body in enumerate(scene.layout.bodies):
        path = f"/World/Objects/{names.get(body.name)}"
        index = _body_points(scene.layout, b, body)
        pad = 0.0
        if body.kind == "hair":
            pad = _strand_radius(scene, b)
            prim = _curves(stage, path, body, pad)
        elif body.kind in ("cloth", "volume"):
            prim = _mesh(stage, path, body, index - int(scene.layout.written_offsets[b]))
        else:
            prim = _points(stage, path, width)
        _sample_points(prim, index, frames, codes, pad)
    created = [np.arange(scene.layout.n_written, len(f.points)) for f in frames]
    if any(len(c) for c in created):
        prim = _points(stage, f"/World/Objects/{names.get('created')}", width)
        _sample_created(prim, created, frames, codes)
    for k, c in enumerate(scene.colliders):
        _collider(stage, f"/World/Colliders/{type(c).__name__.lower()}_{k}", c, frames, codes, lo, hi)
    return stage


def time_codes(frames, fps: float) -> list:
    """The time code of each frame: its time t [s] x fps [1/s] (frame k at k), rounded to
    1e-9 so that the accumulated frame times land on whole codes."""
    return [float(np.round(f.t * fps, 9)) for f in frames]


def _bounds(frames):
    """(lo, hi) (3,) [m]: the bounding box of every frame's points."""
    pts = [f.points for f in frames if len(f.points)]
    if not pts:
        return np.zeros(3), np.ones(3)
    return (np.min([p.min(axis=0) for p in pts], axis=0), np.max([p.max(axis=0) for p in pts], axis=0))


class _Names:
    """Unique, valid USD prim names from object names."""

    def __init__(self):
        self.used = set()

    def get(self, name: str) -> str:
        base = Tf.MakeValidIdentifier(str(name) or "object")
        unique, n = base, 1
        while unique in self.used:
            n += 1
            unique = f"{base}_{n}"
        self.used.add(unique)
        return unique


def _body_points(layout, b: int, body) -> np.ndarray:
    """Output indices of the points of body b's prim, in the prim's order: hair strand by
    strand from root to tip, a volume's boundary vertices only, else all its points."""
    off = int(layout.written_offsets[b])
    if body.kind == "hair":
        local = np.concatenate([np.asarray(s, np.int64) for s in body.strands]) if body.strands else np.zeros(0, int)
    elif body.kind == "volume":
        local = np.unique(boundary_faces(body.cells.get("tetra", np.zeros((0, 4), np.int64))))
    else:
        local = np.arange(body.n_written)
    return local.astype(np.int64) + off


def _strand_radius(scene, b: int) -> float:
    """Hair object b's fibre radius [m]: its ``radius`` key, else its material preset's,
    else the human_hair preset's (the default rod moduli are human hair's)."""
    spec = scene.spec["object"][b]
    if spec.get("radius") is not None:
        return float(spec["radius"])
    preset = PRESETS.get(spec.get("material") or "human_hair", {})
    return float(preset.get("radius", PRESETS["human_hair"]["radius"]))


def _curves(stage, path, body, radius: float):
    """A linear BasisCurves prim, one curve per strand; widths 2 radius [m] (constant)."""
    curves = UsdGeom.BasisCurves.Define(stage, path)
    curves.CreateTypeAttr(UsdGeom.Tokens.linear)
    curves.CreateCurveVertexCountsAttr(Vt.IntArray([len(s) for s in body.strands]))
    curves.CreateWidthsAttr(Vt.FloatArray([2.0 * radius]))
    curves.SetWidthsInterpolation(UsdGeom.Tokens.constant)
    curves.GetPrim().CreateAttribute("hairsim:radius", Sdf.ValueTypeNames.Double).Set(radius)
    return curves


def _mesh(stage, path, body, local):
    """A triangle Mesh (no subdivision, double-sided): cloth's triangles or a volume's
    boundary; ``local`` are the body's local indices of the prim's points, in order."""
    if body.kind == "volume":
        tris = boundary_faces(body.cells.get("tetra", np.zeros((0, 4), np.int64)))
    else:
        tris = body.cells.get("triangle", np.zeros((0, 3), np.int64))
    remap = np.full(body.n_written, -1, np.int64)
    remap[local] = np.arange(len(local))
    mesh = UsdGeom.Mesh.Define(stage, path)
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    mesh.CreateDoubleSidedAttr(True)
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray([3] * len(tris)))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray(remap[tris].reshape(-1).tolist()))
    return mesh


def _points(stage, path, width: float):
    """A Points prim whose points are drawn ``width`` [m] wide."""
    pts = UsdGeom.Points.Define(stage, path)
    pts.CreateWidthsAttr(Vt.FloatArray([width]))
    pts.SetWidthsInterpolation(UsdGeom.Tokens.constant)
    return pts


def _sample_points(prim, index, frames, codes, pad: float) -> None:
    """Time samples of ``points`` [m], ``velocities`` [m/s] and ``extent`` (grown by
    ``pad`` [m]) at every frame for the prim's output indices ``index``; the attribute
    ``hairsim:index`` holds them."""
    prim.GetPrim().CreateAttribute("hairsim:index", Sdf.ValueTypeNames.IntArray).Set(Vt.IntArray(index.tolist()))
    points, velocities, extent = prim.CreatePointsAttr(), prim.CreateVelocitiesAttr(), prim.CreateExtentAttr()
    for f, code in zip(frames, codes):
        _set_sample(points, velocities, extent, f.points[index], f.velocity[index], code, pad)


def _sample_created(prim, created, frames, codes) -> None:
    """Particles created during the run: their count changes from sample to sample."""
    points, velocities, extent = prim.CreatePointsAttr(), prim.CreateVelocitiesAttr(), prim.CreateExtentAttr()
    ids = prim.CreateIdsAttr()
    for f, idx, code in zip(frames, created, codes):
        _set_sample(points, velocities, extent, f.points[idx], f.velocity[idx], code, 0.0)
        ids.Set(Vt.Int64Array(idx.tolist()), code)


def _set_sample(points, velocities, extent, x, v, code, pad) -> None:
    """One time sample: positions x (n, 3) [m], velocities v (n, 3) [m/s], and the extent
    (bounding box grown by ``pad`` [m])."""
    points.Set(Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(x, np.float32)), code)
    velocities.Set(Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(v, np.float32)), code)
    if len(x):
        box = np.stack([x.min(axis=0) - pad, x.max(axis=0) + pad]).astype(np.float32)
        extent.Set(Vt.Vec3fArray.FromNumpy(box), code)


def _collider(stage, path, c, frames, codes, lo, hi) -> None:
    """A Sphere, Capsule or plane Mesh for collider c; a moving sphere's translate is
    sampled at every frame time, static colliders have no time samples."""
    if isinstance(c, collide.Sphere):
        prim = UsdGeom.Sphere.Define(stage, path)
        prim.CreateRadiusAttr(float(c.radius))
        prim.CreateExtentAttr(Vt.Vec3fArray([Gf.Vec3f(-c.radius), Gf.Vec3f(c.radius)]))
        op = prim.AddTranslateOp()
        if len(c.times):
            for f, code in zip(frames, codes):
                op.Set(Gf.Vec3d(*map(float, c.center_at(f.t))), code)
        else:
            op.Set(Gf.Vec3d(*map(float, c.center)))
    elif isinstance(c, collide.Capsule):
        _capsule(stage, path, c)
    elif isinstance(c, collide.Plane):
        _plane(stage, path, c, lo, hi)
    else:  # pragma: no cover - collide.pack refuses other kinds
        raise TypeError(f"unknown collider {c!r}")
    stage.GetPrimAtPath(path).CreateAttribute("hairsim:friction", Sdf.ValueTypeNames.Double).Set(
        float(c.friction))


def _capsule(stage, path, c) -> None:
    """A Capsule along Z (height = |b - a| [m] between the caps), placed at the segment's
    midpoint and rotated from Z onto b - a."""
    a, b = np.asarray(c.a, float), np.asarray(c.b, float)
    axis = b - a
    length = float(np.linalg.norm(axis))
    prim = UsdGeom.Capsule.Define(stage, path)
    prim.CreateAxisAttr(UsdGeom.Tokens.z)
    prim.CreateRadiusAttr(float(c.radius))
    prim.CreateHeightAttr(length)
    half = 0.5 * length + c.radius
    prim.CreateExtentAttr(Vt.Vec3fArray([Gf.Vec3f(-c.radius, -c.radius, -half), Gf.Vec3f(c.radius, c.radius, half)]))
    prim.AddTranslateOp().Set(Gf.Vec3d(*map(float, 0.5 * (a + b))))
    rot = Gf.Rotation(Gf.Vec3d(0, 0, 1), Gf.Vec3d(*map(float, axis / length))) if length > 0 else Gf.Rotation()
    prim.AddOrientOp(UsdGeom.XformOp.PrecisionDouble).Set(rot.GetQuat())


def _plane(stage, path, c, lo, hi) -> None:
    """A square Mesh in the plane, PLANE_SIZE times the scene's size [m] wide, centred at
    the scene centre's projection; its face normal is the plane's normal."""
    n = np.asarray(c.normal, float)
    n /= np.linalg.norm(n)
    p = np.asarray(c.point, float)
    center = 0.5 * (lo + hi)
    at = center - np.dot(center - p, n) * n
    u = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    w = np.cross(n, u)  # u x w = n: counter-clockwise seen from the normal's side
    half = 0.5 * PLANE_SIZE * max(float(np.linalg.norm(hi - lo)), 0.25)
    corners = np.array([at + half * (su * u + sw * w) for su, sw in ((-1, -1), (1, -1), (1, 1), (-1, 1))])
    mesh = UsdGeom.Mesh.Define(stage, path)
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    mesh.CreateDoubleSidedAttr(True)
    mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(corners.astype(np.float32)))
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray([4]))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray([0, 1, 2, 3]))
    mesh.CreateExtentAttr(Vt.Vec3fArray.FromNumpy(np.stack([corners.min(0), corners.max(0)]).astype(np.float32)))
