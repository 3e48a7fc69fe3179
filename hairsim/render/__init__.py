"""Off-screen frames and video. This package (with render.live) is the only pyvista importer.

VTK's wheel renders through Mesa EGL with no display; multi-sampling is off (software
anti-aliasing costs 3-4x). Hair is drawn as lines (or tubes), cloth as a surface with
both faces lit, volumes as their boundary surface, colliders as translucent shapes. The
automatic camera frames the whole scene over all frames.
"""

from __future__ import annotations

import contextlib
import io
import os
import tempfile
from pathlib import Path

import numpy as np

os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")

from .. import collide as _collide  # noqa: E402
from .. import output  # noqa: E402
from ..errors import MeshError, OutputError  # noqa: E402
from ..output import Frame  # noqa: E402


def _pv():
    import pyvista

    return pyvista


def boundary_faces(tets: np.ndarray) -> np.ndarray:
    """Triangles that belong to exactly one tetrahedron (the boundary surface)."""
    if len(tets) == 0:
        return np.zeros((0, 3), np.int64)
    faces = np.concatenate([tets[:, [0, 2, 1]], tets[:, [0, 1, 3]], tets[:, [0, 3, 2]], tets[:, [1, 2, 3]]])
    key = np.sort(faces, axis=1)
    _, inverse, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    return faces[counts[inverse.reshape(-1)] == 1]


def load_series(out: Path) -> list:
    """Frames of a saved run from its sim.pvd and .vtu files (``hairsim render DIR``)."""
    import re

    import meshio

    try:
        pvd = (Path(out) / "sim.pvd").read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise MeshError(Path(out) / "sim.pvd", f"cannot read the mesh series: {exc}") from None
    frames = []
    for t, rel in re.findall(r'timestep="([^"]+)"[^>]*file="([^"]+)"', pvd):
        path = Path(out) / rel
        try:
            with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
                mesh = meshio.read(path)  # meshio prints its own complaint before sys.exit
            velocity = mesh.point_data["velocity"]
        except (Exception, SystemExit):  # meshio calls sys.exit on some malformed files
            raise MeshError(path, "is missing or not a hairsim frame (.vtu with a velocity array)") from None
        cells = {}
        for block in mesh.cells:
            cells[block.type] = np.concatenate([cells[block.type], block.data]) if block.type in cells else block.data
        frames.append(Frame(float(t), mesh.points, velocity, cells))
    return frames


def _polydata(pv, points, cells):
    lines = cells.get("line", np.zeros((0, 2), np.int64))
    tris = np.concatenate([cells.get("triangle", np.zeros((0, 3), np.int64)),
                           boundary_faces(cells.get("tetra", np.zeros((0, 4), np.int64)))])
    line_mesh = pv.PolyData(points, lines=np.hstack([np.full((len(lines), 1), 2), lines]).ravel()) if len(lines) else None
    surf_mesh = pv.PolyData(points, faces=np.hstack([np.full((len(tris), 1), 3), tris]).ravel()) if len(tris) else None
    verts = cells.get("vertex", np.zeros((0, 1), np.int64)).reshape(-1)
    point_mesh = pv.PolyData(points, verts=np.hstack([np.ones((len(verts), 1), np.int64),
                                                       verts[:, None]]).ravel()) if len(verts) else None
    return line_mesh, surf_mesh, point_mesh


def _strain(points, rest_points, cells):
    """Per-point strain: the largest |stretch| of the segments and triangle edges at a point."""
    edges = [cells.get("line", np.zeros((0, 2), np.int64))]
    tri = cells.get("triangle", np.zeros((0, 3), np.int64))
    if len(tri):
        edges += [tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]
    e = np.concatenate(edges)
    out = np.zeros(len(points))
    if len(e) and rest_points is not None and len(rest_points) == len(points):
        rest = np.linalg.norm(rest_points[e[:, 0]] - rest_points[e[:, 1]], axis=1)
        now = np.linalg.norm(points[e[:, 0]] - points[e[:, 1]], axis=1)
        s = np.abs(now - rest) / np.where(rest > 0, rest, 1.0)
        np.maximum.at(out, e[:, 0], s)
        np.maximum.at(out, e[:, 1], s)
    return out


def _camera(frames, colliders, cfg, aspect):
    lo = np.min([f.points.min(axis=0) for f in frames], axis=0)
    hi = np.max([f.points.max(axis=0) for f in frames], axis=0)
    for c in colliders:
        if isinstance(c, _collide.Sphere):
            centers = np.asarray(c.centers if len(c.centers) else [c.center])
            lo = np.minimum(lo, centers.min(axis=0) - c.radius)
            hi = np.maximum(hi, centers.max(axis=0) + c.radius)
    center = 0.5 * (lo + hi)
    radius = max(0.5 * float(np.linalg.norm(hi - lo)), 1e-3)
    view = np.asarray(cfg["view"], dtype=float)
    view /= np.linalg.norm(view)
    fov = np.radians(30.0)
    dist = radius / np.sin(fov / 2) * (1.05 if aspect >= 1 else 1.05 / aspect)
    return center, radius, center + view * dist


def render_frames(frames, colliders, cfg, width, height, on_image):
    """Render each Frame; ``on_image(k, rgb)`` receives the (h, w, 3) uint8 image."""
    pv = _pv()
    theme = pv.themes.DocumentTheme()
    theme.multi_samples = 0
    plotter = pv.Plotter(off_screen=True, window_size=[int(width), int(height)], theme=theme)
    plotter.set_background(cfg["background"])
    center, radius, cam = _camera(frames, colliders, cfg, width / height)
    if cfg["camera"] == "manual" and cfg["position"] is not None and cfg["focal_point"] is not None:
        plotter.camera_position = [tuple(cfg["position"]), tuple(cfg["focal_point"]), tuple(cfg["up"])]
    else:
        plotter.camera_position = [tuple(cam), tuple(center), tuple(cfg["up"])]
        plotter.camera.view_angle = 30.0
    moving_spheres = []
    if cfg["show_colliders"]:
        for c in colliders:
            if isinstance(c, _collide.Plane):
                n = np.asarray(c.normal, float)
                n /= np.linalg.norm(n)
                p = np.asarray(c.point, float)
                at = center - np.dot(center - p, n) * n
                plotter.add_mesh(pv.Plane(center=at, direction=n, i_size=4 * radius, j_size=4 * radius),
                                 color="#c8c8c8", opacity=0.6)
            elif isinstance(c, _collide.Sphere):
                actor = plotter.add_mesh(pv.Sphere(radius=c.radius * 0.995, center=(0, 0, 0), theta_resolution=48,
                                                   phi_resolution=32), color="#e0b090", smooth_shading=True)
                moving_spheres.append((actor, c))
            else:
                a, b = np.asarray(c.a, float), np.asarray(c.b, float)
                axis = b - a
                mesh = pv.Cylinder(center=0.5 * (a + b), direction=axis, radius=c.radius, height=np.linalg.norm(axis))
                for end in (a, b):
                    mesh = mesh.merge(pv.Sphere(radius=c.radius, center=end))
                plotter.add_mesh(mesh, color="#e0b090", smooth_shading=True)
    topology, clim, meshes = None, None, []
    scalars = cfg["color_by"]
    if scalars == "speed":
        clim = [0.0, max(float(np.linalg.norm(f.velocity, axis=1).max()) for f in frames) or 1.0]
    elif scalars == "strain":
        clim = [0.0, 0.1]
    rest = frames[0].points
    for k, fr in enumerate(frames):
        data = None
        if scalars == "speed":
            data = np.linalg.norm(fr.velocity, axis=1)
        elif scalars == "strain":
            data = _strain(fr.points, rest, fr.cells)
        key = tuple((kind, len(c)) for kind, c in sorted(fr.cells.items())) + (len(fr.points),)
        if key != topology:  # actors are built once per topology, then only their points move
            for _, _, actor in meshes:
                plotter.remove_actor(actor)
            meshes = _add_actors(pv, plotter, fr, cfg, data is not None, clim, radius)
            topology = key
        for q, (kind, mesh, actor) in enumerate(meshes):
            mesh.points = fr.points
            if kind == "tubes":  # tubes are regenerated from the moved centre lines
                plotter.remove_actor(actor)
                meshes[q] = (kind, mesh, _add_tubes(plotter, mesh, data, clim, radius))
            elif data is not None:
                mesh.point_data["value"] = data
        for actor, c in moving_spheres:
            actor.SetPosition(*c.center_at(fr.t))
        plotter.render()
        on_image(k, plotter.screenshot(return_img=True))
    plotter.close()


def _color(data_on, clim, default):
    if data_on:
        return {"scalars": "value", "cmap": "viridis", "clim": clim, "show_scalar_bar": False}
    return {"color": default}


def _add_tubes(plotter, mesh, data, clim, radius):
    tube = mesh.tube(radius=radius * 0.002)
    return plotter.add_mesh(tube, smooth_shading=True, **_color(data is not None, clim, "#5a3a22"))


def _add_actors(pv, plotter, fr, cfg, data_on, clim, radius):
    line_mesh, surf_mesh, point_mesh = _polydata(pv, fr.points.copy(), fr.cells)
    out = []
    for mesh in (line_mesh, surf_mesh, point_mesh):
        if mesh is not None and data_on:
            mesh.point_data["value"] = np.zeros(mesh.n_points)
    if line_mesh is not None:
        if cfg["hair_style"] == "tubes":
            out.append(("tubes", line_mesh, _add_tubes(plotter, line_mesh, None, clim, radius)))
        else:
            out.append(("lines", line_mesh, plotter.add_mesh(line_mesh, line_width=cfg["line_width"],
                                                             **_color(data_on, clim, "#5a3a22"))))
    if surf_mesh is not None:
        kw = {} if data_on else {"backface_params": {"color": "#c87a3a"}}
        out.append(("surface", surf_mesh, plotter.add_mesh(surf_mesh, smooth_shading=True, **kw,
                                                           **_color(data_on, clim, "#3a78c8"))))
    if point_mesh is not None:
        out.append(("points", point_mesh, plotter.add_mesh(point_mesh, render_points_as_spheres=True, point_size=10,
                                                           **_color(data_on, clim, "#c83a3a"))))
    return out


def png_bytes(rgb) -> bytes:
    import imageio.v3 as iio

    # zlib level 1: measured half the default level's encoding time (8 vs 16 ms at 800 x 600) for
    # files 1.6x larger
    return iio.imwrite("<bytes>", rgb, extension=".png", compress_level=1)


def write_video(path: Path, images, fps: float, kind: str) -> None:
    """MP4 (H.264 through imageio-ffmpeg, even-sized frames) or GIF, written atomically."""
    import imageio.v2 as imageio

    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=path.suffix)
    os.close(fd)
    try:
        if kind == "mp4":
            writer = imageio.get_writer(tmp, format="FFMPEG", fps=fps, codec="libx264", macro_block_size=1,
                                        pixelformat="yuv420p", output_params=["-movflags", "+faststart"])
        else:
            writer = imageio.get_writer(tmp, format="GIF", mode="I", duration=1000.0 / fps, loop=0)
        with writer:
            for img in images:
                writer.append_data(img)
        os.chmod(tmp, 0o666 & ~output.umask())
        os.replace(tmp, path)
    except BaseException as exc:
        if os.path.exists(tmp):
            os.unlink(tmp)
        if isinstance(exc, OSError):
            raise OutputError(path, exc.strerror or str(exc)) from None
        raise


def render_run(out: Path, scene, cfg_render, cfg_out, video: str, frames=None, write=None) -> list:
    """Render DIR/frames/*.png and DIR/video.* from the run's frames; returns rel paths.
    ``write(rel, bytes)`` writes a file of the run folder (the locked folder's writer;
    by default an atomic write under ``out``)."""
    out = Path(out)
    write = write or (lambda rel, data: output.atomic_write(out / rel, data))
    frames = load_series(out) if frames is None else frames
    width, height = int(cfg_out["width"]), int(cfg_out["height"])
    if video == "mp4":
        width, height = width + width % 2, height + height % 2
    files, images = [], []

    def on_image(k, rgb):
        rel = f"frames/{output.frame_name(k, 'png')}"
        write(rel, png_bytes(rgb))
        files.append(rel)
        if video != "none":
            images.append(rgb)

    render_frames(frames, scene.colliders, cfg_render, width, height, on_image)
    if video != "none" and images:
        rel = f"video.{video}"
        write_video(out / rel, images, scene.fps, video)
        files.append(rel)
    return files
